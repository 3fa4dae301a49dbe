"""``flutterrisk life``: formulation 1 from the command line, JSON output, exit codes."""

from __future__ import annotations

import json
import math

import pytest

from flutterrisk.cli import main


def test_worked_example_json(tmp_path, capsys) -> None:
    out = tmp_path / "life.json"
    rc = main(["life", "--history", "0:1.15,0.4:1.075,0.6:1.10", "--json", str(out)])
    assert rc == 0
    res = json.loads(out.read_text())
    # [E13] closed form, intervals t = 0.4, 0.2, 0.4 with mu=1, beta=0.0063 ([E7])
    b = 0.0063
    expected = -math.expm1(-(0.4 * math.exp(-0.15 / b) + 0.2 * math.exp(-0.075 / b)
                             + 0.4 * math.exp(-0.10 / b)))
    assert res["pof"] == pytest.approx(expected, rel=1e-12)
    assert [iv["start"] for iv in res["intervals"]] == [0.0, 0.4, 0.6]
    assert [iv["end"] for iv in res["intervals"]] == [0.4, 0.6, 1.0]
    assert [iv["flutter_speed"] for iv in res["intervals"]] == [1.15, 1.075, 1.10]
    assert res["intervals"][1]["pof"] == pytest.approx(-math.expm1(-0.2 * math.exp(-0.075 / b)),
                                                       rel=1e-12)
    text = capsys.readouterr().out
    assert "life POF: 1.40" in text


@pytest.mark.parametrize("extra,beta,mu", [
    (["--flaps", "extended"], 0.038, 1.0),
    (["--beta", "0.01"], 0.01, 1.0),
    (["--beta", "0.01", "--mu", "0.98"], 0.01, 0.98),
])
def test_airspeed_options(tmp_path, extra, beta, mu) -> None:
    out = tmp_path / "o.json"
    assert main(["life", "--history", "0:1.15,0.5:1.1", "--json", str(out), *extra]) == 0
    res = json.loads(out.read_text())
    expected = -math.expm1(-(0.5 * math.exp(-(1.15 - mu) / beta)
                             + 0.5 * math.exp(-(1.1 - mu) / beta)))
    assert res["pof"] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("history,msg", [
    ("0:1.15,0.6:1.1,0.4:1.0", "strictly increasing"),
    ("0:1.15,1.2:1.1", "outside [0, 1)"),
    ("0:1.15,0.5:-1", "positive"),
    ("0:1.15,0.5", "start:flutter_speed"),
])
def test_bad_input_exit_1(history, msg, capsys) -> None:
    assert main(["life", "--history", history]) == 1
    assert msg in capsys.readouterr().err


def test_bad_beta_exit_1(capsys) -> None:
    assert main(["life", "--history", "0:1.15", "--beta", "-1"]) == 1
    assert "beta" in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["life"], ["life", "--history", "0:1.15", "--flaps", "down"]])
def test_usage_error_exit_2(argv) -> None:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2


@pytest.mark.parametrize("mu", ["-5", "0", "nan"])
def test_non_positive_mu_exit_1(mu, capsys) -> None:
    """Issue 21: ``--mu -5`` printed ``life POF: -0.0000e+00``. The location is the mode of
    the life-maximum airspeed over V_D: a speed, so > 0; refused in one line."""
    assert main(["life", "--history", "0:1.15", "--mu", mu]) == 1
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines() == [
        "flutterrisk life: error: --mu must be > 0: the mode of the life-maximum airspeed, "
        f"in units of V_D (default 1 for flaps retracted), got {float(mu):g}"]
    assert cap.out == ""


def test_underflowing_pof_prints_without_a_sign(tmp_path, capsys) -> None:
    """A POF below the smallest double is +0, not -0: with mu = 1, beta = 0.0063 and
    V_f / V_D = 6, ln F(6) = -exp(-(6 - 1) / 0.0063) = -exp(-794) underflows to 0."""
    out = tmp_path / "o.json"
    assert main(["life", "--history", "0:6", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "life POF: 0.0000e+00" in text and "-0.0000e+00" not in text
    pof = json.loads(out.read_text())["pof"]
    assert pof == 0.0 and math.copysign(1.0, pof) == 1.0
