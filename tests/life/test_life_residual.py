"""Residual flutter speed from a surrogate / the direct chain (life/residual.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from flutterrisk.errors import InputError
from flutterrisk.life._reference import build_state, detection
from flutterrisk.life.model import RuleOfMixturesModel, torsion_influence
from flutterrisk.life.residual import (
    DAMAGE_FEATURE_NAMES,
    DamageFeatureMap,
    FeatureResidualModel,
    cached,
    chain_residual_model,
    surrogate_residual_model,
)
from flutterrisk.life.simulate import LifeConfig, sample_primitives, simulate_lives

NAMES = ("field.xi0", *DAMAGE_FEATURE_NAMES)
COL = {n: i for i, n in enumerate(NAMES)}
ROM = RuleOfMixturesModel()  # sensitivity 0.2, 0.005/kg, damping 1.25 x, 0.02


def truth(X: np.ndarray) -> np.ndarray:
    """A 'chain' whose single-damage speed is the rule-of-mixtures model's, x 300.

    [E12] loss ``1 - stiffness_factor`` weighted by the torsion influence of the
    spanwise position (``damage.z`` with the unit span vector), sqrt law, repair mass
    in kg (mass unit 1 kg), plus an (ignored) random-field term.
    """
    X = np.atleast_2d(X)
    loss = (1.0 - X[:, COL["damage.stiffness_factor"]]) * torsion_influence(
        X[:, COL["damage.z"]])
    v = 300.0 * np.sqrt(np.maximum(1.0 - ROM.sensitivity * loss, 0.01)) * (
        1.0 - ROM.mass_sensitivity * X[:, COL["damage.added_mass"]])
    return v * (1.0 + 0.01 * X[:, COL["field.xi0"]])


FMAP = {"mass_unit_kg": 1.0, "length_unit_m": 1e-3}


def _state(cfg: LifeConfig, n: int, seed: int, n_seg: int):
    p = sample_primitives(cfg, n, np.random.default_rng(seed), None, False, n_seg)
    t, prog = detection(p.arrival, p.u_det, p.pod, p.insp_dt, p.insp_pin,
                        p.times, p.times_off, float(p.life))
    return build_state(p, t, prog, n_seg, cfg.type_names)[0]


def test_feature_rows_by_hand() -> None:
    # one damage of each type, second repaired: the rows hold the [E12] stiffness
    # factor, the size in deck units, the location map and the repair mass
    cfg = LifeConfig()
    st = _state(cfg, 400, 1, 1)
    fm = DamageFeatureMap(NAMES, length_unit_m=1.0, mass_unit_kg=1000.0,
                          origin=(1.0, 2.0, 3.0), span=(0.0, 0.5, 2.0), chord=(0.3, 0.0, 0.0),
                          baseline={"field.xi0": 0.7})
    X = fm.rows(st)
    j = st.pair_damage
    k = int(np.argmax(st.pair_repaired))  # a repaired pair
    d = j[k]
    f = 1 - min(st.size[d] / st.width[d], 1) * (1 - st.residual_stiffness[d])
    f = f + st.restored_fraction[d] * (1 - f)
    assert X[k, COL["damage.stiffness_factor"]] == pytest.approx(f, rel=1e-14)
    assert X[k, COL["damage.size"]] == pytest.approx(st.size[d] * 1e-3, rel=1e-14)
    assert X[k, COL["damage.added_mass"]] == pytest.approx(st.added_mass[d] / 1000.0)
    assert X[k, COL["damage.repaired"]] == 1.0 and X[k, COL["field.xi0"]] == 0.7
    np.testing.assert_allclose(X[k, [COL["damage.x"], COL["damage.y"], COL["damage.z"]]],
                               [1.0 + 0.3 * st.y[d], 2.0 + 0.5 * st.x[d],
                                3.0 + 2.0 * st.x[d]], rtol=1e-14)
    hole = np.array(st.type_names)[st.damage_type[j]] == "hole"
    np.testing.assert_array_equal(X[:, COL["damage.hole"]], hole.astype(float))
    u = fm.undamaged()[0]
    assert u[COL["damage.present"]] == 0.0 and u[COL["damage.stiffness_factor"]] == 1.0


def test_exact_chain_reproduces_rule_of_mixtures() -> None:
    # the 'direct chain' above through the feature interface gives, for every life with
    # at most one damage, the same conditional life POF as the numba rule-of-mixtures
    # kernel (same streams: identical damages, detections and intervals); rtol 1e-8:
    # the POF magnifies speed round-off by V / beta ~ 180 (cache keys rounded to 1e-12)
    cfg = LifeConfig(margin=1.15)
    calls = []

    def chain(row):
        calls.append(1)
        return float(truth(row)[0])

    model = chain_residual_model(chain, NAMES, combine="product",
                                 damping_growth=ROM.damping_growth,
                                 damping_sensitivity=ROM.damping_sensitivity, **FMAP)
    assert model.time_segments == ROM.time_segments == 8
    a = simulate_lives(cfg, 3000, model=model, rng=9, estimator="conditional",
                       keep_lives=True)
    n_calls = len(calls)
    b = simulate_lives(cfg, 3000, model=ROM, rng=9, estimator="conditional", keep_lives=True)
    one = a.n_damages.values <= 1
    assert one.sum() > 1000
    np.testing.assert_allclose(a.conditional_pof.values[one], b.conditional_pof.values[one],
                               rtol=1e-8)
    # several damages: the product of single-damage ratios, prod sqrt(1 - l_j) (1 - c m_j),
    # is >= the rule of mixtures' sqrt(1 - sum l_j) (1 - c sum m_j) (equal to first
    # order): every life's POF is at most the kernel's, and strictly less for some
    assert np.all(a.conditional_pof.values <= b.conditional_pof.values * (1 + 1e-8))
    assert np.any(a.conditional_pof.values[~one] < 0.99 * b.conditional_pof.values[~one])
    # loss_sum (default) is the rule of mixtures' superposition: with mass-free repairs
    # every life agrees, several damages included
    from dataclasses import replace

    from flutterrisk.life.model import Repair

    cfg0 = replace(cfg, repair=Repair(0.8, 0.0))
    ls = chain_residual_model(chain, NAMES, damping_growth=ROM.damping_growth,
                              damping_sensitivity=ROM.damping_sensitivity, **FMAP)
    c = simulate_lives(cfg0, 3000, model=ls, rng=9, estimator="conditional", keep_lives=True)
    d = simulate_lives(cfg0, 3000, model=ROM, rng=9, estimator="conditional", keep_lives=True)
    np.testing.assert_allclose(c.conditional_pof.values, d.conditional_pof.values, rtol=1e-8)
    # the cache evaluates each distinct damage row once: at most an unrepaired and a
    # repaired row per damage, plus the undamaged row
    assert n_calls <= 2 * int(a.n_damages.sum()) + 1


def _store(n: int, seed: int) -> xr.Dataset:
    """A synthetic run store: 80 % damaged runs (size 10-400 mm, either type, half
    repaired), one random-field feature, flutter speed from ``truth``."""
    g = np.random.default_rng(seed)
    X = np.zeros((n, len(NAMES)))
    X[:, COL["field.xi0"]] = g.normal(size=n)
    dam = g.random(n) < 0.8
    size = g.uniform(10.0, 400.0, n)
    width = g.uniform(250.0, 450.0, n)
    hole = g.random(n) < 0.5
    k = np.where(hole, 0.0, 0.3)
    f = 1 - np.minimum(size / width, 1) * (1 - k)
    rep = dam & (g.random(n) < 0.5)
    f = np.where(rep, f + 0.8 * (1 - f), f)
    z = g.random(n)
    X[:, COL["damage.present"]] = dam
    X[:, COL["damage.size"]] = np.where(dam, size, 0.0)
    X[:, COL["damage.hole"]] = dam & hole
    X[:, COL["damage.z"]] = np.where(dam, z, 0.0)
    X[:, COL["damage.x"]] = np.where(dam, g.random(n), 0.0)
    X[:, COL["damage.stiffness_factor"]] = np.where(dam, f, 1.0)
    X[:, COL["damage.repaired"]] = rep
    X[:, COL["damage.added_mass"]] = np.where(rep, 0.3, 0.0)
    return xr.Dataset({"features": (("run", "feature"), X),
                       "flutter_speed": ("run", truth(X)),
                       "status": ("run", np.array(["ok"] * n, dtype=object))},
                      coords={"run": np.arange(n), "feature": list(NAMES)})


@pytest.fixture(scope="module")
def gp_model():
    from flutterrisk.surrogates import FlutterGPRegressor
    from flutterrisk.surrogates.data import from_store

    td = from_store(_store(250, 3), features=["field.xi0", "damage.stiffness_factor",
                                              "damage.z", "damage.added_mass"])
    gp = FlutterGPRegressor(reduction=None, random_state=0, out_of_domain="ignore")
    return gp.fit(td.X, td.y), td.feature_names


def test_fitted_surrogate_interval_speeds(gp_model) -> None:
    # a GP fitted on 250 synthetic runs (4 features) predicts the interval flutter speeds
    # of simulated lives to within 0.1 % of the exact model (its measured hold-out error
    # on this smooth target is ~1e-4 relative), and runs the life Monte Carlo end to end
    gp, names = gp_model
    cfg = LifeConfig(margin=1.15)
    st = _state(cfg, 2000, 4, 1)
    sur = surrogate_residual_model(gp, names, **FMAP)
    exact = FeatureResidualModel(truth, DamageFeatureMap(NAMES, **FMAP))
    v_s, v_e = sur(st), exact(st)
    rel = np.abs(v_s / v_e - 1)
    assert rel.max() < 1e-3, rel.max()
    assert np.all(v_e[st.pair_interval] < st.v0[st.life[st.pair_interval]] * 1.001)
    ds = simulate_lives(cfg, 4000, model=sur, rng=2, estimator="both")
    ref = simulate_lives(cfg, 4000, model=exact, rng=2, estimator="both")
    # POF ~ exp(-(V - mu)/beta): a speed error e shifts ln POF by ~ V e / beta
    # (beta = 0.0063 V_D), so 1e-3 -> 0.18; allow that
    assert abs(math.log(float(ds.pof[0]) / float(ref.pof[0]))) < 1.15 * 1e-3 / 0.0063


def test_artifact_card_feature_names(gp_model) -> None:
    gp, names = gp_model

    from types import SimpleNamespace

    art = SimpleNamespace(model=gp, card={"feature_names": names})
    m = surrogate_residual_model(art, **FMAP)
    assert m.features.feature_names == tuple(names)
    with pytest.raises(InputError, match="feature_names are needed"):
        surrogate_residual_model(gp)


@pytest.mark.parametrize("kwargs,match", [
    ({"feature_names": ("a", "b")}, "no damage features"),
    ({"feature_names": NAMES, "baseline": {"nope": 1.0}}, "lacks"),
    ({"feature_names": NAMES, "length_unit_m": 0.0}, "length_unit_m"),
    ({"feature_names": NAMES, "span": (1.0, 2.0)}, "3 finite numbers"),
])
def test_bad_feature_map(kwargs, match) -> None:
    with pytest.raises(InputError, match=match):
        DamageFeatureMap(**kwargs)


def test_bad_model_and_speeds() -> None:
    fm = DamageFeatureMap(NAMES)
    with pytest.raises(InputError, match="combine"):
        FeatureResidualModel(truth, fm, combine="mean")
    with pytest.raises(InputError, match="damping_growth"):
        FeatureResidualModel(truth, fm, damping_growth=0.9)
    st = _state(LifeConfig(), 200, 5, 1)
    with pytest.raises(InputError, match="non-positive or non-finite"):
        FeatureResidualModel(lambda X: -np.ones(len(X)), fm)(st)
    with pytest.raises(InputError, match="values for"):
        FeatureResidualModel(lambda X: np.ones(3), fm)(st)


def test_min_combination_and_cache() -> None:
    # "min" keeps the worst single-damage ratio of an interval, "product" multiplies,
    # "loss_sum" adds the losses 1 - r^2
    st = _state(LifeConfig(), 3000, 6, 1)
    fm = DamageFeatureMap(NAMES, **FMAP)
    pm_ = FeatureResidualModel(truth, fm, combine="product")
    mn = FeatureResidualModel(truth, fm, combine="min")
    ls = FeatureResidualModel(truth, fm)
    r = pm_.damage_ratios(st)
    multi = np.bincount(st.pair_interval, minlength=st.n_intervals) >= 2
    assert multi.any()
    i = int(np.argmax(multi))
    sel = st.pair_interval == i
    v0 = st.v0[st.life[i]]
    assert pm_(st)[i] == pytest.approx(v0 * np.prod(r[sel]), rel=1e-12)
    assert mn(st)[i] == pytest.approx(v0 * np.min(r[sel]), rel=1e-12)
    assert ls(st)[i] == pytest.approx(v0 * math.sqrt(1 - np.sum(1 - r[sel] ** 2)), rel=1e-12)
    f = cached(lambda row: float(row.sum()))
    X = np.array([[1.0, 2.0], [1.0, 2.0], [3.0, 4.0]])
    np.testing.assert_array_equal(f(X), [3.0, 3.0, 7.0])
    assert len(f.cache) == 2  # type: ignore[attr-defined]


@pytest.mark.slow
def test_tail_chain_adapter_matches_direct_solve(tmp_path_factory) -> None:
    # the direct-chain adapter turns the store feature row of a known damage (as the
    # sampler writes it, damage_features(dmg, centroid)) back into the same damage and
    # gives the flutter speed of solving that variant directly; the undamaged row gives
    # the nominal (conditional-mean field) speed
    from _scripts import load_tail_generator
    from flutterrisk.life.residual import tail_chain
    from flutterrisk.uncertainty.damage import Damage, damage_features
    from flutterrisk.uncertainty.variants import build_variant
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    out = tmp_path_factory.getbasetemp() / "tail_coarse_shared"
    deck = out / "tail_coarse.bdf"
    if not deck.exists():
        deck, _ = load_tail_generator().generate(out, scale=0.5, name="tail_coarse")
    ev = TailEvaluator(deck, damage="random", seed=3, n_freq=6)
    evaluate = tail_chain(ev)
    ch, fm, dm = ev.chain(), ev.field_model, ev._damage
    nf = len(fm.feature_names)
    zero = np.zeros(nf)
    nominal = ev.evaluate_variant(-1, zero, build_variant(ch.deck, fm.field_from_features(
        zero, None), fm, None)).flutter_speed
    row0 = np.concatenate([zero, list(damage_features(None).values())])
    # the same variant through the same path (evaluate_variant): bit for bit (the run
    # store's promise, docs/DESIGN.md "Tolerances in tests" rule 1)
    assert evaluate(row0) == nominal
    el, w = dm.elements[0], dm.widths[0]
    dmg = Damage(el, 0.8 * w, "delamination", w, True, 0.6, 0.0)
    row = np.concatenate([zero, list(damage_features(dmg, ch.centroids[el]).values())])
    direct = ev.evaluate_variant(-1, row, build_variant(ch.deck, fm.field_from_features(
        zero, None), fm, dmg)).flutter_speed
    # bit for bit too: the restored fraction's round trip through damage.stiffness_factor
    # is scalar IEEE arithmetic (the same on every machine) and gives back this variant
    # exactly (measured 2026-12-24); were it off by an ulp the speeds would differ by the
    # kernel's stop rule, not by round-off
    assert evaluate(row) == direct
    with pytest.raises(InputError, match="no damage zone"):
        tail_chain(TailEvaluator(deck, seed=0))
