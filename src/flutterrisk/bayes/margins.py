"""The margins stage as a library call: the POF versus the design margin (issue 22 sec. 4).

:func:`pof_versus_margin` is the job's ``margins`` stage: for each design margin factor,
the untested fleet's POF by quadrature ([E10]) and [E9] at ``Y = 1`` over the job's X
population, the service life without damage (quadrature) and with damage, inspections
and repair (Monte Carlo), and the METHOD.md sec. 5 fleet Monte Carlo before and after
flight tests (replicate band); with a damage model, the extra margin that makes up for
damage (:func:`~flutterrisk.life.damage_effect.extra_margin_for_damage`). It lives in the
Bayesian layer because it integrates the fleet's ``Y`` over the X population
(:mod:`flutterrisk.bayes.grid`), which the life layer does not import. The result's
``to_dict()`` is the job's ``summary.json`` entry (docs/DESIGN.md "The job as library
calls").

Resolved or marked (issue 25 sec. 4): every POF of a row gets a ``resolution`` entry and
a ``reported`` value. A POF is *covered* when at most ``max_share`` of it comes from
``U`` below ``u_cut``, the ``k``-th lowest of the runs that validate the X population
(:class:`ValidationCoverage`: for the surrogate's population the job's runs it was not
trained on; for the runs' KDE and METHOD.md's Normal the runs themselves), the share
computed on the same quadrature (:func:`u_tail_share`); *resolved by active learning*
when a direct-chain estimate (``active``, e.g. :func:`flutterrisk.surrogates.
active_chain.e9_active_learning` for [E9] at ``Y = 1``) converged, is trusted and meets
its c.o.v.; otherwise *not resolved*, and its ``reported`` value is None (the figure
does not draw it, the headline and the report print "not resolved"). The stored
quadrature or Monte Carlo number stays in the row beside the mark. :func:`margin_for_pof`
is the design margin at which a chosen POF equals a target, with its interval.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flutterrisk.bayes.fleet_pof import JobXPopulation, mc_band
from flutterrisk.errors import InputError
from flutterrisk.life.damage_effect import bisect_decreasing
from flutterrisk.life.service_life import LifeDamageModel, life_run
from flutterrisk.life.simulate import LifeConfig
from flutterrisk.reliability.flight_tests import DesignCase

__all__ = ["MARGIN_FOR_POF_METHOD", "POF_COLUMNS", "TARGET_COLUMNS", "MarginForPof",
           "MarginsPof", "ValidationCoverage", "margin_for_pof", "pof_versus_margin",
           "reported_value", "u_tail_share", "validation_coverage"]

#: the POF columns of a row, each with a ``resolution`` entry and a ``reported`` value
POF_COLUMNS = ("pof_fleet_prior_quadrature", "pof_e9_y1", "pof_life_undamaged",
               "pof_life_damaged", "pof_fleet_analysis_only", "pof_fleet_flight_tested")

#: ``margins.target_pof_of`` -> the column whose margin for the target POF is computed
TARGET_COLUMNS = {"life_damaged": "pof_life_damaged", "life_undamaged": "pof_life_undamaged",
                  "fleet_prior": "pof_fleet_prior_quadrature", "e9_y1": "pof_e9_y1"}


def _plain(items: Iterable[Any], label: str) -> Iterable[Any]:
    """No progress bar."""
    return items


@dataclass(frozen=True)
class ValidationCoverage:
    """Where the runs that validate the X population cover ``U`` (issue 25 sec. 4).

    Attributes
    ----------
    u_cut : float
        ``U`` (dimensionless, mean 1) of the ``k``-th lowest validation run: below it
        fewer than ``k`` runs check the population's CDF (``inf``: fewer than ``k``
        validation runs, nothing is covered).
    k : int
        Validation runs required at or below a covered ``U``.
    n_runs : int
        Validation runs.
    max_share : float
        Largest share of a POF from ``U < u_cut`` that still counts as covered.
    source : str
        Which runs validate the population.
    """

    u_cut: float
    k: int
    n_runs: int
    max_share: float
    source: str

    def to_dict(self) -> dict[str, Any]:
        """``margins.coverage`` of summary.json."""
        return {"u_cut": self.u_cut if math.isfinite(self.u_cut) else None, "k": self.k,
                "n_runs": self.n_runs, "max_share": self.max_share, "source": self.source,
                "criterion": f"a POF is covered when at most {self.max_share:g} of it comes "
                             f"from U below the {self.k}-th lowest of the {self.n_runs} "
                             "validation runs (the CDF of U is checked by at least k runs "
                             "where the POF comes from)"}


def validation_coverage(u_runs: Any, *, k: int, max_share: float, source: str
                        ) -> ValidationCoverage:
    """The :class:`ValidationCoverage` of validation runs at ``u_runs``.

    Parameters
    ----------
    u_runs : array_like
        ``U`` of each validation run (its flutter speed over the population's scale,
        dimensionless); non-finite entries (no flutter) are ignored.
    k : int
        Runs required at or below a covered ``U`` (>= 1).
    max_share : float
        Largest share of a POF from below the ``k``-th lowest run (in (0, 1)).
    source : str
        Which runs they are (reported).

    Returns
    -------
    ValidationCoverage
    """
    u = np.asarray(u_runs, dtype=float).ravel()
    u = np.sort(u[np.isfinite(u)])
    if int(k) != k or k < 1:
        raise InputError(f"coverage k must be an integer >= 1, got {k!r}")
    if not (0.0 < float(max_share) < 1.0):
        raise InputError(f"coverage max_share must be in (0, 1), got {max_share!r}")
    cut = float(u[int(k) - 1]) if u.size >= k else math.inf
    return ValidationCoverage(cut, int(k), int(u.size), float(max_share), source)


def u_tail_share(log_pof_of_x: Callable[[np.ndarray], np.ndarray], u_law: Any,
                 u_cut: float, y_law: Any = None) -> float:
    """Share of ``E_Y E_U[P(Y U)]`` that comes from ``U < u_cut``.

    Parameters
    ----------
    log_pof_of_x : callable
        ``ln P`` of an aircraft (or life) of flutter speed ``x = Y U`` (array in, array
        out; units of the design case, e.g. ``V_DFS``).
    u_law : GridLaw
        The law of ``U`` (its cells, midpoint rule as the quadratures of the row).
    u_cut : float
        ``U`` below which the share is taken (dimensionless).
    y_law : YLaw, optional
        The law of ``Y`` (its grid); None: ``Y = 1``.

    Returns
    -------
    float
        The share in [0, 1] (0 when the POF is 0 to double precision in log space too:
        ``nan``).
    """
    from scipy import special

    u, lp = u_law.midpoints, u_law.log_prob
    if y_law is None:
        ys, lw = np.array([1.0]), np.array([0.0])
    else:
        ys = np.asarray(y_law.y, dtype=float)
        lw = np.log(np.maximum(y_law.density * y_law.dy, 1e-300))
    below = u < u_cut
    tot, low = [], []
    step = max(1, 2_000_000 // u.size)
    for s in range(0, ys.size, step):
        a = lw[s:s + step, None] + lp[None, :] + log_pof_of_x(ys[s:s + step, None]
                                                              * u[None, :])
        tot.append(special.logsumexp(a))
        low.append(special.logsumexp(a[:, below]) if below.any() else -np.inf)
    lt, ll = special.logsumexp(tot), special.logsumexp(low)
    if not np.isfinite(lt):
        return math.nan
    return float(min(1.0, math.exp(ll - lt))) if np.isfinite(ll) else 0.0


def reported_value(row: dict[str, Any], key: str) -> float | None:
    """The value a report shows for ``row[key]``: the covered number, the active-learning
    estimate, or None (not resolved; a row without ``reported`` shows its number).

    Parameters
    ----------
    row : dict
        A row of ``margins.rows``.
    key : str
        One of :data:`POF_COLUMNS`.

    Returns
    -------
    float or None
        The POF to show (dimensionless), None when it is not resolved.
    """
    rep = row.get("reported")
    if rep is None:
        v = row.get(key)
        return None if v is None else float(v)
    v = rep.get(key)
    return None if v is None else float(v)


#: how :func:`margin_for_pof` places its root and interval
MARGIN_FOR_POF_METHOD = (
    "bisection on ln P(m) - ln target (common random numbers for a Monte Carlo P), linear "
    "in ln P between the final bracket ends; interval: 2 standard errors of P through the "
    "slope, plus the bisection tolerance")


@dataclass(frozen=True)
class MarginForPof:
    """What :func:`margin_for_pof` returns: the margin factor for a target POF.

    Margins are factors on the design speed (dimensionless), POFs dimensionless.

    Attributes
    ----------
    found : bool
        A bracket of the root was found (else ``reason`` says why, and the root's fields
        are None).
    target_pof : float
        The target POF.
    evaluations : int
        POF evaluations made.
    reason : str or None
        Why no bracket was found (None when found).
    below_at_start : bool
        Not found because the POF at the lowest start margin is already at or below the
        target (not in :meth:`to_dict`; it fixes the order of its keys).
    margin : float or None
        The root ``m*``.
    margin_ci : list of float or None
        ``m* -+ (2 s / |d ln P / dm| + tol)``.
    pof_at_margin, pof_at_margin_se : float or None
        The POF and its standard error at the evaluation nearest ``m*``.
    margin_of_that_pof : float or None
        That evaluation's margin.
    dlnpof_dmargin : float or None
        ``d ln P / dm`` of the final bracket.
    bracket : list of float or None
        The final bracket ``[lo, hi]``.
    method : str or None
        How the root and its interval were computed.
    """

    found: bool
    target_pof: float
    evaluations: int
    reason: str | None = None
    below_at_start: bool = False
    margin: float | None = None
    margin_ci: list[float] | None = None
    pof_at_margin: float | None = None
    pof_at_margin_se: float | None = None
    margin_of_that_pof: float | None = None
    dlnpof_dmargin: float | None = None
    bracket: list[float] | None = None
    method: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The former return value (its keys in their former order)."""
        if not self.found:
            if self.below_at_start:
                return {"found": False, "target_pof": self.target_pof, "reason": self.reason,
                        "evaluations": self.evaluations}
            return {"found": False, "target_pof": self.target_pof,
                    "evaluations": self.evaluations, "reason": self.reason}
        return {"found": True, "margin": self.margin, "margin_ci": self.margin_ci,
                "target_pof": self.target_pof, "pof_at_margin": self.pof_at_margin,
                "pof_at_margin_se": self.pof_at_margin_se,
                "margin_of_that_pof": self.margin_of_that_pof,
                "dlnpof_dmargin": self.dlnpof_dmargin, "bracket": self.bracket,
                "evaluations": self.evaluations, "method": self.method}


