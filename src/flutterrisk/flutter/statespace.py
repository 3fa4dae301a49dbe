"""State-space (time-domain) flutter solution with rational aerodynamics (METHOD.md [E3]).

With a rational approximation ``Q(s) = A0 + s A1 + s^2 A2 + s D (sI + R)^-1 E`` of the
generalised aerodynamic forces (:mod:`flutterrisk.aero.rfa`, ``s = p b / V``), the
aeroelastic equations become ``x' = A(q) x`` with ``x = {xi, xi', x_lag}``::

    Mbar = M - q (b/V)^2 A2,   Cbar = C - q (b/V) A1,   Kbar = K - q A0
    A = [[0, I, 0],
         [-Mbar^-1 Kbar, -Mbar^-1 Cbar, q Mbar^-1 D],
         [0, E, -(V/b) R]]

(``x_lag = (s I + R)^-1 s E xi`` in the Laplace domain, i.e.
``x_lag' = -(V/b) R x_lag + E xi'``). Every eigenvalue ``p`` of ``A`` satisfies
``det(p^2 M + p C + K - q Q(p b / V)) = 0`` exactly (tested).

Flutter is found by sweeping the speed at the problem's density (so the dynamic
pressure ``q = rho V^2 / 2``), tracking ``f = max Re(p)`` over the oscillatory
roots, bracketing its first sign change from - to + and refining the bracket by
golden section to a relative speed tolerance (algorithm in
:mod:`flutterrisk.flutter._ss_reference`). Divergence, a real root through zero,
happens exactly where ``det(K - q A0) = 0`` (``A x = 0`` forces ``xi' = 0``,
``x_lag = 0``), so it is solved directly as a generalised eigenproblem.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Literal

import numpy as np
import scipy.linalg

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.rfa import (
    STEADY_K,
    RationalApproximation,
    fit_minimum_state,
    fit_roger,
    single_blas_thread,
    with_single_blas_thread,
)
from flutterrisk.errors import InputError, TrackingWarning
from flutterrisk.flutter import _ss_reference as _ref
from flutterrisk.flutter._pk_numpy import aero_table, interp_q_reference
from flutterrisk.flutter.crossing import crossing_candidates, crossing_target, golden_max
from flutterrisk.flutter.mechanism import mechanism_label
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterPoint, FlutterSolution
from flutterrisk.flutter.tracking import mac_matrix, match_branches
from flutterrisk.modal import ModalModel

__all__ = [
    "auto_fit",
    "batch_flutter_speeds",
    "divergence_speeds",
    "dstate_dv",
    "fit_error_at",
    "fit_range",
    "fit_rfa",
    "solve_state_space",
    "state_eigen",
    "state_matrix",
]

LN2 = math.log(2.0)
#: Tracking steps are halved while the smallest MAC of a step is below this.
MAC_STEP = 0.8
#: Relative RMS fit error above which solve_state_space warns that its results are suspect
#: (the whole BAH Q_hh table, fitted to 3-16 %, gives flutter speeds up to 31 % off p-k;
#: fitted over k <= 0.2 with ``k_fit_max``, to <= 0.14 %, within 0.4 %).
FIT_WARN = 0.01
#: Eigenvalues with ``Im p`` below ``IM_TOL * omega_scale`` are treated as real roots.
IM_TOL = 1e-4
#: The automatic fit range (:func:`auto_fit`) is accepted when the fitted ``Q`` is within
#: this relative (Frobenius) error of the table at the flutter point's k. BAH's flutter is
#: flat (dg/dV = 8e-4 per m/s), so a small error there moves it far. Measured on
#: bah_plane_qhh.bdf subcase 2 (p-k 395.64 m/s), 4-lag fits: minimum state over k <= 1,
#: 0.64 % off the table at the flutter k, flutter 4.6 % low (377.3 m/s); over k <= 0.5,
#: 0.15 %, -0.77 %; over k <= 0.2, 0.022 %, -0.19 %; Roger over k <= 1, 0.091 %, -0.31 %.
FIT_TOL_AT_FLUTTER = 1e-3
#: The fit must reach this factor above the flutter point's reduced frequency.
FLUTTER_K_MARGIN = 1.5


# --------------------------------------------------------------------------- validation

def _check_rfa_model(rfa: RationalApproximation, model: ModalModel) -> None:
    if not isinstance(rfa, RationalApproximation):
        raise InputError(f"rfa must be a RationalApproximation, got {type(rfa).__name__}")
    if not isinstance(model, ModalModel):
        raise InputError(f"model must be a ModalModel, got {type(model).__name__}")
    if rfa.n_modes != model.n_modes:
        raise InputError(f"the RFA has {rfa.n_modes} modes but the structure has "
                         f"{model.n_modes}")


def _positive(name: str, value: object) -> float:
    try:
        x = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(x) or x <= 0:
        raise InputError(f"{name} must be finite and > 0, got {value!r}")
    return x


def _check_tol(tol: object) -> float:
    t = _positive("tol", tol)
    if t >= 0.5:
        raise InputError(f"tol is a relative speed tolerance and must be < 0.5, got {tol!r}")
    return t


def _speed_range(v_min: float | None, v_max: float | None, problem: FlutterProblem
                 ) -> tuple[float, float]:
    lo = float(problem.velocities[0]) if v_min is None else _positive("v_min", v_min)
    hi = float(problem.velocities[-1]) if v_max is None else _positive("v_max", v_max)
    if not lo < hi:
        raise InputError(f"v_min must be < v_max, got v_min={lo!r}, v_max={hi!r}")
    return lo, hi


def _check_steps(name: str, n: object) -> int:
    if not isinstance(n, int | np.integer) or int(n) < 2:
        raise InputError(f"{name} must be an integer >= 2, got {n!r}")
    return int(n)


# --------------------------------------------------------------------------- RFA choice

def fit_rfa(gaf: GAFTable, kind: str = "minimum-state", n_lags: int = 4, *,
            optimize: bool = True, k_fit_max: float | None = None) -> RationalApproximation:
    """Fit the rational approximation used by the state-space solver.

    Parameters
    ----------
    gaf : GAFTable
        Tabulated ``Q(ik)``.
    kind : {"minimum-state", "roger"}
        Approximation type.
    n_lags : int
        Lag states (minimum state) or lag terms (Roger), >= 1.
    optimize : bool
        Optimise the lag roots (default): Roger's roots by a bounded multi-start
        search; the minimum-state fit takes the optimised Roger roots and fits
        ``D, E`` by alternating least squares without per-entry normalisation.
    k_fit_max : float, optional
        Fit only the part of the table that covers ``[0, k_fit_max]``: its k up to
        the first tabulated k >= ``k_fit_max`` (default: the whole table); see
        :func:`fit_range` for a value derived from the modes and speeds of interest.
        The solver then trusts roots only within the fitted k range (see
        :func:`solve_state_space`), and the reported fit errors are those of the
        fitted range. Use it when the table reaches far beyond the reduced
        frequencies of the modes of interest: on the BAH Q_hh table (k to 10) the
        whole-table fits have 3-16 % RMS error and flutter speeds 3-31 % off p-k
        (or none), the fits over k <= 0.2 have <= 0.14 % and are within 0.4 %.

    Notes
    -----
    Each tabulated k gets the least-squares weight ``1 / ||Q(k)||_F`` (residuals
    scaled by ``||Q(k)||^-1/2``), halfway between absolute errors, which are
    dominated by the largest k where ``|Q| ~ k^2``, and purely relative ones.
    Measured flutter-speed errors against p-k with 2-6 optimised Roger lags:
    typical section (A3's 254-point table) -0.50 % to +0.08 %, Goland -0.36 % to
    +0.01 %. ``fit_error`` stays the unweighted relative RMS error of the (fitted
    part of the) table.

    With ``k_fit_max`` from :func:`fit_range` (measured, 2-6 lags, vs p-k): BAH Q_hh
    (modes 1-4 at >= 300 m/s, k <= 0.2) Roger -0.04 %..+0.01 %, minimum state
    -0.33 %..-0.28 %; Goland (modes 1-2 at >= 100 m/s, k <= 1.05) Roger
    -0.29 %..-0.01 %, minimum state -1.06 %..+0.06 %. On the whole BAH table
    (k to 10) the same fits are 3-16 % off the table and -31 %..+12 % off p-k.

    Returns
    -------
    RationalApproximation
    """
    gaf = _fit_table(gaf, k_fit_max)
    nrm = np.linalg.norm(gaf.matrices, axis=(1, 2))
    w = 1.0 / np.maximum(nrm, 1e-12 * max(float(nrm.max()), 1e-300))
    if kind in ("minimum-state", "ms", "min-state"):
        if not optimize:
            return fit_minimum_state(gaf, n_lags=n_lags, k_weight=w, normalize=False)
        # lag roots of the optimised Roger fit, then Karpel's alternating fit of D, E
        # (measured on Goland, 4 states: -1.4 % vs -3.8 % for a Nelder-Mead search on R
        # with per-entry normalisation, and 100x faster)
        roots = np.unique(fit_roger(gaf, n_lags=n_lags, optimize_lags=True, k_weight=w).r)
        if roots.size != n_lags:
            return fit_minimum_state(gaf, n_lags=n_lags, k_weight=w, normalize=False)
        return fit_minimum_state(gaf, r=roots, k_weight=w, normalize=False)
    if kind == "roger":
        return fit_roger(gaf, n_lags=n_lags, optimize_lags=optimize, k_weight=w)
    raise InputError(f"rfa must be 'minimum-state', 'roger' or a RationalApproximation, "
                     f"got {kind!r}")


def fit_range(model: ModalModel, semichord: float, v_min: float, modes: int | None = None,
              margin: float = 1.2) -> float:
    """Reduced frequency a fit must cover: ``margin * omega_j b / v_min``, largest over modes.

    Parameters
    ----------
    model : ModalModel
        Structure; its natural frequencies are used.
    semichord : float
        Reference semichord ``b`` [m or deck units].
    v_min : float
        Lowest speed of interest [m/s or deck units], > 0.
    modes : int, optional
        Only the first ``modes`` modes (ascending frequency) matter; default all.
    margin : float
        Factor >= 1 on the highest reduced frequency (default 1.2).

    Returns
    -------
    float
        ``k_fit_max`` for :func:`fit_rfa` / :func:`solve_state_space`. Roots of the
        modes considered stay below it at speeds >= ``v_min`` unless aerodynamics
        raise their frequency by more than ``margin``.
    """
    if not isinstance(model, ModalModel):
        raise InputError(f"model must be a ModalModel, got {type(model).__name__}")
    b = _positive("semichord", semichord)
    v = _positive("v_min", v_min)
    mg = _positive("margin", margin)
    if mg < 1:
        raise InputError(f"margin must be >= 1, got {margin!r}")
    w = np.sort(2 * np.pi * model.natural_frequencies())
    if modes is not None:
        if not isinstance(modes, int | np.integer) or not 1 <= int(modes) <= w.size:
            raise InputError(f"modes must be an integer in 1..{w.size}, got {modes!r}")
        w = w[:int(modes)]
    return float(mg * w[-1] * b / v)


def _fit_table(gaf: GAFTable, k_fit_max: float | None) -> GAFTable:
    """The part of ``gaf`` that covers ``[0, k_fit_max]``: its k up to the first k >= it.

    The whole table for None or a ``k_fit_max`` beyond the table.
    """
    if not isinstance(gaf, GAFTable):
        raise InputError(f"gaf must be a GAFTable, got {type(gaf).__name__}")
    if k_fit_max is None:
        return gaf
    kc = _positive("k_fit_max", k_fit_max)
    k = gaf.reduced_frequencies
    i_end = int(np.searchsorted(k, kc * (1 - 1e-9)))  # first k >= kc
    sel = np.arange(k.size) <= i_end
    if np.count_nonzero(sel) < 3:
        raise InputError(f"k_fit_max = {kc:.4g} keeps {np.count_nonzero(sel)} of the table's "
                         f"k values ({k[0]:.4g}..{k[-1]:.4g}); at least 3 are needed")
    if sel.all():
        return gaf
    return GAFTable(k[sel], gaf.matrices[sel], gaf.semichord, gaf.mach, gaf.name)


def fit_error_at(rfa: RationalApproximation, gaf: GAFTable, k: float) -> float:
    """Relative error of the fitted ``Q(ik)`` against the table at one reduced frequency.

    Parameters
    ----------
    rfa : RationalApproximation
        The fit.
    gaf : GAFTable
        The table it approximates (its whole k range, not only the fitted part).
    k : float
        Reduced frequency ``omega b / V`` [-], >= 0.

    Returns
    -------
    float
        ``||Q_fit(ik) - Q(ik)||_F / ||Q(ik)||_F`` with ``Q(ik)`` interpolated in the table
        as the p-k method reads it (natural spline of ``Q^R`` and ``Q^I / k``,
        :func:`flutterrisk.flutter._pk_numpy.aero_table`); NaN for a zero ``Q(ik)``.
    """
    kk = float(k)
    if not (np.isfinite(kk) and kk >= 0):
        raise InputError(f"k must be finite and >= 0, got {k!r}")
    aero = aero_table(gaf.reduced_frequencies, gaf.matrices, "spline")
    qr, qik = interp_q_reference(aero, kk)
    q = qr + 1j * kk * qik
    den = float(np.linalg.norm(q))
    if den == 0:
        return float("nan")
    return float(np.linalg.norm(rfa.evaluate(kk) - q)) / den


def auto_fit(problem: FlutterProblem, kind: str = "minimum-state", n_lags: int = 4, *,
             v_min: float | None = None, v_max: float | None = None, tol: float = 1e-3,
             n_sweep: int = 40) -> tuple[RationalApproximation, list[str]]:
    """The rational fit over the reduced frequencies the flutter search meets.

    The range starts at what the sweep meets, every mode's ``omega_j b / V`` over
    ``[v_min, v_max]`` (:func:`fit_range` of all modes at ``v_min``, x 1.2), and is
    narrowed while the fit is not accurate where it matters, at the flutter point:

    1. fit over ``[0, k_fit]`` (:func:`fit_rfa`) and run the automated sweep
       (:mod:`flutterrisk.flutter._ss_reference`);
    2. accept when it finds flutter at a reduced frequency ``k_F`` with
       ``FLUTTER_K_MARGIN k_F`` inside the fitted range and the fit's error at ``k_F``
       (:func:`fit_error_at`) at most :data:`FIT_TOL_AT_FLUTTER`;
    3. otherwise halve ``k_fit`` (the fit then covers every mode at twice the speed),
       never below ``FLUTTER_K_MARGIN k_F`` of a flutter point found, and repeat while
       the table keeps at least 3 k values in the range.

    A single rational function of a few lags cannot follow a table over decades of k
    (BAH: 0.001 ... 10, 3-16 % RMS), and its errors at large k spoil it at the flutter
    k (~0.1); the roots that a narrowed fit leaves outside its range (high modes at low
    speed, k above the fit) are not counted as flutter and are named in the solution's
    warnings (:func:`solve_state_space`). Without flutter in any range, the narrowest
    fit is returned. Measured on bah_plane_qhh.bdf subcase 2 (30 ... 450 m/s, every mode
    at 30 m/s: k <= 11, the whole table), 4 lags: minimum state no flutter over the whole
    table, then fit ranges k <= 6, 3, 1.5, 1, 0.5 off the table at their flutter k by
    6.7 ... 0.15 %, accepted at k <= 0.2 (0.022 %): 394.87 m/s, 3.175 Hz (p-k 395.64,
    NASTRAN 394.0), 1.4 s in all; Roger accepted at k <= 1 (0.091 %): 394.40 m/s.

    Parameters
    ----------
    problem : FlutterProblem
        Structure, table, density, speeds.
    kind, n_lags :
        As :func:`fit_rfa`.
    v_min, v_max, tol, n_sweep :
        The sweep's speed range [m/s or deck units], relative speed tolerance and
        steps, as :func:`solve_state_space`.

    Returns
    -------
    rfa : RationalApproximation
        The accepted (or last) fit; ``rfa.reduced_frequencies[-1]`` is its range.
    notes : list of str
        One line per range tried, for the solution's warnings.
    """
    lo, hi = _speed_range(v_min, v_max, problem)
    t = _check_tol(tol)
    gaf = problem.gaf
    k_tab = gaf.reduced_frequencies
    model = problem.model
    b = gaf.semichord
    has_elastic = bool(np.any(model.natural_frequencies() > 0))
    k_fit = fit_range(model, b, lo) if has_elastic else float(k_tab[-1])
    notes: list[str] = []
    best: tuple[float, RationalApproximation] | None = None
    fit: RationalApproximation | None = None
    last_top = -1.0
    while True:
        top_i = min(int(np.searchsorted(k_tab, k_fit * (1 - 1e-9))), k_tab.size - 1)
        if top_i < 2:
            break
        top = float(k_tab[top_i])
        if top != last_top:
            last_top = top
            fit = fit_rfa(gaf, kind, n_lags, k_fit_max=None if top_i == k_tab.size - 1
                          else top)
            vf, f_hz, _, status, _ = _ref.solve_one(
                model.mass, model.stiffness, model.damping_matrix, fit.a0, fit.a1, fit.a2,
                fit.d, fit.e, fit.r, problem.density, b, lo, hi, t, n_sweep,
                _k_limit(fit), _k_low(fit))
            if status == _ref.STATUS_FLUTTER and np.isfinite(f_hz):
                k_f = 2 * math.pi * f_hz * b / vf
                err = fit_error_at(fit, gaf, k_f)
                notes.append(f"RFA fit over k <= {top:.4g}: flutter at V={vf:.6g}, k={k_f:.4g},"
                             f" fit error there {100 * err:.2g} %")
                if err <= FIT_TOL_AT_FLUTTER and FLUTTER_K_MARGIN * k_f <= top * (1 + 1e-9):
                    return fit, notes
                if best is None or err < best[0]:
                    best = (err, fit)
                k_next = max(0.5 * k_fit, FLUTTER_K_MARGIN * k_f)
            else:
                notes.append(f"RFA fit over k <= {top:.4g}: no flutter in "
                             f"[{lo:.6g}, {hi:.6g}]")
                k_next = 0.5 * k_fit
        else:
            k_next = 0.5 * k_fit
        if k_next >= k_fit * (1 - 1e-9):
            break
        k_fit = k_next
    if best is not None:
        notes.append(f"no RFA fit range reached a fit error <= {100 * FIT_TOL_AT_FLUTTER:.2g} "
                     f"% at the flutter k: the most accurate one kept, compare with p-k")
        return best[1], notes
    if fit is None:
        fit = fit_rfa(gaf, kind, n_lags)
    return fit, notes


def _check_kind_lags(rfa: object, n_lags: object) -> None:
    if not isinstance(n_lags, int | np.integer) or int(n_lags) < 1:
        raise InputError(f"n_lags must be an integer >= 1, got {n_lags!r}")
    if not isinstance(rfa, str):
        raise InputError(f"rfa must be a kind name or a RationalApproximation, got {rfa!r}")


def _resolve_rfa(problem: FlutterProblem, rfa: str | RationalApproximation, n_lags: int,
                 k_fit_max: float | None = None) -> RationalApproximation:
    if isinstance(rfa, RationalApproximation):
        _check_rfa_model(rfa, problem.model)
        if not math.isclose(rfa.semichord, problem.semichord, rel_tol=1e-9):
            raise InputError(f"the RFA's semichord {rfa.semichord!r} differs from the "
                             f"problem's {problem.semichord!r}")
        return rfa
    _check_kind_lags(rfa, n_lags)
    return fit_rfa(problem.gaf, rfa, int(n_lags), k_fit_max=k_fit_max)


# --------------------------------------------------------------------------- state matrix

def state_matrix(rfa: RationalApproximation, model: ModalModel, density: float,
                 velocity: float) -> np.ndarray:
    """State matrix ``A`` of [E3] at one flight condition.

    Parameters
    ----------
    rfa : RationalApproximation
        Rational aerodynamics (``n`` modes, ``n_lag_states`` lags).
    model : ModalModel
        ``M, C, K``.
    density : float
        Air density [kg/m^3 or deck units], > 0.
    velocity : float
        True airspeed [m/s or deck units], > 0.

    Returns
    -------
    (2 n + n_lag_states, 2 n + n_lag_states) ndarray
        ``x' = A x`` with ``x = {xi, xi', x_lag}``; eigenvalues ``p`` in [1/s].

    Raises
    ------
    InputError
        Mismatched sizes, non-positive density or speed, singular ``Mbar``.
    """
    _check_rfa_model(rfa, model)
    rho = _positive("density", density)
    v = _positive("velocity", velocity)
    blocks = _blocks(rfa, model, rho)
    return _ref.assemble(*blocks, rfa.e, rfa.r, rho, rfa.semichord, v)


def _blocks(rfa: RationalApproximation, model: ModalModel, rho: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    try:
        return _ref.prepare(model.mass, model.stiffness, model.damping_matrix, rfa.a0,
                            rfa.a1, rfa.a2, rfa.d, rho, rfa.semichord)
    except np.linalg.LinAlgError:
        raise InputError("Mbar = M - (rho b^2/2) A2 is singular: the apparent-mass term "
                         "cancels the structural mass (check units of density and Q)"
                         ) from None


def state_eigen(rfa: RationalApproximation, model: ModalModel, density: float,
                velocity: float) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues ``p`` [1/s] and right eigenvectors (columns) of ``A``.

    Parameters
    ----------
    rfa : RationalApproximation
        The aerodynamics.
    model : ModalModel
        Generalised structure.
    density, velocity : float
        The flight condition.

    Returns
    -------
    p : ndarray
        The eigenvalues of the state matrix ``A(q)``.
    vectors : ndarray
        Its right eigenvectors (columns).
    """
    lam, vec = np.linalg.eig(state_matrix(rfa, model, density, velocity))
    return lam, vec


