"""Matched-point flutter search at a fixed Mach number (ISA), per mechanism class.

A flutter speed is *matched* when the aerodynamics (doublet lattice at Mach ``M``),
the density and the true airspeed belong to one flight condition: at a fixed Mach
the true airspeed is ``V = M a(rho)`` and the equivalent airspeed
``V_E = V sqrt(rho / rho0) = M a(rho) sqrt(rho / rho0)`` rises monotonically with the
density. The search varies the density at that Mach (as NASTRAN's PKNL on a constant-
Mach list does) until the system is neutrally stable:

* at a density ratio ``sigma`` the p-k batch kernel
  (:func:`flutterrisk.flutter.batch.solve_batch`) sweeps the true airspeed and returns
  the first crossing ``V(sigma)``; restarted just above it, it returns the next one,
  so the lowest crossing of *each* mechanism class is found (up to ``max_sweeps``).
  A restart continues the branches of the previous sweep at that density (its end
  state: every root and eigenvector at the last speed below the crossing) instead of
  starting again from the in-vacuo roots, which at a high speed made Newton fail on
  most branches and the eigenvalue-based fallback run (two thirds of a tail-gen 2
  run's flutter time; same crossings to round-off, tests/virtual_tests/test_matched_pins.py);
* for each class, ``sigma`` is updated by the fixed point
  ``sigma <- sigma_at_eas(V_c(sigma) sqrt(sigma), M)``: the EAS of a flutter
  mechanism changes little with density at a fixed Mach (the mass ratio is the only
  parameter that moves), so the iteration contracts fast (factor ``|d ln V_E / d ln
  sigma| / 0.5``, about 0.1 here); it stops when the EAS changes by less than
  ``eas_tol`` (relative) and is accelerated by a secant step in ``ln sigma``.

The critical point is the class with the lowest matched EAS. A class whose crossing
is above ``v_max_eas`` (the top of the deck's PKNL list) is "not found" (NaN).

The ISA model: troposphere (lapse 6.5 K/km, extrapolated below sea level for
``sigma > 1``, which a matched search that raises the density beyond sea level needs)
and the isothermal stratosphere (216.65 K) above 11 km.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flutterrisk.errors import InputError

__all__ = [
    "RHO0",
    "SWEEP_SPEED_TOL",
    "Crossing",
    "MatchedResult",
    "SweepResult",
    "eas_at_sigma",
    "isa_speed_of_sound",
    "lowest_by_class",
    "matched_search",
    "sigma_at_eas",
]


RHO0 = 1.225  #: ISA sea-level density [kg/m^3]

#: what a sweep returns: TAS, frequency [Hz], participation, mechanism label, mode,
#: status, and (from the batch kernel; a user solver may stop after the status) the soft
#: flag and peak damping of :mod:`flutterrisk.flutter.crossing`
type SweepResult = tuple[Any, ...]


def _fields(sol: SweepResult) -> SweepResult:
    """The 8 fields of a sweep result; a user solver's 6 get ``soft=False``, NaN peak."""
    return tuple(sol) if len(sol) > 6 else (*sol[:6], False, math.nan)
#: relative ``speed_tol`` of every p-k sweep of the search (:func:`solve_batch`): its
#: regula falsi stops once a step moves the crossing by <= 0.1 of it (or the bracket is
#: narrower than it), so a crossing is reproducible to ``0.1 * SWEEP_SPEED_TOL`` between
#: paths that differ only in round-off or in the sweep's start roots
SWEEP_SPEED_TOL = 1e-4
_T0, _LAPSE, _R_AIR, _G0, _GAMMA = 288.15, 0.0065, 287.05287, 9.80665, 1.4
_T11 = 216.65
_EXP = _G0 / (_LAPSE * _R_AIR) - 1.0  # rho/rho0 = (T/T0)^_EXP in the troposphere
_SIGMA11 = (_T11 / _T0) ** _EXP


