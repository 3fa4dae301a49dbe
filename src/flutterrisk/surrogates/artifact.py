"""Trained surrogates on disk: a folder ``surrogates/NAME/`` with the model and its card.

- ``model.skops``: the fitted estimator, written with :func:`skops.io.dump` (not pickle).
  Before anything is built, :func:`audit_model` reads the file's ``schema.json`` and
  refuses every node whose kind and exact type are not in :data:`ALLOWED_NODES`: the
  flutterrisk estimators and the few scikit-learn/NumPy types they hold when fitted,
  never a function, a method, a class object or a pickled array. This allow-list is the
  security boundary (docs/DESIGN.md, "Trust of surrogate artifacts").
- ``card.json``: what the model is and what it was trained on (:data:`SCHEMA_VERSION`,
  estimator class and parameters, ``feature_names`` and the per-feature training range,
  mechanism classes, ``v_max``, ``training_store_sha256``, ``deck_sha256``, library
  versions, held-out ``metrics`` with ``class_accuracy``, ``ks_distance``, ``q2`` and
  ``rmse`` per mechanism, the SHA-256 of ``model.skops``, a ``created`` timestamp and
  ``card_sha256``, the SHA-256 of the card's own canonical JSON without that key).

The folder is written atomically: both files go to a temporary folder next to the
target, which is then renamed into place (an old artifact is replaced only after the
new one is complete). Loading refuses, with an :class:`~flutterrisk.errors.InputError`
naming the problem, a missing, corrupt or edited card (``card_sha256``), another
``schema_version``, a model file whose hash is not the card's, or types outside the
allow-list; :func:`check_features` refuses a run store whose feature names are not the
card's. Library versions other than the card's give one
:class:`~flutterrisk.errors.ArtifactVersionWarning`.

:func:`train_surrogate` and :func:`validate_surrogate` are the library functions behind
``flutterrisk surrogate train`` / ``validate``.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import io
import json
import os
import shutil
import tempfile
import uuid
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.provenance import file_sha256, library_versions
from flutterrisk.surrogates._common import OutOfDomainWarning
from flutterrisk.surrogates.data import TrainingData, from_store, holdout_split
from flutterrisk.surrogates.metrics import validation_metrics
from flutterrisk.virtual_tests.store import store_sha256

#: version of the artifact layout (card keys, file names); bumped when either changes
SCHEMA_VERSION = 2
MODEL_FILE = "model.skops"
CARD_FILE = "card.json"

#: card keys every reader relies on
CARD_KEYS = ("schema_version", "estimator", "feature_names", "feature_ranges",
             "training_store_sha256", "deck_sha256", "versions", "metrics", "created",
             "model_sha256", "card_sha256")

#: ``--model`` names -> estimator classes
MODELS = ("min-of-experts", "mixture", "gp")
#: per-mechanism experts (``--expert``): Bayesian linear or GP regression, on the
#: speed or on the hump latent of :mod:`flutterrisk.surrogates.crossing`
EXPERTS = ("hump-linear", "linear", "gp", "hump-gp")
#: dimension reductions of a GP expert (``--reduction``; "none": all scaled inputs)
REDUCTIONS = ("none", "pls", "pca", "active_subspace")

#: flutterrisk estimator types a surrogate artifact may hold (exact names)
ALLOWED_FLUTTERRISK_TYPES = frozenset({
    "flutterrisk.surrogates.gp.FlutterGPRegressor",
    "flutterrisk.surrogates.experts.MinOfExpertsGP",
    "flutterrisk.surrogates.experts.MixtureOfExpertsGP",
    "flutterrisk.surrogates.linear.LinearFlutterRegressor",
    "flutterrisk.surrogates.crossing.HumpCrossingRegressor",
    "flutterrisk.surrogates._common.DomainBox",
    "flutterrisk.surrogates.damage.DamageRatioGP",
})
#: the other objects (skops ``ObjectNode``) those estimators hold when fitted: every type
#: found by dumping each kind of :data:`MODELS` x :data:`EXPERTS` x :data:`REDUCTIONS`
#: with :func:`skops.io.dump` (scikit-learn 1.10, skops 0.16); classes whose instances
#: hold data, never a function, a method or a class object
ALLOWED_LIBRARY_TYPES = frozenset({
    "sklearn.gaussian_process._gpr.GaussianProcessRegressor",
    "sklearn.gaussian_process.kernels.ConstantKernel",
    "sklearn.gaussian_process.kernels.Product",
    "sklearn.gaussian_process.kernels.RBF",
    "sklearn.gaussian_process.kernels.Sum",
    "sklearn.gaussian_process.kernels.WhiteKernel",
    "sklearn.linear_model._logistic.LogisticRegression",
    "sklearn.pipeline.Pipeline",
    "sklearn.preprocessing._data.StandardScaler",
})
#: skops node kind (``__loader__`` in ``schema.json``) -> the exact types it may carry.
#: No ``FunctionNode``, ``MethodNode``, ``PartialNode``, ``OperatorFuncNode``,
#: ``ReduceNode`` or ``SparseMatrixNode``: a surrogate never holds a callable. A
#: ``TypeNode`` (a class object) is allowed only as a dict's key type (str), a
#: ``CachedNode`` (a reference to an object met earlier) only with an allowed type.
ALLOWED_NODES: dict[str, frozenset[str]] = {
    "ObjectNode": ALLOWED_FLUTTERRISK_TYPES | ALLOWED_LIBRARY_TYPES,
    "DictNode": frozenset({"builtins.dict"}),
    "ListNode": frozenset({"builtins.list"}),
    "TupleNode": frozenset({"builtins.tuple"}),
    "JsonNode": frozenset({"builtins.str", "builtins.int", "builtins.float",
                           "builtins.bool", "builtins.NoneType"}),
    "NdArrayNode": frozenset({"numpy.ndarray", "numpy.float64"}),
    "RandomStateNode": frozenset({"numpy.random.mtrand.RandomState"}),
    "TypeNode": frozenset({"builtins.str"}),
}
#: every exact type name a surrogate artifact may hold
ALLOWED_TYPES = frozenset().union(*ALLOWED_NODES.values())
#: the libraries whose versions a card records, ``(distribution, card key)``
CARD_LIBRARIES = (("scikit-learn", "sklearn"), ("numpy", "numpy"), ("scipy", "scipy"),
                  ("skops", "skops"))
#: skops nodes that build a callable (named in the refusal)
_CALLABLE_NODES = {"FunctionNode": "a function", "MethodNode": "a bound method",
                   "PartialNode": "a functools.partial", "OperatorFuncNode":
                   "an operator function", "TypeNode": "a class or builtin callable",
                   "ReduceNode": "an object built by calling a constructor"}


def _qualname(obj: Any) -> str:
    t = type(obj)
    return f"{t.__module__}.{t.__qualname__}"


def _params(est: Any) -> dict[str, Any]:
    """``get_params(deep=False)`` as JSON: nested estimators as {class, params}, else repr."""
    out: dict[str, Any] = {}
    for k, v in est.get_params(deep=False).items():
        if v is None or isinstance(v, bool | int | float | str):
            out[k] = v
        elif hasattr(v, "get_params") and hasattr(v, "fit"):
            out[k] = {"class": _qualname(v), "params": _params(v)}
        else:
            out[k] = repr(v)
    return out


# ----------------------------------------------------------------------------- metrics
@dataclass(frozen=True)
class CardMetrics:
    """A surrogate's metrics on runs of direct solves, as its card holds them
    (:func:`card_metrics`; ``to_dict()`` is the card's ``metrics``).

    Attributes
    ----------
    n : int
        Runs.
    n_censored : int
        Of them without flutter below ``v_max``.
    class_accuracy : float or None
        Share of critical mechanisms predicted right; None for a model without
        mechanism classes.
    ks_distance : float
        Kolmogorov-Smirnov distance of the predictive population to the runs' speeds.
    q2, rmse : dict of float
        Per direct critical mechanism (class -> value): ``Q^2`` and RMSE [deck units].
    n_per_mechanism : dict of int
        Runs per direct critical mechanism.
    q2_all, rmse_all : float
        Over all runs that flutter: ``Q^2`` and RMSE [deck units].
    n_out_of_domain : int or None
        Runs outside the model's training box (where it extrapolates); None for a model
        without one.
    """

    n: int
    n_censored: int
    class_accuracy: float | None
    ks_distance: float
    q2: dict[str, float]
    rmse: dict[str, float]
    n_per_mechanism: dict[str, int]
    q2_all: float
    rmse_all: float
    n_out_of_domain: int | None

    def to_dict(self) -> dict[str, Any]:
        """The card's ``metrics`` (JSON-ready)."""
        return {"n": self.n, "n_censored": self.n_censored,
                "class_accuracy": self.class_accuracy, "ks_distance": self.ks_distance,
                "q2": dict(self.q2), "rmse": dict(self.rmse),
                "n_per_mechanism": dict(self.n_per_mechanism), "q2_all": self.q2_all,
                "rmse_all": self.rmse_all, "n_out_of_domain": self.n_out_of_domain}


def card_metrics(model: Any, data: TrainingData) -> CardMetrics:
    """The card's metrics of ``model`` on the runs of ``data`` (direct solves).

    Parameters
    ----------
    model : estimator
        A fitted surrogate.
    data : TrainingData
        The runs (features, direct flutter speeds and mechanism classes).

    Returns
    -------
    CardMetrics
        ``n``, ``n_censored``, ``class_accuracy`` (``None`` for a model without
        mechanism classes), ``ks_distance``, overall ``q2_all``/``rmse_all`` [deck
        units], ``n_out_of_domain`` (runs outside the model's training box, where it
        extrapolates; no warning per call) and per mechanism ``q2``, ``rmse`` (dicts
        class -> value) and ``n_per_mechanism``.
    """
    box = getattr(model, "domain_", None)
    n_out = (None if box is None else
             int(((data.X < box.lo) | (data.X > box.hi)).any(axis=1).sum()))
    with warnings.catch_warnings():
        # counted once in n_out_of_domain instead of a warning per predict call
        warnings.simplefilter("ignore", OutOfDomainWarning)
        m = validation_metrics(model, data.X, data.y, data.mechanism, data.v_max)
    per = m.per_mechanism or {}
    return CardMetrics(
        n=m.n, n_censored=m.n_censored, class_accuracy=m.class_accuracy,
        ks_distance=m.ks_distance,
        q2={c: v.q2 for c, v in per.items()},
        rmse={c: v.rmse for c, v in per.items()},
        n_per_mechanism={c: v.n for c, v in per.items()},
        q2_all=m.q2, rmse_all=m.rmse, n_out_of_domain=n_out)


# ----------------------------------------------------------------------------- save
def save_surrogate(model: Any, folder: str | Path, *, feature_names: list[str],
                   X_train: np.ndarray, training_store_sha256: str | None,
                   deck_sha256: str | None, metrics: dict[str, Any],
                   extra: dict[str, Any] | None = None) -> Path:
    """Write ``model`` and its card to ``folder`` (atomically).

    Parameters
    ----------
    model : fitted estimator
        One of the flutterrisk surrogates (or any scikit-learn estimator whose types
        are in the allow-list).
    folder : path
        Artifact folder (``surrogates/NAME``); an existing artifact there is replaced,
        any other existing non-empty folder is refused.
    feature_names : list of str
        Names of the columns of ``X`` the model was fitted on.
    X_train : ndarray (n_runs, n_features)
        Training inputs (their per-feature min/max go on the card).
    training_store_sha256, deck_sha256 : str or None
        Identity of the training run store and of the deck it came from.
    metrics : dict
        Held-out metrics (:func:`card_metrics`).
    extra : dict, optional
        More card entries (e.g. ``v_max``, ``n_train``); may not override the keys
        of :data:`CARD_KEYS`.

    Returns
    -------
    Path
        The artifact folder.
    """
    import skops.io as sio

    from flutterrisk.jsonio import write_json

    target = Path(folder)
    X = np.asarray(X_train, dtype=float)
    if X.ndim != 2 or X.shape[1] != len(feature_names):
        raise InputError(f"X_train has shape {X.shape} for {len(feature_names)} feature names")
    if target.exists():
        if not target.is_dir():
            raise InputError(f"cannot write surrogate {str(target)!r}: it is a file")
        if any(target.iterdir()) and not (target / CARD_FILE).exists():
            raise InputError(f"cannot write surrogate {str(target)!r}: the folder exists and "
                             f"is not a surrogate artifact (no {CARD_FILE}); not replaced")
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
    try:
        sio.dump(model, tmp / MODEL_FILE)
        card: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "estimator": {"class": _qualname(model), "params": _params(model)},
            "feature_names": list(map(str, feature_names)),
            "feature_ranges": {str(n): [float(lo), float(hi)] for n, lo, hi in
                               zip(feature_names, X.min(axis=0), X.max(axis=0))},
            "classes": [str(c) for c in getattr(model, "classes_", [])] or None,
            "training_store_sha256": training_store_sha256,
            "deck_sha256": deck_sha256,
            "versions": library_versions(CARD_LIBRARIES),
            "metrics": metrics,
            "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "model_sha256": file_sha256(tmp / MODEL_FILE),
        }
        for k, v in (extra or {}).items():
            if k in CARD_KEYS:
                raise InputError(f"extra card entry {k!r} would override a card key")
            card[k] = v
        card["card_sha256"] = card_digest(card)
        write_json(tmp / CARD_FILE, card, what="surrogate card")
        old = None
        if target.exists():
            old = target.with_name(f".{target.name}.old-{uuid.uuid4().hex[:8]}")
            os.replace(target, old)
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


