"""Brute-force grid posterior of the systemic ratio ``Y`` of one fleet.

Fixed hyperparameters (the METHOD.md model): ``Y ~ N(y_mean, y_std)``,
``X | Y ~ N(Y, (COV Y)^2)``, measured tests ``X_m ~ N(X, (e X)^2)``, censored tests
``P(X_m > V)``, and records ``r ~ N(Y, sd_r)``; a test on redesign ``d`` observes
``F_d X`` (the fleet's cumulative redesign factor), and the POF is that of the fleet's
latest (certified) design, ``Y F_last``. Each tested aircraft's ``X`` is
integrated out on a fine standard-normal grid, then the posterior of ``Y`` is
normalised on a fine ``Y`` grid: an independent check of the NUTS posterior of
:func:`flutterrisk.bayes.model.build_fleet_model` (``learn=False``) and a fast exact
answer for single-fleet questions.

The fleet POF is the quadrature of ``P(Y) = E_{X|Y}[P_F(X)]`` [E10] against the prior or
the posterior density of ``Y`` (issue 22: the headline wherever the model allows it). The
X population is pluggable (:class:`XPopulation`): :class:`NormalX` is METHOD.md's
``X | Y ~ N(Y, (COV Y)^2)`` (the exact trapezoid of :mod:`flutterrisk.bayes.pof_expr`);
:class:`DistributionX` takes any :class:`~flutterrisk.reliability.distributions.
FlutterSpeedDistribution` of ``U = X / Y`` (with a density, or only a CDF of ``V``, e.g.
a surrogate's predictive population), ``X = Y U``.
"""

from __future__ import annotations

import functools
import math
from collections import defaultdict
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.bayes.data import FleetData
from flutterrisk.bayes.pof_expr import log_fleet_pof_np, log_pof_aircraft_np
from flutterrisk.checks import positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.distributions import FlutterSpeedDistribution, Scaled
from flutterrisk.reliability.gridlaw import GridLaw
from flutterrisk.reliability.pof import DEFAULT_MARGIN, pof_quadrature

__all__ = [
    "DistributionX",
    "GridPosterior",
    "NormalX",
    "QuadraturePof",
    "TabulatedX",
    "XPopulation",
    "grid_posterior",
    "log_cell_pof",
    "prior_pof_quadrature",
]


_T = np.linspace(-9.0, 9.0, 601)
_LOGW_T = -0.5 * _T**2 - special.logsumexp(-0.5 * _T**2)


@runtime_checkable
class XPopulation(Protocol):
    """The individual aircraft's flutter speed ``X`` of a fleet with systemic ratio ``Y``.

    ``name`` says which it is in the job's summary (``x_population``: ``"normal"``,
    ``"surrogate"``, ``"runs_kde"``); ``log_pof`` is ``ln E_{X|Y}[P_F(X)]`` of [E10] for an
    array of ``Y`` (units of ``V_DFS``), exact in ``X``.
    """

    @property
    def name(self) -> str:
        """Label of the population in summaries."""
        ...

    def log_pof(self, y: ArrayLike, airspeed: Gumbel, margin: float) -> NDArray[np.float64]:
        """``ln P(Y)`` for each ``Y``."""
        ...


@dataclass(frozen=True)
class NormalX:
    """METHOD.md sec. 4: ``X | Y ~ N(Y, (COV_X Y)^2)``.

    Parameters
    ----------
    cov_x : float
        Coefficient of variation of ``X | Y`` (fraction).
    name : str
        Label in results (``x_population``).
    """

    cov_x: float
    name: str = "normal"

    def __post_init__(self) -> None:
        positive("cov_x", self.cov_x)

    def log_pof(self, y: ArrayLike, airspeed: Gumbel, margin: float) -> NDArray[np.float64]:
        """The trapezoid of :func:`flutterrisk.bayes.pof_expr.log_fleet_pof_np`."""
        return np.asarray(log_fleet_pof_np(y, self.cov_x, airspeed, margin), dtype=float)


