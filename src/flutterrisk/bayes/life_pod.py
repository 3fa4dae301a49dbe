"""POD curves updated from hit/miss data, alone or jointly with the damage process (PyMC).

Hit/miss data (MIL-HDBK-1823A, section 3 "hit/miss analysis"): specimens with damages
of known size, each inspected and scored found (1) or missed (0). The POD curve is the
two-parameter MIL-HDBK-1823A form of :class:`flutterrisk.life.model.PODCurve` with
``pod_max = 1``::

    POD(a) = F(slope * (ln a - ln a50)),  F = logistic ("loglogistic") or Phi ("probit")

(``slope = 1/sigma``, the handbook's ``beta``; ``a50`` in mm). Table schema (CSV or
Parquet read with pandas, or a DataFrame), one row per inspection of one specimen:

============  =======  ==========================================================
column        type     meaning
============  =======  ==========================================================
programme     str      inspection programme (e.g. ``"instrumental"``)
size_mm       float    damage size (> 0), the size measure of the POD curve
hit           int      1 found, 0 missed
============  =======  ==========================================================

Models
------
:func:`build_pod_model` -- POD only: per programme (coordinate ``programme``) free
``log_a50`` and ``log_slope`` with normal priors around a prior curve, derived
``a50``, ``slope``, ``sigma``, ``a90`` (dims ``programme``), Bernoulli likelihood
``hit`` (dims ``obs``).

:func:`build_joint_life_model` -- the damage process of
:mod:`flutterrisk.bayes.life_model` with the POD of selected programmes *unknown*:
detection censoring couples them (few small damages found can mean few small damages
or a poor POD; the hit/miss data separate the two). With unknown POD the sufficient
statistic ``H(s)`` of that module is no longer a constant. Writing ``q_u = 1 - p_u``
for the updated programmes ``u``, every term of the recursion
``G_i = G_{i-1} q_{i-1} + (t_i - t_{i-1})``, ``H = sum area p_i G_i`` is a known array
times ``p_u(s)`` (or 1) times ``prod_u q_u(s)^{c_u}`` with ``c_u`` the number of
programme-``u`` inspections between the damage's arrival interval and the finding
inspection. :func:`joint_terms` collects, per damage type, the known arrays of each
distinct ``(finding programme, counts)`` key (dense recursion over count indices, then
the non-zero keys), so

    H(s) = sum_keys W_key(s) [p_u(s)] exp(sum_u c_u ln q_u(s))

is a small matrix product in PyTensor. Each finding's own intensity factor
``p_i(s_k) G_i(s_k)`` (a constant with known POD, dropped there) is kept the same way.
Log-likelihood per type, ``N`` findings of sizes ``s_k`` at inspections ``i_k``::

    -lam int f(s|theta) H(s) ds + sum_k [ln lam + ln f(s_k|theta) + ln p_{i_k}(s_k)
                                          + ln G_{i_k}(s_k)]

plus the hit/miss Bernoulli terms. POD curves of programmes not updated stay known
(they may differ by damage type); an updated programme has one curve for all types.

Priors (assumed, weakly informative): ``ln a50 ~ Normal(ln a50_0, 1)``,
``ln slope ~ Normal(ln slope_0, 0.75)`` around the prior curve of each programme
(default: the assumed curves of :mod:`flutterrisk.life.model`). :func:`pod_grid_posterior`
evaluates the POD-only posterior on a grid (exact check, fast coverage studies).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.bayes import _blas
from flutterrisk.bayes.life_model import LifePriors
from flutterrisk.bayes.life_records import MaintenanceRecords
from flutterrisk.checks import positive
from flutterrisk.errors import InputError
from flutterrisk.life.model import DamageType, PODCurve

__all__ = [
    "HIT_MISS_COLUMNS",
    "POD_MODELS",
    "HitMissData",
    "JointTerms",
    "PODGridPosterior",
    "PODPriors",
    "build_joint_life_model",
    "build_pod_model",
    "joint_h",
    "joint_log_g",
    "joint_log_likelihood",
    "joint_terms",
    "pod_grid_posterior",
    "pod_log_likelihood",
    "pod_logs",
    "pod_logs_findings",
    "posterior_pod_curves",
    "size_grid",
    "synthetic_hit_miss",
    "validate_hit_miss",
]


_blas.configure()

HIT_MISS_COLUMNS = ("programme", "size_mm", "hit")
POD_MODELS = ("loglogistic", "probit")


# --------------------------------------------------------------------------- data
@dataclass(frozen=True)
class HitMissData:
    """A validated hit/miss table (see the module docstring for the schema).

    Attributes
    ----------
    table : pandas.DataFrame
        Columns ``programme`` (str), ``size_mm`` (float, mm, > 0) and ``hit`` (int,
        0 or 1), one row per inspection (:func:`validate_hit_miss` builds it).
    """

    table: pd.DataFrame

    @property
    def programmes(self) -> list[str]:
        """Programmes in the table (sorted)."""
        return sorted(self.table["programme"].unique().tolist())

    def to_csv(self, path: str | Path) -> Path:
        """Write the table as CSV."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        self.table.to_csv(p, index=False)
        return p


