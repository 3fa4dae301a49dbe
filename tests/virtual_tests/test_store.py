"""Run store: atomic writes, resume, identity checks, SIGKILL safety."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from _toy import ToyEvaluator, expected_speed

from _scripts import load_script
from flutterrisk.errors import InputError, StoreError
from flutterrisk.virtual_tests import store as store_mod
from flutterrisk.virtual_tests.sample import sample_virtual_tests
from flutterrisk.virtual_tests.store import (
    RunResult,
    RunStore,
    compact_store,
    load_store,
    open_store,
)

HERE = Path(__file__).resolve().parent


class Counting(ToyEvaluator):
    calls: list[int]

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.calls = []

    def __call__(self, index: int) -> RunResult:
        self.calls.append(index)
        return super().__call__(index)


def test_resume_computes_only_missing_and_matches_fresh(tmp_path) -> None:
    out = tmp_path / "runs.nc"
    ev = Counting(seed=3)
    ds10 = sample_virtual_tests(n=10, out=out, seed=3, evaluator=ev, progress=False,
                                chunk_size=3)
    assert ev.calls == list(range(10)) and ds10.sizes["run"] == 10
    ev2 = Counting(seed=3)
    ds = sample_virtual_tests(n=25, out=out, seed=3, evaluator=ev2, progress=False)
    assert ev2.calls == list(range(10, 25))
    fresh = sample_virtual_tests(n=25, out=tmp_path / "fresh.nc", seed=3,
                                 evaluator=ToyEvaluator(seed=3), progress=False, chunk_size=7)
    np.testing.assert_array_equal(ds["flutter_speed"].values, fresh["flutter_speed"].values)
    np.testing.assert_array_equal(ds["features"].values, fresh["features"].values)
    assert ds["flutter_speed"].values[4] == expected_speed(3, 4)
    on_disk = load_store(out)
    assert on_disk.attrs["deck_sha256"] == "toy-deck" and on_disk.attrs["seed"] == 3
    assert list(on_disk["feature"].values) == ["z1", "z2", "z3"]
    assert set(on_disk["mechanism_class"].values) <= {"fin", "rudder"}
    ev3 = Counting(seed=3)
    sample_virtual_tests(n=25, out=out, seed=3, evaluator=ev3, progress=False)
    assert ev3.calls == []


@pytest.mark.parametrize(
    ("change", "match"),
    [
        ({"deck_sha": "another-deck"}, "deck_sha256 = 'toy-deck'"),
        ({"version": "toy 2"}, "model_generator_version"),
    ],
)
def test_refuses_other_deck_or_generator(tmp_path, change, match) -> None:
    out = tmp_path / "runs.nc"
    sample_virtual_tests(n=3, out=out, seed=1, evaluator=ToyEvaluator(seed=1), progress=False)
    with pytest.raises(StoreError, match=f"refusing to append.*{match}"):
        sample_virtual_tests(n=6, out=out, seed=1, evaluator=ToyEvaluator(seed=1, **change),
                             progress=False)


def test_refuses_other_seed_damage_and_non_store(tmp_path) -> None:
    out = tmp_path / "runs.nc"
    sample_virtual_tests(n=3, out=out, seed=1, evaluator=ToyEvaluator(seed=1), progress=False)
    with pytest.raises(StoreError, match="seed"):
        sample_virtual_tests(n=3, out=out, seed=2, evaluator=ToyEvaluator(seed=2),
                             progress=False)
    with pytest.raises(StoreError, match="damage"):
        sample_virtual_tests(n=3, out=out, seed=1, damage="random",
                             evaluator=ToyEvaluator(seed=1), progress=False)
    junk = tmp_path / "junk.nc"
    junk.write_bytes(b"not a netcdf file")
    with pytest.raises(StoreError, match="not a readable run store"):
        sample_virtual_tests(n=3, out=junk, seed=1, evaluator=ToyEvaluator(seed=1),
                             progress=False)


def test_failures_are_kept_with_reason(tmp_path) -> None:
    ds = sample_virtual_tests(n=12, out=tmp_path / "f.nc", seed=0, progress=False,
                              evaluator=ToyEvaluator(seed=0, fail_every=4))
    st = ds["status"].values.astype(str)
    assert list(np.flatnonzero(st == "failed")) == [3, 7, 11]
    reason = str(ds["reason"].sel(run=7).values)
    assert "RuntimeError: toy failure in run 7" in reason
    assert np.isnan(ds["flutter_speed"].sel(run=7))
    assert np.isfinite(ds["flutter_speed"].sel(run=8))


def test_sigkill_never_corrupts_and_resume_completes(tmp_path) -> None:
    out = tmp_path / "killed.nc"
    env = {**os.environ, "PYTHONPATH": f"{HERE}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    cmd = [sys.executable, str(HERE / "_toy.py"), str(out), "120"]
    seen = []
    for delay in (1.5, 2.2):  # two kills at different moments
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL)
        t0 = time.time()
        while not out.exists() and time.time() - t0 < 30:
            time.sleep(0.05)
        time.sleep(delay)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        ds = load_store(out)  # never corrupt: always a complete, readable store
        n_done = ds.sizes["run"]
        assert 0 < n_done < 120
        seen.append(n_done)
        for i in ds["run"].values[:5]:
            assert ds["flutter_speed"].sel(run=i) == expected_speed(5, int(i))
        # only complete parts (and temporary files of the killed write) in the folder
        for f in out.iterdir():
            assert f.name.startswith("part-") or (f.name.startswith(".part-")
                                                  and f.name.endswith(".tmp")), f.name
    assert seen[1] >= seen[0]  # finished runs are kept across kills
    ev = Counting(seed=5)
    ds = sample_virtual_tests(n=120, out=out, seed=5, evaluator=ev, progress=False)
    assert len(ev.calls) == 120 - seen[1]
    assert ds.sizes["run"] == 120
    ref = np.array([expected_speed(5, i) for i in range(120)])
    np.testing.assert_array_equal(ds["flutter_speed"].values, ref)
    assert not [f for f in out.iterdir() if f.name.startswith(".")]  # leftovers removed
    np.testing.assert_array_equal(load_store(out)["flutter_speed"].values, ref)


def test_dataset_roundtrip_types(tmp_path) -> None:
    st = RunStore.open(tmp_path / "s.nc", {"deck_sha256": "x", "sampler_version": "s",
                                           "model_generator_version": "m", "seed": 0,
                                           "damage": "none"}, ["a"], 2)
    st.add([RunResult(0, np.array([0.5]), mechanism="fin", warnings=("w1", "w2"),
                      natural_frequencies=np.array([1.0, 2.0, 3.0]))])
    st.flush()
    ds = load_store(tmp_path / "s.nc")
    assert str(ds["warnings"].values[0]) == "w1; w2"
    np.testing.assert_array_equal(ds["natural_frequencies"].values, [[1.0, 2.0]])
    # the part on disk is plain NetCDF with the same content
    (part,) = sorted((tmp_path / "s.nc").glob("part-*.nc"))
    raw = xr.open_dataset(part, engine="h5netcdf").load()
    assert str(raw["warnings"].values[0]) == "w1; w2"
    np.testing.assert_array_equal(raw["natural_frequencies"].values, [[1.0, 2.0]])


IDENT = {"deck_sha256": "x", "sampler_version": "s", "model_generator_version": "m",
         "seed": 0, "damage": "none"}


def _results(indices) -> list[RunResult]:
    return [RunResult(i, np.array([float(i), -float(i)]), flutter_speed=100.0 + i,
                      mechanism_class="fin" if i % 2 else "rudder",
                      natural_frequencies=np.array([1.0, 2.0 + i]))
            for i in indices]


@pytest.mark.parametrize(("chunk", "n"), [(1, 40), (8, 200), (5, 77)])
def test_flush_writes_only_new_runs_and_keeps_few_parts(tmp_path, monkeypatch, chunk,
                                                        n) -> None:
    """Append-only: a flush writes its chunk (plus size-tiered merges), so each run is
    written O(log n) times, not O(n) as when the whole file was rewritten; the folder
    holds O(log n) parts."""
    written: list[int] = []
    real = store_mod.write_part

    def counting(ds, folder, first, last):
        written.append(int(ds.sizes["run"]))
        return real(ds, folder, first, last)

    monkeypatch.setattr(store_mod, "write_part", counting)
    t = store_mod._FAN_IN
    path = tmp_path / "s.nc"
    st = RunStore.open(path, IDENT, ["a", "b"], 2)
    n_flushes = 0
    for i0 in range(0, n, chunk):
        before = len(written)
        st.add(_results(range(i0, min(i0 + chunk, n))))
        st.flush()
        n_flushes += 1
        assert written[before] == min(chunk, n - i0)  # the new part: its runs only
        sizes = [p.n_runs for p in st._parts]
        assert sorted(f.name for f in path.iterdir()) == sorted(
            p.path.name for p in st._parts)
        assert sum(sizes) == min(i0 + chunk, n)
        # any T consecutive parts shrink by more than T -> O(log n) parts
        assert all(sizes[k] > t * sizes[k + t - 1] for k in range(len(sizes) - t + 1)), sizes
        assert len(sizes) == st.n_parts <= (t - 1) * (np.log(n / chunk) / np.log(t) + 1) + t
    # equal chunks: a merge of T parts grows a run's part >= (2T - 1) / T times, so each
    # run is written <= log(flushes) / log((2T - 1) / T) + 1 times
    assert sum(written) <= n * (np.log(n_flushes) / np.log((2 * t - 1) / t) + 1)
    assert sum(written) < chunk * n_flushes * (n_flushes + 1) / 2 / 3  # rewrite-all / 3
    ds = load_store(path)
    np.testing.assert_array_equal(ds["run"].values, np.arange(n))
    np.testing.assert_array_equal(ds["flutter_speed"].values, 100.0 + np.arange(n))
    np.testing.assert_array_equal(ds["natural_frequencies"].values[:, 1], 2.0 + np.arange(n))
    assert ds.attrs["deck_sha256"] == "x"
    xr.testing.assert_identical(open_store(path), ds)
    st.close()
    again = RunStore.open(path, IDENT, ["a", "b"], 2)
    assert again.done == set(range(n)) and again.missing(n + 2) == [n, n + 1]


def _ranges(folder: Path) -> list[str]:
    """Names of the part files of ``folder`` without their checksum, sorted."""
    names = []
    for f in folder.iterdir():
        m = re.fullmatch(r"(part-\d{6}-\d{6})-[0-9a-f]{32}\.nc", f.name)
        assert m, f.name  # every part written now carries its checksum
        assert f.name.endswith(f"-{store_mod._digest(f.read_bytes())}.nc")
        names.append(m.group(1) + ".nc")
    return sorted(names)


def _part(folder: Path, first: int, last: int | None = None) -> Path:
    (f,) = folder.glob(f"part-{first:06d}-{first if last is None else last:06d}-*.nc")
    return f


def test_interrupted_merge_and_stale_temp_files_are_ignored_then_removed(tmp_path) -> None:
    path = tmp_path / "s.nc"
    st = RunStore.open(path, IDENT, ["a", "b"], 2)
    for i0 in range(0, 16, 2):  # 8 flushes: merged into one part
        st.add(_results(range(i0, i0 + 2)))
        st.flush()
    st.close()
    assert _ranges(path) == ["part-000000-000007.nc"]
    ref = load_store(path)
    # a kill between writing a merged part and deleting its sources leaves them behind
    src = RunStore.open(tmp_path / "other.nc", IDENT, ["a", "b"], 2)
    src.add(_results(range(2)))
    src.flush()
    leftover = _part(tmp_path / "other.nc", 0)
    os.replace(leftover, path / leftover.name.replace("part-000000-000000", "part-000003-000003"))
    (path / ".part-000008-000008.nc.abcd.tmp").write_bytes(b"half a file")
    xr.testing.assert_identical(load_store(path), ref)
    st2 = RunStore.open(path, IDENT, ["a", "b"], 2)
    assert sorted(f.name for f in path.iterdir()) == [_part(path, 0, 7).name]
    st2.add(_results(range(16, 18)))
    st2.flush()
    np.testing.assert_array_equal(load_store(path)["run"].values, np.arange(18))
    assert _ranges(path) == ["part-000000-000007.nc", "part-000008-000008.nc"]


def test_part_inside_another_with_runs_of_its_own_is_refused_not_dropped(tmp_path) -> None:
    """A part whose flush range lies inside another's is dropped as a merge leftover only
    when its runs are all in the other: two writers' parts of one range are refused."""
    path = tmp_path / "s.nc"
    with RunStore.open(path, IDENT, ["a", "b"], 2) as st:
        st.add(_results(range(3)))
        st.flush()
    with RunStore.open(tmp_path / "o.nc", IDENT, ["a", "b"], 2) as other:
        other.add(_results(range(3, 6)))  # other runs, the same flush number 0
        other.flush()
    f = _part(tmp_path / "o.nc", 0)
    os.replace(f, path / f.name)
    with pytest.raises(StoreError, match=r"overlap.*two writers"):
        load_store(path)
    with pytest.raises(StoreError, match="overlap"):
        RunStore.open(path, IDENT, ["a", "b"], 2)
    assert len(list(path.glob("part-*.nc"))) == 2  # nothing deleted


