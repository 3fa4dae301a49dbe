"""Files that are not NASTRAN decks (issue 21, part 4): one line of ours, through the CLI
(``flutterrisk flutter FILE``, exit 1) and through the library (:func:`flutter_deck`).

Before: a binary file gave pyNastran's ``UnboundLocalError: ... 'lines'``, a directory
"does not exist", an empty file "no AERO card", and base64 text a 5.9 KB listing of
about 90 "unsupported cards".
"""

from __future__ import annotations

import base64
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.cli import main
from flutterrisk.errors import InputError, UnsupportedCardError
from flutterrisk.io.nastran import read_deck
from flutterrisk.problems.deck import flutter_deck


def _binary(tmp: Path) -> Path:
    p = tmp / "results.op2"  # an OP2 starts with a Fortran record marker: 4 bytes, NULs
    p.write_bytes(b"\x04\x00\x00\x00\x03\x00\x00\x00" + bytes(range(256)) * 8)
    return p


def _text_then_nul(tmp: Path) -> Path:
    p = tmp / "truncated.bdf"  # 13 + 11 + 43 characters of text, then NULs at offset 67
    p.write_bytes(b"SOL 145\nCEND\nBEGIN BULK\nGRID    1               0.      0.      0.\n"
                  b"\x00\x00\x00\x00")
    return p


def _directory(tmp: Path) -> Path:
    p = tmp / "wing.bdf"
    p.mkdir()
    return p


def _empty(tmp: Path) -> Path:
    p = tmp / "empty.bdf"
    p.write_bytes(b"")
    return p


def _blank(tmp: Path) -> Path:
    p = tmp / "blank.bdf"
    p.write_text("   \n\n  \n")
    return p


def _comments(tmp: Path) -> Path:
    p = tmp / "comments.bdf"
    p.write_text("$ a deck that was never written\n$ only comments\n")
    return p


def _base64(tmp: Path) -> Path:
    p = tmp / "garbage.bdf"
    raw = np.random.default_rng(0).bytes(4000)
    p.write_bytes(base64.encodebytes(raw))  # 76-character lines, as the file
    return p


def _unknown_cards_only(tmp: Path) -> Path:
    p = tmp / "notes.bdf"  # well-formed names, but not one card any NASTRAN has
    p.write_text("$ shopping list\nAPPLES  3\nPEARS   4\n")
    return p


#: maker -> a regular expression of the one-line message (after ``deck '<path>' ``)
CASES: dict[str, tuple[Callable[[Path], Path], str]] = {
    "binary": (_binary, r"is not a NASTRAN bulk data file: binary content \(byte 0x04 at "
                        r"offset 0\)"),
    "text-then-nul": (_text_then_nul, r"is not a NASTRAN bulk data file: binary content "
                                      r"\(byte 0x00 at offset 67\)"),
    "directory": (_directory, r"is a directory; expected a NASTRAN deck file"),
    "empty": (_empty, r"is empty: not a NASTRAN bulk data file"),
    "blank": (_blank, r"is empty: not a NASTRAN bulk data file"),
    "comments": (_comments, r"has no bulk data cards: not a NASTRAN bulk data file"),
    "unknown-cards-only": (_unknown_cards_only,
                           r"is not a NASTRAN bulk data file: line 2: 'APPLES  3' is no card "
                           r"flutterrisk or pyNastran knows$"),
    "base64": (_base64, r"is not a NASTRAN bulk data file: line \d+: '[A-Za-z0-9+/]{72}"
                        r"\.\.\.' is not a card name"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_library_refuses_with_one_line(case: str, tmp_path: Path) -> None:
    make, pattern = CASES[case]
    path = make(tmp_path)
    with pytest.raises(InputError) as exc:
        flutter_deck(path)
    msg = str(exc.value)
    assert not isinstance(exc.value, UnsupportedCardError)
    assert msg.startswith(f"deck {str(path)!r} ")
    assert re.search(pattern, msg), msg
    assert "\n" not in msg and len(msg) < 300, msg  # one line, not a card listing
    with pytest.raises(InputError, match=re.escape(msg)):
        read_deck(path)  # the reader says the same


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_refuses_with_one_line(case: str, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    make, pattern = CASES[case]
    path = make(tmp_path)
    assert main(["flutter", str(path)]) == 1
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1, cap.err
    assert lines[0].startswith(f"flutterrisk flutter: error: deck {str(path)!r} ")
    assert re.search(pattern, lines[0]), lines[0]
    assert "Traceback" not in cap.err and cap.out == ""


def test_base64_names_the_first_bad_line_of_the_file(tmp_path: Path) -> None:
    """The line quoted is the file's first line whose name columns cannot be a card name
    (a letter, then letters and digits, at most 8), and its number is that line's."""
    path = _base64(tmp_path)
    with pytest.raises(InputError) as exc:
        read_deck(path)
    m = re.search(r"line (\d+): '([^']*)\.\.\.'", str(exc.value))
    assert m is not None, str(exc.value)
    lines = path.read_text().splitlines()
    first_bad = next(i for i, ln in enumerate(lines, 1)
                     if not re.fullmatch(r"[A-Z][A-Z0-9]{0,7}", ln[:8].upper())
                     and ln[0] not in "+*")  # '+'/'*' start a continuation line
    assert int(m.group(1)) == first_bad
    assert lines[first_bad - 1].startswith(m.group(2))


def test_a_real_deck_with_an_unknown_card_is_still_listed(nastran_dir: Path,
                                                          tmp_path: Path) -> None:
    """The "not a bulk data file" rule does not swallow a real deck's unsupported card:
    pt145.bdf plus two cards of a name that exists in no NASTRAN (FOOBAR) keeps the listing."""
    text = (nastran_dir / "pt145" / "pt145.bdf").read_text()
    assert "ENDDATA" in text
    deck = tmp_path / "pt145_foobar.bdf"
    deck.write_text(text.replace("ENDDATA", "FOOBAR  1       2\nFOOBAR  3       2\nENDDATA", 1))
    with pytest.raises(UnsupportedCardError, match=r"not supported: FOOBAR \(x2\)\. "):
        read_deck(deck)  # two cards, counted once each (pyNastran counts rejects too)