# ----------------------------------------------------------------------------- load
@dataclass
class SurrogateArtifact:
    """A loaded surrogate: the estimator, its card and its folder.

    Attributes
    ----------
    model : estimator
        The fitted surrogate (:data:`MODELS`).
    card : dict
        Its ``card.json`` (features and ranges, hashes, versions, held-out metrics).
    path : Path
        The artifact folder.
    """

    model: Any
    card: dict[str, Any]
    path: Path


def resolve(name: str | Path) -> Path:
    """The artifact folder of ``name``: a path, else ``surrogates/NAME`` when that exists.

    Parameters
    ----------
    name : str or Path
        A folder, or the name of a shipped artifact.

    Returns
    -------
    Path
        The folder (not checked to exist).
    """
    p = Path(name)
    if not p.exists() and len(p.parts) == 1 and (Path("surrogates") / p).exists():
        return Path("surrogates") / p
    return p


def read_card(folder: str | Path) -> dict[str, Any]:
    """The card of an artifact folder, checked (keys, ``schema_version``).

    Parameters
    ----------
    folder : str or Path
        The artifact folder.

    Returns
    -------
    dict
        The card.

    Raises
    ------
    InputError
        Folder or card missing, card not JSON or missing keys, another schema version.
    """
    p = resolve(folder)
    if not p.is_dir():
        raise InputError(f"surrogate {str(folder)!r} not found (expected a folder with "
                         f"{MODEL_FILE} and {CARD_FILE})")
    cf = p / CARD_FILE
    if not cf.is_file():
        raise InputError(f"surrogate {str(p)!r} has no {CARD_FILE}: not a surrogate artifact "
                         "or an incomplete copy")
    try:
        card = json.loads(cf.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"surrogate {str(p)!r}: {CARD_FILE} is corrupt ({exc})") from exc
    if not isinstance(card, dict):
        raise InputError(f"surrogate {str(p)!r}: {CARD_FILE} is corrupt (not a JSON object)")
    if card.get("schema_version") != SCHEMA_VERSION:
        raise InputError(f"surrogate {str(p)!r} has schema_version "
                         f"{card.get('schema_version')!r}; this flutterrisk reads "
                         f"schema_version {SCHEMA_VERSION}: retrain it with "
                         "'flutterrisk surrogate train'")
    missing = [k for k in CARD_KEYS if k not in card]
    if missing:
        raise InputError(f"surrogate {str(p)!r}: {CARD_FILE} is corrupt, it lacks {missing}")
    if not isinstance(card["feature_names"], list):
        raise InputError(f"surrogate {str(p)!r}: {CARD_FILE} is corrupt (feature_names is "
                         "not a list)")
    digest = card_digest(card)
    if digest != card["card_sha256"]:
        raise InputError(f"surrogate {str(p)!r}: {CARD_FILE} was edited after it was "
                         f"written (its content has SHA-256 {digest[:12]}..., its "
                         f"card_sha256 says {str(card['card_sha256'])[:12]}...); retrain or "
                         "restore the artifact")
    return card


