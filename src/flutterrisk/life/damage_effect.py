"""The life stage's damage model from the virtual tests, and what the job derives from it.

- :func:`load_damage_surrogate`: a zoned damage surrogate artifact
  (:mod:`flutterrisk.surrogates.damage`, card ``kind = "damage_ratio"``) and its zone
  frames; :func:`damage_residual_model` tabulates it for a
  :class:`~flutterrisk.life.simulate.LifeConfig` (the numba kernel reads the table,
  :class:`~flutterrisk.life.residual.TabulatedResidual`), with the damage zones side by
  side in the life model's chordwise coordinate by area
  (:func:`~flutterrisk.life.residual.zone_edges`);
- :func:`placed_damage_effect`: mean, SD and worst ratio of one damage placed as
  ``flutterrisk sample --damage size=150mm`` places it (uniformly over the fin box
  skins' elements), as a residual model predicts it;
- :func:`extra_margin_for_damage`: the design margin at which the damaged life POF
  equals the undamaged life POF at the certification margin, by bisection on common
  random numbers, with an interval from the Monte Carlo standard errors;
- :func:`heaviest_lives`: the lives that carry the damaged life POF, with their damages
  (the primitives of their random-stream blocks drawn again), for a re-solve on the
  direct chain (:func:`resolve_on_chain`).

Each returns a dataclass (:class:`PlacedDamageEffect`, :class:`ExtraMarginForDamage`,
:class:`HeaviestLives`, :class:`ResolvedLife`) whose ``to_dict()`` is the dict these
functions returned before issue 26 (the JSON of the job's summary and of the analyses).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

from flutterrisk.errors import InputError
from flutterrisk.life.model import DamageType
from flutterrisk.life.residual import (
    TabulatedResidual,
    damage_surrogate_table,
    single_damage_ratios,
    zone_edges,
    zone_of,
)
from flutterrisk.life.simulate import (
    STREAM_BLOCK,
    ImportanceSampling,
    LifeConfig,
    LifePrimitives,
    sample_primitives,
    seed_sequence,
    simulate_lives,
)

__all__ = [
    "DAMAGE_SURROGATE_KIND",
    "ExtraMarginForDamage",
    "HeaviestLives",
    "HeavyLife",
    "LifeDamage",
    "PlacedDamageEffect",
    "ResolvedLife",
    "all_damages_ratio",
    "bisect_decreasing",
    "damage_residual_model",
    "damage_skin_area",
    "extra_margin_for_damage",
    "heaviest_lives",
    "life_coordinates",
    "load_damage_surrogate",
    "no_damage",
    "placed_damage_effect",
    "resolve_on_chain",
]

#: card ``kind`` of a zoned damage surrogate
DAMAGE_SURROGATE_KIND = "damage_ratio"


def load_damage_surrogate(folder: str | Path) -> tuple[Any, list[Any]]:
    """A damage surrogate artifact and its zone frames.

    Parameters
    ----------
    folder : str or Path
        The surrogate artifact's folder.

    Returns
    -------
    artifact : SurrogateArtifact
        The loaded artifact (card ``kind`` :data:`DAMAGE_SURROGATE_KIND`).
    frames : list of ZoneFrame
        Its zone frames, in the card's order.

    Raises
    ------
    InputError
        Not an artifact (see :func:`flutterrisk.surrogates.artifact.load_surrogate`) or
        not a damage surrogate (card ``kind``).
    """
    from flutterrisk.surrogates.artifact import load_surrogate
    from flutterrisk.surrogates.damage import ZoneFrame

    art = load_surrogate(folder)
    if art.card.get("kind") != DAMAGE_SURROGATE_KIND:
        raise InputError(f"surrogate {str(folder)!r} is not a damage surrogate (its card has "
                         f"kind {art.card.get('kind')!r}, expected "
                         f"{DAMAGE_SURROGATE_KIND!r}; train one with "
                         "analyses/damage_campaign.py)")
    frames = [ZoneFrame.from_dict(z) for z in art.card.get("zones") or []]
    if not frames:
        raise InputError(f"damage surrogate {str(folder)!r}: its card lists no zones")
    return art, frames


def damage_skin_area(frames: Sequence[Any], length_unit_m: float) -> float:
    """Total damage-zone area [m^2] (the life model's ``skin_area``: rates per area).

    Parameters
    ----------
    frames : sequence of ZoneFrame
        The zone frames (``area`` in deck length unit squared).
    length_unit_m : float
        Metres per deck length unit.

    Returns
    -------
    float
        The sum of the zones' areas (m^2).
    """
    return float(sum(f.area for f in frames)) * float(length_unit_m) ** 2


def damage_residual_model(art: Any, frames: Sequence[Any], cfg: LifeConfig, *,
                          combine: str = "loss_sum", damping_growth: float = 1.0,
                          damping_sensitivity: float = 0.0) -> TabulatedResidual:
    """The surrogate tabulated for ``cfg``, with the damping factor of the life model.

    The table is :func:`~flutterrisk.life.residual.damage_surrogate_table`'s. Its
    spanwise and chordwise resolution is the card's ``table`` entry (``x_points``,
    ``chord_points``) when it has one: a surrogate whose inputs change from element to
    element (the element sensitivities) needs several nodes per element station; else
    the table's defaults.

    Parameters
    ----------
    art : SurrogateArtifact
        The damage surrogate (:func:`load_damage_surrogate`).
    frames : sequence of ZoneFrame
        Its zone frames.
    cfg : LifeConfig
        The life configuration the table serves (damage types, repair, element width).
    combine : {"loss_sum", "product", "min"}
        How single-damage ratios combine in an interval with several damages.
    damping_growth, damping_sensitivity : float
        The damping factor (as :class:`~flutterrisk.life.residual.TabulatedResidual`);
        defaults 1 and 0 (none).

    Returns
    -------
    TabulatedResidual
        The table.
    """
    res = art.card.get("table") or {}
    kw = {k: int(res[k]) for k in ("x_points", "chord_points") if k in res}
    tab = damage_surrogate_table(art.model.predict, frames, cfg,
                                 length_unit_m=float(art.card.get("length_unit_m", 1.0)),
                                 combine=combine, **kw)
    return dataclasses.replace(tab, damping_growth=float(damping_growth),
                               damping_sensitivity=float(damping_sensitivity))


def life_coordinates(frames: Sequence[Any], zone: str, centroids: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Life-model ``(x, y)`` of element centroids [deck length] of one zone.

    Parameters
    ----------
    frames : sequence of ZoneFrame
        The surrogate's zone frames.
    zone : str
        The zone's name, one of the frames'.
    centroids : ndarray, shape (n, 3)
        Element centroids (deck length unit).

    Returns
    -------
    x : ndarray, shape (n,)
        Spanwise position in the zone (0 root .. 1 tip).
    y : ndarray, shape (n,)
        Chordwise life-model coordinate, inside the zone's band (:func:`zone_edges`),
        at least ``1e-4`` of the band width off its edges.
    """
    names = [f.name for f in frames]
    if zone not in names:
        raise InputError(f"damage zone {zone!r} is not one of the surrogate's {names}")
    i = names.index(zone)
    f = frames[i]
    c = np.asarray(centroids, dtype=float)
    s = f.span(c[:, 2])
    ch = f.chord(c[:, 0], s)
    e = zone_edges([g.area for g in frames])
    w = e[i + 1] - e[i]
    return s, e[i] + np.clip(ch, 1e-4, 1 - 1e-4) * w


