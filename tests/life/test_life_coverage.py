"""analyses/life_coverage.py: coverage of the joint damage/POD intervals over data sets."""

from __future__ import annotations

import json

import pytest
from scipy import stats

from _scripts import load_script


@pytest.fixture(scope="module")
def mod():
    return load_script("analyses/life_coverage.py", "life_coverage")


def test_help(mod, capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        mod.main(["--help"])
    assert exc.value.code == 0
    assert "usage" in capsys.readouterr().out


def _sets(params, covered_counts: dict[str, int], K: int) -> list[dict]:
    """K fake fit results; parameter v covered in the first covered_counts[v] (else all)."""
    return [{"dataset": k, "max_rhat": 1.0, "min_ess_bulk": 500.0, "divergences": 0,
             "params": {v: {"covered": k < covered_counts.get(v, K)} for v in params}}
            for k in range(K)]


@pytest.mark.parametrize("K", [20, 50])
def test_binomial_threshold(mod, K) -> None:
    # the per-parameter threshold is the Binomial(K, 0.9) quantile at 0.01/6: a count one
    # below it fails, the threshold itself passes; K = 20 gives 13 (P[X <= 12] = 4.2e-4,
    # P[X <= 13] = 2.4e-3 > 0.01/6: scipy.stats.binom)
    thr = int(stats.binom.ppf(0.01 / 6, K, 0.9))
    if K == 20:
        assert thr == 13
    assert stats.binom.cdf(thr - 1, K, 0.9) <= 0.01 / 6 < stats.binom.cdf(thr, K, 0.9)
    ok = mod.summarise(_sets(mod.PARAMS, {"log_a50": thr}, K), 0.9)
    assert ok["pass"] and ok["threshold_per_parameter"] == thr
    bad = mod.summarise(_sets(mod.PARAMS, {"log_a50": thr - 1}, K), 0.9)
    assert not bad["pass"] and not bad["per_parameter"]["log_a50"]["pass"]
    assert bad["pooled"]["covered"] == 6 * K - (K - thr + 1)


@pytest.mark.pymc
@pytest.mark.e2e
@pytest.mark.slow
def test_small_run_resumes(mod, tmp_path, capsys) -> None:
    # two tiny fits (8 aircraft, short chains), then a third data set: the rerun resumes
    # from the state file, fits only the new one, and writes JSON/CSV/PNG
    args = ["--aircraft", "8", "--hit-miss", "60", "--draws", "100", "--tune", "150",
            "--out", str(tmp_path)]
    mod.main(["--datasets", "2", *args])
    mod.main(["--datasets", "3", *args])
    log = capsys.readouterr().out
    assert "resuming: 2 data sets already fitted" in log
    assert log.count("data set 2:") == 1 and log.count("data set 0:") == 1
    res = json.loads((tmp_path / "life_coverage.json").read_text())
    assert res["summary"]["datasets"] == 3
    assert set(res["summary"]["per_parameter"]) == set(mod.PARAMS)
    for name in ("life_coverage.csv", "life_coverage.png", "life_coverage_sets.json"):
        assert (tmp_path / name).stat().st_size > 0
