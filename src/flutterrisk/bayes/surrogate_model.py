"""A trained flutter surrogate inside the hierarchical fleet model (PyMC, NUTS only).

:func:`build_surrogate_fleet_model` joins a trained surrogate of the flutter speed
(:class:`~flutterrisk.surrogates.FlutterGPRegressor`,
:class:`~flutterrisk.surrogates.MinOfExpertsGP` or
:class:`~flutterrisk.surrogates.MixtureOfExpertsGP`) and, optionally, GP surrogates of
other measurable quantities (ground-vibration-test natural frequencies, the flight-test
flutter frequency; e.g. GPs fitted on a run store's ``natural_frequencies``) to the
hierarchical fleet model of :mod:`flutterrisk.bayes.model` (fleet ``Y``, aircraft
``X``). For fleets ``j``, tested aircraft ``i`` (every aircraft slot that has a flight
test or a frequency test) and the fleet's designs::

    Y_j      ~ Normal(mu_Y, sigma_Y) truncated to Y > 0   (hyperpriors as the fleet model)
    x_i      = m0 + L u_i,  u_i ~ N(0, I_d)               (structural features, prior
                                                           mean m0, covariance L L^T)
    V_i | x_i ~ the surrogate's predictive distribution   [deck units]
    X_i      = Y_j V_i / v_ref                            (normalised flutter speed)
    measured flight test on design d:  X_m ~ Normal(F_d X_i, (e F_d X_i)^2)
    "no flutter up to V" on design d:  ln P(X_m > V), censored (pm.Censored)
    frequency test of quantity q:      f_m ~ Normal(mu_q(x_i), s_q(x_i)^2 + sd_m^2)
    fleet record of Y_j:               r ~ Normal(Y_j, sd_r^2)

``v_ref`` is the design flutter speed (``V_DFS`` in deck units), by default the mean of
the surrogate's prior predictive population, so that ``E[X | Y] = Y`` as in METHOD.md
sec. 4; the aircraft-to-aircraft scatter ``COV_X`` of the fleet model is here the
scatter of the structural features propagated through the surrogate.

**Reduced features, exactly.** Every surrogate GP ``g`` reads the features through an
affine map ``t_g = x A_g + b_g`` (its scaling and learned reduction,
:func:`~flutterrisk.surrogates.pytensor_gp.gp_input_map`), and a mixture's classifier
through one linear logit map. With ``x = m0 + u^T L^T``, every surrogate depends on
``u`` only through its projection on the span of the columns ``L^T A_g``; with ``Q`` an
orthonormal basis of that span (rank ``r <= d``), ``s = Q^T u ~ N(0, I_r)`` are the
*reduced structural features*, the free variables of each tested aircraft (dims
``tested, feature_reduced``). The orthogonal rest of ``u`` enters no likelihood and
keeps its prior, so the reduction loses nothing; ``features`` (tested, feature) is the
posterior of ``E[x | s] = m0 + L Q s``.

**The min of experts, smooth.** The latent true flutter speed ``V_i`` of a tested
aircraft has the surrogate's exact predictive density given its features, with the
critical mechanism marginalised (summed out), a smooth, differentiable expression
(no soft-min, no temperature): for the min of independent experts
``V_k ~ N(mu_k, s_k^2)``::

    ln f(v) = logsumexp_k [ln phi_k(v) - ln sf_k(v)] + sum_k ln sf_k(v)
    ln sf(v) = sum_k ln Phi((mu_k - v) / s_k)

and for the mixture of experts ``f(v) = sum_k p_k(x) N(v; mu_k, s_k^2)`` with the
classifier's probabilities (default ``StandardScaler + LogisticRegression`` only: a
linear logit, exactly). ``V_i`` is sampled as ``v = m(s) + sd(s) v_std`` with ``m``,
``sd`` the moments of that density (Clark's for the min), so that ``v_std`` has unit
scale whatever the GP's predictive width; the Jacobian ``ln sd`` is included.
``p_mechanism`` (tested, mechanism) is the posterior probability that mechanism ``k``
is the critical one of the tested aircraft.

**POF of the untested aircraft** (``pof_flaps_retracted``, ``pof_flaps_extended``,
dims ``fleet``): ``E[P_F(F_last Y_j V / v_ref)]`` over the fleet's population,
``V`` from the surrogate's population predictive distribution over ``n_population``
prior feature draws (fixed at build time from ``population_seed``: common random
numbers, so the POF is a smooth function of ``Y_j``), integrated on a grid of speeds
(trapezoidal rule in log space, at least 2 points per smallest predictive standard
deviation, at most 20,000 points -- beyond, the narrowest members are widened to the
grid step, see ``_pop_grid`` --, weights renormalised to the grid's probability mass)
with [E10]'s stable
``ln P_F`` (:func:`~flutterrisk.bayes.pof_expr.log_pof_aircraft_pt`). The tested
aircraft's own POF is ``pof_tested_*`` (tested).

Sampling: NUTS only (:func:`sample_surrogate_fleet_model` assigns ``pm.NUTS`` to every
free variable and refuses anything else); ArviZ diagnostics (r_hat, ESS, divergences)
on the free variables and on the derived POF.

Known noise: with PyTensor 2.38 the compilation logs ``ERROR
(pytensor.graph.rewriting.basic) ... FusionOptimizer ... KeyError`` tracebacks. That is
PyTensor issue #2145 (the fusion planner orders a producer before its consumer; fixed
upstream by PR #2150): the rewrite is skipped for that subgraph, results are
unaffected (the log densities are checked term by term in the tests), only some
elementwise fusion is lost.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import linalg

from flutterrisk.bayes import _blas
from flutterrisk.bayes.data import FleetData
from flutterrisk.bayes.model import FleetPosterior, HierarchicalPriors, lognormal_params
from flutterrisk.bayes.pof_expr import log_pof_aircraft_pt
from flutterrisk.checks import finite_scalar, non_negative, positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.pof import DEFAULT_MARGIN

_blas.configure()

POF_VARS = ("pof_flaps_retracted", "pof_flaps_extended")
POF_TESTED_VARS = ("pof_tested_flaps_retracted", "pof_tested_flaps_extended")
#: variables checked by the diagnostics (free and derived)
DIAGNOSED_VARS = ("mu_y", "sigma_y", "y", "features_reduced", "v_std", "flutter_speed",
                  "y_certified", *POF_VARS, *POF_TESTED_VARS)
SAMPLER = "PyMC NUTS (pm.NUTS on every free variable), default start"
KINDS = ("gp", "min-of-experts", "mixture")


@dataclass(frozen=True)
class FrequencyTest:
    """A measured frequency of a tested aircraft (ground vibration test, or the flutter
    frequency of a flight test), predicted by a frequency surrogate.

    Parameters
    ----------
    fleet, aircraft : int
        Indices of the aircraft slot (as :class:`~flutterrisk.bayes.data.FlightTest`).
    quantity : str
        Key of the surrogate in ``frequency_surrogates`` (e.g. ``"mode_1"``).
    value : float
        Measured frequency [Hz].
    sd : float
        Measurement standard deviation [Hz] (> 0).
    """

    fleet: int
    aircraft: int
    quantity: str
    value: float
    sd: float


@dataclass(frozen=True)
class FeaturePrior:
    """Gaussian prior of a tested aircraft's structural features.

    Parameters
    ----------
    mean : array_like (n_features,)
        Prior mean [feature units].
    cov : array_like (n_features, n_features) or (n_features,)
        Covariance, or the standard deviations of independent features.
    """

    mean: ArrayLike
    cov: ArrayLike

    def arrays(self, d: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(m0, L)``, ``L`` lower Cholesky factor of the covariance."""
        m = np.asarray(self.mean, dtype=float).reshape(-1)
        c = np.asarray(self.cov, dtype=float)
        if m.shape != (d,) or not np.all(np.isfinite(m)):
            raise InputError(f"feature prior mean must be {d} finite values, got shape "
                             f"{m.shape}")
        if c.ndim == 1:
            if c.shape != (d,) or not np.all(np.isfinite(c)) or np.any(c <= 0):
                raise InputError(f"feature prior standard deviations must be {d} finite "
                                 "values > 0")
            return m, np.diag(c)
        if c.shape != (d, d) or not np.all(np.isfinite(c)):
            raise InputError(f"feature prior covariance must be ({d}, {d}) and finite, got "
                             f"shape {c.shape}")
        try:
            L = linalg.cholesky(0.5 * (c + c.T), lower=True)
        except linalg.LinAlgError as exc:
            raise InputError("feature prior covariance is not positive definite") from exc
        return m, L