@dataclass(frozen=True)
class PlacedDamageEffect:
    """What :func:`placed_damage_effect` returns: one damage placed at every location.

    Attributes
    ----------
    mean_ratio : float
        Mean flutter-speed ratio ``V_damaged / V_undamaged`` over the locations [-].
    sd_ratio : float
        Its standard deviation over the locations (ddof 1) [-].
    worst_ratio : float
        The smallest ratio [-].
    n_locations : int
        Locations (one per element).
    size_mm : float
        The damage size [mm].
    kind : str
        The damage type (``type`` of :meth:`to_dict`).
    """

    mean_ratio: float
    sd_ratio: float
    worst_ratio: float
    n_locations: int
    size_mm: float
    kind: str

    def to_dict(self) -> dict[str, Any]:
        """``mean_ratio``, ``sd_ratio``, ``worst_ratio``, ``n_locations``, ``size_mm``,
        ``type`` (the JSON keys, in this order)."""
        return {"mean_ratio": self.mean_ratio, "sd_ratio": self.sd_ratio,
                "worst_ratio": self.worst_ratio, "n_locations": self.n_locations,
                "size_mm": self.size_mm, "type": self.kind}


def placed_damage_effect(model: Any, cfg: LifeConfig, x: NDArray[np.float64],
                         y: NDArray[np.float64], size_mm: float = 150.0,
                         kind: str = "hole") -> PlacedDamageEffect:
    """Mean, SD and worst flutter-speed ratio of one damage placed at each ``(x, y)``.

    Equal weights: one location per element, as the sampler draws elements.

    Parameters
    ----------
    model : ResidualFlutterModel
        The residual model.
    cfg : LifeConfig
        The life configuration (damage types, repair, element width).
    x, y : ndarray
        Life-model locations (:func:`life_coordinates`).
    size_mm : float, optional
        The damage size (mm).
    kind : str, optional
        The damage type.

    Returns
    -------
    PlacedDamageEffect
        Mean, SD (ddof 1) and worst (the smallest) ratio over the locations, their
        number, the size and type.
    """
    r = single_damage_ratios(model, x, y, size_mm, kind, cfg)
    return PlacedDamageEffect(mean_ratio=float(np.mean(r)), sd_ratio=float(np.std(r, ddof=1)),
                              worst_ratio=float(np.min(r)), n_locations=int(r.size),
                              size_mm=float(size_mm), kind=kind)


