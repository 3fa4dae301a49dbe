"""Convert a flight-condition table between speeds and reduced frequencies.

A NASTRAN FLUTTER card's third FLFACT list holds velocities (PK, PKNL) or reduced
frequencies ``k = omega b / V`` (K, KE). A method override (``--method k`` on a PK
deck) needs the other kind: handing a speed list to the k method as reduced
frequencies gives nonsense (flutter at ~1 m/s). The k range that covers a speed
range follows from the natural frequencies: a branch of natural frequency
``omega_i`` is at ``k ~ omega_i b / V``, so the speeds ``[V_min, V_max]`` and the
elastic modes ``[omega_min, omega_max]`` span

    k in [omega_min b / V_max, omega_max b / V_min],

widened by :data:`K_MARGIN` at both ends because aerodynamic coupling moves the
branch frequencies away from the in-vacuo ones (a flutter frequency lies between
the coalescing modes', the aerodynamic mass lowers it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from flutterrisk.errors import InputError

__all__ = [
    "K_MARGIN",
    "POINTS_PER_DECADE",
    "RIGID_FRACTION",
    "elastic_frequencies",
    "reduced_frequency_range",
]


#: relative widening of the converted k range at each end (k_lo / 2, k_hi x 2)
K_MARGIN = 2.0
#: log-spaced reduced frequencies per decade of the converted range
POINTS_PER_DECADE = 20
#: modes below this fraction of the highest natural frequency are rigid-body modes
#: (no k of their own); the same floor as :func:`flutterrisk.flutter.kmethod.solve_k`
RIGID_FRACTION = 1e-4


def elastic_frequencies(frequencies_hz: Sequence[float] | np.ndarray) -> np.ndarray:
    """Natural frequencies above the rigid-body floor [Hz], sorted.

    Parameters
    ----------
    frequencies_hz : sequence of float
        Natural frequencies [Hz], rigid-body modes included.

    Returns
    -------
    numpy.ndarray
        The elastic ones, ascending.
    """
    f = np.sort(np.abs(np.asarray(frequencies_hz, dtype=float).reshape(-1)))
    if f.size == 0 or not np.all(np.isfinite(f)) or f[-1] <= 0:
        raise InputError(f"natural frequencies must be finite with one > 0, got {f.tolist()}")
    return f[f >= RIGID_FRACTION * f[-1]]


def reduced_frequency_range(velocities: Sequence[float] | np.ndarray,
                            frequencies_hz: Sequence[float] | np.ndarray,
                            semichord: float) -> np.ndarray:
    """Log-spaced ``k`` covering the speeds for the elastic modes (module docstring).

    Parameters
    ----------
    velocities : array_like
        Speeds [deck units]; magnitudes used (NASTRAN's negative = print vectors).
    frequencies_hz : array_like
        Natural frequencies of the modes [Hz].
    semichord : float
        Reference semichord ``b`` [deck length units].

    Returns
    -------
    ndarray
        Increasing reduced frequencies, :data:`POINTS_PER_DECADE` per decade.
    """
    v = np.abs(np.asarray(velocities, dtype=float).reshape(-1))
    if v.size == 0 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise InputError(f"velocities must be finite and nonzero, got {v.tolist()}")
    if not (np.isfinite(semichord) and semichord > 0):
        raise InputError(f"semichord must be > 0, got {semichord!r}")
    w = 2.0 * np.pi * elastic_frequencies(frequencies_hz)
    k_lo = float(w[0]) * semichord / float(v.max()) / K_MARGIN
    k_hi = float(w[-1]) * semichord / float(v.min()) * K_MARGIN
    n = max(int(np.ceil(POINTS_PER_DECADE * np.log10(k_hi / k_lo))) + 1, 2)
    return np.geomspace(k_lo, k_hi, n)
