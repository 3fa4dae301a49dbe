"""Generalised aerodynamic forces ``Q_hh(ik)`` from the doublet lattice, as NASTRAN forms them.

With ``u_k = G_kg Phi`` (box reference-point displacement ``h`` and slope
``s = dh/dx`` per mode, :mod:`flutterrisk.aero.splines`):

- normalwash at the 3/4-chord collocation points (NASTRAN's ``D1JK + ik D2JK``),
  ``w_j / U = s + i (k / b) (h + s c / 4)``;
- pressures ``Cp = D_jj(M, k)^-1 w`` (:func:`flutterrisk.aero.dlm.aic_matrix`);
- forces ``q Cp_j A_j`` along the box normal acting on the doublet line, i.e. at
  ``h - s c / 4`` (NASTRAN's ``S_kj`` lumps them at the reference point with the
  matching moment);
- ``Q_hh = Phi^T G_kg^T S_kj D_jj^-1 (D1 + ik D2) G_kg Phi`` so that the modal
  aerodynamic force is ``q Q_hh(ik) xi`` (METHOD.md [E1], GAFTable convention).

``Phi`` are the modes at the spline grids in the aerodynamic frame, shape
``(6 n_grid, n_modes)`` (T1..R3 per grid, :attr:`SplineMatrix.grid_ids` order).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator, Sequence

import numpy as np

from flutterrisk.aero.aic_cache import AICCache, default_cache
from flutterrisk.aero.dlm import Kernel
from flutterrisk.aero.gaf import GAFTable
from flutterrisk.aero.panels import AeroMesh
from flutterrisk.aero.splines import SplineMatrix
from flutterrisk.errors import InputError

__all__ = [
    "AeroResolutionWarning",
    "box_motion",
    "gaf_table",
    "max_resolved_k",
    "qhh_matrix",
]


_CONTROLLER: list[object] = []


@contextlib.contextmanager
def _one_blas_thread(n: int) -> Iterator[None]:
    """Single-threaded BLAS for small dense solves (n < 2000).

    Multi-threaded OpenBLAS on an oversubscribed machine spins: a 228-box complex
    solve took 0.6 s with 2 threads against 1 ms with one (measured). The
    threadpoolctl controller is built once per process: ``threadpool_limits`` scans the
    process's shared libraries on every call (~4 ms in a run process with numba and
    scipy loaded, 15 calls per ``Q_hh`` table: half the table's cost on tail-gen 2).
    """
    if n >= 2000:
        yield
        return
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    ctl = _CONTROLLER[0]
    if ctl is None:  # pragma: no cover
        yield
        return
    with ctl.limit(limits=1, user_api="blas"):  # type: ignore[attr-defined]
        yield


def box_motion(spl: SplineMatrix, phi: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(h_disp, s_disp, h_force, s_force)``, each ``(n_box, n_modes)``.

    Parameters
    ----------
    spl : SplineMatrix
        Structure-to-boxes interpolation.
    phi : (6 n_grid, n_modes) ndarray
        Modes at the spline grids, aerodynamic frame.

    Returns
    -------
    tuple of ndarray
        Box heave and slope of the displacement spline and of the force spline.
    """
    p = np.asarray(phi, dtype=float)
    if p.ndim != 2 or p.shape[0] != spl.g_disp.shape[1]:
        raise InputError(f"mode shapes at the spline grids must have shape "
                         f"({spl.g_disp.shape[1]}, n_modes), got {p.shape}")
    ud = spl.g_disp @ p
    uf = spl.g_force @ p
    return ud[0::2], ud[1::2], uf[0::2], uf[1::2]


def qhh_matrix(mesh: AeroMesh, aic: np.ndarray, spl: SplineMatrix, phi: np.ndarray, k: float,
               semichord: float, motion: tuple[np.ndarray, ...] | None = None) -> np.ndarray:
    """``Q_hh(ik)`` (complex ``(n_modes, n_modes)``) for one AIC.

    Parameters
    ----------
    mesh : AeroMesh
    aic : (n_box, n_box) ndarray
        ``D_jj(M, k)`` from :func:`flutterrisk.aero.dlm.aic_matrix`.
    spl : SplineMatrix
    phi : (6 n_grid, n_modes) ndarray
        Modes at the spline grids, aerodynamic frame.
    k : float
        Reduced frequency ``omega b / U`` of ``aic``.
    semichord : float
        ``b`` [length].
    motion : tuple, optional
        Precomputed :func:`box_motion` (reuse across k).

    Returns
    -------
    numpy.ndarray
        ``Q_hh(ik)``, ``(n_modes, n_modes)`` complex.
    """
    hd, sd, hf, sf = box_motion(spl, phi) if motion is None else motion
    c4 = 0.25 * mesh.chord[:, None]
    w = sd + 1j * (k / semichord) * (hd + sd * c4)
    with _one_blas_thread(aic.shape[0]):
        cp = np.linalg.solve(aic, w)
    hforce = (hf - sf * c4) * mesh.area[:, None]
    return hforce.T @ cp


