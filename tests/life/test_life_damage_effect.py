"""The zoned damage surrogate in the life model: table, placed damage, extra margin."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.life.damage_effect import (
    extra_margin_for_damage,
    heaviest_lives,
    no_damage,
    placed_damage_effect,
)
from flutterrisk.life.model import RuleOfMixturesModel, torsion_influence
from flutterrisk.life.residual import (
    damage_surrogate_table,
    single_damage_ratios,
    zone_edges,
    zone_of,
)
from flutterrisk.life.simulate import LifeConfig, simulate_lives
from flutterrisk.surrogates.damage import ZoneFrame


def _frames() -> list[ZoneFrame]:
    # two zones: areas 3 and 1 (y bands [0, 0.75) and [0.75, 1]), element widths
    # 0.4 - 0.1 s and 0.2 m
    return [ZoneFrame("a", 0.0, 1.0, (0.0, 0.0), (1.0, 0.0), (0.4, -0.1), 3.0),
            ZoneFrame("b", 0.0, 1.0, (0.0, 0.0), (1.0, 0.0), (0.2, 0.0), 1.0)]


def _predict(F: np.ndarray) -> np.ndarray:
    # a smooth known surrogate: zone b four times as sensitive, mass lowers V
    sens = np.where(F[:, 0] == 2, 0.04, 0.01)
    return 1.0 - sens * F[:, 3] * (1.0 - 0.5 * F[:, 1]) - 0.002 * F[:, 4] + 0.001 * F[:, 2]


def test_zone_bands_by_area() -> None:
    e = zone_edges([3.0, 1.0])
    np.testing.assert_allclose(e, [0.0, 0.75, 1.0])
    z, c = zone_of(np.array([0.0, 0.5, 0.75, 0.99]), e)
    assert z.tolist() == [0, 0, 1, 1]
    np.testing.assert_allclose(c, [0.0, 0.5 / 0.75, 0.0, 0.96])
    with pytest.raises(InputError, match="zone areas"):
        zone_edges([1.0, 0.0])


def test_table_reads_the_surrogate() -> None:
    cfg = LifeConfig()
    tab = damage_surrogate_table(_predict, _frames(), cfg, validation_points=400, rng=1)
    # the function is linear in loss, span and chord, so trilinear interpolation is exact
    # except across the kink of loss at q_FE = 1 (zone b: q_life = 200 mm / W_life):
    # there the error is at most (slope jump) h / 4, slope jump <= 0.04 * 450/200 per
    # unit q_life and node spacing h = 2/16
    assert tab.interpolation_error < 0.04 * 450 / 200 * (2 / 16) / 4
    # a 100 mm hole at x = 0.5 in zone b (y = 0.9): q_FE = 100/200, loss 0.5, so the
    # surrogate gives 1 - 0.04 * 0.5 * 0.75 + 0.001 c (c = (0.9 - 0.75)/0.25 = 0.6),
    # over its 1 + 0.001 c at the same place without damage
    r = single_damage_ratios(tab, [0.5], [0.9], 100.0, "hole", cfg)
    assert r[0] == pytest.approx((1 - 0.015 + 0.0006) / 1.0006, abs=2e-4)
    # the numba kernel and the NumPy reference read the same table
    a = simulate_lives(cfg, 3000, model=tab, rng=4, estimator="conditional")
    b = simulate_lives(cfg, 3000, model=tab, rng=4, estimator="conditional", engine="numpy")
    np.testing.assert_allclose(a.pof.values, b.pof.values, rtol=1e-9)
    with pytest.raises(InputError, match="was built for"):
        simulate_lives(dataclasses.replace(cfg, repair=dataclasses.replace(
            cfg.repair, added_mass=0.5)), 10, model=tab)


def test_placed_damage_rule_of_mixtures_closed_form() -> None:
    # RoM: V/V0 = sqrt(1 - 0.2 min(d/W, 1) (1 - k) w(x)), hole k = 0; time factors cancel
    cfg = LifeConfig()
    rom = RuleOfMixturesModel()
    x = np.array([0.0, 0.5, 1.0])
    w = 450.0 + (250.0 - 450.0) * x
    want = np.sqrt(1 - 0.2 * np.minimum(150.0 / w, 1.0) * torsion_influence(x))
    np.testing.assert_allclose(single_damage_ratios(rom, x, np.full(3, 0.5), 150.0, "hole",
                                                    cfg), want, rtol=1e-12)
    eff = placed_damage_effect(rom, cfg, x, np.full(3, 0.5))
    assert eff.worst_ratio == pytest.approx(want.min(), rel=1e-12)
    assert eff.mean_ratio == pytest.approx(want.mean(), rel=1e-12)
    # to_dict() is the dict of before issue 26 (damage_effect.py at 5cd4f8d)
    assert eff.to_dict() == {"mean_ratio": eff.mean_ratio, "sd_ratio": eff.sd_ratio,
                             "worst_ratio": eff.worst_ratio, "n_locations": 3,
                             "size_mm": 150.0, "type": "hole"}


@dataclasses.dataclass(frozen=True)
class _Constant:
    """Every interval of every life at ``ratio`` times its undamaged speed."""

    ratio: float
    time_segments: int = 1

    def __call__(self, state):  # type: ignore[no-untyped-def]
        return state.v0[state.life] * self.ratio


def test_extra_margin_closed_form() -> None:
    # with X = 1 every life flutters at m V_D; a model that lowers every interval by
    # r = 0.95 has P_d(m) = P_u(0.95 m) exactly, so the margin keeping P_u(1.15) is
    # 1.15 / 0.95: extra margin 1/0.95 - 1 = 5.263 %
    cfg = LifeConfig(damage_types=LifeConfig().damage_types)
    undamaged = RuleOfMixturesModel(damping_growth=1.0, damping_sensitivity=0.0)
    res = extra_margin_for_damage(cfg, _Constant(0.95), 500, 3, certification_margin=1.15,
                                  undamaged_model=undamaged, tol=1e-6)
    assert res.value == pytest.approx(1 / 0.95 - 1, abs=2e-6)
    # every life has the same exact POF: no Monte Carlo error, interval = tolerance
    assert res.ci_low <= res.value <= res.ci_high
    assert res.ci_high - res.ci_low < 1e-5
    # to_dict() has the keys of before issue 26 (damage_effect.py at 5cd4f8d), in order,
    # the intervals as lists (as they were)
    d = res.to_dict()
    assert list(d) == ["value", "ci_low", "ci_high", "margin", "margin_ci",
                       "certification_margin", "target_pof", "target_pof_se",
                       "pof_damaged_at_certification", "dlnpof_dmargin", "evaluations",
                       "bracket", "lives", "method"]
    assert d["margin_ci"] == [res.margin_ci[0], res.margin_ci[1]] and d["lives"] == 500
    assert isinstance(d["bracket"], list) and d["bracket"][0] < d["bracket"][1]
    # a model that raises V: negative extra margin, found below m_c
    up = extra_margin_for_damage(cfg, _Constant(1.02), 500, 3, certification_margin=1.15,
                                 undamaged_model=undamaged, tol=1e-6)
    assert up.value == pytest.approx(1 / 1.02 - 1, abs=2e-6)


def test_heaviest_lives_are_the_simulated_ones() -> None:
    cfg = LifeConfig(margin=1.1)
    rom = RuleOfMixturesModel()
    h = heaviest_lives(cfg, rom, 20_000, 5, top=5)
    assert len(h.lives) == 5
    shares = [x.share for x in h.lives]
    assert shares == sorted(shares, reverse=True) and 0 < sum(shares) <= 1
    # the first life's damages reproduce its conditional POF through [E13] when they
    # are all present the whole life is an upper bound: the life with damages has at
    # least one
    assert all(len(x.damages) >= 1 for x in h.lives)
    # to_dict() is the nesting of before issue 26 (damage_effect.py at 5cd4f8d)
    d = h.to_dict()
    assert list(d) == ["pof", "lives"]
    assert list(d["lives"][0]) == ["index", "share", "conditional_pof", "v0", "damages"]
    assert list(d["lives"][0]["damages"][0]) == ["type", "size_mm", "x", "y", "width_mm"]
    # the same lives under no damage types carry no damages
    h0 = heaviest_lives(dataclasses.replace(cfg, damage_types=no_damage()), rom, 2000, 5,
                        top=2)
    assert all(x.damages == [] for x in h0.lives)
    assert math.isfinite(h.pof)
