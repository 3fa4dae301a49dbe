"""Damage surrogate: ``V_damaged / V_undamaged`` of one damage, from paired virtual tests.

Paired runs (issue 23): a damaged run store and an undamaged one made with the same
seed hold the same structural variants (run ``i`` draws its random fields first, then
its damages, from ``run_rng(seed, i)``), so ``V_damaged[i] / V_undamaged[i]`` is the
damage's effect on that variant, free of the structural scatter.

Inputs of the surrogate (:data:`FEATURES`)
------------------------------------------
A damage enters the finite-element model only through the damaged element's stiffness
factor and the repair mass at it (:mod:`flutterrisk.uncertainty.variants`), so five
numbers describe it completely for a given structure:

- ``zone``: the damage zone's 1-based index (the artifact card's ``zones`` order);
- ``span``: spanwise position in the zone, ``(z - z_min) / (z_max - z_min)`` of the
  element centroid over the zone's centroids (0 root, 1 tip);
- ``chord``: chordwise position in the zone, ``(x - x_lo(z)) / (x_hi(z) - x_lo(z))``
  with ``x_lo``, ``x_hi`` the zone's least and largest centroid ``x`` at that height
  (straight lines fitted to the per-station extremes: the zones are swept);
- ``loss``: the element's stiffness loss ``1 - stiffness_factor`` = ``W_D/W (1 - k)``,
  times ``(1 - r)`` once repaired: size over element width, type (``k``) and repair
  state (``r``) in one number;
- ``mass``: the repair mass [kg] (0 unrepaired).

The structural variant's own features are not inputs: the ratio's scatter at given
damage inputs (the same damage on other variants) is the GP's white-noise term,
reported as ``noise_sd`` on the card; the life model applies the mean ratio.

Estimator: :class:`DamageRatioGP`, a Gaussian process (scikit-learn) of
``100 (ratio - 1)`` (per cent) on the one-hot zone and the four scaled numbers, with an
anisotropic RBF kernel plus white noise. Own class rather than
:class:`~flutterrisk.surrogates.gp.FlutterGPRegressor` because the target is a ratio
near 1 (no censoring, no flutter-speed units) and the zone is categorical.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.exceptions import ConvergenceWarning
from sklearn.utils.validation import check_is_fitted, validate_data

from flutterrisk.errors import InputError

#: surrogate input columns, in order
FEATURES: tuple[str, ...] = ("zone", "span", "chord", "loss", "mass")


class DamageRatioGP(RegressorMixin, BaseEstimator):
    """GP of ``V_damaged / V_undamaged`` on damage features (:data:`FEATURES`).

    Parameters
    ----------
    n_zones : int
        Number of damage zones (column 0 holds 1..n_zones).
    n_restarts : int
        Optimizer restarts of the kernel hyperparameters.
    random_state : int or None
        Seed of the restarts.
    """

    def __init__(self, n_zones: int = 5, n_restarts: int = 1,
                 random_state: int | None = 0) -> None:
        self.n_zones = n_zones
        self.n_restarts = n_restarts
        self.random_state = random_state

    def _design(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        z = np.rint(X[:, 0]).astype(int)
        if np.any((z < 1) | (z > int(self.n_zones))):
            bad = z[(z < 1) | (z > int(self.n_zones))][0]
            raise InputError(f"zone index {bad} outside 1..{self.n_zones}")
        onehot = (z[:, None] == np.arange(1, int(self.n_zones) + 1)[None, :]).astype(float)
        return np.column_stack([onehot, X[:, 1:]])

    def fit(self, X: ArrayLike, y: ArrayLike) -> DamageRatioGP:
        """Fit on features ``X`` (n, 5) and ratios ``y`` (n,)."""
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
        from sklearn.pipeline import Pipeline
        from sklearn.preprocessing import StandardScaler

        if int(self.n_zones) != self.n_zones or self.n_zones < 1:
            raise InputError(f"n_zones must be an integer >= 1, got {self.n_zones!r}")
        Xa, ya = validate_data(self, X, y, y_numeric=True)
        if Xa.shape[1] != len(FEATURES):
            raise InputError(f"X needs the {len(FEATURES)} columns {FEATURES}, got "
                             f"{Xa.shape[1]}")
        if np.any(ya <= 0):
            raise InputError("flutter-speed ratios must be > 0")
        D = self._design(Xa)
        kern = (ConstantKernel(1.0, (1e-4, 1e4))
                * RBF(np.ones(D.shape[1]), (1e-2, 1e3))
                + WhiteKernel(0.1, (1e-6, 1e2)))
        self.gp_ = Pipeline([("scale", StandardScaler()),
                             ("gp", GaussianProcessRegressor(
                                 kern, normalize_y=True, n_restarts_optimizer=int(
                                     self.n_restarts), random_state=self.random_state))])
        with warnings.catch_warnings():
            # a length scale at its upper bound means "this input does not matter"
            # (e.g. the mass column of unrepaired runs): expected, not a failure
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.gp_.fit(D, 100.0 * (ya - 1.0))
        k = self.gp_.named_steps["gp"].kernel_
        self.noise_sd_ = float(np.sqrt(k.k2.noise_level)) * float(
            self.gp_.named_steps["gp"]._y_train_std) / 100.0
        return self

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean ratio (and the SD of that mean, without the white noise)."""
        check_is_fitted(self, "gp_")
        Xa = validate_data(self, X, reset=False)
        D = self._design(Xa)
        if not return_std:
            return np.asarray(1.0 + self.gp_.predict(D) / 100.0)
        mu, sd = self.gp_.predict(D, return_std=True)
        # predictive SD includes the white noise: remove it to get the SD of the mean
        var = np.maximum(np.asarray(sd) ** 2 - (100.0 * self.noise_sd_) ** 2, 0.0)
        return np.asarray(1.0 + mu / 100.0), np.sqrt(var) / 100.0


