"""Built-in cases: names, references, the BAH replay's deck handling (SDAMP, Mach)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.problems.cases import CASES, bah_qhh_problem, load_case, run_flutter_case


@pytest.mark.parametrize("name", CASES)
def test_cases_load_with_reference(name: str) -> None:
    pr = load_case(name)
    assert pr.name == name
    assert pr.reference["source"]
    assert pr.gaf.n_modes == pr.model.n_modes


def test_unknown_case() -> None:
    with pytest.raises(InputError, match=r"unknown case 'x'.*goland"):
        load_case("x")


def test_flap_case_flutters_near_two_dof() -> None:
    """omega_beta = 3 omega_theta: flutter within 2 % of the pitch-plunge value."""
    c = run_flutter_case("typical-section-flap").critical
    assert c is not None
    assert c.reduced_velocity == pytest.approx(2.184, rel=0.02)


def _deck_with(tmp_path: Path, nastran_dir: Path, extra_case: str, extra_bulk: str = "") -> Path:
    src = (nastran_dir / "bah_plane/bah_plane_qhh.bdf").read_text()
    src = re.sub(r"INCLUDE '([^']+)'",
                 lambda m: f"INCLUDE '{nastran_dir / 'bah_plane' / m.group(1)}'", src)
    src = src.replace("  FMETHOD = 502", "  FMETHOD = 502\n" + extra_case)
    src = src.replace("ENDDATA", extra_bulk + "ENDDATA")
    out = tmp_path / "bah_sdamp.bdf"
    out.write_text(src)
    return out


def test_bah_structural_damping_when_selected(tmp_path: Path, nastran_dir: Path) -> None:
    """With SDAMP = 2001 the TABDMP1 (g 0.01 at 0 Hz to 0.005 at 100 Hz) becomes
    B_i = g(f_i) omega_i M_i, and the low-speed damping drops by about g(f_i)."""
    deck = _deck_with(tmp_path, nastran_dir, "  SDAMP = 2001")
    pr = bah_qhh_problem(bdf=deck)
    f = pr.model.frequencies_hz
    g = 0.01 - 0.005 * f / 100.0
    np.testing.assert_allclose(np.diag(pr.model.damping), g * 2 * np.pi * f, rtol=1e-5)
    base = run_flutter_case("bah-qhh")
    damped = run_flutter_case(pr)
    for i in range(4, 10):  # elastic modes with clear frequencies
        assert damped.damping[i, 0] - base.damping[i, 0] == pytest.approx(-g[i], abs=0.1 * g[i])
    assert damped.critical.velocity > base.critical.velocity


def test_bah_kdamp_negative_refused(tmp_path: Path, nastran_dir: Path) -> None:
    deck = _deck_with(tmp_path, nastran_dir, "  SDAMP = 2001", "PARAM,KDAMP,-1\n")
    with pytest.raises(InputError, match="KDAMP"):
        bah_qhh_problem(bdf=deck)


def test_bah_missing_subcase() -> None:
    with pytest.raises(InputError, match="subcase 7"):
        bah_qhh_problem(subcase=7)


def test_bah_subcase1_mach0(nastran_dir: Path) -> None:
    """SUBCASE 1 (M = 0, velocities 4774-5542): the other half of the OP4."""
    pr = bah_qhh_problem(subcase=1)
    assert pr.mach == 0.0 and pr.velocities[0] == pytest.approx(4774.3)
    assert "flutter_velocity" not in pr.reference  # NASTRAN's table shows no crossing
