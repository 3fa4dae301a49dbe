"""The fleet stage as a library call: the fleet's POF prior and posterior (issue 22 sec. 4).

:func:`x_population` chooses ``U`` of ``X = Y U`` for the fleet, life and margins stages
(the surrogate's predictive population, the runs' KDE or METHOD.md's Normal);
:func:`fleet_grid` is the quadrature of the tested fleet over it (once per job, shared by
the life stage); :func:`fleet_pof` is the fleet stage: the headline POFs, the Monte Carlo
of METHOD.md sec. 5 with its replicate band, the PyMC posterior with its diagnostics, the
runs' KDE as a labelled comparison. Each returns a frozen dataclass whose ``to_dict()`` is
the job's ``summary.json`` entry (docs/DESIGN.md "The job as library calls").
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from flutterrisk.bayes.fleet_case import FleetCase, FleetCaseResult, run_fleet_case
from flutterrisk.bayes.grid import GridPosterior, TabulatedX, XPopulation
from flutterrisk.errors import InputError
from flutterrisk.reliability.flight_tests import DesignCase
from flutterrisk.reliability.gridlaw import GridLaw

if TYPE_CHECKING:
    from flutterrisk.surrogates.population import SurrogatePopulation

__all__ = ["HEADLINE_AIRSPEED", "FleetGrid", "FleetHeadline", "FleetPof", "JobXPopulation",
           "McBand", "PopulationError", "fleet_grid", "fleet_headline", "fleet_pof",
           "mc_band", "population_error", "x_population"]

#: the airspeed case of the headline (the design's flaps-retracted life, [E7])
HEADLINE_AIRSPEED = "flaps_retracted"


def _quiet(msg: str) -> None:
    """No progress messages."""


@dataclass(frozen=True)
class JobXPopulation:
    """``U`` of ``X = Y U`` for every stage (docs/DESIGN.md "The surrogate's population and
    Y in every stage").

    Attributes
    ----------
    name : str
        ``"surrogate"``, ``"runs_kde"`` or ``"normal"``.
    xpop : XPopulation
        The fleet's :class:`~flutterrisk.bayes.grid.XPopulation` of ``U``.
    law : GridLaw
        The :class:`~flutterrisk.reliability.gridlaw.GridLaw` of ``U`` (dimensionless,
        mean 1) the life and margins stages sample.
    kde : TabulatedX
        The runs' Gaussian KDE population, the labelled comparison.
    pop : SurrogatePopulation or None
        The surrogate's population (``name == "surrogate"``).
    summary : dict
        ``fleet.x_population`` of summary.json.
    """

    name: str
    xpop: XPopulation
    law: GridLaw
    kde: TabulatedX
    pop: SurrogatePopulation | None
    summary: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """``fleet.x_population`` of summary.json."""
        return self.summary


def x_population(which: str, ds: Any, *, v_dive: float, cov_x: float, artifact: Path,
                 deck: Path, side_file: Path, population_size: int, seed: int,
                 say: Callable[[str], None] = _quiet) -> JobXPopulation:
    """``U`` of ``X = Y U`` for the fleet, life and margins stages.

    Parameters
    ----------
    which : {"auto", "surrogate", "runs_kde", "normal"}
        ``fleet.x_population``; ``"auto"``: the surrogate when ``artifact`` exists, else
        the Normal.
    ds : xarray.Dataset
        The run store (``flutter_speed`` per run, deck velocity units; attributes
        ``v_max``, ``field_settings``).
    v_dive : float
        Dive speed V_D (deck velocity units).
    cov_x : float
        COV of the Normal population (dimensionless; used by ``"normal"``).
    artifact, deck, side_file : Path
        The surrogate artifact folder, the deck and its panel side file.
    population_size : int
        Structural variants of the surrogate's population.
    seed : int
        Seed of the population's feature draws.
    say : callable
        Progress messages.

    Returns
    -------
    JobXPopulation
    """
    from flutterrisk.bayes.grid import NormalX, TabulatedX
    from flutterrisk.reliability.distributions import Empirical, Normal
    from flutterrisk.reliability.gridlaw import GridLaw

    want = which
    if want == "auto":
        want = "surrogate" if artifact.exists() else "normal"
    v = ds["flutter_speed"].values
    v = v[np.isfinite(v)]
    v_d = v_dive
    runs_mean = float(np.mean(v))
    runs = {"n": int(v.size), "mean_over_vd": runs_mean / v_d,
            "cov": float(np.std(v, ddof=1) / runs_mean), "lowest_over_vd": float(v.min()) / v_d}
    kde_law = GridLaw.tabulate(Empirical(v / runs_mean, smooth="kde"), float(v.max()) / runs_mean
                               + 0.3)
    kde = TabulatedX(kde_law, "runs_kde", tail_cut=float(v.min()) / runs_mean)
    if want == "surrogate":
        from flutterrisk.surrogates.artifact import load_surrogate
        from flutterrisk.surrogates.population import population_from_deck

        if not artifact.exists():
            raise InputError(f"fleet.x_population = 'surrogate' but surrogate.artifact "
                             f"{str(artifact)!r} does not exist")
        art = load_surrogate(artifact)
        v_max = art.card.get("v_max") or ds.attrs.get("v_max")
        v_max_source = "the analysed top speed (card or store v_max)"
        if v_max is None or not math.isfinite(float(v_max)):
            # a deck without a matched-point range: the table's top at twice the highest
            # run (its mass above, p_no_crossing, flutters far beyond any POF)
            v_max = 2.0 * float(v.max())
            v_max_source = "twice the highest run (the deck states no analysed top speed)"
        say(f"  surrogate population: {population_size} structural variants")
        pop = population_from_deck(art, str(deck), str(side_file),
                                   json.loads(str(ds.attrs.get("field_settings", "{}"))),
                                   population_size, np.random.default_rng(seed),
                                   v_max=float(v_max))
        cut = float(v.min()) / pop.scale
        summary = {"name": want, **pop.to_dict(v_d), "v_max_source": v_max_source,
                   "seed": seed,
                   "u_lowest_run": cut, "runs": runs,
                   "description": "the shipped surrogate's predictive population "
                                  "over the deck's random structure (no flutter "
                                  "solve), normalised to its mean"}
        return JobXPopulation(want, TabulatedX(pop.law, "surrogate", tail_cut=cut), pop.law,
                              kde, pop, summary)
    if want == "runs_kde":
        summary = {"name": want, "runs": runs, "u_lowest_run": kde.tail_cut,
                   "description": "Gaussian KDE of the runs / their mean"}
        return JobXPopulation(want, kde, kde_law, kde, None, summary)
    cov = float(cov_x)
    summary = {"name": want, "cov": cov, "runs": runs,
               "description": "METHOD.md sec. 4: X | Y ~ N(Y, (COV Y)^2)"}
    return JobXPopulation(want, NormalX(cov), GridLaw.tabulate(Normal(1.0, cov), 1.0 + 40 * cov),
                          kde, None, summary)


@dataclass(frozen=True)
class FleetGrid:
    """The fleet stage's quadrature of the tested fleet (once per job, shared by the life
    stage).

    Attributes
    ----------
    case : DesignCase
        The design case.
    fleet_case : FleetCase
        The :func:`~flutterrisk.bayes.fleet_case.run_fleet_case` input.
    result : FleetCaseResult
        ``run_fleet_case`` method ``"grid"``'s result (prior and posterior POFs).
    posterior : GridPosterior
        The grid posterior of the tested fleet's ``Y``.
    """

    case: DesignCase
    fleet_case: FleetCase
    result: FleetCaseResult
    posterior: GridPosterior


def fleet_grid(case: DesignCase, fleet_case: FleetCase, xpop: JobXPopulation
               ) -> FleetGrid:
    """The grid posterior of the tested fleet's ``Y`` over the job's X population, and POFs.

    ``run_fleet_case`` method grid; METHOD.md's Normal when ``xpop.name`` is
    ``"normal"``.

    Parameters
    ----------
    case : DesignCase
        The design case.
    fleet_case : FleetCase
        The :func:`~flutterrisk.bayes.fleet_case.run_fleet_case` input.
    xpop : JobXPopulation
        The job's X population.

    Returns
    -------
    FleetGrid
        The case, the input, the grid result and the grid posterior.
    """
    xp = None if xpop.name == "normal" else xpop.xpop
    keep: dict[str, Any] = {}
    res = run_fleet_case(fleet_case, method="grid", x_population=xp, keep_grid=keep)
    return FleetGrid(case, fleet_case, res, keep["grid"])


# what :func:`population_error` says besides the numbers
_POPULATION_ERROR_NOTE = ("mean and error of the POF over the population's structural "
                         "variants (independent draws of the random structure), Y's "
                         "law held fixed")


@dataclass(frozen=True)
class PopulationError:
    """One ``Y`` law's entry of :func:`population_error`: the POF's Monte Carlo error over
    the population's structural variants.

    Attributes
    ----------
    mean : float
        The POF (mean over the structural variants, dimensionless).
    mcse : float
        Its Monte Carlo standard error.
    rel_mcse : float or None
        ``mcse / mean``; None when not finite (a zero mean).
    pareto_k : float or None
        Pareto k-hat of the variants' contributions (None: not finite).
    resolved : bool
        The mean is resolved (:func:`flutterrisk.reliability.tails.mean_resolution`).
    n_structures : int
        The population's structural variants.
    note : str
        What the numbers are.
    """

    mean: float
    mcse: float
    rel_mcse: float | None
    pareto_k: float | None
    resolved: bool
    n_structures: int
    note: str = _POPULATION_ERROR_NOTE

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (the former entry, in this order)."""
        return {"mean": self.mean, "mcse": self.mcse, "rel_mcse": self.rel_mcse,
                "pareto_k": self.pareto_k, "resolved": self.resolved,
                "n_structures": self.n_structures, "note": self.note}


