"""Deck-level features: PBARL/PBEAM, spherical systems, EIGRL ranges, the tail model."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.io.nastran import read_deck
from flutterrisk.settings import REPO_ROOT
from flutterrisk.structures.fe import FEModel

TAIL = REPO_ROOT / "models" / "tail" / "tail.bdf"


def _deck(tmp_path: Path, bulk: list[str], case: str = "SPC = 1\nMETHOD = 1",
          name: str = "m.bdf") -> Path:
    p = tmp_path / name
    p.write_text("SOL 103\nCEND\n" + case + "\nBEGIN BULK\n" + "\n".join(bulk) + "\nENDDATA\n")
    return p


def _beam(prop: list[str], n: int = 8, cd: str = "") -> list[str]:
    lines = [f"GRID,{i + 1},,{0.25 * i!r},0.,0.,{cd}" for i in range(n + 1)]
    lines += [f"CBAR,{i + 1},1,{i + 1},{i + 2},0.,0.,1.,BGG" for i in range(n)]
    return lines + prop + ["MAT1,1,7e10,,0.3,2700.", "SPC1,1,123456,1", "EIGRL,1,,,6"]


def test_pbarl_bar_equals_pbar(tmp_path: Path) -> None:
    """PBARL BAR 0.02 x 0.05 == PBAR with A, I from pyNastran and Roark's J."""
    b, h = 0.02, 0.05
    jj = h * b**3 * (1 / 3 - 0.21 * (b / h) * (1 - b**4 / (12 * h**4)))
    d1 = read_deck(_deck(tmp_path, _beam(["PBARL,1,1,,BAR", f",{b!r},{h!r}"]), name="a.bdf"))
    p = d1.properties[1]
    assert p.a == pytest.approx(b * h)
    assert p.j == pytest.approx(jj)
    assert sorted([p.i1, p.i2]) == pytest.approx(sorted([b * h**3 / 12, h * b**3 / 12]))
    d2 = read_deck(_deck(tmp_path, _beam([f"PBAR,1,1,{b * h!r},{p.i1!r},{p.i2!r},{jj!r}"]),
                         name="b.bdf"))
    f1 = FEModel.from_deck(d1).modes().frequencies_hz
    f2 = FEModel.from_deck(d2).modes().frequencies_hz
    np.testing.assert_allclose(f1, f2, rtol=1e-12)


def test_pbeam_shear_default(tmp_path: Path) -> None:
    """PBEAM (K1 = K2 = 1 by default: shear flexible) is softer than the same PBAR
    (blank K: rigid in shear); with a slender section the difference is small."""
    a, i1, i2, j = 4e-4, 1e-8, 3e-8, 2e-8
    fb = FEModel.from_deck(read_deck(_deck(tmp_path, _beam([f"PBAR,1,1,{a},{i1},{i2},{j}"]),
                                           name="a.bdf"))).modes().frequencies_hz
    fm = FEModel.from_deck(read_deck(_deck(tmp_path, _beam([f"PBEAM,1,1,{a},{i1},{i2},,{j}"]),
                                           name="b.bdf"))).modes().frequencies_hz
    assert np.all(fm <= fb * (1 + 1e-12))
    np.testing.assert_allclose(fm, fb, rtol=2e-3)


def test_spherical_cd(tmp_path: Path) -> None:
    base = FEModel.from_deck(read_deck(_deck(tmp_path, _beam(["PBAR,1,1,1e-3,1e-7,2e-7,1e-7"]),
                                             name="a.bdf"))).modes()
    sph = ["CORD2S,4,0,0.5,0.5,0.5,0.5,0.5,1.5,+S", "+S,1.5,0.5,0.5"]
    res = FEModel.from_deck(read_deck(_deck(
        tmp_path, _beam(["PBAR,1,1,1e-3,1e-7,2e-7,1e-7", *sph], cd="4"), name="b.bdf"))).modes()
    np.testing.assert_allclose(res.frequencies_hz, base.frequencies_hz, rtol=1e-8)


def test_eigrl_frequency_range(tmp_path: Path) -> None:
    """EIGRL V1..V2 without ND: every mode in the range, none outside."""
    lines = _beam(["PBAR,1,1,1e-3,1e-7,2e-7,1e-7"], n=20)
    full = FEModel.from_deck(read_deck(_deck(tmp_path, lines, name="a.bdf"))).modes(n_modes=12)
    f = full.frequencies_hz
    v1, v2 = float(0.5 * (f[1] + f[2])), float(0.5 * (f[7] + f[8]))
    lines = [ln if not ln.startswith("EIGRL") else f"EIGRL,1,{v1!r},{v2!r}" for ln in lines]
    res = FEModel.from_deck(read_deck(_deck(tmp_path, lines, name="b.bdf"))).modes()
    np.testing.assert_allclose(res.frequencies_hz, f[2:8], rtol=1e-8)


def test_tail_model_modes_and_update() -> None:
    """The shipped composite tail (CQUAD4/CTRIA3 + MAT8, CSHEAR, CBAR, CROD, CBUSH,
    RBE2/RBE3, CONM2): clamped, so no rigid-body modes; MAT8 and CONM2 updates give
    the same matrices as a rebuilt model."""
    deck = read_deck(TAIL)
    model = FEModel.from_deck(deck)
    res = model.modes(n_modes=8)
    assert np.all(np.isfinite(res.frequencies_hz))
    assert res.frequencies_hz[0] > 0.1
    assert np.all(np.diff(res.frequencies_hz) >= 0)
    np.testing.assert_allclose(res.generalized_mass, 1.0, rtol=1e-8)
    mats = [mid for mid, m in deck.materials.items() if type(m).__name__ == "Mat8"][:20]
    new = {mid: replace(deck.materials[mid], e1=deck.materials[mid].e1 * 0.8) for mid in mats}
    conm = next(iter(deck.masses["CONM2"].values()))
    newc = {conm.eid: replace(conm, mass=conm.mass * 1.5 + 0.1)}
    k0, _ = model.assemble()
    model.update_properties(materials=new, masses=newc)
    k1, m1 = model.assemble()
    deck2 = read_deck(TAIL)
    deck2.materials.update(new)
    deck2.masses["CONM2"].update(newc)
    k2, m2 = FEModel.from_deck(deck2).assemble()
    assert abs(k1 - k2).max() <= 1e-10 * abs(k2).max()
    assert abs(m1 - m2).max() <= 1e-10 * abs(m2).max()
    assert abs(k1 - k0).max() > 0
