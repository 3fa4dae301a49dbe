"""Result containers shared by all flutter solution methods.

Damping convention (NASTRAN's): an eigenvalue ``p = omega (gamma + i)`` gives
structural-damping-equivalent ``g = 2 gamma = 2 Re(p) / Im(p)``; flutter is the
crossing of ``g`` from negative to positive. Mode numbers are 1-based in every
output (as NASTRAN's ``POINT =``), 0-based in array indices.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = [
    "FlutterPoint",
    "FlutterSolution",
]


FlutterKind = Literal["flutter", "divergence"]


def _finite_or_none(values: np.ndarray) -> list[float | None]:
    """Values as a JSON-ready list, NaN/inf replaced by None."""
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=float)]


@dataclass(frozen=True)
class FlutterPoint:
    """One instability crossing.

    Attributes
    ----------
    velocity : float
        Flutter (or divergence) speed [m/s or deck units].
    frequency_hz : float
        Frequency of the unstable branch at the crossing [Hz] (0 for divergence).
    density : float
        Air density [kg/m^3 or deck units].
    mach : float
        Mach number.
    mode : int
        1-based index of the unstable branch (the structural mode it started from).
    mechanism : str
        Label of the dominant modes in the flutter eigenvector, e.g.
        ``"mode 1 + mode 2"`` or ``"plunge + pitch"``.
    kind : {"flutter", "divergence"}
        Dynamic (oscillatory) flutter or static divergence.
    reduced_frequency : float
        ``k = omega b / V`` at the crossing.
    dynamic_pressure : float
        ``q = rho V^2 / 2`` at the crossing.
    damping_slope : float
        ``dg/dV`` at the crossing [1/(m/s)] (hard vs soft flutter), NaN if unknown.
    participation : tuple of float
        Normalised modal participation of the flutter eigenvector (sums to 1).
    reduced_velocity : float or None
        ``V / (b omega_theta)`` for the typical section.
    soft : bool
        The branch's damping peaks within
        :data:`flutterrisk.flutter.crossing.HUMP_TOL` of zero around the crossing (a
        hump: it crosses and turns back, or crosses only between table speeds), so the
        call was a close one; decided on the refined peak
        (:mod:`flutterrisk.flutter.crossing`).
    peak_damping : float
        The refined peak of ``g`` of a soft crossing's hump; NaN otherwise.
    """

    velocity: float
    frequency_hz: float
    density: float
    mach: float
    mode: int
    mechanism: str
    kind: FlutterKind = "flutter"
    reduced_frequency: float = float("nan")
    dynamic_pressure: float = float("nan")
    damping_slope: float = float("nan")
    participation: tuple[float, ...] = ()
    reduced_velocity: float | None = None
    soft: bool = False
    peak_damping: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (NaN becomes None)."""
        out = asdict(self)
        out["participation"] = list(self.participation)
        if self.reduced_velocity is None:
            out.pop("reduced_velocity")
        return {k: (None if isinstance(v, float) and not np.isfinite(v) else v)
                for k, v in out.items()}


