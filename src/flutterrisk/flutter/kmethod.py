"""The k method (V-g method) and NASTRAN's KE variant.

At each reduced frequency ``k`` the harmonic flutter equation is made an eigenproblem
by an artificial structural damping ``g`` (Theodorsen/Smilg; MSC Nastran Aeroelastic
Analysis User's Guide, K method):

    [ M + (rho b^2 / (2 k^2)) Q(ik) ] x = lambda K x,   lambda = (1 + i g) / omega^2,

so each root gives ``omega = 1 / sqrt(Re lambda)``, ``g = Im lambda / Re lambda`` and
``V = omega b / k``. ``g`` is the structural damping the structure would need for
neutral harmonic motion: flutter is ``g`` crossing from - to + as ``V`` grows (``k``
falls). Only at ``g = 0`` does the solution mean anything physical (Hassig 1971).
Viscous damping ``C`` enters as ``i omega C`` added to ``K``; since ``omega`` belongs to
the root, each root is corrected by a fixed-point iteration on its own ``omega``
(``K + i omega C`` re-solved, the root followed by MAC), so that at ``g = 0`` the
k-method and p-k roots coincide also for damped structures.

Branches are followed from the largest ``k`` (in-vacuo like) to the smallest by
eigenvector MAC (``solve_k``) or, without eigenvectors, by eigenvalue distance
(``solve_ke``, as NASTRAN's KE). Crossings are refined by Brent's method on
``g(k)`` with ``Q`` interpolated between table points (``refine=True``) or linearly
interpolated in ``V`` between table points.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np
import scipy.linalg
from scipy.optimize import brentq, linear_sum_assignment

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError
from flutterrisk.flutter._pk_numpy import aero_table, interp_q_reference
from flutterrisk.flutter.crossing import G_TOL
from flutterrisk.flutter.mechanism import mechanism_label
from flutterrisk.flutter.pk import divergence_pressures
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterPoint, FlutterSolution
from flutterrisk.flutter.tracking import MAC_WARN, mac_matrix, match_branches
from flutterrisk.modal import ModalModel

__all__ = [
    "solve_k",
    "solve_k_listed",
    "solve_ke",
]


def _k_eig(m: np.ndarray, kk: np.ndarray, q: np.ndarray, rho: float, b: float, k: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Roots ``lambda`` (n,) and vectors (n, n) of the k-method eigenproblem at ``k``."""
    a = m + (rho * b * b / (2.0 * k * k)) * q
    mu, x = scipy.linalg.eig(kk.astype(complex), a)  # mu = 1 / lambda, finite for SPD M
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = np.where(np.abs(mu) > 0, 1.0 / mu, np.inf + 0j)
    return lam, x


def _damped_root(m: np.ndarray, kk: np.ndarray, c: np.ndarray, q: np.ndarray, rho: float,
                 b: float, k: float, lam0: complex, x0: np.ndarray, max_iter: int = 30
                 ) -> tuple[complex, np.ndarray, bool]:
    """Correct one k-method root for viscous damping: ``(1+ig) K + i omega C``."""
    lam, x = complex(lam0), x0
    for _ in range(max_iter):
        if not (np.isfinite(lam) and lam.real > 0):
            return lam, x, False
        om = 1.0 / math.sqrt(lam.real)
        lams, xs = _k_eig(m, kk + 1j * om * c, q, rho, b, k)
        sc = np.where(np.isfinite(lams), mac_matrix(x, xs)[0], -1.0)
        i = int(np.argmax(sc))
        lam_new, x = complex(lams[i]), xs[:, i]
        if abs(lam_new - lam) <= 1e-12 * abs(lam_new):
            return lam_new, x, True
        lam = lam_new
    return lam, x, False