def isa_speed_of_sound(sigma: float) -> float:
    """ISA speed of sound [m/s] at the density ratio ``sigma = rho / rho0`` (> 0).

    Parameters
    ----------
    sigma : float
        Density ratio (> 0).

    Returns
    -------
    float
        The speed of sound [m/s].
    """
    if not (math.isfinite(sigma) and sigma > 0):
        raise InputError(f"density ratio must be > 0, got {sigma!r}")
    t = _T11 if sigma <= _SIGMA11 else _T0 * sigma ** (1.0 / _EXP)
    return math.sqrt(_GAMMA * _R_AIR * t)


def eas_at_sigma(sigma: float, mach: float) -> float:
    """Equivalent airspeed [m/s] of Mach ``mach`` at the density ratio ``sigma``.

    Parameters
    ----------
    sigma : float
        Density ratio (> 0).
    mach : float
        Mach number.

    Returns
    -------
    float
        ``M a(sigma) sqrt(sigma)`` [m/s].
    """
    return mach * isa_speed_of_sound(sigma) * math.sqrt(sigma)


def sigma_at_eas(v_eas: float, mach: float) -> float:
    """Density ratio at which Mach ``mach`` flies at the equivalent airspeed ``v_eas``.

    Bisection in ``log sigma`` on the monotone ``eas_at_sigma`` (1e-4 < sigma < 16).

    Parameters
    ----------
    v_eas : float
        Equivalent airspeed [m/s] (> 0).
    mach : float
        Mach number (> 0).

    Returns
    -------
    float
        The density ratio (to 1e-13 in ``log sigma``; clamped to the bracket).
    """
    if not (math.isfinite(v_eas) and v_eas > 0 and math.isfinite(mach) and mach > 0):
        raise InputError(f"EAS and Mach must be finite and > 0, got {v_eas!r}, {mach!r}")
    lo, hi = math.log(1e-4), math.log(16.0)
    while hi - lo > 1e-13:
        mid = 0.5 * (lo + hi)
        if eas_at_sigma(math.exp(mid), mach) < v_eas:
            lo = mid
        else:
            hi = mid
    return math.exp(0.5 * (lo + hi))


@dataclass
class Crossing:
    """One p-k crossing at a density: TAS, frequency, participation, class.

    Attributes
    ----------
    sigma : float
        Density ratio of the sweep.
    tas : float
        True airspeed of the crossing [m/s].
    frequency : float
        Its frequency [Hz].
    participation : ndarray
        Participation of the natural modes in the flutter mode.
    mechanism : str
        The sweep's mechanism label.
    mode : int
        The flutter branch.
    cls : str
        Its mechanism class (``classify`` of the participation).
    soft : bool
        A soft crossing (:mod:`flutterrisk.flutter.crossing`).
    peak_damping : float
        The refined peak damping ``g`` of a soft crossing (NaN otherwise).
    """

    sigma: float
    tas: float
    frequency: float
    participation: np.ndarray
    mechanism: str
    mode: int
    cls: str
    soft: bool = False  #: a soft crossing (flutter.crossing): its hump peaks near zero
    peak_damping: float = float("nan")  #: the refined peak g of a soft crossing

    @property
    def eas(self) -> float:
        """Equivalent airspeed [m/s]."""
        return self.tas * math.sqrt(self.sigma)


@dataclass
class MatchedResult:
    """Matched-point flutter of one structure.

    Attributes
    ----------
    critical : Crossing or None
        The class with the lowest matched EAS (None: no class found).
    by_class : dict
        Class -> its matched crossing, or None when not found below ``v_max_eas``.
    status : str
        ``"ok"``, ``"no_flutter"`` or ``"failed: ..."``.
    n_solves : int
        p-k sweeps run.
    warnings : list of str
        Sweeps that stopped early and classes whose matched point did not converge.
    """

    critical: Crossing | None
    by_class: dict[str, Crossing | None]
    status: str = "ok"
    n_solves: int = 0
    warnings: list[str] = field(default_factory=list)


