"""Is a Monte Carlo mean of a probability resolved? Pareto k-hat and the MCSE.

A fleet POF estimated as the mean of positive contributions (per fleet, per draw) that
span orders of magnitude is carried by a few of them, or by ones the sample never drew:
its sample standard error can be small while the estimate is wrong by orders of
magnitude (issue 22: the METHOD.md sec. 5 Monte Carlo gave 2.7e-29 for 2.1e-12). The
standard error cannot see that; the shape of the contributions' right tail can. The
Pareto k-hat of that tail (the generalised Pareto fit of PSIS, Vehtari et al. 2024,
"Pareto smoothed importance sampling", arXiv:1507.02646, sec. 3) says how many moments
the contributions have: ``k < 1/2`` a finite variance (the central limit theorem
holds and the MCSE is honest), ``k >= 1`` not even a finite mean. The sample-size
dependent threshold ``min(1 - 1/log10(S), 0.7)`` of that paper (sec. 3.2.4) is the one
below which the estimate is reliable for ``S`` values.

The fit is ArviZ's (``arviz_stats``, the ``azstats`` accessor of ``xarray.DataArray``,
``pareto_khat``), applied to the contributions scaled by the largest, so that
contributions below the float range keep the shape of their tail.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from flutterrisk.errors import InputError

#: relative MCSE above which a Monte Carlo POF is not reported as resolved
REL_MCSE_MAX = 0.10
#: the largest k-hat at which a mean is reliable whatever the sample size (PSIS, sec. 3.2.4)
KHAT_MAX = 0.7


def khat_threshold(n: int) -> float:
    """``min(1 - 1/log10(S), 0.7)``: the sample-size dependent k-hat threshold of PSIS.

    Parameters
    ----------
    n : int
        The sample size ``S``.

    Returns
    -------
    float
        The threshold; ``-inf`` for fewer than 2 values.
    """
    if n < 2:
        return -math.inf
    return min(1.0 - 1.0 / math.log10(n), KHAT_MAX)


def pareto_khat(log_values: ArrayLike, r_eff: float = 1.0) -> float:
    """Pareto k-hat of the right tail of ``exp(log_values)`` (ArviZ).

    Parameters
    ----------
    log_values : array_like, shape (n,) or (chain, draw)
        Natural logarithms of the positive contributions whose mean is estimated
        (``-inf`` for an exact zero).
    r_eff : float
        Relative efficiency (ESS / n) of correlated draws; 1 for independent ones.

    Returns
    -------
    float
        k-hat; ``-inf`` when the largest contributions are equal (no tail at all), NaN
        when there are fewer than 25 values (ArviZ's tail of ``min(S/5, 3 sqrt(S))``
        values would have fewer than 5).
    """
    import arviz  # noqa: F401  (registers arviz_stats' ``azstats`` accessor)
    import xarray as xr

    lv = np.asarray(log_values, dtype=float)
    if lv.ndim == 1:
        lv = lv[None, :]
    if lv.ndim != 2:
        raise InputError(f"log_values must be (n,) or (chain, draw), got shape {lv.shape}")
    fin = lv[np.isfinite(lv)]
    # ArviZ fits the largest ceil(min(S / 5, 3 sqrt(S))) values and needs 5 of them:
    # fewer than 25 values cannot show their tail
    if math.ceil(min(0.2 * lv.size, 3 * math.sqrt(lv.size))) < 5 or fin.size < 5:
        return math.nan
    if np.ptp(fin) == 0 and fin.size == lv.size:
        return -math.inf
    # scaled by the largest: the tail ArviZ fits is the largest values (at most
    # min(S / 5, 3 sqrt(S)) of them); those far below underflow to 0 and are not in it.
    # (ArviZ's own log_weights=True form gave k-hat < 0.3 for log-normal values of log
    # sd 5, whose k is > 1, so the values are passed, not their logs.)
    with np.errstate(under="ignore"):
        vals = np.exp(np.where(np.isfinite(lv), lv, -np.inf) - fin.max())
    da = xr.DataArray(vals, dims=("chain", "draw"))
    try:
        return float(da.azstats.pareto_khat(tail="right", r_eff=r_eff))
    except ValueError as exc:  # "All tail values are the same": no tail to fit
        if "same" in str(exc):
            return -math.inf
        raise


@dataclass(frozen=True)
class MeanResolution:
    """Whether a Monte Carlo mean of positive contributions is resolved
    (:func:`mean_resolution`).

    Attributes
    ----------
    mean : float
        The mean (the contributions' unit).
    mcse : float
        Its Monte Carlo standard error (absolute).
    rel_mcse : float or None
        ``mcse / mean``; None when not finite (a zero mean, or one value).
    pareto_k : float or None
        k-hat of the contributions' right tail; None when it cannot be fitted (fewer
        than 25 values, or no tail).
    k_threshold : float
        The sample-size dependent threshold (:func:`khat_threshold`).
    n : int
        Contributions.
    resolved : bool
        k-hat at most the threshold (or no tail at all) and the relative MCSE at most
        the limit.
    """

    mean: float
    mcse: float
    rel_mcse: float | None
    pareto_k: float | None
    k_threshold: float
    n: int
    resolved: bool

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {"mean": self.mean, "mcse": self.mcse, "rel_mcse": self.rel_mcse,
                "pareto_k": self.pareto_k, "k_threshold": self.k_threshold, "n": self.n,
                "resolved": self.resolved}


def mean_resolution(
    log_values: ArrayLike, mcse: float | None = None, r_eff: float = 1.0,
    rel_mcse_max: float = REL_MCSE_MAX,
) -> MeanResolution:
    """Whether the mean of ``exp(log_values)`` is resolved by its sample.

    Parameters
    ----------
    log_values : array_like, shape (n,) or (chain, draw)
        Log contributions (e.g. each fleet's average [E10] POF).
    mcse : float, optional
        Monte Carlo standard error of the mean (absolute); default the independent-sample
        one, ``sd / sqrt(n)``.
    r_eff : float
        Relative efficiency of correlated draws (for k-hat).
    rel_mcse_max : float
        Largest relative MCSE of a resolved mean.

    Returns
    -------
    MeanResolution
        ``mean``, ``mcse``, ``rel_mcse``, ``pareto_k`` (None when it cannot be fitted:
        fewer than 25 values, or no tail), ``k_threshold`` (for this sample size), ``n``
        and ``resolved``: k-hat at most the threshold (or no tail at all) and the
        relative MCSE at most ``rel_mcse_max``.
    """
    lv = np.asarray(log_values, dtype=float)
    n = int(lv.size)
    top = float(np.max(lv)) if n else -math.inf
    if not np.isfinite(top):
        return MeanResolution(mean=0.0, mcse=0.0, rel_mcse=None, pareto_k=None,
                              k_threshold=khat_threshold(n), n=n, resolved=False)
    scaled = np.exp(lv.ravel() - top)
    mean = float(np.mean(scaled)) * math.exp(top)
    if mcse is None:
        mcse = (float(np.std(scaled, ddof=1)) / math.sqrt(n) * math.exp(top)
                if n > 1 else math.inf)
    rel = mcse / mean if mean > 0 else math.inf
    k = pareto_khat(lv, r_eff)
    thr = khat_threshold(int(n * r_eff) if r_eff < 1 else n)
    # equal contributions (k = -inf) have no tail; NaN (too few values) cannot be judged
    tail_ok = k == -math.inf or (math.isfinite(k) and k <= thr)
    return MeanResolution(mean=mean, mcse=float(mcse),
                          rel_mcse=float(rel) if math.isfinite(rel) else None,
                          pareto_k=k if math.isfinite(k) else None, k_threshold=thr, n=n,
                          resolved=bool(tail_ok and rel <= rel_mcse_max))


__all__ = ["KHAT_MAX", "REL_MCSE_MAX", "MeanResolution", "khat_threshold", "mean_resolution",
           "pareto_khat"]
