"""scikit-learn's generic estimator checks on the surrogate estimators.

Checks expected to fail by design are listed, with the reason, in
``flutterrisk.surrogates._sklearn_checks`` (and reported as xfail by pytest).
"""

from __future__ import annotations

import warnings

import pytest
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.utils.estimator_checks import parametrize_with_checks

from flutterrisk.surrogates import (
    FlutterGPRegressor,
    MinOfExpertsGP,
    MixtureOfExpertsGP,
    OutOfDomainWarning,
)
from flutterrisk.surrogates._sklearn_checks import expected_failed_checks
from flutterrisk.surrogates.crossing import HumpCrossingRegressor
from flutterrisk.surrogates.linear import LinearFlutterRegressor

# Fixed kernel hyper-parameters keep the ~50 checks x 4 estimators fast (the
# marginal-likelihood optimisation is scikit-learn's own); the default, optimised
# configurations run the same checks in the slow suite.
_FIXED = RBF(1.0, "fixed") + WhiteKernel(1e-3, "fixed")
_FAST_GP = FlutterGPRegressor(kernel=_FIXED, random_state=0)
ESTIMATORS = [
    _FAST_GP,
    FlutterGPRegressor(kernel=_FIXED, reduction="pls", n_components=1, random_state=0),
    MinOfExpertsGP(_FAST_GP, random_state=0),
    MixtureOfExpertsGP(_FAST_GP, random_state=0),
    LinearFlutterRegressor(),
    HumpCrossingRegressor(random_state=0),
    MinOfExpertsGP(HumpCrossingRegressor(), random_state=0),
]
DEFAULTS = [
    FlutterGPRegressor(random_state=0),
    FlutterGPRegressor(reduction="active_subspace", n_components=1, random_state=0),
    MinOfExpertsGP(random_state=0),
    MixtureOfExpertsGP(random_state=0),
]


def _run(estimator, check):
    with warnings.catch_warnings():
        # the checks predict on inputs outside the fitted box on purpose
        warnings.simplefilter("ignore", OutOfDomainWarning)
        check(estimator)


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=expected_failed_checks)
def test_sklearn_contract(estimator, check):
    _run(estimator, check)


@pytest.mark.slow
@parametrize_with_checks(DEFAULTS, expected_failed_checks=expected_failed_checks)
def test_sklearn_contract_default_configuration(estimator, check):
    _run(estimator, check)


@pytest.mark.parametrize("est", ESTIMATORS + DEFAULTS, ids=lambda e: type(e).__name__)
def test_expected_failures_are_explained(est):
    for name, why in expected_failed_checks(est).items():
        assert name.startswith("check_") and len(why) > 20
