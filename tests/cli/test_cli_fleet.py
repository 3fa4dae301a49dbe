"""``flutterrisk fleet``: case files (TOML/YAML), methods, JSON output, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from flutterrisk.bayes.fleet_case import run_fleet_case
from flutterrisk.cli import main
from flutterrisk.errors import InputError
from flutterrisk.reliability.flight_tests import simulate_flight_tests

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                                        "ignore::RuntimeWarning")

CASES = Path(__file__).resolve().parents[2] / "analyses" / "cases"


def test_mc_case_from_toml_matches_library(tmp_path, capsys) -> None:
    out = tmp_path / "r.json"
    rc = main(["fleet", str(CASES / "metal_unconservative_mc.toml"), "--json", str(out),
               "--seed", "4"])
    assert rc == 0
    res = json.loads(out.read_text())
    pop = simulate_flight_tests("metal_unconservative", 100, 100, rng=4)
    ref = pop.summary().to_dict()  # the JSON of an mc case holds these dicts
    for part in ("analysis_only", "flight_tested"):
        got, want = dict(res[part]), dict(ref[part])
        assert got.pop("resolution") == want.pop("resolution")
        assert got == pytest.approx(want)
    assert "flight_tested" in capsys.readouterr().out


def test_grid_case_from_toml(tmp_path) -> None:
    out = run_fleet_case(CASES / "composite_fin_tests.toml", json_out=tmp_path / "g.json")
    res = out.to_dict()
    # the JSON written is to_dict(), the typed fields carry the same values
    assert json.loads((tmp_path / "g.json").read_text()) == json.loads(json.dumps(res))
    assert out.method == res["method"] == "grid"
    assert out.tests is not None and out.tests[1].censored
    assert res["tests"][1]["censored"] is True
    assert list(res) == ["name", "method", "seed", "case", "airspeed", "measurement_error",
                         "tests", "certified_design_factor", "prior_pof", "prior_pof_method",
                         "posterior"]
    post = res["posterior"]
    # a measured 1.03 and a clean flight to 1.0: POF falls well below the prior
    assert post["pof_flaps_retracted"]["mean"] < 0.1 * res["prior_pof"]["flaps_retracted"]
    assert post["y"]["ci_low"] < post["y"]["mean"] < post["y"]["ci_high"]


def test_yaml_and_explicit_prior(tmp_path) -> None:
    p = tmp_path / "c.yaml"
    p.write_text(
        "method: grid\nprior: {y_mean: 0.95, y_std: 0.05, cov_x: 0.05, margin: 1.2}\n"
        "tests:\n  - {aircraft: 0, measured: 1.05}\n"
        "airspeed: {flaps_retracted: CRJ100, flaps_extended: {mu: 1.0, beta: 0.03}}\n"
    )
    res = run_fleet_case(p).to_dict()
    assert res["case"]["margin"] == 1.2 and res["case"]["cov_x"] == 0.05
    assert res["airspeed"]["flaps_retracted"]["beta"] == 0.006288
    assert res["airspeed"]["flaps_extended"]["beta"] == 0.03


@pytest.mark.parametrize(
    ("cfg", "match"),
    [
        ({"design_case": "metal_unconservative", "colour": 1}, "unknown keys"),
        ({}, "design_case or prior"),
        ({"prior": {"y_mean": 0.9, "y_std": 0.09, "cov_x": -0.04}}, "cov_x"),
        ({"design_case": "metal_unconservative", "population": {"fleets": 0}}, "n_fleets"),
        ({"design_case": "metal_unconservative", "population": {"aircraft": 0}}, "n_aircraft"),
        ({"design_case": "metal_unconservative", "method": "grid",
          "tests": [{"aircraft": 0, "no_flutter_up_to": 2.5}]},
         r"tests\[0\]: censored test .* above the tested speed range"),
        ({"design_case": "metal_unconservative", "method": "grid",
          "tests": [{"aircraft": 0, "measured": 1.0, "no_flutter_up_to": 1.0}]}, "exactly one"),
        ({"design_case": "metal_unconservative", "airspeed": {"flaps_retracted":
          {"mu": 1.0, "beta": 0.0}}}, "beta"),
        ({"design_case": "metal_unconservative", "method": "fast"}, "method"),
        ({"design_case": "unknown_case"}, "design_case"),
    ],
)
def test_bad_case_input(cfg, match: str) -> None:
    with pytest.raises(InputError, match=match):
        run_fleet_case(cfg)


def test_cli_reports_errors_cleanly(tmp_path, capsys) -> None:
    p = tmp_path / "bad.toml"
    p.write_text('design_case = "metal_unconservative"\n[population]\nfleets = -1\n')
    assert main(["fleet", str(p)]) == 1
    assert "n_fleets" in capsys.readouterr().err
    assert main(["fleet", str(tmp_path / "missing.toml")]) == 1


@pytest.mark.pymc
@pytest.mark.slow
def test_bayes_case_runs_and_converges(tmp_path) -> None:
    res = run_fleet_case(CASES / "fleet_records_bayes.yaml", netcdf=tmp_path / "f.nc").to_dict()
    assert res["diagnostics"]["passed"], res["diagnostics"]
    assert Path(res["netcdf"]).stat().st_size > 0
    assert set(res["hyperparameters"]) == {"mu_y", "sigma_y", "cov_x"}


def test_censoring_above_envelope_needs_extrapolation_flag() -> None:
    # issue 12: a flight test is flown at or below V_D = V_DFS / 1.15 = 0.8696 V_DFS
    base = {"design_case": "metal_unconservative", "method": "grid"}
    with pytest.raises(InputError, match=r"above the flight envelope V_D = 0.8696 V_DFS"):
        run_fleet_case({**base, "tests": [{"aircraft": 0, "no_flutter_up_to": 1.0}]})
    flown = run_fleet_case({**base, "tests": [{"aircraft": 0, "no_flutter_up_to": 0.8696}]}
                           ).to_dict()
    extra = run_fleet_case({**base, "tests": [{"aircraft": 0, "no_flutter_up_to": 1.0,
                                               "extrapolated": True}]}).to_dict()
    # the extrapolated claim is the stronger one
    assert extra["posterior"]["y"]["mean"] > flown["posterior"]["y"]["mean"]
    with pytest.raises(InputError, match=r"redesigns\[0\].factor=-1.0"):
        run_fleet_case({**base, "redesigns": [{"factor": -1.0}]})
    with pytest.raises(InputError, match=r"tests\[0\].design=2: fleet 0 has designs 0..1"):
        run_fleet_case({**base, "redesigns": [{"factor": 1.05}],
                        "tests": [{"aircraft": 0, "measured": 1.0, "design": 2}]})
