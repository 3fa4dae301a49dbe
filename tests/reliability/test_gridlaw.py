"""GridLaw: a tabulated law whose sampler, density and CDF are the same law."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special, stats

from flutterrisk.errors import InputError
from flutterrisk.reliability.distributions import Normal
from flutterrisk.reliability.gridlaw import GridLaw


def test_tabulated_normal_keeps_its_cdf_at_the_edges_and_far_tails() -> None:
    law = GridLaw.tabulate(Normal(1.0, 0.03), 1.0 + 40 * 0.03, n_cells=4000)
    e = law.edges
    # at the edges the CDF is the tabulated one (scipy's log_ndtr, independent of the
    # class), exact to rounding, also 30 sd out where F ~ 1e-197
    ref = special.log_ndtr((e[1:-1] - 1.0) / 0.03)
    got = np.asarray(law.logcdf(e[1:-1]))
    far = ref > -700
    assert np.allclose(got[far], ref[far], rtol=1e-9, atol=1e-12)
    x = 1.0 - 30 * 0.03
    assert float(law.logcdf(x)) == pytest.approx(float(special.log_ndtr(-30.0)), rel=1e-3)
    # right tail through logsf, not 1 - F
    assert float(law.logsf(1.0 + 20 * 0.03)) == pytest.approx(
        float(special.log_ndtr(-20.0)), rel=1e-3)
    # moments (grid: 1.2 / 4000 = 3e-4 cells against a sd of 0.03)
    assert law.mean == pytest.approx(1.0, abs=1e-6)
    assert law.std == pytest.approx(0.03, rel=1e-4)


def test_sampler_is_the_law() -> None:
    """The draws follow the tabulated CDF itself (KS against ``law.cdf``, p > 1e-3 at this
    seed) and the density integrates to the cell probabilities."""
    e = np.linspace(0.7, 1.3, 3001)
    law = GridLaw.mixture([GridLaw.from_logcdf(e, special.log_ndtr((e - 0.95) / 0.02)),
                           GridLaw.from_logcdf(e, special.log_ndtr((e - 1.05) / 0.01))],
                          [0.7, 0.3])
    x = law.sample(20_000, np.random.default_rng(4))
    assert stats.kstest(x, law.cdf).pvalue > 1e-3
    p = np.exp(np.asarray(law.logpdf(law.midpoints))) * np.diff(law.edges)
    assert np.allclose(p, np.exp(law.log_prob), rtol=1e-12)
    assert float(np.sum(p)) == pytest.approx(1.0, abs=1e-12)


def test_tilt_and_expectation() -> None:
    law = GridLaw.tabulate(Normal(0.0 + 1.0, 0.1), 2.0, 4000)
    # E[exp(t X)] of a Normal: exp(t mu + t^2 sd^2 / 2) (midpoint rule, 5e-4 cells)
    t = 3.0
    assert math.exp(law.expectation(t * law.midpoints)) == pytest.approx(
        math.exp(t + 0.5 * t * t * 0.01), rel=1e-6)
    # the tilted Normal is N(mu + t sd^2, sd)
    assert law.tilted(t * law.midpoints).mean == pytest.approx(1.0 + t * 0.01, abs=1e-6)


def test_bad_input() -> None:
    with pytest.raises(InputError, match="increasing"):
        GridLaw([0.0, 0.0, 1.0], [0.0, 0.0])
    with pytest.raises(InputError, match="probability 0"):
        GridLaw([0.0, 1.0], [-np.inf])
    with pytest.raises(InputError, match="share their edges"):
        GridLaw.mixture([GridLaw([0.0, 1.0], [0.0]), GridLaw([0.0, 2.0], [0.0])])
