#!/usr/bin/env python
"""Generate the representative composite vertical tail/rudder NASTRAN SOL 145 deck.

Two generator versions: ``--version 1.1`` (default; ``models/tail/tail.bdf``, the
deck every result up to issue #5 was computed on, byte-identical) and ``--version 2``
(``models/tail/tail2.bdf``, issue #10: the fin built as a structure). tail-gen 2 ships
*beside* tail-gen 1.1 rather than replacing ``tail.bdf``: the shipped 2 x 2000-run
results, the README figures, benchmarks and other helpers' tests name ``tail.bdf``
and stay reproducible; the new study names ``tail2.bdf``.

tail-gen 2 (``TailDesign2``)
----------------------------
*Class.* A regional-transport fin and rudder (70-100 seat regional jet class, fin area
~12 m^2): height 4.4 m, root chord 3.2 m, tip chord 2.3 m, LE sweep 40 deg, t/c 0.10,
rudder aft of 69 % chord over 8-94 % of the height. Why this class: METHOD.md's
reference flutters near 13 Hz with a ~57 % margin; for a fin the reduced frequency
at flutter ``k = omega b / V`` is O(0.3), so 13 Hz at ~1.6 V_D EAS needs a semichord
near 1.3 m (a narrow-body fin, b ~ 2.1 m, tried first, fluttered at 2.0-2.8 V_D in
bending-torsion at 10-12 Hz with realistic laminates). The taper 0.72 keeps the box
with 4 chordwise skin elements of W = 309-428 mm (METHOD.md sec. 7: 250-450 mm)
everywhere, so a 300 mm damage fits every damage-zone element.

*Structure.* Two-spar torsion box (front spar 12 %, rear spar 65.5 % chord), 40
spanwise stations, a rib every second station; skins of a +-45-dominated laminate
(0/45/-45/90 = 20/35/35/10 % of AS4/8552-class UD plies: E1 135 GPa, E2 9.5 GPa,
NU12 0.30, G12 5.0 GPa) written as the equivalent MAT8 of classical lamination theory
(:func:`laminate_equivalent`, computed with the package's own laminate code and
tested against it): E (spanwise) 45.6 GPa, E (chordwise) 35.7 GPa, G 25.9 GPa; box
skins 0.7 mm at the root to 0.5 mm at the tip (thin: see below), LE 1.2 mm, ribs
1.5 mm, rudder sandwich skins 1.2 mm faces (12 I/T^3 = 25). Spar webs CSHEAR of a
10/40/40/10 laminate (G 28.9 GPa), 1.5-1.0 mm: they carry shear only. Caps (CBAR) and
stringers/rib caps (CROD) of a 0-deg-dominated laminate (E 90 GPa) carry bending;
root caps 4 cm^2. Rudder on 7 translational hinges (4e8 N/m) and 3 actuators (7e6 N/m
on a 0.14 m horn: 1.4e5 N m/rad each), no mass balance.

*Mass.* All mass is in 45 CONM2s (scattered with COV 0.02, independently of the
thicknesses): every element's structural mass (CFRP 1580 kg/m^3) is lumped into the
CONM2 pair of its spanwise mass station (front and rear, split so the station keeps
the elements' chordwise centre of gravity; rudder: rudder spar and trailing edge);
MAT8/MAT1 RHO are 0. ``skin_mass_fraction`` (0 by default) leaves that share of the
skins' mass in MAT8 RHO (the tail-gen 1.1 practice), where thickness scatter also
scales mass. Structure 84 kg (fin 65, rudder 19) plus systems 121 kg on the spars,
actuators 12 kg, hinge fittings 7 kg, rudder trailing edge 22.5 kg: 246 kg in all.
The structure is light for the class (7 kg/m^2 of fin area against ~15-25 for
built fins): the thin box skins and light caps are what bring the flutter speed
into a 1.5-2 V_D range at this size; a heavier fin at the same frequencies flutters
higher (V_f ~ b omega sqrt(mass ratio)).

*Matched point.* Envelope (EAS, regional-jet values): V_C = 320 KEAS = 164.6 m/s,
M_C 0.82; V_D = 360 KEAS = 185.2 m/s, M_D 0.89. The flutter analysis runs at the
design Mach M_D = 0.89 (DLM at 0.89): FLUTTER PKNL on a constant-Mach list of 41
ISA (density, TAS) pairs from 0.5 to 2.6 V_D EAS (density ratios up to ~1.9: the
troposphere is extrapolated below sea level, as a matched search that raises the
density until flutter must). ``flutterrisk.virtual_tests.matched`` finds the neutral
density per mechanism class with the batch p-k kernel; flutter speeds are EAS and
the margin V_f / V_D is a result.

*Nominal (flutterrisk FE + DLM + matched search, 2026-12-16, session 5).* Modes 5.52 Hz
(fin bending), 18.54 (rudder rotation), 23.89 (fin torsion, LE-heavy), 25.22 (fin
torsion with rudder), 31.42 (second torsion with rudder), 39.38 Hz. Two mechanisms
below 2.6 V_D, classed by the participation of the fin's first bending mode
(``mechanism_classes`` in the side file, threshold 0.5):

* **torsion_rudder** (critical): **360.9 m/s EAS at 27.9 Hz, V_f / V_D = 1.949**; modes
  31.4 Hz (participation 0.34), 25.2 Hz torsion (0.28), 18.5 Hz rudder rotation (0.24),
  bending (0.14). A soft ("hump") crossing: along the matched line its damping peaks
  only a little above zero and its slope dg/dV is ~10x smaller than the other's, so
  the scatter of the webs, caps, skins' G22 and the actuators moves it a lot, and in
  some variants it does not cross at all: the broad mechanism (METHOD.md sec. 6,
  mechanism 1).
* **bending_torsion**: 378.1 m/s EAS at 12.7 Hz, ``V_f / V_D = 2.041``; fin bending
  (participation ~0.89) with the 25 Hz torsion. A hard crossing (steep g(V)) set by the
  bending/torsion frequencies and the rudder's mass: the narrow mechanism, on the right
  of the first one's spread (METHOD.md's picture).

How the default was found (session 5): with ``rudder_te_mass`` 4.5 (the session-4
design) the bending-torsion flutter at 1.81 V_D was the only crossing; lowering the
trailing-edge mass to 2 kg raises it to ~2.04 and lets a second branch (the 30 Hz
torsion-rudder mode) approach neutral stability; the leading-edge systems mass
(``le_systems_mass``, 1 -> 2.6 kg per station pair) then raises that hump just above
zero. 50-variant checks (seed 2024): ``le_systems_mass`` 2.4: torsion-rudder critical
in 28 of 50; 2.6: 40 of 50; 2.9: 46 of 50. A fixed-density V-g (the first search) was
misleading here: the torsion-rudder crossing is TAS-limited at low density and only
the matched line at M 0.89 tells whether it exists.
Variant with the narrow peak on the *left*: ``--set e_cap=70e9`` (caps and stringers
at 70 GPa): the fin bending frequency drops, bending-torsion falls to 1.951 V_D at the
nominal, below torsion-rudder (1.997), and in a Monte Carlo the population piles at the
narrow bending-torsion speed with a broad torsion-rudder left tail
(docs/results/tail_virtual_tests_gen2). Parameters that do not do it alone:
``rudder_te_mass`` 4 or 5, ``rear_mass_x`` 0.70/0.76, ``rear_systems_mass`` 14/18 and
``hinge_fitting_mass`` 4 remove the torsion-rudder crossing; ``k_actuator``,
``le_systems_mass``, ``t_rudder`` move the torsion-rudder one mostly.
Against METHOD.md's reference (flutter ~13 Hz, modes ~16 and ~18 Hz taking part,
margin ~1.57): the main mechanism flutters at 27.9 Hz with the 18.5 Hz rudder rotation
taking part, the second at 12.7 Hz; the margin is 1.95. A lower margin needs a softer
or heavier box, which lowers every frequency further from the reference.

The article is *representative*, not any real aircraft's: a swept, tapered fin with a
two-spar torsion box, a leading-edge (LE) skin, ribs, and a rudder on hinge springs
driven by actuator springs. Units are SI (m, kg, s, N; the aerodynamic density is
in kg/m^3 and velocities in m/s).

Structure (METHOD.md sec. 1 and 6)
----------------------------------
* Fin: front spar at 15 % and rear spar at 65 % of the local chord; composite skins
  (CQUAD4, one PSHELL + MAT8 per element) on the torsion box, the LE (wrapped round
  the nose) and the rudder; spar webs CQUAD4/PSHELL (default) or CSHEAR/PSHEAR
  (``--set web_element=CSHEAR``), one property + MAT1 each; spar
  caps CBAR/PBAR (one PBAR + MAT1 each); ribs with CQUAD4/CTRIA3 webs and CROD caps;
  CROD stringers on the box skins (one PROD + MAT1 each).
* Rudder: hinge line at 68 % chord, rudder spar (CSHEAR web, CBAR caps), skins
  closing to the trailing edge, ribs (CQUAD4/CTRIA3 webs); hinged to the fin's rear
  spar by ``n_hinges`` CBUSH springs stiff in translation only (CID 0, so orientation
  does not matter); with collinear hinges, the rudder's only soft motion is rotation
  about the hinge line. Actuator CBUSHes (lateral stiffness only, one PBUSH) act on
  horns ``actuator_arm`` ahead of the hinge line, each giving a hinge rotational
  stiffness ``k_act * arm**2``. Hinge and actuator fittings are attached with RBE2.
* Masses: CONM2 point masses: systems near the front and rear spar (each on an RBE3
  reference grid averaging four skin grids), hinge and actuator fittings (on the
  fittings), and the rudder's mass balance ahead of the hinge line. Each fitting grid
  carries its spar section (top and bottom cap grids) rigidly through an RBE2; the
  rudder trailing edge carries ``rudder_te_mass`` point masses (wedges, dischargers).
  The skins' material mass is carried by MAT8 RHO, the caps' by MAT1 RHO.
* Structural damping g = 2 % on every mode (TABDMP1 via SDAMP).
* Root: every fin grid at z = 0 clamped (SPC1 123456).

Aerodynamics
------------
Five trapezoidal CAERO1 macro-panels in the fin plane (y = 0): fin below the rudder,
fin ahead of the hinge line, fin tip above the rudder, lower and upper rudder; one
SPLINE1 (infinite plate) per panel on the grids of the +y skin of the part it moves
with. AERO (no symmetry), MKAERO1, FLUTTER/FLFACT (PK, sea-level density, one Mach),
EIGRL.

Nominal design (tail-gen 1.1 defaults, flutterrisk FE + DLM + p-k, 2026-12-13)
--------------------------------------------------------------------------------
Modes 6.39 Hz (fin bending), 12.14 (rudder rotation), 16.56 (fin torsion), 22.50
(fin torsion / rudder, anti-phase), 23.20 (in-plane), 27.86, 31.23, 34.76 Hz. Flutter
(sea level, M 0.5, g = 2 %): **415.8 m/s at 13.10 Hz**, fin bending-torsion (modes
1 + 3 + 2, participation 0.78 / 0.14 / 0.07: the 16.6 Hz fin torsion takes part);
second mechanism, rudder (modes 7 + 6 + 4, 29.8 Hz), at 429.4 m/s.
``V_D = 277 m/s``: flutter margin 415.8 / 277 = 1.50. Against METHOD.md's reference
(13 Hz, modes 16.3 and 18.2 Hz taking part): the flutter frequency and the 16 Hz
mode are matched; the nearest mode to 18.2 Hz is the 22.5 Hz fin-torsion/rudder
mode, which takes part in the rudder mechanism only (participation 0.10), not in the
critical one. The equivalent moduli are low (a representative article tuned for its
flutter behaviour, not a real laminate); speeds are sea-level TAS (= EAS) while the
doublet lattice runs at M 0.5: the matched point is not enforced (the probabilistic
part uses ``V / V_D`` only).

How the 1.1 nominal was reached from tail-gen 1.0 (whose fin mechanism flew at
11.8 Hz and whose critical rudder mechanism at 26 Hz), by single-parameter changes
of the nominal (each a regenerated deck, modes and every p-k crossing):

1. every stiffness (``e1``, ``e2``, ``g12``, ``e_web``, ``e_cap``, ``k_hinge``,
   ``k_actuator``) times 1.42: all frequencies and flutter speeds scale by
   sqrt(1.42) = 1.19 (fixed Mach and density), the fin mechanism goes to 14.06 Hz;
2. ``cap_area_root`` 1.5e-3 -> 1.0e-3: fin bending falls more than torsion, the fin
   mechanism's frequency ratio to torsion goes 0.86 -> 0.81 (12.98 Hz);
3. ``rudder_te_mass`` 3.6 -> 2.4 kg and ``t_rudder`` 1.2 -> 0.78 mm place the rudder
   mechanism 3 % above the fin mechanism (t_rudder 0.70 / 0.75 / 0.78 / 0.80 mm:
   V_rudder 367 / 404 / 431 / 448 m/s, V_fin 416-417 throughout), so that it is
   not critical at the nominal point but is for ~30 % of the variants;
4. ``v_dive`` 228 -> 277 m/s (margin 1.50).

Two mechanisms (METHOD.md sec. 6, issue #5)
-------------------------------------------
``Vf = min(V_fin, V_rudder)``. The fin bending-torsion mechanism is the *narrow* one
(COV 0.9 %): its torsion is carried mostly by differential bending of the spars at the
clamped root of this low-aspect-ratio box (the caps, CBAR COV 0.02 over 274 bars,
average out) rather than by the skins' shear, so the skins' 5 % panel scatter moves it
little (on tail-gen 1.0: +0.8 % for +10 % skin ``g12``). The rudder mechanism is the
*broad* one (COV 5.8 %): it crosses zero damping at a shallow slope and follows the
rudder skins (``t_rudder``: +11 % speed for +4 % thickness near the nominal) and the
trailing-edge masses. The roles are swapped with respect to METHOD.md's example (its
mechanism 1 is the fin), and the nominal puts the broad mechanism's body *above* the
narrow one: the population piles up in a narrow peak at V_fin and the rudder
mechanism forms a broad *left* tail (METHOD.md's "dangerous" case). ``t_rudder`` or
``rudder_te_mass`` move the rudder mechanism, and with it the weight of the left
tail: ``t_rudder`` 0.75 mm makes the rudder mechanism critical at the nominal point.

Measured (random fields only, no damage, seed 2026, ``mechanism_spread.py 100
bins=16``): V_fin 415.9 m/s (COV 0.86 %), V_rudder 429.8 (COV 5.77 %), P(V_rudder <
V_fin) 0.31; ``Vf`` 411.3 (COV 2.02 %, range 382.4-421.7), histogram in 16 bins
[1, 1, 3, 1, 1, 2, 1, 4, 0, 5, 6, 10, 22, 23, 10, 10] (the fin peak in the last five
bins, the broad rudder tail on the left). Not reached: METHOD.md's overall COV of
~9 % (ours 2 %). tail-gen 1.0 had the opposite arrangement (broad rudder body at
26 Hz, narrow fin peak on its right, COV 3.4 %). 2 x 2000 runs
(``analyses/tail_virtual_tests.py``, ``docs/results/tail_virtual_tests/``): undamaged
``V_f / V_D`` 1.4803, COV 2.54 % (fin 1356 runs, COV 0.87 %; rudder 644, COV 3.19 %);
with ``--set t_rudder=0.00075`` the rudder mechanism becomes the broad body (1396 runs)
and the fin mechanism a narrow peak on its right (COV 4.09 % overall).

An 18 Hz mode taking part (searched, not adopted)
-------------------------------------------------
A random search (657 designs, 12 sizing/mass parameters, frequencies rescaled to a
13 Hz flutter point) found one family where modes near 16 and 18 Hz both take part:
``--set t_rudder=0.00047 k_actuator=6.64e6 balance_mass=5.67 rudder_te_mass=1.54
cap_area_root=1.31e-3 actuator_arm=0.24 t_box_root=0.0014 t_le=0.0031
le_systems_mass=14.35 rear_systems_mass=9.6 g12=1.597e9 e_cap=5.33e10 e1=40.2e9
e2=29.8e9 e_web=20.2e9 k_hinge=2.98e8``: modes 5.94, 15.42 (fin torsion), 18.32 Hz
(rudder rotation with fin torsion); flutter 409.7 m/s at 12.96 Hz, participation
0.56 / 0.28 / 0.15 of those three; rudder mechanism (28.7 Hz) at 422.0 m/s; 60
variants: ``Vf`` COV 1.21 %, P(rudder critical) 0.40. Not adopted: the 15.4 Hz mode
carries 48 % of its kinetic energy in the rudder, so the fin/rudder class of the
critical point flips on that mode's share crossing 50 % (23 of 60 variants), and the
mechanism split the virtual tests report would follow the labelling rule rather than
the physics.

Side file ``tail_panels.json``
------------------------------
``panels``: separately manufactured panels (name -> kind, element ids and centroids),
``damage_zone``: the torsion-box skin elements (both sides), with their width ``W``
along the aircraft's longitudinal (x) axis at the centroid; ``rudder_grids``: the grids
that move with the rudder (used to label flutter mechanisms); the design data
(``v_dive``). Run ``python models/tail/generate_tail.py --help``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

#: Version of the generator; stored in the deck header and the side file.
GENERATOR_VERSION = "tail-gen 1.1"


# --------------------------------------------------------------------------------------
# NASTRAN small-field writing
# --------------------------------------------------------------------------------------
def nastran_real(x: float, width: int = 8) -> str:
    """Most accurate representation of ``x`` as a NASTRAN real in ``width`` characters.

    Uses fixed notation (always with a decimal point) or NASTRAN's compact exponent
    form (``1.2345-6``, no ``E``), whichever loses less precision.
    """
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot write non-finite real {x!r} to a NASTRAN field")
    if x == 0.0:
        return "0."
    cands: list[str] = []
    for d in range(width, -1, -1):
        s = f"{x:.{d}f}"
        if "." not in s:
            s += "."
        if "." in s:
            s = s.rstrip("0")
        if s.startswith("0."):
            s = s[1:]
        elif s.startswith("-0."):
            s = "-" + s[2:]
        if len(s) <= width and s not in (".", "-."):
            cands.append(s)
            break
    for p in range(width, -1, -1):
        m, e = f"{x:.{p}e}".split("e")
        if "." in m:
            m = m.rstrip("0")
        else:
            m += "."
        ei = int(e)
        s = f"{m}{'+' if ei >= 0 else '-'}{abs(ei)}"
        if len(s) <= width:
            cands.append(s)
            break
    if not cands:
        raise ValueError(f"real {x!r} does not fit in {width} characters")

    def err(s: str) -> float:
        t = s
        body = t.lstrip("-")
        k = max(body.rfind("+"), body.rfind("-"))
        if k > 0:
            t = ("-" if t.startswith("-") else "") + body[:k] + "e" + body[k:]
        return abs(float(t) - x) / abs(x)

    return min(cands, key=err)


def _field(v: object) -> str:
    if v is None or v == "":
        return " " * 8
    if isinstance(v, bool):
        raise TypeError("bool is not a NASTRAN field value")
    if isinstance(v, int | np.integer):
        s = str(int(v))
    elif isinstance(v, float | np.floating):
        s = nastran_real(float(v))
    else:
        s = str(v)
    if len(s) > 8:
        raise ValueError(f"field value {v!r} longer than 8 characters")
    return s.ljust(8)


def card(name: str, *fields: object) -> str:
    """One small-field bulk-data card; continuation lines every 8 data fields."""
    head = name.ljust(8)
    if len(name) > 8:
        raise ValueError(f"card name {name!r} longer than 8 characters")
    vals = list(fields)
    # drop trailing blanks
    while vals and (vals[-1] is None or vals[-1] == ""):
        vals.pop()
    lines = []
    chunks = [vals[i:i + 8] for i in range(0, max(len(vals), 1), 8)]
    for i, chunk in enumerate(chunks):
        first = head if i == 0 else "+".ljust(8)
        body = "".join(_field(v) for v in chunk)
        cont = "+" if i < len(chunks) - 1 else ""
        line = (first + body).ljust(72) + cont if cont else (first + body).rstrip()
        lines.append(line)
    return "\n".join(lines)


# --------------------------------------------------------------------------------------
# Design parameters
# --------------------------------------------------------------------------------------
@dataclass
class TailDesign:
    """Geometry, sizing and mass data of the tail (SI units).

    ``scale`` multiplies the mesh divisions (1.0: the full model, ~1300 grids).
    """

    span: float = 5.0  # fin height [m]
    root_chord: float = 5.0  # [m]
    tip_chord: float = 3.4  # [m]
    le_sweep_deg: float = 38.0
    thickness_ratio: float = 0.10  # t/c of the (symmetric, NACA 4-digit-like) section
    front_spar: float = 0.15  # chord fractions
    rear_spar: float = 0.65
    hinge: float = 0.68
    rudder_z0: float = 0.08  # rudder span fractions
    rudder_z1: float = 0.94
    n_span: int = 48  # spanwise divisions of the fin
    n_box: int = 7  # chordwise box-skin elements
    n_le: int = 2  # LE skin elements per side
    n_rudder: int = 3  # chordwise rudder-skin elements per side
    rib_every: int = 2  # a fin rib every n-th station
    rudder_rib_every: int = 3
    stringers: int = 3  # CROD stringers per box skin
    n_hinges: int = 7
    web_element: str = "CQUAD4"  # spar webs: "CQUAD4" (PSHELL) or "CSHEAR" (PSHEAR)
    scale: float = 1.0
    # skins (MAT8 laminate, equivalent in-plane properties)
    e1: float = 38.3e9
    e2: float = 28.4e9
    nu12: float = 0.30
    g12: float = 1.70e9
    rho_cfrp: float = 1580.0
    t_box_root: float = 0.0016
    t_box_tip: float = 0.0008
    t_le: float = 0.0020
    t_rudder: float = 0.00078
    rudder_bending_ratio: float = 25.0  # sandwich skins: 12 I / T^3
    t_rib: float = 0.0025
    # spar webs (CQUAD4/PSHELL or CSHEAR/PSHEAR over MAT1, quasi-isotropic equivalent)
    e_web: float = 19.2e9
    nu_web: float = 0.30
    t_web_root: float = 0.003
    t_web_tip: float = 0.0015
    # caps, stringers (MAT1)
    e_cap: float = 71.0e9
    nu_cap: float = 0.30
    rho_cap: float = 1580.0
    cap_area_root: float = 1.0e-3
    cap_area_tip: float = 3.0e-4
    rudder_cap_area: float = 1.5e-4
    rib_cap_area: float = 1.0e-4
    stringer_area: float = 1.2e-4
    # hinges and actuator (CBUSH)
    k_hinge: float = 2.84e8  # translational [N/m]
    k_actuator: float = 1.065e7  # lateral [N/m]
    actuator_arm: float = 0.14  # [m] ahead of the hinge line
    actuator_z: tuple[float, ...] = (0.25, 0.55, 0.85)  # span fractions of the actuators
    # non-structural masses (CONM2) [kg]
    le_systems_mass: float = 18.0  # per station group on the front spar
    rear_systems_mass: float = 6.0
    rudder_te_mass: float = 2.4  # [kg] per rudder trailing-edge station
    n_rudder_te_masses: int = 5
    structural_damping: float = 0.02  # g of every mode (TABDMP1 via SDAMP)
    le_mass_x: float = 0.02  # chord fraction of the LE systems masses
    rear_mass_x: float = 0.62  # chord fraction of the rear systems masses
    hinge_fitting_mass: float = 1.5
    actuator_mass: float = 6.0  # per actuator
    balance_mass: float = 0.5
    balance_arm: float = 0.30  # [m] ahead of the hinge line
    n_mass_stations: int = 11  # CONM2 stations on each fin spar
    # aero / flutter
    mach: float = 0.50
    density: float = 1.225
    v_dive: float = 277.0  # design dive speed V_D [m/s] (EAS = TAS at sea level)
    velocities: tuple[float, ...] = field(
        default_factory=lambda: tuple(float(v) for v in np.arange(100.0, 501.0, 10.0))
    )
    k_table: tuple[float, ...] = (0.001, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6,
                                  0.8, 1.0, 1.3, 1.7, 2.2, 3.0, 4.0)
    n_modes: int = 12
    n_flutter_modes: int = 10  # PARAM LMODES
    aero_box: float = 0.32  # target aero box size [m]

    def scaled(self) -> TailDesign:
        """Copy with the mesh divisions multiplied by ``scale`` (at least a few each)."""
        s = self.scale
        d = type(self)(**asdict(self))
        d.n_span = max(8, round(self.n_span * s))
        d.n_box = max(3, round(self.n_box * s))
        d.n_rudder = max(2, round(self.n_rudder * s))
        d.n_le = max(1, round(self.n_le * s))
        d.stringers = max(1, round(self.stringers * s))
        d.n_hinges = max(3, round(self.n_hinges * min(1.0, s + 0.3)))
        d.n_mass_stations = max(3, round(self.n_mass_stations * s))
        d.aero_box = self.aero_box / max(s, 0.4)
        return d


#: Version of the structural generator (``--version 2``).
GENERATOR_VERSION_2 = "tail-gen 2"

RHO0 = 1.225  # ISA sea-level density [kg/m^3]


def _import(module: str) -> object:
    """Import a flutterrisk module (adding the repository's src when run as a script)."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))
        return importlib.import_module(module)


def sigma_at_eas(v_eas: float, mach: float) -> float:
    """ISA density ratio at which Mach ``mach`` flies at the EAS ``v_eas``
    (:func:`flutterrisk.virtual_tests.matched.sigma_at_eas`)."""
    return float(_import("flutterrisk.virtual_tests.matched").sigma_at_eas(  # type: ignore[attr-defined]
        v_eas, mach))


def laminate_equivalent(angles: Sequence[float], fractions: Sequence[float],
                        ply: Sequence[float], name: str) -> dict:
    """Equivalent membrane moduli of a laminate by classical lamination theory.

    The laminate (ply angles [deg] from its x axis, thickness fractions, UD ply
    ``(E1, E2, NU12, G12)`` [Pa]) is built as a PCOMP of unit thickness, symmetric about
    the mid plane, and its membrane matrix ``A`` is computed by the package's own
    laminate code (:func:`flutterrisk.structures.fe.laminate.laminate_section`); the
    equivalent moduli are ``E_x = 1/a11``, ``E_y = 1/a22``, ``G_xy = 1/a66``,
    ``nu_xy = -a12/a11`` with ``a = (A/t)^-1``.

    Raises
    ------
    ValueError
        A ply angle outside [-90, 90], a negative fraction, fractions that do not sum
        to 1 (the laminate does not close), or an unbalanced laminate (A16, A26 != 0,
        which an equivalent MAT8 cannot carry); the message names ``name``.
    """
    ang = [float(a) for a in angles]
    fr = [float(f) for f in fractions]
    if len(ang) != len(fr) or not ang:
        raise ValueError(f"{name} laminate: {len(ang)} ply angles for {len(fr)} fractions")
    for a in ang:
        if not (-90.0 <= a <= 90.0):
            raise ValueError(f"{name} laminate: ply angle {a:g} deg outside [-90, 90]")
    for f in fr:
        if not (math.isfinite(f) and f >= 0.0):
            raise ValueError(f"{name} laminate: ply fraction {f!r} must be >= 0")
    if abs(sum(fr) - 1.0) > 1e-6:
        raise ValueError(f"{name} laminate does not close: ply fractions sum to "
                         f"{sum(fr):.6g}, not 1")
    e1, e2, nu12, g12 = (float(v) for v in ply)
    if not (e1 > 0 and e2 > 0 and g12 > 0 and 0 <= nu12 < math.sqrt(e1 / e2)):
        raise ValueError(f"ply properties {tuple(ply)!r} are not physical")
    PComp = _import("flutterrisk.io.deck_cards").PComp  # type: ignore[attr-defined]
    Mat8 = _import("flutterrisk.io.material_cards").Mat8  # type: ignore[attr-defined]
    laminate_section = _import(  # type: ignore[attr-defined]
        "flutterrisk.structures.fe.laminate").laminate_section
    half = [(1, 0.5 * f, a) for a, f in zip(ang, fr) if f > 0]
    plies = tuple(half + half[::-1])
    sec = laminate_section(PComp(1, plies, -0.5), {1: Mat8(1, e1, e2, nu12, g12)})
    a_mat = sec.a / sec.thickness
    if abs(a_mat[0, 2]) > 1e-9 * a_mat[0, 0] or abs(a_mat[1, 2]) > 1e-9 * a_mat[0, 0]:
        raise ValueError(f"{name} laminate is not balanced (A16/A11 = "
                         f"{a_mat[0, 2] / a_mat[0, 0]:.3g}): give +theta and -theta plies "
                         "equal fractions")
    inv = np.linalg.inv(a_mat)
    return {"angles": ang, "fractions": fr, "e_x": float(1.0 / inv[0, 0]),
            "e_y": float(1.0 / inv[1, 1]), "g_xy": float(1.0 / inv[2, 2]),
            "nu_xy": float(-inv[0, 1] / inv[0, 0]), "nu_yx": float(-inv[0, 1] / inv[1, 1])}


@dataclass
class TailDesign2(TailDesign):
    """tail-gen 2: a regional-transport fin + rudder built as a structure (SI units).

    Only the fields new in tail-gen 2 and the defaults that differ from tail-gen 1.1
    are listed; see the module docstring for the class, the dimensions and why.
    """

    span: float = 4.4
    root_chord: float = 3.2
    tip_chord: float = 2.3
    le_sweep_deg: float = 40.0
    front_spar: float = 0.12
    rear_spar: float = 0.655
    hinge: float = 0.69
    n_span: int = 40
    n_box: int = 4
    stringers: int = 2
    web_element: str = "CSHEAR"
    aero_box: float = 0.25
    # UD ply (AS4/8552 class) and the laminates [deg], thickness fractions
    ply: tuple[float, ...] = (135.0e9, 9.5e9, 0.30, 5.0e9)
    skin_angles: tuple[float, ...] = (0.0, 45.0, -45.0, 90.0)
    skin_fractions: tuple[float, ...] = (0.20, 0.35, 0.35, 0.10)
    web_angles: tuple[float, ...] = (0.0, 45.0, -45.0, 90.0)
    web_fractions: tuple[float, ...] = (0.10, 0.40, 0.40, 0.10)
    skin_mass_fraction: float = 0.0  # share of the skins' mass left in MAT8 RHO
    t_box_root: float = 0.0007
    t_box_tip: float = 0.0005
    t_le: float = 0.0012
    t_rudder: float = 0.0012
    t_rib: float = 0.0015
    t_web_root: float = 0.0015
    t_web_tip: float = 0.0010
    e_cap: float = 90.0e9  # caps and stringers: 0-deg-dominated laminate
    cap_area_root: float = 4.0e-4
    cap_area_tip: float = 1.5e-4
    rudder_cap_area: float = 2.0e-4
    stringer_area: float = 1.0e-4
    k_hinge: float = 4.0e8
    k_actuator: float = 7.0e6
    actuator_arm: float = 0.14
    le_systems_mass: float = 2.6
    rear_systems_mass: float = 10.0
    rear_mass_x: float = 0.64
    rudder_te_mass: float = 2.0
    hinge_fitting_mass: float = 1.0
    actuator_mass: float = 4.0
    balance_mass: float = 0.0
    # envelope (EAS) and the matched point
    mach: float = 0.89  # design Mach of the flutter analysis (M_D)
    mach_cruise: float = 0.82
    v_cruise: float = 164.6  # V_C [m/s EAS] (320 KEAS)
    v_dive: float = 185.2  # V_D [m/s EAS] (360 KEAS)
    v_max_factor: float = 2.6  # the matched search runs to v_max_factor * V_D (EAS)
    n_matched: int = 41  # points of the PKNL matched list
    k_table: tuple[float, ...] = (0.001, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6,
                                  0.8, 1.0, 1.3, 1.7, 2.2, 3.0, 4.0)

    def validate(self) -> None:
        """Raise ValueError naming the first unphysical tail-gen 2 parameter.

        The checks tail-gen 2 adds to :func:`check_design` (which :func:`make_design`
        runs first: finiteness, thicknesses/areas/moduli/stiffnesses > 0, masses >= 0,
        spars inside the chord are not repeated here).
        """
        for f in ("actuator_arm", "v_cruise", "balance_arm"):
            v = getattr(self, f)
            if not v > 0:
                raise ValueError(f"{f} = {v!r} must be > 0")
        if not (0.0 <= self.skin_mass_fraction <= 1.0):
            raise ValueError(f"skin_mass_fraction = {self.skin_mass_fraction!r} must be in "
                             "[0, 1]")
        if not (0.0 < self.mach < 1.0):
            raise ValueError(f"mach = {self.mach!r}: the doublet lattice needs 0 < M < 1")
        if not self.v_cruise <= self.v_dive:
            raise ValueError(f"v_cruise ({self.v_cruise:g}) must not exceed v_dive "
                             f"({self.v_dive:g})")
        if not (self.v_max_factor > 1.0 and self.n_matched >= 5):
            raise ValueError("v_max_factor must be > 1 and n_matched >= 5")
        laminate_equivalent(self.skin_angles, self.skin_fractions, self.ply, "skin")
        laminate_equivalent(self.web_angles, self.web_fractions, self.ply, "web")

    def matched_list(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(EAS, density ratio, TAS) of the matched-point list at ``mach``."""
        eas = np.linspace(0.5 * self.v_dive, self.v_max_factor * self.v_dive, self.n_matched)
        sig = np.array([sigma_at_eas(float(v), self.mach) for v in eas])
        tas = eas / np.sqrt(sig)
        return eas, sig, tas


def _lump_structural_mass(lumped: Sequence[tuple[str, float, float, float]],
                          d: TailDesign, zs: np.ndarray, mjs: np.ndarray, te_js: np.ndarray,
                          x_le: object, chord: object
                          ) -> tuple[dict[tuple[int, int], float], dict[tuple[int, str], float]]:
    """Structural element masses -> the CONM2 stations (tail-gen 2).

    Fin elements go to the nearest spanwise mass station and are split between its
    front (``le_mass_x``) and rear (``rear_mass_x``) CONM2 so that the station keeps
    their mass and chordwise centre of gravity; rudder elements likewise between the
    rudder-spar and trailing-edge CONM2 of the nearest rudder mass station.
    """
    fin_m: dict[int, list[float]] = {}
    rud_m: dict[int, list[float]] = {}
    zf = zs[mjs]
    zr = zs[te_js]
    for part, x, z, m in lumped:
        xc = (x - x_le(z)) / chord(z)  # type: ignore[operator]
        if part == "rudder":
            j = int(te_js[int(np.argmin(np.abs(zr - z)))])
            acc = rud_m.setdefault(j, [0.0, 0.0])
        else:
            j = int(mjs[int(np.argmin(np.abs(zf - z)))])
            acc = fin_m.setdefault(j, [0.0, 0.0])
        acc[0] += m
        acc[1] += m * xc
    fin: dict[tuple[int, int], float] = {}
    for j, (m, mx) in fin_m.items():
        xf, xr = d.le_mass_x, d.rear_mass_x
        w = min(max((mx / m - xf) / (xr - xf), 0.0), 1.0)
        fin[(j, 0)], fin[(j, 1)] = m * (1.0 - w), m * w
    rud: dict[tuple[int, str], float] = {}
    for j, (m, mx) in rud_m.items():
        w = min(max((mx / m - d.hinge) / (1.0 - d.hinge), 0.0), 1.0)
        rud[(j, "spar")], rud[(j, "te")] = m * (1.0 - w), m * w
    return fin, rud


# --------------------------------------------------------------------------------------
# Geometry helpers
# --------------------------------------------------------------------------------------
def half_thickness(xc: np.ndarray | float, tc: float) -> np.ndarray:
    """Half thickness / chord of a symmetric NACA 4-digit section (closed TE)."""
    x = np.clip(np.asarray(xc, dtype=float), 0.0, 1.0)
    return 5.0 * tc * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2
                       + 0.2843 * x**3 - 0.1036 * x**4)


def element_width_x(xyz: np.ndarray) -> float:
    """Width of a planar-ish polygon along the x axis through its centroid.

    The x direction is projected onto the element's mean plane; the width is the
    length of the chord of the polygon on the line through the centroid in that
    direction.
    """
    p = np.asarray(xyz, dtype=float)
    c = p.mean(axis=0)
    if len(p) == 3:
        n = np.cross(p[1] - p[0], p[2] - p[0])
    else:
        n = np.cross(p[2] - p[0], p[3] - p[1])
    n /= np.linalg.norm(n)
    ex = np.array([1.0, 0.0, 0.0])
    d = ex - n * (n @ ex)
    d /= np.linalg.norm(d)
    e2 = np.cross(n, d)
    q = (p - c) @ np.column_stack([d, e2])  # 2-D, centroid at origin
    ts = []
    m = len(q)
    for i in range(m):
        a, b = q[i], q[(i + 1) % m]
        if (a[1] > 0) != (b[1] > 0) or a[1] == 0.0:
            if b[1] == a[1]:
                continue
            s = a[1] / (a[1] - b[1])
            if 0.0 <= s <= 1.0:
                ts.append(a[0] + s * (b[0] - a[0]))
    if len(ts) < 2:
        raise ValueError("polygon does not cross its own centroid line")
    return float(max(ts) - min(ts))


class _Ids:
    def __init__(self, start: int) -> None:
        self.n = start

    def __call__(self) -> int:
        self.n += 1
        return self.n


# --------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------
@dataclass
class TailModel:
    """Cards (as text) and bookkeeping of the generated tail."""

    design: TailDesign
    grids: dict[int, np.ndarray] = field(default_factory=dict)
    cards: list[str] = field(default_factory=list)
    panels: dict[str, dict] = field(default_factory=dict)
    damage_zone: dict[int, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    root_grids: list[int] = field(default_factory=list)
    rudder_grids: list[int] = field(default_factory=list)
    lumped: list[tuple[str, float, float, float]] = field(default_factory=list)
    laminates: dict[str, dict] = field(default_factory=dict)

    def add(self, name: str, *fields: object) -> None:
        self.cards.append(card(name, *fields))
        self.counts[name] = self.counts.get(name, 0) + 1

    def comment(self, text: str) -> None:
        self.cards.append(f"$ {text}")

    def panel(self, name: str, kind: str) -> dict:
        return self.panels.setdefault(name, {"kind": kind, "elements": [], "centroids": []})


class _TailBuilder:
    """One :func:`build_tail` call: the design's geometry, id counters and grid maps,
    and one method per part of the tail (grids, skins, spars, ribs, rudder, fittings,
    masses). The methods are called in deck order: element, grid and RBE ids are
    handed out in that order, so the order is part of the deck."""

    def __init__(self, design: TailDesign) -> None:
        d = design.scaled()
        self.d = d
        self.tm = TailModel(design=d)
        self.tan_sweep = math.tan(math.radians(d.le_sweep_deg))
        self.zs = np.linspace(0.0, d.span, d.n_span + 1)
        self.gid = _Ids(0)
        self.eid = _Ids(0)
        self.conm_ids = _Ids(900000)
        self.rbe_ids = _Ids(800000)
        self.gen2 = isinstance(d, TailDesign2)
        self.j_r0 = round(d.rudder_z0 * d.n_span)
        self.j_r1 = round(d.rudder_z1 * d.n_span)
        self.box: dict[tuple[int, int, int], int] = {}  # (side, i, j) -> grid
        self.le: dict[tuple[int, int, int], int] = {}  # (side, i, j); nose: (0, 0, j)
        self.rud: dict[tuple[int, int, int], int] = {}  # (side, i, j); TE: (0, n, j)
        self.n_le_inner = 0
        self.used: set[int] = set()  # rudder stations that carry a fitting
        self.hinge_js = np.unique(np.round(np.linspace(self.j_r0, self.j_r1, d.n_hinges))
                                  .astype(int))
        self.mjs = np.unique(np.round(np.linspace(1, d.n_span - 1, d.n_mass_stations))
                             .astype(int))
        self.te_js = np.unique(np.round(np.linspace(self.j_r0 + 1, self.j_r1 - 1,
                                                    d.n_rudder_te_masses))).astype(int)
        self._materials()

    # ---------------- geometry ----------------
    def x_le(self, z: float) -> float:
        return z * self.tan_sweep

    def chord(self, z: float) -> float:
        d = self.d
        return d.root_chord + (d.tip_chord - d.root_chord) * z / d.span

    def point(self, frac: float, z: float, side: int) -> np.ndarray:
        c = self.chord(z)
        return np.array([self.x_le(z) + frac * c,
                         side * c * float(half_thickness(frac, self.d.thickness_ratio)), z])

    def taper(self, root: float, tip: float, z: float) -> float:
        return root + (tip - root) * z / self.d.span

    def mid_z(self, j: int) -> float:
        return 0.5 * (self.zs[j] + self.zs[j + 1])

    def grid(self, xyz: np.ndarray) -> int:
        g = self.gid()
        self.tm.grids[g] = np.asarray(xyz, dtype=float)
        return g

    # ---------------- grids ----------------
    def make_grids(self) -> None:
        """Box, leading-edge and rudder grids (ids from 100001, 200001, 300001)."""
        d, zs, point = self.d, self.zs, self.point
        box_fr = np.linspace(d.front_spar, d.rear_spar, d.n_box + 1)
        le_fr = np.linspace(0.0, d.front_spar, d.n_le + 1)[1:-1][::-1]  # between nose and FS
        rud_fr = np.linspace(d.hinge, 1.0, d.n_rudder + 1)
        self.n_le_inner = len(le_fr)
        self.gid.n = 100000
        for j, z in enumerate(zs):
            for side in (1, -1):
                for i, fr in enumerate(box_fr):
                    self.box[(side, i, j)] = self.grid(point(fr, z, side))
        self.gid.n = 200000
        for j, z in enumerate(zs):
            self.le[(0, 0, j)] = self.grid(point(0.0, z, 0))
            for side in (1, -1):
                for i, fr in enumerate(le_fr):
                    self.le[(side, i, j)] = self.grid(point(fr, z, side))
        self.gid.n = 300000
        for j in range(self.j_r0, self.j_r1 + 1):
            z = zs[j]
            for side in (1, -1):
                for i, fr in enumerate(rud_fr[:-1]):
                    self.rud[(side, i, j)] = self.grid(point(fr, z, side))
            self.rud[(0, d.n_rudder, j)] = self.grid(point(1.0, z, 0))
        tm = self.tm
        tm.rudder_grids = list(self.rud.values())
        tm.root_grids = [g for (s, i, j), g in self.box.items() if j == 0]
        tm.root_grids += [g for (s, i, j), g in self.le.items() if j == 0]

    def rg(self, side: int, i: int, j: int) -> int:
        """Rudder grid (the trailing edge ``i = n_rudder`` is shared by both sides)."""
        return self.rud[(0, i, j)] if i == self.d.n_rudder else self.rud[(side, i, j)]

    def le_ring(self, side: int, j: int) -> list[int]:
        """LE grids from the front spar (+side skin) to the nose."""
        return [self.box[(side, 0, j)], *[self.le[(side, i, j)]
                                          for i in range(self.n_le_inner)],
                self.le[(0, 0, j)]]

    def fin_rs(self, j: int) -> list[int]:
        """Fin rear-spar section (both cap grids) at station ``j``."""
        return [self.box[(1, self.d.n_box, j)], self.box[(-1, self.d.n_box, j)]]

    def rud_spar(self, j: int) -> list[int]:
        """Rudder-spar section (both cap grids) at station ``j``."""
        return [self.rg(1, 0, j), self.rg(-1, 0, j)]

    # ---------------- element writers ----------------
    def _materials(self) -> None:
        """tail-gen 2's equivalent skin and web laminates (classical lamination theory)."""
        if not self.gen2:
            return
        d = self.d
        assert isinstance(d, TailDesign2)
        skin = laminate_equivalent(d.skin_angles, d.skin_fractions, d.ply, "skin")
        self.web = laminate_equivalent(d.web_angles, d.web_fractions, d.ply, "web")
        self.tm.laminates = {"skin": skin, "web": self.web}
        # element x (G1 -> G2) runs chordwise; the laminate's 0 deg axis runs spanwise
        self.skin_mat8 = (skin["e_y"], skin["e_x"], skin["nu_yx"], skin["g_xy"])
        self.skin_rho = d.rho_cfrp * d.skin_mass_fraction

    def centroid(self, gs: Sequence[int]) -> np.ndarray:
        return np.mean([self.tm.grids[g] for g in gs], axis=0)

    def lump(self, part: str, xyz: np.ndarray, mass: float) -> None:
        """Structural mass of an element, lumped into the CONM2s (tail-gen 2)."""
        if self.gen2 and mass > 0:
            self.tm.lumped.append((part, float(xyz[0]), float(xyz[2]), float(mass)))

    def area(self, gs: Sequence[int]) -> float:
        p = np.array([self.tm.grids[g] for g in gs])
        if len(p) == 3:
            return 0.5 * float(np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0])))
        return 0.5 * float(np.linalg.norm(np.cross(p[2] - p[0], p[3] - p[1])))

    def length(self, ga: int, gb: int) -> float:
        return float(np.linalg.norm(self.tm.grids[ga] - self.tm.grids[gb]))

    @staticmethod
    def part_of(panel: str) -> str:
        return "rudder" if panel.startswith("rudder") else "fin"

    def record(self, panel: str, kind: str, e: int, xyz: np.ndarray) -> None:
        """Element ``e`` (centroid ``xyz``) into the side file's ``panel``."""
        p = self.tm.panel(panel, kind)
        p["elements"].append(e)
        p["centroids"].append(np.asarray(xyz).round(6).tolist())

    def mat1(self, mid: int, e_mod: float, nu: float, rho: float) -> None:
        self.tm.add("MAT1", mid, e_mod, None, nu, 0.0 if self.gen2 else rho)

    def shell(self, gs: Sequence[int], t: float, panel: str, bend: float = 1.0) -> int:
        """CQUAD4/CTRIA3 + PSHELL + MAT8 (one property and material per element)."""
        d, tm, e = self.d, self.tm, self.eid()
        name = "CQUAD4" if len(gs) == 4 else "CTRIA3"
        tm.add(name, e, e, *gs)
        tm.add("PSHELL", e, e, t, e, bend, None, None, None)
        if self.gen2:
            tm.add("MAT8", e, *self.skin_mat8, None, None, self.skin_rho)
            self.lump(self.part_of(panel), self.centroid(gs),
                      d.rho_cfrp * (1.0 - d.skin_mass_fraction) * t * self.area(gs))
        else:
            tm.add("MAT8", e, d.e1, d.e2, d.nu12, d.g12, None, None, d.rho_cfrp)
        self.record(panel, "shell", e, self.centroid(gs))
        return e

    def shear(self, gs: Sequence[int], t: float, panel: str) -> int:
        """Spar web: CSHEAR of the web laminate (tail-gen 2), else CSHEAR or CQUAD4 + MAT1."""
        d, tm, e = self.d, self.tm, self.eid()
        if self.gen2:  # CSHEAR web of a +-45-dominated laminate: G from CLT
            tm.add("CSHEAR", e, e, *gs)
            tm.add("PSHEAR", e, e, t)
            tm.add("MAT1", e, self.web["e_x"], self.web["g_xy"], self.web["nu_xy"], 0.0)
            self.lump(self.part_of(panel), self.centroid(gs), d.rho_cfrp * t * self.area(gs))
        else:
            if d.web_element == "CSHEAR":
                tm.add("CSHEAR", e, e, *gs)
                tm.add("PSHEAR", e, e, t)
            else:  # membrane + bending web
                tm.add("CQUAD4", e, e, *gs)
                tm.add("PSHELL", e, e, t, e, 1.0)
            self.mat1(e, d.e_web, d.nu_web, d.rho_cfrp)
        self.record(panel, "shear", e, self.centroid(gs))
        return e

    def bar(self, ga: int, gb: int, area: float, orient: np.ndarray, panel: str) -> int:
        """Spar cap: CBAR + PBAR + MAT1."""
        d, tm, e = self.d, self.tm, self.eid()
        i1 = area**2 / 12.0 * 0.5
        i2 = area**2 / 12.0 * 2.0
        jj = area**2 / 12.0 * 0.2
        tm.add("CBAR", e, e, ga, gb, float(orient[0]), float(orient[1]), float(orient[2]))
        tm.add("PBAR", e, e, area, i1, i2, jj)
        self.mat1(e, d.e_cap, d.nu_cap, d.rho_cap)
        self._line_element_done(e, ga, gb, area, panel, "bar")
        return e

    def rod(self, ga: int, gb: int, area: float, panel: str) -> int:
        """Stringer or rib cap: CROD + PROD + MAT1."""
        d, tm, e = self.d, self.tm, self.eid()
        tm.add("CROD", e, e, ga, gb)
        tm.add("PROD", e, e, area)
        self.mat1(e, d.e_cap, d.nu_cap, d.rho_cap)
        self._line_element_done(e, ga, gb, area, panel, "rod")
        return e

    def _line_element_done(self, e: int, ga: int, gb: int, area: float, panel: str,
                           kind: str) -> None:
        xyz = self.centroid([ga, gb])
        self.lump(self.part_of(panel), xyz, self.d.rho_cap * area * self.length(ga, gb))
        self.record(panel, kind, e, xyz)

    # ---------------- fin ----------------
    def box_skins(self) -> None:
        """Torsion-box skins (both sides): the damage zone, with each element's width W."""
        d, tm, box = self.d, self.tm, self.box
        tm.comment("---- fin torsion-box skins (damage zone) ----")
        for side, pname in ((1, "fin_box_skin_left"), (-1, "fin_box_skin_right")):
            for j in range(d.n_span):
                t = self.taper(d.t_box_root, d.t_box_tip, self.mid_z(j))
                for i in range(d.n_box):
                    gs = [box[(side, i, j)], box[(side, i + 1, j)],
                          box[(side, i + 1, j + 1)], box[(side, i, j + 1)]]
                    if side < 0:
                        gs = gs[::-1]
                    e = self.shell(gs, t, pname)
                    tm.damage_zone[e] = element_width_x(np.array([tm.grids[g] for g in gs]))

    def le_skin(self) -> None:
        """Leading-edge skin, wrapped round the nose."""
        self.tm.comment("---- fin leading-edge skin ----")
        for side in (1, -1):
            for j in range(self.d.n_span):
                ra, rb = self.le_ring(side, j), self.le_ring(side, j + 1)
                for i in range(len(ra) - 1):
                    gs = [ra[i], ra[i + 1], rb[i + 1], rb[i]]
                    if side > 0:
                        gs = gs[::-1]
                    self.shell(gs, self.d.t_le, "fin_le_skin")

    def spars(self) -> None:
        """Front and rear spar: webs and caps."""
        d, box = self.d, self.box
        y_axis = np.array([0.0, 1.0, 0.0])
        self.tm.comment("---- spar webs (CSHEAR) and caps (CBAR) ----")
        for ib, pname, cname in ((0, "front_spar_web", "front_spar_caps"),
                                 (d.n_box, "rear_spar_web", "rear_spar_caps")):
            for j in range(d.n_span):
                z = self.mid_z(j)
                gs = [box[(1, ib, j)], box[(1, ib, j + 1)], box[(-1, ib, j + 1)],
                      box[(-1, ib, j)]]
                self.shear(gs, self.taper(d.t_web_root, d.t_web_tip, z), pname)
                for side in (1, -1):
                    self.bar(box[(side, ib, j)], box[(side, ib, j + 1)],
                             self.taper(d.cap_area_root, d.cap_area_tip, z), y_axis * side,
                             cname)

    def stringers(self) -> None:
        """Spanwise box stringers, evenly spread between the spars."""
        d, box = self.d, self.box
        self.tm.comment("---- box stringers (CROD) ----")
        st_idx = sorted({round(v) for v in np.linspace(0, d.n_box, d.stringers + 2)[1:-1]})
        for side in (1, -1):
            for i in st_idx:
                for j in range(d.n_span):
                    self.rod(box[(side, i, j)], box[(side, i, j + 1)], d.stringer_area,
                             "fin_stringers")

    def fin_ribs(self) -> None:
        """Fin ribs every ``rib_every`` stations and at the tip: box and LE webs, caps."""
        d, box = self.d, self.box
        self.tm.comment("---- fin ribs: webs (CQUAD4/CTRIA3) and caps (CROD) ----")
        rib_js = sorted(set(range(d.rib_every, d.n_span + 1, d.rib_every)) | {d.n_span})
        for j in rib_js:
            for i in range(d.n_box):
                self.shell([box[(1, i, j)], box[(1, i + 1, j)], box[(-1, i + 1, j)],
                            box[(-1, i, j)]], d.t_rib, "fin_ribs")
                for side in (1, -1):
                    self.rod(box[(side, i, j)], box[(side, i + 1, j)], d.rib_cap_area,
                             "fin_rib_caps")
            up, lo = self.le_ring(1, j), self.le_ring(-1, j)
            for i in range(len(up) - 2):
                self.shell([up[i], up[i + 1], lo[i + 1], lo[i]], d.t_rib, "fin_ribs")
            self.shell([up[-2], up[-1], lo[-2]], d.t_rib, "fin_ribs")

    # ---------------- rudder ----------------
    def rudder_skins(self) -> None:
        """Rudder skins (sandwich: bending ratio ``rudder_bending_ratio``)."""
        d, rg = self.d, self.rg
        self.tm.comment("---- rudder skins, spar, ribs ----")
        for side, pname in ((1, "rudder_skin_left"), (-1, "rudder_skin_right")):
            for j in range(self.j_r0, self.j_r1):
                for i in range(d.n_rudder):
                    gs = [rg(side, i, j), rg(side, i + 1, j),
                          rg(side, i + 1, j + 1), rg(side, i, j + 1)]
                    if side < 0:
                        gs = gs[::-1]
                    self.shell(gs, d.t_rudder, pname, bend=d.rudder_bending_ratio)

    def rudder_spar(self) -> None:
        """Rudder spar at the hinge line: web and caps."""
        d, rg = self.d, self.rg
        y_axis = np.array([0.0, 1.0, 0.0])
        for j in range(self.j_r0, self.j_r1):
            self.shear([rg(1, 0, j), rg(1, 0, j + 1), rg(-1, 0, j + 1), rg(-1, 0, j)],
                       d.t_web_tip, "rudder_spar_web")
            for side in (1, -1):
                self.bar(rg(side, 0, j), rg(side, 0, j + 1), d.rudder_cap_area,
                         y_axis * side, "rudder_spar_caps")

    def rudder_ribs(self) -> None:
        """Rudder ribs every ``rudder_rib_every`` stations and at the rudder tip."""
        d, rg = self.d, self.rg
        rr_js = sorted(set(range(self.j_r0, self.j_r1 + 1, d.rudder_rib_every)) | {self.j_r1})
        for j in rr_js:
            for i in range(d.n_rudder - 1):
                self.shell([rg(1, i, j), rg(1, i + 1, j), rg(-1, i + 1, j), rg(-1, i, j)],
                           d.t_rib, "rudder_ribs")
            n = d.n_rudder
            self.shell([rg(1, n - 1, j), rg(0, n, j), rg(-1, n - 1, j)], d.t_rib,
                       "rudder_ribs")

    # ---------------- fittings and masses ----------------
    def fitting(self, xyz: np.ndarray, deps: Sequence[int]) -> int:
        """Fitting grid carrying the spar section ``deps`` rigidly (RBE2, GN = fitting)."""
        g = self.grid(xyz)
        self.tm.add("RBE2", self.rbe_ids(), g, 123456, *deps)
        return g

    def point_mass(self, g: int, xyz: np.ndarray, mass: float) -> None:
        e = self.conm_ids()
        self.tm.add("CONM2", e, g, 0, mass)
        self.record("lumped_masses", "conm2", e, xyz)

    def conm(self, xyz: np.ndarray, mass: float, support: Sequence[int]) -> None:
        """CONM2 on a new grid averaging ``support`` (RBE3)."""
        g = self.grid(xyz)
        self.tm.add("RBE3", self.rbe_ids(), None, g, 123456, 1.0, 123, *support)
        self.point_mass(g, xyz, mass)

    def free_station(self, j: int) -> int:
        """Nearest rudder station to ``j`` without a fitting (then taken)."""
        for dj in (0, 1, -1, 2, -2, 3, -3):
            if self.j_r0 < j + dj < self.j_r1 and j + dj not in self.used:
                self.used.add(j + dj)
                return j + dj
        raise RuntimeError("no free rudder station for a fitting; refine the mesh")

    def hinges_and_actuators(self) -> None:
        """PBUSHes, hinge CBUSHes and actuator CBUSHes on their fittings (with masses)."""
        d, tm, eid = self.d, self.tm, self.eid
        tm.comment("---- hinges (CBUSH, translation only) and actuator ----")
        pid_hinge = eid()
        tm.add("PBUSH", pid_hinge, "K", d.k_hinge, d.k_hinge, d.k_hinge, 0.0, 0.0, 0.0)
        pid_act = eid()
        tm.add("PBUSH", pid_act, "K", 0.0, d.k_actuator, 0.0, 0.0, 0.0, 0.0)
        for pname, pid in (("hinges", pid_hinge), ("actuator", pid_act)):
            p = tm.panel(pname, "pbush")
            p["elements"].append(pid)  # PBUSH ids: one stiffness card per group
        self.gid.n = 400000
        for j in self.hinge_js:
            hxyz = self.point(d.hinge, self.zs[j], 0)
            gf = self.fitting(hxyz, self.fin_rs(j))
            gr = self.fitting(hxyz, self.rud_spar(j))
            self.used.add(int(j))
            tm.rudder_grids.append(gr)
            tm.add("CBUSH", eid(), pid_hinge, gf, gr, None, None, None, 0)
            self.point_mass(gf, hxyz, d.hinge_fitting_mass)
        for za in d.actuator_z:
            ja = self.free_station(int(np.clip(round(za * d.n_span), self.j_r0 + 1,
                                               self.j_r1 - 1)))
            axyz = self.point(d.hinge, self.zs[ja], 0) - np.array([d.actuator_arm, 0.0, 0.0])
            gaf = self.fitting(axyz, self.fin_rs(ja))
            gar = self.fitting(axyz, self.rud_spar(ja))
            tm.rudder_grids.append(gar)
            tm.add("CBUSH", eid(), pid_act, gaf, gar, None, None, None, 0)
            self.point_mass(gaf, axyz, d.actuator_mass)

    def mass_balance(self) -> None:
        """Rudder mass balance ahead of the hinge line, near the rudder tip."""
        d = self.d
        jb = self.free_station(self.j_r1 - 1)
        bxyz = self.point(d.hinge, self.zs[jb], 0) - np.array([d.balance_arm, 0.0, 0.0])
        g_bal = self.fitting(bxyz, self.rud_spar(jb))
        self.tm.rudder_grids.append(g_bal)
        self.point_mass(g_bal, bxyz, d.balance_mass)

    def masses(self) -> None:
        """Rudder trailing-edge masses, rudder structural mass (tail-gen 2) and the
        systems masses on the spars (each tail-gen 2 station with its fin structure)."""
        d, tm = self.d, self.tm
        fin_add: dict[tuple[int, int], float] = {}
        rud_add: dict[tuple[int, str], float] = {}
        if self.gen2:
            fin_add, rud_add = _lump_structural_mass(tm.lumped, d, self.zs, self.mjs,
                                                     self.te_js, self.x_le, self.chord)
        if d.rudder_te_mass > 0 or self.gen2:  # trailing-edge wedges / static dischargers
            for j in self.te_js:
                g = self.rg(0, d.n_rudder, int(j))
                self.point_mass(g, tm.grids[g],
                                d.rudder_te_mass + rud_add.get((int(j), "te"), 0.0))
        if self.gen2:
            self._rudder_structural_mass(rud_add)
        self._systems_masses(fin_add)

    def _rudder_structural_mass(self, rud_add: dict[tuple[int, str], float]) -> None:
        """tail-gen 2: the rudder structure's CONM2s on the rudder spar (RBE3)."""
        d, rg = self.d, self.rg
        self.tm.comment("---- rudder structural mass (CONM2 via RBE3) ----")
        for j in self.te_js:
            m_sp = rud_add.get((int(j), "spar"), 0.0)
            if m_sp > 0:
                self.conm(self.point(d.hinge, self.zs[j], 0), m_sp,
                          [rg(1, 0, int(j)), rg(-1, 0, int(j)), rg(1, 1, int(j)),
                           rg(-1, 1, int(j))])
                self.tm.rudder_grids.append(self.gid.n)

    def _systems_masses(self, fin_add: dict[tuple[int, int], float]) -> None:
        """Front (LE) and rear systems masses at every mass station (RBE3 on the spar)."""
        d, box = self.d, self.box
        self.tm.comment("---- systems masses on the spars (CONM2 via RBE3) ----")
        for j in self.mjs:
            for k, (ib, mass, xc) in enumerate(((0, d.le_systems_mass, d.le_mass_x),
                                                (d.n_box - 1, d.rear_systems_mass,
                                                 d.rear_mass_x))):
                inner = ib + 1 if ib == 0 else ib - 1
                self.conm(self.point(xc, self.zs[j], 0), mass + fin_add.get((int(j), k), 0.0),
                          [box[(1, ib, j)], box[(-1, ib, j)], box[(1, inner, j)],
                           box[(-1, inner, j)]])

    def build(self) -> TailModel:
        """Every structural card, in deck order; the geometry :func:`aero_cards` needs."""
        self.make_grids()
        self.box_skins()
        self.le_skin()
        self.spars()
        self.stringers()
        self.fin_ribs()
        self.rudder_skins()
        self.rudder_spar()
        self.rudder_ribs()
        self.hinges_and_actuators()
        self.mass_balance()
        self.masses()
        tm = self.tm
        tm._aux = {"j_r0": self.j_r0, "j_r1": self.j_r1, "zs": self.zs, "box": self.box,
                   "le": self.le, "rud": self.rud, "x_le": self.x_le, "chord": self.chord,
                   "hinge_grids": [int(j) for j in self.hinge_js]}
        return tm