def matched_search(problem: Any, mach: float, classify: Callable[[np.ndarray], str],
                   classes: tuple[str, ...], v_min_eas: float, v_max_eas: float,
                   sigma_start: float | None = None, eas_tol: float = 1e-3,
                   n_speeds: int = 25, max_sweeps: int = 4, max_iter: int = 8,
                   solver: Callable[..., Any] | None = None) -> MatchedResult:
    """Matched-point flutter EAS of every mechanism class at Mach ``mach``.

    Parameters
    ----------
    problem : FlutterProblem
        One variant's modal model and ``Q_hh`` at ``mach``; its density and speeds
        are replaced by the search.
    mach : float
        Mach number of the aerodynamics and of the matched line.
    classify : callable
        Participation vector -> class name (one of ``classes``).
    classes : tuple of str
        The mechanism classes to search.
    v_min_eas, v_max_eas : float
        EAS range [m/s]: crossings above ``v_max_eas`` are "not found".
    sigma_start : float, optional
        First density ratio (default: the one at the middle of the EAS range).
    eas_tol : float
        Relative convergence tolerance on the EAS.
    n_speeds : int
        True airspeeds of each sweep.
    max_sweeps : int
        Restarts per density looking for the next class.
    max_iter : int
        Fixed-point iterations per class.
    solver : callable, optional
        ``solver(problem) -> (speed, frequency, participation, mechanism, mode,
        status)`` for one p-k sweep; default the numba batch kernel.

    Returns
    -------
    MatchedResult
        The critical class and each class's matched crossing.
    """
    if not (0 < mach < 1):
        raise InputError(f"mach must be in (0, 1), got {mach!r}")
    if not (0 < v_min_eas < v_max_eas):
        raise InputError(f"need 0 < v_min_eas < v_max_eas, got {v_min_eas!r}, {v_max_eas!r}")
    res = MatchedResult(None, dict.fromkeys(classes))
    search = _CrossingSearch(problem, classify, v_min_eas, v_max_eas, n_speeds, max_sweeps,
                             _WarmSolver(solver), res)
    s0 = sigma_start if sigma_start else sigma_at_eas(0.5 * (v_min_eas + v_max_eas), mach)
    s_top = sigma_at_eas(v_max_eas, mach)
    try:
        for cls in classes:
            s = s0
            c = search.lowest(s, cls)
            if c is None:  # not found at the start density: try the top of the range
                s = s_top
                c = search.lowest(s, cls)
                if c is None:
                    continue
            def at(x: float, k: str = cls) -> Crossing | None:
                return search.lowest(math.exp(x), k)

            c = _solve_matched(at, math.log(s), c, mach,
                               eas_tol, max_iter, math.log(sigma_at_eas(v_min_eas, mach)),
                               math.log(s_top), res.warnings, cls, v_max_eas)
            if c is not None and c.eas <= v_max_eas:
                res.by_class[cls] = c
    except _SweepFailed as exc:
        res.status = f"failed: {exc}"
        return res
    found = [c for c in res.by_class.values() if c is not None]
    res.critical = min(found, key=lambda q: q.eas) if found else None
    if res.critical is None:
        res.status = "no_flutter"
    return res


class _SweepFailed(Exception):
    pass


