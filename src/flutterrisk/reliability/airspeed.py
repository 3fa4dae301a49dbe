"""Airspeed statistics: Gumbel life-maximum airspeed, exceedance curves, design cases.

All speeds are normalised, ``z = V / V_D`` (METHOD.md section 3). The life-maximum
airspeed of an aircraft follows a Gumbel distribution for maxima [E4]

    F_Va(z) = exp(-exp(-(z - mu) / beta)),

which can be fitted by moments [E5] or by maximum likelihood, or derived from a
per-flight exceedance curve ``F(z)`` and the number of flights per life ``N_f``
[E6]: ``F_Va(z) = exp(-F(z) N_f)``.

Every probability is evaluated in a log / ``expm1`` form so that exceedance
probabilities down to 1e-300 keep full relative precision: e.g. the survival
function is ``sf = -expm1(-exp(-(z - mu)/beta))``, never ``1 - cdf``.

Exposure scaling for a fraction ``t`` of a life (Poisson exceedances): the maximum
over ``t`` lives has CDF ``F_Va(z)**t``, which is again Gumbel with the same
``beta`` and ``mu + beta ln t`` (:meth:`Gumbel.exposure`); [E13] for a history of
constant-flutter-speed intervals is :func:`pof_history`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.checks import (
    finite_array,
    finite_scalar,
    non_negative,
    positive,
    positive_int,
    probability_array,
)
from flutterrisk.errors import InputError

__all__ = [
    "AIRCRAFT",
    "DEFAULT_MARGIN",
    "DESIGN_AIRSPEED",
    "EULER_GAMMA",
    "FLAPS_EXTENDED",
    "FLAPS_RETRACTED",
    "AircraftAirspeed",
    "ExceedanceLifeDistribution",
    "Gumbel",
    "gumbel_from_config",
    "log1mexp",
    "pof_history",
]


#: Certification margin of FAR 25.629, ``V_DFS = DEFAULT_MARGIN * V_D``: the one
#: definition of the default margin (public as ``reliability.pof.DEFAULT_MARGIN``; it
#: lives here, the lowest reliability module, because ``pof`` imports ``airspeed``).
DEFAULT_MARGIN = 1.15

#: Euler-Mascheroni constant used by [E5].
EULER_GAMMA = 0.5772156649015329

FloatOrArray = float | NDArray[np.float64]


def log1mexp(a: ArrayLike) -> NDArray[np.float64]:
    """``log(1 - exp(a))`` for ``a <= 0`` without cancellation (Maechler 2012).

    Parameters
    ----------
    a : array_like
        Non-positive numbers.

    Returns
    -------
    ndarray
        ``log(1 - exp(a))``, of the shape of ``a`` (``-inf`` at 0).
    """
    a = np.asarray(a, dtype=float)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        out = np.where(a > -math.log(2.0), np.log(-np.expm1(a)), np.log1p(-np.exp(a)))
    return out


def _ret(x: NDArray[np.float64]) -> FloatOrArray:
    return float(x) if x.ndim == 0 else x


@dataclass(frozen=True)
class Gumbel:
    """Gumbel (extreme value type I, maxima) distribution of the life-maximum airspeed.

    The same distribution as :func:`scipy.stats.gumbel_r` (``loc=mu, scale=beta``),
    available as :attr:`scipy`; quantiles (:meth:`ppf`, :meth:`isf`) and the maximum-
    likelihood fit are scipy's. What scipy lacks is kept here: ``logsf`` in the far
    tail (scipy's is ``log(sf)``, ``-inf`` once ``sf`` underflows, ``s > ~745``) with its
    series form. The probability functions (``logcdf``, ``cdf``, ``sf``, ``logpdf``,
    ``pdf``) are the closed forms scipy uses too, evaluated in NumPy directly: they sit
    inside quadrature integrands and the flight-test Monte Carlo, where a frozen scipy
    distribution costs ~135 us per call against ~10 us (100 points, measured), and ~1.6
    ms to create (a Gumbel is made per exposure and per grid point).
    ``tests/reliability/test_airspeed.py`` checks every method against scipy where
    both are accurate.

    Parameters
    ----------
    mu : float
        Location (mode), in units of ``V_D`` (or ``V_DF`` for flaps extended).
    beta : float
        Scale, same units, > 0.
    """

    mu: float
    beta: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mu", finite_scalar("mu", self.mu))
        object.__setattr__(self, "beta", positive("beta", self.beta))

    @functools.cached_property
    def scipy(self) -> Any:
        """This distribution as a frozen ``scipy.stats.gumbel_r(loc=mu, scale=beta)``."""
        from scipy import stats  # imported on first use: scipy.stats takes ~0.5 s

        return stats.gumbel_r(loc=self.mu, scale=self.beta)

    # --- probabilities ---------------------------------------------------
    def _s(self, z: ArrayLike) -> NDArray[np.float64]:
        return (np.asarray(z, dtype=float) - self.mu) / self.beta

    def logcdf(self, z: ArrayLike) -> FloatOrArray:
        """``log F_Va(z) = -exp(-(z - mu)/beta)``."""
        with np.errstate(over="ignore"):
            return _ret(-np.exp(-self._s(z)))

    def cdf(self, z: ArrayLike) -> FloatOrArray:
        """``F_Va(z)`` [E4]."""
        return _ret(np.exp(np.asarray(self.logcdf(z))))

    def sf(self, z: ArrayLike) -> FloatOrArray:
        """``1 - F_Va(z) = -expm1(-exp(-(z - mu)/beta))``, exact for tiny values."""
        return _ret(-np.expm1(np.asarray(self.logcdf(z))))

    def logsf(self, z: ArrayLike) -> FloatOrArray:
        """``log(1 - F_Va(z))`` without cancellation.

        For ``s = (z - mu)/beta > 35`` the series ``-s - e^{-s}/2`` is used (error below
        ``e^{-2s}/24``), so the result stays finite where ``e^{-s}`` underflows.
        """
        s = self._s(z)
        with np.errstate(over="ignore", under="ignore"):
            u = np.exp(-s)
            out = np.where(s > 35.0, -s - 0.5 * u, log1mexp(-u))
        return _ret(out)

    def logpdf(self, z: ArrayLike) -> FloatOrArray:
        """Log density ``-ln beta - s - exp(-s)``, ``s = (z - mu)/beta``."""
        s = self._s(z)
        with np.errstate(over="ignore"):
            return _ret(-math.log(self.beta) - s - np.exp(-s))

    def pdf(self, z: ArrayLike) -> FloatOrArray:
        """Density of the life-maximum airspeed."""
        return _ret(np.exp(np.asarray(self.logpdf(z))))

    def ppf(self, p: ArrayLike) -> FloatOrArray:
        """Quantile ``mu - beta ln(-ln p)``; ``p`` in [0, 1]."""
        p = np.asarray(p, dtype=float)
        if np.any((p < 0) | (p > 1)) or not np.all(np.isfinite(p)):
            raise InputError(f"p must hold probabilities in [0, 1], got {p!r}")
        return _ret(np.asarray(self.scipy.ppf(p), dtype=float))

    def isf(self, q: ArrayLike) -> FloatOrArray:
        """Speed exceeded with probability ``q``: ``mu - beta ln(-ln(1 - q))`` (tiny q ok)."""
        q = np.asarray(q, dtype=float)
        if np.any((q < 0) | (q > 1)) or not np.all(np.isfinite(q)):
            raise InputError(f"q must hold probabilities in [0, 1], got {q!r}")
        return _ret(np.asarray(self.scipy.isf(q), dtype=float))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``n`` life-maximum airspeeds drawn with ``rng``."""
        n = positive_int("n", n)
        return rng.gumbel(self.mu, self.beta, size=n)

    @property
    def mean(self) -> float:
        """``mu + gamma beta``."""
        return self.mu + EULER_GAMMA * self.beta

    @property
    def std(self) -> float:
        """``pi beta / sqrt(6)``."""
        return math.pi * self.beta / math.sqrt(6.0)

    # --- exposure ----------------------------------------------------------
    def exposure(self, t: float) -> Gumbel:
        """Maximum airspeed over a fraction ``t`` (> 0) of a life: CDF ``F_Va**t``.

        ``F_Va(z)**t = exp(-t exp(-(z-mu)/beta))`` is Gumbel with location
        ``mu + beta ln t`` and the same scale.
        """
        t = positive("t", t)
        return Gumbel(self.mu + self.beta * math.log(t), self.beta)

    def per_flight_exceedance(self, z: ArrayLike, n_flights: float) -> FloatOrArray:
        """Per-flight exceedance ``F(z)`` consistent with [E6]: ``-ln F_Va(z) / N_f``."""
        n_flights = positive("n_flights", n_flights)
        return _ret(-np.asarray(self.logcdf(z)) / n_flights)

    # --- fitting -----------------------------------------------------------
    @classmethod
    def fit_moments(cls, samples: ArrayLike) -> Gumbel:
        """Method of moments [E5]: ``beta = s sqrt(6)/pi``, ``mu = mean - 0.5772 beta``.

        Parameters
        ----------
        samples : array_like
            At least two life-maximum airspeeds (sample standard deviation, ddof=1).
        """
        x = finite_array("samples", samples)
        if x.size < 2:
            raise InputError(f"samples needs at least 2 values, got {x.size}")
        sd = float(np.std(x, ddof=1))
        if sd <= 0:
            raise InputError("samples are all equal: beta would be 0")
        beta = sd * math.sqrt(6.0) / math.pi
        return cls(float(np.mean(x)) - EULER_GAMMA * beta, beta)

    @classmethod
    def fit_mle(cls, samples: ArrayLike) -> Gumbel:
        """Maximum-likelihood fit: :func:`scipy.stats.gumbel_r.fit`.

        scipy solves the likelihood equation ``beta = xbar - sum(x e^{-x/beta}) /
        sum(e^{-x/beta})`` (bracketed root) and takes ``mu = -beta ln(mean(e^{-x/beta}))``
        with log-sum-exp; here on centred data (the speeds are ~1 with a scale ~0.006)
        and started from the moment estimate of ``beta``.
        """
        x = finite_array("samples", samples)
        if x.size < 2:
            raise InputError(f"samples needs at least 2 values, got {x.size}")
        c = float(np.mean(x))
        d = x - c
        sd = float(np.std(d))
        if sd <= 0:
            raise InputError("samples are all equal: beta would be 0")
        from scipy import stats

        loc, beta = stats.gumbel_r.fit(d, scale=sd * math.sqrt(6.0) / math.pi)
        mu = c + float(loc)
        return cls(mu, float(beta))


@dataclass(frozen=True)
class ExceedanceLifeDistribution:
    """Life-maximum airspeed from a per-flight exceedance curve [E6].

    ``F_Va(z) = exp(-F(z) N_f)`` with ``F`` interpolated linearly in ``log F``
    between the tabulated speeds (exceedance curves are straight on a log axis).
    Below the first tabulated speed ``F`` is held at its first value; above the last,
    the last log-slope is extrapolated.

    Parameters
    ----------
    z : array_like
        Strictly increasing normalised speeds ``V/V_D``.
    exceedance : array_like
        Per-flight probability of exceeding ``z``, in (0, 1], non-increasing.
    n_flights : float
        Flights per life ``N_f`` > 0.
    """

    z: NDArray[np.float64]
    exceedance: NDArray[np.float64]
    n_flights: float

    def __post_init__(self) -> None:
        z = finite_array("z", self.z)
        f = probability_array("exceedance", self.exceedance)
        if f.shape != z.shape:
            raise InputError(f"exceedance has shape {f.shape} but z has shape {z.shape}")
        if z.size < 2:
            raise InputError("z needs at least 2 speeds")
        dz = np.diff(z)
        if np.any(dz <= 0):
            i = int(np.argmax(dz <= 0))
            raise InputError(
                f"z must be strictly increasing; z[{i + 1}]={z[i + 1]} <= z[{i}]={z[i]}"
            )
        df = np.diff(f)
        if np.any(df > 0):
            i = int(np.argmax(df > 0))
            raise InputError(
                "exceedance curve must be non-increasing in z (not monotone): "
                f"exceedance[{i + 1}]={f[i + 1]} > exceedance[{i}]={f[i]} at z={z[i + 1]}"
            )
        if np.any(f <= 0):
            i = int(np.argmax(f <= 0))
            raise InputError(f"exceedance must be > 0 for log interpolation; entry {i} is {f[i]}")
        object.__setattr__(self, "z", z)
        object.__setattr__(self, "exceedance", f)
        object.__setattr__(self, "n_flights", positive("n_flights", self.n_flights))

    def log_exceedance(self, z: ArrayLike) -> NDArray[np.float64]:
        """``ln F(z)`` per flight (log-linear interpolation / extrapolation)."""
        zz = np.asarray(z, dtype=float)
        lf = np.log(self.exceedance)
        out = np.interp(zz, self.z, lf)
        slope = (lf[-1] - lf[-2]) / (self.z[-1] - self.z[-2])
        above = zz > self.z[-1]
        return np.where(above, lf[-1] + slope * (zz - self.z[-1]), out)

    def logcdf(self, z: ArrayLike) -> FloatOrArray:
        """``ln F_Va(z) = -N_f F(z)``."""
        return _ret(-self.n_flights * np.exp(self.log_exceedance(z)))

    def cdf(self, z: ArrayLike) -> FloatOrArray:
        """``F_Va(z) = exp(-F(z) N_f)`` [E6]."""
        return _ret(np.exp(np.asarray(self.logcdf(z))))

    def sf(self, z: ArrayLike) -> FloatOrArray:
        """``1 - F_Va(z)`` via ``-expm1``."""
        return _ret(-np.expm1(np.asarray(self.logcdf(z))))

    def logsf(self, z: ArrayLike) -> FloatOrArray:
        """``ln(1 - F_Va(z))`` without cancellation."""
        return _ret(log1mexp(np.asarray(self.logcdf(z))))

    def fit_gumbel(self, cdf_range: tuple[float, float] = (1e-3, 1.0 - 1e-3)) -> Gumbel:
        """Least-squares Gumbel fit on the reduced variate ``-ln(-ln F_Va) = (z - mu)/beta``.

        Only tabulated points with ``F_Va`` inside ``cdf_range`` are used (at least 2).
        """
        lo, hi = cdf_range
        if not 0.0 < lo < hi < 1.0:
            raise InputError(f"cdf_range must satisfy 0 < lo < hi < 1, got {cdf_range!r}")
        lc = np.asarray(self.logcdf(self.z))
        c = np.exp(lc)
        sel = (c > lo) & (c < hi)
        if sel.sum() < 2:
            raise InputError(
                f"fewer than 2 tabulated speeds have F_Va in {cdf_range}; extend the curve"
            )
        y = -np.log(-lc[sel])
        slope, intercept = np.polyfit(self.z[sel], y, 1)
        if slope <= 0:
            raise InputError("exceedance curve gives a non-increasing life CDF; cannot fit")
        beta = 1.0 / slope
        return Gumbel(-intercept * beta, beta)


@dataclass(frozen=True)
class AircraftAirspeed:
    """Fitted life distribution of one aircraft type (METHOD.md section 3 table).

    Attributes
    ----------
    name : str
        The aircraft type.
    n_flights : float
        Flights per life.
    mu, beta : float
        Location and scale of the Gumbel life-maximum airspeed (units of ``V_D``).
    life_flight_hours : float
        The life (flight hours) the fit is for.
    """

    name: str
    n_flights: float
    mu: float
    beta: float
    life_flight_hours: float = 50_000.0

    @property
    def gumbel(self) -> Gumbel:
        """The fitted Gumbel life-maximum distribution (flaps retracted)."""
        return Gumbel(self.mu, self.beta)

    @property
    def mean_flight_hours(self) -> float:
        """Average flight length, life hours / flights per life."""
        return self.life_flight_hours / self.n_flights


#: METHOD.md section 3, fitted life distributions for a 50,000 flight-hour life.
AIRCRAFT: dict[str, AircraftAirspeed] = {
    "B767": AircraftAirspeed("B767", 7011.13, 0.838737, 0.003878),
    "B737": AircraftAirspeed("B737", 30675.22, 0.809079, 0.004307),
    "CRJ100": AircraftAirspeed("CRJ100", 38455.20, 0.807281, 0.006288),
}

#: [E7] design case, flaps retracted: V_D reached once per life, CRJ100 shape (z = V/V_D).
FLAPS_RETRACTED = Gumbel(1.0, 0.0063)
#: [E8] design case, flaps extended (z = V/V_DF, flap design speed basis).
FLAPS_EXTENDED = Gumbel(1.0, 0.038)

DESIGN_AIRSPEED: dict[str, Gumbel] = {
    "flaps_retracted": FLAPS_RETRACTED,
    "flaps_extended": FLAPS_EXTENDED,
}


def gumbel_from_config(cfg: Any, name: str = "airspeed") -> Gumbel:
    """A :class:`Gumbel` from a case name, an aircraft name, a table, or a Gumbel.

    Parameters
    ----------
    cfg : str, dict or Gumbel
        ``"flaps_retracted"``/``"flaps_extended"``, an aircraft name of
        :data:`AIRCRAFT`, a ``{"mu": .., "beta": ..}`` mapping, or a :class:`Gumbel`
        (returned as it is).
    name : str, optional
        The configuration key, for error messages.

    Returns
    -------
    Gumbel
        The life-maximum airspeed distribution (units of ``V_D``).

    Raises
    ------
    InputError
        An unknown name, a table without exactly ``mu`` and ``beta``, or bad values.
    """
    if isinstance(cfg, Gumbel):
        return cfg
    if isinstance(cfg, str):
        if cfg in DESIGN_AIRSPEED:
            return DESIGN_AIRSPEED[cfg]
        if cfg in AIRCRAFT:
            return AIRCRAFT[cfg].gumbel
        raise InputError(
            f"{name}: unknown airspeed case {cfg!r}; use one of "
            f"{sorted(DESIGN_AIRSPEED) + sorted(AIRCRAFT)} or {{mu=.., beta=..}}"
        )
    if isinstance(cfg, dict):
        unknown = set(cfg) - {"mu", "beta"}
        if unknown or not {"mu", "beta"} <= set(cfg):
            raise InputError(f"{name} must have exactly the keys mu and beta, got {sorted(cfg)}")
        try:
            return Gumbel(cfg["mu"], cfg["beta"])
        except InputError as exc:
            raise InputError(f"{name}.{exc}") from None
    raise InputError(f"{name} must be a case name or a {{mu, beta}} table, got {cfg!r}")


def pof_history(
    flutter_speeds: ArrayLike,
    durations: ArrayLike,
    airspeed: Gumbel | ExceedanceLifeDistribution = FLAPS_RETRACTED,
    margin: float = DEFAULT_MARGIN,
) -> float:
    """Life POF of a given history of constant-flutter-speed intervals [E13].

    ``P_f = 1 - prod_i F_Va(m X_i)**t_i``, computed as
    ``-expm1(sum_i t_i ln F_Va(m X_i))``.

    Parameters
    ----------
    flutter_speeds : array_like
        ``X_i`` per interval, in units of the design flutter speed ``V_DFS = m V_D``.
    durations : array_like
        ``t_i`` >= 0, fractions of one life (``sum t_i = 1`` for one full life).
    airspeed : Gumbel or ExceedanceLifeDistribution
        Life-maximum airspeed distribution (one life).
    margin : float
        ``m`` (default :data:`DEFAULT_MARGIN`, 1.15 per FAR 25.629).

    Returns
    -------
    float
        The life POF.
    """
    x = finite_array("flutter_speeds", flutter_speeds)
    t = finite_array("durations", durations)
    if t.shape != x.shape:
        raise InputError(f"durations has shape {t.shape} but flutter_speeds has {x.shape}")
    for i, ti in enumerate(t):
        non_negative(f"durations[{i}]", ti)
    m = positive("margin", margin)
    log_survive = float(np.sum(t * np.asarray(airspeed.logcdf(m * x))))
    return 0.0 - float(np.expm1(log_survive))  # 0.0 - : +0.0, not -0.0, when it underflows
