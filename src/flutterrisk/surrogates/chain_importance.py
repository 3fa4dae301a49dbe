"""Small flutter POFs on the direct chain: design points by analytic gradients, then
importance sampling on the chain (FORM + IS, issue 25 sec. 4).

:func:`form_importance_sampling` estimates

    P[V_f(u, r) <= m V_D]

for the full random model of ``flutterrisk sample`` (``u`` the standard-normal field
features of a matched-point deck such as tail-gen 2, ``r`` the field residual drawn from
its own law) without a kriging model:

1. **Design points, one per mechanism class.** ``V_f = min_c V_c`` (the classes'
   matched flutter speeds), so the failure domain is a series system with one
   branch per class. For each class the design point of ``V_c(u) = m V_D`` (residual
   0) is found by ray iteration: along the unit steepest-descent direction ``a`` of
   ``V_c`` a secant search on direct solves finds ``s`` with ``V_c(s a) = m V_D``;
   the analytic gradient (:func:`~flutterrisk.virtual_tests.gradients.class_speed_gradients`)
   at ``s a`` gives the next ``a``; it stops when ``a`` no longer turns (the design
   point's condition ``u* || -grad V_c(u*)``). Only the gradient's direction is used,
   since its length is that of the speed at fixed density (see the gradients module).
   This is the HL-RF fixed point reached through ray searches, which keep each
   iterate on the limit surface.
2. **Importance sampling on the chain**, independent of any model: points drawn from
   the mixture ``h = sum_k w_k N(u*_k, I)`` over the design points (``w_k`` the FORM
   probabilities ``Phi(-beta_k)`` with a floor, so that no found region is starved),
   the residual drawn from its own law (seeded by the point, as the active-learning
   oracle does), each solved on the chain; ``P = mean(1[g <= 0] phi(u) / h(u))``, in
   batches until its c.o.v. reaches ``target_cov`` or the budget is spent.

The estimate is unbiased whatever the design points are (every point of the space
has ``h > 0``); what the design points decide is its variance. Its standard error is
that of the sample, and the result says what it cannot see: failure regions other
than one per class (a second design point of one class, a region reached only with
the residual) are not searched, so the c.o.v. is conditional on those regions
carrying the POF. ``region_share`` (each mixture component's share of the estimate)
and the Pareto k-hat of the weights (:func:`flutterrisk.reliability.tails.mean_resolution`)
are the diagnostics: a region the mixture does not cover shows as rare failures with
large weights, i.e. a high k-hat, and the result is then not trusted.

Why not the kriging: on tail-gen 2 at a margin of 1.70 the subspace AK-IS spent its
500 solves and 80 minutes of kriging work and ended at 2.7e-11 with a c.o.v. of 0.43,
and importance sampling on the chain around its design point found no failure in 200
solves (CHANGELOG, step 16): the kriging's design point was not the chain's. Here the
design point comes from the chain's own gradients and every probability from the
chain's own solves.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import special

from flutterrisk.errors import InputError
from flutterrisk.surrogates.active_chain import ChainOracle, ray_crossing

__all__ = ["LINE_LIMITATIONS", "ChainDesignPoint", "ChainImportanceSampling",
           "ChainLineSampling", "ChainPofResult", "LineSamples", "RegionLines", "RegionSearch",
           "bivariate_tail", "chain_design_point", "form_importance_sampling",
           "form_line_sampling", "pair_intersections", "region_search", "sample_lines"]

#: ``sampler_version`` of the importance-sampling run stores
IS_SAMPLER_VERSION = "flutterrisk chain importance sampling 1"


@dataclass(frozen=True)
class ChainDesignPoint:
    """The design point of one mechanism class's limit state ``V_c(u) = m V_D``.

    Attributes
    ----------
    mechanism_class : str
        The class.
    u : ndarray (n_features,) or None
        The design point in the standard-normal features (None: not found).
    beta : float or None
        ``|u*|``, the reliability index (None: not found).
    eas : float
        The class's matched EAS at the last point solved [m/s].
    form_pof : float
        ``Phi(-beta)`` (0 when the class stays above the target within ``s_max``).
    converged : bool
        The direction stopped turning (``1 - cos`` at most the tolerance) and the last
        ray search met its speed tolerance.
    turn : float
        ``1 - cos`` of the angle between the last two directions.
    n_iterations : int
        Ray searches.
    n_solves : int
        Direct solves spent (each gradient counts as one: its matched search).
    reason : str
        Why the search stopped, in words.
    descent : ndarray (n_features,) or None
        Unit steepest-descent direction of the class's speed at ``u`` (its gradient
        met there, for the region search's span; not in :meth:`to_dict`).
    """

    mechanism_class: str
    u: NDArray[np.float64] | None
    beta: float | None
    eas: float
    form_pof: float
    converged: bool
    turn: float
    n_iterations: int
    n_solves: int
    reason: str
    descent: NDArray[np.float64] | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (``u`` as a list)."""
        return {"mechanism_class": self.mechanism_class,
                "u": None if self.u is None else [float(x) for x in self.u],
                "beta": self.beta, "eas": self.eas, "form_pof": self.form_pof,
                "converged": self.converged, "turn": self.turn,
                "n_iterations": self.n_iterations, "n_solves": self.n_solves,
                "reason": self.reason}


def _class_speed(evaluator: Any, u: NDArray[np.float64], c: str | None,
                 seen: list[str] | None = None) -> float:
    """Matched EAS of class ``c`` at ``u`` (residual 0), or of the lowest class when ``c``
    is None (its name appended to ``seen``); ``inf`` when it does not cross."""
    r = evaluator.evaluate_features(u)
    speeds = {k: float(x) for k, x in getattr(r, "class_flutter_speed", {}).items()
              if math.isfinite(float(x))}
    if c is None:
        if not speeds:
            return math.inf
        low = min(speeds, key=lambda k: speeds[k])
        if seen is not None:
            seen.append(low)
        return speeds[low]
    return speeds.get(c, math.inf)


