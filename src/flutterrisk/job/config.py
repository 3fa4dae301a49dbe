"""The configuration of the main job (``flutterrisk run CONFIG.toml``): schema and checks.

A job config is a TOML file of tables; every key is optional (defaults below) except
``model.deck``. Relative paths are relative to the config file's folder. Unknown
tables or keys are refused, and a bad value is named with its key, e.g.
``job config: fleet.y_std must be a number >= 0, got -1``.

The schema (:data:`SCHEMA`, also printed by ``flutterrisk run --schema``):

``[job]``
    ``name`` (str), ``seed`` (int >= 0: root seed of every random stage; each stage
    derives its own child seed, see :func:`flutterrisk.job.run.stage_seed`).
``[model]``
    ``deck`` (path, required: a NASTRAN SOL 145 deck; the virtual tests also need its
    panel side file), ``panels`` (path of that side file; default ``<stem>_panels.json``
    next to the deck; ``flutterrisk init`` drafts one and points this key at it),
    ``subcase`` (int, default: every flutter
    subcase), ``v_dive`` (number in the deck's velocity unit; default the side file's
    ``v_dive``), ``design_margin`` (nominal ``V_f / V_D``; default the design point's: the nominal
    design's matched-point flutter over ``V_D`` for a matched-point PKNL deck such as
    ``tail2.bdf`` (:mod:`flutterrisk.virtual_tests.design_point`), else the deck's lowest
    flutter crossing over ``V_D``).
``[virtual_tests]``
    ``store`` (path of the run store the job reads), ``n_runs``, ``seed``, ``damage``,
    ``workers`` (used when the store is (re)generated: ``--regenerate`` or a missing
    store).
``[surrogate]``
    ``artifact`` (folder of a ``flutterrisk surrogate train`` artifact), ``model``
    (``min-of-experts``, ``mixture``, ``gp``), ``holdout``, ``seed`` (training, when
    regenerated), ``regenerate`` (bool, default true: ``--regenerate`` retrains the
    artifact on the job's store; false: a fixed artifact trained elsewhere, e.g. the
    shipped ``surrogates/tail2``, which the job only reads and never overwrites).
    (``n_population``, never read, is no longer a key: the surrogate population's size
    is ``fleet.population_size``.)
``[fleet]``
    ``y_mean``, ``y_std`` (prior of the systemic ratio ``Y`` of the analysis, METHOD.md
    sec. 4, before the design's extra margin), ``y_scaling`` (``"ratio"``: the design's
    margin factor scales the mean and the sd of ``Y``; ``"shift"``: the mean only; see
    docs/DESIGN.md "One definition of Y"), ``cov_x`` (number, or ``"virtual_tests"``:
    the run store's flutter-speed COV), ``certification_margin`` (``m`` of [E10], the
    flight test passes at ``m V_D``), ``measurement_error``, ``fleets``, ``aircraft``
    (Monte Carlo population), ``replicates`` (Monte Carlo replicates for the 5-95 %
    band), ``x_population`` (``auto``, ``surrogate``, ``runs_kde``, ``normal``: the
    individual aircraft's ``X = Y U`` of every stage; docs/DESIGN.md "The surrogate's
    population and Y in every stage"), ``population_size`` (structural variants of the
    surrogate population), ``tests`` (array of tables ``{aircraft, measured}`` or ``{aircraft,
    no_flutter_up_to}``, in units of ``m V_D`` as in ``flutterrisk fleet``).
``[fleet.bayes]``
    ``draws``, ``tune``, ``chains``, ``cores``, ``target_accept``.
``[[panels]]``, ``[[damage_zones]]``, ``[random_field]``
    Rules over the side file (:data:`RULE_TABLES`; ``flutterrisk init --panel`` and
    ``--damage-zone`` write them here, so the job file is the one place to edit).
    A ``[[panels]]`` or ``[[damage_zones]]`` table has ``name`` and one or more
    selectors, all of which must hold: ``pids`` and ``elements`` (``"1-40,45"`` or a
    list of IDs), ``set1`` (a SET1 card ID, its IDs read as element IDs), ``box``
    (``[x0, y0, z0, x1, y1, z1]``, element centroids, deck length unit); a panel rule
    may have ``cov`` (``{property = {panel_cov, element_cov, corr_radius}}``, its
    random-field inputs). ``[random_field.<kind>]`` has ``<property> = {panel_cov,
    element_cov, corr_radius, named_elements}``. The job wins over the side file
    (:func:`flutterrisk.virtual_tests.draft.apply_job_rules`): a panel rule takes its
    elements out of the side file's panels, the job's damage zones replace the side
    file's, ``random_field`` entries replace the side file's key by key. An element in
    two rules, a rule that selects nothing, a bad ID range: one-line errors naming the
    rule. ``flutterrisk run`` writes the side file it ran on into its output folder
    (``job_side_file.json``).
``[life]``
    ``lives`` (per point), ``life_hours``, ``instrumental_interval`` (flight hours; 0
    for visual inspections only), ``inspection_intervals`` (list, flight hours: the POF
    versus interval curve), ``rate_factor``, ``size_factor`` (importance sampling of
    damage arrivals and sizes), ``damage_model`` (``"auto"``: the damage surrogate
    trained on the deck's paired virtual tests, found next to ``surrogate.artifact`` or
    in the repository's ``surrogates/``, else the rule-of-mixtures model labelled an
    assumption; ``"rule_of_mixtures"``; or a damage surrogate folder), ``combine``
    (``loss_sum``, ``product``, ``min``: several damages in one interval),
    ``resolve_top`` (heaviest lives re-solved on the direct chain).
``[margins]``
    ``values`` (design margin factors ``V_f / V_D`` of the POF-versus-margin curve),
    ``lives`` (lives per damaged point), ``certification_margin`` and ``extra_margin``
    (the extra design margin at which the damaged life POF equals the undamaged one at
    the certification margin, by bisection). Resolved or marked (issue 25 sec. 4,
    :mod:`flutterrisk.bayes.margins`): a POF is covered when at most
    ``coverage_share`` (default 0.1) of it comes from ``U`` below the
    ``coverage_runs``-th (default 5) lowest validation run; ``active`` (default false)
    resolves an uncovered [E9] at ``Y = 1`` on the direct chain, by ``active_method``
    (``lines``, the default: design points and line sampling with the airspeed
    integrated along each line, :func:`~flutterrisk.surrogates.chain_e9.e9_line_sampling`;
    ``kriging``: active learning in the gradient subspace,
    :func:`~flutterrisk.surrogates.active_chain.e9_active_learning`), at most
    ``active_budget`` flutter solves over the stage (default 500, design points or
    gradient subspaces included), a margin started only with ``active_min_solves``
    left, to ``active_target_cov``; the rest is marked not resolved. ``target_pof`` (default
    1e-7; 0: off) and ``target_pof_of`` (``life_damaged``, ``life_undamaged``,
    ``fleet_prior`` or ``e9_y1``): the design margin factor at which that POF equals
    the target, with its interval.
``[tested_aircraft]``
    The tested fleet's aircraft through the surrogate inside the fleet model, with a
    ground-vibration test (GVT) made on the direct chain (issue 22 sec. 3):
    ``enabled`` (bool, default false: the stage needs a deck the virtual tests can
    solve), ``aircraft`` (the GVT aircraft's slot in the tested fleet), ``variant_seed``,
    ``variant_index`` (the known structural variant: run ``variant_index`` of a
    virtual-test experiment with ``variant_seed``; not a run of the job's store),
    ``modes`` (1-based natural modes measured, default the first three),
    ``gvt_error`` (relative measurement error, sd), ``noise_seed`` (its seed),
    ``frequency_holdout`` (held-out fraction of the store for the frequency GPs),
    ``n_population`` (prior feature draws of the model's population), ``draws``,
    ``tune``, ``chains``, ``cores``, ``target_accept`` (NUTS, for each of the two runs),
    ``nuts_without_gvt`` (bool, default true: also sample the flight-tests-only model, the
    cross-check of its quadrature; false halves the stage's time).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from flutterrisk.errors import InputError

__all__ = ["RULE_TABLES", "SCHEMA", "JobConfig", "load_config", "memory_needs",
           "schema_text", "validate_config"]

Check = Callable[[str, Any], Any]


def _fail(key: str, what: str, value: Any) -> InputError:
    return InputError(f"job config: {key} must be {what}, got {value!r}")


def _int(lo: int) -> Check:
    def check(key: str, v: Any) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise _fail(key, f"an integer >= {lo}", v)
        return int(v)
    check.__doc__ = f"integer >= {lo}"
    return check


def _num(lo: float | None = None, hi: float | None = None, strict: bool = False) -> Check:
    def check(key: str, v: Any) -> float:
        ok = (not isinstance(v, bool) and isinstance(v, int | float)
              and math.isfinite(float(v)))
        if ok and lo is not None:
            ok = float(v) > lo if strict else float(v) >= lo
        if ok and hi is not None:
            ok = float(v) < hi
        if not ok:
            rng = []
            if lo is not None:
                rng.append(f"{'>' if strict else '>='} {lo:g}")
            if hi is not None:
                rng.append(f"< {hi:g}")
            raise _fail(key, "a number" + (" " + " and ".join(rng) if rng else ""), v)
        return float(v)
    check.__doc__ = "number" + (f" >{'' if strict else '='} {lo:g}" if lo is not None else "") \
        + (f" < {hi:g}" if hi is not None else "")
    return check


def _str(choices: tuple[str, ...] | None = None) -> Check:
    def check(key: str, v: Any) -> str:
        if not isinstance(v, str) or (choices is not None and v not in choices):
            raise _fail(key, "a string" if choices is None else f"one of {list(choices)}", v)
        return v
    check.__doc__ = "string" if choices is None else " | ".join(choices)
    return check


def _bool(key: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise _fail(key, "true or false", v)
    return v


_bool.__doc__ = "true | false"


def _path(key: str, v: Any) -> str:
    if not isinstance(v, str) or not v.strip():
        raise _fail(key, "a path (string)", v)
    return v


_path.__doc__ = "path (relative to the config file)"


def _opt_path(key: str, v: Any) -> str | None:
    return None if v is None else _path(key, v)


_opt_path.__doc__ = "path (relative to the config file)"


def _opt_int(key: str, v: Any) -> int | None:
    return None if v is None else _int(1)(key, v)


def _opt_num(key: str, v: Any) -> float | None:
    return None if v is None else _num(0.0, strict=True)(key, v)


def _cov_x(key: str, v: Any) -> float | str:
    if v == "virtual_tests":
        return v
    return _num(0.0, 1.0)(key, v)


_cov_x.__doc__ = "number in [0, 1) or \"virtual_tests\""


def _num_list(lo: float) -> Check:
    def check(key: str, v: Any) -> list[float]:
        if not isinstance(v, list) or not v:
            raise _fail(key, f"a non-empty list of numbers > {lo:g}", v)
        out = [_num(lo, strict=True)(f"{key}[{i}]", x) for i, x in enumerate(v)]
        if sorted(out) != out or len(set(out)) != len(out):
            raise _fail(key, "increasing", v)
        return out
    check.__doc__ = f"increasing list of numbers > {lo:g}"
    return check


def _tests(key: str, v: Any) -> list[dict[str, Any]]:
    if not isinstance(v, list):
        raise _fail(key, "an array of tables {aircraft, measured | no_flutter_up_to}", v)
    out = []
    for i, t in enumerate(v):
        k = f"{key}[{i}]"
        if not isinstance(t, dict):
            raise _fail(k, "a table {aircraft, measured | no_flutter_up_to}", t)
        bad = sorted(set(t) - {"aircraft", "measured", "no_flutter_up_to", "extrapolated"})
        if bad:
            raise InputError(f"job config: {k}: unknown keys {bad}; allowed aircraft, measured,"
                             " no_flutter_up_to, extrapolated")
        if ("measured" in t) == ("no_flutter_up_to" in t):
            raise InputError(f"job config: {k} needs exactly one of measured / "
                             "no_flutter_up_to")
        row: dict[str, Any] = {"aircraft": _int(0)(f"{k}.aircraft", t.get("aircraft", i))}
        for name in ("measured", "no_flutter_up_to"):
            if name in t:
                row[name] = _num(0.0, strict=True)(f"{k}.{name}", t[name])
        if "extrapolated" in t:
            if not isinstance(t["extrapolated"], bool):
                raise _fail(f"{k}.extrapolated", "true or false", t["extrapolated"])
            row["extrapolated"] = t["extrapolated"]
        out.append(row)
    return out


_tests.__doc__ = "array of tables {aircraft, measured | no_flutter_up_to}"


def _modes(key: str, v: Any) -> list[int]:
    if (not isinstance(v, list) or not v
            or any(isinstance(m, bool) or not isinstance(m, int) or m < 1 for m in v)
            or len(set(v)) != len(v)):
        raise _fail(key, "a non-empty list of distinct integers >= 1 (1-based modes)", v)
    return sorted(int(m) for m in v)


_modes.__doc__ = "list of distinct integers >= 1"


def _damage(key: str, v: Any) -> str:
    if not isinstance(v, str):
        raise _fail(key, "a string (flutterrisk sample --damage)", v)
    from flutterrisk.uncertainty.damage import parse_damage_option

    parse_damage_option(v, option=f"job config: {key}")  # the deck's unit changes no check
    return v


_damage.__doc__ = ("none | random | size=150mm[,type=hole|delamination][,repair=F][,mass=KG]"
                   "[,zone=F]")

#: table -> key -> (default, check, description). ``model.deck`` has no default.
SCHEMA: dict[str, dict[str, tuple[Any, Check, str]]] = {
    "job": {
        "name": ("flutterrisk job", _str(), "title of the report"),
        "seed": (0, _int(0), "root seed of the random stages"),
    },
    "model": {
        "deck": (None, _path, "NASTRAN SOL 145 deck (required)"),
        "panels": (None, _opt_path, "panel side file (default: <stem>_panels.json next to "
                                    "the deck; drafted by flutterrisk init)"),
        "subcase": (None, _opt_int, "flutter subcase of the nominal analysis (default all)"),
        "v_dive": (None, _opt_num, "design dive speed V_D, deck velocity unit (default: "
                                   "the side file's v_dive)"),
        "design_margin": (None, _opt_num, "nominal V_f / V_D (default: the design point, "
                                          "the nominal design's matched-point flutter over V_D "
                                          "for a matched-point deck, else the deck's lowest "
                                          "flutter crossing over V_D)"),
    },
    "virtual_tests": {
        "store": ("runs.nc", _path, "run store read by the job"),
        "n_runs": (240, _int(10), "runs when the store is (re)generated"),
        "seed": (0, _int(0), "sampler seed when (re)generated"),
        "damage": ("none", _damage, "sampler damage option (flutterrisk sample --damage)"),
        "workers": (2, _int(1), "worker processes when (re)generated"),
    },
    "surrogate": {
        "artifact": ("surrogate", _path, "surrogate artifact folder"),
        "model": ("min-of-experts", _str(("min-of-experts", "mixture", "gp")),
                  "estimator when (re)trained"),
        "holdout": (0.25, _num(0.0, 1.0, strict=True), "held-out fraction when (re)trained"),
        "seed": (0, _int(0), "training seed when (re)trained"),
        "regenerate": (True, _bool, "retrain the artifact on --regenerate (false: a fixed "
                                    "artifact trained elsewhere, read only; it must exist)"),
    },
    "fleet": {
        "y_mean": (0.9, _num(0.0, strict=True), "prior mean of Y before the design's extra "
                                                 "margin (METHOD.md sec. 4)"),
        "y_std": (0.09, _num(0.0), "prior sd of Y"),
        "y_scaling": ("ratio", _str(("ratio", "shift")),
                      "how the design's extra margin scales Y: ratio (mean and sd, COV "
                      "kept) or shift (mean only; docs/DESIGN.md)"),
        "cov_x": ("virtual_tests", _cov_x, "aircraft-to-aircraft COV of X"),
        "certification_margin": (1.15, _num(1.0), "m of [E10]: tests pass at m V_D"),
        "measurement_error": (0.01, _num(0.0), "relative flight-test error (sd)"),
        "fleets": (100, _int(1), "Monte Carlo fleets N"),
        "aircraft": (100, _int(1), "Monte Carlo aircraft per fleet M"),
        "replicates": (100, _int(2), "Monte Carlo replicates of the N x M population"),
        "x_population": ("auto", _str(("auto", "surrogate", "runs_kde", "normal")),
                         "X | Y of the fleet, life and margins stages: the surrogate's "
                         "predictive population over the random structure, the runs' "
                         "Gaussian KDE, or METHOD.md's Normal with cov_x (auto: surrogate "
                         "when surrogate.artifact exists, else normal)"),
        "population_size": (2000, _int(100), "structural variants of the surrogate "
                                             "population"),
        "tests": ([{"aircraft": 0, "measured": 1.12}], _tests,
                  "flight tests of the fleet, units of certification_margin x V_D"),
    },
    "fleet.bayes": {
        "draws": (500, _int(50), "NUTS draws per chain"),
        "tune": (500, _int(50), "NUTS tuning steps"),
        "chains": (2, _int(2), "chains (>= 2 for r_hat)"),
        "cores": (1, _int(1), "processes for the chains"),
        "target_accept": (0.9, _num(0.5, 1.0), "NUTS target acceptance"),
    },
    "life": {
        "lives": (40_000, _int(100), "simulated lives per point"),
        "life_hours": (60_000.0, _num(0.0, strict=True), "service life, flight hours"),
        "instrumental_interval": (12_000.0, _num(0.0), "instrumental inspection interval, "
                                                       "FH (0: visual only)"),
        "inspection_intervals": ([3000.0, 6000.0, 12000.0, 24000.0], _num_list(0.0),
                                 "intervals of the POF-vs-interval curve, FH"),
        "rate_factor": (2.0, _num(1.0), "importance sampling factor on damage rates"),
        "size_factor": (3.0, _num(1.0), "importance sampling factor on the size scale"),
        "damage_model": ("auto", _str(), "auto (the deck's damage surrogate from the "
                         "virtual tests, else the assumed rule of mixtures), "
                         "rule_of_mixtures (an assumption), or a damage surrogate folder"),
        "combine": ("loss_sum", _str(("loss_sum", "product", "min")),
                    "several damages in one interval: combination of single ratios"),
        "resolve_top": (20, _int(0), "heaviest lives re-solved on the direct chain (0: none)"),
    },
    "margins": {
        "values": ([1.15, 1.2, 1.25, 1.3, 1.4, 1.5, 1.6], _num_list(1.0),
                   "design margin factors V_f/V_D"),
        "lives": (20_000, _int(100), "simulated lives per damaged point"),
        "certification_margin": (1.15, _num(0.0, strict=True),
                                 "margin of the undamaged life POF the extra margin for "
                                 "damage keeps"),
        "extra_margin": (True, _bool, "compute the extra design margin for damage"),
        "coverage_runs": (5, _int(1), "validation runs needed at or below a covered U "
                          "(resolved or marked, issue 25)"),
        "coverage_share": (0.1, _num(0.0, 1.0, strict=True),
                           "largest share of a POF from U below the coverage_runs-th "
                           "lowest validation run that still counts as covered"),
        "active": (False, _bool, "resolve [E9] at Y = 1 on the direct chain where the "
                                 "validation does not cover it"),
        "active_method": ("lines", _str(("lines", "kriging")),
                          "how: design points and line sampling (lines) or active "
                          "learning in the gradient subspace (kriging)"),
        "active_budget": (500, _int(2), "flutter solves of the stage's active learning, "
                                        "over all margins (gradient subspaces included)"),
        "active_min_solves": (50, _int(2), "solves left needed to start active learning "
                                           "at a margin"),
        "active_target_cov": (0.1, _num(0.0, 1.0, strict=True),
                              "target c.o.v. of the active-learning estimates"),
        "target_pof": (1e-7, _num(0.0, 1.0), "target POF of the design margin for a "
                                             "target POF (0: not computed)"),
        "target_pof_of": ("life_damaged", _str(("life_damaged", "life_undamaged",
                                                 "fleet_prior", "e9_y1")),
                          "which POF the target is of"),
    },
    "tested_aircraft": {
        "enabled": (False, _bool, "run the tested-aircraft stage (surrogate fleet model "
                                  "without and with the GVT)"),
        "aircraft": (0, _int(0), "the GVT aircraft's slot in the tested fleet"),
        "variant_seed": (2026, _int(0), "experiment seed of the GVT aircraft's variant"),
        "variant_index": (0, _int(0), "run index of that variant"),
        "modes": ([1, 2, 3], _modes, "natural modes the GVT measures (1-based)"),
        "gvt_error": (0.01, _num(0.0, 1.0, strict=True),
                      "relative GVT measurement error (sd)"),
        "noise_seed": (0, _int(0), "seed of the GVT measurement errors"),
        "frequency_holdout": (0.25, _num(0.0, 1.0, strict=True),
                              "held-out fraction of the store for the frequency GPs"),
        "n_population": (500, _int(10), "prior feature draws of the model's population"),
        "draws": (300, _int(50), "NUTS draws per chain (each run)"),
        "tune": (300, _int(50), "NUTS tuning steps (each run)"),
        "chains": (2, _int(2), "chains (>= 2 for r_hat)"),
        "cores": (1, _int(1), "processes for the chains"),
        "target_accept": (0.9, _num(0.5, 1.0), "NUTS target acceptance"),
        "nuts_without_gvt": (True, _bool, "also sample the flight-tests-only model (false: "
                                          "its quadrature alone; halves the stage's time)"),
    },
}


#: rule tables of the job config over the side file (module docstring)
RULE_TABLES = ("panels", "damage_zones", "random_field")


@dataclass(frozen=True)
class JobConfig:
    """A validated job config: ``values[table][key]``, absolute paths, its source.

    ``values["panels"]`` and ``values["damage_zones"]`` are lists of rule tables
    (:func:`flutterrisk.virtual_tests.zones.rule_from_table`), ``values["random_field"]``
    a table. ``side_file`` is the side file the job runs on once its rules are applied
    (set by :func:`flutterrisk.job.run.run_job`; None: ``model.panels`` as it is).

    Parameters
    ----------
    values : dict
        ``{table: {key: value}}``, every key of :data:`SCHEMA` (defaults filled, paths
        absolute).
    source : Path or None
        The file it was read from.
    side_file : Path or None
        The side file the job runs on once its rules are applied (None: ``model.panels``).
    """

    values: dict[str, Any]
    source: Path | None
    side_file: Path | None = None

    def __getitem__(self, table: str) -> dict[str, Any]:
        return self.values[table]

    def path(self, table: str, key: str) -> Path:
        """The absolute path of a path key."""
        return Path(self.values[table][key])

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready copy (the report's provenance)."""
        return {t: (dict(v) if isinstance(v, dict) else [
            {k: x for k, x in r.items() if k not in ("pids", "elements")} for r in v])
            for t, v in self.values.items()}


