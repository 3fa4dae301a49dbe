"""The main job: a deck in, the fleet's probability of flutter failure out.

:func:`run_job` runs the stages of METHOD.md end to end on one deck, each a call of the
library (nothing here computes physics or statistics of its own):

1. ``model``: the nominal deck's modes and flutter
   (:class:`~flutterrisk.problems.deck.DeckAnalysis`),
   V-g/V-f diagram (:func:`flutterrisk.flutter.plotting.plot_vg`), the design margin
   ``V_f / V_D``;
2. ``virtual_tests``: the run store (:func:`~flutterrisk.virtual_tests.store.load_store`;
   made by :func:`~flutterrisk.virtual_tests.sample.sample_virtual_tests` when missing
   or ``regenerate``), its summary by mechanism;
3. ``surrogate``: the trained artifact (:mod:`flutterrisk.surrogates.artifact`; trained
   by :func:`~flutterrisk.surrogates.artifact.train_surrogate` when missing or
   ``regenerate``), parity and CDF against the direct solves, POF by quadrature of its
   predictive population against the runs';
4. ``fleet``: the design case (prior of ``Y`` scaled by the design's extra margin over the
   certification margin, ``fleet.y_scaling``, ``COV_X`` of the virtual tests); the
   headline POFs by quadrature (prior) and from the Rao-Blackwellised posterior draws
   with the exact grid beside them (``fleet.headline``); flight-test Monte Carlo
   (:func:`~flutterrisk.reliability.flight_tests.simulate_flight_tests`, replicated for
   a 5-95 % band) and the Bayesian posterior of the tested fleet
   (:func:`~flutterrisk.bayes.fleet_case.run_fleet_case`, PyMC, with the exact grid
   posterior beside it), ArviZ diagnostics: :func:`~flutterrisk.bayes.fleet_pof.fleet_pof`
   over :func:`~flutterrisk.bayes.fleet_pof.x_population` (``U`` of ``X = Y U`` of every
   stage) and :func:`~flutterrisk.bayes.fleet_pof.fleet_grid`;
5. ``life``: service-life POF with damage, inspections and repair
   (:func:`~flutterrisk.life.simulate.simulate_lives`, the virtual tests' flutter-speed
   distribution), against the same lives without damage, and versus the instrumental
   inspection interval: :func:`~flutterrisk.life.service_life.service_life_pof`, its
   residual model :func:`~flutterrisk.life.service_life.life_damage_model`;
   ``tested_aircraft`` (``[tested_aircraft] enabled``): the tested fleet's aircraft
   through the surrogate inside the fleet model
   (:func:`~flutterrisk.bayes.tested_aircraft.tested_aircraft_posterior`), with its
   flight tests, then with a ground-vibration test of one aircraft made on the direct
   chain (:func:`~flutterrisk.virtual_tests.gvt.make_gvt`) and observed through GP
   surrogates of the store's natural frequencies
   (:func:`~flutterrisk.surrogates.frequency.frequency_surrogates_from_store`);
6. ``margins``: POF versus the design margin factor: [E9] quadrature, life with and
   without damage, fleet Monte Carlo before and after flight tests:
   :func:`~flutterrisk.bayes.margins.pof_versus_margin`.

Every stage writes its figures (PNG) into the output folder; the result
(:class:`JobResult`) holds the JSON summary (``summary.json``) and the figure list, from
which :func:`flutterrisk.report.write_report` renders the HTML report.

Seeds: stage ``s`` uses :func:`stage_seed` ``(job.seed, s)``, so a stage's numbers do not
change when another stage's settings do.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import platform
import sys
import time
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.job.config import JobConfig, load_config, validate_config
from flutterrisk.provenance import library_versions

if TYPE_CHECKING:
    from flutterrisk.virtual_tests.campaign import CampaignSummary
    from flutterrisk.virtual_tests.design_point import NominalDesign

__all__ = ["STAGES", "Figure", "JobResult", "headline", "run_job", "stage_seed"]

#: stage names, in order
STAGES = ("model", "virtual_tests", "surrogate", "fleet", "tested_aircraft", "life",
          "margins")

#: libraries whose versions go into the provenance
_VERSIONED = ("numpy", "scipy", "numba", "pymc", "arviz", "scikit-learn", "skops", "xarray",
              "matplotlib", "pyNastran", "jinja2")


@dataclass(frozen=True)
class Figure:
    """A figure of the job: PNG file (relative to the output folder), title, caption.

    Attributes
    ----------
    file : str
        PNG file name, relative to the job's output folder.
    title : str
        Title in the report.
    caption : str
        What the figure shows, in the report.
    section : str
        The report section (stage name) it belongs to.
    """

    file: str
    title: str
    caption: str
    section: str


@dataclass
class JobResult:
    """What :func:`run_job` produced.

    Attributes
    ----------
    summary : dict
        JSON-ready results of every stage (``summary.json``), with ``provenance``.
    figures : list of Figure
        The PNGs written, by section.
    out_dir : Path
        The output folder.
    """

    summary: dict[str, Any]
    figures: list[Figure] = field(default_factory=list)
    out_dir: Path = Path(".")

    def to_dict(self) -> dict[str, Any]:
        """The JSON summary (figures listed under ``figures``)."""
        return {**self.summary, "figures": [f.__dict__ for f in self.figures]}

    @classmethod
    def load(cls, out_dir: str | Path) -> JobResult:
        """A finished job read back from its folder's ``summary.json`` (e.g. to re-render
        the report)."""
        out = Path(out_dir)
        f = out / "summary.json"
        if not f.is_file():
            raise InputError(f"{str(f)!r} not found: not the output folder of a job")
        doc = json.loads(f.read_text(encoding="utf-8"))
        figs = [Figure(**x) for x in doc.pop("figures", [])]
        return cls(doc, figs, out)


def stage_seed(root: int, stage: str) -> int:
    """Seed of a stage: ``SeedSequence([root, crc32(stage)])``'s first 32-bit word.

    Parameters
    ----------
    root : int
        The job's seed (``seed`` of the config).
    stage : str
        Stage name (``"fleet"``, ``"life"``, ...).

    Returns
    -------
    int
        The stage's seed, in [0, 2**32).
    """
    ss = np.random.SeedSequence([int(root), zlib.crc32(stage.encode())])
    return int(ss.generate_state(1)[0])


# ----------------------------------------------------------------------------- progress
class _Progress:
    """One tqdm bar over the stages (stderr) and inner bars for the long loops."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled

    def bar(self, iterable: Any, desc: str, total: int | None = None) -> Iterator[Any]:
        from tqdm.auto import tqdm

        return iter(tqdm(iterable, desc=desc, total=total, disable=not self.enabled,
                         file=sys.stderr, leave=False, dynamic_ncols=True))

    def say(self, text: str) -> None:
        if self.enabled:
            print(text, file=sys.stderr, flush=True)


@contextmanager
def _timed(times: dict[str, float], name: str, prog: _Progress) -> Iterator[None]:
    t0 = time.perf_counter()
    prog.say(f"[{name}] ...")
    yield
    times[name] = time.perf_counter() - t0
    prog.say(f"[{name}] done in {times[name]:.1f} s")


def _save(fig: Any, out: Path, name: str) -> str:
    from flutterrisk.flutter.plotting import save_figure

    save_figure(fig, out / name)
    return name


