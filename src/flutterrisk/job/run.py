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
import shutil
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
STAGES = ("model", "virtual_tests", "surrogate", "fleet", "life", "margins")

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
    from flutterrisk.deck import DeckAnalysis
    from flutterrisk.flutter.plotting import plot_vg
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.surrogates.data import file_sha256
    from flutterrisk.virtual_tests.tail import apply_flutter_choice

    deck_path = cfg.path("model", "deck")
    if not deck_path.is_file():
        raise InputError(f"job config: model.deck {str(deck_path)!r}: deck not found")
    side = _side_file(cfg)
    deck_in = read_deck(deck_path)
    side_doc = json.loads(side.read_text()) if side.is_file() else {}
    # the side file's flutter card choice (flutterrisk init --fmethod)
    apply_flutter_choice(deck_in, side_doc)
    da = DeckAnalysis(deck_in)
    sub = cfg["model"]["subcase"]
    res = da.flutter(sub)
    modes = da.modes(res.subcases[0].id if res.subcases else sub)
    deck = da.deck
    unit = str(res.units.get("velocity", "deck units"))
    v_d = cfg["model"]["v_dive"]
    v_d_source = "config model.v_dive"
    if v_d is None:
        if not side.is_file():
            raise InputError(f"model.v_dive not given and the deck has no side file "
                             f"{str(side)!r} stating v_dive")
        v_d = side_doc.get("v_dive")
        if v_d is None:
            raise InputError(f"model.v_dive not given and {str(side)!r} has no v_dive")
        v_d = float(v_d)
        v_d_source = f"{side.name} v_dive"
    pts = [p for sc in res.subcases for p in sc.flutter_points]
    if not pts:
        raise InputError(f"the nominal deck {deck_path.name} has no flutter point in its "
                         "velocity range: no design margin to start from")
    crit = min(pts, key=lambda p: p.velocity)
    counts = {k: len(v) for k, v in deck.elements.items() if v}
    counts.update({k: len(v) for k, v in deck.masses.items() if v})
    sols = list(res.solutions)
    plot_vg(sols, out / "vg_vf.png", title=f"{deck_path.name}: nominal V-g / V-f",
            labels=[f"{s.method} M={s.mach:g}" for s in sols] if len(sols) > 1 else None,
            velocity_unit=unit)
    figs.append(Figure("vg_vf.png", "V-g / V-f of the nominal design",
                       f"Damping and frequency of every branch versus speed ({unit}), "
                       f"flutter at {crit.velocity:.4g} {unit}, {crit.frequency_hz:.4g} Hz "
                       f"(mode {crit.mode}, {crit.mechanism}).", "model"))
    return {
        "deck": str(deck_path), "deck_sha256": file_sha256(deck_path),
        "n_grids": len(deck.grids), "elements": dict(sorted(counts.items())),
        "n_aero_boxes": int(getattr(da.mesh, "n_boxes", 0) or 0) or None,
        "units": res.units,
        "modes": [{"mode": i + 1, "frequency_hz": float(f),
                   "generalized_mass": float(m)}
                  for i, (f, m) in enumerate(zip(modes.frequencies_hz,
                                                 modes.generalized_mass))],
        "flutter": [p.to_dict() for p in sorted(pts, key=lambda p: p.velocity)],
        "critical": crit.to_dict(),
        "v_dive": v_d, "v_dive_source": v_d_source,
        "panels": str(side),
        # no damage zone (a deck without skins, flutterrisk init's default): the life
        # stages simulate lives without damage
        "damage_zone": bool(side_doc.get("damage_zone", True)),
        "design_margin": (crit.velocity / v_d if cfg["model"]["design_margin"] is None
                          else cfg["model"]["design_margin"]),
        "design_margin_source": ("deck: lowest flutter crossing / V_D"
                                 if cfg["model"]["design_margin"] is None
                                 else "config model.design_margin"),
    }


def _side_file(cfg: JobConfig) -> Path:
    """The panel side file: config ``model.panels``, else ``<stem>_panels.json``."""
    from flutterrisk.virtual_tests.tail import side_file_for

    given = cfg["model"].get("panels")
    return Path(given) if given else side_file_for(cfg.path("model", "deck"))


