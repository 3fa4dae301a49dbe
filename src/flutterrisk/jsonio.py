"""The one JSON writer of flutterrisk: every command's ``--json`` goes through it.

:func:`to_jsonable` converts results to plain JSON types:

- ``dict`` keys become ``str``; ``list``/``tuple``/``set``/``frozenset`` become lists;
- NumPy arrays become (nested) lists, NumPy scalars Python scalars;
- **NaN and +-inf become ``null``** (strict JSON has no NaN; a reader sees "no value",
  e.g. a flutter speed that was not found, never the string ``NaN``);
- ``complex`` becomes ``{"real": ..., "imag": ...}``;
- ``pathlib.Path`` becomes ``str``; ``enum.Enum`` its value; ``datetime``/``date``
  ISO 8601;
- a dataclass instance becomes the dict of its fields; any other object with a
  ``to_dict()`` method is converted through it.

Anything else raises :class:`TypeError` naming the type and where it sits in the
document (``$.rows[3].velocity``), so a bad value is found before a file is written.

:func:`write_json` writes atomically: the document is serialised first, written
to a temporary file in the target's directory, flushed to disk, then moved over
the target with :func:`os.replace` -- a reader (or a crash) never sees a
half-written file. A path that cannot be written raises
:class:`~flutterrisk.errors.InputError` with a one-line message naming the path and
the reason; :func:`check_writable` does the same check before a long computation.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import enum
import json
import math
import os
import tempfile
from pathlib import Path
from typing import IO, Any

import numpy as np

from flutterrisk.errors import InputError

__all__ = ["check_writable", "dumps", "to_jsonable", "write_json", "write_text"]


def to_jsonable(obj: Any, _where: str = "$") -> Any:
    """A copy of ``obj`` made of JSON types only (see the module docstring).

    Parameters
    ----------
    obj : object
        Result to convert.
    _where : str
        Internal: the path of ``obj`` in the document, for the error message.

    Returns
    -------
    object
        ``dict``/``list``/``str``/``int``/``float`` (finite)/``bool``/``None``.

    Raises
    ------
    TypeError
        For a value of a type it does not know, naming the type and its place.
    """
    if obj is None or isinstance(obj, bool | str):
        return obj
    if isinstance(obj, dict):
        return {str(k.value if isinstance(k, enum.Enum) else k):
                to_jsonable(v, f"{_where}.{k}") for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v, f"{_where}[{i}]") for i, v in enumerate(obj)]
    if isinstance(obj, set | frozenset):
        items = sorted(obj, key=repr)
        return [to_jsonable(v, f"{_where}[{i}]") for i, v in enumerate(items)]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist(), _where)
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item(), _where)
    if isinstance(obj, int):
        return int(obj)
    if isinstance(obj, float):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, complex):
        return {"real": to_jsonable(obj.real), "imag": to_jsonable(obj.imag)}
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, enum.Enum):
        return to_jsonable(obj.value, _where)
    if isinstance(obj, _dt.datetime | _dt.date):
        return obj.isoformat()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name), f"{_where}.{f.name}")
                for f in dataclasses.fields(obj)}
    to_dict = getattr(obj, "to_dict", None)
    if callable(to_dict):
        return to_jsonable(to_dict(), _where)
    raise TypeError(f"cannot write a {type(obj).__name__} as JSON (at {_where})")


def dumps(obj: Any, indent: int | None = 2) -> str:
    """``obj`` as strict JSON text (NaN/inf as ``null``), ending in a newline.

    Parameters
    ----------
    obj : object
        Anything :func:`to_jsonable` takes.
    indent : int or None
        JSON indentation (None: one line).

    Returns
    -------
    str
        The JSON text.
    """
    return json.dumps(to_jsonable(obj), indent=indent, allow_nan=False) + "\n"


def check_writable(path: str | os.PathLike[str], what: str = "JSON file",
                   directory_ok: bool = False, parents: bool = True) -> Path:
    """Raise :class:`InputError` unless a file can be written at ``path``.

    The path must not be a directory (unless ``directory_ok``: a store kept as a
    folder of files), and its nearest existing ancestor must be a writable directory
    (missing parent directories are created by the writers). With ``parents=False``
    the parent directory itself must exist, as for a shell redirection (the CLI's
    ``--json`` and ``--plot FILE``: a mistyped folder is an error, not a new folder).

    Parameters
    ----------
    path : path
        Target file.
    what : str
        How the message calls it (e.g. ``"--json file"``).
    directory_ok : bool
        Accept an existing writable directory at ``path``.
    parents : bool
        Accept missing parent directories (default; the writer creates them). False:
        refuse them, naming the first missing one.

    Returns
    -------
    Path
    """
    p = Path(path)
    if str(path) == "":
        raise InputError(f"{what}: empty path")
    if p.is_dir() and directory_ok:
        if not os.access(p, os.W_OK | os.X_OK):
            raise InputError(f"cannot write {what} {str(path)!r}: directory not writable")
        return p
    if p.is_dir():
        raise InputError(f"cannot write {what} {str(path)!r}: it is a directory")
    parent = p.parent
    missing = None  # the first missing directory on the way down to ``path``
    while not parent.exists() and parent != parent.parent:
        missing = parent
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"cannot write {what} {str(path)!r}: {str(parent)!r} is not a "
                         f"directory")
    if missing is not None and not parents:
        raise InputError(f"cannot write {what} {str(path)!r}: directory {str(missing)!r} "
                         f"does not exist (create it first)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"cannot write {what} {str(path)!r}: directory {str(parent)!r} is "
                         f"not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"cannot write {what} {str(path)!r}: the file is not writable")
    return p


def _file_mode(p: Path) -> int:
    """The mode a plain ``open(p, "w")`` would leave: the old file's, or 0666 - umask."""
    try:
        return p.stat().st_mode & 0o777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


