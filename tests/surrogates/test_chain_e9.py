"""[E9] at ``Y = 1`` on a direct chain by line sampling in the features and the
airspeed's input: :mod:`flutterrisk.surrogates.chain_e9`.

The chains are analytic (:mod:`_chains`): class ``k``'s speed is
``v0_k (1 - cv_k z_k)`` along its own feature, so ``P[V_k < T] = Phi(-(1 - T/v0_k)/cv_k)``
and the classes are independent. [E9] at ``Y = 1`` is then the 1-D integral over the
airspeed's standard-normal input ``xi``

    int phi(xi) (1 - prod_k (1 - P[V_k < V_s V_a(xi) / m])) dxi,

``V_a(xi) = mu - beta ln(-ln Phi(xi))`` the FLAPS_RETRACTED Gumbel (METHOD.md [E8]),
done by scipy's ``quad``: the reference, independent of the lines.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _chains import V_D, Chain, linear
from scipy import integrate, special

from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
from flutterrisk.surrogates.chain_e9 import AirspeedChain, e9_line_sampling

V_S, C = 362.88, 0.026  # the demo runs' scale [m/s EAS] and COV (tail_job.toml)


def _chain(n: int, classes: dict[str, tuple[float, float, int]]) -> Chain:
    """``name -> (v0, cv, feature)``: ``V = v0 (1 - cv z_feature)``."""
    cls = {}
    for name, (v0, cv, i) in classes.items():
        e = np.zeros(n)
        e[i] = 1.0
        h, dh = linear(e)
        cls[name] = (v0, cv, h, dh)
    return Chain(n, cls)


def _exact(m: float, classes: dict[str, tuple[float, float, int]]) -> float:
    mu, beta = FLAPS_RETRACTED.mu, FLAPS_RETRACTED.beta

    def f(xi: float) -> float:
        t = V_S * (mu - beta * math.log(-float(special.log_ndtr(xi)))) / m
        # 1 - prod (1 - p_k), from the p_k themselves (no 1 - (1 - tiny))
        log_safe = sum(float(special.log_ndtr((1 - t / v0) / cv))
                       for v0, cv, _ in classes.values())
        return math.exp(-0.5 * xi * xi) / math.sqrt(2 * math.pi) * -math.expm1(log_safe)

    return float(integrate.quad(f, -10, 12, points=[-2, 0, 1, 2, 3, 4, 6, 8], epsabs=0,
                                epsrel=1e-9, limit=400)[0])


ONE = {"torsion_rudder": (V_S, C, 0)}
TWO = {"torsion_rudder": (V_S, C, 0), "bending_torsion": (1.01 * V_S, 0.027, 1)}
MU, BETA = FLAPS_RETRACTED.mu, FLAPS_RETRACTED.beta


def _threshold(xi: float, m: float) -> float:
    return V_S * (MU - BETA * math.log(-float(special.log_ndtr(xi)))) / m


@pytest.mark.parametrize(("m", "classes", "ref"), [
    (1.10, ONE, 7.06e-4), (1.15, ONE, 2.25e-6), (1.20, ONE, None), (1.15, TWO, None),
    (1.25, TWO, None)])
def test_e9_on_linear_chains_is_the_integral(m: float, classes: dict,  # type: ignore[type-arg]
                                             ref: float | None) -> None:
    """Linear in the features, every line crosses at the same ``t``: the airspeed's
    integral along it is the answer, and the lines' spread is 0."""
    ev = _chain(4, classes)
    exact = _exact(m, classes)
    if ref is not None:  # tests/surrogates/test_active_chain_e9.py's u-space quadrature
        assert exact == pytest.approx(ref, rel=2e-3)
    r = e9_line_sampling(ev, margin=m, v_scale=V_S, airspeed=FLAPS_RETRACTED, budget=300,
                         target_cov=0.05, seed=0, residual=False, gradient=ev.gradient)
    assert r.n_solves == ev.calls <= 300
    assert r.resolved and r.converged and r.cov <= 0.05 and not r.flags
    # one class: the 600-node quadrature of the airspeed and the secant root, 1e-5 here
    # (2026-12-25); two: also the FORM intersection of the pair in (u, xi) (a correlation
    # through the shared airspeed only), 4e-4
    assert r.pof == pytest.approx(exact, rel=2e-5 if len(classes) == 1 else 1e-3)
    assert "P[V_a > m V_f / V_s]" in r.quantity
    # one line direction per class, with the airspeed's axis in it
    assert len(r.airspeed_points) == len(classes)
    assert all(float(np.asarray(d.u)[-1]) > 0 for d in r.airspeed_points)
    d = r.to_dict()
    assert d["n_calls"] == r.n_solves and d["resolved"] == r.resolved


def _curved_exact(m: float, kappa: float, gamma: float) -> float:
    """``V = V_s (1 - C h)``, ``h = z0 + gamma z0^2 + kappa z1^2``: ``V < T`` where
    ``z0 > r(b - kappa z1^2)``, ``b = (1 - T / V_s) / C``, ``r`` the quadratic's root
    (its other root, below -1 / gamma, carries nothing here); over ``z1`` and ``xi``
    by Gauss-Hermite and Gauss-Legendre."""
    x1, w1 = np.polynomial.hermite_e.hermegauss(80)
    w1 = w1 / math.sqrt(2 * math.pi)
    xi, wx = np.polynomial.legendre.leggauss(800)
    xi, wx = 10 * xi + 2, 10 * wx  # [-8, 12]
    tot = 0.0
    for x, w in zip(xi, wx, strict=True):
        b = (1 - _threshold(float(x), m) / V_S) / C - kappa * x1 ** 2
        r = b if gamma == 0 else (-1 + np.sqrt(np.maximum(1 + 4 * gamma * b, 0))) / (2 * gamma)
        tot += w * math.exp(-0.5 * x * x) / math.sqrt(2 * math.pi) * float(
            np.sum(w1 * special.ndtr(-r)))
    return tot


