"""CSHEAR / PSHEAR shear panel: a quadrilateral that carries in-plane shear only.

Formulation
-----------
NASTRAN's CSHEAR (after Garvey, 1951) carries shear flows along its four edges and
no direct stress unless the PSHEAR effectiveness factors F1/F2 add edge rods (not
modelled: :class:`~flutterrisk.io.material_cards.PShear` has no F1/F2, and the
reader must reject a PSHEAR with F1 or F2 non-zero). The single generalised force
is the shear flow ``q``; the edge forces ``F_k = s_k c_k q e_k`` (``e_k`` the edge
vector G_i -> G_j, ``s = (-1, +1, -1, +1)`` for edges 12, 23, 34, 41) are made
self-equilibrated (force and moment) by the edge factors ``c_k`` (the null vector
of the 3x4 equilibrium matrix, normalised to a perimeter-weighted mean of 1; all
``c_k = 1`` for a parallelogram). Its conjugate deformation is the work of the edge
forces on the mean edge displacements::

    delta = sum_k s_k c_k e_k . (u_i + u_j) / 2,     K = (G t / A) g g^T

(``delta = g . u``). For a parallelogram ``delta = A gamma`` and the energy is
``q^2 A / (2 G t)`` exactly (uniform shear flow, Garvey); for a tapered panel the
edge flows follow the equilibrium factors while the flexibility ``A / (G t)`` is the
parallelogram one (an approximation of second order in the taper). The stiffness
has rank 1 and is rigid-body free by construction (the edge forces are in
equilibrium); extension and out-of-plane motions are left to the surrounding
rods/beams, as for NASTRAN's CSHEAR without F1/F2.

The element plane and axes are the CQUAD4 ones (diagonal bisector, grids projected
on the mean plane); only the translations T1..T3 get stiffness and mass, as in
NASTRAN (the CSHEAR has no rotational DOF). Mass: ``(rho t + NSM)`` per area,
consistent (bilinear, 2x2 Gauss) or lumped (a quarter of the panel mass per grid).
"""

from __future__ import annotations

import numpy as np

from flutterrisk.errors import DeckError, InputError
from flutterrisk.io.material_cards import Mat1, PShear
from flutterrisk.structures.fe import _shell_kernels as _k

__all__ = ["cshear_matrices", "cshear_matrices_batch"]

_XI = np.array([-1.0, 1.0, 1.0, -1.0])
_ETA = np.array([-1.0, -1.0, 1.0, 1.0])
_G = 1.0 / np.sqrt(3.0)


def _frame(xyz: np.ndarray, eid: int | None) -> tuple[np.ndarray, np.ndarray]:
    lam = np.empty((3, 3))
    xl = np.empty(4)
    yl = np.empty(4)
    if _k._frame(np.ascontiguousarray(xyz, dtype=float), 4, lam, xl, yl) == 0.0:
        raise DeckError("degenerate geometry (zero area or coincident grids)", "CSHEAR", eid)
    xy = np.column_stack([xl, yl])
    scale = np.abs(xy).max()
    for i in range(4):
        e0 = xy[i] - xy[i - 1]
        e1 = xy[(i + 1) % 4] - xy[i]
        if e0[0] * e1[1] - e0[1] * e1[0] <= 1e-12 * scale * scale:
            raise DeckError(
                f"interior angle at G{i + 1} is >= 180 deg, the grids are not ordered around "
                "the perimeter, or two grids coincide",
                "CSHEAR",
                eid,
            )
    return lam, xy


_SIGN = np.array([-1.0, 1.0, -1.0, 1.0])


def _edge_operator(xy: np.ndarray) -> np.ndarray:
    """Operator ``g`` (24,) of the generalised shear deformation, local DOF."""
    e = np.roll(xy, -1, axis=0) - xy  # edge k from node k to node k+1
    eq = np.vstack([_SIGN * e[:, 0], _SIGN * e[:, 1],
                    _SIGN * (xy[:, 0] * e[:, 1] - xy[:, 1] * e[:, 0])])
    c = np.linalg.svd(eq)[2][-1]
    length = np.linalg.norm(e, axis=1)
    c = c * length.sum() / (c @ length)
    g = np.zeros(24)
    for k in range(4):
        j = (k + 1) % 4
        for n in (k, j):
            g[6 * n] += 0.5 * _SIGN[k] * c[k] * e[k, 0]
            g[6 * n + 1] += 0.5 * _SIGN[k] * c[k] * e[k, 1]
    return g


