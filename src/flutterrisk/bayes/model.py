"""Bayesian hierarchical fleet model (PyMC): systemic ``Y_j``, individual ``X_ij``.

METHOD.md sections 4-5, made Bayesian. For fleets ``j``, aircraft ``i`` and designs
``d`` of a fleet (redesign history, :class:`flutterrisk.bayes.data.Redesign`):

    mu_Y     ~ LogNormal, mean y_mean, sd mu_sd         (hyperprior; fixed = y_mean)
    sigma_Y  ~ LogNormal(ln y_std, log_sd)               (fixed = y_std)
    COV_X    ~ LogNormal(ln cov_x, log_sd)               (fixed = cov_x)
    Y_j      ~ Normal(mu_Y, sigma_Y) truncated to Y > 0            (design 0)
    X_ij     ~ Normal(Y_j, (COV_X Y_j)^2) truncated to X > 0       (design 0)
    design d of fleet j:    X_ij^(d) = F_jd X_ij,  F_jd = product of its redesign factors
    measured test on d:     X_m ~ Normal(X^(d), (e X^(d))^2),  e = 1 %
    "no flutter up to V":   right-censored at V: log-likelihood ln P(X_m > V)
    fleet record of Y_j:    r ~ Normal(Y_j, sd_r^2)

Why positive support (issue 12). The earlier model gave ``Y`` and ``X`` plain Normal
priors with the scale ``COV_X |Y|``. That density is unbounded on the ridge
``X, Y -> 0`` (``log N(x | y, c|y|) ~ -log|y|`` for every aircraft whose ``X`` is free,
and ``COV_X`` can grow to keep ``x = y (1 + COV_X x_raw)`` of a tested aircraft near its
measurement), and the ``|y|`` admits a mirrored copy at ``Y < 0``: from a jittered
default start a chain could fall onto that ridge and adapt a tiny step (r_hat 2-4,
hundreds of divergences). Here ``Y`` and ``X`` live on ``(0, inf)`` and PyMC samples
``ln Y``, ``ln X``: in those coordinates the scale ``COV_X Y`` is a shift, the
Jacobian cancels the ``-log y`` and the density is bounded (``Y -> 0`` costs the prior
``-(y_mean / y_std)^2 / 2 = -50`` per fleet). The truncation keeps METHOD.md's Normal
shapes, mean and COV exactly up to the Normal mass below 0 (``Phi(-10) = 8e-24`` for
``Y``, ``Phi(-1/0.06) < 1e-60`` for ``X``), so the grid check and the redesign Monte
Carlo keep the same model. The hyperprior of ``mu_Y`` (earlier Normal(0.9, 0.03)) is
a log-normal with the same mean and sd, for the same reason.

Coordinates of the sampler (issue 12, speed). The same densities are sampled in
standardised coordinates, free ``*_raw`` variables each of order 1, so PyMC's unit mass
matrix before its first adaptation window fits (with PyTensor's log maps the first 100
tuning draws ran 255 leapfrog steps each) and ``COV_X`` does not drag the aircraft
nobody measured: ``mu_Y, sigma_Y, COV_X = exp(m + s r)`` (``r ~ N(0, 1)``, exactly the
log-normal), ``ln Y = ln y_mean + 0.05 y_raw``, and per aircraft either centred
``ln X = ln(v / F) + e x_raw`` (a measured test ``v`` on design factor ``F``) or
non-centred ``X = Y (1 + COV_X z)``, ``z = softplus(x_raw + 1/COV_X) - 1/COV_X``
(:func:`_aircraft_ratios`). Each density carries the Jacobian of its map, so the
posterior of ``mu_y, sigma_y, cov_x, y, x`` is exactly that of the truncated-Normal
model above (tests/bayes/test_model.py checks the log density against the model written
with PyMC's own LogNormal/TruncatedNormal at random points, to rounding).

The variable names do not depend on the data: free ``mu_y_raw``, ``sigma_y_raw``,
``cov_x_raw`` (when learned), ``y_raw`` (fleet), ``x_raw`` (fleet, aircraft);
deterministics ``mu_y``, ``sigma_y``, ``cov_x``, ``y``, ``x``; observations ``measured``,
``no_flutter_up_to``, ``fleet_record`` (always present, possibly of length 0); data
containers (``pm.Data``) ``meas_*``, ``cens_*``, ``rec_*``, ``final_factor``, so a new
flight test updates the model through :func:`update_fleet_data` without rebuilding it.

With ``learn=False`` the three hyperparameters are the constants of METHOD.md
(``Y ~ N(0.9, 0.09)``, ``COV_X`` 4 % or 6 %); with ``learn=True`` they get the
hyperpriors above, centred on the same values, and fleet records / tests of
several fleets inform them.

Derived per fleet (``dims="fleet"``): ``y_certified = F_j,last Y_j`` (the systemic ratio of
the fleet's latest, certified design) and the posterior (predictive) POF of a new
aircraft of that design, flaps retracted [E7] and extended [E8],
``E_{X|Y, COV_X}[P_F(X)]`` from :mod:`flutterrisk.bayes.pof_expr` (PyTensor, stable log
forms). :func:`sample_fleet_model` does not trace those two per draw (PyMC evaluated them
in its main process for every tuning and kept draw, half the benchmark's CPU); it adds
them to the posterior from the stored draws of ``y_certified`` and ``cov_x`` with
:func:`fleet_pof_draws`, a numba twin of the same [E10] average (equal to 1e-12).

Samplers: PyMC's NUTS (``pm.sample``) or nutpie (``sampler="nutpie"``, when installed),
both from their default starts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, prange

from flutterrisk.bayes import _blas
from flutterrisk.bayes.data import FleetData
from flutterrisk.bayes.diagnostics import Diagnostics
from flutterrisk.bayes.pof_expr import LOG_WEIGHTS, T_NODES, log_fleet_pof_pt
from flutterrisk.checks import non_negative, positive, positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.pof import DEFAULT_MARGIN

__all__ = [
    "BACKENDS",
    "DATA_VARS",
    "POF_VARS",
    "SAMPLER",
    "SAMPLERS",
    "FleetPosterior",
    "FleetSummary",
    "HierarchicalPriors",
    "add_pof_draws",
    "build_fleet_model",
    "centre_measured",
    "fleet_pof_draws",
    "lognormal_params",
    "sample_fleet_model",
    "update_fleet_data",
]


# link PyTensor's C backend to SciPy's bundled OpenBLAS before pytensor is first
# imported (no effect if it already is; see flutterrisk.bayes._blas)
_blas.configure()

SAMPLERS = ("pymc", "nutpie")
#: PyTensor compile modes of PyMC's sampler
BACKENDS = {"c": "FAST_RUN", "numba": "NUMBA"}
SAMPLER = "PyMC NUTS (pm.sample), default start"
POF_VARS = ("pof_flaps_retracted", "pof_flaps_extended")
#: the ``pm.Data`` containers (name -> key of :meth:`FleetData.arrays`)
DATA_VARS = ("meas_fleet", "meas_aircraft", "meas_value", "meas_factor", "cens_fleet",
             "cens_aircraft", "cens_value", "cens_factor", "rec_fleet", "rec_value",
             "rec_sd", "final_factor")


def lognormal_params(mean: float, sd: float) -> tuple[float, float]:
    """``(mu, sigma)`` of the log-normal with the given mean and standard deviation.

    Parameters
    ----------
    mean, sd : float
        Mean (> 0) and standard deviation (>= 0) of the variable itself.

    Returns
    -------
    mu, sigma : float
        Mean and standard deviation of its logarithm.
    """
    s2 = math.log1p((sd / mean) ** 2)
    return math.log(mean) - 0.5 * s2, math.sqrt(s2)



@njit(cache=True)
def _pof_term(y: float, cov: float, t: float, w: float, margin: float, mu: float,
              beta: float) -> float:  # pragma: no cover - compiled by numba
    """``w P_F(y (1 + cov t))`` of [E10]."""
    s = (margin * y * (1.0 + cov * t) - mu) / beta
    return w * -math.expm1(-math.exp(-max(s, -700.0)))


@njit(parallel=True, cache=True)
def _fleet_pof_kernel(y: Any, cov: Any, t: Any, lw: Any, margin: float, mu: float,
                      beta: float) -> Any:  # pragma: no cover - compiled by numba
    """``exp(log_fleet_pof)`` of :mod:`flutterrisk.bayes.pof_expr` for flat arrays ``y``
    and ``cov`` (one value per posterior draw and fleet), parallel over them.

    The same trapezoid nodes ``t``, log-weights ``lw`` and [E10] terms
    ``f_k = w_k P_F(x_k)``. ``f_k`` is log-concave in ``t_k`` (the Gaussian weight times
    the survival function of a Gumbel, whose density is log-concave), hence unimodal:
    its peak is found by bisection on the node index and the sum taken outward from it,
    each side until a term is below 1e-20 of the peak; by log-concavity the terms
    beyond decay at least geometrically with ratio ``exp(-46 / 761)``, so the dropped
    tail is < 4e-19 of the sum (below the rounding of a double). When the peak term is
    below 1e-250 (POF near the underflow of a double), the full sum is taken in the log
    form of ``pof_expr`` (``logsumexp(lw_k + ln P_F(x_k))``).
    """
    n = y.size
    k = t.size
    out = np.empty(n)
    w = np.exp(lw)
    for i in prange(n):
        yi = y[i]
        ci = cov[i]
        lo = 0
        hi = k - 1
        while lo < hi:  # first index with f[j] >= f[j + 1]
            mid = (lo + hi) // 2
            if (_pof_term(yi, ci, t[mid], w[mid], margin, mu, beta)
                    < _pof_term(yi, ci, t[mid + 1], w[mid + 1], margin, mu, beta)):
                lo = mid + 1
            else:
                hi = mid
        peak = _pof_term(yi, ci, t[lo], w[lo], margin, mu, beta)
        if peak > 1e-250:
            cut = 1e-20 * peak
            acc = peak
            for j in range(lo + 1, k):
                f = _pof_term(yi, ci, t[j], w[j], margin, mu, beta)
                acc += f
                if f < cut:
                    break
            for j in range(lo - 1, -1, -1):
                f = _pof_term(yi, ci, t[j], w[j], margin, mu, beta)
                acc += f
                if f < cut:
                    break
            out[i] = acc
            continue
        terms = np.empty(k)
        top = -np.inf
        for j in range(k):
            s = (margin * yi * (1.0 + ci * t[j]) - mu) / beta
            u = math.exp(-max(s, -700.0))
            if s > 35.0:
                lpf = -s - 0.5 * u
            elif u < math.log(2.0):
                lpf = math.log(-math.expm1(-u))
            else:
                lpf = math.log1p(-math.exp(-u))
            terms[j] = lw[j] + lpf
            top = max(top, terms[j])
        if not np.isfinite(top):
            out[i] = math.exp(top)
            continue
        tot = 0.0
        for j in range(k):
            tot += math.exp(terms[j] - top)
        out[i] = math.exp(top + math.log(tot))
    return out


def fleet_pof_draws(y: Any, cov_x: Any, airspeed: Gumbel, margin: float) -> Any:
    """Posterior (predictive) POF ``E_{X|Y, COV_X}[P_F(X)]`` of each draw and fleet.

    The numba twin of :func:`flutterrisk.bayes.pof_expr.log_fleet_pof_pt` (same nodes and
    terms; equal to 1e-12 relative, tests/bayes/test_model.py), evaluated after sampling
    on the stored draws: about 10x cheaper than the PyTensor graph evaluated per draw
    while sampling (issue 12).

    Parameters
    ----------
    y : array, shape (..., fleet)
        Systemic ratio of the certified design, units of ``V_DFS``.
    cov_x : float or array, shape (...)
        Aircraft COV of each draw (scalar when fixed).
    airspeed : Gumbel
        Life-maximum airspeed case.
    margin : float
        ``m`` of [E10].

    Returns
    -------
    numpy.ndarray
        The POF, shape of ``y``.
    """
    yy = np.asarray(y, dtype=float)
    cc = np.broadcast_to(np.asarray(cov_x, dtype=float)[..., None], yy.shape)
    flat = _fleet_pof_kernel(np.ascontiguousarray(yy).ravel(),
                             np.ascontiguousarray(cc).ravel(), T_NODES, LOG_WEIGHTS,
                             float(margin), float(airspeed.mu), float(airspeed.beta))
    return flat.reshape(yy.shape)

@dataclass(frozen=True)
class HierarchicalPriors:
    """Priors of the hierarchical model.

    Parameters
    ----------
    y_mean, y_std : float
        Centre of the systemic-ratio prior (METHOD.md: 0.9, 0.09).
    cov_x : float
        Aircraft-to-aircraft COV (4 % metal, 6 % composite).
    learn : bool
        Hyperpriors on ``mu_Y``, ``sigma_Y``, ``COV_X`` (True) or fixed values (False).
    mu_sd : float
        Standard deviation of the hyperprior of ``mu_Y`` (log-normal, mean ``y_mean``).
    log_sd : float
        Log-space spread of the log-normal hyperpriors of ``sigma_Y`` and ``COV_X``.
    """

    y_mean: float = 0.9
    y_std: float = 0.09
    cov_x: float = 0.04
    learn: bool = True
    mu_sd: float = 0.03
    log_sd: float = 0.3

    def __post_init__(self) -> None:
        positive("y_mean", self.y_mean)
        positive("y_std", self.y_std)
        positive("cov_x", self.cov_x)
        positive("mu_sd", self.mu_sd)
        positive("log_sd", self.log_sd)


def _data_values(data: FleetData) -> dict[str, Any]:
    arr = data.arrays()
    return {k: arr[k] for k in DATA_VARS}


def _coords(data: FleetData, vals: dict[str, Any]) -> dict[str, list]:
    return {
        "measured_test": list(range(vals["meas_value"].size)),
        "censored_test": list(range(vals["cens_value"].size)),
        "record": list(range(vals["rec_value"].size)),
    }


def build_fleet_model(
    data: FleetData,
    priors: HierarchicalPriors | None = None,
    margin: float = DEFAULT_MARGIN,
    flaps_retracted: Gumbel = FLAPS_RETRACTED,
    flaps_extended: Gumbel = FLAPS_EXTENDED,
) -> Any:
    """Build the PyMC model (coords ``fleet``, ``aircraft`` and one per observation kind).

    Parameters
    ----------
    data : FleetData
        Fleets, aircraft slots, design histories, tests and fleet records.
    priors : HierarchicalPriors, optional
        Default: METHOD.md values with hyperpriors.
    margin : float
        ``m`` of [E10].
    flaps_retracted, flaps_extended : Gumbel
        Life-maximum airspeed cases [E7], [E8].

    Returns
    -------
    pymc.Model
        Free ``y`` (fleet), ``x`` (fleet, aircraft) and, when learned, ``mu_y``,
        ``sigma_y``, ``cov_x``; deterministics ``y_certified``, ``pof_flaps_retracted``
        and ``pof_flaps_extended`` (fleet). The names are the same for any data.
    """
    _blas.configure()
    import pymc as pm
    import pytensor.tensor as pt

    if not isinstance(data, FleetData):
        raise InputError(f"data must be a FleetData, got {type(data).__name__}")
    priors = priors or HierarchicalPriors()
    margin = positive("margin", margin)
    vals = _data_values(data)
    e = data.measurement_error
    coords: dict[str, list] = {
        "fleet": list(data.fleet_names or []),
        "aircraft": list(range(data.n_aircraft)),
        **_coords(data, vals),
    }
    with pm.Model(coords=coords) as model:
        d = {k: pm.Data(k, v, dims="fleet" if k == "final_factor" else _dim_of(k))
             for k, v in vals.items()}
        if priors.learn:
            m_mu, s_mu = lognormal_params(priors.y_mean, priors.mu_sd)
            mu_y = _lognormal_std("mu_y", m_mu, s_mu)
            sigma_y = _lognormal_std("sigma_y", math.log(priors.y_std), priors.log_sd)
            cov_x = _lognormal_std("cov_x", math.log(priors.cov_x), priors.log_sd)
        else:
            mu_y = pt.constant(priors.y_mean)
            sigma_y = pt.constant(priors.y_std)
            cov_x = pt.constant(priors.cov_x)
        y = _fleet_ratios(mu_y, sigma_y, priors, data.n_fleets)
        centre = centre_measured(priors.cov_x, e)
        x = _aircraft_ratios(d, y, cov_x, (data.n_fleets, data.n_aircraft), e, centre)
        xo = x[d["meas_fleet"], d["meas_aircraft"]] * d["meas_factor"]
        pm.Normal("measured", mu=xo, sigma=e * xo, observed=d["meas_value"],
                  dims="measured_test")
        xc = x[d["cens_fleet"], d["cens_aircraft"]] * d["cens_factor"]
        pm.Censored("no_flutter_up_to", pm.Normal.dist(mu=xc, sigma=e * xc), lower=None,
                    upper=d["cens_value"], observed=d["cens_value"], dims="censored_test")
        pm.Normal("fleet_record", mu=y[d["rec_fleet"]], sigma=d["rec_sd"],
                  observed=d["rec_value"], dims="record")
        yc = pm.Deterministic("y_certified", y * d["final_factor"], dims="fleet")
        for name, g in zip(POF_VARS, (flaps_retracted, flaps_extended)):
            pm.Deterministic(name, pt.exp(log_fleet_pof_pt(yc, cov_x, g, margin)),
                             dims="fleet")
    model._flutterrisk_shape = (data.n_fleets, data.n_aircraft)  # checked by update
    model._flutterrisk_centred = centre  # the measured aircraft's coordinates (provenance)
    # what sample_fleet_model needs to compute the POF deterministics from the draws
    model._flutterrisk_pof = {"margin": margin, "cov_x": None if priors.learn else priors.cov_x,
                              "airspeed": dict(zip(POF_VARS, (flaps_retracted, flaps_extended)))}
    return model


def add_pof_draws(idata: Any, model: Any, threads: int = 1) -> Any:
    """Add the derived POFs (:data:`POF_VARS`, dims ``chain, draw, fleet``) to
    ``idata.posterior``, from its ``y_certified`` and ``cov_x`` draws.

    The values of the model's POF deterministics at each draw (the same [E10] average,
    :func:`fleet_pof_draws`), computed on ``threads`` numba threads.

    Parameters
    ----------
    idata : xarray.DataTree
        Sampled from ``model`` (with ``y_certified`` and, when learned, ``cov_x``).
    model : pymc.Model
        From :func:`build_fleet_model`.
    threads : int
        Numba threads.

    Returns
    -------
    xarray.DataTree
        ``idata``, with the POF variables added.
    """
    import numba
    import xarray as xr

    pof = getattr(model, "_flutterrisk_pof", None)
    if pof is None:
        raise InputError("model was not built by build_fleet_model (no POF definition)")
    post = idata.posterior
    yc = post["y_certified"]
    cov: Any = pof["cov_x"] if pof["cov_x"] is not None else np.asarray(post["cov_x"].values)
    old = numba.get_num_threads()
    # NUMBA_NUM_THREADS is set on numba.config at import, from the environment; numba
    # 0.68's stubs do not declare it
    max_threads = int(numba.config.NUMBA_NUM_THREADS)  # type: ignore[attr-defined]
    numba.set_num_threads(max(1, min(positive_int("threads", threads), max_threads)))
    try:
        for name, airspeed in pof["airspeed"].items():
            vals = fleet_pof_draws(np.asarray(yc.values), cov, airspeed, pof["margin"])
            post[name] = xr.DataArray(vals, dims=yc.dims, coords=yc.coords)
    finally:
        numba.set_num_threads(old)
    return idata


_LOG_SQRT_2PI = 0.5 * math.log(2 * math.pi)


def _lognormal_std(name: str, mu: float, sigma: float) -> Any:
    """``LogNormal(mu, sigma)`` as ``exp(mu + sigma r)``, free ``r = <name>_raw`` with the
    standard Normal density (exactly the log-normal: ``p(v) dv = N(r) dr``)."""
    import pymc as pm
    import pytensor.tensor as pt

    r = pm.Flat(f"{name}_raw")
    pm.Potential(f"{name}_prior", -0.5 * r**2 - _LOG_SQRT_2PI)
    return pm.Deterministic(name, pt.exp(mu + sigma * r))


def _fleet_ratios(mu_y: Any, sigma_y: Any, priors: HierarchicalPriors, n: int) -> Any:
    """``Y_j ~ Normal(mu_Y, sigma_Y)`` truncated to ``Y > 0``: deterministic ``y``, free
    ``y_raw`` with ``ln Y = ln y_mean + s y_raw``, ``s = y_std / (2 y_mean)`` (0.05).

    The log map PyMC uses for a truncated Normal, shifted and scaled so that ``y_raw``
    is of order 1 (posterior sd 0.3-2: the fleets' ``ln Y`` have sd 0.015-0.1), as the
    sampler's unit mass matrix before its first adaptation assumes. Density: the
    truncated Normal's plus the Jacobian ``ln(s Y)``.
    """
    import pymc as pm
    import pytensor.tensor as pt
    from pymc.distributions.dist_math import normal_lccdf

    scale = priors.y_std / (2 * priors.y_mean)
    raw = pm.Flat("y_raw", dims="fleet")
    log_y = math.log(priors.y_mean) + scale * raw
    y = pm.Deterministic("y", pt.exp(log_y), dims="fleet")
    lp = -0.5 * ((y - mu_y) / sigma_y) ** 2 + log_y  # + ln s, constant
    norm = normal_lccdf(mu_y, sigma_y, 0.0)  # ln Phi(mu_Y / sigma_Y), the truncation
    pm.Potential("y_prior", lp.sum() - n * (_LOG_SQRT_2PI + pt.log(sigma_y) + norm
                                            - math.log(scale)))
    return y


def centre_measured(cov_x: float, e: float) -> bool:
    """Whether a measured aircraft's ``X`` is sampled centred on its test (else
    non-centred on ``Y``, as the aircraft nobody measured).

    The usual rule (Papaspiliopoulos, Roberts & Skold 2007, "A general framework for
    the parametrization of hierarchical models"): centre on the more informative of the
    two. The test pins ``X`` to the relative measurement error ``e``, the prior pins it
    to ``Y`` within ``COV_X``. With ``e < COV_X`` (METHOD.md's 1 % against 4-6 %) the
    test does, and centred ``ln X = ln(v / F) + e x_raw`` leaves ``x_raw`` and
    ``y_raw`` nearly independent. With ``COV_X <= e`` the prior does: centred, ``Y``
    must follow ``X`` within ``COV_X``, a ridge between ``y_raw`` and ``x_raw`` of
    relative width ``COV_X / e`` that a diagonal mass matrix crosses in small steps
    (0012_flutter.bdf's drafted job, ``COV_X`` = 0.13 % from its virtual tests: r_hat
    1.023, bulk ESS 196 of 1000 draws); non-centred, ``X = Y (1 + COV_X z)`` with ``z``
    near its prior, and the ridge is gone. A learned ``COV_X`` is judged by its prior
    centre (the choice must not depend on a sampled value: the map would change inside
    the chain).

    Parameters
    ----------
    cov_x : float
        Coefficient of variation of ``X`` about ``Y`` (the prior's, or a learned
        ``COV_X``'s prior centre) [-].
    e : float
        Relative measurement error of a flight test [-].

    Returns
    -------
    bool
        True (centred) when ``cov_x > e``, else False (non-centred).
    """
    return bool(float(cov_x) > float(e))


def _aircraft_ratios(d: dict[str, Any], y: Any, cov_x: Any, shape: tuple[int, int],
                     e: float, centre: bool = True) -> Any:
    """``X_ij ~ Normal(Y_j, (COV_X Y_j)^2)`` truncated to ``X > 0``, in mixed coordinates:
    free ``x_raw`` (fleet, aircraft), deterministic ``x``.

    An aircraft with a measured flight test (its ``X`` pinned to ``e`` = 1 % by the data)
    is centred, ``ln X = ln(v / F) + e x_raw`` (``v / F`` its measured value on design 0;
    PyMC's log map of a truncated Normal, shifted and scaled to order 1); every other
    aircraft (untested, or only "no flutter up to V") is non-centred,
    ``X = Y (1 + COV_X z)`` with ``z = softplus(x_raw + 1 / COV_X) - 1 / COV_X`` (a
    bijection of the real line onto ``z > -1 / COV_X``, i.e. ``X > 0``; ``z ~ x_raw`` for
    ``x_raw >> -25``). Centred, those aircraft move with ``COV_X`` and ``Y`` (issue 12:
    ``cov_x`` the worst ESS). The density is exactly the truncated Normal's with the
    Jacobian of each map:

        centred:     ln N(X | Y, COV Y) - ln Phi(1 / COV) + ln(e X)
        non-centred: ln N(z | 0, 1)     - ln Phi(1 / COV) + ln sigmoid(x_raw + 1 / COV)

    (``dz / dx_raw = sigmoid``), so the posterior of every model variable is unchanged.
    Which aircraft is centred, and its ``v / F``, follow the ``meas_*`` data containers,
    so :func:`update_fleet_data` keeps them right. With ``centre=False``
    (:func:`centre_measured`: ``COV_X <= e``) every aircraft is non-centred.
    """
    import pymc as pm
    import pytensor.tensor as pt
    from pymc.distributions.dist_math import normal_lccdf

    raw = pm.Flat("x_raw", dims=("fleet", "aircraft"))
    mf, ma = d["meas_fleet"], d["meas_aircraft"]
    centred = (pt.set_subtensor(pt.zeros(shape, dtype="bool")[mf, ma], np.True_) if centre
               else pt.zeros(shape, dtype="bool"))
    anchor = pt.set_subtensor(pt.zeros(shape)[mf, ma], pt.log(d["meas_value"]
                                                              / d["meas_factor"]))
    yy = y[:, None]
    a = 1.0 / cov_x
    log_xc = anchor + e * raw
    xc = pt.exp(log_xc)
    zp = pt.softplus(raw + a)  # z + 1 / COV_X > 0
    z = zp - a
    x = pm.Deterministic("x", pt.switch(centred, xc, yy * cov_x * zp),
                         dims=("fleet", "aircraft"))
    log_norm = normal_lccdf(0.0, 1.0, -a)  # ln Phi(1 / COV_X), the truncation
    lp_c = (-0.5 * ((xc - yy) / (cov_x * yy)) ** 2 - pt.log(cov_x * yy) + log_xc
            + math.log(e))
    lp_n = -0.5 * z**2 - pt.softplus(-(raw + a))
    n = shape[0] * shape[1]
    pm.Potential("x_prior", pt.switch(centred, lp_c, lp_n).sum()
                 - n * (_LOG_SQRT_2PI + log_norm))
    return x


def _dim_of(key: str) -> str:
    return {"meas": "measured_test", "cens": "censored_test", "rec": "record"}[key[:4].rstrip("_")]


def update_fleet_data(model: Any, data: FleetData) -> Any:
    """Replace the observations of ``model`` by those of ``data`` (``pm.set_data``).

    ``data`` must have the model's fleets and aircraft slots (new flight tests,
    censored tests, records, redesigns of existing fleets); the model is not rebuilt.

    Parameters
    ----------
    model : pymc.Model
        From :func:`build_fleet_model`.
    data : FleetData
        The new observations.

    Returns
    -------
    pymc.Model
        ``model``, its data replaced.
    """
    import pymc as pm

    shape = getattr(model, "_flutterrisk_shape", None)
    if shape != (data.n_fleets, data.n_aircraft):
        raise InputError(f"data has {data.n_fleets} fleets x {data.n_aircraft} aircraft, the "
                         f"model {shape}: build a new model for a different population")
    if list(model.coords["fleet"]) != list(data.fleet_names or []):
        raise InputError("data.fleet_names differ from the model's fleet coordinate")
    vals = _data_values(data)
    with model:
        pm.set_data(vals, coords=_coords(data, vals))
    return model


@dataclass(frozen=True)
class FleetSummary:
    """What :meth:`FleetPosterior.fleet_summary` returns: one fleet's posterior.

    Each variable's entry holds ``mean``, ``sd``, ``median``, ``ci_low``, ``ci_high`` of
    its draws, ``mcse`` (Monte Carlo standard error of the posterior mean, ArviZ) and
    ``ess`` (bulk effective sample size).

    Attributes
    ----------
    fleet : str
        The fleet's name.
    ci : float
        Level of the equal-tailed credible interval.
    y : dict
        The fleet's systemic ratio ``Y`` of design 0 (units of ``m V_D``).
    y_certified : dict
        ``Y`` of the certified design.
    pof_flaps_retracted, pof_flaps_extended : dict
        The certified design's POF per airspeed case (dimensionless).
    """

    fleet: str
    ci: float
    y: dict[str, float]
    y_certified: dict[str, float]
    pof_flaps_retracted: dict[str, float]
    pof_flaps_extended: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the former return value, in this order)."""
        return {"fleet": self.fleet, "ci": self.ci, "y": self.y,
                "y_certified": self.y_certified,
                "pof_flaps_retracted": self.pof_flaps_retracted,
                "pof_flaps_extended": self.pof_flaps_extended}


@dataclass
class FleetPosterior:
    """Sampling result: the inference data (DataTree), its diagnostics and summaries.

    Attributes
    ----------
    idata : xarray.DataTree
    diagnostics : Diagnostics
        ``max_rhat``, ``min_ess_bulk``, ``min_ess_tail``, ``divergences``, ``passed``,
        thresholds and the variables checked, free and derived (POF) alike (see
        :func:`flutterrisk.bayes.diagnostics.diagnose`).
    sampler : str
    seconds : float
        Wall time of ``pm.sample`` (including the sampler's compilation) and of the
        derived POFs computed from its draws.
    """

    idata: Any
    diagnostics: Diagnostics
    sampler: str
    seconds: float

    def fleet_summary(self, fleet: str | int, ci: float = 0.90) -> FleetSummary:
        """Posterior of ``Y`` (design 0), of the certified design's ``Y`` and of its POF
        of one fleet: mean, sd, median, equal-tailed CI, and ``mcse`` (Monte Carlo
        standard error of the posterior mean, ArviZ) and ``ess`` of each
        (a :class:`FleetSummary`)."""
        from flutterrisk.bayes.diagnostics import mcse_ess

        post = self.idata.posterior
        names = list(post["fleet"].values)
        name = names[fleet] if isinstance(fleet, int) else fleet
        if name not in names:
            raise InputError(f"fleet {fleet!r} not in the model's fleets {names}")
        q = [(1 - ci) / 2, 0.5, (1 + ci) / 2]
        out: dict[str, Any] = {}
        for var in ("y", "y_certified", *POF_VARS):
            arr = np.asarray(post[var].sel(fleet=name).values)  # (chain, draw)
            v = arr.ravel()
            lo, med, hi = np.quantile(v, q)
            se, ess = mcse_ess(arr)
            out[var] = {"mean": float(v.mean()), "sd": float(v.std(ddof=1)),
                        "median": float(med), "ci_low": float(lo), "ci_high": float(hi),
                        "mcse": se, "ess": ess}
        return FleetSummary(fleet=str(name), ci=ci, **out)

    def hyperparameters(self) -> dict[str, dict[str, float]]:
        """Posterior mean and sd of ``mu_y``, ``sigma_y``, ``cov_x`` (when learned)."""
        post = self.idata.posterior
        return {
            k: {"mean": float(post[k].mean()), "sd": float(post[k].std())}
            for k in ("mu_y", "sigma_y", "cov_x") if k in post
        }

    def to_netcdf(self, path: str | Path) -> Path:
        """Save the InferenceData to NetCDF (h5netcdf engine)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        self.idata.to_netcdf(str(path), engine="h5netcdf")
        return path


def sample_fleet_model(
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
    sampler: str = "pymc",
    backend: str = "c",
) -> FleetPosterior:
    """Sample from the sampler's own default start and attach the ArviZ diagnostics.

    Parameters
    ----------
    model : pymc.Model
        From :func:`build_fleet_model`.
    draws, tune, chains, cores : int
        Passed to ``pm.sample`` (``cores``: processes for PyMC, threads for nutpie).
    seed : int
        ``random_seed`` (reproducible).
    target_accept : float
        NUTS target acceptance. 0.9 (default here) and 0.8 (PyMC's default) both meet the
        diagnostics on the benchmark and the shipped cases; 0.8 takes depth-4 trees (15
        steps a draw) where 0.9 often takes depth 5 (31).
    rhat_max, ess_min : float
        Thresholds recorded in the diagnostics (``passed``).
    progressbar : bool
        The sampler's progress bar.
    sampler : {"pymc", "nutpie"}
        ``nuts_sampler`` of ``pm.sample``.
    backend : {"c", "numba"}
        PyTensor backend of PyMC's logp and gradient (``"numba"``: ``mode="NUMBA"``);
        nutpie always compiles with numba.

    Returns
    -------
    FleetPosterior
        The posterior (with the POF draws) and its diagnostics.
    """
    import pymc as pm

    from flutterrisk.bayes.diagnostics import diagnose

    draws = positive_int("draws", draws)
    tune = int(non_negative("tune", tune))
    chains = positive_int("chains", chains)
    cores = positive_int("cores", cores)
    if not 0 < target_accept < 1:
        raise InputError(f"target_accept must be in (0, 1), got {target_accept}")
    if sampler not in SAMPLERS:
        raise InputError(f"sampler must be one of {SAMPLERS}, got {sampler!r}")
    kw: dict[str, Any] = {}
    if backend not in BACKENDS:
        raise InputError(f"backend must be one of {tuple(BACKENDS)}, got {backend!r}")
    if sampler == "pymc":
        kw["compute_convergence_checks"] = False
        kw["compile_kwargs"] = {"mode": BACKENDS[backend]}
    pof = getattr(model, "_flutterrisk_pof", None)
    if pof is not None:
        # the POF deterministics are not traced per draw (for PyMC, in the main process,
        # tuning draws included: 14 ms a draw, half the CPU of the benchmark); they are
        # computed from the stored draws afterwards (add_pof_draws), same values
        kw["var_names"] = [v.name for v in model.free_RVs] + [
            v.name for v in model.deterministics if v.name not in POF_VARS]
    t0 = time.perf_counter()
    with model:
        idata = pm.sample(
            draws=draws, tune=tune, chains=chains, cores=cores, random_seed=seed,
            target_accept=target_accept, progressbar=progressbar, nuts_sampler=sampler,
            **kw,
        )
    if pof is not None:
        add_pof_draws(idata, model, threads=cores)
    seconds = time.perf_counter() - t0
    diag = diagnose(idata, rhat_max=rhat_max, ess_min=ess_min)
    label = SAMPLER if sampler == "pymc" else "nutpie (pm.sample nuts_sampler='nutpie')"
    return FleetPosterior(idata, diag, label, seconds)