def validate_hit_miss(table: Any, programmes: Sequence[str] | None = None) -> HitMissData:
    """Read (DataFrame, CSV or Parquet path) and check a hit/miss table.

    Parameters
    ----------
    table : pandas.DataFrame, str or Path
        The table, or a CSV or Parquet (``.parquet``, ``.pq``) file of it.
    programmes : sequence of str, optional
        The programmes allowed (default any).

    Returns
    -------
    HitMissData
        The schema's three columns only, ``size_mm`` as float and ``hit`` as int, with
        a fresh index.

    Raises
    ------
    InputError
        Missing columns, sizes that are not numbers > 0, ``hit`` not 0/1, unknown
        programmes (when ``programmes`` is given).
    """
    if isinstance(table, pd.DataFrame):
        df = table.copy()
    else:
        p = Path(table)
        if not p.exists():
            raise InputError(f"hit/miss data: file {p} does not exist")
        df = pd.read_parquet(p) if p.suffix in (".parquet", ".pq") else pd.read_csv(p)
    missing = [c for c in HIT_MISS_COLUMNS if c not in df.columns]
    if missing:
        raise InputError(f"hit/miss data: missing columns {missing} "
                         f"(schema: {list(HIT_MISS_COLUMNS)})")
    df = df[list(HIT_MISS_COLUMNS)].copy()
    df["programme"] = df["programme"].astype(str)
    s = pd.to_numeric(df["size_mm"], errors="coerce")
    bad = ~(np.isfinite(s) & (s > 0))
    if bad.any():
        r = int(np.argmax(bad.to_numpy()))
        raise InputError(f"hit/miss row {r}: size_mm must be a number > 0, got "
                         f"{df['size_mm'].iloc[r]!r}")
    h = pd.to_numeric(df["hit"], errors="coerce")
    bad = ~h.isin([0, 1])
    if bad.any():
        r = int(np.argmax(bad.to_numpy()))
        raise InputError(f"hit/miss row {r}: hit must be 0 (missed) or 1 (found), got "
                         f"{df['hit'].iloc[r]!r}")
    df["size_mm"] = s.astype(float)
    df["hit"] = h.astype(np.int64)
    if programmes is not None:
        unknown = sorted(set(df["programme"]) - set(programmes))
        if unknown:
            raise InputError(f"hit/miss data: unknown programme(s) {unknown}; "
                             f"expected {sorted(programmes)}")
    return HitMissData(df.reset_index(drop=True))


def synthetic_hit_miss(pods: Mapping[str, PODCurve], n_per_programme: int,
                       size_range: Mapping[str, tuple[float, float]] | None = None,
                       rng: Any = None) -> HitMissData:
    """Simulate a hit/miss experiment with known POD curves.

    Sizes log-uniform over ``size_range[prog]`` (default the curve's ``[a05, a95]``
    widened by a factor 1.5 each side: MIL-HDBK-1823A asks for specimens spread over
    the whole transition), one inspection per specimen.

    Parameters
    ----------
    pods : mapping of str to PODCurve
        The true POD curve of each programme (sizes in mm).
    n_per_programme : int
        Specimens per programme (> 0).
    size_range : mapping of str to (float, float), optional
        Size range (mm) per programme.
    rng : int, Generator or None
        Seed or generator.

    Returns
    -------
    HitMissData
        The simulated table.
    """
    g = np.random.default_rng(rng)
    n = int(positive("n_per_programme", n_per_programme))
    rows = []
    for prog, c in pods.items():
        if not isinstance(c, PODCurve):
            raise InputError(f"synthetic hit/miss: pods[{prog!r}] must be a PODCurve")
        if size_range is not None and prog in size_range:
            lo, hi = size_range[prog]
        else:
            lo, hi = c.size_at(0.05 * c.pod_max) / 1.5, c.size_at(0.95 * c.pod_max) * 1.5
        a = np.exp(g.uniform(math.log(lo), math.log(hi), n))
        hit = (g.random(n) < c(a)).astype(np.int64)
        rows.append(pd.DataFrame({"programme": prog, "size_mm": a, "hit": hit}))
    return validate_hit_miss(pd.concat(rows, ignore_index=True))


# --------------------------------------------------------------------------- POD math
def _log_cdf_np(z: NDArray[np.float64], model: str) -> NDArray[np.float64]:
    """``ln F(z)`` (stable far out)."""
    if model == "loglogistic":
        return np.asarray(-np.logaddexp(0.0, -z))
    return np.asarray(special.log_ndtr(z))


def _log_cdf_pt(z: Any, model: str) -> Any:
    import pymc as pm
    import pytensor.tensor as pt

    if model == "loglogistic":
        return -pt.softplus(-z)
    return pm.logcdf(pm.Normal.dist(0.0, 1.0), z)


def _check_model(model: str) -> str:
    if model not in POD_MODELS:
        raise InputError(f"POD model must be one of {POD_MODELS}, got {model!r}")
    return model


