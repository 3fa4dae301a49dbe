"""Flight flutter tests by Monte Carlo: prior and posterior fleet populations (METHOD.md sec. 5).

Population of ``N`` fleets of ``M`` aircraft. Prior (analysis only): per fleet a
systemic ``Y_j ~ Normal(y_mean, y_std)``; per aircraft ``X_ij | Y_j ~ Normal(Y_j,
(COV_X Y_j)^2)`` (normalised flutter speed in units of ``V_DFS = m V_D``).
Posterior (after the flight test): one aircraft per fleet, picked uniformly at random
(with replacement over rounds), is tested with measured ``X_m = X_ij (1 + e)``,
``e ~ Normal(0, 0.01)``; if ``X_m < 1`` every ``X_ij`` of the fleet is divided by
``X_m`` (redesign) and another test follows; a test with ``X_m >= 1`` certifies.

The loop is vectorised over fleets (one NumPy step per test round). The random
stream is fixed by the algorithm, so :func:`simulate_flight_tests_reference` (plain
Python loops over fleets and aircraft, the benchmark baseline) reproduces it
exactly from the same seed:

1. ``Y = y_mean + y_std * rng.standard_normal(N)``
2. ``Z = rng.standard_normal((N, M))``; ``X = Y[:, None] * (1 + COV_X Z)``
3. each round: ``picks = rng.integers(0, M, N)``, ``e = e_sd * rng.standard_normal(N)``
   (drawn for all fleets, used by the fleets still under test).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flutterrisk.checks import (
    check_memory,
    finite_scalar,
    non_negative,
    positive,
    positive_int,
)
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED, Gumbel
from flutterrisk.reliability.pof import DEFAULT_MARGIN, pof_population
from flutterrisk.reliability.tails import MeanResolution

__all__ = [
    "DESIGN_CASES",
    "MEASUREMENT_ERROR",
    "QUANTITIES",
    "STAGES",
    "Y_COV",
    "Y_SCALINGS",
    "Y_SPREADS",
    "Band",
    "CasePrior",
    "CaseReplicates",
    "DesignCase",
    "FlightTestPopulation",
    "FlightTestReplicates",
    "FlightTestSummary",
    "FlightTestTable",
    "FlightTestTableRow",
    "PopulationStatistics",
    "StageReplicates",
    "YSpread",
    "YSpreadReading",
    "band",
    "design_case",
    "design_cases",
    "flight_test_replicates",
    "flight_test_table",
    "memory_estimate",
    "plot_population_cdfs",
    "population_summary",
    "scale_systemic",
    "simulate_flight_tests",
    "simulate_flight_tests_reference",
    "write_flight_test_table",
]


#: Default relative flight-test (measurement and extrapolation) error, METHOD.md sec. 5.
MEASUREMENT_ERROR = 0.01


@dataclass(frozen=True)
class DesignCase:
    """A design case of the METHOD.md section 5 table.

    Parameters
    ----------
    name : str
        Identifier (JSON key).
    y_mean, y_std : float
        Prior of the systemic ratio ``Y`` (fleet mean / design flutter speed).
    cov_x : float
        Aircraft-to-aircraft coefficient of variation of ``X | Y`` (fraction).
    margin : float
        ``m`` of [E10]: ``X`` is in units of ``m V_D``; the flight test passes at
        ``X_m >= 1``.
    description : str
        Human-readable label.
    """

    name: str
    y_mean: float
    y_std: float
    cov_x: float
    margin: float = DEFAULT_MARGIN
    description: str = ""

    def __post_init__(self) -> None:
        positive("y_mean", self.y_mean)
        non_negative("y_std", self.y_std)
        non_negative("cov_x", self.cov_x)
        positive("margin", self.margin)


#: METHOD.md section 5 table (inputs only). The conservative metal case uses
#: 0.9 x 1.22 = 1.098 ("~1.1"); the 1.25-margin case keeps the table's 4 % COV.
DESIGN_CASES: dict[str, DesignCase] = {
    c.name: c
    for c in (
        DesignCase("metal_unconservative", 0.9, 0.09, 0.04, 1.15,
                   "metal, unconservative design"),
        DesignCase("metal_conservative", 0.9 * 1.22, 0.09, 0.04, 1.15,
                   "metal, conservative design (extra initial margin 1.22)"),
        DesignCase("composite_unconservative", 0.9, 0.09, 0.06, 1.15,
                   "composite, unconservative design"),
        DesignCase("composite_a_basis", 1.15, 0.115, 0.06, 1.15,
                   "composite, A-basis stiffness allowable"),
        DesignCase("composite_margin_1_25", 0.9, 0.09, 0.04, 1.25,
                   "composite, 1.25 flutter margin (X in units of 1.25 V_D)"),
    )
}


#: How a design's extra margin over the certification margin scales the systemic ratio
#: ``Y`` (docs/DESIGN.md, "One definition of Y"). ``"ratio"`` (the default): ``Y`` is
#: the analysis' error factor times the design's margin factor ``k = m_d / m_c``, so both
#: its mean and its sd scale by ``k`` (COV kept: METHOD.md's A-basis row, Normal(1.15,
#: 0.115), is exactly the 10 % COV of Normal(0.9, 0.09)). ``"shift"``: the mean scales and
#: the sd is kept (METHOD.md's conservative metal row, Normal(0.9 x 1.22, 0.09)).
Y_SCALINGS = ("ratio", "shift")


def scale_systemic(y_mean: float, y_std: float, factor: float,
                   scaling: str = "ratio") -> tuple[float, float]:
    """The prior ``(mean, sd)`` of ``Y`` of a design with extra margin ``factor``.

    Parameters
    ----------
    y_mean, y_std : float
        Prior of the analysis' systemic ratio (METHOD.md sec. 4: 0.9, 0.09).
    factor : float
        ``m_d / m_c``: the design's margin over the certification margin (> 0).
    scaling : {"ratio", "shift"}
        :data:`Y_SCALINGS`.

    Returns
    -------
    mean, sd : float
        The design's prior of ``Y``: both times ``factor`` (``"ratio"``), or the mean
        times ``factor`` and the sd kept (``"shift"``).
    """
    factor = positive("design margin factor", factor)
    if scaling not in Y_SCALINGS:
        raise InputError(f"y_scaling must be one of {Y_SCALINGS}, got {scaling!r}")
    return (y_mean * factor, y_std * factor if scaling == "ratio" else y_std)


def design_case(name_or_case: str | DesignCase) -> DesignCase:
    """Look a case up by name (or pass a :class:`DesignCase` through).

    Parameters
    ----------
    name_or_case : str or DesignCase
        A key of :data:`DESIGN_CASES`, or a case.

    Returns
    -------
    DesignCase
        The case.

    Raises
    ------
    InputError
        An unknown name.
    """
    if isinstance(name_or_case, DesignCase):
        return name_or_case
    try:
        return DESIGN_CASES[name_or_case]
    except KeyError:
        raise InputError(
            f"design_case {name_or_case!r} unknown; use one of {sorted(DESIGN_CASES)}"
        ) from None


@dataclass(frozen=True)
class PopulationStatistics:
    """Mean, COV and fleet POFs of a population, and whether its sample resolves each POF
    (:func:`population_summary`).

    Attributes
    ----------
    mean : float
        Mean of ``X`` (units of ``V_DFS``).
    cov : float
        Its coefficient of variation (fraction; 0 for one value).
    pof_flaps_retracted, pof_flaps_extended : float
        Fleet POF [E10] with the flaps-retracted [E7] and extended [E8] airspeeds.
    resolution : dict of MeanResolution
        Per POF (``pof_flaps_retracted``, ``pof_flaps_extended``): the resolution of the
        per-fleet contributions (:func:`flutterrisk.reliability.tails.mean_resolution`;
        its ``mean`` is left out of :meth:`to_dict`).
    """

    mean: float
    cov: float
    pof_flaps_retracted: float
    pof_flaps_extended: float
    resolution: dict[str, MeanResolution]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (a table-2 cell)."""
        return {"mean": self.mean, "cov": self.cov,
                "pof_flaps_retracted": self.pof_flaps_retracted,
                "pof_flaps_extended": self.pof_flaps_extended,
                "resolution": {k: {q: v for q, v in r.to_dict().items() if q != "mean"}
                               for k, r in self.resolution.items()}}


