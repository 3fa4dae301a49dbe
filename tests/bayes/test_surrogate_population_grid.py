"""The grid posterior of Y with a tabulated X population (TabulatedX, issue 22 sec. 3).

References: METHOD.md's Normal X (NormalX, the exact trapezoid of pof_expr) for a
Normal U, and for a bimodal U a brute-force nested adaptive quadrature (scipy quad over U
inside a fine trapezoid over Y) written here from the model's definition.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, stats

from flutterrisk.bayes.data import FleetData, FlightTest
from flutterrisk.bayes.grid import NormalX, TabulatedX, grid_posterior, prior_pof_quadrature
from flutterrisk.reliability.airspeed import FLAPS_EXTENDED, FLAPS_RETRACTED
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.gridlaw import GridLaw

COV = 0.0318


def _data(measured: float) -> FleetData:
    return FleetData(1, 1, [FlightTest(0, 0, measured)], [], ["tested"],
                     measurement_error=0.01, envelope=1.0 / 1.15)


def test_normal_u_reproduces_normal_x() -> None:
    """The demo's case in case-file form (Y ~ N(1.5339, 0.1534), one test measured 1.47):
    a tabulated Normal U gives METHOD.md's NormalX answers, prior and posterior, to the
    midpoint rule's 1e-4."""
    law = GridLaw.tabulate(Normal(1.0, COV), 1.0 + 40 * COV, 4000)
    tx = TabulatedX(law, "normal_tabulated")
    ym, ys = 1.533913, 0.1533913
    for air in (FLAPS_RETRACTED, FLAPS_EXTENDED):
        a = prior_pof_quadrature(ym, ys, tx, air, 1.15).value
        b = prior_pof_quadrature(ym, ys, NormalX(COV), air, 1.15).value
        assert a == pytest.approx(b, rel=1e-4)
    g1 = grid_posterior(_data(1.47), 0, ym, ys, COV, 1.15, x_population=tx)
    g0 = grid_posterior(_data(1.47), 0, ym, ys, COV, 1.15)
    # the likelihood by the midpoint rule on 3e-4 cells against its width of ~1.5e-2 in U:
    # (3e-4 / 1.5e-2)^2 / 24 = 1.7e-5 relative, which moves Y's moments by far less
    assert g1.mean == pytest.approx(g0.mean, rel=1e-6) and g1.sd == pytest.approx(g0.sd,
                                                                                  rel=1e-4)
    for k in ("flaps_retracted", "flaps_extended"):
        assert g1.pof[k]["mean"] == pytest.approx(g0.pof[k]["mean"], rel=1e-3)
        assert g1.pof[k]["x_population"] == "normal_tabulated"


def test_bimodal_population_against_brute_force() -> None:
    """A bimodal U (70 % N(0.98, 0.025) + 30 % N(1.047, 0.008), the demo's two mechanisms'
    shape) against nested adaptive quadrature: posterior mean of Y and posterior mean POF
    (flaps extended, where it is ~1e-9, well inside float range)."""
    w, m1, s1, m2, s2 = 0.7, 0.98, 0.025, 1.047, 0.008

    c = 1.0 / math.sqrt(2 * math.pi)

    def npdf(x: float, m: float, s: float) -> float:
        return c / s * math.exp(-0.5 * ((x - m) / s) ** 2)

    def f_u(u: float) -> float:
        return w * npdf(u, m1, s1) + (1 - w) * npdf(u, m2, s2)

    def sf(v: float) -> float:  # Gumbel exceedance [E4]
        return -math.expm1(-math.exp(-(v - air.mu) / air.beta))

    e = np.linspace(0.6, 1.4, 8001)
    lc = np.log(w * stats.norm.cdf(e, m1, s1) + (1 - w) * stats.norm.cdf(e, m2, s2))
    law = GridLaw.from_logcdf(e, lc)
    tx = TabulatedX(law, "bimodal")
    ym, ysd, meas, me, air, m = 1.3, 0.13, 1.28, 0.01, FLAPS_EXTENDED, 1.15
    g = grid_posterior(_data(meas), 0, ym, ysd, COV, m, x_population=tx)
    # brute force; Y where the likelihood is not negligible (meas / Y within U's support)
    yb = np.linspace(1.0, 1.7, 281)
    lik = np.array([integrate.quad(lambda u, y=y: f_u(u) * npdf(meas, y * u, me * y * u),
                                   0.6, 1.4, points=[m1, m2, meas / y], limit=200)[0]
                    for y in yb])
    post = stats.norm.pdf(yb, ym, ysd) * lik
    post /= integrate.trapezoid(post, yb)
    ey = integrate.trapezoid(post * yb, yb)
    pf = np.array([integrate.quad(lambda u, y=y: f_u(u) * sf(m * y * u), 0.6, 1.4,
                                  points=[m1, m2], limit=200)[0] for y in yb])
    pof = integrate.trapezoid(post * pf, yb)
    assert g.mean == pytest.approx(ey, rel=1e-5)
    assert g.pof["flaps_extended"]["mean"] == pytest.approx(pof, rel=2e-3)
    assert 1e-12 < pof < 1e-3


def test_chebyshev_interpolant_equals_direct_sum() -> None:
    law = GridLaw.tabulate(Normal(1.0, COV), 1.0 + 40 * COV, 4000)
    tx = TabulatedX(law)
    y = np.linspace(0.4, 2.7, 600)
    direct = TabulatedX(law, n_nodes=10_000).log_pof(y, FLAPS_RETRACTED, 1.15)
    interp = tx.log_pof(y, FLAPS_RETRACTED, 1.15)
    ok = direct > -700
    assert np.max(np.abs(interp[ok] - direct[ok]) / np.maximum(1.0, np.abs(direct[ok]))) < 1e-8


def test_far_tail_fraction() -> None:
    """The share of the POF from U below a cut: 0 below the lowest cell, 1 above all."""
    law = GridLaw.tabulate(Normal(1.0, COV), 1.0 + 40 * COV, 4000)
    lo = float(law.edges[0])
    g = grid_posterior(_data(1.47), 0, 1.5339, 0.1534, COV, 1.15,
                       x_population=TabulatedX(law, tail_cut=lo))
    assert g.pof["flaps_retracted"]["far_tail_fraction"] == 0.0
    g = grid_posterior(_data(1.47), 0, 1.5339, 0.1534, COV, 1.15,
                       x_population=TabulatedX(law, tail_cut=1.0))
    f = g.pof["flaps_retracted"]
    assert 0.5 < f["far_tail_fraction"] <= 1.0 and 0.5 < f["prior_far_tail_fraction"] <= 1.0
    assert math.isfinite(f["mean"])
