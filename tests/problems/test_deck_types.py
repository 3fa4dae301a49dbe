"""No ``Any`` in the public signatures of ``flutterrisk.problems.deck`` (issue 9, "Types").

mypy's ``disallow_any_explicit`` flags every bare ``np.ndarray`` (see pyproject.toml),
so the annotations as written are checked with the AST walker of
tests/structures/fe/test_public_types.py.
"""

from __future__ import annotations

import ast
import importlib.util
import re
from collections.abc import Callable
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]
DECK = TESTS.parent / "src" / "flutterrisk" / "problems" / "deck.py"


def _walker() -> Callable[[ast.Module], list[tuple[int, str, str]]]:
    spec = importlib.util.spec_from_file_location(
        "_fe_public_types", TESTS / "structures" / "fe" / "test_public_types.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    walker: Callable[[ast.Module], list[tuple[int, str, str]]] = mod.public_annotations
    return walker


def test_no_any_in_deck_public_signatures() -> None:
    found = _walker()(ast.parse(DECK.read_text(encoding="utf-8")))
    assert any(w == "DeckAnalysis.flutter_for_fe" for _, w, _a in found)   # walker sees it
    bad = [f"deck.py:{line}: {where}: {ann}" for line, where, ann in found
           if re.search(r"\bAny\b", ann)]
    assert not bad, "Any in the public API of flutterrisk.problems.deck:\n" + "\n".join(bad)