def population_summary(
    x: NDArray[np.float64],
    margin: float,
    flaps_retracted: Gumbel = FLAPS_RETRACTED,
    flaps_extended: Gumbel = FLAPS_EXTENDED,
) -> PopulationStatistics:
    """Mean, COV (fraction) and fleet POF [E10] (flaps retracted [E7] and extended [E8]),
    and whether the sample resolves each POF.

    Parameters
    ----------
    x : ndarray, shape (N, M) or (n,)
        ``N`` fleets of ``M`` aircraft (or one flat population), units of ``V_DFS``.
    margin : float
        ``m`` of [E10].
    flaps_retracted, flaps_extended : Gumbel
        Life-maximum airspeed cases.

    Returns
    -------
    PopulationStatistics
        ``mean``, ``cov``, ``pof_flaps_retracted``, ``pof_flaps_extended`` and
        ``resolution``: per POF, :func:`flutterrisk.reliability.tails.mean_resolution`
        of the per-fleet contributions (each fleet's average [E10]; the fleets are the
        independent units of the sample): ``resolved``, ``pareto_k``, ``k_threshold``,
        ``mcse``, ``rel_mcse``. A POF that is not resolved is not an estimate of the
        model's answer (issue 22: the N x M Monte Carlo never draws the fleets whose
        ``Y`` lies far in the low tail, and those carry a small POF).
    """
    from scipy import special

    from flutterrisk.reliability.pof import log_pof_aircraft
    from flutterrisk.reliability.tails import mean_resolution

    arr = np.asarray(x, dtype=float)
    flat = np.ravel(arr)
    mean = float(np.mean(flat))
    groups = arr.reshape(arr.shape[0], -1) if arr.ndim >= 2 else flat[:, None]
    pof: dict[str, float] = {}
    res: dict[str, MeanResolution] = {}
    for key, g in (("pof_flaps_retracted", flaps_retracted),
                   ("pof_flaps_extended", flaps_extended)):
        pof[key] = pof_population(flat, g, margin)
        lp = np.asarray(log_pof_aircraft(groups, g, margin))
        res[key] = mean_resolution(special.logsumexp(lp, axis=1) - np.log(groups.shape[1]))
    return PopulationStatistics(
        mean=mean, cov=float(np.std(flat, ddof=1) / mean) if flat.size > 1 else 0.0,
        pof_flaps_retracted=pof["pof_flaps_retracted"],
        pof_flaps_extended=pof["pof_flaps_extended"], resolution=res)


