"""Workers never outlive a ``sample`` killed with SIGKILL or stopped with SIGTERM.

Each test starts a sampler with two loky workers in a session of its own
(``start_new_session=True``), signals the sampler and counts the processes left in that
session (workers and loky/multiprocessing resource trackers) for a bounded time.

Measured before the watchdog and the SIGTERM handler (issue #21, code of main at
4d721cf): with this toy sampler, both SIGKILL and SIGTERM left all 4 children (2 loky
workers, 2 resource trackers) alive 20 s later, re-parented to PID 1; with
``flutterrisk sample`` on the coarse tail deck, SIGTERM left 4 (2 workers of ~490 MB)
for 386 s, SIGKILL 4 (2 workers of ~720 MB) for 374-377 s: loky's idle-worker timeout
(300 s) is what ended them.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from _toy import ToyEvaluator, expected_speed

from flutterrisk.virtual_tests.runner import WATCHDOG_INTERVAL, run_batch
from flutterrisk.virtual_tests.sample import sample_virtual_tests
from flutterrisk.virtual_tests.store import load_store
from virtual_tests import _decks

HERE = Path(__file__).resolve().parent
coarse_deck = _decks.coarse_deck  # shared fixture

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(),
                                reason="counts processes through /proc (Linux)")


def session_pids(sid: int) -> list[int]:
    """Live (non-zombie) processes of session ``sid``, from /proc."""
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) "
        if fields[0] != "Z" and int(fields[3]) == sid:  # state, ppid, pgrp, session
            out.append(int(d.name))
    return out


def _start(out: Path, n: int, delay: float, cmd: list[str] | None = None
           ) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    cmd = cmd or [str(HERE / "_toy.py"), str(out), str(n), str(delay), "2"]
    return subprocess.Popen([sys.executable, *cmd], env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _signal_when_running(proc: subprocess.Popen[bytes], out: Path, sig: int) -> int:
    """Wait for the first part on disk and both workers up, send ``sig``; returns the
    number of processes the session had then."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < 600:
        if out.is_dir() and any(out.glob("part-*")) and len(session_pids(proc.pid)) >= 3:
            break
        assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
        time.sleep(0.05)
    else:
        raise AssertionError("the sampler did not start its workers within 600 s")
    n = len(session_pids(proc.pid))
    os.kill(proc.pid, sig)
    return n


def _left_over(sid: int, limit: float) -> tuple[float, list[int]]:
    """Seconds until session ``sid`` is empty (polled up to ``limit``), what is left."""
    t0 = time.monotonic()
    while (left := session_pids(sid)) and time.monotonic() - t0 < limit:
        time.sleep(0.05)
    return time.monotonic() - t0, left


