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

``run_fleet_case`` returns a JSON-friendly dict; see its docstring.
"""

from __future__ import annotations

import json
import tomllib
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
_BAYES_KEYS = {"learn_hyperparameters", "draws", "tune", "chains", "cores", "target_accept",
               "netcdf", "mu_sd", "log_sd", "sampler"}
_TEST_KEYS = {"aircraft", "measured", "no_flutter_up_to", "design", "extrapolated"}
METHODS = ("mc", "bayes", "grid")


def read_fleet_case(path: str | Path) -> dict[str, Any]:
    """Read a fleet case file (``.toml``, ``.yaml``/``.yml`` or ``.json``).

    (``load_case`` until issue 26, the name of :func:`flutterrisk.cases.load_case`,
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


def _case_from_config(cfg: dict[str, Any]) -> DesignCase:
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


def _tests(cfg: dict[str, Any]) -> list[FlightTest]:
    out = []
    for i, t in enumerate(cfg.get("tests", [])):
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
    return out


def _redesigns(cfg: dict[str, Any]) -> list[Redesign]:
    out = []
    for i, r in enumerate(cfg.get("redesigns", [])):
        if not isinstance(r, dict) or set(r) - {"design", "factor"} or "factor" not in r:
            raise InputError(f"redesigns[{i}] must be a table with factor (and design)")
        d = r.get("design", i + 1)
        if isinstance(d, bool) or not isinstance(d, int):
            raise InputError(f"redesigns[{i}].design must be an integer >= 1, got {d!r}")
        out.append(Redesign(0, d, finite_scalar(f"redesigns[{i}].factor", r["factor"])))
    return out


def run_fleet_case(
    config_or_path: dict[str, Any] | str | Path,
    method: str | None = None,
    seed: int | None = None,
    json_out: str | Path | None = None,
    netcdf: str | Path | None = None,
    x_population: Any = None,
    keep_grid: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Run a fleet case and return (and optionally write) the result.

    Parameters
    ----------
    config_or_path : dict or path
        The case (see the module docstring) or a TOML/YAML/JSON file.
    method : {"mc", "bayes", "grid"}, optional
        Overrides the file's ``method`` (default ``"mc"``).
    seed : int, optional
        Overrides the file's ``seed`` (default 0).
    json_out : path, optional
        Write the result as JSON.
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
    dict
        Always: ``name``, ``method``, ``seed``, ``case`` (prior, COV, margin),
        ``airspeed``. ``mc``: ``population``, ``analysis_only``, ``flight_tested``
        (mean, cov, pof_flaps_retracted, pof_flaps_extended), ``tests_per_fleet``,
        ``redesigned_fraction``. ``grid``/``bayes``: ``tests``, ``prior_pof``,
        ``posterior`` (Y and POF of the tested fleet: mean, median, 90 % interval);
        ``bayes`` adds ``hyperparameters``, ``diagnostics``, ``sampler``, ``netcdf``.
    """
    cfg = read_fleet_case(config_or_path) if isinstance(config_or_path, str | Path) else dict(
        config_or_path)
    unknown = set(cfg) - _TOP_KEYS
    if unknown:
        raise InputError(f"case: unknown keys {sorted(unknown)}; allowed {sorted(_TOP_KEYS)}")
    method = method or cfg.get("method", "mc")
    if method not in METHODS:
        raise InputError(f"method must be one of {METHODS}, got {method!r}")
    seed = int(cfg.get("seed", 0) if seed is None else seed)
    case = _case_from_config(cfg)
    air = dict(cfg.get("airspeed", {}))
    bad = set(air) - {"flaps_retracted", "flaps_extended"}
    if bad:
        raise InputError(f"airspeed: unknown keys {sorted(bad)}")
    retr: Gumbel = gumbel_from_config(air.get("flaps_retracted", "flaps_retracted"),
                                      "airspeed.flaps_retracted")
    ext: Gumbel = gumbel_from_config(air.get("flaps_extended", "flaps_extended"),
                                     "airspeed.flaps_extended")
    e = finite_scalar("measurement_error", cfg.get("measurement_error", 0.01))
    result: dict[str, Any] = {
        "name": case.name,
        "method": method,
        "seed": seed,
        "case": {"y_mean": case.y_mean, "y_std": case.y_std, "cov_x": case.cov_x,
                 "margin": case.margin, "description": case.description},
        "airspeed": {"flaps_retracted": {"mu": retr.mu, "beta": retr.beta},
                     "flaps_extended": {"mu": ext.mu, "beta": ext.beta}},
        "measurement_error": e,
    }
    tests = _tests(cfg)
    if method == "mc":
        pop_cfg = dict(cfg.get("population", {}))
        bad = set(pop_cfg) - {"fleets", "aircraft"}
        if bad:
            raise InputError(f"population: unknown keys {sorted(bad)}")
        n = pop_cfg.get("fleets", 100)
        m = pop_cfg.get("aircraft", 100)
        pop = simulate_flight_tests(case, n, m, rng=seed, measurement_error=e)
        pop.airspeed = {"flaps_retracted": retr, "flaps_extended": ext}
        result.update(pop.summary())
        result["population"] = {"fleets": int(n), "aircraft": int(m)}
        result["tests_per_fleet"] = float(pop.n_tests.mean())
        result["redesigned_fraction"] = float((pop.n_redesigns > 0).mean())
        if tests:
            result["note"] = ("the redesign Monte Carlo simulates its own flight tests; the "
                              "case's observed tests are used by method bayes/grid only")
    else:
        data = _case_data(cfg, case, tests, e)
        result["tests"] = [{"aircraft": t.aircraft, "value": t.value, "censored": t.censored,
                            "design": t.design, "extrapolated": t.extrapolated}
                           for t in tests]
        result["certified_design_factor"] = data.design_factor(0)
        if x_population is not None and method != "grid":
            raise InputError("x_population is a setting of method grid (the PyMC model's X "
                             "is METHOD.md's Normal)")
        result.update(_run_posterior(method, cfg, case, data, retr, ext, seed, netcdf,
                                     x_population, keep_grid))
    if json_out is not None:
        from flutterrisk.jsonio import write_json

        write_json(json_out, result)
    return result


def _case_data(cfg: dict[str, Any], case: DesignCase, tests: list[FlightTest], e: float
               ) -> FleetData:
    """The case's observations as :class:`FleetData` (fleet 0 the tested one)."""
    rng_range = cfg.get("test_speed_range", (0.5, 1.6))
    if not isinstance(rng_range, list | tuple) or len(rng_range) != 2:
        raise InputError(f"test_speed_range must be [low, high], got {rng_range!r}")
    recs_cfg = cfg.get("fleet_records", [])
    n_air = max([t.aircraft for t in tests], default=0) + 1
    records = []
    for i, r in enumerate(recs_cfg):
        if not isinstance(r, dict) or set(r) - {"value", "sd", "name"}:
            raise InputError(f"fleet_records[{i}] must have value, sd (and optional name)")
        records.append(FleetRecord(i + 1, finite_scalar(f"fleet_records[{i}].value",
                                                        r.get("value")),
                                   finite_scalar(f"fleet_records[{i}].sd", r.get("sd"))))
    names = ["tested"] + [str(r.get("name", f"record_{i + 1}"))
                          for i, r in enumerate(recs_cfg)]
    env = finite_scalar("envelope", cfg.get("envelope", 1.0))
    if env <= 0:
        raise InputError(f"envelope must be > 0 (units of V_D), got {env}")
    return FleetData(1 + len(records), n_air, tests, records, names,
                     measurement_error=e, test_speed_range=tuple(rng_range),
                     redesigns=_redesigns(cfg), envelope=env / case.margin)


def _run_posterior(
    method: str, cfg: dict[str, Any], case: DesignCase, data: FleetData, retr: Gumbel,
    ext: Gumbel, seed: int, netcdf: str | Path | None, x_population: Any = None,
    keep_grid: dict[str, Any] | None = None,
) -> dict[str, Any]:
    from flutterrisk.bayes.grid import grid_posterior

    g = grid_posterior(data, 0, case.y_mean, case.y_std, case.cov_x, case.margin, retr, ext,
                       x_population=x_population)
    if keep_grid is not None:
        keep_grid["grid"] = g
    prior_pof = {k: v["prior_mean"] for k, v in g.pof.items()}
    xname = g.pof["flaps_retracted"]["x_population"]
    prior_method = (f"quadrature: prior N({case.y_mean:.4g}, {case.y_std:.4g}) of Y x {xname} "
                    "X population")
    if method == "grid":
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

    b = dict(cfg.get("bayes", {}))
    bad = set(b) - _BAYES_KEYS
    if bad:
        raise InputError(f"bayes: unknown keys {sorted(bad)}; allowed {sorted(_BAYES_KEYS)}")
    learn = bool(b.get("learn_hyperparameters", bool(data.records)))
    pri = HierarchicalPriors(case.y_mean, case.y_std, case.cov_x, learn,
                             b.get("mu_sd", 0.03), b.get("log_sd", 0.3))
    model = build_fleet_model(data, pri, case.margin, retr, ext)
    fp = sample_fleet_model(model, draws=b.get("draws", 1000), tune=b.get("tune", 1000),
                            chains=b.get("chains", 2), cores=b.get("cores", 1), seed=seed,
                            target_accept=b.get("target_accept", 0.9),
                            sampler=b.get("sampler", "pymc"))
    from flutterrisk.bayes.model import POF_VARS
    from flutterrisk.bayes.posterior_pof import posterior_pof

    summ = fp.fleet_summary("tested")
    fixed = {} if learn else {"cov_x": case.cov_x, "y_mean": case.y_mean,
                              "y_std": case.y_std}
    for var, gum in zip(POF_VARS, (retr, ext)):
        rb = posterior_pof(fp.idata, data, 0, var, gum, case.margin, **fixed)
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
        "diagnostics": {k: v for k, v in fp.diagnostics.items() if k != "var_names"},
        "sampler": fp.sampler,
        "sampling_seconds": fp.seconds,
    }
    if not learn and data.records:
        out["note"] = "fleet_records do not inform the tested fleet without learned hyperparameters"
    if not learn:
        out["grid_check"] = {"y_mean": g.mean, "y_sd": g.sd,
                             "pof_flaps_retracted_mean": g.pof["flaps_retracted"]["mean"]}
    path = netcdf or b.get("netcdf")
    if path:
        out["netcdf"] = str(fp.to_netcdf(path))
    return out


def format_result(res: dict[str, Any]) -> str:
    """Human-readable summary of :func:`run_fleet_case`'s result.

    Parameters
    ----------
    res : dict
        What :func:`run_fleet_case` returned.

    Returns
    -------
    str
        Lines for the terminal (``flutterrisk fleet``).
    """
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


__all__ = ["METHODS", "format_result", "read_fleet_case", "run_fleet_case"]
