"""Formulation 2: Monte Carlo of random service lives with damage, inspection and repair.

Each simulated life (METHOD.md section 8):

- damages of each type arrive as a Poisson process in flight hours with rate
  ``rate * skin_area`` (uniform arrival times), sizes from the exponential exceedance
  curve times ``size_multiplier`` (METHOD.md: 2; the multiplier enters the stiffness
  model only, detection acts on the physical size), location uniform on the torsion-box
  skin (``x`` spanwise from the root, ``y`` chordwise), element width ``W(x)`` linear
  from ``element_width[0]`` at the root to ``element_width[1]`` at the tip;
- every inspection programme is a hit/miss trial per inspection with the POD of the
  damage's type and size; the first hit triggers a repair (restored stiffness
  fraction, added mass);
- the constant-damage intervals get their flutter speed from a residual flutter-speed
  model (:class:`~flutterrisk.life.model.ResidualFlutterModel`; default
  :class:`~flutterrisk.life.model.RuleOfMixturesModel` with damping growth and ageing)
  and the life its POF from [E13] with the airspeed distribution scaled to each
  interval's exposure.

Estimators of the fleet-average life POF:

- ``"conditional"``: the exact POF of each life given its history, [E13] with the
  analytic Gumbel CDF (conditioning on the airspeed: no airspeed sampling noise, tiny
  POFs resolved);
- ``"plain"``: plain Monte Carlo, the indicator that a sampled interval-maximum
  airspeed exceeds the interval's flutter speed.

Optional importance sampling of arrivals and sizes (:class:`ImportanceSampling`:
Poisson rates times ``rate_factor``, exponential size scale times ``size_factor``)
with likelihood-ratio weights, for lives whose POF is dominated by rare large damages.

Random streams: the lives are cut into fixed blocks of :data:`STREAM_BLOCK` lives;
block ``b`` draws from ``SeedSequence(seed).spawn(n_blocks)[b]`` and the per-block
moments are combined in block order at the end. Work chunks (``chunk_size``, rounded
up to whole blocks) only group blocks for the workers, so results are bitwise the same
for any ``chunk_size``, number of workers and backend (serial, local cores with
joblib, Dask); they depend on the seed alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from flutterrisk.checks import check_memory, positive
from flutterrisk.errors import InputError
from flutterrisk.life.model import (
    DamageType,
    Inspection,
    Repair,
    ResidualFlutterModel,
    RuleOfMixturesModel,
    check_types,
    default_damage_types,
    default_inspections,
)
from flutterrisk.life.residual import TabulatedResidual
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED, Gumbel

__all__ = [
    "STREAM_BLOCK",
    "ImportanceSampling",
    "LifeConfig",
    "LifePrimitives",
    "memory_estimate",
    "run_kernel",
    "run_reference",
    "sample_primitives",
    "seed_sequence",
    "simulate_lives",
]


_U_EPS = 2.0 ** -54  # shifts Generator.random() from [0, 1) into the open (0, 1)
#: lives per random-stream block (fixed: changing it changes the streams)
STREAM_BLOCK = 8192
#: memory per random-stream block held until the end of a run: its spawned SeedSequence
#: and list slots (394 B measured with tracemalloc, NumPy 2, CPython 3.12)
_BYTES_PER_BLOCK = 400
#: memory per life of ``keep_lives``: six 8-byte arrays, held per chunk then concatenated
_BYTES_PER_KEPT_LIFE = 2 * 6 * 8


@dataclass(frozen=True)
class ImportanceSampling:
    """Importance sampling of damage arrivals and sizes.

    Damage counts are drawn with Poisson means times ``rate_factor`` and size excesses
    with exponential scale times ``size_factor`` (a number, or a mapping from damage-type
    name to factor, 1 for types left out); each life carries the likelihood
    ratio ``prod_types (1/f_r)^n exp(lam (f_r - 1)) * prod_damages f_s exp(-e/theta +
    e/(theta f_s))``, so weighted averages stay unbiased.

    ``flutter_speed``: optional proposal distribution of the undamaged ``X`` (e.g. the
    virtual-test mixture with wider components, to reach its far left tail at large
    margins); the weight gains ``f_X(x) / g(x)``. Both the configuration's
    distribution and the proposal need a density (``logpdf``).

    Attributes
    ----------
    rate_factor : float or mapping of str to float
        Factor on the Poisson means of the damage counts (> 0), overall or per type.
    size_factor : float or mapping of str to float
        Factor on the exponential scale of the size excesses (> 0), overall or per type.
    flutter_speed : distribution, optional
        Proposal of the undamaged ``X`` (with ``sample`` and ``logpdf``); None to draw
        ``X`` from the configuration's distribution.
    """

    rate_factor: float | Mapping[str, float] = 1.0
    size_factor: float | Mapping[str, float] = 1.0
    flutter_speed: Any = None

    def __post_init__(self) -> None:
        for name in ("rate_factor", "size_factor"):
            v = getattr(self, name)
            if isinstance(v, Mapping):
                object.__setattr__(self, name, {str(k): positive(f"{name}[{k!r}]", x)
                                                for k, x in v.items()})
            else:
                object.__setattr__(self, name, positive(name, v))
        if self.flutter_speed is not None and not (hasattr(self.flutter_speed, "sample")
                                                   and hasattr(self.flutter_speed, "logpdf")):
            raise InputError("importance flutter_speed must be a distribution with a density")

    def factors(self, names: Sequence[str]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Rate and size factors per damage type (1 for types a mapping leaves out)."""
        def per(v: float | Mapping[str, float]) -> NDArray[np.float64]:
            if isinstance(v, Mapping):
                unknown = set(v) - set(names)
                if unknown:
                    raise InputError(f"importance factors for unknown damage types "
                                     f"{sorted(unknown)}")
                return np.array([v.get(n, 1.0) for n in names])
            return np.full(len(names), float(v))
        return per(self.rate_factor), per(self.size_factor)


