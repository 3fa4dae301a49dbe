"""Readers for NASTRAN ``.f06`` printed output: flutter summaries and real eigenvalues.

The printed layouts differ between NASTRAN versions and flutter methods; this
module handles those found in the validation set:

- ``PK`` / ``K`` / ``KE`` summaries (MSC Nastran 2005-2020): the ``POINT =`` line
  carries ``MACH NUMBER`` and ``DENSITY RATIO``; seven columns
  ``KFREQ 1./KFREQ VELOCITY DAMPING FREQUENCY Re(p) Im(p)``;
- ``PKNL`` summaries (MSC Nastran, Simcenter Nastran): the ``POINT =`` line has only
  the method; nine columns with per-row ``DENSITY`` and ``MACH NO.``, and the same
  point continued over several pages (merged into one summary here);
- ``R E A L   E I G E N V A L U E S`` tables with or without the
  ``(BEFORE/AFTER AUGMENTATION ...)`` / ``(ACTUAL MODES USED ...)`` subtitle,
  continued over page breaks, including old MSC/NASTRAN 1998 output and
  generalised mass/stiffness printed as ``0.0``.

Every block records the 1-based line number of its header in the file, so a
test or report can cite where a reference value came from. (A summary as a
:class:`~flutterrisk.flutter.results.FlutterSolution`, for overlaying NASTRAN's
results on ours, is :func:`flutterrisk.problems.nastran_reference.summaries_to_solution`:
``io`` does not import ``flutter``.)
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import DeckError, InputError

__all__ = [
    "F06Crossing",
    "F06FlutterSummary",
    "F06RealEigenvalues",
    "flutter_crossings",
    "read_flutter_summaries",
    "read_real_eigenvalues",
]

_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[EeDd][-+]?\d+)?"
_RE_SUBCASE = re.compile(r"\bSUBCASE\s+(\d+)\s*$")
_RE_POINT = re.compile(r"POINT\s*=\s*(\d+)")
_RE_MACH = re.compile(r"MACH NUMBER\s*=\s*(" + _FLOAT + ")")
_RE_DRATIO = re.compile(r"DENSITY RATIO\s*=\s*(" + _FLOAT + ")")
_RE_METHOD = re.compile(r"METHOD\s*=\s*(\S+)")
_RE_CONFIG = re.compile(r"CONFIGURATION\s*=\s*(\S+)")


@dataclass(frozen=True)
class F06FlutterSummary:
    """One ``FLUTTER SUMMARY`` block (one branch, ``POINT =``, of one flight condition).

    Attributes
    ----------
    point : int
        1-based ``POINT =`` number (the mode/branch index in PK methods).
    mach : float
        Mach number of the block; for PKNL the common value of the rows, NaN if
        the rows differ (see :attr:`machs`).
    density_ratio : float
        Density ratio of the block (``FLFACT`` value over ``AERO`` RHOREF); for PKNL
        the common value of the rows, NaN if they differ (see :attr:`densities`).
    method : str
        ``"PK"``, ``"PKNL"``, ``"K"``, ``"KE"``, ...
    config : str
        Aerodynamic configuration name (``CONFIGURATION =``).
    kfreq, inv_kfreq, velocity, damping, frequency, eig_real, eig_imag : ndarray
        Columns of the table, one value per printed row. Velocity in deck units,
        damping as ``g``, frequency in Hz, eigenvalue ``p`` in 1/s.
    densities, machs : ndarray
        Per-row density (ratio) and Mach number; the PKNL columns, or the
        block's constants broadcast for the other methods.
    subcase : int or None
        Subcase of the page the block is printed on.
    line : int
        1-based line number of the ``FLUTTER  SUMMARY`` header of the (first) page.
    row_lines : tuple of int
        1-based line number of every table row.
    path : str
        File the block was read from.
    """

    point: int
    mach: float
    density_ratio: float
    method: str
    config: str
    kfreq: np.ndarray
    inv_kfreq: np.ndarray
    velocity: np.ndarray
    damping: np.ndarray
    frequency: np.ndarray
    eig_real: np.ndarray
    eig_imag: np.ndarray
    densities: np.ndarray
    machs: np.ndarray
    subcase: int | None
    line: int
    row_lines: tuple[int, ...]
    path: str = ""

    @property
    def n_rows(self) -> int:
        """Number of table rows."""
        return int(self.velocity.size)

    @property
    def eigenvalues(self) -> np.ndarray:
        """Complex eigenvalues ``p`` [1/s] of the rows."""
        return self.eig_real + 1j * self.eig_imag

    def provenance(self, row: int | None = None) -> str:
        """``"file:line"`` of the block (or of one of its rows)."""
        ln = self.line if row is None else self.row_lines[row]
        return f"{Path(self.path).name}:{ln}"


@dataclass(frozen=True)
class F06Crossing:
    """A zero crossing of damping (negative to positive) in one flutter summary.

    Attributes
    ----------
    point : int
        1-based ``POINT =`` (branch) number.
    mach, density_ratio : float
        Flight condition (interpolated for PKNL rows).
    v_low, v_high : float
        Velocities of the two rows that bracket ``g = 0`` (in row order: the last
        row with ``g < 0`` and the first row with ``g >= 0``).
    v_interp, f_interp : float
        Velocity and frequency [Hz] at ``g = 0`` by linear interpolation in ``g``.
    subcase : int or None
        Subcase of the summary.
    line : int
        Line number of the row with ``g >= 0`` (provenance).
    method : str
        Flutter method of the summary.
    """

    point: int
    mach: float
    density_ratio: float
    v_low: float
    v_high: float
    v_interp: float
    f_interp: float
    subcase: int | None = None
    line: int = 0
    method: str = ""


@dataclass(frozen=True)
class F06RealEigenvalues:
    """One ``R E A L   E I G E N V A L U E S`` table.

    Attributes
    ----------
    mode, extraction_order : ndarray of int
        Mode number and extraction order.
    eigenvalue : ndarray
        ``omega^2`` [rad^2/s^2].
    radians, cycles : ndarray
        Natural frequency in rad/s and Hz.
    generalized_mass, generalized_stiffness : ndarray
        Modal mass and stiffness (NASTRAN prints 0.0 for modes whose vectors were
        not computed).
    subtitle : str
        The parenthesised note under the title (e.g. ``"ACTUAL MODES USED IN THE
        DYNAMIC ANALYSIS"``), empty when absent.
    subcase : int or None
        Subcase of the page.
    line : int
        1-based line number of the table title.
    path : str
        File read.
    """

    mode: np.ndarray
    extraction_order: np.ndarray
    eigenvalue: np.ndarray
    radians: np.ndarray
    cycles: np.ndarray
    generalized_mass: np.ndarray
    generalized_stiffness: np.ndarray
    subtitle: str
    subcase: int | None
    line: int
    path: str = ""

    @property
    def n_modes(self) -> int:
        """Number of rows."""
        return int(self.mode.size)


def _read_lines(path: str | Path) -> tuple[Path, list[str]]:
    p = Path(path)
    if not p.is_file():
        raise InputError(f"f06 file {str(p)!r} does not exist")
    with p.open("r", encoding="latin-1") as fh:
        return p, fh.read().splitlines()


def _floats(line: str) -> list[float] | None:
    """All whitespace-separated fields as floats, or None if any is not a number."""
    parts = line.split()
    if not parts:
        return None
    out = []
    for s in parts:
        try:
            out.append(float(s.replace("D", "E").replace("d", "e")))
        except ValueError:
            return None
    return out


def _is_page_header(line: str) -> bool:
    return line.startswith("1") and "PAGE" in line


def _subcase_of(line: str) -> int | None:
    if not line.startswith("0"):
        return None
    m = _RE_SUBCASE.search(line.rstrip())
    return int(m.group(1)) if m else None


@dataclass
class _SummaryHeader:
    """The title lines of one FLUTTER SUMMARY block, up to its KFREQ column header."""

    config: str
    point: int
    mach: float
    dratio: float
    method: str
    kfreq_line: int  # 0-based index of the KFREQ column-header line


def _summary_header(p: Path, lines: list[str], head: int) -> _SummaryHeader:
    """Read CONFIGURATION, POINT, MACH NUMBER, DENSITY RATIO and METHOD from the (at
    most 7) lines after the ``FLUTTER  SUMMARY`` line ``head``, up to the KFREQ header."""
    n = len(lines)
    config = ""
    point = None
    mach = float("nan")
    dratio = float("nan")
    method = ""
    j = head + 1
    while j < min(n, head + 8):
        t = lines[j]
        if (m := _RE_CONFIG.search(t)) is not None:
            config = m.group(1)
        if (m := _RE_POINT.search(t)) is not None:
            point = int(m.group(1))
            if (mm := _RE_MACH.search(t)) is not None:
                mach = float(mm.group(1))
            if (mm := _RE_DRATIO.search(t)) is not None:
                dratio = float(mm.group(1))
            if (mm := _RE_METHOD.search(t)) is not None:
                method = mm.group(1)
        if "KFREQ" in t:
            break
        j += 1
    if point is None or j >= n or "KFREQ" not in lines[j]:
        raise DeckError(
            f"{p.name}:{head + 1}: FLUTTER SUMMARY block without a 'POINT =' line and "
            f"a KFREQ column header"
        )
    return _SummaryHeader(config, point, mach, dratio, method, j)


def _summary_rows(p: Path, lines: list[str], start: int, ncol: int,
                  layout: str) -> tuple[list[list[float]], list[int], int]:
    """The numeric rows of a summary table from line ``start``: (rows, their 1-based line
    numbers, index of the first line after the table). Blank lines before the first row
    are skipped; a blank line after rows, or a non-numeric line, ends the table."""
    n = len(lines)
    rows: list[list[float]] = []
    rlines: list[int] = []
    j = start
    while j < n:
        t = lines[j]
        if not t.strip():
            j += 1
            if rows:
                # a blank line after rows ends the table
                break
            continue
        vals = _floats(t)
        if vals is None:
            break
        if len(vals) != ncol:
            raise DeckError(
                f"{p.name}:{j + 1}: flutter summary row has {len(vals)} fields, "
                f"expected {ncol} ({layout} layout)"
            )
        rows.append(vals)
        rlines.append(j + 1)
        j += 1
    return rows, rlines, j


def _summary_columns(arr: np.ndarray, pknl: bool, mach: float,
                     dratio: float) -> dict[str, np.ndarray]:
    """Named columns of a table: PKNL prints density and Mach per row (9 columns); the
    other layouts (7 columns) take them from the block header."""
    if pknl:
        return {
            "kfreq": arr[:, 0], "inv_kfreq": arr[:, 1], "densities": arr[:, 2],
            "machs": arr[:, 3], "velocity": arr[:, 4], "damping": arr[:, 5],
            "frequency": arr[:, 6], "eig_real": arr[:, 7], "eig_imag": arr[:, 8],
        }
    return {
        "kfreq": arr[:, 0], "inv_kfreq": arr[:, 1], "velocity": arr[:, 2],
        "damping": arr[:, 3], "frequency": arr[:, 4], "eig_real": arr[:, 5],
        "eig_imag": arr[:, 6],
        "densities": np.full(arr.shape[0], dratio),
        "machs": np.full(arr.shape[0], mach),
    }


def _common_value(col: np.ndarray) -> float:
    """The value every row of ``col`` has, NaN if the rows differ or there are none."""
    return float(col[0]) if col.size and np.all(col == col[0]) else float("nan")


def _summary_from_block(p: Path, b: dict[str, Any]) -> F06FlutterSummary:
    """One merged block as a summary (PKNL: Mach and density ratio common to all rows)."""
    c = b["cols"]
    mach, dratio = b["mach"], b["dratio"]
    if b["key"][4]:  # PKNL: common value if all rows agree
        mach = _common_value(c["machs"])
        dratio = _common_value(c["densities"])
    return F06FlutterSummary(
        point=b["point"], mach=mach, density_ratio=dratio, method=b["method"],
        config=b["config"], subcase=b["subcase"], line=b["line"],
        row_lines=tuple(b["row_lines"]), path=str(p), **c,
    )


def read_flutter_summaries(path: str | Path) -> list[F06FlutterSummary]:
    """Parse every ``FLUTTER  SUMMARY`` block of an f06 file.

    Consecutive blocks with the same subcase, point, method, configuration and
    flight condition (a table continued on the next page, as PKNL prints it) are
    merged into one summary.

    Parameters
    ----------
    path : str or Path
        The ``.f06`` file.

    Returns
    -------
    list of F06FlutterSummary
        In file order. Empty if the file has no flutter summary.

    Raises
    ------
    InputError
        If the file does not exist.
    DeckError
        If a summary block is garbled (no ``POINT =`` line, an unknown column
        layout, or a row with the wrong number of fields); the message gives the
        line number.
    """
    p, lines = _read_lines(path)
    blocks: list[dict[str, Any]] = []
    subcase: int | None = None
    n = len(lines)
    i = 0
    while i < n:
        line = lines[i]
        sc = _subcase_of(line)
        if sc is not None:
            subcase = sc
        if "FLUTTER  SUMMARY" not in line:
            i += 1
            continue
        h = _summary_header(p, lines, i)
        header = lines[h.kfreq_line].upper()
        pknl = "DENSITY" in header and "MACH" in header
        ncol = 9 if pknl else 7
        rows, rlines, j = _summary_rows(p, lines, h.kfreq_line + 1, ncol,
                                        "PKNL" if pknl else h.method)
        arr = np.array(rows, dtype=float).reshape(-1, ncol)
        cols = _summary_columns(arr, pknl, h.mach, h.dratio)
        key = (subcase, h.point, h.method, h.config, pknl,
               None if pknl else (h.mach, h.dratio))
        if blocks and blocks[-1]["key"] == key:
            prev = blocks[-1]
            for name, col in cols.items():
                prev["cols"][name] = np.concatenate([prev["cols"][name], col])
            prev["row_lines"].extend(rlines)
        else:
            blocks.append({"key": key, "point": h.point, "method": h.method,
                           "config": h.config, "mach": h.mach, "dratio": h.dratio,
                           "subcase": subcase, "line": i + 1, "cols": cols,
                           "row_lines": rlines})
        i = j
    return [_summary_from_block(p, b) for b in blocks]


def flutter_crossings(
    summaries: list[F06FlutterSummary], *, g_tol: float = 1e-6
) -> list[F06Crossing]:
    """Damping zero crossings (``g`` from negative to ``>= 0``) of every summary.

    Rows are taken in printed order; ``g = 0`` is located by linear
    interpolation between the bracketing rows, and the frequency (and, for
    PKNL, Mach and density) interpolated with the same weight.

    Parameters
    ----------
    summaries : list of F06FlutterSummary
        From :func:`read_flutter_summaries`.
    g_tol : float
        Sign changes whose damping jump ``g[j+1] - g[j]`` is at most ``g_tol`` are
        round-off (NASTRAN prints ``|g| ~ 1e-14`` for modes without aerodynamic
        coupling, e.g. in-plane modes) and are not reported.

    Returns
    -------
    list of F06Crossing
        In summary order, then row order.
    """
    if not np.isfinite(g_tol) or g_tol < 0:
        raise InputError(f"g_tol must be finite and >= 0, got {g_tol!r}")
    out: list[F06Crossing] = []
    for s in summaries:
        g = s.damping
        for j in range(g.size - 1):
            if g[j] < 0.0 <= g[j + 1] and g[j + 1] - g[j] > g_tol:
                t = -g[j] / (g[j + 1] - g[j])

                def lerp(a: np.ndarray, j: int = j, t: float = t) -> float:
                    return float(a[j] + t * (a[j + 1] - a[j]))

                out.append(F06Crossing(
                    point=s.point, mach=lerp(s.machs), density_ratio=lerp(s.densities),
                    v_low=float(s.velocity[j]), v_high=float(s.velocity[j + 1]),
                    v_interp=lerp(s.velocity), f_interp=lerp(s.frequency),
                    subcase=s.subcase, line=s.row_lines[j + 1], method=s.method,
                ))
    return out


def _eig_row(line: str) -> list[float] | None:
    vals = _floats(line)
    if vals is None or len(vals) != 7:
        return None
    if vals[0] != int(vals[0]) or vals[1] != int(vals[1]):
        return None
    return vals


def read_real_eigenvalues(path: str | Path) -> list[F06RealEigenvalues]:
    """Parse every ``R E A L   E I G E N V A L U E S`` table of an f06 file.

    A table continued after a page break (page header, then rows whose mode
    number follows on) is merged.

    Parameters
    ----------
    path : str or Path
        The ``.f06`` file.

    Returns
    -------
    list of F06RealEigenvalues
        In file order (NASTRAN prints the table before and after residual-vector
        augmentation and, in SOL 145, for the modes used; check ``subtitle``).

    Raises
    ------
    InputError
        If the file does not exist.
    DeckError
        If a table has a title but no rows.
    """
    p, lines = _read_lines(path)
    out: list[F06RealEigenvalues] = []
    subcase: int | None = None
    n = len(lines)
    i = 0
    while i < n:
        line = lines[i]
        sc = _subcase_of(line)
        if sc is not None:
            subcase = sc
        if "R E A L   E I G E N V A L U E S" not in line:
            i += 1
            continue
        head = i
        subtitle = ""
        j = i + 1
        if j < n and lines[j].strip().startswith("("):
            subtitle = lines[j].strip().strip("()").strip()
            j += 1
        # skip the two column-header lines
        while j < n and _eig_row(lines[j]) is None and j < head + 6:
            j += 1
        rows: list[list[float]] = []
        while j < n:
            vals = _eig_row(lines[j])
            if vals is not None:
                rows.append(vals)
                j += 1
                continue
            if rows and _is_page_header(lines[j]):
                # possible continuation on the next page
                k = j + 3
                while k < n and not lines[k].strip():
                    k += 1
                nxt = _eig_row(lines[k]) if k < n else None
                if nxt is not None and int(nxt[0]) == int(rows[-1][0]) + 1:
                    sc2 = _subcase_of(lines[j + 2]) if j + 2 < n else None
                    if sc2 is not None:
                        subcase = sc2
                    j = k
                    continue
            break
        if not rows:
            raise DeckError(f"{p.name}:{head + 1}: REAL EIGENVALUES table without rows")
        a = np.array(rows)
        out.append(F06RealEigenvalues(
            mode=a[:, 0].astype(int), extraction_order=a[:, 1].astype(int),
            eigenvalue=a[:, 2], radians=a[:, 3], cycles=a[:, 4],
            generalized_mass=a[:, 5], generalized_stiffness=a[:, 6],
            subtitle=subtitle, subcase=subcase, line=head + 1, path=str(p),
        ))
        i = j
    return out
