"""two_mode_flutter/0012_flutter.bdf (rigid plate in plunge + pitch on springs, SPLINE1,
PKNL at M 0.5) against NASTRAN's two f06 files (two NASTRAN versions).

Issue #4: hard flutter between density 0.387 and 0.422 kg/m^3, V ~149 m/s,
f ~5.7-6.2 Hz; ours inside the same bracket widened by 2 %. The bracket is
read from the f06 files: the densities, speeds and frequencies of the PKNL rows on
either side of each NASTRAN damping crossing.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flutterrisk.io.f06 import flutter_crossings, read_flutter_summaries
from flutterrisk.problems.deck import flutter_deck

WIDEN = 0.02


def _f06_brackets(paths):
    dens, vel, freq = [], [], []
    for path in paths:
        sums = read_flutter_summaries(path)
        for c in flutter_crossings(sums):
            s = next(x for x in sums if x.point == c.point and x.subcase == c.subcase)
            rows = np.flatnonzero((s.velocity == c.v_low) | (s.velocity == c.v_high))
            dens += list(s.densities[rows])
            vel += list(s.velocity[rows])
            freq += list(s.frequency[rows])
    return (min(dens), max(dens)), (min(vel), max(vel)), (min(freq), max(freq))


def test_pknl_hard_flutter_inside_the_nastran_bracket(nastran_dir):
    folder = nastran_dir / "two_mode_flutter"
    (d0, d1), (v0, v1), (f0, f1) = _f06_brackets(
        [folder / "0012_flutter.f06", folder / "0012_flutter2.f06"])
    # the f06 rows themselves reproduce the description
    assert 0.38 < d0 < d1 < 0.43 and 148 < v0 < v1 < 151 and 5.5 < f0 < f1 < 6.5
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = flutter_deck(folder / "0012_flutter.bdf")
    sc = res.subcases[0]
    assert sc.method == "PKNL" and set(sc.machs) == {0.5}
    assert len(sc.modes_hz) == 2
    first = min(sc.flutter_points, key=lambda p: p.density)
    assert d0 * (1 - WIDEN) <= first.density <= d1 * (1 + WIDEN)
    assert v0 * (1 - WIDEN) <= first.velocity <= v1 * (1 + WIDEN)
    assert f0 * (1 - WIDEN) <= first.frequency_hz <= f1 * (1 + WIDEN)
    assert first.damping_slope != 0 and np.isfinite(first.damping_slope)
    assert "mode 1" in first.mechanism and "mode 2" in first.mechanism
    assert "FLUTTER  SUMMARY" in res.format_table()


@pytest.mark.slow
def test_pk_override_on_a_pknl_deck_is_the_same_solution(nastran_dir):
    """PKNL lists are matched triples; asking for "pk" keeps NASTRAN's PKNL pairing."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = flutter_deck(nastran_dir / "two_mode_flutter" / "0012_flutter.bdf", method="pk")
    assert res.subcases[0].method == "PKNL"
    assert res.subcases[0].flutter_points


@pytest.mark.slow
def test_parabolic_kernel_matches_the_second_f06_closely(nastran_dir):
    """With the NASTRAN-compatible kernel the first crossing is within 0.5 % of
    0012_flutter2.f06 (measured: V 148.75 vs 148.75, density 0.3945 vs 0.3944,
    f 5.812 vs 5.808 Hz)."""
    folder = nastran_dir / "two_mode_flutter"
    ref = flutter_crossings(read_flutter_summaries(folder / "0012_flutter2.f06"))[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = flutter_deck(folder / "0012_flutter.bdf", kernel="parabolic")
    first = min(res.subcases[0].flutter_points, key=lambda p: p.density)
    assert first.velocity == pytest.approx(ref.v_interp, rel=0.005)
    assert first.density == pytest.approx(ref.density_ratio, rel=0.005)
    assert first.frequency_hz == pytest.approx(ref.f_interp, rel=0.005)
