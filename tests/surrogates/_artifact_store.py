"""A small synthetic run store written to NetCDF, for the artifact and CLI tests.

Two analytic mechanisms on three features ``x ~ N(0, I)`` (``x2`` inert for ``fin``):
``fin``: ``V_1 = 1.00 + 0.08 x0 + 0.04 x1``; ``rudder``: ``V_2 = 1.06 + 0.02 x2``;
``V_f = min(V_1, V_2)``, the critical mechanism the argmin. Layout of
:mod:`flutterrisk.virtual_tests.store` (``features (run, feature)``, ``flutter_speed``,
``mechanism_class``, ``status``) plus ``class_flutter_speed (run, mech_class)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

CLASSES = ("fin", "rudder")
FEATURES = ("x0", "x1", "x2")


def write_store(path: Path, n: int, seed: int, deck_sha256: str = "synthetic-deck",
                features: tuple[str, ...] = FEATURES) -> Path:
    """Write ``n`` synthetic runs to ``path`` (.nc) and return it."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 3))
    cs = np.c_[1.0 + 0.08 * X[:, 0] + 0.04 * X[:, 1], 1.06 + 0.02 * X[:, 2]]
    lab = np.array(CLASSES)[np.argmin(cs, axis=1)]
    ds = xr.Dataset(
        {
            "features": (("run", "feature"), X),
            "flutter_speed": ("run", cs.min(axis=1)),
            "mechanism_class": ("run", lab.astype(str)),
            "status": ("run", np.full(n, "ok")),
            "class_flutter_speed": (("run", "mech_class"), cs),
        },
        coords={"run": np.arange(n), "feature": list(features), "mech_class": list(CLASSES)},
        attrs={"deck_sha256": deck_sha256},
    )
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def trained_artifact(store: Path, root: Path) -> Path:
    """A min-of-experts artifact trained by ``train_surrogate`` on ``store``, in
    ``root/surrogates/tail`` (the artifact and trust tests share it, read-only)."""
    from flutterrisk.surrogates.artifact import train_surrogate

    out = root / "surrogates" / "tail"
    train_surrogate(store, out, model="min-of-experts", holdout=0.3, seed=0)
    return out


def copy_artifact(src: Path, dst: Path) -> Path:
    """A writable copy of the artifact folder ``src`` (model and card) at ``dst``."""
    from flutterrisk.surrogates.artifact import CARD_FILE, MODEL_FILE

    dst.mkdir(parents=True)
    for f in (MODEL_FILE, CARD_FILE):
        (dst / f).write_bytes((src / f).read_bytes())
    return dst