def _shape(xi: float, eta: float, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    nv = 0.25 * (1 + xi * _XI) * (1 + eta * _ETA)
    dn = 0.25 * np.array([_XI * (1 + eta * _ETA), _ETA * (1 + xi * _XI)])
    jac = dn @ xy
    det = float(np.linalg.det(jac))
    return nv, np.linalg.solve(jac, dn), det


def cshear_matrices(
    xyz: np.ndarray,
    pshear: PShear,
    material: Mat1,
    lumped: bool = False,
    eid: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass of one CSHEAR panel in global coordinates.

    Parameters
    ----------
    xyz : ndarray (4, 3)
        Basic coordinates of G1..G4 [length].
    pshear : PShear
        Thickness T [length], NSM [mass/area], MID.
    material : Mat1
        Shear modulus G [force/area] and density RHO [mass/volume].
    lumped : bool, optional
        Lumped instead of consistent (COUPMASS) translational mass.
    eid : int, optional
        Element id for messages.

    Returns
    -------
    K, M : ndarray (24, 24)
        DOF ``[T1, T2, T3, R1, R2, R3]`` per grid; the rotational rows are zero.

    Raises
    ------
    DeckError
        Non-positive T or G, a non-MAT1 material, degenerate or badly ordered grids.
    """
    if not isinstance(material, Mat1):
        raise DeckError(f"PSHEAR needs a MAT1, got {type(material).__name__}", "PSHEAR",
                        pshear.pid, "MID")
    if not np.isfinite(pshear.t) or pshear.t <= 0.0:
        raise DeckError(f"T must be > 0, got {pshear.t!r}", "PSHEAR", pshear.pid, "T")
    if not np.isfinite(material.g) or material.g <= 0.0:
        raise DeckError(f"G must be > 0 for a shear panel, got {material.g!r}", "MAT1",
                        material.mid, "G")
    nsm = float(pshear.nsm or 0.0)
    if nsm < 0.0 or material.rho < 0.0:
        raise DeckError("NSM and RHO must be >= 0", "PSHEAR", pshear.pid, "NSM")
    x = np.asarray(xyz, dtype=float)
    if x.shape != (4, 3) or not np.all(np.isfinite(x)):
        raise InputError(f"CSHEAR {eid}: xyz must be a finite (4, 3) array, got {x.shape}")
    lam, xy = _frame(x, eid)
    area = 4.0 * _shape(0.0, 0.0, xy)[2]
    g = _edge_operator(xy)
    kl = material.g * pshear.t / area * np.outer(g, g)
    mass = material.rho * pshear.t + nsm
    ml = np.zeros((24, 24))
    if lumped:
        for i in range(4):
            for c in range(3):
                ml[6 * i + c, 6 * i + c] = 0.25 * mass * area
    else:
        hh = np.zeros((4, 4))
        for xi in (-_G, _G):
            for eta in (-_G, _G):
                nv, _, dj = _shape(xi, eta, xy)
                hh += mass * dj * np.outer(nv, nv)
        for c in range(3):
            ml[c::6, c::6] = hh
    t = np.kron(np.eye(8), lam)
    return t.T @ kl @ t, t.T @ ml @ t


def cshear_matrices_batch(
    xyz: np.ndarray,
    g_t: np.ndarray,
    mass_area: np.ndarray,
    lumped: bool = False,
    eids: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Many CSHEAR panels: ``xyz (ne, 4, 3)``, ``g_t = G T (ne,)``, ``mass_area (ne,)``.

    Same formulation as :func:`cshear_matrices`.

    Parameters
    ----------
    xyz : ndarray (ne, 4, 3)
        Basic coordinates of G1..G4 [length].
    g_t : ndarray (ne,)
        Shear modulus times thickness ``G T`` [force/length].
    mass_area : ndarray (ne,)
        Mass per area ``rho T + NSM`` [mass/area].
    lumped : bool, optional
        Lumped instead of consistent translational mass.
    eids : ndarray (ne,), optional
        Element ids for messages.

    Returns
    -------
    K, M : ndarray (ne, 24, 24)
        DOF ``[T1, T2, T3, R1, R2, R3]`` per grid; the rotational rows are zero.
    """
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 3 or xyz.shape[1:] != (4, 3):
        raise InputError(f"xyz must have shape (ne, 4, 3), got {xyz.shape}")
    ne = xyz.shape[0]
    g_t = np.broadcast_to(np.asarray(g_t, dtype=float), (ne,))
    mass_area = np.broadcast_to(np.asarray(mass_area, dtype=float), (ne,))
    if np.any(~np.isfinite(g_t)) or np.any(g_t <= 0) or np.any(mass_area < 0):
        raise InputError("g_t must be > 0 and mass_area >= 0")
    k = np.empty((ne, 24, 24))
    m = np.empty((ne, 24, 24))
    for e in range(ne):
        eid = None if eids is None else int(eids[e])
        k[e], m[e] = cshear_matrices(xyz[e], PShear(0, 0, 1.0, float(mass_area[e])),
                                     Mat1(0, 2.6 * g_t[e], g_t[e], 0.3, 0.0), lumped, eid)
    return k, m
