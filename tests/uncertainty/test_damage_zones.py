"""Damage zones, one residual stiffness per type, zoned (multi-)damage, repairs (issue 23)."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.uncertainty.damage import (
    LEGACY_ZONE,
    RESIDUAL_STIFFNESS,
    STIFFNESS_FLOOR,
    Damage,
    ZonedDamageModel,
    element_width_x,
    parse_damage_option,
    polygon_area,
    read_damage_zones,
)
from flutterrisk.uncertainty.variants import build_variant

ROOT = Path(__file__).resolve().parents[2]
DECK = ROOT / "models" / "tail" / "tail2.bdf"
SIDE = ROOT / "models" / "tail" / "tail2_panels.json"


@pytest.fixture(scope="module")
def tail2():
    from flutterrisk.io.nastran import read_deck

    return read_deck(DECK), json.loads(SIDE.read_text())


@pytest.mark.parametrize("kind", ["hole", "delamination"])
@pytest.mark.parametrize("q", [0.0, 0.3, 1.0])
def test_one_residual_stiffness_per_type(kind, q) -> None:
    # [E12] on the mean of tension and compression is linear in q = W_D/W:
    # 1 - q (1 - k) with k = (0 + 0)/2 = 0 (hole), (0.9 + 0.4)/2 = 0.65 (delamination),
    # at least STIFFNESS_FLOOR = 0.01 (a hole as wide as its element)
    assert RESIDUAL_STIFFNESS == {"hole": 0.0, "delamination": 0.65}
    d = Damage(1, q * 0.3, kind, 0.3)
    want = max(1 - q * (1 - RESIDUAL_STIFFNESS[kind]), STIFFNESS_FLOOR)
    assert d.stiffness_factor == pytest.approx(want, rel=1e-14)


def test_life_model_reads_the_same_residual_stiffness() -> None:
    from flutterrisk.life.model import default_damage_types

    k = {t.name: t.residual_stiffness for t in default_damage_types()}
    assert k == RESIDUAL_STIFFNESS


def test_element_width_closed_forms() -> None:
    # rectangle 0.4 (x) by 0.2 (z) in the x-z plane: width along x 0.4, area 0.08
    r = np.array([[0, 0, 0], [0.4, 0, 0], [0.4, 0, 0.2], [0, 0, 0.2]], float)
    assert element_width_x(r) == pytest.approx(0.4, rel=1e-14)
    assert polygon_area(r) == pytest.approx(0.08, rel=1e-14)
    # parallelogram sheared by 0.1 in x: the chord through the centroid is still 0.4
    p = r + np.array([[0, 0, 0], [0, 0, 0], [0.1, 0, 0], [0.1, 0, 0]])
    assert element_width_x(p) == pytest.approx(0.4, rel=1e-14)
    # right triangle legs 0.3 (x), 0.2 (z): the line through the centroid (z = 0.2/3)
    # cuts it on a chord 0.3 (1 - 1/3) = 0.2
    t = np.array([[0, 0, 0], [0.3, 0, 0], [0, 0, 0.2]], float)
    assert element_width_x(t) == pytest.approx(0.2, rel=1e-12)
    with pytest.raises(InputError, match="normal to the x axis"):
        element_width_x(np.array([[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1]], float))


def test_tail2_zones(tail2) -> None:
    deck, side = tail2
    zones = read_damage_zones(side, deck)
    assert list(zones) == ["fin_box_skins", "leading_edge", "rudder_skins", "rudder_spar",
                           "fittings"]
    els = [e for z in zones.values() for e in z.elements]
    assert len(els) == len(set(els)), "zones must be disjoint (rates follow area)"
    # the mesh widths are the generator's (side file's old damage_zone, 6 decimals from
    # full-precision grids; the deck's grids are written to 8-character reals:
    # ~1e-6 m differences)
    old = dict(zip(side["damage_zone"]["elements"], side["damage_zone"]["width"]))
    z = zones["fin_box_skins"]
    assert set(z.elements) == set(old)
    assert max(abs(old[e] - w) for e, w in zip(z.elements, z.widths)) < 5e-6
    # METHOD.md sec. 7: box-skin elements 250-450 mm wide
    assert 0.25 < min(z.widths) and max(z.widths) < 0.45
    # legacy key alone: one zone named fin_box_skins with the same elements
    legacy = {k: v for k, v in side.items() if k != "damage_zones"}
    lz = read_damage_zones(legacy, deck)
    assert list(lz) == [LEGACY_ZONE] and lz[LEGACY_ZONE].elements == z.elements


def test_zone_errors(tail2) -> None:
    deck, _ = tail2
    bar = next(iter(deck.elements["CBAR"]))
    with pytest.raises(InputError, match="is a CBAR"):
        read_damage_zones({"damage_zones": {"x": {"elements": [bar]}}}, deck)
    with pytest.raises(InputError, match="not in the deck"):
        read_damage_zones({"damage_zones": {"x": {"elements": [99999999]}}}, deck)
    with pytest.raises(InputError, match="lists no damage zones"):
        read_damage_zones({}, deck)


def test_zoned_sampling(tail2) -> None:
    deck, side = tail2
    zones = tuple(read_damage_zones(side, deck).values())
    dm = ZonedDamageModel(zones, (0.01, 0.4), count=(2, 5), repair_probability=0.3,
                          restored_fraction=(0.5, 1.0), added_mass=(0.1, 1.0),
                          weights="equal")
    rng = np.random.default_rng(5)
    draws = [dm.sample(rng) for _ in range(2000)]
    again = [dm.sample(np.random.default_rng(5)) for _ in range(1)]
    assert again[0] == draws[0]
    n = np.array([len(d) for d in draws])
    assert n.min() == 2 and n.max() == 5
    flat = [x for d in draws for x in d]
    # equal zone weights: each zone ~ Binomial(N, 1/5); 5-sigma band
    cnt = np.array([sum(x.zone == z.name for x in flat) for z in zones])
    N = len(flat)
    assert np.all(np.abs(cnt - N / 5) < 5 * np.sqrt(N * 0.2 * 0.8))
    assert all(x.size <= x.width and 0.01 <= x.size <= 0.4 for x in flat)
    rep = np.array([x.repaired for x in flat])
    assert abs(rep.mean() - 0.3) < 5 * np.sqrt(0.21 / N)
    m = np.array([x.mass_added for x in flat])
    assert np.all(m[~rep] == 0) and m[rep].min() >= 0.1 and m[rep].max() <= 1.0
    feats = dm.features(draws[0], {})
    assert len(feats) == len(dm.feature_names()) == 1 + 5 * 11
    assert feats[0] == len(draws[0])
    # area weights: zone probabilities are the zone areas over the total
    da = dataclasses.replace(dm, weights="area")
    a = np.array([z.area for z in zones])
    assert da.zone_probabilities() == pytest.approx(a / a.sum())


def test_variant_with_two_damages_on_a_web_and_a_skin(tail2) -> None:
    deck, side = tail2
    zones = read_damage_zones(side, deck)
    web = zones["rudder_spar"]
    skin = zones["rudder_skins"]
    dw = Damage(web.elements[3], 0.5 * web.widths[3], "hole", web.widths[3], True, 0.5,
                0.4, "rudder_spar")
    ds = Damage(skin.elements[0], 0.1, "delamination", skin.widths[0], zone="rudder_skins")
    var = build_variant(deck, damage=(dw, ds))
    assert var.damage == (dw, ds)
    # web: factor 1 - 0.5 (1 - 0) = 0.5, repaired 0.5 + 0.5 (1 - 0.5) = 0.75 on MAT1 E, G;
    # repair mass 0.4 kg as PSHEAR NSM = 0.4 / element area
    wel = deck.elements["CSHEAR"][dw.element]
    p0 = deck.properties[wel.pid]
    m0 = deck.materials[p0.mid]
    m1 = var.materials[p0.mid]
    assert m1.e == pytest.approx(0.75 * m0.e) and m1.g == pytest.approx(0.75 * m0.g)
    area = web.areas[3]
    assert var.properties[wel.pid].nsm == pytest.approx(p0.nsm + 0.4 / area)
    sel = deck.elements["CQUAD4"].get(ds.element) or deck.elements["CTRIA3"][ds.element]
    ps = deck.properties[sel.pid]
    f = 1 - 0.1 / skin.widths[0] * (1 - 0.65)
    assert var.materials[ps.mid1].e1 == pytest.approx(f * deck.materials[ps.mid1].e1)


@pytest.mark.parametrize(
    ("text", "want"),
    [("zone=all,size=10-400mm,count=2-5,p_repair=0.3,repair=0.5-1,mass=0.1-1,weights=equal",
      {"zones": "all", "size": (0.01, 0.4), "count": (2, 5), "repair_probability": 0.3,
       "restored_fraction": (0.5, 1.0), "added_mass": (0.1, 1.0), "weights": "equal",
       "zoned": True}),
     ("zone=rudder_skins+fittings,size=150mm,type=hole",
      {"zones": ("rudder_skins", "fittings"), "size": 0.15, "kinds": ("hole",),
       "zoned": True}),
     ("size=150mm", {"size": 0.15})],
)
def test_parse_zoned(text, want) -> None:
    assert parse_damage_option(text) == want


@pytest.mark.parametrize(
    ("text", "match"),
    [("size=150mm,count=7", "count must be whole numbers in 1..5"),
     ("size=400-10mm", "low end is above"),
     ("size=150mm,repair=0.5-1.5", "restored fraction is at most 1"),
     ("size=150mm,p_repair=2", "p_repair must be in"),
     ("size=150mm,zone=0.3,count=2", "zone=FRACTION"),
     ("size=150mm,weights=big", "weights must be area or equal")],
)
def test_parse_zoned_errors(text, match) -> None:
    with pytest.raises(InputError, match=match):
        parse_damage_option(text)
