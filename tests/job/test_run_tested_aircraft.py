"""The job's ``tested_aircraft`` stage end to end on the tiny job (slow: two NUTS runs over
the shipped surrogate's 157 latent features, a few minutes)."""

from __future__ import annotations

import json
import tomllib
import warnings
from pathlib import Path

import pytest

from flutterrisk.job import run_job, validate_config
from flutterrisk.job.run import headline

TINY = Path(__file__).with_name("tiny_job.toml")


@pytest.mark.pymc
@pytest.mark.e2e
@pytest.mark.slow
def test_tested_aircraft_stage(tmp_path: Path) -> None:
    """Summary keys, the GVT figure, the report section, the truth and the exact check
    are written; the GVT aircraft is the direct chain's variant (340.65 m/s EAS, see
    tests/virtual_tests/test_gvt.py); the tests' Y prior is the fleet stage's."""
    from flutterrisk.report import write_report

    raw = tomllib.loads(TINY.read_text())
    raw["tested_aircraft"] = {"enabled": True, "draws": 60, "tune": 60, "n_population": 100}
    cfg = validate_config(raw, TINY.parent)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_job(cfg, tmp_path, progress=False,
                      stages=("model", "virtual_tests", "tested_aircraft"))
    ta = res.summary["tested_aircraft"]
    assert [f["label"] for f in ta["fits"]] == ["flight tests", "flight tests + GVT"]
    assert ta["truth"]["flutter_speed"] == pytest.approx(340.6544, rel=1e-4)
    assert ta["design_case"]["y_mean"] == pytest.approx(0.9 * 1.96 / 1.15)
    assert set(ta["exact_flight_tests_only"]["pof"]) == {"flaps_retracted", "flaps_extended"}
    assert ta["frequency_surrogates"]["n_holdout"] == 75
    assert (tmp_path / "tested_aircraft_gvt.png").is_file()
    assert any(f.section == "tested_aircraft" for f in res.figures)
    json.loads((tmp_path / "summary.json").read_text())
    html = write_report(res).read_text()
    assert 'id="tested_aircraft"' in html
    assert any(line.startswith("tested aircraft 0") for line in headline(res))
