"""Min of experts and mixture of experts on a synthetic two-mechanism store (known truth)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import special, stats

from conftest import CLASSES, make_store, truth
from flutterrisk.errors import InputError
from flutterrisk.reliability.distributions import NormalMixture, from_predictive
from flutterrisk.surrogates import (
    FlutterGPRegressor,
    MinOfExpertsGP,
    MixtureOfExpertsGP,
    OutOfDomainWarning,
    PopulationMinOfNormals,
)
from flutterrisk.surrogates.data import from_store


@pytest.fixture(scope="module")
def fitted(train_store):
    td = from_store(train_store)
    Y, names = td.require_class_speeds()
    moe_min = MinOfExpertsGP(random_state=0).fit(td.X, Y, class_names=names)
    moe_mix = MixtureOfExpertsGP(random_state=0).fit(td.X, td.y, mechanism=td.mechanism)
    single = FlutterGPRegressor(random_state=0).fit(td.X, td.y)
    return {"min": moe_min, "mix": moe_mix, "single": single}


@pytest.fixture(scope="module")
def held_out(test_store):
    td = from_store(test_store)
    return td.X, td.y, td.mechanism


def _quiet(f, *a, **k):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutOfDomainWarning)
        return f(*a, **k)


@pytest.mark.parametrize(("name", "min_acc"), [("min", 0.98), ("mix", 0.93)])
def test_mechanism_accuracy(fitted, held_out, name, min_acc):
    X, _, mech = held_out
    pred = _quiet(fitted[name].predict_mechanism, X)
    assert np.mean(pred == mech) >= min_acc


def test_min_of_experts_keeps_the_narrow_peak(fitted, held_out):
    """KS distance of the predicted population CDF to the true one (2000 held-out runs).

    The true flutter speeds of the held-out variants are known exactly; the
    surrogate's population distribution is the min-of-experts mixture over them.
    """
    X, y, _ = held_out
    dmin = _quiet(fitted["min"].predictive_distribution, X)
    grid = np.linspace(y.min(), y.max(), 400)
    ecdf = np.searchsorted(np.sort(y), grid, side="right") / y.size
    ks_min = np.max(np.abs(np.asarray(dmin.cdf(grid)) - ecdf))
    assert ks_min < 0.03
    # RMSE per mechanism on the runs of that mechanism
    p = _quiet(fitted["min"].predict, X)
    assert np.sqrt(np.mean((p - y) ** 2)) < 0.004


def test_single_gp_smears_the_switch_more_than_the_experts(fitted, held_out):
    X, y, _ = held_out
    v1, v2 = truth(X)
    near = np.abs(v1 - v2) < 0.01  # the kink of min(V1, V2)
    assert near.sum() > 30
    err = {k: np.sqrt(np.mean((_quiet(fitted[k].predict, X[near]) - y[near]) ** 2))
           for k in ("single", "min")}
    assert err["min"] < 0.5 * err["single"]


def test_mechanism_probability_closed_form(fitted, held_out):
    """For two experts P(V1 < V2) = Phi((mu2 - mu1) / sqrt(s1^2 + s2^2))."""
    X = held_out[0][:200]
    m = fitted["min"]
    mu, sd = _quiet(m.expert_predictions, X)
    P = _quiet(m.predict_mechanism_proba, X)
    ref = special.ndtr((mu[:, 1] - mu[:, 0]) / np.hypot(sd[:, 0], sd[:, 1]))
    np.testing.assert_allclose(P[:, 0], ref, atol=1e-6)
    np.testing.assert_allclose(P.sum(axis=1), 1.0, rtol=1e-12)


def test_predictive_distributions_are_accepted_by_reliability(fitted, held_out):
    X = held_out[0][:300]
    dmin = _quiet(fitted["min"].predictive_distribution, X)
    assert isinstance(dmin, PopulationMinOfNormals)
    dmix = _quiet(fitted["mix"].predictive_distribution, X)
    assert isinstance(dmix, NormalMixture)
    for est in fitted.values():
        d = _quiet(from_predictive, est, X)
        assert isinstance(d, NormalMixture) and d.means.size == 300
    # moments of the exact min distribution = moments of the Clark-moment mixture
    dfp = _quiet(from_predictive, fitted["min"], X)
    assert dmin.mean == pytest.approx(dfp.mean, rel=1e-9)
    assert dmin.std == pytest.approx(dfp.std, rel=1e-6)


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_censored_class_speed_enters_as_censored():
    """Rudder crossings above v_max are NaN in class_flutter_speed (censored)."""
    ds = make_store(160, seed=4, v_max=1.085)
    td = from_store(ds)
    Y, names = td.require_class_speeds()
    assert 0.2 < np.isnan(Y[:, 1]).mean() < 0.8
    m = MinOfExpertsGP(v_max=td.v_max, random_state=0).fit(td.X, Y, class_names=names)
    Xt = np.random.default_rng(9).standard_normal((1000, td.X.shape[1])) * 0.8
    v1, v2 = truth(Xt)
    mu, _ = m.expert_predictions(Xt)
    # the rudder expert learned V2 > v_max where it is (not a truncated fit)
    hi = v2 > td.v_max + 0.005
    assert np.mean(mu[hi, 1] > td.v_max) > 0.95
    assert np.mean(m.predict_mechanism(Xt) == np.where(v1 < v2, *CLASSES)) > 0.97
    with pytest.raises(InputError, match="v_max"):
        MinOfExpertsGP().fit(td.X, Y)


def test_class_that_never_flutters_is_an_error():
    ds = make_store(40, seed=4, v_max=1.0)
    td = from_store(ds)
    Y, names = td.require_class_speeds()
    with pytest.raises(InputError, match="'rudder' never flutters below v_max"):
        MinOfExpertsGP(v_max=1.0).fit(td.X, Y, class_names=names)


def test_mixture_from_class_speeds_matches_labels(train_store, held_out):
    td = from_store(train_store)
    Y, names = td.require_class_speeds()
    m = MixtureOfExpertsGP(random_state=0).fit(td.X, Y, class_names=names)
    assert list(m.classes_) == list(CLASSES)
    X, _, mech = held_out
    assert np.mean(_quiet(m.predict_mechanism, X) == mech) > 0.93


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"class_names": ["a"]}, "class_names has 1 entries"),
        ({"class_names": ["a", "a"]}, "distinct"),
    ],
)
def test_bad_class_names(train_store, kwargs, match):
    td = from_store(train_store)
    Y, _ = td.require_class_speeds()
    with pytest.raises(InputError, match=match):
        MinOfExpertsGP().fit(td.X, Y, **kwargs)


def test_mixture_bad_labels(train_store):
    td = from_store(train_store)
    lab = td.mechanism.copy()
    lab[0] = ""
    with pytest.raises(InputError, match="empty mechanism label"):
        MixtureOfExpertsGP().fit(td.X, td.y, mechanism=lab)
    with pytest.raises(InputError, match="only with a 1-D y"):
        MixtureOfExpertsGP().fit(td.X, td.class_speeds, mechanism=td.mechanism)


def test_predictive_tail_is_consistent_with_sampling(fitted, held_out):
    """CDF of the min-of-experts population vs its own samples (KS test, 20000 draws)."""
    d = _quiet(fitted["min"].predictive_distribution, held_out[0][:500])
    s = d.sample(20000, np.random.default_rng(0))
    res = stats.kstest(s, lambda x: np.asarray(d.cdf(x)))
    assert res.pvalue > 1e-3
