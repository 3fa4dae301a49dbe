"""Small POFs with several failure regions (issue 25): AK-IS with a mixture importance
density and region searches (surrogates.active), against exact references.

References (no Monte Carlo needed, none copied from a paper):

- series systems of linear branches ``g = min_i (beta_i - a_i . u)``: orthogonal
  directions ``P_f = 1 - prod(1 - Phi(-beta_i))`` (closed form); two branches at an
  angle: inclusion-exclusion with the bivariate normal orthant probability, checked
  here against a one-dimensional quadrature of the conditional normal
  (``limit_states.series_linear_pof``);
- the four-branch series system with its thresholds moved out (``b = 5, k = 10``:
  four separate regions, ``P_f = 8.983e-7``) by the one-dimensional quadrature of
  ``limit_states.four_branch_pof``, itself checked against the 4e7-point Monte Carlo of
  tests/surrogates/test_surrogate_active.py at ``b = 3``.

Tolerance: ``|P_f - ref| <= 4 target_cov ref`` (4 standard deviations of the target
c.o.v.; the reported c.o.v. is at most the target). These cases fail on the
single-design-point AK-IS that preceded the region search: the 2-D four-branch system
gave about 1/3 of the POF at a reported c.o.v. of 0.02-0.03 (seed 0: 2.9e-7 for
9.0e-7), the 6-D three-branch system 3.5e-6 for 6.3e-6 at c.o.v. 0.03 (seed 1) and
3e-13 (seed 0).
"""

from __future__ import annotations

import json
import math
import warnings

import numpy as np
import pytest
from scipy import integrate, special, stats

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active import _mixture_weights, estimate_pof
from flutterrisk.surrogates.limit_states import (
    four_branch,
    four_branch_pof,
    linear,
    series_linear,
    series_linear_pof,
)

COV = 0.1


