"""Run store integrity (issue #21): one writer at a time, and a part changed on disk is
refused and named.

Before: two ``flutterrisk sample`` on one ``--out`` both exited 0 and the second
reported 48 runs while the store held 44 (its parts had the other writer's names and
``os.replace`` overwrote them); 12 of 40 single-bit flips in a part were read without
complaint.
"""

from __future__ import annotations

import io
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
import xarray as xr
from _toy import ToyEvaluator, expected_speed

from flutterrisk.cli import main
from flutterrisk.errors import StoreError
from flutterrisk.virtual_tests.sample import SAMPLER_VERSION, sample_virtual_tests
from flutterrisk.virtual_tests.store import RunResult, RunStore, StoreLock, load_store
from virtual_tests import _decks

HERE = Path(__file__).resolve().parent
coarse_deck = _decks.coarse_deck  # shared fixture


class Counting(ToyEvaluator):
    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.calls: list[int] = []

    def __call__(self, index: int):
        self.calls.append(index)
        return super().__call__(index)


def _start_writer(out: Path, n: int, delay: float) -> subprocess.Popen[bytes]:
    """``_toy.py``: a sampler (seed 5, chunks of 4, serial) in another process."""
    env = {**os.environ, "PYTHONPATH": f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return subprocess.Popen([sys.executable, str(HERE / "_toy.py"), str(out), str(n),
                             str(delay), "1"], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)


def _wait_for_lock(out: Path, pid: int) -> None:
    lock = out.parent / f".{out.name}.lock"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:
        if lock.exists() and lock.read_text().startswith(f"pid {pid} "):
            return
        time.sleep(0.02)
    raise AssertionError(f"writer {pid} did not take the lock within 60 s")


def test_second_writer_is_refused_then_waits_and_every_run_is_on_disk(tmp_path) -> None:
    """The scenario of the issue: a writer of 20 runs, and one of 48 on the same store
    while the first runs. The second is refused, naming the holder's PID; with
    ``wait_lock`` it waits, then computes only the runs the first did not write
    (20..47), and all 48 are on disk."""
    out = tmp_path / "runs.nc"
    first = _start_writer(out, 20, 0.1)
    try:
        _wait_for_lock(out, first.pid)
        with pytest.raises(StoreError, match=re.escape(
                f"run store {str(out)!r} is being written by another process "
                f"(pid {first.pid} on ") + r".*one writer at a time.*--wait-lock"):
            sample_virtual_tests(n=48, out=out, seed=5, evaluator=ToyEvaluator(seed=5),
                                 progress=False)
        assert first.poll() is None  # the refusal did not disturb the first writer
        second = Counting(seed=5)
        ds = sample_virtual_tests(n=48, out=out, seed=5, evaluator=second, progress=False,
                                  wait_lock=math.inf)
        assert first.wait(60) == 0, first.stderr.read().decode() if first.stderr else ""
    finally:
        if first.poll() is None:
            first.kill()
            first.wait()
    assert second.calls == list(range(20, 48))  # no run computed twice
    ref = [expected_speed(5, i) for i in range(48)]
    np.testing.assert_array_equal(ds["run"].values, np.arange(48))
    np.testing.assert_array_equal(ds["flutter_speed"].values, ref)
    np.testing.assert_array_equal(load_store(out)["flutter_speed"].values, ref)


def test_lock_wait_times_out_and_is_released_on_close(tmp_path) -> None:
    out = tmp_path / "runs.nc"
    ident = {"deck_sha256": "x", "sampler_version": "s", "model_generator_version": "m",
             "seed": 0, "damage": "none"}
    told: list[str] = []
    with RunStore.open(out, ident, ["a"], 1):
        t0 = time.monotonic()
        with pytest.raises(StoreError, match=re.escape(f"(pid {os.getpid()} on ") +
                           r".*after waiting 0.3 s"):
            RunStore.open(out, ident, ["a"], 1, wait_lock=0.3, on_wait=told.append)
        assert 0.3 <= time.monotonic() - t0 < 5
        assert len(told) == 1 and "waiting for it to finish" in told[0]
    with RunStore.open(out, ident, ["a"], 1) as st:  # released by the first close
        assert st.done == set()


def test_cli_second_writer_refused_with_holder_pid(coarse_deck, tmp_path, capsys) -> None:
    out = tmp_path / "runs.nc"
    lock = StoreLock(out)  # another writer, as far as the CLI can tell
    try:
        rc = main(["sample", str(coarse_deck), "--n-runs", "2", "--out", str(out),
                   "--no-progress"])
        err = capsys.readouterr().err
        assert rc == 1
        assert err.startswith(f"flutterrisk sample: error: run store {str(out)!r} is being "
                              f"written by another process (pid {os.getpid()} on ")
        assert err.count("\n") == 1
        rc = main(["sample", str(coarse_deck), "--n-runs", "2", "--out", str(out),
                   "--no-progress", "--wait-lock", "0.2"])
        assert rc == 1 and "after waiting 0.2 s" in capsys.readouterr().err
    finally:
        lock.release()
    assert not out.exists()  # nothing computed, nothing written


# --------------------------------------------------------------------- bit flips
def _store_of_two_parts(path: Path) -> Path:
    """A store of runs 0..7 and 8..15 (two parts, with strings, warnings and NaNs);
    returns the second part."""
    ident = {"deck_sha256": "toy-deck", "sampler_version": SAMPLER_VERSION,
             "model_generator_version": "toy 1", "seed": 5, "damage": "none"}
    ev = ToyEvaluator(seed=5, fail_every=5)
    with RunStore.open(path, ident, ev.feature_names, ev.n_freq) as st:
        for i0 in (0, 8):
            rs = []
            for i in range(i0, i0 + 8):
                try:
                    rs.append(ev(i))
                except RuntimeError as exc:
                    rs.append(RunResult.failed(i, 3, str(exc)))
            st.add(rs)
            st.flush()
    (part,) = path.glob("part-000001-000001-*.nc")
    return part


def _same(a: xr.Dataset, b: xr.Dataset) -> bool:
    """Equal to the bit: every variable, coordinate and attribute (NaN payloads too)."""
    if set(a.variables) != set(b.variables) or a.attrs != b.attrs:
        return False
    for k in a.variables:
        x, y = a[k], b[k]
        if x.dims != y.dims or x.shape != y.shape or x.attrs != y.attrs:
            return False
        vx, vy = np.asarray(x.values), np.asarray(y.values)
        if vx.dtype.kind == "O" or vy.dtype.kind == "O":
            if vx.tolist() != vy.tolist():
                return False
        elif vx.dtype != vy.dtype or vx.tobytes() != vy.tobytes():
            return False
    return True


def _read_unchecked(data: bytes) -> xr.Dataset | None:
    """The part as a reader without checksums sees it (None: it cannot be read)."""
    try:
        with xr.open_dataset(io.BytesIO(data), engine="h5netcdf") as ds:
            return ds.load()
    except Exception:
        return None


def _targeted(part: Path, data: bytes) -> dict[str, int]:
    """Byte offsets inside the part's float data, a string of the global heap, an
    attribute value and the superblock."""
    with h5py.File(part, "r") as h:
        speed = h["flutter_speed"].id.get_offset()
        freqs = h["natural_frequencies"].id.get_offset()
    assert speed is not None and freqs is not None  # contiguous data
    return {"flutter_speed value": speed + 8 * 2 + 6,  # exponent byte of run 10
            "natural_frequencies value": freqs + 8 * 5 + 3,
            "mechanism string": data.index(b"mode 2 + mode 3") + 5,
            "reason string": data.index(b"toy failure in run") + 4,
            "deck_sha256 attribute": data.index(b"toy-deck") + 1,
            "superblock": 1}


# h5netcdf leaves a half-built File behind when a flipped part cannot be opened (only in
# the unchecked read that classifies the flips)
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_every_bit_flip_in_a_part_is_refused_and_named(tmp_path) -> None:
    """40 single-bit flips spread evenly over a part (bit k % 8 of byte
    round(k (size - 1) / 39), k = 0..39) and 6 aimed at its float data, strings, an
    attribute and the superblock: every one is refused, naming the part and the way to
    recover; the store reads again once the part is restored.

    What a reader without checksums (the store before issue #21) makes of them, measured
    with h5py 3.16 / h5netcdf 1.9 on this 20 KB part: of the 40 spread flips, 28 make the
    part unreadable, 10 land in padding or unused header space and change nothing, and
    2 change data that would have been read without complaint (12 read in all, as in the
    issue); the 5 aimed at float data, strings and an attribute each change data read
    without complaint. The checksum refuses all 46, the 10 harmless ones too: a flipped
    bit anywhere is a failing disk or copy, and the recovery costs the part's runs only.
    Dropping the part and resuming recomputes them, bit-identical.
    """
    path = tmp_path / "runs.nc"
    part = _store_of_two_parts(path)
    data = part.read_bytes()
    ref = load_store(path)
    ref_part = _read_unchecked(data)
    assert ref_part is not None
    size = len(data)
    flips = [(f"spread {k}", round(k * (size - 1) / 39), k % 8) for k in range(40)]
    flips += [(name, off, 3) for name, off in _targeted(part, data).items()]
    seen = {"unreadable": 0, "changed": 0, "same": 0}
    for name, off, bit in flips:
        bad = bytearray(data)
        bad[off] ^= 1 << bit
        part.write_bytes(bytes(bad))
        with pytest.raises(StoreError) as exc:
            load_store(path)
        msg = str(exc.value)
        assert msg.startswith(f"run store {str(path)!r}: part {part.name} is corrupt"), msg
        assert "delete that part and rerun" in msg and "\n" not in msg
        with pytest.raises(StoreError, match=re.escape(f"part {part.name} is corrupt")):
            RunStore.open(path, dict(ref.attrs), ["z1", "z2", "z3"], 3)
        unchecked = _read_unchecked(bytes(bad))
        kind = ("unreadable" if unchecked is None
                else "same" if _same(unchecked, ref_part) else "changed")
        if name.startswith("spread"):
            seen[kind] += 1
        elif name != "superblock":
            assert kind == "changed", (name, kind)  # read silently wrong without checksum
    part.write_bytes(data)
    assert sum(seen.values()) == 40
    assert seen["unreadable"] < 40  # without checksums some flips are read (12 measured)
    xr.testing.assert_identical(load_store(path), ref)
    # the recovery the message gives: delete the part, resume recomputes its runs
    part.unlink()
    ev = Counting(seed=5, fail_every=5)
    ds = sample_virtual_tests(n=16, out=path, seed=5, evaluator=ev, progress=False)
    assert ev.calls == list(range(8, 16))
    np.testing.assert_array_equal(ds["flutter_speed"].values, ref["flutter_speed"].values)
    np.testing.assert_array_equal(ds["features"].values, ref["features"].values)


IDENT = {"deck_sha256": "x", "sampler_version": "s", "model_generator_version": "m",
         "seed": 0, "damage": "none"}


def test_reader_lists_again_when_a_merge_deletes_a_part_under_it(tmp_path, monkeypatch) -> None:
    from flutterrisk.virtual_tests import store as store_mod

    path = tmp_path / "s.nc"
    with RunStore.open(path, IDENT, ["a"], 1) as st:
        for i in range(3):
            st.add([RunResult(i, np.array([0.1 * i]), flutter_speed=200.0 + i)])
            st.flush()
    real, calls = store_mod._read_nc, []

    def vanishing(f, *a, **k):  # the first read of each listing: deleted by a merge
        calls.append(f.name)
        if len(calls) in (1, 5):
            raise FileNotFoundError(2, "No such file or directory", str(f))
        return real(f, *a, **k)

    monkeypatch.setattr(store_mod, "_read_nc", vanishing)
    np.testing.assert_array_equal(load_store(path)["flutter_speed"].values, [200, 201, 202])
    monkeypatch.setattr(store_mod, "_read_nc", lambda f, *a, **k: (_ for _ in ()).throw(
        FileNotFoundError(2, "No such file or directory", str(f))))
    with pytest.raises(StoreError, match=r"part part-000000-000000-\w+\.nc vanished while "
                                         r"reading, 5 times"):
        load_store(path)


def test_file_system_without_locks_warns_and_writes(tmp_path, monkeypatch) -> None:
    import errno
    import fcntl

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(fcntl, "flock", no_locks)
    path = tmp_path / "s.nc"
    with pytest.warns(RuntimeWarning, match="nothing stops two writers"):
        st = RunStore.open(path, IDENT, ["a"], 1)
    with st:
        st.add([RunResult(0, np.array([0.5]), flutter_speed=210.0)])
        st.flush()
    assert load_store(path)["flutter_speed"].values.tolist() == [210.0]
    st.add([RunResult(1, np.array([0.7]), flutter_speed=211.0)])
    with pytest.raises(StoreError, match="was closed"):
        st.flush()
