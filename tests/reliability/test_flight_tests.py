"""Flight-test Monte Carlo (METHOD.md sec. 5): vectorised vs reference, statistics, schema."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED
from flutterrisk.reliability.flight_tests import (
    DESIGN_CASES,
    DesignCase,
    design_cases,
    flight_test_replicates,
    flight_test_table,
    plot_population_cdfs,
    simulate_flight_tests,
    simulate_flight_tests_reference,
    write_flight_test_table,
)
from flutterrisk.reliability.pof import pof_aircraft


@pytest.mark.parametrize("name", sorted(DESIGN_CASES))
def test_vectorised_equals_python_reference(name: str) -> None:
    a = simulate_flight_tests(name, 30, 17, rng=123)
    b = simulate_flight_tests_reference(name, 30, 17, rng=123)
    np.testing.assert_allclose(a.prior, b.prior, rtol=1e-14)
    np.testing.assert_allclose(a.posterior, b.posterior, rtol=1e-13)
    np.testing.assert_array_equal(a.n_tests, b.n_tests)
    np.testing.assert_array_equal(a.n_redesigns, b.n_redesigns)
    np.testing.assert_array_equal(a.first_aircraft, b.first_aircraft)
    np.testing.assert_allclose(a.first_measurement, b.first_measurement, rtol=1e-14)


@pytest.mark.parametrize("name", sorted(DESIGN_CASES))
def test_redesign_loop_invariants(name: str) -> None:
    pop = simulate_flight_tests(name, 200, 20, rng=7)
    assert np.all(pop.final_measurement >= 1.0)  # every fleet certified by a passing test
    np.testing.assert_array_equal(pop.n_tests, pop.n_redesigns + 1)
    ratio = pop.posterior / pop.prior  # one redesign factor per fleet
    np.testing.assert_allclose(ratio, ratio[:, :1] * np.ones_like(ratio), rtol=1e-12)
    untouched = pop.n_redesigns == 0
    np.testing.assert_allclose(ratio[untouched], 1.0, rtol=0, atol=0)
    assert np.all(ratio[~untouched] > 1.0)  # a redesign only ever stiffens (X_m < 1)
    # first-test pass <=> no redesign
    np.testing.assert_array_equal(pop.first_measurement >= 1.0, untouched)


@pytest.mark.parametrize("name", sorted(DESIGN_CASES))
def test_prior_moments(name: str) -> None:
    c = DESIGN_CASES[name]
    n, m = 4000, 5
    pop = simulate_flight_tests(name, n, m, rng=3)
    # Y ~ N(y_mean, y_std): mean within 4 standard errors
    assert abs(pop.y.mean() - c.y_mean) < 4 * c.y_std / math.sqrt(n)
    # Var X = Var Y + cov^2 E[Y^2]; the fleet means carry the systemic part, so the
    # standard error of the population mean is ~ sqrt(Var Y + cov^2 E[Y^2]/m)/sqrt(n)
    var_x = c.y_std**2 + c.cov_x**2 * (c.y_mean**2 + c.y_std**2)
    se = math.sqrt((c.y_std**2 + c.cov_x**2 * (c.y_mean**2 + c.y_std**2) / m) / n)
    assert abs(pop.prior.mean() - c.y_mean) < 4 * se
    assert pop.prior.var() == pytest.approx(var_x, rel=0.08)


def _prior_pof_quadrature(c: DesignCase, airspeed) -> float:
    # E_Y E_{Z}[P_F(Y (1 + cov Z))], Y ~ N(y_mean, y_std), Z ~ N(0, 1): 2-D trapezoid,
    # +-9 sd with 0.02-sd spacing (the [E10] step has width beta/m ~ 0.15 sd of X | Y).
    t = np.linspace(-9, 9, 901)
    w = np.exp(-0.5 * t**2) / math.sqrt(2 * math.pi)
    w = w * (t[1] - t[0])
    y = c.y_mean + c.y_std * t
    x = y[:, None] * (1 + c.cov_x * t[None, :])
    return float(np.sum(w[:, None] * w[None, :] * pof_aircraft(x, airspeed, c.margin)))


@pytest.mark.parametrize("name", sorted(DESIGN_CASES))
@pytest.mark.parametrize("airspeed", [FLAPS_RETRACTED, FLAPS_EXTENDED], ids=["E7", "E8"])
def test_analysis_only_pof_matches_quadrature(name: str, airspeed) -> None:
    c = DESIGN_CASES[name]
    pop = simulate_flight_tests(name, 3000, 20, rng=11)
    fleet_pof = np.mean(pof_aircraft(pop.prior, airspeed, c.margin), axis=1)
    se = fleet_pof.std(ddof=1) / math.sqrt(fleet_pof.size)  # fleets are independent
    ref = _prior_pof_quadrature(c, airspeed)
    assert abs(fleet_pof.mean() - ref) < 4.5 * se


def test_table_schema_and_flight_tests_help(tmp_path) -> None:
    table, pops = flight_test_table(40, 30, seed=5)
    assert list(table) == [
        "metal_unconservative", "metal_conservative", "composite_unconservative",
        "composite_a_basis", "composite_margin_1_25",
    ]
    keys = {"mean", "cov", "pof_flaps_retracted", "pof_flaps_extended", "resolution"}
    for name, row in table.items():
        assert set(row.to_dict()) == {"analysis_only", "flight_tested"}
        for part in (row.analysis_only, row.flight_tested):
            assert set(part.to_dict()) == keys
            assert 0 < part.cov < 1 and 0 <= part.pof_flaps_retracted <= 1
            # every Monte Carlo POF says whether its sample resolved it
            assert set(part.resolution) == {"pof_flaps_retracted", "pof_flaps_extended"}
            assert all(isinstance(r.resolved, bool) for r in part.resolution.values())
        # flight testing removes the weak fleets: POF drops, mean rises
        assert row.flight_tested.pof_flaps_retracted < row.analysis_only.pof_flaps_retracted
        assert row.flight_tested.mean > row.analysis_only.mean
        assert pops[name].prior.shape == (40, 30)
    again, _ = flight_test_table(40, 30, seed=5)
    assert again == table  # reproducible from the seed
    out = tmp_path / "t2.json"
    written = write_flight_test_table(out, 10, 10, seed=1)
    assert json.loads(out.read_text()) == written.to_dict()
    for name in DESIGN_CASES:
        png = tmp_path / f"t2_{name}.png"
        assert png.stat().st_size > 5000


def test_plot_png(tmp_path) -> None:
    pop = simulate_flight_tests("composite_a_basis", 50, 50, rng=0)
    p = plot_population_cdfs(pop, tmp_path / "a.png")
    assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: simulate_flight_tests("metal_unconservative", 0, 10), "n_fleets"),
        (lambda: simulate_flight_tests("metal_unconservative", 10, 0), "n_aircraft"),
        (lambda: simulate_flight_tests("metal_unconservative", 10, 2.5), "n_aircraft"),
        (lambda: simulate_flight_tests("steel", 10, 10), "design_case"),
        (lambda: DesignCase("x", 0.9, 0.09, -0.04), "cov_x"),
        (lambda: DesignCase("x", 0.9, -0.09, 0.04), "y_std"),
        (lambda: DesignCase("x", 0.9, 0.09, 0.04, margin=0), "margin"),
        (lambda: simulate_flight_tests("metal_unconservative", 10, 10, measurement_error=-1),
         "measurement_error"),
        (lambda: simulate_flight_tests(DesignCase("wide", 0.5, 2.0, 0.5), 200, 10, rng=0),
         "too wide"),
    ],
)
def test_bad_input(call, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()


# --- issue 12: Monte Carlo error bands, the Y-scatter convention, the test log -------

def test_test_log_replays_the_procedure() -> None:
    pop = simulate_flight_tests("metal_unconservative", 50, 20, rng=3)
    log = pop.test_log
    assert log["fleet"].size == pop.n_tests.sum()
    for j in range(50):
        sel = log["fleet"] == j
        v, d = log["value"][sel], log["design"][sel]
        # designs 0, 1, ... in order; every test but the last failed (X_m < 1)
        np.testing.assert_array_equal(d, np.arange(sel.sum()))
        assert np.all(v[:-1] < 1.0) and v[-1] >= 1.0
        assert v[0] == pop.first_measurement[j] and v[-1] == pop.final_measurement[j]
        # the certified design is the original scaled by the product of 1 / X_m
        np.testing.assert_allclose(pop.posterior[j], pop.prior[j] / np.prod(v[:-1]),
                                   rtol=1e-12)


def test_replicates_reproducible_and_independent_of_jobs() -> None:
    a = flight_test_replicates(4, 20, 10, seed=7, n_jobs=1)
    b = flight_test_replicates(4, 20, 10, seed=7, n_jobs=2)
    assert a == b
    c = flight_test_replicates(4, 20, 10, seed=8)
    assert a != c
    row = a.cases["metal_unconservative"]
    for stage in ("analysis_only", "flight_tested"):
        for q in ("mean", "cov", "pof_flaps_retracted", "pof_flaps_extended"):
            bd, vals = row.stages[stage].bands[q], row.stages[stage].replicates[q]
            assert len(vals) == 4 and bd.mean == pytest.approx(np.mean(vals))
            assert bd.q05 <= bd.q50 <= bd.q95
    # the replicates are independent draws: distinct values
    assert len(set(row.stages["flight_tested"].replicates["pof_flaps_extended"])) == 4


def test_y_spread_conventions() -> None:
    sd, cov = design_cases("sd"), design_cases("cov")
    assert sd["metal_unconservative"].y_std == 0.09 and sd["composite_a_basis"].y_std == 0.115
    # "9 % COV of the model mean": 0.081 at 0.9, scaled with the mean
    assert cov["metal_unconservative"].y_std == pytest.approx(0.081)
    assert cov["metal_conservative"].y_std == pytest.approx(0.09 * 0.9 * 1.22)
    assert cov["composite_a_basis"].y_std == pytest.approx(0.1035)
    with pytest.raises(InputError, match="y_spread"):
        design_cases("variance")


def test_table_json_carries_bands(tmp_path) -> None:
    out = tmp_path / "t.json"
    write_flight_test_table(out, 10, 10, seed=1, plots=False, replicates=3)
    t = json.loads(out.read_text())
    for name in DESIGN_CASES:
        for stage in ("analysis_only", "flight_tested"):
            for q in ("mean", "cov", "pof_flaps_retracted", "pof_flaps_extended"):
                assert set(t[name][stage]["bands"][q]) == {"mean", "q05", "q50", "q95"}
            assert "pof_flaps_retracted" in t[name][stage]  # the single-seed values stay
        assert set(t[name]["y_spread"]) == {"sd", "cov", "selected"}
    assert t["metal_unconservative"]["y_spread"]["cov"]["y_std"] == pytest.approx(0.081)
    assert not list(tmp_path.glob("*.tmp"))


def test_bayes_counterpart_is_the_conditional_expectation() -> None:
    # Law of total expectation: over fleets, the Monte Carlo POF of a certified fleet
    # averages to the Bayesian posterior predictive POF of that fleet given its test and
    # redesign history (flaps extended [E8]: wide enough that no far-tail fleet dominates).
    # The paired per-fleet differences give an honest standard error.
    from flutterrisk.bayes.compare import fleet_history
    from flutterrisk.bayes.grid import grid_posterior

    c = DESIGN_CASES["metal_unconservative"]
    pop = simulate_flight_tests(c, 150, 100, rng=11)
    mc = pof_aircraft(pop.posterior, FLAPS_EXTENDED, c.margin).mean(axis=1)
    bayes = np.array([grid_posterior(fleet_history(pop, j), 0, c.y_mean, c.y_std, c.cov_x,
                                     c.margin, n_grid=301).pof["flaps_extended"]["mean"]
                      for j in range(150)])
    diff = mc - bayes
    assert abs(diff.mean()) < 4 * diff.std(ddof=1) / math.sqrt(diff.size)


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: flight_test_replicates(0), "replicates"),
        (lambda: flight_test_replicates(2, 0), "n_fleets"),
        (lambda: flight_test_replicates(2, y_spread="x"), "y_spread"),
        (lambda: flight_test_replicates(2, n_jobs=0), "n_jobs"),
    ],
)
def test_replicates_bad_input(call, match: str) -> None:
    with pytest.raises(InputError, match=match):
        call()