def margin_for_pof(pof: Callable[[float], tuple[float, float]], target: float,
                   start: Sequence[float], *, step: float = 0.1, max_margin: float = 4.0,
                   tol: float = 1e-3, max_iter: int = 30) -> MarginForPof:
    """Margin factor ``m*`` at which a decreasing POF equals ``target``, with an interval.

    ``pof(m)`` returns ``(P(m), se)``; with Monte Carlo it should use common random
    numbers (one seed for every ``m``) so that ``ln P`` is smooth in ``m``. The root is
    bracketed from the ``start`` margins (the first two consecutive ones whose POFs
    straddle ``target``, else stepping up by ``step`` from the largest, to
    ``max_margin``), bisected on ``ln P(m) - ln target`` to ``tol`` and placed by
    linear interpolation of ``ln P`` between the final bracket ends. Interval:
    ``m* +- (2 s / |d ln P / dm| + tol)``, ``s`` the relative standard error of ``P`` at
    the evaluation nearest ``m*`` (2 standard errors through the slope of the final
    bracket; 0 for an exact ``P``), plus the bisection tolerance.

    Parameters
    ----------
    pof : callable
        ``m -> (POF, standard error)`` (dimensionless).
    target : float
        Target POF (in (0, 1)).
    start : sequence of float
        Margins to bracket from (ascending).
    step, max_margin, tol : float
        Bracketing step, largest margin tried, bisection tolerance (margin factors).
    max_iter : int
        Bisection steps at most.

    Returns
    -------
    MarginForPof
        ``margin``, ``margin_ci``, ``target_pof``, ``pof_at_margin`` and its ``se``,
        ``dlnpof_dmargin``, ``bracket``, ``evaluations``, ``method``; ``found`` False
        (with ``reason``) when no bracket was found.
    """
    t = float(target)
    if not (0.0 < t < 1.0):
        raise InputError(f"target POF must be in (0, 1), got {target!r}")
    evals: dict[float, tuple[float, float]] = {}

    def f(m: float) -> float:
        if m not in evals:
            evals[m] = tuple(float(x) for x in pof(m))  # type: ignore[assignment]
        return math.log(max(evals[m][0], 1e-300)) - math.log(t)

    ms = sorted(float(x) for x in start)
    if not ms:
        raise InputError("margin_for_pof needs at least one start margin")
    lo = hi = None
    f_lo = f_hi = math.nan
    if f(ms[0]) <= 0.0:
        return MarginForPof(found=False, target_pof=t, evaluations=len(evals),
                            reason=f"the POF at the lowest margin {ms[0]:g} "
                                   f"({evals[ms[0]][0]:.3g}) is already at or below the "
                                   "target", below_at_start=True)
    for a, b in itertools.pairwise(ms):
        if f(a) > 0.0 >= f(b):
            lo, hi, f_lo, f_hi = a, b, f(a), f(b)
            break
    if lo is None:
        a = ms[-1]
        while a + step <= max_margin + 1e-12:
            b = a + step
            if f(b) <= 0.0:
                lo, hi, f_lo, f_hi = a, b, f(a), f(b)
                break
            a = b
    if lo is None or hi is None:
        return MarginForPof(found=False, target_pof=t, evaluations=len(evals),
                            reason=f"the POF stays above the target up to the margin "
                                   f"{max_margin:g}")
    lo, hi, m_star, slope = bisect_decreasing(f, lo, hi, f_lo, f_hi, tol=tol,
                                              max_iter=max_iter)
    near = min(evals, key=lambda m: abs(m - m_star))
    p_n, se_n = evals[near]
    s_rel = se_n / p_n if p_n > 0 else math.inf
    dm = (2.0 * s_rel / abs(slope) if slope < 0 and math.isfinite(slope) else math.inf) + tol
    return MarginForPof(found=True, target_pof=t, evaluations=len(evals), margin=m_star,
                        margin_ci=[m_star - dm, m_star + dm], pof_at_margin=p_n,
                        pof_at_margin_se=se_n, margin_of_that_pof=near,
                        dlnpof_dmargin=slope, bracket=[lo, hi],
                        method=MARGIN_FOR_POF_METHOD)