def no_damage() -> tuple[DamageType, ...]:
    """A single damage type that never arrives (lives without damage).

    Returns
    -------
    tuple of DamageType
        One type, ``"none"``, of rate 0.
    """
    return (DamageType("none", 0.0, 1.0, 1.0),)


def _pof(cfg: LifeConfig, model: Any, n: int, seed: int,
         imp: ImportanceSampling | None) -> tuple[float, float]:
    ds = simulate_lives(cfg, n, model=model, rng=seed, estimator="conditional",
                        importance=imp)
    return float(ds.pof[0]), float(ds.pof_se[0])


#: how :func:`extra_margin_for_damage` finds the margin and its interval
_EXTRA_MARGIN_METHOD = ("bisection on ln P_d(m) - ln P_u(m_c), common random numbers; "
                        "interval: 2 standard errors of both POFs through the slope, "
                        "plus the bisection tolerance")


@dataclass(frozen=True)
class ExtraMarginForDamage:
    """What :func:`extra_margin_for_damage` returns; ``to_dict()`` is the job summary's
    ``margins.extra_margin_for_damage``.

    Attributes
    ----------
    value : float
        The extra margin ``m*/m_c - 1`` [-].
    ci_low, ci_high : float
        Its interval [-].
    margin : float
        ``m*``, the design margin at which the damaged life POF equals the target
        (units of ``V_D``).
    margin_ci : tuple of float
        ``m*``'s interval ``(low, high)`` (units of ``V_D``; a list in :meth:`to_dict`).
    certification_margin : float
        ``m_c`` (units of ``V_D``).
    target_pof : float
        ``P_u``, the undamaged life POF at ``m_c``.
    target_pof_se : float
        Its Monte Carlo standard error.
    pof_damaged_at_certification : float
        The damaged life POF at ``m_c``.
    dlnpof_dmargin : float
        ``d ln P_d / dm`` over the final bracket (per unit of margin; NaN for an empty
        bracket).
    evaluations : int
        Life runs (the undamaged one included).
    bracket : tuple of float
        The final bisection bracket ``(low, high)`` (units of ``V_D``; a list in
        :meth:`to_dict`).
    lives : int
        Lives per run.
    method : str
        How the margin and its interval were found.
    """

    value: float
    ci_low: float
    ci_high: float
    margin: float
    margin_ci: tuple[float, float]
    certification_margin: float
    target_pof: float
    target_pof_se: float
    pof_damaged_at_certification: float
    dlnpof_dmargin: float
    evaluations: int
    bracket: tuple[float, float]
    lives: int
    method: str = _EXTRA_MARGIN_METHOD

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the JSON keys, in this order; ``margin_ci`` and
        ``bracket`` as lists)."""
        return {"value": self.value, "ci_low": self.ci_low, "ci_high": self.ci_high,
                "margin": self.margin, "margin_ci": list(self.margin_ci),
                "certification_margin": self.certification_margin,
                "target_pof": self.target_pof, "target_pof_se": self.target_pof_se,
                "pof_damaged_at_certification": self.pof_damaged_at_certification,
                "dlnpof_dmargin": self.dlnpof_dmargin, "evaluations": self.evaluations,
                "bracket": list(self.bracket), "lives": self.lives, "method": self.method}


def extra_margin_for_damage(cfg: LifeConfig, model: Any, n_lives: int, seed: int,
                            importance: ImportanceSampling | None = None, *,
                            certification_margin: float = 1.15,
                            undamaged_model: Any = None, tol: float = 1e-4,
                            max_iter: int = 40) -> ExtraMarginForDamage:
    """Design margin at which the damaged life POF equals the undamaged POF at the
    certification margin; bisection, with an interval.

    ``P_d(m)`` is the damaged life POF at design margin ``m`` (``cfg`` with its damage
    types and ``model``); ``P_u`` the POF of the same lives without damage
    (``undamaged_model``, default the rule-of-mixtures model's time factors alone) at
    ``certification_margin``. Every ``P_d(m)`` uses the same seed (common random
    numbers), so ``ln P_d`` is smooth and decreasing in ``m`` and bisection on
    ``ln P_d(m) - ln P_u`` converges to ``m*`` within ``tol``. The interval adds the
    Monte Carlo error: ``m* +- (2 sqrt(s_d^2 + s_u^2) / |d ln P_d / dm| + tol)`` with
    ``s`` the relative standard errors (2 sigma).

    Parameters
    ----------
    cfg : LifeConfig
        The life configuration with its damage types (its ``margin`` is varied).
    model : ResidualFlutterModel
        The damaged residual model.
    n_lives : int
        Lives per POF evaluation.
    seed : int
        The seed of every evaluation (common random numbers).
    importance : ImportanceSampling, optional
        Importance sampling of the damaged runs.
    certification_margin : float, optional
        The certification margin ``m_c`` (> 0).
    undamaged_model : ResidualFlutterModel, optional
        The model of the lives without damage.
    tol : float, optional
        Bisection tolerance on the margin.
    max_iter : int, optional
        Bisection steps at most.

    Returns
    -------
    ExtraMarginForDamage
        The extra margin ``m*/m_c - 1`` and its interval; ``m*`` and its interval;
        ``P_u`` and its SE; the damaged POF at ``m_c``; the evaluations and the final
        bracket.
    """
    m_c = float(certification_margin)
    if not (math.isfinite(m_c) and m_c > 0):
        raise InputError(f"certification_margin must be > 0, got {certification_margin!r}")
    u_cfg = dataclasses.replace(cfg, margin=m_c, damage_types=no_damage())
    p_u, se_u = _pof(u_cfg, undamaged_model, n_lives, seed, None)
    if not p_u > 0:
        raise InputError("the undamaged life POF at the certification margin is 0: no "
                         "target for the extra margin")
    evals: list[tuple[float, float, float]] = []

    def f(m: float) -> float:
        p, se = _pof(dataclasses.replace(cfg, margin=m), model, n_lives, seed, importance)
        evals.append((m, p, se))
        return math.log(max(p, 1e-300)) - math.log(p_u)

    lo, hi = m_c, m_c * 1.05
    f_lo = f(lo)
    p_dc = evals[-1][1]
    if f_lo <= 0.0:  # damage does not raise the POF: the root is at or below m_c
        hi, lo = lo, m_c * 0.97
        f_hi = f_lo
        f_lo = f(lo)
        while f_lo <= 0.0 and lo > 0.5 * m_c:
            hi, f_hi = lo, f_lo
            lo = lo - 0.05 * m_c
            f_lo = f(lo)
    else:
        f_hi = f(hi)
        while f_hi > 0.0 and hi < 2.0 * m_c:
            lo, f_lo = hi, f_hi
            hi = hi + 0.05 * m_c
            f_hi = f(hi)
    if f_lo < 0.0 or f_hi > 0.0:
        raise InputError(f"extra margin for damage: no root between {lo:.4g} and "
                         f"{hi:.4g} (ln P_d - ln P_u = {f_lo:.3g}, {f_hi:.3g})")
    lo, hi, m_star, slope = bisect_decreasing(f, lo, hi, f_lo, f_hi, tol=tol,
                                              max_iter=max_iter)
    near = min(evals, key=lambda e: abs(e[0] - m_star))
    s_d = near[2] / near[1] if near[1] > 0 else float("inf")
    s_u = se_u / p_u
    dm = (2.0 * math.hypot(s_d, s_u) / abs(slope) if slope and math.isfinite(slope)
          else float("inf")) + tol
    return ExtraMarginForDamage(
        value=m_star / m_c - 1.0, ci_low=(m_star - dm) / m_c - 1.0,
        ci_high=(m_star + dm) / m_c - 1.0, margin=m_star, margin_ci=(m_star - dm, m_star + dm),
        certification_margin=m_c, target_pof=p_u, target_pof_se=se_u,
        pof_damaged_at_certification=p_dc, dlnpof_dmargin=slope,
        evaluations=len(evals) + 1, bracket=(lo, hi), lives=int(n_lives))


@dataclass(frozen=True)
class LifeDamage:
    """One damage of a simulated life, as the life drew it.

    Attributes
    ----------
    type : str
        The damage type's name (one of the life configuration's).
    size_mm : float
        Its size [mm], the size multiplier applied.
    x : float
        Spanwise position on the skin (0 root .. 1 tip) [-].
    y : float
        Chordwise life-model coordinate [-].
    width_mm : float
        The element width at ``x`` [mm].
    """

    type: str
    size_mm: float
    x: float
    y: float
    width_mm: float

    def to_dict(self) -> dict[str, Any]:
        """``type``, ``size_mm``, ``x``, ``y``, ``width_mm``."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class HeavyLife:
    """One of the lives that carry the damaged life POF (:func:`heaviest_lives`).

    Attributes
    ----------
    index : int
        The life's index in the simulation.
    share : float
        Its share of the fleet POF (``weight * conditional_pof`` over their sum) [-].
    conditional_pof : float
        Its POF given its history.
    v0 : float
        Its undamaged flutter speed (units of ``V_D``).
    damages : list of LifeDamage
        Its damages, in the simulation's order.
    """

    index: int
    share: float
    conditional_pof: float
    v0: float
    damages: list[LifeDamage]

    def to_dict(self) -> dict[str, Any]:
        """``index``, ``share``, ``conditional_pof``, ``v0`` and ``damages`` (a list of
        :meth:`LifeDamage.to_dict`)."""
        return {"index": self.index, "share": self.share,
                "conditional_pof": self.conditional_pof, "v0": self.v0,
                "damages": [d.to_dict() for d in self.damages]}


