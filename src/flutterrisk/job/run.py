"""The main job: a deck in, the fleet's probability of flutter failure out.

:func:`run_job` runs the stages of METHOD.md end to end on one deck, each a call of the
library (nothing here computes physics or statistics of its own):

1. ``model``: the nominal deck's modes and flutter (:class:`flutterrisk.deck.DeckAnalysis`),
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
   posterior beside it), ArviZ diagnostics;
5. ``life``: service-life POF with damage, inspections and repair
   (:func:`~flutterrisk.life.simulate.simulate_lives`, the virtual tests' flutter-speed
   distribution), against the same lives without damage, and versus the instrumental
   inspection interval;
   ``tested_aircraft`` (``[tested_aircraft] enabled``): the tested fleet's aircraft
   through the surrogate inside the fleet model
   (:func:`~flutterrisk.bayes.tested_aircraft.tested_aircraft_posterior`), with its
   flight tests, then with a ground-vibration test of one aircraft made on the direct
   chain (:func:`~flutterrisk.virtual_tests.gvt.make_gvt`) and observed through GP
   surrogates of the store's natural frequencies
   (:func:`~flutterrisk.surrogates.frequency.frequency_surrogates_from_store`);
6. ``margins``: POF versus the design margin factor: [E9] quadrature, life with and
   without damage, fleet Monte Carlo before and after flight tests.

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
from dataclasses import dataclass, field, replace
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk import __version__
from flutterrisk.errors import InputError
from flutterrisk.job.config import JobConfig, load_config, validate_config

__all__ = ["STAGES", "Figure", "JobResult", "run_job", "stage_seed"]

#: stage names, in order
STAGES = ("model", "virtual_tests", "surrogate", "fleet", "tested_aircraft", "life",
          "margins")

#: libraries whose versions go into the provenance
_VERSIONED = ("numpy", "scipy", "numba", "pymc", "arviz", "scikit-learn", "skops", "xarray",
              "matplotlib", "pyNastran", "jinja2")


@dataclass(frozen=True)
class Figure:
    """A figure of the job: PNG file (relative to the output folder), title, caption."""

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
    """Seed of a stage: ``SeedSequence([root, crc32(stage)])``'s first 32-bit word."""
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


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: Path, name: str) -> str:
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    _plt().close(fig)
    return name


def _versions() -> dict[str, str | None]:
    out: dict[str, str | None] = {"python": platform.python_version(), "flutterrisk": __version__}
    for lib in _VERSIONED:
        try:
            out[lib] = metadata.version(lib)
        except metadata.PackageNotFoundError:
            out[lib] = None
    return out


# ----------------------------------------------------------------------------- stages
def _stage_model(cfg: JobConfig, out: Path, figs: list[Figure]) -> dict[str, Any]:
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
    return nom.to_dict()


def _side_file(cfg: JobConfig) -> Path:
    """The panel side file: config ``model.panels``, else ``<stem>_panels.json``."""
    from flutterrisk.virtual_tests.tail import side_file_for

    given = cfg["model"].get("panels")
    return Path(given) if given else side_file_for(cfg.path("model", "deck"))


def _stage_virtual_tests(cfg: JobConfig, model: dict[str, Any], out: Path, figs: list[Figure],
                         regenerate: bool, prog: _Progress) -> tuple[dict[str, Any], Any]:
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
    summ, ds = read_campaign(store, model["deck_sha256"], model["v_dive"], regenerated=made)
    fig = flutter_speed_by_mechanism(ds, model["v_dive"], model["design_margin"])
    figs.append(Figure(_save(fig, out, "virtual_tests.png"),
                       "Flutter-speed histogram and CDF by mechanism",
                       "Virtual tests of the run store: flutter speed over V_D per mechanism "
                       "class; the dashed line is the nominal design.", "virtual_tests"))
    return summ.to_dict(), ds


def _stage_surrogate(cfg: JobConfig, model: dict[str, Any], out: Path, figs: list[Figure],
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
                               deck_sha256=model["deck_sha256"], v_dive=model["v_dive"],
                               design_margin=model["design_margin"], train=train,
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


def _fleet_case(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any],
                margin_factor: float | None = None) -> Any:
    """The design case: prior of Y scaled by the design's extra margin (``fleet.y_scaling``,
    :func:`~flutterrisk.reliability.flight_tests.scale_systemic`), COV_X of the runs. The
    one definition of Y every fleet path (Monte Carlo, grid, PyMC) is given."""
    from flutterrisk.reliability.flight_tests import DesignCase, scale_systemic

    f = cfg["fleet"]
    m_c = f["certification_margin"]
    m_d = model["design_margin"] if margin_factor is None else margin_factor
    cov = vt["flutter_speed"]["cov"] if f["cov_x"] == "virtual_tests" else f["cov_x"]
    y_mean, y_std = scale_systemic(f["y_mean"], f["y_std"], m_d / m_c, f["y_scaling"])
    return DesignCase("design", y_mean, y_std, float(cov), m_c,
                      f"design margin {m_d:.3f} V_D, certified at {m_c:g} V_D; Y scaled by "
                      f"{m_d / m_c:.4f} ({f['y_scaling']})")


def _x_population(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any], ds: Any,
                  seed: int, prog: _Progress) -> dict[str, Any]:
    """``U`` of ``X = Y U`` for every stage (``fleet.x_population``; docs/DESIGN.md "The
    surrogate's population and Y in every stage").

    Returns ``name``, ``xpop`` (the fleet's :class:`~flutterrisk.bayes.grid.XPopulation`),
    ``law`` (the :class:`~flutterrisk.reliability.gridlaw.GridLaw` of ``U`` the life and
    margins stages sample), ``pop`` (the :class:`~flutterrisk.surrogates.population.
    SurrogatePopulation`, or None), ``kde`` (the runs' KDE population, the labelled
    comparison) and ``summary``.
    """
    from flutterrisk.bayes.grid import NormalX, TabulatedX
    from flutterrisk.reliability.distributions import Empirical, Normal
    from flutterrisk.reliability.gridlaw import GridLaw

    f = cfg["fleet"]
    want = f["x_population"]
    folder = cfg.path("surrogate", "artifact")
    if want == "auto":
        want = "surrogate" if folder.exists() else "normal"
    v = ds["flutter_speed"].values
    v = v[np.isfinite(v)]
    v_d = model["v_dive"]
    runs_mean = float(np.mean(v))
    runs = {"n": int(v.size), "mean_over_vd": runs_mean / v_d,
            "cov": float(np.std(v, ddof=1) / runs_mean), "lowest_over_vd": float(v.min()) / v_d}
    kde_law = GridLaw.tabulate(Empirical(v / runs_mean, smooth="kde"), float(v.max()) / runs_mean
                               + 0.3)
    kde = TabulatedX(kde_law, "runs_kde", tail_cut=float(v.min()) / runs_mean)
    out: dict[str, Any] = {"name": want, "kde": kde, "pop": None}
    if want == "surrogate":
        from flutterrisk.surrogates.artifact import load_surrogate
        from flutterrisk.surrogates.population import population_from_deck

        if not folder.exists():
            raise InputError(f"fleet.x_population = 'surrogate' but surrogate.artifact "
                             f"{str(folder)!r} does not exist")
        art = load_surrogate(folder)
        v_max = art.card.get("v_max") or ds.attrs.get("v_max")
        v_max_source = "the analysed top speed (card or store v_max)"
        if v_max is None or not math.isfinite(float(v_max)):
            # a deck without a matched-point range: the table's top at twice the highest
            # run (its mass above, p_no_crossing, flutters far beyond any POF)
            v_max = 2.0 * float(v.max())
            v_max_source = "twice the highest run (the deck states no analysed top speed)"
        prog.say(f"  surrogate population: {f['population_size']} structural variants")
        pop = population_from_deck(art, str(cfg.path("model", "deck")), str(_side_file(cfg)),
                                   json.loads(str(ds.attrs.get("field_settings", "{}"))),
                                   f["population_size"], np.random.default_rng(seed),
                                   v_max=float(v_max))
        cut = float(v.min()) / pop.scale
        out.update(pop=pop, law=pop.law, xpop=TabulatedX(pop.law, "surrogate", tail_cut=cut))
        out["summary"] = {"name": want, **pop.to_dict(v_d), "v_max_source": v_max_source,
                          "seed": seed,
                          "u_lowest_run": cut, "runs": runs,
                          "description": "the shipped surrogate's predictive population "
                                         "over the deck's random structure (no flutter "
                                         "solve), normalised to its mean"}
    elif want == "runs_kde":
        out.update(law=kde_law, xpop=kde)
        out["summary"] = {"name": want, "runs": runs, "u_lowest_run": kde.tail_cut,
                          "description": "Gaussian KDE of the runs / their mean"}
    else:
        cov = float(vt["flutter_speed"]["cov"] if f["cov_x"] == "virtual_tests" else f["cov_x"])
        out.update(law=GridLaw.tabulate(Normal(1.0, cov), 1.0 + 40 * cov), xpop=NormalX(cov))
        out["summary"] = {"name": want, "cov": cov, "runs": runs,
                          "description": "METHOD.md sec. 4: X | Y ~ N(Y, (COV Y)^2)"}
    return out


