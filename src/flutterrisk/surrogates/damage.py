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

import dataclasses
import math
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

__all__ = [
    "DERIVED",
    "FEATURES",
    "PREDICT_CHUNK",
    "DamageRatioGP",
    "ElementSensitivities",
    "ZoneFrame",
    "combine_ratios",
    "element_sensitivities",
    "paired_ratios",
    "q2_score",
    "slot_features",
]

#: surrogate input columns, in order
FEATURES: tuple[str, ...] = ("zone", "span", "chord", "loss", "mass")


#: inputs the GP may take besides :data:`FEATURES`, derived from them and the element
#: sensitivities (:class:`ElementSensitivities`) the model is fitted with:
#: ``first_order`` one column per mechanism class, ``100 (loss d ln V_c/d loss + mass
#: d ln V_c/d m)`` [%]; ``strain_energy`` one column per class, ``loss`` times the
#: element's share of the class crossing's modal strain energy
DERIVED: tuple[str, ...] = ("first_order", "strain_energy")
#: rows per chunk of :meth:`DamageRatioGP.predict`
PREDICT_CHUNK = 4096


class DamageRatioGP(RegressorMixin, BaseEstimator):
    """GP of ``V_damaged / V_undamaged`` on damage features (:data:`FEATURES`).

    The model always takes the five :data:`FEATURES` as ``X``; ``inputs`` says which of
    them and of the :data:`DERIVED` physical predictors the kernel sees (the zone
    one-hot encoded). The derived ones need the element sensitivities at fit time
    (``fit(X, y, sensitivities=...)``); they are kept in the fitted model, so that
    :meth:`predict` derives them from ``X`` alone (nearest element of the zone,
    :meth:`ElementSensitivities.lookup`).

    Parameters
    ----------
    n_zones : int
        Number of damage zones (column 0 holds 1..n_zones).
    n_restarts : int
        Optimizer restarts of the kernel hyperparameters.
    random_state : int or None
        Seed of the restarts.
    inputs : tuple of str
        Kernel inputs, from :data:`FEATURES` and :data:`DERIVED` (default: the five
        features).
    mean : {"zero", "first_order"}
        Prior mean of the GP: ``"zero"`` (a constant: the training mean), or
        ``"first_order"``, the first-order ratio of the nominal design
        (:meth:`ElementSensitivities.predicted_ratio`): the GP then models what the
        first-order physics leaves (the nonlinearity of large losses, the other
        variants, the mode-shape change), and far from the data it returns the
        physics rather than the training mean. Needs the sensitivities.
    """

    def __init__(self, n_zones: int = 5, n_restarts: int = 1,
                 random_state: int | None = 0, inputs: tuple[str, ...] = FEATURES,
                 mean: str = "zero") -> None:
        self.n_zones = n_zones
        self.n_restarts = n_restarts
        self.random_state = random_state
        self.inputs = inputs
        self.mean = mean

    def _offset(self, X: NDArray[np.float64], w: NDArray[np.float64] | None
                ) -> NDArray[np.float64]:
        """The prior mean [%] at ``X`` (``w``: the elements' weights at ``X``,
        :meth:`_weights`)."""
        if self.mean == "zero":
            return np.zeros(X.shape[0])
        assert w is not None
        es = self._sensitivities()
        return np.asarray(100.0 * (es.predicted_ratio(w, X[:, 3], X[:, 4]) - 1.0))

    def _weights(self, X: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The elements' weights at ``X`` when the design or the mean needs them (None
        otherwise), made once for both: the lookup is most of a life table's time."""
        if self.mean == "zero" and not any(i in DERIVED for i in self._check_inputs()):
            return None
        self._zones(X)
        return self._sensitivities().lookup(X[:, 0], X[:, 1], X[:, 2])

    def _check_inputs(self) -> tuple[str, ...]:
        ins = tuple(str(i) for i in self.inputs)
        bad = [i for i in ins if i not in FEATURES + DERIVED]
        if bad or not ins or len(set(ins)) != len(ins):
            raise InputError(f"inputs must be distinct names from {FEATURES + DERIVED}, got "
                             f"{list(self.inputs)!r}")
        return ins

    def _sensitivities(self) -> ElementSensitivities:
        n = self.sens_loss_.shape[0]
        return ElementSensitivities(
            np.arange(n, dtype=np.int64), np.rint(self.sens_zone_).astype(np.int64),
            self.sens_span_, self.sens_chord_, tuple(self.sens_classes_), self.sens_eas_,
            self.sens_loss_, self.sens_mass_, self.sens_energy_,
            np.ones(len(self.sens_classes_)))

    def _zones(self, X: NDArray[np.float64]) -> NDArray[np.int64]:
        """The zone indices of ``X`` (1..n_zones, else an InputError naming the bad one)."""
        z = np.rint(X[:, 0]).astype(int)
        if np.any((z < 1) | (z > int(self.n_zones))):
            bad = z[(z < 1) | (z > int(self.n_zones))][0]
            raise InputError(f"zone index {bad} outside 1..{self.n_zones}")
        return z

    def _design(self, X: NDArray[np.float64], w: NDArray[np.float64] | None
                ) -> NDArray[np.float64]:
        z = self._zones(X)
        cols = []
        ins = self._check_inputs()
        for name in ins:
            if name == "zone":
                cols.append((z[:, None] == np.arange(1, int(self.n_zones) + 1)[None, :]
                             ).astype(float))
            elif name in FEATURES:
                cols.append(X[:, [FEATURES.index(name)]])
            else:
                es = self._sensitivities()
                assert w is not None  # _weights makes it whenever a derived input is asked
                if name == "first_order":
                    cols.append(100.0 * es.first_order(w, X[:, 3], X[:, 4]))
                else:
                    cols.append(X[:, [3]] * (w @ es.strain_energy))
        return np.column_stack(cols)

    def fit(self, X: ArrayLike, y: ArrayLike,
            sensitivities: ElementSensitivities | Mapping[str, Any] | None = None
            ) -> DamageRatioGP:
        """Fit on features ``X`` (n, 5) and ratios ``y`` (n,).

        ``sensitivities`` (an :class:`ElementSensitivities` or its ``to_dict()``) is
        needed when ``inputs`` holds a :data:`DERIVED` name; its zone indices must be
        those of ``X``'s column 0.
        """
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
        from sklearn.pipeline import Pipeline
        from sklearn.preprocessing import StandardScaler

        if int(self.n_zones) != self.n_zones or self.n_zones < 1:
            raise InputError(f"n_zones must be an integer >= 1, got {self.n_zones!r}")
        ins = self._check_inputs()
        Xa, ya = validate_data(self, X, y, y_numeric=True)
        if Xa.shape[1] != len(FEATURES):
            raise InputError(f"X needs the {len(FEATURES)} columns {FEATURES}, got "
                             f"{Xa.shape[1]}")
        if np.any(ya <= 0):
            raise InputError("flutter-speed ratios must be > 0")
        if self.mean not in ("zero", "first_order"):
            raise InputError(f"mean must be 'zero' or 'first_order', got {self.mean!r}")
        if any(i in DERIVED for i in ins) or self.mean == "first_order":
            if sensitivities is None:
                raise InputError(f"inputs {list(ins)} with mean {self.mean!r} need the "
                                 "element sensitivities (fit(X, y, sensitivities=...))")
            es = (sensitivities if isinstance(sensitivities, ElementSensitivities)
                  else ElementSensitivities.from_dict(sensitivities))
            # float arrays only: what the artifact's allow-list admits
            self.sens_zone_ = es.zone.astype(float)
            self.sens_span_ = np.asarray(es.span, dtype=float)
            self.sens_chord_ = np.asarray(es.chord, dtype=float)
            self.sens_loss_ = np.asarray(es.loss, dtype=float)
            self.sens_mass_ = np.asarray(es.mass, dtype=float)
            self.sens_energy_ = np.asarray(es.strain_energy, dtype=float)
            self.sens_eas_ = np.asarray(es.eas, dtype=float)
            self.sens_classes_ = [str(c) for c in es.classes]
        w = self._weights(Xa)
        D = self._design(Xa, w)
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
            self.gp_.fit(D, 100.0 * (ya - 1.0) - self._offset(Xa, w))
        k = self.gp_.named_steps["gp"].kernel_
        self.noise_sd_ = float(np.sqrt(k.k2.noise_level)) * float(
            self.gp_.named_steps["gp"]._y_train_std) / 100.0
        return self

    def predict(self, X: ArrayLike, return_std: bool = False
                ) -> NDArray[np.float64] | tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean ratio (and the SD of that mean, without the white noise).

        In chunks of :data:`PREDICT_CHUNK` rows: a life table asks for ~10^5 rows,
        whose cross-covariance with the training set would not fit in memory at once.
        """
        check_is_fitted(self, "gp_")
        Xa = validate_data(self, X, reset=False)
        mu_l, sd_l = [], []
        for i in range(0, max(Xa.shape[0], 1), PREDICT_CHUNK):
            Xc = Xa[i:i + PREDICT_CHUNK]
            w = self._weights(Xc)
            D = self._design(Xc, w)
            off = self._offset(Xc, w)
            if return_std:
                m_, s_ = self.gp_.predict(D, return_std=True)
                mu_l.append(np.asarray(m_) + off)
                sd_l.append(np.asarray(s_))
            else:
                mu_l.append(np.asarray(self.gp_.predict(D)) + off)
        mu = np.concatenate(mu_l) if mu_l else np.zeros(0)
        if not return_std:
            return np.asarray(1.0 + mu / 100.0)
        sd = np.concatenate(sd_l) if sd_l else np.zeros(0)
        # predictive SD includes the white noise: remove it to get the SD of the mean
        var = np.maximum(np.asarray(sd) ** 2 - (100.0 * self.noise_sd_) ** 2, 0.0)
        return np.asarray(1.0 + mu / 100.0), np.sqrt(var) / 100.0

    def predictive_mean_std(self, X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(mean ratio, SD of that mean)`` per row: :meth:`predict` with ``return_std``
        (the :class:`~flutterrisk.reliability.distributions.PredictiveModel` protocol)."""
        out = self.predict(X, return_std=True)
        return out[0], out[1]


