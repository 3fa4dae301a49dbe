"""Bad damage input: the ``--damage`` option and DamageModel name the problem."""

from __future__ import annotations

import pytest

from flutterrisk.errors import InputError
from flutterrisk.uncertainty.damage import DamageModel, parse_damage_option


@pytest.mark.parametrize(("text", "message"), [
    ("size=1.2.3mm", "cannot read size '1.2.3mm'"),
    ("size=-5mm", "negative damage size"),
    ("size=150mm,repair=abc", "cannot read repair='abc'"),
    ("size=150mm,repair=nan", "cannot read repair='nan'"),
    ("size=150mm,mass=x", "cannot read mass='x'"),
    ("size=150mm,type=crack", "type must be one of"),
    ("size=150mm,depth=3", "unknown key 'depth'"),
    ("type=hole", "gives no size"),
    ("size=150mm,zone=0", "zone must be a fraction"),
])
def test_bad_damage_option(text, message) -> None:
    with pytest.raises(InputError, match=message.replace("(", r"\(").replace(".", r"\.")):
        parse_damage_option(text)


def test_damage_larger_than_its_element_is_named() -> None:
    with pytest.raises(InputError, match="wider than damage-zone element 12 "):
        DamageModel((11, 12, 13), (0.30, 0.25, 0.40), size=0.26)
    with pytest.raises(InputError, match="wider than damage-zone element 12 "):
        DamageModel((11, 12, 13), (0.30, 0.25, 0.40), size=(0.05, 0.26))
    DamageModel((11, 12, 13), (0.30, 0.25, 0.40), size=0.25)  # W_D = W is allowed


@pytest.mark.parametrize(("kw", "message"), [
    ({"restored_fraction": 1.5, "repair_probability": 1.0}, "restored_fraction"),
    ({"added_mass": -0.1}, "added_mass"),
    ({"repair_probability": 2.0}, "repair_probability"),
])
def test_bad_repair_data(kw, message) -> None:
    with pytest.raises(InputError, match=message):
        DamageModel((1,), (0.3,), size=0.1, **kw)
