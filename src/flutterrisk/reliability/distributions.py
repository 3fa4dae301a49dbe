"""Pluggable flutter-speed distributions for the POF integrals [E9], [E10].

A distribution of the normalised flutter speed ``X`` (units of ``V_DFS``) is any
:class:`FlutterSpeedDistribution`: it provides ``logpdf``, ``pdf``, ``cdf``,
``logcdf``, ``sf``, ``logsf``, ``ppf``, ``sample(n, rng)``, ``support``, ``mean``,
``std`` and ``breakpoints()`` (speeds where the density has features, e.g. modes,
used to split quadrature intervals).

Provided:

- :class:`Normal` (METHOD.md section 4),
- :class:`NormalMixture` (vectorised weighted sum of normals; the kernel density
  estimate and surrogate predictive distributions are of this kind),
- :class:`Mixture` of arbitrary components (e.g. a bimodal two-population model),
- :class:`MinOfIndependent`: ``X = min(X_1, X_2, ...)`` of independent mechanisms,
  the two-mechanism bimodal distribution of METHOD.md section 6,
- :class:`Empirical` from Monte Carlo samples (step CDF, or smoothed by a Gaussian
  kernel density estimate),
- :func:`from_predictive`: adapter for any object that gives a predictive mean and
  standard deviation per input sample (a Gaussian-process surrogate of ROADMAP
  step 5): the flutter-speed distribution is the equally weighted mixture of the
  per-sample predictive normals.

The predictive-distribution protocol every surrogate estimator of
:mod:`flutterrisk.surrogates` meets, and every consumer of a surrogate goes through:

- :class:`PredictiveModel`: ``predictive_mean_std(X) -> (mean, std)`` per row;
- :class:`SpeedSurrogate`: a :class:`PredictiveModel` of the flutter speed that also
  gives its point prediction ``predict(X)`` and its population distribution
  ``predictive_distribution(X, scale)`` (a :class:`FlutterSpeedDistribution`);
- :class:`PointPredictor`: anything with ``predict(X)`` (a bare scikit-learn regressor);
- :func:`predictive_mean_std`: ``(mean, std)`` of a :class:`PredictiveModel`, or of a
  scikit-learn regressor's ``predict(X, return_std=True)``: the one dispatch.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from flutterrisk.checks import finite_array, positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import log1mexp

__all__ = [
    "Empirical",
    "FloatOrArray",
    "FlutterSpeedDistribution",
    "MinOfIndependent",
    "Mixture",
    "Normal",
    "NormalMixture",
    "PointPredictor",
    "PredictiveModel",
    "Scaled",
    "SpeedSurrogate",
    "from_predictive",
    "predictive_mean_std",
]


FloatOrArray = float | NDArray[np.float64]
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def _ret(x: NDArray[np.float64]) -> FloatOrArray:
    return float(x) if np.ndim(x) == 0 else x


def _norm_logcdf(x: NDArray[np.float64]) -> NDArray[np.float64]:
    return special.log_ndtr(x)


class FlutterSpeedDistribution(ABC):
    """Distribution of a normalised flutter speed (abstract base / protocol).

    Subclasses implement ``logpdf``, ``logcdf``, ``logsf``, ``sample`` and the
    ``mean``/``std``/``support`` properties; the rest follows. ``has_density`` is
    False for distributions with only a CDF (a raw empirical step function).
    """

    has_density: bool = True

    @abstractmethod
    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        """Log density."""

    @abstractmethod
    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        """Log CDF, accurate in the far left tail."""

    @abstractmethod
    def logsf(self, x: ArrayLike) -> FloatOrArray:
        """Log survival function, accurate in the far right tail."""

    @abstractmethod
    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        """``n`` independent draws using ``rng``."""

    @property
    @abstractmethod
    def mean(self) -> float:
        """Mean flutter speed."""

    @property
    @abstractmethod
    def std(self) -> float:
        """Standard deviation."""

    @property
    def support(self) -> tuple[float, float]:
        """Interval holding all but ~1e-16 of the probability (finite bounds)."""
        return float(self.ppf(1e-16)), float(self.ppf(1.0 - 1e-16))

    def breakpoints(self) -> NDArray[np.float64]:
        """Speeds where the density has features (used to split quadrature)."""
        return np.array([self.mean])

    def pdf(self, x: ArrayLike) -> FloatOrArray:
        """Density."""
        return _ret(np.exp(np.asarray(self.logpdf(x))))

    def cdf(self, x: ArrayLike) -> FloatOrArray:
        """CDF."""
        return _ret(np.exp(np.asarray(self.logcdf(x))))

    def sf(self, x: ArrayLike) -> FloatOrArray:
        """Survival function ``1 - CDF``."""
        return _ret(np.exp(np.asarray(self.logsf(x))))

    def ppf(self, p: ArrayLike) -> FloatOrArray:
        """Quantile by vectorised bisection on the CDF (subclasses may override)."""
        p = np.asarray(p, dtype=float)
        if np.any((p < 0) | (p > 1)) or not np.all(np.isfinite(p)):
            raise InputError(f"p must hold probabilities in [0, 1], got {p!r}")
        lo, hi = self._bracket()
        a = np.full(p.shape, lo)
        b = np.full(p.shape, hi)
        for _ in range(200):
            mid = 0.5 * (a + b)
            below = np.asarray(self.cdf(mid)) < p
            a = np.where(below, mid, a)
            b = np.where(below, b, mid)
            if np.all(b - a <= 1e-13 * np.maximum(1.0, np.abs(a))):
                break
        out = 0.5 * (a + b)
        out = np.where(p <= 0, -np.inf, np.where(p >= 1, np.inf, out))
        return _ret(out)

    def _bracket(self) -> tuple[float, float]:
        m, s = self.mean, max(self.std, 1e-300)
        lo, hi = m - 40 * s, m + 40 * s
        return lo, hi

    def expect(self, func: Any) -> float | None:
        """Exact expectation of ``func(X)`` when the distribution is discrete, else None."""
        return None


class Normal(FlutterSpeedDistribution):
    """Normal flutter speed ``N(mean, std**2)`` (std > 0).

    Parameters
    ----------
    mean : float
        Mean flutter speed.
    std : float
        Its standard deviation, > 0.
    """

    def __init__(self, mean: float, std: float) -> None:
        self._mean = float(finite_array("mean", [mean])[0])
        self._std = positive("std", std)

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        z = (np.asarray(x, dtype=float) - self._mean) / self._std
        return _ret(-0.5 * z * z - math.log(self._std) - _LOG_SQRT_2PI)

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        return _ret(_norm_logcdf((np.asarray(x, dtype=float) - self._mean) / self._std))

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        return _ret(_norm_logcdf((self._mean - np.asarray(x, dtype=float)) / self._std))

    def ppf(self, p: ArrayLike) -> FloatOrArray:
        p = np.asarray(p, dtype=float)
        if np.any((p < 0) | (p > 1)) or not np.all(np.isfinite(p)):
            raise InputError(f"p must hold probabilities in [0, 1], got {p!r}")
        return _ret(self._mean + self._std * special.ndtri(p))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        return rng.normal(self._mean, self._std, size=positive_int("n", n))

    @property
    def mean(self) -> float:
        return self._mean

    @property
    def std(self) -> float:
        return self._std

    def __repr__(self) -> str:
        return f"Normal(mean={self._mean!r}, std={self._std!r})"


class NormalMixture(FlutterSpeedDistribution):
    """Weighted mixture of normals, vectorised over components.

    Parameters
    ----------
    means, stds : array_like
        Component means and standard deviations (> 0), same length.
    weights : array_like, optional
        Non-negative weights (normalised here); equal weights if omitted.
    """

    def __init__(
        self, means: ArrayLike, stds: ArrayLike, weights: ArrayLike | None = None
    ) -> None:
        mu = finite_array("means", means)
        sd = finite_array("stds", stds)
        if sd.shape != mu.shape:
            raise InputError(f"stds has shape {sd.shape} but means has shape {mu.shape}")
        if np.any(sd <= 0):
            i = int(np.argmax(sd <= 0))
            raise InputError(f"stds must be > 0; stds[{i}] = {sd[i]}")
        if weights is None:
            w = np.full(mu.shape, 1.0 / mu.size)
        else:
            w = finite_array("weights", weights)
            if w.shape != mu.shape:
                raise InputError(f"weights has shape {w.shape} but means has {mu.shape}")
            if np.any(w < 0) or w.sum() <= 0:
                raise InputError("weights must be >= 0 with a positive sum")
            w = w / w.sum()
        self.means, self.stds, self.weights = mu, sd, w
        with np.errstate(divide="ignore"):
            self._logw = np.log(w)

    def _z(self, x: ArrayLike) -> tuple[NDArray[np.float64], tuple[int, ...]]:
        xx = np.asarray(x, dtype=float)
        return (xx.reshape(-1, 1) - self.means) / self.stds, xx.shape

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        z, shape = self._z(x)
        terms = self._logw - 0.5 * z * z - np.log(self.stds) - _LOG_SQRT_2PI
        return _ret(special.logsumexp(terms, axis=1).reshape(shape))

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        z, shape = self._z(x)
        return _ret(special.logsumexp(self._logw + _norm_logcdf(z), axis=1).reshape(shape))

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        z, shape = self._z(x)
        return _ret(special.logsumexp(self._logw + _norm_logcdf(-z), axis=1).reshape(shape))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        n = positive_int("n", n)
        k = rng.choice(self.means.size, size=n, p=self.weights)
        return self.means[k] + self.stds[k] * rng.standard_normal(n)

    @property
    def mean(self) -> float:
        return float(np.sum(self.weights * self.means))

    @property
    def std(self) -> float:
        m2 = np.sum(self.weights * (self.stds**2 + self.means**2))
        return float(math.sqrt(max(m2 - self.mean**2, 0.0)))

    def _bracket(self) -> tuple[float, float]:
        return float(np.min(self.means - 40 * self.stds)), float(
            np.max(self.means + 40 * self.stds)
        )

    def breakpoints(self) -> NDArray[np.float64]:
        if self.means.size <= 50:
            return np.unique(self.means)
        return np.array([self.mean])


class Mixture(FlutterSpeedDistribution):
    """Mixture of arbitrary flutter-speed distributions with weights (normalised).

    Parameters
    ----------
    components : sequence of FlutterSpeedDistribution
        The mixed distributions.
    weights : array_like
        Their weights (>= 0; normalised to sum 1).
    """

    def __init__(
        self, components: Sequence[FlutterSpeedDistribution], weights: ArrayLike
    ) -> None:
        if len(components) < 1:
            raise InputError("components must hold at least one distribution")
        w = finite_array("weights", weights)
        if w.size != len(components):
            raise InputError(f"weights has {w.size} entries for {len(components)} components")
        if np.any(w < 0) or w.sum() <= 0:
            raise InputError("weights must be >= 0 with a positive sum")
        self.components = list(components)
        self.weights = w / w.sum()
        self.has_density = all(c.has_density for c in self.components)
        with np.errstate(divide="ignore"):
            self._logw = np.log(self.weights)

    def _combine(self, name: str, x: ArrayLike) -> FloatOrArray:
        xx = np.asarray(x, dtype=float)
        terms = np.stack(
            [lw + np.asarray(getattr(c, name)(xx)) for lw, c in zip(self._logw, self.components)]
        )
        return _ret(special.logsumexp(terms, axis=0))

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        return self._combine("logpdf", x)

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        return self._combine("logcdf", x)

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        return self._combine("logsf", x)

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        n = positive_int("n", n)
        k = rng.choice(len(self.components), size=n, p=self.weights)
        out = np.empty(n)
        for i, c in enumerate(self.components):
            sel = k == i
            if sel.any():
                out[sel] = c.sample(int(sel.sum()), rng)
        return out

    @property
    def mean(self) -> float:
        return float(sum(w * c.mean for w, c in zip(self.weights, self.components)))

    @property
    def std(self) -> float:
        m2 = sum(w * (c.std**2 + c.mean**2) for w, c in zip(self.weights, self.components))
        return float(math.sqrt(max(m2 - self.mean**2, 0.0)))

    def _bracket(self) -> tuple[float, float]:
        b = [c._bracket() for c in self.components]
        return min(x[0] for x in b), max(x[1] for x in b)

    def breakpoints(self) -> NDArray[np.float64]:
        return np.unique(np.concatenate([c.breakpoints() for c in self.components]))


class MinOfIndependent(FlutterSpeedDistribution):
    """``X = min(X_1, ..., X_k)`` of independent mechanisms (METHOD.md section 6).

    ``sf = prod sf_i``; ``pdf = sum_i f_i prod_{j != i} sf_j``. With a broad
    mechanism 1 and a narrow mechanism 2 in its upper part this is the bimodal
    two-mechanism flutter-speed distribution.

    Parameters
    ----------
    components : sequence of FlutterSpeedDistribution
        The mechanisms' flutter-speed distributions.
    """

    def __init__(self, components: Sequence[FlutterSpeedDistribution]) -> None:
        if len(components) < 1:
            raise InputError("components must hold at least one distribution")
        if not all(c.has_density for c in components):
            raise InputError("MinOfIndependent needs components with a density")
        self.components = list(components)

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        xx = np.asarray(x, dtype=float)
        total = np.zeros(np.shape(xx))
        for c in self.components:
            total = total + np.asarray(c.logsf(xx))
        return _ret(total)

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        return _ret(log1mexp(np.minimum(np.asarray(self.logsf(x)), 0.0)))

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        xx = np.asarray(x, dtype=float)
        lsf = [np.asarray(c.logsf(xx)) for c in self.components]
        total = np.sum(np.stack(lsf), axis=0)
        terms = np.stack(
            [np.asarray(c.logpdf(xx)) + total - ls for c, ls in zip(self.components, lsf)]
        )
        return _ret(special.logsumexp(terms, axis=0))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        n = positive_int("n", n)
        return np.min(np.stack([c.sample(n, rng) for c in self.components]), axis=0)

    def _moments(self) -> tuple[float, float]:
        if getattr(self, "_cached_moments", None) is not None:
            return self._cached_moments  # type: ignore[has-type]
        lo, hi = self._bracket()
        x = np.linspace(lo, hi, 20001)
        f = np.asarray(self.pdf(x))
        m0 = np.trapezoid(f, x)
        m1 = np.trapezoid(f * x, x) / m0
        m2 = np.trapezoid(f * (x - m1) ** 2, x) / m0
        self._cached_moments = (float(m1), float(math.sqrt(m2)))
        return self._cached_moments

    @property
    def mean(self) -> float:
        return self._moments()[0]

    @property
    def std(self) -> float:
        return self._moments()[1]

    def _bracket(self) -> tuple[float, float]:
        b = [c._bracket() for c in self.components]
        return min(x[0] for x in b), min(x[1] for x in b)

    def breakpoints(self) -> NDArray[np.float64]:
        return np.unique(np.concatenate([c.breakpoints() for c in self.components]))


class Empirical(FlutterSpeedDistribution):
    """Empirical distribution of Monte Carlo flutter speeds.

    Parameters
    ----------
    samples : array_like
        Flutter speeds (at least 2).
    smooth : {None, "kde"}
        None: the step CDF of the samples (no density; POF integrals become exact
        sample means, :meth:`expect`). ``"kde"``: a Gaussian kernel density estimate,
        i.e. an equally weighted :class:`NormalMixture` centred on the samples.
    bandwidth : float, optional
        Kernel standard deviation; default Silverman's rule
        ``0.9 min(s, IQR/1.34) n**(-1/5)``.
    """

    def __init__(
        self, samples: ArrayLike, smooth: str | None = None, bandwidth: float | None = None
    ) -> None:
        x = np.sort(finite_array("samples", samples))
        if x.size < 2:
            raise InputError(f"samples needs at least 2 values, got {x.size}")
        if smooth not in (None, "kde"):
            raise InputError(f"smooth must be None or 'kde', got {smooth!r}")
        self.samples = x
        self.smooth = smooth
        self.bandwidth: float | None = None
        self._kde: NormalMixture | None = None
        if smooth == "kde":
            if bandwidth is None:
                s = float(np.std(x, ddof=1))
                iqr = float(np.subtract(*np.percentile(x, [75, 25])))
                spread = min(s, iqr / 1.34) if iqr > 0 else s
                if spread <= 0:
                    raise InputError("samples are all equal: no kernel bandwidth")
                bandwidth = 0.9 * spread * x.size ** (-0.2)
            self.bandwidth = positive("bandwidth", bandwidth)
            self._kde = NormalMixture(x, np.full(x.size, self.bandwidth))
        self.has_density = self._kde is not None

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        if self._kde is None:
            raise InputError("a raw empirical distribution has no density; use smooth='kde'")
        return self._kde.logpdf(x)

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        if self._kde is not None:
            return self._kde.logcdf(x)
        c = np.searchsorted(self.samples, np.asarray(x, dtype=float), side="right")
        with np.errstate(divide="ignore"):
            return _ret(np.log(c / self.samples.size))

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        if self._kde is not None:
            return self._kde.logsf(x)
        c = np.searchsorted(self.samples, np.asarray(x, dtype=float), side="right")
        with np.errstate(divide="ignore"):
            return _ret(np.log((self.samples.size - c) / self.samples.size))

    def ppf(self, p: ArrayLike) -> FloatOrArray:
        if self._kde is not None:
            return self._kde.ppf(p)
        p = np.asarray(p, dtype=float)
        if np.any((p < 0) | (p > 1)) or not np.all(np.isfinite(p)):
            raise InputError(f"p must hold probabilities in [0, 1], got {p!r}")
        n = self.samples.size
        idx = np.clip(np.ceil(p * n).astype(int) - 1, 0, n - 1)
        return _ret(self.samples[idx])

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        if self._kde is not None:
            return self._kde.sample(n, rng)
        return rng.choice(self.samples, size=positive_int("n", n), replace=True)

    @property
    def mean(self) -> float:
        return float(np.mean(self.samples))

    @property
    def std(self) -> float:
        s2 = float(np.var(self.samples))
        if self.bandwidth is not None:
            s2 += self.bandwidth**2
        return math.sqrt(s2)

    @property
    def support(self) -> tuple[float, float]:
        if self._kde is None:
            return float(self.samples[0]), float(self.samples[-1])
        return super().support

    def _bracket(self) -> tuple[float, float]:
        h = self.bandwidth or 0.0
        return float(self.samples[0] - 40 * h - 1e-12), float(self.samples[-1] + 40 * h + 1e-12)

    def expect(self, func: Any) -> float | None:
        if self._kde is not None:
            return None
        return float(np.mean(func(self.samples)))


class Scaled(FlutterSpeedDistribution):
    """``c U`` for a distribution ``U`` and a factor ``c > 0`` (e.g. an individual
    aircraft's ``X = Y U`` of a fleet with systemic ratio ``Y``, ``U`` the population
    normalised by its mean). Keeps ``U``'s ``has_density``.

    Parameters
    ----------
    base : FlutterSpeedDistribution
        ``U``.
    factor : float
        ``c``, > 0.
    """

    def __init__(self, base: FlutterSpeedDistribution, factor: float) -> None:
        if not isinstance(base, FlutterSpeedDistribution):
            raise InputError(f"base must be a FlutterSpeedDistribution, got "
                             f"{type(base).__name__}")
        self.base = base
        self.factor = positive("factor", factor)
        self.has_density = base.has_density

    def logpdf(self, x: ArrayLike) -> FloatOrArray:
        u = np.asarray(x, dtype=float) / self.factor
        return _ret(np.asarray(self.base.logpdf(u)) - math.log(self.factor))

    def logcdf(self, x: ArrayLike) -> FloatOrArray:
        return self.base.logcdf(np.asarray(x, dtype=float) / self.factor)

    def logsf(self, x: ArrayLike) -> FloatOrArray:
        return self.base.logsf(np.asarray(x, dtype=float) / self.factor)

    def ppf(self, p: ArrayLike) -> FloatOrArray:
        return _ret(self.factor * np.asarray(self.base.ppf(p), dtype=float))

    def sample(self, n: int, rng: np.random.Generator) -> NDArray[np.float64]:
        return self.factor * self.base.sample(n, rng)

    @property
    def mean(self) -> float:
        return self.factor * self.base.mean

    @property
    def std(self) -> float:
        return self.factor * self.base.std

    def breakpoints(self) -> NDArray[np.float64]:
        return self.factor * np.asarray(self.base.breakpoints(), dtype=float)

    def _bracket(self) -> tuple[float, float]:
        lo, hi = self.base._bracket()
        return self.factor * lo, self.factor * hi

    def expect(self, func: Any) -> float | None:
        return self.base.expect(lambda u: func(self.factor * np.asarray(u)))

    def __repr__(self) -> str:
        return f"Scaled({self.base!r}, factor={self.factor!r})"


@runtime_checkable
class PointPredictor(Protocol):
    """Anything with a point prediction ``predict(X)`` (a scikit-learn regressor)."""

    def predict(self, X: ArrayLike) -> Any:
        """Point prediction per row of ``X``."""


@runtime_checkable
class PredictiveModel(Protocol):
    """A model with a predictive normal per input row (every surrogate estimator)."""

    def predictive_mean_std(self, X: ArrayLike
                            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(mean, std)`` of the prediction per row of ``X``."""


