"""Modal (generalised-coordinate) structural models.

A :class:`ModalModel` holds the generalised mass ``M``, stiffness ``K`` and viscous
damping ``C`` matrices of equation [E1] of METHOD.md,

    ( -omega^2 M + i omega C + K - q Q(ik) ) xi = 0,

all in consistent SI-like units (the deck's units for NASTRAN models).

:class:`ModeSet` is the contract shared by the results of a normal-modes analysis
(:class:`flutterrisk.structures.fe.modes.ModesResult` of a NASTRAN deck,
:class:`flutterrisk.structures.beam.BeamModes` of a beam wing): natural
frequencies, generalised mass and stiffness per mode and the :class:`ModalModel`
they give. Their shapes live on different discretisations (g-set of grids with 6
components; beam nodes with ``(h, h', theta)``), so each keeps its own way to
read them (see "Modes containers" in docs/DESIGN.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
import scipy.linalg

from flutterrisk.errors import InputError

__all__ = [
    "ModalModel",
    "ModeSet",
]


_SYM_RTOL = 1e-8


def _as_square(name: str, a: object, n: int | None = None) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise InputError(f"{name} must be a square 2-D matrix, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise InputError(f"{name} has shape {arr.shape}, expected ({n}, {n}) to match the mass")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name} has a non-finite entry at {tuple(int(i) for i in bad)}")
    return arr


def _check_symmetric(name: str, a: np.ndarray) -> None:
    scale = max(float(np.max(np.abs(a))), np.finfo(float).tiny)
    asym = float(np.max(np.abs(a - a.T)))
    if asym > _SYM_RTOL * scale * 1e3:
        i, j = np.unravel_index(int(np.argmax(np.abs(a - a.T))), a.shape)
        raise InputError(
            f"{name} is not symmetric: {name}[{i},{j}]={a[i, j]:.6g} but "
            f"{name}[{j},{i}]={a[j, i]:.6g}"
        )


@dataclass(frozen=True)
class ModalModel:
    """Generalised structural matrices of a linear aeroelastic model.

    Parameters
    ----------
    mass : (n, n) array_like
        Generalised mass ``M`` (symmetric positive definite) [kg m^2 per unit modal
        amplitude squared, or the deck's units].
    stiffness : (n, n) array_like
        Generalised stiffness ``K`` (symmetric, positive semi-definite; zero rows
        allowed for rigid-body modes) [N m per unit modal amplitude squared].
    damping : (n, n) array_like, optional
        Generalised viscous damping ``C`` [N s m]. Zero if omitted.
    mode_names : sequence of str, optional
        Labels of the generalised coordinates (e.g. ``"plunge"``, ``"pitch"``,
        ``"mode 3 (12.1 Hz)"``); used in mechanism labels.
    frequencies_hz : (n,) array_like, optional
        Natural frequencies of the modes [Hz], when the coordinates are modes.
    mode_shapes : array_like, optional
        Mode shapes (structural DOF x n), when known; not used by the solvers.

    Raises
    ------
    InputError
        For non-square, mismatched, non-finite, non-symmetric matrices or a mass
        matrix that is not positive definite.
    """

    mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray | None = None
    mode_names: tuple[str, ...] | None = None
    frequencies_hz: np.ndarray | None = None
    mode_shapes: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        m = _as_square("mass", self.mass)
        n = m.shape[0]
        if n == 0:
            raise InputError("mass is empty: a modal model needs at least one mode")
        k = _as_square("stiffness", self.stiffness, n)
        _check_symmetric("mass", m)
        _check_symmetric("stiffness", k)
        try:
            scipy.linalg.cholesky(0.5 * (m + m.T), lower=True)
        except np.linalg.LinAlgError:
            w = np.linalg.eigvalsh(0.5 * (m + m.T))
            raise InputError(
                f"mass is not positive definite (smallest eigenvalue {w.min():.6g})"
            ) from None
        c = None
        if self.damping is not None:
            c = _as_square("damping", self.damping, n)
        names = None
        if self.mode_names is not None:
            names = tuple(str(s) for s in self.mode_names)
            if len(names) != n:
                raise InputError(f"mode_names has {len(names)} entries, expected {n}")
        freqs = None
        if self.frequencies_hz is not None:
            freqs = np.asarray(self.frequencies_hz, dtype=float).reshape(-1)
            if freqs.shape != (n,) or not np.all(np.isfinite(freqs)):
                raise InputError(f"frequencies_hz must be {n} finite values, got {freqs!r}")
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "damping", c)
        object.__setattr__(self, "mode_names", names)
        object.__setattr__(self, "frequencies_hz", freqs)

    @property
    def n_modes(self) -> int:
        """Number of generalised coordinates."""
        return int(self.mass.shape[0])

    @property
    def damping_matrix(self) -> np.ndarray:
        """``C``, or zeros when the model is undamped."""
        return np.zeros_like(self.mass) if self.damping is None else self.damping

    @property
    def names(self) -> tuple[str, ...]:
        """Mode labels (``"mode 1"`` ... when none were given)."""
        if self.mode_names is not None:
            return self.mode_names
        return tuple(f"mode {i + 1}" for i in range(self.n_modes))

    def natural_frequencies(self) -> np.ndarray:
        """In-vacuo natural frequencies [Hz] from ``K phi = omega^2 M phi``, ascending."""
        w2 = scipy.linalg.eigh(self.stiffness, self.mass, eigvals_only=True)
        return np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)

    @classmethod
    def from_modal_parameters(
        cls,
        frequencies_hz: np.ndarray,
        generalized_mass: np.ndarray | float = 1.0,
        viscous_damping_ratio: np.ndarray | float | None = None,
        mode_names: tuple[str, ...] | None = None,
    ) -> ModalModel:
        """Diagonal model from natural frequencies and generalised masses.

        Parameters
        ----------
        frequencies_hz : (n,) array_like
            Natural frequencies [Hz], >= 0.
        generalized_mass : float or (n,) array_like
            Generalised masses, > 0.
        viscous_damping_ratio : float or (n,) array_like, optional
            Modal damping ratio zeta (``C = 2 zeta omega M``); structural damping
            ``g`` corresponds to ``zeta = g/2`` at resonance.
        """
        f = np.asarray(frequencies_hz, dtype=float).reshape(-1)
        if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
            raise InputError(f"frequencies_hz must be finite and >= 0, got {f!r}")
        gm = np.broadcast_to(np.asarray(generalized_mass, dtype=float), f.shape)
        if not np.all(np.isfinite(gm)) or np.any(gm <= 0):
            raise InputError(f"generalized_mass must be finite and > 0, got {gm!r}")
        w = 2.0 * np.pi * f
        c = None
        if viscous_damping_ratio is not None:
            z = np.broadcast_to(np.asarray(viscous_damping_ratio, dtype=float), f.shape)
            c = np.diag(2.0 * z * w * gm)
        return cls(np.diag(gm), np.diag(w**2 * gm), c, mode_names, f)


@runtime_checkable
class ModeSet(Protocol):
    """What every modes container offers (the modal solution of a structure).

    Implemented by :class:`flutterrisk.structures.fe.modes.ModesResult` and
    :class:`flutterrisk.structures.beam.BeamModes`.
    """

    @property
    def frequencies_hz(self) -> np.ndarray:
        """(n,) natural frequencies [Hz], ascending."""
        ...

    @property
    def generalized_mass(self) -> np.ndarray:
        """(n,) ``phi^T M phi`` of each mode."""
        ...

    @property
    def generalized_stiffness(self) -> np.ndarray:
        """(n,) ``phi^T K phi`` of each mode."""
        ...

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        ...

    def modal_model(self, n_modes: int | None = None) -> ModalModel:
        """Diagonal :class:`ModalModel` of the first ``n_modes`` modes (all by default)."""
        ...
