"""Surrogate artifacts (surrogates/artifact.py): skops model + JSON card, refused when off.

The run store is the synthetic two-mechanism store of ``_artifact_store.py`` (linear
truths, so a GP on 30 runs reproduces them to Q^2 > 0.99: the threshold is loose
against the ~1 - 1e-6 seen, tight against a broken model, Q^2 ~ 0 or below).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from sklearn.base import BaseEstimator

from flutterrisk.errors import InputError
from flutterrisk.provenance import file_sha256
from flutterrisk.surrogates import artifact
from flutterrisk.surrogates.artifact import (
    CARD_FILE,
    MODEL_FILE,
    check_features,
    check_trusted,
    fit_model,
    load_surrogate,
    read_card,
    save_surrogate,
    train_surrogate,
    validate_surrogate,
)
from flutterrisk.surrogates.data import from_store
from surrogates._artifact_store import FEATURES, copy_artifact, trained_artifact, write_store

MODELS = ("min-of-experts", "mixture", "gp")


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_store(tmp_path_factory.mktemp("runs") / "runs.nc", 30, seed=1)


@pytest.fixture(scope="module")
def saved(store: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A min-of-experts artifact trained by train_surrogate (shared, read-only)."""
    return trained_artifact(store, tmp_path_factory.mktemp("art"))


_copy = copy_artifact


@pytest.mark.parametrize("kind", MODELS)
def test_round_trip_gives_identical_predictions(kind: str, store: Path, tmp_path: Path
                                                ) -> None:
    td = from_store(store)
    model = fit_model(kind, td, random_state=0)
    folder = save_surrogate(model, tmp_path / kind, feature_names=td.feature_names,
                            X_train=td.X, training_store_sha256=file_sha256(store),
                            deck_sha256=td.attrs["deck_sha256"], metrics={})
    art = load_surrogate(folder)
    Xq = np.random.default_rng(5).uniform(-1, 1, (50, len(FEATURES)))
    m0, s0 = model.predict(Xq, return_std=True)
    m1, s1 = art.model.predict(Xq, return_std=True)
    np.testing.assert_array_equal(m0, m1)
    np.testing.assert_array_equal(s0, s1)
    if hasattr(model, "predict_mechanism_proba"):
        np.testing.assert_array_equal(model.predict_mechanism_proba(Xq),
                                      art.model.predict_mechanism_proba(Xq))
    card = art.card
    assert card["estimator"]["class"] == f"{type(model).__module__}.{type(model).__name__}"
    assert card["feature_names"] == list(FEATURES)
    for j, f in enumerate(FEATURES):
        assert card["feature_ranges"][f] == [td.X[:, j].min(), td.X[:, j].max()]
    assert card["training_store_sha256"] == file_sha256(store)
    assert card["deck_sha256"] == "synthetic-deck"
    assert set(card["versions"]) == {"flutterrisk", "sklearn", "numpy", "scipy", "skops"}
    assert sorted(p.name for p in tmp_path.iterdir()) == [kind]  # no temp folder left


def test_card_of_trained_surrogate(saved: Path, store: Path) -> None:
    card = read_card(saved)
    m = card["metrics"]
    assert card["n_train"] == 21 and card["n_holdout"] == 9 and m["n"] == 9
    assert card["classes"] == ["fin", "rudder"]
    assert set(m["q2"]) <= {"fin", "rudder"} and set(m["rmse"]) == set(m["q2"])
    assert m["class_accuracy"] >= 8 / 9
    assert all(v > 0.99 for v in m["q2"].values()), m["q2"]
    assert 0.0 <= m["ks_distance"] <= 1.0
    assert card["training_store_sha256"] == file_sha256(store)


def test_validate_on_another_store(saved: Path, tmp_path: Path) -> None:
    other = write_store(tmp_path / "other.nc", 40, seed=2)
    art, m = validate_surrogate(saved, other)
    assert m.n == 40 and m.class_accuracy is not None and m.class_accuracy >= 0.9
    assert all(v > 0.95 for v in m.q2.values()), m.q2
    assert art.card["feature_names"] == list(FEATURES)


def test_validate_refuses_other_features(saved: Path, tmp_path: Path) -> None:
    other = write_store(tmp_path / "other.nc", 10, seed=2, features=("x0", "x1", "z"))
    with pytest.raises(InputError, match=r"lacks \['x2'\] and has extra \['z'\]"):
        validate_surrogate(saved, other)


@pytest.mark.parametrize(("names", "message"), [
    (["x0", "x1"], r"the store lacks \['x2'\] \(2 store features, 3 card features\)"),
    (["x0", "x1", "x2", "x3"], r"has extra \['x3'\]"),
    (["x1", "x0", "x2"], r"another order \(first at column 0: store 'x1', card 'x0'\)"),
])
def test_check_features_refuses(names: list[str], message: str) -> None:
    with pytest.raises(InputError, match=message):
        check_features({"feature_names": list(FEATURES)}, names)
    check_features({"feature_names": list(FEATURES)}, list(FEATURES))  # the same: fine


@pytest.mark.parametrize("version", [1, 3, 0, None])
def test_schema_mismatch_refused(version: Any, saved: Path, tmp_path: Path) -> None:
    art = _copy(saved, tmp_path / "a")
    card = json.loads((art / CARD_FILE).read_text())
    card["schema_version"] = version
    (art / CARD_FILE).write_text(json.dumps(card))
    with pytest.raises(InputError, match=rf"has schema_version {version!r}; this flutterrisk "
                                         r"reads schema_version 2"):
        load_surrogate(art)