def chain_design_point(evaluator: Any, mechanism_class: str | None,
                       direction: NDArray[np.float64], *,
                       target: float, gradient: Callable[[NDArray[np.float64]], Any],
                       v_nominal: float | None = None, s_start: float = 2.0,
                       s_max: float = 8.0, tol: float = 0.5, turn_tol: float = 1e-3,
                       max_iter: int = 8, known: Sequence[ChainDesignPoint] = (),
                       known_tol: float = 1.0) -> ChainDesignPoint:
    """Design point of ``V_c(u) = target`` by ray iteration on the direct chain.

    Parameters
    ----------
    evaluator : TailEvaluator
        The direct chain (``evaluate_features``; residual 0 here).
    mechanism_class : str or None
        The class whose limit state is searched; None: the lowest class where the
        first ray crosses (a restart of the region search), followed from there.
    direction : ndarray (n_features,)
        First ray direction (e.g. the class's steepest descent at the nominal).
    target : float
        ``m V_D`` [m/s EAS].
    gradient : callable
        ``u -> ClassSpeedGradients`` at ``u`` (its ``classes`` and ``directions()``).
    v_nominal : float, optional
        The class's matched EAS at the nominal [m/s] (default: one more solve).
    s_start : float
        First distance tried on the first ray [standard deviations]; later rays start
        at the last distance found.
    s_max : float
        Largest distance searched (a class above the target there has ``form_pof``
        below ``Phi(-s_max)``).
    tol : float
        Speed tolerance of the ray searches [m/s].
    turn_tol : float
        Convergence: ``1 - cos`` between successive directions.
    max_iter : int
        Ray searches at most.
    known : sequence of ChainDesignPoint
        Design points already found: a ray that crosses within ``known_tol`` of one of
        the same class stops there (not converged, "joins" it) without another
        gradient (a restart of the region search that finds nothing new).
    known_tol : float
        That distance [standard deviations].

    Returns
    -------
    ChainDesignPoint
    """
    a = np.asarray(direction, dtype=float).reshape(-1)
    nrm = float(np.linalg.norm(a))
    if not (np.all(np.isfinite(a)) and nrm > 0):
        raise InputError(f"the start direction of class {mechanism_class!r} is zero or "
                         "not finite")
    if not isinstance(max_iter, int) or max_iter < 1:
        raise InputError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    a = a / nrm
    c = mechanism_class
    n_solves, s_prev, turn = 0, float(s_start), math.inf
    if v_nominal is None:
        v_nominal = _class_speed(evaluator, np.zeros_like(a), c)
        n_solves += 1
    f0 = float(v_nominal) - target
    if f0 <= 0:
        return ChainDesignPoint(c or "", np.zeros_like(a), 0.0, float(v_nominal), 0.5, True,
                                0.0, 0, n_solves, "the nominal already fails")
    for it in range(1, max_iter + 1):
        seen: list[str] = []

        def speed(s: float, a: NDArray[np.float64] = a, seen: list[str] = seen,
                  c: str | None = c) -> float:
            return _class_speed(evaluator, s * a, c, seen)

        s, v, k = ray_crossing(speed, target=target, s_a=0.0, f_a=f0,
                               s_b=min(s_prev, s_max), s_max=s_max, tol=tol,
                               max_iter=max_iter)
        n_solves += k
        if c is None and s is not None:
            c = seen[-1]  # the class that crosses on this ray; followed from here on
        if s is None:
            above = math.isfinite(v) and v > target
            return ChainDesignPoint(
                c or "", None, None, v, 0.0, False, turn, it, n_solves,
                f"the class stays above the target within {s_max:g} standard deviations "
                "along its steepest descent (POF of this branch below Phi(-s_max))"
                if above else "the ray search did not converge")
        assert c is not None
        u, a_prev = s * a, a
        near = [d for d in known if d.mechanism_class == c and d.u is not None
                and float(np.linalg.norm(u - np.asarray(d.u))) <= known_tol]
        if near:
            return ChainDesignPoint(c, u, s, v, float(special.ndtr(-s)), False, turn, it,
                                    n_solves, f"joins the known design point of {c} (within "
                                    f"{known_tol:g} SD)")
        gr = gradient(u)
        n_solves += 1
        if c not in gr.classes:
            return ChainDesignPoint(c, u, s, v, float(special.ndtr(-s)), False, turn, it,
                                    n_solves, "the class has no crossing to differentiate "
                                    "at the ray's point")
        a_new = -np.asarray(gr.directions()[:, gr.classes.index(c)], dtype=float)
        turn = float(1.0 - np.clip(a @ a_new, -1.0, 1.0))
        if turn <= turn_tol:
            return ChainDesignPoint(c, u, s, v, float(special.ndtr(-s)), True, turn, it,
                                    n_solves, "converged", a_new)
        # half steps once the direction turns back and forth (a curved limit state)
        a = a_new if it < 3 else (a + a_new) / np.linalg.norm(a + a_new)
        s_prev = s
    return ChainDesignPoint(c or "", s_prev * a_prev, s_prev, v,
                            float(special.ndtr(-s_prev)), False, turn, max_iter,
                            n_solves, f"the direction still turns after {max_iter} ray "
                            "searches", a_new)


