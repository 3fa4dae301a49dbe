"""What the two files of scikit-learn's estimator checks share (issue 26 split them).

The checks of the per-mechanism regressors (``test_surrogate_estimator_checks_experts``)
and of the multi-mechanism estimators (``test_surrogate_estimator_checks_mixtures``) ran
as one file of 375 tests; ``make test`` schedules whole files per xdist worker
(``--dist loadfile``), so that file ran on one worker. Split by concept, the two halves
take about the same time (8-10 s each, serial, measured with ``--durations=0``).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

from sklearn.base import BaseEstimator
from sklearn.gaussian_process.kernels import RBF, WhiteKernel

from flutterrisk.surrogates import FlutterGPRegressor, OutOfDomainWarning

# Fixed kernel hyper-parameters keep the ~50 checks x 7 estimators fast (the
# marginal-likelihood optimisation is scikit-learn's own); the default, optimised
# configurations run the same checks in the slow suite.
FIXED_KERNEL = RBF(1.0, "fixed") + WhiteKernel(1e-3, "fixed")
FAST_GP = FlutterGPRegressor(kernel=FIXED_KERNEL, random_state=0)


def run_check(estimator: BaseEstimator, check: Callable[[BaseEstimator], None]) -> None:
    """Run one scikit-learn check, without the out-of-domain warnings it provokes."""
    with warnings.catch_warnings():
        # the checks predict on inputs outside the fitted box on purpose
        warnings.simplefilter("ignore", OutOfDomainWarning)
        check(estimator)
