"""Run a fleet case from a small TOML/YAML file (the ``flutterrisk fleet`` command).

Case file keys (all optional except a prior)::

    name = "composite fin, fleet A"
    method = "bayes"                 # "mc" (METHOD.md sec. 5 redesign Monte Carlo),
                                     # "bayes" (PyMC hierarchical) or "grid" (exact, 1 fleet)
    seed = 0
    design_case = "composite_unconservative"    # a METHOD.md table row, or:
    [prior]                                      # explicit values (override the row)
    y_mean = 0.9
    y_std = 0.09
    cov_x = 0.06
    margin = 1.15
    [population]                                 # mc only
    fleets = 100
    aircraft = 100
    [airspeed]                                   # default [E7] and [E8]
    flaps_retracted = "flaps_retracted"          # or "CRJ100", or {mu = 1.0, beta = 0.0063}
    flaps_extended = {mu = 1.0, beta = 0.038}
    measurement_error = 0.01
    test_speed_range = [0.5, 1.6]
    envelope = 1.0                               # highest speed flown, units of V_D
    [[tests]]                                    # flight tests of the fleet of interest
    aircraft = 0
    measured = 0.97                              # measured X_m (units of V_DFS)
    [[redesigns]]                                # design history (bayes, grid)
    design = 1
    factor = 1.0309                              # e.g. 1 / X_m of the failed test
    [[tests]]
    aircraft = 1
    design = 1                                   # flown on the redesigned fleet
    no_flutter_up_to = 0.8696                    # censored: no flutter up to V_D
    [[tests]]                                    # above V_D only as an extrapolation
    aircraft = 1                                 # (1 % uncertainty, measurement_error)
    design = 1
    no_flutter_up_to = 1.0
    extrapolated = true
    [[fleet_records]]                            # other fleets' measured Y (bayes)
    value = 0.93
    sd = 0.02
    [bayes]
    learn_hyperparameters = true                 # default: true when fleet_records given
    draws = 1000
    tune = 1000
    chains = 2
    cores = 1
    sampler = "pymc"                             # or "nutpie" (when installed)
    netcdf = "out/fleet.nc"

:class:`FleetCase` is the case checked (the typed input of ``run_fleet_case``; the job
builds one directly); ``run_fleet_case`` returns a :class:`FleetCaseResult`, whose
``to_dict()`` is the JSON of ``flutterrisk fleet``.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from flutterrisk.bayes.data import FleetData, FleetRecord, FlightTest, Redesign
from flutterrisk.checks import finite_scalar
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import Gumbel, gumbel_from_config
from flutterrisk.reliability.flight_tests import DesignCase, design_case, simulate_flight_tests
from flutterrisk.reliability.pof import DEFAULT_MARGIN

_TOP_KEYS = {
    "name", "method", "seed", "design_case", "prior", "population", "airspeed",
    "measurement_error", "test_speed_range", "tests", "fleet_records", "bayes",
    "redesigns", "envelope",
}
#: keys of a case's ``[bayes]`` table (:class:`BayesSettings`)
BAYES_KEYS = ("learn_hyperparameters", "draws", "tune", "chains", "cores", "target_accept",
              "netcdf", "mu_sd", "log_sd", "sampler")
_TEST_KEYS = {"aircraft", "measured", "no_flutter_up_to", "design", "extrapolated"}
METHODS = ("mc", "bayes", "grid")


def read_fleet_case(path: str | Path) -> dict[str, Any]:
    """Read a fleet case file (``.toml``, ``.yaml``/``.yml`` or ``.json``).

    (``load_case`` until issue 26, the name of :func:`flutterrisk.problems.cases.load_case`,
    which builds a built-in flutter problem.)

    Parameters
    ----------
    path : str or Path
        The case file.

    Returns
    -------
    dict
        Its tables as read (checked by :func:`run_fleet_case`).

    Raises
    ------
    InputError
        The file is missing, of another type, or not a mapping.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"case file {str(path)!r} not found")
    suffix = path.suffix.lower()
    try:
        if suffix == ".toml":
            with path.open("rb") as fh:
                return tomllib.load(fh)
        if suffix in (".yaml", ".yml"):
            import yaml

            cfg = yaml.safe_load(path.read_text())
            if not isinstance(cfg, dict):
                raise InputError(f"{path}: the YAML document must be a mapping")
            return cfg
        if suffix == ".json":
            return json.loads(path.read_text())
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"{path}: cannot parse: {exc}") from None
    except Exception as exc:  # yaml.YAMLError without importing yaml at module level
        if type(exc).__module__.startswith("yaml"):
            raise InputError(f"{path}: cannot parse YAML: {exc}") from None
        raise
    raise InputError(f"case file {str(path)!r}: use .toml, .yaml/.yml or .json")