@dataclass(frozen=True, kw_only=True)
class ChainPofResult:
    """What :func:`form_importance_sampling` and :func:`form_line_sampling` both report.

    Attributes
    ----------
    quantity : str
        What ``pof`` is, in words.
    margin, v_dive : float
        ``m`` and ``V_D`` [m/s EAS] of ``P[V_f <= m V_D]``.
    pof, se, cov : float
        The estimate, its standard error and c.o.v.
    design_points : list of ChainDesignPoint
        One per mechanism class crossing at the nominal, then the new ones the
        restarts found.
    restarts_new_regions : list of bool
        Per restart of the region search, whether it found a new design point.
    form_pof : float
        Sum of the found regions' ``Phi(-beta)``.
    n_solves, n_design_solves : int
        Direct solves in all and for the design points.
    converged, trusted, resolved : bool
        c.o.v. at most ``target_cov`` within the budget; no flag; both.
    flags : list of str
        Why the estimate is not trusted.
    limitations : str
        What the c.o.v. cannot see.
    history : list of tuple
        ``(n, pof, cov)`` after each batch.
    """

    quantity: str
    margin: float
    v_dive: float
    pof: float
    se: float
    cov: float
    design_points: list[ChainDesignPoint]
    restarts_new_regions: list[bool]
    form_pof: float
    n_solves: int
    n_design_solves: int
    converged: bool
    trusted: bool
    flags: list[str]
    resolved: bool
    limitations: str
    history: list[tuple[int, float, float]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (every field; design points and regions as dicts)."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if f.name == "history":
                v = [list(h) for h in v]
            elif isinstance(v, list) and v and hasattr(v[0], "to_dict"):
                v = [x.to_dict() for x in v]
            out[f.name] = v
        return out


@dataclass(frozen=True, kw_only=True)
class ChainImportanceSampling(ChainPofResult):
    """Result of :func:`form_importance_sampling`.

    Attributes
    ----------
    quantity : str
        What ``pof`` is, in words.
    margin, v_dive : float
        ``m`` and ``V_D`` [m/s EAS] of ``P[V_f <= m V_D]``.
    pof, se, cov : float
        The importance-sampling estimate, its standard error and c.o.v. (``inf`` with no
        failure).
    n_samples, failures : int
        Importance samples solved and how many failed.
    design_points : list of ChainDesignPoint
        One per mechanism class crossing at the nominal, then the new ones the
        restarts found.
    restarts_new_regions : list of bool
        Per restart of the region search (a ray iteration from a random direction),
        whether it converged to a design point not found before.
    mixture_weights : list of float
        Weight of each found design point in the importance density.
    region_share : list of float
        Share of the estimate from each mixture component (responsibilities of the
        failing samples).
    form_pof : float
        Sum of the found classes' ``Phi(-beta)`` (the first-order series bound).
    pareto_k, k_threshold : float or None, float
        Pareto k-hat of the failing samples' weights and its sample-size threshold.
    n_solves : int
        Direct solves: design points plus importance samples (``n_design_solves`` and
        ``n_samples``; ``n_replayed`` of the samples came from the run store).
    n_design_solves, n_replayed : int
    converged : bool
        c.o.v. at most ``target_cov`` within the budget.
    trusted : bool
        No flag below.
    flags : list of str
        Why the estimate is not trusted.
    resolved : bool
        ``converged and trusted``.
    limitations : str
        What the c.o.v. cannot see.
    history : list of tuple
        ``(n_samples, pof, cov)`` after each batch.
    """

    n_samples: int
    failures: int
    mixture_weights: list[float]
    region_share: list[float]
    pareto_k: float | None
    k_threshold: float
    n_replayed: int


def form_importance_sampling(
    evaluator: Any, *, margin: float, budget: int = 500, target_cov: float = 0.1,
    seed: int = 0, runs: str | Path | None = None, v_max: float | None = None,
    residual: bool = True, min_samples: int = 100, min_failures: int = 10,
    weight_floor: float = 0.1, batch: int = 10,
    n_restarts: int = 3, restart_space: str = "gradient", new_region_tol: float = 1.0,
    gradient: Callable[[NDArray[np.float64]], Any] | None = None,
    s_max: float = 8.0, progress: Callable[[str], None] | None = None,
) -> ChainImportanceSampling:
    """``P[V_f <= m V_D]`` on the direct chain by FORM design points and importance
    sampling (see the module doc).

    Parameters
    ----------
    evaluator : TailEvaluator
        The direct chain of a matched-point deck (``evaluate_features``, ``field_model``,
        ``identity()``, ``v_dive``, ``feature_names``, ``n_freq``).
    margin : float
        ``m`` (> 0).
    budget : int
        Direct solves at most, design points included.
    target_cov : float
        Stop when the estimate's c.o.v. is at most this (in (0, 1)).
    seed : int
        Seed of the importance samples and of their residuals.
    runs : path, optional
        Run store of the importance samples (resumable: a rerun with the same settings
        replays the solved ones).
    v_max : float, optional
        Top of the analysed speed range [m/s EAS]; a sample without flutter counts as
        ``v_max`` (needed when one occurs).
    residual : bool
        Draw the field residual of each sample (the full random model).
    min_samples, min_failures : int
        No stop before this many samples and failures.
    weight_floor : float
        Smallest mixture weight of a found design point, as a fraction of equal
        weights.
    batch : int
        Samples solved between checks.
    n_restarts : int
        Restarts of the region search: ray iterations (following whichever class
        crosses first) from random directions, seeded by ``seed``. The result is
        trusted only when at least one was made and the last found no new region.
    restart_space : {"gradient", "full"}
        Where the restart directions are drawn: ``"gradient"``, the span of the
        gradients met so far (at the nominal and at each design point; in 157
        features a random direction of the full space does not reach the failure
        domain within ``s_max``); ``"full"``, every feature.
    new_region_tol : float
        A restart's design point is new when farther than this from every found one
        [standard deviations].
    gradient : callable, optional
        ``u -> ClassSpeedGradients`` (default
        :func:`~flutterrisk.virtual_tests.gradients.class_speed_gradients` on
        ``evaluator``).
    s_max : float
        Largest reliability index searched per class.
    progress : callable, optional
        ``str -> None``, told after each design point and batch.

    Returns
    -------
    ChainImportanceSampling

    Raises
    ------
    InputError
        Bad arguments, or no mechanism class found a design point (nothing to sample
        around).
    """
    from flutterrisk.reliability.tails import mean_resolution

    _check_arguments(margin=margin, budget=budget, target_cov=target_cov,
                     min_samples=min_samples, batch=batch, min_failures=min_failures,
                     n_restarts=n_restarts, restart_space=restart_space,
                     weight_floor=weight_floor)
    say = progress or (lambda s: None)
    v_dive = float(evaluator.v_dive)
    target = float(margin) * v_dive
    rs = region_search(evaluator, target=target, gradient=gradient, n_restarts=n_restarts,
                       space=restart_space, new_region_tol=new_region_tol, seed=seed,
                       s_max=s_max, progress=say)
    dps, new_regions, spent = rs.design_points, rs.new_regions, rs.n_solves
    found = [d for d in dps if d.u is not None]
    if not found:
        raise InputError(f"no mechanism class reaches {target:.6g} m/s EAS within {s_max:g} "
                         "standard deviations of the nominal: the POF is below "
                         f"Phi(-{s_max:g}) per class and there is nothing to sample around")
    flags = rs.flags()
    centres = np.stack([np.asarray(d.u, dtype=float) for d in found])
    fp = np.array([max(d.form_pof, 1e-300) for d in found])
    w = np.maximum(fp / fp.sum(), weight_floor / len(found))
    w = w / w.sum()
    n_feat = centres.shape[1]
    attrs = {**dict(evaluator.identity()), "sampler_version": IS_SAMPLER_VERSION,
             "seed": int(seed), "damage": "none", "active_margin": float(margin),
             "active_n_dim": n_feat, "active_subspace": "form_importance_sampling",
             "active_residual": int(bool(residual)), "v_dive": v_dive,
             "title": "importance sampling on the chain at its FORM design points"}
    oracle = ChainOracle(evaluator, runs, n_dim=n_feat, n_features=n_feat, margin=margin,
                         v_dive=v_dive, v_max=v_max, attrs=attrs,
                         feature_names=list(evaluator.feature_names),
                         n_freq=int(evaluator.n_freq), residual=residual, seed=int(seed))
    rng = np.random.default_rng([int(seed), 25])
    logw = np.log(w)
    us: list[NDArray[np.float64]] = []
    gs: list[NDArray[np.float64]] = []
    lcs: list[NDArray[np.float64]] = []  # log(phi / h) and responsibilities, per batch
    lqs: list[NDArray[np.float64]] = []
    history: list[tuple[int, float, float]] = []
    n_max = budget - spent
    if n_max < min_samples:
        oracle.close()
        raise InputError(f"the design points took {spent} of the {budget} solves: "
                         f"{n_max} are left, fewer than min_samples = {min_samples}")
    res = None
    try:
        n_done = 0
        while n_done < n_max:
            k = min(batch, n_max - n_done)
            n_done += k
            comp = rng.choice(len(found), size=k, p=w)
            u = centres[comp] + rng.standard_normal((k, n_feat))
            us.append(u)
            gs.append(oracle(u))
            lc_k, lq_k = _log_terms(u, centres, logw)
            lcs.append(lc_k)
            lqs.append(lq_k)
            u_all, g_all, lc = np.concatenate(us), np.concatenate(gs), np.concatenate(lcs)
            lv = np.where(g_all <= 0, lc, -np.inf)
            res = mean_resolution(lv, rel_mcse_max=target_cov)
            cov = res.rel_mcse if res.rel_mcse is not None else math.inf
            history.append((int(u_all.shape[0]), res.mean, cov))
            n_fail = int(np.sum(g_all <= 0))
            say(f"{u_all.shape[0]} samples: POF {res.mean:.4g}, c.o.v. {cov:.3f}, "
                f"{n_fail} failures")
            if (u_all.shape[0] >= min_samples and n_fail >= min_failures
                    and cov <= target_cov):
                break
    finally:
        oracle.close()
    assert res is not None
    u_all, g_all = np.concatenate(us), np.concatenate(gs)
    lc, lq = np.concatenate(lcs), np.concatenate(lqs)
    fail = g_all <= 0
    n_fail = int(fail.sum())
    cov = res.rel_mcse if res.rel_mcse is not None else math.inf
    contrib = np.where(fail, np.exp(lc - lc[fail].max()) if n_fail else 0.0, 0.0)
    share = ((contrib[:, None] * lq).sum(axis=0) / contrib.sum()).tolist() if n_fail \
        else [0.0] * len(found)
    if n_fail < min_failures:
        flags.append(f"{n_fail} failing samples, fewer than {min_failures}: the standard "
                     "error is not reliable")
    if res.pareto_k is not None and res.pareto_k > res.k_threshold:
        flags.append(f"Pareto k-hat of the weights {res.pareto_k:.2f} above "
                     f"{res.k_threshold:.2f}: failures where the importance density is "
                     "thin (a region it does not cover)")
    converged = bool(n_fail >= min_failures and cov <= target_cov)
    trusted = not flags
    return ChainImportanceSampling(
        quantity=(f"P[V_f <= {margin:g} V_D] of the full random model (field features and "
                  "residual) on the direct chain"),
        margin=float(margin), v_dive=v_dive, pof=res.mean, se=res.mcse, cov=cov,
        n_samples=int(u_all.shape[0]), failures=n_fail, design_points=dps,
        restarts_new_regions=new_regions,
        mixture_weights=[float(x) for x in w], region_share=[float(x) for x in share],
        form_pof=float(sum(d.form_pof for d in found)), pareto_k=res.pareto_k,
        k_threshold=res.k_threshold, n_solves=spent + int(u_all.shape[0]),
        n_design_solves=spent, n_replayed=oracle.n_replayed, converged=converged,
        trusted=trusted, flags=flags, resolved=converged and trusted,
        limitations=("one design point per mechanism class crossing at the nominal (of the "
                     "residual-free limit state); a second failure region of one class, or "
                     "one reached only through the residual, is not searched: the c.o.v. is "
                     "conditional on the found regions carrying the POF, and k-hat flags "
                     "failures far from them"),
        history=history)


def _check_arguments(*, margin: float, budget: int, target_cov: float, min_samples: int,
                     batch: int, min_failures: int, n_restarts: int, restart_space: str,
                     weight_floor: float) -> None:
    """InputError naming the first bad argument of :func:`form_importance_sampling`."""
    for name, val, lo in (("budget", budget, 1), ("min_samples", min_samples, 2),
                          ("batch", batch, 1), ("min_failures", min_failures, 0),
                          ("n_restarts", n_restarts, 0)):
        if not isinstance(val, int) or isinstance(val, bool) or val < lo:
            raise InputError(f"{name} must be an integer >= {lo}, got {val!r}")
    if not (isinstance(margin, int | float) and math.isfinite(margin) and margin > 0):
        raise InputError(f"margin must be a finite number > 0, got {margin!r}")
    if not (isinstance(target_cov, int | float) and 0 < target_cov < 1):
        raise InputError(f"target_cov must be in (0, 1), got {target_cov!r}")
    if restart_space not in ("gradient", "full"):
        raise InputError(f"restart_space must be 'gradient' or 'full', got {restart_space!r}")
    if not (isinstance(weight_floor, int | float) and 0 <= weight_floor <= 1):
        raise InputError(f"weight_floor must be in [0, 1], got {weight_floor!r}")


@dataclass(frozen=True)
class RegionSearch:
    """What :func:`region_search` returns.

    Attributes
    ----------
    design_points : list of ChainDesignPoint
        One per mechanism class crossing at the nominal, then the new ones the restarts
        found.
    new_regions : list of bool
        Per restart, whether it found a new design point.
    n_solves : int
        Direct solves spent (the nominal gradient's included).
    """

    design_points: list[ChainDesignPoint]
    new_regions: list[bool]
    n_solves: int

    @property
    def found(self) -> list[ChainDesignPoint]:
        """The design points with a region to sample (a point and ``beta > 0``)."""
        return [d for d in self.design_points if d.u is not None and d.beta]

    def flags(self) -> list[str]:
        """Why the search's result is not trusted (empty: nothing)."""
        flags = [f"design point of {d.mechanism_class} not converged: {d.reason}"
                 for d in self.design_points if not d.converged and d.u is not None]
        if not self.new_regions:
            flags.append("no region search (n_restarts = 0): regions other than one per "
                         "class are not looked for")
        elif self.new_regions[-1]:
            flags.append("the last restart of the region search found a new region: more "
                         "may exist")
        return flags


def region_search(evaluator: Any, *, target: float,
                  gradient: Callable[[NDArray[np.float64]], Any] | None = None,
                  n_restarts: int = 3, space: str = "gradient", new_region_tol: float = 1.0,
                  seed: int = 0, s_max: float = 8.0,
                  start_directions: Mapping[str, Any] | None = None,
                  deflate: bool = False,
                  progress: Callable[[str], None] | None = None) -> RegionSearch:
    """The failure regions of ``V_f <= target`` on the direct chain: the design point of
    every class crossing at the nominal (:func:`chain_design_point` from its steepest
    descent), then ``n_restarts`` ray iterations from random directions that follow
    whichever class crosses first.

    Parameters
    ----------
    evaluator : TailEvaluator
        The direct chain (``evaluate_features``, ``feature_names``).
    target : float
        The limit speed [m/s EAS, or the evaluator's speed unit].
    gradient : callable, optional
        ``u -> ClassSpeedGradients`` (default: the chain's analytic gradients,
        :func:`~flutterrisk.virtual_tests.gradients.class_speed_gradients`).
    n_restarts : int
        Restarts from random directions, seeded by ``seed``.
    space : {"gradient", "full"}
        Where the restart directions are drawn (see :func:`form_importance_sampling`).
    new_region_tol : float
        A restart's design point is new when farther than this from every found one
        [standard deviations].
    seed : int
        Seed of the restart directions.
    s_max : float
        Largest reliability index searched per class.
    start_directions : mapping, optional
        ``class -> direction``: where a class's ray iteration starts instead of its
        steepest descent at the nominal (e.g. its design direction at a nearby
        target, so that it converges in one or two gradients).
    deflate : bool
        Draw each restart's direction in the complement of the found design points'
        directions (when that leaves a tenth of it), so that restarts look away from
        the regions already found. Off by default: the tail's runs were made without
        it. On three orthogonal branches in 6-D (8 seeds, 6 restarts) it found 16 of the
        24 regions against 12 without (tests/surrogates/test_chain_importance.py): a
        help, not a guarantee.
    progress : callable, optional
        ``str -> None``, told after each design point.

    Returns
    -------
    RegionSearch
    """
    say = progress or (lambda s: None)
    if gradient is None:
        from flutterrisk.virtual_tests.gradients import class_speed_gradients

        def gradient(u: NDArray[np.float64]) -> Any:
            return class_speed_gradients(evaluator, u)

    g0 = gradient(np.zeros(len(evaluator.feature_names)))
    spent = 1
    dps: list[ChainDesignPoint] = []
    starts = dict(start_directions or {})
    for i, c in enumerate(g0.classes):
        a0 = np.asarray(starts[c], dtype=float) if c in starts else -g0.directions()[:, i]
        dp = chain_design_point(evaluator, c, a0, target=target, gradient=gradient,
                                v_nominal=float(g0.eas[i]), s_max=s_max)
        spent += dp.n_solves
        dps.append(dp)
        say(f"design point of {c}: beta {dp.beta}, FORM {dp.form_pof:.3g}, "
            f"{dp.n_solves} solves ({dp.reason})")
    rng = np.random.default_rng([int(seed), 16])
    new_regions: list[bool] = []
    v_nom = float(np.min(g0.eas))
    for j in range(n_restarts):
        if space == "full":
            a = rng.standard_normal(len(evaluator.feature_names))
        else:  # the span of the descent directions met so far
            span = [g0.directions()] + [d.descent[:, None] for d in dps
                                        if d.descent is not None]
            q, _ = np.linalg.qr(np.concatenate(span, axis=1))
            a = q @ rng.standard_normal(q.shape[1])
        if deflate:  # away from the regions found: the complement of their directions
            known_dirs = [np.asarray(d.u) / d.beta for d in dps if d.u is not None and d.beta]
            if known_dirs:
                qk, _ = np.linalg.qr(np.stack(known_dirs, axis=1))
                a_d = a - qk @ (qk.T @ a)
                if np.linalg.norm(a_d) > 0.1 * np.linalg.norm(a):
                    a = a_d
        dp = chain_design_point(evaluator, None, a, target=target, gradient=gradient,
                                v_nominal=v_nom, s_max=s_max, known=dps,
                                known_tol=new_region_tol)
        spent += dp.n_solves
        new = bool(dp.u is not None and dp.converged and all(
            d.u is None or float(np.linalg.norm(dp.u - d.u)) > new_region_tol for d in dps))
        new_regions.append(new)
        say(f"restart {j + 1}: {dp.mechanism_class or '-'} beta {dp.beta}, "
            f"{dp.n_solves} solves, {'a new region' if new else 'nothing new'} "
            f"({dp.reason})")
        if new:
            dps.append(dp)
    return RegionSearch(dps, new_regions, spent)


def _log_terms(u: NDArray[np.float64], centres: NDArray[np.float64],
               logw: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``log(phi(u) / h(u))`` per sample and the components' responsibilities."""
    lphi = -0.5 * np.einsum("ij,ij->i", u, u)
    lk = np.stack([logw[k] - 0.5 * np.einsum("ij,ij->i", u - c, u - c)
                   for k, c in enumerate(centres)], axis=1)
    lh = special.logsumexp(lk, axis=1)
    return lphi - lh, np.exp(lk - lh[:, None])


@dataclass(frozen=True)
class RegionLines:
    """Line sampling of one found region (:func:`form_line_sampling`).

    Attributes
    ----------
    mechanism_class : str
        The class whose speed the lines follow.
    beta : float
        The region's reliability index.
    pof, se : float
        ``mean Phi(-t_i)`` over the lines (``t_i`` each line's crossing) and its
        standard error.
    n_lines, n_solves : int
        Lines drawn and direct solves spent on them.
    not_crossing : int
        Lines whose class stays above the target up to ``beta + 4`` (counted as
        ``Phi(-(beta + 4))``, an upper bound).
    failing_throughout : int
        Lines already failing at ``beta - 4`` (counted as ``Phi(-(beta - 4))``, a lower
        bound; their line is not one-rooted).
    unconverged : int
        Lines whose crossing search did not meet the speed tolerance (their last point
        is counted).
    crossings : list of float
        The ``t_i``.
    slopes, curvatures : list of float
        The speed's ``dV/dt`` and ``d2V/dt2 / 2`` at each crossing, from a parabola
        through three of its search's solves or a line through two [speed unit per
        standard deviation, and per SD squared]; NaN where they give none.
    line_pofs : list of float
        Each line's POF (``Phi(-t_i)``, or what ``line_pof`` of :func:`sample_lines`
        gave); ``pof`` is their mean.
    """

    mechanism_class: str
    beta: float
    pof: float
    se: float
    n_lines: int
    n_solves: int
    not_crossing: int
    failing_throughout: int
    unconverged: int
    crossings: list[float]
    slopes: list[float] = field(default_factory=list)
    curvatures: list[float] = field(default_factory=list)
    line_pofs: list[float] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mechanism_class": self.mechanism_class, "beta": self.beta,
                "pof": self.pof, "se": self.se, "n_lines": self.n_lines,
                "n_solves": self.n_solves, "not_crossing": self.not_crossing,
                "failing_throughout": self.failing_throughout,
                "unconverged": self.unconverged, "crossings": self.crossings,
                "slopes": self.slopes, "curvatures": self.curvatures,
                "line_pofs": self.line_pofs}


@dataclass(frozen=True, kw_only=True)
class ChainLineSampling(ChainPofResult):
    """Result of :func:`form_line_sampling`.

    Attributes
    ----------
    quantity : str
        What ``pof`` is, in words.
    margin, v_dive : float
        ``m`` and ``V_D`` [m/s EAS].
    pof, se, cov : float
        ``sum_k P_k - sum_{i<j} P_ij`` (line-sampling POF of each region minus the
        FORM intersections of pairs), its standard error (the regions' in quadrature)
        and c.o.v.
    regions : list of RegionLines
        One per found design point.
    intersections : float
        ``sum_{i<j} P_ij``, the first-order (FORM) pair intersections subtracted.
    design_points : list of ChainDesignPoint
    restarts_new_regions : list of bool
    form_pof : float
        Sum of the found regions' ``Phi(-beta)``.
    n_solves, n_design_solves : int
        Direct solves in all and for the design points.
    converged, trusted, resolved : bool
        c.o.v. at most ``target_cov`` within the budget; no flag; both.
    flags : list of str
    limitations : str
    history : list of tuple
        ``(n_solves, pof, cov)`` after each batch of lines.
    """

    regions: list[RegionLines]
    intersections: float


def bivariate_tail(a: float, b: float, rho: float) -> float:
    """``P[X > a, Y > b]`` of a standard bivariate normal with correlation ``rho``,
    by quadrature of ``phi(x) Phi((rho x - b) / sqrt(1 - rho^2))`` (accurate far in the
    tail, where scipy's ``multivariate_normal.cdf`` has an absolute error of ~1e-8).

    Parameters
    ----------
    a, b : float
        Thresholds.
    rho : float
        Correlation in [-1, 1].

    Returns
    -------
    float
    """
    from scipy import integrate

    rho = float(np.clip(rho, -1.0, 1.0))
    if rho >= 1.0 - 1e-12:
        return float(special.ndtr(-max(a, b)))
    if rho <= -1.0 + 1e-12:
        return max(0.0, float(special.ndtr(-a) - special.ndtr(b)))
    r = math.sqrt(1.0 - rho * rho)

    def f(x: float) -> float:
        return float(math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi)
                     * special.ndtr((rho * x - b) / r))

    val = integrate.quad(f, a, a + 40.0, epsabs=0.0, epsrel=1e-10, limit=200)[0]
    return float(max(val, 0.0))


