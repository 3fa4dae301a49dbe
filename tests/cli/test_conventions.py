"""One convention for every command: exit codes, --help epilog, aliases, --json, units.

The conventions are those of :mod:`flutterrisk.cli.common`.
"""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import pytest

import flutterrisk.virtual_tests.sample as vsample
from flutterrisk.cli import COMMANDS, build_parser, main
from virtual_tests._toy import ToyEvaluator

ROOT = Path(__file__).resolve().parents[2]
FLEET_CASE = ROOT / "analyses" / "cases" / "metal_unconservative_mc.toml"
TAIL = ROOT / "models" / "tail" / "tail.bdf"
TINY_JOB = ROOT / "tests" / "job" / "tiny_job.toml"


def _run(args: list[str]) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return main(args)


def _minimal_args(command: str, nastran_dir: Path) -> list[str]:
    """The shortest valid command line of each command (its model/deck positional)."""
    deck = str(nastran_dir / "pt145" / "pt145.bdf")
    return {"demo": ["demo"], "flutter": ["flutter", deck], "modes": ["modes", deck],
            "fleet": ["fleet", str(FLEET_CASE)], "sample": ["sample", str(TAIL)],
            "store": ["store", "compact", str(TAIL), "out.nc"],
            "life": ["life", "--history", "0:1.15"],
            "surrogate": ["surrogate", "info", str(TAIL)],
            "run": ["run", str(TINY_JOB)], "init": ["init", deck]}[command]


def test_every_command_is_covered() -> None:
    assert set(COMMANDS) == {"demo", "flutter", "modes", "fleet", "sample", "store", "life",
                             "surrogate", "run", "init"}


#: commands whose actions are argparse sub-commands (issue 26), with their actions
ACTION_COMMANDS = {"store": ("compact",),
                   "surrogate": ("active", "chain-pof", "info", "retrain", "train",
                                 "validate")}
#: every ``--help`` a user can ask for: each command, and each action of those above
HELP_LINES = [[c] for c in sorted(COMMANDS)] + [
    [c, a] for c, actions in sorted(ACTION_COMMANDS.items()) for a in actions]


def test_action_commands_are_the_modules() -> None:
    from flutterrisk.cli import store, surrogate

    assert {"store": tuple(sorted(store.ACTIONS)),
            "surrogate": tuple(sorted(surrogate.ACTIONS))} == ACTION_COMMANDS


