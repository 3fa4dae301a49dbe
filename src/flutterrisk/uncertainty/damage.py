"""Damage of composite skin elements and its repair (METHOD.md sec. 7).

Residual stiffness by the rule of mixtures over the element width ``W`` (taken along
the aircraft's longitudinal axis at the element centroid) for a circular damage of
diameter ``W_D`` normal to the load [E12]::

    k_T = (W - W_D)/W k_T(undamaged) + W_D/W k_T(damaged)
    k_C = (W - W_D)/W k_C(undamaged) + W_D/W k_C(damaged)

The damaged material keeps the fractions ``tension_fraction`` and
``compression_fraction`` of its stiffness: 0 and 0 for a hole; for a delamination
(our assumption, METHOD.md only says "a reduced fraction, compression mostly") 0.9 in
tension and 0.4 in compression.

Linear flutter sees one stiffness per element; the element's membrane and bending
stiffness (its MAT8 ``E1``, ``E2``, ``G12``) are multiplied by the mean of the two
ratios, ``(k_T/k_T0 + k_C/k_C0) / 2`` (an oscillating skin spends half of each cycle
in tension and half in compression). A repair restores the fraction
``restored_fraction`` of the lost stiffness, ``f_rep = f + r (1 - f)``, and adds the
mass ``added_mass`` (applied as non-structural mass per unit area of the element).

One residual stiffness per damage type
--------------------------------------
The mean of the two ratios is linear in ``W_D/W``:
``(k_T/k_T0 + k_C/k_C0) / 2 = 1 - W_D/W (1 - k_d)`` with
``k_d = (tension_fraction + compression_fraction) / 2``. :data:`RESIDUAL_STIFFNESS`
holds that one value per type (hole 0, delamination 0.65); the life model's damage
types (:func:`flutterrisk.life.model.default_damage_types`) read the same dictionary,
so the virtual tests and the life model damage a skin by the same amount.

Damage zones
------------
A side file names its damage zones (``"damage_zones": {name: {"description",
"elements"}}``; :func:`read_damage_zones`); the old single ``"damage_zone"`` reads as
one zone ``fin_box_skins``. Element widths ``W`` (along the aircraft x axis at the
centroid, :func:`element_width_x`) and areas come from the deck's mesh. A
:class:`ZonedDamageModel` draws 1 to 5 damages over the zones (zone by area or equally,
element by area inside the zone); repairs there are a restored stiffness fraction plus
a mass, exactly as a life-model repair.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.errors import InputError

__all__ = [
    "DAMAGE_FRACTIONS",
    "LEGACY_ZONE",
    "RESIDUAL_STIFFNESS",
    "STIFFNESS_FLOOR",
    "ZONED_KEYS",
    "ZONED_SLOT_FEATURES",
    "ZONE_ELEMENT_TYPES",
    "Damage",
    "DamageKind",
    "DamageModel",
    "DamageZone",
    "ZonedDamageModel",
    "damage_features",
    "element_width_x",
    "parse_damage_option",
    "polygon_area",
    "read_damage_zones",
    "residual_stiffness",
]

DamageKind = Literal["hole", "delamination"]

#: residual (tension, compression) stiffness fractions of the damaged material
DAMAGE_FRACTIONS: dict[str, tuple[float, float]] = {
    "hole": (0.0, 0.0),
    "delamination": (0.9, 0.4),
}

#: one residual stiffness ``k_damaged/k`` per damage type (the mean of the tension and
#: compression fractions: what linear flutter sees), shared with the life model
RESIDUAL_STIFFNESS: dict[str, float] = {k: 0.5 * (t + c) for k, (t, c) in
                                        DAMAGE_FRACTIONS.items()}
#: least stiffness factor of a damaged element (a hole as wide as its element)
STIFFNESS_FLOOR = 0.01
#: zone name the old single ``damage_zone`` of a side file reads as
LEGACY_ZONE = "fin_box_skins"


def residual_stiffness(width: float, size: float, damaged_fraction: float) -> float:
    """[E12]: ``k / k_undamaged = (W - W_D)/W + W_D/W * damaged_fraction``.

    Parameters
    ----------
    width : float
        Element width ``W`` along the load direction [deck length], > 0.
    size : float
        Damage cross-section ``W_D`` [deck length], 0 <= W_D <= W.
    damaged_fraction : float
        Stiffness fraction kept by the damaged material, in [0, 1].

    Returns
    -------
    float
        The residual stiffness ratio ``k / k_undamaged``, in [0, 1].

    Raises
    ------
    InputError
        ``W <= 0``, ``W_D`` negative or above ``W``, or a fraction outside [0, 1].
    """
    if not np.isfinite(width) or width <= 0:
        raise InputError(f"element width W must be > 0, got {width!r}")
    if not np.isfinite(size) or size < 0:
        raise InputError(f"damage size must be >= 0, got {size!r}")
    if size > width:
        raise InputError(f"damage size {size:.6g} is wider than the element (W = {width:.6g})")
    if not (0.0 <= damaged_fraction <= 1.0):
        raise InputError(f"damaged_fraction must be in [0, 1], got {damaged_fraction!r}")
    return (width - size) / width + size / width * damaged_fraction


@dataclass(frozen=True)
class Damage:
    """One damage (possibly repaired) at the centre of one skin element.

    Parameters
    ----------
    element : int
        Element id.
    size : float
        Damage diameter ``W_D`` [deck length] (>= 0, <= ``width``).
    kind : {"hole", "delamination"}
    width : float
        Element width ``W`` along x at the centroid [deck length].
    repaired : bool
    restored_fraction : float
        Fraction of the lost stiffness restored by the repair, in [0, 1].
    added_mass : float
        Mass added by the repair [deck mass], >= 0.
    zone : str
        Damage-zone name ("" when drawn by the single-zone :class:`DamageModel`).
    """

    element: int
    size: float
    kind: DamageKind
    width: float
    repaired: bool = False
    restored_fraction: float = 1.0
    added_mass: float = 0.0
    zone: str = ""

    def __post_init__(self) -> None:
        if self.kind not in DAMAGE_FRACTIONS:
            raise InputError(
                f"damage type must be one of {sorted(DAMAGE_FRACTIONS)}, got {self.kind!r}"
            )
        if not (0.0 <= self.restored_fraction <= 1.0):
            raise InputError(f"restored_fraction must be in [0, 1], got {self.restored_fraction!r}")
        if not np.isfinite(self.added_mass) or self.added_mass < 0:
            raise InputError(f"added_mass must be >= 0, got {self.added_mass!r}")
        if not np.isfinite(self.size) or self.size < 0:
            raise InputError(f"damage size must be >= 0, got {self.size!r}")
        if self.size > self.width:
            raise InputError(
                f"damage size {self.size:.6g} is wider than element {self.element} "
                f"(W = {self.width:.6g} along x at its centroid)"
            )

    @property
    def tension_ratio(self) -> float:
        """``k_T / k_T(undamaged)`` by [E12]."""
        return residual_stiffness(self.width, self.size, DAMAGE_FRACTIONS[self.kind][0])

    @property
    def compression_ratio(self) -> float:
        """``k_C / k_C(undamaged)`` by [E12]."""
        return residual_stiffness(self.width, self.size, DAMAGE_FRACTIONS[self.kind][1])

    @property
    def stiffness_factor(self) -> float:
        """Multiplier on the element's stiffness moduli (after repair, if repaired).

        At least :data:`STIFFNESS_FLOOR` before repair: a hole as wide as its element
        ([E12] gives 0) keeps 1 % of the moduli, so the element matrices stay regular
        (a zero modulus is refused by the material cards); the element then carries
        next to nothing, as a removed element would.
        """
        f = max(0.5 * (self.tension_ratio + self.compression_ratio), STIFFNESS_FLOOR)
        if self.repaired:
            f = f + self.restored_fraction * (1.0 - f)
        return f

    @property
    def mass_added(self) -> float:
        """Mass added to the element [deck mass] (0 unless repaired)."""
        return self.added_mass if self.repaired else 0.0


@dataclass(frozen=True)
class DamageModel:
    """Random damage: element uniform over the damage zone, size, type, repair.

    Parameters
    ----------
    elements : sequence of int
        Damage-zone (torsion-box skin) element ids.
    widths : sequence of float
        Their widths ``W`` along x at the centroid [deck length].
    size : float or (float, float)
        Fixed damage size, or the (low, high) bounds of a uniform size [deck length].
    kinds : sequence of str
        Damage types to draw from.
    kind_probabilities : sequence of float, optional
        Probabilities of ``kinds`` (equal if omitted).
    repair_probability : float
        Probability that the damage has been repaired.
    restored_fraction, added_mass : float
        Repair data (see :class:`Damage`).
    """

    elements: tuple[int, ...]
    widths: tuple[float, ...]
    size: float | tuple[float, float]
    kinds: tuple[str, ...] = ("hole", "delamination")
    kind_probabilities: tuple[float, ...] | None = None
    repair_probability: float = 0.0
    restored_fraction: float = 0.9
    added_mass: float = 0.0

    def __post_init__(self) -> None:
        el = tuple(int(e) for e in self.elements)
        w = tuple(float(x) for x in self.widths)
        if not el:
            raise InputError("damage zone has no elements")
        if len(w) != len(el):
            raise InputError(f"widths has {len(w)} values for {len(el)} damage-zone elements")
        if any(not np.isfinite(x) or x <= 0 for x in w):
            raise InputError("damage-zone element widths must be > 0")
        lo, hi = self.size_bounds
        if not (np.isfinite(lo) and np.isfinite(hi)) or lo < 0 or hi < lo:
            raise InputError(f"damage size must be >= 0 (low <= high), got {self.size!r}")
        if hi > min(w):
            i = int(np.argmin(w))
            raise InputError(
                f"damage size {hi:.6g} is wider than damage-zone element {el[i]} "
                f"(W = {w[i]:.6g}); the rule of mixtures [E12] needs W_D <= W"
            )
        for k in self.kinds:
            if k not in DAMAGE_FRACTIONS:
                raise InputError(f"damage type must be one of {sorted(DAMAGE_FRACTIONS)}, "
                                 f"got {k!r}")
        if self.kind_probabilities is not None:
            p = np.asarray(self.kind_probabilities, dtype=float)
            if p.shape != (len(self.kinds),) or np.any(p < 0) or not np.isclose(p.sum(), 1.0):
                raise InputError(f"kind_probabilities must be {len(self.kinds)} values >= 0 "
                                 f"summing to 1, got {self.kind_probabilities!r}")
        if not (0.0 <= self.repair_probability <= 1.0):
            raise InputError(f"repair_probability must be in [0, 1], got "
                             f"{self.repair_probability!r}")
        if not (0.0 <= self.restored_fraction <= 1.0):
            raise InputError(f"restored_fraction (repair) must be in [0, 1], got "
                             f"{self.restored_fraction!r}")
        if not (np.isfinite(self.added_mass) and self.added_mass >= 0.0):
            raise InputError(f"added_mass (repair) must be >= 0, got {self.added_mass!r}")
        object.__setattr__(self, "elements", el)
        object.__setattr__(self, "widths", w)

    @property
    def size_bounds(self) -> tuple[float, float]:
        """(low, high) of the size distribution."""
        if isinstance(self.size, int | float | np.floating | np.integer):
            return float(self.size), float(self.size)
        try:
            lo, hi = self.size
            return float(lo), float(hi)
        except (TypeError, ValueError):
            raise InputError(f"damage size must be a number or (low, high), got "
                             f"{self.size!r}") from None

    def sample(self, rng: np.random.Generator) -> Damage:
        """Draw one damage: element (uniform), size, type, repaired or not."""
        i = int(rng.integers(len(self.elements)))
        lo, hi = self.size_bounds
        size = float(rng.uniform(lo, hi)) if hi > lo else lo
        kind = self.kinds[int(rng.choice(len(self.kinds), p=self.kind_probabilities))]
        repaired = bool(rng.random() < self.repair_probability)
        return Damage(self.elements[i], size, kind, self.widths[i], repaired,  # type: ignore[arg-type]
                      self.restored_fraction, self.added_mass)


_NUM = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
#: keys that make the option a zoned damage model (:class:`ZonedDamageModel`)
ZONED_KEYS = ("zones", "count", "repair_probability", "weights")


def _option_range(option: str, key: str, val: str, what: str, unit: str = ""
                  ) -> tuple[float, float] | float:
    """``A`` or ``A-B`` (numbers >= 0), optionally followed by ``unit`` letters."""
    m = re.fullmatch(rf"({_NUM})(?:\s*-\s*({_NUM}))?\s*{unit}", val)
    if not m:
        raise InputError(f"{option}: cannot read {key}={val!r} ({what})")
    a = float(m.group(1))
    if m.group(2) is None:
        return a
    b = float(m.group(2))
    if b < a:
        raise InputError(f"{option}: {key}={val!r}: the range's low end is above its high end")
    return (a, b)


_TO_M = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}


def _key_size(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``size=A[-B][mm|cm|m|in]`` (a bare number in the deck's length unit)."""
    if val.startswith("-"):
        raise InputError(f"{option}: negative damage size {val!r}")
    m = re.fullmatch(rf"({_NUM}(?:\s*-\s*{_NUM})?)\s*(mm|cm|m|in)?", val.lower())
    if not m:
        raise InputError(f"{option}: cannot read size {val!r} (e.g. size=150mm)")
    v = _option_range(option, "size", m.group(1), "e.g. size=150mm")
    f = _TO_M[m.group(2)] / unit_m if m.group(2) else 1.0
    if isinstance(v, tuple):
        out["size"] = (v[0] * f, v[1] * f)
        ranged.append("size")
    else:
        out["size"] = v * f


