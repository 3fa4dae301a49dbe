"""Mechanism-aware surrogates: min of experts and mixture of experts.

The critical flutter speed of a variant is the lower of its mechanisms' speeds,
``V_f = min(V_1, V_2)`` (METHOD.md section 6). A single GP of ``V_f`` must smooth the
kink where the critical mechanism switches and smears the narrow mechanism's peak;
the two models here keep it.

:class:`MinOfExpertsGP`
    One GP per mechanism on that mechanism's own (lowest) flutter speed, the targets
    ``y[:, k]`` (the run store's ``class_flutter_speed``). Prediction: ``V_f`` is the
    min of the experts' independent Gaussians, its CDF ``1 - (1 - F_1)(1 - F_2)``
    (:class:`~flutterrisk.surrogates.predictive.PopulationMinOfNormals`); the mechanism
    is the argmin. Censoring: a mechanism with no crossing below ``v_max`` in a run
    (``NaN`` in its column) is known only to be ``> v_max`` and enters its expert as a
    censored observation (see :class:`~flutterrisk.surrogates.gp.FlutterGPRegressor`).

:class:`MixtureOfExpertsGP`
    A classifier of the critical mechanism plus one GP per mechanism; the predictive
    distribution is the class-probability-weighted mixture
    ``sum_k p_k(x) N(mu_k(x), s_k(x)^2)``. Fitted either on per-mechanism speeds
    (2-D ``y``; the critical class is the argmin) or on the critical speed with the
    class labels (1-D ``y`` and ``mechanism=``; each expert then learns the critical
    speed of the runs of its class, and runs without flutter below ``v_max`` enter
    every expert as censored and the classifier not at all).

Both follow the scikit-learn estimator contract; with a 1-D ``y`` and no labels they
reduce to a single GP (one class), which is what the generic estimator checks see.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special
from sklearn.base import BaseEstimator, RegressorMixin, clone
from sklearn.linear_model import LogisticRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.utils import check_random_state
from sklearn.utils.validation import check_is_fitted, validate_data

from flutterrisk.errors import InputError
from flutterrisk.reliability.distributions import NormalMixture
from flutterrisk.surrogates._common import DomainBox, check_domain_option
from flutterrisk.surrogates.gp import FlutterGPRegressor
from flutterrisk.surrogates.predictive import (
    PopulationMinOfNormals,
    clark_min_moments,
    crossing_transform,
    speed_of_latent,
)

_GH_T, _GH_W = np.polynomial.hermite.hermgauss(48)


def _class_names(names: ArrayLike | None, k: int) -> NDArray[Any]:
    if names is None:
        return np.array([str(i) for i in range(k)], dtype=object)
    out = np.asarray(names, dtype=object).reshape(-1)
    if out.size != k:
        raise InputError(f"class_names has {out.size} entries for {k} target columns")
    if len(set(out.tolist())) != k:
        raise InputError(f"class_names must be distinct, got {list(out)}")
    return out


class _ExpertsBase(RegressorMixin, BaseEstimator):
    expert: Any
    v_max: float | None
    out_of_domain: str
    domain_tol: float
    random_state: Any

    def _make_expert(self, seed: int) -> Any:
        base = FlutterGPRegressor() if self.expert is None else self.expert
        est = clone(base)
        params = est.get_params()
        upd: dict[str, Any] = {}
        if "v_max" in params and params["v_max"] is None:
            upd["v_max"] = self.v_max
        if "out_of_domain" in params:
            upd["out_of_domain"] = "ignore"  # checked once here
        if "random_state" in params and params["random_state"] is None:
            upd["random_state"] = seed
        return est.set_params(**upd)

    def _fit_experts(self, X: NDArray[np.float64], Y: NDArray[np.float64],
                     rows: list[NDArray[np.bool_]]) -> None:
        rs = check_random_state(self.random_state)
        self.experts_ = []
        for k in range(Y.shape[1]):
            sel = rows[k]
            yk = Y[sel, k]
            if not np.isfinite(yk).any():
                raise InputError(
                    f"mechanism class {self.classes_[k]!r} never flutters below v_max in the "
                    "training runs: its expert has nothing to learn (drop the class or add runs)"
                )
            if np.isnan(yk).any() and self.v_max is None:
                raise InputError(
                    f"mechanism class {self.classes_[k]!r} has {int(np.isnan(yk).sum())} runs "
                    "without flutter (NaN); set v_max so they count as censored 'V > v_max'"
                )
            seed = int(rs.randint(np.iinfo(np.int32).max))
            self.experts_.append(self._make_expert(seed).fit(X[sel], yk))

    def _check_X(self, X: ArrayLike) -> NDArray[np.float64]:
        check_is_fitted(self, "experts_")
        Xv = validate_data(self, X, dtype=np.float64, reset=False)
        self.domain_.check(Xv, self.out_of_domain)
        return np.asarray(Xv)

    def expert_predictions(self, X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each expert's predictive mean and std, arrays (n_rows, n_classes) [deck units].

        For a hump expert (:class:`~flutterrisk.surrogates.crossing.HumpCrossingRegressor`)
        its point prediction (median capped at its peak) and delta-method std.
        """
        Xv = self._check_X(X)
        out = [e.predict(Xv, return_std=True) for e in self.experts_]
        mu = np.column_stack([o[0] for o in out])
        sd = np.column_stack([o[1] for o in out])
        with np.errstate(invalid="ignore"):
            return mu, np.maximum(sd, 1e-9 * np.maximum(np.abs(mu), 1.0))

    @property
    def peaks_(self) -> NDArray[np.float64]:
        """Peak speed of each expert's hump latent (``inf``: a plain normal expert)."""
        check_is_fitted(self, "experts_")
        return np.array([float(getattr(e, "peak_", np.inf)) for e in self.experts_])

    def expert_latents(self, X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                    NDArray[np.float64], NDArray[np.float64]]:
        """``(mu, sd, peaks, pi)``: each expert's Gaussian (on its hump latent, or on the
        speed where ``peaks`` is inf) and its hurdle probability of a crossing, arrays
        (n_rows, n_classes), (n_classes,) and (n_rows, n_classes)."""
        Xv = self._check_X(X)
        peaks = self.peaks_
        mus, sds, pis = [], [], []
        for e in self.experts_:
            if hasattr(e, "latent_predictions"):
                m, s = e.latent_predictions(Xv)
                pis.append(e.hurdle_probability(Xv))
            else:
                m, s = e.predict(Xv, return_std=True)
                pis.append(np.ones(Xv.shape[0]))
            mus.append(np.asarray(m, float))
            sds.append(np.asarray(s, float))
        mu, sd = np.column_stack(mus), np.column_stack(sds)
        return (mu, np.maximum(sd, 1e-9 * np.maximum(np.abs(mu), 1.0)), peaks,
                np.column_stack(pis))

    def _plain_experts(self) -> bool:
        return bool(np.all(np.isinf(self.peaks_))) and not any(
            getattr(e, "hurdle_", False) for e in self.experts_)

    def predictive_mean_std(self, X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(mean, std)`` per row (``reliability.distributions.from_predictive`` protocol).

        Moments of the model's own predictive distribution; the full (non-Gaussian)
        distribution is :meth:`predictive_distribution`.
        """
        out = self.predict(X, return_std=True)
        return out[0], out[1]

    def predict_mechanism(self, X: ArrayLike) -> NDArray[Any]:
        """Most probable critical mechanism class per row."""
        p = self.predict_mechanism_proba(X)
        return np.asarray(self.classes_[np.argmax(p, axis=1)], dtype=object)


class MinOfExpertsGP(_ExpertsBase):
    """Min of per-mechanism GP experts (scikit-learn estimator).

    Parameters
    ----------
    expert : estimator, optional
        Regressor with ``predict(X, return_std=True)`` cloned once per mechanism;
        default :class:`FlutterGPRegressor`. Its ``v_max`` and ``random_state`` are
        filled from this estimator's when unset.
    v_max : float, optional
        Top of the analysed speed range: ``NaN`` targets are censored ``V > v_max``.
    out_of_domain : {"warn", "raise", "ignore"}
        Prediction inputs outside the training box.
    domain_tol : float
        Relative margin of the training box.
    random_state : int, RandomState or None
        Seeds of the experts.

    Attributes
    ----------
    classes_ : ndarray of str
        Mechanism classes, one per column of ``y``.
    experts_ : list of fitted estimators
    """

    def __init__(self, expert: Any = None, *, v_max: float | None = None,
                 out_of_domain: str = "warn", domain_tol: float = 0.1,
                 random_state: Any = None) -> None:
        self.expert = expert
        self.v_max = v_max
        self.out_of_domain = out_of_domain
        self.domain_tol = domain_tol
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike, class_names: ArrayLike | None = None
            ) -> MinOfExpertsGP:
        """Fit one expert per column of ``y``.

        Parameters
        ----------
        X : array_like (n_runs, n_features)
        y : array_like (n_runs, n_classes) or (n_runs,)
            Each mechanism's own flutter speed [deck units], ``NaN`` = no crossing of
            that mechanism below ``v_max``. 1-D: a single mechanism.
        class_names : sequence of str, optional
            Names of the columns (the store's mechanism classes).
        """
        check_domain_option(self.out_of_domain)
        Xv = validate_data(self, X, dtype=np.float64, ensure_min_samples=2)
        if y is None:
            raise InputError(f"{type(self).__name__} requires y to be passed, but the target "
                             "y is None")
        Y = np.asarray(y, dtype=float)
        if Y.ndim == 1:
            Y = Y[:, None]
        if Y.ndim != 2 or Y.shape[0] != Xv.shape[0]:
            raise InputError(f"y must have shape (n_runs, n_classes) with n_runs = "
                             f"{Xv.shape[0]}, got {np.shape(y)}")
        if np.any(np.isinf(Y)):
            raise InputError("Input y contains infinity: use NaN for 'no flutter below v_max'")
        self.classes_ = _class_names(class_names, Y.shape[1])
        self._fit_experts(Xv, Y, [np.ones(Y.shape[0], bool)] * Y.shape[1])
        self.domain_ = DomainBox(Xv, float(self.domain_tol))
        return self

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean of ``min_k V_k`` (and its std), Clark's closed form [deck units].

        With hump experts: the min of the experts' point predictions (medians, capped
        at their peaks) and the delta-method std of the expert that gives it; the exact
        distribution is :meth:`predictive_distribution`.
        """
        if self._plain_experts():
            mu, sd = self.expert_predictions(X)
            m, s = clark_min_moments(mu, sd)
            return (m, s) if return_std else m
        if not return_std:
            Xv = self._check_X(X)
            return np.min(np.column_stack([e.predict(Xv) for e in self.experts_]), axis=1)
        med, sdv = self.expert_predictions(X)
        k = np.argmin(med, axis=1)
        rows = np.arange(med.shape[0])
        return med[rows, k], sdv[rows, k]

    def predict_mechanism_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """``P(mechanism k is the critical one)`` per row, (n_rows, n_classes).

        ``int f_k(v) prod_{j != k} sf_j(v) dv`` by 48-point Gauss-Hermite quadrature
        (for two mechanisms: ``Phi((mu_2 - mu_1)/sqrt(s_1^2 + s_2^2))``).
        """
        if not self._plain_experts():
            return self._mechanism_proba_latent(X)
        mu, sd = self.expert_predictions(X)
        K = mu.shape[1]
        if K == 1:
            return np.ones((mu.shape[0], 1))
        P = np.empty_like(mu)
        for k in range(K):
            v = mu[:, k, None] + math.sqrt(2.0) * sd[:, k, None] * _GH_T[None, :]  # (n, q)
            lsf = np.zeros_like(v)
            for j in range(K):
                if j != k:
                    lsf += special.log_ndtr((mu[:, j, None] - v) / sd[:, j, None])
            P[:, k] = np.exp(lsf) @ _GH_W / math.sqrt(math.pi)
        return P / P.sum(axis=1, keepdims=True)

    def _mechanism_proba_latent(self, X: ArrayLike) -> NDArray[np.float64]:
        """``P(k critical) = E_{w_k}[1(k crosses) prod_{j != k} sf_j(V_k)]`` by 64-point
        Gauss-Legendre quadrature on the probability scale of each ``w_k`` (the indicator
        of a crossing makes the integrand jump, which Gauss-Hermite handles badly).
        Rows where no mechanism crosses get the class whose crossing is most likely."""
        mu, sd, peaks, pi = self.expert_latents(X)
        n, K = mu.shape
        if K == 1:
            return np.ones((n, 1))
        u, wq = np.polynomial.legendre.leggauss(64)
        u, wq = 0.5 * (u + 1.0), 0.5 * wq
        q = special.ndtri(u)  # (Q,)
        P = np.zeros((n, K))
        for k in range(K):
            w = mu[:, k, None] + sd[:, k, None] * q[None, :]  # (n, Q)
            v = speed_of_latent(w, float(peaks[k]))
            if self.v_max is not None:
                v = np.where(v <= self.v_max, v, np.inf)
            lsf = np.zeros_like(w)
            for j in range(K):
                if j != k:
                    g = crossing_transform(v, peaks[j:j + 1])[..., 0]
                    g = np.where(np.isfinite(v), g, np.inf)
                    sf = special.ndtr((mu[:, j, None] - g) / sd[:, j, None])
                    lsf += np.log(np.maximum(1.0 - pi[:, j, None] + pi[:, j, None] * sf,
                                             1e-300))
            P[:, k] = pi[:, k] * (np.where(np.isfinite(v), np.exp(lsf), 0.0) @ wq)
        tot = P.sum(axis=1, keepdims=True)
        none = tot[:, 0] <= 1e-300
        if none.any():
            cross = pi * np.column_stack([special.ndtr(-mu[:, k] / sd[:, k])
                                          if np.isfinite(peaks[k]) else np.ones(n)
                                          for k in range(K)])
            P[none] = np.eye(K)[np.argmax(cross[none], axis=1)]
            tot = P.sum(axis=1, keepdims=True)
        return P / tot

    def predictive_distribution(self, X: ArrayLike, scale: float = 1.0
                                ) -> PopulationMinOfNormals:
        """Population distribution of ``V_f / scale`` over the rows of ``X``."""
        mu, sd, peaks, pi = self.expert_latents(X)
        if self._plain_experts():
            return PopulationMinOfNormals(mu / scale, sd / scale)
        # hump latents scale with the square of the speed: w / s^2 = -(p/s - V/s)^2
        f = np.where(np.isinf(peaks), scale, scale * scale)
        return PopulationMinOfNormals(mu / f, sd / f, peaks=peaks / scale, cross_prob=pi)


class MixtureOfExpertsGP(_ExpertsBase):
    """Classifier of the critical mechanism + one GP per mechanism (scikit-learn estimator).

    Parameters
    ----------
    expert : estimator, optional
        Regressor cloned per mechanism; default :class:`FlutterGPRegressor`.
    classifier : classifier, optional
        Probabilistic classifier of the critical mechanism (``predict_proba``);
        default ``StandardScaler + LogisticRegression``.
    v_max, out_of_domain, domain_tol, random_state
        As in :class:`MinOfExpertsGP`.

    Attributes
    ----------
    classes_ : ndarray of str
    experts_ : list of fitted estimators
    classifier_ : fitted classifier or None (a single class seen)
    """

    def __init__(self, expert: Any = None, classifier: Any = None, *,
                 v_max: float | None = None, out_of_domain: str = "warn",
                 domain_tol: float = 0.1, random_state: Any = None) -> None:
        self.expert = expert
        self.classifier = classifier
        self.v_max = v_max
        self.out_of_domain = out_of_domain
        self.domain_tol = domain_tol
        self.random_state = random_state

    def fit(self, X: ArrayLike, y: ArrayLike, mechanism: ArrayLike | None = None,
            class_names: ArrayLike | None = None) -> MixtureOfExpertsGP:
        """Fit the classifier and the experts.

        Parameters
        ----------
        X : array_like (n_runs, n_features)
        y : array_like (n_runs,) or (n_runs, n_classes)
            Critical flutter speed (with ``mechanism``), or each mechanism's own speed.
            ``NaN``: no flutter below ``v_max`` (censored).
        mechanism : array_like of str (n_runs,), optional
            Critical mechanism class of each run (1-D ``y`` only); empty or ignored
            where ``y`` is ``NaN``.
        class_names : sequence of str, optional
            Column names of a 2-D ``y``.
        """
        check_domain_option(self.out_of_domain)
        Xv = validate_data(self, X, dtype=np.float64, ensure_min_samples=2)
        if y is None:
            raise InputError(f"{type(self).__name__} requires y to be passed, but the target "
                             "y is None")
        Y = np.asarray(y, dtype=float)
        n = Xv.shape[0]
        if Y.ndim not in (1, 2) or Y.shape[0] != n:
            raise InputError(f"y must have shape (n_runs,) or (n_runs, n_classes) with "
                             f"n_runs = {n}, got {np.shape(y)}")
        if np.any(np.isinf(Y)):
            raise InputError("Input y contains infinity: use NaN for 'no flutter below v_max'")
        if Y.ndim == 2:
            if mechanism is not None:
                raise InputError("give mechanism labels only with a 1-D y (critical speed)")
            self.classes_ = _class_names(class_names, Y.shape[1])
            has = np.isfinite(Y).any(axis=1)
            label = np.full(n, -1)
            label[has] = np.nanargmin(np.where(has[:, None], Y, 0.0)[has], axis=1)
            rows = [np.ones(n, bool)] * Y.shape[1]
            Yk = Y
        else:
            fin = np.isfinite(Y)
            if mechanism is None:
                self.classes_ = np.array(["all"], dtype=object)
                label = np.where(fin, 0, -1)
            else:
                lab = np.asarray(mechanism, dtype=object).reshape(-1)
                if lab.size != n:
                    raise InputError(f"mechanism has {lab.size} labels for {n} runs")
                bad = fin & np.array([str(s) == "" for s in lab])
                if bad.any():
                    raise InputError(f"{int(bad.sum())} runs have a flutter speed but an empty "
                                     f"mechanism label (first: row {int(np.argmax(bad))})")
                self.classes_ = np.array(sorted({str(s) for s in lab[fin]}), dtype=object)
                index = {c: i for i, c in enumerate(self.classes_)}
                label = np.array([index[str(s)] if f else -1 for s, f in zip(lab, fin)])
            rows = [(label == k) | ~fin for k in range(self.classes_.size)]
            Yk = np.repeat(Y[:, None], self.classes_.size, axis=1)
        self._fit_experts(Xv, Yk, rows)
        lab_rows = label >= 0
        present = np.unique(label[lab_rows])
        if present.size >= 2:
            clf = (make_pipeline(StandardScaler(), LogisticRegression(max_iter=2000))
                   if self.classifier is None else clone(self.classifier))
            if "random_state" in clf.get_params() and clf.get_params()["random_state"] is None:
                seed = check_random_state(self.random_state).randint(2**31 - 1)
                clf.set_params(random_state=seed)
            self.classifier_ = clf.fit(Xv[lab_rows], label[lab_rows])
            self.single_class_ = -1
        else:
            self.classifier_ = None
            self.single_class_ = int(present[0]) if present.size else 0
        self.class_counts_ = np.bincount(label[lab_rows], minlength=self.classes_.size)
        self.domain_ = DomainBox(Xv, float(self.domain_tol))
        return self

    def predict_mechanism_proba(self, X: ArrayLike) -> NDArray[np.float64]:
        """Classifier probabilities of the critical mechanism, (n_rows, n_classes)."""
        Xv = self._check_X(X)
        P = np.zeros((Xv.shape[0], self.classes_.size))
        if self.classifier_ is None:
            P[:, self.single_class_] = 1.0
            return P
        P[:, np.asarray(self.classifier_.classes_, dtype=int)] = self.classifier_.predict_proba(Xv)
        return P

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean (and std) of the class-probability-weighted mixture [deck units]."""
        mu, sd = self.expert_predictions(X)
        P = self.predict_mechanism_proba(X)
        m = np.sum(P * mu, axis=1)
        if not return_std:
            return m
        v = np.sum(P * (sd * sd + mu * mu), axis=1) - m * m
        return m, np.sqrt(np.maximum(v, 0.0))

    def predictive_distribution(self, X: ArrayLike, scale: float = 1.0) -> NormalMixture:
        """Population distribution of ``V_f / scale``: mixture over rows and classes."""
        mu, sd = self.expert_predictions(X)
        P = self.predict_mechanism_proba(X)
        return NormalMixture((mu / scale).ravel(), (sd / scale).ravel(), P.ravel())


__all__ = ["MinOfExpertsGP", "MixtureOfExpertsGP"]