@dataclass(frozen=True)
class LifeConfig:
    """Everything that defines the population of lives.

    Parameters
    ----------
    life_hours : float
        Service life, flight hours (reference study: 60,000).
    skin_area : float
        Torsion-box skin area, m^2 (assumed 12 m^2: two skins of a ~6 m^2 fin box).
    damage_types : sequence of DamageType
    inspections : sequence of Inspection
    repair : Repair
    size_multiplier : float
        Factor on the sampled sizes (METHOD.md: 2, for conservatism).
    element_width : (float, float)
        Element width ``W`` at root and tip, mm (METHOD.md: 250-450 mm).
    airspeed : Gumbel
        Life-maximum airspeed of one full life (units of V_D); [E7] by default.
    margin : float
        Design margin ``m``: the new structure flutters at ``m X V_D``.
    flutter_speed : FlutterSpeedDistribution, optional
        Distribution of the undamaged ``X`` (units of ``V_DFS``) sampled per life, e.g.
        the virtual tests' empirical distribution; None: ``X = 1``.
    threshold : float, optional
        Flutter speed (units of V_D) below which time is counted as "below margin";
        default the certification margin 1.15.
    """

    life_hours: float = 60_000.0
    skin_area: float = 12.0
    damage_types: tuple[DamageType, ...] = field(default_factory=default_damage_types)
    inspections: tuple[Inspection, ...] = field(default_factory=default_inspections)
    repair: Repair = field(default_factory=Repair)
    size_multiplier: float = 2.0
    element_width: tuple[float, float] = (450.0, 250.0)
    airspeed: Gumbel = FLAPS_RETRACTED
    margin: float = 1.15
    flutter_speed: Any = None
    threshold: float = 1.15

    def __post_init__(self) -> None:
        object.__setattr__(self, "life_hours", positive("life_hours", self.life_hours))
        object.__setattr__(self, "skin_area", positive("skin_area (m^2)", self.skin_area))
        object.__setattr__(self, "damage_types", check_types(self.damage_types))
        insp = tuple(self.inspections)
        for i in insp:
            if not isinstance(i, Inspection):
                raise InputError(f"inspections must be Inspection, got {type(i).__name__}")
        names = [i.name for i in insp]
        if len(set(names)) != len(names):
            raise InputError(f"inspection names must be unique, got {names}")
        object.__setattr__(self, "inspections", insp)
        if not isinstance(self.repair, Repair):
            raise InputError("repair must be a Repair")
        object.__setattr__(self, "size_multiplier",
                           positive("size_multiplier", self.size_multiplier))
        w = tuple(positive(f"element_width[{k}] (mm)", v)
                  for k, v in enumerate(self.element_width))
        if len(w) != 2:
            raise InputError(f"element_width must be (root, tip), got {self.element_width!r}")
        object.__setattr__(self, "element_width", w)
        if not isinstance(self.airspeed, Gumbel):
            raise InputError("airspeed must be a Gumbel (the kernel uses its closed-form CDF)")
        object.__setattr__(self, "margin", positive("margin", self.margin))
        object.__setattr__(self, "threshold", positive("threshold", self.threshold))
        if self.flutter_speed is not None and not hasattr(self.flutter_speed, "sample"):
            raise InputError("flutter_speed must be a FlutterSpeedDistribution or None")

    @property
    def type_names(self) -> tuple[str, ...]:
        """Damage type names."""
        return tuple(d.name for d in self.damage_types)

    @property
    def inspection_names(self) -> tuple[str, ...]:
        """Inspection programme names."""
        return tuple(i.name for i in self.inspections)

    def expected_damages(self) -> NDArray[np.float64]:
        """Mean number of damages per life of each type (Poisson means)."""
        return np.array([d.rate * self.skin_area * self.life_hours for d in self.damage_types])