def _case_dict(cfg: JobConfig, case: Any, seed: int) -> dict[str, Any]:
    """The design case as a :func:`~flutterrisk.bayes.fleet_case.run_fleet_case` config."""
    f = cfg["fleet"]
    return {"name": cfg["job"]["name"], "seed": seed,
            "prior": {"y_mean": case.y_mean, "y_std": case.y_std, "cov_x": case.cov_x,
                      "margin": case.margin},
            "measurement_error": f["measurement_error"], "tests": f["tests"],
            "bayes": dict(cfg["fleet.bayes"])}


def _population_error(popd: dict[str, Any], laws: dict[str, tuple[np.ndarray, np.ndarray]],
                      margin: float) -> dict[str, Any]:
    """The population's Monte Carlo error over its structural variants, of the POF over
    each ``Y`` law (name: nodes and log weights); None per law without a surrogate
    population."""
    from flutterrisk.bayes.grid import log_cell_pof
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.reliability.tails import mean_resolution
    from flutterrisk.surrogates.population import member_log_contributions

    pop = popd["pop"]
    out: dict[str, Any] = dict.fromkeys(laws)
    if pop is None:
        return out
    lh = np.stack([log_cell_pof(pop.law, y, lw, FLAPS_RETRACTED, margin)
                   for y, lw in laws.values()])
    c = member_log_contributions(pop, lh)
    if c is None:
        return out
    for name, ci in zip(laws, c, strict=True):
        r = mean_resolution(ci)
        out[name] = {"mean": r["mean"], "mcse": r["mcse"], "rel_mcse": r["rel_mcse"],
                     "pareto_k": r["pareto_k"], "resolved": r["resolved"],
                     "n_structures": pop.n,
                     "note": "mean and error of the POF over the population's structural "
                             "variants (independent draws of the random structure), Y's "
                             "law held fixed"}
    return out


def _mc_band(case: Any, cfg: JobConfig, seed: int) -> dict[str, Any]:
    from flutterrisk.reliability.flight_tests import band, simulate_flight_tests

    f = cfg["fleet"]
    reps: dict[str, dict[str, list[float]]] = {}
    for ss in np.random.SeedSequence(seed).spawn(f["replicates"]):
        pop = simulate_flight_tests(case, f["fleets"], f["aircraft"], np.random.default_rng(ss),
                                    measurement_error=f["measurement_error"])
        for stage, row in pop.summary().items():
            for q, v in row.items():
                if q != "resolution":  # the floats; resolution is per population
                    reps.setdefault(stage, {}).setdefault(q, []).append(float(v))
    return {stage: {q: band(v) for q, v in row.items()} for stage, row in reps.items()}


#: most aircraft whose X gets a panel of the rank plot (ArviZ draws one panel per scalar
#: and refuses more than 40; a dozen is what a reader can look at)
RANK_PLOT_AIRCRAFT = 8


def _rank_aircraft(post: Any) -> tuple[list[Any] | None, int]:
    """The tested fleet's aircraft whose ``x`` the rank plot draws, and how many it has.

    None (draw every one) up to :data:`RANK_PLOT_AIRCRAFT` aircraft; else that many
    with the highest rank-normalised r_hat, the worst mixed, in aircraft order.
    """
    if "x" not in post:
        return None, 0
    x = post["x"].sel(fleet="tested") if "fleet" in post["x"].dims else post["x"]
    n = int(x.sizes.get("aircraft", 1))
    if n <= RANK_PLOT_AIRCRAFT:
        return None, n
    import arviz as az

    rhat = np.asarray(az.rhat(x.to_dataset(name="x"))["x"].values, dtype=float)
    worst = np.argsort(-np.nan_to_num(rhat, nan=np.inf), kind="stable")[:RANK_PLOT_AIRCRAFT]
    labels = x["aircraft"].values
    return [labels[i].item() for i in sorted(worst)], n


def _grid_of(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any], popd: dict[str, Any],
             seed: int) -> dict[str, Any]:
    """The fleet stage's quadrature: the grid posterior of the tested fleet's ``Y`` over
    the job's X population, its POFs (``run_fleet_case`` method grid) and the
    :class:`~flutterrisk.bayes.grid.GridPosterior` itself (for the life stage)."""
    from flutterrisk.bayes.fleet_case import run_fleet_case

    if "grid" not in popd:  # once per job: the fleet and the life stage share it
        case = _fleet_case(cfg, model, vt)
        fc = _case_dict(cfg, case, seed)
        xp = None if popd["name"] == "normal" else popd["xpop"]
        keep: dict[str, Any] = {}
        res = run_fleet_case(fc, method="grid", x_population=xp, keep_grid=keep)
        popd["grid"] = {"case": case, "fc": fc, "result": res, "posterior": keep["grid"]}
    return dict(popd["grid"])


