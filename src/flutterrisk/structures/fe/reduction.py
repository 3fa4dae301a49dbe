"""Constraints and reductions: the g-set -> a-set part of :class:`~.model.FEModel`.

``u_g = P u_f`` eliminates the m-set (RBE2/RBAR/RBE1/RBE3/MPC,
:mod:`~flutterrisk.structures.fe.constraints`) and the s-set (SPC/SPC1 via SPCADD,
GRID PS); AUTOSPC then removes grid directions with neither stiffness nor mass,
and ASET/OMIT trigger static (Guyan) condensation. Each step hands the next a
small frozen record:

- :class:`ConstraintSets` (from the deck, before any matrix exists),
- :class:`AutoSpc` (from the f-set matrices),
- :class:`ReductionMap` (the fixed linear map from cached g-set CSR data to a-set
  CSR data, which makes re-assembly after a property change one sparse mat-vec).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flutterrisk.errors import DeckError
from flutterrisk.io.nastran import NastranDeck
from flutterrisk.structures.fe.assembly import COMPONENT_NAMES, Assembler, DofMap
from flutterrisk.structures.fe.constraints import build_transformation, rigid_equations
from flutterrisk.structures.fe.element_matrices import GridGeometry

__all__ = ["AutoSpc", "ConstraintSets", "ReductionMap", "autospc", "constraint_sets",
           "guyan", "reduction_map"]


@dataclass(frozen=True)
class ConstraintSets:
    """Constraint sets of one subcase (g-set indices).

    Attributes
    ----------
    t_mpc : (n_g, n_n) csr_matrix
        ``u_g = T u_n`` eliminating the dependent (m-set) DOFs.
    independent : (n_n,) ndarray
        g-index of each n-set DOF.
    spc_dofs : ndarray
        g-indices fixed by SPC/SPC1 and GRID PS.
    f_gdofs : (n_f,) ndarray
        g-index of each free (f-set) DOF.
    p : (n_g, n_f) csr_matrix
        ``u_g = P u_f``.
    aset, omit : list of (grid, component)
        ASET/ASET1 and OMIT/OMIT1 entries (Guyan condensation when any).
    """

    t_mpc: sp.csr_matrix
    independent: np.ndarray
    spc_dofs: np.ndarray
    f_gdofs: np.ndarray
    p: sp.csr_matrix
    aset: list[tuple[int, int]]
    omit: list[tuple[int, int]]

    @property
    def mpc_free(self) -> bool:
        """No dependent DOFs: ``P`` only selects the free DOFs."""
        return bool(self.t_mpc.shape[1] == self.t_mpc.shape[0])

    @property
    def condensed(self) -> bool:
        """ASET or OMIT present (static condensation to the a-set)."""
        return bool(self.aset or self.omit)


@dataclass(frozen=True)
class AutoSpc:
    """Null grid directions removed from the f-set.

    Attributes
    ----------
    t : (n_f, n_a) csr_matrix
        ``u_f = t u_a`` (identity columns, plus the dependent part of a null
        direction that is not a single component).
    a_gdofs : ndarray
        g-index of each kept DOF.
    messages : list of str
        One line per removed direction (reported as ``autospc``).
    """

    t: sp.csr_matrix
    a_gdofs: np.ndarray
    messages: list[str]


@dataclass(frozen=True)
class ReductionMap:
    """Linear map from g-set CSR data to a-set CSR data of ``T^T K T`` (``T`` fixed).

    Attributes
    ----------
    gmap : csr_matrix
        ``(nnz_a, nnz_g)``: a-set data = ``gmap @ g-set data``.
    indices, indptr : ndarray
        CSR pattern of the a-set matrix.
    n : int
        a-set size.
    """

    gmap: sp.csr_matrix
    indices: np.ndarray
    indptr: np.ndarray
    n: int

    def apply(self, data: np.ndarray, scale: float = 1.0) -> sp.csr_matrix:
        """a-set CSR matrix of the g-set data ``data`` (times ``scale``)."""
        vals = self.gmap @ data
        if scale != 1.0:
            vals = vals * scale
        return sp.csr_matrix((vals, self.indices, self.indptr), shape=(self.n, self.n))


def constraint_sets(deck: NastranDeck, geometry: GridGeometry, spc_id: int | None,
                    mpc_id: int | None) -> ConstraintSets:
    """m-set elimination, s-set and ASET/OMIT of a subcase.

    Parameters
    ----------
    deck : NastranDeck
        The deck (its SPC, MPC, rigid elements, ASET/OMIT cards).
    geometry : GridGeometry
        Grid positions and displacement systems.
    spc_id, mpc_id : int or None
        The subcase's SPC and MPC set IDs.

    Returns
    -------
    ConstraintSets
        The sets, as g-set indices.

    Raises
    ------
    DeckError
        Unknown grids or components, a DOF both constrained and dependent.
    """
    mpcs = deck.mpc_set(mpc_id)

    def dof(nid: int, comp: int, card: str, eid: int, fld: str) -> int:
        if nid not in geometry.index:
            raise DeckError(f"grid {nid} is not defined", card, eid, fld)
        if not 1 <= comp <= 6:
            raise DeckError(f"component {comp} must be 1..6", card, eid, fld)
        return 6 * geometry.index[nid] + comp - 1

    def xyz(nid: int, card: str, eid: int) -> np.ndarray:
        return geometry.xyz[dof(nid, 1, card, eid, "G") // 6]

    def cd(nid: int) -> np.ndarray:
        return geometry.cd[geometry.index[nid]]

    eqs = rigid_equations(deck.rigid, mpcs, dof, xyz, cd, geometry.dof_map.describe)
    t_mpc, indep = build_transformation(eqs, geometry.dof_map.n_dof)
    spc: dict[int, str] = {}
    for nid, g in deck.grids.items():
        for c in g.ps:
            spc[6 * geometry.index[nid] + c - 1] = f"GRID {nid} PS"
    for nid, comps in deck.spc_set(spc_id):
        for c in comps:
            spc[dof(nid, c, "SPC", spc_id or 0, "G")] = f"SPC {spc_id}"
    dep = set(eqs)
    bad = sorted(set(spc) & dep)
    if bad:
        d = bad[0]
        raise DeckError(
            f"{geometry.dof_map.describe(d)} is constrained by {spc[d]} and dependent in "
            f"{eqs[d][1]} (a DOF cannot be both)", "SPC", spc_id)
    spc_dofs = np.array(sorted(spc), dtype=np.int64)
    keep = ~np.isin(indep, spc_dofs)
    f_gdofs = indep[keep]          # g-index of each f-set DOF
    p = t_mpc[:, np.nonzero(keep)[0]].tocsr()  # u_g = P u_f
    aset = [(n, c) for n, cs in deck.aset for c in cs]
    omit = [(n, c) for n, cs in deck.omit for c in cs]
    for n, c in aset + omit:
        dof(n, c, "ASET" if (n, c) in aset else "OMIT", n, "ID")

    return ConstraintSets(t_mpc, indep, spc_dofs, f_gdofs, p, aset, omit)


def autospc(k: sp.csr_matrix, m: sp.csr_matrix, f_gdofs: np.ndarray, dof_map: DofMap
            ) -> AutoSpc:
    """Transformation removing null (no stiffness, no mass) grid directions.

    Parameters
    ----------
    k, m : csr_matrix
        f-set stiffness and mass.
    f_gdofs : ndarray
        g-index of each f-set DOF.
    dof_map : DofMap
        g-set numbering (for the messages).

    Returns
    -------
    AutoSpc
        The transformation, the kept DOFs and one message per removed direction.
    """
    nf = k.shape[0]
    g = f_gdofs
    block = (g // 6) * 2 + (g % 6) // 3
    local = g % 3
    kc = k.tocoo()
    mc = m.tocoo()
    ub, binv = np.unique(block, return_inverse=True)
    nb = len(ub)
    kb = np.zeros((nb, 3, 3))
    mb = np.zeros((nb, 3, 3))
    for coo, arr in ((kc, kb), (mc, mb)):
        same = binv[coo.row] == binv[coo.col]
        np.add.at(arr, (binv[coo.row[same]], local[coo.row[same]], local[coo.col[same]]),
                  coo.data[same])
    present = np.zeros((nb, 3), dtype=bool)
    present[binv, local] = True
    kscale = np.abs(k.diagonal()).max() if nf else 1.0
    mscale = np.abs(m.diagonal()).max() if nf else 1.0
    kmax = np.abs(kb).max(axis=(1, 2))
    pad = np.where(kmax > 0, kmax, max(kscale, 1.0)) * 1e3
    for c in range(3):
        kb[~present[:, c], c, c] = pad[~present[:, c]]
    w, v = np.linalg.eigh(kb)
    tol_k = 1e-10 * np.maximum(np.abs(w).max(axis=1), 1e-14 * max(kscale, 1e-300))
    rows: list[int] = []
    cols: list[int] = []
    vals: list[float] = []
    removed: set[int] = set()
    pos = -np.ones((nb, 3), dtype=np.int64)
    pos[binv, local] = np.arange(nf)
    msgs: list[str] = []
    cand = np.nonzero((w <= tol_k[:, None]).any(axis=1))[0]
    for bi in cand:
        nulls = v[bi][:, w[bi] <= tol_k[bi]]
        mq = np.einsum("ir,ij,jr->r", nulls, mb[bi], nulls)
        nulls = nulls[:, mq <= 1e-12 * max(mscale, 1e-300)]
        if nulls.shape[1] == 0:
            continue
        _q, _r, piv = _qr_pivot(nulls.T)
        r_ = nulls.shape[1]
        dep_loc = piv[:r_]
        ind_loc = [c for c in range(3) if c not in dep_loc and present[bi, c]]
        nt = nulls.T
        coef = -np.linalg.solve(nt[:, dep_loc], nt[:, ind_loc]) if ind_loc else \
            np.zeros((r_, 0))
        nid = int(dof_map.nids[ub[bi] // 2])
        base = 3 * (ub[bi] % 2)
        for rr, dl in enumerate(dep_loc):
            fi = int(pos[bi, dl])
            removed.add(fi)
            terms = {int(pos[bi, il]): float(coef[rr, q2])
                     for q2, il in enumerate(ind_loc) if abs(coef[rr, q2]) > 1e-12}
            comp = base + dl + 1
            if terms:
                msgs.append(f"grid {nid}: direction "
                            f"{np.round(nulls[:, rr], 4).tolist()} of components "
                            f"{base + 1}-{base + 3} (no stiffness, no mass)")
            else:
                msgs.append(f"grid {nid} component {comp} ({COMPONENT_NAMES[comp - 1]})")
            for fj, cval in terms.items():
                rows.append(fi)
                cols.append(fj)
                vals.append(cval)
    keep = np.array([i for i in range(nf) if i not in removed], dtype=np.int64)
    col_of = -np.ones(nf, dtype=np.int64)
    col_of[keep] = np.arange(len(keep))
    r_all = np.concatenate([keep, np.array(rows, dtype=np.int64)])
    c_all = np.concatenate([np.arange(len(keep)), col_of[np.array(cols, dtype=np.int64)]])
    v_all = np.concatenate([np.ones(len(keep)), np.array(vals, dtype=float)])
    t = sp.csr_matrix((v_all, (r_all, c_all)), shape=(nf, len(keep)))
    return AutoSpc(t, f_gdofs[keep], msgs)

def guyan(k: sp.csr_matrix, m: sp.csr_matrix, gdofs: np.ndarray, cons: ConstraintSets,
          dof_map: DofMap) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.spmatrix, np.ndarray]:
    """Static condensation to the ASET (or all but the OMIT) DOFs.

    Parameters
    ----------
    k, m : csr_matrix
        Stiffness and mass of the DOFs ``gdofs``.
    gdofs : ndarray
        g-index of each of their DOFs.
    cons : ConstraintSets
        The subcase's sets (its ASET/OMIT).
    dof_map : DofMap
        g-set numbering.

    Returns
    -------
    k_a, m_a : csr_matrix
    t : sparse matrix
        ``u = t u_a`` (identity when there is nothing to condense).
    gdofs_a : ndarray
        g-index of each a-set DOF.
    """
    if not cons.aset and not cons.omit:
        return k, m, sp.identity(k.shape[0], format="csr"), gdofs
    n = k.shape[0]
    if cons.aset:
        want = {dof_map.index(nid, c) for nid, c in cons.aset}
        a_mask = np.isin(gdofs, list(want))
        missing = want - set(gdofs[a_mask].tolist())
        if missing:
            d = sorted(missing)[0]
            raise DeckError(f"{dof_map.describe(d)} in ASET is constrained or "
                            f"dependent", "ASET", None)
    else:
        drop = {dof_map.index(nid, c) for nid, c in cons.omit}
        a_mask = ~np.isin(gdofs, list(drop))
    a = np.nonzero(a_mask)[0]
    o = np.nonzero(~a_mask)[0]
    if len(o) == 0:
        return k, m, sp.identity(n, format="csr"), gdofs
    koo = k[o][:, o].tocsc()
    koa = k[o][:, a].toarray()
    try:
        lu = spla.splu(koo)
        goa = -lu.solve(koa)
    except RuntimeError:
        raise DeckError("the omitted set (not in ASET) has a singular stiffness; "
                        "static condensation impossible", "ASET", None) from None
    t = np.zeros((n, len(a)))
    t[a, np.arange(len(a))] = 1.0
    t[o] = goa
    ts = sp.csr_matrix(t)
    kr = (ts.T @ k @ ts).tocsr()
    mr = (ts.T @ m @ ts).tocsr()
    return kr, mr, ts, gdofs[a]

def reduction_map(t: sp.csr_matrix, assembler: Assembler, max_pairs: int = 30_000_000
                  ) -> ReductionMap | None:
    """Map g-set CSR data -> a-set CSR data of ``T^T K T`` (None beyond ``max_pairs``).

    Parameters
    ----------
    t : csr_matrix
        ``u_g = T u_a``.
    assembler : Assembler
        The g-set assembler (its CSR pattern).
    max_pairs : int, optional
        Largest number of (g entry, T pair) products the map may hold.

    Returns
    -------
    ReductionMap or None
        The map, or None when it would exceed ``max_pairs``.
    """
    t = t.tocsr()
    t.sort_indices()
    asm = assembler
    n_a = t.shape[1]
    rows = np.repeat(np.arange(asm.n_dof), np.diff(asm.indptr))
    cols = asm.indices.astype(np.int64)
    rl = np.diff(t.indptr)
    cnt = rl[rows] * rl[cols]
    total = int(cnt.sum())
    if total > max_pairs:
        return None
    ent = np.nonzero(cnt)[0]
    c_e = cnt[ent]
    e = np.repeat(ent, c_e)
    start = np.repeat(np.cumsum(c_e) - c_e, c_e)
    loc = np.arange(total) - start
    nc = rl[cols[e]]
    ti = t.indptr[rows[e]] + loc // nc
    tj = t.indptr[cols[e]] + loc % nc
    key = t.indices[ti].astype(np.int64) * n_a + t.indices[tj]
    w = t.data[ti] * t.data[tj]
    uk, pos = np.unique(key, return_inverse=True)
    gmap = sp.csr_matrix((w, (pos, e)), shape=(len(uk), asm.nnz))
    ptr = np.searchsorted(uk // n_a, np.arange(n_a + 1)).astype(np.int32)
    return ReductionMap(gmap, (uk % n_a).astype(np.int32), ptr, n_a)

def _qr_pivot(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[int]]:
    q, r, piv = sl.qr(a, pivoting=True)
    return q, r, [int(p) for p in piv]