_PATH_KEYS = (("model", "deck"), ("model", "panels"), ("virtual_tests", "store"),
              ("surrogate", "artifact"))


def validate_config(raw: dict[str, Any], base: str | Path | None = None,
                    source: Path | None = None) -> JobConfig:
    """Check a config mapping against :data:`SCHEMA`, fill defaults, resolve paths.

    Parameters
    ----------
    raw : dict
        The parsed TOML (``fleet.bayes`` as a nested table ``fleet = {bayes = {...}}``).
    base : path, optional
        Folder relative paths are resolved against (default: the current folder).
    source : Path, optional
        The file ``raw`` was read from (kept as :attr:`JobConfig.source`).

    Returns
    -------
    JobConfig
        Every key of the schema, defaults filled, paths absolute.

    Raises
    ------
    InputError
        Unknown table or key, missing ``model.deck``, a value of the wrong type or range
        (the message names the key and the value), a tested aircraft outside
        ``fleet.aircraft``, sizes needing more memory than the machine has.
    """
    if not isinstance(raw, dict):
        raise InputError("job config must be a table of tables")
    raw = dict(raw)
    rules = {k: raw.pop(k) for k in RULE_TABLES if k in raw}
    tables: dict[str, dict[str, Any]] = {}
    for name, val in raw.items():
        if name not in SCHEMA or "." in name:
            raise InputError(f"job config: unknown table [{name}]; allowed "
                             f"{[t for t in SCHEMA if '.' not in t] + list(RULE_TABLES)}")
        if not isinstance(val, dict):
            raise InputError(f"job config: [{name}] must be a table, got {val!r}")
        val = dict(val)
        for sub in [t.split(".", 1)[1] for t in SCHEMA if t.startswith(name + ".")]:
            if sub in val:
                inner = val.pop(sub)
                if not isinstance(inner, dict):
                    raise InputError(f"job config: [{name}.{sub}] must be a table, got "
                                     f"{inner!r}")
                tables[f"{name}.{sub}"] = dict(inner)
        tables[name] = val
    out: dict[str, dict[str, Any]] = {}
    for tname, spec in SCHEMA.items():
        given = tables.get(tname, {})
        unknown = sorted(set(given) - set(spec))
        if unknown:
            raise InputError(f"job config: [{tname}]: unknown keys {unknown}; allowed "
                             f"{sorted(spec)}")
        vals: dict[str, Any] = {}
        for key, (default, check, _) in spec.items():
            full = f"{tname}.{key}"
            if key in given:
                vals[key] = check(full, given[key])
            elif default is None and (tname, key) == ("model", "deck"):
                raise InputError("job config: model.deck is required (the NASTRAN deck)")
            else:
                vals[key] = default
        out[tname] = vals
    _check_across(out)
    out.update(_rule_tables(rules))
    root = Path(base) if base is not None else Path.cwd()
    for t, k in _PATH_KEYS:
        if out[t][k] is None:  # optional path keys left to their default
            continue
        p = Path(out[t][k]).expanduser()
        out[t][k] = str(p if p.is_absolute() else (root / p).resolve())
    return JobConfig(out, source)


