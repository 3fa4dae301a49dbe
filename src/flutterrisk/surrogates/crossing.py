"""Flutter speed of a "hump" mechanism: a soft crossing that can disappear.

A hump mode's damping ``g(V)`` rises to a peak ``g_max`` at a speed ``V_p`` and falls
again. When ``g_max > 0`` it crosses zero at ``V_f ~ V_p - sqrt(g_max / kappa)``
(``kappa`` the curvature of the hump); when ``g_max < 0`` the mechanism has no crossing
at all. As the structure varies, ``V_f`` therefore has a square-root singularity at the
edge of the region where the mechanism exists, and a plain regression of ``V_f`` on the
features (censoring the runs without a crossing at ``v_max``) smooths a jump: on
tail-gen 2's torsion-rudder mechanism (no crossing below 2.6 V_D in 19 % of the runs)
that gave a negative held-out Q^2.

:class:`HumpCrossingRegressor` regresses instead the smooth latent
``w = -(V_p - V_f)^2`` (proportional to ``-g_max / kappa``), Gaussian under the base
regressor: ``w < 0`` is a crossing at ``V_p - sqrt(-w)``, ``w >= 0`` none. A run without
a crossing below ``v_max`` is the censored observation ``w > g(v_max)`` (``0`` when
``v_max >= V_p``). The peak speed ``V_p`` is chosen by K-fold cross-validated
predictive log-likelihood of the observed speeds (with the Jacobian ``2 (V_p - V)``, so
that the candidates and the untransformed model ``V_p = inf`` are compared on the same
scale); a mechanism without a hump keeps ``V_p = inf`` (the identity). The predictive
distribution of ``V_f`` has an atom at ``+inf`` of mass ``P(w >= g(v_max))``.

A third candidate, the **hurdle**, is offered when some runs have no crossing: the
speed of the runs that cross (untransformed) and a logistic classifier of "crosses at
all" (atom ``1 - pi(x)`` at ``+inf``). It wins when the missing crossings are not tied
to the speed, as for tail-gen 2's bending-torsion mechanism (21 of 2000 runs without a
bending-torsion crossing, every one of them torsion-rudder critical at 365-382 m/s):
censoring those at ``v_max`` puts a jump the linear model cannot follow into the
fit (held-out Q^2 0.41), the hump latent bends a response that is linear (Q^2 0.91),
the hurdle keeps it (0.997).

Written here because no library offers it: a Tobit model of a transformed target with
a data-chosen transform (a profile over a Box-Cox-like family) is a few lines on top of
any regressor with ``predict(X, return_std=True)``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data

from flutterrisk.errors import InputError
from flutterrisk.surrogates._common import DomainBox, check_domain_option, check_targets
from flutterrisk.surrogates.predictive import (
    PopulationMinOfNormals,
    crossing_transform,
    speed_of_latent,
)

#: candidate peaks: largest observed speed + factor x their standard deviation
PEAK_FACTORS = (0.05, 0.15, 0.3, 0.6, 1.0, 2.0, 4.0, 8.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def _default_base() -> Any:
    from flutterrisk.surrogates.linear import LinearFlutterRegressor

    return LinearFlutterRegressor()


class HumpCrossingRegressor(RegressorMixin, BaseEstimator):
    """Flutter speed of a mechanism whose crossing may disappear (scikit-learn estimator).

    Parameters
    ----------
    base : regressor, optional
        Regressor of the latent ``w`` with ``predict(X, return_std=True)`` and a
        ``v_max`` (censoring level) parameter; cloned. Default
        :class:`~flutterrisk.surrogates.linear.LinearFlutterRegressor`.
    peak : "auto", float or None
        ``V_p`` [speed units]: ``"auto"`` chooses among ``inf`` (no transform) and the
        largest observed speed plus :data:`PEAK_FACTORS` times the speeds' standard
        deviation by ``cv``-fold predictive log-likelihood; a float fixes it (above
        every observed speed); ``None`` means no transform.
    v_max : float, optional
        Top of the analysed speed range: ``NaN`` targets mean no crossing below it.
    cv : int
        Folds of the choice of ``peak`` (>= 2).
    out_of_domain : {"warn", "raise", "ignore"}
        Prediction inputs outside the training box (checked by the base).
    domain_tol : float
        Relative margin of the training box.
    random_state : int, RandomState or None
        Seed of the folds (and of the base, if it has one).

    Attributes
    ----------
    model_form_ : str
        The chosen candidate: ``"none"`` (the speed itself, censored above ``v_max``),
        ``"hurdle"`` (the speed of the runs with a crossing, and a logistic classifier
        of "crosses at all"; offered when some runs have no crossing), or the peak
        speed of the hump latent.
    peak_ : float
        Chosen ``V_p`` (``inf``: no transform).
    hurdle_ : bool
    classifier_ : fitted classifier or None
        The hurdle's ``P(crossing | x)``.
    censor_level_ : float
        ``g(v_max)`` in latent units (NaN without ``v_max``).
    expert_ : fitted base regressor of the latent.
    cv_scores_ : dict
        Candidate label -> mean held-out log-likelihood per run.
    """

    def __init__(self, base: Any = None, *, peak: Any = "auto", v_max: float | None = None,
                 cv: int = 5, out_of_domain: str = "warn", domain_tol: float = 0.1,
                 random_state: Any = None) -> None:
        self.base = base
        self.peak = peak
        self.v_max = v_max
        self.cv = cv
        self.out_of_domain = out_of_domain
        self.domain_tol = domain_tol
        self.random_state = random_state

    # ------------------------------------------------------------------ fitting
    def _candidates(self, y: NDArray[np.float64]) -> list[tuple[str, float, bool]]:
        """``(label, peak, hurdle)`` of each candidate model."""
        fin = y[np.isfinite(y)]
        cens = bool(np.isnan(y).any())
        plain = [("none", math.inf, False)] + ([("hurdle", math.inf, True)] if cens else [])
        if self.peak is None:
            return plain
        if isinstance(self.peak, str):
            if self.peak != "auto":
                raise InputError(f"peak must be 'auto', a speed or None, got {self.peak!r}")
            top, sd = float(fin.max()), float(fin.std())
            if not sd > 0:
                return plain
            return plain + [(f"{top + f * sd:.6g}", top + f * sd, False) for f in PEAK_FACTORS]
        p = float(self.peak)
        if not math.isfinite(p) or p <= float(fin.max()):
            raise InputError(f"peak = {self.peak!r} must be a finite speed above every "
                             f"observed flutter speed (largest {float(fin.max()):.6g})")
        return [(f"{p:.6g}", p, False)]

    def _latent_targets(self, y: NDArray[np.float64], p: float
                        ) -> tuple[NDArray[np.float64], float | None]:
        """``(w, censor level)`` of the speeds for peak ``p``."""
        if math.isinf(p):
            return y.copy(), self.v_max
        w = np.where(np.isnan(y), np.nan, -np.square(p - y))
        c = None if self.v_max is None else float(
            crossing_transform(np.asarray([float(self.v_max)]), np.asarray([p]))[0, 0])
        return w, c

    def _fit_base(self, X: NDArray[np.float64], w: NDArray[np.float64], c: float | None,
                  seed: int) -> Any:
        est = clone(_default_base() if self.base is None else self.base)
        params = est.get_params()
        upd: dict[str, Any] = {"v_max": c}
        if "out_of_domain" in params:
            upd["out_of_domain"] = "ignore"  # checked here, once
        if "random_state" in params and params["random_state"] is None:
            upd["random_state"] = seed
        return est.set_params(**upd).fit(X, w)

    def _score(self, est: Any, clf: Any, X: NDArray[np.float64], y: NDArray[np.float64],
               p: float, c: float | None) -> float:
        """Sum of held-out log-likelihoods of the speeds ``y`` (NaN: no crossing)."""
        mu, sd = est.predict(X, return_std=True)
        sd = np.maximum(sd, 1e-300)
        obs = np.isfinite(y)
        tot = 0.0
        lpi = np.zeros(y.size)
        l1pi = np.full(y.size, -np.inf)
        if clf is not None:
            lp = clf.predict_log_proba(X)
            cols = list(clf.classes_)
            lpi = lp[:, cols.index(1)] if 1 in cols else np.full(y.size, -np.inf)
            l1pi = lp[:, cols.index(0)] if 0 in cols else np.full(y.size, -np.inf)
        if obs.any():
            g = crossing_transform(y[obs], np.asarray([p]))[:, 0]
            z = (g - mu[obs]) / sd[obs]
            jac = np.ones(int(obs.sum())) if math.isinf(p) else 2.0 * (p - y[obs])
            tot += float(np.sum(-0.5 * z * z - np.log(sd[obs]) - _LOG_SQRT_2PI + np.log(jac)
                                + lpi[obs]))
        if (~obs).any():
            if clf is not None:
                tot += float(np.sum(l1pi[~obs]))
            elif c is not None:
                tot += float(np.sum(special.log_ndtr((mu[~obs] - c) / sd[~obs])))
        return tot

    def _fit_hurdle(self, X: NDArray[np.float64], y: NDArray[np.float64], seed: int
                    ) -> tuple[Any, Any]:
        """Base on the runs with a crossing, classifier of "crosses at all"."""
        from sklearn.linear_model import LogisticRegression
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler

        obs = np.isfinite(y)
        est = self._fit_base(X[obs], y[obs], None, seed)
        clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=5000))
        return est, clf.fit(X, obs.astype(int))

    def fit(self, X: ArrayLike, y: ArrayLike) -> HumpCrossingRegressor:
        """Choose the peak, fit the latent regression.

        Parameters
        ----------
        X : array_like (n_runs, n_features)
        y : array_like (n_runs,)
            The mechanism's flutter speeds; ``NaN``: no crossing below ``v_max``.
        """
        check_domain_option(self.out_of_domain)
        Xv = validate_data(self, X, dtype=np.float64, ensure_min_samples=2)
        yv = check_targets(y, Xv.shape[0], self.v_max)
        if yv.ndim != 1:
            raise InputError(f"y must be one-dimensional, got shape {yv.shape}")
        if int(self.cv) != self.cv or self.cv < 2:
            raise InputError(f"cv must be an integer >= 2, got {self.cv!r}")
        rs = check_random_state(self.random_state)
        seed = int(rs.randint(np.iinfo(np.int32).max))
        cands = self._candidates(yv)
        n = yv.size
        self.cv_scores_: dict[str, float] = {}
        best = cands[0]
        if len(cands) > 1:
            k = min(int(self.cv), n)
            folds = np.array_split(rs.permutation(n), k)
            for cand in cands:
                label, p, hurdle = cand
                w, c = self._latent_targets(yv, p)
                tot = 0.0
                for f in folds:
                    tr = np.setdiff1d(np.arange(n), f)
                    obs_tr = np.isfinite(w[tr])
                    if obs_tr.sum() < 2 or (hurdle and obs_tr.all()):
                        tot = -math.inf
                        break
                    if hurdle:
                        est, clf = self._fit_hurdle(Xv[tr], yv[tr], seed)
                    else:
                        est, clf = self._fit_base(Xv[tr], w[tr], c, seed), None
                    tot += self._score(est, clf, Xv[f], yv[f], p, c)
                self.cv_scores_[label] = tot / n
            best = max(cands, key=lambda q: self.cv_scores_[q[0]])
        self.model_form_, self.peak_, self.hurdle_ = best[0], float(best[1]), bool(best[2])
        w, c = self._latent_targets(yv, self.peak_)
        if self.hurdle_:
            self.censor_level_ = float("nan")
            self.expert_, self.classifier_ = self._fit_hurdle(Xv, yv, seed)
        else:
            self.censor_level_ = float("nan") if c is None else float(c)
            self.expert_, self.classifier_ = self._fit_base(Xv, w, c, seed), None
        self.domain_ = DomainBox(Xv, float(self.domain_tol))
        return self

    # ------------------------------------------------------------------ prediction
    def _inputs(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "expert_")
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        self.domain_.check(Xv, self.out_of_domain)
        return np.asarray(Xv)

    def latent_predictions(self, X: ArrayLike) -> tuple[NDArray[np.float64],
                                                        NDArray[np.float64]]:
        """Predictive mean and std of the latent ``w`` per row (speeds if ``peak_`` is inf)."""
        Xv = self._inputs(X)  # checks fitted-ness before expert_ is read
        mu, sd = self.expert_.predict(Xv, return_std=True)
        return np.asarray(mu, float), np.maximum(np.asarray(sd, float), 1e-300)

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Point prediction: the median flutter speed, capped at the peak ``peak_``.

        Where a crossing is less likely than not (latent median ``>= 0``) the median is
        "no crossing"; the point prediction is then the peak, the supremum of the
        mechanism's crossing speeds (so it stays finite and is the limit of the median
        as the hump stops reaching zero). :meth:`crossing_probability` says where that
        is the case and :meth:`predictive_distribution` is the exact distribution.
        ``return_std``: the delta-method standard deviation ``s_w / |dw/dV|`` at the
        median (at least ``sqrt(s_w)``, its value one latent standard deviation below
        the peak).
        """
        if not return_std:
            Xv = self._inputs(X)
            mean = np.asarray(self.expert_.predict(Xv), float)  # no std: the cheap path
            if math.isinf(self.peak_):
                return mean
            return np.minimum(speed_of_latent(mean, self.peak_), self.peak_)
        mu, sd = self.latent_predictions(X)
        if math.isinf(self.peak_):
            return mu, sd
        med = np.minimum(speed_of_latent(mu, self.peak_), self.peak_)
        s = sd / (2.0 * np.sqrt(np.maximum(-mu, sd)))
        return med, s

    def predictive_mean_std(self, X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(point prediction, delta-method std)`` per row: :meth:`predict` with
        ``return_std`` (the :class:`~flutterrisk.reliability.distributions.PredictiveModel`
        protocol); the exact distribution is :meth:`predictive_distribution`."""
        out = self.predict(X, return_std=True)
        return out[0], out[1]

    def hurdle_probability(self, X: ArrayLike) -> NDArray[np.float64]:
        """``pi(x)``: the hurdle classifier's probability of a crossing (1 if none)."""
        check_is_fitted(self, "expert_")
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        if self.classifier_ is None:
            return np.ones(Xv.shape[0])
        cols = list(self.classifier_.classes_)
        return np.asarray(self.classifier_.predict_proba(Xv)[:, cols.index(1)])

    def crossing_probability(self, X: ArrayLike) -> NDArray[np.float64]:
        """``P(the mechanism crosses below v_max)`` per row (1 without a hump, a hurdle
        and v_max)."""
        mu, sd = self.latent_predictions(X)
        if self.hurdle_:
            pi = self.hurdle_probability(X)
            if self.v_max is None:
                return pi
            return np.asarray(pi * special.ndtr((float(self.v_max) - mu) / sd))
        c = self.censor_level_
        if not math.isfinite(c):
            return np.ones_like(mu)
        return np.asarray(special.ndtr((c - mu) / sd))

    def predictive_distribution(self, X: ArrayLike, scale: float = 1.0
                                ) -> PopulationMinOfNormals:
        """Population distribution of ``V_f / scale`` over the rows of ``X``."""
        mu, sd = self.latent_predictions(X)
        p = self.peak_
        if math.isinf(p):
            pi = self.hurdle_probability(X)[:, None] if self.hurdle_ else None
            return PopulationMinOfNormals(mu / scale, sd / scale, cross_prob=pi)
        # w = -(p - V)^2 and V/scale: w/scale^2 = -(p/scale - V/scale)^2
        return PopulationMinOfNormals(mu / scale**2, sd / scale**2, peaks=[p / scale])

    def __sklearn_tags__(self) -> Any:
        tags = super().__sklearn_tags__()
        tags.regressor_tags.poor_score = True
        return tags


__all__ = ["PEAK_FACTORS", "HumpCrossingRegressor"]
