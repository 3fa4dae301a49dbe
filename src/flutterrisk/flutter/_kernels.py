"""numba kernels of the p-k method (private; use :mod:`.pk` / :mod:`.batch`).

Each kernel has a plain NumPy counterpart in :mod:`._pk_numpy`; the tests compare
them. Conventions as in :mod:`._pk_numpy`: ``Q^R`` and ``Q^I / k`` come from the
piecewise-cubic coefficient arrays of :class:`._pk_numpy.AeroTable`.

The batch kernel follows every branch from speed to speed by a Newton iteration on
the p-k equation augmented with a normalisation,

    [ T(p)     T'(p) u ] [du]     [ T(p) u     ]
    [ w^H      0       ] [dp] = - [ w^H u - 1  ],
    T(p) = M p^2 + (C - (rho b V/2) Q^I(k)/k) p + (K - q Q^R(k)),  k = |Im p| b / V,

with the aerodynamic matrices re-evaluated at the current ``k`` each step (frozen in
the Jacobian), so the fixed point is the consistent p-k root. ``w`` is the branch's
eigenvector at the previous speed, which keeps the iteration on that branch through
frequency crossings. A step whose result has ``MAC < 0.8`` with the previous vector,
or two branches on the same root, falls back to the eigenvalue-based selection of the
reference (full companion-form eigenproblem, ``numpy.linalg.eig`` in nopython mode).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LN2 = math.log(2.0)
INVPHI = (math.sqrt(5.0) - 1.0) / 2.0  # golden section, as crossing.golden_max

# status codes of the batch kernel
OK = 0
NO_FLUTTER = 1
FAIL_CONVERGENCE = 2
FAIL_TRACKING = 3
FAIL_REFINE = 4


@njit(cache=True)
def eval_coefficients(kt, c, k, out):
    """``out = Q(k)`` from a cubic coefficient array ``c`` (linear continuation outside)."""
    nseg = c.shape[0]
    n = c.shape[2]
    if k <= kt[0]:
        t = k - kt[0]
        for a in range(n):
            for b in range(n):
                out[a, b] = c[0, 3, a, b] + c[0, 2, a, b] * t
        return
    if k >= kt[kt.size - 1]:
        h = kt[kt.size - 1] - kt[kt.size - 2]
        t = k - kt[kt.size - 1]
        j = nseg - 1
        for a in range(n):
            for b in range(n):
                c0 = c[j, 0, a, b]
                c1 = c[j, 1, a, b]
                c2 = c[j, 2, a, b]
                end = ((c0 * h + c1) * h + c2) * h + c[j, 3, a, b]
                slope = (3.0 * c0 * h + 2.0 * c1) * h + c2
                out[a, b] = end + slope * t
        return
    lo = 0
    hi = kt.size - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if kt[mid] <= k:
            lo = mid
        else:
            hi = mid
    j = min(lo, nseg - 1)
    t = k - kt[j]
    for a in range(n):
        for b in range(n):
            out[a, b] = ((c[j, 0, a, b] * t + c[j, 1, a, b]) * t + c[j, 2, a, b]) * t \
                + c[j, 3, a, b]


@njit(cache=True)
def damping_frequency(p, v, b):
    """``(g, f_Hz)`` in NASTRAN's convention (see ``_pk_numpy.damping_frequency``)."""
    if abs(p.imag) > 1e-9 * max(abs(p), 1e-300):
        return 2.0 * p.real / abs(p.imag), abs(p.imag) / (2.0 * math.pi)
    return 2.0 * b * p.real / (v * LN2), 0.0


@njit(cache=True)
def pk_state_matrix(minv, c, kk, qr, qik, rho, b, v):
    """Complex first-order matrix ``A`` (``p x = A x``, ``x = [u, p u]``)."""
    n = kk.shape[0]
    qd = 0.5 * rho * v * v
    cd = 0.5 * rho * b * v
    keff = kk - qd * qr
    ceff = c - cd * qik
    a = np.zeros((2 * n, 2 * n), dtype=np.complex128)
    mk = minv @ keff
    mc = minv @ ceff
    for i in range(n):
        a[i, n + i] = 1.0
        for j in range(n):
            a[n + i, j] = -mk[i, j]
            a[n + i, n + j] = -mc[i, j]
    return a


@njit(cache=True)
def _mac(u, w):
    num = 0.0j
    nu = 0.0
    nw = 0.0
    for i in range(u.size):
        num += np.conj(w[i]) * u[i]
        nu += u[i].real ** 2 + u[i].imag ** 2
        nw += w[i].real ** 2 + w[i].imag ** 2
    if nu <= 0.0 or nw <= 0.0:
        return 0.0
    return (num.real ** 2 + num.imag ** 2) / (nu * nw)


@njit(cache=True)
def _normalise(u):
    j = 0
    big = -1.0
    for i in range(u.size):
        a = abs(u[i])
        if a > big:
            big = a
            j = i
    if big > 0.0:
        return u / u[j]
    return u.copy()


