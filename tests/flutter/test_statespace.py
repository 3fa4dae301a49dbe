"""State-space flutter (METHOD.md [E3]): sign checks with known answers, p-k agreement,
divergence, batch kernel vs NumPy reference, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from _ss_cases import JONES_C, typical_section_gaf, typical_section_model
from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.rfa import RationalApproximation, fit_minimum_state, fit_roger
from flutterrisk.errors import InputError
from flutterrisk.flutter import _ss_reference
from flutterrisk.flutter.pk import solve_pk
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.statespace import (
    _k_limit,
    _k_low,
    auto_fit,
    batch_flutter_speeds,
    divergence_speeds,
    fit_error_at,
    fit_range,
    fit_rfa,
    solve_state_space,
    state_matrix,
)
from flutterrisk.modal import ModalModel

JONES_ROOTS = np.array([g for _, g in JONES_C])


def _random_case(n: int, n_lag: int, seed: int) -> tuple[RationalApproximation, ModalModel]:
    rng = np.random.default_rng(seed)
    g = rng.normal(size=(n, n))
    mass = g @ g.T + n * np.eye(n)
    h = rng.normal(size=(n, n))
    stiff = h @ h.T + n * np.eye(n)
    damp = 0.01 * np.eye(n)
    rfa = RationalApproximation(
        "minimum-state", rng.normal(size=(n, n)), rng.normal(size=(n, n)),
        0.1 * rng.normal(size=(n, n)), rng.normal(size=(n, n_lag)),
        rng.normal(size=(n_lag, n)), np.linspace(0.1, 0.8, n_lag), semichord=0.7)
    return rfa, ModalModel(mass, stiff, damp)


@pytest.mark.parametrize("n, n_lag, seed", [(1, 1, 0), (2, 3, 1), (4, 2, 2)])
def test_every_eigenvalue_solves_the_laplace_domain_flutter_equation(n, n_lag, seed):
    # known answer: p is an eigenvalue of A iff det(p^2 M + p C + K - q Q(p b / V)) = 0
    rfa, model = _random_case(n, n_lag, seed)
    rho, v = 1.1, 3.0
    q = 0.5 * rho * v * v
    lam = np.linalg.eigvals(state_matrix(rfa, model, rho, v))
    assert lam.size == 2 * n + n_lag
    for p in lam:
        terms = [p * p * model.mass, p * model.damping_matrix, model.stiffness,
                 -q * rfa.evaluate_laplace(p * rfa.semichord / v)]
        sv = np.linalg.svd(sum(terms), compute_uv=False)
        scale = sum(np.linalg.norm(t, 2) for t in terms)
        assert sv[-1] <= 1e-10 * scale, (p, sv, scale)


def test_quasi_steady_single_dof_closed_form():
    # M p^2 + (C - q (b/V) a1) p + (K - q a0) = 0 with no lag states: closed-form roots
    m, k, c, a0, a1, b = 2.0, 50.0, 0.1, 3.0, -1.5, 0.5
    rfa = RationalApproximation("roger", [[a0]], [[a1]], [[0.0]], np.zeros((1, 0)),
                                np.zeros((0, 1)), np.zeros(0), b)
    model = ModalModel([[m]], [[k]], [[c]])
    rho, v = 1.2, 4.0
    q = 0.5 * rho * v * v
    expect = np.roots([m, c - q * b / v * a1, k - q * a0])
    got = np.linalg.eigvals(state_matrix(rfa, model, rho, v))
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expect), rtol=1e-12)


def test_single_dof_with_one_lag_closed_form():
    # (m p^2 + k - q a0)(pb/V + r) - q (pb/V) d e = 0: a cubic in p
    m, k, a0, d, e, r, b = 1.0, 9.0, 0.5, 2.0, 0.7, 0.3, 1.0
    rfa = RationalApproximation("minimum-state", [[a0]], [[0.0]], [[0.0]], [[d]], [[e]],
                                [r], b)
    model = ModalModel([[m]], [[k]])
    rho, v = 1.0, 2.0
    q = 0.5 * rho * v * v
    beta = b / v
    cubic = np.polymul([m, 0.0, k - q * a0], [beta, r]) - np.array([0.0, 0.0, q * beta * d * e,
                                                                     0.0])
    expect = np.roots(cubic)
    got = np.linalg.eigvals(state_matrix(rfa, model, rho, v))
    np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(expect), rtol=1e-10)


def _jones_problem(velocities=None) -> FlutterProblem:
    k = np.concatenate([[0.0], np.geomspace(1e-3, 5.0, 200)])
    v = np.linspace(0.5, 3.0, 26) if velocities is None else velocities
    return FlutterProblem(typical_section_model(), typical_section_gaf(k, jones_approx=True),
                          1.0, v, "typical section (Jones)", reference_frequency=1.0)


def test_exact_rfa_state_space_equals_pk():
    # Jones' C(k) makes Q exactly rational: the state-space flutter point must be the
    # p-k one up to the p-k table interpolation (natural spline over 200 k values)
    pr = _jones_problem()
    rfa = fit_roger(pr.gaf, lags=JONES_ROOTS)
    assert rfa.fit_error < 1e-12
    ss = solve_state_space(pr, rfa=rfa, tol=1e-7)
    pk = solve_pk(pr, tol=1e-9)
    a, b = ss.critical, pk.critical
    assert a is not None and b is not None
    assert a.velocity == pytest.approx(b.velocity, rel=1e-5)
    assert a.frequency_hz == pytest.approx(b.frequency_hz, rel=1e-5)
    assert a.mode == b.mode == 2
    # the tracked V-g tables: p-k evaluates Q at the real frequency, so its roots are
    # the true (Laplace) roots only as g -> 0; where both are lightly damped they agree
    # (relative damping difference O(g): measured 2-5 % at g = -0.04..-0.18, V <= 1)
    low = pr.velocities <= 1.0
    np.testing.assert_allclose(ss.frequency_hz[:, low], pk.frequency_hz[:, low], rtol=2e-3)
    np.testing.assert_allclose(ss.damping[:, low], pk.damping[:, low], rtol=0.08)


def test_divergence_closed_form():
    # U_D / (b omega_theta) = sqrt(mu r^2 / (1 + 2a)) = sqrt(8) (Hodges & Pierce eq. 5.x)
    pr = _jones_problem()
    rfa = fit_roger(pr.gaf, lags=JONES_ROOTS)
    vd, _ = divergence_speeds(rfa, pr.model, pr.density)
    assert vd[0] == pytest.approx(np.sqrt(20 * 0.24 / 0.6), rel=1e-12)
    sol = solve_state_space(pr, rfa=rfa)
    assert [p.velocity for p in sol.divergence_points] == pytest.approx([np.sqrt(8.0)])


def test_no_flutter_below_vmax_and_unstable_at_vmin():
    pr = _jones_problem(np.linspace(0.5, 2.0, 16))
    rfa = fit_roger(pr.gaf, lags=JONES_ROOTS)
    sol = solve_state_space(pr, rfa=rfa)
    assert sol.critical is None and "no flutter below" in sol.summary()
    sol2 = solve_state_space(pr, rfa=rfa, v_min=2.3, v_max=2.6)
    assert sol2.critical is None
    assert any("unstable already at v_min" in w for w in sol2.warnings)


def test_fit_error_and_method_reported():
    pr = _jones_problem()
    sol = solve_state_space(pr, rfa="roger", n_lags=2)
    assert sol.method == "ss-roger" and sol.fit_error is not None and sol.fit_error < 0.05
    sol = solve_state_space(pr, rfa="minimum-state", n_lags=2)
    assert sol.method == "ss-minimum-state" and sol.fit_error is not None
    assert sol.critical is not None and sol.critical.mechanism == "plunge + pitch"
    assert sol.critical.reduced_velocity == pytest.approx(sol.critical.velocity)


# ----------------------------------------------------------------- validation cases vs p-k

CASE_PK: dict[str, float] = {}


def _pk_speed(problem: FlutterProblem) -> float:
    if problem.name not in CASE_PK:
        sol = solve_pk(problem, extrapolate=True)
        assert sol.critical is not None
        CASE_PK[problem.name] = sol.critical.velocity
    return CASE_PK[problem.name]


@pytest.fixture(scope="module")
def cases():
    from flutterrisk.problems.cases import load_case

    return {name: load_case(name) for name in ("typical-section", "goland", "bah-qhh")}


VALIDATION = ([("typical-section", kind, n) for kind in ("minimum-state", "roger")
               for n in (2, 4, 6)]
              + [("goland", "roger", n) for n in (2, 4, 6)]
              + [("goland", "minimum-state", n) for n in (3, 4, 6)])


@pytest.mark.parametrize("case, kind, n_lags", VALIDATION)
def test_state_space_matches_pk_on_validation_cases(cases, case, kind, n_lags):
    # issue #2: "State-space (Roger and minimum-state, 2-6 lags) against p-k: within 2 %".
    # Measured (this suite's fits): typical section -0.5 %..+0.1 %; Goland Roger
    # -0.4 %..+0.01 %, Goland minimum state -1.4 %..-1.1 % for 3-6 states. Not met and
    # so not asserted: Goland minimum state with 2 states (-2.5 %) and both fits on the
    # BAH Q_hh table (see the slow test below).
    pr = cases[case]
    sol = solve_state_space(pr, rfa=kind, n_lags=n_lags, tol=1e-4)
    assert sol.critical is not None
    vpk = _pk_speed(pr)
    assert sol.critical.velocity == pytest.approx(vpk, rel=0.02)
    assert sol.critical.mode == solve_pk(pr, extrapolate=True).critical.mode


#: BAH Q_hh: the fit covers the reduced frequencies of the first 4 modes (2 rigid-body, the
#: 2.45 Hz and 3.75 Hz elastic modes of p-k's mode-4 flutter at 394 m/s, 3.18 Hz, k = 0.10)
#: at speeds >= 300 m/s, x 1.2: k_fit_max = 0.189, i.e. the table's k = 0.001, 0.05, 0.1, 0.2.
BAH_V_MIN = 300.0


def _bah_k_fit(pr: FlutterProblem) -> float:
    return fit_range(pr.model, pr.semichord, BAH_V_MIN, modes=4)


@pytest.mark.parametrize("kind", ["roger", "minimum-state"])
@pytest.mark.parametrize("n_lags", [2, 3, 4, 5, 6])
def test_state_space_matches_pk_on_bah_qhh(cases, kind, n_lags):
    # issue #2 target on the BAH Q_hh replay. p-k reference: our p-k (solve_pk with
    # extrapolate=True), itself checked against bah_plane_qhh.f06 in tests/flutter/test_pk.py.
    # Measured: Roger 2-6 lags -0.04 %..+0.01 %, minimum state 2-6 states -0.33 %..-0.28 %,
    # fit errors 0.000-0.14 % RMS over k <= 0.2 (whole-table fits: 3-16 % and 3-31 % off).
    pr = cases["bah-qhh"]
    kc = _bah_k_fit(pr)
    sol = solve_state_space(pr, rfa=kind, n_lags=n_lags, tol=1e-4, v_min=BAH_V_MIN,
                            k_fit_max=kc)
    assert sol.critical is not None
    vpk = _pk_speed(pr)
    assert sol.critical.velocity == pytest.approx(vpk, rel=0.02)
    assert sol.critical.mode == solve_pk(pr, extrapolate=True).critical.mode == 4
    assert sol.critical.frequency_hz == pytest.approx(3.18, abs=0.02)  # f06 crossing
    assert sol.fit_error is not None and sol.fit_error < 2e-3
    assert not any("RFA fit error" in w for w in sol.warnings)


@pytest.mark.parametrize("kind", ["roger", "minimum-state"])
@pytest.mark.parametrize("n_lags", [2, 3, 4, 5, 6])
def test_goland_fit_over_the_needed_range_matches_pk(cases, kind, n_lags):
    # Goland's table reaches k = 41.7; fitting only what bending and torsion (7.66 Hz,
    # 15.2 Hz) need at >= 100 m/s (x 1.2: k_fit_max = 1.05) brings the minimum-state fit
    # with 2 states, -2.5 % on the whole table, within 2 %. Measured: Roger -0.29 %..
    # -0.01 %, minimum state -1.06 %..+0.06 % (fit RMS errors 0.01-0.6 % and 1.9-6.2 %).
    pr = cases["goland"]
    kc = fit_range(pr.model, pr.semichord, 100.0, modes=2)
    sol = solve_state_space(pr, rfa=kind, n_lags=n_lags, tol=1e-4, v_min=100.0,
                            k_fit_max=kc)
    assert sol.critical is not None
    assert sol.critical.velocity == pytest.approx(_pk_speed(pr), rel=0.02)
    assert sol.critical.mode == solve_pk(pr, extrapolate=True).critical.mode


def test_bah_fit_range_and_roots_below_the_table(cases):
    pr = cases["bah-qhh"]
    fit = fit_rfa(pr.gaf, "roger", 3, k_fit_max=_bah_k_fit(pr))
    np.testing.assert_array_equal(fit.reduced_frequencies, [0.001, 0.05, 0.1, 0.2])
    assert fit.error_per_k.shape == (4,)
    # a fit over k <= 0.5 whose rigid-body roots go unstable at k ~ 4e-4 (below the first
    # unsteady table point k = 0.05): measured at 82 m/s before such roots were excluded;
    # the flutter point is now p-k's (394.19 m/s vs 394.11), in the solver and the kernel
    fit5 = fit_rfa(pr.gaf, "roger", 3, k_fit_max=0.5)
    assert fit5.reduced_frequencies[-1] == 0.5
    sol = solve_state_space(pr, rfa=fit5, tol=1e-4)
    assert sol.critical is not None and sol.critical.mode == 4
    assert sol.critical.velocity == pytest.approx(_pk_speed(pr), rel=0.01)
    sp, fr, _, st = batch_flutter_speeds(fit5, pr.model.mass, pr.model.stiffness,
                                         pr.model.damping_matrix, pr.density, 30.0, 450.0,
                                         tol=1e-4)
    assert st[0] == 0 and sp[0] == pytest.approx(sol.critical.velocity, rel=2e-4)
    assert fr[0] == pytest.approx(sol.critical.frequency_hz, rel=1e-3)
    ref = _ss_reference.batch_reference(
        pr.model.mass[None], pr.model.stiffness[None], pr.model.damping_matrix[None],
        fit5.a0, fit5.a1, fit5.a2, fit5.d, fit5.e, fit5.r, pr.density, fit5.semichord,
        30.0, 450.0, 1e-4, 40, _k_limit(fit5), _k_low(fit5))
    assert ref[0][0] == pytest.approx(sp[0], rel=1e-9)
    with pytest.raises(InputError, match="k_fit_max"):
        fit_rfa(pr.gaf, "roger", 3, k_fit_max=0.01)
    with pytest.raises(InputError, match="k_fit_max"):
        solve_state_space(pr, k_fit_max=-1.0)
    with pytest.raises(InputError, match="margin"):
        fit_range(pr.model, pr.semichord, 300.0, margin=0.5)
    with pytest.raises(InputError, match="modes"):
        fit_range(pr.model, pr.semichord, 300.0, modes=11)


def test_fit_error_at_a_reduced_frequency_closed_form():
    """Q(s) = A s^2 / (s + beta) is Roger's form with one lag at beta (A1 = A, D = -A beta,
    E = 1): the exact fit is 0 off the table (up to the table's spline: measured 2.6e-8 at
    k = 0.1012 between grid points of this 201-point table, 1e-16 on one), a fit scaled by
    1.01 is 1 % off."""
    beta, a = 0.2, 0.016
    k = np.linspace(0.0, 1.0, 201)
    table = GAFTable(k, (a * (1j * k) ** 2 / (1j * k + beta))[:, None, None], 1.0)
    z = np.zeros((1, 1))

    def roger(scale: float) -> RationalApproximation:
        return RationalApproximation("roger", z, np.array([[scale * a]]), z,
                                     np.array([[-scale * a * beta]]), np.array([[1.0]]),
                                     np.array([beta]), semichord=1.0)

    for kk in (0.1012, 0.2, 0.7071):
        assert fit_error_at(roger(1.0), table, kk) < 1e-7
        assert fit_error_at(roger(1.01), table, kk) == pytest.approx(0.01, abs=1e-7)
    with pytest.raises(InputError, match="k must be finite and >= 0"):
        fit_error_at(roger(1.0), table, -0.1)


def test_auto_fit_keeps_the_sweeps_range_when_it_is_accurate_at_flutter():
    """On the typical section the fit over what the sweep meets is already within 0.1 %
    of the table at the flutter k: auto_fit takes it at once (one range tried)."""
    pr = FlutterProblem(typical_section_model(), typical_section_gaf(), 1.0,
                        np.linspace(0.5, 4.0, 36))
    fit, notes = auto_fit(pr, "roger", 4)
    assert len(notes) == 1 and "flutter at V=" in notes[0]
    sol = solve_state_space(pr, rfa="roger", n_lags=4)
    assert sol.fit_k_max == pytest.approx(float(fit.reduced_frequencies[-1]))
    assert sol.fit_error_at_flutter is not None and sol.fit_error_at_flutter <= 1e-3
    assert sol.critical is not None
    assert sol.critical.velocity == pytest.approx(
        solve_pk(pr, extrapolate=True).critical.velocity, rel=0.005)


@pytest.mark.slow
@pytest.mark.parametrize("case", ["goland", "bah-qhh"])
def test_known_shortfalls_are_reported(cases, case):
    # records the measured state of the whole-table fits that miss the 2 % target (Goland
    # minimum state with 2 states; BAH fitted over its whole table), so a fix shows
    pr = cases[case]
    whole = float(pr.gaf.reduced_frequencies[-1])
    sol = solve_state_space(pr, rfa="minimum-state", n_lags=4 if case == "bah-qhh" else 2,
                            tol=1e-3, k_fit_max=whole)
    assert sol.fit_error is not None and sol.fit_error > 0
    assert sol.fit_k_max == whole
    if case == "bah-qhh":
        # measured fit error 3-7 % on this 15-point table: the solver says so
        assert any("RFA fit error" in w for w in sol.warnings)
        # the default fit range (statespace.auto_fit, issue 20) narrows until the fit is
        # within 0.1 % of the table at the flutter k, and then meets the target
        auto = solve_state_space(pr, rfa="minimum-state", n_lags=4, tol=1e-3)
        assert auto.critical is not None and auto.critical.mode == 4
        assert auto.critical.velocity == pytest.approx(_pk_speed(pr), rel=0.01)
        assert auto.fit_error_at_flutter is not None and auto.fit_error_at_flutter <= 1e-3
        assert auto.fit_k_max is not None and auto.fit_k_max < whole
        assert not any("RFA fit error" in w for w in auto.warnings)


# ----------------------------------------------------------------- batch kernel


def _variants(nb: int, seed: int):
    rng = np.random.default_rng(seed)
    base = typical_section_model()
    ms = np.empty((nb, 2, 2))
    ks = np.empty((nb, 2, 2))
    for i in range(nb):
        f = 1.0 + 0.1 * rng.normal(size=2)
        ks[i] = base.stiffness * np.outer(np.sqrt(f), np.sqrt(f))
        ms[i] = base.mass * (1.0 + 0.03 * rng.normal())
    return ms, ks


@pytest.mark.parametrize("kind", ["minimum-state", "roger"])
def test_batch_kernel_matches_numpy_reference(kind):
    gaf = typical_section_gaf()
    rfa = (fit_minimum_state(gaf, n_lags=3) if kind == "minimum-state"
           else fit_roger(gaf, n_lags=3))
    ms, ks = _variants(12, 3)
    cs = np.zeros_like(ms)
    cs[0] = 0.02 * np.eye(2)
    got = batch_flutter_speeds(rfa, ms, ks, cs, 1.0, 0.5, 3.5, tol=1e-5)
    ref = _ss_reference.batch_reference(ms, ks, cs, rfa.a0, rfa.a1, rfa.a2, rfa.d, rfa.e,
                                        rfa.r, 1.0, 1.0, 0.5, 3.5, 1e-5, 40,
                                        _k_limit(rfa), _k_low(rfa))
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-10)
    np.testing.assert_allclose(got[1], ref[1], rtol=1e-8)
    np.testing.assert_array_equal(got[2], ref[2])
    np.testing.assert_array_equal(got[3], ref[3])
    assert np.all(got[3] == 0)
    par = batch_flutter_speeds(rfa, ms, ks, cs, 1.0, 0.5, 3.5, tol=1e-5, parallel=True)
    np.testing.assert_array_equal(par[0], got[0])


def test_batch_status_codes_and_agreement_with_solver():
    gaf = typical_section_gaf()
    rfa = fit_roger(gaf, n_lags=3)
    model = typical_section_model()
    m, k = model.mass[None], model.stiffness[None]
    sp, fr, br, st = batch_flutter_speeds(rfa, m, k, None, 1.0, 0.5, 3.5, tol=1e-6)
    pr = FlutterProblem(model, gaf, 1.0, np.linspace(0.5, 3.5, 31))
    sol = solve_state_space(pr, rfa=rfa, tol=1e-6)
    assert sol.critical is not None and st[0] == 0
    assert sp[0] == pytest.approx(sol.critical.velocity, rel=1e-9)
    assert fr[0] == pytest.approx(sol.critical.frequency_hz, rel=1e-6)
    assert br[0] == sol.critical.mode == 2
    sp, fr, br, st = batch_flutter_speeds(rfa, m, k, None, 1.0, 0.5, 2.0)
    assert st[0] == 1 and np.isinf(sp[0]) and br[0] == 0 and np.isnan(fr[0])
    sp, fr, br, st = batch_flutter_speeds(rfa, m, k, None, 1.0, 2.5, 3.0)
    assert st[0] == 2 and sp[0] == 2.5


@pytest.mark.parametrize("tol", [1e-2, 1e-3, 1e-4])
def test_batch_refinement_meets_tolerance(tol):
    gaf = typical_section_gaf()
    rfa = fit_roger(gaf, n_lags=3)
    ms, ks = _variants(5, 7)
    exact = batch_flutter_speeds(rfa, ms, ks, None, 1.0, 0.5, 3.5, tol=1e-10)[0]
    got = batch_flutter_speeds(rfa, ms, ks, None, 1.0, 0.5, 3.5, tol=tol)[0]
    assert np.all(np.abs(got / exact - 1) <= tol)


# ----------------------------------------------------------------- bad input


def test_bad_input_messages():
    pr = _jones_problem()
    with pytest.raises(InputError, match="n_lags"):
        solve_state_space(pr, n_lags=0)
    with pytest.raises(InputError, match="v_min must be < v_max"):
        solve_state_space(pr, v_min=2.0, v_max=1.0)
    with pytest.raises(InputError, match="v_min"):
        solve_state_space(pr, v_min=-1.0)
    with pytest.raises(InputError, match="tol"):
        solve_state_space(pr, tol=0.0)
    with pytest.raises(InputError, match="rfa must be"):
        solve_state_space(pr, rfa="pade")  # type: ignore[arg-type]
    rfa = fit_roger(pr.gaf, lags=JONES_ROOTS)
    with pytest.raises(InputError, match="v_min must be < v_max"):
        batch_flutter_speeds(rfa, pr.model.mass, pr.model.stiffness, None, 1.0, 3.0, 3.0)
    with pytest.raises(InputError, match="stiffnesses"):
        batch_flutter_speeds(rfa, pr.model.mass, np.eye(3), None, 1.0, 1.0, 3.0)
    bad = pr.model.mass.copy()
    bad[0, 0] = np.nan
    with pytest.raises(InputError, match="non-finite"):
        batch_flutter_speeds(rfa, bad, pr.model.stiffness, None, 1.0, 1.0, 3.0)
    with pytest.raises(InputError, match="velocity"):
        state_matrix(rfa, pr.model, 1.0, 0.0)
    with pytest.raises(InputError, match="modes"):
        state_matrix(fit_roger(typical_section_gaf().subset([0]), n_lags=1), pr.model, 1.0, 1.0)