def seed_sequence(rng: Any) -> np.random.SeedSequence:
    """The :class:`numpy.random.SeedSequence` of a random-state argument (its blocks'
    seeds are spawned from it).

    Parameters
    ----------
    rng : int, SeedSequence, Generator or None
        A seed, a seed sequence (returned as is), a generator (one draw from it seeds
        the sequence) or None (fresh entropy).

    Returns
    -------
    numpy.random.SeedSequence

    Raises
    ------
    InputError
        Any other type.
    """
    if isinstance(rng, np.random.SeedSequence):
        return rng
    if isinstance(rng, np.random.Generator):
        return np.random.SeedSequence(int(rng.integers(0, 2**63)))
    if rng is None or isinstance(rng, int | np.integer):
        return np.random.SeedSequence(None if rng is None else int(rng))
    raise InputError(f"rng must be an int, a SeedSequence, a Generator or None, got {rng!r}")


@dataclass(frozen=True)
class LifePrimitives:
    """The primitive random variables of a block of lives (:func:`sample_primitives`):
    the arrays the kernel and the reference read.

    Attributes
    ----------
    n : int
        Lives.
    life : float
        The service life (FH).
    v0 : ndarray, shape (n,)
        Each life's undamaged flutter speed (units of ``V_D``).
    counts : ndarray, shape (types, n)
        Damages of each type per life.
    dmg_off : ndarray, shape (n + 1,)
        Offsets of each life's damages in the per-damage arrays.
    damage_life, damage_type : ndarray, shape (damages,)
        Each damage's life and type index (sorted by life).
    arrival : ndarray, shape (damages,)
        Arrival times (FH).
    size : ndarray, shape (damages,)
        Sizes (mm), the size multiplier applied.
    x, y : ndarray, shape (damages,)
        Spanwise (0 root .. 1 tip) and chordwise locations [-].
    width : ndarray, shape (damages,)
        Element width at ``x`` (mm).
    resid : ndarray, shape (damages,)
        Residual stiffness fraction of the damage's type [-].
    restored : ndarray, shape (damages,)
        Stiffness fraction a repair restores [-].
    mass : ndarray, shape (damages,)
        Mass a repair adds (kg).
    u_det : ndarray, shape (damages, inspections)
        Uniforms of the detection trials.
    pod : ndarray, shape (damages, inspections)
        Probability of detection of each damage per inspection programme.
    insp_dt : ndarray, shape (inspections,)
        Inspection intervals (FH; 0: scheduled times instead).
    insp_pin : ndarray, shape (inspections,)
        Per-inspection detection probability factor (0: none).
    times : ndarray
        The scheduled inspection times of all programmes (FH), concatenated.
    times_off : ndarray, shape (inspections + 1,)
        Offsets of each programme's times in ``times``.
    u_plain : ndarray
        Uniforms of the plain estimator (empty without it).
    u_off : ndarray, shape (n + 1,)
        Offsets of each life's uniforms in ``u_plain``.
    logw : ndarray, shape (n,)
        Log importance weight of each life.
    """

    n: int
    life: float
    v0: NDArray[np.float64]
    counts: NDArray[np.int64]
    dmg_off: NDArray[np.int64]
    damage_life: NDArray[np.int64]
    damage_type: NDArray[np.int64]
    arrival: NDArray[np.float64]
    size: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    width: NDArray[np.float64]
    resid: NDArray[np.float64]
    restored: NDArray[np.float64]
    mass: NDArray[np.float64]
    u_det: NDArray[np.float64]
    pod: NDArray[np.float64]
    insp_dt: NDArray[np.float64]
    insp_pin: NDArray[np.float64]
    times: NDArray[np.float64]
    times_off: NDArray[np.int64]
    u_plain: NDArray[np.float64]
    u_off: NDArray[np.int64]
    logw: NDArray[np.float64]

    def to_dict(self) -> dict[str, Any]:
        """The fields by name (the arrays themselves, not copies)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def sample_primitives(cfg: LifeConfig, n: int, rng: np.random.Generator,
                      importance: ImportanceSampling | None, do_plain: bool,
                      n_seg: int) -> LifePrimitives:
    """Primitive random variables of ``n`` lives (shared by the kernel and the reference).

    Parameters
    ----------
    cfg : LifeConfig
        The population.
    n : int
        Lives.
    rng : numpy.random.Generator
        The stream, consumed in a fixed order.
    importance : ImportanceSampling or None
        Importance sampling of the flutter speed, arrivals and sizes.
    do_plain : bool
        Also draw the uniforms of the plain estimator.
    n_seg : int
        Time segments of the residual model (the plain estimator's uniforms per life).

    Returns
    -------
    LifePrimitives
        The arrays the kernels read: per life ``v0`` (units of ``V_D``), ``counts``,
        ``logw`` (log importance weight); per damage ``damage_life``, ``damage_type``,
        ``arrival`` (FH), ``size`` and ``width`` (mm), ``x``, ``y``, ``resid``,
        ``restored``, ``mass`` (kg), ``u_det``, ``pod``; the inspections' ``insp_dt``,
        ``insp_pin``, ``times``; offsets ``dmg_off``, ``times_off``, ``u_off``; and
        ``n``, ``life`` (FH), ``u_plain``.
    """
    types = cfg.damage_types
    L = cfg.life_hours
    nt = len(types)
    fr, fs_t = (importance.factors(cfg.type_names) if importance
                else (np.ones(nt), np.ones(nt)))
    lam = cfg.expected_damages()
    logw = np.zeros(n)
    proposal = importance.flutter_speed if importance else None
    if proposal is not None:
        if cfg.flutter_speed is None:
            raise InputError("importance flutter_speed needs cfg.flutter_speed")
        xs = np.asarray(proposal.sample(n, rng), dtype=float)
        with np.errstate(all="ignore"):
            logw += (np.asarray(cfg.flutter_speed.logpdf(xs))
                     - np.asarray(proposal.logpdf(xs)))
        v0 = cfg.margin * xs
    else:
        v0 = cfg.margin * (np.ones(n) if cfg.flutter_speed is None
                           else np.asarray(cfg.flutter_speed.sample(n, rng), dtype=float))
    if not np.all(np.isfinite(v0) & (v0 > 0)):
        raise InputError("flutter_speed sampled non-positive or non-finite speeds")
    counts = np.stack([rng.poisson(lam[t] * fr[t], size=n) for t in range(nt)])  # (types, n)
    dl = np.concatenate([np.repeat(np.arange(n), counts[t]) for t in range(len(types))])
    dt_ = np.concatenate([np.full(int(counts[t].sum()), t) for t in range(len(types))])
    order = np.argsort(dl, kind="stable")
    dmg_life, dmg_type = dl[order].astype(np.int64), dt_[order].astype(np.int64)
    nd = dmg_life.size
    theta = np.array([d.size_scale for d in types])[dmg_type]
    d0 = np.array([d.size_threshold for d in types])[dmg_type]
    fs = fs_t[dmg_type]
    excess = rng.exponential(1.0, size=nd) * theta * fs
    arrival = rng.random(nd) * L
    x = rng.random(nd)
    y = rng.random(nd)
    u_det = rng.random((nd, len(cfg.inspections))) + _U_EPS
    size = cfg.size_multiplier * (d0 + excess)
    w0, w1 = cfg.element_width
    width = w0 + (w1 - w0) * x
    if importance is not None and (np.any(fr != 1.0) or np.any(fs_t != 1.0)):
        logw += np.sum(counts * (-np.log(fr))[:, None] + (lam * (fr - 1.0))[:, None], axis=0)
        lr = np.log(fs) - excess / theta + excess / (theta * fs)
        logw += np.bincount(dmg_life, lr, minlength=n)
    # detection acts on the physical size: the size multiplier is a conservatism of the
    # stiffness effect and must not make damages easier to find
    true_size = d0 + excess
    pod = np.zeros((nd, len(cfg.inspections)))
    for k, insp in enumerate(cfg.inspections):
        for t, d in enumerate(types):
            curve = insp.pod_for(d.name)
            sel = dmg_type == t
            if curve is not None and sel.any():
                pod[sel, k] = curve(true_size[sel])
    insp_dt = np.array([i.interval if i.interval is not None else 0.0 for i in cfg.inspections])
    insp_pin = np.array([i.per_inspection or 0.0 for i in cfg.inspections])
    sched = [np.asarray(i.times, dtype=float) if i.times is not None else np.zeros(0)
             for i in cfg.inspections]
    times = np.concatenate(sched) if sched else np.zeros(0)
    times_off = np.concatenate([[0], np.cumsum([s.size for s in sched])]).astype(np.int64)
    n_per = counts.sum(axis=0)
    dmg_off = np.concatenate([[0], np.cumsum(n_per)]).astype(np.int64)
    if do_plain:
        n_u = n_seg + 2 * n_per
        u_off = np.concatenate([[0], np.cumsum(n_u)]).astype(np.int64)
        u_plain = rng.random(int(u_off[-1])) + _U_EPS
    else:
        u_off = np.zeros(n + 1, dtype=np.int64)
        u_plain = np.zeros(0)
    rep = cfg.repair
    resid = np.array([d.residual_stiffness for d in types])[dmg_type]
    return LifePrimitives(
        n=n, life=L, v0=v0, counts=counts, dmg_off=dmg_off,
        damage_life=dmg_life, damage_type=dmg_type, arrival=arrival, size=size,
        x=x, y=y, width=width, resid=resid,
        restored=np.full(nd, rep.restored_fraction), mass=np.full(nd, rep.added_mass),
        u_det=u_det, pod=pod, insp_dt=insp_dt, insp_pin=insp_pin, times=times,
        times_off=times_off, u_plain=u_plain, u_off=u_off, logw=logw,
    )


def run_kernel(p: LifePrimitives, model: RuleOfMixturesModel | TabulatedResidual,
               cfg: LifeConfig, do_plain: bool) -> tuple[Any, ...]:
    """The numba kernel on primitives ``p`` (rule-of-mixtures model or a residual table).

    Parameters
    ----------
    p : LifePrimitives
        The primitives (:func:`sample_primitives`).
    model : RuleOfMixturesModel or TabulatedResidual
        The residual flutter-speed model.
    cfg : LifeConfig
        The population (airspeed and threshold).
    do_plain : bool
        Also form the plain estimator's failure flags.

    Returns
    -------
    tuple
        ``(log_surv, below, fail, det_time, det_prog)``: per life the log survival
        probability, the fraction of the life below ``cfg.threshold`` and the plain
        estimator's failure flag (int8); per damage the detection time (FH; inf: not
        found) and the finding inspection (-1: not found).
    """
    from flutterrisk.life._kernels import life_kernel, tabulated_kernel

    a = cfg.airspeed
    if isinstance(model, TabulatedResidual):
        return tabulated_kernel(p.dmg_off, p.arrival, p.damage_type, p.size,
                                p.x, p.y, p.width, p.u_det, p.pod, p.v0,
                                p.insp_dt, p.insp_pin, p.times, p.times_off,
                                *model.kernel_args(), int(model.time_segments),
                                float(p.life), a.mu, a.beta, cfg.threshold, p.u_plain,
                                p.u_off, bool(do_plain))
    return life_kernel(p.dmg_off, p.arrival, p.size, p.x, p.width, p.resid,
                       p.restored, p.mass, p.u_det, p.pod, p.v0, p.insp_dt,
                       p.insp_pin, p.times, p.times_off, model.params(),
                       int(model.time_segments), float(p.life), a.mu, a.beta,
                       cfg.threshold, p.u_plain, p.u_off, bool(do_plain))


def run_reference(p: LifePrimitives, model: Any, cfg: LifeConfig,
                  do_plain: bool) -> tuple[Any, ...]:
    """The NumPy reference (any residual model) on primitives ``p``.

    Parameters
    ----------
    p : LifePrimitives
        The primitives (:func:`sample_primitives`).
    model : ResidualFlutterModel
        Any residual flutter-speed model.
    cfg : LifeConfig
        The population (airspeed, threshold, damage type names).
    do_plain : bool
        Also form the plain estimator's failure flags.

    Returns
    -------
    tuple
        The outputs of :func:`run_kernel`.
    """
    from flutterrisk.life._reference import life_reference

    a = cfg.airspeed
    return life_reference(p, model, a.mu, a.beta, cfg.threshold, do_plain, cfg.type_names)


@dataclass(frozen=True)
class _Task:
    cfg: LifeConfig
    model: Any
    engine: str
    importance: ImportanceSampling | None
    do_plain: bool
    keep_lives: bool

    def __call__(self, seeds: list[np.random.SeedSequence], sizes: list[int]
                 ) -> list[dict[str, Any]]:
        return _run_chunk(self, seeds, sizes)


def _moments(y: NDArray[np.float64]) -> tuple[float, float, float]:
    n = float(y.size)
    m = float(np.mean(y)) if y.size else 0.0
    return n, m, float(np.sum((y - m) ** 2))


def _run_chunk(task: _Task, seeds: list[np.random.SeedSequence], sizes: list[int]
               ) -> list[dict[str, Any]]:
    """A work chunk: its stream blocks one after the other."""
    return [_run_block(task, s, n) for s, n in zip(seeds, sizes, strict=True)]


def _run_block(task: _Task, seed: np.random.SeedSequence, n: int) -> dict[str, Any]:
    cfg = task.cfg
    rng = np.random.default_rng(seed)
    n_seg = int(task.model.time_segments)
    p = sample_primitives(cfg, n, rng, task.importance, task.do_plain, n_seg)
    if task.engine == "numba":
        log_surv, below, fail, _, det_prog = run_kernel(p, task.model, cfg, task.do_plain)
    else:
        log_surv, below, fail, _, det_prog = run_reference(p, task.model, cfg, task.do_plain)
    w = np.exp(p.logw)
    cond = -np.expm1(log_surv)
    ni, nt = len(cfg.inspections), len(cfg.damage_types)
    found = det_prog >= 0
    wd = w[p.damage_life]
    det = np.zeros((ni, nt))
    np.add.at(det, (det_prog[found], p.damage_type[found]), wd[found])
    out: dict[str, Any] = {
        "cond": _moments(w * cond),
        "plain": _moments(w * fail) if task.do_plain else (0.0, 0.0, 0.0),
        "damages": (p.counts * w).sum(axis=1),
        "detections": det,
        "below": float(np.sum(w * below)),
        "any_below": float(np.sum(w * (below > 0))),
        "weight": float(np.sum(w)),
    }
    if task.keep_lives:
        out["lives"] = {"conditional_pof": cond, "fail": fail, "weight": w,
                        "life_time_below": below, "n_damages": p.counts.sum(axis=0),
                        "n_repairs": np.bincount(p.damage_life, found.astype(float),
                                               minlength=n).astype(np.int64)}
    return out


def _combine(parts: Sequence[tuple[float, float, float]]) -> tuple[float, float, float]:
    """Chan et al. pairwise combination of (count, mean, M2)."""
    n, m, m2 = 0.0, 0.0, 0.0
    for nb, mb, m2b in parts:
        if nb == 0:
            continue
        tot = n + nb
        d = mb - m
        m += d * nb / tot
        m2 += m2b + d * d * n * nb / tot
        n = tot
    return n, m, m2


def _same(task: _Task) -> _Task:
    """The task itself (a Dask future the scheduler can recompute, see :func:`_map`)."""
    return task


def _map(task: _Task, seeds: list[list[np.random.SeedSequence]], sizes: list[list[int]],
         workers: int, scheduler: Any) -> list[list[dict[str, Any]]]:
    """Serial, joblib (loky) or Dask, the backend selection of
    :func:`flutterrisk.virtual_tests.runner.run_batch` (scheduler overrides workers);
    results in chunk order."""
    if scheduler is not None:
        from flutterrisk.virtual_tests.runner import dask_client

        with dask_client(scheduler) as client:
            # the task as a computed future, not scattered data: a cluster that loses
            # the workers holding scattered data cannot recover it ("lost scattered
            # data", the future cancelled), while the scheduler recomputes this one
            # (tests/life/test_life_dask_recovery.py kills a worker mid-run)
            fut_task = client.submit(_same, task, pure=False)
            futs = client.map(_run_chunk, [fut_task] * len(seeds), seeds, sizes, pure=False)
            return list(client.gather(futs))
    if workers > 1 and len(seeds) > 1:
        from joblib import Parallel, delayed

        return list(Parallel(n_jobs=workers, backend="loky")(
            delayed(_run_chunk)(task, s, m) for s, m in zip(seeds, sizes, strict=True)))
    return [_run_chunk(task, s, m) for s, m in zip(seeds, sizes, strict=True)]


def memory_estimate(n_lives: int, keep_lives: bool = False) -> tuple[float, str]:
    """Memory of :func:`simulate_lives` that grows with ``n_lives`` [bytes], and how.

    The random-stream blocks (one SeedSequence per :data:`STREAM_BLOCK` lives, all
    spawned up front) and, with ``keep_lives``, the per-life arrays. The working set of a
    chunk (bounded by ``chunk_size``, a few hundred MB at most) is not counted.

    Parameters
    ----------
    n_lives : int
        Lives simulated.
    keep_lives : bool, optional
        Whether the per-life arrays are kept.

    Returns
    -------
    (float, str)
        The estimate [bytes] and how it is made (for a message).
    """
    blocks = -(-int(n_lives) // STREAM_BLOCK)
    nbytes = float(blocks) * _BYTES_PER_BLOCK
    how = f"{blocks:.3g} random-stream blocks of {STREAM_BLOCK} lives x {_BYTES_PER_BLOCK} B"
    if keep_lives:
        nbytes += float(n_lives) * _BYTES_PER_KEPT_LIFE
        how += f" + {_BYTES_PER_KEPT_LIFE} B per kept life"
    return nbytes, how


def simulate_lives(
    cfg: LifeConfig | None = None,
    n_lives: int = 100_000,
    *,
    model: ResidualFlutterModel | None = None,
    estimator: str = "both",
    importance: ImportanceSampling | None = None,
    rng: Any = None,
    chunk_size: int = 65_536,
    workers: int = 1,
    scheduler: Any = None,
    engine: str = "auto",
    keep_lives: bool = False,
) -> xr.Dataset:
    """Monte Carlo of ``n_lives`` service lives; fleet-average life POF and statistics.

    Parameters
    ----------
    cfg : LifeConfig, optional
        The population (default :class:`LifeConfig`).
    n_lives : int
        Number of simulated lives.
    model : ResidualFlutterModel, optional
        Residual flutter-speed model; default :class:`RuleOfMixturesModel`.
    estimator : {"conditional", "plain", "both"}
        Which POF estimators to form (plain needs extra uniforms).
    importance : ImportanceSampling, optional
        Importance sampling of arrivals and sizes (weights applied to every output).
    rng : int, SeedSequence, Generator or None
        Seed of the chunk streams.
    chunk_size : int
        Lives per work chunk, rounded up to whole stream blocks (no effect on results).
    workers : int
        Local processes (joblib/loky); ``scheduler`` (Dask address or Client) overrides.
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler to run the chunks on instead of ``workers``.
    engine : {"auto", "numba", "numpy"}
        "numba" needs :class:`RuleOfMixturesModel` or a
        :class:`~flutterrisk.life.residual.TabulatedResidual` (a surrogate tabulated
        once, built for ``cfg``); "auto" picks it when possible.
    keep_lives : bool
        Also return the per-life arrays (dimension ``life``).

    Returns
    -------
    xarray.Dataset
        ``pof``/``pof_se`` (dim ``estimator``), ``damages`` and ``repairs`` per life
        (dim ``damage_type``), ``detections`` per life (dims ``inspection``,
        ``damage_type``), ``time_below`` (mean fraction of the life with flutter speed
        below ``cfg.threshold``) and ``p_below`` (probability of any such time).
    """
    cfg = LifeConfig() if cfg is None else cfg
    if not isinstance(cfg, LifeConfig):
        raise InputError("cfg must be a LifeConfig")
    n_lives = int(positive("n_lives", n_lives))
    check_memory(f"n_lives = {n_lives}", *memory_estimate(n_lives, keep_lives))
    chunk_size = int(positive("chunk_size", chunk_size))
    if int(workers) != workers or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    if estimator not in ("conditional", "plain", "both"):
        raise InputError(f"estimator must be 'conditional', 'plain' or 'both', got {estimator!r}")
    if model is None:
        model = RuleOfMixturesModel()
    if not isinstance(model, ResidualFlutterModel):
        raise InputError("model must be callable(DamageState) with a time_segments attribute")
    ts = model.time_segments
    if int(ts) != ts or ts < 1:
        raise InputError(f"model.time_segments must be an integer >= 1, got {ts!r}")
    kernel_model = type(model) in (RuleOfMixturesModel, TabulatedResidual)
    if isinstance(model, TabulatedResidual):
        model.check_config(cfg)
    if engine == "auto":
        engine = "numba" if kernel_model else "numpy"
    if engine not in ("numba", "numpy"):
        raise InputError(f"engine must be 'auto', 'numba' or 'numpy', got {engine!r}")
    if engine == "numba" and not kernel_model:
        raise InputError("engine='numba' supports only RuleOfMixturesModel and TabulatedResidual "
                         "(tabulate a surrogate with TabulatedResidual.from_surrogate); use "
                         "engine='numpy'")
    if importance is not None and not isinstance(importance, ImportanceSampling):
        raise InputError("importance must be an ImportanceSampling or None")
    do_plain = estimator in ("plain", "both")
    n_blocks = -(-n_lives // STREAM_BLOCK)
    block_seeds = seed_sequence(rng).spawn(n_blocks)
    block_sizes = [min(STREAM_BLOCK, n_lives - b * STREAM_BLOCK) for b in range(n_blocks)]
    per = max(1, -(-chunk_size // STREAM_BLOCK))
    seeds = [block_seeds[i:i + per] for i in range(0, n_blocks, per)]
    sizes = [block_sizes[i:i + per] for i in range(0, n_blocks, per)]
    task = _Task(cfg, model, engine, importance, do_plain, keep_lives)
    parts = [b for chunk in _map(task, seeds, sizes, int(workers), scheduler) for b in chunk]
    return _dataset(cfg, parts, estimator, keep_lives, n_lives)


def _dataset(cfg: LifeConfig, parts: list[dict[str, Any]], estimator: str, keep: bool,
             n: int) -> xr.Dataset:
    ests = [e for e in ("conditional", "plain") if estimator in (e, "both")]
    pof, se = [], []
    for e in ests:
        key = "cond" if e == "conditional" else "plain"
        nn, m, m2 = _combine([p[key] for p in parts])
        pof.append(m)
        se.append(math.sqrt(m2 / (nn - 1) / nn) if nn > 1 else math.nan)
    det = np.sum([p["detections"] for p in parts], axis=0) / n
    ds = xr.Dataset(
        {
            "pof": ("estimator", np.array(pof)),
            "pof_se": ("estimator", np.array(se)),
            "damages": ("damage_type", np.sum([p["damages"] for p in parts], axis=0) / n),
            "detections": (("inspection", "damage_type"), det),
            "repairs": ("damage_type", det.sum(axis=0)),
            "time_below": ((), sum(p["below"] for p in parts) / n),
            "p_below": ((), sum(p["any_below"] for p in parts) / n),
            "mean_weight": ((), sum(p["weight"] for p in parts) / n),
        },
        coords={"estimator": ests, "damage_type": list(cfg.type_names),
                "inspection": list(cfg.inspection_names)},
        attrs={"n_lives": n, "life_hours": cfg.life_hours, "margin": cfg.margin,
               "threshold": cfg.threshold, "airspeed_mu": cfg.airspeed.mu,
               "airspeed_beta": cfg.airspeed.beta},
    )
    ds["pof"].attrs["long_name"] = "fleet-average life probability of flutter failure"
    ds["pof_se"].attrs["long_name"] = "Monte Carlo standard error of pof (one sigma)"
    ds["damages"].attrs["units"] = "per life"
    ds["time_below"].attrs["units"] = "fraction of life"
    if keep:
        for k in parts[0]["lives"]:
            ds[k] = ("life", np.concatenate([p["lives"][k] for p in parts]))
    return ds

