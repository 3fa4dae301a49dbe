"""Batch flutter solutions: many structural variants sharing one aerodynamic table.

The Monte Carlo generator changes only the structure (METHOD.md section 1: the
aerodynamic influence coefficients never depend on it), so all variants of a run share
``Q(ik)``, density, Mach and the speed range and differ in ``M``, ``K`` (and ``C``).
:func:`solve_batch` solves them all in one compiled loop (no Python per variant) and
returns flat arrays ready for a run store.
"""

from __future__ import annotations

import importlib
import itertools
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.flutter import _kernels as K
from flutterrisk.flutter._pk_numpy import aero_table, quasi_steady_k
from flutterrisk.flutter.crossing import G_TOL, HUMP_TOL
from flutterrisk.flutter.mechanism import label_from_participation
from flutterrisk.flutter.problem import FlutterProblem

__all__ = [
    "BatchFlutterResult",
    "solve_batch",
]


_STATUS = {
    K.OK: "ok",
    K.NO_FLUTTER: "no-flutter",
    K.FAIL_CONVERGENCE: "failed: g changed sign where a p-k root did not converge",
    K.FAIL_TRACKING: "failed: mode tracking lost the branch",
    K.FAIL_REFINE: "failed: crossing refinement did not reach speed_tol",
}


@dataclass
class BatchFlutterResult:
    """Flutter results of ``n`` structural variants.

    Attributes
    ----------
    flutter_speed : (n,) ndarray
        Lowest flutter speed [m/s or deck units]; ``np.inf`` when nothing flutters
        below the problem's ``V_max`` (never NaN).
    frequency_hz : (n,) ndarray
        Flutter frequency [Hz]; NaN where there is no flutter.
    mode : (n,) ndarray of int
        1-based unstable branch (in-vacuo frequency order of that variant), 0 = none.
    mechanism : list of str
        Mechanism label ("" where there is no flutter).
    status : list of str
        ``"ok"``, ``"no-flutter"`` or ``"failed: <reason>"``; with ``"failed: g changed
        sign where a p-k root did not converge"`` the speed (or ``inf``) is what the
        converged branches give, but an unconverged branch may flutter lower.
    participation : (n, n_modes) ndarray
        Modal participation of the flutter eigenvector (zeros where none).
    divergence_speed : (n,) ndarray
        Lowest static divergence speed ``sqrt(2 q_D / rho)`` with
        ``det(K - q_D Q^R(0)) = 0`` (as :func:`flutterrisk.flutter.pk.solve_pk`);
        ``inf`` when none is below ``V_max``. Computed for variants with a
        non-singular ``K`` only (``inf`` for free-free variants, see ``extra``).
    method : str
        Solution method used.
    soft : (n,) ndarray of bool
        p-k: the critical crossing is soft (its branch's damping peaks within
        :data:`flutterrisk.flutter.crossing.HUMP_TOL` of zero; see
        :class:`flutterrisk.flutter.results.FlutterPoint`); False elsewhere.
    peak_damping : (n,) ndarray
        p-k: the refined peak ``g`` of a soft crossing; NaN elsewhere.
    extra : dict
        Diagnostics (p-k: per-variant ``counters`` of Newton solves, real-axis retries,
        eigenvalue-based fallbacks and refinement steps).
    """

    flutter_speed: np.ndarray
    frequency_hz: np.ndarray
    mode: np.ndarray
    mechanism: list[str]
    status: list[str]
    participation: np.ndarray
    method: str = "pk"
    divergence_speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    soft: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    peak_damping: np.ndarray = field(default_factory=lambda: np.zeros(0))
    extra: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.flutter_speed.size)


def _stack(name: str, a: Any, n: int, n_var: int | None) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (n, n):
        raise InputError(f"{name} must have shape (n_variants, {n}, {n}), got {arr.shape}")
    if n_var is not None and arr.shape[0] != n_var:
        if arr.shape[0] == 1:
            arr = np.broadcast_to(arr, (n_var, n, n)).copy()
        else:
            raise InputError(f"{name} has {arr.shape[0]} variants, expected {n_var}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise InputError(f"{name} has a non-finite entry in variant {bad[0]} at "
                         f"({bad[1]}, {bad[2]})")
    return np.ascontiguousarray(arr)


