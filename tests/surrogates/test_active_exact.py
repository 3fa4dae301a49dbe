"""AK-IS (surrogates.active) on series systems and high-dimensional limit states with
exact POFs (issue 25 sec. 2): each result must be within 4 of its *reported*
standard deviations of the reference, have found every failure region and be
trusted; and a result whose region searches were still finding regions is not.

References (closed form or scipy quadrature, none from a paper):

- series systems of linear branches in 2-D ``g = min_i (beta_i - a_i . u)`` with the
  branch directions 85 degrees or more apart: ``limit_states.series_linear_pof``
  (inclusion-exclusion to pairs with scipy's bivariate normal; its pair formula is
  checked against quadrature in test_active_regions.py). Here the pair terms come out
  below 5e-16 and the triple ones are smaller still (three half-planes 120 degrees
  apart do not intersect at all), so the references are ``sum_i Phi(-beta_i)`` to
  1e-7 of themselves;
- the 20-D linear ``g = 5 - sum(u) / sqrt(20)``: ``Phi(-5) = 2.8665e-7``;
- the parabola ``g = 5 - u2 - 0.2 u1^2``: ``int phi(x) Phi(0.2 x^2 - 5) dx`` by
  scipy.integrate.quad (1.9127e-5); its design points are ``(+-sqrt(12.5), 2.5)``
  (``min u1^2 + (5 - 0.2 u1^2)^2``; ``(0, 5)`` is a saddle), one curved region with two.

Each region is *found* when one of the result's design points lies within 10 degrees
(cosine 0.985) of the branch's exact design point ``beta_i a_i`` and within 0.5 of its
norm.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy import integrate, special, stats

from flutterrisk.surrogates.active import AKLoop, _Kriging, _LimitState, estimate_pof
from flutterrisk.surrogates.limit_states import (
    linear,
    parabolic,
    series_linear,
    series_linear_pof,
)

COV = 0.1


def _dirs(degrees: list[float]) -> np.ndarray:
    t = np.radians(degrees)
    return np.vstack([np.cos(t), np.sin(t)])


def _run(g, n_dim: int, seed: int, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no budget, c.o.v. or trust warning
        return estimate_pof(g, n_dim, target_cov=COV, random_state=seed, **kw)


def _check(r, ref: float, exact_dps: np.ndarray) -> None:
    assert r.converged and r.method == "ak-is"
    assert r.trusted, r.flags
    assert r.cov <= COV * 1.0001
    assert abs(r.pof - ref) <= 4 * r.cov * ref, (r.pof / ref, r.cov)
    assert r.design_points is not None and len(r.design_points) == len(exact_dps), \
        r.design_points
    for e in exact_dps:
        cos = r.design_points @ e / (np.linalg.norm(r.design_points, axis=1)
                                     * np.linalg.norm(e))
        j = int(np.argmax(cos))
        assert cos[j] >= 0.985, (e, r.design_points)
        assert abs(np.linalg.norm(r.design_points[j]) - np.linalg.norm(e)) <= 0.5
    assert min(r.region_share) > 0.02


# 24 s wall on the loaded 2-core machine (load 16), 10 s of CPU with the next test
def test_three_separate_regions_2e_6() -> None:
    betas, d = (4.7, 4.8, 4.9), _dirs([20, 140, 260])
    ref = series_linear_pof(betas, d)  # 2.5733e-6
    r = _run(series_linear(betas, d), 2, seed=0)
    _check(r, ref, (d * np.asarray(betas)).T)


# 84 s wall on the loaded machine (2026-12-24)
@pytest.mark.slow
def test_four_separate_regions_2e_8() -> None:
    betas, d = (5.6, 5.7, 5.8, 5.9), _dirs([15, 105, 200, 290])
    ref = series_linear_pof(betas, d)  # 2.1841e-8
    r = _run(series_linear(betas, d), 2, seed=0)
    _check(r, ref, (d * np.asarray(betas)).T)


# ~30 s a seed (the regression of issue 25: seed 1 took 800 calls for 1.2 of the POF
# at c.o.v. 0.2 before the kriging's fresh hyper-parameter searches)
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_linear_20d_full_space_3e_7(seed) -> None:
    r = _run(linear(5.0), 20, seed=seed, max_calls=800)
    _check(r, float(special.ndtr(-5.0)), np.full((1, 20), 5.0 / math.sqrt(20)))
    assert r.n_calls <= 200  # 144 / 150 calls (2026-12-24)


def test_parabola_with_two_design_points_2e_5() -> None:
    """Before the region search's anchors this was right but flagged (candidates over
    the vertex joined to neither design point; 10 searches, then the flag)."""
    ref = integrate.quad(lambda x: stats.norm.pdf(x) * special.ndtr(0.2 * x * x - 5.0),
                         -12, 12, epsabs=0, epsrel=1e-12)[0]
    r = _run(parabolic(5.0, 0.2), 2, seed=0)
    _check(r, ref, np.array([[math.sqrt(12.5), 2.5], [-math.sqrt(12.5), 2.5]]))


# --- the parabola in a 100-D subspace ------------------------------------------------

_Q100 = np.linalg.qr(np.random.default_rng(5).standard_normal((100, 2)))[0]


def _parabola_100d(u: np.ndarray) -> np.ndarray:
    z = u @ _Q100
    return 5.0 - z[:, 1] - 0.2 * z[:, 0] ** 2


def _check_subspace_parabola(seed: int) -> None:
    """``g = 5 - z2 - 0.2 z1^2`` with ``z = u Q`` (``Q`` 100 x 2 orthonormal, the
    subspace): ``z`` is standard normal in 2-D, so the POF and the design points are the
    2-D parabola's, ``int phi(x) Phi(0.2 x^2 - 5) dx`` (1.9127e-5) at ``(+-sqrt(12.5),
    2.5) Q^T``. Before the subspace design-point searches ran on ``z`` (issue 25),
    seed 0 gave 32 calls, 0.5007 of the POF at c.o.v. 0.028, one design point, trusted:
    the other region's searches in 100-D ended near their start, with 7.9-8.6 of norm
    outside the subspace, and the mixture dropped that region as negligible."""
    ref = integrate.quad(lambda x: stats.norm.pdf(x) * special.ndtr(0.2 * x * x - 5.0),
                         -12, 12, epsabs=0, epsrel=1e-12)[0]
    r = _run(_parabola_100d, 100, seed=seed, subspace=_Q100)
    assert r.converged and r.method == "ak-is-subspace" and r.trusted, r.flags
    assert r.cov <= COV * 1.0001
    assert abs(r.pof - ref) <= 4 * r.cov * ref, (r.pof / ref, r.cov)
    exact = np.array([[math.sqrt(12.5), 2.5], [-math.sqrt(12.5), 2.5]]) @ _Q100.T
    assert r.design_points is not None and len(r.design_points) == 2, r.design_points @ _Q100
    for e in exact:
        cos = r.design_points @ e / (np.linalg.norm(r.design_points, axis=1)
                                     * np.linalg.norm(e))
        j = int(np.argmax(cos))
        assert cos[j] >= 0.985, (e @ _Q100, r.design_points @ _Q100)
        assert abs(np.linalg.norm(r.design_points[j]) - np.linalg.norm(e)) <= 0.5
    # the design points lie in the subspace (nothing outside it makes them likelier)
    rest = r.design_points - (r.design_points @ _Q100) @ _Q100.T
    assert np.max(np.abs(rest)) <= 1e-9
    assert min(r.region_share) > 0.02


# seed 0: 25 calls, 0.993 of the POF, c.o.v. 0.026; 0.8 s of CPU, 2-4 s wall at load 5 (2026-12-24)
def test_parabola_in_a_100d_subspace_finds_both_design_points() -> None:
    _check_subspace_parabola(0)


@pytest.mark.slow  # more seeds (docs/DESIGN.md "Test budget"): 1-3 s of CPU each
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_parabola_in_a_100d_subspace_more_seeds(seed: int) -> None:
    _check_subspace_parabola(seed)


@pytest.mark.parametrize(("noise", "mean"), [("single", "constant"), ("local", "linear")])
def test_subspace_kriging_mean_gradient_is_the_derivative(noise: str, mean: str) -> None:
    """The closed-form gradient of the subspace kriging's mean (its design-point
    searches' Jacobian) against central differences of its prediction."""
    from flutterrisk.surrogates.active_subspace import _NoisyKriging

    rng = np.random.default_rng(0)
    z = rng.standard_normal((30, 2)) * 1.5
    g = 5 - z[:, 1] - 0.2 * z[:, 0] ** 2 + 0.05 * rng.standard_normal(30)
    k = _NoisyKriging(2, np.random.default_rng(1), local=noise == "local",
                      linear=mean == "linear")
    k.fit(z, g)
    x, h = np.array([1.3, -0.7]), 1e-5
    m, grad = k.mean_grad(x)
    assert m == pytest.approx(float(k.predict(x[None])[0][0]), rel=1e-10, abs=1e-10)
    fd = [(k.predict((x + h * e)[None])[0][0] - k.predict((x - h * e)[None])[0][0]) / (2 * h)
          for e in np.eye(2)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-7)


