"""Cantilevered beam wing: Euler-Bernoulli bending + St-Venant torsion finite elements.

Each node carries three degrees of freedom ``(h, h', theta)``: the plunge of the
elastic axis ``h`` [m] (positive **down**, the typical-section convention), its
spanwise slope ``h' = dh/dy`` and the twist ``theta`` [rad] (nose up). Bending uses
cubic Hermite shape functions, torsion linear ones. The chordwise offset
``x_cg`` of the sectional mass centre aft of the elastic axis couples them through
the mass matrix (kinetic energy ``1/2 (m h'^2 + 2 m x_cg h' theta' + I_ea theta'^2)``
per unit span, dots for time, ``I_ea`` about the elastic axis). The root (``y = 0``) is clamped.

Element matrices are integrated by 4-point Gauss quadrature, so spanwise
variation of the properties (callables of ``y``) is allowed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from flutterrisk.errors import InputError
from flutterrisk.modal import ModalModel

__all__ = ["GAUSS_POINTS", "GAUSS_WEIGHTS", "GOLAND_WING", "BeamModes", "BeamWing",
           "shape_functions"]

Prop = float | Callable[[np.ndarray], np.ndarray]

#: 4-point Gauss-Legendre rule on [-1, 1] used for the element integrals (and by the
#: strip-theory span integrals of :mod:`flutterrisk.problems.strip`)
GAUSS_POINTS, GAUSS_WEIGHTS = np.polynomial.legendre.leggauss(4)


def _ordinal(i: int) -> str:
    return {1: "1st", 2: "2nd", 3: "3rd"}.get(i, f"{i}th")


def _eval(p: Prop, y: np.ndarray, name: str) -> np.ndarray:
    v = np.asarray(p(y) if callable(p) else np.full_like(y, float(p)), dtype=float)
    if v.shape != y.shape or not np.all(np.isfinite(v)):
        raise InputError(f"beam property {name} must give finite values at every station")
    return v


def shape_functions(xi: np.ndarray, le: float) -> tuple[np.ndarray, ...]:
    """Element shape functions at ``xi`` in [0, 1] for DOFs ``(h1, h1', t1, h2, h2', t2)``.

    Parameters
    ----------
    xi : ndarray
        Positions along the element, fractions of its length.
    le : float
        Element length [m].

    Returns
    -------
    nh, dnh2, nt, dnt : ndarray
        ``(len(xi), 6)`` rows: plunge, its second derivative (1/m^2 scaled), twist,
        twist derivative [1/m].
    """
    x = np.asarray(xi, dtype=float)
    z = np.zeros_like(x)
    h1 = 1 - 3 * x**2 + 2 * x**3
    h2 = le * (x - 2 * x**2 + x**3)
    h3 = 3 * x**2 - 2 * x**3
    h4 = le * (-(x**2) + x**3)
    d1 = (-6 + 12 * x) / le**2
    d2 = (-4 + 6 * x) / le
    d3 = (6 - 12 * x) / le**2
    d4 = (-2 + 6 * x) / le
    nh = np.stack([h1, h2, z, h3, h4, z], axis=-1)
    dnh2 = np.stack([d1, d2, z, d3, d4, z], axis=-1)
    nt = np.stack([z, z, 1 - x, z, z, x], axis=-1)
    dnt = np.stack([z, z, -np.ones_like(x) / le, z, z, np.ones_like(x) / le], axis=-1)
    return nh, dnh2, nt, dnt


@dataclass(frozen=True)
class BeamModes:
    """Modal reduction of a :class:`BeamWing`.

    Attributes
    ----------
    model : ModalModel
        Diagonal generalised mass (1) and stiffness (omega^2) of the retained modes.
    nodes : ndarray
        Spanwise node stations [m] (root first).
    shapes : ndarray
        ``(3 * n_nodes, n_modes)`` mass-normalised mode shapes over all nodal DOFs
        ``(h, h', theta)`` per node, root included (zeros).
    frequencies_hz : ndarray
        Natural frequencies [Hz].
    kinds : tuple of str
        ``"bending"`` or ``"torsion"`` by the dominant kinetic energy.

    Notes
    -----
    Satisfies :class:`flutterrisk.modal.ModeSet`, like the FE
    :class:`~flutterrisk.structures.fe.modes.ModesResult`; the shapes stay on the
    beam's nodal DOFs ``(h, h', theta)`` (see "Modes containers" in docs/DESIGN.md).
    """

    model: ModalModel
    nodes: np.ndarray
    shapes: np.ndarray
    frequencies_hz: np.ndarray
    kinds: tuple[str, ...]

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return int(self.frequencies_hz.size)

    @property
    def generalized_mass(self) -> np.ndarray:
        """(n,) generalised masses (1: the shapes are mass normalised)."""
        return np.diag(self.model.mass).copy()

    @property
    def generalized_stiffness(self) -> np.ndarray:
        """(n,) generalised stiffnesses ``omega^2`` [1/s^2]."""
        return np.diag(self.model.stiffness).copy()

    def modal_model(self, n_modes: int | None = None) -> ModalModel:
        """:attr:`model`, or the model of its first ``n_modes`` modes."""
        n = self.n_modes if n_modes is None else int(n_modes)
        if n == self.n_modes:
            return self.model
        if not 1 <= n <= self.n_modes:
            raise InputError(f"n_modes must be 1..{self.n_modes}, got {n_modes}")
        names = self.model.mode_names
        return ModalModel(self.model.mass[:n, :n], self.model.stiffness[:n, :n],
                          mode_names=None if names is None else names[:n],
                          frequencies_hz=self.frequencies_hz[:n],
                          mode_shapes=self.shapes[:, :n])

    def element_dofs(self, e: int) -> np.ndarray:
        """Indices of element ``e``'s six DOFs in :attr:`shapes`."""
        return np.arange(3 * e, 3 * e + 6)