def pod_log_likelihood(data: HitMissData, programme: str, log_a50: ArrayLike,
                       log_slope: ArrayLike, model: str = "loglogistic") -> NDArray[np.float64]:
    """Bernoulli log-likelihood of one programme's hit/miss data (NumPy, broadcasting).

    Parameters
    ----------
    data : HitMissData
        The hit/miss data.
    programme : str
        The programme whose rows are used.
    log_a50, log_slope : array_like
        ``ln a50`` (a50 in mm) and ``ln slope``, of one broadcast shape.
    model : {"loglogistic", "probit"}
        The POD form.

    Returns
    -------
    ndarray
        The log-likelihood, of the broadcast shape of ``log_a50`` and ``log_slope``.
    """
    _check_model(model)
    t = data.table[data.table["programme"] == programme]
    la = np.log(t["size_mm"].to_numpy())
    y = t["hit"].to_numpy()
    a50 = np.asarray(log_a50, dtype=float)[..., None]
    b = np.exp(np.asarray(log_slope, dtype=float))[..., None]
    z = b * (la - a50)
    return np.asarray(np.sum(np.where(y == 1, _log_cdf_np(z, model), _log_cdf_np(-z, model)),
                             axis=-1))


@dataclass(frozen=True)
class PODPriors:
    """Normal priors on ``ln a50`` and ``ln slope`` around a prior curve per programme.

    ``a50_log_sd = 1`` (a50 known to a factor e) and ``slope_log_sd = 0.75`` are
    assumed, weakly informative values.

    Attributes
    ----------
    a50_log_sd : float
        SD of the normal prior on ``ln a50``.
    slope_log_sd : float
        SD of the normal prior on ``ln slope``.
    """

    a50_log_sd: float = 1.0
    slope_log_sd: float = 0.75


def _centres(programmes: Sequence[str], prior_curves: Mapping[str, PODCurve] | None
             ) -> list[PODCurve]:
    from flutterrisk.life.model import INSTRUMENTAL_POD

    out = []
    for p in programmes:
        c = (prior_curves or {}).get(p, INSTRUMENTAL_POD)
        if not isinstance(c, PODCurve):
            raise InputError(f"prior POD curve of programme {p!r} must be one PODCurve "
                             "(an updated programme has one curve for all damage types)")
        out.append(c)
    return out


def _add_pod_rvs(programmes: Sequence[str], centres: Sequence[PODCurve], pr: PODPriors,
                 model: str) -> tuple[Any, Any]:
    """Free ``log_a50``, ``log_slope`` and derived curves (inside a model context)."""
    import pymc as pm
    import pytensor.tensor as pt

    la0 = np.array([math.log(c.a50) for c in centres])
    lb0 = np.array([-math.log(c.sigma) for c in centres])
    log_a50 = pm.Normal("log_a50", la0, pr.a50_log_sd, dims="programme")
    log_slope = pm.Normal("log_slope", lb0, pr.slope_log_sd, dims="programme")
    slope = pm.Deterministic("slope", pt.exp(log_slope), dims="programme")
    pm.Deterministic("a50", pt.exp(log_a50), dims="programme")
    pm.Deterministic("sigma", pt.exp(-log_slope), dims="programme")
    q90 = math.log(9.0) if model == "loglogistic" else float(special.ndtri(0.9))
    pm.Deterministic("a90", pt.exp(log_a50 + q90 / slope), dims="programme")
    return log_a50, slope


def _add_hit_miss(data: HitMissData, programmes: Sequence[str], log_a50: Any, slope: Any,
                  model: str) -> None:
    import pymc as pm
    import pytensor.tensor as pt

    t = data.table
    idx = {p: i for i, p in enumerate(programmes)}
    unknown = sorted(set(t["programme"]) - set(idx))
    if unknown:
        raise InputError(f"hit/miss data of programme(s) {unknown} that the model does not "
                         f"update ({list(programmes)})")
    prog = np.array([idx[p] for p in t["programme"]], dtype=np.int64)
    z = slope[prog] * (pt.as_tensor_variable(np.log(t["size_mm"].to_numpy())) - log_a50[prog])
    y = t["hit"].to_numpy()
    if model == "loglogistic":
        pm.Bernoulli("hit", logit_p=z, observed=y, dims="obs")
    else:
        pm.Bernoulli("hit", p=pt.clip(0.5 * pt.erfc(-z / math.sqrt(2.0)), 1e-300,
                                      1.0 - 1e-16), observed=y, dims="obs")


def build_pod_model(data: HitMissData, model: str = "loglogistic",
                    prior_curves: Mapping[str, PODCurve] | None = None,
                    priors: PODPriors | None = None) -> Any:
    """PyMC model of the POD curves of every programme of ``data``.

    Parameters
    ----------
    data : HitMissData
    model : {"loglogistic", "probit"}
    prior_curves : mapping programme -> PODCurve, optional
        Prior centres (default the assumed instrumental curve of
        :mod:`flutterrisk.life.model`).
    priors : PODPriors, optional

    Returns
    -------
    pymc.Model
        Coordinates ``programme``, ``obs``; free ``log_a50``, ``log_slope``; derived
        ``a50`` (mm), ``slope``, ``sigma``, ``a90`` (mm); observed ``hit``.
    """
    import pymc as pm

    _check_model(model)
    if not isinstance(data, HitMissData):
        raise InputError("data must be a HitMissData (validate_hit_miss)")
    progs = data.programmes
    if not progs:
        raise InputError("hit/miss data are empty")
    centres = _centres(progs, prior_curves)
    with pm.Model(coords={"programme": progs, "obs": np.arange(len(data.table))}) as m:
        log_a50, slope = _add_pod_rvs(progs, centres, priors or PODPriors(), model)
        _add_hit_miss(data, progs, log_a50, slope, model)
    return m


