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
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "LimitState",
    "SurrogateOracle",
    "four_branch",
    "four_branch_pof",
    "linear",
    "parabolic",
    "series_linear",
    "series_linear_pof",
]

LimitState = Callable[[NDArray[np.float64]], NDArray[np.float64]]

_SQ2 = math.sqrt(2.0)


def linear(beta: float) -> LimitState:
    """``g = beta - sum(u) / sqrt(n_dim)``: ``P_f = Phi(-beta)`` in any dimension.

    Parameters
    ----------
    beta : float
        Reliability index (distance of the plane from the origin, in ``u`` units).

    Returns
    -------
    callable
        ``g(u)``, rows of standard-normal inputs in, one value a row out.
    """
    return lambda u: beta - u.sum(axis=1) / math.sqrt(u.shape[1])


def four_branch(k: float, b: float = 3.0) -> LimitState:
    """The two-dimensional four-branch series system (Waarts 2000; Echard, Gayton &
    Lemaire 2011, Struct. Safety 33:145, example 1, where ``b = 3``): four failure
    regions. Larger ``b`` and ``k`` move them out (smaller POFs); the exact POF is
    :func:`four_branch_pof`.

    Parameters
    ----------
    k : float
        Threshold of the two linear branches (their design points at ``|u| = k / 2``).
    b : float
        Threshold of the two curved branches (design points at ``|u| = b``).

    Returns
    -------
    callable
        ``g(u)`` of two standard-normal inputs (rows), one value a row.
    """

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

    Parameters
    ----------
    k, b : float
        As in :func:`four_branch`.

    Returns
    -------
    float
        ``P[g(U) <= 0]``.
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
    point ``beta_i a_i``. Exact POF: :func:`series_linear_pof`.

    Parameters
    ----------
    betas : sequence of float
        Reliability index of each branch.
    directions : array (n_dim, len(betas))
        Direction of each branch (columns; normalised here).

    Returns
    -------
    callable
        ``g(u)``, rows of ``n_dim`` standard-normal inputs in, one value a row out.

    Raises
    ------
    ValueError
        ``directions`` not of shape ``(n_dim, len(betas))``.
    """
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
    caller's tolerance).

    Parameters
    ----------
    betas, directions
        As in :func:`series_linear`.

    Returns
    -------
    float
        ``P[g(U) <= 0]``.
    """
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
    ``P_f = int phi(u1) Phi(kappa u1^2 - b) du1``.

    Parameters
    ----------
    b : float
        Distance of the vertex from the origin (along ``u2``).
    kappa : float
        Curvature.

    Returns
    -------
    callable
        ``g(u)``; inputs beyond the first two do not enter.
    """
    return lambda u: b - u[:, 1] - kappa * u[:, 0] ** 2


class SurrogateOracle:
    """The shipped tail surrogate's predictive draw as a limit state whose POF a direct
    Monte Carlo can compute (issue 25, sec. 2: an oracle on the tail's own case).

    The surrogate (:class:`~flutterrisk.surrogates.experts.MinOfExpertsGP` with one
    :class:`~flutterrisk.surrogates.crossing.HumpCrossingRegressor` per mechanism on a
    :class:`~flutterrisk.surrogates.linear.LinearFlutterRegressor` base, as
    ``surrogates/tail2``) gives, for the structural features ``x`` of a run, each
    mechanism's Gaussian ``N(mu_k(x), sd_k(x)^2)`` (on its hump latent where it has a
    peak, else on the speed) and its hurdle probability of a crossing ``pi_k(x)``.
    A *predictive draw* of the flutter speed is ``V_f = min_k V_k`` with
    ``V_k = speed_of_latent(mu_k + sd_k z_k, peak_k)`` where the hurdle
    ``Phi(r_k) < pi_k`` says it crosses (``+inf`` otherwise), exactly as
    :meth:`~flutterrisk.surrogates.predictive.PopulationMinOfNormals.sample` draws it.

    Here the draw's randomness is not hidden in a generator: ``z_k`` and ``r_k`` are
    inputs. The oracle is the deterministic function of the standard-normal vector
    ``u = (x, z_1..z_K, r_k for the mechanisms with a hurdle)``

        g(u) = min(V_f, v_max) / V_D - margin        (failure where g <= 0)

    so ``P[g(U) <= 0]``, ``U ~ N(0, I)``, is the population POF the surrogate predicts
    for structures with standard-normal features (the tail's field features are
    standard normal by construction), and a direct Monte Carlo of it is only a
    matter of rows. ``v_max`` (the card's, the top of the analysed speed range) caps
    ``V_f`` so the function is finite where no mechanism crosses, as the chain's
    censored runs are; for ``margin V_D < v_max`` it does not change the failure set.

    The prediction is computed here from the fitted parameters (one matrix product of
    the float32 coefficient-uncertainty factor per expert, as the model itself does),
    not through ``expert_latents``, whose input validation and domain checks cost most
    of its time: the two agree to float32 rounding of the variance term
    (tests/surrogates/test_active_oracle.py); the reason is speed (1e8 rows).

    Parameters
    ----------
    model : MinOfExpertsGP
        Fitted; every expert a ``HumpCrossingRegressor`` on a ``LinearFlutterRegressor``
        with, if any, a ``StandardScaler + LogisticRegression`` hurdle.
    v_dive : float
        ``V_D`` [the model's speed units].
    margin : float
        ``m`` of ``V_f <= m V_D``.
    v_max : float
        Cap of ``V_f`` (> ``margin * v_dive``).
    """

    def __init__(self, model: Any, *, v_dive: float, margin: float, v_max: float) -> None:
        from flutterrisk.errors import InputError

        experts = getattr(model, "experts_", None)
        if experts is None:
            raise InputError("SurrogateOracle needs a fitted MinOfExpertsGP (no experts_)")
        if not (v_dive > 0 and margin > 0 and v_max > margin * v_dive):
            raise InputError(f"SurrogateOracle needs v_dive > 0, margin > 0 and v_max > "
                             f"margin * v_dive, got {v_dive!r}, {margin!r}, {v_max!r}")
        self.v_dive, self.margin, self.v_max = float(v_dive), float(margin), float(v_max)
        self.peaks = np.asarray(model.peaks_, dtype=float)
        self.n_features = int(model.n_features_in_)
        a_cols, b, g_cols, o, nv, self.hurdle = [], [], [], [], [], []
        for k, e in enumerate(experts):
            lin = getattr(e, "expert_", None)
            if lin is None or not hasattr(lin, "sigma_factor_"):
                raise InputError(f"expert {k} is not a HumpCrossingRegressor on a "
                                 "LinearFlutterRegressor base")
            xs, xm = np.asarray(lin.x_scale_, float), np.asarray(lin.x_mean_, float)
            a = np.asarray(lin.coef_, float) / xs
            a_cols.append(a)
            b.append(float(lin.intercept_) - float(xm @ a))
            f = np.asarray(lin.sigma_factor_, float)
            g_cols.append(f / xs[:, None])
            o.append((xm / xs) @ f)
            nv.append(float(lin.noise_var_))
            clf = getattr(e, "classifier_", None)
            if clf is not None:
                sc, lr = clf.steps[0][1], clf.steps[-1][1]
                w = np.asarray(lr.coef_[0], float) / np.asarray(sc.scale_, float)
                c = float(lr.intercept_[0]) - float(np.asarray(sc.mean_, float) @ w)
                sign = 1.0 if int(list(lr.classes_).index(1)) == 1 else -1.0
                self.hurdle.append((k, sign * w, sign * c))
        self.a = np.column_stack(a_cols)  # (n_features, K)
        self.b = np.asarray(b)
        self.G = np.hstack(g_cols).astype(np.float32)  # (n_features, K n_features)
        self.o = np.concatenate(o).astype(np.float32)
        self.noise_var = np.asarray(nv)
        self.K = len(experts)
        self.n_dim = self.n_features + self.K + len(self.hurdle)

    def latents(self, x: NDArray[np.float64]
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``(mu, sd, pi)`` per row and mechanism (as ``MinOfExpertsGP.expert_latents``)."""
        n, d = x.shape[0], self.n_features
        mu = x @ self.a + self.b
        B = x.astype(np.float32) @ self.G - self.o
        var = np.empty((n, self.K))
        for k in range(self.K):
            Bk = B[:, k * d:(k + 1) * d]
            var[:, k] = np.einsum("ij,ij->i", Bk, Bk, dtype=np.float64)
        sd = np.sqrt(var + self.noise_var)
        sd = np.maximum(sd, 1e-9 * np.maximum(np.abs(mu), 1.0))
        pi = np.ones((n, self.K))
        for k, w, c in self.hurdle:
            pi[:, k] = 1.0 / (1.0 + np.exp(-(x @ w + c)))
        return mu, sd, pi

    def speeds(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """Each mechanism's drawn flutter speed ``V_k`` (``+inf``: no crossing), (n, K)."""
        from scipy import special

        from flutterrisk.surrogates.predictive import speed_of_latent

        u = np.atleast_2d(np.asarray(u, dtype=float))
        d = self.n_features
        x, z = u[:, :d], u[:, d:d + self.K]
        mu, sd, pi = self.latents(x)
        v = np.column_stack([speed_of_latent(mu[:, k] + sd[:, k] * z[:, k], float(p))
                             for k, p in enumerate(self.peaks)])
        for j, (k, _, _) in enumerate(self.hurdle):
            v[:, k] = np.where(special.ndtr(u[:, d + self.K + j]) < pi[:, k], v[:, k], np.inf)
        return v

    def __call__(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        v = np.minimum(self.speeds(u).min(axis=1), self.v_max)
        return np.asarray(v / self.v_dive - self.margin, dtype=np.float64)

    def directions(self) -> NDArray[np.float64]:
        """Directions along which ``g`` changes (a subspace for ``estimate_pof``): per
        mechanism ``(grad_x mu_k, sd_k(0) e_{z_k})`` at the nominal ``x = 0``, and per
        hurdle ``(w, e_r)``; (n_dim, K + hurdles). Read off the model's linear
        coefficients (the analogue of the chain's analytic class-speed gradients)."""
        d = self.n_features
        _, sd0, _ = self.latents(np.zeros((1, d)))
        cols = []
        for k in range(self.K):
            c = np.zeros(self.n_dim)
            c[:d], c[d + k] = self.a[:, k], sd0[0, k]
            cols.append(c)
        for j, (_, w, _) in enumerate(self.hurdle):
            c = np.zeros(self.n_dim)
            c[:d], c[d + self.K + j] = w, 1.0
            cols.append(c)
        return np.column_stack(cols)

    def conditional_pof(self, x: NDArray[np.float64], margins: Sequence[float]
                        ) -> NDArray[np.float64]:
        """``P[g <= 0 | x]`` for each row of features and each margin, (n, len(margins)):
        ``1 - prod_k (1 - pi_k Phi((c_k - mu_k) / sd_k))`` with ``c_k = m V_D`` on a
        speed and ``-(peak_k - m V_D)^2`` on a hump latent (``V_k <= v`` iff the latent
        is at most that, for ``v < peak_k``). Its mean over standard-normal ``x`` is the
        oracle's POF with the draw integrated out exactly (a second estimator of the
        same number, of smaller variance than the direct count)."""
        from scipy import special

        mu, sd, pi = self.latents(np.atleast_2d(np.asarray(x, dtype=float)))
        out = np.empty((mu.shape[0], len(margins)))
        for j, m in enumerate(margins):
            v = float(m) * self.v_dive
            log_safe = np.zeros(mu.shape[0])
            for k, p in enumerate(self.peaks):
                if math.isinf(p):
                    c = v
                elif v < p:
                    c = -(p - v) ** 2
                else:
                    raise ValueError(f"margin {m} puts m V_D at or above the peak {p}")
                pk = pi[:, k] * special.ndtr((c - mu[:, k]) / sd[:, k])
                log_safe += np.log1p(-pk)
            out[:, j] = -np.expm1(log_safe)
        return out

    def direct_pof(self, n: int, rng: np.random.Generator, margins: Sequence[float] | None
                   = None, chunk: int = 200_000) -> NDArray[np.int64]:
        """Direct Monte Carlo: failures ``V_f <= m V_D`` among ``n`` standard-normal rows,
        one count per margin (default: this oracle's), drawn and evaluated ``chunk``
        rows at a time (memory ``~ 10 chunk n_dim`` bytes). The rows are drawn in
        float32 (twice as fast; the limit state is then evaluated exactly at those
        points, a distribution differing from N(0, I) by float32 rounding only)."""
        ms = np.asarray([self.margin] if margins is None else list(margins), dtype=float)
        k = np.zeros(ms.size, dtype=np.int64)
        done = 0
        while done < n:
            m = min(chunk, n - done)
            u = rng.standard_normal((m, self.n_dim), dtype=np.float32).astype(np.float64)
            vf = np.minimum(self.speeds(u).min(axis=1), self.v_max) / self.v_dive
            k += np.count_nonzero(vf[:, None] <= ms[None, :], axis=0)
            done += m
        return k
