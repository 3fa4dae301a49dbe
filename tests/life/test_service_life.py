"""The life and margins stages as library calls without a damage zone (issue 22 sec. 4):
the lives "with damage" are the undamaged lives, whose Monte Carlo POF the no-damage
quadrature (:func:`~flutterrisk.life.systemic.no_damage_quadrature`, closed form per
cell) must match within its standard error."""

from __future__ import annotations

from pathlib import Path

from flutterrisk.bayes.fleet_pof import JobXPopulation
from flutterrisk.bayes.grid import NormalX
from flutterrisk.bayes.margins import pof_versus_margin
from flutterrisk.life.service_life import damage_types, life_config, service_life_pof
from flutterrisk.life.systemic import YLaw, no_damage_quadrature, product_law
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.flight_tests import DesignCase
from flutterrisk.reliability.gridlaw import GridLaw

COV = 0.05
U = GridLaw.tabulate(Normal(1.0, COV), 1.0 + 40 * COV)
#: Y of the METHOD.md Table 2 design case scale (units of m V_D), wide enough that the
#: life POF is resolved by a few thousand lives
PRIOR = YLaw.normal(1.05, 0.08)
POSTERIOR = YLaw.normal(1.10, 0.04)


def test_no_damage_zone_lives_match_the_quadrature() -> None:
    assert damage_types(True) is None and damage_types(False) is not None
    base = life_config(60_000.0, 1.15, damage_zone=False)
    res = service_life_pof(base, None, PRIOR, POSTERIOR, U, population="normal", lives=4000,
                           inspection_intervals=[1000.0, 4000.0], instrumental_interval=0.0,
                           rate_factor=1.0, size_factor=1.0, resolve_top=3,
                           deck=Path("unused.bdf"), side_file=Path("unused.json"), seed=7)
    s = res.to_dict()
    assert s["damage"].startswith("none") and s["damage_effect"] is None
    assert s["heaviest_lives"] is None
    assert s["headline"]["with_damage"] == s["headline"]["without_damage"]
    assert len(s["inspection"]) == 3 and s["inspection"][0]["programme"] == "visual only"
    # a row: the programme, then LifeRun.to_dict(), the keys of before issue 26
    # (life_run in service_life.py at 5cd4f8d)
    assert list(s["inspection"][0]) == ["programme", "instrumental_interval_fh", "pof",
                                        "pof_se", "damages_per_life", "repairs_per_life",
                                        "time_below_margin", "p_below_margin"]
    exact = no_damage_quadrature(product_law(POSTERIOR, U), 1.15, FLAPS_RETRACTED)
    post = s["headline"]["without_damage"]["posterior"]
    assert res.no_damage_pof == post["mean"]  # the figure's no-damage line
    assert abs(post["mean"] - exact) <= 4.0 * post["mcse"], post  # Monte Carlo over Y
    for row in s["inspection"]:  # no damage: every programme's lives are the same law
        assert row["damages_per_life"] == 0.0
        assert abs(row["pof"] - exact) <= 4.0 * row["pof_se"], row


def test_margins_without_damage_zone() -> None:
    xpop = JobXPopulation("normal", NormalX(COV), U, None, None, {})
    cases = [(m, DesignCase("design", 1.05 * m / 1.15, 0.08 * m / 1.15, COV, 1.15, "test"))
             for m in (1.15, 1.3)]
    res = pof_versus_margin(cases, xpop, life_config(60_000.0, 1.0, damage_zone=False), None,
                            lives=3000, rate_factor=1.0, size_factor=1.0, fleets=200,
                            aircraft=5, measurement_error=0.0, replicates=3,
                            extra_margin=True, certification_margin=1.15, seed=11)
    s = res.to_dict()
    assert s["damage_model"] is None and s["extra_margin_for_damage"] is None
    assert [r["margin"] for r in s["rows"]] == [1.15, 1.3]
    for r in s["rows"]:
        # lives without damage: the Monte Carlo against its closed-form quadrature
        assert abs(r["pof_life_damaged"] - r["pof_life_undamaged"]) <= \
            4.0 * r["pof_life_damaged_se"], r
    assert s["rows"][1]["pof_fleet_prior_quadrature"] < s["rows"][0]["pof_fleet_prior_quadrature"]
