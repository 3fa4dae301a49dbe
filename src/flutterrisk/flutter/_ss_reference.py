"""Plain NumPy reference of the state-space flutter sweep (the numba kernel's twin).

The algorithm, step for step the same as :mod:`flutterrisk.flutter._ss_kernels`
(there one loop nest, as numba compiles best; here one helper per step):

1. ``Mbar = M - (rho b^2 / 2) A2`` does not depend on the speed (``q (b/V)^2``
   = ``rho b^2 / 2``); its inverse is formed once per variant.
2. ``f(V) = max Re(lambda) / |lambda| - 1e-9`` over the oscillatory roots
   (``Im lambda > eps_im``, ``eps_im = 1e-4 sqrt(|trace(Mbar^-1 K)| / n)``) of
   ``A(V)`` ([E3]); ``-1e300`` when no root is oscillatory. The sign of ``f`` is that
   of ``max Re(lambda)`` (METHOD.md's ``f(q)``); the normalisation by ``|lambda|``
   makes the 1e-9 threshold scale-free, so modes without aerodynamic coupling whose
   ``Re lambda`` flickers at round-off level around 0 never count as unstable.
3. Sweep from ``v_min`` with maximum step ``h_max = (v_max - v_min) / n_steps`` and
   minimum step ``h_max / 16``. After each step, when ``f`` rises (slope ``s > 0``)
   the next step is ``clip(0.5 (-f) / s, h_min, h_max)``, half the linearly
   predicted distance to the crossing, so steps shrink where ``f`` approaches zero
   fast and the first crossing is bracketed tightly; when ``f`` falls the step
   returns to ``h_max``. A crossing that rises above zero and falls back within one
   ``h_max`` is the one case this cannot see: choose ``n_steps`` accordingly.
4. The first sample with ``f >= 0`` closes the bracket; golden-section reduction
   (the trial point at 0.382 of the bracket from the end where ``|f|`` is smaller)
   until ``(hi - lo) <= tol * lo``; the speed is the linear interpolation of ``f``
   within the final bracket.
   The crossing rule of :mod:`flutterrisk.flutter.crossing` on the sampled ``f``
   (``f ~ g / 2``, so its tolerances are halved: :data:`F_TOL`, :data:`F_HUMP`): a
   sampled local maximum ``f_{i-1} < f_i > f_{i+1}`` below zero whose sample or
   parabola vertex lies within ``F_HUMP`` of zero (a hump) has its peak refined by
   golden section on ``f(V)`` over ``[V_{i-1}, V_{i+1}]``
   (:func:`flutterrisk.flutter.crossing.golden_max`); when the peak ``f*`` is ``>= 0``
   the bracket is ``[V_{i-1} or V_i, V*]`` and the crossing is soft. After a sign
   change the sweep samples further: when ``f`` turns back (and the
   crossing sample is within ``F_HUMP`` of zero) the crossing is soft too, its peak
   refined around the largest sample. The sweep's steps near a crossing are small
   (``h_min``), so it looks ahead in steps of ``h_max`` while ``f`` stays within
   ``F_HUMP``: soft means the envelope's peak after the crossing is within the hump
   window, whatever the local step. The peak is returned as ``g = 2 zeta /
   sqrt(1 - zeta^2)``, ``zeta = f + 1e-9`` (NaN for a hard crossing).
5. The frequency is that of the least stable oscillatory root at the speed found.
   The branch is found by following that root back through the sweep samples to
   ``v_min`` (nearest eigenvalue to a linear prediction; when the second nearest is
   less than 4 times farther, the step is halved with fresh eigenvalues, down to
   ``1e-4 V``, and doubled again after each unambiguous match, so close encounters
   near coalescence are resolved), where its
   rank in ascending frequency among the oscillatory roots gives the 1-based branch
   number (branches are numbered by frequency at ``v_min``).

Only roots with reduced frequency ``k_low < Im(lambda) b / V <= k_lim`` count in ``f`` and
as the critical root (``k_lim``: the RFA's largest fitted k x 1.01 in the public API,
``k_low``: its smallest positive fitted k x 0.99): outside the fitted range the fit is an
extrapolation, and ill-determined fits produce spurious roots there (high-k roots; and
near-real roots of rigid-body modes, k ~ 4e-4 below the BAH table's k = 0.001).

Returns ``(speed, frequency, branch, status, peak_damping)``. Status codes: 0 flutter
found; 1 no flutter below ``v_max`` (speed ``inf``); 2 unstable already at ``v_min``
(speed ``v_min``); 3 numerical failure (speed NaN).
"""

