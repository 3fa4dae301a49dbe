"""The ground-vibration test of a known variant on the direct chain
(:func:`flutterrisk.virtual_tests.gvt.make_gvt`).

Reference values: run 0 of a ``TailEvaluator(models/tail/tail2.bdf, damage="none",
seed=2026)`` experiment, solved 2026-12-24 on this tree (twice, identical): flutter
speed 340.6544 m/s EAS, torsion-rudder, natural frequencies 5.53814 / 18.36934 /
24.04510 Hz. The solve is a direct-chain flutter run (about 1 s warm, 5 s with the
first set-up, minutes on a cold numba cache), hence slow.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.virtual_tests.gvt import make_gvt, measure_frequencies

ROOT = Path(__file__).resolve().parents[2]
DECK = ROOT / "models" / "tail" / "tail2.bdf"


@pytest.mark.slow
def test_make_gvt_on_the_direct_chain() -> None:
    """The variant's frequencies and flutter speed as measured (solver tolerance: the
    store README reports 1.5e-5 / 6.9e-5 relative between library stacks, so 1e-4), and
    the measurement is ``measure_frequencies`` with the noise seed's generator."""
    g = make_gvt(DECK, seed=2026, index=0, modes=(1, 2, 3), rel_error=0.01, noise_seed=0)
    assert g.flutter_speed == pytest.approx(340.6544, rel=1e-4)
    assert g.mechanism_class == "torsion_rudder"
    np.testing.assert_allclose(g.true_hz, [5.53814, 18.36934, 24.04510], rtol=1e-4)
    m, sd = measure_frequencies(g.true_hz, 0.01, np.random.default_rng(0))
    np.testing.assert_allclose(g.measured_hz, m, rtol=1e-12)
    np.testing.assert_allclose(g.sd_hz, sd, rtol=1e-12)
    assert g.features.shape == (157,)
    assert g.to_dict()["source"].startswith("direct chain")


def test_make_gvt_refuses_bad_modes() -> None:
    with pytest.raises(InputError, match="distinct integers >= 1"):
        make_gvt(DECK, seed=1, index=0, modes=(0, 1))
    with pytest.raises(InputError, match="deck not found"):
        make_gvt(ROOT / "nope.bdf", seed=1, index=0)
