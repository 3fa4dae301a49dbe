"""Run an evaluation function over run indices: serial, local cores, or Dask.

One code path for every backend: the backend yields finished :class:`RunResult`
objects in completion order; the loop here updates the progress bar (tqdm: rate and
ETA) and hands chunks of results to a callback (the store's atomic flush). A sample
whose evaluation raises is kept as a failed run with its reason, and the batch goes
on.

The evaluation function must be picklable (a module-level function or an instance of
a module-level class); it should build heavy state (decks, FE model, AIC cache) lazily
once per worker process, see :class:`flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`.

Workers never outlive the batch's process:

- SIGINT, and SIGTERM (turned into :class:`~flutterrisk.errors.Terminated` while a
  batch runs in the main thread, when no handler of the caller's is installed), stop
  the workers (joblib's abort kills them) and hand the results finished so far to
  ``on_chunk`` before the interrupt propagates;
- after a SIGKILL of the parent, which runs no code, each local worker notices within
  :data:`WATCHDOG_INTERVAL` of its next chance to run Python code: a daemon thread
  started with its first task polls :func:`os.getppid` and ends the worker with
  :func:`os._exit` once the parent is gone (the worker has been re-parented). A
  watchdog rather than ``prctl(PR_SET_PDEATHSIG)``: the death signal fires when the
  *thread* that forked the worker exits, and loky forks from whichever thread submits
  or from its manager thread, so a worker could die while its process lives on.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Sequence
from types import FrameType
from typing import Any

from flutterrisk.errors import InputError, Terminated
from flutterrisk.virtual_tests.store import RunResult

__all__ = [
    "WATCHDOG_INTERVAL",
    "dask_client",
    "map_rows",
    "run_batch",
    "safe_evaluate",
    "terminate_as_interrupt",
    "watch_parent",
]


Evaluate = Callable[[int], RunResult]

#: seconds between two checks of a worker's watchdog that its parent is alive
WATCHDOG_INTERVAL = 0.5
#: exit status of a worker whose parent died (128 + SIGKILL, as if killed with it)
_ORPHAN_EXIT = 128 + 9
#: the parent PID this worker process watches (None: no watchdog here)
_watched_parent: int | None = None


def watch_parent(parent: int, interval: float = WATCHDOG_INTERVAL) -> bool:
    """In a worker process: end it when its parent ``parent`` is gone.

    Starts (once per process) a daemon thread that polls :func:`os.getppid` every
    ``interval`` seconds and calls :func:`os._exit` when it is no longer ``parent``
    (the parent died and the worker was re-parented). Nothing happens in ``parent``
    itself or in a process that is not its direct child (a Dask worker, say, whose
    life its nanny manages).

    Parameters
    ----------
    parent : int
        The parent's process ID.
    interval : float, optional
        Polling interval [s].

    Returns
    -------
    bool
        Whether a watchdog watches ``parent`` in this process.
    """
    global _watched_parent
    if _watched_parent == parent:
        return True
    if os.getpid() == parent or os.getppid() != parent:
        return False
    _watched_parent = parent

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(_ORPHAN_EXIT)

    threading.Thread(target=watch, name="flutterrisk-parent-watchdog", daemon=True).start()
    return True


def _in_worker(func: Callable[..., Any], parent: int, *args: Any) -> Any:
    """``func(*args)`` in a local worker process, its parent watched."""
    watch_parent(parent)
    return func(*args)


class _TermSignal:
    """Whether SIGTERM came while :func:`terminate_as_interrupt` was active.

    The handler raises :class:`~flutterrisk.errors.Terminated` where the main thread
    is, and that exception can be lost: Python runs a signal handler at the next
    bytecode, which may be inside a finaliser (``__del__``, a weakref or gc callback)
    or a library's ``except BaseException`` that does not re-raise; there it is printed
    as "Exception ignored" or dropped and the batch goes on. The flag stays set, so
    :meth:`check` raises it again at the next result and at the end. (Inside the block
    a ``sys.unraisablehook`` drops the "Exception ignored" report of a lost
    ``Terminated``, with its traceback, since the flag carries it; other unraisable
    exceptions go to the hook that was there.)
    """

    def __init__(self) -> None:
        self.hit = False

    def check(self) -> None:
        """Raise :class:`~flutterrisk.errors.Terminated` if SIGTERM came."""
        if self.hit:
            raise Terminated("SIGTERM")


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[_TermSignal]:
    """While inside: SIGTERM raises :class:`~flutterrisk.errors.Terminated` in the main
    thread (the default action would end the process at once and orphan its workers).

    Nothing changes outside the main thread, or when the caller installed a SIGTERM
    handler of its own.

    Yields
    ------
    object
        Its ``check()`` raises ``Terminated`` if SIGTERM came, for a loop to call
        between results in case the handler's exception was swallowed; leaving the
        block normally after a SIGTERM raises it too.
    """
    state = _TermSignal()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield state
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        state.hit = True
        raise Terminated("SIGTERM")

    previous_hook = sys.unraisablehook

    def unraisable(info: Any) -> None:
        if isinstance(info.exc_value, Terminated) and state.hit:
            return  # the flag re-raises it at the next check
        previous_hook(info)

    signal.signal(signal.SIGTERM, handler)
    sys.unraisablehook = unraisable
    try:
        yield state
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
        sys.unraisablehook = previous_hook
    state.check()  # reached only when the block ended without an exception


def safe_evaluate(evaluate: Evaluate, index: int, n_features: int) -> RunResult:
    """``evaluate(index)``; an exception becomes a failed run with its reason.

    Parameters
    ----------
    evaluate : callable(int) -> RunResult
        The evaluation of one run.
    index : int
        The run index.
    n_features : int
        Feature count (for a failed run).

    Returns
    -------
    RunResult
        The run's result, or a failed run (the exception and where it was raised, a
        result that is not a :class:`RunResult`, or one of another index).
    """
    t0 = time.perf_counter()
    try:
        r = evaluate(index)
    except Exception as exc:
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno}" if tb else ""
        return RunResult.failed(index, n_features, f"{type(exc).__name__}: {exc}{where}",
                                time.perf_counter() - t0)
    if not isinstance(r, RunResult):
        return RunResult.failed(index, n_features,
                                f"evaluation returned {type(r).__name__}, not RunResult",
                                time.perf_counter() - t0)
    if r.index != index:
        return RunResult.failed(index, n_features,
                                f"evaluation returned run {r.index} for index {index}")
    return r


def _serial(evaluate: Evaluate, idx: Sequence[int], nf: int) -> Iterator[RunResult]:
    for i in idx:
        yield safe_evaluate(evaluate, i, nf)


def _joblib(evaluate: Evaluate, idx: Sequence[int], nf: int, workers: int
            ) -> Iterator[RunResult]:
    from joblib import Parallel, delayed

    par = Parallel(n_jobs=workers, backend="loky", return_as="generator_unordered",
                   batch_size=1, pre_dispatch=f"{2 * workers}")
    parent = os.getpid()
    yield from par(delayed(_in_worker)(safe_evaluate, parent, evaluate, i, nf) for i in idx)


@contextlib.contextmanager
def dask_client(scheduler: Any) -> Iterator[Any]:
    """A ``dask.distributed.Client`` for ``scheduler`` (a context manager).

    Parameters
    ----------
    scheduler : str or dask.distributed.Client
        An address (``"tcp://..."``), opened here and closed on exit, or a client of
        the caller's, used as it is.

    Yields
    ------
    dask.distributed.Client
        The client.
    """
    from dask.distributed import Client

    own = not isinstance(scheduler, Client)
    client = Client(scheduler) if own else scheduler
    try:
        yield client
    finally:
        if own:
            client.close()


def _dask(evaluate: Evaluate, idx: Sequence[int], nf: int, scheduler: Any
          ) -> Iterator[RunResult]:
    """Runs as Dask tasks, one per index, results in completion order.

    A worker that dies mid-batch costs nothing but time: the scheduler gives the tasks
    it held (running or queued) to the other workers, and each run's future completes
    once, so no run is lost or reported twice. The evaluation object travels inside
    each task (it pickles small, see
    :class:`~flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`) rather than as
    scattered data, which a cluster that loses every worker holding it
    could not recompute. A task the scheduler gives up on (it killed
    ``distributed.scheduler.allowed-failures`` workers, or raised outside
    :func:`safe_evaluate`) becomes a failed run with the reason.
    """
    from dask.distributed import as_completed

    with dask_client(scheduler) as client:
        futures = client.map(safe_evaluate, [evaluate] * len(idx), list(idx),
                             [nf] * len(idx), pure=False)
        index_of = {f.key: i for f, i in zip(futures, idx, strict=True)}
        for fut in as_completed(futures):
            try:
                r = fut.result()
            except Exception as exc:  # KilledWorker, lost dependencies, cancellation
                r = RunResult.failed(index_of[fut.key], nf,
                                     f"dask: {type(exc).__name__}: {exc}")
            yield r


def map_rows(func: Callable[[Any], Any], rows: Sequence[Any], *, workers: int = 1,
             scheduler: Any = None) -> list[Any]:
    """``[func(r) for r in rows]`` on the runner's backends, in input order.

    Serial, local processes (joblib/loky) or Dask (``scheduler``: an address or a
    client; overrides ``workers``). ``func`` must be picklable and deterministic in
    its argument (a run's result may be computed again on another worker when one
    dies). An exception of ``func`` is raised here.

    Parameters
    ----------
    func : callable
        The function of one row.
    rows : sequence
        Its arguments.
    workers : int, optional
        Local worker processes (1: in this process).
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler; overrides ``workers``.

    Returns
    -------
    list
        ``func(r)`` of each row, in input order.
    """
    rows = list(rows)
    if int(workers) != workers or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None:
        with dask_client(scheduler) as client:
            return list(client.gather(client.map(func, rows, pure=False)))
    if workers > 1 and len(rows) > 1:
        from joblib import Parallel, delayed

        parent = os.getpid()
        with terminate_as_interrupt():
            return list(Parallel(n_jobs=int(workers), backend="loky")(
                delayed(_in_worker)(func, parent, r) for r in rows))
    return [func(r) for r in rows]


def run_batch(
    evaluate: Evaluate,
    indices: Iterable[int],
    n_features: int,
    *,
    workers: int = 1,
    scheduler: Any = None,
    chunk_size: int | None = None,
    on_chunk: Callable[[list[RunResult]], None] | None = None,
    progress: bool = True,
    desc: str = "virtual tests",
) -> list[RunResult]:
    """Evaluate every index; results in completion order.

    Parameters
    ----------
    evaluate : callable(int) -> RunResult
        Picklable evaluation of one run.
    indices : iterable of int
        Run indices to compute.
    n_features : int
        Feature count (for failed runs).
    workers : int
        Local worker processes (joblib/loky); 1 runs in this process.
    scheduler : str or dask.distributed.Client, optional
        Dask scheduler address (``"tcp://host:port"``) or a client; overrides
        ``workers``.
    chunk_size : int, optional
        Results per ``on_chunk`` call (default ``max(8, 4 * workers)``).
    on_chunk : callable(list[RunResult]), optional
        Called with each chunk of finished results (and the remainder at the end).
    progress : bool
        Show a tqdm progress bar (rate and ETA) on stderr.
    desc : str
        The progress bar's label.

    Returns
    -------
    list of RunResult
        One per index, in completion order.

    Raises
    ------
    KeyboardInterrupt
        On SIGINT, or :class:`~flutterrisk.errors.Terminated` (a ``SystemExit``) on
        SIGTERM (see the module's notes): the workers are stopped and the results
        finished so far handed to ``on_chunk`` first.
    """
    idx = [int(i) for i in indices]
    if int(workers) != workers or workers < 1:
        raise InputError(f"workers must be an integer >= 1, got {workers!r}")
    if chunk_size is not None and chunk_size < 1:
        raise InputError(f"chunk_size must be >= 1, got {chunk_size!r}")
    chunk = int(chunk_size or max(8, 4 * workers))
    if scheduler is not None:
        it = _dask(evaluate, idx, n_features, scheduler)
    elif workers > 1 and len(idx) > 1:
        it = _joblib(evaluate, idx, n_features, workers)
    else:
        it = _serial(evaluate, idx, n_features)
    from tqdm.auto import tqdm

    out: list[RunResult] = []
    buf: list[RunResult] = []
    with terminate_as_interrupt() as term, tqdm(total=len(idx), desc=desc, unit="run",
                                                disable=not progress, smoothing=0.1,
                                                dynamic_ncols=True) as bar:
        try:
            for r in it:
                out.append(r)
                buf.append(r)
                bar.update(1)
                if r.status == "failed":
                    bar.set_postfix_str(f"failed: {sum(x.status == 'failed' for x in out)}")
                if len(buf) >= chunk:
                    done, buf = buf, []
                    if on_chunk is not None:
                        on_chunk(done)
                term.check()  # a SIGTERM whose exception was swallowed (see _TermSignal)
            term.check()
        except BaseException:  # an interrupt, or a worker that died (SIGTERM to all)
            _close(it)  # stop the workers first: joblib's abort kills them
            if buf and on_chunk is not None:
                on_chunk(buf)  # what is done is kept (buf: not handed over yet)
            raise
        finally:
            _close(it)
    if buf and on_chunk is not None:
        on_chunk(buf)
    return out


def _close(it: Iterator[RunResult]) -> None:
    """Close a backend's generator (a joblib generator aborts and kills its workers)."""
    close = getattr(it, "close", None)
    if close is not None:
        import warnings

        with warnings.catch_warnings():  # joblib warns that the generator ended early
            warnings.simplefilter("ignore")
            close()
