"""``sample_virtual_tests``: resumable Monte Carlo of structural variants into a run store.

Every run ``i`` gets its own generator ``default_rng(SeedSequence(seed, spawn_key=(i,)))``
(:func:`run_rng`), so a run's result depends only on ``(seed, i)``, never on chunking,
worker count or which runs were already finished. Rerunning with the same arguments
loads the store, computes only the missing indices and appends them; a store written
for another deck, sampler or model-generator version, seed or damage option is
refused (:class:`~flutterrisk.errors.StoreError`).

One writer at a time: the store's writer lock is held from before the store is read
until its last part is written, so a second ``sample`` on the same ``out`` is refused
(or waits, ``wait_lock``) instead of computing the same runs and losing some. The
dataset returned is read back from disk after the last write, so the counts printed are
the runs on disk. An interrupt (SIGINT, or SIGTERM under the CLI) stops the workers and
writes the runs finished so far before it propagates.
"""

from __future__ import annotations

import datetime as _dt
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import xarray as xr
from numpy.typing import NDArray

from flutterrisk import __version__
from flutterrisk.errors import InputError, StoreError
from flutterrisk.virtual_tests.runner import run_batch
from flutterrisk.virtual_tests.store import RunResult, RunStore, load_store

__all__ = [
    "SAMPLER_VERSION",
    "Evaluator",
    "RunStoreSummary",
    "SpeedStats",
    "run_rng",
    "sample_virtual_tests",
    "summarize",
]


#: version of the sampling scheme (random-field model, damage model, chain settings);
#: bump when the meaning of (seed, index) -> variant changes.
SAMPLER_VERSION = "vt-sampler 1"


class Evaluator(Protocol):
    """What :func:`sample_virtual_tests` needs of an evaluation object."""

    feature_names: list[str]
    n_freq: int

    def identity(self) -> dict[str, Any]:
        """``deck_sha256``, ``model_generator_version`` and further attributes."""
        ...

    def __call__(self, index: int) -> RunResult:
        """Evaluate run ``index`` (its rng from :func:`run_rng`)."""
        ...


def run_rng(seed: int, index: int) -> np.random.Generator:
    """Generator of run ``index`` of an experiment with ``seed``.

    Parameters
    ----------
    seed : int
        The experiment's seed.
    index : int
        The run's index.

    Returns
    -------
    numpy.random.Generator
        The run's own stream: the same for the same ``(seed, index)`` whatever the
        worker, the chunk or the order the runs are computed in.
    """
    if int(seed) != seed or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    if int(index) != index or index < 0:
        raise InputError(f"run index must be an integer >= 0, got {index!r}")
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(int(index),)))


def sample_virtual_tests(
    model: str | Path | None = None,
    n: int = 2000,
    damage: str = "none",
    out: str | Path = "runs.nc",
    *,
    workers: int = 1,
    scheduler: Any = None,
    seed: int = 0,
    chunk_size: int | None = None,
    progress: bool = True,
    evaluator: Evaluator | None = None,
    n_freq: int = 8,
    wait_lock: float = 0.0,
    **evaluator_options: Any,
) -> xr.Dataset:
    """Run (or resume) ``n`` virtual tests and return the run store's dataset.

    Parameters
    ----------
    model : path
        NASTRAN deck of the article (e.g. ``models/tail/tail.bdf``) with its side file
        ``<stem>_panels.json`` next to it. Not needed when ``evaluator`` is given.
    n : int
        Total number of runs wanted (indices ``0..n-1``), >= 1.
    damage : str
        ``none``, ``random`` or ``size=150mm[,type=...]`` (see
        :func:`flutterrisk.uncertainty.damage.parse_damage_option`).
    out : path
        Run store (created or resumed): a folder of NetCDF parts, see
        :mod:`flutterrisk.virtual_tests.store`; a single-file store of an earlier
        version is read and converted to a folder when runs are added. Read it with
        :func:`~flutterrisk.virtual_tests.store.load_store`, or write one NetCDF file
        with :func:`~flutterrisk.virtual_tests.store.compact_store`.
    workers : int
        Local worker processes (joblib/loky).
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler ``"tcp://host:port"``; overrides ``workers``.
    seed : int
        Experiment seed (>= 0).
    chunk_size : int, optional
        Runs per atomic flush of the store (one new part file each).
    progress : bool
        tqdm progress bar.
    evaluator : Evaluator, optional
        Evaluation object; default :class:`flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`
        on ``model``.
    n_freq : int
        Natural frequencies kept per run.
    wait_lock : float
        Seconds to wait when another process writes ``out`` (0: refuse at once with
        :class:`~flutterrisk.errors.StoreError`; ``math.inf``: wait as long as it
        takes). The wait is announced on stderr when ``progress`` is on.
    **evaluator_options
        Passed to the default evaluator.

    Returns
    -------
    xarray.Dataset
        Every run of the store (:func:`~flutterrisk.virtual_tests.store.load_store`).
    """
    if int(n) != n or n < 1:
        raise InputError(f"n must be an integer >= 1, got {n!r}")
    if int(seed) != seed or seed < 0:
        raise InputError(f"seed must be an integer >= 0, got {seed!r}")
    if evaluator is None:
        if model is None:
            raise InputError("sample_virtual_tests: give 'model' (a deck path) or 'evaluator'")
        from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

        evaluator = TailEvaluator(model, damage=damage, seed=int(seed), n_freq=n_freq,
                                  **evaluator_options)
    ident = dict(evaluator.identity())
    for key in ("deck_sha256", "model_generator_version"):
        if key not in ident:
            raise InputError(f"evaluator identity lacks {key!r}")
    attrs = {
        **ident,
        "sampler_version": SAMPLER_VERSION,
        "flutterrisk_version": __version__,
        "seed": int(seed),
        "damage": str(damage),
        "title": "flutterrisk virtual tests (structural variants through the flutter chain)",
    }

    def tell(msg: str) -> None:
        if progress:
            print(msg, file=sys.stderr, flush=True)

    with RunStore.open(out, attrs, evaluator.feature_names, evaluator.n_freq,
                       wait_lock=wait_lock, on_wait=tell) as store:
        store.attrs["n_requested"] = max(int(n), int(store.attrs.get("n_requested", 0) or 0))
        store.attrs["last_update"] = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        todo = store.missing(int(n))

        def flush(chunk: list[RunResult]) -> None:
            store.add(chunk)
            store.flush()

        try:
            if todo:
                run_batch(evaluator, todo, len(evaluator.feature_names), workers=workers,
                          scheduler=scheduler, chunk_size=chunk_size, on_chunk=flush,
                          progress=progress, desc=f"virtual tests -> {Path(out).name}")
        except BaseException:
            store.flush()  # runs of a chunk whose write an interrupt cut short
            raise
        store.flush()
        ds = load_store(out)  # what is on disk, not what this process believes
    _check_on_disk(ds, int(n), out)
    return ds


