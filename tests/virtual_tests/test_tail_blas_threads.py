"""A run's numbers do not depend on the BLAS threads the process started with.

A Dask worker starts with ``OPENBLAS_NUM_THREADS=1`` (the nanny's default
``distributed.nanny.pre-spawn-environ``); the process that runs ``flutterrisk sample``
in-process has as many OpenBLAS threads as cores. ``TailEvaluator(blas_threads=1)``
(the default) runs everything a run computes on one thread: the random-field bases
(``eigh`` of the panel correlation matrices, which differs in the last bits between 1
and 2 threads), the nominal chain, the variant's sampling and its solution. Before
that, run 0 of the frozen coarse tail2 deck (seed 3) was 244.76309915080486 m/s EAS
in-process against 244.76309916969333 in a worker (7.7e-11 relative). The promise is
bit for bit, so the comparison is ``==``.
"""

from __future__ import annotations

import gzip
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from flutterrisk.virtual_tests.tail import TailEvaluator

DATA = Path(__file__).with_name("data")

_CHILD = """
import json, sys
from flutterrisk.virtual_tests.tail import TailEvaluator
r = TailEvaluator(sys.argv[1], seed=3)(0)
print(json.dumps({"v": r.flutter_speed.hex(), "f": r.flutter_frequency.hex(),
                  "x": [float(x).hex() for x in r.features]}))
"""


def test_a_run_is_bit_identical_in_a_one_thread_process(tmp_path) -> None:
    # a fresh copy of the deck: the per-process model and chain caches (keyed by path)
    # are then built here, under the 2 threads below, not taken from an earlier test
    for name in ("tail2_pin.bdf", "tail2_pin_panels.json"):
        with gzip.open(DATA / f"{name}.gz", "rb") as src, open(tmp_path / name, "wb") as dst:
            shutil.copyfileobj(src, dst)
    deck = tmp_path / "tail2_pin.bdf"
    with threadpool_limits(limits=2, user_api="blas"):  # as in a 2-core process
        r = TailEvaluator(deck, seed=3)(0)
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
               MKL_NUM_THREADS="1")  # as in a Dask worker
    out = subprocess.run([sys.executable, "-c", _CHILD, str(deck)], capture_output=True,
                         text=True, env=env, timeout=600, check=True)
    child = json.loads(out.stdout.strip().splitlines()[-1])
    assert r.status == "ok"
    assert float.fromhex(child["v"]) == r.flutter_speed
    assert float.fromhex(child["f"]) == r.flutter_frequency
    np.testing.assert_array_equal([float.fromhex(x) for x in child["x"]], r.features)