def _case_from_config(cfg: Mapping[str, Any]) -> DesignCase:
    base = design_case(cfg["design_case"]) if "design_case" in cfg else None
    prior = dict(cfg.get("prior", {}))
    unknown = set(prior) - {"y_mean", "y_std", "cov_x", "margin"}
    if unknown:
        raise InputError(f"prior: unknown keys {sorted(unknown)}")
    if base is None and not {"y_mean", "y_std", "cov_x"} <= set(prior):
        raise InputError("give design_case or prior.y_mean, prior.y_std and prior.cov_x")
    vals: dict[str, Any] = {
        "y_mean": base.y_mean if base else None,
        "y_std": base.y_std if base else None,
        "cov_x": base.cov_x if base else None,
        "margin": base.margin if base else DEFAULT_MARGIN,
    }
    for k, v in prior.items():
        vals[k] = finite_scalar(f"prior.{k}", v)
    name = str(cfg.get("name", base.name if base else "custom"))
    desc = base.description if base else "explicit prior"
    try:
        return DesignCase(name, vals["y_mean"], vals["y_std"], vals["cov_x"], vals["margin"],
                          desc)
    except InputError as exc:
        raise InputError(f"prior.{exc}") from None


def flight_tests_from_config(tests: Sequence[Any]) -> tuple[FlightTest, ...]:
    """The ``[[tests]]`` tables of a case (fleet 0, the tested fleet), checked.

    Parameters
    ----------
    tests : sequence of dict
        Tables with ``aircraft`` (default: the index), exactly one of ``measured`` /
        ``no_flutter_up_to`` (units of ``V_DFS``), optional ``design`` (int >= 0) and
        ``extrapolated`` (bool).

    Returns
    -------
    tuple of FlightTest
        One per table, in order.

    Raises
    ------
    InputError
        A table with unknown keys, both or neither value, or bad values (named).
    """
    out = []
    for i, t in enumerate(tests):
        if not isinstance(t, dict):
            raise InputError(f"tests[{i}] must be a table with aircraft and measured or "
                             "no_flutter_up_to")
        unknown = set(t) - _TEST_KEYS
        if unknown:
            raise InputError(f"tests[{i}]: unknown keys {sorted(unknown)}")
        d = t.get("design", 0)
        if isinstance(d, bool) or not isinstance(d, int) or d < 0:
            raise InputError(f"tests[{i}].design must be an integer >= 0, got {d!r}")
        ext = t.get("extrapolated", False)
        if not isinstance(ext, bool):
            raise InputError(f"tests[{i}].extrapolated must be true or false, got {ext!r}")
        if ("measured" in t) == ("no_flutter_up_to" in t):
            raise InputError(f"tests[{i}] needs exactly one of measured / no_flutter_up_to")
        a = t.get("aircraft", i)
        if isinstance(a, bool) or not isinstance(a, int) or a < 0:
            raise InputError(f"tests[{i}].aircraft must be an integer >= 0, got {a!r}")
        if "measured" in t:
            out.append(FlightTest(0, a, finite_scalar(f"tests[{i}].measured", t["measured"]),
                                  design=d, extrapolated=ext))
        else:
            v = finite_scalar(f"tests[{i}].no_flutter_up_to", t["no_flutter_up_to"])
            out.append(FlightTest(0, a, v, censored=True, design=d, extrapolated=ext))
    return tuple(out)


