"""Ply-level scatter of PCOMP laminates: the ABD scatter against classical lamination theory.

The deck is written here (two CQUAD4 on one PCOMP of four plies, three of them on one
MAT8): none of the validation decks has a PCOMP.

Closed forms (classical lamination theory, e.g. Jones, *Mechanics of Composite
Materials*, 2nd ed., sec. 4.2, eq. 4.22): with ply k of thickness t_k between z_k and
z_k+1 and turned stiffness Qbar_k,

    A_ij = sum_k Qbar_ij,k t_k,     D_ij = 1/3 sum_k Qbar_ij,k (z_k+1^3 - z_k^3).

* Ply thickness scatter, independent between plies, factor f_k of mean 1 and variance
  v: A_ij is linear in the t_k, so E[A_ij] = A_ij(nominal) and
  SD(A_ij) = sqrt(v sum_k (Qbar_ij,k t_k)^2) exactly. D is cubic in the ply positions
  (centred laminate: z_1 = -T/2): to first order SD(D_11) = sqrt(v sum_m (t_m dD_11/dt_m)^2)
  with dz_j/dt_m = -1/2 + [m < j]; the neglected terms are O(v) relative (1e-3 here).
* G12 scatter: Qbar_66 = Q_66 cos^2(2 theta) + (terms without G12) (Jones eq. 2.85), so
  A_66 and D_66 are linear in the G12_k with weights cos^2(2 theta_k) t_k and
  cos^2(2 theta_k) (z_k+1^3 - z_k^3)/3: exact mean and SD as for A above.

The factor of one element is the lognormal panel factor times the element factor
(random_fields.py), so v = (1 + COV_p^2)(1 + COV_e^2) - 1 with METHOD.md's shell
values (0.03/0.01 for t, 0.05/0.02 for G12). Tolerances: 4 Monte Carlo standard errors
(mean: SD/sqrt(N); SD: SD/sqrt(2N), near-normal factors).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.errors import DeckError, InputError
from flutterrisk.io.nastran import read_deck
from flutterrisk.structures.fe.laminate import laminate_section, rotate_plane_stress
from flutterrisk.uncertainty.random_fields import (
    Panel,
    PropertySpec,
    RandomFieldModel,
    default_specs,
    specs_from_side,
)
from flutterrisk.uncertainty.variants import build_variant, split_shared_cards

#: plies (MID, T [m], THETA [deg]) bottom to top
PLIES = ((1, 2.0e-4, 0.0), (2, 3.0e-4, 90.0), (1, 4.0e-4, 45.0), (1, 2.5e-4, 0.0))
N = 6000


def _f8(*fields: object) -> str:
    return "".join(f"{f!s:<8}" for f in fields)


def write_laminate_deck(path: Path) -> Path:
    """Two CQUAD4 on PCOMP 10 (the plies above), MAT8 1 (carbon) and 2 (glass), SI."""
    lines = ["SOL 103", "CEND", "BEGIN BULK"]
    for i, (x, y) in enumerate([(0, 0), (0.1, 0), (0.2, 0), (0, 0.1), (0.1, 0.1),
                                (0.2, 0.1)], start=1):
        lines.append(_f8("GRID", i, "", float(x), float(y), 0.0))
    lines += [_f8("CQUAD4", 1, 10, 1, 2, 5, 4), _f8("CQUAD4", 2, 10, 2, 3, 6, 5),
              _f8("MAT8", 1, "1.4+11", "1.0+10", ".3", "5.0+9", "", "", "1600."),
              _f8("MAT8", 2, "4.0+10", "1.0+10", ".25", "4.0+9", "", "", "1900."),
              _f8("PCOMP", 10)]
    row: list[object] = [""]
    for mid, t, th in PLIES:
        row += [mid, t, th, "YES"]
        if len(row) == 9:
            lines.append(_f8(*row))
            row = [""]
    lines += ["ENDDATA"]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def lam_deck(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    deck = read_deck(write_laminate_deck(tmp_path_factory.mktemp("lam") / "lam.bdf"))
    split_shared_cards(deck, [1, 2])
    return deck


def _element_section(deck, variant, eid: int = 1):  # type: ignore[no-untyped-def]
    d = variant.apply_to(deck)
    pid = d.elements["CQUAD4"][eid].pid
    return laminate_section(d.properties[pid], d.materials)


def _sample(deck, prop: str, specs: dict, seed: int) -> list:  # type: ignore[no-untyped-def]
    xyz = np.array([[0.05, 0.05, 0.0], [0.15, 0.05, 0.0]])
    model = RandomFieldModel([Panel("skin", "laminate", np.array([1, 2]), xyz, plies=4)],
                             specs={"laminate": {prop: specs["laminate"][prop]}})
    assert {f"skin.ply{k}.{prop}.mean" for k in range(1, 5)} <= set(model.feature_names)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(N):
        s = model.sample(rng)
        out.append(_element_section(deck, build_variant(deck, s, model)))
    return out


def _var(spec: PropertySpec) -> float:
    return (1 + spec.panel_cov**2) * (1 + spec.element_cov**2) - 1


def _qbar(deck, k: int) -> np.ndarray:  # type: ignore[no-untyped-def]
    pid = deck.elements["CQUAD4"][1].pid
    mid, _t, th = deck.properties[pid].plies[k]
    return rotate_plane_stress(deck.materials[mid].plane_stress(), th)


def test_split_gives_every_ply_its_own_mat8(lam_deck) -> None:  # type: ignore[no-untyped-def]
    p1 = lam_deck.properties[lam_deck.elements["CQUAD4"][1].pid]
    p2 = lam_deck.properties[lam_deck.elements["CQUAD4"][2].pid]
    assert p1.pid != p2.pid
    mids = [m for p in (p1, p2) for m, _, _ in p.plies]
    assert len(set(mids)) == 8  # 2 elements x 4 plies, each its own MAT8
    # the copies are identical: the nominal section is the deck's
    nominal = laminate_section(dataclasses.replace(p1, plies=PLIES), lam_deck.materials)
    got = laminate_section(p2, lam_deck.materials)
    np.testing.assert_allclose(got.a, nominal.a, rtol=1e-14)
    np.testing.assert_allclose(got.d, nominal.d, rtol=1e-14)


def test_ply_thickness_scatter_gives_the_clt_a_and_d_scatter(lam_deck) -> None:  # type: ignore[no-untyped-def]
    specs = default_specs(1.0)
    v = _var(specs["laminate"]["t"])
    secs = _sample(lam_deck, "t", specs, seed=1)
    a11 = np.array([s.a[0, 0] for s in secs])
    d11 = np.array([s.d[0, 0] for s in secs])
    b11 = np.array([s.b[0, 0] for s in secs])
    t = np.array([p[1] for p in PLIES])
    q11 = np.array([_qbar(lam_deck, k)[0, 0] for k in range(4)])
    # A11: exact mean and SD
    a0 = float(q11 @ t)
    sd_a = np.sqrt(v * np.sum((q11 * t) ** 2))
    assert abs(a11.mean() - a0) < 4 * sd_a / np.sqrt(N)
    assert a11.std(ddof=1) == pytest.approx(sd_a, rel=4 / np.sqrt(2 * N))
    # D11: first order about the centred nominal
    z = -t.sum() / 2 + np.concatenate([[0.0], np.cumsum(t)])
    d0 = float(np.sum(q11 * (z[1:] ** 3 - z[:-1] ** 3)) / 3)
    dz = np.array([[-0.5 + (m < j) for m in range(4)] for j in range(5)])  # dz_j/dt_m
    grad = np.array([np.sum(q11 * (z[1:] ** 2 * dz[1:, m] - z[:-1] ** 2 * dz[:-1, m]))
                     for m in range(4)])
    sd_d = np.sqrt(v * np.sum((grad * t) ** 2))
    assert abs(d11.mean() - d0) < 4 * sd_d / np.sqrt(N) + 3 * v * abs(d0)
    assert d11.std(ddof=1) == pytest.approx(sd_d, rel=4 / np.sqrt(2 * N) + 3 * v)
    # the laminate stays centred (Z0 = -T/2 was the deck's default): B11 scatters about
    # the nominal's (the lay-up is not symmetric), not about a shifted reference plane
    b0 = float(np.sum(q11 * (z[1:] ** 2 - z[:-1] ** 2)) / 2)
    assert abs(b11.mean() - b0) < 4 * b11.std(ddof=1) / np.sqrt(N) + 3 * v * abs(b0)


def test_ply_g12_scatter_gives_the_clt_a66_d66_scatter(lam_deck) -> None:  # type: ignore[no-untyped-def]
    specs = default_specs(1.0)
    v = _var(specs["laminate"]["g12"])
    secs = _sample(lam_deck, "g12", specs, seed=2)
    a66 = np.array([s.a[2, 2] for s in secs])
    d66 = np.array([s.d[2, 2] for s in secs])
    t = np.array([p[1] for p in PLIES])
    th = np.radians([p[2] for p in PLIES])
    g12 = np.array([lam_deck.materials[m].g12 for m, _, _ in
                    lam_deck.properties[lam_deck.elements["CQUAD4"][1].pid].plies])
    z = -t.sum() / 2 + np.concatenate([[0.0], np.cumsum(t)])
    w_a = np.cos(2 * th) ** 2 * t
    w_d = np.cos(2 * th) ** 2 * (z[1:] ** 3 - z[:-1] ** 3) / 3
    a0 = float(sum(_qbar(lam_deck, k)[2, 2] * t[k] for k in range(4)))
    d0 = float(sum(_qbar(lam_deck, k)[2, 2] * (z[k + 1] ** 3 - z[k] ** 3) / 3
                   for k in range(4)))
    for got, nom, w in ((a66, a0, w_a), (d66, d0, w_d)):
        sd = np.sqrt(v * np.sum((w * g12) ** 2))
        assert abs(got.mean() - nom) < 4 * sd / np.sqrt(N)
        assert got.std(ddof=1) == pytest.approx(sd, rel=4 / np.sqrt(2 * N))
    # the 45-degree ply's G12 does not enter A66 (cos 90 deg = 0): 3 plies carry it
    assert w_a[2] == pytest.approx(0.0, abs=1e-20)


def test_ply_e1_scatter_reaches_the_ply_mat8(lam_deck) -> None:  # type: ignore[no-untyped-def]
    """E1 of every ply scatters on its own MAT8 with the element factor's COV."""
    specs = default_specs(1.0)
    xyz = np.array([[0.05, 0.05, 0.0], [0.15, 0.05, 0.0]])
    model = RandomFieldModel([Panel("skin", "laminate", np.array([1, 2]), xyz, plies=4)],
                             specs={"laminate": {"e1": specs["laminate"]["e1"]}})
    rng = np.random.default_rng(3)
    pid = lam_deck.elements["CQUAD4"][1].pid
    mids = [m for m, _, _ in lam_deck.properties[pid].plies]
    e0 = np.array([lam_deck.materials[m].e1 for m in mids])
    f = np.array([[build_variant(lam_deck, model.sample(rng), model).materials[m].e1
                   for m in mids] for _ in range(2000)]) / e0
    v = _var(specs["laminate"]["e1"])
    np.testing.assert_allclose(f.mean(axis=0), 1.0, atol=4 * np.sqrt(v / 2000))
    np.testing.assert_allclose(f.std(axis=0, ddof=1), np.sqrt(v), rtol=4 / np.sqrt(4000))
    # independent plies: sample correlation within 4/sqrt(n) of 0
    c = np.corrcoef(f.T)[np.triu_indices(4, 1)]
    assert np.all(np.abs(c) < 4 / np.sqrt(2000))