def _check_on_disk(ds: xr.Dataset, n: int, out: str | Path) -> None:
    """Raise if runs ``0..n-1`` are not all in the store read back from disk."""
    have = set(np.asarray(ds["run"].values, dtype=np.int64).tolist())
    lost = [i for i in range(n) if i not in have]
    if lost:
        shown = ", ".join(map(str, lost[:10])) + (", ..." if len(lost) > 10 else "")
        raise StoreError(
            f"run store {str(out)!r} holds {n - len(lost)} of the {n} runs asked for after "
            f"writing: runs {shown} are missing on disk (did another program write or "
            "delete its parts?); rerun the same command to compute them")


@dataclass(frozen=True)
class SpeedStats:
    """Count, mean and coefficient of variation of flutter speeds.

    Attributes
    ----------
    n : int
        Runs with flutter.
    mean : float
        Mean flutter speed [store velocity unit] (NaN without runs).
    cov : float
        Sample standard deviation over the mean (0 for one run, NaN without runs).
    """

    n: int
    mean: float
    cov: float

    @classmethod
    def of(cls, x: NDArray[np.float64]) -> SpeedStats:
        """The statistics of the speeds ``x`` [store velocity unit].

        Parameters
        ----------
        x : ndarray
            Finite flutter speeds.

        Returns
        -------
        SpeedStats
        """
        if x.size == 0:
            return cls(0, float("nan"), float("nan"))
        m = float(np.mean(x))
        sd = float(np.std(x, ddof=1)) if x.size > 1 else 0.0
        return cls(int(x.size), m, sd / m if m else float("nan"))

    def to_dict(self) -> dict[str, float]:
        """``{"n", "mean", "cov"}``."""
        return {"n": self.n, "mean": self.mean, "cov": self.cov}


@dataclass(frozen=True)
class RunStoreSummary:
    """What :func:`summarize` returns; ``to_dict()`` is the JSON of ``flutterrisk sample``.

    Attributes
    ----------
    n_runs, n_ok, n_no_flutter, n_failed : int
        Runs, and those by status.
    flutter_speed : SpeedStats
        Over every run with flutter.
    by_mechanism : dict of str to SpeedStats
        Per mechanism class (sorted by name).
    """

    n_runs: int
    n_ok: int
    n_no_flutter: int
    n_failed: int
    flutter_speed: SpeedStats
    by_mechanism: dict[str, SpeedStats]

    def to_dict(self) -> dict[str, Any]:
        """``n_runs``, ``n_ok``, ``n_no_flutter``, ``n_failed``, ``flutter_speed``,
        ``by_mechanism`` (plain dicts)."""
        return {"n_runs": self.n_runs, "n_ok": self.n_ok, "n_no_flutter": self.n_no_flutter,
                "n_failed": self.n_failed, "flutter_speed": self.flutter_speed.to_dict(),
                "by_mechanism": {k: v.to_dict() for k, v in self.by_mechanism.items()}}


def summarize(ds: xr.Dataset) -> RunStoreSummary:
    """Counts, mean/COV of flutter speed overall and per mechanism class.

    Parameters
    ----------
    ds : xarray.Dataset
        A run store's runs.

    Returns
    -------
    RunStoreSummary
        ``n_runs``, ``n_ok``, ``n_no_flutter``, ``n_failed``; ``flutter_speed``
        (``n``, ``mean`` [store unit], ``cov``) and ``by_mechanism`` (the same per class).
    """
    v = ds["flutter_speed"].values
    status = ds["status"].values.astype(str)
    cls = ds["mechanism_class"].values.astype(str)
    ok = np.isfinite(v)
    return RunStoreSummary(
        n_runs=int(v.size), n_ok=int(np.sum(status == "ok")),
        n_no_flutter=int(np.sum(status == "no_flutter")),
        n_failed=int(np.sum(status == "failed")),
        flutter_speed=SpeedStats.of(v[ok]),
        by_mechanism={c: SpeedStats.of(v[ok & (cls == c)]) for c in sorted(set(cls[ok]))})