def population_error(xpop: JobXPopulation, laws: Mapping[str, tuple[np.ndarray, np.ndarray]],
                     margin: float) -> dict[str, PopulationError | None]:
    """The population's Monte Carlo error over its structural variants, per ``Y`` law.

    Parameters
    ----------
    xpop : JobXPopulation
        The job's X population.
    laws : mapping
        ``{name: (nodes, log weights)}`` of ``Y`` (units of ``m V_D``).
    margin : float
        The certification margin.

    Returns
    -------
    dict
        Per law (the names of ``laws``): its :class:`PopulationError` (the POF's
        ``mean``, ``mcse``, ``rel_mcse``, ``pareto_k``, ``resolved``, ``n_structures``,
        ``note``); None per law without a surrogate population.
    """
    from flutterrisk.bayes.grid import log_cell_pof
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.reliability.tails import mean_resolution
    from flutterrisk.surrogates.population import member_log_contributions

    pop = xpop.pop
    out: dict[str, PopulationError | None] = dict.fromkeys(laws)
    if pop is None:
        return out
    lh = np.stack([log_cell_pof(pop.law, y, lw, FLAPS_RETRACTED, margin)
                   for y, lw in laws.values()])
    c = member_log_contributions(pop, lh)
    if c is None:
        return out
    for name, ci in zip(laws, c, strict=True):
        r = mean_resolution(ci)
        out[name] = PopulationError(mean=r.mean, mcse=r.mcse, rel_mcse=r.rel_mcse,
                                    pareto_k=r.pareto_k, resolved=r.resolved,
                                    n_structures=pop.n)
    return out


