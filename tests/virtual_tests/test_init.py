"""``flutterrisk init``: side file and job drafted from a deck the package did not write.

Reference numbers: the nominal flutter of ``bah_plane.bdf`` through its FLUTTER 502
card is what our own deck analysis gives (``flutterrisk flutter`` on a copy whose case
control selects FLUTTER 502: 395.639 m/s, 3.175 Hz); the split deck must give the same
(identical cards, so to the solver's round-off). The tolerances are the p-k solvers'
(tests/flutter/_tolerances.py).
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from _deck_copies import bah_copy
from flutterrisk.cli import main
from flutterrisk.errors import DeckError, InputError
from flutterrisk.io.nastran import read_deck
from flutterrisk.job import load_config, run_job
from flutterrisk.structures.fe.model import FEModel
from flutterrisk.uncertainty.variants import StructuralVariant, split_shared_cards
from flutterrisk.virtual_tests.draft import draft_job, draft_panels


@pytest.fixture(scope="module")
def bah_draft(nastran_dir: Path, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("init_bah")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return draft_job(nastran_dir / "bah_plane" / "bah_plane.bdf", out, v_dive=300.0,
                         n_runs=20, fmethod=502, workers=1)


def test_split_shared_cards_gives_each_element_its_cards_and_keeps_the_modes(
        nastran_dir: Path) -> None:
    deck = read_deck(nastran_dir / "bah_plane" / "bah_plane.bdf")
    f0 = FEModel.from_deck(deck).modes().frequencies_hz
    # bah_plane: 5 CBARs with their own PBAR 201..205, all on MAT1 501
    added = split_shared_cards(deck, [101, 102, 103, 104, 105])
    assert added == {"properties": 0, "materials": 4}
    bars = deck.elements["CBAR"]
    pids = [bars[e].pid for e in (101, 102, 103, 104, 105)]
    mids = [deck.properties[p].mid for p in pids]
    assert len(set(pids)) == 5 and len(set(mids)) == 5
    assert all(deck.materials[m].e == 70e9 for m in mids)
    f1 = FEModel.from_deck(deck).modes().frequencies_hz
    elastic = f0 > 0.1  # the two rigid-body modes (1e-5 Hz) are round-off
    np.testing.assert_allclose(f1[elastic], f0[elastic], rtol=1e-10)


def test_split_shared_cards_one_property_many_elements(nastran_dir: Path) -> None:
    """0012_flutter.bdf: 84 CQUAD4 on one PSHELL 1 / MAT1 1."""
    deck = read_deck(nastran_dir / "two_mode_flutter" / "0012_flutter.bdf")
    quads = sorted(deck.elements["CQUAD4"])
    assert {deck.elements["CQUAD4"][e].pid for e in quads} == {1}
    f0 = FEModel.from_deck(deck).modes().frequencies_hz
    added = split_shared_cards(deck, quads)
    assert added == {"properties": 83, "materials": 83}
    pids = {deck.elements["CQUAD4"][e].pid for e in quads}
    assert len(pids) == 84
    f1 = FEModel.from_deck(deck).modes().frequencies_hz
    np.testing.assert_allclose(f1, f0, rtol=1e-9)


def test_split_shared_cards_copies_of_a_card_whose_material_was_copied(
        nastran_dir: Path, tmp_path: Path) -> None:
    """0012 with CQUAD4 84 on a second PSHELL 2 over the same MAT1 1, elements 1..83
    varied: element 1 keeps PSHELL 1 but MAT1 1 goes to PSHELL 2 (claimed first, element
    84 is not varied), so PSHELL 1 gets a MAT1 copy; the copies of PSHELL 1 for elements
    2..83 must each get a material of their own, not share that copy."""
    import shutil

    src = nastran_dir / "two_mode_flutter"
    for f in ("0012_flutter.bdf", "aero_cards.inc", "flutter_cards.inc", "rigid_modes.inc",
              "geom.inc"):
        shutil.copy(src / f, tmp_path / f)
    geom = (tmp_path / "geom.inc").read_text()
    old = "CQUAD4   84      1       86"
    assert old in geom
    geom = geom.replace(old, "CQUAD4   84      2       86")
    (tmp_path / "geom.inc").write_text(geom + "PSHELL,2,1,.01,1,,1\n")
    deck = read_deck(tmp_path / "0012_flutter.bdf")
    split_shared_cards(deck, range(1, 84))
    quads = deck.elements["CQUAD4"]
    mids = [deck.properties[quads[e].pid].mid1 for e in range(1, 84)]
    assert len(set(mids)) == 83 and 1 not in mids
    assert deck.properties[quads[84].pid].mid1 == 1


def test_draft_panels_bah(nastran_dir: Path) -> None:
    deck = read_deck(nastran_dir / "bah_plane" / "bah_plane.bdf")
    panels, skipped = draft_panels(deck)
    assert sorted(panels) == ["CONM2", "PBAR_201", "PBAR_202", "PBAR_203", "PBAR_204",
                              "PBAR_205"]
    assert panels["PBAR_203"]["elements"] == [103]
    # structure_bah.inc: CBAR 103 runs from GRID 3 (0, 4.724, 0) to GRID 4 (0, 6.807, 0)
    assert panels["PBAR_203"]["centroids"] == [[0.0, pytest.approx(5.7655), 0.0]]
    assert len(panels["CONM2"]["elements"]) == 11  # structure_bah.inc: 11 CONM2
    assert skipped == {}


def test_draft_panels_nothing_to_vary(nastran_dir: Path) -> None:
    deck = read_deck(nastran_dir / "bah_plane" / "bah_plane.bdf")
    deck.elements = {}
    deck.masses = {}
    with pytest.raises(DeckError, match="no properties to vary"):
        draft_panels(deck)


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_init_bah_side_file_job_and_nominal(bah_draft, nastran_dir: Path) -> None:  # type: ignore[no-untyped-def]
    side = json.loads(bah_draft.side_file.read_text())
    assert side["v_dive"] == 300.0 and side["speed_kind"] == "TAS"
    assert side["flutter"]["fmethod"] == 502
    assert side["split_shared_cards"] is True
    assert side["mechanism_classes"] == {"rule": "single", "names": ["flutter"]}
    assert side["damage_zones"] == {} and "damage_zone" not in side
    cfg = load_config(bah_draft.job_file)
    assert cfg["virtual_tests"]["n_runs"] == 20
    assert cfg["model"]["v_dive"] == 300.0
    assert Path(cfg["model"]["panels"]) == bah_draft.side_file.resolve()
    assert cfg.path("model", "deck") == (nastran_dir / "bah_plane" / "bah_plane.bdf").resolve()
    n = bah_draft.nominal
    # the sampler's chain (batch p-k kernel, speed_tol 1e-3, split deck) against the deck's
    # own solve_pk: measured 8.8e-7 relative, within batch_error(1e-3, .) >= 1e-4
    assert n["chain"]["speed"] == pytest.approx(n["deck"]["speed"], rel=1e-4)
    assert any("shared cards: 0 property and 1 material" in a for a in bah_draft.assumptions)


def test_split_deck_reference_path_equals_deck(bah_draft, nastran_dir: Path) -> None:  # type: ignore[no-untyped-def]
    """The nominal through the split deck by solve_pk (the evaluator's reference path) is
    the deck's own flutter (same solver, identical cards): measured 2.8e-11 relative."""
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    ev = TailEvaluator(nastran_dir / "bah_plane" / "bah_plane.bdf",
                       side_file=bah_draft.side_file)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = ev.evaluate_variant_reference(-1, np.zeros(len(ev.feature_names)),
                                          StructuralVariant())
    assert r.flutter_speed == pytest.approx(bah_draft.nominal["deck"]["speed"], rel=1e-8)
    assert r.mechanism_class == "flutter"
    # the side file's scatter edited: a COV override on one panel reaches the field model
    side = json.loads(bah_draft.side_file.read_text())
    side["panels"]["PBAR_201"]["cov"] = {"e": {"panel_cov": 0.1}}
    side["random_field"]["conm2"]["mass"]["element_cov"] = 0.05
    edited = bah_draft.side_file.with_name("edited_panels.json")
    edited.write_text(json.dumps(side))
    fm = TailEvaluator(nastran_dir / "bah_plane" / "bah_plane.bdf",
                       side_file=edited).field_model
    specs = {(b.panel, b.prop): b.spec for b in fm._blocks}
    assert specs[("PBAR_201", "e")].panel_cov == 0.1
    assert specs[("PBAR_202", "e")].panel_cov == 0.02
    assert specs[("CONM2", "mass")].element_cov == 0.05


def test_init_errors_one_line(nastran_dir: Path, tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    bah = nastran_dir / "bah_plane" / "bah_plane.bdf"
    cases = [
        ([str(nastran_dir / "ha145e" / "ha145.bdf")],
         "ha145.bdf (SOL 103) has no CAERO1 and no FLUTTER cards"),
        ([str(bah), "--v-dive", "300"],
         "FLUTTER 501 (PK) finds no flutter in its table (FLFACT 3: 4774.3 to 5542.34 m/s)"
         ": no nominal crossing to scatter around; analyse another FLUTTER card with "
         "--fmethod (the deck also has 502)"),
        ([str(bah), "--fmethod", "502"], "give --v-dive V_D in m/s (the nominal flutter "
                                         "speed is 395.64 m/s"),
        ([str(bah), "--fmethod", "777", "--v-dive", "300"], "has no FLUTTER 777"),
        ([str(bah_copy(nastran_dir, tmp_path / "flfact", [
            ("bah_plane.bdf", "FLFACT,6,30., THRU, 450., 30", "")])),
          "--fmethod", "502", "--v-dive", "300"],
         "FLUTTER 502, field RFREQ/VEL: FLFACT 6 is not defined"),
        ([str(bah_copy(nastran_dir, tmp_path / "mkaero", [
            ("bah_plane.bdf", "MKAERO1,0.,.2, , , , , , ,+MK100\n"
                              "+MK100,0.001,0.05,0.10,0.20,0.50,1.0,1.2,1.5\n"
                              "MKAERO1,0.,0.2, , , , , , ,+MK101\n"
                              "+MK101,2.0,3.0,4.0,5.0,6.0,7.0,10.\n", "")])),
          "--fmethod", "502", "--v-dive", "300"], "has no MKAERO1/MKAERO2 entries"),
    ]
    for k, (argv, msg) in enumerate(cases):
        rc = main(["init", *argv, "--out", str(tmp_path / f"o{k}")])
        err = capsys.readouterr().err.strip()
        assert rc == 1, argv
        assert err.startswith("flutterrisk init: error: ") and msg in err, err
        assert "\n" not in err and "Traceback" not in err, err


def test_init_refuses_to_overwrite(bah_draft, nastran_dir: Path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InputError, match="exists: edit it, or run init again with --force"):
        draft_job(nastran_dir / "bah_plane" / "bah_plane.bdf", bah_draft.side_file.parent,
                  v_dive=300.0, fmethod=502)


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
@pytest.mark.e2e
def test_job_on_drafted_bah_reports_the_deck_flutter(bah_draft, nastran_dir: Path,  # type: ignore[no-untyped-def]
                                                     tmp_path: Path) -> None:
    """init -> run (every stage, small sizes) on a deck the package did not write; the
    nominal the job reports is `flutterrisk flutter` on the same deck and card."""
    import tomllib

    raw = tomllib.loads(bah_draft.job_file.read_text())
    base = bah_draft.job_file.parent
    for k in ("deck", "panels"):
        raw["model"][k] = str((base / raw["model"][k]).resolve())
    raw["virtual_tests"]["store"] = str(tmp_path / "runs.nc")
    raw["surrogate"]["artifact"] = str(tmp_path / "surrogate")
    raw["fleet"].update(fleets=20, aircraft=20, replicates=4)
    raw["fleet"]["bayes"] = {"draws": 100, "tune": 100, "chains": 2}
    raw["life"] = {"lives": 500, "inspection_intervals": [6000.0]}
    raw["margins"] = {"values": [1.15, 1.3], "lives": 500}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(raw, tmp_path / "out", progress=False)
    s = res.summary
    assert s["virtual_tests"]["n_runs"] == 20
    assert s["virtual_tests"]["flutter_speed"]["n"] == 20
    assert s["surrogate"]["too_few_runs"].startswith("trained on 15 runs for 21 features")
    assert s["life"]["damage"] == "none: the side file has no damage zone"
    assert s["life"]["damaged"]["pof"] == s["life"]["undamaged"]["pof"]
    # `flutterrisk flutter` on a copy of the deck whose case control selects FLUTTER 502
    deck502 = bah_copy(nastran_dir, tmp_path / "deck502",
                        [("bah_plane.bdf", "FMETHOD = 501", "FMETHOD = 502")])
    out = tmp_path / "flutter.json"
    assert main(["flutter", str(deck502), "--quiet", "--json", str(out)]) == 0
    pts = [p for sc in json.loads(out.read_text())["subcases"] for p in sc["flutter_points"]]
    ref = min(p["velocity"] for p in pts)
    # same solver, same cards: the deck's solve_pk crossing to its own tolerance (pk_tol)
    assert s["model"]["critical"]["velocity"] == pytest.approx(ref, rel=1e-8)
    assert s["model"]["design_margin"] == pytest.approx(ref / 300.0, rel=1e-8)
    # the runs scatter about the nominal: mean within 3 standard errors of it
    fs = s["virtual_tests"]["flutter_speed"]
    assert abs(fs["mean"] / ref - 1) < 3 * fs["cov"] / np.sqrt(fs["n"]) + 1e-4


@pytest.fixture(scope="module")
def draft0012(nastran_dir: Path, tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return draft_job(nastran_dir / "two_mode_flutter" / "0012_flutter.bdf",
                         tmp_path_factory.mktemp("init_0012"), v_dive=70.0, n_runs=20,
                         length_unit_m=1.0, workers=1)


def test_init_pknl_deck_0012(draft0012, nastran_dir: Path, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """0012_flutter.bdf (PKNL, one Mach: a matched-point list): the virtual tests give EAS
    at the matched point; the drafted job's design margin is that EAS over V_D. The deck's
    own crossing (148.72 TAS at 0.3938 density) is 84.317 EAS; the matched search agrees
    within test_deck_evaluator.py's 2e-3 (the deck's crossing is interpolated between list
    points)."""
    deck = nastran_dir / "two_mode_flutter" / "0012_flutter.bdf"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match="length unit is not identified"):
            draft_job(deck, tmp_path / "a", v_dive=70.0)
    d = draft0012
    side = json.loads(d.side_file.read_text())
    assert side["speed_kind"] == "EAS" and side["not_varied"] == {"CELAS2": 2}
    assert list(side["panels"]) == ["PSHELL_1"] and side["panels"]["PSHELL_1"]["kind"] == "shear"
    n = d.nominal
    eas_deck = n["deck"]["speed"] * np.sqrt(0.39376709 / 1.225)
    assert n["chain"]["speed"] == pytest.approx(eas_deck, rel=2e-3)
    cfg = load_config(d.job_file)
    assert cfg["model"]["design_margin"] == pytest.approx(n["chain"]["speed"] / 70.0, rel=1e-5)


def test_pilot_mechanisms_on_the_tail2_demo_store() -> None:
    """The pilot rule on the first 30 runs of models/tail/demo/runs2.nc (tail2.bdf, seed
    13: 235 torsion-rudder and 65 bending-torsion runs by the generator's own rule, see
    tail_job.toml) finds two classes, and its nearest-centroid rule classifies all 300
    runs as the generator's rule does."""
    from flutterrisk.virtual_tests.draft import discover_mechanisms
    from flutterrisk.virtual_tests.features import mechanism_classifier
    from flutterrisk.virtual_tests.store import load_store

    ds = load_store(Path(__file__).resolve().parents[2] / "models" / "tail" / "demo"
                    / "runs2.nc")
    P = ds["participation"].values
    ref = ds["mechanism_class"].values.astype(str)
    spec, ev = discover_mechanisms(P[:30], np.median(ds["natural_frequencies"].values, 0))
    assert spec["rule"] == "nearest_centroid" and len(spec["names"]) == 2
    assert ev["silhouette"] > 0.9 and ev["centroid_l1"] > 1.0
    _, classify = mechanism_classifier(spec, np.zeros(0))
    got = np.array([classify(p) for p in P])
    pairs = {(r, g) for r, g in zip(ref, got, strict=True)}
    assert len(pairs) == 2  # a one-to-one map between the two labellings
    assert sorted(np.unique(got, return_counts=True)[1].tolist()) == [65, 235]


def test_pilot_bah_is_one_class(bah_draft) -> None:  # type: ignore[no-untyped-def]
    """bah_plane: every pilot run flutters in mode 3 with the rigid-body pair (1e-6 Hz);
    2-means splits the runs by which rigid mode takes part (an arbitrary basis of the
    rigid subspace), which summing the rigid modes removes: one class, and why."""
    ev = bah_draft.nominal["pilot"]
    assert ev["pilot"] == {"runs": 30, "seed": 0, "with_flutter": 30}
    assert ev["rigid_modes"] == 2
    assert ev["centroid_l1"] < 0.3 and ev["decision"].startswith("one class (2-means")
    side = json.loads(bah_draft.side_file.read_text())
    assert side["mechanism_classes"] == {"rule": "single", "names": ["flutter"]}
    assert side["mechanism_evidence"]["decision"] == ev["decision"]


def test_nearest_centroid_rule_checks_its_spec() -> None:
    from flutterrisk.virtual_tests.features import mechanism_classifier

    with pytest.raises(InputError, match="'centroids' must be one list of numbers per class"):
        mechanism_classifier({"rule": "nearest_centroid", "names": ["a", "b"],
                              "centroids": [[1.0, 0.0]]}, np.zeros(0))
    names, c = mechanism_classifier({"rule": "nearest_centroid", "names": ["a", "b"],
                                     "centroids": [[0.9, 0.1], [0.1, 0.9]],
                                     "rigid_modes": 2}, np.zeros(0))
    # centroids over (rigid modes 1 + 2, mode 3): (0.5 + 0.4, 0.1) is a, (0.1, 0.9) is b
    assert names == ("a", "b") and c([0.5, 0.4, 0.1]) == "a" and c([0.05, 0.05, 0.9]) == "b"


def test_sample_cli_with_drafted_panels(bah_draft, nastran_dir: Path, tmp_path: Path,  # type: ignore[no-untyped-def]
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """`flutterrisk sample DECK --panels FILE`: the drafted side file outside the deck's
    folder (the issue's failing command, now with --panels); without it, the message
    says how to get one."""
    bah = str(nastran_dir / "bah_plane" / "bah_plane.bdf")
    assert main(["sample", bah, "--n-runs", "2", "--out", str(tmp_path / "x.nc")]) == 1
    assert "draft one with `flutterrisk init bah_plane.bdf`" in capsys.readouterr().err
    out = tmp_path / "runs.nc"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(["sample", bah, "--panels", str(bah_draft.side_file), "--n-runs", "3",
                   "--out", str(out), "--no-progress"])
    assert rc == 0
    assert f"{out}: 3 runs (3 ok" in capsys.readouterr().out


@pytest.mark.e2e
def test_job_on_drafted_0012_pknl(draft0012, nastran_dir: Path,  # type: ignore[no-untyped-def]
                                  tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """init -> `flutterrisk run` on the PKNL deck, every stage (small Monte Carlo and life
    sizes; the fleet's PyMC cross-check at the job's default 2 x 500 draws, which its
    convergence check needs: ESS >= 400): exit 0, i.e. the cross-check converged (before
    the measured aircraft was sampled non-centred for COV_X <= e it did not: r_hat 1.023,
    ESS 196, exit 3). The job's nominal is `flutterrisk flutter` on the deck, its design
    margin the matched EAS over V_D, and the virtual tests (matched EAS) scatter about
    that margin."""
    base = draft0012.job_file.parent
    text = draft0012.job_file.read_text()
    for k in ("deck", "panels"):
        line = next(x for x in text.splitlines() if x.startswith(f"{k} = "))
        rel = line.split('"')[1]
        text = text.replace(line, f'{k} = "{(base / rel).resolve()}"')
    text = text.replace('cov_x = "virtual_tests"\n', 'cov_x = "virtual_tests"\nfleets = 20\n'
                        "aircraft = 20\nreplicates = 4\n")
    text += ("\n[life]\nlives = 500\ninspection_intervals = [6000.0]\n"
             "\n[margins]\nvalues = [1.15, 1.3]\nlives = 500\n")
    job = tmp_path / "job.toml"
    job.write_text(text)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(["run", str(job), "--out", str(tmp_path / "out"), "--no-progress",
                   "--no-report", "--json", str(tmp_path / "res.json")])
    printed = capsys.readouterr().out
    s = json.loads((tmp_path / "res.json").read_text())
    diag = s["fleet"]["bayes"]["diagnostics"]
    assert rc == 0, (printed, diag)
    assert diag["passed"] and diag["max_rhat"] <= 1.01 and diag["min_ess_bulk"] >= 400
    assert s["virtual_tests"]["n_runs"] == 20 == s["virtual_tests"]["flutter_speed"]["n"]
    assert s["surrogate"]["too_few_runs"].startswith("trained on 15 runs")
    out = tmp_path / "flutter.json"
    assert main(["flutter", str(nastran_dir / "two_mode_flutter" / "0012_flutter.bdf"),
                 "--quiet", "--json", str(out)]) == 0
    ref = min(p["velocity"] for sc in json.loads(out.read_text())["subcases"]
              for p in sc["flutter_points"])
    assert s["model"]["critical"]["velocity"] == pytest.approx(ref, rel=1e-8)  # same solver
    margin = draft0012.nominal["chain"]["speed"] / 70.0
    assert s["model"]["design_margin"] == pytest.approx(margin, rel=1e-5)
    fs = s["virtual_tests"]["flutter_speed"]
    # V_f/V_D of the runs about the nominal margin: within 3 standard errors plus the
    # matched search's 1e-3
    assert abs(fs["mean"] / margin / 70.0 - 1) < 3 * fs["cov"] / np.sqrt(fs["n"]) + 1e-3
    assert s["life"]["damage"] == "none: the side file has no damage zone"
    assert s["life"]["damaged"]["pof"] == s["life"]["undamaged"]["pof"]


def _pk_copy_of_0012(nastran_dir: Path, tmp_path: Path) -> Path:
    """0012_flutter.bdf as a PK deck: FLUTTER 50 PK at density 1.225 kg/m^3 (AERO RHOREF
    is 1: FLFACT densities are kg/m^3), Mach 0.5, TAS 40 to 200 m/s."""
    import shutil

    src = nastran_dir / "two_mode_flutter"
    tmp_path.mkdir(parents=True, exist_ok=True)
    for f in ("0012_flutter.bdf", "aero_cards.inc", "rigid_modes.inc", "geom.inc"):
        shutil.copy(src / f, tmp_path / f)
    aero = (tmp_path / "aero_cards.inc").read_text()
    assert "FLUTTER       50    PKNL" in aero
    (tmp_path / "aero_cards.inc").write_text(aero.replace("FLUTTER       50    PKNL",
                                                          "FLUTTER       50    PK  "))
    (tmp_path / "flutter_cards.inc").write_text(
        "FLFACT,51,1.225\nFLFACT,52,.5\nFLFACT,53,40.,THRU,200.,17\n")
    return tmp_path / "0012_flutter.bdf"


def test_matched_point_on_request(nastran_dir: Path, tmp_path: Path) -> None:
    """A PK deck on one Mach, --matched: the virtual tests give the matched-point EAS,
    the same flutter as the PKNL deck 0012_flutter.bdf (matched automatically) at the
    same Mach; both are the matched search's (eas_tol 1e-3 relative, default)."""
    deck_pk = _pk_copy_of_0012(nastran_dir, tmp_path / "pk")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d_pk = draft_job(deck_pk, tmp_path / "a", v_dive=70.0, n_runs=10, length_unit_m=1.0,
                         pilot=0, matched=True)
        d_nl = draft_job(nastran_dir / "two_mode_flutter" / "0012_flutter.bdf",
                         tmp_path / "b", v_dive=70.0, n_runs=10, length_unit_m=1.0, pilot=0)
        with pytest.raises(InputError, match="SI units"):
            draft_job(deck_pk, tmp_path / "c", v_dive=70.0, length_unit_m=0.0254, pilot=0,
                      matched=True)
    side = json.loads(d_pk.side_file.read_text())
    assert side["matched"] is True and side["speed_kind"] == "EAS"
    eas_pk, eas_nl = d_pk.nominal["chain"]["speed"], d_nl.nominal["chain"]["speed"]
    assert eas_pk == pytest.approx(eas_nl, rel=2e-3)  # two searches, each to 1e-3
    # the PK deck's own crossing is at its one density (sea level), TAS = EAS there
    assert d_pk.nominal["deck"]["speed"] != pytest.approx(eas_pk, rel=1e-2)
    assert any("matched point at Mach 0.5 (asked" in a and "density ratio" in a
               for a in d_pk.assumptions)
    assert load_config(d_pk.job_file)["model"]["design_margin"] == pytest.approx(
        eas_pk / 70.0, rel=1e-5)


def test_matched_point_refused_where_the_deck_cannot_match(nastran_dir: Path,
                                                           tmp_path: Path) -> None:
    """bah_plane's FLUTTER 502 (Mach 0.2): the nominal flutters near 396 m/s EAS, but
    Mach 0.2 reaches 450 m/s EAS (the card's top speed) only at a density ratio near 20:
    no matched point in the card's range."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match=r"--matched: no matched flutter point of the "
                                             r"nominal at Mach 0.2 .*EAS 30 to 450 m/s"):
            draft_job(nastran_dir / "bah_plane" / "bah_plane.bdf", tmp_path, v_dive=300.0,
                      fmethod=502, pilot=0, matched=True)


def test_init_and_sample_a_pcomp_deck(nastran_dir: Path, tmp_path: Path) -> None:
    """0012_flutter.bdf with its PSHELL replaced by a PCOMP of four MAT8 plies (same mass
    per area, 4 x 2.5 mm at 2800 kg/m^3 = 28 kg/m^2): init drafts one laminate panel of
    4 plies; the sampler's nominal is the deck's matched flutter; the runs scatter."""
    import shutil

    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    src = nastran_dir / "two_mode_flutter"
    for f in ("0012_flutter.bdf", "aero_cards.inc", "flutter_cards.inc", "rigid_modes.inc",
              "geom.inc"):
        shutil.copy(src / f, tmp_path / f)
    geom = (tmp_path / "geom.inc").read_text()
    old = "PSHELL   1       1      .01      1               1\n"
    assert old in geom
    pcomp = ("PCOMP,1\n,2,.0025,0.,YES,2,.0025,90.,YES\n,2,.0025,90.,YES,2,.0025,0.,YES\n"
             "MAT8,2,1.4+11,1.0+10,.3,5.0+9,,,2800.\n")
    (tmp_path / "geom.inc").write_text(geom.replace(old, pcomp))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        d = draft_job(tmp_path / "0012_flutter.bdf", tmp_path / "job", v_dive=70.0,
                      n_runs=10, length_unit_m=1.0, pilot=0)
    side = json.loads(d.side_file.read_text())
    p = side["panels"]["PCOMP_1"]
    assert p["kind"] == "laminate" and p["plies"] == 4 and len(p["elements"]) == 84
    assert side["random_field"]["laminate"]["t"]["panel_cov"] == 0.03
    # 4 plies x 4 properties x (panel mean + 2 KL terms)
    assert d.nominal["n_features"] == 4 * 4 * 3
    eas_deck = d.nominal["deck"]["speed"] * np.sqrt(0.39376709 / 1.225)
    assert d.nominal["chain"]["speed"] == pytest.approx(eas_deck, rel=2e-3)
    ev = TailEvaluator(tmp_path / "0012_flutter.bdf", side_file=d.side_file)
    runs = [ev(i) for i in range(3)]
    assert all(r.status == "ok" for r in runs)
    v = np.array([r.flutter_speed for r in runs])
    assert np.all(v != d.nominal["chain"]["speed"]) and np.ptp(v) > 0


def test_panel_rules_are_job_keys_applied_by_run(nastran_dir: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """`init --panel` writes the rule into job.toml ([[panels]]), the side file keeps the
    per-card panels; `run` applies the job's rules (and a rule's cov, and
    [random_field]) over the side file, and the sampler's features are those panels'.
    Bad rules: one line each, before any stage runs."""
    import tomllib

    from flutterrisk.virtual_tests.store import load_store

    bah = str(nastran_dir / "bah_plane" / "bah_plane.bdf")
    d = tmp_path / "job"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["init", bah, "--out", str(d), "--fmethod", "502", "--v-dive", "300",
                     "--n-runs", "10", "--pilot", "0", "--workers", "1",
                     "--panel", "spar=pid:201-203"]) == 0
    assert "panel 'spar' by rule 'pid:201-203': 3 bar elements" in capsys.readouterr().out
    side = json.loads((d / "bah_plane_panels.json").read_text())
    assert list(side["panels"]) == [f"PBAR_{p}" for p in range(201, 206)] + ["CONM2"]
    text = (d / "job.toml").read_text()
    assert '[[panels]]\nname = "spar"\npids = "201-203"\n' in text
    assert tomllib.loads(text)["panels"] == [{"name": "spar", "pids": "201-203"}]
    # the user edits the job: a COV for the rule's panel, a COV for every CONM2
    text = text.replace('pids = "201-203"\n', 'pids = "201-203"\ncov = {e = {panel_cov = '
                        '0.05}}\n') + "[random_field.conm2]\nmass = {element_cov = 0.03}\n"
    (d / "job.toml").write_text(text)
    cfg = load_config(d / "job.toml")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(cfg, tmp_path / "out", progress=False,
                      stages=("model", "virtual_tests"))
    jr = res.summary["model"]["job_rules"]
    assert jr["applied"] == ["panel 'spar' by rule 'pid:201-203': 3 bar elements, cov e "
                             "panel_cov 0.05",
                             "random_field.conm2.mass: element_cov 0.03 (over the side file's)"]
    used = json.loads((tmp_path / "out" / "job_side_file.json").read_text())
    assert list(used["panels"]) == ["spar", "PBAR_204", "PBAR_205", "CONM2"]
    assert used["panels"]["spar"]["elements"] == [101, 102, 103]
    assert used["random_field"]["conm2"]["mass"]["element_cov"] == 0.03
    ds = load_store(cfg.path("virtual_tests", "store"))
    feats = [str(f) for f in ds["feature"].values]
    assert "spar.e.mean" in feats and "PBAR_201.e.mean" not in feats
    assert "PBAR_204.area.mean" in feats
    # bad rules, one line each (exit 1), named by the job config key
    for extra, msg in [
        ('[[panels]]\nname = "tip"\npids = "203-205"\n',
         "job config: panels tip: the rule 'pid:203-205' selects elements 103 that rule "
         "'spar' selects too (1 elements); an element belongs to one panel: narrow one rule"),
        ('[[panels]]\nname = "tip"\npids = "7"\n',
         "job config: panels tip: no element of a varied panel meets the rule 'pid:7'"),
        ('[[panels]]\nname = "tip"\nelements = "105-104"\n',
         "job config: panels[1] 'tip': elements: range '105-104' runs backwards"),
        ('[[damage_zones]]\nname = "skin"\npids = "201"\n',
         "job config: damage zone 'skin': the deck has no shell elements (CQUAD4, CTRIA3): "
         "damage zones "
         "need skins"),
        ('[[panels]]\nname = "tip"\npids = "204"\ncov = {x = {panel_cov = 0.1}}\n',
         "job config: panels.tip.cov.x: unknown property of a bar panel; known ['area', "
         "'e']"),
    ]:
        (d / "bad.toml").write_text(text + extra)
        assert main(["run", str(d / "bad.toml"), "--out", str(tmp_path / "bad"),
                     "--no-progress"]) == 1
        err = capsys.readouterr().err.strip()
        assert err == f"flutterrisk run: error: {msg}"


def test_store_top_speed_of_a_pk_deck(bah_draft, nastran_dir: Path) -> None:  # type: ignore[no-untyped-def]
    """A PK deck not matched: the store's v_max is the top of the analysed FLFACT (bah's
    FLUTTER 502: FLFACT 6, 30 to 450 m/s), so runs without a crossing below it are
    censored 'V > 450' for the surrogate instead of refused."""
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    deck = nastran_dir / "bah_plane" / "bah_plane.bdf"
    ev = TailEvaluator(deck, side_file=bah_draft.side_file)
    assert ev.matched_settings() is None
    assert ev.identity()["v_max"] == 450.0
