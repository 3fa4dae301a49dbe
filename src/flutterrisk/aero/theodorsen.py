"""Theodorsen's unsteady thin-airfoil theory: ``C(k)``, T-functions, section GAF matrices.

Conventions (Theodorsen, NACA Report 496, 1935; Hodges & Pierce, *Introduction to
Structural Dynamics and Aeroelasticity*, 2nd ed., sections 5.4-5.5):

- coordinates of the section: plunge ``h`` of the elastic axis [m], positive
  **down**; pitch ``alpha`` [rad], positive nose up; flap rotation ``beta`` [rad],
  positive trailing edge down;
- the elastic axis is at ``a`` semichords aft of mid-chord, the flap hinge at ``c``
  semichords aft of mid-chord (``-1 < a < 1``, ``a < c < 1``);
- generalised forces are ``(-L, M_alpha, M_beta)`` per unit span, with ``L`` the
  lift (up), ``M_alpha`` the moment about the elastic axis (nose up), ``M_beta``
  the hinge moment (trailing edge down);
- harmonic motion ``x = x0 exp(i omega t)``, reduced frequency ``k = omega b / U``;
  the forces are written ``f = q Q(ik) x`` with ``q = rho U^2 / 2``
  (METHOD.md [E1]), so the entries of ``Q`` have units 1, m, m^2 by row/column.
"""

from __future__ import annotations

import numpy as np
import scipy.special

from flutterrisk.aero.gaf import GAFTable
from flutterrisk.errors import InputError

__all__ = [
    "default_k_grid",
    "section_gaf",
    "section_gaf_matrix",
    "section_matrices",
    "theodorsen",
    "theodorsen_t_functions",
]


def theodorsen(k: float | np.ndarray) -> complex | np.ndarray:
    """Theodorsen's lift-deficiency function ``C(k) = F + iG``.

    ``C(k) = H1(k) / (H1(k) + i H0(k))`` with ``Hn`` the Hankel functions of the
    second kind; ``C(0) = 1`` (quasi-steady limit), ``C(inf) = 1/2``.

    Parameters
    ----------
    k : float or array_like
        Reduced frequency ``omega b / U`` (>= 0, finite).

    Returns
    -------
    complex or ndarray of complex
        ``C(k)``; a scalar for scalar input.

    Raises
    ------
    InputError
        For negative or non-finite ``k``.
    """
    kk = np.asarray(k, dtype=float)
    if not np.all(np.isfinite(kk)) or np.any(kk < 0):
        raise InputError(f"reduced frequency k must be finite and >= 0, got {k!r}")
    out = np.ones(kk.shape, dtype=complex)
    pos = kk > 0
    if np.any(pos):
        kp = kk[pos]
        h1 = scipy.special.hankel2(1, kp)
        h0 = scipy.special.hankel2(0, kp)
        out[pos] = h1 / (h1 + 1j * h0)
    return complex(out) if out.ndim == 0 else out


def theodorsen_t_functions(c: float, a: float) -> dict[int, float]:
    """Theodorsen's geometric functions ``T1 .. T14`` of a flap hinged at ``c``.

    Parameters
    ----------
    c : float
        Hinge position, semichords aft of mid-chord (``-1 < c < 1``).
    a : float
        Elastic-axis position, semichords aft of mid-chord (enters ``T9``,
        ``T13``, ``T14``).

    Returns
    -------
    dict
        ``{1: T1, ..., 14: T14}`` (NACA Report 496, p. 8).
    """
    if not (-1.0 < c < 1.0):
        raise InputError(f"flap hinge position c must be in (-1, 1) semichords, got {c!r}")
    s = np.sqrt(1.0 - c * c)
    ph = np.arccos(c)
    t: dict[int, float] = {}
    t[1] = -s * (2.0 + c * c) / 3.0 + c * ph
    t[2] = c * (1.0 - c * c) - s * (1.0 + c * c) * ph + c * ph * ph
    t[3] = (-(1.0 / 8.0 + c * c) * ph * ph + 0.25 * c * s * ph * (7.0 + 2.0 * c * c)
            - (1.0 - c * c) * (5.0 * c * c + 4.0) / 8.0)
    t[4] = -ph + c * s
    t[5] = -(1.0 - c * c) - ph * ph + 2.0 * c * s * ph
    t[6] = t[2]
    t[7] = -(1.0 / 8.0 + c * c) * ph + c * s * (7.0 + 2.0 * c * c) / 8.0
    t[8] = -s * (2.0 * c * c + 1.0) / 3.0 + c * ph
    t[9] = 0.5 * (s**3 / 3.0 + a * t[4])
    t[10] = s + ph
    t[11] = ph * (1.0 - 2.0 * c) + s * (2.0 - c)
    t[12] = s * (2.0 + c) - ph * (2.0 * c + 1.0)
    t[13] = 0.5 * (-t[7] - (c - a) * t[1])
    t[14] = 1.0 / 16.0 + 0.5 * a * c
    return {i: float(v) for i, v in t.items()}