def test_laminate_panel_errors(lam_deck, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="laminate panel needs 'plies' >= 1"):
        Panel("skin", "laminate", np.array([1]), np.zeros((1, 3)))
    with pytest.raises(InputError, match="'plies' is for laminate panels only"):
        Panel("skin", "shell", np.array([1]), np.zeros((1, 3)), plies=2)
    # a ply the element's PCOMP does not have
    model = RandomFieldModel([Panel("skin", "laminate", np.array([1]), np.zeros((1, 3)),
                                    plies=5)],
                             specs={"laminate": {"t": PropertySpec(0.03)}})
    with pytest.raises(DeckError, match="has 4 plies"):
        build_variant(lam_deck, model.sample(np.random.default_rng(0)), model)
    # unsplit deck: three plies on one MAT8 with different factors are refused
    raw = read_deck(write_laminate_deck(tmp_path / "raw.bdf"))
    model = RandomFieldModel([Panel("skin", "laminate", np.array([1]), np.zeros((1, 3)),
                                    plies=4)],
                             specs={"laminate": {"e1": PropertySpec(0.05)}})
    with pytest.raises(DeckError, match="every element needs its own MAT8"):
        build_variant(raw, model.sample(np.random.default_rng(0)), model)
    # per-ply COV in a side file: one ply's own entry, or one for every ply
    side = {"panels": {"skin": {"kind": "laminate", "plies": 4, "elements": [1],
                                "cov": {"ply2.t": {"panel_cov": 0.1}, "g12": {
                                    "panel_cov": 0.0, "element_cov": 0.0}}}}}
    _, per = specs_from_side(side)
    assert per["skin"]["ply2.t"].panel_cov == 0.1
    side["panels"]["skin"]["cov"] = {"ply5.t": {"panel_cov": 0.1}}
    with pytest.raises(InputError, match=r"panels.skin.cov.ply5.t: unknown property"):
        specs_from_side(side)


