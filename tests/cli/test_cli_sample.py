"""``flutterrisk sample``: thin CLI over sample_virtual_tests."""

from __future__ import annotations

import json

import pytest

from flutterrisk.cli import main
from virtual_tests import _decks

coarse_deck = _decks.coarse_deck  # shared fixture


def test_sample_writes_store_and_json(coarse_deck, tmp_path, capsys) -> None:
    out, js = tmp_path / "runs.nc", tmp_path / "s.json"
    rc = main(["sample", str(coarse_deck), "--n-runs", "1", "--out", str(out),
               "--seed", "2", "--no-progress", "--json", str(js)])
    assert rc == 0
    assert out.exists()
    data = json.loads(js.read_text())
    assert data["n_runs"] == 1 and data["attrs"]["seed"] == 2
    assert "flutter_speed" in data and "by_mechanism" in data
    assert "1 runs" in capsys.readouterr().out
    # rerun with the same arguments: nothing to compute, same store
    assert main(["sample", str(coarse_deck), "--n-runs", "1", "--out", str(out),
                 "--seed", "2", "--no-progress"]) == 0
    # a different seed is refused with the reason
    assert main(["sample", str(coarse_deck), "--n-runs", "1", "--out", str(out),
                 "--seed", "3", "--no-progress"]) == 1
    assert "refusing to append" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--damage", "size=-3mm"], "negative damage size"),
        (["--damage", "depth=3"], "unknown key"),
        (["--n-runs", "0"], "n must be"),
    ],
)
def test_bad_arguments(coarse_deck, tmp_path, capsys, args, message) -> None:
    rc = main(["sample", str(coarse_deck), "--out", str(tmp_path / "x.nc"),
               "--no-progress", *args])
    assert rc == 1
    assert message in capsys.readouterr().err


def test_missing_model(tmp_path, capsys) -> None:
    assert main(["sample", str(tmp_path / "nope.bdf"), "--no-progress"]) == 1
    assert "deck not found" in capsys.readouterr().err
