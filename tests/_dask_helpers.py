"""Helpers of the Dask scale-out tests: a local cluster and ways to kill its workers.

Two ways a worker dies mid-batch:

* :func:`kill_a_worker_when`: a thread SIGKILLs one worker process (its pid from
  ``client.run(os.getpid)``) once a condition holds (e.g. the first store part is
  written), as an operator or an out-of-memory killer would;
* :class:`DieOnce`: the task itself SIGKILLs its own process the first time it runs
  (a marker file makes the retry on another worker survive): deterministic, for
  batches too short to catch from outside.

Both need ``LocalCluster(processes=True)``: the nanny starts a new worker process and
the scheduler moves the dead worker's tasks to the living ones.
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.life.model import RuleOfMixturesModel


def local_cluster(n_workers: int = 2) -> Any:
    from dask.distributed import LocalCluster

    return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=40)


def worker_pids(client: Any) -> dict[str, int]:
    return dict(client.run(os.getpid))


class Killer(threading.Thread):
    """SIGKILL one worker of ``client`` once ``condition()`` is true (polled)."""

    def __init__(self, client: Any, condition: Any, timeout: float = 60.0) -> None:
        super().__init__(daemon=True)
        self.pids = list(worker_pids(client).values())
        self.condition, self.timeout = condition, timeout
        self.killed: int | None = None
        self.when: float | None = None

    def run(self) -> None:
        t0 = time.monotonic()
        while time.monotonic() - t0 < self.timeout:
            if self.condition():
                self.killed = self.pids[0]
                os.kill(self.killed, signal.SIGKILL)
                self.when = time.monotonic()
                return
            time.sleep(0.02)


def kill_a_worker_when(client: Any, condition: Any, timeout: float = 60.0) -> Killer:
    k = Killer(client, condition, timeout)
    k.start()
    return k


class DieOnce:
    """Callable wrapper: the first call anywhere (marker file absent) kills its process."""

    def __init__(self, func: Any, marker: Path, delay: float = 0.0) -> None:
        self.func, self.marker, self.delay = func, str(marker), delay

    def __call__(self, *args: Any) -> Any:
        _maybe_die(self.marker)
        if self.delay:
            time.sleep(self.delay)
        return self.func(*args)


def _maybe_die(marker: str) -> None:
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.close(fd)
    os.kill(os.getpid(), signal.SIGKILL)


class LinearPoint:
    """One point of the linear limit state ``beta - sum(u) / sqrt(n)`` (P_f = Phi(-beta))."""

    def __init__(self, beta: float) -> None:
        self.beta = beta

    def __call__(self, u: np.ndarray) -> float:
        return float(self.beta - np.sum(u) / math.sqrt(u.size))


@dataclass(frozen=True)
class DyingRuleOfMixtures(RuleOfMixturesModel):
    """The default life model whose first call anywhere kills its worker process."""

    marker: str = ""

    def __call__(self, state: Any) -> Any:
        if self.marker:
            _maybe_die(self.marker)
        return super().__call__(state)


class DieAlwaysAt:
    """Evaluator wrapper whose run ``index`` kills its worker process every time."""

    def __init__(self, func: Any, index: int) -> None:
        self.func, self.index = func, index

    def __call__(self, i: int) -> Any:
        if i == self.index:
            os.kill(os.getpid(), signal.SIGKILL)
        return self.func(i)