def check_trusted(untrusted: list[str]) -> list[str]:
    """The types of a skops file to trust: all must be in :data:`ALLOWED_TYPES` (exact).

    Parameters
    ----------
    untrusted : list of str
        The file's types as ``skops.io.get_untrusted_types`` lists them.

    Returns
    -------
    list of str
        The same types, to pass to ``skops.io.load(trusted=...)``.

    Raises
    ------
    InputError
        Naming the types outside the allow-list.
    """
    bad = [t for t in untrusted if t not in ALLOWED_TYPES]
    if bad:
        raise InputError(f"{MODEL_FILE} holds types outside the allow-list of surrogate "
                         f"types, not loaded: {sorted(bad)}")
    return list(untrusted)


def _node_refusal(loader: str, name: str, why: str) -> str:
    what = _CALLABLE_NODES.get(loader)
    return f"{name} ({what if what else loader}{', ' + why if why else ''})"


def _npy_problem(zf: zipfile.ZipFile, member: Any) -> str:
    """'' when the ``.npy`` array ``member`` of the skops zip has a plain dtype, else why
    not (only its header is read)."""
    from numpy.lib import format as npf

    try:
        with zf.open(str(member)) as fh:
            version = npf.read_magic(fh)
            if version == (1, 0):
                _, _, dtype = npf.read_array_header_1_0(fh)
            else:
                _, _, dtype = npf.read_array_header_2_0(fh)
    except (KeyError, ValueError, OSError) as exc:
        return f"unreadable array {member!r}: {exc}"
    return "a pickled object array" if dtype.hasobject else ""


