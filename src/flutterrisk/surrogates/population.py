"""The surrogate's predictive population over the random structure (issue 22 sec. 3).

METHOD.md sec. 4 and 6: the individual aircraft's flutter speed ``X = Y U`` of a fleet
with systemic ratio ``Y``, where ``U`` is the structural scatter normalised to the
population mean. Here ``U`` is the trained surrogate's predictive population over the
deck's random structure: ``N`` structural feature vectors drawn from the deck's
random-field model (:attr:`flutterrisk.virtual_tests.deck_evaluator.TailEvaluator.field_model`,
``sample(rng).features``: no flutter solve), and the artifact's
``predictive_distribution`` over them (for a min-of-experts surrogate a
:class:`~flutterrisk.surrogates.predictive.PopulationMinOfNormals`: the mixture over
members of each member's min over mechanisms, bimodal as the runs are, with exact
log-tails).

Normalisation. Some members may not cross below the analysed top speed ``v_max`` (a hump
mechanism that turns back, a hurdle expert): the population's plain mean is then
infinite. The runs' mean (1.9594 V_D for the demo) is that of the runs with a crossing
below ``v_max``; the population is normalised the same way, by
``E[V | V < v_max]`` (quadrature of its CDF), and the mass above ``v_max``
(``p_no_crossing``) is kept at ``v_max`` in the tabulated law (conservative: those
members are given the lowest speed they can have).

The population is tabulated once as a :class:`~flutterrisk.reliability.gridlaw.GridLaw`
of ``U`` (its CDF on a fine grid), which every stage then integrates or samples: the
mixture over thousands of members costs ``N K`` normal CDFs per speed, far too many for
the adaptive quadrature of ``pof_quadrature`` at every ``Y`` node (6-26 s per call for
500-2000 members, measured).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import integrate

from flutterrisk.checks import positive_int
from flutterrisk.errors import InputError
from flutterrisk.reliability.gridlaw import GridLaw, tabulate_logcdf

#: cells of the tabulated law of ``U`` (spacing ~1e-4 over ``U`` in [0.5, 1.35]: 40 cells
#: per Gumbel width ``beta / (m Y)`` of the flaps-retracted airspeed at the demo's ``m Y``)
N_CELLS = 8000
#: ``ln F`` at the lowest edge of the table (float range: the mass below is ~1e-304)
LOG_CDF_LOW = -700.0


def sample_structure_features(field_model: Any, n: int, rng: np.random.Generator
                              ) -> NDArray[np.float64]:
    """``n`` structural feature vectors of the random-field model (no flutter solve).

    Parameters
    ----------
    field_model : RandomFieldModel
        E.g. :attr:`flutterrisk.virtual_tests.deck_evaluator.TailEvaluator.field_model`.
    n : int
        Number of structural variants.
    rng : numpy.random.Generator
        Random stream.

    Returns
    -------
    ndarray (n, n_features)
    """
    n = positive_int("n", n)
    if not isinstance(rng, np.random.Generator):
        raise InputError(f"rng must be a numpy Generator, got {type(rng).__name__}")
    return np.array([np.asarray(field_model.sample(rng).features, dtype=float)
                     for _ in range(n)])


@dataclass(frozen=True)
class SurrogatePopulation:
    """The surrogate's population of ``U = V / scale`` over ``n`` structural variants.

    Attributes
    ----------
    distribution : FlutterSpeedDistribution
        ``predictive_distribution(features, scale=scale)`` of the artifact's model (exact).
    law : GridLaw
        Its tabulation on ``N_CELLS`` cells from ``ln F = LOG_CDF_LOW`` to
        ``v_max / scale`` (the mass above in the last cell).
    scale : float
        ``E[V | V < v_max]`` (deck speed units): ``U = 1`` is the population mean.
    cov : float
        COV of ``V | V < v_max``.
    p_no_crossing : float
        ``P(V >= v_max)``: members without a crossing in the analysed range.
    v_max : float
        Top of the analysed speed range (deck units).
    n : int
        Structural variants drawn.
    """

    distribution: Any
    law: GridLaw
    scale: float
    cov: float
    p_no_crossing: float
    v_max: float
    n: int

    def to_dict(self, v_dive: float | None = None) -> dict[str, Any]:
        """JSON-friendly summary (``mean_over_vd`` when ``v_dive`` is given)."""
        d: dict[str, Any] = {"n_structures": self.n, "scale": self.scale, "cov": self.cov,
                             "p_no_crossing_below_v_max": self.p_no_crossing,
                             "v_max": self.v_max, "n_cells": int(self.law.log_prob.size),
                             "u_range": [float(self.law.edges[0]), float(self.law.edges[-1])],
                             "normalisation": "E[V | V < v_max] (the runs' mean is that of "
                                              "the runs with a crossing)"}
        if v_dive is not None:
            d["mean_over_vd"] = self.scale / v_dive
        return d


def surrogate_population(model: Any, features: NDArray[np.float64], v_max: float,
                         n_cells: int = N_CELLS) -> SurrogatePopulation:
    """The predictive population of ``model`` over ``features``, normalised (module doc).

    Parameters
    ----------
    model : estimator
        A fitted surrogate with ``predictive_distribution(X, scale=...)`` (deck units).
    features : ndarray (n, n_features)
        Structural feature vectors, in the artifact's feature order.
    v_max : float
        Top of the analysed speed range (deck units; the card's ``v_max``).
    n_cells : int
        Cells of the tabulated law.

    Returns
    -------
    SurrogatePopulation
        The normalised predictive population.
    """
    X = np.asarray(features, dtype=float)
    if X.ndim != 2 or X.shape[0] < 1 or not np.all(np.isfinite(X)):
        raise InputError(f"features must be a finite (n, n_features) array, got shape "
                         f"{X.shape}")
    if not (math.isfinite(v_max) and v_max > 0):
        raise InputError(f"v_max must be a finite speed > 0, got {v_max!r}")
    n_cells = positive_int("n_cells", n_cells)
    with warnings.catch_warnings():  # out-of-domain members: the surrogate extrapolates
        warnings.simplefilter("ignore")
        raw = model.predictive_distribution(X)
    v, lcdf = tabulate_logcdf(raw, v_max, n_cells, LOG_CDF_LOW)
    cdf = np.exp(lcdf)
    f_top = float(cdf[-1])
    if not f_top > 0:
        raise InputError("the surrogate's population has no crossing below v_max")
    # E[V | V < v_max] and E[V^2 | ...] by parts: int v dF = v_max F - int F dv
    m1 = v_max * f_top - integrate.trapezoid(cdf, v)
    m2 = v_max**2 * f_top - 2.0 * integrate.trapezoid(v * cdf, v)
    mean = m1 / f_top
    sd = math.sqrt(max(m2 / f_top - mean * mean, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dist = model.predictive_distribution(X, scale=mean)
    law = GridLaw.from_logcdf(v / mean, lcdf)
    return SurrogatePopulation(dist, law, float(mean), sd / mean, 1.0 - f_top, float(v_max),
                               int(X.shape[0]))


def member_log_contributions(pop: SurrogatePopulation, log_h: NDArray[np.float64],
                             floor: float = 60.0) -> NDArray[np.float64] | None:
    """Per structural variant ``ln c_i = ln sum_j P_i(cell j) h_j`` on the law's cells.

    The population's expectation of a function of ``U`` (``h_j`` at cell ``j``, e.g. the
    POF ``E_Y[P_F(m Y u_j)]`` of an aircraft with ``U = u_j``) is the mean of the
    members' ``c_i``: the ``n`` variants are independent draws of the random structure, so
    ``sd(c) / sqrt(n)`` is the Monte Carlo error of the population over the structure and
    the Pareto k-hat of the ``c_i`` says whether a few variants carry it. The mass of a
    member above the table goes to the last cell, as in :attr:`SurrogatePopulation.law`.
    Only the cells where the population's ``P(cell) h`` is within ``floor + ln n`` nats of
    its largest are summed (a member's cell probability is at most ``n`` times the
    population's, so the rest is below ``e^-floor`` of the largest term for every
    member). None when the distribution has no per-member CDF (``member_logcdf``).

    Parameters
    ----------
    pop : SurrogatePopulation
    log_h : ndarray (n_cells,) or (k, n_cells)
        ``ln h_j`` at the cells of ``pop.law`` (``k`` functions at once).
    floor : float
        Nats below the largest term where cells are left out.

    Returns
    -------
    ndarray (n,) or (k, n)
    """
    from scipy import special

    from flutterrisk.reliability.airspeed import log1mexp

    dist = pop.distribution
    if not hasattr(dist, "member_logcdf"):
        return None
    e = pop.law.edges
    lh = np.atleast_2d(np.asarray(log_h, dtype=float))
    if lh.shape[1] != e.size - 1:
        raise InputError(f"log_h must have {e.size - 1} values (one per cell)")
    tot = pop.law.log_prob[None, :] + lh
    keep = np.any(tot > tot.max() - floor - math.log(pop.n), axis=0)
    j0, j1 = int(np.argmax(keep)), int(keep.size - np.argmax(keep[::-1]))  # cells j0..j1-1
    acc = np.full((lh.shape[0], pop.n), -np.inf)
    step = max(2, 2_000_000 // pop.n)
    prev: NDArray[np.float64] | None = None
    for s in range(j0, j1 + 1, step):
        lc = np.asarray(dist.member_logcdf(e[s:min(s + step, j1 + 1)]), dtype=float)  # (m, n)
        if prev is None:  # the mass below edge j0 into cell j0
            acc = np.logaddexp(acc, lc[0][None, :] + lh[:, j0, None])
            lc_all, c0 = lc, s
        else:
            lc_all, c0 = np.vstack([prev, lc]), s - 1
        lc_all = np.maximum.accumulate(lc_all, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            lp = lc_all[1:] + log1mexp(np.minimum(lc_all[:-1] - lc_all[1:], 0.0))
        lp = np.where(np.isfinite(lc_all[1:]), lp, -np.inf)  # (cells, n)
        cells = lh[:, c0:c0 + lp.shape[0]]  # (k, cells)
        acc = np.logaddexp(acc, special.logsumexp(lp[None, :, :] + cells[:, :, None], axis=1))
        prev = lc_all[-1:]
    assert prev is not None
    out = acc
    if j1 == e.size - 1:  # the mass above the table: its last cell (else left out: < e^-floor)
        with np.errstate(divide="ignore"):
            top = log1mexp(np.minimum(prev[0], 0.0))
        out = np.logaddexp(acc, top[None, :] + lh[:, j1 - 1, None])
    return np.asarray(out[0] if np.ndim(log_h) == 1 else out, dtype=float)


def population_from_deck(artifact: Any, deck: str, side_file: str | None, field_settings:
                         dict[str, Any], n: int, rng: np.random.Generator,
                         v_max: float | None = None) -> SurrogatePopulation:
    """:func:`surrogate_population` over ``n`` variants of the deck's random structure.

    Parameters
    ----------
    artifact : SurrogateArtifact
        The loaded artifact (:func:`flutterrisk.surrogates.artifact.load_surrogate`); its
        card's ``feature_names`` must equal the random-field model's, in order.
    deck, side_file : path
        The deck and its panel side file.
    field_settings : dict
        Random-field settings of the run store (``method``, ``energy``,
        ``n_kl_features``, ``distribution``: the store's ``field_settings`` attribute).
    n : int
        Structural variants.
    rng : numpy.random.Generator
        Random stream of the variants.
    v_max : float, optional
        Top of the analysed range (default the card's ``v_max``).

    Returns
    -------
    SurrogatePopulation
        The population over the ``n`` variants' feature vectors.
    """
    from flutterrisk.surrogates.artifact import check_features
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    ev = TailEvaluator(deck, damage="none", side_file=side_file, **field_settings)
    check_features(artifact.card, list(ev.feature_names))
    top = v_max if v_max is not None else artifact.card.get("v_max")
    if top is None:
        raise InputError("the artifact's card has no v_max: pass v_max")
    X = sample_structure_features(ev.field_model, n, rng)
    return surrogate_population(artifact.model, X, float(top))


__all__ = ["LOG_CDF_LOW", "N_CELLS", "SurrogatePopulation", "member_log_contributions",
           "population_from_deck",
           "sample_structure_features", "surrogate_population"]
