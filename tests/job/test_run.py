"""``flutterrisk.job.run_job`` on the shipped tail-gen 2 demo store and surrogate.

The fast test runs every stage but the PyMC one on ``tests/job/tiny_job.toml`` (small
sizes: its numbers are checked for consistency between stages and against the store and
the deck's side file, not for accuracy); the slow tests run the whole tiny job (PyMC
included) and the shipped default job (``make demo``), the latter within its 10-minute
budget. The demo store ``models/tail/demo/runs2.nc`` (300 runs of ``tail2.bdf``, seed 13)
is independent of the shipped surrogate ``surrogates/tail2`` (trained on seed 11).
"""

from __future__ import annotations

import json
import math
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from flutterrisk.cli import main
from flutterrisk.errors import InputError
from flutterrisk.job import STAGES, load_config, run_job, stage_seed
from flutterrisk.job.run import headline
from flutterrisk.virtual_tests.store import load_store

#: runs the job (or the README's example) end to end
pytestmark = pytest.mark.e2e

ROOT = Path(__file__).resolve().parents[2]
TINY = Path(__file__).with_name("tiny_job.toml")
DEFAULT = ROOT / "models" / "tail" / "demo" / "tail_job.toml"
STORE = ROOT / "models" / "tail" / "demo" / "runs2.nc"
SURROGATE = ROOT / "surrogates" / "tail2"
FAST = ("model", "virtual_tests", "surrogate", "life", "margins")


def _relabelled_store(path: Path, deck: Path) -> Path:
    """A copy of the demo store labelled as made from ``deck`` (stages that read only its
    flutter speeds, e.g. the model stage's default margin on another deck)."""
    from flutterrisk.provenance import file_sha256

    ds = load_store(STORE).load()
    ds.attrs["deck_sha256"] = file_sha256(deck)
    ds.to_netcdf(path, engine="h5netcdf")
    return path


def _n_unresolved_quantiles(hd: dict) -> int:  # type: ignore[type-arg]
    """Rows of ``life.headline`` whose median/band runs are not resolved."""
    return sum(hd[d][w].get("quantiles_resolved") is False
               for d in ("with_damage", "without_damage") for w in ("prior", "posterior"))


