"""NASTRAN bulk-data and case-control reader (the only module of ours that imports pyNastran).

``read_deck(path)`` parses a deck (with its INCLUDE files) through pyNastran and turns
it into a :class:`NastranDeck` of the plain dataclasses of
:mod:`flutterrisk.io.deck_cards`; geometry is resolved to the basic system
(coordinate systems CORD1R/C/S and CORD2R/C/S, GRID CP, CAERO1 CP).

Cards
-----
Every bulk-data card is either

- *supported* (read into the deck): the structural cards of
  :data:`STRUCTURAL_CARDS`, the aeroelastic cards of :data:`AERO_CARDS`;
- *ignorable* (:data:`IGNORED_CARDS`): output, plotting, static-load, optimisation
  and solution-control cards that do not change normal modes or flutter;
- anything else *matters* and is not supported: :func:`read_deck` raises
  :class:`~flutterrisk.errors.UnsupportedCardError` listing those cards (pass
  ``strict=False`` to keep them in ``deck.unsupported`` instead).

Referenced cards that are missing (a coordinate system, a property, a material, a
grid) raise :class:`~flutterrisk.errors.DeckError` naming the card, its id and the
field, either here (coordinate systems, grids of coordinate systems, CAERO1 CP,
SPC/MPC/METHOD sets) or when the FE model is built
(:class:`flutterrisk.structures.fe.FEModel`: properties, materials, element grids).

Example
-------
>>> deck = read_deck("bah_plane.bdf")                      # doctest: +SKIP
>>> deck.grids[7].xyz, deck.subcases[0].method              # doctest: +SKIP
"""

from __future__ import annotations

import io
import logging
import math
import os
import re
import tempfile
import threading
from collections.abc import Callable, Iterable
from contextlib import chdir, redirect_stderr, redirect_stdout
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.errors import DeckError, InputError, UnsupportedCardError
from flutterrisk.io.deck_cards import (
    Aefact,
    Aelist,
    Aero,
    Aeros,
    Caero1,
    Cbar,
    Cbeam,
    Cbush,
    Celas1,
    Celas2,
    Cmass1,
    Cmass2,
    Conm1,
    Conm2,
    Conrod,
    Coord,
    Cquad4,
    Crod,
    Cshear,
    Ctria3,
    Dmig,
    Eigr,
    Eigrl,
    Flfact,
    Flutter,
    Grid,
    Mkaero,
    Mpc,
    Nsm,
    Paero1,
    Param,
    Pbar,
    Pbeam,
    Pbush,
    PComp,
    Pelas,
    Pmass,
    Prod,
    Rbar,
    Rbe1,
    Rbe2,
    Rbe3,
    Set1,
    Set2,
    Spline1,
    Spline2,
    Spline4,
    Spline5,
    Subcase,
    Tabdmp1,
    components,
)
from flutterrisk.io.material_cards import Mat1, Mat2, Mat8, Material, PShear, PShell

__all__ = [
    "AERO_CARDS",
    "IGNORED_CARDS",
    "STRUCTURAL_CARDS",
    "NastranDeck",
    "deck_from_f06_echo",
    "read_deck",
]

#: structural cards read into the deck
STRUCTURAL_CARDS = frozenset(
    """GRID GRDSET CORD1R CORD1C CORD1S CORD2R CORD2C CORD2S CBAR PBAR PBARL CBEAM PBEAM CROD PROD
    CONROD CELAS1 CELAS2 PELAS CBUSH PBUSH CONM1 CONM2 CMASS1 CMASS2 PMASS CQUAD4 CTRIA3 PSHELL
    PCOMP PCOMPG
    CSHEAR PSHEAR MAT1 MAT2 MAT8 RBE1 RBE2 RBAR RBE3 MPC MPCADD SPC SPC1 SPCADD ASET ASET1 OMIT
    OMIT1 EIGRL EIGR PARAM NSM NSM1 NSML NSML1 NSMADD DMIG""".split()
)
#: aeroelastic cards read into the deck
AERO_CARDS = frozenset(
    """AERO AEROS CAERO1 PAERO1 SPLINE1 SPLINE2 SPLINE4 SPLINE5 SET1 SET2 AELIST AEFACT
    FLUTTER FLFACT MKAERO1 MKAERO2 TABDMP1""".split()
)
#: cards that change neither normal modes nor flutter (output, plots, static loads,
#: static aeroelasticity, optimisation, thermal, solution control)
IGNORED_CARDS = frozenset(
    """ENDDATA MDLPRM PLOTEL SUPORT SUPORT1 FORCE FORCE1 FORCE2 MOMENT MOMENT1 MOMENT2 LOAD
    GRAV PLOAD PLOAD1 PLOAD2 PLOAD4 TEMP TEMPD DAREA DLOAD RLOAD1 RLOAD2 TLOAD1 TLOAD2 FREQ
    FREQ1 FREQ2 TSTEP TABLED1 TABLED2 TABLED3 TABLED4 EIGC EIGB DTI AESTAT AESURF AESURFS
    AELINK TRIM DIVERG UXVEC GUST MONPNT1 ACCEL ACCEL1 NLPARM DESVAR DRESP1 DRESP2 DCONSTR
    DCONADD DVPREL1 DVPREL2 DVMREL1 DOPTPRM MAT4 MAT5 CSSCHD TABLES1 ECHOON ECHOOFF""".split()
)

_RAW_PARSED = frozenset({"SET2"})  # cards pyNastran 1.3.4 rejects but we read ourselves


def _f(value: Any, default: float = 0.0) -> float:
    """Float of a pyNastran field (None -> default)."""
    if value is None:
        return default
    return float(value)


def _i(value: Any, default: int | None = None) -> int | None:
    if value is None or value == "":
        return default
    return int(value)


def _blank_mid(value: Any) -> int | None:
    if value is None or value == 0:
        return None
    return int(value)


def _unsupported(deck: NastranDeck, card: str) -> None:
    """Count one card of type ``card`` that the reader does not turn into a deck card."""
    deck.unsupported[card] = deck.unsupported.get(card, 0) + 1


def _fields_float(raw: str, card: str, sid: int | None, name: str) -> float:
    try:
        s = raw.strip().upper().replace("D", "E")
        m = re.fullmatch(r"([+-]?\d*\.?\d*)([+-]\d+)", s)
        if m and "E" not in s:
            s = f"{m.group(1)}E{m.group(2)}"
        return float(s)
    except ValueError:
        raise DeckError(f"expected a real number, got {raw!r}", card, sid, name) from None


