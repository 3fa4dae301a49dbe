"""POD from hit/miss data and the joint damage-process + POD model (bayes/life_pod.py)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy import special

from flutterrisk.bayes.life_model import _E, log_likelihood, sufficient_statistics
from flutterrisk.bayes.life_pod import (
    HitMissData,
    build_joint_life_model,
    build_pod_model,
    joint_log_likelihood,
    joint_terms,
    pod_grid_posterior,
    pod_log_likelihood,
    posterior_pod_curves,
    size_grid,
    synthetic_hit_miss,
    validate_hit_miss,
)
from flutterrisk.bayes.life_records import TrueDamageProcess, synthetic_records
from flutterrisk.errors import InputError
from flutterrisk.life.model import INSTRUMENTAL_POD, PODCurve, default_damage_types

PODS = {"instrumental": INSTRUMENTAL_POD, "detailed_visual": PODCurve(40.0, 0.4, "probit")}
SCHED = {"instrumental": 6000.0, "detailed_visual": 1500.0}
TRUTH = TrueDamageProcess(rate={"hole": 8e-7, "delamination": 3e-6},
                          size_scale={"hole": 12.0, "delamination": 30.0},
                          size_threshold={"hole": 5.0, "delamination": 5.0})
TYPES = default_damage_types()
#: true instrumental POD of the recovery tests: not the prior centre (a50 10 mm,
#: slope 1/0.3411 = 2.93)
TRUE_POD = PODCurve.from_slope(14.0, 2.2)


@pytest.mark.parametrize("rows,match", [
    ([("ut", -1.0, 1)], "size_mm must be a number > 0"),
    ([("ut", 0.0, 1)], "size_mm must be a number > 0"),
    ([("ut", 5.0, 2)], "hit must be 0"),
    ([("ut", 5.0, "yes")], "hit must be 0"),
    ([("xray", 5.0, 1)], "unknown programme"),
])
def test_bad_hit_miss(rows, match) -> None:
    with pytest.raises(InputError, match=match):
        validate_hit_miss(pd.DataFrame(rows, columns=["programme", "size_mm", "hit"]),
                          programmes=["ut"])


def test_hit_miss_schema_and_csv(tmp_path) -> None:
    with pytest.raises(InputError, match="missing columns"):
        validate_hit_miss(pd.DataFrame({"programme": ["ut"], "size_mm": [3.0]}))
    with pytest.raises(InputError, match="does not exist"):
        validate_hit_miss(tmp_path / "none.csv")
    d = synthetic_hit_miss({"ut": TRUE_POD}, 50, rng=1)
    back = validate_hit_miss(d.to_csv(tmp_path / "hm.csv"))
    pd.testing.assert_frame_equal(back.table, d.table)
    assert back.programmes == ["ut"]


@pytest.mark.parametrize("model", ["loglogistic", "probit"])
def test_pod_log_likelihood_by_hand(model) -> None:
    d = validate_hit_miss(pd.DataFrame({"programme": ["ut"] * 3, "size_mm": [5.0, 10.0, 30.0],
                                        "hit": [0, 1, 1]}))
    a50, slope = 12.0, 2.5
    curve = PODCurve.from_slope(a50, slope, model)
    p = curve(np.array([5.0, 10.0, 30.0]))
    expected = math.log(1 - p[0]) + math.log(p[1]) + math.log(p[2])
    got = float(pod_log_likelihood(d, "ut", math.log(a50), math.log(slope), model))
    assert got == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("model", ["loglogistic", "probit"])
def test_pod_model_logp_matches_numpy(model) -> None:
    # the PyMC graph = Bernoulli log-likelihood (NumPy) + the normal priors
    d = synthetic_hit_miss({"ut": TRUE_POD, "ev": PODCurve(30.0, 0.5)}, 40, rng=2)
    m = build_pod_model(d, model, prior_curves={"ut": INSTRUMENTAL_POD,
                                                "ev": PODCurve(30.0, 0.5)})
    assert m.coords["programme"] == ("ev", "ut")
    pt_ = {"log_a50": np.array([math.log(25.0), math.log(13.0)]),
           "log_slope": np.array([math.log(1.5), math.log(2.0)])}
    got = float(m.compile_logp()(pt_))
    ll = sum(float(pod_log_likelihood(d, p, pt_["log_a50"][i], pt_["log_slope"][i], model))
             for i, p in enumerate(["ev", "ut"]))
    c_a = np.array([math.log(30.0), math.log(10.0)])
    c_b = np.array([math.log(2.0), -math.log(INSTRUMENTAL_POD.sigma)])
    lp = (np.sum(-0.5 * (pt_["log_a50"] - c_a) ** 2 - 0.5 * math.log(2 * math.pi))
          + np.sum(-0.5 * ((pt_["log_slope"] - c_b) / 0.75) ** 2
                   - math.log(0.75) - 0.5 * math.log(2 * math.pi)))
    assert got == pytest.approx(ll + lp, rel=1e-9)


def test_pod_model_bad_input() -> None:
    d = synthetic_hit_miss({"ut": TRUE_POD}, 10, rng=3)
    with pytest.raises(InputError, match="POD model"):
        build_pod_model(d, "weibull")
    with pytest.raises(InputError, match="one PODCurve"):
        build_pod_model(d, prior_curves={"ut": {"hole": TRUE_POD}})  # type: ignore[dict-item]


@pytest.mark.pymc
def test_pod_nuts_recovery() -> None:
    # 400 hit/miss trials (fits to < 60 are unstable: see flutterrisk.life.model): the
    # posterior means of ln a50 and ln slope lie within 3 posterior SDs of the truth,
    # and the sampler converged (r_hat <= 1.01, bulk/tail ESS >= 400, no divergences)
    from flutterrisk.bayes.life_model import sample_life_model

    d = synthetic_hit_miss({"instrumental": TRUE_POD}, 400, rng=11)
    idata, diag = sample_life_model(build_pod_model(d), draws=600, tune=600, chains=2,
                                    seed=4)
    assert diag.passed, diag
    post = idata.posterior
    for var, true in (("log_a50", math.log(14.0)), ("log_slope", math.log(2.2))):
        x = post[var].sel(programme="instrumental").values.ravel()
        assert abs(x.mean() - true) < 3 * x.std(), (var, x.mean(), x.std(), true)
        assert x.std() < 0.2  # informative: 400 trials pin both to ~ +-10 %
    curves = posterior_pod_curves(idata)
    assert len(curves) == 1200 and curves[0]["instrumental"].model == "loglogistic"


@pytest.mark.slow
def test_pod_grid_coverage_over_repeated_data_sets() -> None:
    # 60 hit/miss data sets of 120 trials x 2 parameters: 90 % intervals; covered count
    # ~ Binomial(120, 0.9) (mean 108, sd 3.3); require >= 98 (-3 sd)
    from flutterrisk.bayes.life_model import credible_interval

    hit = 0
    for rep in range(60):
        d = synthetic_hit_miss({"ut": TRUE_POD}, 120, rng=100 + rep)
        g = pod_grid_posterior(d, "ut", INSTRUMENTAL_POD)
        for ax, marg, true in (("log_a50", "a50_marginal", math.log(14.0)),
                               ("log_slope", "slope_marginal", math.log(2.2))):
            lo, hi = credible_interval(getattr(g, ax), getattr(g, marg), 0.9)
            hit += lo < true < hi
    assert hit >= 98, hit


# ----------------------------------------------------------------------- joint model
@pytest.fixture(scope="module")
def fleet():
    pods = {"instrumental": TRUE_POD, "detailed_visual": PODS["detailed_visual"]}
    return synthetic_records(TRUTH, pods, SCHED, n_aircraft=20, hours=30000.0, rng=5)


def _brute_g(rec, aircraft, time, size, pods, dtype):
    """p_i(s) G_i(s) at one finding by the recursion G_i = G_{i-1} q_{i-1} + dt."""
    g = rec.inspections[rec.inspections["aircraft"] == aircraft]
    G, q, t0 = 0.0, 1.0, 0.0
    for t, prog in zip(g["time_fh"], g["programme"], strict=True):
        G = G * q + (t - t0)
        p = float(pods[prog](size))
        if t == time:
            return p * G
        q, t0 = 1.0 - p, t
    raise AssertionError("no such inspection")


@pytest.mark.parametrize("updated", [["instrumental"], ["detailed_visual"],
                                     ["instrumental", "detailed_visual"]])
def test_joint_terms_reproduce_known_pod_statistics(fleet, updated) -> None:
    # with the updated programmes' parameters set to the known curves, H(s) equals the
    # known-POD sufficient statistic of life_model (same recursion, other bookkeeping),
    # and each finding's p_i G_i equals the direct recursion at its size
    model = "probit" if updated == ["detailed_visual"] else "loglogistic"
    pods = {"instrumental": INSTRUMENTAL_POD, "detailed_visual": PODS["detailed_visual"]}
    if updated == ["instrumental", "detailed_visual"]:
        pods["detailed_visual"] = PODCurve(40.0, 0.4, "loglogistic")
    from flutterrisk.bayes.life_pod import joint_h, joint_log_g, pod_logs, pod_logs_findings

    st = sufficient_statistics(fleet, pods, TYPES)
    terms = joint_terms(fleet, pods, TYPES, updated, _E)
    la = np.array([math.log(pods[u].a50) for u in updated])
    b = np.array([1.0 / pods[u].sigma for u in updated])
    for tt, s, t in zip(terms, st, TYPES, strict=True):
        lp, lq = pod_logs(la, b, t.size_threshold + _E, model)
        np.testing.assert_allclose(joint_h(tt, lp, lq), s.h, rtol=1e-12, atol=1e-9)
        f = fleet.findings[fleet.findings["damage_type"] == t.name]
        lpf, lqf = pod_logs_findings(la, b, t.size_threshold + tt.excess, model)
        got = joint_log_g(tt, lpf, lqf)
        ref = [math.log(_brute_g(fleet, r.aircraft, r.time_fh, r.size_mm, pods, t.name))
               for r in f.itertuples(index=False)]
        np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_size_grid_accuracy() -> None:
    # the 801-point grid integrates exp(-e/theta)/theta over [0, 3000] mm to 1 - e^(-3000/
    # theta) (closed form) within 2e-7 for theta >= 5 mm
    e, w = size_grid(801)
    for th in (5.0, 12.0, 40.0, 200.0):
        assert np.sum(w * np.exp(-e / th) / th) == pytest.approx(-math.expm1(-3000 / th),
                                                                 rel=2e-7)
    with pytest.raises(InputError, match="odd number"):
        size_grid(800)


def test_joint_model_logp_matches_numpy(fleet) -> None:
    # the PyMC joint graph = NumPy records log-likelihood (the known-POD likelihood of
    # life_model on its 4001-point grid plus each finding's ln p_i G_i, which is a
    # constant there) + hit/miss log-likelihood + the normal priors
    hm = synthetic_hit_miss({"instrumental": TRUE_POD}, 100, rng=7)
    m = build_joint_life_model(fleet, TYPES, PODS, ["instrumental"], hit_miss=hm)
    point = {"log_a50": np.array([math.log(13.0)]), "log_slope": np.array([math.log(2.5)]),
             "log_rate_hole": math.log(7e-7), "log_size_scale_hole": math.log(11.0),
             "log_rate_delamination": math.log(2.5e-6),
             "log_size_scale_delamination": math.log(33.0)}
    got = float(m.compile_logp()(point))
    curve = PODCurve(13.0, 1 / 2.5)
    pods = {"instrumental": curve, "detailed_visual": PODS["detailed_visual"]}
    st = sufficient_statistics(fleet, pods, TYPES)
    ll = 0.0
    for s, t in zip(st, TYPES, strict=True):
        lam = math.exp(point[f"log_rate_{t.name}"])
        th = math.exp(point[f"log_size_scale_{t.name}"])
        ll += float(log_likelihood(s, lam, th))
        f = fleet.findings[fleet.findings["damage_type"] == t.name]
        ll += sum(math.log(_brute_g(fleet, r.aircraft, r.time_fh, r.size_mm, pods, t.name))
                  for r in f.itertuples(index=False))
    ll += float(pod_log_likelihood(hm, "instrumental", math.log(13.0), math.log(2.5)))
    ll += _priors(point)
    # 801- vs 4001-point grid: the integral agrees to ~1e-7 relative
    assert got == pytest.approx(ll, rel=1e-6, abs=1e-4)
    terms = joint_terms(fleet, PODS, TYPES, ["instrumental"], size_grid()[0])
    rec_ll = joint_log_likelihood(terms, [7e-7, 2.5e-6], [11.0, 33.0],
                                  np.array([math.log(13.0)]), np.array([2.5]), "loglogistic")
    pod_ll = float(pod_log_likelihood(hm, "instrumental", math.log(13.0), math.log(2.5)))
    assert rec_ll == pytest.approx(got - pod_ll - _priors(point), rel=1e-6, abs=1e-4)


def _priors(point) -> float:
    out = 0.0
    for t in TYPES:
        out += -0.5 * (point[f"log_rate_{t.name}"] - math.log(t.rate)) ** 2 \
            - 0.5 * math.log(2 * math.pi)
        out += -0.5 * ((point[f"log_size_scale_{t.name}"] - math.log(t.size_scale)) / 0.75) ** 2 \
            - math.log(0.75) - 0.5 * math.log(2 * math.pi)
    out += -0.5 * (point["log_a50"][0] - math.log(10.0)) ** 2 - 0.5 * math.log(2 * math.pi)
    out += -0.5 * ((point["log_slope"][0] + math.log(INSTRUMENTAL_POD.sigma)) / 0.75) ** 2 \
        - math.log(0.75) - 0.5 * math.log(2 * math.pi)
    return out


def test_joint_model_bad_input(fleet) -> None:
    with pytest.raises(InputError, match="at least one programme"):
        build_joint_life_model(fleet, TYPES, PODS, [])
    with pytest.raises(InputError, match="no POD curve"):
        build_joint_life_model(fleet, TYPES, {"instrumental": INSTRUMENTAL_POD},
                               ["instrumental"])
    hm = synthetic_hit_miss({"eddy": TRUE_POD}, 10, rng=1)
    with pytest.raises(InputError, match="does not update"):
        build_joint_life_model(fleet, TYPES, PODS, ["instrumental"], hit_miss=hm)


@pytest.mark.pymc
@pytest.mark.slow
def test_joint_nuts_recovery() -> None:
    # a 60-aircraft synthetic fleet (instrumental every 6000 FH with the true POD
    # a50 14 mm, slope 2.2; detailed visual every 1500 FH, known) plus 200 hit/miss
    # trials: NUTS converges and every parameter's posterior mean is within 3 posterior
    # SDs of the truth
    from flutterrisk.bayes.life_model import sample_life_model

    pods_true = {"instrumental": TRUE_POD, "detailed_visual": PODS["detailed_visual"]}
    rec = synthetic_records(TRUTH, pods_true, SCHED, n_aircraft=60, hours=30000.0, rng=21)
    hm = synthetic_hit_miss({"instrumental": TRUE_POD}, 200, rng=22)
    m = build_joint_life_model(rec, TYPES, PODS, ["instrumental"], hit_miss=hm)
    idata, diag = sample_life_model(m, draws=500, tune=700, chains=2, seed=3)
    assert diag.divergences == 0 and diag.max_rhat < 1.01, diag
    assert diag.min_ess_bulk > 300, diag
    post = idata.posterior
    checks = [("log_a50", math.log(14.0)), ("log_slope", math.log(2.2))]
    for t in TYPES:
        checks += [(f"log_rate_{t.name}", math.log(TRUTH.rate[t.name])),
                   (f"log_size_scale_{t.name}", math.log(TRUTH.size_scale[t.name]))]
    for var, true in checks:
        x = post[var].values.ravel()
        assert abs(x.mean() - true) < 3 * x.std(), (var, x.mean(), x.std(), true)


def test_logistic_quantile_constant() -> None:
    # a90 of the log-logistic curve: ln a90 = ln a50 + ln 9 / slope (logit(0.9) = ln 9)
    assert float(special.logit(0.9)) == pytest.approx(math.log(9.0), rel=1e-14)
    c = PODCurve.from_slope(14.0, 2.2)
    assert c.size_at(0.9) == pytest.approx(14.0 * math.exp(math.log(9.0) / 2.2), rel=1e-12)


def test_hit_miss_type() -> None:
    with pytest.raises(InputError, match="HitMissData"):
        build_pod_model(pd.DataFrame())  # type: ignore[arg-type]
    assert isinstance(synthetic_hit_miss({"ut": TRUE_POD}, 5, rng=0), HitMissData)