@dataclass(frozen=True)
class McBand:
    """What :func:`mc_band` returns: the replicate band of each Monte Carlo quantity.

    Each stage maps a quantity of
    :meth:`~flutterrisk.reliability.flight_tests.FlightTestPopulation.summary` (``mean``,
    ``cov``, ``pof_flaps_retracted``, ...) to its band
    (:func:`flutterrisk.reliability.flight_tests.band`: ``mean``, ``q05``, ``q50``,
    ``q95``).

    Attributes
    ----------
    analysis_only : dict
        Before the flight tests.
    flight_tested : dict
        After the flight tests and redesigns.
    """

    analysis_only: dict[str, dict[str, float]]
    flight_tested: dict[str, dict[str, float]]

    def to_dict(self) -> dict[str, Any]:
        """``{stage: {quantity: band}}`` (the former return value)."""
        return {"analysis_only": self.analysis_only, "flight_tested": self.flight_tested}


def mc_band(case: DesignCase, *, fleets: int, aircraft: int, measurement_error: float,
            replicates: int, seed: int) -> McBand:
    """5-95 % band of METHOD.md sec. 5's Monte Carlo POFs over independent populations.

    Parameters
    ----------
    case : DesignCase
        The design case.
    fleets, aircraft : int
        ``N`` fleets of ``M`` aircraft per population.
    measurement_error : float
        SD of the relative flight-test error.
    replicates : int
        Populations (seeds spawned from ``seed``).
    seed : int
        Root seed.

    Returns
    -------
    McBand
        Per stage ``{quantity: band}`` (:func:`flutterrisk.reliability.flight_tests.band`).
    """
    from flutterrisk.reliability.flight_tests import band, simulate_flight_tests

    reps: dict[str, dict[str, list[float]]] = {}
    for ss in np.random.SeedSequence(seed).spawn(replicates):
        pop = simulate_flight_tests(case, fleets, aircraft, np.random.default_rng(ss),
                                    measurement_error=measurement_error)
        for stage, row in pop.summary().to_dict().items():
            for q, v in row.items():
                if q != "resolution":  # the floats; resolution is per population
                    reps.setdefault(stage, {}).setdefault(q, []).append(float(v))
    bands = {stage: {q: band(v).to_dict() for q, v in row.items()}
             for stage, row in reps.items()}
    return McBand(analysis_only=bands["analysis_only"], flight_tested=bands["flight_tested"])