@dataclass
class NastranDeck:
    """A parsed NASTRAN deck as plain data (no pyNastran objects).

    Attributes
    ----------
    path : pathlib.Path
        Main deck file.
    sol : str
        Solution sequence (``"145"``, ``"103"``, ``"SEFLUTTR"``...).
    grids : dict[int, Grid]
        Grid points with their basic positions ``xyz``.
    coords : dict[int, Coord]
        Coordinate systems including the basic system 0.
    elements : dict[str, dict[int, object]]
        Elements by card name (``"CBAR"``, ``"CQUAD4"``...), then by EID.
    properties : dict[int, object]
        PBAR/PBEAM/PROD/PELAS/PMASS/PBUSH/PSHELL/PSHEAR by PID.
    materials : dict[int, Material]
        MAT1/MAT2/MAT8 by MID.
    masses : dict[str, dict[int, object]]
        CONM2/CMASS1/CMASS2 by card name, then EID.
    rigid : dict[int, Rbe1 | Rbe2 | Rbar | Rbe3]
        Rigid elements by EID.
    mpcs, spcs : dict[int, list]
        MPC equations and SPC ``(nid, components)`` pairs by set id (before
        MPCADD/SPCADD; use :meth:`mpc_set` / :meth:`spc_set`).
    mpcadds, spcadds : dict[int, tuple[int, ...]]
        MPCADD/SPCADD cards: the set ids each combines, by set id.
    aset, omit : list[tuple[int, tuple[int, ...]]]
        ASET/ASET1 and OMIT/OMIT1 ``(nid, components)`` (static condensation).
    methods : dict[int, Eigrl | Eigr]
        Real eigenvalue methods by SID.
    nsms : dict[int, list[Nsm]]
        NSM/NSM1/NSML/NSML1 cards by set id.
    dmig : dict[str, Dmig]
        DMIG matrices by name.
    nsmadds : dict[int, tuple[int, ...]]
        NSMADD cards: the set ids each combines, by set id.
    aero, aeros : Aero | None, Aeros | None
    caero1, paero1, splines, set1, set2, aelists, aefacts, flutters, flfacts, tabdmp1
        Aeroelastic cards by id (``splines`` holds SPLINE1/2/4/5 by EID).
    mkaero : list[Mkaero]
        MKAERO1/MKAERO2 cards in deck order.
    params : dict[str, Param]
        PARAM cards by name (upper case).
    subcases : list[Subcase]
        Case-control subcases with global entries merged in (one subcase, id 1,
        when the deck has none).
    card_count : dict[str, int]
        How many of each bulk-data card were read.
    unsupported : dict[str, int]
        Cards that matter but are not supported (only filled with ``strict=False``).
    """

    path: Path
    sol: str = ""
    grids: dict[int, Grid] = field(default_factory=dict)
    coords: dict[int, Coord] = field(default_factory=dict)
    elements: dict[str, dict[int, Any]] = field(default_factory=dict)
    properties: dict[int, Any] = field(default_factory=dict)
    materials: dict[int, Material] = field(default_factory=dict)
    masses: dict[str, dict[int, Any]] = field(default_factory=dict)
    rigid: dict[int, Rbe1 | Rbe2 | Rbar | Rbe3] = field(default_factory=dict)
    mpcs: dict[int, list[Mpc]] = field(default_factory=dict)
    mpcadds: dict[int, tuple[int, ...]] = field(default_factory=dict)
    spcs: dict[int, list[tuple[int, tuple[int, ...]]]] = field(default_factory=dict)
    spcadds: dict[int, tuple[int, ...]] = field(default_factory=dict)
    aset: list[tuple[int, tuple[int, ...]]] = field(default_factory=list)
    omit: list[tuple[int, tuple[int, ...]]] = field(default_factory=list)
    methods: dict[int, Eigrl | Eigr] = field(default_factory=dict)
    nsms: dict[int, list[Nsm]] = field(default_factory=dict)
    dmig: dict[str, Dmig] = field(default_factory=dict)
    nsmadds: dict[int, tuple[int, ...]] = field(default_factory=dict)
    aero: Aero | None = None
    aeros: Aeros | None = None
    caero1: dict[int, Caero1] = field(default_factory=dict)
    paero1: dict[int, Paero1] = field(default_factory=dict)
    splines: dict[int, Spline1 | Spline2 | Spline4 | Spline5] = field(default_factory=dict)
    set1: dict[int, Set1] = field(default_factory=dict)
    set2: dict[int, Set2] = field(default_factory=dict)
    aelists: dict[int, Aelist] = field(default_factory=dict)
    aefacts: dict[int, Aefact] = field(default_factory=dict)
    flutters: dict[int, Flutter] = field(default_factory=dict)
    flfacts: dict[int, Flfact] = field(default_factory=dict)
    mkaero: list[Mkaero] = field(default_factory=list)
    tabdmp1: dict[int, Tabdmp1] = field(default_factory=dict)
    params: dict[str, Param] = field(default_factory=dict)
    subcases: list[Subcase] = field(default_factory=list)
    card_count: dict[str, int] = field(default_factory=dict)
    unsupported: dict[str, int] = field(default_factory=dict)

    # ------------------------------------------------------------------ helpers
    def param(self, name: str, default: object = None) -> object:
        """Value of ``PARAM name`` (first value), or ``default``."""
        p = self.params.get(name.upper())
        return default if p is None else p.value

    @property
    def wtmass(self) -> float:
        """PARAM WTMASS (default 1.0): factor applied to every mass."""
        return float(self.param("WTMASS", 1.0))  # type: ignore[arg-type]

    @property
    def coupled_mass(self) -> bool:
        """PARAM COUPMASS > 0: coupled (consistent) element mass, else lumped."""
        return int(self.param("COUPMASS", -1)) > 0  # type: ignore[call-overload]

    def subcase(self, sid: int | None = None) -> Subcase:
        """Subcase ``sid`` (the first one when None)."""
        if sid is None:
            return self.subcases[0]
        for s in self.subcases:
            if s.id == sid:
                return s
        raise InputError(
            f"subcase {sid} not in deck {self.path.name}; subcases: "
            f"{[s.id for s in self.subcases]}"
        )

    def spc_set(self, sid: int | None) -> list[tuple[int, tuple[int, ...]]]:
        """SPC/SPC1 ``(nid, components)`` of set ``sid`` with SPCADD resolved."""
        if sid is None:
            return []
        out: list[tuple[int, tuple[int, ...]]] = []
        self._collect(sid, self.spcs, self.spcadds, "SPC", out, set())
        return out

    def mpc_set(self, sid: int | None) -> list[Mpc]:
        """MPC equations of set ``sid`` with MPCADD resolved."""
        if sid is None:
            return []
        out: list[Mpc] = []
        self._collect(sid, self.mpcs, self.mpcadds, "MPC", out, set())
        return out

    def _collect(self, sid: int, base: dict, adds: dict, card: str, out: list,
                 seen: set[int]) -> None:
        if sid in seen:
            raise DeckError(f"{card}ADD set {sid} refers to itself", f"{card}ADD", sid)
        seen.add(sid)
        found = False
        if sid in base:
            out.extend(base[sid])
            found = True
        if sid in adds:
            found = True
            for s in adds[sid]:
                self._collect(s, base, adds, card, out, seen)
        if not found:
            raise DeckError(
                f"{card} set {sid} requested by the case control is not defined",
                card, sid, "SID",
            )

    def nsm_set(self, sid: int | None) -> list[Nsm]:
        """NSM/NSM1/NSML/NSML1 entries of set ``sid`` with NSMADD resolved."""
        if sid is None:
            return []
        out: list[Nsm] = []
        self._collect(sid, self.nsms, self.nsmadds, "NSM", out, set())
        return out

    def method(self, sid: int | None) -> Eigrl | Eigr | None:
        """EIGRL/EIGR ``sid`` (DeckError when missing; None for ``sid=None``)."""
        if sid is None:
            return None
        if sid not in self.methods:
            raise DeckError(
                f"METHOD = {sid} in the case control but no EIGRL/EIGR {sid} in the bulk data",
                "EIGRL", sid, "SID",
            )
        return self.methods[sid]

    def all_elements(self) -> Iterable[tuple[str, Any]]:
        """(card name, element) pairs of every structural element."""
        for name, group in self.elements.items():
            for e in group.values():
                yield name, e


# ====================================================================== reading


def _needs_punch(path: Path) -> bool:
    """True when the main file is bulk data only (no executive/case control)."""
    try:
        text = path.read_text(errors="replace").upper()
    except OSError as exc:
        raise InputError(f"cannot read deck {str(path)!r}: {exc}") from None
    return "BEGIN BULK" not in text and "CEND" not in text


_CARD_IN_MSG = re.compile(r"card=\[\s*'([A-Za-z0-9*]+)")
_PROBLEM_IN_MSG = re.compile(r"problem adding \[\s*'([A-Za-z0-9*]+)'\s*,\s*'?(\d+)")


_PARSE_LOCK = threading.Lock()


