"""numba kernel of formulation 2 (private; use :func:`flutterrisk.life.simulate.simulate_lives`).

One call processes a chunk of lives from pre-drawn primitive random variables (drawn
with NumPy in :mod:`flutterrisk.life.simulate`, so the kernel and the NumPy reference
:mod:`flutterrisk.life._reference` see identical inputs and must agree to rounding):

1. detection time of each damage: for each inspection programme the number of
   inspections until the first hit is geometric with the per-inspection POD,
   ``G = 1 + floor(ln u / ln(1 - p))`` (hit/miss), or, for a programme with latent
   detectability, the damage is detectable when ``u < POD`` and then ``G`` is geometric
   with the per-inspection probability ``pin`` drawn from ``u / POD``; the first
   inspection strictly after the arrival is ``floor(a/dt) + 1`` (periodic) or
   ``searchsorted(times, a, "right")`` (scheduled); the damage is found by the
   earliest programme (lowest index on ties) and repaired at once;
2. the life's events (start, equal time segments, arrivals, repairs) are sorted
   (stable, in that order on ties) and walked: each event starts an interval whose
   stiffness loss, repair mass and time factors give the flutter speed of
   :class:`flutterrisk.life.model.RuleOfMixturesModel`;
3. conditional log-survival ``S = sum_i t_i ln F_Va(V_i)`` ([E13], Gumbel), the time
   below a threshold speed, and (plain Monte Carlo) the indicator that a sampled
   interval-maximum airspeed ``mu + beta ln t_i - beta ln(-ln u_i)`` exceeds ``V_i``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _detection(a, u_row, pod_row, insp_dt, insp_pin, times, times_off, life):  # type: ignore[no-untyped-def]
    best = math.inf
    prog = -1
    for k in range(pod_row.size):
        p = pod_row[k]
        if p <= 0.0:
            continue
        pin = insp_pin[k]
        if pin > 0.0:
            # latent detectability: detectable with probability p, then found at each
            # inspection with probability pin (u/p is uniform given u < p)
            if u_row[k] >= p:
                continue
            if pin >= 1.0:
                g = 1.0
            else:
                g = 1.0 + np.floor(math.log(u_row[k] / p) / math.log1p(-pin))
        elif p >= 1.0:
            g = 1.0
        else:
            g = 1.0 + np.floor(math.log(u_row[k]) / math.log1p(-p))
        dt = insp_dt[k]
        if dt > 0.0:
            t = (np.floor(a / dt) + g) * dt
        else:
            lo = times_off[k]
            hi = times_off[k + 1]
            j0 = np.searchsorted(times[lo:hi], a, side="right")
            j = j0 + g - 1.0
            if j >= hi - lo:
                continue
            t = times[lo + int(j)]
        if t >= life:
            continue
        if t < best:
            best = t
            prog = k
    return best, prog


@njit(cache=True)
def life_kernel(dmg_off, arrival, size, x, width, resid, restored, mass, u_det, pod,  # type: ignore[no-untyped-def]
                v0, insp_dt, insp_pin, times, times_off, params, n_seg, life, mu, beta, thr,
                u_plain, u_off, do_plain):
    """Process a chunk of lives; see the module docstring.

    Returns
    -------
    log_surv, below : float64 (n_lives,)
    fail : int8 (n_lives,)
    det_time : float64 (n_damages,) (inf: not found within the life)
    det_prog : int64 (n_damages,) (-1: not found)
    """
    n = v0.size
    nd = arrival.size
    sens = params[0]
    msens = params[1]
    dgrowth = params[2]
    dsens = params[3]
    age = params[4]
    log_surv = np.zeros(n)
    below = np.zeros(n)
    fail = np.zeros(n, dtype=np.int8)
    det_time = np.full(nd, math.inf)
    det_prog = np.full(nd, -1, dtype=np.int64)
    loss = np.empty(nd)
    for j in range(nd):
        loss[j] = min(size[j] / width[j], 1.0) * (1.0 - resid[j]) * 2.0 * math.cos(
            0.5 * math.pi * x[j]) ** 2
    max_ev = n_seg
    for i in range(n):
        m = dmg_off[i + 1] - dmg_off[i]
        if n_seg + 2 * m > max_ev:
            max_ev = n_seg + 2 * m
    ev_t = np.empty(max_ev)
    ev_kind = np.empty(max_ev, dtype=np.int64)
    ev_j = np.empty(max_ev, dtype=np.int64)
    for i in range(n):
        j0 = dmg_off[i]
        j1 = dmg_off[i + 1]
        for j in range(j0, j1):
            t, k = _detection(arrival[j], u_det[j], pod[j], insp_dt, insp_pin, times,
                              times_off, life)
            det_time[j] = t
            det_prog[j] = k
        # events: start, segment boundaries, arrivals, repairs (this order on ties)
        ne = 0
        ev_t[ne] = 0.0
        ev_kind[ne] = 0
        ev_j[ne] = -1
        ne += 1
        for s in range(1, n_seg):
            ev_t[ne] = life * s / n_seg
            ev_kind[ne] = 1
            ev_j[ne] = -1
            ne += 1
        for j in range(j0, j1):
            ev_t[ne] = arrival[j]
            ev_kind[ne] = 2
            ev_j[ne] = j
            ne += 1
        for j in range(j0, j1):
            if det_prog[j] >= 0:
                ev_t[ne] = det_time[j]
                ev_kind[ne] = 3
                ev_j[ne] = j
                ne += 1
        order = np.argsort(ev_t[:ne], kind="mergesort")
        d_unrep = 0.0
        d_rep = 0.0
        madd = 0.0
        s_acc = 0.0
        b_acc = 0.0
        failed = 0
        for q in range(ne):
            e = order[q]
            kind = ev_kind[e]
            if kind == 2:
                d_unrep += loss[ev_j[e]]
            elif kind == 3:
                j = ev_j[e]
                d_unrep -= loss[j]
                d_rep += (1.0 - restored[j]) * loss[j]
                madd += mass[j]
            t0 = ev_t[e]
            t1 = ev_t[order[q + 1]] if q + 1 < ne else life
            dt = (t1 - t0) / life
            tm = 0.5 * (t0 + t1) / life
            delta = sens * (d_unrep + d_rep) + age * tm
            v = (v0[i] * math.sqrt(max(1.0 - delta, 0.01)) * (1.0 - msens * madd)
                 * (1.0 + dsens * (dgrowth - 1.0) * tm))
            s_acc += dt * (-math.exp(-(v - mu) / beta))
            if v < thr:
                b_acc += dt
            if do_plain and dt > 0.0:
                u = u_plain[u_off[i] + q]
                z = mu + beta * math.log(dt) - beta * math.log(-math.log(u))
                if z > v:
                    failed = 1
        log_surv[i] = s_acc
        below[i] = b_acc
        fail[i] = failed
    return log_surv, below, fail, det_time, det_prog


# --- tabulated residual model (flutterrisk.life.residual.TabulatedResidual) -------------
#: combination codes of the tabulated kernel, in the order of residual._COMBINE
COMBINE_CODES = {"loss_sum": 0, "product": 1, "min": 2}


@njit(cache=True)
def _locate(nodes, v):  # type: ignore[no-untyped-def]
    """Cell index and weight of ``v`` on increasing ``nodes`` (clamped to their range)."""
    n = nodes.size
    if n == 1:
        return 0, 0, 0.0
    if v <= nodes[0]:
        return 0, 1, 0.0
    if v >= nodes[n - 1]:
        return n - 2, n - 1, 1.0
    i = np.searchsorted(nodes, v, side="right") - 1
    if i > n - 2:
        i = n - 2
    return i, i + 1, (v - nodes[i]) / (nodes[i + 1] - nodes[i])


@njit(cache=True)
def _interp3(tab, qn, xn, yn, q, x, y):  # type: ignore[no-untyped-def]
    """Trilinear interpolation in ``tab`` (nq, nx, ny) on the node vectors, clamped."""
    a0, a1, wa = _locate(qn, q)
    b0, b1, wb = _locate(xn, x)
    c0, c1, wc = _locate(yn, y)
    v00 = tab[a0, b0, c0] * (1.0 - wc) + tab[a0, b0, c1] * wc
    v01 = tab[a0, b1, c0] * (1.0 - wc) + tab[a0, b1, c1] * wc
    v10 = tab[a1, b0, c0] * (1.0 - wc) + tab[a1, b0, c1] * wc
    v11 = tab[a1, b1, c0] * (1.0 - wc) + tab[a1, b1, c1] * wc
    v0 = v00 * (1.0 - wb) + v01 * wb
    v1 = v10 * (1.0 - wb) + v11 * wb
    return v0 * (1.0 - wa) + v1 * wa


@njit(cache=True)
def tabulated_kernel(dmg_off, arrival, dtype, size, x, y, width, u_det, pod,  # type: ignore[no-untyped-def]
                     v0, insp_dt, insp_pin, times, times_off, table, qn, xn, yn, combine,
                     dgrowth, dsens, n_seg, life, mu, beta, thr, u_plain, u_off, do_plain):
    """:func:`life_kernel` with a tabulated single-damage ratio instead of [E12].

    ``table[type, repaired]`` (nq, nx, ny) holds ``V(damage)/V(undamaged)`` on the nodes
    ``qn`` (size over element width), ``xn`` (spanwise), ``yn`` (chordwise); each
    damage's unrepaired and repaired ratios are interpolated once, and each interval
    combines the ratios of the damages present (``combine``: 0 loss sum
    ``sqrt(max(1 - sum(1 - r^2), 0.01))``, 1 product, 2 minimum) and multiplies by the
    damping factor ``1 + dsens (dgrowth - 1) t_mid``, as
    :class:`flutterrisk.life.residual.FeatureResidualModel`. Same outputs.
    """
    n = v0.size
    nd = arrival.size
    log_surv = np.zeros(n)
    below = np.zeros(n)
    fail = np.zeros(n, dtype=np.int8)
    det_time = np.full(nd, math.inf)
    det_prog = np.full(nd, -1, dtype=np.int64)
    r_un = np.empty(nd)
    r_rep = np.empty(nd)
    for j in range(nd):
        qj = size[j] / width[j]
        r_un[j] = _interp3(table[dtype[j], 0], qn, xn, yn, qj, x[j], y[j])
        r_rep[j] = _interp3(table[dtype[j], 1], qn, xn, yn, qj, x[j], y[j])
    status = np.zeros(nd, dtype=np.int8)  # 0 absent, 1 present, 2 repaired
    max_ev = n_seg
    for i in range(n):
        m = dmg_off[i + 1] - dmg_off[i]
        if n_seg + 2 * m > max_ev:
            max_ev = n_seg + 2 * m
    ev_t = np.empty(max_ev)
    ev_kind = np.empty(max_ev, dtype=np.int64)
    ev_j = np.empty(max_ev, dtype=np.int64)
    for i in range(n):
        j0 = dmg_off[i]
        j1 = dmg_off[i + 1]
        for j in range(j0, j1):
            t, k = _detection(arrival[j], u_det[j], pod[j], insp_dt, insp_pin, times,
                              times_off, life)
            det_time[j] = t
            det_prog[j] = k
        ne = 0
        ev_t[ne] = 0.0
        ev_kind[ne] = 0
        ev_j[ne] = -1
        ne += 1
        for s in range(1, n_seg):
            ev_t[ne] = life * s / n_seg
            ev_kind[ne] = 1
            ev_j[ne] = -1
            ne += 1
        for j in range(j0, j1):
            ev_t[ne] = arrival[j]
            ev_kind[ne] = 2
            ev_j[ne] = j
            ne += 1
        for j in range(j0, j1):
            if det_prog[j] >= 0:
                ev_t[ne] = det_time[j]
                ev_kind[ne] = 3
                ev_j[ne] = j
                ne += 1
        order = np.argsort(ev_t[:ne], kind="mergesort")
        s_acc = 0.0
        b_acc = 0.0
        failed = 0
        for q in range(ne):
            e = order[q]
            kind = ev_kind[e]
            if kind == 2:
                status[ev_j[e]] = 1
            elif kind == 3:
                status[ev_j[e]] = 2
            t0 = ev_t[e]
            t1 = ev_t[order[q + 1]] if q + 1 < ne else life
            dt = (t1 - t0) / life
            tm = 0.5 * (t0 + t1) / life
            if combine == 0:
                acc = 0.0
            elif combine == 1:
                acc = 0.0
            else:
                acc = math.inf
            for j in range(j0, j1):
                st = status[j]
                if st == 0:
                    continue
                r = r_un[j] if st == 1 else r_rep[j]
                if combine == 0:
                    acc += 1.0 - r * r
                elif combine == 1:
                    acc += math.log(r)
                elif r < acc:
                    acc = r
            if combine == 0:
                ratio = math.sqrt(max(1.0 - acc, 0.01))
            elif combine == 1:
                ratio = math.exp(acc)
            else:
                ratio = acc if acc < math.inf else 1.0
            v = v0[i] * ratio * (1.0 + dsens * (dgrowth - 1.0) * tm)
            s_acc += dt * (-math.exp(-(v - mu) / beta))
            if v < thr:
                b_acc += dt
            if do_plain and dt > 0.0:
                u = u_plain[u_off[i] + q]
                z = mu + beta * math.log(dt) - beta * math.log(-math.log(u))
                if z > v:
                    failed = 1
        log_surv[i] = s_acc
        below[i] = b_acc
        fail[i] = failed
    return log_surv, below, fail, det_time, det_prog