@dataclass(frozen=True)
class FleetPof:
    """The fleet stage's result: ``to_dict()`` is ``fleet`` of summary.json.

    ``population`` and ``idata`` are what its figures draw besides.

    Attributes
    ----------
    headline : FleetHeadline
        ``fleet.headline`` (:func:`fleet_headline`; its ``to_dict()``).
    x_population : JobXPopulation
        The job's X population (``fleet.x_population``: its ``to_dict()``).
    comparison : dict
        The runs' KDE as X population, a labelled comparison.
    case : DesignCase
        The design case (``fleet.design_case`` with ``y_scaling`` and ``cov_x_source``).
    y_scaling : str
        How Y was scaled to the design margin (``fleet.y_scaling``).
    cov_x_source : str
        ``"virtual_tests"`` or ``"config"``.
    tests : list of dict
        The tested fleet's flight tests as configured.
    monte_carlo : dict
        METHOD.md sec. 5 Monte Carlo: population size, seed, POFs before and after the
        flight tests, tests per fleet, redesigned share, the replicate ``bands``.
    grid, bayes : FleetCaseResult
        ``run_fleet_case`` methods ``"grid"`` and ``"bayes"`` on the tested fleet.
    diagnostics_table : list of dict
        ArviZ summary rows (``variable``, ``mean``, ``sd``, ``r_hat``, ``ess_bulk``,
        ``ess_tail``).
    posterior_netcdf : str
        The PyMC posterior's file.
    population : FlightTestPopulation
        The METHOD.md sec. 5 Monte Carlo population.
    idata : xarray.DataTree
        The PyMC posterior.
    """

    headline: FleetHeadline
    x_population: JobXPopulation
    comparison: dict[str, Any]
    case: DesignCase
    y_scaling: str
    cov_x_source: str
    tests: list[dict[str, Any]]
    monte_carlo: dict[str, Any]
    grid: FleetCaseResult
    bayes: FleetCaseResult
    diagnostics_table: list[dict[str, Any]]
    posterior_netcdf: str
    population: Any = field(repr=False)
    idata: Any = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """``fleet`` of summary.json."""
        c, g, bd = self.case, self.grid, self.bayes.to_dict()
        return {
            "headline": self.headline.to_dict(),
            "x_population": self.x_population.to_dict(),
            "comparison": self.comparison,
            "design_case": {"y_mean": c.y_mean, "y_std": c.y_std, "cov_x": c.cov_x,
                            "y_scaling": self.y_scaling, "certification_margin": c.margin,
                            "cov_x_source": self.cov_x_source, "description": c.description},
            "tests": self.tests,
            "monte_carlo": self.monte_carlo,
            "grid": {"prior_pof": g.prior_pof, "prior_pof_method": g.prior_pof_method,
                     "posterior": g.posterior},
            "bayes": {k: bd[k] for k in ("prior_pof", "prior_pof_method", "posterior",
                                          "diagnostics", "sampler",
                                          "sampling_seconds", "certified_design_factor")
                      if k in bd},
            "diagnostics_table": self.diagnostics_table,
            "posterior_netcdf": self.posterior_netcdf,
        }


