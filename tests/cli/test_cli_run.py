"""``flutterrisk run``: schema, usage and input errors (the job itself: tests/job/)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from flutterrisk.cli import build_parser, main


def test_schema_is_printed_as_toml(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--schema"]) == 0
    doc = tomllib.loads(capsys.readouterr().out)
    assert doc["fleet"]["y_mean"] == 0.9 and "deck" not in doc["model"]  # deck has no default


def test_config_is_required(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run"])
    assert exc.value.code == 2
    assert "required: CONFIG" in capsys.readouterr().err


@pytest.mark.parametrize(("text", "message"), [
    ('[model]\ndeck = "d.bdf"\n[fleet]\ny_std = -1\n',
     "job config: fleet.y_std must be a number >= 0, got -1"),
    ('[model]\ndeck = "d.bdf"\n[life]\nlifes = 3\n', "job config: [life]: unknown keys ['lifes']"),
    ('[model]\ndeck = "nowhere.bdf"\n', "model.deck"),
    # issue 21, each refused at load (before: at --regenerate, after sampling, MemoryError)
    ('[model]\ndeck = "d.bdf"\n[virtual_tests]\ndamage = "bogus"\n',
     "job config: virtual_tests.damage: expected none, random or key=value pairs"),
    ('[model]\ndeck = "d.bdf"\n[fleet]\naircraft = 100\n'
     'tests = [{ aircraft = 500, measured = 1.2 }]\n',
     "job config: fleet.tests[0].aircraft = 500 is not an aircraft of the fleet: "
     "fleet.aircraft = 100 gives indices 0..99"),
    ('[model]\ndeck = "d.bdf"\n[life]\nlives = 99999999999999999\n',
     "job config: life.lives = 99999999999999999 needs about 4.4e+03 TiB of memory "
     "(1.22e+13 random-stream blocks of 8192 lives x 400 B), more than this machine's "),
])
def test_bad_config_is_one_line_input_error(text: str, message: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    cfg = tmp_path / "job.toml"
    cfg.write_text(text)
    assert main(["run", str(cfg), "--out", str(tmp_path / "out"), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flutterrisk run: error: job config")
    assert message in err[0]


def test_demo_has_no_validation_flag(capsys: pytest.CaptureFixture[str]) -> None:
    """``demo`` is the validation table; the ``--validation`` flag that changed nothing
    is gone (issue 26), so it is refused as any unknown option is."""
    with pytest.raises(SystemExit) as exc:
        build_parser(["demo"]).parse_args(["demo", "--validation"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --validation" in capsys.readouterr().err


def test_set_overrides_reach_the_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    """``--set`` goes through the config's own checks (one-line error, exit 1)."""
    f = tmp_path / "job.toml"
    f.write_text('[model]\ndeck = "d.bdf"\n')
    (tmp_path / "d.bdf").write_text("")
    assert main(["run", str(f), "--set", "margins.active_budget=-4", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "margins.active_budget" in err and "Traceback" not in err
    assert main(["run", str(f), "--set", "margins.active", "--no-progress"]) == 1
    assert "--set 'margins.active': expected TABLE.KEY=VALUE" in capsys.readouterr().err
