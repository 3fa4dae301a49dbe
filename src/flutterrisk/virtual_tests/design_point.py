"""The design point: the nominal design's flutter at the condition the virtual tests use.

A matched-point deck (PKNL on one Mach number, speeds in EAS, e.g. ``models/tail/tail2.bdf``)
lists densities and speeds for a p-k sweep of the whole table; the lowest crossing of that
table is at a density that is not the matched one (tail2: 313 m/s at 1.63 kg/m^3, 1.69 V_D).
The design is judged at the matched point, where the sampler solves every variant
(:mod:`flutterrisk.virtual_tests.matched`): sea-level density, EAS, the deck's Mach. The
nominal design is the deck's own properties: every random-field feature 0 and no residual
field, so every property factor is its median, 1 (``RandomFieldModel.field_from_features``).

:func:`design_point` solves it on the sampler's own chain (:class:`TailEvaluator`), so the
design point and the virtual tests are one model; a deck that is not a matched-point deck has
no design point other than its own lowest crossing, which the job reports instead.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import InputError

__all__ = [
    "DesignPoint",
    "NominalDesign",
    "design_point",
    "nominal_design",
]


@dataclass(frozen=True)
class DesignPoint:
    """Matched-point flutter of the nominal design.

    Attributes
    ----------
    velocity : float
        Flutter speed [deck velocity unit, EAS].
    frequency_hz : float
        Flutter frequency [Hz].
    mechanism : str
        Dominant modes of the critical branch.
    mechanism_class : str or None
        The side file's mechanism class of it.
    margin : float
        ``velocity / v_dive`` [-].
    v_dive : float
        Dive speed of the side file [deck velocity unit, EAS].
    mach : float
        The matched Mach number.
    soft : bool
        Whether the crossing is a "hump" (:mod:`flutterrisk.flutter.crossing`).
    method : str
        How it was computed (for the summary).
    """

    velocity: float
    frequency_hz: float
    mechanism: str
    mechanism_class: str | None
    margin: float
    v_dive: float
    mach: float
    soft: bool
    method: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return asdict(self)


def design_point(deck: str | Path, side_file: str | Path | None = None,
                 v_dive: float | None = None) -> DesignPoint | None:
    """The nominal design's matched-point flutter, or None for a deck without one.

    Parameters
    ----------
    deck : path
        The NASTRAN deck (with its panel side file).
    side_file : path, optional
        Panel side file (default ``<stem>_panels.json`` beside the deck).
    v_dive : float, optional
        Dive speed [deck velocity unit]; default the side file's ``v_dive``.

    Returns
    -------
    DesignPoint or None
        None when the deck is not a matched-point deck (no single-Mach PKNL subcase).

    Raises
    ------
    InputError
        The nominal design does not flutter in the matched speed range, or no dive speed.
    """
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    ev = TailEvaluator(deck, side_file=side_file)
    ms = ev.matched_settings()
    if ms is None:
        return None
    vd = float(ev.v_dive if v_dive is None else v_dive)
    if not np.isfinite(vd) or vd <= 0:
        raise InputError("design point: no dive speed (model.v_dive or the side file's "
                         "v_dive)")
    r = ev.evaluate_features(np.zeros(ev.field_model.n_features))
    if r.status != "ok" or not np.isfinite(r.flutter_speed):
        raise InputError(f"design point: the nominal design of {Path(deck).name} does not "
                         f"flutter at the matched point M {ms['mach']:g} between "
                         f"{ms['v_min_eas']:.4g} and {ms['v_max_eas']:.4g} EAS "
                         f"({r.status})")
    return DesignPoint(
        velocity=float(r.flutter_speed), frequency_hz=float(r.flutter_frequency),
        mechanism=str(r.mechanism),
        mechanism_class=None if r.mechanism_class in (None, "") else str(r.mechanism_class),
        margin=float(r.flutter_speed) / vd, v_dive=vd, mach=float(ms["mach"]),
        soft=bool(r.soft),
        method=(f"matched point M {ms['mach']:g}, sea-level density, EAS; nominal properties "
                "(every field feature 0); the virtual tests' chain"))


@dataclass(frozen=True)
class NominalDesign:
    """The nominal design of a deck: its own flutter solve, modes and the design point.

    The model stage of ``flutterrisk run`` (:func:`nominal_design`); ``to_dict()`` is the
    summary's ``model`` entry.

    Attributes
    ----------
    deck, deck_sha256 : str
        The deck's path and SHA-256.
    n_grids : int
        GRID cards.
    elements : dict
        Element and mass card counts by card name.
    n_aero_boxes : int or None
        Aerodynamic boxes of the doublet lattice.
    units : dict
        The deck's units (``velocity`` among them).
    modes : list of dict
        ``mode``, ``frequency_hz`` [Hz], ``generalized_mass`` of the nominal modes.
    flutter : list of dict
        Every flutter point of the deck's own solve, lowest speed first.
    critical : dict
        The lowest of them.
    v_dive : float
        Dive speed [deck velocity unit].
    v_dive_source : str
        Where ``v_dive`` comes from.
    panels : str
        The panel side file.
    damage_zone : bool
        Whether the side file names a damage zone (else the life stages go without damage).
    design_point : dict or None
        :class:`DesignPoint` of a matched-point deck.
    design_margin : float
        Nominal ``V_f / V_D`` the stages scale by.
    design_margin_source : str
        Where ``design_margin`` comes from.
    """

    deck: str
    deck_sha256: str
    n_grids: int
    elements: dict[str, int]
    n_aero_boxes: int | None
    units: dict[str, Any]
    modes: list[dict[str, Any]]
    flutter: list[dict[str, Any]]
    critical: dict[str, Any]
    v_dive: float
    v_dive_source: str
    panels: str
    damage_zone: bool
    design_point: dict[str, Any] | None
    design_margin: float
    design_margin_source: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary (the job summary's ``model``)."""
        return asdict(self)