def _regenerate_store(cfg: JobConfig, store: Path, prog: _Progress) -> None:
    from flutterrisk.virtual_tests.sample import sample_virtual_tests
    from flutterrisk.virtual_tests.store import compact_store

    vt = cfg["virtual_tests"]
    parts = store.with_name(store.name + ".parts")
    if parts.exists():
        shutil.rmtree(parts)
    sample_virtual_tests(cfg.path("model", "deck"), n=vt["n_runs"], damage=vt["damage"],
                         out=parts, workers=vt["workers"], seed=vt["seed"],
                         progress=prog.enabled, side_file=_side_file(cfg))
    store.parent.mkdir(parents=True, exist_ok=True)
    if store.is_dir():
        shutil.rmtree(store)
    compact_store(parts, store)
    shutil.rmtree(parts)


def _stage_virtual_tests(cfg: JobConfig, model: dict[str, Any], out: Path, figs: list[Figure],
                         regenerate: bool, prog: _Progress) -> tuple[dict[str, Any], Any]:
    from flutterrisk.virtual_tests.sample import summarize
    from flutterrisk.virtual_tests.store import load_store

    store = cfg.path("virtual_tests", "store")
    made = False
    if regenerate or not store.exists():
        prog.say(f"  sampling {cfg['virtual_tests']['n_runs']} virtual tests into {store}")
        _regenerate_store(cfg, store, prog)
        made = True
    ds = load_store(store)
    sha = str(ds.attrs.get("deck_sha256", ""))
    if sha != model["deck_sha256"]:
        raise InputError(f"run store {str(store)!r} was made from another deck (deck_sha256 "
                         f"{sha[:12]}..., model.deck has {model['deck_sha256'][:12]}...): "
                         "run with --regenerate, or point virtual_tests.store at its store")
    s = summarize(ds)
    if s["flutter_speed"]["n"] < 10:
        raise InputError(f"run store {str(store)!r} has {s['flutter_speed']['n']} runs with "
                         "flutter below v_max: at least 10 are needed")
    v = ds["flutter_speed"].values
    cls = ds["mechanism_class"].values.astype(str)
    ok = np.isfinite(v)
    v_d = model["v_dive"]
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    x = v[ok] / v_d
    bins = np.linspace(x.min(), x.max(), 30)
    for c in sorted(set(cls[ok])):
        xc = np.sort(v[ok & (cls == c)] / v_d)
        a1.hist(xc, bins=bins, alpha=0.6, label=f"{c} ({xc.size})")
        a2.step(xc, np.arange(1, xc.size + 1) / x.size, where="post", label=f"{c}")
    xs = np.sort(x)
    a2.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post", color="k", label="all")
    a2.axvline(model["design_margin"], color="r", ls="--", lw=0.8, label="nominal")
    a1.axvline(model["design_margin"], color="r", ls="--", lw=0.8)
    a1.set_xlabel("V_f / V_D")
    a1.set_ylabel("runs")
    a2.set_xlabel("V_f / V_D")
    a2.set_ylabel("CDF (by mechanism: share of all runs)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"Virtual tests: {x.size} runs with flutter")
    figs.append(Figure(_save(fig, out, "virtual_tests.png"),
                       "Flutter-speed histogram and CDF by mechanism",
                       "Virtual tests of the run store: flutter speed over V_D per mechanism "
                       "class; the dashed line is the nominal design.", "virtual_tests"))
    stats = {k: {**st, "mean_over_vd": st["mean"] / v_d} for k, st in s["by_mechanism"].items()}
    out_s = {
        "store": str(store), "regenerated": made,
        "attrs": {k: ds.attrs.get(k) for k in ("seed", "damage", "sampler_version",
                                                "model_generator_version", "deck_sha256",
                                                "flutterrisk_version", "n_requested")},
        **{k: s[k] for k in ("n_runs", "n_ok", "n_no_flutter", "n_failed")},
        "flutter_speed": {**s["flutter_speed"],
                          "mean_over_vd": s["flutter_speed"]["mean"] / v_d},
        "by_mechanism": stats,
        "quantiles_over_vd": {f"q{int(q * 100):02d}": float(np.quantile(x, q))
                              for q in (0.01, 0.05, 0.5, 0.95, 0.99)},
    }
    return out_s, ds


def _holdout_split(n: int, holdout: float, seed: int | None) -> np.ndarray:
    """The held-out rows of :func:`flutterrisk.surrogates.artifact.train_surrogate`'s
    split (checked against the card's metrics by the caller)."""
    n_hold = round(holdout * n)
    return np.sort(np.random.default_rng(seed).permutation(n)[:n_hold])


def _stage_surrogate(cfg: JobConfig, model: dict[str, Any], out: Path, figs: list[Figure],
                     regenerate: bool, prog: _Progress) -> dict[str, Any]:
    import warnings

    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.reliability.distributions import Empirical
    from flutterrisk.reliability.pof import pof_quadrature
    from flutterrisk.surrogates import artifact
    from flutterrisk.surrogates.data import file_sha256, from_store

    sc = cfg["surrogate"]
    folder = cfg.path("surrogate", "artifact")
    store = cfg.path("virtual_tests", "store")
    made = False
    if not sc["regenerate"] and not folder.exists():
        raise InputError(f"surrogate.artifact {str(folder)!r} not found (surrogate.regenerate "
                         "= false: a fixed artifact the job does not train)")
    if sc["regenerate"] and (regenerate or not folder.exists()):
        prog.say(f"  training a {sc['model']} surrogate into {folder}")
        artifact.train_surrogate(store, folder, model=sc["model"], holdout=sc["holdout"],
                                 seed=sc["seed"])
        made = True
    elif regenerate:
        prog.say(f"  surrogate.regenerate = false: {folder} is read, not retrained")
    art = artifact.load_surrogate(folder)
    card = art.card
    if card.get("deck_sha256") != model["deck_sha256"]:
        raise InputError(f"surrogate {str(folder)!r} was trained on another deck: run with "
                         "--regenerate, or point surrogate.artifact at its artifact")
    td = from_store(store)
    artifact.check_features(card, td.feature_names)
    n_tr, n_f = int(card.get("n_train") or 0), len(td.feature_names)
    # 10 runs per input: the rule of thumb for a GP of a computer experiment (Loeppky,
    # Sacks & Welch 2009, Technometrics 51(4)); below it the fit is trained on what
    # there is and the report says so
    few = (f"trained on {n_tr} runs for {n_f} features, fewer than the 10 per feature a "
           f"GP wants ({10 * n_f}): its metrics and POF are indicative; raise "
           "virtual_tests.n_runs and rerun with --regenerate") if n_tr < 10 * n_f else None
    if few:
        prog.say(f"  surrogate: {few}")
    # trained on this very store? (single-file stores; a folder store is not hashed here)
    same_store = (file_sha256(store) == card.get("training_store_sha256")
                  if store.is_file() else None)
    if card.get("v_max") is not None and td.v_max is None:
        td.v_max = float(card["v_max"])
    n_runs = td.X.shape[0]
    held = np.zeros(n_runs, dtype=bool)
    if same_store is False:
        # an artifact trained on another store: every run of this one is held out
        held[:] = True
        split_ok = False
        holdout_rows = "all runs (the artifact was trained on another store)"
    else:
        held[_holdout_split(n_runs, float(card.get("holdout", sc["holdout"])),
                            card.get("seed"))] = True
        # the split is train_surrogate's only if the card's metrics come out again
        m_held = _metrics_on(art.model, td, held)
        split_ok = (int(held.sum()) == int(card.get("n_holdout", -1))
                    and _close(m_held.get("ks_distance"), card["metrics"].get("ks_distance")))
        holdout_rows = ("the card's held-out rows" if split_ok
                        else "none (the card's split was not recovered)")
    store_metrics = (artifact.card_metrics(art.model, td) if same_store is False
                     else None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mean, sd = art.model.predictive_mean_std(td.X) if hasattr(
            art.model, "predictive_mean_std") else art.model.predict(td.X, return_std=True)
        pop = art.model.predictive_distribution(td.X)
    v_d = model["v_dive"]
    y = td.y
    fin = np.isfinite(y)
    cls = np.asarray(td.mechanism).astype(str)
    plt = _plt()
    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4.2))
    ok = fin & np.isfinite(mean) & np.isfinite(sd)
    if split_ok:
        groups = [(~held, "training runs", "."), (held, "held-out runs", "o")]
    elif same_store is False:
        groups = [(held, "held-out runs (independent store)", "o")]
    else:
        groups = [(np.ones(n_runs, dtype=bool), "all runs", "o")]
    for mask, lab, mk in groups:
        for c in sorted(set(cls[mask & ok])):
            mm = mask & ok & (cls == c)
            a1.errorbar(y[mm] / v_d, mean[mm] / v_d, yerr=2 * sd[mm] / v_d, fmt=mk, ms=4,
                        alpha=0.6, label=f"{lab}: {c} ({int(mm.sum())})", elinewidth=0.5)
    lo, hi = np.nanmin(y[fin]) / v_d, np.nanmax(y[fin]) / v_d
    a1.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    a1.set_xlabel("direct solve V_f / V_D")
    a1.set_ylabel("surrogate mean +- 2 sd, / V_D")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    ys = np.sort(y[fin]) / v_d
    grid = np.linspace(ys[0] - 0.02, ys[-1] + 0.02, 400)
    # density: the direct solves' histogram by mechanism (stacked, as a share of all
    # runs) against the surrogate population's density, where the two modes show
    bins = np.linspace(grid[0], grid[-1], 36)
    names = sorted(set(cls[fin]))
    a2.hist([y[fin & (cls == c)] / v_d for c in names], bins=bins, stacked=True,
            weights=[np.full(int((fin & (cls == c)).sum()), 1.0 / (ys.size * np.diff(bins)[0]))
                     for c in names], alpha=0.6, label=[f"direct: {c}" for c in names])
    a2.plot(grid, v_d * np.asarray(pop.pdf(grid * v_d)), "r-",
            label="surrogate population density")
    a2.set_xlabel("V_f / V_D")
    a2.set_ylabel("density (per unit V_f / V_D)")
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3)
    a3.step(ys, np.arange(1, ys.size + 1) / ys.size, where="post", color="k",
            label="direct solves")
    a3.plot(grid, pop.cdf(grid * v_d), "r-", label="surrogate predictive population")
    a3.set_xlabel("V_f / V_D")
    a3.set_ylabel("CDF")
    a3.legend(fontsize=8)
    a3.grid(alpha=0.3)
    fig.suptitle(f"Surrogate {card['estimator']['class'].rsplit('.', 1)[-1]} on "
                 f"{td.X.shape[0]} runs")
    which = ("(training and held-out runs of the card's split). " if split_ok else
             "(every run is held out: the artifact was trained on another store). "
             if same_store is False else "(all runs; the card's split was not recovered). ")
    figs.append(Figure(_save(fig, out, "surrogate_validation.png"),
                       "Surrogate validation",
                       "Left: surrogate predictive mean (+- 2 sd) against the direct solves, "
                       "by the direct solve's critical mechanism " + which
                       + "Middle: the direct solves' flutter-speed histogram (stacked by "
                       "mechanism) against the density of the surrogate's predictive "
                       "population over the runs' features. Right: the same population's "
                       "CDF against the runs' empirical CDF.", "surrogate"))
    m_d = model["design_margin"]
    x_direct = Empirical(y[fin] / np.mean(y[fin]), smooth="kde")
    nominal = float(np.mean(y[fin]))
    with warnings.catch_warnings():  # out-of-domain runs: counted in the card's metrics
        warnings.simplefilter("ignore")
        scaled = art.model.predictive_distribution(td.X, scale=nominal)
    pof_direct = pof_quadrature(x_direct, FLAPS_RETRACTED, m_d)
    pof_sur = pof_quadrature(scaled, FLAPS_RETRACTED, m_d)
    return {
        "artifact": str(folder), "retrained": made, "too_few_runs": few,
        "estimator": card["estimator"].get("class"), "n_train": card.get("n_train"),
        "n_holdout": card.get("n_holdout"), "card_metrics": card["metrics"],
        "holdout_split_recovered": bool(split_ok),
        "trained_on_this_store": same_store,
        "held_out_rows": holdout_rows,
        "store_metrics": store_metrics,
        "model_sha256": card.get("model_sha256"),
        "pof_at_design_margin": {
            "margin": m_d,
            "direct_runs_kde": pof_direct.to_dict(),
            "surrogate_population": pof_sur.to_dict(),
        },
    }


