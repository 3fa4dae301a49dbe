"""``active_subspace.subspace_kriging_prediction``: the subspace kriging refitted on a
design (the public face of the model ``estimate_pof_subspace`` learns with)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import special

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active_subspace import subspace_kriging_prediction

SD = 0.05  # the white noise added to the design values


def _design(n: int = 120) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(3)
    zd = rng.standard_normal((n, 2))
    gd = 1.0 + zd[:, 0] - 0.3 * zd[:, 1] ** 2 + SD * rng.standard_normal(n)
    return zd, gd, rng.standard_normal((200, 2))


@pytest.mark.parametrize("noise", ["single", "local"])
@pytest.mark.parametrize("mean", ["constant", "linear"])
def test_noise_level_mean_and_failure_probability(noise: str, mean: str) -> None:
    zd, gd, z = _design()
    pr = subspace_kriging_prediction(zd, gd, z, noise=noise, mean=mean, seed=0)
    mu, sf, sn, p = pr.mean, pr.sd_latent, pr.sd_noise, pr.p_fail
    assert {a.shape for a in (mu, sf, sn, p)} == {(200,)}
    # the fitted noise level recovers the added SD: from 120 residuals its relative
    # standard error is about 1 / sqrt(2 * 120) = 6.5 %; 0.3 allows 4.6 of them and the
    # local model's kernel averaging
    assert np.median(sn) == pytest.approx(SD, rel=0.3)
    # the latent mean follows the noise-free function within a few noise sd's (inside
    # the design's bulk, |z| < 1.5, where 120 points pin it down)
    inner = np.all(np.abs(z) < 1.5, axis=1)
    truth = 1.0 + z[:, 0] - 0.3 * z[:, 1] ** 2
    assert np.max(np.abs(mu[inner] - truth[inner])) < 3 * SD
    # p_fail = Phi(-mu / sqrt(s_f^2 + s_n^2)) (the docstring's closed form)
    np.testing.assert_allclose(p, special.ndtr(-mu / np.sqrt(sf * sf + sn * sn)),
                               rtol=1e-12, atol=1e-300)


def test_seed_reproduces() -> None:
    zd, gd, z = _design(40)
    a = subspace_kriging_prediction(zd, gd, z, seed=5)
    b = subspace_kriging_prediction(zd, gd, z, seed=5)
    da, db = a.to_dict(), b.to_dict()
    assert list(da) == ["mean", "sd_latent", "sd_noise", "p_fail"]
    assert all(np.array_equal(da[k], db[k]) for k in da)


def test_bad_input_is_named() -> None:
    zd, gd, z = _design(20)
    with pytest.raises(InputError, match="noise"):
        subspace_kriging_prediction(zd, gd, z, noise="hetero")
    with pytest.raises(InputError, match="mean"):
        subspace_kriging_prediction(zd, gd, z, mean="quadratic")
    with pytest.raises(InputError, match="g_design"):
        subspace_kriging_prediction(zd, gd[:-1], z)
    with pytest.raises(InputError, match="z_design"):
        subspace_kriging_prediction(zd, gd, z[:, :1])
