"""Element matrices of a deck: the assembly part of :class:`~.model.FEModel`.

:class:`GridGeometry` (grid positions and displacement systems, fixed for a model)
and :class:`ElementBuilder` (property/material/mass cards -> per-type
:class:`~.assembly.ElementGroup` of element stiffness and mass matrices in the grids'
displacement systems, g-set DOF numbering) are what the façade hands to the
assembler (:class:`~.assembly.Assembler`). The builder recomputes any subset of an
element type (:meth:`ElementBuilder.compute`) for incremental re-assembly.

Units are the deck's; WTMASS is applied by the façade, not here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from flutterrisk.errors import DeckError, InputError, UnsupportedCardError
from flutterrisk.io.deck_cards import (
    Cbar,
    Cbush,
    Celas1,
    Celas2,
    Cmass1,
    Cmass2,
    Conm2,
    Conrod,
    Crod,
    ElementCard,
    MassCard,
    Pbar,
    Pbeam,
    Pbush,
    PComp,
    Pelas,
    Pmass,
    Prod,
    Property,
)
from flutterrisk.io.material_cards import Mat1, Material, PShear, PShell
from flutterrisk.io.nastran import NastranDeck
from flutterrisk.structures.fe import elements_1d as e1d
from flutterrisk.structures.fe import springs_masses as smx
from flutterrisk.structures.fe.assembly import DofMap, ElementGroup
from flutterrisk.structures.fe.laminate import LaminateSection, laminate_section

__all__ = ["ElementBuilder", "GridGeometry"]

_NSM_AREA = ("CQUAD4", "CTRIA3", "CSHEAR")
_NSM_LENGTH = ("CBAR", "CBEAM", "CROD", "CONROD")
_NSM_PROPS = {"PSHELL": ("CQUAD4", "CTRIA3"), "PCOMP": ("CQUAD4", "CTRIA3"),
              "PSHEAR": ("CSHEAR",), "PBAR": ("CBAR",), "PBARL": ("CBAR",),
              "PBEAM": ("CBEAM",), "PROD": ("CROD",)}


def _mat1(materials: Mapping[int, Material], mid: int, card: str, eid: int,
          fld: str = "MID") -> Mat1:
    m = materials.get(mid)
    if m is None:
        raise DeckError(f"material {mid} is not defined", card, eid, fld)
    if not isinstance(m, Mat1):
        raise DeckError(f"material {mid} is {type(m).__name__.upper()}; {card} needs MAT1",
                        card, eid, fld)
    return m


@dataclass(frozen=True)
class GridGeometry:
    """Grid positions and displacement systems of a deck (g-set order).

    Attributes
    ----------
    dof_map : DofMap
        g-set numbering (grids in ascending id, 6 components each).
    xyz : (n_grid, 3) ndarray
        Grid positions in the basic system.
    cd : (n_grid, 3, 3) ndarray
        ``u_basic = cd[i] @ u_cd`` for grid ``i``'s displacement system.
    cd_identity : bool
        Every grid's CD is the basic system.
    index : dict of int to int
        Grid id -> position in :attr:`dof_map`.
    """

    dof_map: DofMap
    xyz: np.ndarray
    cd: np.ndarray
    cd_identity: bool
    index: dict[int, int]

    @classmethod
    def from_deck(cls, deck: NastranDeck) -> GridGeometry:
        """Geometry of the deck's GRIDs (raises DeckError when there are none)."""
        if not deck.grids:
            raise DeckError("the deck has no GRID points")
        dof_map = DofMap(np.array(sorted(deck.grids), dtype=np.int64))
        ng = len(dof_map.nids)
        xyz = np.array([deck.grids[int(n)].xyz for n in dof_map.nids])
        cd = np.empty((ng, 3, 3))
        identity = True
        for i, nid in enumerate(dof_map.nids):
            g = deck.grids[int(nid)]
            if g.cd == 0:
                cd[i] = np.eye(3)
            else:
                cd[i] = deck.coords[g.cd].axes_at(g.xyz).T  # u_basic = A u_cd
                identity = False
        index = {int(n): i for i, n in enumerate(dof_map.nids)}
        return cls(dof_map, xyz, cd, identity, index)


