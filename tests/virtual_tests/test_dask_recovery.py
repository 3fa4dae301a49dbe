"""``sample_virtual_tests`` on a Dask cluster survives a worker killed mid-batch.

A LocalCluster of 2 worker processes (1 thread each) runs 40 toy runs (0.1 s each);
once the first store part is on disk, a worker process is SIGKILLed. The nanny starts
a new one, the scheduler hands the dead worker's tasks to the living worker, and the
store must hold every run exactly once with the values of a serial run, readable by
``load_store``.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest
from _toy import ToyEvaluator, expected_speed
from dask import distributed

from _dask_helpers import DieAlwaysAt, DieOnce, kill_a_worker_when, local_cluster, worker_pids
from flutterrisk.virtual_tests.runner import map_rows, run_batch
from flutterrisk.virtual_tests.sample import sample_virtual_tests
from flutterrisk.virtual_tests.store import load_store


@pytest.fixture(scope="module")
def client():
    with local_cluster(2) as cluster, distributed.Client(cluster) as c:
        yield c


def _parts(folder) -> int:
    return len(list(folder.glob("part-*.nc"))) if folder.is_dir() else 0


def test_worker_killed_mid_batch_loses_and_duplicates_nothing(client, tmp_path) -> None:
    n = 40
    out = tmp_path / "runs.nc"
    before = worker_pids(client)
    seen: list[int] = []

    def first_part_written() -> bool:
        k = _parts(out)
        seen.append(k)
        return k >= 1

    killer = kill_a_worker_when(client, first_part_written)
    ds = sample_virtual_tests(n=n, out=out, seed=6, chunk_size=4, progress=False,
                              scheduler=client, evaluator=ToyEvaluator(seed=6, delay=0.1))
    t_end = time.monotonic()
    killer.join(timeout=5)
    assert killer.killed in before.values()  # a worker process was killed ...
    assert killer.when is not None and killer.when < t_end  # ... while the batch ran,
    assert seen[-1] * 4 < n  # with at most a few parts of 4 runs on disk
    stored = load_store(out)
    np.testing.assert_array_equal(stored["run"].values, np.arange(n))  # none lost/twice
    assert (stored["status"].values.astype(str) == "ok").all()
    ref = [expected_speed(6, i) for i in range(n)]
    np.testing.assert_array_equal(stored["flutter_speed"].values, ref)
    np.testing.assert_array_equal(ds["flutter_speed"].values, ref)
    # the nanny replaced the dead process
    distributed.wait([client.submit(os.getpid, pure=False)])
    assert killer.killed not in worker_pids(client).values()


def test_task_that_kills_its_worker_is_run_again(client, tmp_path) -> None:
    """Deterministic variant: the first run to start kills its own worker process."""
    ev = DieOnce(ToyEvaluator(seed=3), tmp_path / "died")
    res = run_batch(ev, range(12), 3, scheduler=client, progress=False)
    assert (tmp_path / "died").exists()
    assert sorted(r.index for r in res) == list(range(12))
    assert all(r.status == "ok" for r in res)
    assert [r.flutter_speed for r in sorted(res, key=lambda r: r.index)] == \
        [expected_speed(3, i) for i in range(12)]


def test_map_rows_backends_agree(client, tmp_path) -> None:
    rows = list(range(9))
    ref = map_rows(abs, [-r for r in rows])
    assert map_rows(abs, [-r for r in rows], scheduler=client) == ref
    assert map_rows(abs, [-r for r in rows], workers=2) == ref
    died = map_rows(DieOnce(abs, tmp_path / "m"), [-r for r in rows], scheduler=client)
    assert died == ref


def test_run_that_keeps_killing_workers_is_stored_as_failed(tmp_path) -> None:
    """allowed-failures = 0: the scheduler gives up on the run at the first death; it is
    kept as a failed run naming the reason, every other run is stored once. (A run
    queued on the dying worker counts the death too: with 0 allowed failures it may
    fail alongside, also as KilledWorker; with Dask's default of 3 it would not.)"""
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            local_cluster(2) as cluster, distributed.Client(cluster) as c:
        ds = sample_virtual_tests(n=10, out=tmp_path / "r.nc", seed=2, chunk_size=4,
                                  progress=False, scheduler=c,
                                  evaluator=_Named(DieAlwaysAt(ToyEvaluator(seed=2), 7)))
    stored = load_store(tmp_path / "r.nc")
    np.testing.assert_array_equal(stored["run"].values, np.arange(10))
    status = stored["status"].values.astype(str)
    reason = stored["reason"].values.astype(str)
    assert status[7] == "failed" and "KilledWorker" in reason[7]
    assert all("KilledWorker" in r for r in reason[status == "failed"])
    ok = status == "ok"
    assert ok.sum() >= 6
    np.testing.assert_array_equal(ds["flutter_speed"].values[ok],
                                  [expected_speed(2, i) for i in np.flatnonzero(ok)])


class _Named:
    """A wrapper with the evaluator protocol (identity, features) of the toy."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.feature_names = inner.func.feature_names
        self.n_freq = inner.func.n_freq

    def identity(self) -> dict:
        return self.inner.func.identity()

    def __call__(self, i: int):
        return self.inner(i)