def _stage_fleet(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any], popd: dict[str, Any],
                 out: Path, figs: list[Figure], seed: int, prog: _Progress) -> dict[str, Any]:
    import arviz as az

    from flutterrisk.bayes import compat
    from flutterrisk.bayes.fleet_case import run_fleet_case
    from flutterrisk.bayes.grid import prior_pof_quadrature
    from flutterrisk.life.systemic import YLaw
    from flutterrisk.reliability.flight_tests import simulate_flight_tests

    f = cfg["fleet"]
    gd = _grid_of(cfg, model, vt, popd, seed)
    case, fc, grid, gp = gd["case"], gd["fc"], gd["result"], gd["posterior"]
    pop = simulate_flight_tests(case, f["fleets"], f["aircraft"], rng=seed,
                                measurement_error=f["measurement_error"])
    mc = pop.summary()
    mc_band = _mc_band(case, cfg, seed + 1)
    # the population's error over its structural variants, prior and posterior
    yl = YLaw.normal(case.y_mean, case.y_std)
    sup = gp.density > 1e-18 * gp.density.max()
    dy = float(gp.y[1] - gp.y[0])
    err = _population_error(popd, {"prior": (yl.y, np.log(yl.density * yl.dy)),
                                   "posterior": (gp.y[sup] * gp.factor,
                                                 np.log(gp.density[sup] * dy))}, case.margin)
    # the runs' KDE: a labelled comparison, never the headline
    kde = popd["kde"]
    kgp = run_fleet_case(fc, method="grid", x_population=kde) if popd["name"] != "runs_kde" \
        else grid
    comparison = {"runs_kde": {
        "prior_pof": prior_pof_quadrature(case.y_mean, case.y_std, kde).value
        if popd["name"] != "runs_kde" else grid["prior_pof"][HEADLINE_AIRSPEED],
        "posterior_pof_mean": kgp["posterior"][f"pof_{HEADLINE_AIRSPEED}"]["mean"],
        "note": "Gaussian KDE of the runs / their mean as X | Y: its tail below the lowest "
                "run is the kernel's, not data (comparison only)"}}
    prog.say("  PyMC fleet model (NUTS)")
    nc = out / "fleet_posterior.nc"
    bayes = run_fleet_case(fc, method="bayes", netcdf=nc)
    idata = az.from_netcdf(str(nc))
    post = idata.posterior
    names = [v for v in ("y", "y_certified", "x", "pof_flaps_retracted", "pof_flaps_extended")
             if v in post]
    summ: Any = compat.summary(idata, names)  # a DataFrame
    diag_rows = [{"variable": str(idx), **{c: float(summ.loc[idx, c]) for c in
                  ("mean", "sd", "r_hat", "ess_bulk", "ess_tail") if c in summ.columns}}
                 for idx in summ.index]
    plt = _plt()
    from scipy import stats

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    ys = np.sort(np.asarray(post["y"].sel(fleet="tested").values).ravel())
    yc = np.sort(np.asarray(post["y_certified"].sel(fleet="tested").values).ravel()) \
        if "y_certified" in post else None
    lo = min(ys[0], case.y_mean - 4 * case.y_std)
    hi = max(ys[-1], case.y_mean + 4 * case.y_std)
    g = np.linspace(lo, hi, 400)
    a1.plot(g, stats.norm.cdf(g, case.y_mean, case.y_std), "b--", label="prior of Y")
    a1.step(ys, np.arange(1, ys.size + 1) / ys.size, where="post", color="r",
            label="posterior of Y (PyMC)")
    gp = grid["posterior"]["y"]
    a1.plot([gp["ci_low"], gp["median"], gp["ci_high"]], [0.05, 0.5, 0.95], "ko", mfc="none",
            label=f"grid posterior ({grid['posterior']['pof_flaps_retracted']['x_population']}"
                  " X) 5/50/95 %")
    if yc is not None and bayes.get("certified_design_factor", 1.0) != 1.0:
        a1.step(yc, np.arange(1, yc.size + 1) / yc.size, where="post", color="m",
                label="certified design")
    for t in f["tests"]:
        val = t.get("measured", t.get("no_flutter_up_to"))
        a1.axvline(val, color="g", lw=0.8, ls=":")
    a1.set_xlabel(f"Y (units of {case.margin:g} V_D)")
    a1.set_ylabel("CDF")
    a1.set_title("tested fleet: prior vs posterior", fontsize=10)
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    for data, lab in ((pop.prior, "analysis only (prior)"),
                      (pop.posterior, "flight tested (posterior)")):
        xs = np.sort(np.ravel(data))
        a2.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post", label=lab)
    a2.axvline(1.0, color="k", ls="--", lw=0.8)
    a2.set_xlabel(f"X = V_f / ({case.margin:g} V_D)")
    a2.set_ylabel("CDF")
    a2.set_yscale("log")
    a2.set_ylim(1.0 / pop.prior.size, 1.0)
    a2.set_title(f"Monte Carlo population, {f['fleets']} x {f['aircraft']}", fontsize=10)
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3, which="both")
    figs.append(Figure(_save(fig, out, "fleet_cdfs.png"), "Prior versus posterior",
                       "Left: the tested fleet's systemic ratio Y before and after its flight "
                       "tests (dotted: the measured values), the PyMC model (Normal X) "
                       "against the grid posterior of the headline's X population. Right: "
                       "the Monte Carlo population of all fleets before and after the "
                       "certification flight tests (METHOD.md sec. 5, Normal X).", "fleet"))
    tv = [v for v in ("y", "x") if v in post]  # the free variables (POFs derive from them)
    fig = compat.trace_figure(idata, tv, figsize=(10, 2.4 * len(tv)))
    figs.append(Figure(_save(fig, out, "bayes_trace.png"),
                       "ArviZ trace", "Posterior density per chain and trace of the tested "
                       "fleet's Y and of its tested aircraft's X.", "diagnostics"))
    shown, n_x = _rank_aircraft(post)
    coords = {"fleet": ["tested"]} if "fleet" in post["y"].dims else {}
    note = ""
    if shown is not None:
        coords["aircraft"] = shown
        note = (f" X is drawn for the {len(shown)} of the tested fleet's {n_x} aircraft with "
                f"the highest r_hat (aircraft {', '.join(str(a) for a in shown)}); the "
                f"diagnostics table lists every one.")
    n_panels = 1 + (n_x if shown is None else len(shown))
    fig = compat.rank_figure(idata, tv, figsize=(10, 2.6 * min(n_panels, 4)),
                             coords=coords)
    figs.append(Figure(_save(fig, out, "bayes_rank.png"), "ArviZ rank plot",
                       compat.RANK_PLOT_TEXT + note, "diagnostics"))
    return {
        "headline": _fleet_headline(grid, bayes, mc, err, popd),
        "x_population": popd["summary"],
        "comparison": comparison,
        "design_case": {"y_mean": case.y_mean, "y_std": case.y_std, "cov_x": case.cov_x,
                        "y_scaling": f["y_scaling"], "certification_margin": case.margin,
                        "cov_x_source": "virtual_tests" if f["cov_x"] == "virtual_tests"
                        else "config", "description": case.description},
        "tests": f["tests"],
        "monte_carlo": {"fleets": f["fleets"], "aircraft": f["aircraft"], "seed": seed,
                        **mc, "tests_per_fleet": float(pop.n_tests.mean()),
                        "redesigned_fraction": float((pop.n_redesigns > 0).mean()),
                        "replicates": f["replicates"], "bands": mc_band},
        "grid": {"prior_pof": grid["prior_pof"], "prior_pof_method": grid["prior_pof_method"],
                 "posterior": grid["posterior"]},
        "bayes": {k: bayes[k] for k in ("prior_pof", "prior_pof_method", "posterior",
                                         "diagnostics", "sampler",
                                         "sampling_seconds", "certified_design_factor")
                  if k in bayes},
        "diagnostics_table": diag_rows,
        "posterior_netcdf": str(nc),
    }


#: the airspeed case of the headline (the design's flaps-retracted life, [E7])
HEADLINE_AIRSPEED = "flaps_retracted"


