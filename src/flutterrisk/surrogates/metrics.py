"""Validation metrics of a flutter-speed surrogate on held-out direct solves.

- mechanism classification accuracy;
- RMSE and ``Q^2 = 1 - sum (y - p)^2 / sum (y - ybar)^2`` per mechanism (on the held-out
  runs whose direct solve has that critical mechanism): of the model's prediction
  (``rmse``, ``q2``: includes mechanism misclassification) and, for the expert models,
  of that mechanism's own expert (``expert_rmse``, ``expert_q2``);
- Kolmogorov-Smirnov distance between the surrogate's population CDF of the flutter
  speed over the held-out inputs and the empirical CDF of their direct flutter speeds
  (runs without flutter below ``v_max`` count as ``+inf`` in the empirical CDF and the
  comparison is made below ``v_max``);
- the POF ``P[V_f <= m V_D]`` against the margin ``m`` by the surrogate and by direct
  Monte Carlo with its Wilson interval (:func:`pof_against_margin`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flutterrisk.errors import InputError
from flutterrisk.surrogates.protocols import MechanismClassifier


def q2(y: ArrayLike, p: ArrayLike) -> float:
    """Predictivity coefficient ``1 - SSE / SST`` (NaN for fewer than 2 values).

    Parameters
    ----------
    y : array_like
        The held-out values.
    p : array_like
        The predictions of them.

    Returns
    -------
    float
        ``Q^2`` (dimensionless).
    """
    yy, pp = np.asarray(y, float), np.asarray(p, float)
    if yy.size < 2:
        return float("nan")
    sst = float(np.sum((yy - yy.mean()) ** 2))
    return float(1.0 - np.sum((yy - pp) ** 2) / sst) if sst > 0 else float("nan")


def wilson_interval(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (95 % for ``z = 1.96``).

    Unlike the normal approximation it stays inside [0, 1] and is not empty at ``k = 0``
    (upper end ``z^2 / (n + z^2)``, about ``3.8 / n``): the bound a direct Monte Carlo
    without a single failure gives on a POF.

    Parameters
    ----------
    k : int
        Successes (0 <= k <= n).
    n : int
        Trials (> 0).
    z : float, optional
        Standard-normal quantile of the confidence level.

    Returns
    -------
    lower, upper : float
        The interval, in [0, 1], containing ``k / n``.
    """
    if n <= 0 or not 0 <= k <= n:
        raise InputError(f"Wilson interval needs 0 <= k <= n and n > 0, got k = {k}, n = {n}")
    p = k / n
    d = 1.0 + z * z / n
    c = (p + z * z / (2.0 * n)) / d
    h = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / d
    # exact at k = 0 and k = n (the rounding of c -+ h would put p a hair outside)
    lo = 0.0 if k == 0 else max(c - h, 0.0)
    hi = 1.0 if k == n else min(c + h, 1.0)
    return min(lo, p), max(hi, p)