@dataclass(frozen=True)
class HeaviestLives:
    """What :func:`heaviest_lives` returns.

    Attributes
    ----------
    pof : float
        The simulation's fleet-average life POF.
    lives : list of HeavyLife
        The heaviest lives, largest share first.
    """

    pof: float
    lives: list[HeavyLife]

    def to_dict(self) -> dict[str, Any]:
        """``pof`` and ``lives`` (a list of :meth:`HeavyLife.to_dict`)."""
        return {"pof": self.pof, "lives": [life.to_dict() for life in self.lives]}


def heaviest_lives(cfg: LifeConfig, model: Any, n_lives: int, seed: int,
                   importance: ImportanceSampling | None = None, top: int = 20
                   ) -> HeaviestLives:
    """The ``top`` lives with the largest weighted conditional POF, with their damages.

    Runs :func:`simulate_lives` (conditional estimator, ``keep_lives``), ranks the
    lives by ``weight * conditional_pof / n`` (their share of the fleet POF) and draws
    the primitives of their random-stream blocks again (the same streams: block ``b``
    from ``SeedSequence(seed).spawn(n_blocks)[b]``), so each life's damages (type,
    size in mm with the multiplier, location ``x, y``) are the simulated ones.

    Parameters
    ----------
    cfg : LifeConfig
        The life configuration.
    model : ResidualFlutterModel or None
        The residual model.
    n_lives : int
        Lives simulated.
    seed : int
        The simulation's seed.
    importance : ImportanceSampling, optional
        Importance sampling, as in the simulation.
    top : int, optional
        How many lives to return.

    Returns
    -------
    HeaviestLives
        The POF and the ``top`` lives (index, share of the POF, conditional POF,
        ``v0``, damages).
    """
    ds = simulate_lives(cfg, n_lives, model=model, rng=seed, estimator="conditional",
                        importance=importance, keep_lives=True)
    w = ds["weight"].values * ds["conditional_pof"].values
    total = float(w.sum())
    order = np.argsort(-w)[: int(top)]
    n_blocks = -(-int(n_lives) // STREAM_BLOCK)
    seeds = seed_sequence(seed).spawn(n_blocks)
    n_seg = int(model.time_segments) if model is not None else 1
    cache: dict[int, LifePrimitives] = {}
    out: list[HeavyLife] = []
    for i in order:
        b = int(i) // STREAM_BLOCK
        if b not in cache:
            nb = min(STREAM_BLOCK, int(n_lives) - b * STREAM_BLOCK)
            cache[b] = sample_primitives(cfg, nb, np.random.default_rng(seeds[b]),
                                         importance, False, n_seg)
        p = cache[b]
        j = int(i) - b * STREAM_BLOCK
        sel = np.flatnonzero(p.damage_life == j)
        out.append(HeavyLife(
            index=int(i), share=float(w[i] / total) if total > 0 else 0.0,
            conditional_pof=float(ds["conditional_pof"].values[i]), v0=float(p.v0[j]),
            damages=[LifeDamage(type=cfg.type_names[int(p.damage_type[k])],
                                size_mm=float(p.size[k]), x=float(p.x[k]),
                                y=float(p.y[k]), width_mm=float(p.width[k]))
                     for k in sel]))
    return HeaviestLives(pof=float(ds.pof[0]), lives=out)


def all_damages_ratio(model: TabulatedResidual, cfg: LifeConfig,
                      damages: Sequence[LifeDamage]) -> float:
    """The table's ratio with every damage of a life present at once, unrepaired.

    Parameters
    ----------
    model : TabulatedResidual
        The table.
    cfg : LifeConfig
        The life configuration (damage types, repair).
    damages : sequence of LifeDamage
        The life's damages (as :func:`heaviest_lives` lists them).

    Returns
    -------
    float
        ``V(all damages) / V(undamaged)`` over the whole life, without damping factor;
        1 for no damage.
    """
    from flutterrisk.life.model import DamageState

    m = len(damages)
    if m == 0:
        return 1.0
    names = cfg.type_names
    t = np.array([names.index(d.type) for d in damages], dtype=np.int64)
    k = np.array([cfg.damage_types[i].residual_stiffness for i in t])
    st = DamageState(
        life=np.zeros(1, np.int64), start=np.zeros(1), end=np.ones(1), v0=np.ones(1),
        damage_life=np.zeros(m, np.int64), damage_type=t,
        size=np.array([d.size_mm for d in damages]), x=np.array([d.x for d in damages]),
        y=np.array([d.y for d in damages]),
        width=np.array([d.width_mm for d in damages]), residual_stiffness=k,
        restored_fraction=np.full(m, cfg.repair.restored_fraction),
        added_mass=np.full(m, cfg.repair.added_mass), pair_interval=np.zeros(m, np.int64),
        pair_damage=np.arange(m, dtype=np.int64), pair_repaired=np.zeros(m, bool),
        type_names=names)
    r = np.asarray(model.damage_ratios(st))
    from flutterrisk.life.residual import combine_intervals

    return float(combine_intervals(st, r, model.combine, 1.0, 0.0)[0])


@dataclass(frozen=True)
class ResolvedLife:
    """One life of :func:`resolve_on_chain`: its damages solved on the direct chain.

    Attributes
    ----------
    ratio_direct : float
        ``V_damaged / V_nominal`` of the direct solve [-].
    status : str
        The solve's status.
    elements : list
        The elements the damages went to (the deck's element ids), one per damage.
    """

    ratio_direct: float
    status: str
    elements: list[Any]

    def to_dict(self) -> dict[str, Any]:
        """``ratio_direct``, ``status``, ``elements``."""
        return {"ratio_direct": self.ratio_direct, "status": self.status,
                "elements": list(self.elements)}


def resolve_on_chain(lives: Sequence[HeavyLife], evaluator: Any, frames: Sequence[Any],
                     zones: dict[str, Any], length_unit_m: float) -> list[ResolvedLife]:
    """Each life's damages applied together to the nominal structure, solved directly.

    A life-model damage at ``(x, y)`` goes to the element of its zone
    (:func:`~flutterrisk.life.residual.zone_of`) whose centroid's ``(span, chord)`` is
    nearest, of the type and size (mm, multiplier applied; capped at the element width)
    the life drew, unrepaired. The nominal structure is the mean random field
    (features 0, residual 0).

    Parameters
    ----------
    lives : sequence of HeavyLife
        Lives with their ``damages`` (:func:`heaviest_lives`).
    evaluator : TailEvaluator
        The tail evaluator of the direct chain.
    frames : sequence of ZoneFrame
        The surrogate's zone frames.
    zones : dict
        ``{name: DamageZone}`` of the side file (their elements and centroids).
    length_unit_m : float
        Metres per deck length unit.

    Returns
    -------
    list of ResolvedLife
        Per life: ``V_damaged / V_nominal``, the solve's status, the damaged elements.
    """
    from flutterrisk.uncertainty.damage import Damage, DamageKind
    from flutterrisk.uncertainty.variants import build_variant

    ch = evaluator.chain()
    fm = evaluator.field_model
    edges = zone_edges([f.area for f in frames])
    coords = {}
    for f in frames:
        z = zones[f.name]
        c = np.asarray(z.centroids, dtype=float)
        s = f.span(c[:, 2])
        coords[f.name] = (np.column_stack([s, f.chord(c[:, 0], s)]), z)
    f0 = np.zeros(len(fm.feature_names))

    def solve(dmgs: Sequence[Damage]) -> tuple[float, str]:
        with evaluator.blas_limited():
            fs = fm.field_from_features(f0, None)
            res = evaluator.evaluate_variant(-1, f0, build_variant(ch.deck, fs, fm,
                                                                   tuple(dmgs) or None))
        return float(res.flutter_speed), str(res.status)

    v_nom, st_nom = solve(())
    if not math.isfinite(v_nom):
        raise InputError(f"direct chain: the nominal structure has no flutter speed "
                         f"({st_nom})")
    out = []
    for life in lives:
        dmgs = []
        for d in life.damages:
            zi, c = zone_of(np.array([d.y]), edges)
            f = frames[int(zi[0])]
            pts, z = coords[f.name]
            e = int(np.argmin(np.hypot(pts[:, 0] - d.x, pts[:, 1] - c[0])))
            w = z.widths[e]
            size = min(d.size_mm / 1000.0 / length_unit_m, w)
            # the life's type name, checked by Damage
            dmgs.append(Damage(z.elements[e], size, cast("DamageKind", d.type), w,
                               zone=f.name))
        v, st = solve(dmgs)
        out.append(ResolvedLife(ratio_direct=v / v_nom, status=st,
                                elements=[x.element for x in dmgs]))
    return out


def bisect_decreasing(f: Callable[[float], float], lo: float, hi: float, f_lo: float,
                      f_hi: float, *, tol: float, max_iter: int
                      ) -> tuple[float, float, float, float]:
    """Root of a decreasing ``f`` in a bracket, by bisection then linear interpolation.

    The one bisection of the margin searches (the extra margin for damage here, the
    margin for a target POF in :func:`flutterrisk.bayes.margins.margin_for_pof`): ``f``
    is ``ln P(m) - ln target``, decreasing in the margin ``m``; ``scipy.optimize``'s
    root finders return the root only, and these need the final bracket (the
    interpolation and the slope of the interval come from its ends).

    Parameters
    ----------
    f : callable
        ``m -> f(m)``, decreasing (``f(lo) > 0 >= f(hi)``).
    lo, hi : float
        Bracket (``lo < hi``, margin factors).
    f_lo, f_hi : float
        ``f(lo)`` and ``f(hi)``, already evaluated.
    tol : float
        Bisection stops when the bracket is narrower (margin factors).
    max_iter : int
        Bisection steps at most.

    Returns
    -------
    lo, hi : float
        Final bracket.
    root : float
        Linear interpolation of ``f`` between the final bracket ends (the midpoint when
        ``f_lo == f_hi``).
    slope : float
        ``(f_hi - f_lo) / (hi - lo)`` of the final bracket (NaN when ``hi == lo``).
    """
    it = 0
    while hi - lo > tol and it < max_iter:
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if fm > 0.0:
            lo, f_lo = mid, fm
        else:
            hi, f_hi = mid, fm
        it += 1
    root = lo + (hi - lo) * f_lo / (f_lo - f_hi) if f_lo != f_hi else 0.5 * (lo + hi)
    slope = (f_hi - f_lo) / (hi - lo) if hi > lo else float("nan")
    return lo, hi, root, slope
