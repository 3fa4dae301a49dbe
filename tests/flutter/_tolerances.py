"""Tolerances of the p-k crossings, derived from the solvers' own (docs/DESIGN.md,
"Tolerances in tests"): what one path's stopping rules leave open, relative to V."""

from __future__ import annotations

import inspect

from flutterrisk.flutter.batch import solve_batch
from flutterrisk.flutter.pk import solve_pk

#: Newton step tolerances on the roots: the batch kernel's refinement (``tol / 10``) and
#: solve_pk's (``tol``, also Brent's relative ``xtol`` on the crossing)
BATCH_NEWTON = 0.1 * inspect.signature(solve_batch).parameters["tol"].default
PK_TOL = inspect.signature(solve_pk).parameters["tol"].default


def batch_error(speed_tol: float, v_dg_dv: float) -> float:
    """Relative error of one batch-kernel crossing refined to ``speed_tol``.

    Its regula falsi stops once a step moves the crossing by <= 0.1 speed_tol
    (``_kernels._refine_root``), and a Newton tolerance ``t`` on the root leaves
    ``g = 2 Re p / Im p`` uncertain by ``2 t``, i.e. the crossing by ``2 t / (V dg/dV)``
    (``v_dg_dv``: the crossing's slope, e.g. ``velocity * damping_slope`` of solve_pk's
    point).
    """
    return 0.1 * speed_tol + 2 * BATCH_NEWTON / v_dg_dv


def pk_error(v_dg_dv: float) -> float:
    """The same for solve_pk: Brent to ``xtol = tol V``, Newton to ``tol``."""
    return PK_TOL + 2 * PK_TOL / v_dg_dv
