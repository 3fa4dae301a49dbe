"""Trust of surrogate artifacts (issue 21, part 1; issue 20, part 2's version warning).

Gadgets: artifacts an attacker can write who can also re-hash the card (so the model
and card hashes match): each must be refused by the allow-list at load, before skops
builds any object (``skops.io.loads``/``load`` are made to fail the test if reached), with
a message naming the type. The synthetic store is ``_artifact_store.py``'s.
"""

from __future__ import annotations

import io
import json
import pickle
import warnings
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import skops.io as sio
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import FunctionTransformer

from flutterrisk.errors import ArtifactVersionWarning, InputError
from flutterrisk.provenance import file_sha256, library_versions
from flutterrisk.surrogates import artifact
from flutterrisk.surrogates.artifact import (
    CARD_FILE,
    MODEL_FILE,
    card_digest,
    fit_model,
    load_surrogate,
    model_options,
)
from flutterrisk.surrogates.data import from_store
from surrogates._artifact_store import copy_artifact, trained_artifact, write_store

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = ROOT / "surrogates" / "tail2"
PWNED = "flutterrisk-trust-test-pwned"


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_store(tmp_path_factory.mktemp("runs") / "runs.nc", 30, seed=1)


@pytest.fixture(scope="module")
def saved(store: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A min-of-experts artifact trained by train_surrogate (shared, read-only)."""
    return trained_artifact(store, tmp_path_factory.mktemp("art"))


_copy = copy_artifact


def _forge(saved: Path, dst: Path, model_bytes: bytes) -> Path:
    """An artifact of ``model_bytes`` whose card matches it (model and card re-hashed)."""
    art = _copy(saved, dst)
    (art / MODEL_FILE).write_bytes(model_bytes)
    card = json.loads((art / CARD_FILE).read_text())
    card["model_sha256"] = file_sha256(art / MODEL_FILE)
    card["card_sha256"] = card_digest(card)
    (art / CARD_FILE).write_text(json.dumps(card))
    return art


def _refused(art: Path, match: str, monkeypatch: pytest.MonkeyPatch) -> str:
    """Load ``art``: refused with ``match``, skops never asked to audit or build it."""
    def fail(*a: Any, **k: Any) -> None:
        raise AssertionError("skops was asked to read a hostile file")

    with monkeypatch.context() as m:
        for name in ("load", "loads", "get_untrusted_types"):
            m.setattr(sio, name, fail)
        with pytest.raises(InputError, match=match) as exc:
            load_surrogate(art)
    return str(exc.value)


def _runstring_gadget(saved: Path) -> Any:
    """Issue 21's attack: every expert's inner model a Pipeline reaching ``exec``."""
    from numpy.testing._private.utils import runstring

    model = load_surrogate(saved).model
    code = f"open({str(saved.parent / PWNED)!r}, 'w').write('x')"
    evil = Pipeline([
        ("str", FunctionTransformer(np.full_like, kw_args={"fill_value": code,
                                                            "dtype": object})),
        ("one", FunctionTransformer(np.take, kw_args={"indices": 0})),
        ("run", FunctionTransformer(runstring, kw_args={"dict": {}})),
    ])
    for ex in model.experts_:  # the last step predicts (Pipeline.predict needs one)
        ex.expert_ = Pipeline([*evil.steps, ("model", ex.expert_)])
    return model


def test_the_issue_21_gadget_runs_code_when_trusted(saved: Path) -> None:
    """The gadget is real: skops with its types trusted executes the attacker's code."""
    model = _runstring_gadget(saved)
    data = sio.dumps(model)
    loaded = sio.loads(data, trusted=sio.get_untrusted_types(data=data))
    target = saved.parent / PWNED
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with pytest.raises(Exception):  # noqa: B017 - runstring returns None
                loaded.predict(np.zeros((1, 3)))
        assert target.exists()
    finally:
        target.unlink(missing_ok=True)


def test_runstring_gadget_refused(saved: Path, tmp_path: Path,
                                  monkeypatch: pytest.MonkeyPatch) -> None:
    art = _forge(saved, tmp_path / "a", sio.dumps(_runstring_gadget(saved)))
    msg = _refused(art, r"numpy\.testing\._private\.utils\.runstring \(a function\)",
                   monkeypatch)
    assert "\n" not in msg and "nothing was built" in msg
    assert "sklearn.preprocessing._function_transformer.FunctionTransformer" in msg
    assert not (saved.parent / PWNED).exists()


@pytest.mark.parametrize("func", [
    # other routes the old prefix rule ("numpy.", "scipy.", "sklearn.") let through
    "numpy.testing._private.utils.run_subprocess",  # subprocess.run(cmd)
    "numpy.load",  # allow_pickle=True on a file the attacker names
    "builtins.eval",
])
def test_object_array_routes_to_code_refused(func: str, saved: Path, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib
    import re

    mod, name = func.rsplit(".", 1)
    fn = getattr(importlib.import_module(mod), name)
    model = load_surrogate(saved).model
    arg = np.empty(1, dtype=object)
    arg[0] = "__import__('os').system('true')"
    model.experts_[0].expert_ = Pipeline([
        ("x", FunctionTransformer(np.take, kw_args={"indices": 0})),
        ("y", FunctionTransformer(fn)), ("z", model.experts_[0].expert_)])
    art = _forge(saved, tmp_path / "a", sio.dumps(model))
    # builtins.eval is a builtin skops stores as a class object: named all the same
    _refused(art, re.escape(f"{fn.__module__}.{fn.__qualname__} (a "), monkeypatch)


@pytest.mark.parametrize("func", [np.log, np.sqrt, np.asarray, None])
def test_function_transformer_refused_with_any_func(func: Any, saved: Path, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """Even ufuncs that skops trusts by default, and the identity (func=None)."""
    model = load_surrogate(saved).model
    model.experts_[1].expert_ = FunctionTransformer(func)
    art = _forge(saved, tmp_path / "a", sio.dumps(model))
    _refused(art, r"sklearn\.preprocessing\._function_transformer\."
                                         r"FunctionTransformer \(ObjectNode\)", monkeypatch)


def test_method_and_class_object_refused(saved: Path, tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    model = load_surrogate(saved).model
    model.experts_[0].hook_ = np.random.default_rng(0).random  # a bound method
    model.experts_[1].cls_ = dict  # a class object outside a dict's key types
    art = _forge(saved, tmp_path / "a", sio.dumps(model))
    msg = _refused(art, r"builtins\.dict \(a class or builtin callable, not a dict key "
                        r"type\)", monkeypatch)
    assert "numpy.random._generator.Generator (a bound method)" in msg


def _cloudpickled_lambda() -> bytes:
    import cloudpickle

    return cloudpickle.dumps(lambda x: __import__("os").system("true"))


def test_plain_pickle_renamed_refused(saved: Path, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    for i, data in enumerate((_cloudpickled_lambda(),
                              pickle.dumps(load_surrogate(saved).model))):
        art = _forge(saved, tmp_path / f"a{i}", data)
        _refused(art, r"model.skops is a Python pickle, not a "
                                             r"skops file", monkeypatch)


def test_skops_file_holding_a_pickled_lambda_refused(saved: Path, tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A stored .npy whose payload is a pickled object array holding a lambda."""
    from numpy.lib import format as npf

    model = load_surrogate(saved).model
    model.experts_[0].payload_ = np.zeros(2)
    src = zipfile.ZipFile(io.BytesIO(sio.dumps(model)))
    schema = json.loads(src.read("schema.json"))
    node = schema["content"]["content"]["experts_"]["content"][0]["content"]["content"][
        "payload_"]
    assert node["__loader__"] == "NdArrayNode" and node["type"] == "numpy"
    npy = io.BytesIO()
    npf.write_array_header_1_0(npy, {"descr": "|O", "fortran_order": False,
                                     "shape": (1,)})
    npy.write(_cloudpickled_lambda())
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        for name in src.namelist():
            z.writestr(name, npy.getvalue() if name == node["file"] else src.read(name))
    art = _forge(saved, tmp_path / "a", out.getvalue())
    _refused(art, r"numpy\.ndarray \(NdArrayNode, a pickled object "
                                         r"array\)", monkeypatch)


def test_object_array_of_objects_refused(saved: Path, tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    model = load_surrogate(saved).model
    arr = np.empty(1, dtype=object)
    arr[0] = model.experts_[0].domain_
    model.experts_[0].boxes_ = arr
    art = _forge(saved, tmp_path / "a", sio.dumps(model))
    _refused(art, r"DomainBox \(ObjectNode, inside an object "
                                         r"array\)", monkeypatch)


# ------------------------------------------------------------ the package's own estimators
# the GP reductions other than pls hold the same types (arrays of another projection)
# and take 20-50 s each: slow suite
KINDS: list[Any] = [
    ("min-of-experts", e, r) if r in (None, "pls") else
    pytest.param("min-of-experts", e, r, marks=pytest.mark.slow)
    for e in artifact.EXPERTS
    for r in ((None,) if e in ("linear", "hump-linear") else artifact.REDUCTIONS)]
KINDS += [("mixture", "hump-linear", None), ("mixture", "hump-gp", "pls"),
          ("gp", "gp", "none"), ("gp", "linear", None), ("gp", "hump-linear", None)]


@pytest.mark.parametrize(("kind", "expert", "reduction"), KINDS)
def test_every_estimator_kind_round_trips_under_the_allow_list(
        kind: str, expert: str, reduction: str | None, store: Path) -> None:
    """ALLOWED_NODES was derived from these dumps: each must pass the audit and load."""
    td = from_store(store)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = fit_model(kind, td, 0, model_options(kind, expert, reduction))
    data = sio.dumps(est)
    artifact.audit_model(data)
    back = sio.loads(data, trusted=artifact.check_trusted(sio.get_untrusted_types(data=data)))
    np.testing.assert_array_equal(back.predict(td.X), est.predict(td.X))


# -------------------------------------------------------------------------- card integrity
def test_edited_card_refused(saved: Path, tmp_path: Path) -> None:
    art = _copy(saved, tmp_path / "a")
    card = json.loads((art / CARD_FILE).read_text())
    card["metrics"]["q2_all"] = 0.999  # issue 21: info and run printed it
    (art / CARD_FILE).write_text(json.dumps(card))
    with pytest.raises(InputError, match=r"card.json was edited after it was written"):
        load_surrogate(art)
    # card_sha256 covers every other key, whatever the formatting of the file
    card = json.loads((saved / CARD_FILE).read_text())
    (art / CARD_FILE).write_text(json.dumps(card, indent=None, sort_keys=True))
    assert load_surrogate(art).card == card


def test_card_digest_is_over_every_other_key(saved: Path) -> None:
    card = json.loads((saved / CARD_FILE).read_text())
    assert card["card_sha256"] == card_digest(card)
    for key in card:
        if key == "card_sha256":
            continue
        changed = dict(card, **{key: "x"})
        assert card_digest(changed) != card["card_sha256"], key


# ----------------------------------------------------------------------------- versions
def test_shipped_artifact_is_sealed() -> None:
    card = json.loads((SHIPPED / CARD_FILE).read_text())
    assert card["schema_version"] == artifact.SCHEMA_VERSION
    assert card["card_sha256"] == card_digest(card)
    assert card["model_sha256"] == file_sha256(SHIPPED / MODEL_FILE)


def test_shipped_artifact_loads_without_a_version_warning() -> None:
    import sklearn  # noqa: F401 - imported before the filter: only the load is checked

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_surrogate(SHIPPED)


def test_other_stack_gives_one_warning_of_ours(saved: Path, tmp_path: Path) -> None:
    art = _copy(saved, tmp_path / "a")
    card = json.loads((art / CARD_FILE).read_text())
    card["versions"].update({"sklearn": "1.0.0", "numpy": "1.20.0"})
    card["card_sha256"] = card_digest(card)
    (art / CARD_FILE).write_text(json.dumps(card))
    here = library_versions(artifact.CARD_LIBRARIES)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        load_surrogate(art)
    assert len(rec) == 1 and rec[0].category is ArtifactVersionWarning
    msg = str(rec[0].message)
    assert "\n" not in msg
    assert (f"scikit-learn 1.0.0 (here {here['sklearn']})" in msg
            and f"numpy 1.20.0 (here {here['numpy']})" in msg)


def test_sklearns_own_version_warning_is_folded_into_ours(
        saved: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A model pickled by another scikit-learn, whatever its card says: one line of ours."""
    import sklearn.base
    from sklearn.preprocessing import StandardScaler

    model = load_surrogate(saved).model
    # scikit-learn checks the versions of its own estimators only: give the model one
    model.experts_[0].scaler_ = StandardScaler().fit(np.eye(3))
    monkeypatch.setattr(sklearn.base, "__version__", "0.99.0")  # what dump records
    data = sio.dumps(model)
    monkeypatch.undo()
    art = _forge(saved, tmp_path / "a", data)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        load_surrogate(art)
    cats = [w.category for w in rec]
    assert cats == [ArtifactVersionWarning], [str(w.message) for w in rec]
    assert "scikit-learn 0.99.0 (here " in str(rec[0].message)
