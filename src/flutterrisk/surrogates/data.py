"""Run store -> training arrays for the surrogates.

Reads a virtual-test run store (the xarray Dataset of
:mod:`flutterrisk.virtual_tests.store`; any tail model, any deck) into ``X``
(``features``), the critical flutter speed ``y``, the critical mechanism class and,
where the store has them, each class's own lowest flutter speed/frequency
(``class_flutter_speed``, ``class_flutter_frequency``, dims ``(run, <class dim>)``)
and the modal participations of the critical flutter mode (``participation``,
``(run, mode)``). Damage features (size, type, location, repair) are ordinary
columns of ``features``. Nothing here depends on which tail model wrote the store.

Runs by ``status``:

- ``"ok"``: finite flutter speed, a class label;
- ``"no_flutter"``: no crossing below the analysed range: ``y = NaN``, used by the
  estimators as a censored observation ``V > v_max`` (never dropped);
- ``"failed"``: the solve failed, nothing is known about the speed: left out, and
  counted in :attr:`TrainingData.n_failed` (a warning says how many).
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray

from flutterrisk.errors import InputError

#: variables every model needs
REQUIRED = ("features", "flutter_speed", "status")


def _require(ds: xr.Dataset, name: str, why: str) -> xr.DataArray:
    if name not in ds.variables:
        have = ", ".join(sorted(str(v) for v in ds.data_vars))
        raise InputError(f"run store lacks the variable {name!r} ({why}); it has: {have}")
    return ds[name]


@dataclass
class TrainingData:
    """Arrays of one run store, ready for the estimators.

    Attributes
    ----------
    X : ndarray (n_runs, n_features)
    y : ndarray (n_runs,)
        Critical flutter speed [deck units], NaN where ``status == "no_flutter"``.
    mechanism : ndarray of str (n_runs,)
        Critical mechanism class ("" where no flutter).
    feature_names : list of str
    run : ndarray of int
        Run indices kept.
    v_max : float or None
        Top of the analysed speed range (censoring level of NaN targets).
    class_names : list of str or None
        Mechanism classes of ``class_speeds`` columns.
    class_speeds, class_frequencies : ndarray (n_runs, n_classes) or None
        Each class's own lowest flutter speed/frequency (NaN: none below ``v_max``).
    participation : ndarray (n_runs, n_modes) or None
    n_failed : int
        Failed runs left out.
    attrs : dict
        Store attributes (``deck_sha256``, ...).
    """

    X: NDArray[np.float64]
    y: NDArray[np.float64]
    mechanism: NDArray[Any]
    feature_names: list[str]
    run: NDArray[np.int64]
    v_max: float | None
    class_names: list[str] | None = None
    class_speeds: NDArray[np.float64] | None = None
    class_frequencies: NDArray[np.float64] | None = None
    participation: NDArray[np.float64] | None = None
    n_failed: int = 0
    attrs: dict[str, Any] = field(default_factory=dict)

    def require_class_speeds(self) -> tuple[NDArray[np.float64], list[str]]:
        """``(class_speeds, class_names)``, or a clear error if the store has none."""
        if self.class_speeds is None or self.class_names is None:
            raise InputError(
                "run store lacks the variable 'class_flutter_speed' (dims (run, "
                "mechanism_class): each mechanism's own lowest flutter speed), needed by "
                "MinOfExpertsGP; use MixtureOfExpertsGP with y and mechanism labels, or a "
                "store written by a tail model that records it"
            )
        return self.class_speeds, self.class_names

    def require_participation(self) -> NDArray[np.float64]:
        """``participation`` (run, mode), or a clear error if the store has none."""
        if self.participation is None:
            raise InputError("run store lacks the variable 'participation' (dims (run, mode))")
        return self.participation


def _class_labels(ds: xr.Dataset, var: str, dim: str, n: int) -> list[str]:
    """Names along the class dimension of ``var``."""
    if dim in ds.coords and ds[dim].dims == (dim,):
        return [str(v) for v in ds[dim].values]
    for _name, v in ds.variables.items():
        if v.dims == (dim,) and v.dtype.kind in "OUS":
            return [str(s) for s in v.values]
    for src in (ds[var].attrs, ds.attrs):
        for key in ("classes", "mechanism_classes", f"{dim}_names"):
            if key in src:
                val = src[key]
                names = json.loads(val) if isinstance(val, str) and val.startswith("[") else (
                    val.split(",") if isinstance(val, str) else list(val))
                names = [str(s).strip() for s in names]
                if len(names) == n:
                    return names
    raise InputError(f"run store variable {var!r} has {n} columns along {dim!r} but no "
                     f"names for them (a coordinate or attribute 'classes')")


def from_store(store: xr.Dataset | str | Path, *, v_max: float | None = None,
               features: list[str] | None = None) -> TrainingData:
    """Training arrays of a run store.

    Parameters
    ----------
    store : xarray.Dataset or path
        The run store (a path is read with
        :func:`flutterrisk.virtual_tests.store.load_store`).
    v_max : float, optional
        Top of the analysed speed range [deck units]; default the store attribute
        ``v_max`` when present. Needed by the estimators when runs have no flutter.
    features : list of str, optional
        Feature names to keep (in this order); default all. Missing names are an
        error naming them.

    Returns
    -------
    TrainingData
        The training arrays of the store's usable runs.

    Raises
    ------
    InputError
        Missing variables or features, NaN features in usable runs, inconsistent
        statuses.
    """
    if isinstance(store, (str, Path)):
        from flutterrisk.virtual_tests.store import load_store

        ds = load_store(store)
    else:
        ds = store
    for name in REQUIRED:
        _require(ds, name, "every surrogate needs it")
    F = _require(ds, "features", "inputs")
    if F.dims != ("run", "feature"):
        F = F.transpose("run", "feature")
    names = [str(v) for v in ds["feature"].values]
    status = np.array([str(s) for s in ds["status"].values], dtype=object)
    bad_status = sorted(set(status) - {"ok", "no_flutter", "failed"})
    if bad_status:
        raise InputError(f"run store has unknown status values {bad_status}")
    keep = status != "failed"
    n_failed = int((~keep).sum())
    if n_failed:
        warnings.warn(f"{n_failed} failed runs left out of the training data (their flutter "
                      "speed is unknown, not censored)", UserWarning, stacklevel=2)
    X = np.asarray(F.values, dtype=float)
    if features is not None:
        idx = {n: i for i, n in enumerate(names)}
        missing = [f for f in features if f not in idx]
        if missing:
            raise InputError(f"run store lacks the features {missing[:5]}"
                             f"{' ...' if len(missing) > 5 else ''} ({len(missing)} missing)")
        X = X[:, [idx[f] for f in features]]
        names = list(features)
    y = np.asarray(ds["flutter_speed"].values, dtype=float)
    X, y, st = X[keep], y[keep], status[keep]
    if not np.all(np.isfinite(X)):
        r = int(np.argwhere(~np.isfinite(X))[0][0])
        raise InputError(f"run {int(ds['run'].values[keep][r])} has non-finite features")
    ok_nan = (st == "ok") & ~np.isfinite(y)
    if ok_nan.any():
        raise InputError(f"{int(ok_nan.sum())} runs have status 'ok' but no finite "
                         "flutter_speed")
    y = np.where(st == "no_flutter", np.nan, y)
    if "mechanism_class" in ds.variables and ds["mechanism_class"].dims == ("run",):
        mech = np.array([str(s) for s in ds["mechanism_class"].values], dtype=object)[keep]
        mech = np.where(st == "no_flutter", "", mech)
    else:
        mech = np.full(y.shape, "", dtype=object)
    vm = v_max if v_max is not None else ds.attrs.get("v_max")
    vm = None if vm in (None, "") else float(vm)
    if vm is not None and not np.isfinite(vm):
        vm = None  # a store of a deck without a known top speed writes NaN
    out = TrainingData(X=X, y=y, mechanism=mech, feature_names=names,
                       run=np.asarray(ds["run"].values, dtype=np.int64)[keep], v_max=vm,
                       n_failed=n_failed, attrs=dict(ds.attrs))
    _add_optional_columns(out, ds, keep)
    return out


def _add_optional_columns(out: TrainingData, ds: xr.Dataset, keep: NDArray[np.bool_]
                          ) -> None:
    """Set ``out``'s per-class speeds and frequencies and its participation from the
    store's optional variables, on the kept runs ``keep``."""
    if "class_flutter_speed" in ds.variables:
        cs = ds["class_flutter_speed"]
        if len(cs.dims) != 2 or "run" not in cs.dims:
            raise InputError(f"class_flutter_speed must have dims (run, mechanism_class), "
                             f"got {cs.dims}")
        cdim = str(next(d for d in cs.dims if d != "run"))
        cs = cs.transpose("run", cdim)
        out.class_names = _class_labels(ds, "class_flutter_speed", cdim, cs.shape[1])
        out.class_speeds = np.asarray(cs.values, dtype=float)[keep]
        if "class_flutter_frequency" in ds.variables:
            out.class_frequencies = np.asarray(
                ds["class_flutter_frequency"].transpose("run", cdim).values, dtype=float)[keep]
    if "participation" in ds.variables:
        out.participation = np.asarray(
            ds["participation"].transpose("run", ...).values, dtype=float)[keep]


