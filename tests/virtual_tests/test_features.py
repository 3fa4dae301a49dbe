"""Mechanism classes: rudder energy fractions (closed form) and the class rule."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from flutterrisk.errors import InputError
from flutterrisk.virtual_tests.features import (
    DAMAGE_FEATURES,
    RUDDER_ENERGY_CLASSES,
    feature_names,
    mechanism_class,
    mechanism_classifier,
    rudder_energy_fractions,
)


def test_energy_fractions_closed_form() -> None:
    # 3 DOFs, masses 1, 2, 3; DOF 2 is the rudder. Mode a = (1, 1, 0): energy 1 + 2,
    # rudder part 0 (DOF 2 has amplitude 0); mode b = (0, 1, 1): rudder 3 of 2 + 3.
    m = sp.diags([1.0, 2.0, 3.0])
    phi = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    fr = rudder_energy_fractions(phi, m, np.array([2]))
    np.testing.assert_allclose(fr, [0.0, 3.0 / 5.0])
    np.testing.assert_allclose(rudder_energy_fractions(phi, m.toarray(), np.array([2])), fr)
    with pytest.raises(InputError, match="do not match"):
        rudder_energy_fractions(phi[:2], m, np.array([1]))


@pytest.mark.parametrize(
    ("participation", "expected"),
    [((0.7, 0.3, 0.0), "fin"), ((0.5, 0.1, 0.4), "rudder"), ((0.0, 0.0, 1.0), "rudder"),
     ((), "")],
)
def test_class_rule(participation, expected) -> None:
    assert mechanism_class(participation, np.array([0.1, 0.2, 0.9])) == expected


def test_feature_names() -> None:
    assert feature_names(["a"], False) == ["a"]
    assert feature_names(["a"], True) == ["a", *DAMAGE_FEATURES]


# --- side-file mechanism classes (tail-gen 2: first-mode participation) -------------


def test_classifier_default_is_rudder_energy_rule():
    fr = np.array([0.1, 0.9, 0.2])
    names, classify = mechanism_classifier(None, fr)
    assert names == RUDDER_ENERGY_CLASSES
    assert classify([0.1, 0.8, 0.1]) == "rudder"  # mode 2 (90 % rudder energy) in the top 2
    assert classify([0.6, 0.0, 0.4]) == "fin"


@pytest.mark.parametrize("part, expected", [
    ([0.89, 0.03, 0.0, 0.07, 0.01], "bending_torsion"),  # tail-gen 2 nominal, 12.4 Hz point
    ([0.14, 0.24, 0.0, 0.22, 0.40], "torsion_rudder"),   # tail-gen 2 nominal, 27.7 Hz point
    ([0.5, 0.5], "bending_torsion"),                     # threshold inclusive
])
def test_classifier_first_mode_participation(part, expected):
    spec = {"rule": "first_mode_participation",
            "names": ["bending_torsion", "torsion_rudder"], "threshold": 0.5}
    names, classify = mechanism_classifier(spec, np.zeros(len(part)))
    assert names == ("bending_torsion", "torsion_rudder")
    assert classify(part) == expected


@pytest.mark.parametrize("spec, words", [
    ({"rule": "modal_energy"}, "unknown rule"),
    ({"rule": "first_mode_participation", "names": ["a"], "threshold": 0.5}, "names"),
    ({"rule": "first_mode_participation", "names": ["a", "a"], "threshold": 0.5}, "names"),
    ({"rule": "first_mode_participation", "names": ["a", "b"], "threshold": 1.5}, "threshold"),
])
def test_classifier_bad_spec_names_the_key(spec, words):
    with pytest.raises(InputError, match=words):
        mechanism_classifier(spec, np.zeros(3))
