"""The ``[tested_aircraft]`` table of the job config: defaults and one-line errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from flutterrisk.errors import InputError
from flutterrisk.job.config import load_config, validate_config

DECK = {"model": {"deck": "d.bdf"}}
ON = {"enabled": True}


def test_defaults_are_off_and_sane(tmp_path: Path) -> None:
    ta = validate_config(DECK, tmp_path)["tested_aircraft"]
    assert ta["enabled"] is False  # opt-in: the stage solves a variant of the deck
    assert ta["modes"] == [1, 2, 3] and ta["gvt_error"] == 0.01 and ta["chains"] == 2
    # the default variant (seed 2026) is not a run of a default store (seed 0)
    assert ta["variant_seed"] != validate_config(DECK, tmp_path)["virtual_tests"]["seed"]


@pytest.mark.parametrize(("table", "message"), [
    ({"modes": [0, 1]}, "tested_aircraft.modes must be a non-empty list of distinct "
                        "integers >= 1 (1-based modes), got [0, 1]"),
    ({"modes": [1, 1]}, "tested_aircraft.modes must be a non-empty list"),
    ({"modes": []}, "tested_aircraft.modes must be a non-empty list"),
    ({"gvt_error": 1.5}, "tested_aircraft.gvt_error must be a number > 0 and < 1, got 1.5"),
    ({"gvt_error": 0}, "tested_aircraft.gvt_error must be a number > 0 and < 1, got 0"),
    ({"chains": 1}, "tested_aircraft.chains must be an integer >= 2, got 1"),
    ({"draws": 10}, "tested_aircraft.draws must be an integer >= 50, got 10"),
    ({"enabled": "yes"}, "tested_aircraft.enabled must be true or false, got 'yes'"),
    ({"nuts_without_gvt": 1}, "tested_aircraft.nuts_without_gvt must be true or false, "
                              "got 1"),
    ({"frequency_holdout": 1.0}, "tested_aircraft.frequency_holdout must be a number > 0 "
                                 "and < 1, got 1.0"),
    ({"noise": 1}, "[tested_aircraft]: unknown keys ['noise']"),
    ({**ON, "aircraft": 100}, "tested_aircraft.aircraft = 100 is not an aircraft of the "
                              "fleet: fleet.aircraft = 100 gives indices 0..99"),
    ({**ON, "aircraft": 3}, "tested_aircraft.aircraft = 3 has no flight test in "
                            "fleet.tests (flight-tested aircraft: [0])"),
    ({**ON, "variant_seed": 0, "variant_index": 5},
     "tested_aircraft.variant_seed = 0 and variant_index = 5 is run 5 of the store"),
])
def test_bad_keys_are_refused_in_one_line(table: dict, message: str, tmp_path: Path) -> None:
    with pytest.raises(InputError) as exc:
        validate_config({**DECK, "tested_aircraft": table}, tmp_path)
    text = str(exc.value)
    assert message in text and text.startswith("job config") and "\n" not in text


def test_variant_beyond_the_store_is_accepted(tmp_path: Path) -> None:
    """Same experiment seed as the store, but an index past its runs: not a training run."""
    cfg = validate_config({**DECK, "virtual_tests": {"n_runs": 40},
                           "tested_aircraft": {**ON, "variant_seed": 0, "variant_index": 40}},
                          tmp_path)
    assert cfg["tested_aircraft"]["variant_index"] == 40


def test_shipped_demo_enables_the_gvt() -> None:
    root = Path(__file__).resolve().parents[2]
    cfg = load_config(root / "models" / "tail" / "demo" / "tail_job.toml")
    ta = cfg["tested_aircraft"]
    assert ta["enabled"] is True and ta["aircraft"] == 0
    assert any(t["aircraft"] == 0 for t in cfg["fleet"]["tests"])  # the flight-tested one
    assert (ta["variant_seed"], ta["variant_index"]) == (2026, 0)
