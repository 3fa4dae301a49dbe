"""Tabulated generalised aerodynamic forces ``Q(ik)`` at one Mach number.

Convention (METHOD.md [E1]): the generalised aerodynamic force on the modal
coordinates is ``f = q Q(ik) xi`` with ``q = rho V^2 / 2`` and the reduced
frequency ``k = omega b / V`` where ``b`` is the reference semichord (NASTRAN:
``b = REFC / 2``). ``Q`` is complex, shape ``(n_k, n, n)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutterrisk.errors import InputError

__all__ = [
    "GAFTable",
]


@dataclass(frozen=True)
class GAFTable:
    """Generalised aerodynamic force matrices tabulated over reduced frequency.

    Parameters
    ----------
    reduced_frequencies : (n_k,) array_like
        Strictly increasing reduced frequencies ``k = omega b / V`` (>= 0).
    matrices : (n_k, n, n) array_like of complex
        ``Q(ik)`` at each reduced frequency [force units per unit ``q`` and unit
        modal amplitude].
    semichord : float
        Reference semichord ``b`` [m or the deck's length unit], > 0.
    mach : float
        Mach number the table belongs to (>= 0).
    name : str
        Free label (e.g. ``"bah_plane_qhh.op4 M=0.2"``).
    """

    reduced_frequencies: np.ndarray
    matrices: np.ndarray
    semichord: float
    mach: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        k = np.asarray(self.reduced_frequencies, dtype=float).reshape(-1)
        q = np.asarray(self.matrices, dtype=complex)
        if k.size < 1:
            raise InputError("reduced_frequencies is empty")
        if not np.all(np.isfinite(k)) or np.any(k < 0):
            raise InputError(f"reduced_frequencies must be finite and >= 0, got {k!r}")
        if k.size > 1 and np.any(np.diff(k) <= 0):
            raise InputError(f"reduced_frequencies must be strictly increasing, got {k!r}")
        if q.ndim != 3 or q.shape[0] != k.size or q.shape[1] != q.shape[2]:
            raise InputError(
                f"matrices must have shape (n_k={k.size}, n, n), got {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            bad = np.argwhere(~np.isfinite(q))[0]
            raise InputError(
                f"matrices has a non-finite entry at k={k[bad[0]]:.4g}, [{bad[1]},{bad[2]}]"
            )
        b = float(self.semichord)
        if not np.isfinite(b) or b <= 0:
            raise InputError(f"semichord must be finite and > 0, got {self.semichord!r}")
        mach = float(self.mach)
        if not np.isfinite(mach) or mach < 0:
            raise InputError(f"mach must be finite and >= 0, got {self.mach!r}")
        object.__setattr__(self, "reduced_frequencies", k)
        object.__setattr__(self, "matrices", q)
        object.__setattr__(self, "semichord", b)
        object.__setattr__(self, "mach", mach)

    @property
    def n_modes(self) -> int:
        """Size ``n`` of each ``Q`` matrix."""
        return int(self.matrices.shape[1])

    @property
    def k_min(self) -> float:
        """Smallest tabulated reduced frequency."""
        return float(self.reduced_frequencies[0])

    @property
    def k_max(self) -> float:
        """Largest tabulated reduced frequency."""
        return float(self.reduced_frequencies[-1])

    def check_range(self, k: float | np.ndarray, what: str = "reduced frequency") -> None:
        """Raise :class:`InputError` if ``k`` leaves the table by more than 1 %.

        Extrapolation below ``k_min`` down to 0 is allowed when ``k_min`` <= 0.01
        (quasi-steady limit); above ``k_max`` it is never allowed.
        """
        kk = np.atleast_1d(np.asarray(k, dtype=float))
        hi = float(kk.max())
        lo = float(kk.min())
        if hi > self.k_max * 1.01:
            raise InputError(
                f"{what} {hi:.4g} is above the largest tabulated k={self.k_max:.4g} "
                f"of table {self.name!r}; extend the k table (MKAERO) or lower V range"
            )
        if lo < self.k_min * 0.99 and self.k_min > 0.01:
            raise InputError(
                f"{what} {lo:.4g} is below the smallest tabulated k={self.k_min:.4g} "
                f"of table {self.name!r}; add a low reduced frequency to the table"
            )

    def interpolate(self, k: float) -> np.ndarray:
        """``Q(ik)`` by piecewise-linear interpolation of real and imaginary parts.

        Values outside the table are held at the end values; call
        :meth:`check_range` first when extrapolation must be refused.
        """
        kt = self.reduced_frequencies
        if kt.size == 1:
            return self.matrices[0].copy()
        j = int(np.clip(np.searchsorted(kt, k) - 1, 0, kt.size - 2))
        t = (k - kt[j]) / (kt[j + 1] - kt[j])
        t = min(max(t, 0.0), 1.0) if k < kt[0] or k > kt[-1] else t
        return (1.0 - t) * self.matrices[j] + t * self.matrices[j + 1]

    def subset(self, modes: list[int] | np.ndarray) -> GAFTable:
        """Table restricted to the given (0-based) modes."""
        idx = np.asarray(modes, dtype=int)
        return GAFTable(
            self.reduced_frequencies,
            self.matrices[:, idx][:, :, idx],
            self.semichord,
            self.mach,
            self.name,
        )
