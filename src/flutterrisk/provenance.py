"""Provenance of results: file hashes and library versions (one definition each).

:func:`file_sha256` is the identity of a file everywhere it is recorded (a deck's
``deck_sha256``, a panel side file, a model file or a single-file run store);
:func:`library_versions` the installed versions of the libraries a result depends on (a
surrogate card's ``versions``, the job's provenance). Both read only: nothing here
writes a file.
"""

from __future__ import annotations

import hashlib
import platform
from collections.abc import Iterable
from importlib import metadata
from pathlib import Path

__all__ = ["file_sha256", "library_versions"]

#: bytes read at a time when hashing a file
_BLOCK = 1 << 20


def file_sha256(path: str | Path) -> str:
    """SHA-256 of a file's bytes.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    str
        The hex digest (64 characters).
    """
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_BLOCK), b""):
            h.update(block)
    return h.hexdigest()


def library_versions(distributions: Iterable[str | tuple[str, str]], *,
                     python: bool = False) -> dict[str, str | None]:
    """Installed versions of ``flutterrisk`` and of the given distributions.

    Parameters
    ----------
    distributions : iterable of str or (str, str)
        Distribution names (``"numpy"``), or ``(distribution, key)`` pairs to record a
        distribution under another key (``("scikit-learn", "sklearn")``).
    python : bool
        Put the interpreter's version first, under ``"python"``.

    Returns
    -------
    dict
        ``{key: version}`` in the order ``python`` (when asked), ``flutterrisk``, then
        ``distributions``; None for a distribution that is not installed.
    """
    from flutterrisk import __version__

    out: dict[str, str | None] = {"python": platform.python_version()} if python else {}
    out["flutterrisk"] = __version__
    for entry in distributions:
        dist, key = (entry, entry) if isinstance(entry, str) else entry
        try:
            out[key] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[key] = None
    return out
