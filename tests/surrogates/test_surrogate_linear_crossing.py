"""Bayesian linear expert, hump-crossing / hurdle expert and their predictive distributions.

References: scikit-learn's ``BayesianRidge`` (the same evidence maximisation, computed
through an SVD) for :class:`LinearFlutterRegressor`; synthetic data with a known latent
for :class:`HumpCrossingRegressor`; Monte Carlo sampling of the same model for the
closed-form population CDF and the mechanism probabilities. Statistical tolerances are
derived from the sample size (stated at each assertion).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from sklearn.linear_model import BayesianRidge

from flutterrisk.errors import InputError
from flutterrisk.surrogates.crossing import HumpCrossingRegressor
from flutterrisk.surrogates.experts import MinOfExpertsGP
from flutterrisk.surrogates.linear import LinearFlutterRegressor
from flutterrisk.surrogates.metrics import ks_distance, q2
from flutterrisk.surrogates.predictive import PopulationMinOfNormals, speed_of_latent

PEAK = 10.0


def hump_data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Latent ``w = -4 + 2 x0 + x1 + 0.05 e``; a crossing at ``10 - sqrt(-w)`` where
    ``w < 0`` (about 98 % of runs), none (NaN) elsewhere."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 4))
    w = -4.0 + 2.0 * X[:, 0] + X[:, 1] + 0.05 * rng.standard_normal(n)
    return X, np.where(w < 0, PEAK - np.sqrt(np.maximum(-w, 0.0)), np.nan)


@pytest.mark.parametrize("n,d", [(60, 8), (300, 20), (6, 10)])
def test_linear_matches_bayesian_ridge(n: int, d: int) -> None:
    rng = np.random.default_rng(n)
    X = rng.standard_normal((n, d)) * rng.uniform(0.5, 3.0, d)
    y = X @ rng.standard_normal(d) + 0.3 * rng.standard_normal(n) + 7.0
    ours = LinearFlutterRegressor(out_of_domain="ignore").fit(X, y)
    Z = (X - ours.x_mean_) / ours.x_scale_
    ref = BayesianRidge(tol=1e-12, max_iter=2000).fit(Z, y)
    np.testing.assert_allclose(ours.coef_, ref.coef_, rtol=1e-6, atol=1e-9)
    assert ours.noise_var_ == pytest.approx(1.0 / ref.alpha_, rel=1e-6)
    Xt = rng.standard_normal((7, d))
    mu, sd = ours.predict(Xt, return_std=True)
    mr, sr = ref.predict((Xt - ours.x_mean_) / ours.x_scale_, return_std=True)
    np.testing.assert_allclose(mu, mr, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(sd, sr, rtol=1e-6)
    np.testing.assert_allclose(ours.predict_gradient(Xt)[0], ours.coef_ / ours.x_scale_)


def test_linear_censored_em_recovers_slope() -> None:
    """Tobit data: y = 1 + 2 x + N(0, 0.5^2), censored above 2 (~30 % of 4000 runs).

    The slope's standard error is 0.5 / sqrt(4000) ~ 0.008; the single-imputation EM
    is allowed 0.05 (6 SE); dropping the censored runs biases it by ~0.13 (16 SE)."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal((4000, 1))
    y = 1.0 + 2.0 * x[:, 0] + 0.5 * rng.standard_normal(4000)
    yc = np.where(y > 2.0, np.nan, y)
    fit = LinearFlutterRegressor(v_max=2.0).fit(x, yc)
    assert fit.coef_[0] / fit.x_scale_[0] == pytest.approx(2.0, abs=0.05)
    kept = np.isfinite(yc)
    dropped = LinearFlutterRegressor().fit(x[kept], yc[kept])
    assert abs(dropped.coef_[0] / dropped.x_scale_[0] - 2.0) > 0.1
    with pytest.raises(InputError, match="v_max"):
        LinearFlutterRegressor().fit(x, yc)


def test_hump_expert_recovers_the_latent_and_beats_censoring() -> None:
    X, y = hump_data(2000, 0)
    Xt, yt = hump_data(2000, 1)
    hump = HumpCrossingRegressor(v_max=20.0, random_state=0).fit(X, y)
    assert math.isfinite(hump.peak_) and not hump.hurdle_
    assert hump.peak_ == pytest.approx(PEAK, abs=0.6)  # on the candidate grid of peaks
    obs = np.isfinite(yt)
    assert q2(yt[obs], hump.predict(Xt[obs])) > 0.99
    # a crossing predicted where and only where there is one: 98 % at least
    assert np.mean((hump.crossing_probability(Xt) > 0.5) == obs) > 0.98
    # the population CDF against the 2000 direct values: KS <= 1.63 / sqrt(n) (99 %)
    assert ks_distance(hump.predictive_distribution(Xt), yt, 20.0) < 1.63 / math.sqrt(2000)
    plain = HumpCrossingRegressor(peak=None, v_max=20.0).fit(X, y)
    assert plain.model_form_ in ("none", "hurdle")
    assert hump.cv_scores_[hump.model_form_] > hump.cv_scores_["none"]


def test_hurdle_wins_when_missing_crossings_do_not_depend_on_speed() -> None:
    """V = 5 + x0 + 0.5 x1 + N(0, 0.05^2); no crossing with probability
    sigmoid(-3 + 2 x2), x2 not in V: the hurdle is the right model."""
    rng = np.random.default_rng(5)
    X = rng.standard_normal((1500, 3))
    v = 5.0 + X[:, 0] + 0.5 * X[:, 1] + 0.05 * rng.standard_normal(1500)
    miss = rng.random(1500) < 1.0 / (1.0 + np.exp(3.0 - 2.0 * X[:, 2]))
    y = np.where(miss, np.nan, v)
    est = HumpCrossingRegressor(v_max=20.0, random_state=0).fit(X[:1000], y[:1000])
    assert est.hurdle_ and est.model_form_ == "hurdle"
    obs = np.isfinite(y[1000:])
    assert q2(y[1000:][obs], est.predict(X[1000:][obs])) > 0.99
    pi = est.hurdle_probability(X[1000:])
    true_pi = 1.0 - 1.0 / (1.0 + np.exp(3.0 - 2.0 * X[1000:, 2]))
    assert np.max(np.abs(pi - true_pi)) < 0.15