@dataclass(frozen=True)
class MarginsPof:
    """The margins stage's result: ``to_dict()`` is ``margins`` of summary.json; ``rows``
    (one per margin factor) is what :func:`~flutterrisk.bayes.figures.pof_versus_margin_figure`
    draws.

    Attributes
    ----------
    summary : dict
        ``margins`` of summary.json (rows, coverage, marks, the design margin for the
        target POF, the extra margin for damage).
    rows : list of dict
        One row per margin factor: each POF column, its ``resolution`` and ``reported``
        value.
    """

    summary: dict[str, Any]
    rows: list[dict[str, Any]] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """``margins`` of summary.json."""
        return self.summary


def pof_versus_margin(cases: Sequence[tuple[float, DesignCase]], xpop: JobXPopulation,
                      base: LifeConfig, damage: LifeDamageModel | None, *, lives: int,
                      rate_factor: float, size_factor: float, fleets: int, aircraft: int,
                      measurement_error: float, replicates: int, extra_margin: bool,
                      certification_margin: float, seed: int,
                      bar: Callable[[Iterable[Any], str], Iterable[Any]] = _plain,
                      coverage: ValidationCoverage | None = None,
                      active: Callable[[float], dict[str, Any] | None] | None = None,
                      target: dict[str, Any] | None = None,
                      case_of: Callable[[float], DesignCase] | None = None
                      ) -> MarginsPof:
    """POF versus the design margin factor.

    Parameters
    ----------
    cases : sequence of (float, DesignCase)
        Each margin factor (``V_f / V_D``) and its design case (prior of ``Y`` scaled to
        it, certification margin).
    xpop : JobXPopulation
        ``U`` of ``X = Y U`` (:func:`~flutterrisk.bayes.fleet_pof.x_population`).
    base : LifeConfig
        The lives (margin replaced by each case's; with a damage surrogate,
        ``damage.config``).
    damage : LifeDamageModel or None
        The residual model; None: the side file has no damage zone.
    lives : int
        Lives per margin.
    rate_factor, size_factor : float
        Importance sampling of the damages.
    fleets, aircraft, measurement_error, replicates
        The METHOD.md sec. 5 Monte Carlo and its replicate band.
    extra_margin : bool
        Compute the extra margin for damage (with a damage model).
    certification_margin : float
        The certification margin (units of V_D) of the extra margin.
    seed : int
        Stage seed (margin ``k``: lives ``seed + k``, band ``seed + 1000 + k``; extra
        margin ``seed + 500``).
    bar : callable
        Progress bar.
    coverage : ValidationCoverage, optional
        Where the validation runs cover ``U``: each POF of a row is then marked covered,
        resolved by active learning or not resolved (module doc); None: no marks.
    active : callable, optional
        ``m -> result or None``: a direct-chain estimate of [E9] at ``Y = 1`` for a
        margin whose [E9] is not covered (None: not attempted, e.g. beyond the budget).
        The result has ``pof``, ``cov``, ``resolved`` (converged, trusted and within its
        target c.o.v.) and its solves.
    target : dict, optional
        ``{"pof": P, "of": name}``: the margin factor at which the POF ``name``
        (a key of :data:`TARGET_COLUMNS`) equals ``P`` (:func:`margin_for_pof`; needs
        ``case_of``).
    case_of : callable, optional
        ``m -> DesignCase`` at any margin factor (for ``target``).

    Returns
    -------
    MarginsPof
    """
    from flutterrisk.bayes.grid import prior_pof_quadrature
    from flutterrisk.life.damage_effect import extra_margin_for_damage
    from flutterrisk.life.simulate import ImportanceSampling
    from flutterrisk.life.systemic import YLaw, no_damage_quadrature, product_law
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED

    u, xp = xpop.law, xpop.xpop
    imp = ImportanceSampling(rate_factor, size_factor)
    res = None if damage is None else damage.residual
    rows = []
    for k, (m, case) in enumerate(bar(list(cases), "margins")):
        law = product_law(YLaw.normal(case.y_mean, case.y_std), u)
        b_m = replace(base, margin=case.margin)
        d = life_run(b_m, law, lives, seed + k, imp, res)
        # single N x M populations scatter by orders of magnitude: the replicate band
        b = mc_band(case, fleets=fleets, aircraft=aircraft,
                    measurement_error=measurement_error, replicates=replicates,
                    seed=seed + 1000 + k)
        ba, bf = b.analysis_only["pof_flaps_retracted"], b.flight_tested[
            "pof_flaps_retracted"]
        rows.append({"margin": m, "y_prior": [case.y_mean, case.y_std],
                     "pof_fleet_prior_quadrature": prior_pof_quadrature(
                         case.y_mean, case.y_std, xp, FLAPS_RETRACTED, case.margin).value,
                     "pof_e9_y1": float(np.exp(xp.log_pof(np.array([1.0]), FLAPS_RETRACTED,
                                                          m))[0]),
                     "pof_life_undamaged": no_damage_quadrature(law, case.margin,
                                                                FLAPS_RETRACTED),
                     "pof_life_damaged": d.pof, "pof_life_damaged_se": d.pof_se,
                     "pof_fleet_analysis_only": ba["q50"],
                     "pof_fleet_analysis_only_band": [ba["q05"], ba["q95"]],
                     "pof_fleet_flight_tested": bf["q50"],
                     "pof_fleet_flight_tested_band": [bf["q05"], bf["q95"]]})
        if coverage is not None:
            _mark(rows[-1], m, case, u, coverage, active)
    # at Y = 1 over the U population: the structure's own scatter (Y scales the damaged
    # and the undamaged lives alike)
    extra = (None if damage is None or not extra_margin else extra_margin_for_damage(
        replace(base, flutter_speed=u), res, lives, seed + 500, imp,
        certification_margin=certification_margin).to_dict())
    tgt = None
    if target is not None:
        if case_of is None:
            raise InputError("pof_versus_margin: a target POF needs case_of")
        tgt = _target_margin(target, rows, u, base, damage, res, imp, lives,
                             seed + 700, case_of, coverage)
    summary = {"lives": lives, "seed": seed, "replicates": replicates,
               "y": "prior of Y scaled to each margin (fleet.y_scaling); the tested fleet's "
                    "posterior is that of the design margin only",
               "x_population": xpop.name, "rows": rows,
               "damage_model": None if damage is None else damage.source,
               "extra_margin_for_damage": extra}
    if coverage is not None:
        summary["coverage"] = coverage.to_dict()
        summary["not_resolved"] = [{"margin": r["margin"], "column": k} for r in rows
                                   for k in POF_COLUMNS if r["reported"][k] is None]
    if tgt is not None:
        summary["design_margin_for_target"] = tgt
    return MarginsPof(summary, rows)


