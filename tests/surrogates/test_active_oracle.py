"""The shipped surrogate's predictive draw as a limit state (issue 25, sec. 2):
``limit_states.SurrogateOracle`` on ``surrogates/tail2``.

References: the model's own ``expert_latents`` (the oracle recomputes them from the
fitted parameters for speed; the variance term is float32 in both, hence rtol 1e-5 on
the standard deviations) and the model's own population CDF
``predictive_distribution(X).cdf`` (the draw integrated out exactly, a function the
oracle does not use). Monte Carlo tolerances: 4 binomial standard deviations.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.surrogates.limit_states import SurrogateOracle

ROOT = Path(__file__).resolve().parents[2]
V_DIVE = 185.2  # models/tail/tail2_panels.json "v_dive"


@pytest.fixture(scope="module")
def art():
    from flutterrisk.surrogates.artifact import load_surrogate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_surrogate(ROOT / "surrogates" / "tail2")


def _oracle(art, m: float) -> SurrogateOracle:
    return SurrogateOracle(art.model, v_dive=V_DIVE, margin=m, v_max=float(art.card["v_max"]))


def test_latents_are_the_models(art) -> None:
    o = _oracle(art, 1.85)
    assert o.n_dim == 157 + 2 + 1  # features, one latent draw each, one hurdle
    x = np.random.default_rng(0).standard_normal((2000, 157)) * 1.5
    mu, sd, pi = o.latents(x)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m_mu, m_sd, _, m_pi = art.model.expert_latents(x)
    np.testing.assert_allclose(mu, m_mu, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(sd, m_sd, rtol=1e-5)
    np.testing.assert_allclose(pi, m_pi, rtol=1e-10, atol=1e-12)


def test_draw_integrates_to_the_models_population_cdf(art) -> None:
    m = 1.80
    o = _oracle(art, m)
    rng = np.random.default_rng(1)
    x = rng.standard_normal((4000, 157))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = float(art.model.predictive_distribution(x).cdf(m * V_DIVE))
    assert float(np.mean(o.conditional_pof(x, [m])[:, 0])) == pytest.approx(ref, rel=1e-6)
    # the draw over the same rows: 50 draws per row, a binomial count around ref
    n_rep = 50
    u = np.hstack([np.repeat(x, n_rep, axis=0),
                   rng.standard_normal((x.shape[0] * n_rep, o.n_dim - 157))])
    p = float(np.mean(o(u) <= 0))
    sd = math.sqrt(ref * (1 - ref) / u.shape[0])
    assert abs(p - ref) <= 4 * sd + 1e-12, (p, ref, sd)


def test_direct_count_is_chunked_and_seeded(art) -> None:
    o = _oracle(art, 1.85)
    k1 = o.direct_pof(30_000, np.random.default_rng(3), margins=[1.80, 1.85], chunk=7_000)
    k2 = o.direct_pof(30_000, np.random.default_rng(3), margins=[1.80, 1.85], chunk=30_000)
    assert k1.tolist() == k2.tolist() and k1[0] <= k1[1]
    assert np.all(np.isfinite(o(np.random.default_rng(4).standard_normal((100, o.n_dim)) * 8)))


# benchmarks/bench_active_oracle.py --direct 100000000 (seed 2025, 2026-12-24, 2660 s at
# 3.8e4 rows/s on the loaded 2-core machine): 914 failures of 1e8 rows at m = 1.73
DIRECT_173 = (914, 100_000_000)


# 2.0 s plus 0.9 s of fixture setup at load 1.7 (2026-12-24; 92 s under load before
# commit 8650269): over the 2 s of a default test (docs/DESIGN.md 'Test budget'); the
# default suite keeps the exact oracle checks above
@pytest.mark.slow
def test_active_learning_on_the_oracle_against_1e8_direct_rows(art) -> None:
    from flutterrisk.surrogates.active import estimate_pof

    o = _oracle(art, 1.73)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = estimate_pof(o, o.n_dim, target_cov=0.1, random_state=1, subspace=o.directions(),
                         max_calls=500, max_candidates=200_000)
    k, n = DIRECT_173
    ref = k / n
    # 4 standard deviations of the difference: the AL c.o.v. and the Poisson one of k
    tol = 4 * math.sqrt(r.cov ** 2 + 1.0 / k) * ref
    assert r.converged and r.trusted and r.method == "ak-is-subspace", r.flags
    assert abs(r.pof - ref) <= tol, (r.pof, ref, r.cov)
    assert r.n_calls <= 300
