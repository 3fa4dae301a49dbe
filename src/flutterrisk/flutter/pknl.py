"""NASTRAN PKNL: p-k at matched (density, Mach, velocity) triples, no looping.

NASTRAN's PKNL lists one density, Mach number and velocity per flight condition
(e.g. a matched-point altitude/speed schedule) instead of looping over every
combination as PK does. Each triple is one p-k solution at one speed
(:func:`flutterrisk.flutter.pk.solve_pk`); damping crossings are searched along the
list in the order given and interpolated linearly between neighbouring triples
(speed, frequency, density and Mach alike), as NASTRAN prints them.

Crossings follow the one rule of :mod:`flutterrisk.flutter.crossing`
(:func:`~flutterrisk.flutter.crossing.crossing_candidates` on the table of damping and
frequency per triple, the triples' velocities as the axis):

* a sign change of an oscillatory branch between two triples is interpolated
  linearly (NASTRAN);
* a hump (the branch's damping peaks within ``HUMP_TOL`` of zero between triples
  without changing sign at a triple) is refined before the call: p-k is re-solved at
  flight conditions along the two segments around the peak, density, Mach and speed
  interpolated linearly between the triples (as NASTRAN interpolates its output), the
  peak found by golden section; when it lies above zero the crossing is root-found
  between the triple before the peak and the peak. ``Q`` at an intermediate Mach is
  interpolated linearly between the two triples' tables, so ``gaf`` is only ever
  called at the listed Mach numbers; at equal density and Mach this is p-k re-solved
  at intermediate speeds. Such a crossing, and a sign change whose branch turns back
  at the next triple, is ``soft`` and carries the refined ``peak_damping``;
* zero-frequency crossings (real roots: rigid-body or static) are never flutter.
  As :func:`~flutterrisk.flutter.pk.solve_pk`, static divergence is
  ``det(K - q Q^R(0)) = 0``: reported (``kind="divergence"``) where the triples'
  dynamic pressure ``rho V^2 / 2`` reaches the lowest divergence pressure ``q_D`` at
  the triple's Mach, interpolated linearly in ``q - q_D`` between triples; a real
  root of a branch crossing ``g = 0`` with no such ``q_D`` (a rigid-body real root,
  whose ``K`` has no stiffness against it) is dropped with a warning naming it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError
from flutterrisk.flutter._pk_numpy import aero_table, interp_q_reference
from flutterrisk.flutter.crossing import crossing_candidates, crossing_target, golden_max
from flutterrisk.flutter.mechanism import mechanism_label
from flutterrisk.flutter.pk import divergence_pressures, solve_pk
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterPoint, FlutterSolution
from flutterrisk.modal import ModalModel

__all__ = ["solve_pknl"]


def solve_pknl(
    model: ModalModel,
    gaf: Callable[[float], GAFTable],
    densities: Sequence[float] | np.ndarray,
    machs: Sequence[float] | np.ndarray,
    velocities: Sequence[float] | np.ndarray,
    *,
    tol: float = 1e-6,
    max_iter: int = 60,
    divergence: bool = True,
    extrapolate: bool = True,
    interpolation: str = "spline",
    refine: bool = False,
) -> FlutterSolution:
    """p-k solution at each (density, Mach, velocity) triple and the crossings along them.

    Parameters
    ----------
    model : ModalModel
        Generalised structural matrices.
    gaf : callable
        ``gaf(mach) -> GAFTable`` (``Q_hh`` at that Mach; called once per triple, only
        at the listed Machs, so the caller caches).
    densities, machs, velocities : (n,) array_like
        The matched triples [deck units]; negative velocities (NASTRAN: "print the
        eigenvectors") are used by their magnitude.
    tol, max_iter, divergence, extrapolate, interpolation :
        As :func:`flutterrisk.flutter.pk.solve_pk` (``extrapolate`` defaults to True
        here, as NASTRAN's PK extrapolates ``Q`` above the largest tabulated k).
    refine : bool
        Must be False: a PKNL crossing is interpolated linearly between triples (there
        is no speed axis at fixed density to root-find on).

    Returns
    -------
    FlutterSolution
        ``method="pknl"``; column ``i`` is triple ``i``; ``density``/``mach`` are the
        first triple's; each :class:`FlutterPoint` carries its interpolated density
        and Mach, ``soft`` / ``peak_damping`` by the crossing rule (module docstring);
        zero-frequency crossings are named in ``warnings``, never flutter points;
        divergence points (``divergence=True``) come from ``det(K - q Q^R(0))``.
        Mechanisms by :func:`flutterrisk.flutter.mechanism.mechanism_label`.

    Raises
    ------
    InputError
        Lists of different lengths, fewer than one triple, or ``refine=True``.
    """
    dens = np.asarray(densities, dtype=float).reshape(-1)
    mach = np.asarray(machs, dtype=float).reshape(-1)
    vel = np.asarray(velocities, dtype=float).reshape(-1)
    if not (dens.size == mach.size == vel.size) or dens.size < 1:
        raise InputError(f"PKNL needs density, Mach and velocity lists of equal length "
                         f"(>= 1), got {dens.size}, {mach.size}, {vel.size}")
    if refine:
        raise InputError("PKNL crossings are interpolated between triples: refine must "
                         "be False")
    n, nm = dens.size, model.n_modes
    g = np.full((nm, n), np.nan)
    f = np.full((nm, n), np.nan)
    p = np.full((nm, n), np.nan + 0j)
    vecs = np.full((nm, nm, n), np.nan + 0j)
    warns: list[str] = []
    tables = [gaf(float(mach[i])) for i in range(n)]
    b = tables[-1].semichord
    v = np.abs(vel)
    opts = _PKOptions(tol, max_iter, extrapolate, interpolation)
    for i in range(n):
        s = _solve_at(model, tables[i], float(dens[i]), float(v[i]), opts)
        g[:, i] = s.damping[:, 0]
        f[:, i] = s.frequency_hz[:, 0]
        p[:, i] = s.eigenvalues[:, 0]
        if s.eigenvectors is not None:
            vecs[:, :, i] = s.eigenvectors[:, :, 0]
        warns += s.warnings
    seg = _Segments(model, tables, dens, mach, v, opts)
    pts = _flutter_points(model, seg, g, f, vecs, b, warns)
    if divergence:
        pts += _divergence_points(model, tables, dens, mach, v, interpolation, warns)
    pts.sort(key=lambda q: q.velocity)
    return FlutterSolution(
        method="pknl", velocities=v, density=float(dens[0]), mach=float(mach[0]), damping=g,
        frequency_hz=f, eigenvalues=p, points=pts, v_max=float(v.max()), eigenvectors=vecs,
        warnings=warns, mode_names=model.names, semichord=b)


@dataclass(frozen=True)
class _PKOptions:
    """The p-k options every triple (and every refinement point) is solved with."""

    tol: float
    max_iter: int
    extrapolate: bool
    interpolation: str


def _solve_at(model: ModalModel, table: GAFTable, rho: float, v: float,
              opts: _PKOptions) -> FlutterSolution:
    """p-k at one flight condition (no divergence search: that is done on the list)."""
    prob = FlutterProblem(model, table, rho, np.array([v]))
    return solve_pk(prob, tol=opts.tol, max_iter=opts.max_iter, refine=False,
                    divergence=False, extrapolate=opts.extrapolate,
                    interpolation=opts.interpolation)


class _Segments:
    """Flight conditions along the list: ``s`` in ``[i, i + 1]`` lies on segment ``i``.

    Density, Mach and speed are linear in ``s`` on each segment; ``Q`` at an
    intermediate Mach is the linear blend of the two triples' tables (the same k grid),
    or ``gaf`` is not called again at all: a segment at one Mach uses its table.
    """

    def __init__(self, model: ModalModel, tables: list[GAFTable], dens: np.ndarray,
                 mach: np.ndarray, vel: np.ndarray, opts: _PKOptions) -> None:
        self.model, self.tables, self.opts = model, tables, opts
        self.dens, self.mach, self.vel = dens, mach, vel

    def condition(self, s: float) -> tuple[int, float, float, float, float]:
        """Segment, fraction, density, Mach and speed at list parameter ``s``."""
        i = min(math.floor(s), self.vel.size - 2)
        t = s - i

        def lin(a: np.ndarray) -> float:
            return float(a[i] + t * (a[i + 1] - a[i]))

        return i, t, lin(self.dens), lin(self.mach), lin(self.vel)

    def table(self, i: int, t: float) -> GAFTable:
        ta, tb = self.tables[i], self.tables[i + 1]
        if t <= 0.0 or ta is tb or self.mach[i] == self.mach[i + 1]:
            return ta
        if t >= 1.0:
            return tb
        ka, kb = ta.reduced_frequencies, tb.reduced_frequencies
        if ka.shape != kb.shape or not np.allclose(ka, kb, rtol=1e-12, atol=0.0):
            raise InputError(
                f"PKNL: the Q tables at Mach {self.mach[i]:g} and {self.mach[i + 1]:g} have "
                "different reduced frequencies; a crossing between them cannot be refined")
        q = (1.0 - t) * ta.matrices + t * tb.matrices
        m = float(self.mach[i] + t * (self.mach[i + 1] - self.mach[i]))
        return GAFTable(ka, q, ta.semichord, m, ta.name)

    def solve(self, s: float) -> tuple[FlutterSolution, float, float, float]:
        """p-k at list parameter ``s``: the solution, density, Mach and speed."""
        i, t, rho, m, v = self.condition(s)
        return _solve_at(self.model, self.table(i, t), rho, v, self.opts), rho, m, v


def _flutter_points(model: ModalModel, seg: _Segments, g: np.ndarray, f: np.ndarray,
                    vecs: np.ndarray, b: float, warns: list[str]) -> list[FlutterPoint]:
    """Oscillatory crossings along the list by :mod:`.crossing`'s rule."""
    v = seg.vel
    n = v.size
    axis = v if n < 2 or np.all(np.diff(v) > 0) or np.all(np.diff(v) < 0) \
        else np.arange(n, dtype=float)
    ok = np.isfinite(g) & np.isfinite(f)
    gg = np.where(ok, g, -np.inf)
    ff = np.where(ok, f, 0.0)
    _warn_real_crossings(model, g, f, v, warns)
    pts: list[FlutterPoint] = []
    for c in crossing_candidates(axis, gg, ff):
        j = c.branch

        def g_at(s: float, j: int = j) -> float:
            return float(seg.solve(s)[0].damping[j, 0])

        soft, peak, s_hi = False, float("nan"), float(c.hi)
        if c.kind == "hump":
            s_star, peak = golden_max(g_at, float(c.lo), float(c.hi))
            soft = True
            target = crossing_target(float(g[j, c.lo]), peak)
            if target is None:
                warns.append(f"branch {j + 1}: damping peaks at g={peak:.3g} between "
                             f"triples {c.lo + 1} and {c.hi + 1} (refined hump): no crossing")
                continue
            s_hi = s_star
        else:
            target = c.target
            if c.turn >= 0:
                _, peak = golden_max(g_at, float(c.lo), float(c.turn))
                peak = max(peak, float(g[j, c.hi]))
                soft = True
        if c.kind == "hump":
            s_f = float(brentq(lambda s, tg=target: g_at(s) - tg, float(c.lo), s_hi,
                               xtol=1e-9 * max(s_hi, 1.0)))
            sol, rho, mf, vf = seg.solve(s_f)
            ff_ = float(sol.frequency_hz[j, 0])
            vec = sol.eigenvectors[j, :, 0] if sol.eigenvectors is not None else None
            i_seg = int(min(math.floor(s_f), n - 2))
            slope = _slope(g, v, j, i_seg)
        else:
            i = c.lo
            t = (target - g[j, i]) / (g[j, i + 1] - g[j, i])
            vf = float(v[i] + t * (v[i + 1] - v[i]))
            ff_ = float(f[j, i] + t * (f[j, i + 1] - f[j, i]))
            rho = float(seg.dens[i] + t * (seg.dens[i + 1] - seg.dens[i]))
            mf = float(seg.mach[i] + t * (seg.mach[i + 1] - seg.mach[i]))
            vec = vecs[j, :, i + 1]
            slope = _slope(g, v, j, i)
        if vec is not None and np.all(np.isfinite(vec)):
            label, part = mechanism_label(vec, model)
        else:
            label, part = model.names[j], ()
        pts.append(FlutterPoint(
            float(vf), ff_, rho, mf, j + 1, label, "flutter",
            reduced_frequency=float(2 * np.pi * ff_ * b / vf),
            dynamic_pressure=float(0.5 * rho * vf**2), damping_slope=slope,
            participation=part, soft=soft, peak_damping=float(peak)))
    return pts


def _slope(g: np.ndarray, v: np.ndarray, j: int, i: int) -> float:
    dv = float(v[i + 1] - v[i])
    return float((g[j, i + 1] - g[j, i]) / dv) if dv != 0 else float("nan")


def _warn_real_crossings(model: ModalModel, g: np.ndarray, f: np.ndarray, v: np.ndarray,
                         warns: list[str]) -> None:
    """Name the zero-frequency sign changes of ``g`` (real roots), which are no flutter."""
    for j in range(g.shape[0]):
        for i in range(g.shape[1] - 1):
            if not (f[j, i] == 0.0 or f[j, i + 1] == 0.0):
                continue
            if crossing_target(float(g[j, i]), float(g[j, i + 1])) is None:
                continue
            warns.append(f"branch {j + 1} ({model.names[j]}): a zero-frequency (real) root "
                         f"crosses g = 0 between V={v[i]:.6g} and {v[i + 1]:.6g}: not "
                         "flutter (static or rigid-body; divergence is det(K - q Q^R(0)) = 0)")


def _divergence_points(model: ModalModel, tables: list[GAFTable], dens: np.ndarray,
                       mach: np.ndarray, v: np.ndarray, interpolation: str,
                       warns: list[str]) -> list[FlutterPoint]:
    """Divergence where ``rho V^2 / 2`` reaches ``q_D(M)`` along the list (as solve_pk)."""
    n = v.size
    qd = np.full(n, np.inf)
    shapes: list[np.ndarray | None] = [None] * n
    for i in range(n):
        gaf = tables[i]
        # the steady limit solve_pk uses: Q^R at k = 0, or at k_min when the table starts
        # above 0.01 (pk._divergence_points)
        aero = aero_table(gaf.reduced_frequencies, gaf.matrices, interpolation)
        qr0, _ = interp_q_reference(aero, gaf.k_min if gaf.k_min > 0.01 else 0.0)
        q, x = divergence_pressures(model.stiffness, qr0)
        if q.size:
            qd[i], shapes[i] = float(q[0]), x[:, 0]
    margin = 0.5 * dens * v**2 - qd
    out: list[FlutterPoint] = []
    if n and np.isfinite(margin[0]) and margin[0] >= 0:
        warns.append(f"already beyond divergence at the first triple (q = "
                     f"{0.5 * dens[0] * v[0] ** 2:.6g} >= q_D = {qd[0]:.6g})")
    for i in range(n - 1):
        ma, mb = margin[i], margin[i + 1]
        if not (np.isfinite(ma) and np.isfinite(mb) and ma < 0.0 <= mb):
            continue
        t = -ma / (mb - ma)
        vd = float(v[i] + t * (v[i + 1] - v[i]))
        rho = float(dens[i] + t * (dens[i + 1] - dens[i]))
        xs = shapes[i + 1]
        label, part = mechanism_label(xs.astype(complex), model) if xs is not None \
            else ("", ())
        out.append(FlutterPoint(
            vd, 0.0, rho, float(mach[i] + t * (mach[i + 1] - mach[i])),
            int(np.argmax(part)) + 1 if part else 1, label, "divergence",
            reduced_frequency=0.0, dynamic_pressure=float(0.5 * rho * vd * vd),
            participation=part))
    return out
