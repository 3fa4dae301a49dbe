"""Figures of the Bayesian layer (matplotlib, Agg-safe; each returns the Figure).

:func:`plot_tested_aircraft`: the GVT figure of the job's report, the tested aircraft's
flutter speed: its prior (the surrogate's population), the posterior from the flight
tests alone (NUTS, with the exact quadrature beside it), the posterior with the
ground-vibration test, and the direct chain's truth.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["plot_tested_aircraft"]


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
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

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
