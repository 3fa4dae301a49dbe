"""pt145.bdf (swept plate, 15 deg beam spline, KE method at M 0.45) against NASTRAN's f06.

Issue #4: mode 2 reaches g = 0 near 6004 in/s at ~140 Hz; ours within 3 %. The
reference is interpolated here from the f06 KE table of POINT 2 (rows bracketing
the sign change of the damping, sorted by speed).
"""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.io.f06 import read_flutter_summaries, read_real_eigenvalues
from flutterrisk.problems.deck import DeckAnalysis


def _f06_g_zero(path, point):
    s = next(x for x in read_flutter_summaries(path) if x.point == point)
    o = np.argsort(s.velocity)
    v, g, f = s.velocity[o], s.damping[o], s.frequency[o]
    j = int(np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))[0])
    t = -g[j] / (g[j + 1] - g[j])
    return v[j] + t * (v[j + 1] - v[j]), f[j] + t * (f[j + 1] - f[j]), s


@pytest.fixture(scope="module")
def pt145(nastran_dir):
    return DeckAnalysis.from_file(nastran_dir / "pt145" / "pt145.bdf")


def test_modes(pt145, nastran_dir):
    ref = read_real_eigenvalues(nastran_dir / "pt145" / "pt145.f06")[0].cycles
    m = pt145.modes()
    assert m.n_modes == 3                                     # PARAM LMODES 3
    assert np.allclose(m.frequencies_hz, ref[:3], rtol=0.01)


def test_ke_mode2_flutter_within_3_percent(pt145, nastran_dir):
    v_ref, f_ref, s = _f06_g_zero(nastran_dir / "pt145" / "pt145.f06", 2)
    res = pt145.flutter()
    sc = res.subcases[0]
    assert sc.method == "KE" and sc.machs == [0.45]
    # FLFACT 1 density ratio 0.967 x AERO RHOREF 1.145e-7 (slinch/in^3)
    assert sc.densities[0] == pytest.approx(s.density_ratio * pt145.rho_ref)
    pts = [p for p in sc.flutter_points if p.mode == 2]
    assert len(pts) == 1
    assert pts[0].velocity == pytest.approx(v_ref, rel=0.03)
    assert pts[0].frequency_hz == pytest.approx(f_ref, rel=0.03)
    # KE damping of branch 2 at each FLFACT k against the f06 table (sign pattern)
    sol = res.solutions[0]
    assert np.array_equal(np.sign(sol.damping[1]), np.sign(s.damping))


def test_k_method_same_roots_as_ke_and_mode2_within_3_percent(pt145, nastran_dir):
    """NASTRAN's K and KE solve the same eigenproblem at the FLFACT k (they differ in
    tracking and eigenvectors only): per FLFACT column the (V, g) roots of our K and KE
    agree, and K's mode-2 g = 0 crossing (eigenvector-MAC tracking) meets the f06 KE
    reference (POINT 2 of pt145.f06) within 3 %, with a mechanism from the eigenvector."""
    v_ref, f_ref, _ = _f06_g_zero(nastran_dir / "pt145" / "pt145.f06", 2)
    ke = pt145.flutter(method="ke").solutions[0]
    k = pt145.flutter(method="k").solutions[0]
    assert k.method == "k" and k.eigenvectors is not None
    for j in range(k.damping.shape[1]):
        assert np.allclose(np.sort(k.damping[:, j]), np.sort(ke.damping[:, j]), atol=1e-9)
        assert np.allclose(np.sort(k.branch_velocities[:, j]),
                           np.sort(ke.branch_velocities[:, j]), rtol=1e-9)
    pts = [p for p in k.flutter_points if p.mode == 2]
    assert len(pts) == 1
    assert pts[0].velocity == pytest.approx(v_ref, rel=0.03)
    assert pts[0].frequency_hz == pytest.approx(f_ref, rel=0.03)
    assert "mode" in pts[0].mechanism
    # refining on Q splined between the FLFACT k moves the crossing by < 3 % too
    kr = pt145.flutter(method="k", refine=True).solutions[0]
    pr = [p for p in kr.flutter_points if p.mode == 2]
    assert len(pr) == 1 and pr[0].velocity == pytest.approx(v_ref, rel=0.03)


@pytest.mark.parametrize("method", ["k", "ke"])
def test_k_columns_follow_the_flfact_order(pt145, method):
    """Columns of a K/KE solution are the FLFACT 3 k in the order listed (as the f06)."""
    sol = pt145.flutter(method=method).solutions[0]
    kf = np.asarray(pt145.deck.flfacts[3].factors, dtype=float)
    b = pt145.semichord
    # V = omega b / k per column: k = 2 pi f b / V is each column's FLFACT k
    with np.errstate(invalid="ignore"):
        kk = 2 * np.pi * sol.frequency_hz * b / sol.branch_velocities
    assert np.allclose(np.nanmean(kk, axis=0), kf, rtol=1e-9)