class _CrossingSearch:
    """The crossings met so far at each density, in increasing TAS, and the sweeps that
    find the next one: a sweep at a density starts just above its last crossing, so each
    crossing is found once however often the density is asked for again (sweep count and
    warnings go into ``res``)."""

    def __init__(self, problem: Any, classify: Callable[[np.ndarray], str], v_min_eas: float,
                 v_max_eas: float, n_speeds: int, max_sweeps: int, solve: _WarmSolver,
                 res: MatchedResult) -> None:
        self.problem = problem
        self.classify = classify
        self.v_min_eas, self.v_max_eas = v_min_eas, v_max_eas
        self.n_speeds, self.max_sweeps = n_speeds, max_sweeps
        self.solve = solve
        self.res = res
        self.cache: dict[float, list[Crossing]] = {}

    def crossings(self, sigma: float, want: str) -> list[Crossing]:
        """The crossings at density ratio ``sigma``, swept on until one of class ``want``
        is found, the sweep range is exhausted, or ``max_sweeps`` restarts are made (a
        last ``"none"`` crossing marks that no further one exists)."""
        key = round(math.log(sigma), 12)
        found = self.cache.setdefault(key, [])
        if any(c.cls == want for c in found) or (found and found[-1].cls == "none"):
            return found
        rho = RHO0 * sigma
        v_hi = 1.02 * self.v_max_eas / math.sqrt(sigma)
        start = found[-1].tas * 1.002 if found else self.v_min_eas / math.sqrt(sigma)
        for _ in range(self.max_sweeps):
            if start >= v_hi:
                break
            c, last = self._next_crossing(sigma, key, rho, start, v_hi, found)
            found.append(c)
            if last or c.cls == want:
                break
            start = c.tas * 1.002
        return found

    def _next_crossing(self, sigma: float, key: float, rho: float, start: float,
                       v_hi: float, found: list[Crossing]) -> tuple[Crossing, bool]:
        """One sweep from TAS ``start`` to ``v_hi``: (its crossing, False), or (a
        ``"none"`` crossing, True) when it finds none or a restart fails (warning
        recorded); a failed first sweep raises :class:`_SweepFailed`."""
        prob = dataclasses.replace(self.problem, density=rho,
                                   velocities=np.linspace(start, v_hi, self.n_speeds))
        # a restart continues the branches the previous sweep at this density
        # followed (its end state), not the in-vacuo roots
        v, f, part, mech, mode, status, soft, peak = _fields(self.solve(prob, key,
                                                                        bool(found)))
        self.res.n_solves += 1
        if status.startswith("failed"):
            if not found:
                raise _SweepFailed(status)
            # A restart just above a crossing: the branch that crossed is unstable
            # there and its roots may not converge further on; the crossings below
            # stand, the next one is "not found" at this density (recorded).
            self.res.warnings.append(f"sweep above V={start:.6g} at density ratio "
                                     f"{sigma:.4g} {status}: next crossing not searched")
        if status.startswith("failed") or not np.isfinite(v):
            return Crossing(sigma, float("inf"), float("nan"), np.zeros(0), "", 0,
                            "none"), True
        return Crossing(sigma, float(v), float(f), np.asarray(part, float), mech, int(mode),
                        self.classify(np.asarray(part, float)), soft, peak), False

    def lowest(self, sigma: float, cls: str) -> Crossing | None:
        """The lowest crossing of class ``cls`` at density ratio ``sigma``, or None."""
        for c in self.crossings(sigma, cls):
            if c.cls == cls:
                return c
        return None


def _residual(cc: Crossing | None, xx: float, mach: float) -> float:
    """``ln EAS_c - ln EAS_M`` at ``x = ln sigma`` (infinite when the class is not found)."""
    if cc is None:
        return math.inf
    return math.log(cc.eas) - math.log(eas_at_sigma(math.exp(xx), mach))


def _solve_matched(lowest: Callable[[float], Crossing | None], x: float, c: Crossing,
                   mach: float, eas_tol: float, max_iter: int, x_min: float, x_max: float,
                   warnings_out: list[str], cls: str, v_max_eas: float) -> Crossing | None:
    """Density ratio where a class's crossing EAS equals the matched EAS at ``mach``.

    ``x = ln sigma``; the residual ``r(x) = ln EAS_c(x) - ln EAS_M(x)`` (crossing EAS
    against the EAS the Mach number gives at that density) decreases with ``x`` for
    any mechanism whose crossing TAS falls less than ``1/sqrt(sigma)``. Fixed-point
    steps first (they converge in 2-4 solves for hard flutter); when they stall or
    oscillate (a soft, "hump" mechanism's crossing moves a lot with density), the
    bracket they produced is closed by the Illinois false-position method. A density
    where the class is not found counts as ``r > 0`` (its crossing lies above the
    sweep). Returns the converged crossing, or None (warning recorded) if none is
    found inside ``[x_min, x_max]``.
    """
    pts: dict[float, tuple[float, Crossing | None]] = {x: (_residual(c, x, mach), c)}
    done = _matched_fixed_point(lowest, x, c, mach, eas_tol, max_iter, v_max_eas, pts)
    if done is not None:
        return done
    bracket = _matched_bracket(lowest, pts, mach, max_iter, x_min, x_max)
    if bracket is None:
        return None
    return _matched_false_position(lowest, bracket, mach, math.log1p(eas_tol), max_iter,
                                   warnings_out, cls)


