"""GP surrogates of natural frequencies (:mod:`flutterrisk.surrogates.frequency`).

On the demo store (``models/tail/demo/runs2.nc``: 300 runs of ``tail2.bdf``, 157
standard-normal features, 10 natural frequencies per run) the first three frequencies
are held out on 75 runs; on synthetic linear data the fixed noise level is checked
against the known noise.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

from flutterrisk.errors import InputError
from flutterrisk.surrogates.data import holdout_split
from flutterrisk.surrogates.frequency import (
    fit_frequency_surrogate,
    fit_frequency_surrogates,
    frequency_surrogates_from_store,
)

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")
STORE = Path(__file__).resolve().parents[2] / "models" / "tail" / "demo" / "runs2.nc"


@pytest.fixture(scope="module")
def demo():  # type: ignore[no-untyped-def]
    import xarray as xr

    with xr.open_dataset(STORE) as ds:
        return frequency_surrogates_from_store(ds.load(), (1, 2, 3), holdout=0.25, seed=0)


def test_demo_store_held_out_accuracy(demo) -> None:  # type: ignore[no-untyped-def]
    """On the 75 held-out runs, per mode: the standardised errors ``z = (f - mu) / sd``
    are not larger than the predictive sd says, ``mean(z^2) <= chi2_0.999(n) / n`` (1.60
    at n = 75: a calibrated GP fails this with probability 1e-3); the RMSE is at most
    15 % of the frequency's spread over the store (measured 8 - 10 %: Q2 0.989 - 0.993);
    and the predictive sd is far below a 1 % GVT error (the GVT's information is not
    lost in the surrogate: mean sd < 0.2 % of the frequency)."""
    ds_rows = demo.holdout_rows
    assert ds_rows.size == 75 and demo.train_rows.size == 225
    import xarray as xr

    with xr.open_dataset(STORE) as ds:
        X = ds["features"].values[ds_rows]
        F = ds["natural_frequencies"].values[ds_rows]
    n = ds_rows.size
    bound = stats.chi2.ppf(0.999, n) / n
    for m in demo.modes:
        q = f"mode_{m}"
        mu, sd = demo.models[q].predict(X, return_std=True)
        z = (F[:, m - 1] - mu) / sd
        assert np.mean(z**2) <= bound, (q, np.mean(z**2))
        met = demo.metrics[q]
        assert met["rmse"] <= 0.15 * met["prior_sd"], met
        assert met["q2"] >= 1 - 0.15**2, met
        assert np.mean(sd) < 0.002 * met["mean"], met
        assert met["z_sd"] == pytest.approx(float(np.std(z)), rel=1e-9)


def test_fixed_noise_is_the_cross_validated_error() -> None:
    """Linear data with known noise sigma = 0.05, 8 features, 400 runs: the GP's
    predictive sd at new points is about sigma (10-fold CV of a ridge fit on 360 runs,
    8 coefficients: excess 2 %; the MSE estimate's sampling sd is sqrt(2 / 400) = 7 %, so
    the sd within 4 x 3.5 % = 14 %) and its held-out errors have sd sigma too."""
    rng = np.random.default_rng(4)
    X = rng.standard_normal((400, 8))
    b = rng.normal(0, 0.3, 8)
    f = 20 + X @ b + 0.05 * rng.standard_normal(400)
    g = fit_frequency_surrogate(X, f, random_state=0)
    Xn = rng.standard_normal((2000, 8))
    mu, sd = g.predict(Xn, return_std=True)
    fn = 20 + Xn @ b + 0.05 * rng.standard_normal(2000)
    assert np.mean(sd) == pytest.approx(0.05, rel=0.14)
    # held-out error sd: sampling sd 0.05 / sqrt(4000), plus the fit's own error
    assert np.std(fn - mu) == pytest.approx(0.05, rel=0.1)
    assert math.sqrt(g.cv_mse_) == pytest.approx(np.mean(sd), rel=0.02)


def test_bad_input() -> None:
    X = np.random.default_rng(0).standard_normal((20, 3))
    F = np.c_[X[:, 0], X[:, 1]] + 5
    with pytest.raises(InputError, match="modes must be distinct store modes"):
        fit_frequency_surrogates(X, F, (1, 3))
    with pytest.raises(InputError, match="does not vary"):
        fit_frequency_surrogate(X, np.ones(20))
    with pytest.raises(InputError, match="must be finite"):
        fit_frequency_surrogate(X, np.r_[np.nan, F[1:, 0]])
    with pytest.raises(InputError, match="holdout must be in"):
        holdout_split(20, 1.2, 0)
    with pytest.raises(InputError, match="at least 2 of each"):
        holdout_split(4, 0.1, 0)
    tr, te = holdout_split(20, 0.25, 3)
    assert sorted(np.r_[tr, te]) == list(range(20)) and te.size == 5
