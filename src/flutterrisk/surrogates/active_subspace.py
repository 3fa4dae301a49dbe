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
* a fixed population is the object whose POF is wanted, and there the noise of a
  candidate is resolved by calling it: after the rules above hold, every candidate
  with ``U = |mu| / sqrt(s_f^2 + s_n^2) < u_stop`` (2 by default) is evaluated too
  (``_SubspaceLoop.resolve_step``), so that the estimate rests on the model only where
  the model is sure of the sign;
* guard: when the rules hold, ``n_verify`` candidates farthest (in ``z``) from the
  design are evaluated; if any lies more than 3 predictive standard deviations from
  the kriging mean, they join the design and learning goes on.

The c.o.v. reported is ``sqrt(sampling^2 + epistemic^2)``. Small POFs (a population
above ``max_candidates``): importance sampling, a mixture over the kriging's design
points in the subspace (``"ak-is-subspace"``), found by the full-space region search
on explorations inflated along the subspace only; its design-point searches run on the
subspace coordinates ``z`` with the kriging's closed-form gradient
(``_SubspaceLoop.design_point_search``).

The loop is :class:`~flutterrisk.surrogates.active.AKLoop`; ``_SubspaceLoop`` here
replaces its estimator, learning, guard and population steps.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import special
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active import AKLoop, rbf_gp_mean_gradient

