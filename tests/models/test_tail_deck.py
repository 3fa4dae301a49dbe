"""The shipped tail model (models/tail/): generated, not hand-edited, and tuned as issue #5
asks (flutter near 13 Hz with the ~16 Hz fin torsion taking part, margin ~1.5 over the
stated V_D, a second mechanism near enough for scatter to switch to it)."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest

from _scripts import load_tail_generator
from flutterrisk.settings import REPO_ROOT
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator, _selected_mode_indices
from flutterrisk.virtual_tests.features import mechanism_class, rudder_energy_fractions

TAIL = REPO_ROOT / "models" / "tail"


def test_shipped_deck_is_the_generators_output(tmp_path) -> None:
    """Regenerating with the defaults gives the shipped deck and side file byte for byte."""
    deck, side = load_tail_generator().generate(tmp_path, 1.0, "tail")
    assert deck.read_bytes() == (TAIL / "tail.bdf").read_bytes()
    assert json.loads(side.read_text()) == json.loads((TAIL / "tail_panels.json").read_text())


@pytest.fixture(scope="module")
def nominal():
    """Every p-k crossing of the nominal deck: (speed, frequency, class, modes, weights)."""
    ev = TailEvaluator(TAIL / "tail.bdf")
    ch = ev.chain()
    modes = ch.fe.modes()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sc = ch.analysis.flutter_for_fe(modes).subcases[0]
    out = []
    for s in sc.solutions:
        for p in s.flutter_points:
            sel = _selected_mode_indices(sc, modes, len(p.participation))
            fr = rudder_energy_fractions(modes.shapes[:, sel], ch.mass_g, ch.rudder_dofs)
            out.append((p.velocity, p.frequency_hz, mechanism_class(p.participation, fr),
                        modes.frequencies_hz[sel], np.asarray(p.participation)))
    return ev.v_dive, sorted(out, key=lambda c: c[0])


def test_nominal_flutter_point_as_issue_5_asks(nominal) -> None:
    """Issue #5: flutter near 13 Hz, ~16 Hz mode taking part, margin about 1.5.

    Regression values from the generator's docstring (tail-gen 1.1: 415.8 m/s,
    13.10 Hz, fin torsion 16.56 Hz with participation 0.14, V_D 277 m/s).
    """
    v_dive, cross = nominal
    v, f, cls, mode_hz, part = cross[0]
    assert cls == "fin"
    assert 12.5 <= f <= 13.5
    assert v / v_dive == pytest.approx(1.50, abs=0.02)
    assert v == pytest.approx(415.8, rel=2e-3)
    # the fin torsion mode near 16 Hz takes part (>= 10 % of the participation)
    near16 = np.abs(mode_hz - 16.3) < 1.0
    assert near16.any() and part[near16].max() >= 0.10


def test_second_mechanism_close_above(nominal) -> None:
    """The rudder mechanism lies 1-8 % above the fin one (429.4 m/s in the docstring):
    close enough for the 3-6 % scatter of the rudder skins to make it critical."""
    _, cross = nominal
    rudder = [c for c in cross if c[2] == "rudder"]
    assert rudder
    ratio = rudder[0][0] / cross[0][0]
    assert 1.01 <= ratio <= 1.08
