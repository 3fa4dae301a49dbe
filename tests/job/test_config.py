"""The job config schema: defaults, path resolution, and errors that name the key."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from flutterrisk.errors import InputError
from flutterrisk.job.config import (
    RULE_TABLES,
    SCHEMA,
    load_config,
    schema_text,
    validate_config,
)

DECK = {"model": {"deck": "d.bdf"}}


def test_defaults_fill_every_key(tmp_path: Path) -> None:
    cfg = validate_config(DECK, tmp_path)
    assert set(cfg.values) == set(SCHEMA) | set(RULE_TABLES)
    # no rules over the side file by default
    assert cfg.values["panels"] == cfg.values["damage_zones"] == []
    assert cfg.values["random_field"] == {} and cfg.side_file is None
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
    # never read by the job, removed in issue 26 (fleet.population_size is the size)
    ({**DECK, "surrogate": {"n_population": 4000}}, "[surrogate]: unknown keys "
                                                    "['n_population']"),
    ({**DECK, "surrogate": {"holdout": 1.0}}, "surrogate.holdout must be a number > 0 and < 1"),
    ({**DECK, "surrogate": {"regenerate": "no"}}, "surrogate.regenerate must be true or false, "
                                                  "got 'no'"),
    ({"model": {"deck": ""}}, "model.deck must be a path (string), got ''"),
    # issue 21: accepted at load before, failing only under --regenerate (naming --damage)
    ({**DECK, "virtual_tests": {"damage": "bogus"}},
     "job config: virtual_tests.damage: expected none, random or key=value pairs "
     "(size=150mm[,type=hole|delamination][,repair=F][,mass=KG][,zone=F|NAME][,count=N]"
     "[,p_repair=P]), got 'bogus' in 'bogus'"),
    ({**DECK, "virtual_tests": {"damage": "size=150mm,type=crack"}},
     "job config: virtual_tests.damage: type must be one of ['delamination', 'hole'], got "
     "'crack'"),
    ({**DECK, "virtual_tests": {"damage": 3}}, "virtual_tests.damage must be a string"),
    # issue 21: not checked against fleet.aircraft before (the model grew to 501 aircraft)
    ({**DECK, "fleet": {"aircraft": 100, "tests": [{"aircraft": 0, "measured": 1.1},
                                                   {"aircraft": 500, "measured": 1.2}]}},
     "job config: fleet.tests[1].aircraft = 500 is not an aircraft of the fleet: "
     "fleet.aircraft = 100 gives indices 0..99"),
    ({**DECK, "fleet": {"aircraft": 20, "tests": [{"aircraft": 20, "measured": 1.1}]}},
     "fleet.tests[0].aircraft = 20 is not an aircraft of the fleet: fleet.aircraft = 20 "
     "gives indices 0..19"),
    ({"model": "d.bdf"}, "[model] must be a table"),
    # issue 25 sec. 4: resolved or marked, design margin for a target POF
    ({**DECK, "margins": {"coverage_share": 1.0}},
     "margins.coverage_share must be a number > 0 and < 1, got 1.0"),
    ({**DECK, "margins": {"coverage_runs": 0}}, "margins.coverage_runs must be an integer >= 1"),
    ({**DECK, "margins": {"target_pof": 1.5}}, "margins.target_pof must be a number >= 0 and < 1"),
    ({**DECK, "margins": {"target_pof_of": "fleet"}},
     "margins.target_pof_of must be one of ['life_damaged', 'life_undamaged', 'fleet_prior', "
     "'e9_y1'], got 'fleet'"),
    ({**DECK, "margins": {"active": "yes"}}, "margins.active must be true or false"),
    ({**DECK, "margins": {"active": True, "active_budget": 40}},
     "margins.active_min_solves = 50 is above margins.active_budget = 40"),
    ({**DECK, "margins": {"active_target_cov": 0.0}},
     "margins.active_target_cov must be a number > 0 and < 1"),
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

    from flutterrisk.provenance import file_sha256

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


def test_valid_damage_options_load(tmp_path: Path) -> None:
    for text in ("none", "random", "size=150mm,type=hole,repair=0.9,mass=0.2", "size=6in"):
        cfg = validate_config({**DECK, "virtual_tests": {"damage": text}}, tmp_path)
        assert cfg["virtual_tests"]["damage"] == text  # kept as given, parsed by the sampler


def test_last_aircraft_of_the_fleet_may_be_tested(tmp_path: Path) -> None:
    raw = {**DECK, "fleet": {"aircraft": 20, "tests": [{"aircraft": 19, "measured": 1.1}]}}
    assert validate_config(raw, tmp_path)["fleet"]["tests"][0]["aircraft"] == 19


@pytest.mark.parametrize(("table", "key", "value", "what", "how"), [
    ("life", "lives", 99999999999999999, "life.lives = 99999999999999999",
     "1.22e+13 random-stream blocks of 8192 lives x 400 B"),
    ("margins", "lives", 10**16, "margins.lives = 10000000000000000",
     "1.22e+12 random-stream blocks of 8192 lives x 400 B"),
    ("fleet", "fleets", 10**6, "fleet.fleets x fleet.aircraft = 1000000 x 1000000",
     "4 arrays of 1000000 fleets x 1000000 aircraft x 8 B"),
])
def test_sizes_beyond_the_memory_are_refused_at_load(table: str, key: str, value: int,
                                                     what: str, how: str,
                                                     tmp_path: Path) -> None:
    """Issue 21: ``life.lives = 99999999999999999`` gave a MemoryError traceback after the
    sampling stages. Now refused at load with the estimate, how it is made and the limit.
    The estimates: ceil(1e17 / 8192) = 1.22e13 blocks x 400 B = 4.9e15 B = 4.4e3 TiB;
    4 x 8 B x 1e6 x 1e6 = 3.2e13 B = 29 TiB. Both exceed any machine this runs on."""
    from flutterrisk.checks import format_bytes, memory_limit
    from flutterrisk.job.config import memory_needs

    limit = memory_limit()
    assert limit is not None and limit < 2**40  # the CI machines have < 1 TiB
    raw = {**DECK, table: {key: value, **({"aircraft": 10**6} if table == "fleet" else {})}}
    with pytest.raises(InputError) as exc:
        validate_config(raw, tmp_path)
    assert len(memory_needs(validate_config(DECK, tmp_path).values)) == 4  # defaults load
    msg = str(exc.value)
    assert msg.startswith(f"job config: {what} needs about ")
    assert f"of memory ({how}), more than this machine's {format_bytes(limit)}" in msg
    assert "\n" not in msg


def test_memory_estimate_of_the_lives_is_the_blocks(tmp_path: Path) -> None:
    from flutterrisk.job.config import memory_needs

    cfg = validate_config({**DECK, "life": {"lives": 40_000}}, tmp_path)
    nbytes, how = memory_needs(cfg.values)["life.lives = 40000"]
    assert nbytes == 5 * 400  # ceil(40000 / 8192) = 5 blocks
    assert how == "5 random-stream blocks of 8192 lives x 400 B"


def test_overrides_set_keys_over_the_file(tmp_path: Path) -> None:
    """``flutterrisk run --set TABLE.KEY=VALUE``: TOML values over the file, nested tables,
    bare words as strings; the schema still checks them and names the key."""
    f = tmp_path / "job.toml"
    f.write_text('[model]\ndeck = "d.bdf"\n[margins]\nactive_budget = 450\n')
    cfg = load_config(f, ["margins.active=true", "margins.active_budget=600",
                          "margins.active_method=kriging", "fleet.bayes.draws = 2000",
                          "margins.values=[1.1, 1.2]"])
    mg = cfg["margins"]
    assert mg["active"] is True and mg["active_budget"] == 600
    assert mg["active_method"] == "kriging" and mg["values"] == [1.1, 1.2]
    assert cfg["fleet.bayes"]["draws"] == 2000
    assert load_config(f)["margins"]["active"] is False  # the file itself unchanged


@pytest.mark.parametrize(("override", "msg"), [
    ("margins.active", "expected TABLE.KEY=VALUE"),
    ("active=true", "expected TABLE.KEY=VALUE"),
    ("margins.active=", "expected TABLE.KEY=VALUE"),
    ("margins.values=[1.1,", "is not a TOML value"),
    ("model.deck.x=1", "'deck' is a key, not a table"),
    ("margins.active_method=simplex", "margins.active_method"),
    ("margins.nope=1", "nope"),
])
def test_bad_overrides_name_the_problem(tmp_path: Path, override: str, msg: str) -> None:
    f = tmp_path / "job.toml"
    f.write_text('[model]\ndeck = "d.bdf"\n')
    with pytest.raises(InputError, match=msg.replace("[", r"\[")):
        load_config(f, [override])