def build_tail(design: TailDesign) -> TailModel:
    """Build every card of the tail deck from a (scaled) design."""
    return _TailBuilder(design).build()


def aero_cards(tm: TailModel) -> list[str]:
    """CAERO1/PAERO1, SPLINE1, SET1, AERO, MKAERO1, FLUTTER/FLFACT, EIGRL cards."""
    d = tm.design
    a = tm._aux
    zs, x_le, chord = a["zs"], a["x_le"], a["chord"]
    z0, z1 = float(zs[a["j_r0"]]), float(zs[a["j_r1"]])
    out: list[str] = []

    def c(name: str, *f: object) -> None:
        out.append(card(name, *f))
        tm.counts[name] = tm.counts.get(name, 0) + 1

    c("PAERO1", 1)
    # (name, z_a, z_b, fraction_start, fraction_end)
    panels = [
        ("fin_root", 0.0, z0, 0.0, 1.0),
        ("fin_fixed", z0, z1, 0.0, d.hinge),
        ("fin_tip", z1, d.span, 0.0, 1.0),
        ("rudder_low", z0, 0.5 * (z0 + z1), d.hinge, 1.0),
        ("rudder_up", 0.5 * (z0 + z1), z1, d.hinge, 1.0),
    ]
    box = a["box"]
    le = a["le"]
    rud = a["rud"]
    n_rud = d.n_rudder
    info = []
    for k, (name, za, zb, fa, fb) in enumerate(panels):
        pid = 10000 * (k + 1)
        ca, cb = chord(za), chord(zb)
        nspan = max(2, math.ceil((zb - za) / d.aero_box))
        nchord = max(2, math.ceil((fb - fa) * 0.5 * (ca + cb) / d.aero_box))
        p1 = (x_le(za) + fa * ca, 0.0, za)
        p4 = (x_le(zb) + fa * cb, 0.0, zb)
        c("CAERO1", pid, 1, 0, nspan, nchord, None, None, 1,
          p1[0], p1[1], p1[2], (fb - fa) * ca, p4[0], p4[1], p4[2], (fb - fa) * cb)
        # spline grids: +y skin of the part the panel moves with
        if name.startswith("rudder"):
            gs = sorted({g for (s, i, j), g in rud.items()
                         if s >= 0 and za - 1e-9 <= zs[j] <= zb + 1e-9})
        else:
            zlo, zhi = (za, zb)
            gs = sorted({g for (s, i, j), g in box.items()
                         if s == 1 and zlo - 1e-9 <= zs[j] <= zhi + 1e-9}
                        | {g for (s, i, j), g in le.items()
                           if s >= 0 and zlo - 1e-9 <= zs[j] <= zhi + 1e-9})
            # include the neighbouring row so that thin panels still get a 2-D cloud
            if len({tm.grids[g][2] for g in gs}) < 2:
                raise RuntimeError(f"panel {name}: spline grids on one row only")
        set_id = pid + 1
        c("SET1", set_id, *gs)
        c("SPLINE1", pid + 2, pid, pid, pid + nspan * nchord - 1, set_id, 0.0)
        info.append({"name": name, "caero1": pid, "nspan": nspan, "nchord": nchord,
                     "n_spline_grids": len(gs)})
    del n_rud
    refc = 0.5 * (d.root_chord + d.tip_chord)
    c("AERO", 0, None, refc, d.density, 0, 0)
    ks = list(d.k_table)
    for i in range(0, len(ks), 8):
        c("MKAERO1", d.mach, *([None] * 7), *ks[i:i + 8])
    if isinstance(d, TailDesign2):  # matched point: PKNL along the constant-Mach line
        _, sig, tas = d.matched_list()
        c("FLFACT", 1, *[float(v) for v in sig])
        c("FLFACT", 2, *([d.mach] * sig.size))
        c("FLFACT", 3, *[float(v) for v in tas])
        c("FLUTTER", 30, "PKNL", 1, 2, 3, "L", None, 1.0e-3)
    else:
        c("FLFACT", 1, 1.0)
        c("FLFACT", 2, d.mach)
        c("FLFACT", 3, *[float(v) for v in d.velocities])
        c("FLUTTER", 30, "PK", 1, 2, 3, "L", None, 1.0e-3)
    c("TABDMP1", 40, "G", *([None] * 6), 0.0, d.structural_damping, 1000.0,
      d.structural_damping, "ENDT")
    c("EIGRL", 20, 0.0, None, d.n_modes, None, None, None, "MASS")
    tm._aero_info = info
    return out