@dataclass(frozen=True)
class BeamWing:
    """Straight cantilever wing on an elastic axis.

    Parameters
    ----------
    semispan : float
        Length from the clamped root to the tip [m].
    chord : float
        Chord [m] (the strip aerodynamics use ``b = chord / 2``).
    ea : float
        Elastic axis position, fraction of chord from the leading edge.
    cg : float
        Sectional mass centre, fraction of chord from the leading edge.
    mass : float or callable
        Mass per unit span [kg/m] (a callable of ``y`` [m] for varying properties).
    i_ea : float or callable
        Sectional mass moment of inertia about the elastic axis per unit span [kg m]
        (includes the ``m x_cg^2`` transfer term).
    ei : float or callable
        Bending stiffness [N m^2].
    gj : float or callable
        Torsional stiffness [N m^2].
    n_elements : int
        Number of equal finite elements.
    name : str
        Label.
    """

    semispan: float
    chord: float
    ea: float
    cg: float
    mass: Prop
    i_ea: Prop
    ei: Prop
    gj: Prop
    n_elements: int = 20
    name: str = "beam wing"
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for nm in ("semispan", "chord"):
            v = getattr(self, nm)
            if not np.isfinite(v) or v <= 0:
                raise InputError(f"{nm} must be finite and > 0, got {v!r}")
        for nm in ("ea", "cg"):
            v = getattr(self, nm)
            if not np.isfinite(v) or not (0.0 <= v <= 1.0):
                raise InputError(f"{nm} must be a chord fraction in [0, 1], got {v!r}")
        if int(self.n_elements) != self.n_elements or self.n_elements < 1:
            raise InputError(f"n_elements must be a positive integer, got {self.n_elements!r}")
        y = np.linspace(0.0, self.semispan, 7)
        for nm in ("mass", "i_ea", "ei", "gj"):
            v = _eval(getattr(self, nm), y, nm)
            if np.any(v <= 0):
                raise InputError(f"beam property {nm} must be > 0, got {v.min()!r}")

    @property
    def semichord(self) -> float:
        """``b = chord / 2`` [m]."""
        return 0.5 * self.chord

    @property
    def x_cg(self) -> float:
        """Mass-centre offset aft of the elastic axis [m]."""
        return (self.cg - self.ea) * self.chord

    @property
    def a(self) -> float:
        """Elastic axis in semichords aft of mid-chord (Theodorsen's ``a``)."""
        return (self.ea - 0.5) * 2.0

    @property
    def nodes(self) -> np.ndarray:
        """Node stations [m]."""
        return np.linspace(0.0, self.semispan, int(self.n_elements) + 1)

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """Global mass and stiffness matrices over all nodal DOFs (root included)."""
        ne = int(self.n_elements)
        nd = 3 * (ne + 1)
        mg = np.zeros((nd, nd))
        kg = np.zeros((nd, nd))
        y = self.nodes
        xcg = self.x_cg
        for e in range(ne):
            le = y[e + 1] - y[e]
            xi = 0.5 * (GAUSS_POINTS + 1.0)
            wq = 0.5 * GAUSS_WEIGHTS * le
            ys = y[e] + xi * le
            m = _eval(self.mass, ys, "mass")
            icg = _eval(self.i_ea, ys, "i_ea")
            ei = _eval(self.ei, ys, "ei")
            gj = _eval(self.gj, ys, "gj")
            nh, d2, nt, dt = shape_functions(xi, le)
            # displacement at the mass centre: h + x_cg theta
            # T = 1/2 [m h'^2 + 2 m x_cg h' theta' + I_ea theta'^2]
            s_ = m * xcg
            me = (np.einsum("q,qi,qj->ij", wq * m, nh, nh)
                  + np.einsum("q,qi,qj->ij", wq * s_, nh, nt)
                  + np.einsum("q,qi,qj->ij", wq * s_, nt, nh)
                  + np.einsum("q,qi,qj->ij", wq * icg, nt, nt))
            ke = (np.einsum("q,qi,qj->ij", wq * ei, d2, d2)
                  + np.einsum("q,qi,qj->ij", wq * gj, dt, dt))
            idx = np.arange(3 * e, 3 * e + 6)
            mg[np.ix_(idx, idx)] += me
            kg[np.ix_(idx, idx)] += ke
        return mg, kg

    def modes(self, n_modes: int = 6) -> BeamModes:
        """Lowest ``n_modes`` natural modes of the clamped wing, mass-normalised.

        Mode names are e.g. ``"1st bending (7.7 Hz)"``, ``"1st torsion (15.2 Hz)"``,
        by the share of kinetic energy in plunge or twist.
        """
        key = ("modes", int(n_modes))
        if key in self._cache:
            return self._cache[key]
        mg, kg = self.matrices()
        nd = mg.shape[0]
        free = np.arange(3, nd)
        if not (1 <= n_modes <= free.size):
            raise InputError(f"n_modes must be in 1..{free.size}, got {n_modes!r}")
        w2, v = scipy.linalg.eigh(kg[np.ix_(free, free)], mg[np.ix_(free, free)],
                                  subset_by_index=[0, n_modes - 1])
        shapes = np.zeros((nd, n_modes))
        shapes[free] = v
        freqs = np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)
        # classify by kinetic energy in h vs theta (uncoupled parts of the mass)
        ne = int(self.n_elements)
        y = self.nodes
        eh = np.zeros(n_modes)
        et = np.zeros(n_modes)
        for e in range(ne):
            le = y[e + 1] - y[e]
            xi = 0.5 * (GAUSS_POINTS + 1.0)
            wq = 0.5 * GAUSS_WEIGHTS * le
            ys = y[e] + xi * le
            nh, _, nt, _ = shape_functions(xi, le)
            idx = np.arange(3 * e, 3 * e + 6)
            hq = nh @ shapes[idx]
            tq = nt @ shapes[idx]
            eh += np.einsum("q,qm->m", wq * _eval(self.mass, ys, "mass"), hq**2)
            et += np.einsum("q,qm->m", wq * _eval(self.i_ea, ys, "i_ea"), tq**2)
        kinds = tuple("bending" if eh[i] >= et[i] else "torsion" for i in range(n_modes))
        names = []
        count = {"bending": 0, "torsion": 0}
        for i, kd in enumerate(kinds):
            count[kd] += 1
            names.append(f"{_ordinal(count[kd])} {kd} ({freqs[i]:.3g} Hz)")
        model = ModalModel(np.eye(n_modes), np.diag(w2), mode_names=tuple(names),
                           frequencies_hz=freqs, mode_shapes=shapes)
        out = BeamModes(model, y, shapes, freqs, kinds)
        self._cache[key] = out
        return out


#: Goland's wing (Goland, J. Appl. Mech. 12, 1945; SI data as tabulated by Patil,
#: Hodges & Cesnik, J. Aircraft 38(1), 2001). I_alpha = 8.64 kg m is taken
#: about the elastic axis: it reproduces the published natural frequencies 7.66,
#: 15.24 and 38.4 Hz (see tests/structures/test_beam.py), whereas taking it about the
#: mass centre gives a 14.2 Hz torsion mode.
GOLAND_WING = BeamWing(
    semispan=6.096, chord=1.8288, ea=0.33, cg=0.43, mass=35.71, i_ea=8.64,
    ei=9.77e6, gj=0.987e6, n_elements=20, name="Goland wing",
)