def _matched_fixed_point(lowest: Callable[[float], Crossing | None], x: float, c: Crossing,
                         mach: float, eas_tol: float, max_iter: int, v_max_eas: float,
                         pts: dict[float, tuple[float, Crossing | None]]) -> Crossing | None:
    """Phase 1: the fixed point ``sigma <- sigma_at_eas(EAS_c(sigma))`` with a secant
    step on its residual; the converged crossing, or None (every point met is in
    ``pts``) when the class is lost or ``max_iter`` steps do not converge."""
    cur: Crossing | None = c
    # (the search before session 5, kept verbatim so hard crossings give
    # the same converged points: tests/virtual_tests/test_matched_pins.py).
    hist: list[tuple[float, float]] = []  # (ln sigma, ln sigma_next - ln sigma)
    for _ in range(max_iter):
        assert cur is not None
        x_new = math.log(sigma_at_eas(min(cur.eas, 4.0 * v_max_eas), mach))
        hist.append((x, x_new - x))
        if abs(cur.eas / eas_at_sigma(math.exp(x), mach) - 1.0) < eas_tol:
            return cur
        if len(hist) >= 2 and hist[-1][1] != hist[-2][1]:  # secant on the residual
            (x0, r0), (x1, r1) = hist[-2], hist[-1]
            x2 = x1 - r1 * (x1 - x0) / (r1 - r0)
            x_new = min(max(x2, x1 - 1.0), x1 + 1.0)
        x = x_new
        cur = lowest(x)
        pts[x] = (_residual(cur, x, mach), cur)
        if cur is None:
            break
    return None