def _rule_tables(raw: dict[str, Any]) -> dict[str, Any]:
    """``[[panels]]``, ``[[damage_zones]]`` (lists of rule tables) and ``[random_field]``
    checked without the deck (names, selectors, ID ranges, boxes, table shapes); what
    needs the deck (a rule matching nothing, two rules on one element, a property of
    the panel's kind) is checked when the job applies them."""
    from flutterrisk.virtual_tests.zones import rule_from_table

    out: dict[str, Any] = {"panels": [], "damage_zones": [], "random_field": {}}
    for key, extra in (("panels", ("cov",)), ("damage_zones", ())):
        val = raw.get(key, [])
        if not isinstance(val, list):
            raise InputError(f"job config: {key} must be an array of tables ([[{key}]]), got "
                             f"{val!r}")
        for i, t in enumerate(val):
            r = rule_from_table(f"job config: {key}[{i}]", t, extra)
            if "cov" in r:
                cov = r["cov"]
                if not isinstance(cov, dict) or not all(isinstance(d, dict)
                                                        for d in cov.values()):
                    raise InputError(f"job config: {key}[{i}] {r['name']!r}: cov must be a "
                                     "table of property = {panel_cov, element_cov, "
                                     f"corr_radius}}, got {cov!r}")
            out[key].append(r)
        names = [r["name"] for r in out[key]]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"job config: {key}: name {dup[0]!r} given twice")
    rf = raw.get("random_field", {})
    if not isinstance(rf, dict) or not all(
            isinstance(p, dict) and all(isinstance(d, dict) for d in p.values())
            for p in rf.values()):
        raise InputError("job config: random_field must be tables [random_field.<kind>] of "
                         f"<property> = {{panel_cov, element_cov, corr_radius}}, got {rf!r}")
    out["random_field"] = {k: {p: dict(d) for p, d in v.items()} for k, v in rf.items()}
    return out


