"""Reader for NASTRAN OUTPUT4 (``.op4``) matrix files, formatted (ASCII) and binary.

Formatted layout (as written by ``OUTPUT4 ...//0/unit`` with ``form=formatted``)::

    NCOL NROW FORM TYPE NAME FORMAT        header, 4I8 then A8 then the Fortran format
    ICOL IROW NW                           column record, 3I8
    v1 v2 ...                              NW words in the header's format
    ...
    NCOL+1 1 1                             end of matrix, one dummy word
    1.0

``TYPE``: 1 real single, 2 real double, 3 complex single, 4 complex double
(complex values are stored as real/imaginary pairs, so ``NW`` counts words, two
per complex entry). ``IROW`` is the first row of the non-zero stretch stored.
A negative ``NROW`` marks the sparse ("BIGMAT") layout, which is refused with a
clear error (not supported). Several matrices, even
with the same name (e.g. ``QHH`` for every Mach/reduced-frequency pair), are
stacked in one file; they are returned in file order under their name.

Binary files (Fortran unformatted, little or big endian, 4-byte record markers)
hold the same records: ``NCOL NROW FORM TYPE NAME(2 words)`` then per column
``ICOL IROW NW`` and the values.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flutterrisk.errors import DeckError, InputError

__all__ = ["read_op4"]

_RE_FMT = re.compile(r"(\d+)\s*[EeDd]\s*(\d+)\.(\d+)")


def read_op4(path: str | Path) -> dict[str, list[np.ndarray]]:
    """Read every matrix of an OUTPUT4 file.

    Parameters
    ----------
    path : str or Path
        The ``.op4`` file (formatted or binary; detected from the content).

    Returns
    -------
    dict
        ``{name: [matrix, ...]}`` with matrices as ``(nrow, ncol)`` float or complex
        NumPy arrays, in file order. Names are stripped of blanks.

    Raises
    ------
    InputError
        If the file does not exist.
    DeckError
        If the file is garbled: a bad header, a column record out of range, a
        value that is not a number, or the file ends inside a matrix. The message
        gives the matrix name and the line (or byte offset).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"op4 file {str(p)!r} does not exist")
    data = p.read_bytes()
    if not data:
        raise DeckError(f"op4 file {p.name!r} is empty")
    head = data[:4]
    if head in (b"\x18\x00\x00\x00", b"\x00\x00\x00\x18", b"\x1c\x00\x00\x00",
                b"\x00\x00\x00\x1c"):
        return _read_binary(p, data)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise DeckError(
            f"op4 file {p.name!r} is neither formatted ASCII nor a recognised binary OUTPUT4"
        ) from None
    return _read_formatted(p, text.splitlines())


def _dtype(typ: int, name: str, where: str) -> type:
    if typ in (1, 2):
        return float
    if typ in (3, 4):
        return complex
    raise DeckError(f"{where}: matrix {name!r} has TYPE={typ}, expected 1, 2, 3 or 4")


def _ints(line: str, n: int, where: str, what: str) -> list[int]:
    try:
        vals = [int(line[8 * i:8 * i + 8]) for i in range(n)]
    except ValueError:
        # tolerate free-format integers
        parts = line.split()
        if len(parts) < n:
            raise DeckError(f"{where}: expected {n} integers ({what}), got {line!r}") from None
        try:
            vals = [int(s) for s in parts[:n]]
        except ValueError:
            raise DeckError(f"{where}: expected {n} integers ({what}), got {line!r}") from None
    return vals


@dataclass
class _FormattedMatrix:
    """Header of one matrix of a formatted OUTPUT4 file, and the matrix being filled."""

    name: str
    ncol: int
    nrow: int
    per_line: int  # values per line of the Fortran format
    width: int  # characters per value
    words_per_entry: int  # 1 real, 2 complex
    mat: np.ndarray


def _formatted_header(p: Path, line: str, where: str) -> _FormattedMatrix:
    """Parse ``NCOL NROW FORM TYPE NAME FORMAT`` (dense layout only) into an empty matrix."""
    ncol, nrow, _form, typ = _ints(line, 4, where, "NCOL NROW FORM TYPE")
    name = line[32:40].strip() if len(line) >= 40 else line[32:].split()[0]
    fmt = line[40:].strip()
    m = _RE_FMT.search(fmt)
    if m is None:
        raise DeckError(f"{where}: matrix {name!r}: cannot read the Fortran format {fmt!r}")
    per_line, width = int(m.group(1)), int(m.group(2))
    dt = _dtype(typ, name, where)
    if nrow < 0:
        raise DeckError(f"{where}: matrix {name!r} is in the sparse (BIGMAT, NROW<0) "
                        f"layout, which is not supported; write it dense (OUTPUT4 with "
                        f"a positive 'sparse' parameter omitted)")
    if ncol <= 0 or nrow == 0:
        raise DeckError(f"{where}: matrix {name!r} has NCOL={ncol}, NROW={nrow}")
    wpe = 2 if dt is complex else 1
    return _FormattedMatrix(name, ncol, nrow, per_line, width, wpe,
                            np.zeros((nrow, ncol), dtype=dt))


