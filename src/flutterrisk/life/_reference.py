"""Plain NumPy reference of :mod:`flutterrisk.life._kernels`, and the generic model path.

Vectorised over all damages and intervals of a chunk (no per-life Python loop): the
detection times by the same geometric-trial formula, the intervals by one stable
``lexsort`` of all events, the damage-interval pairs by index ranges. It builds the
:class:`~flutterrisk.life.model.DamageState` of the chunk and calls any
:class:`~flutterrisk.life.model.ResidualFlutterModel` on it, so it is also the path a
step-7 surrogate takes; for :class:`~flutterrisk.life.model.RuleOfMixturesModel` it
must reproduce the numba kernel to rounding (tests/life/test_kernels.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from flutterrisk.life.model import DamageState

if TYPE_CHECKING:
    from flutterrisk.life.simulate import LifePrimitives


def detection(arrival: NDArray[np.float64], u_det: NDArray[np.float64],
              pod: NDArray[np.float64], insp_dt: NDArray[np.float64],
              insp_pin: NDArray[np.float64], times: NDArray[np.float64],
              times_off: NDArray[np.int64],
              life: float) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Detection time (inf if none within the life) and programme (-1) of each damage."""
    nd, ni = pod.shape
    tdet = np.full((nd, ni), np.inf)
    pin = np.broadcast_to(insp_pin, pod.shape)
    latent = pin > 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        g_hm = np.where(pod >= 1.0, 1.0, 1.0 + np.floor(np.log(u_det) / np.log1p(-pod)))
        g_lat = np.where(pin >= 1.0, 1.0,
                         1.0 + np.floor(np.log(u_det / pod) / np.log1p(-pin)))
    g = np.where(latent, g_lat, g_hm)
    for k in range(ni):
        ok = pod[:, k] > 0.0
        if insp_pin[k] > 0.0:
            ok &= u_det[:, k] < pod[:, k]
        if insp_dt[k] > 0.0:
            t = (np.floor(arrival / insp_dt[k]) + g[:, k]) * insp_dt[k]
        else:
            tk = times[times_off[k]:times_off[k + 1]]
            j = np.searchsorted(tk, arrival, side="right") + g[:, k] - 1.0
            ok &= j < tk.size
            t = np.where(ok, tk[np.minimum(np.where(ok, j, 0), tk.size - 1).astype(np.int64)],
                         np.inf)
        ok &= t < life
        tdet[:, k] = np.where(ok, t, np.inf)
    prog = np.argmin(tdet, axis=1) if ni else np.zeros(nd, dtype=np.int64)
    best = tdet[np.arange(nd), prog] if ni else np.full(nd, np.inf)
    prog = np.where(np.isfinite(best), prog, -1).astype(np.int64)
    return best, prog


def _ranges(starts: NDArray[np.int64], stops: NDArray[np.int64]) -> NDArray[np.int64]:
    """Concatenation of ``arange(starts[k], stops[k])`` (empty where stop <= start)."""
    lens = np.maximum(stops - starts, 0)
    total = int(lens.sum())
    if total == 0:
        return np.zeros(0, dtype=np.int64)
    first = np.cumsum(lens) - lens
    return (np.repeat(starts - first, lens) + np.arange(total)).astype(np.int64)