def section_matrices(
    a: float, b: float = 1.0, c: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Theodorsen's section forces split into non-circulatory and circulatory parts.

    With ``x = (h, alpha[, beta])`` the generalised forces per unit span are

        f = rho b^2 ( -Mnc x'' - U Bnc x' - U^2 Knc x ) + rho U b C(k) w ( U r0 . x + r1 . x' )

    where ``w`` distributes the circulatory force over the coordinates and
    ``U r0 . x + r1 . x'`` is Theodorsen's downwash ``Q`` at the 3/4-chord point
    (``U alpha + h' + b (1/2 - a) alpha' + T10/pi U beta + b T11/(2 pi) beta'``).

    Parameters
    ----------
    a : float
        Elastic axis, semichords aft of mid-chord.
    b : float
        Semichord [m], > 0.
    c : float, optional
        Flap hinge, semichords aft of mid-chord; ``None`` for the 2-DOF section.

    Returns
    -------
    Mnc, Bnc, Knc : ndarray
        Non-circulatory apparent mass, damping and stiffness matrices (with the
        factors of ``b`` included so that ``f`` is in N/m and N m/m).
    w, r : ndarray
        ``w`` (n,) circulatory distribution; ``r`` (2, n): rows ``r0``, ``r1``.
    """
    if not np.isfinite(a) or not (-1.0 < a < 1.0):
        raise InputError(f"elastic-axis position a must be in (-1, 1) semichords, got {a!r}")
    if not np.isfinite(b) or b <= 0:
        raise InputError(f"semichord b must be finite and > 0, got {b!r}")
    pi = np.pi
    if c is None:
        # rows: -L, M_alpha ; columns: h, alpha
        mnc = np.array([[pi, -pi * a * b], [-pi * a * b, pi * b * b * (1.0 / 8.0 + a * a)]])
        bnc = np.array([[0.0, pi], [0.0, pi * (0.5 - a) * b]])
        knc = np.zeros((2, 2))
        w = np.array([-2.0 * pi, 2.0 * pi * b * (a + 0.5)])
        r = np.array([[0.0, 1.0], [1.0, b * (0.5 - a)]])
        return mnc, bnc, knc, w, r
    if not (a < c < 1.0):
        raise InputError(f"flap hinge c must satisfy a < c < 1 (a={a!r}), got {c!r}")
    t = theodorsen_t_functions(c, a)
    # Theodorsen (1935), eqs. for P (=L), M_alpha, M_beta, sign conventions above.
    # Lift (up): L = rho b^2 [U pi a' + pi h'' - pi b a a'' - U T4 b' - T1 b b'']
    #            + 2 pi rho U b C Qw,  Qw = U a + h' + b(1/2-a) a' + T10/pi U b + b T11/(2pi) b'
    mL = np.array([pi, -pi * b * a, -t[1] * b])
    bL = np.array([0.0, pi, -t[4]])
    kL = np.zeros(3)
    # M_alpha = -rho b^2 [pi(1/2-a) U b a' + pi b^2 (1/8+a^2) a'' + (T4+T10) U^2 b
    #    + (T1 - T8 - (c-a) T4 + T11/2) U b b' - (T7 + (c-a) T1) b^2 b'' - pi a b h'']
    #    + 2 pi rho U b^2 (a+1/2) C Qw
    mA = np.array([-pi * a * b, pi * b * b * (1.0 / 8.0 + a * a),
                   -(t[7] + (c - a) * t[1]) * b * b])
    bA = np.array([0.0, pi * (0.5 - a) * b, (t[1] - t[8] - (c - a) * t[4] + 0.5 * t[11]) * b])
    kA = np.array([0.0, 0.0, t[4] + t[10]])
    # M_beta = -rho b^2 [(-2 T9 - T1 + T4 (a-1/2)) U b a' + 2 T13 b^2 a''
    #    + (T5 - T4 T10)/pi U^2 b - T4 T11/(2 pi) U b b' - T3/pi b^2 b'' - T1 b h'']
    #    - rho U b^2 T12 C Qw
    mB = np.array([-t[1] * b, 2.0 * t[13] * b * b, -t[3] / pi * b * b])
    bB = np.array([0.0, (-2.0 * t[9] - t[1] + t[4] * (a - 0.5)) * b, -t[4] * t[11] / (2 * pi) * b])
    kB = np.array([0.0, 0.0, (t[5] - t[4] * t[10]) / pi])
    # generalised forces (-L, M_alpha, M_beta) = rho b^2 (-Mnc x'' - U Bnc x' - U^2 Knc x)
    # + circulatory part: -L flips the sign of the lift bracket, the moments carry
    # Theodorsen's leading minus already.
    mnc = np.vstack([mL, mA, mB])
    bnc = np.vstack([bL, bA, bB])
    knc = np.vstack([kL, kA, kB])
    # circulatory: -L gets -2 pi, M_alpha gets 2 pi b (a+1/2), M_beta gets -b T12
    w = np.array([-2.0 * pi, 2.0 * pi * b * (a + 0.5), -b * t[12]])
    r = np.array([[0.0, 1.0, t[10] / pi], [1.0, b * (0.5 - a), b * t[11] / (2.0 * pi)]])
    return mnc, bnc, knc, w, r


def section_gaf_matrix(k: float | np.ndarray, a: float, b: float = 1.0,
                       c: float | None = None) -> np.ndarray:
    """``Q(ik)`` of the section, shape ``(n_k, n, n)`` (``n`` = 2 or 3).

    Substituting harmonic motion (``omega = k U / b``) into :func:`section_matrices`
    and dividing by ``q = rho U^2 / 2``::

        Q(ik) = 2 (k^2 Mnc - i k b Bnc - b^2 Knc) + 2 b C(k) w (r0 + (i k / b) r1)^T

    Parameters
    ----------
    k : float or ndarray
        Reduced frequencies.
    a : float
        Elastic axis, semichords aft of mid-chord.
    b : float
        Semichord [m].
    c : float, optional
        Flap hinge (3-DOF section); ``None`` for ``h, alpha``.

    Returns
    -------
    numpy.ndarray
        ``(n_k, n, n)`` complex.
    """
    kk = np.atleast_1d(np.asarray(k, dtype=float))
    mnc, bnc, knc, w, r = section_matrices(a, b, c)
    ck = np.atleast_1d(theodorsen(kk))
    out = np.empty((kk.size, w.size, w.size), dtype=complex)
    for j, (kj, cj) in enumerate(zip(kk, ck, strict=True)):
        out[j] = 2.0 * (kj * kj * mnc - 1j * kj * b * bnc - b * b * knc)
        out[j] += 2.0 * b * cj * np.outer(w, r[0] + (1j * kj / b) * r[1])
    return out


def default_k_grid(k_max: float = 4.0, n: int | None = None) -> np.ndarray:
    """Dense reduced-frequency grid: 0, then geometric from 1e-3 to ``k_max``.

    ``n`` defaults to 60 points per decade (steps of 4 %), so that linear
    interpolation of ``Q`` is accurate to about 1e-4 relative.

    Parameters
    ----------
    k_max : float
        Largest reduced frequency.
    n : int, optional
        Points of the geometric part.

    Returns
    -------
    numpy.ndarray
        The grid, ascending, starting at 0.
    """
    if n is None:
        n = int(np.ceil(60 * np.log10(max(k_max, 1.1e-3) / 1e-3))) + 2
    if k_max <= 1e-3 or n < 3:
        raise InputError(f"k_max must exceed 1e-3 and n >= 3, got k_max={k_max!r}, n={n!r}")
    return np.concatenate([[0.0], np.geomspace(1e-3, k_max, n - 1)])


def section_gaf(a: float, b: float = 1.0, c: float | None = None,
                k: np.ndarray | None = None, name: str = "") -> GAFTable:
    """Typical-section ``Q(ik)`` tabulated on a dense ``k`` grid as a :class:`GAFTable`.

    Parameters
    ----------
    a : float
        Elastic axis, semichords aft of mid-chord.
    b : float
        Semichord [m].
    c : float, optional
        Flap hinge (3-DOF section ``h, alpha, beta``); ``None`` for ``h, alpha``.
    k : array_like, optional
        Reduced frequencies; :func:`default_k_grid` when omitted.
    name : str
        Label of the table.

    Returns
    -------
    GAFTable
        ``Q(ik)`` on the grid.
    """
    kk = default_k_grid() if k is None else np.asarray(k, dtype=float)
    return GAFTable(kk, section_gaf_matrix(kk, a, b, c), b, 0.0,
                    name or ("Theodorsen section" + ("" if c is None else " with flap")))
