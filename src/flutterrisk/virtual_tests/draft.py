"""``flutterrisk init``: a panel side file and a runnable job from a NASTRAN deck alone.

The virtual tests (:class:`~flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`) need a side
file that a deck does not hold: the panels (groups of elements whose properties scatter
together), the dive speed, the mechanism classes, the damage zone. For a deck the
package did not write, :func:`draft_job` drafts it from the deck:

- **panels**: one per property card (PSHELL, PSHEAR, PBAR/PBEAM, PROD, PBUSH) with the
  elements that use it, plus one panel of all the CONM2 masses. A PSHELL over MAT8 is a
  ``shell`` panel (thickness, E1, E2, G12), a PSHELL over MAT1 or MAT2 a ``shear``
  panel (thickness and the one modulus E, G: an isotropic shell has no E1/E2 to tell
  apart). A PCOMP/PCOMPG over MAT8 and/or MAT1 plies is a ``laminate`` panel (every
  ply's thickness, and E1, E2, G12 of a MAT8 ply or E (G with it) of a MAT1 ply,
  ``ply_materials``: the ABD is rebuilt from the plies). PELAS, PMASS, CELAS2, CONROD,
  CMASS1/2, CONM1 and PCOMPs with other ply materials are left out (listed as not
  varied).
  Random-field inputs are METHOD.md sec. 6's table
  (:func:`~flutterrisk.uncertainty.random_fields.default_specs`), correlation radii
  converted to the deck's length unit;
- **shared cards**: a real deck shares one card among many elements; the side file
  says ``"split_shared_cards": true`` and the evaluator gives every varied element its
  own copy of its cards in memory (:func:`~flutterrisk.uncertainty.variants.
  split_shared_cards`), so element-to-element scatter enters every element and the deck
  file stays as it is;
- **flight condition**: the deck's own FLUTTER/FLFACT table of the chosen subcase (or of
  the FLUTTER card ``fmethod``), the dive speed ``v_dive`` given by the user (NASTRAN
  has no card for it), the speed kind (EAS for a PKNL matched-point list, else TAS);
- **mechanism classes**: from a pilot sample (:func:`discover_mechanisms`), else one
  class (``{"rule": "single"}``);
- **panels and damage zones by rule** (property IDs, element IDs, a SET1, a box of
  centroids; :mod:`flutterrisk.virtual_tests.zones`): written into the job as
  ``[[panels]]`` / ``[[damage_zones]]``, which ``flutterrisk run`` applies over the side
  file (:func:`apply_job_rules`; the job wins); the zones' element widths along x are
  computed from the mesh; without a zone rule, none (the job then runs the life stage
  without damage).

:func:`draft_job` checks the deck first and refuses, in one line, a deck without aero or
flutter cards, a FLUTTER card whose FLFACT is missing, a deck without MKAERO entries and
one without properties to vary; then it solves the nominal flutter with the deck's own
analysis and through the sampler's chain (the split deck), and refuses a deck whose
nominal does not flutter in its velocity range.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import DeckError, InputError

__all__ = [
    "DRAFT_VERSION",
    "Draft",
    "apply_job_rules",
    "apply_panel_rules",
    "check_deck",
    "discover_mechanisms",
    "draft_damage_zones",
    "draft_job",
    "draft_panels",
]

#: generator label of a drafted side file (the store's ``model_generator_version``)
DRAFT_VERSION = "flutterrisk-init 1"

#: property card class -> (panel kind or None when not varied, NASTRAN card name)
_PROPERTY_KINDS = {"Pbar": "bar", "Pbeam": "bar", "Prod": "rod", "PShear": "shear",
                   "Pbush": "pbush"}

#: length unit (metres) of the systems :func:`flutterrisk.problems.deck.deck_units` names
_LENGTH_M = {"m/s": 1.0, "mm/s": 1e-3, "in/s": 0.0254, "ft/s": 0.3048}


@dataclass
class Draft:
    """What :func:`draft_job` wrote and assumed.

    Attributes
    ----------
    side_file, job_file : Path
        The files written.
    side : dict
        The side file's content.
    assumptions : list of str
        One line per assumption, with the key that changes it.
    nominal : dict
        Nominal flutter: ``deck`` (the deck's own analysis: speed, frequency, mechanism)
        and ``chain`` (the sampler's chain on the split deck), deck velocity unit.
    """

    side_file: Path
    job_file: Path
    side: dict[str, Any]
    assumptions: list[str] = field(default_factory=list)
    nominal: dict[str, Any] = field(default_factory=dict)


def check_deck(deck: Any, subcase: int | None = None, fmethod: int | None = None) -> Any:
    """Refuse a deck the chain cannot run on; return its (first) FLUTTER card.

    Parameters
    ----------
    deck : NastranDeck
        The parsed deck.
    subcase : int, optional
        The subcase whose FMETHOD names the FLUTTER card; default the first subcase
        with an FMETHOD.
    fmethod : int, optional
        A FLUTTER card ID, instead of a subcase's FMETHOD.

    Returns
    -------
    Flutter
        The FLUTTER card (its DENS, MACH and RFREQ/VEL FLFACTs exist).

    Raises
    ------
    DeckError
        No aero or flutter cards (e.g. a SOL 103 deck), no MKAERO entries, a FLUTTER
        card whose FLFACT is missing, ``fmethod`` not a FLUTTER card of the deck.
    """
    name = Path(deck.path).name
    if not deck.caero1 or not deck.flutters:
        missing = [c for c, have in (("CAERO1", deck.caero1), ("FLUTTER", deck.flutters))
                   if not have]
        raise DeckError(f"{name} (SOL {deck.sol or '?'}) has no {' and no '.join(missing)} "
                        "cards: flutterrisk needs a SOL 145 deck with aerodynamic and "
                        "flutter cards")
    if not deck.mkaero:
        raise DeckError(f"{name} has no MKAERO1/MKAERO2 entries: the aerodynamic matrices "
                        "need the (Mach, k) pairs they list")
    if fmethod is not None:
        if fmethod not in deck.flutters:
            raise DeckError(f"--fmethod {fmethod}: {name} has no FLUTTER {fmethod} (it has "
                            f"{sorted(deck.flutters)})")
        fl = deck.flutters[fmethod]
    else:
        subs = [s for s in deck.subcases if s.fmethod is not None
                and (subcase is None or s.id == subcase)]
        if not subs:
            what = f"subcase {subcase} has" if subcase is not None else "no subcase has"
            raise DeckError(f"{name}: {what} no FMETHOD (flutter request)"
                            + ("" if subcase is not None else
                               f"; name a FLUTTER card with --fmethod (the deck has "
                               f"{sorted(deck.flutters)})"), card="SUBCASE", field="FMETHOD")
        fl = deck.flutters.get(subs[0].fmethod)
        if fl is None:
            raise DeckError(f"FMETHOD = {subs[0].fmethod} refers to a missing FLUTTER card",
                            card="FLUTTER", card_id=subs[0].fmethod)
    for what, sid in (("DENS", fl.density), ("MACH", fl.mach), ("RFREQ/VEL", fl.rfreq_vel)):
        if sid not in deck.flfacts:
            raise DeckError(f"FLFACT {sid} is not defined", card="FLUTTER", card_id=fl.sid,
                            field=what)
    return fl


def _centroid(deck: Any, nids: Any) -> list[float]:
    xyz = np.array([deck.grids[int(n)].xyz for n in nids if n in deck.grids], dtype=float)
    return [round(float(x), 9) for x in xyz.mean(axis=0)] if xyz.size else [0.0, 0.0, 0.0]


def _element_grids(el: Any) -> tuple[int, ...]:
    for names in (("nids",), ("ga", "gb"), ("n1", "n2")):
        if all(hasattr(el, n) for n in names):
            vals = [getattr(el, n) for n in names]
            return tuple(int(v) for x in vals for v in (x if isinstance(x, tuple) else (x,)))
    return ()


def _elements_by_pid(deck: Any, skipped: dict[str, int]
                     ) -> dict[int, list[tuple[int, list[float]]]]:
    """(EID, centroid) of the elements of each PID; elements that are their own card
    (CELAS2, CONROD) are counted in ``skipped``."""
    by_pid: dict[int, list[tuple[int, list[float]]]] = {}
    for card, table in deck.elements.items():
        for eid, el in sorted(table.items()):
            pid = getattr(el, "pid", None)
            if pid is None and table:  # CELAS2, CONROD: the element is its own card
                skipped[card] = skipped.get(card, 0) + 1
            if pid is not None:
                by_pid.setdefault(int(pid), []).append(
                    (int(eid), _centroid(deck, _element_grids(el))))
    return by_pid


def _panel_kind(deck: Any, prop: Any) -> tuple[str | None, int, list[str]]:
    """(panel kind or None when not varied, number of plies, ply material cards) of a
    property: a PSHELL over MAT8 is a shell, over other materials a shear web; a PCOMP
    of MAT8/MAT1 plies a laminate."""
    cls = type(prop).__name__
    kind = _PROPERTY_KINDS.get(cls)
    if cls == "PShell":
        mats = [deck.materials.get(m) for m in (prop.mid1, prop.mid2) if m]
        kind = ("shell" if mats and all(type(m).__name__ == "Mat8" for m in mats)
                else "shear" if mats else None)
    n_plies = 0
    ply_mats: list[str] = []
    if cls == "PComp":  # ply-level scatter over MAT8 and MAT1 plies
        n_plies = len(prop.plies)
        ply_mats = [type(deck.materials.get(m)).__name__.upper() for m, _, _ in prop.plies]
        if all(m in ("MAT8", "MAT1") for m in ply_mats):
            kind = "laminate"
    return kind, n_plies, ply_mats


def _property_panel(kind: str, card: str, pid: int, els: list[tuple[int, list[float]]],
                    n_plies: int, ply_mats: list[str]) -> dict[str, Any]:
    """The side-file entry of the panel of one property card (a PBUSH panel lists its
    PID)."""
    if kind == "laminate":
        return {"kind": kind, "card": card, "plies": n_plies,
                **({"ply_materials": ply_mats} if "MAT1" in ply_mats else {}),
                "elements": [e for e, _ in els], "centroids": [c for _, c in els]}
    if kind == "pbush":
        return {"kind": "pbush", "card": card, "elements": [pid], "centroids": []}
    return {"kind": kind, "card": card, "elements": [e for e, _ in els],
            "centroids": [c for _, c in els]}


def draft_panels(
deck: Any) -> tuple[dict[str, dict[str, Any]], dict[str, int]]:
    """Panels of a deck, one per property card, plus the CONM2 masses.

    Parameters
    ----------
    deck : NastranDeck
        The parsed deck.

    Returns
    -------
    panels : dict
        Side-file ``panels`` table: name -> ``kind``, ``elements`` (EIDs; PIDs for
        ``pbush``), ``centroids`` (deck length unit), ``card``.
    not_varied : dict
        Card name -> count of the property and mass cards left out.

    Raises
    ------
    DeckError
        Nothing to vary (no supported property card used by an element, no CONM2).
    """
    skipped: dict[str, int] = {}
    by_pid = _elements_by_pid(deck, skipped)
    panels: dict[str, dict[str, Any]] = {}
    for pid in sorted(by_pid):
        prop = deck.properties.get(pid)
        if prop is None:
            raise DeckError("property not found (used by element "
                            f"{by_pid[pid][0][0]})", card="property", card_id=pid)
        card = getattr(prop, "card", None) or type(prop).__name__.upper()
        kind, n_plies, ply_mats = _panel_kind(deck, prop)
        if kind is None:
            skipped[card] = skipped.get(card, 0) + 1
            continue
        panels[f"{card}_{pid}"] = _property_panel(kind, card, pid, by_pid[pid], n_plies,
                                                  ply_mats)
    conm2 = deck.masses.get("CONM2", {})
    if conm2:
        ids = sorted(int(e) for e in conm2)
        panels["CONM2"] = {"kind": "conm2", "card": "CONM2", "elements": ids,
                           "centroids": [_centroid(deck, [conm2[e].nid]) for e in ids]}
    for name, table in deck.masses.items():
        if name != "CONM2" and table:
            skipped[name] = len(table)
    if not panels:
        raise DeckError(f"{Path(deck.path).name} has no properties to vary: no PSHELL, "
                        "PSHEAR, PCOMP, PBAR, PBEAM, PROD or PBUSH used by an element and no "
                        "CONM2"
                        + (f" (not varied: {', '.join(sorted(skipped))})" if skipped else ""))
    return panels, skipped


def _length_unit_m(units: dict[str, Any]) -> float | None:
    return _LENGTH_M.get(str(units.get("velocity", "")))


def draft_job(deck_path: str | Path, out: str | Path, *, v_dive: float | None = None,
              n_runs: int = 240, subcase: int | None = None, fmethod: int | None = None,
              length_unit_m: float | None = None, workers: int = 2,
              overwrite: bool = False, pilot: int = 30, seed: int = 0,
              damage_zones: dict[str, dict[str, Any]] | None = None,
              matched: bool = False,
              panel_rules: dict[str, dict[str, Any]] | None = None) -> Draft:
    """Draft ``out/<stem>_panels.json`` and ``out/job.toml`` for a deck.

    Parameters
    ----------
    deck_path : path
        NASTRAN SOL 145 deck.
    out : path
        Folder of the drafted files (created).
    v_dive : float
        Design dive speed V_D [deck velocity unit]; required (no NASTRAN card states it).
    n_runs : int
        ``virtual_tests.n_runs`` of the job (>= 10).
    subcase : int, optional
        Flutter subcase (``model.subcase``); default the deck's first with an FMETHOD.
    fmethod : int, optional
        Analyse this FLUTTER card instead of the one the case control selects.
    length_unit_m : float, optional
        Metres per deck length unit (correlation radii); default from AERO RHOREF's
        unit system, else an error asking for it.
    workers : int
        ``virtual_tests.workers`` of the job.
    overwrite : bool
        Replace existing drafted files (else an existing one is an error).
    pilot : int
        Pilot runs for the mechanism classes (:func:`discover_mechanisms`; 0: one
        class without a pilot).
    seed : int
        Pilot sample seed (runs ``0..pilot-1`` of the sampler with this seed).
    damage_zones : dict, optional
        Zone name -> rule (:func:`flutterrisk.virtual_tests.zones.parse_zone_rule`:
        ``pids``, ``elements``, ``set1``, ``box``); none by default. Written into the
        job as ``[[damage_zones]]`` (the side file keeps none); checked here.
    panel_rules : dict, optional
        Panel name -> rule (as ``damage_zones``): the elements it selects form one panel,
        taken out of their per-card panels (:func:`apply_panel_rules`). Written into the
        job as ``[[panels]]`` (the side file keeps the per-card panels); the nominal and
        the pilot run on the panels the job will have.
    matched : bool
        Virtual tests at the matched point of the FLUTTER card's one Mach number (EAS,
        ISA: an SI deck), not at its density; a PKNL card on one Mach is matched anyway.

    Returns
    -------
    Draft

    Raises
    ------
    InputError, DeckError
        The checks of :func:`check_deck`, no properties to vary, no flutter of the nominal
        deck in its velocity range, no ``v_dive``, files already there.
    """
    import dataclasses
    import warnings

    from flutterrisk.io.nastran import read_deck
    from flutterrisk.jsonio import write_json
    from flutterrisk.problems.deck import DeckAnalysis
    from flutterrisk.provenance import file_sha256
    from flutterrisk.uncertainty.random_fields import default_specs
    from flutterrisk.uncertainty.variants import StructuralVariant
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    deck_path = Path(deck_path)
    side_file, job_file = _draft_files(deck_path, n_runs, Path(out), overwrite)
    out = Path(out)
    deck = read_deck(deck_path)
    fl = check_deck(deck, subcase, fmethod)
    base, skipped = draft_panels(deck)
    # the rules go into job.toml ([[panels]], [[damage_zones]]), the side file keeps the
    # per-card panels: `run` applies the job's rules (apply_job_rules); here the same
    # functions give the nominal and the pilot the panels the job will have
    panels, panel_lines = apply_panel_rules(deck, base, panel_rules or {})
    zones, zone_lines = draft_damage_zones(deck, damage_zones or {})
    name = deck_path.name
    if fmethod is not None:
        deck.subcases = [dataclasses.replace(s, fmethod=int(fmethod)) for s in deck.subcases]
    an = DeckAnalysis(deck)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = an.flutter(subcase)
    crit, vels, unit = _nominal_crossing(name, deck, fl, res)
    unit_m = _checked_speed_and_unit(name, v_dive, crit, unit, length_unit_m, res.units)
    assert v_dive is not None
    machs, pknl_matched = _flutter_machs(name, deck, fl, matched, unit_m)
    kind_counts: dict[str, int] = {}
    for p in panels.values():
        kind_counts[p["kind"]] = kind_counts.get(p["kind"], 0) + 1
    specs = _used_specs(default_specs(unit_m), base)
    side: dict[str, Any] = {
        "generator_version": DRAFT_VERSION,
        "deck": name, "deck_sha256": file_sha256(deck_path),
        "units": {"velocity": unit, "length_unit_m": unit_m,
                  "system": res.units.get("system")},
        "v_dive": float(v_dive),
        "speed_kind": "EAS" if pknl_matched or matched else "TAS",
        "flutter": {"fmethod": fmethod, "card": fl.sid, "method": fl.method,
                    "subcase": subcase},
        "split_shared_cards": True,
        **({"matched": True} if matched else {}),
        "panels": base,
        "random_field": {
            k: {prop: {"panel_cov": s.panel_cov, "element_cov": s.element_cov,
                       "corr_radius": s.corr_radius} for prop, s in v.items()}
            for k, v in specs.items() if k in kind_counts},
        "damage_zones": {},
        "mechanism_classes": {"rule": "single", "names": ["flutter"]},
        "not_varied": skipped,
        "counts": dict(sorted(deck.card_count.items())),
    }
    out.mkdir(parents=True, exist_ok=True)
    write_json(side_file, side, what="side file")
    tmp = Path(tempfile.mkdtemp(prefix="flutterrisk-init-"))
    try:
        # the panels and zones the job will have (its rules applied), for the nominal and pilot
        job_side = tmp / side_file.name
        write_json(job_side, {**side, "panels": panels, "damage_zones": zones}, what="side file")
        # the nominal through the sampler's chain (split deck): must be the deck's own
        ev = TailEvaluator(deck_path, side_file=job_side, n_freq=8)
        nom = ev.evaluate_variant(-1, np.zeros(len(ev.feature_names)), StructuralVariant())
        shared = _shared_counts(deck, panels)
        d = Draft(side_file, job_file, side)
        d.nominal = {"deck": {"speed": crit.velocity, "frequency_hz": crit.frequency_hz,
                              "mechanism": crit.mechanism, "subcase": res.subcases[0].id},
                     "chain": {"speed": nom.flutter_speed, "frequency_hz": nom.flutter_frequency,
                               "status": nom.status, "mechanism": nom.mechanism},
                     "unit": unit, "n_features": len(ev.feature_names)}
        if matched:
            _check_matched(name, nom, float(machs[0]), ev.matched_settings(), unit)
        kinds = ", ".join(f"{n} {k}" for k, n in sorted(kind_counts.items()))
        a = d.assumptions
        a.append(f"panels: {len(panels)} ({kinds}), "
                 + ("by rule (job [[panels]]), the rest " if panel_lines else "")
                 + "one per property card plus the CONM2 masses -> job [[panels]] rules (over "
                 "the side file's per-card 'panels')")
        a += panel_lines
        if shared["properties"] or shared["materials"]:
            a.append(f"shared cards: {shared['properties']} property and {shared['materials']} "
                     "material cards are used by several varied elements or properties; each "
                     "element gets its own copy in memory (deck file untouched) -> "
                     "'split_shared_cards'")
        if skipped:
            a.append(f"not varied: {', '.join(f'{k} x{n}' for k, n in sorted(skipped.items()))} "
                     "(no scatter model for these cards)")
        a.append(_scatter_line(specs, kind_counts, unit_m))
        a.append(f"flight condition: FLUTTER {fl.sid} ({fl.method}, FLFACT {fl.density}/"
                 f"{fl.mach}/{fl.rfreq_vel}: {vels.min():.6g} to {vels.max():.6g} {unit})"
                 + (", chosen by --fmethod instead of the case control's" if fmethod else "")
                 + f"; V_D = {v_dive:g} {unit} {side['speed_kind']} -> 'v_dive', job "
                 "model.v_dive")
        a.append(_pilot_classes(deck_path, job_side, pilot, seed, nom, side, side_file, d))
        a += zone_lines
        for w in dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught):
            a.append(f"the deck's nominal analysis warned: {w}")
        margin = None
        if pknl_matched or matched:
            margin, line = _matched_margin(name, nom, float(v_dive), float(machs[0]),
                                           pknl_matched, unit_m, unit, crit.velocity)
            a.append(line)
        _write_job(job_file, deck_path, side_file, name, v_dive, n_runs, subcase, workers,
                   margin, panel_rules or {}, damage_zones or {})
        return d
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _draft_files(deck_path: Path, n_runs: int, out: Path, overwrite: bool
                 ) -> tuple[Path, Path]:
    """The side file and job file to draft, after checking the deck exists, ``n_runs``
    and that neither file is there (unless ``overwrite``)."""
    if not deck_path.is_file():
        raise InputError(f"DECK {str(deck_path)!r}: deck not found")
    if int(n_runs) != n_runs or n_runs < 10:
        raise InputError(f"--n-runs must be an integer >= 10 (the job needs 10 runs with "
                         f"flutter at least), got {n_runs!r}")
    side_file = out / f"{deck_path.stem}_panels.json"
    job_file = out / "job.toml"
    for f in (side_file, job_file):
        if f.exists() and not overwrite:
            raise InputError(f"{str(f)!r} exists: edit it, or run init again with --force "
                             "to draft it anew")
    return side_file, job_file


def _nominal_crossing(name: str, deck: Any, fl: Any, res: Any) -> tuple[Any, np.ndarray, str]:
    """(lowest flutter point, the card's speed table, velocity unit) of the nominal deck;
    no flutter in the table is an error suggesting another card or a wider FLFACT."""
    pts = [p for sc in res.subcases for p in sc.flutter_points]
    vels = np.abs(np.asarray(deck.flfacts[fl.rfreq_vel].factors, dtype=float))
    unit = str(res.units.get("velocity", "deck units"))
    if not pts:
        others = sorted(set(deck.flutters) - {fl.sid})
        raise InputError(
            f"{name}: FLUTTER {fl.sid} ({fl.method}) finds no flutter in its table "
            f"(FLFACT {fl.rfreq_vel}: {vels.min():.6g} to {vels.max():.6g} {unit}): no "
            "nominal crossing to scatter around; "
            + (f"analyse another FLUTTER card with --fmethod (the deck also has "
               f"{', '.join(map(str, others))})" if others
               else f"extend FLFACT {fl.rfreq_vel}"))
    return min(pts, key=lambda p: p.velocity), vels, unit


def _checked_speed_and_unit(name: str, v_dive: float | None, crit: Any, unit: str,
                            length_unit_m: float | None, units: dict[str, Any]) -> float:
    """Check ``v_dive`` (required: the error suggests one from the nominal flutter
    speed); the deck's length unit [m], given or identified from its units."""
    if v_dive is None:
        raise InputError(f"{name}: no NASTRAN card states the dive speed: give --v-dive V_D "
                         f"in {unit} (the nominal flutter speed is {crit.velocity:.5g} "
                         f"{unit}: --v-dive {crit.velocity / 1.15:.4g} puts it at 1.15 V_D)")
    if not np.isfinite(v_dive) or v_dive <= 0:
        raise InputError(f"--v-dive must be a speed > 0, got {v_dive!r}")
    unit_m = length_unit_m if length_unit_m is not None else _length_unit_m(units)
    if unit_m is None:
        raise InputError(f"{name}: the deck's length unit is not identified "
                         f"({units.get('source')}): give --length-unit M (metres "
                         "per deck length unit, e.g. 0.0254 for inches) for the correlation "
                         "radii")
    return unit_m


def _flutter_machs(name: str, deck: Any, fl: Any, matched: bool,
                   unit_m: float) -> tuple[np.ndarray, bool]:
    """The FLUTTER card's Mach numbers and whether it is a PKNL matched point (PKNL on
    one Mach); ``matched`` needs one Mach and an SI deck."""
    machs = np.unique(np.asarray(deck.flfacts[fl.mach].factors, dtype=float))
    pknl_matched = fl.method.upper().startswith("PKNL") and machs.size == 1
    if matched and machs.size != 1:
        raise InputError(f"{name}: --matched: FLUTTER {fl.sid} lists {machs.size} Mach numbers "
                         f"(FLFACT {fl.mach}); the matched point needs one: choose a FLUTTER "
                         "card on one Mach with --fmethod")
    if matched and unit_m != 1.0:
        raise InputError(f"{name}: --matched: the matched point uses the ISA atmosphere in SI "
                         f"units (m, kg, s); this deck's length unit is {unit_m:g} m")
    return machs, pknl_matched


def _scatter_line(specs: dict[str, Any], kind_counts: dict[str, int], unit_m: float) -> str:
    """The assumption line of the default scatter of the panels' kinds."""
    return ("scatter: METHOD.md sec. 6 table (COV panel/element, correlation radius in "
            f"deck length unit, 1 unit = {unit_m:g} m): "
            + "; ".join(f"{k}.{'ply*.' if k == 'laminate' else ''}{p} "
                        f"{s.panel_cov:g}/{s.element_cov:g}"
                        + (f"/R {s.corr_radius:.4g}" if s.corr_radius else "")
                        for k, v in specs.items() if k in kind_counts for p, s in v.items())
            + " -> job [random_field.<kind>] (over the side file's 'random_field'), or "
            "a [[panels]] rule's cov (docs/your_deck.md)")


def _pilot_classes(deck_path: Path, job_side: Path, pilot: int, seed: int, nom: Any,
                   side: dict[str, Any], side_file: Path, d: Draft) -> str:
    """Mechanism classes from ``pilot`` runs (written into the side file and
    ``d.nominal``), or one class without a pilot; returns the assumption line."""
    from flutterrisk.jsonio import write_json
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    if int(pilot) != pilot or pilot < 0:
        raise InputError(f"--pilot must be an integer >= 0, got {pilot!r}")
    if not pilot:
        return "mechanism classes: one ('flutter'), no pilot -> side file 'mechanism_classes'"
    pev = TailEvaluator(deck_path, side_file=job_side, n_freq=8, seed=int(seed))
    runs = [pev(i) for i in range(int(pilot))]
    ok = [r for r in runs if r.status == "ok" and r.participation is not None]
    spec, evid = discover_mechanisms(np.array([r.participation for r in ok]).reshape(
        len(ok), -1), nom.natural_frequencies, random_state=int(seed))
    evid["pilot"] = {"runs": int(pilot), "seed": int(seed), "with_flutter": len(ok)}
    side["mechanism_classes"] = spec
    side["mechanism_evidence"] = evid
    write_json(side_file, side, what="side file")
    d.nominal["pilot"] = evid
    return (f"mechanism classes: pilot of {pilot} runs (seed {seed}, {len(ok)} with "
            f"flutter, {evid['rigid_modes']} rigid-body modes summed): "
            f"{evid['decision']} -> side file 'mechanism_classes'")


def _matched_margin(name: str, nom: Any, v_dive: float, mach: float, pknl_matched: bool,
                    unit_m: float, unit: str, deck_speed: float) -> tuple[float, str]:
    """The job's design margin at the matched point (nominal EAS / V_D) and its
    assumption line; no matched flutter point of the nominal is an error."""
    from flutterrisk.virtual_tests.matched import sigma_at_eas

    if nom.status != "ok" or not np.isfinite(nom.flutter_speed):
        raise InputError(f"{name}: PKNL matched-point deck, but the sampler's chain finds "
                         f"no matched flutter point of the nominal ({nom.status}): "
                         "nothing to scatter around")
    margin = float(nom.flutter_speed) / float(v_dive)
    what = ("PKNL matched point (one Mach)" if pknl_matched else
            f"matched point at Mach {mach:g} (asked: --matched -> side file "
            "'matched')")
    sig = (f", density ratio {sigma_at_eas(float(nom.flutter_speed), float(mach)):.4g}"
           if unit_m == 1.0 else "")
    return margin, (f"{what}: the virtual tests give EAS at the matched point "
                    f"({nom.flutter_speed:.6g} {unit}{sig}), not the deck's TAS crossing "
                    f"({deck_speed:.6g}); job model.design_margin = {margin:.4g} (that EAS / "
                    "V_D), V_D taken as EAS")


def _used_specs(specs: dict[str, Any], panels: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The default specs of the kinds and properties the panels vary (a laminate of MAT8
    plies has no MAT1 ``e``, one of MAT1 plies no ``e1, e2, g12``)."""
    from flutterrisk.uncertainty.random_fields import base_property, panel_properties

    used: dict[str, set[str]] = {}
    for p in panels.values():
        props = panel_properties(p["kind"], p.get("plies", 0), p.get("ply_materials", ()))
        used.setdefault(p["kind"], set()).update(base_property(q) for q in props)
    return {k: {q: s for q, s in v.items() if q in used[k]} for k, v in specs.items()
            if k in used}


def _check_matched(name: str, nom: Any, mach: float, ms: dict[str, Any] | None,
                   unit: str) -> None:
    """Refuse a matched point asked for that the nominal does not have in the atmosphere."""
    from flutterrisk.virtual_tests.matched import sigma_at_eas

    rng = (f"EAS {ms['v_min_eas']:.5g} to {ms['v_max_eas']:.5g} {unit}" if ms else "")
    if nom.status != "ok" or not np.isfinite(nom.flutter_speed):
        raise InputError(f"{name}: --matched: no matched flutter point of the nominal at Mach "
                         f"{mach:g} in the card's speed range ({rng}; {nom.status}); ask for "
                         "a higher Mach (a FLUTTER card on it, --fmethod) or leave out "
                         "--matched")
    sigma = sigma_at_eas(float(nom.flutter_speed), mach)
    if sigma > 1.0:
        raise InputError(f"{name}: --matched: at Mach {mach:g} the nominal flutters at "
                         f"{nom.flutter_speed:.5g} {unit} EAS, which needs density ratio "
                         f"{sigma:.3g} (below sea level, not a flight condition); ask for a "
                         "higher Mach or leave out --matched")


def _in_box(c: Any, lo: np.ndarray, hi: np.ndarray) -> bool:
    x = np.asarray(c, dtype=float)
    return bool(np.all((x >= lo - 1e-12) & (x <= hi + 1e-12)))


def apply_panel_rules(deck: Any, panels: dict[str, dict[str, Any]],
                      rules: dict[str, dict[str, Any]], where: str = "--panel"
                      ) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Group elements into panels by rule (``init --panel``, job config ``[[panels]]``).

    A rule (:func:`flutterrisk.virtual_tests.zones.parse_zone_rule` or
    :func:`~flutterrisk.virtual_tests.zones.rule_from_table`: ``pids``, ``elements``,
    ``set1``, ``box`` of centroids, all must hold) selects elements of the given panels
    (not the CONM2 or PBUSH ones); they become panel ``NAME`` and leave the panels they
    were in, which are dropped when empty. A rule's ``cov`` table becomes the new panel's
    ``cov`` (its random-field inputs, :func:`~flutterrisk.uncertainty.random_fields.
    specs_from_side`).

    Parameters
    ----------
    deck : NastranDeck
        The parsed deck (its elements and grids; not changed).
    panels : dict
        The side-file ``panels`` table (:func:`draft_panels`; not changed).
    rules : dict
        ``{name: rule table}``, applied in order.
    where : str, optional
        The start of the error messages (the option or job config key).

    Returns
    -------
    panels : dict
        The new ``panels`` table: the rules' panels first, then the remaining ones.
    lines : list of str
        One assumption line per rule's panel.

    Raises
    ------
    InputError
        A name already used, a listed element that is in no varied panel, no element
        selected, two rules selecting one element (an element belongs to one panel), or
        elements of different kinds (or laminates of different plies) in one panel; the
        message starts with ``where`` and the rule's name.
    """
    from flutterrisk.virtual_tests.zones import ids_text

    if not rules:
        return panels, []
    pid_of = {int(e): getattr(el, "pid", None) for t in deck.elements.values()
              for e, el in t.items()}
    where_of: dict[int, tuple[str, int]] = {}
    for pname, p in panels.items():
        if p["kind"] not in ("conm2", "pbush"):
            for i, e in enumerate(p["elements"]):
                where_of[int(e)] = (pname, i)

    def centroid(e: int) -> Any:
        pn, i = where_of[e]
        return panels[pn]["centroids"][i]

    new: dict[str, dict[str, Any]] = {}
    lines = []
    taken: dict[int, str] = {}
    for name, rule in rules.items():
        at = f"{where} {name}"
        if name in panels:
            raise InputError(f"{at}: the panel name is taken by a panel of the side file; "
                             "choose another")
        sel = _rule_selection(deck, at, rule, where_of, pid_of, centroid)
        both = [e for e in sel if e in taken]
        if both:
            raise InputError(f"{at}: the rule {rule.get('rule', '')!r} selects elements "
                             f"{ids_text(both[:5])}{' ...' if len(both) > 5 else ''} that "
                             f"rule {taken[both[0]]!r} selects too ({len(both)} elements); "
                             "an element belongs to one panel: narrow one rule")
        new[name] = _rule_panel(at, rule, sel, [panels[where_of[e][0]] for e in sel],
                                [centroid(e) for e in sel])
        lines.append(f"panel {name!r} by rule {rule.get('rule', '')!r}: {len(sel)} "
                     f"{new[name]['kind']} elements"
                     + (f", cov {_cov_text(rule['cov'])}" if rule.get("cov") else ""))
        for e in sel:
            taken[e] = name
    return {**new, **_panels_without(panels, taken)}, lines


def _rule_selection(deck: Any, at: str, rule: dict[str, Any],
                    where_of: dict[int, tuple[str, int]], pid_of: dict[int, Any],
                    centroid: Callable[[int], Any]) -> list[int]:
    """The sorted EIDs of varied panels that meet every condition of one rule (listed
    elements and SET1 must all be in varied panels); none is an error."""
    from flutterrisk.virtual_tests.zones import ids_text, resolve_set1

    cand = set(where_of)
    for key, ids in (("elements", rule.get("elements")),
                     ("set1", resolve_set1(deck, at, rule))):
        if ids is None:
            continue
        bad = sorted(set(ids) - cand)
        if bad:
            src = "elements" if key == "elements" else f"SET1 {rule['set1']}"
            raise InputError(f"{at}: {src} {ids_text(bad[:5])}"
                             f"{' ...' if len(bad) > 5 else ''} are in no varied panel "
                             f"({len(bad)} of {len(ids)})")
        cand &= set(ids)
    if "pids" in rule:
        cand = {e for e in cand if pid_of.get(e) in set(rule["pids"])}
    if "box" in rule:
        lo = np.minimum(*map(np.asarray, rule["box"]))
        hi = np.maximum(*map(np.asarray, rule["box"]))
        cand = {e for e in cand if _in_box(centroid(e), lo, hi)}
    if not cand:
        raise InputError(f"{at}: no element of a varied panel meets the rule "
                         f"{rule.get('rule', '')!r}")
    return sorted(cand)


def _rule_panel(at: str, rule: dict[str, Any], sel: list[int],
                owners: list[dict[str, Any]], centroids: list[Any]) -> dict[str, Any]:
    """The panel of a rule's elements ``sel`` (``owners``: the panel each is in now),
    which must all be of one kind (and laminates of the same plies)."""
    kinds = {(p["kind"], p.get("plies", 0), tuple(p.get("ply_materials", ()))) for p in owners}
    if len(kinds) > 1:
        raise InputError(f"{at}: the rule selects elements of different kinds "
                         f"{sorted((k, n) for k, n, _ in kinds)} ((kind, plies)); one panel "
                         "scatters one kind")
    first = owners[0]
    return {"kind": first["kind"], "card": first["card"],
            **({"plies": first["plies"]} if "plies" in first else {}),
            **({"ply_materials": first["ply_materials"]}
               if "ply_materials" in first else {}),
            "elements": sel, "centroids": centroids,
            "rule": rule.get("rule", ""),
            **({"cov": dict(rule["cov"])} if rule.get("cov") else {})}


def _panels_without(panels: dict[str, dict[str, Any]],
                    taken: dict[int, str]) -> dict[str, dict[str, Any]]:
    """The panels with the ``taken`` elements removed (emptied panels dropped; CONM2
    and PBUSH panels kept as they are)."""
    kept: dict[str, dict[str, Any]] = {}
    for pname, p in panels.items():
        if p["kind"] in ("conm2", "pbush"):
            kept[pname] = p
            continue
        idx = [i for i, e in enumerate(p["elements"]) if int(e) not in taken]
        if len(idx) == len(p["elements"]):
            kept[pname] = p
        elif idx:
            kept[pname] = {**p, "elements": [p["elements"][i] for i in idx],
                           "centroids": [p["centroids"][i] for i in idx]}
    return kept


def _cov_text(cov: Any) -> str:
    return "; ".join(f"{prop} " + ", ".join(f"{k} {v}" for k, v in d.items())
                     for prop, d in dict(cov).items() if isinstance(d, dict))


def draft_damage_zones(deck: Any, rules: dict[str, dict[str, Any]],
                       where: str = "--damage-zone"
                       ) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Side-file ``damage_zones`` from rules, and the assumption lines saying so.

    Each zone is ``{"description", "elements"}`` (the shared layout); its widths along
    x are computed here once (an element without a width along x is refused now rather
    than when the sampler needs it) and again from the mesh by the sampler. Two zones
    may not share an element (a damage would count twice).

    Parameters
    ----------
    deck : NastranDeck
        The parsed deck.
    rules : dict
        ``{name: rule table}`` (:func:`flutterrisk.virtual_tests.zones.parse_zone_rule`
        or :func:`~flutterrisk.virtual_tests.zones.rule_from_table`).
    where : str, optional
        The start of the error messages (the option or job config key).

    Returns
    -------
    zones : dict
        The side-file ``damage_zones`` table (``{}`` without rules).
    lines : list of str
        One assumption line per zone (its element count and width range, deck length
        unit), or one saying why there is none.

    Raises
    ------
    InputError
        A rule that selects no shell element, or an element two zones select.
    """
    from flutterrisk.virtual_tests.zones import SHELL_CARDS, ids_text, select_zone, zone_widths

    n_shell = sum(len(deck.elements.get(c, {})) for c in SHELL_CARDS)
    if not rules:
        why = ("the deck has no shell elements (CQUAD4, CTRIA3) to damage" if not n_shell
               else f"none asked for ({n_shell} shell elements: add zones with "
               "--damage-zone NAME=pid:..|elements:..|box:x0,y0,z0,x1,y1,z1, or "
               "[[damage_zones]] tables in job.toml)")
        return {}, [f"damage zones: {why}; the job's life stage runs without damage -> "
                    "job [[damage_zones]]"]
    zones: dict[str, dict[str, Any]] = {}
    lines = []
    taken: dict[int, str] = {}
    for name, rule in rules.items():
        els = select_zone(deck, name, rule)
        both = [e for e in els if e in taken]
        if both:
            raise InputError(f"{where} {name}: the rule {rule.get('rule', '')!r} selects "
                             f"elements {ids_text(both[:5])}{' ...' if len(both) > 5 else ''}"
                             f" that zone {taken[both[0]]!r} has too ({len(both)} elements);"
                             " a damage would count twice: narrow one rule")
        taken.update({e: name for e in els})
        w = np.asarray(zone_widths(deck, els))
        zones[name] = {"description": f"rule {rule.get('rule', '')!r}: "
                                      f"{len(els)} shell elements; width W along the "
                                      "aircraft x axis from the mesh",
                       "elements": els}
        lines.append(f"damage zone {name!r}: {len(els)} shell elements by rule "
                     f"{rule.get('rule', '')!r}, width along x {w.min():.4g} to "
                     f"{w.max():.4g} deck length units (from the mesh) -> job "
                     "[[damage_zones]]")
    return zones, lines


def apply_job_rules(deck: Any, side: dict[str, Any], panel_rules: list[dict[str, Any]],
                    zone_rules: list[dict[str, Any]], random_field: dict[str, Any],
                    where: str = "job config") -> tuple[dict[str, Any], list[str]]:
    """The side file a job runs on: the side file with the job config's rules applied.

    Precedence (the job config wins, key by key): ``[[panels]]`` rules take their
    elements out of the side file's panels into new panels (:func:`apply_panel_rules`;
    a rule's ``cov`` is its panel's random-field inputs); ``[[damage_zones]]``, when
    given, replace the side file's damage zones (``damage_zones`` and the old
    ``damage_zone``); ``[random_field]`` replaces the side file's ``random_field``
    entries property by property (keys left out keep the side file's, then METHOD.md's).

    Parameters
    ----------
    deck : NastranDeck
        The job's deck (read, not changed).
    side : dict
        The side file's content (not changed).
    panel_rules, zone_rules : list of dict
        Rule tables (:func:`flutterrisk.virtual_tests.zones.rule_from_table`), in order.
    random_field : dict
        ``{kind: {property: {panel_cov, element_cov, corr_radius, named_elements}}}``.
    where : str, optional
        The start of the error messages.

    Returns
    -------
    side : dict
        A new side file content (``job_rules`` records what was applied).
    lines : list of str
        One line per rule applied.

    Raises
    ------
    InputError
        A rule that matches no element, overlapping rules, a bad ``cov`` or
        ``random_field`` entry (the message names the job config key).
    """
    import copy

    from flutterrisk.uncertainty.random_fields import specs_from_side

    out = copy.deepcopy(side)
    lines: list[str] = []
    if panel_rules:
        names = [r["name"] for r in panel_rules]
        rules = {r["name"]: r for r in panel_rules}
        if len(set(names)) != len(names):
            raise InputError(f"{where}: [[panels]] names {names} repeat one")
        out["panels"], lines = apply_panel_rules(deck, out["panels"], rules,
                                                 f"{where}: panels")
    if zone_rules:
        names = [r["name"] for r in zone_rules]
        if len(set(names)) != len(names):
            raise InputError(f"{where}: [[damage_zones]] names {names} repeat one")
        out.pop("damage_zone", None)
        try:
            out["damage_zones"], zl = draft_damage_zones(
                deck, {r["name"]: r for r in zone_rules}, f"{where}: damage_zones")
        except InputError as exc:
            msg = str(exc)
            raise InputError(msg if msg.startswith(where) else f"{where}: {msg}") from None
        lines += [f"{line.rsplit(' -> ', 1)[0]} (replaces the side file's zones)"
                  for line in zl]
    if random_field:
        try:
            specs_from_side({"random_field": random_field})
        except InputError as exc:
            raise InputError(str(exc).replace("side file: ", f"{where}: ", 1)) from None
        rf = out.setdefault("random_field", {})
        for kind, props in random_field.items():
            for prop, d in props.items():
                rf.setdefault(kind, {}).setdefault(prop, {}).update(d)
                lines.append(f"random_field.{kind}.{prop}: "
                             + ", ".join(f"{k} {v}" for k, v in d.items())
                             + " (over the side file's)")
    try:  # a panel rule's cov, validated with its panel's kind
        specs_from_side({"panels": {n: p for n, p in out["panels"].items()
                                    if n in {r["name"] for r in panel_rules}}})
    except InputError as exc:
        raise InputError(str(exc).replace("side file: ", f"{where}: ", 1)) from None
    out["job_rules"] = {"panels": [r["rule"] for r in panel_rules],
                        "damage_zones": [r["rule"] for r in zone_rules],
                        "random_field": random_field}
    return out, lines


#: two clusters are two mechanisms only when they are well separated (silhouette), far
#: apart (L1 distance of their mean participations: 0.3 = 15 % of the flutter's energy
#: moved between modes) and neither is a handful of runs
MIN_SILHOUETTE, MIN_CENTROID_L1, MIN_SHARE = 0.5, 0.3, 0.1


def discover_mechanisms(participation: np.ndarray, frequencies_hz: np.ndarray,
                        random_state: int = 0) -> tuple[dict[str, Any], dict[str, Any]]:
    """Mechanism classes from a pilot sample's critical-mode participations.

    The leading rigid-body modes (below 1e-3 of the highest frequency kept) are summed
    into one coordinate (:func:`~flutterrisk.virtual_tests.features.group_rigid`), then
    2-means (scikit-learn ``KMeans``, ``n_init=10``) splits the runs; two classes are kept
    when the split is well separated (silhouette >= :data:`MIN_SILHOUETTE`), the mean
    participations differ by at least :data:`MIN_CENTROID_L1` (L1) and the smaller class
    holds at least :data:`MIN_SHARE` of the runs (and 3); else one class.

    Parameters
    ----------
    participation : (n_runs, n_modes) array
        Per-run participation of the natural modes in the critical flutter mode (runs with
        flutter only).
    frequencies_hz : (n_modes,) array
        The nominal natural frequencies [Hz].
    random_state : int
        KMeans seed.

    Returns
    -------
    spec : dict
        The side file's ``mechanism_classes`` (``single`` or ``nearest_centroid``).
    evidence : dict
        ``n_runs``, ``rigid_modes``, ``sizes``, ``silhouette``, ``centroid_l1``,
        ``decision`` (one line).
    """
    from sklearn.cluster import KMeans
    from sklearn.metrics import silhouette_score

    from flutterrisk.virtual_tests.features import group_rigid

    f = np.asarray(frequencies_hz, dtype=float)
    rigid = 0
    while rigid < f.size and f[rigid] < 1e-3 * np.nanmax(f):
        rigid += 1
    P = group_rigid(np.asarray(participation, dtype=float), rigid)
    ev: dict[str, Any] = {"n_runs": int(P.shape[0]), "rigid_modes": rigid}
    single = {"rule": "single", "names": ["flutter"]}
    if P.shape[0] < 10:
        ev["decision"] = f"one class: {P.shape[0]} pilot runs with flutter (10 needed to split)"
        return single, ev
    if np.allclose(P, P[0], atol=1e-12):
        ev["decision"] = "one class: every pilot run has the same participation"
        return single, ev
    km = KMeans(n_clusters=2, n_init=10, random_state=random_state).fit(P)
    lab = km.labels_
    sizes = np.bincount(lab, minlength=2)
    sil = float(silhouette_score(P, lab)) if sizes.min() > 1 else 0.0
    cents = np.array([P[lab == k].mean(axis=0) for k in range(2)])
    l1 = float(np.abs(cents[0] - cents[1]).sum())
    ev.update(sizes=sizes.tolist(), silhouette=sil, centroid_l1=l1)
    two = (sil >= MIN_SILHOUETTE and l1 >= MIN_CENTROID_L1
           and sizes.min() >= max(3, MIN_SHARE * P.shape[0]))
    crit = (f"2-means: sizes {sizes[0]}/{sizes[1]}, silhouette {sil:.2f} (needs >= "
            f"{MIN_SILHOUETTE}), centroid L1 distance {l1:.3f} (needs >= {MIN_CENTROID_L1}), "
            f"smaller share {sizes.min() / P.shape[0]:.2f} (needs >= {MIN_SHARE})")
    if not two:
        ev["decision"] = f"one class ({crit}: not all met)"
        return single, ev

    def name(c: np.ndarray) -> str:  # the two leading coordinates, as mode numbers
        top = np.argsort(c)[::-1][:2]
        lbl = ["rigid" if (rigid > 1 and i == 0) else f"mode{i + 1 + max(rigid - 1, 0)}"
               for i in top]
        return "+".join(lbl)

    names = [name(c) for c in cents]
    if names[0] == names[1]:
        names = [f"{names[0]}_a", f"{names[1]}_b"]
    ev["decision"] = f"two classes {names} ({crit})"
    return {"rule": "nearest_centroid", "names": names,
            "centroids": [[round(float(x), 6) for x in c] for c in cents],
            "rigid_modes": rigid}, ev


def _shared_counts(deck: Any, panels: dict[str, dict[str, Any]]) -> dict[str, int]:
    """Property / material cards used by more than one varied element / property."""
    from flutterrisk.uncertainty.variants import property_mids

    users: dict[int, int] = {}
    mat_users: dict[int, set[tuple[int, int]]] = {}
    where = {int(e): el for t in deck.elements.values() for e, el in t.items()}
    for p in panels.values():
        if p["kind"] in ("pbush", "conm2"):
            continue
        for e in p["elements"]:
            pid = int(where[int(e)].pid)
            users[pid] = users.get(pid, 0) + 1
    for pid in users:
        for k, m in enumerate(property_mids(deck.properties[pid])):
            mat_users.setdefault(int(m), set()).add((pid, k))
    return {"properties": sum(1 for n in users.values() if n > 1),
            "materials": sum(1 for s in mat_users.values() if len(s) > 1)}


def _write_job(path: Path, deck: Path, side: Path, name: str, v_dive: float, n_runs: int,
               subcase: int | None, workers: int, margin: float | None,
               panel_rules: dict[str, Any], zone_rules: dict[str, Any]) -> None:
    from flutterrisk.jsonio import write_text
    from flutterrisk.virtual_tests.zones import rule_tables_toml

    zones = bool(zone_rules)

    rel_deck = os.path.relpath(deck.resolve(), path.parent.resolve())
    if rel_deck.startswith(".."):  # not below the job's folder: the absolute path reads better
        rel_deck = str(deck.resolve())
    lines = [
        f"# flutterrisk run {path}   (drafted by flutterrisk init from {name})",
        "#",
        "# Every key is optional but model.deck; the full schema with defaults:",
        "# `flutterrisk run --schema`. Relative paths are relative to this file's folder.",
        "",
        "[job]",
        f'name = "{name}: fleet and life POF"',
        "seed = 0",
        "",
        "[model]",
        f'deck = "{rel_deck}"',
        f'panels = "{side.name}"      # the drafted side file: panels, V_D, classes',
        f"v_dive = {float(v_dive)!r}",
    ]
    if subcase is not None:
        lines.append(f"subcase = {int(subcase)}")
    if margin is not None:
        lines.append("# PKNL matched-point deck: the nominal V_f / V_D at the matched point "
                     "(EAS, through the")
        lines.append("# sampler's chain), not the deck's lowest TAS crossing over V_D")
        lines.append(f"design_margin = {margin:.6g}")
    lines += [
        "",
        "[virtual_tests]",
        'store = "runs.nc"',
        f"n_runs = {int(n_runs)}",
        "seed = 0",
        ('damage = "none"          # intact virtual tests; the life stage damages the '
         "[[damage_zones]] below" if zones else
         'damage = "none"          # no [[damage_zones]]: lives without damage'),
        f"workers = {int(workers)}",
        "",
        "[surrogate]",
        'artifact = "surrogate"',
        'model = "min-of-experts"',
        "",
        "[fleet]",
        "# y_mean = 0.9, y_std = 0.09 (METHOD.md sec. 4), certification_margin = 1.15",
        'cov_x = "virtual_tests"',
        "",
        "# Panels, damage zones and scatter by rule: applied by `flutterrisk run` over the",
        "# side file (the job wins: [[panels]] take their elements out of the side file's",
        "# panels, [[damage_zones]] replace its zones, [random_field] its entries). A rule",
        "# selects elements by pids, elements (\"1-40,45\" or a list), set1 (a SET1 card",
        "# of element IDs) and/or box = [x0, y0, z0, x1, y1, z1] (centroids, deck length",
        "# unit), all of which must hold; an element belongs to one rule. E.g.",
        "#   [[panels]]",
        '#   name = "spar"',
        '#   pids = "201-205"',
        "#   cov = {e = {panel_cov = 0.05}}     # this panel's random-field inputs",
        "#   [random_field.bar]                 # every bar panel's",
        "#   area = {panel_cov = 0.03, element_cov = 0.01, corr_radius = 0.5}",
        "# After a change: flutterrisk run ... --regenerate (new virtual tests).",
        "",
    ]
    lines += rule_tables_toml("panels", panel_rules)
    lines += rule_tables_toml("damage_zones", zone_rules)
    write_text(path, "\n".join(lines) + "\n", what="job config")
