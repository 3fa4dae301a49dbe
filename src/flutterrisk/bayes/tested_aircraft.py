"""The tested aircraft of the tested fleet through the surrogate inside the fleet model.

:func:`tested_aircraft_posterior` runs :func:`~flutterrisk.bayes.surrogate_model.
build_surrogate_fleet_model` on the tested fleet twice: with its flight tests only, and
with the flight tests plus a ground-vibration test (GVT) of one aircraft (its natural
frequencies observed through GP surrogates of the run store's ``natural_frequencies``,
:mod:`flutterrisk.surrogates.frequency`). Each tested aircraft's structural features are
latent (prior ``N(m0, L L^T)``, the run store's feature distribution); its flutter speed
``V`` [deck units] has the flutter surrogate's predictive density given them; the fleet's
systemic ratio ``Y`` scales it, ``X = Y V / v_ref`` (units of the certification margin
``m V_D``, as the flight tests are), ``v_ref`` the mean of the surrogate's prior
predictive population, so that ``E[X | Y] = Y`` as in METHOD.md sec. 4 and the job's
fleet stage (``Y`` is the fleet stage's design-case ``Y``, same prior).

What the two runs show: a flight test measures ``X = Y V / v_ref``; the systemic ``Y``
(prior COV about 10 %) and the aircraft's own ``V`` (about 3 %) enter only as their
product, so the flight test mostly informs ``Y``. The GVT constrains the structural
features, hence ``V``, and through the product also ``Y``.

Reported per run (:class:`TestedAircraftFit`): the posterior of the GVT aircraft's ``V``
(median and equal-tailed interval), ``Y``, the NUTS diagnostics, and the tested fleet's
posterior POF (an untested aircraft of that fleet: the population's POF at the draw's
``Y``) as :func:`~flutterrisk.bayes.posterior_pof.expectation_stats` of terms
Rao-Blackwellised over ``Y``: each draw's term is ``E[P(Y) | V_d]``, ``P(Y)`` integrated
against the full conditional of ``Y`` given the draw's tested-aircraft speeds (1-D, closed
form up to a constant: the prior of ``Y`` times the flight-test likelihoods), on a fine
``Y`` grid. ``E[E[P | V]] = E[P]``.

The exact check (:attr:`TestedAircraftResult.exact`): without the GVT every tested
aircraft's ``V`` has the population density a priori (its features are prior draws), so
the posterior of ``(Y, V)`` is a 2-D quadrature: ``Y`` on a grid, ``V`` on the model's own
population grid (the same prior feature draws, ``population_seed``). It gives the
flight-test-only posterior of ``V`` and the exact posterior mean POF of the same model,
against which the NUTS run is compared in MCSE (the population is the model's finite set
of ``n_population`` prior draws in both).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import special

from flutterrisk.bayes.data import FleetData, FlightTest
from flutterrisk.bayes.diagnostics import Diagnostics
from flutterrisk.bayes.model import HierarchicalPriors
from flutterrisk.bayes.pof_expr import log_pof_aircraft_np
from flutterrisk.checks import positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.pof import DEFAULT_MARGIN

__all__ = ["TestedAircraftFit", "TestedAircraftResult", "frequency_tests",
           "tested_aircraft_posterior"]

AIRSPEEDS: dict[str, Gumbel] = {"flaps_retracted": FLAPS_RETRACTED,
                                "flaps_extended": FLAPS_EXTENDED}
#: points of the Y grids (Rao-Blackwellisation and the exact check), over the prior +-8 sd
N_Y_GRID = 1201
#: fresh prior feature draws of the importance-sampling check (flight tests only)
IS_DRAWS = 20_000


def _interval(v: NDArray[np.float64], ci: float) -> dict[str, float]:
    lo, med, hi = np.quantile(v, [(1 - ci) / 2, 0.5, (1 + ci) / 2])
    return {"mean": float(np.mean(v)), "sd": float(np.std(v, ddof=1)), "median": float(med),
            "ci_low": float(lo), "ci_high": float(hi), "width": float(hi - lo)}


def _weighted_quantiles(x: NDArray[np.float64], w: NDArray[np.float64], ci: float
                        ) -> dict[str, float]:
    """Mean, sd, median and interval of a discrete density ``w`` on sorted ``x``."""
    w = w / w.sum()
    cdf = np.cumsum(w) - 0.5 * w
    lo, med, hi = np.interp([(1 - ci) / 2, 0.5, (1 + ci) / 2], cdf, x)
    mean = float(np.sum(w * x))
    return {"mean": mean, "sd": float(math.sqrt(np.sum(w * (x - mean) ** 2))),
            "median": float(med), "ci_low": float(lo), "ci_high": float(hi),
            "width": float(hi - lo)}


def frequency_tests(gvt: Any, fleet: int, aircraft: int) -> list[Any]:
    """The GVT's frequencies as frequency-test observations of one aircraft slot.

    Parameters
    ----------
    gvt : GroundVibrationTest
        Anything with ``modes``, ``measured_hz`` and ``sd_hz`` of one length (e.g. a
        :class:`flutterrisk.virtual_tests.gvt.GroundVibrationTest`).
    fleet, aircraft : int
        The aircraft slot.

    Returns
    -------
    list of FrequencyTest
        One :class:`~flutterrisk.bayes.surrogate_model.FrequencyTest` per mode
        (quantity ``mode_<k>``, value and sd [Hz]).

    Raises
    ------
    InputError
        ``gvt`` lacks those fields or their lengths differ.
    """
    from flutterrisk.bayes.surrogate_model import FrequencyTest
    from flutterrisk.surrogates.frequency import quantity_name

    try:
        rows = list(zip(gvt.modes, gvt.measured_hz, gvt.sd_hz, strict=True))
    except (AttributeError, TypeError, ValueError) as exc:
        raise InputError(f"gvt must have modes, measured_hz and sd_hz of one length: {exc}"
                         ) from None
    return [FrequencyTest(int(fleet), int(aircraft), quantity_name(m), float(v), float(s))
            for m, v, s in rows]


@dataclass
class TestedAircraftFit:
    """One NUTS run of the surrogate fleet model on the tested fleet.

    Attributes
    ----------
    label : str
        ``"flight tests"`` or ``"flight tests + GVT"``.
    flutter_speed : dict
        Posterior of the GVT aircraft's ``V`` [deck units]: ``mean``, ``sd``, ``median``,
        ``ci_low``, ``ci_high``, ``width``.
    y : dict
        Posterior of the tested fleet's ``Y`` (same fields).
    p_mechanism : dict
        Posterior probability of each mechanism being the aircraft's critical one.
    pof : dict
        Per airspeed case: :func:`~flutterrisk.bayes.posterior_pof.expectation_stats` of
        the Y-Rao-Blackwellised terms (``mean``, ``mcse``, ``pareto_k``, ``reliable``,
        ``median``, ``ci_low``, ``ci_high`` of ``P(Y)``), ``draws_mean`` (the plain mean of
        the model's per-draw ``pof_*``) and ``method``.
    diagnostics : Diagnostics
        ArviZ r_hat, ESS, divergences (:func:`flutterrisk.bayes.diagnostics.diagnose`).
    seconds : float
        Build, compile and sampling time [s].
    draws : ndarray
        Posterior draws of ``V`` (not in :meth:`to_dict`; the figure's).
    """

    label: str
    flutter_speed: dict[str, float]
    y: dict[str, float]
    p_mechanism: dict[str, float]
    pof: dict[str, dict[str, Any]]
    diagnostics: Diagnostics
    seconds: float
    draws: NDArray[np.float64] = field(repr=False, default_factory=lambda: np.zeros(0))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (without the draws)."""
        d = self.diagnostics.to_dict()
        keep = ("max_rhat", "min_ess_bulk", "min_ess_tail", "divergences", "passed",
                "worst", "rhat_max", "ess_min", "chains", "draws", "step_methods")
        return {"label": self.label, "flutter_speed": self.flutter_speed, "y": self.y,
                "p_mechanism": self.p_mechanism, "pof": self.pof,
                "diagnostics": {k: d[k] for k in keep if k in d}, "seconds": self.seconds}


@dataclass
class TestedAircraftResult:
    """Prior, posteriors without and with the GVT, truth and the exact check.

    Attributes
    ----------
    aircraft : int
        The GVT aircraft's slot in the tested fleet.
    v_ref : float
        ``V`` normalising ``X`` (the population mean) [deck units].
    prior : dict
        The aircraft's prior of ``V`` (the surrogate's population): ``mean``, ``sd``,
        ``median``, ``ci_low``, ``ci_high``, ``width``, ``n_population``.
    fits : list of TestedAircraftFit
        Flight tests only; then flight tests + GVT (when a GVT is given).
    exact : dict
        Flight tests only, by 2-D quadrature: the posterior of ``V`` and ``Y`` and the
        posterior mean POF per airspeed case; beside them the NUTS run's distance in MCSE.
    truth : dict or None
        The GVT variant (:class:`~flutterrisk.virtual_tests.gvt.GroundVibrationTest`
        ``to_dict``) and ``inside`` (per fit: the truth inside the interval).
    ci : float
        Credible level.
    frequency_surrogates : dict or None
        Validation of the frequency surrogates (as given to the run).
    grid : tuple of ndarray
        ``(v, prior density, exact posterior density)`` on the population grid (not in
        :meth:`to_dict`; the figure's).
    """

    aircraft: int
    v_ref: float
    prior: dict[str, float]
    fits: list[TestedAircraftFit]
    exact: dict[str, Any]
    truth: dict[str, Any] | None
    ci: float
    frequency_surrogates: dict[str, Any] | None = None
    grid: tuple[NDArray[np.float64], ...] = field(repr=False, default=())

    @property
    def narrowing(self) -> float | None:
        """Width of the interval of ``V`` with the GVT over the width without it (the
        NUTS run without it, else the importance-sampling check, else the quadrature)."""
        by = {f.label: f.flutter_speed["width"] for f in self.fits}
        if "flight tests + GVT" not in by:
            return None
        ref = by.get("flight tests")
        if ref is None and self.exact:
            ref = (self.exact.get("flutter_speed_importance")
                   or self.exact["flutter_speed"])["width"]
        return None if ref is None else by["flight tests + GVT"] / ref

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {"aircraft": self.aircraft, "v_ref": self.v_ref, "ci": self.ci,
                "prior": self.prior, "fits": [f.to_dict() for f in self.fits],
                "exact_flight_tests_only": self.exact, "truth": self.truth,
                "narrowing": self.narrowing,
                "frequency_surrogates": self.frequency_surrogates}


# ----------------------------------------------------------------------------- numerics
def _y_grid(priors: HierarchicalPriors) -> NDArray[np.float64]:
    m, s = priors.y_mean, priors.y_std
    return np.linspace(max(m - 8 * s, 1e-3 * m), m + 8 * s, N_Y_GRID)


def _log_pop_pof(y: NDArray[np.float64], grid_v: NDArray[np.float64],
                 grid_lw: NDArray[np.float64], v_ref: float, g: Gumbel, margin: float
                 ) -> NDArray[np.float64]:
    """``ln P(Y)``: the population's POF at each ``Y`` (the model's own grid rule)."""
    out = np.empty(y.size)
    u = grid_v / v_ref
    for i in range(0, y.size, 64):
        blk = y[i:i + 64, None] * u[None, :]
        out[i:i + 64] = special.logsumexp(grid_lw[None, :] + log_pof_aircraft_np(blk, g,
                                                                                  margin),
                                          axis=1)
    return out


def _test_loglik(x: NDArray[np.float64], tests: Sequence[FlightTest], data: FleetData
                 ) -> NDArray[np.float64]:
    """Sum of one aircraft's flight-test log likelihoods at normalised speeds ``x``."""
    e = data.measurement_error
    ll = np.zeros_like(x)
    for t in tests:
        xf = x * data.design_factor(0, t.design)
        sd = e * np.abs(xf) + 1e-300
        if t.censored:
            ll += special.log_ndtr((xf - t.value) / sd)
        else:
            ll += -0.5 * ((t.value - xf) / sd) ** 2 - np.log(sd)
    return ll


def _y_log_prior(y: NDArray[np.float64], priors: HierarchicalPriors) -> NDArray[np.float64]:
    return -0.5 * ((y - priors.y_mean) / priors.y_std) ** 2


def _rb_terms(v_draws: Mapping[int, NDArray[np.float64]], by_aircraft: Mapping[int, list],
              data: FleetData, priors: HierarchicalPriors, v_ref: float,
              logP: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """``E[P(Y) | V_d]`` per draw (chain, draw): the full conditional of ``Y`` given the
    draw's tested-aircraft speeds (prior x flight tests), trapezoid on ``y``."""
    shape = next(iter(v_draws.values())).shape
    lp = np.broadcast_to(_y_log_prior(y, priors), (*shape, y.size)).copy()
    for a, tests in by_aircraft.items():
        x = y[None, None, :] * (v_draws[a][..., None] / v_ref)
        lp += _test_loglik(x, tests, data)
    lz = special.logsumexp(lp, axis=-1)
    return np.exp(special.logsumexp(lp + logP, axis=-1) - lz)


def _exact_flight_tests_only(by_aircraft: Mapping[int, list], data: FleetData,
                             priors: HierarchicalPriors, v_ref: float,
                             grid_v: NDArray[np.float64], grid_lw: NDArray[np.float64],
                             gvt_aircraft: int, y: NDArray[np.float64],
                             logP: Mapping[str, NDArray[np.float64]], ci: float
                             ) -> tuple[dict[str, Any], NDArray[np.float64]]:
    """Posterior of ``Y`` and of the GVT aircraft's ``V`` by quadrature (flight tests
    only: every tested aircraft's ``V`` from the population grid)."""
    lpy = _y_log_prior(y, priors)
    per: dict[int, NDArray[np.float64]] = {}
    for a, tests in by_aircraft.items():
        blk = np.empty((y.size, grid_v.size))
        for i in range(0, y.size, 64):
            x = y[i:i + 64, None] * (grid_v[None, :] / v_ref)
            blk[i:i + 64] = grid_lw[None, :] + _test_loglik(x, tests, data)
        per[a] = blk
        lpy = lpy + special.logsumexp(blk, axis=1)
    wy = np.exp(lpy - lpy.max())
    wy /= wy.sum()
    out: dict[str, Any] = {"y": _weighted_quantiles(y, wy, ci)}
    if gvt_aircraft in per:  # p(V | data) = sum_y p(y | data) p(V | y, tests)
        blk = per[gvt_aircraft]
        cond = np.exp(blk - special.logsumexp(blk, axis=1, keepdims=True))
        wv = wy @ cond
    else:  # an aircraft without flight tests keeps the population
        wv = np.exp(grid_lw - grid_lw.max())
    out["flutter_speed"] = _weighted_quantiles(grid_v, wv, ci)
    out["pof"] = {k: {"mean": float(np.exp(special.logsumexp(lp + np.log(wy + 1e-300)))),
                      "log_mean": float(special.logsumexp(lp + np.log(wy + 1e-300)))}
                  for k, lp in logP.items()}
    out["method"] = (f"2-D quadrature: Y on {y.size} points over the prior +-8 sd x V on the "
                     f"model's population grid ({grid_v.size} points)")
    dv = np.gradient(grid_v)
    return out, wv / (wv.sum() * dv.mean())


def _is_check(surrogate: Any, info: Mapping[str, Any], tests: Sequence[FlightTest],
              data: FleetData, priors: HierarchicalPriors, y: NDArray[np.float64],
              n: int, seed: int, ci: float) -> dict[str, Any]:
    """Flight tests only, one tested aircraft: the posterior of its ``V`` by importance
    sampling over ``n`` fresh prior feature draws (the continuous feature prior the model
    samples, not its finite population), each draw's ``V`` from the surrogate's predictive
    distribution, weighted by the flight-test likelihood integrated over ``Y``."""
    import warnings

    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, info["m0"].size))
    X = info["m0"] + u @ info["L"].T
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        v = np.asarray(surrogate.predictive_distribution(X).sample(n, rng), dtype=float)
    v = np.where(np.isfinite(v), v, 1e6 * info["v_ref"])  # NaN: no crossing at all
    lw = np.empty(n)
    lpy = _y_log_prior(y, priors)
    for i in range(0, n, 512):
        x = y[None, :] * (v[i:i + 512, None] / info["v_ref"])
        lw[i:i + 512] = special.logsumexp(lpy[None, :] + _test_loglik(x, tests, data), axis=1)
    w = np.exp(lw - lw.max())
    o = np.argsort(v)
    out = _weighted_quantiles(v[o], w[o], ci)
    out["ess"] = float(w.sum() ** 2 / np.sum(w**2))
    out["n"] = int(n)
    return out


# ----------------------------------------------------------------------------- the runs
def _one_run(label: str, surrogate: Any, data: FleetData, ftests: list[Any],
             freq_models: Mapping[str, Any], gvt_aircraft: int, priors: HierarchicalPriors,
             margin: float, n_population: int, population_seed: int, feature_prior: Any,
             feature_names: Sequence[str] | None, sample_kw: dict[str, Any],
             by_aircraft: Mapping[int, list], ci: float,
             logP_cache: dict[str, Any]) -> tuple[TestedAircraftFit, dict[str, Any]]:
    import warnings

    from flutterrisk.bayes.posterior_pof import expectation_stats
    from flutterrisk.bayes.surrogate_model import (
        build_surrogate_fleet_model,
        sample_surrogate_fleet_model,
    )

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = build_surrogate_fleet_model(
            surrogate, data, frequency_surrogates=freq_models, frequency_tests=ftests,
            feature_prior=feature_prior, feature_names=feature_names, priors=priors,
            margin=margin, n_population=n_population, population_seed=population_seed)
        post = sample_surrogate_fleet_model(model, **sample_kw)
    info = model._flutterrisk_surrogate
    p = post.idata.posterior
    names = list(p["tested"].values)
    fleet_name = str(p["fleet"].values[0])

    def slot(a: int) -> str:
        return str(names[info["slots"].index((0, a))])

    v_all = {a: np.asarray(p["flutter_speed"].sel(tested=slot(a)).values, dtype=float)
             for a in {s[1] for s in info["slots"]}}
    vd = v_all[gvt_aircraft]
    yd = np.asarray(p["y"].sel(fleet=fleet_name).values, dtype=float)
    pm = {}
    if "p_mechanism" in p:
        pmm = p["p_mechanism"].sel(tested=slot(gvt_aircraft)).mean(("chain", "draw"))
        pm = {str(k): float(pmm.sel(mechanism=k)) for k in pmm["mechanism"].values}
    if "y" not in logP_cache:
        y = _y_grid(priors)
        logP_cache["y"] = y
        logP_cache["info"] = info
        for k, g in AIRSPEEDS.items():
            logP_cache[k] = _log_pop_pof(y, info["grid_v"], info["grid_lw"],
                                         info["v_ref"], g, margin)
    y = logP_cache["y"]
    pof = {}
    for k in AIRSPEEDS:
        terms = _rb_terms(v_all, by_aircraft, data, priors, info["v_ref"], logP_cache[k], y)
        raw = np.asarray(p[f"pof_{k}"].sel(fleet=fleet_name).values, dtype=float)
        st = expectation_stats(terms, ci=ci, quantity=raw)
        pof[k] = {**st.to_dict(), "draws_mean": float(raw.mean()),
                  "method": "posterior draws, Rao-Blackwellised over X (population grid) "
                            "and over Y (full conditional given the tested aircraft's V)"}
    fit = TestedAircraftFit(label, _interval(vd.ravel(), ci), _interval(yd.ravel(), ci), pm,
                            pof, post.diagnostics, time.perf_counter() - t0, vd.ravel())
    return fit, info


def tested_aircraft_posterior(
    surrogate: Any,
    tests: Sequence[FlightTest],
    *,
    y_mean: float,
    y_std: float,
    aircraft: int = 0,
    gvt: Any = None,
    frequency_surrogates: Mapping[str, Any] | None = None,
    margin: float = DEFAULT_MARGIN,
    measurement_error: float = 0.01,
    feature_prior: Any = None,
    feature_names: Sequence[str] | None = None,
    n_population: int = 1000,
    population_seed: int = 0,
    draws: int = 500,
    tune: int = 500,
    chains: int = 2,
    cores: int = 1,
    seed: int = 0,
    target_accept: float = 0.9,
    ess_min: float = 400.0,
    ci: float = 0.90,
    frequency_summary: dict[str, Any] | None = None,
    sample_without_gvt: bool = True,
    say: Callable[[str], None] | None = None,
) -> TestedAircraftResult:
    """The tested fleet's posterior without and with the GVT of one aircraft.

    Parameters
    ----------
    surrogate : MinOfExpertsGP, MixtureOfExpertsGP or FlutterGPRegressor
        The fitted flutter-speed surrogate [deck units].
    tests : sequence of FlightTest
        Flight tests of the tested fleet (fleet 0), values in units of ``m V_D``.
    y_mean, y_std : float
        Prior of the fleet's systemic ratio ``Y`` (fixed hyperparameters).
    aircraft : int
        The slot of the aircraft whose ``V`` is reported (and that the GVT is of).
    gvt : GroundVibrationTest, optional
        The GVT (``modes``, ``measured_hz``, ``sd_hz``, ``flutter_speed``, ``to_dict``);
        without it only the flight-test run is made.
    frequency_surrogates : mapping, optional
        Quantity ``mode_<k>`` -> fitted FlutterGPRegressor [Hz] (needed with ``gvt``).
    margin : float
        ``m`` of [E10] (the certification margin the tests are in units of).
    measurement_error : float
        Relative flight-test error (sd).
    feature_prior : FeaturePrior, optional
        Prior of the structural features (default: the surrogate's training runs).
    feature_names : sequence of str, optional
        Labels of the features.
    n_population, population_seed : int
        The model's population of prior feature draws (``v_ref`` and the POF).
    draws, tune, chains, cores, seed, target_accept, ess_min
        NUTS settings (:func:`~flutterrisk.bayes.surrogate_model.
        sample_surrogate_fleet_model`); ``seed`` for the first run, ``seed + 1`` for the
        second.
    ci : float
        Credible level of the intervals.
    frequency_summary : dict, optional
        Validation of the frequency surrogates, copied into the result.
    sample_without_gvt : bool
        Also sample the flight-tests-only model with NUTS (the cross-check of its
        quadrature); False halves the cost: without the GVT the posterior of ``V`` is
        then the quadrature and the importance-sampling check alone.
    say : callable, optional
        Progress messages.

    Returns
    -------
    TestedAircraftResult
    """
    ci = float(ci)
    if not 0 < ci < 1:
        raise InputError(f"ci must be in (0, 1), got {ci!r}")
    positive("y_mean", y_mean)
    positive("y_std", y_std)
    margin = positive("margin", margin)
    aircraft = int(aircraft)
    tests = _checked_tests(tests, aircraft)
    n_air = max([t.aircraft for t in tests] + [aircraft]) + 1
    data = FleetData(1, n_air, tests, fleet_names=["tested"],
                     measurement_error=measurement_error)
    priors = HierarchicalPriors(y_mean=float(y_mean), y_std=float(y_std), learn=False)
    sample_kw = {"draws": positive_int("draws", draws), "tune": positive_int("tune", tune),
                 "chains": positive_int("chains", chains), "cores": positive_int("cores", cores),
                 "target_accept": target_accept, "ess_min": ess_min}
    by_aircraft: dict[int, list] = {}
    for t in tests:
        by_aircraft.setdefault(t.aircraft, []).append(t)
    ftests = frequency_tests(gvt, 0, aircraft) if gvt is not None else []
    freq = dict(frequency_surrogates or {})
    if ftests and not freq:
        raise InputError("a GVT needs frequency_surrogates (GPs of the store's natural "
                         "frequencies)")
    if not tests and not ftests:
        raise InputError("no flight test and no GVT: nothing observed of the tested fleet")
    common = dict(surrogate=surrogate, data=data, gvt_aircraft=aircraft, priors=priors,
                  margin=margin, n_population=n_population, population_seed=population_seed,
                  feature_prior=feature_prior, feature_names=feature_names,
                  by_aircraft=by_aircraft, ci=ci)
    cache: dict[str, Any] = {}
    fits = []
    info: dict[str, Any] = {}
    if tests and (sample_without_gvt or not ftests):
        if say:
            say("  surrogate fleet model, flight tests only (NUTS)")
        fit, info = _one_run("flight tests", ftests=[], freq_models={},
                             sample_kw={**sample_kw, "seed": int(seed)},
                             logP_cache=cache, **common)  # type: ignore[arg-type]
        fits.append(fit)
    if ftests:
        if say:
            say("  surrogate fleet model, flight tests + GVT (NUTS)")
        fit, info = _one_run("flight tests + GVT", ftests=ftests, freq_models=freq,
                             sample_kw={**sample_kw, "seed": int(seed) + 1},
                             logP_cache=cache, **common)  # type: ignore[arg-type]
        fits.append(fit)
    v_ref = float(info["v_ref"])
    grid_v, grid_lw = info["grid_v"], info["grid_lw"]
    prior = {**_weighted_quantiles(grid_v, np.exp(grid_lw - grid_lw.max()), ci),
             "n_population": int(n_population)}
    dv = float(np.mean(np.gradient(grid_v)))
    prior_density = np.exp(grid_lw - special.logsumexp(grid_lw)) / dv
    exact: dict[str, Any] = {}
    post_density = np.zeros_like(grid_v)
    if tests:
        logP = {k: cache[k] for k in AIRSPEEDS}
        exact, post_density = _exact_flight_tests_only(by_aircraft, data, priors, v_ref,
                                                       grid_v, grid_lw, aircraft,
                                                       cache["y"], logP, ci)
        if fits[0].label == "flight tests":
            _add_nuts_comparison(exact, fits[0])
        exact["population_note"] = (
            f"exact for the model's population of {n_population} prior feature draws "
            "(its V grid); the tested aircraft itself has the continuous feature prior, "
            "so the two differ by the population's sampling error")
        if set(by_aircraft) == {aircraft}:  # one tested aircraft: the continuous prior
            exact["flutter_speed_importance"] = _is_check(
                surrogate, info, by_aircraft[aircraft], data, priors, cache["y"],
                IS_DRAWS, int(population_seed) + 1, ci)
    truth = None if gvt is None else _gvt_truth(gvt, fits, prior)
    return TestedAircraftResult(aircraft, v_ref, prior, fits, exact, truth, ci,
                                frequency_summary,
                                (grid_v, prior_density, post_density))


def _checked_tests(tests: Sequence[FlightTest], aircraft: int) -> list[FlightTest]:
    """The flight tests as a list, checked: all of fleet 0, and ``aircraft`` (>= 0) one
    of the flight-tested aircraft when there are tests."""
    if aircraft < 0:
        raise InputError(f"aircraft must be an integer >= 0, got {aircraft}")
    tests = list(tests)
    if not all(isinstance(t, FlightTest) and t.fleet == 0 for t in tests):
        raise InputError("tests must be FlightTest objects of fleet 0 (the tested fleet)")
    if tests and aircraft not in {t.aircraft for t in tests}:
        raise InputError(f"aircraft {aircraft} has no flight test: the tested aircraft is "
                         f"one of the flight-tested ones "
                         f"({sorted({t.aircraft for t in tests})})")
    return tests


def _add_nuts_comparison(exact: dict[str, Any], f0: TestedAircraftFit) -> None:
    """Put the flight-tests-only NUTS run's POF (with its z-score against the exact
    value in MCSE units), flutter-speed and ``Y`` medians beside the exact ones."""
    for k in AIRSPEEDS:
        st = f0.pof[k]
        ex = exact["pof"][k]["mean"]
        exact["pof"][k]["nuts_mean"] = st["mean"]
        exact["pof"][k]["nuts_mcse"] = st["mcse"]
        exact["pof"][k]["z_mcse"] = ((st["mean"] - ex) / st["mcse"]
                                     if st["mcse"] > 0 else None)
    exact["flutter_speed"]["nuts_median"] = f0.flutter_speed["median"]
    exact["y"]["nuts_median"] = f0.y["median"]


def _gvt_truth(gvt: Any, fits: list[TestedAircraftFit],
               prior: dict[str, Any]) -> dict[str, Any]:
    """The GVT aircraft's true flutter speed and whether each run's (and the prior's)
    credible interval holds it."""
    vt = float(gvt.flutter_speed)
    return {**gvt.to_dict(),
            "inside": {f.label: bool(f.flutter_speed["ci_low"] <= vt
                                     <= f.flutter_speed["ci_high"]) for f in fits},
            "prior_inside": bool(prior["ci_low"] <= vt <= prior["ci_high"])}