def build_state(p: LifePrimitives, det_time: NDArray[np.float64],
                det_prog: NDArray[np.int64], n_seg: int,
                type_names: tuple[str, ...]) -> tuple[DamageState, NDArray[np.int64]]:
    """Intervals and damage-interval pairs of a chunk; also each interval's index in its life."""
    n = p.v0.size
    life = float(p.life)
    dmg_life = p.damage_life
    nd = dmg_life.size
    found = det_prog >= 0
    seg = life * np.arange(1, n_seg) / n_seg
    # events in the kernel's tie order: start, segments, arrivals, repairs
    ev_life = np.concatenate([np.arange(n), np.repeat(np.arange(n), n_seg - 1), dmg_life,
                              dmg_life[found]])
    ev_t = np.concatenate([np.zeros(n), np.tile(seg, n), p.arrival, det_time[found]])
    ev_kind = np.concatenate([np.zeros(n, np.int64), np.ones(n * (n_seg - 1), np.int64),
                              np.full(nd, 2), np.full(int(found.sum()), 3)])
    ev_j = np.concatenate([np.full(n * n_seg, -1), np.arange(nd), np.nonzero(found)[0]])
    order = np.lexsort((ev_t, ev_life))
    ev_life, ev_t, ev_kind, ev_j = ev_life[order], ev_t[order], ev_kind[order], ev_j[order]
    n_ev = ev_t.size
    life_start = np.searchsorted(ev_life, np.arange(n), side="left")
    life_stop = np.append(life_start[1:], n_ev)
    nxt = np.append(ev_t[1:], life)
    last = np.zeros(n_ev, dtype=bool)
    last[life_stop - 1] = True
    end_t = np.where(last, life, nxt)
    pos = np.empty(n_ev, dtype=np.int64)
    pos[np.arange(n_ev)] = np.arange(n_ev)
    # interval index of each damage's arrival and repair events
    pos_a = np.empty(nd, dtype=np.int64)
    pos_a[ev_j[ev_kind == 2]] = pos[ev_kind == 2]
    pos_r = life_stop[dmg_life].copy()
    pos_r[ev_j[ev_kind == 3]] = pos[ev_kind == 3]
    un_iv = _ranges(pos_a, pos_r)
    un_dm = np.repeat(np.arange(nd), np.maximum(pos_r - pos_a, 0))
    stop = life_stop[dmg_life]
    rp_iv = _ranges(np.where(found, pos_r, stop), stop)
    rp_dm = np.repeat(np.arange(nd), np.where(found, stop - pos_r, 0))
    state = DamageState(
        life=ev_life.astype(np.int64), start=ev_t / life, end=end_t / life, v0=p.v0,
        damage_life=dmg_life, damage_type=p.damage_type, size=p.size, x=p.x,
        y=p.y, width=p.width, residual_stiffness=p.resid,
        restored_fraction=p.restored, added_mass=p.mass,
        pair_interval=np.concatenate([un_iv, rp_iv]),
        pair_damage=np.concatenate([un_dm, rp_dm]),
        pair_repaired=np.concatenate([np.zeros(un_iv.size, bool), np.ones(rp_iv.size, bool)]),
        type_names=type_names,
    )
    return state, np.arange(n_ev) - life_start[ev_life]


def life_reference(p: LifePrimitives, model: Any, mu: float, beta: float, thr: float,
                   do_plain: bool, type_names: tuple[str, ...]) -> tuple[
                       NDArray[np.float64], NDArray[np.float64], NDArray[np.int8],
                       NDArray[np.float64], NDArray[np.int64]]:
    """Same outputs as :func:`flutterrisk.life._kernels.life_kernel`, any residual model."""
    det_time, det_prog = detection(p.arrival, p.u_det, p.pod, p.insp_dt,
                                   p.insp_pin, p.times, p.times_off,
                                   float(p.life))
    n_seg = int(model.time_segments)
    state, k_in_life = build_state(p, det_time, det_prog, n_seg, type_names)
    v = np.asarray(model(state), dtype=float)
    if v.shape != (state.n_intervals,):
        raise ValueError(f"residual model returned shape {v.shape}, expected "
                         f"({state.n_intervals},)")
    n = p.v0.size
    dt = state.end - state.start
    lc = -np.exp(-(v - mu) / beta)
    log_surv = np.bincount(state.life, dt * lc, minlength=n)
    below = np.bincount(state.life, np.where(v < thr, dt, 0.0), minlength=n)
    fail = np.zeros(n, dtype=np.int8)
    if do_plain:
        u = p.u_plain[p.u_off[state.life] + k_in_life]
        pos = dt > 0
        with np.errstate(divide="ignore"):
            z = mu + beta * np.log(np.where(pos, dt, 1.0)) - beta * np.log(-np.log(u))
        hit = pos & (z > v)
        fail = (np.bincount(state.life, hit.astype(float), minlength=n) > 0).astype(np.int8)
    return (np.asarray(log_surv, dtype=float), np.asarray(below, dtype=float), fail,
            det_time, det_prog)
