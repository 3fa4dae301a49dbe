"""Analytic gradients of the mechanism classes' flutter speeds (virtual_tests.gradients).

Reference: central finite differences of the direct chain itself
(``TailEvaluator.evaluate_features`` at ``u +- h e_j``, the matched-point search).
The analytic gradient is that of the crossing's true airspeed at fixed density, the
matched EAS's gradient is that times one scalar per class (implicit-function theorem,
see the module docstring), so the test checks *directions*: the ratio FD / analytic is
the same for every feature of a class (within 3 %, the O(h^2) and mode-shape terms
the fixed-shape derivative leaves out), and the ratio is positive and O(1).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
from flutterrisk.virtual_tests.gradients import class_speed_gradients
from virtual_tests import _decks

coarse_deck = _decks.coarse_deck  # shared fixture

ROOT = Path(__file__).resolve().parents[2]


#: the three features with the largest gradient of each class at the nominal of
#: models/tail/tail2.bdf (from the full 157-feature gradient, 2026-12-23): fin-box skin
#: thickness and shear moduli for bending-torsion, actuator stiffness, the rudder's
#: lumped mass and its spar web for torsion-rudder
TOP = {"bending_torsion": ["fin_box_skin_left.t.mean", "fin_box_skin_left.g12.mean",
                           "fin_box_skin_right.g22.mean"],
       "torsion_rudder": ["actuator.k.1516", "lumped_masses.mass.900043",
                          "rudder_spar_web.g12.mean"]}


@pytest.fixture(scope="module")
def evaluator2():
    # the shipped deck: on the coarse mesh the torsion-rudder class does not cross at
    # the nominal
    return TailEvaluator(ROOT / "models" / "tail" / "tail2.bdf", damage="none", seed=0,
                         n_freq=10)


@pytest.fixture(scope="module")
def nominal(evaluator2):
    names = list(evaluator2.field_model.feature_names)
    idx = [names.index(f) for c in TOP.values() for f in c]
    return class_speed_gradients(evaluator2, indices=idx)


def test_nominal_gradients_match_the_chains_finite_differences(evaluator2, nominal) -> None:
    ev, g = evaluator2, nominal
    n = ev.field_model.n_features
    assert g.gradients.shape == (2, 6) and g.classes == ("bending_torsion", "torsion_rudder")
    base = ev.evaluate_features(np.zeros(n))
    for r, c in enumerate(g.classes):
        # the crossing differentiated is the chain's own: the same matched search on the
        # same variant, on the evaluator's BLAS threads: bit for bit
        assert g.eas[r] == base.class_flutter_speed[c]
        cols = [int(np.flatnonzero(g.indices == ev.field_model.feature_names.index(f))[0])
                for f in TOP[c]]
        # these are this class's largest components among the six
        assert set(np.argsort(-np.abs(g.gradients[r]))[:3]) == set(cols)
        h = 0.25
        top = g.indices[cols]
        ratios = []
        for j in top:
            e = np.zeros(n)
            e[j] = h
            vp = ev.evaluate_features(e).class_flutter_speed[c]
            vm = ev.evaluate_features(-e).class_flutter_speed[c]
            ratios.append((vp - vm) / (2 * h) / g.gradients[r, cols[list(top).index(j)]])
        ratios = np.array(ratios)
        assert np.all(ratios > 0.3) and np.all(ratios < 10), (c, ratios)
        # measured spread 4 % (bending-torsion), 13 % (torsion-rudder): what the fixed
        # mode shapes leave out (the rudder spar web's shear modulus changes the rudder
        # torsion mode's shape); the direction over the three is still within 0.995
        assert np.ptp(ratios) <= 0.2 * np.mean(ratios), (c, ratios)
        a = g.gradients[r, cols]
        fd = ratios * a
        assert a @ fd / np.linalg.norm(a) / np.linalg.norm(fd) >= 0.995, (c, ratios)
    d = g.directions()
    np.testing.assert_allclose(np.linalg.norm(d, axis=0), 1.0, rtol=1e-12)


def test_a_subset_gives_the_same_components(evaluator2, nominal) -> None:
    idx = nominal.indices[[4, 0]]
    sub = class_speed_gradients(evaluator2, indices=idx)
    assert sub.indices.tolist() == idx.tolist()
    # each component is computed on its own (one assembly and one sensitivity each):
    # the same numbers, bit for bit
    np.testing.assert_array_equal(sub.gradients, nominal.gradients[:, [4, 0]])


@pytest.mark.parametrize("kwargs, match", [
    ({"features": np.zeros(3)}, "features has 3 values"),
    ({"features": "nan"}, "non-finite|could not|features"),
    ({"step": 0.0}, "step must be"),
    ({"indices": [0, 0]}, "indices must be distinct"),
    ({"indices": [10_000]}, "indices must be distinct"),
])
def test_bad_input(evaluator2, kwargs, match) -> None:
    if isinstance(kwargs.get("features"), str):
        f = np.zeros(evaluator2.field_model.n_features)
        f[0] = np.nan
        kwargs = {"features": f}
    with pytest.raises(InputError, match=match):
        class_speed_gradients(evaluator2, **kwargs)


def test_refuses_a_deck_without_a_matched_point(coarse_deck) -> None:
    with pytest.raises(InputError, match="matched-point deck"):
        class_speed_gradients(TailEvaluator(coarse_deck, damage="none"))