@njit(cache=True)
def pk_root_eig(minv, c, kk, kt, cr, ci, rho, b, v, p0, u0, omega_scale, tol, max_iter,
                k_real):
    """Same algorithm as ``_pk_numpy.pk_branch_reference`` (companion form + eig)."""
    n = kk.shape[0]
    qr = np.empty((n, n))
    qik = np.empty((n, n))
    k = abs(p0.imag) * b / v
    pg = p0
    p = p0
    u = u0.copy()
    for it in range(1, max_iter + 1):
        eval_coefficients(kt, cr, k, qr)
        eval_coefficients(kt, ci, k, qik)
        a = pk_state_matrix(minv, c, kk, qr, qik, rho, b, v)
        lam, x = np.linalg.eig(a)
        best = -1e300
        bi = -1
        for i in range(2 * n):
            if lam[i].imag < -1e-12 * abs(lam[i]):
                continue
            sc = _mac(x[:n, i], u0) - 0.5 * abs(lam[i] - pg) / (abs(pg) + omega_scale)
            if sc > best:
                best = sc
                bi = i
        p = lam[bi]
        if abs(p.imag) <= 1e-12 * abs(p):
            p = complex(p.real, 0.0)
        u = x[:n, bi].copy()
        k_new = abs(p.imag) * b / v
        if abs(k_new - k) <= tol * max(k_new, 1e-3):
            if 0.0 < k_new < k_real:
                eval_coefficients(kt, cr, 0.0, qr)
                eval_coefficients(kt, ci, 0.0, qik)
                a = pk_state_matrix(minv, c, kk, qr, qik, rho, b, v)
                lam, x = np.linalg.eig(a)
                best = -1e300
                bi = -1
                for i in range(2 * n):
                    if abs(lam[i].imag) > 1e-12 * abs(lam[i]):
                        continue
                    sc = _mac(x[:n, i], u0) - 0.5 * abs(lam[i] - p) / (abs(p) + omega_scale)
                    if sc > best:
                        best = sc
                        bi = i
                if bi >= 0:
                    return complex(lam[bi].real, 0.0), _normalise(x[:n, bi].copy()), 0.0, \
                        it, True
            return p, _normalise(u), k_new, it, True
        if it <= 20:
            k = k_new
        else:
            k = 0.5 * (k + k_new)
        pg = p
    return p, _normalise(u), abs(p.imag) * b / v, max_iter, False


@njit(cache=True)
def _solve_inplace(a, rhs):
    """Gaussian elimination with partial pivoting; ``a`` and ``rhs`` are overwritten.

    Returns False for a singular matrix.
    """
    n = a.shape[0]
    for col in range(n):
        piv = col
        z = a[col, col]
        big = z.real * z.real + z.imag * z.imag  # |z|^2: no hypot in the pivot search
        for r in range(col + 1, n):
            z = a[r, col]
            v = z.real * z.real + z.imag * z.imag
            if v > big:
                big = v
                piv = r
        if big == 0.0:
            return False
        if piv != col:
            for j in range(n):
                tmp = a[col, j]
                a[col, j] = a[piv, j]
                a[piv, j] = tmp
            tmp = rhs[col]
            rhs[col] = rhs[piv]
            rhs[piv] = tmp
        inv = 1.0 / a[col, col]
        for r in range(col + 1, n):
            f = a[r, col] * inv
            if f != 0.0:
                for j in range(col + 1, n):
                    a[r, j] -= f * a[col, j]
                rhs[r] -= f * rhs[col]
    for r in range(n - 1, -1, -1):
        s = rhs[r]
        for j in range(r + 1, n):
            s -= a[r, j] * rhs[j]
        rhs[r] = s / a[r, r]
    return True


@njit(cache=True)
def newton_inplace(m, c, kk, kt, cr, ci, rho, b, v, p0, w, u, tol, max_iter, qr, qik, jac,
                   rhs):
    """Allocation-free Newton iteration for one p-k root (see module docstring).

    ``u`` holds the starting vector on entry and the root's vector (``w^H u = 1``) on
    exit. Returns ``(p, converged, iterations)``.
    """
    n = kk.shape[0]
    p = p0
    s = 0.0j
    for i in range(n):
        s += np.conj(w[i]) * u[i]
    if abs(s) == 0.0:
        return p0, False, 0
    for i in range(n):
        u[i] /= s
    qd = 0.5 * rho * v * v
    cd = 0.5 * rho * b * v
    for it in range(1, max_iter + 1):
        k = abs(p.imag) * b / v
        eval_coefficients(kt, cr, k, qr)
        eval_coefficients(kt, ci, k, qik)
        p2 = p * p
        for a in range(n):
            r = 0.0j
            d = 0.0j
            for bb in range(n):
                ce = c[a, bb] - cd * qik[a, bb]
                t = m[a, bb] * p2 + ce * p + (kk[a, bb] - qd * qr[a, bb])
                jac[a, bb] = t
                r += t * u[bb]
                d += (2.0 * m[a, bb] * p + ce) * u[bb]
            rhs[a] = -r
            jac[a, n] = d
        su = 0.0j
        for bb in range(n):
            cw = np.conj(w[bb])
            jac[n, bb] = cw
            su += cw * u[bb]
        jac[n, n] = 0.0
        rhs[n] = 1.0 - su
        if not _solve_inplace(jac, rhs):
            return p, False, it
        for bb in range(n):
            u[bb] += rhs[bb]
        p_new = p + rhs[n]
        # diverging iterate: give up early (also keeps NaN/denormal arithmetic out)
        if not (math.isfinite(p_new.real) and math.isfinite(p_new.imag)) or \
                abs(p_new - p0) > 10.0 * abs(p0) + 1.0:
            return p_new, False, it
        # a real root stays real (no spurious complex drift)
        if p.imag == 0.0 or abs(p_new.imag) <= 1e-10 * abs(p_new):
            p_new = complex(p_new.real, 0.0)
        if abs(p_new - p) <= tol * max(abs(p_new), 1e-8):
            if p_new.imag < 0.0:
                # the conjugate pair (p*, u*) is the upper-half-plane root
                p_new = np.conj(p_new)
                for bb in range(n):
                    u[bb] = np.conj(u[bb])
            return p_new, True, it
        p = p_new
    return p, False, max_iter


