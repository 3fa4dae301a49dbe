"""The tested aircraft without and with a ground-vibration test (GVT) through the
surrogate inside the fleet model (:mod:`flutterrisk.bayes.tested_aircraft`).

Fast tests on the cheap toy of ``_surrogate_toy.py`` (3 standard-normal features, a min
of two GP experts, three natural frequencies with known closed forms): the truth is a
known aircraft ``x_true``, its flutter speed ``min(V_1, V_2)(x_true)`` and its
frequencies ``f_k(x_true)`` are the closed forms of the toy (not the GPs), the GVT
measures them with 1 % error (seeded), the flight test measures ``Y V_true / v_ref``
with 1 % error at a known ``Y``.

Why the GVT must narrow the interval here: the toy's ``V_1 = 1 + 0.08 x0 + 0.04 x1``
(the critical mechanism at ``x_true``) reads ``x0`` and ``x1``; ``f_1`` varies by 3 %
per unit ``x0`` and ``f_2`` by 2 % per unit ``x1`` against 1 % measurement error, so
the GVT pins ``x0`` to about 0.4 and ``x1`` to about 0.5 prior sd, while the flight test
alone (``Y`` with a 10 % prior sd) hardly informs ``V``.

The truth lies inside a 90 % interval with probability 0.9 per run for a calibrated
posterior (over repeated measurement errors), so a single seeded check can fail by
chance (about 10 % per interval and seed); the seeds are fixed here (measurement
``default_rng(3)``, NUTS seed 5), and the coverage over repeated measurements is the
slow test's.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import stats

from bayes._surrogate_toy import frequencies, make_toy, speeds
from flutterrisk.bayes import tested_aircraft as ta  # (its names start with 'test')
from flutterrisk.bayes.data import FlightTest
from flutterrisk.errors import InputError
from flutterrisk.virtual_tests.gvt import GroundVibrationTest, measure_frequencies

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                                        "ignore::RuntimeWarning")

X_TRUE = np.array([-0.9, 0.6, 0.3])
Y_TRUE = 0.93
PRIOR_Y = (0.9, 0.09)


@pytest.fixture(scope="module")
def toy():
    return make_toy()


def _gvt(seed: int) -> GroundVibrationTest:
    true = frequencies(X_TRUE[None, :])[0]
    meas, sd = measure_frequencies(true, 0.01, np.random.default_rng(seed))
    return GroundVibrationTest((1, 2, 3), tuple(meas), tuple(sd), 0.01, tuple(true),
                               float(speeds(X_TRUE[None, :]).min()), "fin", X_TRUE,
                               source="toy closed form")


def _run(toy, seed: int, nuts_seed: int, draws: int = 250,  # type: ignore[no-untyped-def]
         **kw):
    from flutterrisk.bayes.surrogate_model import FeaturePrior

    gvt = _gvt(seed)
    freq = {f"mode_{i + 1}": g for i, g in enumerate(toy.frequency.values())}
    prior = FeaturePrior(np.zeros(3), np.ones(3))
    # v_ref: the model's population mean (the same 300 prior draws, population seed 0);
    # the flight test of Y V_true / v_ref is made with it
    from flutterrisk.bayes.surrogate_model import _SurrogateExpr

    v_ref = float(_SurrogateExpr(toy.min_of_experts, {}, prior, None).population(300, 0)[0]
                  .mean)
    eps = float(np.random.default_rng(seed + 100).standard_normal())
    xm = Y_TRUE * gvt.flutter_speed / v_ref * (1 + 0.01 * eps)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ta.tested_aircraft_posterior(
            toy.min_of_experts, [FlightTest(0, 0, xm)], y_mean=PRIOR_Y[0], y_std=PRIOR_Y[1],
            gvt=gvt, frequency_surrogates=freq, feature_prior=prior, n_population=300,
            draws=draws, tune=draws, chains=2, seed=nuts_seed, **kw)


@pytest.fixture(scope="module")
def result(toy):  # type: ignore[no-untyped-def]
    return _run(toy, 3, 5)


@pytest.mark.pymc
def test_gvt_narrows_and_covers_the_truth(result) -> None:  # type: ignore[no-untyped-def]
    """Fixed seeds (module docstring): the GVT's interval is narrower than the flight
    test's (expected about half: x0, x1 pinned to ~0.45 prior sd), both contain the
    truth, and both runs converged (r_hat <= 1.05, bulk ESS >= 100, no divergences;
    ESS 100 puts the MCSE of a 5 % quantile at 0.022 in probability)."""
    ft, gv = result.fits
    v = result.truth["flutter_speed"]
    assert gv.flutter_speed["width"] < 0.8 * ft.flutter_speed["width"], result.to_dict()
    for f in result.fits:
        assert f.flutter_speed["ci_low"] <= v <= f.flutter_speed["ci_high"], f.to_dict()
        d = f.diagnostics
        assert d.divergences == 0 and d.max_rhat <= 1.05 and d.min_ess_bulk >= 100, d
    assert result.truth["inside"] == {"flight tests": True, "flight tests + GVT": True}
    assert result.narrowing == pytest.approx(gv.flutter_speed["width"]
                                             / ft.flutter_speed["width"])


@pytest.mark.pymc
def test_flight_test_only_agrees_with_exact_quadrature(result) -> None:  # type: ignore[no-untyped-def]
    """Without the GVT the aircraft's V is a population member a priori. The NUTS median
    of V against (a) the importance-sampling check over 20,000 fresh prior draws (the
    continuous prior the model samples) within 4 combined MCSE of a median (MCSE ~ sd
    sqrt(pi / 2 / ESS)), and (b) the exact 2-D quadrature on the model's 300-member
    population, which adds that population's sampling error (~1.25 sd / sqrt(300)); the
    Rao-Blackwellised posterior mean POF (computed on that same population) within 4 of
    its MCSE of the quadrature's mean (4: several quantities, two airspeed cases)."""
    ft = result.fits[0]
    ex = result.exact
    ess = ft.diagnostics.min_ess_bulk
    sd = ft.flutter_speed["sd"]
    se_med = sd * math.sqrt(math.pi / 2 / ess)
    im = ex["flutter_speed_importance"]
    se_is = im["sd"] * math.sqrt(math.pi / 2 / im["ess"])
    assert im["ess"] > 1000 and im["n"] == 20_000
    assert abs(ft.flutter_speed["median"] - im["median"]) < 4 * math.hypot(se_med, se_is)
    se_pop = 1.25 * sd / math.sqrt(300)
    assert abs(ft.flutter_speed["median"] - ex["flutter_speed"]["median"]) < 4 * math.hypot(
        se_med, se_pop)
    for k, p in ex["pof"].items():
        assert p["z_mcse"] is not None and abs(p["z_mcse"]) < 4, (k, p)
        assert ft.pof[k]["rel_mcse"] < 0.1, ft.pof[k]


