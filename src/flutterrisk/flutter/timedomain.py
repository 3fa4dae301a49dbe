"""Time-domain check of the state-space model (METHOD.md section 2).

Integrate ``x' = A x`` ([E3]) from an initial condition that excites every natural
mode, skip a few cycles of transient, count the peaks of the dominant modal
response and compare successive peak amplitudes: growing peaks mean a divergent
(flutter) response, decaying peaks a convergent one. The integration is exact for
the linear model (``x_{k+1} = expm(A dt) x_k``), so the only approximations are the
sampling of the peaks (refined by parabolic interpolation) and the finite record.
Bisection on the speed, at fixed density, gives the neutral point, which must agree
with the eigenvalue flutter speed of the same rational model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import scipy.linalg

from flutterrisk.aero.rfa import RationalApproximation, single_blas_thread
from flutterrisk.errors import InputError
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.statespace import fit_rfa, state_matrix
from flutterrisk.modal import ModalModel

__all__ = ["TimeDomainResult", "neutral_point_time_domain", "time_domain_check"]


@dataclass(frozen=True)
class TimeDomainResult:
    """Outcome of one time-domain simulation.

    Attributes
    ----------
    velocity, density : float
        Flight condition [m/s, kg/m^3 or deck units].
    verdict : {"convergent", "divergent"}
        Sign of the fitted growth of the peak amplitudes after the transient.
    growth_rate : float
        Slope of ``log(peak amplitude)`` versus time [1/s] (compare ``Re p``).
    growth_per_cycle : float
        Ratio of successive peak amplitudes implied by ``growth_rate``.
    frequency_hz : float
        Frequency from the mean peak spacing [Hz].
    n_peaks : int
        Peaks used (after the skipped transient cycles).
    mode : int
        1-based natural mode whose modal response was analysed (largest at the end).
    peak_times, peak_amplitudes : ndarray
        The peaks used [s], [modal amplitude].
    """

    velocity: float
    density: float
    verdict: Literal["convergent", "divergent"]
    growth_rate: float
    growth_per_cycle: float
    frequency_hz: float
    n_peaks: int
    mode: int
    peak_times: np.ndarray = field(repr=False)
    peak_amplitudes: np.ndarray = field(repr=False)


def _setup(problem_or_rfa: FlutterProblem | RationalApproximation,
           model: ModalModel | None, rfa: RationalApproximation | None,
           density: float | None, kind: str, n_lags: int
           ) -> tuple[RationalApproximation, ModalModel, float]:
    if isinstance(problem_or_rfa, FlutterProblem):
        pr = problem_or_rfa
        mdl = pr.model if model is None else model
        fit = rfa if rfa is not None else fit_rfa(pr.gaf, kind, n_lags)
        rho = pr.density if density is None else float(density)
    elif isinstance(problem_or_rfa, RationalApproximation):
        if model is None or density is None:
            raise InputError("time_domain_check with an RFA needs model= and density=")
        fit, mdl, rho = problem_or_rfa, model, float(density)
    else:
        raise InputError("the first argument must be a FlutterProblem or a "
                         f"RationalApproximation, got {type(problem_or_rfa).__name__}")
    return fit, mdl, rho


def _peaks(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Positive local maxima of ``y`` refined by a parabola through three samples."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & (y[1:-1] > 0)) + 1
    ym, y0, yp = y[i - 1], y[i], y[i + 1]
    den = ym - 2 * y0 + yp
    off = np.where(den != 0, 0.5 * (ym - yp) / np.where(den != 0, den, 1.0), 0.0)
    dt = t[1] - t[0]
    return t[i] + off * dt, y0 - 0.25 * (ym - yp) * off


def time_domain_check(
    problem_or_rfa: FlutterProblem | RationalApproximation,
    velocity: float,
    *,
    model: ModalModel | None = None,
    rfa: RationalApproximation | None = None,
    density: float | None = None,
    t_end: float | None = None,
    n_cycles_skip: int = 3,
    rng: np.random.Generator | int | None = None,
    kind: str = "minimum-state",
    n_lags: int = 4,
    samples_per_period: int = 64,
) -> TimeDomainResult:
    """Integrate the state equations at one speed and classify the response.

    Parameters
    ----------
    problem_or_rfa : FlutterProblem or RationalApproximation
        The problem (its RFA is fitted with :func:`fit_rfa` unless ``rfa`` is given),
        or an RFA together with ``model`` and ``density``.
    velocity : float
        True airspeed [m/s or deck units].
    model, rfa, density :
        Overrides / required companions (see above).
    t_end : float, optional
        Simulated time [s]; default ``n_cycles_skip + 60`` periods of the lowest
        non-zero natural frequency.
    n_cycles_skip : int
        Transient cycles (of the analysed response) skipped before counting peaks.
    rng : numpy Generator or int, optional
        Seed of the random modal amplitudes of the initial condition (all modes
        excited with amplitudes of 0.5-1.5 and random signs).
    kind, n_lags :
        RFA fitted when a problem is given without ``rfa``.
    samples_per_period : int
        Time steps per period of the highest natural frequency.

    Returns
    -------
    TimeDomainResult

    Raises
    ------
    InputError
        Bad speed/density, no elastic mode, too few peaks to decide.
    """
    fit, mdl, rho = _setup(problem_or_rfa, model, rfa, density, kind, n_lags)
    if not isinstance(n_cycles_skip, int | np.integer) or n_cycles_skip < 0:
        raise InputError(f"n_cycles_skip must be an integer >= 0, got {n_cycles_skip!r}")
    if samples_per_period < 8:
        raise InputError(f"samples_per_period must be >= 8, got {samples_per_period!r}")
    with single_blas_thread():
        a = state_matrix(fit, mdl, rho, velocity)
        w2, phi = scipy.linalg.eigh(mdl.stiffness, mdl.mass)
        f = np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)
        el = f[f > 1e-6 * max(float(f.max()), 1e-300)]
        if el.size == 0:
            raise InputError("the model has no elastic mode to excite")
        dt = 1.0 / (float(el.max()) * samples_per_period)
        if t_end is None:
            t_end = (n_cycles_skip + 60) / float(el.min())
        if not np.isfinite(t_end) or t_end <= 0:
            raise InputError(f"t_end must be finite and > 0, got {t_end!r}")
        nt = int(np.ceil(t_end / dt)) + 1
        n = mdl.n_modes
        gen = np.random.default_rng(rng)
        amp = gen.uniform(0.5, 1.5, n) * gen.choice([-1.0, 1.0], n)
        x = np.zeros(a.shape[0])
        x[:n] = phi @ amp
        x[n:2 * n] = phi @ (amp * 2 * np.pi * np.maximum(f, el.min()) * 0.5)
        step = scipy.linalg.expm(a * dt)
        eta = np.empty((nt, n))
        proj = phi.T @ mdl.mass  # modal coordinates eta = Phi^T M xi
        for i in range(nt):
            eta[i] = proj @ x[:n]
            x = step @ x
    t = np.arange(nt) * dt
    late = eta[nt // 2:]
    j = int(np.argmax(np.sqrt(np.mean(late**2, axis=0))))
    pt, pa = _peaks(t, eta[:, j])
    if pt.size < n_cycles_skip + 4:
        raise InputError(f"only {pt.size} peaks in {t_end:.4g} s at V={velocity:.6g}: "
                         "increase t_end")
    period = float(np.mean(np.diff(pt[pt.size // 2:])))
    keep = pt >= pt[0] + n_cycles_skip * period
    pt, pa = pt[keep], pa[keep]
    if pt.size < 4 or np.any(pa <= 0):
        raise InputError(f"too few usable peaks at V={velocity:.6g}: increase t_end")
    slope = float(np.polyfit(pt, np.log(pa), 1)[0])
    return TimeDomainResult(
        velocity=float(velocity), density=rho,
        verdict="divergent" if slope > 0 else "convergent",
        growth_rate=slope, growth_per_cycle=float(np.exp(slope * period)),
        frequency_hz=1.0 / period, n_peaks=int(pt.size), mode=j + 1,
        peak_times=pt, peak_amplitudes=pa)


def neutral_point_time_domain(
    problem: FlutterProblem,
    v_low: float,
    v_high: float,
    *,
    tol: float = 1e-3,
    rfa: RationalApproximation | None = None,
    density: float | None = None,
    t_end: float | None = None,
    n_cycles_skip: int = 3,
    rng: np.random.Generator | int | None = 0,
    kind: str = "minimum-state",
    n_lags: int = 4,
) -> float:
    """Bisect the speed between a convergent and a divergent response.

    Parameters
    ----------
    problem : FlutterProblem
        The problem (RFA fitted once unless ``rfa`` is given).
    v_low, v_high : float
        Bracket [m/s or deck units]: the response must be convergent at ``v_low``
        and divergent at ``v_high``.
    tol : float
        Relative width of the final bracket.
    rfa : RationalApproximation, optional
        Aerodynamics (default: fitted once, ``kind`` with ``n_lags`` lags).
    density : float, optional
        Air density (default the problem's).
    t_end : float, optional
        Simulated time [s] (as :func:`time_domain_check`).
    n_cycles_skip : int
        Transient cycles skipped before counting peaks.
    rng : Generator or int
        Seed of the initial condition, reused for every simulation.
    kind : str
        RFA kind when fitted here (``"minimum-state"`` or ``"roger"``).
    n_lags : int
        Its lag count.

    Returns
    -------
    float
        Midpoint of the final bracket (the neutral speed).

    Raises
    ------
    InputError
        If ``v_low >= v_high`` or the end responses do not bracket a crossing.
    """
    if not isinstance(problem, FlutterProblem):
        raise InputError(f"problem must be a FlutterProblem, got {type(problem).__name__}")
    lo, hi = float(v_low), float(v_high)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise InputError(f"need 0 < v_low < v_high, got v_low={v_low!r}, v_high={v_high!r}")
    if not 0 < tol < 0.5:
        raise InputError(f"tol must be in (0, 0.5), got {tol!r}")
    fit = rfa if rfa is not None else fit_rfa(problem.gaf, kind, n_lags)
    seed = int(np.random.default_rng(rng).integers(2**31))

    def check(v: float) -> str:
        return time_domain_check(problem, v, rfa=fit, density=density, t_end=t_end,
                                 n_cycles_skip=n_cycles_skip, rng=seed).verdict

    if check(lo) != "convergent":
        raise InputError(f"the response at v_low={lo:.6g} is not convergent")
    if check(hi) != "divergent":
        raise InputError(f"the response at v_high={hi:.6g} is not divergent")
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        if check(mid) == "divergent":
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)
