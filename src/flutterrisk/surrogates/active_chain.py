"""Active learning of the flutter POF on the direct chain, recorded in a run store.

:func:`run_active_learning` is the library function behind ``flutterrisk surrogate
active``: :func:`flutterrisk.surrogates.active.estimate_pof` (AK-MCS / AK-IS) with the
limit state

    g(u) = V_f(u) / (m V_D) - 1          (failure where V_f <= m V_D)

of the standard-normal structural features ``u`` (the run store's field features; the
first ``n_dim`` vary, the others stay at their mean 0, and the field residual is 0: the
conditional-mean field of :meth:`TailEvaluator.evaluate_features`). ``V_f`` is the
critical flutter speed of the variant [deck units] and ``V_D`` the deck's dive speed
(its side file's ``v_dive``).

The oracle answering ``g`` is :class:`ChainOracle`: every point is solved by the direct
chain (an evaluator with ``evaluate_features``) and written at once to a run store
(:class:`~flutterrisk.virtual_tests.store.RunStore`, run index = call order). Since
``estimate_pof`` is reproducible from its seed, a second call with the same settings
asks for the same points in the same order: those already in the store are answered
from it (their features are checked against the request), so an interrupted run
*resumes* where it stopped; without an evaluator (``model=None``) the store alone is
the oracle (a replay) and a point it does not hold is an error.

With ``residual=True`` the field residual (the part of the random field the features
do not describe) is drawn too, from a generator seeded by the run seed and a hash of
the point, so the limit state is that of the full random model of ``flutterrisk
sample`` (same distribution of structures) and stays a deterministic, replayable
function of ``u``; its effect is then noise to the kriging model.

With ``subspace="gradient"`` the kriging model works in an active subspace
(:mod:`flutterrisk.surrogates.active_subspace`) spanned by analytic gradients of the
mechanism classes' flutter speeds (:mod:`flutterrisk.virtual_tests.gradients`): at the
nominal structure, and at the point of each class where its own speed reaches
``m V_D`` along its steepest-descent line (found by a secant search, a few direct
solves each; a class that does not reach it within 6 standard deviations is left
out). Those solves count against the budget. This is what makes active learning work
on the 157 features of tail-gen 2, where kriging on all of them does not find the
failure domain within 300 solves.

A run without flutter below the analysed range (``status == "no_flutter"``) is known
only to have ``V_f > v_max``; it enters as ``g = v_max / (m V_D) - 1``, a lower bound
of its limit state (conservative). A failed solve is an error naming the point.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active import ActiveLearningResult, estimate_pof

#: ``sampler_version`` of active-learning run stores
ACTIVE_SAMPLER_VERSION = "flutterrisk active learning 1"


class FeatureEvaluator(Protocol):
    """What the oracle needs of a direct chain (``TailEvaluator`` has it)."""

    feature_names: list[str]
    n_freq: int

    def identity(self) -> dict[str, Any]: ...

    def evaluate_features(self, features: np.ndarray, rng: Any = None) -> Any: ...


def n_field_features(evaluator: Any) -> int:
    """Number of random-field features of a direct chain.

    Parameters
    ----------
    evaluator : FeatureEvaluator
        The direct chain; its ``field_model.n_features`` when it has one, else the
        length of its ``feature_names``.

    Returns
    -------
    int
        The field features (the leading features active learning may vary).
    """
    fm = getattr(evaluator, "field_model", None)
    if fm is not None and hasattr(fm, "n_features"):
        return int(fm.n_features)
    return len(evaluator.feature_names)


class ChainOracle:
    """``g(u)`` by the direct chain, every run kept in a run store (resumable).

    Parameters
    ----------
    evaluator : FeatureEvaluator or None
        The direct chain; ``None``: answer from ``runs`` only (replay).
    runs : path or None
        Run store folder (created, resumed or replayed).
    n_dim : int
        Number of leading features varied (``u`` has ``n_dim`` columns).
    n_features : int
        Length of the full feature vector given to the evaluator.
    margin : float
        ``m`` in ``g = V_f / (m V_D) - 1``.
    v_dive : float
        ``V_D`` [deck units].
    v_max : float or None
        Top of the analysed speed range [deck units] (needed for no-flutter runs).
    attrs : dict
        Identity attributes of the store.
    feature_names : list of str
    n_freq : int
    residual : bool
        Draw the field residual (seeded by ``seed`` and a hash of the point).
    seed : int
    population : dict, optional
        ``features.tobytes() -> run`` of a sampler's run store: a point must be one of
        its runs, and is solved as that run (``run_evaluator(run)``, its own residual).
    run_evaluator : callable, optional
        ``run -> RunResult`` (a ``TailEvaluator`` with the store's seed).
    population_speeds : array, optional
        The store's flutter speeds by run (the re-solved ones are compared with them).
    """

    def __init__(self, evaluator: Any, runs: str | Path | None, *, n_dim: int, n_features: int,
                 margin: float, v_dive: float, v_max: float | None, attrs: dict[str, Any],
                 feature_names: Sequence[str], n_freq: int, residual: bool = False,
                 seed: int = 0, population: dict[bytes, int] | None = None,
                 run_evaluator: Any = None, population_speeds: Any = None) -> None:
        from flutterrisk.virtual_tests.store import RunStore

        self.evaluator = evaluator
        self.residual, self.seed = bool(residual), int(seed)
        self.population, self.run_evaluator = population, run_evaluator
        self.population_speeds = population_speeds
        #: (stored, re-solved) flutter speeds of the population runs solved here
        self.reproduced: list[tuple[float, float]] = []
        self.n_dim, self.n_features = int(n_dim), int(n_features)
        self.margin, self.v_dive, self.v_max = float(margin), float(v_dive), v_max
        self.store = None
        self.stored: dict[int, tuple[NDArray[np.float64], float, str, str]] = {}
        if runs is not None:
            self.store = RunStore.open(runs, attrs, list(feature_names), int(n_freq))
            if self.store.done:
                ds = self.store.dataset()
                for i, run in enumerate(np.asarray(ds["run"].values, dtype=int)):
                    self.stored[int(run)] = (
                        np.asarray(ds["features"].values[i], dtype=float),
                        float(ds["flutter_speed"].values[i]), str(ds["status"].values[i]),
                        str(ds["reason"].values[i]) if "reason" in ds else "")
        self.n_calls = 0
        self.n_solved = 0
        self.n_replayed = 0

    def close(self) -> None:
        """Release the run store's writer lock (every solved point is written by then)."""
        if self.store is not None:
            self.store.close()

    def _g(self, speed: float, status: str, reason: str, u: NDArray[np.float64]) -> float:
        if status == "ok" and math.isfinite(speed):
            return speed / (self.margin * self.v_dive) - 1.0
        if status == "no_flutter":
            if self.v_max is None:
                raise InputError(
                    f"the variant at u = {np.round(u, 4).tolist()} has no flutter below the "
                    "analysed speed range: give v_max (--v-max, the top of the range) so it "
                    "counts as the censored limit state v_max / (m V_D) - 1")
            return float(self.v_max) / (self.margin * self.v_dive) - 1.0
        raise InputError(f"the flutter solve failed at u = {np.round(u, 4).tolist()} "
                         f"(status {status!r}: {reason or 'no reason given'})")

    def residual_rng(self, full: NDArray[np.float64]) -> np.random.Generator | None:
        """Generator of the point's field residual (None: residual 0)."""
        if not self.residual:
            return None
        import hashlib

        h = int.from_bytes(hashlib.sha256(np.ascontiguousarray(full).tobytes()).digest()[:8],
                           "little")
        return np.random.default_rng([self.seed, h])

    def __call__(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        u = np.atleast_2d(np.asarray(u, dtype=float))
        out = np.empty(u.shape[0])
        new = []
        for k in range(u.shape[0]):
            full = np.zeros(self.n_features)
            full[: self.n_dim] = u[k]
            idx = self.n_calls
            self.n_calls += 1
            if idx in self.stored:
                feats, speed, status, reason = self.stored[idx]
                if feats.shape != full.shape or not np.allclose(feats, full, rtol=0,
                                                                atol=1e-9):
                    raise InputError(
                        f"run {idx} of the store holds other features than this active-"
                        "learning run asks for: the store was written with other settings "
                        "(seed, n_dim, margin, budget) -- use another --runs folder")
                self.n_replayed += 1
                out[k] = self._g(speed, status, reason, u[k])
                continue
            if self.evaluator is None:
                raise InputError(
                    f"the run store holds {len(self.stored)} runs of this active-learning "
                    f"run; call {idx + 1} needs the direct chain: give the model (--model)")
            if self.population is not None:
                run = self.population.get(np.ascontiguousarray(full).tobytes())
                if run is None:
                    raise InputError(f"the point asked for at call {idx + 1} is not a run of "
                                     "the population store")
                res = self.run_evaluator(run)
                if not np.allclose(np.asarray(res.features, float)[: full.size], full,
                                   rtol=0, atol=1e-9):
                    raise InputError(f"run {run} of the population store does not come out "
                                     "with its stored features: the store was made with "
                                     "other field settings or seed")
                if self.population_speeds is not None:
                    self.reproduced.append((float(self.population_speeds[run]),
                                            float(res.flutter_speed)))
            else:
                rng = self.residual_rng(full)
                res = (self.evaluator.evaluate_features(full) if rng is None
                       else self.evaluator.evaluate_features(full, rng))
            res.index = idx
            self.n_solved += 1
            new.append(res)
            out[k] = self._g(float(res.flutter_speed), str(res.status),
                             str(getattr(res, "reason", "")), u[k])
        if new and self.store is not None:
            self.store.add(new)
            self.store.flush()
        return out


@dataclass(frozen=True)
class SubspacePoint:
    """Where one mechanism class's flutter speed reaches the limit state along its
    steepest-descent line (:func:`gradient_subspace`).

    Attributes
    ----------
    mechanism_class : str
        The class (``"class"`` of :meth:`to_dict`).
    s : float or None
        Distance along the line [standard deviations]; 0 when the nominal is already at
        or below the target; None when not reached within ``s_max``.
    eas : float or None
        The class's matched EAS there [m/s] (None when not reached).
    """

    mechanism_class: str
    s: float | None
    eas: float | None

    def to_dict(self) -> dict[str, Any]:
        """``{"class", "s", "eas"}``."""
        return {"class": self.mechanism_class, "s": self.s, "eas": self.eas}


@dataclass(frozen=True)
class SubspaceInfo:
    """How a gradient subspace was found (:func:`gradient_subspace`).

    Attributes
    ----------
    n_solves : int
        Flutter solves spent (one matched search per gradient and per secant step).
    points : list of SubspacePoint
        Each class's design-point search.
    classes : list of str
        The mechanism classes at the nominal.
    """

    n_solves: int
    points: list[SubspacePoint] = field(default_factory=list)
    classes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"n_solves": self.n_solves, "points": [p.to_dict() for p in self.points],
                "classes": list(self.classes)}


def gradient_subspace(evaluator: Any, *, margin: float, v_dive: float, n_dim: int,
                      s_max: float = 6.0, tol: float = 0.5, max_iter: int = 6
                      ) -> tuple[NDArray[np.float64], SubspaceInfo]:
    """Active subspace of the flutter limit state from analytic class-speed gradients.

    Columns: the gradient of every mechanism class's flutter speed at the nominal, and,
    for each class, the gradient at the point ``-s d_c`` (``d_c`` its unit gradient at
    the nominal) where its matched EAS reaches ``margin * v_dive`` (secant in ``s``
    on direct solves, ``0 < s <= s_max``, to ``tol`` m/s); a class that stays above it
    at ``s_max`` contributes only its nominal gradient.

    Parameters
    ----------
    evaluator : TailEvaluator
        Direct chain of a matched-point deck.
    margin, v_dive : float
        The limit state's ``m`` and ``V_D`` [m/s].
    n_dim : int
        Leading features varied (the subspace is cut to them).
    s_max, tol, max_iter : float, float, int
        Search bound [standard deviations], tolerance [m/s] and secant iterations.

    Returns
    -------
    W : ndarray (n_dim, d)
        Directions (not orthonormalised).
    info : SubspaceInfo
        ``n_solves`` (flutter solves spent: one matched search per gradient and per
        secant step), ``points`` (class, s, EAS at each design point), ``classes``.
    """
    from flutterrisk.virtual_tests.gradients import class_speed_gradients

    target = float(margin) * float(v_dive)
    g0 = class_speed_gradients(evaluator)
    n_solves = 1
    cols = [g0.gradients[i, :n_dim] for i in range(len(g0.classes))]
    d0 = g0.directions()
    points: list[SubspacePoint] = []
    for i, c in enumerate(g0.classes):
        d = np.zeros_like(d0[:, i])
        d[:n_dim] = d0[:n_dim, i]
        d /= max(float(np.linalg.norm(d)), 1e-300)

        def speed(s: float, d: NDArray[np.float64] = d, c: str = c) -> float:
            r = evaluator.evaluate_features(-s * d)
            v = float(getattr(r, "class_flutter_speed", {}).get(c, math.nan))
            return v if math.isfinite(v) else math.inf

        s_a, f_a = 0.0, float(g0.eas[i]) - target
        if f_a <= 0:
            points.append(SubspacePoint(c, 0.0, float(g0.eas[i])))
            continue
        found, v_found, k = ray_crossing(speed, target=target, s_a=s_a, f_a=f_a,
                                         s_b=min(2.0, s_max), s_max=s_max, tol=tol,
                                         max_iter=max_iter)
        n_solves += k
        if found is None:
            points.append(SubspacePoint(c, None, None))
            continue
        gs = class_speed_gradients(evaluator, -found * d)
        n_solves += 1
        if c in gs.classes:
            cols.append(gs.gradients[gs.classes.index(c), :n_dim])
        points.append(SubspacePoint(c, float(found), float(v_found)))
    return np.column_stack(cols), SubspaceInfo(n_solves, points, list(g0.classes))


def ray_crossing(speed: Callable[[float], float], *, target: float, s_a: float, f_a: float,
                 s_b: float, s_max: float, tol: float, max_iter: int
                 ) -> tuple[float | None, float, int]:
    """Secant search along a ray for the distance where a speed reaches a target.

    Parameters
    ----------
    speed : callable
        ``s -> V(s)`` [m/s]: one direct solve per call (``inf`` where it does not
        cross).
    target : float
        The speed sought [m/s].
    s_a, f_a : float
        A known point of the ray and ``V(s_a) - target`` there (> 0: above target).
    s_b : float
        First point tried [standard deviations].
    s_max : float
        Largest distance searched.
    tol : float
        Tolerance on ``|V - target|`` [m/s].
    max_iter : int
        Secant steps after the first point.

    Returns
    -------
    s : float or None
        The distance (None: not found within ``s_max`` and the steps).
    v : float
        ``V(s)`` at the last point solved [m/s].
    n_solves : int
        Speeds evaluated.
    """
    f_b = speed(s_b) - target
    n = 1
    for _ in range(max_iter):
        if abs(f_b) <= tol:
            return s_b, f_b + target, n
        if not math.isfinite(f_b) or f_b == f_a:
            s_n = 0.5 * (s_a + s_b)
        else:
            s_n = s_b - f_b * (s_b - s_a) / (f_b - f_a)
        s_n = float(min(max(s_n, 0.05), s_max))
        if s_n == s_b == s_max and f_b > 0:
            return None, f_b + target, n
        s_a, f_a, s_b = s_b, f_b, s_n
        f_b = speed(s_b) - target
        n += 1
    return (s_b if abs(f_b) <= 5 * tol else None), f_b + target, n


@dataclass(frozen=True)
class PopulationDirect:
    """A population store's own Monte Carlo POF (:func:`run_active_learning`).

    Attributes
    ----------
    n : int
        Runs.
    failures : int
        Of them with ``V_f <= m V_D`` (no-flutter runs never fail).
    pof : float
        ``failures / n`` (NaN without runs).
    wilson95 : list of float
        Its 95 % Wilson interval.
    seed : int
        The store's seed.
    """

    n: int
    failures: int
    pof: float
    wilson95: list[float]
    seed: int

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"n": self.n, "failures": self.failures, "pof": self.pof,
                "wilson95": list(self.wilson95), "seed": self.seed}


