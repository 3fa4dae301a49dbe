"""Bayesian damage process: records schema and validation, likelihood, recovery, PyMC."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from flutterrisk.bayes.life_model import (
    build_life_model,
    credible_interval,
    life_grid_posterior,
    log_likelihood,
    sample_life_model,
    sufficient_statistics,
)
from flutterrisk.bayes.life_records import (
    TrueDamageProcess,
    synthetic_records,
    validate_records,
)
from flutterrisk.errors import InputError
from flutterrisk.life.model import INSTRUMENTAL_POD, DamageType, PODCurve, default_damage_types

PODS = {"instrumental": INSTRUMENTAL_POD, "detailed_visual": PODCurve(40.0, 0.4, "probit")}
SCHED = {"instrumental": 6000.0, "detailed_visual": 1500.0}
TRUTH = TrueDamageProcess(rate={"hole": 8e-7, "delamination": 3e-6},
                          size_scale={"hole": 12.0, "delamination": 30.0},
                          size_threshold={"hole": 5.0, "delamination": 5.0})
TYPES = default_damage_types()


def ins_table(rows):
    return pd.DataFrame(rows, columns=["aircraft", "time_fh", "programme", "area_m2"])


def fnd_table(rows):
    return pd.DataFrame(rows, columns=["aircraft", "time_fh", "damage_type", "size_mm"])


GOOD_INS = [("A1", 1000.0, "instrumental", 12.0), ("A1", 2000.0, "instrumental", 12.0),
            ("A2", 1500.0, "instrumental", 10.0)]
GOOD_FND = [("A1", 2000.0, "hole", 20.0)]


@pytest.mark.parametrize("ins,fnd,match", [
    (GOOD_INS, [("B9", 2000.0, "hole", 20.0)], "unknown aircraft"),
    (GOOD_INS, [("A1", 2000.0, "hole", -3.0)], "size_mm must be a number > 0"),
    (GOOD_INS, [("A1", 2000.0, "hole", 0.0)], "size_mm must be a number > 0"),
    (GOOD_INS, [("A1", 2000.0, "hole", 2.0)], "below the reporting threshold"),
    (GOOD_INS, [("A1", 1234.0, "hole", 20.0)], "no inspection at time_fh=1234"),
    (GOOD_INS, [("A1", 2000.0, "crack", 20.0)], "unknown damage type"),
    ([("A1", 2000.0, "instrumental", 12.0), ("A1", 1000.0, "instrumental", 12.0)], GOOD_FND,
     "strictly increasing"),
    ([("A1", 1000.0, "instrumental", 12.0), ("A1", 2000.0, "instrumental", 9.0)], GOOD_FND,
     "area_m2 must be constant"),
    ([("A1", -5.0, "instrumental", 12.0)], [], "time_fh must be a number > 0"),
    ([("A1", 1000.0, "instrumental", 0.0)], [], "area_m2 must be a number > 0"),
    ([("A1", 1000.0, "xray", 12.0)], [], "unknown programme"),
])
def test_bad_records(ins, fnd, match) -> None:
    with pytest.raises(InputError, match=match):
        validate_records(ins_table(ins), fnd_table(fnd), programmes=list(PODS),
                         damage_types=["hole", "delamination"], size_threshold=5.0)


def test_missing_column_and_file(tmp_path) -> None:
    with pytest.raises(InputError, match="missing columns"):
        validate_records(ins_table(GOOD_INS).drop(columns="area_m2"), fnd_table(GOOD_FND))
    with pytest.raises(InputError, match="does not exist"):
        validate_records(tmp_path / "nope.csv", fnd_table(GOOD_FND))


def test_csv_round_trip(tmp_path) -> None:
    rec = validate_records(ins_table(GOOD_INS), fnd_table(GOOD_FND))
    a, b = rec.to_csv(tmp_path)
    back = validate_records(a, b)
    pd.testing.assert_frame_equal(back.inspections, rec.inspections)
    assert back.aircraft == ["A1", "A2"]


def test_sufficient_statistics_by_hand() -> None:
    # one aircraft (A = 12 m^2), inspections at 1000 and 2500 FH with POD p(s):
    # H(s) = A [p Delta1 + p (Delta1 q + Delta2)],  Delta = 1000, 1500, q = 1 - p
    rec = validate_records(ins_table([("A1", 1000.0, "instrumental", 12.0),
                                      ("A1", 2500.0, "instrumental", 12.0)]),
                           fnd_table([("A1", 2500.0, "hole", 25.0)]))
    st = sufficient_statistics(rec, PODS, TYPES)[0]
    from flutterrisk.bayes.life_model import _E

    p = INSTRUMENTAL_POD(5.0 + _E)
    np.testing.assert_allclose(st.h, 12.0 * (p * 1000 + p * (1000 * (1 - p) + 1500)),
                               rtol=1e-13)
    assert st.n_found == 1 and st.sum_excess == pytest.approx(20.0)
    # with POD = 1 everywhere the expected count is lam A T (Poisson, sizes irrelevant):
    # log L(lam, theta) = -lam A T + N log lam + sum log f(s_k | theta)
    rec1 = validate_records(ins_table([("A1", 3000.0, "ndi", 12.0)]), fnd_table([]))
    st1 = sufficient_statistics(rec1, {"ndi": PODCurve(1e-6, 0.01)}, TYPES)[0]
    assert float(log_likelihood(st1, 2e-6, 10.0)) == pytest.approx(-2e-6 * 12 * 3000,
                                                                   rel=1e-6)


def test_grid_posterior_recovers_large_fleet() -> None:
    # one big synthetic fleet (100 aircraft x 30,000 FH): the 99 % intervals contain the
    # truth and are narrow
    rec = synthetic_records(TRUTH, PODS, SCHED, n_aircraft=100, hours=30000.0, rng=123)
    for st, t in zip(sufficient_statistics(rec, PODS, TYPES), TYPES, strict=True):
        gp = life_grid_posterior(st, t)
        lo, hi = credible_interval(gp.log_rate, gp.rate_marginal, 0.99)
        assert lo < math.log(TRUTH.rate[t.name]) < hi
        assert hi - lo < 1.5
        lo, hi = credible_interval(gp.log_size_scale, gp.scale_marginal, 0.99)
        assert lo < math.log(TRUTH.size_scale[t.name]) < hi


@pytest.mark.slow
def test_grid_coverage_over_repeated_data_sets() -> None:
    # 40 synthetic fleets x 2 types x 2 parameters = 160 intervals at 90 %: the
    # count covered is Binomial(160, 0.9) if calibrated (sd 3.8); require >= 130 (-3.7 sd)
    hit, total = 0, 0
    for rep in range(40):
        rec = synthetic_records(TRUTH, PODS, SCHED, n_aircraft=40, hours=30000.0, rng=rep)
        for st, t in zip(sufficient_statistics(rec, PODS, TYPES), TYPES, strict=True):
            gp = life_grid_posterior(st, t)
            for ax, marg, true in (("log_rate", "rate_marginal", TRUTH.rate[t.name]),
                                   ("log_size_scale", "scale_marginal",
                                    TRUTH.size_scale[t.name])):
                lo, hi = credible_interval(getattr(gp, ax), getattr(gp, marg), 0.9)
                hit += lo < math.log(true) < hi
                total += 1
    assert hit >= 130, (hit, total)


@pytest.mark.pymc
@pytest.mark.slow
def test_pymc_matches_grid_and_covers() -> None:
    # PyMC NUTS on the same likelihood: posterior medians within 0.1 (log scale) of the
    # grid's, and over 12 repeated synthetic fleets the 90 % intervals cover the truth
    # in >= 38 of 48 cases (Binomial(48, 0.9): mean 43.2, sd 2.1)
    from flutterrisk.bayes.compat import hdi as hdi_of

    hit = 0
    for rep in range(12):
        rec = synthetic_records(TRUTH, PODS, SCHED, n_aircraft=40, hours=30000.0,
                                rng=1000 + rep)
        stats = sufficient_statistics(rec, PODS, TYPES)
        idata, diag = sample_life_model(build_life_model(stats, TYPES), draws=500,
                                        tune=500, chains=2, seed=rep)
        assert diag.divergences == 0 and diag.max_rhat < 1.02
        for st, t in zip(stats, TYPES, strict=True):
            for var, true in ((f"log_rate_{t.name}", TRUTH.rate[t.name]),
                              (f"log_size_scale_{t.name}", TRUTH.size_scale[t.name])):
                hdi = hdi_of(idata, var, 0.9)
                hit += hdi[0] < math.log(true) < hdi[1]
            if rep == 0:
                gp = life_grid_posterior(st, t)
                c = np.cumsum(gp.rate_marginal)
                med = float(np.interp(0.5, c / c[-1], gp.log_rate))
                assert float(idata.posterior[f"log_rate_{t.name}"].median()) == pytest.approx(
                    med, abs=0.1)
    assert hit >= 38, hit


def test_synthetic_records_schema() -> None:
    rec = synthetic_records(TRUTH, PODS, SCHED, n_aircraft=3, hours=20000.0, rng=1)
    assert list(rec.inspections.columns) == ["aircraft", "time_fh", "programme", "area_m2"]
    assert list(rec.findings.columns) == ["aircraft", "time_fh", "damage_type", "size_mm"]
    assert set(rec.inspections["programme"]) == set(PODS)
    assert (rec.findings["size_mm"] >= 5.0).all()


def test_bad_rate_prior() -> None:
    rec = synthetic_records(TRUTH, PODS, SCHED, n_aircraft=2, hours=10000.0, rng=1)
    zero = (DamageType("hole", 0.0, 5.0, 10.0), TYPES[1])
    with pytest.raises(InputError, match="rate > 0"):
        build_life_model(sufficient_statistics(rec, PODS, zero), zero)


def test_posterior_life_pof_uses_the_draws() -> None:
    # a posterior whose draws all equal the defaults must give the plain simulation's POF
    # for each draw (same streams), and a posterior with 10x the delamination rate a
    # higher POF
    from flutterrisk.bayes.compat import from_dict
    from flutterrisk.bayes.life_model import posterior_life_pof
    from flutterrisk.life.simulate import LifeConfig, simulate_lives

    cfg = LifeConfig(margin=1.15)
    post = {f"rate_{t.name}": np.full((1, 4), t.rate) for t in TYPES}
    post.update({f"size_scale_{t.name}": np.full((1, 4), t.size_scale) for t in TYPES})
    res = posterior_life_pof(from_dict({"posterior": post}), cfg, n_draws=2, n_lives=5000,
                             rng=3)
    ref = [float(simulate_lives(cfg, 5000, rng=np.random.SeedSequence([3, k]),
                                estimator="conditional").pof[0]) for k in range(2)]
    np.testing.assert_allclose(res.pof_draws, ref, rtol=1e-12)
    post["rate_delamination"] = post["rate_delamination"] * 10
    hi = posterior_life_pof(from_dict({"posterior": post}), cfg, n_draws=2, n_lives=5000,
                            rng=3)
    assert hi.mean > res.mean


def test_posterior_life_pof_uses_pod_draws() -> None:
    # POD draws equal to the configured instrumental curve reproduce the plain
    # simulation draw by draw; an instrumental POD that never finds anything (a50 =
    # 1e4 mm) gives a higher life POF (damages stay unrepaired); the report carries
    # the credible interval at the requested level and the Monte Carlo SEs
    from flutterrisk.bayes.compat import from_dict
    from flutterrisk.bayes.life_model import posterior_life_pof
    from flutterrisk.life.simulate import LifeConfig, simulate_lives

    cfg = LifeConfig(margin=1.15)
    c = INSTRUMENTAL_POD
    post = {"a50": np.full((1, 3, 1), c.a50), "sigma": np.full((1, 3, 1), c.sigma)}
    kw = {"coords": {"programme": ["instrumental"]},
          "dims": {"a50": ["programme"], "sigma": ["programme"]}}
    res = posterior_life_pof(from_dict({"posterior": post}, **kw), cfg, n_draws=2,
                             n_lives=4000, rng=5, level=0.8)
    ref = [float(simulate_lives(cfg, 4000, rng=np.random.SeedSequence([5, k]),
                                estimator="conditional").pof[0]) for k in range(2)]
    np.testing.assert_allclose(res.pof_draws, ref, rtol=1e-12)
    assert res.pod_programmes_updated == ["instrumental"]
    assert res.level == 0.8 and res.interval[0] <= res.mean <= res.interval[1]
    assert res.draws[0]["a50_instrumental"] == pytest.approx(c.a50)
    assert all(s > 0 for s in res.pof_se_draws)
    post["a50"] = np.full((1, 3, 1), 1e4)
    blind = posterior_life_pof(from_dict({"posterior": post}, **kw), cfg, n_draws=2,
                               n_lives=4000, rng=5)
    assert blind.mean > res.mean
    with pytest.raises(InputError, match="n_draws"):
        posterior_life_pof(from_dict({"posterior": post}, **kw), cfg, n_draws=9)
