"""numba kernels of the state-space flutter sweep (private; see :mod:`._ss_reference`).

The algorithm and status codes are documented in :mod:`flutterrisk.flutter._ss_reference`,
whose plain NumPy implementation these kernels follow step for step (tested equal).
Public entry point: :func:`flutterrisk.flutter.statespace.batch_flutter_speeds`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange, types
from numba.np.linalg import _LAPACK

from flutterrisk.flutter._kernels import parabola_vertex
from flutterrisk.flutter.crossing import G_TOL, HUMP_TOL, PEAK_REL_TOL

#: LAPACK dgeev as wrapped by numba itself (resolved by symbol name, so cacheable).
#: ``np.linalg.eigvals`` in numba refuses real matrices with complex eigenvalues, and
#: the complex zgeev path is about 3x slower than dgeev on these 24 x 24 matrices.
_RGEEV = _LAPACK().numba_ez_rgeev(types.float64)

NO_ROOT = -1e300
GOLDEN = 0.3819660112501051
INVPHI = (math.sqrt(5.0) - 1.0) / 2.0       # crossing.golden_max's
#: crossing.py's tolerances on g, for f = Re(lam)/|lam| ~ g / 2 (as _ss_reference)
F_TOL = 0.5 * G_TOL
F_HUMP = 0.5 * HUMP_TOL
MIN_STEP_DIVISOR = 16
ZETA_TOL = 1e-9
AMBIGUITY = 0.25
MIN_TRACK_STEP = 1e-4


@njit(cache=True)
def _assemble(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v):
    n = pk.shape[0]
    nl = r.size
    q = 0.5 * rho * v * v
    cv = 0.5 * rho * v * b
    a[:, :] = 0.0
    for i in range(n):
        a[i, n + i] = 1.0
        for j in range(n):
            a[n + i, j] = -(pk[i, j] - q * pa0[i, j])
            a[n + i, n + j] = -(pc[i, j] - cv * pa1[i, j])
        for m in range(nl):
            a[n + i, 2 * n + m] = q * pd[i, m]
    for m in range(nl):
        for j in range(n):
            a[2 * n + m, n + j] = e[m, j]
        a[2 * n + m, 2 * n + m] = -r[m] * (v / b)


@njit(cache=True)
def _eigvals_real(a):
    """Eigenvalues of a real square matrix (dgeev), NaN on LAPACK failure."""
    n = a.shape[0]
    acpy = np.asfortranarray(a).copy()
    wr = np.empty(n)
    wi = np.empty(n)
    vl = np.empty(1)
    vr = np.empty(1)
    info = _RGEEV(ord("d"), ord("N"), ord("N"), n, acpy.ctypes, n, wr.ctypes, wi.ctypes,
                  vl.ctypes, 1, vr.ctypes, 1)
    out = np.empty(n, dtype=np.complex128)
    for i in range(n):
        out[i] = complex(wr[i], wi[i]) if info == 0 else complex(np.nan, np.nan)
    # keep the work arrays alive past the call (``.ctypes`` does not)
    if acpy.size + vl.size + vr.size < 0:
        out[0] = 0.0
    return out


@njit(cache=True)
def _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v):
    _assemble(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v)
    return _eigvals_real(a)


@njit(cache=True)
def _all_finite(lam):
    for i in range(lam.size):
        if not (np.isfinite(lam[i].real) and np.isfinite(lam[i].imag)):
            return False
    return True


@njit(cache=True)
def _fmax(lam, eps_im, im_max):
    best = NO_ROOT
    for i in range(lam.size):
        if eps_im < lam[i].imag <= im_max:
            val = lam[i].real / abs(lam[i]) - ZETA_TOL
            if val > best:
                best = val
    return best


@njit(cache=True)
def _f_at(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v, eps_im, k_low, k_lim):
    lam = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v)
    return _fmax(lam, max(eps_im, k_low * v / b), k_lim * v / b)


@njit(cache=True)
def _golden_max(a, b, pk, pc, pa0, pa1, pd, e, r, rho, bref, eps_im, k_low, k_lim, work):
    """crossing.golden_max of f(V) on [a, b], step for step (max_iter 80)."""
    x1 = b - INVPHI * (b - a)
    x2 = a + INVPHI * (b - a)
    f1 = _f_at(work, pk, pc, pa0, pa1, pd, e, r, rho, bref, x1, eps_im, k_low, k_lim)
    f2 = _f_at(work, pk, pc, pa0, pa1, pd, e, r, rho, bref, x2, eps_im, k_low, k_lim)
    for _ in range(80):
        if b - a <= PEAK_REL_TOL * abs(0.5 * (a + b)):
            break
        if f1 >= f2:
            b = x2
            x2 = x1
            f2 = f1
            x1 = b - INVPHI * (b - a)
            f1 = _f_at(work, pk, pc, pa0, pa1, pd, e, r, rho, bref, x1, eps_im, k_low,
                       k_lim)
        else:
            a = x1
            x1 = x2
            f1 = f2
            x2 = a + INVPHI * (b - a)
            f2 = _f_at(work, pk, pc, pa0, pa1, pd, e, r, rho, bref, x2, eps_im, k_low,
                       k_lim)
    if f1 >= f2:
        return x1, f1
    return x2, f2


@njit(cache=True)
def _hump3(v0, v1, v2, f0, f1, f2):
    if not (f0 > NO_ROOT and f2 > NO_ROOT and f1 - f0 > F_TOL and f1 - f2 > F_TOL
            and f1 < 0.0):
        return False
    return max(f1, parabola_vertex(v0, v1, v2, f0, f1, f2)) >= -F_HUMP


@njit(cache=True)
def _g_of_f(f):
    z = min(max(f + ZETA_TOL, -0.999999), 0.999999)
    return 2.0 * z / np.sqrt(1.0 - z * z)


@njit(cache=True)
def _soft_peak(v, vn, fn, h_max, v_max, pk, pc, pa0, pa1, pd, e, r, rho, b, eps_im, k_low,
               k_lim, work):
    """_ss_reference._soft_peak, step for step."""
    if fn > F_HUMP:
        return np.nan
    v_prev = v
    v_a = vn
    f_a = fn
    while True:
        vt = min(v_a + h_max, v_max)
        if not vt > v_a:
            return np.nan
        ft = _f_at(work, pk, pc, pa0, pa1, pd, e, r, rho, b, vt, eps_im, k_low, k_lim)
        if f_a - ft > F_TOL:
            _, fs = _golden_max(v_prev, vt, pk, pc, pa0, pa1, pd, e, r, rho, b, eps_im,
                                k_low, k_lim, work)
            return _g_of_f(max(fs, f_a))
        if ft > F_HUMP:
            return np.nan
        v_prev = v_a
        v_a = vt
        f_a = ft


@njit(cache=True)
def _critical(lam, eps_im, im_max):
    best = -1
    for i in range(lam.size):
        if eps_im < lam[i].imag <= im_max and (
                best < 0 or lam[i].real / abs(lam[i]) > lam[best].real / abs(lam[best])):
            best = i
    return best


@njit(cache=True)
def _nearest_osc(lam, target, eps_im):
    best = -1
    d1 = np.inf
    d2 = np.inf
    for i in range(lam.size):
        if lam[i].imag > eps_im:
            dd = abs(lam[i] - target)
            if dd < d1:
                d2 = d1
                d1 = dd
                best = i
            elif dd < d2:
                d2 = dd
    return best, d1, d2


@njit(cache=True)
def _branch(sv, se, ns, v_end, lam_start, eps_im, a, pk, pc, pa0, pa1, pd, e, r, rho, b):
    v_cur = v_end
    cur = lam_start
    v_prev = v_end
    prev = cur
    have_two = False
    for j in range(ns - 1, -1, -1):
        v_goal = sv[j]
        if v_goal >= v_cur:
            continue
        h = v_cur - v_goal
        while True:
            v_try = max(v_cur - h, v_goal)
            if v_try == v_goal:
                lam = se[j].copy()
            else:
                lam = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v_try)
            if have_two:
                target = cur + (cur - prev) * ((v_try - v_cur) / (v_cur - v_prev))
            else:
                target = cur
            k, d1, d2 = _nearest_osc(lam, target, eps_im)
            if k < 0:
                return 0
            if d1 <= AMBIGUITY * d2 or v_cur - v_try <= MIN_TRACK_STEP * v_cur:
                v_prev = v_cur
                prev = cur
                v_cur = v_try
                cur = lam[k]
                have_two = True
                if v_try == v_goal:
                    break
                h = 2.0 * h
            else:
                h = 0.5 * (v_cur - v_try)
    rank = 1
    for m in range(se.shape[1]):
        lam0 = se[0, m]
        if lam0.imag > eps_im and lam0.imag < cur.imag:
            rank += 1
    return rank


@njit(cache=True)
def solve_one(mass, stiff, damp, a0, a1, a2, d, e, r, rho, b, v_min, v_max, tol, n_steps,
              k_lim, k_low):
    """One variant: (speed, frequency [Hz], 1-based branch, status, peak damping)."""
    n = mass.shape[0]
    nl = r.size
    nn = 2 * n + nl
    mbar = mass - 0.5 * rho * b * b * a2
    # singular Mbar -> failure status (np.linalg.inv raises inside numba)
    if abs(np.linalg.det(mbar)) == 0.0:
        return np.nan, np.nan, 0, 3, np.nan
    minv = np.linalg.inv(mbar)
    pk = minv @ stiff
    pc = minv @ damp
    pa0 = minv @ a0
    pa1 = minv @ a1
    pd = minv @ d
    tr = 0.0
    for i in range(n):
        tr += pk[i, i]
    tr /= n
    eps_im = 1e-4 * np.sqrt(abs(tr)) if tr != 0.0 else 1e-12
    a = np.zeros((nn, nn))
    h_max = (v_max - v_min) / n_steps
    h_min = h_max / MIN_STEP_DIVISOR
    max_samples = MIN_STEP_DIVISOR * n_steps + 2
    sv = np.empty(max_samples)
    se = np.empty((max_samples, nn), dtype=np.complex128)
    lam = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v_min)
    if not _all_finite(lam):
        return np.nan, np.nan, 0, 3, np.nan
    sv[0] = v_min
    se[0, :] = lam
    ns = 1
    fv = _fmax(lam, max(eps_im, k_low * v_min / b), k_lim * v_min / b)
    v = v_min
    if fv >= 0.0:
        i = _critical(lam, max(eps_im, k_low * v_min / b), k_lim * v_min / b)
        fr = lam[i].imag / (2.0 * np.pi) if i >= 0 else np.nan
        br = 0
        if i >= 0:
            br = _branch(sv, se, ns, v_min, lam[i], eps_im, a, pk, pc, pa0, pa1, pd, e, r,
                         rho, b)
        return v_min, fr, br, 2, np.nan
    h = h_max
    lo = 0.0
    hi = 0.0
    flo = 0.0
    fhi = 0.0
    lam_hi = lam.copy()
    found = False
    peak = np.nan
    vp = NO_ROOT
    fp = NO_ROOT
    while v < v_max and ns < max_samples:
        step = min(h, v_max - v)
        if step <= 1e-14 * v_max:
            break
        vn = v + step
        lam = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, vn)
        if not _all_finite(lam):
            return np.nan, np.nan, 0, 3, np.nan
        sv[ns] = vn
        se[ns, :] = lam
        ns += 1
        fn = _fmax(lam, max(eps_im, k_low * vn / b), k_lim * vn / b)
        if fn >= 0.0:
            lo = v
            hi = vn
            lam_hi = lam.copy()
            flo = fv
            fhi = fn
            found = True
            peak = _soft_peak(v, vn, fn, h_max, v_max, pk, pc, pa0, pa1, pd, e, r, rho, b,
                              eps_im, k_low, k_lim, a)
            break
        if _hump3(vp, v, vn, fp, fv, fn):
            v_star, f_star = _golden_max(vp, vn, pk, pc, pa0, pa1, pd, e, r, rho, b, eps_im,
                                         k_low, k_lim, a)
            if f_star >= 0.0:
                if v < v_star:
                    lo = v
                    flo = fv
                else:
                    lo = vp
                    flo = fp
                hi = v_star
                fhi = f_star
                lam_hi = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, v_star)
                found = True
                peak = _g_of_f(f_star)
                break
        if fv > NO_ROOT and fn > NO_ROOT and fn > fv:
            slope = (fn - fv) / step
            h = min(max(0.5 * (-fn) / slope, h_min), h_max)
        else:
            h = h_max
        vp = v
        fp = fv
        v = vn
        fv = fn
    if not found:
        return np.inf, np.nan, 0, 1, np.nan
    while hi - lo > tol * lo:
        w = hi - lo
        x = lo + GOLDEN * w if -flo < fhi else hi - GOLDEN * w
        lam = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, x)
        if not _all_finite(lam):
            return np.nan, np.nan, 0, 3, np.nan
        fx = _fmax(lam, max(eps_im, k_low * x / b), k_lim * x / b)
        if fx >= 0.0:
            hi = x
            fhi = fx
            lam_hi = lam.copy()
        else:
            lo = x
            flo = fx
    if flo <= NO_ROOT:
        vf = hi
    else:
        vf = lo + (hi - lo) * (-flo) / (fhi - flo)
    ic = _critical(lam_hi, max(eps_im, k_low * hi / b), k_lim * hi / b)
    lam = _eigs(a, pk, pc, pa0, pa1, pd, e, r, rho, b, vf)
    k, _, _ = _nearest_osc(lam, lam_hi[ic], eps_im)
    if k < 0:
        return vf, np.nan, 0, 0, peak
    br = _branch(sv, se, ns, vf, lam[k], eps_im, a, pk, pc, pa0, pa1, pd, e, r, rho, b)
    return vf, lam[k].imag / (2.0 * np.pi), br, 0, peak


@njit(cache=True)
def batch_serial(masses, stiffs, damps, a0, a1, a2, d, e, r, rho, b, v_min, v_max, tol,
                 n_steps, k_lim, k_low):
    nb = masses.shape[0]
    speeds = np.empty(nb)
    freqs = np.empty(nb)
    branch = np.zeros(nb, dtype=np.int64)
    status = np.zeros(nb, dtype=np.int64)
    peaks = np.empty(nb)
    for i in range(nb):
        s, f, br, st, pkd = solve_one(masses[i], stiffs[i], damps[i], a0, a1, a2, d, e, r, rho, b,
                                 v_min, v_max, tol, n_steps, k_lim, k_low)
        speeds[i] = s
        freqs[i] = f
        branch[i] = br
        status[i] = st
        peaks[i] = pkd
    return speeds, freqs, branch, status, peaks


@njit(cache=True, parallel=True)
def batch_parallel(masses, stiffs, damps, a0, a1, a2, d, e, r, rho, b, v_min, v_max, tol,
                   n_steps, k_lim, k_low):
    nb = masses.shape[0]
    speeds = np.empty(nb)
    freqs = np.empty(nb)
    branch = np.zeros(nb, dtype=np.int64)
    status = np.zeros(nb, dtype=np.int64)
    peaks = np.empty(nb)
    for i in prange(nb):
        s, f, br, st, pkd = solve_one(masses[i], stiffs[i], damps[i], a0, a1, a2, d, e, r, rho, b,
                                 v_min, v_max, tol, n_steps, k_lim, k_low)
        speeds[i] = s
        freqs[i] = f
        branch[i] = br
        status[i] = st
        peaks[i] = pkd
    return speeds, freqs, branch, status, peaks