def write_json(path: str | os.PathLike[str] | IO[str], obj: Any, *, indent: int | None = 2,
               what: str = "JSON file") -> Path | None:
    """Write ``obj`` as JSON, atomically (temporary file + :func:`os.replace`).

    Parameters
    ----------
    path : path or text stream
        Target file (parent directories are created), or an open text stream
        (e.g. ``sys.stdout``), written directly.
    obj : object
        Converted by :func:`to_jsonable` (NaN/inf -> ``null``).
    indent : int, optional
        JSON indentation (None: one line).
    what : str
        How error messages call the file.

    Returns
    -------
    Path or None
        The file written (None for a stream).

    Raises
    ------
    InputError
        The path cannot be written (names the path and the reason).
    TypeError
        ``obj`` holds a value that has no JSON form.
    """
    text = dumps(obj, indent=indent)  # serialise first: a bad value leaves no file
    if hasattr(path, "write"):
        path.write(text)  # type: ignore[union-attr]
        path.flush()  # type: ignore[union-attr]
        return None
    return write_text(path, text, what=what)  # type: ignore[arg-type]


def write_text(path: str | os.PathLike[str], text: str, *, what: str = "file") -> Path:
    """Write ``text`` to ``path`` atomically (temporary file, fsync, :func:`os.replace`).

    The writing half of :func:`write_json`, for other text files (a drafted job TOML);
    parent directories are created.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    text : str
        Its content (written as UTF-8).
    what : str, default "file"
        What the file is, for the error message.

    Returns
    -------
    pathlib.Path
        The path written.

    Raises
    ------
    InputError
        The path cannot be written (names the path and the reason).
    """
    p = check_writable(path, what)
    tmp: str | None = None
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode(p))  # mkstemp's 0600 -> what open() would give
        os.replace(tmp, p)
        tmp = None
    except OSError as exc:
        raise InputError(f"cannot write {what} {str(p)!r}: "
                         f"{exc.strerror or exc}") from None
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
    return p
