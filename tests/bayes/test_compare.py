"""One flight test: Bayes posterior POF equals the redesign MC's conditional expectation."""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.bayes.compare import one_test_comparison, plot_one_test_comparison


def test_bayes_matches_monte_carlo_conditional(tmp_path) -> None:
    # For fleets certified by their first test at X_m, the MC procedure's untested
    # aircraft are draws from the exact posterior that the grid computes: the bin means
    # must agree within their Monte Carlo standard error (flaps extended: [E8] is wide,
    # so the fleet POF is not dominated by rare far-tail fleets and the se is honest).
    res = one_test_comparison("metal_unconservative", n_fleets=6000, n_aircraft=10, seed=1,
                              bins=np.array([1.0, 1.03, 1.06, 1.10]), pymc_at=None,
                              n_curve=23)
    checked = 0
    for b in res.bins:
        if b["n_fleets"] >= 100:
            r = b["flaps_extended"]
            assert abs(r["mc_mean"] - r["bayes_mean"]) < 4.5 * r["mc_se"]
            checked += 1
    assert checked >= 2
    # the test moves the POF from the prior far down
    assert res.curve["flaps_retracted"]["mean"][0] < 0.1 * res.prior_pof["flaps_retracted"]
    # POF falls as the measured speed rises
    m = np.asarray(res.curve["flaps_retracted"]["mean"])
    assert np.all(np.diff(m) < 0)
    png = plot_one_test_comparison(res, tmp_path / "c.png")
    assert png.stat().st_size > 5000


def test_population_history_is_the_procedure() -> None:
    # the design history handed to the Bayesian model: every MC test, redesign factors
    # 1 / X_m of the failed tests, the certified design's factor = posterior / prior
    from flutterrisk.bayes.compare import fleet_history, population_history
    from flutterrisk.reliability.flight_tests import simulate_flight_tests

    pop = simulate_flight_tests("composite_unconservative", 30, 15, rng=2)
    data = population_history(pop)
    assert data.n_fleets == 30 and len(data.tests) == pop.n_tests.sum()
    np.testing.assert_allclose(data.final_factors(), pop.posterior[:, 0] / pop.prior[:, 0],
                               rtol=1e-12)
    redesigned = int(np.nonzero(pop.n_redesigns > 0)[0][0])
    h = fleet_history(pop, redesigned)
    assert len(h.redesigns) == pop.n_redesigns[redesigned]
    assert [t.design for t in h.tests] == list(range(pop.n_tests[redesigned]))


@pytest.mark.pymc
def test_five_case_comparison_schema() -> None:
    from flutterrisk.bayes.compare import five_case_comparison

    res = five_case_comparison(8, 10, replicates=2, seed=3, pymc_fleets=0)
    assert len(res.cases) == 5
    for row in res.cases.values():
        for st in ("analysis_only", "flight_tested", "bayes_flight_tested"):
            assert set(row[st]["pof_flaps_extended"]) == {"mean", "q05", "q50", "q95"}