def _parse_with_pynastran(path: Path) -> Any:
    try:
        from pyNastran.bdf.bdf import BDF
    except ImportError as exc:  # pragma: no cover - dependency is mandatory
        raise InputError(f"pyNastran is required to read decks: {exc}") from None
    model = BDF(debug=None, log=_quiet_logger())
    punch = _needs_punch(path)
    sink = io.StringIO()
    try:
        # pyNastran dumps 'pyNastran_crash.bdf' into the working directory when a
        # deck fails to parse: run it from a scratch directory so that nothing is
        # ever written beside the user's (or the read-only validation) files.
        with _PARSE_LOCK, tempfile.TemporaryDirectory(prefix="flutterrisk-pynastran-") as tmp, \
                chdir(tmp), redirect_stdout(sink), redirect_stderr(sink):
            model.read_bdf(os.fspath(path), xref=False, punch=punch, validate=False,
                           encoding="latin-1")
    except DeckError:
        raise
    except (FileNotFoundError, OSError) as exc:
        raise InputError(f"cannot read deck {str(path)!r} or one of its INCLUDE files: "
                         f"{exc}") from None
    except Exception as exc:  # pyNastran raises bare SyntaxError/ValueError/KeyError/...
        msg = str(exc).strip().replace("\n", " ")
        logged = sink.getvalue()
        card = None
        card_id = None
        m = _CARD_IN_MSG.search(msg) or _PROBLEM_IN_MSG.search(logged)
        if m:
            card = m.group(1).rstrip("*").upper()
        m2 = _PROBLEM_IN_MSG.search(logged)
        if m2:
            card = m2.group(1).rstrip("*").upper()
            card_id = int(m2.group(2))
        if len(msg) > 400:
            msg = msg[:400] + " ..."
        raise DeckError(f"cannot parse deck {path.name}: {type(exc).__name__}: {msg}",
                        card, card_id) from None
    return model


def _quiet_logger() -> logging.Logger:
    log = logging.getLogger("flutterrisk.pynastran")
    log.setLevel(logging.CRITICAL)
    log.propagate = False
    return log


def read_deck(path: str | Path, *, strict: bool = True) -> NastranDeck:
    """Read a NASTRAN deck (bulk data, case control, INCLUDE files).

    Parameters
    ----------
    path : str or pathlib.Path
        Main deck file (``.bdf``/``.dat``/``.nas``); a bulk-data-only file works too.
    strict : bool
        Raise :class:`~flutterrisk.errors.UnsupportedCardError` for cards that matter
        but are not supported (default). With ``False`` they are listed in
        ``deck.unsupported`` and otherwise skipped.

    Returns
    -------
    NastranDeck

    Raises
    ------
    InputError
        File missing or unreadable.
    DeckError
        Unparsable card, missing coordinate system or grid of a coordinate system.
    UnsupportedCardError
        Cards that matter to the analysis but are not supported (``strict=True``).
    """
    path = Path(path)
    _check_text_file(path)
    model = _parse_with_pynastran(path.resolve())
    deck = NastranDeck(path=path)
    deck.sol = "" if model.sol is None else str(model.sol)
    if model.sol_method is not None and not deck.sol:
        deck.sol = str(model.sol_method)
    deck.card_count = {k: int(v) for k, v in model.card_count.items()}

    raw_cards = _raw_rejects(model)
    # pyNastran's card_count counts the cards it rejected too: a rejected card is added
    # only when its name is not there (else a card was counted twice, FOOBAR (x2))
    for name, _ in raw_cards:
        if name not in model.card_count:
            deck.card_count[name] = deck.card_count.get(name, 0) + 1
    unsupported: dict[str, int] = {}
    for name, n in deck.card_count.items():
        if name in STRUCTURAL_CARDS or name in AERO_CARDS or name in IGNORED_CARDS:
            continue
        if name in _RAW_PARSED:
            continue
        unsupported[name] = n
    _check_bulk_data(path, deck.card_count, unsupported)
    if unsupported:
        if strict:
            listing = ", ".join(f"{k} (x{v})" for k, v in sorted(unsupported.items()))
            raise UnsupportedCardError(
                f"deck {path.name} has cards that matter to the analysis but are not "
                f"supported: {listing}. Supported: structural "
                f"{sorted(STRUCTURAL_CARDS)}, aero {sorted(AERO_CARDS)}"
            )
        deck.unsupported = unsupported

    _read_params(model, deck)
    _read_coords_and_grids(model, deck)
    _read_elements(model, deck)
    _read_properties_materials(model, deck)
    _read_masses_rigid(model, deck)
    _read_constraints(model, deck)
    _read_methods(model, deck)
    _read_nsm(model, deck)
    _read_dmig(model, deck)
    _read_aero(model, deck, raw_cards)
    _read_case_control(model, deck)
    return deck


#: control bytes a text deck may hold: TAB, LF, FF, CR and DOS end-of-file (Ctrl-Z)
_TEXT_CONTROLS = frozenset(b"\t\n\x0c\r\x1a")
#: a bulk-data card name: a letter, then letters and digits, at most 8 (``*``: large field)
_CARD_NAME = re.compile(r"[A-Z][A-Z0-9]{0,7}")
#: how much of an offending line an error message shows
_SHOW_CHARS = 72


def _check_text_file(path: Path) -> None:
    """Refuse what cannot be a deck before pyNastran sees it, with one line of ours.

    A missing path, a directory, an empty (or blank) file and a binary file (a NUL or
    another control byte in the first 64 KiB: an OP2, a zip, an image) each get their
    own message.
    """
    if path.is_dir():
        raise InputError(f"deck {str(path)!r} is a directory; expected a NASTRAN deck file "
                         f"(.bdf, .dat, .nas)")
    if not path.exists():
        raise InputError(f"deck {str(path)!r} does not exist")
    if not path.is_file():
        raise InputError(f"deck {str(path)!r} is not a regular file")
    try:
        with path.open("rb") as fh:
            head = fh.read(65536)
    except OSError as exc:
        raise InputError(f"cannot read deck {str(path)!r}: {exc.strerror or exc}") from None
    if not head.strip():
        raise InputError(f"deck {str(path)!r} is empty: not a NASTRAN bulk data file")
    for offset, byte in enumerate(head):
        if (byte < 0x20 and byte not in _TEXT_CONTROLS) or byte == 0x7F:
            raise InputError(f"deck {str(path)!r} is not a NASTRAN bulk data file: binary "
                             f"content (byte 0x{byte:02x} at offset {offset})")


def _line_card_name(line: str) -> str | None:
    """The card name of a bulk-data line as NASTRAN reads it; None for a comment, a
    blank line, a continuation or a control line (INCLUDE, BEGIN BULK, ...)."""
    text = line.split("$", 1)[0].rstrip()
    if not text.strip() or text[0] in " +*,\t":
        return None
    head = re.split(r"[,\t ]", text, maxsplit=1)[0]
    if "," not in text[:len(head) + 1] and "\t" not in text[:len(head) + 1]:
        head = head[:8]  # small or large field: the name is columns 1-8
    return head.rstrip("*").upper()


def _check_bulk_data(path: Path, card_count: dict[str, int],
                     unsupported: dict[str, int]) -> None:
    """Raise ``not a NASTRAN bulk data file`` for text that is not a deck.

    That is a deck with a "card" whose name no card can have (e.g. ``0CLGXMOM`` or
    ``/BPXMQ0C`` from base64 text), or one of which no card at all is a card flutterrisk
    or pyNastran knows. The message shows the first offending line of the main file only.
    """
    if not card_count:
        raise InputError(f"deck {str(path)!r} has no bulk data cards: not a NASTRAN bulk "
                         f"data file")
    bogus = {n for n in unsupported if not _CARD_NAME.fullmatch(n)}
    if not bogus and len(unsupported) < len(card_count):
        return
    offending = bogus or set(unsupported)
    where = ", ".join(sorted(offending))
    try:
        text = path.read_text(encoding="latin-1")
    except OSError:
        text = ""
    bulk = "BEGIN BULK" not in text.upper()
    for number, line in enumerate(text.splitlines(), 1):
        if not bulk:
            bulk = line.strip().upper().startswith("BEGIN BULK")
            continue
        name = _line_card_name(line)
        if name is not None and name in offending:
            shown = line.rstrip()
            if len(shown) > _SHOW_CHARS:
                shown = shown[:_SHOW_CHARS] + "..."
            where = f"line {number}: {shown!r}"
            break
    what = "is not a card name" if bogus else "is no card flutterrisk or pyNastran knows"
    raise InputError(f"deck {str(path)!r} is not a NASTRAN bulk data file: {where} {what}")