@dataclass(frozen=True)
class PODGridPosterior:
    """What :func:`pod_grid_posterior` returns: one programme's POD posterior on a grid.

    Attributes
    ----------
    log_a50 : ndarray, shape (n,)
        The ``ln a50`` axis (``a50`` in mm).
    log_slope : ndarray, shape (n,)
        The ``ln slope`` axis (slope ``1 / sigma``, dimensionless).
    prob : ndarray, shape (n, n)
        The normalised posterior mass per node (``[a50, slope]``).
    a50_marginal, slope_marginal : ndarray, shape (n,)
        Its marginals on the two axes.
    """

    log_a50: NDArray[np.float64]
    log_slope: NDArray[np.float64]
    prob: NDArray[np.float64]
    a50_marginal: NDArray[np.float64]
    slope_marginal: NDArray[np.float64]

    def to_dict(self) -> dict[str, NDArray[np.float64]]:
        """The fields as a dict (the former return value, in this order)."""
        return {"log_a50": self.log_a50, "log_slope": self.log_slope, "prob": self.prob,
                "a50_marginal": self.a50_marginal, "slope_marginal": self.slope_marginal}


def pod_grid_posterior(data: HitMissData, programme: str, prior_curve: PODCurve,
                       model: str = "loglogistic", priors: PODPriors | None = None,
                       n: int = 161, width: float = 6.0) -> PODGridPosterior:
    """Exact POD-only posterior of one programme on a (ln a50, ln slope) grid.

    The grid is centred on the prior-free maximum-likelihood point (Newton-free: a
    coarse scan), ``width`` approximate posterior SDs each way.

    Parameters
    ----------
    data : HitMissData
        The hit/miss data.
    programme : str
        The programme.
    prior_curve : PODCurve
        The prior centre (its ``a50`` in mm and ``sigma``).
    model : {"loglogistic", "probit"}
        The POD form.
    priors : PODPriors, optional
        The prior SDs (default :class:`PODPriors`).
    n : int, optional
        Grid points per axis.
    width : float, optional
        Half-width of the grid, in approximate posterior SDs.

    Returns
    -------
    PODGridPosterior
        ``log_a50`` (n,), ``log_slope`` (n,): the grid axes; ``prob`` (n, n): the
        normalised posterior mass per node; ``a50_marginal``, ``slope_marginal``
        (n,): its marginals.
    """
    pr = priors or PODPriors()
    t = data.table[data.table["programme"] == programme]
    la = np.log(t["size_mm"].to_numpy())
    # coarse scan for the mode
    ca = np.linspace(la.min(), la.max(), 61)
    cb = np.linspace(-3.0, 4.0, 71)
    A, B = np.meshgrid(ca, cb, indexing="ij")
    ll = pod_log_likelihood(data, programme, A, B, model)
    i, j = np.unravel_index(int(np.argmax(ll)), ll.shape)
    nobs = max(len(t), 1)
    sa = width * (la.std() + 1e-3) * 4.0 / math.sqrt(nobs)
    sb = width * 2.0 / math.sqrt(nobs)
    ga = np.linspace(ca[i] - sa, ca[i] + sa, n)
    gb = np.linspace(cb[j] - sb, cb[j] + sb, n)
    A, B = np.meshgrid(ga, gb, indexing="ij")
    logp = (pod_log_likelihood(data, programme, A, B, model)
            - 0.5 * ((A - math.log(prior_curve.a50)) / pr.a50_log_sd) ** 2
            - 0.5 * ((B + math.log(prior_curve.sigma)) / pr.slope_log_sd) ** 2)
    p = np.exp(logp - logp.max())
    p /= p.sum()
    return PODGridPosterior(log_a50=ga, log_slope=gb, prob=p, a50_marginal=p.sum(axis=1),
                            slope_marginal=p.sum(axis=0))