def fleet_pof(grid: FleetGrid, xpop: JobXPopulation, *, tests: Sequence[Mapping[str, Any]],
              fleets: int, aircraft: int, measurement_error: float, replicates: int,
              y_scaling: str, cov_x_source: str, seed: int, netcdf: Path,
              say: Callable[[str], None] = _quiet) -> FleetPof:
    """The fleet stage: POF of the untested and of the tested fleet.

    Parameters
    ----------
    grid : FleetGrid
        From :func:`fleet_grid` (the design case, its ``run_fleet_case`` config and the
        grid posterior).
    xpop : JobXPopulation
        From :func:`x_population`.
    tests : sequence of dict
        The tested fleet's flight tests (``fleet.tests``).
    fleets, aircraft : int
        Monte Carlo population size (METHOD.md sec. 5).
    measurement_error : float
        Flight-test measurement error (relative).
    replicates : int
        Monte Carlo replicates of the 5-95 % band.
    y_scaling : str
        How Y was scaled to the design margin (``fleet.y_scaling``; reported).
    cov_x_source : str
        ``"virtual_tests"`` or ``"config"`` (reported).
    seed : int
        Stage seed (the Monte Carlo uses it, the band ``seed + 1``).
    netcdf : Path
        Where the PyMC posterior is written.
    say : callable
        Progress messages.

    Returns
    -------
    FleetPof
    """
    import arviz as az

    from flutterrisk.bayes import compat
    from flutterrisk.bayes.grid import prior_pof_quadrature
    from flutterrisk.life.systemic import YLaw
    from flutterrisk.reliability.flight_tests import simulate_flight_tests

    case, fc, res, gp = grid.case, grid.fleet_case, grid.result, grid.posterior
    pop = simulate_flight_tests(case, fleets, aircraft, rng=seed,
                                measurement_error=measurement_error)
    mc = pop.summary().to_dict()
    band = mc_band(case, fleets=fleets, aircraft=aircraft, measurement_error=measurement_error,
                   replicates=replicates, seed=seed + 1)
    # the population's error over its structural variants, prior and posterior
    yl = YLaw.normal(case.y_mean, case.y_std)
    sup = gp.density > 1e-18 * gp.density.max()
    dy = float(gp.y[1] - gp.y[0])
    err = population_error(xpop, {"prior": (yl.y, np.log(yl.density * yl.dy)),
                                  "posterior": (gp.y[sup] * gp.factor,
                                                np.log(gp.density[sup] * dy))}, case.margin)
    # the runs' KDE: a labelled comparison, never the headline
    kde = xpop.kde
    kgp = run_fleet_case(fc, method="grid", x_population=kde) if xpop.name != "runs_kde" \
        else res
    comparison = {"runs_kde": {
        "prior_pof": prior_pof_quadrature(case.y_mean, case.y_std, kde).value
        if xpop.name != "runs_kde" else _got(res.prior_pof)[HEADLINE_AIRSPEED],
        "posterior_pof_mean": _got(kgp.posterior)[f"pof_{HEADLINE_AIRSPEED}"]["mean"],
        "note": "Gaussian KDE of the runs / their mean as X | Y: its tail below the lowest "
                "run is the kernel's, not data (comparison only)"}}
    say("  PyMC fleet model (NUTS)")
    bayes = run_fleet_case(fc, method="bayes", netcdf=netcdf)
    idata = az.from_netcdf(str(netcdf))
    post = idata.posterior
    names = [v for v in ("y", "y_certified", "x", "pof_flaps_retracted", "pof_flaps_extended")
             if v in post]
    summ: Any = compat.summary(idata, names)  # a DataFrame
    diag_rows = [{"variable": str(idx), **{c: float(summ.loc[idx, c]) for c in
                  ("mean", "sd", "r_hat", "ess_bulk", "ess_tail") if c in summ.columns}}
                 for idx in summ.index]
    return FleetPof(
        headline=fleet_headline(res, bayes, mc, err, xpop), x_population=xpop,
        comparison=comparison, case=case, y_scaling=y_scaling, cov_x_source=cov_x_source,
        tests=[dict(t) for t in tests],
        monte_carlo={"fleets": fleets, "aircraft": aircraft, "seed": seed,
                     **mc, "tests_per_fleet": float(pop.n_tests.mean()),
                     "redesigned_fraction": float((pop.n_redesigns > 0).mean()),
                     "replicates": replicates, "bands": band.to_dict()},
        grid=res, bayes=bayes, diagnostics_table=diag_rows, posterior_netcdf=str(netcdf),
        population=pop, idata=idata)


