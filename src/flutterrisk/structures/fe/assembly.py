"""Sparse assembly with a cached sparsity pattern and scatter map.

An :class:`ElementGroup` holds the element matrices of one element type as dense
stacks ``(ne, nd, nd)`` already in the g-set frames (the grids' displacement
systems) together with their g-set DOF indices ``(ne, nd)``. The
:class:`Assembler` computes once the CSR pattern of the union of all groups and,
for every stored element entry, its position in the CSR data array; assembly is
then one ``np.bincount`` per matrix, and after a property change only the changed
element matrices are recomputed (:meth:`ElementGroup.set_matrices`) and the data
array is rebuilt from the cache, reusing the pattern.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = ["Assembler", "DofMap", "ElementGroup"]

COMPONENT_NAMES = ("T1", "T2", "T3", "R1", "R2", "R3")


@dataclass
class DofMap:
    """g-set numbering: 6 DOFs per grid, grids in ascending id order.

    Attributes
    ----------
    nids : (n_grid,) ndarray of int
        Grid ids, ascending.
    """

    nids: np.ndarray
    _pos: dict[int, int] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.nids = np.asarray(self.nids, dtype=np.int64)
        self._pos = {int(n): i for i, n in enumerate(self.nids)}

    @property
    def n_dof(self) -> int:
        """Number of g-set DOFs."""
        return 6 * len(self.nids)

    def has(self, nid: int) -> bool:
        """True if grid ``nid`` exists."""
        return int(nid) in self._pos

    def index(self, nid: int, component: int) -> int:
        """g-set index of (grid, component 1..6); KeyError if the grid is unknown."""
        if not 1 <= int(component) <= 6:
            raise ValueError(f"component must be 1..6, got {component}")
        return 6 * self._pos[int(nid)] + int(component) - 1

    def grid_dofs(self, nids: np.ndarray) -> np.ndarray:
        """(n, 6) g-set indices of the grids ``nids``."""
        pos = np.array([self._pos[int(n)] for n in np.ravel(nids)], dtype=np.int64)
        return (6 * pos[:, None] + np.arange(6)[None, :]).reshape(*np.shape(nids), 6)

    def label(self, index: int) -> tuple[int, int]:
        """(grid id, component 1..6) of a g-set index."""
        return int(self.nids[index // 6]), int(index % 6) + 1

    def describe(self, index: int) -> str:
        """``"grid 12 component 3 (T3)"``."""
        nid, c = self.label(index)
        return f"grid {nid} component {c} ({COMPONENT_NAMES[c - 1]})"


@dataclass
class ElementGroup:
    """Element matrices of one card type in the g-set frames.

    Attributes
    ----------
    name : str
        Card name (``"CBAR"``, ``"CQUAD4"``, ``"CONM2"``...).
    eids : (ne,) ndarray of int
        Element ids.
    dofs : (ne, nd) ndarray of int
        g-set DOF indices of each element's matrix rows.
    k, m : (ne, nd, nd) ndarray or None
        Stiffness and mass (None: the group has no such contribution).
    """

    name: str
    eids: np.ndarray
    dofs: np.ndarray
    k: np.ndarray | None
    m: np.ndarray | None

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return len(self.eids)

    def set_matrices(self, idx: np.ndarray, k: np.ndarray | None,
                     m: np.ndarray | None) -> None:
        """Replace the matrices of the elements at positions ``idx``."""
        if k is not None and self.k is not None:
            self.k[idx] = k
        if m is not None and self.m is not None:
            self.m[idx] = m

    def copy(self) -> ElementGroup:
        """Deep copy of the matrices (DOF indices shared)."""
        return ElementGroup(self.name, self.eids, self.dofs,
                            None if self.k is None else self.k.copy(),
                            None if self.m is None else self.m.copy())


class Assembler:
    """Union sparsity pattern and scatter maps of a list of element groups.

    Parameters
    ----------
    groups : list of ElementGroup
    n_dof : int
        Size of the assembled (g-set) matrices.
    """

    def __init__(self, groups: list[ElementGroup], n_dof: int) -> None:
        self.n_dof = int(n_dof)
        keys = []
        for g in groups:
            nd = g.dofs.shape[1]
            r = np.repeat(g.dofs, nd, axis=1).reshape(-1)
            c = np.tile(g.dofs, (1, nd)).reshape(-1)
            keys.append(r.astype(np.int64) * self.n_dof + c)
        allkeys = np.concatenate(keys) if keys else np.zeros(0, dtype=np.int64)
        # always include the diagonal, so every DOF has a stored entry
        diag = np.arange(self.n_dof, dtype=np.int64) * (self.n_dof + 1)
        uniq, inv = np.unique(np.concatenate([allkeys, diag]), return_inverse=True)
        inv = inv[: len(allkeys)]
        self.nnz = len(uniq)
        rows = uniq // self.n_dof
        self.indices = (uniq % self.n_dof).astype(np.int32)
        self.indptr = np.searchsorted(rows, np.arange(self.n_dof + 1)).astype(np.int32)
        self.slices: dict[str, slice] = {}
        self.scatter = inv
        self._positions: dict[tuple[str, bytes], np.ndarray] = {}
        start = 0
        for g, kk in zip(groups, keys, strict=True):
            self.slices[g.name] = slice(start, start + len(kk))
            start += len(kk)

    def _data(self, groups: list[ElementGroup], which: str) -> np.ndarray:
        parts_idx = []
        parts_val = []
        for g in groups:
            mats = g.k if which == "k" else g.m
            if mats is None:
                continue
            parts_idx.append(self.scatter[self.slices[g.name]])
            parts_val.append(mats.reshape(-1))
        if not parts_idx:
            return np.zeros(self.nnz)
        return np.bincount(np.concatenate(parts_idx), weights=np.concatenate(parts_val),
                           minlength=self.nnz)

    def data(self, groups: list[ElementGroup], which: str) -> np.ndarray:
        """CSR data array of ``"k"`` or ``"m"`` summed over the groups."""
        return self._data(groups, which)

    def positions(self, group: ElementGroup, idx: np.ndarray) -> np.ndarray:
        """(len(idx), nd*nd) CSR data positions of the entries of elements ``idx``."""
        nd2 = group.dofs.shape[1] ** 2
        sl = self.slices[group.name]
        ix = np.ascontiguousarray(idx, dtype=np.int64)
        # A Monte Carlo changes the same elements in every variant: the gather (~8 ms
        # for 850 shells) is kept per (group, element list); read-only, a few entries.
        key = (group.name, ix.tobytes())
        pos = self._positions.get(key)
        if pos is None:
            local = ix[:, None] * nd2 + np.arange(nd2)[None, :]
            pos = self.scatter[sl.start + local]
            pos.setflags(write=False)
            if len(self._positions) >= 32:
                self._positions.pop(next(iter(self._positions)))
            self._positions[key] = pos
        return pos

    def csr(self, data: np.ndarray) -> sp.csr_matrix:
        """CSR matrix with the cached pattern and the given data."""
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.n_dof, self.n_dof))

    def matrix(self, groups: list[ElementGroup], which: str) -> sp.csr_matrix:
        """Assemble ``"k"`` or ``"m"`` of the groups into a CSR matrix (g-set)."""
        return self.csr(self._data(groups, which))