# --------------------------------------------------------------------------- joint model
#: joint-model size-excess grid e = 3000 v^2 (mm) with Simpson weights in v (as in
#: :mod:`flutterrisk.bayes.life_model`, fewer points: 801 keep int f(s|theta) to
#: 2e-7 relative for theta >= 5 mm, checked in the tests against the 4001-point grid)
def size_grid(n: int = 801) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(e, w)``: excess sizes (mm) and quadrature weights, ``int g de = sum w g(e)``.

    Parameters
    ----------
    n : int, optional
        Number of points (odd, >= 3).

    Returns
    -------
    e : ndarray, shape (n,)
        Excess sizes ``3000 v^2`` mm on ``v`` in [0, 1].
    w : ndarray, shape (n,)
        Simpson weights in ``v`` times ``de/dv`` (mm).
    """
    if n < 3 or n % 2 == 0:
        raise InputError(f"size grid needs an odd number >= 3 of points, got {n}")
    v = np.linspace(0.0, 1.0, n)
    simpson = np.ones(n)
    simpson[1:-1:2] = 4.0
    simpson[2:-1:2] = 2.0
    return 3000.0 * v**2, simpson * (v[1] - v[0]) / 3.0 * 6000.0 * v


@dataclass(frozen=True)
class JointTerms:
    """Known arrays of one damage type for the joint likelihood (see module docstring).

    ``w`` (keys, grid): known factor of each key of ``H``; ``c`` (keys, U) the counts of
    updated-programme misses; ``k`` (keys,) the updated programme whose ``p`` multiplies
    the key (-1: a known programme, its ``p`` is inside ``w``). Findings: ``f_w`` (N,
    J), ``f_c`` (N, J, U), ``f_k`` (N,) the same for each finding's ``G_i(s_k)``
    (J padded keys, weight 0), ``f_logp`` (N,) ``ln p_i(s_k)`` of known programmes (0
    for updated ones), ``excess`` (N,) ``s_k - d0``.

    Attributes
    ----------
    name : str
        The damage type.
    size_threshold : float
        Its size threshold ``d0`` (mm).
    w, c, k : ndarray
        The keys of ``H``, as above.
    f_w, f_c, f_k, f_logp, excess : ndarray
        The findings' arrays, as above.
    """

    name: str
    size_threshold: float
    w: NDArray[np.float64]
    c: NDArray[np.float64]
    k: NDArray[np.int64]
    f_w: NDArray[np.float64]
    f_c: NDArray[np.float64]
    f_k: NDArray[np.int64]
    f_logp: NDArray[np.float64]
    excess: NDArray[np.float64]

    @property
    def n_found(self) -> int:
        """Number of findings."""
        return int(self.excess.size)


def _fixed_pod(pods: Mapping[str, Any], prog: str, dtype: str) -> PODCurve:
    c = pods.get(prog)
    if c is None:
        raise InputError(f"no POD curve for programme {prog!r}")
    if isinstance(c, PODCurve):
        return c
    if dtype not in c:
        raise InputError(f"no POD curve for programme {prog!r} and damage type {dtype!r}")
    return c[dtype]  # type: ignore[no-any-return]


def joint_terms(records: MaintenanceRecords, pods: Mapping[str, Any],
                types: Sequence[DamageType], updated: Sequence[str],
                excess_grid: NDArray[np.float64]) -> list[JointTerms]:
    """The known arrays of the joint likelihood, per damage type.

    ``pods`` gives the known curves of the programmes not in ``updated`` (a curve or a
    mapping by damage type); ``excess_grid`` the size excesses (mm) of ``H``.

    Parameters
    ----------
    records : MaintenanceRecords
        The inspections and findings.
    pods : mapping
        Programme -> PODCurve, or -> mapping damage type -> PODCurve.
    types : sequence of DamageType
        The damage types (their names and size thresholds).
    updated : sequence of str
        The programmes whose POD is unknown.
    excess_grid : ndarray
        Size excesses over the threshold (mm), e.g. :func:`size_grid`'s.

    Returns
    -------
    list of JointTerms
        One per damage type, in the order of ``types``.

    Raises
    ------
    InputError
        An inspection programme with no curve that is not updated, a curve missing
        for a damage type, or a finding of POD 0 under a known curve.
    """
    upd = list(updated)
    uidx = {p: i for i, p in enumerate(upd)}
    ins = records.inspections
    groups = [(str(ac), g["time_fh"].to_numpy(), [str(p) for p in g["programme"]],
               float(g["area_m2"].iloc[0]))
              for ac, g in ins.groupby("aircraft", sort=False)]
    for _, _, progs, _ in groups:
        for p in progs:
            if p not in uidx and p not in pods:
                raise InputError(f"inspections of programme {p!r} have no POD curve and the "
                                 "model does not update it")
    nmax = [max((sum(q == u for q in pr) for _, _, pr, _ in groups), default=0) for u in upd]
    dims = tuple(n + 1 for n in nmax)
    out = []
    for t in types:
        fnd = records.findings[records.findings["damage_type"] == t.name]
        by_ac: dict[str, list[tuple[int, float, float]]] = {}
        for r, row in enumerate(fnd.itertuples(index=False)):
            by_ac.setdefault(str(row.aircraft), []).append((r, float(row.time_fh),
                                                           float(row.size_mm)))
        acc = _TypeAccumulator.empty(len(upd), dims, excess_grid.size, len(fnd))
        for ac, times, progs, area in groups:
            _walk_aircraft(acc, t, pods, uidx, dims, excess_grid, times, progs, area,
                           by_ac.get(ac, []))
        out.append(acc.terms(t, dims))
    return out


@dataclass
class _TypeAccumulator:
    """The arrays of one damage type, filled aircraft by aircraft (see
    :class:`JointTerms`): ``W`` (U + 1, *dims, grid), first axis the programme of the
    inspection (last: a known one); per finding its keys and weights, its updated
    programme (-1 known), ``ln p`` under a known programme and its size excess."""

    W: NDArray[np.float64]
    f_keys: list[list[tuple[tuple[int, ...], float]]]
    f_k: NDArray[np.int64]
    f_logp: NDArray[np.float64]
    excess: NDArray[np.float64]

    @classmethod
    def empty(cls, nu: int, dims: tuple[int, ...], ng: int, n_f: int) -> _TypeAccumulator:
        """Zero arrays for ``nu`` updated programmes, ``ng`` grid sizes, ``n_f`` findings."""
        return cls(np.zeros((nu + 1, *dims, ng)), [[] for _ in range(n_f)],
                   np.full(n_f, -1, dtype=np.int64), np.zeros(n_f), np.zeros(n_f))

    def terms(self, t: DamageType, dims: tuple[int, ...]) -> JointTerms:
        """The non-zero keys of ``W`` and the findings' padded key arrays."""
        nu = self.W.shape[0] - 1
        ng = self.W.shape[-1]
        n_f = self.excess.size
        flat = self.W.reshape(nu + 1, -1, ng)
        keep = np.argwhere(np.any(flat > 0, axis=2))
        w = flat[keep[:, 0], keep[:, 1]]
        counts = np.array(np.unravel_index(keep[:, 1], dims)).T.reshape(-1, nu) \
            if nu else np.zeros((len(keep), 0))
        k = np.where(keep[:, 0] == nu, -1, keep[:, 0]).astype(np.int64)
        J = max((len(x) for x in self.f_keys), default=1) or 1
        f_w = np.zeros((n_f, J))
        f_c = np.zeros((n_f, J, nu))
        for r, keys in enumerate(self.f_keys):
            for m, (key, val) in enumerate(keys):
                f_w[r, m] = val
                f_c[r, m] = key
        return JointTerms(t.name, t.size_threshold, w, counts.astype(float), k, f_w, f_c,
                          self.f_k, self.f_logp, self.excess)