def _check_variants(masses: np.ndarray, stiffs: np.ndarray) -> None:
    for name, arr in (("masses", masses), ("stiffnesses", stiffs)):
        asym = np.max(np.abs(arr - np.swapaxes(arr, 1, 2)), axis=(1, 2))
        scale = np.maximum(np.max(np.abs(arr), axis=(1, 2)), 1e-300)
        bad = np.flatnonzero(asym > 1e-5 * scale)
        if bad.size:
            raise InputError(f"{name}[{bad[0]}] is not symmetric")
    try:
        np.linalg.cholesky(masses)
    except np.linalg.LinAlgError:
        w = np.linalg.eigvalsh(masses).min(axis=1)
        i = int(np.argmin(w))
        raise InputError(f"masses[{i}] is not positive definite (smallest eigenvalue "
                         f"{w[i]:.6g})") from None


def solve_batch(
    problem: FlutterProblem,
    masses: np.ndarray,
    stiffnesses: np.ndarray,
    dampings: np.ndarray | None = None,
    *,
    method: str = "pk",
    speed_tol: float = 1e-3,
    n_jobs: int = 1,
    tol: float = 1e-5,
    max_iter: int = 15,
    interpolation: str = "spline",
    threshold: float = 0.15,
    extrapolate: bool = False,
    n_lags: int = 4,
    k_fit_max: float | None = None,
    start_roots: np.ndarray | None = None,
    start_vectors: np.ndarray | None = None,
) -> BatchFlutterResult:
    """Flutter speed, frequency, branch and mechanism of many structural variants.

    Parameters
    ----------
    problem : FlutterProblem
        Supplies the shared aerodynamics, density, speed table (swept for the first
        crossing) and mode names; its own ``model`` is not used.
    masses, stiffnesses : (n_var, n, n) array_like
        Generalised mass (SPD) and stiffness of each variant (a single (n, n) matrix
        is broadcast).
    dampings : (n_var, n, n) array_like, optional
        Generalised viscous damping; zero if omitted.
    method : {"pk", "ss", "ss-minimum-state", "ss-roger"}
        ``"pk"``: the numba p-k kernel. ``"ss*"``: the state-space batch of
        :func:`flutterrisk.flutter.statespace.batch_flutter_speeds` (4 lags, swept over
        the problem's speed range); mechanisms are not labelled there.
    speed_tol : float
        Relative tolerance of the refined flutter speed (0.1 % by default).
    n_jobs : int
        Threads for the p-k kernel (``-1``: all cores): the GIL-free numba loop runs one
        chunk of variants per thread. Results do not depend on it.
    tol : float
        Relative Newton step tolerance on the p-k roots: ``10 tol`` in the speed sweep
        (only the sign of ``g`` matters there), ``tol / 10`` while refining a crossing.
        The Newton error contracts ~100x per step; with the default the flutter speed is
        within ~1e-7 relative of the fully converged one on the BAH wing.
    max_iter : int
        Newton / p-k iterations per root attempt (Newton converges in 2-4 when it
        converges at all; a failed attempt falls back to other starts and finally to
        the eigenvalue-based iteration).
    interpolation : {"spline", "linear"}
        Interpolation of ``Q`` in ``k`` (as :func:`flutterrisk.flutter.pk.solve_pk`).
    threshold : float
        Participation threshold of the mechanism label.
    extrapolate : bool
        Allow reduced frequencies above the table (as ``solve_pk``); otherwise the
        highest in-vacuo mode of every variant at the lowest speed must lie in it.
    n_lags : int
        State-space methods only: lag terms of the rational approximation.
    k_fit_max : float, optional
        State-space methods only: fit the rational approximation to the table points
        up to this reduced frequency (see
        :func:`flutterrisk.flutter.statespace.fit_range`); if omitted, the range is
        chosen from the problem by :func:`flutterrisk.flutter.statespace.auto_fit`.
    start_roots, start_vectors : (n_var, n) and (n_var, n, n) complex arrays, optional
        p-k only: continue an earlier sweep of the same variants instead of starting
        from the in-vacuo roots: the roots ``p`` [rad/s] and eigenvectors (column j =
        branch j) of every branch at a speed just below ``velocities[0]``, as returned
        in ``extra["end_roots"]`` / ``extra["end_vectors"]``. Used to restart a sweep
        just above a crossing (the next crossing) on the branches it was following.

    Returns
    -------
    BatchFlutterResult
        p-k: ``extra["end_roots"]`` (n_var, n) and ``extra["end_vectors"]``
        (n_var, n, n) hold every branch's root and eigenvector (largest entry 1) at the last table
        speed before the reported crossing (the last speed when there is none).

    Raises
    ------
    InputError
        Shapes, non-finite entries, non-symmetric or non-SPD mass, bad options.
    """
    n = problem.model.n_modes
    lead = [np.asarray(a).shape[0] if np.ndim(a) == 3 else 1
            for a in (masses, stiffnesses, dampings) if a is not None]
    nvar = max(lead)
    masses = _stack("masses", masses, n, nvar)
    stiffs = _stack("stiffnesses", stiffnesses, n, nvar)
    damps = (np.zeros_like(masses) if dampings is None
             else _stack("dampings", dampings, n, nvar))
    _check_variants(masses, stiffs)
    if not (np.isfinite(speed_tol) and 0 < speed_tol < 0.1):
        raise InputError(f"speed_tol must be in (0, 0.1), got {speed_tol!r}")
    if not (np.isfinite(tol) and 0 < tol < 1e-2):
        raise InputError(f"tol must be in (0, 1e-2), got {tol!r}")
    n_jobs = int(n_jobs)
    if n_jobs == -1:
        n_jobs = os.cpu_count() or 1
    if n_jobs < 1:
        raise InputError(f"n_jobs must be >= 1 or -1, got {n_jobs}")
    key = str(method).lower()
    if key.startswith("ss"):
        if start_roots is not None or start_vectors is not None:
            raise InputError(f"start_roots/start_vectors are for the p-k method, not "
                             f"{method!r}")
        return _batch_state_space(problem, masses, stiffs, damps, key, speed_tol, n_jobs,
                                  n_lags=n_lags, k_fit_max=k_fit_max)
    if key != "pk":
        raise InputError(f"unknown batch method {method!r}; valid: pk, ss, ss-minimum-state, "
                         "ss-roger")
    gaf = problem.gaf
    _check_k_range(problem, masses, stiffs, extrapolate)
    aero = aero_table(gaf.reduced_frequencies, gaf.matrices, interpolation)
    vel = np.ascontiguousarray(problem.velocities, dtype=float)
    speeds = np.empty(nvar)
    freqs = np.empty(nvar)
    modes = np.empty(nvar, dtype=np.int64)
    status = np.empty(nvar, dtype=np.int64)
    soft = np.zeros(nvar, dtype=bool)
    peaks = np.full(nvar, np.nan)
    parts = np.zeros((nvar, n))
    counters = np.zeros((nvar, 5), dtype=np.int64)
    p0, u0 = _start_state(start_roots, start_vectors, nvar, n)
    p_end = np.zeros((nvar, n), dtype=complex)
    u_end = np.zeros((nvar, n, n), dtype=complex)
    args = (masses, stiffs, damps, aero.kt, aero.cr, aero.ci, problem.density,
            gaf.semichord, vel, float(speed_tol), float(tol), int(max_iter), G_TOL, HUMP_TOL,
            quasi_steady_k(gaf.reduced_frequencies), speeds, freqs, modes, status, soft, peaks,
            parts, counters,
            p0, u0, p_end, u_end)
    if n_jobs == 1 or nvar == 1:
        K.batch_serial(*args)
    else:
        _run_threads(args, nvar, n_jobs)
    out = _finish(problem, speeds, freqs, modes, [_STATUS[int(s)] for s in status], parts,
                  threshold, "pk")
    out.divergence_speed, out.extra["divergence_computed"] = _divergence(
        problem, stiffs, aero)
    out.soft = soft
    out.peak_damping = peaks
    out.extra["counters"] = counters
    out.extra["end_roots"] = p_end
    out.extra["end_vectors"] = u_end
    out.extra["counter_names"] = ("newton_solves", "real_axis_retries", "eig_fallbacks",
                                  "refine_steps", "newton_iterations")
    return out


