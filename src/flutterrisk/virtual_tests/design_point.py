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
    from flutterrisk.virtual_tests.tail import TailEvaluator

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