def classes_from_participation(participation: ArrayLike, mode_class: ArrayLike
                               ) -> NDArray[Any]:
    """Critical mechanism class per run: the class whose modes hold most participation.

    Parameters
    ----------
    participation : array_like (n_runs, n_modes)
        Participation of each natural mode in the critical flutter mode (>= 0).
    mode_class : sequence of str (n_modes,)
        Mechanism class each mode belongs to.

    Returns
    -------
    ndarray of object (n_runs,)
        The class name of each run (``""`` for a run without participation).
    """
    P = np.asarray(participation, dtype=float)
    mc = np.asarray(mode_class, dtype=object)
    if P.ndim != 2 or P.shape[1] != mc.size:
        raise InputError(f"participation has shape {P.shape} for {mc.size} mode classes")
    names = sorted({str(c) for c in mc})
    S = np.column_stack([np.nansum(np.where(mc == c, P, 0.0), axis=1) for c in names])
    lab = np.asarray(names, dtype=object)[np.argmax(S, axis=1)]
    return np.where(np.nansum(P, axis=1) > 0, lab, "")


def holdout_split(n: int, holdout: float, seed: int | None, what: str = "run store"
                  ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """The training and held-out rows of a surrogate's split.

    One permutation of ``n`` rows by ``numpy.random.default_rng(seed)``, the first
    ``round(holdout n)`` held out: the one split of
    :func:`~flutterrisk.surrogates.artifact.train_surrogate`,
    :func:`~flutterrisk.surrogates.artifact.retrain_surrogate`, the frequency GPs
    (:func:`~flutterrisk.surrogates.frequency.fit_frequency_surrogates`) and of whoever
    recovers an artifact's held-out rows from its card (``holdout``, ``seed``).

    Parameters
    ----------
    n : int
        Rows.
    holdout : float
        Held-out share, in (0, 1).
    seed : int or None
        Seed of the permutation.
    what : str
        What the rows are, for the error message.

    Returns
    -------
    train, held_out : ndarray of int
        Sorted row indices.

    Raises
    ------
    InputError
        A share outside (0, 1), or one that leaves fewer than 2 rows on either side.
    """
    if not 0.0 < float(holdout) < 1.0:
        raise InputError(f"holdout must be in (0, 1), got {holdout!r}")
    n = int(n)
    n_hold = round(float(holdout) * n)
    if n_hold < 2 or n - n_hold < 2:
        raise InputError(f"{what} has {n} usable runs: holdout = {holdout} leaves "
                         f"{n - n_hold} to train and {n_hold} to validate (at least 2 of "
                         "each are needed)")
    perm = np.random.default_rng(seed).permutation(n)
    return np.sort(perm[n_hold:]), np.sort(perm[:n_hold])


__all__ = ["TrainingData", "classes_from_participation", "from_store", "holdout_split"]
