"""Real eigenvalue extraction ``K phi = lambda M phi`` for the lowest modes.

- Large problems: shift-invert Lanczos (``scipy.sparse.linalg.eigsh``, ARPACK mode
  3, which accepts a positive semi-definite mass matrix, i.e. massless DOFs), with
  SuperLU in symmetric mode. The first shift is negative, ``sigma = -1e-9 *
  lambda_ref`` (``lambda_ref`` = median of ``K_ii / M_ii`` over DOFs with mass), so
  that free-free (rigid-body) modes with ``lambda ~ 0`` are found and ``K - sigma M``
  is non-singular; a Rayleigh-Ritz estimate of the low spectrum (block Krylov space
  of the inverse, 24 solves) then moves the shift to 1 % of the lowest elastic
  eigenvalue when the first one was far below it (clustered shifted spectrum, slow
  Lanczos).
- Small problems (``n <= dense_limit``, or NASTRAN's dense methods GIV/MGIV/HOU/MHOU):
  massless DOFs are condensed statically (exact, they carry no inertia) and the
  dense problem is solved by LAPACK (``scipy.linalg.eigh``).

A stiffness singularity that the mass does not cover (a massless mechanism) makes
the problem ill-posed: :class:`~flutterrisk.errors.DeckError` names the DOFs of
the null vectors.

Normalisation as NASTRAN's: ``"MASS"`` (unit generalised mass, the default) or
``"MAX"`` (largest component of the analysis set = +1).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from flutterrisk.errors import ConvergenceError, DeckError, InputError

__all__ = ["EigenRequest", "normalize", "solve_eigen"]

DENSE_METHODS = frozenset({"GIV", "MGIV", "HOU", "MHOU", "AHOU"})


@dataclass(frozen=True)
class EigenRequest:
    """Which modes to extract.

    Attributes
    ----------
    n_modes : int or None
        Number of lowest modes (above ``f_min``).
    f_min, f_max : float or None
        Frequency range [Hz]; with ``n_modes`` None every mode in the range.
    norm : {"MASS", "MAX"}
        Normalisation.
    dense : bool
        Force the dense LAPACK path (NASTRAN GIV/MGIV/HOU methods).
    """

    n_modes: int | None = None
    f_min: float | None = None
    f_max: float | None = None
    norm: str = "MASS"
    dense: bool = False


def _lambda(f_hz: float) -> float:
    return float((2.0 * np.pi * f_hz) ** 2)


def _massless(m: sp.csr_matrix) -> np.ndarray:
    """DOFs without mass (M is PSD: a zero diagonal means a zero row and column)."""
    a = np.abs(m.diagonal())
    scale = a.max() if a.size else 0.0
    return a <= 1e-12 * max(scale, np.finfo(float).tiny)


def _null_dofs(k: np.ndarray, m: np.ndarray, describe: Callable[[int], str]) -> str:
    """Describe the DOFs of the common null space of dense K and M."""
    sk = np.abs(np.diag(k)).max() or 1.0
    sm = np.abs(np.diag(m)).max() or 1.0
    w, v = np.linalg.eigh(k / sk + m / sm)
    null = v[:, w < 1e-10 * max(w.max(), 1.0)]
    names: list[str] = []
    for col in null.T[:6]:
        top = np.argsort(-np.abs(col))[:3]
        names.append(" + ".join(describe(int(i)) for i in top if abs(col[i]) > 1e-3))
    return "; ".join(names) if names else "unknown DOFs"


def solve_eigen(
    k: sp.spmatrix,
    m: sp.spmatrix,
    request: EigenRequest,
    describe: Callable[[int], str] = str,
    dense_limit: int = 600,
    sigma: float | None = None,
    info: dict[str, float | str | None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Lowest eigenpairs of ``K phi = lambda M phi``.

    Parameters
    ----------
    k, m : (n, n) sparse matrices
        Stiffness (symmetric positive semi-definite) and mass (symmetric positive
        semi-definite) in the analysis set.
    request : EigenRequest
    describe : callable int -> str
        Names a DOF of the analysis set in error messages.
    dense_limit : int
        Use the dense path up to this size.
    sigma : float, optional
        Negative Lanczos shift to use directly (e.g. the one chosen for a previous,
        slightly different variant: ``info["sigma"]``); skips the shift estimate.
    info : dict, optional
        Filled with ``"sigma"`` (the shift used) and ``"path"`` (``"dense"``/``"lanczos"``).

    Returns
    -------
    eigenvalues : (n_modes,) ndarray [rad^2/s^2], ascending
    vectors : (n, n_modes) ndarray, normalised per ``request.norm``

    Raises
    ------
    DeckError
        No mass at all, or a massless mechanism.
    ConvergenceError
        ARPACK did not converge.
    """
    k = sp.csr_matrix(k)
    m = sp.csr_matrix(m)
    n = k.shape[0]
    if n == 0:
        raise DeckError("no free degrees of freedom: everything is constrained")
    if m.nnz == 0 or not np.any(m.data):
        raise DeckError("the mass matrix is zero: no CONM2/CMASS, no material density "
                        "(RHO) and no NSM in the model")
    if not (np.all(np.isfinite(k.data)) and np.all(np.isfinite(m.data))):
        raise DeckError("non-finite stiffness or mass entries (check the property and "
                        "material values)")
    if request.n_modes is not None and request.n_modes < 1:
        raise InputError(f"n_modes must be >= 1, got {request.n_modes}")
    if request.dense or n <= dense_limit:
        lam, vec = _dense(k, m, request, describe)
        if info is not None:
            info.update(path="dense", sigma=None)
    else:
        lam, vec = _sparse(k, m, request, describe, sigma, info)
    return lam, normalize(vec, m, request.norm)