def write_deck(tm: TailModel, path: Path) -> str:
    """Write the deck and return its SHA-256."""
    d = tm.design
    aero = aero_cards(tm)
    if isinstance(d, TailDesign2):
        head = [
            f"$ Representative transport-aircraft composite fin and rudder "
            f"({GENERATOR_VERSION_2})",
            "$ Generated by models/tail/generate_tail.py --version 2 -- do not edit by hand.",
            "$ Units: m, kg, s, N. Not any real aircraft's design.",
            f"$ Envelope (EAS): V_C = {d.v_cruise:g} m/s, M_C = {d.mach_cruise:g}; "
            f"V_D = {d.v_dive:g} m/s, M_D = {d.mach:g}.",
            f"$ Matched point: PKNL at M = {d.mach:g}, ISA density varied "
            f"(EAS {0.5 * d.v_dive:g}-{d.v_max_factor * d.v_dive:g} m/s); "
            "velocities are TAS.",
            f"$ Mesh scale = {d.scale:g} (1: full model).",
            "SOL 145",
            "CEND",
            "TITLE = REPRESENTATIVE TRANSPORT FIN AND RUDDER, TAIL-GEN 2",
            "ECHO = NONE",
            "SPC = 1",
            "METHOD = 20",
            "SUBCASE 1",
            f"  LABEL = PKNL MATCHED POINT, MACH {d.mach:g}",
            "  FMETHOD = 30",
            "  SDAMP = 40",
            "BEGIN BULK",
        ]
    else:
        head = [
            f"$ Representative composite vertical tail with rudder ({GENERATOR_VERSION})",
            "$ Generated by models/tail/generate_tail.py -- do not edit by hand.",
            "$ Units: m, kg, s, N. Not any real aircraft's design.",
            f"$ Design dive speed V_D = {d.v_dive:g} m/s (sea level, Mach {d.mach:g}).",
            f"$ Mesh scale = {d.scale:g} (1: full model).",
            "SOL 145",
            "CEND",
            "TITLE = REPRESENTATIVE COMPOSITE VERTICAL TAIL AND RUDDER",
            "ECHO = NONE",
            "SPC = 1",
            "METHOD = 20",
            "SUBCASE 1",
            "  LABEL = PK FLUTTER, SEA LEVEL",
            "  FMETHOD = 30",
            "  SDAMP = 40",
            "BEGIN BULK",
        ]
    lines = [
        *head,
        card("PARAM", "COUPMASS", -1),
        card("PARAM", "LMODES", d.n_flutter_modes),
        "$ ---- grids ----",
    ]
    for g in sorted(tm.grids):
        x, y, z = tm.grids[g]
        lines.append(card("GRID", g, 0, float(x), float(y), float(z)))
    tm.counts["GRID"] = len(tm.grids)
    lines += tm.cards
    lines.append("$ ---- root clamp ----")
    root = sorted(tm.root_grids)
    lines.append(card("SPC1", 1, 123456, *root))
    tm.counts["SPC1"] = 1
    lines.append("$ ---- aerodynamics and flutter ----")
    lines += aero
    lines.append("ENDDATA")
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return hashlib.sha256(text.encode()).hexdigest()