@njit(cache=True)
def pk_root_newton(m, c, kk, kt, cr, ci, rho, b, v, p0, u0, w, tol, max_iter, qr, qik,
                   jac, rhs):
    """Newton iteration for one p-k root (wrapper of :func:`newton_inplace`).

    Parameters
    ----------
    p0, u0 : complex, (n,) complex
        Starting root and vector.
    w : (n,) complex
        Normalisation vector (``w^H u = 1``), the branch's previous eigenvector.
    qr, qik : (n, n) float work arrays; jac (n+1, n+1) complex, rhs (n+1,) complex work.

    Returns
    -------
    p, u, converged
    """
    u = u0.copy()
    p, ok, _ = newton_inplace(m, c, kk, kt, cr, ci, rho, b, v, p0, w, u, tol, max_iter, qr, qik,
                           jac, rhs)
    return p, u, ok


@njit(cache=True)
def _normalise_into(u, out):
    j = 0
    big = -1.0
    for i in range(u.size):
        a = abs(u[i])
        if a > big:
            big = a
            j = i
    piv = u[j] if big > 0.0 else 1.0
    for i in range(u.size):
        out[i] = u[i] / piv


@njit(cache=True)
def in_vacuo(m, kk):
    """In-vacuo omega (ascending, >= 0) and mass-normalised modes (columns), via Cholesky."""
    n = m.shape[0]
    ell = np.linalg.cholesky(m)
    li = np.linalg.inv(ell)
    a = li @ kk @ li.T
    a = 0.5 * (a + a.T)
    w2, y = np.linalg.eigh(a)
    phi = li.T @ y
    om = np.empty(n)
    for i in range(n):
        om[i] = math.sqrt(max(w2[i], 0.0))
    return om, phi


@njit(cache=True)
def _crossing_target(ga, gb, g_tol):
    """Twin of :func:`flutterrisk.flutter.crossing.crossing_target` (NaN: none)."""
    target = 0.0 if ga < -g_tol else 0.5 * g_tol
    if ga < target < gb and gb - ga > g_tol:
        return target
    return np.nan


@njit(cache=True)
def parabola_vertex(v0, v1, v2, g0, g1, g2):
    """Twin of :func:`flutterrisk.flutter.crossing.parabola_vertex` (also used by the
    state-space kernels)."""
    d01 = (g1 - g0) / (v1 - v0)
    d12 = (g2 - g1) / (v2 - v1)
    a = (d12 - d01) / (v2 - v0)
    if not a < 0.0:
        return g1
    bc = d01 - a * (v0 + v1)
    vs = -bc / (2.0 * a)
    return a * vs * vs + bc * vs + (g0 - a * v0 * v0 - bc * v0)


@njit(cache=True)
def _is_hump(v0, v1, v2, g0, g1, g2, g_tol, hump_tol):
    """Twin of :func:`flutterrisk.flutter.crossing.is_hump`."""
    if not (g1 - g0 > g_tol and g1 - g2 > g_tol):
        return False
    if (not math.isnan(_crossing_target(g0, g1, g_tol))) or \
            (not math.isnan(_crossing_target(g1, g2, g_tol))) or g1 > 0.0:
        return False
    return max(g1, parabola_vertex(v0, v1, v2, g0, g1, g2)) >= -hump_tol


@njit(cache=True)
def _fill_bracket(vs, ps, us, j, v0, v1, v2, p0, p1, p2, u0, u1, u2):
    """Branch ``j``'s samples at three speeds into the bracket work arrays."""
    vs[0] = v0
    vs[1] = v1
    vs[2] = v2
    ps[0] = p0[j]
    ps[1] = p1[j]
    ps[2] = p2[j]
    us[:, 0] = u0[:, j]
    us[:, 1] = u1[:, j]
    us[:, 2] = u2[:, j]