def _fleet_headline(grid: dict[str, Any], bayes: dict[str, Any], mc: dict[str, Any],
                    err: dict[str, Any] | None = None, popd: dict[str, Any] | None = None
                    ) -> dict[str, Any]:
    """``fleet.headline`` of summary.json (issue 22).

    ``prior_pof``: the untested fleet's POF by quadrature over the job's X population.
    ``posterior_pof``: the tested fleet's posterior mean POF by quadrature over the grid
    posterior of ``Y`` (the fixed-hyperparameter model the job states). Its ``mcse`` and
    ``pareto_k``: with the surrogate population, its Monte Carlo error over the
    population's structural variants (``population_error``; the quadrature over ``Y``
    and ``U`` is exact to its grid); with METHOD.md's Normal, 0 and None (exact), or,
    with learned hyperparameters, the Rao-Blackwellised PyMC draws. ``far_tail``: the
    share of each POF from ``U`` below the lowest run, which rests on the surrogate's
    noise model rather than on runs. ``posterior_pof_draws``: the PyMC model's draws, a
    cross-check (``model`` says which X it has: METHOD.md's Normal, so with another
    population it is a different model, compared with its own exact grid by ``z_mcse``).
    The Monte Carlo of METHOD.md sec. 5 only as a flagged cross-check (``resolved``).
    """
    k = HEADLINE_AIRSPEED
    p = bayes["posterior"][f"pof_{k}"]
    ci = bayes["posterior"].get("ci", 0.90)
    g = grid["posterior"][f"pof_{k}"]
    xname = g.get("x_population", "normal")
    draws = {q: p.get(q) for q in ("mean", "mcse", "pareto_k", "rel_mcse", "reliable",
                                   "median", "ci_low", "ci_high", "method", "z_mcse",
                                   "exact_grid")}
    draws["model"] = ("PyMC, X | Y Normal with the runs' COV (METHOD.md sec. 4)"
                      + ("" if xname == "normal" else
                         f": not the headline's model ({xname} X population); z_mcse is "
                         "against its own exact grid"))
    perr = (err or {}).get("posterior")
    if xname != "normal" or p.get("exact_grid") is not None:
        post = {"mean": g["mean"], "mcse": perr["mcse"] if perr else 0.0,
                "pareto_k": perr["pareto_k"] if perr else None, "median": g["median"],
                "ci_low": g["ci_low"], "ci_high": g["ci_high"], "method": g["method"],
                "reliable": bool(perr["resolved"]) if perr else True, "ci": ci}
        if perr:
            post["mcse_source"] = ("the population's structural variants (Monte Carlo "
                                   "over the random structure); the quadrature is exact")
    else:
        post = {**{q: draws[q] for q in ("mean", "mcse", "pareto_k", "median", "ci_low",
                                         "ci_high", "method", "reliable")}, "ci": ci}
    cross = {}
    for st in ("analysis_only", "flight_tested"):
        r = mc[st]["resolution"][f"pof_{k}"]
        cross[st] = {"value": mc[st][f"pof_{k}"], "resolved": r["resolved"],
                     "pareto_k": r["pareto_k"], "rel_mcse": r["rel_mcse"],
                     "model": "METHOD.md sec. 5 Monte Carlo, X | Y Normal"}
    out: dict[str, Any] = {
        "airspeed": k,
        "x_population": xname,
        "prior_pof": {"value": grid["prior_pof"][k], "method": grid["prior_pof_method"]},
        "posterior_pof": post,
        "posterior_pof_draws": draws,
        "monte_carlo_cross_check": cross,
    }
    if err is not None:
        out["population_error"] = err
    if "far_tail_fraction" in g:
        cut = (popd or {}).get("summary", {}).get("u_lowest_run")
        out["far_tail"] = {
            "u_lowest_run": cut, "prior_fraction": g["prior_far_tail_fraction"],
            "posterior_fraction": g["far_tail_fraction"],
            "note": "share of the POF from U below the lowest run: it rests on the "
                    "surrogate's noise model (its predictive tails), not on runs"}
    return out


def _stage_tested_aircraft(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any],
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
    v_d = model["v_dive"]
    unit = str(model["units"].get("velocity", "deck units"))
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


def _life(cfg_life: Any, law: Any, n: int, seed: int, imp: Any, res_model: Any = None
          ) -> dict[str, float]:
    """One life run with ``X`` of ``law`` (drawn from its low-speed proposal) and the
    residual model ``res_model`` (None: the rule of mixtures)."""
    from flutterrisk.life.systemic import simulate_folded

    p, se, ds = simulate_folded(cfg_life, law, n, seed, imp, residual=res_model)
    return {"pof": p, "pof_se": se, "damages_per_life": float(ds.damages.sum()),
            "repairs_per_life": float(ds.repairs.sum()),
            "time_below_margin": float(ds.time_below), "p_below_margin": float(ds.p_below)}


def _no_damage() -> tuple[Any, ...]:
    from flutterrisk.life.model import DamageType

    return (DamageType("none", 0.0, 1.0, 1.0),)