def pair_intersections(found: list[ChainDesignPoint]) -> float:
    """``sum_{i<j} P_ij`` of the found regions' FORM half-spaces.

    Parameters
    ----------
    found : list of ChainDesignPoint
        Design points, each with ``u`` and ``beta > 0``.

    Returns
    -------
    float
        The sum of :func:`bivariate_tail` over the pairs (0 for one point).
    """
    inter = 0.0
    for i, di in enumerate(found):
        for dj in found[i + 1:]:
            bi, bj = float(di.beta or 0.0), float(dj.beta or 0.0)
            ai = np.asarray(di.u, dtype=float) / bi
            aj = np.asarray(dj.u, dtype=float) / bj
            inter += bivariate_tail(bi, bj, float(ai @ aj))
    return inter


def _line_crossing(speed: Callable[[float], float], *, target: float, beta: float,
                   slope: float, tol: float, max_iter: int = 8, min_points: int = 2,
                   curvature: float = 0.0
                   ) -> tuple[float, int, str, tuple[float, float]]:
    """``t`` where the speed along a line reaches ``target``; the crossing, the solves,
    ``""`` / ``"not_crossing"`` / ``"failing_throughout"`` / ``"unconverged"`` (the
    last point after ``max_iter`` steps), and the speed's local fit at the crossing,
    ``(dV/dt, d2V/dt2 / 2)`` (:func:`_local_fit`; NaN what the points do not give).

    A secant from ``beta`` (first step by the model ``slope delta + curvature delta^2``
    of the speed, ``slope`` < 0: the design point's mean slope, or the median fit of
    the region's earlier lines) inside ``[beta - 4, beta + 4]``; a point without a
    crossing of the class (``inf``: above the analysed range) counts as safe. Once a
    safe and a failing point are known the steps stay between them (bisection when the
    secant leaves the bracket or a speed is not finite).

    It stops once one of its last two speeds is within ``tol`` of ``target`` and
    returns the secant root through those two points, not the last point: an error of
    ``tol / |slope|`` in ``t`` is ``beta tol / |slope|`` relative in ``Phi(-t)`` (0.5 at
    ``beta`` 5.2 with 0.5 m/s on the tail's 5.2 m/s a standard deviation along its
    design direction), the secant root's is of second order. When the first point is
    already within ``tol`` the second is at least ``SLOPE_STEP`` away, so that the local
    fit (:func:`_local_fit`, over the points within ``SLOPE_SPAN``) is not that of two
    points a rounding error apart. With ``min_points`` 3 a line
    converged on two solves gets a third, ``2 SLOPE_STEP`` beyond the crossing on the
    side away from the others, for its curvature.
    """
    lo, hi = beta - 4.0, beta + 4.0
    safe, fail = -math.inf, math.inf  # largest safe t, smallest failing t seen
    t_prev, f_prev = math.nan, math.nan
    t, n = beta, 0
    pts: list[tuple[float, float]] = []
    for _ in range(max_iter + 1):
        f = speed(t) - target
        n += 1
        pts.append((t, f))
        if f > 0 or not math.isfinite(f):
            safe = max(safe, t)
        else:
            fail = min(fail, t)
        if math.isfinite(f) and math.isfinite(f_prev) and f != f_prev:
            t_new = t - f * (t - t_prev) / (f - f_prev)
        elif math.isfinite(f) and math.isnan(t_prev):
            disc = slope * slope - 4.0 * curvature * f
            t_new = t + (-2.0 * f / (slope - math.sqrt(disc)) if curvature and disc >= 0
                         else -f / slope)
            if abs(f) <= tol:  # a second point far enough for the slope
                t_new = t + math.copysign(max(abs(t_new - t), SLOPE_STEP), t_new - t)
        else:
            t_new = t + (1.0 if f > 0 or not math.isfinite(f) else -1.0)
        bracketed = math.isfinite(safe) and math.isfinite(fail)
        if n >= 2 and math.isfinite(f) and math.isfinite(f_prev) and \
                min(abs(f), abs(f_prev)) <= tol:
            inside = min(safe, fail) <= t_new <= max(safe, fail) if bracketed else \
                abs(t_new - t) <= abs(t - t_prev)
            t_root = float(t_new) if inside else t
            if n < min_points:
                side = 1.0 if np.mean([p[0] for p in pts]) < t_root else -1.0
                t3 = t_root + side * 2.0 * SLOPE_STEP
                pts.append((t3, speed(t3) - target))
                n += 1
            return t_root, n, "", _local_fit(pts, t_root)
        if bracketed and not min(safe, fail) < t_new < max(safe, fail):
            t_new = 0.5 * (safe + fail)
        t_new = float(np.clip(t_new, lo, hi))
        if t_new == t and t in (lo, hi):
            return t, n, ("not_crossing" if t == hi else "failing_throughout"), NO_FIT
        t_prev, f_prev, t = t, f, t_new
    return t_prev, n, "unconverged", NO_FIT