def _raw_rejects(model: Any) -> list[tuple[str, list[str]]]:
    """Cards pyNastran did not know: (name, fields)."""
    out: list[tuple[str, list[str]]] = []
    try:
        from pyNastran.bdf.bdf_interface.utils import to_fields
    except ImportError:  # pragma: no cover
        return out
    for entry in getattr(model, "reject_lines", []) or []:
        lines = [ln for ln in entry[1:] if isinstance(ln, str)] if isinstance(entry, list) \
            else [str(entry)]
        if not lines:
            continue
        head = lines[0]
        name = re.split(r"[ ,\t]", head.strip(), maxsplit=1)[0].rstrip("*").upper()
        if not name or name.startswith("$"):
            continue
        try:
            fields = [str(f).strip() for f in to_fields(lines, name)]
        except Exception:
            fields = [name]
        out.append((name, fields))
    for card in getattr(model, "reject_cards", []) or []:
        try:
            fields = [str(f).strip() if f is not None else "" for f in card]
        except TypeError:
            continue
        if fields:
            out.append((fields[0].rstrip("*").upper(), fields))
    return out


def _read_params(model: Any, deck: NastranDeck) -> None:
    for key, p in model.params.items():
        deck.params[str(key).upper()] = Param(str(key).upper(), tuple(p.values))
    for name in ("WTMASS",):
        if name in deck.params:
            v = deck.params[name].value
            if not isinstance(v, (int, float)) or not math.isfinite(float(v)) or float(v) <= 0:
                raise DeckError(f"must be a positive real, got {v!r}", "PARAM", None, name)


# ------------------------------------------------------------------ coordinates, grids


def _coord_from_points(cid: int, kind: str, card: str, a: np.ndarray, b: np.ndarray,
                       c: np.ndarray) -> Coord:
    z = b - a
    nz = np.linalg.norm(z)
    if nz == 0.0:
        raise DeckError("points A and B coincide (no z axis)", card, cid, "B")
    z = z / nz
    y = np.cross(z, c - a)
    ny = np.linalg.norm(y)
    if ny <= 1e-12 * max(1.0, float(np.linalg.norm(c - a))):
        raise DeckError("point C lies on the z axis (no xz plane)", card, cid, "C")
    y = y / ny
    x = np.cross(y, z)
    return Coord(cid, kind, a.astype(float), np.vstack([x, y, z]), card)


def _read_coords_and_grids(model: Any, deck: NastranDeck) -> None:
    deck.coords[0] = Coord(0, "R", np.zeros(3), np.eye(3), "basic")
    cards = {int(cid): c for cid, c in model.coords.items() if int(cid) != 0}
    nodes = dict(model.nodes.items())
    grdset = getattr(model, "grdset", None)
    resolving: set[tuple[str, int]] = set()
    grids: dict[int, Grid] = {}

    def coord(cid: int, who: str, who_id: int, fld: str) -> Coord:
        if cid in deck.coords:
            return deck.coords[cid]
        if cid not in cards:
            raise DeckError(f"coordinate system {cid} is not defined", who, who_id, fld)
        key = ("C", cid)
        if key in resolving:
            raise DeckError("coordinate systems reference each other in a cycle",
                            cards[cid].type, cid)
        resolving.add(key)
        cc = cards[cid]
        name = str(cc.type)
        kind = name[-1]
        if name.startswith("CORD2"):
            ref = coord(int(cc.rid or 0), name, cid, "RID")
            pts = [ref.to_basic(np.asarray(p, dtype=float)) for p in (cc.e1, cc.e2, cc.e3)]
        elif name.startswith("CORD1"):
            pts = [grid(int(g), name, cid, f"G{k + 1}").xyz
                   for k, g in enumerate((cc.g1, cc.g2, cc.g3))]
        else:
            raise UnsupportedCardError(f"coordinate card {name} is not supported", name, cid)
        c = _coord_from_points(cid, kind, name, *pts)
        deck.coords[cid] = c
        resolving.discard(key)
        return c

    def grid(nid: int, who: str, who_id: int, fld: str) -> Grid:
        if nid in grids:
            return grids[nid]
        if nid not in nodes:
            raise DeckError(f"grid {nid} is not defined", who, who_id, fld)
        key = ("G", nid)
        if key in resolving:
            raise DeckError("grid position depends on itself through CORD1 cards", "GRID", nid)
        resolving.add(key)
        n = nodes[nid]
        cp = n.cp
        cd = n.cd
        ps = n.ps
        if grdset is not None:
            # GRDSET defaults for blank CP/CD/PS (pyNastran stores blanks as 0 / "", so an
            # explicit 0 also takes the GRDSET value, as in pyNastran)
            cp = grdset.cp if not cp else cp
            cd = grdset.cd if not cd else cd
            ps = grdset.ps if not ps else ps
        cp = int(cp or 0)
        cd = int(cd or 0)
        xin = np.asarray(n.xyz, dtype=float)
        if not np.all(np.isfinite(xin)):
            raise DeckError(f"non-finite coordinates {xin.tolist()}", "GRID", nid, "X1-X3")
        xyz = coord(cp, "GRID", nid, "CP").to_basic(xin)
        g = Grid(nid, cp, xin, cd, components(ps), xyz)
        grids[nid] = g
        resolving.discard(key)
        return g

    for cid in sorted(cards):
        coord(cid, cards[cid].type, cid, "CID")
    for nid in sorted(nodes):
        g = grid(int(nid), "GRID", int(nid), "ID")
        coord(g.cd, "GRID", g.nid, "CD")
    deck.grids = dict(sorted(grids.items()))


# ------------------------------------------------------------------ elements


def _vec_or_none(x: Any) -> np.ndarray | None:
    if x is None:
        return None
    arr = np.asarray([_f(v) for v in x], dtype=float)
    return arr


def _read_elements(model: Any, deck: NastranDeck) -> None:
    el: dict[str, dict[int, Any]] = {}
    for eid, e in sorted(model.elements.items()):
        name = e.type
        eid = int(eid)
        if name in ("CBAR", "CBEAM"):
            cls = Cbar if name == "CBAR" else Cbeam
            g0 = _i(e.g0)
            x = None if g0 is not None else _vec_or_none(e.x)
            offt = str(e.offt) if isinstance(e.offt, str) else "GGG"
            obj: Any = cls(eid, int(e.pid), int(e.ga), int(e.gb), x, g0, offt,
                      components(e.pa), components(e.pb),
                      np.asarray(e.wa, dtype=float), np.asarray(e.wb, dtype=float))
        elif name == "CROD":
            obj = Crod(eid, int(e.pid), int(e.nodes[0]), int(e.nodes[1]))
        elif name == "CONROD":
            obj = Conrod(eid, int(e.nodes[0]), int(e.nodes[1]), int(e.mid), _f(e.A),
                         _f(e.j), _f(e.c), _f(e.nsm))
        elif name == "CELAS1":
            obj = Celas1(eid, int(e.pid), _i(e.nodes[0]) or None, int(e.c1 or 0),
                         _i(e.nodes[1]) or None, int(e.c2 or 0))
        elif name == "CELAS2":
            obj = Celas2(eid, _f(e.k), _i(e.nodes[0]) or None, int(e.c1 or 0),
                         _i(e.nodes[1]) or None, int(e.c2 or 0), _f(e.ge))
        elif name == "CBUSH":
            g0 = _i(e.g0)
            x = None if g0 is not None else _vec_or_none(e.x) if e.x is not None and \
                any(v is not None for v in e.x) else None
            cid = _i(e.cid)
            ocid = _i(getattr(e, "ocid", -1), -1)
            if ocid is not None and ocid != -1:
                raise UnsupportedCardError("spring location by OCID/S1-S3 is not supported "
                                           "(only S along GA-GB)", "CBUSH", eid, "OCID")
            obj = Cbush(eid, int(e.pid), int(e.nodes[0]), _i(e.nodes[1]) or None, x, g0,
                        cid, _f(e.s, 0.5))
        elif name in ("CQUAD4", "CTRIA3"):
            tm = e.theta_mcid
            theta, mcid = (0.0, int(tm)) if isinstance(tm, (int, np.integer)) else (_f(tm), None)
            nn = 4 if name == "CQUAD4" else 3
            ts = tuple(getattr(e, f"T{k + 1}") for k in range(nn))
            ts = tuple(None if t is None else float(t) for t in ts)
            nids: Any = tuple(int(n) for n in e.nodes)
            if any(n is None or n == 0 for n in e.nodes):
                raise DeckError("all grid fields must be given", name, eid, "G1-G4")
            cls2 = Cquad4 if name == "CQUAD4" else Ctria3
            obj = cls2(eid, int(e.pid), nids, theta, mcid, _f(e.zoffset), int(e.tflag or 0),
                       ts)
        elif name == "CSHEAR":
            quad: Any = tuple(int(n) for n in e.nodes)
            obj = Cshear(eid, int(e.pid), quad)
        else:
            _unsupported(deck, name)
            continue
        el.setdefault(name, {})[eid] = obj
    deck.elements = el