def test_pcompg_reads_as_the_same_laminate(tmp_path: Path) -> None:
    """PCOMPG (global ply IDs) gives the PCOMP's plies and section; SYM expands."""
    base = write_laminate_deck(tmp_path / "a.bdf").read_text()
    plies = "".join(f",{100 + k},{m},{t},{th},YES\n" for k, (m, t, th) in enumerate(PLIES))
    pcomp = base[base.index("PCOMP"):base.index("ENDDATA")]
    (tmp_path / "g.bdf").write_text(base.replace(pcomp, "PCOMPG,10\n" + plies))
    (tmp_path / "s.bdf").write_text(base.replace(pcomp, "PCOMP,10,,,,,,,SYM\n"
                                                 ",1,.0002,0.,YES,2,.0003,90.,YES\n"))
    a = read_deck(tmp_path / "a.bdf")
    g = read_deck(tmp_path / "g.bdf")
    s = read_deck(tmp_path / "s.bdf")
    assert g.properties[10].plies == a.properties[10].plies == PLIES
    assert s.properties[10].plies == ((1, 2e-4, 0.0), (2, 3e-4, 90.0), (2, 3e-4, 90.0),
                                      (1, 2e-4, 0.0))
    assert s.properties[10].z0 == pytest.approx(-5e-4, rel=1e-12)  # blank Z0: -T/2
    np.testing.assert_array_equal(laminate_section(g.properties[10], g.materials).d,
                                  laminate_section(a.properties[10], a.materials).d)


