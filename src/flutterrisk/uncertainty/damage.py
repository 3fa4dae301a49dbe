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
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from flutterrisk.errors import InputError

DamageKind = Literal["hole", "delamination"]

#: residual (tension, compression) stiffness fractions of the damaged material
DAMAGE_FRACTIONS: dict[str, tuple[float, float]] = {
    "hole": (0.0, 0.0),
    "delamination": (0.9, 0.4),
}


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
    """

    element: int
    size: float
    kind: DamageKind
    width: float
    repaired: bool = False
    restored_fraction: float = 1.0
    added_mass: float = 0.0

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
        """Multiplier on the element's stiffness moduli (after repair, if repaired)."""
        f = 0.5 * (self.tension_ratio + self.compression_ratio)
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


def parse_damage_option(text: str, length_unit_m: float = 1.0,
                        option: str = "--damage") -> dict | None:
    """Parse the CLI ``--damage`` value.

    ``none`` -> None; ``random`` -> random size (uniform 25-200 mm), type and element;
    ``size=150mm[,type=hole|delamination][,repair=0.9][,mass=0.2]`` -> fixed size
    (units mm, cm, m or in; a bare number is in the deck's length unit), type random
    unless given, repaired with the restored fraction ``repair`` and added mass
    ``mass`` [deck mass] when given; ``zone=0.333`` restricts the damage to the
    damage-zone elements in the lowest third of the zone's height (``z`` of the
    centroids; the root of a fin), applied by the caller (key ``zone`` in the result).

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
        Keyword arguments for :class:`DamageModel` (without the zone).
    """
    s = text.strip().lower()
    if s == "none":
        return None
    to_m = {"mm": 1e-3, "cm": 1e-2, "m": 1.0, "in": 0.0254}
    if s == "random":
        return {"size": (0.025 / length_unit_m, 0.200 / length_unit_m)}
    out: dict = {}
    for part in s.split(","):
        key, eq, val = part.partition("=")
        key = key.strip()
        val = val.strip()
        if not eq:
            raise InputError(f"{option}: expected none, random or key=value pairs "
                             f"(size=150mm[,type=hole|delamination][,repair=F][,mass=KG]"
                             f"[,zone=F]), got {part!r} in {text!r}")
        if key == "size":
            m = re.fullmatch(r"([0-9.eE+-]+)\s*(mm|cm|m|in)?", val)
            if not m:
                raise InputError(f"{option}: cannot read size {val!r} (e.g. size=150mm)")
            try:
                v = float(m.group(1))
            except ValueError:
                raise InputError(f"{option}: cannot read size {val!r} (e.g. size=150mm)"
                                 ) from None
            if v < 0:
                raise InputError(f"{option}: negative damage size {val!r}")
            out["size"] = v * to_m[m.group(2)] / length_unit_m if m.group(2) else v
        elif key == "type":
            if val not in DAMAGE_FRACTIONS:
                raise InputError(f"{option}: type must be one of {sorted(DAMAGE_FRACTIONS)}, "
                                 f"got {val!r}")
            out["kinds"] = (val,)
        elif key == "repair":
            out["repair_probability"] = 1.0
            out["restored_fraction"] = _option_float(option, "repair", val, "restored stiffness "
                                                     "fraction in [0, 1], e.g. repair=0.9")
        elif key == "mass":
            out["added_mass"] = _option_float(option, "mass", val, "added mass >= 0 [deck mass]")
        elif key == "zone":
            try:
                z = float(val)
            except ValueError:
                raise InputError(f"{option}: zone must be a fraction in (0, 1], got "
                                 f"{val!r}") from None
            if not (0.0 < z <= 1.0):
                raise InputError(f"{option}: zone must be a fraction in (0, 1], got {val!r}")
            out["zone"] = z
        else:
            raise InputError(f"{option}: unknown key {key!r} (size, type, repair, mass, "
                             "zone)")
    if "size" not in out:
        raise InputError(f"{option}: {text!r} gives no size (e.g. size=150mm)")
    return out


def damage_features(damage: Damage | None,
                    centroid: Sequence[float] | np.ndarray | None = None) -> dict[str, float]:
    """Named damage features for the run store (NaN-free: zeros when undamaged)."""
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