# ----------------------------------------------------------------------------- stages
def _stage_model(cfg: JobConfig, out: Path, figs: list[Figure]) -> NominalDesign:
    from flutterrisk.flutter.plotting import plot_vg
    from flutterrisk.virtual_tests.design_point import nominal_design

    mc = cfg["model"]
    nom, sols = nominal_design(cfg.path("model", "deck"), _side_file(cfg),
                               subcase=mc["subcase"], v_dive=mc["v_dive"],
                               design_margin=mc["design_margin"])
    unit = str(nom.units.get("velocity", "deck units"))
    crit = nom.critical
    plot_vg(sols, out / "vg_vf.png", title=f"{Path(nom.deck).name}: nominal V-g / V-f",
            labels=[f"{s.method} M={s.mach:g}" for s in sols] if len(sols) > 1 else None,
            velocity_unit=unit)
    figs.append(Figure("vg_vf.png", "V-g / V-f of the nominal design",
                       f"Damping and frequency of every branch versus speed ({unit}) over the "
                       f"deck's own table, lowest crossing at {crit['velocity']:.4g} {unit}, "
                       f"{crit['frequency_hz']:.4g} Hz (mode {crit['mode']}, "
                       f"{crit['mechanism']}).", "model"))
    return nom


def _side_file(cfg: JobConfig) -> Path:
    """The panel side file the job runs on: with the job's rules applied
    (:func:`_apply_job_rules`), else config ``model.panels``, else ``<stem>_panels.json``."""
    from flutterrisk.virtual_tests.deck_evaluator import side_file_for

    if cfg.side_file is not None:
        return cfg.side_file
    given = cfg["model"].get("panels")
    return Path(given) if given else side_file_for(cfg.path("model", "deck"))


#: the side file a job with rules runs on, in its output folder
JOB_SIDE_FILE = "job_side_file.json"


def _apply_job_rules(cfg: JobConfig, out: Path) -> tuple[JobConfig, dict[str, Any] | None]:
    """The job config's ``[[panels]]``, ``[[damage_zones]]`` and ``[random_field]`` applied
    over the side file (:func:`flutterrisk.virtual_tests.draft.apply_job_rules`), written
    to ``out/job_side_file.json``, which every stage then reads; without rules the config
    is returned as it is."""
    import dataclasses

    if not (cfg["panels"] or cfg["damage_zones"] or cfg["random_field"]):
        return cfg, None
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.jsonio import write_json
    from flutterrisk.virtual_tests.draft import apply_job_rules

    src = _side_file(cfg)
    if not src.is_file():
        raise InputError(f"job config: model.panels {str(src)!r} not found: the job's "
                         "[[panels]] / [[damage_zones]] / [random_field] apply over a side "
                         "file (draft one with `flutterrisk init`)")
    try:
        side = json.loads(src.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"side file {str(src)!r} is not valid JSON: {exc}") from None
    side, lines = apply_job_rules(read_deck(cfg.path("model", "deck")), side,
                                  cfg.values["panels"], cfg.values["damage_zones"],
                                  cfg.values["random_field"])
    path = out / JOB_SIDE_FILE
    write_json(path, side, what="side file")
    return dataclasses.replace(cfg, side_file=path.resolve()), {
        "side_file": str(path), "over": str(src), "applied": lines}


def _stage_virtual_tests(cfg: JobConfig, model: NominalDesign, out: Path, figs: list[Figure],
                         regenerate: bool, prog: _Progress) -> tuple[CampaignSummary, Any]:
    from flutterrisk.virtual_tests.campaign import read_campaign, sample_store
    from flutterrisk.virtual_tests.figures import flutter_speed_by_mechanism

    vt = cfg["virtual_tests"]
    store = cfg.path("virtual_tests", "store")
    made = regenerate or not store.exists()
    if made:
        prog.say(f"  sampling {vt['n_runs']} virtual tests into {store}")
        sample_store(cfg.path("model", "deck"), store, n_runs=vt["n_runs"],
                     damage=vt["damage"], workers=vt["workers"], seed=vt["seed"],
                     side_file=_side_file(cfg), progress=prog.enabled)
    summ, ds = read_campaign(store, model.deck_sha256, model.v_dive, regenerated=made)
    fig = flutter_speed_by_mechanism(ds, model.v_dive, model.design_margin)
    figs.append(Figure(_save(fig, out, "virtual_tests.png"),
                       "Flutter-speed histogram and CDF by mechanism",
                       "Virtual tests of the run store: flutter speed over V_D per mechanism "
                       "class; the dashed line is the nominal design.", "virtual_tests"))
    return summ, ds


def _stage_surrogate(cfg: JobConfig, model: NominalDesign, out: Path, figs: list[Figure],
                     regenerate: bool, prog: _Progress) -> dict[str, Any]:
    from flutterrisk.surrogates.on_store import check_on_store
    from flutterrisk.surrogates.plots import store_validation_figure

    sc = cfg["surrogate"]
    folder = cfg.path("surrogate", "artifact")
    if not sc["regenerate"] and not folder.exists():
        raise InputError(f"surrogate.artifact {str(folder)!r} not found (surrogate.regenerate "
                         "= false: a fixed artifact the job does not train)")
    train = ({"model": sc["model"], "holdout": sc["holdout"], "seed": sc["seed"]}
             if sc["regenerate"] and (regenerate or not folder.exists()) else None)
    if train is None and regenerate:
        prog.say(f"  surrogate.regenerate = false: {folder} is read, not retrained")
    res, plot = check_on_store(folder, cfg.path("virtual_tests", "store"),
                               deck_sha256=model.deck_sha256, v_dive=model.v_dive,
                               design_margin=model.design_margin, train=train,
                               holdout=sc["holdout"], say=prog.say)
    which = ("(training and held-out runs of the card's split). " if plot["split_ok"] else
             "(every run is held out: the artifact was trained on another store). "
             if plot["same_store"] is False else
             "(all runs; the card's split was not recovered). ")
    figs.append(Figure(_save(store_validation_figure(**plot), out, "surrogate_validation.png"),
                       "Surrogate validation",
                       "Left: surrogate predictive mean (+- 2 sd) against the direct solves, "
                       "by the direct solve's critical mechanism " + which
                       + "Middle: the direct solves' flutter-speed histogram (stacked by "
                       "mechanism) against the density of the surrogate's predictive "
                       "population over the runs' features. Right: the same population's "
                       "CDF against the runs' empirical CDF.", "surrogate"))
    return res.to_dict()


def _fleet_case(cfg: JobConfig, model: NominalDesign, vt: CampaignSummary,
                margin_factor: float | None = None) -> Any:
    """The design case: prior of Y scaled by the design's extra margin (``fleet.y_scaling``,
    :func:`~flutterrisk.reliability.flight_tests.scale_systemic`), COV_X of the runs. The
    one definition of Y every fleet path (Monte Carlo, grid, PyMC) is given."""
    from flutterrisk.reliability.flight_tests import DesignCase, scale_systemic

    f = cfg["fleet"]
    m_c = f["certification_margin"]
    m_d = model.design_margin if margin_factor is None else margin_factor
    cov = vt.flutter_speed["cov"] if f["cov_x"] == "virtual_tests" else f["cov_x"]
    y_mean, y_std = scale_systemic(f["y_mean"], f["y_std"], m_d / m_c, f["y_scaling"])
    return DesignCase("design", y_mean, y_std, float(cov), m_c,
                      f"design margin {m_d:.3f} V_D, certified at {m_c:g} V_D; Y scaled by "
                      f"{m_d / m_c:.4f} ({f['y_scaling']})")


