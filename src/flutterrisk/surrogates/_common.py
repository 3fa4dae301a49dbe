"""Shared helpers of the surrogate estimators: target checks, censoring, domain checks."""

from __future__ import annotations

import math
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special
from sklearn.exceptions import DataConversionWarning

from flutterrisk.errors import InputError


class OutOfDomainWarning(UserWarning):
    """Prediction inputs lie outside the box of the training inputs."""


_DOMAIN_OPTIONS = ("warn", "raise", "ignore")


def check_domain_option(value: str) -> str:
    """Validate the ``out_of_domain`` option."""
    if value not in _DOMAIN_OPTIONS:
        raise InputError(f"out_of_domain must be one of {_DOMAIN_OPTIONS}, got {value!r}")
    return value


def check_targets(y: ArrayLike, n: int, v_max: float | None,
                  name: str = "y") -> NDArray[np.float64]:
    """Float targets with NaN meaning *censored above* ``v_max``.

    Infinite values are refused; NaN values are refused unless ``v_max`` is given,
    and at least one finite target is needed.
    """
    if y is None:
        raise InputError("this estimator requires y to be passed, but the target y is None")
    yy = np.asarray(y, dtype=float)
    if yy.ndim == 2 and yy.shape[1] == 1:
        warnings.warn("A column-vector y was passed when a 1d array was expected; it is "
                      "ravelled", DataConversionWarning, stacklevel=3)
        yy = yy[:, 0]
    if yy.ndim == 0 or yy.shape[0] != n:
        raise InputError(f"{name} has {yy.shape[0]} rows but X has {n}")
    if np.any(np.isinf(yy)):
        raise InputError(f"Input {name} contains infinity: flutter speeds must be finite, "
                         f"or NaN for 'no flutter below v_max' (censored)")
    nan = np.isnan(yy)
    if nan.all():
        raise InputError(f"Input {name} contains NaN only: no flutter speed to learn from")
    if nan.any():
        if v_max is None:
            raise InputError(
                f"Input {name} contains NaN ({int(nan.sum())} censored runs: no flutter "
                "below the analysed speed range); set v_max (the top of the analysed speed "
                "range) so that they are used as censored observations 'V > v_max'"
            )
        if not math.isfinite(v_max):
            raise InputError(f"v_max must be finite, got {v_max!r}")
        above = yy[~nan] > v_max * (1 + 1e-9)
        if np.any(above):
            raise InputError(f"{name} holds {int(above.sum())} finite values above "
                             f"v_max = {v_max}: v_max must be the top of the analysed range")
    return yy


def truncated_normal_mean(mu: NDArray[np.float64], sd: NDArray[np.float64],
                          c: float) -> NDArray[np.float64]:
    """``E[Y | Y > c]`` for ``Y ~ N(mu, sd**2)`` (inverse Mills ratio, stable far out)."""
    a = (c - mu) / sd
    # phi(a) / (1 - Phi(a)) computed as exp(log phi - log sf): stable for large a
    log_mills = -0.5 * a * a - 0.5 * math.log(2 * math.pi) - special.log_ndtr(-a)
    return np.asarray(mu + sd * np.exp(log_mills), dtype=float)


def scale_training_data(est: object, X: ArrayLike, y: ArrayLike, v_max: float | None
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                   NDArray[np.float64], NDArray[np.bool_]]:
    """Validated ``(X, y, Z, censored)`` of a fit, setting ``est.x_mean_``,
    ``est.x_scale_`` (zero-spread features get scale 1) and ``est.censored_``.

    ``Z`` is ``X`` scaled to zero mean, unit variance; ``y`` one-dimensional with NaN
    for censored targets (:func:`check_targets`).
    """
    from sklearn.utils.validation import validate_data

    Xv = validate_data(est, X, dtype=np.float64, ensure_min_samples=2)
    yv = check_targets(y, Xv.shape[0], v_max)
    if yv.ndim != 1:
        raise InputError(f"y must be one-dimensional, got shape {yv.shape}")
    mean = Xv.mean(axis=0)
    sc = Xv.std(axis=0)
    scale = np.where(sc > 0, sc, 1.0)
    cens = np.isnan(yv)
    est.x_mean_, est.x_scale_, est.censored_ = mean, scale, cens  # type: ignore[attr-defined]
    return Xv, yv, (Xv - mean) / scale, cens


class DomainBox:
    """Per-feature training box ``[min - tol*range, max + tol*range]``."""

    def __init__(self, X: NDArray[np.float64], tol: float) -> None:
        lo, hi = X.min(axis=0), X.max(axis=0)
        span = np.where(hi > lo, hi - lo, 1.0)
        self.lo = lo - tol * span
        self.hi = hi + tol * span

    def check(self, X: NDArray[np.float64], option: str, names: list[str] | None = None) -> None:
        """Warn or raise (by ``option``) when rows of ``X`` leave the box."""
        if option == "ignore":
            return
        out = (X < self.lo) | (X > self.hi)
        if not out.any():
            return
        rows = int(out.any(axis=1).sum())
        j = int(np.argmax(out.sum(axis=0)))
        fname = names[j] if names is not None else f"feature {j}"
        msg = (f"{rows} of {X.shape[0]} prediction inputs lie outside the training domain "
               f"(most often {fname}: training range [{self.lo[j]:.4g}, {self.hi[j]:.4g}]); "
               "the surrogate extrapolates there")
        if option == "raise":
            raise InputError(msg)
        warnings.warn(msg, OutOfDomainWarning, stacklevel=3)