@pytest.mark.parametrize(("m", "kappa", "gamma", "seed"), [
    (1.15, 0.04, 0.0, 0), (1.15, 0.04, 0.0, 1), (1.20, 0.0, 0.04, 0), (1.20, 0.05, 0.03, 0),
    (1.20, 0.05, 0.03, 1)])
def test_e9_on_curved_chains_matches_quadrature(m: float, kappa: float, gamma: float,
                                               seed: int) -> None:
    """Curved across the lines (``kappa``): the lines spread, and the answer is within 3
    of its c.o.v. (over seeds 0-11 on 2026-12-25: z mean -0.17 and 0.04, SD 1.2 and 1.4,
    largest 2.65); curved along them (``gamma``): each line's parabola through three
    solves makes the airspeed's integral along it exact for this chain (1e-4 here)."""
    def h(u: np.ndarray) -> float:
        return float(u[0] + gamma * u[0] ** 2 + kappa * u[1] ** 2)

    def dh(u: np.ndarray) -> np.ndarray:
        return np.array([1 + 2 * gamma * u[0], 2 * kappa * u[1], 0.0, 0.0])

    ev = Chain(4, {"torsion_rudder": (V_S, C, h, dh)})
    exact = _curved_exact(m, kappa, gamma)
    r = e9_line_sampling(ev, margin=m, v_scale=V_S, airspeed=FLAPS_RETRACTED, budget=300,
                         target_cov=0.05, seed=seed, residual=False, gradient=ev.gradient)
    assert r.n_solves <= 300 and not r.flags
    if kappa:
        assert r.cov > 0.005  # the lines do spread
        assert abs(r.pof / exact - 1.0) <= 3.0 * r.cov + 0.01, (r.pof, exact, r.cov)
    else:  # along the line only: every line alike, the model's error alone
        assert r.pof == pytest.approx(exact, rel=1e-3)


def test_e9_needs_the_airspeed_spread() -> None:
    """[E9] is not the chain's ``P[V_f <= mu V_s / m]``: the Gumbel's spread (0.0063 V_D
    against U's 0.026) raises it by 2.5 times at 1.20, and the lines see that."""
    m = 1.20
    ev = _chain(3, ONE)
    r = e9_line_sampling(ev, margin=m, v_scale=V_S, airspeed=FLAPS_RETRACTED, budget=300,
                         target_cov=0.05, seed=1, residual=False, gradient=ev.gradient)
    fixed = float(special.ndtr((MU / m - 1.0) / C))  # 1.28e-9
    assert r.pof / fixed > 2.0
    assert r.pof == pytest.approx(_exact(m, ONE), rel=2e-5)


def test_airspeed_chain_maps_the_limit_state() -> None:
    ev = _chain(2, ONE)
    ch = AirspeedChain(ev, margin=1.2, v_scale=V_S, airspeed=FLAPS_RETRACTED)
    xi_mu = float(special.ndtri(math.exp(-1.0)))  # Phi(xi) = exp(-1): V_a = mu
    assert ch.airspeed(xi_mu) == pytest.approx(FLAPS_RETRACTED.mu, abs=1e-12)
    # the Gumbel's quantile: P[V_a <= v] = exp(-exp(-(v - mu) / beta)) = Phi(xi)
    v = ch.airspeed(2.0)
    assert math.exp(-math.exp(-(v - 1.0) / 0.0063)) == pytest.approx(special.ndtr(2.0),
                                                                    rel=1e-12)
    # W = V_D exactly where m V_f = V_s V_a
    z = (1.0 - ch.threshold(2.0) / V_S) / C
    r = ch.evaluate_features(np.array([z, 0.0, 2.0]))
    assert r.class_flutter_speed["torsion_rudder"] == pytest.approx(V_D, rel=1e-12)
    assert r.features.size == 3 and ch.feature_names[-1] == "airspeed_xi"


@pytest.mark.parametrize(("kw", "msg"), [
    ({"margin": 0.0}, "margin must be a finite number > 0, got 0.0"),
    ({"v_scale": math.nan}, "v_scale must be a finite number > 0, got nan"),
    ({"airspeed": object()}, "airspeed must be a Gumbel"),
    ({"budget": 0}, "budget must be an integer >= 1, got 0"),
    ({"target_cov": 1.5}, "target_cov must be in (0, 1), got 1.5"),
    ({"margin": 0.5}, "no mechanism class reaches T_0"),  # the nominal already fails
])
def test_bad_input_names_the_problem(kw: dict, msg: str) -> None:  # type: ignore[type-arg]
    ev = _chain(2, ONE)
    args = {"margin": 1.15, "v_scale": V_S, "airspeed": FLAPS_RETRACTED, "budget": 100,
            "target_cov": 0.1} | kw
    with pytest.raises(InputError, match=msg.replace("(", r"\(").replace(")", r"\)")):
        e9_line_sampling(ev, gradient=ev.gradient, residual=False, **args)
