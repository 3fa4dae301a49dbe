"""``flutterrisk modes`` command."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.cli import main
from flutterrisk.io.f06 import read_real_eigenvalues


def test_modes_cli_bah_plane(nastran_dir: Path, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "m.json"
    rc = main(["modes", str(nastran_dir / "bah_plane" / "bah_plane.bdf"), "--n-modes", "6",
               "--mass", "--json", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "CYCLES" in text
    data = json.loads(out.read_text())
    ref = read_real_eigenvalues(nastran_dir / "bah_plane" / "bah_plane.f06")[0]
    assert len(data["modes"]) == 6
    for m, f in zip(data["modes"][2:], ref.cycles[2:6], strict=True):
        assert m["frequency_hz"] == pytest.approx(f, rel=0.01)


def test_modes_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["modes", str(tmp_path / "missing.bdf")]) == 1
    assert "does not exist" in capsys.readouterr().err
    p = tmp_path / "bad.bdf"
    p.write_text("SOL 103\nCEND\nBEGIN BULK\nGRID,1,,0.,0.,0.\nCBAR,1,9,1,1,0.,0.,1.\nENDDATA\n")
    assert main(["modes", str(p)]) == 1
    assert "CBAR 1" in capsys.readouterr().err


def test_modes_cli_mass(nastran_dir: Path, tmp_path: Path) -> None:
    """--mass: total mass of bah_plane = sum of its 11 CONM2 (structure_bah.inc)."""
    out = tmp_path / "m.json"
    assert main(["modes", str(nastran_dir / "bah_plane" / "bah_plane.bdf"), "--n-modes", "3",
                 "--mass", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    total = 7864.8 + 2 * (1364.8 + 2305.2 + 949.2 + 768.4 + 153.68)
    assert data["mass_properties"]["mass"] == pytest.approx(total, rel=1e-12)


def _beam_deck(path: Path) -> Path:
    """1 m aluminium beam, 10 CBAR: subcases 1 and 3 clamp grid 1, subcase 2 both ends."""
    lines = ["SOL 103", "CEND", "METHOD = 1", "SUBCASE 1", "  SPC = 1", "SUBCASE 2",
             "  SPC = 2", "SUBCASE 3", "  SPC = 1", "BEGIN BULK", "EIGRL,1,,,4"]
    lines += [f"GRID,{i},,{0.1 * (i - 1):.1f},0.,0." for i in range(1, 12)]
    lines += [f"CBAR,{i},1,{i},{i + 1},0.,0.,1." for i in range(1, 11)]
    lines += ["PBAR,1,1,0.01,1.e-5,2.e-5,3.e-5", "MAT1,1,7.e10,,0.3,2700.",
              "SPC1,1,123456,1", "SPC1,2,123456,1,11", "ENDDATA"]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_modes_every_subcase_by_default(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """No --subcase: one table per (SPC, MPC, METHOD); --subcase N: that one only.

    Euler-Bernoulli beam, f = (beta L)^2 / (2 pi L^2) sqrt(EI / (rho A)) with
    EI = 7e10 * 1e-5, rho A = 2700 * 0.01, L = 1: cantilever (beta L)^2 = 3.5160,
    clamped-clamped 22.373 (Blevins, Formulas for natural frequency, table 8-1);
    10 lumped-mass elements are within 1 %.
    """
    deck = _beam_deck(tmp_path / "beam.bdf")
    out = tmp_path / "m.json"
    assert main(["modes", str(deck), "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "subcases 1, 3" in text and "subcase 2 (" in text
    data = json.loads(out.read_text())
    assert data["subcase"] is None
    assert [e["subcases"] for e in data["subcases"]] == [[1, 3], [2]]
    assert data["modes"] == data["subcases"][0]["modes"]
    scale = (7e10 * 1e-5 / (2700 * 0.01)) ** 0.5 / (2 * np.pi)
    f_cant = [m["frequency_hz"] for m in data["subcases"][0]["modes"]]
    f_cc = [m["frequency_hz"] for m in data["subcases"][1]["modes"]]
    assert f_cant[0] == pytest.approx(3.5160 * scale, rel=0.01)
    assert f_cant[1] == pytest.approx(3.5160 * scale * 2 ** 0.5, rel=0.01)  # I2 = 2 I1
    assert f_cc[0] == pytest.approx(22.373 * scale, rel=0.01)
    one = tmp_path / "one.json"
    assert main(["modes", str(deck), "--subcase", "2", "--json", str(one)]) == 0
    d2 = json.loads(one.read_text())
    assert d2["subcase"] == 2 and d2["modes"] == data["subcases"][1]["modes"]
