"""PCOMP laminates: classical lamination theory to shell resultant matrices.

Plies ``k`` (bottom to top, SYM already expanded) of thickness ``t_k`` at angle
``theta_k`` [deg] from the element material axis, material MAT8 (orthotropic) or
MAT1, span ``z_k .. z_k+1`` measured from the element reference plane, starting at
``Z0`` (PCOMP field, default ``-T/2``):

    A = sum Qbar_k (z_k+1 - z_k),  B = 1/2 sum Qbar_k (z_k+1^2 - z_k^2),
    D = 1/3 sum Qbar_k (z_k+1^3 - z_k^3),

with ``Qbar = T(-theta) Q T(-theta)^T`` the ply plane-stress stiffness (engineering
shear strain) turned to the laminate axes. Transverse shear: ``Gs = 5/6 sum
Gbar_k t_k`` (ply G1Z/G2Z turned by theta; blank G1Z/G2Z take G12) — a simpler rule
than NASTRAN's equilibrium-based laminate shear, adequate for thin laminates.
Mass per area ``sum rho_k t_k + NSM``, rotary inertia ``sum rho_k (z_k+1^3 - z_k^3)/3``
about the reference plane. The resultant matrices feed the CQUAD4/CTRIA3 batch
kernels of :mod:`flutterrisk.structures.fe.shells` as any PSHELL section does.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from flutterrisk.errors import DeckError
from flutterrisk.io.deck_cards import PComp
from flutterrisk.io.material_cards import Mat1, Mat8, Material

__all__ = ["LaminateSection", "laminate_section", "rotate_plane_stress"]


@dataclass(frozen=True)
class LaminateSection:
    """Resultant stiffness and inertia of a PCOMP (laminate axes).

    Attributes
    ----------
    a, b, d : (3, 3) ndarray
        Membrane, coupling and bending stiffness about the reference plane.
    gs : (2, 2) ndarray
        Transverse shear stiffness ``[xz, yz]``.
    mass_area : float
        Structural mass per area plus NSM.
    nsm : float
        Non-structural mass per area.
    rot_inertia : float
        Rotary inertia per area about the reference plane.
    thickness : float
        Total thickness.
    """

    a: np.ndarray
    b: np.ndarray
    d: np.ndarray
    gs: np.ndarray
    mass_area: float
    nsm: float
    rot_inertia: float
    thickness: float


def rotate_plane_stress(q: np.ndarray, theta_deg: float) -> np.ndarray:
    """Plane-stress stiffness of a ply whose 1-axis lies at ``theta`` from x.

    ``Qbar = T^-1 Q T^-T`` with the stress transformation ``T`` (engineering shear).

    Parameters
    ----------
    q : (3, 3) ndarray
        The ply's stiffness in its material axes [force/area].
    theta_deg : float
        Angle of the 1-axis from x [deg].

    Returns
    -------
    (3, 3) ndarray
        ``Qbar`` in the x, y axes.
    """
    c, s = np.cos(np.radians(theta_deg)), np.sin(np.radians(theta_deg))
    t = np.array([[c * c, s * s, 2 * c * s], [s * s, c * c, -2 * c * s],
                  [-c * s, c * s, c * c - s * s]])
    tinv = np.linalg.inv(t)
    return tinv @ q @ tinv.T


def _ply(mat: Material, pid: int, k: int) -> tuple[np.ndarray, np.ndarray, float]:
    if isinstance(mat, Mat8):
        q = mat.plane_stress()
        g1 = mat.g12 if mat.g1z is None else mat.g1z
        g2 = mat.g12 if mat.g2z is None else mat.g2z
        return q, np.diag([g1, g2]), mat.rho
    if isinstance(mat, Mat1):
        return mat.plane_stress(), mat.transverse_shear(), mat.rho
    raise DeckError(f"ply {k + 1}: material {mat.mid} is {type(mat).__name__.upper()}; "
                    f"PCOMP plies need MAT8 or MAT1", "PCOMP", pid, f"MID{k + 1}")


def laminate_section(pcomp: PComp, materials: Mapping[int, Material]) -> LaminateSection:
    """ABD, shear stiffness and inertia of a PCOMP.

    Parameters
    ----------
    pcomp : PComp
        The laminate (plies bottom to top, Z0, NSM).
    materials : mapping of int to Material
        The deck's materials (the plies' MAT8 or MAT1).

    Returns
    -------
    LaminateSection
        The resultant stiffness and inertia, laminate axes.

    Raises
    ------
    DeckError
        Missing or unsuitable ply material, non-positive thickness.
    """
    a = np.zeros((3, 3))
    b = np.zeros((3, 3))
    d = np.zeros((3, 3))
    gs = np.zeros((2, 2))
    mass = 0.0
    rot = 0.0
    z = float(pcomp.z0)
    for k, (mid, t, theta) in enumerate(pcomp.plies):
        if not t > 0:
            raise DeckError(f"ply {k + 1} thickness {t} must be > 0", "PCOMP", pcomp.pid,
                            f"T{k + 1}")
        mat = materials.get(mid)
        if mat is None:
            raise DeckError(f"material {mid} of ply {k + 1} is not defined", "PCOMP",
                            pcomp.pid, f"MID{k + 1}")
        q, g, rho = _ply(mat, pcomp.pid, k)
        qb = rotate_plane_stress(q, theta)
        c, s = np.cos(np.radians(theta)), np.sin(np.radians(theta))
        r = np.array([[c, s], [-s, c]])  # shear stresses (xz, yz) to ply axes (1z, 2z)
        gb = r.T @ g @ r
        z1 = z + t
        a += qb * (z1 - z)
        b += qb * (z1**2 - z**2) / 2.0
        d += qb * (z1**3 - z**3) / 3.0
        gs += gb * t
        mass += rho * t
        rot += rho * (z1**3 - z**3) / 3.0
        z = z1
    return LaminateSection(a, b, d, gs * 5.0 / 6.0, mass + pcomp.nsm, pcomp.nsm, rot,
                           pcomp.thickness)
