"""Figures of the Bayesian layer (matplotlib, Agg-safe; each returns the Figure).

:func:`plot_tested_aircraft`: the GVT figure of the job's report, the tested aircraft's
flutter speed: its prior (the surrogate's population), the posterior from the flight
tests alone (NUTS, with the exact quadrature beside it), the posterior with the
ground-vibration test, and the direct chain's truth.

:func:`fleet_cdfs_figure`, :func:`fleet_trace_figure`, :func:`fleet_rank_figure`: the
fleet stage's figures of a :class:`~flutterrisk.bayes.fleet_pof.FleetPof`;
:func:`pof_versus_margin_figure`: the margins stage's (:mod:`flutterrisk.bayes.margins`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.flutter.plotting import pyplot

__all__ = ["RANK_PLOT_AIRCRAFT", "fleet_cdfs_figure", "fleet_rank_figure", "fleet_trace_figure",
           "plot_tested_aircraft", "pof_versus_margin_figure", "rank_aircraft"]


def _kde(draws: np.ndarray, grid: np.ndarray) -> np.ndarray:
    from scipy import stats

    return np.asarray(stats.gaussian_kde(draws)(grid), dtype=float)


def plot_tested_aircraft(result: Any, path: str | Path | None = None, *,
                         v_unit: str = "deck units", v_d: float | None = None) -> Any:
    """The GVT figure: prior, posterior without and with the GVT, truth.

    Parameters
    ----------
    result : TestedAircraftResult
        From :func:`flutterrisk.bayes.tested_aircraft.tested_aircraft_posterior`.
    path : path, optional
        PNG to write (dpi 110).
    v_unit : str
        Velocity unit of the deck (axis label).
    v_d : float, optional
        Dive speed: when given, the axis is ``V / V_D``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = pyplot()
    scale = 1.0 if v_d is None else 1.0 / float(v_d)
    grid_v, prior_d, exact_d = (np.asarray(a, dtype=float) for a in result.grid)
    fits = result.fits
    lo = [result.prior["ci_low"]] + [f.flutter_speed["ci_low"] for f in fits]
    hi = [result.prior["ci_high"]] + [f.flutter_speed["ci_high"] for f in fits]
    if result.truth is not None:
        lo.append(result.truth["flutter_speed"])
        hi.append(result.truth["flutter_speed"])
    span = max(hi) - min(lo)
    a, b = min(lo) - 0.6 * span, max(hi) + 0.6 * span
    g = np.linspace(a, b, 600)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2),
                                 gridspec_kw={"width_ratios": [2.2, 1]})
    ax.plot(g * scale, np.interp(g, grid_v, prior_d) / scale, color="0.4", lw=1.5,
            label=f"prior: surrogate population ({result.prior.get('n_population', '?')} members)")
    palette = {"flight tests": "tab:blue", "flight tests + GVT": "tab:red"}
    colors = tuple(palette.get(f.label, "tab:green") for f in fits)
    for f, c in zip(fits, colors):
        ax.plot(g * scale, _kde(f.draws, g) / scale, color=c, lw=1.8,
                label=f"posterior, {f.label} (NUTS)")
    if fits and exact_d.any():
        ax.plot(g * scale, np.interp(g, grid_v, exact_d) / scale, color="tab:blue", ls=":",
                lw=1.2, label="posterior, flight tests (quadrature on the population)")
    if result.truth is not None:
        ax.axvline(result.truth["flutter_speed"] * scale, color="k", ls="--", lw=1.2,
                   label=f"truth: direct chain ({result.truth['mechanism_class']})")
    ax.set_xlim(a * scale, b * scale)
    ax.set_xlabel("flutter speed V" + (" / V_D" if v_d else f" [{v_unit}]")
                  + " of the tested aircraft (analysis, before Y)")
    ax.set_ylabel("density")
    ax.legend(fontsize=7, loc="upper left")
    ax.grid(alpha=0.3)
    # right: the intervals
    rows = [("prior", result.prior, "0.4")] + [(f.label, f.flutter_speed, c)
                                               for f, c in zip(fits, colors)]
    for i, (_lab, st, c) in enumerate(rows):
        bx.plot([st["ci_low"] * scale, st["ci_high"] * scale], [i, i], color=c, lw=3)
        bx.plot(st["median"] * scale, i, "o", color=c)
    if result.truth is not None:
        bx.axvline(result.truth["flutter_speed"] * scale, color="k", ls="--", lw=1.2)
    bx.set_xlim((min(lo) - 0.08 * span) * scale, (max(hi) + 0.08 * span) * scale)
    bx.set_yticks(range(len(rows)), [r[0] for r in rows], fontsize=8)
    bx.set_ylim(-0.6, len(rows) - 0.4)
    bx.invert_yaxis()
    bx.set_xlabel(f"median and {100 * result.ci:.0f} % interval")
    bx.grid(alpha=0.3, axis="x")
    fig.suptitle("Tested aircraft: what the ground-vibration test adds", fontsize=10)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