@njit(cache=True)
def _branch_at(m, c, kk, kt, cr, ci, rho, b, v, vs, ps, us, nseg, tol_refine, tol,
               max_iter, minv, ws, k_real, qr, qik, jac, rhs, counters):
    """Root of one branch at ``v`` inside the sampled bracket ``vs[0] .. vs[nseg]``.

    The start is the linear interpolation of the sampled roots ``ps`` on the segment
    holding ``v``, the MAC reference that segment's lower vector (``us[:, s]``); Newton
    first, the eigenvalue-based iteration when it fails (as the crossing refinement).
    """
    s = 0
    if nseg > 1 and v > vs[1]:
        s = 1
    t = (v - vs[s]) / (vs[s + 1] - vs[s])
    guess = (1.0 - t) * ps[s] + t * ps[s + 1]
    wa = us[:, s].copy()
    p, u, ok = pk_root_newton(m, c, kk, kt, cr, ci, rho, b, v, guess, wa, wa, tol_refine,
                              max_iter, qr, qik, jac, rhs)
    if not ok:
        counters[2] += 1
        p, u, _, _, ok = pk_root_eig(minv, c, kk, kt, cr, ci, rho, b, v, guess, wa, ws, tol,
                                     max_iter, k_real)
    counters[3] += 1
    return p, u, ok


@njit(cache=True)
def _golden_peak(m, c, kk, kt, cr, ci, rho, b, vs, ps, us, nseg, tol_refine, tol,
                 max_iter, minv, ws, k_real, qr, qik, jac, rhs, counters, rel_tol):
    """Twin of :func:`flutterrisk.flutter.crossing.golden_max` on ``g(V)`` of a branch.

    Returns
    -------
    v_peak, g_peak, converged (every root solved)
    """
    a = vs[0]
    bnd = vs[nseg]
    allok = True
    x1 = bnd - INVPHI * (bnd - a)
    x2 = a + INVPHI * (bnd - a)
    p, _, ok = _branch_at(m, c, kk, kt, cr, ci, rho, b, x1, vs, ps, us, nseg, tol_refine,
                          tol, max_iter, minv, ws, k_real, qr, qik, jac, rhs, counters)
    allok = allok and ok
    f1, _ = damping_frequency(p, x1, b)
    p, _, ok = _branch_at(m, c, kk, kt, cr, ci, rho, b, x2, vs, ps, us, nseg, tol_refine,
                          tol, max_iter, minv, ws, k_real, qr, qik, jac, rhs, counters)
    allok = allok and ok
    f2, _ = damping_frequency(p, x2, b)
    for _ in range(80):
        if bnd - a <= rel_tol * abs(0.5 * (a + bnd)):
            break
        if f1 >= f2:
            bnd = x2
            x2 = x1
            f2 = f1
            x1 = bnd - INVPHI * (bnd - a)
            p, _, ok = _branch_at(m, c, kk, kt, cr, ci, rho, b, x1, vs, ps, us, nseg,
                                  tol_refine, tol, max_iter, minv, ws, k_real, qr, qik, jac,
                                  rhs, counters)
            allok = allok and ok
            f1, _ = damping_frequency(p, x1, b)
        else:
            a = x1
            x1 = x2
            f1 = f2
            x2 = a + INVPHI * (bnd - a)
            p, _, ok = _branch_at(m, c, kk, kt, cr, ci, rho, b, x2, vs, ps, us, nseg,
                                  tol_refine, tol, max_iter, minv, ws, k_real, qr, qik, jac,
                                  rhs, counters)
            allok = allok and ok
            f2, _ = damping_frequency(p, x2, b)
    if f1 >= f2:
        return x1, f1, allok
    return x2, f2, allok


@njit(cache=True)
def _refine_root(m, c, kk, kt, cr, ci, rho, b, va, vb, fa, fb, vs, ps, us, nseg, tgt,
                 speed_tol, tol_refine, tol, max_iter, minv, ws, k_real, qr, qik, jac, rhs,
                 counters):
    """Illinois regula falsi on ``g(V) - tgt`` in ``[va, vb]`` (``fa < 0 < fb``).

    Returns
    -------
    v, p, u, converged
    """
    side = 0
    vf = vb
    pf = ps[nseg]
    uf = us[:, nseg].copy()
    vm_old = np.nan
    for _ in range(60):
        vm = (va * fb - vb * fa) / (fb - fa)
        pm, um, _ok = _branch_at(m, c, kk, kt, cr, ci, rho, b, vm, vs, ps, us, nseg,
                                tol_refine, tol, max_iter, minv, ws, k_real, qr, qik, jac,
                                rhs, counters)
        gm, _ = damping_frequency(pm, vm, b)
        fm = gm - tgt
        vf = vm
        pf = pm
        uf = um
        if fm == 0.0 or abs(vm - vm_old) <= 0.1 * speed_tol * vm or \
                vb - va <= speed_tol * vm:
            return vf, pf, uf, True
        vm_old = vm
        if (fm > 0.0) == (fb > 0.0):
            vb = vm
            fb = fm
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            va = vm
            fa = fm
            if side == -1:
                fb *= 0.5
            side = -1
    return vf, pf, uf, False