@pytest.mark.pymc
def test_prior_is_the_population(result, toy) -> None:  # type: ignore[no-untyped-def]
    """The prior summary is the surrogate's population (the model's 300 prior draws):
    its median against the median of a fresh 20,000-member sample of the toy's
    population (independent draws: the two differ by the population's sampling error,
    sd ~ 1.25 sd_V / sqrt(300) for a median)."""
    rng = np.random.default_rng(11)
    X = rng.standard_normal((20_000, 3))
    v = toy.min_of_experts.predictive_distribution(X).sample(20_000, rng)
    sd = float(np.std(v))
    assert result.prior["median"] == pytest.approx(float(np.median(v)),
                                                   abs=4 * 1.25 * sd / math.sqrt(300))


@pytest.mark.pymc
def test_to_dict_is_json(result) -> None:  # type: ignore[no-untyped-def]
    import json

    doc = json.loads(json.dumps(result.to_dict()))
    assert [f["label"] for f in doc["fits"]] == ["flight tests", "flight tests + GVT"]
    assert doc["truth"]["modes"] == [1, 2, 3]


@pytest.mark.pymc
def test_frequency_tests_and_bad_input(toy) -> None:  # type: ignore[no-untyped-def]
    ft = ta.frequency_tests(_gvt(0), 0, 2)
    assert [t.quantity for t in ft] == ["mode_1", "mode_2", "mode_3"]
    assert all(t.aircraft == 2 and t.sd > 0 for t in ft)
    with pytest.raises(InputError, match="modes, measured_hz and sd_hz"):
        ta.frequency_tests(object(), 0, 0)
    with pytest.raises(InputError, match="needs frequency_surrogates"):
        ta.tested_aircraft_posterior(toy.min_of_experts, [FlightTest(0, 0, 1.0)], y_mean=0.9,
                                  y_std=0.09, gvt=_gvt(0))
    with pytest.raises(InputError, match="FlightTest objects of fleet 0"):
        ta.tested_aircraft_posterior(toy.min_of_experts, [FlightTest(1, 0, 1.0)], y_mean=0.9,
                                  y_std=0.09)
    with pytest.raises(InputError, match="aircraft 1 has no flight test"):
        ta.tested_aircraft_posterior(toy.min_of_experts, [FlightTest(0, 0, 1.0)], y_mean=0.9,
                                     y_std=0.09, aircraft=1)
    with pytest.raises(InputError, match="ci must be in"):
        ta.tested_aircraft_posterior(toy.min_of_experts, [], y_mean=0.9, y_std=0.09, ci=1.5)


