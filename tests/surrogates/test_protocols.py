"""The predictive-distribution protocol (issue 26): every surrogate estimator meets it,
and :func:`~flutterrisk.reliability.distributions.predictive_mean_std` (the one dispatch
the consumers use) gives what the estimator's own ``predict(X, return_std=True)`` gives."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.linear_model import LinearRegression

from flutterrisk.errors import InputError
from flutterrisk.reliability.distributions import (
    FlutterSpeedDistribution,
    PointPredictor,
    PredictiveModel,
    SpeedSurrogate,
    from_predictive,
    predictive_mean_std,
)
from flutterrisk.surrogates import (
    FlutterGPRegressor,
    MinOfExpertsGP,
    MixtureOfExpertsGP,
    OutOfDomainWarning,
)
from flutterrisk.surrogates.crossing import HumpCrossingRegressor
from flutterrisk.surrogates.damage import DamageRatioGP
from flutterrisk.surrogates.linear import LinearFlutterRegressor
from flutterrisk.surrogates.protocols import ExpertsModel, MechanismClassifier

_FIXED = RBF(1.0, "fixed") + WhiteKernel(1e-3, "fixed")


def _speed_data() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    X = rng.normal(size=(40, 2))
    mech = np.where(X[:, 0] > 0, "bending-torsion", "fin-rudder")
    y = 100.0 + 5.0 * X[:, 0] - 3.0 * X[:, 1] + rng.normal(0, 0.5, 40)
    return X, y, mech


SPEED = {
    "FlutterGPRegressor": lambda: FlutterGPRegressor(kernel=_FIXED, random_state=0),
    "LinearFlutterRegressor": LinearFlutterRegressor,
    "HumpCrossingRegressor": lambda: HumpCrossingRegressor(random_state=0),
    "MinOfExpertsGP": lambda: MinOfExpertsGP(FlutterGPRegressor(kernel=_FIXED,
                                                                random_state=0),
                                             random_state=0),
    "MixtureOfExpertsGP": lambda: MixtureOfExpertsGP(FlutterGPRegressor(kernel=_FIXED,
                                                                        random_state=0),
                                                     random_state=0),
}


def _fit(name: str):
    X, y, mech = _speed_data()
    est = SPEED[name]()
    if name == "MinOfExpertsGP":  # one speed column per mechanism class
        return est.fit(X, np.column_stack([y, y + 4.0 * X[:, 1]]),
                       ["bending-torsion", "fin-rudder"]), X
    if name == "MixtureOfExpertsGP":  # the critical speed and its mechanism
        return est.fit(X, y, mech), X
    return est.fit(X, y), X


@pytest.mark.parametrize("name", sorted(SPEED))
def test_every_speed_estimator_meets_the_protocol(name: str) -> None:
    est, X = _fit(name)
    assert isinstance(est, SpeedSurrogate) and isinstance(est, PredictiveModel)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OutOfDomainWarning)
        m, s = predictive_mean_std(est, X[:7])
        m_ref, s_ref = est.predict(X[:7], return_std=True)
        dist = est.predictive_distribution(X[:7])
    # the same numbers (one code path), as float arrays
    assert m.dtype == np.float64 and s.dtype == np.float64
    np.testing.assert_array_equal(m, m_ref)
    np.testing.assert_array_equal(s, s_ref)
    assert isinstance(dist, FlutterSpeedDistribution)
    experts = name in ("MinOfExpertsGP", "MixtureOfExpertsGP")
    assert isinstance(est, MechanismClassifier) is experts
    assert isinstance(est, ExpertsModel) is experts


def test_damage_ratio_gp_meets_the_protocol() -> None:
    rng = np.random.default_rng(1)
    X = np.column_stack([rng.integers(1, 4, 60), rng.random(60), rng.random(60),
                         0.99 * rng.random(60), rng.random(60)])
    y = 1 - 0.01 * X[:, 3] + rng.normal(0, 2e-4, 60)
    est = DamageRatioGP(n_zones=3).fit(X, y)
    assert isinstance(est, PredictiveModel) and isinstance(est, PointPredictor)
    m, s = predictive_mean_std(est, X[:5])
    m_ref, s_ref = est.predict(X[:5], return_std=True)
    np.testing.assert_array_equal(m, m_ref)
    np.testing.assert_array_equal(s, s_ref)


def test_shipped_artifact_meets_the_protocol() -> None:
    from flutterrisk.surrogates.artifact import load_surrogate

    root = Path(__file__).resolve().parents[2] / "surrogates" / "tail2"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        art = load_surrogate(root)
    assert isinstance(art.model, SpeedSurrogate) and isinstance(art.model, ExpertsModel)


def test_a_bare_scikit_learn_regressor_goes_through_predict() -> None:
    X, y, _ = _speed_data()
    gp = GaussianProcessRegressor().fit(X, y)
    assert not isinstance(gp, PredictiveModel) and isinstance(gp, PointPredictor)
    m, s = predictive_mean_std(gp, X[:3])
    m_ref, s_ref = gp.predict(X[:3], return_std=True)
    np.testing.assert_array_equal(m, m_ref)
    np.testing.assert_array_equal(s, s_ref)
    # a point predictor without return_std: the TypeError of its predict
    with pytest.raises(TypeError):
        predictive_mean_std(LinearRegression().fit(X, y), X[:3])
    with pytest.raises(InputError, match="predictor must provide"):
        predictive_mean_std(object(), X[:3])
    with pytest.raises(InputError, match="predictor must provide"):
        from_predictive(object(), X[:3])
