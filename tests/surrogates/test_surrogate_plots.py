"""Validation figures of a surrogate (surrogates/plots.py, ``surrogate validate --plot``).

On the shipped default surrogate (``surrogates/tail2``: min of a hump-crossing and a
hurdle expert, tail-gen 2) with the demo job's 300-run tail-gen 2 store
``models/tail/demo/runs2.nc`` (seed 13, not trained on; it records ``v_dive``
185.2 m/s EAS), and on a single-GP artifact of the synthetic store of ``_artifact_store.py``
(no experts, no ``v_dive``) for the skipped figure.
"""

from __future__ import annotations

import json
import struct
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.cli import main
from flutterrisk.errors import InputError
from flutterrisk.surrogates.artifact import train_surrogate
from flutterrisk.surrogates.metrics import pof_against_margin, wilson_interval
from flutterrisk.surrogates.plots import FIGURES, check_plot_dir, plot_validation
from surrogates._artifact_store import write_store

ROOT = Path(__file__).resolve().parents[2]
DEMO = ROOT / "models" / "tail" / "demo"
ARTIFACT = ROOT / "surrogates" / "tail2"
STORE = DEMO / "runs2.nc"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(args: list[str]) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return main(args)


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the IHDR chunk, after checking the PNG signature."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert head[12:16] == b"IHDR"
    w, h = struct.unpack(">II", head[16:24])
    return int(w), int(h)


@pytest.mark.parametrize(("k", "n", "lo", "hi"), [
    # Newcombe (1998), Stat. Med. 17:857, Table II, method 3 (Wilson score, no
    # continuity correction), to the 4 decimals printed there
    (81, 263, 0.2553, 0.3662), (15, 148, 0.0624, 0.1605), (0, 20, 0.0, 0.1611),
    (1, 29, 0.0061, 0.1718)])
def test_wilson_interval_matches_newcombe(k: int, n: int, lo: float, hi: float) -> None:
    a, b = wilson_interval(k, n)
    assert a == pytest.approx(lo, abs=5e-5) and b == pytest.approx(hi, abs=5e-5)


def test_wilson_interval_refuses_bad_counts() -> None:
    with pytest.raises(InputError, match="0 <= k <= n and n > 0"):
        wilson_interval(3, 2)


def test_pof_against_margin_counts_censored_runs() -> None:
    """A run without flutter (NaN) is in n and never fails; the surrogate column is the
    distribution's CDF at m v_ref."""
    from flutterrisk.reliability.distributions import Normal

    y = np.array([1.0, 1.2, 1.4, np.nan])
    rows = pof_against_margin(Normal(1.2, 0.1), y, [1.1, 1.5], v_ref=1.0)
    assert [r.k for r in rows] == [1, 3] and all(r.n == 4 for r in rows)
    assert rows[0].direct == 0.25 and rows[0].ci95 == wilson_interval(1, 4)
    assert rows[0].surrogate == pytest.approx(0.15865525393, rel=1e-9)  # Phi(-1)
    assert rows[0].to_dict()["ci95"] == list(wilson_interval(1, 4))  # a list in the JSON


def test_validate_plot_writes_the_figures(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    """``surrogate validate NAME RUNS --plot DIR --json``: four PNGs listed in the text
    and the JSON, speeds over V_D (the store's v_dive, 185.2 m/s EAS)."""
    out, js = tmp_path / "figs" / "demo", tmp_path / "v.json"
    assert _run(["surrogate", "validate", str(ARTIFACT), str(STORE),
                 "--plot", str(out), "--json", str(js)]) == 0
    doc = json.loads(js.read_text())
    want = [str(out / FIGURES[k]) for k in ("parity", "population", "pof", "experts")]
    assert doc["plots"] == want and doc["plots_skipped"] == {}
    for f in want:
        w, h = _png_size(Path(f))
        assert w >= 600 and h >= 400, (f, w, h)
        assert Path(f).stat().st_size > 20_000, f  # a drawn figure, not an empty canvas
    assert doc["v_ref"] == 185.2 and doc["speed_label"].startswith("V_f / V_D")
    pof = doc["pof_vs_margin"]
    assert len(pof) == 25 and pof[-1]["k"] == pof[-1]["n"] == 300
    # below the lowest direct speed no run fails: Wilson upper bound z^2 / (n + z^2)
    assert pof[0]["k"] == 0 and pof[0]["ci95"] == [0.0, pytest.approx(
        1.96 ** 2 / (300 + 1.96 ** 2), rel=1e-12)]
    # above the highest direct speed every run fails (k = n = 300): the surrogate's POF
    # lies inside the direct estimate's 95 % Wilson interval, [n / (n + z^2), 1] = [0.987, 1]
    assert pof[-1]["ci95"] == [pytest.approx(300 / (300 + 1.96 ** 2), rel=1e-12), 1.0]
    assert pof[0]["surrogate"] < pof[-1]["surrogate"]
    assert pof[-1]["ci95"][0] <= pof[-1]["surrogate"] <= 1.0
    assert all(r["ci95"][0] <= r["direct"] <= r["ci95"][1] for r in pof)
    assert doc["metrics"]["n"] == 300
    text = capsys.readouterr().out
    for f in want:
        assert f in text


def test_model_without_experts_skips_that_figure(tmp_path: Path) -> None:
    """A single GP has no per-mechanism experts and no mechanism prediction: three
    figures, the fourth skipped with its reason; no v_dive: deck units."""
    runs = write_store(tmp_path / "runs.nc", 30, seed=1)
    hold = write_store(tmp_path / "hold.nc", 20, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        train_surrogate(runs, tmp_path / "gp", model="gp", holdout=0.3, seed=0)
        rep = plot_validation(tmp_path / "gp", hold, tmp_path / "figs")
    assert sorted(rep.figures) == ["parity", "pof", "population"]
    assert "experts" in rep.skipped and "no per-mechanism experts" in rep.skipped["experts"]
    assert not (tmp_path / "figs" / FIGURES["experts"]).exists()
    assert rep.v_ref is None and "deck units" in rep.speed_label
    assert any("no misclassification marks" in n for n in rep.notes)
    for f in rep.files:
        _png_size(Path(f))


def test_plot_dir_that_is_a_file_is_an_input_error(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]
                                                   ) -> None:
    bad = tmp_path / "figs.png"
    bad.write_text("x")
    assert _run(["surrogate", "validate", str(ARTIFACT), str(STORE),
                 "--plot", str(bad)]) == 1
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0] == (
        f"flutterrisk surrogate: error: cannot write the plots to {str(bad)!r}: it is an "
        "existing file, not a directory")
    assert cap.out == ""  # refused before the validation ran
    with pytest.raises(InputError, match="it is an existing file"):
        check_plot_dir(bad)
    with pytest.raises(InputError, match="is not a directory"):
        check_plot_dir(bad / "sub")


def test_plot_is_an_option_of_validate_only(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["surrogate", "info", "s", "--plot", "d"])
    assert exc.value.code == 2
    # the nested subparsers (issue 26): argparse refuses it with the usage of `info`
    err = capsys.readouterr().err
    assert "flutterrisk surrogate info" in err and "unrecognized arguments: --plot d" in err
