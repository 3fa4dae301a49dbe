"""[E9] at ``Y = 1`` on the direct chain by line sampling in the features, the airspeed
integrated along each line (issue 25 sec. 4: the margins stage's POFs below what the
validation runs cover).

The margins stage's ``pof_e9_y1`` at margin factor ``m`` is

    P[V_a > m V_f(u, r) / V_s]

with ``V_f`` the chain's flutter speed of the standard-normal field features ``u`` and
its field residual ``r``, ``V_s`` the population's scale (the flutter speed at ``U = 1``)
and ``V_a`` the life-maximum airspeed, a Gumbel in units of ``V_D``. With ``xi`` the
airspeed's standard-normal input (``V_a = mu - beta ln(-ln Phi(xi))``) it is the POF of
``W(u, xi) <= V_D`` in ``n + 1`` standard-normal inputs, where

    W_c(u, xi) = V_D m V_c(u) / (V_s V_a(xi))

for each mechanism class ``c`` (:class:`AirspeedChain`; ``V_f = min_c V_c``, so ``W`` is
again a series system, one branch per class). Every ``W`` costs one direct solve; the
airspeed is closed form.

:func:`e9_line_sampling`:

1. **Design points in the features** (:func:`~flutterrisk.surrogates.chain_importance.
   region_search`) of ``V_f(u) = T_0 = V_s V_a(XI_START) / m``, a threshold in the
   Gumbel's upper tail: one per class from its analytic gradient, then restarts.
2. **The airspeed's design value.** The chain's analytic gradients are those of the
   speed at fixed density (:mod:`flutterrisk.virtual_tests.gradients`): their
   directions are right, their lengths are not the matched speed's. The design point
   in ``(u, xi)`` needs the relative weight of the two, so it is placed with the
   class's mean slope along its direction ``a`` (``k = (T_0 - V_c(0)) / beta_0``, from
   solves already made): ``u = s(xi) a``, ``s(xi) = beta_0 + (T(xi) - T_0) / k``,
   ``T(xi) = V_s V_a(xi) / m``, and ``xi*`` minimises ``s(xi)^2 + xi^2``. The feature
   design point is then found again at ``T* = T(xi*)`` from the same direction (a few
   ray solves), and ``xi*`` placed again from it.
3. **Line sampling in the features, the airspeed integrated along each line**
   (:func:`~flutterrisk.surrogates.chain_importance.sample_lines`): each line
   ``u_perp + t a`` is searched (secant, direct solves, three at least) for its
   crossing ``t*`` of ``T*``; the parabola through its solves gives ``V(t)`` near
   it, hence the crossing ``t_c(xi)`` of every threshold ``T(xi)``, and the line's
   POF is ``int phi(xi) Phi(-t_c(xi)) dxi`` (600-node Gauss-Legendre on ``[-8, 12]``).
   Averaged over the lines this is [E9] of the region; regions are joined with the
   FORM intersections of their ``(u, xi)`` design points.

Why the airspeed is integrated and not sampled: as one more input of the lines, the
Gumbel's quantile curves the limit state toward the origin (``V_a`` grows like
``xi^2 / 2`` in its upper tail), a few lines then carry most of the POF, and the
lines' c.o.v. came out 3 to 4 times too small on a chain with a known answer
(tests/surrogates/test_chain_e9.py; mean 0.95 and 0.91 of it over 30 runs). Integrated
along each line, a chain linear in the features has no spread between lines at all,
and what is left is that of the structure alone. Line sampling is unbiased whatever
its direction when each line crosses once (``V_c`` falls along it), so the
approximate slope of step 2 costs variance, not bias; the parabola along each line is
a model (exact for a quadratic speed; ``limitations`` says so).

Against :func:`~flutterrisk.surrogates.active_chain.e9_active_learning` (the kriging in
the gradient subspace, importance sampling below what its candidates resolve), on
tail-gen 2 (docs/results/tail_small_pof): at m 1.10 1.01e-3 in 187 solves against
9.27e-4 in 192; at m 1.15 8.94e-7 (c.o.v. 0.098) in 239 solves against 7.79e-7 (0.066)
in 498, agreeing within their errors (z +0.66, +1.13). The lines need no kriging work
and say what each region carries; both stay available to the job
(``margins.active_method``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import optimize, special

from flutterrisk.errors import InputError
from flutterrisk.surrogates.chain_importance import (
    LINE_LIMITATIONS,
    ChainDesignPoint,
    ChainLineSampling,
    chain_design_point,
    pair_intersections,
    region_search,
    sample_lines,
)

__all__ = ["AirspeedChain", "E9LineSampling", "e9_line_sampling"]

#: the airspeed's standard-normal input is clipped here (``log_ndtr`` keeps ``-ln Phi``
#: accurate to about 37; beyond 30 the Gumbel quantile is 30 scale units above mu)
XI_MAX = 30.0
#: the airspeed's input of the region search's threshold ``T_0 = V_s V_a(XI_START) / m``
#: (``V_a`` = mu + 3.6 beta): the Gumbel's upper tail, where [E9]'s design points lie
#: on the tail (``xi*`` 4.2 at m 1.15, docs/results/tail_small_pof)
XI_START = 2.0


class AirspeedChain:
    """The direct chain with the life-maximum airspeed as its last input.

    ``evaluate_features((u, xi))`` solves ``u`` on ``evaluator`` and returns its
    result with every class speed ``V_c`` (and the flutter speed) replaced by
    ``W_c = V_D m V_c / (V_s V_a(xi))``, so that ``W <= V_D`` is [E9]'s failure
    ``V_a > m V_f / V_s``.

    Parameters
    ----------
    evaluator : TailEvaluator
        The direct chain (``evaluate_features``, ``feature_names``, ``v_dive``).
    margin : float
        ``m``, the design margin factor (> 0).
    v_scale : float
        ``V_s`` [the chain's speed unit]: the flutter speed at ``U = 1`` (> 0).
    airspeed : Gumbel
        The life-maximum airspeed (``mu``, ``beta``; units of ``V_D``).
    """

    def __init__(self, evaluator: Any, *, margin: float, v_scale: float,
                 airspeed: Any) -> None:
        self.evaluator = evaluator
        self.margin = float(margin)
        self.v_scale = float(v_scale)
        self.mu, self.beta = float(airspeed.mu), float(airspeed.beta)
        self.v_dive = float(evaluator.v_dive)
        self.feature_names = [*evaluator.feature_names, "airspeed_xi"]
        self.n_freq = int(getattr(evaluator, "n_freq", 0))

    def airspeed(self, xi: float) -> float:
        """``V_a(xi) = mu - beta ln(-ln Phi(xi))`` [units of ``V_D``]."""
        x = min(float(xi), XI_MAX)
        return self.mu - self.beta * math.log(-float(special.log_ndtr(x)))

    def threshold(self, xi: float) -> float:
        """``T(xi) = V_s V_a(xi) / m``: the flutter speed below which [E9] fails."""
        return self.v_scale * self.airspeed(xi) / self.margin

    def scale(self, xi: float) -> float:
        """``W / V = V_D m / (V_s V_a(xi))``; ``inf`` when ``V_a <= 0`` (no failure)."""
        va = self.airspeed(xi)
        return self.v_dive * self.margin / (self.v_scale * va) if va > 0 else math.inf

    def evaluate_features(self, features: NDArray[np.float64], rng: Any = None) -> Any:
        """The chain's result at ``u = features[:-1]`` with its speeds as ``W``."""
        f = np.asarray(features, dtype=float).reshape(-1)
        u, k = f[:-1], self.scale(float(f[-1]))
        r = (self.evaluator.evaluate_features(u) if rng is None
             else self.evaluator.evaluate_features(u, rng))
        cs = {c: float(v) * k for c, v in getattr(r, "class_flutter_speed", {}).items()}
        return dataclasses.replace(r, features=f, flutter_speed=float(r.flutter_speed) * k,
                                   class_flutter_speed=cs)


@dataclass(frozen=True, kw_only=True)
class E9LineSampling(ChainLineSampling):
    """Result of :func:`e9_line_sampling` (``to_dict()``: a margins row's
    ``resolution.pof_e9_y1.active_learning``).

    Attributes
    ----------
    quantity : str
        What ``pof`` is, in words.
    margin, v_dive : float
        ``m`` and ``V_D`` [the chain's speed unit].
    pof, se, cov : float
        ``sum_k P_k - sum_{i<j} P_ij`` (each region's lines, the airspeed integrated
        along each, minus the FORM intersections of pairs in ``(u, xi)``), its standard
        error and c.o.v.
    regions : list of RegionLines
        The lines of each region, in the features; ``line_pofs`` their POFs with the
        airspeed integrated.
    intersections : float
        ``sum_{i<j} P_ij`` of :attr:`airspeed_points`.
    design_points : list of ChainDesignPoint
        The region search's design points in the features, of ``V_f = T_0``.
    restarts_new_regions : list of bool
        Per restart of the region search, whether it found a new design point.
    form_pof : float
        Sum of ``Phi(-beta)`` of :attr:`airspeed_points`.
    n_solves, n_design_solves : int
        Direct solves in all and for the design points (analytic gradients count one
        each).
    converged, trusted, resolved : bool
        c.o.v. at most ``target_cov``; no flag; both.
    flags : list of str
        Why not trusted.
    limitations : str
        What the c.o.v. cannot see.
    history : list of tuple
        ``(n_solves, pof, cov)`` after each batch of lines.
    v_scale : float
        ``V_s`` [the chain's speed unit].
    airspeed : list of float
        The Gumbel's ``[mu, beta]`` [units of ``V_D``].
    threshold : float
        ``T_0 = V_s V_a(XI_START) / m``, the region search's limit speed.
    airspeed_points : list of ChainDesignPoint
        The design points moved along the airspeed's axis, in ``(u, xi)``.
    target_cov : float
        The target c.o.v.
    budget, seed : int
        The settings.
    method : str
        The estimator.
    why : str
        Why not resolved (empty when resolved).
    """

    v_scale: float
    airspeed: list[float]
    threshold: float
    airspeed_points: list[ChainDesignPoint]
    target_cov: float
    budget: int
    seed: int
    method: str
    why: str

    def to_dict(self) -> dict[str, Any]:
        """Every field, with ``n_calls`` (= ``n_solves``) as the margins stage reads it."""
        return super().to_dict() | {"n_calls": self.n_solves}


def _check(margin: float, v_scale: float, airspeed: Any, budget: int,
           target_cov: float) -> None:
    for name, v in (("margin", margin), ("v_scale", v_scale)):
        if isinstance(v, bool) or not (isinstance(v, int | float) and math.isfinite(v)
                                       and v > 0):
            raise InputError(f"{name} must be a finite number > 0, got {v!r}")
    mu, beta = getattr(airspeed, "mu", None), getattr(airspeed, "beta", None)
    if not (isinstance(mu, int | float) and isinstance(beta, int | float)
            and math.isfinite(mu) and math.isfinite(beta) and beta > 0):
        raise InputError(f"airspeed must be a Gumbel with finite mu and beta > 0, got "
                         f"{airspeed!r}")
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise InputError(f"budget must be an integer >= 1, got {budget!r}")
    if not (isinstance(target_cov, int | float) and 0 < target_cov < 1):
        raise InputError(f"target_cov must be in (0, 1), got {target_cov!r}")


def _on_airspeed_axis(chain: AirspeedChain, d: ChainDesignPoint, v_nominal: float,
                      t0: float) -> ChainDesignPoint:
    """The feature design point ``d`` (of ``V_c = T_0``) moved to the nearest point of
    ``s(xi) = beta_0 + (T(xi) - T_0) / k`` in ``(u, xi)`` (module doc, step 2)."""
    b0 = float(d.beta or 0.0)
    a = np.asarray(d.u, dtype=float) / b0
    k = (t0 - v_nominal) / b0  # the class's mean slope along a [speed per SD], < 0

    def s(xi: float) -> float:
        return b0 + (chain.threshold(xi) - t0) / k

    r = optimize.minimize_scalar(lambda x: s(x) ** 2 + x * x, bounds=(-8.0, 8.0),
                                 method="bounded", options={"xatol": 1e-6})
    xi = float(r.x)
    u = np.concatenate([s(xi) * a, [xi]])
    beta = float(np.linalg.norm(u))
    return ChainDesignPoint(d.mechanism_class, u, beta, chain.v_dive,
                            float(special.ndtr(-beta)), d.converged, d.turn,
                            d.n_iterations, 0, "the feature design point at T_0 moved "
                            "along the airspeed's axis with the class's mean slope")


def e9_line_sampling(evaluator: Any, *, margin: float, v_scale: float, airspeed: Any,
                     budget: int = 500, target_cov: float = 0.1, seed: int = 0,
                     residual: bool = True, min_lines: int = 20, batch: int = 5,
                     n_restarts: int = 3, restart_space: str = "gradient",
                     new_region_tol: float = 1.0, tol: float = 0.5,
                     gradient: Callable[[NDArray[np.float64]], Any] | None = None,
                     s_max: float = 8.0, start_directions: Mapping[str, Any] | None = None,
                     progress: Callable[[str], None] | None = None) -> E9LineSampling:
    """[E9] at ``Y = 1`` on the direct chain, ``P[V_a > m V_f / V_s]``, by design points
    and line sampling in the features and the airspeed's input (module doc).

    Parameters
    ----------
    evaluator : TailEvaluator
        Direct chain of a matched-point deck (its ``v_dive`` is ``V_D``).
    margin : float
        ``m``, the design margin factor.
    v_scale : float
        ``V_s`` [the chain's speed unit]: the flutter speed at ``U = 1``.
    airspeed : Gumbel
        The life-maximum airspeed (``mu``, ``beta``; units of ``V_D``).
    budget : int
        Direct solves at most, design points included.
    target_cov : float
        Stop at this c.o.v. (in (0, 1)).
    seed : int
        Seed of the restarts, the lines and their residuals.
    residual : bool
        Draw the field residual (once per line).
    min_lines, batch : int
        Lines per region before any stop, and per batch. The lines' POFs are skewed
        (a few lines where the limit state curves toward the origin carry much of
        it): with 10 lines the c.o.v. of a curved chain came out too small 1 time in 4
        (tests/surrogates/test_chain_e9.py), hence 20.
    n_restarts, restart_space, new_region_tol
        The region search (:func:`~flutterrisk.surrogates.chain_importance.region_search`).
    tol : float
        Flutter-speed tolerance of the crossings [the chain's speed unit].
    gradient : callable, optional
        ``u -> ClassSpeedGradients`` in the features (default: the chain's analytic
        gradients).
    s_max : float
        Largest reliability index searched per class (in the features).
    start_directions : mapping, optional
        ``class -> direction`` in the features where each class's design-point search
        starts (e.g. its design direction at another margin: the analytic gradients
        cost ~20 s each on tail-gen 2, and a warm start saves most of them).
    progress : callable, optional
        ``str -> None``.

    Returns
    -------
    E9LineSampling
        ``pof``, ``cov``, ``n_solves`` (= ``n_calls``), ``resolved`` (within
        ``target_cov`` and not flagged) and ``why`` when not.

    Raises
    ------
    InputError
        Bad arguments, no class reaching ``T_0`` within ``s_max`` (or the nominal
        already below it), or a budget too small for the lines.
    """
    _check(margin, v_scale, airspeed, budget, target_cov)
    say = progress or (lambda s: None)
    chain = AirspeedChain(evaluator, margin=margin, v_scale=v_scale, airspeed=airspeed)
    t0 = chain.threshold(XI_START)
    if gradient is None:
        from flutterrisk.virtual_tests.gradients import class_speed_gradients

        def gradient(u: NDArray[np.float64]) -> Any:
            return class_speed_gradients(evaluator, u)

    rs = region_search(evaluator, target=t0, gradient=gradient, n_restarts=n_restarts,
                       space=restart_space, new_region_tol=new_region_tol, seed=seed,
                       s_max=s_max, start_directions=start_directions, progress=say)
    found = rs.found
    if not found:
        raise InputError(f"no mechanism class reaches T_0 = {t0:.6g} (V_s V_a(xi = "
                         f"{XI_START:g}) / m) within {s_max:g} standard deviations of the "
                         "nominal, or the nominal is already below it: there is no design "
                         "point to sample lines along")
    nominal = evaluator.evaluate_features(np.zeros(len(evaluator.feature_names)))
    n_design = rs.n_solves + 1
    # each class: its design point in (u, xi) from the one at T_0 and its mean slope;
    # then the feature design point at that airspeed's threshold T* (a few ray solves
    # from the same direction), the lines' origin and target; the airspeed integrated
    # along each line (module doc)
    starts, targets, slopes, moved, v_nom = [], [], [], [], []
    for d in found:
        v = float(getattr(nominal, "class_flutter_speed", {}).get(d.mechanism_class,
                                                                 math.nan))
        v = v if math.isfinite(v) else t0 * (1.0 + 0.01 * float(d.beta or 1.0))
        dm = _on_airspeed_axis(chain, d, v, t0)
        t_star = chain.threshold(float(np.asarray(dm.u)[-1]))
        d2 = chain_design_point(evaluator, d.mechanism_class, np.asarray(d.u, dtype=float),
                                target=t_star, gradient=gradient, v_nominal=v,
                                s_start=float(d.beta or 2.0), s_max=s_max)
        n_design += d2.n_solves
        if d2.u is not None and d2.beta and d2.beta >= 0.5:
            d, t_ref = d2, t_star
            dm = _on_airspeed_axis(chain, d, v, t_star)
        else:  # T* out of reach or too near the nominal: the lines start at T_0
            t_star, t_ref = t0, t0
        b0 = float(d.beta or 0.0)
        starts.append(d)
        targets.append(t_star)
        slopes.append((t_ref - v) / b0)
        moved.append(dm)
        v_nom.append(v)
        say(f"{d.mechanism_class}: (u, xi) beta {dm.beta:.4g}, airspeed input "
            f"{float(np.asarray(dm.u)[-1]):.3f}, FORM {dm.form_pof:.3g}; lines cross "
            f"{t_star:.6g} at beta {b0:.4g}")
    xi, log_w = _xi_nodes()
    t_of_xi = np.array([chain.threshold(float(x)) for x in xi])

    def line_pof(k: int, t: NDArray[np.float64], a: NDArray[np.float64],
                 b: NDArray[np.float64]) -> NDArray[np.float64]:
        return _airspeed_integral(t, a, b, t_of_xi - targets[k], log_w, slopes[k])

    ls = sample_lines(evaluator, starts, target=targets, v_nominal=v_nom, budget=budget,
                      spent=n_design, target_cov=target_cov, seed=seed,
                      residual=residual, min_lines=min_lines, batch=batch, tol=tol,
                      line_pof=line_pof, intersections=pair_intersections(moved),
                      min_points=3, progress=say)
    flags = rs.flags() + ls.flags
    converged = bool(ls.cov <= target_cov)
    why = [w for w, bad in (("not converged within the budget", not converged),
                            ("not trusted: " + "; ".join(flags), bool(flags))) if bad]
    mu, beta = chain.mu, chain.beta
    return E9LineSampling(
        quantity="[E9] at Y = 1 on the direct chain: P[V_a > m V_f / V_s], V_f the "
                 "chain's flutter speed of standard-normal field features (field "
                 f"residual {'drawn' if residual else '0'}), V_s = {v_scale:.6g}, V_a the "
                 f"Gumbel({mu:g}, {beta:g}) life-maximum airspeed",
        margin=float(margin), v_dive=chain.v_dive, pof=ls.pof, se=ls.se, cov=ls.cov,
        regions=ls.regions, intersections=ls.intersections, design_points=rs.design_points,
        restarts_new_regions=rs.new_regions, form_pof=float(sum(d.form_pof for d in moved)),
        n_solves=ls.n_solves, n_design_solves=n_design, converged=converged,
        trusted=not flags, flags=flags, resolved=not why,
        limitations=LINE_LIMITATIONS + "; along each line the flutter speed is taken as "
                    "the parabola through its solves over the airspeed's spread (a line "
                    "with two usable solves takes the region's median curvature)",
        history=ls.history, v_scale=float(v_scale), airspeed=[mu, beta], threshold=t0,
        airspeed_points=moved, target_cov=float(target_cov), budget=int(budget),
        seed=int(seed), method="line sampling on the direct chain along FORM design points, "
        "the airspeed integrated along each line", why="; ".join(why))


def _xi_nodes(n: int = 600, lo: float = -8.0, hi: float = 12.0
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gauss-Legendre nodes of the airspeed's input on ``[lo, hi]`` and
    ``log(w_i phi(xi_i))``."""
    x, w = np.polynomial.legendre.leggauss(n)
    xi = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    return xi, np.log(0.5 * (hi - lo) * w) - 0.5 * xi * xi - 0.5 * math.log(2 * math.pi)


def _airspeed_integral(t: NDArray[np.float64], a: NDArray[np.float64],
                       b: NDArray[np.float64], d_t: NDArray[np.float64],
                       log_w: NDArray[np.float64], mean_slope: float) -> NDArray[np.float64]:
    """Each line's ``int phi(xi) Phi(-t_c(xi)) dxi``: the line crosses the threshold
    ``T*`` at ``t`` and ``T* + d_t`` (one per node) at ``t_c = t + delta``, ``delta`` the
    root nearest 0 of ``a delta + b delta^2 = d_t`` (its local fit; a line without a
    slope takes ``mean_slope``, one without a curvature the median of the others', and
    where the parabola does not reach ``T* + d_t`` the line is linear)."""
    a = np.where(np.isfinite(a) & (a < 0), a, mean_slope)
    fin = np.isfinite(b)
    b = np.where(fin, b, float(np.median(b[fin])) if np.any(fin) else 0.0)
    a, b, dt = a[:, None], b[:, None], d_t[None, :]
    disc = a * a + 4.0 * b * dt
    with np.errstate(invalid="ignore", divide="ignore"):
        quad = 2.0 * dt / (a - np.sqrt(np.maximum(disc, 0.0)))
    delta = np.where(disc >= 0, quad, dt / a)
    log_p = special.log_ndtr(-(t[:, None] + delta)) + log_w[None, :]
    return np.asarray(np.exp(special.logsumexp(log_p, axis=1)), dtype=float)