def _select(lam: np.ndarray, request: EigenRequest) -> np.ndarray:
    keep = np.ones(lam.shape, dtype=bool)
    if request.f_min is not None and request.f_min > 0:
        keep &= lam >= _lambda(request.f_min) * (1 - 1e-12)
    if request.n_modes is None and request.f_max is not None:
        keep &= lam <= _lambda(request.f_max) * (1 + 1e-12)
    idx = np.nonzero(keep)[0]
    if request.n_modes is not None:
        idx = idx[: request.n_modes]
        if request.f_max is not None and not request.dense:
            idx = idx[lam[idx] <= _lambda(request.f_max) * (1 + 1e-12)]
    return idx


def _dense(k: sp.csr_matrix, m: sp.csr_matrix, request: EigenRequest,
           describe: Callable[[int], str]) -> tuple[np.ndarray, np.ndarray]:
    kd = k.toarray()
    md = m.toarray()
    kd = 0.5 * (kd + kd.T)
    md = 0.5 * (md + md.T)
    n = kd.shape[0]
    o = _massless(m)
    a = ~o
    if not a.any():
        raise DeckError("the mass matrix is zero: no CONM2/CMASS, no material density")
    if o.any():
        koo = kd[np.ix_(o, o)]
        koa = kd[np.ix_(o, a)]
        try:
            c, low = scipy.linalg.cho_factor(koo)
            g = -scipy.linalg.cho_solve((c, low), koa)
        except np.linalg.LinAlgError:
            raise DeckError(
                "singular stiffness: a mechanism without mass at "
                + _null_dofs(kd, md, describe)) from None
        ka = kd[np.ix_(a, a)] + koa.T @ g
        ma = md[np.ix_(a, a)]
    else:
        ka, ma, g = kd, md, None
    ka = 0.5 * (ka + ka.T)
    q = None
    try:
        scipy.linalg.cholesky(ma, lower=True)
    except np.linalg.LinAlgError:
        # massless directions that are not single DOFs (e.g. the torsion of a bar
        # with coupled mass in a skewed frame): condense along M's null space
        w, qm = np.linalg.eigh(ma)
        if w.min() < -1e-9 * max(w.max(), 0.0):
            raise DeckError(f"mass matrix is not positive semi-definite (eigenvalue "
                            f"{w.min():.4g}): check for negative masses") from None
        nz = w > 1e-12 * w.max()
        qa, qo = qm[:, nz], qm[:, ~nz]
        kq = qa.T @ ka @ qa
        kqo = qo.T @ ka @ qo
        kqa = qo.T @ ka @ qa
        wk = np.linalg.eigvalsh(kqo) if kqo.size else np.ones(1)
        if wk.min() <= 1e-11 * max(np.abs(np.diag(kd)).max(), np.finfo(float).tiny):
            raise DeckError("singular stiffness: a mechanism without mass at "
                            + _null_dofs(kd, md, describe)) from None
        gq = -np.linalg.solve(kqo, kqa)
        q = qa + qo @ gq
        ka = kq + kqa.T @ gq
        ka = 0.5 * (ka + ka.T)
        ma = np.diag(w[nz])
    lam, v = scipy.linalg.eigh(ka, ma)
    if q is not None:
        v = q @ v
    idx = _select(lam, request)
    lam = lam[idx]
    va = v[:, idx]
    vec = np.zeros((n, len(idx)))
    vec[a] = va
    if g is not None:
        vec[o] = g @ va
    return lam, vec