@dataclass(frozen=True)
class PopulationReproduction:
    """How well re-solved population runs reproduce the stored speeds.

    Attributes
    ----------
    n : int
        Runs solved again.
    max_rel_diff : float or None
        Largest relative difference of their flutter speeds from the store's (None
        without a finite pair).
    """

    n: int
    max_rel_diff: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"n": self.n, "max_rel_diff": self.max_rel_diff}


@dataclass(frozen=True)
class ChainActiveLearning:
    """Active learning of ``P[V_f <= m V_D]`` on the direct chain
    (:func:`run_active_learning`; ``to_dict()``: ``flutterrisk surrogate active --json``).

    Attributes
    ----------
    pof, cov, beta : float
        The estimate, its c.o.v. and reliability index.
    n_calls : int
        Flutter solves (learning and subspace).
    n_learning_calls, n_subspace_solves : int
        Of them, the learning's and the gradient subspace's.
    subspace : str
        ``"none"`` or ``"gradient"``.
    subspace_dim : int
        Directions of the subspace (0 without one).
    subspace_points : list of SubspacePoint
        The subspace's design-point searches.
    residual : bool
        Whether the field residual was drawn.
    n_solved, n_replayed : int
        Solves of this session and those answered by the run store.
    converged : bool
        False when the budget stopped the learning.
    method : str
        The estimator (``"ak-mcs"``, ``"ak-is"``, ...).
    n_candidates : int
        Final candidate population.
    margin : float
        ``m``.
    n_dim : int
        Features varied.
    v_dive : float
        ``V_D`` [deck units].
    runs : str or None
        The run store.
    budget : int
        Most flutter solves.
    target_cov : float
        Target c.o.v.
    seed : int
        Seed.
    history : list of dict
        ``n_calls``, ``pof``, ``min_u`` after each refit.
    trusted : bool
        False when a region diagnostic flags the estimate (``flags``).
    flags : list of str
        Why not trusted.
    n_regions : int
        Failure regions of the importance sampling (0 for AK-MCS).
    region_share : list of float
        Share of the estimate per region.
    design_points : list of list of float or None
        Each region's design point in ``u`` (None for AK-MCS).
    restarts_new_regions : list of int
        New regions found by each restart of the region search.
    pareto_k : float or None
        k-hat of the importance-sampling contributions.
    population : str or None
        The population store (``population`` given); None otherwise, and the population
        entries are then left out of :meth:`to_dict`.
    population_direct : PopulationDirect or None
        Its own Monte Carlo POF.
    population_reproduction : PopulationReproduction or None
        The re-solved speeds against the stored ones.
    """

    pof: float
    cov: float
    beta: float
    n_calls: int
    n_learning_calls: int
    n_subspace_solves: int
    subspace: str
    subspace_dim: int
    subspace_points: list[SubspacePoint]
    residual: bool
    n_solved: int
    n_replayed: int
    converged: bool
    method: str
    n_candidates: int
    margin: float
    n_dim: int
    v_dive: float
    runs: str | None
    budget: int
    target_cov: float
    seed: int
    history: list[dict[str, float]]
    trusted: bool
    flags: list[str]
    n_regions: int
    region_share: list[float]
    design_points: list[list[float]] | None
    restarts_new_regions: list[int]
    pareto_k: float | None
    population: str | None = None
    population_direct: PopulationDirect | None = None
    population_reproduction: PopulationReproduction | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (the population entries only with a population)."""
        out: dict[str, Any] = {
            "pof": self.pof, "cov": self.cov, "beta": self.beta, "n_calls": self.n_calls,
            "n_learning_calls": self.n_learning_calls,
            "n_subspace_solves": self.n_subspace_solves, "subspace": self.subspace,
            "subspace_dim": self.subspace_dim,
            "subspace_points": [p.to_dict() for p in self.subspace_points],
            "residual": self.residual, "n_solved": self.n_solved,
            "n_replayed": self.n_replayed, "converged": self.converged,
            "method": self.method, "n_candidates": self.n_candidates, "margin": self.margin,
            "n_dim": self.n_dim, "v_dive": self.v_dive, "runs": self.runs,
            "budget": self.budget, "target_cov": self.target_cov, "seed": self.seed,
            "history": self.history, "trusted": self.trusted, "flags": list(self.flags),
            "n_regions": self.n_regions, "region_share": list(self.region_share),
            "design_points": self.design_points,
            "restarts_new_regions": list(self.restarts_new_regions),
            "pareto_k": self.pareto_k}
        if self.population is not None:
            out["population"] = self.population
            out["population_direct"] = (None if self.population_direct is None
                                        else self.population_direct.to_dict())
            out["population_reproduction"] = (None if self.population_reproduction is None
                                              else self.population_reproduction.to_dict())
        return out


def run_active_learning(
    model: str | Path | None = None,
    *,
    runs: str | Path | None = None,
    budget: int = 300,
    margin: float = 1.15,
    n_dim: int | None = None,
    target_cov: float = 0.05,
    seed: int = 0,
    v_max: float | None = None,
    method: str = "auto",
    n_candidates: int = 10_000,
    evaluator: Any = None,
    subspace: str = "auto",
    residual: bool = True,
    population: str | Path | None = None,
) -> ChainActiveLearning:
    """AK-MCS estimate of ``P[V_f <= m V_D]`` on the direct chain (see the module doc).

    Parameters
    ----------
    model : path, optional
        Deck of the tail model (a :class:`~flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`
        is built on it, no damage); or give ``evaluator``; or neither, to replay
        ``runs``.
    runs : path, optional
        Run store of the solves (resumable); required without a model.
    budget : int
        Most flutter solves (``max_calls`` of :func:`estimate_pof`, replayed ones
        included).
    margin : float
        ``m`` (1.15: ``V_DFS = 1.15 V_D``).
    n_dim : int, optional
        Leading features varied; default all field features.
    target_cov, seed, method, n_candidates
        Passed to :func:`estimate_pof` (``random_state=seed``).
    v_max : float, optional
        Top of the analysed speed range [deck units], for no-flutter runs.
    evaluator : FeatureEvaluator, optional
        The direct chain (default: built from ``model``).
    subspace : {"auto", "none", "gradient"}
        Kriging on all ``n_dim`` features, or in the gradient subspace of
        :func:`gradient_subspace` (a matched-point deck; needs the model); ``"auto"``:
        the gradient subspace for a matched-point deck with at least 10 features
        varied, else none (a replay: what the store was written with).
    residual : bool
        Include the field residual (default: the full random model of ``flutterrisk
        sample``, whose direct Monte Carlo the estimate is then comparable with);
        False: the conditional-mean field of the features.
    population : path, optional
        A run store of ``flutterrisk sample`` on the same deck (no damage): its runs are
        the candidate population (fixed, no growth), each solved as that very run
        (seed, index: its own residual), so the estimate can be set against the
        store's own Monte Carlo POF with no sampling difference (``population_direct``
        in the result; ``population_reproduction`` compares the re-solved speeds with
        the stored ones). Needs the model.

    Returns
    -------
    ChainActiveLearning
        ``pof``, ``cov``, ``beta``, ``n_calls``, ``n_solved`` (this session),
        ``n_replayed`` (answered by the store), ``converged``, ``method``,
        ``n_candidates``, ``margin``, ``n_dim``, ``v_dive``, ``runs``, ``history``,
        the importance-sampling diagnostics (``trusted``, ``flags``, ``n_regions``,
        ``region_share``, ``restarts_new_regions``, ``pareto_k``) and ``design_points``
        (each found region's design point in ``u``, ``n_dim`` values; None for AK-MCS).
    """
    _check_arguments(budget, margin, subspace)
    if evaluator is None and model is not None:
        from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

        evaluator = TailEvaluator(model, damage="none", seed=int(seed))
    if evaluator is None:
        setup = _replay_setup(runs, n_dim=n_dim, margin=margin, subspace=subspace,
                              residual=residual, seed=seed)
    else:
        setup = _chain_setup(evaluator, n_dim=n_dim, margin=margin, subspace=subspace,
                             residual=residual, seed=seed)
    names, n_feat, n_freq, attrs, v_d, n_dim, subspace = setup
    if int(n_dim) != n_dim or not 1 <= n_dim <= n_feat:
        raise InputError(f"n_dim must be an integer in 1..{n_feat} (the field features), "
                         f"got {n_dim!r}")
    if not (math.isfinite(v_d) and v_d > 0):
        raise InputError("the model states no dive speed V_D (side file 'v_dive'): the "
                         "limit state V_f / (m V_D) - 1 needs it")
    pop = None
    if population is not None:
        if evaluator is None:
            raise InputError("a population store needs the direct chain: give the model")
        pop = _population(population, evaluator, n_feat, int(n_dim), float(margin), v_d)
        attrs["active_population"] = pop["sha256"]
    oracle = ChainOracle(evaluator, runs, n_dim=int(n_dim), n_features=n_feat,
                         margin=float(margin), v_dive=v_d, v_max=v_max, attrs=attrs,
                         feature_names=names, n_freq=n_freq, residual=residual,
                         seed=int(seed), population=None if pop is None else pop["lut"],
                         run_evaluator=None if pop is None else pop["evaluator"],
                         population_speeds=None if pop is None else pop["speeds"])
    res, w, sub_info = _learn(oracle, evaluator, subspace=subspace, margin=float(margin),
                              v_dive=v_d, n_dim=int(n_dim), budget=budget,
                              target_cov=target_cov, seed=int(seed), method=method,
                              n_candidates=int(n_candidates),
                              candidates=None if pop is None else pop["candidates"])
    return ChainActiveLearning(
        pof=res.pof, cov=res.cov, beta=res.beta, n_calls=res.n_calls + int(sub_info.n_solves),
        n_learning_calls=res.n_calls, n_subspace_solves=int(sub_info.n_solves),
        subspace=subspace, subspace_dim=0 if w is None else int(w.shape[1]),
        subspace_points=list(sub_info.points), residual=bool(residual),
        n_solved=oracle.n_solved, n_replayed=oracle.n_replayed, converged=res.converged,
        method=res.method, n_candidates=res.n_candidates, margin=float(margin),
        n_dim=int(n_dim), v_dive=v_d, runs=None if runs is None else str(runs),
        budget=int(budget), target_cov=target_cov, seed=int(seed), history=res.history,
        trusted=res.trusted, flags=list(res.flags),
        n_regions=0 if res.design_points is None else len(res.design_points),
        region_share=list(res.region_share),
        design_points=(None if res.design_points is None
                       else np.asarray(res.design_points, dtype=float).tolist()),
        restarts_new_regions=list(res.restarts_new_regions), pareto_k=res.pareto_k,
        population=None if pop is None else str(population),
        population_direct=None if pop is None else pop["direct"],
        population_reproduction=None if pop is None else _reproduction(oracle))


def _check_arguments(budget: int, margin: float, subspace: str) -> None:
    """:func:`run_active_learning`'s checks of its budget, margin and subspace."""
    if int(budget) != budget or budget < 2:
        raise InputError(f"budget must be an integer >= 2 (flutter solves), got {budget!r}")
    if not (isinstance(margin, int | float) and math.isfinite(margin) and margin > 0):
        raise InputError(f"margin must be a finite number > 0, got {margin!r}")
    if subspace not in ("auto", "none", "gradient"):
        raise InputError(f"subspace must be 'auto', 'none' or 'gradient', got {subspace!r}")


#: what :func:`_replay_setup` and :func:`_chain_setup` give: feature names, number of
#: field features, number of frequencies, the store's attributes, V_D [deck units],
#: n_dim and the subspace resolved
_Setup = tuple[list[str], int, int, dict[str, Any], float, int, str]


def _replay_setup(runs: str | Path | None, *, n_dim: int | None, margin: float,
                  subspace: str, residual: bool, seed: int) -> _Setup:
    """Settings of a replay (no direct chain) read from an active-learning run store,
    checked against the call's ``n_dim``, ``margin``, ``subspace``, ``residual`` and
    ``seed``."""
    if runs is None or not Path(runs).exists():
        raise InputError("give the model (a deck: the direct chain) or an existing run "
                         "store of an active-learning run (--runs) to replay")
    from flutterrisk.virtual_tests.store import load_store

    ds = load_store(runs)
    if ds.attrs.get("sampler_version") != ACTIVE_SAMPLER_VERSION:
        raise InputError(f"run store {str(runs)!r} was not written by active learning "
                         f"(sampler_version {ds.attrs.get('sampler_version')!r})")
    names = [str(f) for f in ds["feature"].values]
    n_feat, n_freq = len(names), int(ds.sizes.get("mode", 0))
    attrs = {k: ds.attrs[k] for k in ds.attrs}
    v_d = float(ds.attrs.get("v_dive", float("nan")))
    stored_dim = int(ds.attrs.get("active_n_dim", n_feat))
    if n_dim is not None and int(n_dim) != stored_dim:
        raise InputError(f"the store was written with n_dim = {stored_dim}, not {n_dim}")
    if float(ds.attrs.get("active_margin", margin)) != float(margin):
        raise InputError(f"the store was written with margin "
                         f"{ds.attrs.get('active_margin')}, not {margin}")
    if subspace == "auto":
        subspace = str(ds.attrs.get("active_subspace", "none"))
    for key, val in (("active_subspace", subspace), ("active_residual", int(residual))):
        if key in ds.attrs and ds.attrs[key] != val:
            raise InputError(f"the store was written with {key} = {ds.attrs[key]!r}, "
                             f"not {val!r}")
    if subspace == "gradient":
        raise InputError("a gradient subspace needs the direct chain: give the model "
                         "(--model) to resume this run")
    if int(ds.attrs.get("seed", seed)) != int(seed):
        raise InputError(f"the store was written with seed {ds.attrs.get('seed')}, "
                         f"not {seed}")
    return names, n_feat, n_freq, attrs, v_d, stored_dim, subspace


def _chain_setup(evaluator: Any, *, n_dim: int | None, margin: float, subspace: str,
                 residual: bool, seed: int) -> _Setup:
    """Settings of a run on the direct chain, and the attributes its run store is
    written with (``subspace="auto"`` resolved: gradient for a matched-point deck with
    at least 10 features varied)."""
    from flutterrisk import __version__

    names = list(evaluator.feature_names)
    n_feat = n_field_features(evaluator)
    n_freq = int(evaluator.n_freq)
    v_d = float(getattr(evaluator, "v_dive", float("nan")))
    if n_dim is None:
        n_dim = n_feat
    if subspace == "auto":
        matched = getattr(evaluator, "matched_settings", None)
        subspace = ("gradient" if callable(matched) and matched() is not None
                    and int(n_dim) >= 10 else "none")
    attrs = {**dict(evaluator.identity()), "sampler_version": ACTIVE_SAMPLER_VERSION,
             "flutterrisk_version": __version__, "seed": int(seed), "damage": "none",
             "active_margin": float(margin), "active_n_dim": int(n_dim),
             "active_subspace": subspace, "active_residual": int(residual),
             "v_dive": v_d,
             "title": "flutterrisk active learning (AK-MCS) flutter solves"}
    return names, n_feat, n_freq, attrs, v_d, n_dim, subspace


def _learn(oracle: ChainOracle, evaluator: Any, *, subspace: str, margin: float,
           v_dive: float, n_dim: int, budget: int, target_cov: float, seed: int,
           method: str, n_candidates: int, candidates: Any
           ) -> tuple[ActiveLearningResult, NDArray[np.float64] | None, SubspaceInfo]:
    """The gradient subspace (if asked for) and :func:`estimate_pof` on the oracle, whose
    run store is closed after (its writer lock released, also on an error)."""
    try:  # the oracle holds the run store's writer lock until closed
        w = None
        sub_info = SubspaceInfo(n_solves=0)
        if subspace == "gradient":
            w, sub_info = gradient_subspace(evaluator, margin=margin, v_dive=v_dive,
                                            n_dim=n_dim)
            if sub_info.n_solves + 2 > budget:
                raise InputError(f"the gradient subspace took {sub_info.n_solves} "
                                 f"flutter solves: a budget of {budget} leaves too few for "
                                 "learning")
        res: ActiveLearningResult = estimate_pof(
            oracle, n_dim, target_cov=target_cov,
            max_calls=int(budget) - int(sub_info.n_solves), random_state=seed,
            method=method, n_candidates=n_candidates, subspace=w, candidates=candidates)
    finally:
        oracle.close()
    return res, w, sub_info


def _reproduction(oracle: ChainOracle) -> PopulationReproduction:
    """How well the re-solved population runs reproduce the stored speeds."""
    rep = np.array(oracle.reproduced, dtype=float).reshape(-1, 2)
    fin = np.all(np.isfinite(rep), axis=1)
    return PopulationReproduction(
        n=int(rep.shape[0]),
        max_rel_diff=(float(np.max(np.abs(rep[fin, 1] / rep[fin, 0] - 1)))
                      if fin.any() else None))


@dataclass(frozen=True)
class E9ActiveLearning:
    """[E9] at ``Y = 1`` by active learning on the direct chain (:func:`e9_active_learning`;
    ``to_dict()``: a margins row's ``resolution.pof_e9_y1.active_learning``).

    Attributes
    ----------
    pof, cov : float
        The estimate and its c.o.v.
    n_calls : int
        Flutter solves, the subspace's included.
    n_subspace_solves : int
        Of them, the gradient subspace's.
    converged, trusted : bool
        Whether the learning converged within the budget and the region diagnostics
        trust the estimate.
    flags : list of str
        Why not trusted.
    method : str
        The estimator.
    n_regions : int
        Failure regions of the importance sampling (0 for AK-MCS).
    target_cov : float
        Target c.o.v.
    budget : int
        Most flutter solves.
    seed : int
        Seed.
    resolved : bool
        Converged, trusted and ``cov <= target_cov``.
    why : str
        Why not resolved (empty when resolved).
    quantity : str
        What was estimated.
    """

    pof: float
    cov: float
    n_calls: int
    n_subspace_solves: int
    converged: bool
    trusted: bool
    flags: list[str]
    method: str
    n_regions: int
    target_cov: float
    budget: int
    seed: int
    resolved: bool
    why: str
    quantity: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"pof": self.pof, "cov": self.cov, "n_calls": self.n_calls,
                "n_subspace_solves": self.n_subspace_solves, "converged": self.converged,
                "trusted": self.trusted, "flags": list(self.flags), "method": self.method,
                "n_regions": self.n_regions, "target_cov": self.target_cov,
                "budget": self.budget, "seed": self.seed, "resolved": self.resolved,
                "why": self.why, "quantity": self.quantity}


