"""The p-k flutter method (NASTRAN SOL 145 ``PK`` formulation) with MAC mode tracking.

Equation (MSC Nastran Aeroelastic Analysis User's Guide, PK method; ``b = REFC/2``):

    [ M p^2 + (C - (rho b V / 2) Q^I(k) / k) p + (K - (rho V^2 / 2) Q^R(k)) ] u = 0,
    k = Im(p) b / V,

iterated on ``k`` for each root at each speed. Damping ``g = 2 Re(p)/Im(p)``
(:mod:`flutterrisk.flutter.results`); for real (non-oscillatory) roots the table
holds NASTRAN's printed value ``g = 2 b Re(p) / (V ln 2)`` and frequency 0.

Branches start from the in-vacuo modes (ascending frequency; 1-based ``mode``
numbers refer to that order) at the first speed and are followed from speed to
speed by eigenvector correlation (:mod:`flutterrisk.flutter.tracking`).
Flutter: an oscillatory branch whose ``g`` goes from - to + between table
speeds (with converged p-k roots at both; otherwise a warning names the interval);
with ``refine=True`` the crossing is found by Brent's method on ``g(V)`` (p-k
re-solved at intermediate speeds) to ``tol`` relative in speed,
otherwise it is NASTRAN-style linear interpolation of ``g`` between table speeds.
Divergence: positive real eigenvalues ``q_D`` of ``K x = q Q^R(0) x`` (a real root
through ``p = 0`` has ``det(K - q Q^R(0)) = 0``), reported when ``V_D <= V_max``.

``Q^R`` and ``Q^I / k`` are interpolated in ``k`` by a natural cubic spline through the
table mirrored to ``k < 0`` (both are even in ``k``) by default; on the BAH wing this
reproduces NASTRAN's PK tables of the elastic modes to ``|dg| <= 2.85e-4``,
``df/f <= 3.4e-4`` (piecewise-linear interpolation: 3.9e-3), and the rigid-body
oscillatory root (NASTRAN POINT 2, k = 0.038 ... 0.008) to 0.34 % in ``p``.

Rigid-body branches (zero in-vacuo frequency) are followed by the same MAC rule; where
p-k has no consistent complex root near them they end on real roots of the ``k = 0``
problem. Known difference from NASTRAN: the VALUES of the rigid-body real roots. On the
BAH wing at 30 m/s NASTRAN prints +8.69e-3 (POINT 1) and -8.76e-3 ("LESS CRITICAL REAL
ROOTS", bah_plane_qhh.f06 line 1799), we get +-1.4e-3 (linear extrapolation of the
spline below k_1, the former default: +2.9e-2 / -3.1e-2). These roots are set by the
rigid 2x2 block of ``Q^R(0)``, which is nearly singular (det ~ 1e-10 from a 1e-3-relative
cancellation), so they depend on the table's ``k -> 0`` limit to ~1e-5 relative; the
real roots of elastic origin agree (-17.0813 vs NASTRAN's -17.0817 at 406.6 m/s, line 1997).
NASTRAN also fills the summary with the most positive real roots and numbers the rigid
branches differently (its POINT 1 is our branch 2).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.optimize import brentq

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError, TrackingWarning
from flutterrisk.flutter._pk_numpy import (
    AeroTable,
    aero_table,
    damping_frequency,
    in_vacuo_modes,
    interp_q_reference,
    omega_scale_of,
    pk_branch_reference,
    quasi_steady_k,
)
from flutterrisk.flutter.crossing import (
    G_TOL,
    HUMP_TOL,
    crossing_candidates,
    crossing_target,
    golden_max,
)
from flutterrisk.flutter.mechanism import mechanism_label
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterPoint, FlutterSolution
from flutterrisk.flutter.tracking import MAC_WARN, match_branches

__all__ = [
    "divergence_pressures",
    "solve_pk",
]


@dataclass
class _PKContext:
    """Arrays shared by every root solve of one problem."""

    minv: np.ndarray
    c: np.ndarray
    kk: np.ndarray
    aero: AeroTable
    rho: float
    b: float
    omega_scale: float
    tol: float
    max_iter: int
    k_real: float = 0.0

    def root(self, v: float, p0: complex, u0: np.ndarray, exclude: tuple[complex, ...] = ()
             ) -> tuple[complex, np.ndarray, float, int, bool]:
        return pk_branch_reference(self.minv, self.c, self.kk, self.aero, self.rho, self.b,
                                   v, p0, u0, self.omega_scale, self.tol, self.max_iter,
                                   self.k_real, exclude)


def _validate_options(tol: float, max_iter: int) -> None:
    if not (np.isfinite(tol) and 0 < tol < 0.1):
        raise InputError(f"tol must be in (0, 0.1), got {tol!r}")
    if int(max_iter) < 1:
        raise InputError(f"max_iter must be >= 1, got {max_iter!r}")


def divergence_pressures(model_k: np.ndarray, qr0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positive real ``q`` with ``det(K - q Q^R(0)) = 0`` and their null vectors.

    Parameters
    ----------
    model_k : (n, n) ndarray
        Generalised stiffness.
    qr0 : (n, n) ndarray
        Real part of ``Q`` in the steady limit.

    Returns
    -------
    q : (m,) ndarray
        Ascending divergence dynamic pressures.
    vecs : (n, m) ndarray
        Corresponding vectors ``x`` (``K x = q Q^R(0) x``).
    """
    lam, x = scipy.linalg.eig(model_k, qr0)
    scale = max(float(np.max(np.abs(np.diag(model_k)))), 1e-300) / max(
        float(np.max(np.abs(qr0))), 1e-300)
    ok = (np.isfinite(lam) & (np.abs(lam.imag) <= 1e-8 * np.abs(lam))
          & (lam.real > 1e-9 * scale))
    idx = np.flatnonzero(ok)
    order = idx[np.argsort(lam.real[idx])]
    return lam.real[order], x[:, order]


