"""Project-wide settings: where the validation data live.

The NASTRAN reference decks and their f06/op4 results are not shipped inside the
package. They are found through the environment variable
``FLUTTERRISK_VALIDATION_DIR``; when it is unset, the default is
``<repository>/../shared/validation`` (the layout used in development and CI).
"""

from __future__ import annotations

import os
from pathlib import Path

from flutterrisk.errors import InputError

__all__ = [
    "ENV_VALIDATION_DIR",
    "REPO_ROOT",
    "nastran_validation_file",
    "validation_dir",
]


ENV_VALIDATION_DIR = "FLUTTERRISK_VALIDATION_DIR"

#: Repository root for an editable install (``src/flutterrisk/settings.py`` -> root).
REPO_ROOT = Path(__file__).resolve().parents[2]


def validation_dir() -> Path:
    """Directory holding the reference data (``nastran/`` and friends).

    Returns
    -------
    pathlib.Path
        ``$FLUTTERRISK_VALIDATION_DIR`` if set, else ``<repo>/../shared/validation``.

    Raises
    ------
    InputError
        If the directory does not exist (the message says how to set it).
    """
    env = os.environ.get(ENV_VALIDATION_DIR)
    path = Path(env).expanduser() if env else (REPO_ROOT.parent / "shared" / "validation")
    if not path.is_dir():
        raise InputError(
            f"validation data directory {str(path)!r} does not exist; set "
            f"{ENV_VALIDATION_DIR} to the folder that contains 'nastran/'"
        )
    return path


def nastran_validation_file(*parts: str) -> Path:
    """Path of a file below ``<validation_dir>/nastran``, checked to exist.

    Parameters
    ----------
    *parts : str
        Path components below ``nastran/``.

    Returns
    -------
    Path
        The file.

    Examples
    --------
    >>> nastran_validation_file("bah_plane", "bah_plane_qhh.op4")  # doctest: +SKIP
    """
    path = validation_dir().joinpath("nastran", *parts)
    if not path.exists():
        raise InputError(f"validation file {str(path)!r} not found")
    return path