def _key_type(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``type=hole|delamination|...`` (one of :data:`DAMAGE_FRACTIONS`)."""
    if val.lower() not in DAMAGE_FRACTIONS:
        raise InputError(f"{option}: type must be one of {sorted(DAMAGE_FRACTIONS)}, "
                         f"got {val!r}")
    out["kinds"] = (val.lower(),)


def _key_repair(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``repair=F`` or ``A-B``: restored stiffness fraction in [0, 1] (repaired always,
    unless ``p_repair`` says otherwise)."""
    out.setdefault("repair_probability", 1.0)
    r = _option_range(option, "repair", val, "restored stiffness fraction in "
                      "[0, 1], e.g. repair=0.9")
    if max(np.atleast_1d(r)) > 1.0:
        raise InputError(f"{option}: repair={val!r}: a restored fraction is at most 1")
    out["restored_fraction"] = r
    if isinstance(r, tuple):
        ranged.append("repair")


def _key_p_repair(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``p_repair=P``: probability that a damage is repaired (makes the option zoned)."""
    p = _option_float(option, "p_repair", val, "probability in [0, 1]")
    if not 0.0 <= p <= 1.0:
        raise InputError(f"{option}: p_repair must be in [0, 1], got {val!r}")
    out["repair_probability"] = p
    out["_zoned"] = True


def _key_mass(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``mass=A[-B]``: added mass of a repair [deck mass]."""
    mm = _option_range(option, "mass", val, "added mass >= 0 [deck mass]")
    out["added_mass"] = mm
    if isinstance(mm, tuple):
        ranged.append("mass")


def _key_count(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``count=N`` or ``A-B``: damages per variant, whole numbers in 1..5."""
    c = _option_range(option, "count", val, "whole number of damages 1..5, or A-B")
    lo, hi = (c, c) if not isinstance(c, tuple) else c
    if lo != int(lo) or hi != int(hi) or lo < 1 or hi > 5:
        raise InputError(f"{option}: count must be whole numbers in 1..5, got {val!r}")
    out["count"] = (int(lo), int(hi))


def _key_weights(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``weights=area|equal``: zone probabilities."""
    if val.lower() not in ("area", "equal"):
        raise InputError(f"{option}: weights must be area or equal, got {val!r}")
    out["weights"] = val.lower()


def _key_zone(option: str, val: str, out: dict, ranged: list[str], unit_m: float) -> None:
    """``zone=F`` (lowest fraction of the fin box skins' height) or
    ``zone=NAME[+NAME...]`` / ``zone=all`` (named damage zones)."""
    try:
        z = float(val)
    except ValueError:
        names = tuple(n.strip() for n in val.split("+") if n.strip())
        if not names:
            raise InputError(f"{option}: zone needs a name, all, or a fraction "
                             f"in (0, 1]") from None
        out["zones"] = "all" if names == ("all",) else names
        return
    if not (0.0 < z <= 1.0):
        raise InputError(f"{option}: zone must be a fraction in (0, 1], got {val!r}")
    out["zone"] = z


# --damage key -> handler (option, value, result, ranged keys, deck length unit [m])
_DAMAGE_KEYS: dict[str, Callable[[str, str, dict, list[str], float], None]] = {
    "size": _key_size, "type": _key_type, "repair": _key_repair, "p_repair": _key_p_repair,
    "mass": _key_mass, "count": _key_count, "weights": _key_weights, "zone": _key_zone,
}


def _finish_zoned(option: str, out: dict, ranged: list[str]) -> None:
    """Mark the result zoned when a zoned key (zones, count, weights, p_repair) or a
    repair/mass range was given; zones then default to all."""
    zoned = bool(out.pop("_zoned", False)) or any(k in out for k in ("zones", "count",
                                                                       "weights")) \
        or any(k in ranged for k in ("repair", "mass"))
    if zoned:
        if "zone" in out:
            raise InputError(f"{option}: zone=FRACTION (the fin root) is for a single damage "
                             "on the fin box skins; name zones instead (zone=NAME)")
        out.setdefault("zones", "all")
        out["zoned"] = True


def parse_damage_option(
text: str, length_unit_m: float = 1.0,
                        option: str = "--damage") -> dict | None:
    """Parse the CLI ``--damage`` value.

    ``none`` -> None; ``random`` -> random size (uniform 25-200 mm), type and element;
    ``size=150mm[,type=hole|delamination][,repair=0.9][,mass=0.2]`` -> fixed size
    (units mm, cm, m or in; a bare number is in the deck's length unit), type random
    unless given, repaired with the restored fraction ``repair`` and added mass
    ``mass`` [deck mass] when given; ``zone=0.333`` restricts the damage to the
    damage-zone elements in the lowest third of the zone's height (``z`` of the
    centroids; the root of a fin), applied by the caller (key ``zone`` in the result).
    These place one damage on the fin box skins (the old single ``damage_zone``, or
    the ``fin_box_skins`` zone of ``damage_zones``).

    Zoned damage (:class:`ZonedDamageModel`, the side file's ``damage_zones``):
    ``zone=NAME[+NAME...]`` or ``zone=all``, ``count=N`` or ``count=A-B`` (1 to 5
    damages per variant), ``p_repair=P`` (probability that a damage is repaired),
    ``weights=area|equal`` (zone probabilities, default area); sizes, ``repair`` and
    ``mass`` then also take ranges ``A-B`` (uniform), e.g.
    ``zone=all,size=10-400mm,p_repair=0.3,repair=0.5-1,mass=0.1-1,weights=equal``.
    Any of these keys makes the option zoned (zones default to all); the result then
    has ``zoned = True``.

    Parameters
    ----------
    text : str
        The option's value.
    length_unit_m : float
        The deck's length unit [m] (a bare size is in it).
    option : str
        How error messages name the option (``--damage``, or a job config key).

    Returns
    -------
    dict or None
        Keyword arguments for :class:`DamageModel` (without the zone) or, with
        ``zoned = True``, for :class:`ZonedDamageModel` (``zones`` a tuple of names or
        ``"all"``, resolved by the caller).
    """
    s = text.strip().lower()
    if s == "none":
        return None
    if s == "random":
        return {"size": (0.025 / length_unit_m, 0.200 / length_unit_m)}
    out: dict = {}
    ranged: list[str] = []
    for part in text.strip().split(","):
        key, eq, val = part.partition("=")
        key = key.strip().lower()
        val = val.strip()
        if not eq:
            raise InputError(f"{option}: expected none, random or key=value pairs "
                             f"(size=150mm[,type=hole|delamination][,repair=F][,mass=KG]"
                             f"[,zone=F|NAME][,count=N][,p_repair=P]), got {part!r} in "
                             f"{text!r}")
        handler = _DAMAGE_KEYS.get(key)
        if handler is None:
            raise InputError(f"{option}: unknown key {key!r} (size, type, repair, mass, "
                             "zone, count, p_repair, weights)")
        handler(option, val, out, ranged, length_unit_m)
    if "size" not in out:
        raise InputError(f"{option}: {text!r} gives no size (e.g. size=150mm)")
    _finish_zoned(option, out, ranged)
    return out


def damage_features(damage: Damage | None,
                    centroid: Sequence[float] | np.ndarray | None = None) -> dict[str, float]:
    """Named damage features for the run store (NaN-free: zeros when undamaged).

    Parameters
    ----------
    damage : Damage or None
        The run's damage; None for an undamaged run.
    centroid : sequence of float, optional
        The damaged element's centroid [deck length]; default the origin.

    Returns
    -------
    dict
        ``damage.present``, ``.size`` [deck length], ``.hole`` (1 hole, 0
        delamination), ``.x``, ``.y``, ``.z`` [deck length], ``.stiffness_factor``,
        ``.repaired``, ``.added_mass`` [deck mass] and ``.element`` (the ID), as
        floats; an undamaged run has all 0 but ``stiffness_factor`` 1.
    """
    if damage is None:
        return {"damage.present": 0.0, "damage.size": 0.0, "damage.hole": 0.0,
                "damage.x": 0.0, "damage.y": 0.0, "damage.z": 0.0,
                "damage.stiffness_factor": 1.0, "damage.repaired": 0.0,
                "damage.added_mass": 0.0, "damage.element": 0.0}
    c = [0.0, 0.0, 0.0] if centroid is None else [float(v) for v in centroid]
    return {"damage.present": 1.0, "damage.size": damage.size,
            "damage.hole": 1.0 if damage.kind == "hole" else 0.0,
            "damage.x": c[0], "damage.y": c[1], "damage.z": c[2],
            "damage.stiffness_factor": damage.stiffness_factor,
            "damage.repaired": float(damage.repaired),
            "damage.added_mass": damage.mass_added, "damage.element": float(damage.element)}


def _option_float(option: str, key: str, val: str, what: str) -> float:
    """A finite number of the damage option's ``key`` (InputError naming it)."""
    try:
        x = float(val)
    except ValueError:
        x = float("nan")
    if not np.isfinite(x):
        raise InputError(f"{option}: cannot read {key}={val!r} ({what})")
    return x


# ----------------------------------------------------------------------------- zones
#: deck element types a damage zone may hold (skins, ribs and shear webs)
ZONE_ELEMENT_TYPES = ("CQUAD4", "CTRIA3", "CSHEAR")
#: per-damage feature suffixes of a zoned damage model's run store (slot ``k``:
#: ``damage{k}.<suffix>``; ``zone`` is the zone's 1-based index, 0 for an empty slot)
ZONED_SLOT_FEATURES = ("zone", "size", "q", "hole", "x", "y", "z", "stiffness_factor",
                       "repaired", "added_mass", "element")


def element_width_x(xyz: ArrayLike) -> float:
    """Width of a planar-ish polygon along the aircraft x axis through its centroid.

    The x direction is projected onto the element's mean plane; the width is the length
    of the polygon's chord on the line through the centroid in that direction (the
    algorithm of ``models/tail/generate_tail.py``, which wrote the old ``damage_zone``
    widths; tests/uncertainty/test_damage_zones.py checks both agree).

    Parameters
    ----------
    xyz : (3, 3) or (4, 3) array
        Corner coordinates [deck length].

    Returns
    -------
    float
        The width [deck length].

    Raises
    ------
    InputError
        Not 3 or 4 corners in 3-D, a degenerate element, an element plane normal to x,
        or a polygon that does not cross its centroid line.
    """
    p = np.asarray(xyz, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] not in (3, 4):
        raise InputError(f"element corners must be 3 or 4 points in 3-D, got shape {p.shape}")
    c = p.mean(axis=0)
    n = (np.cross(p[1] - p[0], p[2] - p[0]) if len(p) == 3
         else np.cross(p[2] - p[0], p[3] - p[1]))
    nn = float(np.linalg.norm(n))
    if nn == 0.0:
        raise InputError("degenerate element (zero area)")
    n = n / nn
    ex = np.array([1.0, 0.0, 0.0])
    d = ex - n * (n @ ex)
    if float(np.linalg.norm(d)) < 1e-6:
        raise InputError("element plane is normal to the x axis: no width along x")
    d /= np.linalg.norm(d)
    e2 = np.cross(n, d)
    q = (p - c) @ np.column_stack([d, e2])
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
        raise InputError("polygon does not cross its own centroid line")
    return float(max(ts) - min(ts))


def polygon_area(xyz: ArrayLike) -> float:
    """Area of a triangle or a (planar-ish) quadrilateral [deck length^2].

    Parameters
    ----------
    xyz : (3, 3) or (4, 3) array
        Corner coordinates [deck length]; a quadrilateral's area is half the norm of
        its diagonals' cross product.

    Returns
    -------
    float
        The area [deck length^2].
    """
    p = np.asarray(xyz, dtype=float)
    if len(p) == 3:
        return 0.5 * float(np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0])))
    return 0.5 * float(np.linalg.norm(np.cross(p[2] - p[0], p[3] - p[1])))


