"""NASTRAN SOL 145 deck in, flutter summary out: FE modes, doublet lattice, splines.

:class:`DeckAnalysis` reads a deck once (:func:`flutterrisk.io.nastran.read_deck`),
builds the FE model and its modes (:mod:`flutterrisk.structures.fe`), the
doublet-lattice box mesh, the splines ``G_kg`` and caches the AICs per
``(M, k)`` (:class:`~flutterrisk.aero.aic_cache.AICCache`), then solves every
flutter subcase (``FMETHOD`` -> FLUTTER/FLFACT, MKAERO1/2 k lists).

FLUTTER methods
---------------
Names, aliases and the table each method needs come from the one registry
:mod:`flutterrisk.flutter.methods`; this module builds the problems (modes, ``Q_hh``,
flight conditions) and the solvers of :mod:`flutterrisk.flutter` solve them.

- ``PK`` / ``PKS``: loops over every density ratio x Mach number x velocity of
  the FLFACT lists (NASTRAN's looping), one :class:`FlutterSolution` per
  (density, Mach);
- ``PKNL`` / ``PKNLS``: matched (density, Mach, velocity) triples, no looping
  (:func:`flutterrisk.flutter.pknl.solve_pknl`: one p-k solution per triple, the
  damping crossings searched along the list as NASTRAN prints it);
- ``K`` / ``KE``: the third FLFACT lists reduced frequencies; ``Q_hh`` is computed
  by the DLM at those k and solved by
  :func:`flutterrisk.flutter.kmethod.solve_k_listed` (K: eigenvector-MAC tracking;
  KE: frequency tracking, no eigenvectors), crossings interpolated linearly between
  listed k as NASTRAN prints them (``refine=True`` refines them);
- our state-space method (``method="ss"``) on the PK velocity range.

A ``method`` override of another table kind gets a converted table or a clear
refusal (:meth:`DeckAnalysis.flutter`).

Negative FLFACT velocities (NASTRAN: "print the eigenvectors") are used by
their magnitude. Densities are FLFACT ratios times AERO RHOREF; speeds are in
the deck's units. Modal damping: case-control SDAMP -> TABDMP1 (``g(f)``, CRIT,
Q), applied as viscous damping ``zeta = g / 2`` per mode (NASTRAN's PK with
KDAMP = 1). PARAM LMODES / LFREQ / HFREQ select the modes.

Residual vectors: MSC.Nastran (RESVEC, on by default in SOL 145) augments the
EIGR/EIGRL eigenvectors with static residual vectors before LMODES is applied; we
use eigenvectors only. bah_plane_qhh.f06 shows it: 8 eigenvectors (EIGR ND = 8)
"BEFORE AUGMENTATION OF RESIDUAL VECTORS", 12 after, of which LMODES = 10 enter
the flutter solution; here the 8 eigenvectors do (the elastic block 3..8 of the
QHH agrees, see tests/problems/test_deck_bah.py).
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from flutterrisk.aero.aic_cache import AICCache, default_cache
from flutterrisk.aero.dlm import KERNELS, Kernel
from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.panels import AeroMesh, aero_frame, mesh_from_deck
from flutterrisk.aero.qhh import gaf_table
from flutterrisk.aero.splines import SplineMatrix, assemble, specs_from_deck
from flutterrisk.errors import DeckError, InputError
from flutterrisk.flutter.conditions import reduced_frequency_range
from flutterrisk.flutter.kmethod import solve_k_listed
from flutterrisk.flutter.methods import FlutterMethod, TableKind, get_method, nastran_method
from flutterrisk.flutter.pknl import solve_pknl
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterPoint, FlutterSolution
from flutterrisk.modal import ModalModel

if TYPE_CHECKING:
    from flutterrisk.io.deck_cards import Flutter
    from flutterrisk.io.nastran import NastranDeck, Subcase
    from flutterrisk.structures.fe.model import FEModel
    from flutterrisk.structures.fe.modes import ModesResult

__all__ = [
    "MACH_INTERPOLATIONS",
    "DeckAnalysis",
    "DeckFlutterResult",
    "DeckFlutterSubcase",
    "deck_units",
    "flutter_deck",
]


#: ``Q_hh`` at a Mach number between MKAERO Machs: NASTRAN-like linear interpolation
#: between the two tables, or the DLM at the Mach itself
MACH_INTERPOLATIONS = ("nastran", "exact")
_TABLE_WORDS: dict[TableKind, str] = {
    "velocities": "velocities",
    "reduced-frequencies": "reduced frequencies",
    "matched": "matched (density, Mach, velocity) triples",
}

# the solvers take the user's keyword options (checked by the solver at run time)
_pknl: Callable[..., FlutterSolution] = solve_pknl
_k_listed: Callable[..., FlutterSolution] = solve_k_listed

# ----------------------------------------------------------------------------- results
@dataclass
class DeckFlutterSubcase:
    """Flutter results of one subcase.

    Attributes
    ----------
    id : int
        Subcase id.
    method : str
        Method used (upper case NASTRAN name, or ``"SS"``).
    machs, densities : list of float
        Flight conditions solved (one per solution).
    solutions : list of FlutterSolution
        One per (density, Mach) for PK/K/KE/SS; one for the whole list for PKNL.
    modes_hz : list of float
        In-vacuo frequencies of the modes used [Hz].
    """

    id: int
    method: str
    machs: list[float]
    densities: list[float]
    solutions: list[FlutterSolution]
    modes_hz: list[float]

    @property
    def flutter_points(self) -> list[FlutterPoint]:
        """All flutter crossings of the subcase, by increasing speed."""
        pts = [p for s in self.solutions for p in s.flutter_points]
        return sorted(pts, key=lambda p: p.velocity)

    def to_dict(self) -> dict[str, object]:
        """CLI JSON schema entry."""
        return {
            "id": self.id,
            "method": self.method,
            "mach": self.machs[0] if len(set(self.machs)) == 1 else self.machs,
            "flutter_points": [p.to_dict() for p in self.flutter_points],
            "modes_hz": [float(f) for f in self.modes_hz],
            "conditions": [
                {"mach": s.mach, "density": s.density, "v_max": s.v_max,
                 "flutter_points": [p.to_dict() for p in s.flutter_points],
                 "divergence_points": [p.to_dict() for p in s.divergence_points]}
                for s in self.solutions
            ],
        }


#: sea-level air density in the unit systems decks use: (RHOREF, system, length, density)
_SEA_LEVEL_DENSITY = (
    (1.225, "SI (m, kg, s)", "m", "kg/m^3"),
    (1.225e-12, "mm, t, s", "mm", "t/mm^3"),
    (1.1463e-7, "in, lbf s^2/in, s", "in", "lbf s^2/in^4"),
    (2.3769e-3, "ft, slug, s", "ft", "slug/ft^3"),
)


def deck_units(deck: NastranDeck, rho_ref: float) -> dict[str, object]:
    """The units of a deck's flutter results, as far as the deck tells them.

    NASTRAN has no unit system: speeds are in the deck's length unit per second.
    When AERO RHOREF is the standard sea-level air density of a common system
    (within 3 %: 1.225 kg/m^3, 1.225e-12 t/mm^3, 1.1463e-7 lbf s^2/in^4,
    2.3769e-3 slug/ft^3) that system is named; otherwise the units stay generic.

    Parameters
    ----------
    deck : NastranDeck
        The deck (PARAM WTMASS is reported).
    rho_ref : float
        AERO RHOREF (1.0 when the deck has none).

    Returns
    -------
    dict
        ``system``, ``velocity``, ``density``, ``frequency_hz``, ``damping``,
        ``rho_ref``, ``wtmass``, ``source``.
    """
    wtmass = float(getattr(deck, "wtmass", 1.0))
    out: dict[str, object] = {
        "system": "not identified", "velocity": "deck length unit/s",
        "density": "deck mass unit/length^3", "frequency_hz": "Hz",
        "damping": "structural damping g = 2 Re(p)/Im(p)",
        "rho_ref": rho_ref, "wtmass": wtmass,
        "source": f"AERO RHOREF = {rho_ref:g} is not a standard sea-level density",
    }
    for rho, system, length, dens in _SEA_LEVEL_DENSITY:
        if rho_ref > 0 and abs(rho_ref / rho - 1.0) <= 0.03:
            out.update(system=system, velocity=f"{length}/s", density=dens,
                       source=f"AERO RHOREF = {rho_ref:g} is the sea-level air density in "
                              f"{dens} ({rho:g})")
    return out


@dataclass
class DeckFlutterResult:
    """Flutter results of a deck, one entry per flutter subcase.

    Attributes
    ----------
    path : str
        The deck.
    subcases : list of DeckFlutterSubcase
        One per flutter subcase.
    units : dict
        :func:`deck_units`: the deck's velocity/density units, read from AERO RHOREF
        and PARAM WTMASS.
    """

    path: str
    subcases: list[DeckFlutterSubcase] = field(default_factory=list)
    units: dict[str, object] = field(default_factory=dict)

    @property
    def solutions(self) -> list[FlutterSolution]:
        """Every :class:`FlutterSolution` of every subcase."""
        return [s for sc in self.subcases for s in sc.solutions]

    def to_dict(self) -> dict[str, object]:
        """``{"deck", "subcases": [{"id", "method", "mach", "flutter_points", "modes_hz"},
        ...], "units"}``."""
        return {"deck": self.path, "subcases": [s.to_dict() for s in self.subcases],
                "units": dict(self.units)}

    def format_table(self) -> str:
        """Velocity-damping-frequency tables per mode, as the f06 FLUTTER SUMMARY."""
        out: list[str] = []
        for sc in self.subcases:
            for sol in sc.solutions:
                out.append(_format_summary(sc, sol))
            pts = sc.flutter_points
            out.append(f"SUBCASE {sc.id}: " + (
                "; ".join(f"flutter V = {p.velocity:.6g}, f = {p.frequency_hz:.4g} Hz, "
                          f"mode {p.mode} ({p.mechanism})" for p in pts)
                if pts else "no flutter in the velocity range"))
            notes = [n for n in (sol.fit_note() for sol in sc.solutions) if n]
            out.extend(f"  {n}" for n in notes)
            out.append("")
        return "\n".join(out)


def _format_summary(sc: DeckFlutterSubcase, sol: FlutterSolution) -> str:
    lines = []
    b = sol.semichord
    for i in range(sol.damping.shape[0]):
        lines.append("                                  FLUTTER  SUMMARY")
        lines.append(f"    CONFIGURATION = AEROSG2D   XY-SYMMETRY = ASYMMETRIC   "
                     f"SUBCASE = {sc.id}")
        lines.append(f"    POINT = {i + 1:4d}     MACH NUMBER = {sol.mach:7.4f}     "
                     f"DENSITY = {sol.density:11.4E}     METHOD = {sc.method}")
        lines.append("")
        lines.append("    KFREQ       1./KFREQ       VELOCITY       DAMPING     FREQUENCY"
                     "          COMPLEX   EIGENVALUE")
        vv = sol.branch_velocities[i] if sol.branch_velocities is not None else sol.velocities
        for j in range(vv.size):
            f = sol.frequency_hz[i, j]
            kf = (2 * np.pi * f * b / vv[j]) if (b and vv[j] > 0) else float("nan")
            inv = 1.0 / kf if kf and np.isfinite(kf) and kf > 0 else float("inf")
            p = sol.eigenvalues[i, j]
            lines.append(f" {kf:10.4f} {inv:14.5E} {vv[j]:14.5E} {sol.damping[i, j]:13.5E} "
                         f"{f:13.5E} {p.real:14.5E} {p.imag:13.5E}")
        lines.append("")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- modes
def _grid_axes(deck: NastranDeck, nids: np.ndarray) -> np.ndarray | None:
    """``u_basic = A u_cd`` per grid ``nids`` (None: every CD is basic)."""
    axes = np.empty((nids.size, 3, 3))
    identity = True
    for i, nid in enumerate(nids):
        g = deck.grids.get(int(nid))
        cd = 0 if g is None else int(g.cd or 0)
        if cd == 0 or g is None:
            axes[i] = np.eye(3)
            continue
        cs = deck.coords.get(cd)
        if cs is None:
            raise DeckError(f"displacement coordinate system {cd} is not defined",
                            card="GRID", card_id=int(nid), field="CD")
        axes[i] = np.asarray(cs.axes_at(np.asarray(g.xyz))).T
        identity = False
    return None if identity else axes


def _as_modes_result(deck: NastranDeck, res: object, fe: FEModel | None = None
                     ) -> ModesResult:
    """The FE modes of ``deck`` as a :class:`~flutterrisk.structures.fe.modes.ModesResult`.

    A ``ModesResult`` is returned as it is. Another result with g-set ``shapes`` and
    ``frequencies_hz`` (e.g. modes replayed from NASTRAN output) is packed into one:
    generalised mass 1 where it has none, generalised stiffness
    ``gk = gm (2 pi f)^2`` where it has none, its ``dof_map`` (else ``fe``'s, else the
    deck's grids in ascending order) and the deck's grid displacement systems.

    Parameters
    ----------
    deck : NastranDeck
        The deck the modes belong to (GRID CD systems).
    res : ModesResult or result-like
        The modes.
    fe : FEModel, optional
        The FE model (its ``dof_map`` when ``res`` has none).

    Raises
    ------
    InputError
        Shapes that do not match the frequencies or the DOF numbering.
    """
    from flutterrisk.structures.fe.assembly import DofMap
    from flutterrisk.structures.fe.modes import ModesResult

    if isinstance(res, ModesResult):
        return res
    freqs = getattr(res, "frequencies_hz", None)
    shapes = getattr(res, "shapes", None)
    if freqs is None or shapes is None:
        raise InputError(f"modes must be a ModesResult or have shapes and frequencies_hz, "
                         f"got {type(res).__name__}")
    freqs = np.asarray(freqs, dtype=float).reshape(-1)
    shapes = np.asarray(shapes, dtype=float)
    n = freqs.size
    if shapes.ndim != 2 or shapes.shape[1] != n:
        raise InputError(f"mode shapes must be (n_dof, {n}), got {shapes.shape}")
    gm = getattr(res, "generalized_mass", None)
    gm = np.ones(n) if gm is None else np.asarray(gm, dtype=float).reshape(-1)
    gk = getattr(res, "generalized_stiffness", None)
    gk = (gm * (2 * np.pi * freqs) ** 2 if gk is None
          else np.asarray(gk, dtype=float).reshape(-1))
    lam = getattr(res, "eigenvalues", None)
    lam = (2 * np.pi * freqs) ** 2 if lam is None else np.asarray(lam, dtype=float)
    dof_map = getattr(res, "dof_map", None)
    if not isinstance(dof_map, DofMap):
        dof_map = fe.dof_map if fe is not None else DofMap(np.array(sorted(deck.grids)))
    if shapes.shape[0] != dof_map.n_dof:
        raise InputError(f"mode shapes have {shapes.shape[0]} rows; the g-set of "
                         f"{len(dof_map.nids)} grids has {dof_map.n_dof} DOFs")
    return ModesResult(freqs, lam, shapes, gm, gk, dof_map,
                       str(getattr(res, "normalization", "MASS")),
                       grid_axes=_grid_axes(deck, dof_map.nids))


# ----------------------------------------------------------------------------- analysis
class DeckAnalysis:
    """A SOL 145 deck prepared for repeated flutter solutions.

    Parameters
    ----------
    deck : NastranDeck
        From :func:`flutterrisk.io.nastran.read_deck`.
    cache : AICCache, optional
        AIC cache (the process default when None).
    kernel : {"quartic", "parabolic"}
        DLM kernel fit (:func:`flutterrisk.aero.dlm.aic_matrix`): Rodden et al. 1998
        (default) or the 1971 parabolic fit that reproduces MSC.Nastran's QHH.
    mach_interpolation : {"nastran", "exact"}
        ``Q_hh`` at a FLFACT Mach between MKAERO Machs: linear in Mach between the
        two MKAERO tables (default, as NASTRAN) or the DLM at the Mach itself
        (:meth:`qhh`).

    Attributes
    ----------
    mesh : AeroMesh
        Doublet-lattice boxes (aerodynamic frame).
    splines : SplineMatrix
        ``G_kg`` (displacement and force).
    semichord : float
        ``REFC / 2``.
    symmetry : int
        AERO/AEROS SYMXZ.
    rho_ref : float
        AERO RHOREF (FLFACT densities are ratios of it).
    """

    def __init__(self, deck: NastranDeck, cache: AICCache | None = None,
                 kernel: Kernel = "quartic", mach_interpolation: str = "nastran") -> None:
        if kernel not in KERNELS:
            raise InputError(f"kernel must be one of {KERNELS}, got {kernel!r}")
        if mach_interpolation not in MACH_INTERPOLATIONS:
            raise InputError(f"mach_interpolation must be one of {MACH_INTERPOLATIONS}, got "
                             f"{mach_interpolation!r}")
        self.kernel: Kernel = kernel
        self.mach_interpolation = mach_interpolation
        self.deck = deck
        self.path = str(getattr(deck, "path", ""))
        self.cache = default_cache() if cache is None else cache
        ref = deck.aero if deck.aero is not None else deck.aeros
        if ref is None:
            raise DeckError("no AERO (or AEROS) card: reference chord and density unknown",
                            card="AERO")
        if not (ref.cref and ref.cref > 0):
            raise DeckError(f"reference chord must be > 0, got {ref.cref!r}", card="AERO",
                            field="REFC")
        if int(getattr(ref, "symxy", 0) or 0) != 0:
            raise DeckError(f"SYMXY = {ref.symxy} (ground effect / XY-plane image) is not "
                            f"supported; only SYMXZ symmetry is", card=type(ref).__name__.upper(),
                            field="SYMXY")
        self.semichord = 0.5 * float(ref.cref)
        self.symmetry = int(np.sign(ref.symxz or 0))
        self.rho_ref = float(getattr(deck.aero, "rho_ref", 1.0) or 1.0) \
            if deck.aero is not None else 1.0
        self.mesh: AeroMesh = mesh_from_deck(deck)
        self.splines: SplineMatrix = assemble(self.mesh, specs_from_deck(deck, self.mesh))
        _, self._origin, self._axes = aero_frame(deck)
        self._name = Path(self.path).name if self.path else "deck"
        self._fes: dict[tuple[int | None, int | None], FEModel] = {}
        self._modes: dict[tuple[int | None, int | None, int | None], ModesResult] = {}

    @classmethod
    def from_file(cls, path: str | Path, cache: AICCache | None = None,
                  kernel: Kernel = "quartic", mach_interpolation: str = "nastran"
                  ) -> DeckAnalysis:
        """Read the deck at ``path`` and prepare it."""
        from flutterrisk.io.nastran import read_deck

        return cls(read_deck(path), cache, kernel, mach_interpolation)

    # ---------------------------------------------------------------- structure
    @property
    def fe(self) -> FEModel:
        """The FE model of the first flutter subcase (built on first use)."""
        subs = [x for x in self.deck.subcases if x.fmethod is not None] or self.deck.subcases
        return self.fe_for(subs[0].id if subs else None)

    def fe_for(self, subcase: int | None = None) -> FEModel:
        """The FE model with the subcase's SPC/MPC sets (one per distinct set, cached)."""
        try:
            mod = importlib.import_module("flutterrisk.structures.fe.model")
        except ImportError as exc:
            raise InputError("the FE model (flutterrisk.structures.fe.model.FEModel) is "
                             "not available in this installation") from exc
        sc = self.deck.subcase(subcase) if self.deck.subcases else None
        key = (None, None) if sc is None else (sc.spc, sc.mpc)
        if key not in self._fes:
            fe: FEModel = mod.FEModel.from_deck(self.deck,
                                                subcase=None if sc is None else sc.id)
            self._fes[key] = fe
        return self._fes[key]

    def modes(self, subcase: int | None = None) -> ModesResult:
        """In-vacuo modes of the subcase's METHOD and SPC/MPC (cached); LMODES/LFREQ/HFREQ
        applied."""
        sc = self.deck.subcase(subcase)
        key = (sc.method, sc.spc, sc.mpc)
        if key not in self._modes:
            fe = self.fe_for(sc.id)
            res = fe.modes(method=sc.method) if sc.method is not None else fe.modes()
            self._modes[key] = self._select_modes(res)
        return self._modes[key]

    def _select_modes(self, dm: ModesResult) -> ModesResult:
        f = dm.frequencies_hz
        keep = np.ones(f.size, dtype=bool)
        lf = self.deck.param("LFREQ")
        hf = self.deck.param("HFREQ")
        if lf is not None:
            keep &= f >= float(lf)  # type: ignore[arg-type]
        if hf is not None and float(hf) > 0:  # type: ignore[arg-type]
            keep &= f <= float(hf)  # type: ignore[arg-type]
        idx = np.flatnonzero(keep)
        lm = self.deck.param("LMODES")
        if lm is not None and int(lm) > 0:  # type: ignore[call-overload]
            idx = idx[: int(lm)]  # type: ignore[call-overload]
        if idx.size == 0:
            raise DeckError("PARAM LMODES/LFREQ/HFREQ leave no mode for the flutter analysis",
                            card="PARAM", field="LMODES")
        return dm.subset(idx)

    def spline_shapes(self, modes: ModesResult) -> np.ndarray:
        """Modes at the spline grids in the aero frame, ``(6 n_grid, n_modes)``."""
        ids = list(self.splines.grid_ids)
        try:
            gs = modes.basic_shapes(ids)  # (ng, 6, n) basic
        except InputError as exc:
            unknown = [int(g) for g in ids if not modes.dof_map.has(int(g))]
            nid = unknown[0] if unknown else "?"
            raise DeckError(f"grid {nid} used by a spline is not defined",
                            card="SET1") from exc
        ax = self._axes
        t = np.einsum("ab,gbm->gam", ax, gs[:, :3])
        r = np.einsum("ab,gbm->gam", ax, gs[:, 3:])
        return np.concatenate([t, r], axis=1).reshape(-1, gs.shape[2])

    # ---------------------------------------------------------------- aerodynamics
    def _mkaero_pairs(self) -> list[tuple[float, float]]:
        pairs = [p for mk in self.deck.mkaero for p in mk.pairs()]
        if not pairs:
            raise DeckError("no MKAERO1/MKAERO2 (Mach, k) pair: no reduced frequency to "
                            "tabulate", card="MKAERO1")
        bad = [(m, k) for m, k in pairs if not (np.isfinite(m) and np.isfinite(k))
               or m < 0 or k < 0]
        if bad:
            raise DeckError(f"invalid (Mach, k) pair {bad[0]}: both must be finite and >= 0",
                            card="MKAERO1")
        return pairs

    def mkaero_machs(self) -> np.ndarray:
        """Sorted Mach numbers of the MKAERO1/MKAERO2 cards."""
        return np.array(sorted({m for m, _ in self._mkaero_pairs()}))

    def k_list(self, mach: float) -> np.ndarray:
        """MKAERO reduced frequencies at the MKAERO Mach number nearest ``mach``."""
        pairs = self._mkaero_pairs()
        machs = np.array(sorted({m for m, _ in pairs}))
        m0 = machs[np.argmin(np.abs(machs - mach))]
        return np.array(sorted({k for m, k in pairs if m == m0}))

    def qhh(self, mach: float, modes: ModesResult,
            reduced_frequencies: Sequence[float] | np.ndarray | None = None) -> GAFTable:
        """``Q_hh(ik)`` table at ``mach`` for the given modes (AICs from the cache).

        With ``mach_interpolation="nastran"`` (default) a Mach number between two
        MKAERO Mach numbers gets ``Q_hh`` interpolated linearly in Mach between the
        DLM tables at those two (NASTRAN's practice; the k lists of the two are
        merged, each table splined in k where it lacks a k); a Mach number on the
        MKAERO list, or outside its range (warning), is computed at the Mach itself.
        ``"exact"``: the DLM always runs at ``mach`` (k list of the nearest MKAERO
        Mach). ``reduced_frequencies`` overrides the MKAERO k list (K/KE).
        """
        m = float(mach)
        machs = self.mkaero_machs()
        near = machs[np.argmin(np.abs(machs - m))]
        if (self.mach_interpolation == "exact" or abs(near - m) <= 1e-9 * max(1.0, m)
                or m < machs[0] or m > machs[-1]):
            if self.mach_interpolation == "nastran" and (m < machs[0] or m > machs[-1]):
                warnings.warn(f"Mach {m:g} is outside the MKAERO Mach range "
                              f"[{machs[0]:g}, {machs[-1]:g}]: Q_hh computed at M {m:g} "
                              f"itself (no extrapolation)", stacklevel=2)
            return self._qhh_at(m, modes, reduced_frequencies)
        i = int(np.searchsorted(machs, m))
        m0, m1 = float(machs[i - 1]), float(machs[i])
        t0 = self._qhh_at(m0, modes, reduced_frequencies)
        t1 = self._qhh_at(m1, modes, reduced_frequencies)
        ks = np.union1d(t0.reduced_frequencies, t1.reduced_frequencies)

        def at(t: GAFTable) -> np.ndarray:
            if np.array_equal(t.reduced_frequencies, ks):
                return t.matrices
            t.check_range(ks, f"reduced frequency of the M {t.mach:g} MKAERO table")
            return np.array([t.interpolate(float(k)) for k in ks])

        w = (m - m0) / (m1 - m0)
        return GAFTable(ks, (1.0 - w) * at(t0) + w * at(t1), self.semichord, m,
                        f"{Path(self.path).name} M={m:g} (linear in Mach between "
                        f"{m0:g} and {m1:g})")

    def _qhh_at(self, mach: float, modes: ModesResult,
                reduced_frequencies: Sequence[float] | np.ndarray | None) -> GAFTable:
        ks = self.k_list(mach) if reduced_frequencies is None else reduced_frequencies
        phi = self.spline_shapes(modes)
        return gaf_table(self.mesh, self.splines, phi, mach, ks, self.semichord,
                         self.symmetry, self.cache,
                         name=f"{Path(self.path).name} M={mach:g}", kernel=self.kernel)

    def modal_model(self, modes: ModesResult, subcase: int | None = None) -> ModalModel:
        """Diagonal generalised M, K (and SDAMP viscous damping) of the modes."""
        sc = self.deck.subcase(subcase)
        zeta = None
        if sc.sdamp is not None:
            tab = self.deck.tabdmp1.get(sc.sdamp)
            if tab is None:
                raise DeckError(f"SDAMP = {sc.sdamp} refers to a missing TABDMP1",
                                card="TABDMP1", card_id=sc.sdamp)
            zeta = 0.5 * np.asarray(tab(modes.frequencies_hz), dtype=float)
        names = tuple(f"mode {i + 1} ({f:.3g} Hz)" for i, f in enumerate(modes.frequencies_hz))
        w = 2 * np.pi * modes.frequencies_hz
        gm = modes.generalized_mass
        c = None if zeta is None else np.diag(2.0 * zeta * w * gm)
        return ModalModel(np.diag(gm), np.diag(np.clip(modes.generalized_stiffness, 0, None)),
                          c, names, modes.frequencies_hz)

    # ---------------------------------------------------------------- flutter
    def flutter(self, subcase: int | None = None, method: str | None = None,
                **options: object) -> DeckFlutterResult:
        """Solve the flutter subcases (all with an FMETHOD when ``subcase`` is None).

        Parameters
        ----------
        subcase : int, optional
            Only this subcase (it must have an FMETHOD).
        method : str, optional
            Override the FLUTTER card's method: a name of
            :data:`flutterrisk.flutter.methods.METHODS`. The FLFACT table is made fit
            for it: ``k``/``ke`` on a PK deck solve on the k range of its speeds and
            natural frequencies
            (:func:`flutterrisk.flutter.conditions.reduced_frequency_range`, crossings
            refined, kept inside the FLFACT speed range); ``pknl`` on a PK deck makes
            one (density, Mach, velocity) triple of each speed of each (density,
            Mach); ``pk`` on a PKNL deck keeps NASTRAN's PKNL pairing. Refused with an
            :class:`~flutterrisk.errors.InputError` naming the deck, the FLUTTER card,
            its FLFACT and the method: velocity methods (``pk``, ``pknl``, ``ss*``)
            on a K/KE deck (a reduced-frequency list sets no speed range) and
            ``k``/``ke``/``ss*`` on a PKNL deck (no fixed density to sweep).
        **options
            Keyword options of the solver.
        """
        return self.flutter_for_fe(None, subcase=subcase, method=method, **options)

    def flutter_for_fe(self, fe_model_or_modes: FEModel | ModesResult | None,
                       subcase: int | None = None, method: str | None = None,
                       **options: object) -> DeckFlutterResult:
        """Flutter of a structural variant: only the modal projection is redone.

        Parameters
        ----------
        fe_model_or_modes : FEModel, ModesResult or None
            The variant's FE model (its ``modes()`` are computed), its modes, or
            None for the deck's own structure.
        subcase, method :
            As :meth:`flutter`.
        """
        subs = self._flutter_subcases(subcase)
        result = DeckFlutterResult(self.path, units=deck_units(self.deck, self.rho_ref))
        for sc in subs:
            if fe_model_or_modes is None:
                modes = self.modes(sc.id)
            elif hasattr(fe_model_or_modes, "shapes"):   # a ModesResult (or like one)
                modes = self._select_modes(_as_modes_result(self.deck, fe_model_or_modes))
            else:
                fe = cast("FEModel", fe_model_or_modes)
                modes = self._select_modes(
                    fe.modes(method=sc.method) if sc.method is not None else fe.modes())
            result.subcases.append(self._solve_subcase(sc, modes, method, options))
        return result

    def flutter_problems(self, subcase: int | None = None,
                         modes: ModesResult | None = None) -> list[FlutterProblem]:
        """The p-k problems of a PK/PKS subcase, one per (density, Mach) of its FLFACTs.

        For callers that drive the solvers themselves (e.g.
        :func:`flutterrisk.flutter.batch.solve_batch` over structural variants).
        ``modes`` defaults to the deck's own.
        """
        sc = self._flutter_subcases(subcase)[0]
        fl = self._flutter_card(sc)
        if nastran_method(fl.method, where=f"{self._name}: FLUTTER {fl.sid}").name != "pk":
            raise InputError(f"flutter_problems needs a PK subcase; FLUTTER {fl.sid} is "
                             f"{fl.method}")
        modes = self.modes(sc.id) if modes is None else modes
        model = self.modal_model(modes, sc.id)
        v = np.unique(np.abs(self._flfact(fl.rfreq_vel, "rfreq/velocity", fl.sid)))
        out = []
        for rho in self._flfact(fl.density, "density", fl.sid) * self.rho_ref:
            for m in self._flfact(fl.mach, "mach", fl.sid):
                out.append(FlutterProblem(model, self.qhh(float(m), modes), float(rho), v,
                                          name=f"{Path(self.path).name} subcase {sc.id} "
                                               f"M={m:g} rho={rho:g}"))
        return out

    def _flutter_subcases(self, subcase: int | None) -> list[Subcase]:
        if subcase is not None:
            sc = self.deck.subcase(subcase)
            if sc.fmethod is None:
                raise DeckError(f"subcase {subcase} has no FMETHOD", card="SUBCASE",
                                card_id=subcase, field="FMETHOD")
            return [sc]
        subs = [s for s in self.deck.subcases if s.fmethod is not None]
        if not subs:
            raise DeckError("no subcase has an FMETHOD (flutter request)", card="SUBCASE",
                            field="FMETHOD")
        return subs

    def _flfact(self, sid: int, what: str, fl_id: int) -> np.ndarray:
        f = self.deck.flfacts.get(sid)
        if f is None:
            raise DeckError(f"FLFACT {sid} ({what}) is not defined", card="FLUTTER",
                            card_id=fl_id, field=what.upper())
        return np.asarray(f.factors, dtype=float).reshape(-1)

    def _flutter_card(self, sc: Subcase) -> Flutter:
        fl = self.deck.flutters.get(sc.fmethod) if sc.fmethod is not None else None
        if fl is None:
            raise DeckError(f"FMETHOD = {sc.fmethod} refers to a missing FLUTTER card",
                            card="FLUTTER", card_id=sc.fmethod)
        return fl

    def _solve_subcase(self, sc: Subcase, modes: ModesResult, method: str | None,
                       options: dict[str, object]) -> DeckFlutterSubcase:
        """One subcase: the deck's flight-condition table made fit for the method.

        The FLUTTER card's method (:func:`flutterrisk.flutter.methods.nastran_method`)
        says what its third FLFACT lists; an override ``method`` of the other table
        kind gets a converted table (speeds -> reduced frequencies,
        :func:`flutterrisk.flutter.conditions.reduced_frequency_range`) or a clear
        refusal (see :meth:`flutter`).
        """
        fl = self._flutter_card(sc)
        deck_m = nastran_method(fl.method, where=f"{self._name}: FLUTTER {fl.sid}")
        meth = deck_m if method is None else get_method(method)
        dens = self._flfact(fl.density, "density", fl.sid) * self.rho_ref
        machs = self._flfact(fl.mach, "mach", fl.sid)
        third = self._flfact(fl.rfreq_vel, "rfreq/velocity", fl.sid)
        model = self.modal_model(modes, sc.id)
        gafs: dict[float, GAFTable] = {}

        def gaf(m: float) -> GAFTable:
            if m not in gafs:
                gafs[m] = self.qhh(m, modes)
            return gafs[m]

        def refuse(why: str) -> InputError:
            return InputError(
                f"{self._name}: FLUTTER {fl.sid} is {fl.method.upper()} (FLFACT "
                f"{fl.rfreq_vel} lists {_TABLE_WORDS[deck_m.table]}); method "
                f"{meth.name!r} needs {_TABLE_WORDS[meth.table]}: {why}")

        sols: list[FlutterSolution] = []
        out_m: list[float] = []
        out_r: list[float] = []
        label = meth.name.upper()
        if deck_m.table == "matched":
            if meth.name not in ("pk", "pknl"):
                raise refuse("matched (density, Mach, velocity) triples have no fixed "
                             "density to sweep; use pk or pknl")
            if not (dens.size == machs.size == third.size):
                raise DeckError(f"PKNL needs density, Mach and velocity lists of equal "
                                f"length, got {dens.size}, {machs.size}, {third.size}",
                                card="FLUTTER", card_id=fl.sid, field="DENS/MACH/RFREQ")
            sols.append(_pknl(model, gaf, dens, machs, third, **options))
            return DeckFlutterSubcase(sc.id, "PKNL", [float(m) for m in machs],
                                      [float(r) for r in dens], sols,
                                      [float(f) for f in modes.frequencies_hz])
        if deck_m.table == "reduced-frequencies" and meth.table != "reduced-frequencies":
            raise refuse("a reduced-frequency list sets no speed range (give the deck a "
                         "PK FLUTTER card with velocities, or use k/ke)")
        for rho in dens:
            for m in machs:
                name = f"{self._name} subcase {sc.id} M={m:g} rho={rho:g}"
                if meth.table == "reduced-frequencies":
                    if deck_m.table == "reduced-frequencies":
                        sol = self._solve_k(model, modes, float(m), float(rho), third,
                                            meth, name, options)
                    else:
                        sol = self._solve_k_on_speeds(model, modes, float(m), float(rho),
                                                      third, meth, name, options)
                elif meth.table == "matched":   # PKNL on a PK table: one triple per speed
                    v = np.unique(np.abs(third))
                    sol = _pknl(model, gaf, np.full(v.size, rho), np.full(v.size, m),
                                     v, **options)
                else:
                    prob = FlutterProblem(model, gaf(float(m)), float(rho),
                                          np.unique(np.abs(third)), name=f"subcase {sc.id}")
                    opts = dict(options)
                    if meth.name == "pk":
                        opts.setdefault("extrapolate", True)
                    sol = meth.solver()(prob, **{**meth.fixed, **opts})
                sols.append(sol)
                out_m.append(float(m))
                out_r.append(float(rho))
        return DeckFlutterSubcase(sc.id, label, out_m, out_r, sols,
                                  [float(f) for f in modes.frequencies_hz])

    def _solve_k(self, model: ModalModel, modes: ModesResult, mach: float, rho: float,
                 kfreq: np.ndarray, meth: FlutterMethod, name: str,
                 options: dict[str, object]) -> FlutterSolution:
        """K / KE at the FLFACT reduced frequencies (NASTRAN semantics, see
        :func:`flutterrisk.flutter.kmethod.solve_k_listed`): ``Q_hh`` by the DLM at the
        listed ``k`` themselves, columns in FLFACT order."""
        ks = np.abs(np.asarray(kfreq, dtype=float))
        if np.any(ks <= 0) or not np.all(np.isfinite(ks)):
            raise DeckError(f"K/KE reduced frequencies must be finite and > 0, got "
                            f"{kfreq.tolist()}", card="FLFACT", field="RFREQ")
        uk = np.unique(ks)
        if uk.size < 2:
            raise DeckError("the K/KE method needs at least two distinct reduced "
                            "frequencies in the FLFACT list", card="FLFACT", field="RFREQ")
        opts = dict(options)
        opts.pop("extrapolate", None)
        return _k_listed(model, self.qhh(mach, modes, uk), rho, ks,
                              vectors=meth.name == "k", name=name, **opts)

    def _solve_k_on_speeds(self, model: ModalModel, modes: ModesResult, mach: float, rho: float,
                           velocities: np.ndarray, meth: FlutterMethod, name: str,
                           options: dict[str, object]) -> FlutterSolution:
        """K / KE on a PK deck: the k range of its speeds and the modes' frequencies.

        :func:`flutterrisk.flutter.conditions.reduced_frequency_range` gives the k list
        (DLM at each); crossings are refined on ``Q`` splined between them
        (``refine=True`` by default: no NASTRAN listing to reproduce) and kept when
        their speed lies in the FLFACT speed range, as the PK solution of the same
        deck reports.
        """
        v = np.abs(np.asarray(velocities, dtype=float))
        ks = reduced_frequency_range(v, modes.frequencies_hz, self.semichord)
        opts = dict(options)
        opts.pop("extrapolate", None)
        opts.setdefault("refine", True)
        sol = _k_listed(model, self.qhh(mach, modes, ks), rho, ks[::-1],
                             vectors=meth.name == "k", name=name, **opts)
        lo, hi = float(v.min()), float(v.max())
        keep = [p for p in sol.points if lo <= p.velocity <= hi]
        dropped = len(sol.points) - len(keep)
        note = [f"k range {ks[0]:.4g}..{ks[-1]:.4g} ({ks.size} values) from FLFACT speeds "
                f"{lo:g}..{hi:g} and the natural frequencies"]
        if dropped:
            note.append(f"{dropped} crossing(s) outside the FLFACT speed range not reported")
        return replace(sol, points=keep, warnings=[*sol.warnings, *note])


def flutter_deck(path: str | Path, subcase: int | None = None, method: str | None = None,
                 cache: AICCache | None = None, kernel: Kernel = "quartic",
                 mach_interpolation: str = "nastran", **options: object) -> DeckFlutterResult:
    """Read a SOL 145 deck and solve its flutter subcases.

    Parameters
    ----------
    path : str or Path
        The deck (``.bdf``/``.dat``; INCLUDEs resolved).
    subcase : int, optional
        Only this subcase (it must have an FMETHOD).
    method : str, optional
        Override the FLUTTER method: a name of :data:`flutterrisk.flutter.methods.METHODS`
        (``"pk"``, ``"pknl"``, ``"k"``, ``"ke"``, ``"ss"``...); the FLFACT table is
        converted or the override refused as :meth:`DeckAnalysis.flutter` says.
    cache : AICCache, optional
        AIC cache; ``$FLUTTERRISK_AIC_CACHE`` (disk) or memory by default.
    kernel : {"quartic", "parabolic"}
        DLM kernel fit; ``"parabolic"`` reproduces MSC.Nastran's QHH.
    mach_interpolation : {"nastran", "exact"}
        See :class:`DeckAnalysis`.
    **options
        Passed to the flutter solver.

    Returns
    -------
    DeckFlutterResult
        ``.to_dict()`` for JSON, ``.format_table()`` for the f06-like summary.
    """
    return DeckAnalysis.from_file(path, cache, kernel, mach_interpolation).flutter(
        subcase, method, **options)
