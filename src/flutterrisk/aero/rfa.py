"""Rational function approximation (RFA) of tabulated generalised aerodynamic forces.

METHOD.md [E2]. With the nondimensional Laplace variable ``s = p b / V`` (``s = ik`` on
the imaginary axis, ``k = omega b / V``),

    Roger:          Q(s) ~ A0 + s A1 + s^2 A2 + sum_l s / (s + gamma_l) A_{l+2}
    minimum state:  Q(s) ~ A0 + s A1 + s^2 A2 + s D (s I + R)^-1 E

Both are stored in the same ``D, E, R`` form, so one state-space code serves both: a
Roger fit with ``n_lag`` lags and ``n`` modes has ``n_lag * n`` lag states,
``R = diag(gamma_1 I_n, ..., gamma_L I_n)``, ``E = [I_n; ...; I_n]`` and
``D = [A_3, ..., A_{L+2}]``. A minimum-state fit has only ``n_lag`` lag states.

Fit quality is reported as the relative RMS error over the table,
``sqrt(sum_k ||Q_fit(k) - Q(k)||_F^2 / sum_k ||Q(k)||_F^2)``, and the largest
per-k relative error ``max_k ||Q_fit(k) - Q(k)||_F / ||Q(k)||_F``.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import scipy.optimize

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError

RFAKind = Literal["roger", "minimum-state"]


@contextlib.contextmanager
def single_blas_thread() -> Iterator[None]:
    """Limit BLAS/LAPACK to one thread (small matrices: threads only add contention).

    On a loaded machine a multi-threaded OpenBLAS makes the many small least-squares
    and eigenvalue problems here up to 10x slower; parallelism belongs at the level
    of variants (batch kernels, processes). No-op without ``threadpoolctl``.
    """
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - threadpoolctl comes with scikit-learn
        yield
        return
    with threadpool_limits(limits=1, user_api="blas"):
        yield


def with_single_blas_thread[F: Callable[..., Any]](func: F) -> F:
    """Decorator: run ``func`` under :func:`single_blas_thread`.

    Parameters
    ----------
    func : callable
        The function to wrap.

    Returns
    -------
    callable
        ``func`` with BLAS limited to one thread while it runs.
    """

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        with single_blas_thread():
            return func(*args, **kwargs)

    return wrapper  # type: ignore[return-value]

__all__ = [
    "RationalApproximation",
    "default_lag_roots",
    "fit_minimum_state",
    "fit_roger",
    "single_blas_thread",
    "with_single_blas_thread",
]


@dataclass(frozen=True)
class RationalApproximation:
    """A rational approximation ``Q(s) = A0 + s A1 + s^2 A2 + s D (s I + R)^-1 E``.

    Attributes
    ----------
    kind : {"roger", "minimum-state"}
        Fit type.
    a0, a1, a2 : (n, n) ndarray of float
        Steady, damping-like and apparent-mass terms [force per unit q and unit modal
        amplitude, as the GAF table].
    d : (n, n_lag_states) ndarray of float
        Lag output matrix.
    e : (n_lag_states, n) ndarray of float
        Lag input matrix.
    r : (n_lag_states,) ndarray of float
        Positive nondimensional lag roots (``s = -r`` are the poles in ``s = p b / V``).
    semichord : float
        Reference semichord ``b`` of the table [m or deck units].
    mach : float
        Mach number of the table.
    fit_error : float
        Relative RMS error of the fit over the table (fraction, not percent).
    max_error : float
        Largest per-k relative (Frobenius) error over the table.
    error_per_k : (n_k,) ndarray
        Relative Frobenius error at each tabulated k.
    reduced_frequencies : (n_k,) ndarray
        The k values the fit was made on.
    n_lags : int
        Number of distinct lag roots (Roger) or of lag states (minimum state).
    """

    kind: RFAKind
    a0: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    d: np.ndarray
    e: np.ndarray
    r: np.ndarray
    semichord: float
    mach: float = 0.0
    fit_error: float = float("nan")
    max_error: float = float("nan")
    error_per_k: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    reduced_frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)
    n_lags: int = 0

    def __post_init__(self) -> None:
        a0 = np.asarray(self.a0, dtype=float)
        n = a0.shape[0]
        if a0.ndim != 2 or a0.shape != (n, n):
            raise InputError(f"a0 must be square, got shape {a0.shape}")
        mats = {}
        for name in ("a1", "a2"):
            m = np.asarray(getattr(self, name), dtype=float)
            if m.shape != (n, n):
                raise InputError(f"{name} has shape {m.shape}, expected ({n}, {n})")
            mats[name] = m
        r = np.asarray(self.r, dtype=float).reshape(-1)
        nl = r.size
        d = np.asarray(self.d, dtype=float).reshape(n, nl)
        e = np.asarray(self.e, dtype=float).reshape(nl, n)
        if np.any(~np.isfinite(r)) or np.any(r <= 0):
            raise InputError(f"lag roots r must be finite and > 0, got {r!r}")
        for name, m in (("a0", a0), ("d", d), ("e", e), *mats.items()):
            if not np.all(np.isfinite(m)):
                raise InputError(f"{name} has non-finite entries")
        if self.kind not in ("roger", "minimum-state"):
            raise InputError(f"kind must be 'roger' or 'minimum-state', got {self.kind!r}")
        b = float(self.semichord)
        if not np.isfinite(b) or b <= 0:
            raise InputError(f"semichord must be finite and > 0, got {self.semichord!r}")
        object.__setattr__(self, "a0", a0)
        object.__setattr__(self, "a1", mats["a1"])
        object.__setattr__(self, "a2", mats["a2"])
        object.__setattr__(self, "d", d)
        object.__setattr__(self, "e", e)
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "semichord", b)

    @property
    def n_modes(self) -> int:
        """Number of generalised coordinates ``n``."""
        return int(self.a0.shape[0])

    @property
    def n_lag_states(self) -> int:
        """Number of aerodynamic lag states of the state-space model."""
        return int(self.r.size)

    def evaluate_laplace(self, s: complex | np.ndarray) -> np.ndarray:
        """``Q(s)`` at nondimensional Laplace variable(s) ``s = p b / V``.

        Parameters
        ----------
        s : complex or (m,) array_like
            Nondimensional Laplace variable(s).

        Returns
        -------
        ndarray
            ``(n, n)`` complex for scalar ``s``, else ``(m, n, n)``.
        """
        ss = np.atleast_1d(np.asarray(s, dtype=complex))
        lag = ss[:, None] / (ss[:, None] + self.r[None, :])  # (m, nl)
        q = (self.a0[None] + ss[:, None, None] * self.a1[None]
             + (ss**2)[:, None, None] * self.a2[None]
             + np.einsum("il,ml,lj->mij", self.d, lag, self.e))
        return q[0] if np.ndim(s) == 0 else q

    def evaluate(self, k: float | np.ndarray) -> np.ndarray:
        """``Q(ik)`` of the fit at reduced frequency ``k``.

        Scalar ``k`` gives an ``(n, n)`` complex array, an array ``(m, n, n)``.
        """
        kk = np.asarray(k, dtype=float)
        return self.evaluate_laplace(1j * kk)

    def derivative_laplace(self, s: complex) -> np.ndarray:
        """``dQ/ds`` at nondimensional Laplace variable ``s`` ((n, n) complex)."""
        s = complex(s)
        dlag = self.r / (s + self.r) ** 2
        return self.a1 + 2.0 * s * self.a2 + (self.d * dlag[None, :]) @ self.e

    def errors_on(self, gaf: GAFTable) -> tuple[float, float, np.ndarray]:
        """Relative RMS, max per-k relative error and per-k errors of this fit on a table."""
        return _errors(self, gaf.reduced_frequencies, gaf.matrices)


# --------------------------------------------------------------------------- helpers

def default_lag_roots(k_max: float, n_lags: int) -> np.ndarray:
    """Default lag roots spread over the table's k range.

    ``gamma_l = 1.7 k_max (l / (n_lags + 1))^2``, l = 1..n_lags (the rule of Tiffany
    and Adams, NASA TP-2776, 1988), which clusters roots at low k where ``Q`` varies
    fastest and keeps the largest below ``1.7 k_max``.

    Parameters
    ----------
    k_max : float
        Largest reduced frequency of the table.
    n_lags : int
        Number of lag roots.

    Returns
    -------
    numpy.ndarray
        ``gamma_1 ... gamma_n_lags``, ascending.
    """
    if n_lags < 1:
        raise InputError(f"n_lags must be >= 1, got {n_lags}")
    kmax = max(float(k_max), 1e-3)
    ell = np.arange(1, n_lags + 1, dtype=float)
    return 1.7 * kmax * (ell / (n_lags + 1)) ** 2


def _check_gaf(gaf: object) -> GAFTable:
    if not isinstance(gaf, GAFTable):
        raise InputError(f"gaf must be a GAFTable, got {type(gaf).__name__}")
    return gaf


def _check_n_lags(n_lags: object) -> int:
    if not isinstance(n_lags, int | np.integer) or int(n_lags) < 1:
        raise InputError(f"n_lags must be an integer >= 1, got {n_lags!r}")
    return int(n_lags)


def _check_roots(name: str, r: object, n_lags: int | None = None) -> np.ndarray:
    arr = np.asarray(r, dtype=float).reshape(-1)
    if arr.size < 1:
        raise InputError(f"{name} is empty")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError(f"{name} must be finite and > 0 (stable lags), got {arr!r}")
    if n_lags is not None and arr.size != n_lags:
        raise InputError(f"{name} has {arr.size} values but n_lags = {n_lags}")
    if np.unique(arr).size != arr.size:
        raise InputError(f"{name} must be distinct, got {arr!r}")
    return arr


#: Optimised lag roots stay inside [ROOT_LOW k_max, ROOT_HIGH k_max] and consecutive
#: roots differ by at least the factor ROOT_RATIO: roots outside the tabulated range
#: or nearly repeated roots are not determined by the data and produce huge,
#: cancelling lag matrices (seen on the BAH Q_hh table) that wreck the state space.
ROOT_LOW = 1e-3
ROOT_HIGH = 2.0
ROOT_RATIO = 1.3


def _root_bounds(gaf: GAFTable) -> tuple[float, float]:
    kmax = max(gaf.k_max, 1e-3)
    return ROOT_LOW * kmax, ROOT_HIGH * kmax


def _roots_admissible(r: np.ndarray, lo: float, hi: float) -> bool:
    rs = np.sort(r)
    if rs[0] < lo or rs[-1] > hi:
        return False
    return bool(np.all(rs[1:] >= ROOT_RATIO * rs[:-1]))


def _k_weights(k_weight: object, nk: int) -> np.ndarray:
    if k_weight is None:
        return np.ones(nk)
    w = np.asarray(k_weight, dtype=float).reshape(-1)
    if w.shape != (nk,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
        raise InputError(f"k_weight must be {nk} finite values >= 0 (not all 0), got {w!r}")
    return w


#: A table whose smallest k is at most this is treated as containing the steady point
#: for ``match_k0`` (NASTRAN tables often start at k = 0.001 instead of 0; the error
#: of taking ``Re Q(k_min)`` for ``Q(0)`` is O(k_min^2) for the real part).
STEADY_K = 1e-3


def _steady_matrix(gaf: GAFTable, match_k0: bool | None) -> np.ndarray | None:
    has_zero = gaf.reduced_frequencies[0] <= STEADY_K
    if match_k0 is None:
        match_k0 = bool(has_zero)
    if not match_k0:
        return None
    if not has_zero:
        raise InputError(
            f"match_k0=True needs k = 0 (or k <= {STEADY_K}) in the table, but the smallest "
            f"k of {gaf.name!r} is {gaf.k_min:.4g}; add k = 0 or use match_k0=False"
        )
    return np.real(gaf.matrices[0]).copy()


def _errors(rfa: RationalApproximation, k: np.ndarray, q: np.ndarray
            ) -> tuple[float, float, np.ndarray]:
    fit = rfa.evaluate(k)
    diff = np.linalg.norm(fit - q, axis=(1, 2))
    ref = np.linalg.norm(q, axis=(1, 2))
    tot = float(np.sqrt(np.sum(diff**2) / max(np.sum(ref**2), np.finfo(float).tiny)))
    per_k = diff / np.where(ref > 0, ref, np.finfo(float).tiny)
    return tot, float(per_k.max()), per_k


def _entry_scale(q: np.ndarray) -> np.ndarray:
    """Per-entry normalisation ``1 / max(max_k |Q_ij|, 1e-3 max |Q|)`` (Karpel's weights)."""
    amax = np.max(np.abs(q), axis=0)
    floor = 1e-3 * max(float(amax.max()), np.finfo(float).tiny)
    return 1.0 / np.maximum(amax, floor)


def _with_errors(rfa: RationalApproximation, gaf: GAFTable) -> RationalApproximation:
    tot, mx, per_k = _errors(rfa, gaf.reduced_frequencies, gaf.matrices)
    return RationalApproximation(
        rfa.kind, rfa.a0, rfa.a1, rfa.a2, rfa.d, rfa.e, rfa.r, rfa.semichord, rfa.mach,
        tot, mx, per_k, gaf.reduced_frequencies.copy(), rfa.n_lags)


# --------------------------------------------------------------------------- Roger

@with_single_blas_thread
def fit_roger(
    gaf: GAFTable,
    n_lags: int = 4,
    lags: np.ndarray | None = None,
    k_weight: np.ndarray | None = None,
    *,
    match_k0: bool | None = None,
    optimize_lags: bool = False,
) -> RationalApproximation:
    """Roger's approximation by linear least squares, entry by entry.

    Parameters
    ----------
    gaf : GAFTable
        Tabulated ``Q(ik)``.
    n_lags : int
        Number of lag terms (ignored when ``lags`` is given).
    lags : (n_lags,) array_like, optional
        Nondimensional lag roots ``gamma_l > 0``; default :func:`default_lag_roots`.
    k_weight : (n_k,) array_like, optional
        Least-squares weight of each tabulated k (default 1).
    match_k0 : bool, optional
        Enforce ``A0 = Re Q(0)`` exactly (default: when the table contains k = 0).
    optimize_lags : bool
        Also optimise the lag roots (Nelder-Mead on ``log gamma``, the linear least
        squares inside; starts from ``lags`` or the default), which never increases
        the fit error. The roots are kept in ``[1e-3, 2] k_max`` with consecutive
        roots at least a factor 1.3 apart (see :data:`ROOT_RATIO`). Without ``lags``
        the search starts from the best of the default rule and three log-spaced
        sets over the table's k range.

    Returns
    -------
    RationalApproximation
        With ``kind="roger"`` and ``n_lags * n`` lag states; fit errors filled in.

    Raises
    ------
    InputError
        Bad ``n_lags``, non-positive or repeated lag roots, too few table points.
    """
    gaf = _check_gaf(gaf)
    if lags is None:
        n_lags = _check_n_lags(n_lags)
        gam = default_lag_roots(gaf.k_max, n_lags)
    else:
        gam = _check_roots("lags", lags)
        n_lags = gam.size
    k = gaf.reduced_frequencies
    nk, n = k.size, gaf.n_modes
    w = np.sqrt(_k_weights(k_weight, nk))
    a0_fixed = _steady_matrix(gaf, match_k0)
    n_unknown = 3 + n_lags - (a0_fixed is not None)
    if 2 * nk < n_unknown:
        raise InputError(
            f"the table has {nk} reduced frequencies, too few for a Roger fit with "
            f"{n_lags} lags ({n_unknown} real unknowns per entry need {n_unknown} equations)"
        )
    if optimize_lags:
        lo_r, hi_r = _root_bounds(gaf)
        gam = np.clip(gam, lo_r, hi_r)

        def cost(logg: np.ndarray) -> float:
            gg = np.exp(logg)
            if not _roots_admissible(gg, lo_r, hi_r):
                return np.inf
            return _roger_lstsq(k, gaf.matrices, gg, w, a0_fixed)[1]

        if lags is None:
            # multi-start: the default rule and log spacings over the table's k range
            kpos = k[k > 0]
            k1 = float(kpos[0]) if kpos.size else 1e-3
            starts = [gam] + [np.geomspace(max(a, lo_r * 1.01), min(hb, hi_r * 0.99), n_lags)
                              for a, hb in ((np.sqrt(k1 * gaf.k_max) / 10, gaf.k_max),
                                            (0.02, min(gaf.k_max, 2.0)),
                                            (0.05, gaf.k_max))]
            if n_lags == 1:
                starts = [gam] + [np.array([x]) for x in (0.1, 0.3, 1.0)]
            costs = [cost(np.log(st)) for st in starts]
            gam = starts[int(np.argmin(costs))]
        c0 = cost(np.log(gam))
        res = scipy.optimize.minimize(cost, np.log(gam), method="Nelder-Mead",
                                      options={"maxiter": 100 * n_lags, "xatol": 1e-3,
                                               "fatol": 1e-9 * c0})
        if np.isfinite(res.fun) and res.fun < c0:
            gam = np.sort(np.exp(res.x))
    coef, _ = _roger_lstsq(k, gaf.matrices, gam, w, a0_fixed)
    a0, a1, a2 = coef[0], coef[1], coef[2]
    d = np.concatenate([coef[3 + j] for j in range(n_lags)], axis=1)  # (n, L n)
    e = np.tile(np.eye(n), (n_lags, 1))  # (L n, n)
    r = np.repeat(gam, n)
    rfa = RationalApproximation("roger", a0, a1, a2, d, e, r, gaf.semichord, gaf.mach,
                                n_lags=n_lags)
    return _with_errors(rfa, gaf)


def _roger_lstsq(k: np.ndarray, q: np.ndarray, gam: np.ndarray, w: np.ndarray,
                 a0_fixed: np.ndarray | None) -> tuple[np.ndarray, float]:
    """Roger coefficients ``(3 + L, n, n)`` and the weighted squared residual."""
    nk, n = k.size, q.shape[1]
    s = 1j * k
    lag = s[:, None] / (s[:, None] + gam[None, :])  # (nk, L)
    design = np.concatenate([np.stack([np.ones(nk, complex), s, s**2], axis=1), lag], axis=1)
    rhs = q.reshape(nk, n * n)
    if a0_fixed is not None:
        design = design[:, 1:]
        rhs = rhs - a0_fixed.reshape(1, n * n)
    a_re = np.vstack([w[:, None] * design.real, w[:, None] * design.imag])
    b_re = np.vstack([w[:, None] * rhs.real, w[:, None] * rhs.imag])
    coef, *_ = np.linalg.lstsq(a_re, b_re, rcond=None)
    res = float(np.sum((a_re @ coef - b_re) ** 2))
    coef = coef.reshape(design.shape[1], n, n)
    if a0_fixed is not None:
        coef = np.concatenate([a0_fixed[None], coef], axis=0)
    return coef, res


# --------------------------------------------------------------------------- minimum state

def _batched_lstsq(des: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Least squares of stacked real systems ``des[i] x[i] = rhs[i]`` (QR, batched)."""
    q, r = np.linalg.qr(des)
    qtb = np.einsum("bmp,bm->bp", q, rhs)
    try:
        return np.linalg.solve(r, qtb[..., None])[..., 0]
    except np.linalg.LinAlgError:
        return np.stack([np.linalg.lstsq(des[i], rhs[i], rcond=None)[0]
                         for i in range(des.shape[0])])


def _ms_design(s: np.ndarray, lagged: np.ndarray, n: int, fixed_a0: bool) -> np.ndarray:
    """Complex design ``(nk, n, p)``: per equation (k, j) the unknowns
    ``[A0 row (n), A1 row (n), A2 row (n), lag coefficients (nl)]``."""
    nk = s.size
    eye = np.eye(n)
    blocks = []
    if not fixed_a0:
        blocks.append(np.broadcast_to(eye[None].astype(complex), (nk, n, n)))
    blocks.append(s[:, None, None] * eye[None])
    blocks.append((s**2)[:, None, None] * eye[None])
    blocks.append(lagged)
    return np.concatenate(blocks, axis=2)


def _ms_rowwise(des: np.ndarray, q_rows: np.ndarray, w_rows: np.ndarray, n: int,
                a0_fixed_rows: np.ndarray | None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Solve the ``n`` weighted problems sharing ``des``; returns row-wise unknowns."""
    nk = des.shape[0]
    rhs = q_rows.copy()  # (n_rows, nk, n)
    if a0_fixed_rows is not None:
        rhs = rhs - a0_fixed_rows[:, None, :]
    wt = w_rows  # (n_rows, nk, n)
    d2 = des.reshape(nk * n, -1)
    dw = wt.reshape(wt.shape[0], -1)[:, :, None] * d2[None]
    rw = (rhs * wt).reshape(wt.shape[0], -1)
    a_re = np.concatenate([dw.real, dw.imag], axis=1)
    b_re = np.concatenate([rw.real, rw.imag], axis=1)
    x = _batched_lstsq(a_re, b_re)
    p = 0
    if a0_fixed_rows is None:
        a0 = x[:, :n]
        p = n
    else:
        a0 = a0_fixed_rows.copy()
    return a0, x[:, p:p + n], x[:, p + n:p + 2 * n], x[:, p + 2 * n:]


def _ms_solve_given_e(
    s: np.ndarray, q: np.ndarray, r: np.ndarray, e: np.ndarray, wk: np.ndarray,
    we: np.ndarray, a0_fixed: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """With E fixed, least squares for A0, A1, A2, D row by row (batched)."""
    n = q.shape[1]
    # lagged input W(k) = s (sI+R)^-1 E -> per equation (k, j): coefficient of D[i, m]
    wlag = (s[:, None] / (s[:, None] + r[None, :]))[:, :, None] * e[None, :, :]
    des = _ms_design(s, np.transpose(wlag, (0, 2, 1)), n, a0_fixed is not None)
    q_rows = np.transpose(q, (1, 0, 2))  # (i, k, j)
    w_rows = wk[None, :, None] * we[:, None, :]
    a0, a1, a2, d = _ms_rowwise(des, q_rows, w_rows, n, a0_fixed)
    return a0, a1, a2, d


def _ms_solve_given_d(
    s: np.ndarray, q: np.ndarray, r: np.ndarray, d: np.ndarray, wk: np.ndarray,
    we: np.ndarray, a0_fixed: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """With D fixed, least squares for A0, A1, A2, E column by column (batched)."""
    n = q.shape[1]
    zlag = d[None, :, :] * (s[:, None] / (s[:, None] + r[None, :]))[:, None, :]  # (k, i, m)
    des = _ms_design(s, zlag, n, a0_fixed is not None)
    q_cols = np.transpose(q, (2, 0, 1))  # (j, k, i)
    w_cols = wk[None, :, None] * we.T[:, None, :]
    a0c, a1c, a2c, ec = _ms_rowwise(des, q_cols, w_cols, n,
                                    None if a0_fixed is None else a0_fixed.T)
    return a0c.T, a1c.T, a2c.T, ec.T


def _ms_weighted_error(s: np.ndarray, q: np.ndarray, r: np.ndarray, a0: np.ndarray,
                       a1: np.ndarray, a2: np.ndarray, d: np.ndarray, e: np.ndarray,
                       wk: np.ndarray, we: np.ndarray) -> float:
    lag = s[:, None] / (s[:, None] + r[None, :])
    fit = (a0[None] + s[:, None, None] * a1[None] + (s**2)[:, None, None] * a2[None]
           + np.einsum("il,kl,lj->kij", d, lag, e))
    res = (fit - q) * wk[:, None, None] * we[None]
    return float(np.sum(np.abs(res) ** 2))


def _ms_als(s: np.ndarray, q: np.ndarray, r: np.ndarray, wk: np.ndarray, we: np.ndarray,
            a0_fixed: np.ndarray | None, max_iter: int, tol: float,
            e0: np.ndarray | None = None):
    n = q.shape[1]
    nl = r.size
    if e0 is None:
        # start from the best Roger-type lag matrices of one shared column per lag:
        # E0 = unit rows picking the modes with the largest lag content.
        e = np.zeros((nl, n))
        for m in range(nl):
            e[m, m % n] = 1.0
        if nl > n:
            e += 0.1 * np.cos(np.outer(np.arange(1, nl + 1), np.arange(1, n + 1)))
    else:
        e = e0.copy()
    prev = np.inf
    best = None
    for _ in range(max_iter):
        a0, a1, a2, d = _ms_solve_given_e(s, q, r, e, wk, we, a0_fixed)
        a0, a1, a2, e = _ms_solve_given_d(s, q, r, d, wk, we, a0_fixed)
        # balance the scales of D and E (the product D E is what matters)
        dn = np.linalg.norm(d, axis=0)
        en = np.linalg.norm(e, axis=1)
        ok = (dn > 0) & (en > 0)
        f = np.ones(nl)
        f[ok] = np.sqrt(en[ok] / dn[ok])
        d = d * f[None, :]
        e = e / f[:, None]
        err = _ms_weighted_error(s, q, r, a0, a1, a2, d, e, wk, we)
        best = (a0, a1, a2, d, e, err)
        if prev < np.inf and abs(prev - err) <= tol * max(prev, np.finfo(float).tiny):
            break
        prev = err
    assert best is not None
    return best


def _rank_one_start(gaf: GAFTable, roots: np.ndarray, k_weight: np.ndarray | None,
                    match_k0: bool | None) -> np.ndarray:
    """Initial ``E``: per root, the dominant right singular vector of the Roger lag
    matrix fitted at the same roots (the best rank-one share of each lag term)."""
    n = gaf.n_modes
    rog = fit_roger(gaf, lags=roots, k_weight=k_weight, match_k0=match_k0)
    e = np.zeros((roots.size, n))
    for j in range(roots.size):
        _, sv, vt = np.linalg.svd(rog.d[:, j * n:(j + 1) * n])
        e[j] = vt[0] * np.sqrt(sv[0]) if sv[0] > 0 else np.eye(n)[j % n]
    return e


@with_single_blas_thread
def fit_minimum_state(
    gaf: GAFTable,
    n_lags: int = 4,
    r: np.ndarray | None = None,
    max_iter: int = 200,
    tol: float = 1e-9,
    *,
    optimize_roots: bool = False,
    k_weight: np.ndarray | None = None,
    match_k0: bool | None = None,
    normalize: bool = True,
) -> RationalApproximation:
    """Karpel's minimum-state approximation by alternating least squares.

    With ``E`` fixed, ``Q`` is linear in ``A0, A1, A2, D`` (solved row by row); with
    ``D`` fixed, it is linear in ``A0, A1, A2, E`` (column by column). The two steps
    alternate until the weighted squared error changes by less than ``tol``
    (relative) or ``max_iter`` iterations. Optionally the lag roots ``R`` are also
    optimised (Nelder-Mead on ``log R``, the alternating fit inside).

    Parameters
    ----------
    gaf : GAFTable
        Tabulated ``Q(ik)``.
    n_lags : int
        Number of lag states (ignored when ``r`` is given).
    r : (n_lags,) array_like, optional
        Lag roots (> 0, distinct); default :func:`default_lag_roots`.
    max_iter : int
        Maximum alternating iterations.
    tol : float
        Relative change of the weighted squared error that stops the iterations.
    optimize_roots : bool
        Optimise ``R`` too: start from the optimal Roger lags (when ``r`` is not
        given) if they fit better than the default roots, then a short Nelder-Mead
        search on ``log R`` with the alternating fit inside. Slower; the fit error
        never increases.
    k_weight : (n_k,) array_like, optional
        Least-squares weight of each tabulated k.
    match_k0 : bool, optional
        Enforce ``A0 = Re Q(0)`` exactly (default: when the table contains k = 0 or
        a k <= :data:`STEADY_K`).
    normalize : bool
        Weight each entry ``Q_ij`` by ``1 / max_k |Q_ij|`` (floored at 1e-3 of the
        largest entry) so that small entries are fitted as well as large ones.

    Returns
    -------
    RationalApproximation
        With ``kind="minimum-state"`` and ``n_lags`` lag states; fit errors filled in.

    Raises
    ------
    InputError
        Bad ``n_lags``, non-positive lag roots, bad iteration parameters.
    """
    gaf = _check_gaf(gaf)
    if r is None:
        n_lags = _check_n_lags(n_lags)
        roots = default_lag_roots(gaf.k_max, n_lags)
    else:
        roots = _check_roots("r", r)
        n_lags = roots.size
    if not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise InputError(f"max_iter must be an integer >= 1, got {max_iter!r}")
    if not np.isfinite(tol) or tol <= 0:
        raise InputError(f"tol must be > 0, got {tol!r}")
    k = gaf.reduced_frequencies
    q = gaf.matrices
    nk, n = k.size, gaf.n_modes
    if 2 * nk * n < 3 * n + n_lags:
        raise InputError(
            f"the table has {nk} reduced frequencies, too few for a minimum-state fit "
            f"with {n_lags} lag states"
        )
    wk = np.sqrt(_k_weights(k_weight, nk))
    we = _entry_scale(q) if normalize else np.ones((n, n))
    a0_fixed = _steady_matrix(gaf, match_k0)
    s = 1j * k
    sol = _ms_als(s, q, roots, wk, we, a0_fixed, int(max_iter), float(tol),
                  _rank_one_start(gaf, roots, k_weight, match_k0))
    if optimize_roots:
        if r is None:
            # start from the optimal Roger lags (cheap: linear least squares inside)
            start = np.unique(fit_roger(gaf, n_lags=n_lags, k_weight=k_weight,
                                        match_k0=match_k0, optimize_lags=True).r)
            if start.size == n_lags:
                sol_r = _ms_als(s, q, start, wk, we, a0_fixed, int(max_iter), float(tol),
                                _rank_one_start(gaf, start, k_weight, match_k0))
                if sol_r[5] < sol[5]:
                    roots, sol = start, sol_r
        e_start = sol[4]

        lo_r, hi_r = _root_bounds(gaf)

        def cost(logr: np.ndarray) -> float:
            rr = np.exp(logr)
            if not _roots_admissible(rr, lo_r, hi_r):
                return np.inf
            return _ms_als(s, q, rr, wk, we, a0_fixed, min(int(max_iter), 15),
                           max(float(tol), 1e-6), e_start)[5]

        res = scipy.optimize.minimize(cost, np.log(roots), method="Nelder-Mead",
                                      options={"maxiter": 10 * n_lags, "xatol": 1e-2,
                                               "fatol": 1e-8 * sol[5]})
        if np.isfinite(res.fun) and res.fun < sol[5]:
            roots = np.exp(res.x)
            sol = _ms_als(s, q, roots, wk, we, a0_fixed, int(max_iter), float(tol), e_start)
    a0, a1, a2, d, e, _ = sol
    order = np.argsort(roots)
    rfa = RationalApproximation("minimum-state", a0, a1, a2, d[:, order], e[order],
                                roots[order], gaf.semichord, gaf.mach, n_lags=n_lags)
    return _with_errors(rfa, gaf)