def _normal_u(cov: float) -> Any:
    from flutterrisk.reliability.distributions import Normal
    from flutterrisk.reliability.gridlaw import GridLaw

    return GridLaw.tabulate(Normal(1.0, cov), 1.0 + 40 * cov)


def _mark(row: dict[str, Any], m: float, case: DesignCase, u: Any,
          cov: ValidationCoverage, active: Callable[[float], dict[str, Any] | None] | None
          ) -> None:
    """``row["resolution"]`` and ``row["reported"]`` (module doc)."""
    from flutterrisk.bayes.pof_expr import log_pof_aircraft_np
    from flutterrisk.life.systemic import YLaw, no_damage_log_pof
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED as FR

    cut, smax = cov.u_cut, cov.max_share
    yl = YLaw.normal(case.y_mean, case.y_std, n=201)  # a share: 201 nodes over +-8 SD
    mc = case.margin

    def fleet(x: np.ndarray) -> np.ndarray:
        return log_pof_aircraft_np(x, FR, mc)

    def life(x: np.ndarray) -> np.ndarray:
        return no_damage_log_pof(mc * x, FR)

    def e9(x: np.ndarray) -> np.ndarray:
        return log_pof_aircraft_np(x, FR, m)

    res: dict[str, dict[str, Any]] = {}
    basis = f"the job's X population, U below {cut:.4f} (the {cov.k}-th lowest validation run)"
    sh = {"pof_fleet_prior_quadrature": u_tail_share(fleet, u, cut, yl),
          "pof_e9_y1": u_tail_share(e9, u, cut),
          "pof_life_undamaged": u_tail_share(life, u, cut, yl)}
    for k, v in sh.items():
        res[k] = {"u_share_below": v, "basis": basis}
    # with damage (Monte Carlo): damage only lowers the flutter speed, so the lives that
    # fail without damage fail with it, and the share from U < u_cut is at most that of
    # the undamaged lives plus the whole excess of the damaged POF (2 SE up)
    p_d, se_d, p_u = row["pof_life_damaged"], row["pof_life_damaged_se"], \
        row["pof_life_undamaged"]
    s_u = sh["pof_life_undamaged"]
    if p_d > 0 and math.isfinite(s_u):
        s_d = min(1.0, (p_u * s_u + max(p_d + 2.0 * se_d - p_u, 0.0)) / p_d)
    else:
        s_d = math.nan
    res["pof_life_damaged"] = {
        "u_share_below": s_d, "rel_se": se_d / p_d if p_d > 0 else None,
        "basis": basis + "; bound: the undamaged lives' share plus the damaged excess "
                         "(2 SE up), as if all of it came from below"}
    # METHOD.md sec. 5 Monte Carlo columns: X | Y Normal, not the job's population
    nu = _normal_u(case.cov_x)
    nbasis = f"METHOD.md's Normal X (COV {case.cov_x:.4g}), U below {cut:.4f}"
    res["pof_fleet_analysis_only"] = {"u_share_below": u_tail_share(fleet, nu, cut, yl),
                                      "basis": nbasis + ", prior of Y"}
    ys = np.linspace(max(case.y_mean - 4 * case.y_std, 1e-3), case.y_mean + 4 * case.y_std, 9)
    def at(y: float) -> Callable[[np.ndarray], np.ndarray]:
        return lambda x: fleet(y * x)

    ft = [u_tail_share(at(float(y)), nu, cut) for y in ys]
    res["pof_fleet_flight_tested"] = {
        "u_share_below": float(np.nanmax(ft)) if np.any(np.isfinite(ft)) else math.nan,
        "basis": nbasis + ", the largest share of any fleet's Y within 4 SD of the prior "
                          "(the tested fleets' Y are not known here)"}
    rep: dict[str, float | None] = {}
    for k in POF_COLUMNS:
        r = res[k]
        v = float(row[k])
        s = r["u_share_below"]
        ok = v > 0 and math.isfinite(s) and s <= smax
        if k == "pof_life_damaged" and (r["rel_se"] is None or r["rel_se"] > 0.1):
            ok, r["reason"] = False, "Monte Carlo relative SE above 0.1"
        r["status"] = "covered" if ok else "not_resolved"
        if not ok and "reason" not in r:
            r["reason"] = ("POF 0 in double precision" if not v > 0 else
                           f"{s:.2g} of it from U the validation does not cover "
                           f"(more than {smax:g})")
        rep[k] = v if ok else None
    if res["pof_e9_y1"]["status"] != "covered":
        al = None if active is None else active(m)
        r = res["pof_e9_y1"]
        if al is None:
            r["active_learning"] = None
            r["reason"] += ("; active learning off" if active is None else
                            "; active learning beyond its budget (margins.active_budget)")
        else:
            r["active_learning"] = al
            if al.get("resolved"):
                r["status"] = "active_learning"
                r.pop("reason", None)
                rep["pof_e9_y1"] = float(al["pof"])
            else:
                r["reason"] += f"; the direct chain did not resolve it ({al.get('why', '')})"
    row["resolution"] = res
    row["reported"] = rep


