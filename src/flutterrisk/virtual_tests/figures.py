"""Figures of the virtual tests (matplotlib, imported lazily)."""

from __future__ import annotations

from typing import Any

import numpy as np
import xarray as xr

__all__ = [
    "flutter_speed_by_mechanism",
]


def flutter_speed_by_mechanism(ds: xr.Dataset, v_dive: float, design_margin: float) -> Any:
    """Histogram and CDF of ``V_f / V_D`` per mechanism class of a run store.

    Parameters
    ----------
    ds : xarray.Dataset
        The run store (``flutter_speed``, ``mechanism_class``).
    v_dive : float
        Dive speed [store velocity unit].
    design_margin : float
        Nominal ``V_f / V_D``, drawn dashed.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    v = ds["flutter_speed"].values
    cls = ds["mechanism_class"].values.astype(str)
    ok = np.isfinite(v)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    x = v[ok] / v_dive
    bins = np.linspace(x.min(), x.max(), 30)
    for c in sorted(set(cls[ok])):
        xc = np.sort(v[ok & (cls == c)] / v_dive)
        a1.hist(xc, bins=bins, alpha=0.6, label=f"{c} ({xc.size})")
        a2.step(xc, np.arange(1, xc.size + 1) / x.size, where="post", label=f"{c}")
    xs = np.sort(x)
    a2.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post", color="k", label="all")
    a2.axvline(design_margin, color="r", ls="--", lw=0.8, label="nominal")
    a1.axvline(design_margin, color="r", ls="--", lw=0.8)
    a1.set_xlabel("V_f / V_D")
    a1.set_ylabel("runs")
    a2.set_xlabel("V_f / V_D")
    a2.set_ylabel("CDF (by mechanism: share of all runs)")
    for a in (a1, a2):
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.suptitle(f"Virtual tests: {x.size} runs with flutter")
    return fig