# ----------------------------------------------------------------------------- data
@dataclass(frozen=True)
class ZoneFrame:
    """Spanwise/chordwise coordinates of one damage zone (the card's ``zones`` entry).

    The lines are least-squares fits over the zone's element centroids
    (:meth:`from_zone`); ``s`` is the spanwise coordinate (:meth:`span`).

    Attributes
    ----------
    name : str
        The zone's name.
    z0, z1 : float
        Least and largest centroid height [deck length].
    lo, hi : (float, float)
        Chordwise edges ``x_lo(s) = lo[0] + lo[1] s``, ``x_hi(s) = hi[0] + hi[1] s``
        [deck length].
    width : (float, float)
        Element width ``W(s) = width[0] + width[1] s`` [deck length].
    area : float
        The zone's skin area [deck length^2].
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
    """The :data:`FEATURES` of damage slot ``slot`` (1-based) of every run of a store.

    Parameters
    ----------
    ds : xarray.Dataset
        A zoned damage run store (features ``damage<slot>.zone``, ``.x``, ``.z``,
        ``.stiffness_factor``, ``.added_mass``).
    frames : sequence of ZoneFrame
        The zones' frames, in the store's 1-based zone order.
    slot : int
        The damage slot (1-based).
    mass_unit_kg : float, optional
        Kilograms per deck mass unit (the store's added mass is in deck mass units).

    Returns
    -------
    ndarray, shape (n_runs, 5)
        Columns ``zone``, ``span``, ``chord``, ``loss``, ``mass`` [kg]; span and chord 0
        for runs whose slot has no zone (zone 0).

    Raises
    ------
    InputError
        The store lacks one of the slot's features (not a zoned damage store).
    """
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

    Parameters
    ----------
    damaged, undamaged : xarray.Dataset
        The paired run stores (same seed, deck and field settings; the second with
        damage ``'none'``).

    Returns
    -------
    runs : ndarray of int
        The run indices in both stores with finite flutter speeds (the undamaged > 0).
    ratios : ndarray of float
        ``V_damaged / V_undamaged`` of those runs.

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
    """``Q^2 = 1 - sum (y - pred)^2 / sum (y - mean y)^2`` on held-out data.

    Parameters
    ----------
    y : array_like
        The held-out values.
    pred : array_like
        The predictions of them.

    Returns
    -------
    float
        ``Q^2`` (dimensionless); NaN when ``y`` is constant.
    """
    yy = np.asarray(y, dtype=float)
    pp = np.asarray(pred, dtype=float)
    d = float(np.sum((yy - yy.mean()) ** 2))
    return float(1.0 - np.sum((yy - pp) ** 2) / d) if d > 0 else float("nan")


def combine_ratios(r: Sequence[float] | NDArray[np.float64], rule: str) -> float:
    """Several single-damage ratios combined as :mod:`flutterrisk.life.residual` does.

    Parameters
    ----------
    r : sequence of float
        Single-damage flutter-speed ratios ``V_damaged / V_undamaged``.
    rule : {"loss_sum", "product", "min"}
        ``loss_sum``: ``sqrt(max(1 - sum(1 - r^2), 0.01))``; ``product``; ``min``.

    Returns
    -------
    float
        The combined ratio.
    """
    a = np.asarray(r, dtype=float)
    if rule == "loss_sum":
        return float(np.sqrt(max(1.0 - float(np.sum(1.0 - a * a)), 0.01)))
    if rule == "product":
        return float(np.prod(a))
    if rule == "min":
        return float(np.min(a))
    raise InputError(f"combination rule must be loss_sum, product or min, got {rule!r}")


# ------------------------------------------------------------ physical predictor
@dataclass(frozen=True)
class ElementSensitivities:
    """First-order flutter-speed sensitivities of every damageable element.

    Computed at one structure (the nominal design, :func:`element_sensitivities`) for
    every mechanism class that crosses in the analysed range.

    Attributes
    ----------
    elements : ndarray of int (n,)
        Element ids, zone by zone in the frames' order.
    zone : ndarray of int (n,)
        1-based zone index of each element.
    span, chord : ndarray (n,)
        The element centroid's zone coordinates (:class:`ZoneFrame`).
    classes : tuple of str
        Mechanism classes (columns below).
    eas : ndarray (n_classes,)
        Matched flutter EAS of each class at the structure [m/s].
    loss : ndarray (n, n_classes)
        ``d ln V_c / d loss``: relative change of class ``c``'s matched EAS per unit
        stiffness loss (``loss = 1 - stiffness factor``) of the element; negative when
        softening lowers the speed.
    mass : ndarray (n, n_classes)
        ``d ln V_c / d m`` per kg of repair mass spread over the element [1/kg].
    strain_energy : ndarray (n, n_classes)
        The element's share of the modal strain energy of the class's crossing,
        ``sum_j p_j phi_j^T K_e phi_j / omega_j^2`` with the crossing's mode
        participations ``p_j`` (summing to 1) and mass-normalised modes.
    eas_factor : ndarray (n_classes,)
        ``d ln EAS_matched / d ln V_tas`` at fixed density (implicit-function theorem
        along the Mach line), the factor between the fixed-density derivative and the
        matched one.
    """

    elements: NDArray[np.int64]
    zone: NDArray[np.int64]
    span: NDArray[np.float64]
    chord: NDArray[np.float64]
    classes: tuple[str, ...]
    eas: NDArray[np.float64]
    loss: NDArray[np.float64]
    mass: NDArray[np.float64]
    strain_energy: NDArray[np.float64]
    eas_factor: NDArray[np.float64]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (the damage surrogate's card holds it)."""
        return {"elements": self.elements.tolist(), "zone": self.zone.tolist(),
                "span": np.round(self.span, 9).tolist(),
                "chord": np.round(self.chord, 9).tolist(), "classes": list(self.classes),
                "eas": self.eas.tolist(), "loss": self.loss.tolist(),
                "mass": self.mass.tolist(), "strain_energy": self.strain_energy.tolist(),
                "eas_factor": self.eas_factor.tolist()}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> ElementSensitivities:
        """From :meth:`to_dict`."""
        try:
            out = cls(np.asarray(d["elements"], dtype=np.int64),
                      np.asarray(d["zone"], dtype=np.int64),
                      np.asarray(d["span"], dtype=float), np.asarray(d["chord"], dtype=float),
                      tuple(str(c) for c in d["classes"]), np.asarray(d["eas"], dtype=float),
                      np.asarray(d["loss"], dtype=float), np.asarray(d["mass"], dtype=float),
                      np.asarray(d["strain_energy"], dtype=float),
                      np.asarray(d["eas_factor"], dtype=float))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"element sensitivities are malformed ({exc})") from None
        n, c = out.elements.size, len(out.classes)
        for name in ("zone", "span", "chord"):
            if getattr(out, name).shape != (n,):
                raise InputError(f"element sensitivities: {name} needs {n} values")
        for name in ("loss", "mass", "strain_energy"):
            if getattr(out, name).shape != (n, c):
                raise InputError(f"element sensitivities: {name} needs shape ({n}, {c})")
        return out

    def lookup(self, zone: ArrayLike, span: ArrayLike, chord: ArrayLike
               ) -> NDArray[np.float64]:
        """Interpolation weights ``(n, n_elements)`` of the elements at each
        ``(zone, span, chord)``, in its zone.

        At an element's centroid (where the campaign puts a damage) the weight is that
        element's. Between centroids the element values are interpolated linearly: over
        the Delaunay triangles of the zone's centroids in ``(span, chord)``
        (scipy.spatial), along the span for a zone of one element column (the rudder
        spar web); outside their hull, the nearest centroid's. Linear rather than
        nearest, because the life model's damage location is continuous and its table
        interpolates linearly between nodes: a surrogate with steps at element edges
        would make the table's error as large as a step (measured 0.045 in the
        ratio with nearest-element steps on tail-gen 2). Elements at the same
        ``(span, chord)`` (the left and right skin of a box: a zone's frame does not tell
        them apart) share the weight equally.
        """
        from scipy.spatial import Delaunay, QhullError

        z = np.rint(np.asarray(zone, dtype=float)).astype(np.int64).reshape(-1)
        s = np.asarray(span, dtype=float).reshape(-1)
        c = np.asarray(chord, dtype=float).reshape(-1)
        out = np.zeros((z.size, self.elements.size))
        for k in np.unique(z):
            rows = np.flatnonzero(self.zone == k)
            if rows.size == 0:
                raise InputError(f"zone index {k} has no element sensitivities")
            sel = np.flatnonzero(z == k)
            pts = np.round(np.column_stack([self.span[rows], self.chord[rows]]), 9)
            up, inv = np.unique(pts, axis=0, return_inverse=True)
            inv = np.asarray(inv).ravel()
            share = np.zeros((up.shape[0], rows.size))
            share[inv, np.arange(rows.size)] = 1.0
            share /= share.sum(axis=1, keepdims=True)
            q = np.column_stack([s[sel], c[sel]])
            d = ((q[:, None, :] - up[None, :, :]) ** 2).sum(axis=2)
            w = (d <= d.min(axis=1, keepdims=True) + 1e-12).astype(float)
            w /= w.sum(axis=1, keepdims=True)
            if np.unique(up[:, 1]).size == 1 and up.shape[0] > 1:  # one column: along span
                o = np.argsort(up[:, 0])
                xs = up[o, 0]
                inside = (q[:, 0] >= xs[0]) & (q[:, 0] <= xs[-1])
                j = np.clip(np.searchsorted(xs, q[inside, 0]) - 1, 0, xs.size - 2)
                t = (q[inside, 0] - xs[j]) / (xs[j + 1] - xs[j])
                wi = np.zeros((int(inside.sum()), up.shape[0]))
                r_ = np.arange(wi.shape[0])
                wi[r_, o[j]] = 1.0 - t
                wi[r_, o[j + 1]] += t
                w[inside] = wi
            elif up.shape[0] >= 3:
                try:
                    tri = Delaunay(up)
                except QhullError:  # degenerate (collinear) centroids: nearest only
                    tri = None
                if tri is not None:
                    simp = tri.find_simplex(q)
                    inside = simp >= 0
                    tr = tri.transform[simp[inside]]
                    b2 = np.einsum("nij,nj->ni", tr[:, :2], q[inside] - tr[:, 2])
                    bary = np.column_stack([b2, 1.0 - b2.sum(axis=1)])
                    wi = np.zeros((int(inside.sum()), up.shape[0]))
                    np.put_along_axis(wi, tri.simplices[simp[inside]], bary, axis=1)
                    w[inside] = wi
            out[np.ix_(sel, rows)] = w @ share
        return out

    def first_order(self, weights: NDArray[np.float64], loss: ArrayLike, mass: ArrayLike
                    ) -> NDArray[np.float64]:
        """First-order relative change of each class's speed, ``(n, n_classes)``:
        ``loss * d ln V/d loss + mass * d ln V/d m`` of the elements ``weights``
        (:meth:`lookup`)."""
        lo = np.asarray(loss, dtype=float).reshape(-1, 1)
        ma = np.asarray(mass, dtype=float).reshape(-1, 1)
        return np.asarray(lo * (weights @ self.loss) + ma * (weights @ self.mass))

    def predicted_ratio(self, weights: NDArray[np.float64], loss: ArrayLike,
                        mass: ArrayLike) -> NDArray[np.float64]:
        """First-order ``V_damaged / V_undamaged`` of the structure the sensitivities are
        of: the lowest class speed after the change over the lowest before."""
        d = self.first_order(weights, loss, mass)
        v = self.eas[None, :] * (1.0 + d)
        return np.asarray(v.min(axis=1) / self.eas.min())