def solve_pk(
    problem: FlutterProblem,
    *,
    tol: float = 1e-6,
    max_iter: int = 60,
    refine: bool = True,
    divergence: bool = True,
    extrapolate: bool = False,
    interpolation: str = "spline",
) -> FlutterSolution:
    """Solve the flutter problem by the p-k method at every speed of the problem.

    Parameters
    ----------
    problem : FlutterProblem
        Structure, ``Q(ik)`` table, density and the speed table [m/s or deck units].
    tol : float
        Relative convergence tolerance on ``k`` of each root, and of the refined
        crossing speed.
    max_iter : int
        Maximum p-k iterations per root (non-converged roots are reported in
        ``warnings``).
    refine : bool
        Root-find each crossing on ``g(V)`` (Brent) instead of interpolating linearly
        between table speeds.
    divergence : bool
        Also report static divergence points.
    extrapolate : bool
        Allow roots above the largest tabulated ``k`` (``Q`` continued linearly with
        the end slope of the interpolant, as NASTRAN's PK extrapolates; a warning
        names the largest ``k`` met). By default such a root is an :class:`InputError`.
    interpolation : {"spline", "linear"}
        Interpolation of ``Q^R`` and ``Q^I / k`` in ``k``
        (:func:`flutterrisk.flutter._pk_numpy.aero_table`); NASTRAN-like by default.

    Returns
    -------
    FlutterSolution
        ``method="pk"``; branches in in-vacuo frequency order; ``points`` sorted by
        speed; ``critical`` is None when nothing flutters below ``V_max``.

    Raises
    ------
    InputError
        Bad options, or a converged reduced frequency outside the GAF table
        (:meth:`flutterrisk.aero.gaf.GAFTable.check_range`).
    """
    _validate_options(tol, max_iter)
    model, gaf = problem.model, problem.gaf
    aero = aero_table(gaf.reduced_frequencies, gaf.matrices, interpolation)
    m, kk, c = model.mass, model.stiffness, model.damping_matrix
    omega, phi = in_vacuo_modes(m, kk)
    ctx = _PKContext(np.linalg.inv(m), c, kk, aero, problem.density, gaf.semichord,
                     omega_scale_of(omega), float(tol), int(max_iter),
                     quasi_steady_k(gaf.reduced_frequencies))
    vel = problem.velocities
    n, nv = model.n_modes, vel.size
    b = gaf.semichord
    check_k = _KCheck(gaf, extrapolate)
    check_k(float(omega.max()) * b / float(vel[0]),
            "reduced frequency of the highest in-vacuo mode at the first speed")

    eig = np.empty((n, nv), dtype=complex)
    conv = np.ones((n, nv), dtype=bool)
    vecs = np.empty((n, n, nv), dtype=complex)
    damp = np.empty((n, nv))
    freq = np.empty((n, nv))
    msgs: list[str] = []
    p_prev = 1j * omega
    u_prev = phi.copy()
    for iv, v in enumerate(vel):
        p_new, u_new, c_new = _roots_at(ctx, v, p_prev, u_prev, check_k, max_iter, msgs)
        p_new, u_new, c_new, mac = _track_roots(v, p_prev, u_prev, p_new, u_new, c_new, msgs)
        _separate_duplicates(ctx, v, p_prev, u_prev, p_new, u_new, c_new, msgs)
        low = [j + 1 for j in range(n) if mac[j] < MAC_WARN]
        if iv > 0 and low:
            msgs.append(f"ambiguous tracking (MAC < {MAC_WARN}) of modes {low} at V={v:.6g}")
        for j in range(n):
            damp[j, iv], freq[j, iv] = damping_frequency(p_new[j], float(v), b)
        eig[:, iv] = p_new
        conv[:, iv] = c_new
        vecs[:, :, iv] = u_new.T
        p_prev, u_prev = p_new, u_new

    if check_k.k_hi > 0:
        msgs.append(f"Q extrapolated above k_max={gaf.k_max:.4g} up to k={check_k.k_hi:.4g}")
    unstable0 = [j + 1 for j in range(n) if damp[j, 0] > G_TOL]
    if unstable0:
        msgs.append(f"modes {unstable0} are already unstable (g > 0) at the first speed "
                    f"V={vel[0]:.6g}: no crossing can be reported for them below it")
    points = _flutter_points(problem, ctx, eig, vecs, damp, freq, conv, refine, msgs)
    if divergence:
        points.extend(_divergence_points(problem, ctx, vecs, msgs))
    points = _dedupe(points)
    points.sort(key=lambda pt: pt.velocity)
    for msg in msgs:
        if "tracking" in msg or "same root" in msg:
            warnings.warn(msg, TrackingWarning, stacklevel=2)
    return FlutterSolution(
        method="pk", velocities=vel.copy(), density=problem.density, mach=problem.mach,
        damping=damp, frequency_hz=freq, eigenvalues=eig, points=points,
        v_max=float(vel[-1]), eigenvectors=vecs, warnings=msgs, mode_names=model.names,
        semichord=problem.semichord,
    )


