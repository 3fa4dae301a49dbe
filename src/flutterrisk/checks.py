"""Input checks shared across subpackages (reliability, bayes, ...): the messages name the
parameter and the value (:class:`~flutterrisk.errors.InputError`).

Lowest layer: imports only :mod:`flutterrisk.errors` and NumPy.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.errors import InputError

__all__ = [
    "check_memory",
    "finite_array",
    "finite_scalar",
    "format_bytes",
    "memory_limit",
    "non_negative",
    "positive",
    "positive_int",
    "probability",
    "probability_array",
]


def finite_scalar(name: str, value: Any) -> float:
    """``value`` as a finite float, else :class:`InputError` naming ``name``.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        Anything ``float()`` takes.

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    InputError
        Not a number, or NaN / infinite.
    """
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(out):
        raise InputError(f"{name} must be finite, got {value!r}")
    return out


def positive(name: str, value: Any) -> float:
    """A finite, strictly positive float.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        Anything ``float()`` takes.

    Returns
    -------
    float
        ``float(value)``, > 0.
    """
    out = finite_scalar(name, value)
    if out <= 0.0:
        raise InputError(f"{name} must be > 0, got {out!r}")
    return out


def non_negative(name: str, value: Any) -> float:
    """A finite float >= 0.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        Anything ``float()`` takes.

    Returns
    -------
    float
        ``float(value)``, >= 0.
    """
    out = finite_scalar(name, value)
    if out < 0.0:
        raise InputError(f"{name} must be >= 0, got {out!r}")
    return out


def positive_int(name: str, value: Any) -> int:
    """An integer >= 1 (bools and non-integral floats are refused).

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        An integer, or a float equal to one.

    Returns
    -------
    int
        ``int(value)``, >= 1.
    """
    if isinstance(value, bool):
        raise InputError(f"{name} must be an integer >= 1, got {value!r}")
    try:
        out = int(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an integer >= 1, got {value!r}") from None
    if out != value or out < 1:
        raise InputError(f"{name} must be an integer >= 1, got {value!r}")
    return out


def probability(name: str, value: Any) -> float:
    """A float in [0, 1].

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : object
        Anything ``float()`` takes.

    Returns
    -------
    float
        ``float(value)``, in [0, 1].
    """
    out = finite_scalar(name, value)
    if not 0.0 <= out <= 1.0:
        raise InputError(f"{name} must be a probability in [0, 1], got {out!r}")
    return out


def finite_array(name: str, value: ArrayLike, ndim: int | None = 1) -> NDArray[np.float64]:
    """A finite float array (of dimension ``ndim`` if given), non-empty.

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : array_like
        Numbers.
    ndim : int or None
        The dimension required (default 1); None: any.

    Returns
    -------
    numpy.ndarray
        ``value`` as a float array.

    Raises
    ------
    InputError
        Not numbers, another dimension, empty, or a NaN / infinite entry (its index named).
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be an array of numbers") from None
    if ndim is not None and arr.ndim != ndim:
        raise InputError(f"{name} must be {ndim}-dimensional, got shape {arr.shape}")
    if arr.size == 0:
        raise InputError(f"{name} must not be empty")
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(f"{name} has a non-finite entry {arr[idx]!r} at index {idx}")
    return arr


def probability_array(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """A finite 1-D array with every entry in [0, 1].

    Parameters
    ----------
    name : str
        The parameter's name, for the message.
    value : array_like
        Probabilities.

    Returns
    -------
    numpy.ndarray
        ``value`` as a 1-D float array.
    """
    arr = finite_array(name, value)
    bad = (arr < 0.0) | (arr > 1.0)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(
            f"{name} must hold probabilities in [0, 1]; entry {i} is {arr[i]!r}"
        )
    return arr


def memory_limit() -> int | None:
    """Bytes of memory a run may use.

    The machine's physical memory, or the cgroup (container) limit when lower.

    Returns
    -------
    int or None
        The limit [bytes]; None when neither can be read.
    """
    import os

    limits = []
    try:
        limits.append(int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE")))
    except (AttributeError, ValueError, OSError):
        pass
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            with open(path) as fh:
                text = fh.read().strip()
        except OSError:
            continue
        if text.isdigit() and 0 < int(text) < 2**62:
            limits.append(int(text))
    return min(limits) if limits else None


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units: ``'3.4 GiB'``, ``'4.3e+06 TiB'`` beyond a PiB.

    Parameters
    ----------
    n : float
        A size [bytes].

    Returns
    -------
    str
        Three significant digits and the unit (B, KiB, MiB, GiB or TiB).
    """
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= scale:
            x = n / scale
            return f"{x:.3g} {unit}" if x < 1024 else f"{x:.2g} {unit}"
    return f"{int(n)} B"


def check_memory(what: str, nbytes: float, how: str, limit: int | None = None) -> None:
    """Refuse a size whose memory estimate exceeds what the machine has, before allocating.

    Parameters
    ----------
    what : str
        The size as the user gave it, e.g. ``"life.lives = 99999999999999999"``.
    nbytes : float
        The estimate [bytes].
    how : str
        How the estimate is made (e.g. ``"1.2e13 random-stream blocks x 400 B"``).
    limit : int, optional
        The limit [bytes]; default :func:`memory_limit` (no check when unknown).

    Raises
    ------
    InputError
        One line: the size, the estimate and how it is made, and the limit.
    """
    limit = memory_limit() if limit is None else limit
    if limit is not None and nbytes > limit:
        raise InputError(f"{what} needs about {format_bytes(nbytes)} of memory ({how}), more "
                         f"than this machine's {format_bytes(limit)}; use a smaller size")
