"""Plain data of the material and shell-property cards shared by the reader and elements.

The NASTRAN reader (:mod:`flutterrisk.io.nastran`) turns pyNastran objects into these
dataclasses; element routines (:mod:`flutterrisk.structures.fe`) consume them, so
no element code depends on pyNastran. Units are the deck's. Field names follow the
NASTRAN Quick Reference Guide; ``None`` means a blank field. (It lives in ``io``, not in
``structures.fe``, so that ``io`` does not import ``structures``.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Mat1",
    "Mat2",
    "Mat8",
    "Material",
    "PShear",
    "PShell",
]


@dataclass(frozen=True)
class Mat1:
    """Isotropic material MAT1: E, G, NU (two of three given, the third derived), RHO.

    Attributes
    ----------
    mid : int
        Material ID.
    e : float
        Young's modulus E [deck stress unit].
    g : float
        Shear modulus G [deck stress unit].
    nu : float
        Poisson's ratio NU.
    rho : float
        Mass density RHO [deck mass / deck length^3].
    """

    mid: int
    e: float
    g: float
    nu: float
    rho: float = 0.0

    def plane_stress(self) -> np.ndarray:
        """3x3 in-plane stress-strain matrix [sigma_x, sigma_y, tau_xy] (engineering shear)."""
        c = self.e / (1.0 - self.nu**2)
        return np.array([[c, c * self.nu, 0.0], [c * self.nu, c, 0.0], [0.0, 0.0, self.g]])

    def transverse_shear(self) -> np.ndarray:
        """2x2 transverse shear matrix [tau_xz, tau_yz]."""
        return np.diag([self.g, self.g])


@dataclass(frozen=True)
class Mat2:
    """Anisotropic shell material MAT2: G11..G33 in the element/material system, RHO.

    Attributes
    ----------
    mid : int
        Material ID.
    g : ndarray, shape (3, 3)
        Symmetric ``[[G11, G12, G13], [G12, G22, G23], [G13, G23, G33]]`` [deck stress
        unit].
    rho : float
        Mass density RHO [deck mass / deck length^3].
    """

    mid: int
    g: np.ndarray  # (3, 3) symmetric: [[G11, G12, G13], [G12, G22, G23], [G13, G23, G33]]
    rho: float = 0.0

    def plane_stress(self) -> np.ndarray:
        """3x3 in-plane stress-strain matrix."""
        return np.asarray(self.g, dtype=float)

    def transverse_shear(self) -> np.ndarray:
        """2x2 transverse shear block ``[[G11, G12], [G12, G22]]`` when used as MID3."""
        g = np.asarray(self.g, dtype=float)
        return g[:2, :2].copy()


@dataclass(frozen=True)
class Mat8:
    """Orthotropic shell material MAT8: E1, E2, NU12, G12, G1Z, G2Z, RHO.

    Attributes
    ----------
    mid : int
        Material ID.
    e1, e2 : float
        Young's moduli in the material 1 and 2 directions [deck stress unit].
    nu12 : float
        Poisson's ratio NU12.
    g12 : float
        In-plane shear modulus [deck stress unit].
    g1z, g2z : float or None
        Transverse shear moduli [deck stress unit] (None: blank, taken as G12 here).
    rho : float
        Mass density RHO [deck mass / deck length^3].
    """

    mid: int
    e1: float
    e2: float
    nu12: float
    g12: float
    g1z: float | None = None
    g2z: float | None = None
    rho: float = 0.0

    def plane_stress(self) -> np.ndarray:
        """3x3 reduced stiffness Q (material axes) for plane stress."""
        nu21 = self.nu12 * self.e2 / self.e1
        d = 1.0 - self.nu12 * nu21
        return np.array(
            [
                [self.e1 / d, self.nu12 * self.e2 / d, 0.0],
                [self.nu12 * self.e2 / d, self.e2 / d, 0.0],
                [0.0, 0.0, self.g12],
            ]
        )

    def transverse_shear(self) -> np.ndarray:
        """2x2 transverse shear (G1Z, G2Z); NASTRAN defaults blank to G12... here to G12."""
        g1 = self.g12 if self.g1z is None else self.g1z
        g2 = self.g12 if self.g2z is None else self.g2z
        return np.diag([g1, g2])


Material = Mat1 | Mat2 | Mat8


@dataclass(frozen=True)
class PShell:
    """PSHELL: membrane MID1/T, bending MID2 with 12I/T^3, shear MID3 with TS/T, NSM, MID4.

    ``mid`` fields of 0/None mean the behaviour is absent (e.g. membrane-only).

    Attributes
    ----------
    pid : int
        Property ID.
    mid1 : int or None
        Membrane material ID.
    t : float
        Membrane thickness T [deck length].
    mid2 : int or None
        Bending material ID.
    bending_ratio : float
        ``12 I / T^3``.
    mid3 : int or None
        Transverse shear material ID.
    ts_ratio : float
        ``TS / T``.
    nsm : float
        Non-structural mass per area [deck mass / deck length^2].
    z1, z2 : float or None
        Fibre distances Z1, Z2 [deck length].
    mid4 : int or None
        Membrane-bending coupling material ID.
    """

    pid: int
    mid1: int | None
    t: float
    mid2: int | None = None
    bending_ratio: float = 1.0  # 12 I / T^3
    mid3: int | None = None
    ts_ratio: float = 0.833333  # TS / T
    nsm: float = 0.0
    z1: float | None = None
    z2: float | None = None
    mid4: int | None = None


@dataclass(frozen=True)
class PShear:
    """PSHEAR: shear panel material MID, thickness T, non-structural mass NSM.

    Attributes
    ----------
    pid : int
        Property ID.
    mid : int
        Material ID.
    t : float
        Thickness T [deck length].
    nsm : float
        Non-structural mass per area [deck mass / deck length^2].
    """

    pid: int
    mid: int
    t: float
    nsm: float = 0.0