def e9_active_learning(evaluator: Any, *, margin: float, v_scale: float, airspeed: Any,
                       budget: int, target_cov: float = 0.1, seed: int = 0,
                       v_max: float | None = None, residual: bool = True,
                       n_candidates: int = 10_000, runs: str | Path | None = None,
                       subspace: tuple[Any, SubspaceInfo] | None = None
                       ) -> E9ActiveLearning:
    """[E9] at ``Y = 1`` on the direct chain by active learning: ``P[V_a > m V_f / V_s]``.

    The margins stage's ``pof_e9_y1`` is ``E_U[P_F(m U)]`` with ``U = V_f / V_s`` (the
    population's scale ``V_s``) and ``P_F(z) = P[V_a > z]`` the life-maximum airspeed's
    exceedance (Gumbel, units of ``V_D``). Here it is the POF of the limit state of
    ``n + 1`` standard-normal inputs ``(u, xi)``, ``u`` the field features, ``xi`` the
    airspeed's (``V_a = mu - beta ln(-ln Phi(xi))``):

        g(u, xi) = m V_f(u) / (V_s V_a(xi)) - 1          (failure where g <= 0)

    with ``V_f(u)`` solved by the direct chain (:class:`ChainOracle`, the field residual
    drawn with ``residual``), the airspeed in closed form. The kriging works in the
    gradient subspace of :func:`gradient_subspace` (at the speed ``mu V_s / m`` where
    ``m U`` meets the Gumbel's location) plus the ``xi`` axis.

    Parameters
    ----------
    evaluator : TailEvaluator
        Direct chain of a matched-point deck (its ``v_dive`` is ``V_D``).
    margin : float
        ``m``, the design margin factor.
    v_scale : float
        ``V_s`` [deck velocity units]: the flutter speed at ``U = 1``.
    airspeed : Gumbel
        The life-maximum airspeed (``mu``, ``beta``, units of ``V_D``).
    budget : int
        Most flutter solves, the subspace's included.
    target_cov : float
        Target c.o.v. of :func:`~flutterrisk.surrogates.active.estimate_pof`.
    seed : int
        Seed of the learning and of the field residuals.
    v_max : float, optional
        Top of the analysed speed range [deck units] (no-flutter runs).
    residual : bool
        Draw the field residual.
    n_candidates : int
        Initial candidates.
    runs : path, optional
        Run store of the solves.
    subspace : (ndarray, SubspaceInfo), optional
        A :func:`gradient_subspace` result to reuse (its solves are counted again).

    Returns
    -------
    E9ActiveLearning
        ``pof``, ``cov``, ``n_calls`` (flutter solves, the subspace's included),
        ``n_subspace_solves``, ``converged``, ``trusted``, ``flags``, ``method``,
        ``n_regions``, ``resolved`` (converged, trusted and ``cov <= target_cov``) and
        ``why`` when not, ``quantity`` (what was estimated).
    """
    from scipy import special

    m, vs = float(margin), float(v_scale)
    if not (math.isfinite(m) and m > 0 and math.isfinite(vs) and vs > 0):
        raise InputError(f"margin and v_scale must be finite and > 0, got {margin!r}, "
                         f"{v_scale!r}")
    v_d = float(evaluator.v_dive)
    n = n_field_features(evaluator)
    mu, beta = float(airspeed.mu), float(airspeed.beta)
    if subspace is None:
        w, info = gradient_subspace(evaluator, margin=mu * vs / (m * v_d), v_dive=v_d,
                                    n_dim=n)
    else:
        w, info = subspace
    n_sub = int(info.n_solves)
    if n_sub + 2 > budget:
        raise InputError(f"the gradient subspace took {n_sub} solves: a budget of {budget} "
                         "leaves too few for learning")
    wa = np.zeros((n + 1, w.shape[1] + 1))
    wa[:n, : w.shape[1]] = w
    wa[n, -1] = 1.0
    attrs = {**dict(evaluator.identity()), "sampler_version": ACTIVE_SAMPLER_VERSION,
             "seed": int(seed), "damage": "none", "active_margin": m, "active_n_dim": n,
             "active_subspace": "gradient+airspeed", "active_residual": int(residual),
             "v_dive": v_d, "title": "flutterrisk active learning of [E9] at Y = 1"}
    chain = ChainOracle(evaluator, runs, n_dim=n, n_features=n, margin=1.0, v_dive=v_d,
                        v_max=v_max, attrs=attrs, feature_names=list(evaluator.feature_names),
                        n_freq=int(evaluator.n_freq), residual=residual, seed=int(seed))

    def g(ux: NDArray[np.float64]) -> NDArray[np.float64]:
        ux = np.atleast_2d(ux)
        v_f = (chain(ux[:, :n]) + 1.0) * v_d  # ChainOracle at margin 1: V_f / V_D - 1
        va = mu - beta * np.log(-special.log_ndtr(ux[:, n]))
        return np.asarray(m * v_f / (vs * va) - 1.0, dtype=float)

    import warnings

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = estimate_pof(g, n + 1, target_cov=target_cov, max_calls=int(budget) - n_sub,
                               random_state=int(seed), subspace=wa,
                               n_candidates=int(n_candidates))
    finally:
        chain.close()
    why = [w_ for w_, bad in (("not converged within the budget", not res.converged),
                              ("not trusted: " + ", ".join(res.flags), not res.trusted),
                              (f"c.o.v. {res.cov:.3g} above {target_cov:g}",
                               not res.cov <= target_cov)) if bad]
    return E9ActiveLearning(
        pof=res.pof, cov=res.cov, n_calls=res.n_calls + n_sub, n_subspace_solves=n_sub,
        converged=res.converged, trusted=res.trusted, flags=list(res.flags),
        method=res.method,
        n_regions=0 if res.design_points is None else len(res.design_points),
        target_cov=target_cov, budget=int(budget), seed=int(seed), resolved=not why,
        why="; ".join(why),
        quantity="[E9] at Y = 1 on the direct chain: P[V_a > m V_f / V_s], V_f the "
                 "chain's flutter speed of standard-normal field features (field "
                 f"residual {'drawn' if residual else '0'}), V_s = {vs:.6g}, V_a the "
                 f"Gumbel({mu:g}, {beta:g}) life-maximum airspeed")


