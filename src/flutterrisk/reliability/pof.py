"""Probability of flutter failure of a pristine fleet: [E9] and [E10].

[E9]  ``P_f = 1 - int F_Va(m x) f_X(x) dx = int (1 - F_Va(m x)) f_X(x) dx``

is evaluated in the second form (no ``1 - (1 - tiny)`` cancellation) by adaptive
quadrature on the log-integrand scaled by its maximum, so probabilities far below
1e-12 keep their relative precision; by Monte Carlo with a stated standard error;
and [E10] averaged over a population of aircraft flutter speeds.

Speeds: ``X`` in units of the design flutter speed ``V_DFS = m V_D``; the airspeed
distribution is in units of ``V_D`` (``m X`` is the flutter speed over ``V_D``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate, special

from flutterrisk.checks import finite_array, positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import DEFAULT_MARGIN, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.distributions import FlutterSpeedDistribution

# DEFAULT_MARGIN (1.15, FAR 25.629 ``V_DFS = 1.15 V_D``) is defined in airspeed.py and
# re-exported here as the public name ``flutterrisk.reliability.pof.DEFAULT_MARGIN``.


@dataclass(frozen=True)
class PofResult:
    """A probability of failure with its error estimate.

    Attributes
    ----------
    value : float
        The probability of flutter failure.
    error : float
        Absolute error estimate: quadrature error bound, or the Monte Carlo
        standard error (one sigma).
    method : str
        ``"quadrature"``, ``"exact-sum"``, ``"mc-indicator"`` or ``"mc-conditional"``.
    log_value : float
        ``ln value`` (finite even when ``value`` underflows).
    n : int or None
        Monte Carlo sample size.
    """

    value: float
    error: float
    method: str
    log_value: float
    n: int | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return {
            "value": self.value,
            "error": self.error,
            "method": self.method,
            "log_value": self.log_value,
            "n": self.n,
        }


def pof_aircraft(
    x: ArrayLike, airspeed: Any = FLAPS_RETRACTED, margin: float = DEFAULT_MARGIN
) -> NDArray[np.float64] | float:
    """[E10]: ``P_F(X) = 1 - exp(-exp(-(m X - mu)/beta))`` for each flutter speed ``X``.

    Computed as ``-expm1(logcdf)``: correct down to the smallest positive floats.

    Parameters
    ----------
    x : array_like
        Flutter speeds ``X`` [units of ``V_DFS``].
    airspeed : object
        Life-maximum airspeed with ``sf`` (:class:`Gumbel` for [E10] itself) [units of
        ``V_D``].
    margin : float
        ``m``: ``V_DFS / V_D``.

    Returns
    -------
    numpy.ndarray or float
        ``P_F`` per flutter speed (a float for a scalar ``x``).
    """
    m = positive("margin", margin)
    xx = np.asarray(x, dtype=float)
    return airspeed.sf(m * xx)


def log_pof_aircraft(
    x: ArrayLike, airspeed: Any = FLAPS_RETRACTED, margin: float = DEFAULT_MARGIN
) -> NDArray[np.float64] | float:
    """``ln P_F(X)`` of [E10], finite far below the float range of ``P_F`` itself.

    Parameters
    ----------
    x : array_like
        Flutter speeds ``X`` [units of ``V_DFS``].
    airspeed : object
        Life-maximum airspeed with ``logsf`` (:class:`Gumbel`) [units of ``V_D``].
    margin : float
        ``m``: ``V_DFS / V_D``.

    Returns
    -------
    numpy.ndarray or float
        ``ln P_F`` per flutter speed (a float for a scalar ``x``).
    """
    m = positive("margin", margin)
    return airspeed.logsf(m * np.asarray(x, dtype=float))


def pof_population(
    x: ArrayLike, airspeed: Any = FLAPS_RETRACTED, margin: float = DEFAULT_MARGIN
) -> float:
    """Fleet POF: [E10] averaged over a population of flutter speeds (any shape).

    The mean is formed with log-sum-exp so that a population of tiny POFs keeps
    its precision.

    Parameters
    ----------
    x : array_like
        The population's flutter speeds [units of ``V_DFS``].
    airspeed : object
        Life-maximum airspeed (:class:`Gumbel`) [units of ``V_D``].
    margin : float
        ``m``: ``V_DFS / V_D``.

    Returns
    -------
    float
        The mean of ``P_F`` over the population.
    """
    xx = finite_array("x", np.ravel(np.asarray(x, dtype=float)))
    lp = np.asarray(log_pof_aircraft(xx, airspeed, margin))
    return float(np.exp(special.logsumexp(lp) - math.log(xx.size)))


def _eval_log(logf: Any, x: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(all="ignore"):
        vals = np.asarray(logf(x), dtype=float)
    return np.where(np.isnan(vals), -np.inf, vals)


# Gauss-Kronrod 7/15 nodes and weights (QUADPACK qk15), positive half, 0 last.
_XGK = np.array([
    0.991455371120812639206854697526329, 0.949107912342758524526189684047851,
    0.864864423359769072789712788640926, 0.741531185599394439863864773280788,
    0.586087235467691130294144845693013, 0.405845151377397166906606412076961,
    0.207784955007898467600689403773245, 0.0,
])
_WGK = np.array([
    0.022935322010529224963732008058970, 0.063092092629978553290700663189204,
    0.104790010322250183839876322541518, 0.140653259715525918745189590510238,
    0.169004726639267902826583426598550, 0.190350578064785409913256402421014,
    0.204432940075298892414161999234649, 0.209482141084727828012999174891714,
])
_WG = np.array([
    0.129484966168869693270611432679082, 0.279705391489276667901467771423780,
    0.381830050505118944950369775488975, 0.417959183673469387755102040816327,
])
#: full 15-point rule on [-1, 1]
GK_NODES = np.concatenate([-_XGK[:-1], _XGK[::-1]])
GK_WEIGHTS = np.concatenate([_WGK[:-1], _WGK[::-1]])
#: the embedded 7-point Gauss rule uses the odd-indexed nodes of GK_NODES
G_WEIGHTS = np.concatenate([_WG[:-1], _WG[::-1]])


def gauss_kronrod_adaptive(
    func: Any, edges: ArrayLike, rtol: float = 1e-9, atol: float = 0.0,
    max_intervals: int = 200_000,
) -> tuple[float, float]:
    """Vectorised globally adaptive Gauss-Kronrod (7/15) quadrature.

    All intervals of one refinement pass are evaluated in a single call of ``func``
    (an array in, an array out), so Python overhead does not scale with the number
    of function evaluations. Intervals whose Kronrod-Gauss difference exceeds their
    share of the tolerance are bisected until ``sum(err) <= max(atol, rtol |I|)``.

    Parameters
    ----------
    func : callable
        Vectorised integrand (non-finite values count as 0).
    edges : array_like
        Sorted initial breakpoints (at least 2): the integration range and the points
        where the integrand has features.
    rtol, atol : float
        Relative and absolute tolerances.
    max_intervals : int
        Most intervals before it stops refining (the error estimate then says so).

    Returns
    -------
    value, error : float
        The integral and the sum of the interval error estimates ``|K15 - G7|``.
    """
    e = np.unique(np.asarray(edges, dtype=float))
    if e.size < 2:
        return 0.0, 0.0
    a, b = e[:-1], e[1:]
    length = e[-1] - e[0]
    done_val, done_err = 0.0, 0.0
    while True:
        c, h = 0.5 * (a + b), 0.5 * (b - a)
        x = c[:, None] + h[:, None] * GK_NODES[None, :]
        with np.errstate(all="ignore"):
            f = np.asarray(func(x.ravel()), dtype=float).reshape(x.shape)
        f = np.where(np.isfinite(f), f, 0.0)
        k = h * (f @ GK_WEIGHTS)
        g = h * (f[:, 1::2] @ G_WEIGHTS)
        err = np.abs(k - g)
        total = done_val + float(k.sum())
        tol = max(atol, rtol * abs(total))
        if done_err + float(err.sum()) <= tol or a.size * 2 > max_intervals:
            return total, done_err + float(err.sum())
        split = err > tol * (2 * h) / length
        if not split.any():
            split = err >= err.max()
        done_val += float(k[~split].sum())
        done_err += float(err[~split].sum())
        a, b, c = a[split], b[split], c[split]
        a, b = np.concatenate([a, c]), np.concatenate([c, b])


def _scaled_quad(
    logf: Any, lo: float, hi: float, features: NDArray[np.float64], rtol: float,
    engine: str = "gk",
) -> tuple[float, float, float]:
    """``int exp(logf)`` over [lo, hi]: value, absolute error and log value."""
    feats = features[(features > lo) & (features < hi)]
    grid = np.unique(np.concatenate([np.linspace(lo, hi, 4001), feats]))
    vals = _eval_log(logf, grid)
    k = int(np.argmax(vals))
    if not np.isfinite(vals[k]):
        return 0.0, 0.0, -math.inf
    # refine between the neighbours of the coarse maximum (narrow peaks)
    fine = np.linspace(grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)], 401)
    grid = np.unique(np.concatenate([grid, fine]))
    vals = _eval_log(logf, grid)
    k = int(np.argmax(vals))
    lmax = float(vals[k])
    keep = np.nonzero(vals > lmax - 80.0)[0]
    a = float(grid[max(keep[0] - 1, 0)])
    b = float(grid[min(keep[-1] + 1, grid.size - 1)])
    pts = np.concatenate([[grid[k]], feats])
    pts = np.unique(pts[(pts > a) & (pts < b)])

    if engine == "gk":
        # start from 64 panels plus the feature points: no feature narrower than the
        # panel can be stepped over
        edges = np.concatenate([np.linspace(a, b, 65), pts])
        val, err = gauss_kronrod_adaptive(
            lambda x: np.exp(_eval_log(logf, x) - lmax), edges, rtol=rtol
        )
    elif engine == "scipy":

        def integrand(x: float) -> float:
            v = float(_eval_log(logf, np.array([x]))[0]) - lmax
            return math.exp(v) if np.isfinite(v) else 0.0

        val, err = integrate.quad(
            integrand, a, b, points=list(pts) if pts.size else None, limit=500,
            epsabs=0.0, epsrel=rtol,
        )
    else:
        raise InputError(f"engine must be 'gk' or 'scipy', got {engine!r}")
    if val <= 0:
        return 0.0, 0.0, -math.inf
    scale = math.exp(lmax) if lmax < 700 else math.inf
    return val * scale, err * scale, lmax + math.log(val)


def pof_quadrature(
    dist: FlutterSpeedDistribution,
    airspeed: Any = FLAPS_RETRACTED,
    margin: float = DEFAULT_MARGIN,
    rtol: float = 1e-9,
    engine: str = "gk",
) -> PofResult:
    """[E9] by adaptive quadrature, for any flutter-speed distribution.

    With a density: ``int sf_Va(m x) f_X(x) dx``; with only a CDF (integration by
    parts): ``int F_X(z/m) f_Va(z) dz`` (needs ``airspeed.logpdf``); a raw empirical
    distribution gives the exact sample mean of [E10].

    The integrand is handled as ``exp(L(x) - L_max)``: its maximum and the interval
    where it exceeds ``e^-80`` of it are located on a grid that includes the
    distribution's breakpoints and the Gumbel mode ``mu/m``; that interval, split at
    those points, is integrated by vectorised adaptive Gauss-Kronrod
    (:func:`gauss_kronrod_adaptive`, ``engine="gk"``) or by ``scipy.integrate.quad``
    with the same breakpoints (``engine="scipy"``, slower: one Python call per node).

    Parameters
    ----------
    dist : FlutterSpeedDistribution
        Flutter speed ``X`` in units of ``V_DFS``.
    airspeed : Gumbel or ExceedanceLifeDistribution
        Life-maximum airspeed (units of ``V_D``).
    margin : float
        ``m``: ``V_DFS / V_D``.
    rtol : float
        Relative tolerance of the quadrature.
    engine : {"gk", "scipy"}
        Quadrature engine.

    Returns
    -------
    PofResult
        The POF, its quadrature error bound and the method.
    """
    m = positive("margin", margin)
    exact = dist.expect(lambda x: np.asarray(airspeed.sf(m * x)))
    if exact is not None:
        lv = float(
            special.logsumexp(np.asarray(airspeed.logsf(m * dist.samples)))  # type: ignore[attr-defined]
            - math.log(dist.samples.size)  # type: ignore[attr-defined]
        )
        return PofResult(exact, 4 * np.finfo(float).eps * exact, "exact-sum", lv)
    lo, hi = dist._bracket()
    mode = float(getattr(airspeed, "mu", 1.0))
    beta = float(getattr(airspeed, "beta", 0.01))
    gum_feats = (mode + beta * np.linspace(-10.0, 40.0, 201)) / m
    if dist.has_density:

        def logf(x: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.asarray(airspeed.logsf(m * x)) + np.asarray(dist.logpdf(x))

        feats = np.concatenate([dist.breakpoints(), gum_feats])
        lo = min(lo, float(gum_feats.min()))
        hi = max(hi, float(gum_feats.max()))
        val, err, lv = _scaled_quad(logf, lo, hi, feats, rtol, engine)
    else:
        if not hasattr(airspeed, "logpdf"):
            raise InputError("airspeed needs a density (logpdf) for a CDF-only distribution")

        def logf_cdf(z: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.asarray(dist.logcdf(z / m)) + np.asarray(airspeed.logpdf(z))

        feats = np.concatenate([m * dist.breakpoints(), m * gum_feats])
        val, err, lv = _scaled_quad(logf_cdf, m * lo, m * hi, feats, rtol, engine)
    return PofResult(float(val), float(err), "quadrature", float(lv))


def pof_monte_carlo(
    dist: FlutterSpeedDistribution,
    n: int,
    rng: np.random.Generator,
    airspeed: Any = FLAPS_RETRACTED,
    margin: float = DEFAULT_MARGIN,
    method: Literal["indicator", "conditional"] = "indicator",
) -> PofResult:
    """[E9] by Monte Carlo with its standard error.

    ``"indicator"``: draw ``X`` and the life-maximum airspeed ``V_a`` and count
    ``V_a > m X`` (the literal estimator of METHOD.md); standard error
    ``sqrt(p(1-p)/n)``. ``"conditional"`` (Rao-Blackwellised): the mean of
    ``P_F(X_i)`` [E10] over draws of ``X``, standard error ``s/sqrt(n)``;
    unbiased with a far smaller variance for small POF.

    Parameters
    ----------
    dist : FlutterSpeedDistribution
        Flutter speed ``X`` [units of ``V_DFS``], with ``sample``.
    n : int
        Draws.
    rng : numpy.random.Generator
        The random stream.
    airspeed : Gumbel or ExceedanceLifeDistribution
        Life-maximum airspeed [units of ``V_D``].
    margin : float
        ``m``: ``V_DFS / V_D``.
    method : {"indicator", "conditional"}
        The estimator.

    Returns
    -------
    PofResult
        The POF, its standard error, the method and ``n``.
    """
    n = positive_int("n", n)
    m = positive("margin", margin)
    x = dist.sample(n, rng)
    if method == "indicator":
        if not hasattr(airspeed, "sample"):
            raise InputError("airspeed must provide sample(n, rng) for the indicator estimator")
        va = airspeed.sample(n, rng)
        p = float(np.mean(va > m * x))
        se = math.sqrt(p * (1.0 - p) / n)
        return PofResult(p, se, "mc-indicator", math.log(p) if p > 0 else -math.inf, n)
    if method == "conditional":
        g = np.asarray(airspeed.sf(m * x))
        p = float(np.mean(g))
        se = float(np.std(g, ddof=1) / math.sqrt(n)) if n > 1 else math.inf
        lv = float(special.logsumexp(np.asarray(airspeed.logsf(m * x))) - math.log(n))
        return PofResult(p, se, "mc-conditional", lv, n)
    raise InputError(f"method must be 'indicator' or 'conditional', got {method!r}")


__all__ = [
    "DEFAULT_MARGIN",
    "Gumbel",
    "PofResult",
    "gauss_kronrod_adaptive",
    "log_pof_aircraft",
    "pof_aircraft",
    "pof_monte_carlo",
    "pof_population",
    "pof_quadrature",
]