# ----------------------------------------------------------------------------- data
@dataclass(frozen=True)
class ZoneFrame:
    """Spanwise/chordwise coordinates of one damage zone (the card's ``zones`` entry).

    ``z0``, ``z1``: least and largest centroid height; chordwise edges
    ``x_lo(s) = lo[0] + lo[1] s``, ``x_hi(s) = hi[0] + hi[1] s``; element width
    ``W(s) = width[0] + width[1] s`` [deck length] (least-squares lines); ``area``
    [deck length^2].
    """

    name: str
    z0: float
    z1: float
    lo: tuple[float, float]
    hi: tuple[float, float]
    width: tuple[float, float]
    area: float

    @classmethod
    def from_zone(cls, zone: Any) -> ZoneFrame:
        """From a :class:`~flutterrisk.uncertainty.damage.DamageZone`."""
        c = np.asarray(zone.centroids, dtype=float)
        z0, z1 = float(c[:, 2].min()), float(c[:, 2].max())
        s = (c[:, 2] - z0) / (z1 - z0) if z1 > z0 else np.zeros(len(c))
        st = np.round(s, 6)
        us = np.unique(st)
        lo = np.array([c[st == u, 0].min() for u in us])
        hi = np.array([c[st == u, 0].max() for u in us])

        def line(t: NDArray[np.float64], v: NDArray[np.float64]) -> tuple[float, float]:
            if t.size < 2:
                return float(v.mean()), 0.0
            b, a = np.polyfit(t, v, 1)
            return float(a), float(b)

        return cls(zone.name, z0, z1, line(us, lo), line(us, hi),
                   line(s, np.asarray(zone.widths, dtype=float)), float(zone.area))

    def span(self, z: ArrayLike) -> NDArray[np.float64]:
        """Spanwise coordinate of heights ``z`` (clipped to [0, 1])."""
        d = self.z1 - self.z0
        zz = np.asarray(z, dtype=float)
        return np.clip((zz - self.z0) / d, 0.0, 1.0) if d > 0 else np.zeros_like(zz)

    def chord(self, x: ArrayLike, s: ArrayLike) -> NDArray[np.float64]:
        """Chordwise coordinate of ``x`` at spanwise ``s`` (clipped to [0, 1])."""
        ss = np.asarray(s, dtype=float)
        lo = self.lo[0] + self.lo[1] * ss
        hi = self.hi[0] + self.hi[1] * ss
        d = hi - lo
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(d > 1e-9, (np.asarray(x, dtype=float) - lo) / d, 0.5)
        return np.clip(t, 0.0, 1.0)

    def element_width(self, s: ArrayLike) -> NDArray[np.float64]:
        """Fitted element width at spanwise ``s`` [deck length] (> 0)."""
        return np.maximum(self.width[0] + self.width[1] * np.asarray(s, dtype=float), 1e-9)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {"name": self.name, "z0": self.z0, "z1": self.z1, "lo": list(self.lo),
                "hi": list(self.hi), "width": list(self.width), "area": self.area}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ZoneFrame:
        """From :meth:`to_dict`."""
        try:
            return cls(str(d["name"]), float(d["z0"]), float(d["z1"]),
                       (float(d["lo"][0]), float(d["lo"][1])),
                       (float(d["hi"][0]), float(d["hi"][1])),
                       (float(d["width"][0]), float(d["width"][1])), float(d["area"]))
        except (KeyError, TypeError, IndexError, ValueError) as exc:
            raise InputError(f"damage surrogate card: a zone entry is malformed ({exc})"
                             ) from None


