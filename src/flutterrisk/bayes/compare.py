"""One flight test on a fleet: Bayesian update of its POF vs the redesign Monte Carlo.

The METHOD.md sec. 5 procedure certifies a fleet on a test ``X_m >= 1`` and redesigns
it otherwise. For a fleet that passes its first test with measured ``X_m``, the
Bayesian posterior mean of the fleet POF (a new aircraft of the fleet, fixed
METHOD.md hyperparameters, :func:`flutterrisk.bayes.grid.grid_posterior`) is exactly
the conditional expectation of what the Monte Carlo procedure produces for the
untested aircraft of fleets certified by a first test at that ``X_m``; this module
computes both, bins the Monte Carlo fleets by ``X_m``, and optionally confirms one
point with the PyMC model.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.bayes.data import FleetData, FlightTest, Redesign
from flutterrisk.bayes.grid import grid_posterior
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED
from flutterrisk.reliability.flight_tests import (
    FlightTestPopulation,
    design_case,
    simulate_flight_tests,
)
from flutterrisk.reliability.pof import pof_aircraft

__all__ = [
    "CASES",
    "FiveCaseComparison",
    "OneTestComparison",
    "bayes_population_summary",
    "five_case_comparison",
    "fleet_history",
    "one_test_comparison",
    "plot_one_test_comparison",
    "population_history",
]


CASES = {"flaps_retracted": FLAPS_RETRACTED, "flaps_extended": FLAPS_EXTENDED}


def fleet_history(pop: FlightTestPopulation, fleet: int) -> FleetData:
    """The design history of one Monte Carlo fleet as Bayesian-model data.

    Every flight test of the fleet (aircraft renumbered 0, 1, ... in the order first
    flown), and after each failed test (``X_m < 1``) the redesign by ``1 / X_m`` the
    procedure applied; the last test certified the fleet.

    Parameters
    ----------
    pop : FlightTestPopulation
        The Monte Carlo population.
    fleet : int
        The fleet's index.

    Returns
    -------
    FleetData
        One fleet: its tests and redesigns.
    """
    log = pop.test_log
    if not log:
        raise InputError("the population has no test log (use simulate_flight_tests)")
    sel = np.nonzero(log["fleet"] == fleet)[0]
    if sel.size == 0:
        raise InputError(f"fleet {fleet} has no flight test in the population")
    slots: dict[int, int] = {}
    tests, redesigns = [], []
    for k in sel:
        a = slots.setdefault(int(log["aircraft"][k]), len(slots))
        d, v = int(log["design"][k]), float(log["value"][k])
        tests.append(FlightTest(0, a, v, design=d))
        if v < 1.0:
            redesigns.append(Redesign(0, d + 1, 1.0 / v))
    return FleetData(1, len(slots), tests, redesigns=redesigns,
                     measurement_error=pop.measurement_error,
                     test_speed_range=(1e-3, 1e3))


def population_history(pop: FlightTestPopulation, fleets: int | None = None) -> FleetData:
    """The design histories of the first ``fleets`` Monte Carlo fleets as one data set.

    Fleet ``j`` of the population is fleet ``j`` of the data; aircraft slots as in
    :func:`fleet_history`.

    Parameters
    ----------
    pop : FlightTestPopulation
        The Monte Carlo population.
    fleets : int, optional
        How many (default all).

    Returns
    -------
    FleetData
        Their tests and redesigns.
    """
    n = pop.prior.shape[0] if fleets is None else min(int(fleets), pop.prior.shape[0])
    hist = [fleet_history(pop, j) for j in range(n)]
    tests = [FlightTest(j, t.aircraft, t.value, design=t.design)
             for j, h in enumerate(hist) for t in h.tests]
    red = [Redesign(j, r.design, r.factor) for j, h in enumerate(hist) for r in h.redesigns]
    return FleetData(n, max(h.n_aircraft for h in hist), tests, redesigns=red,
                     measurement_error=pop.measurement_error, test_speed_range=(1e-3, 1e3))


@dataclass(frozen=True)
class FiveCaseComparison:
    """What :func:`five_case_comparison` returns.

    Attributes
    ----------
    settings : dict
        ``fleets``, ``aircraft`` (per fleet), ``replicates``, ``seed``, ``pymc_fleets``.
    cases : dict
        Per design case: ``prior``, the replicate bands of ``analysis_only``,
        ``flight_tested`` and ``bayes_flight_tested`` (``{quantity: band}``) and, with a
        PyMC check, ``pymc_check`` (redesigned fleets, diagnostics, sampler, seconds and
        per airspeed case the PyMC, grid and Monte Carlo mean POF).
    """

    settings: dict[str, int]
    cases: dict[str, dict[str, Any]]

    def to_dict(self) -> dict[str, Any]:
        """``{"settings", "cases"}`` (the former return value)."""
        return {"settings": self.settings, "cases": self.cases}


def five_case_comparison(
    n_fleets: int = 100,
    n_aircraft: int = 100,
    replicates: int = 20,
    seed: int = 0,
    pymc_fleets: int = 20,
    pymc_draws: int = 1000,
    n_jobs: int = 1,
) -> FiveCaseComparison:
    """Redesign Monte Carlo vs the Bayesian model of the same design histories, for the
    five METHOD.md design cases.

    Per case: the Monte Carlo flight-tested population and its Bayesian counterpart
    (:func:`bayes_population_summary`, exact grid, fixed hyperparameters) over
    ``replicates`` replicates (bands), and a PyMC check: the hierarchical model with
    the design histories of the first ``pymc_fleets`` fleets of one population
    (redesign factors ``1 / X_m``), sampled from the default start, its fleet-averaged
    posterior POF of the certified designs against the grid's for the same fleets.

    Parameters
    ----------
    n_fleets, n_aircraft : int
        Fleets and aircraft per fleet of each Monte Carlo population.
    replicates : int
        Populations per case (the bands).
    seed : int
        Seed of the populations and of the PyMC check.
    pymc_fleets : int
        Fleets in the PyMC check (0: no check).
    pymc_draws : int
        Draws per chain of the check.
    n_jobs : int
        Processes for the replicates.

    Returns
    -------
    FiveCaseComparison
        ``cases``: per design case the Monte Carlo and Bayesian bands and
        ``pymc_check``; and the settings.
    """
    from flutterrisk.bayes.model import HierarchicalPriors, build_fleet_model, sample_fleet_model
    from flutterrisk.reliability.flight_tests import DESIGN_CASES, flight_test_replicates

    reps = flight_test_replicates(replicates, n_fleets, n_aircraft, seed, "sd",
                                  bayes_population_summary, n_jobs).to_dict()
    cases: dict[str, dict[str, Any]] = {}
    for name, c in DESIGN_CASES.items():
        row: dict[str, Any] = {
            "prior": reps[name]["prior"],
            **{st: reps[name][st]["bands"]
               for st in ("analysis_only", "flight_tested", "bayes_flight_tested")}}
        if pymc_fleets:
            pop = simulate_flight_tests(c, pymc_fleets, n_aircraft, rng=seed)
            data = population_history(pop)
            grid = [grid_posterior(fleet_history(pop, j), 0, c.y_mean, c.y_std, c.cov_x,
                                   c.margin) for j in range(data.n_fleets)]
            model = build_fleet_model(data, HierarchicalPriors(c.y_mean, c.y_std, c.cov_x,
                                                               False), c.margin)
            fp = sample_fleet_model(model, draws=pymc_draws, tune=1000, chains=2, seed=seed)
            post = fp.idata.posterior
            chk: dict[str, Any] = {"redesigned_fleets": int((pop.n_redesigns > 0).sum()),
                                   "diagnostics": {k: v for k, v in fp.diagnostics.to_dict().items()
                                                   if k != "var_names"},
                                   "sampler": fp.sampler, "seconds": fp.seconds}
            for key in CASES:
                draws = np.asarray(post[f"pof_{key}"].mean("fleet")).ravel()
                chk[key] = {"pymc_mean": float(draws.mean()),
                            "pymc_mcse": float(fp.diagnostics.pof[f"pof_{key}"]
                                               ["max_rel_mcse"] * draws.mean()),
                            "grid_mean": float(np.mean([g.pof[key]["mean"] for g in grid])),
                            "mc_mean": float(np.mean(pof_aircraft(pop.posterior, CASES[key],
                                                                  c.margin)))}
            row["pymc_check"] = chk
        cases[name] = row
    return FiveCaseComparison({"fleets": n_fleets, "aircraft": n_aircraft,
                               "replicates": replicates, "seed": seed,
                               "pymc_fleets": pymc_fleets}, cases)


def bayes_population_summary(
    pop: FlightTestPopulation, n_grid: int = 301
) -> dict[str, dict[str, float]]:
    """Bayesian counterpart of the flight-tested population of a redesign Monte Carlo.

    For every fleet, the exact (grid) posterior of its systemic ratio given its whole
    design history (:func:`fleet_history`, fixed METHOD.md hyperparameters), and the
    posterior predictive of a new aircraft of its certified design: mean ``E[F Y]``,
    second moment ``E[(F Y)^2] (1 + COV_X^2)``, POF ``E[P(F Y)]``. Averaged over the
    fleets this is the population the procedure certifies, with the aircraft-level
    Monte Carlo noise integrated out (by the law of total expectation its mean equals
    the Monte Carlo population's up to the 1 / M share of tested aircraft). ``n_grid``
    301: the same numbers as 2001 points to 1e-13 relative on the 1.25-margin case.

    Parameters
    ----------
    pop : FlightTestPopulation
        A redesign Monte Carlo population (its fleets' design histories).
    n_grid : int
        Points of each fleet's ``Y`` grid.

    Returns
    -------
    dict
        ``{"bayes_flight_tested": {"mean", "cov", "pof_flaps_retracted",
        "pof_flaps_extended"}}``.
    """
    c = pop.case
    air = pop.airspeed
    m1 = m2 = 0.0
    pof = {"flaps_retracted": 0.0, "flaps_extended": 0.0}
    n = pop.prior.shape[0]
    for j in range(n):
        data = fleet_history(pop, j)
        g = grid_posterior(data, 0, c.y_mean, c.y_std, c.cov_x, c.margin,
                           air["flaps_retracted"], air["flaps_extended"], n_grid=n_grid)
        dy = g.y[1] - g.y[0]
        ey = float(np.sum(g.density * g.y) * dy) * g.factor
        ey2 = float(np.sum(g.density * g.y**2) * dy) * g.factor**2
        m1 += ey / n
        m2 += ey2 * (1.0 + c.cov_x**2) / n
        for k in pof:
            pof[k] += g.pof[k]["mean"] / n
    return {"bayes_flight_tested": {
        "mean": m1, "cov": math.sqrt(max(m2 - m1**2, 0.0)) / m1,
        "pof_flaps_retracted": pof["flaps_retracted"],
        "pof_flaps_extended": pof["flaps_extended"]}}


@dataclass(frozen=True)
class OneTestComparison:
    """What :func:`one_test_comparison` returns (POFs dimensionless, ``X_m`` in units of
    ``V_DFS``).

    Attributes
    ----------
    case : str
        The design case's name.
    population : dict
        The Monte Carlo population: ``fleets``, ``aircraft``, ``seed``.
    first_pass_fraction : float
        Share of the fleets certified by their first test.
    prior_pof : dict
        Per airspeed case: the analysis-only (prior) POF.
    posterior_y : dict
        ``x_m`` (the fine grid of measured values) and the posterior ``mean`` and ``sd``
        of ``Y`` at each.
    mc : dict
        Per airspeed case: the Monte Carlo ``flight_tested`` POF and that of the
        untested aircraft of ``first_pass_fleets`` and of ``redesigned_fleets``.
    bins : list of dict
        Per ``X_m`` bin: ``x_m_low``, ``x_m_high``, ``n_fleets`` and per airspeed case
        the MC mean POF (``mc_mean``), its standard error (``mc_se``) and the Bayes mean
        POF over the bin's measured values (``bayes_mean``).
    curve : dict
        ``x_m`` and per airspeed case the Bayes posterior ``mean``, ``ci_low``,
        ``ci_high`` (90 %) of the POF on that grid.
    pymc_check : dict or None
        The PyMC model at one measured value against the grid (None: not run, and not
        in :meth:`to_dict`).
    """

    case: str
    population: dict[str, int]
    first_pass_fraction: float
    prior_pof: dict[str, float]
    posterior_y: dict[str, list[float]]
    mc: dict[str, dict[str, float]]
    bins: list[dict[str, Any]]
    curve: dict[str, Any]
    pymc_check: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the former return value, in this order; ``pymc_check``
        only when run)."""
        out: dict[str, Any] = {
            "case": self.case, "population": self.population,
            "first_pass_fraction": self.first_pass_fraction, "prior_pof": self.prior_pof,
            "posterior_y": self.posterior_y, "mc": self.mc, "bins": self.bins,
            "curve": self.curve}
        if self.pymc_check is not None:
            out["pymc_check"] = self.pymc_check
        return out


def one_test_comparison(
    case: str = "metal_unconservative",
    n_fleets: int = 20_000,
    n_aircraft: int = 20,
    seed: int = 0,
    bins: np.ndarray | None = None,
    pymc_at: float | None = 1.02,
    pymc_draws: int = 1000,
    n_curve: int = 61,
) -> OneTestComparison:
    """Bayesian posterior POF after one passing test vs the Monte Carlo redesign procedure.

    Parameters
    ----------
    case : str
        Design case of METHOD.md sec. 5.
    n_fleets, n_aircraft : int
        Monte Carlo population (many fleets, so that each ``X_m`` bin holds hundreds).
    seed : int
        Random seed (Monte Carlo and PyMC).
    bins : array, optional
        Edges of the ``X_m`` bins (default 1.00 .. 1.20 by 0.02).
    pymc_at : float or None
        Measured value at which the PyMC model is sampled as a check (None: skip).
    pymc_draws : int
        Draws per chain of that check (2 chains).
    n_curve : int
        Points of the Bayes curve over the bin range (interpolated for the bins).

    Returns
    -------
    OneTestComparison
        ``prior_pof``, ``mc`` (overall flight-tested POF, first-pass and redesigned
        fleets), ``bins`` (per bin: count, MC mean POF and standard error, Bayes mean
        POF averaged over the bin's measured values), ``curve`` (Bayes posterior
        mean / 90 % interval on a fine ``X_m`` grid) and ``pymc_check``.
    """
    c = design_case(case)
    bins = np.round(np.arange(1.0, 1.2001, 0.02), 10) if bins is None else np.asarray(bins)
    pop = simulate_flight_tests(c, n_fleets, n_aircraft, rng=seed)
    mask = np.ones_like(pop.prior, dtype=bool)
    mask[np.arange(pop.prior.shape[0]), pop.first_aircraft] = False
    first_pass = pop.n_redesigns == 0
    xm_grid = np.linspace(bins[0], bins[-1], n_curve)
    curve: dict[str, Any] = {"x_m": xm_grid.tolist()}
    prior = grid_posterior(FleetData(1, 1), 0, c.y_mean, c.y_std, c.cov_x, c.margin)
    posts = [grid_posterior(FleetData(1, 1, [FlightTest(0, 0, float(v))]), 0, c.y_mean,
                            c.y_std, c.cov_x, c.margin) for v in xm_grid]
    mc: dict[str, dict[str, float]] = {}
    bins_out: list[dict[str, Any]] = []
    for key, g in CASES.items():
        pf = pof_aircraft(pop.posterior, g, c.margin)
        fleet_pof_untested = np.sum(pf * mask, axis=1) / mask.sum(axis=1)
        mc[key] = {
            "flight_tested": float(np.mean(pf)),
            "first_pass_fleets": float(np.mean(fleet_pof_untested[first_pass])),
            "redesigned_fleets": float(np.mean(fleet_pof_untested[~first_pass])),
        }
        curve[key] = {
            "mean": [p.pof[key]["mean"] for p in posts],
            "ci_low": [p.pof[key]["ci_low"] for p in posts],
            "ci_high": [p.pof[key]["ci_high"] for p in posts],
        }
    xm = pop.first_measurement
    for lo, hi in itertools.pairwise(bins):
        sel = first_pass & (xm >= lo) & (xm < hi)
        row: dict[str, Any] = {"x_m_low": float(lo), "x_m_high": float(hi),
                               "n_fleets": int(sel.sum())}
        for key, g in CASES.items():
            pf = pof_aircraft(pop.posterior[sel], g, c.margin)
            fp = np.sum(pf * mask[sel], axis=1) / mask[sel].sum(axis=1)
            bayes = np.interp(xm[sel], xm_grid, curve[key]["mean"])
            row[key] = {
                "mc_mean": float(fp.mean()) if fp.size else math.nan,
                "mc_se": float(fp.std(ddof=1) / math.sqrt(fp.size)) if fp.size > 1 else math.nan,
                "bayes_mean": float(bayes.mean()) if fp.size else math.nan,
            }
        bins_out.append(row)
    pymc_check = None
    if pymc_at is not None:
        from flutterrisk.bayes.model import (
            HierarchicalPriors,
            build_fleet_model,
            sample_fleet_model,
        )

        data = FleetData(1, 1, [FlightTest(0, 0, float(pymc_at))])
        model = build_fleet_model(data, HierarchicalPriors(c.y_mean, c.y_std, c.cov_x, False),
                                  c.margin)
        fp_ = sample_fleet_model(model, draws=pymc_draws, tune=1000, chains=2, seed=seed)
        gp = grid_posterior(data, 0, c.y_mean, c.y_std, c.cov_x, c.margin)
        s = fp_.fleet_summary(0).to_dict()
        pymc_check = {
            "x_m": pymc_at,
            "pymc": {"y_mean": s["y"]["mean"], "y_sd": s["y"]["sd"],
                     **{k: s[f"pof_{k}"] for k in CASES}},
            "grid": {"y_mean": gp.mean, "y_sd": gp.sd, **{k: gp.pof[k] for k in CASES}},
            "diagnostics": {k: v for k, v in fp_.diagnostics.to_dict().items()
                            if k != "var_names"},
            "sampler": fp_.sampler,
        }
    return OneTestComparison(
        case=c.name, population={"fleets": n_fleets, "aircraft": n_aircraft, "seed": seed},
        first_pass_fraction=float(first_pass.mean()),
        prior_pof={k: prior.pof[k]["prior_mean"] for k in CASES},
        posterior_y={"x_m": xm_grid.tolist(), "mean": [p.mean for p in posts],
                     "sd": [p.sd for p in posts]},
        mc=mc, bins=bins_out, curve=curve, pymc_check=pymc_check)


def plot_one_test_comparison(res: OneTestComparison, path: str | Path) -> Path:
    """POF vs measured ``X_m``: Bayes curve with 90 % band, MC bins, prior and MC levels.

    Parameters
    ----------
    res : OneTestComparison
        :func:`one_test_comparison`'s result.
    path : str or Path
        The PNG to write.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4))
    x = np.asarray(res.curve["x_m"])
    for ax, key in zip(axes, CASES):
        cv = res.curve[key]
        ax.fill_between(x, cv["ci_low"], cv["ci_high"], alpha=0.2, label="Bayes 90 % interval")
        ax.plot(x, cv["mean"], lw=1.8, label="Bayes posterior mean (grid)")
        mids = [(b["x_m_low"] + b["x_m_high"]) / 2 for b in res.bins]
        ax.errorbar(mids, [b[key]["mc_mean"] for b in res.bins],
                    yerr=[2 * b[key]["mc_se"] for b in res.bins], fmt="o", ms=4,
                    label="MC fleets certified at this X_m (+-2 se)")
        ax.axhline(res.prior_pof[key], color="k", ls=":", label="analysis only (prior)")
        ax.axhline(res.mc[key]["flight_tested"], color="r", ls="--",
                   label="MC redesign, all flight-tested fleets")
        if res.pymc_check is not None:
            p = res.pymc_check["pymc"][key]
            ax.errorbar([res.pymc_check["x_m"]], [p["mean"]],
                        yerr=[[p["mean"] - p["ci_low"]], [p["ci_high"] - p["mean"]]],
                        fmt="s", color="g", label="PyMC NUTS (90 % interval)")
        ax.set_yscale("log")
        ax.set_xlabel("measured X_m of the one flight test (units of V_DFS)")
        ax.set_ylabel(f"fleet POF, {key.replace('_', ' ')}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(f"One flight test: Bayesian update vs redesign Monte Carlo ({res.case})",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