def _walk_aircraft(acc: _TypeAccumulator, t: DamageType, pods: Mapping[str, Any],
                   uidx: dict[str, int], dims: tuple[int, ...],
                   excess_grid: NDArray[np.float64], times: NDArray[np.float64],
                   progs: list[str], area: float,
                   finds: list[tuple[int, float, float]]) -> None:
    """Add one aircraft's inspection history to ``acc``: ``G`` (counts of misses by
    updated programme, sizes) grows by the time since the last inspection, is thinned
    by a known programme's ``1 - p`` or shifted one miss along an updated programme's
    axis, and each finding ``(row, time, size)`` takes ``G`` at its size."""
    nu = len(dims)
    ng = excess_grid.size
    s = np.concatenate([t.size_threshold + excess_grid,
                        np.array([f[2] for f in finds], dtype=float)])
    col = {f[0]: ng + m for m, f in enumerate(finds)}
    at_time: dict[float, list[int]] = {}
    for f in finds:
        at_time.setdefault(f[1], []).append(f[0])
    G = np.zeros((*dims, s.size))
    q_prev: NDArray[np.float64] | None = None
    u_prev = -1
    t_prev = 0.0
    zero = (0,) * nu
    for ti, prog in zip(times, progs, strict=True):
        if q_prev is not None:
            G *= q_prev
        elif u_prev >= 0:
            G = np.roll(G, 1, axis=u_prev)  # last bin is empty: never wraps
        G[zero] += ti - t_prev
        u = uidx.get(prog, -1)
        if u >= 0:
            acc.W[u] += area * G[..., :ng]
            q_prev, u_prev = None, u
        else:
            pod_s = _fixed_pod(pods, prog, t.name)(s)
            acc.W[nu] += area * pod_s[:ng] * G[..., :ng]
            q_prev, u_prev = 1.0 - pod_s, -1
        for r in at_time.get(float(ti), []):
            j = col[r]
            _record_finding(acc, r, G[..., j], s[j], u, t, pods, prog)
        t_prev = ti


def _record_finding(acc: _TypeAccumulator, r: int, g: NDArray[np.float64], size: float,
                    u: int, t: DamageType, pods: Mapping[str, Any], prog: str) -> None:
    """Finding ``r`` (found by programme ``prog``, updated index ``u`` or -1): its keys of
    ``G`` and, under a known programme, ``ln p`` at its size (POD 0 is refused)."""
    nz = np.argwhere(g > 0)
    acc.f_keys[r] = [(tuple(int(x) for x in key), float(g[tuple(key)])) for key in nz]
    acc.f_k[r] = u
    acc.excess[r] = size - t.size_threshold
    if u < 0:
        pv = _fixed_pod(pods, prog, t.name)(size)
        if pv <= 0:
            raise InputError(f"finding {r} of {t.name!r} (size {size} mm) has "
                             f"POD 0 under the known curve of {prog!r}")
        acc.f_logp[r] = math.log(float(pv))


def joint_h(terms: JointTerms, log_p: NDArray[np.float64], log_q: NDArray[np.float64],
            xp: Any = np) -> Any:
    """``H`` on the grid from ``ln p_u``, ``ln q_u`` (U, grid); NumPy or PyTensor (``xp``).

    Parameters
    ----------
    terms : JointTerms
        The damage type's known arrays.
    log_p, log_q : array, shape (U, n_grid)
        ``ln p_u(s)`` and ``ln(1 - p_u(s))`` of the updated programmes on the grid.
    xp : module, optional
        ``numpy`` or ``pytensor.tensor``.

    Returns
    -------
    array, shape (n_grid,)
        ``H(s)`` on the grid (m^2 FH).
    """
    lp = xp.concatenate([log_p, xp.zeros((1, terms.w.shape[1]))], axis=0)
    expo = terms.c @ log_q + lp[terms.k]  # k = -1 picks the zero row
    return xp.sum(terms.w * xp.exp(expo), axis=0)


