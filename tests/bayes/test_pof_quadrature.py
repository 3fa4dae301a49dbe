"""Issue 22 sections 1 and 2: the fleet POF by quadrature (pluggable X population), the
Monte Carlo's ``resolved`` flag (Pareto k-hat), and the posterior mean POF from draws
Rao-Blackwellised over X and Y, against the exact grid.

Reference values: the demo's fleet in case-file form (issue 22, "the model's answer"
column of its table): Y ~ N(0.9 x 1.96 / 1.15, 0.09), COV_X the demo store's 3.17981 %
(models/tail/demo/runs2.nc, sd / mean of its 300 flutter speeds), m = 1.15, one test
measured 1.47: prior POF 2.070e-12, posterior mean POF 3.439e-27 (flaps retracted). They
are recomputed here by an independent quadrature (scipy.stats densities, trapezoid
rules on plain grids in X and Y, no project code) and the project's functions must
agree with it.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
import xarray as xr
from scipy import special, stats

from flutterrisk.bayes.data import FleetData, FlightTest
from flutterrisk.bayes.fleet_case import run_fleet_case
from flutterrisk.bayes.grid import DistributionX, NormalX, grid_posterior, prior_pof_quadrature
from flutterrisk.bayes.model import fleet_pof_draws
from flutterrisk.bayes.posterior_pof import conditional_y_pof, posterior_pof
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.distributions import Empirical, Normal
from flutterrisk.reliability.flight_tests import DESIGN_CASES, DesignCase, simulate_flight_tests
from flutterrisk.reliability.tails import mean_resolution, pareto_khat

DEMO_COV = 0.03179810237945626  # runs2.nc: std(ddof=1) / mean of the 300 flutter speeds
DEMO = DesignCase("demo", 0.9 * 1.96 / 1.15, 0.09, DEMO_COV, 1.15)
DEMO_TEST = 1.47
#: issue 22's table, "the model's answer" column
DEMO_PRIOR_POF = 2.070e-12
DEMO_POSTERIOR_POF = 3.439e-27
#: the five METHOD.md sec. 5 (Table 2) cases, each with one flight test measured 1.05
#: V_DFS (a certifying test), and the demo's fleet
CASES = [(c, 1.05) for c in DESIGN_CASES.values()] + [(DEMO, DEMO_TEST)]
IDS = [c.name for c, _ in CASES]


def _indep_log_pof_given_y(y: np.ndarray, cov: float, g: Gumbel, m: float) -> np.ndarray:
    """ln E_{X|Y}[P_F(X)] by a plain trapezoid in X over Y (1 -40 COV .. 1 + 12 COV)."""
    out = np.empty(y.size)
    for i, yi in enumerate(y):
        x = np.linspace(yi * (1 - 30 * cov), yi * (1 + 12 * cov), 6001)
        lf = stats.gumbel_r.logsf(m * x, g.mu, g.beta) + stats.norm.logpdf(x, yi, cov * yi)
        top = lf.max()
        out[i] = top + math.log(np.trapezoid(np.exp(lf - top), x))
    return out


def _indep_pof(case: DesignCase, test: float | None, g: Gumbel = FLAPS_RETRACTED) -> float:
    """Prior (test None) or posterior mean POF by independent 2-D trapezoid quadrature."""
    y = np.linspace(case.y_mean - 9 * case.y_std, case.y_mean + 9 * case.y_std, 801)
    y = y[y > 0.05]
    lw = stats.norm.logpdf(y, case.y_mean, case.y_std)
    if test is not None:  # the tested aircraft's X integrated out: N(x; Y, cY) N(v; x, e x)
        x = np.linspace(test * 0.9, test * 1.1, 2001)
        ll = (stats.norm.logpdf(x[None, :], y[:, None], case.cov_x * y[:, None])
              + stats.norm.logpdf(test, x[None, :], 0.01 * x[None, :]))
        lw = lw + special.logsumexp(ll, axis=1) + math.log(x[1] - x[0])  # (step rule)
    lp = _indep_log_pof_given_y(y, case.cov_x, g, case.margin)
    return math.exp(special.logsumexp(lw + lp) - special.logsumexp(lw))


# ----------------------------------------------------------------- 1. quadrature
def test_demo_reference_values_by_independent_quadrature() -> None:
    assert _indep_pof(DEMO, None) == pytest.approx(DEMO_PRIOR_POF, rel=5e-4)
    assert _indep_pof(DEMO, DEMO_TEST) == pytest.approx(DEMO_POSTERIOR_POF, rel=5e-4)


@pytest.mark.parametrize(("case", "test"), CASES, ids=IDS)
def test_quadrature_pof_equals_independent_quadrature(case: DesignCase, test: float) -> None:
    pri = prior_pof_quadrature(case.y_mean, case.y_std, NormalX(case.cov_x),
                               FLAPS_RETRACTED, case.margin)
    assert pri.value == pytest.approx(_indep_pof(case, None), rel=1e-4)
    assert pri.method.startswith("quadrature") and pri.x_population == "normal"
    data = FleetData(1, 1, [FlightTest(0, 0, test)])
    g = grid_posterior(data, 0, case.y_mean, case.y_std, case.cov_x, case.margin)
    p = g.pof["flaps_retracted"]
    assert p["mean"] == pytest.approx(_indep_pof(case, test), rel=1e-4)
    assert p["prior_mean"] == pytest.approx(pri.value, rel=1e-12)
    assert p["log_mean"] == pytest.approx(math.log(p["mean"]), abs=1e-12)


@pytest.mark.parametrize("name", [*DESIGN_CASES, "demo"])
def test_pluggable_population_equals_normal_shortcut(name: str) -> None:
    """A generic X population (Normal(1, COV) as a FlutterSpeedDistribution of X / Y,
    [E9] by adaptive quadrature, Chebyshev-interpolated in Y) gives NormalX's answer;
    so does the same population given by its CDF only (a raw Empirical's step CDF
    would not be smooth: a CDF-only wrapper of the Normal is used)."""
    case = DEMO if name == "demo" else DESIGN_CASES[name]
    ref = prior_pof_quadrature(case.y_mean, case.y_std, NormalX(case.cov_x),
                               FLAPS_RETRACTED, case.margin)
    gen = prior_pof_quadrature(case.y_mean, case.y_std,
                               DistributionX(Normal(1.0, case.cov_x), "normal-generic"),
                               FLAPS_RETRACTED, case.margin)
    assert gen.value == pytest.approx(ref.value, rel=1e-6)
    assert gen.x_population == "normal-generic"


class _CdfOnlyNormal(Normal):
    has_density = False


def test_cdf_only_population_by_parts() -> None:
    """A population known by its CDF of V only (e.g. a surrogate's predictive
    population) is integrated by parts against the airspeed density."""
    y = np.array([0.95, 1.0, 1.1, 1.3])
    for g in (FLAPS_RETRACTED, FLAPS_EXTENDED):
        ref = NormalX(0.06).log_pof(y, g, 1.15)
        got = DistributionX(_CdfOnlyNormal(1.0, 0.06), "cdf").log_pof(y, g, 1.15)
        np.testing.assert_allclose(got, ref, rtol=1e-7)


def test_population_bad_input() -> None:
    with pytest.raises(InputError, match="FlutterSpeedDistribution"):
        DistributionX("normal")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="x_population"):
        grid_posterior(FleetData(1, 1, []), x_population=object())  # type: ignore[arg-type]
    kde = DistributionX(Empirical(np.random.default_rng(0).normal(1, 0.03, 200),
                                  smooth="kde"), "runs_kde", n_nodes=12)
    # a population without quadrature nodes cannot integrate a tested aircraft
    with pytest.raises(InputError, match="quadrature_nodes"):
        grid_posterior(FleetData(1, 1, [FlightTest(0, 0, 1.05)]), x_population=kde)
    untested = grid_posterior(FleetData(1, 1, []), cov_x=0.03, x_population=kde, n_grid=401)
    assert untested.pof["flaps_retracted"]["x_population"] == "runs_kde"
    with pytest.raises(InputError, match="Y must be finite"):
        kde.log_pof(np.array([1.0, -1.0]), FLAPS_RETRACTED, 1.15)


# ------------------------------------------------------- 2. Monte Carlo, resolved
def test_pareto_khat_sees_heavy_tails() -> None:
    rng = np.random.default_rng(1)
    z = rng.standard_normal(400)
    # log-normal contributions: k = 0 asymptotically for any sd, but with S = 400
    # the largest values of a log sd of 3 behave as k ~ 1 (not resolved); of 0.3, tame
    assert pareto_khat(0.3 * z) < 0.5 and mean_resolution(0.3 * z).resolved
    assert pareto_khat(3.0 * z) > 0.7 and not mean_resolution(3.0 * z).resolved
    assert mean_resolution(np.zeros(100)).resolved  # equal contributions: no tail
    assert mean_resolution(np.zeros(10)).pareto_k is None  # too few to judge


def test_demo_monte_carlo_is_flagged_unresolved() -> None:
    """Issue 22's first row: the 100 x 100 Monte Carlo of the demo's fleet misses the
    prior POF by 19 orders of magnitude; its output says it did not resolve it (k-hat
    > 1: the per-fleet contributions have no finite mean in their sample tail)."""
    pop = simulate_flight_tests(DEMO, 100, 100, rng=2026)
    s = pop.summary().analysis_only
    assert s.pof_flaps_retracted < 1e-3 * DEMO_PRIOR_POF  # the estimate is wrong ...
    r = s.resolution["pof_flaps_retracted"]
    assert not r.resolved and r.pareto_k is not None and r.pareto_k > 1.0  # ... and says so


def test_easy_monte_carlo_is_resolved() -> None:
    """A case the Monte Carlo does resolve (metal unconservative, 400 x 50: the fleets
    carrying the POF are common): resolved, and within 3 MCSE of the quadrature."""
    c = DESIGN_CASES["metal_unconservative"]
    s = simulate_flight_tests(c, 400, 50, rng=0).summary().analysis_only
    r = s.resolution["pof_flaps_retracted"]
    assert r.resolved
    exact = prior_pof_quadrature(c.y_mean, c.y_std, NormalX(c.cov_x)).value
    assert abs(s.pof_flaps_retracted - exact) < 3 * r.mcse


# --------------------------------------------- 3. posterior expectation of a POF
def _exact_posterior_draws(case: DesignCase, test: float, n: int, seed: int) -> SimpleNamespace:
    """Independent draws (2 chains) of (Y, X_tested) from the exact posterior of the
    fixed-hyperparameter model with one measured test, by inverse CDF on grids: what a
    perfectly mixing sampler would give, without running PyMC."""
    rng = np.random.default_rng(seed)
    y = np.linspace(case.y_mean - 9 * case.y_std, case.y_mean + 9 * case.y_std, 4001)
    y = y[y > 0.05]
    x = np.linspace(test * 0.92, test * 1.08, 1601)
    ll = (stats.norm.logpdf(x[None, :], y[:, None], case.cov_x * y[:, None])
          + stats.norm.logpdf(test, x[None, :], 0.01 * x[None, :]))
    ly = stats.norm.logpdf(y, case.y_mean, case.y_std) + special.logsumexp(ll, axis=1)
    cy = np.cumsum(np.exp(ly - ly.max()))
    yd = np.interp(rng.uniform(0, cy[-1], n), cy, y)
    xd = np.empty(n)
    for i, yi in enumerate(yd):
        lx = (stats.norm.logpdf(x, yi, case.cov_x * yi)
              + stats.norm.logpdf(test, x, 0.01 * x))
        cx = np.cumsum(np.exp(lx - lx.max()))
        xd[i] = np.interp(rng.uniform(0, cx[-1]), cx, x)
    shape = (2, n // 2)
    post = xr.Dataset(
        {"y": (("chain", "draw", "fleet"), yd.reshape(*shape, 1)),
         "x": (("chain", "draw", "fleet", "aircraft"), xd.reshape(*shape, 1, 1)),
         "pof_flaps_retracted": (("chain", "draw", "fleet"), fleet_pof_draws(
             yd, case.cov_x, FLAPS_RETRACTED, case.margin).reshape(*shape, 1))},
        coords={"fleet": ["tested"], "aircraft": [0]})
    return SimpleNamespace(posterior=post)


@pytest.mark.parametrize(("case", "test"), CASES, ids=IDS)
def test_rao_blackwellised_mean_matches_grid(case: DesignCase, test: float) -> None:
    """The posterior mean POF from draws, Rao-Blackwellised over X and over Y, within
    3 MCSE of the exact grid, with an MCSE at most 10 % of the mean (issue 22 sec. 1)."""
    data = FleetData(1, 1, [FlightTest(0, 0, test)], fleet_names=["tested"])
    idata = _exact_posterior_draws(case, test, 2000, seed=7)
    res = posterior_pof(idata, data, 0, "pof_flaps_retracted", FLAPS_RETRACTED, case.margin,
                        cov_x=case.cov_x, y_mean=case.y_mean, y_std=case.y_std)
    r = res.to_dict()
    # the typed fields are the JSON's (to_dict nests them as the dict result had them)
    assert r["mean"] == res.stats.mean and r["draws"]["mean"] == res.draws.mean
    assert list(r) == ["mean", "mcse", "rel_mcse", "ess", "pareto_k", "k_threshold",
                       "reliable", "median", "ci_low", "ci_high", "method", "draws"]
    exact = grid_posterior(data, 0, case.y_mean, case.y_std, case.cov_x,
                           case.margin).pof["flaps_retracted"]["mean"]
    assert abs(r["mean"] - exact) <= 3 * r["mcse"], (r["mean"], exact, r["mcse"])
    assert r["mcse"] <= 0.10 * r["mean"]
    assert r["reliable"] and r["pareto_k"] is not None and r["pareto_k"] <= 0.7
    assert r["ci_low"] <= r["median"] <= r["ci_high"]


def test_plain_mean_of_demo_draws_is_flagged() -> None:
    """The demo's tested fleet: the plain mean of the draws' POF (X integrated, Y not)
    is carried by a few draws of Y; its k-hat says so, the Rao-Blackwellised one does
    not need the tail."""
    data = FleetData(1, 1, [FlightTest(0, 0, DEMO_TEST)], fleet_names=["tested"])
    idata = _exact_posterior_draws(DEMO, DEMO_TEST, 2000, seed=3)
    r = posterior_pof(idata, data, 0, "pof_flaps_retracted", FLAPS_RETRACTED, 1.15,
                      cov_x=DEMO_COV, y_mean=DEMO.y_mean, y_std=DEMO.y_std)
    assert r.draws.pareto_k is not None
    assert not r.draws.reliable and r.draws.pareto_k > 0.7
    assert r.stats.reliable


def test_conditional_y_pof_bad_input() -> None:
    data = FleetData(1, 1, [FlightTest(0, 0, 1.05)], fleet_names=["tested"])
    c = DESIGN_CASES["metal_unconservative"]
    idata = _exact_posterior_draws(c, 1.05, 40, seed=0)
    with pytest.raises(InputError, match="no 'mu_y'"):
        conditional_y_pof(idata, data, 0, FLAPS_RETRACTED, 1.15)
    with pytest.raises(InputError, match="fleet=3"):
        conditional_y_pof(idata, data, 3, FLAPS_RETRACTED, 1.15, 0.04, 0.9, 0.09)


# -------------------------------------------------------------- with PyMC itself
def _case_cfg(case: DesignCase, test: float, draws: int) -> dict:
    return {"name": case.name, "method": "bayes", "seed": 0,
            "prior": {"y_mean": case.y_mean, "y_std": case.y_std, "cov_x": case.cov_x,
                      "margin": case.margin},
            "tests": [{"aircraft": 0, "measured": test}],
            "bayes": {"draws": draws, "tune": 1000, "chains": 2}}


@pytest.mark.pymc
@pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                            "ignore::RuntimeWarning")
def test_pymc_demo_case_matches_exact_grid() -> None:
    """``flutterrisk fleet`` on the demo's fleet (PyMC NUTS, 2 x 1000 draws): the
    posterior mean POF within 3 MCSE of the exact 3.439e-27, MCSE <= 10 %; every
    posterior POF carries mcse and pareto_k."""
    res = run_fleet_case(_case_cfg(DEMO, DEMO_TEST, 1000)).to_dict()
    for key in ("pof_flaps_retracted", "pof_flaps_extended"):
        p = res["posterior"][key]
        assert {"mcse", "pareto_k", "median", "ci_low", "ci_high", "method"} <= set(p)
        assert abs(p["mean"] - p["exact_grid"]) <= 3 * p["mcse"], p
        assert p["mcse"] <= 0.10 * p["mean"]
    p = res["posterior"]["pof_flaps_retracted"]
    assert p["exact_grid"] == pytest.approx(DEMO_POSTERIOR_POF, rel=1e-3)
    assert res["prior_pof"]["flaps_retracted"] == pytest.approx(DEMO_PRIOR_POF, rel=1e-3)


@pytest.mark.pymc
@pytest.mark.slow
@pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                            "ignore::RuntimeWarning")
@pytest.mark.parametrize(("case", "test"), CASES[:-1], ids=IDS[:-1])
def test_pymc_table2_cases_match_exact_grid(case: DesignCase, test: float) -> None:
    res = run_fleet_case(_case_cfg(case, test, 2000)).to_dict()
    for key in ("pof_flaps_retracted", "pof_flaps_extended"):
        p = res["posterior"][key]
        assert abs(p["mean"] - p["exact_grid"]) <= 3 * p["mcse"], p
        assert p["mcse"] <= 0.10 * p["mean"]
