"""The life Monte Carlo on a Dask cluster: a worker killed mid-batch changes nothing.

The chunks are seeded by their stream blocks, so a chunk computed again on another
worker gives the same numbers: the result equals the serial one bit for bit.
"""

from __future__ import annotations

import numpy as np
from dask import distributed

from _dask_helpers import DyingRuleOfMixtures, local_cluster
from flutterrisk.life import LifeConfig, RuleOfMixturesModel, simulate_lives


def test_life_mc_survives_a_killed_worker(tmp_path) -> None:
    cfg = LifeConfig()
    ref = simulate_lives(cfg, 8000, rng=11, chunk_size=1000, model=RuleOfMixturesModel(),
                         engine="numpy")
    dying = DyingRuleOfMixtures(marker=str(tmp_path / "died"))
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        got = simulate_lives(cfg, 8000, rng=11, chunk_size=1000, model=dying,
                             engine="numpy", scheduler=client)
    assert (tmp_path / "died").exists()  # the first chunk to run killed its worker
    for v in ("pof", "pof_se", "damages", "detections", "time_below", "p_below"):
        np.testing.assert_array_equal(got[v].values, ref[v].values)