#: most aircraft whose X gets a panel of the rank plot (ArviZ draws one panel per scalar
#: and refuses more than 40; a dozen is what a reader can look at)
RANK_PLOT_AIRCRAFT = 8


def rank_aircraft(post: Any) -> tuple[list[Any] | None, int]:
    """The tested fleet's aircraft whose ``x`` the rank plot draws, and how many it has.

    None (draw every one) up to :data:`RANK_PLOT_AIRCRAFT` aircraft; else that many
    with the highest rank-normalised r_hat, the worst mixed, in aircraft order.

    Parameters
    ----------
    post : xarray.Dataset
        The posterior group (variable ``x``, dims ``aircraft`` and, with several
        fleets, ``fleet`` with a ``"tested"`` entry).

    Returns
    -------
    shown : list or None
        The aircraft to draw (None: every one).
    n_x : int
        The tested fleet's aircraft (0 without ``x``).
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


def fleet_cdfs_figure(result: Any, tests: Sequence[Mapping[str, Any]]) -> Any:
    """The fleet stage's prior versus posterior figure.

    Left: the tested fleet's ``Y`` (units of the certification margin times V_D), prior
    CDF, PyMC posterior CDF, the grid posterior's 5/50/95 % and the flight tests' values.
    Right: the METHOD.md sec. 5 Monte Carlo population's ``X`` before and after the flight
    tests (log CDF).

    Parameters
    ----------
    result : FleetPof
        From :func:`flutterrisk.bayes.fleet_pof.fleet_pof`.
    tests : sequence of dict
        The flight tests (``measured`` or ``no_flutter_up_to``, units of ``Y``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from scipy import stats

    plt = pyplot()

    case, pop, post = result.case, result.population, result.idata.posterior
    s = result.to_dict()
    grid, bayes = s["grid"], s["bayes"]
    fleets, aircraft = s["monte_carlo"]["fleets"], s["monte_carlo"]["aircraft"]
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
    for t in tests:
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
    a2.set_title(f"Monte Carlo population, {fleets} x {aircraft}", fontsize=10)
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3, which="both")
    return fig


def fleet_trace_figure(result: Any) -> Any:
    """ArviZ trace of the tested fleet's free variables (``y``, ``x``).

    Parameters
    ----------
    result : FleetPof
        The fleet stage's result (:class:`~flutterrisk.bayes.fleet_pof.FleetPof`).

    Returns
    -------
    matplotlib.figure.Figure
        The figure.
    """
    from flutterrisk.bayes import compat

    post = result.idata.posterior
    tv = [v for v in ("y", "x") if v in post]  # the free variables (POFs derive from them)
    return compat.trace_figure(result.idata, tv, figsize=(10, 2.4 * len(tv)))


def fleet_rank_figure(result: Any) -> tuple[Any, list[Any] | None, int]:
    """ArviZ rank plot of ``y`` and of the tested aircraft's ``x`` (at most
    :data:`RANK_PLOT_AIRCRAFT` of them, :func:`rank_aircraft`).

    Parameters
    ----------
    result : FleetPof
        The fleet stage's result (:class:`~flutterrisk.bayes.fleet_pof.FleetPof`).

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure.
    shown : list or None
        The aircraft drawn (None: every one).
    n_x : int
        The tested fleet's aircraft.
    """
    from flutterrisk.bayes import compat

    idata = result.idata
    post = idata.posterior
    tv = [v for v in ("y", "x") if v in post]
    shown, n_x = rank_aircraft(post)
    coords: dict[str, Any] = {"fleet": ["tested"]} if "fleet" in post["y"].dims else {}
    if shown is not None:
        coords["aircraft"] = shown
    n_panels = 1 + (n_x if shown is None else len(shown))
    fig = compat.rank_figure(idata, tv, figsize=(10, 2.6 * min(n_panels, 4)), coords=coords)
    return fig, shown, n_x


