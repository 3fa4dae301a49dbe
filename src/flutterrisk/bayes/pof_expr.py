"""[E10] fleet POF as a PyTensor expression (and its NumPy twin), in stable log form.

For a fleet with systemic ratio ``Y`` and aircraft scatter ``X | Y ~ N(Y, (COV Y)^2)``,
the expected POF of its aircraft is

    P(Y) = E_t[ P_F(Y (1 + COV t)) ],  t ~ N(0, 1),
    P_F(X) = 1 - exp(-exp(-(m X - mu)/beta))                     [E10]

evaluated by the trapezoidal rule on ``t`` in [-30, 8] with step 0.05 (the rule is
spectrally accurate for this smooth integrand: the [E10] step is >= 0.09 wide in
``t`` for COV <= 6 %), in log space: ``ln P = logsumexp_k(ln w_k + ln P_F(x_k))``
with ``ln P_F = log1mexp(-e^{-s})`` and the series ``-s - e^{-s}/2`` for ``s > 35``,
so POF far below 1e-12 keeps its relative precision.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.reliability.airspeed import Gumbel, log1mexp

T_NODES = np.arange(-30.0, 8.0 + 1e-9, 0.05)
_LOGW = -0.5 * T_NODES**2
LOG_WEIGHTS = _LOGW - special.logsumexp(_LOGW)  # normalised trapezoid weights


def log_pof_aircraft_np(x: ArrayLike, airspeed: Gumbel, margin: float) -> NDArray[np.float64]:
    """NumPy ``ln P_F(X)`` with the same branches as :func:`log_pof_aircraft_pt`.

    Parameters
    ----------
    x : array_like
        Flutter speeds [units of ``V_DFS``].
    airspeed : Gumbel
        Life-maximum airspeed case.
    margin : float
        ``m`` of [E10].

    Returns
    -------
    numpy.ndarray
        ``ln P_F(X)``.
    """
    s = (margin * np.asarray(x, dtype=float) - airspeed.mu) / airspeed.beta
    with np.errstate(over="ignore", under="ignore"):
        u = np.exp(-s)
        return np.where(s > 35.0, -s - 0.5 * u, log1mexp(-u))


def log_fleet_pof_np(
    y: ArrayLike, cov_x: ArrayLike, airspeed: Gumbel, margin: float
) -> NDArray[np.float64]:
    """NumPy ``ln P(Y)`` for arrays ``y`` and ``cov_x`` (broadcast).

    Parameters
    ----------
    y : array_like
        Systemic ratio ``Y`` [units of ``V_DFS``].
    cov_x : array_like
        Aircraft COV.
    airspeed : Gumbel
        Life-maximum airspeed case.
    margin : float
        ``m`` of [E10].

    Returns
    -------
    numpy.ndarray
        ``ln E_{X|Y}[P_F(X)]``.
    """
    yy, cc = np.broadcast_arrays(np.asarray(y, dtype=float), np.asarray(cov_x, dtype=float))
    x = yy[..., None] * (1.0 + cc[..., None] * T_NODES)
    return special.logsumexp(LOG_WEIGHTS + log_pof_aircraft_np(x, airspeed, margin), axis=-1)


def log_pof_aircraft_pt(x: Any, airspeed: Gumbel, margin: float) -> Any:
    """PyTensor ``ln P_F(X)`` of [E10] (element-wise).

    Parameters
    ----------
    x : pytensor variable
        Flutter speeds [units of ``V_DFS``].
    airspeed : Gumbel
        Life-maximum airspeed case.
    margin : float
        ``m`` of [E10].

    Returns
    -------
    pytensor variable
        ``ln P_F(X)``.
    """
    import pytensor.tensor as pt

    s = (margin * x - airspeed.mu) / airspeed.beta
    u = pt.exp(-pt.maximum(s, -700.0))
    return pt.switch(s > 35.0, -s - 0.5 * u, pt.log1mexp(-u))


def log_fleet_pof_pt(y: Any, cov_x: Any, airspeed: Gumbel, margin: float) -> Any:
    """PyTensor ``ln P(Y)`` for a vector ``y`` (per fleet) and scalar or vector ``cov_x``.

    Parameters
    ----------
    y : pytensor variable
        Systemic ratio per fleet.
    cov_x : pytensor variable or float
        Aircraft COV.
    airspeed : Gumbel
        Life-maximum airspeed case.
    margin : float
        ``m`` of [E10].

    Returns
    -------
    pytensor variable
        ``ln E_{X|Y}[P_F(X)]`` per fleet.
    """
    import pytensor.tensor as pt

    t = pt.constant(T_NODES)
    lw = pt.constant(LOG_WEIGHTS)
    cov = pt.as_tensor_variable(cov_x)
    if cov.ndim == 1:
        cov = cov[:, None]
    x = y[:, None] * (1.0 + cov * t[None, :])
    return pt.logsumexp(lw[None, :] + log_pof_aircraft_pt(x, airspeed, margin), axis=1)


__all__ = [
    "LOG_WEIGHTS",
    "T_NODES",
    "log_fleet_pof_np",
    "log_fleet_pof_pt",
    "log_pof_aircraft_np",
    "log_pof_aircraft_pt",
    "math",
]
