"""Line elements CBAR/CBEAM (PBAR, PBARL, PBEAM), CROD/PROD and CONROD.

All functions work on batches of ``ne`` elements and return matrices in the BASIC
system, 6 DOF per node ordered ``[T1, T2, T3, R1, R2, R3]`` (grid A then grid B).

Bar/beam (NASTRAN CBAR/CBEAM)
-----------------------------
Element axes as NASTRAN's: ``x`` from end A to end B (after the offsets), the
orientation vector ``v`` in the ``x``-``y`` plane, ``z = x cross v``, ``y = z cross x``.
Plane 1 (displacement along ``y``, rotation about ``z``) uses ``I1``, plane 2
(displacement along ``z``, rotation about ``y``) uses ``I2``; ``I12 != 0`` is handled
by bending about the principal axes. Transverse shear flexibility
``phi = 12 E I / (G K A L^2)`` is included when the shear factor ``K1``/``K2`` is
given (PBAR blank: rigid in shear, PBEAM default 1.0), as in NASTRAN. Pin flags
(PA/PB, element axes) are released by static condensation. Offsets (WA/WB) are
rigid links from the grid to the element end.

Mass per unit length ``m = rho A + NSM``: lumped (NASTRAN default, PARAM COUPMASS
< 0) puts ``m L / 2`` on the translations of each end; coupled (COUPMASS > 0) is
the consistent mass of linear axial and cubic transverse interpolation. No
torsional inertia (as NASTRAN's CBAR with the default PARAM BARMASS = 0).

Rod (CROD/CONROD): axial ``E A / L`` and torsion ``G J / L``; mass lumped
``m L / 2`` per translation, or coupled ``m L / 6 [[2, 1], [1, 2]]`` on each
translation.

The NumPy code here is the reference; :mod:`flutterrisk.structures.fe._kernels`
holds the numba versions used in batch assembly.
"""

from __future__ import annotations

import numpy as np

from flutterrisk.errors import DeckError

__all__ = [
    "bar_frames",
    "bar_local_matrices",
    "bar_matrices_batch",
    "offset_transform",
    "rod_matrices_batch",
]


def _unit(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n = np.linalg.norm(v, axis=-1)
    safe = np.where(n > 0, n, 1.0)
    return v / safe[..., None], n


def bar_frames(
    pa: np.ndarray, pb: np.ndarray, v: np.ndarray, eids: np.ndarray | None = None,
    card: str = "CBAR",
) -> tuple[np.ndarray, np.ndarray]:
    """Element axes and lengths of bars.

    Parameters
    ----------
    pa, pb : (ne, 3) ndarray
        End positions (basic), offsets included.
    v : (ne, 3) ndarray
        Orientation vectors (basic).
    eids : (ne,) ndarray, optional
        Element ids used in error messages.
    card : str, optional
        Card name used in error messages.

    Returns
    -------
    R : (ne, 3, 3) ndarray
        Rows are the element x, y, z axes in basic.
    length : (ne,) ndarray
        Lengths between the ends [length].

    Raises
    ------
    DeckError
        Zero length, or ``v`` parallel to the bar axis.
    """
    x, length = _unit(pb - pa)
    ids = np.arange(len(pa)) if eids is None else np.asarray(eids)
    bad = np.nonzero(length <= 1e-12 * np.maximum(1.0, np.abs(pa).max(axis=-1)))[0]
    if bad.size:
        raise DeckError("zero length (GA and GB coincide after offsets)", card,
                        int(ids[bad[0]]), "GA/GB")
    z, nz = _unit(np.cross(x, v))
    bad = np.nonzero(nz <= 1e-9 * np.maximum(np.linalg.norm(v, axis=-1), 1e-300))[0]
    if bad.size:
        raise DeckError("orientation vector (X1-X3 or G0) is parallel to the axis or zero",
                        card, int(ids[bad[0]]), "X1/G0")
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1), length


def _plane_stiffness(ei: np.ndarray, length: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) bending stiffness for (v1, rz1, v2, rz2) (plane 1 sign convention)."""
    L = length
    c = ei / ((1.0 + phi) * L**3)
    k = np.zeros((len(L), 4, 4))
    k[:, 0, 0] = 12.0
    k[:, 0, 1] = 6.0 * L
    k[:, 0, 2] = -12.0
    k[:, 0, 3] = 6.0 * L
    k[:, 1, 1] = (4.0 + phi) * L**2
    k[:, 1, 2] = -6.0 * L
    k[:, 1, 3] = (2.0 - phi) * L**2
    k[:, 2, 2] = 12.0
    k[:, 2, 3] = -6.0 * L
    k[:, 3, 3] = (4.0 + phi) * L**2
    iu = np.triu_indices(4, 1)
    k[:, iu[1], iu[0]] = k[:, iu[0], iu[1]]
    return k * c[:, None, None]


def _plane_mass(m: np.ndarray, length: np.ndarray) -> np.ndarray:
    """(ne, 4, 4) consistent transverse mass for (v1, rz1, v2, rz2)."""
    L = length
    base = np.array(
        [[156.0, 22.0, 54.0, -13.0], [22.0, 4.0, 13.0, -3.0], [54.0, 13.0, 156.0, -22.0],
         [-13.0, -3.0, -22.0, 4.0]]
    )
    out = np.empty((len(L), 4, 4))
    for i in range(4):
        for j in range(4):
            p = (i in (1, 3)) + (j in (1, 3))
            out[:, i, j] = base[i, j] * L**p
    return out * (m * L / 420.0)[:, None, None]


# DOF positions in the 12-vector [u1 v1 w1 rx1 ry1 rz1 u2 v2 w2 rx2 ry2 rz2]
_P1 = np.array([1, 5, 7, 11])  # v, rz
_P2 = np.array([2, 4, 8, 10])  # w, ry (ry = -w')
_SIGN2 = np.array([1.0, -1.0, 1.0, -1.0])


def bar_local_matrices(
    length: np.ndarray,
    e: np.ndarray,
    g: np.ndarray,
    area: np.ndarray,
    i1: np.ndarray,
    i2: np.ndarray,
    j: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    mass_per_length: np.ndarray,
    coupled: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Local (element-axis) stiffness and mass of bars, (ne, 12, 12) each.

    ``k1``/``k2`` are shear factors (NaN: no shear flexibility). Principal axes
    are assumed (``I12`` handled by :func:`bar_matrices_batch`).

    Parameters
    ----------
    length : (ne,) ndarray
        Bar lengths [length].
    e, g : (ne,) ndarray
        Young's and shear moduli [force/area].
    area : (ne,) ndarray
        Cross-section area [length^2].
    i1, i2 : (ne,) ndarray
        Area moments of inertia in planes 1 (bending about the element z axis) and 2
        (about y) [length^4].
    j : (ne,) ndarray
        Torsional constant [length^4].
    k1, k2 : (ne,) ndarray
        Shear area factors (NaN: rigid in shear).
    mass_per_length : (ne,) ndarray
        Mass per unit length (structural + NSM) [mass/length].
    coupled : bool
        Consistent (True) or lumped (False) mass.

    Returns
    -------
    K, M : (ne, 12, 12) ndarray
        Local stiffness and mass, DOF ``[T1, T2, T3, R1, R2, R3]`` at end A then B.
    """
    ne = len(length)
    L = length
    K = np.zeros((ne, 12, 12))
    ea = e * area / L
    gj = g * j / L
    for a, b, val in ((0, 0, ea), (6, 6, ea), (0, 6, -ea), (3, 3, gj), (9, 9, gj),
                      (3, 9, -gj)):
        K[:, a, b] += val
        if a != b:
            K[:, b, a] += val
    with np.errstate(divide="ignore", invalid="ignore"):
        phi1 = np.where(np.isfinite(k1) & (k1 > 0) & (g > 0) & (area > 0),
                        12.0 * e * i1 / (g * k1 * area * L**2), 0.0)
        phi2 = np.where(np.isfinite(k2) & (k2 > 0) & (g > 0) & (area > 0),
                        12.0 * e * i2 / (g * k2 * area * L**2), 0.0)
    kb1 = _plane_stiffness(e * i1, L, phi1)
    kb2 = _plane_stiffness(e * i2, L, phi2) * np.outer(_SIGN2, _SIGN2)[None]
    K[:, _P1[:, None], _P1[None, :]] += kb1
    K[:, _P2[:, None], _P2[None, :]] += kb2
    M = np.zeros((ne, 12, 12))
    mt = mass_per_length * L
    if coupled:
        ax = (mt / 6.0)[:, None, None] * np.array([[2.0, 1.0], [1.0, 2.0]])[None]
        idx = np.array([0, 6])
        M[:, idx[:, None], idx[None, :]] += ax
        mb = _plane_mass(mass_per_length, L)
        M[:, _P1[:, None], _P1[None, :]] += mb
        M[:, _P2[:, None], _P2[None, :]] += mb * np.outer(_SIGN2, _SIGN2)[None]
    else:
        for d in (0, 1, 2, 6, 7, 8):
            M[:, d, d] = 0.5 * mt
    return K, M


def _release(K: np.ndarray, released: np.ndarray) -> np.ndarray:
    """Statically condense the released local DOFs (``released`` (ne, 12) bool)."""
    out = K.copy()
    for n in np.nonzero(released.any(axis=1))[0]:
        r = np.nonzero(released[n])[0]
        c = np.nonzero(~released[n])[0]
        krr = K[n][np.ix_(r, r)]
        krc = K[n][np.ix_(r, c)]
        try:
            corr = krc.T @ np.linalg.solve(krr, krc)
        except np.linalg.LinAlgError:
            corr = krc.T @ np.linalg.pinv(krr) @ krc
        kk = np.zeros((12, 12))
        kk[np.ix_(c, c)] = K[n][np.ix_(c, c)] - corr
        out[n] = kk
    return out


def offset_transform(wa: np.ndarray, wb: np.ndarray) -> np.ndarray:
    """(ne, 12, 12) rigid-offset matrices ``u_end = E u_grid`` (offsets in basic).

    Parameters
    ----------
    wa, wb : (ne, 3) ndarray
        Offsets from the grids to the element ends A and B (basic) [length].

    Returns
    -------
    (ne, 12, 12) ndarray
        ``E``: identity, with ``u_end = u + theta x w`` in the translation rows.
    """
    ne = len(wa)
    E = np.tile(np.eye(12), (ne, 1, 1))
    for off, w in ((0, wa), (6, wb)):
        s = np.zeros((ne, 3, 3))
        s[:, 0, 1], s[:, 0, 2] = -w[:, 2], w[:, 1]
        s[:, 1, 0], s[:, 1, 2] = w[:, 2], -w[:, 0]
        s[:, 2, 0], s[:, 2, 1] = -w[:, 1], w[:, 0]
        E[:, off:off + 3, off + 3:off + 6] = -s  # u_end = u + theta x w = u - S(w) theta
    return E


def _block_rotation(R: np.ndarray, nblocks: int) -> np.ndarray:
    ne = len(R)
    L = np.zeros((ne, 3 * nblocks, 3 * nblocks))
    for b in range(nblocks):
        L[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = R
    return L


def bar_matrices_batch(
    xa: np.ndarray,
    xb: np.ndarray,
    v: np.ndarray,
    wa: np.ndarray,
    wb: np.ndarray,
    e: np.ndarray,
    g: np.ndarray,
    area: np.ndarray,
    i1: np.ndarray,
    i2: np.ndarray,
    i12: np.ndarray,
    j: np.ndarray,
    k1: np.ndarray,
    k2: np.ndarray,
    mass_per_length: np.ndarray,
    coupled: bool,
    pin_a: np.ndarray | None = None,
    pin_b: np.ndarray | None = None,
    eids: np.ndarray | None = None,
    card: str = "CBAR",
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass of CBAR/CBEAM elements in basic coordinates at the grids.

    Parameters
    ----------
    xa, xb : (ne, 3) ndarray
        Grid positions (basic).
    v : (ne, 3) ndarray
        Orientation vectors (basic).
    wa, wb : (ne, 3) ndarray
        Offsets from the grids to the element ends (basic).
    e, g, area, i1, i2, i12, j, k1, k2, mass_per_length : (ne,) ndarray
        Young's and shear moduli, section properties, shear factors (NaN = rigid in
        shear) and mass per unit length (structural + NSM).
    coupled : bool
        Consistent (True) or lumped (False) mass.
    pin_a, pin_b : (ne, 6) bool ndarray, optional
        Released DOFs (element axes) at each end.
    eids : (ne,) ndarray, optional
        Element ids used in error messages.
    card : str, optional
        Card name used in error messages.

    Returns
    -------
    K, M : (ne, 12, 12) ndarray
        Stiffness and mass at the two grids, basic axes.
    """
    pa = xa + wa
    pb = xb + wb
    R, L = bar_frames(pa, pb, v, eids, card)
    i12 = np.asarray(i12, dtype=float)
    if np.any(i12 != 0.0):
        # principal axes of the (I1 about z, I2 about y) pair: rotate y, z by alpha
        alpha = 0.5 * np.arctan2(2.0 * i12, i1 - i2)
        ca, sa = np.cos(alpha), np.sin(alpha)
        i1p = 0.5 * (i1 + i2) + np.sqrt((0.5 * (i1 - i2)) ** 2 + i12**2)
        i2p = i1 + i2 - i1p
        y = ca[:, None] * R[:, 1] + sa[:, None] * R[:, 2]
        z = -sa[:, None] * R[:, 1] + ca[:, None] * R[:, 2]
        R = np.stack([R[:, 0], y, z], axis=1)
        i1, i2 = i1p, i2p
    Kl, Ml = bar_local_matrices(L, e, g, area, i1, i2, j, k1, k2, mass_per_length, coupled)
    if pin_a is not None or pin_b is not None:
        rel = np.zeros((len(L), 12), dtype=bool)
        if pin_a is not None:
            rel[:, :6] = pin_a
        if pin_b is not None:
            rel[:, 6:] = pin_b
        if rel.any():
            Kl = _release(Kl, rel)
    Lam = _block_rotation(R, 4)
    E = offset_transform(wa, wb)
    TE = Lam @ E
    K = np.einsum("nji,njk,nkl->nil", TE, Kl, TE, optimize=True)
    M = np.einsum("nji,njk,nkl->nil", TE, Ml, TE, optimize=True)
    return K, M


def rod_matrices_batch(
    xa: np.ndarray,
    xb: np.ndarray,
    e: np.ndarray,
    g: np.ndarray,
    area: np.ndarray,
    j: np.ndarray,
    mass_per_length: np.ndarray,
    coupled: bool,
    eids: np.ndarray | None = None,
    card: str = "CROD",
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass of CROD/CONROD elements, (ne, 12, 12) in basic.

    Parameters
    ----------
    xa, xb : (ne, 3) ndarray
        End grid positions (basic) [length].
    e, g : (ne,) ndarray
        Young's and shear moduli [force/area].
    area : (ne,) ndarray
        Cross-section area [length^2].
    j : (ne,) ndarray
        Torsional constant [length^4].
    mass_per_length : (ne,) ndarray
        Mass per unit length [mass/length].
    coupled : bool
        Consistent (True) or lumped (False) mass.
    eids : (ne,) ndarray, optional
        Element ids used in error messages.
    card : str, optional
        Card name used in error messages.

    Returns
    -------
    K, M : (ne, 12, 12) ndarray
        Stiffness and mass at the two grids, basic axes.

    Raises
    ------
    DeckError
        Zero-length rod.
    """
    x, L = _unit(xb - xa)
    ids = np.arange(len(xa)) if eids is None else np.asarray(eids)
    bad = np.nonzero(L <= 1e-12 * np.maximum(1.0, np.abs(xa).max(axis=-1)))[0]
    if bad.size:
        raise DeckError("zero length (the two grids coincide)", card, int(ids[bad[0]]), "G1/G2")
    ne = len(L)
    ka = e * area / L
    kt = g * j / L
    xx = x[:, :, None] * x[:, None, :]
    K = np.zeros((ne, 12, 12))
    for (r, c), s in (((0, 0), 1.0), ((6, 6), 1.0), ((0, 6), -1.0), ((6, 0), -1.0)):
        K[:, r:r + 3, c:c + 3] += s * ka[:, None, None] * xx
        K[:, r + 3:r + 6, c + 3:c + 6] += s * kt[:, None, None] * xx
    M = np.zeros((ne, 12, 12))
    mt = mass_per_length * L
    eye = np.eye(3)[None]
    if coupled:
        for (r, c), s in (((0, 0), 2.0), ((6, 6), 2.0), ((0, 6), 1.0), ((6, 0), 1.0)):
            M[:, r:r + 3, c:c + 3] += (s * mt / 6.0)[:, None, None] * eye
    else:
        for r in (0, 6):
            M[:, r:r + 3, r:r + 3] += (0.5 * mt)[:, None, None] * eye
    return K, M
