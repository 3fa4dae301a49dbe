"""Kriging-based active learning of a probability of failure (AK-MCS, AK-IS).

:func:`estimate_pof` estimates ``P[g(U) <= 0]`` for independent standard-normal
inputs ``U`` and a vectorised limit state ``g`` that is expensive to call (a flutter
solve: ``g = V_f / (m V_D) - 1`` or flutter speed minus an airspeed). A GP
(scikit-learn's :class:`~sklearn.gaussian_process.GaussianProcessRegressor`, ARD
squared-exponential kernel) replaces ``g`` on a Monte Carlo population of candidate
points; ``g`` is called only where the GP is unsure of the sign.

Algorithm (AK-MCS: Echard, Gayton & Lemaire 2011, *Structural Safety* 33:145-154):

1. candidates ``u_1..u_N ~ N(0, I)``; an initial design of experiments (DOE) of
   ``n_initial`` candidates;
2. fit the GP on the DOE; learning function ``U(u) = |mu(u)| / sigma(u)``; while
   ``min U < 2`` call ``g`` at the argmin and refit;
3. **guard against stopping before every failure domain is found**: when the stopping
   rule holds, ``g`` is called at ``n_verify`` candidates spread over the population
   (farthest from the DOE, i.e. the unexplored outer directions where separate
   failure regions of a series system lie); if the GP got the sign of any of them
   wrong, they join the DOE and learning goes on, otherwise the rule is accepted;
4. ``P_f = mean(mu <= 0)`` on the population; if its Monte Carlo c.o.v.
   ``sqrt((1 - P_f) / (N P_f))`` exceeds ``target_cov``, the population grows to the
   size that meets it, and learning resumes on the new candidates;
5. **small POF** (the needed population exceeds ``max_candidates``, or no failure is
   found): importance sampling around the most probable failure point of the GP
   (AK-IS: Echard, Gayton, Lemaire & Relun 2013, *Reliab. Eng. Syst. Saf.* 111:232):
   candidates ``u ~ N(u*, I)`` with weights ``phi(u) / phi(u - u*)``, same learning
   and stopping rules, c.o.v. of the weighted estimator. Several failure regions
   (issue 25): region searches on an exploration population find every design point
   the kriging cannot rule out, the importance density is a mixture over them, and
   an independent search runs after each convergence (restarts) until one finds
   nothing new; the result carries the share of each region, the Pareto k-hat of
   the weights and ``trusted``/``flags``.

The loop is :class:`AKLoop` (one step method each: initial design, fit, learning
step, guard, population/importance-sampling update, region search, result) on a
kriging behind the small :class:`Kriging` protocol; the subspace variant
(:mod:`flutterrisk.surrogates.active_subspace`) is the same loop with a noisy kriging
on subspace coordinates and its own estimator.

The c.o.v. reported is the sampling c.o.v. of the estimator given the GP's
classification of the candidates (as in Echard et al.); the classification error is
controlled by the ``U >= 2`` rule (about 2.3 % sign-error probability per candidate
at the stopping point, concentrated at the limit state).
"""

from __future__ import annotations

import math
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, special
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel

from flutterrisk.errors import InputError

_METHODS = ("auto", "mcs", "is")
#: candidates with U below this at a full prediction are re-predicted after each call
_WATCH_U = 6.0
#: the kriging's hyper-parameters are searched afresh when the design has grown by this
#: factor since the last fresh search (warm-started refits otherwise)
_FRESH_GROWTH = 1.25


def rbf_gp_mean_gradient(gp: GaussianProcessRegressor, kernel: Any, x: NDArray[np.float64]
                         ) -> tuple[float, NDArray[np.float64]]:
    """Mean of a fitted scikit-learn GP at one point and its gradient, in closed form.

    Written here because scikit-learn's ``GaussianProcessRegressor`` gives no gradient
    of its predictive mean; finite differences cost ``n_dim + 1`` predictions a step of
    a design-point search, most of a 20-D or 100-D run's time (issue 25). For the
    product kernel ``c exp(-|(x - x_i) / l|^2 / 2)`` (ARD RBF times a constant; a white
    kernel added to it changes nothing away from the training points):
    ``mu(x) = ys k(x, X) alpha + ym``, ``grad mu = -ys ((k * alpha) @ d) / l`` with
    ``d = (x - X) / l``.

    Parameters
    ----------
    gp : sklearn.gaussian_process.GaussianProcessRegressor
        Fitted (``normalize_y`` or not: its ``_y_train_mean``/``_y_train_std`` are used).
    kernel : sklearn.gaussian_process.kernels.Product
        Its fitted ``ConstantKernel * RBF`` part (``k1`` the constant, ``k2`` the RBF).
    x : ndarray, shape (n_dim,)
        The point, in the GP's input coordinates.

    Returns
    -------
    mu : float
        The predictive mean at ``x`` (the GP's target units).
    grad : ndarray, shape (n_dim,)
        Its gradient in ``x``.
    """
    scale = np.atleast_1d(kernel.k2.length_scale)
    d = (x[None, :] - gp.X_train_) / scale
    kv = float(kernel.k1.constant_value) * np.exp(-0.5 * np.sum(d * d, axis=1))
    a = np.ravel(gp.alpha_)
    ys = float(np.atleast_1d(gp._y_train_std)[0])
    ym = float(np.atleast_1d(gp._y_train_mean)[0])
    return ys * float(kv @ a) + ym, np.asarray(-ys * ((kv * a) @ d) / scale, dtype=float)


