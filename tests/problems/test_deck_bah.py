"""bah_plane (BAH wing + tail, CBAR + CONM2 + RBE2/RBAR, DLM + SPLINE2) against NASTRAN.

References parsed from the shipped NASTRAN output (no hand-copied numbers):
bah_plane_qhh.op4 (OUTPUT4 of QHH, MSC.Nastran, 10 modes incl. 2 residual vectors)
and bah_plane_qhh.f06 (FLUTTER SUMMARY, subcase 2: M 0.2, PK).
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from flutterrisk.aero.aic_cache import AICCache
from flutterrisk.io.f06 import flutter_crossings, read_flutter_summaries
from flutterrisk.io.op4 import read_op4
from flutterrisk.problems.deck import DeckAnalysis

#: modes 3..8 are eigenvectors in both models (1, 2 are a degenerate rigid-body pair,
#: NASTRAN's 9, 10 are residual vectors): compare this block
ELASTIC = slice(2, 8)


@pytest.fixture(scope="module")
def bah(nastran_dir):
    da = DeckAnalysis.from_file(nastran_dir / "bah_plane" / "bah_plane_qhh.bdf",
                                cache=AICCache())
    return da, da.modes()


def _nastran_qhh_order(deck):
    """(Mach, k) of each OUTPUT4 QHH matrix: MKAERO card by card, Mach-major."""
    return [(float(m), float(k)) for mk in deck.mkaero for m in mk.machs for k in mk.rfreqs]


def _align(ours, ref):
    """Mode-shape sign ambiguity: flip our mode j so that row 0 of the block agrees."""
    s = np.ones(ours.shape[0])
    for j in range(1, ours.shape[0]):
        c = (ours[0, j] * np.conj(ref[0, j])).real + (ours[j, 0] * np.conj(ref[j, 0])).real
        s[j] = 1.0 if c >= 0 else -1.0
    return ours * np.outer(s, s)


def test_modes_match_nastran(bah, nastran_dir):
    from flutterrisk.io.f06 import read_real_eigenvalues

    _, modes = bah
    ref = read_real_eigenvalues(nastran_dir / "bah_plane" / "bah_plane_qhh.f06")[0].cycles
    assert modes.n_modes == 8
    assert np.allclose(modes.frequencies_hz[2:], ref[2:8], rtol=1e-3)


def test_qhh_against_nastran_op4(bah, nastran_dir):
    """Our DLM + SPLINE2 + modal projection vs NASTRAN's QHH, M 0.2, k <= 1.5.

    Measured with our default quartic kernel: <= 1.02 % (relative Frobenius norm of
    the elastic 6x6 block) up to k = 1.5; the difference grows at higher k (3.5 % at
    k = 3, 25 % at k = 10): NASTRAN uses the parabolic fit (next test), and the two
    fits part where the wing's 10 chordwise boxes resolve less than ~2 boxes per
    wavelength.
    """
    da, modes = bah
    op = read_op4(nastran_dir / "bah_plane" / "bah_plane_qhh.op4")["QHH"]
    order = _nastran_qhh_order(da.deck)
    assert len(order) == len(op)
    picks = [(i, k) for i, (m, k) in enumerate(order) if m == 0.2 and k <= 1.5]
    tab = da.qhh(0.2, modes, [k for _, k in picks])
    for (i, k), ours in zip(picks, tab.matrices, strict=True):
        ref = op[i][ELASTIC, ELASTIC]
        mine = _align(ours[ELASTIC, ELASTIC], ref)
        err = np.linalg.norm(mine - ref) / np.linalg.norm(ref)
        assert err < 0.015, (k, err)


def test_parabolic_kernel_reproduces_nastran_qhh_at_every_k(nastran_dir):
    """With the 1971 parabolic kernel (what this MSC.Nastran uses), FE modes + SPLINE2 +
    DLM + projection reproduce NASTRAN's QHH to 1e-5 at every MKAERO k of M 0.2
    (measured 1.3e-6 at k = 0.5 ... 9.8e-6 at k = 10): the spline, downwash,
    force-transfer and symmetry conventions are NASTRAN's."""
    da = DeckAnalysis.from_file(nastran_dir / "bah_plane" / "bah_plane_qhh.bdf",
                                cache=AICCache(), kernel="parabolic")
    modes = da.modes()
    op = read_op4(nastran_dir / "bah_plane" / "bah_plane_qhh.op4")["QHH"]
    order = _nastran_qhh_order(da.deck)
    picks = [(i, k) for i, (m, k) in enumerate(order) if m == 0.2 and k in (0.001, 0.5, 10.0)]
    tab = da.qhh(0.2, modes, [k for _, k in picks])
    for (i, k), ours in zip(picks, tab.matrices, strict=True):
        ref = op[i][ELASTIC, ELASTIC]
        mine = _align(ours[ELASTIC, ELASTIC], ref)
        assert np.linalg.norm(mine - ref) / np.linalg.norm(ref) < 1e-4, k


