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
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from flutterrisk.bayes.fleet_pof import JobXPopulation, mc_band
from flutterrisk.life.service_life import LifeDamageModel, life_run
from flutterrisk.life.simulate import LifeConfig
from flutterrisk.reliability.flight_tests import DesignCase

__all__ = ["MarginsPof", "pof_versus_margin"]


def _plain(items: Iterable[Any], label: str) -> Iterable[Any]:
    """No progress bar."""
    return items


@dataclass(frozen=True)
class MarginsPof:
    """The margins stage's result: ``to_dict()`` is ``margins`` of summary.json; ``rows``
    (one per margin factor) is what :func:`~flutterrisk.bayes.figures.pof_versus_margin_figure`
    draws."""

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
                      bar: Callable[[Iterable[Any], str], Iterable[Any]] = _plain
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
        ba, bf = b["analysis_only"]["pof_flaps_retracted"], b["flight_tested"][
            "pof_flaps_retracted"]
        rows.append({"margin": m, "y_prior": [case.y_mean, case.y_std],
                     "pof_fleet_prior_quadrature": prior_pof_quadrature(
                         case.y_mean, case.y_std, xp, FLAPS_RETRACTED, case.margin).value,
                     "pof_e9_y1": float(np.exp(xp.log_pof(np.array([1.0]), FLAPS_RETRACTED,
                                                          m))[0]),
                     "pof_life_undamaged": no_damage_quadrature(law, case.margin,
                                                                FLAPS_RETRACTED),
                     "pof_life_damaged": d["pof"], "pof_life_damaged_se": d["pof_se"],
                     "pof_fleet_analysis_only": ba["q50"],
                     "pof_fleet_analysis_only_band": [ba["q05"], ba["q95"]],
                     "pof_fleet_flight_tested": bf["q50"],
                     "pof_fleet_flight_tested_band": [bf["q05"], bf["q95"]]})
    # at Y = 1 over the U population: the structure's own scatter (Y scales the damaged
    # and the undamaged lives alike)
    extra = (None if damage is None or not extra_margin else extra_margin_for_damage(
        replace(base, flutter_speed=u), res, lives, seed + 500, imp,
        certification_margin=certification_margin))
    summary = {"lives": lives, "seed": seed, "replicates": replicates,
               "y": "prior of Y scaled to each margin (fleet.y_scaling); the tested fleet's "
                    "posterior is that of the design margin only",
               "x_population": xpop.name, "rows": rows,
               "damage_model": None if damage is None else damage.source,
               "extra_margin_for_damage": extra}
    return MarginsPof(summary, rows)
