"""Mode tracking by eigenvector correlation (complex MAC) with an eigenvalue tie-breaker.

Branches of a flutter solution are followed from one speed (or reduced frequency)
to the next by matching eigenvectors, not by sorting frequencies, so that
branches survive frequency crossings and near-coalescence (METHOD.md section 2).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from flutterrisk.errors import InputError

__all__ = [
    "MAC_WARN",
    "mac_matrix",
    "match_branches",
]


#: Below this MAC a match is reported as ambiguous (see :func:`match_branches`).
MAC_WARN = 0.5


def mac_matrix(phi_a: np.ndarray, phi_b: np.ndarray) -> np.ndarray:
    """Complex modal assurance criterion between two sets of vectors.

    Parameters
    ----------
    phi_a : (n, m_a) array_like of complex
        Vectors as columns.
    phi_b : (n, m_b) array_like of complex
        Vectors as columns.

    Returns
    -------
    (m_a, m_b) ndarray of float
        ``MAC_ij = |a_i^H b_j|^2 / ((a_i^H a_i)(b_j^H b_j))`` in ``[0, 1]``
        (0 where a vector is zero).
    """
    a = np.asarray(phi_a, dtype=complex)
    b = np.asarray(phi_b, dtype=complex)
    if a.ndim == 1:
        a = a[:, None]
    if b.ndim == 1:
        b = b[:, None]
    if a.ndim != 2 or b.ndim != 2 or a.shape[0] != b.shape[0]:
        raise InputError(f"mac_matrix needs (n, m) arrays with equal n, got {a.shape}, {b.shape}")
    num = np.abs(a.conj().T @ b) ** 2
    na = np.real(np.sum(a.conj() * a, axis=0))
    nb = np.real(np.sum(b.conj() * b, axis=0))
    den = np.outer(na, nb)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return np.clip(out, 0.0, 1.0)


def match_branches(
    prev_vecs: np.ndarray,
    new_vecs: np.ndarray,
    prev_eigs: np.ndarray,
    new_eigs: np.ndarray,
    *,
    eig_weight: float = 0.1,
) -> tuple[np.ndarray, np.ndarray]:
    """Assign new eigen-solutions to previous branches (Hungarian algorithm).

    The cost of assigning new solution ``j`` to branch ``i`` is
    ``1 - MAC_ij + eig_weight * |p_i - p_j| / s`` with ``s`` the mean modulus of the
    previous eigenvalues (a scale-free eigenvalue-distance tie-breaker that decides
    between nearly equal MACs, e.g. for repeated or rigid-body modes).

    Parameters
    ----------
    prev_vecs : (n, m) array_like of complex
        Eigenvectors of the ``m`` branches at the previous step (columns).
    new_vecs : (n, m2) array_like of complex
        Candidate eigenvectors at the new step, ``m2 >= m``.
    prev_eigs : (m,) array_like of complex
        Branch eigenvalues at the previous step.
    new_eigs : (m2,) array_like of complex
        Candidate eigenvalues at the new step.
    eig_weight : float
        Weight of the eigenvalue-distance term.

    Returns
    -------
    perm : (m,) ndarray of int
        ``perm[i]`` is the index of the candidate assigned to branch ``i``.
    mac : (m,) ndarray of float
        MAC of each assignment; values below :data:`MAC_WARN` mean an ambiguous match.
    """
    pv = np.asarray(prev_vecs, dtype=complex)
    nv = np.asarray(new_vecs, dtype=complex)
    pe = np.asarray(prev_eigs, dtype=complex).reshape(-1)
    ne = np.asarray(new_eigs, dtype=complex).reshape(-1)
    if pv.ndim != 2 or nv.ndim != 2 or pv.shape[0] != nv.shape[0]:
        raise InputError(f"eigenvector arrays must be (n, m) with equal n, got {pv.shape}, "
                         f"{nv.shape}")
    if pe.size != pv.shape[1] or ne.size != nv.shape[1]:
        raise InputError("one eigenvalue per eigenvector column is required")
    if nv.shape[1] < pv.shape[1]:
        raise InputError(f"{nv.shape[1]} candidates cannot be matched to {pv.shape[1]} branches")
    mac = mac_matrix(pv, nv)
    scale = float(np.mean(np.abs(pe))) if np.any(np.abs(pe) > 0) else 1.0
    scale = max(scale, np.finfo(float).tiny)
    dist = np.abs(pe[:, None] - ne[None, :]) / scale
    cost = 1.0 - mac + eig_weight * dist
    rows, cols = linear_sum_assignment(cost)
    perm = np.empty(pv.shape[1], dtype=int)
    perm[rows] = cols
    return perm, mac[np.arange(pv.shape[1]), perm]
