"""The service-life studies in analyses/: --help, and small runs writing PNG + CSV/JSON."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from _scripts import load_script

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = ["analyses/life_margin.py", "analyses/life_inspection.py",
           "analyses/life_worked_example.py", "analyses/life_posterior.py"]


@pytest.mark.parametrize("path", SCRIPTS)
def test_help(path, capsys) -> None:
    mod = load_script(path, path.rsplit("/", 1)[1][:-3])
    with pytest.raises(SystemExit) as exc:
        mod.main(["--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


@pytest.mark.e2e
def test_worked_example_outputs(tmp_path) -> None:
    mod = load_script("analyses/life_worked_example.py", "life_worked_example")
    assert mod.main(["--out-dir", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "life_worked_example.json").read_text())
    b = 0.0063  # [E7]; [E13] closed form with t = 0.4, 0.2, 0.4
    expected = -math.expm1(-(0.4 * math.exp(-0.15 / b) + 0.2 * math.exp(-0.075 / b)
                             + 0.4 * math.exp(-0.10 / b)))
    assert res["results"]["retracted"]["history"]["pof"] == pytest.approx(expected, rel=1e-12)
    assert (tmp_path / "life_worked_example.png").stat().st_size > 1000
    assert (tmp_path / "life_worked_example.csv").read_text().startswith("flaps,case,start")


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
@pytest.mark.e2e
def test_margin_and_inspection_small_runs(tmp_path) -> None:
    m = load_script("analyses/life_margin.py", "life_margin")
    # default: tail-gen 2's virtual tests and damage surrogate, as the job's life stage
    assert m.main(["--margins", "1.15,1.25", "--lives", "3000", "--out-dir",
                   str(tmp_path / "m")]) == 0
    res = json.loads((tmp_path / "m" / "life_margin.json").read_text())
    rows = res["rows"]
    assert res["damage_model"] == "surrogate:tail2_damage"
    assert res["damage_model_assumption"] is None
    assert "tail_virtual_tests_gen2" in res["distribution_source"]
    assert rows[1]["pof_undamaged_virtual_tests"] < rows[0]["pof_undamaged_virtual_tests"]
    assert (tmp_path / "m" / "life_margin.png").exists()
    # the assumed model only when named, and labelled so; tail-gen 1.1's distribution,
    # where FOSM misses the bimodal left tail (its fin mechanism is broad and low)
    assert m.main(["--margins", "1.15,1.25", "--lives", "2000", "--damage-model",
                   "rule_of_mixtures", "--summary",
                   str(ROOT / "docs" / "results" / "tail_virtual_tests" / "summary.json"),
                   "--out-dir", str(tmp_path / "r")]) == 0
    res = json.loads((tmp_path / "r" / "life_margin.json").read_text())
    assert res["damage_model"] == "rule_of_mixtures"
    assert res["damage_model_assumption"].startswith("ASSUMPTION")
    rows = res["rows"]
    assert rows[0]["pof_undamaged_fosm"] < rows[0]["pof_undamaged_virtual_tests"]
    i = load_script("analyses/life_inspection.py", "life_inspection")
    assert i.main(["--intervals", "6000", "--schedule", "30000,50000", "--lives", "3000",
                   "--out-dir", str(tmp_path / "i")]) == 0
    res = json.loads((tmp_path / "i" / "life_inspection.json").read_text())
    assert [r["programme"] for r in res["rows"]][:2] == ["visual only",
                                                          "visual + instrumental"]
    assert res["rows"][0]["detections_instrumental"] == 0.0
    assert (tmp_path / "i" / "life_inspection.csv").exists()


@pytest.mark.pymc
@pytest.mark.e2e
@pytest.mark.slow
def test_posterior_small_run(tmp_path) -> None:
    # a 12-aircraft fleet, short NUTS, 4 posterior draws x 3000 lives (~1-2 min under
    # load): the outputs exist, the credible interval brackets the posterior mean and
    # the instrumental a50 is learnt from the hit/miss data (truth 14 mm inside the
    # posterior 90 % interval, which is narrower than the prior's e^(+-1.645))
    mod = load_script("analyses/life_posterior.py", "life_posterior")
    assert mod.main(["--aircraft", "12", "--draws", "150", "--tune", "150", "--pof-draws",
                     "4", "--lives", "3000", "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "life_posterior.json").read_text())
    pp = res["posterior_life_pof"]
    assert pp["interval"][0] <= pp["mean"] <= pp["interval"][1]
    assert len(pp["pof_draws"]) == 4 and all(p > 0 for p in pp["pof_draws"])
    a50 = res["parameters"]["a50"]
    assert a50["q05"] < 14.0 < a50["q95"]
    assert math.log(a50["q95"] / a50["q05"]) < 2 * 1.645
    assert res["nuts"]["diagnostics"]["divergences"] == 0
    for name in ("life_posterior.png", "life_posterior.csv", "inspections.csv",
                 "findings.csv", "hit_miss.csv"):
        assert (tmp_path / name).stat().st_size > 0
