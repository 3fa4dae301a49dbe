"""The life stage as a library call: the service-life POF over ``Y`` (issue 22 sec. 4).

:func:`service_life_pof` is the job's ``life`` stage: the life POF with and without damage
over the prior of ``Y`` and over the tested fleet's posterior (a posterior predictive
with its credible interval, :func:`~flutterrisk.life.systemic.life_pof_over_y`), the POF
versus the instrumental inspection interval, and the heaviest lives re-solved on the
direct chain (:func:`resolve_heaviest`). Its residual flutter-speed model is
:func:`life_damage_model` (the deck's damage surrogate, found by
:func:`find_damage_surrogate`, else the rule of mixtures, labelled an assumption). The
result is a frozen dataclass whose ``to_dict()`` is the job's ``summary.json`` entry
(docs/DESIGN.md "The job as library calls").
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.life.model import DamageType
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig
from flutterrisk.life.systemic import YLaw

__all__ = ["REPOSITORY_SURROGATES", "HeaviestLivesCheck", "HeavyLifeCheck", "LifeDamageModel",
           "LifeRun", "ServiceLifePof", "damage_types", "find_damage_surrogate",
           "life_config", "life_damage_model", "life_run", "resolve_heaviest",
           "service_life_pof"]

#: the repository's shipped surrogates (searched by :func:`find_damage_surrogate`)
REPOSITORY_SURROGATES = Path(__file__).resolve().parents[3] / "surrogates"


def _quiet(msg: str) -> None:
    """No progress messages."""


def _plain(items: Iterable[Any], label: str) -> Iterable[Any]:
    """No progress bar."""
    return items


def _no_damage() -> tuple[DamageType, ...]:
    return (DamageType("none", 0.0, 1.0, 1.0),)


def damage_types(damage_zone: bool) -> tuple[DamageType, ...] | None:
    """The life stages' damage choice, in one place.

    Parameters
    ----------
    damage_zone : bool
        Whether the side file has a damage zone.

    Returns
    -------
    tuple of DamageType or None
        None (LifeConfig's default, the METHOD.md sec. 7 damage types) with a damage
        zone; else one damage type that never arrives (no damage).
    """
    return None if damage_zone else _no_damage()


def life_config(life_hours: float, margin: float, inspections: Any = None,
                damage_zone: bool = True) -> LifeConfig:
    """The stages' :class:`~flutterrisk.life.simulate.LifeConfig`.

    Parameters
    ----------
    life_hours : float
        The service life (flight hours).
    margin : float
        The design margin (units of ``V_D``).
    inspections : sequence of Inspection, optional
        The inspections (None: LifeConfig's default).
    damage_zone : bool, optional
        Whether the side file has a damage zone (:func:`damage_types`).

    Returns
    -------
    LifeConfig
        The configuration.
    """
    kw: dict[str, Any] = {"life_hours": life_hours, "margin": margin}
    if inspections is not None:
        kw["inspections"] = inspections
    dt = damage_types(damage_zone)
    if dt is not None:
        kw["damage_types"] = dt
    return LifeConfig(**kw)


@dataclass(frozen=True)
class LifeRun:
    """What :func:`life_run` returns: one life run's POF and what its lives went through.

    Attributes
    ----------
    pof : float
        The fleet-average life POF.
    pof_se : float
        Its Monte Carlo standard error.
    damages_per_life : float
        Mean number of damages per life.
    repairs_per_life : float
        Mean number of repairs per life.
    time_below_margin : float
        Mean fraction of the life spent below the threshold margin [-].
    p_below_margin : float
        Probability that a life goes below the threshold margin at some time.
    """

    pof: float
    pof_se: float
    damages_per_life: float
    repairs_per_life: float
    time_below_margin: float
    p_below_margin: float

    def to_dict(self) -> dict[str, float]:
        """The fields as a dict (the JSON keys of a ``life.inspection`` row's run, in
        this order)."""
        return asdict(self)


def life_run(cfg_life: LifeConfig, law: Any, n: int, seed: Any, imp: ImportanceSampling | None,
             res_model: Any = None) -> LifeRun:
    """One life run with ``X`` of ``law``, drawn from its low-speed proposal.

    Parameters
    ----------
    cfg_life : LifeConfig
        The lives.
    law : GridLaw
        The law of ``X`` (:func:`flutterrisk.life.systemic.simulate_folded`).
    n : int
        Lives.
    seed : int or SeedSequence
        The seed.
    imp : ImportanceSampling or None
        Importance sampling of the damages.
    res_model : ResidualFlutterModel, optional
        The residual model (None: the rule of mixtures).

    Returns
    -------
    LifeRun
        The POF and its standard error, and the lives' damages and repairs per life,
        time below the margin (fraction of the life) and probability of going below it.
    """
    from flutterrisk.life.systemic import simulate_folded

    p, se, ds = simulate_folded(cfg_life, law, n, seed, imp, residual=res_model)
    return LifeRun(pof=p, pof_se=se, damages_per_life=float(ds.damages.sum()),
                   repairs_per_life=float(ds.repairs.sum()),
                   time_below_margin=float(ds.time_below), p_below_margin=float(ds.p_below))


# ----------------------------------------------------------------- damage model (issue 23)
def find_damage_surrogate(setting: str, *, deck_sha256: str, roots: Sequence[Path],
                          relative_to: Path) -> Path | None:
    """``life.damage_model``: the damage surrogate folder to use (None: rule of mixtures).

    ``"auto"``: a folder with a damage surrogate card (``kind = "damage_ratio"``) of the
    deck ``deck_sha256`` in one of ``roots`` (searched in order); ``"rule_of_mixtures"``:
    None; else the named folder (relative to ``relative_to``), which must be a damage
    surrogate of this deck.

    Parameters
    ----------
    setting : str
        ``"auto"``, ``"rule_of_mixtures"`` or a folder.
    deck_sha256 : str
        SHA-256 of the deck the surrogate must be trained on.
    roots : sequence of Path
        Folders searched by ``"auto"``, in order (missing ones skipped).
    relative_to : Path
        Base of a relative folder.

    Returns
    -------
    Path or None
        The surrogate folder, or None for the rule of mixtures (``"auto"`` finding
        none included).

    Raises
    ------
    InputError
        A named folder that is not a damage surrogate of this deck.
    """
    from flutterrisk.life.damage_effect import DAMAGE_SURROGATE_KIND
    from flutterrisk.surrogates.artifact import read_card

    v = str(setting)
    if v == "rule_of_mixtures":
        return None
    if v != "auto":
        p = Path(v)
        if not p.is_absolute():
            p = relative_to / p
        card = read_card(p)
        if card.get("kind") != DAMAGE_SURROGATE_KIND:
            raise InputError(f"life.damage_model {v!r} is not a damage surrogate (card kind "
                             f"{card.get('kind')!r})")
        if card.get("deck_sha256") != deck_sha256:
            raise InputError(f"life.damage_model {v!r} was trained on another deck")
        return p
    for root in roots:
        if not root.is_dir():
            continue
        for cf in sorted(root.glob("*/card.json")):
            try:
                card = json.loads(cf.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if (card.get("kind") == DAMAGE_SURROGATE_KIND
                    and card.get("deck_sha256") == deck_sha256):
                return cf.parent
    return None


@dataclass(frozen=True)
class LifeDamageModel:
    """The life stages' residual flutter-speed model.

    Attributes
    ----------
    residual : object or None
        The residual model the life kernel reads (a
        :class:`~flutterrisk.life.residual.TabulatedResidual`, or the
        :class:`~flutterrisk.life.model.RuleOfMixturesModel`).
    config : LifeConfig
        The life configuration it was tabulated for (skin area of the damage zones).
    info : dict
        ``life.damage_effect`` of summary.json.
    artifact, frames, zones : object or None
        The damage surrogate, its zone frames and the deck's damage zones (None with the
        rule of mixtures).
    """

    residual: Any
    config: LifeConfig
    info: dict[str, Any]
    artifact: Any = field(default=None, repr=False)
    frames: Any = field(default=None, repr=False)
    zones: Any = field(default=None, repr=False)

    @property
    def source(self) -> str:
        """``"rule_of_mixtures"`` or ``"surrogate:<folder>"``."""
        return str(self.info["source"])

    def to_dict(self) -> dict[str, Any]:
        """``life.damage_effect`` of summary.json."""
        return dict(self.info)


def life_damage_model(folder: Path | None, base: LifeConfig, *, deck: Path, side_file: Path,
                      combine: str, rule_of_mixtures_chosen: bool = False,
                      say: Callable[[str], None] = _quiet) -> LifeDamageModel:
    """The life stages' residual flutter-speed model and its life config.

    Default: the deck's damage surrogate ``folder`` (:func:`find_damage_surrogate`)
    tabulated for ``base``, the damage zones side by side by area and the skin area
    their total (``combine``: how damages combine); ``folder`` None: the
    rule-of-mixtures model, labelled an assumption (``rule_of_mixtures_chosen``: the
    configuration asked for it, else no damage surrogate of this deck was found).
    ``hole_150mm``: one 150 mm hole placed as ``flutterrisk sample --damage size=150mm``
    places it (uniformly over the fin box skins' elements; the rule-of-mixtures model:
    uniformly over its span), as that model predicts it.

    Parameters
    ----------
    folder : Path or None
        The damage surrogate folder, or None for the rule of mixtures.
    base : LifeConfig
        The lives.
    deck, side_file : Path
        The deck and its panel side file (the damage zones).
    combine : {"loss_sum", "product", "min"}
        How damages combine in the surrogate's table.
    rule_of_mixtures_chosen : bool, optional
        Whether the configuration asked for the rule of mixtures (for the label).
    say : callable, optional
        Progress messages.

    Returns
    -------
    LifeDamageModel
        The residual model, its life config (skin area: the zones' total) and the
        summary's ``life.damage_effect``.
    """
    from flutterrisk.life.damage_effect import (
        damage_residual_model,
        damage_skin_area,
        life_coordinates,
        load_damage_surrogate,
        placed_damage_effect,
    )
    from flutterrisk.life.model import RuleOfMixturesModel

    rom = RuleOfMixturesModel()
    if folder is None:
        x = (np.arange(320) + 0.5) / 320
        info = {"source": "rule_of_mixtures",
                "assumption": "ASSUMPTION: the rule-of-mixtures residual model "
                              f"(sensitivity {rom.sensitivity}), not the virtual tests"
                              + ("" if rule_of_mixtures_chosen
                                 else " (no damage surrogate of this deck)"),
                "hole_150mm": placed_damage_effect(rom, base, x,
                                                   np.full(x.size, 0.5)).to_dict(),
                "skin_area_m2": base.skin_area}
        return LifeDamageModel(rom, base, info)
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.uncertainty.damage import LEGACY_ZONE, read_damage_zones

    art, frames = load_damage_surrogate(folder)
    unit = float(art.card.get("length_unit_m", 1.0))
    base = replace(base, skin_area=damage_skin_area(frames, unit))
    tab = damage_residual_model(art, frames, base, combine=combine,
                                damping_growth=rom.damping_growth,
                                damping_sensitivity=rom.damping_sensitivity)
    side = json.loads(side_file.read_text(encoding="utf-8"))
    zones = read_damage_zones(side, read_deck(deck))
    zone = LEGACY_ZONE if LEGACY_ZONE in zones else next(iter(zones))
    x, y = life_coordinates(frames, zone, np.asarray(zones[zone].centroids))
    say(f"  damage model: surrogate {folder.name} (table interpolation error "
        f"{tab.interpolation_error:.1e})")
    info = {"source": f"surrogate:{folder.name}", "assumption": None,
            "hole_150mm": {**placed_damage_effect(tab, base, x, y).to_dict(), "zone": zone},
            "skin_area_m2": base.skin_area, "combine": tab.combine,
            "zones": [f.name for f in frames],
            "interpolation_error": tab.interpolation_error,
            "interpolation_rms": tab.interpolation_rms,
            "surrogate_metrics": {k: art.card["metrics"].get(k)
                                  for k in ("q2", "rmse_pct", "noise_sd_pct")},
            "surrogate_inputs": list(art.card.get("inputs") or art.card["feature_names"]),
            "damping": {"growth": rom.damping_growth,
                        "sensitivity": rom.damping_sensitivity,
                        "note": "ASSUMPTION: the rule-of-mixtures model's damping growth, "
                                "as in the undamaged lives"}}
    return LifeDamageModel(tab, base, info, art, frames, zones)


@dataclass(frozen=True)
class HeavyLifeCheck:
    """One heavy life of :func:`resolve_heaviest`: the surrogate table against the
    direct chain on the life's damages, all present and unrepaired.

    Attributes
    ----------
    index : int
        The life's index in the life run.
    share_of_pof : float
        Its share of the damaged life POF [-].
    n_damages : int
        Its damages.
    v0 : float
        Its undamaged flutter speed (units of ``V_D``).
    ratio_surrogate : float
        ``V_damaged / V_undamaged`` of the surrogate's table [-].
    ratio_direct : float
        ``V_damaged / V_nominal`` of the direct chain [-].
    difference : float
        ``ratio_direct - ratio_surrogate`` [-].
    tolerance : float
        ``2 sqrt(n_damages)`` times the surrogate's held-out RMSE plus its white-noise
        SD [-].
    within_error : bool
        ``|difference| <= tolerance``.
    status : str
        The direct solve's status.
    """

    index: int
    share_of_pof: float
    n_damages: int
    v0: float
    ratio_surrogate: float
    ratio_direct: float
    difference: float
    tolerance: float
    within_error: bool
    status: str

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (a row of ``life.heaviest_lives.lives``, in this order)."""
        return asdict(self)


@dataclass(frozen=True)
class HeaviestLivesCheck:
    """What :func:`resolve_heaviest` returns; ``to_dict()`` is ``life.heaviest_lives``
    of summary.json.

    Attributes
    ----------
    pof : float
        The damaged life POF of the run the lives come from.
    lives : list of HeavyLifeCheck
        The heaviest lives, largest share first.
    n_within_error : int
        Lives whose direct ratio is within the tolerance of the surrogate's.
    share_of_pof : float
        The lives' share of the POF together [-].
    """

    pof: float
    lives: list[HeavyLifeCheck]
    n_within_error: int
    share_of_pof: float

    def to_dict(self) -> dict[str, Any]:
        """``pof``, ``lives`` (a list of :meth:`HeavyLifeCheck.to_dict`),
        ``n_within_error``, ``share_of_pof``."""
        return {"pof": self.pof, "lives": [r.to_dict() for r in self.lives],
                "n_within_error": self.n_within_error, "share_of_pof": self.share_of_pof}


def resolve_heaviest(base: LifeConfig, damage: LifeDamageModel, imp: ImportanceSampling,
                     seed: int, *, lives: int, top: int, deck: Path, side_file: Path,
                     say: Callable[[str], None] = _quiet) -> HeaviestLivesCheck | None:
    """The top ``top`` lives of the damaged life POF re-solved directly (None when ``top``
    is 0 or the model is not a damage surrogate).

    Each life's damages, all present and unrepaired, on the nominal structure, against
    the surrogate table's ratio for the same damages; "within error" when the
    difference is within 2 sqrt(n) times the surrogate's held-out RMSE per damage plus
    its white-noise SD (the structural scatter it does not model).

    Parameters
    ----------
    base : LifeConfig
        The lives.
    damage : LifeDamageModel
        The damage model (a surrogate's, else nothing is done).
    imp : ImportanceSampling
        Importance sampling, as in the life run.
    seed : int
        The life run's seed.
    lives : int
        Lives of the run.
    top : int
        Lives to re-solve (0: none).
    deck, side_file : Path
        The deck and its panel side file.
    say : callable, optional
        Progress messages.

    Returns
    -------
    HeaviestLivesCheck or None
        The run's POF, the lives (the surrogate's ratio against the direct chain's, each
        within error or not), how many are within error and their share of the POF.
    """
    from flutterrisk.life.damage_effect import (
        all_damages_ratio,
        heaviest_lives,
        resolve_on_chain,
    )
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    top = int(top)
    if top == 0 or damage.artifact is None:
        return None
    art, frames, zones, res_model = damage.artifact, damage.frames, damage.zones, damage.residual
    h = heaviest_lives(base, res_model, lives, seed, imp, top=top)
    say(f"  re-solving the {len(h.lives)} heaviest lives on the direct chain")
    ev = TailEvaluator(deck, damage="none", side_file=side_file)
    direct = resolve_on_chain(h.lives, ev, frames, zones,
                              float(art.card.get("length_unit_m", 1.0)))
    rm = float(art.card["metrics"].get("rmse_pct", 0.0)) / 100.0
    ns = float(art.card.get("noise_sd", 0.0))
    rows = []
    for life, d in zip(h.lives, direct, strict=True):
        r_s = all_damages_ratio(res_model, base, life.damages)
        tol = 2.0 * math.sqrt(max(len(life.damages), 1)) * (rm + ns)
        rows.append(HeavyLifeCheck(
            index=life.index, share_of_pof=life.share, n_damages=len(life.damages),
            v0=life.v0, ratio_surrogate=r_s, ratio_direct=d.ratio_direct,
            difference=d.ratio_direct - r_s, tolerance=tol,
            within_error=bool(abs(d.ratio_direct - r_s) <= tol), status=d.status))
    return HeaviestLivesCheck(pof=h.pof, lives=rows,
                              n_within_error=int(sum(r.within_error for r in rows)),
                              share_of_pof=float(sum(r.share_of_pof for r in rows)))


# ----------------------------------------------------------------------------- the stage
@dataclass(frozen=True)
class ServiceLifePof:
    """The life stage's result: ``to_dict()`` is ``life`` of summary.json.

    ``damage`` is the residual model (None without a damage zone); ``inspection`` the
    rows of the POF versus the instrumental interval and ``no_damage_pof`` the tested
    fleet's posterior mean life POF without damage (the figure's reference line).

    Attributes
    ----------
    summary : dict
        ``life`` of summary.json.
    damage : LifeDamageModel or None
        The residual model.
    inspection : list of dict
        The POF versus instrumental inspection interval rows.
    no_damage_pof : float
        The tested fleet's posterior mean life POF without damage.
    """

    summary: dict[str, Any]
    damage: LifeDamageModel | None = field(repr=False)
    inspection: list[dict[str, Any]] = field(repr=False)
    no_damage_pof: float = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """``life`` of summary.json."""
        return self.summary


def service_life_pof(base: LifeConfig, damage: LifeDamageModel | None, prior: YLaw,
                     posterior: YLaw, u: Any, *, population: str, lives: int,
                     inspection_intervals: Sequence[float], instrumental_interval: float,
                     rate_factor: float, size_factor: float, resolve_top: int, deck: Path,
                     side_file: Path, seed: int, say: Callable[[str], None] = _quiet,
                     bar: Callable[[Iterable[Any], str], Iterable[Any]] = _plain
                     ) -> ServiceLifePof:
    """The service-life POF of the untested and of the tested fleet (METHOD.md sec. 8).

    Parameters
    ----------
    base : LifeConfig
        Lives at the certification margin with the stage's inspections (from
        :func:`life_config`; with a damage surrogate, ``damage.config``).
    damage : LifeDamageModel or None
        The residual model (:func:`life_damage_model`); None: the side file has no damage
        zone, the lives "with damage" are those without.
    prior, posterior : YLaw
        Prior of ``Y`` and the tested fleet's grid posterior (units of ``m V_D``).
    u : GridLaw
        ``U`` of ``X = Y U`` (dimensionless, mean 1).
    population : str
        The name of ``u``.
    lives : int
        Lives per run.
    inspection_intervals : sequence of float
        Instrumental inspection intervals of the sweep (flight hours).
    instrumental_interval : float
        The stage's instrumental interval (flight hours; 0: visual only).
    rate_factor, size_factor : float
        Importance sampling of the damages.
    resolve_top : int
        Heaviest lives re-solved on the direct chain (:func:`resolve_heaviest`).
    deck, side_file : Path
        The deck and its panel side file (for the re-solve).
    seed : int
        Stage seed.
    say, bar : callable
        Progress messages and bar.

    Returns
    -------
    ServiceLifePof
    """
    from flutterrisk.life.model import INSTRUMENTAL_POD, Inspection, visual_inspection
    from flutterrisk.life.systemic import life_pof_over_y, product_law

    m_c = base.margin
    visual = visual_inspection(2.0)
    iv = instrumental_interval
    res = None if damage is None else damage.residual
    undamaged_cfg = replace(base, damage_types=_no_damage())
    imp = ImportanceSampling(rate_factor, size_factor)
    n = lives
    laws = {"prior": prior, "posterior": posterior}
    ss = np.random.SeedSequence(seed).spawn(4)
    head: dict[str, dict[str, Any]] = {"with_damage": {}, "without_damage": {}}
    for k, (which, yl) in enumerate(laws.items()):
        say(f"  life over the {which} of Y")
        nd = life_pof_over_y(undamaged_cfg, yl, u, n, ss[2 * k + 1], None, undamaged=True)
        # no damage zone: the lives "with damage" are these
        d = (life_pof_over_y(base, yl, u, n, ss[2 * k], imp, n_quantile=max(n // 4, 100),
                             residual=res)
             if damage is not None else nd)
        head["with_damage"][which] = d.to_dict()
        head["without_damage"][which] = nd.to_dict()
    post_law = product_law(laws["posterior"], u)
    rows = [{"programme": "visual only", "instrumental_interval_fh": None,
             **life_run(replace(base, inspections=(visual,)), post_law, n, seed + 1, imp,
                        res).to_dict()}]
    for k, t in enumerate(bar(inspection_intervals, "life: inspection intervals")):
        c = replace(base, inspections=(visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                          interval=t)))
        rows.append({"programme": "visual + instrumental", "instrumental_interval_fh": t,
                     **life_run(c, post_law, n, seed + 2 + k, imp, res).to_dict()})
    dpost, upost = head["with_damage"]["posterior"], head["without_damage"]["posterior"]

    def pick(r: dict[str, Any]) -> dict[str, Any]:
        return {q: r[q] for q in ("mean", "mcse", "pareto_k", "median", "ci_low", "ci_high",
                                  "method", "resolved", "quadrature", "z_mcse", "y_quantiles",
                                  "quantile_mcse", "quantiles_resolved")}

    # the heaviest lives of the tested fleet's damaged life POF (X = Y U, Y its
    # posterior), re-solved on the direct chain
    heaviest = None if damage is None else resolve_heaviest(
        replace(base, flutter_speed=post_law), damage, imp, seed, lives=n, top=resolve_top,
        deck=deck, side_file=side_file, say=say)
    summary = {
        "margin": m_c, "lives": n, "life_hours": base.life_hours, "seed": seed,
        "instrumental_interval_fh": iv or None,
        "importance": {"rate_factor": rate_factor, "size_factor": size_factor,
                       "flutter_speed": "defensive mixture of X's law and its tilts "
                                        "towards failing speeds (life/systemic.py)"},
        "x_distribution": f"X = Y U: U the {population} population, Y its prior "
                          "or the tested fleet's grid posterior (V0 = m Y U)",
        "damage": ("none: the side file has no damage zone" if damage is None else
                   f"METHOD.md sec. 7 damage types, residual model {damage.source}"),
        "headline": {"with_damage": {"prior": pick(head["with_damage"]["prior"]),
                                     "posterior": pick(dpost)},
                     "without_damage": {"prior": pick(head["without_damage"]["prior"]),
                                        "posterior": pick(upost)},
                     "x_population": population},
        "details": head,
        "damaged": {"pof": dpost["mean"], "pof_se": dpost["mcse"], **(dpost["stats"] or {})},
        "undamaged": {"pof": upost["mean"], "pof_se": upost["mcse"],
                      **(upost["stats"] or {})},
        "inspection": rows,
        "damage_effect": None if damage is None else damage.to_dict(),
        "heaviest_lives": None if heaviest is None else heaviest.to_dict()}
    return ServiceLifePof(summary, damage, rows, float(upost["mean"]))