def _check_across(cfg: dict[str, dict[str, Any]]) -> None:
    """Checks between keys: the tested aircraft lie in the fleet, and no stage's sizes
    need more memory than the machine has (estimated, see :func:`memory_needs`)."""
    from flutterrisk.checks import check_memory

    n_air = cfg["fleet"]["aircraft"]
    for i, t in enumerate(cfg["fleet"]["tests"]):
        if t["aircraft"] >= n_air:
            raise InputError(f"job config: fleet.tests[{i}].aircraft = {t['aircraft']} is not "
                             f"an aircraft of the fleet: fleet.aircraft = {n_air} gives "
                             f"indices 0..{n_air - 1}")
    ta = cfg["tested_aircraft"]
    if ta["enabled"]:
        if ta["aircraft"] >= n_air:
            raise InputError(f"job config: tested_aircraft.aircraft = {ta['aircraft']} is "
                             f"not an aircraft of the fleet: fleet.aircraft = {n_air} gives "
                             f"indices 0..{n_air - 1}")
        flown = sorted({t["aircraft"] for t in cfg["fleet"]["tests"]})
        if ta["aircraft"] not in flown:
            raise InputError(f"job config: tested_aircraft.aircraft = {ta['aircraft']} has "
                             f"no flight test in fleet.tests (flight-tested aircraft: "
                             f"{flown})")
        vt = cfg["virtual_tests"]
        if ta["variant_seed"] == vt["seed"] and ta["variant_index"] < vt["n_runs"]:
            raise InputError(f"job config: tested_aircraft.variant_seed = {ta['variant_seed']}"
                             f" and variant_index = {ta['variant_index']} is run "
                             f"{ta['variant_index']} of the store (virtual_tests.seed = "
                             f"{vt['seed']}), which the frequency GPs are trained on: "
                             "choose another seed or an index >= virtual_tests.n_runs")
    mg = cfg["margins"]
    if mg["active"] and mg["active_min_solves"] > mg["active_budget"]:
        raise InputError(f"job config: margins.active_min_solves = {mg['active_min_solves']} "
                         f"is above margins.active_budget = {mg['active_budget']}: active "
                         "learning could never start")
    for what, (nbytes, how) in memory_needs(cfg).items():
        check_memory(f"job config: {what}", nbytes, how)