def joint_log_g(terms: JointTerms, log_p_f: Any, log_q_f: Any, xp: Any = np) -> Any:
    """``ln(p_i(s_k) G_i(s_k))`` of each finding; ``log_p_f``, ``log_q_f`` (N, U).

    Parameters
    ----------
    terms : JointTerms
        The damage type's known arrays.
    log_p_f, log_q_f : array, shape (N, U)
        ``ln p_u(s_k)`` and ``ln q_u(s_k)`` at each finding's size.
    xp : module, optional
        ``numpy`` or ``pytensor.tensor``.

    Returns
    -------
    array, shape (N,)
        The log factor of each finding (empty without findings).
    """
    n = terms.n_found
    if n == 0:
        return xp.zeros(0)
    expo = xp.sum(terms.f_c * log_q_f[:, None, :], axis=2)  # (N, J)
    g = xp.sum(terms.f_w * xp.exp(expo), axis=1)
    lp = xp.concatenate([log_p_f, xp.zeros((n, 1))], axis=1)
    return xp.log(g) + lp[np.arange(n), terms.f_k] + terms.f_logp


def pod_logs(log_a50: Any, slope: Any, sizes: Any, model: str, xp: Any = np) -> tuple[Any, Any]:
    """``(ln p_u(s), ln q_u(s))`` with shape (U, len(sizes)) (``xp``: NumPy or PyTensor).

    Parameters
    ----------
    log_a50, slope : array, shape (U,)
        ``ln a50`` (a50 in mm) and slope of each updated programme's curve.
    sizes : array_like
        Damage sizes (mm).
    model : {"loglogistic", "probit"}
        The POD form.
    xp : module, optional
        ``numpy`` or ``pytensor.tensor``.

    Returns
    -------
    log_p, log_q : array, shape (U, len(sizes))
        ``ln POD`` and ``ln(1 - POD)``.
    """
    ls = np.log(np.maximum(np.asarray(sizes, dtype=float), 1e-300))
    z = slope[:, None] * (ls[None, :] - log_a50[:, None])
    if xp is np:
        return _log_cdf_np(z, model), _log_cdf_np(-z, model)
    return _log_cdf_pt(z, model), _log_cdf_pt(-z, model)


def pod_logs_findings(log_a50: Any, slope: Any, sizes: NDArray[np.float64], model: str,
                      xp: Any = np) -> tuple[Any, Any]:
    """``(ln p_u(s_k), ln q_u(s_k))`` with shape (N, U).

    Parameters
    ----------
    log_a50, slope : array, shape (U,)
        As :func:`pod_logs`.
    sizes : ndarray, shape (N,)
        The findings' sizes (mm).
    model : {"loglogistic", "probit"}
        The POD form.
    xp : module, optional
        ``numpy`` or ``pytensor.tensor``.

    Returns
    -------
    log_p, log_q : array, shape (N, U)
        :func:`pod_logs` transposed.
    """
    lp, lq = pod_logs(log_a50, slope, sizes, model, xp)
    return lp.T, lq.T


