"""Tabulated surrogate residual model (life/residual.py TabulatedResidual, numba kernel)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.life._reference import build_state, detection
from flutterrisk.life.model import (
    INSTRUMENTAL_POD,
    VISUAL_POD,
    DamageType,
    Inspection,
    Repair,
    torsion_influence,
)
from flutterrisk.life.residual import (
    DAMAGE_FEATURE_NAMES,
    DamageFeatureMap,
    FeatureResidualModel,
    TabulatedResidual,
    _synthetic_state,
)
from flutterrisk.life.simulate import (
    ImportanceSampling,
    LifeConfig,
    run_kernel,
    run_reference,
    sample_primitives,
    simulate_lives,
)
from flutterrisk.reliability.distributions import Normal

NAMES = ("field.xi0", *DAMAGE_FEATURE_NAMES)
COL = {n: i for i, n in enumerate(NAMES)}
FMAP = {"mass_unit_kg": 1.0, "length_unit_m": 1e-3}


def speed(X: np.ndarray) -> np.ndarray:
    """A closed-form 'surrogate' that sees every damage feature: the [E12] stiffness
    factor weighted by the spanwise torsion influence (``damage.z``), a chordwise term
    (``damage.x``, the chord map), a size term that keeps growing beyond the element
    width (``damage.size``, mm), the hole flag and the repair mass (kg)."""
    X = np.atleast_2d(X)
    loss = (1.0 - X[:, COL["damage.stiffness_factor"]]) * torsion_influence(
        X[:, COL["damage.z"]]) * (1.0 + 0.3 * np.sin(np.pi * X[:, COL["damage.x"]]))
    loss = (loss + 0.05 * np.tanh(X[:, COL["damage.size"]] / 500.0)
            + 0.02 * X[:, COL["damage.hole"]])
    return 300.0 * np.sqrt(np.maximum(1.0 - 0.2 * loss, 0.01)) * (
        1.0 - 0.005 * X[:, COL["damage.added_mass"]])


def _model(**kw) -> FeatureResidualModel:
    return FeatureResidualModel(speed, DamageFeatureMap(NAMES, **FMAP), **kw)


def _state(cfg: LifeConfig, n: int, seed: int, n_seg: int = 1):
    p = sample_primitives(cfg, n, np.random.default_rng(seed), None, False, n_seg)
    t, prog = detection(p.arrival, p.u_det, p.pod, p.insp_dt, p.insp_pin,
                        p.times, p.times_off, float(p.life))
    return build_state(p, t, prog, n_seg, cfg.type_names)[0]


TYPES = (DamageType("hole", 3e-6, 5.0, 20.0, 0.0),
         DamageType("delamination", 8e-6, 5.0, 60.0, 0.5))
CASES = {
    "default-loss-sum-damping": (LifeConfig(), {"damping_growth": 1.25,
                                                "damping_sensitivity": 0.02}),
    "many-damages-product": (
        LifeConfig(damage_types=TYPES, inspections=(
            Inspection("visual", VISUAL_POD, interval=2.0),
            Inspection("instrumental", INSTRUMENTAL_POD, times=(3e3, 9e3, 2e4, 4e4, 7e4)),
        )), {"combine": "product", "damping_growth": 1.3, "damping_sensitivity": 0.05,
             "segments": 5}),
    "no-inspection-min-random-v0": (
        LifeConfig(damage_types=TYPES, inspections=(), flutter_speed=Normal(1.0, 0.03),
                   margin=1.1), {"combine": "min"}),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("plain", [False, True])
def test_tabulated_kernel_matches_reference(name, plain) -> None:
    # the numba kernel's trilinear table reads and interval walk against the NumPy
    # reference (scipy RegularGridInterpolator + the FeatureResidualModel combination)
    # on identical primitives: rounding only, as tests/life/test_life_kernels.py
    cfg, kw = CASES[name]
    tab = TabulatedResidual.from_model(_model(**kw), cfg, size_points=9, x_points=7,
                                       y_points=5, max_size_ratio=2.0, validation_points=0)
    assert tab.ratio.shape == (2, 2, 9 + 4, 7, 5)  # every axis is seen by `speed`
    p = sample_primitives(cfg, 3000, np.random.default_rng(11), ImportanceSampling(2.0, 1.5),
                          plain, tab.time_segments)
    assert p.damage_life.size > 1000
    assert np.any(p.size > 2.0 * p.width)  # the clamped size range is exercised
    k = run_kernel(p, tab, cfg, plain)
    r = run_reference(p, tab, cfg, plain)
    np.testing.assert_allclose(k[0], r[0], rtol=1e-9, atol=0)          # log survival
    np.testing.assert_allclose(k[1], r[1], rtol=1e-9, atol=1e-15)      # time below
    np.testing.assert_array_equal(k[2], r[2])                          # plain indicator
    np.testing.assert_array_equal(k[3], r[3])                          # detection time
    np.testing.assert_array_equal(k[4], r[4])                          # programme


def _second_difference_bound(model: FeatureResidualModel, cfg: LifeConfig,
                             tab: TabulatedResidual) -> float:
    """Linear-interpolation error bound ``sum_k h_k^2 / 8 max |d^2 r / dk^2|`` over the
    table axes (tensor-product interpolation; the maxima by central differences of the
    model on a 4x finer grid)."""
    g = np.random.default_rng(7)
    m = 4000
    t = g.integers(0, len(cfg.damage_types), m)
    rep = g.random(m) < 0.5
    base = {"q": g.uniform(0.0, tab.q_nodes[-1], m), "x": g.random(m), "y": g.random(m)}
    k = np.array([d.residual_stiffness for d in cfg.damage_types])
    total = 0.0
    for ax, nodes in (("q", tab.q_nodes), ("x", tab.x_nodes), ("y", tab.y_nodes)):
        if nodes.size == 1:
            continue
        h = float(np.max(np.diff(nodes)))
        e = h / 4
        vals = []
        for s in (-e, 0.0, e):
            c = dict(base)
            c[ax] = np.clip(base[ax] + s, nodes[0], nodes[-1])
            vals.append(model.damage_ratios(_synthetic_state(t, rep, c["q"], c["x"], c["y"],
                                                             cfg, k)))
        d2 = np.abs(vals[0] - 2 * vals[1] + vals[2]) / (e * e)
        total += h * h / 8 * float(d2.max())
    return total


def test_interpolation_error_against_direct_calls() -> None:
    # random damage states of simulated lives (every damage-interval pair of 3000 default
    # lives): the table's ratio is within the linear-interpolation bound
    # sum h^2/8 max|r''| (x 1.5 for the finite-difference estimate of r'') of the direct
    # call; the error is second order (doubling the nodes divides it by >= 3; 4 in the
    # limit; measured 4.3e-3, 1.4e-3, 2.5e-4) and < 5e-4 at the default resolution;
    # the table's own check, uniform over its whole domain (sizes to 4 W, where the nodes
    # are 6x sparser), reports the larger 1.5e-3
    cfg = LifeConfig()
    model = _model()
    st = _state(cfg, 3000, 4)
    inside = st.size[st.pair_damage] <= 4.0 * st.width[st.pair_damage]
    assert inside.mean() > 0.99 and st.pair_damage.size > 3000
    direct = model.damage_ratios(st)[inside]
    errs = []
    for pts in ((9, 9, 5), (17, 17, 9), (33, 33, 17)):
        tab = TabulatedResidual.from_model(model, cfg, size_points=pts[0], x_points=pts[1],
                                           y_points=pts[2], validation_points=2000)
        err = float(np.max(np.abs(tab.damage_ratios(st)[inside] - direct)))
        assert err <= 1.5 * _second_difference_bound(model, cfg, tab), pts
        assert err <= 1.5 * tab.interpolation_error  # its own check saw errors this big
        errs.append(err)
    assert errs[0] / errs[1] >= 3.0 and errs[1] / errs[2] >= 3.0, errs
    default = TabulatedResidual.from_model(model, cfg)
    assert default.interpolation_error < 2e-3
    assert float(np.max(np.abs(default.damage_ratios(st)[inside] - direct))) < 5e-4


def test_collapsed_axes_and_size_clamp() -> None:
    # a surrogate without damage.size/damage.x: no chordwise axis, sizes only to W
    # (the stiffness factor saturates there: exact), spanwise axis kept (damage.z)
    names = ("field.xi0", "damage.stiffness_factor", "damage.z", "damage.added_mass")
    fm = DamageFeatureMap(names, **FMAP)
    mdl = FeatureResidualModel(lambda X: 300 * np.sqrt(1 - 0.2 * (1 - X[:, 1])
                                                       * torsion_influence(X[:, 2])), fm)
    cfg = LifeConfig()
    tab = TabulatedResidual.from_model(mdl, cfg)
    assert tab.ratio.shape == (2, 2, 33, 33, 1) and tab.q_nodes[-1] == 1.0
    st = _state(cfg, 2000, 3)
    big = st.size[st.pair_damage] > st.width[st.pair_damage]
    assert big.any()
    np.testing.assert_allclose(tab.damage_ratios(st)[big], mdl.damage_ratios(st)[big],
                               atol=tab.interpolation_error * 1.5 + 1e-12)
    # with damage.size a feature, sizes above max_size_ratio W read the last node
    full = TabulatedResidual.from_model(_model(), cfg, max_size_ratio=2.0, validation_points=0)
    k = np.array([d.residual_stiffness for d in cfg.damage_types])
    one = [_synthetic_state(np.array([1]), np.array([False]), np.array([q]), np.array([0.3]),
                            np.array([0.6]), cfg, k) for q in (2.0, 10.0)]
    assert full.damage_ratios(one[0])[0] == full.damage_ratios(one[1])[0]


def test_simulate_lives_with_table() -> None:
    # the table goes through simulate_lives on the numba engine ("auto") and on the NumPy
    # engine with the same result; and its life POF agrees with the direct-call path to
    # the propagated interpolation error: ln POF moves by ~ V dr / beta (beta = 0.0063)
    cfg = LifeConfig(margin=1.15)
    model = _model(damping_growth=1.25, damping_sensitivity=0.02)
    tab = TabulatedResidual.from_model(model, cfg)
    a = simulate_lives(cfg, 20_000, model=tab, rng=3, estimator="both")
    b = simulate_lives(cfg, 20_000, model=tab, rng=3, estimator="both", engine="numpy")
    np.testing.assert_allclose(a.pof.values, b.pof.values, rtol=1e-9)
    np.testing.assert_allclose(a.detections.values, b.detections.values, rtol=1e-12)
    c = simulate_lives(cfg, 20_000, model=model, rng=3, estimator="conditional")
    tol = 1.15 * 1.01 * 1.5 * tab.interpolation_error / 0.0063
    assert abs(math.log(float(a.pof[0]) / float(c.pof[0]))) < tol


def test_from_surrogate_gp() -> None:
    # a fitted GP (4 features, as benchmarks/bench_life.py) tabulated: the table reads
    # the GP's own ratios to the reported interpolation error, < 1e-3
    from flutterrisk.surrogates import FlutterGPRegressor

    names = ["field.xi0", "damage.stiffness_factor", "damage.z", "damage.added_mass"]
    g = np.random.default_rng(3)
    m = 60
    f = np.where(g.random(m) < 0.8, 1 - g.uniform(0, 0.7, m), 1.0)
    X = np.column_stack([g.normal(size=m), f, g.random(m),
                         np.where(g.random(m) < 0.4, 0.3, 0.0)])
    y = 300 * np.sqrt(1 - 0.2 * (1 - X[:, 1]) * torsion_influence(X[:, 2])) * (
        1 - 0.005 * X[:, 3])
    gp = FlutterGPRegressor(reduction=None, random_state=0, out_of_domain="ignore").fit(X, y)
    cfg = LifeConfig()
    tab = TabulatedResidual.from_surrogate(gp, cfg, names, mass_unit_kg=1.0)
    assert tab.ratio.shape == (2, 2, 33, 33, 1)
    assert tab.interpolation_error < 1e-3
    from flutterrisk.life.residual import surrogate_residual_model

    st = _state(cfg, 1000, 8)
    direct = surrogate_residual_model(gp, names, mass_unit_kg=1.0)
    np.testing.assert_allclose(tab(st), direct(st), rtol=1.5 * tab.interpolation_error)


@pytest.mark.parametrize("kwargs,match", [
    ({"size_points": 1}, "size_points must be an integer >= 2"),
    ({"x_points": 2.5}, "x_points must be an integer >= 2"),
    ({"y_points": True}, "y_points must be an integer >= 2"),
    ({"max_size_ratio": 1.0}, "max_size_ratio must be > 1"),
    ({"max_size_ratio": math.nan}, "max_size_ratio"),
    ({"validation_points": -1}, "validation_points"),
])
def test_bad_table_input(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        TabulatedResidual.from_model(_model(), LifeConfig(), **kwargs)


def test_table_config_mismatch_and_engine() -> None:
    cfg = LifeConfig()
    tab = TabulatedResidual.from_model(_model(), cfg, size_points=5, x_points=5, y_points=3,
                                       validation_points=0)
    with pytest.raises(InputError, match="restored fraction"):
        simulate_lives(replace(cfg, repair=Repair(0.5, 2.0)), 100, model=tab, rng=0)
    with pytest.raises(InputError, match="element width"):
        simulate_lives(replace(cfg, element_width=(400.0, 300.0)), 100, model=tab, rng=0)
    with pytest.raises(InputError, match="damage types"):
        simulate_lives(replace(cfg, damage_types=TYPES[:1]), 100, model=tab, rng=0)
    with pytest.raises(InputError, match=r"TabulatedResidual\.from_surrogate"):
        simulate_lives(cfg, 100, model=_model(), rng=0, engine="numba")
    with pytest.raises(InputError, match="FeatureResidualModel"):
        TabulatedResidual.from_model(lambda s: s, cfg)  # type: ignore[arg-type]
    other = tuple(replace(d, residual_stiffness=0.5) for d in cfg.damage_types)
    with pytest.raises(InputError, match="residual stiffness"):
        simulate_lives(replace(cfg, damage_types=other), 100, model=tab, rng=0)
    with pytest.raises(InputError, match="residual stiffness differs"):
        tab(_state(replace(cfg, damage_types=other), 300, 1))
    with pytest.raises(InputError, match="ratio table has shape"):
        replace(tab, ratio=tab.ratio[:, :, :-1])
