"""AK-MCS in an active subspace (surrogates.active_subspace), through estimate_pof.

Reference POFs (closed form or one-dimensional quadrature):

- 40-dimensional linear ``g = 3 - a.u`` (``a`` a unit vector, the subspace):
  ``P_f = Phi(-3) = 1.3499e-3``;
- 40-dimensional two-branch series system with a direction outside the subspace,
  ``g = min(3 - a1.u, 3.5 - a2.u) - 0.1 a3.u`` (``a1, a2, a3`` orthonormal; subspace
  ``[a1, a2]``, so ``-0.1 a3.u`` is exactly the Gaussian noise the method assumes):
  ``P_f = 1 - int phi(x) Phi(3 - 0.1 x) Phi(3.5 - 0.1 x) dx`` by scipy.integrate.quad;
- a fixed population: the estimate against the population's own count (exact, a
  count of the population's ``g <= 0``).

Tolerance as in test_surrogate_active.py: ``|P_f - ref| <= 4 target_cov ref``.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from scipy import integrate, special, stats

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active import estimate_pof

N_DIM = 40


def _basis(k: int, seed: int = 5) -> np.ndarray:
    q, _ = np.linalg.qr(np.random.default_rng(seed).standard_normal((N_DIM, k)))
    return q


A = _basis(3)
REF_TWO_BRANCH = 1.0 - integrate.quad(
    lambda x: stats.norm.pdf(x) * special.ndtr(3 - 0.1 * x) * special.ndtr(3.5 - 0.1 * x),
    -12, 12, epsabs=0, epsrel=1e-12)[0]


def linear(u: np.ndarray) -> np.ndarray:
    return 3.0 - u @ A[:, 0]


def two_branch(u: np.ndarray) -> np.ndarray:
    return np.minimum(3.0 - u @ A[:, 0], 3.5 - u @ A[:, 1]) - 0.1 * (u @ A[:, 2])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_linear_in_a_known_direction(seed) -> None:
    r = estimate_pof(linear, N_DIM, subspace=A[:, :1], random_state=seed)
    ref = float(special.ndtr(-3.0))
    assert r.converged and r.method == "ak-mcs-subspace"
    assert r.cov <= 0.05 * 1.0001
    assert abs(r.pof - ref) <= 4 * 0.05 * ref, (r.pof, ref)
    assert r.n_calls <= 40, r.n_calls  # full-space AK-MCS cannot even fit 40 length scales
    assert r.doe.shape == (r.n_calls, N_DIM)


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
@pytest.mark.parametrize("seed", [0, 1])
def test_two_branch_series_with_noise_outside_the_subspace(seed) -> None:
    r = estimate_pof(two_branch, N_DIM, subspace=A[:, :2], random_state=seed)
    assert r.converged and r.cov <= 0.05 * 1.0001
    assert abs(r.pof - REF_TWO_BRANCH) <= 4 * 0.05 * REF_TWO_BRANCH, (r.pof, REF_TWO_BRANCH)
    # both branches found: failing design points on each
    fail = r.doe[r.doe_values <= 0]
    assert np.any(fail @ A[:, 0] > 2.5) and np.any(fail @ A[:, 1] > 3.0)
    # the fitted noise is the term outside the subspace (0.1, to 25 %)
    assert 0.75 * 0.1 <= r.history[-1]["noise_sd"] <= 1.25 * 0.1


def test_fixed_population_is_estimated_not_resampled() -> None:
    pop = np.random.default_rng(3).standard_normal((5000, N_DIM))
    g = 2.0 - pop @ A[:, 0]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = estimate_pof(lambda u: 2.0 - u @ A[:, 0], N_DIM, subspace=A[:, 0],
                         candidates=pop, random_state=0)
    assert r.n_candidates == 5000
    # noise-free: every candidate classified; the population's own fraction
    assert abs(r.pof * 5000 - np.sum(g <= 0)) <= 2.0
    # its sampling c.o.v. sqrt((1-p)/(N p)) ~ 0.092 > 0.05: said, not hidden
    assert any("fixed population" in str(w.message) for w in caught)
    # every point asked for is a candidate
    assert all(np.any(np.all(pop == d, axis=1)) for d in r.doe)


def _noisy_population(u: np.ndarray) -> np.ndarray:
    """``g = 2 - u0 - 0.1 u0^2 + 0.3 u1`` on 4 inputs, subspace ``e0``: ``0.3 u1`` is
    the Gaussian noise the model assumes, and the curvature along ``u0`` is what the
    kriging has to learn."""
    return 2.0 - u[:, 0] - 0.1 * u[:, 0] ** 2 + 0.3 * u[:, 1]


def test_fixed_population_resolves_the_candidates_in_doubt() -> None:
    """Issue 25, sec. 3: with a fixed population every candidate whose sign the model
    doubts (``|mu| / s < u_stop``, noise included) is evaluated, so the estimate
    differs from the population's count only by candidates at ``U >= 2``. Bound: the
    count's sd under the model over the candidates left, ``sqrt(sum p (1 - p))``, from
    the kriging refitted on the run's design (4 of them, plus half a candidate for the
    refit's own difference). Seeds 0-2 without the step (``u_stop = 0``): candidates
    at ``U`` 0.3-0.7 left to the model, the count missed by 0.3-0.9 (sd 1.5-1.9), 32-34
    calls; with it: smallest ``U`` left 2.04-2.41, missed by 0.15-0.2 (sd 0.3-0.5),
    64-67 calls. (On 1000 candidates, 2.4-7.2 missed without it; kept small here for
    time.)"""
    from flutterrisk.surrogates.active_subspace import subspace_kriging_prediction

    w = np.eye(4)[:, :1]
    pop = np.random.default_rng(5).standard_normal((500, 4))
    k = int(np.sum(_noisy_population(pop) <= 0))  # 29 candidates fail
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = estimate_pof(_noisy_population, 4, subspace=w, candidates=pop, random_state=1,
                         target_cov=0.1, max_calls=400)  # u_stop: its default, 2
    assert r.converged
    pr = subspace_kriging_prediction(r.doe @ w, r.doe_values, pop @ w)
    called = {x.tobytes() for x in r.doe}
    left = np.array([x.tobytes() not in called for x in pop])
    p = pr.p_fail[left]
    sd = float(np.sqrt(np.sum(p * (1 - p))))
    assert abs(r.pof * 500 - k) <= 4 * sd + 0.5, (r.pof * 500, k, sd)
    # the candidates left are those the model is sure of (refit: up to 0.1 off in U)
    s = np.sqrt(pr.sd_latent ** 2 + pr.sd_noise ** 2)
    assert float(np.min(np.abs(pr.mean[left]) / s[left])) >= 1.9


def test_reproducible_from_the_seed() -> None:
    a = estimate_pof(two_branch, N_DIM, subspace=A[:, :2], random_state=4, target_cov=0.2)
    b = estimate_pof(two_branch, N_DIM, subspace=A[:, :2], random_state=4, target_cov=0.2)
    assert a.pof == b.pof and a.n_calls == b.n_calls
    np.testing.assert_array_equal(a.doe, b.doe)


@pytest.mark.parametrize("kwargs, match", [
    ({"subspace": np.ones((3, 1))}, r"subspace must have shape \(n_dim, d\)"),
    ({"subspace": np.column_stack([A[:, 0], 2 * A[:, 0]])}, "linearly dependent"),
    ({"subspace": np.full((N_DIM, 1), np.nan)}, "non-finite"),
    ({"subspace": A[:, :1], "method": "is"}, "no subspace variant"),
    ({"candidates": np.ones((10, 3))}, r"candidates must have shape \(N, 40\)"),
    ({"candidates": np.full((10, N_DIM), np.inf)}, "non-finite"),
    ({"candidates": np.zeros((10, N_DIM)), "method": "is"}, "draws its own candidates"),
    ({"subspace": A[:, :1], "u_stop": -1.0}, "u_stop must be a finite number >= 0"),
    ({"subspace": A[:, :1], "u_stop": float("nan")}, "u_stop must be a finite number >= 0"),
])
def test_bad_input(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        estimate_pof(linear, N_DIM, random_state=0, **kwargs)
