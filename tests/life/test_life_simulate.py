"""Formulation 2: Monte Carlo of random lives, estimators, streams, backends, bad input."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.life.model import (
    DamageState,
    DamageType,
    Inspection,
    PODCurve,
    RuleOfMixturesModel,
    default_damage_types,
)
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, pof_history
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.pof import pof_quadrature

NO_DAMAGE = (DamageType("hole", 0.0, 5.0, 10.0),)


def z_score(a, sa, b, sb):
    return abs(a - b) / math.hypot(sa, sb)


def test_no_damage_is_e13_with_damping_segments() -> None:
    # no damage: flutter speed 1.15 (1 + 0.02 * 0.25 * t_k) on 8 equal segments (midpoints
    # t_k), so the life POF is [E13] of those 8 intervals exactly
    cfg = LifeConfig(damage_types=NO_DAMAGE)
    ds = simulate_lives(cfg, 1000, rng=0, estimator="conditional")
    tk = (np.arange(8) + 0.5) / 8
    ref = pof_history(1.15 * (1 + 0.02 * 0.25 * tk), np.full(8, 1 / 8), FLAPS_RETRACTED, 1.0)
    assert float(ds.pof.sel(estimator="conditional")) == pytest.approx(ref, rel=1e-12)
    assert float(ds.pof_se.sel(estimator="conditional")) < 1e-12 * ref
    assert float(ds.time_below) == 0.0


def test_no_damage_below_margin_all_life() -> None:
    cfg = LifeConfig(damage_types=NO_DAMAGE, margin=1.10, threshold=1.15)
    ds = simulate_lives(cfg, 100, rng=0, model=RuleOfMixturesModel(damping_growth=1.0))
    assert float(ds.time_below) == pytest.approx(1.0, rel=1e-14)
    assert float(ds.p_below) == 1.0
    # [E10] at 1.10
    assert float(ds.pof.sel(estimator="conditional")) == pytest.approx(
        float(FLAPS_RETRACTED.sf(1.10)), rel=1e-12)


def test_damage_counts_and_perfect_inspection() -> None:
    # one damage type, lambda = 1e-5 * 12 * 6e4 = 7.2 per life; an inspection every 7000 FH
    # that finds everything: a damage (uniform arrival) is repaired iff an inspection
    # follows it before 60,000 FH, probability 56,000/60,000
    cfg = LifeConfig(damage_types=(DamageType("hole", 1e-5, 5.0, 10.0),),
                     inspections=(Inspection("ndi", PODCurve(1e-3, 0.05), interval=7000.0),))
    n = 20000
    ds = simulate_lives(cfg, n, rng=5, estimator="conditional")
    lam = 7.2
    assert float(ds.damages.sel(damage_type="hole")) == pytest.approx(lam, abs=4 * math.sqrt(
        lam / n))
    frac = float(ds.repairs.sel(damage_type="hole") / ds.damages.sel(damage_type="hole"))
    p = 56000 / 60000
    assert frac == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / (n * lam)))


@pytest.mark.parametrize("importance", [ImportanceSampling(2.0, 1.0),
                                        ImportanceSampling(1.0, 2.0),
                                        ImportanceSampling(2.5, 1.8)])
def test_importance_weights_unbiased_for_counts(importance) -> None:
    cfg = LifeConfig()
    ds = simulate_lives(cfg, 100_000, rng=9, importance=importance, estimator="conditional")
    # E_g[w] = 1 and E_g[w N] = lambda. Standard errors at 1e5 lives, measured on 1e6
    # sampled lives at these factors: mean weight <= 0.0071, w N relative <= 0.0095; the
    # tolerances are ~5 of those sigmas
    assert float(ds.mean_weight) == pytest.approx(1.0, abs=0.035)
    np.testing.assert_allclose(ds.damages.values, cfg.expected_damages(), rtol=0.05)


def _damage_dominated_types() -> tuple[DamageType, DamageType]:
    """The default types with the delamination residual stiffness 0.3 (its value before
    issue 23 shared 0.65 with the virtual tests): a regime where damage sets the POF,
    which these estimator tests need (the estimators, not the value, are under test)."""
    h, d = default_damage_types()
    return h, dataclasses.replace(d, residual_stiffness=0.3)


def test_variance_reduced_estimators_unbiased() -> None:
    # a case where plain MC is feasible (POF ~ 1e-2): plain indicator MC, the conditional
    # estimator and importance-sampled conditional must agree within their standard errors
    cfg = LifeConfig(margin=1.10, damage_types=_damage_dominated_types())
    model = RuleOfMixturesModel()
    plain = simulate_lives(cfg, 200_000, model=model, rng=21, estimator="plain")
    cond = simulate_lives(cfg, 200_000, model=model, rng=22, estimator="conditional")
    isc = simulate_lives(cfg, 200_000, model=model, rng=23, estimator="both",
                         importance=ImportanceSampling(2.0, 1.5))
    p0, s0 = float(plain.pof[0]), float(plain.pof_se[0])
    assert 1e-3 < p0 < 0.1
    for ds in (cond, isc):
        for e in ds.estimator.values:
            p, s = float(ds.pof.sel(estimator=e)), float(ds.pof_se.sel(estimator=e))
            assert z_score(p, s, p0, s0) < 4.0, (e, p, s, p0, s0)
    # conditioning on the airspeed removes the airspeed noise: smaller standard error
    assert float(cond.pof_se[0]) < s0


def test_conditioning_resolves_pof_below_1e6() -> None:
    # flaps extended ([E8], beta = 0.038) at m = 1.7: life POF ~1.9e-8, driven by common
    # damages. Plain indicator MC would have c.o.v. sqrt(1/(n p)) ~ 16 at n = 2e5; the
    # conditional estimator (exact airspeed CDF per life) resolves it to c.o.v. 0.030
    # (measured, seed 31; tolerance 2x), and importance sampling of arrivals and sizes
    # must agree with it within the SEs
    cfg = LifeConfig(margin=1.7, airspeed=FLAPS_EXTENDED)
    a = simulate_lives(cfg, 200_000, rng=31, estimator="conditional")
    b = simulate_lives(cfg, 200_000, rng=32, estimator="conditional",
                       importance=ImportanceSampling(1.5, 1.5))
    pa, sa = float(a.pof[0]), float(a.pof_se[0])
    pb, sb = float(b.pof[0]), float(b.pof_se[0])
    assert pa < 1e-6
    assert sa / pa < 0.06
    assert z_score(pa, sa, pb, sb) < 4.0


def test_importance_sampling_tail_dominated_below_1e6() -> None:
    # flaps retracted at m = 1.45: POF ~3e-7 from rare very large delaminations and
    # holes, which 2e5 lives without IS hardly sample. Two IS settings must agree within
    # their SEs; their c.o.v. at 2e5 lives measured 0.28-0.42 over 4 runs (seeds 33-36),
    # so < 0.6 is the tolerance
    cfg = LifeConfig(margin=1.45, damage_types=_damage_dominated_types())
    a = simulate_lives(cfg, 200_000, rng=33, estimator="conditional",
                       importance=ImportanceSampling(2.0, 4.0))
    b = simulate_lives(cfg, 200_000, rng=34, estimator="conditional",
                       importance=ImportanceSampling(3.0, 4.0))
    pa, sa = float(a.pof[0]), float(a.pof_se[0])
    pb, sb = float(b.pof[0]), float(b.pof_se[0])
    assert pa < 1e-6 and pb < 1e-6
    assert sa / pa < 0.6 and sb / pb < 0.6
    assert z_score(pa, sa, pb, sb) < 4.0


@pytest.mark.parametrize("kwargs,match", [
    ({"rate_factor": {"crack": 2.0}}, "unknown damage types"),
    ({"size_factor": {"hole": -1.0}}, "size_factor"),
])
def test_bad_importance_mapping(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        simulate_lives(LifeConfig(), 10, importance=ImportanceSampling(**kwargs))


def test_per_type_importance_factors_unbiased() -> None:
    cfg = LifeConfig()
    ds = simulate_lives(cfg, 100_000, rng=10, estimator="conditional",
                        importance=ImportanceSampling({"hole": 2.0}, {"delamination": 2.0}))
    # same tolerance basis as test_importance_weights_unbiased_for_counts
    np.testing.assert_allclose(ds.damages.values, cfg.expected_damages(), rtol=0.05)


def test_streams_independent_of_workers_and_chunks() -> None:
    # fixed stream blocks: chunking and worker count only schedule them (bitwise equal)
    cfg = LifeConfig()
    a = simulate_lives(cfg, 50_000, rng=7, chunk_size=10_000)
    b = simulate_lives(cfg, 50_000, rng=7, chunk_size=30_000, workers=2)
    for v in ("pof", "pof_se", "damages", "detections", "time_below"):
        np.testing.assert_array_equal(a[v].values, b[v].values)


def test_dask_backend_same_as_serial() -> None:
    from dask import distributed

    cfg = LifeConfig()
    a = simulate_lives(cfg, 20_000, rng=8)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=2,
                            dashboard_address=None) as client:
        b = simulate_lives(cfg, 20_000, rng=8, chunk_size=5000, scheduler=client)
    np.testing.assert_array_equal(a.pof.values, b.pof.values)
    np.testing.assert_array_equal(a.detections.values, b.detections.values)


def test_reproducible_and_engines_agree() -> None:
    cfg = LifeConfig()
    a = simulate_lives(cfg, 20_000, rng=np.random.SeedSequence(3), keep_lives=True)
    b = simulate_lives(cfg, 20_000, rng=np.random.SeedSequence(3), keep_lives=True,
                       engine="numpy")
    np.testing.assert_allclose(a.conditional_pof.values, b.conditional_pof.values, rtol=1e-9)
    np.testing.assert_array_equal(a.fail.values, b.fail.values)
    np.testing.assert_array_equal(a.n_repairs.values, b.n_repairs.values)
    c = simulate_lives(cfg, 20_000, rng=np.random.default_rng(1))
    d = simulate_lives(cfg, 20_000, rng=np.random.default_rng(1))
    np.testing.assert_array_equal(c.pof.values, d.pof.values)
    assert a.sizes["life"] == 20_000


@dataclass(frozen=True)
class ConstantModel:
    """A user model through the protocol: flutter speed v0 whatever the damage."""

    time_segments: int = 1

    def __call__(self, state: DamageState) -> np.ndarray:
        return state.v0[state.life]


def test_user_model_through_protocol() -> None:
    ds = simulate_lives(LifeConfig(margin=1.1), 2000, model=ConstantModel(), rng=0)
    assert float(ds.pof.sel(estimator="conditional")) == pytest.approx(
        float(FLAPS_RETRACTED.sf(1.1)), rel=1e-12)


@pytest.mark.parametrize("kwargs,match", [
    ({"estimator": "fast"}, "estimator"),
    ({"engine": "cuda"}, "engine"),
    ({"engine": "numba", "model": ConstantModel()}, "only RuleOfMixturesModel"),
    ({"workers": 0}, "workers"),
    ({"n_lives": 0}, "n_lives"),
    ({"model": lambda s: s.v0}, "time_segments"),
    ({"rng": "seed"}, "rng"),
    ({"importance": (2.0, 1.0)}, "ImportanceSampling"),
])
def test_bad_simulate_input(kwargs, match) -> None:
    args = {"n_lives": 10, **kwargs}
    with pytest.raises(InputError, match=match):
        simulate_lives(LifeConfig(), **args)


@pytest.mark.parametrize("kwargs,match", [
    ({"life_hours": 0.0}, "life_hours"),
    ({"skin_area": -1.0}, "skin_area"),
    ({"damage_types": ()}, "at least one damage type"),
    ({"size_multiplier": 0.0}, "size_multiplier"),
    ({"element_width": (300.0, -1.0)}, "element_width"),
    ({"margin": -1.0}, "margin"),
    ({"inspections": (Inspection("v", PODCurve(10, 0.3), interval=2.0),
                      Inspection("v", PODCurve(10, 0.3), interval=3.0))}, "unique"),
])
def test_bad_config(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        LifeConfig(**kwargs)


@pytest.mark.parametrize("kwargs,match", [({"rate_factor": 0.0}, "rate_factor"),
                                          ({"size_factor": -2.0}, "size_factor")])
def test_bad_importance(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        ImportanceSampling(**kwargs)


def test_flutter_speed_importance_sampling_unbiased() -> None:
    # no damage, no damping: the life POF is [E9] over X ~ N(1, 0.03) at m = 1.2 (exact by
    # quadrature); sampling X from a wider, left-shifted proposal with weights f/g must
    # reproduce it within its standard error, far more precisely than sampling X itself
    x = Normal(1.0, 0.03)
    cfg = LifeConfig(damage_types=NO_DAMAGE, flutter_speed=x, margin=1.2)
    model = RuleOfMixturesModel(damping_growth=1.0)
    exact = pof_quadrature(x, FLAPS_RETRACTED, 1.2).value
    a = simulate_lives(cfg, 100_000, model=model, rng=41, estimator="conditional")
    b = simulate_lives(cfg, 100_000, model=model, rng=42, estimator="conditional",
                       importance=ImportanceSampling(flutter_speed=Normal(0.95, 0.05)))
    pb, sb = float(b.pof[0]), float(b.pof_se[0])
    assert abs(pb - exact) < 4 * sb
    assert sb / pb < 0.05
    assert sb < 0.2 * float(a.pof_se[0])


def test_flutter_speed_importance_needs_density() -> None:
    with pytest.raises(InputError, match="density"):
        ImportanceSampling(flutter_speed=0.5)
    with pytest.raises(InputError, match=r"needs cfg\.flutter_speed"):
        simulate_lives(LifeConfig(), 10, importance=ImportanceSampling(
            flutter_speed=Normal(1.0, 0.1)))


def test_latent_detectability_fraction() -> None:
    # latent model: a damage is detectable with POD(size); sizes fixed at 40 mm (scale
    # 1e-9 mm; POD acts on the physical size, not the doubled one); per_inspection = 1
    # every 7000 FH: repaired fraction POD(40) * 56000/60000, with
    # POD(40) = Phi(ln(40/50)/0.5) = Phi(-0.44629) = 0.32769
    curve = PODCurve(50.0, 0.5, "probit")
    cfg = LifeConfig(damage_types=(DamageType("hole", 1e-5, 40.0, 1e-9),),
                     inspections=(Inspection("gvi", curve, interval=7000.0,
                                             per_inspection=1.0),))
    n = 20000
    ds = simulate_lives(cfg, n, rng=6, estimator="conditional")
    p = float(curve(40.0)) * 56000 / 60000
    assert float(curve(40.0)) == pytest.approx(0.32769, abs=1e-5)
    frac = float(ds.repairs[0] / ds.damages[0])
    assert frac == pytest.approx(p, abs=4 * math.sqrt(p * (1 - p) / (n * 7.2)))


@pytest.mark.parametrize("q", [0.0, -0.5, 1.5, float("nan")])
def test_bad_per_inspection(q) -> None:
    with pytest.raises(InputError, match="per_inspection"):
        Inspection("v", PODCurve(10.0, 0.3), interval=2.0, per_inspection=q)