@dataclass(frozen=True)
class DistributionX:
    """``X = Y U``, ``U`` any flutter-speed distribution normalised to the fleet's mean.

    ``P(Y)`` is [E9] of ``Y U`` by :func:`flutterrisk.reliability.pof.pof_quadrature`
    (adaptive Gauss-Kronrod on the log-scaled integrand; a CDF-only ``U`` is integrated by
    parts against the airspeed density). For many ``Y`` at once, ``ln P`` is computed at
    ``n_nodes`` Chebyshev points of their range and interpolated by the barycentric
    Chebyshev interpolant (``ln P(Y)`` is smooth in ``Y``; the interpolation error is
    checked against :class:`NormalX` in tests/bayes/test_pof_quadrature.py).

    Parameters
    ----------
    u : FlutterSpeedDistribution
        Distribution of ``X / Y`` (mean 1 for ``Y`` to be the fleet's mean ratio).
    name : str
        Label in summaries (``"surrogate"``, ``"runs_kde"``, ...).
    n_nodes : int
        Chebyshev nodes of the interpolant (used when more ``Y`` values are asked).
    rtol : float
        Relative tolerance of each quadrature.
    """

    u: FlutterSpeedDistribution
    name: str = "distribution"
    n_nodes: int = 128
    rtol: float = 1e-10

    def __post_init__(self) -> None:
        if not isinstance(self.u, FlutterSpeedDistribution):
            raise InputError(f"DistributionX.u must be a FlutterSpeedDistribution, got "
                             f"{type(self.u).__name__}")
        positive_int("n_nodes", self.n_nodes)

    def _direct(self, y: NDArray[np.float64], airspeed: Gumbel, margin: float
                ) -> NDArray[np.float64]:
        return np.array([pof_quadrature(Scaled(self.u, float(v)), airspeed, margin,
                                        rtol=self.rtol).log_value for v in y])

    def log_pof(self, y: ArrayLike, airspeed: Gumbel, margin: float) -> NDArray[np.float64]:
        """``ln P(Y)``: direct quadrature, or the Chebyshev interpolant of it."""
        from scipy.interpolate import BarycentricInterpolator

        yy = np.asarray(y, dtype=float)
        flat = yy.ravel()
        if flat.size and np.any(~np.isfinite(flat) | (flat <= 0)):
            raise InputError("Y must be finite and > 0 for the fleet POF")
        if flat.size <= self.n_nodes or np.ptp(flat) == 0:
            return self._direct(flat, airspeed, margin).reshape(yy.shape)
        a, b = float(flat.min()), float(flat.max())
        k = np.arange(self.n_nodes)
        nodes = 0.5 * (a + b) + 0.5 * (b - a) * np.cos(np.pi * (k + 0.5) / self.n_nodes)
        interp = BarycentricInterpolator(nodes, self._direct(nodes, airspeed, margin))
        return np.asarray(interp(flat), dtype=float).reshape(yy.shape)


