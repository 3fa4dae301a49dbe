"""Figures of a flutter-speed surrogate against held-out direct solves (matplotlib, Agg).

:func:`plot_validation` (behind ``flutterrisk surrogate validate NAME RUNS --plot DIR``)
writes into ``DIR``:

- ``validation_parity.png``: the surrogate's predictive mean +- 2 sd against the direct
  flutter speed of each run, coloured by the direct critical mechanism; runs whose
  mechanism the surrogate gets wrong are marked;
- ``validation_population.png``: left, the empirical CDF of the direct flutter speeds
  against the surrogate's predictive population CDF over the same inputs (the KS
  distance of :func:`~flutterrisk.surrogates.metrics.ks_distance` in the title); right,
  the direct histogram stacked by mechanism (a narrow and a broad peak for the tail)
  with the surrogate's population density;
- ``validation_pof.png``: the POF ``P[V_f <= m V_D]`` against the margin ``m`` by the
  surrogate's population and by direct Monte Carlo with 95 % Wilson intervals
  (:func:`~flutterrisk.surrogates.metrics.pof_against_margin`);
- ``validation_experts.png`` (models with one expert per mechanism): each expert's
  prediction +- 2 sd against that mechanism's own direct flutter speed (the store's
  ``class_flutter_speed``; without it, the critical speed of the runs of that
  mechanism).

Speeds are shown as ``V_f / V_D`` when the store records ``v_dive``, otherwise in the
deck's units. A figure the model cannot give (no experts; no mechanism prediction) is
skipped and the reason returned, never an error.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flutterrisk.errors import InputError
from flutterrisk.flutter.plotting import pyplot, save_figure
from flutterrisk.jsonio import check_writable
from flutterrisk.reliability.distributions import predictive_mean_std
from flutterrisk.surrogates.metrics import MarginPof, ks_distance, pof_against_margin, q2
from flutterrisk.surrogates.protocols import ExpertsModel, MechanismClassifier

__all__ = ["FIGURES", "ValidationPlots", "check_plot_dir", "plot_validation",
           "store_validation_figure", "validation_plots"]

#: figure key -> file name written into the plot directory
FIGURES = {"parity": "validation_parity.png", "population": "validation_population.png",
           "pof": "validation_pof.png", "experts": "validation_experts.png"}


def check_plot_dir(path: str | Path) -> Path:
    """Refuse a plot directory that cannot be made or written (before any work).

    Parameters
    ----------
    path : str or Path
        The plot directory (it may not exist yet: its nearest existing ancestor
        must be a writable directory).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    InputError
        ``path`` is an existing file, lies below a file, or is not writable.
    """
    p = Path(path)
    if str(path) == "":
        raise InputError("--plot directory: empty path")
    if p.exists() and not p.is_dir():
        raise InputError(f"cannot write the plots to {str(path)!r}: it is an existing file, "
                         "not a directory")
    return check_writable(p, "--plot directory", directory_ok=True)


def _save(fig: Any, out: Path, key: str) -> Path:
    return save_figure(fig, out / FIGURES[key])


def _mean_sd(model: Any, X: NDArray[np.float64]
             ) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    try:
        return predictive_mean_std(model, X)
    except TypeError:  # a point predictor only
        return np.asarray(model.predict(X), float), None


def _colours(labels: list[str]) -> dict[str, Any]:
    cmap = pyplot().get_cmap("tab10")
    return {c: cmap(i % 10) for i, c in enumerate(labels)}


@dataclass
class ValidationPlots:
    """The validation figures written (:func:`validation_plots`).

    Attributes
    ----------
    dir : str
        The plot directory.
    files : list of str
        The files written, in order.
    figures : dict of str
        Figure key (:data:`FIGURES`) -> its file.
    skipped : dict of str
        Figure key -> why it was not drawn.
    v_ref : float or None
        Reference speed of the speed axes [deck units] (the store's ``v_dive``); None:
        speeds in deck units.
    speed_label : str
        Label of the speed axes.
    pof_vs_margin : list of MarginPof
        The table behind ``validation_pof.png``
        (:func:`~flutterrisk.surrogates.metrics.pof_against_margin`).
    notes : list of str
        What the figures leave out or how they read.
    """

    dir: str
    files: list[str] = field(default_factory=list)
    figures: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    v_ref: float | None = None
    speed_label: str = ""
    pof_vs_margin: list[MarginPof] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"dir": self.dir, "files": list(self.files), "figures": dict(self.figures),
                "skipped": dict(self.skipped), "v_ref": self.v_ref,
                "speed_label": self.speed_label,
                "pof_vs_margin": [r.to_dict() for r in self.pof_vs_margin],
                "notes": list(self.notes)}


def validation_plots(model: Any, data: Any, out_dir: str | Path, *,
                     title: str | None = None, n_margins: int = 25) -> ValidationPlots:
    """Write the validation figures of ``model`` on the runs of ``data`` to ``out_dir``.

    Parameters
    ----------
    model : fitted surrogate
        Needs ``predict`` (with ``return_std``) and ``predictive_distribution``;
        ``predict_mechanism`` and ``experts_`` / ``expert_predictions`` are used when
        present.
    data : flutterrisk.surrogates.data.TrainingData
        The held-out direct solves (:func:`~flutterrisk.surrogates.artifact.validation_data`);
        its ``attrs["v_dive"]`` [deck units], when present, is the reference speed.
    out_dir : path
        Directory to write into (created; an existing file is an error).
    title : str, optional
        Prefix of the figure titles (e.g. the surrogate's name).
    n_margins : int
        Margins at which the direct POF is estimated, evenly from 20 % of the range of
        the direct speeds below the lowest to the highest.

    Returns
    -------
    ValidationPlots
        ``files`` (written paths, as str), ``figures`` (key -> path), ``skipped``
        (key -> reason), ``v_ref`` [deck units] and ``speed_label`` of the speed axes,
        ``pof_vs_margin`` (the table of :func:`~flutterrisk.surrogates.metrics.pof_against_margin`
        behind ``validation_pof.png``), ``notes``.

    Raises
    ------
    InputError
        ``out_dir`` unusable (:func:`check_plot_dir`); no run with flutter.
    """
    out = check_plot_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    X, y = np.asarray(data.X, float), np.asarray(data.y, float)
    fin = np.isfinite(y)
    if not fin.any():
        raise InputError("no held-out run flutters below v_max: nothing to plot")
    lab = np.asarray(data.mechanism, dtype=object)
    vd = data.attrs.get("v_dive")
    try:
        v_ref = float(vd) if vd is not None else None
    except (TypeError, ValueError):
        v_ref = None
    if v_ref is not None and not (np.isfinite(v_ref) and v_ref > 0):
        v_ref = None
    kind = str(data.attrs.get("speed_kind", "") or "")
    if v_ref is not None:
        s, unit = v_ref, f"V_f / V_D{f' ({kind})' if kind else ''}"
    else:
        s, unit = 1.0, f"V_f [deck units{f', {kind}' if kind else ''}]"
    head = f"{title}: " if title else ""
    notes: list[str] = []
    if v_ref is None:
        notes.append("the store records no v_dive: speeds in deck units, margins are speeds")
    n_cens = int((~fin).sum())
    if n_cens:
        notes.append(f"{n_cens} runs without flutter below v_max: counted in the CDF and "
                     "POF (they never fail), not drawn in the parity plots")
    classes = sorted({str(c) for c in lab[fin]})
    col = _colours(sorted(set(classes) | {str(c) for c in getattr(model, "classes_", [])}))
    plt = pyplot()
    report = ValidationPlots(dir=str(out), v_ref=v_ref, speed_label=unit, notes=notes)

    def wrote(key: str, path: Path) -> None:
        report.figures[key] = str(path)
        report.files.append(str(path))

    with warnings.catch_warnings():  # out-of-domain runs: counted by the metrics
        warnings.simplefilter("ignore")
        mean, sd = _mean_sd(model, X)
        dist = model.predictive_distribution(X)
        pm = (np.asarray(model.predict_mechanism(X), dtype=object)
              if isinstance(model, MechanismClassifier) else None)

    # 1. parity: predicted mean +- 2 sd vs direct, by direct mechanism
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    for c in classes:
        sel = fin & (lab == c)
        ax.errorbar(y[sel] / s, mean[sel] / s, yerr=None if sd is None else 2 * sd[sel] / s,
                    fmt="o", ms=3.5, color=col[c], alpha=0.7, elinewidth=0.6,
                    label=f"direct {c} ({int(sel.sum())})")
    if pm is not None:
        wrong = fin & (pm != lab)
        if wrong.any():
            ax.plot(y[wrong] / s, mean[wrong] / s, "kx", ms=8, mew=1.3,
                    label=f"mechanism misclassified ({int(wrong.sum())})")
    else:
        notes.append("the model predicts no mechanism: no misclassification marks")
    lo, hi = float(np.min(y[fin])) / s, float(np.max(y[fin])) / s
    pad = 0.05 * (hi - lo) if hi > lo else 0.05 * abs(hi) or 0.05
    ax.plot([lo - pad, hi + pad], [lo - pad, hi + pad], "k--", lw=0.8, label="1:1")
    ax.set_xlabel(f"direct {unit}")
    ax.set_ylabel(f"surrogate mean{'' if sd is None else ' +- 2 sd'}, {unit}")
    ax.set_title(f"{head}predicted vs direct on {int(fin.sum())} runs: Q2 "
                 f"{q2(y[fin], mean[fin]):.3f}, RMSE "
                 f"{np.sqrt(np.mean((mean[fin] - y[fin]) ** 2)) / s:.3g}", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    wrote("parity", _save(fig, out, "parity"))

    # 2. population: CDF (with the KS distance) and density by mechanism
    ys = np.sort(y[fin]) / s
    n = y.size
    grid = np.linspace(lo - 3 * pad, hi + 3 * pad, 600)
    with np.errstate(all="ignore"):
        F = np.asarray(dist.cdf(grid * s), float)
        f = np.exp(np.asarray(dist.logpdf(grid * s), float)) * s
    ks = ks_distance(dist, y, data.v_max)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
    a1.step(np.r_[grid[0], ys], np.r_[0.0, np.arange(1, ys.size + 1) / n], where="post",
            color="k", lw=1.6, label=f"direct, {n} runs")
    a1.plot(grid, F, "r-", lw=1.4, label="surrogate predictive population")
    if data.v_max is not None and data.v_max / s <= grid[-1]:
        a1.axvline(data.v_max / s, color="0.5", ls=":", lw=1, label="v_max")
    a1.set_xlabel(unit)
    a1.set_ylabel("CDF")
    a1.set_title(f"{head}population CDF, KS distance {ks:.4f}", fontsize=10)
    a1.legend(fontsize=8)
    a1.grid(alpha=0.3)
    bins = np.linspace(lo - pad, hi + pad, 41)
    width = bins[1] - bins[0]
    stack = [y[fin & (lab == c)] / s for c in classes]
    a2.hist(stack, bins=bins, stacked=True, color=[col[c] for c in classes], alpha=0.6,
            weights=[np.full(v.size, 1.0 / (n * width)) for v in stack],
            label=[f"direct {c}" for c in classes])
    Fb = np.asarray(dist.cdf(bins * s), float)
    a2.stairs(np.diff(Fb) / width, bins, color="r", lw=1.4,
              label="surrogate population, same bins")
    a2.plot(grid, f, "r-", lw=0.5, alpha=0.5, label="surrogate population density")
    a2.set_xlabel(unit)
    a2.set_ylabel("density (per unit of the axis)")
    a2.set_title("held-out histogram by direct mechanism", fontsize=10)
    a2.legend(fontsize=8)
    a2.grid(alpha=0.3)
    wrote("population", _save(fig, out, "population"))

    # 3. POF against margin: surrogate vs direct Monte Carlo with Wilson intervals
    # from a little below the lowest direct speed (no failure there: the Wilson upper
    # bound ~3.8 / n is all a direct Monte Carlo of n runs can say) to the highest
    margins = np.linspace(lo - 0.2 * (hi - lo), hi, max(int(n_margins), 2))
    table = pof_against_margin(dist, y, margins, s)
    report.pof_vs_margin = table
    mg = np.linspace(max(lo - 0.5 * (hi - lo), lo * 0.5 if lo > 0 else lo - 1), hi + pad, 400)
    with np.errstate(all="ignore"):
        ps = np.exp(np.asarray(dist.logcdf(mg * s), float))
    fig, ax = plt.subplots(figsize=(7, 4.8))
    ax.semilogy(mg, ps, "r-", lw=1.4, label="surrogate predictive population")
    d = np.array([r.direct for r in table])
    cl = np.array([r.ci95[0] for r in table])
    cu = np.array([r.ci95[1] for r in table])
    hit = d > 0
    # clipped at 0: at k = n the Wilson upper bound equals d only to rounding
    ax.errorbar(margins[hit], d[hit], yerr=[np.maximum(d[hit] - np.maximum(cl[hit], 1e-300), 0),
                                            np.maximum(cu[hit] - d[hit], 0)],
                fmt="ko", ms=3.5, capsize=2, elinewidth=0.8,
                label=f"direct Monte Carlo ({n} runs), 95 % Wilson")
    if (~hit).any():
        ax.plot(margins[~hit], cu[~hit], "kv", ms=5, mfc="none",
                label="direct: no failure, Wilson upper bound")
    floor = max(min(0.1 / n, float(np.min(ps[ps > 0])) if (ps > 0).any() else 1e-12),
                1e-12)
    ax.set_ylim(floor, 1.5)
    ax.set_xlabel("margin m" if v_ref is not None else f"speed v, {unit}")
    ax.set_ylabel("P[V_f <= m V_D]" if v_ref is not None else "P[V_f <= v]")
    ax.set_title(f"{head}POF against margin", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    wrote("pof", _save(fig, out, "pof"))

    # 4. per-mechanism experts
    why = _experts_figure(model, data, X, y, lab, s, unit, head, out, col)
    if isinstance(why, Path):
        wrote("experts", why)
    else:
        report.skipped["experts"] = why
    return report


def _experts_figure(model: Any, data: Any, X: NDArray[np.float64], y: NDArray[np.float64],
                    lab: NDArray[Any], s: float, unit: str, head: str, out: Path,
                    col: dict[str, Any]) -> Path | str:
    """The per-mechanism expert figure, or the reason it cannot be drawn."""
    experts = getattr(model, "experts_", None)
    classes = [str(c) for c in getattr(model, "classes_", [])]
    if experts is None or not isinstance(model, ExpertsModel):
        return f"{type(model).__name__} has no per-mechanism experts"
    if len(experts) != len(classes):
        return "the model's experts and mechanism classes do not match"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mu, sd = model.expert_predictions(X)
    have = list(data.class_names or [])
    plt = pyplot()
    fig, axes = plt.subplots(1, len(classes), figsize=(5.2 * len(classes), 4.8),
                             squeeze=False)
    for k, (c, ax) in enumerate(zip(classes, axes[0])):
        if data.class_speeds is not None and c in have:
            yk = np.asarray(data.class_speeds[:, have.index(c)], float)
            what = f"direct {c} flutter speed (its own lowest crossing)"
        else:
            yk = np.where(lab == c, y, np.nan)
            what = f"direct flutter speed, runs of critical mechanism {c}"
        ok = np.isfinite(yk)
        crit = ok & (lab == c)
        other = ok & ~crit
        for sel, mk, colour, name in ((crit, "o", col[c], "critical"),
                                      (other, "s", "0.55", "not critical")):
            if sel.any():
                ax.errorbar(yk[sel] / s, mu[sel, k] / s, yerr=2 * sd[sel, k] / s, fmt=mk,
                            ms=3.5, alpha=0.7, elinewidth=0.6, color=colour,
                            mfc=colour if mk == "o" else "none",
                            label=f"{c} {name} ({int(sel.sum())})")
        if ok.any():
            lo, hi = float(np.min(yk[ok])) / s, float(np.max(yk[ok])) / s
            ax.plot([lo, hi], [lo, hi], "k--", lw=0.8)
            qc = q2(yk[crit], mu[crit, k]) if crit.sum() >= 2 else float("nan")
            rm = float(np.sqrt(np.mean((mu[ok, k] - yk[ok]) ** 2))) / s
            ax.set_title(f"{head}{c} expert: Q2 {qc:.3f} on its critical runs,\nRMSE "
                         f"{rm:.3g} on all {int(ok.sum())} runs with a {c} crossing"
                         + (f" ({int((~ok).sum())} without)" if (~ok).any() else ""),
                         fontsize=9)
            ax.legend(fontsize=8)
        else:
            ax.set_title(f"{c} expert: no direct {c} flutter speed in the store", fontsize=9)
        ax.set_xlabel(f"{what}, {unit}", fontsize=8)
        ax.set_ylabel(f"expert prediction +- 2 sd, {unit}", fontsize=8)
        ax.grid(alpha=0.3)
    return _save(fig, out, "experts")


def plot_validation(name: Any, runs: Any, out_dir: str | Path, *,
                    title: str | None = None) -> ValidationPlots:
    """The validation figures of a saved surrogate on a run store (see the module).

    Parameters
    ----------
    name : path or SurrogateArtifact
        Artifact folder (or ``surrogates/NAME``), or a loaded artifact.
    runs : path or TrainingData
        Run store of held-out direct solves (features as the card's), or the same
        store already read (:func:`~flutterrisk.surrogates.artifact.validation_data`).
    out_dir : path
        Directory of the PNG files (created).
    title : str, optional
        Prefix of the titles; default the artifact folder's name.

    Returns
    -------
    ValidationPlots
        As :func:`validation_plots`.

    Raises
    ------
    InputError
        ``out_dir`` an existing file or not writable; the artifact or store unusable
        (:func:`~flutterrisk.surrogates.artifact.validation_data`).
    """
    from flutterrisk.surrogates.artifact import (
        SurrogateArtifact,
        load_surrogate,
        validation_data,
    )

    check_plot_dir(out_dir)
    art = name if isinstance(name, SurrogateArtifact) else load_surrogate(name)
    td = validation_data(art, runs)
    return validation_plots(art.model, td, out_dir,
                            title=art.path.name if title is None else title)


def store_validation_figure(model: Any, data: Any, held: NDArray[np.bool_], split_ok: bool,
                            same_store: bool | None, population: Any, v_dive: float,
                            name: str) -> Any:
    """The main job's surrogate figure: parity, density and CDF on a run store.

    Parameters
    ----------
    model : estimator
        The surrogate (:class:`~flutterrisk.reliability.distributions.SpeedSurrogate`).
    data : TrainingData
        The run store's features and flutter speeds [store velocity unit].
    held : bool array (n_runs,)
        Held-out runs.
    split_ok : bool
        Whether ``held`` is the card's own split (training runs then drawn apart).
    same_store : bool or None
        Whether the artifact was trained on this store.
    population : FlutterSpeedDistribution
        The surrogate's predictive population over the runs' features [store unit].
    v_dive : float
        Dive speed [store velocity unit].
    name : str
        The estimator's name (title).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mean, sd_or_none = _mean_sd(model, data.X)
    sd = np.zeros_like(mean) if sd_or_none is None else sd_or_none
    y = data.y
    n_runs = y.size
    fin = np.isfinite(y)
    cls = np.asarray(data.mechanism).astype(str)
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
            a1.errorbar(y[mm] / v_dive, mean[mm] / v_dive, yerr=2 * sd[mm] / v_dive, fmt=mk,
                        ms=4, alpha=0.6, label=f"{lab}: {c} ({int(mm.sum())})",
                        elinewidth=0.5)
    lo, hi = np.nanmin(y[fin]) / v_dive, np.nanmax(y[fin]) / v_dive
    a1.plot([lo, hi], [lo, hi], "k--", lw=0.8)
    a1.set_xlabel("direct solve V_f / V_D")
    a1.set_ylabel("surrogate mean +- 2 sd, / V_D")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    ys = np.sort(y[fin]) / v_dive
    grid = np.linspace(ys[0] - 0.02, ys[-1] + 0.02, 400)
    # density: the direct solves' histogram by mechanism (stacked, as a share of all
    # runs) against the surrogate population's density, where the two modes show
    bins = np.linspace(grid[0], grid[-1], 36)
    names = sorted(set(cls[fin]))
    a2.hist([y[fin & (cls == c)] / v_dive for c in names], bins=bins, stacked=True,
            weights=[np.full(int((fin & (cls == c)).sum()), 1.0 / (ys.size * np.diff(bins)[0]))
                     for c in names], alpha=0.6, label=[f"direct: {c}" for c in names])
    a2.plot(grid, v_dive * np.asarray(population.pdf(grid * v_dive)), "r-",
            label="surrogate population density")
    a2.set_xlabel("V_f / V_D")
    a2.set_ylabel("density (per unit V_f / V_D)")
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3)
    a3.step(ys, np.arange(1, ys.size + 1) / ys.size, where="post", color="k",
            label="direct solves")
    a3.plot(grid, population.cdf(grid * v_dive), "r-", label="surrogate predictive population")
    a3.set_xlabel("V_f / V_D")
    a3.set_ylabel("CDF")
    a3.legend(fontsize=8)
    a3.grid(alpha=0.3)
    fig.suptitle(f"Surrogate {name} on {n_runs} runs")
    return fig