#: the second point of a line search whose first is already within tolerance is at
#: least this far from it, and a slope needs two points this far apart [SD]
SLOPE_STEP = 0.25
#: the slope at a crossing is through points at most this far from the last [SD]
SLOPE_SPAN = 1.5


#: no local fit
NO_FIT = (math.nan, math.nan)


def _median_fit(fits: list[tuple[float, float]]) -> tuple[float, float] | None:
    """The median slope (< 0) and curvature of a region's lines so far (curvature 0
    without any), None with fewer than 3 slopes: the first step of its next lines."""
    a = [x for x, _ in fits if math.isfinite(x) and x < 0]
    b = [y for _, y in fits if math.isfinite(y)]
    if len(a) < 3:
        return None
    return float(np.median(a)), float(np.median(b)) if b else 0.0


def _local_fit(pts: list[tuple[float, float]], t: float) -> tuple[float, float]:
    """``(dV/dt, d2V/dt2 / 2)`` at ``t`` from the search's finite points within
    ``SLOPE_SPAN`` of it: a parabola through the three nearest when there are three
    ``0.2 SLOPE_STEP`` or more apart, else a line through the two farthest apart
    (curvature NaN), else nothing."""
    near = sorted({round(tj, 12): (tj, fj) for tj, fj in pts
                   if math.isfinite(fj) and abs(tj - t) <= SLOPE_SPAN}.values(),
                  key=lambda p: abs(p[0] - t))
    gap = 0.2 * SLOPE_STEP
    if len(near) >= 3:
        (t1, f1), (t2, f2), (t3, f3) = near[:3]
        if min(abs(t1 - t2), abs(t1 - t3), abs(t2 - t3)) >= gap:
            c2, c1, _ = np.polyfit([t1, t2, t3], [f1, f2, f3], 2)
            return float(2 * c2 * t + c1), float(c2)
    if len(near) >= 2:
        (ta, fa), (tb, fb) = min(near, key=lambda p: p[0]), max(near, key=lambda p: p[0])
        if tb - ta >= gap:
            return float((fb - fa) / (tb - ta)), math.nan
    return NO_FIT


