"""Add the named damage zones to a tail side file (``damage_zones``; issue 23).

    python models/tail/damage_zones.py models/tail/tail2.bdf

writes ``"damage_zones": {name: {"description", "elements"}}`` into
``<stem>_panels.json`` next to the deck (the schema ``flutterrisk init`` drafts; widths
and areas are computed from the mesh when read, by
:func:`flutterrisk.uncertainty.damage.read_damage_zones`). Nothing else of the side
file changes and the deck is not touched (its SHA-256, hence the shipped run stores and
surrogates, stay valid). The old single ``damage_zone`` key stays for older readers.

Zones (disjoint; from the generator's panels):

- ``fin_box_skins``: both torsion-box skins (the old ``damage_zone``);
- ``leading_edge``: the fin's leading-edge skin;
- ``rudder_skins``: both rudder skins;
- ``rudder_spar``: the rudder spar web (CSHEAR);
- ``fittings``: the hinge and actuator fitting regions: the fin rear-spar web, fin-rib
  and rudder-rib elements holding a grid that a hinge or actuator fitting's RBE2 carries
  (the structure through which the fitting loads enter; the skins and the rudder spar
  web at those grids belong to their own zones).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

DESCRIPTIONS = {
    "fin_box_skins": "fin torsion-box skin elements (both sides)",
    "leading_edge": "fin leading-edge skin elements",
    "rudder_skins": "rudder skin elements (both sides)",
    "rudder_spar": "rudder spar web elements (CSHEAR)",
    "fittings": "hinge and actuator fitting regions: rear-spar web, fin-rib and rudder-rib "
                "elements at the grids the fittings' RBE2s carry",
}
PANELS = {
    "fin_box_skins": ("fin_box_skin_left", "fin_box_skin_right"),
    "leading_edge": ("fin_le_skin",),
    "rudder_skins": ("rudder_skin_left", "rudder_skin_right"),
    "rudder_spar": ("rudder_spar_web",),
}
FITTING_PANELS = ("rear_spar_web", "fin_ribs", "rudder_ribs")


def zones(deck, side: dict) -> dict[str, dict]:
    """The zone dictionary of tail-gen 2's side file."""
    panels = side["panels"]
    out = {name: {"description": DESCRIPTIONS[name],
                  "elements": sorted(int(e) for p in pn for e in panels[p]["elements"])}
           for name, pn in PANELS.items()}
    fit_grids = {int(g) for b in deck.elements["CBUSH"].values() for g in (b.ga, b.gb)}
    carried = {int(g) for r in deck.rigid.values()
               if getattr(r, "gn", None) in fit_grids for g in r.gm}
    table = {int(e): el for t in deck.elements.values() for e, el in t.items()}
    fit = sorted(int(e) for p in FITTING_PANELS for e in panels[p]["elements"]
                 if carried & {int(g) for g in table[int(e)].nids})
    out["fittings"] = {"description": DESCRIPTIONS["fittings"], "elements": fit}
    return out


def main() -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))
    from flutterrisk.io.nastran import read_deck

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("deck", type=Path)
    a = ap.parse_args()
    side_path = a.deck.with_name(f"{a.deck.stem}_panels.json")
    side = json.loads(side_path.read_text())
    side["damage_zones"] = zones(read_deck(a.deck), side)
    side_path.write_text(json.dumps(side, indent=1) + "\n")
    for k, v in side["damage_zones"].items():
        print(f"{k}: {len(v['elements'])} elements")


if __name__ == "__main__":
    main()