def _redesigns(cfg: Mapping[str, Any]) -> tuple[Redesign, ...]:
    out = []
    for i, r in enumerate(cfg.get("redesigns", [])):
        if not isinstance(r, dict) or set(r) - {"design", "factor"} or "factor" not in r:
            raise InputError(f"redesigns[{i}] must be a table with factor (and design)")
        d = r.get("design", i + 1)
        if isinstance(d, bool) or not isinstance(d, int):
            raise InputError(f"redesigns[{i}].design must be an integer >= 1, got {d!r}")
        out.append(Redesign(0, d, finite_scalar(f"redesigns[{i}].factor", r["factor"])))
    return tuple(out)


@dataclass(frozen=True)
class BayesSettings:
    """The ``[bayes]`` table of a fleet case: the PyMC model's sampler settings.

    Attributes
    ----------
    learn_hyperparameters : bool or None
        Learn the population hyperparameters from ``fleet_records``; None: when there
        are records.
    draws, tune, chains, cores : int
        NUTS draws and tuning steps per chain, chains, processes.
    target_accept : float
        NUTS target acceptance.
    netcdf : str or None
        Where to save the InferenceData.
    mu_sd, log_sd : float
        Hyperprior scales of the population mean and log-SD (learned hyperparameters).
    sampler : str
        ``"pymc"`` or ``"nutpie"``.
    """

    learn_hyperparameters: bool | None = None
    draws: int = 1000
    tune: int = 1000
    chains: int = 2
    cores: int = 1
    target_accept: float = 0.9
    netcdf: str | None = None
    mu_sd: float = 0.03
    log_sd: float = 0.3
    sampler: str = "pymc"

    @classmethod
    def from_config(cls, table: Mapping[str, Any]) -> BayesSettings:
        """The settings of a ``[bayes]`` table (missing keys take the defaults).

        Parameters
        ----------
        table : mapping
            Keys of :data:`BAYES_KEYS`.

        Returns
        -------
        BayesSettings

        Raises
        ------
        InputError
            Unknown keys.
        """
        b = dict(table)
        bad = set(b) - set(BAYES_KEYS)
        if bad:
            raise InputError(f"bayes: unknown keys {sorted(bad)}; allowed {sorted(BAYES_KEYS)}")
        return cls(**b)