class _KCheck:
    """Converged reduced frequencies against the GAF table.

    Out of the table's range is an :class:`InputError`; with ``extrapolate`` a ``k``
    above ``k_max`` is allowed and the largest is kept in ``k_hi``. The first root below
    ``k_min`` (quasi-steady extrapolation) is noted once.
    """

    def __init__(self, gaf: GAFTable, extrapolate: bool) -> None:
        self.gaf = gaf
        self.extrapolate = extrapolate
        self.k_hi = 0.0
        self.low_k_warned = False

    def __call__(self, k: float, what: str) -> None:
        """Check one reduced frequency ``k`` (``what`` names it in the error)."""
        gaf = self.gaf
        if self.extrapolate and k > gaf.k_max:
            self.k_hi = max(self.k_hi, k)
            return
        try:
            gaf.check_range(k, what)
        except InputError as exc:
            hint = " (or pass extrapolate=True)" if k > gaf.k_max else ""
            raise InputError(f"{exc}{hint}") from None

    def root(self, k: float, j: int, v: float, msgs: list[str]) -> None:
        """Check the root of mode ``j`` (0-based) at speed ``v``; note a first low ``k``."""
        self(k, f"reduced frequency of mode {j + 1} at V={v:.6g}")
        if k < self.gaf.k_min * 0.99 and not self.low_k_warned:
            msgs.append(f"quasi-steady extrapolation below k_min={self.gaf.k_min:.4g}: "
                        f"mode {j + 1} at V={v:.6g} has k={k:.4g}")
            self.low_k_warned = True