def side_file(tm: TailModel, deck_path: Path, deck_sha: str) -> dict:
    """Content of ``tail_panels.json``."""
    d = tm.design
    out = _side_file_1(tm, deck_path, deck_sha)
    if isinstance(d, TailDesign2):
        out["generator_version"] = GENERATOR_VERSION_2
        eas = d.matched_list()[0]
        out["speed_kind"] = "EAS"
        out["envelope"] = {"v_cruise": d.v_cruise, "mach_cruise": d.mach_cruise,
                           "v_dive": d.v_dive, "mach_dive": d.mach,
                           "description": "V in m/s EAS; narrow-body transport class"}
        out["matched_point"] = {"mach": d.mach, "rho_ref": RHO0, "atmosphere": "ISA",
                                "v_max_eas": float(eas[-1]), "v_min_eas": float(eas[0])}
        out["laminates"] = tm.laminates
        # Both mechanisms of tail-gen 2 involve fin torsion and the rudder; what tells
        # them apart is the fin's first bending mode (participation ~0.9 in the
        # bending-torsion flutter, ~0.15 in the torsion-rudder one).
        out["mechanism_classes"] = {"rule": "first_mode_participation",
                                    "names": ["bending_torsion", "torsion_rudder"],
                                    "threshold": 0.5}
        fin = sum(m for p, _, _, m in tm.lumped if p == "fin")
        rud = sum(m for p, _, _, m in tm.lumped if p == "rudder")
        out["mass_budget"] = {"fin_structure_lumped": round(fin, 3),
                              "rudder_structure_lumped": round(rud, 3),
                              "skin_mass_fraction_in_mat8": d.skin_mass_fraction}
    return out