@dataclass(frozen=True)
class TabulatedX:
    """``X = Y U`` with ``U`` a tabulated law (:class:`~flutterrisk.reliability.gridlaw.
    GridLaw`), e.g. the surrogate's predictive population
    (:func:`flutterrisk.surrogates.population.surrogate_population`).

    ``P(Y) = E_U[P_F(Y U)]`` [E10] by the midpoint rule on the law's cells (uniform density
    inside each), for all ``Y`` at once; the tested aircraft's flight-test likelihood
    integrates ``X = Y U`` over the same cells (:meth:`quadrature_nodes`). Exact for the
    tabulated law up to the midpoint rule, whose error is ``(du / w)^2 / 24`` relative for
    a cell width ``du`` against the integrand's scale ``w`` (the Gumbel's
    ``beta / (m Y)``: 3.7e-3 at the demo's ``m Y``, against ``du`` ~1e-4).

    Parameters
    ----------
    law : GridLaw
        Law of ``U`` (mean 1 for ``Y`` to be the fleet's mean ratio).
    name : str
        Label in summaries.
    tail_cut : float, optional
        ``U`` of the lowest training run: :meth:`log_pof` with ``below=tail_cut`` gives the
        part of the POF from ``U`` below it (resting on the surrogate's noise model rather
        than on runs).
    n_nodes : int
        Chebyshev nodes of the ``ln P(Y)`` interpolant when more ``Y`` are asked (as
        :class:`DistributionX`; checked against the direct sum in
        tests/bayes/test_surrogate_population_grid.py).
    """

    law: GridLaw
    name: str = "surrogate"
    tail_cut: float | None = None
    n_nodes: int = 256

    def __post_init__(self) -> None:
        if not isinstance(self.law, GridLaw):
            raise InputError(f"TabulatedX.law must be a GridLaw, got {type(self.law).__name__}")

    def log_pof(self, y: ArrayLike, airspeed: Gumbel, margin: float,
                below: float | None = None) -> NDArray[np.float64]:
        """``ln P(Y)`` for each ``Y`` (``below``: only the cells with ``U < below``)."""
        yy = np.asarray(y, dtype=float)
        flat = yy.ravel()
        if flat.size and np.any(~np.isfinite(flat) | (flat <= 0)):
            raise InputError("Y must be finite and > 0 for the fleet POF")
        u = self.law.midpoints
        lp = self.law.log_prob
        if below is not None:
            keep = u < below
            u, lp = u[keep], lp[keep]
        if not u.size:
            return np.full(yy.shape, -np.inf)

        def direct(v: NDArray[np.float64]) -> NDArray[np.float64]:
            out = np.empty(v.size)
            step = max(1, 4_000_000 // u.size)
            for s in range(0, v.size, step):
                x = v[s:s + step, None] * u[None, :]
                out[s:s + step] = special.logsumexp(
                    lp[None, :] + log_pof_aircraft_np(x, airspeed, margin), axis=1)
            return out

        if flat.size <= self.n_nodes or np.ptp(flat) == 0:
            return direct(flat).reshape(yy.shape)
        # ln P(Y) is smooth in Y: the barycentric Chebyshev interpolant of DistributionX
        from scipy.interpolate import BarycentricInterpolator

        a, b = float(flat.min()), float(flat.max())
        k = np.arange(self.n_nodes)
        nodes = 0.5 * (a + b) + 0.5 * (b - a) * np.cos(np.pi * (k + 0.5) / self.n_nodes)
        interp = BarycentricInterpolator(nodes, direct(nodes))
        return np.asarray(interp(flat), dtype=float).reshape(yy.shape)

    def quadrature_nodes(self, floor: float = 60.0) -> tuple[NDArray[np.float64],
                                                             NDArray[np.float64]]:
        """``(u, ln w)``: cell midpoints and log probabilities, the cells within
        ``floor`` nats of the largest (the rest weighs < 1e-26 of the peak each)."""
        lp = self.law.log_prob
        keep = lp > lp.max() - floor
        return self.law.midpoints[keep], lp[keep]


def log_cell_pof(law: GridLaw, y: ArrayLike, log_w: ArrayLike, airspeed: Gumbel,
                 margin: float) -> NDArray[np.float64]:
    """``ln h_j = ln sum_y w(y) P_F(y u_j)`` at the cells ``u_j`` of ``law``: the POF of an
    aircraft with ``U = u_j`` averaged over ``Y`` (``log_w``: log weights of the ``Y`` nodes,
    e.g. the grid posterior's density times ``dy``). The population's POF is
    ``sum_j P(cell j) h_j``; per structural variant, the variance of the population
    (:func:`flutterrisk.surrogates.population.member_log_contributions`).

    Parameters
    ----------
    law : GridLaw
        The population's law of ``U`` (its cells ``u_j``).
    y : array_like
        Nodes of ``Y``.
    log_w : array_like
        Log weights of the nodes.
    airspeed : Gumbel
        Life-maximum airspeed [E7]/[E8].
    margin : float
        ``m`` of [E10].

    Returns
    -------
    numpy.ndarray
        ``ln h_j``, one per cell.
    """
    yy = np.asarray(y, dtype=float).ravel()
    lw = np.asarray(log_w, dtype=float).ravel()
    if yy.shape != lw.shape:
        raise InputError("y and log_w must have the same length")
    u = law.midpoints
    out = np.empty(u.size)
    step = max(1, 4_000_000 // max(yy.size, 1))
    for s in range(0, u.size, step):
        x = yy[:, None] * u[None, s:s + step]
        out[s:s + step] = special.logsumexp(lw[:, None] + log_pof_aircraft_np(x, airspeed,
                                                                              margin), axis=0)
    return out


def _population(x_population: XPopulation | None, cov_x: float) -> XPopulation:
    if x_population is None:
        return NormalX(cov_x)
    if not isinstance(x_population, XPopulation):
        raise InputError(f"x_population must provide name and log_pof(y, airspeed, margin), "
                         f"got {type(x_population).__name__}")
    return x_population


@dataclass(frozen=True)
class QuadraturePof:
    """A fleet POF by quadrature over ``Y``.

    Attributes
    ----------
    value : float
        ``int P(F Y) p(Y) dY`` (prior or posterior density of ``Y``).
    log_value : float
        Its natural logarithm (finite where ``value`` underflows).
    method : str
        How it was computed (for the summary).
    x_population : str
        The :class:`XPopulation`'s name.
    """

    value: float
    log_value: float
    method: str
    x_population: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return {"value": self.value, "log_value": self.log_value, "method": self.method,
                "x_population": self.x_population}


def _y_grid(y_mean: float, y_std: float, n_grid: int) -> NDArray[np.float64]:
    return np.linspace(max(y_mean - 8 * y_std, 1e-3), y_mean + 8 * y_std, n_grid)


def prior_pof_quadrature(
    y_mean: float, y_std: float, x_population: XPopulation,
    airspeed: Gumbel = FLAPS_RETRACTED, margin: float = DEFAULT_MARGIN, n_grid: int = 2001,
) -> QuadraturePof:
    """Fleet POF of an untested fleet: ``int P(Y) N(Y; y_mean, y_std) dY``.

    Trapezoid rule on ``y_mean +- 8 y_std`` (``n_grid`` points; the Normal's mass beyond
    is 1.2e-15 and ``P`` is at most 1), in log space, so a POF far below 1e-300 keeps
    its exponent.

    Parameters
    ----------
    y_mean, y_std : float
        Prior of ``Y`` (units of ``V_DFS``).
    x_population : XPopulation
        ``X | Y``.
    airspeed : Gumbel
        Life-maximum airspeed [E7]/[E8].
    margin : float
        ``m`` of [E10].
    n_grid : int
        Trapezoid points.

    Returns
    -------
    QuadraturePof
        The POF (and its log) of the untested fleet.
    """
    y_std = positive("y_std", y_std)
    n_grid = positive_int("n_grid", n_grid)
    y = _y_grid(y_mean, y_std, n_grid)
    lw = -0.5 * ((y - y_mean) / y_std) ** 2
    lp = x_population.log_pof(y, airspeed, margin)
    lv = float(special.logsumexp(lw + lp) - special.logsumexp(lw))
    return QuadraturePof(math.exp(lv), lv, f"quadrature: prior N({y_mean:.4g}, {y_std:.4g}) "
                         f"of Y x {x_population.name} X population, {n_grid}-point "
                         f"trapezoid over +-8 sd", x_population.name)


@functools.lru_cache(maxsize=256)
def _prior_mean_pof(
    y_mean: float, y_std: float, cov_x: float, margin: float, mu: float, beta: float,
    n_grid: int,
) -> float:
    """:func:`prior_pof_quadrature` of the Normal X population (cached: the grid and the
    job ask for it once per case)."""
    return prior_pof_quadrature(y_mean, y_std, NormalX(cov_x), Gumbel(mu, beta), margin,
                                n_grid).value


@dataclass(frozen=True)
class GridPosterior:
    """Posterior of ``Y`` on a grid and the posterior POF.

    Attributes
    ----------
    y : ndarray
        Grid of ``Y``.
    density : ndarray
        Normalised posterior density on the grid.
    mean, sd : float
        Posterior mean and standard deviation of ``Y`` (design 0).
    pof : dict
        Per airspeed case: posterior mean (``mean``, ``log_mean``), median and
        equal-tailed interval of the fleet POF ``P(F_last Y)`` of the certified design;
        the prior mean POF (analysis only, design 0); ``method`` and ``x_population``.
    factor : float
        ``F_last``, the cumulative redesign factor of the certified design (1: none).
    """

    y: NDArray[np.float64]
    density: NDArray[np.float64]
    mean: float
    sd: float
    pof: dict[str, dict[str, Any]]
    factor: float = 1.0

    def quantile(self, q: float) -> float:
        """Posterior quantile of ``Y``."""
        dy = self.y[1] - self.y[0]
        cdf = (np.cumsum(self.density) - 0.5 * self.density) * dy  # midpoint rule
        return float(np.interp(q, cdf / cdf[-1], self.y))


def grid_posterior(
    data: FleetData,
    fleet: int = 0,
    y_mean: float = 0.9,
    y_std: float = 0.09,
    cov_x: float = 0.04,
    margin: float = DEFAULT_MARGIN,
    flaps_retracted: Gumbel = FLAPS_RETRACTED,
    flaps_extended: Gumbel = FLAPS_EXTENDED,
    n_grid: int = 2001,
    ci: float = 0.90,
    x_population: XPopulation | None = None,
) -> GridPosterior:
    """Grid posterior of ``Y`` of ``fleet`` from that fleet's tests and records, and the
    posterior (and prior) fleet POF by quadrature over it.

    Parameters
    ----------
    data : FleetData
        Observations (only those of ``fleet`` are used).
    fleet : int
        Fleet index.
    y_mean, y_std, cov_x : float
        Fixed prior (no hyperpriors).
    margin, flaps_retracted, flaps_extended
        [E10] settings.
    n_grid : int
        Points of the ``Y`` grid (over prior mean +- 8 prior sd).
    ci : float
        Credible level of the POF interval.
    x_population : XPopulation, optional
        ``X | Y`` of the POF and of the tested aircraft (default :class:`NormalX`
        ``(cov_x)``). A tested aircraft's likelihood ``p(measured | Y) = int f_U(u)
        p(measured | X = Y u) du`` is integrated on the population's
        ``quadrature_nodes()`` (:class:`NormalX`: METHOD.md's standard-normal grid;
        :class:`TabulatedX`: the cells of its law); a population without them is
        accepted only for a fleet without flight tests.

    Returns
    -------
    GridPosterior
        The grid, the posterior density of ``Y`` and ``pof`` per flaps case.

    Notes
    -----
    ``pof[case]`` holds ``mean`` (the posterior mean POF, trapezoid over the grid
    posterior: the exact answer of the fixed-hyperparameter model), ``log_mean``,
    ``median``, ``ci_low``, ``ci_high`` (of ``P(F_last Y)`` under the posterior of ``Y``),
    ``prior_mean`` (the untested fleet, design 0), ``method`` and ``x_population``; with
    a :class:`TabulatedX` that has a ``tail_cut``, ``far_tail_fraction`` and
    ``prior_far_tail_fraction``: the share of the posterior (prior) mean POF from ``U``
    below the lowest training run.
    """
    y_std = positive("y_std", y_std)
    cov_x = positive("cov_x", cov_x)
    n_grid = positive_int("n_grid", n_grid)
    if not 0 <= fleet < data.n_fleets:
        raise InputError(f"fleet={fleet} outside 0..{data.n_fleets - 1}")
    xpop = _population(x_population, cov_x)
    if isinstance(xpop, NormalX):  # METHOD.md: U = 1 + COV T, T standard normal
        u_nodes, lw_nodes = 1.0 + xpop.cov_x * _T, _LOGW_T
    elif hasattr(xpop, "quadrature_nodes"):
        u_nodes, lw_nodes = xpop.quadrature_nodes()
    elif any(t.fleet == fleet for t in data.tests):
        raise InputError(f"x_population {xpop.name!r}: the grid posterior of a tested fleet "
                         "integrates the tested aircraft over X = Y U and needs the "
                         "population's quadrature_nodes() (NormalX, TabulatedX)")
    else:
        u_nodes, lw_nodes = _T[:1], _LOGW_T[:1]  # not used: no tested aircraft
    e = data.measurement_error
    y = _y_grid(y_mean, y_std, n_grid)
    logp = -0.5 * ((y - y_mean) / y_std) ** 2
    by_aircraft: dict[int, list] = defaultdict(list)
    for t in data.tests:
        if t.fleet == fleet:
            by_aircraft[t.aircraft].append(t)
    x = y[:, None] * u_nodes[None, :]  # (n_y, n_u): X = Y U
    xa = np.abs(x) + 1e-300
    for tests in by_aircraft.values():
        ll = np.zeros_like(x)
        for t in tests:
            f = data.design_factor(fleet, t.design)
            xf, xfa = x * f, xa * f
            if t.censored:
                ll += special.log_ndtr((xf - t.value) / (e * xfa))
            else:
                ll += -0.5 * ((t.value - xf) / (e * xfa)) ** 2 - np.log(e * xfa)
        logp += special.logsumexp(lw_nodes[None, :] + ll, axis=1)
    for r in data.records:
        if r.fleet == fleet:
            logp += -0.5 * ((r.value - y) / r.sd) ** 2
    w = np.exp(logp - logp.max())
    dy = y[1] - y[0]
    w /= w.sum() * dy
    mean = float(np.sum(w * y) * dy)
    sd = float(math.sqrt(np.sum(w * (y - mean) ** 2) * dy))
    # POF only where the posterior has weight (> 1e-18 of its peak; the rest adds
    # < 1e-14 relative), the prior mean from a cached grid
    sup = w > 1e-18 * w.max()
    ys, ws = y[sup], w[sup]
    pof: dict[str, Any] = {}
    f_last = data.design_factor(fleet)
    method = (f"quadrature: grid posterior of Y ({n_grid} points over the prior's +-8 sd) "
              f"x {xpop.name} X population")
    for key, g in (("flaps_retracted", flaps_retracted), ("flaps_extended", flaps_extended)):
        lp = xpop.log_pof(ys * f_last, g, margin)
        p = np.exp(lp)
        order = np.argsort(p)
        cdf = (np.cumsum(ws[order]) - 0.5 * ws[order]) * dy
        lo, med, hi = np.interp([(1 - ci) / 2, 0.5, (1 + ci) / 2], cdf, p[order])
        log_mean = float(special.logsumexp(lp + np.log(ws)) + math.log(dy))
        prior = (_prior_mean_pof(y_mean, y_std, cov_x, margin, g.mu, g.beta, n_grid)
                 if isinstance(xpop, NormalX) else
                 prior_pof_quadrature(y_mean, y_std, xpop, g, margin, n_grid).value)
        cut = getattr(xpop, "tail_cut", None)
        tail: dict[str, float] = {}
        if cut is not None:
            lb = xpop.log_pof(ys * f_last, g, margin, below=cut)  # type: ignore[call-arg]
            tail["far_tail_fraction"] = float(np.exp(
                special.logsumexp(lb + np.log(ws)) + math.log(dy) - log_mean))
            yp = _y_grid(y_mean, y_std, n_grid)
            lwp = -0.5 * ((yp - y_mean) / y_std) ** 2
            tail["prior_far_tail_fraction"] = float(np.exp(
                special.logsumexp(lwp + xpop.log_pof(yp, g, margin, below=cut))  # type: ignore[call-arg, operator]
                - special.logsumexp(lwp + xpop.log_pof(yp, g, margin))))
        pof[key] = {
            **tail,
            "mean": math.exp(log_mean),
            "log_mean": log_mean,
            "median": float(med),
            "ci_low": float(lo),
            "ci_high": float(hi),
            "prior_mean": prior,
            "method": method,
            "x_population": xpop.name,
        }
    return GridPosterior(y, w, mean, sd, pof, f_last)