def _target_margin(target: dict[str, Any], rows: list[dict[str, Any]], u: Any,
                   base: LifeConfig, damage: LifeDamageModel | None, res: Any, imp: Any,
                   lives: int, seed: int, case_of: Callable[[float], DesignCase],
                   coverage: ValidationCoverage | None) -> dict[str, Any]:
    """``margins.design_margin_for_target``: :func:`margin_for_pof` of the chosen POF,
    with its coverage at the root (the life with damage: common random numbers)."""
    from flutterrisk.bayes.grid import TabulatedX, prior_pof_quadrature
    from flutterrisk.life.systemic import YLaw, no_damage_quadrature, product_law
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED as FR

    of = str(target.get("of", "life_damaged"))
    if of not in TARGET_COLUMNS:
        raise InputError(f"target 'of' must be one of {sorted(TARGET_COLUMNS)}, got {of!r}")
    p_t = float(target["pof"])
    tab = TabulatedX(u, "u")

    def pof(m: float) -> tuple[float, float]:
        case = case_of(m)
        if of == "e9_y1":
            return float(np.exp(tab.log_pof(np.array([1.0]), FR, m))[0]), 0.0
        if of == "fleet_prior":
            return prior_pof_quadrature(case.y_mean, case.y_std, tab, FR, case.margin
                                        ).value, 0.0
        law = product_law(YLaw.normal(case.y_mean, case.y_std), u)
        if of == "life_undamaged":
            return no_damage_quadrature(law, case.margin, FR), 0.0
        d = life_run(replace(base, margin=case.margin), law, lives, seed, imp, res)
        return float(d.pof), float(d.pof_se)

    start, step = [r["margin"] for r in rows], 0.1
    if of == "life_damaged":
        # bracket from the undamaged lives' root (quadrature, cheap): damage only lowers
        # the flutter speed, so the damaged root lies at or above it
        def undamaged(m: float) -> tuple[float, float]:
            case = case_of(m)
            return no_damage_quadrature(product_law(YLaw.normal(case.y_mean, case.y_std),
                                                    u), case.margin, FR), 0.0

        mu_ = margin_for_pof(undamaged, p_t, start)
        if not mu_.found:
            return {**mu_.to_dict(), "of": of, "column": TARGET_COLUMNS[of],
                    "status": "not_resolved", "reason": "undamaged lives: " + str(mu_.reason)}
        m_u = float(mu_.margin)  # type: ignore[arg-type]  # found: set
        start, step = [0.995 * m_u, 1.01 * m_u, 1.03 * m_u], 0.03
    out = margin_for_pof(pof, p_t, start, step=step).to_dict()
    out.update({"of": of, "column": TARGET_COLUMNS[of], "seed": seed,
                "lives": lives if of == "life_damaged" else None})
    if not out["found"]:
        out["status"] = "not_resolved"
        return out
    if coverage is None:
        out["status"] = "unchecked"
        return out
    m = float(out["margin"])
    case = case_of(m)
    row = {"margin": m, "pof_life_undamaged": no_damage_quadrature(
        product_law(YLaw.normal(case.y_mean, case.y_std), u), case.margin, FR),
        "pof_life_damaged": out["pof_at_margin"], "pof_life_damaged_se":
        out["pof_at_margin_se"], "pof_fleet_prior_quadrature": 1.0, "pof_e9_y1": 1.0,
        "pof_fleet_analysis_only": 1.0, "pof_fleet_flight_tested": 1.0}
    if of != "life_damaged":
        row[TARGET_COLUMNS[of]] = out["pof_at_margin"]
    _mark(row, m, case, u, coverage, None)
    r = row["resolution"][TARGET_COLUMNS[of]]
    out["u_share_below"] = r["u_share_below"]
    out["status"] = "covered" if r["status"] == "covered" else "not_resolved"
    if out["status"] != "covered":
        out["reason"] = r.get("reason")
    return out