def _population(path: str | Path, evaluator: Any, n_feat: int, n_dim: int, margin: float,
                v_dive: float) -> dict[str, Any]:
    """Candidates, lookup, run evaluator and direct POF of a sampler's run store."""
    import copy

    from flutterrisk.provenance import file_sha256
    from flutterrisk.surrogates.metrics import wilson_interval
    from flutterrisk.virtual_tests.store import load_store

    ds = load_store(path)
    ident = dict(evaluator.identity())
    for key in ("deck_sha256", "panels_sha256", "field_settings", "model_generator_version"):
        if key in ds.attrs and key in ident and str(ds.attrs[key]) != str(ident[key]):
            raise InputError(f"population store {str(path)!r} has {key} "
                             f"{ds.attrs[key]!r}, the model {ident[key]!r}: another deck "
                             "or field settings")
    if str(ds.attrs.get("damage", "none")) != "none":
        raise InputError(f"population store {str(path)!r} has damage "
                         f"{ds.attrs.get('damage')!r}: active learning varies no damage")
    if "seed" not in ds.attrs:
        raise InputError(f"population store {str(path)!r} states no seed: its runs cannot "
                         "be solved again")
    feats = np.asarray(ds["features"].values, dtype=float)
    if feats.shape[1] != n_feat or n_dim != n_feat:
        raise InputError(f"population store {str(path)!r} has {feats.shape[1]} features; "
                         f"the model has {n_feat} and all of them must vary (n_dim)")
    status = ds["status"].values.astype(str)
    bad = np.flatnonzero(~np.isin(status, ["ok", "no_flutter"]))
    if bad.size:
        raise InputError(f"population store {str(path)!r}: run "
                         f"{int(ds['run'].values[bad[0]])} has status {status[bad[0]]!r}; "
                         "only stores whose runs all solved can be a population")
    runs = np.asarray(ds["run"].values, dtype=int)
    speeds = np.asarray(ds["flutter_speed"].values, dtype=float)
    lut = {np.ascontiguousarray(f).tobytes(): int(r) for f, r in zip(feats, runs)}
    by_run = np.full(int(runs.max()) + 1, np.nan)
    by_run[runs] = speeds
    run_ev = copy.copy(evaluator)
    run_ev.seed = int(ds.attrs["seed"])
    v = np.where(status == "no_flutter", np.inf, speeds)
    k, n = int(np.sum(v <= margin * v_dive)), int(v.size)
    lo, hi = wilson_interval(k, n) if n else (0.0, 1.0)
    store_file = Path(path)
    sha = file_sha256(store_file) if store_file.is_file() else str(ds.attrs.get(
        "last_update", ""))
    return {"candidates": feats, "lut": lut, "evaluator": run_ev, "speeds": by_run,
            "sha256": sha,
            "direct": PopulationDirect(n=n, failures=k, pof=k / n if n else float("nan"),
                                       wilson95=[float(lo), float(hi)],
                                       seed=int(ds.attrs["seed"]))}


__all__ = ["ACTIVE_SAMPLER_VERSION", "ChainActiveLearning", "ChainOracle", "E9ActiveLearning",
           "FeatureEvaluator", "PopulationDirect", "PopulationReproduction", "SubspaceInfo",
           "SubspacePoint", "e9_active_learning", "gradient_subspace", "n_field_features",
           "ray_crossing", "run_active_learning"]