@dataclass(frozen=True)
class MarginPof:
    """The POF at one margin by the surrogate and by direct Monte Carlo
    (:func:`pof_against_margin`).

    Attributes
    ----------
    margin : float
        The margin ``m`` (dimensionless with ``v_ref = V_D``; a speed [deck units] with
        ``v_ref = 1``).
    k : int
        Direct runs with ``V_f <= m v_ref``.
    n : int
        Direct runs (censored ones included).
    direct : float
        ``k / n``.
    ci95 : tuple of float
        Its 95 % Wilson interval (:func:`wilson_interval`).
    surrogate : float
        ``P[V_f <= m v_ref]`` of the surrogate's population.
    """

    margin: float
    k: int
    n: int
    direct: float
    ci95: tuple[float, float]
    surrogate: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``ci95`` a list)."""
        return {"margin": self.margin, "k": self.k, "n": self.n, "direct": self.direct,
                "ci95": list(self.ci95), "surrogate": self.surrogate}


def pof_against_margin(dist: Any, y: ArrayLike, margins: ArrayLike, v_ref: float = 1.0
                       ) -> list[MarginPof]:
    """``P[V_f <= m v_ref]`` by the surrogate's population and by direct Monte Carlo.

    Parameters
    ----------
    dist : FlutterSpeedDistribution
        The surrogate's predictive population over the runs' inputs [deck units].
    y : array_like (n_runs,)
        Direct flutter speeds [deck units]; NaN: no flutter below ``v_max`` (a run that
        never fails below any margin considered, still counted in ``n``).
    margins : array_like
        Margins ``m`` (dimensionless with ``v_ref = V_D``; speeds [deck units] with
        ``v_ref = 1``).
    v_ref : float
        Reference speed [deck units], e.g. the dive speed ``V_D``.

    Returns
    -------
    list of MarginPof
        Per margin: ``margin``, ``k`` direct runs with ``V_f <= m v_ref`` of ``n``,
        ``direct`` = ``k / n``, ``ci95`` its Wilson interval and ``surrogate``.
    """
    yy = np.asarray(y, float)
    n = int(yy.size)
    fin = yy[np.isfinite(yy)]
    out = []
    for m in np.asarray(margins, float).ravel():
        k = int(np.sum(fin <= m * v_ref))
        out.append(MarginPof(margin=float(m), k=k, n=n, direct=k / n,
                             ci95=wilson_interval(k, n),
                             surrogate=float(np.exp(dist.logcdf(m * v_ref)))))
    return out


def ks_distance(dist: Any, y: ArrayLike, v_max: float | None = None) -> float:
    """``sup |F_surrogate - F_direct|`` over the held-out speeds (and below ``v_max``).

    Parameters
    ----------
    dist : distribution
        The surrogate's predictive distribution (with ``cdf``).
    y : array_like
        The held-out flutter speeds (non-finite: no flutter in range, counted in the
        empirical CDF's denominator).
    v_max : float, optional
        Only speeds up to it are compared.

    Returns
    -------
    float
        The Kolmogorov-Smirnov distance, at and just below each held-out speed.

    Raises
    ------
    InputError
        No finite held-out speed.
    """
    yy = np.asarray(y, float)
    fin = np.sort(yy[np.isfinite(yy)])
    if fin.size == 0:
        raise InputError("no finite held-out flutter speed to compare with")
    n = yy.size
    grid = fin if v_max is None else fin[fin <= v_max]
    F = np.asarray(dist.cdf(grid), float)
    hi = np.arange(1, grid.size + 1) / n  # empirical CDF at and just below each point
    lo = np.arange(0, grid.size) / n
    return float(max(np.max(np.abs(F - hi)), np.max(np.abs(F - lo))))


@dataclass(frozen=True)
class MechanismMetrics:
    """Held-out metrics of the runs of one critical mechanism (:func:`validation_metrics`).

    Attributes
    ----------
    n : int
        Held-out runs whose direct solve has this critical mechanism (and flutters).
    rmse : float
        RMSE of the model's prediction on them [speed unit].
    q2 : float
        ``Q^2`` of it (:func:`q2`).
    expert_rmse, expert_q2 : float or None
        The same of the mechanism's own expert (expert models only; None otherwise, and
        then left out of :meth:`to_dict`).
    """

    n: int
    rmse: float
    q2: float
    expert_rmse: float | None = None
    expert_q2: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the expert metrics only when there are)."""
        out: dict[str, Any] = {"n": self.n, "rmse": self.rmse, "q2": self.q2}
        if self.expert_rmse is not None:
            out["expert_rmse"] = self.expert_rmse
        if self.expert_q2 is not None:
            out["expert_q2"] = self.expert_q2
        return out


