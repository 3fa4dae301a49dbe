"""ArviZ convergence diagnostics of a fleet posterior: r_hat, bulk/tail ESS, MCSE,
divergences, on the free variables and on the derived POF quantities.

Takes ArviZ 1.x inference data (an ``xarray.DataTree``): its ``posterior`` group as a
Dataset goes to ``az.rhat`` / ``az.ess`` / ``az.mcse``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "DEFAULT_VARS",
    "Diagnostics",
    "diagnose",
    "mcse_ess",
]


#: variables checked by default: every free variable of the fleet model (the
#: standardised ``*_raw`` coordinates the sampler moves in), the hyperparameters and
#: ratios they map to, and the derived POF
DEFAULT_VARS = ("mu_y_raw", "sigma_y_raw", "cov_x_raw", "y_raw", "x_raw",
                "mu_y", "sigma_y", "cov_x", "y", "x", "y_certified",
                "pof_flaps_retracted", "pof_flaps_extended")


@dataclass
class Diagnostics:
    """What :func:`diagnose` returns: convergence of a posterior's draws.

    Attributes
    ----------
    max_rhat : float
        Worst (largest) rank-normalised r_hat over the variables (NaN: none finite).
    min_ess_bulk, min_ess_tail : float
        Smallest bulk and tail effective sample size over the variables (draws).
    divergences : int
        Divergent transitions of the sampler.
    worst : dict
        The variable of each extreme: ``rhat``, ``ess_bulk``, ``ess_tail``.
    pof : dict
        Per POF variable: ``max_rhat``, ``min_ess_bulk`` and ``max_rel_mcse`` (the largest
        MCSE of a fleet's posterior mean relative to that mean, dimensionless).
    rhat_max : float
        Largest r_hat that passes.
    ess_min : float
        Smallest bulk and tail ESS that pass (draws).
    passed : bool
        r_hat <= ``rhat_max``, both ESS >= ``ess_min``, no divergences.
    chains, draws : int
        Chains and draws per chain of the posterior.
    var_names : list of str
        The variables checked.
    step_methods : list of str or None
        The sampler's step methods (the surrogate fleet model's run sets them; None:
        not recorded, and not in :meth:`to_dict`).
    """

    max_rhat: float
    min_ess_bulk: float
    min_ess_tail: float
    divergences: int
    worst: dict[str, str]
    pof: dict[str, dict[str, float]]
    rhat_max: float
    ess_min: float
    passed: bool
    chains: int
    draws: int
    var_names: list[str]
    step_methods: list[str] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the JSON keys, in this order; ``step_methods`` last and
        only when recorded)."""
        out: dict[str, Any] = {
            "max_rhat": self.max_rhat, "min_ess_bulk": self.min_ess_bulk,
            "min_ess_tail": self.min_ess_tail, "divergences": self.divergences,
            "worst": self.worst, "pof": self.pof, "rhat_max": self.rhat_max,
            "ess_min": self.ess_min, "passed": self.passed, "chains": self.chains,
            "draws": self.draws, "var_names": self.var_names}
        if self.step_methods is not None:
            out["step_methods"] = self.step_methods
        return out


def _az_stat(fn: Any, ds: Any, **kw: Any) -> Any:
    out = fn(ds, **kw)
    return out.to_dataset() if hasattr(out, "to_dataset") else out


def mcse_ess(samples: Any) -> tuple[float, float]:
    """Monte Carlo standard error of the mean and bulk ESS of one scalar quantity.

    Parameters
    ----------
    samples : array, shape (chain, draw)
        Draws of the quantity.

    Returns
    -------
    mcse, ess : float
        MCSE of the mean (same units as ``samples``) and bulk ESS.
    """
    import arviz as az
    import xarray as xr

    arr = np.asarray(samples, dtype=float)
    if arr.ndim != 2:
        raise ValueError(f"samples must be (chain, draw), got shape {arr.shape}")
    if np.ptp(arr) == 0:
        return 0.0, float(arr.size)
    ds = xr.Dataset({"v": (("chain", "draw"), arr)},
                    coords={"chain": np.arange(arr.shape[0]), "draw": np.arange(arr.shape[1])})
    se = _az_stat(az.mcse, ds, method="mean")
    ess = _az_stat(az.ess, ds, method="bulk")
    return float(np.asarray(se["v"])), float(np.asarray(ess["v"]))


