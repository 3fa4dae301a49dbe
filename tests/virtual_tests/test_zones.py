"""Damage zones: rules, widths along x from the mesh, the old and the new side-file layout.

Reference numbers: ``0012_flutter.bdf`` (geom.inc) is a flat plate of 3 x 28 CQUAD4 on
PSHELL 1 with grid lines at x = 0, 0.333, 0.667, 1 and y steps of 0.357, so the first
chordwise strip (centroids x = 0.1665) has 28 elements, each 0.333 wide along x, the
middle one 0.334. The
widths of the bundled tail side file were written by ``models/tail/generate_tail.py``
(its own copy of the width rule) from the mesh of ``tail.bdf``.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.io.nastran import read_deck
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator, damage_zone_elements
from flutterrisk.virtual_tests.zones import (
    OLD_ZONE_NAME,
    element_width_x,
    parse_zone_rule,
    read_damage_zones,
    select_zone,
    side_has_damage_zone,
    zone_widths,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def deck0012(nastran_dir: Path):  # type: ignore[no-untyped-def]
    return read_deck(nastran_dir / "two_mode_flutter" / "0012_flutter.bdf")


def test_rules_select_shells(deck0012) -> None:  # type: ignore[no-untyped-def]
    name, rule = parse_zone_rule("le=box:-1,-1,-1,0.34,10,1")
    els = select_zone(deck0012, name, rule)
    assert name == "le" and len(els) == 28
    np.testing.assert_allclose(zone_widths(deck0012, els), 0.333, rtol=1e-12)
    # terms joined by ';' must all hold: PSHELL 1 and the root row (y <= 1: 3 strips)
    _, rule = parse_zone_rule("root=pid:1;box:-1,-1,-1,2,1,1")
    assert select_zone(deck0012, "root", rule) == [1, 2, 3, 29, 30, 31, 57, 58, 59]
    _, rule = parse_zone_rule("some=elements:1-3,84")
    assert select_zone(deck0012, "some", rule) == [1, 2, 3, 84]


def test_width_of_an_inclined_element() -> None:
    """A unit square in the plane z = x: the x axis projected on it is (1, 0, 1)/sqrt 2,
    the chord through the centroid in that direction sqrt(2) long."""
    xyz = np.array([[0, 0, 0], [1, 0, 1], [1, 1, 1], [0, 1, 0]], dtype=float)
    assert element_width_x(xyz) == pytest.approx(np.sqrt(2.0), rel=1e-14)
    tri = np.array([[0, 0, 0], [2, 0, 0], [0, 1, 0]], dtype=float)  # chord at y = 1/3
    assert element_width_x(tri) == pytest.approx(4.0 / 3.0, rel=1e-14)
    with pytest.raises(InputError, match="normal to the x axis"):
        element_width_x(np.array([[0, 0, 0], [0, 1, 0], [0, 1, 1], [0, 0, 1]], dtype=float))


def test_widths_match_the_tail_generator() -> None:
    """The package's width rule on tail.bdf's mesh gives the widths the generator wrote."""
    side = json.loads((ROOT / "models" / "tail" / "tail_panels.json").read_text())
    dz = side["damage_zone"]
    got = zone_widths(read_deck(ROOT / "models" / "tail" / "tail.bdf"), dz["elements"])
    # the generator measured its unrounded grids; tail.bdf's GRIDs are 8-character reals
    # (x, y, z up to ~2 m: rounded to 5e-7) and the side file's widths to 1e-6: the two
    # chord ends' rounding plus the width's, 1.5e-6 at most
    np.testing.assert_allclose(got, dz["width"], rtol=0, atol=1.5e-6)


@pytest.mark.parametrize("text, msg", [
    ("skins", "expected NAME=RULE"),
    ("a b=pid:1", "letters, digits"),
    ("s=pid", "is not KEY:VALUES"),
    ("s=pid:1,x", "cannot read 'x'"),
    ("s=pid:5-2", "runs backwards"),
    ("s=box:0,0,0,1", "box needs 6 numbers"),
    ("s=colour:red", "unknown term 'colour'"),
])
def test_rule_errors_one_line(text: str, msg: str) -> None:
    with pytest.raises(InputError, match=msg) as e:
        parse_zone_rule(text)
    assert "\n" not in str(e.value)


def test_selection_errors(deck0012, nastran_dir: Path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match=r"elements \[85\] are not CQUAD4/CTRIA3"):
        select_zone(deck0012, "z", {"elements": [1, 85]})
    with pytest.raises(InputError, match="no CQUAD4/CTRIA3 element meets the rule"):
        select_zone(deck0012, "z", {"pids": [7], "rule": "pid:7"})
    bah = read_deck(nastran_dir / "bah_plane" / "bah_plane.bdf")
    with pytest.raises(InputError, match="has no shell elements"):
        select_zone(bah, "z", {"pids": [201]})


def test_side_file_layouts() -> None:
    old = {"damage_zone": {"description": "skins", "elements": [1, 2], "width": [0.1, 0.2]}}
    assert list(read_damage_zones(old)) == [OLD_ZONE_NAME]
    new = {"damage_zones": {"le": {"description": "d", "elements": [1]},
                            "te": {"description": "d", "elements": [2, 3]}}}
    assert list(read_damage_zones(new)) == ["le", "te"]
    assert read_damage_zones({"damage_zones": {}}) == {}
    assert read_damage_zones({"damage_zone": None}) == {}
    # both keys (tail-gen 2's side file keeps the old one for older readers): the named
    # zones win, as uncertainty.damage.read_damage_zones reads them
    assert list(read_damage_zones({**old, **new})) == ["le", "te"]
    with pytest.raises(InputError, match=r"damage_zones.le must be a table with a non-empty"):
        read_damage_zones({"damage_zones": {"le": {"elements": []}}})
    # the job's life stage: damage with a zone in either layout, none with an empty one
    assert side_has_damage_zone(old) and side_has_damage_zone(new)
    assert not side_has_damage_zone({"damage_zones": {}})
    assert not side_has_damage_zone({"damage_zone": None})
    assert side_has_damage_zone({})  # neither key: a side file from before, as before


def test_sampler_takes_the_zones_widths_from_the_mesh(nastran_dir: Path,
                                                      tmp_path: Path) -> None:
    """Two zones drafted by rule go into the job (``[[damage_zones]]``), the side file
    keeps none; the job's rules applied over it give the sampler's damage model both
    zones' elements once each, with the mesh widths."""
    from flutterrisk.job import load_config
    from flutterrisk.virtual_tests.draft import apply_job_rules, draft_job

    deck = nastran_dir / "two_mode_flutter" / "0012_flutter.bdf"
    zones = dict(parse_zone_rule(t) for t in ("le=box:-1,-1,-1,0.34,10,1",
                                               "root=pid:1;box:0.34,-1,-1,2,1,1"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = draft_job(deck, tmp_path, v_dive=70.0, n_runs=10, length_unit_m=1.0, pilot=0,
                      damage_zones=zones)
    assert json.loads(d.side_file.read_text())["damage_zones"] == {}
    cfg = load_config(d.job_file)
    assert [(r["name"], r["rule"]) for r in cfg.values["damage_zones"]] == [
        ("le", "box:-1,-1,-1,0.34,10,1"), ("root", "pid:1;box:0.34,-1,-1,2,1,1")]
    side, lines = apply_job_rules(read_deck(deck), json.loads(
        d.side_file.read_text()), [], cfg.values["damage_zones"], {})
    assert sorted(side["damage_zones"]) == ["le", "root"]
    assert all(set(z) == {"description", "elements"} for z in side["damage_zones"].values())
    assert any("damage zone 'le': 28 shell elements" in a for a in d.assumptions)
    assert lines[0].startswith("damage zone 'le': 28 shell elements")
    side_file = tmp_path / "job_side.json"
    side_file.write_text(json.dumps(side))
    els, w = damage_zone_elements(side, deck, side_file)
    assert len(els) == 28 + 6 == len(set(els))  # root: the two aft strips' first row
    # the middle chordwise strip (elements 29..56) runs from x = 0.333 to 0.667
    np.testing.assert_allclose(w, [0.334 if 29 <= e <= 56 else 0.333 for e in els],
                               rtol=1e-12)
    ev = TailEvaluator(deck, damage="random", side_file=side_file)
    dm = ev._damage
    assert dm is not None and list(dm.elements) == els
    np.testing.assert_allclose(dm.widths, w)
    assert "intact virtual tests; the life stage damages" in d.job_file.read_text()


def test_panel_rules(deck0012, nastran_dir: Path) -> None:  # type: ignore[no-untyped-def]
    """--panel NAME=RULE: the selected elements leave their per-card panel; an emptied
    per-card panel is dropped; two rules may not select one element."""
    from flutterrisk.virtual_tests.draft import apply_panel_rules, draft_panels

    panels, _ = draft_panels(deck0012)
    rules = dict(parse_zone_rule(t, "--panel") for t in ("le=box:-1,-1,-1,0.34,10,1",
                                                          "root=box:0.34,-1,-1,2,1,1"))
    got, lines = apply_panel_rules(deck0012, panels, rules)
    assert list(got) == ["le", "root", "PSHELL_1"]
    assert len(got["le"]["elements"]) == 28 and got["le"]["kind"] == "shear"
    assert got["root"]["elements"] == [29, 30, 31, 57, 58, 59]
    assert len(got["PSHELL_1"]["elements"]) == 84 - 28 - 6
    assert len(got["PSHELL_1"]["centroids"]) == 50
    assert lines[0] == "panel 'le' by rule 'box:-1,-1,-1,0.34,10,1': 28 shear elements"
    # the five BAH bars into one panel: PBAR_201..205 are emptied and dropped
    bah = read_deck(nastran_dir / "bah_plane" / "bah_plane.bdf")
    p, _ = draft_panels(bah)
    got, _ = apply_panel_rules(bah, p, dict([parse_zone_rule("spar=pid:201-205",
                                                             "--panel")]))
    assert list(got) == ["spar", "CONM2"] and got["spar"]["elements"] == [101, 102, 103,
                                                                           104, 105]
    with pytest.raises(InputError, match="the panel name is taken"):
        apply_panel_rules(bah, p, {"CONM2": {"pids": [201]}})
    with pytest.raises(InputError, match=r"elements 999 are in no varied panel"):
        apply_panel_rules(bah, p, {"x": {"elements": [999]}})
    with pytest.raises(InputError, match="no element of a varied panel meets the rule"):
        apply_panel_rules(bah, p, {"x": {"pids": [7], "rule": "pid:7"}})


def test_overlapping_rules_are_refused(deck0012) -> None:  # type: ignore[no-untyped-def]
    """An element in two panel rules (or two damage zones) is a one-line error naming both
    rules and the shared elements."""
    from flutterrisk.virtual_tests.draft import (
        apply_panel_rules,
        draft_damage_zones,
        draft_panels,
    )

    panels, _ = draft_panels(deck0012)
    rules = dict(parse_zone_rule(t, "--panel") for t in ("le=box:-1,-1,-1,0.34,10,1",
                                                          "root=box:-1,-1,-1,2,1,1"))
    with pytest.raises(InputError, match=r"^--panel root: the rule 'box:-1,-1,-1,2,1,1' "
                                         r"selects elements 1-3 that rule 'le' selects too "
                                         r"\(3 elements\); an element belongs to one panel"):
        apply_panel_rules(deck0012, panels, rules)
    with pytest.raises(InputError, match=r"^--damage-zone root: .* elements 1-3 that zone "
                                         r"'le' has too \(3 elements\); a damage would count "
                                         "twice"):
        draft_damage_zones(deck0012, rules)


def test_rule_tables_of_the_job_config() -> None:
    """[[panels]] / [[damage_zones]] tables read into the rules of --panel; every bad one
    a one-line error naming the table, the rule and the key."""
    from flutterrisk.virtual_tests.zones import (
        ids_text,
        rule_from_table,
        rule_tables_toml,
        rule_text,
    )

    r = rule_from_table("t", {"name": "spar", "pids": "201-203,205", "box": [0, 0, 0, 1, 2,
                                                                                3]})
    assert r == {"name": "spar", "pids": [201, 202, 203, 205],
                 "box": [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]], "rule":
                 "pid:201-203,205;box:0,0,0,1,2,3"}
    assert parse_zone_rule("spar=" + r["rule"])[1] == {k: v for k, v in r.items()
                                                       if k != "name"}
    assert rule_from_table("t", {"name": "a", "elements": [3, 1, 2]})["rule"] == "elements:1-3"
    assert rule_from_table("t", {"name": "a", "set1": 7})["set1"] == 7
    assert ids_text([5, 1, 2, 3, 9, 10]) == "1-3,5,9-10" and rule_text({"set1": 4}) == "set1:4"
    toml = "\n".join(rule_tables_toml("panels", {"spar": {**r, "cov": {"e": {
        "panel_cov": 0.05}}}}))
    assert toml == ('[[panels]]\nname = "spar"\npids = "201-203,205"\n'
                    "box = [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]\ncov = {e = {panel_cov = 0.05}}\n")
    for table, match in [
        ({"pids": "1"}, r"^t: 'name' is required$"),
        ({"name": "a b", "pids": "1"}, r"^t: name 'a b': letters, digits"),
        ({"name": "a"}, r"^t 'a': no selector; give one or more of"),
        ({"name": "a", "pids": "5-1"}, r"^t 'a': pids: range '5-1' runs backwards$"),
        ({"name": "a", "pids": "1-x"}, r"^t 'a': pids: cannot read '1-x'"),
        ({"name": "a", "elements": [1, -2]}, r"^t 'a': elements must be IDs and ranges"),
        ({"name": "a", "box": [0, 0, 1]}, r"^t 'a': box needs 6 numbers"),
        ({"name": "a", "set1": "x"}, r"^t 'a': set1 must be a SET1 card ID"),
        ({"name": "a", "pid": "1"}, r"^t: unknown keys \['pid'\]; allowed"),
    ]:
        with pytest.raises(InputError, match=match):
            rule_from_table("t", table)
