"""Predictive flutter-speed distributions of the mechanism-aware surrogates.

:class:`PopulationMinOfNormals` is the population distribution of a min-of-experts
surrogate: every population member ``i`` (a structural variant) has independent
Gaussian predictions ``V_ik ~ N(mu_ik, s_ik^2)`` of its mechanisms' flutter speeds
and flutter speed ``V_i = min_k V_ik``; the population is the equally weighted
(or weighted) mixture over members. Closed forms::

    sf_i(x)  = prod_k Phi((mu_ik - x) / s_ik)            (so F_i = 1 - prod_k (1 - F_ik))
    f_i(x)   = sum_k phi_k(x) prod_{j != k} sf_ij(x)

A mechanism may be a "hump" crossing (:mod:`flutterrisk.surrogates.crossing`): its
Gaussian is then on the latent ``w = -(p - V)^2`` (``p`` its peak speed, ``peaks``),
``V = p - sqrt(-w)`` for ``w < 0`` and no crossing (``V = +inf``) for ``w >= 0``, and
``sf_ik(x) = Phi((mu_ik - g_k(x)) / s_ik)`` with ``g_k(x) = -(p_k - x)^2`` below ``p_k``,
``0`` above (the identity for ``p_k = inf``, the plain normal expert).

All evaluated in logs (``log_ndtr``, log-sum-exp), so ``logsf`` and ``logcdf`` keep
their relative precision in the far tails that decide the POF. It is a
:class:`flutterrisk.reliability.distributions.FlutterSpeedDistribution`, accepted by
``pof_quadrature`` and ``pof_monte_carlo``.

:func:`clark_min_moments` gives the exact mean and standard deviation of the min of
two independent normals (Clark 1961, *Operations Research* 9:145, eqs. 2-3, applied
to ``-max(-V_1, -V_2)``); for more than two it is applied pairwise (Clark's own
approximation).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.checks import finite_array, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import log1mexp
from flutterrisk.reliability.distributions import FloatOrArray, FlutterSpeedDistribution

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
_CHUNK = 2_000_000  # members x speeds evaluated per block


def _ret(x: NDArray[np.float64]) -> FloatOrArray:
    return float(x) if np.ndim(x) == 0 else x


def crossing_transform(x: ArrayLike, peaks: ArrayLike) -> NDArray[np.float64]:
    """``g_k(x)``, shape ``x.shape + (K,)``: ``x`` for ``p_k = inf``, else a hump.

    The hump is ``-(p_k - x)^2`` below ``p_k`` and ``0`` above.

    Parameters
    ----------
    x : array_like
        Flutter speeds.
    peaks : array_like, shape (K,)
        The mechanisms' hump peaks ``p_k`` (inf: no hump).

    Returns
    -------
    ndarray, shape ``x.shape + (K,)``
        The latent values.
    """
    xx = np.asarray(x, dtype=float)[..., None]
    pk = np.asarray(peaks, dtype=float)
    with np.errstate(invalid="ignore"):  # inf - inf where x and the peak are both inf
        hump = -np.square(np.clip(pk - xx, 0.0, None))
    return np.asarray(np.where(np.isinf(pk), xx, hump), dtype=float)


def _crossing_slope(x: NDArray[np.float64], peaks: NDArray[np.float64]) -> NDArray[np.float64]:
    """``g_k'(x)`` (1 for the identity, ``2 (p - x)`` below a peak, 0 above)."""
    xx = x[..., None]
    return np.where(np.isinf(peaks), 1.0, 2.0 * np.clip(peaks - xx, 0.0, None))


def speed_of_latent(w: ArrayLike, peak: float) -> NDArray[np.float64]:
    """Flutter speed of a latent value: ``w`` (no hump), ``p - sqrt(-w)`` or ``+inf``.

    Parameters
    ----------
    w : array_like
        Latent values.
    peak : float
        The hump's peak ``p`` (inf: no hump).

    Returns
    -------
    ndarray
        ``w`` when ``peak`` is inf; else ``p - sqrt(-w)`` for ``w < 0`` and ``+inf``
        (no crossing) otherwise.
    """
    ww = np.asarray(w, dtype=float)
    if math.isinf(peak):
        return ww.copy()
    with np.errstate(invalid="ignore"):
        return np.where(ww < 0.0, peak - np.sqrt(np.maximum(-ww, 0.0)), np.inf)