def _formatted_words(p: Path, lines: list[str], start: int, count: int,
                     hm: _FormattedMatrix) -> tuple[np.ndarray, int]:
    """``count`` fixed-width words from line ``start`` on (a line may be cut short by
    blanks); returns them and the index of the line after the last one read."""
    vals: list[float] = []
    j = start
    while len(vals) < count:
        if j >= len(lines):
            raise DeckError(f"{p.name}: matrix {hm.name!r}: file ends inside a column "
                            f"(expected {count} words)")
        s = lines[j]
        for k in range(hm.per_line):
            if len(vals) >= count:
                break
            f = s[k * hm.width:(k + 1) * hm.width]
            if not f.strip():
                break
            try:
                vals.append(float(f.replace("D", "E")))
            except ValueError:
                raise DeckError(f"{p.name}:{j + 1}: matrix {hm.name!r}: value {f!r} is "
                                f"not a number") from None
        j += 1
    return np.asarray(vals), j


def _formatted_columns(p: Path, lines: list[str], i: int, hm: _FormattedMatrix) -> int:
    """Fill ``hm.mat`` from the column records starting at line ``i``, up to the
    end-of-matrix record (ICOL > NCOL); returns the index of the line after it."""
    name, ncol, nrow, wpe = hm.name, hm.ncol, hm.nrow, hm.words_per_entry
    while True:
        if i >= len(lines):
            raise DeckError(f"{p.name}: matrix {name!r}: file ends before the end-of-matrix "
                            f"record (column {ncol + 1})")
        where = f"{p.name}:{i + 1}"
        icol, irow, nw = _ints(lines[i], 3, where, "ICOL IROW NW")
        i += 1
        words, i = _formatted_words(p, lines, i, nw, hm)
        if icol > ncol:
            return i
        if icol < 1:
            raise DeckError(f"{where}: matrix {name!r}: column {icol} out of range 1..{ncol}")
        if nw % wpe:
            raise DeckError(f"{where}: matrix {name!r}: odd word count {nw} for complex data")
        ne = nw // wpe
        if irow < 1 or irow - 1 + ne > nrow:
            raise DeckError(f"{where}: matrix {name!r}: rows {irow}..{irow + ne - 1} of "
                            f"column {icol} exceed NROW={nrow}")
        vals = words[0::2] + 1j * words[1::2] if wpe == 2 else words
        hm.mat[irow - 1:irow - 1 + ne, icol - 1] = vals


def _read_formatted(p: Path, lines: list[str]) -> dict[str, list[np.ndarray]]:
    """Every matrix of a formatted (ASCII) OUTPUT4 file, blank lines between them skipped."""
    out: dict[str, list[np.ndarray]] = {}
    i = 0
    while i < len(lines):
        if not lines[i].strip():
            i += 1
            continue
        hm = _formatted_header(p, lines[i], f"{p.name}:{i + 1}")
        i = _formatted_columns(p, lines, i + 1, hm)
        out.setdefault(hm.name, []).append(hm.mat)
    if not out:
        raise DeckError(f"op4 file {p.name!r} holds no matrix")
    return out


def _read_binary(p: Path, data: bytes) -> dict[str, list[np.ndarray]]:
    # endianness from the first record marker
    endian = "<" if data[0] != 0 else ">"
    pos = 0
    out: dict[str, list[np.ndarray]] = {}

    def record(pos: int) -> tuple[bytes, int]:
        if pos + 4 > len(data):
            raise DeckError(f"{p.name}: binary op4 ends at byte {pos} inside a record marker")
        (ln,) = struct.unpack(endian + "i", data[pos:pos + 4])
        end = pos + 4 + ln
        if ln < 0 or end + 4 > len(data):
            raise DeckError(f"{p.name}: binary op4 record at byte {pos} has bad length {ln}")
        (ln2,) = struct.unpack(endian + "i", data[end:end + 4])
        if ln2 != ln:
            raise DeckError(f"{p.name}: binary op4 record at byte {pos}: markers {ln} != {ln2}")
        return data[pos + 4:end], end + 4

    while pos < len(data):
        rec, pos = record(pos)
        if len(rec) < 24:
            raise DeckError(f"{p.name}: binary op4 header record too short ({len(rec)} bytes)")
        ncol, nrow, form, typ = struct.unpack(endian + "4i", rec[:16])
        name = rec[16:24].decode("ascii", "replace").strip()
        where = f"{p.name} (byte {pos})"
        dt = _dtype(typ, name, where)
        single = typ in (1, 3)
        wsize = 4 if single else 8
        wfmt = "f" if single else "d"
        wpe = 2 if dt is complex else 1
        if nrow <= 0 or ncol <= 0:
            raise DeckError(f"{where}: matrix {name!r} has NCOL={ncol}, NROW={nrow} (sparse "
                            f"BIGMAT binary OP4 is not supported)")
        mat: np.ndarray = np.zeros((nrow, ncol), dtype=dt)
        while True:
            rec, pos = record(pos)
            if len(rec) < 12:
                raise DeckError(f"{where}: matrix {name!r}: short column record")
            icol, irow, nw = struct.unpack(endian + "3i", rec[:12])
            body = rec[12:]
            if icol > ncol:
                break
            # NW counts 4-byte words in binary files
            ne = nw * 4 // wsize // wpe
            if len(body) < ne * wpe * wsize or irow < 1 or irow - 1 + ne > nrow:
                raise DeckError(f"{where}: matrix {name!r}: bad column record {icol}")
            w = np.array(struct.unpack(endian + f"{ne * wpe}{wfmt}", body[:ne * wpe * wsize]))
            mat[irow - 1:irow - 1 + ne, icol - 1] = w[0::2] + 1j * w[1::2] if wpe == 2 else w
        _ = form
        out.setdefault(name, []).append(mat)
    return out