def _pbar(p: Any, pid: int) -> Pbar:
    """PBAR (K1/K2 blank, 0 or >= 1e8 mean rigid in shear: stored as None)."""
    k1 = None if p.k1 is None or p.k1 >= 1e8 or p.k1 == 0 else float(p.k1)
    k2 = None if p.k2 is None or p.k2 >= 1e8 or p.k2 == 0 else float(p.k2)
    return Pbar(pid, int(p.mid), _f(p.A), _f(p.i1), _f(p.i2), _f(p.i12), _f(p.j),
                _f(p.nsm), k1, k2, "PBAR")


def _pbarl(p: Any, pid: int) -> Pbar:
    """PBARL as the equivalent PBAR (section constants from :func:`_pbarl_section`)."""
    a_, i1_, i2_, i12_, j_ = _pbarl_section(p, pid)
    return Pbar(pid, int(p.mid), a_, i1_, i2_, i12_, j_, nsm=_f(p.nsm), card="PBARL")


def _pbeam(p: Any, pid: int) -> Pbeam:
    """PBEAM: the section at end A (first station) and end B (last station)."""
    a = np.asarray(p.A, dtype=float)
    i1 = np.asarray(p.i1, dtype=float)
    i2 = np.asarray(p.i2, dtype=float)
    i12 = np.asarray(p.i12, dtype=float)
    jj = np.asarray(p.j, dtype=float)
    nsm = np.asarray(p.nsm, dtype=float)
    k1 = None if p.k1 in (None, 0.0) else float(p.k1)
    k2 = None if p.k2 in (None, 0.0) else float(p.k2)
    return Pbeam(pid, int(p.mid), float(a[0]), float(i1[0]), float(i2[0]),
                 float(i12[0]), float(jj[0]), float(nsm[0]), k1, k2, "PBEAM",
                 float(a[-1]), float(i1[-1]), float(i2[-1]), float(i12[-1]),
                 float(jj[-1]), float(nsm[-1]))


def _prod(p: Any, pid: int) -> Prod:
    """PROD."""
    return Prod(pid, int(p.mid), _f(p.A), _f(p.j), _f(p.c), _f(p.nsm))


def _pelas(p: Any, pid: int) -> Pelas:
    """PELAS."""
    return Pelas(pid, _f(p.k), _f(p.ge))


def _pmass(p: Any, pid: int) -> Pmass:
    """PMASS."""
    return Pmass(pid, _f(p.mass))


def _pbush(p: Any, pid: int) -> Pbush:
    """PBUSH: the six K and B values (blank = 0) and the first GE."""
    k = np.zeros(6)
    b = np.zeros(6)
    for i, v in enumerate(list(p.Ki or [])[:6]):
        k[i] = _f(v)
    for i, v in enumerate(list(p.Bi or [])[:6]):
        b[i] = _f(v)
    ge = _f((p.GEi or [0.0])[0]) if p.GEi else 0.0
    return Pbush(pid, k, b, ge)


def _pshell(p: Any, pid: int) -> PShell:
    """PSHELL (blank MIDi as None, 12I/T^3 default 1, TS/T default 0.833333)."""
    return PShell(pid, _blank_mid(p.mid1), _f(p.t), _blank_mid(p.mid2),
                  _f(p.twelveIt3, 1.0), _blank_mid(p.mid3), _f(p.tst, 0.833333),
                  _f(p.nsm), None if p.z1 is None else float(p.z1),
                  None if p.z2 is None else float(p.z2), _blank_mid(p.mid4))


def _pshear(p: Any, pid: int) -> PShear:
    """PSHEAR; the effective extensional stiffeners F1/F2 are refused."""
    for fname in ("f1", "f2"):
        if _f(getattr(p, fname, 0.0)) != 0.0:
            raise UnsupportedCardError(
                f"effective extensional stiffeners {fname.upper()} = "
                f"{getattr(p, fname)!r} are not supported (leave blank or 0)",
                "PSHEAR", pid, fname.upper())
    return PShear(pid, int(p.mid), _f(p.t), _f(p.nsm))


def _pcomp(p: Any, pid: int) -> PComp:
    """PCOMP or PCOMPG (global ply IDs are not needed here); LAM blank or SYM only."""
    name = p.type
    lam = str(p.lam or "").upper()
    if lam not in ("", "SYM"):
        raise UnsupportedCardError(f"LAM = {lam!r} is not supported (blank or SYM)",
                                   name, pid, "LAM")
    plies = [(int(mid), _f(t), _f(th)) for mid, t, th in
             zip(p.mids, p.thicknesses, p.thetas, strict=False)]
    if lam == "SYM":
        plies = plies + plies[::-1]
    if not plies or any(t <= 0 for _, t, _ in plies):
        raise DeckError("every ply needs a thickness T > 0", name, pid, "Ti")
    total = sum(t for _, t, _ in plies)
    z0 = -0.5 * total if p.z0 is None else float(p.z0)
    return PComp(pid, tuple(plies), z0, _f(p.nsm), lam)


# property card type -> reader (pyNastran card, pid) -> deck card
_PROPERTY_READERS: dict[str, Callable[[Any, int], Any]] = {
    "PBAR": _pbar, "PBARL": _pbarl, "PBEAM": _pbeam, "PROD": _prod, "PELAS": _pelas,
    "PMASS": _pmass, "PBUSH": _pbush, "PSHELL": _pshell, "PSHEAR": _pshear,
    "PCOMP": _pcomp, "PCOMPG": _pcomp,
}


def _mat1(m: Any, mid: int) -> Mat1:
    """MAT1."""
    return Mat1(mid, _f(m.e), _f(m.g), _f(m.nu), _f(m.rho))


def _mat8(m: Any, mid: int) -> Mat8:
    """MAT8 (transverse shear moduli G1Z/G2Z blank or 1e8 stored as None)."""
    g1z = None if m.g1z is None or m.g1z == 1e8 else float(m.g1z)
    g2z = None if m.g2z is None or m.g2z == 1e8 else float(m.g2z)
    return Mat8(mid, _f(m.e11), _f(m.e22), _f(m.nu12), _f(m.g12), g1z, g2z, _f(m.rho))


def _mat2(m: Any, mid: int) -> Mat2:
    """MAT2: the symmetric 3x3 constitutive matrix from its six Gij."""
    gm = np.array([[_f(m.G11), _f(m.G12), _f(m.G13)],
                   [_f(m.G12), _f(m.G22), _f(m.G23)],
                   [_f(m.G13), _f(m.G23), _f(m.G33)]])
    return Mat2(mid, gm, _f(m.rho))


