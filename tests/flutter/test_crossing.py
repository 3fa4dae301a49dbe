"""The one crossing rule (:mod:`flutterrisk.flutter.crossing`) on every p-k path.

The constructed hump problem: one mode (``M = 1``, ``K = omega^2 = 1``, ``b = rho = 1``)
with the aerodynamics ``Q(s) = A s^2 / (s + beta)``, ``s = ik`` (exactly Roger's form
``A s - A beta s / (s + beta)``). Its aerodynamic damping ``-rho b V Q^I / (2k)``
peaks at ``k = beta``, so ``g(V)`` rises to a maximum and falls again: a hump. The
viscous damping ``c`` is tuned (Brent, on an independent scalar solution of the 1-DOF
p-k equation with the exact ``Q``) so that the peak is exactly ``+1e-4`` or ``-1e-4``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.flutter import _kernels as K
from flutterrisk.flutter import solve_pk
from flutterrisk.flutter._pk_numpy import aero_table, flutter_crossing_reference
from flutterrisk.flutter.batch import solve_batch
from flutterrisk.flutter.crossing import (
    G_TOL,
    HUMP_TOL,
    crossing_candidates,
    golden_max,
    is_hump,
    parabola_vertex,
)
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.modal import ModalModel

A, BETA, RHO, B, OMEGA = 0.1, 0.5, 1.0, 1.0, 1.0
SPEED_TOL = 1e-4
#: Q is tabulated at dk = 0.025 and interpolated by a cubic spline: its O(dk^4) error
#: moves the peak damping by ~4e-8 (measured); 1e-6 is 1 % of the +-1e-4 being decided.
PEAK_TOL = 1e-6


def _q_exact(k: np.ndarray | float) -> np.ndarray:
    s = 1j * np.asarray(k, float)
    return A * s**2 / (s + BETA)


def _g_exact(v: float, c: float) -> float:
    """Damping of the 1-DOF p-k root at ``v`` with the exact ``Q`` (fixed point on k)."""
    k = OMEGA * B / v
    p = 0j
    for _ in range(200):
        q = complex(_q_exact(k))
        coef = [1.0, c - RHO * B * v * (q.imag / k) / 2, OMEGA**2 - RHO * v * v * q.real / 2]
        r = np.roots(coef)
        p = r[np.argmax(r.imag)]
        k_new = p.imag * B / v
        if abs(k_new - k) < 1e-15:
            break
        k = k_new
    return 2 * p.real / p.imag


def _peak(c: float) -> tuple[float, float]:
    res = minimize_scalar(lambda v: -_g_exact(v, c), bounds=(1.0, 4.0), method="bounded",
                          options={"xatol": 1e-10})
    return float(res.x), -float(res.fun)


def _problem(c: float, vel: np.ndarray) -> FlutterProblem:
    kt = np.linspace(0.0, 3.0, 121)
    model = ModalModel(np.eye(1), OMEGA**2 * np.eye(1), np.array([[c]]), mode_names=("hump",))
    return FlutterProblem(model, GAFTable(kt, _q_exact(kt).reshape(-1, 1, 1), B, 0.0), RHO,
                          np.asarray(vel, float))


@pytest.fixture(scope="module")
def tuned() -> dict[float, tuple[float, float]]:
    """Viscous damping giving a peak of +-1e-4, and the peak's speed."""
    out = {}
    for target in (1e-4, -1e-4):
        c = brentq(lambda cc, t=target: _peak(cc)[1] - t, 0.0, 0.2, xtol=1e-14)
        out[target] = (c, _peak(c)[0])
    return out


def _tables(v_peak: float) -> dict[str, np.ndarray]:
    hidden = np.array([0.6, 0.9, 1.2, v_peak / 1.27, v_peak * 1.33, 3.4, 5.0])
    sampled = np.sort(np.append(hidden, v_peak))
    return {"peak hidden": hidden, "peak sampled": sampled}


def _all_paths(prob: FlutterProblem) -> dict[str, tuple[float, bool, float]]:
    """(speed, soft, peak damping) of the critical crossing on every p-k path."""
    sol = solve_pk(prob)
    crit = sol.critical
    out = {"solve_pk": (math.inf, False, math.nan) if crit is None
           else (crit.velocity, crit.soft, crit.peak_damping)}
    mdl = prob.model
    aero = aero_table(prob.gaf.reduced_frequencies, prob.gaf.matrices)
    v, _, _, soft, peak = flutter_crossing_reference(
        mdl.mass, mdl.stiffness, mdl.damping_matrix, aero, RHO, B, prob.velocities,
        SPEED_TOL)
    out["numpy reference"] = (v, soft, peak)
    bt = solve_batch(prob, mdl.mass[None], mdl.stiffness[None], mdl.damping_matrix[None],
                     speed_tol=SPEED_TOL)
    out["batch kernel"] = (float(bt.flutter_speed[0]), bool(bt.soft[0]),
                           float(bt.peak_damping[0]))
    return out