def test_panel_rule_refuses_two_kinds(tmp_path: Path) -> None:
    """CQUAD4 1 on the PCOMP, CQUAD4 2 on a PSHELL over MAT8: a laminate and a shell
    panel by card; one rule over both is refused (one panel scatters one kind)."""
    from flutterrisk.virtual_tests.draft import apply_panel_rules, draft_panels

    text = write_laminate_deck(tmp_path / "a.bdf").read_text()
    old = _f8("CQUAD4", 2, 10, 2, 3, 6, 5)
    assert old in text
    text = text.replace(old, _f8("CQUAD4", 2, 20, 2, 3, 6, 5) + "\n"
                        + _f8("PSHELL", 20, 1, ".001", 1))
    (tmp_path / "b.bdf").write_text(text)
    deck = read_deck(tmp_path / "b.bdf")
    panels, _ = draft_panels(deck)
    assert {n: p["kind"] for n, p in panels.items()} == {"PCOMP_10": "laminate",
                                                          "PSHELL_20": "shell"}
    with pytest.raises(InputError, match="selects elements of different kinds"):
        apply_panel_rules(deck, panels, {"skin": {"pids": [10, 20]}})


#: a metal laminate (fibre-metal or bonded sheets): plies (MID, T [m], THETA) on MAT1 3
#: (aluminium, E 7.0e10, NU 0.33) and MAT1 4 (steel, E 2.0e11, NU 0.3)
ISO_PLIES = ((3, 1.0e-3, 0.0), (4, 0.5e-3, 0.0), (3, 1.5e-3, 0.0))


def write_iso_laminate_deck(path: Path) -> Path:
    """The two CQUAD4 of :func:`write_laminate_deck` on PCOMP 30 of MAT1 plies."""
    text = write_laminate_deck(path).read_text()
    lines = [_f8("MAT1", 3, "7.0+10", "", ".33", "2700."),
             _f8("MAT1", 4, "2.0+11", "", ".3", "7800."), _f8("PCOMP", 30)]
    row: list[object] = [""]
    for mid, t, th in ISO_PLIES:
        row += [mid, t, th, "YES"]
        if len(row) == 9:
            lines.append(_f8(*row))
            row = [""]
    lines.append(_f8(*row))
    text = (text.replace(_f8("CQUAD4", 1, 10, 1, 2, 5, 4), _f8("CQUAD4", 1, 30, 1, 2, 5, 4))
            .replace(_f8("CQUAD4", 2, 10, 2, 3, 6, 5), _f8("CQUAD4", 2, 30, 2, 3, 6, 5))
            .replace("ENDDATA", "\n".join(lines) + "\nENDDATA"))
    path.write_text(text)
    return path


