"""The damage surrogate of V_damaged / V_undamaged (issue 23): fit, artifact, pairing."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from sklearn.base import clone

from flutterrisk.errors import InputError
from flutterrisk.surrogates.artifact import load_surrogate, save_surrogate
from flutterrisk.surrogates.damage import (
    FEATURES,
    DamageRatioGP,
    ElementSensitivities,
    ZoneFrame,
    combine_ratios,
    paired_ratios,
    q2_score,
)
from flutterrisk.uncertainty.damage import DamageZone


def _data(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = np.column_stack([rng.integers(1, 4, n), rng.random(n), rng.random(n),
                         0.99 * rng.random(n), rng.random(n)])
    # zone 2 five times as sensitive as the others; noise SD 2e-4 (structural scatter)
    y = (1 - 0.01 * X[:, 3] * np.where(X[:, 0] == 2, 5.0, 1.0) * (1 - 0.5 * X[:, 1])
         - 0.003 * X[:, 4] + rng.normal(0, 2e-4, n))
    return X, y


def test_fit_recovers_a_known_effect(tmp_path) -> None:
    X, y = _data(250, 0)
    Xt, yt = _data(200, 1)
    m = DamageRatioGP(n_zones=3).fit(X, y)
    # signal variance ~ (0.05 * 0.3)^2 against noise 2e-4: Q^2 ceiling ~0.999
    assert q2_score(yt, m.predict(Xt)) > 0.98
    # the white-noise term estimates the scatter (2e-4) within a factor 2
    assert 1e-4 < m.noise_sd_ < 4e-4
    mu, sd = m.predict(Xt[:5], return_std=True)
    assert mu.shape == sd.shape == (5,) and np.all(sd >= 0)
    assert clone(m).get_params() == m.get_params()
    # through the artifact (allow-listed types) and back, bit for bit
    folder = save_surrogate(m, tmp_path / "dmg", feature_names=list(FEATURES), X_train=X,
                            training_store_sha256=None, deck_sha256=None, metrics={},
                            extra={"kind": "damage_ratio"})
    art = load_surrogate(folder)
    np.testing.assert_array_equal(art.model.predict(Xt), m.predict(Xt))


def test_bad_input() -> None:
    X, y = _data(20, 2)
    with pytest.raises(InputError, match=r"zone index 4 outside 1\.\.3"):
        DamageRatioGP(n_zones=3).fit(np.vstack([X, [4, 0, 0, 0, 0]]), np.append(y, 1.0))
    with pytest.raises(InputError, match="must be > 0"):
        DamageRatioGP(n_zones=3).fit(X, -y)
    with pytest.raises(InputError, match="5 columns"):
        DamageRatioGP(n_zones=3).fit(X[:, :4], y)


def test_combination_rules_closed_forms() -> None:
    r = [0.99, 0.98]
    assert combine_ratios(r, "product") == pytest.approx(0.9702)
    assert combine_ratios(r, "min") == 0.98
    # loss_sum: sqrt(1 - (1 - 0.99^2) - (1 - 0.98^2))
    assert combine_ratios(r, "loss_sum") == pytest.approx(np.sqrt(0.99**2 + 0.98**2 - 1))
    with pytest.raises(InputError, match="combination rule"):
        combine_ratios(r, "mean")


def _store(speeds, seed=1, damage="none") -> xr.Dataset:
    return xr.Dataset({"flutter_speed": ("run", np.asarray(speeds, float))},
                      coords={"run": np.arange(len(speeds))},
                      attrs={"seed": seed, "deck_sha256": "x", "field_settings": "{}",
                             "damage": damage})


def test_pairing() -> None:
    u = _store([100.0, 200.0, np.nan, 50.0])
    d = _store([99.0, 202.0, 1.0], damage="zone=all,size=10mm")
    runs, r = paired_ratios(d, u)
    assert runs.tolist() == [0, 1] and r == pytest.approx([0.99, 1.01])
    with pytest.raises(InputError, match="not paired: seed"):
        paired_ratios(_store([1.0], seed=2, damage="zone=all,size=1mm"), u)
    with pytest.raises(InputError, match="damage 'none'"):
        paired_ratios(d, d)


def test_zone_frame_coordinates() -> None:
    # a swept strip: 3 stations z = 0, 1, 2, two elements each at x = z/2 and z/2 + 1
    c = [(z / 2 + dx, 0.0, float(z)) for z in range(3) for dx in (0.0, 1.0)]
    zone = DamageZone("s", "", tuple(range(6)), tuple([0.3, 0.5] * 3), (1.0,) * 6, tuple(c))
    f = ZoneFrame.from_zone(zone)
    assert f.span([0.0, 1.0, 2.0]).tolist() == [0.0, 0.5, 1.0]
    # chordwise: 0 at the leading element line, 1 at the trailing one, at every station
    np.testing.assert_allclose(f.chord([0.5, 1.5, 1.0], [0.5, 0.5, 0.5]), [0.0, 1.0, 0.5])
    assert f.element_width(0.5) == pytest.approx(0.4)
    assert ZoneFrame.from_dict(f.to_dict()) == f


# ----------------------------------------------------------- physical inputs (issue 23)
def _sens(n_per_zone: int = 6, seed: int = 3) -> ElementSensitivities:
    """Synthetic element sensitivities: 3 zones, a row of stations each, 2 classes."""
    rng = np.random.default_rng(seed)
    n = 3 * n_per_zone
    z = np.repeat([1, 2, 3], n_per_zone)
    span = np.tile(np.linspace(0.0, 1.0, n_per_zone), 3)
    return ElementSensitivities(
        np.arange(100, 100 + n), z, span, np.full(n, 0.5), ("a", "b"), np.array([2.0, 1.9]),
        -0.05 * rng.random((n, 2)), -0.01 * rng.random((n, 2)), rng.random((n, 2)) / n,
        np.ones(2))


def test_lookup_interpolates_between_elements_and_shares_ties() -> None:
    es = _sens()
    w = es.lookup([1, 2, 2], [0.2, 0.39, 1.0], [0.5, 0.5, 0.5])
    assert w.shape == (3, 18) and np.allclose(w.sum(axis=1), 1.0)
    # at a centroid: that element alone (stations 0, 0.2, ..., 1 of one column)
    assert w[0].tolist() == [0.0] + [1.0] + [0.0] * 16
    # between two: linear along the span, 0.39 = 0.05 of station 0.2 + 0.95 of 0.4
    np.testing.assert_allclose(w[1, [7, 8]], [0.05, 0.95], rtol=1e-12)
    assert w[2, 11] == 1.0
    # a 2-D zone: inside a Delaunay triangle, the barycentric weights of its corners
    sq = ElementSensitivities(np.arange(4), np.ones(4, int), np.array([0.0, 1, 0, 1]),
                              np.array([0.0, 0, 1, 1]), ("a",), np.ones(1),
                              np.array([[0.0], [1.0], [2.0], [3.0]]), np.zeros((4, 1)),
                              np.zeros((4, 1)), np.ones(1))
    # a bilinear field is linear on either triangle of the square: 0.25 + 2 * 0.5
    assert (sq.lookup([1], [0.25], [0.5]) @ sq.loss)[0, 0] == pytest.approx(1.25,
                                                                            rel=1e-12)
    # outside the centroids' hull: the nearest
    assert sq.lookup([1], [1.2], [1.1])[0].tolist() == [0.0, 0.0, 0.0, 1.0]
    twin = ElementSensitivities(np.array([1, 2]), np.array([1, 1]), np.zeros(2),
                                np.zeros(2), ("a",), np.ones(1), np.array([[-1.0], [-3.0]]),
                                np.zeros((2, 1)), np.zeros((2, 1)), np.ones(1))
    # two elements at the same (span, chord), e.g. the left and right box skin: averaged
    assert twin.first_order(twin.lookup([1], [0.2], [0.1]), [0.5], [0.0])[0, 0] == -1.0
    # first order: loss * dlnV/dloss + mass * dlnV/dm; the ratio: lowest class after/before
    w0 = es.lookup([3], [1.0], [0.5])
    d = es.first_order(w0, [0.4], [0.2])[0]
    np.testing.assert_allclose(d, 0.4 * es.loss[17] + 0.2 * es.mass[17], rtol=1e-14)
    assert es.predicted_ratio(w0, [0.4], [0.2])[0] == pytest.approx(
        min(2.0 * (1 + d[0]), 1.9 * (1 + d[1])) / 1.9, rel=1e-14)
    assert ElementSensitivities.from_dict(es.to_dict()).to_dict() == es.to_dict()
    with pytest.raises(InputError, match="loss needs shape"):
        ElementSensitivities.from_dict({**es.to_dict(), "loss": [[0.0]]})


def test_fit_with_the_physical_input(tmp_path) -> None:
    es = _sens()
    rng = np.random.default_rng(4)

    def data(n: int) -> tuple[np.ndarray, np.ndarray]:
        z = rng.integers(1, 4, n)
        j = rng.integers(0, 6, n)
        X = np.column_stack([z, j / 5.0, np.full(n, 0.5), 0.99 * rng.random(n),
                             np.where(rng.random(n) < 0.3, rng.random(n), 0.0)])
        # the truth is the first-order prediction of the lowest class, plus scatter
        r = es.predicted_ratio(es.lookup(X[:, 0], X[:, 1], X[:, 2]), X[:, 3], X[:, 4])
        return X, r + rng.normal(0.0, 2e-4, n)

    X, y = data(200)
    Xt, yt = data(200)
    ins = (*FEATURES, "first_order")
    with pytest.raises(InputError, match="need the element sensitivities"):
        DamageRatioGP(n_zones=3, inputs=ins).fit(X, y)
    with pytest.raises(InputError, match="inputs must be distinct names"):
        DamageRatioGP(n_zones=3, inputs=("zone", "stiffness")).fit(X, y)
    m = DamageRatioGP(n_zones=3, inputs=ins).fit(X, y, sensitivities=es.to_dict())
    g = DamageRatioGP(n_zones=3).fit(X, y)
    # the per-station response (6 independent stations per zone) is what the first-order
    # input carries: held out, it explains it; the geometric inputs alone much less
    q_phys, q_geo = q2_score(yt, m.predict(Xt)), q2_score(yt, g.predict(Xt))
    assert q_phys > 0.95 and q_phys > q_geo
    # the first-order prior mean: the GP then models only the scatter around the physics
    pm = DamageRatioGP(n_zones=3, inputs=ins, mean="first_order").fit(X, y, sensitivities=es)
    assert q2_score(yt, pm.predict(Xt)) > 0.98
    with pytest.raises(InputError, match="mean must be"):
        DamageRatioGP(n_zones=3, mean="linear").fit(X, y, sensitivities=es)
    folder = save_surrogate(m, tmp_path / "dmg", feature_names=list(FEATURES), X_train=X,
                            training_store_sha256=None, deck_sha256=None, metrics={},
                            extra={"kind": "damage_ratio"})
    np.testing.assert_array_equal(load_surrogate(folder).model.predict(Xt), m.predict(Xt))


@pytest.mark.slow
def test_element_sensitivities_against_re_solves() -> None:
    """S_e on the shipped deck against central differences of re-solves.

    Two references, for the rudder-spar web element with the largest torsion-rudder
    sensitivity and one fin-box skin element:

    - the same modal problem (the nominal modes, ``K_hh + h dK_e``) solved by the
      matched-point search: what the analytic derivative differentiates. Central
      differences at h = 0.05 differ from it by 0.005-0.93 % (measured 2026-12-24). The
      O(h^2) term is < 0.05 % here (full-chain differences at h 0.1 and 0.2 differ by
      0.6 %, times (0.05^2 / (0.2^2 - 0.1^2))); the rest is the matched-point conversion
      (``eas_factor``, a linearisation through a density difference of the neutral
      point), not resolved further: tolerance 2 %;
    - the full chain (modes recomputed, element moduli times 1 -+ h): the fixed mode
      shapes leave out the shapes' change, measured 10 % on this entry (2-55 % over
      the dominant entries of 5 elements, docs/results/damage_campaign/README.md), so
      this checks sign and size (within 25 %).
    """
    import dataclasses
    import json
    from pathlib import Path

    from flutterrisk.flutter.sensitivity import _perturbed
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.surrogates.damage import element_sensitivities
    from flutterrisk.uncertainty.damage import Damage, read_damage_zones
    from flutterrisk.uncertainty.variants import build_variant
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
    from flutterrisk.virtual_tests.matched import matched_search

    root = Path(__file__).resolve().parents[2]
    deck = root / "models" / "tail" / "tail2.bdf"
    side = json.loads(deck.with_name("tail2_panels.json").read_text())
    zones = read_damage_zones(side, read_deck(deck))
    frames = [ZoneFrame.from_zone(z) for z in zones.values()]
    pick = {"fin_box_skins": 205, "rudder_spar": 1389}  # largest |S| of their zone

    def only(z, e):
        i = z.elements.index(e) if e in z.elements else 0
        return dataclasses.replace(z, elements=(z.elements[i],), widths=(z.widths[i],),
                                   areas=(z.areas[i],), centroids=(z.centroids[i],))

    sub = {n: only(z, pick.get(n, z.elements[0])) for n, z in zones.items()}
    ev = TailEvaluator(deck, damage="none", seed=0, n_freq=10)
    es = element_sensitivities(ev, sub, frames)
    assert es.classes == ("bending_torsion", "torsion_rudder")
    fm = ev.field_model
    fs = fm.field_from_features(np.zeros(fm.n_features))
    ch = ev.chain()
    ms = ev.matched_settings()
    fe, modes = ev.variant_modes(build_variant(ch.deck, fs, fm))
    mp = ev.matched_problem(ch, modes)
    prob = mp["problem"]
    phi = np.asarray(mp["modes"].shapes)
    k0, _ = fe.assemble_g()

    def matched(p):
        r = matched_search(p, ms["mach"], mp["classify"], mp["classes"], ms["v_min_eas"],
                           ms["v_max_eas"], sigma_start=ms["sigma_start"], eas_tol=1e-7)
        return np.array([r.by_class[c].eas for c in es.classes])

    v0 = matched(prob)
    # the chain's search (default tolerance) against this tight one: measured 5.5e-4
    np.testing.assert_allclose(v0, es.eas, rtol=1e-3)
    for name, e in pick.items():
        row = int(np.flatnonzero(es.elements == e)[0])
        z = zones[name]
        w = z.widths[z.elements.index(e)]
        dmg = Damage(e, w, "hole", w, repaired=True, restored_fraction=0.49 / 0.99)
        kd, _ = ev.variant_fe(build_variant(ch.deck, fs, fm, dmg)).assemble_g()
        dk = phi.T @ ((kd - k0) @ phi) / (1.0 - dmg.stiffness_factor)
        h = 0.05
        fd = [(matched(dataclasses.replace(prob, model=_perturbed(prob.model, 0 * dk, dk,
                                                                  0 * dk, h)))
               - matched(dataclasses.replace(prob, model=_perturbed(prob.model, 0 * dk, dk,
                                                                    0 * dk, -h))))
              / (2 * h) / v0]
        # see the docstring: measured 0.005-0.93 %; atol for the 1e-7 m/s search
        np.testing.assert_allclose(fd[0], es.loss[row], rtol=0.02, atol=1e-6)
    # the full chain on the rudder-spar element: sign and size of the dominant entry
    row = int(np.flatnonzero(es.elements == 1389)[0])

    @dataclasses.dataclass(frozen=True)
    class Scaled:  # element moduli times a factor (> 1 too), no mass
        element: int
        stiffness_factor: float
        mass_added: float = 0.0

    def chain(f):
        r = ev.evaluate_variant(-1, np.zeros(fm.n_features),
                                build_variant(ch.deck, fs, fm, [Scaled(1389, f)]))
        return r.class_flutter_speed["torsion_rudder"]

    h = 0.1
    full = (chain(1 - h) - chain(1 + h)) / (2 * h) / v0[1]
    assert full == pytest.approx(es.loss[row, 1], rel=0.25)
