"""A cheap two-mechanism evaluator for testing the runner and the store.

Not a flutter model: V1 = 300 (1 + 0.06 z1) ("fin"), V2 = 330 (1 + 0.01 z2) ("rudder"),
V = min(V1, V2) -- the min-of-two-mechanisms structure of METHOD.md sec. 6 -- so the
tests can check exact values run by run.
"""

from __future__ import annotations

import time

import numpy as np

from flutterrisk.virtual_tests.sample import run_rng
from flutterrisk.virtual_tests.store import RunResult


class ToyEvaluator:
    n_freq = 3

    def __init__(self, seed: int = 0, delay: float = 0.0, fail_every: int = 0,
                 deck_sha: str = "toy-deck", version: str = "toy 1") -> None:
        self.feature_names = ["z1", "z2", "z3"]
        self.seed = seed
        self.delay = delay
        self.fail_every = fail_every
        self.deck_sha = deck_sha
        self.version = version

    def identity(self) -> dict:
        return {"deck_sha256": self.deck_sha, "model_generator_version": self.version}

    def __call__(self, index: int) -> RunResult:
        z = run_rng(self.seed, index).standard_normal(3)
        if self.delay:
            time.sleep(self.delay)
        if self.fail_every and index % self.fail_every == self.fail_every - 1:
            raise RuntimeError(f"toy failure in run {index}")
        v1, v2 = 300.0 * (1 + 0.06 * z[0]), 330.0 * (1 + 0.01 * z[1])
        fin = v1 < v2
        return RunResult(index, z, "ok", min(v1, v2), 13.0 if fin else 15.0,
                         "mode 2 + mode 3" if fin else "mode 4 + mode 5",
                         "fin" if fin else "rudder", 2 if fin else 4,
                         natural_frequencies=np.array([5.0, 16.0 + z[2], 18.0]),
                         warnings=("low MAC 0.7",) if z[2] > 2 else (), elapsed=self.delay)


def expected_speed(seed: int, index: int) -> float:
    z = run_rng(seed, index).standard_normal(3)
    return float(min(300.0 * (1 + 0.06 * z[0]), 330.0 * (1 + 0.01 * z[1])))


if __name__ == "__main__":  # used by the SIGKILL and two-writer tests
    import sys

    from flutterrisk.virtual_tests.sample import sample_virtual_tests

    out, n = sys.argv[1], int(sys.argv[2])
    delay = float(sys.argv[3]) if len(sys.argv) > 3 else 0.02
    workers = int(sys.argv[4]) if len(sys.argv) > 4 else 1
    sample_virtual_tests(n=n, out=out, seed=5, chunk_size=4, progress=False,
                         workers=workers, evaluator=ToyEvaluator(seed=5, delay=delay))