@dataclass(kw_only=True)
class FlutterSolution:
    """Velocity-damping-frequency history of every branch plus the crossings.

    Construction is keyword-only (``FlutterSolution(method="pk", velocities=...)``).

    Attributes
    ----------
    method : str
        ``"pk"``, ``"k"``, ``"ss-roger"``, ``"ss-minimum-state"``, ``"pknl"``, ...
    velocities : (n_v,) ndarray
        Speeds of the table [m/s or deck units]. For the k method, the speed
        implied by each (k, branch) is stored per branch in ``branch_velocities``.
    density, mach : float
        Flight condition.
    damping : (n_modes, n_v) ndarray
        ``g`` of each tracked branch at each speed.
    frequency_hz : (n_modes, n_v) ndarray
        Frequency of each branch [Hz].
    eigenvalues : (n_modes, n_v) ndarray of complex
        ``p`` [1/s] of each branch.
    points : list of FlutterPoint
        All crossings found, sorted by speed (flutter and divergence).
    v_max : float
        Highest speed examined.
    branch_velocities : (n_modes, n_v) ndarray, optional
        k method only: ``V = omega b / k`` per branch.
    eigenvectors : (n_modes, n, n_v) ndarray of complex, optional
        Right eigenvectors of each branch (tracking / mechanism analysis).
    warnings : list of str
        Tracking or convergence warnings met during the solution.
    fit_error : float, optional
        Relative RMS error of the rational-function fit (state-space methods).
    fit_k_max : float, optional
        Largest reduced frequency of the table the rational function was fitted to
        (state-space methods).
    fit_error_at_flutter : float, optional
        Relative (Frobenius) error of the fitted ``Q(ik)`` against the table
        (spline-interpolated as p-k reads it) at the critical flutter point's reduced
        frequency (state-space methods with flutter).
    mode_names : tuple of str
        Name of each branch's structural mode.
    semichord : float, optional
        Reference semichord ``b`` of the aerodynamics [m or deck units] (reduced
        frequencies ``k = omega b / V`` of the table); None when unknown.
    """

    method: str
    velocities: np.ndarray
    density: float
    mach: float
    damping: np.ndarray
    frequency_hz: np.ndarray
    eigenvalues: np.ndarray
    points: list[FlutterPoint] = field(default_factory=list)
    v_max: float = float("nan")
    branch_velocities: np.ndarray | None = None
    eigenvectors: np.ndarray | None = None
    warnings: list[str] = field(default_factory=list)
    fit_error: float | None = None
    fit_k_max: float | None = None
    fit_error_at_flutter: float | None = None
    mode_names: tuple[str, ...] = ()
    semichord: float | None = None

    @property
    def flutter_points(self) -> list[FlutterPoint]:
        """Dynamic flutter crossings only, by increasing speed."""
        return [p for p in self.points if p.kind == "flutter"]

    @property
    def divergence_points(self) -> list[FlutterPoint]:
        """Static divergence crossings only."""
        return [p for p in self.points if p.kind == "divergence"]

    @property
    def critical(self) -> FlutterPoint | None:
        """Lowest-speed flutter point, or None ("no flutter below v_max")."""
        fp = self.flutter_points
        return min(fp, key=lambda p: p.velocity) if fp else None

    def summary(self) -> str:
        """One line: the critical flutter point, or 'no flutter below V_max'."""
        c = self.critical
        if c is None:
            return f"no flutter below V_max = {self.v_max:.6g}"
        return (f"flutter at V = {c.velocity:.6g}, f = {c.frequency_hz:.4g} Hz, "
                f"mode {c.mode} ({c.mechanism})")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict in the CLI schema (``flutter_points`` first)."""
        return {
            "method": self.method,
            "density": self.density,
            "mach": self.mach,
            "v_max": self.v_max,
            "flutter_points": [p.to_dict() for p in self.flutter_points],
            "divergence_points": [p.to_dict() for p in self.divergence_points],
            "velocities": self.velocities.tolist(),
            "modes": [
                {
                    "mode": i + 1,
                    "name": self.mode_names[i] if i < len(self.mode_names) else f"mode {i + 1}",
                    "damping": _finite_or_none(self.damping[i]),
                    "frequency_hz": _finite_or_none(self.frequency_hz[i]),
                }
                for i in range(self.damping.shape[0])
            ],
            "warnings": list(self.warnings),
            "fit_error": self.fit_error,
            "fit_k_max": self.fit_k_max,
            "fit_error_at_flutter": self.fit_error_at_flutter,
        }

    def format_table(self) -> str:
        """Velocity-damping-frequency table per mode, then the crossings."""
        lines: list[str] = []
        vel = self.velocities
        for i in range(self.damping.shape[0]):
            name = self.mode_names[i] if i < len(self.mode_names) else f"mode {i + 1}"
            lines.append(f"POINT = {i + 1:3d}  ({name})   method {self.method}, "
                         f"M = {self.mach:.4g}, rho = {self.density:.6g}")
            lines.append(f"{'VELOCITY':>14s} {'DAMPING':>12s} {'FREQUENCY':>12s}")
            vv = self.branch_velocities[i] if self.branch_velocities is not None else vel
            for j in range(vv.size):
                lines.append(f"{vv[j]:14.6g} {self.damping[i, j]:12.5f} "
                             f"{self.frequency_hz[i, j]:12.5g}")
            lines.append("")
        lines.append(self.summary())
        for p in self.points:
            lines.append(f"  {p.kind:10s} V = {p.velocity:12.6g}  f = {p.frequency_hz:9.4g} Hz"
                         f"  mode {p.mode:2d}  {p.mechanism}")
        return "\n".join(lines)

    def fit_note(self) -> str | None:
        """One line on the rational-function fit (state-space methods), else None.

        Its range, RMS error and its error at the critical flutter point's k, e.g.
        ``"RFA fitted over k <= 0.2: RMS error 0.019 %, at the flutter k = 0.101:
        0.022 %"``.
        """
        if self.fit_error is None:
            return None
        rng = "" if self.fit_k_max is None else f" over k <= {self.fit_k_max:.4g}"
        out = f"RFA fitted{rng}: RMS error {100 * self.fit_error:.2g} %"
        c = self.critical
        if c is not None and self.fit_error_at_flutter is not None:
            out += (f", at the flutter k = {c.reduced_frequency:.4g}: "
                    f"{100 * self.fit_error_at_flutter:.2g} %")
        return out