def _lines(evaluator: Any, dp: ChainDesignPoint, k: int, n: int, start: int, *,
           target: float, v_nominal: float, seed: int, residual: bool, tol: float,
           min_points: int = 2, model: tuple[float, float] | None = None
           ) -> tuple[list[float], int, list[str], list[tuple[float, float]]]:
    """``n`` more lines of region ``k`` (lines ``start..start+n-1``): their crossings,
    the solves, their kinds and the speed's local fit at each crossing."""
    assert dp.u is not None and dp.beta
    alpha = np.asarray(dp.u, dtype=float) / dp.beta
    # the first step's model: the region's earlier lines, else the mean slope along
    # alpha [speed unit per SD]
    slope, curv = model if model is not None else (-(v_nominal - target) / dp.beta, 0.0)
    c = dp.mechanism_class
    ts, kinds, fits, spent = [], [], [], 0
    for i in range(start, start + n):
        z = np.random.default_rng([int(seed), 7, k, i]).standard_normal(alpha.size)
        u_perp = z - (z @ alpha) * alpha

        def speed(t: float, u_perp: NDArray[np.float64] = u_perp, i: int = i) -> float:
            u = u_perp + t * alpha
            rng = np.random.default_rng([int(seed), 8, k, i]) if residual else None
            r = (evaluator.evaluate_features(u) if rng is None
                 else evaluator.evaluate_features(u, rng))
            v = float(getattr(r, "class_flutter_speed", {}).get(c, math.nan))
            return v if math.isfinite(v) else math.inf

        t, m, kind, fit = _line_crossing(speed, target=target, beta=float(dp.beta),
                                         slope=slope, tol=tol, min_points=min_points,
                                         curvature=curv)
        ts.append(t)
        kinds.append(kind)
        fits.append(fit)
        spent += m
    return ts, spent, kinds, fits