__all__ = ["SubspaceKrigingPrediction", "estimate_pof_subspace", "subspace_kriging_prediction"]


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

    def mean_grad(self, z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The kriging mean at one point ``z`` (d,) and its gradient in ``z``, in closed
        form: ``ys k(z, Z) alpha + ym`` plus the trend, ``k`` the fitted constant times
        the ARD RBF (the white kernel adds nothing away from the design; with ``local``,
        the heteroscedastic refit's kernel). The subspace design-point searches' SLSQP
        constraint and Jacobian; finite differences in ``u`` cost ``n_dim + 1``
        predictions a step (most of a 100-D run's 350 s, issue 25)."""
        assert self.gp is not None
        gp = self._loc["gp"] if self._loc is not None else self.gp
        kf = gp.kernel_ if self._loc is not None else gp.kernel_.k1  # constant * RBF
        mu_gp, grad = rbf_gp_mean_gradient(gp, kf, z)
        mu = mu_gp + float(self.trend(z[None, :])[0])
        if self.linear:
            grad = grad + self.beta[1:]
        return mu, np.asarray(grad, dtype=float)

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
    :mod:`flutterrisk.surrogates.active` (``fit``, ``predict``, ``gp``, ``mean_grad``
    on ``u``)."""

    def __init__(self, krig: _NoisyKriging, w: NDArray[np.float64]) -> None:
        self.krig, self.w = krig, w

    def fit(self, u: NDArray[np.float64], g: NDArray[np.float64]) -> None:
        self.krig.fit(u @ self.w, g)

    def predict(self, u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.krig.predict(u @ self.w)

    def mean_grad(self, u: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        m, gz = self.krig.mean_grad(u @ self.w)
        return m, np.asarray(self.w @ gz, dtype=float)

    @property
    def gp(self) -> _UGP:
        return _UGP(self.krig, self.w)


class _OnZ:
    """The subspace kriging on its own coordinates ``z``, for the design-point searches
    (``gp.predict`` and the closed-form ``mean_grad``): a design point ``argmin |u|``
    subject to ``mu(u W) <= 0`` has no part outside the subspace, so it is searched in
    the ``d`` coordinates ``z`` and lifted back, ``u = z W^T``."""

    def __init__(self, krig: _NoisyKriging) -> None:
        self.krig = krig

    @property
    def gp(self) -> _OnZ:
        return self

    def predict(self, z: NDArray[np.float64], return_std: bool = False) -> Any:
        return self.krig.predict_total(np.atleast_2d(z), return_std=return_std)

    def mean_grad(self, z: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        return self.krig.mean_grad(z)


class _SubspaceLoop(AKLoop):
    """:class:`~flutterrisk.surrogates.active.AKLoop` with the noisy kriging on
    ``z = u W``: the probabilistic estimator and its epistemic band, the band as the
    learning function, the 3-sigma guard, the sampling share of the target (see the
    module docstring). Its candidates keep their evaluated values (``called``,
    ``g_of``) and importance weights (``wts``)."""

    def __init__(self, ls: Any, krig: _NoisyKriging, w: NDArray[np.float64],
                 rng: np.random.Generator, *, pop: NDArray[np.float64], fixed: bool,
                 **kw: Any) -> None:
        super().__init__(ls, krig, rng, candidates=pop, **kw)
        self.fixed = fixed
        self.nkrig, self.w = krig, w
        self.ukrig = _OnU(krig, w)
        self.zkrig = _OnZ(krig)
        self.kind = "ak-mcs-subspace"
        self.z = pop @ w
        self.called = np.zeros(pop.shape[0], dtype=bool)
        self.g_of = np.full(pop.shape[0], np.nan)
        self.wts = np.ones(pop.shape[0])  # importance weights phi / h of the candidates
        self.cache: dict[str, Any] = {}
        self.cov_e = self.cov_s = math.inf
        self.contrib = np.zeros(0)

    def design_point_search(self, start: NDArray[np.float64], krig: Any = None
                            ) -> tuple[NDArray[np.float64], bool]:
        """The kriging's local design point from ``start``, searched in the subspace
        coordinates ``z = start W`` and lifted back to ``u`` (its part outside the
        subspace is zero), and whether the search converged.

        Why: searched in ``u`` (100-D, finite differences, from exploration candidates
        whose part outside the subspace has norm ~10) the search ended near its start,
        and the refinement accepted that point (on the limit state, and the search from
        it did not move): on the 100-D parabola of issue 25 the other design point's
        region came out at ``|u|`` 9.1-9.9 (``|z|`` 4.4-5.0, 7.9-8.6 outside), and the
        mixture dropped it as negligible (``Phi(-9.1)`` is far below ``_REGION_FLOOR``
        of the first region's ``Phi(-4.6)``): one region, half the POF, and no new
        region reported, so trusted.

        Parameters
        ----------
        start : ndarray (n_dim,)
            Start of the search (dimensionless, standard-normal space).
        krig : object, optional
            Not used (the search is always on the subspace kriging).

        Returns
        -------
        tuple (ndarray (n_dim,), bool)
            The design point in ``u`` (in the span of the subspace) and whether the
            search converged.
        """
        w = self.w
        z, ok = super().design_point_search(np.asarray(start, dtype=float) @ w, self.zkrig)
        return np.asarray(z @ w.T, dtype=float), ok

    def initial_design(self) -> None:
        """Call the limit state at ``n_initial`` candidates (a random choice of a fixed
        population, which may be ordered, e.g. sorted runs)."""
        k0 = min(self.n_init, self.pop.shape[0])
        self.call(np.sort(self.rng.choice(self.pop.shape[0], k0, replace=False))
                  if self.fixed else np.arange(k0))

    def fit(self) -> None:
        """Refit the noisy kriging on the subspace coordinates of the design."""
        u, g = self.ls.doe()
        self.nkrig.fit(u @ self.w, g)
        self.u_doe = u

    def call(self, idx: NDArray[np.int64]) -> None:
        """Evaluate the candidates ``idx`` not evaluated yet.

        Parameters
        ----------
        idx : ndarray of int
            Candidate indices.
        """
        idx = idx[~self.called[idx]]
        if idx.size == 0:
            return
        g = self.ls(self.pop[idx])
        idx = idx[: g.size]
        self.g_of[idx] = g
        self.called[idx] = True

    def new_population(self, n: int) -> None:
        """``n`` draws of the mixture rebuilt on the centres' subspace parts (the
        design-point search leaves the rest at ~0).

        Parameters
        ----------
        n : int
            Population size.
        """
        assert self.centers is not None
        self.set_mixture((self.centers @ self.w) @ self.w.T)
        self.pop = self.draw(n)
        self.z = self.pop @ self.w
        self.called = np.zeros(n, dtype=bool)
        self.g_of = np.full(n, np.nan)
        self.wts = self.is_weights(self.pop)
        self.cache.clear()

    def _explore_draw(self, rng: np.random.Generator, n: int, s: float
                      ) -> NDArray[np.float64]:
        # inflated along the subspace only: the rest keeps the noise the model assumes
        w = self.w
        xi = rng.standard_normal((n, self.ls.n_dim))
        return np.asarray(xi + (s * rng.standard_normal((n, w.shape[1])) - xi @ w) @ w.T,
                          dtype=float)

    def start_is(self) -> None:
        """Importance sampling in the subspace: the kriging's design points (a region
        search as in the full space, on subspace-inflated explorations)."""
        w = self.w
        mu, _ = self.nkrig.predict(self.z)
        start = self.pop[int(np.argmin(mu))]
        c, ok = self.design_point_search(start)
        c = (c @ w) @ w.T
        if float(np.linalg.norm(c)) <= 1e-12:
            c, ok = start, False
        if not ok:
            self.unconverged.append(c)
        self.centers, self.mix, self.center = c[None, :], np.ones(1), c
        self.kind = "ak-is-subspace"
        self.explore_draw = self._explore_draw
        self.accept_noise = 2.0 * self.nkrig.noise_sd
        self.region_search(first=True)
        self.new_population(int(self.n_candidates))

    def estimate_band(self, full: bool = True) -> tuple[float, float, NDArray[np.float64]]:
        """``P_f``, the epistemic sd of ``P_f`` and each candidate's band contribution.

        A full prediction of the population, or (cheap pass) only of the candidates
        that mattered at the last full one: those far on either side of the limit state
        (``p`` below 1e-12 or above 1 - 1e-12 even at ``mu -+ 4 s_f``) keep their
        values; every stopping decision is confirmed by a full pass.

        Parameters
        ----------
        full : bool
            Predict every candidate.

        Returns
        -------
        tuple (float, float, ndarray)
        """
        krig, z, cache = self.nkrig, self.z, self.cache
        mu, sf, sn = self._predict_cached(full or cache.get("n") != z.shape[0])
        p, lo, hi = _probabilities(mu, sf, sn)
        known = self.called
        p = np.where(known, (self.g_of <= 0).astype(float), p)
        lo = np.where(known, p, lo)
        hi = np.where(known, p, hi)
        pf = float(np.mean(self.wts * p))
        cache["p"] = p
        self.mu_pop = mu
        contrib = np.where(known, -1.0, self.wts * (hi - lo))
        isw = None if self.centers is None else self.wts
        return pf, krig.epistemic_sd(z, np.flatnonzero(contrib > 1e-9), self.rng,
                                     weights=isw) / z.shape[0], contrib

    def _predict_cached(self, full: bool) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                   NDArray[np.float64]]:
        """Mean, latent sd and noise sd of every candidate (a full or a cheap pass)."""
        krig, z, cache = self.nkrig, self.z, self.cache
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
        return mu, sf, sn

    def learning_step(self) -> str | None:
        """Estimate (cheap pass, full when the epistemic c.o.v. is met); while the
        epistemic c.o.v. is above ``target_cov / 2`` call ``g`` at the widest band.

        Returns
        -------
        str or None
            "again" after a call (or the switch to importance sampling), "done" when
            every candidate is evaluated, None when the epistemic target is met.
        """
        target = self.target_cov
        pf, epi_sd, contrib = self.estimate_band(full=False)
        cov_e = epi_sd / pf if pf > 0 else math.inf
        if cov_e <= 0.5 * target and pf > 0:
            pf, epi_sd, contrib = self.estimate_band(full=True)
            cov_e = epi_sd / pf if pf > 0 else math.inf
        cov_s = _weighted_cov(self.cache["p"], self.wts)
        self.pof, self.cov = pf, math.hypot(cov_s, cov_e)
        self.cov_e, self.cov_s = cov_e, cov_s
        self.history.append({"n_calls": self.ls.n_calls, "pof": pf, "cov_epistemic": cov_e,
                             "cov_sampling": cov_s, "noise_sd": self.nkrig.noise_sd,
                             "n_candidates": self.pop.shape[0]})
        if cov_e > 0.5 * target or pf == 0.0:
            if not np.any(contrib > 0):
                if pf == 0.0 and not self.fixed and self.centers is None:
                    self.start_is()  # no failure anywhere near: importance sampling
                    self.verified = False
                    return self.AGAIN
                return self.DONE  # every candidate evaluated
            self.call(np.array([int(np.argmax(contrib))]))
            self.verified = False
            return self.AGAIN
        if self.fixed:
            return self.resolve_step()
        return None

    def resolve_step(self) -> str | None:
        """A fixed population: call the unevaluated candidate of smallest
        ``U = |mu| / sqrt(s_f^2 + s_n^2)`` while ``U < u_stop``.

        Why: a fixed population (e.g. the runs of a store) is the object whose POF is
        wanted, and each of its candidates has one definite ``g``, so the model's noise
        is not irreducible there: calling a candidate resolves it. Left to the model,
        the candidates in doubt carry the kriging mean's error near the limit state,
        which differs from store to store. On seven tail-gen 2 stores (six of 1000
        runs, one of 300; m 1.85, 6 seeds each, ``bench_active_tail.py
        --store-oracle``) the ratio to the store's own count was 0.967-1.056 per store
        without this step (over the 42 runs mean 1.030, sd 0.038, rms error 0.048) and
        0.985-1.015 with it (mean 1.005, sd 0.012, rms error 0.013), for 98 calls a run
        instead of 77; ``u_stop = 3`` gave 1.000-1.001 with 128 (issue 25, sec. 3;
        docs/DESIGN.md).

        Returns
        -------
        str or None
            "again" after a call, None when every unevaluated candidate has
            ``U >= u_stop``.
        """
        cache = self.cache
        mu, sf, sn = cache["mu"], cache["sf"], cache["sn"]
        u = np.abs(mu) / np.sqrt(sf * sf + sn * sn)
        u = np.where(self.called, np.inf, u)
        j = int(np.argmin(u))
        if u[j] >= self.u_stop:
            return None
        self.call(np.array([j]))
        self.verified = False
        return self.AGAIN

    def verify_step(self) -> str | None:
        """The guard: ``g`` at ``n_verify`` candidates farthest (in ``z``) from the
        design; one more than 3 predictive sd from the kriging mean sends the loop back.

        Returns
        -------
        str or None
            "again" if a point was off, else None.
        """
        if self.verified:
            return None
        z, krig = self.z, self.nkrig
        far = self.farthest(z, self.u_doe @ self.w, self.n_verify, exclude=self.called)
        if far.size:
            m_far, s_far = krig.predict(z[far])
            self.call(far)
            tot = np.sqrt(s_far ** 2 + krig.noise_at(z[far]) ** 2)
            self.verified = bool(np.all(np.abs(self.g_of[far] - m_far) <= 3.0 * tot))
            if not self.verified:
                return self.AGAIN
        self.verified = True
        return None

    def population_step(self) -> str | None:
        """Grow the population until the sampling c.o.v. meets its share of the target
        ``sqrt(target^2 - epistemic^2)`` (importance sampling when that needs more than
        ``max_candidates``); a fixed population only warns.

        Returns
        -------
        str or None
            "again" (new candidates), "done" (the largest population cannot meet it),
            None.
        """
        n, cov_s = self.pop.shape[0], self.cov_s
        s_target = math.sqrt(self.target_cov ** 2 - min(self.cov_e, 0.5 * self.target_cov) ** 2)
        if cov_s > s_target and not self.fixed:
            need = math.ceil(n * 1.05 * (cov_s / s_target) ** 2)
            if need > self.max_candidates and self.centers is None:
                # too small for Monte Carlo candidates: importance sampling
                self.start_is()
                self.verified = False
                return self.AGAIN
            if need > self.max_candidates:
                if n >= self.max_candidates:
                    self.warn(f"estimate_pof: sampling c.o.v. {cov_s:.3g} above target_cov "
                          f"with the largest population ({self.max_candidates}); raise "
                          "max_candidates")
                    return self.DONE
                need = self.max_candidates
            self._grow(need - n)
            return self.AGAIN
        if cov_s > s_target:
            self.warn(f"estimate_pof: sampling c.o.v. {cov_s:.3g} of the fixed population of "
                  f"{n} candidates is above target_cov")
        return None

    def _grow(self, extra: int) -> None:
        """``extra`` more draws of the importance density (or standard normal)."""
        new = self.draw(extra)
        self.pop = np.vstack([self.pop, new])
        self.z = self.pop @ self.w
        self.called = np.concatenate([self.called, np.zeros(new.shape[0], dtype=bool)])
        self.g_of = np.concatenate([self.g_of, np.full(new.shape[0], np.nan)])
        self.wts = np.concatenate([self.wts, self.is_weights(new)])
        self.verified = False

    def budget_stop(self) -> Any:
        """The result when ``max_calls`` ended the learning (estimated again).

        Returns
        -------
        ActiveLearningResult
        """
        self.warn(f"estimate_pof: max_calls = {self.ls.max_calls} reached before the stopping "
              "rule held; the estimate is not converged")
        u, g = self.ls.doe()
        self.nkrig.fit(u @ self.w, g)
        pf, epi_sd, _ = self.estimate_band()
        cov_s = _weighted_cov(self.cache["p"], self.wts)
        self.pof = pf
        self.cov = math.hypot(cov_s, epi_sd / pf) if pf > 0 else math.inf
        return self.make_result(self, False)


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
    u_stop: float = 2.0,
) -> Any:
    """The subspace variant behind :func:`flutterrisk.surrogates.active.estimate_pof`.

    Parameters
    ----------
    ls : object
        The counting limit state of ``estimate_pof`` (``ls(u)``, ``ls.doe()``,
        ``ls.n_dim``, ``ls.n_calls``, ``ls.max_calls``).
    subspace : array (n_dim, d)
        Directions spanning the subspace (orthonormalised here).
    target_cov : float
        Target total c.o.v. (sampling and epistemic).
    rng : numpy.random.Generator
        Every random draw.
    n_initial : int or None
        Initial design size; default ``max(12, 4 d + 2)``.
    n_candidates : int
        Initial candidate population.
    max_candidates : int
        Largest candidate population.
    n_verify : int or None
        Points of each verification batch; default ``max(4, 2 d)``.
    candidates : array (N, n_dim) or None
        A fixed candidate population.
    result : callable
        ``result(loop, converged)`` builds the
        :class:`~flutterrisk.surrogates.active.ActiveLearningResult`
        (:meth:`~flutterrisk.surrogates.active.AKLoop.result`).
    budget_exhausted : type of Exception
        What ``ls`` raises when its budget is spent.
    max_restarts : int
        Most region-search restarts of the importance-sampling variant.
    noise : {"single", "local"}
        Noise model of the kriging (:class:`_NoisyKriging`).
    mean : {"constant", "linear"}
        Mean model of the kriging.
    u_stop : float
        A fixed population: every candidate with ``|mu| / sqrt(s_f^2 + s_n^2)`` below
        it is evaluated (:meth:`_SubspaceLoop.resolve_step`; 0 turns that off). The
        region searches' threshold too.

    Returns
    -------
    ActiveLearningResult
        Method ``"ak-mcs-subspace"`` or ``"ak-is-subspace"``.

    Raises
    ------
    InputError
        A bad subspace, ``noise`` or ``mean``.
    """
    n_dim = ls.n_dim
    w = _as_subspace(subspace, n_dim)
    d = w.shape[1]
    n_init = max(12, 4 * d + 2) if n_initial is None else int(n_initial)
    n_ver = max(4, 2 * d) if n_verify is None else int(n_verify)
    fixed = candidates is not None
    pop = (np.asarray(candidates, dtype=float) if fixed
           else rng.standard_normal((int(n_candidates), n_dim)))
    if noise not in ("single", "local"):
        raise InputError(f"subspace_noise must be 'single' or 'local', got {noise!r}")
    if mean not in ("constant", "linear"):
        raise InputError(f"subspace_mean must be 'constant' or 'linear', got {mean!r}")
    krig = _NoisyKriging(d, rng, local=noise == "local", linear=mean == "linear")
    loop = _SubspaceLoop(ls, krig, w, rng, pop=pop, fixed=fixed, target_cov=target_cov,
                         n_initial=n_init, n_candidates=int(n_candidates),
                         max_candidates=int(max_candidates), n_verify=n_ver,
                         max_restarts=int(max_restarts), budget_exhausted=budget_exhausted,
                         make_result=result, u_stop=float(u_stop))
    return loop.run()


@dataclass(frozen=True)
class SubspaceKrigingPrediction:
    """The subspace kriging at points (:func:`subspace_kriging_prediction`).

    Attributes
    ----------
    mean : ndarray (m,)
        Kriging mean of the limit state (limit-state units).
    sd_latent : ndarray (m,)
        The kriging's standard deviation, noise-free (limit-state units).
    sd_noise : ndarray (m,)
        The noise's, ``s_n(z)`` (limit-state units).
    p_fail : ndarray (m,)
        ``Phi(-mu / sqrt(s_f^2 + s_n^2))``: the probability the point fails.
    """

    mean: NDArray[np.float64]
    sd_latent: NDArray[np.float64]
    sd_noise: NDArray[np.float64]
    p_fail: NDArray[np.float64]

    def to_dict(self) -> dict[str, NDArray[np.float64]]:
        """``{"mean", "sd_latent", "sd_noise", "p_fail"}`` (the arrays)."""
        return {"mean": self.mean, "sd_latent": self.sd_latent, "sd_noise": self.sd_noise,
                "p_fail": self.p_fail}


def subspace_kriging_prediction(
    z_design: NDArray[np.float64], g_design: NDArray[np.float64], z: NDArray[np.float64],
    *, noise: str = "single", mean: str = "constant", seed: int = 0,
) -> SubspaceKrigingPrediction:
    """The kriging model of :func:`estimate_pof_subspace` fitted on a design, at points.

    For diagnostics of a finished run (e.g. refit on its ``doe`` projected on the
    subspace and compare with known limit-state values elsewhere).

    Parameters
    ----------
    z_design : ndarray (n, d)
        Subspace coordinates of the design points (dimensionless, ``u W`` with ``W``
        orthonormal).
    g_design : ndarray (n,)
        Limit-state values there (dimensionless).
    z : ndarray (m, d)
        Coordinates to predict at.
    noise, mean : str
        The model's noise and mean, as in :func:`estimate_pof_subspace`.
    seed : int
        Seed of the hyper-parameter search's restarts.

    Returns
    -------
    SubspaceKrigingPrediction
        ``mean``, ``sd_latent`` (the kriging's, noise-free), ``sd_noise`` (``s_n(z)``)
        and ``p_fail`` (``Phi(-mu / sqrt(s_f^2 + s_n^2))``), each ndarray (m,), in
        limit-state units except ``p_fail`` (a probability).

    Raises
    ------
    InputError
        A bad ``noise`` or ``mean``, or design arrays of mismatched shapes.
    """
    if noise not in ("single", "local"):
        raise InputError(f"noise must be 'single' or 'local', got {noise!r}")
    if mean not in ("constant", "linear"):
        raise InputError(f"mean must be 'constant' or 'linear', got {mean!r}")
    zd = np.asarray(z_design, dtype=float)
    gd = np.asarray(g_design, dtype=float)
    zp = np.asarray(z, dtype=float)
    if zd.ndim != 2 or gd.shape != (zd.shape[0],) or zp.ndim != 2 or zp.shape[1] != zd.shape[1]:
        raise InputError(f"z_design (n, d), g_design (n,) and z (m, d) expected, got "
                         f"{zd.shape}, {gd.shape} and {zp.shape}")
    kr = _NoisyKriging(zd.shape[1], np.random.default_rng(seed), local=noise == "local",
                       linear=mean == "linear")
    kr.fit(zd, gd)
    mu, sf = kr.predict(zp)
    sn = kr.noise_at(zp)
    p, _, _ = _probabilities(mu, sf, sn)
    return SubspaceKrigingPrediction(mean=mu, sd_latent=sf, sd_noise=sn, p_fail=p)