def pof_versus_margin_figure(result: Any, design_margin: float) -> Any:
    """The margins stage's figure: POF versus the design margin factor (log scale).

    Only resolved POFs are drawn as values (:func:`flutterrisk.bayes.margins.
    reported_value`: covered by the validation runs, or resolved by active learning, the
    latter as stars with their 2-c.o.v. bar); a POF marked not resolved is an open
    circle on the lower edge of the axis in its line's colour (one legend entry says
    so), and breaks its line.

    Parameters
    ----------
    result : MarginsPof
        From :func:`flutterrisk.bayes.margins.pof_versus_margin`.
    design_margin : float
        The nominal design's margin factor ``V_f / V_D`` (a grey line when in range).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    from flutterrisk.bayes.margins import reported_value

    rows = result.rows
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    ms = np.array([r["margin"] for r in rows], dtype=float)
    tiny = 1e-300

    def vals(key: str) -> np.ndarray:
        out = [reported_value(r, key) for r in rows]
        return np.array([np.nan if v is None else max(v, tiny) for v in out])

    unresolved: list[tuple[float, str]] = []
    # the columns' open circles side by side around their margin
    dx = 0.006 * (float(ms[-1] - ms[0]) or 1.0)

    def note(key: str, color: str) -> None:
        v = vals(key)
        j = len({c for _, c in unresolved} | {color}) - 1
        unresolved.extend((float(m) + (j - 2.5) * dx, color) for m in ms[np.isnan(v)])

    def line(key: str, style: str, label: str, color: str) -> None:
        ax.semilogy(ms, vals(key), style, label=label, color=color)
        note(key, color)

    line("pof_fleet_prior_quadrature", "-o", "fleet, prior of Y ([E10] quadrature)", "b")
    line("pof_life_undamaged", "--", "life, no damage, prior of Y (quadrature)", "g")
    p = vals("pof_life_damaged")
    se = np.array([r["pof_life_damaged_se"] for r in rows], dtype=float)
    ax.errorbar(ms, p, yerr=np.vstack([np.minimum(2 * se, 0.9 * p), 2 * se]), fmt="-s",
                color="r", capsize=3,
                label="life with damage, inspections, repair, prior of Y (+-2 SE)")
    note("pof_life_damaged", "r")
    # [E9] at Y = 1: the covered quadrature as a line, active-learning values as stars
    e9 = vals("pof_e9_y1")
    al = np.array([(r.get("resolution") or {}).get("pof_e9_y1", {}).get("status")
                   == "active_learning" for r in rows], dtype=bool)
    ax.semilogy(ms, np.where(al, np.nan, e9), "k:",
                label="comparison: [E9] at Y = 1 (no systemic error)")
    if al.any():
        cv = np.array([(r["resolution"]["pof_e9_y1"]["active_learning"] or {}).get("cov", 0.0)
                       if a else 0.0 for r, a in zip(rows, al, strict=True)])
        ax.errorbar(ms[al], e9[al], yerr=np.vstack([np.minimum(2 * cv[al], 0.9) * e9[al],
                                                   2 * cv[al] * e9[al]]),
                    fmt="k*", ms=9, capsize=3,
                    label="[E9] at Y = 1, active learning on the direct chain (+-2 c.o.v.)")
    note("pof_e9_y1", "k")
    for key, style, color, label in (
            ("pof_fleet_analysis_only", ":^", "c", "fleet MC (Normal X), analysis only"),
            ("pof_fleet_flight_tested", "-.v", "m", "fleet MC (Normal X), after flight tests")):
        line(key, style, f"{label}: median, 5-95 % band", color)
        ok = ~np.isnan(vals(key))
        ax.fill_between(ms, [max(r[key + "_band"][0], tiny) for r in rows],
                        [max(r[key + "_band"][1], tiny) for r in rows], where=ok,
                        color=color, alpha=0.12)
    if unresolved:
        lo = ax.get_ylim()[0]
        for i, (m, c) in enumerate(unresolved):
            ax.semilogy([m], [lo], "o", mfc="none", mec=c, ms=7, clip_on=False,
                        label="not resolved: not drawn as a value (open circle on the "
                              "axis floor)" if i == 0 else None)
        ax.set_ylim(bottom=lo)
    m_d = design_margin
    inside = ms[0] <= m_d <= ms[-1]
    if inside:  # else the line would stretch the axis over margins without a point
        ax.axvline(m_d, color="0.5", lw=0.8, ls="--")
    ax.set_xlabel("design margin factor V_f / V_D")
    ax.set_ylabel("POF (flaps retracted)")
    ax.set_title("POF versus design margin" + ("" if inside else
                 f" (the design's {m_d:.3f} is above the range)"), fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6.5, loc="best")
    return fig