# --------------------------------------------------------------------------- divergence

def divergence_speeds(rfa: RationalApproximation, model: ModalModel, density: float
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Static divergence speeds from ``det(K - q A0) = 0``.

    Parameters
    ----------
    rfa : RationalApproximation
        The aerodynamics (its ``A0``).
    model : ModalModel
        Generalised structure (its ``K``).
    density : float
        Air density.

    Returns
    -------
    speeds : ndarray
        Ascending divergence speeds ``sqrt(2 q / rho)`` of the real positive
        eigenvalues ``q`` of ``(K, A0)``.
    shapes : (n, m) ndarray
        The corresponding static shapes (columns).
    """
    _check_rfa_model(rfa, model)
    rho = _positive("density", density)
    kk = model.stiffness
    lam, vec = scipy.linalg.eig(kk, rfa.a0)
    scale = max(float(np.max(np.abs(np.diag(kk)))), 1e-300) / max(
        float(np.max(np.abs(rfa.a0))), 1e-300)
    ok = (np.isfinite(lam) & (np.abs(lam.imag) <= 1e-8 * np.abs(lam))
          & (lam.real > 1e-9 * scale))
    idx = np.flatnonzero(ok)
    order = idx[np.argsort(lam.real[idx])]
    return np.sqrt(2.0 * lam.real[order] / rho), np.real(vec[:, order])


# --------------------------------------------------------------------------- tracking

def _omega_scale(model: ModalModel) -> float:
    w = 2 * np.pi * model.natural_frequencies()
    el = w[w > 1e-6 * max(float(w.max()), 1e-300)]
    return float(el.mean()) if el.size else 1.0


def _candidates(lam: np.ndarray, vec: np.ndarray, n: int, im_tol: float
                ) -> tuple[np.ndarray, np.ndarray]:
    keep = lam.imag >= -im_tol
    return lam[keep], vec[:n, keep]


class _Tracker:
    """MAC continuation of the ``n`` structural branches of ``A(V)``."""

    def __init__(self, rfa: RationalApproximation, model: ModalModel, rho: float) -> None:
        self.rfa = rfa
        self.model = model
        self.rho = rho
        self.n = model.n_modes
        self.blocks = _blocks(rfa, model, rho)
        self.wscale = _omega_scale(model)
        self.im_tol = IM_TOL * self.wscale
        self.messages: list[str] = []

    def eig(self, v: float) -> tuple[np.ndarray, np.ndarray]:
        a = _ref.assemble(*self.blocks, self.rfa.e, self.rfa.r, self.rho,
                          self.rfa.semichord, v)
        return np.linalg.eig(a)

    def start(self, v0: float) -> tuple[np.ndarray, np.ndarray]:
        """Branch eigenvalues and xi-vectors at ``v0`` by continuation from ``v0 / 50``."""
        w2, phi = scipy.linalg.eigh(self.model.stiffness, self.model.mass)
        p0 = 1j * np.sqrt(np.clip(w2, 0.0, None))
        v_s = v0 / 50.0
        lam, vec = self.eig(v_s)
        cl, cv = _candidates(lam, vec, self.n, self.im_tol)
        perm, _ = match_branches(phi.astype(complex), cv, p0, cl)
        p, x = cl[perm], cv[:, perm]
        return self.advance(v_s, p, x, v0)

    def advance(self, v_from: float, p: np.ndarray, x: np.ndarray, v_to: float
                ) -> tuple[np.ndarray, np.ndarray]:
        """Continue branches from ``v_from`` to ``v_to`` with adaptive sub-steps."""
        v = v_from
        h = v_to - v_from
        min_h = 1e-6 * max(abs(v_to), abs(v_from))
        while v != v_to:
            vt = v_to if abs(v_to - v) <= abs(h) else v + h
            lam, vec = self.eig(vt)
            cl, cv = _candidates(lam, vec, self.n, self.im_tol)
            if cl.size < self.n:
                cl, cv = lam, vec[:self.n]
            perm, mac = match_branches(x, cv, p, cl)
            if mac.min() < MAC_STEP and abs(vt - v) > min_h:
                h = 0.5 * (vt - v)
                continue
            if mac.min() < MAC_STEP:
                self.messages.append(f"ambiguous tracking (MAC {mac.min():.2f}) at V={vt:.6g}")
            p, x = cl[perm], cv[:, perm]
            v = vt
            h = 2.0 * h
        return p, x


def _k_limit(rfa: RationalApproximation) -> float:
    """Largest reduced frequency trusted: the fitted table's k_max x 1.01 (inf if unknown)."""
    kf = rfa.reduced_frequencies
    return float(kf[-1]) * 1.01 if kf.size and kf[-1] > 0 else np.inf


def _k_low(rfa: RationalApproximation) -> float:
    """Smallest reduced frequency trusted: the fit's smallest unsteady k x 0.99 (0 if unknown).

    The smallest k above :data:`~flutterrisk.aero.rfa.STEADY_K` (a table point at
    k <= STEADY_K is the steady one). Oscillatory roots below it (near-real roots of
    rigid-body modes) depend only on how the fit bridges the table's gap between the
    steady point and the first unsteady k, and are not counted as flutter.
    """
    kf = rfa.reduced_frequencies
    kp = kf[kf > STEADY_K] if kf.size else kf
    return float(kp[0]) * 0.99 if kp.size else 0.0


def _damping_frequency(p: complex, v: float, b: float, im_tol: float) -> tuple[float, float]:
    if abs(p.imag) > im_tol:
        return 2.0 * p.real / abs(p.imag), abs(p.imag) / (2.0 * math.pi)
    return 2.0 * b * p.real / (v * LN2), 0.0


def _eig_derivative_v(rfa: RationalApproximation, model: ModalModel, rho: float, v: float,
                      lam: complex, right: np.ndarray, left: np.ndarray) -> complex:
    """``d p / d V`` of a simple eigenvalue at fixed density (analytic ``dA/dV``)."""
    da = dstate_dv(rfa, model, rho, v)
    return complex(left.conj() @ da @ right / (left.conj() @ right))


def dstate_dv(rfa: RationalApproximation, model: ModalModel, rho: float, v: float
              ) -> np.ndarray:
    """``dA/dV`` of the state matrix ([E3], :func:`state_matrix`) at fixed density.

    ``Mbar`` is speed-independent, so only ``Kbar`` (``-rho V A0``), ``Cbar``
    (``-(rho b / 2) A1``), ``q D`` and the lag block change.

    Parameters
    ----------
    rfa : RationalApproximation
        Rational aerodynamics (``n`` modes, ``n_lag_states`` lags).
    model : ModalModel
        ``M, C, K``.
    rho : float
        Air density [kg/m^3 or deck units].
    v : float
        True airspeed [m/s or deck units].

    Returns
    -------
    (2 n + n_lag_states, 2 n + n_lag_states) ndarray
        ``dA/dV`` [1/(deck length unit)].
    """
    n = model.n_modes
    nl = rfa.n_lag_states
    b = rfa.semichord
    mbar = model.mass - 0.5 * rho * b * b * rfa.a2
    minv = np.linalg.inv(mbar)
    da = np.zeros((2 * n + nl, 2 * n + nl))
    da[n:2 * n, :n] = rho * v * (minv @ rfa.a0)
    da[n:2 * n, n:2 * n] = 0.5 * rho * b * (minv @ rfa.a1)
    da[n:2 * n, 2 * n:] = rho * v * (minv @ rfa.d)
    da[2 * n:, 2 * n:] = -np.diag(rfa.r) / b
    return da


def _left_vector(a: np.ndarray, lam: complex) -> np.ndarray:
    """Left eigenvector ``y`` (``y^H A = lam y^H``) of the eigenvalue nearest ``lam``."""
    mu, yl = scipy.linalg.eig(a.T.conj())
    i = int(np.argmin(np.abs(mu - np.conj(lam))))
    return yl[:, i]


def _point_at(problem: FlutterProblem, rfa: RationalApproximation, tracker: _Tracker,
              v: float, p: complex, xi: np.ndarray, branch: int, kind: str
              ) -> FlutterPoint:
    model = problem.model
    b = rfa.semichord
    rho = problem.density
    label, part = mechanism_label(xi, model)
    a = _ref.assemble(*tracker.blocks, rfa.e, rfa.r, rho, b, v)
    lam, vec = np.linalg.eig(a)
    i = int(np.argmin(np.abs(lam - p)))
    slope = float("nan")
    if kind == "flutter" and abs(lam[i].imag) > 0:
        try:
            dp = _eig_derivative_v(rfa, model, rho, v, lam[i], vec[:, i], _left_vector(a, lam[i]))
            slope = 2.0 * (dp.real * lam[i].imag - lam[i].real * dp.imag) / lam[i].imag ** 2
        except (np.linalg.LinAlgError, ZeroDivisionError):
            slope = float("nan")
    omega = abs(p.imag) if kind == "flutter" else 0.0
    rv = None
    if problem.reference_frequency:
        rv = v / (b * float(problem.reference_frequency))
    return FlutterPoint(
        velocity=float(v), frequency_hz=omega / (2 * math.pi), density=rho,
        mach=problem.mach, mode=int(branch) + 1, mechanism=label,
        kind=kind,  # type: ignore[arg-type]
        reduced_frequency=omega * b / v, dynamic_pressure=0.5 * rho * v * v,
        damping_slope=slope, participation=part, reduced_velocity=rv)


# --------------------------------------------------------------------------- solve

@with_single_blas_thread
def solve_state_space(
    problem: FlutterProblem,
    *,
    rfa: Literal["minimum-state", "roger"] | RationalApproximation = "minimum-state",
    n_lags: int = 4,
    tol: float = 1e-3,
    v_min: float | None = None,
    v_max: float | None = None,
    n_sweep: int | None = None,
    k_fit_max: float | None = None,
) -> FlutterSolution:
    """Flutter by the state-space method with rational aerodynamics.

    Parameters
    ----------
    problem : FlutterProblem
        Structure, ``Q(ik)`` table, density and the V-g table speeds.
    rfa : {"minimum-state", "roger"} or RationalApproximation
        Fit type (fitted here with optimised lag roots, see :func:`fit_rfa`), or a
        ready fit of ``problem.gaf``.
    n_lags : int
        Lag states (minimum state) or lag terms (Roger) when fitting here.
    tol : float
        Relative tolerance of the refined flutter speed (golden section).
    v_min, v_max : float, optional
        Speed range of the automated sweep [m/s or deck units]; default the
        problem's first and last velocity.
    n_sweep : int, optional
        Number of maximum-size sweep steps over ``[v_min, v_max]`` (default 40); the
        steps shrink adaptively where ``f`` rises toward zero.
    k_fit_max : float, optional
        When fitting here, fit only the table's k <= ``k_fit_max`` (see
        :func:`fit_rfa` and :func:`fit_range`). By default (None) the range is chosen
        from the problem by :func:`auto_fit`: the reduced frequencies the sweep meets,
        narrowed until the fit is accurate at the flutter point's k (each range tried
        is listed in ``warnings``). Roots count as flutter only between the smallest
        unsteady and the largest fitted k (x 0.99, x 1.01); unstable branches outside
        are listed in ``warnings``.

    Returns
    -------
    FlutterSolution
        ``method`` ``"ss-minimum-state"`` or ``"ss-roger"``; ``fit_error`` is the RFA's
        relative RMS error, ``fit_k_max`` its range and ``fit_error_at_flutter`` its
        error at the critical point's k (:func:`fit_error_at`); the V-g table at the
        problem velocities has branches tracked by MAC of the structural part of the
        eigenvectors (numbered by in-vacuo mode); ``points`` holds the automated
        flutter point (first crossing), further branch crossings seen in the table and
        divergence speeds within ``[v_min, v_max]``. Crossings follow
        :mod:`flutterrisk.flutter.crossing`: a tracked branch whose tabulated damping
        humps up to within ``HUMP_TOL`` of zero has its peak refined by golden section
        (the state-space eigenproblem re-solved at intermediate speeds) before the
        call, and such a crossing, or a sign change whose branch turns back at the
        next speed, is ``soft`` with its ``peak_damping``.

    Raises
    ------
    InputError
        Bad options (``n_lags < 1``, ``v_min >= v_max``, ``tol``) or a bad RFA.
    """
    if not isinstance(problem, FlutterProblem):
        raise InputError(f"problem must be a FlutterProblem, got {type(problem).__name__}")
    tol = _check_tol(tol)
    lo, hi = _speed_range(v_min, v_max, problem)
    n_steps = 40 if n_sweep is None else _check_steps("n_sweep", n_sweep)
    if k_fit_max is None and not isinstance(rfa, RationalApproximation):
        _check_kind_lags(rfa, n_lags)
        fit, fit_notes = auto_fit(problem, str(rfa), int(n_lags), v_min=lo, v_max=hi,
                                  tol=tol, n_sweep=n_steps)
    else:
        fit = _resolve_rfa(problem, rfa, n_lags, k_fit_max)
        fit_notes = []
    model = problem.model
    rho = problem.density
    b = fit.semichord
    tracker = _Tracker(fit, model, rho)
    msgs: list[str] = list(fit_notes)
    if fit.fit_error > FIT_WARN:
        msgs.append(f"RFA fit error {100 * fit.fit_error:.2g} % (max {100 * fit.max_error:.2g} % "
                    f"at one k) exceeds {100 * FIT_WARN:.0f} %: state-space results may be "
                    "inaccurate, compare with p-k")

    # automated flutter point (same algorithm as the batch kernel)
    k_lim = _k_limit(fit)
    k_low = _k_low(fit)
    vf, f_crit, _, status, sweep_peak = _ref.solve_one(
        model.mass, model.stiffness, model.damping_matrix, fit.a0, fit.a1, fit.a2, fit.d,
        fit.e, fit.r, rho, b, lo, hi, tol, n_steps, k_lim, k_low)
    if status == _ref.STATUS_FAILED:
        raise InputError("the state-space eigenvalues are not finite; check M, K, C and Q")
    if status == _ref.STATUS_UNSTABLE_AT_VMIN:
        msgs.append(f"unstable already at v_min = {lo:.6g}: the flutter speed is below the "
                    "sweep range")

    # V-g table by MAC tracking
    vel = problem.velocities
    extra = [float(vf)] if status in (_ref.STATUS_FLUTTER,) else []
    states = _tracked_states(tracker, np.unique(np.concatenate([vel, extra])))
    eig, vecs, damp, freq = _vg_table(tracker, states, vel, model.n_modes, b)

    points: list[FlutterPoint] = []
    if status == _ref.STATUS_FLUTTER:
        points.append(_sweep_point(problem, fit, tracker, states, float(vf), f_crit,
                                   sweep_peak, k_low, k_lim))
    # every crossing of a tracked branch in the table by the one rule (crossing.py)
    points = _table_crossings(problem, fit, tracker, states, vel, damp, freq, points,
                              lo, hi, tol, k_low, k_lim, msgs)
    points += _ss_divergence_points(problem, fit, lo, hi)
    points.sort(key=lambda pt: pt.velocity)
    _note_unfitted_instability(vel, damp, freq, b, k_low, k_lim, msgs)
    crit = next((pt for pt in points if pt.kind == "flutter"), None)
    err_f = None
    if crit is not None:
        err_f = fit_error_at(fit, problem.gaf, crit.reduced_frequency)
        if err_f > FIT_WARN:
            msgs.append(f"the RFA is {100 * err_f:.2g} % off the table at the flutter "
                        f"k={crit.reduced_frequency:.4g} (> {100 * FIT_WARN:.0f} %): the "
                        "flutter speed may be off, compare with p-k")
    msgs.extend(tracker.messages)
    for m in tracker.messages:
        warnings.warn(m, TrackingWarning, stacklevel=3)
    return FlutterSolution(
        method=f"ss-{fit.kind}", velocities=vel.copy(), density=rho, mach=problem.mach,
        damping=damp, frequency_hz=freq, eigenvalues=eig, points=points, v_max=hi,
        eigenvectors=vecs, warnings=msgs, fit_error=float(fit.fit_error),
        fit_k_max=float(fit.reduced_frequencies[-1]) if fit.reduced_frequencies.size
        else None, fit_error_at_flutter=err_f,
        mode_names=model.names, semichord=problem.semichord)


def _tracked_states(tracker: _Tracker, speeds: np.ndarray
                    ) -> dict[float, tuple[np.ndarray, np.ndarray]]:
    """Roots and structural eigenvectors at every (ascending) speed, tracked by MAC from
    the first."""
    p, x = tracker.start(float(speeds[0]))
    states: dict[float, tuple[np.ndarray, np.ndarray]] = {float(speeds[0]): (p, x)}
    v_prev = float(speeds[0])
    for v in speeds[1:]:
        p, x = tracker.advance(v_prev, p, x, float(v))
        states[float(v)] = (p, x)
        v_prev = float(v)
    return states


def _vg_table(tracker: _Tracker, states: dict[float, tuple[np.ndarray, np.ndarray]],
              vel: np.ndarray, n: int, b: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The V-g table at the problem speeds: eigenvalues (n, nv), eigenvectors
    (n, n, nv), damping and frequency [Hz] (n, nv)."""
    nv = vel.size
    eig = np.empty((n, nv), dtype=complex)
    vecs = np.empty((n, n, nv), dtype=complex)
    damp = np.empty((n, nv))
    freq = np.empty((n, nv))
    for iv, v in enumerate(vel):
        pv, xv = states[float(v)]
        eig[:, iv] = pv
        vecs[:, :, iv] = xv.T
        for j in range(n):
            damp[j, iv], freq[j, iv] = _damping_frequency(complex(pv[j]), float(v), b,
                                                           tracker.im_tol)
    return eig, vecs, damp, freq


def _sweep_point(problem: FlutterProblem, fit: RationalApproximation, tracker: _Tracker,
                 states: dict[float, tuple[np.ndarray, np.ndarray]], vf: float,
                 f_crit: float, sweep_peak: float, k_low: float,
                 k_lim: float) -> FlutterPoint:
    """The sweep's flutter point: the critical root itself (same selection as the sweep),
    its branch by MAC against the tracked branches at the same speed; soft when the
    sweep found a peak."""
    n = problem.model.n_modes
    b = fit.semichord
    pv, xv = states[vf]
    lam, vec = tracker.eig(vf)
    osc = np.flatnonzero((lam.imag > max(tracker.im_tol, k_low * vf / b))
                         & (lam.imag * b / vf <= k_lim))
    if osc.size and np.isfinite(f_crit):
        # the sweep's critical root (neutral here: pick it by its frequency, not by
        # the largest real part, which round-off flicker of uncoupled modes may win)
        ic = int(osc[np.argmin(np.abs(lam[osc] - 2j * np.pi * f_crit))])
        pc, xc = complex(lam[ic]), vec[:n, ic]
        j = int(np.argmax(mac_matrix(xv, xc[:, None])[:, 0]))
    else:
        j = int(np.argmax(pv.real / np.maximum(np.abs(pv), 1e-300)))
        pc, xc = complex(pv[j]), xv[:, j]
    pt = _point_at(problem, fit, tracker, vf, pc, xc, j, "flutter")
    if np.isfinite(sweep_peak):     # soft by the sweep's own reading of the rule
        pt = dataclasses.replace(pt, soft=True, peak_damping=float(sweep_peak))
    return pt


def _ss_divergence_points(problem: FlutterProblem, fit: RationalApproximation, lo: float,
                          hi: float) -> list[FlutterPoint]:
    """Static divergence speeds of the fit within ``[lo, hi]``, each named by its
    largest modal participation."""
    model = problem.model
    rho = problem.density
    b = fit.semichord
    points: list[FlutterPoint] = []
    dv, shapes = divergence_speeds(fit, model, rho)
    for k, vd in enumerate(dv):
        if lo <= vd <= hi:
            xi = shapes[:, k].astype(complex)
            label, part = mechanism_label(xi, model)
            j = int(np.argmax(part))
            points.append(FlutterPoint(
                velocity=float(vd), frequency_hz=0.0, density=rho, mach=problem.mach,
                mode=j + 1, mechanism=label, kind="divergence", reduced_frequency=0.0,
                dynamic_pressure=0.5 * rho * vd * vd, participation=part,
                reduced_velocity=(vd / (b * problem.reference_frequency)
                                  if problem.reference_frequency else None)))
    return points


def _note_unfitted_instability(vel: np.ndarray, damp: np.ndarray, freq: np.ndarray,
                               b: float, k_low: float, k_lim: float,
                               msgs: list[str]) -> None:
    """Note in ``msgs`` every branch unstable in the table at a k outside the fitted
    range (above k_lim, or at or below k_low): not counted as flutter."""
    for j in range(damp.shape[0]):
        kj = 2 * np.pi * freq[j] * b / vel
        unstable = damp[j] > 2 * _ref.ZETA_TOL  # not round-off flicker (as the sweep)
        bad = np.flatnonzero(unstable & (kj > k_lim))
        if bad.size:
            msgs.append(f"branch {j + 1} is unstable at V={vel[bad[0]]:.6g} with k="
                        f"{kj[bad[0]]:.4g} above the fitted table (k_max="
                        f"{k_lim / 1.01:.4g}): RFA extrapolation, not counted as flutter")
        low = np.flatnonzero(unstable & (freq[j] > 0) & (kj <= k_low))
        if low.size:
            msgs.append(f"branch {j + 1} is unstable at V={vel[low[0]]:.6g} with k="
                        f"{kj[low[0]]:.4g} below the first unsteady k of the fit ("
                        f"{k_low / 0.99:.4g}): not counted as flutter")


def _table_crossings(problem: FlutterProblem, fit: RationalApproximation, tracker: _Tracker,
                     states: dict[float, tuple[np.ndarray, np.ndarray]], vel: np.ndarray,
                     damp: np.ndarray, freq: np.ndarray, points: list[FlutterPoint],
                     lo: float, hi: float, tol: float, k_low: float, k_lim: float,
                     msgs: list[str]) -> list[FlutterPoint]:
    """The automated point plus every table crossing by :mod:`.crossing`'s rule.

    ``points`` holds the sweep's point (if any). Candidates
    (:func:`~flutterrisk.flutter.crossing.crossing_candidates` on the tracked V-g table)
    are kept within ``[lo, hi]`` and the fitted k range. A hump, or a sign change whose
    branch turns back at the next speed, has its peak refined by
    :func:`~flutterrisk.flutter.crossing.golden_max` on the branch's ``g(V)`` (branches
    continued from the table speed below by MAC, :class:`_Tracker`); a hump crosses when
    its refined peak does, the crossing is then bracketed on ``[V_lo, V*]``. A table
    crossing on the sweep point's branch and interval is the sweep point (made soft
    when the rule says so).
    """
    b = fit.semichord
    out = list(points)
    sweep = out[0] if out and out[0].kind == "flutter" else None

    def k_ok(j: int, i: int) -> bool:
        return bool(k_low < 2 * np.pi * freq[j, i] * b / float(vel[i]) <= k_lim)

    def peak(j: int, va: float, vb: float) -> tuple[float, float]:
        pa, xa = states[va]

        def g(v: float) -> float:
            pv, _ = tracker.advance(va, pa, xa, v)
            return _damping_frequency(complex(pv[j]), v, b, tracker.im_tol)[0]

        return golden_max(g, va, vb)

    for c in crossing_candidates(vel, damp, freq):
        j = c.branch
        va, vb = float(vel[c.lo]), float(vel[c.hi])
        if vb < lo or va > hi or not (k_ok(j, c.lo) and k_ok(j, c.hi)):
            continue
        soft, g_peak, v_hi = False, float("nan"), vb
        if c.kind == "hump":
            v_star, g_peak = peak(j, va, vb)
            soft = True
            if crossing_target(float(damp[j, c.lo]), g_peak) is None:
                msgs.append(f"branch {j + 1}: damping peaks at g={g_peak:.3g} at "
                            f"V={v_star:.6g} (refined hump between {va:.6g} and {vb:.6g}): "
                            "no crossing")
                continue
            v_hi = v_star
        elif c.turn >= 0:
            _, g_peak = peak(j, va, float(vel[c.turn]))
            g_peak = max(g_peak, float(damp[j, c.hi]))
            soft = True
        if sweep is not None and sweep.mode == j + 1 and va <= sweep.velocity <= v_hi:
            if soft:
                out[0] = dataclasses.replace(sweep, soft=True, peak_damping=g_peak)
            continue
        vc, pc, xc = _refine_branch(tracker, states[va], j, va, v_hi, tol)
        pt = _point_at(problem, fit, tracker, vc, pc, xc, j, "flutter")
        out.append(dataclasses.replace(pt, soft=soft, peak_damping=g_peak) if soft else pt)
    out.sort(key=lambda pt: pt.velocity)
    return out


def _refine_branch(tracker: _Tracker, state_a: tuple[np.ndarray, np.ndarray], j: int,
                   va: float, vb: float, tol: float) -> tuple[float, complex, np.ndarray]:
    """Golden-section bracket reduction of ``Re p_j(V)`` on one tracked branch."""
    pa, xa = state_a
    lo, hi = va, vb
    flo = float(pa[j].real)
    p_hi, _ = tracker.advance(va, pa, xa, vb)
    fhi = float(p_hi[j].real)
    p_lo, x_lo = pa, xa
    while hi - lo > tol * lo:
        w = hi - lo
        xv = lo + _ref.GOLDEN * w if -flo < fhi else hi - _ref.GOLDEN * w
        pt, xt = tracker.advance(lo, p_lo, x_lo, xv)
        if pt[j].real >= 0:
            hi, fhi = xv, float(pt[j].real)
        else:
            lo, flo, p_lo, x_lo = xv, float(pt[j].real), pt, xt
    vc = lo + (hi - lo) * (-flo) / (fhi - flo) if fhi > flo else hi
    pc, xc = tracker.advance(lo, p_lo, x_lo, vc)
    return vc, complex(pc[j]), xc[:, j]


# --------------------------------------------------------------------------- batch

def batch_flutter_speeds(
    rfa: RationalApproximation,
    masses: np.ndarray,
    stiffnesses: np.ndarray,
    dampings: np.ndarray | None,
    density: float,
    v_min: float,
    v_max: float,
    *,
    tol: float = 1e-3,
    n_steps: int = 40,
    parallel: bool = False,
    peaks: bool = False,
) -> tuple[np.ndarray, ...]:
    """Flutter speeds of many structural variants with shared rational aerodynamics.

    One numba kernel (:mod:`flutterrisk.flutter._ss_kernels`) runs the automated
    sweep + golden-section refinement of :func:`solve_state_space` for every variant
    without Python overhead per case. Roots above the RFA's fitted k range are not
    counted (see :mod:`flutterrisk.flutter._ss_reference`).

    Parameters
    ----------
    rfa : RationalApproximation
        Shared aerodynamics.
    masses, stiffnesses : (nb, n, n) array_like
        Generalised mass and stiffness of each variant.
    dampings : (nb, n, n) array_like or None
        Generalised damping of each variant (zero if None).
    density : float
        Air density [kg/m^3 or deck units].
    v_min, v_max : float
        Sweep range [m/s or deck units], ``0 < v_min < v_max``.
    tol : float
        Relative tolerance of the refined speed.
    n_steps : int
        Maximum-size sweep steps over the range (>= 2).
    parallel : bool
        Spread the variants over numba threads (``prange``).
    peaks : bool
        Also return the peak damping of soft crossings (fifth array).

    Returns
    -------
    speeds : (nb,) ndarray
        Flutter speeds; ``inf`` for no flutter below ``v_max``; ``v_min`` when already
        unstable there; NaN on numerical failure (see ``status``).
    freqs_hz : (nb,) ndarray
        Flutter frequencies [Hz] (NaN without flutter).
    branch : (nb,) ndarray of int
        1-based branch of the unstable root, numbered by ascending frequency at
        ``v_min`` (0 without flutter).
    status : (nb,) ndarray of int
        0 flutter, 1 no flutter below ``v_max``, 2 unstable at ``v_min``, 3 failure.
    peak_damping : (nb,) ndarray
        Only with ``peaks=True``: the refined peak ``g`` of a soft crossing (the rule
        of :mod:`flutterrisk.flutter.crossing` on the sweep's least stable root, see
        :mod:`flutterrisk.flutter._ss_reference`), NaN for a hard one or none; a
        variant's crossing is soft where it is finite.
    """
    from flutterrisk.flutter import _ss_kernels

    if not isinstance(rfa, RationalApproximation):
        raise InputError(f"rfa must be a RationalApproximation, got {type(rfa).__name__}")
    n = rfa.n_modes
    m = _stack("masses", masses, n)
    nb = m.shape[0]
    k = _stack("stiffnesses", stiffnesses, n, nb)
    c = np.zeros_like(m) if dampings is None else _stack("dampings", dampings, n, nb)
    rho = _positive("density", density)
    lo = _positive("v_min", v_min)
    hi = _positive("v_max", v_max)
    if not lo < hi:
        raise InputError(f"v_min must be < v_max, got v_min={lo!r}, v_max={hi!r}")
    t = _check_tol(tol)
    ns = _check_steps("n_steps", n_steps)
    kern = _ss_kernels.batch_parallel if parallel else _ss_kernels.batch_serial
    with single_blas_thread():
        out = kern(m, k, c, rfa.a0, rfa.a1, rfa.a2, rfa.d, rfa.e, rfa.r, rho, rfa.semichord,
                   lo, hi, t, ns, _k_limit(rfa), _k_low(rfa))
    return tuple(out) if peaks else tuple(out[:4])


def _stack(name: str, a: object, n: int, nb: int | None = None) -> np.ndarray:
    arr = np.ascontiguousarray(np.asarray(a, dtype=float))
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (n, n):
        raise InputError(f"{name} must have shape (nb, {n}, {n}), got {arr.shape}")
    if nb is not None and arr.shape[0] != nb:
        raise InputError(f"{name} has {arr.shape[0]} variants, expected {nb}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name} has a non-finite entry at {tuple(int(i) for i in bad)}")
    return arr
