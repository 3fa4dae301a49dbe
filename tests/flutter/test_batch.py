"""Batch p-k kernel: equals the loop of single solutions; bad input."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.flutter.batch import solve_batch
from flutterrisk.flutter.pk import solve_pk
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.modal import ModalModel

from ._bah import bah_problem
from ._sections import typical_section_problem
from ._tolerances import batch_error, pk_error


def _variants(prob, n, seed, cov=0.05):
    rng = np.random.default_rng(seed)
    m0, k0 = prob.model.mass, prob.model.stiffness
    ms, ks = [], []
    for _ in range(n):
        s = np.diag(1 + cov * rng.standard_normal(m0.shape[0]))
        ks.append(s @ k0 @ s)
        ms.append(m0 * (1 + cov * rng.standard_normal()))
    return np.array(ms), np.array(ks)


def test_typical_section_batch_equals_loop():
    prob = typical_section_problem()
    ms, ks = _variants(prob, 12, seed=11)
    r = solve_batch(prob, ms, ks, speed_tol=1e-4)
    for i in range(12):
        p = FlutterProblem(ModalModel(ms[i], ks[i], mode_names=prob.model.names), prob.gaf,
                           prob.density, prob.velocities)
        c = solve_pk(p).critical
        if c is None:
            assert r.flutter_speed[i] == np.inf and r.mode[i] == 0
            assert r.status[i] == "no-flutter"
            continue
        # both refined (Brent / Illinois): to the sum of the two paths' errors
        rtol = batch_error(1e-4, c.velocity * c.damping_slope) + pk_error(
            c.velocity * c.damping_slope)
        assert r.flutter_speed[i] == pytest.approx(c.velocity, rel=rtol)
        assert r.frequency_hz[i] == pytest.approx(c.frequency_hz, rel=1e-3)
        assert r.mode[i] == c.mode and r.mechanism[i] == c.mechanism
        assert r.status[i] == "ok"


def test_no_flutter_is_inf_not_nan():
    prob = typical_section_problem(velocities=np.linspace(0.1, 2.0, 20))
    r = solve_batch(prob, prob.model.mass, prob.model.stiffness)
    assert r.flutter_speed[0] == np.inf and r.mode[0] == 0 and r.status == ["no-flutter"]
    assert r.mechanism == [""]


def test_threads_give_identical_results():
    prob = typical_section_problem()
    ms, ks = _variants(prob, 16, seed=2)
    a = solve_batch(prob, ms, ks, n_jobs=1)
    b = solve_batch(prob, ms, ks, n_jobs=2)
    np.testing.assert_array_equal(a.flutter_speed, b.flutter_speed)
    np.testing.assert_array_equal(a.mode, b.mode)


def test_bah_batch_vs_solve_pk(nastran_dir):
    """BAH wing Q_hh (bah_plane_qhh.op4/.f06, M 0.2): batch = single p-k solutions."""
    prob = bah_problem(nastran_dir)
    ms, ks = _variants(prob, 4, seed=7, cov=0.03)
    r = solve_batch(prob, ms, ks, extrapolate=True, speed_tol=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(4):
            p = FlutterProblem(ModalModel(ms[i], ks[i], mode_names=prob.model.names),
                               prob.gaf, prob.density, prob.velocities)
            c = solve_pk(p, extrapolate=True).critical
            v_dg_dv = c.velocity * c.damping_slope
            assert r.flutter_speed[i] == pytest.approx(
                c.velocity, rel=batch_error(1e-4, v_dg_dv) + pk_error(v_dg_dv))
            assert r.mode[i] == c.mode
    # nominal: NASTRAN interpolates the mode 4 crossing at ~394.0 m/s, 3.18 Hz
    # (bah_plane_qhh.f06, SUBCASE 2, POINT 4, between 392.07 and 406.55 m/s)
    nom = solve_batch(prob, prob.model.mass, prob.model.stiffness, extrapolate=True)
    assert nom.flutter_speed[0] == pytest.approx(394.0, rel=0.01)
    assert nom.frequency_hz[0] == pytest.approx(3.18, rel=0.01)
    assert nom.mode[0] == 4


@pytest.mark.parametrize("bad", ["shape", "nan", "asym", "notspd"])
def test_bad_variants(bad):
    prob = typical_section_problem()
    m, k = prob.model.mass.copy(), prob.model.stiffness.copy()
    if bad == "shape":
        k = np.eye(3)
    elif bad == "nan":
        k[0, 0] = np.nan
    elif bad == "asym":
        m[0, 1] += 1.0
    else:
        m = -m
    with pytest.raises(InputError):
        solve_batch(prob, m, k)


@pytest.mark.parametrize("kw", [{"speed_tol": 0.0}, {"n_jobs": 0}, {"method": "nope"}])
def test_bad_options(kw):
    prob = typical_section_problem()
    with pytest.raises(InputError):
        solve_batch(prob, prob.model.mass, prob.model.stiffness, **kw)


def test_k_range_checked():
    prob = typical_section_problem(kt=np.concatenate([[0.0], np.geomspace(0.005, 3.0, 40)]))
    with pytest.raises(InputError, match="extrapolate=True"):
        solve_batch(prob, prob.model.mass, prob.model.stiffness)


def test_batch_vs_straightforward_reference_loop():
    """The numba batch against the plain NumPy/SciPy loop of ``_pk_numpy`` (the
    benchmark baseline): both refine to speed_tol = 1e-4 relative."""
    from flutterrisk.flutter._pk_numpy import aero_table, flutter_speed_reference

    prob = typical_section_problem(velocities=np.linspace(0.2, 3.2, 16))
    ms, ks = _variants(prob, 3, seed=5)
    r = solve_batch(prob, ms, ks, speed_tol=1e-4)
    aero = aero_table(prob.gaf.reduced_frequencies, prob.gaf.matrices)
    for i in range(3):
        v, f, mode = flutter_speed_reference(ms[i], ks[i], np.zeros((2, 2)), aero, 1.0, 1.0,
                                             prob.velocities, speed_tol=1e-4)
        assert r.flutter_speed[i] == pytest.approx(v, rel=2e-4)
        assert r.frequency_hz[i] == pytest.approx(f, rel=1e-3)
        assert r.mode[i] == mode


def test_counters_reported():
    prob = typical_section_problem()
    r = solve_batch(prob, prob.model.mass, prob.model.stiffness)
    c = r.extra["counters"][0]
    assert c[0] > 0 and c[3] > 0  # Newton solves in the sweep, refinement steps


def test_divergence_speed_closed_form():
    # typical section: sqrt(mu r^2 / (1 + 2a)) = sqrt(8) (closed form), below V_max = 3.2
    prob = typical_section_problem()
    r = solve_batch(prob, prob.model.mass, prob.model.stiffness)
    assert r.divergence_speed[0] == pytest.approx(np.sqrt(8.0), rel=1e-10)
    # divergence scales with sqrt(K_alpha); a stiffer spring moves it above V_max
    k1, k2 = prob.model.stiffness.copy(), prob.model.stiffness.copy()
    k1[1, 1] *= 1.2
    k2[1, 1] *= 1.3
    r2 = solve_batch(prob, prob.model.mass, np.array([prob.model.stiffness, k1, k2]))
    assert r2.divergence_speed[0] == pytest.approx(np.sqrt(8.0), rel=1e-10)
    assert r2.divergence_speed[1] == pytest.approx(np.sqrt(9.6), rel=1e-10)
    assert r2.divergence_speed[2] == np.inf  # sqrt(10.4) = 3.22 > V_max = 3.2


@pytest.mark.parametrize("method", ["ss", "ss-roger"])
def test_bah_state_space_batch_agrees_with_pk_batch(nastran_dir, method):
    """Batch state space with the case's fit range (k <= 0.2, cases.CASE_OPTIONS) vs batch
    p-k on BAH variants: within the issue's 2 % (measured median 0.3 %, max 0.5 %)."""
    prob = bah_problem(nastran_dir)
    ms, ks = _variants(prob, 6, seed=3, cov=0.03)
    pk = solve_batch(prob, ms, ks, extrapolate=True)
    ss = solve_batch(prob, ms, ks, method=method, k_fit_max=0.2)
    ok = np.isfinite(pk.flutter_speed)
    assert ok.sum() >= 5 and np.all(np.isfinite(ss.flutter_speed[ok]))
    np.testing.assert_allclose(ss.flutter_speed[ok], pk.flutter_speed[ok], rtol=0.02)
    np.testing.assert_allclose(ss.frequency_hz[ok], pk.frequency_hz[ok], rtol=0.02)