def _kind(surrogate: Any) -> str:
    from flutterrisk.surrogates import FlutterGPRegressor, MinOfExpertsGP, MixtureOfExpertsGP
    from flutterrisk.surrogates.crossing import HumpCrossingRegressor
    from flutterrisk.surrogates.linear import LinearFlutterRegressor

    if isinstance(surrogate, FlutterGPRegressor):
        if not hasattr(surrogate, "gp_"):
            raise InputError("the flutter-speed surrogate is not fitted")
        return "gp"
    if isinstance(surrogate, MinOfExpertsGP | MixtureOfExpertsGP):
        if not hasattr(surrogate, "experts_"):
            raise InputError("the flutter-speed surrogate is not fitted")
        kind = "min-of-experts" if isinstance(surrogate, MinOfExpertsGP) else "mixture"
        ok = (FlutterGPRegressor,) if kind == "mixture" else (
            FlutterGPRegressor, LinearFlutterRegressor, HumpCrossingRegressor)
        bad = [type(e).__name__ for e in surrogate.experts_ if not isinstance(e, ok)
               or (isinstance(e, HumpCrossingRegressor)
                   and not isinstance(e.expert_, LinearFlutterRegressor))]
        if bad:
            raise InputError(f"the experts of a {kind} must be "
                             f"{' or '.join(c.__name__ for c in ok)} (hump experts on a "
                             f"LinearFlutterRegressor) to be expressed in PyTensor, got {bad}")
        return kind
    raise InputError(f"surrogate must be a fitted FlutterGPRegressor, MinOfExpertsGP or "
                     f"MixtureOfExpertsGP, got {type(surrogate).__name__}")


