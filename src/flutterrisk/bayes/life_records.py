"""Fleet maintenance records of in-service damage: schema, validation, synthetic generator.

Two tidy tables (CSV or Parquet, read with pandas), one row per event:

``inspections`` -- one row per scheduled inspection performed

============  =======  ==========================================================
column        type     meaning
============  =======  ==========================================================
aircraft      str      tail number / identifier
time_fh       float    aircraft flight hours at the inspection (> 0), strictly
                       increasing per aircraft; the aircraft entered service at 0
programme     str      inspection programme (a key of the POD mapping)
area_m2       float    inspected torsion-box skin area (> 0, one value per aircraft)
============  =======  ==========================================================

``findings`` -- one row per damage found (and repaired)

============  =======  ==========================================================
aircraft      str      must appear in ``inspections``
time_fh       float    the inspection that found it (must match a row of that
                       aircraft in ``inspections``)
damage_type   str      e.g. ``"hole"``, ``"delamination"``
size_mm       float    measured size (> 0, at least the reporting threshold)
============  =======  ==========================================================

Detection censoring: damages that were never found leave no row; the likelihood of
:mod:`flutterrisk.bayes.life_model` accounts for them through the POD curves (a
damage missed at one inspection may be found at a later one).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from flutterrisk.errors import InputError
from flutterrisk.life.model import PODCurve

__all__ = [
    "FINDING_COLUMNS",
    "INSPECTION_COLUMNS",
    "MaintenanceRecords",
    "TrueDamageProcess",
    "synthetic_records",
    "validate_records",
]


INSPECTION_COLUMNS = ("aircraft", "time_fh", "programme", "area_m2")
FINDING_COLUMNS = ("aircraft", "time_fh", "damage_type", "size_mm")


@dataclass(frozen=True)
class MaintenanceRecords:
    """Validated inspection and finding tables (see the module docstring for the schema).

    Attributes
    ----------
    inspections : pandas.DataFrame
        One row per inspection: ``aircraft``, ``time_fh`` (FH), ``programme``,
        ``area_m2`` (m^2).
    findings : pandas.DataFrame
        One row per damage found: ``aircraft``, ``time_fh`` (FH), ``damage_type``,
        ``size_mm`` (mm).
    """

    inspections: pd.DataFrame
    findings: pd.DataFrame

    @property
    def aircraft(self) -> list[str]:
        """Aircraft identifiers in the records."""
        return sorted(self.inspections["aircraft"].unique().tolist())

    def to_csv(self, directory: str | Path) -> tuple[Path, Path]:
        """Write ``inspections.csv`` and ``findings.csv`` into ``directory``."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        a, b = d / "inspections.csv", d / "findings.csv"
        self.inspections.to_csv(a, index=False)
        self.findings.to_csv(b, index=False)
        return a, b


def _read(obj: Any, name: str) -> pd.DataFrame:
    if isinstance(obj, pd.DataFrame):
        return obj.copy()
    p = Path(obj)
    if not p.exists():
        raise InputError(f"{name}: file {p} does not exist")
    return pd.read_parquet(p) if p.suffix in (".parquet", ".pq") else pd.read_csv(p)