@dataclass(frozen=True)
class FleetCase:
    """A fleet case, checked: the typed input of :func:`run_fleet_case`.

    :meth:`from_config` reads the TOML/YAML tables of the module docstring into it.

    Attributes
    ----------
    design : DesignCase
        Prior of ``Y``, ``COV_X``, margin; its ``name`` is the case's.
    method : {"mc", "bayes", "grid"}
        METHOD.md sec. 5 redesign Monte Carlo, PyMC hierarchical model, exact grid.
    seed : int
        Seed of the Monte Carlo or of the sampler.
    flaps_retracted, flaps_extended : Gumbel
        Life-maximum airspeed laws (units of ``V_D``).
    measurement_error : float
        Relative flight-test error.
    tests : tuple of FlightTest
        Flight tests of the tested fleet (fleet 0).
    redesigns : tuple of Redesign
        Its design history.
    fleet_records : tuple of FleetRecord
        Other fleets' measured ``Y`` (fleets ``1, 2, ...``).
    record_names : tuple of str
        Their names.
    test_speed_range : (float, float)
        Range of flown test speeds (units of ``V_DFS``).
    envelope : float
        Highest speed flown (units of ``V_D``).
    fleets, aircraft : int
        Monte Carlo population (method ``mc``).
    bayes : BayesSettings
        Sampler settings (method ``bayes``).
    """

    design: DesignCase
    method: str = "mc"
    seed: int = 0
    flaps_retracted: Gumbel = field(
        default_factory=lambda: gumbel_from_config("flaps_retracted"))
    flaps_extended: Gumbel = field(
        default_factory=lambda: gumbel_from_config("flaps_extended"))
    measurement_error: float = 0.01
    tests: tuple[FlightTest, ...] = ()
    redesigns: tuple[Redesign, ...] = ()
    fleet_records: tuple[FleetRecord, ...] = ()
    record_names: tuple[str, ...] = ()
    test_speed_range: tuple[float, float] = (0.5, 1.6)
    envelope: float = 1.0
    fleets: int = 100
    aircraft: int = 100
    bayes: BayesSettings = field(default_factory=BayesSettings)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise InputError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.envelope <= 0:
            raise InputError(f"envelope must be > 0 (units of V_D), got {self.envelope}")

    @property
    def name(self) -> str:
        """The case's name (its design case's)."""
        return self.design.name

    @classmethod
    def from_config(cls, cfg: Mapping[str, Any], method: str | None = None,
                    seed: int | None = None) -> FleetCase:
        """A case from its tables (the module docstring), checked.

        Parameters
        ----------
        cfg : mapping
            The case's tables (:func:`read_fleet_case`).
        method : str, optional
            Overrides ``method``.
        seed : int, optional
            Overrides ``seed``.

        Returns
        -------
        FleetCase

        Raises
        ------
        InputError
            Unknown keys or bad values, named.
        """
        unknown = set(cfg) - _TOP_KEYS
        if unknown:
            raise InputError(f"case: unknown keys {sorted(unknown)}; allowed "
                             f"{sorted(_TOP_KEYS)}")
        method = method or cfg.get("method", "mc")
        if method not in METHODS:
            raise InputError(f"method must be one of {METHODS}, got {method!r}")
        seed = int(cfg.get("seed", 0) if seed is None else seed)
        design = _case_from_config(cfg)
        air = dict(cfg.get("airspeed", {}))
        bad = set(air) - {"flaps_retracted", "flaps_extended"}
        if bad:
            raise InputError(f"airspeed: unknown keys {sorted(bad)}")
        retr = gumbel_from_config(air.get("flaps_retracted", "flaps_retracted"),
                                  "airspeed.flaps_retracted")
        ext = gumbel_from_config(air.get("flaps_extended", "flaps_extended"),
                                 "airspeed.flaps_extended")
        e = finite_scalar("measurement_error", cfg.get("measurement_error", 0.01))
        tests = flight_tests_from_config(cfg.get("tests", []))
        pop_cfg = dict(cfg.get("population", {}))
        bad = set(pop_cfg) - {"fleets", "aircraft"}
        if bad:
            raise InputError(f"population: unknown keys {sorted(bad)}")
        rng_range = cfg.get("test_speed_range", (0.5, 1.6))
        if not isinstance(rng_range, list | tuple) or len(rng_range) != 2:
            raise InputError(f"test_speed_range must be [low, high], got {rng_range!r}")
        recs_cfg = cfg.get("fleet_records", [])
        records = []
        for i, r in enumerate(recs_cfg):
            if not isinstance(r, dict) or set(r) - {"value", "sd", "name"}:
                raise InputError(f"fleet_records[{i}] must have value, sd (and optional "
                                 "name)")
            records.append(FleetRecord(i + 1, finite_scalar(f"fleet_records[{i}].value",
                                                            r.get("value")),
                                       finite_scalar(f"fleet_records[{i}].sd", r.get("sd"))))
        names = tuple(str(r.get("name", f"record_{i + 1}")) for i, r in enumerate(recs_cfg))
        env = finite_scalar("envelope", cfg.get("envelope", 1.0))
        return cls(design=design, method=method, seed=seed, flaps_retracted=retr,
                   flaps_extended=ext, measurement_error=e, tests=tests,
                   redesigns=_redesigns(cfg), fleet_records=tuple(records),
                   record_names=names,
                   test_speed_range=(rng_range[0], rng_range[1]), envelope=env,
                   fleets=pop_cfg.get("fleets", 100), aircraft=pop_cfg.get("aircraft", 100),
                   bayes=BayesSettings.from_config(cfg.get("bayes", {})))


