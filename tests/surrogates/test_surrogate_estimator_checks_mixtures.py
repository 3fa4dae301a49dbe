"""scikit-learn's generic estimator checks on the estimators over several mechanisms.

``MinOfExpertsGP`` (GP and hump-crossing experts) and ``MixtureOfExpertsGP``; their
per-mechanism regressors are checked in ``test_surrogate_estimator_checks_experts.py``.
Checks expected to fail by design are listed, with the reason, in
``flutterrisk.surrogates._sklearn_checks`` (and reported as xfail by pytest).
"""

from __future__ import annotations

import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from flutterrisk.surrogates import MinOfExpertsGP, MixtureOfExpertsGP
from flutterrisk.surrogates._sklearn_checks import expected_failed_checks
from flutterrisk.surrogates.crossing import HumpCrossingRegressor
from surrogates._estimator_checks import FAST_GP, run_check

ESTIMATORS = [
    MinOfExpertsGP(FAST_GP, random_state=0),
    MixtureOfExpertsGP(FAST_GP, random_state=0),
    MinOfExpertsGP(HumpCrossingRegressor(), random_state=0),
]
DEFAULTS = [
    MinOfExpertsGP(random_state=0),
    MixtureOfExpertsGP(random_state=0),
]


@parametrize_with_checks(ESTIMATORS, expected_failed_checks=expected_failed_checks)
def test_sklearn_contract(estimator, check):
    run_check(estimator, check)


@pytest.mark.slow
@parametrize_with_checks(DEFAULTS, expected_failed_checks=expected_failed_checks)
def test_sklearn_contract_default_configuration(estimator, check):
    run_check(estimator, check)


@pytest.mark.parametrize("est", ESTIMATORS + DEFAULTS, ids=lambda e: type(e).__name__)
def test_expected_failures_are_explained(est):
    for name, why in expected_failed_checks(est).items():
        assert name.startswith("check_") and len(why) > 20
