"""Retraining an artifact on more run stores: configuration kept, new version, metric
changes, the original store included, and the refusals (other features, another deck,
original store changed or missing)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from flutterrisk.errors import InputError
from flutterrisk.surrogates.artifact import load_surrogate, retrain_surrogate, train_surrogate
from surrogates._artifact_store import write_store


@pytest.fixture()
def trained(tmp_path: Path):
    runs = write_store(tmp_path / "runs.nc", 30, seed=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        art = train_surrogate(runs, tmp_path / "surrogates" / "tail", model="gp",
                              holdout=0.3, seed=3)
    return tmp_path, runs, art


def test_retrain_adds_runs_and_bumps_the_version(trained) -> None:
    d, runs, old = trained
    more = write_store(d / "more.nc", 40, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        new, changes = retrain_surrogate(old.path, [more])
    c = new.card
    assert new.path == old.path  # replaced in place
    assert c["version"] == 2 and c["previous"]["version"] == 1
    assert c["previous"]["model_sha256"] == old.card["model_sha256"]
    assert c["previous"]["metrics"] == old.card["metrics"]
    assert c["model"] == "gp" and c["seed"] == 3 and c["holdout"] == 0.3
    assert c["n_train"] + c["n_holdout"] == 70 and c["n_holdout"] == 21
    assert [s["path"] for s in c["training_stores"]] == [str(runs), str(more)]
    assert c["deck_sha256"] == old.card["deck_sha256"]
    assert c["metric_changes"] == json.loads(json.dumps(changes.to_dict()))
    for k in ("ks_distance", "q2_all", "rmse_all"):
        v = changes.changes[k]
        assert v.new is not None and v.old is not None
        assert v.change == pytest.approx(v.new - v.old)
    assert changes.changes["n"].old == 9 and changes.changes["n"].new == 21
    # a second retrain chains the versions; the model loads and predicts
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        newer, _ = retrain_surrogate(old.path, [more], out=d / "v3")
    assert newer.card["version"] == 3 and len(newer.card["training_stores"]) == 2
    assert load_surrogate(d / "v3").model.predict(more_X(more)).shape == (5,)


def more_X(path: Path):
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        return ds["features"].values[:5]


def test_incompatible_feature_schema_is_refused(trained) -> None:
    d, _, old = trained
    other = write_store(d / "other.nc", 20, seed=4, features=("a", "b", "c"))
    with pytest.raises(InputError, match="incompatible feature schema"):
        retrain_surrogate(old.path, [other])


def test_store_of_another_deck_is_refused(trained) -> None:
    d, _, old = trained
    other = write_store(d / "deck.nc", 20, seed=4, deck_sha256="another-deck")
    with pytest.raises(InputError, match="another deck"):
        retrain_surrogate(old.path, [other])


def test_original_store_changed_or_missing(trained) -> None:
    d, runs, old = trained
    more = write_store(d / "more.nc", 20, seed=2)
    write_store(runs, 31, seed=1)  # rewritten with one run more
    with pytest.raises(InputError, match="has changed since training"):
        retrain_surrogate(old.path, [more])
    runs.unlink()
    with pytest.raises(InputError, match="not found"):
        retrain_surrogate(old.path, [more])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        new, _ = retrain_surrogate(old.path, [more], include_original=False)
    assert new.card["n_train"] + new.card["n_holdout"] == 20
    with pytest.raises(InputError, match="at least one run store"):
        retrain_surrogate(old.path, [])