@runtime_checkable
class SpeedSurrogate(PredictiveModel, Protocol):
    """A :class:`PredictiveModel` of the flutter speed: point prediction and population.

    Met by every flutter-speed estimator of :mod:`flutterrisk.surrogates`
    (``FlutterGPRegressor``, ``LinearFlutterRegressor``, ``HumpCrossingRegressor``,
    ``MinOfExpertsGP``, ``MixtureOfExpertsGP``).
    """

    def predict(self, X: ArrayLike, return_std: bool = False) -> Any:
        """Point prediction per row (with ``return_std``: ``(prediction, std)``)."""

    def predictive_distribution(self, X: ArrayLike, scale: float = 1.0
                                ) -> FlutterSpeedDistribution:
        """Distribution of ``V_f / scale`` over the population of the rows of ``X``."""


def predictive_mean_std(model: Any, X: ArrayLike
                        ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Predictive mean and standard deviation per row of any predictive model.

    Parameters
    ----------
    model : PredictiveModel or scikit-learn regressor
        A :class:`PredictiveModel` (``predictive_mean_std``), or an estimator whose
        ``predict(X, return_std=True)`` returns ``(mean, std)`` (e.g.
        ``sklearn.gaussian_process.GaussianProcessRegressor``).
    X : array_like
        Inputs, one row per prediction.

    Returns
    -------
    mean, std : ndarray
        Float arrays, in the model's output unit.

    Raises
    ------
    InputError
        A model with neither method.
    TypeError
        A ``predict`` that takes no ``return_std`` (a point predictor only).
    """
    if isinstance(model, PredictiveModel):
        mean, std = model.predictive_mean_std(X)
    elif isinstance(model, PointPredictor):
        mean, std = model.predict(X, return_std=True)  # type: ignore[call-arg]
    else:
        raise InputError(
            "predictor must provide predictive_mean_std(features) or "
            "predict(features, return_std=True)"
        )
    return np.asarray(mean, dtype=float), np.asarray(std, dtype=float)


def from_predictive(predictor: Any, features: ArrayLike) -> NormalMixture:
    """Flutter-speed distribution from a probabilistic surrogate's predictions.

    The population is the set of input ``features`` (e.g. Monte Carlo structural
    samples); each gets a predictive normal ``N(mean_i, std_i**2)`` and the result
    is their equally weighted mixture.

    Parameters
    ----------
    predictor : PredictiveModel or scikit-learn regressor
        Anything :func:`predictive_mean_std` accepts.
    features : array_like
        Inputs, one row per population member.

    Returns
    -------
    NormalMixture
        The equally weighted mixture of the members' predictive normals.
    """
    mean, std = predictive_mean_std(predictor, features)
    mean = finite_array("predictive mean", np.ravel(mean))
    std = finite_array("predictive std", np.ravel(std))
    # A surrogate may return exactly 0 std at training points: floor it.
    std = np.maximum(std, 1e-9 * np.maximum(np.abs(mean), 1.0))
    return NormalMixture(mean, std)