@dataclass(frozen=True)
class FlightTestSummary:
    """The analysis-only and flight-tested populations' statistics
    (:meth:`FlightTestPopulation.summary`; ``to_dict()``: a table-2 row).

    Attributes
    ----------
    analysis_only : PopulationStatistics
        The prior population.
    flight_tested : PopulationStatistics
        The certified one.
    """

    analysis_only: PopulationStatistics
    flight_tested: PopulationStatistics

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """``{"analysis_only": {...}, "flight_tested": {...}}``."""
        return {"analysis_only": self.analysis_only.to_dict(),
                "flight_tested": self.flight_tested.to_dict()}


@dataclass
class FlightTestPopulation:
    """Result of :func:`simulate_flight_tests`.

    Attributes
    ----------
    case : DesignCase
        The design case simulated.
    y : ndarray, shape (N,)
        Systemic ratio drawn per fleet (before any redesign).
    prior : ndarray, shape (N, M)
        Analysis-only population ``X_ij``.
    posterior : ndarray, shape (N, M)
        Flight-tested (certified) population.
    n_tests, n_redesigns : ndarray of int, shape (N,)
        Flight tests flown and redesigns made per fleet.
    final_measurement : ndarray, shape (N,)
        The measured ``X_m`` of the certifying test.
    first_measurement : ndarray, shape (N,)
        The measured ``X_m`` of each fleet's first test.
    first_aircraft : ndarray of int, shape (N,)
        Index of the aircraft flown in each fleet's first test.
    measurement_error : float
        Standard deviation of the relative test error ``e`` used.
    airspeed : dict of Gumbel
        The airspeed distributions of the POFs of :meth:`summary`
        (``flaps_retracted``, ``flaps_extended``; units of ``V_D``).
    test_log : dict of ndarray
        Every flight test in order (:func:`simulate_flight_tests` only): ``fleet``,
        ``aircraft``, ``design`` (redesigns before the test) and ``value`` (``X_m``);
        the design history the Bayesian model is given (``flutterrisk.bayes.compare``).
    """

    case: DesignCase
    y: NDArray[np.float64]
    prior: NDArray[np.float64]
    posterior: NDArray[np.float64]
    n_tests: NDArray[np.int64]
    n_redesigns: NDArray[np.int64]
    final_measurement: NDArray[np.float64]
    first_measurement: NDArray[np.float64]
    first_aircraft: NDArray[np.int64]
    measurement_error: float = MEASUREMENT_ERROR
    airspeed: dict[str, Gumbel] = field(
        default_factory=lambda: {"flaps_retracted": FLAPS_RETRACTED,
                                 "flaps_extended": FLAPS_EXTENDED}
    )
    test_log: dict[str, NDArray[Any]] = field(default_factory=dict)

    def summary(self) -> FlightTestSummary:
        """The analysis-only and flight-tested statistics (the table-2 row, with the
        ``resolution`` of each POF, :func:`population_summary`).

        Returns
        -------
        FlightTestSummary
            ``to_dict()``: ``{"analysis_only": {...}, "flight_tested": {...}}``.
        """
        kw = {
            "flaps_retracted": self.airspeed["flaps_retracted"],
            "flaps_extended": self.airspeed["flaps_extended"],
        }
        return FlightTestSummary(
            analysis_only=population_summary(self.prior, self.case.margin, **kw),
            flight_tested=population_summary(self.posterior, self.case.margin, **kw),
        )


#: float64 arrays of N x M a flight-test simulation holds at its peak (the draws, the
#: prior, the tested copy, a temporary)
_POPULATION_ARRAYS = 4


def memory_estimate(n_fleets: int, n_aircraft: int) -> tuple[float, str]:
    """Peak memory of :func:`simulate_flight_tests` [bytes], and how it is estimated.

    Parameters
    ----------
    n_fleets, n_aircraft : int
        ``N`` fleets of ``M`` aircraft.

    Returns
    -------
    nbytes : float
        The estimate [bytes]: four float64 arrays of ``N x M``.
    how : str
        The estimate in words.
    """
    nbytes = float(_POPULATION_ARRAYS) * 8.0 * float(n_fleets) * float(n_aircraft)
    return nbytes, (f"{_POPULATION_ARRAYS} arrays of {n_fleets} fleets x {n_aircraft} "
                    f"aircraft x 8 B")


