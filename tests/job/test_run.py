"""``flutterrisk.job.run_job`` on the shipped tail store and surrogate.

The fast test runs every stage but the PyMC one on ``tests/job/tiny_job.toml`` (small
sizes: its numbers are checked for consistency between stages and against the store and
the deck's side file, not for accuracy); the slow tests run the whole tiny job (PyMC
included) and the shipped default job (``make demo``), the latter within its 10-minute
budget.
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
from flutterrisk.virtual_tests.store import load_store

ROOT = Path(__file__).resolve().parents[2]
TINY = Path(__file__).with_name("tiny_job.toml")
DEFAULT = ROOT / "models" / "tail" / "demo" / "tail_job.toml"
FAST = ("model", "virtual_tests", "surrogate", "life", "margins")


@pytest.fixture(scope="module")
def fast_job(tmp_path_factory: pytest.TempPathFactory):  # type: ignore[no-untyped-def]
    out = tmp_path_factory.mktemp("job")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return run_job(TINY, out, progress=False, stages=FAST)


def test_model_stage_margin_from_deck_and_side_file(fast_job) -> None:  # type: ignore[no-untyped-def]
    m = fast_job.summary["model"]
    side = json.loads((ROOT / "models" / "tail" / "tail_panels.json").read_text())
    assert m["v_dive"] == side["v_dive"] and m["v_dive_source"] == "tail_panels.json v_dive"
    assert m["design_margin"] == pytest.approx(m["critical"]["velocity"] / m["v_dive"])
    # README "composite tail (tail-gen 1.1): nominal flutter 415.8 m/s at 13.1 Hz, margin 1.50"
    assert m["critical"]["velocity"] == pytest.approx(415.8, abs=0.1)
    assert m["critical"]["frequency_hz"] == pytest.approx(13.1, abs=0.05)
    assert len(m["modes"]) >= 8
    f = [r["frequency_hz"] for r in m["modes"]]
    assert f == sorted(f)


def test_virtual_test_stage_is_the_store(fast_job) -> None:  # type: ignore[no-untyped-def]
    vt = fast_job.summary["virtual_tests"]
    ds = load_store(ROOT / "models" / "tail" / "demo" / "runs.nc")
    v = ds["flutter_speed"].values
    assert vt["n_runs"] == v.size == 240 and not vt["regenerated"]
    assert vt["flutter_speed"]["mean"] == pytest.approx(float(np.nanmean(v)), rel=1e-12)
    assert sum(s["n"] for s in vt["by_mechanism"].values()) == vt["flutter_speed"]["n"]
    assert vt["flutter_speed"]["mean_over_vd"] == pytest.approx(
        vt["flutter_speed"]["mean"] / fast_job.summary["model"]["v_dive"])


def test_surrogate_stage_recovers_the_cards_split(fast_job) -> None:  # type: ignore[no-untyped-def]
    su = fast_job.summary["surrogate"]
    assert su["holdout_split_recovered"]  # the held-out rows reproduce the card's KS
    assert su["trained_on_this_store"] is True  # the shipped card's training_store_sha256
    pp = su["pof_at_design_margin"]
    # both POFs of the same margin: the surrogate population and the runs' KDE agree to
    # within a few orders of magnitude at POF ~1e-25 (the surrogate's held-out Q2 is 0.3)
    assert 0 < pp["direct_runs_kde"]["value"] < 1e-15
    assert 0 < pp["surrogate_population"]["value"] < 1e-15
    lr = abs(pp["direct_runs_kde"]["log_value"] - pp["surrogate_population"]["log_value"])
    assert lr < math.log(1e6)


def test_life_and_margin_stages(fast_job) -> None:  # type: ignore[no-untyped-def]
    li = fast_job.summary["life"]
    assert li["design_margin"] == fast_job.summary["model"]["design_margin"]
    assert [r["instrumental_interval_fh"] for r in li["inspection"]] == [None, 6000.0, 24000.0]
    assert li["undamaged"]["damages_per_life"] == 0.0 and li["damaged"]["damages_per_life"] > 0
    rows = fast_job.summary["margins"]["rows"]
    assert [r["margin"] for r in rows] == [1.3, 1.5]
    for key in ("pof_e9_virtual_tests", "pof_life_undamaged", "pof_fleet_analysis_only"):
        assert rows[0][key] > rows[1][key] > 0, key  # more margin, less risk
    # no damage: the life POF is [E9] with the damping growth, which only raises V_f
    for r in rows:
        assert r["pof_life_undamaged"] <= r["pof_e9_virtual_tests"] * 1.5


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
    assert 'id="fleet"' not in html and 'id="margins"' in html


def test_store_of_another_deck_is_refused(tmp_path: Path) -> None:
    ds = load_store(ROOT / "models" / "tail" / "demo" / "runs.nc").load()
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
    raw = {"model": {"deck": str(ROOT / "models" / "tail" / "tail.bdf"), "design_margin": 1.4,
                     "v_dive": 250.0},
           "virtual_tests": {"store": str(ROOT / "models" / "tail" / "demo" / "runs.nc")}}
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
    li = s["life"]["damaged"]
    assert li["pof_se"] < 0.5 * li["pof"]  # the life Monte Carlo resolves its POF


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