@dataclass(frozen=True)
class LineSamples:
    """What :func:`sample_lines` returns.

    Attributes
    ----------
    regions : list of RegionLines
        One per design point sampled.
    pof, se, cov : float
        ``sum_k P_k - sum_{i<j} P_ij``, its standard error and c.o.v.
    intersections : float
        ``sum_{i<j} P_ij``, the FORM pair intersections subtracted.
    n_solves : int
        Direct solves in all (those spent before the lines included).
    history : list of tuple
        ``(n_solves, pof, cov)`` after each batch.
    flags : list of str
        Lines whose crossing search did not converge, or that fail throughout.
    """

    regions: list[RegionLines]
    pof: float
    se: float
    cov: float
    intersections: float
    n_solves: int
    history: list[tuple[int, float, float]]
    flags: list[str]


def sample_lines(evaluator: Any, found: list[ChainDesignPoint], *,
                 target: float | Sequence[float], v_nominal: Sequence[float], budget: int,
                 spent: int = 0, target_cov: float = 0.1, seed: int = 0,
                 residual: bool = True, min_lines: int = 10, batch: int = 5,
                 tol: float = 0.5,
                 line_pof: Callable[[int, NDArray[np.float64], NDArray[np.float64],
                                     NDArray[np.float64]], NDArray[np.float64]] | None = None,
                 intersections: float | None = None, min_points: int = 2,
                 progress: Callable[[str], None] | None = None) -> LineSamples:
    """Line sampling of ``V_f <= target`` along given design points.

    For a design point ``u*_k = beta_k alpha_k`` of class ``c_k``, each line is
    ``u_perp + t alpha_k`` with ``u_perp`` a standard-normal draw projected orthogonal
    to ``alpha_k`` and the field residual drawn once per line; a secant search in ``t``
    (from ``beta_k``) finds where ``V_{c_k}`` reaches the target, and the line
    contributes ``Phi(-t)``. ``P_k`` is the lines' mean: unbiased for any direction
    when each line crosses once, exact on a half-space, so the direction decides only
    the variance. The regions are joined by ``P = sum_k P_k - sum_{i<j} P_ij``, ``P_ij``
    the FORM intersection of the two half-spaces (:func:`bivariate_tail`); lines go in
    batches to the region with the largest variance until the c.o.v. reaches
    ``target_cov`` or ``budget`` is spent.

    Parameters
    ----------
    evaluator : TailEvaluator
        The direct chain (``evaluate_features(u, rng)``, its ``class_flutter_speed``).
    found : list of ChainDesignPoint
        The design points (each with ``u`` and ``beta > 0``).
    target : float or sequence of float
        The limit speed [the evaluator's speed unit], or one per design point.
    v_nominal : sequence of float
        Each class's speed at the origin (the first secant step's mean slope).
    budget : int
        Direct solves at most, ``spent`` included.
    spent : int
        Solves already spent (the design points').
    target_cov : float
        Stop at this c.o.v.
    seed : int
        Seed of the lines and their residuals.
    residual : bool
        Draw the field residual (once per line).
    min_lines, batch : int
        Lines per region before any stop, and lines per batch.
    tol : float
        Speed tolerance of the crossings [the evaluator's speed unit].
    line_pof : callable, optional
        ``(k, t, dV/dt, d2V/dt2 / 2) -> POF`` of the lines of region ``k`` (arrays, one
        entry a line: its crossing and local fit, NaN where unknown), recomputed over
        all of them after each batch (default ``Phi(-t)``; e.g. with one more input
        integrated along each line, :func:`flutterrisk.surrogates.chain_e9.
        e9_line_sampling`).
    intersections : float, optional
        ``sum_{i<j} P_ij`` to subtract (default: the FORM intersections of ``found``).
    min_points : int
        Solves per converged line at least: 3 gives each line's curvature (for
        ``line_pof``).
    progress : callable, optional
        ``str -> None``, told after each batch.

    Returns
    -------
    LineSamples

    Raises
    ------
    InputError
        No design point, or a budget too small for two lines per region.
    """
    if not found or any(d.u is None or not d.beta for d in found):
        raise InputError("sample_lines needs design points, each with a point and beta > 0")
    targets = ([float(target)] * len(found) if isinstance(target, int | float)
               else [float(x) for x in target])
    if len(v_nominal) != len(found) or len(targets) != len(found):
        raise InputError(f"{len(found)} design points need as many v_nominal and targets, "
                         f"got {len(v_nominal)} and {len(targets)}")
    if not isinstance(min_lines, int) or min_lines < 2:
        raise InputError(f"min_lines must be an integer >= 2, got {min_lines!r}")
    say = progress or (lambda s: None)
    ts: list[list[float]] = [[] for _ in found]
    fits: list[list[tuple[float, float]]] = [[] for _ in found]
    kinds: list[list[str]] = [[] for _ in found]
    n_sol = [0] * len(found)
    history: list[tuple[int, float, float]] = []
    inter = pair_intersections(found) if intersections is None else float(intersections)

    def pofs(k: int) -> NDArray[np.float64]:
        t = np.array(ts[k], dtype=float)
        if line_pof is None:
            return np.asarray(special.ndtr(-t), dtype=float)
        f = np.array(fits[k], dtype=float).reshape(-1, 2)
        return np.asarray(line_pof(k, t, f[:, 0], f[:, 1]), dtype=float)

    def estimate() -> tuple[float, float, list[float]]:
        ps = [pofs(k) for k in range(len(found))]
        var = [float(np.var(p, ddof=1)) / len(p) if len(p) > 1 else math.inf for p in ps]
        p = sum(float(np.mean(p)) for p in ps) - inter
        return p, math.sqrt(sum(var)), var

    cost = 3 * batch  # about three solves a line
    while spent + cost <= budget:
        short = [k for k in range(len(found)) if len(ts[k]) < min_lines]
        if short:
            k = short[0]
        else:
            p, se, var = estimate()
            if p > 0 and se / p <= target_cov:
                break
            k = int(np.argmax(var))
        new, m, kd, fk = _lines(evaluator, found[k], k, batch, len(ts[k]), target=targets[k],
                                v_nominal=v_nominal[k], seed=seed, residual=residual,
                                tol=tol, min_points=min_points, model=_median_fit(fits[k]))
        ts[k] += new
        fits[k] += fk
        kinds[k] += kd
        n_sol[k] += m
        spent += m
        if all(len(t) >= 2 for t in ts):
            p, se, _ = estimate()
            history.append((spent, p, se / p if p > 0 else math.inf))
            say(f"{spent} solves: POF {p:.4g}, c.o.v. {history[-1][2]:.3f}, lines "
                f"{[len(t) for t in ts]}")
    if not all(len(t) >= 2 for t in ts):
        raise InputError(f"the budget of {budget} solves left too few lines (the design "
                         f"points took {spent - sum(n_sol)}): give a larger budget")
    p, se, _ = estimate()
    regions, flags = [], []
    for k, d in enumerate(found):
        pk = pofs(k)
        r = RegionLines(
            d.mechanism_class, float(d.beta or 0.0), float(pk.mean()),
            float(pk.std(ddof=1) / math.sqrt(pk.size)), int(pk.size), n_sol[k],
            kinds[k].count("not_crossing"), kinds[k].count("failing_throughout"),
            kinds[k].count("unconverged"), [float(x) for x in ts[k]],
            [float(a) for a, _ in fits[k]], [float(b) for _, b in fits[k]],
            [float(x) for x in pk])
        regions.append(r)
        if r.unconverged:
            flags.append(f"{r.unconverged} lines of {r.mechanism_class} whose crossing "
                         "search did not converge")
        if r.failing_throughout:
            flags.append(f"{r.failing_throughout} lines of {r.mechanism_class} fail "
                         f"throughout (already at beta - 4): not one-rooted, the estimate "
                         "is a lower bound there")
    return LineSamples(regions, p, se, se / p if p > 0 else math.inf, inter, spent,
                       history, flags)