from __future__ import annotations

import numpy as np

from flutterrisk.flutter.crossing import G_TOL, HUMP_TOL, golden_max, parabola_vertex

NO_ROOT = -1e300
GOLDEN = 0.3819660112501051
STATUS_FLUTTER = 0
STATUS_NO_FLUTTER = 1
STATUS_UNSTABLE_AT_VMIN = 2
STATUS_FAILED = 3
MIN_STEP_DIVISOR = 16
ZETA_TOL = 1e-9
AMBIGUITY = 0.25
MIN_TRACK_STEP = 1e-4
#: crossing.py's tolerances on g, for f = Re(lam)/|lam| ~ g / 2
F_TOL = 0.5 * G_TOL
F_HUMP = 0.5 * HUMP_TOL


def g_of_f(f):
    """``g = 2 Re / Im`` of a root with ``Re / |lam| = f + ZETA_TOL``."""
    z = min(max(f + ZETA_TOL, -0.999999), 0.999999)
    return 2.0 * z / np.sqrt(1.0 - z * z)


def hump3(v0, v1, v2, f0, f1, f2):
    """Whether three sweep samples hold a hump to refine (crossing.is_hump on f)."""
    if not (f0 > NO_ROOT and f2 > NO_ROOT and f1 - f0 > F_TOL and f1 - f2 > F_TOL
            and f1 < 0.0):
        return False
    return max(f1, parabola_vertex(np.array([v0, v1, v2]), np.array([f0, f1, f2]))) \
        >= -F_HUMP


def prepare(mass, stiff, damp, a0, a1, a2, d, rho, b):
    """Speed-independent blocks ``Mbar^-1 K, Mbar^-1 C, Mbar^-1 A0, Mbar^-1 A1, Mbar^-1 D``."""
    mbar = mass - 0.5 * rho * b * b * a2
    minv = np.linalg.inv(mbar)
    return minv @ stiff, minv @ damp, minv @ a0, minv @ a1, minv @ d


def assemble(pk, pc, pa0, pa1, pd, e, r, rho, b, v):
    """State matrix ``A(V)`` of [E3] from the prepared blocks."""
    n = pk.shape[0]
    nl = r.size
    q = 0.5 * rho * v * v
    a = np.zeros((2 * n + nl, 2 * n + nl))
    a[:n, n:2 * n] = np.eye(n)
    a[n:2 * n, :n] = -(pk - q * pa0)
    a[n:2 * n, n:2 * n] = -(pc - 0.5 * rho * v * b * pa1)
    a[n:2 * n, 2 * n:] = q * pd
    a[2 * n:, n:2 * n] = e
    a[2 * n:, 2 * n:] = -np.diag(r) * (v / b)
    return a


def _fmax(eigs, eps_im, im_max):
    best = NO_ROOT
    for lam in eigs:
        if eps_im < lam.imag <= im_max:
            val = lam.real / abs(lam) - ZETA_TOL
            if val > best:
                best = val
    return best


_FAILED = (np.nan, np.nan, 0, STATUS_FAILED, np.nan)


class _NonFinite(Exception):
    """Eigenvalues that are not all finite at a sweep sample (a numerical failure)."""


class _Variant:
    """One variant's speed-independent blocks and root window: ``A(V)``'s eigenvalues
    and the stability function ``f(V)`` of the algorithm (steps 1-2)."""

    def __init__(self, blocks, e, r, rho, b, eps_im, k_low, k_lim):
        self.blocks = blocks
        self.e, self.r, self.rho, self.b = e, r, rho, b
        self.eps_im, self.k_low, self.k_lim = eps_im, k_low, k_lim

    def eigs(self, v):
        """Eigenvalues of ``A(v)``."""
        pk, pc, pa0, pa1, pd = self.blocks
        return np.linalg.eigvals(assemble(pk, pc, pa0, pa1, pd, self.e, self.r, self.rho,
                                          self.b, v))

    def checked(self, v):
        """Eigenvalues of ``A(v)``; :class:`_NonFinite` if any is not finite."""
        lam = self.eigs(v)
        if not np.all(np.isfinite(lam)):
            raise _NonFinite
        return lam

    def window(self, v):
        """(lower, upper) bound on ``Im lambda`` of the roots that count at speed ``v``."""
        return max(self.eps_im, self.k_low * v / self.b), self.k_lim * v / self.b

    def f_of(self, lam, v):
        """``f`` of the eigenvalues ``lam`` of ``A(v)``."""
        return _fmax(lam, *self.window(v))

    def f(self, v):
        """``f(v)``."""
        return self.f_of(self.eigs(v), v)


