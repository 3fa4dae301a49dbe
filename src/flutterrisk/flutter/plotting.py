"""V-g and V-f diagrams of flutter solutions (matplotlib, Agg backend).

:func:`pyplot` and :func:`save_figure` are the one way the package's figure writers get
``matplotlib.pyplot`` (Agg unless a backend is already chosen) and write a PNG.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.flutter.results import FlutterSolution

__all__ = ["FIGURE_DPI", "plot_vg", "pyplot", "save_figure"]

#: resolution of the PNGs of :func:`save_figure` [dots per inch]
FIGURE_DPI = 110


def pyplot() -> Any:
    """``matplotlib.pyplot``, on the Agg backend unless one is already in use.

    Returns
    -------
    module
        ``matplotlib.pyplot``.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path, dpi: int = FIGURE_DPI) -> Path:
    """Lay out ``fig``, write it to ``path`` and close it.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    path : str or Path
        The image file (its suffix names the format).
    dpi : int
        Resolution [dots per inch].

    Returns
    -------
    Path
        ``path``.
    """
    out = Path(path)
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    pyplot().close(fig)
    return out


def plot_vg(
    solutions: FlutterSolution | Sequence[FlutterSolution],
    path: str | Path,
    *,
    title: str | None = None,
    labels: Sequence[str] | None = None,
    velocity_unit: str = "m/s",
    g_limits: tuple[float, float] | None = None,
    velocity_scale: float = 1.0,
    frequency_scale: float = 1.0,
    frequency_unit: str = "Hz",
) -> Path:
    """Draw the damping (V-g) and frequency (V-f) diagrams of one or more solutions.

    Parameters
    ----------
    solutions : FlutterSolution or sequence of FlutterSolution
        Solutions to draw; several (e.g. p-k and state-space, or two subcases)
        share the axes, with line styles per solution and colours per branch.
    path : str or Path
        Output image (``.png``, ``.pdf``, ``.svg``).
    title : str, optional
        Figure title.
    labels : sequence of str, optional
        One label per solution (default: the method names).
    velocity_unit : str
        Axis label unit.
    g_limits : (float, float), optional
        Damping axis limits; default clips to [-0.5, 0.3] around the data.
    velocity_scale, frequency_scale : float
        Factors applied to speeds and to frequencies in Hz before plotting (e.g.
        ``1/(b omega_theta)`` and ``2 pi/omega_theta`` for reduced units).
    frequency_unit : str
        Frequency axis label unit.

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    InputError
        If there is nothing to plot or the file type is not supported.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    sols = [solutions] if isinstance(solutions, FlutterSolution) else list(solutions)
    if not sols:
        raise InputError("plot_vg needs at least one FlutterSolution")
    out = Path(path)
    if out.suffix.lower() not in (".png", ".pdf", ".svg"):
        raise InputError(f"plot file {str(out)!r} must end in .png, .pdf or .svg")
    if labels is not None and len(labels) != len(sols):
        raise InputError(f"labels has {len(labels)} entries for {len(sols)} solutions")
    styles = ["-", "--", ":", "-."]
    fig, (ax_g, ax_f) = plt.subplots(2, 1, sharex=True, figsize=(8.0, 8.0))
    cmap = plt.get_cmap("tab10")
    gmin, gmax = 0.0, 0.0
    for s_i, sol in enumerate(sols):
        lab = labels[s_i] if labels is not None else sol.method
        ls = styles[s_i % len(styles)]
        n = sol.damping.shape[0]
        for i in range(n):
            v = (sol.branch_velocities[i] if sol.branch_velocities is not None
                 else sol.velocities) * velocity_scale
            g = sol.damping[i]
            f = sol.frequency_hz[i] * frequency_scale
            ok = np.isfinite(v) & np.isfinite(g) & np.isfinite(f)
            if not np.any(ok):
                continue
            name = sol.mode_names[i] if i < len(sol.mode_names) else f"mode {i + 1}"
            lbl = f"{i + 1}: {name}" if s_i == 0 else None
            ax_g.plot(v[ok], g[ok], ls, color=cmap(i % 10), lw=1.3, label=lbl)
            ax_f.plot(v[ok], f[ok], ls, color=cmap(i % 10), lw=1.3)
            gmin = min(gmin, float(np.min(g[ok])))
            gmax = max(gmax, float(np.max(g[ok])))
        for p_i, p in enumerate(sol.points):
            mk = "o" if p.kind == "flutter" else "s"
            pv = p.velocity * velocity_scale
            ax_g.plot([pv], [0.0], mk, color="k", ms=7, mfc="none")
            ax_f.plot([pv], [p.frequency_hz * frequency_scale], mk, color="k", ms=7, mfc="none")
            ax_g.annotate(f"{lab}: {p.kind} {pv:.4g}", (pv, 0.0),
                          textcoords="offset points", xytext=(4, 6 + 11 * ((p_i + s_i) % 3)),
                          fontsize=8)
    ax_g.axhline(0.0, color="0.3", lw=0.8)
    if g_limits is None:
        g_limits = (max(gmin, -0.5) - 0.02, min(gmax, 0.3) + 0.02)
    ax_g.set_ylim(*g_limits)
    ax_g.set_ylabel("damping g")
    ax_f.set_ylabel(f"frequency [{frequency_unit}]")
    ax_f.set_xlabel(f"velocity [{velocity_unit}]")
    ax_g.grid(True, alpha=0.3)
    ax_f.grid(True, alpha=0.3)
    ax_g.legend(fontsize=7, ncol=2, loc="lower left")
    if len(sols) > 1:
        handles = [plt.Line2D([], [], color="k", ls=styles[i % len(styles)])
                   for i in range(len(sols))]
        ax_f.legend(handles, labels or [s.method for s in sols], fontsize=8, loc="upper left")
    fig.suptitle(title or "V-g / V-f")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