class _BlindFirstSearch(AKLoop):
    """The first region search sees nothing (as one that missed a region would)."""

    def region_search(self, first: bool = False) -> tuple[int, bool]:
        if first:
            return 0, False
        return super().region_search(first)


def _blind_run(g, max_restarts: int):
    rng = np.random.default_rng(0)
    loop = _BlindFirstSearch(_LimitState(g, 2, None), _Kriging(2, rng), rng,
                             target_cov=COV, n_initial=12, n_candidates=10_000,
                             max_candidates=1_000_000, n_verify=4, max_restarts=max_restarts)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return loop.run()


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_a_result_missing_a_region_is_not_trusted() -> None:
    """Two regions 127 degrees apart (beta 3.9 / 4.0, 7.977e-5); the first search is
    made blind, so the importance density starts on one region. With one restart, that
    restart finds the other region: the result is then right but flagged (its last
    search found something, so another could be missing). With restarts the next one
    finds nothing new and the result is trusted."""
    d = np.array([[1.0, -0.6], [0.0, 0.8]])
    betas = (3.9, 4.0)
    ref = series_linear_pof(betas, d)
    one = _blind_run(series_linear(betas, d), max_restarts=1)
    assert one.restarts_new_regions == [1]
    assert not one.trusted and any("found a new region" in f for f in one.flags)
    more = _blind_run(series_linear(betas, d), max_restarts=4)
    assert more.restarts_new_regions[0] == 1 and more.restarts_new_regions[-1] == 0
    assert more.trusted, more.flags
    assert more.design_points is not None and len(more.design_points) == 2
    assert abs(more.pof - ref) <= 4 * more.cov * ref