def slot_features(ds: xr.Dataset, frames: Sequence[ZoneFrame], slot: int,
                  mass_unit_kg: float = 1.0) -> NDArray[np.float64]:
    """The :data:`FEATURES` of damage slot ``slot`` (1-based) of every run of a store."""
    f = ds["features"]
    names = [str(n) for n in ds["feature"].values]

    def col(s: str) -> NDArray[np.float64]:
        key = f"damage{slot}.{s}"
        if key not in names:
            raise InputError(f"run store has no feature {key!r}: not a zoned damage store "
                             "(flutterrisk sample --damage zone=...)")
        return np.asarray(f.sel(feature=key).values, dtype=float)

    zone = col("zone")
    out = np.zeros((zone.size, len(FEATURES)))
    out[:, 0] = zone
    for k, fr in enumerate(frames, start=1):
        sel = zone == k
        if sel.any():
            s = fr.span(col("z")[sel])
            out[sel, 1] = s
            out[sel, 2] = fr.chord(col("x")[sel], s)
    out[:, 3] = 1.0 - col("stiffness_factor")
    out[:, 4] = col("added_mass") * mass_unit_kg
    return out


def paired_ratios(damaged: xr.Dataset, undamaged: xr.Dataset
                  ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Run indices present in both stores with a finite flutter speed, and the ratios.

    Raises
    ------
    InputError
        The stores are not a pair (other seed or deck).
    """
    for key in ("seed", "deck_sha256", "field_settings"):
        a, b = damaged.attrs.get(key), undamaged.attrs.get(key)
        if a != b:
            raise InputError(f"the run stores are not paired: {key} {a!r} against {b!r}")
    if str(undamaged.attrs.get("damage", "none")) != "none":
        raise InputError("the undamaged store of a pair must have damage 'none'")
    common = np.intersect1d(damaged["run"].values, undamaged["run"].values)
    vd = damaged["flutter_speed"].sel(run=common).values
    vu = undamaged["flutter_speed"].sel(run=common).values
    ok = np.isfinite(vd) & np.isfinite(vu) & (vu > 0)
    return common[ok].astype(np.int64), np.asarray(vd[ok] / vu[ok], dtype=float)


def q2_score(y: ArrayLike, pred: ArrayLike) -> float:
    """``Q^2 = 1 - sum (y - pred)^2 / sum (y - mean y)^2`` on held-out data."""
    yy = np.asarray(y, dtype=float)
    pp = np.asarray(pred, dtype=float)
    d = float(np.sum((yy - yy.mean()) ** 2))
    return float(1.0 - np.sum((yy - pp) ** 2) / d) if d > 0 else float("nan")


def combine_ratios(r: Sequence[float] | NDArray[np.float64], rule: str) -> float:
    """Several single-damage ratios combined as :mod:`flutterrisk.life.residual` does."""
    a = np.asarray(r, dtype=float)
    if rule == "loss_sum":
        return float(np.sqrt(max(1.0 - float(np.sum(1.0 - a * a)), 0.01)))
    if rule == "product":
        return float(np.prod(a))
    if rule == "min":
        return float(np.min(a))
    raise InputError(f"combination rule must be loss_sum, product or min, got {rule!r}")
