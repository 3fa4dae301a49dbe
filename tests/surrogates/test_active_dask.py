"""Active learning (AK-MCS) with the limit state evaluated on a Dask cluster.

``RowLimitState`` maps a one-point limit state over the rows of each call; on a
LocalCluster of 2 processes, one of which is killed by the first point it evaluates,
the result is the serial one (same DOE, same POF): the lost point is computed again.
The POF of the linear limit state is Phi(-beta) (closed form).
"""

from __future__ import annotations

import numpy as np
import pytest
from dask import distributed
from scipy.stats import norm

from _dask_helpers import DieOnce, LinearPoint, local_cluster
from flutterrisk.errors import InputError
from flutterrisk.surrogates.active import RowLimitState, estimate_pof


def test_active_learning_on_dask_equals_serial(tmp_path) -> None:
    kw = dict(random_state=4, n_candidates=2000, max_candidates=20_000, target_cov=0.2,
              max_calls=40)
    serial = estimate_pof(RowLimitState(LinearPoint(2.0)), 2, **kw)
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        point = DieOnce(LinearPoint(2.0), tmp_path / "died")
        dist = estimate_pof(RowLimitState(point, scheduler=client), 2, **kw)
    assert (tmp_path / "died").exists()
    np.testing.assert_array_equal(dist.doe, serial.doe)
    np.testing.assert_array_equal(dist.doe_values, serial.doe_values)
    assert dist.pof == serial.pof and dist.n_calls == serial.n_calls
    # and it is the right answer: Phi(-2) = 0.02275, within 3 reported c.o.v.
    assert abs(serial.pof - norm.cdf(-2.0)) < 3 * serial.cov * norm.cdf(-2.0)


def test_row_limit_state_local_workers_and_errors() -> None:
    u = np.random.default_rng(0).standard_normal((5, 3))
    g = RowLimitState(LinearPoint(1.0), workers=2)(u)
    np.testing.assert_allclose(g, 1.0 - u.sum(axis=1) / np.sqrt(3), rtol=1e-15)
    with pytest.raises(InputError, match="workers"):
        RowLimitState(LinearPoint(1.0), workers=0)
    with pytest.raises(InputError, match="callable"):
        RowLimitState(3.0)  # type: ignore[arg-type]
