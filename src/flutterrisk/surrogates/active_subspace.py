"""AK-MCS in a given subspace of the inputs, for high-dimensional limit states.

Kriging on all inputs fails when they are many (157 random-field features of the tail:
300 points cannot determine 157 length scales, and the learning function then never
finds the failure domain). When the limit state changes mostly along a few known
directions ``W`` (an *active subspace*: here the gradients of each mechanism's flutter
speed, :mod:`flutterrisk.virtual_tests.gradients`), the kriging model works on the
coordinates ``z = u W`` and what the other directions contribute is treated as noise:

    g(u) = f(z) + e,   f ~ GP(ARD squared exponential on z),   e ~ N(0, s_n^2)

(scikit-learn's :class:`~sklearn.gaussian_process.GaussianProcessRegressor` with a
:class:`~sklearn.gaussian_process.kernels.WhiteKernel`; ``s_n`` is fitted with the
other hyper-parameters). The sign of ``g`` at a candidate is then uncertain for two
reasons, the kriging's (epistemic, ``s_f(z)``, reduced by calls near ``z``) and the
noise (aleatory, not reducible in ``z``), and the estimator and the rules account for
both:

* ``P_f = (1/N) sum_i p_i`` over the candidate population, ``p_i = 1[g_i <= 0]`` for a
  candidate that was evaluated, ``p_i = Phi(-mu_i / sqrt(s_f,i^2 + s_n^2))``
  otherwise (the probability that candidate fails, given the model);
* the epistemic standard deviation of ``P_f``: that of ``(1/N) sum_i Phi(-f(z_i)/s_n)``
  over joint posterior draws of the latent ``f`` at the unresolved candidates (200
  draws at up to 500 of them, the sum scaled up), which keeps the correlation of the
  kriging errors between neighbouring candidates;
* learning point: the unevaluated candidate with the widest band
  ``Phi(-(mu - 2 s_f)/s_n) - Phi(-(mu + 2 s_f)/s_n)``; this plays the role of AK-MCS's
  ``U`` function (Echard, Gayton & Lemaire 2011), and the epistemic c.o.v. that of an
  error-based stopping criterion on the estimate itself (in the spirit of Wang &
  Shafieezadeh 2019, *Struct. Multidisc. Optim.* 59:1621), since with noise
  ``min U >= 2`` is never reached near the limit state;
* stop when the epistemic c.o.v. is below ``target_cov / 2`` and the sampling c.o.v.
  ``sqrt((1 - P_f) / (N P_f))`` below ``sqrt(target_cov^2 - epistemic^2)``, so that the
  total is below ``target_cov``; the population grows (new
  standard-normal candidates) while the latter is too large, unless it is fixed
  (``candidates``: e.g. the inputs of an existing Monte Carlo sample, so the estimate
  can be compared with that sample's without sampling noise);
* guard: when the rules hold, ``n_verify`` candidates farthest (in ``z``) from the
  design are evaluated; if any lies more than 3 predictive standard deviations from
  the kriging mean, they join the design and learning goes on.

The c.o.v. reported is ``sqrt(sampling^2 + epistemic^2)``. Small POFs (a population
above ``max_candidates``) are not handled here (no importance-sampling variant in a
subspace): the function warns and returns the estimate of the largest population.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import special
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active import (
    _dp_from,
    _draw,
    _explore,
    _farthest_indices,
    _is_weights,
    _set_mixture,
)

__all__ = ["estimate_pof_subspace"]


def _as_subspace(subspace: Any, n_dim: int) -> NDArray[np.float64]:
    """Orthonormal basis ``(n_dim, d)`` of the span of the given columns."""
    try:
        w = np.asarray(subspace, dtype=float)
    except (TypeError, ValueError):
        raise InputError("subspace must be an array (n_dim, d) of directions") from None
    if w.ndim == 1:
        w = w[:, None]
    if w.ndim != 2 or w.shape[0] != n_dim or not 1 <= w.shape[1] <= n_dim:
        raise InputError(f"subspace must have shape (n_dim, d) = ({n_dim}, d) with "
                         f"1 <= d <= {n_dim}, got {w.shape}")
    if not np.all(np.isfinite(w)):
        raise InputError("subspace contains non-finite values")
    q, r = np.linalg.qr(w)
    if np.min(np.abs(np.diag(r))) <= 1e-10 * max(float(np.max(np.abs(np.diag(r)))), 1e-300):
        raise InputError("the subspace directions are linearly dependent (or zero)")
    return np.asarray(q, dtype=float)


#: pseudo-observations of the global noise level in the local noise average
_NOISE_PRIOR = 4.0


class _NoisyKriging:
    """GP on subspace coordinates with a fitted white-noise level; with ``local=True``
    the noise level varies with ``z`` (:meth:`_fit_local`)."""

    def __init__(self, d: int, rng: np.random.Generator, local: bool = False,
                 linear: bool = False) -> None:
        self.kernel = (ConstantKernel(1.0, (1e-4, 1e4)) * RBF(np.ones(d), (1e-2, 1e3))
                       + WhiteKernel(1e-2, (1e-8, 1.0)))
        self.rng = rng
        self.gp: GaussianProcessRegressor | None = None
        self.n_fit = 0
        self.local = bool(local)
        self._loc: dict[str, Any] | None = None
        self.linear = bool(linear)
        self.beta = np.zeros(d + 1)  # trend [intercept, slopes] (zero: constant mean)

    def trend(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """The mean model's value at ``z`` (0 without ``linear``; the GP's constant mean
        is then its ``normalize_y`` mean)."""
        if not self.linear:
            return np.zeros(z.shape[0])
        return np.asarray(self.beta[0] + z @ self.beta[1:], dtype=float)

    def _fit_local(self, z: NDArray[np.float64], g: NDArray[np.float64]) -> None:
        """Heteroscedastic refit: the noise variance at each design point is a kernel
        average of the leave-one-out residuals of the homoscedastic fit (the fitted
        RBF as weights, shrunk to the global level by ``_NOISE_PRIOR`` pseudo-points),
        and the GP is refitted with that per-point noise and the same hyper-parameters.

        Why: the part of ``g`` the subspace does not describe need not scatter equally
        everywhere (on the tail it is larger near the torsion-rudder hump, where the
        speed has a square-root edge); a single level, fitted mostly where the design
        is dense, is then too small at the limit state, each candidate's failure
        probability ``Phi(-mu / s)`` too sharp, and the POF below one half leans low
        (issue 25, sec. 3). LOO residuals (Rasmussen & Williams 2006, eq. 5.12) are
        ``[K^-1 y]_i / [K^-1]_ii`` with variance ``1 / [K^-1]_ii`` = latent + noise;
        the noise share is that minus the latent LOO variance."""
        from scipy.linalg import cho_solve

        assert self.gp is not None
        gp = self.gp
        ystd = float(np.atleast_1d(gp._y_train_std)[0])
        kinv = cho_solve((gp.L_, True), np.eye(gp.L_.shape[0]))
        dk = np.diag(kinv)
        r = gp.alpha_.ravel() / dk  # LOO residuals (normalised units)
        level = float(gp.kernel_.k2.noise_level)
        e = np.maximum(r * r - (1.0 / dk - level), 0.0)  # noise share of each residual^2
        kf = gp.kernel_.k1  # constant * RBF, without the white kernel
        c0 = float(kf.k1.constant_value)
        W = kf(z) / c0  # RBF weights in [0, 1]
        loc = (W @ e + _NOISE_PRIOR * level) / (W.sum(axis=1) + _NOISE_PRIOR)
        loc = np.clip(loc, 1e-8, 1.0)
        gp2 = GaussianProcessRegressor(kernel=kf, alpha=loc, normalize_y=True,
                                       optimizer=None)
        gp2.fit(z, g)
        self._loc = {"gp": gp2, "z": z, "e": e, "level": level, "ystd": ystd, "kf": kf,
                     "c0": c0}

    def noise_at(self, z: NDArray[np.float64]) -> NDArray[np.float64]:
        """``s_n(z)`` in limit-state units (the global level without ``local``)."""
        if self._loc is None:
            return np.full(z.shape[0], self.noise_sd)
        L = self._loc
        out = np.empty(z.shape[0])
        for s in range(0, z.shape[0], 20_000):
            W = L["kf"](z[s:s + 20_000], L["z"]) / L["c0"]
            v = (W @ L["e"] + _NOISE_PRIOR * L["level"]) / (W.sum(axis=1) + _NOISE_PRIOR)
            out[s:s + 20_000] = np.sqrt(np.clip(v, 1e-8, 1.0)) * L["ystd"]
        return out

    def fit(self, z: NDArray[np.float64], g: NDArray[np.float64]) -> None:
        """Fit on ``(z, g)``. With ``linear``, a least-squares linear trend in ``z`` is
        fitted first and the GP models what it leaves (a universal-kriging-like mean
        model without the trend's own uncertainty, which is small with tens of points
        in a few dimensions). Why: with a constant mean the posterior mean is shrunk
        towards the mean of all calls (mostly safe, large ``g``) where the design is
        thin against the noise, which is the tail of the population where the limit
        state lies; the kriging mean there sat 0.3-0.6 predictive sd above the truth on
        three tail stores, and the POF leaned low (issue 25, sec. 3)."""
        if self.linear and z.shape[0] > z.shape[1] + 2:
            a = np.column_stack([np.ones(z.shape[0]), z])
            self.beta = np.linalg.lstsq(a, g, rcond=None)[0]
        g = g - self.trend(z)
        # full hyper-parameter search (2 restarts) every 10 fits, warm start otherwise
        fresh = self.gp is None or self.n_fit % 10 == 0
        kern = self.kernel if self.gp is None else self.gp.kernel_
        gp = GaussianProcessRegressor(kernel=kern, alpha=1e-10, normalize_y=True,
                                      n_restarts_optimizer=2 if fresh else 0,
                                      random_state=int(self.rng.integers(2**31 - 1)))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            gp.fit(z, g)
        self.gp = gp
        self.n_fit += 1
        self._loc = None
        if self.local and z.shape[0] >= 8:
            self._fit_local(z, g)

    @property
    def noise_sd(self) -> float:
        """``s_n`` in limit-state units."""
        assert self.gp is not None
        level = float(self.gp.kernel_.k2.noise_level)
        return math.sqrt(level) * float(np.atleast_1d(self.gp._y_train_std)[0])

    def epistemic_sd(self, z: NDArray[np.float64], idx: NDArray[np.int64],
                     rng: np.random.Generator, n_max: int = 500, n_draws: int = 200,
                     weights: NDArray[np.float64] | None = None) -> float:
        """Standard deviation, over the kriging posterior, of ``sum_i p_i`` (candidates
        ``idx``), ``p_i = Phi(-f(z_i) / s_n)``.

        Joint posterior draws of the latent ``f`` at the candidates (at most ``n_max``
        of them, a uniform subsample whose sum is scaled up; ``weights``, importance
        weights of all candidates, multiply the terms), so the correlation of the
        kriging errors between neighbouring candidates is kept: treating them as
        independent would understate the uncertainty of the estimate, treating them as
        fully correlated (one band for all) overstate it.
        """
        assert self.gp is not None
        if idx.size == 0:
            return 0.0
        scale = 1.0
        if idx.size > n_max:
            scale = idx.size / n_max
            idx = rng.choice(idx, n_max, replace=False)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            if self._loc is not None:  # no white kernel: the covariance is latent
                mu, cov = self._loc["gp"].predict(z[idx], return_cov=True)
            else:
                mu, cov = self.gp.predict(z[idx], return_cov=True)
                sn0 = self.noise_sd
                cov = cov - sn0 * sn0 * np.eye(idx.size)  # the white kernel's share
        mu = mu + self.trend(z[idx])
        sn = np.maximum(self.noise_at(z[idx]), 1e-300)[:, None]
        cov = 0.5 * (cov + cov.T)
        w, v = np.linalg.eigh(cov)
        root = v * np.sqrt(np.clip(w, 0.0, None))
        f = mu[:, None] + root @ rng.standard_normal((idx.size, n_draws))
        pf = special.ndtr(-f / sn)
        if weights is not None:  # importance weights of the candidates
            pf = weights[idx][:, None] * pf
        sums = scale * pf.sum(axis=0)
        return float(np.std(sums, ddof=1))

    def predict(self, z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean and *latent* (noise-free) standard deviation."""
        assert self.gp is not None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            if self._loc is not None:
                mu, sd = self._loc["gp"].predict(z, return_std=True)
                return mu + self.trend(z), sd
            mu, sd = self.gp.predict(z, return_std=True)
        sf2 = np.maximum(sd * sd - self.noise_sd ** 2, 0.0)
        return mu + self.trend(z), np.sqrt(sf2)

    def predict_total(self, z: NDArray[np.float64], return_std: bool = False) -> Any:
        """Mean (and total sd, latent and noise) like ``GaussianProcessRegressor.predict``
        (the region search's view of the model)."""
        mu, sf = self.predict(z)
        if not return_std:
            return mu
        return mu, np.sqrt(sf * sf + self.noise_at(z) ** 2)