def _linear_logit(clf: Any, d: int, what: str
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
    """``(beta, beta0, classes)``: the logits ``x beta + beta0`` of a
    ``StandardScaler + LogisticRegression`` classifier (``what`` names it in errors)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler

    steps = clf.steps if isinstance(clf, Pipeline) else [("clf", clf)]
    scaler = [s for _, s in steps[:-1]]
    last = steps[-1][1]
    if (not isinstance(last, LogisticRegression)
            or any(not isinstance(s, StandardScaler) for s in scaler) or len(scaler) > 1):
        raise InputError(f"{what} inside PyMC needs the default classifier "
                         "(StandardScaler + LogisticRegression: a linear logit); got "
                         f"{clf!r}")
    mean = np.zeros(d)
    scale = np.ones(d)
    if scaler:
        sc = scaler[0]
        mean = np.zeros(d) if sc.mean_ is None else np.asarray(sc.mean_, dtype=float)
        scale = np.ones(d) if sc.scale_ is None else np.asarray(sc.scale_, dtype=float)
    coef = np.asarray(last.coef_, dtype=float)  # (1 or C, d)
    beta = (coef / scale).T  # (d, 1 or C)
    beta0 = np.asarray(last.intercept_, dtype=float) - (mean / scale) @ coef.T
    return beta, beta0, np.asarray(clf.classes_, dtype=np.int64)


def _classifier_map(model: Any, d: int) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                                 NDArray[np.int64]] | None:
    """``(beta, beta0, classes)``: logits ``x beta + beta0`` of a mixture's classifier."""
    clf = model.classifier_
    return None if clf is None else _linear_logit(clf, d, "a mixture of experts")


@dataclass
class _Linear:
    """``t = s M + c`` for one GP, in the reduced coordinates ``s``."""

    M: NDArray[np.float64]
    c: NDArray[np.float64]


def _reduced_basis(maps: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """Orthonormal basis (d, r) of the span of the columns of all ``L^T A_g``."""
    B = np.concatenate(maps, axis=1)
    U, S, _ = linalg.svd(B, full_matrices=False)
    r = int(np.sum(S > 1e-10 * S[0])) if S.size and S[0] > 0 else 0
    if r == 0:
        raise InputError("the surrogates do not depend on the features (zero input map)")
    return np.asarray(U[:, :r], dtype=float)


def _normal_logpdf(v: Any, mu: Any, sd: Any) -> Any:
    import pytensor.tensor as pt

    z = (v - mu) / sd
    return -0.5 * z * z - pt.log(sd) - 0.5 * math.log(2 * math.pi)


def _min_logpdf_logsf(v: Any, mu: Any, sd: Any) -> tuple[Any, Any]:
    """``ln f`` and ``ln sf`` of ``min_k N(mu_k, sd_k^2)`` at ``v``; arrays (n, K)."""
    import pytensor.tensor as pt
    from pymc.distributions.dist_math import normal_lccdf

    vv = v[:, None]
    lsf_k = normal_lccdf(mu, sd, vv)
    lsf = pt.sum(lsf_k, axis=1)
    lpdf = pt.logsumexp(_normal_logpdf(vv, mu, sd) - lsf_k, axis=1) + lsf
    return lpdf, lsf


def _mix_logpdf_logsf(v: Any, mu: Any, sd: Any, logw: Any) -> tuple[Any, Any]:
    import pytensor.tensor as pt
    from pymc.distributions.dist_math import normal_lccdf

    vv = v[:, None]
    lpdf = pt.logsumexp(logw + _normal_logpdf(vv, mu, sd), axis=1)
    lsf = pt.logsumexp(logw + normal_lccdf(mu, sd, vv), axis=1)
    return lpdf, lsf


def _clark_pt(mu: Any, sd: Any, K: int) -> tuple[Any, Any]:
    """Clark's moments of the min, PyTensor (as :func:`surrogates.clark_min_moments`)."""
    import pytensor.tensor as pt

    mean, var = mu[:, 0], sd[:, 0] ** 2
    for k in range(1, K):
        ma, mb = -mean, -mu[:, k]
        va, vb = var, sd[:, k] ** 2
        th = pt.sqrt(va + vb)
        a = (ma - mb) / th
        P = 0.5 * pt.erfc(-a / math.sqrt(2.0))
        p = pt.exp(-0.5 * a * a) / math.sqrt(2 * math.pi)
        e1 = ma * P + mb * (1 - P) + th * p
        e2 = (ma * ma + va) * P + (mb * mb + vb) * (1 - P) + (ma + mb) * th * p
        mean = -e1
        var = pt.maximum(e2 - e1 * e1, 1e-12 * (va + vb))
    return mean, pt.sqrt(var)


@dataclass(frozen=True)
class _ExpertLatent:
    """One expert's Gaussian at the mapped inputs (PyTensor graphs).

    ``mu``, ``sd``: on its hump latent (a hump expert) or on the speed [deck units];
    ``lpi``: ``ln pi`` of a hurdle expert's crossing probability (None: no hurdle).
    """

    mu: Any
    sd: Any
    lpi: Any = None


@dataclass(frozen=True)
class _SpeedExpr:
    """The critical speed at ``s`` (PyTensor graphs): the experts' ``mu`` and ``sd``
    (n, K), the moments ``mean`` and ``std`` the sampler is scaled by, ``logpdf_logsf``
    (``v -> (ln f(v), ln sf(v))``) and, for linear / hump / hurdle experts,
    ``per_expert`` (``v -> (ln f_k(v), ln sf_k(v))``, (n, K) each; None otherwise)."""

    mu: Any
    sd: Any
    mean: Any
    std: Any
    logpdf_logsf: Callable[[Any], tuple[Any, Any]]
    per_expert: Callable[[Any], tuple[Any, Any]] | None = None


class _ExpertExpr:
    """One expert of a min of experts as PyTensor functions of its inputs.

    ``form``: ``"gp"`` (a :class:`FlutterGPRegressor` of the speed), ``"linear"``
    (a :class:`LinearFlutterRegressor` of the speed), ``"hump"`` (a
    :class:`HumpCrossingRegressor`'s linear latent ``w = -(p - V)^2``) or ``"hurdle"``
    (its linear speed model times ``pi(x)``, the logistic probability of a crossing).
    Densities as :class:`~flutterrisk.surrogates.predictive.PopulationMinOfNormals`::

        hump:    ln f(v) = ln phi((g - mu) / s) - ln s + ln(2 (p - v)),  g = -(p - v)^2
                 ln sf(v) = ln Phi((mu - g) / s)      (P(w > g): includes no crossing)
        hurdle:  ln f(v) = ln pi + ln N(v; mu, s^2),  ln sf(v) = ln(1 - pi Phi((v - mu)/s))

    Above the peak (``v >= p``) the hump's density is ``~0`` (``p - v`` is floored at
    1e-300, which keeps the expression and its gradient finite).
    """

    def __init__(self, est: Any, d: int) -> None:
        from flutterrisk.surrogates import FlutterGPRegressor
        from flutterrisk.surrogates.linear import LinearFlutterRegressor

        self.est = est
        self.peak = math.inf
        self.logit: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        if isinstance(est, FlutterGPRegressor):
            self.form, self.base = "gp", est
        elif isinstance(est, LinearFlutterRegressor):
            self.form, self.base = "linear", est
        else:  # HumpCrossingRegressor on a LinearFlutterRegressor (checked by _kind)
            self.base = est.expert_
            if est.hurdle_:
                self.form = "hurdle"
                beta, beta0, cls = _linear_logit(est.classifier_, d, "a hurdle expert")
                if list(cls) != [0, 1]:
                    raise InputError(f"a hurdle classifier must be binary (classes 0, 1), "
                                     f"got classes {list(cls)}")
                self.logit = (beta, beta0)
            elif math.isfinite(est.peak_):
                self.form, self.peak = "hump", float(est.peak_)
            else:
                self.form = "linear"

    def input_maps(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """The affine maps ``x A + b`` the expert reads the features through."""
        from flutterrisk.surrogates.pytensor_gp import gp_input_map

        if self.form == "gp":
            return [gp_input_map(self.base)]
        A = np.diag(1.0 / self.base.x_scale_)
        out = [(A, -self.base.x_mean_ / self.base.x_scale_)]
        if self.logit is not None:
            out.append((self.logit[0], self.logit[1]))
        return out

    def latent(self, ts: list[Any]) -> _ExpertLatent:
        """Mean, sd (latent or speed) and ``ln pi`` at the mapped inputs ``ts``."""
        import pytensor.tensor as pt

        from flutterrisk.surrogates.pytensor_gp import gp_mean_var_reduced

        if self.form == "gp":
            mean, var = gp_mean_var_reduced(self.base, ts[0])
            return _ExpertLatent(mean, pt.sqrt(var))
        b = self.base
        mean = pt.dot(ts[0], b.coef_) + b.intercept_
        var = b.noise_var_ + pt.sum(pt.dot(ts[0], b.sigma_factor_) ** 2, axis=1)
        lpi = -pt.softplus(-ts[1][:, 0]) if self.logit is not None else None
        return _ExpertLatent(mean, pt.sqrt(var), lpi)

    def speed_moments(self, part: _ExpertLatent) -> tuple[Any, Any]:
        """Normal approximation of the expert's speed (for the sampler's scaling only)."""
        import pytensor.tensor as pt

        if self.form != "hump":
            return part.mu, part.sd
        r = pt.sqrt(pt.maximum(-part.mu, part.sd))
        return self.peak - r, part.sd / (2.0 * r)

    def logpdf_logsf(self, v: Any, part: _ExpertLatent) -> tuple[Any, Any]:
        import pytensor.tensor as pt
        from pymc.distributions.dist_math import normal_lccdf, normal_lcdf

        mu, sd = part.mu, part.sd
        if self.form == "hump":
            dv = pt.maximum(self.peak - v, 1e-300)
            g = -dv * dv
            return (_normal_logpdf(g, mu, sd) + pt.log(2.0 * dv), normal_lccdf(mu, sd, g))
        lpdf, lsf = _normal_logpdf(v, mu, sd), normal_lccdf(mu, sd, v)
        if part.lpi is None:
            return lpdf, lsf
        lpi = part.lpi
        return lpdf + lpi, pt.log1mexp(pt.minimum(lpi + normal_lcdf(mu, sd, v), 0.0))


def _feature_scaling(est: Any) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean and scale of the training features of an expert (the default prior)."""
    inner = getattr(est, "expert_", est)
    return np.asarray(inner.x_mean_, float), np.asarray(inner.x_scale_, float)


class _SurrogateExpr:
    """The surrogates of a model as functions of the reduced features ``s``."""

    def __init__(self, surrogate: Any, freq: Mapping[str, Any], prior: FeaturePrior | None,
                 feature_names: Sequence[str] | None) -> None:
        from flutterrisk.surrogates import FlutterGPRegressor
        from flutterrisk.surrogates.pytensor_gp import gp_input_map

        self.surrogate = surrogate
        self.kind = _kind(surrogate)
        self.experts: list[Any] = ([surrogate] if self.kind == "gp"
                                   else list(surrogate.experts_))
        self.classes = (["all"] if self.kind == "gp"
                        else [str(c) for c in surrogate.classes_])
        d = int(self.experts[0].n_features_in_)
        self.d = d
        for q, g in freq.items():
            if not isinstance(g, FlutterGPRegressor) or not hasattr(g, "gp_"):
                raise InputError(f"frequency surrogate {q!r} must be a fitted "
                                 "FlutterGPRegressor")
            if int(g.n_features_in_) != d:
                raise InputError(f"frequency surrogate {q!r} takes {g.n_features_in_} "
                                 f"features, the flutter-speed surrogate {d}: they must "
                                 "share the feature schema")
        self.freq = dict(freq)
        if feature_names is not None:
            names = [str(n) for n in feature_names]
            if len(names) != d:
                raise InputError(f"feature_names has {len(names)} names for {d} features")
        else:
            names = [f"x{i}" for i in range(d)]
        self.feature_names = names
        if prior is None:
            prior = FeaturePrior(*_feature_scaling(self.experts[0]))
        self.m0, self.L = prior.arrays(d)
        self.generic = any(not isinstance(e, FlutterGPRegressor) for e in self.experts)
        if self.generic:
            # linear / hump / hurdle experts: each reads one or two affine maps
            self.eexpr = [_ExpertExpr(e, d) for e in self.experts]
            emaps = [em.input_maps() for em in self.eexpr]
            self.n_maps = [len(m) for m in emaps]
            maps = [mp for m in emaps for mp in m] + [gp_input_map(g)
                                                     for g in self.freq.values()]
        else:
            maps = [gp_input_map(g) for g in [*self.experts, *self.freq.values()]]
        cols = [self.L.T @ A for A, _ in maps]
        self.clf = _classifier_map(surrogate, d) if self.kind == "mixture" else None
        if self.clf is not None:
            cols.append(self.L.T @ self.clf[0])
        self.Q = _reduced_basis(cols)
        self.r = self.Q.shape[1]
        QL = self.Q.T @ self.L.T  # (r, d): x = m0 + s QL
        self.QL = QL
        self.lin = [_Linear(QL @ A, self.m0 @ A + b) for A, b in maps]

    # ---------------------------------------------------------------- symbolic
    def _gp(self, g: Any, lin: _Linear, s: Any) -> tuple[Any, Any]:
        import pytensor.tensor as pt

        from flutterrisk.surrogates.pytensor_gp import gp_mean_var_reduced

        mean, var = gp_mean_var_reduced(g, pt.dot(s, lin.M) + lin.c)
        return mean, var

    def expert_moments(self, s: Any) -> tuple[Any, Any]:
        """Experts' predictive means and sds, (n, K) [deck units]."""
        import pytensor.tensor as pt

        out = [self._gp(g, lin, s) for g, lin in zip(self.experts, self.lin)]
        mu = pt.stack([o[0] for o in out], axis=1)
        sd = pt.stack([pt.sqrt(o[1]) for o in out], axis=1)
        return mu, sd

    def frequency(self, q: str, s: Any) -> tuple[Any, Any]:
        n_exp = sum(self.n_maps) if self.generic else len(self.experts)
        i = n_exp + list(self.freq).index(q)
        return self._gp(self.freq[q], self.lin[i], s)

    def _generic_parts(self, s: Any) -> list[_ExpertLatent]:
        import pytensor.tensor as pt

        out, j = [], 0
        for em, k in zip(self.eexpr, self.n_maps):
            ts = [pt.dot(s, self.lin[j + i].M) + self.lin[j + i].c for i in range(k)]
            out.append(em.latent(ts))
            j += k
        return out

    def _generic_speed(self, s: Any) -> _SpeedExpr:
        """Min of linear / hump / hurdle experts: exact density, Clark-scaled sampler."""
        import pytensor.tensor as pt

        parts = self._generic_parts(s)
        mom = [em.speed_moments(p) for em, p in zip(self.eexpr, parts)]
        mu = pt.stack([m for m, _ in mom], axis=1)
        sd = pt.stack([sv for _, sv in mom], axis=1)
        m, sdev = _clark_pt(mu, sd, len(self.experts))

        def per_expert(v: Any) -> tuple[Any, Any]:
            res = [em.logpdf_logsf(v, p) for em, p in zip(self.eexpr, parts)]
            return (pt.stack([r[0] for r in res], axis=1),
                    pt.stack([r[1] for r in res], axis=1))

        def fns(v: Any) -> tuple[Any, Any]:
            lpdf_k, lsf_k = per_expert(v)
            lsf = pt.sum(lsf_k, axis=1)
            return pt.logsumexp(lpdf_k - lsf_k, axis=1) + lsf, lsf

        return _SpeedExpr(mu, sd, m, sdev, fns, per_expert)

    def log_weights(self, s: Any) -> Any:
        """Mixture: log class probabilities (n, K)."""
        import pytensor.tensor as pt

        K = len(self.experts)
        model = self.surrogate
        if self.clf is None:
            out = np.full(K, -np.inf)
            out[int(model.single_class_)] = 0.0
            return pt.as_tensor_variable(out)[None, :] + pt.zeros((s.shape[0], 1))
        beta, beta0, cls = self.clf
        x = self.m0 + pt.dot(s, self.QL)
        z = pt.dot(x, beta) + beta0
        if beta.shape[1] == 1:  # binary logistic regression: p(classes[1]) = sigmoid(z)
            cols = {int(cls[1]): -pt.softplus(-z[:, 0]), int(cls[0]): -pt.softplus(z[:, 0])}
        else:
            lz = z - pt.logsumexp(z, axis=1, keepdims=True)
            cols = {int(c): lz[:, j] for j, c in enumerate(cls)}
        ninf = pt.full((s.shape[0],), -np.inf)
        return pt.stack([cols.get(k, ninf) for k in range(K)], axis=1)

    def speed(self, s: Any) -> _SpeedExpr:
        """Moments and the log density/survival functions of the critical speed at ``s``."""
        import pytensor.tensor as pt

        if self.generic:
            return self._generic_speed(s)
        mu, sd = self.expert_moments(s)
        K = len(self.experts)
        if self.kind == "gp":
            m, sdev = mu[:, 0], sd[:, 0]

            def fns(v: Any) -> tuple[Any, Any]:
                return _min_logpdf_logsf(v, mu, sd)
        elif self.kind == "min-of-experts":
            m, sdev = _clark_pt(mu, sd, K)

            def fns(v: Any) -> tuple[Any, Any]:
                return _min_logpdf_logsf(v, mu, sd)
        else:
            logw = self.log_weights(s)
            w = pt.exp(logw)
            m = pt.sum(w * mu, axis=1)
            sdev = pt.sqrt(pt.maximum(pt.sum(w * (sd * sd + mu * mu), axis=1) - m * m,
                                      1e-12 * pt.min(sd, axis=1) ** 2))

            def fns(v: Any) -> tuple[Any, Any]:
                return _mix_logpdf_logsf(v, mu, sd, logw)
        return _SpeedExpr(mu, sd, m, sdev, fns)

    def mechanism_proba(self, v: Any, s: Any, parts: _SpeedExpr) -> Any:
        """``P(mechanism k critical | V = v, s)``, (n, K)."""
        import pytensor.tensor as pt
        from pymc.distributions.dist_math import normal_lccdf

        if parts.per_expert is not None:
            lpdf_k, lsf_k = parts.per_expert(v)
            a = lpdf_k - lsf_k + pt.sum(lsf_k, axis=1, keepdims=True)
            return pt.exp(a - pt.logsumexp(a, axis=1, keepdims=True))
        mu, sd = parts.mu, parts.sd
        vv = v[:, None]
        lpdf = _normal_logpdf(vv, mu, sd)
        if self.kind == "mixture":
            a = self.log_weights(s) + lpdf
        else:
            lsf_k = normal_lccdf(mu, sd, vv)
            a = lpdf - lsf_k + pt.sum(lsf_k, axis=1, keepdims=True)
        return pt.exp(a - pt.logsumexp(a, axis=1, keepdims=True))

    # ---------------------------------------------------------------- numeric
    def population(self, n: int, seed: int) -> Any:
        """The prior predictive population distribution of ``V`` (deck units)."""
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((n, self.d))
        X = self.m0 + u @ self.L.T
        import warnings

        from flutterrisk.surrogates import OutOfDomainWarning

        with warnings.catch_warnings():
            # prior draws in the prior's tails may leave the training box: the population
            # is what the prior says, and the surrogate's domain check would warn per call
            warnings.simplefilter("ignore", OutOfDomainWarning)
            return self.surrogate.predictive_distribution(X), X


def _pop_grid(dist: Any, kind: str, max_points: int = 20_000
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Speed grid, log trapezoid weights ``ln(w_g f(v_g))`` normalised to mass 1, and the
    floor put on the members' standard deviations (0 if none was needed).

    The trapezoidal rule on a Gaussian of sd ``s`` with step ``h`` errs by about
    ``exp(-2 pi^2 s^2 / h^2)`` (Poisson summation): 2e-9 relative at ``h = s``, so two
    points per smallest member sd suffice. When that needs more than ``max_points``
    (a nearly exact surrogate: members far narrower than the population), the members'
    sds are floored at the step ``h = (hi - lo) / max_points`` (each member widened by
    at most ``h``, 1/20,000 of the population's range) instead of letting the grid
    miss narrow members.
    """
    from scipy import special

    from flutterrisk.reliability.distributions import NormalMixture
    from flutterrisk.surrogates.predictive import PopulationMinOfNormals

    if isinstance(dist, PopulationMinOfNormals) and not dist._plain:
        # hump latents / hurdles: the grid from the distribution's own bracket, at the
        # most points (the members' speed scales are not their latent sds)
        lo, hi = dist._bracket()
        v = np.linspace(lo, hi, max_points)
        w = np.full(max_points, (hi - lo) / (max_points - 1))
        w[[0, -1]] *= 0.5
        lw = np.log(w) + np.asarray(dist.logpdf(v), dtype=float)
        lw -= special.logsumexp(lw)
        return v, lw, 0.0
    mu, sd = dist.means, dist.stds
    lo = float(np.min(mu - 12 * sd))
    hi = (float(np.max(np.min(mu + 8 * sd, axis=1))) if kind == "min-of-experts"
          else float(np.max(mu + 8 * sd)))
    smin = float(np.min(sd))
    need = math.ceil(2 * (hi - lo) / smin)
    floor = 0.0
    if need > max_points:
        floor = 2 * (hi - lo) / max_points
        sd2 = np.maximum(sd, floor)
        dist = (PopulationMinOfNormals(mu, sd2, dist.weights) if kind == "min-of-experts"
                else NormalMixture(mu, sd2, dist.weights))
    n = int(np.clip(need, 2000, max_points))
    v = np.linspace(lo, hi, n)
    w = np.full(n, (hi - lo) / (n - 1))
    w[[0, -1]] *= 0.5
    lw = np.log(w) + np.asarray(dist.logpdf(v), dtype=float)
    lw -= special.logsumexp(lw)
    return v, lw, floor


def _tested_slots(data: FleetData, ftests: Sequence[FrequencyTest]) -> list[tuple[int, int]]:
    slots = {(int(t.fleet), int(t.aircraft)) for t in data.tests}
    slots |= {(int(t.fleet), int(t.aircraft)) for t in ftests}
    return sorted(slots)


def build_surrogate_fleet_model(
    surrogate: Any,
    data: FleetData,
    *,
    frequency_surrogates: Mapping[str, Any] | None = None,
    frequency_tests: Sequence[FrequencyTest] = (),
    feature_prior: FeaturePrior | None = None,
    feature_names: Sequence[str] | None = None,
    priors: HierarchicalPriors | None = None,
    v_ref: float | None = None,
    margin: float = DEFAULT_MARGIN,
    flaps_retracted: Gumbel = FLAPS_RETRACTED,
    flaps_extended: Gumbel = FLAPS_EXTENDED,
    n_population: int = 1000,
    population_seed: int = 0,
) -> Any:
    """Build the PyMC model of a trained surrogate inside the hierarchical fleet model.

    Parameters
    ----------
    surrogate : FlutterGPRegressor, MinOfExpertsGP or MixtureOfExpertsGP
        Fitted flutter-speed surrogate [deck units] (kernel ``C * RBF + White``).
    data : FleetData
        Fleets, aircraft slots, flight tests (values in units of ``V_DFS = v_ref``),
        fleet records, redesigns (as :func:`~flutterrisk.bayes.model.build_fleet_model`).
    frequency_surrogates : mapping str -> FlutterGPRegressor, optional
        GPs of measurable frequencies [Hz] on the same features.
    frequency_tests : sequence of FrequencyTest
        Measured frequencies of tested aircraft.
    feature_prior : FeaturePrior, optional
        Prior of the structural features; default: independent Normal with the
        training runs' mean and standard deviation (the surrogate's input scaling,
        i.e. the population the run store sampled).
    feature_names : sequence of str, optional
        Labels of the ``feature`` coordinate (e.g. the artifact card's).
    priors : HierarchicalPriors, optional
        Priors of ``Y`` (``y_mean``, ``y_std``, ``learn``, ``mu_sd``, ``log_sd``;
        ``cov_x`` is not used: the aircraft scatter comes from the feature prior).
    v_ref : float, optional
        Design flutter speed ``V_DFS`` [deck units] normalising the speeds; default the
        mean of the prior predictive population.
    margin, flaps_retracted, flaps_extended
        [E10] margin and airspeed cases, as the fleet model.
    n_population : int
        Prior feature draws of the untested aircraft's population (POF).
    population_seed : int
        Seed of those draws (reproducible).

    Returns
    -------
    pymc.Model
        Coords ``fleet``, ``aircraft``, ``tested``, ``feature``, ``feature_reduced``,
        ``mechanism``, ``measured_test``, ``censored_test``, ``record``,
        ``frequency_test``. Free ``y`` (fleet), ``features_reduced`` (tested,
        feature_reduced), ``v_std`` (tested), and ``mu_y``, ``sigma_y`` when learned;
        deterministics ``features`` (tested, feature), ``flutter_speed``, ``x``
        (tested), ``p_mechanism`` (tested, mechanism), ``y_certified`` and the POF
        (fleet), ``pof_tested_*`` (tested).
    """
    _blas.configure()
    import pymc as pm
    import pytensor.tensor as pt

    if not isinstance(data, FleetData):
        raise InputError(f"data must be a FleetData, got {type(data).__name__}")
    priors = priors or HierarchicalPriors()
    margin = positive("margin", margin)
    n_population = positive_int("n_population", n_population)
    freq = dict(frequency_surrogates or {})
    ftests = list(frequency_tests)
    for i, ft in enumerate(ftests):
        where = f"frequency_tests[{i}]"
        if not isinstance(ft, FrequencyTest):
            raise InputError(f"{where} must be a FrequencyTest, got {ft!r}")
        if ft.quantity not in freq:
            raise InputError(f"{where}.quantity={ft.quantity!r} has no frequency surrogate "
                             f"(have {sorted(freq)})")
        if not 0 <= int(ft.fleet) < data.n_fleets or not 0 <= int(ft.aircraft) < data.n_aircraft:
            raise InputError(f"{where}: aircraft slot ({ft.fleet}, {ft.aircraft}) outside the "
                             f"{data.n_fleets} fleets x {data.n_aircraft} aircraft")
        positive(f"{where}.value", finite_scalar(f"{where}.value", ft.value))
        positive(f"{where}.sd", ft.sd)
    expr = _SurrogateExpr(surrogate, freq, feature_prior, feature_names)
    dist, _ = expr.population(n_population, int(population_seed))
    if v_ref is None:
        v_ref = float(dist.mean)
        if not math.isfinite(v_ref):  # members that may not cross at all: the median
            v_ref = float(np.median(dist.member_medians()))
    v_ref = positive("v_ref", v_ref)
    grid_v, grid_lw, sd_floor = _pop_grid(dist, expr.kind)

    slots = _tested_slots(data, ftests)
    index = {s: i for i, s in enumerate(slots)}
    arr = data.arrays()
    e = data.measurement_error
    meas_t = np.array([index[(int(f), int(a))] for f, a in
                       zip(arr["meas_fleet"], arr["meas_aircraft"])], dtype=np.int64)
    cens_t = np.array([index[(int(f), int(a))] for f, a in
                       zip(arr["cens_fleet"], arr["cens_aircraft"])], dtype=np.int64)
    tested_fleet = np.array([f for f, _ in slots], dtype=np.int64)
    coords: dict[str, list[Any]] = {
        "fleet": list(data.fleet_names or []),
        "aircraft": list(range(data.n_aircraft)),
        "tested": [f"{data.fleet_names[f]}/{a}" for f, a in slots],  # type: ignore[index]
        "feature": expr.feature_names,
        "feature_reduced": list(range(expr.r)),
        "mechanism": expr.classes,
        "measured_test": list(range(arr["meas_value"].size)),
        "censored_test": list(range(arr["cens_value"].size)),
        "record": list(range(arr["rec_value"].size)),
        "frequency_test": list(range(len(ftests))),
    }
    final = arr["final_factor"]
    with pm.Model(coords=coords) as model:
        if priors.learn:
            m_mu, s_mu = lognormal_params(priors.y_mean, priors.mu_sd)
            mu_y = pm.LogNormal("mu_y", m_mu, s_mu)
            sigma_y = pm.LogNormal("sigma_y", math.log(priors.y_std), priors.log_sd)
        else:
            mu_y = pt.constant(priors.y_mean)
            sigma_y = pt.constant(priors.y_std)
        y = pm.TruncatedNormal("y", mu_y, sigma_y, lower=0.0, dims="fleet")
        yc = pm.Deterministic("y_certified", y * final, dims="fleet")
        # untested aircraft of the certified design: E over the population of P_F
        xg = yc[:, None] * (grid_v / v_ref)[None, :]
        for name, g in zip(POF_VARS, (flaps_retracted, flaps_extended)):
            lp = pt.logsumexp(grid_lw[None, :] + log_pof_aircraft_pt(xg, g, margin), axis=1)
            pm.Deterministic(name, pt.exp(lp), dims="fleet")
        n_t = len(slots)
        if n_t:
            s = pm.Normal("features_reduced", 0.0, 1.0, dims=("tested", "feature_reduced"))
            pm.Deterministic("features", expr.m0 + pt.dot(s, expr.QL),
                             dims=("tested", "feature"))
            parts = expr.speed(s)
            v_std = pm.Flat("v_std", dims="tested")
            v = pm.Deterministic("flutter_speed", parts.mean + parts.std * v_std,
                                 dims="tested")
            lpdf, _ = parts.logpdf_logsf(v)
            pm.Potential("flutter_speed_density", pt.sum(lpdf + pt.log(parts.std)))
            if len(expr.experts) > 1:
                pm.Deterministic("p_mechanism", expr.mechanism_proba(v, s, parts),
                                 dims=("tested", "mechanism"))
            x = pm.Deterministic("x", y[tested_fleet] * v / v_ref, dims="tested")
            for name, g in zip(POF_TESTED_VARS, (flaps_retracted, flaps_extended)):
                xt = x * final[tested_fleet]
                pm.Deterministic(name, pt.exp(log_pof_aircraft_pt(xt, g, margin)),
                                 dims="tested")
            xo = x[meas_t] * arr["meas_factor"]
            pm.Normal("measured", mu=xo, sigma=e * xo, observed=arr["meas_value"],
                      dims="measured_test")
            xcn = x[cens_t] * arr["cens_factor"]
            pm.Censored("no_flutter_up_to", pm.Normal.dist(mu=xcn, sigma=e * xcn),
                        lower=None, upper=arr["cens_value"], observed=arr["cens_value"],
                        dims="censored_test")
            if ftests:
                qs = [q for q in freq if any(ft.quantity == q for ft in ftests)]
                fms, fvs = zip(*(expr.frequency(q, s) for q in qs))
                fm_all = pt.stack(fms, axis=1)  # (tested, quantity)
                fv_all = pt.stack(fvs, axis=1)
                ti = np.array([index[(int(ft.fleet), int(ft.aircraft))] for ft in ftests],
                              dtype=np.int64)
                qi = np.array([qs.index(ft.quantity) for ft in ftests], dtype=np.int64)
                msd = np.array([ft.sd for ft in ftests], dtype=float)
                fmu = fm_all[ti, qi]
                fsd = pt.sqrt(fv_all[ti, qi] + msd**2)
                pm.Normal("frequency_measured", mu=fmu, sigma=fsd,
                          observed=np.array([ft.value for ft in ftests]),
                          dims="frequency_test")
        pm.Normal("fleet_record", mu=y[arr["rec_fleet"]], sigma=arr["rec_sd"],
                  observed=arr["rec_value"], dims="record")
    model._flutterrisk_surrogate = {  # what the posterior summaries need
        "v_ref": v_ref, "kind": expr.kind, "n_reduced": expr.r, "slots": slots,
        "population_mean": v_ref if not math.isfinite(float(dist.mean)) else float(dist.mean),
        "population_sd_floor": sd_floor, "Q": expr.Q,
        "m0": expr.m0, "L": expr.L,
        # the untested aircraft's population on its speed grid (for exact checks and
        # Rao-Blackwellisation outside the model: bayes.tested_aircraft)
        "grid_v": grid_v, "grid_lw": grid_lw, "margin": margin,
    }
    return model


def reduced_features(model: Any, features: ArrayLike) -> NDArray[np.float64]:
    """``s = Q^T L^-1 (x - m0)``: the reduced coordinates of feature rows ``x``.

    Parameters
    ----------
    model : pymc.Model
        A model of :func:`build_surrogate_fleet_model` (it carries ``m0``, ``L``, ``Q``).
    features : array_like, shape (n, n_features) or (n_features,)
        Feature rows.

    Returns
    -------
    ndarray, shape (n, n_reduced)
        The reduced coordinates.

    Raises
    ------
    InputError
        A model not built by :func:`build_surrogate_fleet_model`.
    """
    info = getattr(model, "_flutterrisk_surrogate", None)
    if info is None:
        raise InputError("model was not built by build_surrogate_fleet_model")
    x = np.atleast_2d(np.asarray(features, dtype=float))
    u = linalg.solve_triangular(info["L"], (x - info["m0"]).T, lower=True).T
    return np.asarray(u @ info["Q"], dtype=float)


@dataclass(frozen=True)
class TestedSummary:
    """One row of :meth:`SurrogatePosterior.tested_summary`: a tested aircraft's posterior.

    Each variable's entry holds ``mean``, ``sd``, ``median``, ``ci_low``, ``ci_high`` of
    its draws.

    Attributes
    ----------
    tested : str
        The aircraft's ``tested`` coordinate (``<fleet>/<slot>``).
    ci : float
        Level of the equal-tailed credible interval.
    flutter_speed : dict
        Its flutter speed ``V`` (deck velocity units).
    x : dict
        Its structural ratio ``X``.
    pof_tested_flaps_retracted, pof_tested_flaps_extended : dict
        Its own POF per airspeed case (dimensionless).
    p_mechanism : dict or None
        Posterior probability of each mechanism being its critical one (None: the
        model has no mechanisms, and not in :meth:`to_dict`).
    """

    tested: str
    ci: float
    flutter_speed: dict[str, float]
    x: dict[str, float]
    pof_tested_flaps_retracted: dict[str, float]
    pof_tested_flaps_extended: dict[str, float]
    p_mechanism: dict[str, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the former row, in this order; ``p_mechanism`` only
        when the model has it)."""
        out: dict[str, Any] = {
            "tested": self.tested, "ci": self.ci, "flutter_speed": self.flutter_speed,
            "x": self.x, "pof_tested_flaps_retracted": self.pof_tested_flaps_retracted,
            "pof_tested_flaps_extended": self.pof_tested_flaps_extended}
        if self.p_mechanism is not None:
            out["p_mechanism"] = self.p_mechanism
        return out


@dataclass
class SurrogatePosterior(FleetPosterior):
    """Posterior of :func:`build_surrogate_fleet_model`.

    ``fleet_summary`` as the fleet model's; tested aircraft by :meth:`tested_summary`.

    Attributes
    ----------
    idata : xarray.DataTree
        The inference data.
    diagnostics : Diagnostics
        The ArviZ diagnostics (:func:`flutterrisk.bayes.diagnostics.diagnose`), with the
        ``step_methods``.
    sampler : str
        The sampler that ran.
    seconds : float
        Wall time of the sampling and of the derived POFs [s].
    """

    def tested_summary(self, ci: float = 0.90) -> list[TestedSummary]:
        """Per tested aircraft: flutter speed, ``x``, own POF and mechanism probabilities
        (one :class:`TestedSummary` each)."""
        post = self.idata.posterior
        if "tested" not in post.coords:
            return []
        q = [(1 - ci) / 2, 0.5, (1 + ci) / 2]
        out = []
        for t in post["tested"].values:
            row: dict[str, Any] = {}
            for var in ("flutter_speed", "x", *POF_TESTED_VARS):
                v = np.asarray(post[var].sel(tested=t).values).ravel()
                lo, med, hi = np.quantile(v, q)
                row[var] = {"mean": float(v.mean()), "sd": float(v.std(ddof=1)),
                            "median": float(med), "ci_low": float(lo), "ci_high": float(hi)}
            if "p_mechanism" in post:
                pmech = post["p_mechanism"].sel(tested=t).mean(("chain", "draw"))
                row["p_mechanism"] = {str(k): float(pmech.sel(mechanism=k))
                                      for k in pmech["mechanism"].values}
            out.append(TestedSummary(tested=str(t), ci=ci, **row))
        return out

    def report(self) -> str:
        """The ArviZ diagnostics as text (free and derived variables, POF per variable)."""
        d = self.diagnostics
        w = d.worst
        lines = [
            f"{self.sampler}: {d.chains} chains x {d.draws} draws in "
            f"{self.seconds:.1f} s, steps {', '.join(d.step_methods or [])}",
            f"  max r_hat {d.max_rhat:.4f} ({w.get('rhat')}), min bulk ESS "
            f"{d.min_ess_bulk:.0f} ({w.get('ess_bulk')}), min tail ESS "
            f"{d.min_ess_tail:.0f} ({w.get('ess_tail')}), divergences {d.divergences}"
            f" -> {'passed' if d.passed else 'NOT passed'} (r_hat <= {d.rhat_max}, "
            f"ESS >= {d.ess_min:.0f})",
        ]
        for k, v in d.pof.items():
            lines.append(f"  {k}: r_hat {v['max_rhat']:.4f}, bulk ESS {v['min_ess_bulk']:.0f}"
                         f", MCSE/mean {v['max_rel_mcse']:.3g}")
        return "\n".join(lines)

    def to_netcdf(self, path: str | Path) -> Path:
        """Save the InferenceData with the diagnostics (JSON in the posterior's attrs)."""
        from flutterrisk.jsonio import to_jsonable

        self.idata.posterior.attrs["flutterrisk_diagnostics"] = json.dumps(
            to_jsonable(self.diagnostics.to_dict()))
        self.idata.posterior.attrs["flutterrisk_sampler"] = self.sampler
        return super().to_netcdf(path)


def sample_surrogate_fleet_model(
    model: Any,
    draws: int = 500,
    tune: int = 500,
    chains: int = 2,
    cores: int = 1,
    seed: int = 0,
    target_accept: float = 0.9,
    rhat_max: float = 1.01,
    ess_min: float = 400.0,
    progressbar: bool = False,
) -> SurrogatePosterior:
    """NUTS on every free variable (nothing gradient-free), then ArviZ diagnostics.

    Parameters
    ----------
    model : pymc.Model
        From :func:`build_surrogate_fleet_model`.
    draws, tune, chains, cores, seed, target_accept, rhat_max, ess_min, progressbar
        As :func:`~flutterrisk.bayes.model.sample_fleet_model`.

    Returns
    -------
    SurrogatePosterior
        The inference data with its diagnostics.

    Raises
    ------
    InputError
        A free variable is not continuous (NUTS cannot sample it).
    """
    import pymc as pm

    from flutterrisk.bayes.diagnostics import diagnose

    draws = positive_int("draws", draws)
    tune = int(non_negative("tune", tune))
    chains = positive_int("chains", chains)
    cores = positive_int("cores", cores)
    if not 0 < target_accept < 1:
        raise InputError(f"target_accept must be in (0, 1), got {target_accept}")
    discrete = [v.name for v in model.free_RVs if not str(v.dtype).startswith("float")]
    if discrete:
        raise InputError(f"free variables {discrete} are discrete: NUTS cannot sample them "
                         "and no gradient-free step is used")
    t0 = time.perf_counter()
    with model:
        step = pm.NUTS(vars=model.free_RVs, target_accept=target_accept)
        methods = step.methods if hasattr(step, "methods") else [step]
        if not all(isinstance(m, pm.NUTS) for m in methods):  # pragma: no cover
            raise InputError("only NUTS steps are allowed")
        idata = pm.sample(draws=draws, tune=tune, chains=chains, cores=cores,
                          random_seed=seed, step=step, progressbar=progressbar,
                          compute_convergence_checks=False)
    seconds = time.perf_counter() - t0
    names = [v for v in DIAGNOSED_VARS if v in idata.posterior]
    diag = diagnose(idata, var_names=names, rhat_max=rhat_max, ess_min=ess_min)
    diag.step_methods = sorted({type(m).__name__ for m in methods})
    return SurrogatePosterior(idata, diag, SAMPLER, seconds)


__all__ = ["DIAGNOSED_VARS", "KINDS", "POF_TESTED_VARS", "POF_VARS", "SAMPLER",
           "FeaturePrior", "FrequencyTest", "SurrogatePosterior", "TestedSummary",
           "build_surrogate_fleet_model", "reduced_features", "sample_surrogate_fleet_model"]