@pytest.mark.parametrize("argv", HELP_LINES, ids=" ".join)
def test_help_documents_exit_codes(argv: list[str], capsys: pytest.CaptureFixture[str]
                                   ) -> None:
    """Every command's and action's --help has the exit codes; a command with actions
    lists them, every other help has the --json option."""
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    flat = " ".join(text.split())  # argparse wraps the option help
    assert "exit status:" in text
    for code in ("0  ok", "1  input error", "2  usage error", "3  "):
        assert code in text, (argv, code)
    if argv == [argv[0]] and argv[0] in ACTION_COMMANDS:
        assert f"actions (flutterrisk {argv[0]} ACTION --help)" in text
        # (argparse puts a name longer than its column on a line of its own)
        assert all(re.search(rf"^    {re.escape(a)}(?: |$)", text, re.M)
                   for a in ACTION_COMMANDS[argv[0]]), text
    else:
        assert "--json OUT" in flat and "'-': stdout" in flat


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_unknown_option_is_usage_error(command: str, nastran_dir: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main([*_minimal_args(command, nastran_dir), "--no-such-option"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --no-such-option" in capsys.readouterr().err


#: the minimal command lines of the surrogate actions beyond ``info``
SURROGATE_ACTIONS = {
    "train": ["surrogate", "train", str(TAIL), "--out", "s"],
    "validate": ["surrogate", "validate", str(TAIL), str(TAIL)],
    "retrain": ["surrogate", "retrain", str(TAIL), str(TAIL)],
    "active": ["surrogate", "active", "--model", str(TAIL), "--budget", "10"],
    "chain-pof": ["surrogate", "chain-pof", "--model", str(TAIL), "--margin", "1.7"],
}


def test_every_surrogate_action_is_covered() -> None:
    from flutterrisk.cli.surrogate import ACTIONS

    assert set(ACTIONS) == {"info", *SURROGATE_ACTIONS}


@pytest.mark.parametrize("action", sorted(SURROGATE_ACTIONS))
def test_surrogate_action_conventions(action: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    """Each surrogate action: an unknown option is a usage error (2); an unwritable
    --json is an input error (1) reported in one line before anything runs."""
    argv = SURROGATE_ACTIONS[action]
    with pytest.raises(SystemExit) as exc:
        main([*argv, "--no-such-option"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --no-such-option" in capsys.readouterr().err
    (tmp_path / "file.txt").write_text("x")
    bad = tmp_path / "file.txt" / "out.json"
    assert _run([*argv, "--json", str(bad)]) == 1
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "flutterrisk surrogate: error: cannot write --json file")
    assert cap.out == ""


@pytest.mark.parametrize("command", sorted(COMMANDS))
@pytest.mark.parametrize("kind", ["parent-is-a-file", "is-a-directory"])
def test_unwritable_json_is_input_error(command: str, kind: str, nastran_dir: Path,
                                        tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                        ) -> None:
    """Exit 1, one line naming the path and the reason, before any computation."""
    (tmp_path / "file.txt").write_text("x")
    bad = tmp_path / "file.txt" / "out.json" if kind == "parent-is-a-file" else tmp_path
    rc = _run([*_minimal_args(command, nastran_dir), "--json", str(bad)])
    cap = capsys.readouterr()
    assert rc == 1
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith(f"flutterrisk {command}: error: cannot write --json file")
    assert str(bad) in lines[0]
    assert ("is not a directory" if kind == "parent-is-a-file" else "is a directory") \
        in lines[0]
    assert "Traceback" not in cap.err
    assert cap.out == ""  # nothing ran


#: every command line that takes --json: each command, and each surrogate action
JSON_COMMAND_LINES = {**{c: None for c in sorted(COMMANDS)},
                      **{f"surrogate {a}": v for a, v in sorted(SURROGATE_ACTIONS.items())}}


@pytest.mark.parametrize("name", sorted(JSON_COMMAND_LINES))
def test_json_in_a_missing_folder_is_refused(name: str, nastran_dir: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """One behaviour for every command (issue 21): ``--json DIR/x.json`` with DIR missing
    is exit 1, one line naming the first missing directory, before anything runs, and
    no directory is created (before: the directories were created silently)."""
    argv = JSON_COMMAND_LINES[name] or _minimal_args(name, nastran_dir)
    missing = tmp_path / "nonexistent"
    bad = missing / "dir" / "x.json"
    rc = _run([*argv, "--json", str(bad)])
    cap = capsys.readouterr()
    assert rc == 1
    lines = cap.err.strip().splitlines()
    command = argv[0]
    assert lines == [f"flutterrisk {command}: error: cannot write --json file {str(bad)!r}: "
                     f"directory {str(missing)!r} does not exist (create it first)"], cap.err
    assert cap.out == ""  # nothing ran
    assert not missing.exists()


def test_json_in_an_existing_folder_is_written(tmp_path: Path) -> None:
    """The other side of the rule: an existing folder is enough (the file is new)."""
    out = tmp_path / "x.json"
    assert _run(["life", "--history", "0:1.15", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["pof"] > 0


def test_plot_file_in_a_missing_folder_is_refused(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """``flutter --plot FILE`` (one file, as --json) follows the same rule."""
    bad = tmp_path / "nonexistent" / "vg.png"
    assert _run(["flutter", "--case", "goland", "--quiet", "--plot", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.strip() == (f"flutterrisk flutter: error: cannot write --plot file "
                           f"{str(bad)!r}: directory {str(bad.parent)!r} does not exist "
                           f"(create it first)")


def test_help_says_the_json_folder_must_exist(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["life", "--help"])
    assert "OUT's folder must exist (it is not created: exit 1)" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["sample", "--model", "t.bdf"], "unrecognized arguments: --model"),
    (["sample", "t.bdf", "--n", "7"], "ambiguous option: --n could match --n-runs, --n-freq"),
    (["fleet", "c.toml", "--netcdf", "f.nc"], "unrecognized arguments: --netcdf"),
])
def test_removed_spellings_are_refused(argv: list[str], message: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """The old spellings (deprecated aliases of a package never released) are gone
    (issue 26): usage error, exit status 2. (``modes --n N`` still parses, as argparse's
    abbreviation of ``--n-modes``, the only option it is a prefix of.)"""
    with pytest.raises(SystemExit) as exc:
        build_parser([argv[0]]).parse_args(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("argv", [["modes", "d.bdf", "--n-modes", "4"],
                                  ["sample", "t.bdf", "--n-runs", "7"],
                                  ["fleet", "c.toml", "--out", "f.nc"]])
def test_new_spellings_do_not_warn(argv: list[str], capsys: pytest.CaptureFixture[str]
                                   ) -> None:
    build_parser([argv[0]]).parse_args(argv)
    assert capsys.readouterr().err == ""


def test_sample_needs_a_model(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["sample", "--n-runs", "3"])
    assert exc.value.code == 2
    assert "required: MODEL" in capsys.readouterr().err


# ----------------------------------------------------------------------------- sample, toy
def _toy_sampler(fail_every: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """``sample_virtual_tests`` on the toy evaluator (tests/virtual_tests/_toy.py)."""
    real = vsample.sample_virtual_tests

    def fake(model, n=2000, damage="none", out="runs.nc", *, seed=0, **kw):
        kw.pop("n_freq", None)
        return real(None, n=n, out=out, seed=seed,
                    evaluator=ToyEvaluator(seed=seed, fail_every=fail_every), **kw)

    monkeypatch.setattr(vsample, "sample_virtual_tests", fake)


@pytest.mark.parametrize(("fail_every", "n_failed", "status"), [(0, 0, 0), (3, 2, 3)])
def test_sample_exit_status_counts_failed_runs(fail_every: int, n_failed: int, status: int,
                                               tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """6 toy runs; fail_every=3 fails runs 2 and 5 -> exit 3, and the JSON says 2."""
    _toy_sampler(fail_every, monkeypatch)
    out, js = tmp_path / "runs.nc", tmp_path / "s.json"
    rc = main(["sample", str(TAIL), "--n-runs", "6", "--out", str(out), "--seed", "1",
               "--no-progress", "--json", str(js)])
    assert rc == status
    data = json.loads(js.read_text())
    assert data["n_runs"] == 6 and data["n_failed"] == n_failed
    err = capsys.readouterr().err
    assert (f"{n_failed} runs failed" in err) == bool(n_failed)


def test_json_to_stdout(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                        capsys: pytest.CaptureFixture[str]) -> None:
    """``--json -``: stdout is the JSON document alone, the text goes to stderr."""
    _toy_sampler(0, monkeypatch)
    rc = main(["sample", str(TAIL), "--n-runs", "2", "--out", str(tmp_path / "r.nc"),
               "--no-progress", "--json", "-"])  # the toy evaluator ignores the model
    assert rc == 0
    cap = capsys.readouterr()
    data = json.loads(cap.out)
    assert data["n_runs"] == 2 and data["store"] == str(tmp_path / "r.nc")
    assert "2 runs (2 ok" in cap.err


# ----------------------------------------------------------------------------- units
@pytest.mark.parametrize(("deck", "velocity", "rho_ref"), [
    # pt145.bdf: AERO RHOREF 1.145-7 (lbf s^2/in^4; sea level 1.1463e-7)
    ("pt145/pt145.bdf", "in/s", 1.145e-7),
    # two_mode_flutter/0012_flutter.bdf (aero_cards.inc): AERO,0,1.,1.,1. -> unidentified
    ("two_mode_flutter/0012_flutter.bdf", "deck length unit/s", 1.0),
])
def test_flutter_json_has_the_decks_units(deck: str, velocity: str, rho_ref: float,
                                          nastran_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "f.json"
    assert _run(["flutter", str(nastran_dir / deck), "--json", str(out)]) == 0
    units = json.loads(out.read_text())["units"]
    assert units["velocity"] == velocity
    assert units["rho_ref"] == pytest.approx(rho_ref)
    assert units["frequency_hz"] == "Hz" and units["wtmass"] == 1.0
    assert units["velocity"] != "m/s"


def test_builtin_case_json_is_si(tmp_path: Path) -> None:
    out = tmp_path / "g.json"
    assert _run(["flutter", "--case", "goland", "--quiet", "--json", str(out)]) == 0
    assert json.loads(out.read_text())["units"]["velocity"] == "m/s"


@pytest.mark.parametrize(("argv", "holds"), [
    (["run", str(TINY_JOB)], "the job's figures, summary.json and report.html"),
    (["init", str(TAIL)], "the drafted side file and job.toml"),
    (["surrogate", "train", str(TAIL)], "the surrogate artifact (model.skops and card.json)"),
    (["surrogate", "retrain", str(TAIL), str(TAIL)],
     "the surrogate artifact (model.skops and card.json)"),
])
def test_out_folder_that_is_a_file_is_refused(argv: list[str], holds: str, tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 21: ``run --out FILE`` gave a bare "'FILE' File exists" after the config was
    read; now exit 1 before anything runs, saying a folder was expected, for what."""
    f = tmp_path / "afile.txt"
    f.write_text("x")
    assert _run([*argv, "--out", str(f)]) == 1
    cap = capsys.readouterr()
    assert cap.err.strip().splitlines() == [
        f"flutterrisk {argv[0]}: error: --out {str(f)!r} is an existing file; expected a "
        f"folder for {holds} (an existing folder, or a new path: it is created)"]
    assert cap.out == "" and f.read_text() == "x"


def test_sample_model_that_is_a_directory_is_named(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """A directory as MODEL was "deck not found"; the deck reader's own word for it."""
    assert _run(["sample", str(tmp_path), "--n-runs", "2"]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        f"flutterrisk sample: error: MODEL {str(tmp_path)!r} is a directory; expected a "
        "NASTRAN deck file (e.g. models/tail/tail.bdf)"]


def test_sample_out_that_is_not_a_store_is_refused(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """``sample --out FILE`` with a text file: what was expected, not HDF5's "file
    signature not found"; a NetCDF file (the shipped demo store) passes the check."""
    from flutterrisk.cli.sample import _check_out_store

    _check_out_store(ROOT / "models" / "tail" / "demo" / "runs2.nc")  # no error
    f = tmp_path / "afile.txt"
    f.write_text("hello\n")
    assert _run(["sample", str(TAIL), "--n-runs", "2", "--out", str(f)]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [
        f"flutterrisk sample: error: --out {str(f)!r} is an existing file that is not a "
        "NetCDF run store; expected a run store to resume (a folder written by "
        "'flutterrisk sample', or one NetCDF file) or a new path"]
    assert f.read_text() == "hello\n"


@pytest.mark.parametrize("command", ["sample", "fleet"])
def test_unwritable_out_is_input_error(command: str, nastran_dir: Path, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "file.txt").write_text("x")
    bad = tmp_path / "file.txt" / "runs.nc"
    assert _run([*_minimal_args(command, nastran_dir), "--out", str(bad)]) == 1
    err = capsys.readouterr().err
    assert f"cannot write --out file {str(bad)!r}" in err and "Traceback" not in err