def _roots_at(ctx: _PKContext, v: float, p_prev: np.ndarray, u_prev: np.ndarray,
              check_k: _KCheck, max_iter: int,
              msgs: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every branch's p-k root at speed ``v`` from its root at the previous speed:
    ``(p, u, converged)``, non-convergence noted in ``msgs``."""
    n = p_prev.size
    p_new = np.empty(n, dtype=complex)
    u_new = np.empty((n, n), dtype=complex)
    c_new = np.ones(n, dtype=bool)
    for j in range(n):
        p, u, k, _, ok = ctx.root(float(v), p_prev[j], u_prev[:, j])
        c_new[j] = ok
        if not ok:
            msgs.append(f"p-k iteration of mode {j + 1} did not converge in {max_iter} "
                        f"iterations at V={v:.6g}")
        if k > 0:
            check_k.root(k, j, v, msgs)
        p_new[j], u_new[:, j] = p, u
    return p_new, u_new, c_new


def _track_roots(v: float, p_prev: np.ndarray, u_prev: np.ndarray, p_new: np.ndarray,
                 u_new: np.ndarray, c_new: np.ndarray, msgs: list[str]
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Reorder the roots at ``v`` onto the previous speed's branches (MAC and eigenvalue
    distance); a reassignment is noted in ``msgs``. Returns ``(p, u, converged, mac)``."""
    n = p_new.size
    perm, mac = match_branches(u_prev, u_new, p_prev, p_new)
    if np.any(perm != np.arange(n)):
        sw = [f"{j + 1}<->{int(perm[j]) + 1}" for j in range(n) if perm[j] != j]
        msgs.append(f"tracking reassigned roots at V={v:.6g} ({', '.join(sw)})")
        p_new, u_new, c_new = p_new[perm], u_new[:, perm], c_new[perm]
    return p_new, u_new, c_new, mac


def _separate_duplicates(ctx: _PKContext, v: float, p_prev: np.ndarray, u_prev: np.ndarray,
                         p_new: np.ndarray, u_new: np.ndarray, c_new: np.ndarray,
                         msgs: list[str]) -> None:
    """Two branches on the same root: the one that matches it worse is re-solved (in
    place) with the other roots excluded; branches still shared are noted in ``msgs``."""
    n = p_new.size
    dup = _duplicates(p_new)
    if dup:
        # the branch that matches the shared root worse is re-solved without it
        taken = {i: p_new[i] for i in range(n)}
        for i, j in _duplicate_pairs(p_new):
            mi = _mac1(u_prev[:, i], u_new[:, i])
            mj = _mac1(u_prev[:, j], u_new[:, j])
            lose = j if mi >= mj else i
            excl = tuple(taken[o] for o in range(n) if o != lose)
            p, u, _, _, ok = ctx.root(float(v), p_prev[lose], u_prev[:, lose], excl)
            p_new[lose], u_new[:, lose], c_new[lose] = p, u, ok
            taken[lose] = p
        dup = _duplicates(p_new)
    if dup:
        msgs.append(f"branches {dup} converged to the same root at V={v:.6g}")


def _dedupe(points: list[FlutterPoint]) -> list[FlutterPoint]:
    """Drop crossings found twice (two branches on the same root): keep the lower mode."""
    out: list[FlutterPoint] = []
    for pt in sorted(points, key=lambda p: p.mode):
        if any(o.kind == pt.kind and abs(o.velocity - pt.velocity) <= 1e-9 * pt.velocity
               and abs(o.frequency_hz - pt.frequency_hz) <= 1e-6 * max(pt.frequency_hz, 1e-9)
               for o in out):
            continue
        out.append(pt)
    return out


def _duplicate_pairs(p: np.ndarray) -> list[tuple[int, int]]:
    return [(i, j) for i in range(p.size) for j in range(i + 1, p.size)
            if abs(p[i] - p[j]) <= 1e-9 * max(abs(p[i]), 1e-12)]


def _mac1(a: np.ndarray, b: np.ndarray) -> float:
    den = float(np.vdot(a, a).real * np.vdot(b, b).real)
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def _duplicates(p: np.ndarray) -> list[int]:
    out: list[int] = []
    for i in range(p.size):
        for j in range(i + 1, p.size):
            if abs(p[i] - p[j]) <= 1e-9 * max(abs(p[i]), 1e-12):
                out.extend([i + 1, j + 1])
    return sorted(set(out))


def _flutter_points(problem: FlutterProblem, ctx: _PKContext, eig: np.ndarray,
                    vecs: np.ndarray, damp: np.ndarray, freq: np.ndarray, conv: np.ndarray,
                    refine: bool, msgs: list[str]) -> list[FlutterPoint]:
    """Every crossing of the swept table, by the rule of :mod:`flutterrisk.flutter.crossing`.

    Sign changes are root-found in their interval; a hump's peak is refined by golden
    section first, and it crosses only when the refined peak lies above the target. A
    hump that stays below is named in ``msgs`` with its peak (a near miss).
    """
    vel = problem.velocities
    b = ctx.b
    points: list[FlutterPoint] = []
    for cand in crossing_candidates(vel, damp, freq, g_tol=G_TOL, hump_tol=HUMP_TOL):
        j, lo, hi = cand.branch, cand.lo, cand.hi
        last = cand.turn if cand.turn >= 0 else hi
        if not conv[j, lo:last + 1].all():
            msgs.append(f"possible crossing of mode {j + 1} between V={vel[lo]:.6g} "
                        f"and {vel[last]:.6g} not reported: its p-k root did not converge")
            continue

        def at(v: float, j: int = j, lo: int = lo, last: int = last
               ) -> tuple[complex, np.ndarray]:
            # start from the table: the segment holding v, its lower vector as reference
            s = min(max(int(np.searchsorted(vel, v)) - 1, lo), last - 1)
            t = (v - vel[s]) / (vel[s + 1] - vel[s])
            p, u, _, _, _ = ctx.root(v, (1.0 - t) * eig[j, s] + t * eig[j, s + 1],
                                     vecs[j, :, s])
            return p, u

        def g_at(v: float) -> float:
            return damping_frequency(at(v)[0], v, b)[0]

        va, ga, pa, ua = float(vel[lo]), float(damp[j, lo]), eig[j, lo], vecs[j, :, lo]
        if cand.kind == "hump":
            vp, gp = golden_max(g_at, va, float(vel[hi]), rel_tol=0.1 * ctx.tol)
            tgt = crossing_target(ga, gp, G_TOL)
            if tgt is None:
                msgs.append(f"mode {j + 1} damping peaks at g={gp:.3g} near V={vp:.6g}, "
                            f"within {HUMP_TOL:g} of zero: a soft near miss, no crossing")
                continue
            pb, ub = at(vp)
            pt = _crossing(problem, ctx, j, va, vp, ga, gp, pa, pb, ua, ub, tgt, at,
                           refine, msgs)
            points.append(dataclasses.replace(pt, soft=True, peak_damping=gp))
            continue
        pt = _crossing(problem, ctx, j, va, float(vel[hi]), ga, float(damp[j, hi]), pa,
                       eig[j, hi], ua, vecs[j, :, hi], cand.target, at, refine, msgs)
        if cand.turn >= 0:
            _, gp = golden_max(g_at, va, float(vel[cand.turn]), rel_tol=0.1 * ctx.tol)
            if gp <= HUMP_TOL:
                pt = dataclasses.replace(pt, soft=True, peak_damping=gp)
        points.append(pt)
    return points


def _crossing(problem: FlutterProblem, ctx: _PKContext, j: int, va: float, vb: float,
              ga: float, gb: float, pa: complex, pb: complex, ua: np.ndarray,
              ub: np.ndarray, target: float,
              at: Callable[[float], tuple[complex, np.ndarray]], refine: bool,
              msgs: list[str]) -> FlutterPoint:
    """The crossing of ``g = target`` by branch ``j`` in ``[va, vb]`` (``ga < target < gb``).

    ``at(v)`` solves the branch's root at ``v``; ``pa, pb, ua, ub`` are its roots and
    vectors at the two ends (for the linear interpolation of ``refine=False``).
    """
    b = ctx.b
    ga, gb = ga - target, gb - target
    slope = (gb - ga) / (vb - va)

    def gfun(v: float) -> float:
        return damping_frequency(at(v)[0], v, b)[0] - target

    if refine:
        try:
            vf = float(brentq(gfun, va, vb, xtol=ctx.tol * va, rtol=4 * np.finfo(float).eps))
            pf, uf = at(vf)
            h = max(1e-4 * vf, 10 * ctx.tol * vf)
            lo, hi = max(va, vf - h), min(vb, vf + h)
            if hi > lo:
                slope = (gfun(hi) - gfun(lo)) / (hi - lo)
        except ValueError:
            msgs.append(f"refinement of the mode {j + 1} crossing in [{va:.6g}, {vb:.6g}] "
                        "failed (g(V) lost its sign change); linear interpolation used")
            refine = False
    if not refine:
        t = -ga / (gb - ga)
        vf = va + t * (vb - va)
        pf = complex(0.0, (1 - t) * abs(pa.imag) + t * abs(pb.imag))
        uf = (1 - t) * ua + t * ub
    label, part = mechanism_label(uf, problem.model)
    fhz = abs(pf.imag) / (2.0 * math.pi)
    return FlutterPoint(
        velocity=vf, frequency_hz=fhz, density=problem.density, mach=problem.mach,
        mode=j + 1, mechanism=label, kind="flutter", reduced_frequency=abs(pf.imag) * b / vf,
        dynamic_pressure=0.5 * problem.density * vf * vf, damping_slope=float(slope),
        participation=part, reduced_velocity=_reduced_velocity(problem, vf),
    )


def _reduced_velocity(problem: FlutterProblem, v: float) -> float | None:
    w = problem.reference_frequency
    return None if w is None else v / (problem.semichord * w)


def _divergence_points(problem: FlutterProblem, ctx: _PKContext, vecs: np.ndarray,
                       msgs: list[str]) -> list[FlutterPoint]:
    gaf = problem.gaf
    if gaf.k_min > 0.01:
        msgs.append(f"divergence uses Q^R at k_min={gaf.k_min:.4g} as the steady limit")
    qr0, _ = interp_q_reference(ctx.aero, max(0.0, problem.gaf.k_min if problem.gaf.k_min
                                              > 0.01 else 0.0))
    qd, x = divergence_pressures(ctx.kk, qr0)
    out: list[FlutterPoint] = []
    vel = problem.velocities
    for i in range(qd.size):
        vd = math.sqrt(2.0 * qd[i] / problem.density)
        if vd > vel[-1]:
            continue
        iv = int(np.clip(np.searchsorted(vel, vd), 0, vel.size - 1))
        xv = x[:, i].astype(complex)
        macs = [abs(np.vdot(vecs[j, :, iv], xv)) ** 2
                / max(np.vdot(vecs[j, :, iv], vecs[j, :, iv]).real * np.vdot(xv, xv).real,
                      1e-300) for j in range(vecs.shape[0])]
        label, part = mechanism_label(xv, problem.model)
        out.append(FlutterPoint(
            velocity=vd, frequency_hz=0.0, density=problem.density, mach=problem.mach,
            mode=int(np.argmax(macs)) + 1, mechanism=label, kind="divergence",
            reduced_frequency=0.0, dynamic_pressure=float(qd[i]), damping_slope=float("nan"),
            participation=part, reduced_velocity=_reduced_velocity(problem, vd),
        ))
    return out