def _start_state(p: np.ndarray | None, u: np.ndarray | None, nvar: int, n: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Checked start roots/vectors for the kernel (second axis 0: in-vacuo starts)."""
    if p is None and u is None:
        return np.zeros((nvar, 0), dtype=complex), np.zeros((nvar, 0, 0), dtype=complex)
    if p is None or u is None:
        raise InputError("start_roots and start_vectors go together (give both or neither)")
    pa = np.asarray(p, dtype=complex)
    ua = np.asarray(u, dtype=complex)
    if pa.ndim == 1:
        pa = pa[None]
    if ua.ndim == 2:
        ua = ua[None]
    if pa.shape != (nvar, n) or ua.shape != (nvar, n, n):
        raise InputError(f"start_roots/start_vectors must have shapes ({nvar}, {n}) and "
                         f"({nvar}, {n}, {n}), got {pa.shape} and {ua.shape}")
    if not (np.all(np.isfinite(pa)) and np.all(np.isfinite(ua))):
        raise InputError("start_roots/start_vectors have a non-finite entry")
    return np.ascontiguousarray(pa), np.ascontiguousarray(ua)


def _divergence(problem: FlutterProblem, stiffs: np.ndarray, aero: Any
                ) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised lowest divergence speed of each variant (non-singular K only)."""
    from flutterrisk.flutter._pk_numpy import interp_q_reference

    gaf = problem.gaf
    qr0, _ = interp_q_reference(aero, gaf.k_min if gaf.k_min > 0.01 else 0.0)
    nvar = stiffs.shape[0]
    out = np.full(nvar, np.inf)
    diag = np.abs(np.diagonal(stiffs, axis1=1, axis2=2))
    cond_ok = np.linalg.cond(stiffs) < 1e12
    idx = np.flatnonzero(cond_ok & (diag.min(axis=1) > 0))
    if idx.size:
        # q_D = 1 / mu for the real positive eigenvalues mu of K^-1 Q^R(0)
        mu = np.linalg.eigvals(np.linalg.solve(stiffs[idx], np.broadcast_to(
            qr0, (idx.size, *qr0.shape))))
        real = (np.abs(mu.imag) <= 1e-8 * np.abs(mu)) & (mu.real > 0)
        with np.errstate(divide="ignore"):
            qd = np.where(real, 1.0 / np.where(real, mu.real, 1.0), np.inf)
        vd = np.sqrt(2.0 * qd.min(axis=1) / problem.density)
        out[idx] = np.where(vd <= problem.velocities[-1], vd, np.inf)
    computed = np.zeros(nvar, dtype=bool)
    computed[idx] = True
    return out, computed


def _run_threads(args: tuple[Any, ...], nvar: int, n_jobs: int) -> None:
    """Run the GIL-free batch kernel on ``n_jobs`` threads, one chunk of variants each."""
    from concurrent.futures import ThreadPoolExecutor

    shared = args[3:15]
    per_var = (args[0], args[1], args[2])
    outs = args[15:]  # outputs and the per-variant start states: sliced alike
    edges = np.linspace(0, nvar, min(n_jobs, nvar) + 1).astype(int)

    def work(lo: int, hi: int) -> None:
        K.batch_serial(*(a[lo:hi] for a in per_var), *shared, *(o[lo:hi] for o in outs))

    with ThreadPoolExecutor(max_workers=len(edges) - 1) as pool:
        futs = [pool.submit(work, int(lo), int(hi)) for lo, hi in itertools.pairwise(edges)]
        for f in futs:
            f.result()


def _check_k_range(problem: FlutterProblem, masses: np.ndarray, stiffs: np.ndarray,
                   extrapolate: bool) -> None:
    """Refuse variants whose reduced frequencies leave the table (GAFTable.check_range)."""
    ell = np.linalg.cholesky(masses)
    li = np.linalg.inv(ell)
    w2 = np.linalg.eigvalsh(li @ stiffs @ np.swapaxes(li, 1, 2))
    om = np.sqrt(np.clip(w2, 0.0, None))
    b, vel, gaf = problem.semichord, problem.velocities, problem.gaf
    if not extrapolate:
        i = int(np.argmax(om[:, -1]))
        try:
            gaf.check_range(float(om[i, -1]) * b / float(vel[0]),
                            f"reduced frequency of the highest mode of variant {i} at "
                            f"V={vel[0]:.6g}")
        except InputError as exc:
            raise InputError(f"{exc} (or pass extrapolate=True)") from None
    rigid = om[:, 0] <= 1e-6 * np.maximum(om[:, -1], 1e-300)
    k_lo = 0.0 if np.any(rigid) else 0.5 * float(om[:, 0].min()) * b / float(vel[-1])
    gaf.check_range(k_lo, "reduced frequency of the lowest mode at V_max")


def _finish(problem: FlutterProblem, speeds: np.ndarray, freqs: np.ndarray,
            modes: np.ndarray, status: list[str], parts: np.ndarray, threshold: float,
            method: str) -> BatchFlutterResult:
    names = problem.model.names
    mech: list[str] = []
    for i in range(speeds.size):
        if not np.isfinite(speeds[i]) or parts[i].sum() <= 0:
            mech.append("")
            continue
        mech.append(label_from_participation(parts[i], names, threshold))
    speeds = np.where(np.isfinite(speeds), speeds, np.inf)
    return BatchFlutterResult(speeds, freqs, modes.astype(int), mech, status, parts, method)


def _batch_state_space(problem: FlutterProblem, masses: np.ndarray, stiffs: np.ndarray,
                       damps: np.ndarray, key: str, speed_tol: float, n_jobs: int = 1,
                       n_lags: int = 4, k_fit_max: float | None = None
                       ) -> BatchFlutterResult:
    """Delegate to the state-space batch kernel
    (:func:`flutterrisk.flutter.statespace.batch_flutter_speeds`)."""
    ss = importlib.import_module("flutterrisk.flutter.statespace")
    kind = "roger" if key == "ss-roger" else "minimum-state"
    # the fit range from the problem (the reduced frequencies its sweep meets, narrowed
    # until the fit is accurate at the nominal flutter k), as solve_state_space does
    rfa = (ss.auto_fit(problem, kind, n_lags, tol=speed_tol)[0] if k_fit_max is None
           else ss.fit_rfa(problem.gaf, kind=kind, n_lags=n_lags, k_fit_max=k_fit_max))
    vel = problem.velocities
    speeds, freqs, branch, codes, peaks = ss.batch_flutter_speeds(
        rfa, masses, stiffs, damps, problem.density, float(vel[0]), float(vel[-1]),
        tol=speed_tol, parallel=n_jobs > 1, peaks=True)
    speeds = np.asarray(speeds, dtype=float)
    codes = np.asarray(codes, dtype=int)
    reasons = {0: "ok", 1: "no-flutter", 2: "failed: unstable already at V_min",
               3: "failed: state-space sweep failed"}
    status = [reasons.get(int(c), f"failed: state-space code {int(c)}") for c in codes]
    ok = codes == 0
    speeds = np.where(ok, speeds, np.inf)
    modes = np.where(ok, np.asarray(branch, dtype=int), 0)
    parts = np.zeros((speeds.size, problem.model.n_modes))
    out = _finish(problem, speeds, np.where(ok, np.asarray(freqs, dtype=float), np.nan),
                  modes, status, parts, 0.15, "ss-roger" if kind == "roger"
                  else "ss-minimum-state")
    peaks = np.asarray(peaks, dtype=float)
    out.soft = ok & np.isfinite(peaks)
    out.peak_damping = np.where(ok, peaks, np.nan)
    out.extra["fit_error"] = getattr(rfa, "fit_error", None)
    out.mechanism = ["" for _ in out.mechanism]
    return out
