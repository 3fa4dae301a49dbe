"""The typical section: pitch-plunge (2 DOF) and pitch-plunge-flap (3 DOF) models.

Notation of Hodges & Pierce (*Introduction to Structural Dynamics and
Aeroelasticity*, 2nd ed., 2011, ch. 5): semichord ``b``; elastic axis at ``a``
semichords aft of mid-chord; mass centre at ``e`` semichords aft of mid-chord
(so ``x_theta = e - a``); mass ratio ``mu = m / (pi rho b^2)``; dimensionless
radius of gyration about the elastic axis ``r^2 = I_P / (m b^2)``; frequency
ratio ``sigma = omega_h / omega_theta``. The flap (Theodorsen 1935) is hinged at
``c`` semichords aft of mid-chord, its mass centre ``x_beta`` semichords aft of
the hinge, its radius of gyration about the hinge ``r_beta^2 = I_beta/(m b^2)``
and its uncoupled frequency ``omega_beta``.

Coordinates are ``(h, theta[, beta])`` with ``h`` [m] positive down, ``theta``,
``beta`` [rad]; all per unit span.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.theodorsen import default_k_grid, section_gaf
from flutterrisk.errors import InputError
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.modal import ModalModel

__all__ = ["TypicalSection", "TypicalSectionFlap", "needed_k_max"]


def needed_k_max(model: ModalModel, b: float, v_min: float, factor: float = 1.5) -> float:
    """Largest reduced frequency a p-k sweep can meet: ``factor * omega_max b / v_min``.

    Parameters
    ----------
    model : ModalModel
        The modal model (its highest natural frequency ``omega_max``).
    b : float
        Reference semichord (length unit of ``v_min``).
    v_min : float
        Lowest airspeed of the sweep.
    factor : float, optional
        Safety factor.

    Returns
    -------
    float
        The reduced frequency, at least 2.
    """
    w = 2.0 * np.pi * float(np.max(model.natural_frequencies()))
    return max(factor * w * b / v_min, 2.0)


def _check(name: str, value: float, lo: float | None = None, hi: float | None = None,
           strict: bool = True) -> float:
    v = float(value)
    ok = np.isfinite(v)
    if ok and lo is not None:
        ok = v > lo if strict else v >= lo
    if ok and hi is not None:
        ok = v < hi if strict else v <= hi
    if not ok:
        rng = f"({lo}, {hi})" if lo is not None and hi is not None else (
            f"> {lo}" if lo is not None else f"< {hi}")
        raise InputError(f"{name} must be finite and {rng}, got {value!r}")
    return v


@dataclass(frozen=True)
class TypicalSection:
    """Pitch-plunge typical section with Theodorsen aerodynamics.

    Parameters
    ----------
    a : float
        Elastic axis position, semichords aft of mid-chord, in (-1, 1).
    e : float
        Mass-centre position, semichords aft of mid-chord, in (-1, 1).
    mu : float
        Mass ratio ``m / (pi rho b^2)``, > 0.
    r2 : float
        Squared radius of gyration about the elastic axis ``I_P / (m b^2)``; must
        exceed ``(e - a)^2`` (the inertia about the mass centre is positive).
    sigma : float
        Plunge-to-pitch frequency ratio ``omega_h / omega_theta``, > 0.
    b : float
        Semichord [m].
    omega_theta : float
        Uncoupled pitch frequency [rad/s].
    density : float
        Air density [kg/m^3] used to turn ``mu`` into a mass per unit span.
    """

    a: float
    e: float
    mu: float
    r2: float
    sigma: float
    b: float = 1.0
    omega_theta: float = 1.0
    density: float = 1.0

    def __post_init__(self) -> None:
        _check("a", self.a, -1.0, 1.0)
        _check("e", self.e, -1.0, 1.0)
        _check("mu", self.mu, 0.0)
        _check("r2", self.r2, 0.0)
        _check("sigma", self.sigma, 0.0)
        _check("b", self.b, 0.0)
        _check("omega_theta", self.omega_theta, 0.0)
        _check("density", self.density, 0.0)
        if self.r2 <= (self.e - self.a) ** 2:
            raise InputError(
                f"r2={self.r2!r} must exceed x_theta^2=(e-a)^2={(self.e - self.a) ** 2:.6g} "
                "(radius of gyration about the elastic axis smaller than the c.g. offset)"
            )

    @property
    def x_theta(self) -> float:
        """Mass-centre offset aft of the elastic axis, semichords."""
        return self.e - self.a

    @property
    def mass_per_span(self) -> float:
        """``m = mu pi rho b^2`` [kg/m]."""
        return self.mu * np.pi * self.density * self.b**2

    def modal_model(self) -> ModalModel:
        """Structural matrices in the coordinates ``(h, theta)``."""
        m, b = self.mass_per_span, self.b
        s = m * b * self.x_theta
        ip = m * b * b * self.r2
        wh = self.sigma * self.omega_theta
        mass = np.array([[m, s], [s, ip]])
        stiff = np.diag([m * wh**2, ip * self.omega_theta**2])
        return ModalModel(mass, stiff, mode_names=("plunge", "pitch"))

    def gaf(self, k: np.ndarray | None = None) -> GAFTable:
        """Theodorsen ``Q(ik)`` on a dense grid (see :func:`section_gaf`)."""
        return section_gaf(self.a, self.b, None, k, name="Theodorsen pitch-plunge")

    def divergence_reduced_velocity(self) -> float:
        """Closed form ``U_D / (b omega_theta) = sqrt(mu r^2 / (1 + 2a))`` (the steady-aerodynamics
        limit: ``k_theta = q 4 pi b^2 (a + 1/2)``)."""
        if self.a <= -0.5:
            return float("inf")
        return float(np.sqrt(self.mu * self.r2 / (1.0 + 2.0 * self.a)))

    def problem(self, reduced_velocities: np.ndarray | None = None,
                k: np.ndarray | None = None, name: str = "typical-section") -> FlutterProblem:
        """Flutter problem over reduced velocities ``U / (b omega_theta)``.

        Parameters
        ----------
        reduced_velocities : array_like, optional
            Sweep of ``U / (b omega_theta)``; default 0.1 to 3.5 in 0.05 steps.
        k : array_like, optional
            Reduced-frequency grid of the aerodynamic table.
        name : str
            Case label.
        """
        uv = (np.arange(0.1, 3.5001, 0.05) if reduced_velocities is None
              else np.asarray(reduced_velocities, dtype=float))
        model = self.modal_model()
        if k is None:
            k = default_k_grid(needed_k_max(model, self.b, float(np.min(uv)) * self.b
                                            * self.omega_theta))
        return FlutterProblem(model, self.gaf(k), self.density,
                              uv * self.b * self.omega_theta, name=name,
                              reference_frequency=self.omega_theta)


@dataclass(frozen=True)
class TypicalSectionFlap(TypicalSection):
    """Pitch-plunge-flap typical section (Theodorsen's three-degree-of-freedom case).

    The parameters of :class:`TypicalSection` as there; ``r2`` and ``e`` describe the
    whole section including the flap.

    Parameters
    ----------
    a : float
        Elastic axis position, semichords aft of mid-chord, in (-1, 1).
    e : float
        Mass-centre position of the whole section, semichords aft of mid-chord.
    mu : float
        Mass ratio ``m / (pi rho b^2)``, > 0.
    r2 : float
        Squared radius of gyration of the whole section about the elastic axis.
    sigma : float
        Plunge-to-pitch frequency ratio ``omega_h / omega_theta``, > 0.
    b : float
        Semichord [m].
    omega_theta : float
        Uncoupled pitch frequency [rad/s].
    density : float
        Air density [kg/m^3].
    c : float
        Hinge position, semichords aft of mid-chord, in (a, 1).
    x_beta : float
        Flap mass-centre offset aft of the hinge, semichords.
    r_beta2 : float
        Flap radius of gyration about the hinge squared, ``I_beta / (m b^2)``, > 0.
    omega_beta : float
        Uncoupled flap (hinge spring) frequency [rad/s], > 0.
    """

    c: float = 0.6
    x_beta: float = 0.0125
    r_beta2: float = 0.00625
    omega_beta: float = 3.0

    def __post_init__(self) -> None:
        super().__post_init__()
        _check("c", self.c, self.a, 1.0)
        _check("x_beta", self.x_beta)
        _check("r_beta2", self.r_beta2, 0.0)
        _check("omega_beta", self.omega_beta, 0.0)

    def modal_model(self) -> ModalModel:
        """Structural matrices in the coordinates ``(h, theta, beta)``."""
        m, b = self.mass_per_span, self.b
        s_a = m * b * self.x_theta
        s_b = m * b * self.x_beta
        i_a = m * b * b * self.r2
        i_b = m * b * b * self.r_beta2
        i_ab = i_b + b * (self.c - self.a) * s_b
        mass = np.array([[m, s_a, s_b], [s_a, i_a, i_ab], [s_b, i_ab, i_b]])
        wh = self.sigma * self.omega_theta
        stiff = np.diag([m * wh**2, i_a * self.omega_theta**2, i_b * self.omega_beta**2])
        return ModalModel(mass, stiff, mode_names=("plunge", "pitch", "flap"))

    def gaf(self, k: np.ndarray | None = None) -> GAFTable:
        """Theodorsen ``Q(ik)`` with the flap T-functions on a dense grid."""
        return section_gaf(self.a, self.b, self.c, k, name="Theodorsen pitch-plunge-flap")
