"""Standard limit states of the structural-reliability literature, for checking
reliability methods (standard-normal inputs ``u`` of shape ``(n, n_dim)``, failure where
``g(u) <= 0``). Used by the tests of :mod:`flutterrisk.surrogates.active` and by
``benchmarks/bench_active.py``; their reference POFs, with provenance, are in
``tests/surrogates/test_surrogate_active.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

LimitState = Callable[[NDArray[np.float64]], NDArray[np.float64]]

_SQ2 = math.sqrt(2.0)


def linear(beta: float) -> LimitState:
    """``g = beta - sum(u) / sqrt(n_dim)``: ``P_f = Phi(-beta)`` in any dimension."""
    return lambda u: beta - u.sum(axis=1) / math.sqrt(u.shape[1])


def four_branch(k: float) -> LimitState:
    """The two-dimensional four-branch series system (Waarts 2000; Echard, Gayton &
    Lemaire 2011, Struct. Safety 33:145, example 1): four failure regions."""

    def g(u: NDArray[np.float64]) -> NDArray[np.float64]:
        u1, u2 = u[:, 0], u[:, 1]
        branches = np.column_stack([3 + 0.1 * (u1 - u2) ** 2 - (u1 + u2) / _SQ2,
                                    3 + 0.1 * (u1 - u2) ** 2 + (u1 + u2) / _SQ2,
                                    (u1 - u2) + k / _SQ2, (u2 - u1) + k / _SQ2])
        return np.asarray(branches.min(axis=1), dtype=np.float64)

    return g


def parabolic(b: float = 4.0, kappa: float = 0.25) -> LimitState:
    """``g = b - u2 - kappa u1^2`` (strongly curved: FORM gives ``Phi(-b)``);
    ``P_f = int phi(u1) Phi(kappa u1^2 - b) du1``."""
    return lambda u: b - u[:, 1] - kappa * u[:, 0] ** 2