@njit(cache=True)
def _sweep_step(m, c, kk, kt, cr, ci, rho, b, vel, iv, tol_sweep, tol, max_iter, k_real,
                minv, omega, ws, fixed, p_fixed, p_prev, p_prev2, p_prev3, u_prev, qr, qik,
                jac, rhs, uw, p_new, u_new, conv_new, counters):
    """Roots of every branch at ``vel[iv]``, continued from the previous speeds."""
    n = m.shape[0]
    v = vel[iv]
    mac_min = 0.5 if iv == 0 else 0.8
    for j in range(n):
        if fixed[j]:
            p_new[j] = p_fixed[j]
            conv_new[j] = True
            u_new[:, j] = u_prev[:, j]
            continue
        guess = p_prev[j]
        if iv >= 3 and p_prev[j].imag != 0.0 and p_prev2[j].imag != 0.0 and \
                p_prev3[j].imag != 0.0:
            # quadratic (Lagrange) extrapolation through the last three speeds
            x0, x1, x2 = vel[iv - 1], vel[iv - 2], vel[iv - 3]
            l0 = (v - x1) * (v - x2) / ((x0 - x1) * (x0 - x2))
            l1 = (v - x0) * (v - x2) / ((x1 - x0) * (x1 - x2))
            l2 = (v - x0) * (v - x1) / ((x2 - x0) * (x2 - x1))
            guess = l0 * p_prev[j] + l1 * p_prev2[j] + l2 * p_prev3[j]
        elif iv >= 2 and p_prev[j].imag != 0.0 and p_prev2[j].imag != 0.0:
            r = (v - vel[iv - 1]) / (vel[iv - 1] - vel[iv - 2])
            guess = p_prev[j] + r * (p_prev[j] - p_prev2[j])
        w = u_prev[:, j]
        for i in range(n):
            uw[i] = w[i]
        p, ok, nit = newton_inplace(m, c, kk, kt, cr, ci, rho, b, v, guess, w, uw,
                                    tol_sweep, max_iter, qr, qik, jac, rhs)
        u = uw
        counters[0] += 1
        counters[4] += nit
        # in-vacuo rigid-body modes are degenerate: no MAC test against them
        rigid0 = iv == 0 and omega[j] <= 1e-6 * max(omega[n - 1], 1e-300)
        if (not ok) or (_mac(u, w) < mac_min and not rigid0) or \
                0.0 < abs(p.imag) * b / v < k_real:
            # no consistent complex root nearby: a real root (k = 0) is often the
            # continuation (NASTRAN reports such roots as real)
            counters[1] += 1
            p, u, ok = pk_root_newton(m, c, kk, kt, cr, ci, rho, b, v,
                                      complex(p_prev[j].real, 0.0), w, w, tol_sweep,
                                      max_iter, qr, qik, jac, rhs)
            if (not ok) or _mac(u, w) < 0.5:
                # last cheap try: the complex conjugate side / previous root unextrapolated
                p, u, ok = pk_root_newton(m, c, kk, kt, cr, ci, rho, b, v,
                                          complex(p_prev[j].real, abs(p_prev[j].imag)
                                                  + 0.1 * ws), w, w, tol_sweep,
                                          max_iter, qr, qik, jac, rhs)
                if ok and (_mac(u, w) < 0.5 or 0.0 < abs(p.imag) * b / v < k_real):
                    ok = False
            if not ok:
                counters[2] += 1
                p, u, _, _, ok = pk_root_eig(minv, c, kk, kt, cr, ci, rho, b, v,
                                             p_prev[j], u_prev[:, j], ws, tol,
                                             min(max_iter, 3), k_real)
        p_new[j] = p
        conv_new[j] = ok
        _normalise_into(u, u_new[:, j])
    # two branches on one root: redo both with the eigenvalue-based selection
    for i in range(n):
        for j in range(i + 1, n):
            if fixed[i] or fixed[j]:
                continue
            if abs(p_new[i] - p_new[j]) <= 1e-7 * max(abs(p_new[i]), 1e-12):
                for jj in (i, j):
                    counters[2] += 1
                    p, u, _, _, ok = pk_root_eig(minv, c, kk, kt, cr, ci, rho, b, v,
                                                 p_prev[jj], u_prev[:, jj], ws, tol,
                                                 min(max_iter, 8), k_real)
                    p_new[jj] = p
                    conv_new[jj] = ok
                    u_new[:, jj] = u


@njit(cache=True)
def flutter_one(m, kk, c, kt, cr, ci, rho, b, vel, speed_tol, tol, max_iter, g_tol,
                hump_tol, k_real, part_out, counters):
    """Complete p-k flutter solution of one variant (sweep started from in-vacuo roots).

    Returns
    -------
    speed, freq_hz, mode (1-based, 0 none), status code, soft, peak damping
        ``part_out`` receives the participation ``M_ii |u_i|^2`` (normalised) of the
        flutter eigenvector; ``counters`` (int64, 5) accumulates the number of Newton
        root solves, real-axis retries, eigenvalue-based fallbacks, refinement steps and
        Newton iterations of the sweep.
    """
    n = m.shape[0]
    p0 = np.empty(0, dtype=np.complex128)
    u0 = np.empty((0, 0), dtype=np.complex128)
    return flutter_sweep(m, kk, c, kt, cr, ci, rho, b, vel, speed_tol, tol, max_iter,
                         g_tol, hump_tol, k_real, part_out, counters, p0, u0,
                         np.empty(n, dtype=np.complex128), np.empty((n, n), dtype=np.complex128))


