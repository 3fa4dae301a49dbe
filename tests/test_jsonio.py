"""flutterrisk.jsonio: the one JSON writer (conversion, NaN -> null, atomic writes)."""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.jsonio import check_writable, dumps, to_jsonable, write_json


@dataclasses.dataclass
class _Point:
    velocity: float
    mode: int
    where: Path


class _Colour(enum.Enum):
    RED = "red"


class _HasToDict:
    def to_dict(self) -> dict:
        return {"a": np.float32(0.5)}


@pytest.mark.parametrize(("value", "expected"), [
    (float("nan"), None),
    (float("inf"), None),
    (-math.inf, None),
    (np.float64("nan"), None),
    (np.array([1.0, np.nan, np.inf]), [1.0, None, None]),
    (np.int64(7), 7),
    (np.bool_(True), True),
    (np.arange(4).reshape(2, 2), [[0, 1], [2, 3]]),
    (1 + 2j, {"real": 1.0, "imag": 2.0}),
    (np.complex128(complex(3, math.nan)), {"real": 3.0, "imag": None}),
    (Path("a/b.json"), "a/b.json"),
    (_Colour.RED, "red"),
    ((1, 2), [1, 2]),
    ({3, 1, 2}, [1, 2, 3]),
    ({1: "x", _Colour.RED: 2}, {"1": "x", "red": 2}),
    (_Point(np.float64(137.0), np.int32(2), Path("x")),
     {"velocity": 137.0, "mode": 2, "where": "x"}),
    (_HasToDict(), {"a": 0.5}),
    ({"nested": [{"v": np.nan}]}, {"nested": [{"v": None}]}),
])
def test_to_jsonable(value: object, expected: object) -> None:
    got = to_jsonable(value)
    assert got == expected
    json.dumps(got, allow_nan=False)  # strict JSON
    assert type(json.loads(json.dumps(got))) is type(expected)


def test_unknown_type_names_type_and_place() -> None:
    with pytest.raises(TypeError, match=r"cannot write a object as JSON \(at \$\.rows\[1\]\.x\)"):
        to_jsonable({"rows": [{}, {"x": object()}]})


def test_dumps_is_strict_json() -> None:
    text = dumps({"v": math.nan})
    assert text == '{\n  "v": null\n}\n'
    assert "NaN" not in dumps([math.nan, math.inf], indent=None)


def test_write_json_creates_parents_and_replaces(tmp_path: Path) -> None:
    p = tmp_path / "a" / "b" / "out.json"
    assert write_json(p, {"x": np.float64(1.5)}) == p
    assert json.loads(p.read_text()) == {"x": 1.5}
    write_json(p, {"x": 2})
    assert json.loads(p.read_text()) == {"x": 2}
    assert sorted(os.listdir(p.parent)) == ["out.json"]  # no temporary file left


def test_write_json_mode_is_that_of_open(tmp_path: Path) -> None:
    """mkstemp makes 0600 files; the result must have what open() gives (0666 - umask)."""
    mask = os.umask(0o022)
    try:
        p = write_json(tmp_path / "m.json", [1])
        assert p is not None and p.stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(mask)


def test_bad_value_leaves_the_old_file(tmp_path: Path) -> None:
    p = tmp_path / "out.json"
    write_json(p, {"ok": 1})
    with pytest.raises(TypeError):
        write_json(p, {"bad": object()})
    assert json.loads(p.read_text()) == {"ok": 1}
    assert os.listdir(tmp_path) == ["out.json"]


def test_write_to_stream(capsys: pytest.CaptureFixture[str]) -> None:
    import sys

    assert write_json(sys.stdout, {"v": np.nan}, indent=None) is None
    assert capsys.readouterr().out == '{"v": null}\n'


@pytest.mark.parametrize(("make", "match"), [
    (lambda d: d / "file.txt" / "out.json", "is not a directory"),
    (lambda d: d / "file.txt" / "deeper" / "out.json", "is not a directory"),
    (lambda d: d, "is a directory"),
])
def test_unwritable_paths(make, match: str, tmp_path: Path) -> None:
    (tmp_path / "file.txt").write_text("x")
    target = make(tmp_path)
    with pytest.raises(InputError, match=match) as exc:
        write_json(target, {"a": 1})
    assert str(target) in str(exc.value) and "\n" not in str(exc.value)
    with pytest.raises(InputError, match=match):
        check_writable(target, what="--json file")
    assert (tmp_path / "file.txt").read_text() == "x"


def test_check_writable_accepts_new_directories(tmp_path: Path) -> None:
    assert check_writable(tmp_path / "new" / "dir" / "x.json") == tmp_path / "new/dir/x.json"
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_check_writable_without_parents_names_the_first_missing_folder(tmp_path: Path
                                                                       ) -> None:
    with pytest.raises(InputError, match=re.escape(
            f"directory {str(tmp_path / 'new')!r} does not exist (create it first)")):
        check_writable(tmp_path / "new" / "dir" / "x.json", "--json file", parents=False)
    assert check_writable(tmp_path / "x.json", parents=False) == tmp_path / "x.json"
    assert not (tmp_path / "new").exists()


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0,
                    reason="root ignores directory permissions")
def test_read_only_directory(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        with pytest.raises(InputError, match="not writable"):
            write_json(ro / "x.json", {})
    finally:
        ro.chmod(0o700)


def test_directory_store_may_be_ok(tmp_path: Path) -> None:
    """A run store kept as a folder (``--out``) passes when ``directory_ok``."""
    assert check_writable(tmp_path, "--out file", directory_ok=True) == tmp_path
    with pytest.raises(InputError, match="is a directory"):
        check_writable(tmp_path, "--out file")
