"""Multipoint constraints: RBE2, RBAR, RBE3 and MPC, eliminated by a transformation.

Every constraint is written as equations ``u_d = sum_i c_i u_i`` for dependent g-set
DOFs ``d`` (DOFs in the grids' displacement systems, as NASTRAN's m-set). Chains
(a DOF that is dependent in one element and independent in another, e.g. a series
of RBARs) are resolved by substitution, then the sparse transformation
``u_g = T u_n`` is built (``T`` is the identity on the independent n-set).

Rigid kinematics in basic: ``u_m = u_n + theta_n x (x_m - x_n)``, ``theta_m =
theta_n``; written in the grids' displacement systems ``T_m^T G T_n``.

RBE3 (interpolation element, as NASTRAN's): the reference grid moves as the
weighted least-squares rigid-body fit of its independent grids,
``u_ref = (S^T W S)^+ S^T W u_ind``, with rotational weights multiplied by the
square of the mean distance of the independent grids from the reference grid
(NASTRAN's characteristic length); only the REFC components are dependent.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
import scipy.sparse as sp

from flutterrisk.errors import DeckError, UnsupportedCardError
from flutterrisk.io.deck_cards import Mpc, Rbar, Rbe1, Rbe2, Rbe3

__all__ = ["Equations", "build_transformation", "rigid_equations"]

#: dependent DOF -> ({independent DOF: coefficient}, source "RBE2 12")
type Equations = dict[int, tuple[dict[int, float], str]]


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rigid_g(dx: np.ndarray) -> np.ndarray:
    """6x6 basic: u_m = G u_n for a rigid link from n to m (dx = x_m - x_n)."""
    g = np.eye(6)
    g[:3, 3:] = -_skew(dx)
    return g


def _block(a: np.ndarray) -> np.ndarray:
    t = np.zeros((6, 6))
    t[:3, :3] = a
    t[3:, 3:] = a
    return t


def rigid_equations(
    rigid: Mapping[int, Rbe1 | Rbe2 | Rbar | Rbe3],
    mpcs: list[Mpc],
    dof: Callable[[int, int, str, int, str], int],
    xyz: Callable[[int, str, int], np.ndarray],
    cd_to_basic: Callable[[int], np.ndarray],
    describe: Callable[[int], str] = lambda i: f"DOF {i}",
) -> Equations:
    """Constraint equations of rigid elements and MPC cards.

    Parameters
    ----------
    rigid : mapping
        RBE2/RBAR/RBE3 by EID.
    mpcs : list of Mpc
        MPC equations of the selected set.
    dof : callable (nid, component, card, eid, field) -> g-set index
        Raises DeckError for an undefined grid.
    xyz : callable (nid, card, eid) -> basic position
    cd_to_basic : callable nid -> (3, 3) matrix ``u_basic = A u_cd``
    describe : callable g-index -> str, optional
        Names a DOF in messages.

    Returns
    -------
    Equations
        ``{dependent DOF: ({independent DOF: coefficient}, source)}`` (g-set indices;
        source e.g. ``"RBE2 12"``).

    Raises
    ------
    DeckError
        A DOF dependent in two elements, a degenerate RBAR/RBE3.
    """
    eqs: Equations = {}

    def add(d: int, terms: dict[int, float], src: str) -> None:
        if d in eqs:
            raise DeckError(
                f"{describe(d)} is dependent in both {eqs[d][1]} and {src} (a DOF may be "
                f"dependent in one constraint only)", src.split()[0], int(src.split()[1]))
        eqs[d] = ({k: v for k, v in terms.items() if v != 0.0}, src)

    for eid, r in sorted(rigid.items()):
        card = type(r).__name__.upper()
        for fld, g in _element_grids(r):
            dof(g, 1, card, eid, fld)  # DeckError naming the field if the grid is missing
        if isinstance(r, Rbe2):
            _rbe2(r, eid, add, dof, xyz, cd_to_basic)
        elif isinstance(r, Rbar):
            _rbar(r, eid, add, dof, xyz, cd_to_basic)
        elif isinstance(r, Rbe1):
            _rbe1(r, eid, add, dof, xyz, cd_to_basic)
        elif isinstance(r, Rbe3):
            _rbe3(r, eid, add, dof, xyz, cd_to_basic)
    for m in mpcs:
        _mpc(m, add, dof)
    return eqs


def _element_grids(r: Rbe1 | Rbe2 | Rbar | Rbe3) -> list[tuple[str, int]]:
    """(field name, grid) of every grid a rigid element connects, for the existence check."""
    if isinstance(r, Rbe2):
        return [("GN", r.gn)] + [("GM", g) for g in r.gm]
    if isinstance(r, Rbar):
        return [("GA", r.ga), ("GB", r.gb)]
    if isinstance(r, Rbe1):
        return [("GNi", g) for g, _ in r.independent] + [("GMi", g) for g, _ in r.dependent]
    return [("REFGRID", r.refgrid)] + [("Gi,j", g) for _, _, gs in r.groups for g in gs]


def _rbe2(r: Rbe2, eid: int, add: Callable, dof: Callable, xyz: Callable,
          cd_to_basic: Callable) -> None:
    """RBE2: the CM components of every GM grid follow the rigid motion of GN."""
    src = f"RBE2 {eid}"
    xn = xyz(r.gn, "RBE2", eid)
    tn = _block(cd_to_basic(r.gn))
    nd = [dof(r.gn, c, "RBE2", eid, "GN") for c in range(1, 7)]
    for gm in r.gm:
        if gm == r.gn:
            raise DeckError("dependent grid equals the independent grid GN", "RBE2",
                            eid, "GM")
        c6 = _block(cd_to_basic(gm)).T @ _rigid_g(xyz(gm, "RBE2", eid) - xn) @ tn
        for c in r.cm:
            d = dof(gm, c, "RBE2", eid, "GM")
            add(d, {nd[k]: float(c6[c - 1, k]) for k in range(6)}, src)


def _rbar(r: Rbar, eid: int, add: Callable, dof: Callable, xyz: Callable,
          cd_to_basic: Callable) -> None:
    """RBAR: the six independent components CNA + CNB fix the rigid motion of the bar;
    the CMA/CMB components are solved for from it."""
    src = f"RBAR {eid}"
    indep = [(r.ga, c) for c in r.cna] + [(r.gb, c) for c in r.cnb]
    if len(indep) != 6:
        raise DeckError(f"CNA + CNB must list six components, got {len(indep)}",
                        "RBAR", eid, "CNA/CNB")
    ta = _block(cd_to_basic(r.ga))
    tb = _block(cd_to_basic(r.gb))
    cab = tb.T @ _rigid_g(xyz(r.gb, "RBAR", eid) - xyz(r.ga, "RBAR", eid)) @ ta
    # [cab, -I] w = 0, w = [u_a(6), u_b(6)]
    a_mat = np.hstack([cab, -np.eye(6)])
    cols = [(r.ga, c) for c in range(1, 7)] + [(r.gb, c) for c in range(1, 7)]
    ii = [cols.index(p) for p in indep]
    oth = [k for k in range(12) if k not in ii]
    dmat = a_mat[:, oth]
    if abs(np.linalg.det(dmat)) < 1e-12:
        raise DeckError("independent components CNA/CNB do not define the rigid "
                        "motion", "RBAR", eid, "CNA/CNB")
    sol = -np.linalg.solve(dmat, a_mat[:, ii])  # w_oth = sol w_indep
    idofs = [dof(g, c, "RBAR", eid, "GA/GB") for g, c in indep]
    dep = {(r.ga, c) for c in r.cma} | {(r.gb, c) for c in r.cmb}
    for row, k in enumerate(oth):
        if cols[k] in dep:
            d = dof(cols[k][0], cols[k][1], "RBAR", eid, "CMA/CMB")
            add(d, {idofs[q]: float(sol[row, q]) for q in range(6)}, src)


def _mpc(m: Mpc, add: Callable, dof: Callable) -> None:
    """MPC ``sum a_i u_i = 0`` as ``u_1 = -sum_{i>1} (a_i / a_1) u_i`` (blank C = 1)."""
    g0, c0, a0 = m.terms[0]
    src = f"MPC {m.sid}"
    d = dof(g0, c0 if c0 else 1, "MPC", m.sid, "G1/C1")
    terms: dict[int, float] = {}
    for g, c, a in m.terms[1:]:
        k = dof(g, c if c else 1, "MPC", m.sid, "Gi/Ci")
        terms[k] = terms.get(k, 0.0) - a / a0
    add(d, terms, src)


def _rbe1(r: Rbe1, eid: int, add: Callable, dof: Callable, xyz: Callable,
          cd_to_basic: Callable) -> None:
    """RBE1: every listed DOF follows the rigid motion q (6, basic, about the first
    independent grid) fixed by the six independent DOFs."""
    if not r.independent:
        raise DeckError("no independent grid", "RBE1", eid, "GN1")
    x0 = xyz(r.independent[0][0], "RBE1", eid)

    def rows(g: int, comps: tuple[int, ...]) -> np.ndarray:
        s6 = _block(cd_to_basic(g)).T @ _rigid_g(xyz(g, "RBE1", eid) - x0)
        return s6[[c - 1 for c in comps]]

    ind_rows = [rows(g, c) for g, c in r.independent]
    a_ind = np.vstack(ind_rows) if ind_rows else np.zeros((0, 6))
    ind_dofs = [dof(g, c, "RBE1", eid, "CNi") for g, cs in r.independent for c in cs]
    if a_ind.shape[0] != 6 or abs(np.linalg.det(a_ind)) < 1e-12 * max(
            1.0, float(np.abs(a_ind).max()) ** 6):
        raise DeckError(f"the independent DOFs ({a_ind.shape[0]}) must be six that fix the "
                        f"rigid-body motion", "RBE1", eid, "CNi")
    inv = np.linalg.inv(a_ind)  # q = inv u_ind
    for g, cs in r.dependent:
        h = rows(g, cs) @ inv
        for k, c in enumerate(cs):
            d = dof(g, c, "RBE1", eid, "CMi")
            add(d, {ind_dofs[q]: float(h[k, q]) for q in range(6)}, f"RBE1 {eid}")


def _rbe3(r: Rbe3, eid: int, add: Callable, dof: Callable, xyz: Callable,
          cd_to_basic: Callable) -> None:
    if r.um:
        raise UnsupportedCardError("RBE3 with UM (moved dependent DOFs) is not supported",
                                   "RBE3", eid, "UM")
    xr = xyz(r.refgrid, "RBE3", eid)
    rows: list[np.ndarray] = []
    weights: list[float] = []
    cols: list[int] = []
    grids = [g for _, _, gs in r.groups for g in gs]
    if not grids:
        raise DeckError("no independent grids", "RBE3", eid, "G1,1")
    dists = [np.linalg.norm(xyz(g, "RBE3", eid) - xr) for g in grids]
    lc = float(np.mean(dists)) if dists else 0.0
    lc2 = lc * lc if lc > 0 else 1.0
    for w, comps, gs in r.groups:
        for g in gs:
            if g == r.refgrid:
                raise DeckError("the reference grid is also an independent grid", "RBE3",
                                eid, "Gi,j")
            a = _block(cd_to_basic(g))
            s6 = a.T @ _rigid_g(xyz(g, "RBE3", eid) - xr)  # u_g(cd) = s6 u_ref(basic)
            for c in comps:
                rows.append(s6[c - 1])
                weights.append(w * (lc2 if c >= 4 else 1.0))
                cols.append(dof(g, c, "RBE3", eid, "Gi,j"))
    s = np.array(rows)
    wv = np.array(weights)
    sw = s.T * wv
    a_mat = sw @ s
    try:
        u, sv, vt = np.linalg.svd(a_mat)
    except np.linalg.LinAlgError:
        raise DeckError("singular weighting", "RBE3", eid, "WT") from None
    tol = sv.max() * 1e-10 if sv.size else 0.0
    good = sv > tol
    pinv = (vt[good].T / sv[good]) @ u[:, good].T
    h = pinv @ sw  # u_ref(basic) = h u_ind
    null = vt[~good]
    tr = _block(cd_to_basic(r.refgrid))
    hc = tr.T @ h
    nullc = null @ tr if null.size else null
    for c in r.refc:
        if null.size and np.abs(nullc[:, c - 1]).max() > 1e-6:
            raise DeckError(
                f"the independent grids and components do not determine reference "
                f"component {c}", "RBE3", eid, "REFC")
        d = dof(r.refgrid, c, "RBE3", eid, "REFGRID")
        add(d, {cols[k]: float(hc[c - 1, k]) for k in range(len(cols))}, f"RBE3 {eid}")


def build_transformation(eqs: Equations, n_g: int) -> tuple[sp.csr_matrix, np.ndarray]:
    """Resolve chained equations and build ``u_g = T u_n``.

    Parameters
    ----------
    eqs : Equations
        Dependent DOF -> (terms, source).
    n_g : int
        Number of g-set DOFs.

    Returns
    -------
    T : (n_g, n_n) scipy.sparse.csr_matrix
    independent : (n_n,) ndarray of int
        The g-set indices of the n-set DOFs, ascending.

    Raises
    ------
    DeckError
        Circular dependency.
    """
    resolved: dict[int, dict[int, float]] = {}
    state: dict[int, int] = {}

    def resolve(d: int, stack: list[int]) -> dict[int, float]:
        if d in resolved:
            return resolved[d]
        if state.get(d) == 1:
            srcs = ", ".join(eqs[s][1] for s in stack[stack.index(d):])
            card, eid = eqs[d][1].split()
            raise DeckError(f"circular rigid/MPC dependency through {srcs}", card, int(eid))
        state[d] = 1
        out: dict[int, float] = {}
        for k, c in eqs[d][0].items():
            if k in eqs:
                for k2, c2 in resolve(k, [*stack, d]).items():
                    out[k2] = out.get(k2, 0.0) + c * c2
            else:
                out[k] = out.get(k, 0.0) + c
        state[d] = 2
        resolved[d] = out
        return out

    for d in eqs:
        resolve(d, [])
    dep = np.array(sorted(eqs), dtype=np.int64)
    indep = np.setdiff1d(np.arange(n_g), dep)
    col_of = -np.ones(n_g, dtype=np.int64)
    col_of[indep] = np.arange(len(indep))
    rows = [indep]
    cols = [np.arange(len(indep))]
    vals = [np.ones(len(indep))]
    for d in dep:
        terms = resolved[int(d)]
        if terms:
            ks = np.fromiter(terms.keys(), dtype=np.int64)
            rows.append(np.full(len(ks), d))
            cols.append(col_of[ks])
            vals.append(np.fromiter(terms.values(), dtype=float))
    t = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n_g, len(indep)),
    )
    return t, indep
