"""The virtual test of a NASTRAN aeroelastic model: one structural variant -> flutter.

:class:`TailEvaluator` is the evaluation object of
:func:`~flutterrisk.virtual_tests.sample.sample_virtual_tests` for a deck with a panel
side file (``models/tail/tail.bdf`` + ``tail_panels.json``). For run ``i``:

1. ``rng = run_rng(seed, i)``; random fields
   (:class:`~flutterrisk.uncertainty.random_fields.RandomFieldModel`, METHOD.md sec. 6)
   then, if requested, a damage (:class:`~flutterrisk.uncertainty.damage.DamageModel`,
   sec. 7) are drawn from it, in this order;
2. the variant's replacement cards
   (:func:`~flutterrisk.uncertainty.variants.build_variant`) go into a copy of the
   nominal FE model (:meth:`FEModel.with_properties`: only the changed element
   matrices are recomputed, the sparsity pattern and constraints are reused);
3. its lowest ``max(PARAM LMODES, n_freq)`` normal modes (shift-invert Lanczos from
   the nominal model's shift), the AICs from the cache and the modal projection
   (:meth:`flutterrisk.problems.deck.DeckAnalysis.flutter_problems`), then the critical point
   by the numba p-k batch kernel (:func:`flutterrisk.flutter.batch.solve_batch`,
   ``speed_tol = 1e-3``, one variant); when the kernel reports ``"failed: ..."``
   (tracking, convergence, refinement) the run falls back to
   :meth:`~flutterrisk.problems.deck.DeckAnalysis.flutter_for_fe` (``solve_pk``, with a finer
   speed table on a tracking warning). BLAS is limited to one thread per run;
4. the critical flutter point, its mechanism (dominant modes) and class (``"fin"`` /
   ``"rudder"`` by the rudder energy of those modes, see
   :mod:`~flutterrisk.virtual_tests.features`), the first natural frequencies and
   every warning go into a :class:`~flutterrisk.virtual_tests.store.RunResult`.

Heavy state (deck, FE model, aero mesh, splines, AIC cache) is built lazily once per
process and kept in a module-level cache, so the evaluator pickles small (paths and
settings) for joblib/Dask workers.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.provenance import file_sha256
from flutterrisk.uncertainty.damage import (
    LEGACY_ZONE,
    DamageModel,
    ZonedDamageModel,
    damage_features,
    parse_damage_option,
    read_damage_zones,
)
from flutterrisk.uncertainty.random_fields import RandomFieldModel, load_panels, specs_from_side
from flutterrisk.uncertainty.variants import StructuralVariant, build_variant
from flutterrisk.virtual_tests.features import (
    feature_names,
    mechanism_classifier,
    rudder_energy_fractions,
)
from flutterrisk.virtual_tests.matched import RHO0, lowest_by_class, matched_search, sigma_at_eas
from flutterrisk.virtual_tests.sample import run_rng
from flutterrisk.virtual_tests.store import RunResult

__all__ = [
    "TailEvaluator",
    "apply_flutter_choice",
    "damage_zone_elements",
    "prepare_deck",
    "side_file_for",
]


def side_file_for(deck: Path) -> Path:
    """``<stem>_panels.json`` next to the deck.

    Parameters
    ----------
    deck : Path
        The deck file.

    Returns
    -------
    Path
        The side file's path (it may not exist).
    """
    return deck.with_name(f"{deck.stem}_panels.json")


def apply_flutter_choice(deck: Any, side: dict) -> None:
    """``"flutter": {"fmethod": SID}`` of a side file: every flutter subcase analyses SID.

    The deck is changed in memory (its subcases' FMETHOD); nothing without the key.

    Parameters
    ----------
    deck : NastranDeck
        The parsed deck, changed in place.
    side : dict
        The side file's content.

    Raises
    ------
    InputError
        The deck has no FLUTTER card SID.
    """
    fm = (side.get("flutter") or {}).get("fmethod")
    if fm is not None:
        if int(fm) not in deck.flutters:
            raise InputError(f"side file: flutter.fmethod = {fm}: the deck has no FLUTTER "
                             f"{fm} (it has {sorted(deck.flutters)})")
        deck.subcases = [dataclasses.replace(sc, fmethod=int(fm)) for sc in deck.subcases]


def prepare_deck(deck: Any, side: dict) -> dict[str, int]:
    """What the side file asks of the nominal deck, applied in memory (not to the file).

    - SDAMP from the case control (:func:`_case_control_sdamp`);
    - ``"flutter": {"fmethod": SID}``: every flutter subcase analyses FLUTTER ``SID``
      (a card of the deck the case control does not select, as FLUTTER 502 of
      ``bah_plane.bdf``);
    - ``"split_shared_cards": true``: every element of a shell, shear, bar, rod or
      laminate panel gets its own property and material cards (a laminate every ply its
      own MAT8; :func:`~flutterrisk.uncertainty.variants.split_shared_cards`).

    Parameters
    ----------
    deck : NastranDeck
        The parsed nominal deck, changed in place.
    side : dict
        The side file's content.

    Returns
    -------
    dict
        The cards the split added, ``{"properties": n, "materials": n}`` (empty
        without it).
    """
    from flutterrisk.uncertainty.variants import split_shared_cards

    _case_control_sdamp(deck)
    apply_flutter_choice(deck, side)
    if not side.get("split_shared_cards"):
        return {}
    els = [int(e) for p in side["panels"].values()
           if p.get("kind") in ("shell", "shear", "bar", "rod", "laminate")
           for e in p["elements"]]
    return split_shared_cards(deck, els)


def damage_zone_elements(side: dict, deck_path: Path, side_path: Path
                         ) -> tuple[list[int], list[float]]:
    """Elements and widths along x of the side file's damage zones, all zones together.

    ``damage_zones`` or the old ``damage_zone`` (:func:`~flutterrisk.virtual_tests.zones.
    read_damage_zones`); a zone without ``width`` gets its widths from the mesh
    (:func:`~flutterrisk.virtual_tests.zones.zone_widths`); an element in several zones
    counts once.

    Parameters
    ----------
    side : dict
        The side file's content.
    deck_path : Path
        The deck (read only when a zone has no widths).
    side_path : Path
        The side file (for the error message).

    Returns
    -------
    elements : list of int
        The element IDs, zone by zone, in the zones' order.
    widths : list of float
        Their widths along x [deck length].

    Raises
    ------
    InputError
        The side file lists no damage zone.
    """
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.virtual_tests.zones import read_damage_zones, zone_widths

    zones = read_damage_zones(side)
    if not zones:
        raise InputError(f"{str(side_path)!r} lists no damage zone")
    deck = None
    out: dict[int, float] = {}
    for z in zones.values():
        if "width" in z:
            w = [float(x) for x in z["width"]]
        else:
            deck = deck or read_deck(deck_path)
            w = zone_widths(deck, z["elements"])
        for e, x in zip(z["elements"], w, strict=True):
            out.setdefault(int(e), x)
    return list(out), list(out.values())


@dataclass
class _Chain:
    """Per-process state: nominal deck, FE model and aero analysis."""

    deck: Any
    analysis: Any
    fe: Any
    rudder_dofs: np.ndarray
    mass_g: Any
    centroids: dict[int, np.ndarray]


#: Per-process chains, keyed by deck (path, SHA-256) and the BLAS threads they were
#: built on (the nominal modes seed every variant's Lanczos shift)
_CHAINS: dict[tuple[str, str, int | None], _Chain] = {}

#: Per-process random-field and damage models, keyed by side file (path, SHA-256),
#: field settings, damage option and the BLAS threads they were built on. A worker
#: unpickles a fresh evaluator with every task; rebuilding the Karhunen-Loeve bases each
#: time cost 0.12 s a run (a third of a run's 0.37 s), which is what held 2 workers to
#: 1.4x one worker.
_MODELS: dict[tuple[str, str, str, str, int | None],
              tuple[dict, RandomFieldModel, DamageModel | ZonedDamageModel | None]] = {}


def _case_control_sdamp(deck: Any) -> None:
    """Take SDAMP from the case-control options when the reader left it unset.

    pyNastran files ``SDAMP = n`` under the key ``SDAMPING``; without it the modes
    carry no structural damping, and modes the aerodynamics do not touch (in-plane
    modes of a fin) sit at g = 0 exactly, where round-off makes spurious crossings.
    """
    subs = []
    for sc in deck.subcases:
        sd = sc.options.get("SDAMPING", sc.options.get("SDAMP"))
        if getattr(sc, "sdamp", None) is None and sd is not None:
            sc = dataclasses.replace(sc, sdamp=int(sd))
        subs.append(sc)
    deck.subcases = subs


def _build_chain(deck_path: Path, sha: str, side: dict, threads: int | None) -> _Chain:
    key = (str(deck_path), sha, threads)
    if key in _CHAINS:
        return _CHAINS[key]
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.problems.deck import DeckAnalysis

    deck = read_deck(deck_path)
    prepare_deck(deck, side)
    an = DeckAnalysis(deck)
    fe = an.fe
    _, mg = fe.assemble_g()
    rg = [int(g) for g in side.get("rudder_grids", []) if int(g) in deck.grids]
    dofs = np.array([fe.dof_index(g, c) for g in rg for c in (1, 2, 3)], dtype=np.int64)
    cents: dict[int, np.ndarray] = {}
    for p in side["panels"].values():
        for e, c in zip(p["elements"], p.get("centroids", [])):
            cents[int(e)] = np.asarray(c, dtype=float)
    fe.modes()  # nominal modes: leaves the Lanczos shift (_sigma_hint) to every variant copy
    chain = _Chain(deck, an, fe, dofs, mg, cents)
    _CHAINS[key] = chain
    return chain


class TailEvaluator:
    """Evaluation of run ``i`` of a virtual-test experiment on a deck.

    Parameters
    ----------
    model : path
        NASTRAN deck.
    side_file : path, optional
        Its panel side file (default ``<stem>_panels.json`` next to the deck; elsewhere
        for a side file drafted by ``flutterrisk init``).
    damage : str
        ``none``, ``random`` or ``size=...`` (:func:`parse_damage_option`).
    seed : int
        Experiment seed.
    n_freq : int
        Natural frequencies kept per run.
    method, energy, n_kl_features, distribution :
        Random-field settings (:class:`RandomFieldModel`).
    flutter_method : str, optional
        Override the deck's FLUTTER method (``"pk"``, ``"ss"``...).
    retry_refine : int
        When the p-k solution reports a tracking warning, solve again on a speed
        table this many times finer (1: never); the retry is noted in the warnings.
    blas_threads : int or None
        BLAS threads for everything a run computes: the random-field bases and the
        nominal chain (built once per process), the variant's sampling and its
        evaluation (None: leave the library's setting).
        Default 1: each variant's matrices are small (a few thousand DOFs, ~10 modes)
        and threads only add overhead and contention; parallelise over variants
        (runner workers) instead. On the tail model, 2 OpenBLAS threads cost 0.54 s
        CPU per variant against 0.38 s with one (benchmarks/bench_sample.py).
        A fixed count also makes a run's numbers the same in every process: the
        Karhunen-Loeve ``eigh`` differs in the last bits between 1 and 2 OpenBLAS
        threads, and a Dask worker starts with ``OPENBLAS_NUM_THREADS=1`` (the nanny's
        default) where this process may have 2; built on 2 threads, the in-process run
        0 of the frozen coarse tail2 deck (seed 3) differed from the worker's by 7.7e-11
        relative in flutter speed. With None that sameness is not promised.
    """

    def __init__(self, model: str | Path, damage: str = "none", seed: int = 0, n_freq: int = 8,
                 method: str = "kl", energy: float = 0.95, n_kl_features: int = 2,
                 distribution: str = "lognormal", flutter_method: str | None = None,
                 retry_refine: int = 4, blas_threads: int | None = 1,
                 side_file: str | Path | None = None) -> None:
        self.deck_path = Path(model).resolve()
        if not self.deck_path.is_file():
            raise InputError(f"--model {str(model)!r}: deck not found")
        self.side_path = (side_file_for(self.deck_path) if side_file is None
                          else Path(side_file).resolve())
        if not self.side_path.is_file():
            raise InputError(
                f"panel side file {str(self.side_path)!r} not found: the sampler needs the "
                "list of panels and damage-zone elements (draft one with `flutterrisk init "
                f"{self.deck_path.name}`)"
            )
        if int(n_freq) != n_freq or n_freq < 1:
            raise InputError(f"n_freq must be an integer >= 1, got {n_freq!r}")
        self.seed = int(seed)
        self.n_freq = int(n_freq)
        self.damage_option = str(damage)
        self.field_options = {"method": method, "energy": float(energy),
                              "n_kl_features": int(n_kl_features), "distribution": distribution}
        self.flutter_method = flutter_method
        if int(retry_refine) != retry_refine or retry_refine < 1:
            raise InputError(f"retry_refine must be an integer >= 1, got {retry_refine!r}")
        self.retry_refine = int(retry_refine)
        if blas_threads is not None and (int(blas_threads) != blas_threads or blas_threads < 1):
            raise InputError(f"blas_threads must be None or an integer >= 1, got "
                             f"{blas_threads!r}")
        self.blas_threads = None if blas_threads is None else int(blas_threads)
        self.deck_sha = file_sha256(self.deck_path)
        self.side_sha = file_sha256(self.side_path)
        self._side: dict | None = None
        self._field: RandomFieldModel | None = None
        self._damage: DamageModel | ZonedDamageModel | None = None
        self._init_models()

    # ---------------------------------------------------------------- set-up
    def _init_models(self) -> None:
        threads = getattr(self, "blas_threads", 1)
        key = (str(self.side_path), self.side_sha,
               json.dumps(self.field_options, sort_keys=True), self.damage_option, threads)
        if key not in _MODELS:
            with _blas_limit(threads):
                _MODELS[key] = self._build_models()
        self._side, self._field, self._damage = _MODELS[key]
        if isinstance(self._damage, ZonedDamageModel):
            self.feature_names = [*self._field.feature_names, *self._damage.feature_names()]
        else:
            self.feature_names = feature_names(self._field.feature_names,
                                               self._damage is not None)

    def _build_models(self) -> tuple[dict, RandomFieldModel,
                                     DamageModel | ZonedDamageModel | None]:
        """Side file, random-field model (its Karhunen-Loeve bases) and damage model."""
        panels, side = load_panels(self.side_path)
        unit = float(side.get("units", {}).get("length_unit_m", 1.0))
        specs, per_panel = specs_from_side(side, unit)
        field = RandomFieldModel(panels, specs=specs, panel_specs=per_panel, length_unit_m=unit,
                                 **self.field_options)  # type: ignore[arg-type]
        opts = parse_damage_option(self.damage_option, unit)
        damage: DamageModel | ZonedDamageModel | None = None
        if opts is None:
            return side, field, damage
        if opts.pop("zoned", False):
            zones = self._zones(side)
            want = opts.pop("zones")
            names = list(zones) if want == "all" else list(want)
            unknown = [n for n in names if n not in zones]
            if unknown:
                raise InputError(f"--damage: unknown damage zone(s) {unknown}; the side file "
                                 f"has {list(zones)}")
            return side, field, ZonedDamageModel(tuple(zones[n] for n in names), **opts)
        # one damage placed as before: the old single zone, else the zones' fin_box_skins
        # (tail-gen 2's own sweep), else all the zones together (a deck drafted by init)
        dz = side.get("damage_zone")
        if dz and "width" in dz:
            els, wid = list(dz["elements"]), list(dz["width"])
        elif side.get("damage_zones") and LEGACY_ZONE in side["damage_zones"]:
            zones = self._zones(side)
            els, wid = list(zones[LEGACY_ZONE].elements), list(zones[LEGACY_ZONE].widths)
        else:
            els, wid = damage_zone_elements(side, self.deck_path, self.side_path)
        zone = opts.pop("zone", None)
        if zone is not None:  # the lowest fraction ``zone`` of the zone's height
            cz = {int(e): float(c[2]) for p in side["panels"].values()
                  for e, c in zip(p["elements"], p.get("centroids", []))}
            z = np.array([cz[int(e)] for e in els])
            keep = z <= z.min() + zone * (z.max() - z.min()) + 1e-9
            els = [e for e, k in zip(els, keep) if k]
            wid = [w for w, k in zip(wid, keep) if k]
        damage = DamageModel(tuple(els), tuple(wid), **opts)
        return side, field, damage

    def _zones(self, side: dict) -> dict[str, Any]:
        """The side file's damage zones, geometry from the deck (the per-process chain)."""
        chain = _build_chain(self.deck_path, self.deck_sha, side,
                             getattr(self, "blas_threads", 1))
        return read_damage_zones(side, chain.deck)

    @property
    def damage_model(self) -> DamageModel | ZonedDamageModel | None:
        """The damage model of the experiment (None: undamaged)."""
        if self._field is None:
            self._init_models()
        return self._damage

    def __getstate__(self) -> dict:
        st = dict(self.__dict__)
        st["_field"] = st["_damage"] = st["_side"] = None  # rebuilt in the worker
        return st

    def __setstate__(self, st: dict) -> None:
        self.__dict__.update(st)

    @property
    def field_model(self) -> RandomFieldModel:
        """The random-field model (rebuilt lazily in workers)."""
        if self._field is None:
            self._init_models()
        assert self._field is not None
        return self._field

    @property
    def side(self) -> dict:
        """Content of the side file."""
        if self._side is None:
            self._init_models()
        assert self._side is not None
        return self._side

    @property
    def v_dive(self) -> float:
        """Design dive speed stated by the model's side file (NaN if absent)."""
        return float(self.side.get("v_dive", float("nan")))

    def identity(self) -> dict[str, Any]:
        """Store attributes that identify the experiment."""
        return {
            "deck_sha256": self.deck_sha,
            "deck": self.deck_path.name,
            "model_generator_version": str(self.side.get("generator_version", "unknown")),
            "panels_sha256": self.side_sha,
            "field_settings": json.dumps(self.field_options, sort_keys=True),
            "flutter_method": self.flutter_method or "deck",
            "retry_refine": self.retry_refine,
            "v_dive": self.v_dive,
            "speed_kind": str(self.side.get("speed_kind", "TAS")),
            "matched_mach": (float("nan") if self.matched_settings() is None
                             else self.matched_settings()["mach"]),  # type: ignore[index]
            # top of the analysed speed range: a mechanism with no crossing below it is
            # "not found" (NaN), a censored "V > v_max" for the surrogates
            "v_max": (self._table_top() if self.matched_settings() is None
                      else self.matched_settings()["v_max_eas"]),  # type: ignore[index]
        }

    def _table_top(self) -> float:
        """Top of the speed tables the runs are solved over when not matched: the lowest
        of the flutter subcases' largest FLFACT |velocity| (p-k methods; a run without a
        crossing in any subcase flutters above each table's top, so above the lowest);
        NaN for a K-method card (its FLFACT lists reduced frequencies) or no subcase."""
        ch = self.chain()
        try:
            subs = ch.analysis._flutter_subcases(None)
        except Exception:  # no flutter subcase
            return float("nan")
        tops = []
        for sc in subs:
            fl = ch.deck.flutters.get(sc.fmethod)
            if fl is None or not fl.method.upper().startswith("PK"):
                return float("nan")
            tops.append(float(np.abs(ch.analysis._flfact(fl.rfreq_vel, "rfreq/velocity",
                                                         fl.sid)).max()))
        return min(tops) if tops else float("nan")

    def matched_settings(self) -> dict[str, Any] | None:
        """Matched-point settings of a PKNL deck on one Mach number, or of a deck whose
        side file asks for the matched point (``"matched": true``; the FLUTTER card's one
        Mach, its densities and speeds crossed), else None.

        ``mach``, ``v_min_eas``/``v_max_eas`` (the EAS range of the deck's PKNL list:
        density ratio x TAS^2), ``sigma_start`` (the density ratio at 1.5 V_D, or the
        middle of the list) and the subcase.
        """
        if hasattr(self, "_matched"):
            return self._matched  # type: ignore[has-type, no-any-return]
        ch = self.chain()
        out: dict[str, Any] | None = None
        try:
            sc = ch.analysis._flutter_subcases(None)
        except Exception:  # no flutter subcase: not a matched deck
            sc = []
        asked = bool(self.side.get("matched"))  # a matched point asked for (flutterrisk init)
        if len(sc) == 1:
            fl = ch.deck.flutters.get(sc[0].fmethod)
            if fl is not None and (asked or fl.method.upper().startswith("PKNL")):
                dens = ch.analysis._flfact(fl.density, "density", fl.sid) * ch.analysis.rho_ref
                machs = ch.analysis._flfact(fl.mach, "mach", fl.sid)
                vels = np.abs(ch.analysis._flfact(fl.rfreq_vel, "rfreq/velocity", fl.sid))
                if machs.size and np.allclose(machs, machs[0]) and (
                        dens.size == vels.size or asked):
                    # a PKNL list pairs density and speed; a PK table crosses them
                    eas = (vels * np.sqrt(dens / RHO0) if dens.size == vels.size
                           else np.outer(vels, np.sqrt(dens / RHO0)).ravel())
                    m = float(machs[0])
                    vd = self.v_dive
                    v0 = 1.5 * vd if np.isfinite(vd) and eas.min() < 1.5 * vd < eas.max() \
                        else 0.5 * (eas.min() + eas.max())
                    out = {"mach": m, "v_min_eas": float(eas.min()),
                           "v_max_eas": float(eas.max()),
                           "sigma_start": sigma_at_eas(float(v0), m), "subcase": sc[0].id}
        self._matched: dict[str, Any] | None = out
        return out

    def _matched_flutter(self, ch: _Chain, fe: Any, modes: Any) -> dict[str, Any] | None:
        """Matched-point flutter (EAS) of every mechanism class; None: not a matched deck.

        See :mod:`flutterrisk.virtual_tests.matched`. Returns the RunResult fields.
        """
        ms = self.matched_settings()
        if ms is None:
            return None
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            mp = self.matched_problem(ch, modes)
            prob, used, classes, classify = (mp["problem"], mp["used"], mp["classes"],
                                             mp["classify"])
            res = matched_search(prob, ms["mach"], classify, classes,
                                 ms["v_min_eas"], ms["v_max_eas"],
                                 sigma_start=ms["sigma_start"])
        msgs = [f"{w.category.__name__}: {w.message}" for w in caught] + res.warnings
        if res.status.startswith("failed"):
            if self.side.get("matched"):  # a PK deck's table would give TAS, not EAS
                return {"status": "failed", "reason": f"matched search {res.status}",
                        "warnings": list(dict.fromkeys(msgs))}
            return None  # the reference path (the deck's PKNL by solve_pk) takes over
        out: dict[str, Any] = {
            "warnings": list(dict.fromkeys(msgs)),
            "class_flutter_speed": {c: (x.eas if x else float("nan"))
                                    for c, x in res.by_class.items()},
            "class_flutter_frequency": {c: (x.frequency if x else float("nan"))
                                        for c, x in res.by_class.items()},
        }
        c = res.critical
        if c is None:
            out["status"] = "no_flutter"
            return out
        out.update(flutter_speed=c.eas, flutter_frequency=c.frequency, mechanism=c.mechanism,
                   mechanism_class=c.cls, critical_mode=c.mode,
                   participation=_per_mode(c.participation, used, self.n_freq),
                   soft=c.soft, peak_damping=c.peak_damping)
        return out

    def matched_problem(self, ch: _Chain, modes: Any) -> dict[str, Any]:
        """The fixed-density modal flutter problem of a variant's modes at the matched
        Mach number (sea-level density, EAS speed range) and its mechanism classifier.

        Returns ``problem`` (FlutterProblem), ``modes`` (the selected modes), ``used``
        (their indices in ``modes``), ``classes`` and ``classify``; a matched-point deck
        only (``matched_settings()`` not None).
        """
        from flutterrisk.flutter.problem import FlutterProblem

        ms = self.matched_settings()
        assert ms is not None
        an = ch.analysis
        dm = an._select_modes(modes)
        model = an.modal_model(dm, ms["subcase"])
        prob = FlutterProblem(model, an.qhh(ms["mach"], dm), RHO0,
                              np.array([ms["v_min_eas"], ms["v_max_eas"]]))
        used = _selected_mode_indices_hz(dm.frequencies_hz, modes)
        fr = rudder_energy_fractions(modes.shapes[:, used], ch.mass_g, ch.rudder_dofs) \
            if ch.rudder_dofs.size else np.zeros(used.size)
        classes, classify = self._classifier(fr)
        return {"problem": prob, "modes": dm, "used": used, "classes": classes,
                "classify": classify}

    def _classifies(self, ch: _Chain) -> bool:
        """Whether runs get a mechanism class: the rudder-energy rule needs rudder grids,
        the other rules (:func:`mechanism_classifier`) need none."""
        spec = self.side.get("mechanism_classes") or {}
        return bool(ch.rudder_dofs.size) or spec.get("rule", "rudder_energy") != "rudder_energy"

    def _classifier(self, rudder_fraction: np.ndarray
                    ) -> tuple[tuple[str, ...], Callable[[Any], str]]:
        """Mechanism classes and rule of this deck (its side file's ``mechanism_classes``)."""
        return mechanism_classifier(self.side.get("mechanism_classes"), rudder_fraction)

    def blas_limited(self) -> contextlib.AbstractContextManager[None]:
        """Context in which BLAS runs on ``blas_threads`` threads, as in a run (for
        computations beside the runs that must give a run's numbers, e.g. gradients)."""
        return _blas_limit(getattr(self, "blas_threads", 1))

    def chain(self) -> _Chain:
        """The per-process chain (built on first use, on ``blas_threads`` threads)."""
        threads = getattr(self, "blas_threads", 1)
        key = (str(self.deck_path), self.deck_sha, threads)
        if key in _CHAINS:
            return _CHAINS[key]
        with _blas_limit(threads):
            return _build_chain(self.deck_path, self.deck_sha, self.side, threads)

    # ---------------------------------------------------------------- runs
    def variant(self, index: int) -> tuple[np.ndarray, StructuralVariant]:
        """Features and structural variant of run ``index``."""
        rng = run_rng(self.seed, index)
        fm = self.field_model
        fs = fm.sample(rng)
        if isinstance(self._damage, ZonedDamageModel):
            dmgs = self._damage.sample(rng)
            cents = {e: c for z in self._damage.zones
                     for e, c in zip(z.elements, z.centroids)}
            feats = np.concatenate([fs.features, self._damage.features(dmgs, cents)])
            return feats, build_variant(self.chain().deck, fs, fm, dmgs)
        dmg = self._damage.sample(rng) if self._damage is not None else None
        feats = fs.features
        if self._damage is not None:
            c = self.chain().centroids.get(dmg.element) if dmg is not None else None
            feats = np.concatenate([feats, list(damage_features(dmg, c).values())])
        return feats, build_variant(self.chain().deck, fs, fm, dmg)

    def __call__(self, index: int) -> RunResult:
        """Evaluate run ``index`` (sampled and solved on ``blas_threads`` threads)."""
        t0 = time.perf_counter()
        with _blas_limit(getattr(self, "blas_threads", 1)):
            feats, var = self.variant(index)
            return self.evaluate_variant(index, feats, var, t0)

    def evaluate_features(self, features: np.ndarray, rng: np.random.Generator | None = None
                          ) -> RunResult:
        """Flutter of the field rebuilt from (named) features; no damage (FOSM, surrogates)."""
        t0 = time.perf_counter()
        with _blas_limit(getattr(self, "blas_threads", 1)):
            fm = self.field_model
            fs = fm.field_from_features(features, rng)
            var = build_variant(self.chain().deck, fs, fm)
            feats = fs.features
            if isinstance(self._damage, ZonedDamageModel):
                feats = np.concatenate([feats, self._damage.features((), {})])
            elif self._damage is not None:
                feats = np.concatenate([feats, list(damage_features(None).values())])
            return self.evaluate_variant(-1, feats, var, t0)

    def _retry_finer(self, ch: _Chain, fe: Any, modes: Any, sols: list[Any]
                     ) -> tuple[list[Any], list[str]]:
        """Re-solve p-k on a speed table ``retry_refine`` times finer (tracking failed).

        Mode tracking by MAC can jump branches when two roots approach between two
        table speeds; the flutter crossing of the lost branch then goes missing and a
        later crossing is reported. A finer table is the remedy NASTRAN users apply.
        """
        if (self.flutter_method or "pk").lower() not in ("pk", "pks") \
                or self.matched_settings() is not None:  # PKNL: no speed table to refine
            return sols, []
        from flutterrisk.flutter import solve_pk

        an = ch.analysis
        dm = an._select_modes(modes)
        out = []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for prob in an.flutter_problems(modes=dm):
                fine = dataclasses.replace(prob, velocities=_refined(prob.velocities,
                                                                     self.retry_refine))
                out.append(solve_pk(fine, extrapolate=True))
        msgs = [f"re-solved on a {self.retry_refine}x finer speed table after a tracking "
                "warning"]
        for w in caught:
            m = f"{w.category.__name__} (finer table): {w.message}"
            if m not in msgs:
                msgs.append(m)
        for s in out:
            msgs += [f"finer table: {m}" for m in s.warnings]
        return out, msgs

    def n_modes_needed(self) -> int | None:
        """Modes to request from the eigensolver: what the flutter and the store use.

        ``max(PARAM LMODES, n_freq)`` when the deck selects its flutter modes by
        ``LMODES`` alone (no ``LFREQ``/``HFREQ`` range); ``None`` (the deck's EIGRL)
        otherwise. LMODES is capped by the ND of the subcase's EIGR/EIGRL, as in
        NASTRAN, which computes ND modes only (``bah_plane.bdf``: LMODES 10, EIGR ND 8;
        the 2 extra modes moved the nominal crossing by 2.9e-4 relative).
        """
        deck = self.chain().deck
        lm = deck.param("LMODES")
        if lm is None or int(lm) <= 0 or deck.param("LFREQ") is not None \
                or deck.param("HFREQ") is not None:
            return None
        lm = int(lm)
        subs = [sc for sc in deck.subcases if sc.fmethod is not None] or deck.subcases
        meth = deck.methods.get(subs[0].method) if subs and subs[0].method else None
        nd = getattr(meth, "nd", None)
        if nd is not None and 0 < int(nd) < lm:
            lm = int(nd)
        return max(lm, self.n_freq)

    def variant_fe(self, var: StructuralVariant) -> Any:
        """The nominal FE model with the variant's replacement cards (nothing solved)."""
        return self.chain().fe.with_properties(var.properties, var.materials, var.conm2)

    def variant_modes(self, var: StructuralVariant) -> tuple[Any, Any]:
        """The variant's FE model and its normal modes (only the modes the run uses)."""
        fe = self.variant_fe(var)
        if not hasattr(self, "_n_modes"):
            self._n_modes = self.n_modes_needed()
        return fe, fe.modes(n_modes=self._n_modes)

    def _batch_flutter(self, ch: _Chain, fe: Any, modes: Any) -> dict[str, Any] | None:
        """Critical point by the numba p-k batch kernel (one variant); None: use solve_pk.

        Same problems as :meth:`DeckAnalysis.flutter_for_fe` (modes selected by
        LMODES/LFREQ/HFREQ, SDAMP damping, every FLFACT density and Mach, the deck's
        speed table, extrapolation in k allowed); the kernel refines the crossing to
        ``speed_tol = 1e-3``. Falls back (None) for non-p-k methods and any
        ``"failed: ..."`` status (tracking, convergence, refinement); the warnings
        raised meanwhile (aero resolution...) are returned for the run's record.
        """
        if (self.flutter_method or "pk").lower() not in ("pk", "pks"):
            return None
        sc = ch.analysis._flutter_subcases(None)
        if len(sc) != 1:
            return None
        fl = ch.deck.flutters.get(sc[0].fmethod)
        if fl is None or fl.method.upper() not in ("PK", "PKS"):
            return None
        from flutterrisk.flutter.batch import solve_batch

        an = ch.analysis
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            dm = an._select_modes(modes)
            best: dict[str, Any] | None = None
            div = float("inf")
            for prob in an.flutter_problems(modes=dm):
                mdl = prob.model
                c = None if mdl.damping is None else mdl.damping[None]
                b = solve_batch(prob, mdl.mass[None], mdl.stiffness[None], c, method="pk",
                                speed_tol=1e-3, extrapolate=True)
                if b.status[0].startswith("failed"):
                    return None
                div = min(div, float(b.divergence_speed[0]))
                v = float(b.flutter_speed[0])
                if np.isfinite(v) and (best is None or v < best["speed"]):
                    best = {"speed": v, "frequency": float(b.frequency_hz[0]), "problem": prob,
                            "mode": int(b.mode[0]), "mechanism": b.mechanism[0],
                            "participation": np.asarray(b.participation[0], float),
                            "soft": bool(b.soft[0]), "peak_damping": float(b.peak_damping[0])}
        msgs = [f"{w.category.__name__}: {w.message}" for w in caught]
        used = _selected_mode_indices_hz(dm.frequencies_hz, modes)
        return {"critical": best, "divergence": div, "used": used,
                "warnings": list(dict.fromkeys(msgs))}

    def evaluate_variant(self, index: int, features: np.ndarray, var: StructuralVariant,
                         t0: float | None = None) -> RunResult:
        """Modes and flutter of one variant (batch p-k kernel, solve_pk as fallback).

        BLAS runs on ``blas_threads`` threads meanwhile (see the class parameters).
        """
        with _blas_limit(getattr(self, "blas_threads", 1)):
            return self._evaluate_variant(index, features, var, t0)

    def _evaluate_variant(self, index: int, features: np.ndarray, var: StructuralVariant,
                          t0: float | None = None) -> RunResult:
        t0 = time.perf_counter() if t0 is None else t0
        ch = self.chain()
        msgs: list[str] = []
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fe, modes = self.variant_modes(var)
        for w in caught:
            m = f"{w.category.__name__}: {w.message}"
            if m not in msgs:
                msgs.append(m)
        freqs = np.asarray(modes.frequencies_hz[: self.n_freq], dtype=float)
        matched = self._matched_flutter(ch, fe, modes)
        if matched is not None:
            msgs += [m for m in matched.pop("warnings") if m not in msgs]
            out = RunResult(index, np.asarray(features, float), natural_frequencies=freqs,
                            warnings=tuple(msgs), **matched)
            out.elapsed = time.perf_counter() - t0
            return out
        fast = self._batch_flutter(ch, fe, modes)
        if fast is not None:
            msgs += [m for m in fast["warnings"] if m not in msgs]
            div = fast["divergence"]
            out = RunResult(index, np.asarray(features, float), natural_frequencies=freqs,
                            warnings=tuple(msgs),
                            divergence_speed=div if np.isfinite(div) else float("nan"))
            crit = fast["critical"]
            if crit is not None:
                fast["problem"] = crit.pop("problem")
            if crit is None:
                out.status = "no_flutter"
            else:
                out.flutter_speed = crit["speed"]
                out.flutter_frequency = crit["frequency"]
                out.soft = crit["soft"]
                out.peak_damping = crit["peak_damping"]
                out.mechanism = crit["mechanism"]
                out.critical_mode = crit["mode"]
                part = crit["participation"]
                out.participation = _per_mode(part, fast["used"], self.n_freq)
                if part.size and self._classifies(ch):
                    fr = rudder_energy_fractions(modes.shapes[:, fast["used"]], ch.mass_g,
                                                 ch.rudder_dofs)
                    classes, classify = self._classifier(fr)
                    out.mechanism_class = classify(part)
                    prob = fast["problem"]
                    by = lowest_by_class(prob, classify, classes)
                    out.class_flutter_speed = {c: (x.tas if x else float("nan"))
                                               for c, x in by.items()}
                    out.class_flutter_frequency = {c: (x.frequency if x else float("nan"))
                                                   for c, x in by.items()}
            out.elapsed = time.perf_counter() - t0
            return out
        return self._evaluate_reference(index, features, ch, fe, modes, freqs, msgs, t0)

    def evaluate_variant_reference(self, index: int, features: np.ndarray,
                                   var: StructuralVariant) -> RunResult:
        """The single-problem path: ``flutter_for_fe`` -> ``solve_pk`` (NumPy roots).

        The reference the batch path of :meth:`evaluate_variant` is tested against,
        and its fallback; on ``blas_threads`` threads as the run.
        """
        t0 = time.perf_counter()
        with _blas_limit(getattr(self, "blas_threads", 1)):
            ch = self.chain()
            fe = self.variant_fe(var)
            modes = fe.modes()  # the deck's EIGRL, as before the batch path
            freqs = np.asarray(modes.frequencies_hz[: self.n_freq], dtype=float)
            return self._evaluate_reference(index, features, ch, fe, modes, freqs, [], t0)

    def _evaluate_reference(self, index: int, features: np.ndarray, ch: _Chain, fe: Any,
                            modes: Any, freqs: np.ndarray, msgs: list[str], t0: float
                            ) -> RunResult:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = ch.analysis.flutter_for_fe(modes, method=self.flutter_method)
        for w in caught:
            m = f"{w.category.__name__}: {w.message}"
            if m not in msgs:
                msgs.append(m)
        sc = res.subcases[0]
        sols = sc.solutions
        for s in sols:
            msgs += [m for m in s.warnings if m not in msgs]
        if self.retry_refine > 1 and any("TrackingWarning" in m or "tracking" in m.lower()
                                         for m in msgs):
            sols, extra = self._retry_finer(ch, fe, modes, sols)
            msgs += extra
        crit = [s.critical for s in sols if s.critical is not None]
        div = [p.velocity for s in sols for p in s.divergence_points]
        out = RunResult(index, np.asarray(features, float), natural_frequencies=freqs,
                        warnings=tuple(msgs),
                        divergence_speed=min(div) if div else float("nan"))
        ms = self.matched_settings()
        if ms is not None:  # PKNL matched list: speeds are TAS, report EAS below V_max

            def _eas(q: Any) -> float:
                return float(q.velocity * np.sqrt(q.density / RHO0))

            crit = [q for q in crit if _eas(q) <= ms["v_max_eas"] * (1 + 1e-9)]
        else:

            def _eas(q: Any) -> float:
                return float(q.velocity)

        if not crit:
            out.status = "no_flutter"
        else:
            p = min(crit, key=_eas)
            out.flutter_speed = _eas(p)
            out.flutter_frequency = float(p.frequency_hz)
            out.soft = bool(p.soft)
            out.peak_damping = float(p.peak_damping)
            out.mechanism = p.mechanism
            out.critical_mode = int(p.mode)
            n = len(p.participation)
            out.participation = _per_mode(np.asarray(p.participation, float),
                                          _selected_mode_indices(sc, modes, n), self.n_freq)
            if n and self._classifies(ch):
                sel = _selected_mode_indices(sc, modes, n)
                fr = rudder_energy_fractions(modes.shapes[:, sel], ch.mass_g, ch.rudder_dofs)
                out.mechanism_class = self._classifier(fr)[1](p.participation)
        out.elapsed = time.perf_counter() - t0
        return out


_CONTROLLER: list[Any] = []


@contextlib.contextmanager
def _blas_limit(threads: int | None) -> Iterator[None]:
    """Limit the BLAS/OpenMP thread pools to ``threads`` (no-op for None or without
    threadpoolctl); the controller is built once per process (~0.1 s)."""
    if threads is None:
        yield
        return
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # optional: scikit-learn's dependency
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    ctl = _CONTROLLER[0]
    if ctl is None:
        yield
        return
    with ctl.limit(limits=int(threads)):
        yield


def _refined(v: np.ndarray, factor: int) -> np.ndarray:
    """Speed table with ``factor`` times as many intervals (same end points)."""
    t = np.linspace(0.0, v.size - 1.0, (v.size - 1) * factor + 1)
    return np.interp(t, np.arange(v.size), v)


def _selected_mode_indices(sc: Any, modes: Any, n: int) -> np.ndarray:
    """Indices (into the FE modes) of the ``n`` modes the flutter solution used."""
    used = np.asarray(getattr(sc, "modes_hz", []), dtype=float)
    f = np.asarray(modes.frequencies_hz, dtype=float)
    if used.size >= n:
        return np.array([int(np.argmin(np.abs(f - u))) for u in used[:n]])
    return np.arange(n)


def _selected_mode_indices_hz(used_hz: np.ndarray, modes: Any) -> np.ndarray:
    """Indices (into the FE modes) of the modes with the frequencies ``used_hz``."""
    f = np.asarray(modes.frequencies_hz, dtype=float)
    return np.array([int(np.argmin(np.abs(f - u))) for u in np.asarray(used_hz, float)],
                    dtype=np.int64)


def _per_mode(part: np.ndarray, used: np.ndarray, n: int) -> np.ndarray:
    """Participation over the flutter modes -> over the first ``n`` natural modes."""
    out = np.zeros(n)
    p = np.asarray(part, dtype=float).reshape(-1)
    for k, i in enumerate(np.asarray(used, dtype=np.int64)[: p.size]):
        if 0 <= i < n:
            out[i] += p[k]
    return out
