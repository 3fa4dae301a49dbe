"""Structural variants: random-field factors and damage applied to a nominal deck.

A :class:`StructuralVariant` holds *replacement cards* (the frozen dataclasses of
:mod:`flutterrisk.io.material_cards` and :mod:`flutterrisk.io.deck_cards`) for the
property, material and mass cards that change; nothing else of the deck changes (the
aerodynamic model, splines and hence the AICs stay those of the nominal deck).

Mapping of the random-field properties (:mod:`flutterrisk.uncertainty.random_fields`)
to card fields, per element:

=========  ====================================================================
shell      ``t`` -> PSHELL T; ``g11`` -> MAT8 E1; ``g22`` -> MAT8 E2;
           ``g12`` -> MAT8 G12 (and G1Z, G2Z when given). With NU12 fixed, scaling
           E1 (E2) scales Q11 (Q22) of the reduced stiffness to first order.
shear      ``t`` -> PSHEAR (or PSHELL) T; ``g12`` -> MAT1 E and G of the web (NU
           kept).
bar        ``area`` -> PBAR A, I1, I2, I12, J (thin-walled cap: section properties
           proportional to the wall thickness); ``e`` -> MAT1 E and G.
rod        ``area`` -> PROD A and J; ``e`` -> MAT1 E and G.
conm2      ``mass`` -> CONM2 M and its inertias.
pbush      ``k`` -> PBUSH K1..K6 (the ``elements`` of a pbush panel are PIDs).
laminate   ``ply<k>.t`` -> PCOMP/PCOMPG thickness of ply k (SYM expanded, bottom
           first); ``ply<k>.e1``, ``.e2``, ``.g12`` -> E1, E2, G12 (and G1Z, G2Z when
           given) of ply k's MAT8; a MAT1 ply has ``ply<k>.t`` and ``ply<k>.e`` ->
           its MAT1 E and G together (NU kept, so G from NU). The laminate ABD is
           rebuilt from the plies
           (:func:`flutterrisk.structures.fe.laminate.laminate_section`). A centred
           laminate (Z0 = -T/2, NASTRAN's default) stays centred when its plies change
           thickness; an explicit other Z0 (the tool-side surface) is kept.
=========  ====================================================================

Damage multiplies the damaged element's MAT8 E1, E2, G12 (MAT1 E, G of a CSHEAR web)
by :attr:`~flutterrisk.uncertainty.damage.Damage.stiffness_factor`; a repair's added
mass goes into the PSHELL (PSHEAR) NSM (mass / element area). Several damages apply one
after the other.

Every element must own its property and material cards (METHOD.md sec. 6); a card
shared by elements that receive different factors is a :class:`DeckError`. A real deck
that shares cards is made to comply in memory by :func:`split_shared_cards` (the
evaluator does it when the deck is read), without writing a new deck.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flutterrisk.errors import DeckError, InputError
from flutterrisk.uncertainty.damage import Damage
from flutterrisk.uncertainty.random_fields import FieldSample, RandomFieldModel

__all__ = [
    "StructuralVariant",
    "build_variant",
    "property_mids",
    "split_shared_cards",
]


@dataclass
class StructuralVariant:
    """Replacement cards of one variant.

    Attributes
    ----------
    properties : dict[int, object]
        New property cards by PID (PSHELL, PSHEAR, PBAR, PROD, PBUSH).
    materials : dict[int, object]
        New material cards by MID (MAT1, MAT8).
    conm2 : dict[int, object]
        New CONM2 cards by EID.
    damage : Damage, tuple of Damage or None
        The damage(s) applied (for the record).
    """

    properties: dict[int, Any] = field(default_factory=dict)
    materials: dict[int, Any] = field(default_factory=dict)
    conm2: dict[int, Any] = field(default_factory=dict)
    damage: Damage | tuple[Damage, ...] | None = None

    @property
    def n_changed(self) -> int:
        """Number of replaced cards."""
        return len(self.properties) + len(self.materials) + len(self.conm2)

    def apply_to(self, deck: Any) -> Any:
        """Shallow copy of ``deck`` (a :class:`flutterrisk.io.nastran.NastranDeck`) with
        the replacement cards in place; the nominal deck is not modified."""
        new = copy.copy(deck)
        new.properties = {**deck.properties, **self.properties}
        new.materials = {**deck.materials, **self.materials}
        masses = dict(deck.masses)
        if self.conm2:
            masses["CONM2"] = {**deck.masses.get("CONM2", {}), **self.conm2}
        new.masses = masses
        return new


class _Builder:
    def __init__(self, deck: Any) -> None:
        self.deck = deck
        self.props: dict[int, Any] = {}
        self.mats: dict[int, Any] = {}
        self.conm2: dict[int, Any] = {}
        self._pfac: dict[tuple[int, str], float] = {}
        self._mfac: dict[tuple[int, str], float] = {}
        self._elem_index: dict[int, tuple[str, Any]] = {}
        for name, table in deck.elements.items():
            for eid, el in table.items():
                self._elem_index[int(eid)] = (name, el)

    def element(self, eid: int) -> tuple[str, Any]:
        try:
            return self._elem_index[int(eid)]
        except KeyError:
            raise DeckError("element not found in the deck (panel side file does not match "
                            "the deck?)", card="element", card_id=int(eid)) from None

    def _check(self, store: dict, key: tuple[int, str], f: float, card: str, eid: int) -> bool:
        old = store.get(key)
        if old is None:
            store[key] = f
            return True
        if not np.isclose(old, f, rtol=1e-12, atol=0.0):
            raise DeckError(
                f"card shared by several elements that receive different factors "
                f"(element {eid}); every element needs its own {card} card",
                card=card, card_id=key[0])
        return False

    def prop(self, pid: int) -> Any:
        if pid in self.props:
            return self.props[pid]
        try:
            return self.deck.properties[pid]
        except KeyError:
            raise DeckError("property not found", card="property", card_id=pid) from None

    def mat(self, mid: int) -> Any:
        if mid in self.mats:
            return self.mats[mid]
        try:
            return self.deck.materials[mid]
        except KeyError:
            raise DeckError("material not found", card="material", card_id=mid) from None

    def scale_prop(self, pid: int, what: str, f: float, fields: tuple[str, ...], card: str,
                   eid: int) -> None:
        if not self._check(self._pfac, (pid, what), f, card, eid):
            return
        p = self.prop(pid)
        upd = {}
        for name in fields:
            v = getattr(p, name)
            if v is not None:
                upd[name] = v * f
        self.props[pid] = dataclasses.replace(p, **upd)

    def scale_ply(self, pid: int, k: int, f: float, eid: int) -> None:
        """Ply ``k`` (0-based) of a PCOMP thicker by ``f`` (Z0 rule: module docstring)."""
        if not self._check(self._pfac, (pid, f"ply{k + 1}.t"), f, "PCOMP", eid):
            return
        p = self.prop(pid)
        plies = list(p.plies)
        t_old = float(sum(t for _, t, _ in plies))
        mid, t, th = plies[k]
        plies[k] = (mid, t * f, th)
        t_new = float(sum(t for _, t, _ in plies))
        centred = abs(p.z0 + 0.5 * t_old) <= 1e-9 * t_old
        self.props[pid] = dataclasses.replace(
            p, plies=tuple(plies), z0=-0.5 * t_new if centred else p.z0)

    def scale_mat(self, mid: int | None, what: str, f: float, fields: tuple[str, ...],
                  eid: int) -> None:
        if mid is None:
            return
        m = self.mat(mid)
        if not self._check(self._mfac, (mid, what), f, type(m).__name__.upper(), eid):
            return
        upd = {}
        for name in fields:
            if hasattr(m, name) and getattr(m, name) is not None:
                upd[name] = getattr(m, name) * f
        self.mats[mid] = dataclasses.replace(m, **upd)


def _shell_mids(p: Any) -> set[int]:
    if type(p).__name__ == "PComp":
        return {int(m) for m, _, _ in p.plies}
    return {m for m in (getattr(p, "mid1", None), getattr(p, "mid2", None)) if m}


def build_variant(
    deck: Any,
    fields: FieldSample | None = None,
    model: RandomFieldModel | None = None,
    damage: Damage | Sequence[Damage] | None = None,
) -> StructuralVariant:
    """Apply random-field factors and a damage to the nominal deck's cards.

    Parameters
    ----------
    deck : NastranDeck
        The nominal deck (:func:`flutterrisk.io.nastran.read_deck`).
    fields : FieldSample, optional
        Factors from :meth:`RandomFieldModel.sample`; needs ``model`` (for the panels).
    model : RandomFieldModel, optional
    damage : Damage or sequence of Damage, optional
        One damage, or several (applied one after the other).

    Returns
    -------
    StructuralVariant
    """
    b = _Builder(deck)
    if fields is not None:
        if model is None:
            raise InputError("build_variant: 'model' is needed with 'fields'")
        for (pname, prop), fac in fields.factors.items():
            panel = model.panel(pname)
            _apply_factors(b, panel.kind, prop, panel.elements, fac)
    damages: tuple[Damage, ...] = (() if damage is None else
                                   (damage,) if isinstance(damage, Damage) else tuple(damage))
    for dmg in damages:
        _apply_damage(b, deck, dmg)
    rec = damages[0] if len(damages) == 1 else (damages or None)
    return StructuralVariant(b.props, b.mats, b.conm2, rec)  # type: ignore[arg-type]


def _apply_damage(b: _Builder, deck: Any, damage: Damage) -> None:
    """One damage: element moduli times the stiffness factor, repair mass as NSM.

    Shells (CQUAD4/CTRIA3 over MAT8 or MAT1): E1, E2, G12 (G1Z, G2Z) or E, G; shear
    webs (CSHEAR over MAT1): E and G (a web's shear stiffness is G t), mass into the
    PSHEAR NSM. Several damages on one element multiply.
    """
    name, el = b.element(damage.element)
    if name not in ("CQUAD4", "CTRIA3", "CSHEAR"):
        raise InputError(f"damaged element {damage.element} is a {name}, not a skin shell "
                         "or shear web")
    p = b.prop(el.pid)
    f = damage.stiffness_factor
    mids = {p.mid} if name == "CSHEAR" else _shell_mids(p)
    for mid in mids:
        m = b.mat(mid)
        fields8 = ("e1", "e2", "g12", "g1z", "g2z") if hasattr(m, "e1") else ("e", "g")
        upd = {k: getattr(m, k) * f for k in fields8 if getattr(m, k, None) is not None}
        b.mats[mid] = dataclasses.replace(m, **upd)
    if damage.mass_added > 0:
        area = _shell_area(deck, el)
        b.props[el.pid] = dataclasses.replace(p, nsm=p.nsm + damage.mass_added / area)


def _shell_area(deck: Any, el: Any) -> float:
    xyz = np.array([deck.grids[n].xyz for n in el.nids], dtype=float)
    if len(xyz) == 3:
        return 0.5 * float(np.linalg.norm(np.cross(xyz[1] - xyz[0], xyz[2] - xyz[0])))
    return 0.5 * float(np.linalg.norm(np.cross(xyz[2] - xyz[0], xyz[3] - xyz[1])))


_SHELL_MAT = {"g11": ("e1",), "g22": ("e2",), "g12": ("g12", "g1z", "g2z")}
_PLY_MAT = {"e1": ("e1",), "e2": ("e2",), "g12": ("g12", "g1z", "g2z"), "e": ("e", "g")}


def _laminate_ply(b: _Builder, prop: str, el: Any, eid: int) -> tuple[Any, int, str]:
    """The PCOMP of a laminate element, ply index (0-based) and base property."""
    p = b.prop(el.pid)
    if type(p).__name__ != "PComp":
        raise DeckError(f"element {eid} of a laminate panel has a {type(p).__name__.upper()}, "
                        "not a PCOMP/PCOMPG", card="property", card_id=int(el.pid))
    ply, _, base = prop.partition(".")
    k = int(ply[3:]) - 1
    if not 0 <= k < len(p.plies):
        raise DeckError(f"laminate panel property {prop}: element {eid}'s PCOMP has "
                        f"{len(p.plies)} plies (SYM expanded)", card="PCOMP",
                        card_id=int(el.pid))
    return p, k, base


def _element_prop(b: _Builder, eid: int) -> tuple[Any, Any]:
    """The element ``eid`` and its (possibly already modified) property card."""
    _name, el = b.element(int(eid))
    return el, b.prop(el.pid)


def _factor_pbush(b: _Builder, kind: str, prop: str, eid: int, f: float) -> None:
    """PBUSH panel: scale the stiffnesses K of the CBUSH's property (keyed by EID)."""
    b.scale_prop(int(eid), "k", f, ("k",), "PBUSH", int(eid))


def _factor_conm2(b: _Builder, kind: str, prop: str, eid: int, f: float) -> None:
    """CONM2 panel: scale the mass and the inertia of the CONM2."""
    try:
        c = b.deck.masses["CONM2"][int(eid)]
    except KeyError:
        raise DeckError("CONM2 not found", card="CONM2", card_id=int(eid)) from None
    b.conm2[int(eid)] = dataclasses.replace(c, mass=c.mass * f, i=np.asarray(c.i) * f)


def _factor_shell(b: _Builder, kind: str, prop: str, eid: int, f: float) -> None:
    """Shell panel: PSHELL thickness, or a modulus of every material of the PSHELL."""
    el, p = _element_prop(b, eid)
    if prop == "t":
        b.scale_prop(el.pid, "t", f, ("t",), "PSHELL", eid)
    else:
        for mid in _shell_mids(p):
            b.scale_mat(mid, prop, f, _SHELL_MAT[prop], eid)


def _factor_shear(b: _Builder, kind: str, prop: str, eid: int, f: float) -> None:
    """Shear panel (CSHEAR/PSHEAR or CQUAD4/PSHELL webs over MAT1): thickness or E, G."""
    el, p = _element_prop(b, eid)
    if prop == "t":
        b.scale_prop(el.pid, "t", f, ("t",), type(p).__name__.upper(), eid)
    else:
        mids = {p.mid} if hasattr(p, "mid") else _shell_mids(p)
        for mid in mids:
            b.scale_mat(mid, prop, f, ("e", "g"), eid)


def _factor_laminate(b: _Builder, kind: str, prop: str, eid: int, f: float) -> None:
    """Laminate panel: one ply's thickness, or its material's modulus (MAT1 E or MAT8)."""
    el, _ = _element_prop(b, eid)
    p, k, base = _laminate_ply(b, prop, el, int(eid))
    if base == "t":
        b.scale_ply(el.pid, k, f, int(eid))
        return
    mid = int(p.plies[k][0])
    mcls = type(b.mat(mid)).__name__
    want = "Mat1" if base == "e" else "Mat8"
    if mcls != want:
        raise DeckError(f"ply {k + 1} of element {eid}: material {mid} is "
                        f"{mcls.upper()}; ply {base.upper()} scatter needs "
                        f"{want.upper()} (the side file's ply_materials do not "
                        "match the deck?)", card="PCOMP", card_id=int(el.pid))
    # keyed by the base property: two plies sharing one material with different
    # factors are refused (split_shared_cards gives each ply its own)
    b.scale_mat(mid, base, f, _PLY_MAT[base], int(eid))


def _factor_bar_rod(b: _Builder, kind: str, prop: str, eid: int, f: float) -> None:
    """Bar or rod panel: the section (area and inertias together) or the material's E, G."""
    el, p = _element_prop(b, eid)
    card = "PBAR" if kind == "bar" else "PROD"
    if prop == "area":
        flds = ("a", "i1", "i2", "i12", "j") if kind == "bar" else ("a", "j")
        b.scale_prop(el.pid, "area", f, flds, card, eid)
    else:
        b.scale_mat(p.mid, "e", f, ("e", "g"), eid)


# panel kind -> how one element's factor is applied (builder, kind, property, eid, factor)
_FACTOR_APPLIERS: dict[str, Callable[[_Builder, str, str, int, float], None]] = {
    "pbush": _factor_pbush, "conm2": _factor_conm2, "shell": _factor_shell,
    "shear": _factor_shear, "laminate": _factor_laminate, "bar": _factor_bar_rod,
    "rod": _factor_bar_rod,
}


def _apply_factors(b: _Builder, kind: str, prop: str, elements: np.ndarray,
                   fac: np.ndarray) -> None:
    """Scale property ``prop`` of every element of a panel by its factor."""
    apply = _FACTOR_APPLIERS.get(kind)
    if apply is None:  # pragma: no cover - kinds are validated by Panel
        raise InputError(f"unknown panel kind {kind!r}")
    for eid, f in zip(elements.tolist(), fac.tolist()):
        apply(b, kind, prop, eid, f)


#: material-id fields of the property cards :func:`split_shared_cards` copies
_MID_FIELDS = ("mid", "mid1", "mid2", "mid3", "mid4")


def property_mids(prop: Any) -> list[int]:
    """Material IDs a property card uses (PCOMP: its plies').

    Parameters
    ----------
    prop : property card or None
        A property card (PSHELL, PSHEAR, PCOMP, PBAR, PROD, ...) of the deck.

    Returns
    -------
    list of int
        The non-zero ``mid``, ``mid1`` .. ``mid4`` fields it has, in that order (a
        PCOMP's ply MIDs, bottom first); ``[]`` for None.
    """
    if prop is None:
        return []
    if type(prop).__name__ == "PComp":
        return [int(m) for m, _, _ in prop.plies]
    return [int(m) for f in _MID_FIELDS if (m := getattr(prop, f, None))]


def split_shared_cards(deck: Any, elements: Any) -> dict[str, int]:
    """Give every listed element its own property and material cards, in memory.

    A real deck shares one PSHELL/PBAR/PROD/PSHEAR (and one MAT1/MAT8) among many
    elements; the random field of METHOD.md sec. 6 gives every element its own factor.
    Each listed element whose property card is used by another element gets a copy of
    that card under a new PID (above the deck's largest), and each property whose
    material is used by another property gets a copy of the material under a new MID.
    Copies are identical, so the nominal structure (mass and stiffness matrices, modes,
    flutter) is unchanged; the deck file is not touched. Elements outside ``elements``
    keep the original cards, which the variants therefore never scale. NSM/NSML cards
    that select a split property by PID select its copies too. A PCOMP/PCOMPG of a
    listed element gets a MAT8 copy for every ply whose material another ply or
    property uses (ply-level scatter: every ply its own material).

    Parameters
    ----------
    deck : NastranDeck
        Modified in place (``elements``, ``properties``, ``materials``, ``nsms``).
    elements : iterable of int
        EIDs of the elements the random field scatters (shell, shear, bar, rod panels).

    Returns
    -------
    dict
        ``{"properties": n, "materials": n}``: the cards added.

    Raises
    ------
    DeckError
        A listed element is not in the deck, or its property is missing.
    """
    where: dict[int, str] = {}
    for name, table in deck.elements.items():
        for eid in table:
            where[int(eid)] = name
    wanted = [int(e) for e in elements]
    splitter = _CardSplitter(deck, set(wanted))
    for eid in wanted:
        name = where.get(eid)
        if name is None:
            raise DeckError("element not found in the deck (panel side file does not match "
                            "the deck?)", card="element", card_id=eid)
        pid, prop = splitter.own_property(name, eid)
        if type(prop).__name__ == "PComp":
            splitter.own_ply_materials(pid, prop)
        else:
            splitter.own_materials(pid, prop)
    splitter.extend_nsm_selections()
    return splitter.added


class _CardSplitter:
    """Bookkeeping of :func:`split_shared_cards`: which element keeps each property and
    which property (or ``(PCOMP, ply)``) keeps each material, the next free PID/MID, and
    the cards added."""

    def __init__(self, deck: Any, wanted: set[int]) -> None:
        self.deck = deck
        self.owner_p: dict[int, int] = {}  # pid -> the element that keeps it
        self.owner_m: dict[int, Any] = {}  # mid -> the property (or (PCOMP, ply)) keeping it
        # elements left out of the panels claim their cards first: they must stay nominal
        others = [(n, e) for n, t in deck.elements.items() for e in t if int(e) not in wanted]
        for name, eid in others:
            pid = getattr(deck.elements[name][eid], "pid", None)
            if pid is not None:
                self.owner_p.setdefault(int(pid), int(eid))
        for pid in sorted(self.owner_p):
            for m0 in property_mids(deck.properties.get(pid)):
                self.owner_m.setdefault(m0, pid)
        self.next_pid = max(deck.properties, default=0) + 1
        self.next_mid = max(deck.materials, default=0) + 1
        self.added = {"properties": 0, "materials": 0}
        self.new_of: dict[int, list[int]] = {}  # original pid -> its copies

    def own_property(self, name: str, eid: int) -> tuple[int, Any]:
        """The element's property, copied under a new PID if another element keeps it;
        returns (pid, property) of the element after the split."""
        deck = self.deck
        el = deck.elements[name][eid]
        pid = int(el.pid)
        prop = deck.properties.get(pid)
        if prop is None:
            raise DeckError("property not found", card="property", card_id=pid)
        if self.owner_p.setdefault(pid, eid) != eid:
            new = self.next_pid
            prop = dataclasses.replace(prop, pid=new)
            deck.properties[new] = prop
            deck.elements[name][eid] = dataclasses.replace(el, pid=new)
            self.new_of.setdefault(pid, []).append(new)
            pid = new
            self.next_pid += 1
            self.added["properties"] += 1
        return pid, prop

    def _copy_material(self, mid: int, owner: Any) -> int:
        """A copy of material ``mid`` under the next free MID, kept by ``owner``."""
        new = self.next_mid
        self.deck.materials[new] = dataclasses.replace(self.deck.materials[mid], mid=new)
        self.owner_m[new] = owner  # a later copy of this card copies it again
        self.next_mid += 1
        self.added["materials"] += 1
        return new

    def own_ply_materials(self, pid: int, prop: Any) -> None:
        """A PCOMP: every ply whose material another ply or property keeps gets a copy."""
        plies = list(prop.plies)
        for k, (pmid, t, th) in enumerate(plies):
            if self.owner_m.setdefault(int(pmid), (pid, k)) != (pid, k):
                plies[k] = (self._copy_material(pmid, (pid, k)), t, th)
        if plies != list(prop.plies):
            self.deck.properties[pid] = dataclasses.replace(prop, plies=tuple(plies))

    def own_materials(self, pid: int, prop: Any) -> None:
        """Every MIDi of the property that another property keeps gets a copy (one copy
        per material, shared by the fields that name it)."""
        upd: dict[str, int] = {}
        copies: dict[int, int] = {}
        for f in _MID_FIELDS:
            mid = getattr(prop, f, None)
            if not mid:
                continue
            mid = int(mid)
            if mid in copies:
                upd[f] = copies[mid]
            elif self.owner_m.setdefault(mid, pid) != pid:
                copies[mid] = upd[f] = self._copy_material(mid, pid)
        if upd:
            self.deck.properties[pid] = dataclasses.replace(prop, **upd)

    def extend_nsm_selections(self) -> None:
        """NSM/NSML cards that select a split property by PID select its copies too."""
        deck = self.deck
        new_of = self.new_of
        if new_of and getattr(deck, "nsms", None):
            for sid, cards in deck.nsms.items():
                deck.nsms[sid] = [
                    dataclasses.replace(c, ids=tuple(c.ids) + tuple(
                        n for i in c.ids if isinstance(i, int) for n in new_of.get(i, [])))
                    if str(c.target).upper().startswith("P") else c for c in cards]