#: what :func:`form_line_sampling`'s c.o.v. cannot see
LINE_LIMITATIONS = (
    "each line is taken as one-rooted (failing beyond its crossing, as a half-space); "
    "regions are joined with first-order (FORM) pair intersections; regions other than "
    "one per class and those the restarts found are not searched, and the restarts search "
    "the span of the gradients met")


def form_line_sampling(
    evaluator: Any, *, margin: float, budget: int = 500, target_cov: float = 0.1,
    seed: int = 0, residual: bool = True, min_lines: int = 10, batch: int = 5,
    n_restarts: int = 3, restart_space: str = "gradient", new_region_tol: float = 1.0,
    tol: float = 0.5, gradient: Callable[[NDArray[np.float64]], Any] | None = None,
    s_max: float = 8.0, progress: Callable[[str], None] | None = None,
) -> ChainLineSampling:
    """``P[V_f <= m V_D]`` on the direct chain by FORM design points and line sampling
    along each (see the module doc for the design points and region search, and
    :func:`sample_lines` for the lines).

    Parameters
    ----------
    evaluator : TailEvaluator
        The direct chain (as :func:`form_importance_sampling`).
    margin : float
        ``m`` (> 0).
    budget : int
        Direct solves at most, design points included.
    target_cov : float
        Stop at this c.o.v. (in (0, 1)).
    seed : int
        Seed of the lines and their residuals.
    residual : bool
        Draw the field residual (once per line).
    min_lines, batch : int
        Lines per region before any stop, and lines per batch.
    n_restarts, restart_space, new_region_tol
        The region search (as :func:`form_importance_sampling`).
    tol : float
        Speed tolerance of the crossings [m/s].
    gradient : callable, optional
        ``u -> ClassSpeedGradients`` (default: the chain's analytic gradients).
    s_max : float
        Largest reliability index searched per class.
    progress : callable, optional
        ``str -> None``.

    Returns
    -------
    ChainLineSampling

    Raises
    ------
    InputError
        Bad arguments, or no class found a design point.
    """
    _check_arguments(margin=margin, budget=budget, target_cov=target_cov, min_samples=2,
                     batch=batch, min_failures=0, n_restarts=n_restarts,
                     restart_space=restart_space, weight_floor=0.0)
    if not isinstance(min_lines, int) or min_lines < 2:
        raise InputError(f"min_lines must be an integer >= 2, got {min_lines!r}")
    say = progress or (lambda s: None)
    v_dive = float(evaluator.v_dive)
    target = float(margin) * v_dive
    rs = region_search(evaluator, target=target, gradient=gradient, n_restarts=n_restarts,
                       space=restart_space, new_region_tol=new_region_tol, seed=seed,
                       s_max=s_max, progress=say)
    found = rs.found
    if not found:
        raise InputError(f"no mechanism class reaches {target:.6g} m/s EAS within {s_max:g} "
                         "standard deviations of the nominal (or it fails at the nominal): "
                         "there is no design point to sample lines along")
    n_design = rs.n_solves
    nominal = evaluator.evaluate_features(np.zeros(np.asarray(found[0].u).size))
    v_nom = [float(getattr(nominal, "class_flutter_speed", {}).get(d.mechanism_class,
                                                                  math.nan)) for d in found]
    # the mean slope along alpha; a class without a crossing at the nominal: 1 m/s a SD
    v_nom = [v if math.isfinite(v) else target + float(d.beta or 1.0)
             for v, d in zip(v_nom, found, strict=True)]
    ls = sample_lines(evaluator, found, target=target, v_nominal=v_nom, budget=budget,
                      spent=n_design + 1, target_cov=target_cov, seed=seed,
                      residual=residual, min_lines=min_lines, batch=batch, tol=tol,
                      progress=say)
    flags = rs.flags() + ls.flags
    converged = bool(ls.cov <= target_cov)
    return ChainLineSampling(
        quantity=(f"P[V_f <= {margin:g} V_D] of the full random model (field features and "
                  "residual) on the direct chain"),
        margin=float(margin), v_dive=v_dive, pof=ls.pof, se=ls.se, cov=ls.cov,
        regions=ls.regions, intersections=ls.intersections, design_points=rs.design_points,
        restarts_new_regions=rs.new_regions,
        form_pof=float(sum(d.form_pof for d in found)), n_solves=ls.n_solves,
        n_design_solves=n_design, converged=converged, trusted=not flags, flags=flags,
        resolved=converged and not flags, limitations=LINE_LIMITATIONS,
        history=ls.history)