def test_folder_of_earlier_version_without_checksums_reads_and_resumes(tmp_path) -> None:
    """Parts named ``part-FFFFFF-LLLLLL.nc`` (no checksum, earlier versions) are read as
    they are; new parts beside them carry their checksum."""
    path = tmp_path / "s.nc"
    with RunStore.open(path, IDENT, ["a", "b"], 2) as st:
        for i0 in range(0, 9, 3):
            st.add(_results(range(i0, i0 + 3)))
            st.flush()
    for f in path.glob("part-*.nc"):  # the same bytes, the names of earlier versions
        f.rename(path / re.sub(r"-[0-9a-f]{32}\.nc$", ".nc", f.name))
    assert sorted(f.name for f in path.iterdir()) == [
        "part-000000-000000.nc", "part-000001-000001.nc", "part-000002-000002.nc"]
    np.testing.assert_array_equal(load_store(path)["run"].values, np.arange(9))
    with RunStore.open(path, IDENT, ["a", "b"], 2) as st:
        assert st.missing(12) == [9, 10, 11]
        st.add(_results(range(9, 12)))
        st.flush()
    assert re.fullmatch(r"part-000003-000003-[0-9a-f]{32}\.nc", _part(path, 3).name)
    ds = load_store(path)
    np.testing.assert_array_equal(ds["flutter_speed"].values, 100.0 + np.arange(12))


