"""``virtual_tests.sample.summarize`` as a typed result (issue 26): the fields, and a
``to_dict()`` with the keys of the dict it returned before (``flutterrisk sample --json``)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from flutterrisk.virtual_tests.sample import RunStoreSummary, SpeedStats, summarize


def _ds() -> xr.Dataset:
    v = np.array([100.0, 110.0, 120.0, np.nan, 90.0, np.nan])
    status = np.array(["ok", "ok", "ok", "no_flutter", "ok", "failed"])
    cls = np.array(["bt", "bt", "fin", "", "bt", ""])
    return xr.Dataset({"flutter_speed": ("run", v), "status": ("run", status),
                       "mechanism_class": ("run", cls)})


def test_summarize_fields_and_dict() -> None:
    s = summarize(_ds())
    assert isinstance(s, RunStoreSummary)
    assert (s.n_runs, s.n_ok, s.n_no_flutter, s.n_failed) == (6, 4, 1, 1)
    # 90, 100, 110, 120: mean 105, sample sd sqrt(500/3)
    assert s.flutter_speed == SpeedStats(4, 105.0, pytest.approx(math.sqrt(500 / 3) / 105))
    assert list(s.by_mechanism) == ["bt", "fin"]
    assert s.by_mechanism["bt"].n == 3 and s.by_mechanism["bt"].mean == pytest.approx(100.0)
    assert s.by_mechanism["fin"] == SpeedStats(1, 120.0, 0.0)
    d = s.to_dict()
    assert list(d) == ["n_runs", "n_ok", "n_no_flutter", "n_failed", "flutter_speed",
                       "by_mechanism"]
    assert d["flutter_speed"] == {"n": 4, "mean": 105.0, "cov": s.flutter_speed.cov}
    assert d["by_mechanism"]["fin"] == {"n": 1, "mean": 120.0, "cov": 0.0}


def test_no_flutter_at_all() -> None:
    ds = _ds().isel(run=[3, 5])
    s = summarize(ds)
    assert s.flutter_speed.n == 0 and math.isnan(s.flutter_speed.mean)
    assert s.by_mechanism == {}
