"""Subsonic doublet-lattice method (DLM) for lifting-surface box meshes.

Formulation
-----------
Each box ``s`` of an :class:`~flutterrisk.aero.panels.AeroMesh` carries a line of
acceleration-potential doublets along its 1/4-chord line with a uniform lifting
pressure coefficient ``Cp_s = Delta p_s / q`` (positive along the box normal).
The normalwash at the 3/4-chord collocation point of box ``r`` is

    w_r / U = sum_s D_rs(M, k) Cp_s,                       (AIC, NASTRAN's A_jj)

with ``w_r`` the component along the normal of box ``r`` of the velocity the
fluid must have there (``w / U = dh/dx + i (k / b) h`` for a normal
displacement ``h``). ``D = D0 + (D - D0)``:

- ``D0`` (steady) is the vortex lattice: one horseshoe vortex per box, bound on
  the 1/4-chord line, trailing to ``x = +inf``, circulation ``U c_s Cp_s / 2``,
  Prandtl-Glauert stretching ``x -> x / beta`` (Hedman 1965); so ``k -> 0`` is a
  VLM exactly;
- the increment uses Landahl's kernel with the steady kernel subtracted
  (Rodden, Giesing & Kalman 1971), the Desmarais 12-term approximation of the
  integrals ``I1, I2``, the quartic span-wise fit of the numerator on five points
  of each doublet line (Rodden, Taylor & McIntosh 1998), integrated in closed
  form for receivers near the line and by 12-point Gauss-Legendre quadrature
  farther than two semi-widths; receivers with ``|z| <= 0.001 e`` are coplanar.
  ``kernel="parabolic"`` selects the older three-point parabolic fit with
  Laschka's 11-term integral approximation (Rodden, Giesing & Kalman 1971), which
  is what the MSC.Nastran of the shipped validation f06 uses: with it our Q_hh
  of bah_plane reproduces NASTRAN's OUTPUT4 QHH to ~1e-6 at every k (the quartic
  differs from it by 0.6 % at k = 0.5 and 10 % at k = 5, where 10 chordwise
  boxes no longer resolve the wave). The integration of the fitted numerator
  is exact for either fit.

Reduced frequency is NASTRAN's ``k = omega b / U`` with the reference semichord
``b`` (``REFC / 2``). Symmetry about the ``x-z`` plane (AERO/AEROS ``SYMXZ``)
adds the image mesh: ``D = D(real) + symmetry * D(image)`` with
``symmetry = +1`` (symmetric motion), ``-1`` (antisymmetric) or ``0`` (none).

NASTRAN uses the same normalisation (``w_j = A_jj f_j / q``, ``Q_jj = A_jj^-1``,
``f_j / q = Cp``); the sign of the downwash differs only by the convention of
``D1JK/D2JK``, which :mod:`flutterrisk.aero.qhh` forms consistently with ours.
"""

from __future__ import annotations

import os
from collections import OrderedDict
from typing import Literal

import numpy as np

from flutterrisk.aero import _dlm_reference as _ref
from flutterrisk.aero.panels import AeroMesh
from flutterrisk.errors import InputError

__all__ = [
    "KERNELS",
    "Kernel",
    "aic_matrices",
    "aic_matrix",
    "lift_coefficient_slope",
    "pressure_coefficients",
    "steady_aic",
]


Backend = Literal["numba", "numpy"]
Kernel = Literal["quartic", "parabolic"]
KERNELS = ("quartic", "parabolic")

# numba's OpenMP workers spin-wait after every parallel region by default (libgomp's
# active policy). On a shared, oversubscribed machine that doubled the CPU time of an
# AIC (228 boxes with symmetry: 0.116 s CPU against 0.057 s with PASSIVE, load 12 on
# 2 cores, measured). Ask for passive waiting unless the user chose a policy; it must
# be set before libgomp is loaded (first parallel numba call), hence at import.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: steady (k = 0) parts reused across reduced frequencies: (mesh, image?, M, backend) -> D0
_STEADY: OrderedDict[tuple[str, bool, float, str], np.ndarray] = OrderedDict()
_STEADY_MAX = 16