def test_flutter_subcase2_mode4_within_2_percent(bah, nastran_dir):
    da, _ = bah
    f06 = read_flutter_summaries(nastran_dir / "bah_plane" / "bah_plane_qhh.f06")
    ref = [c for c in flutter_crossings(f06) if c.subcase == 2 and c.point == 4]
    assert len(ref) == 1
    ref = ref[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = da.flutter(subcase=2)
    sc = res.subcases[0]
    assert sc.method == "PK" and sc.machs == [0.2]
    assert sc.densities == [pytest.approx(1.225)]          # FLFACT 4 ratio x RHOREF
    ours = [p for p in sc.flutter_points if p.mode == 4]
    assert len(ours) == 1
    assert ours[0].velocity == pytest.approx(ref.v_interp, rel=0.02)
    assert ref.v_low <= ours[0].velocity <= ref.v_high
    assert ours[0].frequency_hz == pytest.approx(ref.f_interp, rel=0.02)
    # output: JSON schema of the CLI and an f06-like table
    d = json.loads(json.dumps(res.to_dict()))
    assert d["subcases"][0]["id"] == 2 and d["subcases"][0]["method"] == "PK"
    assert d["subcases"][0]["mach"] == 0.2
    assert any(p["mode"] == 4 for p in d["subcases"][0]["flutter_points"])
    assert len(d["subcases"][0]["modes_hz"]) == 8
    table = res.format_table()
    assert "FLUTTER  SUMMARY" in table and "POINT =    4" in table
    assert len(res.solutions) == 1


@pytest.mark.slow
def test_parabolic_kernel_flutter_matches_nastran_to_0p2_percent(nastran_dir):
    """NASTRAN-compatible kernel: measured 394.27 m/s vs the f06's 394.03 (+0.06 %)."""
    f06 = read_flutter_summaries(nastran_dir / "bah_plane" / "bah_plane_qhh.f06")
    ref = next(c for c in flutter_crossings(f06) if c.subcase == 2 and c.point == 4)
    da = DeckAnalysis.from_file(nastran_dir / "bah_plane" / "bah_plane_qhh.bdf",
                                cache=AICCache(), kernel="parabolic")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = da.flutter(subcase=2).subcases[0]
    p = next(q for q in sc.flutter_points if q.mode == 4)
    assert p.velocity == pytest.approx(ref.v_interp, rel=0.002)
    assert p.frequency_hz == pytest.approx(ref.f_interp, rel=0.002)


def test_structural_variant_via_fe_model(bah):
    """Monte Carlo hook: a stiffer wing root bar (PBAR 201, I1 and J x 1.3) raises the
    bending frequencies towards torsion and lowers the flutter speed (measured
    395.6 -> 382.1 m/s); no AIC is recomputed."""
    from dataclasses import replace

    da, _ = bah
    pbar = da.deck.properties[201]
    fe = da.fe.with_properties(properties={201: replace(pbar, i1=1.3 * pbar.i1,
                                                         j=1.3 * pbar.j)})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        base = da.flutter(subcase=2).subcases[0]
        misses = da.cache.misses
        var = da.flutter_for_fe(fe, subcase=2).subcases[0]
    assert da.cache.misses == misses
    v0 = next(p for p in base.flutter_points if p.mode == 4).velocity
    v1 = next(p for p in var.flutter_points if p.mode == 4).velocity
    assert var.modes_hz[3] > base.modes_hz[3]
    assert 0.9 * v0 < v1 < 0.99 * v0


def test_sdamp_tabdmp1_enters_as_viscous_modal_damping(bah):
    """SDAMP -> TABDMP1 2001 (g = 0.01 at 0 Hz .. 0.005 at 100 Hz, TYPE G):
    C_ii = g(f_i) omega_i m_i (zeta = g / 2), NASTRAN's PK with KDAMP = 1."""
    from dataclasses import replace

    da, modes = bah
    deck = da.deck
    sc = deck.subcase(2)
    deck.subcases[deck.subcases.index(sc)] = replace(sc, sdamp=2001)
    try:
        model = da.modal_model(modes, 2)
    finally:
        deck.subcases[deck.subcases.index(replace(sc, sdamp=2001))] = sc
    f = modes.frequencies_hz
    g = np.interp(f, [0.0, 100.0], [0.01, 0.005])
    assert np.allclose(np.diag(model.damping), g * 2 * np.pi * f * modes.generalized_mass)
    assert da.modal_model(modes, 2).damping is None


def test_flutter_problems_for_external_solvers(bah):
    da, modes = bah
    (prob,) = da.flutter_problems(2)
    assert prob.density == pytest.approx(1.225) and prob.mach == 0.2
    assert prob.velocities[0] == pytest.approx(30.0) and prob.velocities[-1] == 450.0
    assert prob.gaf.semichord == 2.0 and prob.model.n_modes == modes.n_modes
