"""The shipped surrogate ``surrogates/tail2`` against its deck and direct solves.

References: the tail-gen 2 nominal of the generator docstring
(``models/tail/generate_tail.py``: torsion_rudder 360.9 m/s EAS, bending_torsion
378.1 m/s EAS; also pinned by tests/models/test_tail2_deck.py) and three runs of the
direct chain (``TailEvaluator``, seed 12, the first runs of the held-out store of
``surrogates/tail2/README.md``). Tolerances: 4 x the card's held-out RMSE of the
mechanism (a 4-sigma band of the surrogate's own error).
"""

from __future__ import annotations

import hashlib
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.surrogates import OutOfDomainWarning
from flutterrisk.surrogates.artifact import load_surrogate

ROOT = Path(__file__).resolve().parents[2]
DECK = ROOT / "models" / "tail" / "tail2.bdf"


@pytest.fixture(scope="module")
def art():
    return load_surrogate(ROOT / "surrogates" / "tail2")


@pytest.fixture(scope="module")
def evaluator():
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TailEvaluator(DECK, seed=12, n_freq=10)


def test_card_is_the_decks(art, evaluator) -> None:
    card = art.card
    assert card["deck_sha256"] == hashlib.sha256(DECK.read_bytes()).hexdigest()
    assert card["feature_names"] == list(evaluator.feature_names)
    assert card["model"] == "min-of-experts"
    assert card["model_options"]["expert"] == "hump-linear"
    assert card["classes"] == ["bending_torsion", "torsion_rudder"]
    m = card["metrics"]
    assert m["class_accuracy"] >= 0.95 and min(m["q2"].values()) >= 0.9


def test_nominal_prediction(art, evaluator) -> None:
    x = np.zeros((1, len(evaluator.feature_names)))
    rmse = art.card["metrics"]["rmse"]
    mu, _ = art.model.expert_predictions(x)
    assert mu[0, 1] == pytest.approx(360.9, abs=4 * rmse["torsion_rudder"])
    assert mu[0, 0] == pytest.approx(378.1, abs=4 * rmse["bending_torsion"])
    assert art.model.predict_mechanism(x)[0] == "torsion_rudder"


@pytest.mark.slow  # three solves of the direct chain, with its compilation
@pytest.mark.parametrize("index", [0, 1, 2])
def test_direct_runs(art, evaluator, index) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = evaluator(index)
        x = np.asarray(r.features, float)[None]
        warnings.simplefilter("ignore", OutOfDomainWarning)
        pred = float(art.model.predict(x)[0])
    assert r.status == "ok"
    rmse = art.card["metrics"]["rmse"][r.mechanism_class]
    assert pred == pytest.approx(r.flutter_speed, abs=4 * rmse)
