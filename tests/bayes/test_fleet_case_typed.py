"""The typed input and result of ``run_fleet_case`` (issue 26, "typed results"): a
:class:`FleetCase` built in code gives the result of the same case's tables, and
``to_dict()`` has exactly the keys the dict result had, in the same order."""

from __future__ import annotations

import dataclasses

import pytest

from flutterrisk.bayes.data import FlightTest
from flutterrisk.bayes.fleet_case import (
    BAYES_KEYS,
    BayesSettings,
    FleetCase,
    FleetCaseResult,
    flight_tests_from_config,
    run_fleet_case,
)
from flutterrisk.errors import InputError
from flutterrisk.reliability.flight_tests import DesignCase

TABLES = {"name": "typed", "seed": 3,
          "prior": {"y_mean": 0.95, "y_std": 0.05, "cov_x": 0.05, "margin": 1.2},
          "measurement_error": 0.01,
          "tests": [{"aircraft": 0, "measured": 1.05},
                    {"aircraft": 1, "no_flutter_up_to": 0.8}],
          "bayes": {"draws": 300, "tune": 300}}
#: the keys of the dict run_fleet_case returned before issue 26 (fleet_case.py, method
#: branches of run_fleet_case and _run_posterior at commit 0b62d26)
MC_KEYS = ["name", "method", "seed", "case", "airspeed", "measurement_error", "analysis_only",
           "flight_tested", "population", "tests_per_fleet", "redesigned_fraction", "note"]
GRID_KEYS = ["name", "method", "seed", "case", "airspeed", "measurement_error", "tests",
             "certified_design_factor", "prior_pof", "prior_pof_method", "posterior"]


def _typed() -> FleetCase:
    return FleetCase(design=DesignCase("typed", 0.95, 0.05, 0.05, 1.2, "explicit prior"),
                     seed=3, measurement_error=0.01,
                     tests=(FlightTest(0, 0, 1.05), FlightTest(0, 1, 0.8, censored=True)),
                     bayes=BayesSettings(draws=300, tune=300))


def test_from_config_is_the_typed_case() -> None:
    assert FleetCase.from_config(TABLES) == _typed()


@pytest.mark.parametrize(("method", "keys"), [("mc", MC_KEYS), ("grid", GRID_KEYS)])
def test_typed_input_gives_the_tables_result(method: str, keys: list[str]) -> None:
    a = run_fleet_case(_typed(), method=method)
    b = run_fleet_case(TABLES, method=method)
    assert isinstance(a, FleetCaseResult)
    assert a.to_dict() == b.to_dict()
    assert list(a.to_dict()) == keys
    assert a.method == method and a.seed == 3 and a.name == "typed"


def test_overrides_and_checks() -> None:
    fc = _typed()
    assert run_fleet_case(fc, method="grid", seed=5).seed == 5
    with pytest.raises(InputError, match="method must be one of"):
        dataclasses.replace(fc, method="fast")
    with pytest.raises(InputError, match="envelope must be > 0"):
        dataclasses.replace(fc, envelope=0.0)
    with pytest.raises(InputError, match="bayes: unknown keys"):
        BayesSettings.from_config({"draw": 10})
    assert set(dataclasses.asdict(BayesSettings())) == set(BAYES_KEYS)
    with pytest.raises(InputError, match="exactly one of"):
        flight_tests_from_config([{"aircraft": 0}])
