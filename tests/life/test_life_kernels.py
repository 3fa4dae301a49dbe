"""The numba kernel of formulation 2 against its plain NumPy reference, same primitives."""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.life.model import (
    INSTRUMENTAL_POD,
    VISUAL_POD,
    DamageType,
    Inspection,
    PODCurve,
    RuleOfMixturesModel,
)
from flutterrisk.life.simulate import (
    ImportanceSampling,
    LifeConfig,
    run_kernel,
    run_reference,
    sample_primitives,
)
from flutterrisk.reliability.distributions import Normal

TYPES = (DamageType("hole", 3e-6, 5.0, 20.0, 0.0), DamageType("delamination", 8e-6, 5.0, 30.0, 0.5))

CASES = {
    "default": (LifeConfig(), RuleOfMixturesModel()),
    "many-damages-scheduled": (
        LifeConfig(damage_types=TYPES, inspections=(
            Inspection("visual", VISUAL_POD, interval=2.0),
            Inspection("instrumental", INSTRUMENTAL_POD, times=(3e3, 9e3, 2e4, 2.1e4, 4e4, 7e4)),
        )),
        RuleOfMixturesModel(ageing_loss=0.03, segments=5)),
    "no-inspection-time-free": (
        LifeConfig(damage_types=TYPES, inspections=()),
        RuleOfMixturesModel(damping_growth=1.0)),
    "perfect-inspection-random-v0": (
        LifeConfig(damage_types=TYPES, flutter_speed=Normal(1.0, 0.03), margin=1.1,
                   inspections=(Inspection("ndi", PODCurve(1e-3, 0.1), interval=5000.0),)),
        RuleOfMixturesModel(sensitivity=1.0)),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("plain", [False, True])
def test_kernel_matches_reference(name, plain) -> None:
    cfg, model = CASES[name]
    p = sample_primitives(cfg, 3000, np.random.default_rng(11), ImportanceSampling(2.0, 1.5),
                          plain, model.time_segments)
    assert p.damage_life.size > 1000  # enough damages to exercise the event logic
    # to_dict(): the keys of the dict sample_primitives returned before issue 26
    assert sorted(p.to_dict()) == sorted(
        ["n", "life", "v0", "counts", "dmg_off", "damage_life", "damage_type", "arrival",
         "size", "x", "y", "width", "resid", "restored", "mass", "u_det", "pod", "insp_dt",
         "insp_pin", "times", "times_off", "u_plain", "u_off", "logw"])
    k = run_kernel(p, model, cfg, plain)
    r = run_reference(p, model, cfg, plain)
    # rounding only: interval fractions (t1 - t0)/L vs t1/L - t0/L, summation order
    np.testing.assert_allclose(k[0], r[0], rtol=1e-9, atol=0)          # log survival
    np.testing.assert_allclose(k[1], r[1], rtol=1e-9, atol=1e-15)      # time below
    np.testing.assert_array_equal(k[2], r[2])                          # plain indicator
    np.testing.assert_array_equal(k[3], r[3])                          # detection time (FH)
    np.testing.assert_array_equal(k[4], r[4])                          # detecting programme
    if plain:
        assert k[2].dtype == np.int8


def test_lives_without_damage() -> None:
    cfg = LifeConfig(damage_types=(DamageType("hole", 0.0, 5.0, 10.0),))
    model = RuleOfMixturesModel()
    p = sample_primitives(cfg, 10, np.random.default_rng(0), None, True, model.time_segments)
    k = run_kernel(p, model, cfg, True)
    r = run_reference(p, model, cfg, True)
    np.testing.assert_allclose(k[0], r[0], rtol=1e-12)
    assert np.all(k[0] == k[0][0])  # every life the same, no damage