def _x_population(cfg: JobConfig, model: NominalDesign, vt: CampaignSummary, ds: Any,
                  seed: int, prog: _Progress) -> Any:
    """``U`` of ``X = Y U`` for every stage (``fleet.x_population``):
    :func:`~flutterrisk.bayes.fleet_pof.x_population`."""
    from flutterrisk.bayes.fleet_pof import x_population

    f = cfg["fleet"]
    cov = vt.flutter_speed["cov"] if f["cov_x"] == "virtual_tests" else f["cov_x"]
    return x_population(f["x_population"], ds, v_dive=model.v_dive, cov_x=float(cov),
                        artifact=cfg.path("surrogate", "artifact"),
                        deck=cfg.path("model", "deck"), side_file=_side_file(cfg),
                        population_size=f["population_size"], seed=seed, say=prog.say)


def _fleet_case_input(cfg: JobConfig, case: Any, seed: int) -> Any:
    """The design case as the :class:`~flutterrisk.bayes.fleet_case.FleetCase` of
    :func:`~flutterrisk.bayes.fleet_case.run_fleet_case` (named after the job)."""
    import dataclasses

    from flutterrisk.bayes.fleet_case import BayesSettings, FleetCase, flight_tests_from_config

    f = cfg["fleet"]
    return FleetCase(design=dataclasses.replace(case, name=cfg["job"]["name"]), seed=seed,
                     measurement_error=float(f["measurement_error"]),
                     tests=flight_tests_from_config(f["tests"]),
                     bayes=BayesSettings.from_config(cfg["fleet.bayes"]))


def _grid_of(cfg: JobConfig, model: NominalDesign, vt: CampaignSummary, xpop: Any,
             seed: int, cache: dict[str, Any]) -> Any:
    """The fleet stage's quadrature (:func:`~flutterrisk.bayes.fleet_pof.fleet_grid`),
    once per job: the fleet and the life stage share it (``cache``)."""
    from flutterrisk.bayes.fleet_pof import fleet_grid

    if "grid" not in cache:
        case = _fleet_case(cfg, model, vt)
        cache["grid"] = fleet_grid(case, _fleet_case_input(cfg, case, seed), xpop)
    return cache["grid"]


def _stage_fleet(cfg: JobConfig, grid: Any, xpop: Any, out: Path, figs: list[Figure],
                 seed: int, prog: _Progress) -> dict[str, Any]:
    from flutterrisk.bayes import compat
    from flutterrisk.bayes.figures import fleet_cdfs_figure, fleet_rank_figure, fleet_trace_figure
    from flutterrisk.bayes.fleet_pof import fleet_pof

    f = cfg["fleet"]
    nc = out / "fleet_posterior.nc"
    res = fleet_pof(grid, xpop, tests=f["tests"], fleets=f["fleets"], aircraft=f["aircraft"],
                    measurement_error=f["measurement_error"], replicates=f["replicates"],
                    y_scaling=f["y_scaling"],
                    cov_x_source="virtual_tests" if f["cov_x"] == "virtual_tests" else "config",
                    seed=seed, netcdf=nc, say=prog.say)
    figs.append(Figure(_save(fleet_cdfs_figure(res, f["tests"]), out, "fleet_cdfs.png"),
                       "Prior versus posterior",
                       "Left: the tested fleet's systemic ratio Y before and after its flight "
                       "tests (dotted: the measured values), the PyMC model (Normal X) "
                       "against the grid posterior of the headline's X population. Right: "
                       "the Monte Carlo population of all fleets before and after the "
                       "certification flight tests (METHOD.md sec. 5, Normal X).", "fleet"))
    figs.append(Figure(_save(fleet_trace_figure(res), out, "bayes_trace.png"),
                       "ArviZ trace", "Posterior density per chain and trace of the tested "
                       "fleet's Y and of its tested aircraft's X.", "diagnostics"))
    fig, shown, n_x = fleet_rank_figure(res)
    note = ""
    if shown is not None:
        note = (f" X is drawn for the {len(shown)} of the tested fleet's {n_x} aircraft with "
                f"the highest r_hat (aircraft {', '.join(str(a) for a in shown)}); the "
                f"diagnostics table lists every one.")
    figs.append(Figure(_save(fig, out, "bayes_rank.png"), "ArviZ rank plot",
                       compat.RANK_PLOT_TEXT + note, "diagnostics"))
    return res.to_dict()


def _stage_tested_aircraft(cfg: JobConfig, model: NominalDesign, vt: CampaignSummary,
                           ds: Any, out: Path, figs: list[Figure], seed: int,
                           prog: _Progress) -> dict[str, Any]:
    """The tested aircraft without and with its GVT (library calls; issue 22 sec. 3)."""
    import warnings

    from flutterrisk.bayes.data import FlightTest
    from flutterrisk.bayes.figures import plot_tested_aircraft
    from flutterrisk.bayes.surrogate_model import FeaturePrior
    from flutterrisk.bayes.tested_aircraft import tested_aircraft_posterior
    from flutterrisk.surrogates import artifact
    from flutterrisk.surrogates.frequency import frequency_surrogates_from_store
    from flutterrisk.virtual_tests.gvt import make_gvt

    ta, f = cfg["tested_aircraft"], cfg["fleet"]
    case = _fleet_case(cfg, model, vt)  # the fleet stage's Y (one definition of Y)
    t0 = time.perf_counter()
    gvt = make_gvt(cfg.path("model", "deck"), seed=ta["variant_seed"],
                   index=ta["variant_index"], modes=ta["modes"], rel_error=ta["gvt_error"],
                   noise_seed=ta["noise_seed"], side_file=_side_file(cfg))
    t_gvt = time.perf_counter() - t0
    prog.say(f"  GVT aircraft solved on the direct chain in {t_gvt:.1f} s: V_f "
             f"{gvt.flutter_speed:.2f} ({gvt.mechanism_class})")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fs = frequency_surrogates_from_store(ds, ta["modes"], holdout=ta["frequency_holdout"],
                                             seed=seed)
        art = artifact.load_surrogate(cfg.path("surrogate", "artifact"))
    names = list(art.card.get("feature_names") or [])
    store_names = [str(n) for n in ds["feature"].values] if "feature" in ds.coords else names
    if names and store_names != names:
        raise InputError("tested_aircraft: the run store's features are not the surrogate's: "
                         "the frequency GPs and the flutter surrogate must share them")
    d = len(store_names)
    tests = [FlightTest(0, t["aircraft"], t.get("measured", t.get("no_flutter_up_to")),
                        censored="no_flutter_up_to" in t,
                        extrapolated=bool(t.get("extrapolated", False))) for t in f["tests"]]
    res = tested_aircraft_posterior(
        art.model, tests, y_mean=case.y_mean, y_std=case.y_std, aircraft=ta["aircraft"],
        gvt=gvt, frequency_surrogates=fs.models, margin=case.margin,
        measurement_error=f["measurement_error"],
        # the sampler's features are standard normal (random-field coefficients)
        feature_prior=FeaturePrior(np.zeros(d), np.ones(d)), feature_names=store_names,
        n_population=ta["n_population"], population_seed=seed % (2**31),
        draws=ta["draws"], tune=ta["tune"], chains=ta["chains"], cores=ta["cores"],
        seed=seed % (2**31), target_accept=ta["target_accept"],
        frequency_summary=fs.to_dict(), sample_without_gvt=ta["nuts_without_gvt"],
        say=prog.say)
    v_d = model.v_dive
    unit = str(model.units.get("velocity", "deck units"))
    fig = plot_tested_aircraft(res, v_unit=unit, v_d=v_d)
    fr = res.fits
    txt = "; ".join(f"{x.label}: median {x.flutter_speed['median'] / v_d:.4f} V_D, 90 % "
                    f"{x.flutter_speed['ci_low'] / v_d:.4f} .. "
                    f"{x.flutter_speed['ci_high'] / v_d:.4f}" for x in fr)
    figs.append(Figure(_save(fig, out, "tested_aircraft_gvt.png"),
                       "Tested aircraft: flight test and ground-vibration test",
                       f"Flutter speed V of the tested fleet's aircraft {ta['aircraft']} "
                       "(the analysis' speed, before the fleet's systemic Y): prior (the "
                       "shipped surrogate's population over the random structure: a mixture "
                       "of its prior feature draws' predictive densities, spiky where the "
                       "bending-torsion members are narrow), posterior from the flight tests "
                       "(NUTS, and the quadrature on the same population dotted), and "
                       f"with a GVT of modes {ta['modes']} measured to "
                       f"{100 * ta['gvt_error']:g} %, against the direct chain's truth "
                       f"{gvt.flutter_speed / v_d:.4f} V_D (dashed). {txt}.",
                       "tested_aircraft"))
    doc = res.to_dict()
    doc["gvt_solve_seconds"] = t_gvt
    doc["design_case"] = {"y_mean": case.y_mean, "y_std": case.y_std,
                          "certification_margin": case.margin}
    doc["v_dive"] = v_d
    doc["assumption"] = ("the GVT aircraft is the tested fleet's aircraft "
                         f"{ta['aircraft']}; its flight test measures Y V / v_ref, the "
                         "direct chain's V is the truth of the analysis' speed V (Y, the "
                         "analysis' systemic error, is not known for it)")
    return doc


