"""First-order second-moment (FOSM) estimate of the flutter-speed distribution.

METHOD.md section 4: mean ``Vf(xbar)``, variance ``sum (dVf/dx_i)^2 sigma_i^2``
(independent inputs), derivatives by central (or forward) finite differences. Kept only as a
comparison: it is wrong where ``Vf`` is not smooth, e.g. ``Vf = min(V1, V2)`` with
mechanism switching (see the tests and :func:`fosm_pof`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.checks import finite_array, positive
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.pof import DEFAULT_MARGIN, PofResult, pof_quadrature

__all__ = [
    "FosmResult",
    "fosm",
    "fosm_pof",
]


@dataclass(frozen=True)
class FosmResult:
    """Linearised flutter-speed moments.

    Attributes
    ----------
    mean : float
        ``Vf(xbar)``.
    std : float
        ``sqrt(sum (dVf/dx_i)^2 sigma_i^2)``.
    gradient : ndarray
        ``dVf/dx_i`` at ``xbar``.
    """

    mean: float
    std: float
    gradient: NDArray[np.float64]

    def distribution(self) -> Normal:
        """The FOSM normal approximation of the flutter speed."""
        if self.std <= 0:
            raise InputError("FOSM standard deviation is 0: no normal distribution")
        return Normal(self.mean, self.std)


def fosm(
    func: Callable[[NDArray[np.float64]], float],
    mean: ArrayLike,
    std: ArrayLike,
    rel_step: float = 1e-4,
    scheme: Literal["central", "forward"] = "central",
) -> FosmResult:
    """FOSM moments of ``func(x)`` for independent inputs of given mean and std.

    Parameters
    ----------
    func : callable
        Flutter speed as a function of the input vector.
    mean, std : array_like
        Input means and standard deviations (>= 0).
    rel_step : float
        Finite-difference step as a fraction of each input's std.
    scheme : {"central", "forward"}
        ``"central"``: ``(f(x + h) - f(x - h)) / 2h``, error O(h^2), 2 evaluations per
        input; ``"forward"``: ``(f(x + h) - f(xbar)) / h``, error O(h), 1 evaluation per
        input (for expensive functions such as a whole flutter chain).

    Returns
    -------
    FosmResult
        The linearised mean and standard deviation of ``func(x)``.
    """
    if scheme not in ("central", "forward"):
        raise InputError(f"scheme must be 'central' or 'forward', got {scheme!r}")
    xbar = finite_array("mean", np.atleast_1d(mean))
    sd = finite_array("std", np.atleast_1d(std))
    if sd.shape != xbar.shape:
        raise InputError(f"std has shape {sd.shape} but mean has {xbar.shape}")
    if np.any(sd < 0):
        raise InputError(f"std must be >= 0, got {sd}")
    rel_step = positive("rel_step", rel_step)
    v0 = float(func(xbar.copy()))
    grad = np.zeros_like(xbar)
    for i in range(xbar.size):
        h = rel_step * (sd[i] if sd[i] > 0 else max(abs(xbar[i]), 1.0))
        xp = xbar.copy()
        xp[i] += h
        if scheme == "forward":
            grad[i] = (float(func(xp)) - v0) / h
            continue
        xm = xbar.copy()
        xm[i] -= h
        grad[i] = (float(func(xp)) - float(func(xm))) / (2 * h)
    return FosmResult(v0, float(np.sqrt(np.sum((grad * sd) ** 2))), grad)


def fosm_pof(
    result: FosmResult, airspeed: Any = FLAPS_RETRACTED, margin: float = DEFAULT_MARGIN
) -> PofResult:
    """[E9] with the FOSM normal approximation of the flutter speed.

    Parameters
    ----------
    result : FosmResult
        The FOSM moments (units of ``V_DFS``, as
        :func:`~flutterrisk.reliability.pof.pof_quadrature` reads them).
    airspeed : Gumbel, optional
        The life-maximum airspeed distribution.
    margin : float, optional
        The design margin ``m``.

    Returns
    -------
    PofResult
        The POF by quadrature over the normal approximation.
    """
    return pof_quadrature(result.distribution(), airspeed, margin)