def _check(mach: float, k: float, semichord: float, symmetry: int) -> tuple[float, float, int]:
    m = float(mach)
    if not np.isfinite(m) or m < 0.0 or m >= 1.0:
        raise InputError(f"mach must be in [0, 1) for the subsonic doublet-lattice method, "
                         f"got {mach!r}")
    kk = float(k)
    if not np.isfinite(kk) or kk < 0.0:
        raise InputError(f"reduced frequency k must be finite and >= 0, got {k!r}")
    b = float(semichord)
    if not np.isfinite(b) or b <= 0.0:
        raise InputError(f"semichord must be finite and > 0, got {semichord!r}")
    if symmetry not in (-1, 0, 1):
        raise InputError(f"symmetry must be -1 (antisymmetric), 0 (none) or +1 "
                         f"(symmetric), got {symmetry!r}")
    return m, kk / b, int(symmetry)


def _check_symmetry_plane(mesh: AeroMesh) -> None:
    """Boxes lying in the plane y = 0 coincide with their images: refuse them."""
    scale = max(1.0, float(np.max(np.abs(mesh.corners))))
    on_plane = np.all(np.abs(mesh.corners[:, :, 1]) <= 1e-9 * scale, axis=1)
    if np.any(on_plane):
        b = int(np.argmax(on_plane))
        raise InputError(f"box {int(mesh.box_ids[b])} (CAERO1 {int(mesh.panel_ids[b])}) lies "
                         f"in the XZ symmetry plane and coincides with its image; analyse "
                         f"the surface without symmetry (SYMXZ = 0) or leave it out")


def _ro(a: np.ndarray) -> np.ndarray:
    """C-contiguous float64 read-only view: one numba signature whatever the caller's
    array flags (numba types read-only and writable arrays differently, and a second
    signature would cost a full compilation of the kernel)."""
    v = np.ascontiguousarray(a, dtype=np.float64).view()
    v.setflags(write=False)
    return v


def _arrays(m: AeroMesh) -> tuple[np.ndarray, ...]:
    return _ro(m.doublet_p1), _ro(m.doublet_p3), _ro(m.chord)


def _steady_cached(mesh: AeroMesh, image: bool, mach: float, backend: Backend) -> np.ndarray:
    """Read-only ``D0`` of ``mesh`` (or of its XZ image as senders), memoised: the steady
    part does not depend on k, so a table over k computes it once per Mach number."""
    key = (mesh.fingerprint(), image, float(mach), backend)
    d = _STEADY.get(key)
    if d is None:
        d = _steady(mesh, mesh.mirrored_xz() if image else mesh, mach, backend)
        d.setflags(write=False)
        _STEADY[key] = d
        while len(_STEADY) > _STEADY_MAX:
            _STEADY.popitem(last=False)
    else:
        _STEADY.move_to_end(key)
    return d


def _steady(mesh: AeroMesh, senders: AeroMesh, mach: float, backend: Backend) -> np.ndarray:
    p1, p3, c = _arrays(senders)
    coll = _ro(mesh.collocation)
    nrm = _ro(mesh.normal)
    if backend == "numba":
        from flutterrisk.aero import _dlm_kernels

        return _dlm_kernels.vlm_matrix(coll, nrm, p1, p3, c, mach)
    return _ref.vlm_matrix(coll, nrm, p1, p3, c, mach)


def _increment(mesh: AeroMesh, senders: AeroMesh, mach: float, kdim: float,
               backend: Backend, kernel: Kernel = "quartic") -> np.ndarray:
    p1, p3, c = _arrays(senders)
    coll = _ro(mesh.collocation)
    gam = _ro(mesh.dihedral)
    if backend == "numba":
        from flutterrisk.aero import _dlm_kernels

        return _dlm_kernels.dlm_increment_matrix(coll, gam, p1, p3, c, mach, kdim,
                                                 *_dlm_kernels.kernel_arrays(kernel))
    return _ref.dlm_increment_matrix(coll, gam, p1, p3, c, mach, kdim, kernel)


def steady_aic(mesh: AeroMesh, mach: float, symmetry: int = 0,
               backend: Backend = "numba") -> np.ndarray:
    """Vortex-lattice normalwash matrix ``D0`` (real, ``(n, n)``): the ``k = 0`` AIC.

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh in the aerodynamic frame.
    mach : float
        Mach number, ``0 <= M < 1``.
    symmetry : {-1, 0, 1}
        XZ-plane symmetry (see the module docstring).
    backend : {"numba", "numpy"}
        Kernel implementation (the NumPy one is the slow reference).

    Returns
    -------
    numpy.ndarray
        ``D0``, ``(n, n)`` real.
    """
    m, _, sym = _check(mach, 0.0, 1.0, symmetry)
    if sym:
        _check_symmetry_plane(mesh)
    d = np.array(_steady_cached(mesh, False, m, backend))
    if sym:
        d += sym * _steady_cached(mesh, True, m, backend)
    return d


