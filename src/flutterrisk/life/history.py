"""Formulation 1 of the service life: the POF of a given history [E13].

The life is cut into intervals ``i`` of constant flutter speed ``V_i`` (in units of
``V_D``) and length ``t_i`` (fractions of one life). The maximum airspeed over a
fraction ``t`` of a life has CDF ``F_Va(z)**t`` (Poisson exceedances scale with
exposure, METHOD.md section 8), so the interval and life POFs are

    P_i = 1 - F_Va(V_i)**t_i,          P_f = 1 - prod_i F_Va(V_i)**t_i        [E13]

Both are evaluated through :func:`flutterrisk.reliability.airspeed.pof_history`
(``-expm1`` of the summed log-CDFs), so values far below 1e-12 keep their precision.
Speeds here are already in ``V_D`` units, i.e. ``m X_i`` of [E13]; the margin passed to
``pof_history`` is therefore 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import (
    FLAPS_EXTENDED,
    FLAPS_RETRACTED,
    ExceedanceLifeDistribution,
    Gumbel,
    pof_history,
)

__all__ = [
    "FLAPS",
    "HistoryResult",
    "history_pof",
    "parse_history",
]


FLAPS: dict[str, Gumbel] = {"retracted": FLAPS_RETRACTED, "extended": FLAPS_EXTENDED}


@dataclass(frozen=True)
class HistoryResult:
    """POF of a given life history.

    Attributes
    ----------
    pof : float
        Life POF [E13].
    starts, ends : ndarray
        Interval bounds, fractions of the life (``ends[-1] == 1``).
    flutter_speeds : ndarray
        Flutter speed of each interval, units of ``V_D``.
    interval_pof : ndarray
        ``1 - F_Va(V_i)**t_i`` of each interval alone.
    """

    pof: float
    starts: NDArray[np.float64]
    ends: NDArray[np.float64]
    flutter_speeds: NDArray[np.float64]
    interval_pof: NDArray[np.float64]

    @property
    def durations(self) -> NDArray[np.float64]:
        """Interval lengths ``t_i`` (fractions of the life)."""
        return self.ends - self.starts

    def to_dict(self) -> dict[str, Any]:
        """``{"pof": .., "intervals": [{"start", "end", "flutter_speed", "pof"}, ..]}``."""
        return {
            "pof": self.pof,
            "intervals": [
                {"start": float(s), "end": float(e), "flutter_speed": float(v), "pof": float(p)}
                for s, e, v, p in zip(self.starts, self.ends, self.flutter_speeds,
                                      self.interval_pof, strict=True)
            ],
        }


def parse_history(text: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Parse ``"t0:v0,t1:v1,..."`` (start time as a fraction of life : flutter speed).

    Parameters
    ----------
    text : str
        The history, as ``flutterrisk life --history`` takes it.

    Returns
    -------
    starts, speeds : ndarray
        Not yet validated beyond being numbers (see :func:`history_pof`).
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError("history is empty; expected 'start:flutter_speed,...' e.g. '0:1.15'")
    starts, speeds = [], []
    for k, item in enumerate(text.split(",")):
        parts = item.strip().split(":")
        if len(parts) != 2:
            raise InputError(
                f"history entry {k + 1} {item.strip()!r} is not 'start:flutter_speed'"
            )
        try:
            s, v = float(parts[0]), float(parts[1])
        except ValueError:
            raise InputError(
                f"history entry {k + 1} {item.strip()!r}: start and flutter speed must be numbers"
            ) from None
        starts.append(s)
        speeds.append(v)
    return np.array(starts), np.array(speeds)


def history_pof(
    starts: ArrayLike,
    flutter_speeds: ArrayLike,
    airspeed: Gumbel | ExceedanceLifeDistribution = FLAPS_RETRACTED,
) -> HistoryResult:
    """Interval and life POF of a history of constant flutter speeds [E13].

    Parameters
    ----------
    starts : array_like
        Start of each interval as a fraction of the life: first 0, strictly increasing,
        all in [0, 1). Interval ``i`` ends where ``i + 1`` starts, the last at 1.
    flutter_speeds : array_like
        Flutter speed of each interval, units of ``V_D`` (> 0).
    airspeed : Gumbel or ExceedanceLifeDistribution
        Life-maximum airspeed distribution of one full life, same units.

    Returns
    -------
    HistoryResult
        The POF of each interval and of the life.

    Raises
    ------
    InputError
        Empty history, times not strictly increasing, outside [0, 1) or not starting
        at 0, non-positive or non-finite speeds.
    """
    s = np.atleast_1d(np.asarray(starts, dtype=float))
    v = np.atleast_1d(np.asarray(flutter_speeds, dtype=float))
    if s.ndim != 1 or s.size == 0:
        raise InputError("history needs at least one interval")
    if v.shape != s.shape:
        raise InputError(f"{v.size} flutter speeds for {s.size} start times")
    for i, (si, vi) in enumerate(zip(s, v, strict=True)):
        if not math.isfinite(si) or not 0.0 <= si < 1.0:
            raise InputError(f"history interval {i + 1}: start time {si} is outside [0, 1)")
        if not math.isfinite(vi) or vi <= 0.0:
            raise InputError(
                f"history interval {i + 1}: flutter speed {vi} must be a positive number "
                "(units of V_D)"
            )
        if i > 0 and si <= s[i - 1]:
            raise InputError(
                f"history times must be strictly increasing: interval {i + 1} starts at {si} "
                f"<= {s[i - 1]} (interval {i})"
            )
    if s[0] != 0.0:
        raise InputError(f"history must start at time 0 (the new aircraft), got {s[0]}")
    ends = np.append(s[1:], 1.0)
    t = ends - s
    per = np.array([pof_history([vi], [ti], airspeed, margin=1.0)
                    for vi, ti in zip(v, t, strict=True)])
    life = pof_history(v, t, airspeed, margin=1.0)
    return HistoryResult(float(life), s, ends, v, per)