def _close(a: Any, b: Any) -> bool:
    try:
        return abs(float(a) - float(b)) <= 1e-9 * max(1.0, abs(float(b)))
    except (TypeError, ValueError):
        return False


def _metrics_on(model: Any, td: Any, rows: np.ndarray) -> dict[str, Any]:
    import warnings

    from flutterrisk.surrogates.metrics import validation_metrics

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return dict(validation_metrics(model, td.X[rows], td.y[rows], td.mechanism[rows],
                                       td.v_max))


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


def _stage_fleet(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any], out: Path,
                 figs: list[Figure], seed: int, prog: _Progress) -> dict[str, Any]:
    import arviz as az

    from flutterrisk.bayes import compat
    from flutterrisk.bayes.fleet_case import run_fleet_case
    from flutterrisk.reliability.flight_tests import simulate_flight_tests

    f = cfg["fleet"]
    case = _fleet_case(cfg, model, vt)
    pop = simulate_flight_tests(case, f["fleets"], f["aircraft"], rng=seed,
                                measurement_error=f["measurement_error"])
    mc = pop.summary()
    mc_band = _mc_band(case, cfg, seed + 1)
    fc = {"name": cfg["job"]["name"], "seed": seed,
          "prior": {"y_mean": case.y_mean, "y_std": case.y_std, "cov_x": case.cov_x,
                    "margin": case.margin},
          "measurement_error": f["measurement_error"], "tests": f["tests"],
          "bayes": dict(cfg["fleet.bayes"])}
    grid = run_fleet_case(fc, method="grid")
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
            label="exact grid posterior 5/50/95 %")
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
                       "tests (dotted: the measured values), PyMC against the exact grid "
                       "posterior. Right: the Monte Carlo population of all fleets before and "
                       "after the certification flight tests (METHOD.md sec. 5).", "fleet"))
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
        "headline": _fleet_headline(grid, bayes, mc),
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