@pytest.fixture(scope="module")
def fast_job(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("job")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_job(TINY, out, progress=False, stages=FAST)


def test_model_stage_tail2_margin_from_config_and_side_file(fast_job) -> None:  # type: ignore[no-untyped-def]
    m = fast_job.summary["model"]
    side = json.loads((ROOT / "models" / "tail" / "tail2_panels.json").read_text())
    assert m["v_dive"] == side["v_dive"] == 185.2
    assert m["v_dive_source"] == "tail2_panels.json v_dive"
    # tail2.bdf is a matched-point deck (EAS): its own lowest crossing (DeckAnalysis,
    # 313.3 m/s at 27.95 Hz, 2026-12-23) is not the design point; the config gives 1.96
    assert m["design_margin"] == 1.96 and m["design_margin_source"] == "config model.design_margin"
    assert m["critical"]["velocity"] == pytest.approx(313.29, abs=0.05)
    assert m["critical"]["frequency_hz"] == pytest.approx(27.95, abs=0.01)
    # the design point: the nominal design at the matched point M 0.89 (EAS), on the
    # virtual tests' chain; 360.926 m/s at 27.936 Hz, torsion-rudder, computed with
    # virtual_tests.design_point at c35848f (2026-12-24), held to the matched search's
    # tolerance (tests/virtual_tests/test_matched_pins.py)
    from virtual_tests.test_matched_pins import FREQ_RTOL, SPEED_RTOL

    dp = m["design_point"]
    assert dp["velocity"] == pytest.approx(360.926, rel=SPEED_RTOL + 1e-6)
    assert dp["frequency_hz"] == pytest.approx(27.9355, rel=FREQ_RTOL + 2e-6)
    assert dp["mechanism_class"] == "torsion_rudder" and dp["mach"] == 0.89
    assert dp["margin"] == pytest.approx(dp["velocity"] / m["v_dive"], rel=1e-15)
    # the demo store's runs scatter around it: their median V_f / V_D (1.95) within 1 %
    v = load_store(STORE)["flutter_speed"].values
    assert float(np.nanmedian(v)) / m["v_dive"] == pytest.approx(dp["margin"], rel=0.01)
    assert len(m["modes"]) >= 8
    f = [r["frequency_hz"] for r in m["modes"]]
    assert f == sorted(f)


def test_model_stage_default_margin_is_the_decks_crossing(tmp_path: Path) -> None:
    """Without model.design_margin: the deck's lowest crossing over the side file's V_D."""
    deck = ROOT / "models" / "tail" / "tail.bdf"
    raw = {"model": {"deck": str(deck)},
           "virtual_tests": {"store": str(_relabelled_store(tmp_path / "r.nc", deck))}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = run_job(raw, tmp_path / "out", progress=False, stages=("model",)).summary["model"]
    side = json.loads((ROOT / "models" / "tail" / "tail_panels.json").read_text())
    assert m["v_dive"] == side["v_dive"] and m["v_dive_source"] == "tail_panels.json v_dive"
    assert m["design_margin"] == pytest.approx(m["critical"]["velocity"] / m["v_dive"])
    assert m["design_margin_source"] == "deck: lowest flutter crossing / V_D"
    assert m["design_point"] is None  # tail-gen 1.1 is a p-k deck, not a matched point
    # README "composite tail (tail-gen 1.1): nominal flutter 415.8 m/s at 13.1 Hz, margin 1.50"
    assert m["critical"]["velocity"] == pytest.approx(415.8, abs=0.1)
    assert m["critical"]["frequency_hz"] == pytest.approx(13.1, abs=0.05)


def test_virtual_test_stage_is_the_store(fast_job) -> None:  # type: ignore[no-untyped-def]
    vt = fast_job.summary["virtual_tests"]
    ds = load_store(STORE)
    v = ds["flutter_speed"].values
    assert vt["n_runs"] == v.size == 300 and not vt["regenerated"]
    assert vt["attrs"]["seed"] == 13  # independent of the surrogate's seeds 11 and 12
    assert vt["flutter_speed"]["mean"] == pytest.approx(float(np.nanmean(v)), rel=1e-12)
    assert sum(s["n"] for s in vt["by_mechanism"].values()) == vt["flutter_speed"]["n"]
    # both mechanisms of tail-gen 2 are critical in some runs (models/tail/demo/README.md:
    # torsion-rudder 235, bending-torsion 65)
    assert {k: s["n"] for k, s in vt["by_mechanism"].items()} == {
        "bending_torsion": 65, "torsion_rudder": 235}
    assert vt["flutter_speed"]["mean_over_vd"] == pytest.approx(
        vt["flutter_speed"]["mean"] / fast_job.summary["model"]["v_dive"])


def test_surrogate_stage_on_an_independent_store(fast_job) -> None:  # type: ignore[no-untyped-def]
    """The shipped surrogate was trained on another store: every demo run is held out."""
    from flutterrisk.surrogates.artifact import card_metrics, load_surrogate
    from flutterrisk.surrogates.data import from_store

    su = fast_job.summary["surrogate"]
    assert su["trained_on_this_store"] is False and not su["holdout_split_recovered"]
    assert not su["retrained"] and su["estimator"].endswith("MinOfExpertsGP")
    card = json.loads((SURROGATE / "card.json").read_text())
    assert su["card_metrics"] == card["metrics"] and su["model_sha256"] == card["model_sha256"]
    sm = su["store_metrics"]
    assert sm["n"] == 300 and sm["n_per_mechanism"] == {"bending_torsion": 65,
                                                        "torsion_rudder": 235}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        again = card_metrics(load_surrogate(SURROGATE).model, from_store(STORE)).to_dict()
    assert sm == again  # the same card_metrics of the same model on the same runs
    # issue 11's targets on this independent held-out set (measured 2026-12-23: Q2
    # 0.954 / 0.946, accuracy 0.953, KS 0.063; the KS 95 % point at n = 300 is 0.078)
    assert min(sm["q2"].values()) > 0.9 and sm["class_accuracy"] > 0.95
    assert sm["ks_distance"] < 0.078
    pp = su["pof_at_design_margin"]
    # the same margin (1.96): [E9] with the runs' KDE and with the surrogate population
    # (measured 5.2e-57 and 1.6e-57) agree to within a factor 100
    assert pp["margin"] == 1.96
    assert 0 < pp["direct_runs_kde"]["value"] < 1e-40
    assert 0 < pp["surrogate_population"]["value"] < 1e-40
    lr = abs(pp["direct_runs_kde"]["log_value"] - pp["surrogate_population"]["log_value"])
    assert lr < math.log(100.0)


def test_fixed_surrogate_is_not_retrained_by_regenerate(tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """surrogate.regenerate = false: ``--regenerate`` reads the artifact, never rewrites
    it (the store's resampling is stubbed out: this test is about the surrogate)."""
    import shutil

    from flutterrisk.virtual_tests import campaign

    art = tmp_path / "tail2"
    shutil.copytree(SURROGATE, art)
    before = {f.name: f.read_bytes() for f in art.iterdir()}
    called: list[Path] = []
    monkeypatch.setattr(campaign, "sample_store", lambda deck, store, **kw: called.append(
        store))
    raw = {"model": {"deck": str(ROOT / "models" / "tail" / "tail2.bdf"), "design_margin": 1.96},
           "virtual_tests": {"store": str(STORE)},
           "surrogate": {"artifact": str(art), "regenerate": False}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(raw, tmp_path / "out", progress=False, regenerate=True,
                      stages=("model", "virtual_tests", "surrogate"))
    assert called == [STORE]  # the store would have been resampled
    assert not res.summary["surrogate"]["retrained"]
    assert {f.name: f.read_bytes() for f in art.iterdir()} == before
    raw["surrogate"]["artifact"] = str(tmp_path / "missing")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match=r"surrogate.artifact .*missing.* not found"):
            run_job(raw, tmp_path / "out2", progress=False,
                    stages=("model", "virtual_tests", "surrogate"))


def test_life_and_margin_stages(fast_job) -> None:  # type: ignore[no-untyped-def]
    """Issue 22 sec. 2: the life POF over Y (V0 = m Y U, U the surrogate population), prior
    and posterior, with and without damage, in ``life.headline``; without damage the
    Monte Carlo is checked against the closed form over the same law (``z_mcse``)."""
    li = fast_job.summary["life"]
    assert li["margin"] == 1.15  # m of V0 = m Y U: the design case's certification margin
    assert [r["instrumental_interval_fh"] for r in li["inspection"]] == [None, 6000.0, 24000.0]
    assert li["undamaged"]["damages_per_life"] == 0.0 and li["damaged"]["damages_per_life"] > 0
    hd = li["headline"]
    assert hd["x_population"] == "surrogate"
    keys = {"mean", "mcse", "pareto_k", "median", "ci_low", "ci_high", "method"}
    for dmg in ("with_damage", "without_damage"):
        for which in ("prior", "posterior"):
            r = hd[dmg][which]
            assert keys <= set(r), (dmg, which)
            assert r["mean"] > 0 and r["mcse"] >= 0
    # without damage the median and interval are the closed form at Y's quantiles, ordered;
    # with damage they are Monte Carlo runs of 500 lives here, each with its own error
    for which in ("prior", "posterior"):
        r = hd["without_damage"][which]
        assert r["ci_low"] <= r["median"] <= r["ci_high"]
        assert len(hd["with_damage"][which]["quantile_mcse"]) == 3
    for which in ("prior", "posterior"):
        nd = hd["without_damage"][which]
        assert abs(nd["z_mcse"]) < 3, (which, nd)
    # a median/band whose runs at Y's quantiles are not resolved is never printed as a
    # value (0012's drafted job printed a band with its lower end above its upper)
    text = "\n".join(headline(fast_job))
    for dmg, lab in (("with_damage", "with damage"), ("without_damage", "without")):
        line = next(t for t in text.splitlines() if t.startswith(f"life POF {lab},"))
        for which in ("prior", "posterior"):
            r = hd[dmg][which]
            shown = f"median {r['median']:.1e} (90 % {r['ci_low']:.1e} .. {r['ci_high']:.1e})"
            assert (shown in line) == (r.get("quantiles_resolved") is not False), (dmg, which)
    n_unresolved = _n_unresolved_quantiles(hd)
    assert text.count("median and 90 % band NOT RESOLVED") == n_unresolved
    # the flight test lowers the fleet's risk
    assert hd["without_damage"]["posterior"]["mean"] < hd["without_damage"]["prior"]["mean"]
    rows = fast_job.summary["margins"]["rows"]
    assert [r["margin"] for r in rows] == [1.15, 1.4]
    for key in ("pof_fleet_prior_quadrature", "pof_life_undamaged", "pof_e9_y1",
                "pof_fleet_analysis_only"):
        assert rows[0][key] > rows[1][key] > 0, key  # more margin, less risk
    # no damage: the life POF is [E10] with the damping growth, which only raises V_f
    for r in rows:
        assert r["pof_life_undamaged"] <= r["pof_fleet_prior_quadrature"]
    assert fast_job.summary["margins"]["x_population"] == "surrogate"


def test_margins_resolved_or_marked(fast_job) -> None:  # type: ignore[no-untyped-def]
    """Issue 25 sec. 4: each margins POF is covered by the validation runs or marked not
    resolved (active learning is off in the tiny job), in summary.json and the headline;
    the design margin for the target POF is computed with its interval."""
    from flutterrisk.bayes.margins import POF_COLUMNS, reported_value

    m = fast_job.summary["margins"]
    cv = m["coverage"]
    # the shipped surrogate was trained on another store: the job's 300 runs validate it
    assert cv["n_runs"] == fast_job.summary["virtual_tests"]["n_runs"] == 300
    assert "held out for the surrogate" in cv["source"]
    v = np.sort(load_store(STORE)["flutter_speed"].values)
    scale = m["active_learning"]["v_scale"]
    assert cv["u_cut"] == pytest.approx(v[cv["k"] - 1] / scale, rel=1e-12)
    assert m["active_learning"]["enabled"] is False
    marked = {(x["margin"], x["column"]) for x in m["not_resolved"]}
    for r in m["rows"]:
        for k in POF_COLUMNS:
            st = r["resolution"][k]
            assert st["status"] in ("covered", "not_resolved"), (r["margin"], k)
            assert (st["status"] == "covered") == (st["u_share_below"] <= cv["max_share"]
                                                   and r["reported"][k] is not None)
            assert ((r["margin"], k) in marked) == (reported_value(r, k) is None)
        # [E9] at Y = 1 rests on U below the runs at these margins (3.6e-6 at 1.15)
        assert r["resolution"]["pof_e9_y1"]["status"] == "not_resolved"
        assert "active learning off" in r["resolution"]["pof_e9_y1"]["reason"]
    text = "\n".join(headline(fast_job))
    line = next(t for t in text.splitlines() if t.startswith("POF vs margin"))
    for r in m["rows"]:
        v_ = reported_value(r, "pof_life_damaged")
        assert f"{r['margin']:g}: " + ("NOT RESOLVED" if v_ is None else f"{v_:.1e}") in line
    assert "active learning off (margins.active)" in text
    tg = m["design_margin_for_target"]
    assert tg["target_pof"] == 1e-7 and tg["of"] == "life_damaged"
    if tg["found"]:
        assert tg["margin_ci"][0] <= tg["margin"] <= tg["margin_ci"][1]
        assert tg["status"] in ("covered", "not_resolved")
    assert "design margin for POF 1e-07 (life damaged)" in text


def test_life_damage_model_is_the_decks_damage_surrogate(fast_job) -> None:  # type: ignore[no-untyped-def]
    # issue 23: tail-gen 2 has a shipped damage surrogate (surrogates/tail2_damage),
    # so the life stages use it, not the assumed rule of mixtures
    de = fast_job.summary["life"]["damage_effect"]
    assert de["source"] == "surrogate:tail2_damage" and de["assumption"] is None
    h = de["hole_150mm"]
    assert h["zone"] == "fin_box_skins" and h["n_locations"] == 320
    assert h["worst_ratio"] <= h["mean_ratio"] and h["sd_ratio"] >= 0
    # the table's interpolation error (measured when it is built, 512 random damages)
    # in RMS stays below the surrogate's own held-out RMSE, so tabulating adds less
    # than the surrogate already misses. Its largest value is of the RMSE's size
    # (0.0079 against 0.0072, 2026-12-24): the element sensitivities change steeply
    # between rudder-spar stations (a cut web drops V by 2-15 % depending on the
    # station), which 129 spanwise nodes blur
    assert de["interpolation_rms"] < de["surrogate_metrics"]["rmse_pct"] / 100
    assert de["interpolation_error"] < 2 * de["surrogate_metrics"]["rmse_pct"] / 100
    hl = fast_job.summary["life"]["heaviest_lives"]
    assert len(hl["lives"]) == 3
    for r in hl["lives"]:
        assert np.isfinite(r["ratio_direct"]) and r["ratio_surrogate"] > 0
    xm = fast_job.summary["margins"]["extra_margin_for_damage"]
    assert xm["ci_low"] <= xm["value"] <= xm["ci_high"]
    assert fast_job.summary["margins"]["damage_model"] == de["source"]


def test_outputs_written(fast_job) -> None:  # type: ignore[no-untyped-def]
    out = fast_job.out_dir
    doc = json.loads((out / "summary.json").read_text())
    assert [f["file"] for f in doc["figures"]] == [f.file for f in fast_job.figures]
    for f in fast_job.figures:
        assert (out / f.file).stat().st_size > 5000
    prov = doc["provenance"]
    assert prov["deck_sha256"] == doc["model"]["deck_sha256"]
    assert prov["seeds"]["life"] == stage_seed(7, "life") != stage_seed(7, "margins")
    assert prov["versions"]["numpy"] == np.__version__
    assert "fleet" not in doc and set(doc["elapsed_s"]) == {*FAST, "total"}


def test_result_reloads_and_renders(fast_job) -> None:  # type: ignore[no-untyped-def]
    from flutterrisk.job import JobResult
    from flutterrisk.report import write_report

    back = JobResult.load(fast_job.out_dir)
    assert back.figures == fast_job.figures
    assert back.to_dict() == json.loads((fast_job.out_dir / "summary.json").read_text())
    html = write_report(back).read_text()
    assert html.count("data:image/png;base64,") == len(fast_job.figures)
    # the life table marks unresolved medians/bands instead of printing them
    hd = back.summary["life"]["headline"]
    n_unresolved = _n_unresolved_quantiles(hd)
    assert html.count('<td colspan="2"><span class="warn">not resolved</span></td>') == n_unresolved
    assert 'id="fleet"' not in html and 'id="margins"' in html


def test_store_of_another_deck_is_refused(tmp_path: Path) -> None:
    ds = load_store(STORE).load()
    ds.attrs["deck_sha256"] = "0" * 64
    ds.to_netcdf(tmp_path / "other.nc", engine="h5netcdf")
    raw = {"model": {"deck": str(ROOT / "models" / "tail" / "tail.bdf")},
           "virtual_tests": {"store": str(tmp_path / "other.nc")}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(InputError, match=r"made from another deck.*--regenerate"):
            run_job(raw, tmp_path / "out", progress=False, stages=("model",))


def test_design_margin_given_in_the_config(tmp_path: Path) -> None:
    """``model.design_margin`` replaces the deck's crossing (PKNL decks matched in EAS)."""
    raw = {"model": {"deck": str(ROOT / "models" / "tail" / "tail2.bdf"), "design_margin": 1.4,
                     "v_dive": 250.0},
           "virtual_tests": {"store": str(STORE)}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(raw, tmp_path, progress=False, stages=("model",))
    m = res.summary["model"]
    assert m["design_margin"] == 1.4 and m["design_margin_source"] == "config model.design_margin"
    assert m["v_dive"] == 250.0 and m["v_dive_source"] == "config model.v_dive"
    vt = res.summary["virtual_tests"]
    assert vt["flutter_speed"]["mean_over_vd"] == pytest.approx(vt["flutter_speed"]["mean"] / 250)


def test_unknown_stage_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"unknown stages \['fleat'\]"):
        run_job(TINY, tmp_path, progress=False, stages=("fleat",))


def test_fleet_stage_headline_keys(tmp_path: Path) -> None:
    """Issue 22: ``fleet.headline`` (machines read it): the prior POF by quadrature, the
    posterior POF with MCSE, k-hat, median and CI, the X population; the Monte Carlo only
    as a cross-check with its ``resolved`` flag; one definition of Y (``ratio``: the
    design's margin factor 1.96 / 1.15 scales both the mean and the sd of 0.9, 0.09)."""
    from flutterrisk.bayes.grid import TabulatedX, prior_pof_quadrature
    from flutterrisk.surrogates.artifact import load_surrogate
    from flutterrisk.surrogates.population import population_from_deck

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(TINY, tmp_path, stages=("fleet",), progress=False)
    fl = res.summary["fleet"]
    # the keys of the fleet stage's summary dict before FleetPof had typed fields
    # (bayes/fleet_pof.py fleet_pof at commit 0b62d26)
    assert list(fl) == ["headline", "x_population", "comparison", "design_case", "tests",
                        "monte_carlo", "grid", "bayes", "diagnostics_table",
                        "posterior_netcdf"]
    dc = fl["design_case"]
    k = 1.96 / 1.15
    assert dc["y_scaling"] == "ratio"
    assert dc["y_mean"] == pytest.approx(0.9 * k) and dc["y_std"] == pytest.approx(0.09 * k)
    hd = fl["headline"]
    assert hd["x_population"] == "surrogate" and hd["airspeed"] == "flaps_retracted"
    assert set(hd["prior_pof"]) == {"value", "method"}
    assert hd["prior_pof"]["method"].startswith("quadrature")
    # the same population rebuilt from its seed (the summary's) gives the same prior POF
    xp = fl["x_population"]
    ds = load_store(STORE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pop = population_from_deck(load_surrogate(SURROGATE), str(ROOT / "models" / "tail" /
                                   "tail2.bdf"), None, json.loads(ds.attrs["field_settings"]),
                                   xp["n_structures"], np.random.default_rng(xp["seed"]))
    ref = prior_pof_quadrature(dc["y_mean"], dc["y_std"], TabulatedX(pop.law))
    assert hd["prior_pof"]["value"] == pytest.approx(ref.value, rel=1e-9)
    # its mean and COV beside the runs' (1.9594 V_D, 3.18 %)
    assert xp["mean_over_vd"] == pytest.approx(xp["runs"]["mean_over_vd"], rel=0.01)
    # the error over the structural variants: prior resolved, posterior carried by a few
    pe = hd["population_error"]
    assert pe["prior"]["resolved"] and pe["prior"]["mean"] == pytest.approx(
        hd["prior_pof"]["value"], rel=1e-3)
    ft = hd["far_tail"]
    assert 0 <= ft["prior_fraction"] <= ft["posterior_fraction"] <= 1
    assert fl["comparison"]["runs_kde"]["prior_pof"] > 0
    po, pd = hd["posterior_pof"], hd["posterior_pof_draws"]
    keys = {"mean", "mcse", "pareto_k", "median", "ci_low", "ci_high", "method"}
    assert keys <= set(po) and keys <= set(pd)
    # fixed hyperparameters: the headline is the quadrature over the grid posterior, its
    # MCSE that of the population over its structural variants ...
    assert po["mean"] == fl["grid"]["posterior"]["pof_flaps_retracted"]["mean"]
    assert po["method"].startswith("quadrature") and po["mcse"] == pe["posterior"]["mcse"]
    assert po["ci_low"] <= po["median"] <= po["ci_high"]
    # ... and the Rao-Blackwellised PyMC draws (the Normal-X model) its cross-check, with
    # MCSE and k-hat, against that model's own exact grid
    assert pd["mcse"] > 0 and pd["pareto_k"] is not None and pd["z_mcse"] is not None
    assert "Normal" in pd["model"] and "not the headline's model" in pd["model"]
    for st in ("analysis_only", "flight_tested"):
        c = hd["monte_carlo_cross_check"][st]
        assert isinstance(c["resolved"], bool)
        # 20 fleets cannot show their tail: never reported as resolved
        assert c["pareto_k"] is None and not c["resolved"]
    text = "\n".join(headline(res))
    assert f"analysis only: {hd['prior_pof']['value']:.3e} (quadrature" in text
    assert "cross-check, Monte Carlo 20 x 20" in text and "NOT RESOLVED" in text
    doc = json.loads((tmp_path / "summary.json").read_text())
    assert doc["fleet"]["headline"]["posterior_pof"]["mean"] == pytest.approx(po["mean"])


# ----------------------------------------------------------------------------- slow
@pytest.mark.slow
def test_tiny_job_all_stages_through_the_cli(tmp_path: Path) -> None:
    js = tmp_path / "s.json"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        rc = main(["run", str(TINY), "--out", str(tmp_path), "--json", str(js),
                   "--no-progress"])
    doc = json.loads(js.read_text())
    fl = doc["fleet"]
    # tiny sizes (100 draws): exit 3 when the diagnostics say so, else 0
    assert rc == (0 if fl["bayes"]["diagnostics"]["passed"] else 3)
    post, grid = fl["bayes"]["posterior"], fl["grid"]["posterior"]
    # the PyMC posterior of Y agrees with the exact grid posterior (same prior and tests)
    assert post["y"]["mean"] == pytest.approx(grid["y"]["mean"], abs=4 * post["y"]["sd"] /
                                              math.sqrt(max(post["y"]["ess"], 1.0)) + 1e-3)
    assert set(fl["monte_carlo"]["bands"]) == {"analysis_only", "flight_tested"}
    idata = xr.open_dataset(fl["posterior_netcdf"], group="posterior", engine="h5netcdf")
    assert idata.sizes["chain"] == 2 and idata.sizes["draw"] == 100
    assert (tmp_path / "report.html").is_file()
    assert {f["section"] for f in doc["figures"]} >= {"fleet", "diagnostics"}


@pytest.mark.slow
def test_default_job_within_budget(tmp_path: Path) -> None:
    """The shipped job (what ``make demo`` runs) converges and stays under 10 minutes."""
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(load_config(DEFAULT), tmp_path, progress=False)
    wall = time.perf_counter() - t0
    assert wall < 600, f"default job took {wall:.0f} s"
    s = res.summary
    assert set(STAGES) <= set(s)
    assert s["fleet"]["bayes"]["diagnostics"]["passed"], s["fleet"]["bayes"]["diagnostics"]
    # the life POF of the tested fleet (X = Y U over its grid posterior of Y) with the damage
    # effect of the virtual tests (surrogates/tail2_damage) is a rare-event estimate for
    # every inspection programme (measured 7.7e-17 +- 33 % with the geometric damage
    # surrogate, 2.2e-15 +- 81 % with the physical one (2026-12-24), the programmes' SE 6 - 75 %,
    # 5e5 lives): checked to be positive and above the undamaged one only. The margins
    # curve (prior of Y) is resolved at every margin: SE 1.3 - 1.9 % of the POF measured
    # with 2e5 lives (2026-12-24)
    life = s["life"]
    vis = life["inspection"][0]
    assert vis["instrumental_interval_fh"] is None and vis["pof"] > 0
    assert 0 < life["undamaged"]["pof"] < life["damaged"]["pof"]
    for r in s["margins"]["rows"]:
        assert r["pof_life_damaged_se"] < 0.1 * r["pof_life_damaged"], r["margin"]
    assert life["damage_effect"]["source"] == "surrogate:tail2_damage"
    xm = s["margins"]["extra_margin_for_damage"]
    assert xm["ci_low"] <= xm["value"] <= xm["ci_high"]
    # the shipped surrogate on the demo store: every run held out (not trained on it)
    assert s["surrogate"]["trained_on_this_store"] is False
    assert s["surrogate"]["store_metrics"]["n"] == s["virtual_tests"]["n_runs"]


@pytest.mark.slow
def test_regenerate_makes_store_and_surrogate(tmp_path: Path) -> None:
    """``--regenerate``: the store is sampled and compacted, the surrogate trained, from
    the config's keys; a second run without the flag reads them back unchanged."""
    raw = {"model": {"deck": str(ROOT / "models" / "tail" / "tail.bdf")},
           "virtual_tests": {"store": str(tmp_path / "runs.nc"), "n_runs": 24, "seed": 3,
                             "workers": 2},
           "surrogate": {"artifact": str(tmp_path / "sur"), "model": "mixture",
                         "holdout": 0.25, "seed": 1}}
    stages = ("model", "virtual_tests", "surrogate")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = run_job(raw, tmp_path / "a", progress=False, regenerate=True, stages=stages)
        b = run_job(raw, tmp_path / "b", progress=False, stages=stages)
    assert a.summary["virtual_tests"]["regenerated"] and a.summary["surrogate"]["retrained"]
    assert not b.summary["virtual_tests"]["regenerated"]
    assert not b.summary["surrogate"]["retrained"]
    assert (tmp_path / "runs.nc").is_file() and not (tmp_path / "runs.nc.parts").exists()
    ds = load_store(tmp_path / "runs.nc")
    assert ds.sizes["run"] == 24 and int(ds.attrs["seed"]) == 3
    assert a.summary["virtual_tests"]["flutter_speed"] == b.summary["virtual_tests"][
        "flutter_speed"]
    assert a.summary["surrogate"]["model_sha256"] == b.summary["surrogate"]["model_sha256"]
    assert b.summary["surrogate"]["n_train"] == 18 and b.summary["surrogate"][
        "holdout_split_recovered"]


# ------------------------------------------------- many tested aircraft (issue 21)
def _posterior_of(n_aircraft: int, bad: tuple[int, ...] = ()) -> object:
    """A two-chain posterior shaped as the fleet model's (``y`` per fleet, ``x`` per fleet
    and aircraft); the aircraft in ``bad`` have chains offset by 3 sd (r_hat >> 1)."""
    from flutterrisk.bayes import compat

    rng = np.random.default_rng(5)
    x = rng.normal(size=(2, 200, 1, n_aircraft))
    for a in bad:
        x[1, :, 0, a] += 3.0
    return compat.from_dict({"posterior": {"y": rng.normal(size=(2, 200, 1)), "x": x}},
                            dims={"y": ["fleet"], "x": ["fleet", "aircraft"]},
                            coords={"fleet": ["tested"]})


def test_rank_plot_of_many_aircraft_draws_the_worst_mixed() -> None:
    """45 aircraft would be 46 panels, over ArviZ's cap of 40 (the traceback of issue 21):
    the rank plot draws y and the RANK_PLOT_AIRCRAFT aircraft of highest r_hat, and
    the aircraft whose chains disagree are among them."""
    from flutterrisk.bayes import compat
    from flutterrisk.bayes.figures import RANK_PLOT_AIRCRAFT
    from flutterrisk.bayes.figures import rank_aircraft as _rank_aircraft

    idata = _posterior_of(45, bad=(3, 17, 44))
    post = compat.group_dataset(idata)
    shown, n = _rank_aircraft(post)
    assert n == 45 and shown is not None and len(shown) == RANK_PLOT_AIRCRAFT
    assert {3, 17, 44} <= set(shown) and shown == sorted(shown)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fig = compat.rank_figure(idata, ["y", "x"], (10, 8),
                                 coords={"fleet": ["tested"], "aircraft": shown})
    assert len([ax for ax in fig.axes if ax.has_data()]) == 1 + RANK_PLOT_AIRCRAFT
    assert _rank_aircraft(compat.group_dataset(_posterior_of(RANK_PLOT_AIRCRAFT))) == \
        (None, RANK_PLOT_AIRCRAFT)  # up to the cap: every aircraft, no subset


@pytest.mark.slow
def test_fleet_stage_with_45_tested_aircraft(tmp_path: Path) -> None:
    """The fleet stage (PyMC included) with 45 tested aircraft of a 100-aircraft fleet:
    the rank figure is written, its caption names the aircraft it draws."""
    import tomllib

    from flutterrisk.job.config import validate_config

    raw = tomllib.loads(TINY.read_text())
    raw["fleet"]["aircraft"] = 100
    raw["fleet"]["tests"] = [{"aircraft": i, "measured": 1.45 + 0.001 * i} for i in range(45)]
    cfg = validate_config(raw, TINY.parent, TINY)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(cfg, tmp_path, stages=("fleet",), progress=False)
    rank = next(f for f in res.figures if f.file == "bayes_rank.png")
    assert (tmp_path / "bayes_rank.png").stat().st_size > 10_000
    assert "X is drawn for the 8 of the tested fleet's 45 aircraft with the highest r_hat" \
        in rank.caption


def test_life_and_margins_stages_share_one_damage_table(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """The margins stage takes the life stage's damage table (17 s of tabulation on the
    tiny job) with its own margin and inspections, which the table does not read;
    another damage config gets its own table. The tabulation is replaced by a counting
    stand-in: what is tested is which configs share one."""
    from dataclasses import replace

    import flutterrisk.life.service_life as sl
    from flutterrisk.job.run import _life_damage_model, _Progress

    made: list = []

    def tabulate(folder, base, **kw):  # type: ignore[no-untyped-def]
        made.append(base)
        return sl.LifeDamageModel(object(), replace(base, skin_area=3.25), {"n": len(made)})

    monkeypatch.setattr(sl, "life_damage_model", tabulate)
    cfg = load_config(TINY)
    cache: list = []
    prog = _Progress(False)
    life = _life_damage_model(cfg, "sha", sl.life_config(60_000.0, 1.96), prog, cache)
    margins = _life_damage_model(cfg, "sha", sl.life_config(60_000.0, 1.0, ()), prog, cache)
    assert len(made) == 1 and margins.residual is life.residual
    assert margins.config.margin == 1.0 and margins.config.inspections == ()
    assert margins.config.skin_area == life.config.skin_area == 3.25  # the zones' total
    other = _life_damage_model(cfg, "sha", replace(sl.life_config(60_000.0, 1.0),
                                                   size_multiplier=1.0), prog, cache)
    assert len(made) == 2 and other.residual is not life.residual
    # without a cache (a stage run alone) every call tabulates
    _life_damage_model(cfg, "sha", sl.life_config(60_000.0, 1.0), prog)
    assert len(made) == 3
