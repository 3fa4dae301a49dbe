"""The hump rule of flutter/crossing.py on the state-space and PKNL paths (issue 20).

A constructed one-degree-of-freedom problem whose damping ``g(V)`` rises to a peak
that only just reaches, or only just misses, zero between two speeds of the table, so
that no tabulated speed shows the sign of the peak:

* aerodynamics ``Q(s) = A s^2 / (s + beta)`` (``s = p b / V``), exactly Roger's form
  with one lag at ``beta``: ``Q = A s - A beta s / (s + beta)``, i.e. ``A0 = A2 = 0``,
  ``A1 = A``, ``D = -A beta``, ``E = 1``, lag root ``beta``. On ``s = ik`` the
  aerodynamic damping of a root at ``omega_0`` is ``g_aero ~ (rho b^2 A / 2 M)
  k / (beta^2 + k^2)``, largest at ``k = beta``, i.e. at ``V = omega_0 b / beta``;
* viscous damping ``C = 2 zeta omega_0 M``, ``zeta`` tuned (below, by scipy's brentq
  and bounded minimize_scalar on the exact eigenvalues of the state matrix, not by the
  solvers' own golden section) so that the peak of ``g`` is exactly ``+1e-4`` (a soft
  flutter crossing) or ``-1e-4`` (no flutter).

The same decision must come out of every path: the state-space solver with the exact
(Roger) RFA, and PKNL on a dense ``Q(ik)`` table (p-k re-solved between triples). The
lead's tests/flutter/test_crossing.py holds the p-k paths to the same problem.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.rfa import RationalApproximation
from flutterrisk.flutter import _ss_reference
from flutterrisk.flutter.crossing import HUMP_TOL, crossing_candidates
from flutterrisk.flutter.pknl import solve_pknl
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.statespace import batch_flutter_speeds, solve_state_space
from flutterrisk.modal import ModalModel

OMEGA0 = 2.0 * math.pi          # rad/s (1 Hz)
B = 1.0                         # semichord [m]
RHO = 1.0                       # kg/m^3
BETA = 0.2                      # lag root: the aerodynamic damping peaks at k = beta
A_AERO = 0.016                  # g_aero peak ~ rho b^2 A / (4 beta M) = 0.02
V_PEAK = OMEGA0 * B / BETA      # 31.4 m/s
#: the table: the peak (31.4 m/s) lies between 25 and 40 m/s, both ~5e-4 below it
SPEEDS = np.array([10.0, 25.0, 40.0, 55.0, 70.0])
PEAK = 1e-4


def _rfa() -> RationalApproximation:
    z = np.zeros((1, 1))
    return RationalApproximation("roger", a0=z, a1=np.array([[A_AERO]]), a2=z,
                                 d=np.array([[-A_AERO * BETA]]), e=np.array([[1.0]]),
                                 r=np.array([BETA]), semichord=B, n_lags=1)


def _model(zeta: float) -> ModalModel:
    return ModalModel(np.array([[1.0]]), np.array([[OMEGA0**2]]),
                      np.array([[2.0 * zeta * OMEGA0]]))


def _g_exact(zeta: float, v: float) -> float:
    """g = 2 Re p / Im p of the structural root of the exact state matrix."""
    m = _model(zeta)
    rfa = _rfa()
    blocks = _ss_reference.prepare(m.mass, m.stiffness, m.damping_matrix, rfa.a0, rfa.a1,
                                   rfa.a2, rfa.d, RHO, B)
    lam = np.linalg.eigvals(_ss_reference.assemble(*blocks, rfa.e, rfa.r, RHO, B, v))
    p = lam[np.argmax(lam.imag)]
    return 2.0 * p.real / p.imag


def _peak_exact(zeta: float) -> tuple[float, float]:
    res = minimize_scalar(lambda v: -_g_exact(zeta, v), bounds=(25.0, 40.0),
                          method="bounded", options={"xatol": 1e-10})
    return float(res.x), -float(res.fun)


def _zeta_for(peak: float) -> float:
    return float(brentq(lambda z: _peak_exact(z)[1] - peak, 0.0, 0.5, xtol=1e-15))


@pytest.fixture(scope="module", params=[+PEAK, -PEAK], ids=["peak+1e-4", "peak-1e-4"])
def hump(request):
    zeta = _zeta_for(request.param)
    k = np.linspace(0.0, 1.0, 201)      # k of the roots: 0.09 (70 m/s) .. 0.63 (10 m/s)
    s = 1j * k
    q = (A_AERO * s**2 / (s + BETA))[:, None, None]
    table = GAFTable(k, q, B, 0.0, "A s^2/(s+beta)")
    return request.param, zeta, table


def test_the_constructed_problem_is_a_hidden_hump(hump):
    """The premise: a peak of +-1e-4 near 31.4 m/s that no table speed shows."""
    peak, zeta, _ = hump
    v_star, g_star = _peak_exact(zeta)
    assert g_star == pytest.approx(peak, abs=1e-12)
    assert abs(v_star - V_PEAK) < 0.05 * V_PEAK     # near k = beta (the stiffening moves it)
    g_tab = np.array([_g_exact(zeta, v) for v in SPEEDS])
    assert np.all(g_tab < 0)                        # no sign change in the table
    assert -HUMP_TOL < g_tab.max() < -2e-4          # within the rule's window, hidden
    cands = crossing_candidates(SPEEDS, g_tab[None], np.ones((1, SPEEDS.size)))
    assert [(c.kind, c.lo) for c in cands] in ([("hump", 0)], [("hump", 1)])


def test_state_space_decides_the_hump_by_its_refined_peak(hump):
    peak, zeta, table = hump
    prob = FlutterProblem(_model(zeta), table, RHO, SPEEDS, name="hump")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve_state_space(prob, rfa=_rfa(), tol=1e-6)
    # the exact RFA: the state-space roots are the exact ones (tests/flutter/test_statespace)
    assert np.all(sol.damping[0] < 0)
    if peak > 0:
        c = sol.critical
        assert c is not None and c.soft
        assert c.peak_damping == pytest.approx(PEAK, abs=1e-7)   # golden section on g(V)
        # the crossing: the exact g(V) = 0 on the rising side, by brentq
        v_cross = brentq(lambda v: _g_exact(zeta, v), 25.0, _peak_exact(zeta)[0],
                         xtol=1e-12)
        assert c.velocity == pytest.approx(v_cross, rel=1e-5)
        assert c.frequency_hz == pytest.approx(1.0, rel=0.05)
    else:
        assert sol.critical is None
        assert any("peaks at g=" in w and "no crossing" in w for w in sol.warnings)


def test_pknl_decides_the_hump_by_its_refined_peak(hump):
    peak, zeta, table = hump
    n = SPEEDS.size
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve_pknl(_model(zeta), lambda m: table, np.full(n, RHO), np.zeros(n),
                         SPEEDS)
    assert np.all(sol.damping[0] < 0)
    if peak > 0:
        c = sol.critical
        assert c is not None and c.soft and c.kind == "flutter"
        # p-k reads Q at s = ik, not at the root's s = (g/2 + i) k: its g differs from
        # the exact root's by a term ~ g (measured: peak 0.9899e-4 for +1e-4; the dense
        # spline's own error is ~1e-9), far from flipping the decision
        assert c.peak_damping == pytest.approx(PEAK, abs=2e-6)
        v_cross = brentq(lambda v: _g_exact(zeta, v), 25.0, _peak_exact(zeta)[0],
                         xtol=1e-12)
        assert c.velocity == pytest.approx(v_cross, rel=1e-4)
        assert c.density == RHO and c.mach == 0.0
    else:
        assert sol.critical is None
        assert any("peaks at g=" in w and "no crossing" in w for w in sol.warnings)
    assert not sol.divergence_points


@pytest.mark.parametrize("n_steps", [4, 40])
def test_state_space_batch_kernel_and_its_reference_decide_the_hump(hump, n_steps):
    """The sweep of the batch kernel (numba) and of its NumPy twin: the same rule on the
    sampled least-stable root (a hump refined by golden section, or a crossing whose
    envelope turns back at the next step), the same decision and the same numbers;
    4 steps hide the peak between samples, 40 sample it finely."""
    peak, zeta, _ = hump
    m = _model(zeta)
    rfa = _rfa()
    got = batch_flutter_speeds(rfa, m.mass, m.stiffness, m.damping_matrix, RHO, 10.0, 70.0,
                               tol=1e-6, n_steps=n_steps, peaks=True)
    ref = _ss_reference.batch_reference(
        m.mass[None], m.stiffness[None], m.damping_matrix[None], rfa.a0, rfa.a1, rfa.a2,
        rfa.d, rfa.e, rfa.r, RHO, B, 10.0, 70.0, 1e-6, n_steps)
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-10)
    speed, _, _, status, g_peak = (float(x[0]) for x in got)
    if peak > 0:
        v_cross = brentq(lambda v: _g_exact(zeta, v), 25.0, _peak_exact(zeta)[0],
                         xtol=1e-12)
        assert status == 0 and speed == pytest.approx(v_cross, rel=1e-5)
        assert g_peak == pytest.approx(PEAK, abs=1e-7)
    else:
        assert status == 1 and math.isinf(speed) and math.isnan(g_peak)
    four = batch_flutter_speeds(rfa, m.mass, m.stiffness, m.damping_matrix, RHO, 10.0, 70.0,
                                tol=1e-6, n_steps=n_steps)
    assert len(four) == 4                 # the default return is unchanged


def test_pknl_refines_across_mach_changes_with_the_listed_tables_only(hump):
    """Triples whose Mach number changes from one to the next: the hump is refined on
    Q blended linearly between the two triples' tables, so ``gaf`` is called at the
    listed Machs only (a dict lookup here, which has no other Mach). The tables are
    the same Q, so the answer is the one-Mach answer."""
    peak, zeta, table = hump
    n = SPEEDS.size
    machs = np.linspace(0.0, 0.4, n)
    tables = {float(m): GAFTable(table.reduced_frequencies, table.matrices, B, float(m))
              for m in machs}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sol = solve_pknl(_model(zeta), tables.__getitem__, np.full(n, RHO), machs, SPEEDS)
        one = solve_pknl(_model(zeta), lambda m: table, np.full(n, RHO), np.zeros(n),
                         SPEEDS)
    if peak > 0:
        c, c1 = sol.critical, one.critical
        assert c is not None and c1 is not None and c.soft
        assert c.peak_damping == pytest.approx(c1.peak_damping, abs=1e-12)
        assert c.velocity == pytest.approx(c1.velocity, rel=1e-12)
        i = int(np.searchsorted(SPEEDS, c.velocity))
        assert machs[i - 1] < c.mach < machs[i]
    else:
        assert sol.critical is None and one.critical is None