def _side_file_1(tm: TailModel, deck_path: Path, deck_sha: str) -> dict:
    d = tm.design
    return {
        "generator_version": GENERATOR_VERSION,
        "deck": deck_path.name,
        "deck_sha256": deck_sha,
        "units": {"length": "m", "mass": "kg", "time": "s", "force": "N",
                  "length_unit_m": 1.0},
        "design": {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(d).items()},
        "v_dive": d.v_dive,
        "panels": tm.panels,
        "damage_zone": {"description": "torsion-box skin elements (both sides); W = element "
                                       "width along the aircraft x axis at the centroid [m]",
                        "elements": sorted(tm.damage_zone),
                        "width": [round(tm.damage_zone[e], 6) for e in sorted(tm.damage_zone)]},
        "rudder_grids": sorted(tm.rudder_grids),
        "aero_panels": tm._aero_info,
        "counts": dict(sorted(tm.counts.items())),
    }


#: generator versions selectable with ``--version``
VERSIONS: dict[str, type[TailDesign]] = {"1.1": TailDesign, "2": TailDesign2}

#: integer parameters and their smallest meaningful value
_INT_MIN = {"n_span": 1, "n_box": 1, "n_le": 1, "n_rudder": 1, "rib_every": 1,
            "rudder_rib_every": 1, "stringers": 1, "n_hinges": 2, "n_rudder_te_masses": 0,
            "n_mass_stations": 1, "n_modes": 1, "n_flutter_modes": 1, "n_matched": 5}