def memory_needs(cfg: dict[str, dict[str, Any]]) -> dict[str, tuple[float, str]]:
    """Estimated memory of the stages whose sizes the config sets [bytes], and how.

    The stages run one after the other, so each is checked on its own: the fleet Monte
    Carlo (``fleets`` x ``aircraft``, :func:`flutterrisk.reliability.flight_tests.
    memory_estimate`), the PyMC posterior (``chains`` x ``draws`` x the tested fleet's
    aircraft, ``x`` and ``x_raw``, in memory and read back), and the service lives of
    ``life`` and ``margins`` (:func:`flutterrisk.life.simulate.memory_estimate`).

    Parameters
    ----------
    cfg : dict
        The validated tables (``values`` of a :class:`JobConfig`).

    Returns
    -------
    dict
        ``"<table>.<key> = <value>"`` -> (bytes, how it is estimated).
    """
    from flutterrisk.life.simulate import memory_estimate as life_memory
    from flutterrisk.reliability.flight_tests import memory_estimate as fleet_memory

    f, b = cfg["fleet"], cfg["fleet.bayes"]
    n_air = max([t["aircraft"] for t in f["tests"]], default=0) + 1
    draws = b["chains"] * b["draws"]
    out = {f"fleet.fleets x fleet.aircraft = {f['fleets']} x {f['aircraft']}":
           fleet_memory(f["fleets"], f["aircraft"]),
           f"fleet.bayes.chains x draws = {b['chains']} x {b['draws']}":
           (2.0 * 8.0 * draws * (2 * n_air + 8),
            f"{draws:.3g} draws x ({n_air} aircraft x 2 + 8) variables x 8 B, twice")}
    for table in ("life", "margins"):
        n = cfg[table]["lives"]
        out[f"{table}.lives = {n}"] = life_memory(n)
    return out


