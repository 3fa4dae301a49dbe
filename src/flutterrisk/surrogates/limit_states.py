"""Standard limit states of the structural-reliability literature, for checking
reliability methods (standard-normal inputs ``u`` of shape ``(n, n_dim)``, failure where
``g(u) <= 0``). Used by the tests of :mod:`flutterrisk.surrogates.active` and by
``benchmarks/bench_active.py``; their reference POFs, with provenance, are in
``tests/surrogates/test_surrogate_active.py`` and
``tests/surrogates/test_active_regions.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

LimitState = Callable[[NDArray[np.float64]], NDArray[np.float64]]

_SQ2 = math.sqrt(2.0)


def linear(beta: float) -> LimitState:
    """``g = beta - sum(u) / sqrt(n_dim)``: ``P_f = Phi(-beta)`` in any dimension."""
    return lambda u: beta - u.sum(axis=1) / math.sqrt(u.shape[1])


def four_branch(k: float, b: float = 3.0) -> LimitState:
    """The two-dimensional four-branch series system (Waarts 2000; Echard, Gayton &
    Lemaire 2011, Struct. Safety 33:145, example 1, where ``b = 3``): four failure
    regions. Larger ``b`` and ``k`` move them out (smaller POFs); the exact POF is
    :func:`four_branch_pof`."""

    def g(u: NDArray[np.float64]) -> NDArray[np.float64]:
        u1, u2 = u[:, 0], u[:, 1]
        branches = np.column_stack([b + 0.1 * (u1 - u2) ** 2 - (u1 + u2) / _SQ2,
                                    b + 0.1 * (u1 - u2) ** 2 + (u1 + u2) / _SQ2,
                                    (u1 - u2) + k / _SQ2, (u2 - u1) + k / _SQ2])
        return np.asarray(branches.min(axis=1), dtype=np.float64)

    return g


def four_branch_pof(k: float, b: float = 3.0) -> float:
    """Exact POF of :func:`four_branch` by one-dimensional quadrature.

    In the rotated standard-normal coordinates ``w = (u1 + u2)/sqrt 2``,
    ``v = (u1 - u2)/sqrt 2`` the branches fail where ``|w| >= b + 0.2 v^2`` or
    ``|v| >= k/2``, so ``P_f = 2 Phi(-k/2) + int_{-k/2}^{k/2} phi(v) 2 Phi(-(b + 0.2 v^2))
    dv`` (scipy.integrate.quad, relative tolerance 1e-12). For ``b = 3``: 4.4573e-3
    (``k = 6``) and 2.2228e-3 (``k = 7``), within 1.7 standard errors of a 4e7-point
    Monte Carlo (4.4633e-3 +- 0.24 %, 2.2355e-3 +- 0.33 %).
    """
    from scipy import integrate, special

    def f(v: float) -> float:
        return float(math.exp(-0.5 * v * v) / math.sqrt(2 * math.pi)
                     * 2.0 * special.ndtr(-(b + 0.2 * v * v)))

    inner = integrate.quad(f, -k / 2, k / 2, epsabs=0.0, epsrel=1e-12, limit=200)[0]
    return float(2.0 * special.ndtr(-k / 2) + inner)


def series_linear(betas: Sequence[float], directions: NDArray[np.float64]) -> LimitState:
    """Series system of linear branches ``g = min_i (beta_i - a_i . u)`` (``a_i`` the
    columns of ``directions``, normalised): one failure region per branch, its design
    point ``beta_i a_i``. Exact POF: :func:`series_linear_pof`."""
    a = np.asarray(directions, dtype=float)
    a = a / np.linalg.norm(a, axis=0, keepdims=True)
    bet = np.asarray(betas, dtype=float)
    if a.ndim != 2 or a.shape[1] != bet.size:
        raise ValueError("directions must be (n_dim, len(betas))")
    return lambda u: np.asarray(np.min(bet[None, :] - u @ a, axis=1), dtype=np.float64)


def series_linear_pof(betas: Sequence[float], directions: NDArray[np.float64]) -> float:
    """Exact POF of :func:`series_linear`: ``1 - P[a_i . u < beta_i for all i]``.

    Orthogonal directions: ``1 - prod(1 - Phi(-beta_i))`` (computed as
    ``-expm1(sum log1p(-Phi(-beta_i)))``, no cancellation). Otherwise the branch
    margins are jointly normal with correlation ``a_i . a_j``: inclusion-exclusion to
    pairs (``sum Phi(-beta_i) - sum_{i<j} P[both]``, the pair probabilities from
    scipy.stats.multivariate_normal with abseps 1e-14), exact to the triple terms,
    which are below 1e-3 of the result for the systems used here (checked by the
    caller's tolerance)."""
    from scipy import special, stats

    a = np.asarray(directions, dtype=float)
    a = a / np.linalg.norm(a, axis=0, keepdims=True)
    bet = np.asarray(betas, dtype=float)
    corr = a.T @ a
    single = special.ndtr(-bet)
    if np.allclose(corr, np.eye(bet.size), atol=1e-12):
        return float(-np.expm1(np.sum(np.log1p(-single))))
    pairs = 0.0
    for i in range(bet.size):
        for j in range(i + 1, bet.size):
            pairs += float(stats.multivariate_normal.cdf(
                [-bet[i], -bet[j]], mean=[0.0, 0.0],
                cov=[[1.0, corr[i, j]], [corr[i, j], 1.0]], abseps=1e-14, releps=1e-10))
    return float(single.sum() - pairs)


def parabolic(b: float = 4.0, kappa: float = 0.25) -> LimitState:
    """``g = b - u2 - kappa u1^2`` (strongly curved: FORM gives ``Phi(-b)``);
    ``P_f = int phi(u1) Phi(kappa u1^2 - b) du1``."""
    return lambda u: b - u[:, 1] - kappa * u[:, 0] ** 2