def validate_records(inspections: Any, findings: Any,
                     programmes: Sequence[str] | None = None,
                     damage_types: Sequence[str] | None = None,
                     size_threshold: float | Mapping[str, float] = 0.0) -> MaintenanceRecords:
    """Read (DataFrame, CSV or Parquet path) and check both tables.

    Parameters
    ----------
    inspections, findings : pandas.DataFrame, str or Path
        The tables, or CSV/Parquet files of them.
    programmes : sequence of str, optional
        The programmes allowed (default any).
    damage_types : sequence of str, optional
        The damage types allowed (default any).
    size_threshold : float or mapping of str to float, optional
        Reporting threshold (mm), overall or per damage type: smaller findings are
        refused.

    Returns
    -------
    MaintenanceRecords
        The checked tables.

    Raises
    ------
    InputError
        Missing columns, non-positive times or areas, times not increasing per aircraft,
        an area that changes within an aircraft, unknown programmes or damage types,
        findings of an unknown aircraft or at a time with no inspection, negative or
        sub-threshold sizes.
    """
    ins = _read(inspections, "inspections")
    fnd = _read(findings, "findings")
    for df, cols, name in ((ins, INSPECTION_COLUMNS, "inspections"),
                           (fnd, FINDING_COLUMNS, "findings")):
        missing = [c for c in cols if c not in df.columns]
        if missing:
            raise InputError(f"{name}: missing columns {missing} (schema: {list(cols)})")
    ins = _checked_inspections(ins[list(INSPECTION_COLUMNS)].copy(), programmes)
    fnd = _checked_findings(fnd[list(FINDING_COLUMNS)].copy(), set(ins["aircraft"]),
                            damage_types, size_threshold)
    keys = set(zip(ins["aircraft"], ins["time_fh"], strict=True))
    for r, row in enumerate(fnd.itertuples(index=False)):
        if (row.aircraft, row.time_fh) not in keys:
            raise InputError(f"findings row {r}: aircraft {row.aircraft!r} has no inspection "
                             f"at time_fh={row.time_fh}")
    return MaintenanceRecords(ins.reset_index(drop=True), fnd.reset_index(drop=True))


def _checked_inspections(ins: pd.DataFrame,
                         programmes: Sequence[str] | None) -> pd.DataFrame:
    """The inspections with aircraft as str and positive float times and areas, checked:
    programmes known, per aircraft times strictly increasing and one area."""
    ins["aircraft"] = ins["aircraft"].astype(str)
    for col in ("time_fh", "area_m2"):
        v = pd.to_numeric(ins[col], errors="coerce")
        bad = ~(np.isfinite(v) & (v > 0))
        if bad.any():
            r = int(np.argmax(bad.to_numpy()))
            raise InputError(f"inspections row {r}: {col} must be a number > 0, got "
                             f"{ins[col].iloc[r]!r}")
        ins[col] = v.astype(float)
    if programmes is not None:
        unknown = sorted(set(ins["programme"]) - set(programmes))
        if unknown:
            raise InputError(f"inspections: unknown programme(s) {unknown}; "
                             f"POD curves are given for {sorted(programmes)}")
    for ac, g in ins.groupby("aircraft", sort=False):
        t = g["time_fh"].to_numpy()
        if np.any(np.diff(t) <= 0):
            raise InputError(f"inspections of aircraft {ac!r}: time_fh must be strictly "
                             f"increasing in file order, got {t.tolist()}")
        if g["area_m2"].nunique() != 1:
            raise InputError(f"inspections of aircraft {ac!r}: area_m2 must be constant")
    return ins


def _checked_findings(fnd: pd.DataFrame, known: set[str],
                      damage_types: Sequence[str] | None,
                      size_threshold: float | Mapping[str, float]) -> pd.DataFrame:
    """The findings with aircraft as str and float sizes and times, checked: aircraft in
    ``known``, sizes > 0 and not below their type's threshold, damage types known."""
    fnd["aircraft"] = fnd["aircraft"].astype(str)
    unknown_ac = sorted(set(fnd["aircraft"]) - known)
    if unknown_ac:
        raise InputError(f"findings: unknown aircraft {unknown_ac} (not in inspections)")
    s = pd.to_numeric(fnd["size_mm"], errors="coerce")
    bad = ~(np.isfinite(s) & (s > 0))
    if bad.any():
        r = int(np.argmax(bad.to_numpy()))
        raise InputError(f"findings row {r}: size_mm must be a number > 0, got "
                         f"{fnd['size_mm'].iloc[r]!r}")
    fnd["size_mm"] = s.astype(float)
    fnd["time_fh"] = pd.to_numeric(fnd["time_fh"], errors="coerce").astype(float)
    if damage_types is not None:
        unknown_t = sorted(set(fnd["damage_type"]) - set(damage_types))
        if unknown_t:
            raise InputError(f"findings: unknown damage type(s) {unknown_t}; "
                             f"expected {sorted(damage_types)}")
    for r, row in enumerate(fnd.itertuples(index=False)):
        thr = (size_threshold.get(str(row.damage_type), 0.0)
               if isinstance(size_threshold, Mapping) else float(size_threshold))
        if row.size_mm < thr:
            raise InputError(f"findings row {r}: size_mm {row.size_mm} is below the "
                             f"reporting threshold {thr} of {row.damage_type!r}")
    return fnd