#: chord or span fractions in [0, 1]
_FRACTIONS = ("le_mass_x", "rear_mass_x", "rudder_z0", "rudder_z1")


def check_design(design: TailDesign) -> None:
    """Checks every generator version shares (tail-gen 2 adds :meth:`TailDesign2.validate`).

    Raises
    ------
    ValueError
        Naming the first bad parameter and its value: a non-integer or too small
        count, a non-finite number, a thickness, area, modulus, length or stiffness
        that is not > 0, a negative mass or damping, a chord/span fraction outside
        [0, 1] (spars outside the chord, rudder span reversed), a Poisson ratio outside
        its range, a UD ply that is not 4 values, an unknown web element, speeds or
        reduced frequencies that are not increasing.
    """
    _check_counts(design)
    _check_finite(design)
    _check_signs(design)
    _check_layout(design)
    _check_materials(design)
    _check_tables(design)


def _check_counts(design: TailDesign) -> None:
    """Mesh and mode counts: integers, at least their minimum; flutter modes <= modes."""
    for f, lo in _INT_MIN.items():
        v = getattr(design, f, None)
        if v is None:
            continue
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise ValueError(f"{f} = {v!r} must be an integer >= {lo}")
    if design.n_flutter_modes > design.n_modes:
        raise ValueError(f"n_flutter_modes ({design.n_flutter_modes}) must not exceed "
                         f"n_modes ({design.n_modes})")