@njit(cache=True)
def _participation(m, u, out):
    s = 0.0
    for i in range(m.shape[0]):
        out[i] = abs(m[i, i]) * (u[i].real ** 2 + u[i].imag ** 2)
        s += out[i]
    for i in range(m.shape[0]):
        out[i] /= s


@njit(cache=True)
def flutter_sweep(m, kk, c, kt, cr, ci, rho, b, vel, speed_tol, tol, max_iter, g_tol,
                  hump_tol, k_real, part_out, counters, p_start, u_start, p_end, u_end):
    """:func:`flutter_one` with a given start and the end state of the sweep.

    ``p_start`` (n,) / ``u_start`` (n, n), column j = branch j: roots and eigenvectors
    of every branch near ``vel[0]`` (the end state of an earlier sweep of the same
    problem), used instead of the in-vacuo roots as the first guesses and MAC
    references; empty arrays (size 0): start from the in-vacuo roots. ``p_end`` /
    ``u_end`` (n,) / (n, n) receive the roots and eigenvectors (largest entry 1) of every branch at
    the last speed before the reported crossing (the last speed when there is none).

    Crossings follow :mod:`flutterrisk.flutter.crossing`: a sign change of ``g``
    between two speeds, or a hump (sampled maximum within ``hump_tol`` of zero)
    whose golden-section peak decides. A sign change or hump found at ``vel[iv]``
    lies below ``vel[iv]``, but a hump at ``vel[iv]`` itself (bracket up to
    ``vel[iv + 1]``) may cross lower, and a sign change's branch may turn back at
    ``vel[iv + 1]`` (soft): so one more speed is solved before the lowest is returned.

    A sweep restarted just above a crossing from the in-vacuo roots has to find every
    branch at a high speed from a poor guess (Newton fails, the eigenvalue-based
    fallback runs for many branches and speeds: ~0.1 s against ~5 ms on the tail-gen 2
    model), and may land on another root; continuing from the tracked roots is the
    sweep it continues.
    """
    n = m.shape[0]
    warm = p_start.shape[0] == n and u_start.shape[0] == n
    nv = vel.size
    # the sweep only needs the sign of g: a looser Newton tolerance there, a tighter
    # one where the crossing is refined
    tol_sweep = min(10.0 * tol, 1e-3)
    tol_refine = 0.1 * tol
    peak_tol = 0.1 * speed_tol
    minv = np.linalg.inv(m)
    omega, phi = in_vacuo(m, kk)
    el = 0.0
    cnt = 0
    for i in range(n):
        if omega[i] > 1e-6 * max(omega[n - 1], 1e-300):
            el += omega[i]
            cnt += 1
    ws = 0.1 * el / cnt if cnt > 0 else 1.0
    qr = np.empty((n, n))
    qik = np.empty((n, n))
    jac = np.empty((n + 1, n + 1), dtype=np.complex128)
    rhs = np.empty(n + 1, dtype=np.complex128)
    uw = np.empty(n, dtype=np.complex128)
    conv_new = np.ones(n, dtype=np.bool_)
    conv_prev = np.ones(n, dtype=np.bool_)
    conv_prev2 = np.ones(n, dtype=np.bool_)
    conv_nx = np.ones(n, dtype=np.bool_)
    p_prev = np.empty(n, dtype=np.complex128)
    p_prev2 = np.empty(n, dtype=np.complex128)
    p_prev3 = np.empty(n, dtype=np.complex128)
    u_prev = np.empty((n, n), dtype=np.complex128)  # column j = branch j
    u_prev2 = np.empty((n, n), dtype=np.complex128)
    g_prev = np.empty(n)
    f_prev = np.empty(n)
    g_prev2 = np.full(n, np.nan)
    f_prev2 = np.zeros(n)
    p_new = np.empty(n, dtype=np.complex128)
    u_new = np.empty((n, n), dtype=np.complex128)
    g_new = np.empty(n)
    f_new = np.empty(n)
    p_nx = np.empty(n, dtype=np.complex128)
    u_nx = np.empty((n, n), dtype=np.complex128)
    vs = np.empty(3)
    ps = np.empty(3, dtype=np.complex128)
    us = np.empty((n, 3), dtype=np.complex128)
    for j in range(n):
        p_prev[j] = p_start[j] if warm else 1j * omega[j]
        for i in range(n):
            u_prev[i, j] = u_start[i, j] if warm else phi[i, j]
    # branches on a coordinate with no aerodynamic and no structural coupling (e.g.
    # in-plane modes without aerodynamic forces) keep their in-vacuo root at every speed
    fixed = np.zeros(n, dtype=np.bool_)
    p_fixed = np.zeros(n, dtype=np.complex128)
    qscale = 0.0
    for jj in range(cr.shape[0]):
        for a in range(n):
            for bb in range(n):
                qscale = max(qscale, abs(cr[jj, 3, a, bb]), abs(ci[jj, 3, a, bb]))
    for j in range(n):
        ic = 0
        for i in range(n):
            if abs(phi[i, j]) > abs(phi[ic, j]):
                ic = i
        coupled = False
        for i in range(n):
            if i != ic and (abs(phi[i, j]) > 1e-12 * abs(phi[ic, j]) or m[i, ic] != 0.0
                            or kk[i, ic] != 0.0 or c[i, ic] != 0.0 or c[ic, i] != 0.0):
                coupled = True
        if not coupled:
            for jj in range(cr.shape[0]):
                for m4 in range(4):
                    for i in range(n):
                        if max(abs(cr[jj, m4, i, ic]), abs(cr[jj, m4, ic, i]),
                               abs(ci[jj, m4, i, ic]), abs(ci[jj, m4, ic, i])) > \
                                1e-12 * qscale:
                            coupled = True
        if not coupled:
            disc = complex(c[ic, ic] ** 2 - 4.0 * m[ic, ic] * kk[ic, ic], 0.0)
            root = (-c[ic, ic] + np.sqrt(disc)) / (2.0 * m[ic, ic])
            if root.imag < 0.0:
                root = np.conj(root)
            fixed[j] = True
            p_fixed[j] = root
    status = OK
    skipped = False
    for iv in range(nv):
        v = vel[iv]
        _sweep_step(m, c, kk, kt, cr, ci, rho, b, vel, iv, tol_sweep, tol, max_iter, k_real,
                    minv, omega, ws, fixed, p_fixed, p_prev, p_prev2, p_prev3, u_prev, qr,
                    qik, jac, rhs, uw, p_new, u_new, conv_new, counters)
        for j in range(n):
            g, f = damping_frequency(p_new[j], v, b)
            g_new[j] = g
            f_new[j] = f
        if iv > 0:
            best_v = np.inf
            best_f = np.nan
            best_j = -1
            best_soft = False
            best_peak = np.nan
            best_lo = iv - 1  # index of the last table speed below the best crossing
            best_sign = False
            for j in range(n):
                # a crossing needs oscillatory, converged roots at both speeds
                if not (f_prev[j] > 0.0 and f_new[j] > 0.0):
                    continue
                tgt = _crossing_target(g_prev[j], g_new[j], g_tol)
                if math.isnan(tgt):
                    continue
                if not (conv_prev[j] and conv_new[j]):
                    skipped = True
                    continue
                vs[0] = vel[iv - 1]
                vs[1] = v
                ps[0] = p_prev[j]
                ps[1] = p_new[j]
                us[:, 0] = u_prev[:, j]
                us[:, 1] = u_new[:, j]
                vf, pf, uf, conv = _refine_root(
                    m, c, kk, kt, cr, ci, rho, b, vel[iv - 1], v, g_prev[j] - tgt,
                    g_new[j] - tgt, vs, ps, us, 1, tgt, speed_tol, tol_refine, tol,
                    max_iter, minv, ws, k_real, qr, qik, jac, rhs, counters)
                if not conv:
                    status = FAIL_REFINE
                if vf < best_v:
                    best_v = vf
                    best_f = abs(pf.imag) / (2.0 * math.pi)
                    best_j = j
                    best_lo = iv - 1
                    best_sign = True
                    best_soft = False
                    best_peak = np.nan
                    _participation(m, uf, part_out)
            if iv >= 2:
                # humps at the previous speed: bracket vel[iv-2] .. vel[iv]
                for j in range(n):
                    if fixed[j] or not (f_prev2[j] > 0.0 and f_prev[j] > 0.0
                                        and f_new[j] > 0.0):
                        continue
                    if not _is_hump(vel[iv - 2], vel[iv - 1], v, g_prev2[j], g_prev[j],
                                    g_new[j], g_tol, hump_tol):
                        continue
                    if not (conv_prev2[j] and conv_prev[j] and conv_new[j]):
                        skipped = True
                        continue
                    _fill_bracket(vs, ps, us, j, vel[iv - 2], vel[iv - 1], v, p_prev2,
                                  p_prev, p_new, u_prev2, u_prev, u_new)
                    vp, gp, okp = _golden_peak(m, c, kk, kt, cr, ci, rho, b, vs, ps, us, 2,
                                               tol_refine, tol, max_iter, minv, ws, k_real,
                                               qr, qik, jac, rhs, counters, peak_tol)
                    if not okp:
                        skipped = True
                        continue
                    tgt = _crossing_target(g_prev2[j], gp, g_tol)
                    if math.isnan(tgt) or not vp < best_v:
                        continue
                    vf, pf, uf, conv = _refine_root(
                        m, c, kk, kt, cr, ci, rho, b, vel[iv - 2], vp, g_prev2[j] - tgt,
                        gp - tgt, vs, ps, us, 2, tgt, speed_tol, tol_refine, tol, max_iter,
                        minv, ws, k_real, qr, qik, jac, rhs, counters)
                    if not conv:
                        status = FAIL_REFINE
                    if vf < best_v:
                        best_v = vf
                        best_f = abs(pf.imag) / (2.0 * math.pi)
                        best_j = j
                        best_lo = iv - 2 if vf < vel[iv - 1] else iv - 1
                        best_sign = False
                        best_soft = True
                        best_peak = gp
                        _participation(m, uf, part_out)
            if best_j >= 0:
                if iv + 1 < nv:
                    # one speed more: a hump at vel[iv] may cross lower, and the best
                    # sign change may turn back (soft)
                    _sweep_step(m, c, kk, kt, cr, ci, rho, b, vel, iv + 1, tol_sweep, tol,
                                max_iter, k_real, minv, omega, ws, fixed, p_fixed, p_new,
                                p_prev, p_prev2, u_new, qr, qik, jac, rhs, uw, p_nx, u_nx,
                                conv_nx, counters)
                    vn = vel[iv + 1]
                    for j in range(n):
                        if fixed[j]:
                            continue
                        gx, fx = damping_frequency(p_nx[j], vn, b)
                        if not (f_prev[j] > 0.0 and f_new[j] > 0.0 and fx > 0.0):
                            continue
                        _fill_bracket(vs, ps, us, j, vel[iv - 1], v, vn, p_prev, p_new,
                                      p_nx, u_prev, u_new, u_nx)
                        hump = _is_hump(vel[iv - 1], v, vn, g_prev[j], g_new[j], gx, g_tol,
                                        hump_tol)
                        turn = (best_sign and j == best_j and gx < g_new[j] - g_tol
                                and g_new[j] <= hump_tol)
                        if not (hump or turn):
                            continue
                        if not (conv_prev[j] and conv_new[j] and conv_nx[j]):
                            skipped = True
                            continue
                        vp, gp, okp = _golden_peak(m, c, kk, kt, cr, ci, rho, b, vs, ps, us,
                                                   2, tol_refine, tol, max_iter, minv, ws,
                                                   k_real, qr, qik, jac, rhs, counters,
                                                   peak_tol)
                        if not okp:
                            skipped = True
                            continue
                        if turn:
                            best_soft = gp <= hump_tol
                            best_peak = gp if best_soft else np.nan
                            continue
                        tgt = _crossing_target(g_prev[j], gp, g_tol)
                        if math.isnan(tgt) or not vp < best_v:
                            continue
                        vf, pf, uf, conv = _refine_root(
                            m, c, kk, kt, cr, ci, rho, b, vel[iv - 1], vp, g_prev[j] - tgt,
                            gp - tgt, vs, ps, us, 2, tgt, speed_tol, tol_refine, tol,
                            max_iter, minv, ws, k_real, qr, qik, jac, rhs, counters)
                        if not conv:
                            status = FAIL_REFINE
                        if vf < best_v:
                            best_v = vf
                            best_f = abs(pf.imag) / (2.0 * math.pi)
                            best_j = j
                            best_lo = iv - 1 if vf < v else iv
                            best_sign = False
                            best_soft = True
                            best_peak = gp
                            _participation(m, uf, part_out)
                if skipped:
                    status = FAIL_CONVERGENCE
                for j in range(n):
                    if best_lo == iv - 2:
                        p_end[j] = p_prev2[j]
                        u_end[:, j] = u_prev2[:, j]
                    elif best_lo == iv - 1:
                        p_end[j] = p_prev[j]
                        u_end[:, j] = u_prev[:, j]
                    else:
                        p_end[j] = p_new[j]
                        u_end[:, j] = u_new[:, j]
                return best_v, best_f, best_j + 1, status, best_soft, best_peak
        for j in range(n):
            p_prev3[j] = p_prev2[j]
            p_prev2[j] = p_prev[j]
            p_prev[j] = p_new[j]
            u_prev2[:, j] = u_prev[:, j]
            u_prev[:, j] = u_new[:, j]
            g_prev2[j] = g_prev[j]
            f_prev2[j] = f_prev[j]
            conv_prev2[j] = conv_prev[j]
            g_prev[j] = g_new[j]
            conv_prev[j] = conv_new[j]
            f_prev[j] = f_new[j]
    for j in range(n):
        p_end[j] = p_prev[j]
        u_end[:, j] = u_prev[:, j]
    return np.inf, np.nan, 0, FAIL_CONVERGENCE if skipped else NO_FLUTTER, False, np.nan


