"""[E9] at ``Y = 1`` by active learning on a direct chain (issue 25 sec. 4):
:func:`flutterrisk.surrogates.active_chain.e9_active_learning`.

The chain is an analytic evaluator with the interface of ``TailEvaluator``:
``V_f = V_s (1 + c z_1)`` (``c`` = 0.026, the demo runs' COV), so ``U = V_f / V_s`` is
``N(1, c^2)`` and [E9] at ``Y = 1`` is ``int P_F(m u) phi_U(u) du`` with ``P_F`` the
FLAPS_RETRACTED Gumbel exceedance (``1 - exp(-exp(-(z - 1)/0.0063))``): a 1-D integral,
done here by scipy's ``quad`` (the reference, independent of the margins stage's table
quadrature).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import integrate, special

from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
from flutterrisk.surrogates.active_chain import SubspaceInfo, e9_active_learning
from flutterrisk.virtual_tests.store import RunResult

C, V_S = 0.026, 362.88


class LinearChain:
    n_freq = 2
    v_dive = 185.2

    def __init__(self) -> None:
        self.feature_names = ["z1", "z2", "z3"]
        self.calls = 0

    def identity(self) -> dict:  # type: ignore[type-arg]
        return {"deck_sha256": "linear-chain", "model_generator_version": "toy 1",
                "v_dive": self.v_dive}

    def evaluate_features(self, features: np.ndarray, rng=None) -> RunResult:  # type: ignore[no-untyped-def]
        self.calls += 1
        z = np.asarray(features, dtype=float)
        return RunResult(-1, z, "ok", V_S * (1 + C * z[0]), 13.0, "fin", "fin",
                         natural_frequencies=np.array([5.0, 16.0]))


def _exact(m: float) -> float:
    mu, beta = FLAPS_RETRACTED.mu, FLAPS_RETRACTED.beta

    def f(u: float) -> float:
        p_f = -math.expm1(-math.exp(-(m * u - mu) / beta))
        return p_f * math.exp(-0.5 * ((u - 1) / C) ** 2) / (C * math.sqrt(2 * math.pi))

    u0 = mu / m  # where m u meets the Gumbel's location
    return float(integrate.quad(f, u0 - 12 * C, u0 + 12 * C, points=[u0], epsabs=0,
                                epsrel=1e-10, limit=400)[0])


@pytest.mark.parametrize(("m", "seed"), [(1.10, 0), (1.15, 0),
                                          pytest.param(1.15, 1, marks=pytest.mark.slow)])
def test_e9_at_y1_by_active_learning_matches_the_integral(m: float, seed: int) -> None:
    ev = LinearChain()
    w = np.array([[1.0], [0.0], [0.0]])  # the chain's gradient direction
    r = e9_active_learning(ev, margin=m, v_scale=V_S, airspeed=FLAPS_RETRACTED, budget=200,
                           target_cov=0.1, seed=seed, residual=False,
                           subspace=(w, SubspaceInfo(n_solves=0)))
    exact = _exact(m)  # m = 1.10: 7.06e-4; 1.15: 2.25e-6 (importance sampling)
    assert r.n_calls == ev.calls <= 200
    # within 3 of its reported c.o.v.
    assert abs(r.pof / exact - 1.0) <= 3.0 * r.cov, (r.pof, exact, r.cov)
    # resolved = converged, trusted and within the target c.o.v. (seed 0 at 1.15 came
    # out right, 2.269e-6 at c.o.v. 0.036, but flagged untrusted by the region search on
    # 2026-12-24: the limit state is curved in the airspeed's input; the job would then
    # mark it not resolved, which errs on the safe side)
    assert r.resolved == (r.converged and r.trusted and r.cov <= 0.1)
    assert "P[V_a > m V_f / V_s]" in r.quantity
    # the quantity is not the chain's own P[V_f <= V_s / m] (the airspeed's spread
    # matters): with a fixed airspeed at its location it would be Phi((1/m - 1)/c)
    fixed = float(special.ndtr((FLAPS_RETRACTED.mu / m - 1.0) / C))
    assert abs(exact / fixed - 1.0) > 0.3