def test_store_folder_appears_with_its_first_part(tmp_path, monkeypatch) -> None:
    """A kill during the first flush leaves no store (only a temporary folder beside it,
    removed by the next writer)."""
    path = tmp_path / "s.nc"
    st = RunStore.open(path, IDENT, ["a", "b"], 2)
    st.add(_results(range(3)))

    def killed(ds, folder, first, last):
        (Path(folder) / store_mod._part_name(first, last)).write_bytes(b"half a part")
        raise KeyboardInterrupt  # stands for the kill: nothing after this runs

    monkeypatch.setattr(store_mod, "write_part", killed)
    monkeypatch.setattr(store_mod.shutil, "rmtree", lambda *a, **k: None)  # killed: no cleanup
    with pytest.raises(KeyboardInterrupt):
        st.flush()
    monkeypatch.undo()
    assert not path.exists() and len(list(tmp_path.glob(f".s.nc.*{store_mod._NEW_DIR}"))) == 1
    with pytest.raises(InputError, match="not found"):
        load_store(path)
    st.close()
    st2 = RunStore.open(path, IDENT, ["a", "b"], 2)
    assert st2.done == set() and not list(tmp_path.glob(f".s.nc.*{store_mod._NEW_DIR}"))
    st2.add(_results(range(3)))
    st2.flush()
    assert _ranges(path) == ["part-000000-000000.nc"]


