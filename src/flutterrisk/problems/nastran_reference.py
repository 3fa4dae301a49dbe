"""NASTRAN's printed flutter results as a :class:`~flutterrisk.flutter.results.FlutterSolution`.

Formerly ``flutterrisk.io.f06.summaries_to_solution``; it lives above ``flutter``
in the layer order (docs/DESIGN.md, "Architecture") because it builds a flutter
result from what the f06 reader returns, and ``io`` imports nothing above it.
"""

from __future__ import annotations

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.flutter.results import FlutterPoint, FlutterSolution
from flutterrisk.io.f06 import F06FlutterSummary, flutter_crossings

__all__ = ["summaries_to_solution"]


def summaries_to_solution(summaries: list[F06FlutterSummary], density: float = float("nan"),
                          mode_names: tuple[str, ...] = ()) -> FlutterSolution:
    """NASTRAN's V-g table of one flight condition as a :class:`FlutterSolution`.

    For overlaying NASTRAN's printed results on ours (e.g. in
    :func:`flutterrisk.flutter.plotting.plot_vg`). Points are the damping
    crossings of :func:`~flutterrisk.io.f06.flutter_crossings` with a dynamic (``f > 0``) frequency;
    mechanism labels are not known from the summary.

    Parameters
    ----------
    summaries : list of F06FlutterSummary
        The blocks of one subcase / Mach / density (``POINT = 1 .. n``), each with
        the same velocities.
    density : float
        Air density to record [kg/m^3 or deck units] (the f06 gives only the ratio).
    mode_names : tuple of str
        Branch labels.

    Returns
    -------
    FlutterSolution
        The V-g-f table with NASTRAN's crossings.

    Raises
    ------
    InputError
        If the summaries are empty or their velocity columns differ.
    """
    if not summaries:
        raise InputError("summaries_to_solution needs at least one flutter summary")
    ss = sorted(summaries, key=lambda s: s.point)
    v = ss[0].velocity
    for s in ss[1:]:
        if s.velocity.shape != v.shape or not np.allclose(s.velocity, v, rtol=1e-6):
            raise InputError(
                f"flutter summaries of {s.provenance()} and {ss[0].provenance()} have "
                "different velocities; pass the blocks of one flight condition"
            )
    kind = "k" if ss[0].method in ("K", "KE") else "pk"
    cr = [c for c in flutter_crossings(ss) if c.f_interp > 0.0]
    points = [FlutterPoint(c.v_interp, c.f_interp, density, c.mach, c.point,
                           f"NASTRAN POINT {c.point}") for c in cr]
    return FlutterSolution(
        method=f"NASTRAN {ss[0].method}",
        velocities=v.copy(),
        density=density,
        mach=float(ss[0].mach),
        damping=np.stack([s.damping for s in ss]),
        frequency_hz=np.stack([s.frequency for s in ss]),
        eigenvalues=np.stack([s.eigenvalues for s in ss]),
        points=sorted(points, key=lambda p: p.velocity),
        v_max=float(np.max(v)),
        branch_velocities=np.stack([s.velocity for s in ss]) if kind == "k" else None,
        mode_names=mode_names,
    )
