"""Finite-element model of a NASTRAN deck: assembly, constraints, normal modes.

:class:`FEModel` is a thin façade over three parts, each with a small contract:

- assembly: :class:`~.element_matrices.GridGeometry` and
  :class:`~.element_matrices.ElementBuilder` (cards -> per-type
  :class:`~.assembly.ElementGroup`), scattered by :class:`~.assembly.Assembler`;
- constraints (:mod:`.reduction`): :class:`~.reduction.ConstraintSets` (m-set, s-set,
  ASET/OMIT), :class:`~.reduction.AutoSpc`, Guyan condensation and the fixed
  :class:`~.reduction.ReductionMap` g-set data -> a-set data;
- eigen-solution (:mod:`~flutterrisk.structures.fe.modes`, :mod:`.eigen`):
  :class:`~.eigen.EigenRequest` from the method card, :func:`~.eigen.solve_eigen`, packed as
  :class:`~.modes.ModesResult`.

Usage
-----
>>> from flutterrisk.io.nastran import read_deck
>>> from flutterrisk.structures.fe import FEModel
>>> model = FEModel.from_deck(read_deck("bah_plane.bdf"))        # doctest: +SKIP
>>> k, m = model.assemble()          # CSR, analysis set (a-set)   # doctest: +SKIP
>>> res = model.modes()              # METHOD of the subcase        # doctest: +SKIP
>>> res.frequencies_hz, res.shapes.shape                            # doctest: +SKIP
>>> model.update_properties(properties={201: new_pbar})            # doctest: +SKIP
>>> res2 = model.modes()             # only changed elements recomputed

DOF sets (NASTRAN's)
--------------------
- g-set: 6 DOFs per GRID, grids in ascending id, components ``[T1 T2 T3 R1 R2 R3]``
  in each grid's displacement system (CD). :meth:`FEModel.dof_index` and
  ``dof_map`` give the numbering; mode shapes are returned in this set.
- m-set: dependent DOFs of RBE2/RBAR/RBE3/MPC, eliminated by ``u_g = T u_n``
  (:mod:`~flutterrisk.structures.fe.constraints`).
- s-set: SPC/SPC1 of the subcase (via SPCADD) and GRID PS; then AUTOSPC: DOFs (or
  directions within a grid's translation/rotation triad) with neither stiffness
  nor mass are removed and reported in ``autospc`` (e.g. an unconnected grid).
- o-set/a-set: ASET/ASET1 or OMIT/OMIT1 trigger static (Guyan) condensation to
  the a-set, as NASTRAN does for them; otherwise the a-set is the free set.

Elements: CBAR/CBEAM/CROD/CONROD (:mod:`.elements_1d`), CELAS1/2, CBUSH, CONM2,
CMASS1/2 (:mod:`.springs_masses`), CQUAD4/CTRIA3 (:mod:`.shells`) over PSHELL or
PCOMP (:mod:`.laminate`), CSHEAR (:mod:`.shear`). PARAM WTMASS scales every mass;
PARAM COUPMASS > 0 selects coupled (consistent) element mass, else lumped.

Incremental re-assembly
-----------------------
Element matrices are cached per element type (:class:`~.assembly.ElementGroup`)
and scattered through a fixed CSR pattern (:class:`~.assembly.Assembler`).
:meth:`FEModel.update_properties` (in place) and :meth:`FEModel.with_properties`
(a copy sharing the unchanged data) recompute only the elements whose property,
material or mass card changed and add the difference to the cached g-set data; the
a-set matrices are a cached linear map of those data (``T^T K T`` with the fixed
constraint transformation), so re-assembly costs one sparse mat-vec per matrix.
The Lanczos shift found for one solve is reused by the next solves of the model
and of its variants.

Other API
---------
- :meth:`FEModel.mass_properties` — rigid-body mass matrix, mass, c.g. and inertia
  (NASTRAN's grid point weight generator, PARAM GRDPNT reference).
- :meth:`FEModel.modes` ``(n_modes, method/eigrl, norm, subcase)``, EIGR NORM=POINT
  included; ``FEModel.dense_limit`` sets the size below which LAPACK is used.
- :func:`compute_modes` ``(path, n_modes, subcase, norm)``.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from flutterrisk.errors import DeckError, InputError
from flutterrisk.io.deck_cards import Conrod, Eigr, Eigrl, MassCard, PComp, Property
from flutterrisk.io.material_cards import Material
from flutterrisk.io.nastran import NastranDeck
from flutterrisk.structures.fe.assembly import Assembler, DofMap, ElementGroup
from flutterrisk.structures.fe.eigen import EigenRequest, solve_eigen
from flutterrisk.structures.fe.element_matrices import ElementBuilder, GridGeometry
from flutterrisk.structures.fe.modes import (
    ModesResult,
    eigen_request,
    modes_result,
    point_normalization,
)
from flutterrisk.structures.fe.reduction import (
    AutoSpc,
    ConstraintSets,
    ReductionMap,
    autospc,
    constraint_sets,
    guyan,
    reduction_map,
)

__all__ = ["FEModel", "MassProperties", "ModesResult", "compute_modes"]


@dataclass(frozen=True)
class MassProperties:
    """Rigid-body mass properties (as NASTRAN's grid point weight generator, in mass
    units: WTMASS applied; divide by WTMASS for the f06's weight units).

    Attributes
    ----------
    mo : (6, 6) ndarray
        Rigid-body mass matrix about ``reference`` (basic axes), NASTRAN's [MO].
    mass : float
        Total mass.
    cg : (3,) ndarray
        Centre of gravity (basic).
    inertia : (3, 3) ndarray
        Inertia about the c.g. in basic axes with NASTRAN's I(S) sign convention
        (off-diagonal terms ``+sum m x y``, i.e. the negated tensor products).
    reference : (3,) ndarray
        Reference point (basic).
    """

    mo: np.ndarray
    mass: float
    cg: np.ndarray
    inertia: np.ndarray
    reference: np.ndarray



class FEModel:
    """Structural FE model built from a :class:`~flutterrisk.io.nastran.NastranDeck`.

    Parameters
    ----------
    deck : NastranDeck
    subcase : int, optional
        Subcase whose SPC/MPC/METHOD are used (default: the first).
    spc, mpc : int, optional
        Override the subcase's SPC/MPC set ids (``0`` = none).
    coupled_mass : bool, optional
        Override PARAM COUPMASS.
    wtmass : float, optional
        Override PARAM WTMASS.

    Raises
    ------
    DeckError
        Missing grids, properties, materials, sets; degenerate elements;
        conflicting constraints.
    UnsupportedCardError
        Element types without an implementation.
    """

    def __init__(
        self,
        deck: NastranDeck,
        subcase: int | None = None,
        spc: int | None = None,
        mpc: int | None = None,
        coupled_mass: bool | None = None,
        wtmass: float | None = None,
    ) -> None:
        self.deck = deck
        sc = deck.subcase(subcase) if deck.subcases else None
        self.subcase = sc
        self.spc_id = (sc.spc if sc else None) if spc is None else (spc or None)
        self.mpc_id = (sc.mpc if sc else None) if mpc is None else (mpc or None)
        self.method_id = sc.method if sc else None
        self.coupled = deck.coupled_mass if coupled_mass is None else bool(coupled_mass)
        self.wtmass = deck.wtmass if wtmass is None else float(wtmass)
        if not np.isfinite(self.wtmass) or self.wtmass <= 0:
            raise InputError(f"wtmass must be > 0, got {self.wtmass}")
        self.geometry = GridGeometry.from_deck(deck)
        self.dof_map: DofMap = self.geometry.dof_map
        self._elements = ElementBuilder(
            deck, self.geometry, dict(deck.properties), dict(deck.materials),
            {k: dict(v) for k, v in deck.masses.items()}, self.coupled,
            sc.nsm if sc else None)
        #: property, material and mass cards in use (shared with the element builder)
        self.properties: dict[int, Property] = self._elements.properties
        self.materials: dict[int, Material] = self._elements.materials
        self.masses: dict[str, dict[int, MassCard]] = self._elements.masses
        if sc is not None:
            ck2 = float(deck.param("CK2", 1.0))  # type: ignore[arg-type]
            cm2 = float(deck.param("CM2", 1.0))  # type: ignore[arg-type]
            # M2GG is not scaled by WTMASS (NASTRAN): pre-divide, the assembly multiplies
            self.groups: dict[str, ElementGroup] = self._elements.build_groups(
                sc.k2gg, sc.m2gg, ck2, cm2 / self.wtmass)
        else:
            self.groups = self._elements.build_groups()
        self._assembler = Assembler(list(self.groups.values()), self.dof_map.n_dof)
        self._data: dict[str, np.ndarray] | None = None  # assembled CSR data (cache)
        self._fast: ReductionMap | None = None
        self._sigma_hint: float | None = None  # Lanczos shift of the last solve
        #: analysis-set size up to which the dense LAPACK eigensolver is used
        self.dense_limit = 600  # beyond: shift-invert Lanczos (dense 1434 DOF took 20-40 s)
        self.constraints: ConstraintSets = constraint_sets(deck, self.geometry, self.spc_id,
                                                           self.mpc_id)
        self.spc_dofs = self.constraints.spc_dofs
        self.autospc: list[str] = []
        self._auto: AutoSpc | None = None

    @classmethod
    def from_deck(cls, deck: NastranDeck, subcase: int | None = None, spc: int | None = None,
                  mpc: int | None = None, coupled_mass: bool | None = None,
                  wtmass: float | None = None) -> FEModel:
        """Build the model (see the class parameters)."""
        return cls(deck, subcase=subcase, spc=spc, mpc=mpc, coupled_mass=coupled_mass,
                   wtmass=wtmass)

    def dof_index(self, nid: int, component: int) -> int:
        """g-set index of (grid, component 1..6)."""
        if not self.dof_map.has(nid):
            raise InputError(f"grid {nid} is not in the model")
        return self.dof_map.index(nid, component)

    # ------------------------------------------------------------------ assembly
    def _g_data(self) -> dict[str, np.ndarray]:
        """Assembled g-set CSR data of K and M (cached; WTMASS not applied)."""
        if self._data is None:
            groups = list(self.groups.values())
            self._data = {w: self._assembler.data(groups, w) for w in ("k", "m")}
        return self._data

    def assemble_g(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Stiffness and mass in the g-set (CSR), WTMASS applied to the mass."""
        data = self._g_data()
        k = self._assembler.csr(data["k"].copy())
        m = self._assembler.csr(data["m"].copy())
        if self.wtmass != 1.0:
            m = m * self.wtmass
        return k, m

    def assemble(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Stiffness and mass in the analysis set (a-set), CSR.

        Returns
        -------
        K, M : scipy.sparse.csr_matrix
            ``T^T K_g T`` and ``T^T M_g T`` with ``u_g = T u_a`` (``self.t_ga``).
        """
        if self._fast is not None:
            # fixed reduction u_g = T u_a: the a-set data are a fixed linear map of the
            # cached g-set data (one sparse mat-vec per matrix, no sparse products)
            data = self._g_data()
            return self._fast.apply(data["k"]), self._fast.apply(data["m"], self.wtmass)
        kg, mg = self.assemble_g()
        cons = self.constraints
        p = cons.p
        if cons.mpc_free:
            # no MPCs: P only selects the free DOFs (slicing is much cheaper than P^T K P)
            f = cons.f_gdofs
            kf = kg[f][:, f].tocsr()
            mf = mg[f][:, f].tocsr()
        else:
            kf = (p.T @ kg @ p).tocsr()
            mf = (p.T @ mg @ p).tocsr()
        if self._auto is None:
            self._auto = autospc(kf, mf, cons.f_gdofs, self.dof_map)
            self.autospc = list(self._auto.messages)
        ta = self._auto.t
        ka = (ta.T @ kf @ ta).tocsr()
        ma = (ta.T @ mf @ ta).tocsr()
        ka, ma, tg, gd = guyan(ka, ma, self._auto.a_gdofs, cons, self.dof_map)
        self.t_ga: sp.csr_matrix = (p @ ta @ tg).tocsr()
        self.a_gdofs: np.ndarray = gd
        ka = 0.5 * (ka + ka.T)
        ma = 0.5 * (ma + ma.T)
        if not cons.condensed:
            self._fast = reduction_map(self.t_ga, self._assembler)
        return ka.tocsr(), ma.tocsr()

    # ------------------------------------------------------------------ modes
    def eigen_request(self, n_modes: int | None = None,
                      method: Eigrl | Eigr | int | None = None) -> EigenRequest:
        """EigenRequest from an EIGRL/EIGR card (default: the subcase METHOD)."""
        return eigen_request(self.deck, self.method_id, n_modes, method)

    def modes(self, n_modes: int | None = None, method: Eigrl | Eigr | int | None = None,
              norm: str | None = None, subcase: int | None = None,
              eigrl: Eigrl | Eigr | int | None = None) -> ModesResult:
        """Normal modes.

        Parameters
        ----------
        n_modes : int, optional
            Number of lowest modes (overrides the method's ND and range).
        method : Eigrl, Eigr or int, optional
            Eigenvalue method card or its SID (default: the subcase's METHOD, else
            the 20 lowest modes, mass normalised).
        norm : {"MASS", "MAX"}, optional
            Override the normalisation.
        subcase : int, optional
            Use this subcase's METHOD; if its SPC/MPC sets differ from this model's,
            the modes come from a model built for that subcase (same property
            changes applied).
        eigrl : Eigrl, Eigr or int, optional
            Alias of ``method``.

        Returns
        -------
        ModesResult
        """
        if method is None:
            method = eigrl
        if subcase is not None and (self.subcase is None or subcase != self.subcase.id):
            sc = self.deck.subcase(subcase)
            if (sc.spc, sc.mpc) != (self.spc_id, self.mpc_id):
                other = FEModel(self.deck, subcase=subcase, coupled_mass=self.coupled,
                                wtmass=self.wtmass)
                other.dense_limit = self.dense_limit
                # carry the property changes (compared by identity: cards hold arrays)
                ch_p = {k: v for k, v in self.properties.items()
                        if self.deck.properties.get(k) is not v}
                ch_m = {k: v for k, v in self.materials.items()
                        if self.deck.materials.get(k) is not v}
                ch_c = {e: c for n, g in self.masses.items() for e, c in g.items()
                        if self.deck.masses.get(n, {}).get(e) is not c}
                if ch_p or ch_m or ch_c:
                    other.update_properties(ch_p, ch_m, ch_c)
                return other.modes(n_modes, method if method is not None else sc.method, norm)
            if method is None:
                method = sc.method
        req = self.eigen_request(n_modes, method)
        if norm is not None:
            req = replace(req, norm=norm.upper())
        k, m = self.assemble()
        gd = self.a_gdofs

        def describe(i: int) -> str:
            return self.dof_map.describe(int(gd[i])) if i < len(gd) else f"a-set DOF {i}"

        info: dict[str, float | str | None] = {}
        lam, vec = solve_eigen(k, m, req, describe, dense_limit=self.dense_limit,
                               sigma=self._sigma_hint, info=info)
        sigma = info.get("sigma")
        if sigma is not None:
            # reuse the shift for the next solve of this model or its variants (a
            # property change moves the low eigenvalues little; skips the estimate)
            self._sigma_hint = float(sigma)
        point = point_normalization(self.deck, self.method_id, self.dof_map,
                                    method if norm is None else None)
        return modes_result(lam, vec, k, m, self.t_ga, self.dof_map, req.norm, point,
                            self.autospc,
                            None if self.geometry.cd_identity else self.geometry.cd)

    def mass_properties(self, reference: int | np.ndarray | None = None) -> MassProperties:
        """Total mass, c.g. and inertia from the assembled g-set mass matrix.

        Parameters
        ----------
        reference : int or (3,) array_like, optional
            Reference grid id or point (basic); default PARAM GRDPNT if it names a
            grid, else the origin.
        """
        if reference is None:
            gp = self.deck.param("GRDPNT")
            reference = int(gp) if isinstance(gp, int) and gp > 0 else np.zeros(3)
        if isinstance(reference, (int, np.integer)):
            if not self.dof_map.has(int(reference)):
                raise InputError(f"reference grid {reference} is not in the model")
            r0 = self.geometry.xyz[self.geometry.index[int(reference)]]
        else:
            r0 = np.asarray(reference, dtype=float).reshape(3)
        _, mg = self.assemble_g()
        ng = len(self.dof_map.nids)
        rb = np.zeros((6 * ng, 6))
        d = self.geometry.xyz - r0
        for j in range(3):
            e = np.zeros(3)
            e[j] = 1.0
            tr_b = np.tile(e, (ng, 1))                    # translation
            rot_t = np.cross(np.tile(e, (ng, 1)), d)      # rotation: theta x d
            # basic -> each grid's displacement system: u_cd = A^T u_basic
            rb[:, j] = _blocks_to_cd(self.geometry.cd, tr_b, np.zeros((ng, 3)))
            rb[:, 3 + j] = _blocks_to_cd(self.geometry.cd, rot_t, np.tile(e, (ng, 1)))
        mo = rb.T @ (mg @ rb)
        mo = 0.5 * (mo + mo.T)
        mass = float(mo[0, 0])
        if mass <= 0:
            raise DeckError("the model has no mass")
        sc = -mo[:3, 3:] / mass  # = S(c), c = cg - r0
        c = np.array([sc[2, 1], sc[0, 2], sc[1, 0]])
        tensor = mo[3:, 3:] - mass * (c @ c * np.eye(3) - np.outer(c, c))
        inertia = tensor * (2 * np.eye(3) - 1) + 0.0  # NASTRAN I(S): negated products
        return MassProperties(mo, mass, r0 + c, inertia, r0)

    # ------------------------------------------------------------------ updates
    def update_properties(
        self,
        properties: Mapping[int, Property] | None = None,
        materials: Mapping[int, Material] | None = None,
        masses: Mapping[int, MassCard] | None = None,
    ) -> int:
        """Replace property/material/mass cards and recompute the affected elements.

        Parameters
        ----------
        properties : mapping PID -> property card (Pbar, Pbeam, Prod, Pelas, Pbush,
            PShell, PShear), optional
        materials : mapping MID -> Mat1/Mat2/Mat8, optional
        masses : mapping EID -> Conm2/Cmass2, optional (same EIDs as in the deck)

        Returns
        -------
        int
            Number of element matrices recomputed.

        Raises
        ------
        InputError
            Unknown PID/MID/EID (a change must replace an existing card).
        """
        properties = dict(properties or {})
        materials = dict(materials or {})
        masses = dict(masses or {})
        for pid in properties:
            if pid not in self.properties:
                raise InputError(f"property {pid} is not in the model (update_properties "
                                 f"replaces existing cards)")
        for mid in materials:
            if mid not in self.materials:
                raise InputError(f"material {mid} is not in the model")
        self.properties.update(properties)
        self.materials.update(materials)
        mids = set(materials)
        changed_p = set(properties) | self._properties_using(mids)
        count = self._recompute_elements_of(changed_p, mids)
        if masses:
            count += self._replace_masses(masses)
        return count

    def _properties_using(self, mids: set[int]) -> set[int]:
        """PIDs of the properties that reference any of the materials ``mids`` (MIDi
        fields, or a ply of a PCOMP)."""
        out: set[int] = set()
        if not mids:
            return out
        for pid, p in self.properties.items():
            pm = {getattr(p, f, None) for f in ("mid", "mid1", "mid2", "mid3", "mid4")}
            if isinstance(p, PComp):
                pm |= {mid for mid, _, _ in p.plies}
            if pm & mids:
                out.add(pid)
        return out

    def _recompute_elements_of(self, pids: set[int], mids: set[int]) -> int:
        """Recompute every (non-mass) element with a property in ``pids``, and every
        CONROD with a material in ``mids``; returns the number recomputed."""
        count = 0
        for name, cards in self._elements.cards.items():
            if name in ("CONM1", "CONM2", "CMASS2", "CMASS1"):
                continue
            idx = [i for i, c in enumerate(cards)
                   if getattr(c, "pid", None) in pids
                   or (isinstance(c, Conrod) and c.mid in mids)]
            if idx:
                count += self._recompute(name, np.array(idx))
        return count

    def _replace_masses(self, masses: dict[int, MassCard]) -> int:
        """Swap in the mass cards (same type and EID as an existing one) and recompute
        them; returns the number recomputed."""
        count = 0
        for eid, card in masses.items():
            name = type(card).__name__.upper()
            if name not in self._elements.cards:
                raise InputError(f"{name} {eid} is not in the model")
            eids = [c.eid for c in self._elements.cards[name]]
            if eid not in eids:
                raise InputError(f"{name} {eid} is not in the model")
            self._elements.cards[name][eids.index(eid)] = card
            self.masses[name][eid] = card
        for name in {type(c).__name__.upper() for c in masses.values()}:
            idx = [i for i, c in enumerate(self._elements.cards[name]) if c.eid in masses]
            count += self._recompute(name, np.array(idx))
        return count

    def _recompute(self, name: str, idx: np.ndarray) -> int:
        if name in ("CELAS1", "CELAS2", "CMASS1", "CMASS2"):
            for grp in self._elements.scalar_groups(name):
                self.groups[grp.name] = grp
            self._data = None
            return len(idx)
        k, m = self._elements.compute(name, idx)
        if name == "CBUSH":
            assert k is not None
            for gname, members in self._elements.bush_index.items():
                pos = {i: n for n, i in enumerate(members)}
                sel = [n for n, i in enumerate(idx) if i in pos]
                if sel and gname in self.groups:
                    kk = k[sel] if gname == "CBUSH" else k[sel][:, :6, :6]
                    self._set(gname, np.array([pos[idx[s]] for s in sel]), kk, None)
            return len(idx)
        self._set(name, idx, k, m)
        return len(idx)

    def _set(self, gname: str, idx: np.ndarray, k: np.ndarray | None,
             m: np.ndarray | None) -> None:
        """Replace element matrices and update the assembled data by the difference."""
        grp = self.groups[gname]
        if self._data is not None:
            pos = self._assembler.positions(grp, idx).reshape(-1)
            for w, new, old in (("k", k, grp.k), ("m", m, grp.m)):
                if new is not None and old is not None:
                    np.add.at(self._data[w], pos, (new - old[idx]).reshape(-1))
        grp.set_matrices(idx, k, m)

    def with_properties(
        self,
        properties: Mapping[int, Property] | None = None,
        materials: Mapping[int, Material] | None = None,
        masses: Mapping[int, MassCard] | None = None,
    ) -> FEModel:
        """A copy with some cards replaced (this model is unchanged).

        Sparsity pattern, constraints and unchanged element matrices are shared or
        copied, never recomputed.
        """
        new = copy.copy(self)
        new.groups = {k: g.copy() for k, g in self.groups.items()}
        new._elements = self._elements.copy()
        new.properties = new._elements.properties
        new.materials = new._elements.materials
        new.masses = new._elements.masses
        new._data = None if self._data is None else {w: d.copy() for w, d in self._data.items()}
        new.update_properties(properties, materials, masses)
        return new


def _blocks_to_cd(cd: np.ndarray, trans: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """g-set vector from basic translations/rotations per grid (u_cd = A^T u_basic)."""
    t = np.einsum("nji,nj->ni", cd, trans)
    r = np.einsum("nji,nj->ni", cd, rot)
    return np.concatenate([t, r], axis=1).reshape(-1)



def compute_modes(path: str | Path, n_modes: int | None = None, subcase: int | None = None,
                  norm: str | None = None) -> ModesResult:
    """Read a deck and compute its normal modes (the subcase's METHOD by default).

    Parameters
    ----------
    path : str or pathlib.Path
        NASTRAN deck.
    n_modes : int, optional
        Number of lowest modes (overrides the EIGRL/EIGR ND and range).
    subcase : int, optional
        Subcase id (default: the first).
    norm : {"MASS", "MAX"}, optional
        Override the normalisation of the method card.

    Returns
    -------
    ModesResult
        The natural frequencies and g-set mode shapes.
    """
    from flutterrisk.io.nastran import read_deck

    deck = read_deck(path)
    return FEModel.from_deck(deck, subcase=subcase).modes(n_modes=n_modes, norm=norm)