def load_config(path: str | Path, overrides: Sequence[str] = ()) -> JobConfig:
    """Read and validate a TOML job config (relative paths: from its folder).

    Parameters
    ----------
    path : str or Path
        The TOML file.
    overrides : sequence of str
        ``TABLE.KEY=VALUE`` settings applied over the file before it is validated
        (``flutterrisk run --set``), ``VALUE`` a TOML value (``true``, ``600``,
        ``[1.1, 1.2]``, ``"lines"``; a bare word is taken as a string), e.g.
        ``margins.active=true`` or ``fleet.bayes.draws=2000``.

    Returns
    -------
    JobConfig
        As :func:`validate_config`.

    Raises
    ------
    InputError
        No such file, not valid TOML, an override not of the form ``TABLE.KEY=VALUE``,
        or a value the schema refuses (named by its key).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"job config {str(p)!r} not found")
    try:
        with p.open("rb") as fh:
            raw = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"job config {str(p)!r}: not valid TOML: {exc}") from None
    for o in overrides:
        _apply_override(raw, o)
    return validate_config(raw, p.resolve().parent, p.resolve())


def _apply_override(raw: dict[str, Any], text: str) -> None:
    """``TABLE.KEY=VALUE`` into ``raw`` (:func:`load_config`)."""
    dotted, eq, value = text.partition("=")
    parts = [x.strip() for x in dotted.split(".")]
    if not eq or len(parts) < 2 or not all(parts) or not value.strip():
        raise InputError(f"--set {text!r}: expected TABLE.KEY=VALUE, e.g. "
                         "margins.active=true")
    try:
        v = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        if not value.strip().replace("_", "").replace("-", "").isalnum():
            raise InputError(f"--set {text!r}: {value.strip()!r} is not a TOML value") \
                from None
        v = value.strip()
    node = raw
    for t in parts[:-1]:
        sub = node.setdefault(t, {})
        if not isinstance(sub, dict):
            raise InputError(f"--set {text!r}: {t!r} is a key, not a table")
        node = sub
    node[parts[-1]] = v


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)


def schema_text() -> str:
    """The schema as TOML-like text: every table, key, default, type and meaning.

    Returns
    -------
    str
        Valid TOML (``run --schema`` prints it; it validates as a config once
        ``model.deck`` is set).
    """
    lines = ["# flutterrisk run: job config schema (every key optional but model.deck)"]
    for tname, spec in SCHEMA.items():
        lines.append(f"\n[{tname}]")
        for key, (default, check, doc) in spec.items():
            lines.append(f"# {doc}; {check.__doc__ or ''}")
            if default is None:
                lines.append(f"# {key} = ...")
            else:
                lines.append(f"{key} = {_toml(default)}")
    lines += [
        "\n# Rules over the side file (the job wins; none by default). An array of tables",
        "# per panel / damage zone: name, and pids / elements (\"1-40,45\" or a list of IDs),",
        "# set1 (a SET1 card ID), box = [x0, y0, z0, x1, y1, z1] (centroids, deck length",
        "# unit), all of which must hold; a panel rule's cov is its random-field inputs.",
        "# [[panels]]",
        '# name = "spar"',
        '# pids = "201-205"',
        "# cov = {e = {panel_cov = 0.05}}",
        "# [[damage_zones]]",
        '# name = "le"',
        "# box = [-1.0, -1.0, -1.0, 0.34, 10.0, 1.0]",
        "# [random_field.<kind>]        (shell, shear, bar, rod, conm2, pbush, laminate)",
        "# <property> = {panel_cov = ..., element_cov = ..., corr_radius = ...}",
    ]
    return "\n".join(lines)