@pytest.mark.parametrize(("damage", "message"), [
    ("no-card", "has no card.json"),
    ("garbage", r"card.json is corrupt \(Expecting property name"),
    ("not-object", r"card.json is corrupt \(not a JSON object\)"),
    ("no-key", r"card.json is corrupt, it lacks \['feature_names'\]"),
    ("no-model", "has no model.skops"),
    ("other-model", r"model.skops has SHA-256 .* the card says"),
])
def test_damaged_artifact_refused(damage: str, message: str, saved: Path,
                                  tmp_path: Path) -> None:
    art = _copy(saved, tmp_path / "a")
    cf, mf = art / CARD_FILE, art / MODEL_FILE
    if damage == "no-card":
        cf.unlink()
    elif damage == "garbage":
        cf.write_text("{not json")
    elif damage == "not-object":
        cf.write_text("[1, 2]")
    elif damage == "no-key":
        card = json.loads(cf.read_text())
        del card["feature_names"]
        cf.write_text(json.dumps(card))
    elif damage == "no-model":
        mf.unlink()
    else:
        mf.write_bytes(mf.read_bytes() + b"\0")
    with pytest.raises(InputError, match=message):
        load_surrogate(art)


def test_missing_artifact(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"surrogate .*nope.* not found"):
        load_surrogate(tmp_path / "nope")


class Foreign(BaseEstimator):
    """Not a surrogate type: its skops file must not be loaded."""

    def __init__(self, a: float = 1.0) -> None:
        self.a = a


def test_foreign_types_refused(tmp_path: Path) -> None:
    folder = save_surrogate(Foreign(), tmp_path / "f", feature_names=["x0"],
                            X_train=np.zeros((2, 1)), training_store_sha256=None,
                            deck_sha256=None, metrics={})
    with pytest.raises(InputError, match=r"outside the allow-list .*Foreign"):
        load_surrogate(folder)


@pytest.mark.parametrize("name", ["builtins.eval", "os.system", "flutterrisk.cli.main",
                                  "sklearnx.Evil"])
def test_check_trusted_refuses(name: str) -> None:
    with pytest.raises(InputError, match=name):
        check_trusted(["sklearn.gaussian_process.kernels.RBF", name])


def test_save_replaces_artifact_and_keeps_other_folders(saved: Path, tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    art = _copy(saved, tmp_path / "a")
    before = (art / CARD_FILE).read_bytes()
    model = load_surrogate(art).model
    # a failure while writing leaves the old artifact intact and no temp folder
    import skops.io as sio

    def broken(*a: Any, **k: Any) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(sio, "dump", broken)
    with pytest.raises(OSError, match="disk full"):
        save_surrogate(model, art, feature_names=list(FEATURES), X_train=np.zeros((2, 3)),
                       training_store_sha256=None, deck_sha256=None, metrics={})
    assert (art / CARD_FILE).read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]
    monkeypatch.undo()
    save_surrogate(model, art, feature_names=list(FEATURES), X_train=np.zeros((2, 3)),
                   training_store_sha256="new", deck_sha256=None, metrics={})
    assert read_card(art)["training_store_sha256"] == "new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]
    other = tmp_path / "other"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    with pytest.raises(InputError, match=r"is not a surrogate artifact .* not replaced"):
        save_surrogate(model, other, feature_names=list(FEATURES), X_train=np.zeros((2, 3)),
                       training_store_sha256=None, deck_sha256=None, metrics={})
    assert (other / "notes.txt").read_text() == "keep me"


@pytest.mark.parametrize(("kw", "message"), [
    ({"holdout": 0.0}, r"holdout must be a fraction in \(0, 1\)"),
    ({"holdout": 1.0}, r"holdout must be a fraction in \(0, 1\)"),
    ({"holdout": 0.02}, "30 usable runs: holdout = 0.02 leaves 29 to train and 1"),
    ({"model": "kriging"}, "model must be one of"),
])
def test_train_refuses_bad_options(kw: dict[str, Any], message: str, store: Path,
                                   tmp_path: Path) -> None:
    with pytest.raises(InputError, match=message):
        train_surrogate(store, tmp_path / "s", **kw)
    assert not (tmp_path / "s").exists()


def test_allow_list_is_explicit() -> None:
    assert all(t.startswith("flutterrisk.surrogates.")
               for t in artifact.ALLOWED_FLUTTERRISK_TYPES)
    assert not hasattr(artifact, "ALLOWED_MODULE_PREFIXES")  # no prefix trusts a module
    assert artifact.ALLOWED_TYPES == frozenset().union(*artifact.ALLOWED_NODES.values())
    for node in ("FunctionNode", "MethodNode", "PartialNode", "OperatorFuncNode",
                 "ReduceNode"):
        assert node not in artifact.ALLOWED_NODES


@pytest.mark.parametrize("action", ["validate", "retrain"])
def test_damage_ratio_card_is_refused_on_one_store(action, tmp_path) -> None:
    """The shipped damage surrogate models V_damaged / V_undamaged of paired stores: on
    one run store (the demo's) validation and retraining refuse it by name, instead of a
    feature-mismatch message (validate) or "no trainable configuration" (retrain)."""
    root = Path(__file__).resolve().parents[2]
    store = root / "models" / "tail" / "demo" / "runs2.nc"
    with pytest.raises(InputError, match=r"damage-ratio surrogate .*paired damaged and "
                                         r"undamaged run stores"):
        if action == "validate":
            validate_surrogate(root / "surrogates" / "tail2_damage", store)
        else:
            artifact.retrain_surrogate(root / "surrogates" / "tail2_damage", [store],
                                       out=tmp_path / "x")
