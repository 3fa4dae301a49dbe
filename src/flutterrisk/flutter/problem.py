"""A complete linear flutter problem: structure, aerodynamics and flight condition."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError
from flutterrisk.modal import ModalModel

__all__ = [
    "FlutterProblem",
]


@dataclass(frozen=True)
class FlutterProblem:
    """Everything a flutter solver needs for one Mach number and density.

    Parameters
    ----------
    model : ModalModel
        Generalised structural matrices.
    gaf : GAFTable
        ``Q(ik)`` at the problem's Mach number; ``gaf.n_modes == model.n_modes``.
    density : float
        Air density [kg/m^3, or the deck's units], > 0.
    velocities : (n_v,) array_like
        Strictly increasing true airspeeds for p-k sweeps [m/s or deck units], > 0.
    name : str
        Case label.
    reference : dict
        Published/NASTRAN reference values for reports (documented provenance).
    reference_frequency : float, optional
        ``omega_theta`` [rad/s] used to form ``reduced_velocity = V / (b omega_theta)``
        (typical section only).
    """

    model: ModalModel
    gaf: GAFTable
    density: float
    velocities: np.ndarray
    name: str = ""
    reference: dict[str, Any] = field(default_factory=dict)
    reference_frequency: float | None = None

    def __post_init__(self) -> None:
        if self.gaf.n_modes != self.model.n_modes:
            raise InputError(
                f"aerodynamic table has {self.gaf.n_modes} modes but the structure has "
                f"{self.model.n_modes}"
            )
        rho = float(self.density)
        if not np.isfinite(rho) or rho <= 0:
            raise InputError(f"density must be finite and > 0, got {self.density!r}")
        v = np.asarray(self.velocities, dtype=float).reshape(-1)
        if v.size < 1 or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise InputError(f"velocities must be finite and > 0, got {v!r}")
        if v.size > 1 and np.any(np.diff(v) <= 0):
            raise InputError("velocities must be strictly increasing")
        object.__setattr__(self, "density", rho)
        object.__setattr__(self, "velocities", v)

    @property
    def mach(self) -> float:
        """Mach number of the aerodynamic table."""
        return self.gaf.mach

    @property
    def semichord(self) -> float:
        """Reference semichord ``b``."""
        return self.gaf.semichord
