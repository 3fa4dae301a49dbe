"""The damage surrogate of V_damaged / V_undamaged (issue 23): fit, artifact, pairing."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from sklearn.base import clone

from flutterrisk.errors import InputError
from flutterrisk.surrogates.artifact import load_surrogate, save_surrogate
from flutterrisk.surrogates.damage import (
    FEATURES,
    DamageRatioGP,
    ZoneFrame,
    combine_ratios,
    paired_ratios,
    q2_score,
)
from flutterrisk.uncertainty.damage import DamageZone


def _data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.integers(1, 4, n), rng.random(n), rng.random(n),
                         0.99 * rng.random(n), rng.random(n)])
    # zone 2 five times as sensitive as the others; noise SD 2e-4 (structural scatter)
    y = (1 - 0.01 * X[:, 3] * np.where(X[:, 0] == 2, 5.0, 1.0) * (1 - 0.5 * X[:, 1])
         - 0.003 * X[:, 4] + rng.normal(0, 2e-4, n))
    return X, y


def test_fit_recovers_a_known_effect(tmp_path) -> None:
    X, y = _data(250, 0)
    Xt, yt = _data(200, 1)
    m = DamageRatioGP(n_zones=3).fit(X, y)
    # signal variance ~ (0.05 * 0.3)^2 against noise 2e-4: Q^2 ceiling ~0.999
    assert q2_score(yt, m.predict(Xt)) > 0.98
    # the white-noise term estimates the scatter (2e-4) within a factor 2
    assert 1e-4 < m.noise_sd_ < 4e-4
    mu, sd = m.predict(Xt[:5], return_std=True)
    assert mu.shape == sd.shape == (5,) and np.all(sd >= 0)
    assert clone(m).get_params() == m.get_params()
    # through the artifact (allow-listed types) and back, bit for bit
    folder = save_surrogate(m, tmp_path / "dmg", feature_names=list(FEATURES), X_train=X,
                            training_store_sha256=None, deck_sha256=None, metrics={},
                            extra={"kind": "damage_ratio"})
    art = load_surrogate(folder)
    np.testing.assert_array_equal(art.model.predict(Xt), m.predict(Xt))


def test_bad_input() -> None:
    X, y = _data(20, 2)
    with pytest.raises(InputError, match=r"zone index 4 outside 1\.\.3"):
        DamageRatioGP(n_zones=3).fit(np.vstack([X, [4, 0, 0, 0, 0]]), np.append(y, 1.0))
    with pytest.raises(InputError, match="must be > 0"):
        DamageRatioGP(n_zones=3).fit(X, -y)
    with pytest.raises(InputError, match="5 columns"):
        DamageRatioGP(n_zones=3).fit(X[:, :4], y)


def test_combination_rules_closed_forms() -> None:
    r = [0.99, 0.98]
    assert combine_ratios(r, "product") == pytest.approx(0.9702)
    assert combine_ratios(r, "min") == 0.98
    # loss_sum: sqrt(1 - (1 - 0.99^2) - (1 - 0.98^2))
    assert combine_ratios(r, "loss_sum") == pytest.approx(np.sqrt(0.99**2 + 0.98**2 - 1))
    with pytest.raises(InputError, match="combination rule"):
        combine_ratios(r, "mean")


def _store(speeds, seed=1, damage="none") -> xr.Dataset:
    return xr.Dataset({"flutter_speed": ("run", np.asarray(speeds, float))},
                      coords={"run": np.arange(len(speeds))},
                      attrs={"seed": seed, "deck_sha256": "x", "field_settings": "{}",
                             "damage": damage})


def test_pairing() -> None:
    u = _store([100.0, 200.0, np.nan, 50.0])
    d = _store([99.0, 202.0, 1.0], damage="zone=all,size=10mm")
    runs, r = paired_ratios(d, u)
    assert runs.tolist() == [0, 1] and r == pytest.approx([0.99, 1.01])
    with pytest.raises(InputError, match="not paired: seed"):
        paired_ratios(_store([1.0], seed=2, damage="zone=all,size=1mm"), u)
    with pytest.raises(InputError, match="damage 'none'"):
        paired_ratios(d, d)


def test_zone_frame_coordinates() -> None:
    # a swept strip: 3 stations z = 0, 1, 2, two elements each at x = z/2 and z/2 + 1
    c = [(z / 2 + dx, 0.0, float(z)) for z in range(3) for dx in (0.0, 1.0)]
    zone = DamageZone("s", "", tuple(range(6)), tuple([0.3, 0.5] * 3), (1.0,) * 6, tuple(c))
    f = ZoneFrame.from_zone(zone)
    assert f.span([0.0, 1.0, 2.0]).tolist() == [0.0, 0.5, 1.0]
    # chordwise: 0 at the leading element line, 1 at the trailing one, at every station
    np.testing.assert_allclose(f.chord([0.5, 1.5, 1.0], [0.5, 0.5, 0.5]), [0.0, 1.0, 0.5])
    assert f.element_width(0.5) == pytest.approx(0.4)
    assert ZoneFrame.from_dict(f.to_dict()) == f