@njit(cache=True, nogil=True)
def batch_serial(masses, stiffs, damps, kt, cr, ci, rho, b, vel, speed_tol, tol, max_iter,
                 g_tol, hump_tol, k_real, speeds, freqs, modes, status, soft, peaks, parts,
                 counters, p_start, u_start, p_end, u_end):
    """Loop :func:`flutter_sweep` over variants (first axis of the stacks).

    ``p_start`` (n_var, n) / ``u_start`` (n_var, n, n): start roots of each variant
    (second axis of size 0: in-vacuo starts); ``p_end`` / ``u_end`` receive the end
    states; ``soft`` (bool) and ``peaks`` the soft-crossing flag and peak damping.
    Releases the GIL, so :mod:`flutterrisk.flutter.batch` runs chunks of
    variants on several Python threads in parallel (no separate parallel kernel).
    """
    for i in range(masses.shape[0]):
        s, f, md, st, sf, pk = flutter_sweep(
            masses[i], stiffs[i], damps[i], kt, cr, ci, rho, b, vel, speed_tol, tol,
            max_iter, g_tol, hump_tol, k_real, parts[i], counters[i], p_start[i],
            u_start[i], p_end[i], u_end[i])
        speeds[i] = s
        freqs[i] = f
        modes[i] = md
        status[i] = st
        soft[i] = sf
        peaks[i] = pk
