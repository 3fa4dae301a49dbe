"""``flutterrisk demo``: the validation table and its JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import flutterrisk.problems.cases as cases
from flutterrisk.cli import main


def _check_rows(rows: list[dict]) -> None:
    by = {(r["case"], r["method"], r["kind"]): r for r in rows}
    ts = by[("typical-section", "pk", "flutter")]
    assert ts["velocity"] == pytest.approx(2.18, rel=0.01)
    assert abs(ts["error_velocity_pct"]) < 1.0
    assert by[("typical-section", "pk", "divergence")]["velocity"] == pytest.approx(2.8284,
                                                                                    rel=1e-4)
    g = by[("goland", "pk", "flutter")]
    assert abs(g["error_velocity_pct"]) < 2.0 and abs(g["error_frequency_pct"]) < 2.0
    b = by[("bah-qhh", "pk", "flutter")]
    assert abs(b["error_velocity_pct"]) < 1.0 and b["mode"] == 4
    assert "bah_plane_qhh.f06:2175" in b["source"]


def test_demo_pk_rows(tmp_path: Path, capsys: pytest.CaptureFixture,
                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The demo with p-k only (the state-space row is in the slow test)."""
    full = cases.validation_table
    monkeypatch.setattr(cases, "validation_table", lambda methods=None: full(
        {"typical-section": ("pk",), "goland": ("pk",), "bah-qhh": ("pk",)}))
    out = tmp_path / "demo.json"
    assert main(["demo", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "ours V" in text and "Hodges & Pierce" in text and "Goland" in text
    _check_rows(json.loads(out.read_text())["rows"])


def test_demo_fails_loudly_on_solver_error(capsys: pytest.CaptureFixture,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    full = cases.validation_table
    monkeypatch.setattr(cases, "validation_table",
                        lambda methods=None: full({"goland": ("no-such-method",)}))
    assert main(["demo"]) == 3  # exit status 3: a validation case failed
    assert "FAILED" in capsys.readouterr().out


@pytest.mark.slow
def test_demo_full(tmp_path: Path) -> None:
    out = tmp_path / "demo.json"
    assert main(["demo", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    _check_rows(rows)
    ss = [r for r in rows if r["method"] == "ss" and r["kind"] == "flutter"]
    assert ss and abs(ss[0]["error_velocity_pct"]) < 2.0