def solve_one(mass, stiff, damp, a0, a1, a2, d, e, r, rho, b, v_min, v_max, tol, n_steps,
              k_lim=np.inf, k_low=0.0):
    """Flutter speed, frequency [Hz], 1-based branch and status of one variant."""
    n = mass.shape[0]
    try:
        blocks = prepare(mass, stiff, damp, a0, a1, a2, d, rho, b)
    except np.linalg.LinAlgError:
        return _FAILED
    tr = np.trace(blocks[0]) / n
    eps_im = 1e-4 * np.sqrt(abs(tr)) if tr != 0 else 1e-12
    var = _Variant(blocks, e, r, rho, b, eps_im, k_low, k_lim)
    try:
        lam = var.checked(v_min)
        samples_v = [v_min]
        samples_e = [lam]
        fv = var.f_of(lam, v_min)
        if fv >= 0.0:
            return _unstable_at_vmin(var, lam, v_min, samples_v, samples_e)
        bracket = _sweep(var, v_min, v_max, fv, (v_max - v_min) / n_steps, samples_v,
                         samples_e)
        if bracket is None:
            return np.inf, np.nan, 0, STATUS_NO_FLUTTER, np.nan
        lo, hi, flo, fhi, lam_hi, peak = bracket
        lo, hi, flo, fhi, lam_hi = _golden_bracket(var, lo, hi, flo, fhi, lam_hi, tol)
    except _NonFinite:
        return _FAILED
    if flo <= NO_ROOT:
        vf = hi
    else:
        vf = lo + (hi - lo) * (-flo) / (fhi - flo)
    return _flutter_result(var, vf, hi, lam_hi, peak, samples_v, samples_e)


def _unstable_at_vmin(var, lam, v_min, samples_v, samples_e):
    """Result when ``f(v_min) >= 0``: speed ``v_min``, the critical root's frequency and
    branch."""
    lo_im, hi_im = var.window(v_min)
    ic = _critical(lam, lo_im, hi_im)
    br = _branch(samples_v, samples_e, v_min, lam[ic], var.eps_im, var.eigs) if ic >= 0 \
        else 0
    f0 = _freq_of(lam, lo_im, hi_im)
    return v_min, f0, br, STATUS_UNSTABLE_AT_VMIN, np.nan


def _sweep(var, v_min, v_max, fv, h_max, samples_v, samples_e):
    """Step 3-4's sweep from ``v_min`` (``f(v_min) = fv < 0``) to the first bracket of a
    crossing: ``(lo, hi, f(lo), f(hi), lambda(hi), peak g or NaN)``, or None when
    ``f`` stays below zero up to ``v_max``. Every sample is appended to
    ``samples_v``/``samples_e``."""
    h_min = h_max / MIN_STEP_DIVISOR
    v = v_min
    h = h_max
    vp = fp = NO_ROOT
    while v < v_max:
        step = min(h, v_max - v)
        if step <= 1e-14 * v_max:
            break
        vn = v + step
        lam = var.checked(vn)
        samples_v.append(vn)
        samples_e.append(lam)
        fn = var.f_of(lam, vn)
        if fn >= 0.0:
            return v, vn, fv, fn, lam, _soft_peak(var.f, v, vn, fn, h_max, v_max)
        if hump3(vp, v, vn, fp, fv, fn):
            v_star, f_star = golden_max(var.f, vp, vn)
            if f_star >= 0.0:
                lo, flo = (v, fv) if v < v_star else (vp, fp)
                return lo, v_star, flo, f_star, var.eigs(v_star), g_of_f(f_star)
        h = _next_step(fv, fn, step, h_min, h_max)
        vp, fp = v, fv
        v, fv = vn, fn
    return None


def _next_step(fv, fn, step, h_min, h_max):
    """Half the linearly predicted distance to the crossing while ``f`` rises, clipped
    to ``[h_min, h_max]``; ``h_max`` otherwise."""
    if fv > NO_ROOT and fn > NO_ROOT and fn > fv:
        slope = (fn - fv) / step
        return min(max(0.5 * (-fn) / slope, h_min), h_max)
    return h_max


def _golden_bracket(var, lo, hi, flo, fhi, lam_hi, tol):
    """Golden-section reduction of the bracket until ``hi - lo <= tol lo`` (step 4)."""
    while hi - lo > tol * lo:
        w = hi - lo
        x = lo + GOLDEN * w if -flo < fhi else hi - GOLDEN * w
        lam = var.checked(x)
        fx = var.f_of(lam, x)
        if fx >= 0.0:
            hi, fhi = x, fx
            lam_hi = lam
        else:
            lo, flo = x, fx
    return lo, hi, flo, fhi, lam_hi


