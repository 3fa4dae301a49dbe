"""The life POF over the systemic ratio ``Y`` (issue 22 sec. 2: one definition of Y).

An aircraft of a fleet with systemic ratio ``Y`` starts its life with flutter speed
``V0 = m Y U`` (``m`` the certification margin of the design case, ``Y`` in units of
``m V_D`` as the fleet stage has it, ``U`` the structural scatter normalised to mean 1).
``Y`` scales every life of that fleet, so the fleet's life POF is
``E_Y[P_life(Y)]`` over the prior of ``Y`` (untested fleet) or its posterior (tested).

Mean. ``Y`` is folded into the life's flutter-speed distribution: ``X = Y U`` tabulated
as a :class:`~flutterrisk.reliability.gridlaw.GridLaw` (``F_X(x) = int p(y) F_U(x / y)
dy``, a 1-D quadrature per node), which the life simulator samples per life. The lives
that carry the POF are those of low ``X``: the simulator's importance proposal
(``ImportanceSampling(flutter_speed=...)``) is a defensive mixture of ``X``'s law and
its tilts towards the speeds that fail, ``f_X(x) P_F(s m x)`` for ``s`` in
:data:`TILT_SHIFTS` (``s < 1``: lives whose damage lowered the speed by ``1 - s``); the
weights ``f_X / g`` are bounded by the mixture's share of ``f_X``, and exact (both laws on
one grid). MCSE from the simulator's weighted standard error; Pareto k-hat of the
per-life weighted contributions (``keep_lives``).

Median and interval. ``P_life(Y)`` decreases with ``Y`` (every speed scales with it), so
the posterior median and equal-tailed interval of the fleet's life POF are ``P_life`` at
``Y``'s quantiles (median at the median, the upper end at the lower quantile), each a life
run with ``Y`` fixed (same proposal scheme, ``X = y U``).

Without damage the life POF of an aircraft is a closed form of ``V0``
(:func:`no_damage_log_pof`: the rule-of-mixtures model's damping growth over the life's
time segments, [E13]); its expectation over ``X``'s law is the independent value of the
no-damage Monte Carlo (:func:`no_damage_quadrature`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.checks import positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.life.model import RuleOfMixturesModel
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives
from flutterrisk.reliability.airspeed import Gumbel
from flutterrisk.reliability.gridlaw import GridLaw

#: speed factors of the proposal's tilts: the undamaged life, and lives whose damage
#: lowered the flutter speed by 5 % and 10 % (METHOD.md's worked example: 1.15 -> 1.075)
TILT_SHIFTS = (1.0, 0.95, 0.9)
#: cells of the tabulated law of ``X = Y U``
N_CELLS_X = 8000


@dataclass(frozen=True)
class YLaw:
    """The systemic ratio ``Y`` on an equally spaced grid.

    Attributes
    ----------
    y : ndarray
        Nodes (units of ``m V_D``).
    density : ndarray
        Density at the nodes (normalised on the grid).
    label : str
        What it is (``"prior N(...)"``, ``"grid posterior ..."``).
    """

    y: NDArray[np.float64]
    density: NDArray[np.float64]
    label: str

    def __post_init__(self) -> None:
        y = np.asarray(self.y, dtype=float)
        d = np.asarray(self.density, dtype=float)
        if y.ndim != 1 or y.size < 3 or d.shape != y.shape or np.any(np.diff(y) <= 0):
            raise InputError("YLaw: y must be >= 3 increasing nodes with one density each")
        if np.any(~np.isfinite(d) | (d < 0)) or d.sum() <= 0 or np.any(y <= 0):
            raise InputError("YLaw: density must be finite, >= 0, not all 0, on y > 0")
        dy = float(y[1] - y[0])
        keep = d > 1e-18 * d.max()  # the support (the rest adds < 1e-14 relative)
        lo, hi = int(np.argmax(keep)), int(y.size - np.argmax(keep[::-1]))
        y, d = y[lo:hi], d[lo:hi]
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "density", d / (d.sum() * dy))

    @classmethod
    def normal(cls, mean: float, sd: float, n: int = 2001) -> YLaw:
        """Prior ``N(mean, sd)`` on ``mean +- 8 sd`` (cut at 1e-3)."""
        sd = positive("sd", sd)
        y = np.linspace(max(mean - 8 * sd, 1e-3), mean + 8 * sd, positive_int("n", n))
        return cls(y, np.exp(-0.5 * ((y - mean) / sd) ** 2), f"prior N({mean:.4g}, {sd:.4g})")

    @property
    def dy(self) -> float:
        """Grid spacing."""
        return float(self.y[1] - self.y[0])

    def quantile(self, q: ArrayLike) -> NDArray[np.float64]:
        """Quantiles (midpoint-rule CDF, as :meth:`flutterrisk.bayes.grid.GridPosterior.
        quantile`)."""
        cdf = (np.cumsum(self.density) - 0.5 * self.density) * self.dy
        qq = np.asarray(q, dtype=np.float64)
        return np.asarray(np.interp(qq, cdf / cdf[-1], self.y), dtype=np.float64)

    def mean(self) -> float:
        """Mean of ``Y``."""
        return float(np.sum(self.density * self.y) * self.dy)


def product_law(y_law: YLaw, u: GridLaw, n_cells: int = N_CELLS_X) -> GridLaw:
    """The law of ``X = Y U`` (independent), tabulated on ``n_cells`` cells.

    ``ln F_X(x) = ln sum_i p(y_i) dy F_U(x / y_i)`` (midpoint rule over ``Y``'s grid) at the
    cell edges, which span ``[min Y min U, max Y max U]``.

    Parameters
    ----------
    y_law : YLaw
        The law of ``Y`` (units of ``m V_D``).
    u : GridLaw
        The law of ``U`` (mean 1).
    n_cells : int, optional
        Cells of the table.

    Returns
    -------
    GridLaw
        The law of ``X``.
    """
    n_cells = positive_int("n_cells", n_cells)
    u_lo, u_hi = u.support
    x = np.linspace(y_law.y[0] * u_lo, y_law.y[-1] * u_hi, n_cells + 1)
    lw = np.log(y_law.density * y_law.dy)
    lw -= special.logsumexp(lw)
    # ln F_U at U's edges, interpolated linearly in ln F between them (np.interp: ~10x
    # faster than the law's own piecewise-linear F; the two differ inside a cell only, by
    # far less than the midpoint rule over Y)
    lcu = np.maximum(np.asarray(u.logcdf(u.edges), dtype=float), -1e4)
    lcu[0] = -1e4
    out = np.empty(x.size)
    step = max(1, 4_000_000 // y_law.y.size)
    for s in range(0, x.size, step):
        lf = np.interp(x[s:s + step, None] / y_law.y[None, :], u.edges, lcu, left=-1e4,
                       right=0.0)
        out[s:s + step] = special.logsumexp(lf + lw[None, :], axis=1)
    return GridLaw.from_logcdf(x, out)


def scaled_law(u: GridLaw, y: float) -> GridLaw:
    """``X = y U`` for a fixed ``y`` (the same cells, scaled).

    Parameters
    ----------
    u : GridLaw
        The law of ``U``.
    y : float
        The systemic ratio (> 0).

    Returns
    -------
    GridLaw
        The law of ``y U``.
    """
    return GridLaw(u.edges * positive("y", y), u.log_prob)


def proposal(law: GridLaw, margin: float, airspeed: Gumbel,
             shifts: tuple[float, ...] = TILT_SHIFTS) -> GridLaw:
    """Defensive importance proposal: equal mixture of ``law`` and its tilts.

    The tilts are ``f(x) P_F(s m x)``, ``P_F`` the airspeed's exceedance of the speed.

    Parameters
    ----------
    law : GridLaw
        The law of ``X``.
    margin : float
        The certification margin ``m``.
    airspeed : Gumbel
        The airspeed distribution (units of ``V_D``).
    shifts : tuple of float, optional
        The tilts' speed factors ``s`` (> 0).

    Returns
    -------
    GridLaw
        The mixture, on the cells of ``law``.
    """
    x = law.midpoints
    tilts = [law.tilted(np.asarray(airspeed.logsf(positive("shift", s) * margin * x)))
             for s in shifts]
    return GridLaw.mixture([law, *tilts])


def no_damage_log_pof(v0: ArrayLike, airspeed: Gumbel,
                      model: RuleOfMixturesModel | None = None) -> NDArray[np.float64]:
    """``ln`` life POF of an undamaged life of initial flutter speed ``v0`` (units of V_D).

    The rule-of-mixtures model without damage and repair: over ``segments`` equal time
    segments of midpoints ``t_s``, ``V_s = v0 sqrt(max(1 - ageing t_s, 0.01)) (1 + d (g -
    1) t_s)`` (damping growth ``g``, sensitivity ``d``), and [E13] ``ln S = sum_s (1/S)
    ln F_Va(V_s)``; POF ``= 1 - exp(ln S)``. Written from the model's definition
    (life/model.py), not from the kernel.

    Parameters
    ----------
    v0 : array_like
        Initial flutter speeds (units of ``V_D``).
    airspeed : Gumbel
        The airspeed distribution (units of ``V_D``).
    model : RuleOfMixturesModel, optional
        Its time factors (default :class:`RuleOfMixturesModel`).

    Returns
    -------
    ndarray
        ``ln POF`` of the shape of ``v0`` (``-inf`` for POF 0).
    """
    m = RuleOfMixturesModel() if model is None else model
    v = np.asarray(v0, dtype=float)
    n = int(m.segments)
    t = (np.arange(n) + 0.5) / n
    fac = (np.sqrt(np.maximum(1.0 - m.ageing_loss * t, 0.01))
           * (1.0 + m.damping_sensitivity * (m.damping_growth - 1.0) * t))
    ls = np.sum(np.asarray(airspeed.logcdf(v[..., None] * fac), dtype=float), axis=-1) / n
    with np.errstate(divide="ignore"):
        return np.asarray(np.log(-np.expm1(ls)), dtype=float)


def no_damage_quadrature(law: GridLaw, margin: float, airspeed: Gumbel,
                         model: RuleOfMixturesModel | None = None) -> float:
    """``E[P_life(m X)]`` without damage over ``law`` (midpoint rule on its cells).

    Parameters
    ----------
    law : GridLaw
        The law of ``X``.
    margin : float
        The certification margin ``m``.
    airspeed : Gumbel
        The airspeed distribution (units of ``V_D``).
    model : RuleOfMixturesModel, optional
        Its time factors (default :class:`RuleOfMixturesModel`).

    Returns
    -------
    float
        The expected life POF.
    """
    return math.exp(law.expectation(no_damage_log_pof(margin * law.midpoints, airspeed,
                                                      model)))


@dataclass(frozen=True)
class LifePof:
    """A life POF over ``Y``.

    Attributes
    ----------
    mean, mcse : float
        ``E_Y[P_life(Y)]`` (folded-``Y`` Monte Carlo) and its standard error.
    pareto_k : float or None
        k-hat of the per-life weighted contributions.
    resolved : bool
        k-hat below the sample-size threshold and relative MCSE at most 10 %.
    median, ci_low, ci_high : float or None
        ``P_life`` at ``Y``'s median and at its upper and lower ``(1 -+ ci) / 2``
        quantiles (None when not computed).
    ci : float
        Credible level.
    y_quantiles : list of float
        ``Y`` at ``(1 - ci) / 2``, 0.5, ``(1 + ci) / 2``.
    quantile_mcse : list of float
        Standard errors of ``ci_high``, ``median``, ``ci_low`` (in ``y_quantiles`` order).
    method : str
    quadrature : float or None
        Independent value (no damage: :func:`no_damage_quadrature`), else None.
    z_mcse : float or None
        ``(mean - quadrature) / mcse``.
    stats : dict
        The mean run's damages, repairs and time below the threshold per life.
    quantiles_resolved : bool or None
        Every quantile's relative error at most 10 % (None: not computed).
    """

    mean: float
    mcse: float
    pareto_k: float | None
    resolved: bool
    median: float | None
    ci_low: float | None
    ci_high: float | None
    ci: float
    y_quantiles: list[float]
    quantile_mcse: list[float]
    method: str
    quadrature: float | None = None
    z_mcse: float | None = None
    stats: dict[str, float] | None = None
    quantiles_resolved: bool | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


def simulate_folded(cfg: LifeConfig, law: GridLaw, n: int, seed: Any,
                    importance: ImportanceSampling | None = None, keep: bool = False,
                    residual: Any = None) -> tuple[float, float, Any]:
    """Lives whose flutter speed ``X`` has ``law``, drawn from :func:`proposal` of it.

    Parameters
    ----------
    cfg : LifeConfig
        The lives (its ``flutter_speed`` is replaced by ``law``).
    law : GridLaw
        The law of ``X``.
    n : int
        Lives.
    seed : int or SeedSequence
        The seed.
    importance : ImportanceSampling, optional
        Its damage factors are kept, its ``flutter_speed`` replaced by the proposal.
    keep : bool, optional
        Keep the per-life variables (``keep_lives``).
    residual : ResidualFlutterModel, optional
        The residual-flutter model (default the rule of mixtures).

    Returns
    -------
    pof, pof_se : float
        The life POF (conditional estimator) and its standard error.
    dataset : xarray.Dataset
        :func:`~flutterrisk.life.simulate.simulate_lives`'s result.
    """
    imp = replace(importance or ImportanceSampling(), flutter_speed=proposal(
        law, cfg.margin, cfg.airspeed))
    ds = simulate_lives(replace(cfg, flutter_speed=law), n, rng=seed, estimator="conditional",
                        importance=imp, keep_lives=keep, model=residual)
    return float(ds.pof[0]), float(ds.pof_se[0]), ds


def life_pof_over_y(cfg: LifeConfig, y_law: YLaw, u: GridLaw, n_lives: int, rng: Any,
                    importance: ImportanceSampling | None = None, ci: float = 0.90,
                    quantiles: bool = True, undamaged: bool = False,
                    n_quantile: int | None = None, residual: Any = None) -> LifePof:
    """The life POF of a fleet whose ``Y`` has law ``y_law`` (module docstring).

    Parameters
    ----------
    cfg : LifeConfig
        The lives; ``cfg.margin`` is ``m`` of ``V0 = m Y U`` and ``cfg.flutter_speed`` is
        replaced.
    y_law : YLaw
        Prior or posterior of ``Y``.
    u : GridLaw
        ``U`` (mean 1).
    n_lives : int
        Lives of the mean's run.
    rng : int or SeedSequence
        Seed; the mean and the quantile runs use spawned streams.
    importance : ImportanceSampling, optional
        Damage importance factors (its ``flutter_speed`` is replaced by the proposal).
    ci : float
        Credible level of the interval.
    quantiles : bool
        Also compute the median and interval (three more runs).
    undamaged : bool
        ``cfg`` has no damage: add the independent quadrature and the distance in MCSE
        (and the median and interval in closed form).
    n_quantile : int, optional
        Lives of each quantile run (default ``n_lives``).
    residual : ResidualFlutterModel, optional
        The lives' residual-flutter (damage) model (default the rule of mixtures).

    Returns
    -------
    LifePof
        The mean with its MCSE and resolution, and (with ``quantiles``) the median and
        interval.
    """
    from flutterrisk.reliability.tails import REL_MCSE_MAX, mean_resolution

    if not 0 < ci < 1:
        raise InputError(f"ci must be in (0, 1), got {ci!r}")
    ss = rng if isinstance(rng, np.random.SeedSequence) else np.random.SeedSequence(rng)
    s_mean, *s_q = ss.spawn(4)
    law = product_law(y_law, u)
    mean, se, ds = simulate_folded(cfg, law, n_lives, s_mean, importance, True, residual)
    with np.errstate(divide="ignore"):
        lv = np.log(np.asarray(ds["weight"].values) * np.asarray(ds["conditional_pof"].values))
    res = mean_resolution(lv, mcse=se)
    # the defensive proposal bounds the weights, and lives certain to fail (conditional POF
    # ~1) all carry about the same largest contribution: when the fitted tail (ArviZ's
    # largest min(S/5, 3 sqrt(S)) values) agrees to 0.1 %, there is no tail to fit (k-hat
    # NaN or -inf) and the contributions are bounded: the mean is resolved by its MCSE
    m_tail = math.ceil(min(0.2 * lv.size, 3 * math.sqrt(lv.size)))
    top = np.partition(lv, lv.size - m_tail)[lv.size - m_tail:] if lv.size > m_tail else lv
    if res.pareto_k is None and np.isfinite(top).all() and np.ptp(top) <= 1e-3:
        res = replace(res, resolved=bool(res.rel_mcse is not None
                                         and res.rel_mcse <= REL_MCSE_MAX))
    qs = [(1 - ci) / 2, 0.5, (1 + ci) / 2]
    yq = [float(v) for v in y_law.quantile(qs)]
    med = lo = hi = None
    q_se: list[float] = []
    if undamaged:  # P_life(y) in closed form over U: the quantiles exactly
        hi, med, lo = (no_damage_quadrature(scaled_law(u, y), cfg.margin, cfg.airspeed)
                       for y in yq)
        q_se = [0.0, 0.0, 0.0]
    elif quantiles:
        vals = []
        for y, s in zip(yq, s_q, strict=True):
            p, e, _ = simulate_folded(cfg, scaled_law(u, y), n_quantile or n_lives, s,
                                      importance, False, residual)
            vals.append(p)
            q_se.append(e)
        hi, med, lo = vals  # P_life decreases with Y
    quad = z = None
    if undamaged:
        quad = no_damage_quadrature(law, cfg.margin, cfg.airspeed)
        z = (mean - quad) / se if se > 0 else None
    method = (f"life Monte Carlo, {n_lives} lives, X = Y U with Y ~ {y_law.label} folded into "
              "the flutter speed, defensive importance proposal towards low speeds; median "
              "and interval: P_life at Y's quantiles"
              + (" (closed form without damage, quadrature over U)" if undamaged else ""))
    stats = {"damages_per_life": float(ds.damages.sum()),
             "repairs_per_life": float(ds.repairs.sum()),
             "time_below_margin": float(ds.time_below), "p_below_margin": float(ds.p_below)}
    q_ok = None
    if med is not None:
        q_ok = all(e <= REL_MCSE_MAX * v for e, v in zip(q_se, (hi, med, lo), strict=True)
                   if v is not None)
    return LifePof(mean, se, res.pareto_k, bool(res.resolved), med, lo, hi, ci, yq, q_se,
                   method, quad, z, stats, q_ok)


__all__ = ["N_CELLS_X", "TILT_SHIFTS", "LifePof", "YLaw", "life_pof_over_y",
           "no_damage_log_pof", "no_damage_quadrature", "product_law", "proposal",
           "scaled_law", "simulate_folded"]
