"""flutterrisk.problems.deck.deck_units: a deck's units from AERO RHOREF (and PARAM WTMASS)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from flutterrisk.problems.deck import deck_units


@pytest.mark.parametrize(("rho_ref", "system", "velocity", "density"), [
    # standard sea-level air density: 1.225 kg/m^3 (ISA)
    (1.225, "SI (m, kg, s)", "m/s", "kg/m^3"),
    (1.225e-12, "mm, t, s", "mm/s", "t/mm^3"),
    # 1.225 kg/m^3 = 1.1463e-7 lbf s^2/in^4 = 2.3769e-3 slug/ft^3; pt145.bdf has 1.145-7
    (1.145e-7, "in, lbf s^2/in, s", "in/s", "lbf s^2/in^4"),
    (2.3769e-3, "ft, slug, s", "ft/s", "slug/ft^3"),
    # 0012_flutter.bdf (AERO,0,1.,1.,1.) and decks without AERO: nothing to go by
    (1.0, "not identified", "deck length unit/s", "deck mass unit/length^3"),
    (0.9, "not identified", "deck length unit/s", "deck mass unit/length^3"),  # not sea level
    (1.225 * 1.04, "not identified", "deck length unit/s", "deck mass unit/length^3"),
])
def test_units_from_rhoref(rho_ref: float, system: str, velocity: str, density: str) -> None:
    u = deck_units(SimpleNamespace(wtmass=0.00259), rho_ref)
    assert (u["system"], u["velocity"], u["density"]) == (system, velocity, density)
    assert u["rho_ref"] == rho_ref and u["wtmass"] == 0.00259 and u["frequency_hz"] == "Hz"
    assert f"{rho_ref:g}" in u["source"]