def test_measure_frequencies() -> None:
    """Reproducible from the generator; relative error sd as given."""
    a = measure_frequencies([5.0, 18.0], 0.01, np.random.default_rng(1))
    b = measure_frequencies([5.0, 18.0], 0.01, np.random.default_rng(1))
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(a[1], 0.01 * a[0])
    m, _ = measure_frequencies(np.full(4000, 10.0), 0.01, np.random.default_rng(2))
    # sd of (m / 10 - 1) is 0.01; its sampling sd at n = 4000 is 0.01 / sqrt(8000)
    assert np.std(m / 10 - 1, ddof=1) == pytest.approx(0.01, abs=4 * 0.01 / math.sqrt(8000))
    for bad, msg in (([5.0, -1.0], "finite values > 0"), ([5.0], "rel_error")):
        with pytest.raises(InputError, match=msg):
            measure_frequencies(bad, 0.01 if msg != "rel_error" else 1.5,
                                np.random.default_rng(0))


@pytest.mark.pymc
@pytest.mark.slow
def test_coverage_over_repeated_measurements(toy) -> None:  # type: ignore[no-untyped-def]
    """Coverage of the 90 % interval with the GVT over 20 independent measurement sets
    (GVT and flight-test errors; truth fixed): the count inside is Binomial(20, 0.9)
    for a calibrated posterior; 15 or more (P = 0.989 under Binomial(20, 0.9)) must be
    inside. (The GP surrogates' own errors are part of what is checked.)"""
    inside = 0
    for r in range(20):
        res = _run(toy, 1000 + r, r, draws=250)
        inside += bool(res.truth["inside"]["flight tests + GVT"])
    assert inside >= 15, inside
    assert stats.binom(20, 0.9).cdf(14) < 0.012


# 15 s; the default suite keeps the GVT-narrows-and-covers test on the same toy
@pytest.mark.pymc
@pytest.mark.slow
def test_gvt_run_alone(toy) -> None:  # type: ignore[no-untyped-def]
    """``sample_without_gvt=False``: one NUTS run (with the GVT); the flight-tests-only
    posterior is the quadrature and the importance-sampling check, and the narrowing is
    measured against the latter (same seeds as the module fixture: the GVT run is the
    same model, so its interval is as narrow, < 0.8 of the flight-test one)."""
    res = _run(toy, 3, 5, draws=200, sample_without_gvt=False)
    assert [f.label for f in res.fits] == ["flight tests + GVT"]
    im = res.exact["flutter_speed_importance"]
    assert res.narrowing == pytest.approx(res.fits[0].flutter_speed["width"] / im["width"])
    assert res.narrowing < 0.8
    assert "nuts_mean" not in res.exact["pof"]["flaps_retracted"]
    assert list(res.truth["inside"]) == ["flight tests + GVT"]


@pytest.mark.pymc
def test_gvt_figure(result, tmp_path) -> None:  # type: ignore[no-untyped-def]
    """The figure function writes the PNG; its density panel has the prior, both NUTS
    posteriors and the quadrature curve, and the truth line sits at the truth."""
    from flutterrisk.bayes.figures import plot_tested_aircraft

    f = tmp_path / "gvt.png"
    fig = plot_tested_aircraft(result, f)
    assert f.stat().st_size > 10_000
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    assert sum(lab.startswith("posterior") for lab in labels) == 3
    truth = next(ln for ln in ax.get_lines() if ln.get_label().startswith("truth"))
    assert truth.get_xdata()[0] == pytest.approx(result.truth["flutter_speed"])