def _roots_to_vgf(lam: np.ndarray, b: float, k: float
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(V, g, f_Hz)`` of k-method roots; NaN where ``Re lambda <= 0`` or infinite."""
    ok = np.isfinite(lam) & (lam.real > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        om = np.where(ok, 1.0 / np.sqrt(np.where(ok, lam.real, 1.0)), np.nan)
        g = np.where(ok, lam.imag / np.where(ok, lam.real, 1.0), np.nan)
    return om * b / k, g, om / (2.0 * math.pi)


def solve_k(
    problem: FlutterProblem,
    *,
    reduced_frequencies: np.ndarray | None = None,
    refine: bool = True,
    divergence: bool = True,
    vectors: bool = True,
    interpolation: str = "spline",
) -> FlutterSolution:
    """k-method (V-g) flutter solution.

    Parameters
    ----------
    problem : FlutterProblem
        Structure, GAF table and density (``problem.velocities`` only sets ``V_max``
        for divergence reports; the k method has no speed table).
    reduced_frequencies : (n_k,) array_like, optional
        ``k`` values to solve at (> 0, within the GAF table); default: the table's
        positive ``k``. Solved in decreasing order (increasing speed).
    refine : bool
        Refine crossings by Brent's method on ``g(k)`` (``Q`` interpolated).
    divergence : bool
        Report static divergence (steady limit, as in :func:`solve_pk`).
    vectors : bool
        Track by eigenvector MAC (K method). ``False``: by eigenvalue distance only
        and no eigenvectors or mechanisms (NASTRAN KE).
    interpolation : {"spline", "linear"}
        Interpolation of ``Q`` between table points (used only when refining or at
        ``k`` not in the table).

    Returns
    -------
    FlutterSolution
        ``method="k"`` (or ``"ke"``); ``branch_velocities`` holds ``V = omega b / k``
        per branch and column; ``velocities`` holds the mean over branches of each
        column (use ``branch_velocities``).
    """
    gaf = problem.gaf
    model = problem.model
    b, rho = gaf.semichord, problem.density
    ks = _k_values(problem, reduced_frequencies)
    aero = aero_table(gaf.reduced_frequencies, gaf.matrices, interpolation)
    kk = model.stiffness
    n, nk = model.n_modes, ks.size
    msgs: list[str] = []

    def q_at(k: float) -> np.ndarray:
        r, ik = interp_q_reference(aero, k)
        return r + 1j * k * ik

    lam_all, vec_all = _track_k_roots(problem, ks, q_at, vectors, msgs)
    bv = np.empty((n, nk))
    damp = np.empty((n, nk))
    freq = np.empty((n, nk))
    for i, k in enumerate(ks):
        bv[:, i], damp[:, i], freq[:, i] = _roots_to_vgf(lam_all[:, i], b, float(k))
    points = _k_flutter_points(problem, q_at, ks, lam_all, vec_all, bv, damp, freq, refine,
                               vectors, msgs)
    finite = bv[np.isfinite(bv)]
    v_max = float(finite.max()) if finite.size else float("nan")
    if divergence:
        r0, _ = interp_q_reference(aero, 0.0)
        points += _k_divergence_points(problem, kk, r0, vec_all)
    points.sort(key=lambda pt: pt.velocity)
    with np.errstate(invalid="ignore"):
        col_v = np.array([np.nanmean(bv[:, i]) if np.any(np.isfinite(bv[:, i])) else np.nan
                          for i in range(nk)])
    return FlutterSolution(
        method="k" if vectors else "ke", velocities=col_v, density=rho, mach=problem.mach,
        damping=damp, frequency_hz=freq, eigenvalues=2j * math.pi * freq.astype(complex),
        points=points, v_max=v_max, branch_velocities=bv,
        eigenvectors=vec_all if vectors else None, warnings=msgs, mode_names=model.names,
        semichord=b)


def _k_values(problem: FlutterProblem, reduced_frequencies: np.ndarray | None) -> np.ndarray:
    """The reduced frequencies to solve at, validated, in decreasing order (increasing
    speed); default the GAF table's positive ``k``."""
    gaf = problem.gaf
    if reduced_frequencies is None:
        ks = gaf.reduced_frequencies[gaf.reduced_frequencies > 0]
    else:
        ks = np.asarray(reduced_frequencies, dtype=float).reshape(-1)
        if ks.size == 0 or not np.all(np.isfinite(ks)) or np.any(ks <= 0):
            raise InputError(f"reduced_frequencies must be finite and > 0, got {ks!r}")
        gaf.check_range(ks, "k-method reduced frequency")
    if ks.size < 2:
        raise InputError("the k method needs at least two positive reduced frequencies")
    return np.sort(ks)[::-1]


def _k_match(prev_lam: np.ndarray, prev_vec: np.ndarray, lam: np.ndarray, x: np.ndarray,
             vectors: bool, first: bool, k: float, msgs: list[str]) -> np.ndarray:
    """Permutation of the roots at ``k`` onto the branches of the previous ``k``: by
    eigenvector MAC (K; a warning in ``msgs`` for MAC < MAC_WARN after the first ``k``),
    or by frequency distance only (KE)."""
    n = lam.size
    if vectors:
        fin_prev = np.where(np.isfinite(prev_lam), prev_lam, 0.0)
        fin_new = np.where(np.isfinite(lam), lam, 0.0)
        perm, mac = match_branches(prev_vec, x, fin_prev, fin_new)
        low = [j + 1 for j in range(n) if mac[j] < MAC_WARN]
        if not first and low:
            msgs.append(f"ambiguous tracking (MAC < {MAC_WARN}) of modes {low} at "
                        f"k={k:.4g}")
        return perm
    # KE: match by the distance of 1/sqrt(lambda) (frequency) only
    om_p = 1.0 / np.sqrt(np.where(np.isfinite(prev_lam), prev_lam, 1e300))
    om_n = 1.0 / np.sqrt(np.where(np.isfinite(lam), lam, 1e300))
    cost = np.abs(om_p[:, None] - om_n[None, :])
    _, perm = linear_sum_assignment(cost)
    return perm


def _track_k_roots(problem: FlutterProblem, ks: np.ndarray,
                   q_at: Callable[[float], np.ndarray], vectors: bool,
                   msgs: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """Roots ``lambda`` (n, nk) and eigenvectors (n, n, nk) at every ``k``, tracked into
    branches from the in-vacuo modes, corrected for viscous damping when there is any."""
    model = problem.model
    b, rho = problem.gaf.semichord, problem.density
    m, kk = model.mass, model.stiffness
    n, nk = model.n_modes, ks.size
    c = model.damping_matrix
    damped = bool(np.any(c != 0))
    lam_all = np.empty((n, nk), dtype=complex)
    vec_all = np.empty((n, n, nk), dtype=complex)
    w2, phi = scipy.linalg.eigh(kk, m)
    prev_vec = phi.astype(complex)
    prev_lam = np.where(w2 > 1e-12 * max(w2.max(), 1e-300), 1.0 / np.maximum(w2, 1e-300),
                        np.inf) + 0j
    for i, k in enumerate(ks):
        lam, x = _k_eig(m, kk, q_at(float(k)), rho, b, float(k))
        perm = _k_match(prev_lam, prev_vec, lam, x, vectors, i == 0, k, msgs)
        lam, x = lam[perm], x[:, perm]
        if damped:
            qk = q_at(float(k))
            for j in range(n):
                lj, xj, ok = _damped_root(m, kk, c, qk, rho, b, float(k), lam[j], x[:, j])
                if ok:
                    lam[j], x[:, j] = lj, xj
        lam_all[:, i] = lam
        vec_all[:, :, i] = x.T
        prev_lam, prev_vec = lam, x
    return lam_all, vec_all


def _k_flutter_points(problem: FlutterProblem, q_at: Callable[[float], np.ndarray],
                      ks: np.ndarray, lam_all: np.ndarray, vec_all: np.ndarray,
                      bv: np.ndarray, damp: np.ndarray, freq: np.ndarray, refine: bool,
                      vectors: bool, msgs: list[str]) -> list[FlutterPoint]:
    """A flutter point for every sign change of a branch's ``g`` (- to +, by more than
    G_TOL) between consecutive ``k``, except at zero-frequency roots."""
    n, nk = damp.shape
    points: list[FlutterPoint] = []
    # Zero-frequency roots (rigid-body modes, V = omega b / k ~ 0) carry no meaningful
    # k-method damping: a sign change there is not flutter (it used to be reported at V = 0).
    f_floor = 1e-4 * max(float(np.nanmax(freq)) if np.any(np.isfinite(freq)) else 0.0, 1e-300)
    for j in range(n):
        for i in range(1, nk):
            ga, gb = damp[j, i - 1], damp[j, i]
            if not (np.isfinite(ga) and np.isfinite(gb) and ga < 0.0 < gb and gb - ga > G_TOL):
                continue
            if max(abs(freq[j, i - 1]), abs(freq[j, i])) < f_floor:
                continue
            points.append(_k_crossing(problem, q_at, ks, j, i, lam_all, vec_all, bv, damp,
                                      freq, refine, vectors, msgs))
    return points


def _k_divergence_points(problem: FlutterProblem, kk: np.ndarray, r0: np.ndarray,
                         vec_all: np.ndarray) -> list[FlutterPoint]:
    """Static divergence (steady aerodynamics ``r0``) below the problem's largest speed,
    each named by the branch whose last eigenvector it resembles most."""
    model = problem.model
    rho = problem.density
    qd, xd = divergence_pressures(kk, r0)
    points: list[FlutterPoint] = []
    for i in range(qd.size):
        vd = math.sqrt(2.0 * qd[i] / rho)
        if vd > problem.velocities[-1]:
            continue
        xv = xd[:, i].astype(complex)
        macs = mac_matrix(vec_all[:, :, -1].T, xv)[:, 0]
        label, part = mechanism_label(xv, model)
        points.append(FlutterPoint(
            velocity=vd, frequency_hz=0.0, density=rho, mach=problem.mach,
            mode=int(np.argmax(macs)) + 1, mechanism=label, kind="divergence",
            reduced_frequency=0.0, dynamic_pressure=float(qd[i]), participation=part,
            reduced_velocity=_rv(problem, vd)))
    return points


def solve_ke(problem: FlutterProblem, **options: object) -> FlutterSolution:
    """NASTRAN KE: the k method without eigenvectors (tracking by frequency distance).

    Parameters
    ----------
    problem : FlutterProblem
        The flutter problem.
    **options
        Keyword options of :func:`solve_k` (``vectors`` is set to False).

    Returns
    -------
    FlutterSolution
        As :func:`solve_k`.
    """
    return solve_k(problem, vectors=False, **options)  # type: ignore[arg-type]


def _rv(problem: FlutterProblem, v: float) -> float | None:
    w = problem.reference_frequency
    return None if w is None else v / (problem.semichord * w)


def _k_crossing(problem: FlutterProblem, q_at: Callable[[float], np.ndarray], ks: np.ndarray,
                j: int, i: int,
                lam_all: np.ndarray, vec_all: np.ndarray, bv: np.ndarray, damp: np.ndarray,
                freq: np.ndarray, refine: bool, vectors: bool, msgs: list[str]) -> FlutterPoint:
    model = problem.model
    b, rho = problem.semichord, problem.density
    ka, kb = float(ks[i - 1]), float(ks[i])
    ua = vec_all[j, :, i - 1]
    lam_a = lam_all[j, i - 1]

    cmat = model.damping_matrix

    def root(k: float) -> tuple[complex, np.ndarray]:
        qk = q_at(k)
        lam, x = _k_eig(model.mass, model.stiffness, qk, rho, b, k)
        if vectors:
            sc = mac_matrix(ua, x)[0] - 0.1 * np.abs(lam - lam_a) / abs(lam_a)
        else:
            sc = -np.abs(lam - lam_a)
        sc = np.where(np.isfinite(lam) & (lam.real > 0), sc, -np.inf)
        c = int(np.argmax(sc))
        if np.any(cmat != 0):
            lj, xj, _ = _damped_root(model.mass, model.stiffness, cmat, qk, rho, b, k,
                                     complex(lam[c]), x[:, c])
            return lj, xj
        return complex(lam[c]), x[:, c]

    def gfun(k: float) -> float:
        lam, _ = root(k)
        return lam.imag / lam.real

    kf = None
    if refine:
        try:
            kf = float(brentq(gfun, kb, ka, xtol=1e-10 * ka))
        except ValueError:
            msgs.append(f"k-method refinement of mode {j + 1} in k=[{kb:.4g}, {ka:.4g}] failed; "
                        "linear interpolation used")
    if kf is not None:
        lam, u = root(kf)
        om = 1.0 / math.sqrt(lam.real)
        vf, fhz = om * b / kf, om / (2 * math.pi)
    else:
        ga, gb = damp[j, i - 1], damp[j, i]
        t = -ga / (gb - ga)
        vf = float(bv[j, i - 1] + t * (bv[j, i] - bv[j, i - 1]))
        fhz = float(freq[j, i - 1] + t * (freq[j, i] - freq[j, i - 1]))
        kf = 2 * math.pi * fhz * b / vf
        u = (1 - t) * ua + t * vec_all[j, :, i]
    slope = float((damp[j, i] - damp[j, i - 1]) / (bv[j, i] - bv[j, i - 1]))
    if vectors:
        label, part = mechanism_label(u, model)
    else:
        label, part = f"branch {j + 1} (KE: no eigenvectors)", ()
    return FlutterPoint(
        velocity=float(vf), frequency_hz=float(fhz), density=rho, mach=problem.mach, mode=j + 1,
        mechanism=label, kind="flutter", reduced_frequency=float(kf),
        dynamic_pressure=0.5 * rho * vf * vf, damping_slope=slope, participation=part,
        reduced_velocity=_rv(problem, float(vf)))


def solve_k_listed(
    model: ModalModel,
    gaf: GAFTable,
    density: float,
    reduced_frequencies: np.ndarray | Sequence[float],
    *,
    vectors: bool = True,
    refine: bool = False,
    divergence: bool = False,
    interpolation: str = "spline",
    name: str = "",
) -> FlutterSolution:
    """K / KE at a listed set of reduced frequencies, columns in the order listed.

    NASTRAN semantics (FLFACT reduced frequencies of a K/KE FLUTTER card): ``gaf``
    holds ``Q_hh`` at the listed ``k`` themselves, crossings are interpolated linearly
    in ``V`` between listed points (``refine=False``; ``refine=True`` refines on ``Q``
    splined between them), no divergence search by default; the columns of the result
    follow the list as given (the f06 order, duplicates kept). K tracks branches by
    eigenvector MAC (``vectors=True``), KE by frequency distance, from the highest
    ``k`` down (:func:`solve_k`).

    Parameters
    ----------
    model : ModalModel
        Generalised structural matrices.
    gaf : GAFTable
        ``Q_hh`` tabulated at (at least) the distinct listed ``k``.
    density : float
        Air density [deck units].
    reduced_frequencies : (n_k,) array_like
        The listed ``k`` (magnitudes used), at least two distinct, all > 0.
    vectors, refine, divergence, interpolation :
        As :func:`solve_k`.
    name : str
        Problem label.

    Returns
    -------
    FlutterSolution
        Branches per listed ``k`` (columns in the order given) and the crossings.

    Raises
    ------
    InputError
        Non-finite or non-positive ``k``, or fewer than two distinct values.
    """
    ks = np.abs(np.asarray(reduced_frequencies, dtype=float).reshape(-1))
    if ks.size == 0 or np.any(ks <= 0) or not np.all(np.isfinite(ks)):
        raise InputError(f"K/KE reduced frequencies must be finite and > 0, got "
                         f"{np.asarray(reduced_frequencies).tolist()}")
    uk = np.unique(ks)
    if uk.size < 2:
        raise InputError("the K/KE method needs at least two distinct reduced frequencies")
    # FlutterProblem needs a speed: it only bounds the divergence reports
    if model.frequencies_hz is not None:
        w_max = 2.0 * np.pi * float(np.max(model.frequencies_hz))
    else:
        w_max = float(np.max(np.sqrt(np.abs(np.diag(model.stiffness) / np.diag(model.mass)))))
    v_hi = max(2.0 * w_max * gaf.semichord / float(uk[0]), 1e-12)
    prob = FlutterProblem(model, gaf, density, np.array([v_hi]), name=name)
    sol = solve_k(prob, reduced_frequencies=uk, refine=refine, divergence=divergence,
                  vectors=vectors, interpolation=interpolation)
    # solve_k runs k downwards: put the columns back in the listed order
    col = {float(k): i for i, k in enumerate(np.sort(uk)[::-1])}
    order = np.array([col[float(k)] for k in ks])
    bv = None if sol.branch_velocities is None else sol.branch_velocities[:, order]
    vec = None if sol.eigenvectors is None else sol.eigenvectors[:, :, order]
    return replace(sol, velocities=sol.velocities[order], damping=sol.damping[:, order],
                   frequency_hz=sol.frequency_hz[:, order],
                   eigenvalues=sol.eigenvalues[:, order], branch_velocities=bv,
                   eigenvectors=vec)
