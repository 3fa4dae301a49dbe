"""Analytic flutter-speed sensitivities to structural parameters (METHOD.md section 2).

A structural parameter ``theta`` enters as ``M(theta) = M + theta dM``,
``K(theta) = K + theta dK`` (optionally ``C + theta dC``), evaluated at ``theta = 0``.
At the flutter point the critical eigenvalue ``p`` satisfies ``Re p = 0``. With right
and left eigenvectors ``x``, ``y`` of a simple eigenvalue, ``dp = y^H dA x / y^H x``, and
the neutral-stability condition held along the perturbation gives

    dV/dtheta     = -(d Re p / d theta) / (d Re p / d V)
    domega/dtheta =   d Im p / d theta + (d Im p / d V) dV/dtheta

Two flavours:

``method="state-space"``
    ``p`` is an eigenvalue of the state matrix ``A`` of [E3] with a rational
    approximation of ``Q`` (``dA/dV`` and ``dA/dtheta`` are analytic).
``method="pk"``
    The frequency-domain neutral point ``T(omega, V) x = 0`` with
    ``T = -omega^2 M + i omega C + K - q Q(i k)``, ``k = omega b / V``, and ``Q``
    interpolated from the table by cubic splines in k (so that ``dQ/dk`` exists).
    The neutral point is the p-k flutter point (``p = i omega``); the unknowns
    ``(omega, V)`` and the derivatives come from the 2 x 2 real system of the
    eigenvalue ``mu`` of ``T`` that vanishes.

Both are exact derivatives of their own discretised problem, so they agree with
central finite differences of the same problem to O(h^2) (tested) as long as the
critical mechanism does not switch within the step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.interpolate
import scipy.linalg

from flutterrisk.aero.rfa import RationalApproximation, single_blas_thread
from flutterrisk.errors import ConvergenceError, InputError
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterPoint
from flutterrisk.flutter.statespace import dstate_dv, fit_rfa, state_matrix
from flutterrisk.modal import ModalModel

__all__ = [
    "SensitivityResult",
    "entry_parameters",
    "finite_difference_sensitivity",
    "flutter_speed_sensitivity",
    "neutral_point",
]

Method = Literal["state-space", "pk"]
ParamSpec = tuple[np.ndarray, ...]


@dataclass(frozen=True)
class SensitivityResult:
    """Derivatives of the flutter point with respect to one parameter.

    Attributes
    ----------
    parameter : str
        Name of the parameter.
    dv_dtheta : float
        ``dV_F / dtheta`` [m/s per unit theta].
    domega_dtheta : float
        ``d omega_F / dtheta`` [rad/s per unit theta].
    velocity : float
        Flutter speed at ``theta = 0`` [m/s].
    omega : float
        Flutter circular frequency at ``theta = 0`` [rad/s].
    method : str
        ``"state-space"`` or ``"pk"`` (``"fd-..."`` for finite differences).
    """

    parameter: str
    dv_dtheta: float
    domega_dtheta: float
    velocity: float
    omega: float
    method: str

    @property
    def dfreq_hz_dtheta(self) -> float:
        """``d f_F / dtheta`` [Hz per unit theta]."""
        return self.domega_dtheta / (2 * math.pi)

    @property
    def relative(self) -> float:
        """``(dV/dtheta) / V``: relative speed change per unit theta."""
        return self.dv_dtheta / self.velocity


def entry_parameters(model: ModalModel, entries: Sequence[tuple[str, int, int]],
                     relative: bool = True) -> dict[str, ParamSpec]:
    """Parameters for individual ``M`` / ``K`` entries (symmetric perturbations).

    Parameters
    ----------
    model : ModalModel
        The nominal model.
    entries : sequence of (matrix, i, j)
        ``matrix`` is ``"M"`` or ``"K"``; 0-based indices; ``(i, j)`` and ``(j, i)`` are
        perturbed together.
    relative : bool
        ``theta`` is the relative change of the entry (``d = M_ij e_ij``); else an
        absolute change (``d = e_ij``).

    Returns
    -------
    dict
        ``{"K[0,0]": (dM, dK), ...}`` for :func:`flutter_speed_sensitivity`.
    """
    n = model.n_modes
    out: dict[str, ParamSpec] = {}
    for which, i, j in entries:
        if which not in ("M", "K"):
            raise InputError(f"matrix must be 'M' or 'K', got {which!r}")
        if not (0 <= i < n and 0 <= j < n):
            raise InputError(f"entry ({i}, {j}) outside the {n} x {n} matrices")
        base = model.mass if which == "M" else model.stiffness
        e = np.zeros((n, n))
        e[i, j] = e[j, i] = 1.0
        d = e * (base[i, j] if relative else 1.0)
        if relative and base[i, j] == 0:
            raise InputError(f"{which}[{i},{j}] is 0: use relative=False")
        z = np.zeros((n, n))
        out[f"{which}[{i},{j}]"] = (d, z) if which == "M" else (z, d)
    return out


def _parse(parameters: Mapping[str, Sequence[np.ndarray]], n: int
           ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    if not isinstance(parameters, Mapping) or not parameters:
        raise InputError("parameters must be a non-empty dict name -> (dM, dK[, dC])")
    out = {}
    for name, spec in parameters.items():
        if len(spec) not in (2, 3):
            raise InputError(f"parameter {name!r}: expected (dM, dK) or (dM, dK, dC)")
        mats = []
        for label, m in zip(("dM", "dK", "dC"), spec):
            arr = np.zeros((n, n)) if m is None else np.asarray(m, dtype=float)
            if arr.shape != (n, n) or not np.all(np.isfinite(arr)):
                raise InputError(f"parameter {name!r}: {label} must be a finite ({n}, {n}) "
                                 f"matrix, got shape {arr.shape}")
            mats.append(arr)
        if len(mats) == 2:
            mats.append(np.zeros((n, n)))
        out[str(name)] = (mats[0], mats[1], mats[2])
    return out


def _perturbed(model: ModalModel, dm: np.ndarray, dk: np.ndarray, dc: np.ndarray,
               h: float) -> ModalModel:
    return ModalModel(model.mass + h * dm, model.stiffness + h * dk,
                      model.damping_matrix + h * dc, model.mode_names, None)


# --------------------------------------------------------------------------- state space

def _left_right(a: np.ndarray, p0: complex) -> tuple[complex, np.ndarray, np.ndarray]:
    lam, yl, xr = scipy.linalg.eig(a, left=True, right=True)
    i = int(np.argmin(np.abs(lam - p0)))
    return complex(lam[i]), xr[:, i], yl[:, i]


def _ss_neutral(rfa: RationalApproximation, model: ModalModel, rho: float, v0: float,
                p0: complex, tol: float = 1e-13, max_iter: int = 50
                ) -> tuple[float, complex, np.ndarray, np.ndarray]:
    """Newton on ``Re p(V) = 0`` for the eigenvalue continued from ``p0`` at ``v0``."""
    v, p = float(v0), complex(p0)
    for _ in range(max_iter):
        a = state_matrix(rfa, model, rho, v)
        p, x, y = _left_right(a, p)
        dp = complex(y.conj() @ dstate_dv(rfa, model, rho, v) @ x / (y.conj() @ x))
        if dp.real == 0:
            raise ConvergenceError("d Re p / dV = 0 at the flutter point (tangent crossing)")
        dv = -p.real / dp.real
        v_new = v + dv
        if not np.isfinite(v_new) or v_new <= 0:
            raise ConvergenceError(f"Newton on the neutral point left the speed range "
                                   f"(V={v_new!r})")
        if abs(dv) <= tol * abs(v):
            v = v_new
            a = state_matrix(rfa, model, rho, v)
            p, x, y = _left_right(a, p + dp * dv)
            return v, p, x, y
        p = p + dp * dv
        v = v_new
    raise ConvergenceError(f"neutral point not converged in {max_iter} Newton steps")


def _ss_dA(rfa: RationalApproximation, model: ModalModel, rho: float, v: float,
           dm: np.ndarray, dk: np.ndarray, dc: np.ndarray) -> np.ndarray:
    n = model.n_modes
    b = rfa.semichord
    a = state_matrix(rfa, model, rho, v)
    mbar = model.mass - 0.5 * rho * b * b * rfa.a2
    minv = np.linalg.inv(mbar)
    dg = np.zeros((n, a.shape[1]))
    dg[:, :n] = -dk
    dg[:, n:2 * n] = -dc
    da = np.zeros_like(a)
    da[n:2 * n] = minv @ (dg - dm @ a[n:2 * n])
    return da


# --------------------------------------------------------------------------- p-k (frequency)

class _SplineQ:
    """``Q(k)`` and ``dQ/dk`` by cubic splines of the real and imaginary parts."""

    def __init__(self, problem: FlutterProblem) -> None:
        g = problem.gaf
        if g.reduced_frequencies.size < 4:
            raise InputError("method='pk' sensitivities need at least 4 tabulated k values")
        self.k_max = g.k_max
        self.sr = scipy.interpolate.CubicSpline(g.reduced_frequencies, g.matrices.real,
                                                axis=0)
        self.si = scipy.interpolate.CubicSpline(g.reduced_frequencies, g.matrices.imag,
                                                axis=0)

    def q(self, k: float) -> np.ndarray:
        return self.sr(k) + 1j * self.si(k)

    def dq(self, k: float) -> np.ndarray:
        return self.sr(k, 1) + 1j * self.si(k, 1)


def _pk_eig(t: np.ndarray) -> tuple[complex, np.ndarray, np.ndarray]:
    lam, yl, xr = scipy.linalg.eig(t, left=True, right=True)
    i = int(np.argmin(np.abs(lam)))
    return complex(lam[i]), xr[:, i], yl[:, i]


def _pk_terms(model: ModalModel, sq: _SplineQ, rho: float, b: float, w: float, v: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    k = w * b / v
    q = 0.5 * rho * v * v
    qk, dqk = sq.q(k), sq.dq(k)
    m, c, kk = model.mass, model.damping_matrix, model.stiffness
    t = -w * w * m + 1j * w * c + kk - q * qk
    t_w = -2 * w * m + 1j * c - q * dqk * (b / v)
    t_v = -rho * v * qk + q * dqk * (w * b / v**2)
    return t, t_w, t_v


def _pk_neutral(model: ModalModel, sq: _SplineQ, rho: float, b: float, w0: float, v0: float,
                tol: float = 1e-13, max_iter: int = 60
                ) -> tuple[float, float, complex, complex, np.ndarray, np.ndarray]:
    w, v = float(w0), float(v0)
    for _ in range(max_iter):
        t, t_w, t_v = _pk_terms(model, sq, rho, b, w, v)
        mu, x, y = _pk_eig(t)
        den = y.conj() @ x
        mu_w = complex(y.conj() @ t_w @ x / den)
        mu_v = complex(y.conj() @ t_v @ x / den)
        jac = np.array([[mu_w.real, mu_v.real], [mu_w.imag, mu_v.imag]])
        step = np.linalg.solve(jac, [-mu.real, -mu.imag])
        w, v = w + step[0], v + step[1]
        if not (np.isfinite(w) and np.isfinite(v) and w > 0 and v > 0):
            raise ConvergenceError("p-k neutral-point Newton diverged")
        if abs(step[1]) <= tol * v and abs(step[0]) <= tol * w:
            t, t_w, t_v = _pk_terms(model, sq, rho, b, w, v)
            mu, x, y = _pk_eig(t)
            den = y.conj() @ x
            return (w, v, complex(y.conj() @ t_w @ x / den), complex(y.conj() @ t_v @ x / den),
                    x, y)
    raise ConvergenceError(f"p-k neutral point not converged in {max_iter} Newton steps")


# --------------------------------------------------------------------------- public

def _start_point(problem: FlutterProblem, point: FlutterPoint | None,
                 rfa: RationalApproximation | None, method: str
                 ) -> tuple[float, float]:
    if point is not None:
        if point.kind != "flutter":
            raise InputError("point must be a flutter (not divergence) point")
        return float(point.velocity), 2 * math.pi * float(point.frequency_hz)
    if method == "pk":
        from flutterrisk.flutter.pk import solve_pk

        sol = solve_pk(problem, extrapolate=True)
    else:
        from flutterrisk.flutter.statespace import solve_state_space

        sol = solve_state_space(problem, rfa=rfa if rfa is not None else "minimum-state",
                                tol=1e-5)
    c = sol.critical
    if c is None:
        raise InputError(f"no flutter below V_max = {sol.v_max:.6g}: nothing to differentiate")
    return float(c.velocity), 2 * math.pi * float(c.frequency_hz)


def neutral_point(problem: FlutterProblem, *, method: Method = "state-space",
                  point: FlutterPoint | None = None, rfa: RationalApproximation | None = None,
                  model: ModalModel | None = None) -> tuple[float, float]:
    """Flutter speed and circular frequency converged to machine precision.

    Parameters
    ----------
    problem : FlutterProblem
        The problem; ``model`` replaces its structure when given (perturbed variants).
    method : {"state-space", "pk"}
        Which neutral condition (see the module docstring).
    point : FlutterPoint, optional
        Starting guess (default: the critical point of a solve).
    rfa : RationalApproximation, optional
        State-space aerodynamics (default: fitted minimum state, 4 lags).
    model : ModalModel, optional
        Structure replacing the problem's (a perturbed variant).

    Returns
    -------
    (V_F, omega_F) : tuple of float
        [m/s], [rad/s].
    """
    mdl = problem.model if model is None else model
    with single_blas_thread():
        if method == "state-space":
            fit = rfa if rfa is not None else fit_rfa(problem.gaf, "minimum-state", 4)
            v0, w0 = _start_point(problem, point, fit, method)
            v, p, _, _ = _ss_neutral(fit, mdl, problem.density, v0, 1j * w0)
            return v, abs(p.imag)
        if method == "pk":
            sq = _SplineQ(problem)
            v0, w0 = _start_point(problem, point, None, method)
            w, v, *_ = _pk_neutral(mdl, sq, problem.density, problem.semichord, w0, v0)
            return v, w
    raise InputError(f"method must be 'state-space' or 'pk', got {method!r}")


def flutter_speed_sensitivity(
    problem: FlutterProblem,
    parameters: Mapping[str, Sequence[np.ndarray]],
    *,
    point: FlutterPoint | None = None,
    method: Method = "state-space",
    rfa: RationalApproximation | None = None,
) -> dict[str, SensitivityResult]:
    """Analytic ``dV_F/dtheta`` and ``domega_F/dtheta`` at the flutter point.

    Parameters
    ----------
    problem : FlutterProblem
        Nominal problem (fixed density; the aerodynamics do not depend on theta).
    parameters : dict
        ``name -> (dM, dK)`` or ``(dM, dK, dC)``: derivative matrices of the
        generalised mass, stiffness (and damping) per unit ``theta``. Named physical
        parameters: the caller supplies their ``dM, dK`` (e.g. from the FE model);
        individual entries: :func:`entry_parameters`.
    point : FlutterPoint, optional
        Starting guess of the flutter point (default: the critical point of a solve
        with the same method); it is refined by Newton to machine precision.
    method : {"state-space", "pk"}
        Neutral condition differentiated (see the module docstring).
    rfa : RationalApproximation, optional
        State-space aerodynamics (default: :func:`fit_rfa` minimum state, 4 lags).

    Returns
    -------
    dict of SensitivityResult
        One per parameter.

    Raises
    ------
    InputError
        Bad parameter matrices or method, or no flutter in the speed range.
    ConvergenceError
        If the neutral point cannot be converged (e.g. a tangent crossing).
    """
    if not isinstance(problem, FlutterProblem):
        raise InputError(f"problem must be a FlutterProblem, got {type(problem).__name__}")
    if method not in ("state-space", "pk"):
        raise InputError(f"method must be 'state-space' or 'pk', got {method!r}")
    params = _parse(parameters, problem.model.n_modes)
    model = problem.model
    rho = problem.density
    out: dict[str, SensitivityResult] = {}
    with single_blas_thread():
        if method == "state-space":
            fit = rfa if rfa is not None else fit_rfa(problem.gaf, "minimum-state", 4)
            v0, w0 = _start_point(problem, point, fit, method)
            v, p, x, y = _ss_neutral(fit, model, rho, v0, 1j * w0)
            den = y.conj() @ x
            p_v = complex(y.conj() @ dstate_dv(fit, model, rho, v) @ x / den)
            for name, (dm, dk, dc) in params.items():
                p_t = complex(y.conj() @ _ss_dA(fit, model, rho, v, dm, dk, dc) @ x / den)
                dv = -p_t.real / p_v.real
                dw = p_t.imag + p_v.imag * dv
                sign = 1.0 if p.imag >= 0 else -1.0
                out[name] = SensitivityResult(name, float(dv), float(sign * dw), float(v),
                                              abs(p.imag), method)
            return out
        sq = _SplineQ(problem)
        v0, w0 = _start_point(problem, point, None, method)
        w, v, mu_w, mu_v, x, y = _pk_neutral(model, sq, rho, problem.semichord, w0, v0)
        den = y.conj() @ x
        jac = np.array([[mu_w.real, mu_v.real], [mu_w.imag, mu_v.imag]])
        for name, (dm, dk, dc) in params.items():
            mu_t = complex(y.conj() @ (-w * w * dm + 1j * w * dc + dk) @ x / den)
            dw, dv = np.linalg.solve(jac, [-mu_t.real, -mu_t.imag])
            out[name] = SensitivityResult(name, float(dv), float(dw), float(v), float(w),
                                          method)
    return out


def finite_difference_sensitivity(
    problem: FlutterProblem,
    parameters: Mapping[str, Sequence[np.ndarray]],
    *,
    step: float = 1e-4,
    point: FlutterPoint | None = None,
    method: Method = "state-space",
    rfa: RationalApproximation | None = None,
) -> dict[str, SensitivityResult]:
    """Central finite differences of the converged neutral point (the check).

    ``theta = +-step`` for each parameter; the neutral point of each perturbed model
    is converged by Newton from the nominal one (same method and aerodynamics as
    :func:`flutter_speed_sensitivity`), so the truncation error is O(step^2).

    Parameters
    ----------
    problem : FlutterProblem
        The nominal problem.
    parameters : dict
        ``name -> (dM, dK)`` or ``(dM, dK, dC)`` as :func:`flutter_speed_sensitivity`.
    step : float
        ``theta`` step, > 0.
    point : FlutterPoint, optional
        Starting guess of the nominal flutter point.
    method : {"state-space", "pk"}
        Which neutral condition.
    rfa : RationalApproximation, optional
        State-space aerodynamics (default: fitted minimum state, 4 lags).

    Returns
    -------
    dict of str to SensitivityResult
        ``dV_F/dtheta`` and ``domega_F/dtheta`` per parameter.
    """
    if not (np.isfinite(step) and step > 0):
        raise InputError(f"step must be finite and > 0, got {step!r}")
    params = _parse(parameters, problem.model.n_modes)
    fit = None
    if method == "state-space":
        fit = rfa if rfa is not None else fit_rfa(problem.gaf, "minimum-state", 4)
    v0, w0 = neutral_point(problem, method=method, point=point, rfa=fit)
    start = FlutterPoint(v0, w0 / (2 * math.pi), problem.density, problem.mach, 0, "")
    out = {}
    for name, (dm, dk, dc) in params.items():
        vals = []
        for h in (step, -step):
            mdl = _perturbed(problem.model, dm, dk, dc, h)
            vals.append(neutral_point(problem, method=method, point=start, rfa=fit,
                                      model=mdl))
        dv = (vals[0][0] - vals[1][0]) / (2 * step)
        dw = (vals[0][1] - vals[1][1]) / (2 * step)
        out[name] = SensitivityResult(name, float(dv), float(dw), v0, w0, f"fd-{method}")
    return out

