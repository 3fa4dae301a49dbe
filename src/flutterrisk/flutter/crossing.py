"""One rule for flutter crossings, shared by every solver path.

Flutter is the first speed at which a tracked oscillatory branch's damping ``g``
reaches zero. The solvers sample ``g`` on a speed table; this module decides from
those samples where a crossing can be, and how each candidate is settled:

* **Sign change** between two table speeds, ``g_a < target < g_b``
  (:func:`crossing_target`; the target is 0, or ``g_tol / 2`` for a branch that is
  neutral before it). The crossing is root-found in ``[V_a, V_b]``.
* **Hump** (a *soft* crossing): a sampled local maximum ``g_{i-1} < g_i > g_{i+1}``
  with all three samples below the target and the peak within :data:`HUMP_TOL` of
  zero (the sample itself, or the vertex of the parabola through the three
  samples). Whether the branch crosses is decided only after the peak has been
  refined on ``[V_{i-1}, V_{i+1}]`` (golden section on ``g(V)``, :func:`golden_max`):
  it crosses when the refined peak ``g*`` lies above the target, and the crossing is
  then root-found in ``[V_{i-1}, V*]``.
* A sign-change crossing at ``[V_{i-1}, V_i]`` whose branch turns back at the next
  sample (``g_{i+1} < g_i``, ``g_i <= HUMP_TOL``) is soft too: its peak is refined the
  same way, so that the two sides of a peak that touches zero by a hair (a sample at
  ``+1e-7`` on one machine and ``-1e-7`` on another) give the same crossing, the same
  ``soft`` flag and the same peak damping.

Before this rule the p-k batch kernel and ``solve_pk`` decided such humps by the sign
of the sampled ``g`` alone, which their different Newton tolerances (and the
machine's rounding) could flip: a variant of the coarse tail crossed at 333.5 m/s on
one path and 342.0 m/s on the other (issue 20).

The decision is then robust to everything but a refined peak within the solvers'
own accuracy of the target (``|g*| <~ 1e-7``): the peak of a smooth ``g(V)`` is
located to ``speed_tol`` in ``V``, which moves ``g*`` by ``g'' (speed_tol V)^2 / 2``.

The same logic is written three times, each for a reason: here for the NumPy paths
(``solve_pk``, the NumPy reference of the kernel, state space and PKNL), and inside
the numba p-k kernel (:mod:`flutterrisk.flutter._kernels`, which cannot call back
into Python); ``tests/flutter/test_crossing.py`` holds the two to the same decisions.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

__all__ = [
    "G_TOL",
    "HUMP_TOL",
    "Candidate",
    "crossing_candidates",
    "crossing_target",
    "golden_max",
    "is_hump",
    "parabola_vertex",
]

#: A crossing needs ``g_after - g_before`` above this (ignores round-off flicker of
#: aerodynamically uncoupled modes whose ``g`` is +-1e-15); a hump's sampled maximum
#: must stand above both neighbours by this much.
G_TOL = 1e-6

#: A sampled damping maximum this close to zero (below it, or above it for a branch
#: that turns back right after a crossing) is refined before the crossing is decided.
#: A wider window only costs refinements (~20 root solves each) and cannot change a
#: decision a finer speed table would make; a narrower one can miss a hump that the
#: table hides between two samples. The parabola through the three samples (whose
#: vertex also counts) catches a peak that lies well between them.
HUMP_TOL = 2e-3

#: Golden-section tolerance on the peak speed, relative. The peak damping's error is
#: ``g'' (rel_tol V)^2 / 2``: ~1e-10 for the tail's humps (g'' V^2 ~ 1e-1 ... 1e1).
PEAK_REL_TOL = 1e-5

_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


def crossing_target(ga: float, gb: float, g_tol: float = G_TOL) -> float | None:
    """Level of ``g`` whose crossing marks flutter between two speeds, or None.

    Normally 0 (``g_a < -g_tol < 0 < g_b``). A branch that is neutral before the
    crossing (``|g_a| <= g_tol``: undamped coalescence flutter, where ``g`` rises like
    ``sqrt(V - V_F)``) is crossed at the level ``g_tol / 2`` so that the root is
    well posed. Round-off flicker of uncoupled modes (``|g| ~ 1e-15``) never counts.
    ``gb`` may be a refined hump peak instead of a table value.

    Parameters
    ----------
    ga, gb : float
        Damping ``g`` at the lower and the upper speed.
    g_tol : float
        Damping below which a branch counts as neutral.

    Returns
    -------
    float or None
        The level to find the crossing of; None: no flutter between the two.
    """
    target = 0.0 if ga < -g_tol else 0.5 * g_tol
    if ga < target < gb and gb - ga > g_tol:
        return target
    return None


def parabola_vertex(v: np.ndarray, g: np.ndarray) -> float:
    """Value at the vertex of the parabola through three points ``(v_k, g_k)``.

    Parameters
    ----------
    v, g : (3,) ndarray
        The three abscissae (distinct) and values.

    Returns
    -------
    float
        The vertex value; the middle value when the three are collinear or the
        parabola opens upwards (no interior maximum).
    """
    v0, v1, v2 = (float(x) for x in v)
    g0, g1, g2 = (float(x) for x in g)
    d01 = (g1 - g0) / (v1 - v0)
    d12 = (g2 - g1) / (v2 - v1)
    a = (d12 - d01) / (v2 - v0)
    if not a < 0.0:
        return g1
    bcoef = d01 - a * (v0 + v1)
    vs = -bcoef / (2.0 * a)
    return float(a * vs * vs + bcoef * vs + (g0 - a * v0 * v0 - bcoef * v0))


def is_hump(g3: np.ndarray, v3: np.ndarray, g_tol: float = G_TOL,
            hump_tol: float = HUMP_TOL) -> bool:
    """Whether three consecutive samples hold a hump to refine (all below zero).

    The middle sample stands above both neighbours by more than ``g_tol``, none lies
    above the crossing target, and the sampled maximum or the parabola's vertex is
    within ``hump_tol`` of zero.

    Parameters
    ----------
    g3 : (3,) ndarray
        Damping ``g`` of the three samples [-].
    v3 : (3,) ndarray
        Their speeds [deck units], increasing.
    g_tol : float
        Damping tolerance of a crossing and of a hump's rise [-].
    hump_tol : float
        How close to zero the peak must come to be refined [-].

    Returns
    -------
    bool
        True when the three samples hold a hump to refine.
    """
    g0, g1, g2 = (float(x) for x in g3)
    if not (g1 - g0 > g_tol and g1 - g2 > g_tol):
        return False
    if crossing_target(g0, g1, g_tol) is not None or crossing_target(g1, g2, g_tol) \
            is not None or g1 > 0.0:
        return False
    return max(g1, parabola_vertex(v3, g3)) >= -hump_tol


@dataclass(frozen=True)
class Candidate:
    """Where one branch may cross, from its sampled damping.

    Attributes
    ----------
    branch : int
        0-based branch index.
    kind : {"sign", "hump"}
        A sampled sign change, or a hump whose refined peak decides.
    lo, hi : int
        Table indices bracketing the crossing (sign) or the peak (hump).
    turn : int
        For a sign change whose branch turns back at the next sample
        (a soft crossing): the index of the sample after it (``hi + 1``); else -1.
    target : float
        Crossing level of ``g`` (:func:`crossing_target`) for a sign change; 0 for a
        hump (its target is settled against the refined peak).
    """

    branch: int
    kind: str
    lo: int
    hi: int
    turn: int
    target: float


def crossing_candidates(velocities: np.ndarray, damping: np.ndarray,
                        frequency: np.ndarray, *, g_tol: float = G_TOL,
                        hump_tol: float = HUMP_TOL) -> list[Candidate]:
    """Every place the sampled damping table says a branch may cross.

    Parameters
    ----------
    velocities : (n_v,) array
        The speed table [m/s].
    damping, frequency : (n_branches, n_v) arrays
        Sampled ``g`` [-] and frequency [Hz] of each branch; a candidate needs
        oscillatory roots (frequency > 0) at every sample it uses.
    g_tol : float
        Damping below which a branch counts as neutral (:func:`crossing_target`).
    hump_tol : float
        How close to zero a sampled hump's peak must come to be a (soft) candidate.

    Returns
    -------
    list of Candidate
        In branch order, then speed order. Convergence checks are the caller's.
    """
    vel = np.asarray(velocities, dtype=float)
    out: list[Candidate] = []
    nb, nv = damping.shape
    for j in range(nb):
        g, f = damping[j], frequency[j]
        for i in range(1, nv):
            if not (f[i - 1] > 0 and f[i] > 0):
                continue
            tgt = crossing_target(float(g[i - 1]), float(g[i]), g_tol)
            if tgt is not None:
                turn = -1
                if i + 1 < nv and f[i + 1] > 0 and g[i + 1] < g[i] - g_tol \
                        and g[i] <= hump_tol:
                    turn = i + 1
                out.append(Candidate(j, "sign", i - 1, i, turn, tgt))
            elif i + 1 < nv and f[i + 1] > 0 and is_hump(g[i - 1:i + 2], vel[i - 1:i + 2],
                                                          g_tol, hump_tol):
                out.append(Candidate(j, "hump", i - 1, i + 1, -1, 0.0))
    return out


def golden_max(fun: Callable[[float], float], a: float, b: float,
               rel_tol: float = PEAK_REL_TOL, max_iter: int = 80) -> tuple[float, float]:
    """Maximum of a unimodal ``fun`` on ``[a, b]`` by golden-section search.

    Written out (not ``scipy.optimize.minimize_scalar``) so that the numba kernel's
    twin (:func:`flutterrisk.flutter._kernels.golden_max`) takes the very same steps,
    which the tests compare evaluation by evaluation.

    Parameters
    ----------
    fun : callable
        ``float -> float``, unimodal on ``[a, b]``.
    a, b : float
        The bracket.
    rel_tol : float
        Relative width of the final bracket.
    max_iter : int
        Most golden-section steps.

    Returns
    -------
    x, fun(x)
        The best point evaluated and its value; stops when the bracket is below
        ``rel_tol * x`` wide.
    """
    x1 = b - _INVPHI * (b - a)
    x2 = a + _INVPHI * (b - a)
    f1, f2 = fun(x1), fun(x2)
    for _ in range(max_iter):
        if b - a <= rel_tol * abs(0.5 * (a + b)):
            break
        if f1 >= f2:
            b, x2, f2 = x2, x1, f1
            x1 = b - _INVPHI * (b - a)
            f1 = fun(x1)
        else:
            a, x1, f1 = x1, x2, f2
            x2 = a + _INVPHI * (b - a)
            f2 = fun(x2)
    return (x1, f1) if f1 >= f2 else (x2, f2)