def _damage_surrogate_folder(cfg: JobConfig, deck_sha256: str) -> Path | None:
    """``life.damage_model``: :func:`~flutterrisk.life.service_life.find_damage_surrogate`
    next to ``surrogate.artifact`` or in the repository's ``surrogates/``."""
    from flutterrisk.life.service_life import REPOSITORY_SURROGATES, find_damage_surrogate

    return find_damage_surrogate(
        cfg["life"]["damage_model"], deck_sha256=deck_sha256,
        roots=[cfg.path("surrogate", "artifact").parent, REPOSITORY_SURROGATES],
        relative_to=cfg.source.parent if cfg.source else Path.cwd())


def _life_damage_model(cfg: JobConfig, deck_sha256: str, base: Any,
                       prog: _Progress, cache: list[Any] | None = None) -> Any:
    """The life stages' residual model
    (:func:`~flutterrisk.life.service_life.life_damage_model`).

    ``cache``: the job's list of models made so far. The life and margins stages differ
    in margin and inspections only, which the table does not read (it reads the damage
    types, repair, size multiplier and element widths), so the second stage takes the
    first one's table with its own config: the tabulation is 17 s of the tiny test
    job's 60 s of life and margins."""
    from dataclasses import replace

    from flutterrisk.life.service_life import life_damage_model

    key = (base.damage_types, base.repair, base.size_multiplier, base.element_width,
           base.skin_area)
    for k, made in cache or ():
        if k == key:
            return replace(made, config=replace(base, skin_area=made.config.skin_area))
    made = life_damage_model(_damage_surrogate_folder(cfg, deck_sha256), base,
                             deck=cfg.path("model", "deck"), side_file=_side_file(cfg),
                             combine=cfg["life"]["combine"],
                             rule_of_mixtures_chosen=cfg["life"]["damage_model"]
                             == "rule_of_mixtures", say=prog.say)
    if cache is not None:
        cache.append((key, made))
    return made


def _damage_effect_fig(damage: Any, out: Path, figs: list[Figure]) -> None:
    """The report's damage-effect figure (direct paired runs against the surrogate)."""
    from flutterrisk.life.figures import damage_effect_figure

    art = damage.artifact
    if art is None or not art.card.get("binned"):
        return
    fig = damage_effect_figure(art.card["binned"], title=f"{damage.source}: paired runs "
                               "of the damage campaign against the surrogate")
    figs.append(Figure(_save(fig, out, "damage_effect.png"), "Damage effect: virtual tests "
                       "against the damage surrogate", "V_damaged / V_undamaged of the "
                       "paired damage campaign (same structural variant solved with and "
                       "without one unrepaired damage), by damage zone and size: mean and "
                       "range of the direct chain, and the surrogate's mean on the same "
                       "damages (the life stages' residual model; in-sample: it was fitted "
                       "on 500 of these pairs, its held-out Q^2 and worst-drop figures are "
                       "on its card and in docs/results/damage_campaign).", "life"))


def _stage_life(cfg: JobConfig, model: NominalDesign, gd: Any, popd: Any,
                out: Path, figs: list[Figure], seed: int, prog: _Progress,
                damage_cache: list[Any] | None = None) -> dict[str, Any]:
    from flutterrisk.life.figures import life_inspection_figure
    from flutterrisk.life.model import INSTRUMENTAL_POD, Inspection, visual_inspection
    from flutterrisk.life.service_life import life_config, service_life_pof
    from flutterrisk.life.systemic import YLaw

    lc = cfg["life"]
    case, gp = gd.case, gd.posterior
    m_c = case.margin
    visual = visual_inspection(2.0)
    iv = lc["instrumental_interval"]
    insp = (visual,) if iv == 0 else (visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                         interval=iv))
    zone = bool(model.damage_zone)
    base = life_config(lc["life_hours"], m_c, insp, damage_zone=zone)
    damage = None
    if not zone:
        prog.say("  no damage zone in the side file: lives without damage")
    else:
        damage = _life_damage_model(cfg, model.deck_sha256, base, prog, damage_cache)
        base = damage.config
    res = service_life_pof(
        base, damage, YLaw.normal(case.y_mean, case.y_std),
        YLaw(gp.y * gp.factor, gp.density, f"grid posterior of the tested fleet ({popd.name} X)"),
        popd.law, population=popd.name, lives=lc["lives"],
        inspection_intervals=lc["inspection_intervals"], instrumental_interval=iv,
        rate_factor=lc["rate_factor"], size_factor=lc["size_factor"],
        resolve_top=lc["resolve_top"], deck=cfg.path("model", "deck"),
        side_file=_side_file(cfg), seed=seed, say=prog.say, bar=prog.bar)
    if damage is not None:
        _damage_effect_fig(damage, out, figs)
    figs.append(Figure(_save(life_inspection_figure(res), out, "life_inspection.png"),
                       "Life POF versus inspection "
                       "interval", "Formulation 2 (METHOD.md sec. 8): random lives with "
                       "holes and delaminations, pre-flight visual inspections and an "
                       "instrumental inspection every interval, repair; each life's initial "
                       f"flutter speed m Y U (m = {m_c:g}, Y from the tested fleet's grid "
                       f"posterior, U the {popd.name} population); conditional estimator "
                       "with importance sampling (+-2 standard errors).", "life"))
    return res.to_dict()