def _fleet_headline(grid: dict[str, Any], bayes: dict[str, Any], mc: dict[str, Any]
                    ) -> dict[str, Any]:
    """``fleet.headline`` of summary.json (issue 22).

    ``prior_pof``: the untested fleet's POF by quadrature. ``posterior_pof``: the tested
    fleet's posterior mean POF by quadrature over the grid posterior of ``Y`` wherever the
    model allows it (fixed hyperparameters, ``bayes.posterior.pof_*.exact_grid``; then
    ``mcse`` 0 and ``pareto_k`` None), else the posterior draws Rao-Blackwellised over X
    and Y with their MCSE and k-hat. ``posterior_pof_draws``: that draws estimate as the
    cross-check (``z_mcse``: its distance from the quadrature in MCSE). The Monte Carlo
    of METHOD.md sec. 5 only as a flagged cross-check (``resolved``).
    """
    k = HEADLINE_AIRSPEED
    p = bayes["posterior"][f"pof_{k}"]
    ci = bayes["posterior"].get("ci", 0.90)
    draws = {q: p.get(q) for q in ("mean", "mcse", "pareto_k", "rel_mcse", "reliable",
                                   "median", "ci_low", "ci_high", "method", "z_mcse")}
    g = grid["posterior"][f"pof_{k}"]
    if p.get("exact_grid") is not None:
        post = {"mean": g["mean"], "mcse": 0.0, "pareto_k": None, "median": g["median"],
                "ci_low": g["ci_low"], "ci_high": g["ci_high"], "method": g["method"],
                "reliable": True, "ci": ci}
    else:
        post = {**{q: draws[q] for q in ("mean", "mcse", "pareto_k", "median", "ci_low",
                                         "ci_high", "method", "reliable")}, "ci": ci}
    cross = {}
    for st in ("analysis_only", "flight_tested"):
        r = mc[st]["resolution"][f"pof_{k}"]
        cross[st] = {"value": mc[st][f"pof_{k}"], "resolved": r["resolved"],
                     "pareto_k": r["pareto_k"], "rel_mcse": r["rel_mcse"]}
    return {
        "airspeed": k,
        "x_population": g.get("x_population", "normal"),
        "prior_pof": {"value": grid["prior_pof"][k], "method": grid["prior_pof_method"]},
        "posterior_pof": post,
        "posterior_pof_draws": draws,
        "monte_carlo_cross_check": cross,
    }


