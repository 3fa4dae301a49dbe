"""Bad ``--set`` values of the tail generator (both versions) give errors naming them.

The tail-gen 2 laminate/spar/mass-fraction cases are in test_tail2_deck.py; these are
the checks both versions share (``check_design``) and the CLI's reading of values.
"""

from __future__ import annotations

import pytest

from _scripts import load_tail_generator


@pytest.fixture(scope="module")
def gen():
    return load_tail_generator()


BAD = [
    ("no_such=1", "unknown design parameter 'no_such'"),
    ("t_le=-0.001", "t_le = -0.001 must be > 0"),
    ("t_rudder=nan", "t_rudder = nan is not finite"),
    ("cap_area_root=0", "cap_area_root = 0.0 must be > 0"),
    ("e_cap=-1e9", "e_cap"),
    ("k_actuator=0", "k_actuator"),
    ("rear_systems_mass=-2", "rear_systems_mass = -2.0 must be >= 0"),
    ("structural_damping=-0.01", "structural_damping"),
    ("front_spar=0.7", "spars outside the chord"),
    ("hinge=1.2", "spars outside the chord"),
    ("rudder_z0=0.95", "rudder span reversed"),
    ("rear_mass_x=1.5", "rear_mass_x = 1.5 must be a fraction in [0, 1]"),
    ("actuator_z=0.2,1.3", "actuator_z"),
    ("nu_cap=0.6", "nu_cap = 0.6"),
    ("thickness_ratio=0.7", "thickness_ratio"),
    ("web_element=CTRIA3", "web_element = 'CTRIA3' must be CQUAD4 or CSHEAR"),
    ("n_span=2.5", "--set n_span: '2.5' is not an integer"),
    ("n_box=0", "n_box = 0 must be an integer >= 1"),
    ("n_flutter_modes=40", "n_flutter_modes (40) must not exceed n_modes"),
    ("velocities=100,90,120", "velocities"),
    ("k_table=0.1,-0.2", "k_table"),
    ("t_le=abc", "--set t_le: cannot read 'abc'"),
]


@pytest.mark.parametrize("version", ["1.1", "2"])
@pytest.mark.parametrize(("setting", "message"), BAD, ids=[b[0] for b in BAD])
def test_bad_set_values_are_named(gen, tmp_path, capsys, version, setting, message) -> None:
    with pytest.raises(SystemExit):
        gen.main(["--version", version, "--out-dir", str(tmp_path), "--set", setting])
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(("setting", "message"), [
    ("ply=135e9,9.5e9,0.3", "ply = (135000000000.0, 9500000000.0, 0.3) must be the 4 values"),
    ("skin_angles=0,45,-45,-95", "ply angle -95 deg outside [-90, 90]"),
    ("web_fractions=0.1,0.4,0.4,0.2", "web laminate does not close"),
])
def test_bad_laminate_values_are_named(gen, tmp_path, capsys, setting, message) -> None:
    with pytest.raises(SystemExit):
        gen.main(["--version", "2", "--out-dir", str(tmp_path), "--set", setting])
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("version", ["1.1", "2"])
def test_defaults_and_coarse_designs_pass(gen, version) -> None:
    gen.check_design(gen.make_design(version))
    gen.check_design(gen.make_design(version, scale=0.5))


def test_make_design_refuses_unknowns(gen) -> None:
    with pytest.raises(ValueError, match="unknown design parameter 'spam'"):
        gen.make_design("2", {"spam": 1.0})
    with pytest.raises(ValueError, match="unknown generator version '3'"):
        gen.make_design("3")
    with pytest.raises(ValueError, match="n_hinges = 1 must be an integer >= 2"):
        gen.make_design("1.1", {"n_hinges": 1})
