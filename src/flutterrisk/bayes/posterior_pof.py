"""Posterior expectation of a fleet POF from the PyMC draws, with an honest error.

The posterior of a fleet POF ``P(Y) = E_{X|Y}[P_F(X)]`` [E10] is heavy-tailed: ``P``
changes by orders of magnitude across the posterior of ``Y``, and its mean is carried
by the few draws of ``Y`` in the low tail (issue 22: the demo's tested fleet, mean of the
draws 1.09e-26 with a Monte Carlo error of 97 %, exact 3.44e-27). Two Rao-Blackwell
steps (Casella & Robert 1996, "Rao-Blackwellisation of sampling schemes", Biometrika
83(1)) make it a mean of bounded, nearly constant terms:

1. over ``X``: each draw's POF is ``P(Y_d)``, ``X | Y_d`` integrated exactly (the model's
   ``pof_*`` variables, :func:`flutterrisk.bayes.model.fleet_pof_draws`);
2. over ``Y``: each draw's term is ``E[P(F Y) | theta_d]``, the expectation of the POF
   under the full conditional of ``Y`` given the draw's other variables ``theta_d``
   (hyperparameters, the tested aircraft's ``X``, the others' standardised ``z``), a 1-D
   density known in closed form up to a constant, integrated by the trapezoid rule on a
   fine ``Y`` grid. ``E[E[P | theta]] = E[P]``, and the terms no longer carry ``Y``'s tail
   (they vary only as the tested aircraft's ``X`` does, 1 % for a measured test).

Each estimate gets its MCSE (ArviZ ``mcse``, autocorrelation-aware) and the Pareto k-hat
of its terms (:func:`flutterrisk.reliability.tails.pareto_khat`, with ``r_eff`` = bulk
ESS / draws): a k-hat above the threshold means the mean is not reliable, whatever the
MCSE says.

The full conditional, in the model's coordinates (:mod:`flutterrisk.bayes.model`):

    ln p(Y | theta) = ln N(Y; mu_Y, sigma_Y)                        (truncation: constant)
                    + sum_centred a  ln N(x_a; Y, (COV Y)^2)           (measured aircraft)
                    + sum_non-centred a, censored tests  ln Phi((F Y (1 + COV z_a) - V)
                                                               / (e F Y (1 + COV z_a)))
                    + sum_records  ln N(r; Y, sd_r^2) + const

(an aircraft with a measured test is centred in ``x``, every other one non-centred in
``z = (x / Y - 1) / COV``, whose prior does not involve ``Y``; untested aircraft drop out).
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import special

from flutterrisk.bayes.data import FleetData
from flutterrisk.checks import positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import Gumbel
from flutterrisk.reliability.tails import KHAT_MAX, REL_MCSE_MAX, khat_threshold, pareto_khat


@dataclass(frozen=True)
class ExpectationStats:
    """A posterior expectation estimated from draws, with its Monte Carlo error.

    Attributes
    ----------
    mean : float
        The estimate (mean of the terms).
    mcse : float
        Its Monte Carlo standard error.
    rel_mcse : float
        ``mcse / mean`` (inf for a zero mean).
    ess : float
        Effective sample size of the terms.
    pareto_k : float or None
        Pareto k-hat of the terms' upper tail (None: not finite, e.g. all equal).
    k_threshold : float
        The k-hat threshold for the sample size.
    reliable : bool
        k-hat at most the threshold and the relative MCSE at most 10 %.
    median, ci_low, ci_high : float
        Median and equal-tailed credible interval of the quantity's draws.
    """

    mean: float
    mcse: float
    rel_mcse: float
    ess: float
    pareto_k: float | None
    k_threshold: float
    reliable: bool
    median: float
    ci_low: float
    ci_high: float

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the JSON keys, in this order)."""
        return asdict(self)


@dataclass(frozen=True)
class PosteriorPof:
    """What :func:`posterior_pof` returns.

    Attributes
    ----------
    stats : ExpectationStats
        The Rao-Blackwellised estimate (over ``X`` and ``Y``) and the quantiles of the
        POF's posterior draws.
    method : str
        How ``stats`` was computed.
    draws : ExpectationStats
        The same statistics of the plain mean of the draws ``P(Y_d)``.
    draws_method : str
        How ``draws`` was computed.
    """

    stats: ExpectationStats
    method: str
    draws: ExpectationStats
    draws_method: str

    def to_dict(self) -> dict[str, Any]:
        """``stats``' keys, ``method`` and ``draws`` (``draws_method`` as its ``method``)."""
        return {**self.stats.to_dict(), "method": self.method,
                "draws": {**self.draws.to_dict(), "method": self.draws_method}}