def _margins_coverage(cfg: JobConfig, ds: Any, popd: Any, surrogate: dict[str, Any] | None
                      ) -> tuple[Any, float]:
    """The validation runs of the job's X population (``margins.coverage_runs``) and the
    population's scale ``V_s`` (the flutter speed at ``U = 1``, deck units)."""
    from flutterrisk.bayes.margins import validation_coverage

    mg = cfg["margins"]
    v = np.asarray(ds["flutter_speed"].values, dtype=float)
    held = np.isfinite(v)
    scale = float(popd.pop.scale) if popd.pop is not None else float(np.mean(v[held]))
    if popd.name == "surrogate":
        su = surrogate or {}
        if su.get("trained_on_this_store") is False:
            src = (f"the job's {int(held.sum())} runs, held out for the surrogate (trained "
                   "on another store)")
        elif su.get("holdout_split_recovered"):
            from flutterrisk.surrogates import artifact

            card = artifact.load_surrogate(cfg.path("surrogate", "artifact")).card
            rows = np.zeros(v.size, dtype=bool)
            rows[artifact.holdout_split(v.size, float(card.get("holdout", 0.2)),
                                        card.get("seed"))[1]] = True
            held &= rows
            src = f"the card's {int(held.sum())} held-out runs of the job's store"
        else:
            held[:] = False
            src = ("none: the surrogate stage did not run (which runs are held out is not "
                   "known)" if surrogate is None else "none: the surrogate was trained on "
                   "this store and its split was not recovered")
    else:
        src = (f"the job's {int(held.sum())} runs (the data of the {popd.name} population; "
               "its tail below them is the model's)")
    cov = validation_coverage(v[held] / scale, k=mg["coverage_runs"],
                              max_share=mg["coverage_share"], source=src)
    return cov, scale


def _margins_active(cfg: JobConfig, v_max: Any, scale: float, seed: int,
                    prog: _Progress) -> tuple[Any, dict[str, Any]]:
    """``margins.active``: [E9] at Y = 1 on the direct chain, by ``margins.active_method``
    (``lines``: :func:`~flutterrisk.surrogates.chain_e9.e9_line_sampling`; ``kriging``:
    :func:`~flutterrisk.surrogates.active_chain.e9_active_learning`), within
    ``margins.active_budget`` flutter solves over the stage (the design points' or the
    gradient subspace's included, computed once per margin)."""
    mg = cfg["margins"]
    spent: dict[str, Any] = {"enabled": bool(mg["active"]), "method": mg["active_method"],
                             "budget": mg["active_budget"], "solves": 0, "points": 0,
                             "skipped": []}
    if not mg["active"]:
        return None, spent
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.surrogates.active_chain import e9_active_learning
    from flutterrisk.surrogates.chain_e9 import e9_line_sampling
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    holder: dict[str, Any] = {}
    lines = mg["active_method"] == "lines"

    def run(m: float) -> dict[str, Any] | None:
        left = int(mg["active_budget"]) - int(spent["solves"])
        if left < mg["active_min_solves"]:
            spent["skipped"].append(m)
            return None
        if "ev" not in holder:
            holder["ev"] = _CountingChain(TailEvaluator(
                cfg.path("model", "deck"), damage="none", seed=seed,
                side_file=_side_file(cfg)))
        ev = holder["ev"]
        n0 = ev.calls
        prog.say(f"  [E9] at margin {m:g} on the direct chain by "
                 f"{'line sampling' if lines else 'active learning'} ({left} solves left)")
        vm = None if v_max is None or not math.isfinite(float(v_max)) else float(v_max)
        try:
            if lines:  # each class's search starts where the last margin's ended
                d = e9_line_sampling(ev, margin=m, v_scale=scale, airspeed=FLAPS_RETRACTED,
                                     budget=left, target_cov=mg["active_target_cov"],
                                     seed=seed, gradient=ev.gradient,
                                     start_directions=holder.get("dirs")).to_dict()
                holder["dirs"] = {p["mechanism_class"]: np.asarray(p["u"]) / p["beta"]
                                  for p in d["design_points"] if p["u"] is not None
                                  and p["beta"] and p["converged"]}
            else:
                d = e9_active_learning(ev, margin=m, v_scale=scale,
                                       airspeed=FLAPS_RETRACTED, budget=left,
                                       target_cov=mg["active_target_cov"], seed=seed,
                                       v_max=vm).to_dict()
        except InputError as e:  # e.g. no design point within reach, a budget too small
            spent["solves"] += ev.calls - n0
            spent["points"] += 1
            return {"pof": math.nan, "cov": math.inf, "n_calls": ev.calls - n0,
                    "resolved": False, "why": str(e), "method": mg["active_method"],
                    "quantity": "[E9] at Y = 1 on the direct chain"}
        spent["solves"] += int(d["n_calls"])
        spent["points"] += 1
        return d

    return run, spent


class _CountingChain:
    """The direct chain, counting its solves: ``evaluate_features`` calls and analytic
    gradients (:meth:`gradient`, one matched search each), so that a margin whose
    estimator raises still charges the stage's budget for what it spent."""

    def __init__(self, evaluator: Any) -> None:
        self._ev = evaluator
        self.calls = 0
        self._nominal_gradient: Any = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._ev, name)

    def gradient(self, features: Any) -> Any:
        """:func:`~flutterrisk.virtual_tests.gradients.class_speed_gradients` at
        ``features``; the nominal's (every margin's first) is computed once."""
        from flutterrisk.virtual_tests import gradients

        nominal = not np.any(np.asarray(features, dtype=float))
        if nominal and self._nominal_gradient is not None:
            return self._nominal_gradient
        self.calls += 1
        g = gradients.class_speed_gradients(self, features)
        if nominal:
            self._nominal_gradient = g
        return g

    def evaluate_features(self, features: Any, rng: Any = None) -> Any:
        self.calls += 1
        return (self._ev.evaluate_features(features) if rng is None
                else self._ev.evaluate_features(features, rng))


def _stage_margins(cfg: JobConfig, model: NominalDesign, vt: CampaignSummary,
                   popd: Any, out: Path, figs: list[Figure], seed: int,
                   prog: _Progress, ds: Any = None, surrogate: dict[str, Any] | None = None,
                   damage_cache: list[Any] | None = None) -> dict[str, Any]:
    from flutterrisk.bayes.figures import pof_versus_margin_figure
    from flutterrisk.bayes.margins import pof_versus_margin
    from flutterrisk.life.service_life import life_config

    mg, lc, f = cfg["margins"], cfg["life"], cfg["fleet"]
    coverage, scale = (None, math.nan) if ds is None else _margins_coverage(cfg, ds, popd,
                                                                           surrogate)
    active, spent = _margins_active(cfg, None if ds is None else ds.attrs.get("v_max"),
                                    scale, seed + 1, prog)
    target = ({"pof": mg["target_pof"], "of": mg["target_pof_of"]} if mg["target_pof"] > 0
              else None)
    zone = bool(model.damage_zone)
    base0 = life_config(lc["life_hours"], 1.0, damage_zone=zone)
    damage = None
    if zone:
        damage = _life_damage_model(cfg, model.deck_sha256, base0, prog, damage_cache)
        base0 = damage.config
    res = pof_versus_margin([(m, _fleet_case(cfg, model, vt, m)) for m in mg["values"]], popd,
                            base0, damage, lives=mg["lives"], rate_factor=lc["rate_factor"],
                            size_factor=lc["size_factor"], fleets=f["fleets"],
                            aircraft=f["aircraft"], measurement_error=f["measurement_error"],
                            replicates=f["replicates"], extra_margin=mg["extra_margin"],
                            certification_margin=mg["certification_margin"], seed=seed,
                            bar=prog.bar, coverage=coverage, active=active, target=target,
                            case_of=lambda m: _fleet_case(cfg, model, vt, m))
    figs.append(Figure(_save(pof_versus_margin_figure(res, model.design_margin), out,
                             "pof_vs_margin.png"), "POF versus design margin",
                       "The design's POF as its margin factor changes (the grey line, when "
                       "in the range, is the nominal deck's), every line over the prior of "
                       f"the systemic ratio Y scaled to that margin ({f['y_scaling']}) and "
                       f"the {popd.name} population of U: the untested fleet ([E10]), "
                       "service lives without and with damage; for comparison only, [E9] "
                       "at Y = 1 and the METHOD.md sec. 5 Monte Carlo of whole fleets "
                       "(Normal X; median and 5-95 % band over the replicates). Open "
                       "markers on the axis floor: POFs not resolved (beyond what the "
                       "validation runs cover and not resolved by active learning), not "
                       "drawn as values.", "margins"))
    d = res.to_dict()
    if coverage is not None:
        d["active_learning"] = {k: v for k, v in spent.items() if k != "skipped"} | {
            "skipped_margins": list(spent["skipped"]), "v_scale": scale}
    return d