def _got(value: dict[str, Any] | None) -> dict[str, Any]:
    """A grid/bayes field of a :class:`FleetCaseResult` (never None for those methods)."""
    if value is None:
        raise InputError("a fleet result of method grid or bayes was expected (its prior "
                         "POF and posterior are missing)")
    return value


@dataclass(frozen=True)
class FleetHeadline:
    """What :func:`fleet_headline` returns: ``fleet.headline`` of summary.json.

    POFs are dimensionless, for the airspeed case :data:`HEADLINE_AIRSPEED`.

    Attributes
    ----------
    airspeed : str
        The airspeed case.
    x_population : str
        The job's X population (``"surrogate"``, ``"runs_kde"``, ``"normal"``).
    prior_pof : dict
        The untested fleet's POF: ``value`` and ``method``.
    posterior_pof : dict
        The tested fleet's posterior mean POF: ``mean``, ``mcse``, ``pareto_k``,
        ``median``, ``ci_low``, ``ci_high``, ``method``, ``reliable``, ``ci`` (and
        ``mcse_source`` with a population error).
    posterior_pof_draws : dict
        The PyMC model's draws as a cross-check (their statistics, ``z_mcse``,
        ``exact_grid`` and the ``model``).
    monte_carlo_cross_check : dict
        METHOD.md sec. 5 Monte Carlo per stage (``analysis_only``, ``flight_tested``):
        ``value``, ``resolved``, ``pareto_k``, ``rel_mcse``, ``model``.
    population_error : dict or None
        :func:`population_error` of the prior and posterior (None: not given, and not
        in :meth:`to_dict`).
    far_tail : dict or None
        ``u_lowest_run``, ``prior_fraction``, ``posterior_fraction`` (share of each POF
        from ``U`` below the lowest run) and ``note`` (None: not available, and not in
        :meth:`to_dict`).
    """

    airspeed: str
    x_population: str
    prior_pof: dict[str, Any]
    posterior_pof: dict[str, Any]
    posterior_pof_draws: dict[str, Any]
    monte_carlo_cross_check: dict[str, dict[str, Any]]
    population_error: Mapping[str, PopulationError | None] | None = None
    far_tail: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """``fleet.headline`` of summary.json (the former return value, in this order)."""
        out: dict[str, Any] = {
            "airspeed": self.airspeed, "x_population": self.x_population,
            "prior_pof": self.prior_pof, "posterior_pof": self.posterior_pof,
            "posterior_pof_draws": self.posterior_pof_draws,
            "monte_carlo_cross_check": self.monte_carlo_cross_check}
        if self.population_error is not None:
            out["population_error"] = {k: None if v is None else v.to_dict()
                                       for k, v in self.population_error.items()}
        if self.far_tail is not None:
            out["far_tail"] = self.far_tail
        return out