def build_joint_life_model(records: MaintenanceRecords, types: Sequence[DamageType],
                           pods: Mapping[str, Any], updated: Sequence[str],
                           hit_miss: HitMissData | None = None, model: str = "loglogistic",
                           priors: LifePriors | None = None,
                           pod_priors: PODPriors | None = None,
                           n_grid: int = 801) -> Any:
    """Joint PyMC model of damage rates, size scales and the POD of ``updated`` programmes.

    Parameters
    ----------
    records : MaintenanceRecords
        The inspections and findings.
    types : sequence of DamageType
        Prior centres of rate and size scale, and the size thresholds.
    pods : mapping programme -> PODCurve (or mapping damage type -> PODCurve)
        Known curves of the other programmes, and the prior centres of the updated
        ones (one PODCurve each).
    updated : sequence of str
        Programmes whose POD is unknown (coordinate ``programme``).
    hit_miss : HitMissData, optional
        Hit/miss data of the updated programmes. Without them the POD is informed by
        the records alone (weakly: confounded with the rates).
    model : {"loglogistic", "probit"}
        POD form of the updated programmes.
    priors : LifePriors, optional
        Prior SDs of the rates and size scales (default
        :class:`~flutterrisk.bayes.life_model.LifePriors`).
    pod_priors : PODPriors, optional
        Prior SDs of the POD parameters (default :class:`PODPriors`).
    n_grid : int
        Points of the size grid of ``H`` (odd).

    Returns
    -------
    pymc.Model
        Free ``log_rate_<type>``, ``log_size_scale_<type>``, ``log_a50``, ``log_slope``
        (dims ``programme``); derived ``rate_<type>`` (per m^2 per FH),
        ``size_scale_<type>`` (mm), ``a50``, ``slope``, ``sigma``, ``a90``.
    """
    import pymc as pm
    import pytensor.tensor as pt

    _check_model(model)
    upd = list(updated)
    if not upd:
        raise InputError("updated: give at least one programme (else use build_life_model)")
    if len(set(upd)) != len(upd):
        raise InputError(f"updated programmes must be unique, got {upd}")
    centres = _centres(upd, {p: pods[p] for p in upd if p in pods})
    e, wq = size_grid(n_grid)
    terms = joint_terms(records, pods, types, upd, e)
    pr = priors or LifePriors()
    coords: dict[str, Any] = {"programme": upd}
    if hit_miss is not None:
        coords["obs"] = np.arange(len(hit_miss.table))
    with pm.Model(coords=coords) as m:
        log_a50, slope = _add_pod_rvs(upd, centres, pod_priors or PODPriors(), model)
        if hit_miss is not None:
            _add_hit_miss(hit_miss, upd, log_a50, slope, model)
        for tt, t in zip(terms, types, strict=True):
            if t.rate <= 0:
                raise InputError(f"prior centre of {t.name!r} needs a rate > 0")
            log_lam = pm.Normal(f"log_rate_{t.name}", math.log(t.rate), pr.rate_log_sd)
            log_th = pm.Normal(f"log_size_scale_{t.name}", math.log(t.size_scale),
                               pr.scale_log_sd)
            lam = pm.Deterministic(f"rate_{t.name}", pt.exp(log_lam))
            th = pm.Deterministic(f"size_scale_{t.name}", pt.exp(log_th))
            lp, lq = pod_logs(log_a50, slope, t.size_threshold + e, model, xp=pt)
            h = joint_h(tt, lp, lq, xp=pt)
            integral = pt.sum(wq * pt.exp(-e / th) / th * h)
            ll = -lam * integral + tt.n_found * (log_lam - log_th) - np.sum(tt.excess) / th
            if tt.n_found:
                lpf, lqf = pod_logs_findings(log_a50, slope, t.size_threshold + tt.excess,
                                             model, xp=pt)
                ll = ll + pt.sum(joint_log_g(tt, lpf, lqf, xp=pt))
            pm.Potential(f"loglik_{t.name}", ll)
    return m


def joint_log_likelihood(terms: Sequence[JointTerms], lam: Sequence[float],
                         theta: Sequence[float], log_a50: NDArray[np.float64],
                         slope: NDArray[np.float64], model: str,
                         n_grid: int = 801) -> float:
    """The records part of the joint log-likelihood in NumPy (same terms as the model).

    Parameters
    ----------
    terms : sequence of JointTerms
        Per damage type (:func:`joint_terms`).
    lam : sequence of float
        Damage rate of each type (per m^2 per FH).
    theta : sequence of float
        Size scale of each type (mm).
    log_a50, slope : ndarray, shape (U,)
        The updated programmes' POD parameters (a50 in mm).
    model : {"loglogistic", "probit"}
        The POD form.
    n_grid : int, optional
        Points of the size grid (odd).

    Returns
    -------
    float
        The log-likelihood (without the hit/miss terms).
    """
    e, wq = size_grid(n_grid)
    total = 0.0
    for tt, la, th in zip(terms, lam, theta, strict=True):
        lp, lq = pod_logs(np.asarray(log_a50), np.asarray(slope), tt.size_threshold + e,
                          model)
        integral = float(np.sum(wq * np.exp(-e / th) / th * joint_h(tt, lp, lq)))
        ll = -la * integral + tt.n_found * (math.log(la) - math.log(th)) \
            - float(np.sum(tt.excess)) / th
        if tt.n_found:
            lpf, lqf = pod_logs_findings(np.asarray(log_a50), np.asarray(slope),
                                         tt.size_threshold + tt.excess, model)
            ll += float(np.sum(joint_log_g(tt, lpf, lqf)))
        total += ll
    return total


def posterior_pod_curves(idata: Any, model: str = "loglogistic") -> list[dict[str, PODCurve]]:
    """The posterior draws of ``a50``/``sigma`` as PODCurve mappings, one per draw.

    Parameters
    ----------
    idata : xarray.DataTree
        The inference data of a POD model (posterior variables ``a50``, ``sigma``, dim
        ``programme``; read with :func:`flutterrisk.bayes.compat.group_dataset`).
    model : {"loglogistic", "probit"}
        The POD form.

    Returns
    -------
    list of dict
        ``{programme: PODCurve}`` per draw, chains stacked.
    """
    from flutterrisk.bayes.compat import group_dataset

    post = group_dataset(idata)
    if "a50" not in post:
        raise InputError("posterior has no 'a50' (not a POD model)")
    st = post[["a50", "sigma"]].stack(sample=("chain", "draw"))
    progs = [str(p) for p in st["programme"].values]
    a = np.asarray(st["a50"].transpose("programme", "sample").values)
    s = np.asarray(st["sigma"].transpose("programme", "sample").values)
    return [{p: PODCurve(float(a[i, d]), float(s[i, d]), model) for i, p in enumerate(progs)}
            for d in range(a.shape[1])]