def _check_finite(design: TailDesign) -> None:
    """Every float parameter (and every float in a tuple one) finite."""
    for f in design.__dataclass_fields__:
        v = getattr(design, f)
        vals = v if isinstance(v, tuple) else (v,)
        for x in vals:
            if isinstance(x, float) and not math.isfinite(x):
                raise ValueError(f"{f} = {v!r} is not finite")


def _check_signs(design: TailDesign) -> None:
    """Thicknesses, areas, moduli, stiffnesses, lengths, speeds > 0; masses, damping >= 0."""
    positive = [f for f in design.__dataclass_fields__
                if f.startswith(("t_", "e_", "cap_area", "k_"))
                or f.endswith(("_area", "_chord"))]
    positive += ["span", "thickness_ratio", "e1", "e2", "g12", "rho_cfrp", "rho_cap",
                 "rudder_bending_ratio", "density", "v_dive", "mach", "aero_box", "scale"]
    for f in positive:
        v = getattr(design, f, None)
        if isinstance(v, (int, float)) and not v > 0:
            raise ValueError(f"{f} = {v!r} must be > 0")
    for f in design.__dataclass_fields__:
        v = getattr(design, f)
        if (f.endswith("_mass") or f in ("structural_damping", "balance_arm")) \
                and isinstance(v, (int, float)) and v < 0:
            raise ValueError(f"{f} = {v!r} must be >= 0")