def test_foreign_or_overlapping_parts_refused(tmp_path) -> None:
    path = tmp_path / "s.nc"
    st = RunStore.open(path, IDENT, ["a", "b"], 2)
    st.add(_results(range(4)))
    st.flush()
    other = RunStore.open(tmp_path / "o.nc", {**IDENT, "seed": 9}, ["a", "b"], 2)
    other.add(_results(range(4, 8)))
    other.flush()
    st.close()
    f = _part(tmp_path / "o.nc", 0)
    f1 = path / f.name.replace("part-000000-000000", "part-000001-000001")
    os.replace(f, f1)
    f0 = _part(path, 0)
    with pytest.raises(StoreError, match=re.escape(f"part {f0.name} has seed = 0")):
        load_store(path)
    with pytest.raises(StoreError, match=re.escape(f"(part {f1.name})") + ".*seed"):
        RunStore.open(path, IDENT, ["a", "b"], 2)
    os.replace(f1, path / f1.name.replace("part-000001-000001", "part-000000-000003"))
    f0.rename(path / f0.name.replace("part-000000-000000", "part-000002-000005"))
    with pytest.raises(StoreError, match="overlap"):
        load_store(path)
    junk = tmp_path / "folder"
    junk.mkdir()
    (junk / "notes.txt").write_text("x")
    with pytest.raises(StoreError, match="folder but not a run store"):
        load_store(junk)
    with pytest.raises(StoreError, match="folder but not a run store"):
        RunStore.open(junk, IDENT, ["a", "b"], 2)
    with pytest.raises(InputError, match="not found"):
        load_store(tmp_path / "nope.nc")