def element_sensitivities(evaluator: Any, zones: Mapping[str, Any],
                          frames: Sequence[ZoneFrame], *, loss_step: float = 0.5,
                          mass_step: float = 1.0, density_step: float = 1e-4
                          ) -> ElementSensitivities:
    """Per-element ``d ln V_c / d loss`` and ``d ln V_c / d m`` at the nominal design.

    Method, per damageable element ``e`` (the damage zones' elements):

    1. the nominal structure (random-field features 0, residual 0), its modes
       ``Phi`` and every mechanism class's matched crossing (as the chain solves it);
    2. ``dK_e = Phi^T (K(e damaged) - K) Phi / loss_step`` and
       ``dM_e = Phi^T (M(e repaired) - M) Phi / mass_step``: the g-set matrices of the
       structure with element ``e``'s moduli times ``1 - loss_step`` and
       ``mass_step`` kg of repair mass on it, as the campaign's damage applies them
       (:func:`flutterrisk.uncertainty.variants.build_variant`). The element matrices
       are linear in the moduli and in the non-structural mass, so the difference is
       exact, not a finite-difference approximation; one assembly per element, no
       eigen solve;
    3. :func:`flutterrisk.flutter.sensitivity.flutter_speed_sensitivity`
       (``method="pk"``) of each class's crossing at its fixed density, with the mode
       shapes held fixed, times the class's ``eas_factor`` to go from the fixed-density
       true airspeed to the matched EAS: ``g(sigma, theta) = M a(sigma)`` on the Mach
       line gives ``d ln EAS / d theta = -(EAS'(sigma) V / EAS) / (g_sigma -
       M a'(sigma)) d ln g / d theta``, ``g_sigma`` by a central difference of the
       neutral point in density (relative step ``density_step``).

    What the fixed mode shapes leave out is the modal-truncation part of the
    derivative (the change of the shapes outside the retained modes); it is measured
    against re-solves in ``tests/surrogates/test_surrogate_damage.py``.

    Parameters
    ----------
    evaluator : TailEvaluator
        Direct chain of a matched-point deck.
    zones : mapping of str to DamageZone
        The damage zones (:func:`flutterrisk.uncertainty.damage.read_damage_zones`).
    frames : sequence of ZoneFrame
        Their frames, in the same order (span and chord of each element).
    loss_step, mass_step, density_step : float
        Stiffness loss in (0, 1), repair mass [deck mass] > 0 and relative density
        step in (0, 0.01) of step 2 and 3.

    Returns
    -------
    ElementSensitivities
        The sensitivities of every element of the zones.

    Raises
    ------
    InputError
        Not a matched-point deck, bad steps, zones and frames that disagree, or no
        class crossing at the nominal.
    """
    from flutterrisk.flutter.results import FlutterPoint
    from flutterrisk.flutter.sensitivity import flutter_speed_sensitivity, neutral_point
    from flutterrisk.uncertainty.damage import Damage
    from flutterrisk.uncertainty.variants import build_variant
    from flutterrisk.virtual_tests.matched import (
        RHO0,
        eas_at_sigma,
        isa_speed_of_sound,
        matched_search,
    )

    ms = evaluator.matched_settings()
    if ms is None:
        raise InputError("element_sensitivities needs a matched-point deck (as tail2.bdf)")
    if not (0.0 < loss_step < 1.0):
        raise InputError(f"loss_step must be in (0, 1), got {loss_step!r}")
    if not (math.isfinite(mass_step) and mass_step > 0):
        raise InputError(f"mass_step must be > 0, got {mass_step!r}")
    if not (0.0 < density_step < 0.01):
        raise InputError(f"density_step must be in (0, 0.01), got {density_step!r}")
    names = [f.name for f in frames]
    if list(zones) != names:
        raise InputError(f"zones {list(zones)} and frames {names} differ")
    ch = evaluator.chain()
    fm = evaluator.field_model
    fs = fm.field_from_features(np.zeros(int(fm.n_features)))
    with evaluator.blas_limited(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fe, modes = evaluator.variant_modes(build_variant(ch.deck, fs, fm))
        mp = evaluator.matched_problem(ch, modes)
        prob, dm = mp["problem"], mp["modes"]
        res = matched_search(prob, ms["mach"], mp["classify"], mp["classes"],
                             ms["v_min_eas"], ms["v_max_eas"], sigma_start=ms["sigma_start"])
        found = [(c, x) for c, x in res.by_class.items() if x is not None]
        if not found:
            raise InputError("no mechanism class crosses at the nominal structure")
        phi = np.asarray(dm.shapes, dtype=float)
        k0, m0 = fe.assemble_g()
        omega2 = np.asarray((2 * np.pi * np.asarray(dm.frequencies_hz, float)) ** 2)
        gen_m = np.einsum("ij,ij->j", phi, m0 @ phi)
        els, zi, sp, cp = [], [], [], []
        params: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
        diag_k = []
        for k, (name, z) in enumerate(zones.items(), start=1):
            fr = frames[k - 1]
            c = np.asarray(z.centroids, dtype=float)
            s = fr.span(c[:, 2])
            chd = fr.chord(c[:, 0], s)
            for j, e in enumerate(z.elements):
                w = float(z.widths[j])
                # repaired with restored fraction r: factor 0.01 + r 0.99 = 1 - loss_step
                r = (1.0 - loss_step - 0.01) / 0.99
                dmg = Damage(int(e), w, "hole", w, repaired=True, restored_fraction=r,
                             added_mass=float(mass_step), zone=name)
                h = 1.0 - dmg.stiffness_factor
                kj, mj = evaluator.variant_fe(build_variant(ch.deck, fs, fm, dmg)).assemble_g()
                dk = phi.T @ ((kj - k0) @ phi) / h  # dK/d loss = -K_e (modal)
                dmm = phi.T @ ((mj - m0) @ phi) / float(mass_step)
                params[f"k{e}"] = (np.zeros_like(dk), dk)
                params[f"m{e}"] = (dmm, np.zeros_like(dmm))
                diag_k.append(-np.diag(dk) / (omega2 * gen_m))
                els.append(int(e))
                zi.append(k)
                sp.append(float(s[j]))
                cp.append(float(chd[j]))
        n = len(els)
        loss = np.empty((n, len(found)))
        mass = np.empty((n, len(found)))
        mse = np.empty((n, len(found)))
        fac = np.empty(len(found))
        dk_frac = np.asarray(diag_k)  # (n, n_modes): strain-energy share of each mode
        for r_, (_, x) in enumerate(found):
            pt = FlutterPoint(velocity=x.tas, frequency_hz=x.frequency,
                              density=RHO0 * x.sigma, mach=ms["mach"], mode=x.mode,
                              mechanism=x.mechanism, kind="flutter",
                              reduced_frequency=float("nan"),
                              dynamic_pressure=float("nan"), damping_slope=float("nan"))
            p = dataclasses.replace(prob, density=RHO0 * x.sigma)
            v0, _ = neutral_point(p, method="pk", point=pt)
            gs = []
            for sgn in (1.0, -1.0):
                sg = x.sigma * (1.0 + sgn * density_step)
                gs.append(neutral_point(dataclasses.replace(prob, density=RHO0 * sg),
                                        method="pk", point=pt)[0])
            ds = 2.0 * density_step * x.sigma
            g_s = (gs[0] - gs[1]) / ds
            sp_, sm_ = x.sigma * (1 + density_step), x.sigma * (1 - density_step)
            h_s = ms["mach"] * (isa_speed_of_sound(sp_) - isa_speed_of_sound(sm_)) / ds
            e_s = (eas_at_sigma(sp_, ms["mach"]) - eas_at_sigma(sm_, ms["mach"])) / ds
            eas0 = eas_at_sigma(x.sigma, ms["mach"])
            fac[r_] = -e_s * v0 / (eas0 * (g_s - h_s))
            sens = flutter_speed_sensitivity(p, params, point=pt, method="pk")
            loss[:, r_] = [fac[r_] * sens[f"k{e}"].dv_dtheta / v0 for e in els]
            mass[:, r_] = [fac[r_] * sens[f"m{e}"].dv_dtheta / v0 for e in els]
            part = np.abs(np.asarray(x.participation, dtype=float))
            part = part / part.sum() if part.sum() > 0 else part
            mse[:, r_] = dk_frac @ part if part.size == dk_frac.shape[1] else np.nan
    return ElementSensitivities(
        np.asarray(els, dtype=np.int64), np.asarray(zi, dtype=np.int64), np.asarray(sp),
        np.asarray(cp), tuple(c for c, _ in found), np.array([x.eas for _, x in found]),
        loss, mass, mse, fac)