def _check_sizes(n_fleets: Any, n_aircraft: Any, measurement_error: Any) -> tuple[int, int, float]:
    n, m = positive_int("n_fleets", n_fleets), positive_int("n_aircraft", n_aircraft)
    check_memory(f"n_fleets x n_aircraft = {n} x {m}", *memory_estimate(n, m))
    return n, m, non_negative("measurement_error", measurement_error)


def _draw_prior(
    case: DesignCase, n: int, m: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    y = case.y_mean + case.y_std * rng.standard_normal(n)
    x = y[:, None] * (1.0 + case.cov_x * rng.standard_normal((n, m)))
    return y, x


def simulate_flight_tests(
    case: str | DesignCase,
    n_fleets: int = 100,
    n_aircraft: int = 100,
    rng: np.random.Generator | int | None = None,
    measurement_error: float = MEASUREMENT_ERROR,
    max_rounds: int = 10_000,
) -> FlightTestPopulation:
    """Prior and flight-tested populations for one design case (vectorised).

    Parameters
    ----------
    case : str or DesignCase
        A key of :data:`DESIGN_CASES` or an explicit case.
    n_fleets, n_aircraft : int
        ``N`` fleets of ``M`` aircraft (>= 1).
    rng : numpy.random.Generator or int, optional
        Random generator or seed (reproducible).
    measurement_error : float
        Standard deviation of the relative test error ``e`` (0.01 = 1 %).
    max_rounds : int
        Safety bound on test rounds (each round tests every uncertified fleet).

    Returns
    -------
    FlightTestPopulation
        The prior and posterior populations, with the test log.

    Raises
    ------
    InputError
        Bad sizes, or a prior that produces a non-positive measured flutter speed
        (the redesign factor ``1/X_m`` would be meaningless): ``y_std`` too large.
    """
    case = design_case(case)
    n, m, e_sd = _check_sizes(n_fleets, n_aircraft, measurement_error)
    rng = np.random.default_rng(rng)
    y, prior = _draw_prior(case, n, m, rng)
    x = prior.copy()
    active = np.ones(n, dtype=bool)
    n_tests = np.zeros(n, dtype=np.int64)
    n_red = np.zeros(n, dtype=np.int64)
    final = np.full(n, np.nan)
    first = np.full(n, np.nan)
    first_ac = np.full(n, -1, dtype=np.int64)
    rows = np.arange(n)
    log: dict[str, list[NDArray[Any]]] = {"fleet": [], "aircraft": [], "design": [],
                                          "value": []}
    for _ in range(positive_int("max_rounds", max_rounds)):
        picks = rng.integers(0, m, size=n)
        e = e_sd * rng.standard_normal(n)
        idx = rows[active]
        xm = x[idx, picks[idx]] * (1.0 + e[idx])
        if np.any(xm <= 0):
            raise InputError(
                f"case {case.name!r}: a measured flutter speed is <= 0; the prior "
                f"(y_mean={case.y_mean}, y_std={case.y_std}, cov_x={case.cov_x}) is too wide"
            )
        first[idx] = np.where(n_tests[idx] == 0, xm, first[idx])
        first_ac[idx] = np.where(n_tests[idx] == 0, picks[idx], first_ac[idx])
        for k, v in (("fleet", idx), ("aircraft", picks[idx]), ("design", n_red[idx]),
                     ("value", xm)):
            log[k].append(v.copy())
        n_tests[idx] += 1
        fail = xm < 1.0
        x[idx[fail]] /= xm[fail, None]
        n_red[idx[fail]] += 1
        final[idx[~fail]] = xm[~fail]
        active[idx[~fail]] = False
        if not active.any():
            break
    else:
        raise InputError(f"max_rounds={max_rounds} reached before every fleet was certified")
    test_log = {k: np.concatenate(v) for k, v in log.items()}
    return FlightTestPopulation(case, y, prior, x, n_tests, n_red, final, first, first_ac, e_sd,
                                test_log=test_log)


def simulate_flight_tests_reference(
    case: str | DesignCase,
    n_fleets: int = 100,
    n_aircraft: int = 100,
    rng: np.random.Generator | int | None = None,
    measurement_error: float = MEASUREMENT_ERROR,
    max_rounds: int = 10_000,
) -> FlightTestPopulation:
    """Plain-Python reference of :func:`simulate_flight_tests` (loops per fleet and aircraft).

    Consumes the random stream in the same order, so the two agree to rounding from
    the same seed; used by the tests and as the benchmark baseline.

    Parameters
    ----------
    case : str or DesignCase
        A key of :data:`DESIGN_CASES` or an explicit case.
    n_fleets, n_aircraft : int
        ``N`` fleets of ``M`` aircraft (>= 1).
    rng : numpy.random.Generator or int, optional
        Random generator or seed.
    measurement_error : float
        Standard deviation of the relative test error.
    max_rounds : int
        Safety bound on test rounds.

    Returns
    -------
    FlightTestPopulation
        As :func:`simulate_flight_tests` (without the test log).
    """
    case = design_case(case)
    n, m, e_sd = _check_sizes(n_fleets, n_aircraft, measurement_error)
    rng = np.random.default_rng(rng)
    yv = case.y_mean + case.y_std * rng.standard_normal(n)
    zv = rng.standard_normal((n, m))
    y = [float(v) for v in yv]
    prior = [[y[j] * (1.0 + case.cov_x * float(zv[j, i])) for i in range(m)] for j in range(n)]
    x = [list(row) for row in prior]
    active = [True] * n
    n_tests, n_red = [0] * n, [0] * n
    final, first = [float("nan")] * n, [float("nan")] * n
    first_ac = [-1] * n
    for _ in range(max_rounds):
        picks = rng.integers(0, m, size=n)
        e = e_sd * rng.standard_normal(n)
        for j in range(n):
            if not active[j]:
                continue
            xm = x[j][int(picks[j])] * (1.0 + float(e[j]))
            if xm <= 0:
                raise InputError(f"case {case.name!r}: a measured flutter speed is <= 0")
            if n_tests[j] == 0:
                first[j] = xm
                first_ac[j] = int(picks[j])
            n_tests[j] += 1
            if xm < 1.0:
                for i in range(m):
                    x[j][i] = x[j][i] / xm
                n_red[j] += 1
            else:
                final[j] = xm
                active[j] = False
        if not any(active):
            break
    return FlightTestPopulation(
        case, np.array(y), np.array(prior), np.array(x), np.array(n_tests),
        np.array(n_red), np.array(final), np.array(first), np.array(first_ac), e_sd,
    )


def flight_test_table(
    n_fleets: int = 100,
    n_aircraft: int = 100,
    seed: int = 0,
    cases: dict[str, DesignCase] | None = None,
) -> tuple[dict[str, FlightTestSummary], dict[str, FlightTestPopulation]]:
    """The table of METHOD.md sec. 5 for every design case (the issue's JSON schema).

    Each case gets its own child of ``numpy.random.SeedSequence(seed)`` (in the
    order of ``cases``), so results are reproducible and cases independent.

    Parameters
    ----------
    n_fleets, n_aircraft : int
        ``N`` fleets of ``M`` aircraft per case.
    seed : int
        Root seed.
    cases : dict of DesignCase, optional
        The cases, by name (default :data:`DESIGN_CASES`).

    Returns
    -------
    table : dict of FlightTestSummary
        By case: its ``analysis_only`` and ``flight_tested`` statistics (``to_dict()``:
        ``{"analysis_only": {"mean", "cov", "pof_flaps_retracted", "pof_flaps_extended",
        "resolution"}, "flight_tested": {...}}``, ``cov`` a fraction).
    populations : dict
        The :class:`FlightTestPopulation` of each case (for plots).
    """
    cases = DESIGN_CASES if cases is None else cases
    seed = int(finite_scalar("seed", seed))
    children = np.random.SeedSequence(seed).spawn(len(cases))
    table: dict[str, FlightTestSummary] = {}
    pops: dict[str, FlightTestPopulation] = {}
    for (name, case), ss in zip(cases.items(), children):
        pop = simulate_flight_tests(case, n_fleets, n_aircraft, np.random.default_rng(ss))
        pops[name] = pop
        table[name] = pop.summary()
    return table, pops


#: The systemic-scatter conventions of ``Y`` (``--y-spread``). ``"sd"`` (default):
#: METHOD.md's table read literally, ``Y ~ N(y_mean, y_std)`` with the tabulated
#: standard deviation (0.09 for every case but the A-basis one, 0.115); the Bayesian
#: model's prior uses the same numbers, so tables and posteriors stay comparable.
#: ``"cov"``: the source's other wording, a 9 % COV of the model mean, ``y_std = 0.09
#: y_mean`` (0.081 at 0.9, 0.0988 for the conservative metal case, 0.1035 for A-basis):
#: a sensitivity reading, not the default, because it changes METHOD.md's stated inputs.
Y_SPREADS = ("sd", "cov")
Y_COV = 0.09
STAGES = ("analysis_only", "flight_tested")
QUANTITIES = ("mean", "cov", "pof_flaps_retracted", "pof_flaps_extended")


def design_cases(y_spread: str = "sd") -> dict[str, DesignCase]:
    """The METHOD.md sec. 5 cases under a systemic-scatter convention (:data:`Y_SPREADS`).

    Parameters
    ----------
    y_spread : {"sd", "cov"}, optional
        ``"sd"``: :data:`DESIGN_CASES` as they are; ``"cov"``: each with ``y_std =``
        :data:`Y_COV` ``y_mean``.

    Returns
    -------
    dict of DesignCase
        The cases, by name.
    """
    if y_spread not in Y_SPREADS:
        raise InputError(f"y_spread must be one of {Y_SPREADS}, got {y_spread!r}")
    if y_spread == "sd":
        return dict(DESIGN_CASES)
    return {k: DesignCase(c.name, c.y_mean, Y_COV * c.y_mean, c.cov_x, c.margin,
                          f"{c.description} [Y scatter: {100 * Y_COV:g} % COV]")
            for k, c in DESIGN_CASES.items()}


@dataclass(frozen=True)
class Band:
    """Mean and 5, 50, 95 % quantiles of replicate values (:func:`band`).

    Attributes
    ----------
    mean : float
        Mean of the values.
    q05, q50, q95 : float
        Their 5 %, 50 % and 95 % quantiles (numpy's default linear ones).
    """

    mean: float
    q05: float
    q50: float
    q95: float

    def to_dict(self) -> dict[str, float]:
        """``{"mean", "q05", "q50", "q95"}``."""
        return {"mean": self.mean, "q05": self.q05, "q50": self.q50, "q95": self.q95}


def band(values: Any) -> Band:
    """Mean, 5 %, 50 % and 95 % quantiles of replicate values (the table's band).

    Parameters
    ----------
    values : array_like
        The replicate values.

    Returns
    -------
    Band
        ``mean``, ``q05``, ``q50``, ``q95`` (numpy's default linear quantiles).
    """
    v = np.asarray(values, dtype=float)
    q05, q50, q95 = np.quantile(v, [0.05, 0.5, 0.95])
    return Band(mean=float(v.mean()), q05=float(q05), q50=float(q50), q95=float(q95))


#: extra stages of a replicate from its flight-tested population (e.g. the Bayesian
#: counterpart, :func:`flutterrisk.bayes.compare.bayes_population_summary`); passed in
#: by the caller so that ``reliability`` does not import the layer-mate ``bayes``
#: (``bayes`` builds on ``reliability``, see tests/test_architecture.py)
PopulationSummary = Callable[[FlightTestPopulation], dict[str, dict[str, float]]]


def _one_replicate(
    ss: np.random.SeedSequence, cases: dict[str, DesignCase], n_fleets: int, n_aircraft: int,
    extra: PopulationSummary | None,
) -> dict[str, dict[str, dict[str, Any]]]:
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for (name, case), child in zip(cases.items(), ss.spawn(len(cases))):
        pop = simulate_flight_tests(case, n_fleets, n_aircraft, np.random.default_rng(child))
        row = pop.summary().to_dict()
        if extra is not None:
            row.update(extra(pop))
        out[name] = row
    return out


@dataclass(frozen=True)
class CasePrior:
    """A design case's prior, as the replicate tables state it.

    Attributes
    ----------
    y_mean, y_std : float
        Prior of the systemic ratio ``Y``.
    y_cov : float
        ``y_std / y_mean``.
    cov_x : float
        Aircraft-to-aircraft COV of ``X | Y``.
    margin : float
        ``m`` of [E10].
    """

    y_mean: float
    y_std: float
    y_cov: float
    cov_x: float
    margin: float

    @classmethod
    def of(cls, case: DesignCase) -> CasePrior:
        """The prior of ``case``.

        Parameters
        ----------
        case : DesignCase
            The design case.

        Returns
        -------
        CasePrior
            Its prior.
        """
        return cls(y_mean=case.y_mean, y_std=case.y_std, y_cov=case.y_std / case.y_mean,
                   cov_x=case.cov_x, margin=case.margin)

    def to_dict(self) -> dict[str, float]:
        """``{"y_mean", "y_std", "y_cov", "cov_x", "margin"}``."""
        return {"y_mean": self.y_mean, "y_std": self.y_std, "y_cov": self.y_cov,
                "cov_x": self.cov_x, "margin": self.margin}


@dataclass(frozen=True)
class StageReplicates:
    """One stage's quantities over the replicates (:func:`flight_test_replicates`).

    Attributes
    ----------
    bands : dict of Band
        By quantity (:data:`QUANTITIES`): the band over the replicates.
    replicates : dict of list of float
        By quantity: the ``R`` replicate values.
    """

    bands: dict[str, Band]
    replicates: dict[str, list[float]]

    def to_dict(self) -> dict[str, Any]:
        """``{"bands": {quantity: band}, "replicates": {quantity: [R values]}}``."""
        return {"bands": {q: b.to_dict() for q, b in self.bands.items()},
                "replicates": {q: list(v) for q, v in self.replicates.items()}}


@dataclass(frozen=True)
class CaseReplicates:
    """A design case over the replicates (:func:`flight_test_replicates`).

    Attributes
    ----------
    prior : CasePrior
        The case's prior.
    stages : dict of StageReplicates
        By stage (``analysis_only``, ``flight_tested`` and those of ``extra``).
    """

    prior: CasePrior
    stages: dict[str, StageReplicates]

    def to_dict(self) -> dict[str, Any]:
        """``{"prior": {...}, stage: {"bands", "replicates"}, ...}``."""
        return {"prior": self.prior.to_dict(),
                **{st: v.to_dict() for st, v in self.stages.items()}}


@dataclass(frozen=True)
class FlightTestReplicates:
    """The METHOD.md sec. 5 table over independent replicates (:func:`flight_test_replicates`).

    Attributes
    ----------
    cases : dict of CaseReplicates
        By design case.
    """

    cases: dict[str, CaseReplicates]

    def to_dict(self) -> dict[str, Any]:
        """``{case: {"prior": {...}, stage: {"bands", "replicates"}}}``."""
        return {name: c.to_dict() for name, c in self.cases.items()}


def flight_test_replicates(
    replicates: int,
    n_fleets: int = 100,
    n_aircraft: int = 100,
    seed: int = 0,
    y_spread: str = "sd",
    extra: PopulationSummary | None = None,
    n_jobs: int = 1,
) -> FlightTestReplicates:
    """The METHOD.md sec. 5 table over ``replicates`` independent Monte Carlo replicates.

    Replicate ``r`` uses ``SeedSequence(seed).spawn(replicates)[r]`` (each case its own
    child of it), so the result does not depend on ``n_jobs``; replicates run in
    parallel with joblib (processes).

    Parameters
    ----------
    replicates : int
        ``R`` >= 1.
    n_fleets, n_aircraft : int
        ``N`` fleets of ``M`` aircraft per replicate.
    seed : int
        Root seed.
    y_spread : {"sd", "cov"}
        Systemic-scatter convention, :data:`Y_SPREADS`.
    extra : callable, optional
        Further stages from each replicate's flight-tested population, e.g.
        :func:`flutterrisk.bayes.compare.bayes_population_summary` (stage
        ``"bayes_flight_tested"``, the posterior predictive of every fleet's certified
        design given its simulated test history). Must be picklable for ``n_jobs > 1``
        (a module-level function).
    n_jobs : int
        joblib workers.

    Returns
    -------
    FlightTestReplicates
        ``to_dict()``: ``{case: {"prior": {...}, stage: {"bands": {quantity: {"mean",
        "q05", "q50", "q95"}}, "replicates": {quantity: [R values]}}}}`` with the case's
        prior ``y_mean``, ``y_std``, ``y_cov``, ``cov_x``, ``margin``.
    """
    replicates = positive_int("replicates", replicates)
    n_fleets, n_aircraft, _ = _check_sizes(n_fleets, n_aircraft, 0.0)
    n_jobs = positive_int("n_jobs", n_jobs)
    seed = int(finite_scalar("seed", seed))
    cases = design_cases(y_spread)
    children = np.random.SeedSequence(seed).spawn(replicates)
    if n_jobs == 1:
        reps = [_one_replicate(ss, cases, n_fleets, n_aircraft, extra) for ss in children]
    else:
        from joblib import Parallel, delayed

        reps = Parallel(n_jobs=n_jobs)(
            delayed(_one_replicate)(ss, cases, n_fleets, n_aircraft, extra)
            for ss in children)
    out: dict[str, CaseReplicates] = {}
    for name, case in cases.items():
        stages: dict[str, StageReplicates] = {}
        for stage in reps[0][name]:
            vals = {q: [r[name][stage][q] for r in reps] for q in QUANTITIES}
            stages[stage] = StageReplicates(bands={q: band(v) for q, v in vals.items()},
                                            replicates=vals)
        out[name] = CaseReplicates(prior=CasePrior.of(case), stages=stages)
    return FlightTestReplicates(out)


def plot_population_cdfs(pop: FlightTestPopulation, path: str | Path) -> Path:
    """Prior and posterior empirical CDFs of ``X`` on a normal-probability axis (PNG).

    The vertical axis is the standard-normal quantile of the plotting position
    ``(i - 0.5)/n`` (a normal population is a straight line), labelled in probability.

    Parameters
    ----------
    pop : FlightTestPopulation
        The populations.
    path : str or Path
        The PNG file to write.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy import special

    path = Path(path)
    fig, ax = plt.subplots(figsize=(6.4, 4.8))
    for data, label in ((pop.prior, "analysis only (prior)"),
                        (pop.posterior, "flight tested (posterior)")):
        xs = np.sort(np.ravel(data))
        pp = (np.arange(1, xs.size + 1) - 0.5) / xs.size
        ax.plot(xs, special.ndtri(pp), lw=1.4, label=label)
    probs = np.array([1e-4, 1e-3, 0.01, 0.05, 0.2, 0.5, 0.8, 0.95, 0.99, 0.999, 0.9999])
    ax.set_yticks(special.ndtri(probs))
    ax.set_yticklabels([f"{p:g}" for p in probs])
    ax.axvline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel(f"X = V_f / ({pop.case.margin:g} V_D)")
    ax.set_ylabel("cumulative probability (normal scale)")
    ax.set_title(pop.case.description or pop.case.name, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


@dataclass(frozen=True)
class YSpreadReading:
    """A case under one systemic-scatter convention (:func:`write_flight_test_table`).

    Attributes
    ----------
    prior : CasePrior
        The case's prior under the convention.
    population_mean, population_cov : Band
        The analysis-only population's mean and COV over the replicates.
    """

    prior: CasePrior
    population_mean: Band
    population_cov: Band

    def to_dict(self) -> dict[str, Any]:
        """``{prior entries, "population_mean": band, "population_cov": band}``."""
        return {**self.prior.to_dict(), "population_mean": self.population_mean.to_dict(),
                "population_cov": self.population_cov.to_dict()}


@dataclass(frozen=True)
class YSpread:
    """A case's prior and analysis-only population under both conventions of ``Y``.

    Attributes
    ----------
    readings : dict of YSpreadReading
        By convention (:data:`Y_SPREADS`), the selected one first.
    selected : str
        The convention of the table.
    """

    readings: dict[str, YSpreadReading]
    selected: str

    def to_dict(self) -> dict[str, Any]:
        """``{convention: {...}, ..., "selected": convention}``."""
        return {**{c: r.to_dict() for c, r in self.readings.items()},
                "selected": self.selected}


@dataclass(frozen=True)
class FlightTestTableRow:
    """A design case of the written table (:func:`write_flight_test_table`).

    Attributes
    ----------
    analysis_only, flight_tested : PopulationStatistics
        The single-seed values (``seed``).
    bands : dict of dict of Band
        By stage (``analysis_only``, ``flight_tested``, then those of ``extra``) and
        quantity: the bands over the replicates; empty without replicates.
    y_spread : YSpread or None
        Both conventions of ``Y`` (with replicates; None otherwise).
    """

    analysis_only: PopulationStatistics
    flight_tested: PopulationStatistics
    bands: dict[str, dict[str, Band]] = field(default_factory=dict)
    y_spread: YSpread | None = None

    def to_dict(self) -> dict[str, Any]:
        """The case's entry of the JSON (each stage's ``bands`` beside its values)."""
        out: dict[str, Any] = {"analysis_only": self.analysis_only.to_dict(),
                               "flight_tested": self.flight_tested.to_dict()}
        for stage, bands in self.bands.items():
            out.setdefault(stage, {})["bands"] = {q: b.to_dict() for q, b in bands.items()}
        if self.y_spread is not None:
            out["y_spread"] = self.y_spread.to_dict()
        return out


@dataclass(frozen=True)
class FlightTestTable:
    """The METHOD.md sec. 5 table as :func:`write_flight_test_table` writes it
    (``to_dict()``: the JSON).

    Attributes
    ----------
    cases : dict of FlightTestTableRow
        By design case.
    """

    cases: dict[str, FlightTestTableRow]

    def to_dict(self) -> dict[str, Any]:
        """The JSON document: ``{case: row}``."""
        return {name: row.to_dict() for name, row in self.cases.items()}


def write_flight_test_table(
    out: str | Path,
    n_fleets: int = 100,
    n_aircraft: int = 100,
    seed: int = 0,
    plots: bool = True,
    replicates: int = 0,
    y_spread: str = "sd",
    extra: PopulationSummary | None = None,
    n_jobs: int = 1,
) -> FlightTestTable:
    """Run :func:`flight_test_table`, write the JSON to ``out`` and one PNG per case
    next to it (``<stem>_<case>.png``). Returns the table.

    With ``replicates = R >= 1`` each stage of each case also gets
    ``"bands": {quantity: {"mean", "q05", "q50", "q95"}}`` over ``R`` replicates
    (:func:`flight_test_replicates`, convention ``y_spread``; with ``extra`` its stages, e.g.
    ``"bayes_flight_tested"`` too), and each case ``"y_spread"``: the prior mean and COV
    of the analysis-only population under both conventions (their bands).
    The single-seed values stay where they were (``seed``, convention ``"sd"``), and
    the file is written once, complete (temporary file, then renamed).

    Parameters
    ----------
    out : str or Path
        The JSON file to write (its folder is created).
    n_fleets, n_aircraft : int
        ``N`` fleets of ``M`` aircraft.
    seed : int
        Root seed.
    plots : bool
        Write the PNGs.
    replicates : int
        ``R``; 0 for none.
    y_spread : {"sd", "cov"}
        Systemic-scatter convention of the cases.
    extra : callable, optional
        Further stages of each replicate (:func:`flight_test_replicates`).
    n_jobs : int
        joblib workers of the replicates.

    Returns
    -------
    FlightTestTable
        The table as written (``to_dict()``).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    summaries, pops = flight_test_table(n_fleets, n_aircraft, seed,
                                        cases=design_cases(y_spread))
    rows: dict[str, FlightTestTableRow] = {}
    if replicates:
        reps = flight_test_replicates(replicates, n_fleets, n_aircraft, seed, y_spread,
                                      extra, n_jobs)
        other = "cov" if y_spread == "sd" else "sd"
        alt = flight_test_replicates(replicates, n_fleets, n_aircraft, seed, other, None,
                                     n_jobs)
        for name, summ in summaries.items():
            readings = {}
            for conv, src in ((y_spread, reps), (other, alt)):
                case = src.cases[name]
                ao = case.stages["analysis_only"].bands
                readings[conv] = YSpreadReading(case.prior, ao["mean"], ao["cov"])
            rows[name] = FlightTestTableRow(
                summ.analysis_only, summ.flight_tested,
                bands={st: dict(v.bands) for st, v in reps.cases[name].stages.items()},
                y_spread=YSpread(readings, y_spread))
    else:
        rows = {name: FlightTestTableRow(summ.analysis_only, summ.flight_tested)
                for name, summ in summaries.items()}
    table = FlightTestTable(rows)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(json.dumps(table.to_dict(), indent=2) + "\n")
    tmp.replace(out)
    if plots:
        for name, pop in pops.items():
            plot_population_cdfs(pop, out.with_name(f"{out.stem}_{name}.png"))
    return table