def _single_file_store(tmp_path, n: int) -> Path:
    """A single-file store written by the earlier RunStore (its writing code is kept as
    the baseline ``RewriteAllStore`` of benchmarks/bench_store.py), in two flushes."""
    bench = load_script("benchmarks/bench_store.py", "bench_store")
    old = bench.RewriteAllStore(tmp_path / "single.nc", IDENT, ["a", "b"], 2)
    for part in (range(n // 2), range(n // 2, n)):
        old.add(_results(part))
        old.flush()
    assert (tmp_path / "single.nc").is_file()
    return tmp_path / "single.nc"


def test_single_file_store_is_read_and_resumed_as_a_folder(tmp_path) -> None:
    f = _single_file_store(tmp_path, 6)
    ds = load_store(f)
    np.testing.assert_array_equal(ds["run"].values, np.arange(6))
    st = RunStore.open(f, IDENT, ["a", "b"], 2)
    assert st.missing(9) == [6, 7, 8] and st.n_parts == 1
    st.flush()  # nothing new: the file stays a file
    assert f.is_file()
    st.add(_results(range(6, 9)))
    st.flush()
    assert f.is_dir()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".single")] == [
        ".single.nc.lock"]  # the writer lock stays (removing it would race)
    out = load_store(f)
    np.testing.assert_array_equal(out["run"].values, np.arange(9))
    np.testing.assert_array_equal(out["flutter_speed"].values, 100.0 + np.arange(9))


@pytest.mark.parametrize("stage", ["folder_built", "file_moved_aside", "backup_only"])
def test_conversion_killed_midway_recovers(tmp_path, stage) -> None:
    """A kill at each step of :func:`_convert_single_file` loses nothing."""
    f = _single_file_store(tmp_path, 5)
    ref = load_store(f)
    backup, tmpdir = store_mod._legacy_paths(f)
    if stage in ("folder_built", "file_moved_aside"):
        tmpdir.mkdir()
        os.link(f, tmpdir / "part-000000-000000.nc")
    if stage in ("file_moved_aside", "backup_only"):
        os.replace(f, backup)
    xr.testing.assert_identical(load_store(f), ref)  # readers see the runs meanwhile
    st = RunStore.open(f, IDENT, ["a", "b"], 2)
    assert st.done == set(range(5))
    assert not tmpdir.exists() and not backup.exists()
    st.add(_results(range(5, 7)))
    st.flush()
    np.testing.assert_array_equal(load_store(f)["run"].values, np.arange(7))


def test_compact_store_writes_one_file_equal_to_the_folder(tmp_path) -> None:
    path = tmp_path / "s.nc"
    st = RunStore.open(path, IDENT, ["a", "b"], 2)
    for i0 in range(0, 30, 3):
        st.add(_results(range(i0, min(i0 + 3, 30))))
        st.flush()
    assert st.n_parts > 1
    out = compact_store(path, tmp_path / "all.nc")
    assert (tmp_path / "all.nc").is_file()
    with xr.open_dataset(tmp_path / "all.nc", engine="h5netcdf") as plain:
        xr.testing.assert_identical(plain.load(), load_store(path))
    xr.testing.assert_identical(out, load_store(path))
    with pytest.raises(InputError, match="is the store itself"):
        compact_store(path, path)
    with pytest.raises(InputError, match="is a folder"):
        compact_store(path, tmp_path)


def test_soft_crossing_flag_and_peak_are_kept_and_absent_in_earlier_stores(tmp_path) -> None:
    """``soft`` / ``peak_damping`` of the critical crossing (flutter.crossing) round-trip;
    runs of a part written before they existed (variables absent) read back as NaN, so
    "not recorded" is never mistaken for "not soft"."""
    path = tmp_path / "s.nc"
    old = _results(range(3))
    with RunStore.open(path, IDENT, ["a", "b"], 2) as st:
        st.add(old)
        st.flush()
    (f,) = path.glob("part-*.nc")
    ds = xr.load_dataset(f).drop_vars(["soft", "peak_damping"])  # an earlier version's part
    f.unlink()
    ds.to_netcdf(path / "part-000000-000000.nc", engine="h5netcdf")
    new = _results(range(3, 5))
    new[0].soft, new[0].peak_damping = True, 1e-4
    with RunStore.open(path, IDENT, ["a", "b"], 2) as st:
        st.add(new)
        st.flush()
    got = load_store(path)
    np.testing.assert_array_equal(got["soft"].values, [np.nan, np.nan, np.nan, 1.0, 0.0])
    np.testing.assert_array_equal(got["peak_damping"].values,
                                  [np.nan, np.nan, np.nan, 1e-4, np.nan])
