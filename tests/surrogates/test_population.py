"""The shipped surrogate's predictive population over the deck's random structure
(surrogates/population.py, issue 22 sec. 3): feature order, normalisation, convergence."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from flutterrisk.bayes.grid import TabulatedX, log_cell_pof, prior_pof_quadrature
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
from flutterrisk.reliability.tails import mean_resolution
from flutterrisk.surrogates.artifact import load_surrogate
from flutterrisk.surrogates.population import member_log_contributions, population_from_deck

ROOT = Path(__file__).resolve().parents[2]
DECK = ROOT / "models" / "tail" / "tail2.bdf"
STORE = ROOT / "models" / "tail" / "demo" / "runs2.nc"
ART = ROOT / "surrogates" / "tail2"
# the demo's design case: Y ~ N(0.9, 0.09) scaled by 1.96 / 1.15 (ratio), m = 1.15
YM, YS = 0.9 * 1.96 / 1.15, 0.09 * 1.96 / 1.15


@pytest.fixture(scope="module")
def parts():  # type: ignore[no-untyped-def]
    with xr.open_dataset(STORE) as ds:
        fs = json.loads(str(ds.attrs["field_settings"]))
        v = ds["flutter_speed"].values
    return load_surrogate(ART), fs, v[np.isfinite(v)]


def _pop(parts, n: int, seed: int):  # type: ignore[no-untyped-def]
    art, fs, _ = parts
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return population_from_deck(art, str(DECK), None, fs, n, np.random.default_rng(seed))


def _prior(pop):  # type: ignore[no-untyped-def]
    """Prior POF by quadrature and its error over the structural variants."""
    p = prior_pof_quadrature(YM, YS, TabulatedX(pop.law), FLAPS_RETRACTED, 1.15).value
    y = np.linspace(YM - 8 * YS, YM + 8 * YS, 801)
    lw = -0.5 * ((y - YM) / YS) ** 2
    lw -= np.log(np.sum(np.exp(lw)))
    c = member_log_contributions(pop, log_cell_pof(pop.law, y, lw, FLAPS_RETRACTED, 1.15))
    return p, mean_resolution(c)


def test_normalised_to_the_mean_of_its_crossings(parts) -> None:  # type: ignore[no-untyped-def]
    """U = V / E[V | V < v_max]: draws of the exact predictive distribution (its own
    sampler, not the table) with a crossing below v_max average 1 within 3 MCSE, and the
    table's mean is 1 but for the no-crossing mass it puts at v_max."""
    pop = _pop(parts, 300, 0)
    u = pop.distribution.sample(200_000, np.random.default_rng(1))
    top = pop.v_max / pop.scale
    fin = u[u < top]
    assert abs(fin.mean() - 1.0) < 3 * fin.std() / math.sqrt(fin.size)
    assert (u >= top).mean() == pytest.approx(pop.p_no_crossing, abs=4 * math.sqrt(
        pop.p_no_crossing / u.size))
    assert pop.law.mean == pytest.approx(1.0 + pop.p_no_crossing * (top - 1.0), abs=2e-4)
    # the demo runs: mean 1.9594 V_D, COV 3.18 % (300 direct solves)
    _, _, v = parts
    assert pop.scale / 185.2 == pytest.approx(float(np.mean(v)) / 185.2, rel=0.01)
    assert 0.025 < pop.cov < 0.04


def test_prior_pof_converges_within_its_error(parts) -> None:  # type: ignore[no-untyped-def]
    """N = 400 -> 800 structural variants: the prior POF moves by less than 3 of its stated
    errors (the Monte Carlo error over the variants, member_log_contributions), which is
    below 10 %, and its mean is the quadrature's."""
    (p1, r1), (p2, r2) = _prior(_pop(parts, 400, 5)), _prior(_pop(parts, 800, 6))
    for p, r in ((p1, r1), (p2, r2)):
        assert r.mean == pytest.approx(p, rel=1e-3)
        assert r.resolved and r.rel_mcse is not None and r.rel_mcse < 0.1
    assert abs(p1 - p2) < 3 * math.hypot(r1.mcse, r2.mcse)


def test_feature_order_is_checked(parts) -> None:  # type: ignore[no-untyped-def]
    import dataclasses

    art, fs, _ = parts
    card = dict(art.card)
    card["feature_names"] = list(reversed(card["feature_names"]))
    bad = dataclasses.replace(art, card=card)
    with pytest.raises(InputError, match="feature"):
        population_from_deck(bad, str(DECK), None, fs, 10, np.random.default_rng(0))