# ----------------------------------------------------------------------------- the job
def run_job(config: JobConfig | dict[str, Any] | str | Path, out_dir: str | Path = "out/run",
            *, regenerate: bool = False, progress: bool = True,
            stages: tuple[str, ...] = STAGES) -> JobResult:
    """Run the main job and write its figures and ``summary.json`` into ``out_dir``.

    Parameters
    ----------
    config : JobConfig, dict or path
        A TOML file (:func:`~flutterrisk.job.config.load_config`), a mapping of the same
        tables (relative paths from the current folder) or a validated config.
    out_dir : path
        Output folder (created).
    regenerate : bool
        Remake the run store and the surrogate artifact named by the config (else they are
        made only when missing).
    progress : bool
        Stage messages and progress bars on stderr.
    stages : tuple of str
        Stages to run (:data:`STAGES`, in that order; ``model`` and ``virtual_tests``
        always run, the others are skipped when left out).

    Returns
    -------
    JobResult
    """
    cfg = (config if isinstance(config, JobConfig) else
           load_config(config) if isinstance(config, str | Path) else validate_config(config))
    bad = [s for s in stages if s not in STAGES]
    if bad:
        raise InputError(f"unknown stages {bad}; stages are {list(STAGES)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cfg, job_rules = _apply_job_rules(cfg, out)
    prog = _Progress(progress)
    seed = cfg["job"]["seed"]
    seeds = {s: stage_seed(seed, s) for s in STAGES}
    figs: list[Figure] = []
    times: dict[str, float] = {}
    t0 = time.perf_counter()
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    summary: dict[str, Any] = {"name": cfg["job"]["name"]}
    wanted = set(stages) | {"model", "virtual_tests"}
    if not cfg["tested_aircraft"]["enabled"]:  # opt-in: it solves a variant of the deck
        wanted.discard("tested_aircraft")
    run_order: list[tuple[str, Callable[[], Any]]] = []
    ds_holder: dict[str, Any] = {}
    # the model and virtual-test stages' typed results, which the later stages read
    # (summary.json gets their to_dict())
    typed: dict[str, Any] = {}

    def model_stage() -> dict[str, Any]:
        nom = _stage_model(cfg, out, figs)
        typed["model"] = nom
        return nom.to_dict()

    def vt_stage() -> dict[str, Any]:
        s, ds = _stage_virtual_tests(cfg, typed["model"], out, figs, regenerate, prog)
        ds_holder["ds"] = ds
        typed["virtual_tests"] = s
        return s.to_dict()

    def popd() -> Any:
        """The X population of the fleet, life and margins stages (once per job)."""
        if "pop" not in ds_holder:
            ds_holder["pop"] = _x_population(cfg, typed["model"], typed["virtual_tests"],
                                             ds_holder["ds"], stage_seed(seed, "x_population"),
                                             prog)
        return ds_holder["pop"]

    def grid() -> Any:
        """The fleet stage's quadrature of the tested fleet (once per job: the fleet and
        the life stage share it)."""
        return _grid_of(cfg, typed["model"], typed["virtual_tests"], popd(),
                        seeds["fleet"], ds_holder)

    damage_cache: list[Any] = []  # the damage table, shared by the life and margins stages
    run_order = [
        ("model", model_stage),
        ("virtual_tests", vt_stage),
        ("surrogate", lambda: _stage_surrogate(cfg, typed["model"], out, figs, regenerate,
                                               prog)),
        ("fleet", lambda: _stage_fleet(cfg, grid(), popd(), out, figs, seeds["fleet"], prog)),
        ("tested_aircraft", lambda: _stage_tested_aircraft(
            cfg, typed["model"], typed["virtual_tests"], ds_holder["ds"], out, figs,
            seeds["tested_aircraft"], prog)),
        ("life", lambda: _stage_life(cfg, typed["model"], grid(), popd(), out, figs,
                                     seeds["life"], prog, damage_cache)),
        ("margins", lambda: _stage_margins(cfg, typed["model"], typed["virtual_tests"],
                                           popd(), out, figs, seeds["margins"], prog,
                                           ds_holder["ds"], summary.get("surrogate"),
                                           damage_cache)),
    ]
    todo = [(n, fn) for n, fn in run_order if n in wanted]
    for name, fn in prog.bar(todo, "flutterrisk run", total=len(todo)):
        with _timed(times, name, prog):
            summary[name] = fn()
        if name == "model" and job_rules:
            summary["model"]["job_rules"] = job_rules
    summary["elapsed_s"] = {**times, "total": time.perf_counter() - t0}
    summary["provenance"] = {
        "started": started, "config_file": str(cfg.source) if cfg.source else None,
        "config": cfg.to_dict(), "deck_sha256": summary["model"]["deck_sha256"],
        "seeds": {"job": seed, **{s: seeds[s] for s in STAGES if s in summary},
                  "virtual_tests_sampler": summary["virtual_tests"]["attrs"].get("seed")},
        "versions": library_versions(_VERSIONED, python=True), "platform": platform.platform(),
        "command": " ".join(sys.argv),
    }
    res = JobResult(summary, figs, out)
    from flutterrisk.jsonio import write_json

    write_json(out / "summary.json", res.to_dict(), what="summary.json")
    return res


def headline(res: JobResult) -> list[str]:
    """The job's result in a few lines (the CLI's printout).

    Parameters
    ----------
    res : JobResult
        A finished job (from :func:`run_job` or :meth:`JobResult.load`); its ``summary``
        needs the ``model``, ``virtual_tests`` and ``elapsed_s`` sections, the other stages'
        sections are printed when present.

    Returns
    -------
    list of str
        One line per result (velocities in the model's units, EAS; POFs are
        probabilities, dimensionless), indented lines detailing the line above; the last
        line gives the run time (s) and the ``summary.json`` path.
    """
    s = res.summary
    lines = _headline_model(s["model"], s["name"])
    lines += _headline_virtual_tests(s["virtual_tests"])
    if "surrogate" in s:
        lines += _headline_surrogate(s["surrogate"])
    if "fleet" in s:
        lines += _headline_fleet(s["fleet"])
    if "tested_aircraft" in s:
        lines += _headline_tested_aircraft(s["tested_aircraft"])
    if "life" in s:
        lines += _headline_life(s["life"])
    if "margins" in s:
        lines += _headline_margins(s["margins"])
    lines.append(f"({s['elapsed_s']['total']:.0f} s; {res.out_dir / 'summary.json'})")
    return lines


def _headline_model(m: dict[str, Any], name: str) -> list[str]:
    """The model stage's lines: flutter point, V_D, design margin, the job's rules."""
    c = m["critical"]
    unit = m["units"].get("velocity", "")
    dp = m.get("design_point")
    src = (" (config model.design_margin)" if m.get("design_margin_source", "")
           .startswith("config") else "")
    if dp:
        lines = [f"{name}: {Path(m['deck']).name}, design point (matched, M "
                 f"{dp['mach']:g}): flutter {dp['velocity']:.5g} {unit} EAS at "
                 f"{dp['frequency_hz']:.4g} Hz"
                 + (f" ({dp['mechanism_class']})" if dp.get("mechanism_class") else "")
                 + f", V_D {m['v_dive']:.4g}, margin {dp['margin']:.3f}; design margin "
                 f"used {m['design_margin']:.3f}{src}",
                 f"  detail: the deck's own lowest crossing over its table "
                 f"{c['velocity']:.5g} {unit} at {c['frequency_hz']:.4g} Hz"]
    else:
        lines = [f"{name}: {Path(m['deck']).name}, flutter {c['velocity']:.5g} {unit} "
                 f"at {c['frequency_hz']:.4g} Hz, V_D {m['v_dive']:.4g}: design margin "
                 f"{m['design_margin']:.3f}{src}"]
    jr = m.get("job_rules")
    if jr:
        lines.append(f"  the job's rules over the side file ({Path(jr['side_file']).name}): "
                     + "; ".join(jr["applied"]))
    return lines


def _headline_virtual_tests(vt: dict[str, Any]) -> list[str]:
    """The virtual tests' line: runs, V_f / V_D mean and COV, runs by mechanism."""
    fs = vt["flutter_speed"]
    return [f"virtual tests: {vt['n_runs']} runs, V_f/V_D mean {fs['mean_over_vd']:.4f}, "
            f"COV {100 * fs['cov']:.2f} %; " + ", ".join(
                f"{k} {v['n']}" for k, v in vt["by_mechanism"].items())]


def _headline_surrogate(su: dict[str, Any]) -> list[str]:
    """The surrogate's lines: its card's held-out metrics, and this store's if held out."""
    cm = su["card_metrics"]
    lines = [f"surrogate: {str(su['estimator']).rsplit('.', 1)[-1]}, card's "
             f"held-out ({cm.get('n')} runs) q2 {_f(cm.get('q2_all'))}, KS "
             f"{_f(cm.get('ks_distance'))}, mechanism accuracy "
             f"{_f(cm.get('class_accuracy'))}"]
    if su.get("too_few_runs"):
        lines.append(f"  surrogate {su['too_few_runs']}")
    sm = su.get("store_metrics")
    if sm:  # an artifact trained on another store: this store is a held-out set
        per = ", ".join(f"{c} {_f(v)}" for c, v in sm.get("q2", {}).items())
        lines.append(f"  held out on this store ({sm.get('n')} runs, not trained on): "
                     f"q2 {_f(sm.get('q2_all'))} ({per}), KS {_f(sm.get('ks_distance'))}, "
                     f"mechanism accuracy {_f(sm.get('class_accuracy'))}")
    return lines


def _k_hat(e: dict[str, Any]) -> str:
    """A Pareto k-hat as printed (``n/a`` when there is none)."""
    return "n/a" if e["pareto_k"] is None else f"{e['pareto_k']:.2f}"


def _population_error(e: dict[str, Any] | None) -> str:
    """The X population's Monte Carlo error appended to a quadrature POF ('' if none)."""
    if not e:
        return ""
    return (f"; +- {e['mcse']:.1e} over its {e['n_structures']} structures, k-hat "
            f"{_k_hat(e)}{'' if e['resolved'] else ', NOT RESOLVED'}")


def _resolved_flag(c: dict[str, Any]) -> str:
    """A Monte Carlo cross-check's status: ``resolved`` or ``NOT RESOLVED, k-hat ...``."""
    if c["resolved"]:
        return "resolved"
    return f"NOT RESOLVED, k-hat {_k_hat(c)}"


def _posterior_estimate(p: dict[str, Any]) -> str:
    """How a posterior POF was estimated: quadrature, or its MCSE and k-hat."""
    if p["mcse"] == 0.0 and p["pareto_k"] is None:
        return "quadrature over the grid posterior of Y"
    return f"+- {p['mcse']:.1e}, k-hat {_k_hat(p)}{'' if p['reliable'] else ', NOT RELIABLE'}"


def _headline_fleet(fl: dict[str, Any]) -> list[str]:
    """The fleet stage's lines: prior and posterior POF and their cross-checks."""
    mc = fl["monte_carlo"]
    hd = fl["headline"]
    pr, po = hd["prior_pof"], hd["posterior_pof"]
    pe = hd.get("population_error") or {}
    lines = [f"fleet POF ({hd['airspeed'].replace('_', ' ')}), analysis only: "
             f"{pr['value']:.3e} (quadrature, prior of Y x {hd['x_population']} X "
             f"population{_population_error(pe.get('prior'))})"]
    xp = fl.get("x_population", {})
    if "mean_over_vd" in xp and "runs" in xp:
        lines.append(f"  {hd['x_population']} population: mean {xp['mean_over_vd']:.4f} "
                     f"V_D, COV {100 * xp['cov']:.2f} % (runs: "
                     f"{xp['runs']['mean_over_vd']:.4f}, {100 * xp['runs']['cov']:.2f} %)")
    cc = hd["monte_carlo_cross_check"]
    b = mc["bands"]["flight_tested"]["pof_flaps_retracted"]
    lines.append(f"  cross-check, Monte Carlo {mc['fleets']} x {mc['aircraft']}: analysis "
                 f"only {cc['analysis_only']['value']:.2e} "
                 f"[{_resolved_flag(cc['analysis_only'])}], flight tested "
                 f"{cc['flight_tested']['value']:.2e} [{_resolved_flag(cc['flight_tested'])}] "
                 f"(5-95 % over {mc['replicates']} replicates {b['q05']:.2e} .. "
                 f"{b['q95']:.2e})")
    d = fl["bayes"]["diagnostics"]
    pd = hd["posterior_pof_draws"]
    src = ("quadrature over the grid posterior of Y" + _population_error(pe.get("posterior"))
           if pe.get("posterior") else _posterior_estimate(po))
    lines.append(f"tested fleet, Bayesian: posterior POF mean {po['mean']:.3e} "
                 f"({src}), median {po['median']:.2e} (90 % {po['ci_low']:.2e} .. "
                 f"{po['ci_high']:.2e})")
    ft = hd.get("far_tail")
    if ft:
        lines.append(f"  far tail: {100 * ft['prior_fraction']:.1f} % of the prior POF and "
                     f"{100 * ft['posterior_fraction']:.1f} % of the posterior POF come "
                     "from U below the lowest run: the surrogate's noise model, not runs")
    kd = fl.get("comparison", {}).get("runs_kde")
    if kd and hd["x_population"] != "runs_kde":
        lines.append(f"  comparison, runs' KDE as X: prior {kd['prior_pof']:.3e}, "
                     f"posterior {kd['posterior_pof_mean']:.3e}")
    z = "" if pd.get("z_mcse") is None else f", {pd['z_mcse']:+.1f} MCSE from its grid"
    nx = "" if hd["x_population"] == "normal" else " (Normal-X model)"
    lines.append(f"  cross-check{nx}, PyMC draws Rao-Blackwellised over X and Y: "
                 f"{pd['mean']:.3e} ({_posterior_estimate(pd)}){z}; r_hat "
                 f"{d['max_rhat']:.4f}, ESS bulk {d['min_ess_bulk']:.0f}, divergences "
                 f"{d['divergences']}{'' if d['passed'] else ' NOT CONVERGED'}")
    return lines


def _headline_tested_aircraft(ta: dict[str, Any]) -> list[str]:
    """The tested aircraft's lines: V / V_D intervals per fit, and the fits' diagnostics."""
    vd = ta["v_dive"]

    def iv(st: dict[str, Any]) -> str:
        return (f"{st['median'] / vd:.4f} ({st['ci_low'] / vd:.4f} .. "
                f"{st['ci_high'] / vd:.4f})")
    fits = ta["fits"]
    lines = [f"tested aircraft {ta['aircraft']}, V / V_D median (90 %): prior "
             f"{iv(ta['prior'])}, " + ", ".join(f"{f['label']} {iv(f['flutter_speed'])}"
                                              for f in fits)
             + (f"; truth {ta['truth']['flutter_speed'] / vd:.4f} (direct chain)"
                if ta.get("truth") else "")]
    worst = max(f["diagnostics"]["max_rhat"] for f in fits)
    ess = min(f["diagnostics"]["min_ess_bulk"] for f in fits)
    div = sum(f["diagnostics"]["divergences"] for f in fits)
    ok = all(f["diagnostics"].get("passed", True) for f in fits)
    lines.append(f"  surrogate fleet model: r_hat {worst:.4f}, ESS bulk {ess:.0f}, "
                 f"divergences {div}{'' if ok else ' NOT CONVERGED'}; GVT narrows the "
                 f"interval to {_f(ta.get('narrowing'))} of its width")
    return lines


def _life_pof(r: dict[str, Any]) -> str:
    """A life POF over Y as printed: mean, MCSE, k-hat, closed form, median and band."""
    q = ("" if r.get("quadrature") is None else
         f", closed form {r['quadrature']:.3e} ({r['z_mcse']:+.1f} MCSE)")
    # a median or band whose Monte Carlo runs at Y's quantiles are not
    # resolved is not printed as a value (its runs need not even be ordered)
    band = (f"median {r['median']:.1e} (90 % {r['ci_low']:.1e} .. "
            f"{r['ci_high']:.1e})" if r.get("quantiles_resolved") in (None, True)
            else "median and 90 % band NOT RESOLVED")
    return (f"{r['mean']:.3e} +- {r['mcse']:.1e} (k-hat {_k_hat(r)}"
            f"{'' if r['resolved'] else ', NOT RESOLVED'}{q}), {band}")


def _headline_life(li: dict[str, Any]) -> list[str]:
    """The life stage's lines: life POF with and without damage, the damage model."""
    lines = []
    lh = li.get("headline")
    if lh:
        for dmg, lab in (("with_damage", "with damage"), ("without_damage", "without")):
            h = lh[dmg]
            lines.append(f"life POF {lab}, over Y: untested {_life_pof(h['prior'])}; tested "
                         f"fleet {_life_pof(h['posterior'])}")
        if not li.get("damage", "METHOD").startswith("METHOD"):
            lines.append(f"  (damage {li['damage']})")
    de = li.get("damage_effect")
    if de:
        h = de["hole_150mm"]
        lines.append(f"damage model: {de['source']}"
                     + (f" [{de['assumption']}]" if de.get("assumption") else "")
                     + f"; 150 mm hole: V ratio mean {h['mean_ratio']:.5f}, worst "
                     f"{h['worst_ratio']:.5f}")
    return lines


def _margin_value(x: dict[str, Any], key: str) -> str:
    """A margins row's POF ``key`` as printed, ``NOT RESOLVED`` when not reported."""
    from flutterrisk.bayes.margins import reported_value

    v = reported_value(x, key)
    return "NOT RESOLVED" if v is None else f"{v:.1e}"


def _margin_e9(x: dict[str, Any]) -> str:
    """A margins row's [E9] POF at Y = 1, from the direct chain when it resolved it."""
    st = x["resolution"]["pof_e9_y1"]
    if st["status"] == "active_learning":
        a = st["active_learning"]
        how = "lines" if "line sampling" in str(a.get("method", "")) else "active learning"
        return (f"{a['pof']:.2e} (chain, {how}, c.o.v. {a['cov']:.2f}, "
                f"{a['n_calls']} solves)")
    return _margin_value(x, "pof_e9_y1")


def _headline_margins(mg: dict[str, Any]) -> list[str]:
    """The margins stage's lines: POF vs margin, coverage, target and damage margins."""
    r = mg["rows"]
    lines = ["POF vs margin (life with damage, prior of Y): " + ", ".join(
        f"{x['margin']:g}: {_margin_value(x, 'pof_life_damaged')}" for x in r)]
    cv = mg.get("coverage")
    if cv:
        nr = len(mg.get("not_resolved", []))
        al = mg.get("active_learning") or {}
        lines.append("  [E9] at Y = 1: " + ", ".join(f"{x['margin']:g}: {_margin_e9(x)}"
                                                     for x in r))
        u_cut = "none" if cv["u_cut"] is None else f"{cv['u_cut']:.4f}"
        lines.append(f"  {nr} of {len(r) * 6} POFs NOT RESOLVED (more than "
                     f"{cv['max_share']:g} from U below {u_cut}, the {cv['k']}-th "
                     f"lowest of {cv['n_runs']} validation runs); "
                     + (f"the direct chain ({al.get('method', 'kriging')}) {al.get('solves', 0)} "
                        f"of {al.get('budget')} solves" + (
                            f", beyond its budget: {', '.join(f'{m:g}' for m in sk)}"
                            if (sk := al.get("skipped_margins")) else "")
                        if al.get("enabled") else "active learning off (margins.active)"))
    tg = mg.get("design_margin_for_target")
    if tg:
        lines.append(_target_margin(tg))
    xm = mg.get("extra_margin_for_damage")
    if xm:
        lines.append(f"extra margin for damage: {100 * xm['value']:.3f} % "
                     f"[{100 * xm['ci_low']:.3f}, {100 * xm['ci_high']:.3f}] "
                     f"(damage model {mg.get('damage_model')})")
    return lines


def _target_margin(tg: dict[str, Any]) -> str:
    """The design margin for a target POF as printed, with its interval or why not."""
    of = tg["of"].replace("_", " ")
    if tg.get("found"):
        lo, hi = tg["margin_ci"]
        return (f"design margin for POF {tg['target_pof']:.0e} ({of}): "
                f"{tg['margin']:.4f} [{lo:.4f}, {hi:.4f}]"
                + ("" if tg["status"] == "covered" else
                   f" NOT RESOLVED ({tg.get('reason')})"))
    return (f"design margin for POF {tg['target_pof']:.0e} ({of}): NOT "
            f"RESOLVED ({tg.get('reason')})")


def _f(x: Any) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.3g}"
