"""Bad decks for the deck-to-flutter pipeline: clear DeckErrors naming the card."""

from __future__ import annotations

import pytest

from _deck_copies import bah_copy
from flutterrisk.errors import DeckError, InputError
from flutterrisk.problems.deck import DeckAnalysis, flutter_deck


def test_sol103_deck_without_aero_names_the_card(nastran_dir):
    with pytest.raises(DeckError, match="AERO"):
        flutter_deck(nastran_dir / "ha145e" / "ha145.bdf")


def test_zero_area_caero1(nastran_dir, tmp_path):
    deck = bah_copy(nastran_dir, tmp_path, [
        ("aero_bah.inc", "+CAERO10,-2.,0.,0.,5.7,-1.11,12.7,0.,2.5",
         "+CAERO10,-2.,0.,0.,0.,-1.11,12.7,0.,0.")])
    with pytest.raises(DeckError, match="CAERO1 601"):
        DeckAnalysis.from_file(deck)


def test_fmethod_without_flutter_card(nastran_dir, tmp_path):
    deck = bah_copy(nastran_dir, tmp_path, [("bah_plane.bdf", "FMETHOD = 501",
                                              "FMETHOD = 777")])
    da = DeckAnalysis.from_file(deck)
    with pytest.raises(DeckError, match="FLUTTER 777"):
        da.flutter()


def test_spline_box_range_outside_panel(nastran_dir, tmp_path):
    deck = bah_copy(nastran_dir, tmp_path, [
        ("interface_bah.inc", "SPLINE2,801,601,601,800", "SPLINE2,801,601,601,850")])
    with pytest.raises(DeckError, match="SPLINE2 801"):
        DeckAnalysis.from_file(deck)


def test_unknown_method_and_subcase(nastran_dir):
    da = DeckAnalysis.from_file(nastran_dir / "pt145" / "pt145.bdf")
    with pytest.raises(InputError, match="not supported"):
        da.flutter(method="doublet")
    with pytest.raises(InputError, match="needs velocities"):
        da.flutter(method="pk")


def test_symxy_is_refused(nastran_dir, tmp_path):
    deck = bah_copy(nastran_dir, tmp_path, [("aero_bah.inc", "AERO,2,1.,4.,1.225, 1",
                                              "AERO,2,1.,4.,1.225, 1, -1")])
    with pytest.raises(DeckError, match="SYMXY"):
        DeckAnalysis.from_file(deck)