def _node_verdict(node: dict[str, Any], loader: str, name: str, key_types: bool,
                  in_object_array: bool, zf: zipfile.ZipFile) -> tuple[bool, str]:
    """``(allowed, why not)`` of one schema node of kind ``loader`` and type ``name``."""
    if loader == "CachedNode":
        return name in ALLOWED_TYPES, ""
    if loader == "TypeNode":
        return key_types and name in ALLOWED_NODES[loader], "not a dict key type"
    if name not in ALLOWED_NODES.get(loader, frozenset()):
        return False, ""
    if in_object_array and loader != "JsonNode":
        return False, "inside an object array"
    if loader == "NdArrayNode":
        if node.get("type") == "numpy":
            why = _npy_problem(zf, node.get("file"))
            return not why, why
        if node.get("type") != "json":
            return False, f"array storage {node.get('type')!r}"
    return True, ""


def _audit_node(node: Any, zf: zipfile.ZipFile, bad: set[str], key_types: bool = False,
                in_object_array: bool = False) -> None:
    """Add to ``bad`` the refusals of ``node`` and of every node below it."""
    if isinstance(node, list):
        for v in node:
            _audit_node(v, zf, bad, key_types, in_object_array)
        return
    if not isinstance(node, dict):
        return
    if "__loader__" in node:
        loader = str(node.get("__loader__"))
        name = f"{node.get('__module__')}.{node.get('__class__')}"
        ok, why = _node_verdict(node, loader, name, key_types, in_object_array, zf)
        if not ok:
            bad.add(_node_refusal(loader, name, why))
        if loader == "NdArrayNode" and node.get("type") == "json":
            _audit_node(node.get("content"), zf, bad, in_object_array=True)
            _audit_node(node.get("shape"), zf, bad)
            return
    for k, v in node.items():
        _audit_node(v, zf, bad, key_types=(k == "key_types") or (key_types and k == "content"))


def audit_model(data: bytes, where: str = MODEL_FILE) -> None:
    """Refuse a skops file holding anything but the types of :data:`ALLOWED_NODES`.

    Reads only ``schema.json`` and the headers of the stored ``.npy`` arrays: no object
    is built and nothing is imported, so a hostile file is refused before it can run
    code. Every node of the schema is checked, wherever it sits: its kind
    (``__loader__``) and its exact type; a class object only as a dict key type; an
    object array only of JSON scalars; a stored array only of a non-object dtype.

    Parameters
    ----------
    data : bytes
        Content of the model file.
    where : str
        How messages name the file.

    Raises
    ------
    InputError
        Not a skops file (a Python pickle is named as such); a node kind or type
        outside the allow-list, naming the types.
    """
    if data[:1] == b"\x80":  # the PROTO opcode that starts every pickle of protocol >= 2
        raise InputError(f"{where} is a Python pickle, not a skops file: a pickle can run "
                         "any code when loaded and is never read")
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
        schema = json.loads(zf.read("schema.json"))
    except (zipfile.BadZipFile, KeyError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{where} is not a skops file ({exc})") from exc
    bad: set[str] = set()
    _audit_node(schema, zf, bad)
    if bad:
        shown = sorted(bad)
        raise InputError(f"{where} holds types outside the allow-list of surrogate types, "
                         f"not loaded (nothing was built): {'; '.join(shown[:6])}"
                         f"{f' and {len(shown) - 6} more' if len(shown) > 6 else ''}")


def card_digest(card: dict[str, Any]) -> str:
    """SHA-256 of a card's canonical JSON (sorted keys, no spaces), without ``card_sha256``.

    Detects an edited card (a changed metric, feature or version): it is not a
    signature, anyone who edits the card can compute it again (see docs/DESIGN.md).

    Parameters
    ----------
    card : dict
        The card (its ``card_sha256`` key, if any, is left out).

    Returns
    -------
    str
        The hex digest.
    """
    from flutterrisk.jsonio import to_jsonable

    body = to_jsonable({k: v for k, v in card.items() if k != "card_sha256"})
    text = json.dumps(body, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                      allow_nan=False)
    return hashlib.sha256(text.encode("ascii")).hexdigest()


def version_mismatch(card: dict[str, Any]) -> dict[str, tuple[str, str | None]]:
    """``{package: (artifact's version, this environment's)}`` where the two differ.

    Parameters
    ----------
    card : dict
        The artifact's card (its ``versions``).

    Returns
    -------
    dict
        Empty when every version matches (a package not installed here is left out).
    """
    here = library_versions(CARD_LIBRARIES)
    versions = card.get("versions")
    saved: dict[str, Any] = versions if isinstance(versions, dict) else {}
    return {k: (str(v), here.get(k)) for k, v in saved.items()
            if k in here and v is not None and str(v) != str(here.get(k))}


def _warn_versions(p: Path, diff: dict[str, tuple[str, str | None]]) -> None:
    from flutterrisk.errors import ArtifactVersionWarning

    if not diff:
        return
    names = {"sklearn": "scikit-learn"}
    text = ", ".join(f"{names.get(k, k)} {a} (here {b})" for k, (a, b) in sorted(diff.items()))
    warnings.warn(ArtifactVersionWarning(
        f"surrogate {str(p)!r} was written with {text}: its predictions may differ "
        "slightly; retrain it here ('flutterrisk surrogate retrain') to silence this"),
        stacklevel=3)


def load_surrogate(folder: str | Path) -> SurrogateArtifact:
    """Load an artifact folder: card and model hashes checked, types allow-listed.

    The model file is read once; its bytes are hashed, audited (:func:`audit_model`,
    before any object is built) and loaded. Library versions other than the card's
    give one :class:`~flutterrisk.errors.ArtifactVersionWarning` (scikit-learn's own
    ``InconsistentVersionWarning`` is folded into it).

    Parameters
    ----------
    folder : str or Path
        The artifact folder (``model.skops`` and ``card.json``).

    Returns
    -------
    SurrogateArtifact
        The estimator, its card and the folder.

    Raises
    ------
    InputError
        See :func:`read_card` and :func:`audit_model`; model file missing or not the
        one the card describes (hash, class, number of features).
    """
    import skops.io as sio
    from sklearn.exceptions import InconsistentVersionWarning

    p = resolve(folder)
    card = read_card(p)
    mf = p / MODEL_FILE
    if not mf.is_file():
        raise InputError(f"surrogate {str(p)!r} has no {MODEL_FILE}")
    data = mf.read_bytes()
    sha = hashlib.sha256(data).hexdigest()
    if sha != card["model_sha256"]:
        raise InputError(f"surrogate {str(p)!r}: {MODEL_FILE} has SHA-256 {sha[:12]}..., the "
                         f"card says {str(card['model_sha256'])[:12]}...: the model file was "
                         "changed or belongs to another card")
    audit_model(data, f"surrogate {str(p)!r}: {MODEL_FILE}")
    diff = version_mismatch(card)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            trusted = check_trusted(sio.get_untrusted_types(data=data))
            model = sio.loads(data, trusted=trusted)
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"surrogate {str(p)!r}: {MODEL_FILE} cannot be read ({exc})") from exc
    for w in caught:
        if issubclass(w.category, InconsistentVersionWarning):
            m = w.message
            diff.setdefault("sklearn", (str(getattr(m, "original_sklearn_version", "?")),
                                        str(getattr(m, "current_sklearn_version", "?"))))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    _warn_versions(p, diff)
    cls = card["estimator"].get("class") if isinstance(card["estimator"], dict) else None
    if _qualname(model) != cls:
        raise InputError(f"surrogate {str(p)!r}: {MODEL_FILE} holds a {_qualname(model)}, "
                         f"the card says {cls}")
    n_in = getattr(model, "n_features_in_", None)
    if n_in is not None and int(n_in) != len(card["feature_names"]):
        raise InputError(f"surrogate {str(p)!r}: the model takes {n_in} features, the card "
                         f"names {len(card['feature_names'])}")
    return SurrogateArtifact(model=model, card=card, path=p)


