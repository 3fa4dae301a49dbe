"""Zoned damage in the tail evaluator: features, pairing with the undamaged runs (issue 23)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

DECK = Path(__file__).resolve().parents[2] / "models" / "tail" / "tail2.bdf"
OPT = "zone=rudder_spar+fittings,size=10-400mm,count=2-3,p_repair=0.5,repair=0.5-1,mass=0.1-1"


def test_zoned_variant_is_paired_with_the_undamaged_one() -> None:
    ev = TailEvaluator(DECK, damage=OPT, seed=3)
    und = TailEvaluator(DECK, damage="none", seed=3)
    nf = len(und.feature_names)
    assert ev.feature_names[:nf] == und.feature_names
    assert ev.feature_names[nf:] == ev.damage_model.feature_names()
    assert len(ev.feature_names) == nf + 1 + 3 * 11
    for i in range(4):
        f, var = ev.variant(i)
        f0, _ = und.variant(i)
        # the field is drawn first from run_rng(seed, i): the same variant, damaged or not
        np.testing.assert_array_equal(f[:nf], f0)
        dmg = var.damage if isinstance(var.damage, tuple) else (var.damage,)
        assert 2 <= len(dmg) <= 3 and f[nf] == len(dmg)
        assert {d.zone for d in dmg} <= {"rudder_spar", "fittings"}
        for k, d in enumerate(dmg):
            slot = dict(zip(ev.feature_names[nf + 1 + 11 * k: nf + 12 + 11 * k],
                            f[nf + 1 + 11 * k: nf + 12 + 11 * k], strict=True))
            assert slot[f"damage{k + 1}.stiffness_factor"] == d.stiffness_factor
            assert slot[f"damage{k + 1}.element"] == d.element


def test_unknown_zone_is_refused() -> None:
    with pytest.raises(InputError, match=r"unknown damage zone\(s\) \['rudder'\]"):
        TailEvaluator(DECK, damage="zone=rudder,size=100mm", seed=3)
