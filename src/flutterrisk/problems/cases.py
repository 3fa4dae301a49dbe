"""Built-in validation cases: ``load_case(name) -> FlutterProblem``.

=====================  ==============================================================
name                   model, aerodynamics and reference
=====================  ==============================================================
typical-section        Hodges & Pierce's pitch-plunge section (a=-1/5, e=-1/10, mu=20,
                       r^2=6/25, sigma=2/5) with Theodorsen's function; reference
                       U_F/(b w_theta) ~ 2.18, w_F/w_theta ~ 0.65 (H&P 2nd ed., ch. 5
                       p-k/k example) and U_D/(b w_theta) = sqrt(mu r^2/(1+2a)).
typical-section-flap   the same section with a trailing-edge flap (Theodorsen's 3-DOF
                       case; hinge c=0.6, x_beta=1/80, r_beta^2=1/160, w_beta=3 w_theta);
                       no published reference: checked against the 2-DOF limit.
goland                 Goland's cantilever wing, beam FE (20 elements, 6 modes) and
                       Theodorsen strip theory, sea level; Goland's exact solution
                       137.2 m/s, 70.7 rad/s (Goland 1945; Patil et al. 2001).
bah-qhh                NASTRAN's Q_hh of the BAH wing (bah_plane_qhh.op4, M=0.2) with
                       the generalised mass/stiffness of the f06 (10 modes), the
                       velocities of FLFACT 6; reference: NASTRAN's PK crossing in
                       bah_plane_qhh.f06 (parsed, not typed in).
=====================  ==============================================================
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterSolution
from flutterrisk.modal import ModalModel

__all__ = ["CASES", "CASE_OPTIONS", "bah_qhh_problem", "load_case", "run_flutter_case",
           "validation_table"]

CASES = ("typical-section", "typical-section-flap", "goland", "bah-qhh")

#: solver options a case needs by method (NASTRAN extrapolates Q_hh beyond its k table:
#: the BAH run's highest mode at 30 m/s has k = 23.7 > 10, the largest MKAERO1 value)
#: The state-space fits are made over the reduced frequencies the flutter search needs
#: (standard RFA practice; fitting BAH's whole 0.001..10 table gives 3-16 % fit errors and
#: wrong flutter speeds): k_fit_max = 1.2 max(omega_j) b / V_min over the modes taking part,
#: i.e. flutterrisk.flutter.statespace.fit_range(model, b, v_min, modes, margin=1.2):
#: BAH (4 modes, V_min = 300 m/s) -> 0.189 -> table points k <= 0.2; Goland (2 modes,
#: V_min = 100 m/s) -> 1.05. Measured ss vs p-k: within 0.4 % (BAH), 1.1 % (Goland).
_SS_BAH = {"k_fit_max": 0.2}
_SS_GOLAND = {"k_fit_max": 1.05}
CASE_OPTIONS: dict[str, dict[str, dict[str, Any]]] = {
    "bah-qhh": {"pk": {"extrapolate": True}, "ss": _SS_BAH, "ss-roger": _SS_BAH,
                "ss-minimum-state": _SS_BAH},
    "goland": {"ss": _SS_GOLAND, "ss-roger": _SS_GOLAND, "ss-minimum-state": _SS_GOLAND},
}

_HP = {"a": -0.2, "e": -0.1, "mu": 20.0, "r2": 6.0 / 25.0, "sigma": 0.4}
_HP_SOURCE = ("Hodges & Pierce, Introduction to Structural Dynamics and Aeroelasticity, "
              "2nd ed. (2011), ch. 5, flutter example solved by the p-k and k methods "
              "(values read off the V-g plot, about 1 %)")


def load_case(name: str) -> FlutterProblem:
    """The flutter problem of a built-in validation case.

    Parameters
    ----------
    name : {"typical-section", "typical-section-flap", "goland", "bah-qhh"}
        Case name.

    Returns
    -------
    FlutterProblem
        With ``reference`` holding the reference values and their provenance
        (keys ``flutter_velocity``, ``flutter_frequency_hz``, ``source``, ...).

    Raises
    ------
    InputError
        For an unknown name (or missing validation data for ``bah-qhh``).
    """
    key = str(name).strip().lower().replace("_", "-")
    if key == "typical-section":
        return _typical_section()
    if key == "typical-section-flap":
        return _typical_section_flap()
    if key == "goland":
        return _goland()
    if key == "bah-qhh":
        return bah_qhh_problem()
    raise InputError(f"unknown case {name!r}; choose one of {', '.join(CASES)}")


def _typical_section() -> FlutterProblem:
    from flutterrisk.aero.theodorsen import default_k_grid
    from flutterrisk.problems.typical_section import TypicalSection

    ts = TypicalSection(**_HP)
    # k up to 6 covers omega <= 1.5 omega_theta at U >= 0.25 b omega_theta; 60 k values
    # keep the rational-function fits of the state-space methods quick
    pr = ts.problem(np.arange(0.25, 3.5001, 0.05), k=default_k_grid(6.0, 60),
                    name="typical-section")
    ref = {
        "flutter_reduced_velocity": 2.18,
        "flutter_frequency_ratio": 0.65,
        "divergence_reduced_velocity": ts.divergence_reduced_velocity(),
        # with b = 1 m and omega_theta = 1 rad/s the speeds are the reduced velocities
        "flutter_velocity": 2.18 * ts.b * ts.omega_theta,
        "flutter_frequency_hz": 0.65 * ts.omega_theta / (2 * np.pi),
        "tolerance": 0.01,
        "source": _HP_SOURCE + "; divergence: closed form sqrt(mu r^2/(1+2a)) = 2.828",
        "parameters": dict(_HP, b=ts.b, omega_theta=ts.omega_theta),
    }
    return _with_reference(pr, ref)


def _typical_section_flap() -> FlutterProblem:
    from flutterrisk.problems.typical_section import TypicalSectionFlap

    ts = TypicalSectionFlap(**_HP, c=0.6, x_beta=0.0125, r_beta2=0.00625, omega_beta=3.0)
    pr = ts.problem(np.arange(0.1, 3.5001, 0.05), name="typical-section-flap")
    ref = {
        "source": "no published value; the flap-locked limit (omega_beta -> inf) reproduces "
                  "the 2-DOF case (tests/structures/test_typical_section.py)",
        "parameters": dict(_HP, c=0.6, x_beta=0.0125, r_beta2=0.00625, omega_beta=3.0),
    }
    return _with_reference(pr, ref)


def _goland(n_elements: int = 20, n_modes: int = 6) -> FlutterProblem:
    import dataclasses

    from flutterrisk.aero.theodorsen import default_k_grid
    from flutterrisk.problems.strip import strip_gaf
    from flutterrisk.problems.typical_section import needed_k_max
    from flutterrisk.structures.beam import GOLAND_WING

    wing = dataclasses.replace(GOLAND_WING, n_elements=n_elements)
    md = wing.modes(n_modes)
    vel = np.arange(20.0, 200.0001, 5.0)
    kmax = needed_k_max(md.model, wing.semichord, float(vel[0]))
    # 80 k values (0 and 1e-3..k_max): p-k unchanged to 1e-5 against 280, quick RFA fits
    gaf = strip_gaf(wing, md, k=default_k_grid(kmax, 80), name="Goland wing strip theory")
    ref = {
        "flutter_velocity": 137.2,
        "flutter_frequency_hz": 70.7 / (2 * np.pi),
        "flutter_frequency_rad_s": 70.7,
        "tolerance": 0.02,
        "source": "Goland, J. Appl. Mech. 12 (1945) A197, exact solution as quoted by "
                  "Patil, Hodges & Cesnik, J. Aircraft 38(1), 2001",
        "model": f"{n_elements} beam elements, {n_modes} modes, rho = 1.225 kg/m^3",
    }
    return FlutterProblem(md.model, gaf, 1.225, vel, name="goland", reference=ref)


def _with_reference(pr: FlutterProblem, ref: dict[str, Any]) -> FlutterProblem:
    return FlutterProblem(pr.model, pr.gaf, pr.density, pr.velocities, name=pr.name,
                          reference=ref, reference_frequency=pr.reference_frequency)


def bah_qhh_problem(subcase: int = 2, bdf: str | Path | None = None,
                    op4: str | Path | None = None, f06: str | Path | None = None
                    ) -> FlutterProblem:
    """The BAH wing Q_hh replay: NASTRAN's aerodynamics, NASTRAN's modes, our solver.

    The deck ``bah_plane_qhh.bdf`` gives the k/Mach order of the OP4 matrices
    (MKAERO1 cards: for each card, each Mach, each k), the flight condition of
    the subcase's FLUTTER card (density ratio x AERO RHOREF, Mach, velocities), the
    reference chord (``b = REFC / 2``) and whether structural damping is applied
    (``SDAMP`` in the subcase selecting a TABDMP1; the deck defines TABDMP1 2001
    but no subcase selects it, so there is none). The generalised mass and
    stiffness are those of the ``ACTUAL MODES USED`` eigenvalue table of the f06
    (``PARAM,LMODES,10``).

    Parameters
    ----------
    subcase : int
        Subcase of the deck (2: M = 0.2, velocities 30-450 m/s).
    bdf, op4, f06 : path, optional
        Defaults: the files of ``<validation>/nastran/bah_plane``.

    Returns
    -------
    FlutterProblem
        ``reference`` holds NASTRAN's crossing (velocity, frequency, bracketing
        speeds, point) with the f06 line it was read from, and the f06 path.
    """
    from flutterrisk.io.f06 import flutter_crossings, read_flutter_summaries, read_real_eigenvalues
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.io.op4 import read_op4
    from flutterrisk.settings import nastran_validation_file

    bdf_p = Path(bdf) if bdf else nastran_validation_file("bah_plane", "bah_plane_qhh.bdf")
    op4_p = Path(op4) if op4 else nastran_validation_file("bah_plane", "bah_plane_qhh.op4")
    f06_p = Path(f06) if f06 else nastran_validation_file("bah_plane", "bah_plane_qhh.f06")
    deck = read_deck(bdf_p)
    sc = [s for s in deck.subcases if s.id == subcase]
    if not sc:
        raise InputError(f"subcase {subcase} not in {bdf_p.name}: "
                         f"{[s.id for s in deck.subcases]}")
    sc0 = sc[0]
    if sc0.fmethod is None or sc0.fmethod not in deck.flutters:
        raise InputError(f"subcase {subcase} of {bdf_p.name} selects no FLUTTER card")
    fl = deck.flutters[sc0.fmethod]
    if deck.aero is None:
        raise InputError(f"{bdf_p.name} has no AERO card (reference chord and density)")
    dens = deck.flfacts[fl.density].factors
    machs = deck.flfacts[fl.mach].factors
    # a negative velocity only asks NASTRAN to print eigenvectors there: drop duplicates
    vel = np.unique(np.abs(deck.flfacts[fl.rfreq_vel].factors))
    if dens.size != 1 or machs.size != 1:
        raise InputError(f"FLUTTER {fl.sid}: only one density and one Mach per case supported")
    rho = float(dens[0]) * deck.aero.rho_ref
    mach = float(machs[0])
    b = 0.5 * deck.aero.cref
    # OP4 order: MKAERO1 card by card, Mach by Mach, k by k
    pairs = [(float(m), float(k)) for mk in deck.mkaero for m in mk.machs for k in mk.rfreqs]
    qhh = read_op4(op4_p).get("QHH")
    if qhh is None or len(qhh) != len(pairs):
        raise InputError(f"{op4_p.name}: expected {len(pairs)} QHH matrices (MKAERO1 of "
                         f"{bdf_p.name}), found {0 if qhh is None else len(qhh)}")
    sel = sorted((k, i) for i, (m, k) in enumerate(pairs) if abs(m - mach) < 1e-9)
    if not sel:
        raise InputError(f"no MKAERO1 entry at Mach {mach} in {bdf_p.name}")
    kk = np.array([k for k, _ in sel])
    qq = np.stack([qhh[i] for _, i in sel])
    # modal data: the last 'ACTUAL MODES USED' table (LMODES)
    tabs = [t for t in read_real_eigenvalues(f06_p) if t.subtitle.startswith("ACTUAL MODES")]
    if not tabs:
        tabs = read_real_eigenvalues(f06_p)
    tab = tabs[-1]
    n = qq.shape[1]
    if tab.n_modes < n:
        raise InputError(f"{f06_p.name}: {tab.n_modes} modes in the eigenvalue table, "
                         f"Q_hh has {n}")
    gm = tab.generalized_mass[:n]
    gk = tab.generalized_stiffness[:n]
    names = tuple(f"mode {i + 1} ({tab.cycles[i]:.3g} Hz)" for i in range(n))
    damping = None
    kdamp = deck.param("KDAMP", 1)
    sdamp = getattr(sc0, "sdamp", None)
    if sdamp is None:  # pyNastran spells the case-control entry SDAMPING
        opts = getattr(sc0, "options", {}) or {}
        sdamp = opts.get("SDAMPING", opts.get("SDAMP"))
        sdamp = None if sdamp is None else int(sdamp)
    if sdamp is not None and kdamp is not None and int(kdamp) < 0:  # type: ignore[call-overload]
        raise InputError(f"PARAM,KDAMP,{kdamp} (complex-stiffness modal damping) is not "
                         f"supported for the Q_hh replay; use KDAMP = 1 (viscous)")
    if sdamp is not None:
        if sdamp not in deck.tabdmp1:
            raise InputError(f"SDAMP = {sdamp} selects no TABDMP1 in {bdf_p.name}")
        # NASTRAN (KDAMP = 1, the default) adds modal structural damping g(f_i) from
        # TABDMP1 as viscous B_i = g_i * omega_i * M_i (CRIT tables: g = 2 zeta)
        tb = deck.tabdmp1[sdamp]
        g = np.interp(tab.cycles[:n], tb.f, tb.g)  # end values held beyond the table
        if tb.kind == "CRIT":
            g = 2.0 * g
        damping = np.diag(g * tab.radians[:n] * gm)
    model = ModalModel(np.diag(gm), np.diag(gk), damping, mode_names=names,
                       frequencies_hz=tab.cycles[:n])
    gaf = GAFTable(kk, qq, b, mach, f"{op4_p.name} M={mach:g}")
    summaries = [s for s in read_flutter_summaries(f06_p) if s.subcase == subcase]
    # dynamic flutter crossings only (a real root through g = 0 prints frequency 0)
    cross = [c for c in flutter_crossings(summaries) if c.f_interp > 0.0]
    ref: dict[str, Any] = {
        "f06": str(f06_p),
        "subcase": subcase,
        "tolerance": 0.01,
        "structural_damping": "none (no SDAMP in the case control)" if damping is None
        else f"TABDMP1 {sdamp}",
    }
    if cross:
        c = min(cross, key=lambda x: x.v_interp)
        ref.update({
            "flutter_velocity": c.v_interp,
            "flutter_frequency_hz": c.f_interp,
            "v_low": c.v_low,
            "v_high": c.v_high,
            "mode": c.point,
            "source": f"NASTRAN PK, {f06_p.name}:{c.line} (SUBCASE {subcase}, POINT "
                      f"{c.point}), linear interpolation of g = 0 between {c.v_low:.5g} and "
                      f"{c.v_high:.5g}",
        })
    return FlutterProblem(model, gaf, rho, vel, name="bah-qhh", reference=ref)


def run_flutter_case(case: str | FlutterProblem, method: str = "pk", **opts: Any
                     ) -> FlutterSolution:
    """Solve a built-in case (or a ready problem) with the named flutter method.

    Parameters
    ----------
    case : str or FlutterProblem
        A name of :data:`CASES` or a problem.
    method : str
        A name of :data:`flutterrisk.flutter.methods.METHODS` that solves one problem:
        ``"pk"``, ``"k"``, ``"ke"``, ``"ss"``, ``"ss-roger"``, ``"ss-minimum-state"``.
    **opts
        Solver options; override the case's defaults of :data:`CASE_OPTIONS`.

    Returns
    -------
    FlutterSolution
        With ``mode_names`` of the case's model.
    """
    from flutterrisk.flutter.methods import get_method
    from flutterrisk.flutter.solve import solve_flutter

    problem = case if isinstance(case, FlutterProblem) else load_case(case)
    key = get_method(method).name
    defaults = CASE_OPTIONS.get(problem.name, {}).get(key, {})
    return solve_flutter(problem, key, **{**defaults, **opts})


def validation_table(methods: dict[str, tuple[str, ...]] | None = None) -> list[dict[str, Any]]:
    """Ours vs reference for every validation case and method (the ``demo`` table).

    Parameters
    ----------
    methods : dict, optional
        ``{case: (method, ...)}``; default p-k, k, minimum-state (``ss``) and Roger
        (``ss-roger``) state space on all three cases.

    Returns
    -------
    list of dict
        One row per (case, method, kind) with keys ``case``, ``method``, ``kind``,
        ``velocity``, ``frequency``, ``reference_velocity``, ``reference_frequency``,
        ``error_velocity_pct``, ``error_frequency_pct``, ``velocity_unit``,
        ``frequency_unit``, ``mode``, ``mechanism``, ``source``, ``elapsed_s``. For the
        typical section speeds are ``U/(b omega_theta)`` and frequencies
        ``omega/omega_theta``; otherwise m/s and Hz. A failed solve gives a row
        with ``error`` set and no numbers.
    """
    import time
    import warnings

    if methods is None:
        methods = {"typical-section": ("pk", "k", "ss", "ss-roger"),
                   "goland": ("pk", "k", "ss", "ss-roger"),
                   "bah-qhh": ("pk", "k", "ss", "ss-roger")}
    rows: list[dict[str, Any]] = []
    for case, meths in methods.items():
        problem = load_case(case)
        ref = problem.reference
        typical = problem.reference_frequency is not None
        for m in meths:
            t0 = time.perf_counter()
            base = {"case": case, "method": m, "source": ref.get("source", "")}
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    sol = run_flutter_case(problem, m)
            except Exception as exc:  # reported in the table, the demo goes on
                rows.append({**base, "kind": "flutter", "error": f"{type(exc).__name__}: {exc}"})
                continue
            dt = time.perf_counter() - t0
            pts: list[tuple[str, Any]] = [("flutter", sol.critical)]
            if typical:
                pts.append(("divergence", sol.divergence_points[0]
                            if sol.divergence_points else None))
            for kind, p in pts:
                row = {**base, "kind": kind, "elapsed_s": dt}
                if typical:
                    wt = float(problem.reference_frequency or 1.0)
                    bw = problem.semichord * wt
                    rv = ref["flutter_reduced_velocity"] if kind == "flutter" else \
                        ref["divergence_reduced_velocity"]
                    rf = ref["flutter_frequency_ratio"] if kind == "flutter" else 0.0
                    row.update(velocity_unit="U/(b w_theta)", frequency_unit="w/w_theta",
                               reference_velocity=rv, reference_frequency=rf)
                    if p is not None:
                        row.update(velocity=p.velocity / bw,
                                   frequency=2 * np.pi * p.frequency_hz / wt)
                else:
                    row.update(velocity_unit="m/s", frequency_unit="Hz",
                               reference_velocity=ref.get("flutter_velocity"),
                               reference_frequency=ref.get("flutter_frequency_hz"))
                    if p is not None:
                        row.update(velocity=p.velocity, frequency=p.frequency_hz)
                if p is None:
                    row["error"] = f"no {kind} below V_max = {sol.v_max:.6g}"
                else:
                    row.update(mode=p.mode, mechanism=p.mechanism)
                    for q in ("velocity", "frequency"):
                        r = row.get(f"reference_{q}")
                        row[f"error_{q}_pct"] = (100.0 * (row[q] - r) / r) if r else None
                rows.append(row)
    return rows