def check_features(card: dict[str, Any], feature_names: list[str]) -> None:
    """Refuse a run store whose features are not the card's (same names, same order).

    Parameters
    ----------
    card : dict
        The artifact's card (its ``feature_names``).
    feature_names : list of str
        The store's features.

    Raises
    ------
    InputError
        Naming the missing, extra or reordered features.
    """
    want = [str(f) for f in card["feature_names"]]
    have = [str(f) for f in feature_names]
    if want == have:
        return
    missing = [f for f in want if f not in have]
    extra = [f for f in have if f not in want]
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"lacks {missing[:5]}{' ...' if len(missing) > 5 else ''}")
        if extra:
            parts.append(f"has extra {extra[:5]}{' ...' if len(extra) > 5 else ''}")
        raise InputError("run store features do not match the surrogate's card: the store "
                         + " and ".join(parts) + f" ({len(have)} store features, "
                         f"{len(want)} card features)")
    i = next(k for k, (a, b) in enumerate(zip(want, have)) if a != b)
    raise InputError(f"run store features are the surrogate's in another order (first at "
                     f"column {i}: store {have[i]!r}, card {want[i]!r})")


# ----------------------------------------------------------------------------- train
def model_options(kind: str, expert: str | None = None, reduction: str | None = None,
                  n_components: int | None = None) -> dict[str, Any]:
    """Checked estimator options of a ``kind`` surrogate, with their defaults.

    ``expert`` defaults to ``"hump-linear"`` for the mechanism-aware kinds and ``"gp"``
    for ``kind="gp"`` (a single model of the critical speed); ``reduction`` (GP experts
    only) to ``"pls"``, since a GP on all ~160 scaled inputs of 2000 runs is poorly
    determined and takes more than 30 minutes; ``n_components`` to the GP's own choice.

    Parameters
    ----------
    kind : {"min-of-experts", "mixture", "gp"}
        The estimator.
    expert : {"hump-linear", "linear", "gp", "hump-gp"}, optional
        The experts' model.
    reduction : {"none", "pls", "pca", "active_subspace"}, optional
        The GP experts' input reduction.
    n_components : int, optional
        Its dimension.

    Returns
    -------
    dict
        ``expert``, ``reduction``, ``n_components`` as the estimator takes them.

    Raises
    ------
    InputError
        An unknown value, or an option the kind does not take.
    """
    if kind not in MODELS:
        raise InputError(f"model must be one of {MODELS}, got {kind!r}")
    ex = expert or ("gp" if kind == "gp" else "hump-linear")
    if ex not in EXPERTS:
        raise InputError(f"expert must be one of {EXPERTS}, got {ex!r}")
    gp_expert = ex in ("gp", "hump-gp")
    if not gp_expert and (reduction is not None or n_components is not None):
        raise InputError(f"reduction and n_components are options of a GP expert ('gp', "
                         f"'hump-gp'), not of {ex!r}")
    red = reduction or ("pls" if gp_expert else None)
    if red is not None and red not in REDUCTIONS:
        raise InputError(f"reduction must be one of {REDUCTIONS}, got {red!r}")
    if n_components is not None and (int(n_components) != n_components or n_components < 1):
        raise InputError(f"n_components must be an integer >= 1, got {n_components!r}")
    return {"expert": ex, "reduction": red,
            "n_components": None if n_components is None else int(n_components)}


def _make_expert(options: dict[str, Any]) -> Any:
    from flutterrisk.surrogates.crossing import HumpCrossingRegressor
    from flutterrisk.surrogates.gp import FlutterGPRegressor
    from flutterrisk.surrogates.linear import LinearFlutterRegressor

    ex = options["expert"]
    if ex in ("gp", "hump-gp"):
        red = None if options["reduction"] in (None, "none") else options["reduction"]
        base: Any = FlutterGPRegressor(reduction=red, n_components=options["n_components"])
    else:
        base = LinearFlutterRegressor()
    return HumpCrossingRegressor(base=base) if ex.startswith("hump-") else base