@dataclass(frozen=True)
class ValidationMetrics:
    """Metrics of a surrogate on held-out direct solves (:func:`validation_metrics`).

    Attributes
    ----------
    n : int
        Held-out runs.
    n_censored : int
        Of them without flutter below ``v_max`` (non-finite speed).
    rmse : float
        RMSE of the prediction on the others [speed unit].
    q2 : float
        ``Q^2`` of it (:func:`q2`).
    ks_distance : float
        :func:`ks_distance` of the predictive population.
    per_mechanism : dict of MechanismMetrics or None
        Per direct critical mechanism (class name -> metrics); None without mechanism
        labels (then left out of :meth:`to_dict`).
    class_accuracy : float or None
        Share of mechanisms predicted right (a model that predicts them, with labels);
        None otherwise (then left out of :meth:`to_dict`).
    """

    n: int
    n_censored: int
    rmse: float
    q2: float
    ks_distance: float
    per_mechanism: dict[str, MechanismMetrics] | None = None
    class_accuracy: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``per_mechanism`` and ``class_accuracy`` only when
        there are)."""
        out: dict[str, Any] = {"n": self.n, "n_censored": self.n_censored,
                               "rmse": self.rmse, "q2": self.q2,
                               "ks_distance": self.ks_distance}
        if self.per_mechanism is not None:
            out["per_mechanism"] = {c: m.to_dict() for c, m in self.per_mechanism.items()}
        if self.class_accuracy is not None:
            out["class_accuracy"] = self.class_accuracy
        return out


def validation_metrics(model: Any, X: ArrayLike, y: ArrayLike, mechanism: ArrayLike | None = None,
                       v_max: float | None = None) -> ValidationMetrics:
    """Metrics of ``model`` on held-out ``X, y`` (and the direct critical mechanisms).

    ``model`` needs ``predict`` and ``predictive_distribution``; ``predict_mechanism``
    is used when present and ``mechanism`` is given.

    Parameters
    ----------
    model : estimator
        The fitted surrogate.
    X : array_like, shape (n, n_features)
        Held-out features.
    y : array_like, shape (n,)
        Held-out flutter speeds (non-finite: censored).
    mechanism : array_like, optional
        Held-out critical mechanism labels.
    v_max : float, optional
        Upper end of the KS comparison.

    Returns
    -------
    ValidationMetrics
        ``n``, ``n_censored``, ``rmse`` (speed unit), ``q2``, ``ks_distance``; with
        ``mechanism``, ``per_mechanism`` (``n``, ``rmse``, ``q2``, and the experts'
        ``expert_rmse``, ``expert_q2``) and, when the model predicts mechanisms,
        ``class_accuracy``.
    """
    Xv = np.asarray(X, float)
    yy = np.asarray(y, float)
    fin = np.isfinite(yy)
    p = np.asarray(model.predict(Xv), float)
    rmse = float(np.sqrt(np.mean((p[fin] - yy[fin]) ** 2)))
    ks = ks_distance(model.predictive_distribution(Xv), yy, v_max)
    per: dict[str, MechanismMetrics] | None = None
    accuracy = None
    if mechanism is not None:
        lab = np.asarray(mechanism, dtype=object)
        experts = getattr(model, "experts_", None)
        classes = [str(c) for c in getattr(model, "classes_", [])]
        by_class = (dict(zip(classes, experts))
                    if experts is not None and len(experts) == len(classes) else {})
        per = {}
        for c in sorted({str(s) for s in lab[fin]}):
            sel = fin & (lab == c)
            e_rmse = e_q2 = None
            if c in by_class:
                # each expert on the held-out runs of its own class (no classification error)
                pe = np.asarray(by_class[c].predict(Xv[sel]), float)
                e_rmse = float(np.sqrt(np.mean((pe - yy[sel]) ** 2)))
                e_q2 = q2(yy[sel], pe)
            per[c] = MechanismMetrics(n=int(sel.sum()),
                                      rmse=float(np.sqrt(np.mean((p[sel] - yy[sel]) ** 2))),
                                      q2=q2(yy[sel], p[sel]), expert_rmse=e_rmse,
                                      expert_q2=e_q2)
        if isinstance(model, MechanismClassifier):
            pm = np.asarray(model.predict_mechanism(Xv), dtype=object)
            accuracy = float(np.mean(pm[fin] == lab[fin]))
    return ValidationMetrics(n=int(yy.size), n_censored=int((~fin).sum()), rmse=rmse,
                             q2=q2(yy[fin], p[fin]), ks_distance=ks, per_mechanism=per,
                             class_accuracy=accuracy)

__all__ = ["MarginPof", "MechanismMetrics", "ValidationMetrics", "ks_distance",
           "pof_against_margin", "q2", "validation_metrics", "wilson_interval"]