# ----------------------------------------------------------------- damage model (issue 23)
def _damage_surrogate_folder(cfg: JobConfig, model: dict[str, Any]) -> Path | None:
    """``life.damage_model``: the damage surrogate folder to use (None: rule of mixtures).

    ``"auto"``: a folder with a damage surrogate card (``kind = "damage_ratio"``) of the
    job's deck (``deck_sha256``) next to ``surrogate.artifact`` or in the repository's
    ``surrogates/``; ``"rule_of_mixtures"``: None; else the named folder (relative to
    the config file), which must be a damage surrogate of this deck.
    """
    from flutterrisk.life.damage_effect import DAMAGE_SURROGATE_KIND
    from flutterrisk.surrogates.artifact import read_card

    v = str(cfg["life"]["damage_model"])
    if v == "rule_of_mixtures":
        return None
    if v != "auto":
        p = Path(v)
        if not p.is_absolute():
            p = (cfg.source.parent if cfg.source else Path.cwd()) / p
        card = read_card(p)
        if card.get("kind") != DAMAGE_SURROGATE_KIND:
            raise InputError(f"life.damage_model {v!r} is not a damage surrogate (card kind "
                             f"{card.get('kind')!r})")
        if card.get("deck_sha256") != model["deck_sha256"]:
            raise InputError(f"life.damage_model {v!r} was trained on another deck")
        return p
    roots = [cfg.path("surrogate", "artifact").parent,
             Path(__file__).resolve().parents[3] / "surrogates"]
    for root in roots:
        if not root.is_dir():
            continue
        for cf in sorted(root.glob("*/card.json")):
            try:
                card = json.loads(cf.read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            if (card.get("kind") == DAMAGE_SURROGATE_KIND
                    and card.get("deck_sha256") == model["deck_sha256"]):
                return cf.parent
    return None


def _life_damage_model(cfg: JobConfig, model: dict[str, Any], base: Any,
                       prog: _Progress) -> tuple[Any, Any, dict[str, Any]]:
    """The life stages' residual flutter-speed model, its life config and the
    ``life.damage_effect`` summary.

    Default: the deck's damage surrogate (:func:`_damage_surrogate_folder`) tabulated
    for the life configuration, the damage zones side by side by area and the skin
    area their total; otherwise the rule-of-mixtures model, labelled an assumption.
    ``hole_150mm``: one 150 mm hole placed as ``flutterrisk sample --damage size=150mm``
    places it (uniformly over the fin box skins' elements; the rule-of-mixtures model:
    uniformly over its span), as that model predicts it.
    """
    from flutterrisk.life.damage_effect import (
        damage_residual_model,
        damage_skin_area,
        life_coordinates,
        load_damage_surrogate,
        placed_damage_effect,
    )
    from flutterrisk.life.model import RuleOfMixturesModel

    rom = RuleOfMixturesModel()
    folder = _damage_surrogate_folder(cfg, model)
    if folder is None:
        x = (np.arange(320) + 0.5) / 320
        info = {"source": "rule_of_mixtures",
                "assumption": "ASSUMPTION: the rule-of-mixtures residual model "
                              f"(sensitivity {rom.sensitivity}), not the virtual tests"
                              + ("" if cfg["life"]["damage_model"] == "rule_of_mixtures"
                                 else " (no damage surrogate of this deck)"),
                "hole_150mm": placed_damage_effect(rom, base, x, np.full(x.size, 0.5)),
                "skin_area_m2": base.skin_area}
        return rom, base, info
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.uncertainty.damage import LEGACY_ZONE, read_damage_zones

    art, frames = load_damage_surrogate(folder)
    unit = float(art.card.get("length_unit_m", 1.0))
    base = replace(base, skin_area=damage_skin_area(frames, unit))
    tab = damage_residual_model(art, frames, base, combine=cfg["life"]["combine"],
                                damping_growth=rom.damping_growth,
                                damping_sensitivity=rom.damping_sensitivity)
    side = json.loads(_side_file(cfg).read_text(encoding="utf-8"))
    zones = read_damage_zones(side, read_deck(cfg.path("model", "deck")))
    zone = LEGACY_ZONE if LEGACY_ZONE in zones else next(iter(zones))
    x, y = life_coordinates(frames, zone, np.asarray(zones[zone].centroids))
    prog.say(f"  damage model: surrogate {folder.name} (table interpolation error "
             f"{tab.interpolation_error:.1e})")
    info = {"source": f"surrogate:{folder.name}", "assumption": None,
            "hole_150mm": {**placed_damage_effect(tab, base, x, y), "zone": zone},
            "skin_area_m2": base.skin_area, "combine": tab.combine,
            "zones": [f.name for f in frames],
            "interpolation_error": tab.interpolation_error,
            "surrogate_metrics": {k: art.card["metrics"].get(k)
                                  for k in ("q2", "rmse_pct", "noise_sd_pct")},
            "damping": {"growth": rom.damping_growth,
                        "sensitivity": rom.damping_sensitivity,
                        "note": "ASSUMPTION: the rule-of-mixtures model's damping growth, "
                                "as in the undamaged lives"},
            "_artifact": art, "_frames": frames, "_zones": zones}
    return tab, base, info


def _public(info: dict[str, Any]) -> dict[str, Any]:
    """The summary part of a damage-model info (no objects)."""
    return {k: v for k, v in info.items() if not k.startswith("_")}


def _extra_margin(cfg: JobConfig, base: Any, res_model: Any, imp: Any, seed: int
                  ) -> dict[str, Any] | None:
    """``margins.extra_margin_for_damage`` by bisection (None when switched off)."""
    from flutterrisk.life.damage_effect import extra_margin_for_damage

    mg = cfg["margins"]
    if not mg["extra_margin"]:
        return None
    return extra_margin_for_damage(base, res_model, mg["lives"], seed, imp,
                                   certification_margin=mg["certification_margin"])


def _resolve_heaviest(cfg: JobConfig, base: Any, res_model: Any, info: dict[str, Any],
                      imp: Any, seed: int, prog: _Progress) -> dict[str, Any] | None:
    """The top ``life.resolve_top`` lives of the damaged life POF re-solved directly.

    Each life's damages, all present and unrepaired, on the nominal structure, against
    the surrogate table's ratio for the same damages; "within error" when the
    difference is within 2 sqrt(n) times the surrogate's held-out RMSE per damage plus
    its white-noise SD (the structural scatter it does not model).
    """
    from flutterrisk.life.damage_effect import (
        all_damages_ratio,
        heaviest_lives,
        resolve_on_chain,
    )
    from flutterrisk.virtual_tests.tail import TailEvaluator

    top = int(cfg["life"]["resolve_top"])
    if top == 0 or "_artifact" not in info:
        return None
    art, frames, zones = info["_artifact"], info["_frames"], info["_zones"]
    h = heaviest_lives(base, res_model, cfg["life"]["lives"], seed, imp, top=top)
    prog.say(f"  re-solving the {len(h['lives'])} heaviest lives on the direct chain")
    ev = TailEvaluator(cfg.path("model", "deck"), damage="none", side_file=_side_file(cfg))
    direct = resolve_on_chain(h["lives"], ev, frames, zones,
                              float(art.card.get("length_unit_m", 1.0)))
    rm = float(art.card["metrics"].get("rmse_pct", 0.0)) / 100.0
    ns = float(art.card.get("noise_sd", 0.0))
    rows = []
    for life, d in zip(h["lives"], direct, strict=True):
        r_s = all_damages_ratio(res_model, base, life["damages"])
        tol = 2.0 * math.sqrt(max(len(life["damages"]), 1)) * (rm + ns)
        rows.append({"index": life["index"], "share_of_pof": life["share"],
                     "n_damages": len(life["damages"]), "v0": life["v0"],
                     "ratio_surrogate": r_s, "ratio_direct": d["ratio_direct"],
                     "difference": d["ratio_direct"] - r_s, "tolerance": tol,
                     "within_error": bool(abs(d["ratio_direct"] - r_s) <= tol),
                     "status": d["status"]})
    return {"pof": h["pof"], "lives": rows,
            "n_within_error": int(sum(r["within_error"] for r in rows)),
            "share_of_pof": float(sum(r["share_of_pof"] for r in rows))}


def _damage_effect_fig(info: dict[str, Any], out: Path, figs: list[Figure]) -> None:
    """The report's damage-effect figure (direct paired runs against the surrogate)."""
    from flutterrisk.life.figures import damage_effect_figure

    art = info.get("_artifact")
    if art is None or not art.card.get("binned"):
        return
    fig = damage_effect_figure(art.card["binned"], title=f"{info['source']}: paired runs "
                               "of the damage campaign against the surrogate")
    figs.append(Figure(_save(fig, out, "damage_effect.png"), "Damage effect: virtual tests "
                       "against the damage surrogate", "V_damaged / V_undamaged of the "
                       "paired damage campaign (same structural variant solved with and "
                       "without one unrepaired damage), by damage zone and size: mean and "
                       "range of the direct chain, and the surrogate's mean on the same "
                       "damages (the life stages' residual model; in-sample: it was fitted "
                       "on 500 of these pairs, its held-out Q^2 and worst-drop figures are "
                       "on its card and in docs/results/damage_campaign).", "life"))


def _damage_types(model: dict[str, Any]) -> tuple[Any, ...] | None:
    """The life stages' damage choice, in one place: None (LifeConfig's default, METHOD.md
    sec. 7 damage types) or no damage when the side file has no damage zone."""
    return None if model.get("damage_zone", True) else _no_damage()


def _life_base(cfg: JobConfig, model: dict[str, Any], margin: float, inspections: Any = None
               ) -> Any:
    from flutterrisk.life.simulate import LifeConfig

    lc = cfg["life"]
    kw: dict[str, Any] = {"life_hours": lc["life_hours"], "margin": margin}
    if inspections is not None:
        kw["inspections"] = inspections
    dt = _damage_types(model)
    if dt is not None:
        kw["damage_types"] = dt
    return LifeConfig(**kw)


def _stage_life(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any], popd: dict[str, Any],
                out: Path, figs: list[Figure], seed: int, prog: _Progress) -> dict[str, Any]:
    from flutterrisk.life.model import INSTRUMENTAL_POD, Inspection, visual_inspection
    from flutterrisk.life.simulate import ImportanceSampling
    from flutterrisk.life.systemic import YLaw, life_pof_over_y, product_law

    lc = cfg["life"]
    gd = _grid_of(cfg, model, vt, popd, stage_seed(cfg["job"]["seed"], "fleet"))
    case, gp = gd["case"], gd["posterior"]
    m_c = case.margin
    u = popd["law"]
    visual = visual_inspection(2.0)
    iv = lc["instrumental_interval"]
    insp = (visual,) if iv == 0 else (visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                         interval=iv))
    base = _life_base(cfg, model, m_c, insp)
    res, info = None, None
    if _damage_types(model) is not None:
        prog.say("  no damage zone in the side file: lives without damage")
    else:
        res, base, info = _life_damage_model(cfg, model, base, prog)
    undamaged_cfg = replace(base, damage_types=_no_damage())
    imp = ImportanceSampling(lc["rate_factor"], lc["size_factor"])
    n = lc["lives"]
    laws = {"prior": YLaw.normal(case.y_mean, case.y_std),
            "posterior": YLaw(gp.y * gp.factor, gp.density,
                              f"grid posterior of the tested fleet ({popd['name']} X)")}
    ss = np.random.SeedSequence(seed).spawn(4)
    head: dict[str, dict[str, Any]] = {"with_damage": {}, "without_damage": {}}
    for k, (which, yl) in enumerate(laws.items()):
        prog.say(f"  life over the {which} of Y")
        nd = life_pof_over_y(undamaged_cfg, yl, u, n, ss[2 * k + 1], None, undamaged=True)
        # no damage zone: the lives "with damage" are these
        d = (life_pof_over_y(base, yl, u, n, ss[2 * k], imp, n_quantile=max(n // 4, 100),
                             residual=res)
             if _damage_types(model) is None else nd)
        head["with_damage"][which] = d.to_dict()
        head["without_damage"][which] = nd.to_dict()
    post_law = product_law(laws["posterior"], u)
    rows = [{"programme": "visual only", "instrumental_interval_fh": None,
             **_life(replace(base, inspections=(visual,)), post_law, n, seed + 1, imp, res)}]
    for k, t in enumerate(prog.bar(lc["inspection_intervals"], "life: inspection intervals")):
        c = replace(base, inspections=(visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                          interval=t)))
        rows.append({"programme": "visual + instrumental", "instrumental_interval_fh": t,
                     **_life(c, post_law, n, seed + 2 + k, imp, res)})
    dpost, upost = head["with_damage"]["posterior"], head["without_damage"]["posterior"]
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.3))
    per = [r for r in rows if r["instrumental_interval_fh"] is not None]
    p = np.array([r["pof"] for r in per])
    se = np.array([r["pof_se"] for r in per])
    ax.errorbar([r["instrumental_interval_fh"] for r in per], p,
                yerr=np.vstack([np.minimum(2 * se, 0.9 * p), 2 * se]), fmt="b-o", capsize=3,
                label="visual + instrumental (+-2 SE)")
    ax.axhline(rows[0]["pof"], color="r", ls="--", label="visual only")
    ax.axhline(upost["mean"], color="k", ls=":", label="no damage")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("instrumental inspection interval (flight hours)")
    ax.set_ylabel("life POF (flaps retracted)")
    ax.set_title("Life POF vs inspection interval, tested fleet (posterior of Y)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    if info is not None:
        _damage_effect_fig(info, out, figs)
    figs.append(Figure(_save(fig, out, "life_inspection.png"), "Life POF versus inspection "
                       "interval", "Formulation 2 (METHOD.md sec. 8): random lives with "
                       "holes and delaminations, pre-flight visual inspections and an "
                       "instrumental inspection every interval, repair; each life's initial "
                       f"flutter speed m Y U (m = {m_c:g}, Y from the tested fleet's grid "
                       f"posterior, U the {popd['name']} population); conditional estimator "
                       "with importance sampling (+-2 standard errors).", "life"))

    def pick(r: dict[str, Any]) -> dict[str, Any]:
        return {q: r[q] for q in ("mean", "mcse", "pareto_k", "median", "ci_low", "ci_high",
                                  "method", "resolved", "quadrature", "z_mcse", "y_quantiles",
                                  "quantile_mcse", "quantiles_resolved")}

    return {"margin": m_c, "lives": n, "life_hours": lc["life_hours"], "seed": seed,
            "instrumental_interval_fh": iv or None,
            "importance": {"rate_factor": lc["rate_factor"], "size_factor": lc["size_factor"],
                           "flutter_speed": "defensive mixture of X's law and its tilts "
                                            "towards failing speeds (life/systemic.py)"},
            "x_distribution": f"X = Y U: U the {popd['name']} population, Y its prior "
                              "or the tested fleet's grid posterior (V0 = m Y U)",
            "damage": ("none: the side file has no damage zone" if info is None else
                       f"METHOD.md sec. 7 damage types, residual model {info['source']}"),
            "headline": {"with_damage": {"prior": pick(head["with_damage"]["prior"]),
                                         "posterior": pick(dpost)},
                         "without_damage": {"prior": pick(head["without_damage"]["prior"]),
                                            "posterior": pick(upost)},
                         "x_population": popd["name"]},
            "details": head,
            "damaged": {"pof": dpost["mean"], "pof_se": dpost["mcse"], **(dpost["stats"] or {})},
            "undamaged": {"pof": upost["mean"], "pof_se": upost["mcse"],
                          **(upost["stats"] or {})},
            "inspection": rows,
            "damage_effect": None if info is None else _public(info),
            # the heaviest lives of the tested fleet's damaged life POF (X = Y U, Y its
            # posterior), re-solved on the direct chain
            "heaviest_lives": (None if info is None else _resolve_heaviest(
                cfg, replace(base, flutter_speed=post_law), res, info, imp, seed, prog))}


def _stage_margins(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any],
                   popd: dict[str, Any], out: Path, figs: list[Figure], seed: int,
                   prog: _Progress) -> dict[str, Any]:
    from flutterrisk.bayes.grid import prior_pof_quadrature
    from flutterrisk.life.simulate import ImportanceSampling
    from flutterrisk.life.systemic import YLaw, no_damage_quadrature, product_law
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED

    mg, lc, f = cfg["margins"], cfg["life"], cfg["fleet"]
    u, xpop = popd["law"], popd["xpop"]
    imp = ImportanceSampling(lc["rate_factor"], lc["size_factor"])
    rows = []
    base0 = _life_base(cfg, model, 1.0)
    res, info = None, None
    if _damage_types(model) is None:
        res, base0, info = _life_damage_model(cfg, model, base0, prog)
    for k, m in enumerate(prog.bar(mg["values"], "margins")):
        case = _fleet_case(cfg, model, vt, m)
        law = product_law(YLaw.normal(case.y_mean, case.y_std), u)
        base = replace(base0, margin=case.margin)
        d = _life(base, law, mg["lives"], seed + k, imp, res)
        # single N x M populations scatter by orders of magnitude: the replicate band
        b = _mc_band(case, cfg, seed + 1000 + k)
        ba, bf = b["analysis_only"]["pof_flaps_retracted"], b["flight_tested"][
            "pof_flaps_retracted"]
        rows.append({"margin": m, "y_prior": [case.y_mean, case.y_std],
                     "pof_fleet_prior_quadrature": prior_pof_quadrature(
                         case.y_mean, case.y_std, xpop, FLAPS_RETRACTED, case.margin).value,
                     "pof_e9_y1": float(np.exp(xpop.log_pof(np.array([1.0]), FLAPS_RETRACTED,
                                                            m))[0]),
                     "pof_life_undamaged": no_damage_quadrature(law, case.margin,
                                                                FLAPS_RETRACTED),
                     "pof_life_damaged": d["pof"], "pof_life_damaged_se": d["pof_se"],
                     "pof_fleet_analysis_only": ba["q50"],
                     "pof_fleet_analysis_only_band": [ba["q05"], ba["q95"]],
                     "pof_fleet_flight_tested": bf["q50"],
                     "pof_fleet_flight_tested_band": [bf["q05"], bf["q95"]]})
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    ms = [r["margin"] for r in rows]
    tiny = 1e-300

    def line(key: str, style: str, label: str) -> None:
        ax.semilogy(ms, [max(r[key], tiny) for r in rows], style, label=label)

    line("pof_fleet_prior_quadrature", "b-o", "fleet, prior of Y ([E10] quadrature)")
    line("pof_life_undamaged", "g--", "life, no damage, prior of Y (quadrature)")
    p = np.array([r["pof_life_damaged"] for r in rows])
    se = np.array([r["pof_life_damaged_se"] for r in rows])
    ax.errorbar(ms, np.maximum(p, tiny), yerr=np.vstack([np.minimum(2 * se, 0.9 * p), 2 * se]),
                fmt="r-s", capsize=3, label="life with damage, inspections, repair, prior of Y "
                                            "(+-2 SE)")
    line("pof_e9_y1", "k:", "comparison: [E9] at Y = 1 (no systemic error)")
    for key, style, color, label in (
            ("pof_fleet_analysis_only", ":^", "c", "fleet MC (Normal X), analysis only"),
            ("pof_fleet_flight_tested", "-.v", "m", "fleet MC (Normal X), after flight tests")):
        line(key, style, f"{label}: median, 5-95 % band")
        ax.lines[-1].set_color(color)
        ax.fill_between(ms, [max(r[key + "_band"][0], tiny) for r in rows],
                        [max(r[key + "_band"][1], tiny) for r in rows], color=color, alpha=0.12)
    m_d = model["design_margin"]
    inside = ms[0] <= m_d <= ms[-1]
    if inside:  # else the line would stretch the axis over margins without a point
        ax.axvline(m_d, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("design margin factor V_f / V_D")
    ax.set_ylabel("POF (flaps retracted)")
    ax.set_title("POF versus design margin" + ("" if inside else
                 f" (the design's {m_d:.3f} is above the range)"), fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6.5, loc="best")
    figs.append(Figure(_save(fig, out, "pof_vs_margin.png"), "POF versus design margin",
                       "The design's POF as its margin factor changes (the grey line, when "
                       "in the range, is the nominal deck's), every line over the prior of "
                       f"the systemic ratio Y scaled to that margin ({f['y_scaling']}) and "
                       f"the {popd['name']} population of U: the untested fleet ([E10]), "
                       "service lives without and with damage; for comparison only, [E9] "
                       "at Y = 1 and the METHOD.md sec. 5 Monte Carlo of whole fleets "
                       "(Normal X; median and 5-95 % band over the replicates).", "margins"))
    return {"lives": mg["lives"], "seed": seed, "replicates": f["replicates"],
            "y": "prior of Y scaled to each margin (fleet.y_scaling); the tested fleet's "
                 "posterior is that of the design margin only",
            "x_population": popd["name"], "rows": rows,
            "damage_model": None if info is None else info["source"],
            # at Y = 1 over the U population: the structure's own scatter (Y scales the
            # damaged and the undamaged lives alike)
            "extra_margin_for_damage": (None if info is None else _extra_margin(
                cfg, replace(base0, flutter_speed=u), res, imp, seed + 500))}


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

    def vt_stage() -> dict[str, Any]:
        s, ds = _stage_virtual_tests(cfg, summary["model"], out, figs, regenerate, prog)
        ds_holder["ds"] = ds
        return s

    def popd() -> dict[str, Any]:
        """The X population of the fleet, life and margins stages (once per job)."""
        if "pop" not in ds_holder:
            ds_holder["pop"] = _x_population(cfg, summary["model"], summary["virtual_tests"],
                                             ds_holder["ds"], stage_seed(seed, "x_population"),
                                             prog)
        return ds_holder["pop"]

    run_order = [
        ("model", lambda: _stage_model(cfg, out, figs)),
        ("virtual_tests", vt_stage),
        ("surrogate", lambda: _stage_surrogate(cfg, summary["model"], out, figs, regenerate,
                                               prog)),
        ("fleet", lambda: _stage_fleet(cfg, summary["model"], summary["virtual_tests"],
                                       popd(), out, figs, seeds["fleet"], prog)),
        ("tested_aircraft", lambda: _stage_tested_aircraft(
            cfg, summary["model"], summary["virtual_tests"], ds_holder["ds"], out, figs,
            seeds["tested_aircraft"], prog)),
        ("life", lambda: _stage_life(cfg, summary["model"], summary["virtual_tests"], popd(),
                                     out, figs, seeds["life"], prog)),
        ("margins", lambda: _stage_margins(cfg, summary["model"], summary["virtual_tests"],
                                           popd(), out, figs, seeds["margins"], prog)),
    ]
    todo = [(n, fn) for n, fn in run_order if n in wanted]
    for name, fn in prog.bar(todo, "flutterrisk run", total=len(todo)):
        with _timed(times, name, prog):
            summary[name] = fn()
    summary["elapsed_s"] = {**times, "total": time.perf_counter() - t0}
    summary["provenance"] = {
        "started": started, "config_file": str(cfg.source) if cfg.source else None,
        "config": cfg.to_dict(), "deck_sha256": summary["model"]["deck_sha256"],
        "seeds": {"job": seed, **{s: seeds[s] for s in STAGES if s in summary},
                  "virtual_tests_sampler": summary["virtual_tests"]["attrs"].get("seed")},
        "versions": _versions(), "platform": platform.platform(),
        "command": " ".join(sys.argv),
    }
    res = JobResult(summary, figs, out)
    from flutterrisk.jsonio import write_json

    write_json(out / "summary.json", res.to_dict(), what="summary.json")
    return res


def headline(res: JobResult) -> list[str]:
    """The job's result in a few lines (the CLI's printout)."""
    s = res.summary
    m = s["model"]
    c = m["critical"]
    unit = m["units"].get("velocity", "")
    dp = m.get("design_point")
    src = (" (config model.design_margin)" if m.get("design_margin_source", "")
           .startswith("config") else "")
    if dp:
        lines = [f"{s['name']}: {Path(m['deck']).name}, design point (matched, M "
                 f"{dp['mach']:g}): flutter {dp['velocity']:.5g} {unit} EAS at "
                 f"{dp['frequency_hz']:.4g} Hz"
                 + (f" ({dp['mechanism_class']})" if dp.get("mechanism_class") else "")
                 + f", V_D {m['v_dive']:.4g}, margin {dp['margin']:.3f}; design margin "
                 f"used {m['design_margin']:.3f}{src}",
                 f"  detail: the deck's own lowest crossing over its table "
                 f"{c['velocity']:.5g} {unit} at {c['frequency_hz']:.4g} Hz"]
    else:
        lines = [f"{s['name']}: {Path(m['deck']).name}, flutter {c['velocity']:.5g} {unit} "
                 f"at {c['frequency_hz']:.4g} Hz, V_D {m['v_dive']:.4g}: design margin "
                 f"{m['design_margin']:.3f}{src}"]
    vt = s["virtual_tests"]
    fs = vt["flutter_speed"]
    lines.append(f"virtual tests: {vt['n_runs']} runs, V_f/V_D mean {fs['mean_over_vd']:.4f}, "
                 f"COV {100 * fs['cov']:.2f} %; " + ", ".join(
                     f"{k} {v['n']}" for k, v in vt["by_mechanism"].items()))
    if "surrogate" in s:
        su = s["surrogate"]
        cm = su["card_metrics"]
        lines.append(f"surrogate: {str(su['estimator']).rsplit('.', 1)[-1]}, card's "
                     f"held-out ({cm.get('n')} runs) q2 {_f(cm.get('q2_all'))}, KS "
                     f"{_f(cm.get('ks_distance'))}, mechanism accuracy "
                     f"{_f(cm.get('class_accuracy'))}")
        if su.get("too_few_runs"):
            lines.append(f"  surrogate {su['too_few_runs']}")
        sm = su.get("store_metrics")
        if sm:  # an artifact trained on another store: this store is a held-out set
            per = ", ".join(f"{c} {_f(v)}" for c, v in sm.get("q2", {}).items())
            lines.append(f"  held out on this store ({sm.get('n')} runs, not trained on): "
                         f"q2 {_f(sm.get('q2_all'))} ({per}), KS {_f(sm.get('ks_distance'))}, "
                         f"mechanism accuracy {_f(sm.get('class_accuracy'))}")
    if "fleet" in s:
        fl = s["fleet"]
        mc = fl["monte_carlo"]
        hd = fl["headline"]
        pr, po = hd["prior_pof"], hd["posterior_pof"]
        pe = hd.get("population_error") or {}

        def perr(e: dict[str, Any] | None) -> str:
            if not e:
                return ""
            k = "n/a" if e["pareto_k"] is None else f"{e['pareto_k']:.2f}"
            return (f"; +- {e['mcse']:.1e} over its {e['n_structures']} structures, k-hat {k}"
                    f"{'' if e['resolved'] else ', NOT RESOLVED'}")
        lines.append(f"fleet POF ({hd['airspeed'].replace('_', ' ')}), analysis only: "
                     f"{pr['value']:.3e} (quadrature, prior of Y x {hd['x_population']} X "
                     f"population{perr(pe.get('prior'))})")
        xp = fl.get("x_population", {})
        if "mean_over_vd" in xp and "runs" in xp:
            lines.append(f"  {hd['x_population']} population: mean {xp['mean_over_vd']:.4f} "
                         f"V_D, COV {100 * xp['cov']:.2f} % (runs: "
                         f"{xp['runs']['mean_over_vd']:.4f}, {100 * xp['runs']['cov']:.2f} %)")
        cc = hd["monte_carlo_cross_check"]
        b = mc["bands"]["flight_tested"]["pof_flaps_retracted"]

        def flag(c: dict[str, Any]) -> str:
            if c["resolved"]:
                return "resolved"
            k = "n/a" if c["pareto_k"] is None else f"{c['pareto_k']:.2f}"
            return f"NOT RESOLVED, k-hat {k}"
        lines.append(f"  cross-check, Monte Carlo {mc['fleets']} x {mc['aircraft']}: analysis "
                     f"only {cc['analysis_only']['value']:.2e} "
                     f"[{flag(cc['analysis_only'])}], flight tested "
                     f"{cc['flight_tested']['value']:.2e} [{flag(cc['flight_tested'])}] "
                     f"(5-95 % over {mc['replicates']} replicates {b['q05']:.2e} .. "
                     f"{b['q95']:.2e})")
        d = fl["bayes"]["diagnostics"]
        pd = hd["posterior_pof_draws"]

        def est(p: dict[str, Any]) -> str:
            if p["mcse"] == 0.0 and p["pareto_k"] is None:
                return "quadrature over the grid posterior of Y"
            k = "n/a" if p["pareto_k"] is None else f"{p['pareto_k']:.2f}"
            return (f"+- {p['mcse']:.1e}, k-hat {k}"
                    f"{'' if p['reliable'] else ', NOT RELIABLE'}")
        src = ("quadrature over the grid posterior of Y" + perr(pe.get("posterior"))
               if pe.get("posterior") else est(po))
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
                     f"{pd['mean']:.3e} ({est(pd)}){z}; r_hat {d['max_rhat']:.4f}, ESS bulk "
                     f"{d['min_ess_bulk']:.0f}, divergences {d['divergences']}"
                     f"{'' if d['passed'] else ' NOT CONVERGED'}")
    if "tested_aircraft" in s:
        ta = s["tested_aircraft"]
        vd = ta["v_dive"]

        def iv(st: dict[str, Any]) -> str:
            return (f"{st['median'] / vd:.4f} ({st['ci_low'] / vd:.4f} .. "
                    f"{st['ci_high'] / vd:.4f})")
        fits = ta["fits"]
        lines.append(f"tested aircraft {ta['aircraft']}, V / V_D median (90 %): prior "
                     f"{iv(ta['prior'])}, " + ", ".join(f"{f['label']} {iv(f['flutter_speed'])}"
                                                      for f in fits)
                     + (f"; truth {ta['truth']['flutter_speed'] / vd:.4f} (direct chain)"
                        if ta.get("truth") else ""))
        worst = max(f["diagnostics"]["max_rhat"] for f in fits)
        ess = min(f["diagnostics"]["min_ess_bulk"] for f in fits)
        div = sum(f["diagnostics"]["divergences"] for f in fits)
        ok = all(f["diagnostics"].get("passed", True) for f in fits)
        lines.append(f"  surrogate fleet model: r_hat {worst:.4f}, ESS bulk {ess:.0f}, "
                     f"divergences {div}{'' if ok else ' NOT CONVERGED'}; GVT narrows the "
                     f"interval to {_f(ta.get('narrowing'))} of its width")
    if "life" in s:
        li = s["life"]
        lh = li.get("headline")
        if lh:
            def lp(r: dict[str, Any]) -> str:
                k = "n/a" if r["pareto_k"] is None else f"{r['pareto_k']:.2f}"
                q = ("" if r.get("quadrature") is None else
                     f", closed form {r['quadrature']:.3e} ({r['z_mcse']:+.1f} MCSE)")
                qn = ("" if r.get("quantiles_resolved") in (None, True)
                      else " [quantiles NOT RESOLVED]")
                return (f"{r['mean']:.3e} +- {r['mcse']:.1e} (k-hat {k}"
                        f"{'' if r['resolved'] else ', NOT RESOLVED'}{q}), median "
                        f"{r['median']:.1e} (90 % {r['ci_low']:.1e} .. {r['ci_high']:.1e}){qn}")
            for dmg, lab in (("with_damage", "with damage"), ("without_damage", "without")):
                h = lh[dmg]
                lines.append(f"life POF {lab}, over Y: untested {lp(h['prior'])}; tested "
                             f"fleet {lp(h['posterior'])}")
            if not li.get("damage", "METHOD").startswith("METHOD"):
                lines.append(f"  (damage {li['damage']})")
        de = li.get("damage_effect")
        if de:
            h = de["hole_150mm"]
            lines.append(f"damage model: {de['source']}"
                         + (f" [{de['assumption']}]" if de.get("assumption") else "")
                         + f"; 150 mm hole: V ratio mean {h['mean_ratio']:.5f}, worst "
                         f"{h['worst_ratio']:.5f}")
    if "margins" in s:
        r = s["margins"]["rows"]
        lines.append("POF vs margin (life with damage, prior of Y): " + ", ".join(
            f"{x['margin']:g}: {x['pof_life_damaged']:.1e}" for x in r))
        xm = s["margins"].get("extra_margin_for_damage")
        if xm:
            lines.append(f"extra margin for damage: {100 * xm['value']:.3f} % "
                         f"[{100 * xm['ci_low']:.3f}, {100 * xm['ci_high']:.3f}] "
                         f"(damage model {s['margins'].get('damage_model')})")
    lines.append(f"({s['elapsed_s']['total']:.0f} s; {res.out_dir / 'summary.json'})")
    return lines


def _f(x: Any) -> str:
    return "n/a" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.3g}"
