"""Normal modes: the eigen-solution part of :class:`~.model.FEModel`.

The façade hands over the a-set matrices and the reduction ``u_g = T u_a``; this
module turns an EIGRL/EIGR card into an :class:`~.eigen.EigenRequest`
(:func:`eigen_request`), applies EIGR NORM=POINT (:func:`point_normalization`) and
packs the solution of :func:`~.eigen.solve_eigen` into a :class:`ModesResult`
(:func:`modes_result`: g-set shapes, generalised mass and stiffness, the
rigid-body/mechanism report).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from flutterrisk.errors import DeckError, InputError, UnsupportedCardError
from flutterrisk.io.deck_cards import Eigr, Eigrl
from flutterrisk.io.nastran import NastranDeck
from flutterrisk.modal import ModalModel
from flutterrisk.structures.fe.assembly import DofMap
from flutterrisk.structures.fe.eigen import DENSE_METHODS, EigenRequest

__all__ = ["ModesResult", "eigen_request", "modes_result", "point_normalization"]


@dataclass
class ModesResult:
    """Normal modes of an FE model.

    Attributes
    ----------
    frequencies_hz : (n,) ndarray
        ``sqrt(|lambda|) / 2 pi`` [Hz] (NASTRAN's CYCLES).
    eigenvalues : (n,) ndarray
        ``lambda = omega^2`` [rad^2/s^2].
    shapes : (n_g, n) ndarray
        Mode shapes in the g-set (every grid, 6 components in its CD system).
    generalized_mass, generalized_stiffness : (n,) ndarray
        ``phi^T M phi`` and ``phi^T K phi``.
    dof_map : DofMap
        g-set numbering.
    normalization : str
        ``"MASS"`` or ``"MAX"``.
    autospc : list of str
        DOFs removed by AUTOSPC.
    zero_modes : list of str
        Zero-frequency modes (rigid-body motions, or mechanisms in a model meant to be
        constrained) with their dominant DOFs.
    grid_axes : (n_grid, 3, 3) ndarray, optional
        ``u_basic = grid_axes[i] @ u_cd`` for each grid of :attr:`dof_map` (its
        displacement system); None means every CD is the basic system. Used by
        :meth:`basic_shapes`.

    Notes
    -----
    Satisfies :class:`flutterrisk.modal.ModeSet` (frequencies, generalised mass
    and stiffness, :meth:`modal_model`), as :class:`~flutterrisk.structures.beam.BeamModes`
    does; see "Modes containers" in docs/DESIGN.md.
    """

    frequencies_hz: np.ndarray
    eigenvalues: np.ndarray
    shapes: np.ndarray
    generalized_mass: np.ndarray
    generalized_stiffness: np.ndarray
    dof_map: DofMap
    normalization: str = "MASS"
    autospc: list[str] = field(default_factory=list)
    zero_modes: list[str] = field(default_factory=list)
    grid_axes: np.ndarray | None = field(default=None, repr=False)

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return len(self.frequencies_hz)

    def shape(self, nid: int, component: int) -> np.ndarray:
        """(n,) modal displacement of a grid component in every mode."""
        return self.shapes[self.dof_map.index(nid, component)]

    def basic_shapes(self, nids: Sequence[int]) -> np.ndarray:
        """Translations and rotations of grids ``nids`` in the basic system.

        Returns
        -------
        ndarray
            ``(len(nids), 6, n_modes)``: components T1-T3, R1-R3 in basic axes.

        Raises
        ------
        InputError
            A grid that is not in the model.
        """
        ids = np.asarray(nids, dtype=np.int64).reshape(-1)
        missing = [int(g) for g in ids if not self.dof_map.has(int(g))]
        if missing:
            raise InputError(f"grid {missing[0]} is not in the model")
        rows = self.dof_map.grid_dofs(ids)                      # (ng, 6)
        loc = self.shapes[rows]                                 # (ng, 6, n)
        if self.grid_axes is None:
            return np.array(loc, dtype=float)
        pos = np.searchsorted(self.dof_map.nids, ids)
        a = self.grid_axes[pos]                                 # (ng, 3, 3)
        # matmul (not einsum): bit for bit the per-grid ``A @ u`` the deck path used
        # before (DeckModes.grid_shapes), so flutter results did not move
        return np.concatenate([a @ loc[:, :3], a @ loc[:, 3:]], axis=1)

    def subset(self, idx: Sequence[int] | np.ndarray) -> ModesResult:
        """Modes ``idx`` (0-based, in the given order)."""
        ii = np.asarray(idx, dtype=int).reshape(-1)
        return replace(self, frequencies_hz=self.frequencies_hz[ii],
                       eigenvalues=self.eigenvalues[ii], shapes=self.shapes[:, ii],
                       generalized_mass=self.generalized_mass[ii],
                       generalized_stiffness=self.generalized_stiffness[ii],
                       autospc=list(self.autospc), zero_modes=list(self.zero_modes))

    def modal_model(self, n_modes: int | None = None) -> ModalModel:
        """:class:`flutterrisk.modal.ModalModel` (diagonal generalised M and K)."""
        n = self.n_modes if n_modes is None else int(n_modes)
        return ModalModel(
            np.diag(self.generalized_mass[:n]), np.diag(self.generalized_stiffness[:n]),
            mode_names=tuple(f"mode {i + 1} ({f:.4g} Hz)"
                             for i, f in enumerate(self.frequencies_hz[:n])),
            frequencies_hz=self.frequencies_hz[:n], mode_shapes=self.shapes[:, :n],
        )



def eigen_request(deck: NastranDeck, method_id: int | None, n_modes: int | None = None,
                  method: Eigrl | Eigr | int | None = None) -> EigenRequest:
    """EigenRequest from an EIGRL/EIGR card (default: the card ``method_id``).

    Parameters
    ----------
    deck : NastranDeck
        Holds the method cards.
    method_id : int, optional
        The subcase's METHOD, used when ``method`` is None.
    n_modes : int, optional
        Number of lowest modes (overrides the card's ND and range).
    method : Eigrl, Eigr or int, optional
        Card or its SID.

    Returns
    -------
    EigenRequest
        Which modes to extract (number, frequency range [Hz], normalisation).
    """
    if isinstance(method, int):
        method = deck.method(method)
    if method is None and method_id is not None:
        method = deck.method(method_id)
    if method is None:
        return EigenRequest(n_modes=n_modes if n_modes is not None else 20)
    if isinstance(method, Eigrl):
        req = EigenRequest(method.nd, method.v1, method.v2, method.norm)
    else:
        if method.method not in DENSE_METHODS | {"LAN", "AGIV", "SINV", "INV", "MHOU"}:
            raise UnsupportedCardError(f"EIGR method {method.method!r}", "EIGR",
                                       method.sid, "METHOD")
        nd = method.nd if method.nd is not None else method.ne
        dense = method.method in DENSE_METHODS
        req = EigenRequest(nd, method.f1, None if (dense and nd) else method.f2,
                           method.norm if method.norm in ("MASS", "MAX") else "MASS", dense)
    if req.n_modes is None and req.f_max is None:
        req = replace(req, n_modes=20)
    if n_modes is not None:
        req = replace(req, n_modes=int(n_modes), f_max=None)
    return req


def point_normalization(deck: NastranDeck, method_id: int | None, dof_map: DofMap,
                        method: Eigrl | Eigr | int | None) -> int | None:
    """g-set index of an EIGR NORM=POINT component (None otherwise).

    Parameters
    ----------
    deck : NastranDeck
        Holds the method cards.
    method_id : int or None
        The subcase's METHOD, used when ``method`` is None.
    dof_map : DofMap
        g-set numbering.
    method : Eigrl, Eigr, int or None
        Card or its SID.

    Returns
    -------
    int or None
        The g-set index of the EIGR's G, C; None unless the card is an EIGR with
        NORM=POINT.

    Raises
    ------
    DeckError
        NORM=POINT without an existing grid G or a component C in 1..6.
    """
    if isinstance(method, int):
        method = deck.method(method)
    if method is None and method_id is not None:
        method = deck.method(method_id)
    if not isinstance(method, Eigr) or method.norm != "POINT":
        return None
    if method.g is None or method.c is None or not dof_map.has(method.g) \
            or not 1 <= method.c <= 6:
        raise DeckError(f"NORM=POINT needs an existing grid G and component C, got "
                        f"G={method.g}, C={method.c}", "EIGR", method.sid, "G/C")
    return dof_map.index(method.g, method.c)


def modes_result(lam: np.ndarray, vec: np.ndarray, k: sp.csr_matrix, m: sp.csr_matrix,
                 t_ga: sp.csr_matrix, dof_map: DofMap, norm: str, point: int | None,
                 autospc: list[str], grid_axes: np.ndarray | None = None) -> ModesResult:
    """Pack an a-set eigen-solution as g-set :class:`ModesResult`.

    Parameters
    ----------
    lam, vec : ndarray
        Eigenvalues [rad^2/s^2] and a-set vectors (normalised per ``norm``).
    k, m : csr_matrix
        a-set stiffness and mass.
    t_ga : csr_matrix
        ``u_g = T u_a``.
    dof_map : DofMap
        g-set numbering.
    norm : str
        Normalisation applied by the solver.
    point : int, optional
        g-set index of an EIGR NORM=POINT component: rescale to unit value there
        (NASTRAN's MAX where the component is zero in a mode).
    autospc : list of str
        DOFs removed by AUTOSPC (copied into the result).
    grid_axes : (n_grid, 3, 3) ndarray, optional
        Grid displacement systems (see :class:`ModesResult`).

    Returns
    -------
    ModesResult
        Frequencies, eigenvalues and g-set mode shapes with their normalisation.
    """
    shapes = np.asarray(t_ga @ vec)
    norm_used = norm
    if point is not None and vec.shape[1]:
        # EIGR NORM=POINT: unit value at (G, C); NASTRAN falls back to MAX where the
        # component is zero in a mode
        val = shapes[point]
        amax = np.abs(vec).max(axis=0)
        ok = np.abs(val) > 1e-12 * amax
        point_scale = np.where(ok, val, amax)
        vec = vec / point_scale
        shapes = shapes / point_scale
        norm_used = "POINT"
    gm = np.einsum("ij,ij->j", vec, m @ vec)
    gk = np.einsum("ij,ij->j", vec, k @ vec)
    zero = []
    scale = float(np.abs(lam).max()) if lam.size else 0.0
    kscale = float(np.abs(k.diagonal()).max()) / max(float(np.abs(m.diagonal()).max()),
                                                     np.finfo(float).tiny)
    for i in np.nonzero(np.abs(lam) <= 1e-8 * max(scale, 1e-6 * kscale))[0]:
        col = np.abs(shapes[:, i])
        top = np.argsort(-col)[:3]
        dom = ", ".join(dof_map.describe(int(j)) for j in top
                        if col[j] > 0.5 * col[top[0]])
        zero.append(f"mode {i + 1} ({lam[i]:.3g} rad^2/s^2): rigid-body motion or "
                    f"mechanism, largest at {dom}")
    return ModesResult(np.sqrt(np.abs(lam)) / (2 * np.pi), lam, shapes, gm, gk,
                       dof_map, norm_used, list(autospc), zero, grid_axes)
