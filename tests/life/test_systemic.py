"""The life POF over the systemic ratio Y (life/systemic.py, issue 22 sec. 2)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flutterrisk.life.model import DamageType
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives
from flutterrisk.life.systemic import (
    YLaw,
    life_pof_over_y,
    no_damage_log_pof,
    no_damage_quadrature,
    product_law,
    scaled_law,
    simulate_folded,
)
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.gridlaw import GridLaw

NONE = (DamageType("none", 0.0, 1.0, 1.0),)
U = GridLaw.tabulate(Normal(1.0, 0.03), 1.0 + 40 * 0.03, 4000)


def test_no_damage_closed_form_is_the_kernel() -> None:
    """Without damage every life of X = 1 is the same: its conditional POF from the numba
    kernel equals the closed form written from the model's definition."""
    for air, m in ((FLAPS_RETRACTED, 1.01), (FLAPS_EXTENDED, 1.1)):
        cfg = LifeConfig(damage_types=NONE, margin=m, airspeed=air)
        ds = simulate_lives(cfg, 50, rng=0, estimator="conditional", keep_lives=True)
        got = np.asarray(ds["conditional_pof"].values)
        assert np.allclose(got, math.exp(float(no_damage_log_pof(m, air))), rtol=1e-12)


def test_product_law_moments() -> None:
    """X = Y U, independent: E[X] = E[Y] E[U], Var X = E[Y^2] E[U^2] - (E Y E U)^2."""
    yl = YLaw.normal(1.5, 0.15)
    law = product_law(yl, U)
    ey, vy, eu, vu = 1.5, 0.15**2, U.mean, U.std**2
    assert law.mean == pytest.approx(ey * eu, rel=1e-5)
    assert law.std**2 == pytest.approx((vy + ey**2) * (vu + eu**2) - (ey * eu) ** 2, rel=1e-3)


def test_folded_y_mean_equals_a_y_grid_of_separate_life_runs() -> None:
    """Damaged lives (importance-sampled damage): the folded-Y mean against the trapezoid
    over a Y grid of separate fixed-Y runs, within 3 combined standard errors; the grid's
    own error (25 nodes over +-5 sd of a P_life that changes by ~1.5 e-folds per sd of Y)
    is below 1e-3 relative, far under the Monte Carlo error."""
    cfg = LifeConfig(margin=1.1, airspeed=FLAPS_EXTENDED, life_hours=30_000.0)
    imp = ImportanceSampling(2.0, 3.0)
    yl = YLaw.normal(1.0, 0.03)
    folded = life_pof_over_y(cfg, yl, U, 20_000, 1, imp, quantiles=False)
    ys = np.linspace(1.0 - 5 * 0.03, 1.0 + 5 * 0.03, 25)
    w = np.exp(-0.5 * ((ys - 1.0) / 0.03) ** 2)
    w[[0, -1]] *= 0.5
    w /= w.sum()
    runs = [simulate_folded(cfg, scaled_law(U, y), 8_000, 100 + i, imp)[:2]
            for i, y in enumerate(ys)]
    p = np.array([r[0] for r in runs])
    se = np.array([r[1] for r in runs])
    grid, grid_se = float(w @ p), float(math.sqrt(np.sum((w * se) ** 2)))
    z = (folded.mean - grid) / math.hypot(folded.mcse, grid_se)
    assert abs(z) < 3, (folded.mean, grid, z)
    assert folded.mcse < 0.1 * folded.mean and folded.resolved
    # P_life decreases with Y: the interval ends are P_life at Y's upper/lower quantiles
    q = life_pof_over_y(cfg, yl, U, 8_000, 2, imp)
    assert q.ci_low < q.median < q.ci_high
    assert q.y_quantiles[0] < q.y_quantiles[1] < q.y_quantiles[2]


def test_folded_y_without_damage_equals_its_quadrature() -> None:
    """No damage: the folded-Y Monte Carlo (importance proposal towards low speeds) against
    the closed form integrated over the same law; and with the airspeed's tilt it reaches
    a POF of ~1e-6 that plain sampling of 20 000 lives could not see."""
    cfg = LifeConfig(damage_types=NONE, margin=1.15, airspeed=FLAPS_RETRACTED)
    yl = YLaw.normal(1.35, 0.09)
    r = life_pof_over_y(cfg, yl, U, 20_000, 3, undamaged=True)
    assert r.quadrature == pytest.approx(no_damage_quadrature(product_law(yl, U), 1.15,
                                                              FLAPS_RETRACTED))
    assert 1e-9 < r.quadrature < 1e-3
    assert abs(r.z_mcse) < 3 and r.mcse < 0.05 * r.mean
    # median and interval without damage are the closed form at Y's quantiles
    assert r.median == pytest.approx(no_damage_quadrature(scaled_law(U, 1.35), 1.15,
                                                          FLAPS_RETRACTED), rel=1e-3)
    # damping growth only raises the speed: below [E10] of the same law
    from flutterrisk.bayes.grid import TabulatedX, prior_pof_quadrature

    e10 = prior_pof_quadrature(1.35, 0.09, TabulatedX(U), FLAPS_RETRACTED, 1.15).value
    assert r.quadrature < e10
    # with damping_growth 1 the no-damage life is [E10] itself
    from flutterrisk.life.model import RuleOfMixturesModel

    q1 = no_damage_quadrature(product_law(yl, U), 1.15, FLAPS_RETRACTED,
                              RuleOfMixturesModel(damping_growth=1.0))
    assert q1 == pytest.approx(e10, rel=2e-3)


def test_ylaw_quantiles_and_bad_input() -> None:
    from flutterrisk.errors import InputError

    yl = YLaw.normal(1.0, 0.1)
    assert yl.quantile([0.05, 0.5, 0.95]) == pytest.approx([1 - 0.16449, 1.0, 1 + 0.16449],
                                                           abs=2e-4)
    with pytest.raises(InputError, match="density"):
        YLaw(np.array([1.0, 2.0, 3.0]), np.array([0.0, -1.0, 1.0]), "bad")
    with pytest.raises(InputError, match="ci"):
        life_pof_over_y(replace(LifeConfig(), damage_types=NONE), yl, U, 100, 0, ci=1.5)
