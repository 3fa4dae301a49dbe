"""Figures of the life layer (matplotlib, drawn on a given or new figure).

:func:`damage_effect_figure`: paired damage runs against the damage surrogate;
:func:`life_inspection_figure`: the life stage's POF versus the inspection interval.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from flutterrisk.errors import InputError

__all__ = [
    "damage_effect_figure",
    "life_inspection_figure",
]


def damage_effect_figure(binned: Sequence[dict[str, Any]], title: str = "") -> Any:
    """Direct paired runs against the damage surrogate, by zone and size.

    Parameters
    ----------
    binned : sequence of dict
        The damage surrogate card's ``binned`` entries: per zone and size bin (mm,
        unrepaired damages) ``n``, ``direct_mean``, ``direct_min``, ``direct_max``
        (paired runs ``V_damaged / V_undamaged``) and ``surrogate_mean`` (the
        surrogate on the same damages).
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    rows = list(binned)
    if not rows:
        raise InputError("damage-effect figure: the surrogate card has no binned paired runs")
    zones = list(dict.fromkeys(r["zone"] for r in rows))
    fig, axs = plt.subplots(1, len(zones), figsize=(2.6 * len(zones) + 1, 3.8), sharey=True,
                            squeeze=False)
    for ax, z in zip(axs[0], zones, strict=True):
        rz = [r for r in rows if r["zone"] == z]
        mid = np.array([0.5 * (r["size_mm"][0] + r["size_mm"][1]) for r in rz])
        dm = 100 * (np.array([r["direct_mean"] for r in rz]) - 1)
        lo = 100 * (np.array([r["direct_min"] for r in rz]) - 1)
        hi = 100 * (np.array([r["direct_max"] for r in rz]) - 1)
        sm = 100 * (np.array([r["surrogate_mean"] for r in rz]) - 1)
        ax.fill_between(mid, lo, hi, color="0.85", label="direct, min-max")
        ax.plot(mid, dm, "ko-", ms=4, label="direct, mean")
        ax.plot(mid, sm, "r^--", ms=4, label="surrogate, mean")
        ax.set_title(z.replace("_", " "), fontsize=9)
        ax.set_xlabel("size (mm)")
        ax.grid(alpha=0.3)
    axs[0][0].set_ylabel("V_damaged / V_undamaged - 1 (%)")
    axs[0][0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def life_inspection_figure(result: Any) -> Any:
    """Life POF versus the instrumental inspection interval (the tested fleet, posterior of
    ``Y``), with the visual-only programme and the POF without damage as lines.

    Parameters
    ----------
    result : ServiceLifePof
        From :func:`flutterrisk.life.service_life.service_life_pof` (``inspection`` rows:
        ``instrumental_interval_fh`` in flight hours, ``pof``, ``pof_se``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    rows = result.inspection
    fig, ax = plt.subplots(figsize=(7, 4.3))
    per = [r for r in rows if r["instrumental_interval_fh"] is not None]
    p = np.array([r["pof"] for r in per])
    se = np.array([r["pof_se"] for r in per])
    ax.errorbar([r["instrumental_interval_fh"] for r in per], p,
                yerr=np.vstack([np.minimum(2 * se, 0.9 * p), 2 * se]), fmt="b-o", capsize=3,
                label="visual + instrumental (+-2 SE)")
    ax.axhline(rows[0]["pof"], color="r", ls="--", label="visual only")
    ax.axhline(result.no_damage_pof, color="k", ls=":", label="no damage")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("instrumental inspection interval (flight hours)")
    ax.set_ylabel("life POF (flaps retracted)")
    ax.set_title("Life POF vs inspection interval, tested fleet (posterior of Y)", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig
