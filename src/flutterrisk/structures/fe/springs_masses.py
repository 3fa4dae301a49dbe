"""Springs (CELAS1/CELAS2, CBUSH/PBUSH) and masses (CONM2, CMASS1/CMASS2).

- Scalar springs and masses connect g-set DOFs directly (the grids' displacement
  systems), as in NASTRAN: 2x2 ``k [[1, -1], [-1, 1]]`` (or 1x1 when grounded).
- CBUSH: six uncoupled springs K1..K6 along the element axes, located at the point
  ``GA + S (GB - GA)`` which is rigidly attached to both grids. Element axes: the
  axes of CID when given; otherwise ``x`` along GA->GB and the orientation vector
  (X1-X3 in the displacement system of GA, or G0) in the ``x``-``y`` plane.
  Matrices in basic, 12x12 (6x6 when GB is blank: grounded).
- CONM2: 6x6 rigid-body mass of a point mass with c.g. offset ``X`` and inertia
  ``I`` about the c.g. (``[[I11, -I21, -I31], [-I21, I22, -I32], [-I31, -I32, I33]]``,
  NASTRAN's sign convention), in basic at the grid.
"""

from __future__ import annotations

import numpy as np

from flutterrisk.errors import DeckError

__all__ = ["bush_matrix", "conm2_inertia", "conm2_matrix", "orientation_axes",
           "scalar_matrix", "skew"]


def skew(w: np.ndarray) -> np.ndarray:
    """Cross-product matrix ``S(w) a = w x a``.

    Parameters
    ----------
    w : (3,) ndarray
        The vector.

    Returns
    -------
    (3, 3) ndarray
        ``S(w)`` (skew-symmetric).
    """
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def scalar_matrix(value: float, grounded: bool) -> np.ndarray:
    """Scalar spring or mass matrix: ``[[v]]`` grounded, else ``v [[1, -1], [-1, 1]]``.

    Parameters
    ----------
    value : float
        Stiffness or mass ``v``.
    grounded : bool
        One point (the other end grounded) or two.

    Returns
    -------
    ndarray
        (1, 1) or (2, 2).
    """
    if grounded:
        return np.array([[value]])
    return value * np.array([[1.0, -1.0], [-1.0, 1.0]])


def conm2_matrix(mass: float, offset_basic: np.ndarray, inertia_basic: np.ndarray) -> np.ndarray:
    """6x6 mass matrix (basic) at the grid of a CONM2.

    Parameters
    ----------
    mass : float
        Mass.
    offset_basic : (3,) ndarray
        Vector from the grid to the c.g. (basic).
    inertia_basic : (3, 3) ndarray
        Inertia tensor about the c.g. (basic).

    Returns
    -------
    (6, 6) ndarray
        The mass matrix at the grid, DOF ``[T1, T2, T3, R1, R2, R3]``.
    """
    s = skew(np.asarray(offset_basic, dtype=float))
    m = np.zeros((6, 6))
    m[:3, :3] = mass * np.eye(3)
    m[:3, 3:] = -mass * s
    m[3:, :3] = mass * s
    m[3:, 3:] = -mass * (s @ s) + inertia_basic
    return m


def conm2_inertia(i6: np.ndarray) -> np.ndarray:
    """CONM2 (I11, I21, I22, I31, I32, I33) -> 3x3 inertia tensor.

    Parameters
    ----------
    i6 : (6,) array_like
        The card's ``I11, I21, I22, I31, I32, I33`` [mass * length^2, deck units]
        (NASTRAN's products of inertia enter the tensor negated).

    Returns
    -------
    (3, 3) ndarray
        The symmetric inertia tensor ``[[I11, -I21, -I31], [-I21, I22, -I32],
        [-I31, -I32, I33]]``.
    """
    i11, i21, i22, i31, i32, i33 = (float(v) for v in np.asarray(i6, dtype=float))
    return np.array([[i11, -i21, -i31], [-i21, i22, -i32], [-i31, -i32, i33]])


def bush_matrix(
    k6: np.ndarray,
    axes: np.ndarray,
    xa: np.ndarray,
    xb: np.ndarray | None,
    spring_point: np.ndarray,
) -> np.ndarray:
    """CBUSH stiffness in basic: (12, 12), or (6, 6) when grounded (``xb`` None).

    Parameters
    ----------
    k6 : (6,) ndarray
        K1..K6 along/about the element axes.
    axes : (3, 3) ndarray
        Rows are the element x, y, z axes in basic.
    xa, xb : (3,) ndarray
        Grid positions (basic); ``xb`` None for a grounded bush.
    spring_point : (3,) ndarray
        Location of the springs (basic).

    Returns
    -------
    ndarray
        (12, 12) for GA, GB, or (6, 6) for GA alone; DOF ``[T1, T2, T3, R1, R2, R3]``
        per grid, basic axes.
    """
    lam = np.zeros((6, 6))
    lam[:3, :3] = axes
    lam[3:, 3:] = axes

    def link(x: np.ndarray) -> np.ndarray:
        e = np.eye(6)
        e[:3, 3:] = -skew(spring_point - x)
        return e

    if xb is None:
        b = lam @ link(xa)
    else:
        b = np.hstack([-(lam @ link(xa)), lam @ link(xb)])
    return b.T @ np.diag(np.asarray(k6, dtype=float)) @ b


def orientation_axes(x_axis: np.ndarray, v: np.ndarray, card: str, eid: int) -> np.ndarray:
    """Rows x, y, z from an axis and an orientation vector in the x-y plane.

    Parameters
    ----------
    x_axis : (3,) ndarray
        The element axis (``GA -> GB``) in basic [length].
    v : (3,) ndarray
        Orientation vector in the element's x-y plane, in basic.
    card : str
        Card name, for the error message.
    eid : int
        Element id, for the error message.

    Returns
    -------
    (3, 3) ndarray
        Unit rows ``x``, ``y``, ``z`` of the element frame (``z = x cross v``).

    Raises
    ------
    DeckError
        Zero-length axis, or ``v`` parallel to it or zero.
    """
    nx = np.linalg.norm(x_axis)
    if nx == 0:
        raise DeckError("zero length element needs CID", card, eid, "CID")
    x = x_axis / nx
    z = np.cross(x, v)
    nz = np.linalg.norm(z)
    if nz <= 1e-9 * max(float(np.linalg.norm(v)), 1e-300):
        raise DeckError("orientation vector is parallel to GA->GB or zero", card, eid, "X1/G0")
    z = z / nz
    y = np.cross(z, x)
    return np.vstack([x, y, z])