def diagnose(
    idata: Any,
    var_names: Sequence[str] | None = None,
    rhat_max: float = 1.01,
    ess_min: float = 400.0,
) -> Diagnostics:
    """Worst-case rank-normalised r_hat, bulk and tail ESS over the variables (free and
    derived), and the number of divergent transitions.

    Parameters
    ----------
    idata : xarray.DataTree
        The sampled posterior (with its ``sample_stats``).
    var_names : sequence of str, optional
        The variables to check (default :data:`DEFAULT_VARS` present in it).
    rhat_max : float
        Largest r_hat that passes.
    ess_min : float
        Smallest bulk and tail ESS that pass.

    Returns
    -------
    Diagnostics
        ``max_rhat``, ``min_ess_bulk``, ``min_ess_tail``, ``divergences``, ``passed``
        (r_hat <= rhat_max, both ESS >= ess_min, no divergences), ``worst`` (variable
        of each extreme), ``pof`` (per POF variable: worst r_hat, bulk ESS and the
        largest MCSE of a fleet's posterior mean relative to that mean), thresholds,
        ``chains``, ``draws`` and ``var_names``; ``to_dict()`` is the former dict.
    """
    import arviz as az

    from flutterrisk.bayes.compat import group_dataset

    post = group_dataset(idata)
    names = [v for v in (var_names or DEFAULT_VARS) if v in post]
    sub = post[names]
    rhat = _az_stat(az.rhat, sub)
    bulk = _az_stat(az.ess, sub, method="bulk")
    tail = _az_stat(az.ess, sub, method="tail")

    def extreme(ds: Any, fn: Any) -> tuple[float, str]:
        vals = {k: float(fn(np.asarray(ds[k].values))) for k in names}
        finite = {k: v for k, v in vals.items() if np.isfinite(v)}
        if not finite:
            return float("nan"), ""
        key = fn(list(finite.values()))
        name = next(k for k, v in finite.items() if v == key)
        return float(key), name

    max_rhat, w_rhat = extreme(rhat, np.nanmax)
    min_bulk, w_bulk = extreme(bulk, np.nanmin)
    min_tail, w_tail = extreme(tail, np.nanmin)
    pof: dict[str, dict[str, float]] = {}
    pof_names = [k for k in names if k.startswith("pof_")]
    if pof_names:
        se = _az_stat(az.mcse, sub[pof_names], method="mean")
        for k in pof_names:
            mean = np.asarray(sub[k].mean(("chain", "draw")))
            with np.errstate(divide="ignore", invalid="ignore"):
                rel = np.where(mean > 0, np.asarray(se[k]) / mean, 0.0)
            pof[k] = {"max_rhat": float(np.nanmax(np.asarray(rhat[k]))),
                      "min_ess_bulk": float(np.nanmin(np.asarray(bulk[k]))),
                      "max_rel_mcse": float(np.nanmax(rel))}
    stats = idata.sample_stats
    div = int(np.asarray(stats["diverging"].values).sum())
    passed = bool(max_rhat <= rhat_max and min_bulk >= ess_min and min_tail >= ess_min
                  and div == 0)
    return Diagnostics(
        max_rhat=max_rhat, min_ess_bulk=min_bulk, min_ess_tail=min_tail, divergences=div,
        worst={"rhat": w_rhat, "ess_bulk": w_bulk, "ess_tail": w_tail}, pof=pof,
        rhat_max=rhat_max, ess_min=ess_min, passed=passed,
        chains=int(post.sizes["chain"]), draws=int(post.sizes["draw"]), var_names=names)