def make_model(kind: str, v_max: float | None, random_state: int | None,
               options: dict[str, Any] | None = None) -> Any:
    """A fresh estimator for ``--model`` ``kind`` (:data:`MODELS`) and ``options``.

    Parameters
    ----------
    kind : {"min-of-experts", "mixture", "gp"}
        The estimator.
    v_max : float or None
        Top of the analysed speed range (censoring level) [store units].
    random_state : int or None
        The estimator's seed.
    options : dict, optional
        Checked options (:func:`model_options`; default its defaults).

    Returns
    -------
    estimator
        Unfitted.
    """
    from flutterrisk.surrogates.experts import MinOfExpertsGP, MixtureOfExpertsGP

    opts = model_options(kind) if options is None else model_options(kind, **options)
    expert = _make_expert(opts)
    if kind == "min-of-experts":
        return MinOfExpertsGP(expert, v_max=v_max, random_state=random_state)
    if kind == "mixture":
        return MixtureOfExpertsGP(expert, v_max=v_max, random_state=random_state)
    params = expert.get_params()
    upd = {k: v for k, v in (("v_max", v_max), ("random_state", random_state))
           if k in params}
    return expert.set_params(**upd)


def _subset(td: TrainingData, rows: np.ndarray) -> TrainingData:
    def take(a: Any) -> Any:
        return None if a is None else a[rows]

    return TrainingData(X=td.X[rows], y=td.y[rows], mechanism=td.mechanism[rows],
                        feature_names=td.feature_names, run=td.run[rows], v_max=td.v_max,
                        class_names=td.class_names, class_speeds=take(td.class_speeds),
                        class_frequencies=take(td.class_frequencies),
                        participation=take(td.participation), n_failed=td.n_failed,
                        attrs=td.attrs)


def fit_model(kind: str, td: TrainingData, random_state: int | None,
              options: dict[str, Any] | None = None) -> Any:
    """Fit a ``kind`` estimator (with ``options``, :func:`model_options`) on the
    training arrays.

    Parameters
    ----------
    kind : {"min-of-experts", "mixture", "gp"}
        The estimator (:data:`MODELS`).
    td : TrainingData
        The training runs (their ``v_max`` censors runs without flutter).
    random_state : int or None
        The estimator's seed.
    options : dict, optional
        Checked options (:func:`model_options`; default its defaults).

    Returns
    -------
    estimator
        Fitted.
    """
    model = make_model(kind, td.v_max, random_state, options)
    if kind == "min-of-experts":
        cs, names = td.require_class_speeds()
        return model.fit(td.X, cs, class_names=names)
    if kind == "mixture":
        return model.fit(td.X, td.y, mechanism=td.mechanism)
    return model.fit(td.X, td.y)


def train_surrogate(runs: str | Path, out: str | Path, *, model: str = "min-of-experts",
                    holdout: float = 0.2, seed: int | None = 0, expert: str | None = None,
                    reduction: str | None = None, n_components: int | None = None,
                    v_max: float | None = None) -> SurrogateArtifact:
    """Fit a surrogate on a run store, measure it on held-out runs, save the artifact.

    Parameters
    ----------
    runs : path
        Run store (:func:`flutterrisk.virtual_tests.store.load_store`).
    out : path
        Artifact folder to write.
    model : {"min-of-experts", "mixture", "gp"}
    holdout : float
        Fraction of the usable runs held out for the card's metrics, in (0, 1).
    seed : int or None
        Seed of the hold-out split and the estimator.
    expert, reduction, n_components
        Estimator options (:func:`model_options`), kept on the card for retraining.
    v_max : float, optional
        Top of the analysed speed range [store units] when the store does not record
        it (attribute ``v_max``): a mechanism without a crossing below it is censored.

    Returns
    -------
    SurrogateArtifact
        The saved artifact, as :func:`load_surrogate` reads it back.
    """
    opts = model_options(model, expert, reduction, n_components)
    if not 0.0 < holdout < 1.0:
        raise InputError(f"holdout must be a fraction in (0, 1), got {holdout}")
    td = from_store(runs, v_max=v_max)
    tr, te = holdout_split(td.X.shape[0], holdout, seed, what="run store")
    train, test = _subset(td, tr), _subset(td, te)
    if not np.isfinite(test.y).any():
        raise InputError(f"none of the {te.size} held-out runs flutters below v_max: no "
                         "metric can be computed (more runs or a larger holdout)")
    est = fit_model(model, train, seed, opts)
    metrics = card_metrics(est, test).to_dict()
    path = Path(runs)
    store_sha = store_sha256(path)
    deck = td.attrs.get("deck_sha256")
    folder = save_surrogate(
        est, out, feature_names=td.feature_names, X_train=train.X,
        training_store_sha256=store_sha, deck_sha256=None if deck is None else str(deck),
        metrics=metrics,
        extra={"model": model, "model_options": opts, "v_max": td.v_max,
               "n_train": int(tr.size),
               "n_holdout": int(te.size), "holdout": holdout, "seed": seed,
               "n_failed_runs": td.n_failed, "training_store": str(runs)})
    return load_surrogate(folder)


def validation_data(art: SurrogateArtifact, runs: str | Path | TrainingData) -> TrainingData:
    """The runs of a store to validate ``art`` against, checked against its card.

    The store's features must be the card's (:func:`check_features`); a store without
    a ``v_max`` attribute takes the card's (the censoring level of runs without
    flutter). ``runs`` may be a store already read (the same checks apply), so the
    metrics and the figures of one validation read the store once.

    Parameters
    ----------
    art : SurrogateArtifact
        The artifact.
    runs : str, Path or TrainingData
        The run store, or its runs already read.

    Returns
    -------
    TrainingData
        The store's runs.

    Raises
    ------
    InputError
        A damage-ratio surrogate (validated on paired stores); other features; a store
        of another deck (``deck_sha256``, when both record it); no run with flutter
        below ``v_max``.
    """
    _refuse_damage_ratio(art, "validated")
    td = runs if isinstance(runs, TrainingData) else from_store(runs)
    check_features(art.card, td.feature_names)
    deck, want = td.attrs.get("deck_sha256"), art.card.get("deck_sha256")
    if deck is not None and want is not None and str(deck) != str(want):
        raise InputError(f"run store {str(runs)!r} comes from another deck (deck_sha256 "
                         f"{str(deck)[:12]}..., the surrogate's {str(want)[:12]}...): its "
                         "features match by name only, validate against runs of the "
                         "surrogate's deck")
    if art.card.get("v_max") is not None and td.v_max is None:
        td.v_max = float(art.card["v_max"])
    if not np.isfinite(td.y).any():
        raise InputError(f"run store {str(runs)!r} has no run with flutter below v_max: "
                         "nothing to validate against")
    return td