def _x_distribution(ds: Any) -> Any:
    """The virtual tests' flutter speed normalised by its mean (Gaussian KDE)."""
    from flutterrisk.reliability.distributions import Empirical

    v = ds["flutter_speed"].values
    v = v[np.isfinite(v)]
    return Empirical(v / float(np.mean(v)), smooth="kde")


def _life(cfg_life: Any, n: int, seed: int, imp: Any, res_model: Any = None
          ) -> dict[str, float]:
    from flutterrisk.life.simulate import simulate_lives

    ds = simulate_lives(cfg_life, n, rng=seed, estimator="conditional", importance=imp,
                        model=res_model)
    return {"pof": float(ds.pof[0]), "pof_se": float(ds.pof_se[0]),
            "damages_per_life": float(ds.damages.sum()),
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


def _stage_life(cfg: JobConfig, model: dict[str, Any], ds: Any, out: Path,
                figs: list[Figure], seed: int, prog: _Progress) -> dict[str, Any]:
    from flutterrisk.life.model import INSTRUMENTAL_POD, Inspection, visual_inspection
    from flutterrisk.life.simulate import ImportanceSampling, LifeConfig

    lc = cfg["life"]
    x = _x_distribution(ds)
    m_d = model["design_margin"]
    visual = visual_inspection(2.0)
    iv = lc["instrumental_interval"]
    insp = (visual,) if iv == 0 else (visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                         interval=iv))
    base = LifeConfig(life_hours=lc["life_hours"], inspections=insp, margin=m_d,
                      flutter_speed=x)
    res, info = None, None
    if not model.get("damage_zone", True):
        prog.say("  no damage zone in the side file: lives without damage")
        base = replace(base, damage_types=_no_damage())
    else:
        res, base, info = _life_damage_model(cfg, model, base, prog)
    imp = ImportanceSampling(lc["rate_factor"], lc["size_factor"])
    n = lc["lives"]
    damaged = _life(base, n, seed, imp, res)
    undamaged = _life(replace(base, damage_types=_no_damage()), n, seed, None)
    rows = [{"programme": "visual only", "instrumental_interval_fh": None,
             **_life(replace(base, inspections=(visual,)), n, seed + 1, imp, res)}]
    for k, t in enumerate(prog.bar(lc["inspection_intervals"], "life: inspection intervals")):
        c = replace(base, inspections=(visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                          interval=t)))
        rows.append({"programme": "visual + instrumental", "instrumental_interval_fh": t,
                     **_life(c, n, seed + 2 + k, imp, res)})
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 4.3))
    per = [r for r in rows if r["instrumental_interval_fh"] is not None]
    p = np.array([r["pof"] for r in per])
    se = np.array([r["pof_se"] for r in per])
    ax.errorbar([r["instrumental_interval_fh"] for r in per], p,
                yerr=np.vstack([np.minimum(2 * se, 0.9 * p), 2 * se]), fmt="b-o", capsize=3,
                label="visual + instrumental (+-2 SE)")
    ax.axhline(rows[0]["pof"], color="r", ls="--", label="visual only")
    ax.axhline(undamaged["pof"], color="k", ls=":", label="no damage")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("instrumental inspection interval (flight hours)")
    ax.set_ylabel("life POF (flaps retracted)")
    ax.set_title(f"Life POF vs inspection interval (design margin {m_d:.3f})", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    if info is not None:
        _damage_effect_fig(info, out, figs)
    figs.append(Figure(_save(fig, out, "life_inspection.png"), "Life POF versus inspection "
                       "interval", "Formulation 2 (METHOD.md sec. 8): random lives with "
                       "holes and delaminations, pre-flight visual inspections and an "
                       "instrumental inspection every interval, repair; conditional estimator "
                       "with importance sampling (+-2 standard errors).", "life"))
    return {"design_margin": m_d, "lives": n, "life_hours": lc["life_hours"], "seed": seed,
            "instrumental_interval_fh": iv or None,
            "importance": {"rate_factor": lc["rate_factor"], "size_factor": lc["size_factor"]},
            "x_distribution": "virtual tests / their mean, Gaussian KDE",
            "damage": ("METHOD.md sec. 7 damage types" if model.get("damage_zone", True)
                       else "none: the side file has no damage zone"),
            "damaged": damaged, "undamaged": undamaged, "inspection": rows,
            "damage_effect": None if info is None else _public(info),
            "heaviest_lives": (None if info is None else
                               _resolve_heaviest(cfg, base, res, info, imp, seed, prog))}


def _stage_margins(cfg: JobConfig, model: dict[str, Any], vt: dict[str, Any], ds: Any,
                   out: Path, figs: list[Figure], seed: int, prog: _Progress
                   ) -> dict[str, Any]:
    from flutterrisk.life.simulate import ImportanceSampling, LifeConfig
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.reliability.pof import pof_quadrature

    mg, lc, f = cfg["margins"], cfg["life"], cfg["fleet"]
    x = _x_distribution(ds)
    imp = ImportanceSampling(lc["rate_factor"], lc["size_factor"])
    rows = []
    base0 = LifeConfig(life_hours=lc["life_hours"], flutter_speed=x)
    res, info = None, None
    if model.get("damage_zone", True):
        res, base0, info = _life_damage_model(cfg, model, base0, prog)
    for k, m in enumerate(prog.bar(mg["values"], "margins")):
        base = replace(base0, margin=m)
        if not model.get("damage_zone", True):  # no damage zone: lives without damage
            base = replace(base, damage_types=_no_damage())
        d = _life(base, mg["lives"], seed + k, imp, res)
        u = _life(replace(base, damage_types=_no_damage()), mg["lives"], seed + k, None)
        # single N x M populations scatter by orders of magnitude: the replicate band
        b = _mc_band(_fleet_case(cfg, model, vt, m), cfg, seed + 1000 + k)
        ba, bf = b["analysis_only"]["pof_flaps_retracted"], b["flight_tested"][
            "pof_flaps_retracted"]
        rows.append({"margin": m,
                     "pof_e9_virtual_tests": pof_quadrature(x, FLAPS_RETRACTED, m).value,
                     "pof_life_undamaged": u["pof"], "pof_life_undamaged_se": u["pof_se"],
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

    line("pof_e9_virtual_tests", "k-o", "[E9], virtual-tests distribution, Y = 1")
    line("pof_life_undamaged", "g--", "life, no damage (damping growth)")
    p = np.array([r["pof_life_damaged"] for r in rows])
    se = np.array([r["pof_life_damaged_se"] for r in rows])
    ax.errorbar(ms, np.maximum(p, tiny), yerr=np.vstack([np.minimum(2 * se, 0.9 * p), 2 * se]),
                fmt="r-s", capsize=3, label="life with damage, inspections, repair (+-2 SE)")
    for key, style, color, label in (
            ("pof_fleet_analysis_only", ":^", "b", "fleet, analysis only (prior Y)"),
            ("pof_fleet_flight_tested", "-.v", "m", "fleet, after flight tests")):
        line(key, style, f"{label}: MC median, 5-95 % band")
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
                 f" (the design's {m_d:.3f} is above the range: [E9] "
                 f"{pof_quadrature(x, FLAPS_RETRACTED, m_d).value:.1e})"), fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="best")
    figs.append(Figure(_save(fig, out, "pof_vs_margin.png"), "POF versus design margin",
                       "The design's POF as its margin factor changes (the grey line, when "
                       "in the range, is the nominal deck's): aircraft scatter of the "
                       "virtual tests alone ([E9]); "
                       "service lives without and with damage; whole fleets with the "
                       "analysis' systemic error Y, before and after flight tests (median and "
                       "5-95 % band over the Monte Carlo replicates).",
                       "margins"))
    extra = None if info is None else _extra_margin(cfg, base0, res, imp, seed + 500)
    return {"lives": mg["lives"], "seed": seed, "replicates": f["replicates"], "rows": rows,
            "damage_model": None if info is None else info["source"],
            "extra_margin_for_damage": extra}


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
    run_order: list[tuple[str, Callable[[], Any]]] = []
    ds_holder: dict[str, Any] = {}

    def vt_stage() -> dict[str, Any]:
        s, ds = _stage_virtual_tests(cfg, summary["model"], out, figs, regenerate, prog)
        ds_holder["ds"] = ds
        return s

    run_order = [
        ("model", lambda: _stage_model(cfg, out, figs)),
        ("virtual_tests", vt_stage),
        ("surrogate", lambda: _stage_surrogate(cfg, summary["model"], out, figs, regenerate,
                                               prog)),
        ("fleet", lambda: _stage_fleet(cfg, summary["model"], summary["virtual_tests"], out,
                                       figs, seeds["fleet"], prog)),
        ("life", lambda: _stage_life(cfg, summary["model"], ds_holder["ds"], out, figs,
                                     seeds["life"], prog)),
        ("margins", lambda: _stage_margins(cfg, summary["model"], summary["virtual_tests"],
                                           ds_holder["ds"], out, figs, seeds["margins"], prog)),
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
    lines = [f"{s['name']}: {Path(m['deck']).name}, flutter {c['velocity']:.5g} {unit} at "
             f"{c['frequency_hz']:.4g} Hz, V_D {m['v_dive']:.4g}: design margin "
             f"{m['design_margin']:.3f}"
             + (" (config model.design_margin)" if m.get("design_margin_source", "")
                .startswith("config") else "")]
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
        lines.append(f"fleet POF ({hd['airspeed'].replace('_', ' ')}), analysis only: "
                     f"{pr['value']:.3e} (quadrature, prior of Y x {hd['x_population']} X "
                     f"population)")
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
        lines.append(f"tested fleet, Bayesian: posterior POF mean {po['mean']:.3e} "
                     f"({est(po)}), median {po['median']:.2e} (90 % {po['ci_low']:.2e} .. "
                     f"{po['ci_high']:.2e})")
        z = "" if pd.get("z_mcse") is None else f", {pd['z_mcse']:+.1f} MCSE from it"
        lines.append(f"  cross-check, PyMC draws Rao-Blackwellised over X and Y: "
                     f"{pd['mean']:.3e} ({est(pd)}){z}; r_hat {d['max_rhat']:.4f}, ESS bulk "
                     f"{d['min_ess_bulk']:.0f}, divergences {d['divergences']}"
                     f"{'' if d['passed'] else ' NOT CONVERGED'}")
    if "life" in s:
        li = s["life"]
        lines.append(f"life POF: with damage {li['damaged']['pof']:.3e} +- "
                     f"{li['damaged']['pof_se']:.1e}, without {li['undamaged']['pof']:.3e}"
                     + ("" if li.get("damage", "METHOD").startswith("METHOD")
                        else f" (damage {li['damage']})"))
        de = li.get("damage_effect")
        if de:
            h = de["hole_150mm"]
            lines.append(f"damage model: {de['source']}"
                         + (f" [{de['assumption']}]" if de.get("assumption") else "")
                         + f"; 150 mm hole: V ratio mean {h['mean_ratio']:.5f}, worst "
                         f"{h['worst_ratio']:.5f}")
    if "margins" in s:
        r = s["margins"]["rows"]
        lines.append("POF vs margin (life with damage): " + ", ".join(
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