def _probabilities(mu: NDArray[np.float64], sf: NDArray[np.float64], sn: Any
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Failure probability of each candidate and its epistemic band (lo, hi)."""
    sn = np.maximum(sn, 1e-12 * max(float(np.max(np.abs(mu))), 1e-300))
    p = special.ndtr(-mu / np.sqrt(sf * sf + sn * sn))
    lo = special.ndtr(-(mu + 2.0 * sf) / sn)
    hi = special.ndtr(-(mu - 2.0 * sf) / sn)
    return p, lo, hi


def _weighted_cov(p: NDArray[np.float64], wts: NDArray[np.float64]) -> float:
    """Sampling c.o.v. of ``mean(w_i 1[fail_i])`` with ``P[fail_i] = p_i``:
    ``sqrt((mean(w^2 p) - P_f^2) / N) / P_f`` (``sqrt((1 - P_f)/(N P_f))`` for ``w = 1``)."""
    pf = float(np.mean(wts * p))
    if pf <= 0:
        return math.inf
    return math.sqrt(max(float(np.mean(wts * wts * p)) - pf * pf, 0.0) / p.size) / pf


class _UGP:
    """Prediction on ``u`` of the subspace kriging fitted on ``z = u W``."""

    def __init__(self, krig: _NoisyKriging, w: NDArray[np.float64]) -> None:
        self.krig, self.w = krig, w

    def predict(self, x: NDArray[np.float64], return_std: bool = False) -> Any:
        return self.krig.predict_total(np.atleast_2d(x) @ self.w, return_std=return_std)


class _OnU:
    """The subspace kriging seen from ``u``, for the region search of
    :mod:`flutterrisk.surrogates.active` (``fit``, ``predict``, ``gp`` on ``u``)."""

    def __init__(self, krig: _NoisyKriging, w: NDArray[np.float64]) -> None:
        self.krig, self.w = krig, w

    def fit(self, u: NDArray[np.float64], g: NDArray[np.float64]) -> None:
        self.krig.fit(u @ self.w, g)

    def predict(self, u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.krig.predict(u @ self.w)

    @property
    def gp(self) -> _UGP:
        return _UGP(self.krig, self.w)


def estimate_pof_subspace(
    ls: Any,
    subspace: Any,
    *,
    target_cov: float,
    rng: np.random.Generator,
    n_initial: int | None,
    n_candidates: int,
    max_candidates: int,
    n_verify: int | None,
    candidates: NDArray[np.float64] | None,
    result: Callable[..., Any],
    budget_exhausted: type[Exception],
    max_restarts: int = 4,
    noise: str = "single",
    mean: str = "constant",
) -> Any:
    """The subspace variant behind :func:`flutterrisk.surrogates.active.estimate_pof`.

    ``ls`` is the counting limit state of ``estimate_pof``; ``result`` builds its
    :class:`~flutterrisk.surrogates.active.ActiveLearningResult` from
    ``(ls, state, converged, history)``.
    """
    n_dim = ls.n_dim
    w = _as_subspace(subspace, n_dim)
    d = w.shape[1]
    n_init = max(12, 4 * d + 2) if n_initial is None else int(n_initial)
    n_ver = max(4, 2 * d) if n_verify is None else int(n_verify)
    fixed = candidates is not None
    pop = (np.asarray(candidates, dtype=float) if fixed
           else rng.standard_normal((int(n_candidates), n_dim)))
    z = pop @ w
    called = np.zeros(pop.shape[0], dtype=bool)
    g_of = np.full(pop.shape[0], np.nan)
    if noise not in ("single", "local"):
        raise InputError(f"subspace_noise must be 'single' or 'local', got {noise!r}")
    if mean not in ("constant", "linear"):
        raise InputError(f"subspace_mean must be 'constant' or 'linear', got {mean!r}")
    krig = _NoisyKriging(d, rng, local=noise == "local", linear=mean == "linear")
    history: list[dict[str, float]] = []
    state: dict[str, Any] = {"method": "ak-mcs-subspace", "pop": pop, "center": None,
                             "centers": None, "mix": None, "pof": math.nan, "cov": math.inf,
                             "restarts": [], "flags": [], "u_stop": 2.0, "n_verify": n_ver}
    onu = _OnU(krig, w)
    wts = np.ones(pop.shape[0])  # importance weights phi / h of the candidates

    def explore_draw(rng: np.random.Generator, n: int, s: float) -> NDArray[np.float64]:
        # inflated along the subspace only: the rest keeps the noise the model assumes
        xi = rng.standard_normal((n, n_dim))
        return np.asarray(xi + (s * rng.standard_normal((n, d)) - xi @ w) @ w.T, dtype=float)

    def new_population(n: int) -> None:
        nonlocal pop, z, called, g_of, wts
        # centres in the subspace (the design-point search leaves the rest at ~0)
        _set_mixture(state, (state["centers"] @ w) @ w.T)
        pop = _draw(rng, n, n_dim, state)
        z = pop @ w
        called = np.zeros(n, dtype=bool)
        g_of = np.full(n, np.nan)
        wts = _is_weights(pop, state)
        state["pop"] = pop
        cache.clear()

    def start_is() -> None:
        """Importance sampling in the subspace: the kriging's design points (a region
        search as in the full space, on subspace-inflated explorations)."""
        mu, _ = krig.predict(z)
        start = pop[int(np.argmin(mu))]
        c = _dp_from(onu, start)
        c = (c @ w) @ w.T
        if float(np.linalg.norm(c)) <= 1e-12:
            c = start
        state["centers"], state["mix"], state["center"] = c[None, :], np.ones(1), c
        state["method"] = "ak-is-subspace"
        state["explore_draw"] = explore_draw
        state["accept_noise"] = 2.0 * krig.noise_sd
        _explore(ls, onu, state, rng, n_candidates, first=True)
        new_population(int(n_candidates))

    def call(idx: NDArray[np.int64]) -> None:
        idx = idx[~called[idx]]
        if idx.size == 0:
            return
        g = ls(pop[idx])
        idx = idx[: g.size]
        g_of[idx] = g
        called[idx] = True

    cache: dict[str, Any] = {}

    def estimate(full: bool = True) -> tuple[float, float, NDArray[np.float64]]:
        # a full prediction of the population, or (cheap pass) only of the candidates
        # that mattered at the last full one: those far on either side of the limit
        # state (p below 1e-12 or above 1 - 1e-12 even at mu -+ 4 s_f) keep their
        # values; every stopping decision is confirmed by a full pass
        full = full or cache.get("n") != z.shape[0]
        if full:
            mu, sf = krig.predict(z)
            cache.update(n=z.shape[0], mu=mu, sf=sf)
        else:
            mu, sf = cache["mu"], cache["sf"]
            idx = cache["watch"]
            if idx.size:  # (none watched: every candidate is far from the limit state)
                mu[idx], sf[idx] = krig.predict(z[idx])
        if full or "sn" not in cache or cache["sn"].shape[0] != z.shape[0]:
            cache["sn"] = np.maximum(krig.noise_at(z), 1e-300)
        elif krig.local and cache["watch"].size:
            idx = cache["watch"]
            cache["sn"][idx] = np.maximum(krig.noise_at(z[idx]), 1e-300)
        sn = cache["sn"]
        far = (special.ndtr(-(mu - 4 * sf) / sn) < 1e-12) | (special.ndtr(-(mu + 4 * sf) / sn)
                                                             > 1 - 1e-12)
        if full:
            cache["watch"] = np.flatnonzero(~far)
        p, lo, hi = _probabilities(mu, sf, sn)
        known = called
        p = np.where(known, (g_of <= 0).astype(float), p)
        lo = np.where(known, p, lo)
        hi = np.where(known, p, hi)
        pf = float(np.mean(wts * p))
        cache["p"] = p
        state["mu_pop"] = mu
        contrib = np.where(known, -1.0, wts * (hi - lo))
        isw = None if state["centers"] is None else wts
        return pf, krig.epistemic_sd(z, np.flatnonzero(contrib > 1e-9), rng,
                                     weights=isw) / z.shape[0], contrib

    try:
        k0 = min(n_init, pop.shape[0])
        # a fixed population may be ordered (e.g. sorted runs): a random initial design
        call(np.sort(rng.choice(pop.shape[0], k0, replace=False)) if fixed else np.arange(k0))
        verified = False
        while True:
            u_doe, g_doe = ls.doe()
            krig.fit(u_doe @ w, g_doe)
            pf, epi_sd, contrib = estimate(full=False)
            n = pop.shape[0]
            cov_e = epi_sd / pf if pf > 0 else math.inf
            if cov_e <= 0.5 * target_cov and pf > 0:
                pf, epi_sd, contrib = estimate(full=True)
                cov_e = epi_sd / pf if pf > 0 else math.inf
            cov_s = _weighted_cov(cache["p"], wts)
            state["pof"], state["cov"] = pf, math.hypot(cov_s, cov_e)
            history.append({"n_calls": ls.n_calls, "pof": pf, "cov_epistemic": cov_e,
                            "cov_sampling": cov_s, "noise_sd": krig.noise_sd,
                            "n_candidates": n})
            if cov_e > 0.5 * target_cov or pf == 0.0:
                if not np.any(contrib > 0):
                    if pf == 0.0 and not fixed and state["centers"] is None:
                        start_is()  # no failure anywhere near: importance sampling
                        verified = False
                        continue
                    break  # every candidate evaluated
                call(np.array([int(np.argmax(contrib))]))
                verified = False
                continue
            if not verified:
                far = _farthest_indices(z, u_doe @ w, n_ver, rng, exclude=called)
                if far.size:
                    m_far, s_far = krig.predict(z[far])
                    call(far)
                    tot = np.sqrt(s_far ** 2 + krig.noise_at(z[far]) ** 2)
                    ok = np.abs(g_of[far] - m_far) <= 3.0 * tot
                    verified = bool(np.all(ok))
                    if not verified:
                        continue
                verified = True
            # the sampling share of the target: total sqrt(s^2 + e^2) <= target_cov
            s_target = math.sqrt(target_cov ** 2 - min(cov_e, 0.5 * target_cov) ** 2)
            if cov_s > s_target and not fixed:
                need = math.ceil(n * 1.05 * (cov_s / s_target) ** 2)
                if need > max_candidates and state["centers"] is None:
                    # too small for Monte Carlo candidates: importance sampling
                    start_is()
                    verified = False
                    continue
                if need > max_candidates:
                    if n >= max_candidates:
                        warnings.warn(f"estimate_pof: sampling c.o.v. {cov_s:.3g} above "
                                      f"target_cov with the largest population "
                                      f"({max_candidates}); raise max_candidates",
                                      RuntimeWarning, stacklevel=3)
                        return result(ls, state, True, history)
                    need = max_candidates
                new = _draw(rng, need - n, n_dim, state)
                pop = np.vstack([pop, new])
                z = pop @ w
                called = np.concatenate([called, np.zeros(new.shape[0], dtype=bool)])
                g_of = np.concatenate([g_of, np.full(new.shape[0], np.nan)])
                wts = np.concatenate([wts, _is_weights(new, state)])
                state["pop"] = pop
                verified = False
                continue
            if cov_s > s_target:
                warnings.warn(f"estimate_pof: sampling c.o.v. {cov_s:.3g} of the fixed "
                              f"population of {n} candidates is above target_cov",
                              RuntimeWarning, stacklevel=3)
            restarts = state["restarts"]
            if (state["centers"] is not None and len(restarts) < max_restarts
                    and (not restarts or restarts[-1] > 0)):
                found, changed = _explore(ls, onu, state, rng, n_candidates)
                restarts.append(found)
                if changed:
                    new_population(n)
                    verified = False
                    continue
            return result(ls, state, True, history)
        return result(ls, state, True, history)
    except budget_exhausted:
        warnings.warn(f"estimate_pof: max_calls = {ls.max_calls} reached before the stopping "
                      "rule held; the estimate is not converged", RuntimeWarning,
                      stacklevel=3)
        u_doe, g_doe = ls.doe()
        krig.fit(u_doe @ w, g_doe)
        pf, epi_sd, _ = estimate()
        cov_s = _weighted_cov(cache["p"], wts)
        state["pof"] = pf
        state["cov"] = math.hypot(cov_s, epi_sd / pf) if pf > 0 else math.inf
        return result(ls, state, False, history)