def _check_layout(design: TailDesign) -> None:
    """Section thickness, spars and hinge inside the chord, span fractions, rudder span."""
    if not design.thickness_ratio < 0.5:
        raise ValueError(f"thickness_ratio = {design.thickness_ratio!r} must be < 0.5")
    if not (0.0 < design.front_spar < design.rear_spar < design.hinge < 1.0):
        raise ValueError(
            f"spars outside the chord: need 0 < front_spar ({design.front_spar:g}) < "
            f"rear_spar ({design.rear_spar:g}) < hinge ({design.hinge:g}) < 1")
    for f in _FRACTIONS:
        v = getattr(design, f)
        if not 0.0 <= v <= 1.0:
            raise ValueError(f"{f} = {v!r} must be a fraction in [0, 1]")
    if not design.rudder_z0 < design.rudder_z1:
        raise ValueError(f"rudder span reversed: rudder_z0 ({design.rudder_z0:g}) must be "
                         f"below rudder_z1 ({design.rudder_z1:g})")
    if not all(0.0 < z < 1.0 for z in design.actuator_z) or not design.actuator_z:
        raise ValueError(f"actuator_z = {design.actuator_z!r}: span fractions in (0, 1)")


def _check_materials(design: TailDesign) -> None:
    """Poisson ratios in range, a known web element, a UD ply of 4 values."""
    for f in ("nu_web", "nu_cap"):
        v = getattr(design, f)
        if not 0.0 <= v < 0.5:
            raise ValueError(f"{f} = {v!r}: an isotropic Poisson ratio must be in [0, 0.5)")
    if not 0.0 <= design.nu12 < math.sqrt(design.e1 / design.e2):
        raise ValueError(f"nu12 = {design.nu12!r} must be in [0, sqrt(e1/e2))")
    if design.web_element not in ("CQUAD4", "CSHEAR"):
        raise ValueError(f"web_element = {design.web_element!r} must be CQUAD4 or CSHEAR")
    ply = getattr(design, "ply", None)
    if ply is not None and len(ply) != 4:
        raise ValueError(f"ply = {ply!r} must be the 4 values E1, E2, NU12, G12 [Pa]")


def _check_tables(design: TailDesign) -> None:
    """Flutter velocities (> 0) and reduced frequencies (>= 0) increasing."""
    for f, lo in (("velocities", 0.0), ("k_table", -1.0)):
        v = np.asarray(getattr(design, f), dtype=float)
        if v.size == 0 or v.min() < lo or (f == "velocities" and v.min() <= 0) \
                or np.any(np.diff(v) <= 0):
            raise ValueError(f"{f} = {getattr(design, f)!r} must be increasing and "
                             f"{'> 0' if f == 'velocities' else '>= 0'}")


def make_design(version: str = "1.1", overrides: dict | None = None,
                scale: float = 1.0) -> TailDesign:
    """Design of generator ``version`` with ``overrides`` (validated for tail-gen 2).

    Raises
    ------
    ValueError
        Unknown version or parameter, unphysical value (the message names it).
    """
    if version not in VERSIONS:
        raise ValueError(f"unknown generator version {version!r}; valid: {sorted(VERSIONS)}")
    cls = VERSIONS[version]
    names = set(cls.__dataclass_fields__)
    bad = sorted(set(overrides or {}) - names)
    if bad:
        raise ValueError(f"unknown design parameter {bad[0]!r} for tail-gen {version}")
    design = cls(**{**(overrides or {}), "scale": scale})
    check_design(design)
    if isinstance(design, TailDesign2):
        design.validate()
    return design


def generate(out_dir: Path, scale: float = 1.0, name: str = "tail",
             overrides: dict | None = None, version: str = "1.1") -> tuple[Path, Path]:
    """Generate ``<name>.bdf`` and ``<name>_panels.json`` in ``out_dir``."""
    design = make_design(version, overrides, scale)
    tm = build_tail(design)
    out_dir.mkdir(parents=True, exist_ok=True)
    deck = out_dir / f"{name}.bdf"
    sha = write_deck(tm, deck)
    side = out_dir / f"{name}_panels.json"
    doc = side_file(tm, deck, sha)
    if isinstance(design, TailDesign2):  # the named damage zones (issue 23), last key
        doc["damage_zones"] = _damage_zones(deck, doc)
    side.write_text(json.dumps(doc, indent=1) + "\n")
    return deck, side


def _damage_zones(deck: Path, side: dict) -> dict:
    """``damage_zones`` of a tail-gen 2 side file (``damage_zones.py`` beside this file,
    on the deck as the package reads it)."""
    import importlib.util

    src = Path(__file__).resolve().parents[2] / "src"
    if str(src) not in sys.path:
        sys.path.insert(0, str(src))
    from flutterrisk.io.nastran import read_deck

    spec = importlib.util.spec_from_file_location(
        "_tail_damage_zones", Path(__file__).with_name("damage_zones.py"))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return dict(mod.zones(read_deck(deck), side))


def main(argv: Iterable[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out-dir", type=Path, default=Path(__file__).resolve().parent)
    ap.add_argument("--scale", type=float, default=1.0,
                    help="mesh-division multiplier (0.5: coarse model for fast tests)")
    ap.add_argument("--name", default=None,
                    help="file stem (default: tail for 1.1, tail2 for 2)")
    ap.add_argument("--version", default="1.1", choices=sorted(VERSIONS),
                    help="generator version: 1.1 (the shipped tail.bdf) or 2 (tail2.bdf)")
    ap.add_argument("--set", action="append", default=[], metavar="PARAM=VALUE",
                    help="override a TailDesign parameter, e.g. --set k_actuator=3e7")
    args = ap.parse_args(list(argv) if argv is not None else None)
    if args.scale <= 0:
        ap.error("--scale must be > 0")
    over: dict = {}
    cls = VERSIONS[args.version]
    names = {f for f in cls.__dataclass_fields__}
    for s in args.set:
        k, _, v = s.partition("=")
        if k not in names:
            ap.error(f"unknown design parameter {k!r} for tail-gen {args.version}")
        cur = getattr(cls(), k)
        try:
            if isinstance(cur, str):
                over[k] = v
            elif isinstance(cur, tuple):
                over[k] = tuple(float(x) for x in v.split(","))
            elif isinstance(cur, int):
                x = float(v)
                if not x.is_integer():
                    ap.error(f"--set {k}: {v!r} is not an integer")
                over[k] = int(x)
            else:
                over[k] = type(cur)(float(v))
        except (ValueError, OverflowError):
            ap.error(f"--set {k}: cannot read {v!r}")
    name = args.name or ("tail" if args.version == "1.1" else "tail2")
    try:
        deck, side = generate(args.out_dir, args.scale, name, over, args.version)
    except ValueError as exc:
        ap.error(str(exc))
    info = json.loads(side.read_text())
    print(f"wrote {deck} and {side}")
    print(", ".join(f"{k} {v}" for k, v in info["counts"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