def _run(g, n_dim: int, seed: int, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no budget or c.o.v. warning
        return estimate_pof(g, n_dim, target_cov=COV, random_state=seed, **kw)


def _check(r, ref: float, n_regions: int) -> None:
    assert r.converged and r.method == "ak-is"
    assert r.cov <= COV * 1.0001
    assert abs(r.pof - ref) <= 4 * COV * ref, (r.pof, ref, r.to_dict())
    assert r.design_points is not None and len(r.design_points) == n_regions, r.to_dict()
    assert r.trusted, r.flags
    assert r.restarts_new_regions and r.restarts_new_regions[-1] == 0
    assert math.isclose(sum(r.region_share), 1.0, rel_tol=1e-9)
    assert min(r.region_share) > 0.02  # every region carries its part


# --- the references -------------------------------------------------------------------

def test_four_branch_reference_against_monte_carlo() -> None:
    # the 4e7-point MC of test_surrogate_active.py: 4.4633e-3 (0.24 %), 2.2355e-3 (0.33 %)
    for k, mc, cov in ((6, 4.4633e-3, 0.0024), (7, 2.2355e-3, 0.0034)):
        assert abs(four_branch_pof(k) / mc - 1) <= 3 * cov


def test_series_reference_at_an_angle_against_quadrature() -> None:
    d = np.array([[1.0, 0.6], [0.0, 0.8]])  # correlation 0.6 between the branches
    b1, b2, rho = 3.0, 3.2, 0.6
    # P[X >= b1] + P[X < b1, Y >= b2], Y | X = x ~ N(rho x, 1 - rho^2)
    rest = integrate.quad(lambda x: stats.norm.pdf(x) * special.ndtr(
        -(b2 - rho * x) / math.sqrt(1 - rho * rho)), -12, b1, epsabs=0, epsrel=1e-12)[0]
    assert series_linear_pof([b1, b2], d) == pytest.approx(special.ndtr(-b1) + rest,
                                                           rel=1e-6)
    q = np.eye(3)
    assert series_linear_pof([4.0, 4.5, 5.0], q) == pytest.approx(
        1 - np.prod(1 - special.ndtr(-np.array([4.0, 4.5, 5.0]))), rel=1e-12)


def test_mixture_weights_are_the_density_ratio() -> None:
    rng = np.random.default_rng(0)
    centers = np.array([[3.0, -1.0, 0.5], [-2.0, 2.0, 0.0]])
    mix = np.array([0.7, 0.3])
    u = rng.standard_normal((50, 3)) * 2
    h = sum(p * stats.multivariate_normal(c, np.eye(3)).pdf(u) for p, c in zip(mix, centers))
    ref = stats.multivariate_normal(np.zeros(3), np.eye(3)).pdf(u) / h
    w = _mixture_weights(u, centers, mix)  # AKLoop.is_weights
    np.testing.assert_allclose(w, ref, rtol=1e-10)


# --- several regions, found -----------------------------------------------------------

@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_four_branch_moved_out_four_regions_1e_6() -> None:
    ref = four_branch_pof(10, 5)
    r = _run(four_branch(10, 5), 2, seed=0)
    _check(r, ref, 4)
    # one centre in each quadrant, near the design points (+-3.54, +-3.54) (|u*| = 5):
    # the centres are design points of the kriging before the importance-sampling
    # learning refined the limit state (the estimate is unbiased for any centres)
    quadrants = {(bool(a > 0), bool(b > 0)) for a, b in r.design_points}
    assert len(quadrants) == 4
    norms = np.linalg.norm(r.design_points, axis=1)
    assert np.all((norms > 4.5) & (norms < 6.5)), norms
    json.dumps(r.to_dict())


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_four_branch_moved_out_more_seeds(seed) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a k-hat flag may warn
        r = estimate_pof(four_branch(10, 5), 2, target_cov=COV, random_state=seed)
    # a k-hat flag is allowed (it says the c.o.v. may be off), a wrong answer is not
    assert r.design_points is not None and len(r.design_points) == 4
    assert abs(r.pof - four_branch_pof(10, 5)) <= 4 * max(COV, r.cov) * four_branch_pof(10, 5)


@pytest.mark.parametrize(("betas", "n_dim"), [
    pytest.param((3.9, 4.0), 2, id="two-regions-8e-5"),
    pytest.param((5.7, 5.8), 2, id="two-regions-9e-9", marks=pytest.mark.slow),
])
def test_two_separate_linear_regions(betas, n_dim) -> None:
    d = np.array([[1.0, -0.6], [0.0, 0.8]])  # 127 degrees apart
    ref = series_linear_pof(betas, d)
    r = _run(series_linear(betas, d), n_dim, seed=0)
    _check(r, ref, 2)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_three_branch_series_6d_right_or_flagged(seed) -> None:
    """The issue's case: 6-D series of three orthogonal linear branches, 6.30e-6.

    Not solved within 600 calls. Seed 0 used to start from a poor first design point
    (|u*| ~ 8.6, g = -0.78: any failing call was taken), now refined to the limit state
    (``_refine_dp``): in diagnostic runs (2026-12-24) the first region search finds the
    three regions on seeds 0, 1 and 2, centres within 1.3 of the exact design points
    (126, 240 and 132 calls; seed 1 at its cap, flagged), and on seed 1 the
    importance-sampling learning on the three planes takes ~440 more calls (centres
    then 0.01-0.06 off), so a budget of 800 ends it (at 1.015 of the POF, flagged).
    ``benchmarks/bench_active.py`` (800 calls, seeds 0 / 1): 1.003 of the POF on
    average, rmse 0.013, one of the two trusted. What must hold is the issue's point: a
    wrong answer is not reported as trusted (the single-design-point code gave 3.5e-6 at
    c.o.v. 0.03, seed 1, unflagged); and seed 1 finds the three regions."""
    q, _ = np.linalg.qr(np.random.default_rng(5).standard_normal((6, 3)))
    betas = (4.5, 4.6, 4.8)
    ref = series_linear_pof(betas, q)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = estimate_pof(series_linear(betas, q), 6, target_cov=COV, random_state=seed,
                         max_calls=600)
    right = abs(r.pof - ref) <= 4 * max(COV, r.cov) * ref
    assert right or not r.trusted, r.to_dict()
    if seed == 1:
        assert r.design_points is not None and len(r.design_points) == 3


# --- the flag --------------------------------------------------------------------------

def test_single_region_is_trusted_and_one_centre() -> None:
    beta = 4.75
    r = _run(linear(beta), 2, seed=0)
    _check(r, float(special.ndtr(-beta)), 1)


def test_without_restarts_the_result_is_flagged() -> None:
    with pytest.warns(RuntimeWarning, match="is not trusted"):
        r = estimate_pof(linear(4.75), 2, target_cov=COV, random_state=0, max_restarts=0)
    assert not r.trusted and any("max_restarts" in f for f in r.flags)
    assert r.to_dict()["trusted"] is False


def test_bad_max_restarts() -> None:
    with pytest.raises(InputError, match="max_restarts must be an integer >= 0"):
        estimate_pof(linear(3.0), 2, max_restarts=-1)


# --- in a subspace (the tail's case: two mechanisms, the rest of the inputs as noise) --

def _sub_basis(n_dim: int, k: int) -> np.ndarray:
    return np.linalg.qr(np.random.default_rng(5).standard_normal((n_dim, k)))[0]


# 0.3 s in this file's run, 1.1-2.0 s alone (the first estimate_pof call of a process
# pays the imports), 16 calls, at load 1.7-2 on the 2-core machine (2026-12-24; 21 s
# before the subspace design-point searches ran on z, commit 8650269): default suite
def test_subspace_importance_sampling_100d_linear_3e_7() -> None:
    """100-D ``g = 5 - a.u``, subspace ``a``: ``Phi(-5) = 2.867e-7`` (closed form);
    Monte Carlo candidates would need 3.5e8 of them for c.o.v. 0.1."""
    a = _sub_basis(100, 1)
    r = _run(lambda u: 5.0 - u @ a[:, 0], 100, seed=1, subspace=a)
    ref = float(special.ndtr(-5.0))
    assert r.method == "ak-is-subspace" and r.converged and r.trusted, r.flags
    assert r.cov <= COV * 1.0001
    assert abs(r.pof - ref) <= 4 * COV * ref, (r.pof, ref)
    assert r.n_calls <= 40


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_subspace_two_mechanisms_with_noise_6e_6(seed) -> None:
    """40-D ``min(4.5 - a1.u, 4.6 - a2.u) - 0.1 a3.u``, subspace ``[a1, a2]``:
    ``P_f = 1 - int phi(x) Phi(4.5 - 0.1 x) Phi(4.6 - 0.1 x) dx`` = 6.130e-6
    (scipy.integrate.quad); both regions must be in the mixture."""
    q = _sub_basis(40, 3)
    ref = 1.0 - integrate.quad(
        lambda x: stats.norm.pdf(x) * special.ndtr(4.5 - 0.1 * x) * special.ndtr(4.6 - 0.1 * x),
        -12, 12, epsabs=0, epsrel=1e-13)[0]

    def g(u):
        return np.minimum(4.5 - u @ q[:, 0], 4.6 - u @ q[:, 1]) - 0.1 * (u @ q[:, 2])

    r = _run(g, 40, seed=seed, subspace=q[:, :2], max_calls=400)
    assert r.method == "ak-is-subspace" and r.converged and r.trusted, r.flags
    assert abs(r.pof - ref) <= 4 * COV * ref, (r.pof, ref)
    assert r.design_points is not None and len(r.design_points) == 2
    dirs = r.design_points @ q[:, :2]
    assert {int(np.argmax(d)) for d in dirs} == {0, 1}  # one on each mechanism