@dataclass(frozen=True)
class TrueDamageProcess:
    """Parameters of a synthetic fleet (the truth the inference should recover).

    ``rate`` per m^2 per FH and ``size_scale`` (mm) per damage type; sizes are
    ``size_threshold + Exp(size_scale)`` (mm), as in :class:`flutterrisk.life.DamageType`.

    Attributes
    ----------
    rate : mapping of str to float
        Damage rate per damage type (per m^2 per FH).
    size_scale : mapping of str to float
        Exponential size scale per type (mm).
    size_threshold : mapping of str to float
        Size threshold per type (mm).
    """

    rate: Mapping[str, float]
    size_scale: Mapping[str, float]
    size_threshold: Mapping[str, float]


def synthetic_records(truth: TrueDamageProcess, pods: Mapping[str, PODCurve],
                      schedule: Mapping[str, float], n_aircraft: int, hours: float,
                      area_m2: float = 12.0, rng: Any = None) -> MaintenanceRecords:
    """Simulate maintenance records of a fleet with known damage parameters.

    Each aircraft flies ``hours`` FH; programme ``k`` inspects every ``schedule[k]`` FH
    (offset by a random phase per aircraft) with hit/miss POD ``pods[k]``; damages
    arrive as Poisson processes with the true rates, sizes exponential; a damage is
    found (and repaired) at the first successful inspection after its arrival.

    Parameters
    ----------
    truth : TrueDamageProcess
        The true damage parameters.
    pods : mapping of str to PODCurve
        The hit/miss POD of each programme (sizes in mm).
    schedule : mapping of str to float
        Inspection interval of each programme (FH).
    n_aircraft : int
        Aircraft.
    hours : float
        Flight hours per aircraft.
    area_m2 : float, optional
        Inspected skin area per aircraft (m^2).
    rng : int, Generator or None
        Seed or generator.

    Returns
    -------
    MaintenanceRecords
        The simulated (validated) records.
    """
    g = np.random.default_rng(rng)
    if set(schedule) - set(pods):
        raise InputError(f"schedule programmes {sorted(schedule)} need POD curves")
    ins_rows: list[tuple[str, float, str, float]] = []
    fnd_rows: list[tuple[str, float, str, float]] = []
    for a in range(int(n_aircraft)):
        ac = f"AC{a:04d}"
        events = []
        for prog, dt in schedule.items():
            phase = g.random() * dt
            events += [(t, prog) for t in np.arange(phase + dt * 1e-9, hours, dt) if t > 0]
        events.sort()
        times = np.array([e[0] for e in events])
        progs = [e[1] for e in events]
        for t, p in events:
            ins_rows.append((ac, float(t), p, area_m2))
        for dtype, lam in truth.rate.items():
            n = g.poisson(lam * area_m2 * hours)
            arr = g.random(n) * hours
            size = truth.size_threshold[dtype] + g.exponential(truth.size_scale[dtype], n)
            for ta, s in zip(arr, size, strict=True):
                for i in np.nonzero(times > ta)[0]:
                    if g.random() < float(pods[progs[i]](s)):
                        fnd_rows.append((ac, float(times[i]), dtype, float(s)))
                        break
    ins = pd.DataFrame(ins_rows, columns=list(INSPECTION_COLUMNS))
    fnd = pd.DataFrame(fnd_rows, columns=list(FINDING_COLUMNS))
    return validate_records(ins, fnd, programmes=list(pods), damage_types=list(truth.rate),
                            size_threshold=dict(truth.size_threshold))