def _is_matched(solutions: list[Any]) -> bool:
    """Only a deck whose flutter solutions are all PKNL on one Mach number can be a
    matched-point deck: told from the nominal solve, without the sampler's chain."""
    return bool(solutions) and all(str(s.method).upper().startswith("PKNL")
                                   for s in solutions) and len(
        {float(s.mach) for s in solutions}) == 1


def nominal_design(deck: str | Path, side_file: str | Path, *, subcase: int | None = None,
                   v_dive: float | None = None, design_margin: float | None = None
                   ) -> tuple[NominalDesign, list[Any]]:
    """Solve the nominal deck and its design point (the model stage of the main job).

    Parameters
    ----------
    deck : path
        The NASTRAN deck.
    side_file : path
        Its panel side file (may be missing for a plain deck; then no design point and
        ``v_dive`` must be given).
    subcase : int, optional
        Flutter subcase (default: every flutter subcase).
    v_dive : float, optional
        Dive speed [deck velocity unit]; default the side file's ``v_dive``.
    design_margin : float, optional
        Nominal ``V_f / V_D`` to use; default the design point's, else the deck's lowest
        crossing over ``v_dive``.

    Returns
    -------
    (NominalDesign, list of FlutterSolution)
        The result and the deck's own flutter solutions (for the V-g figure).
    """
    import json

    from flutterrisk.io.nastran import read_deck
    from flutterrisk.problems.deck import DeckAnalysis
    from flutterrisk.provenance import file_sha256
    from flutterrisk.virtual_tests.deck_evaluator import apply_flutter_choice
    from flutterrisk.virtual_tests.zones import side_has_damage_zone

    deck_path, side = Path(deck), Path(side_file)
    if not deck_path.is_file():
        raise InputError(f"job config: model.deck {str(deck_path)!r}: deck not found")
    deck_in = read_deck(deck_path)
    side_doc = json.loads(side.read_text()) if side.is_file() else {}
    apply_flutter_choice(deck_in, side_doc)  # the side file's card choice (init --fmethod)
    da = DeckAnalysis(deck_in)
    res = da.flutter(subcase)
    modes = da.modes(res.subcases[0].id if res.subcases else subcase)
    v_src = "config model.v_dive"
    if v_dive is None:
        if not side.is_file():
            raise InputError(f"model.v_dive not given and the deck has no side file "
                             f"{str(side)!r} stating v_dive")
        if side_doc.get("v_dive") is None:
            raise InputError(f"model.v_dive not given and {str(side)!r} has no v_dive")
        v_dive, v_src = float(side_doc["v_dive"]), f"{side.name} v_dive"
    pts = sorted((p for sc in res.subcases for p in sc.flutter_points),
                 key=lambda p: p.velocity)
    if not pts:
        raise InputError(f"the nominal deck {deck_path.name} has no flutter point in its "
                         "velocity range: no design margin to start from")
    sols = list(res.solutions)
    dp = design_point(deck_path, side, v_dive) if side.is_file() and _is_matched(sols) \
        else None
    counts = {k: len(v) for k, v in da.deck.elements.items() if v}
    counts.update({k: len(v) for k, v in da.deck.masses.items() if v})
    if design_margin is not None:
        m, m_src = float(design_margin), "config model.design_margin"
    elif dp is not None:
        m, m_src = dp.margin, "design point: matched-point flutter / V_D"
    else:
        m, m_src = pts[0].velocity / v_dive, "deck: lowest flutter crossing / V_D"
    return NominalDesign(
        deck=str(deck_path), deck_sha256=file_sha256(deck_path), n_grids=len(da.deck.grids),
        elements=dict(sorted(counts.items())),
        n_aero_boxes=int(getattr(da.mesh, "n_boxes", 0) or 0) or None, units=res.units,
        modes=[{"mode": i + 1, "frequency_hz": float(f), "generalized_mass": float(gm)}
               for i, (f, gm) in enumerate(zip(modes.frequencies_hz, modes.generalized_mass))],
        flutter=[p.to_dict() for p in pts], critical=pts[0].to_dict(), v_dive=float(v_dive),
        v_dive_source=v_src, panels=str(side),
        # no damage zone (a deck without skins, flutterrisk init's default): the life
        # stages simulate lives without damage
        damage_zone=side_has_damage_zone(side_doc),
        design_point=None if dp is None else dp.to_dict(), design_margin=m,
        design_margin_source=m_src), sols