# material card type -> reader (pyNastran card, mid) -> deck card
_MATERIAL_READERS: dict[str, Callable[[Any, int], Material]] = {
    "MAT1": _mat1, "MAT8": _mat8, "MAT2": _mat2,
}


def _read_properties_materials(model: Any, deck: NastranDeck) -> None:
    """Properties (also the PMASS that pyNastran keeps apart) and materials, by card type."""
    for pid, p in sorted(model.properties.items()):
        reader = _PROPERTY_READERS.get(p.type)
        if reader is None:
            _unsupported(deck, p.type)
            continue
        deck.properties[int(pid)] = reader(p, int(pid))
    for pid, p in sorted(getattr(model, "properties_mass", {}).items()):
        if p.type == "PMASS":
            deck.properties[int(pid)] = _pmass(p, int(pid))
        else:
            _unsupported(deck, p.type)
    for mid, m in sorted(model.materials.items()):
        mreader = _MATERIAL_READERS.get(m.type)
        if mreader is None:
            _unsupported(deck, m.type)
            continue
        deck.materials[int(mid)] = mreader(m, int(mid))


def _pbarl_section(p: Any, pid: int) -> list[float]:
    """A, I1, I2, I12, J of a PBARL; J by closed forms for BAR, ROD, TUBE (pyNastran
    1.3.4 returns J = 0 for some types), else pyNastran's value when positive."""
    typ = str(p.beam_type).upper()
    dim = [float(d) for d in p.dim]
    try:
        vals = [float(p.Area()), float(p.I11()), float(p.I22()), float(p.I12())]
        jj = float(p.J())
    except Exception as exc:
        raise UnsupportedCardError(
            f"PBARL section type {typ!r} could not be evaluated ({exc})", "PBARL", pid,
            "TYPE") from None
    if typ == "BAR":
        a, b = max(dim[0], dim[1]), min(dim[0], dim[1])
        # Roark's torsion constant of a solid rectangle
        jj = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b**4 / (12.0 * a**4)))
    elif typ == "ROD":
        jj = np.pi * dim[0] ** 4 / 2.0
    elif typ == "TUBE":
        jj = np.pi * (dim[0] ** 4 - dim[1] ** 4) / 2.0
    if not jj > 0 or not all(np.isfinite(vals)) or vals[0] <= 0:
        raise UnsupportedCardError(
            f"PBARL section type {typ!r}: torsion constant J or area not available "
            f"(A={vals[0]}, J={jj}); use PBAR", "PBARL", pid, "TYPE")
    return [*vals, jj]


def _read_masses_rigid(model: Any, deck: NastranDeck) -> None:
    masses: dict[str, dict[int, Any]] = {}
    for eid, m in sorted(model.masses.items()):
        eid = int(eid)
        if m.type == "CONM2":
            obj: Any = Conm2(eid, int(m.nid), int(m.cid if m.cid is not None else 0),
                             _f(m.mass), np.asarray(m.X, dtype=float),
                             np.asarray(m.I, dtype=float))
        elif m.type == "CONM1":
            low = np.tril(np.asarray(m.mass_matrix, dtype=float))
            full = low + low.T - np.diag(np.diag(low))
            if not np.all(np.isfinite(full)):
                raise DeckError("non-finite mass terms", "CONM1", eid, "Mij")
            obj = Conm1(eid, int(m.nid), int(m.cid or 0), full)
        elif m.type == "CMASS2":
            obj = Cmass2(eid, _f(m.mass), _i(m.nodes[0]) or None, int(m.c1 or 0),
                         _i(m.nodes[1]) or None, int(m.c2 or 0))
        elif m.type == "CMASS1":
            obj = Cmass1(eid, int(m.pid), _i(m.nodes[0]) or None, int(m.c1 or 0),
                         _i(m.nodes[1]) or None, int(m.c2 or 0))
        else:
            _unsupported(deck, m.type)
            continue
        masses.setdefault(m.type, {})[eid] = obj
    deck.masses = masses
    for eid, r in sorted(model.rigid_elements.items()):
        eid = int(eid)
        if r.type == "RBE2":
            obj2: Any = Rbe2(eid, int(r.gn), components(r.cm), tuple(int(g) for g in r.Gmi))
        elif r.type == "RBAR":
            cna, cnb = components(r.cna), components(r.cnb)
            cma, cmb = components(r.cma), components(r.cmb)
            if not cma and not cmb:
                cma = tuple(c for c in range(1, 7) if c not in cna)
                cmb = tuple(c for c in range(1, 7) if c not in cnb)
            obj2 = Rbar(eid, int(r.ga), int(r.gb), cna, cnb, cma, cmb)
        elif r.type == "RBE1":
            ind = tuple((int(g), components(c)) for g, c in zip(r.Gni, r.Cni, strict=False))
            dep = tuple((int(g), components(c)) for g, c in zip(r.Gmi, r.Cmi, strict=False))
            obj2 = Rbe1(eid, ind, dep)
        elif r.type == "RBE3":
            groups = tuple(
                (float(w), components(c), tuple(int(g) for g in gs))
                for w, c, gs in zip(r.weights, r.comps, r.Gijs, strict=False)
            )
            um = tuple((int(g), components(c)) for g, c in zip(r.Gmi or [], r.Cmi or [],
                                                                strict=False))
            obj2 = Rbe3(eid, int(r.refgrid), components(r.refc), groups, um)
        else:
            _unsupported(deck, r.type)
            continue
        deck.rigid[eid] = obj2


def _set_union(cards: Iterable[Any]) -> tuple[int, ...]:
    """The set ids listed by the SPCADD / MPCADD / NSMADD cards of one id, in card order."""
    sets: list[int] = []
    for c in cards:
        sets.extend(int(s) for s in c.sets)
    return tuple(sets)


def _spc_entries(cards: Iterable[Any], deck: NastranDeck) -> list[tuple[int, tuple[int, ...]]]:
    """(grid, components) of the SPC and SPC1 cards of one set id; other types counted."""
    lst: list[tuple[int, tuple[int, ...]]] = []
    for c in cards:
        if c.type == "SPC":
            for nid, comp in zip(c.nodes, c.components, strict=False):
                lst.append((int(nid), components(comp)))
        elif c.type == "SPC1":
            comp = components(c.components)
            lst.extend((int(nid), comp) for nid in c.nodes)
        else:
            _unsupported(deck, c.type)
    return lst


def _mpc_equations(sid: int, cards: Iterable[Any]) -> list[Mpc]:
    """The MPC equations of one set id; the first (dependent) coefficient must be non-zero."""
    mp: list[Mpc] = []
    for c in cards:
        terms = tuple(
            (int(n), int(comp or 0), float(a))
            for n, comp, a in zip(c.nodes, c.components, c.coefficients, strict=False)
        )
        if not terms or terms[0][2] == 0.0:
            raise DeckError("the first (dependent) coefficient must be non-zero", "MPC",
                            sid, "A1")
        mp.append(Mpc(sid, terms))
    return mp


def _dof_list_entries(cards: Iterable[Any]) -> list[tuple[int, tuple[int, ...]]]:
    """(grid, components) of ASET/ASET1 or OMIT/OMIT1 cards (one component per grid, or
    one for all grids)."""
    out: list[tuple[int, tuple[int, ...]]] = []
    for c in cards:
        comps = c.components
        ids = c.ids if hasattr(c, "ids") else c.node_ids
        if isinstance(comps, (list, tuple)):
            out.extend((int(n), components(cc)) for n, cc in zip(ids, comps, strict=False))
        else:
            out.extend((int(n), components(comps)) for n in ids)
    return out