def validate_surrogate(name: str | Path | SurrogateArtifact, runs: str | Path | TrainingData
                       ) -> tuple[SurrogateArtifact, CardMetrics]:
    """The card's metrics of a saved (or loaded) surrogate on another run store.

    The store's features must be the card's (:func:`validation_data`). The figures of
    the same validation are :func:`flutterrisk.surrogates.plots.plot_validation`.

    Parameters
    ----------
    name : str, Path or SurrogateArtifact
        The artifact (:func:`resolve`), or one loaded.
    runs : str, Path or TrainingData
        The run store, or its runs already read.

    Returns
    -------
    artifact : SurrogateArtifact
        The artifact validated.
    metrics : CardMetrics
        :func:`card_metrics` on the store's runs.
    """
    art = name if isinstance(name, SurrogateArtifact) else load_surrogate(name)
    return art, card_metrics(art.model, validation_data(art, runs))


def _refuse_damage_ratio(art: SurrogateArtifact, what: str) -> None:
    """A damage-ratio card (``kind = "damage_ratio"``) models ``V_damaged / V_undamaged``
    of paired stores: neither validation nor retraining on one run store applies."""
    if art.card.get("kind") == "damage_ratio":
        raise InputError(
            f"surrogate {str(art.path)!r} is a damage-ratio surrogate "
            f"({art.card.get('target', 'V_damaged / V_undamaged')}): it is {what} on "
            "paired damaged and undamaged run stores of one seed (analyses/"
            "damage_campaign.py, whose 5-fold cross-validation gives the card's "
            "metrics), not on one run store")


# ----------------------------------------------------------------------------- retrain
def _concat(tds: list[TrainingData], where: list[str]) -> TrainingData:
    """One TrainingData from several stores of the same features and classes."""
    first = tds[0]
    for td, w in zip(tds[1:], where[1:]):
        if td.feature_names != first.feature_names:
            raise InputError(f"run store {w!r} has other features than {where[0]!r}")
        if (td.class_names is None) != (first.class_names is None) or (
                td.class_names is not None and td.class_names != first.class_names):
            raise InputError(f"run store {w!r} has mechanism classes {td.class_names}, "
                             f"{where[0]!r} has {first.class_names}")
    vmax = [td.v_max for td in tds if td.v_max is not None]
    if vmax and any(abs(v - vmax[0]) > 1e-9 * abs(vmax[0]) for v in vmax):
        raise InputError(f"the run stores have different v_max {sorted(set(vmax))}: the "
                         "censoring level of 'no flutter' runs must be one")

    def cat(name: str) -> Any:
        parts = [getattr(td, name) for td in tds]
        if any(p is None for p in parts):
            return None
        shapes = {p.shape[1:] for p in parts}
        return np.concatenate(parts) if len(shapes) == 1 else None

    offset, runs = 0, []
    for td in tds:  # run indices made unique across stores
        runs.append(td.run + offset)
        offset += int(td.run.max()) + 1 if td.run.size else 0
    return TrainingData(X=np.concatenate([td.X for td in tds]),
                        y=np.concatenate([td.y for td in tds]),
                        mechanism=np.concatenate([td.mechanism for td in tds]),
                        feature_names=first.feature_names, run=np.concatenate(runs),
                        v_max=vmax[0] if vmax else None, class_names=first.class_names,
                        class_speeds=cat("class_speeds"),
                        class_frequencies=cat("class_frequencies"),
                        participation=cat("participation"),
                        n_failed=sum(td.n_failed for td in tds), attrs=dict(first.attrs))


@dataclass(frozen=True)
class MetricChange:
    """One held-out metric before and after a retraining (:func:`retrain_surrogate`).

    Attributes
    ----------
    old, new : float or None
        The old card's value and the new one (None where a card has none).
    change : float or None
        ``new - old`` (None when either is None).
    """

    old: float | None
    new: float | None
    change: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"old": self.old, "new": self.new, "change": self.change}


@dataclass(frozen=True)
class MetricChanges:
    """The held-out metrics' changes of a retraining (``to_dict()``: the new card's
    ``metric_changes``).

    Attributes
    ----------
    changes : dict of MetricChange
        By metric: the scalar metrics (``class_accuracy``, ``ks_distance``, ``q2_all``,
        ``rmse_all``, ``n``), then ``q2[CLASS]`` and ``rmse[CLASS]`` per mechanism class.
    """

    changes: dict[str, MetricChange]

    def to_dict(self) -> dict[str, Any]:
        """``{metric: {"old", "new", "change"}}`` (JSON-ready)."""
        return {k: v.to_dict() for k, v in self.changes.items()}


def _metric_changes(old: dict[str, Any], new: dict[str, Any]) -> MetricChanges:
    """The changes of the scalar and per-mechanism metrics."""
    out: dict[str, MetricChange] = {}
    for k in ("class_accuracy", "ks_distance", "q2_all", "rmse_all", "n"):
        a, b = old.get(k), new.get(k)
        out[k] = MetricChange(a, b, None if a is None or b is None else float(b) - float(a))
    for k in ("q2", "rmse"):
        for c in sorted(set(old.get(k) or {}) | set(new.get(k) or {})):
            a, b = (old.get(k) or {}).get(c), (new.get(k) or {}).get(c)
            out[f"{k}[{c}]"] = MetricChange(a, b, None if a is None or b is None
                                            else float(b) - float(a))
    return MetricChanges(out)


