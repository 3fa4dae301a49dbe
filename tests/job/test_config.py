"""The job config schema: defaults, path resolution, and errors that name the key."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from flutterrisk.errors import InputError
from flutterrisk.job.config import SCHEMA, load_config, schema_text, validate_config

DECK = {"model": {"deck": "d.bdf"}}


def test_defaults_fill_every_key(tmp_path: Path) -> None:
    cfg = validate_config(DECK, tmp_path)
    assert set(cfg.values) == set(SCHEMA)
    for table, spec in SCHEMA.items():
        assert set(cfg[table]) == set(spec), table
    assert cfg["fleet"]["y_mean"] == 0.9 and cfg["fleet.bayes"]["chains"] == 2
    assert cfg["model"]["design_margin"] is None and cfg["model"]["v_dive"] is None
    assert cfg.path("model", "deck") == (tmp_path / "d.bdf").resolve()
    assert cfg.path("surrogate", "artifact") == (tmp_path / "surrogate").resolve()
    assert cfg["surrogate"]["regenerate"] is True


def test_schema_text_is_the_defaults_as_toml(tmp_path: Path) -> None:
    """``flutterrisk run --schema`` prints valid TOML that validates to the defaults."""
    raw = tomllib.loads(schema_text())
    raw["model"]["deck"] = "d.bdf"
    assert validate_config(raw, tmp_path).values == validate_config(DECK, tmp_path).values


@pytest.mark.parametrize(("raw", "message"), [
    ({}, "model.deck is required"),
    ({**DECK, "fleets": {}}, "unknown table [fleets]"),
    ({**DECK, "fleet": {"y_sd": 0.1}}, "[fleet]: unknown keys ['y_sd']"),
    ({**DECK, "fleet": {"y_std": -1}}, "fleet.y_std must be a number >= 0, got -1"),
    ({**DECK, "fleet": {"cov_x": "runs"}}, "fleet.cov_x must be a number >= 0 and < 1, got "
                                           "'runs'"),
    ({**DECK, "job": {"seed": "7"}}, "job.seed must be an integer >= 0, got '7'"),
    ({**DECK, "job": {"seed": True}}, "job.seed must be an integer >= 0, got True"),
    ({**DECK, "fleet": {"bayes": {"chains": 1}}}, "fleet.bayes.chains must be an integer >= 2"),
    ({**DECK, "fleet": {"bayes": {"draw": 10}}}, "[fleet.bayes]: unknown keys ['draw']"),
    ({**DECK, "fleet": {"bayes": 3}}, "[fleet.bayes] must be a table"),
    ({**DECK, "fleet": {"tests": [{"aircraft": 0}]}},
     "fleet.tests[0] needs exactly one of measured / no_flutter_up_to"),
    ({**DECK, "fleet": {"tests": [{"aircraft": 0, "measured": 1.1, "when": 3}]}},
     "fleet.tests[0]: unknown keys ['when']"),
    ({**DECK, "fleet": {"tests": [{"measured": float("nan")}]}},
     "fleet.tests[0].measured must be a number > 0, got nan"),
    ({**DECK, "margins": {"values": [1.3, 1.2]}}, "margins.values must be increasing"),
    ({**DECK, "margins": {"values": [1.0, 1.2]}}, "margins.values[0] must be a number > 1"),
    ({**DECK, "life": {"inspection_intervals": []}}, "life.inspection_intervals must be a "
                                                     "non-empty list"),
    ({**DECK, "surrogate": {"model": "svm"}}, "surrogate.model must be one of "
                                              "['min-of-experts', 'mixture', 'gp'], got 'svm'"),
    ({**DECK, "surrogate": {"holdout": 1.0}}, "surrogate.holdout must be a number > 0 and < 1"),
    ({**DECK, "surrogate": {"regenerate": "no"}}, "surrogate.regenerate must be true or false, "
                                                  "got 'no'"),
    ({"model": {"deck": ""}}, "model.deck must be a path (string), got ''"),
    ({"model": "d.bdf"}, "[model] must be a table"),
])
def test_bad_config_names_the_key_and_value(raw: dict, message: str, tmp_path: Path) -> None:
    with pytest.raises(InputError) as exc:
        validate_config(raw, tmp_path)
    assert message in str(exc.value)
    assert str(exc.value).startswith("job config")


def test_load_config_relative_to_its_folder(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    f = tmp_path / "sub" / "job.toml"
    f.write_text('[model]\ndeck = "../tail.bdf"\n[virtual_tests]\nstore = "/abs/runs.nc"\n')
    cfg = load_config(f)
    assert cfg.path("model", "deck") == (tmp_path / "tail.bdf").resolve()
    assert cfg.path("virtual_tests", "store") == Path("/abs/runs.nc")
    assert cfg.source == f.resolve()


@pytest.mark.parametrize(("text", "message"), [
    (None, "not found"),
    ("[model\ndeck = 1", "not valid TOML"),
])
def test_load_config_file_errors(text: str | None, message: str, tmp_path: Path) -> None:
    f = tmp_path / "job.toml"
    if text is not None:
        f.write_text(text)
    with pytest.raises(InputError, match=message):
        load_config(f)


def test_shipped_config_is_valid() -> None:
    """``make demo``'s config: tail-gen 2, its own store, the shipped (fixed) surrogate."""
    import json

    from flutterrisk.surrogates.data import file_sha256

    root = Path(__file__).resolve().parents[2]
    cfg = load_config(root / "models" / "tail" / "demo" / "tail_job.toml")
    deck = (root / "models" / "tail" / "tail2.bdf").resolve()
    assert cfg.path("model", "deck") == deck
    assert cfg["model"]["design_margin"] == 1.96  # tail2 (EAS matched point) needs it given
    assert cfg.path("virtual_tests", "store").is_file()
    art = cfg.path("surrogate", "artifact")
    assert art == (root / "surrogates" / "tail2").resolve()
    assert cfg["surrogate"]["regenerate"] is False  # --regenerate never overwrites it
    card = json.loads((art / "card.json").read_text())
    assert card["deck_sha256"] == file_sha256(deck)
    # the job's store is not the surrogate's training store: all its runs are held out
    assert card["training_store_sha256"] != file_sha256(cfg.path("virtual_tests", "store"))
