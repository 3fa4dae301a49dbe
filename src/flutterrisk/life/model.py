"""Formulation 2 inputs: damage types, POD curves, inspections, repair, residual flutter speed.

Units: time in flight hours (FH), damage sizes in mm (circular damage diameter, the
``W_D`` of [E12]), areas in m^2, masses in kg, flutter speeds in units of ``V_D``.

Values and where they come from
-------------------------------
METHOD.md section 8 takes the damage rates, size distributions and POD curves from the
University of Washington work on damage-tolerant composites and names three public
sources; the *forms* used here follow them:

- Lin & Styuart, "Probabilistic approach to damage tolerance design of aircraft
  composite structures" (J. Aircraft 44(4), 2007): damage occurrence as a Poisson
  process in flight hours, an exponential exceedance curve of damage size
  ``P(D > d) = exp(-(d - d0)/theta)``, partial repair quality.
- Huang & Lin, "A method for reliability assessment of aircraft structures subject to
  accidental damage" (AIAA 2005-1830, University of Washington): in-service damage data
  by type and size, POD models of visual and instrumental inspection as log-normal
  (probit in log size) or log-logistic curves.
- Millwater & Ocampo, DOT/FAA/TC-16/33 (2017), "Probabilistic damage tolerance-based
  maintenance planning for small airplanes": inspection schedules, hit/miss POD curves
  parametrised by a50 and slope or by a90 (MIL-HDBK-1823A convention).

Further sources found by the library search of 2026-12-16 (``search`` tool, public web
pages; only their openings were readable, not their tables):

- MIL-HDBK-1823A (2009), "Nondestructive Evaluation System Reliability Assessment",
  hit/miss analysis (mh1823.com background page): the POD(a) model goes to 0 on the left
  and to 1 on the right, which is ``pod_max = 1`` here and in
  :mod:`flutterrisk.bayes.life_pod`; POD-vs-size fits to fewer than 60 hit/miss
  targets are unstable (the warning of Statistical Engineering's study of target size
  and sample size for MIL-HDBK-1823A analyses, 1library copy). An upper asymptote
  below 1 (``pod_max``) is the extension discussed by the ASNT paper "Profile
  likelihood: what to do when maximum probability of detection never gets to one"
  (2015);
- Rusk, Lin, Swartz & Ridgeway, "Bayesian updating of damage size probabilities for
  aircraft structural life-cycle management" (University of Washington / FAA): baseline
  composite damage-size distributions of Boeing 757/767 control surfaces updated from
  the FAA Service Difficulty Reporting System, the baselines found conservative: the
  approach of :mod:`flutterrisk.bayes.life_model`;
- Gary & Riskalla, DOT/FAA/AR-95/17 (1997), "Development of probabilistic design
  methodology for composite structures" (Vought), and the FAA composite damage
  tolerance material of Ilcewicz (damage threat assessment): the likely source of
  impact-threat distributions, tables not readable here.

ASSUMPTIONS. No table of damage rates, size exceedance or POD parameters was reachable,
so every number in :func:`default_damage_types`, :data:`VISUAL_POD`,
:data:`VISUAL_PER_INSPECTION`, :data:`INSTRUMENTAL_POD`, :class:`Repair` and
:class:`RuleOfMixturesModel` is an engineering assumption of the order of magnitude the
sources above discuss, stated as such in its docstring and in the README; replace them
with operator data, or with the posterior of :mod:`flutterrisk.bayes.life_model` /
:mod:`flutterrisk.bayes.life_pod` fitted to maintenance records and hit/miss data, for
any real assessment.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.checks import finite_scalar, non_negative, positive
from flutterrisk.errors import InputError

__all__ = [
    "INSTRUMENTAL_POD",
    "VISUAL_PER_INSPECTION",
    "VISUAL_POD",
    "DamageState",
    "DamageType",
    "Inspection",
    "PODCurve",
    "Repair",
    "ResidualFlutterModel",
    "RuleOfMixturesModel",
    "check_types",
    "default_damage_types",
    "default_inspections",
    "torsion_influence",
    "visual_inspection",
]

#: ln-size quantile factors of the two POD models: logit(p) and Phi^-1(p)
_POD_MODELS = ("loglogistic", "probit")


def _fraction(name: str, value: Any) -> float:
    v = finite_scalar(name, value)
    if not 0.0 <= v <= 1.0:
        raise InputError(f"{name} must be in [0, 1], got {v!r}")
    return v


def _quantile_factor(model: str, p: float) -> float:
    return float(special.logit(p)) if model == "loglogistic" else float(special.ndtri(p))


@dataclass(frozen=True)
class PODCurve:
    """Hit/miss probability of detection of one inspection, as a function of damage size.

    ``POD(a) = pod_max * F((ln a - ln a50) / sigma)`` with ``F`` the logistic CDF
    (``model="loglogistic"``) or the standard normal CDF (``model="probit"``, i.e. a
    log-normal POD curve), MIL-HDBK-1823A forms used by Huang & Lin and DOT/FAA/TC-16/33.

    Parameters
    ----------
    a50 : float
        Size detected with probability ``pod_max/2`` (mm, > 0).
    sigma : float
        Scale in ln(size) (> 0): smaller is steeper.
    model : {"loglogistic", "probit"}
        Curve family.
    pod_max : float
        Upper asymptote in (0, 1] (probability that the inspection looks at the
        damaged spot at all).
    """

    a50: float
    sigma: float
    model: str = "loglogistic"
    pod_max: float = 1.0

    def __post_init__(self) -> None:
        if self.model not in _POD_MODELS:
            raise InputError(f"POD model must be one of {_POD_MODELS}, got {self.model!r}")
        object.__setattr__(self, "a50", positive("POD a50 (mm)", self.a50))
        object.__setattr__(self, "sigma", positive("POD sigma", self.sigma))
        pm = finite_scalar("POD pod_max", self.pod_max)
        if not 0.0 < pm <= 1.0:
            raise InputError(f"POD pod_max must be in (0, 1], got {pm!r}")
        object.__setattr__(self, "pod_max", pm)

    @classmethod
    def from_slope(cls, a50: float, slope: float, model: str = "loglogistic",
                   pod_max: float = 1.0) -> PODCurve:
        """From ``a50`` and the slope ``1/sigma`` in ln size (the MIL-HDBK-1823A beta)."""
        return cls(a50, 1.0 / positive("POD slope", slope), model, pod_max)

    @classmethod
    def from_quantiles(cls, a1: float, p1: float, a2: float, p2: float,
                       model: str = "loglogistic", pod_max: float = 1.0) -> PODCurve:
        """Through two points ``POD(a1) = p1``, ``POD(a2) = p2`` (e.g. a90 and a95).

        ``p`` are probabilities of the full curve, ``0 < p1 < p2 < pod_max``, and
        ``0 < a1 < a2``. For an a90/95 value (a90 at 95 % confidence) pass it as a90:
        conservative, the curve then detects no better than the bound.
        """
        if model not in _POD_MODELS:
            raise InputError(f"POD model must be one of {_POD_MODELS}, got {model!r}")
        a1, a2 = positive("POD a1", a1), positive("POD a2", a2)
        pm = finite_scalar("POD pod_max", pod_max)
        if not 0.0 < pm <= 1.0:
            raise InputError(f"POD pod_max must be in (0, 1], got {pm!r}")
        if not 0.0 < p1 < p2 < pm:
            raise InputError(
                f"POD quantiles need 0 < p1 < p2 < pod_max={pm}, got p1={p1}, p2={p2}")
        if not a1 < a2:
            raise InputError(f"POD sizes need a1 < a2, got a1={a1}, a2={a2}")
        q1, q2 = _quantile_factor(model, p1 / pm), _quantile_factor(model, p2 / pm)
        sigma = (math.log(a2) - math.log(a1)) / (q2 - q1)
        a50 = math.exp(math.log(a1) - sigma * q1)
        return cls(a50, sigma, model, pm)

    @classmethod
    def from_a90(cls, a50: float, a90: float, model: str = "loglogistic") -> PODCurve:
        """From ``a50`` and ``a90`` (> a50), ``pod_max = 1``."""
        return cls.from_quantiles(a50, 0.5, a90, 0.9, model)

    def __call__(self, size: ArrayLike) -> NDArray[np.float64]:
        """POD of damages of the given sizes (mm; 0 for size <= 0)."""
        a = np.asarray(size, dtype=float)
        with np.errstate(divide="ignore"):
            z = (np.log(a) - math.log(self.a50)) / self.sigma
        f = special.expit(z) if self.model == "loglogistic" else special.ndtr(z)
        return np.asarray(self.pod_max * f, dtype=float)

    def size_at(self, p: float) -> float:
        """Size with ``POD = p`` (``0 < p < pod_max``), mm."""
        if not 0.0 < p < self.pod_max:
            raise InputError(f"p must be in (0, pod_max={self.pod_max}), got {p!r}")
        return math.exp(math.log(self.a50)
                        + self.sigma * _quantile_factor(self.model, p / self.pod_max))


@dataclass(frozen=True)
class DamageType:
    """One damage type: Poisson arrivals per skin area and an exponential size exceedance.

    Damages larger than ``size_threshold`` arrive as a Poisson process with rate
    ``rate * skin_area`` per flight hour; their sizes exceed ``d`` with probability
    ``exp(-(d - size_threshold) / size_scale)`` (Lin & Styuart's exponential damage-size
    exceedance). The size used in the stiffness model is the sampled size times the
    simulation's size multiplier (METHOD.md: sizes doubled for conservatism).

    Parameters
    ----------
    name : str
        E.g. ``"hole"``, ``"delamination"``.
    rate : float
        Damages per m^2 of torsion-box skin per flight hour (>= 0).
    size_threshold : float
        Smallest size counted by ``rate`` (mm, >= 0).
    size_scale : float
        Mean excess size ``theta`` over the threshold (mm, > 0).
    residual_stiffness : float
        ``k(damaged)/k(undamaged)`` of the damaged cross-section in [0, 1] ([E12]):
        0 for a hole, a reduced fraction for a delamination.
    """

    name: str
    rate: float
    size_threshold: float
    size_scale: float
    residual_stiffness: float = 0.0

    def __post_init__(self) -> None:
        if not self.name or not isinstance(self.name, str):
            raise InputError(f"damage type name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "rate",
                           non_negative(f"damage type {self.name!r} rate", self.rate))
        object.__setattr__(self, "size_threshold", non_negative(
            f"damage type {self.name!r} size_threshold", self.size_threshold))
        object.__setattr__(self, "size_scale", positive(
            f"damage type {self.name!r} size_scale", self.size_scale))
        object.__setattr__(self, "residual_stiffness", _fraction(
            f"damage type {self.name!r} residual_stiffness", self.residual_stiffness))

    def exceedance(self, size: ArrayLike) -> NDArray[np.float64]:
        """``P(D > d)`` of the sampled (un-multiplied) size."""
        d = np.asarray(size, dtype=float)
        return np.asarray(np.exp(-np.maximum(d - self.size_threshold, 0.0) / self.size_scale))


@dataclass(frozen=True)
class Inspection:
    """An inspection programme: periodic (``interval``) or at given times (``times``).

    Two detection models:

    - ``per_inspection=None`` (hit/miss): every inspection is an independent trial for
      every undetected damage with the POD of that damage's type and size (the
      hit/miss POD approach of MIL-HDBK-1823A);
    - ``per_inspection=q`` in (0, 1] (latent detectability): the POD curve gives the
      probability that a damage is detectable by this method at all (a barely visible
      delamination stays invisible at every walk-around); a detectable damage is found
      at each inspection with probability ``q``. Repeated looks then cannot find what
      the method cannot see, which independent trials every flight would.

    Parameters
    ----------
    name : str
        E.g. ``"visual"``, ``"instrumental"``.
    pod : PODCurve or mapping of damage-type name to PODCurve
        One curve for all types or one per type (types not listed are never found).
    interval : float, optional
        Periodic inspections at ``interval, 2 interval, ...`` flight hours (> 0): the
        pre-flight visual every flight uses the mean flight length.
    times : sequence of float, optional
        Inspection times in flight hours, strictly increasing, > 0 (non-uniform
        schedules).
    per_inspection : float, optional
        Latent-detectability model (see above), in (0, 1].
    """

    name: str
    pod: PODCurve | Mapping[str, PODCurve]
    interval: float | None = None
    times: tuple[float, ...] | None = None
    per_inspection: float | None = None

    def __post_init__(self) -> None:
        if self.per_inspection is not None:
            q = finite_scalar(f"inspection {self.name!r} per_inspection", self.per_inspection)
            if not 0.0 < q <= 1.0:
                raise InputError(f"inspection {self.name!r} per_inspection must be in (0, 1], "
                                 f"got {q!r}")
            object.__setattr__(self, "per_inspection", q)
        if (self.interval is None) == (self.times is None):
            raise InputError(f"inspection {self.name!r}: give exactly one of interval or times")
        if self.interval is not None:
            v = finite_scalar(f"inspection {self.name!r} interval", self.interval)
            if v <= 0:
                raise InputError(f"inspection {self.name!r} interval must be > 0 flight hours, "
                                 f"got {v!r}")
            object.__setattr__(self, "interval", v)
        else:
            t = np.asarray(self.times, dtype=float).ravel()
            if t.size == 0 or not np.all(np.isfinite(t)):
                raise InputError(f"inspection {self.name!r} times must be finite and non-empty")
            if t[0] <= 0:
                raise InputError(f"inspection {self.name!r} times must be > 0, got {t[0]}")
            d = np.diff(t)
            if np.any(d <= 0):
                i = int(np.argmax(d <= 0))
                raise InputError(f"inspection {self.name!r} times must be strictly increasing: "
                                 f"times[{i + 1}]={t[i + 1]} <= times[{i}]={t[i]}")
            object.__setattr__(self, "times", tuple(float(x) for x in t))
        if isinstance(self.pod, Mapping):
            for k, curve in self.pod.items():
                if not isinstance(curve, PODCurve):
                    raise InputError(f"inspection {self.name!r} pod[{k!r}] must be a PODCurve")
        elif not isinstance(self.pod, PODCurve):
            raise InputError(f"inspection {self.name!r} pod must be a PODCurve or a mapping")

    def pod_for(self, damage_type: str) -> PODCurve | None:
        """The POD curve for a damage type (None: this inspection cannot find it)."""
        if isinstance(self.pod, PODCurve):
            return self.pod
        return self.pod.get(damage_type)

    def schedule(self, life_hours: float) -> NDArray[np.float64]:
        """Inspection times within ``(0, life_hours)``."""
        if self.times is not None:
            t = np.asarray(self.times)
            return t[t < life_hours]
        assert self.interval is not None
        n = math.ceil(life_hours / self.interval) - 1
        return self.interval * np.arange(1, n + 1, dtype=float)


@dataclass(frozen=True)
class Repair:
    """Repair on detection (instantaneous).

    Parameters
    ----------
    restored_fraction : float
        Fraction of the lost stiffness that the repair restores, in [0, 1]. Assumed
        default 0.8 (Lin & Styuart treat repair quality as partial; the worked example
        of METHOD.md section 8 restores 1.075 -> 1.10 of a 1.15 new structure).
    added_mass : float
        Mass added by one repair (kg, >= 0); assumed default 0.3 kg (a bonded patch of
        ~0.1 m^2 of a few plies).
    """

    restored_fraction: float = 0.8
    added_mass: float = 0.3

    def __post_init__(self) -> None:
        object.__setattr__(self, "restored_fraction",
                           _fraction("repair restored_fraction", self.restored_fraction))
        object.__setattr__(self, "added_mass", non_negative("repair added_mass (kg)",
                                                            self.added_mass))


@dataclass
class DamageState:
    """Batch of constant-damage intervals of many lives: the input of a residual model.

    Three kinds of rows: intervals (index ``i``), damages (index ``j``) and pairs
    (index ``k``: damage ``pair_damage[k]`` is present during interval
    ``pair_interval[k]``, repaired there if ``pair_repaired[k]``).

    A step-7 surrogate can be plugged in as a :class:`ResidualFlutterModel` that reads
    the per-damage features (size, location, type) of each interval's pairs.

    Attributes
    ----------
    life : ndarray of int, shape (n_intervals,)
        The life each interval belongs to.
    start, end : ndarray of float, shape (n_intervals,)
        Start and end of each interval (fractions of the life).
    v0 : ndarray of float, shape (n_lives,)
        Undamaged flutter speed of each life (units of ``V_D``).
    damage_life : ndarray of int, shape (n_damages,)
        The life each damage belongs to.
    damage_type : ndarray of int, shape (n_damages,)
        Index of each damage's type into ``type_names``.
    size : ndarray of float, shape (n_damages,)
        Damage size (mm, size multiplier applied).
    x : ndarray of float, shape (n_damages,)
        Spanwise location (0 root .. 1 tip).
    y : ndarray of float, shape (n_damages,)
        Chordwise location (0 .. 1).
    width : ndarray of float, shape (n_damages,)
        Width ``W`` of the damaged element (mm).
    residual_stiffness : ndarray of float, shape (n_damages,)
        ``k(damaged)/k`` of the damaged area.
    restored_fraction : ndarray of float, shape (n_damages,)
        Fraction of the stiffness loss a repair restores.
    added_mass : ndarray of float, shape (n_damages,)
        Mass a repair adds (kg).
    pair_interval, pair_damage : ndarray of int, shape (n_pairs,)
        The interval and the damage of each pair.
    pair_repaired : ndarray of bool, shape (n_pairs,)
        Whether the damage is repaired during that interval.
    type_names : tuple of str
        The damage types' names.
    """

    life: NDArray[np.int64]
    start: NDArray[np.float64]
    end: NDArray[np.float64]
    v0: NDArray[np.float64]
    damage_life: NDArray[np.int64]
    damage_type: NDArray[np.int64]
    size: NDArray[np.float64]
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    width: NDArray[np.float64]
    residual_stiffness: NDArray[np.float64]
    restored_fraction: NDArray[np.float64]
    added_mass: NDArray[np.float64]
    pair_interval: NDArray[np.int64]
    pair_damage: NDArray[np.int64]
    pair_repaired: NDArray[np.bool_]
    type_names: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_intervals(self) -> int:
        """Number of intervals in the batch."""
        return int(self.start.size)

    @property
    def midpoint(self) -> NDArray[np.float64]:
        """Interval midpoints (fractions of the life)."""
        return 0.5 * (self.start + self.end)


@runtime_checkable
class ResidualFlutterModel(Protocol):
    """Residual flutter speed of each constant-damage interval.

    ``model(state) -> ndarray`` of shape ``(state.n_intervals,)``, flutter speeds in
    units of ``V_D`` (> 0). ``time_segments`` (int >= 1) asks the simulator to split the
    life into that many equal segments so that time-dependent effects (damping growth,
    ageing) are piecewise constant; 1 when the model does not depend on time.
    """

    @property
    def time_segments(self) -> int:
        """Equal life segments the model needs (1: no time dependence)."""
        ...

    def __call__(self, state: DamageState) -> NDArray[np.float64]:
        """Flutter speed of each interval (units of ``V_D``)."""
        ...


def torsion_influence(x: ArrayLike) -> NDArray[np.float64]:
    """Spanwise weight ``2 cos^2(pi x / 2)`` of a local torsional-stiffness loss (mean 1).

    The strain-energy density of the first torsion mode of a uniform cantilever,
    ``theta(x) = sin(pi x / 2)``, is proportional to ``theta'(x)^2 = cos^2(pi x/2)``;
    by the Rayleigh quotient a local stiffness loss changes ``omega^2`` in proportion to
    that density: damage near the root matters most, at the tip hardly at all.

    Parameters
    ----------
    x : array_like
        Spanwise location (0 root .. 1 tip).

    Returns
    -------
    ndarray
        ``2 cos^2(pi x / 2)``, of the shape of ``x`` (dimensionless).
    """
    xx = np.asarray(x, dtype=float)
    return np.asarray(2.0 * np.cos(0.5 * np.pi * xx) ** 2)


@dataclass(frozen=True)
class RuleOfMixturesModel:
    """Default residual flutter-speed model: linear in the rule-of-mixtures stiffness loss.

    For each damage ``j`` present in an interval, [E12] gives the element's relative
    stiffness loss ``l_j = min(W_D/W, 1) (1 - k_damaged/k)``, times ``(1 - r_j)`` once
    repaired. The global torsional-stiffness loss is

        delta = sensitivity * sum_j w(x_j) l_j  +  ageing_loss * t

    (``w`` = :func:`torsion_influence`, ``t`` the interval midpoint as a fraction of
    life: linear moisture/ageing degradation). With the flutter speed proportional to
    the torsion frequency, ``V ~ sqrt(GJ)`` (classical bending-torsion flutter scales
    with ``omega_alpha``):

        V = v0 sqrt(max(1 - delta, 0.01)) (1 - mass_sensitivity M)
               (1 + damping_sensitivity (g(t) - 1))

    with ``M`` the added repair mass (kg) and ``g(t) = 1 + (damping_growth - 1) t`` the
    structural damping relative to new (METHOD.md section 8: 1.2-1.3 times per life).

    The parameters are all assumed values, to be calibrated against the step-7 virtual
    tests.

    Parameters
    ----------
    sensitivity : float
        Share of the element's loss seen by the flutter mode (>= 0), default 0.2: a
        150 mm hole in a 300 mm element at mid-influence lowers V by ~5 %, the size of
        the drop in METHOD.md's worked example (1.15 -> 1.075).
    mass_sensitivity : float
        Relative flutter-speed loss per kg of repair mass (>= 0), default 0.005/kg.
    damping_growth : float
        Damping at end of life over new (>= 1), default 1.25 (METHOD.md 1.2-1.3).
    damping_sensitivity : float
        Relative flutter-speed gain per unit relative damping increase (>= 0), default
        0.02 (a 25 % damping rise gives +0.5 %).
    ageing_loss : float
        Global stiffness loss from moisture/ageing at end of life, in [0, 1), default 0.
    segments : int
        Equal life segments (>= 1) the simulator splits a life into when the model
        depends on time (``ageing_loss > 0``, or damping growth with a non-zero
        ``damping_sensitivity``), default 8; see :attr:`time_segments`.
    """

    sensitivity: float = 0.2
    mass_sensitivity: float = 0.005
    damping_growth: float = 1.25
    damping_sensitivity: float = 0.02
    ageing_loss: float = 0.0
    segments: int = 8

    def __post_init__(self) -> None:
        object.__setattr__(self, "sensitivity", non_negative("sensitivity", self.sensitivity))
        object.__setattr__(self, "mass_sensitivity",
                           non_negative("mass_sensitivity (1/kg)", self.mass_sensitivity))
        g = finite_scalar("damping_growth", self.damping_growth)
        if g < 1.0:
            raise InputError(f"damping_growth must be >= 1 (damping grows), got {g!r}")
        object.__setattr__(self, "damping_growth", g)
        object.__setattr__(self, "damping_sensitivity",
                           non_negative("damping_sensitivity", self.damping_sensitivity))
        a = finite_scalar("ageing_loss", self.ageing_loss)
        if not 0.0 <= a < 1.0:
            raise InputError(f"ageing_loss must be in [0, 1), got {a!r}")
        object.__setattr__(self, "ageing_loss", a)
        if int(self.segments) != self.segments or self.segments < 1:
            raise InputError(f"segments must be an integer >= 1, got {self.segments!r}")

    @property
    def time_segments(self) -> int:
        """Equal life segments for the time-dependent factors (1 if there are none)."""
        time_dependent = (self.ageing_loss > 0
                          or (self.damping_growth > 1 and self.damping_sensitivity > 0))
        return int(self.segments) if time_dependent else 1

    def params(self) -> NDArray[np.float64]:
        """Parameters in the order the numba kernel reads them."""
        return np.array([self.sensitivity, self.mass_sensitivity, self.damping_growth,
                         self.damping_sensitivity, self.ageing_loss], dtype=float)

    def __call__(self, state: DamageState) -> NDArray[np.float64]:
        """Flutter speed of each interval of ``state`` (units of ``V_D``)."""
        n = state.n_intervals
        j = state.pair_damage
        loss = (np.minimum(state.size[j] / state.width[j], 1.0)
                * (1.0 - state.residual_stiffness[j]) * torsion_influence(state.x[j]))
        loss = np.where(state.pair_repaired, loss * (1.0 - state.restored_fraction[j]), loss)
        mass = np.where(state.pair_repaired, state.added_mass[j], 0.0)
        tm = state.midpoint
        delta = (self.sensitivity * np.bincount(state.pair_interval, loss, minlength=n)
                 + self.ageing_loss * tm)
        m = np.bincount(state.pair_interval, mass, minlength=n)
        damp = 1.0 + self.damping_sensitivity * (self.damping_growth - 1.0) * tm
        return np.asarray(state.v0[state.life] * np.sqrt(np.maximum(1.0 - delta, 0.01))
                          * (1.0 - self.mass_sensitivity * m) * damp)


def default_damage_types() -> tuple[DamageType, DamageType]:
    """Holes and delaminations of the torsion-box skin (ASSUMED values, no source found).

    Rates per m^2 per flight hour and exponential size parameters are assumptions of
    the order discussed by Lin & Styuart (2007) and Huang & Lin (2005): with a 12 m^2
    torsion-box skin and a 60,000 FH life they give about 0.36 holes and 1.44
    delaminations (> 5 mm) per life; mean sizes 5 + 10 mm (holes: mostly small
    punctures) and 5 + 40 mm (delaminations spread well beyond their surface mark)
    before the size multiplier. Residual stiffness [E12]: the virtual tests' one value
    per type, :data:`flutterrisk.uncertainty.damage.RESIDUAL_STIFFNESS` (0 for a hole,
    0.65 for a delamination: the mean of its 0.9 tension and 0.4 compression
    fractions), so both stages damage a skin by the same amount (issue 23; 0.3 before).

    Returns
    -------
    tuple of DamageType
        ``(hole, delamination)``; rates per m^2 per flight hour, sizes in mm.
    """
    from flutterrisk.uncertainty.damage import RESIDUAL_STIFFNESS

    return (
        DamageType("hole", rate=5.0e-7, size_threshold=5.0, size_scale=10.0,
                   residual_stiffness=RESIDUAL_STIFFNESS["hole"]),
        DamageType("delamination", rate=2.0e-6, size_threshold=5.0, size_scale=40.0,
                   residual_stiffness=RESIDUAL_STIFFNESS["delamination"]),
    )


#: Assumed detectability by a pre-flight walk-around (general visual inspection), used
#: with the latent model (``per_inspection``): holes are visible (a50 = 25 mm),
#: delaminations are barely visible (a50 = 200 mm: a 100 mm delamination is detectable
#: visually with probability 0.04), probit in log size. After the visual-inspection POD
#: discussion of Huang & Lin (2005); the numbers are ASSUMPTIONS (no source found).
VISUAL_POD: dict[str, PODCurve] = {
    "hole": PODCurve(25.0, 0.3, "probit"),
    "delamination": PODCurve(200.0, 0.4, "probit"),
}
#: Assumed chance (ASSUMPTION, no source found) that one walk-around finds a visually
#: detectable damage on the fin torsion box (seen from the ground, at height).
VISUAL_PER_INSPECTION = 0.5
#: Assumed POD of a scheduled instrumental (ultrasonic) inspection: a50 = 10 mm,
#: a90 = 20 mm, log-logistic, for both types, hit/miss: the MIL-HDBK-1823A /
#: DOT/FAA/TC-16/33 form, the numbers an ASSUMPTION (no source found); update them from
#: hit/miss data with :func:`flutterrisk.bayes.life_pod.build_pod_model`.
INSTRUMENTAL_POD: PODCurve = PODCurve.from_a90(10.0, 20.0)


def visual_inspection(flight_hours: float = 2.0) -> Inspection:
    """The pre-flight walk-around every flight of ``flight_hours`` (latent detectability).

    Parameters
    ----------
    flight_hours : float, optional
        Flight hours per flight: the inspection interval (FH).

    Returns
    -------
    Inspection
        ``"visual"``, POD :data:`VISUAL_POD`, found per inspection with probability
        :data:`VISUAL_PER_INSPECTION`.
    """
    return Inspection("visual", VISUAL_POD, interval=flight_hours,
                      per_inspection=VISUAL_PER_INSPECTION)


def default_inspections(
    flight_hours: float = 2.0, instrumental_interval: float | None = 12_000.0
) -> tuple[Inspection, ...]:
    """Pre-flight visual each flight plus (optionally) instrumental every ``interval`` FH.

    Parameters
    ----------
    flight_hours : float, optional
        Flight hours per flight: the visual inspection's interval (FH).
    instrumental_interval : float or None, optional
        Interval of the instrumental inspection (FH); None for none.

    Returns
    -------
    tuple of Inspection
        :func:`visual_inspection`, then the ``"instrumental"`` one (POD
        :data:`INSTRUMENTAL_POD`) if asked for.
    """
    out: list[Inspection] = [visual_inspection(flight_hours)]
    if instrumental_interval is not None:
        out.append(Inspection("instrumental", INSTRUMENTAL_POD, interval=instrumental_interval))
    return tuple(out)


def check_types(types: Sequence[DamageType]) -> tuple[DamageType, ...]:
    """At least one damage type, unique names.

    Parameters
    ----------
    types : sequence of DamageType
        The damage types.

    Returns
    -------
    tuple of DamageType
        ``types`` as a tuple.

    Raises
    ------
    InputError
        No type, repeated names, or an element that is not a :class:`DamageType`.
    """
    t = tuple(types)
    if not t:
        raise InputError("need at least one damage type")
    names = [d.name for d in t]
    if len(set(names)) != len(names):
        raise InputError(f"damage type names must be unique, got {names}")
    for d in t:
        if not isinstance(d, DamageType):
            raise InputError(f"damage types must be DamageType, got {type(d).__name__}")
    return t
