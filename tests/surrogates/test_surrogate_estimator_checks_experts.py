"""scikit-learn's generic estimator checks on the per-mechanism regressors.

``FlutterGPRegressor``, ``LinearFlutterRegressor`` and ``HumpCrossingRegressor`` (one
mechanism's flutter speed); the estimators over several mechanisms are checked in
``test_surrogate_estimator_checks_mixtures.py``. Checks expected to fail by design are
listed, with the reason, in ``flutterrisk.surrogates._sklearn_checks`` (and reported as
xfail by pytest).
"""

from __future__ import annotations

import pytest
from sklearn.utils.estimator_checks import parametrize_with_checks

from flutterrisk.surrogates import FlutterGPRegressor
from flutterrisk.surrogates._sklearn_checks import expected_failed_checks
from flutterrisk.surrogates.crossing import HumpCrossingRegressor
from flutterrisk.surrogates.linear import LinearFlutterRegressor
from surrogates._estimator_checks import FAST_GP, FIXED_KERNEL, run_check

ESTIMATORS = [
    FAST_GP,
    FlutterGPRegressor(kernel=FIXED_KERNEL, reduction="pls", n_components=1, random_state=0),
    LinearFlutterRegressor(),
    HumpCrossingRegressor(random_state=0),
]
DEFAULTS = [
    FlutterGPRegressor(random_state=0),
    FlutterGPRegressor(reduction="active_subspace", n_components=1, random_state=0),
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
