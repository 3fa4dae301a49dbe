"""Coarse tail decks (mesh scale 0.5) shared by the virtual-test modules (imported as
fixtures; not a conftest.py, whose module name would clash with tests/surrogates')."""

from __future__ import annotations

import pytest

from _scripts import load_tail_generator


@pytest.fixture(scope="session")
def coarse_deck(tmp_path_factory):
    mod = load_tail_generator()
    # one shared folder: the evaluator's per-process chain cache (keyed by path and
    # hash) is then built once for both test files when they run in one process
    out = tmp_path_factory.getbasetemp() / "tail_coarse_shared"
    deck = out / "tail_coarse.bdf"
    if not deck.exists():
        deck, _ = mod.generate(out, scale=0.5, name="tail_coarse")
    return deck


@pytest.fixture(scope="session")
def coarse_deck2(tmp_path_factory):
    """tail-gen 2 at mesh scale 0.5 (PKNL matched point at M 0.89)."""
    out = tmp_path_factory.getbasetemp() / "tail2_coarse_shared"
    deck = out / "tail2_coarse.bdf"
    if not deck.exists():
        deck, _ = load_tail_generator().generate(out, scale=0.5, name="tail2_coarse",
                                                 version="2")
    return deck
