"""Bayesian damage process (PyMC): damage rates and size scales from maintenance records.

Model, per damage type (parameters ``lam`` per m^2 per FH and ``theta`` mm):
damages arrive on each aircraft as a Poisson process with rate ``lam * area``; sizes
are ``d0 + Exp(theta)``; each scheduled inspection ``i`` (time ``t_i``, programme with
hit/miss POD ``p_i(s)``, miss ``q_i = 1 - p_i``) finds each undetected damage
independently; found damages are repaired. By Poisson marking, the damages *found* at
inspection ``i`` of an aircraft form a Poisson process in size with intensity

    lam * area * f(s | theta) * p_i(s) * G_i(s),   G_i = G_{i-1} q_{i-1} + (t_i - t_{i-1}),

(``G_i(s)``: exposure of damages of size ``s`` still undetected at ``i``), independent
across inspections. Hence the exact log-likelihood (detection censoring included: the
small damages that are seldom found lower the expected count through ``p_i``)

    log L = -lam * int f(s|theta) H(s) ds + N log lam + sum_k log f(s_k | theta) + const,
    H(s) = sum_aircraft area sum_i p_i(s) G_i(s),

with ``N`` findings of sizes ``s_k``. ``H`` does not depend on the parameters: it is
precomputed on a size grid (:func:`sufficient_statistics`), so the PyMC model is a
``pm.Potential`` on two scalars per type. POD curves are taken as known here; POD
parameters updated from hit/miss data, jointly with this model (detection censoring
couples them): :mod:`flutterrisk.bayes.life_pod`.

Priors: ``log lam ~ Normal(log lam0, 1)``, ``log theta ~ Normal(log theta0, 0.75)``
around the assumed defaults of :func:`flutterrisk.life.model.default_damage_types`.
:func:`life_grid_posterior` evaluates the same posterior on a grid (exact check).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from flutterrisk.bayes.life_records import MaintenanceRecords
from flutterrisk.errors import InputError
from flutterrisk.life.model import DamageType, PODCurve

if TYPE_CHECKING:
    from flutterrisk.bayes.diagnostics import Diagnostics

__all__ = [
    "LifeGridPosterior",
    "LifePriors",
    "PosteriorLifePof",
    "TypeStats",
    "build_life_model",
    "credible_interval",
    "life_grid_posterior",
    "log_likelihood",
    "posterior_life_pof",
    "sample_life_model",
    "sufficient_statistics",
]


#: size-excess grid (mm) e = 3000 v^2, v uniform on [0, 1] (dense near 0), with Simpson
#: weights in v times de/dv = 6000 v: int_0^3000 g(e) de = sum _W g(_E); relative error
#: of int f(s|theta) below 3e-9 for theta >= 1 mm
_V = np.linspace(0.0, 1.0, 4001)
_E = 3000.0 * _V**2
_SIMPSON = np.ones_like(_V)
_SIMPSON[1:-1:2] = 4.0
_SIMPSON[2:-1:2] = 2.0
_W = _SIMPSON * (_V[1] - _V[0]) / 3.0 * 6000.0 * _V


@dataclass(frozen=True)
class TypeStats:
    """Sufficient statistics of one damage type.

    Attributes
    ----------
    name : str
        The damage type.
    size_threshold : float
        Its size threshold ``d0`` (mm).
    n_found : int
        Number of findings ``N``.
    sum_excess : float
        ``sum(s_k - d0)`` over the findings (mm).
    h : ndarray
        ``H(d0 + e)`` on the module's size-excess grid (m^2 FH).
    """

    name: str
    size_threshold: float
    n_found: int
    sum_excess: float
    h: NDArray[np.float64]  # H(d0 + e) on the grid _E, m^2 FH


def _pod(pods: Mapping[str, Any], prog: str, dtype: str) -> PODCurve:
    c = pods[prog]
    if isinstance(c, PODCurve):
        return c
    if dtype not in c:
        raise InputError(f"no POD curve for programme {prog!r} and damage type {dtype!r}")
    return c[dtype]  # type: ignore[no-any-return]


def sufficient_statistics(records: MaintenanceRecords, pods: Mapping[str, Any],
                          types: Sequence[DamageType]) -> list[TypeStats]:
    """``N``, ``sum(s_k - d0)`` and ``H`` on the size grid, per damage type.

    Parameters
    ----------
    records : MaintenanceRecords
        The inspections and findings.
    pods : mapping
        Programme -> PODCurve, or -> mapping damage type -> PODCurve (sizes in mm).
    types : sequence of DamageType
        The damage types (names and size thresholds).

    Returns
    -------
    list of TypeStats
        One per type, in the order of ``types``.
    """
    out = []
    for t in types:
        s = t.size_threshold + _E
        h = np.zeros_like(_E)
        for _, g in records.inspections.groupby("aircraft", sort=False):
            times = g["time_fh"].to_numpy()
            area = float(g["area_m2"].iloc[0])
            gi = np.zeros_like(_E)
            q_prev = np.ones_like(_E)
            t_prev = 0.0
            for ti, prog in zip(times, g["programme"], strict=True):
                gi = gi * q_prev + (ti - t_prev)
                p = _pod(pods, prog, t.name)(s)
                h += area * p * gi
                q_prev = 1.0 - p
                t_prev = ti
        f = records.findings[records.findings["damage_type"] == t.name]
        out.append(TypeStats(t.name, t.size_threshold, len(f),
                             float(np.sum(f["size_mm"].to_numpy() - t.size_threshold)), h))
    return out


def log_likelihood(st: TypeStats, lam: NDArray[np.float64] | float,
                   theta: NDArray[np.float64] | float) -> NDArray[np.float64]:
    """The log-likelihood above (NumPy, broadcasting over ``lam`` and ``theta``).

    Parameters
    ----------
    st : TypeStats
        The damage type's sufficient statistics.
    lam : float or ndarray
        Damage rate (per m^2 per FH).
    theta : float or ndarray
        Size scale (mm).

    Returns
    -------
    ndarray
        ``log L`` (up to its constant), of the broadcast shape.
    """
    lam_a = np.asarray(lam, dtype=float)
    th = np.asarray(theta, dtype=float)
    f = np.exp(-_E / th[..., None]) / th[..., None]
    integral = np.sum(_W * f * st.h, axis=-1)
    return np.asarray(-lam_a * integral + st.n_found * np.log(lam_a) - st.sum_excess / th
                      - st.n_found * np.log(th))


@dataclass(frozen=True)
class LifePriors:
    """Log-normal priors centred on the assumed defaults (per type).

    Attributes
    ----------
    rate_log_sd : float
        SD of the normal prior on ``log lam``.
    scale_log_sd : float
        SD of the normal prior on ``log theta``.
    """

    rate_log_sd: float = 1.0
    scale_log_sd: float = 0.75


def build_life_model(stats: Sequence[TypeStats], types: Sequence[DamageType],
                     priors: LifePriors | None = None) -> Any:
    """PyMC model: ``rate_<type>`` (per m^2 per FH) and ``size_scale_<type>`` (mm).

    Parameters
    ----------
    stats : sequence of TypeStats
        Sufficient statistics per type (:func:`sufficient_statistics`).
    types : sequence of DamageType
        The assumed types, in the same order: their rates and size scales centre the
        priors.
    priors : LifePriors, optional
        Prior widths (default :class:`LifePriors`).

    Returns
    -------
    pymc.Model
        Free ``log_rate_<type>``, ``log_size_scale_<type>``; derived ``rate_<type>``,
        ``size_scale_<type>``; one ``loglik_<type>`` potential each.
    """
    import pymc as pm
    import pytensor.tensor as pt

    pr = priors or LifePriors()
    e = pt.as_tensor_variable(_E)
    w = pt.as_tensor_variable(_W)
    with pm.Model() as model:
        for st, t in zip(stats, types, strict=True):
            if t.rate <= 0:
                raise InputError(f"prior centre of {t.name!r} needs a rate > 0")
            log_lam = pm.Normal(f"log_rate_{t.name}", math.log(t.rate), pr.rate_log_sd)
            log_th = pm.Normal(f"log_size_scale_{t.name}", math.log(t.size_scale),
                               pr.scale_log_sd)
            lam = pm.Deterministic(f"rate_{t.name}", pt.exp(log_lam))
            th = pm.Deterministic(f"size_scale_{t.name}", pt.exp(log_th))
            integral = pt.sum(w * pt.exp(-e / th) / th * pt.as_tensor_variable(st.h))
            pm.Potential(f"loglik_{t.name}", -lam * integral + st.n_found * log_lam
                         - st.sum_excess / th - st.n_found * log_th)
    return model


def sample_life_model(model: Any, draws: int = 1000, tune: int = 1000, chains: int = 2,
                      seed: int = 0) -> tuple[Any, Diagnostics]:
    """NUTS with the fleet model's ArviZ diagnostics (r_hat, ESS, divergences).

    Parameters
    ----------
    model : pymc.Model
        The model (:func:`build_life_model`).
    draws, tune, chains : int, optional
        Draws and tuning steps per chain, and chains (run on one core).
    seed : int, optional
        The random seed.

    Returns
    -------
    idata : xarray.DataTree
        The inference data.
    diagnostics : Diagnostics
        :func:`flutterrisk.bayes.diagnostics.diagnose` of the free variables.
    """
    import pymc as pm

    from flutterrisk.bayes.compat import PYMC_NUTS
    from flutterrisk.bayes.diagnostics import diagnose

    with model:
        idata = pm.sample(draws=draws, tune=tune, chains=chains, cores=1, random_seed=seed,
                          progressbar=False, compute_convergence_checks=False, **PYMC_NUTS)
    names = [v.name for v in model.free_RVs]
    return idata, diagnose(idata, var_names=names)


@dataclass(frozen=True)
class LifeGridPosterior:
    """What :func:`life_grid_posterior` returns: one damage type's posterior on a grid.

    Attributes
    ----------
    log_rate : ndarray, shape (n,)
        The ``ln lam`` axis (``lam`` per m^2 per FH).
    log_size_scale : ndarray, shape (n,)
        The ``ln theta`` axis (``theta`` in mm).
    prob : ndarray, shape (n, n)
        The normalised posterior mass per node (``[rate, size scale]``).
    rate_marginal, scale_marginal : ndarray, shape (n,)
        Its marginals on the two axes.
    """

    log_rate: NDArray[np.float64]
    log_size_scale: NDArray[np.float64]
    prob: NDArray[np.float64]
    rate_marginal: NDArray[np.float64]
    scale_marginal: NDArray[np.float64]

    def to_dict(self) -> dict[str, NDArray[np.float64]]:
        """The fields as a dict (the former return value, in this order)."""
        return {"log_rate": self.log_rate, "log_size_scale": self.log_size_scale,
                "prob": self.prob, "rate_marginal": self.rate_marginal,
                "scale_marginal": self.scale_marginal}


def life_grid_posterior(st: TypeStats, t: DamageType, priors: LifePriors | None = None,
                        n: int = 121, width: float = 5.0) -> LifeGridPosterior:
    """Exact posterior on a (log rate, log size-scale) grid centred on the likelihood mode.

    (``grid_posterior`` until issue 26, the name of the fleet model's
    :func:`flutterrisk.bayes.grid.grid_posterior`, which returns a
    :class:`~flutterrisk.bayes.grid.GridPosterior`.)

    Parameters
    ----------
    st : TypeStats
        The damage type's sufficient statistics (:func:`sufficient_statistics`).
    t : DamageType
        The assumed type: its rate and size scale centre the priors.
    priors : LifePriors, optional
        Log-normal prior widths (default :class:`LifePriors`).
    n : int
        Grid points per axis.
    width : float
        Half-width of the grid in likelihood standard deviations (about).

    Returns
    -------
    LifeGridPosterior
        ``log_rate`` and ``log_size_scale`` (the axes, ``n`` each), ``prob`` (the
        normalised ``n x n`` table), ``rate_marginal`` and ``scale_marginal``.
    """
    pr = priors or LifePriors()
    # locate the mode roughly: lam_hat = N / I(theta_hat) with theta_hat = mean excess
    th0 = st.sum_excess / st.n_found if st.n_found > 0 else t.size_scale
    th0 = max(th0, 1e-3)
    i0 = float(np.sum(_W * np.exp(-_E / th0) / th0 * st.h))
    lam0 = max(st.n_found, 0.5) / i0 if i0 > 0 else t.rate
    sd_l = width / math.sqrt(max(st.n_found, 1))
    ll = np.linspace(math.log(lam0) - sd_l * 2, math.log(lam0) + sd_l * 2, n)
    lt = np.linspace(math.log(th0) - sd_l * 1.5, math.log(th0) + sd_l * 1.5, n)
    L, T = np.meshgrid(ll, lt, indexing="ij")
    logp = (log_likelihood(st, np.exp(L), np.exp(T))
            - 0.5 * ((L - math.log(t.rate)) / pr.rate_log_sd) ** 2
            - 0.5 * ((T - math.log(t.size_scale)) / pr.scale_log_sd) ** 2)
    p = np.exp(logp - logp.max())
    p /= p.sum()
    return LifeGridPosterior(log_rate=ll, log_size_scale=lt, prob=p,
                             rate_marginal=p.sum(axis=1), scale_marginal=p.sum(axis=0))


def credible_interval(axis: NDArray[np.float64], marginal: NDArray[np.float64],
                      level: float = 0.9) -> tuple[float, float]:
    """Equal-tailed interval of a gridded marginal (linear interpolation of the CDF).

    Parameters
    ----------
    axis : ndarray
        The grid axis.
    marginal : ndarray
        The marginal mass per node (normalised here).
    level : float, optional
        The interval's probability.

    Returns
    -------
    lower, upper : float
        The bounds, in the units of ``axis``.
    """
    c = np.cumsum(marginal)
    c = c / c[-1]
    a = (1 - level) / 2
    return float(np.interp(a, c, axis)), float(np.interp(1 - a, c, axis))


@dataclass(frozen=True)
class PosteriorLifePof:
    """What :func:`posterior_life_pof` returns: the posterior predictive life POF.

    Attributes
    ----------
    pof_draws : list of float
        The life POF of each posterior draw used (dimensionless).
    pof_se_draws : list of float
        The Monte Carlo standard error of each.
    mean : float
        The posterior predictive life POF (mean over the draws).
    mean_se : float
        Its Monte Carlo standard error.
    interval : list of float
        The ``level`` equal-tailed credible interval of the life POF over the draws.
    interval_90 : list of float
        The 90 % one.
    level : float
        The credible level of ``interval``.
    between_draw_sd : float
        Standard deviation of the draws' POFs (0 for one draw).
    mean_mc_se : float
        Mean Monte Carlo standard error of a draw's POF (if it is not well below
        ``between_draw_sd``, the interval is widened by Monte Carlo noise).
    draws : list of dict
        The parameters of each draw (``rate_<type>``, ``size_scale_<type>``,
        ``a50_<programme>``, ``sigma_<programme>``).
    n_lives : int
        Lives simulated per draw.
    pod_programmes_updated : list of str
        Inspections of the configuration that got drawn POD curves.
    """

    pof_draws: list[float]
    pof_se_draws: list[float]
    mean: float
    mean_se: float
    interval: list[float]
    interval_90: list[float]
    level: float
    between_draw_sd: float
    mean_mc_se: float
    draws: list[dict[str, float]]
    n_lives: int
    pod_programmes_updated: list[str]

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the former return value, in this order)."""
        return {"pof_draws": self.pof_draws, "pof_se_draws": self.pof_se_draws,
                "mean": self.mean, "mean_se": self.mean_se, "interval": self.interval,
                "interval_90": self.interval_90, "level": self.level,
                "between_draw_sd": self.between_draw_sd, "mean_mc_se": self.mean_mc_se,
                "draws": self.draws, "n_lives": self.n_lives,
                "pod_programmes_updated": self.pod_programmes_updated}


