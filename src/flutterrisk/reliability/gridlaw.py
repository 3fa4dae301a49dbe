"""A flutter-speed law tabulated on a grid: piecewise-constant density, exact in logs.

:class:`GridLaw` is the distribution whose CDF is piecewise linear between the nodes of a
grid (a piecewise-constant density on its cells). Sampling (inverse CDF: a cell by its
probability, then uniform inside it), ``logpdf``, ``logcdf`` and ``logsf`` are the same
law to rounding, so an importance weight ``f(x) / g(x)`` between two laws on one grid is
exact for the draws of ``g``, whatever the grid's resolution. The cell probabilities are
held as logarithms (from differences of ``ln F`` with ``log1mexp``), so a far tail keeps
its precision below 1e-300.

Used where a law has no cheap closed form but is needed millions of times: the
surrogate's predictive population of ``U = X / Y`` (a mixture over thousands of
members), and the systemic product ``X = Y U`` of the life stage with its importance
proposals (issue 22, docs/DESIGN.md "The surrogate's population and Y in every stage").
The grid is the approximation: the law it represents is the tabulated CDF, and a grid
fine against the law's scale (the caller's choice) makes it the wanted one.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.checks import positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import log1mexp
from flutterrisk.reliability.distributions import FloatOrArray, FlutterSpeedDistribution


def _ret(x: NDArray[np.float64]) -> FloatOrArray:
    return float(x) if np.ndim(x) == 0 else x


class GridLaw(FlutterSpeedDistribution):
    """Piecewise-constant density on the cells ``[x_i, x_{i+1}]`` of ``edges``.

    Parameters
    ----------
    edges : array_like (n + 1,)
        Increasing cell edges (the law's units, e.g. ``V_DFS``).
    log_prob : array_like (n,)
        Natural log of each cell's probability (``-inf`` for an empty cell); normalised
        here so that the cells sum to 1.
    """

    has_density = True

    def __init__(self, edges: ArrayLike, log_prob: ArrayLike) -> None:
        e = np.asarray(edges, dtype=float)
        lp = np.asarray(log_prob, dtype=float)
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0):
            raise InputError("GridLaw edges must be at least 2 finite increasing values")
        if lp.shape != (e.size - 1,) or np.any(np.isnan(lp)) or np.any(lp == np.inf):
            raise InputError(f"GridLaw log_prob must be {e.size - 1} values < inf (one per "
                             "cell), no NaN")
        tot = float(special.logsumexp(lp))
        if not math.isfinite(tot):
            raise InputError("GridLaw: every cell has probability 0")
        self.edges = e
        self.log_prob = lp - tot
        self._dx = np.diff(e)
        # ln F at the edges: cumulative log-sum-exp (exact far left)
        lc = np.logaddexp.accumulate(self.log_prob)
        self._log_cdf_edges = np.concatenate([[-np.inf], np.minimum(lc, 0.0)])
        # ln S at the edges: reverse cumulative (exact far right)
        ls = np.logaddexp.accumulate(self.log_prob[::-1])[::-1]
        self._log_sf_edges = np.concatenate([np.minimum(ls, 0.0), [-np.inf]])
        self._cum = np.exp(self._log_cdf_edges)

    @classmethod
    def from_logcdf(cls, edges: ArrayLike, log_cdf: ArrayLike) -> GridLaw:
        """The law whose CDF is ``exp(log_cdf)`` at ``edges`` (mass below the first edge
        goes to the first cell, above the last to the last cell)."""
        e = np.asarray(edges, dtype=float)
        lc = np.maximum.accumulate(np.minimum(np.asarray(log_cdf, dtype=float), 0.0))
        if lc.shape != e.shape:
            raise InputError("from_logcdf: log_cdf must have one value per edge")
        with np.errstate(divide="ignore", invalid="ignore"):
            lp = lc[1:] + log1mexp(np.minimum(lc[:-1] - lc[1:], 0.0))
        lp = np.where(np.isfinite(lc[1:]), lp, -np.inf)
        lp[0] = np.logaddexp(lp[0], lc[0])  # mass below the grid into its first cell
        # and the mass above it (ln F(last) < 0) into the last cell
        with np.errstate(divide="ignore"):
            lp[-1] = np.logaddexp(lp[-1], float(log1mexp(min(float(lc[-1]), 0.0)))
                                  if lc[-1] < 0 else -np.inf)
        return cls(e, lp)

    @classmethod
    def tabulate(cls, dist: FlutterSpeedDistribution, hi: float, n_cells: int = 8000,
                 log_cdf_low: float = -700.0) -> GridLaw:
        """``dist`` tabulated from where ``ln F = log_cdf_low`` (bisection on
        ``[hi / 64, hi]``) to ``hi`` (its mass above in the last cell)."""
        return cls.from_logcdf(*tabulate_logcdf(dist, hi, n_cells, log_cdf_low))

    @classmethod
    def from_logdensity(cls, edges: ArrayLike, log_density_mid: ArrayLike) -> GridLaw:
        """The law with density ``exp(log_density_mid)`` (up to a constant) on each cell."""
        e = np.asarray(edges, dtype=float)
        ld = np.asarray(log_density_mid, dtype=float)
        return cls(e, ld + np.log(np.diff(e)))

    @property
    def midpoints(self) -> NDArray[np.float64]:
        """Cell midpoints."""
        return 0.5 * (self.edges[1:] + self.edges[:-1])

    def tilted(self, log_factor_mid: ArrayLike) -> GridLaw:
        """The law with cell probabilities times ``exp(log_factor_mid)`` (renormalised)."""
        return GridLaw(self.edges, self.log_prob + np.asarray(log_factor_mid, dtype=float))

    @staticmethod
    def mixture(laws: list[GridLaw], weights: ArrayLike | None = None) -> GridLaw:
        """Mixture of laws on the same edges."""
        if not laws:
            raise InputError("mixture of no laws")
        e = laws[0].edges
        if any(law.edges.shape != e.shape or np.any(law.edges != e) for law in laws):
            raise InputError("GridLaw.mixture: the laws must share their edges")
        w = np.full(len(laws), 1.0 / len(laws)) if weights is None else np.asarray(
            weights, dtype=float)
        if w.shape != (len(laws),) or np.any(w < 0) or w.sum() <= 0:
            raise InputError(f"mixture weights must be {len(laws)} values >= 0")
        with np.errstate(divide="ignore"):
            lw = np.log(w / w.sum())
        return GridLaw(e, special.logsumexp(
            np.stack([law.log_prob for law in laws]) + lw[:, None], axis=0))

    def _cell(self, x: NDArray[np.float64]) -> NDArray[np.int64]:
        return np.clip(np.searchsorted(self.edges, x, side="right") - 1, 0,
                       self.edges.size - 2).astype(np.int64)

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        xx = np.asarray(x, dtype=float)
        i = self._cell(xx)
        out = self.log_prob[i] - np.log(self._dx[i])
        out = np.where((xx < self.edges[0]) | (xx > self.edges[-1]), -np.inf, out)
        return _ret(np.asarray(out, dtype=float))

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        xx = np.asarray(x, dtype=float)
        i = self._cell(xx)
        frac = np.clip((xx - self.edges[i]) / self._dx[i], 0.0, 1.0)
        with np.errstate(divide="ignore"):
            out = np.logaddexp(self._log_cdf_edges[i], self.log_prob[i] + np.log(frac))
        out = np.where(xx <= self.edges[0], -np.inf, np.where(xx >= self.edges[-1], 0.0, out))
        return _ret(np.asarray(out, dtype=float))

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        xx = np.asarray(x, dtype=float)
        i = self._cell(xx)
        frac = np.clip((self.edges[i + 1] - xx) / self._dx[i], 0.0, 1.0)
        with np.errstate(divide="ignore"):
            out = np.logaddexp(self._log_sf_edges[i + 1], self.log_prob[i] + np.log(frac))
        out = np.where(xx <= self.edges[0], 0.0, np.where(xx >= self.edges[-1], -np.inf, out))
        return _ret(np.asarray(out, dtype=float))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        n = positive_int("n", n)
        r = rng.random(n)
        i = np.clip(np.searchsorted(self._cum, r, side="right") - 1, 0, self.edges.size - 2)
        # skip cells of probability 0 the search may land on at a rounding tie
        lo = self._cum[i]
        p = np.exp(self.log_prob[i])
        frac = np.where(p > 0, np.clip((r - lo) / np.where(p > 0, p, 1.0), 0.0, 1.0),
                        rng.random(n))
        return np.asarray(self.edges[i] + frac * self._dx[i], dtype=float)

    @property
    def mean(self) -> float:
        return float(np.sum(np.exp(self.log_prob) * self.midpoints))

    @property
    def std(self) -> float:
        p = np.exp(self.log_prob)
        m = self.mean
        # within a cell the law is uniform: variance dx^2 / 12 added
        return float(math.sqrt(max(np.sum(p * ((self.midpoints - m) ** 2 + self._dx**2 / 12)),
                                   0.0)))

    @property
    def support(self) -> tuple[float, float]:
        return float(self.edges[0]), float(self.edges[-1])

    def expectation(self, log_g_mid: ArrayLike) -> float:
        """``ln E[g(X)]`` by the midpoint rule on the cells (``log_g_mid`` at midpoints)."""
        return float(special.logsumexp(self.log_prob + np.asarray(log_g_mid, dtype=float)))


def tabulate_logcdf(dist: FlutterSpeedDistribution, hi: float, n_cells: int = 8000,
                     log_cdf_low: float = -700.0
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Edges up to ``hi`` and ``ln F`` of ``dist`` at them (:meth:`GridLaw.tabulate`).

    The edges start where ``ln F = log_cdf_low`` (bisection on ``[hi / 64, hi]``; at
    ``hi / 64`` when ``ln F`` is above it there already).

    Parameters
    ----------
    dist : FlutterSpeedDistribution
        The distribution (with ``logcdf``).
    hi : float
        Upper end (> 0, the distribution's speed unit).
    n_cells : int, optional
        Cells (equal width).
    log_cdf_low : float, optional
        ``ln F`` at the lower end.

    Returns
    -------
    edges : ndarray, shape (n_cells + 1,)
        The cell edges.
    log_cdf : ndarray, shape (n_cells + 1,)
        ``ln F`` at the edges.
    """
    n_cells = positive_int("n_cells", n_cells)
    if not (math.isfinite(hi) and hi > 0):
        raise InputError(f"GridLaw.tabulate: hi must be a finite speed > 0, got {hi!r}")
    a, b = hi / 64.0, hi
    if float(dist.logcdf(a)) <= log_cdf_low:
        for _ in range(60):
            c = 0.5 * (a + b)
            if float(dist.logcdf(c)) > log_cdf_low:
                b = c
            else:
                a = c
    e = np.linspace(a, hi, n_cells + 1)
    return e, np.asarray(dist.logcdf(e), dtype=float)


__all__ = ["GridLaw", "tabulate_logcdf"]
