"""Gaussian-process regressor of flutter speed with a learned linear dimension reduction.

:class:`FlutterGPRegressor` wraps :class:`sklearn.gaussian_process.GaussianProcessRegressor`
(the GP itself, its hyper-parameter optimisation and its predictive variance are
scikit-learn's) and adds what the flutter application needs:

- **input scaling** (each feature to zero mean, unit variance) and **output scaling**
  (targets to zero mean, unit variance; done here rather than by ``normalize_y`` so
  that the fitted quantities are plain arrays an external expression, e.g. PyTensor,
  can re-evaluate);
- an **anisotropic kernel** ``C * RBF(l_1..l_k) + White`` on
- a **linear dimension reduction** ``t = z W`` learned from the data
  (``reduction=``): ``"active_subspace"`` (eigenvectors of ``E[grad V grad V^T]``,
  Constantine 2015, *Active Subspaces*, SIAM; gradients either supplied, e.g. the
  flutter solver's analytic ``dV_f/dfeature``, or those of a pilot GP), ``"pls"``
  (partial least squares directions), ``"pca"`` (principal components of the inputs;
  unsupervised, shown for comparison) or ``None`` (all scaled inputs);
- **censored targets**: ``NaN`` means "no flutter below ``v_max``", i.e. known only to
  be ``> v_max``. They are not dropped: they enter as single imputations
  ``E[V | V > v_max]`` under the GP's leave-one-out predictive distribution at that
  run, iterated ``n_censor_iter`` times (an EM-type approximation of the censored
  likelihood; it under-states the uncertainty at censored runs, which only matters
  near ``v_max``);
- a **training-domain check** on prediction inputs (warn, raise or ignore).
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.cross_decomposition import PLSRegression
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, Kernel, Product, Sum, WhiteKernel
from sklearn.utils.validation import check_is_fitted, validate_data

from flutterrisk.errors import InputError
from flutterrisk.reliability.distributions import NormalMixture
from flutterrisk.surrogates._common import (
    DomainBox,
    check_domain_option,
    scale_training_data,
    truncated_normal_mean,
)

__all__ = [
    "MAX_AUTO_COMPONENTS",
    "FlutterGPRegressor",
    "default_kernel",
    "rbf_mean_gradient",
    "rbf_parts",
]


_REDUCTIONS = (None, "active_subspace", "pls", "pca")
#: most reduced coordinates chosen automatically (``n_components=None``)
MAX_AUTO_COMPONENTS = 10


def default_kernel(n_dims: int, isotropic: bool = False) -> Kernel:
    """``C * RBF + White`` with one length scale per input (or one for all).

    Inputs are standardised: a length scale below 0.1 standard deviation isolates the
    training runs from each other (a degenerate optimum of the marginal likelihood that
    the optimiser can fall into, seen with PLS(3) on the synthetic two-mechanism data:
    Q^2 = 0 instead of 0.986), so the lower bound is 0.1.

    Parameters
    ----------
    n_dims : int
        Number of (reduced) inputs.
    isotropic : bool, optional
        One length scale for all inputs.

    Returns
    -------
    sklearn.gaussian_process.kernels.Kernel
        ``ConstantKernel(1, (1e-3, 1e3)) * RBF(1, (0.1, 1e3)) + WhiteKernel(1e-4,
        (1e-10, 0.1))`` (standardised units).
    """
    ls: float | NDArray[np.float64] = 1.0 if isotropic else np.ones(n_dims)
    return ConstantKernel(1.0, (1e-3, 1e3)) * RBF(ls, (1e-1, 1e3)) + WhiteKernel(
        1e-4, (1e-10, 1e-1)
    )


def rbf_parts(kernel: Kernel) -> tuple[float, NDArray[np.float64], float]:
    """``(constant, length_scales, noise)`` of a fitted ``C * RBF + White`` kernel.

    Parameters
    ----------
    kernel : sklearn.gaussian_process.kernels.Kernel
        The fitted kernel.

    Returns
    -------
    constant : float
        ``C``.
    length_scales : ndarray
        The RBF length scales (1-D, one for an isotropic kernel).
    noise : float
        The white-noise level.

    Raises
    ------
    InputError
        If the kernel does not have that structure (custom kernels have no analytic
        gradient or external expression here).
    """
    if (isinstance(kernel, Sum) and isinstance(kernel.k1, Product)
            and isinstance(kernel.k1.k1, ConstantKernel) and isinstance(kernel.k1.k2, RBF)
            and isinstance(kernel.k2, WhiteKernel)):
        c = float(kernel.k1.k1.constant_value)
        ls = np.atleast_1d(np.asarray(kernel.k1.k2.length_scale, dtype=float))
        return c, ls, float(kernel.k2.noise_level)
    raise InputError(f"kernel {kernel!r} is not of the form ConstantKernel * RBF + WhiteKernel; "
                     "gradients and external expressions need that form")


def rbf_mean_gradient(T: NDArray[np.float64], T_train: NDArray[np.float64],
                      alpha: NDArray[np.float64], c: float,
                      ls: NDArray[np.float64]) -> NDArray[np.float64]:
    """Gradient of ``m(t) = sum_i alpha_i c exp(-|(t - t_i)/l|^2 / 2)`` w.r.t. ``t``.

    Parameters
    ----------
    T : ndarray, shape (m, k)
        Points ``t``.
    T_train : ndarray, shape (n, k)
        Training points ``t_i``.
    alpha : ndarray, shape (n,)
        The GP's dual coefficients.
    c : float
        The kernel constant.
    ls : ndarray, shape (k,) or scalar
        The length scales ``l``.

    Returns
    -------
    ndarray, shape (m, k)
        ``dm/dt`` at each point.
    """
    ls = np.broadcast_to(ls, (T.shape[1],))
    out = np.empty_like(T)
    step = max(1, 2_000_000 // max(T_train.shape[0] * T.shape[1], 1))
    for s in range(0, T.shape[0], step):
        d = (T[s:s + step, None, :] - T_train[None, :, :]) / ls  # (m, n, k)
        k = c * np.exp(-0.5 * np.sum(d * d, axis=2))  # (m, n)
        out[s:s + step] = -np.einsum("mn,n,mnk->mk", k, alpha, d) / ls
    return out


class FlutterGPRegressor(RegressorMixin, BaseEstimator):
    """GP regression of flutter speed on run features (scikit-learn estimator).

    Parameters
    ----------
    reduction : {None, "active_subspace", "pls", "pca"}
        Linear dimension reduction of the scaled inputs before the GP.
    n_components : int, optional
        Reduced dimension. Default: the smallest number holding 99 % of the
        eigenvalue sum (active subspace, PCA) or 2 (PLS), at most 10 and at most the
        number of features.
    kernel : sklearn Kernel, optional
        Kernel on the reduced coordinates; default
        ``ConstantKernel * RBF(anisotropic) + WhiteKernel``.
    alpha : float
        Jitter added to the kernel diagonal (scaled-target units).
    n_restarts_optimizer : int
        Restarts of the marginal-likelihood optimisation (scikit-learn's).
    v_max : float, optional
        Top of the analysed speed range [deck units]: ``NaN`` targets are censored
        observations ``V > v_max``. Without it, ``NaN`` targets are refused.
    n_censor_iter : int
        Imputation passes for censored targets.
    out_of_domain : {"warn", "raise", "ignore"}
        What to do with prediction inputs outside the training box.
    domain_tol : float
        The box is ``[min - tol*range, max + tol*range]`` per feature.
    random_state : int, RandomState or None
        Seed of the optimiser restarts.

    Attributes
    ----------
    x_mean_, x_scale_ : ndarray (n_features,)
        Input scaling.
    y_mean_, y_scale_ : float
        Output scaling.
    projection_ : ndarray (n_features, n_components) or None
        ``W`` of the reduction (``None``: no reduction).
    eigenvalues_ : ndarray or None
        Active-subspace or PCA eigenvalues (sorted, descending).
    gp_ : GaussianProcessRegressor
        The fitted GP on the reduced, scaled coordinates.
    censored_ : ndarray of bool
        Which training targets were censored.
    """

    def __init__(
        self,
        *,
        reduction: str | None = None,
        n_components: int | None = None,
        kernel: Kernel | None = None,
        alpha: float = 1e-8,
        n_restarts_optimizer: int = 0,
        v_max: float | None = None,
        n_censor_iter: int = 2,
        out_of_domain: str = "warn",
        domain_tol: float = 0.1,
        random_state: Any = None,
    ) -> None:
        self.reduction = reduction
        self.n_components = n_components
        self.kernel = kernel
        self.alpha = alpha
        self.n_restarts_optimizer = n_restarts_optimizer
        self.v_max = v_max
        self.n_censor_iter = n_censor_iter
        self.out_of_domain = out_of_domain
        self.domain_tol = domain_tol
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def fit(self, X: ArrayLike, y: ArrayLike, gradients: ArrayLike | None = None
            ) -> FlutterGPRegressor:
        """Fit the scaling, the reduction and the GP.

        Parameters
        ----------
        X : array_like (n_runs, n_features)
            Run features.
        y : array_like (n_runs,)
            Flutter speeds [deck units]; ``NaN`` = no flutter below ``v_max``.
        gradients : array_like (n_runs, n_features), optional
            ``dV_f / dfeature`` at the training runs (e.g. the solver's analytic
            sensitivities) for ``reduction="active_subspace"``; default: gradients of
            a pilot GP.

        Returns
        -------
        self
        """
        if self.reduction not in _REDUCTIONS:
            raise InputError(f"reduction must be one of {_REDUCTIONS}, got {self.reduction!r}")
        check_domain_option(self.out_of_domain)
        if self.n_components is not None and (int(self.n_components) != self.n_components
                                              or self.n_components < 1):
            raise InputError(f"n_components must be an integer >= 1, got {self.n_components!r}")
        Xv, yv, Z, cens = scale_training_data(self, X, y, self.v_max)
        yw = yv.copy()
        if cens.any():
            yw[cens] = float(self.v_max)  # type: ignore[arg-type]
        self.y_mean_ = float(np.mean(yw))
        ys = float(np.std(yw))
        self.y_scale_ = ys if ys > 0 else 1.0
        yn = (yw - self.y_mean_) / self.y_scale_

        self.projection_, self.eigenvalues_ = self._fit_reduction(Z, yn, gradients)
        T = Z if self.projection_ is None else Z @ self.projection_
        k = T.shape[1]
        kern = default_kernel(k) if self.kernel is None else clone(self.kernel)
        gp = GaussianProcessRegressor(
            kernel=kern, alpha=self.alpha, normalize_y=False,
            n_restarts_optimizer=self.n_restarts_optimizer, random_state=self.random_state,
        )
        if cens.any():
            c = (float(self.v_max) - self.y_mean_) / self.y_scale_  # type: ignore[arg-type]
            # start: E[V | V > v_max] under the GP of the uncensored runs alone
            _quiet_fit(gp, T[~cens], yn[~cens])
            mu0, sd0 = gp.predict(T[cens], return_std=True)
            yn[cens] = truncated_normal_mean(mu0, np.maximum(sd0, 1e-9), c)
        _quiet_fit(gp, T, yn)
        if cens.any():
            for _ in range(int(self.n_censor_iter)):
                mu, sd = _loo(gp, yn)
                yn[cens] = truncated_normal_mean(mu[cens], np.maximum(sd[cens], 1e-9), c)
                _quiet_fit(gp, T, yn)
        self.gp_ = gp
        self.y_train_imputed_ = yn * self.y_scale_ + self.y_mean_
        self.domain_ = DomainBox(Xv, float(self.domain_tol))
        return self

    def _auto_k(self, eig: NDArray[np.float64] | None, d: int) -> int:
        if self.n_components is not None:
            if self.n_components > d:
                raise InputError(f"n_components = {self.n_components} exceeds the "
                                 f"{d} features")
            return int(self.n_components)
        if eig is None:
            return min(2, d)
        e = np.clip(eig, 0, None)
        frac = np.cumsum(e) / max(e.sum(), 1e-300)
        return min(int(np.searchsorted(frac, 0.99)) + 1, MAX_AUTO_COMPONENTS, d)

    def _fit_reduction(self, Z: NDArray[np.float64], yn: NDArray[np.float64],
                       gradients: ArrayLike | None
                       ) -> tuple[NDArray[np.float64] | None, NDArray[np.float64] | None]:
        n, d = Z.shape
        if gradients is not None and self.reduction != "active_subspace":
            raise InputError("gradients are used by reduction='active_subspace' only")
        if self.reduction is None:
            return None, None
        if self.reduction == "pca":
            cov = Z.T @ Z / n
            eig, vec = linalg.eigh(cov)
            eig, vec = eig[::-1], vec[:, ::-1]
            return vec[:, : self._auto_k(eig, d)].copy(), eig
        if self.reduction == "pls":
            k = self._auto_k(None, d)
            k = min(k, n - 1) if n > 1 else 1
            pls = PLSRegression(n_components=max(k, 1), scale=False).fit(Z, yn)
            W = np.asarray(pls.x_rotations_, dtype=float)
            W /= np.linalg.norm(W, axis=0, keepdims=True)
            return W, None
        # active subspace
        if gradients is not None:
            G = np.asarray(gradients, dtype=float)
            if G.shape != Z.shape:
                raise InputError(f"gradients has shape {G.shape}, expected {Z.shape} "
                                 "(one dV/dfeature row per training run)")
            if not np.all(np.isfinite(G)):
                raise InputError("gradients contain NaN or inf")
            G = G * self.x_scale_ / self.y_scale_  # chain rule into scaled coordinates
        else:
            pilot = GaussianProcessRegressor(
                kernel=default_kernel(d, isotropic=d > 20), alpha=self.alpha,
                random_state=self.random_state,
            )
            _quiet_fit(pilot, Z, yn)
            c, ls, _ = rbf_parts(pilot.kernel_)
            G = rbf_mean_gradient(Z, Z, pilot.alpha_, c, ls)
        C = G.T @ G / n
        eig, vec = linalg.eigh(C)
        eig, vec = eig[::-1], vec[:, ::-1]
        return vec[:, : self._auto_k(eig, d)].copy(), eig

    # ------------------------------------------------------------------ prediction
    def _reduced(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "gp_")
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        self.domain_.check(Xv, self.out_of_domain)
        Z = (Xv - self.x_mean_) / self.x_scale_
        return Z if self.projection_ is None else Z @ self.projection_

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Predictive mean (and standard deviation, incl. the fitted noise) [deck units]."""
        T = self._reduced(X)
        if return_std:
            mu, sd = self.gp_.predict(T, return_std=True)
            return mu * self.y_scale_ + self.y_mean_, sd * self.y_scale_
        return self.gp_.predict(T) * self.y_scale_ + self.y_mean_

    def predictive_mean_std(self, X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(mean, std)`` per row (protocol of ``reliability.distributions.from_predictive``)."""
        mu, sd = self.predict(X, return_std=True)
        return mu, sd

    def predictive_distribution(self, X: ArrayLike, scale: float = 1.0) -> NormalMixture:
        """Population flutter-speed distribution over the rows of ``X`` (speeds / ``scale``)."""
        mu, sd = self.predictive_mean_std(X)
        sd = np.maximum(sd, 1e-9 * np.maximum(np.abs(mu), 1.0))
        return NormalMixture(mu / scale, sd / scale)

    def predict_gradient(self, X: ArrayLike) -> NDArray[np.float64]:
        """``d mean / d X`` (n_rows, n_features) [deck units per feature unit]."""
        T = self._reduced(X)
        c, ls, _ = rbf_parts(self.gp_.kernel_)
        gt = rbf_mean_gradient(T, self.gp_.X_train_, self.gp_.alpha_, c, ls)
        gz = gt if self.projection_ is None else gt @ self.projection_.T
        return np.asarray(gz * self.y_scale_ / self.x_scale_, dtype=float)

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.regressor_tags.poor_score = True  # censoring/jitter defaults, tiny check data
        return tags


def _quiet_fit(gp: GaussianProcessRegressor, T: NDArray[np.float64],
               yn: NDArray[np.float64]) -> None:
    """Fit, silencing scikit-learn's ConvergenceWarnings.

    With an anisotropic kernel, length scales of inputs the target does not depend on
    run to their upper bound by design (automatic relevance determination); the
    warning about it would fire on nearly every fit.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(T, yn)


def _loo(gp: GaussianProcessRegressor, yn: NDArray[np.float64]
         ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Leave-one-out predictive mean and std of a fitted GP (Rasmussen & Williams 5.12)."""
    L = gp.L_
    Kinv = linalg.cho_solve((L, True), np.eye(L.shape[0]))
    dinv = np.diag(Kinv)
    alpha = Kinv @ yn
    return yn - alpha / dinv, np.sqrt(1.0 / dinv)
