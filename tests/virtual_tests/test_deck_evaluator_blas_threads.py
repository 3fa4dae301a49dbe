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

DATA = Path(__file__).with_name("data")

_CHILD = """
import json, sys
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
r = TailEvaluator(sys.argv[1], seed=3)(0)
print(json.dumps({"status": r.status, "v": r.flutter_speed.hex(),
                  "f": r.flutter_frequency.hex(),
                  "x": [float(x).hex() for x in r.features]}))
"""


def _run_in_process_with(threads: int, deck: Path) -> dict[str, object]:
    """Run 0 of ``deck`` in a fresh interpreter whose BLAS starts with ``threads``."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(threads), OMP_NUM_THREADS=str(threads),
               MKL_NUM_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(deck)], capture_output=True,
                         text=True, env=env, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_a_run_is_bit_identical_in_a_one_thread_process(tmp_path) -> None:
    # Both sides in fresh interpreters: 2 BLAS threads, as the process that runs
    # `flutterrisk sample` in-process on 2 cores, against 1, as a Dask worker. (Run in
    # the pytest process itself, side one differed from side two by 1 ulp in a full
    # `make test` though not when this file ran alone: some earlier test in the same
    # worker leaves state behind; the promise is about processes started with other
    # BLAS threads, which is what this compares.)
    for name in ("tail2_pin.bdf", "tail2_pin_panels.json"):
        with gzip.open(DATA / f"{name}.gz", "rb") as src, open(tmp_path / name, "wb") as dst:
            shutil.copyfileobj(src, dst)
    deck = tmp_path / "tail2_pin.bdf"
    two = _run_in_process_with(2, deck)
    one = _run_in_process_with(1, deck)
    assert two["status"] == one["status"] == "ok"
    assert float.fromhex(one["v"]) == float.fromhex(two["v"])
    assert float.fromhex(one["f"]) == float.fromhex(two["f"])
    np.testing.assert_array_equal([float.fromhex(x) for x in one["x"]],
                                  [float.fromhex(x) for x in two["x"]])