def _sparse(k: sp.csr_matrix, m: sp.csr_matrix, request: EigenRequest,
            describe: Callable[[int], str], sigma_hint: float | None = None,
            info: dict[str, float | str | None] | None = None) -> tuple[np.ndarray, np.ndarray]:
    n = k.shape[0]
    kd = k.diagonal()
    md = m.diagonal()
    has = md > 0
    ratio = kd[has] / md[has]
    ratio = ratio[ratio > 0]
    lam_ref = float(np.median(ratio)) if ratio.size else 1.0
    lo = _lambda(request.f_min) if request.f_min else 0.0
    sigma = lo - 1e-6 * lam_ref if lo > 0 else -1e-9 * lam_ref
    hinted = sigma_hint is not None and lo <= 0 and sigma_hint < 0
    if hinted:
        sigma = float(sigma_hint)  # type: ignore[arg-type]
    lu = _factor(k, m, sigma, describe)
    if lo <= 0 and not hinted:
        # The safe first shift may be far below the lowest elastic eigenvalue, which
        # clusters the shift-inverted spectrum and slows Lanczos down: estimate the low
        # spectrum by a few block inverse iterations and move the shift to about 1 %
        # of the lowest non-rigid eigenvalue.
        theta = _low_ritz(lu, k, m, n)
        if theta.size:
            top = theta.max()
            elastic = theta[theta > 1e-8 * top]
            if elastic.size:
                target = -0.01 * float(elastic.min())
                if abs(sigma) > 10 * abs(target):
                    sigma = target
                    lu = _factor(k, m, sigma, describe)
    if info is not None:
        info.update(path="lanczos", sigma=sigma)
    op = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    want = request.n_modes if request.n_modes is not None else 20
    n_mass = int(np.count_nonzero(_massless(m) == 0))
    # A fixed Lanczos start vector: ARPACK's default one comes from a generator whose
    # state carries over between calls in a process, so the same model solved after a
    # different number of earlier solves differed in the last digits (3e-10 relative on
    # the tail), and a run store would depend on which runs a worker did before.
    v0 = np.random.default_rng(0x5EED).standard_normal(n)
    while True:
        nev = min(want + (0 if request.n_modes is not None else 5), max(n_mass - 1, 1), n - 2)
        try:
            lam, vec = spla.eigsh(k, k=nev, M=m, sigma=sigma, which="LM", OPinv=op,
                                  tol=1e-10, v0=v0, ncv=min(n - 1, max(2 * nev + 1, nev + 20)))
        except spla.ArpackNoConvergence as exc:
            raise ConvergenceError(f"Lanczos did not converge for {nev} modes: {exc}") \
                from None
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        if (request.n_modes is None and request.f_max is not None
                and lam[-1] < _lambda(request.f_max) and nev < min(n_mass - 1, n - 2)):
            want = 2 * want
            continue
        break
    idx = _select(lam, request)
    return lam[idx], vec[:, idx]


def _factor(k: sp.csr_matrix, m: sp.csr_matrix, sigma: float,
            describe: Callable[[int], str]) -> spla.SuperLU:
    """SuperLU of ``K - sigma M`` (DeckError naming the DOFs when singular)."""
    n = k.shape[0]
    a = (k - sigma * m).tocsc()
    # K - sigma M is positive definite for sigma < 0: symmetric mode with a minimum
    # degree ordering of A^T + A and no pivoting (several times less fill than COLAMD)
    opts: dict[str, object] = (dict(permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                                 options={"SymmetricMode": True}) if sigma <= 0 else {})
    try:
        lu = spla.splu(a, **opts)
    except RuntimeError:
        if n <= 6000:
            raise DeckError("singular stiffness: a mechanism without mass at "
                            + _null_dofs(k.toarray(), m.toarray(), describe)) from None
        raise DeckError("singular stiffness: a mechanism without mass at "
                        + _null_dofs_sparse(a, opts, describe)) from None
    piv = np.abs(lu.U.diagonal())
    if piv.size and piv.min() <= 1e-13 * piv.max():
        if n <= 6000:
            raise DeckError("singular stiffness: a mechanism without mass at "
                            + _null_dofs(k.toarray(), m.toarray(), describe))
        raise DeckError("singular stiffness: a mechanism without mass at "
                        + _null_dofs_sparse(a, opts, describe))
    return lu