@dataclass
class ActiveLearningResult:
    """Outcome of :func:`estimate_pof`.

    Attributes
    ----------
    pof : float
        Estimated probability of failure ``P[g(U) <= 0]``.
    cov : float
        Coefficient of variation of the estimator (sampling, given the GP).
    n_calls : int
        Points at which ``limit_state`` was evaluated.
    doe : ndarray (n_calls, n_dim)
        The design of experiments (all evaluated points, in call order).
    doe_values : ndarray (n_calls,)
        ``limit_state`` at the DOE.
    method : str
        ``"ak-mcs"`` or ``"ak-is"``.
    converged : bool
        False if ``max_calls`` stopped the learning before the rules held.
    n_candidates : int
        Size of the final candidate population.
    design_point : ndarray or None
        Centre of the importance density (``"ak-is"``): the found design point of
        smallest norm.
    history : list of dict
        ``n_calls``, ``pof``, ``min_u`` after each refit.
    design_points : ndarray (K, n_dim) or None
        Every found failure region's design point (``"ak-is"``): the centres of the
        mixture importance density, smallest norm first.
    region_share : list of float
        Share of the estimate carried by each region (failing candidates assigned to
        the nearest design point, their importance weights summed), same order.
    restarts_new_regions : list of int
        For each independent region-search restart after the first search, how many
        new regions it found (a restart runs after each convergence; the last entry
        should be 0 for a trusted result).
    pareto_k : float or None
        Pareto k-hat (ArviZ, :func:`flutterrisk.reliability.tails.pareto_khat`) of the
        contributions ``w_i 1[mu_i <= 0]`` to the importance-sampling estimate; None
        for AK-MCS or when it cannot be fitted.
    k_threshold : float or None
        The sample-size dependent k-hat threshold ``min(1 - 1/log10(N), 0.7)``.
    trusted : bool
        False when a diagnostic says the estimate may miss a failure region or its
        c.o.v. cannot be believed (see ``flags``); the c.o.v. is then not an error bar.
    flags : list of str
        Why ``trusted`` is False (empty otherwise).
    negligible_design_points : ndarray (M, n_dim) or None
        Converged design points of regions found but left out of the mixture as
        negligible (FORM probability ``Phi(-|c|)`` below ``1e-3`` of the first
        region's; "found, negligible"); None if there are none. Not in :meth:`to_dict`
        (the JSON keys stay as they were).
    """

    pof: float
    cov: float
    n_calls: int
    doe: NDArray[np.float64]
    doe_values: NDArray[np.float64]
    method: str
    converged: bool
    n_candidates: int
    design_point: NDArray[np.float64] | None = None
    history: list[dict[str, float]] = field(default_factory=list)
    design_points: NDArray[np.float64] | None = None
    region_share: list[float] = field(default_factory=list)
    restarts_new_regions: list[int] = field(default_factory=list)
    pareto_k: float | None = None
    k_threshold: float | None = None
    trusted: bool = True
    flags: list[str] = field(default_factory=list)
    negligible_design_points: NDArray[np.float64] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (the DOE and the history are left out: see the attributes)."""
        return {
            "pof": self.pof, "cov": self.cov, "beta": self.beta, "n_calls": self.n_calls,
            "method": self.method, "converged": self.converged,
            "n_candidates": self.n_candidates,
            "design_point": None if self.design_point is None else
            [float(x) for x in self.design_point],
            "design_points": None if self.design_points is None else
            [[float(x) for x in c] for c in self.design_points],
            "region_share": [float(x) for x in self.region_share],
            "restarts_new_regions": [int(x) for x in self.restarts_new_regions],
            "pareto_k": self.pareto_k, "k_threshold": self.k_threshold,
            "trusted": self.trusted, "flags": list(self.flags),
        }

    @property
    def beta(self) -> float:
        """Generalised reliability index ``-Phi^-1(pof)``."""
        from scipy import special

        return float(-special.ndtri(self.pof)) if self.pof > 0 else math.inf


class _BudgetExhausted(Exception):
    pass


class _LimitState:
    """Counts and checks the calls of the user's limit state."""

    def __init__(self, func: Callable[[NDArray[np.float64]], Any], n_dim: int,
                 max_calls: int | None) -> None:
        self.func, self.n_dim, self.max_calls = func, n_dim, max_calls
        self.u: list[NDArray[np.float64]] = []
        self.g: list[NDArray[np.float64]] = []

    @property
    def n_calls(self) -> int:
        return sum(a.shape[0] for a in self.u)

    def __call__(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        u = np.atleast_2d(u)
        if self.max_calls is not None and self.n_calls + u.shape[0] > self.max_calls:
            left = self.max_calls - self.n_calls
            if left <= 0:
                raise _BudgetExhausted
            u = u[:left]
        raw = self.func(u.copy())
        try:
            g = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"limit_state must return numbers, got {type(raw).__name__}"
                             ) from None
        if g.shape == (u.shape[0], 1):
            g = g[:, 0]
        if g.shape != (u.shape[0],):
            raise InputError(f"limit_state returned shape {g.shape} for inputs of shape "
                             f"{u.shape}; it must return one value per row, shape "
                             f"({u.shape[0]},)")
        bad = ~np.isfinite(g)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"limit_state returned {float(g[i])} at u = {u[i].tolist()}; it must "
                             "be finite everywhere (failure where <= 0)")
        self.u.append(u)
        self.g.append(g)
        return g

    @property
    def g_scale(self) -> float:
        """Spread of ``g`` over the first batch of calls (the initial design, drawn from
        the input distribution): the scale of ``|grad g|`` in ``u`` units, to which
        "on the limit state" is judged where the kriging's own gradient is not to be
        believed (an early kriging can be steep by a factor 50)."""
        if not self.g or self.g[0].size < 2:
            return math.inf
        return float(np.std(self.g[0])) or math.inf

    def doe(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if not self.u:
            return np.zeros((0, self.n_dim)), np.zeros(0)
        return np.vstack(self.u), np.concatenate(self.g)


class _Kriging:
    """GP of the limit state, refitted from the previous hyper-parameters; a fresh
    hyper-parameter search as well (the better log marginal likelihood kept) each
    time the design has grown by ``_FRESH_GROWTH`` since the last one.

    Why the fresh searches: warm starts alone keep the first fit's optimum, and in
    many dimensions that can be degenerate. On the 20-D linear limit state (seed 1)
    the 42-point first fit put 18 length scales at their bound and two at 0.01 and
    0.34; warm-started, the kriging kept them, predicted no failure anywhere, and the
    first design point came from random probes at ``|u| = 22.5`` (issue 25)."""

    def __init__(self, n_dim: int, rng: np.random.Generator) -> None:
        self.kernel = ConstantKernel(1.0, (1e-4, 1e4)) * RBF(np.ones(n_dim), (1e-2, 1e3))
        self.rng = rng
        self.gp: GaussianProcessRegressor | None = None
        self.n_fresh = 0  # design size at the last fresh hyper-parameter search

    def _fit(self, kern: Any, restarts: int, seed: int, u: NDArray[np.float64],
             g: NDArray[np.float64]) -> GaussianProcessRegressor | None:
        # jitter grows only if the kernel matrix is numerically singular (smooth,
        # nearly linear limit states drive the length scales to their bound)
        for alpha in (1e-10, 1e-8, 1e-6, 1e-4):
            gp = GaussianProcessRegressor(kernel=kern, alpha=alpha, normalize_y=True,
                                          n_restarts_optimizer=restarts, random_state=seed)
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", ConvergenceWarning)
                    gp.fit(u, g)
            except np.linalg.LinAlgError:
                kern = self.kernel
                continue
            return gp
        return None

    def fit(self, u: NDArray[np.float64], g: NDArray[np.float64]) -> None:
        seed = int(self.rng.integers(2**31 - 1))
        if self.gp is None:
            gp = self._fit(self.kernel, 1, seed, u, g)
            self.n_fresh = u.shape[0]
        else:
            gp = self._fit(self.gp.kernel_, 0, seed, u, g)
            if u.shape[0] >= _FRESH_GROWTH * self.n_fresh:
                fresh = self._fit(self.kernel, 1, seed, u, g)
                self.n_fresh = u.shape[0]
                if gp is None or (fresh is not None and fresh.log_marginal_likelihood_value_
                                  > gp.log_marginal_likelihood_value_):
                    gp = fresh
        if gp is None:
            raise InputError("estimate_pof: the kriging model cannot be fitted to the design "
                             "of experiments (singular kernel matrix even with jitter 1e-4)")
        self.gp = gp

    def predict(self, u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        assert self.gp is not None
        mu = np.empty(u.shape[0])
        sd = np.empty(u.shape[0])
        step = 50_000
        for s in range(0, u.shape[0], step):
            with warnings.catch_warnings():
                # exact zeros of the variance at DOE points come out as -1e-16
                warnings.simplefilter("ignore", UserWarning)
                m, d = self.gp.predict(u[s:s + step], return_std=True)
            mu[s:s + step], sd[s:s + step] = m, d
        return mu, np.maximum(sd, 1e-300)

    def mean_grad(self, x: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """The GP mean at one point ``x`` and its gradient, in closed form (the ARD
        squared-exponential kernel ``c exp(-|(x - x_i) / l|^2 / 2)``): the design-point
        searches' constraint and its Jacobian. Finite differences cost ``n_dim + 1``
        predictions a step, and in 20-D they were most of the run time (issue 25)."""
        assert self.gp is not None
        return rbf_gp_mean_gradient(self.gp, self.gp.kernel_, x)


def _mean_constraint(krig: Any) -> dict[str, Any]:
    """SLSQP's ``mu_GP(u) <= 0`` constraint, with its closed-form Jacobian where the
    kriging gives one (:meth:`_Kriging.mean_grad`; finite differences otherwise)."""
    gp = krig.gp
    con: dict[str, Any] = {"type": "ineq", "fun": lambda v: -float(gp.predict(v[None])[0])}
    if hasattr(krig, "mean_grad"):
        con["fun"] = lambda v: -krig.mean_grad(v)[0]
        con["jac"] = lambda v: -krig.mean_grad(v)[1]
    return con


def _farthest_indices(points: NDArray[np.float64], ref: NDArray[np.float64], k: int,
                      rng: np.random.Generator,
                      exclude: NDArray[np.bool_] | None = None) -> NDArray[np.int64]:
    """Indices of ``k`` rows of ``points`` picked one by one, each farthest from ``ref``
    and those picked (at most 20,000 rows considered, a random subset; rows in
    ``exclude`` are never picked)."""
    cand = np.arange(points.shape[0]) if exclude is None else np.flatnonzero(~exclude)
    if cand.size > 20_000:
        cand = rng.choice(cand, 20_000, replace=False)
    pts = points[cand]
    dmin = np.full(cand.size, np.inf)
    for r in ref:
        dmin = np.minimum(dmin, np.sum((pts - r) ** 2, axis=1))
    out = []
    for _ in range(min(k, cand.size)):
        i = int(np.argmax(dmin))
        out.append(int(cand[i]))
        dmin = np.minimum(dmin, np.sum((pts - pts[i]) ** 2, axis=1))
    return np.array(out, dtype=np.int64)


def _check_args(n_dim: Any, target_cov: Any, method: str, max_calls: Any, limit_state: Any,
                max_restarts: Any, u_stop: Any = 2.0) -> None:
    """The scalar arguments of :func:`estimate_pof` (an :class:`InputError` naming the
    bad one)."""
    if int(n_dim) != n_dim or n_dim < 1:
        raise InputError(f"n_dim must be an integer >= 1, got {n_dim!r}")
    if not (isinstance(target_cov, (int, float)) and math.isfinite(target_cov)
            and target_cov > 0):
        raise InputError(f"target_cov must be a finite number > 0, got {target_cov!r}")
    if method not in _METHODS:
        raise InputError(f"method must be one of {_METHODS}, got {method!r}")
    if max_calls is not None and (int(max_calls) != max_calls or max_calls < 2):
        raise InputError(f"max_calls must be an integer >= 2, got {max_calls!r}")
    if not callable(limit_state):
        raise InputError("limit_state must be callable")
    if int(max_restarts) != max_restarts or max_restarts < 0:
        raise InputError(f"max_restarts must be an integer >= 0, got {max_restarts!r}")
    if not (isinstance(u_stop, (int, float)) and math.isfinite(u_stop) and u_stop >= 0):
        raise InputError(f"u_stop must be a finite number >= 0, got {u_stop!r}")


def _check_candidates(candidates: Any, n_dim: int, method: str) -> NDArray[np.float64] | None:
    """``candidates`` as a float array ``(N, n_dim)`` (None stays None)."""
    if candidates is None:
        return None
    try:
        candidates = np.asarray(candidates, dtype=float)
    except (TypeError, ValueError):
        raise InputError("candidates must be an array (N, n_dim) of numbers") from None
    if candidates.ndim != 2 or candidates.shape[1] != n_dim or candidates.shape[0] < 2:
        raise InputError(f"candidates must have shape (N, {n_dim}) with N >= 2, got "
                         f"{candidates.shape}")
    if not np.all(np.isfinite(candidates)):
        raise InputError("candidates contain non-finite values")
    if method == "is":
        raise InputError("method 'is' draws its own candidates: give candidates with "
                         "method 'auto' or 'mcs'")
    return candidates


def estimate_pof(
    limit_state: Callable[[NDArray[np.float64]], Any],
    n_dim: int,
    *,
    target_cov: float = 0.05,
    max_calls: int | None = None,
    random_state: int | np.random.Generator | None = None,
    method: str = "auto",
    n_initial: int | None = None,
    n_candidates: int = 10_000,
    max_candidates: int = 1_000_000,
    u_stop: float = 2.0,
    n_verify: int | None = None,
    subspace: Any = None,
    candidates: Any = None,
    max_restarts: int = 4,
    subspace_noise: str = "single",
    subspace_mean: str = "constant",
) -> ActiveLearningResult:
    """Probability of failure ``P[limit_state(U) <= 0]``, ``U ~ N(0, I_n_dim)``, by AK-MCS/AK-IS.

    Parameters
    ----------
    limit_state : callable
        Vectorised: an array ``(m, n_dim)`` of standard-normal inputs in, ``m``
        finite values out (failure where ``<= 0``).
    n_dim : int
        Number of inputs.
    target_cov : float
        Target coefficient of variation of the estimate (> 0).
    max_calls : int, optional
        Most calls of ``limit_state`` (points); the result says ``converged=False``
        when this stopped it.
    random_state : int or numpy Generator, optional
        Seed: the result is reproducible from it.
    method : {"auto", "mcs", "is"}
        Monte Carlo candidates, importance sampling, or MCS switching to IS when the
        POF is too small for ``max_candidates``.
    n_initial : int, optional
        Initial DOE size; default ``max(12, 2 n_dim + 2)``.
    n_candidates : int
        Initial candidate population.
    max_candidates : int
        Largest candidate population (memory/time bound of the GP predictions).
    u_stop : float
        Stopping threshold of the learning function ``min U``. In the subspace
        variant with a fixed ``candidates`` population, every candidate with
        ``|mu| / sqrt(s_f^2 + s_n^2) < u_stop`` (the noise included) is evaluated
        after the error-based rule holds: the population's own count is the target,
        and a candidate's noise goes when it is called (issue 25, sec. 3).
    n_verify : int, optional
        Points of each verification batch of the stopping guard; default
        ``max(4, 2 n_dim)`` (``max(4, 2 d)`` with a subspace).
    subspace : array (n_dim, d), optional
        Directions along which the limit state mostly changes (an active subspace,
        e.g. gradients): the kriging model works on ``z = u W`` and treats the rest as
        noise (:mod:`flutterrisk.surrogates.active_subspace`; Monte Carlo candidates
        only, ``method`` must be ``"auto"`` or ``"mcs"``).
    candidates : array (N, n_dim), optional
        A fixed candidate population (e.g. the inputs of an existing Monte Carlo
        sample) instead of ``n_candidates`` fresh draws; it does not grow, and a
        c.o.v. above ``target_cov`` is then a warning.
    subspace_noise : {"single", "local"}
        Noise model of the subspace kriging: one fitted level, or a level that varies
        along the subspace (a kernel average of leave-one-out residuals,
        :mod:`flutterrisk.surrogates.active_subspace`; issue 25 sec. 3). Experimental:
        on the tail2 surrogate oracle at 2.9e-6 it did not converge within 500 calls.
    subspace_mean : {"constant", "linear"}
        Mean model of the subspace kriging: a constant, or a least-squares linear trend
        in the subspace coordinates with the GP on what it leaves (removes the high
        mean near the tail's limit state; the POF's lean did not move beyond its
        standard error: in a fixed population ``u_stop`` is what removes it, see
        docs/DESIGN.md).
    max_restarts : int
        Most independent region-search restarts of the importance-sampling variant
        (one runs after each convergence while the previous one found a new region;
        0 disables them, and the result is then flagged as possibly missing regions).

    Returns
    -------
    ActiveLearningResult

    Raises
    ------
    InputError
        ``target_cov <= 0``, a negative or non-finite ``u_stop``, bad sizes, a
        ``limit_state`` returning the wrong shape or non-finite values.
    """
    _check_args(n_dim, target_cov, method, max_calls, limit_state, max_restarts, u_stop)
    n_dim = int(n_dim)
    n_init = max(12, 2 * n_dim + 2) if n_initial is None else int(n_initial)
    n_ver = max(4, 2 * n_dim) if n_verify is None else int(n_verify)
    if n_init < 2 or n_candidates < 100 or max_candidates < n_candidates:
        raise InputError("need n_initial >= 2 and 100 <= n_candidates <= max_candidates")
    rng = (random_state if isinstance(random_state, np.random.Generator)
           else np.random.default_rng(random_state))
    candidates = _check_candidates(candidates, n_dim, method)
    ls = _LimitState(limit_state, n_dim, None if max_calls is None else int(max_calls))
    if subspace is not None:
        if method == "is":
            raise InputError("method 'is' has no subspace variant: use 'auto' or 'mcs'")
        from flutterrisk.surrogates.active_subspace import estimate_pof_subspace

        return estimate_pof_subspace(  # type: ignore[no-any-return]
            ls, subspace, target_cov=float(target_cov), rng=rng,
            n_initial=n_initial, n_candidates=int(n_candidates),
            max_candidates=int(max_candidates), n_verify=n_verify,
            candidates=candidates, result=AKLoop.result, budget_exhausted=_BudgetExhausted,
            max_restarts=int(max_restarts), noise=subspace_noise, mean=subspace_mean,
            u_stop=float(u_stop))
    loop = AKLoop(ls, _Kriging(n_dim, rng), rng, target_cov=float(target_cov), method=method,
                  n_initial=n_init, n_candidates=int(n_candidates),
                  max_candidates=int(max_candidates), u_stop=float(u_stop), n_verify=n_ver,
                  candidates=candidates, max_restarts=int(max_restarts))
    return loop.run()


class Kriging(Protocol):
    """What :class:`AKLoop` needs of a kriging model of the limit state on ``u``.

    ``fit(u, g)`` refits on the design of experiments; ``predict(u)`` gives the mean and
    the standard deviation the learning function uses (latent, for a noisy model);
    ``gp`` has scikit-learn's ``predict(x, return_std=False)`` (the design-point
    searches' view: for a noisy model its total standard deviation). A model may add
    ``mean_grad(x) -> (mu, grad mu)`` (closed-form gradients for the searches).
    """

    def fit(self, u: NDArray[np.float64], g: NDArray[np.float64]) -> None:
        """Fit on the design ``(u, g)``."""

    def predict(self, u: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Mean and standard deviation at the rows of ``u``."""
        ...

    @property
    def gp(self) -> Any:
        """The fitted model (``predict(x, return_std=False)``)."""


#: what a step of :meth:`AKLoop.run` says: learn again, or stop with the estimate
_AGAIN, _DONE = "again", "done"


def _warn(message: str) -> None:
    """A RuntimeWarning attributed to the caller of :func:`estimate_pof`."""
    level, frame = 2, sys._getframe(1)  # stacklevel 2: the frame that called _warn
    while frame is not None and frame.f_globals.get("__name__") in _LOOP_MODULES:
        frame, level = frame.f_back, level + 1  # type: ignore[assignment]
    warnings.warn(message, RuntimeWarning, stacklevel=level)


_LOOP_MODULES = ("flutterrisk.surrogates.active", "flutterrisk.surrogates.active_subspace")


class AKLoop:
    """The active-learning loop behind :func:`estimate_pof` (AK-MCS, AK-IS), as steps.

    :meth:`run` repeats: :meth:`fit` the kriging, a :meth:`learning_step` (call the
    limit state where the kriging is unsure), a :meth:`verify_step` (the stopping
    guard), a :meth:`population_step` (grow the candidates, or switch to importance
    sampling, :meth:`start_is`, when the POF is too small for them) and a
    :meth:`restart_step` (an independent :meth:`region_search`, the importance
    density rebuilt by :meth:`new_population` when it found something). Each step
    either calls the limit state and says "again", says "done", or passes to the
    next. The subspace variant (:mod:`flutterrisk.surrogates.active_subspace`) is
    this loop with a noisy kriging on subspace coordinates and its own estimator,
    learning, guard and population steps.

    Parameters
    ----------
    ls : object
        The counting limit state (``ls(u) -> g``, ``ls.doe()``, ``ls.n_calls``,
        ``ls.n_dim``, ``ls.max_calls``, ``ls.g_scale``).
    krig : Kriging
        The kriging model, on ``u`` (:class:`Kriging`).
    rng : numpy.random.Generator
        Every random draw of the loop.
    target_cov : float
        Target c.o.v. of the estimate.
    method : {"auto", "mcs", "is"}
        As in :func:`estimate_pof`.
    n_initial : int
        Initial design size.
    n_candidates : int
        Initial candidate population (and each importance-sampling population).
    max_candidates : int
        Largest candidate population.
    u_stop : float
        Stopping threshold of the learning function.
    n_verify : int
        Points of each verification batch.
    candidates : array (N, n_dim), optional
        A fixed candidate population.
    max_restarts : int
        Most region-search restarts.
    budget_exhausted : type of Exception
        What ``ls`` raises when its budget is spent.
    make_result : callable, optional
        ``make_result(loop, converged) -> ActiveLearningResult`` (default
        :meth:`result`).

    Attributes
    ----------
    kind : str
        ``"ak-mcs"``, ``"ak-is"`` (``"ak-mcs-subspace"``, ``"ak-is-subspace"``).
    pop : ndarray (N, n_dim)
        The candidate population.
    centers, mix : ndarray or None
        The importance density's centres (smallest norm first) and weights.
    pof, cov : float
        The last estimate and its c.o.v.
    restarts : list of int
        New regions found by each region-search restart.
    flags : list of str
        Why the result may not be trusted.
    history : list of dict
        One entry per refit.
    """

    #: what a step says: learn again, or stop with the estimate (None: go on)
    AGAIN, DONE = _AGAIN, _DONE

    def __init__(self, ls: Any, krig: Kriging, rng: np.random.Generator, *,
                 target_cov: float, method: str = "auto", n_initial: int,
                 n_candidates: int, max_candidates: int, u_stop: float = 2.0,
                 n_verify: int, candidates: NDArray[np.float64] | None = None,
                 max_restarts: int = 4, budget_exhausted: type[Exception] = _BudgetExhausted,
                 make_result: Callable[..., ActiveLearningResult] | None = None) -> None:
        self.ls, self.krig, self.ukrig, self.rng = ls, krig, krig, rng
        self.target_cov, self.method = float(target_cov), method
        self.n_init, self.n_verify = int(n_initial), int(n_verify)
        self.n_candidates, self.max_candidates = int(n_candidates), int(max_candidates)
        self.u_stop, self.max_restarts = float(u_stop), int(max_restarts)
        self.budget_exhausted = budget_exhausted
        self.make_result = AKLoop.result if make_result is None else make_result
        self.fixed = candidates is not None
        self.kind = "ak-is" if method == "is" else "ak-mcs"
        self.pop: NDArray[np.float64] = (
            candidates if candidates is not None
            else rng.standard_normal((self.n_candidates, ls.n_dim)))
        self.center: NDArray[np.float64] | None = None
        self.centers: NDArray[np.float64] | None = None
        self.mix: NDArray[np.float64] | None = None
        self.pof, self.cov = math.nan, math.inf
        self.restarts: list[int] = []
        self.flags: list[str] = []
        self.history: list[dict[str, float]] = []
        self.mu_pop: NDArray[np.float64] | None = None
        #: the region search's exploration draw ``(rng, n, s) -> (n, n_dim)`` (None:
        #: ``N(0, s^2 I)``) and the tolerance added to "on the limit state" (noise)
        self.explore_draw: Callable[..., NDArray[np.float64]] | None = None
        self.accept_noise = 0.0
        self.verified = False
        self.watch: NDArray[np.bool_] | None = None  # candidates whose sign is in doubt
        self.pof_at: int | None = None
        self.u_doe = np.zeros((0, ls.n_dim))
        #: design points the mixture dropped as negligible (:meth:`_rebuild_mixture`) and
        #: centres that are not converged design points (a failing call)
        self.negligible: list[NDArray[np.float64]] = []
        self.unconverged: list[NDArray[np.float64]] = []

    @staticmethod
    def warn(message: str) -> None:
        """A RuntimeWarning attributed to the caller of :func:`estimate_pof`.

        Parameters
        ----------
        message : str
            The warning's text.
        """
        _warn(message)

    # --- the loop -----------------------------------------------------------------------

    def run(self) -> ActiveLearningResult:
        """Learn until the rules hold (or the budget ends it).

        Returns
        -------
        ActiveLearningResult
        """
        try:
            self.initial_design()
            while True:
                self.fit()
                step = self.learning_step()
                for nxt in (self.verify_step, self.population_step, self.restart_step):
                    if step is not None:
                        break
                    step = nxt()
                if step != _AGAIN:
                    return self.make_result(self, True)
        except self.budget_exhausted:
            return self.budget_stop()

    def initial_design(self) -> None:
        """Call the limit state on the first ``n_initial`` candidates (then, for
        ``method="is"``, start the importance sampling)."""
        self.ls(self.pop[:self.n_init])
        if self.kind == "ak-is":
            self.start_is()

    def fit(self) -> None:
        """Refit the kriging on the design of experiments."""
        u, g = self.ls.doe()
        self.krig.fit(u, g)
        self.u_doe = u

    def estimate(self, mu: NDArray[np.float64], pop: NDArray[np.float64]
                 ) -> tuple[float, float]:
        """``P_f = mean(w 1[mu <= 0])`` over ``pop`` and its sampling c.o.v.

        Parameters
        ----------
        mu : ndarray (N,)
            Kriging mean at the candidates.
        pop : ndarray (N, n_dim)
            The candidates.

        Returns
        -------
        tuple of float
            ``(P_f, c.o.v.)``.
        """
        self.mu_pop = mu
        w = self.is_weights(pop) * (mu <= 0)
        n = pop.shape[0]
        pf = float(np.mean(w))
        if pf <= 0:
            return 0.0, math.inf
        var = max(float(np.mean(w * w)) - pf * pf, 0.0) / n
        return pf, math.sqrt(var) / pf

    def learning_step(self) -> str | None:
        """Call ``g`` at the candidate of smallest ``U = |mu| / sd`` while ``U < u_stop``
        (a cheap pass over the watched candidates first); else the estimate.

        Returns
        -------
        str or None
            "again" after a call, None when ``min U >= u_stop``.
        """
        pop, u_stop = self.pop, self.u_stop
        watch = self.watch
        if watch is not None and watch.shape[0] == pop.shape[0] and watch.any():
            # cheap pass: only candidates that were near the limit state at the last
            # full prediction (a full pass is made before any stopping decision)
            idx = np.nonzero(watch)[0]
            mw, sw = self.krig.predict(pop[idx])
            Uw = np.abs(mw) / sw
            if Uw.min() < u_stop:
                self.history.append({"n_calls": self.ls.n_calls, "pof": math.nan,
                                     "min_u": float(Uw.min())})
                self.ls(pop[idx[int(np.argmin(Uw))]][None])
                return _AGAIN
        mu, sd = self.krig.predict(pop)
        U = np.abs(mu) / sd
        self.watch = U < _WATCH_U
        self.pof, self.cov = self.estimate(mu, pop)
        self.pof_at = self.ls.n_calls
        self.history.append({"n_calls": self.ls.n_calls, "pof": self.pof,
                             "min_u": float(U.min())})
        if U.min() < u_stop:
            self.ls(pop[int(np.argmin(U))][None])
            return _AGAIN
        return None

    def verify_step(self) -> str | None:
        """The stopping guard: ``g`` at ``n_verify`` candidates farthest from the
        design; a sign the kriging got wrong sends the loop back to learning.

        Returns
        -------
        str or None
            "again" if a sign was wrong, else None.
        """
        if not self.verified:
            ver = self.pop[self.farthest(self.pop, self.u_doe, self.n_verify)]
            mv, _ = self.krig.predict(ver)
            gv = self.ls(ver)
            self.verified = bool(np.all((mv[: len(gv)] <= 0) == (gv <= 0)))
            if not self.verified:
                return _AGAIN
        return None

    def population_step(self) -> str | None:
        """Grow the population to meet ``target_cov``, or go to importance sampling
        when the POF is too small for ``max_candidates`` (or, with ``"auto"``, when no
        candidate fails).

        Returns
        -------
        str or None
            "again" (new candidates to learn on), "done" (a fixed or the largest
            population cannot meet the target), None (the target is met).
        """
        pf, cov, pop = self.pof, self.cov, self.pop
        if self.fixed and (pf == 0.0 or cov > self.target_cov):
            _warn(f"estimate_pof: c.o.v. {cov:.3g} of the fixed population of "
                  f"{pop.shape[0]} candidates is above target_cov")
            return _DONE
        if not (pf == 0.0 or cov > self.target_cov):
            return None
        # no predicted failure: P_f is below ~1/N, needing >= N / target_cov^2
        need = math.ceil(pop.shape[0] * (
            1.0 / self.target_cov**2 if pf == 0.0 else 1.05 * (cov / self.target_cov) ** 2))
        # (with "auto", no failure at all goes to importance sampling at once: learning
        # on N / target_cov^2 candidates that hold a handful of failures costs calls
        # and minutes of predictions for nothing)
        if need > self.max_candidates or (pf == 0.0 and self.method == "auto"
                                          and self.kind == "ak-mcs"):
            if self.kind == "ak-is" or self.method == "mcs":
                if pop.shape[0] >= self.max_candidates:
                    return self._at_largest_population()
                need = self.max_candidates
            else:
                self.start_is()
                self.verified, self.watch = False, None
                return _AGAIN
        self.pop = np.vstack([pop, self.draw(need - pop.shape[0])])
        self.verified = False
        return _AGAIN

    def _at_largest_population(self) -> str:
        """The c.o.v. cannot be met at ``max_candidates``: most often a poor centre, or
        a region the mixture misses; search the regions first, else stop."""
        if self.kind == "ak-is" and self.may_restart():
            found, changed = self.region_search()
            self.restarts.append(found)
            if changed:
                self.new_population(self.n_candidates)
                self.verified, self.watch = False, None
                return _AGAIN
        _warn(f"estimate_pof: c.o.v. {self.cov:.3g} above target_cov with the largest "
              f"population ({self.max_candidates}); raise max_candidates")
        return _DONE

    def may_restart(self) -> bool:
        """Whether another region-search restart is due (fewer than ``max_restarts``,
        and none yet or the last one found a new region)."""
        r = self.restarts
        return len(r) < self.max_restarts and (not r or r[-1] > 0)

    def restart_step(self) -> str:
        """The rules hold: with importance sampling, an independent region search on a
        fresh exploration population (the estimate is trusted only once a search finds
        no new region).

        Returns
        -------
        str
            "again" when the mixture changed (a new population to learn on), else
            "done".
        """
        if self.centers is not None and self.may_restart():
            found, changed = self.region_search()
            self.restarts.append(found)
            if changed:
                self.new_population(self.pop.shape[0])
                self.verified, self.watch = False, None
                return _AGAIN
        return _DONE

    def budget_stop(self) -> ActiveLearningResult:
        """The result when ``max_calls`` ended the learning (estimated again if the
        last estimate predates the last calls).

        Returns
        -------
        ActiveLearningResult
        """
        _warn(f"estimate_pof: max_calls = {self.ls.max_calls} reached before the stopping "
              "rule held; the estimate is not converged")
        u, g = self.ls.doe()
        # the last full estimate may predate the last calls (cheap passes in between)
        if self.krig.gp is None or self.pof_at != self.ls.n_calls:
            self.krig.fit(u, g)
            mu, _ = self.krig.predict(self.pop)
            self.pof, self.cov = self.estimate(mu, self.pop)
        return self.make_result(self, False)

    # --- importance sampling --------------------------------------------------------------

    def start_is(self) -> None:
        """Switch to importance sampling around the kriging's most probable failure
        point, brought to the limit state (:func:`_refine_dp`), then a first region
        search for the other failure regions."""
        ustar, accepted = self._first_design_point()
        u, g = self.ls.doe()
        if not accepted and np.any(g <= 0):
            # no design point of the limit state: the failing call of smallest norm
            f = u[g <= 0]
            ustar = f[int(np.argmin(np.linalg.norm(f, axis=1)))]
            self.unconverged.append(ustar)
            self.flags.append("the first design point was not brought to the limit state: "
                              "the importance density starts from the failing call of "
                              "smallest norm")
        if ustar is None:
            raise InputError("estimate_pof: no failure point found while probing for the "
                             "design point (60 probes); the limit state may never be <= 0")
        self.center, self.centers, self.mix = ustar, ustar[None, :], np.ones(1)
        self.kind = "ak-is"
        # the first region search (not counted as a restart): the other failure regions
        self.region_search(first=True)
        self.pop = self.draw(self.n_candidates)

    def _first_design_point(self) -> tuple[NDArray[np.float64] | None, bool]:
        """The kriging's design point, called, refitted and searched again until it is
        one of the limit state (at most 60 rounds); returns it and whether it was."""
        ls = self.ls
        krig = cast(_Kriging, self.krig)  # the full-space loop's (the subspace has its own)
        n_refine = 0
        closer: NDArray[np.float64] | None = None
        ustar: NDArray[np.float64] | None = None
        for _ in range(60):
            u, g = ls.doe()
            krig.fit(u, g)
            ustar, dp_ok = (_design_point(krig, u, g, self.rng) if closer is None
                            else (closer, True))
            closer = None
            if ustar is not None and n_refine < 8 and np.any(g <= 0):
                # a failure is known: the design point must also be one of the limit
                # state, not only a failing point (a kriging of ~30 calls can be far
                # off: on the 6-D three-branch system of issue 25 a point at |u| = 8.6,
                # g = -0.78, was the importance density's centre, the true design
                # point at |u| = 4.5)
                n_refine += 1
                c, accepted = _refine_dp(ls, krig, ustar, accept_noise=self.accept_noise)
                if accepted:
                    # on the limit state, but the most probable point? A point the local
                    # refinement accepts can be far along the limit state from it (the
                    # first failure found by probing far out; issue 25, 20-D linear)
                    o = _origin_dp(krig) if n_refine < 8 else None
                    if o is None or float(np.linalg.norm(o)) >= float(np.linalg.norm(c)) - 0.5:
                        return c, True
                    closer = o
                continue
            if ustar is None:
                # no failure seen nor predicted: probe the unexplored outer shell, where
                # the GP mean is lowest at growing radius
                r = max(3.0, 1.25 * float(np.max(np.linalg.norm(u, axis=1))))
                if r > 40.0:
                    raise InputError("estimate_pof: no failure point found up to |u| = 40 "
                                     "(P_f < 1e-300 or the limit state is never <= 0)")
                ustar = _lowest_on_sphere(krig, r, self.rng)
                ls(ustar[None])
                continue
            if not dp_ok:
                break  # the start of a failed search is no design point (issue 25)
            gs = ls(ustar[None])[0]
            if abs(gs) <= 1e-3 * max(float(np.std(g)), 1e-12):
                return ustar, True
            # a failing call goes on to the refinement above, a safe one to a new search
        return ustar, False

    def is_weights(self, pop: NDArray[np.float64]) -> NDArray[np.float64]:
        """``phi(u) / h(u)`` for the mixture ``h = sum_k pi_k N(c_k, I)`` (1 without
        centres).

        Parameters
        ----------
        pop : ndarray (N, n_dim)
            Points.

        Returns
        -------
        ndarray (N,)
        """
        return _mixture_weights(pop, self.centers, self.mix)

    def draw(self, n: int) -> NDArray[np.float64]:
        """``n`` independent draws of the importance density (standard normal without
        one).

        Parameters
        ----------
        n : int
            Number of draws.

        Returns
        -------
        ndarray (n, n_dim)
        """
        z = self.rng.standard_normal((int(n), self.ls.n_dim))
        if self.centers is None:
            return z
        labels = self.rng.choice(self.centers.shape[0], int(n), p=self.mix)
        return np.asarray(z + self.centers[labels], dtype=float)

    def new_population(self, n: int) -> None:
        """A fresh population of ``n`` draws of the (rebuilt) importance density.

        Parameters
        ----------
        n : int
            Population size.
        """
        self.pop = self.draw(n)

    def set_mixture(self, centers: NDArray[np.float64]) -> None:
        """Centres sorted by norm, negligible ones dropped, weights ``pi_k``: half by
        the FORM probabilities ``Phi(-|c_k|)``, half equal (defensive: a FORM share
        that is wrong by a lot still leaves a region 1/(2K) of the candidates).

        Parameters
        ----------
        centers : ndarray (K, n_dim)
            Design points of the found regions.
        """
        beta = np.linalg.norm(centers, axis=1)
        order = np.argsort(beta)
        centers, beta = centers[order], beta[order]
        logp = special.log_ndtr(-beta)
        keep = logp >= logp[0] + math.log(_REGION_FLOOR)
        centers, logp = centers[keep], logp[keep]
        form = np.exp(logp - logp[0])
        mix = 0.5 * form / form.sum() + 0.5 / centers.shape[0]
        self.centers, self.mix = centers, mix / mix.sum()
        self.center = centers[0]

    def farthest(self, points: NDArray[np.float64], ref: NDArray[np.float64], k: int,
                 exclude: NDArray[np.bool_] | None = None) -> NDArray[np.int64]:
        """Indices of ``k`` rows of ``points`` farthest from ``ref`` and each other
        (:func:`_farthest_indices`, with the loop's generator).

        Parameters
        ----------
        points : ndarray (N, d)
            Candidates.
        ref : ndarray (M, d)
            Points already evaluated.
        k : int
            How many.
        exclude : ndarray of bool (N,), optional
            Rows never picked.

        Returns
        -------
        ndarray of int
        """
        return _farthest_indices(points, ref, k, self.rng, exclude=exclude)

    def local_design_point(self, start: NDArray[np.float64], krig: Any = None
                           ) -> NDArray[np.float64]:
        """The point of :meth:`design_point_search` (converged or not).

        Parameters
        ----------
        start : ndarray
            Start of the search (dimensionless, standard-normal space of ``krig``).
        krig : object, optional
            The model searched; default the loop's kriging on ``u``.

        Returns
        -------
        ndarray
            The last point of the search, same shape as ``start``.
        """
        return self.design_point_search(start, krig)[0]

    def design_point_search(self, start: NDArray[np.float64], krig: Any = None
                            ) -> tuple[NDArray[np.float64], bool]:
        """The kriging's local design point from ``start`` (:func:`_dp_search`, retried
        when it fails) and whether the search converged: every design-point search of
        the loop (first centre, region search, refinement, rebuilt mixture) goes
        through here. A point of a failed search is no design point: the refinement
        does not accept it (:func:`_refine_dp`).

        Parameters
        ----------
        start : ndarray
            Start of the search (dimensionless, standard-normal space of ``krig``).
        krig : object, optional
            The model searched (``gp.predict``, optionally ``mean_grad``); default the
            loop's kriging on ``u``. The subspace loop searches its kriging on the
            subspace coordinates ``z`` and lifts the result back to ``u``.

        Returns
        -------
        tuple (ndarray, bool)
            The last point of the search (same shape as ``start``) and whether it is a
            converged design point of the kriging.
        """
        return _dp_search(self.ukrig if krig is None else krig, start)

    # --- region search ----------------------------------------------------------------------

    def region_search(self, first: bool = False) -> tuple[int, bool]:
        """One region search; how many new failure regions it added, and whether the
        mixture changed (new regions, or a known design point that moved).

        A fresh exploration population ``N(0, s^2 I)``, ``s = max(1, |u*| / 2.5)``
        (every direction; a region with its design point at ``|u*|`` holds ~0.6 % of
        it, one at ``|u*| + 1`` ~0.1 %: regions that matter are seen whatever the
        dimension). A candidate the kriging cannot call safe (``mu - u_stop sd <= 0``)
        is *explained* when a straight segment joins it to a known design point through
        such candidates (:func:`_connected`). Unexplained ones are resolved one by one
        (:meth:`_region_pick`): a predicted-failing one (``mu <= 0``, smallest norm
        first) starts a design-point search on the kriging, whose result is brought to
        the limit state (:func:`_refine_dp`) and is a new region if no known one has
        its direction; if it is a known one's, the candidate joins the points others
        may be connected to (an *anchor*: a curved region, whose candidates over the
        vertex of a parabola are joined to neither design point by a straight segment,
        was searched 10 times and flagged); an uncertain one (smallest ``U``) is
        evaluated. The search ends
        when every candidate is explained or safe, or at a cap of ``60 + 30 n_dim``
        calls (the result is then flagged). A search that fails (no converged design
        point after its retries, :meth:`design_point_search`) adds no region: its
        candidate, if the final kriging still predicts it failing and joins it to no
        design point or anchor, flags the result as unexplained. After the first
        search, or one that found a region, every design point is refined on the final
        kriging and the mixture is rebuilt (:meth:`_rebuild_mixture`: regions below its
        floor are "found, negligible" or flagged).

        Parameters
        ----------
        first : bool
            The first search (the known centre is taken as found, not refined).

        Returns
        -------
        tuple (int, bool)
        """
        ls = self.ls
        assert self.centers is not None
        centers = self.centers
        s = max(1.0, float(np.linalg.norm(centers[0])) / _EXPLORE_SIGMAS)
        n = int(self.n_candidates)
        pop = (self.rng.standard_normal((n, ls.n_dim)) * s if self.explore_draw is None
               else self.explore_draw(self.rng, n, s))
        cap_calls = 60 + 30 * ls.n_dim
        cap = ls.n_calls + cap_calls
        # the known design points, refined on the current kriging (a restart's kriging
        # has learned the limit state where the importance density sampled it)
        known = list(centers) if first else [self._research(k) for k in centers]
        changed = first or any(float(np.linalg.norm(a - b)) > 0.25
                               for a, b in zip(known, centers))
        n_new = n_dp = 0
        searched = np.zeros(pop.shape[0], dtype=bool)  # design-point search started there
        anchors: list[NDArray[np.float64]] = []
        failed: list[int] = []  # candidates whose search gave no design point
        while True:
            if ls.n_calls >= cap:
                self.flags.append(f"a region search stopped at its cap of {cap_calls} calls "
                                  "with candidates the kriging cannot call safe or explain")
                break
            pick = self._region_pick(pop, known + anchors, searched)
            if pick is None:
                break
            i, kind = pick
            if kind == "unsure":
                ls(pop[i][None])
                continue
            if n_dp >= _MAX_STARTS:
                self.flags.append(f"a region search left predicted-failing candidates "
                                  f"unexplained after {_MAX_STARTS} design-point searches")
                break
            n_dp += 1
            searched[i] = True
            out = self._region_from(pop[i], known, cap)
            n_new += out == "new"
            changed = changed or out == "better"
            if out == "landed":
                anchors.append(pop[i])  # its search led to a known region
            elif out == "none":
                failed.append(i)
        left = self._unexplained(pop, failed, known + anchors)
        if left:
            self.flags.append(f"a region search left predicted-failing candidates "
                              f"unexplained: {left} whose design-point search found no "
                              "design point of the limit state")
        if not (n_new or changed):
            return 0, False
        return self._rebuild_mixture(known, n_new)

    def _region_pick(self, pop: NDArray[np.float64], known: list[NDArray[np.float64]],
                     searched: NDArray[np.bool_]) -> tuple[int, str] | None:
        """Refit, then the next unexplained candidate of the exploration population:
        ``(index, "fail" | "unsure")``, or None when every one is explained or safe."""
        u, g = self.ls.doe()
        self.ukrig.fit(u, g)
        mu, sd = self.ukrig.predict(pop)
        # the kriging's design points are on mu = 0, where the true g is ~0: a tolerance
        # of 5 % of the spread of g seen so far (the centre of a density need not be
        # exact)
        tol = 0.05 * float(np.std(g))
        maybe = np.flatnonzero(mu - self.u_stop * sd <= 0)
        if maybe.size == 0:
            return None
        # predicted failing first (smallest norm), then uncertain (smallest U)
        failing = maybe[(mu[maybe] <= 0) & ~searched[maybe]]
        failing = failing[np.argsort(np.linalg.norm(pop[failing], axis=1))]
        unsure = maybe[mu[maybe] > 0]
        unsure = unsure[np.argsort(mu[unsure] / sd[unsure])]
        for group, kind in ((failing, "fail"), (unsure, "unsure")):
            for c0 in range(0, group.size, 256):
                chunk = group[c0:c0 + 256]
                conn = _connected(self.ukrig, pop[chunk], np.asarray(known), self.u_stop, tol)
                if not conn.all():
                    return int(chunk[int(np.argmax(~conn))]), kind
        return None

    def _region_from(self, start: NDArray[np.float64], known: list[NDArray[np.float64]],
                     cap: int) -> str:
        """A design-point search from a predicted-failing candidate, brought to the
        limit state; a new region is appended to ``known``, a better design point of a
        known one replaces it. Returns ``"new"``, ``"better"``, ``"landed"`` (a known
        region's) or ``"none"`` (the search failed, or the refinement did not bring
        its point to the limit state: no design point)."""
        c, ok = self.design_point_search(start)
        if not ok:
            return "none"
        c, on_ls = _refine_dp(self.ls, self.ukrig, c, accept_noise=self.accept_noise,
                              cap=cap, search=self.design_point_search)
        cn = float(np.linalg.norm(c))
        if cn <= 1e-12 or not on_ls:
            return "none"
        same = [j for j, k in enumerate(known)
                if float(c @ k) / (cn * float(np.linalg.norm(k))) >= _COS_SAME]
        if not same:
            known.append(c)
            return "new"
        if cn < float(np.linalg.norm(known[same[0]])) - 0.1:
            known[same[0]] = c  # a better design point of a known region
            return "better"
        return "landed"

    def _research(self, k: NDArray[np.float64]) -> NDArray[np.float64]:
        """A known design point searched again on the current kriging; ``k`` itself
        when that search fails (``k`` was a converged design point of the kriging that
        found it, brought to the limit state)."""
        c, ok = self.design_point_search(k)
        return c if ok else k

    def _unexplained(self, pop: NDArray[np.float64], idx: list[int],
                     known: list[NDArray[np.float64]]) -> int:
        """How many of the candidates ``pop[idx]`` (whose design-point searches gave no
        design point) the current kriging still predicts failing (``mu <= 0``) and
        joins to no known design point or anchor (:func:`_connected`)."""
        if not idx:
            return 0
        pts = pop[np.asarray(idx)]
        mu, _ = self.ukrig.predict(pts)
        pts = pts[mu <= 0]
        if pts.shape[0] == 0:
            return 0
        g = self.ls.doe()[1]
        conn = _connected(self.ukrig, pts, np.asarray(known), self.u_stop,
                          0.05 * float(np.std(g)))
        return int(np.sum(~conn))

    def _rebuild_mixture(self, known: list[NDArray[np.float64]], n_new: int
                         ) -> tuple[int, bool]:
        """Every design point refined on the final kriging (kept as it was when that
        search fails: it was a converged design point of the kriging that found it,
        brought to the limit state), duplicates merged, the mixture rebuilt; returns
        ``(new regions kept, True)``.

        A region the mixture drops below ``_REGION_FLOOR`` is recorded in
        ``negligible`` ("found, negligible": its FORM probability is below the floor
        relative to the first one's) when its point is a converged design point; one
        that is not (the first centre taken from a failing call) is flagged, not
        dropped silently."""
        assert self.centers is not None
        n_old = len(self.centers)
        refined: list[NDArray[np.float64]] = []
        for c in (self._research(k) for k in known):
            cn = float(np.linalg.norm(c))
            if cn > 1e-12 and all(float(c @ r) / (cn * float(np.linalg.norm(r))) < _COS_SAME
                                  for r in refined):
                refined.append(c)
        pts = np.vstack(refined)
        self.set_mixture(pts)
        kept = self.centers
        for c in pts:
            if any(np.array_equal(c, k) for k in kept):
                continue
            if any(np.array_equal(c, k) for k in self.unconverged):
                self.flags.append(f"a region whose centre (|u| = {np.linalg.norm(c):.2f}) "
                                  "is not a converged design point was dropped below the "
                                  "mixture floor: its region may be missed")
            elif all(float(c @ r) / float(np.linalg.norm(c) * np.linalg.norm(r)) < _COS_SAME
                     for r in self.negligible):
                self.negligible.append(c)
        return (max(len(self.centers) - n_old, 0) if n_new else 0), True

    # --- the result ---------------------------------------------------------------------------

    def result(self, converged: bool) -> ActiveLearningResult:
        """The :class:`ActiveLearningResult` of the loop as it stands, with its
        diagnostics (region shares, Pareto k-hat, flags; an untrusted converged
        importance-sampling estimate warns).

        Parameters
        ----------
        converged : bool
            Whether the stopping rules held.

        Returns
        -------
        ActiveLearningResult
        """
        u, g = self.ls.doe()
        flags = list(dict.fromkeys(self.flags))
        if not converged:
            flags.append("max_calls reached before the stopping rules held")
        share: list[float] = []
        khat: float | None = None
        kthr: float | None = None
        mu = self.mu_pop
        if self.kind.startswith("ak-is") and self.centers is not None and mu is not None \
                and mu.shape[0] == self.pop.shape[0]:
            share, khat, kthr = self._is_diagnostics(flags)
            if not self.restarts or self.restarts[-1] > 0:
                flags.append("the last region search found a new region (or none was "
                             "run): another may be missed; raise max_restarts")
            if converged and flags:
                _warn(f"estimate_pof: P_f = {float(self.pof):.3g} is not trusted "
                      f"(its c.o.v. is not an error bar): {'; '.join(flags)}")
        return ActiveLearningResult(
            pof=float(self.pof), cov=float(self.cov), n_calls=self.ls.n_calls, doe=u,
            doe_values=g, method=self.kind, converged=converged,
            n_candidates=int(self.pop.shape[0]), design_point=self.center,
            history=self.history, design_points=self.centers, region_share=share,
            restarts_new_regions=list(self.restarts), pareto_k=khat, k_threshold=kthr,
            trusted=not flags, flags=flags,
            negligible_design_points=np.array(self.negligible) if self.negligible else None,
        )

    def _is_diagnostics(self, flags: list[str]
                        ) -> tuple[list[float], float | None, float | None]:
        """Region shares and the Pareto k-hat of the importance-sampling estimate (a
        k-hat above its threshold appended to ``flags``)."""
        from flutterrisk.reliability.tails import khat_threshold, pareto_khat

        pop, mu, centers = self.pop, self.mu_pop, self.centers
        assert mu is not None and centers is not None
        w = self.is_weights(pop) * (mu <= 0)
        if w.sum() <= 0:
            return [], None, None
        d2 = (np.sum(pop * pop, axis=1)[:, None] - 2 * pop @ centers.T
              + np.sum(centers * centers, axis=1))
        near = np.argmin(d2, axis=1)
        share = [float(w[near == k].sum() / w.sum()) for k in range(centers.shape[0])]
        with np.errstate(divide="ignore"):
            k = pareto_khat(np.log(w))
        kthr = khat_threshold(pop.shape[0])
        khat = float(k) if math.isfinite(k) else None
        if khat is not None and khat > kthr:
            flags.append(f"Pareto k-hat {khat:.2f} of the importance weights is above "
                         f"{kthr:.2f}: the c.o.v. is not reliable (a region may be "
                         "sampled by the wrong component)")
        return share, khat, kthr


def _design_point(krig: _Kriging, u: NDArray[np.float64], g: NDArray[np.float64],
                  rng: np.random.Generator) -> tuple[NDArray[np.float64] | None, bool]:
    """``argmin |u|`` subject to ``mu_GP(u) <= 0``, started from failing points (calls,
    or probes the kriging predicts failing); without any, started from the origin
    (SLSQP's first step is then the kriging's FORM step, ``-mu(0) grad mu(0) /
    |grad mu(0)|^2``), None if that finds no point of ``mu <= 0``. Also returns
    whether the point came from a search that converged (False: the start of a failed
    one, for the refinement to start from, never to be accepted as it is).

    Why the origin start: without it the probing of :func:`_start_is` goes out on
    random directions of the kriging's lowest ``mu - 2 sd``, which carry no
    information in many dimensions; on the 20-D linear limit state (beta 5, seed 1)
    the first failure was at ``|u| = 22.5``, the design point the refinement accepted
    on the limit state at ``|u| = 20.8`` (tangentially 20 away from the true one), and
    the importance density there cost 470 calls for 1.2 of the POF at c.o.v. 0.2
    (issue 25)."""
    assert krig.gp is not None
    gp = krig.gp
    fail = u[g <= 0]
    probe = rng.standard_normal((20_000, u.shape[1])) * 1.5
    mp = gp.predict(probe)
    starts = np.vstack([fail, probe[mp <= 0]])
    if starts.shape[0] == 0:
        o = _origin_dp(krig)
        return o, o is not None
    starts = starts[np.argsort(np.linalg.norm(starts, axis=1))[:5]]
    best, best_ok = None, False
    for s in starts:
        res = optimize.minimize(
            lambda x: float(x @ x), s, jac=lambda x: 2 * x, method="SLSQP",
            constraints=[_mean_constraint(krig)], options={"maxiter": 100},
        )
        ok = bool(res.success and gp.predict(res.x[None])[0] <= 1e-6)
        x = res.x if ok else s
        if best is None or x @ x < best @ best:
            best, best_ok = x, ok
    return (None if best is None else np.asarray(best, dtype=float)), best_ok


def _origin_dp(krig: _Kriging) -> NDArray[np.float64] | None:
    """``argmin |u|`` subject to ``mu_GP(u) <= 0`` by SLSQP from the origin (its first
    step is the kriging's FORM step), or None if it ends on no point of ``mu <= 0``."""
    assert krig.gp is not None
    res = optimize.minimize(
        lambda x: float(x @ x), np.zeros(krig.gp.X_train_.shape[1]), jac=lambda x: 2 * x,
        method="SLSQP", constraints=[_mean_constraint(krig)], options={"maxiter": 100})
    if res.success and krig.gp.predict(res.x[None])[0] <= 1e-6 \
            and float(np.linalg.norm(res.x)) > 1e-9:
        return np.asarray(res.x, dtype=float)
    return None


def _lowest_on_sphere(krig: _Kriging, r: float, rng: np.random.Generator) -> NDArray[np.float64]:
    assert krig.gp is not None
    d = krig.gp.X_train_.shape[1]
    v = rng.standard_normal((4000, d))
    v = r * v / np.linalg.norm(v, axis=1, keepdims=True)
    mu, sd = krig.gp.predict(v, return_std=True)
    return np.asarray(v[int(np.argmin(mu - 2.0 * sd))], dtype=float)


#: cosine above which two design points are the same region
_COS_SAME = 0.98
#: the exploration density is N(0, s^2 I) with s = |u*| / _EXPLORE_SIGMAS: a region whose
#: design point lies at |u*| (+1 or so) holds ~0.6 % (~0.1 %) of its candidates
_EXPLORE_SIGMAS = 2.5
#: regions whose FORM probability Phi(-|c|) is below this share of the largest are dropped
_REGION_FLOOR = 1e-3
#: design-point searches per region search (then only learning calls)
_MAX_STARTS = 10


def _mixture_weights(pop: NDArray[np.float64], centers: NDArray[np.float64] | None,
                     mix: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """``phi(u) / h(u)`` for the mixture ``h = sum_k pi_k N(c_k, I)`` (1 without centres)."""
    if centers is None:
        return np.ones(pop.shape[0])
    assert mix is not None
    out = np.empty(pop.shape[0])
    shift = -0.5 * np.sum(centers * centers, axis=1) + np.log(mix)
    step = 200_000
    for s in range(0, pop.shape[0], step):
        a = pop[s:s + step] @ centers.T + shift  # log(pi_k N(u; c_k, I) / phi(u))
        out[s:s + step] = np.exp(-special.logsumexp(a, axis=1))
    return out


def _dp_from(krig: Any, start: NDArray[np.float64], radius: float = 1.0
             ) -> NDArray[np.float64]:
    """The point of :func:`_dp_search` (whether it converged or not)."""
    return _dp_search(krig, start, radius)[0]


def _dp_boxes(krig: Any, x: NDArray[np.float64], radius: float, maxiter: int,
              method: str = "SLSQP") -> tuple[NDArray[np.float64], bool]:
    """Up to 8 boxes of :func:`_dp_search` from ``x``: the last feasible point and
    whether a step moved less than 0.02 (False: a box failed, or 8 boxes kept moving)."""
    gp = krig.gp
    for _ in range(8):
        res = optimize.minimize(
            lambda v: float(v @ v), x, jac=lambda v: 2 * v, method=method,
            bounds=[(float(a) - radius, float(a) + radius) for a in x],
            constraints=[_mean_constraint(krig)], options={"maxiter": maxiter},
        )
        if not (res.success and gp.predict(res.x[None])[0] <= 1e-6):
            return x, False
        step = float(np.linalg.norm(res.x - x))
        x = np.asarray(res.x, dtype=float)
        if step < 0.02:
            return x, True
    return x, False


def _dp_search(krig: Any, start: NDArray[np.float64], radius: float = 1.0
               ) -> tuple[NDArray[np.float64], bool]:
    """``argmin |u|`` subject to ``mu_GP(u) <= 0`` by SLSQP from ``start``, in boxes of
    half-width ``radius`` (a *local* design point: unbounded, SLSQP jumps from a
    separate failure region to the best known one), each box centred on the previous
    result, until a step moves less than 0.02 (at most 8 boxes). Returns the point and
    whether the search converged.

    A failed search (SLSQP not successful or ending where ``mu > 0``, or 8 boxes
    still moving) is retried from where it stopped, moved 2 % towards the origin (a
    fixed perturbation, no random draw): by SLSQP with 500 iterations a box, then by
    ``trust-constr``. Without the retries, and without the
    status, a failed search returned its start, and the refinement accepted it when
    it was on the limit state (issue 25: the 100-D subspace parabola's second region,
    at ``|u|`` 9.1 for 4.6)."""
    assert krig.gp is not None
    x = np.asarray(start, dtype=float)
    x, ok = _dp_boxes(krig, x, radius, 100)
    if ok:
        return x, True
    for maxiter, method in ((500, "SLSQP"), (500, "trust-constr")):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # trust-constr's delta_grad
            y, ok = _dp_boxes(krig, 0.98 * x, radius, maxiter, method)
        if ok:
            return y, True
    return x, False


#: most kriging-refit steps of a design-point refinement (:func:`_refine_dp`)
_REFINE_STEPS = 6


def _refine_dp(ls: _LimitState, krig: Any, c: NDArray[np.float64], *,
               accept_noise: float = 0.0, cap: int | None = None,
               search: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], bool]]
               | None = None) -> tuple[NDArray[np.float64], bool]:
    """A design point of the kriging made one of the limit state, by a fixed point of
    "call ``g`` there, refit, search again": ``g`` is called at ``c``, the kriging
    refitted with it and the local design point searched again from ``c``
    (:func:`_dp_search`, or ``search(start)``: the loop's
    :meth:`AKLoop.design_point_search`, which the subspace loop runs on ``z``); ``c`` is
    accepted when that search converged, ``c`` is on the limit state within 0.1 in
    ``u`` (``|g| / G``, ``G`` the smaller of ``|grad mu|`` and the spread of ``g`` over
    the initial design, ``_LimitState.g_scale``; plus ``accept_noise``: the centre of
    a density need not be exact) *and* the new point stays within 0.25 of it, otherwise the search
    goes on from the new point (at most ``_REFINE_STEPS`` calls, or until ``ls``
    reaches ``cap`` calls). The second condition is what a failing point far inside
    the failure domain does not meet: the kriging that proposed it may be badly off
    there, with a gradient so steep that ``|g| / |grad mu|`` looks small (on the 6-D
    three-branch system of issue 25 a point at ``|u| = 8.6``, ``g = -0.78``, was the
    importance density's centre, the true design point at ``|u| = 4.5``). A search
    that fails (after its retries) ends the refinement unaccepted: its point is not a
    design point even when the search "did not move" from a point on the limit state
    (issue 25, the 100-D subspace parabola). Returns the last point called and whether
    it was accepted."""
    x = np.asarray(c, dtype=float)
    for _ in range(_REFINE_STEPS):
        gx = float(ls(x[None])[0])
        tol = 0.1 * min(_grad_norm(krig, x), ls.g_scale) + accept_noise
        u, g = ls.doe()
        krig.fit(u, g)
        start = _to_limit_state(krig, x) if gx < -tol else x
        nx, ok = _dp_search(krig, start) if search is None else search(start)
        if not ok:
            break
        moved = float(np.linalg.norm(nx - x))
        if abs(gx) <= tol and moved <= 0.25:
            return x, True
        if moved < 1e-6 or (cap is not None and ls.n_calls >= cap):
            break
        x = nx
    return x, False


def _to_limit_state(krig: Any, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The point ``t x`` of the segment from the origin where the kriging mean crosses
    zero (bisection, 40 steps), or ``x`` if the mean does not change sign on it (a
    start for :func:`_dp_from` from a point deep in the failure domain, where SLSQP
    may not leave it)."""
    assert krig.gp is not None
    gp = krig.gp
    if float(gp.predict(x[None])[0]) > 0 or float(gp.predict(0 * x[None])[0]) <= 0:
        return x
    lo, hi = 0.0, 1.0  # mu(lo x) > 0 >= mu(hi x)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if float(gp.predict((mid * x)[None])[0]) > 0:
            lo = mid
        else:
            hi = mid
    return np.asarray(hi * x, dtype=float)


def _grad_norm(krig: Any, x: NDArray[np.float64], h: float = 1e-4) -> float:
    """``|grad mu_GP(x)|`` by central differences."""
    assert krig.gp is not None
    if hasattr(krig, "mean_grad"):
        return float(np.linalg.norm(krig.mean_grad(x)[1]))
    e = np.eye(x.size) * h
    m = krig.gp.predict(np.vstack([x + e, x - e]))
    return float(np.linalg.norm((m[: x.size] - m[x.size:]) / (2 * h)))


def _connected(krig: Any, pts: NDArray[np.float64], centers: NDArray[np.float64],
               u_stop: float, tol: float) -> NDArray[np.bool_]:
    """Whether each point is joined to some centre by a straight segment on which the
    kriging cannot exclude failure (``mu - u_stop sd <= tol`` at 7 interior points): the
    point is then in (or next to) that centre's failure region. (The centres are on
    the limit state, where ``mu`` is ~0: ``tol`` keeps rounding from cutting them off.)"""
    t = np.linspace(0.0, 1.0, 9)[1:-1]
    out = np.zeros(pts.shape[0], dtype=bool)
    for c in centers:
        todo = np.flatnonzero(~out)
        if todo.size == 0:
            break
        seg = c + t[None, :, None] * (pts[todo, None, :] - c)
        mu, sd = krig.predict(seg.reshape(-1, pts.shape[1]))
        out[todo] = np.all((mu - u_stop * sd <= tol).reshape(todo.size, t.size), axis=1)
    return out


class RowLimitState:
    """A vectorised limit state from a one-point one, evaluated in parallel.

    ``RowLimitState(point)(u)`` is ``[point(u_i) for each row u_i of u]``, computed by
    :func:`flutterrisk.virtual_tests.runner.map_rows`: serially, on ``workers`` local
    processes, or on a Dask cluster (``scheduler``: ``"tcp://host:port"``, or a
    ``dask.distributed.Client``). Give it to :func:`estimate_pof` when one limit-state
    value is a flutter solution: the initial design and the verification batches run
    in parallel; single learning points run one at a time, as the algorithm needs.
    A Dask worker that dies while a batch runs only delays it (its points are
    computed again elsewhere); ``point`` must therefore be deterministic and
    picklable (a module-level function or an instance of a module-level class).

    With an address the client is opened on the first call and kept until
    :meth:`close` (or the end of a ``with`` block); a client passed in is the caller's.

    Parameters
    ----------
    point : callable
        ``point(u_row) -> float``: the limit state at one row of inputs.
    workers : int
        Local worker processes (1: serial).
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler address or client (then ``workers`` is not used).
    """

    def __init__(self, point: Callable[[NDArray[np.float64]], float], *, workers: int = 1,
                 scheduler: Any = None) -> None:
        if not callable(point):
            raise InputError("point must be callable(u_row) -> float")
        if int(workers) != workers or workers < 1:
            raise InputError(f"workers must be an integer >= 1, got {workers!r}")
        self.point, self.workers, self.scheduler = point, int(workers), scheduler
        self._client: Any = None

    def __call__(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        from flutterrisk.virtual_tests.runner import map_rows

        rows = list(np.atleast_2d(np.asarray(u, dtype=float)))
        sched = self.scheduler
        if isinstance(sched, str):
            if self._client is None:
                from dask.distributed import Client

                self._client = Client(sched)
            sched = self._client
        return np.asarray(map_rows(self.point, rows, workers=self.workers, scheduler=sched),
                          dtype=float).reshape(-1)

    def close(self) -> None:
        """Close the client this object opened (if any)."""
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> RowLimitState:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["AKLoop", "ActiveLearningResult", "Kriging", "RowLimitState", "estimate_pof",
           "rbf_gp_mean_gradient"]