def retrain_surrogate(name: str | Path, runs: list[str | Path], *,
                      out: str | Path | None = None, include_original: bool = True
                      ) -> tuple[SurrogateArtifact, MetricChanges]:
    """Refit an artifact's configuration on more (or new) run stores.

    The estimator kind, hold-out fraction and seed are the card's. The training runs
    are those of ``runs`` plus, with ``include_original``, the card's original
    training store(s) (which must still exist unchanged: same SHA-256). Every store must
    have the card's feature names (same order) and deck (``deck_sha256``). The new card
    has ``version`` = old + 1, the ``previous`` card's identity and metrics, and
    ``metric_changes`` (old, new, change of each held-out metric; note the held-out
    runs are drawn from the new, larger set).

    Parameters
    ----------
    name : path
        Existing artifact folder (or ``surrogates/NAME``).
    runs : list of paths
        Run stores to add.
    out : path, optional
        Where to write the retrained artifact; default: replace ``name`` (atomically).
    include_original : bool
        Train on the original training store(s) too.

    Returns
    -------
    (SurrogateArtifact, MetricChanges)
        The new artifact and its ``metric_changes``.

    Raises
    ------
    InputError
        Artifact unreadable; a damage-ratio surrogate (trained on paired stores); a
        store with other features or from another deck; the original store missing or
        changed (with ``include_original``); too few runs.
    """
    art = load_surrogate(name)
    _refuse_damage_ratio(art, "trained")
    card = art.card
    kind = card.get("model")
    if kind not in MODELS:
        raise InputError(f"surrogate {str(art.path)!r}: its card has no trainable "
                         f"configuration (model = {kind!r}, expected one of {MODELS})")
    if not runs:
        raise InputError("retrain needs at least one run store")
    holdout = float(card.get("holdout", 0.2))
    seed = card.get("seed", 0)
    sources: list[dict[str, Any]] = []
    if include_original:
        prev = card.get("training_stores") or [
            {"path": card.get("training_store"), "sha256": card["training_store_sha256"]}]
        for entry in prev:
            p = entry.get("path")
            if p is None or not Path(p).exists():
                raise InputError(
                    f"surrogate {str(art.path)!r}: its original training store {p!r} is not "
                    "found; give it among the run stores, or retrain on the new stores "
                    "only (--no-original)")
            sha = store_sha256(p)
            if sha != entry.get("sha256"):
                raise InputError(
                    f"surrogate {str(art.path)!r}: the original training store {p!r} has "
                    f"changed since training (SHA-256 {sha[:12]}..., the card says "
                    f"{str(entry.get('sha256'))[:12]}...); give the stores to train on "
                    "explicitly with --no-original")
            sources.append({"path": str(p), "sha256": sha})
    for r in runs:
        p = Path(r)
        if not p.exists():
            raise InputError(f"run store {str(r)!r} not found")
        sha = store_sha256(p)
        if any(s["sha256"] == sha for s in sources):
            continue  # the same store given twice (or the original again): counted once
        sources.append({"path": str(r), "sha256": sha})
    tds, where = [], []
    for src in sources:
        td = from_store(src["path"])
        try:
            check_features(card, td.feature_names)
        except InputError as exc:
            raise InputError(f"run store {src['path']!r}: {exc} -- an incompatible feature "
                             "schema; retrain needs the card's features") from None
        deck = td.attrs.get("deck_sha256")
        if card.get("deck_sha256") is not None and deck is not None and \
                str(deck) != str(card["deck_sha256"]):
            raise InputError(f"run store {src['path']!r} comes from another deck (deck_sha256 "
                             f"{str(deck)[:12]}..., the surrogate's "
                             f"{str(card['deck_sha256'])[:12]}...)")
        if td.v_max is None and card.get("v_max") is not None:
            td.v_max = float(card["v_max"])
        tds.append(td)
        where.append(src["path"])
    td = _concat(tds, where)
    tr, te = holdout_split(td.X.shape[0], holdout, seed, what="the run stores")
    train, test = _subset(td, tr), _subset(td, te)
    if not np.isfinite(test.y).any():
        raise InputError(f"none of the {te.size} held-out runs flutters below v_max")
    # cards written before the options existed: the estimator of that time
    opts = card.get("model_options") or {"expert": "gp", "reduction": "none"}
    est = fit_model(kind, train, seed, opts)
    metrics = card_metrics(est, test).to_dict()
    changes = _metric_changes(card["metrics"], metrics)
    combined = hashlib.sha256("".join(s["sha256"] for s in sources).encode()).hexdigest()
    version = int(card.get("version", 1)) + 1
    extra = {k: v for k, v in card.items() if k not in CARD_KEYS and k not in
             ("classes", "previous", "metric_changes", "training_stores", "version")}
    extra.update({
        "model": kind, "model_options": model_options(kind, **opts), "v_max": td.v_max,
        "n_train": int(tr.size), "n_holdout": int(te.size),
        "holdout": holdout, "seed": seed, "n_failed_runs": td.n_failed,
        "training_store": sources[0]["path"] if len(sources) == 1 else None,
        "training_stores": sources, "version": version,
        "previous": {"version": version - 1, "created": card["created"],
                     "model_sha256": card["model_sha256"],
                     "training_store_sha256": card["training_store_sha256"],
                     "n_train": card.get("n_train"), "metrics": card["metrics"]},
        "metric_changes": changes.to_dict(),
    })
    deck_sha = card.get("deck_sha256")
    folder = save_surrogate(est, art.path if out is None else out,
                            feature_names=td.feature_names, X_train=train.X,
                            training_store_sha256=sources[0]["sha256"] if len(sources) == 1
                            else combined, deck_sha256=deck_sha, metrics=metrics, extra=extra)
    return load_surrogate(folder), changes


__all__ = [
    "ALLOWED_FLUTTERRISK_TYPES",
    "ALLOWED_LIBRARY_TYPES",
    "ALLOWED_NODES",
    "ALLOWED_TYPES",
    "CARD_FILE",
    "CARD_LIBRARIES",
    "EXPERTS",
    "MODELS",
    "MODEL_FILE",
    "REDUCTIONS",
    "SCHEMA_VERSION",
    "CardMetrics",
    "MetricChange",
    "MetricChanges",
    "SurrogateArtifact",
    "audit_model",
    "card_digest",
    "card_metrics",
    "check_features",
    "check_trusted",
    "fit_model",
    "load_surrogate",
    "make_model",
    "model_options",
    "read_card",
    "resolve",
    "retrain_surrogate",
    "save_surrogate",
    "train_surrogate",
    "validate_surrogate",
    "validation_data",
    "version_mismatch",
]