def test_hump_regressor_bad_input() -> None:
    X, y = hump_data(50, 2)
    with pytest.raises(InputError, match="peak"):
        HumpCrossingRegressor(peak=5.0, v_max=20.0).fit(X, y)
    with pytest.raises(InputError, match="peak must be"):
        HumpCrossingRegressor(peak="best", v_max=20.0).fit(X, y)
    with pytest.raises(InputError, match="cv"):
        HumpCrossingRegressor(cv=1, v_max=20.0).fit(X, y)
    with pytest.raises(InputError, match="v_max"):
        HumpCrossingRegressor().fit(X, y)


def _population() -> PopulationMinOfNormals:
    rng = np.random.default_rng(7)
    m = 40
    mu = np.c_[-6.0 + rng.standard_normal(m), 9.0 + 0.3 * rng.standard_normal(m)]
    sd = np.c_[rng.uniform(0.5, 2.0, m), rng.uniform(0.1, 0.4, m)]
    pi = np.c_[np.ones(m), rng.uniform(0.7, 1.0, m)]
    return PopulationMinOfNormals(mu, sd, peaks=[PEAK, np.inf], cross_prob=pi)


def test_population_with_hump_and_hurdle_matches_sampling() -> None:
    """CDF at 6 speeds vs 400,000 samples: |F - F_mc| <= 5 sqrt(F (1 - F) / n)."""
    dist = _population()
    n = 400_000
    s = dist.sample(n, np.random.default_rng(0))
    for x in (6.5, 7.5, 8.2, 8.8, 9.2, 9.8):
        f = float(np.exp(dist.logcdf(x)))
        fm = float(np.mean(s <= x))
        assert abs(f - fm) <= 5 * math.sqrt(max(f * (1 - f), 1e-6) / n), (x, f, fm)
        assert f == pytest.approx(1.0 - float(np.exp(dist.logsf(x))), abs=1e-12)
    # the density is the derivative of the CDF
    x, h = np.array([7.0, 8.5, 9.3]), 1e-5
    dens = np.exp(dist.logpdf(x))
    fd = (np.exp(dist.logcdf(x + h)) - np.exp(dist.logcdf(x - h))) / (2 * h)
    np.testing.assert_allclose(dens, fd, rtol=1e-5)
    # the atom at +inf: members where neither mechanism crosses
    atom = float(np.mean(np.isinf(s)))
    assert float(np.exp(dist.logsf(1e3))) == pytest.approx(atom, abs=5 * math.sqrt(
        max(atom, 1e-6) / n))


def test_speed_of_latent() -> None:
    np.testing.assert_allclose(speed_of_latent([-4.0, -1.0, 0.0, 2.0], 10.0),
                               [8.0, 9.0, np.inf, np.inf])
    np.testing.assert_allclose(speed_of_latent([1.5], np.inf), [1.5])


def test_min_of_experts_with_hump_expert_mechanism_probability() -> None:
    """Mechanism probabilities of a min of a hump and a plain expert vs 200,000
    samples of the same experts: |P - P_mc| <= 5 sqrt(P (1 - P) / n) + 0.01 (the
    64-point quadrature of an integrand with a jump)."""
    X, y1 = hump_data(1500, 3)
    rng = np.random.default_rng(4)
    y2 = 9.4 + 0.1 * X[:, 2] + 0.02 * rng.standard_normal(1500)
    model = MinOfExpertsGP(HumpCrossingRegressor(random_state=0), v_max=20.0,
                           random_state=0).fit(X, np.c_[y1, y2], class_names=["a", "b"])
    Xt = hump_data(5, 9)[0]
    P = model.predict_mechanism_proba(Xt)
    mu, sd, peaks, pi = model.expert_latents(Xt)
    n = 200_000
    g = np.random.default_rng(1)
    for i in range(Xt.shape[0]):
        w = mu[i] + sd[i] * g.standard_normal((n, 2))
        v = np.column_stack([speed_of_latent(w[:, k], float(peaks[k])) for k in range(2)])
        v = np.where(g.random((n, 2)) < pi[i], v, np.inf)
        pa = float(np.mean(v[:, 0] < v[:, 1]))
        assert P[i, 0] == pytest.approx(pa, abs=5 * math.sqrt(pa * (1 - pa) / n) + 0.01)
    # the point prediction and the distribution agree on the bulk
    yt = np.minimum(np.where(np.isnan(y1), np.inf, y1), y2)
    assert q2(yt, model.predict(X)) > 0.98


def test_far_left_tail_keeps_precision() -> None:
    """Below 1e-308 the CDF of the min is the sum of the mechanisms' CDFs (log scale):
    a plain normal N(10, 0.1^2) at 6 (z = -40) and a hurdle one; reference
    ln Phi(-40) + ln pi from scipy's log_ndtr."""
    from scipy import special

    d = PopulationMinOfNormals([[10.0, 10.0]], [[0.1, 0.1]], cross_prob=[[1.0, 0.5]])
    ref = float(np.logaddexp(special.log_ndtr(-40.0), special.log_ndtr(-40.0) + np.log(0.5)))
    assert float(d.logcdf(6.0)) == pytest.approx(ref, rel=1e-12)