def test_mat1_plies_scatter_e_and_t_with_the_clt_a_scatter(tmp_path: Path) -> None:
    """A PCOMP of MAT1 plies is a laminate panel too (``ply_materials``): per ply its
    thickness and E (G with it, NU kept), the ABD rebuilt. Closed form (Jones eq. 4.22
    with the isotropic Q11 = E / (1 - NU^2), Q66 = G = E / (2 (1 + NU))): A11 and A66 are
    linear in each ply's E and in each ply's t, so with independent factors of variance
    v their SDs are sqrt(v sum_k (Q_k t_k)^2) exactly, and NU stays each ply's."""
    from flutterrisk.virtual_tests.draft import draft_panels

    deck = read_deck(write_iso_laminate_deck(tmp_path / "iso.bdf"))
    panels, skipped = draft_panels(deck)
    p = panels["PCOMP_30"]
    assert (p["kind"], p["plies"], p["ply_materials"]) == ("laminate", 3, ["MAT1"] * 3)
    assert "PCOMP" not in skipped
    split_shared_cards(deck, [1, 2])
    pid = deck.elements["CQUAD4"][1].pid
    mids = [m for m, _, _ in deck.properties[pid].plies]
    assert len(set(mids)) == 3  # every ply its own MAT1 copy
    t = np.array([q[1] for q in ISO_PLIES])
    q11 = np.array([deck.materials[m].e / (1 - deck.materials[m].nu ** 2) for m in mids])
    q66 = np.array([deck.materials[m].g for m in mids])
    assert q66 == pytest.approx([7.0e10 / 2.66, 2.0e11 / 2.6, 7.0e10 / 2.66], rel=1e-12)
    xyz = np.array([[0.05, 0.05, 0.0], [0.15, 0.05, 0.0]])
    specs = default_specs(1.0)
    for prop, seed in (("e", 4), ("t", 5)):
        model = RandomFieldModel([Panel("skin", "laminate", np.array([1, 2]), xyz, plies=3,
                                        ply_materials=("MAT1",) * 3)],
                                 specs={"laminate": {prop: specs["laminate"][prop]}})
        assert model.panels[0].properties == tuple(f"ply{k}.{q}" for k in (1, 2, 3)
                                                   for q in ("t", "e"))
        assert {f"skin.ply{k}.{prop}.mean" for k in (1, 2, 3)} <= set(model.feature_names)
        rng = np.random.default_rng(seed)
        a11, a66, nus = [], [], []
        for _ in range(N):
            var = build_variant(deck, model.sample(rng), model)
            d = var.apply_to(deck)
            sec = laminate_section(d.properties[pid], d.materials)
            a11.append(sec.a[0, 0])
            a66.append(sec.a[2, 2])
            nus.append([d.materials[m].e / (2 * d.materials[m].g) - 1 for m in mids])
        v = _var(specs["laminate"][prop])
        for got, q in ((np.array(a11), q11), (np.array(a66), q66)):
            sd = np.sqrt(v * np.sum((q * t) ** 2))
            assert abs(got.mean() - float(q @ t)) < 4 * sd / np.sqrt(N)
            assert got.std(ddof=1) == pytest.approx(sd, rel=4 / np.sqrt(2 * N))
        np.testing.assert_allclose(np.array(nus), [[0.33, 0.3, 0.33]] * N, rtol=1e-12)
    # a MAT8 property on a MAT1 ply is refused, naming the ply and the card
    bad = RandomFieldModel([Panel("skin", "laminate", np.array([1]), xyz[:1], plies=3)],
                           specs={"laminate": {"e1": PropertySpec(0.05)}})
    with pytest.raises(DeckError, match=r"ply 1 of element 1: material .* is MAT1; ply E1 "
                                        r"scatter needs MAT8"):
        build_variant(deck, bad.sample(np.random.default_rng(0)), bad)
    with pytest.raises(InputError, match="'ply_materials' must list one of"):
        Panel("skin", "laminate", np.array([1]), xyz[:1], plies=3, ply_materials=("MAT2",) * 3)