def _read_constraints(model: Any, deck: NastranDeck) -> None:
    """SPC/SPC1, SPCADD, MPC, MPCADD, ASET and OMIT cards."""
    for sid, cards in model.spcs.items():
        deck.spcs[int(sid)] = _spc_entries(cards, deck)
    for sid, cards in model.spcadds.items():
        deck.spcadds[int(sid)] = _set_union(cards)
    for sid, cards in model.mpcs.items():
        deck.mpcs[int(sid)] = _mpc_equations(int(sid), cards)
    for sid, cards in model.mpcadds.items():
        deck.mpcadds[int(sid)] = _set_union(cards)
    deck.aset.extend(_dof_list_entries(model.asets))
    deck.omit.extend(_dof_list_entries(model.omits))


def _read_methods(model: Any, deck: NastranDeck) -> None:
    for sid, m in model.methods.items():
        sid = int(sid)
        if m.type == "EIGRL":
            norm = (m.norm or "MASS").upper()
            deck.methods[sid] = Eigrl(sid, None if m.v1 is None else float(m.v1),
                                      None if m.v2 is None else float(m.v2), _i(m.nd), norm)
        elif m.type == "EIGR":
            deck.methods[sid] = Eigr(sid, str(m.method).upper(),
                                     None if m.f1 is None else float(m.f1),
                                     None if m.f2 is None else float(m.f2),
                                     _i(m.ne), _i(m.nd), str(m.norm or "MASS").upper(),
                                     _i(m.G), _i(m.C))


def _read_dmig(model: Any, deck: NastranDeck) -> None:
    for name, d in getattr(model, "dmig", {}).items():
        name = str(name).upper()
        if int(d.tin) not in (1, 2) or getattr(d, "Complex", None) is not None:
            raise UnsupportedCardError("only real DMIG matrices (TIN 1/2) are supported",
                                       "DMIG", None, f"{name} TIN")
        gj = np.atleast_2d(np.asarray(d.GCj, dtype=np.int64))
        gi = np.atleast_2d(np.asarray(d.GCi, dtype=np.int64))
        vals = np.asarray(d.Real, dtype=float).reshape(-1)
        entries = tuple((int(a[0]), int(a[1]), int(b[0]), int(b[1]), float(v))
                        for a, b, v in zip(gj, gi, vals, strict=False))
        deck.dmig[name] = Dmig(name, int(d.matrix_form), entries)


def _read_nsm(model: Any, deck: NastranDeck) -> None:
    for sid, cards in getattr(model, "nsms", {}).items():
        lst: list[Nsm] = []
        for c in cards:
            name = type(c).__name__.upper()
            lumped = name.startswith("NSML")
            target = str(c.nsm_type).upper()
            if name in ("NSM", "NSML"):
                lst.append(Nsm(int(sid), target, (int(c.id),), _f(c.value), lumped))
            else:
                ids = tuple(i if isinstance(i, str) else int(i) for i in c.ids)
                ids = tuple(i.upper() if isinstance(i, str) else i for i in ids)
                if any(isinstance(i, str) and i != "ALL" for i in ids):
                    raise DeckError(f"IDs {ids!r} not understood", name, int(sid), "ID")
                lst.append(Nsm(int(sid), target, ids, _f(c.value), lumped))
        deck.nsms[int(sid)] = lst
    for sid, cards in getattr(model, "nsmadds", {}).items():
        deck.nsmadds[int(sid)] = _set_union(cards)


# ------------------------------------------------------------------ aero


def _read_aero_references(model: Any, deck: NastranDeck) -> None:
    """The AERO (flutter/dynamic) and AEROS (static) reference cards, when present."""
    a = model.aero
    if a is not None:
        deck.aero = Aero(int(a.acsid or 0), None if a.velocity is None else float(a.velocity),
                         _f(a.cref), _f(a.rho_ref), int(a.sym_xz or 0), int(a.sym_xy or 0))
    s = model.aeros
    if s is not None:
        deck.aeros = Aeros(int(s.acsid or 0), int(s.rcsid or 0), _f(s.cref), _f(s.bref),
                           _f(s.sref), int(s.sym_xz or 0), int(s.sym_xy or 0))


def _caero1(c: Any, eid: int, deck: NastranDeck) -> Caero1:
    """CAERO1 with its corners resolved to the basic system (CP must be defined)."""
    cp = int(c.cp or 0)
    if cp not in deck.coords:
        raise DeckError(f"coordinate system {cp} is not defined", "CAERO1", eid, "CP")
    crd = deck.coords[cp]
    p1i = np.asarray(c.p1, dtype=float)
    p4i = np.asarray(c.p4, dtype=float)
    p1 = crd.to_basic(p1i)
    p4 = crd.to_basic(p4i)
    ex1 = crd.axes_at(p1)[0]
    ex4 = crd.axes_at(p4)[0]
    x12, x43 = _f(c.x12), _f(c.x43)
    return Caero1(
        eid, int(c.pid), cp, int(c.nspan or 0), int(c.nchord or 0), int(c.lspan or 0),
        int(c.lchord or 0), int(c.igroup or 0), p1, p1 + x12 * ex1, p4 + x43 * ex4, p4,
        x12, x43, p1i, p4i, ex1,
    )


def _read_panels(model: Any, deck: NastranDeck) -> None:
    """CAERO1 panels and PAERO1 properties (other CAEROi / PAEROi counted unsupported)."""
    for eid, c in sorted(model.caeros.items()):
        if c.type != "CAERO1":
            _unsupported(deck, c.type)
            continue
        deck.caero1[int(eid)] = _caero1(c, int(eid), deck)
    for pid, p in sorted(model.paeros.items()):
        if p.type == "PAERO1":
            deck.paero1[int(pid)] = Paero1(int(pid), tuple(int(b) for b in
                                                           (p.caero_body_ids or [])))
        else:
            _unsupported(deck, p.type)


def _spline1(sp: Any, eid: int) -> Spline1:
    """SPLINE1 (surface spline over a box range)."""
    return Spline1(eid, int(sp.caero), int(sp.box1), int(sp.box2), int(sp.setg),
                   _f(sp.dz), str(sp.method or "IPS"), str(sp.usage or "BOTH"),
                   int(sp.nelements or 10), int(sp.melements or 10))


def _spline2(sp: Any, eid: int) -> Spline2:
    """SPLINE2 (beam spline over a box range)."""
    return Spline2(eid, int(sp.caero), int(sp.box1), int(sp.box2), int(sp.setg),
                   _f(sp.dz), _f(sp.dtor, 1.0), int(sp.cid or 0),
                   None if sp.dthx is None else float(sp.dthx),
                   None if sp.dthy is None else float(sp.dthy),
                   str(sp.usage or "BOTH"))


def _spline4(sp: Any, eid: int) -> Spline4:
    """SPLINE4 (surface spline over an AELIST of boxes)."""
    return Spline4(eid, int(sp.caero), int(sp.aelist), int(sp.setg), _f(sp.dz),
                   str(sp.method or "IPS"), str(sp.usage or "BOTH"),
                   int(sp.nelements or 10), int(sp.melements or 10))


def _spline5(sp: Any, eid: int) -> Spline5:
    """SPLINE5 (beam spline over an AELIST of boxes)."""
    return Spline5(eid, int(sp.caero), int(sp.aelist), int(sp.setg), _f(sp.dz),
                   _f(sp.dtor, 1.0), int(sp.cid or 0),
                   None if sp.thx is None else float(sp.thx),
                   None if sp.thy is None else float(sp.thy),
                   str(sp.usage or "BOTH"), str(sp.method or "BEAM"))


# spline card type -> reader (pyNastran card, eid) -> deck card
_SPLINE_READERS: dict[str, Callable[[Any, int], Any]] = {
    "SPLINE1": _spline1, "SPLINE2": _spline2, "SPLINE4": _spline4, "SPLINE5": _spline5,
}


def _read_splines(model: Any, deck: NastranDeck) -> None:
    """SPLINE1/2/4/5 by card type (other splines counted unsupported)."""
    for eid, sp in sorted(model.splines.items()):
        reader = _SPLINE_READERS.get(sp.type)
        if reader is None:
            _unsupported(deck, sp.type)
            continue
        deck.splines[int(eid)] = reader(sp, int(eid))