def _flutter_result(var, vf, hi, lam_hi, peak, samples_v, samples_e):
    """Frequency and branch at the flutter speed ``vf`` (step 5)."""
    # the critical root is picked where it is clearly unstable (at hi), then followed
    # to vf: at vf itself it is neutral and could lose to round-off flicker of
    # uncoupled modes
    ic = _critical(lam_hi, *var.window(hi))
    lam = var.eigs(vf)
    k, _, _ = _nearest_osc(lam, lam_hi[ic], var.eps_im)
    if k < 0:
        return vf, np.nan, 0, STATUS_FLUTTER, peak
    br = _branch(samples_v, samples_e, vf, lam[k], var.eps_im, var.eigs)
    return vf, lam[k].imag / (2.0 * np.pi), br, STATUS_FLUTTER, peak


def _soft_peak(f_at, v, vn, fn, h_max, v_max):
    """Peak ``g`` of a soft sign-change crossing between ``v`` and ``vn``, else NaN.

    Soft: the envelope turns back, within ``F_HUMP`` of zero, at a look-ahead sample
    (steps of ``h_max`` from ``vn``, while ``f`` stays <= ``F_HUMP``); its peak is then
    refined by golden section between the samples around the largest one.
    """
    if fn > F_HUMP:
        return np.nan
    v_prev, v_a, f_a = v, vn, fn
    while True:
        vt = min(v_a + h_max, v_max)
        if not vt > v_a:
            return np.nan
        ft = f_at(vt)
        if f_a - ft > F_TOL:
            _, fs = golden_max(f_at, v_prev, vt)
            return g_of_f(max(fs, f_a))
        if ft > F_HUMP:
            return np.nan
        v_prev, v_a, f_a = v_a, vt, ft


def _critical(lam, eps_im, im_max=np.inf):
    best = -1
    for i in range(lam.size):
        if eps_im < lam[i].imag <= im_max and (
                best < 0 or lam[i].real / abs(lam[i]) > lam[best].real / abs(lam[best])):
            best = i
    return best


def _freq_of(lam, eps_im, im_max):
    i = _critical(lam, eps_im, im_max)
    return lam[i].imag / (2.0 * np.pi) if i >= 0 else np.nan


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


def _branch(samples_v, samples_e, v_end, lam_start, eps_im, eigs_at):
    v_cur = v_end
    cur = lam_start
    v_prev = v_end
    prev = cur
    have_two = False
    for j in range(len(samples_v) - 1, -1, -1):
        v_goal = samples_v[j]
        if v_goal >= v_cur:
            continue
        h = v_cur - v_goal
        while True:
            v_try = max(v_cur - h, v_goal)
            lam = samples_e[j] if v_try == v_goal else eigs_at(v_try)
            if have_two:
                target = cur + (cur - prev) * ((v_try - v_cur) / (v_cur - v_prev))
            else:
                target = cur
            k, d1, d2 = _nearest_osc(lam, target, eps_im)
            if k < 0:
                return 0
            if d1 <= AMBIGUITY * d2 or v_cur - v_try <= MIN_TRACK_STEP * v_cur:
                v_prev, prev = v_cur, cur
                v_cur, cur = v_try, lam[k]
                have_two = True
                if v_try == v_goal:
                    break
                h = 2.0 * h
            else:
                h = 0.5 * (v_cur - v_try)
    rank = 1
    for lam in samples_e[0]:
        if lam.imag > eps_im and lam.imag < cur.imag:
            rank += 1
    return rank


def batch_reference(masses, stiffs, damps, a0, a1, a2, d, e, r, rho, b, v_min, v_max, tol,
                    n_steps, k_lim=np.inf, k_low=0.0):
    """Loop of :func:`solve_one` over a stack of variants (the kernel's reference)."""
    nb = masses.shape[0]
    speeds = np.empty(nb)
    freqs = np.empty(nb)
    branch = np.zeros(nb, dtype=np.int64)
    status = np.zeros(nb, dtype=np.int64)
    peaks = np.empty(nb)
    for i in range(nb):
        speeds[i], freqs[i], branch[i], status[i], peaks[i] = solve_one(
            masses[i], stiffs[i], damps[i], a0, a1, a2, d, e, r, rho, b, v_min, v_max, tol,
            n_steps, k_lim, k_low)
    return speeds, freqs, branch, status, peaks
