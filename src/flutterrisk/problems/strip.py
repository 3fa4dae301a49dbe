"""Strip theory: Theodorsen's section aerodynamics integrated over a beam wing's span.

Each spanwise strip of a :class:`~flutterrisk.structures.beam.BeamWing` is a
typical section about the wing's elastic axis (Theodorsen's ``a`` from the
elastic-axis chord fraction), moving with the local plunge ``h(y)`` and twist
``theta(y)`` of the modes. The generalised aerodynamic forces are

    Q_ij(ik) = integral over the span of  phi_i(y)^T  Q_s(ik)  phi_j(y)  dy,

with ``phi = (h, theta)`` of the mode shapes and ``Q_s`` the 2x2 section matrix
of :func:`flutterrisk.aero.theodorsen.section_gaf_matrix` (per unit span,
``f = q Q x``). No tip-loss or compressibility correction is applied (as in
Goland's solution).

It combines a structure (``structures.beam``) with aerodynamics (``aero.theodorsen``),
so it is a problem builder (formerly ``flutterrisk.aero.strip``).
"""

from __future__ import annotations

import numpy as np

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.theodorsen import default_k_grid, section_gaf_matrix
from flutterrisk.errors import InputError
from flutterrisk.structures.beam import (
    GAUSS_POINTS,
    GAUSS_WEIGHTS,
    BeamModes,
    BeamWing,
    shape_functions,
)

__all__ = ["modal_strip_integrals", "strip_gaf"]


def modal_strip_integrals(wing: BeamWing, modes: BeamModes) -> np.ndarray:
    """Span integrals ``I[r, s] = int phi_r phi_s^T dy`` for ``r, s`` in (h, theta).

    Parameters
    ----------
    wing : BeamWing
        The beam wing (its span).
    modes : BeamModes
        Its natural modes (plunge and twist shapes).

    Returns
    -------
    ndarray
        Shape ``(2, 2, n_modes, n_modes)``: ``I[0, 0]`` = int h_i h_j, ``I[0, 1]`` =
        int h_i theta_j, ... [m^3, m^2, m].
    """
    y = modes.nodes
    n = modes.shapes.shape[1]
    out = np.zeros((2, 2, n, n))
    xi = 0.5 * (GAUSS_POINTS + 1.0)
    for e in range(y.size - 1):
        le = y[e + 1] - y[e]
        wq = 0.5 * GAUSS_WEIGHTS * le
        nh, _, nt, _ = shape_functions(xi, le)
        sh = modes.shapes[modes.element_dofs(e)]
        phi = np.stack([nh @ sh, nt @ sh])  # (2, nq, n)
        out += np.einsum("q,rqi,sqj->rsij", wq, phi, phi)
    return out


def strip_gaf(wing: BeamWing, modes: BeamModes | None = None, k: np.ndarray | None = None,
              mach: float = 0.0, name: str = "") -> GAFTable:
    """Modal ``Q(ik)`` of a beam wing by Theodorsen strip theory.

    Parameters
    ----------
    wing : BeamWing
        Geometry (chord, elastic axis) and structure.
    modes : BeamModes, optional
        Modes to project on; ``wing.modes()`` (6 modes) when omitted.
    k : array_like, optional
        Reduced frequencies on ``b = chord / 2``; :func:`default_k_grid` by default.
    mach : float
        Recorded in the table only (incompressible theory).
    name : str
        Table label.

    Returns
    -------
    GAFTable
        ``(n_k, n_modes, n_modes)`` on the wing's semichord.
    """
    if modes is None:
        modes = wing.modes()
    kk = default_k_grid() if k is None else np.asarray(k, dtype=float)
    if kk.ndim != 1 or kk.size < 1:
        raise InputError(f"k must be a 1-D array of reduced frequencies, got shape {kk.shape}")
    qs = section_gaf_matrix(kk, wing.a, wing.semichord)  # (nk, 2, 2)
    integ = modal_strip_integrals(wing, modes)
    q = np.einsum("krs,rsij->kij", qs, integ)
    return GAFTable(kk, q, wing.semichord, mach, name or f"strip theory, {wing.name}")
