"""``flutterrisk flutter``: built-in cases, JSON content, plots, bad arguments."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.cli import main


def _run(args: list[str]) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return main(args)


def test_typical_section_json_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out, png = tmp_path / "ts.json", tmp_path / "ts.png"
    assert _run(["flutter", "--case", "typical-section", "--json", str(out),
                 "--plot", str(png)]) == 0
    text = capsys.readouterr().out
    assert "POINT =   2" in text and "VELOCITY" in text and "flutter at V = 2.18" in text
    d = json.loads(out.read_text())
    assert d["case"] == "typical-section" and d["method"] == "pk"
    fp = d["flutter_points"][0]
    for key in ("velocity", "frequency_hz", "density", "mach", "mode", "mechanism",
                "reduced_velocity"):
        assert key in fp
    assert fp["reduced_velocity"] == pytest.approx(2.18, rel=0.01)
    assert 2 * np.pi * fp["frequency_hz"] == pytest.approx(0.65, rel=0.01)
    assert d["divergence_points"][0]["reduced_velocity"] == pytest.approx(np.sqrt(8), rel=1e-4)
    assert len(d["modes"]) == 2 and len(d["modes"][0]["damping"]) == len(d["velocities"])
    assert d["reference"]["flutter_reduced_velocity"] == 2.18
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_goland_quiet(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "g.json"
    assert _run(["flutter", "--case", "goland", "--quiet", "--json", str(out)]) == 0
    assert "1st bending" in capsys.readouterr().out
    d = json.loads(out.read_text())
    fp = d["flutter_points"][0]
    assert fp["velocity"] == pytest.approx(137.2, rel=0.02)
    assert "reduced_velocity" not in fp
    assert d["units"]["velocity"] == "m/s"


def test_bah_qhh(tmp_path: Path) -> None:
    out = tmp_path / "b.json"
    assert _run(["flutter", "--case", "bah-qhh", "--quiet", "--json", str(out)]) == 0
    d = json.loads(out.read_text())
    first = min(d["flutter_points"], key=lambda p: p["velocity"])
    assert first["mode"] == 4
    assert first["velocity"] == pytest.approx(d["reference"]["flutter_velocity"], rel=0.01)
    assert first["density"] == pytest.approx(1.225) and first["mach"] == pytest.approx(0.2)


@pytest.mark.parametrize(("args", "match"), [
    (["flutter", "--case", "goland", "--subcase", "2"], "--subcase applies to a DECK"),
    (["flutter", "--case", "goland", "--tol", "5"], "--tol"),
    (["flutter", "--case", "goland", "--plot", "x.gif"], "must end in .png"),
])
def test_bad_arguments(args: list[str], match: str, capsys: pytest.CaptureFixture,
                       tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert _run(args) == 1
    assert match in capsys.readouterr().err


def test_unknown_case_rejected_by_parser() -> None:
    with pytest.raises(SystemExit):
        _run(["flutter", "--case", "nope"])


def test_deck_json(tmp_path: Path, nastran_dir: Path, capsys: pytest.CaptureFixture) -> None:
    """A deck goes through flutterrisk.problems.deck.flutter_deck; its to_dict() is written."""
    out = tmp_path / "deck.json"
    assert _run(["flutter", str(nastran_dir / "pt145/pt145.bdf"), "--json", str(out)]) == 0
    assert "SUBCASE 1" in capsys.readouterr().out
    d = json.loads(out.read_text())
    sc = d["subcases"][0]
    assert sc["method"] == "KE" and sc["mach"] == pytest.approx(0.45)
    assert len(sc["modes_hz"]) == 3
    for p in sc["flutter_points"]:
        assert np.isfinite(p["velocity"]) and p["frequency_hz"] > 0


def test_deck_and_case_exclusive(nastran_dir: Path, capsys: pytest.CaptureFixture) -> None:
    assert _run(["flutter", str(nastran_dir / "pt145/pt145.bdf"), "--case", "goland"]) == 1
    assert "either a DECK or --case" in capsys.readouterr().err