def _matched_bracket(lowest: Callable[[float], Crossing | None],
                     pts: dict[float, tuple[float, Crossing | None]], mach: float,
                     max_iter: int, x_min: float, x_max: float
                     ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Phase 2 (the class was lost at a density, or the fixed point did not converge):
    widen until the points met so far bracket ``r = 0``; returns ``((x, r) of the largest
    x with r > 0, (x, r) of the smallest with r < 0)``, or None at the range's end."""
    for _ in range(2 * max_iter):
        pos = [(xx, rr) for xx, (rr, _) in pts.items() if rr > 0]
        neg = [(xx, rr) for xx, (rr, _) in pts.items() if rr < 0]
        if pos and neg:
            return max(pos), min(neg)
        if not neg:  # crossing above the matched EAS everywhere so far: raise density
            if max(pts) >= x_max:
                return None
            xn = min(max(pts) + 0.4, x_max)
        else:  # below everywhere so far: lower the density
            if min(pts) <= x_min:
                return None
            xn = max(min(pts) - 0.4, x_min)
        cc = lowest(xn)
        pts[xn] = (_residual(cc, xn, mach), cc)
    return None


def _matched_false_position(lowest: Callable[[float], Crossing | None],
                            bracket: tuple[tuple[float, float], tuple[float, float]],
                            mach: float, tol: float, max_iter: int, warnings_out: list[str],
                            cls: str) -> Crossing | None:
    """Phase 3: close the bracket by the Illinois false-position method (bisection while
    the positive end is infinite); not converged: the last crossing, warning recorded."""
    (xa, ra), (xb, rb) = bracket
    side = 0
    cc: Crossing | None = None
    for _ in range(4 * max_iter):
        xn = xb - rb * (xb - xa) / (rb - ra) if math.isfinite(ra) else 0.5 * (xa + xb)
        if not (min(xa, xb) < xn < max(xa, xb)):
            xn = 0.5 * (xa + xb)
        cc = lowest(xn)
        rn = _residual(cc, xn, mach)
        if abs(rn) < tol or abs(xb - xa) < 1e-9:
            return cc
        if rn > 0:
            xa, ra = xn, rn
            if side == 1:
                rb *= 0.5
            side = 1
        else:
            xb, rb = xn, rn
            if side == -1 and math.isfinite(ra):
                ra *= 0.5
            side = -1
    warnings_out.append(f"matched point of class {cls!r} not converged in {4 * max_iter} "
                        "bracketing steps")
    return cc


class _WarmSolver:
    """One p-k sweep per call; the default (batch kernel) keeps each density's end state.

    ``solve(prob, key, warm)``: the end state of the sweep (every branch's root and
    eigenvector at the last speed before its crossing) is kept under ``key`` (the
    density); with ``warm`` the sweep starts from the state kept under ``key`` (the
    previous sweep at that density, which ended just below the crossing this one
    restarts above) instead of the in-vacuo roots. Restarted from the in-vacuo roots,
    a sweep starting at a high speed found most branches only by the eigenvalue-based
    fallback (~0.1 s a sweep against ~5 ms on tail-gen 2: two thirds of a run's
    flutter time). A user ``solver`` (no end state) always starts afresh.
    """

    def __init__(self, solver: Callable[..., Any] | None) -> None:
        self.user = solver
        self.state: dict[float, tuple[np.ndarray, np.ndarray]] = {}

    def __call__(self, prob: Any, key: float, warm: bool) -> SweepResult:
        if self.user is not None:
            return self.user(prob)  # type: ignore[no-any-return]
        from flutterrisk.flutter.batch import solve_batch

        mdl = prob.model
        c = None if mdl.damping is None else mdl.damping[None]
        st = self.state.get(key) if warm else None
        b = solve_batch(prob, mdl.mass[None], mdl.stiffness[None], c, method="pk",
                        speed_tol=SWEEP_SPEED_TOL, extrapolate=True,
                        start_roots=None if st is None else st[0],
                        start_vectors=None if st is None else st[1])
        self.state[key] = (b.extra["end_roots"], b.extra["end_vectors"])
        return (float(b.flutter_speed[0]), float(b.frequency_hz[0]),
                np.asarray(b.participation[0], float), b.mechanism[0], int(b.mode[0]),
                b.status[0], bool(b.soft[0]), float(b.peak_damping[0]))


def _batch_solver(prob: Any) -> SweepResult:
    from flutterrisk.flutter.batch import solve_batch

    mdl = prob.model
    c = None if mdl.damping is None else mdl.damping[None]
    b = solve_batch(prob, mdl.mass[None], mdl.stiffness[None], c, method="pk",
                    speed_tol=SWEEP_SPEED_TOL, extrapolate=True)
    return (float(b.flutter_speed[0]), float(b.frequency_hz[0]),
            np.asarray(b.participation[0], float), b.mechanism[0], int(b.mode[0]),
            b.status[0], bool(b.soft[0]), float(b.peak_damping[0]))


def lowest_by_class(problem: Any, classify: Callable[[np.ndarray], str],
                    classes: tuple[str, ...], max_sweeps: int = 4,
                    solver: Callable[..., Any] | None = None) -> dict[str, Crossing | None]:
    """Lowest p-k crossing of each class at the problem's own density and speed table.

    The sweep restarts just above each crossing until every class is found, the table
    is exhausted or ``max_sweeps`` sweeps ran; speeds are the table's (TAS).

    Parameters
    ----------
    problem : FlutterProblem
        The modal model at its density and speed table.
    classify : callable
        Participation vector -> class name.
    classes : tuple of str
        The mechanism classes.
    max_sweeps : int, optional
        Sweeps at most.
    solver : callable, optional
        One p-k sweep, as in :func:`matched_search`.

    Returns
    -------
    dict
        Class -> its lowest crossing, or None when not found.
    """
    solve = solver or _batch_solver
    out: dict[str, Crossing | None] = dict.fromkeys(classes)
    v = np.asarray(problem.velocities, float)
    start, n = float(v[0]), max(int(v.size), 5)
    sigma = float(problem.density) / RHO0
    for _ in range(max_sweeps):
        if start >= v[-1]:
            break
        prob = dataclasses.replace(problem, velocities=np.linspace(start, v[-1], n))
        s, f, part, mech, mode, status, soft, peak = _fields(solve(prob))
        if status.startswith("failed") or not np.isfinite(s):
            break
        c = Crossing(sigma, float(s), float(f), np.asarray(part, float), mech, int(mode),
                     classify(np.asarray(part, float)), soft, peak)
        if c.cls in out and out[c.cls] is None:
            out[c.cls] = c
        if all(x is not None for x in out.values()):
            break
        start = c.tas * 1.002
    return out