@dataclass(frozen=True)
class DamageZone:
    """One named damage zone: its elements, their widths, areas and centroids.

    Parameters
    ----------
    name, description : str
    elements : tuple of int
        Element ids (CQUAD4, CTRIA3 or CSHEAR).
    widths : tuple of float
        Element widths ``W`` along x at the centroid [deck length].
    areas : tuple of float
        Element areas [deck length^2].
    centroids : tuple of (float, float, float)
        Element centroids [deck length].
    """

    name: str
    description: str
    elements: tuple[int, ...]
    widths: tuple[float, ...]
    areas: tuple[float, ...]
    centroids: tuple[tuple[float, float, float], ...]

    def __post_init__(self) -> None:
        n = len(self.elements)
        if n == 0:
            raise InputError(f"damage zone {self.name!r} has no elements")
        if not (len(self.widths) == len(self.areas) == len(self.centroids) == n):
            raise InputError(f"damage zone {self.name!r}: widths, areas and centroids need "
                             f"one value per element ({n})")
        if any(not np.isfinite(w) or w <= 0 for w in self.widths):
            raise InputError(f"damage zone {self.name!r}: element widths must be > 0")
        if any(not np.isfinite(a) or a <= 0 for a in self.areas):
            raise InputError(f"damage zone {self.name!r}: element areas must be > 0")

    @property
    def area(self) -> float:
        """Zone area [deck length^2]."""
        return float(np.sum(self.areas))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no per-element lists)."""
        w = np.asarray(self.widths)
        return {"name": self.name, "description": self.description,
                "n_elements": len(self.elements), "area": self.area,
                "width_min": float(w.min()), "width_max": float(w.max())}


def _element_table(deck: Any) -> dict[int, tuple[str, Any]]:
    out: dict[int, tuple[str, Any]] = {}
    for name, table in deck.elements.items():
        for eid, el in table.items():
            out[int(eid)] = (str(name), el)
    return out


def read_damage_zones(side: dict, deck: Any) -> dict[str, DamageZone]:
    """The damage zones of a side file, geometry from the deck's mesh.

    ``"damage_zones": {name: {"description": str, "elements": [EID, ...]}}``; the old
    ``"damage_zone": {"description", "elements"[, "width"]}`` reads as one zone named
    :data:`LEGACY_ZONE` (``damage_zones`` wins when both are present). Widths ``W`` are
    computed from the mesh (:func:`element_width_x`), areas and centroids too.

    Parameters
    ----------
    side : dict
        The side file's content.
    deck : NastranDeck
        The deck (``elements`` tables and ``grids``).

    Returns
    -------
    dict of str to DamageZone
        In the side file's order.
    """
    spec = side.get("damage_zones")
    if spec is None:
        old = side.get("damage_zone")
        if not old:
            raise InputError("the side file lists no damage zones (damage_zones, or the "
                             "old damage_zone)")
        spec = {LEGACY_ZONE: old}
    if not isinstance(spec, dict) or not spec:
        raise InputError("side file: damage_zones must be a non-empty mapping of zone "
                         "name to {description, elements}")
    table = _element_table(deck)
    out: dict[str, DamageZone] = {}
    for name, z in spec.items():
        if not isinstance(z, dict) or "elements" not in z:
            raise InputError(f"side file: damage zone {name!r} needs an elements list")
        els = [int(e) for e in z["elements"]]
        if len(set(els)) != len(els):
            raise InputError(f"side file: damage zone {name!r} lists an element twice")
        w, a, c = [], [], []
        for e in els:
            if e not in table:
                raise InputError(f"side file: damage zone {name!r}: element {e} is not in "
                                 "the deck")
            kind, el = table[e]
            if kind not in ZONE_ELEMENT_TYPES:
                raise InputError(f"side file: damage zone {name!r}: element {e} is a {kind} "
                                 f"(zones hold {', '.join(ZONE_ELEMENT_TYPES)})")
            xyz = np.array([deck.grids[g].xyz for g in el.nids], dtype=float)
            try:
                w.append(element_width_x(xyz))
            except InputError as exc:
                raise InputError(f"damage zone {name!r}, element {e}: {exc}") from None
            a.append(polygon_area(xyz))
            c.append(tuple(float(v) for v in xyz.mean(axis=0)))
        out[str(name)] = DamageZone(str(name), str(z.get("description", "")), tuple(els),
                                    tuple(w), tuple(a), tuple(c))  # type: ignore[arg-type]
    return out


def _bounds(name: str, v: float | tuple[float, float], lo_ok: float,
            hi_ok: float = np.inf) -> tuple[float, float]:
    if isinstance(v, int | float | np.floating | np.integer):
        a = b = float(v)
    else:
        try:
            a, b = (float(x) for x in v)
        except (TypeError, ValueError):
            raise InputError(f"{name} must be a number or (low, high), got {v!r}") from None
    if not (np.isfinite(a) and np.isfinite(b)) or a < lo_ok or b > hi_ok or b < a:
        raise InputError(f"{name} must lie in [{lo_ok:g}, {hi_ok:g}] with low <= high, "
                         f"got {v!r}")
    return a, b


@dataclass(frozen=True)
class ZonedDamageModel:
    """1 to 5 random damages over named damage zones (the paired damage campaign).

    Each damage: zone (probability by area, ``weights="area"``, or equal), element in
    the zone (probability by element area), size uniform in ``size`` but at most the
    element's width (the [E12] rule of mixtures needs ``W_D <= W``), type, repaired with
    probability ``repair_probability``, then with a restored fraction and an added mass
    uniform in their bounds. The number of damages is uniform on ``count``. Random
    numbers are drawn in a fixed order (count, then per damage: zone, element, size,
    type, repair, restored fraction, mass), so a seed gives the same damages.

    Parameters
    ----------
    zones : sequence of DamageZone
    size : float or (float, float)
        Damage size bounds [deck length].
    kinds : sequence of str
    repair_probability : float
    restored_fraction : float or (float, float)
        In [0, 1].
    added_mass : float or (float, float)
        Repair mass [deck mass], >= 0.
    count : int or (int, int)
        Damages per variant, 1 to 5.
    weights : {"area", "equal"}
        Zone probabilities.
    """

    zones: tuple[DamageZone, ...]
    size: float | tuple[float, float]
    kinds: tuple[str, ...] = ("hole", "delamination")
    repair_probability: float = 0.0
    restored_fraction: float | tuple[float, float] = 0.9
    added_mass: float | tuple[float, float] = 0.0
    count: int | tuple[int, int] = 1
    weights: str = "area"

    def __post_init__(self) -> None:
        z = tuple(self.zones)
        if not z or not all(isinstance(x, DamageZone) for x in z):
            raise InputError("zones must be a non-empty sequence of DamageZone")
        object.__setattr__(self, "zones", z)
        _bounds("damage size", self.size, 0.0)
        for k in self.kinds:
            if k not in DAMAGE_FRACTIONS:
                raise InputError(f"damage type must be one of {sorted(DAMAGE_FRACTIONS)}, "
                                 f"got {k!r}")
        if not self.kinds:
            raise InputError("need at least one damage type")
        if not (0.0 <= self.repair_probability <= 1.0):
            raise InputError(f"repair_probability must be in [0, 1], got "
                             f"{self.repair_probability!r}")
        _bounds("restored_fraction (repair)", self.restored_fraction, 0.0, 1.0)
        _bounds("added_mass (repair)", self.added_mass, 0.0)
        c0, c1 = _bounds("damage count", self.count, 1.0, 5.0)
        if c0 != int(c0) or c1 != int(c1):
            raise InputError(f"damage count must be whole numbers in 1..5, got {self.count!r}")
        if self.weights not in ("area", "equal"):
            raise InputError(f"zone weights must be 'area' or 'equal', got {self.weights!r}")

    @property
    def max_count(self) -> int:
        """Largest number of damages per variant (the store's damage slots)."""
        return int(_bounds("damage count", self.count, 1.0, 5.0)[1])

    @property
    def zone_names(self) -> tuple[str, ...]:
        """Zone names, in order (the store's ``damage{k}.zone`` is index + 1)."""
        return tuple(z.name for z in self.zones)

    def zone_probabilities(self) -> NDArray[np.float64]:
        """Probability of each zone."""
        a = (np.array([z.area for z in self.zones]) if self.weights == "area"
             else np.ones(len(self.zones)))
        return np.asarray(a / a.sum(), dtype=float)

    def sample(self, rng: np.random.Generator) -> tuple[Damage, ...]:
        """Draw the damages of one variant."""
        c0, c1 = (int(v) for v in _bounds("damage count", self.count, 1.0, 5.0))
        n = int(rng.integers(c0, c1 + 1))
        pz = self.zone_probabilities()
        s0, s1 = _bounds("damage size", self.size, 0.0)
        r0, r1 = _bounds("restored_fraction", self.restored_fraction, 0.0, 1.0)
        m0, m1 = _bounds("added_mass", self.added_mass, 0.0)
        out = []
        for _ in range(n):
            zi = int(rng.choice(len(self.zones), p=pz))
            z = self.zones[zi]
            pa = np.asarray(z.areas) / z.area
            ei = int(rng.choice(len(z.elements), p=pa))
            w = z.widths[ei]
            size = min(float(rng.uniform(s0, s1)), w)
            kind = self.kinds[int(rng.integers(len(self.kinds)))]
            repaired = bool(rng.random() < self.repair_probability)
            r = float(rng.uniform(r0, r1))
            m = float(rng.uniform(m0, m1))
            out.append(Damage(z.elements[ei], size, kind, w, repaired,  # type: ignore[arg-type]
                              r, m, z.name))
        return tuple(out)

    def feature_names(self) -> list[str]:
        """Damage feature names of a run store made with this model."""
        return ["damage.count"] + [f"damage{k}.{s}" for k in range(1, self.max_count + 1)
                                   for s in ZONED_SLOT_FEATURES]

    def features(self, damages: Sequence[Damage],
                 centroids: Mapping[int, Sequence[float]]) -> list[float]:
        """Feature values of ``damages`` (zeros in empty slots, stiffness factor 1)."""
        names = self.zone_names
        vals = [float(len(damages))]
        for k in range(self.max_count):
            if k < len(damages):
                d = damages[k]
                c = [float(v) for v in centroids.get(d.element, (0.0, 0.0, 0.0))]
                vals += [float(names.index(d.zone) + 1), d.size, d.size / d.width,
                         1.0 if d.kind == "hole" else 0.0, c[0], c[1], c[2],
                         d.stiffness_factor, float(d.repaired), d.mass_added, float(d.element)]
            else:
                vals += [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
        return vals

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"zones": [z.to_dict() for z in self.zones], "size": self.size,
                "kinds": list(self.kinds), "repair_probability": self.repair_probability,
                "restored_fraction": self.restored_fraction, "added_mass": self.added_mass,
                "count": self.count, "weights": self.weights}
