"""``structures.fe.subcase_modes``: the library side of ``flutterrisk modes`` (issue 26)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cli.test_modes_cli import _beam_deck
from flutterrisk.cli import main
from flutterrisk.errors import InputError
from flutterrisk.io.nastran import read_deck
from flutterrisk.structures.fe.model import FEModel
from flutterrisk.structures.fe.subcase_modes import modes_by_subcase, subcase_groups


def test_groups_are_solved_once_each_as_the_fe_model_solves_them(tmp_path: Path) -> None:
    """Subcases 1 and 3 share SPC 1 (one group), 2 clamps both ends; each group's modes
    are those of its first subcase's FEModel, bit for bit (the same computation)."""
    deck = _beam_deck(tmp_path / "beam.bdf")
    assert subcase_groups(read_deck(deck)) == [[1, 3], [2]]
    assert subcase_groups(read_deck(deck), 3) == [[3]]
    res = modes_by_subcase(deck, mass=True)
    assert [g.subcases for g in res.groups] == [(1, 3), (2,)]
    for g in res.groups:
        direct = FEModel.from_deck(read_deck(deck), subcase=g.subcases[0]).modes()
        np.testing.assert_array_equal(g.modes.frequencies_hz, direct.frequencies_hz)
        assert g.mass_properties is not None and g.wtmass == 1.0
        # the beam's rho A L = 2700 kg/m^3 * 0.01 m^2 * 1 m
        assert g.mass_properties.mass == pytest.approx(27.0, rel=1e-12)
    assert modes_by_subcase(deck).groups[0].mass_properties is None


def test_to_dict_is_the_command_json(tmp_path: Path) -> None:
    deck = _beam_deck(tmp_path / "beam.bdf")
    out = tmp_path / "m.json"
    assert main(["modes", str(deck), "--subcase", "2", "--json", str(out)]) == 0
    doc = modes_by_subcase(deck, subcase=2).to_dict()
    assert json.loads(out.read_text()) == json.loads(json.dumps(doc, default=float))
    assert doc["subcase"] == 2 and doc["deck"] == str(deck)


@pytest.mark.parametrize(("kw", "message"), [({"n_modes": 0}, "n_modes must be >= 1, got 0"),
                                             ({"subcase": 9}, "9")])
def test_bad_input(tmp_path: Path, kw: dict[str, int], message: str) -> None:
    deck = _beam_deck(tmp_path / "beam.bdf")
    with pytest.raises(InputError, match=message):
        modes_by_subcase(deck, **kw)
