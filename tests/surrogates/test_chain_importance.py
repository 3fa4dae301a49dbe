"""FORM design points and importance sampling on a direct chain
(:mod:`flutterrisk.surrogates.chain_importance`, issue 25 sec. 4).

The chains are analytic evaluators with ``TailEvaluator``'s interface: each mechanism
class's matched speed is a function of the standard-normal features, ``V_f`` their
minimum, and the gradient callable gives the classes' speed gradients (as
:func:`~flutterrisk.virtual_tests.gradients.class_speed_gradients` does on a deck).
References are closed forms (series systems of linear branches in orthogonal
directions: ``P = 1 - prod_k (1 - Phi(-beta_k))``) or scipy's SLSQP design point.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import optimize, special

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active_chain import gradient_subspace, ray_crossing
from flutterrisk.surrogates.chain_importance import (
    bivariate_tail,
    chain_design_point,
    form_importance_sampling,
    form_line_sampling,
)
from surrogates._chains import V_D, Chain, two_branch_chain


def test_ray_crossing_finds_a_linear_root_and_keeps_gradient_subspace_unchanged() -> None:
    # V(s) = 300 - 10 s: the target 250 is at s = 5 (closed form); the secant is exact
    # on a line after its first step
    s, v, n = ray_crossing(lambda s: 300 - 10 * s, target=250.0, s_a=0.0, f_a=50.0,
                           s_b=2.0, s_max=8.0, tol=0.5, max_iter=6)
    assert s == pytest.approx(5.0, abs=1e-12) and v == pytest.approx(250.0) and n == 2
    # beyond s_max: None
    s, v, n = ray_crossing(lambda s: 300 - 1 * s, target=250.0, s_a=0.0, f_a=50.0,
                           s_b=2.0, s_max=8.0, tol=0.5, max_iter=6)
    assert s is None and v > 250.0
    # gradient_subspace (which now calls ray_crossing) on a linear two-class chain
    ch = two_branch_chain(4, 4.5, 5.0, 1.7)

    class Ev(Chain):
        pass

    import flutterrisk.virtual_tests.gradients as grads_mod

    orig = grads_mod.class_speed_gradients
    grads_mod.class_speed_gradients = lambda ev, u=None: ch.gradient(  # type: ignore[assignment]
        np.zeros(4) if u is None else np.asarray(u))
    try:
        w, info = gradient_subspace(ch, margin=1.7, v_dive=V_D, n_dim=4)
    finally:
        grads_mod.class_speed_gradients = orig
    assert [p.s for p in info.points] == pytest.approx([4.5, 5.0], abs=1e-9)
    assert w.shape == (4, 4)


def test_design_point_of_a_curved_class_matches_slsqp() -> None:
    n = 4
    cv = 0.03

    def h(u: np.ndarray) -> float:
        return float(u[0] + 0.2 * u[1] + 0.05 * u[1] ** 2 + 0.03 * u[0] * u[2])

    def dh(u: np.ndarray) -> np.ndarray:
        return np.array([1 + 0.03 * u[2], 0.2 + 0.1 * u[1], 0.03 * u[0], 0.0])

    m = 1.7
    target = m * V_D
    v0 = target / (1 - cv * 4.0)
    ch = Chain(n, {"fin": (v0, cv, h, dh)})
    g0 = ch.gradient(np.zeros(n))
    dp = chain_design_point(ch, "fin", -g0.directions()[:, 0], target=target,
                            gradient=ch.gradient, v_nominal=float(g0.eas[0]), tol=1e-4,
                            turn_tol=1e-8, max_iter=30)
    # reference: min |u|^2 subject to V(u) = target, by SLSQP from the linear guess
    ref = optimize.minimize(lambda u: u @ u, np.array([4.0, 0.8, 0, 0]), jac=lambda u: 2 * u,
                            constraints=[{"type": "eq", "fun": lambda u: h(u) - 4.0,
                                          "jac": dh}], method="SLSQP",
                            options={"ftol": 1e-14, "maxiter": 200})
    assert ref.success
    assert dp.converged, dp.reason
    assert dp.beta == pytest.approx(float(np.linalg.norm(ref.x)), rel=1e-4)
    assert dp.u is not None and np.allclose(dp.u, ref.x, atol=1e-3)
    assert dp.n_iterations >= 2  # the direction turned
    # a warm start (region_search's start_directions, the job's next margin) from the
    # converged direction at a nearby target converges in fewer gradients
    from flutterrisk.surrogates.chain_importance import region_search

    cold = region_search(ch, target=target * 1.005, gradient=ch.gradient, n_restarts=0)
    warm = region_search(ch, target=target * 1.005, gradient=ch.gradient, n_restarts=0,
                         start_directions={"fin": dp.u / dp.beta})
    dc, dw = cold.design_points[0], warm.design_points[0]
    assert dw.converged and dw.beta == pytest.approx(dc.beta, rel=1e-3)
    assert dw.n_iterations < dc.n_iterations, (dw.n_iterations, dc.n_iterations)


@pytest.mark.parametrize(("beta1", "beta2"), [(4.8, 5.0), (5.2, 5.3)])
def test_two_regions_found_and_the_pof_matches_the_series_formula(beta1: float,
                                                                  beta2: float) -> None:
    ch = two_branch_chain(20, beta1, beta2, 1.7)
    # (importance sampling at two design points near beta 5 reaches c.o.v. 0.1 only after
    # ~500-600 samples: 2.4 per sample, sqrt(exp(beta^2) Phi(-2 beta) / Phi(-beta)^2 - 1))
    r = form_importance_sampling(ch, margin=1.7, budget=900, target_cov=0.1, seed=0,
                                 gradient=ch.gradient, residual=False, n_restarts=2,
                                 restart_space="full")
    p1, p2 = special.ndtr(-beta1), special.ndtr(-beta2)
    exact = p1 + p2 - p1 * p2  # 1.26e-6 / 1.58e-7
    assert r.n_solves == ch.calls <= 900
    assert [d.beta for d in r.design_points] == pytest.approx([beta1, beta2], abs=1e-6)
    assert all(d.converged for d in r.design_points)
    assert r.converged and r.trusted and r.resolved and r.cov <= 0.1
    # within 3 of its reported c.o.v.
    assert abs(r.pof / exact - 1.0) <= 3.0 * r.cov, (r.pof, exact, r.cov)
    # each region carries about its share of the series POF (to 3 c.o.v. of the total)
    assert r.region_share[0] == pytest.approx(p1 / (p1 + p2), abs=3 * r.cov)
    assert r.form_pof == pytest.approx(p1 + p2, rel=1e-6)


def test_a_class_above_the_target_within_s_max_is_left_out_and_said() -> None:
    ch = two_branch_chain(6, 4.6, 9.0, 1.7)  # rudder at beta 9 > s_max 8
    r = form_importance_sampling(ch, margin=1.7, budget=900, seed=1,
                                 gradient=ch.gradient, residual=False)
    rud = r.design_points[1]
    assert rud.u is None and rud.beta is None and "stays above" in rud.reason
    assert len(r.mixture_weights) == 1
    exact = float(special.ndtr(-4.6))  # the rudder's Phi(-9) = 1e-19 is negligible
    assert abs(r.pof / exact - 1.0) <= 3.0 * r.cov


def one_class_two_branches() -> Chain:
    """The fin fails at beta 5 along z0 and (a second branch of the same class) at beta
    4.2 along -z2: the ray iteration from the nominal gradient (z0) finds only the
    first."""
    n, cv = 6, 0.03
    v0 = 1.7 * V_D / (1 - cv * 5.0)

    def h(u: np.ndarray) -> float:
        return float(max(u[0], -u[2] * 5.0 / 4.2))

    def dh(u: np.ndarray) -> np.ndarray:
        d = np.zeros(n)
        if u[0] >= -u[2] * 5.0 / 4.2:
            d[0] = 1.0
        else:
            d[2] = -5.0 / 4.2
        return d

    return Chain(n, {"fin": (v0, cv, h, dh)})


#: exact POF of one_class_two_branches: two orthogonal half-spaces, 1.36e-5
EXACT_TWO_BRANCHES = float(1 - (1 - special.ndtr(-5.0)) * (1 - special.ndtr(-4.2)))


def test_without_a_region_search_a_missed_region_is_not_trusted() -> None:
    ch = one_class_two_branches()
    r = form_importance_sampling(ch, margin=1.7, budget=900, seed=0, n_restarts=0,
                                 gradient=ch.gradient, residual=False)
    # the estimate misses most of the POF (the 4.2 branch), at a c.o.v. that looks fine
    assert r.pof < 0.3 * EXACT_TWO_BRANCHES and r.cov < 0.15
    # ... and is not trusted, saying why
    assert not r.trusted and not r.resolved
    assert any("no region search" in f for f in r.flags)


@pytest.mark.parametrize("estimator", ["importance", "lines"])
def test_restarts_find_the_second_branch_of_one_class(estimator: str) -> None:
    ch = one_class_two_branches()
    kw = {"margin": 1.7, "seed": 0, "n_restarts": 4, "restart_space": "full",
          "gradient": ch.gradient, "residual": False}
    r = (form_importance_sampling(ch, budget=900, **kw) if estimator == "importance"
         else form_line_sampling(ch, budget=500, **kw))  # type: ignore[arg-type]
    betas = sorted(d.beta for d in r.design_points if d.beta is not None)
    assert betas == pytest.approx([4.2, 5.0], abs=1e-3)
    assert any(r.restarts_new_regions)
    assert r.trusted and r.converged, r.flags
    assert abs(r.pof / EXACT_TWO_BRANCHES - 1.0) <= max(3.0 * r.cov, 1e-6), (r.pof, r.cov)


def test_line_sampling_is_exact_on_orthogonal_half_spaces() -> None:
    ch = two_branch_chain(20, 5.2, 5.4, 1.7)
    r = form_line_sampling(ch, margin=1.7, budget=500, seed=0, gradient=ch.gradient,
                           residual=False, n_restarts=1, restart_space="full")
    p1, p2 = special.ndtr(-5.2), special.ndtr(-5.4)
    # every line crosses at its region's beta (to the 0.5 m/s speed tolerance: exact
    # for a linear speed after one secant step), so the lines' variance is 0
    assert r.pof == pytest.approx(p1 + p2 - p1 * p2, rel=1e-6)
    assert r.intersections == pytest.approx(p1 * p2, rel=1e-6)
    assert r.cov < 1e-6 and r.converged and r.trusted
    assert r.n_solves == ch.calls <= 150


def test_line_sampling_on_a_parabola_matches_quadrature() -> None:
    n, cv, beta, kappa = 8, 0.03, 5.0, 0.1
    v0 = 1.7 * V_D / (1 - cv * beta)

    def h(u: np.ndarray) -> float:  # fails where u0 - kappa u1^2 >= beta
        return float(u[0] - kappa * u[1] ** 2)

    def dh(u: np.ndarray) -> np.ndarray:
        d = np.zeros(n)
        d[0], d[1] = 1.0, -2 * kappa * u[1]
        return d

    ch = Chain(n, {"fin": (v0, cv, h, dh)})
    r = form_line_sampling(ch, margin=1.7, budget=500, target_cov=0.05, seed=2,
                           gradient=ch.gradient, residual=False, n_restarts=1,
                           restart_space="full")
    from scipy import integrate

    exact = integrate.quad(lambda x: math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)
                           * special.ndtr(-(beta + kappa * x * x)), -12, 12,
                           epsabs=0, epsrel=1e-10)[0]  # 1.98e-7
    assert r.converged and r.cov <= 0.05 and r.n_solves <= 500
    assert abs(r.pof / exact - 1.0) <= 3.0 * r.cov, (r.pof, exact, r.cov)


def test_bivariate_tail_against_closed_forms_and_scipy() -> None:
    from scipy import stats

    # rho = 0: the product of the two tails
    assert bivariate_tail(5.0, 5.5, 0.0) == pytest.approx(
        float(special.ndtr(-5.0) * special.ndtr(-5.5)), rel=1e-8)
    # rho = 1: the larger threshold's tail
    assert bivariate_tail(4.0, 4.5, 1.0) == pytest.approx(float(special.ndtr(-4.5)))
    # moderate values: scipy's multivariate normal (Genz, abseps 1e-10)
    ref = float(stats.multivariate_normal.cdf([-1.0, -1.5], mean=[0, 0],
                                              cov=[[1, 0.6], [0.6, 1]], abseps=1e-10,
                                              releps=1e-10))
    assert bivariate_tail(1.0, 1.5, 0.6) == pytest.approx(ref, rel=1e-6)


def test_resumes_from_its_run_store(tmp_path) -> None:  # type: ignore[no-untyped-def]
    ch = two_branch_chain(5, 4.0, 4.4, 1.7)
    a = form_importance_sampling(ch, margin=1.7, budget=300, seed=3, runs=tmp_path / "is",
                                 gradient=ch.gradient, residual=False)
    ch2 = two_branch_chain(5, 4.0, 4.4, 1.7)
    b = form_importance_sampling(ch2, margin=1.7, budget=300, seed=3, runs=tmp_path / "is",
                                 gradient=ch2.gradient, residual=False)
    assert b.pof == a.pof and b.n_samples == a.n_samples
    assert b.n_replayed == a.n_samples
    # the second run solved only the design points
    assert ch2.calls == a.n_design_solves


@pytest.mark.parametrize(("kw", "msg"), [({"margin": -1.0}, "margin"),
                                          ({"margin": 1.7, "budget": 0}, "budget"),
                                          ({"margin": 1.7, "target_cov": 1.5}, "target_cov"),
                                          ({"margin": 1.7, "budget": 20}, "min_samples")])
def test_bad_arguments_are_named(kw: dict, msg: str) -> None:  # type: ignore[type-arg]
    ch = two_branch_chain(3, 4.0, 4.5, 1.7)
    with pytest.raises(InputError, match=msg):
        form_importance_sampling(ch, gradient=ch.gradient, residual=False, **kw)


def test_no_class_reaching_the_target_is_an_error() -> None:
    ch = two_branch_chain(3, 9.5, 9.9, 1.7)
    with pytest.raises(InputError, match="nothing to sample around"):
        form_importance_sampling(ch, margin=1.7, gradient=ch.gradient, residual=False)
    assert math.isfinite(ch.calls)


def test_line_crossing_search() -> None:
    """The per-line crossing of form_line_sampling on 1-D speeds with known roots."""
    from flutterrisk.surrogates.chain_importance import _line_crossing

    target, beta = 300.0, 5.0

    def lin(t: float) -> float:  # crossing at t = 5.3, slope -8 m/s per SD
        return target - 8.0 * (t - 5.3)

    t, n, kind, dvdt = _line_crossing(lin, target=target, beta=beta, slope=-8.0, tol=1e-6)
    assert (t, n, kind) == (pytest.approx(5.3, abs=1e-9), 2, "")
    assert dvdt[0] == pytest.approx(-8.0) and math.isnan(dvdt[1])  # two points: a line

    seen: list[float] = []

    def curved(t: float) -> float:  # V = 300 at t = 5.3 exactly; dV/dt -8 there
        seen.append(t)
        return target - 8.0 * (t - 5.3) + 3.0 * (t - 5.3) ** 2

    # a speed within tol = 0.5 m/s of the target is up to 0.06 off in t (0.3 relative in
    # Phi(-t) at t ~ 5); the secant root through the last two points is closer than the
    # last point (here 0.007 against 0.05, with a strong curvature of 3 m/s per SD^2)
    t, n, kind, dvdt = _line_crossing(curved, target=target, beta=beta, slope=-4.0, tol=0.5)
    assert kind == "" and abs(t - 5.3) < 0.2 * abs(seen[-1] - 5.3), (t, seen)
    assert abs(t - 5.3) < 0.2 * 0.5 / 8.0
    # three points: the parabola itself, dV/dt = -8 + 6 (t - 5.3) and d2V/dt2 / 2 = 3
    assert dvdt[0] == pytest.approx(-8.0 + 6.0 * (t - 5.3), rel=1e-6)
    assert dvdt[1] == pytest.approx(3.0, rel=1e-6)

    def above_range_first(t: float) -> float:  # no crossing of the class below t = 5.2
        return math.inf if t < 5.2 else lin(t)

    t, n, kind, _ = _line_crossing(above_range_first, target=target, beta=beta, slope=-8.0,
                                tol=1e-6)
    assert kind == "" and t == pytest.approx(5.3, abs=1e-6)

    def never(t: float) -> float:  # stays 50 m/s above the target
        return target + 50.0

    t, _, kind, dvdt = _line_crossing(never, target=target, beta=beta, slope=-8.0, tol=1e-6)
    assert kind == "not_crossing" and t == beta + 4.0 and all(map(math.isnan, dvdt))

    def always(t: float) -> float:
        return target - 50.0

    t, _, kind, _ = _line_crossing(always, target=target, beta=beta, slope=-8.0, tol=1e-6)
    assert kind == "failing_throughout" and t == beta - 4.0

    def wiggly(t: float) -> float:  # secant steps that leave the bracket: bisection
        return target - 8.0 * (t - 5.3) - 30.0 * math.sin(3.0 * (t - 5.3))

    t, n, kind, _ = _line_crossing(wiggly, target=target, beta=beta, slope=-8.0, tol=1e-3,
                                max_iter=30)
    assert kind == "" and abs(wiggly(t) - target) <= 1e-3


def test_a_restart_that_reaches_a_known_region_stops_there() -> None:
    """A restart whose ray crosses within ``new_region_tol`` of a found design point of
    its class stops without iterating further (one gradient where the full iteration
    took more), and counts as nothing new."""
    from flutterrisk.surrogates.chain_importance import chain_design_point, region_search

    ch = two_branch_chain(4, 4.5, 5.0, 1.7)
    target = 1.7 * V_D
    rs = region_search(ch, target=target, gradient=ch.gradient, n_restarts=6,
                       space="full", seed=3)
    assert [d.beta for d in rs.design_points] == pytest.approx([4.5, 5.0], abs=1e-6)
    assert rs.new_regions == [False] * 6 and not rs.flags()
    # the same restart direction without the known points iterates to the design point
    a = np.array([1.0, 0.3, 0.4, -0.2])
    full = chain_design_point(ch, None, a, target=target, gradient=ch.gradient,
                              v_nominal=float(ch.gradient(np.zeros(4)).eas.min()))
    cut = chain_design_point(ch, None, a, target=target, gradient=ch.gradient,
                             v_nominal=float(ch.gradient(np.zeros(4)).eas.min()),
                             known=rs.design_points, known_tol=1.0)
    assert full.converged and full.beta == pytest.approx(4.5, abs=1e-6)
    assert not cut.converged and "joins the known design point of fin" in cut.reason
    assert cut.n_solves == full.n_solves - 1  # the last gradient is not taken


def test_deflated_restarts_find_more_of_three_orthogonal_branches() -> None:
    """``region_search(deflate=True)``: restarts drawn away from the found regions' directions
    find more of three orthogonal linear branches in 6-D (one class, ``g`` their minimum;
    beta 4.5 / 4.6 / 4.8, bench_active.py's "3-branch 6-D"): 16 of 24 over seeds 0-7 with
    6 restarts against 12 without (2026-12-25). Neither finds all: the search is a help,
    and its trust rule (the last restart found nothing new) can pass with a region
    missing."""
    from types import SimpleNamespace

    from flutterrisk.surrogates.chain_importance import region_search
    from flutterrisk.virtual_tests.store import RunResult

    q = np.linalg.qr(np.random.default_rng(5).standard_normal((6, 3)))[0]
    betas = np.array([4.5, 4.6, 4.8])

    class Branches:
        v_dive = 100.0
        feature_names = tuple(f"u{i}" for i in range(6))

        def _g(self, u: np.ndarray) -> tuple[float, int]:
            gs = betas - q.T @ np.asarray(u, dtype=float)
            return float(gs.min()), int(np.argmin(gs))

        def evaluate_features(self, u: np.ndarray, rng=None) -> RunResult:  # type: ignore[no-untyped-def]
            v = 100.0 * (1.0 + self._g(u)[0] / 10.0)
            return RunResult(-1, np.asarray(u), "ok", v, 1.0, "g", "g",
                             class_flutter_speed={"g": v})

        def gradient(self, u: np.ndarray) -> SimpleNamespace:
            g, k = self._g(u)
            d = -q[:, k]  # V rises against the branch's normal
            return SimpleNamespace(classes=("g",), eas=np.array([100.0 * (1.0 + g / 10.0)]),
                                   directions=lambda d=d: d[:, None])

    ev = Branches()
    found = {flag: [len(region_search(ev, target=100.0, gradient=ev.gradient, n_restarts=6,
                                      space="full", seed=s, deflate=flag).found)
                    for s in range(8)] for flag in (False, True)}
    assert sum(found[True]) > sum(found[False]), found
    assert max(found[True]) == 3  # all three, on some seeds