def fleet_headline(grid: FleetCaseResult, bayes: FleetCaseResult, mc: Mapping[str, Any],
                   err: Mapping[str, PopulationError | None] | None = None,
                   xpop: JobXPopulation | None = None) -> FleetHeadline:
    """``fleet.headline`` of summary.json (issue 22).

    ``prior_pof``: the untested fleet's POF by quadrature over the job's X population.
    ``posterior_pof``: the tested fleet's posterior mean POF by quadrature over the grid
    posterior of ``Y`` (the fixed-hyperparameter model the job states). Its ``mcse`` and
    ``pareto_k``: with the surrogate population, its Monte Carlo error over the
    population's structural variants (``population_error``; the quadrature over ``Y``
    and ``U`` is exact to its grid); with METHOD.md's Normal, 0 and None (exact), or,
    with learned hyperparameters, the Rao-Blackwellised PyMC draws. ``far_tail``: the
    share of each POF from ``U`` below the lowest run, which rests on the surrogate's
    noise model rather than on runs. ``posterior_pof_draws``: the PyMC model's draws, a
    cross-check (``model`` says which X it has: METHOD.md's Normal, so with another
    population it is a different model, compared with its own exact grid by ``z_mcse``).
    The Monte Carlo of METHOD.md sec. 5 only as a flagged cross-check (``resolved``).

    Parameters
    ----------
    grid : FleetCaseResult
        ``run_fleet_case`` method ``"grid"``'s result.
    bayes : FleetCaseResult
        ``run_fleet_case`` method ``"bayes"``'s result.
    mc : mapping
        The Monte Carlo population's summary
        (:meth:`~flutterrisk.reliability.flight_tests.FlightTestPopulation.summary`).
    err : mapping, optional
        :func:`population_error` of the prior and posterior.
    xpop : JobXPopulation, optional
        The job's X population (its lowest run, for ``far_tail``).

    Returns
    -------
    FleetHeadline
        ``airspeed``, ``x_population``, ``prior_pof``, ``posterior_pof``,
        ``posterior_pof_draws``, ``monte_carlo_cross_check`` and, when given or
        available, ``population_error`` and ``far_tail``.
    """
    k = HEADLINE_AIRSPEED
    b_post, g_post = _got(bayes.posterior), _got(grid.posterior)
    p = b_post[f"pof_{k}"]
    ci = b_post.get("ci", 0.90)
    g = g_post[f"pof_{k}"]
    xname = g.get("x_population", "normal")
    draws = {q: p.get(q) for q in ("mean", "mcse", "pareto_k", "rel_mcse", "reliable",
                                   "median", "ci_low", "ci_high", "method", "z_mcse",
                                   "exact_grid")}
    draws["model"] = ("PyMC, X | Y Normal with the runs' COV (METHOD.md sec. 4)"
                      + ("" if xname == "normal" else
                         f": not the headline's model ({xname} X population); z_mcse is "
                         "against its own exact grid"))
    perr = (err or {}).get("posterior")
    if xname != "normal" or p.get("exact_grid") is not None:
        post = {"mean": g["mean"], "mcse": perr.mcse if perr else 0.0,
                "pareto_k": perr.pareto_k if perr else None, "median": g["median"],
                "ci_low": g["ci_low"], "ci_high": g["ci_high"], "method": g["method"],
                "reliable": bool(perr.resolved) if perr else True, "ci": ci}
        if perr:
            post["mcse_source"] = ("the population's structural variants (Monte Carlo "
                                   "over the random structure); the quadrature is exact")
    else:
        post = {**{q: draws[q] for q in ("mean", "mcse", "pareto_k", "median", "ci_low",
                                         "ci_high", "method", "reliable")}, "ci": ci}
    cross = {}
    for st in ("analysis_only", "flight_tested"):
        r = mc[st]["resolution"][f"pof_{k}"]
        cross[st] = {"value": mc[st][f"pof_{k}"], "resolved": r["resolved"],
                     "pareto_k": r["pareto_k"], "rel_mcse": r["rel_mcse"],
                     "model": "METHOD.md sec. 5 Monte Carlo, X | Y Normal"}
    far_tail = None
    if "far_tail_fraction" in g:
        cut = xpop.summary.get("u_lowest_run") if xpop is not None else None
        far_tail = {
            "u_lowest_run": cut, "prior_fraction": g["prior_far_tail_fraction"],
            "posterior_fraction": g["far_tail_fraction"],
            "note": "share of the POF from U below the lowest run: it rests on the "
                    "surrogate's noise model (its predictive tails), not on runs"}
    return FleetHeadline(
        airspeed=k, x_population=xname,
        prior_pof={"value": _got(grid.prior_pof)[k], "method": grid.prior_pof_method},
        posterior_pof=post, posterior_pof_draws=draws, monte_carlo_cross_check=cross,
        population_error=err, far_tail=far_tail)
