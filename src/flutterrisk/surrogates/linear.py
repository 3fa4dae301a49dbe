"""Bayesian linear regression of a flutter speed with censored targets.

:class:`LinearFlutterRegressor` is the cheap, well-determined expert for responses that
are close to linear in the run features. On tail-gen 2 (157 features) each mechanism's
flutter speed is: on 1600 training runs a ridge fit reaches held-out Q^2 0.994
(bending-torsion), where GPs on 2-10 PLS / active-subspace coordinates reach 0.90-0.98
and a GP on all 157 inputs takes more than 30 minutes and 3.6 GB (issue 11 notes).

The model is scikit-learn's :class:`~sklearn.linear_model.BayesianRidge` (MacKay's
evidence maximisation of one prior precision ``alpha`` and the noise precision
``beta``, Gaussian posterior of the coefficients), written out here in the eigenbasis
of ``Z^T Z``. Reason: the censored-target EM and the cross-validated choice of a hump
peak (:mod:`flutterrisk.surrogates.crossing`) refit the same inputs with new targets
tens of times; ``BayesianRidge`` recomputes an SVD of ``Z`` on every call (2.7 s each
on 1350 x 157 under load here, 16 s of a 17 s fit), this path one ``d x d``
eigendecomposition per input matrix. ``BayesianRidge`` is the reference in the tests
(same coefficients to 1e-6 relative). This class adds what the flutter application
needs:

- input scaling (each feature to zero mean, unit variance);
- **censored targets**: ``NaN`` means "known only to be above ``v_max``" (no crossing
  below the analysed range). They are not dropped: a Tobit-type EM replaces them by
  ``E[y | y > v_max]`` under the current predictive distribution and refits,
  ``n_censor_iter`` times (the same single-imputation scheme as
  :class:`~flutterrisk.surrogates.gp.FlutterGPRegressor`);
- the predictive standard deviation ``sqrt(noise + |z F|^2)`` (``Sigma = F F^T``) by one
  blocked single-precision matrix product (``benchmarks/bench_surrogate_predict.py``:
  the two experts of ``surrogates/tail2`` give their Gaussians for 2.0e5 rows/s on one
  core, 157 features);
- the gradient ``d mean / d x`` (constant) and a training-domain check.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.utils.validation import check_is_fitted, validate_data

from flutterrisk.errors import InputError
from flutterrisk.reliability.distributions import NormalMixture
from flutterrisk.surrogates._common import (
    DomainBox,
    check_domain_option,
    scale_training_data,
    truncated_normal_mean,
)

_BLOCK = 65536  # rows per block of the predictive-variance product
_HYPER = 2e-6  # 2 x BayesianRidge's default alpha_1 = alpha_2 = lambda_1 = lambda_2


class _EvidenceRidge:
    """Evidence maximisation of ``y = Z m + b + e`` for one input matrix, many targets.

    ``m ~ N(0, I / alpha)``, ``e ~ N(0, I / beta)``; MacKay's fixed point with
    ``BayesianRidge``'s Gamma(1e-6, 1e-6) hyper-priors on both precisions (they keep
    ``beta`` finite on noise-free targets), in the eigenbasis
    ``Z_c^T Z_c = V diag(lam) V^T`` of the centred inputs::

        m~ = beta b / (alpha + beta lam),  b = V^T Z_c^T y_c
        gamma = sum beta lam / (alpha + beta lam)
        alpha = (gamma + 2e-6) / (|m~|^2 + 2e-6)
        beta = (n - gamma + 2e-6) / (|y_c - Z_c m|^2 + 2e-6)
    """

    def __init__(self, Z: NDArray[np.float64]) -> None:
        self.n = Z.shape[0]
        self.z_mean = Z.mean(axis=0)
        self.Zc = Z - self.z_mean
        lam, V = np.linalg.eigh(self.Zc.T @ self.Zc)
        self.lam, self.V = np.clip(lam, 0.0, None), V

    def fit(self, y: NDArray[np.float64], max_iter: int, tol: float = 1e-10
            ) -> dict[str, Any]:
        ym = float(y.mean())
        yc = y - ym
        b = self.V.T @ (self.Zc.T @ yc)
        yty = float(yc @ yc)
        lam, n = self.lam, self.n
        alpha, beta = 1.0, 1.0 / max(float(np.var(y)), 1e-300)
        n_iter = 0
        for n_iter in range(1, max(int(max_iter), 1) + 1):  # noqa: B007 (reported)
            m = beta * b / (alpha + beta * lam)
            gamma = float(np.sum(beta * lam / (alpha + beta * lam)))
            sse = max(yty - 2.0 * float(m @ b) + float(np.sum(lam * m * m)), 0.0)
            a_new = (gamma + _HYPER) / (float(m @ m) + _HYPER)
            b_new = (n - gamma + _HYPER) / (sse + _HYPER)
            done = abs(a_new - alpha) <= tol * alpha and abs(b_new - beta) <= tol * beta
            alpha, beta = a_new, max(b_new, 1e-300)
            if done:
                break
        m = beta * b / (alpha + beta * lam)
        coef = self.V @ m
        return {"coef": coef, "intercept": ym - float(self.z_mean @ coef), "alpha": alpha,
                "beta": beta, "sigma_factor": self.V / np.sqrt(alpha + beta * lam),
                "n_iter": n_iter}


class LinearFlutterRegressor(RegressorMixin, BaseEstimator):
    """Bayesian linear regression with censored targets (scikit-learn estimator).

    Parameters
    ----------
    v_max : float, optional
        Censoring level: ``NaN`` targets are observations ``y > v_max`` [target units].
        Without it, ``NaN`` targets are refused.
    n_censor_iter : int
        EM imputation passes for censored targets (>= 1 when there are any).
    max_iter : int
        Evidence-maximisation iterations of ``BayesianRidge``.
    out_of_domain : {"warn", "raise", "ignore"}
        What to do with prediction inputs outside the training box.
    domain_tol : float
        The box is ``[min - tol*range, max + tol*range]`` per feature.

    Attributes
    ----------
    x_mean_, x_scale_ : ndarray (n_features,)
        Input scaling.
    coef_ : ndarray (n_features,)
        Posterior mean coefficients on the scaled inputs [target units].
    intercept_ : float
    sigma_ : ndarray (n_features, n_features)
        Posterior covariance of ``coef_``.
    noise_var_ : float
        Fitted noise variance [target units^2].
    prior_precision_ : float
        Fitted precision of the coefficients' prior.
    n_iter_ : int
        Evidence-maximisation iterations of the last fit.
    censored_ : ndarray of bool
        Which training targets were censored.
    y_train_imputed_ : ndarray
        Training targets with censored ones replaced by their final imputation.
    """

    def __init__(self, *, v_max: float | None = None, n_censor_iter: int = 5,
                 max_iter: int = 300, out_of_domain: str = "warn",
                 domain_tol: float = 0.1) -> None:
        self.v_max = v_max
        self.n_censor_iter = n_censor_iter
        self.max_iter = max_iter
        self.out_of_domain = out_of_domain
        self.domain_tol = domain_tol

    def fit(self, X: ArrayLike, y: ArrayLike) -> LinearFlutterRegressor:
        """Fit the scaling and the Bayesian linear model (with censored targets).

        Parameters
        ----------
        X : array_like (n_runs, n_features)
        y : array_like (n_runs,)
            Targets [e.g. m/s]; ``NaN`` = censored above ``v_max``.

        Returns
        -------
        self
        """
        check_domain_option(self.out_of_domain)
        if int(self.n_censor_iter) != self.n_censor_iter or self.n_censor_iter < 0:
            raise InputError(f"n_censor_iter must be an integer >= 0, got "
                             f"{self.n_censor_iter!r}")
        Xv, yv, Z, cens = scale_training_data(self, X, y, self.v_max)
        yw = yv.copy()
        if cens.any():
            c = float(self.v_max)  # type: ignore[arg-type]
            if (~cens).sum() < 2:
                raise InputError("need at least 2 uncensored targets to fit")
            self._take(_EvidenceRidge(Z[~cens]).fit(yv[~cens], int(self.max_iter)))
            full = _EvidenceRidge(Z)
            for _ in range(max(int(self.n_censor_iter), 1)):
                mu, sd = self._mean_std(Z[cens])
                yw[cens] = truncated_normal_mean(mu, np.maximum(sd, 1e-12), c)
                self._take(full.fit(yw, int(self.max_iter)))
        else:
            self._take(_EvidenceRidge(Z).fit(yw, int(self.max_iter)))
        self.y_train_imputed_ = yw
        self.domain_ = DomainBox(Xv, float(self.domain_tol))
        return self

    def _take(self, fit: dict[str, Any]) -> None:
        self.coef_ = fit["coef"]
        self.intercept_ = float(fit["intercept"])
        self.sigma_factor_ = fit["sigma_factor"]  # Sigma = F F^T
        self.sigma_ = self.sigma_factor_ @ self.sigma_factor_.T
        self.noise_var_ = float(1.0 / fit["beta"])
        self.prior_precision_ = float(fit["alpha"])
        self.n_iter_ = int(fit["n_iter"])

    def _mean_std(self, Z: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                       NDArray[np.float64]]:
        mu = Z @ self.coef_ + self.intercept_
        var = np.empty(Z.shape[0])
        # the coefficient-uncertainty term |z F|^2 in single precision: it is a fraction
        # of the variance (about 10 % on tail-gen 2), so a 1e-7 relative rounding of it
        # is immaterial, and the (rows x d) @ (d x d) product, the cost of a prediction
        # with std, runs twice as fast
        F = self.sigma_factor_.astype(np.float32)
        for s in range(0, Z.shape[0], _BLOCK):
            B = Z[s:s + _BLOCK].astype(np.float32) @ F
            var[s:s + _BLOCK] = np.einsum("ij,ij->i", B, B, dtype=np.float64)
        return mu, np.sqrt(var + self.noise_var_)

    def _scaled(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "coef_")
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        self.domain_.check(Xv, self.out_of_domain)
        return np.asarray((Xv - self.x_mean_) / self.x_scale_)

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predictive mean (and standard deviation, incl. the fitted noise)."""
        Z = self._scaled(X)
        if return_std:
            return self._mean_std(Z)
        return np.asarray(Z @ self.coef_ + self.intercept_)

    def predictive_mean_std(self, X: ArrayLike) -> tuple[NDArray[np.float64],
                                                         NDArray[np.float64]]:
        """``(mean, std)`` per row (``reliability.distributions.from_predictive``)."""
        return self._mean_std(self._scaled(X))

    def predictive_distribution(self, X: ArrayLike, scale: float = 1.0) -> NormalMixture:
        """Population distribution over the rows of ``X`` (values / ``scale``)."""
        mu, sd = self.predictive_mean_std(X)
        return NormalMixture(mu / scale, sd / scale)

    def predict_gradient(self, X: ArrayLike) -> NDArray[np.float64]:
        """``d mean / d X`` (n_rows, n_features): the constant ``coef_ / x_scale_``."""
        Z = self._scaled(X)
        return np.broadcast_to(self.coef_ / self.x_scale_, Z.shape).copy()

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.regressor_tags.poor_score = True  # a linear model on the checks' data
        return tags


__all__ = ["LinearFlutterRegressor"]