def _qhh_from_lu(mesh: AeroMesh, lu: tuple[np.ndarray, np.ndarray], k: float,
                 semichord: float, motion: tuple[np.ndarray, ...]) -> np.ndarray:
    """:func:`qhh_matrix` from the LU factors of the AIC (``scipy.linalg.lu_factor``).

    The AICs are the same for every structural variant, only the modal projection
    changes: with the factors kept (:meth:`AICCache.get_many_lu`) a variant's table
    costs triangular solves instead of one complex LU per k (238 boxes on tail-gen 2:
    ~4 ms -> ~0.2 ms per k). Same arithmetic as the solve up to round-off.
    """
    from scipy.linalg import lu_solve

    hd, sd, hf, sf = motion
    c4 = 0.25 * mesh.chord[:, None]
    w = sd + 1j * (k / semichord) * (hd + sd * c4)
    cp = lu_solve(lu, w, check_finite=False)
    hforce = (hf - sf * c4) * mesh.area[:, None]
    return hforce.T @ cp


class AeroResolutionWarning(UserWarning):
    """The box mesh is too coarse for the highest reduced frequency requested."""


def max_resolved_k(mesh: AeroMesh, semichord: float) -> float:
    """Largest ``k`` the mesh resolves by the usual DLM guideline.

    Box chord ``dx <= 0.08 V / f`` (about 12 boxes per wavelength, MSC's
    Aeroelastic User's Guide), i.e. ``k <= 0.08 * 2 pi * b / dx_max``.

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh.
    semichord : float
        ``b`` [length].

    Returns
    -------
    float
        The largest resolved ``k``.
    """
    return float(0.08 * 2.0 * np.pi * semichord / np.max(mesh.chord))


def gaf_table(mesh: AeroMesh, spl: SplineMatrix, phi: np.ndarray, mach: float,
              reduced_frequencies: Sequence[float] | np.ndarray, semichord: float,
              symmetry: int = 0, cache: AICCache | None = None, name: str = "",
              kernel: Kernel = "quartic") -> GAFTable:
    """:class:`GAFTable` over the (sorted, unique) reduced frequencies at one Mach number.

    AICs come from ``cache`` (the process default when None), so a second call
    for another structure (other ``phi``) costs only the modal projection;
    ``kernel`` is passed to :func:`flutterrisk.aero.dlm.aic_matrix`.

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh in the aerodynamic frame.
    spl : SplineMatrix
        Structure-to-boxes interpolation.
    phi : (6 n_grid, n_modes) ndarray
        Modes at the spline grids, aerodynamic frame.
    mach : float
        Mach number.
    reduced_frequencies : sequence of float
        The ``k`` (sorted and made unique here).
    semichord : float
        ``b`` [length].
    symmetry : {-1, 0, 1}
        XZ-plane symmetry.
    cache : AICCache, optional
        AIC cache (default :func:`flutterrisk.aero.aic_cache.default_cache`).
    name : str
        Label of the table.
    kernel : {"quartic", "parabolic"}
        DLM kernel approximation.

    Returns
    -------
    GAFTable
        ``Q_hh(ik)`` per reduced frequency.
    """
    ks = np.unique(np.asarray(reduced_frequencies, dtype=float))
    if ks.size == 0:
        raise InputError("no reduced frequency given for the GAF table (MKAERO)")
    cache = default_cache() if cache is None else cache
    k_ok = max_resolved_k(mesh, semichord)
    if ks[-1] > k_ok:
        warnings.warn(f"the largest box chord ({np.max(mesh.chord):.4g}) resolves k <= "
                      f"{k_ok:.3g} (box chord <= 0.08 V/f); the table goes to k = "
                      f"{ks[-1]:.3g}: values above are inaccurate unless the flutter "
                      f"solution stays below", AeroResolutionWarning, stacklevel=2)
    motion = box_motion(spl, phi)
    mats = np.empty((ks.size, motion[0].shape[1], motion[0].shape[1]), dtype=complex)
    with _one_blas_thread(mesh.n_boxes):
        lus = cache.get_many_lu(mesh, mach, ks, semichord, symmetry, kernel)
        for i, k in enumerate(ks):
            mats[i] = _qhh_from_lu(mesh, lus[i], float(k), semichord, motion)
    return GAFTable(ks, mats, semichord, mach, name or f"DLM M={mach:g}")
