"""BAH wing Q_hh replay against NASTRAN's PK solution (bah_plane_qhh.f06, SUBCASE 2).

NASTRAN's aerodynamics (QHH of bah_plane_qhh.op4 at M = 0.2) and modes (generalised
mass/stiffness of the f06 eigenvalue table, line 1768) are fed to our p-k solver;
the reference values are parsed from the f06 (crossing: line 2175, POINT 4).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flutterrisk.flutter import solve_flutter
from flutterrisk.io.f06 import read_flutter_summaries
from flutterrisk.problems.cases import load_case


@pytest.fixture(scope="module")
def problem():
    return load_case("bah-qhh")


@pytest.fixture(scope="module")
def nastran(problem):
    return {s.point: s for s in read_flutter_summaries(problem.reference["f06"])
            if s.subcase == 2}


@pytest.fixture(scope="module", params=[True, False], ids=["refined", "table"])
def solution(request, problem):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve_flutter(problem, "pk", extrapolate=True, refine=request.param)


def test_problem_set_up(problem, nastran) -> None:
    """bdf: AERO refc 4 -> b 2, rho 1.225 x FLFACT 4 (1.0); FLFACT 5 M 0.2; no SDAMP."""
    assert problem.semichord == 2.0
    assert problem.density == pytest.approx(1.225)
    assert problem.mach == pytest.approx(0.2)
    assert problem.gaf.n_modes == problem.model.n_modes == 10
    assert problem.gaf.reduced_frequencies.size == 15
    np.testing.assert_allclose(problem.velocities, nastran[4].velocity, rtol=1e-6)
    assert problem.model.damping is None
    np.testing.assert_allclose(problem.model.frequencies_hz[2:4], [2.454016, 3.753996])


def test_reference_parsed(problem) -> None:
    ref = problem.reference
    assert ref["mode"] == 4
    assert ref["v_low"] == pytest.approx(392.06897)
    assert ref["v_high"] == pytest.approx(406.55173)
    assert ref["flutter_velocity"] == pytest.approx(394.0, abs=0.05)
    assert ref["flutter_frequency_hz"] == pytest.approx(3.18, abs=0.005)
    assert "bah_plane_qhh.f06:2175" in ref["source"]


def test_flutter_crossing_within_1_percent(problem, solution) -> None:
    ref = problem.reference
    c = solution.critical
    assert c is not None
    assert c.mode == 4
    assert c.velocity == pytest.approx(ref["flutter_velocity"], rel=0.01)
    assert c.frequency_hz == pytest.approx(ref["flutter_frequency_hz"], rel=0.01)
    # measured: 0.02-0.03 % (refined / linear between table speeds)
    assert c.velocity == pytest.approx(ref["flutter_velocity"], rel=1e-3)


@pytest.mark.parametrize("point", range(3, 11))
def test_elastic_modes_every_velocity(solution, nastran, point: int) -> None:
    """Modes 3-10 at all 30 speeds: |g - g_N| < 1e-3 and |f/f_N - 1| < 1e-3
    (measured worst 2.85e-4 and 3.4e-4; natural spline without the k < 0 mirror:
    3.4e-4 and 4.1e-4)."""
    x = nastran[point]
    i = point - 1
    assert np.max(np.abs(solution.damping[i] - x.damping)) < 1e-3
    osc = x.frequency > 0
    rel = np.abs(solution.frequency_hz[i][osc] / x.frequency[osc] - 1.0)
    assert np.max(rel) < 1e-3


def test_rigid_body_oscillatory_root(solution, nastran) -> None:
    """The rigid plunge-pitch oscillation (NASTRAN POINT 2, our branch 1) at every speed
    where NASTRAN iterated it at KFREQ > 0 (30-334 m/s, k = 0.0376 down to 0.0083, in the sparse
    0.001-0.05 part of the k table): |p - p_N| < 0.5 % |p_N| (measured 0.34 %),
    df/f < 1 % (0.81 %), |dg| < 0.01 while |g_N| < 6 (0.0057; at 334 m/s g_N = -10.7:
    0.077). Before the even (mirrored) spline in k: 32 % in f and 2.4 in g at 334 m/s."""
    x = nastran[2]
    osc = np.flatnonzero(x.kfreq > 0)  # 435 and 450 m/s: complex roots printed at KFREQ 0
    assert x.velocity[osc].max() == pytest.approx(334.13794)
    for j in osc:
        where = x.provenance(int(j))
        p, pn = solution.eigenvalues[0, j], x.eigenvalues[j]
        assert abs(p - pn) < 5e-3 * abs(pn), where
        assert abs(solution.frequency_hz[0, j] / x.frequency[j] - 1.0) < 0.01, where
        if abs(x.damping[j]) < 6.0:
            assert abs(solution.damping[0, j] - x.damping[j]) < 0.01, where


def test_rigid_body_branches_real_where_nastran_is_real(solution, nastran) -> None:
    """Root type of the two rigid branches up to 421 m/s: ours real (f = 0) exactly where
    NASTRAN prints KFREQ = 0 (POINT 1 at every speed -> our branch 2; POINT 2 from
    348.6 m/s -> our branch 1). The VALUES of these real roots are not reproduced: at
    30 m/s NASTRAN has +8.69e-3 (and -8.76e-3 among its "LESS CRITICAL REAL ROOTS"),
    we have +-1.4e-3 (k = 0 problem), because the rigid block of Q^R(0) is nearly
    singular (det ~ 1e-10, a 1e-3-relative cancellation) and NASTRAN's k -> 0 limit
    of the table differs from ours; see flutterrisk.flutter.pk."""
    for point, branch in ((1, 1), (2, 0)):
        x = nastran[point]
        for j in np.flatnonzero(x.velocity <= 421.1):
            assert (solution.frequency_hz[branch, j] == 0.0) == (x.frequency[j] == 0.0), \
                x.provenance(int(j))


def test_k_method_mode4_crossing(problem) -> None:
    """k method: the mode-4 crossing within 1 % of NASTRAN's PK crossing (the k method's
    zero-frequency rigid-body branches also give a spurious V = 0 point, ignored here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = solve_flutter(problem, "k")
    p4 = [p for p in s.flutter_points if p.mode == 4 and p.frequency_hz > 0]
    assert p4
    assert p4[0].velocity == pytest.approx(problem.reference["flutter_velocity"], rel=0.01)
    assert p4[0].frequency_hz == pytest.approx(problem.reference["flutter_frequency_hz"], rel=0.01)
