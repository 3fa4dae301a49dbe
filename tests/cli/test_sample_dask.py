"""``flutterrisk sample DECK --scheduler tcp://...`` on a Dask LocalCluster.

The frozen coarse tail-gen 2 deck of tests/virtual_tests/data (PKNL matched point):
the runs computed by two worker processes equal the ones computed here, run by run, bit
for bit: the store promises that a run's numbers do not depend on the backend or the
process (``TailEvaluator(blas_threads=1)`` runs every BLAS call of a run on one thread;
a worker starts with ``OPENBLAS_NUM_THREADS=1``, this process with one thread a core).
Before that, run 0 differed by 7.7e-11 relative (244.76309916969 in a worker against
244.76309915080 here).
"""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from dask import distributed

from flutterrisk.cli import main
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
from flutterrisk.virtual_tests.store import load_store

DATA = Path(__file__).resolve().parents[1] / "virtual_tests" / "data"


@pytest.mark.slow
def test_cli_sample_on_a_dask_cluster(tmp_path, capsys) -> None:
    for name in ("tail2_pin.bdf", "tail2_pin_panels.json"):
        with gzip.open(DATA / f"{name}.gz", "rb") as src, open(tmp_path / name, "wb") as dst:
            shutil.copyfileobj(src, dst)
    deck = tmp_path / "tail2_pin.bdf"
    out = tmp_path / "runs.nc"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, silence_logs=40) as cluster:
        code = main(["sample", str(deck), "--n-runs", "6", "--seed", "3", "--out", str(out),
                     "--scheduler", cluster.scheduler_address, "--chunk-size", "2",
                     "--no-progress", "--json", "-"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)  # --json -: stdout is the JSON
    assert summary["n_runs"] == 6
    ds = load_store(out)
    np.testing.assert_array_equal(ds["run"].values, np.arange(6))
    ev = TailEvaluator(deck, seed=3)
    for i in range(6):
        r = ev(i)
        assert ds["status"].values[i] == r.status
        # bit for bit (NaN equal to NaN): the promise of the store's docstring
        np.testing.assert_array_equal(ds["flutter_speed"].values[i], r.flutter_speed)
        np.testing.assert_array_equal(ds["flutter_frequency"].values[i], r.flutter_frequency)
        np.testing.assert_array_equal(ds["features"].values[i], r.features)