def aic_matrix(mesh: AeroMesh, mach: float, k: float, semichord: float, symmetry: int = 0,
               backend: Backend = "numba", kernel: Kernel = "quartic") -> np.ndarray:
    """Doublet-lattice AIC ``D(M, k)``: ``w / U = D Cp`` (complex ``(n, n)``).

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh in the aerodynamic frame (``x`` downstream).
    mach : float
        Mach number, ``0 <= M < 1``.
    k : float
        Reduced frequency ``omega b / U`` (NASTRAN's), >= 0.
    semichord : float
        Reference semichord ``b`` [length of the mesh], > 0.
    symmetry : {-1, 0, 1}
        XZ-plane symmetry: +1 symmetric, -1 antisymmetric, 0 none.
    backend : {"numba", "numpy"}
        Kernel implementation.
    kernel : {"quartic", "parabolic"}
        Span-wise fit of the incremental kernel: Rodden et al. 1998 (default) or
        1971 (NASTRAN-compatible, see the module docstring).

    Returns
    -------
    (n, n) ndarray of complex
        Row ``r``: normalwash ``w_r / U`` at receiver ``r`` per unit ``Cp`` of each box.
    """
    m, kdim, sym = _check(mach, k, semichord, symmetry)
    if backend not in ("numba", "numpy"):
        raise InputError(f"backend must be 'numba' or 'numpy', got {backend!r}")
    if kernel not in KERNELS:
        raise InputError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    if sym:
        _check_symmetry_plane(mesh)
    d = _steady_cached(mesh, False, m, backend).astype(complex)
    if kdim > 0.0:
        d += _increment(mesh, mesh, m, kdim, backend, kernel)
    if sym:
        img = mesh.mirrored_xz()
        di = _steady_cached(mesh, True, m, backend).astype(complex)
        if kdim > 0.0:
            di += _increment(mesh, img, m, kdim, backend, kernel)
        d += sym * di
    if not np.all(np.isfinite(d)):
        r, s = np.argwhere(~np.isfinite(d))[0]
        raise InputError(f"AIC is not finite for receiver box {int(mesh.box_ids[r])} and "
                         f"sending box {int(mesh.box_ids[s])}: a collocation point lies on a "
                         f"doublet line edge (check overlapping CAERO1 panels)")
    return d