@dataclass(frozen=True)
class FleetCaseResult:
    """What :func:`run_fleet_case` returns; ``to_dict()`` is its JSON (``flutterrisk
    fleet --json``).

    A field that is None is not part of the method's result and is left out of
    :meth:`to_dict`.

    Attributes
    ----------
    name, method : str
        The case and its method.
    seed : int
        The seed used.
    case : DesignCase
        Prior of ``Y``, ``COV_X``, margin.
    flaps_retracted, flaps_extended : Gumbel
        The airspeed laws.
    measurement_error : float
        Relative flight-test error.
    analysis_only, flight_tested : dict or None
        (mc) mean, cov, POFs and their ``resolution`` of the population before and
        after flight tests (:meth:`~flutterrisk.reliability.flight_tests.
        FlightTestPopulation.summary`).
    population : dict or None
        (mc) ``fleets``, ``aircraft``.
    tests_per_fleet, redesigned_fraction : float or None
        (mc) flight tests per fleet, share of fleets redesigned.
    tests : tuple of FlightTest or None
        (grid, bayes) the tested fleet's flight tests.
    certified_design_factor : float or None
        (grid, bayes) flutter-speed factor of the certified design.
    prior_pof : dict or None
        (grid, bayes) ``{airspeed: POF}`` of the untested fleet by quadrature.
    prior_pof_method : str or None
        How ``prior_pof`` was computed.
    posterior : dict or None
        (grid, bayes) ``y`` and ``pof_<airspeed>`` of the tested fleet (mean, median,
        90 % interval; MCSE, Pareto k, reliability), ``ci``.
    hyperparameters, diagnostics : dict or None
        (bayes) posterior hyperparameters; ArviZ convergence diagnostics.
    learn_hyperparameters : bool or None
        (bayes) whether they were learned.
    sampler : str or None
        (bayes) the sampler.
    sampling_seconds : float or None
        (bayes) sampling time [s].
    note : str or None
        A remark on what the method used.
    grid_check : dict or None
        (bayes, fixed hyperparameters) the exact grid's ``Y`` moments and POF.
    netcdf : str or None
        (bayes) the InferenceData file written.
    """

    name: str
    method: str
    seed: int
    case: DesignCase
    flaps_retracted: Gumbel
    flaps_extended: Gumbel
    measurement_error: float
    analysis_only: dict[str, Any] | None = None
    flight_tested: dict[str, Any] | None = None
    population: dict[str, int] | None = None
    tests_per_fleet: float | None = None
    redesigned_fraction: float | None = None
    tests: tuple[FlightTest, ...] | None = None
    certified_design_factor: float | None = None
    prior_pof: dict[str, float] | None = None
    prior_pof_method: str | None = None
    posterior: dict[str, Any] | None = None
    hyperparameters: dict[str, dict[str, float]] | None = None
    learn_hyperparameters: bool | None = None
    diagnostics: dict[str, Any] | None = None
    sampler: str | None = None
    sampling_seconds: float | None = None
    note: str | None = None
    grid_check: dict[str, float] | None = None
    netcdf: str | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON-friendly result (the keys of the method's result, in order)."""
        c = self.case
        out: dict[str, Any] = {
            "name": self.name, "method": self.method, "seed": self.seed,
            "case": {"y_mean": c.y_mean, "y_std": c.y_std, "cov_x": c.cov_x,
                     "margin": c.margin, "description": c.description},
            "airspeed": {k: {"mu": g.mu, "beta": g.beta} for k, g in
                         (("flaps_retracted", self.flaps_retracted),
                          ("flaps_extended", self.flaps_extended))},
            "measurement_error": self.measurement_error,
        }
        for f in fields(self)[7:]:
            v = getattr(self, f.name)
            if v is None:
                continue
            if f.name == "tests":
                v = [{"aircraft": t.aircraft, "value": t.value, "censored": t.censored,
                      "design": t.design, "extrapolated": t.extrapolated} for t in v]
            out[f.name] = v
        return out


def run_fleet_case(
    config_or_path: FleetCase | Mapping[str, Any] | str | Path,
    method: str | None = None,
    seed: int | None = None,
    json_out: str | Path | None = None,
    netcdf: str | Path | None = None,
    x_population: Any = None,
    keep_grid: dict[str, Any] | None = None,
) -> FleetCaseResult:
    """Run a fleet case and return (and optionally write) the result.

    Parameters
    ----------
    config_or_path : FleetCase, mapping or path
        The case: checked (:class:`FleetCase`), its tables (see the module docstring),
        or a TOML/YAML/JSON file of them.
    method : {"mc", "bayes", "grid"}, optional
        Overrides the case's ``method`` (default ``"mc"``).
    seed : int, optional
        Overrides the case's ``seed`` (default 0).
    json_out : path, optional
        Write the result (``to_dict()``) as JSON.
    netcdf : path, optional
        (bayes) save the InferenceData (h5netcdf); overrides ``bayes.netcdf``.
    x_population : XPopulation, optional
        ``X | Y`` of the grid posterior and its POFs
        (:func:`flutterrisk.bayes.grid.grid_posterior`; default METHOD.md's Normal with the
        case's ``cov_x``). Method ``bayes`` (the PyMC model, Normal X) refuses another.
    keep_grid : dict, optional
        (grid, bayes) receives the :class:`~flutterrisk.bayes.grid.GridPosterior` under
        ``"grid"`` (its ``Y`` grid and density).

    Returns
    -------
    FleetCaseResult
        Always: ``name``, ``method``, ``seed``, ``case`` (prior, COV, margin), the
        airspeed laws. ``mc``: ``population``, ``analysis_only``, ``flight_tested``
        (mean, cov, pof_flaps_retracted, pof_flaps_extended), ``tests_per_fleet``,
        ``redesigned_fraction``. ``grid``/``bayes``: ``tests``, ``prior_pof``,
        ``posterior`` (Y and POF of the tested fleet: mean, median, 90 % interval);
        ``bayes`` adds ``hyperparameters``, ``diagnostics``, ``sampler``, ``netcdf``.
    """
    if isinstance(config_or_path, FleetCase):
        fc = config_or_path
        if method is not None or seed is not None:
            fc = replace(fc, method=method or fc.method,
                         seed=fc.seed if seed is None else int(seed))
    else:
        cfg = (read_fleet_case(config_or_path) if isinstance(config_or_path, str | Path)
               else config_or_path)
        fc = FleetCase.from_config(cfg, method, seed)
    base = FleetCaseResult(name=fc.name, method=fc.method, seed=fc.seed, case=fc.design,
                           flaps_retracted=fc.flaps_retracted,
                           flaps_extended=fc.flaps_extended,
                           measurement_error=fc.measurement_error)
    if fc.method == "mc":
        pop = simulate_flight_tests(fc.design, fc.fleets, fc.aircraft, rng=fc.seed,
                                    measurement_error=fc.measurement_error)
        pop.airspeed = {"flaps_retracted": fc.flaps_retracted,
                        "flaps_extended": fc.flaps_extended}
        summ = pop.summary().to_dict()
        result = replace(
            base, analysis_only=summ["analysis_only"], flight_tested=summ["flight_tested"],
            population={"fleets": int(fc.fleets), "aircraft": int(fc.aircraft)},
            tests_per_fleet=float(pop.n_tests.mean()),
            redesigned_fraction=float((pop.n_redesigns > 0).mean()),
            note=("the redesign Monte Carlo simulates its own flight tests; the case's "
                  "observed tests are used by method bayes/grid only") if fc.tests else None)
    else:
        data = _case_data(fc)
        if x_population is not None and fc.method != "grid":
            raise InputError("x_population is a setting of method grid (the PyMC model's X "
                             "is METHOD.md's Normal)")
        result = replace(base, tests=fc.tests, certified_design_factor=data.design_factor(0),
                         **_run_posterior(fc, data, netcdf, x_population, keep_grid))
    if json_out is not None:
        from flutterrisk.jsonio import write_json

        write_json(json_out, result.to_dict())
    return result


def _case_data(fc: FleetCase) -> FleetData:
    """The case's observations as :class:`FleetData` (fleet 0 the tested one)."""
    n_air = max([t.aircraft for t in fc.tests], default=0) + 1
    return FleetData(1 + len(fc.fleet_records), n_air, list(fc.tests), list(fc.fleet_records),
                     ["tested", *fc.record_names], measurement_error=fc.measurement_error,
                     test_speed_range=fc.test_speed_range, redesigns=list(fc.redesigns),
                     envelope=fc.envelope / fc.design.margin)


def _run_posterior(fc: FleetCase, data: FleetData, netcdf: str | Path | None,
                   x_population: Any = None, keep_grid: dict[str, Any] | None = None,
                   ) -> dict[str, Any]:
    """The grid/bayes fields of :class:`FleetCaseResult`."""
    from flutterrisk.bayes.grid import grid_posterior

    case, retr, ext = fc.design, fc.flaps_retracted, fc.flaps_extended
    g = grid_posterior(data, 0, case.y_mean, case.y_std, case.cov_x, case.margin, retr, ext,
                       x_population=x_population)
    if keep_grid is not None:
        keep_grid["grid"] = g
    prior_pof = {k: v["prior_mean"] for k, v in g.pof.items()}
    xname = g.pof["flaps_retracted"]["x_population"]
    prior_method = (f"quadrature: prior N({case.y_mean:.4g}, {case.y_std:.4g}) of Y x {xname} "
                    "X population")
    if fc.method == "grid":
        if data.records:
            raise InputError("method grid uses fixed hyperparameters: fleet_records need "
                             "method bayes")
        post = {
            "y": {"mean": g.mean, "sd": g.sd, "median": g.quantile(0.5),
                  "ci_low": g.quantile(0.05), "ci_high": g.quantile(0.95)},
            # exact (quadrature): no Monte Carlo error, no tail to diagnose
            **{f"pof_{k}": {**{kk: vv for kk, vv in v.items() if kk != "prior_mean"},
                            "mcse": 0.0, "pareto_k": None, "reliable": True}
               for k, v in g.pof.items()},
            "ci": 0.90,
        }
        return {"prior_pof": prior_pof, "prior_pof_method": prior_method, "posterior": post}
    from flutterrisk.bayes.model import HierarchicalPriors, build_fleet_model, sample_fleet_model

    b = fc.bayes
    learn = bool(b.learn_hyperparameters if b.learn_hyperparameters is not None
                 else bool(data.records))
    pri = HierarchicalPriors(case.y_mean, case.y_std, case.cov_x, learn, b.mu_sd, b.log_sd)
    model = build_fleet_model(data, pri, case.margin, retr, ext)
    fp = sample_fleet_model(model, draws=b.draws, tune=b.tune, chains=b.chains,
                            cores=b.cores, seed=fc.seed, target_accept=b.target_accept,
                            sampler=b.sampler)
    from flutterrisk.bayes.model import POF_VARS
    from flutterrisk.bayes.posterior_pof import posterior_pof

    summ = fp.fleet_summary("tested").to_dict()
    fixed = {} if learn else {"cov_x": case.cov_x, "y_mean": case.y_mean,
                              "y_std": case.y_std}
    for var, gum in zip(POF_VARS, (retr, ext)):
        rb = posterior_pof(fp.idata, data, 0, var, gum, case.margin, **fixed).to_dict()
        rb["sd"] = summ[var]["sd"]
        if not learn:  # the exact answer of the same model, and the distance in MCSE
            exact = g.pof[var.removeprefix("pof_")]["mean"]
            rb["exact_grid"] = exact
            rb["z_mcse"] = (rb["mean"] - exact) / rb["mcse"] if rb["mcse"] > 0 else None
        summ[var] = rb
    out: dict[str, Any] = {
        "prior_pof": prior_pof,
        "prior_pof_method": prior_method,
        "posterior": summ,
        "hyperparameters": fp.hyperparameters(),
        "learn_hyperparameters": learn,
        "diagnostics": {k: v for k, v in fp.diagnostics.to_dict().items()
                        if k != "var_names"},
        "sampler": fp.sampler,
        "sampling_seconds": fp.seconds,
    }
    if not learn and data.records:
        out["note"] = "fleet_records do not inform the tested fleet without learned hyperparameters"
    if not learn:
        out["grid_check"] = {"y_mean": g.mean, "y_sd": g.sd,
                             "pof_flaps_retracted_mean": g.pof["flaps_retracted"]["mean"]}
    path = netcdf or b.netcdf
    if path:
        out["netcdf"] = str(fp.to_netcdf(path))
    return out


def format_result(result: FleetCaseResult) -> str:
    """Human-readable summary of :func:`run_fleet_case`'s result.

    Parameters
    ----------
    result : FleetCaseResult
        What :func:`run_fleet_case` returned.

    Returns
    -------
    str
        Lines for the terminal (``flutterrisk fleet``).
    """
    res = result.to_dict()
    c = res["case"]
    lines = [
        f"fleet case {res['name']!r} ({c['description']}), method {res['method']}, "
        f"seed {res['seed']}",
        f"  prior Y ~ N({c['y_mean']:.4g}, {c['y_std']:.4g}), COV_X {100 * c['cov_x']:.3g} %, "
        f"margin m = {c['margin']:.3g}",
    ]
    if res["method"] == "mc":
        p = res["population"]
        lines.append(f"  {p['fleets']} fleets x {p['aircraft']} aircraft; "
                     f"{res['tests_per_fleet']:.2f} tests per fleet, "
                     f"{100 * res['redesigned_fraction']:.1f} % of fleets redesigned")
        for part in ("analysis_only", "flight_tested"):
            v = res[part]
            res_ = v.get("resolution", {})

            def flag(k: str, res_: dict[str, Any] = res_) -> str:
                r = res_.get(k)
                if r is None:
                    return ""
                if r["resolved"]:
                    return ""
                k = "n/a" if r["pareto_k"] is None else f"{r['pareto_k']:.2f}"
                se = "n/a" if r["rel_mcse"] is None else f"{100 * r['rel_mcse']:.0f} %"
                return f" [NOT RESOLVED: k-hat {k}, MCSE {se}]"
            lines.append(f"  {part:14s} mean {v['mean']:.4f}  COV {100 * v['cov']:.2f} %  "
                         f"POF retracted {v['pof_flaps_retracted']:.3e}"
                         f"{flag('pof_flaps_retracted')}  "
                         f"extended {v['pof_flaps_extended']:.3e}{flag('pof_flaps_extended')}")
    else:
        post = res["posterior"]
        lines.append(f"  {len(res['tests'])} flight test(s) on the tested fleet")
        y = post["y"]
        lines.append(f"  posterior Y: mean {y['mean']:.4f} sd {y['sd']:.4f} "
                     f"(90 % interval {y['ci_low']:.4f} .. {y['ci_high']:.4f})")
        if res.get("certified_design_factor", 1.0) != 1.0:
            lines.append(f"  certified design: flutter speeds x "
                         f"{res['certified_design_factor']:.4f} of the original design")
        for k in ("flaps_retracted", "flaps_extended"):
            p = post[f"pof_{k}"]
            if p.get("mcse") == 0.0 and p.get("pareto_k") is None:
                se = " (exact)"
            else:
                k_ = "n/a" if p.get("pareto_k") is None else f"{p['pareto_k']:.2f}"
                se = f", MCSE {p['mcse']:.1e}, k-hat {k_}"
            bad = "" if p.get("reliable", True) else " [NOT RELIABLE]"
            lines.append(f"  POF {k:15s} prior {res['prior_pof'][k]:.3e} -> posterior mean "
                         f"{p['mean']:.3e}{se}{bad}, median {p['median']:.2e} (90 % "
                         f"{p['ci_low']:.2e} .. {p['ci_high']:.2e})")
            if "exact_grid" in p:
                z = "" if p["z_mcse"] is None else f", {p['z_mcse']:+.1f} MCSE"
                dr = p["draws"]
                dk = "n/a" if dr["pareto_k"] is None else f"{dr['pareto_k']:.2f}"
                lines.append(f"      exact (grid) {p['exact_grid']:.3e}{z}; plain mean of the "
                             f"draws {dr['mean']:.2e} (k-hat {dk}"
                             f"{'' if dr['reliable'] else ', not reliable'})")
        if "diagnostics" in res:
            d = res["diagnostics"]
            lines.append(f"  {res['sampler']}: r_hat max {d['max_rhat']:.4f}, ESS bulk min "
                         f"{d['min_ess_bulk']:.0f}, tail min {d['min_ess_tail']:.0f}, "
                         f"divergences {d['divergences']} -> "
                         f"{'OK' if d['passed'] else 'NOT CONVERGED'}")
    if "note" in res:
        lines.append(f"  note: {res['note']}")
    return "\n".join(lines)


__all__ = ["BAYES_KEYS", "METHODS", "BayesSettings", "FleetCase", "FleetCaseResult",
           "flight_tests_from_config", "format_result", "read_fleet_case", "run_fleet_case"]