def expectation_stats(terms: Any, ci: float = 0.90, quantity: Any = None) -> ExpectationStats:
    """Mean, MCSE, Pareto k-hat of ``terms`` (chain, draw) and quantiles of ``quantity``.

    Parameters
    ----------
    terms : array, shape (chain, draw)
        The per-draw terms whose mean estimates the posterior expectation (> 0).
    ci : float
        Level of the equal-tailed credible interval.
    quantity : array, shape (chain, draw), optional
        The posterior draws of the quantity itself (``P(Y_d)``), whose median and
        interval are reported (default ``terms``).

    Returns
    -------
    ExpectationStats
        ``mean``, ``mcse``, ``rel_mcse``, ``ess``, ``pareto_k``, ``k_threshold``,
        ``reliable`` (k-hat at most the threshold and the relative MCSE at most 10 %),
        ``median``, ``ci_low``, ``ci_high``.
    """
    from flutterrisk.bayes.diagnostics import mcse_ess

    arr = np.asarray(terms, dtype=float)
    if arr.ndim != 2:
        raise InputError(f"terms must be (chain, draw), got shape {arr.shape}")
    q = np.asarray(arr if quantity is None else quantity, dtype=float).ravel()
    top = float(arr.max())
    scale = top if top > 0 else 1.0
    se, ess = mcse_ess(arr / scale)
    mean = float(arr.mean())
    n = arr.size
    r_eff = min(1.0, ess / n) if n else 1.0
    with np.errstate(divide="ignore"):
        k = pareto_khat(np.log(arr), r_eff=r_eff)
    thr = khat_threshold(max(int(n * r_eff), 2))
    rel = se * scale / mean if mean > 0 else math.inf
    lo, med, hi = np.quantile(q, [(1 - ci) / 2, 0.5, (1 + ci) / 2])
    ok = (k == -math.inf or (math.isfinite(k) and k <= min(thr, KHAT_MAX))) and \
        rel <= REL_MCSE_MAX
    return ExpectationStats(mean=mean, mcse=float(se * scale), rel_mcse=float(rel), ess=ess,
                            pareto_k=float(k) if math.isfinite(k) else None,
                            k_threshold=thr, reliable=bool(ok), median=float(med),
                            ci_low=float(lo), ci_high=float(hi))


def _draws(post: Any, name: str, fleet: Any) -> NDArray[np.float64]:
    da = post[name]
    if "fleet" in da.dims:
        da = da.sel(fleet=fleet)
    return np.asarray(da.values, dtype=float)


