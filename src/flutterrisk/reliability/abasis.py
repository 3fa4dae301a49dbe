"""A-basis stiffness allowable of a Weibull-distributed modulus (METHOD.md sec. 5).

The A-basis value is the 1st percentile of the population with 95 % confidence.
Two ways to compute the ratio ``A / mean`` for a Weibull modulus with a given COV:

``n=None`` (default): the population 1st percentile itself (the limit of the
    tolerance bound for a very large test sample, i.e. perfect knowledge of the
    distribution). For COV 8 % this gives 0.768: the METHOD.md figure "about 0.77".
``n`` given: the one-sided (p, confidence) lower tolerance bound from a sample of
    ``n`` coupons, by the exact pivotal method for the Weibull distribution
    (Thoman, Bain & Antle 1970): in log space the Weibull is a smallest-extreme-value
    location-scale family, so ``T = (u_hat - y_p) / b_hat`` (maximum-likelihood
    estimates) is pivotal; its ``confidence`` quantile ``t`` is found by Monte Carlo
    and the bound is ``exp(u_hat - t b_hat)``. The reported ratio is that bound
    evaluated at the true parameters (the A-basis of a typical sample). It is below
    the population percentile and tends to it as ``n`` grows.

Designing to the allowable lowers stiffness to ``r`` of the mean; flutter speed
scales about as the square root of stiffness, so the extra margin is ``r**-0.5``
(1.14 for r = 0.77: "roughly 15 %").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, special

from flutterrisk.checks import positive, positive_int, probability
from flutterrisk.errors import InputError

__all__ = [
    "ABasisResult",
    "abasis_ratio",
    "weibull_cov",
    "weibull_percentile_ratio",
    "weibull_shape_from_cov",
    "weibull_tolerance_factor",
]


def weibull_cov(shape: float) -> float:
    """COV of a Weibull distribution with shape ``k``: ``sqrt(G(1+2/k)/G(1+1/k)^2 - 1)``.

    Parameters
    ----------
    shape : float
        ``k`` > 0.

    Returns
    -------
    float
        The coefficient of variation.
    """
    k = positive("shape", shape)
    lg1 = special.gammaln(1 + 1 / k)
    lg2 = special.gammaln(1 + 2 / k)
    return math.sqrt(math.expm1(lg2 - 2 * lg1))


def weibull_shape_from_cov(cov: float) -> float:
    """Weibull shape ``k`` whose COV equals ``cov`` (0 < cov < ~5).

    Parameters
    ----------
    cov : float
        Coefficient of variation (fraction).

    Returns
    -------
    float
        ``k``.
    """
    cov = positive("cov", cov)
    f = lambda lk: weibull_cov(math.exp(lk)) - cov  # noqa: E731
    lo, hi = math.log(0.1), math.log(1e4)
    if not f(lo) > 0 > f(hi):
        raise InputError(f"cov={cov} outside the range of Weibull COVs handled (1e-4 .. 15)")
    return math.exp(optimize.brentq(f, lo, hi, xtol=1e-14))


def weibull_percentile_ratio(cov: float, p: float = 0.01) -> float:
    """Population ``p``-quantile over mean of a Weibull with the given COV.

    Parameters
    ----------
    cov : float
        Coefficient of variation (fraction, > 0).
    p : float
        The quantile.

    Returns
    -------
    float
        ``x_p / mean``.
    """
    p = probability("p", p)
    k = weibull_shape_from_cov(cov)
    return math.exp(math.log(-math.log1p(-p)) / k - special.gammaln(1 + 1 / k))


def _sev_mle(y: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Vectorised maximum-likelihood (u, b) of the smallest-extreme-value law per row of y.

    Log-Weibull data ``y = ln x``: ``b = 1/k`` solves
    ``b = sum(y e^{y/b}) / sum(e^{y/b}) - mean(y)``; then ``u = b ln mean(e^{y/b})``.
    Solved by bisection (the residual is monotone in b).
    """
    ybar = y.mean(axis=1, keepdims=True)
    d = y - ybar
    sd = d.std(axis=1, keepdims=True)
    lo = 1e-3 * sd
    hi = 10.0 * sd

    def resid(b: NDArray[np.float64]) -> NDArray[np.float64]:
        w = d / b
        w = np.exp(w - w.max(axis=1, keepdims=True))
        return np.sum(d * w, axis=1, keepdims=True) / np.sum(w, axis=1, keepdims=True) - b

    for _ in range(80):
        mid = 0.5 * (lo + hi)
        pos = resid(mid) > 0
        lo = np.where(pos, mid, lo)
        hi = np.where(pos, hi, mid)
    b = 0.5 * (lo + hi)
    w = d / b
    wm = w.max(axis=1, keepdims=True)
    u = ybar + b * (wm + np.log(np.mean(np.exp(w - wm), axis=1, keepdims=True)))
    return u[:, 0], b[:, 0]