def aic_matrices(mesh: AeroMesh, mach: float, reduced_frequencies: np.ndarray | list[float],
                 semichord: float, symmetry: int = 0, backend: Backend = "numba",
                 kernel: Kernel = "quartic") -> np.ndarray:
    """:func:`aic_matrix` at several reduced frequencies, ``(n_k, n, n)`` complex.

    Same values as one :func:`aic_matrix` call per ``k``; with the numba backend the
    k-independent work of every box pair (geometry, the steady kernel, the
    exponentials of the ``I1, I2`` approximation, the span integrals) is shared by
    all ``k`` (measured: bah_plane's 15 MKAERO k with symmetry 0.42 s CPU against
    0.85 s for 15 calls; a planar 1000-box wing at 4 k, 20 % less). ``k`` are taken in
    chunks that keep the work array under about 64 MB.

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh in the aerodynamic frame.
    mach : float
        Mach number, ``0 <= M < 1``.
    reduced_frequencies : array_like
        The ``k = omega b / U``.
    semichord : float
        ``b`` [length].
    symmetry : {-1, 0, 1}
        XZ-plane symmetry.
    backend : {"numba", "numpy"}
        Kernel implementation.
    kernel : {"quartic", "parabolic"}
        Approximation of the oscillatory kernel (:data:`KERNELS`).

    Returns
    -------
    numpy.ndarray
        ``(n_k, n, n)`` complex AICs, in the order of ``reduced_frequencies``.
    """
    ks = np.asarray(reduced_frequencies, dtype=float).reshape(-1)
    if ks.size == 0:
        raise InputError("reduced_frequencies is empty")
    if backend != "numba" or ks.size == 1:
        return np.array([aic_matrix(mesh, mach, float(k), semichord, symmetry, backend, kernel)
                         for k in ks])
    m, _, sym = _check(mach, float(np.min(ks)), semichord, symmetry)
    for k in ks:
        _check(mach, k, semichord, symmetry)
    if kernel not in KERNELS:
        raise InputError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    if sym:
        _check_symmetry_plane(mesh)
    from flutterrisk.aero import _dlm_kernels

    n = mesh.n_boxes
    out = np.empty((ks.size, n, n), dtype=complex)
    out[:] = _steady_cached(mesh, False, m, backend)
    if sym:
        out += sym * _steady_cached(mesh, True, m, backend)
    coll = _ro(mesh.collocation)
    gam = _ro(mesh.dihedral)
    karr = _dlm_kernels.kernel_arrays(kernel)
    kd = ks / float(semichord)
    pos = np.flatnonzero(kd > 0.0)
    chunk = max(1, int(64e6 // (16 * n * n)))
    senders = [(mesh, 1.0)] + ([(mesh.mirrored_xz(), float(sym))] if sym else [])
    for lo in range(0, pos.size, chunk):
        idx = pos[lo:lo + chunk]
        for snd, f in senders:
            p1, p3, c = _arrays(snd)
            out[idx] += f * _dlm_kernels.dlm_increment_matrices(
                coll, gam, p1, p3, c, m, np.ascontiguousarray(kd[idx]), *karr)
    if not np.all(np.isfinite(out)):
        j, r, s = np.argwhere(~np.isfinite(out))[0]
        raise InputError(f"AIC is not finite for receiver box {int(mesh.box_ids[r])} and "
                         f"sending box {int(mesh.box_ids[s])} at k = {ks[j]:g}: a "
                         f"collocation point lies on a doublet line edge (check overlapping "
                         f"CAERO1 panels)")
    return out


def pressure_coefficients(mesh: AeroMesh, mach: float, k: float, semichord: float,
                          downwash: np.ndarray, symmetry: int = 0,
                          aic: np.ndarray | None = None) -> np.ndarray:
    """Lifting pressure coefficients ``Cp = D^-1 (w / U)`` on each box.

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh in the aerodynamic frame.
    mach, k, semichord : float
        Mach number, reduced frequency and ``b`` [length].
    downwash : (n,) or (n, m) array_like
        Normalwash ``w / U`` at the collocation points (complex allowed).
    symmetry : {-1, 0, 1}
        XZ-plane symmetry.
    aic : ndarray, optional
        A precomputed :func:`aic_matrix` (otherwise computed).

    Returns
    -------
    ndarray of complex
        ``Cp`` with the shape of ``downwash``.
    """
    w = np.asarray(downwash, dtype=complex)
    if w.shape[0] != mesh.n_boxes:
        raise InputError(f"downwash has {w.shape[0]} rows, the mesh has {mesh.n_boxes} boxes")
    d = aic_matrix(mesh, mach, k, semichord, symmetry) if aic is None else aic
    return np.linalg.solve(d, w)


def lift_coefficient_slope(mesh: AeroMesh, mach: float, reference_area: float | None = None,
                           symmetry: int = 0) -> float:
    """Steady ``dC_L / d alpha`` [1/rad] of the mesh (horizontal boxes, uniform alpha).

    For ``symmetry = +1`` the mesh is a half model and the result is that of the
    full configuration (lift and area both doubled).

    Parameters
    ----------
    mesh : AeroMesh
        Box mesh in the aerodynamic frame.
    mach : float
        Mach number.
    reference_area : float, optional
        Reference area (default: the boxes' planform area).
    symmetry : {-1, 0, 1}
        XZ-plane symmetry.

    Returns
    -------
    float
        ``dC_L / d alpha`` [1/rad].
    """
    d = steady_aic(mesh, mach, symmetry)
    # alpha nose-up: surface h = -alpha x, so w/U = -alpha on boxes with normal +z
    w = -mesh.normal[:, 2]
    cp = np.linalg.solve(d, w)
    lift = float(np.sum(cp * mesh.area * mesh.normal[:, 2]))
    s = float(np.sum(mesh.area)) if reference_area is None else float(reference_area)
    return lift / s
