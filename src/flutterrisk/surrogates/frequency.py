"""GP surrogates of a run store's natural frequencies (ground-vibration-test quantities).

:func:`fit_frequency_surrogates` fits one :class:`~flutterrisk.surrogates.FlutterGPRegressor`
per natural frequency of a run store (``natural_frequencies`` (run, mode) [Hz]) on the same
features as the flutter-speed surrogate, validates it on held-out runs (Q2, RMSE and
the calibration of its predictive standard deviation) and returns the fitted models that
:class:`~flutterrisk.bayes.surrogate_model.FrequencyTest` observations are predicted by.

Why this form (measured on ``models/tail/demo/runs2.nc``, 300 runs, 157 features, 225
training / 75 held-out runs): the first natural frequencies are linear in the
random-field features to held-out Q2 0.99 (ridge regression), so

- a GP on all 157 scaled inputs (anisotropic RBF) learns nothing from 225 runs
  (held-out Q2 -0.02 .. 0.00);
- PLS(8) reaches Q2 0.97 but its predictive sd is 3x too small on held-out runs (the
  standardised errors have sd 3.2 - 3.7);
- the reduction used here is the one direction of the ridge regression's coefficients
  (``reduction="active_subspace"`` with the ridge gradient supplied at every run: the
  active subspace of a linear function is that one direction), a 1-D RBF on it (long
  length scales: nearly linear, still a GP that the PyMC model expresses exactly), and
  the white noise **fixed** at the K-fold cross-validated mean squared error of the
  ridge fit on the training runs. Fitted by marginal likelihood, the noise is the
  in-sample residual of a 157-coefficient fit on 225 runs, about 1/9 of the held-out
  one (standardised held-out errors with sd 3.0 - 3.5); cross-validated, it is the
  out-of-sample error (held-out sd about 1, :attr:`FrequencySurrogates.metrics`).

The ridge penalty is chosen by :class:`sklearn.linear_model.RidgeCV` (leave-one-out).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.checks import positive_int
from flutterrisk.errors import InputError
from flutterrisk.surrogates.data import holdout_split
from flutterrisk.surrogates.gp import FlutterGPRegressor

__all__ = ["FrequencySurrogates", "fit_frequency_surrogate", "fit_frequency_surrogates",
           "frequency_surrogates_from_store", "quantity_name"]

#: ridge penalties tried by RidgeCV (features standardised)
RIDGE_ALPHAS = np.logspace(-3, 3, 25)


def quantity_name(mode: int) -> str:
    """The frequency quantity of a (1-based) store mode: ``"mode_<k>"``.

    Parameters
    ----------
    mode : int
        The store mode (1-based).

    Returns
    -------
    str
        ``"mode_<k>"``.
    """
    return f"mode_{int(mode)}"


def fit_frequency_surrogate(X: ArrayLike, f: ArrayLike, *, cv_folds: int = 10,
                            random_state: int = 0) -> FlutterGPRegressor:
    """One natural frequency's GP: the ridge direction as its 1-D active subspace, the
    white noise fixed at the ridge fit's K-fold cross-validated error (module docstring).

    Parameters
    ----------
    X : array_like (n_runs, n_features)
        Run features.
    f : array_like (n_runs,)
        That mode's natural frequency [Hz], finite.
    cv_folds : int
        Folds of the cross-validated noise level (>= 2).
    random_state : int
        Seed of the folds and of the GP's optimiser.

    Returns
    -------
    FlutterGPRegressor
        Fitted; its ``cv_mse_`` attribute is the cross-validated error [Hz^2].
    """
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
    from sklearn.linear_model import RidgeCV
    from sklearn.model_selection import KFold, cross_val_predict

    Xa = np.asarray(X, dtype=float)
    fa = np.asarray(f, dtype=float).reshape(-1)
    if Xa.ndim != 2 or Xa.shape[0] != fa.size:
        raise InputError(f"X must be (n_runs, n_features) with one frequency per run, got "
                         f"X {Xa.shape} and f {fa.shape}")
    if not (np.all(np.isfinite(Xa)) and np.all(np.isfinite(fa))):
        raise InputError("frequency surrogate: features and frequencies must be finite")
    k = positive_int("cv_folds", cv_folds)
    if k < 2 or k > fa.size:
        raise InputError(f"cv_folds must be in 2..{fa.size}, got {cv_folds}")
    sd_f = float(np.std(fa))
    if sd_f <= 0:
        raise InputError("frequency surrogate: the frequency does not vary over the runs")
    mean, scale = Xa.mean(axis=0), np.where(Xa.std(axis=0) > 0, Xa.std(axis=0), 1.0)
    Z = (Xa - mean) / scale
    ridge = RidgeCV(alphas=RIDGE_ALPHAS).fit(Z, fa)
    folds = KFold(k, shuffle=True, random_state=random_state)
    pred = cross_val_predict(RidgeCV(alphas=RIDGE_ALPHAS), Z, fa, cv=folds)
    cv_mse = float(np.mean((fa - pred) ** 2))
    noise = max(cv_mse / sd_f**2, 1e-10)  # in the GP's scaled-target units
    grad = np.tile(np.asarray(ridge.coef_, dtype=float) / scale, (fa.size, 1))
    kernel = (ConstantKernel(1.0, (1e-3, 1e3)) * RBF(1.0, (1e-1, 1e3))
              + WhiteKernel(noise, "fixed"))
    gp = FlutterGPRegressor(reduction="active_subspace", n_components=1, kernel=kernel,
                            out_of_domain="ignore", random_state=random_state)
    gp.fit(Xa, fa, gradients=grad)
    gp.cv_mse_ = cv_mse
    gp.ridge_alpha_ = float(ridge.alpha_)
    return gp


@dataclass
class FrequencySurrogates:
    """GP surrogates of natural frequencies, with their held-out validation.

    Attributes
    ----------
    models : dict
        Quantity (``"mode_<k>"``) -> fitted :class:`FlutterGPRegressor` [Hz] (trained on
        the training rows only: what is validated is what is used).
    modes : tuple of int
        The store modes (1-based).
    metrics : dict
        Per quantity, on the held-out runs: ``q2``, ``rmse`` [Hz], ``mean_sd`` (mean
        predictive sd) [Hz], ``z_sd`` (sd of the standardised errors; 1 when calibrated),
        ``coverage_90`` (share inside the +-1.645 sd band), ``cv_rmse`` [Hz] (the fixed
        noise level), ``prior_sd`` (the frequency's sd over the store) [Hz], ``n_train``,
        ``n_holdout``.
    train_rows, holdout_rows : ndarray of int
        The split.
    seed : int
        Seed of the split and the fits.
    method : str
        How the surrogates are built (for the report).
    """

    models: dict[str, FlutterGPRegressor]
    modes: tuple[int, ...]
    metrics: dict[str, dict[str, float]]
    train_rows: NDArray[np.int64]
    holdout_rows: NDArray[np.int64]
    seed: int
    method: str = field(default=("FlutterGPRegressor on the ridge direction (1-D active "
                                 "subspace), white noise fixed at the 10-fold CV error"))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no models)."""
        return {"modes": list(self.modes), "quantities": list(self.models),
                "metrics": self.metrics, "n_train": int(self.train_rows.size),
                "n_holdout": int(self.holdout_rows.size), "seed": self.seed,
                "method": self.method}


def fit_frequency_surrogates(X: ArrayLike, frequencies: ArrayLike,
                             modes: Sequence[int] = (1, 2, 3), *, holdout: float = 0.25,
                             seed: int = 0, cv_folds: int = 10) -> FrequencySurrogates:
    """Fit and validate one GP per natural frequency.

    Parameters
    ----------
    X : array_like (n_runs, n_features)
        Run features (the flutter surrogate's).
    frequencies : array_like (n_runs, n_modes)
        Natural frequencies [Hz], column ``k - 1`` = store mode ``k``.
    modes : sequence of int
        1-based modes to model.
    holdout : float
        Held-out fraction (:func:`~flutterrisk.surrogates.data.holdout_split`).
    seed : int
        Seed of the split and the fits.
    cv_folds : int
        Folds of the noise level.

    Returns
    -------
    FrequencySurrogates
    """
    Xa = np.asarray(X, dtype=float)
    Fa = np.asarray(frequencies, dtype=float)
    if Fa.ndim != 2 or Xa.ndim != 2 or Fa.shape[0] != Xa.shape[0]:
        raise InputError(f"frequencies must be (n_runs, n_modes) beside X (n_runs, "
                         f"n_features), got {Fa.shape} and {Xa.shape}")
    ms = tuple(int(m) for m in modes)
    if not ms or any(m < 1 or m > Fa.shape[1] for m in ms) or len(set(ms)) != len(ms):
        raise InputError(f"modes must be distinct store modes in 1..{Fa.shape[1]}, got "
                         f"{list(modes)}")
    ok = np.all(np.isfinite(Xa), axis=1) & np.all(np.isfinite(Fa[:, [m - 1 for m in ms]]),
                                                  axis=1)
    rows = np.flatnonzero(ok)
    tr_i, te_i = holdout_split(rows.size, holdout, seed)
    tr, te = rows[tr_i], rows[te_i]
    models, metrics = {}, {}
    for m in ms:
        q = quantity_name(m)
        f = Fa[:, m - 1]
        g = fit_frequency_surrogate(Xa[tr], f[tr], cv_folds=cv_folds, random_state=seed)
        mu, sd = g.predict(Xa[te], return_std=True)
        err = f[te] - mu
        z = err / sd
        metrics[q] = {"q2": float(1.0 - np.mean(err**2) / np.var(f[te])),
                      "rmse": float(np.sqrt(np.mean(err**2))),
                      "mean_sd": float(np.mean(sd)), "z_sd": float(np.std(z)),
                      "coverage_90": float(np.mean(np.abs(z) <= 1.6448536269514722)),
                      "cv_rmse": float(np.sqrt(g.cv_mse_)),
                      "prior_sd": float(np.std(f[rows])), "mean": float(np.mean(f[rows])),
                      "n_train": int(tr.size), "n_holdout": int(te.size)}
        models[q] = g
    return FrequencySurrogates(models, ms, metrics, tr, te, int(seed))


def frequency_surrogates_from_store(ds: Any, modes: Sequence[int] = (1, 2, 3), *,
                                    holdout: float = 0.25, seed: int = 0
                                    ) -> FrequencySurrogates:
    """:func:`fit_frequency_surrogates` on a run store's features and natural frequencies.

    Successful runs only (``status`` ``"ok"``).

    Parameters
    ----------
    ds : xarray.Dataset
        The run store (sampled with ``--n-freq``).
    modes : sequence of int, optional
        The store modes (1-based) to fit.
    holdout : float, optional
        Held-out share of the runs, in (0, 1).
    seed : int, optional
        Seed of the split and the fits.

    Returns
    -------
    FrequencySurrogates
        The fitted surrogates and their held-out metrics.

    Raises
    ------
    InputError
        The store has no ``natural_frequencies`` or ``features``.
    """
    if "natural_frequencies" not in ds or "features" not in ds:
        raise InputError("the run store has no natural_frequencies (sample it with "
                         "--n-freq): no ground-vibration surrogates")
    X = np.asarray(ds["features"].values, dtype=float)
    F = np.asarray(ds["natural_frequencies"].values, dtype=float)
    if "status" in ds:
        ok = np.asarray(ds["status"].values).astype(str) == "ok"
        X, F = X[ok], F[ok]
    return fit_frequency_surrogates(X, F, modes, holdout=holdout, seed=seed)