def conditional_y_pof(
    idata: Any,
    data: FleetData,
    fleet: int,
    airspeed: Gumbel,
    margin: float,
    cov_x: float | None = None,
    y_mean: float | None = None,
    y_std: float | None = None,
    n_grid: int = 1601,
) -> NDArray[np.float64]:
    """``E[P(F_last Y) | theta_d]`` for every draw ``d`` (chain, draw): Rao-Blackwellised
    over ``Y`` (module docstring).

    Parameters
    ----------
    idata : xarray.DataTree
        Posterior of :func:`flutterrisk.bayes.model.build_fleet_model` (``y``, ``x`` and,
        when learned, ``mu_y``, ``sigma_y``, ``cov_x``).
    data : FleetData
        The data the model was sampled on.
    fleet : int
        Fleet index.
    airspeed : Gumbel
        Life-maximum airspeed case.
    margin : float
        ``m`` of [E10].
    cov_x, y_mean, y_std : float, optional
        The fixed hyperparameters (``learn=False``); taken from the draws when None.
    n_grid : int
        Trapezoid points of the ``Y`` grid (common to all draws; it covers every draw's
        conditional to 1e-18 of its peak or the grid is widened).

    Returns
    -------
    numpy.ndarray
        ``(chain, draw)``: the conditional POF of each draw.
    """
    from flutterrisk.bayes.compat import group_dataset
    from flutterrisk.bayes.model import fleet_pof_draws

    n_grid = positive_int("n_grid", n_grid)
    post = group_dataset(idata)
    names = list(post["fleet"].values) if "fleet" in post.coords else [None]
    if not 0 <= fleet < len(names):
        raise InputError(f"fleet={fleet} outside 0..{len(names) - 1}")
    name = names[fleet]
    y_d = _draws(post, "y", name)
    shape = y_d.shape
    n = y_d.size

    def hyper(var: str, fixed: float | None) -> NDArray[np.float64]:
        if fixed is not None:
            return np.full(n, float(fixed))
        if var not in post:
            raise InputError(f"the posterior has no {var!r}: give it (fixed hyperparameters)")
        return np.asarray(post[var].values, dtype=float).ravel()

    mu, sig, cov = hyper("mu_y", y_mean), hyper("sigma_y", y_std), hyper("cov_x", cov_x)
    yv = y_d.ravel()
    x_all = _draws(post, "x", name).reshape(n, -1)  # (draw, aircraft)
    e = data.measurement_error
    by_ac: dict[int, list] = defaultdict(list)
    for t in data.tests:
        if t.fleet == fleet:
            by_ac[t.aircraft].append(t)
    centred = sorted(a for a, ts in by_ac.items() if any(not t.censored for t in ts))
    censored_only = sorted(a for a in by_ac if a not in centred)
    recs = [r for r in data.records if r.fleet == fleet]
    # one Y grid for all draws, over where the draws' conditionals live
    sd_y = float(np.std(yv)) or float(np.mean(sig))
    lo = max(1e-3, min(float(yv.min()), float(np.min(mu - 8 * sig))) - 8 * sd_y)
    hi = max(float(yv.max()), float(np.max(mu + 8 * sig))) + 8 * sd_y
    y = np.linspace(lo, hi, n_grid)
    f_last = data.design_factor(fleet)
    fixed_cov = np.ptp(cov) == 0
    if fixed_cov:
        lp_grid = np.log(np.maximum(fleet_pof_draws(y * f_last, float(cov[0]), airspeed,
                                                    margin), 1e-320))
    out = np.empty(n)
    chunk = max(1, 2_000_000 // n_grid)
    for s in range(0, n, chunk):
        sl = slice(s, min(n, s + chunk))
        yy = y[None, :]
        mu_s, sig_s, cov_s = mu[sl, None], sig[sl, None], cov[sl, None]
        ll = -0.5 * ((yy - mu_s) / sig_s) ** 2
        for a in centred:
            xa = x_all[sl, a][:, None]
            ll = ll - 0.5 * ((xa - yy) / (cov_s * yy)) ** 2 - np.log(cov_s * yy)
        for a in censored_only:
            z = (x_all[sl, a] / yv[sl] - 1.0) / cov[sl]
            xa = yy * (1.0 + cov_s * z[:, None])
            for t in by_ac[a]:
                xf = xa * data.design_factor(fleet, t.design)
                ll = ll + special.log_ndtr((xf - t.value) / (e * np.abs(xf) + 1e-300))
        for r in recs:
            ll = ll - 0.5 * ((r.value - yy) / r.sd) ** 2
        top = ll.max(axis=1, keepdims=True)
        if np.any(ll[:, [0, -1]] > top - 41.4):  # > 1e-18 of the peak at an edge
            raise InputError("conditional_y_pof: a draw's conditional of Y reaches the edge "
                             f"of the grid [{lo:.4g}, {hi:.4g}]")
        w = np.exp(ll - top)
        w /= w.sum(axis=1, keepdims=True)
        if fixed_cov:
            lp = lp_grid[None, :]
        else:
            lp = np.log(np.maximum(fleet_pof_draws(
                np.broadcast_to(y * f_last, w.shape), cov[sl], airspeed, margin), 1e-320))
        with np.errstate(divide="ignore"):
            out[sl] = np.exp(special.logsumexp(lp + np.log(w), axis=1))
    return out.reshape(shape)


def posterior_pof(
    idata: Any,
    data: FleetData,
    fleet: int,
    var: str,
    airspeed: Gumbel,
    margin: float,
    cov_x: float | None = None,
    y_mean: float | None = None,
    y_std: float | None = None,
    ci: float = 0.90,
) -> PosteriorPof:
    """The posterior mean of a fleet POF from the draws, both Rao-Blackwell steps.

    Parameters
    ----------
    idata : xarray.DataTree
        With the POF draws ``var`` (``pof_flaps_retracted`` / ``pof_flaps_extended``).
    data, fleet, airspeed, margin, cov_x, y_mean, y_std
        As :func:`conditional_y_pof`.
    var : str
        The POF variable (its airspeed case is ``airspeed``).
    ci : float
        Credible level.

    Returns
    -------
    PosteriorPof
        ``stats``: ``mean``, ``mcse``, ``pareto_k``, ``median``, ``ci_low``, ``ci_high``
        (the quantiles of the POF's posterior, from the draws ``P(Y_d)``), ``reliable``,
        ``rel_mcse``, ``ess``, ``k_threshold``; ``method``; and ``draws``: the same
        statistics of the plain mean of ``P(Y_d)`` (Rao-Blackwellised over ``X`` only),
        with its own ``reliable`` flag. ``to_dict()`` nests them as the JSON has them.
    """
    from flutterrisk.bayes.compat import group_dataset

    post = group_dataset(idata)
    names = list(post["fleet"].values) if "fleet" in post.coords else [None]
    p_d = _draws(post, var, names[fleet])
    plain = expectation_stats(p_d, ci)
    rb = conditional_y_pof(idata, data, fleet, airspeed, margin, cov_x, y_mean, y_std)
    return PosteriorPof(
        stats=expectation_stats(rb, ci, quantity=p_d),
        method=("posterior draws, each Rao-Blackwellised over X (exact) and over Y "
                "(trapezoid of its full conditional)"),
        draws=plain, draws_method="mean of the draws' P(Y_d), X integrated exactly")


__all__ = ["ExpectationStats", "PosteriorPof", "conditional_y_pof", "expectation_stats",
           "posterior_pof"]