def clark_min_moments(mu: NDArray[np.float64], sd: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean and std of ``min_k V_k`` for independent ``V_k ~ N(mu[:, k], sd[:, k]^2)``.

    Exact for two mechanisms (Clark 1961), pairwise approximation for more.

    Parameters
    ----------
    mu, sd : ndarray, shape (n, K) or (n,)
        Means and standard deviations of the mechanisms' speeds (1-D: one mechanism,
        returned as copies).

    Returns
    -------
    mean, std : ndarray, shape (n,)
        Moments of the minimum (speed unit of ``mu``).
    """
    m = np.asarray(mu, dtype=float)
    s = np.asarray(sd, dtype=float)
    if m.ndim == 1:
        return m.copy(), s.copy()
    mean, var = m[:, 0].copy(), s[:, 0] ** 2
    for k in range(1, m.shape[1]):
        # max of A = -V_a, B = -V_k
        ma, mb = -mean, -m[:, k]
        va, vb = var, s[:, k] ** 2
        th = np.sqrt(np.maximum(va + vb, 1e-300))
        a = (ma - mb) / th
        P, p = special.ndtr(a), np.exp(-0.5 * a * a) / math.sqrt(2 * math.pi)
        e1 = ma * P + mb * (1 - P) + th * p
        e2 = (ma * ma + va) * P + (mb * mb + vb) * (1 - P) + (ma + mb) * th * p
        mean = -e1
        var = np.maximum(e2 - e1 * e1, 0.0)
    return mean, np.sqrt(var)


class PopulationMinOfNormals(FlutterSpeedDistribution):
    """Mixture over population members of ``min_k N(mu_ik, s_ik^2)``.

    Parameters
    ----------
    means, stds : array_like (n_members, n_mechanisms)
        Per-member predictive means and standard deviations (> 0) of each
        mechanism's flutter speed.
    weights : array_like (n_members,), optional
        Member weights (normalised); equal if omitted.
    peaks : array_like (n_mechanisms,), optional
        Peak speed of each mechanism whose Gaussian is on the hump latent
        ``w = -(p - V)^2`` (``inf``: a plain normal on ``V``); default all ``inf``.
    cross_prob : array_like (n_members, n_mechanisms), optional
        Probability ``pi_ik`` that mechanism ``k`` crosses at all in member ``i`` (a
        "hurdle" expert: ``sf_ik = 1 - pi_ik + pi_ik Phi(z_ik)``); default 1.
    """

    def __init__(self, means: ArrayLike, stds: ArrayLike,
                 weights: ArrayLike | None = None, peaks: ArrayLike | None = None,
                 cross_prob: ArrayLike | None = None) -> None:
        mu = finite_array("means", means, ndim=None)
        sd = finite_array("stds", stds, ndim=None)
        if mu.ndim == 1:
            mu = mu[:, None]
        if sd.ndim == 1:
            sd = sd[:, None]
        if mu.ndim != 2:
            raise InputError(f"means must be (n_members, n_mechanisms), got shape {mu.shape}")
        if sd.shape != mu.shape:
            raise InputError(f"stds has shape {sd.shape} but means has shape {mu.shape}")
        if np.any(sd <= 0):
            raise InputError("stds must be > 0")
        n = mu.shape[0]
        if weights is None:
            w = np.full(n, 1.0 / n)
        else:
            w = finite_array("weights", weights)
            if w.shape != (n,) or np.any(w < 0) or w.sum() <= 0:
                raise InputError(f"weights must be {n} values >= 0 with a positive sum")
            w = w / w.sum()
        self.means, self.stds, self.weights = mu, sd, w
        if peaks is None:
            pk = np.full(mu.shape[1], np.inf)
        else:
            pk = np.asarray(peaks, dtype=float).reshape(-1)
            if pk.shape != (mu.shape[1],) or np.any(np.isnan(pk)) or np.any(pk == -np.inf):
                raise InputError(f"peaks must be {mu.shape[1]} speeds (inf: no hump), got "
                                 f"{np.asarray(peaks).tolist()}")
        self.peaks = pk
        if cross_prob is None:
            self.cross_prob = None
        else:
            pi = finite_array("cross_prob", cross_prob, ndim=None)
            pi = pi.reshape(mu.shape) if pi.size == mu.size else pi
            if pi.shape != mu.shape or np.any(pi < 0) or np.any(pi > 1):
                raise InputError(f"cross_prob must be probabilities of shape {mu.shape}")
            self.cross_prob = None if np.all(pi == 1.0) else pi
        if self.cross_prob is not None:
            with np.errstate(divide="ignore"):
                self._log_cross = np.log(self.cross_prob)[None]  # (1, n, K), once
        self._plain = bool(np.all(np.isinf(pk))) and self.cross_prob is None
        with np.errstate(divide="ignore"):
            self._logw = np.log(w)

    def _z(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(mu_ik - g_k(x)) / s_ik``, shape (len(x), n_members, K)."""
        if self._plain:
            return np.asarray((self.means[None] - x[:, None, None]) / self.stds[None])
        g = crossing_transform(x, self.peaks)[:, None, :]  # (m, 1, K)
        return np.asarray((self.means[None] - g) / self.stds[None])

    def _log_sf_k(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per-mechanism log sf from ``z`` (m, n, K), with the hurdle ``pi``."""
        if self.cross_prob is None:
            return np.asarray(special.log_ndtr(z))
        # log(1 - pi Phi(-z)) from log(pi Phi(-z)): exact in the far tail, where the
        # sum (1 - pi) + pi Phi(z) would round to 1 - pi
        with np.errstate(divide="ignore"):
            lcdf = self._log_cross + special.log_ndtr(-z)
        return np.asarray(log1mexp(np.minimum(lcdf, 0.0)))

    # per-member log sf of each mechanism: (m, n, K)
    def _blocks(self, x: ArrayLike) -> tuple[NDArray[np.float64], tuple[int, ...], int]:
        xx = np.asarray(x, dtype=float)
        step = max(1, _CHUNK // (self.means.size))
        return xx.reshape(-1), xx.shape, step

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        xs, shape, step = self._blocks(x)
        out = np.empty(xs.size)
        for s in range(0, xs.size, step):
            z = self._z(xs[s:s + step])
            lsf = self._log_sf_k(z).sum(axis=2)  # (m, n)
            out[s:s + step] = special.logsumexp(lsf + self._logw, axis=1)
        return _ret(out.reshape(shape))

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        xs, shape, step = self._blocks(x)
        out = np.empty(xs.size)
        for s in range(0, xs.size, step):
            with np.errstate(divide="ignore"):
                out[s:s + step] = special.logsumexp(self._member_logcdf(xs[s:s + step])
                                                    + self._logw, axis=1)
        return _ret(out.reshape(shape))

    def member_logcdf(self, x: ArrayLike) -> NDArray[np.float64]:
        """Per-member ``ln F_i(x)``, shape ``(x.size, n_members)`` (``x`` flattened)."""
        xs, _, step = self._blocks(x)
        out = np.empty((xs.size, self.means.shape[0]))
        for s in range(0, xs.size, step):
            out[s:s + step] = self._member_logcdf(xs[s:s + step])
        return out

    def _member_logcdf(self, xb: NDArray[np.float64]) -> NDArray[np.float64]:
        z = self._z(xb)
        lsf = np.minimum(self._log_sf_k(z).sum(axis=2), 0.0)
        lcdf = log1mexp(lsf)  # per member log(1 - prod sf): accurate far left
        # where every sf rounds to 1 (ln sf > -1e-12), 1 - prod(1 - F_k) = sum F_k to
        # O(F^2): from the per-mechanism log F_k, which keep their precision below
        # 1e-308 where ln sf underflows to 0
        far = lsf > -1e-12
        if far.any():
            with np.errstate(divide="ignore"):
                lpk = special.log_ndtr(-z)
                if self.cross_prob is not None:
                    lpk = lpk + self._log_cross
            lcdf = np.where(far, special.logsumexp(lpk, axis=2), lcdf)
        return np.asarray(lcdf, dtype=float)

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        xs, shape, step = self._blocks(x)
        out = np.empty(xs.size)
        for s in range(0, xs.size, step):
            xb = xs[s:s + step]
            z = self._z(xb)
            lsf_k = self._log_sf_k(z)  # (m, n, K)
            total = lsf_k.sum(axis=2, keepdims=True)
            lpdf_k = -0.5 * z * z - np.log(self.stds)[None] - _LOG_SQRT_2PI
            if not self._plain:
                with np.errstate(divide="ignore"):
                    lpdf_k = lpdf_k + np.log(_crossing_slope(xb, self.peaks))[:, None, :]
                    if self.cross_prob is not None:
                        lpdf_k = lpdf_k + self._log_cross
            terms = lpdf_k + total - lsf_k
            out[s:s + step] = special.logsumexp(
                special.logsumexp(terms, axis=2) + self._logw, axis=1
            )
        return _ret(out.reshape(shape))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        n = positive_int("n", n)
        i = rng.choice(self.means.shape[0], size=n, p=self.weights)
        v = self.means[i] + self.stds[i] * rng.standard_normal((n, self.means.shape[1]))
        if not self._plain:
            v = np.column_stack([speed_of_latent(v[:, k], float(p))
                                 for k, p in enumerate(self.peaks)])
            if self.cross_prob is not None:
                v = np.where(rng.random(v.shape) < self.cross_prob[i], v, np.inf)
        return np.asarray(v.min(axis=1), dtype=float)

    def member_medians(self) -> NDArray[np.float64]:
        """Per-member min over mechanisms of each mechanism's median speed."""
        med = np.column_stack([speed_of_latent(self.means[:, k], float(p))
                               for k, p in enumerate(self.peaks)])
        return np.asarray(med.min(axis=1), dtype=float)

    def member_moments(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Per-member mean and std of the min (:func:`clark_min_moments`; with hump
        mechanisms by quadrature of the survival function, ``inf`` where a member may
        have no crossing at all)."""
        if self._plain:
            return clark_min_moments(self.means, self.stds)
        lo, hi = self._bracket()
        x = np.linspace(lo, hi, 801)
        z = self._z(x)  # (801, n, K)
        sf = np.exp(self._log_sf_k(z).sum(axis=2))  # (801, n)
        dx = x[1] - x[0]
        tr = (sf[1:] + sf[:-1]) * 0.5 * dx
        m = lo + tr.sum(axis=0)
        xm = 0.5 * (x[1:] + x[:-1])
        m2 = lo * lo + 2.0 * np.sum(xm[:, None] * tr, axis=0)
        inf = sf[-1] > 1e-12
        mean = np.where(inf, np.inf, m)
        std = np.where(inf, np.inf, np.sqrt(np.maximum(m2 - m * m, 0.0)))
        return mean, std

    @property
    def mean(self) -> float:
        m, _ = self.member_moments()
        return float(np.sum(self.weights * m))

    @property
    def std(self) -> float:
        m, s = self.member_moments()
        m2 = np.sum(self.weights * (s * s + m * m))
        return float(math.sqrt(max(m2 - self.mean**2, 0.0)))

    def _bracket(self) -> tuple[float, float]:
        if self._plain:
            lo = float(np.min(self.means - 40 * self.stds))
            hi = float(np.max(np.min(self.means + 40 * self.stds, axis=1)))
            return lo, hi
        low = np.column_stack([speed_of_latent(self.means[:, k] - 40 * self.stds[:, k], p)
                               for k, p in enumerate(self.peaks)])
        up = np.column_stack([np.minimum(speed_of_latent(self.means[:, k] + 40 * self.stds[:, k],
                                                         p), p)
                              for k, p in enumerate(self.peaks)])
        return float(np.min(low)), float(np.max(np.min(up, axis=1)))

    def breakpoints(self) -> NDArray[np.float64]:
        m = self.member_moments()[0] if self._plain else self.member_medians()
        m = m[np.isfinite(m)]
        if m.size <= 50:
            return np.unique(m)
        return np.quantile(m, np.linspace(0.0, 1.0, 51))


__all__ = ["PopulationMinOfNormals", "clark_min_moments", "crossing_transform",
           "speed_of_latent"]