def _read_aero_lists(model: Any, deck: NastranDeck) -> None:
    """The id and number lists the aero cards point to: SET1, AELIST, AEFACT."""
    for sid, st in sorted(model.sets.items()):
        deck.set1[int(sid)] = Set1(int(sid), tuple(int(i) for i in st.ids))
    for sid, al in sorted(model.aelists.items()):
        deck.aelists[int(sid)] = Aelist(int(sid), tuple(int(i) for i in al.elements))
    for sid, af in sorted(model.aefacts.items()):
        deck.aefacts[int(sid)] = Aefact(int(sid), np.asarray(af.fractions, dtype=float))


def _read_flutter_cards(model: Any, deck: NastranDeck) -> None:
    """The flutter solution cards: FLUTTER, FLFACT, MKAERO1/2 and TABDMP1."""
    for sid, fl in sorted(model.flutters.items()):
        deck.flutters[int(sid)] = Flutter(
            int(sid), str(fl.method).upper(), int(fl.density), int(fl.mach),
            int(fl.reduced_freq_velocity), str(fl.imethod or "L"), _i(fl.nvalue),
            _f(fl.epsilon, 1e-3), None if fl.omax is None else float(fl.omax))
    for sid, ff in sorted(model.flfacts.items()):
        deck.flfacts[int(sid)] = Flfact(int(sid), np.asarray(ff.factors, dtype=float))
    for mk in model.mkaeros:
        deck.mkaero.append(Mkaero(mk.type, np.asarray(mk.machs, dtype=float),
                                  np.asarray(mk.reduced_freqs, dtype=float)))
    for tid, tb in sorted(model.tables_sdamping.items()):
        if tb.type == "TABDMP1":
            deck.tabdmp1[int(tid)] = Tabdmp1(int(tid), str(tb.Type or "G").upper(),
                                             np.asarray(tb.x, dtype=float),
                                             np.asarray(tb.y, dtype=float))


def _set2(fields: list[str]) -> Set2:
    """SET2 from its raw free fields (pyNastran 1.3.4 rejects the card; we read it)."""
    f = [*fields, "", "", "", "", "", "", "", "", ""]
    try:
        sid = int(f[1])
        macro = int(f[2])
    except ValueError:
        raise DeckError(f"bad SID/MACRO fields {f[1:3]!r}", "SET2", None, "SID") \
            from None
    vals = [_fields_float(f[k], "SET2", sid, n) if f[k] else None
            for k, n in ((3, "SP1"), (4, "SP2"), (5, "CH1"), (6, "CH2"), (7, "ZMAX"),
                         (8, "ZMIN"))]
    for k, n in enumerate(("SP1", "SP2", "CH1", "CH2")):
        if vals[k] is None:
            raise DeckError("field is required", "SET2", sid, n)
    return Set2(sid, macro, *[float(v) for v in vals[:4]],  # type: ignore
                vals[4], vals[5])


def _read_aero(model: Any, deck: NastranDeck, raw_cards: list[tuple[str, list[str]]]) -> None:
    """Every aeroelastic card: references, panels, splines, lists, flutter cards, SET2."""
    _read_aero_references(model, deck)
    _read_panels(model, deck)
    _read_splines(model, deck)
    _read_aero_lists(model, deck)
    _read_flutter_cards(model, deck)
    for name, fields in raw_cards:
        if name == "SET2":
            s2 = _set2(fields)
            deck.set2[s2.sid] = s2


# ------------------------------------------------------------------ case control

_INT_ENTRIES = {"METHOD": "method", "FMETHOD": "fmethod", "SPC": "spc", "MPC": "mpc",
                "SDAMP": "sdamp", "SDAMPING": "sdamp", "CMETHOD": "cmethod", "NSM": "nsm"}
# pyNastran 1.3.4 stores the case-control entry SDAMP as "SDAMPING".


def _read_case_control(model: Any, deck: NastranDeck) -> None:
    cc = model.case_control_deck
    subs: dict[int, dict[str, Any]] = {}
    if cc is not None:
        for sid, sc in cc.subcases.items():
            entries: dict[str, Any] = {}
            for name, val in sc.params.items():
                if not isinstance(name, str) or name.startswith("SET"):
                    continue
                entries[name.upper()] = val[0] if isinstance(val, (list, tuple)) else val
            subs[int(sid)] = entries
    glob = subs.pop(0, {})
    if not subs:
        subs = {1: dict(glob)}
    out: list[Subcase] = []
    for sid in sorted(subs):
        entries = {**glob, **subs[sid]}
        kw: dict[str, Any] = {}
        for name, attr in _INT_ENTRIES.items():
            v = entries.get(name)
            if v is None:
                continue
            try:
                kw[attr] = int(v)
            except (TypeError, ValueError):
                raise DeckError(f"expected an integer set id, got {v!r}", "case control",
                                sid, name) from None
        for key, attr in (("K2GG", "k2gg"), ("M2GG", "m2gg")):
            v = entries.get(key)
            if v is None:
                continue
            names = tuple(n.strip().upper() for n in str(v).split(",") if n.strip())
            if any(not re.fullmatch(r"[A-Z][A-Z0-9_]*", n) for n in names):
                raise UnsupportedCardError(f"{key} = {v!r}: only plain matrix names (no "
                                           f"scale factors) are supported", "case control",
                                           sid, key)
            kw[attr] = names
        out.append(Subcase(
            sid, str(entries.get("TITLE", "") or ""), str(entries.get("SUBTITLE", "") or ""),
            str(entries.get("LABEL", "") or ""), options=entries, **kw))
    deck.subcases = out


def deck_from_f06_echo(f06: str | Path, out: str | Path) -> Path:
    """Rebuild the deck NASTRAN echoed in an f06 (case control + sorted bulk data).

    Useful when only the f06 of a run survives, or when the shipped deck differs from
    the one that was run (e.g. ``ha145e``: the f06 echoes PSHELL, SPC1, PARAMs that the
    ``.bdf`` lacks). Needs ``ECHO = SORT`` (the default) in the run.

    Parameters
    ----------
    f06 : str or pathlib.Path
        NASTRAN output file.
    out : str or pathlib.Path
        Deck file to write.

    Returns
    -------
    pathlib.Path
        ``out``.

    Raises
    ------
    InputError
        The f06 cannot be read or has no sorted bulk data echo.
    """
    f06 = Path(f06)
    try:
        text = f06.read_text(errors="replace")
    except OSError as exc:
        raise InputError(f"cannot read {str(f06)!r}: {exc}") from None
    case: list[str] = []
    bulk: list[str] = []
    sol = "SOL 103"
    state = None
    for line in text.splitlines():
        if "C A S E    C O N T R O L   D E C K   E C H O" in line:
            state = "cc"
            continue
        if "S O R T E D   B U L K   D A T A   E C H O" in line:
            state = "bulk"
            continue
        stripped = line.strip()
        if state is None and re.match(r"^SOL\s+\S+", stripped):
            sol = stripped
        if state == "bulk":
            m = re.match(r"^\s+\d+-\s{8}(.*?)\s*$", line)
            if m:
                bulk.append(m.group(1))
            elif stripped == "ENDDATA":
                state = None
        elif state == "cc":
            m = re.match(r"^\s+\d+\s{8}(.*?)\s*$", line)
            if m:
                if m.group(1).startswith("BEGIN BULK"):
                    state = None
                else:
                    case.append(m.group(1))
    if not bulk:
        raise InputError(f"no SORTED BULK DATA ECHO in {str(f06)!r} (run with ECHO = SORT)")
    out = Path(out)
    out.write_text(f"{sol}\nCEND\n" + "\n".join(case) + "\nBEGIN BULK\n" + "\n".join(bulk)
                   + "\nENDDATA\n")
    return out