def _cleanup(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    for pid in session_pids(proc.pid):  # only this test's session
        os.kill(pid, signal.SIGKILL)


def _resume_is_bit_identical(out: Path, n: int) -> None:
    ds = sample_virtual_tests(n=n, out=out, seed=5, evaluator=ToyEvaluator(seed=5),
                              progress=False)
    np.testing.assert_array_equal(ds["flutter_speed"].values,
                                  [expected_speed(5, i) for i in range(n)])


def test_sigkill_workers_exit_within_seconds(tmp_path) -> None:
    """After SIGKILL of the sampler, its workers' watchdogs end them within about
    ``WATCHDOG_INTERVAL``, and the resource trackers follow (their pipes close).
    Measured (3 kills): 5 processes at the kill, none left 0.33-0.66 s after it."""
    out = tmp_path / "k.nc"
    proc = _start(out, 400, 0.05)
    try:
        n_before = _signal_when_running(proc, out, signal.SIGKILL)
        assert proc.wait(10) == -signal.SIGKILL
        took, left = _left_over(proc.pid, 15.0)
        assert n_before >= 3  # two workers and at least one resource tracker
        assert not left, f"{len(left)} processes outlived the sampler by {took:.1f} s"
        assert took < 5.0 + 2 * WATCHDOG_INTERVAL
    finally:
        _cleanup(proc)
    assert 0 < load_store(out).sizes["run"] < 400
    _resume_is_bit_identical(out, 400)


def test_sigterm_stops_workers_and_keeps_finished_runs(tmp_path) -> None:
    """SIGTERM: the sampler stops its workers, writes what is done and exits 143 (as a
    process killed by SIGTERM would report in a shell) without a traceback.
    Measured (3 signals): 5 processes at the signal, the sampler out 0.5-1.2 s later
    and none left 0-0.06 s after that."""
    out = tmp_path / "t.nc"
    proc = _start(out, 400, 0.05)
    try:
        n_before = _signal_when_running(proc, out, signal.SIGTERM)
        assert proc.wait(30) == 143
        took, left = _left_over(proc.pid, 15.0)
        err = proc.stderr.read().decode() if proc.stderr else ""
        assert n_before >= 3
        assert not left, f"{len(left)} processes outlived the sampler by {took:.1f} s"
        assert took < 5.0
        assert "Traceback" not in err, err
    finally:
        _cleanup(proc)
    assert not [f for f in out.iterdir() if f.name.startswith(".")]  # no half-written part
    assert 0 < load_store(out).sizes["run"] < 400
    _resume_is_bit_identical(out, 400)


class _StopAfter(ToyEvaluator):
    """Raises KeyboardInterrupt (the Ctrl-C of a serial run) at run ``stop``."""

    def __init__(self, stop: int, **kw) -> None:
        super().__init__(**kw)
        self.stop = stop

    def __call__(self, index: int):
        if index == self.stop:
            raise KeyboardInterrupt
        return super().__call__(index)


def test_interrupt_hands_over_the_runs_done() -> None:
    """The results finished before an interrupt reach ``on_chunk`` though the chunk is
    not full, then the interrupt propagates."""
    got: list[int] = []
    with pytest.raises(KeyboardInterrupt):
        run_batch(_StopAfter(7, seed=1), range(20), 3, chunk_size=5, progress=False,
                  on_chunk=lambda c: got.extend(r.index for r in c))
    assert got == list(range(7))  # one full chunk of 5, then the 2 of the cut chunk


def test_interrupted_sample_keeps_the_runs_done(tmp_path) -> None:
    out = tmp_path / "i.nc"
    with pytest.raises(KeyboardInterrupt):
        sample_virtual_tests(n=20, out=out, seed=1, chunk_size=8, progress=False,
                             evaluator=_StopAfter(11, seed=1))
    ds = load_store(out)
    np.testing.assert_array_equal(ds["run"].values, np.arange(11))
    ds = sample_virtual_tests(n=20, out=out, seed=1, progress=False,
                              evaluator=ToyEvaluator(seed=1))
    np.testing.assert_array_equal(ds["flutter_speed"].values,
                                  [expected_speed(1, i) for i in range(20)])


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_cli_sample_leaves_no_process(coarse_deck, tmp_path, sig) -> None:
    """``flutterrisk sample --workers 2`` on the coarse tail deck, signalled once its
    first runs are on disk (slow: the workers compile the numba kernels unless the
    cache is warm). Measured on a loaded 2-core machine: SIGKILL, 4 children at the
    kill, none left 3.3 s later (a worker inside a numba call runs its watchdog when
    the call returns); SIGTERM, exit 143 1.5 s after the signal (10 runs on disk), none
    left 3.1 s after it. With a warm numba cache each case takes 20-26 s."""
    out = tmp_path / "runs.nc"
    proc = _start(out, 0, 0.0, cmd=["-m", "flutterrisk", "sample", str(coarse_deck),
                                    "--n-runs", "400", "--workers", "2", "--chunk-size",
                                    "2", "--out", str(out), "--no-progress"])
    try:
        n_before = _signal_when_running(proc, out, sig)
        rc = proc.wait(60)
        took, left = _left_over(proc.pid, 30.0)
        err = proc.stderr.read().decode() if proc.stderr else ""
    finally:
        _cleanup(proc)
    assert n_before >= 3
    assert not left, f"{len(left)} processes outlived the sampler by {took:.1f} s"
    n_done = load_store(out).sizes["run"]
    if sig == signal.SIGTERM:
        assert rc == 143
        lines = err.strip().splitlines()
        assert lines[-2:] == [f"{out}: {n_done} finished runs on disk; rerun the same "
                              "command to compute the rest",
                              "flutterrisk sample: stopped by SIGTERM"], err
    else:
        assert rc == -signal.SIGKILL
    assert 0 < n_done < 400


class _SigtermInFinaliser(ToyEvaluator):
    """Sends itself SIGTERM from inside a ``__del__`` at run ``at``: the handler runs
    there, and Python drops the exception it raises ("Exception ignored in ...")."""

    def __init__(self, at: int, **kw) -> None:
        super().__init__(**kw)
        self.at = at

    def __call__(self, index: int):
        if index == self.at:
            class _Raiser:
                def __del__(self) -> None:
                    signal.raise_signal(signal.SIGTERM)
                    # the handler runs at the next check of the eval loop: in this loop,
                    # so inside the finaliser (without it, it may run after the return)
                    for _ in range(1000):
                        pass

            obj = _Raiser()
            del obj  # the finaliser runs here, the Terminated it causes is lost
        return super().__call__(index)


def test_sigterm_swallowed_by_a_finaliser_still_stops_the_batch(recwarn, capfd) -> None:
    """The CI run of stop 30 saw the toy sampler exit 0 after SIGTERM (all 400 runs
    done): the handler's exception can be lost where the main thread happens to be.
    The flag it sets stops the batch at the next result, with the runs done kept, and
    the lost exception's "Exception ignored" traceback is not printed (the CI run of
    session 13's fresh clone saw one from a weakref callback on stderr)."""
    import sys

    from flutterrisk.errors import Terminated

    # Python's own hook (it prints "Exception ignored ..." to stderr), not pytest's
    hook, sys.unraisablehook = sys.unraisablehook, sys.__unraisablehook__
    got: list[int] = []
    try:
        with pytest.raises(Terminated) as info:
            run_batch(_SigtermInFinaliser(4, seed=1), range(20), 3, chunk_size=3,
                      progress=False, on_chunk=lambda c: got.extend(r.index for r in c))
        restored = sys.unraisablehook is sys.__unraisablehook__
    finally:
        sys.unraisablehook = hook
    assert info.value.code == 143
    assert got == list(range(5))  # run 4 finished before the check, then the stop
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    assert restored
    err = capfd.readouterr().err
    assert "Exception ignored" not in err and "Traceback" not in err, err
