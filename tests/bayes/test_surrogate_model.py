"""The surrogate inside the hierarchical fleet model: log density written out by hand,
exact feature reduction, untested-aircraft POF vs adaptive quadrature, NUTS only,
diagnostics, and parameter recovery from data simulated through the surrogate.

Surrogates: the cheap toy of ``_surrogate_toy.py`` (3 features, 2 mechanisms, 3 natural
frequencies; GPs trained here in about a second). Sampling tests use 2 chains from
PyMC's default start. The several-replicate recovery check is marked slow.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from bayes._surrogate_toy import CLASSES, MODES, make_toy
from flutterrisk.bayes.data import FleetData, FleetRecord, FlightTest, Redesign
from flutterrisk.bayes.model import HierarchicalPriors
from flutterrisk.bayes.surrogate_model import (
    POF_VARS,
    FeaturePrior,
    FrequencyTest,
    _SurrogateExpr,
    build_surrogate_fleet_model,
    reduced_features,
    sample_surrogate_fleet_model,
)
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED
from flutterrisk.reliability.pof import pof_quadrature
from flutterrisk.surrogates import FlutterGPRegressor, clark_min_moments
from flutterrisk.surrogates.predictive import PopulationMinOfNormals

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                                        "ignore::RuntimeWarning")


@pytest.fixture(scope="module")
def toy():
    return make_toy(mixture=True)


def _truncnorm_logpdf(v, mu, sd):
    return stats.truncnorm.logpdf(v, -mu / sd, np.inf, loc=mu, scale=sd)


# ----------------------------------------------------------------------------- density
def test_log_density_by_hand(toy) -> None:
    """logp (no Jacobian of y's transform) at a point = every term with scipy/NumPy:
    the surrogate's numpy predictions at the features m0 + s Q^T L^T, the min-of-normals
    density of the latent speed (PopulationMinOfNormals), Clark's moments for its
    standardisation, a measured test on a redesign, a censored test, frequency tests
    (GP variance + measurement variance) and a fleet record."""
    data = FleetData(2, 3, [FlightTest(0, 0, 1.03, design=1),
                            FlightTest(1, 2, 0.85, censored=True)],
                     [FleetRecord(1, 0.93, 0.02)], redesigns=[Redesign(0, 1, 1.05)])
    ftests = [FrequencyTest(0, 0, "mode_1", 16.5, 0.05),
              FrequencyTest(1, 1, "mode_3", 12.9, 0.04),
              FrequencyTest(0, 0, "mode_2", 18.0, 0.05)]
    pr = HierarchicalPriors(learn=False)
    model = build_surrogate_fleet_model(toy.min_of_experts, data,
                                        frequency_surrogates=toy.frequency,
                                        frequency_tests=ftests, priors=pr)
    assert list(model.coords["tested"]) == ["fleet_0/0", "fleet_1/1", "fleet_1/2"]
    info = model._flutterrisk_surrogate
    rng = np.random.default_rng(5)
    y = np.array([0.95, 0.9])
    s = 0.5 * rng.standard_normal((3, info["n_reduced"]))
    v_std = np.array([0.3, -0.2, 0.1])
    logp = model.compile_logp(jacobian=False)(
        {"y_interval__": np.log(y), "features_reduced": s, "v_std": v_std})

    x = info["m0"] + s @ info["Q"].T @ info["L"].T  # (tested, feature)
    mu, sd = toy.min_of_experts.expert_predictions(x)
    m, sdev = clark_min_moments(mu, sd)
    v = m + sdev * v_std
    ref = _truncnorm_logpdf(y, 0.9, 0.09).sum() + stats.norm.logpdf(s).sum()
    ref += sum(float(PopulationMinOfNormals(mu[i:i + 1], sd[i:i + 1]).logpdf(v[i]))
               for i in range(3)) + np.log(sdev).sum()
    vr = info["v_ref"]
    xx = y[[0, 1, 1]] * v / vr
    ref += stats.norm(1.05 * xx[0], 0.01 * 1.05 * xx[0]).logpdf(1.03)
    ref += stats.norm(xx[2], 0.01 * xx[2]).logsf(0.85)
    for ft, row in zip(ftests, (0, 1, 0)):
        fm, fs = toy.frequency[ft.quantity].predict(x[row:row + 1], return_std=True)
        ref += stats.norm(fm[0], math.hypot(fs[0], ft.sd)).logpdf(ft.value)
    ref += stats.norm(y[1], 0.02).logpdf(0.93)
    # abs 1e-5: the GP variances c + noise - |L^-1 k|^2 cancel to ~1e-7 relative
    # between PyTensor and scikit-learn (test_surrogate_pytensor: std rtol 1e-6), and
    # ln f of the latent speed has -ln sd terms from 6 experts' and 3 frequency GPs' sds
    assert logp == pytest.approx(ref, rel=1e-9, abs=1e-5)


@pytest.mark.parametrize("kind", ["gp", "mixture"])
def test_log_density_other_surrogates(toy, kind) -> None:
    """The single GP (a Normal latent speed) and the mixture of experts (classifier-
    weighted Normal mixture, the default logistic classifier as a linear logit)."""
    sur = toy.gp if kind == "gp" else toy.mixture
    data = FleetData(1, 2, [FlightTest(0, 1, 0.98)])
    model = build_surrogate_fleet_model(sur, data, priors=HierarchicalPriors(learn=False))
    info = model._flutterrisk_surrogate
    s = np.full((1, info["n_reduced"]), 0.4)
    vz = np.array([0.7])
    y = np.array([0.97])
    logp = model.compile_logp(jacobian=False)(
        {"y_interval__": np.log(y), "features_reduced": s, "v_std": vz})
    x = info["m0"] + s @ info["Q"].T @ info["L"].T
    if kind == "gp":
        mean, std = sur.predict(x, return_std=True)
        v = mean + std * vz
        dens = stats.norm(mean, std).logpdf(v) + np.log(std)
    else:
        mu, sd = sur.expert_predictions(x)
        P = sur.predict_mechanism_proba(x)
        mean, std = sur.predict(x, return_std=True)
        v = mean + std * vz
        dens = np.log(np.sum(P * stats.norm(mu, sd).pdf(v[:, None]), axis=1)) + np.log(std)
    ref = _truncnorm_logpdf(y, 0.9, 0.09).sum() + stats.norm.logpdf(s).sum() + dens.sum()
    xx = y[0] * v[0] / info["v_ref"]
    ref += stats.norm(xx, 0.01 * xx).logpdf(0.98)
    assert logp == pytest.approx(ref, rel=1e-9, abs=1e-5)  # as test_log_density_by_hand


def test_feature_reduction_is_exact() -> None:
    """With reduced GPs (PLS, 1 component each) the surrogates see the features only
    through s = Q^T L^-1 (x - m0): predictions at x and at its projection
    m0 + L Q s agree (to round-off), and r = 2 < d = 4 (two GPs, one direction each)."""
    rng = np.random.default_rng(1)
    X = rng.standard_normal((50, 4))
    g1 = FlutterGPRegressor(reduction="pls", n_components=1, random_state=0).fit(
        X, 1 + 0.05 * X[:, 0] + 0.02 * X[:, 1] + 1e-3 * rng.standard_normal(50))
    g2 = FlutterGPRegressor(reduction="pls", n_components=1, random_state=0).fit(
        X, 16 + 0.3 * X[:, 2] - 0.1 * X[:, 3] + 1e-3 * rng.standard_normal(50))
    prior = FeaturePrior(np.zeros(4), np.array([1.0, 0.8, 1.2, 0.9]))
    expr = _SurrogateExpr(g1, {"f": g2}, prior, None)
    assert expr.r == 2
    xs = rng.standard_normal((20, 4))
    model = build_surrogate_fleet_model(g1, FleetData(1, 1), frequency_surrogates={"f": g2},
                                        feature_prior=prior)
    s = reduced_features(model, xs)
    xp = expr.m0 + s @ expr.QL
    for g in (g1, g2):
        np.testing.assert_allclose(g.predict(xp), g.predict(xs), rtol=1e-10, atol=1e-12)


# ----------------------------------------------------------------------------- POF
def test_untested_pof_matches_quadrature(toy) -> None:
    """pof_* (fleet) at fixed Y = E over the population of P_F(F Y V / v_ref), the
    grid rule in PyTensor vs pof_quadrature (adaptive Gauss-Kronrod) on the same
    population (the surrogate's predictive distribution over the same prior draws)."""
    data = FleetData(2, 2, redesigns=[Redesign(1, 1, 1.1)])
    model = build_surrogate_fleet_model(toy.min_of_experts, data, n_population=300,
                                        population_seed=3,
                                        priors=HierarchicalPriors(learn=False))
    import pytensor

    outs = model.replace_rvs_by_values([model[k] for k in POF_VARS])
    f = pytensor.function(model.value_vars, outs)
    y = np.array([0.9, 0.85])
    got = f(np.log(y))
    expr = _SurrogateExpr(toy.min_of_experts, {}, None, None)
    _, X = expr.population(300, 3)
    vr = model._flutterrisk_surrogate["v_ref"]
    for j, fac in enumerate((1.0, 1.1)):
        dist = toy.min_of_experts.predictive_distribution(X, scale=vr / (y[j] * fac))
        for k, g in enumerate((FLAPS_RETRACTED, FLAPS_EXTENDED)):
            ref = pof_quadrature(dist, g).value
            assert got[k][j] == pytest.approx(ref, rel=2e-4), (j, g)


def test_untested_pof_of_a_nearly_exact_surrogate() -> None:
    """Noise-free training labels: members (sd 3e-7 .. 4e-5) far narrower than the grid
    allows; their sds are floored at two grid steps (population_sd_floor > 0) and the
    POF agrees with the members' average of P_F at their own min(mu_1, mu_2) (sd that
    small moves P_F by < 1e-6: 20,000 draws per member gave the same 0.312616 to 7
    digits) to 5e-3. The floor lowers E[min] of members at the switch by up to
    ~0.56 x 4e-5 V, and P_F is steep (measured 2.1e-3 at Y = 0.9, flaps retracted).
    (pof_quadrature misses such narrow members: 0.168 instead of 0.313 here.)"""
    import pytensor

    from bayes._surrogate_toy import speeds
    from flutterrisk.bayes.pof_expr import log_pof_aircraft_np
    from flutterrisk.surrogates import MinOfExpertsGP

    rng = np.random.default_rng(2)
    X = rng.standard_normal((40, 3))
    moe = MinOfExpertsGP(random_state=0).fit(X, speeds(X), class_names=list(CLASSES))
    model = build_surrogate_fleet_model(moe, FleetData(1, 1), n_population=200,
                                        priors=HierarchicalPriors(learn=False))
    info = model._flutterrisk_surrogate
    assert info["population_sd_floor"] > 0
    outs = model.replace_rvs_by_values([model[k] for k in POF_VARS])
    got = pytensor.function(model.value_vars, outs)(np.log([0.9]))
    dist, _ = _SurrogateExpr(moe, {}, None, None).population(200, 0)
    x = 0.9 * dist.means.min(axis=1) / info["v_ref"]
    for k, g in enumerate((FLAPS_RETRACTED, FLAPS_EXTENDED)):
        ref = float(np.mean(np.exp(log_pof_aircraft_np(x, g, 1.15))))
        assert got[k][0] == pytest.approx(ref, rel=5e-3)


# ----------------------------------------------------------------------------- inputs
def test_bad_inputs(toy) -> None:
    data = FleetData(1, 2, [FlightTest(0, 0, 1.0)])
    with pytest.raises(InputError, match="no frequency surrogate"):
        build_surrogate_fleet_model(toy.gp, data,
                                    frequency_tests=[FrequencyTest(0, 0, "mode_9", 16, 0.1)])
    with pytest.raises(InputError, match="not fitted"):
        build_surrogate_fleet_model(FlutterGPRegressor(), data)
    with pytest.raises(InputError, match="must be a fitted FlutterGPRegressor"):
        build_surrogate_fleet_model(object(), data)
    other = FlutterGPRegressor(random_state=0).fit(toy.X[:, :2], toy.X[:, 0])
    with pytest.raises(InputError, match="share the feature schema"):
        build_surrogate_fleet_model(toy.gp, data, frequency_surrogates={"f": other})
    with pytest.raises(InputError, match="outside the"):
        build_surrogate_fleet_model(toy.gp, data, frequency_surrogates=toy.frequency,
                                    frequency_tests=[FrequencyTest(0, 5, "mode_1", 16, 0.1)])
    with pytest.raises(InputError, match="prior mean must be 3"):
        build_surrogate_fleet_model(toy.gp, data, feature_prior=FeaturePrior([0, 0], [1, 1]))
    with pytest.raises(InputError, match="not positive definite"):
        build_surrogate_fleet_model(toy.gp, data,
                                    feature_prior=FeaturePrior(np.zeros(3), -np.eye(3)))
    with pytest.raises(InputError, match="sd"):
        build_surrogate_fleet_model(toy.gp, data, frequency_surrogates=toy.frequency,
                                    frequency_tests=[FrequencyTest(0, 0, "mode_1", 16, 0.0)])


# ----------------------------------------------------------------------------- recovery
def simulate(toy, surrogate, rng, n_tested=3, censored=(2,), sd_f=0.05, y_true=None):
    """Data simulated through the surrogate from features and Y drawn from the prior:
    Y ~ N(0.9, 0.09); x ~ N(0, I); V ~ the surrogate's predictive distribution at x;
    X = Y V / v_ref; X_m = X (1 + 0.01 eps); frequencies f ~ N(mu_q(x), s_q^2 + sd_f^2);
    aircraft in ``censored`` are flown up to 0.85 and, if no flutter is seen below it,
    recorded as "no flutter up to 0.85" (otherwise as measured)."""
    y = 0.9 + 0.09 * rng.standard_normal() if y_true is None else y_true
    x = rng.standard_normal((n_tested, 3))
    if hasattr(surrogate, "expert_predictions"):
        mu, sd = surrogate.expert_predictions(x)
    else:
        m, s = surrogate.predict(x, return_std=True)
        mu, sd = m[:, None], s[:, None]
    v = (mu + sd * rng.standard_normal(mu.shape)).min(axis=1)
    return y, x, v, mu, sd


def fit_replicate(toy, surrogate, seed, draws=500, tune=500, n_tested=3):
    rng = np.random.default_rng(seed)
    y, x, v, _, _ = simulate(toy, surrogate, rng, n_tested)
    ref = build_surrogate_fleet_model(surrogate, FleetData(1, n_tested),
                                      priors=HierarchicalPriors(learn=False))
    vr = ref._flutterrisk_surrogate["v_ref"]
    X = y * v / vr
    tests = []
    for i in range(n_tested):
        xm = float(X[i] * (1 + 0.01 * rng.standard_normal()))
        if i == n_tested - 1 and xm > 0.85:
            tests.append(FlightTest(0, i, 0.85, censored=True))
        else:
            tests.append(FlightTest(0, i, xm))
    ftests = []
    for q in MODES:
        fm, fs = toy.frequency[q].predict(x, return_std=True)
        f = fm + np.sqrt(fs**2 + 0.05**2) * rng.standard_normal(n_tested)
        ftests += [FrequencyTest(0, i, q, float(f[i]), 0.05) for i in range(n_tested)]
    model = build_surrogate_fleet_model(surrogate, FleetData(1, n_tested, tests),
                                        frequency_surrogates=toy.frequency,
                                        frequency_tests=ftests,
                                        priors=HierarchicalPriors(learn=False))
    post = sample_surrogate_fleet_model(model, draws=draws, tune=tune, chains=2, seed=seed)
    truth = {"y": np.array([y]), "features_reduced": reduced_features(model, x),
             "flutter_speed": v}
    return post, truth


def z_scores(post, truth):
    p = post.idata.posterior
    out = {}
    for k, t in truth.items():
        a = np.asarray(p[k].values)  # (chain, draw, ...)
        flat = a.reshape(-1, *a.shape[2:])
        out[k] = (flat.mean(axis=0) - t) / flat.std(axis=0, ddof=1)
        out[k + "_sd"] = flat.std(axis=0, ddof=1)
    return out


@pytest.mark.pymc
def test_nuts_only_diagnostics_recovery_netcdf(toy, tmp_path) -> None:
    """Default-suite run (single GP, 2 tested aircraft, 3 GVT modes each, 2 x 400 draws):
    NUTS is the only step; the diagnostics of the free variables and of the derived POF
    are met at thresholds fit for 800 draws (r_hat <= 1.02, bulk ESS >= 200, no
    divergences); every true value lies within 4 posterior SDs (P(|z| > 4) = 6e-5 per
    value for a Gaussian posterior; 9 values); the GVT data contract the features
    (posterior SD < 0.5 of the prior SD 1); the posterior and its diagnostics go to
    NetCDF together."""
    import json

    import arviz as az

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        post, truth = fit_replicate(toy, toy.gp, seed=7, draws=400, tune=400, n_tested=2)
    d = post.diagnostics
    assert d.step_methods == ["NUTS"]
    assert "diverging" in post.idata.sample_stats and "tree_depth" in post.idata.sample_stats
    assert d.divergences == 0, d
    assert d.max_rhat <= 1.02, d
    assert d.min_ess_bulk >= 200, d
    for k in POF_VARS:
        assert d.pof[k]["max_rhat"] <= 1.02 and d.pof[k]["min_ess_bulk"] >= 200
    z = z_scores(post, truth)
    for k in truth:
        assert np.all(np.abs(z[k]) < 4.0), (k, z[k])
    assert np.all(z["features_reduced_sd"] < 0.5), z["features_reduced_sd"]
    text = post.report()
    assert "max r_hat" in text and "divergences 0" in text and "pof_flaps_retracted" in text
    pof = post.fleet_summary(0).pof_flaps_retracted
    assert 0 < pof["ci_low"] < pof["median"] < pof["ci_high"] < 1
    path = post.to_netcdf(tmp_path / "post.nc")
    back = az.from_netcdf(path)
    diag = json.loads(back.posterior.attrs["flutterrisk_diagnostics"])
    assert diag["divergences"] == 0 and diag["step_methods"] == ["NUTS"]
    np.testing.assert_allclose(back.posterior["y"].values, post.idata.posterior["y"].values)


@pytest.mark.pymc
@pytest.mark.slow
def test_nuts_recovery_min_of_experts(toy) -> None:
    """As above with the min of experts and 3 tested aircraft (the last one censored at
    0.85 when it did not flutter below it): 13 truths within 4 posterior SDs; the
    mechanism probabilities of each tested aircraft sum to 1 (~60 s under load)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        post, truth = fit_replicate(toy, toy.min_of_experts, seed=11)
    d = post.diagnostics
    assert d.step_methods == ["NUTS"]
    assert d.divergences == 0, d
    assert d.max_rhat <= 1.02, d
    assert d.min_ess_bulk >= 200, d
    z = z_scores(post, truth)
    for k in truth:
        assert np.all(np.abs(z[k]) < 4.0), (k, z[k])
    assert np.all(z["features_reduced_sd"] < 0.5), z["features_reduced_sd"]
    tested = post.tested_summary()
    assert [t.tested for t in tested] == ["fleet_0/0", "fleet_0/1", "fleet_0/2"]
    assert all(abs(sum((t.p_mechanism or {}).values()) - 1) < 1e-9 for t in tested)
    assert set(tested[0].p_mechanism or {}) == set(CLASSES)


@pytest.mark.pymc
@pytest.mark.slow
def test_recovery_over_replicates(toy) -> None:
    """Coverage over 8 replicates with truths drawn from the prior (13 scalar truths
    each: Y, 9 reduced features, 3 flutter speeds; 104 in all): Bayesian calibration
    means z = (posterior mean - truth) / posterior SD is about N(0, 1) over prior
    draws. Checked: all |z| < 4; the 90 % central interval holds >= 75 % of the truths
    (expected 90 %, binomial SD 2.9 % for 104 independent values, the bound is 5 SD
    below; values of one replicate are correlated, which widens the spread, hence the
    margin); mean z^2 in [0.45, 1.55] (1 +- 4 SD of a chi^2_104 / 104)."""
    zs = []
    inside = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for rep in range(8):
            post, truth = fit_replicate(toy, toy.min_of_experts, seed=100 + rep)
            assert post.diagnostics.divergences == 0, post.diagnostics
            assert post.diagnostics.max_rhat <= 1.02, post.diagnostics
            z = z_scores(post, truth)
            p = post.idata.posterior
            for k, t in truth.items():
                zs.append(np.ravel(z[k]))
                a = np.asarray(p[k].values)
                flat = a.reshape(-1, *a.shape[2:])
                lo, hi = np.quantile(flat, [0.05, 0.95], axis=0)
                inside.append(np.ravel((lo <= t) & (t <= hi)))
    zz = np.concatenate(zs)
    cover = np.concatenate(inside)
    assert zz.size == 104
    assert np.all(np.abs(zz) < 4.0), zz
    assert cover.mean() >= 0.75, cover.mean()
    assert 0.45 <= np.mean(zz**2) <= 1.55, np.mean(zz**2)


# ------------------------------------------------------- hump / hurdle linear experts
def _hump_surrogate():
    """Min of a hump-latent expert (w = -4 + 2 x0 + x1, peak 10, no crossing where
    w >= 0) and a hurdle expert (V = 9.3 + 0.1 x2, missing with a probability rising with
    x3), both on LinearFlutterRegressor, 4 features; the truth as in
    tests/surrogates/test_surrogate_linear_crossing.py."""
    from flutterrisk.surrogates.crossing import HumpCrossingRegressor

    rng = np.random.default_rng(0)
    X = rng.standard_normal((1200, 4))
    w = -4.0 + 2.0 * X[:, 0] + X[:, 1] + 0.05 * rng.standard_normal(1200)
    v1 = np.where(w < 0, 10.0 - np.sqrt(np.maximum(-w, 0.0)), np.nan)
    v2 = 9.3 + 0.1 * X[:, 2] + 0.02 * rng.standard_normal(1200)
    v2 = np.where(rng.random(1200) < 1 / (1 + np.exp(3.0 - 2.0 * X[:, 3])), np.nan, v2)
    from flutterrisk.surrogates import MinOfExpertsGP

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return MinOfExpertsGP(HumpCrossingRegressor(), v_max=20.0, random_state=0).fit(
            X, np.c_[v1, v2], class_names=["hump", "hurdle"])


def test_log_density_hump_and_hurdle_experts() -> None:
    """logp of the PyMC model with a min of a hump and a hurdle linear expert = the
    NumPy PopulationMinOfNormals density of the same member (exact latent transform,
    crossing probability), Clark scaling from the experts' delta-method moments, and
    the data terms; the mechanism probabilities at the latent speed as NumPy's."""
    sur = _hump_surrogate()
    forms = [e.model_form_ for e in sur.experts_]
    assert forms[0] not in ("none", "hurdle") and forms[1] == "hurdle"
    data = FleetData(1, 2, [FlightTest(0, 1, 0.98)])
    model = build_surrogate_fleet_model(sur, data, priors=HierarchicalPriors(learn=False),
                                        v_ref=9.0)
    info = model._flutterrisk_surrogate
    assert info["n_reduced"] == 4
    for s0, vz in ((0.3, 0.4), (-0.5, -0.8), (0.8, 1.2)):
        s = np.full((1, info["n_reduced"]), s0)
        y = np.array([0.97])
        logp = model.compile_logp(jacobian=False)(
            {"y_interval__": np.log(y), "features_reduced": s, "v_std": np.array([vz])})
        x = info["m0"] + s @ info["Q"].T @ info["L"].T
        mu_v, sd_v = sur.expert_predictions(x)  # delta-method moments, as the sampler's
        r = np.sqrt(np.maximum(-sur.expert_latents(x)[0][:, 0], sur.expert_latents(x)[1][:, 0]))
        mu_v[:, 0] = sur.experts_[0].peak_ - r
        m, sdev = clark_min_moments(mu_v, sd_v)
        v = m + sdev * vz
        dist = sur.predictive_distribution(x)
        dens = float(dist.logpdf(v[0])) + np.log(sdev[0])
        ref = _truncnorm_logpdf(y, 0.9, 0.09).sum() + stats.norm.logpdf(s).sum() + dens
        xx = y[0] * v[0] / 9.0
        ref += stats.norm(xx, 0.01 * xx).logpdf(0.98)
        assert logp == pytest.approx(ref, rel=1e-7, abs=1e-6), (s0, vz)


@pytest.mark.pymc
@pytest.mark.slow
def test_nuts_with_hump_and_hurdle_experts() -> None:
    """NUTS samples the model with the hump / hurdle min of experts (2 chains x 300
    draws from the default start): no divergences, r_hat <= 1.05 (600 draws); ~200 s
    under load (the untested-aircraft POF sums a 20,000-point speed grid per step)."""
    sur = _hump_surrogate()
    data = FleetData(1, 2, [FlightTest(0, 0, 1.0), FlightTest(0, 1, 0.85, censored=True)])
    model = build_surrogate_fleet_model(sur, data, priors=HierarchicalPriors(learn=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        post = sample_surrogate_fleet_model(model, draws=300, tune=300, chains=2, cores=1,
                                            seed=3)
    d = post.diagnostics
    assert d.step_methods == ["NUTS"] and d.divergences == 0, d
    assert d.max_rhat <= 1.05, d
    p = post.idata.posterior["p_mechanism"].values
    assert np.allclose(p.sum(axis=-1), 1.0)