@pytest.mark.parametrize("target", [1e-4, -1e-4])
@pytest.mark.parametrize("table", ["peak hidden", "peak sampled"])
def test_hump_same_decision_on_every_pk_path(tuned, target, table):
    c, v_peak = tuned[target]
    prob = _problem(c, _tables(v_peak)[table])
    sampled = solve_pk(prob).damping[0]
    if table == "peak hidden":
        # every sample lies below zero: the sign of the table alone would never cross
        assert sampled.max() < -5e-4
    res = _all_paths(prob)
    for path, (v, soft, peak) in res.items():
        if target > 0:
            assert math.isfinite(v), path
            assert soft, path
            assert peak == pytest.approx(target, abs=PEAK_TOL), path
        else:
            assert v == math.inf, path
    if target > 0:
        speeds = [r[0] for r in res.values()]
        # every path refines the same root to speed_tol (relative)
        assert max(speeds) - min(speeds) <= SPEED_TOL * min(speeds)
        # the crossing lies below the peak, where the exact g(V) passes zero
        v_exact = brentq(lambda v: _g_exact(v, c), 1.2, v_peak, xtol=1e-12)
        assert speeds[0] == pytest.approx(v_exact, rel=SPEED_TOL + 1e-5)


def test_near_miss_is_named(tuned):
    c, v_peak = tuned[-1e-4]
    sol = solve_pk(_problem(c, _tables(v_peak)["peak hidden"]))
    assert sol.critical is None
    assert any("soft near miss" in w for w in sol.warnings)


def test_parabola_vertex_closed_form():
    # g = -2 (v - 3)^2 + 0.5: vertex value 0.5
    v = np.array([1.0, 2.5, 4.0])
    assert parabola_vertex(v, -2 * (v - 3) ** 2 + 0.5) == pytest.approx(0.5, abs=1e-14)
    # opening upwards: the middle sample
    assert parabola_vertex(v, (v - 3) ** 2) == pytest.approx(0.25)


def test_golden_max_on_a_parabola():
    x, fx = golden_max(lambda v: -(v - 1.234) ** 2, 0.5, 2.0, rel_tol=1e-9)
    assert x == pytest.approx(1.234, rel=1e-8)
    assert fx == pytest.approx(0.0, abs=1e-15)


def test_candidates_sign_hump_and_turn():
    vel = np.arange(1.0, 8.0)
    g = np.array([
        [-0.01, -0.005, 0.002, -0.004, -0.01, -0.02, -0.03],  # sign change, turns back
        [-0.01, -0.004, -0.001, -0.003, -0.01, -0.02, -0.03],  # hump at index 2
        [-0.01, -0.05, -0.02, -0.06, -0.08, -0.09, -0.10],  # local max far below zero
        [1e-15, -1e-15, 1e-15, -1e-15, 1e-15, -1e-15, 1e-15],  # round-off flicker
    ])
    f = np.ones_like(g)
    cands = crossing_candidates(vel, g, f)
    assert [(c.branch, c.kind, c.lo, c.hi, c.turn) for c in cands] == [
        (0, "sign", 1, 2, 3), (1, "hump", 1, 3, -1)]
    # a real root (0 Hz) at any sample is never a candidate
    f0 = f.copy()
    f0[1, 2] = 0.0
    assert all(c.branch != 1 for c in crossing_candidates(vel, g, f0))


def test_kernel_twins_agree_with_numpy(rng=None):
    rng = np.random.default_rng(20)
    for _ in range(2000):
        v = np.sort(rng.uniform(1.0, 10.0, 3))
        g = rng.uniform(-3 * HUMP_TOL, HUMP_TOL, 3)
        assert K._is_hump(v[0], v[1], v[2], g[0], g[1], g[2], G_TOL, HUMP_TOL) == \
            is_hump(g, v)
        assert K.parabola_vertex(v[0], v[1], v[2], g[0], g[1], g[2]) == \
            pytest.approx(parabola_vertex(v, g), rel=1e-12, abs=1e-15)