def posterior_life_pof(idata: Any, cfg: Any, n_draws: int = 20, n_lives: int = 100_000,
                       rng: Any = 0, importance: Any = None, *, pod_model: str = "loglogistic",
                       level: float = 0.9, model: Any = None, workers: int = 1
                       ) -> PosteriorLifePof:
    """Posterior predictive life POF: formulation 2 at posterior draws of the damage process.

    For ``n_draws`` posterior draws (picked without replacement with ``rng``), the
    configuration gets the drawn parameters and
    :func:`flutterrisk.life.simulate.simulate_lives` (conditional estimator) gives the
    life POF of that draw:

    - damage types: ``rate_<type>`` (per m^2 per FH) and ``size_scale_<type>`` (mm)
      where the posterior has them (:func:`build_life_model`,
      :func:`flutterrisk.bayes.life_pod.build_joint_life_model`);
    - POD: where the posterior has ``a50``/``sigma`` (dims ``programme``,
      :mod:`flutterrisk.bayes.life_pod`), every inspection of ``cfg`` named like a
      programme gets the drawn curve ``PODCurve(a50, sigma, pod_model)`` (for all
      damage types; its latent-detectability setting is kept).

    Parameters
    ----------
    idata : InferenceData-like
        Anything with ``.posterior`` (dims ``chain``, ``draw``).
    cfg : LifeConfig
    n_draws, n_lives : int
        Posterior draws used and lives simulated per draw.
    rng : int
        Seed of the draw selection; draw ``k`` simulates with
        ``SeedSequence([rng, k])``.
    importance : ImportanceSampling, optional
    pod_model : {"loglogistic", "probit"}
        Form of the updated POD curves.
    level : float
        Credible level of the interval (equal-tailed over the draws' POFs).
    model : ResidualFlutterModel, optional
        Residual flutter-speed model (default rule of mixtures).
    workers : int
        Local processes of each simulation.

    Returns
    -------
    PosteriorLifePof
        ``pof_draws``, ``pof_se_draws`` (Monte Carlo SE of each), ``mean`` (the
        posterior predictive life POF), ``mean_se`` (its Monte Carlo SE),
        ``interval`` (the ``level`` credible interval of the life POF),
        ``interval_90``, ``level``, ``between_draw_sd``, ``mean_mc_se`` (if it is
        not well below ``between_draw_sd`` the interval is widened by Monte Carlo
        noise: raise ``n_lives``), ``draws`` (the parameters of each draw),
        ``n_lives``, ``pod_programmes_updated`` (inspections that got drawn POD
        curves; a posterior programme without an inspection of ``cfg`` is unused).
    """
    from dataclasses import replace

    from flutterrisk.life.simulate import simulate_lives

    if not 0.0 < level < 1.0:
        raise InputError(f"level must be in (0, 1), got {level!r}")
    from flutterrisk.bayes.compat import group_dataset

    post = group_dataset(idata).stack(sample=("chain", "draw"))
    n_avail = int(post.sizes["sample"])
    if int(n_draws) < 1 or int(n_draws) > n_avail:
        raise InputError(f"n_draws must be in [1, {n_avail}] (posterior draws), got {n_draws}")
    g = np.random.default_rng(rng)
    pick = g.choice(n_avail, size=int(n_draws), replace=False)
    progs = ([str(p) for p in post["programme"].values]
             if "a50" in post and "programme" in post.coords else [])
    used = [i.name for i in cfg.inspections if i.name in progs]
    pofs, ses, params = [], [], []
    for k, i in enumerate(pick):
        par: dict[str, float] = {}
        types = []
        for t in cfg.damage_types:
            if f"rate_{t.name}" in post:
                r = float(post[f"rate_{t.name}"].values[i])
                sc = float(post[f"size_scale_{t.name}"].values[i])
                par[f"rate_{t.name}"], par[f"size_scale_{t.name}"] = r, sc
                t = replace(t, rate=r, size_scale=sc)
            types.append(t)
        insp = []
        for ins in cfg.inspections:
            if ins.name in progs:
                a50 = float(post["a50"].sel(programme=ins.name).values[i])
                sig = float(post["sigma"].sel(programme=ins.name).values[i])
                par[f"a50_{ins.name}"], par[f"sigma_{ins.name}"] = a50, sig
                curve = PODCurve(a50, sig, pod_model)
                pod: Any = ({n: curve for n in ins.pod} if isinstance(ins.pod, Mapping)
                            else curve)
                ins = replace(ins, pod=pod)
            insp.append(ins)
        ds = simulate_lives(replace(cfg, damage_types=tuple(types), inspections=tuple(insp)),
                            n_lives, rng=np.random.SeedSequence([int(rng or 0), k]),
                            estimator="conditional", importance=importance, model=model,
                            workers=workers)
        pofs.append(float(ds.pof[0]))
        ses.append(float(ds.pof_se[0]))
        params.append(par)
    arr = np.array(pofs)
    se = np.array(ses)
    a = (1.0 - level) / 2.0
    return PosteriorLifePof(
        pof_draws=arr.tolist(), pof_se_draws=se.tolist(), mean=float(arr.mean()),
        mean_se=float(math.sqrt(np.sum(se**2)) / arr.size),
        interval=[float(np.quantile(arr, a)), float(np.quantile(arr, 1 - a))],
        interval_90=[float(np.quantile(arr, 0.05)), float(np.quantile(arr, 0.95))],
        level=level, between_draw_sd=float(arr.std(ddof=1)) if arr.size > 1 else 0.0,
        mean_mc_se=float(se.mean()), draws=params, n_lives=int(n_lives),
        pod_programmes_updated=used)
