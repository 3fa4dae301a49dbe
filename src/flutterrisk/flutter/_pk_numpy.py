"""The p-k building blocks in plain NumPy/SciPy: the production path of one solution.

Two roles (the module was ``_reference.py`` until issue 26, a name that told only the
second):

- **production**: :func:`flutterrisk.flutter.pk.solve_pk`,
  :func:`flutterrisk.flutter.kmethod.solve_k`, PKNL and the state-space method run on
  these functions (:func:`aero_table`, :func:`interp_q_reference`,
  :func:`pk_branch_reference`, ...): one flutter solution does not need compiled code;
- **twin of the numba kernels** in :mod:`._kernels` (the batch path,
  :func:`flutterrisk.flutter.batch.solve_batch`): the same algorithms written to be
  read; the tests compare the two, and :func:`flutter_speed_reference` is the
  "straightforward NumPy/SciPy p-k loop" the batch kernel is benchmarked against.
  (The ``_reference`` suffix of the function names says that: the kernels' version of
  each is the one checked against it.)

p-k equation (NASTRAN's PK form, MSC Nastran Aeroelastic Analysis User's Guide,
PK method): with ``Q(ik) = Q^R + i Q^I`` interpolated at ``k = omega b / V``,

    [ M p^2 + (C - (rho b V / 2) Q^I / k) p + (K - (rho V^2 / 2) Q^R) ] u = 0,

``b = REFC / 2``; it follows from [E1] with ``p = i omega`` since
``i Q^I = (p b / (k V)) Q^I``. ``Q^R`` and ``Q^I / k`` are interpolated in ``k``
(:func:`aero_table`: a natural spline through the table mirrored to ``k < 0``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq

from flutterrisk.errors import InputError
from flutterrisk.flutter.crossing import (
    G_TOL,
    HUMP_TOL,
    crossing_candidates,
    crossing_target,
    golden_max,
)

LN2 = math.log(2.0)


@dataclass(frozen=True)
class AeroTable:
    """Piecewise-cubic representation of ``Q^R(k)`` and ``Q^I(k) / k``.

    ``cr[j, :, a, b]`` are the coefficients ``(c3, c2, c1, c0)`` of
    ``sum_m c_m (k - k_j)^m`` on segment ``[k_j, k_{j+1}]`` (largest power first, as
    :class:`scipy.interpolate.CubicSpline`); the same for ``ci`` (``Q^I / k``). Outside
    the table both are continued linearly with the end slope.
    """

    kt: np.ndarray
    cr: np.ndarray
    ci: np.ndarray


def quasi_steady_k(kt: np.ndarray) -> float:
    """Smallest positive tabulated k if it is a quasi-steady one (<= 0.01), else 0.

    (``pk._k_real`` until issue 26; the batch path uses it too.)
    """
    pos = kt[kt > 0]
    return float(pos[0]) if pos.size and pos[0] <= 0.01 else 0.0


def aero_table(kt: np.ndarray, q: np.ndarray, interpolation: str = "spline") -> AeroTable:
    """Build the interpolation coefficients of a GAF table.

    Parameters
    ----------
    kt : (n_k,) ndarray
        Reduced frequencies, increasing, >= 0.
    q : (n_k, n, n) ndarray of complex
        ``Q(ik)``.
    interpolation : {"spline", "linear"}
        ``"spline"``: natural cubic spline in ``k`` of ``Q^R`` and of ``Q^I / k``
        through the table mirrored to ``k < 0`` (both are even functions of ``k``, since
        ``Q(-ik) = conj(Q(ik))``), so that ``0 <= k < k_1`` lies on a smooth even
        interpolant with zero slope at ``k = 0`` instead of a linear extrapolation.
        On the BAH wing (bah_plane_qhh.f06) this reproduces NASTRAN's PK tables of the
        elastic modes to ``|dg| <= 2.85e-4`` (without the mirror 3.4e-4; piecewise
        linear 3.9e-3) and the rigid-body oscillatory root, whose ``k`` goes from
        0.038 down to 0.008, to 0.34 % in ``p`` (without the mirror: 32 % in frequency
        at k = 0.008). ``"linear"``: piecewise-linear in ``k`` of the same two
        quantities, extrapolated linearly below ``k_1``.

    Notes
    -----
    ``Q^I / k`` at a tabulated ``k = 0`` is replaced by its value at the first positive
    ``k`` (the slope limit), so real roots (``k = 0``) are well defined. With
    ``"spline"`` the returned ``kt`` starts at ``-k_1`` (or at 0 when ``k_1 = 0``).
    """
    kt = np.ascontiguousarray(kt, dtype=float)
    q = np.asarray(q, dtype=complex)
    n = q.shape[1]
    qr = q.real.copy()
    qik = np.empty_like(qr)
    pos = kt > 0
    if not np.any(pos):
        qik[:] = 0.0
    else:
        qik[pos] = q.imag[pos] / kt[pos, None, None]
        qik[~pos] = qik[int(np.flatnonzero(pos)[0])]
    if kt.size == 1:
        cr = np.zeros((1, 4, n, n))
        ci = np.zeros((1, 4, n, n))
        cr[0, 3], ci[0, 3] = qr[0], qik[0]
        kt2 = np.array([kt[0], kt[0] + 1.0])
        return AeroTable(kt2, cr, ci)
    if interpolation == "spline" and kt.size >= 3:
        # Q(-ik) = conj(Q(ik)): Q^R and Q^I / k are even in k. The spline runs through
        # the data mirrored to k < 0 (natural ends at -k_max and k_max), and the table
        # keeps the segments from -k_1 up, so 0 <= k < k_1 lies on the even spline.
        mirror = slice(None, 0, -1) if kt[0] == 0.0 else slice(None, None, -1)
        km = np.concatenate([-kt[mirror], kt])
        first = kt.size - 1  # the segment [-k_1, k_1], or [0, k_1] when k_1 = 0
        cr = _even_spline(km, qr, mirror, first)
        ci = _even_spline(km, qik, mirror, first)
        return AeroTable(np.ascontiguousarray(km[first:]), cr, ci)
    elif interpolation in ("spline", "linear"):
        h = np.diff(kt)[:, None, None]
        cr = np.zeros((kt.size - 1, 4, n, n))
        ci = np.zeros_like(cr)
        cr[:, 2] = np.diff(qr, axis=0) / h
        cr[:, 3] = qr[:-1]
        ci[:, 2] = np.diff(qik, axis=0) / h
        ci[:, 3] = qik[:-1]
    else:
        raise InputError(f"interpolation must be 'spline' or 'linear', got {interpolation!r}")
    return AeroTable(kt, cr, ci)


def _even_spline(km: np.ndarray, y: np.ndarray, mirror: slice, first: int) -> np.ndarray:
    """Coefficients, from knot ``first`` on, of the natural spline through even data."""
    c = CubicSpline(km, np.concatenate([y[mirror], y]), axis=0, bc_type="natural").c
    return np.ascontiguousarray(np.moveaxis(c[:, first:], 0, 1))


def eval_coefficients(kt: np.ndarray, c: np.ndarray, k: float) -> np.ndarray:
    """Evaluate one coefficient array of :class:`AeroTable` at ``k`` (linear outside)."""
    nseg = c.shape[0]
    if k <= kt[0]:
        return c[0, 3] + c[0, 2] * (k - kt[0])
    if k >= kt[-1]:
        h = kt[-1] - kt[-2]
        cc = c[nseg - 1]
        end = ((cc[0] * h + cc[1]) * h + cc[2]) * h + cc[3]
        slope = (3.0 * cc[0] * h + 2.0 * cc[1]) * h + cc[2]
        return end + slope * (k - kt[-1])
    j = min(max(int(np.searchsorted(kt, k)) - 1, 0), nseg - 1)
    t = k - kt[j]
    cc = c[j]
    return ((cc[0] * t + cc[1]) * t + cc[2]) * t + cc[3]


def interp_q_reference(aero: AeroTable, k: float) -> tuple[np.ndarray, np.ndarray]:
    """``Q^R(k)`` and ``Q^I(k) / k`` from an :class:`AeroTable`."""
    return eval_coefficients(aero.kt, aero.cr, k), eval_coefficients(aero.kt, aero.ci, k)


def pk_state_matrix_reference(
    minv: np.ndarray, c: np.ndarray, kk: np.ndarray, qr_k: np.ndarray, qik_k: np.ndarray,
    rho: float, b: float, v: float,
) -> np.ndarray:
    """First-order form ``A`` of the p-k equation: ``p x = A x``, ``x = [u, p u]``."""
    n = kk.shape[0]
    keff = kk - 0.5 * rho * v * v * qr_k
    ceff = c - 0.5 * rho * b * v * qik_k
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ keff
    a[n:, n:] = -minv @ ceff
    return a


def damping_frequency(p: complex, v: float, b: float, real_tol: float = 1e-9
                      ) -> tuple[float, float]:
    """``(g, f_Hz)`` of a p-k root in NASTRAN's convention.

    Oscillatory roots: ``g = 2 Re(p) / Im(p)``, ``f = Im(p) / (2 pi)``. Real roots
    (``|Im p| <= real_tol |p|``): NASTRAN prints the decay rate per reference
    chord, ``g = 2 b Re(p) / (V ln 2)``, and ``f = 0``.
    """
    if abs(p.imag) > real_tol * max(abs(p), 1e-300):
        return 2.0 * p.real / abs(p.imag), abs(p.imag) / (2.0 * math.pi)
    return 2.0 * b * p.real / (v * LN2), 0.0


#: Relative radius around a root taken by another branch inside which no eigenvalue is a
#: candidate (duplicate resolution). It must hold over the whole k-iteration, not only
#: at convergence: at an intermediate k the taken root's eigenvalue lies ~|dp/dk| dk
#: away from its converged value, and a radius of 1e-8 let the re-solved branch walk
#: back onto it (three tail branches on one root, issue 20). 1e-3 is far below the
#: spacing of distinct branches (coalescing roots are never excluded: exclusion only
#: runs for branches found on the very same root).
EXCLUDE_REL = 1e-3


def _mac_vec(u0: np.ndarray, uc: np.ndarray) -> np.ndarray:
    num = np.abs(u0.conj() @ uc) ** 2
    den = np.real(np.vdot(u0, u0)) * np.real(np.sum(uc.conj() * uc, axis=0))
    return num / np.where(den > 0, den, 1.0)


def pk_branch_reference(
    minv: np.ndarray, c: np.ndarray, kk: np.ndarray, aero: AeroTable,
    rho: float, b: float, v: float, p0: complex, u0: np.ndarray, omega_scale: float,
    tol: float = 1e-6, max_iter: int = 60, k_real: float = 0.0,
    exclude: tuple[complex, ...] = (),
) -> tuple[complex, np.ndarray, float, int, bool]:
    """One p-k root at speed ``v`` by NASTRAN-style iteration on ``k``.

    At each iterate the full first-order eigenproblem is solved
    (``scipy.linalg.eig``); the root kept is the upper-half-plane (or real) one that
    best matches the branch: largest ``MAC(u0, u) - 0.5 |p - p_guess| / (|p_guess| +
    omega_scale)``. Converged when ``|k_new - k| <= tol max(k, 1e-3)``; after 20
    iterations the update is under-relaxed (factor 1/2) to break 2-cycles.
    A root that converges to ``0 < k < k_real`` (below the smallest positive tabulated
    ``k``, where ``Q`` is only extrapolated) is replaced by the best-matching real root
    of the ``k = 0`` problem, when there is one (NASTRAN reports such roots as real).
    Roots equal (to 1e-8 relative) to one in ``exclude`` (taken by another branch) are
    not candidates.

    Returns
    -------
    p, u, k, iterations, converged
    """
    n = kk.shape[0]
    k = abs(p0.imag) * b / v
    pg = complex(p0)
    p, u = pg, u0
    for it in range(1, max_iter + 1):
        r, ik = interp_q_reference(aero, k)
        a = pk_state_matrix_reference(minv, c, kk, r, ik, rho, b, v)
        lam, x = scipy.linalg.eig(a)
        ok = lam.imag >= 0.0
        for e in exclude:
            ok &= np.abs(lam - e) > EXCLUDE_REL * max(abs(e), 1e-12)
        cand = np.flatnonzero(ok) if np.any(ok) else np.flatnonzero(lam.imag >= 0.0)
        uc = x[:n, cand]
        score = _mac_vec(u0, uc) - 0.5 * np.abs(lam[cand] - pg) / (abs(pg) + omega_scale)
        ci = int(cand[int(np.argmax(score))])
        p = complex(lam[ci])
        u = x[:n, ci]
        k_new = abs(p.imag) * b / v
        if abs(k_new - k) <= tol * max(k_new, 1e-3):
            if 0.0 < k_new < k_real:
                r, ik = interp_q_reference(aero, 0.0)
                a = pk_state_matrix_reference(minv, c, kk, r, ik, rho, b, v)
                lam, x = scipy.linalg.eig(a)
                cand = np.flatnonzero(lam.imag == 0.0)
                if cand.size:
                    sc = _mac_vec(u0, x[:n, cand]) - 0.5 * np.abs(lam[cand] - p) / (
                        abs(p) + omega_scale)
                    ci = int(cand[int(np.argmax(sc))])
                    return complex(lam[ci].real, 0.0), _normalise(x[:n, ci]), 0.0, it, True
            return p, _normalise(u), k_new, it, True
        k = k_new if it <= 20 else 0.5 * (k + k_new)
        pg = p
    return p, _normalise(u), abs(p.imag) * b / v, max_iter, False


def _normalise(u: np.ndarray) -> np.ndarray:
    """Scale so that the largest-modulus entry is 1 (phase-fixed)."""
    j = int(np.argmax(np.abs(u)))
    return u / u[j] if abs(u[j]) > 0 else u


def in_vacuo_modes(m: np.ndarray, kk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """In-vacuo circular frequencies (ascending, rigid modes clipped to 0) and modes."""
    w2, phi = scipy.linalg.eigh(kk, m)
    return np.sqrt(np.clip(w2, 0.0, None)), phi.astype(complex)


def omega_scale_of(omega: np.ndarray) -> float:
    """Frequency scale for the eigenvalue-distance term: 10 % of the mean elastic omega."""
    el = omega[omega > 1e-6 * max(float(omega.max()), 1e-300)]
    return 0.1 * float(el.mean()) if el.size else 1.0


def flutter_speed_reference(
    m: np.ndarray, kk: np.ndarray, c: np.ndarray, aero: AeroTable,
    rho: float, b: float, velocities: np.ndarray, speed_tol: float = 1e-3,
    tol: float = 1e-6, g_tol: float = G_TOL,
) -> tuple[float, float, int]:
    """Straightforward NumPy/SciPy p-k flutter speed (the benchmark baseline).

    ``(speed, frequency_hz, mode)`` of :func:`flutter_crossing_reference`.
    """
    v, f, mode, _, _ = flutter_crossing_reference(m, kk, c, aero, rho, b, velocities,
                                                  speed_tol, tol, g_tol)
    return v, f, mode


def flutter_crossing_reference(
    m: np.ndarray, kk: np.ndarray, c: np.ndarray, aero: AeroTable,
    rho: float, b: float, velocities: np.ndarray, speed_tol: float = 1e-3,
    tol: float = 1e-6, g_tol: float = G_TOL, hump_tol: float = HUMP_TOL,
) -> tuple[float, float, int, bool, float]:
    """NumPy twin of the batch kernel's sweep: the lowest crossing and whether it is soft.

    Sweeps ``velocities`` with :func:`pk_branch_reference` for every branch (Python
    loops, ``scipy.linalg.eig`` per iteration) until the table holds a candidate, and one
    speed more, as the kernel does (so that the benchmark's baseline does no more work
    than the kernel), then settles every
    candidate of :func:`flutterrisk.flutter.crossing.crossing_candidates`: a sign
    change by Brent's method to ``speed_tol`` relative; a hump by golden section on
    its peak (to ``speed_tol / 10``), crossing only when the peak lies above the
    target, then Brent in ``[V_lo, V_peak]``.

    Returns
    -------
    speed, frequency_hz, mode, soft, peak_damping
        ``(inf, nan, 0, False, nan)`` when nothing crosses below ``velocities[-1]``.
    """
    vel = np.asarray(velocities, dtype=float)
    minv = np.linalg.inv(m)
    omega, phi = in_vacuo_modes(m, kk)
    ws = omega_scale_of(omega)
    n, nv = m.shape[0], vel.size
    eig = np.empty((n, nv), dtype=complex)
    vecs = np.empty((n, n, nv), dtype=complex)
    damp = np.empty((n, nv))
    freq = np.empty((n, nv))
    p_prev, u_prev = 1j * omega, phi.copy()
    last = nv - 1
    for iv, v in enumerate(vel):
        for j in range(n):
            p, u, _, _, _ = pk_branch_reference(minv, c, kk, aero, rho, b, float(v),
                                                p_prev[j], u_prev[:, j], ws, tol)
            eig[j, iv], vecs[j, :, iv] = p, u
            damp[j, iv], freq[j, iv] = damping_frequency(p, float(v), b)
        p_prev, u_prev = eig[:, iv], vecs[:, :, iv]
        if iv == last:
            break
        # as the kernel: once the table up to vel[iv] holds a candidate, one speed more
        # (a hump at vel[iv], a sign change turning back) and the sweep stops
        if last == nv - 1 and crossing_candidates(vel[:iv + 1], damp[:, :iv + 1],
                                                  freq[:, :iv + 1], g_tol=g_tol,
                                                  hump_tol=hump_tol):
            last = iv + 1
    vel, eig, vecs = vel[:last + 1], eig[:, :last + 1], vecs[:, :, :last + 1]
    damp, freq = damp[:, :last + 1], freq[:, :last + 1]
    best: tuple[float, float, int, bool, float] = (math.inf, math.nan, 0, False, math.nan)
    cands = crossing_candidates(vel, damp, freq, g_tol=g_tol, hump_tol=hump_tol)
    # in speed order: past the best crossing so far nothing can be lower (and the
    # table beyond flutter is tracked less well)
    for cand in sorted(cands, key=lambda cd: cd.lo):
        j, lo, hi = cand.branch, cand.lo, cand.hi
        last = cand.turn if cand.turn >= 0 else hi
        if vel[lo] >= best[0]:
            break

        def at(vv: float, j: int = j, lo: int = lo, last: int = last) -> complex:
            s = min(max(int(np.searchsorted(vel, vv)) - 1, lo), last - 1)
            t = (vv - vel[s]) / (vel[s + 1] - vel[s])
            pp, _, _, _, _ = pk_branch_reference(minv, c, kk, aero, rho, b, vv,
                                                 (1 - t) * eig[j, s] + t * eig[j, s + 1],
                                                 vecs[j, :, s], ws, tol)
            return complex(pp)

        def g_at(vv: float) -> float:
            return damping_frequency(at(vv), vv, b)[0]

        va, ga = float(vel[lo]), float(damp[j, lo])
        soft, peak, vb, tgt = False, math.nan, float(vel[hi]), cand.target
        if cand.kind == "hump":
            vb, gp = golden_max(g_at, va, float(vel[hi]), rel_tol=0.1 * speed_tol)
            hump_tgt = crossing_target(ga, gp, g_tol)
            if hump_tgt is None:
                continue
            soft, peak, tgt = True, gp, hump_tgt
        try:
            vf = float(brentq(lambda vv, tgt=tgt: g_at(vv) - tgt, va, vb,
                              xtol=speed_tol * va * 0.5, rtol=1e-12))
        except ValueError:  # the re-solved ends lost the sign change: not a crossing
            continue
        if cand.turn >= 0:
            _, gp = golden_max(g_at, va, float(vel[cand.turn]), rel_tol=0.1 * speed_tol)
            if gp <= hump_tol:
                soft, peak = True, gp
        if vf < best[0]:
            best = (vf, abs(at(vf).imag) / (2 * math.pi), j + 1, soft, peak)
    return best