def _null_dofs_sparse(a: sp.csc_matrix, opts: dict[str, object],
                      describe: Callable[[int], str]) -> str:
    """DOFs of the (near) null space of a large singular matrix: inverse iteration
    with a tiny diagonal regularisation amplifies the null vectors."""
    n = a.shape[0]
    eps = 1e-10 * max(float(np.abs(a.diagonal()).max()), np.finfo(float).tiny)
    try:
        lu = spla.splu((a + eps * sp.identity(n, format="csc")).tocsc(), **opts)
    except RuntimeError:
        return "unknown DOFs (regularised factorisation failed too)"
    x = np.random.default_rng(7).standard_normal(n)
    for _ in range(3):
        x = lu.solve(x)
        x /= np.linalg.norm(x)
    top = np.argsort(-np.abs(x))[:6]
    return " + ".join(describe(int(i)) for i in top if abs(x[i]) > 1e-3 * abs(x[top[0]]))


def _low_ritz(lu: spla.SuperLU, k: sp.csr_matrix, m: sp.csr_matrix, n: int, block: int = 6,
              iters: int = 4) -> np.ndarray:
    """Rough low spectrum: Rayleigh-Ritz on the block Krylov space of the inverse.

    The basis is only column-normalised (no n-sized QR); the small projected problem
    is solved after discarding the near-dependent directions of its Gram matrix.
    """
    rng = np.random.default_rng(12345)
    x = rng.standard_normal((n, min(block, n)))
    x[:, 0] = 1.0  # a uniform vector excites the fundamental (static-deflection) shapes
    x /= np.linalg.norm(x, axis=0)
    basis = [x]
    for _ in range(iters):
        x = lu.solve(np.asarray(m @ x))
        x /= np.maximum(np.linalg.norm(x, axis=0), np.finfo(float).tiny)
        basis.append(x)
    b = np.hstack(basis)
    gram = b.T @ b
    w, v = np.linalg.eigh(0.5 * (gram + gram.T))
    keep = w > 1e-10 * w.max()
    q = b @ (v[:, keep] / np.sqrt(w[keep]))  # orthonormal basis of span(b)
    kr = q.T @ (k @ q)
    mr = q.T @ (m @ q)
    try:
        lam = scipy.linalg.eigh(0.5 * (kr + kr.T), 0.5 * (mr + mr.T), eigvals_only=True)
    except np.linalg.LinAlgError:
        return np.zeros(0)
    return np.abs(lam[: 2 * block])


def normalize(vec: np.ndarray, m: sp.spmatrix, norm: str) -> np.ndarray:
    """Scale mode shapes: ``"MASS"`` unit generalised mass, ``"MAX"`` max ``|phi|`` = 1.

    The sign is chosen so that the largest-magnitude component is positive.

    Parameters
    ----------
    vec : ndarray, shape (n_dof, n_modes)
        Mode shapes (columns).
    m : sparse matrix
        The mass matrix of their DOFs.
    norm : {"MASS", "MAX"}
        The normalisation.

    Returns
    -------
    ndarray, shape (n_dof, n_modes)
        The scaled shapes.
    """
    out = np.array(vec, dtype=float, copy=True)
    if out.size == 0:
        return out
    imax = np.argmax(np.abs(out), axis=0)
    sign = np.sign(out[imax, np.arange(out.shape[1])])
    sign[sign == 0] = 1.0
    out *= sign
    norm = (norm or "MASS").upper()
    if norm == "MAX":
        out /= np.abs(out).max(axis=0)
    elif norm == "MASS":
        gm = np.einsum("ij,ij->j", out, m @ out)
        if np.any(gm <= 0):
            raise DeckError("a mode has zero or negative generalised mass (check for "
                            "negative masses)")
        out /= np.sqrt(gm)
    else:
        raise InputError(f"normalisation must be MASS or MAX, got {norm!r}")
    return out
