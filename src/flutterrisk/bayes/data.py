"""Observed data of the hierarchical fleet model: flight tests and fleet records."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from flutterrisk.checks import finite_scalar, non_negative, positive, positive_int
from flutterrisk.errors import InputError

__all__ = [
    "FleetData",
    "FleetRecord",
    "FlightTest",
    "Redesign",
    "simulate_fleet_data",
]


@dataclass(frozen=True)
class FlightTest:
    """One flight flutter test of aircraft ``aircraft`` of fleet ``fleet``.

    Parameters
    ----------
    fleet, aircraft : int
        Indices (0-based) into the model's ``fleet`` and ``aircraft`` coordinates.
    value : float
        Normalised speed in units of ``V_DFS``: the measured (extrapolated) flutter
        speed ``X_m``; or, if ``censored``, the highest speed flown without flutter.
    censored : bool
        True for a "no flutter up to ``value``" test (a right-censored observation:
        ``X_m > value``).
    design : int
        Design of the fleet the test was flown on: 0 the original design, ``d >= 1``
        after the ``d``-th redesign (see :class:`Redesign`).
    extrapolated : bool
        A censored value above the flight envelope (``FleetData.envelope``) is refused
        unless the record says it is an extrapolation from the flown speeds; it then
        carries the relative extrapolation uncertainty ``FleetData.measurement_error``
        (METHOD.md sec. 5: 1 %). Measured flutter speeds are always extrapolations
        (flutter is never flown into) and may lie above the envelope.
    """

    fleet: int
    aircraft: int
    value: float
    censored: bool = False
    design: int = 0
    extrapolated: bool = False


@dataclass(frozen=True)
class Redesign:
    """Redesign ``design`` (``d >= 1``) of fleet ``fleet``.

    Every aircraft's flutter speed is multiplied by ``factor`` relative to design
    ``d - 1`` (METHOD.md sec. 5 step 3: ``factor = 1 / X_m`` of the failed test).

    Attributes
    ----------
    fleet : int
        The fleet.
    design : int
        The new design's number, >= 1.
    factor : float
        Flutter-speed factor over the previous design, > 0.
    """

    fleet: int
    design: int
    factor: float


@dataclass(frozen=True)
class FleetRecord:
    """A fleet-level record: the measured systemic ratio ``Y`` of fleet ``fleet``.

    E.g. the measured mean flutter speed of an earlier aircraft model divided by its
    design (predicted) flutter speed, with standard deviation ``sd``.

    Attributes
    ----------
    fleet : int
        The fleet.
    value : float
        The measured ``Y``.
    sd : float
        Its standard deviation.
    """

    fleet: int
    value: float
    sd: float


@dataclass
class FleetData:
    """All observations of a hierarchical fleet model.

    Parameters
    ----------
    n_fleets : int
        Number of fleets (>= 1).
    n_aircraft : int
        Aircraft slots per fleet (>= 1); tests refer to them by index.
    tests : sequence of FlightTest
    records : sequence of FleetRecord
    fleet_names : sequence of str, optional
        Labels of the ``fleet`` coordinate (default ``fleet_0`` ...).
    measurement_error : float
        Relative standard deviation of a flight-test measurement (0.01 = 1 %).
    test_speed_range : (float, float)
        Speeds (units of ``V_DFS``) that a flight test can demonstrate or extrapolate
        to; a test value outside it is refused.
    redesigns : sequence of Redesign
        The design history: for each fleet, redesigns ``1, 2, ...`` in order.
    envelope : float
        Highest speed flown in a flight test, units of ``V_DFS`` (default
        ``V_D = V_DFS / 1.15``): a "no flutter up to V" above it must be marked
        ``extrapolated``.
    """

    n_fleets: int
    n_aircraft: int
    tests: Sequence[FlightTest] = ()
    records: Sequence[FleetRecord] = ()
    fleet_names: Sequence[str] | None = None
    measurement_error: float = 0.01
    test_speed_range: tuple[float, float] = (0.5, 1.6)
    redesigns: Sequence[Redesign] = ()
    envelope: float = 1.0 / 1.15
    _arrays: dict[str, NDArray] = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        self.n_fleets = positive_int("n_fleets", self.n_fleets)
        self.n_aircraft = positive_int("n_aircraft", self.n_aircraft)
        self.measurement_error = positive("measurement_error", self.measurement_error)
        lo, hi = (finite_scalar("test_speed_range[0]", self.test_speed_range[0]),
                  finite_scalar("test_speed_range[1]", self.test_speed_range[1]))
        if not 0 < lo < hi:
            raise InputError(f"test_speed_range must satisfy 0 < lo < hi, got {(lo, hi)}")
        self.test_speed_range = (lo, hi)
        self.envelope = positive("envelope", self.envelope)
        self.tests = list(self.tests)
        self.records = list(self.records)
        self.redesigns = list(self.redesigns)
        self._factors: list[list[float]] = self._design_history()
        if self.fleet_names is None:
            self.fleet_names = [f"fleet_{j}" for j in range(self.n_fleets)]
        names = list(self.fleet_names)
        if len(names) != self.n_fleets or len(set(names)) != len(names):
            raise InputError(
                f"fleet_names must hold {self.n_fleets} distinct names, got {names!r}"
            )
        self.fleet_names = names
        for i, t in enumerate(self.tests):
            self._check_test(f"tests[{i}]", t)
        for i, r in enumerate(self.records):
            if not 0 <= int(r.fleet) < self.n_fleets:
                raise InputError(f"records[{i}].fleet={r.fleet} outside 0..{self.n_fleets - 1}")
            positive(f"records[{i}].value", r.value)
            positive(f"records[{i}].sd", r.sd)
        non_negative("measurement_error", self.measurement_error)

    def _design_history(self) -> list[list[float]]:
        """``factors[f][d]``: cumulative factor of design ``d`` of fleet ``f``, from the
        redesigns (checked: a fleet's redesigns numbered 1, 2, ..., factors > 0)."""
        factors: list[list[float]] = [[1.0] for _ in range(self.n_fleets)]
        for i, rd in enumerate(self.redesigns):
            where = f"redesigns[{i}]"
            if not isinstance(rd, Redesign):
                raise InputError(f"{where} must be a Redesign, got {rd!r}")
            if not 0 <= int(rd.fleet) < self.n_fleets:
                raise InputError(f"{where}.fleet={rd.fleet} outside 0..{self.n_fleets - 1}")
            fac = finite_scalar(f"{where}.factor", rd.factor)
            if fac <= 0:
                raise InputError(f"{where}.factor={fac!r}: a redesign factor must be > 0 "
                                 "(it multiplies every flutter speed of the fleet)")
            hist = factors[int(rd.fleet)]
            if int(rd.design) != len(hist):
                raise InputError(
                    f"{where}: fleet {rd.fleet} redesign numbered {rd.design}, expected "
                    f"{len(hist)} (redesigns of a fleet are numbered 1, 2, ... in order)")
            hist.append(hist[-1] * fac)
        return factors

    def _check_test(self, where: str, t: FlightTest) -> None:
        """A flight test's fleet, aircraft and design exist, its value is in the tested
        speed range, and a censored value above the envelope is marked extrapolated."""
        if not 0 <= int(t.fleet) < self.n_fleets:
            raise InputError(f"{where}.fleet={t.fleet} outside 0..{self.n_fleets - 1}")
        if not 0 <= int(t.aircraft) < self.n_aircraft:
            raise InputError(
                f"{where}.aircraft={t.aircraft} outside 0..{self.n_aircraft - 1}"
            )
        d = t.design
        if isinstance(d, bool) or not isinstance(d, int | np.integer) or d < 0:
            raise InputError(f"{where}.design must be an integer >= 0, got {d!r}")
        n_des = len(self._factors[int(t.fleet)])
        if d >= n_des:
            raise InputError(
                f"{where}.design={d}: fleet {t.fleet} has designs 0..{n_des - 1} only "
                "(add the Redesign record first)")
        v = finite_scalar(f"{where}.value", t.value)
        kind = "censored test ('no flutter up to V')" if t.censored else "measured value"
        lo, hi = self.test_speed_range
        if v > hi:
            raise InputError(
                f"{where}: {kind} {v} is above the tested speed range "
                f"test_speed_range={self.test_speed_range}"
            )
        if v < lo:
            raise InputError(
                f"{where}: {kind} {v} is below the tested speed range "
                f"test_speed_range={self.test_speed_range}"
            )
        # (1e-4: a value written to 4 digits, 0.8696 for V_D = 1/1.15 V_DFS, is at V_D)
        if t.censored and v > self.envelope * (1 + 1e-4) and not t.extrapolated:
            raise InputError(
                f"{where}: censored test ('no flutter up to V') {v} is above the flight "
                f"envelope V_D = {self.envelope:.4g} V_DFS; a flight test is flown at or "
                "below V_D, so a higher value must be marked extrapolated=True (it then "
                f"carries the {100 * self.measurement_error:g} % extrapolation uncertainty)"
            )

    def design_factor(self, fleet: int, design: int | None = None) -> float:
        """Cumulative factor of ``design`` of ``fleet`` over design 0 (default: its
        latest, the certified design)."""
        hist = self._factors[int(fleet)]
        return hist[-1] if design is None else hist[int(design)]

    def final_factors(self) -> NDArray[np.float64]:
        """Per fleet, the cumulative factor of its latest (certified) design."""
        return np.array([h[-1] for h in self._factors], dtype=float)

    def arrays(self) -> dict[str, NDArray]:
        """Index/value arrays for the model: measured, censored and record observations
        (``*_factor``: cumulative redesign factor of the design each test was flown on)."""
        meas = [t for t in self.tests if not t.censored]
        cens = [t for t in self.tests if t.censored]
        return {
            "meas_fleet": np.array([t.fleet for t in meas], dtype=np.int64),
            "meas_aircraft": np.array([t.aircraft for t in meas], dtype=np.int64),
            "meas_value": np.array([t.value for t in meas], dtype=float),
            "meas_factor": np.array([self.design_factor(t.fleet, t.design) for t in meas],
                                    dtype=float),
            "cens_fleet": np.array([t.fleet for t in cens], dtype=np.int64),
            "cens_aircraft": np.array([t.aircraft for t in cens], dtype=np.int64),
            "cens_value": np.array([t.value for t in cens], dtype=float),
            "cens_factor": np.array([self.design_factor(t.fleet, t.design) for t in cens],
                                    dtype=float),
            "final_factor": self.final_factors(),
            "rec_fleet": np.array([r.fleet for r in self.records], dtype=np.int64),
            "rec_value": np.array([r.value for r in self.records], dtype=float),
            "rec_sd": np.array([r.sd for r in self.records], dtype=float),
        }


def simulate_fleet_data(
    n_fleets: int,
    n_aircraft: int,
    rng: np.random.Generator | int | None,
    y_mean: float = 0.9,
    y_std: float = 0.09,
    cov_x: float = 0.04,
    tests_per_fleet: int = 2,
    censored_fraction: float = 0.25,
    record_fraction: float = 0.5,
    record_sd: float = 0.02,
    measurement_error: float = 0.01,
) -> tuple[FleetData, dict[str, NDArray[np.float64]]]:
    """Synthetic data from the METHOD.md model (for tests and benchmarks).

    Each fleet gets ``tests_per_fleet`` tests on distinct aircraft; a fraction of them
    are censored at 0.95 of the true speed ("no flutter up to V"); a fraction of the
    fleets have a record of their ``Y``.

    Parameters
    ----------
    n_fleets, n_aircraft : int
        Fleets and aircraft slots per fleet.
    rng : Generator, int or None
        Randomness.
    y_mean, y_std, cov_x : float
        The true model (METHOD.md sec. 4).
    tests_per_fleet : int
        Flight tests per fleet.
    censored_fraction : float
        Share of the tests censored.
    record_fraction : float
        Share of the fleets with a record of ``Y``.
    record_sd : float
        The records' standard deviation.
    measurement_error : float
        Relative flight-test error (sd).

    Returns
    -------
    data : FleetData
        The observations.
    truth : dict
        ``y`` (per fleet) and ``x`` (per fleet and aircraft), the true values.
    """
    gen = np.random.default_rng(rng)
    n_fleets = positive_int("n_fleets", n_fleets)
    n_aircraft = positive_int("n_aircraft", n_aircraft)
    k = min(positive_int("tests_per_fleet", tests_per_fleet), n_aircraft)
    y = y_mean + y_std * gen.standard_normal(n_fleets)
    x = y[:, None] * (1 + cov_x * gen.standard_normal((n_fleets, n_aircraft)))
    tests: list[FlightTest] = []
    for j in range(n_fleets):
        for a in gen.choice(n_aircraft, size=k, replace=False):
            xm = float(x[j, a] * (1 + measurement_error * gen.standard_normal()))
            if gen.random() < censored_fraction:
                v = round(0.95 * float(x[j, a]), 6)
                # above V_D a "no flutter up to V" is an extrapolation of the flown points
                tests.append(FlightTest(j, int(a), v, True,
                                        extrapolated=v > 1.0 / 1.15))
            else:
                tests.append(FlightTest(j, int(a), xm, False))
    records = [
        FleetRecord(j, float(y[j] + record_sd * gen.standard_normal()), record_sd)
        for j in range(n_fleets)
        if gen.random() < record_fraction
    ]
    data = FleetData(n_fleets, n_aircraft, tests, records, measurement_error=measurement_error)
    return data, {"y": y, "x": x}
