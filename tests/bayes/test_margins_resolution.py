"""The margins stage's POFs resolved or marked, and the design margin for a target POF
(issue 25 sec. 4): :mod:`flutterrisk.bayes.margins`.

References are closed forms: an exponentially tilted Normal for the tail share, the
Normal ``P[m U < 1] = Phi((1/m - 1) / c)`` for the root of ``margin_for_pof``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special, stats

from flutterrisk.bayes.fleet_pof import JobXPopulation
from flutterrisk.bayes.grid import NormalX
from flutterrisk.bayes.margins import (
    POF_COLUMNS,
    margin_for_pof,
    pof_versus_margin,
    reported_value,
    u_tail_share,
    validation_coverage,
)
from flutterrisk.errors import InputError
from flutterrisk.life.service_life import life_config
from flutterrisk.life.systemic import YLaw
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.flight_tests import DesignCase
from flutterrisk.reliability.gridlaw import GridLaw

COV = 0.05
U = GridLaw.tabulate(Normal(1.0, COV), 1.0 + 40 * COV)


def test_tail_share_of_a_tilted_normal() -> None:
    # E[e^{-U/s}; U < c] / E[e^{-U/s}] for U ~ N(1, sd^2): the tilt moves the Normal to
    # mean 1 - sd^2/s, so the share is Phi((c - 1 + sd^2/s) / sd). The cut is a cell edge
    # of the table, so only the midpoint rule errs: (du/s)^2/24 relative per cell, du
    # ~3.8e-4 here, below 1e-4; 1e-3 allows for the table's own CDF interpolation.
    s = 0.01
    c = float(U.edges[np.searchsorted(U.edges, 0.8)])
    exact = special.ndtr((c - 1.0 + COV ** 2 / s) / COV)
    got = u_tail_share(lambda x: -x / s, U, c)
    assert got == pytest.approx(exact, abs=1e-3)
    # over a law of Y with P = 1 everywhere the share is F_U(c) whatever Y is; the
    # table's cell probabilities are its CDF differences at the edges, so exact to
    # rounding
    y = YLaw.normal(1.0, 0.1, n=201)
    f_u = special.ndtr((c - 1.0) / COV)
    assert u_tail_share(lambda x: np.zeros_like(x), U, c, y) == pytest.approx(f_u, rel=1e-6)


def test_coverage_cut_is_the_kth_lowest_run() -> None:
    u = np.array([1.02, 0.97, np.nan, 0.91, 1.1, 0.95])
    cv = validation_coverage(u, k=2, max_share=0.1, source="test")
    assert cv.u_cut == 0.95 and cv.n_runs == 5 and cv.k == 2
    assert math.isinf(validation_coverage(u, k=9, max_share=0.1, source="t").u_cut)
    with pytest.raises(InputError, match="max_share"):
        validation_coverage(u, k=2, max_share=1.0, source="t")
    with pytest.raises(InputError, match="k must be an integer"):
        validation_coverage(u, k=0, max_share=0.1, source="t")


def _normal_pof(c: float):  # type: ignore[no-untyped-def]
    return lambda m: (float(special.ndtr((1.0 / m - 1.0) / c)), 0.0)


def test_margin_for_a_target_pof_closed_form() -> None:
    # P(m) = P[m U < 1], U ~ N(1, c^2): P(m*) = t at m* = 1 / (1 + c Phi^-1(t))
    c, t = 0.05, 1e-7
    exact = 1.0 / (1.0 + c * special.ndtri(t))
    r = margin_for_pof(_normal_pof(c), t, [1.05, 1.1, 1.2], tol=1e-4)
    assert r.found
    # exact POF: the interval is the bisection tolerance alone, and ln P is smooth, so
    # the interpolated root is well inside it
    assert r.margin is not None and abs(r.margin - exact) <= 1e-4
    assert r.margin_ci is not None
    lo, hi = r.margin_ci
    assert lo <= exact <= hi and hi - lo == pytest.approx(2e-4, rel=1e-9)
    # a target below the POF at every margin tried: not found, said why
    r = margin_for_pof(_normal_pof(c), 1e-300, [1.05, 1.1], max_margin=1.3)
    assert not r.found and "stays above the target" in str(r.reason)
    assert not margin_for_pof(_normal_pof(c), 0.9, [1.05]).found
    with pytest.raises(InputError, match="target POF"):
        margin_for_pof(_normal_pof(c), 0.0, [1.05])


def test_margin_for_a_monte_carlo_pof_has_an_honest_interval() -> None:
    # the same P by Monte Carlo with common random numbers (one sample of U for every
    # m), n = 1e6 at t = 1e-3: the 2-SE interval covers the exact root (seed fixed)
    c, t, n = 0.05, 1e-3, 1_000_000
    u = 1.0 + c * np.random.default_rng(3).standard_normal(n)

    def mc(m: float) -> tuple[float, float]:
        p = float(np.mean(m * u < 1.0))
        return p, math.sqrt(p * (1 - p) / n)

    exact = 1.0 / (1.0 + c * special.ndtri(t))
    r = margin_for_pof(mc, t, [1.05, 1.1, 1.2])
    assert r.margin_ci is not None
    lo, hi = r.margin_ci
    assert lo <= exact <= hi
    # the half-width is 2 SE through the slope plus the tolerance: rel SE 3.2 %, slope
    # d ln P / dm = -phi(z)/Phi(z) / (c m^2) ~ -52 at m* ~ 1.18: ~1.3e-3 + 1e-3
    assert 1.5e-3 < 0.5 * (hi - lo) < 4e-3


def _margins(active=None, cases=(1.05, 1.3, 1.35)):  # type: ignore[no-untyped-def]
    xpop = JobXPopulation("normal", NormalX(COV), U, None, None, {})

    def case_of(m: float) -> DesignCase:
        return DesignCase("design", 1.05 * m / 1.15, 0.08 * m / 1.15, COV, 1.15, "test")

    # 300 validation runs of the same Normal U: the 5th lowest at ~0.88
    runs = stats.norm(1.0, COV).ppf((np.arange(300) + 0.5) / 300)
    cov = validation_coverage(runs, k=5, max_share=0.1, source="test runs")
    return pof_versus_margin([(m, case_of(m)) for m in cases], xpop,
                             life_config(60_000.0, 1.0, damage_zone=False), None,
                             lives=2000, rate_factor=1.0, size_factor=1.0, fleets=50,
                             aircraft=5, measurement_error=0.0, replicates=2,
                             extra_margin=False, certification_margin=1.15, seed=5,
                             coverage=cov, active=active)


def test_a_pof_beyond_the_coverage_is_marked_and_not_drawn() -> None:
    calls = []

    def active(m: float):  # type: ignore[no-untyped-def]
        calls.append(m)
        if m == 1.3:  # a direct-chain estimate that met its rules
            return {"pof": 1.23e-6, "cov": 0.05, "n_calls": 140, "resolved": True}
        return None  # beyond the budget

    res = _margins(active)
    rows = res.rows
    r0, r1, r2 = rows
    # m = 1.05: [E9] at Y = 1 is P[1.05 U < V_a] ~ Phi(-0.95) ~ 0.17, of which U below
    # the 5th lowest run (~0.88, P ~ 0.008) carries about 5 %: covered, shown as is
    assert r0["resolution"]["pof_e9_y1"]["status"] == "covered"
    assert r0["resolution"]["pof_e9_y1"]["u_share_below"] < 0.1
    assert reported_value(r0, "pof_e9_y1") == r0["pof_e9_y1"]
    # m = 1.3, 1.35: [E9] ~ P[U < 0.77] ~ 2e-6, all of it from below the runs
    assert calls == [1.3, 1.35]
    for r in (r1, r2):
        assert r["resolution"]["pof_e9_y1"]["u_share_below"] > 0.99
        assert r["pof_e9_y1"] > 0  # the quadrature's number stays beside the mark
    assert r1["resolution"]["pof_e9_y1"]["status"] == "active_learning"
    assert reported_value(r1, "pof_e9_y1") == 1.23e-6
    assert r2["resolution"]["pof_e9_y1"]["status"] == "not_resolved"
    assert "beyond its budget" in r2["resolution"]["pof_e9_y1"]["reason"]
    assert reported_value(r2, "pof_e9_y1") is None
    s = res.to_dict()
    assert {"margin": 1.35, "column": "pof_e9_y1"} in s["not_resolved"]
    assert all(set(r["reported"]) == set(POF_COLUMNS) for r in rows)
    assert all((reported_value(r, k) is None) == ({"margin": r["margin"], "column": k} in
                                                  s["not_resolved"])
               for r in rows for k in POF_COLUMNS)

    from flutterrisk.bayes.figures import pof_versus_margin_figure

    fig = pof_versus_margin_figure(res, 1.96)
    ax = fig.axes[0]
    e9 = next(ln for ln in ax.lines if str(ln.get_label()).startswith("comparison: [E9]"))
    y = np.asarray(e9.get_ydata(), dtype=float)
    assert y[0] == pytest.approx(r0["pof_e9_y1"]) and np.isnan(y[1]) and np.isnan(y[2])
    # the unresolved points: open circles on the axis floor, one legend entry
    floor = ax.get_ylim()[0]
    opened = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_mfc() == "none"]
    n_unresolved = len(s["not_resolved"])
    assert len(opened) == n_unresolved >= 1
    assert all(np.asarray(ln.get_ydata())[0] == floor for ln in opened)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert sum(t.startswith("not resolved") for t in labels) == 1
    assert any("active learning" in t for t in labels)
    # no drawn value at 1.35 of the [E9] column anywhere (line, star or floor marker
    # excepted): the active-learning star is at 1.3 only
    star = next(ln for ln in ax.lines if ln.get_marker() == "*")
    assert list(np.asarray(star.get_xdata(), dtype=float)) == [1.3]
    import matplotlib.pyplot as plt

    plt.close(fig)


def test_without_active_learning_the_reason_says_off() -> None:
    rows = _margins(None, cases=(1.3,)).rows
    st = rows[0]["resolution"]["pof_e9_y1"]
    assert st["status"] == "not_resolved" and "active learning off" in st["reason"]