class ElementBuilder:
    """Element matrices from the cards of a deck (see the module docstring).

    Parameters
    ----------
    deck : NastranDeck
        Source of the element, coordinate, NSM, DMIG and PARAM cards.
    geometry : GridGeometry
        Grids of the deck.
    properties, materials : mapping
        Property (PID) and material (MID) cards in use; the builder keeps these dicts
        (a property change is an update of them followed by :meth:`compute`).
    masses : mapping of str to mapping of int to card
        Mass element cards (CONM1/CONM2/CMASS1/CMASS2) by type and EID.
    coupled : bool
        Coupled (consistent) element mass, else lumped.
    nsm_set : int, optional
        NSM set id of the subcase.
    """

    def __init__(self, deck: NastranDeck, geometry: GridGeometry,
                 properties: dict[int, Property], materials: dict[int, Material],
                 masses: dict[str, dict[int, MassCard]], coupled: bool,
                 nsm_set: int | None = None) -> None:
        self.deck = deck
        self.geometry = geometry
        self.properties = properties
        self.materials = materials
        self.masses = masses
        self.coupled = coupled
        self._xyz = geometry.xyz
        self._cd = geometry.cd
        self._cd_identity = geometry.cd_identity
        self._gidx = geometry.index
        #: element and mass cards by type, in ascending EID (the groups' row order)
        self.cards: dict[str, list[ElementCard | MassCard]] = {}
        for name, group in deck.elements.items():
            self.cards[name] = [group[e] for e in sorted(group)]
        for name, mgroup in masses.items():
            self.cards[name] = [mgroup[e] for e in sorted(mgroup)]
        # the element routines below read card fields per type: an untyped view
        self._cards: dict[str, list[Any]] = self.cards  # type: ignore[assignment]
        self._nsm_extra = self._resolve_nsm(nsm_set)
        self._bush_index: dict[str, list[int]] = {}

    def copy(self) -> ElementBuilder:
        """A builder with its own card dicts (for a model variant)."""
        new = ElementBuilder.__new__(ElementBuilder)
        new.__dict__.update(self.__dict__)
        new.properties = dict(self.properties)
        new.materials = dict(self.materials)
        new.masses = {k: dict(v) for k, v in self.masses.items()}
        new.cards = {k: list(v) for k, v in self.cards.items()}
        new._cards = new.cards  # type: ignore[assignment]
        new._bush_index = {k: list(v) for k, v in self._bush_index.items()}
        return new

    def build_groups(self, k2gg: tuple[str, ...] = (), m2gg: tuple[str, ...] = (),
                     ck2: float = 1.0, cm2: float = 1.0) -> dict[str, ElementGroup]:
        """Every element type's group, then K2GG (scaled by ``ck2``) and M2GG (``cm2``)."""
        groups: dict[str, ElementGroup] = {}
        for name in sorted(self.cards):
            for grp in self._build_group(name):
                groups[grp.name] = grp
        for grp in (self._dmig_groups(k2gg, "K2GG", ck2)
                    + self._dmig_groups(m2gg, "M2GG", cm2)):
            groups[grp.name] = grp
        return groups

    def compute(self, name: str, idx: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
        """Stiffness (None for pure masses) and mass of elements ``idx`` of type ``name``."""
        return self._compute(name, idx)

    def scalar_groups(self, name: str) -> list[ElementGroup]:
        """Groups of a scalar element type (CELAS1/2, CMASS1/2), recomputed whole."""
        return self._scalar_groups(name, self.cards[name])

    @property
    def bush_index(self) -> dict[str, list[int]]:
        """CBUSH card positions in the two-grid ("CBUSH") and grounded ("CBUSH/1") groups."""
        return self._bush_index

    def _grid(self, nid: int | None, card: str, eid: int, fld: str) -> int:
        if nid is None or int(nid) not in self._gidx:
            raise DeckError(f"grid {nid} is not defined", card, eid, fld)
        return self._gidx[int(nid)]

    def _prop(self, pid: int, types: tuple[type, ...], card: str, eid: int) -> Any:
        p = self.properties.get(pid)
        if p is None:
            raise DeckError(f"property {pid} is not defined", card, eid, "PID")
        if not isinstance(p, types):
            raise DeckError(f"property {pid} is a {type(p).__name__.upper()}, not "
                            f"{'/'.join(t.__name__.upper() for t in types)}", card, eid, "PID")
        return p

    def _to_cd(self, mats: np.ndarray, gi: np.ndarray) -> np.ndarray:
        """Basic -> grid displacement systems for (ne, 6nn, 6nn) with grid indices (ne, nn)."""
        if self._cd_identity:
            return mats
        a = self._cd[gi]  # (ne, nn, 3, 3)
        if np.allclose(a, np.eye(3)):
            return mats
        ne, nn = gi.shape
        t = np.zeros((ne, 6 * nn, 6 * nn))
        for k in range(2 * nn):
            t[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = a[:, k // 2]
        return np.einsum("nji,njk,nkl->nil", t, mats, t, optimize=True)

    def _dofs(self, gi: np.ndarray) -> np.ndarray:
        return (6 * gi[..., None] + np.arange(6)).reshape(gi.shape[0], -1)

    def _element_size(self, name: str, c: Any) -> float:
        """Area (shells, shear panels) or length (line elements) of an element."""
        if name in _NSM_LENGTH:
            a, b = (c.ga, c.gb) if name in ("CBAR", "CBEAM") else (c.n1, c.n2)
            return float(np.linalg.norm(self._xyz[self._gidx[b]] - self._xyz[self._gidx[a]]))
        x = self._xyz[[self._gidx[n] for n in c.nids]]
        if len(x) == 3:
            return float(0.5 * np.linalg.norm(np.cross(x[1] - x[0], x[2] - x[0])))
        return float(0.5 * np.linalg.norm(np.cross(x[2] - x[0], x[3] - x[1])))

    def _resolve_nsm(self, sid: int | None) -> dict[tuple[str, int], float]:
        """Extra non-structural mass per area/length of each element (NSM selected by
        the case control: NSM/NSM1 per unit size, NSML/NSML1 spread by size)."""
        out: dict[tuple[str, int], float] = {}
        for entry in self.deck.nsm_set(sid):
            t = entry.target
            if t in _NSM_PROPS:
                kinds = _NSM_PROPS[t]
                field_ = "pid"
            elif t == "ELEMENT":
                kinds = _NSM_AREA + _NSM_LENGTH
                field_ = "eid"
            elif t in _NSM_AREA + _NSM_LENGTH:
                kinds = (t,)
                field_ = "eid"
            else:
                raise UnsupportedCardError(f"TYPE {t!r} is not supported", "NSM", entry.sid,
                                           "TYPE")
            every = entry.ids == ("ALL",)
            wanted = set(entry.ids)
            sel = [(k, c) for k in kinds for c in self.deck.elements.get(k, {}).values()
                   if every or getattr(c, field_) in wanted]
            if not sel:
                raise DeckError(f"IDs {list(entry.ids)} of TYPE {t} select no element",
                                "NSML" if entry.lumped else "NSM", entry.sid, "ID")
            if entry.lumped:
                if {k in _NSM_AREA for k, _ in sel} == {True, False}:
                    raise DeckError("a lumped NSM cannot mix area and line elements",
                                    "NSML", entry.sid, "TYPE")
                total = sum(self._element_size(k, c) for k, c in sel)
                if total <= 0:
                    raise DeckError("selected elements have zero total size", "NSML",
                                    entry.sid, "ID")
                per = entry.value / total
            else:
                per = entry.value
            for k, c in sel:
                out[(k, c.eid)] = out.get((k, c.eid), 0.0) + per
        return out

    # ------------------------------------------------------------------ element groups
    def _build_group(self, name: str) -> list[ElementGroup]:
        cards = self._cards[name]
        if name in ("CBAR", "CBEAM", "CROD", "CONROD", "CQUAD4", "CTRIA3", "CSHEAR", "CBUSH"):
            gi = self._connectivity(name, cards)
            k, m = self._compute(name, np.arange(len(cards)))
            eids = np.array([c.eid for c in cards], dtype=np.int64)
            if name == "CBUSH":
                assert k is not None
                return self._bush_groups(cards, k)
            return [ElementGroup(name, eids, self._dofs(gi), k, m)]
        if name in ("CONM2", "CONM1"):
            gi = np.array([[self._grid(c.nid, name, c.eid, "G")] for c in cards])
            _, m = self._compute(name, np.arange(len(cards)))
            return [ElementGroup(name, np.array([c.eid for c in cards]), self._dofs(gi), None, m)]
        if name in ("CELAS1", "CELAS2", "CMASS1", "CMASS2"):
            return self._scalar_groups(name, cards)
        raise UnsupportedCardError(f"element {name} is not supported", name)

    def _connectivity(self, name: str, cards: list[Any]) -> np.ndarray:
        if name in ("CBAR", "CBEAM"):
            return np.array([[self._grid(c.ga, name, c.eid, "GA"),
                              self._grid(c.gb, name, c.eid, "GB")] for c in cards])
        if name in ("CROD", "CONROD"):
            return np.array([[self._grid(c.n1, name, c.eid, "G1"),
                              self._grid(c.n2, name, c.eid, "G2")] for c in cards])
        if name == "CBUSH":
            return np.array([[self._grid(c.ga, name, c.eid, "GA"),
                              self._grid(c.gb if c.gb else c.ga, name, c.eid, "GB")]
                             for c in cards])
        return np.array([[self._grid(n, name, c.eid, f"G{i + 1}") for i, n in enumerate(c.nids)]
                         for c in cards])

    def _dmig_groups(self, names: tuple[str, ...], kind: str, scale: float
                     ) -> list[ElementGroup]:
        """K2GG/M2GG direct input matrices (symmetric DMIG, g-set) as element groups."""
        diag: dict[int, float] = {}
        off: dict[tuple[int, int], float] = {}
        for name in names:
            d = self.deck.dmig.get(name)
            if d is None:
                raise DeckError(f"{kind} = {name} but no DMIG {name} in the bulk data",
                                "DMIG", None, name)
            if d.form != 6:
                raise UnsupportedCardError(f"{kind} matrix {name} has IFO {d.form}; only "
                                           f"symmetric (6) is allowed", "DMIG", None, "IFO")
            for gj, cj, gi, ci, v in d.entries:
                if cj == 0 or ci == 0:
                    raise UnsupportedCardError(f"DMIG {name} on scalar points is not "
                                               f"supported", "DMIG", None, "CJ/CI")
                j = 6 * self._grid(gj, "DMIG", 0, f"{name} GJ") + cj - 1
                i = 6 * self._grid(gi, "DMIG", 0, f"{name} GI") + ci - 1
                if i == j:
                    diag[i] = diag.get(i, 0.0) + v
                else:
                    # symmetric form: one triangle is input (terms of both add up)
                    key = (min(i, j), max(i, j))
                    off[key] = off.get(key, 0.0) + v
        out: list[ElementGroup] = []
        which_k = kind == "K2GG"
        if diag:
            ii = np.array(sorted(diag))
            mats = (np.array([diag[i] for i in ii]) * scale).reshape(-1, 1, 1)
            out.append(ElementGroup(f"{kind}/1", ii, ii.reshape(-1, 1),
                                    mats if which_k else None, None if which_k else mats))
        if off:
            keys = sorted(off)
            vals = np.array([off[k] for k in keys]) * scale
            mats = np.zeros((len(keys), 2, 2))
            mats[:, 0, 1] = mats[:, 1, 0] = vals
            dofs = np.array(keys, dtype=np.int64)
            out.append(ElementGroup(kind, np.arange(len(keys)), dofs,
                                    mats if which_k else None, None if which_k else mats))
        return out

    def _bush_groups(self, cards: list[Any], k: np.ndarray) -> list[ElementGroup]:
        two = [i for i, c in enumerate(cards) if c.gb]
        one = [i for i, c in enumerate(cards) if not c.gb]
        out = []
        gi = self._connectivity("CBUSH", cards)
        if two:
            ii = np.array(two)
            out.append(ElementGroup("CBUSH", np.array([cards[i].eid for i in two]),
                                    self._dofs(gi[ii]), k[ii], None))
        if one:
            ii = np.array(one)
            out.append(ElementGroup("CBUSH/1", np.array([cards[i].eid for i in one]),
                                    self._dofs(gi[ii, :1]), k[ii][:, :6, :6], None))
        self._bush_index = {"CBUSH": two, "CBUSH/1": one}
        return out

    def _scalar_groups(self, name: str, cards: list[Any]) -> list[ElementGroup]:
        out = []
        is_k = name.startswith("CELAS")
        for nd in (1, 2):
            sel = [c for c in cards if bool(c.g1 and c.g2) == (nd == 2)]
            if not sel:
                continue
            dofs = []
            vals = []
            for c in sel:
                pts = [(c.g1, c.c1), (c.g2, c.c2)] if nd == 2 else [
                    (c.g1, c.c1) if c.g1 else (c.g2, c.c2)]
                row = []
                for g, comp in pts:
                    gi = self._grid(g, name, c.eid, "G1/G2")
                    if not 1 <= comp <= 6:
                        raise DeckError(f"component {comp} must be 1..6", name, c.eid, "C1/C2")
                    row.append(6 * gi + comp - 1)
                if nd == 2 and row[0] == row[1]:
                    raise DeckError("both ends are the same DOF", name, c.eid, "G2/C2")
                dofs.append(row)
                vals.append(self._scalar_value(name, c))
            mats = np.stack([smx.scalar_matrix(v, nd == 1) for v in vals])
            gname = name if nd == 2 else f"{name}/1"
            out.append(ElementGroup(gname, np.array([c.eid for c in sel]), np.array(dofs),
                                    mats if is_k else None, None if is_k else mats))
        return out

    def _scalar_value(self, name: str, c: Any) -> float:
        if isinstance(c, Celas2):
            return c.k
        if isinstance(c, Cmass2):
            return c.mass
        if isinstance(c, Celas1):
            return self._prop(c.pid, (Pelas,), name, c.eid).k
        if isinstance(c, Cmass1):
            return self._prop(c.pid, (Pmass,), name, c.eid).mass
        raise UnsupportedCardError(f"scalar element {name}", name, c.eid)  # pragma: no cover

    def _compute(self, name: str, idx: np.ndarray) -> tuple[np.ndarray | None, np.ndarray]:
        cards = [self._cards[name][i] for i in idx]
        if name in ("CBAR", "CBEAM"):
            return self._bars(name, cards)
        if name in ("CROD", "CONROD"):
            return self._rods(name, cards)
        if name in ("CQUAD4", "CTRIA3"):
            return self._shells(name, cards)
        if name == "CSHEAR":
            return self._shears(cards)
        if name == "CBUSH":
            return self._bushes(cards), np.zeros((len(cards), 12, 12))
        if name == "CONM2":
            return None, self._conm2s(cards)
        if name == "CONM1":
            return None, self._conm1s(cards)
        raise UnsupportedCardError(f"element {name} is not supported", name)

    def _bars(self, name: str, cards: list[Cbar]) -> tuple[np.ndarray, np.ndarray]:
        ne = len(cards)
        ga = np.array([self._gidx[c.ga] for c in cards])
        gb = np.array([self._gidx[c.gb] for c in cards])
        xa, xb = self._xyz[ga], self._xyz[gb]
        v = np.empty((ne, 3))
        wa = np.empty((ne, 3))
        wb = np.empty((ne, 3))
        cols = {k: np.empty(ne) for k in ("e", "g", "a", "i1", "i2", "i12", "j", "k1", "k2", "m")}
        pin_a = np.zeros((ne, 6), dtype=bool)
        pin_b = np.zeros((ne, 6), dtype=bool)
        for n, c in enumerate(cards):
            offt = (c.offt or "GGG").upper().ljust(3, "G")
            if c.g0 is not None:
                v[n] = self._xyz[self._grid(c.g0, name, c.eid, "G0")] - xa[n]
            elif c.x is None or not np.any(c.x):
                raise DeckError("orientation vector X1-X3 / G0 missing", name, c.eid, "X1")
            else:
                v[n] = c.x if offt[0] == "B" else self._cd[ga[n]] @ c.x
            for w, src, gidx, fld in ((wa, c.wa, ga[n], "WA"), (wb, c.wb, gb[n], "WB")):
                ch = offt[1] if fld == "WA" else offt[2]
                if ch == "O" and np.any(src):
                    raise UnsupportedCardError("offsets in the element system (OFFT 'O') are "
                                               "not supported", name, c.eid, "OFFT")
                w[n] = src if ch == "B" else self._cd[gidx] @ src
            p = self._prop(c.pid, (Pbar,), name, c.eid)
            mat = _mat1(self.materials, p.mid, p.card, p.pid)
            if isinstance(p, Pbeam):
                sec = [0.5 * (getattr(p, f) + getattr(p, f + "_b")) if getattr(p, f + "_b")
                       else getattr(p, f) for f in ("a", "i1", "i2", "i12", "j", "nsm")]
            else:
                sec = [p.a, p.i1, p.i2, p.i12, p.j, p.nsm]
            a, i1, i2, i12, jj, nsm = sec
            cols["e"][n], cols["g"][n] = mat.e, mat.g
            cols["a"][n], cols["i1"][n], cols["i2"][n], cols["i12"][n] = a, i1, i2, i12
            cols["j"][n] = jj
            cols["k1"][n] = np.nan if p.k1 is None else p.k1
            cols["k2"][n] = np.nan if p.k2 is None else p.k2
            cols["m"][n] = mat.rho * a + nsm + self._nsm_extra.get((name, c.eid), 0.0)
            for comp in c.pa:
                pin_a[n, comp - 1] = True
            for comp in c.pb:
                pin_b[n, comp - 1] = True
        k, m = e1d.bar_matrices_batch(
            xa, xb, v, wa, wb, cols["e"], cols["g"], cols["a"], cols["i1"], cols["i2"],
            cols["i12"], cols["j"], cols["k1"], cols["k2"], cols["m"], self.coupled,
            pin_a if pin_a.any() else None, pin_b if pin_b.any() else None,
            np.array([c.eid for c in cards]), name)
        gi = np.stack([ga, gb], axis=1)
        return self._to_cd(k, gi), self._to_cd(m, gi)

    def _rods(self, name: str, cards: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        ne = len(cards)
        g1 = np.array([self._gidx[c.n1] for c in cards])
        g2 = np.array([self._gidx[c.n2] for c in cards])
        e = np.empty(ne)
        g = np.empty(ne)
        a = np.empty(ne)
        j = np.empty(ne)
        mpl = np.empty(ne)
        for n, c in enumerate(cards):
            if isinstance(c, Conrod):
                mat = _mat1(self.materials, c.mid, name, c.eid)
                a[n], j[n], nsm = c.a, c.j, c.nsm
            else:
                assert isinstance(c, Crod)
                p = self._prop(c.pid, (Prod,), name, c.eid)
                mat = _mat1(self.materials, p.mid, "PROD", p.pid)
                a[n], j[n], nsm = p.a, p.j, p.nsm
            e[n], g[n] = mat.e, mat.g
            mpl[n] = mat.rho * a[n] + nsm + self._nsm_extra.get((name, c.eid), 0.0)
        k, m = e1d.rod_matrices_batch(self._xyz[g1], self._xyz[g2], e, g, a, j, mpl,
                                      self.coupled, np.array([c.eid for c in cards]), name)
        gi = np.stack([g1, g2], axis=1)
        return self._to_cd(k, gi), self._to_cd(m, gi)

    def _shells(self, name: str, cards: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        try:
            from flutterrisk.structures.fe import shells
        except ImportError as exc:  # pragma: no cover - module ships with the package
            raise UnsupportedCardError(f"shell elements unavailable: {exc}", name) from None
        nn = 4 if name == "CQUAD4" else 3
        ne = len(cards)
        gi = np.array([[self._gidx[n] for n in c.nids] for c in cards])
        xyz = self._xyz[gi]
        a = np.empty((ne, 3, 3))
        b = np.empty((ne, 3, 3))
        d = np.empty((ne, 3, 3))
        gs = np.empty((ne, 2, 2))
        ma = np.empty(ne)
        nsm = np.empty(ne)
        ri = np.empty(ne)
        theta = np.empty(ne)
        tr = np.ones((ne, nn))
        z0 = np.empty(ne)
        cache: dict[int, Any] = {}
        for n, c in enumerate(cards):
            if c.pid not in cache:
                p = self._prop(c.pid, (PShell, PComp), name, c.eid)
                try:
                    cache[c.pid] = (laminate_section(p, self.materials) if isinstance(p, PComp)
                                    else shells.shell_section(p, self.materials))
                except DeckError:
                    raise
                except InputError as exc:
                    raise DeckError(str(exc), type(p).__name__.upper(), c.pid) from None
            s = cache[c.pid]
            a[n], b[n], d[n], gs[n] = s.a, s.b, s.d, s.gs
            extra = self._nsm_extra.get((name, c.eid), 0.0)
            ma[n], nsm[n], ri[n] = s.mass_area + extra, s.nsm + extra, s.rot_inertia
            if c.mcid is not None:
                crd = self.deck.coords.get(c.mcid)
                if crd is None:
                    raise DeckError(f"coordinate system {c.mcid} is not defined", name, c.eid,
                                    "MCID")
                try:
                    theta[n] = shells.mcid_theta(xyz[n], crd.axes_at(xyz[n].mean(axis=0))[0])
                except InputError as exc:
                    raise DeckError(str(exc), name, c.eid, "MCID") from None
            else:
                theta[n] = c.theta
            z0[n] = c.zoffs
            if isinstance(s, LaminateSection):
                pass  # PCOMP: the plies define the thickness; corner thicknesses unused
            elif any(t is not None for t in c.t):
                tt = np.array([np.nan if t is None else t for t in c.t], dtype=float)
                if c.tflag == 1:
                    tr[n] = np.where(np.isnan(tt), 1.0, tt)
                else:
                    if s.t <= 0:
                        raise DeckError("PSHELL T is blank/zero and corner thicknesses are "
                                        "relative", name, c.eid, "T1..T4")
                    tr[n] = np.where(np.isnan(tt), 1.0, tt / s.t)
        fn = shells.quad4_matrices_batch if nn == 4 else shells.tria3_matrices_batch
        k, m = fn(xyz, a, b, d, gs, ma, theta, nsm=nsm, rot_inertia=ri, thickness_ratio=tr,
                  zoffs=z0, lumped=not self.coupled, drill=self._drill(shells),
                  eids=np.array([c.eid for c in cards]))
        return self._to_cd(k, gi), self._to_cd(m, gi)

    def _drill(self, shells: Any) -> float:
        """Drilling penalty factor: PARAM K6ROT (NASTRAN default 100) times 1e-6."""
        k6 = self.deck.param("K6ROT")
        if k6 is None:
            return float(shells.DRILL_FACTOR)
        try:
            val = float(k6)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise DeckError(f"must be a real >= 0, got {k6!r}", "PARAM", None, "K6ROT") \
                from None
        if not np.isfinite(val) or val < 0:
            raise DeckError(f"must be a real >= 0, got {k6!r}", "PARAM", None, "K6ROT")
        return val * 1e-6

    def _shears(self, cards: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        try:
            from flutterrisk.structures.fe import shear
        except ImportError:  # pragma: no cover - module ships with the package
            raise UnsupportedCardError("CSHEAR element matrices are not available "
                                       "(structures.fe.shear)", "CSHEAR") from None
        gi = np.array([[self._gidx[n] for n in c.nids] for c in cards])
        g_t = np.empty(len(cards))
        ma = np.empty(len(cards))
        for n, c in enumerate(cards):
            p = self._prop(c.pid, (PShear,), "CSHEAR", c.eid)
            mat = _mat1(self.materials, p.mid, "PSHEAR", p.pid)
            if p.t <= 0 or mat.g <= 0:
                raise DeckError(f"T = {p.t} and G = {mat.g} must be > 0", "PSHEAR", p.pid,
                                "T")
            g_t[n] = mat.g * p.t
            ma[n] = mat.rho * p.t + p.nsm + self._nsm_extra.get(("CSHEAR", c.eid), 0.0)
        k, m = shear.cshear_matrices_batch(self._xyz[gi], g_t, ma, lumped=not self.coupled,
                                           eids=np.array([c.eid for c in cards]))
        return self._to_cd(k, gi), self._to_cd(m, gi)

    def _bushes(self, cards: list[Cbush]) -> np.ndarray:
        out = np.zeros((len(cards), 12, 12))
        for n, c in enumerate(cards):
            p = self._prop(c.pid, (Pbush,), "CBUSH", c.eid)
            ia = self._grid(c.ga, "CBUSH", c.eid, "GA")
            xa = self._xyz[ia]
            ib = self._grid(c.gb, "CBUSH", c.eid, "GB") if c.gb else None
            xb = None if ib is None else self._xyz[ib]
            if c.cid is not None and c.cid >= 0:
                crd = self.deck.coords.get(c.cid)
                if crd is None:
                    raise DeckError(f"coordinate system {c.cid} is not defined", "CBUSH",
                                    c.eid, "CID")
                axes = crd.axes_at(xa)
            else:
                if xb is None or np.linalg.norm(xb - xa) < 1e-4:
                    raise DeckError("zero-length or grounded CBUSH needs CID", "CBUSH",
                                    c.eid, "CID")
                if c.g0 is not None:
                    v = self._xyz[self._grid(c.g0, "CBUSH", c.eid, "G0")] - xa
                elif c.x is not None:
                    v = self._cd[ia] @ np.asarray(c.x, dtype=float)
                else:
                    raise DeckError("orientation X1-X3/G0 or CID required", "CBUSH", c.eid,
                                    "X1/CID")
                axes = smx.orientation_axes(xb - xa, v, "CBUSH", c.eid)
            sp_pt = xa if xb is None else xa + c.s * (xb - xa)
            kk = smx.bush_matrix(p.k, axes, xa, xb, sp_pt)
            if xb is None:
                kk = self._to_cd(kk[None], np.array([[ia]]))[0]
                out[n, :6, :6] = kk
            else:
                out[n] = self._to_cd(kk[None], np.array([[ia, ib]]))[0]
        return out

    def _conm1s(self, cards: list[Any]) -> np.ndarray:
        out = np.empty((len(cards), 6, 6))
        for n, c in enumerate(cards):
            gi = self._grid(c.nid, "CONM1", c.eid, "G")
            crd = self.deck.coords.get(c.cid)
            if crd is None:
                raise DeckError(f"coordinate system {c.cid} is not defined", "CONM1", c.eid,
                                "CID")
            t = np.zeros((6, 6))
            ax = crd.axes_at(self._xyz[gi])  # u_cid = ax u_basic
            t[:3, :3] = ax
            t[3:, 3:] = ax
            out[n] = t.T @ c.m @ t
            w = np.linalg.eigvalsh(c.m)
            if w.min() < -1e-12 * max(float(np.abs(w).max()), 1e-300):
                raise DeckError(f"mass matrix is not positive semi-definite (eigenvalue "
                                f"{w.min():.4g})", "CONM1", c.eid, "Mij")
        return self._to_cd(out, np.array([[self._gidx[c.nid]] for c in cards]))

    def _conm2s(self, cards: list[Conm2]) -> np.ndarray:
        out = np.empty((len(cards), 6, 6))
        for n, c in enumerate(cards):
            gi = self._grid(c.nid, "CONM2", c.eid, "G")
            inertia = smx.conm2_inertia(c.i)
            if c.cid == -1:
                off = np.asarray(c.x, dtype=float) - self._xyz[gi]
                ib = inertia
            else:
                crd = self.deck.coords.get(c.cid)
                if crd is None:
                    raise DeckError(f"coordinate system {c.cid} is not defined", "CONM2",
                                    c.eid, "CID")
                ax = crd.axes_at(self._xyz[gi])  # rows = axes in basic
                off = ax.T @ np.asarray(c.x, dtype=float)
                ib = ax.T @ inertia @ ax
            if c.mass < 0:
                raise DeckError(f"negative mass {c.mass}", "CONM2", c.eid, "M")
            out[n] = smx.conm2_matrix(c.mass, off, ib)
        return self._to_cd(out, np.array([[self._gidx[c.nid]] for c in cards]))