def weibull_tolerance_factor(
    n: int,
    p: float = 0.01,
    confidence: float = 0.95,
    n_sim: int = 20_000,
    rng: np.random.Generator | int | None = 0,
) -> float:
    """The pivotal quantile ``t``: ``P((u_hat - y_p)/b_hat <= t) = confidence`` for sample size n.

    Simulated from the standard smallest-extreme-value law (u = 0, b = 1), for which
    ``y_p = ln(-ln(1 - p))``.

    Parameters
    ----------
    n : int
        Sample size (coupons).
    p, confidence : float
        Percentile and confidence.
    n_sim : int
        Monte Carlo size.
    rng : Generator or int
        Randomness of the simulation.

    Returns
    -------
    float
        ``t``.
    """
    n = positive_int("n", n)
    if n < 3:
        raise InputError(f"n must be >= 3 for a Weibull tolerance bound, got {n}")
    p = probability("p", p)
    confidence = probability("confidence", confidence)
    n_sim = positive_int("n_sim", n_sim)
    gen = np.random.default_rng(rng)
    y = np.log(gen.standard_exponential((n_sim, n)))  # ln of a unit Weibull(k=1)
    u, b = _sev_mle(y)
    wp = math.log(-math.log1p(-p))
    return float(np.quantile((u - wp) / b, confidence))


@dataclass(frozen=True)
class ABasisResult:
    """A-basis ratio of a Weibull modulus.

    Attributes
    ----------
    ratio : float
        A-basis value / mean modulus.
    population_ratio : float
        Population ``p``-quantile / mean (the ``n -> infinity`` limit).
    shape : float
        Weibull shape ``k`` for the COV.
    cov : float
    n : int or None
        Sample size of the tolerance bound (None: population percentile).
    method : str
    flutter_margin : float
        ``ratio**-0.5``: extra flutter-speed margin from designing to the allowable.
    """

    ratio: float
    population_ratio: float
    shape: float
    cov: float
    n: int | None
    method: str
    flutter_margin: float


def abasis_ratio(
    cov: float,
    n: int | None = None,
    p: float = 0.01,
    confidence: float = 0.95,
    n_sim: int = 20_000,
    rng: np.random.Generator | int | None = 0,
) -> ABasisResult:
    """A-basis (1st percentile, 95 % confidence) over mean of a Weibull modulus.

    Parameters
    ----------
    cov : float
        Coefficient of variation of the modulus (fraction, > 0).
    n : int, optional
        Number of test coupons; None for the population percentile (see module doc).
    p, confidence : float
        Percentile (0.01) and confidence (0.95).
    n_sim : int
        Monte Carlo size for the pivotal quantile.
    rng : Generator or int
        Randomness of the pivotal simulation.

    Returns
    -------
    ABasisResult
        The A-basis ratio and how it was obtained.
    """
    k = weibull_shape_from_cov(cov)
    pop = weibull_percentile_ratio(cov, p)
    if n is None:
        r, method = pop, "population percentile (n -> infinity)"
    else:
        t = weibull_tolerance_factor(n, p, confidence, n_sim, rng)
        # bound exp(u - t b) at the true (u, b) = (ln lambda, 1/k), over the mean
        r = math.exp(-t / k - special.gammaln(1 + 1 / k))
        method = f"Weibull pivotal tolerance bound, n={n}, confidence={confidence:g}"
    return ABasisResult(r, pop, k, float(cov), n, method, r**-0.5)
