"""Typical section (Hodges & Pierce) validation of the flutter methods.

Reference: Hodges & Pierce, *Introduction to Structural Dynamics and Aeroelasticity*,
2nd ed. (2011), ch. 5, the flutter example solved by the p-k and k methods (a = -1/5,
e = -1/10, mu = 20, r^2 = 6/25, sigma = 2/5): U_F/(b omega_theta) ~ 2.18 and
Omega/omega_theta ~ 0.65 read off their V-g plot (about 1 % reading accuracy; the
values quoted in issue 2); divergence in closed form sqrt(mu r^2/(1 + 2a)) = 2.828
(steady aerodynamics, moment 4 pi q b^2 (a + 1/2) theta about the elastic axis).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from flutterrisk.flutter import solve_flutter
from flutterrisk.problems.cases import load_case
from flutterrisk.problems.typical_section import TypicalSection

UF, WF, UD = 2.18, 0.65, np.sqrt(8.0)


@pytest.fixture(scope="module")
def pk_solution():
    return solve_flutter(load_case("typical-section"), "pk")


def test_pk_flutter(pk_solution) -> None:
    c = pk_solution.critical
    assert c is not None
    assert c.reduced_velocity == pytest.approx(UF, rel=0.01)
    assert 2 * np.pi * c.frequency_hz == pytest.approx(WF, rel=0.01)  # omega_theta = 1 rad/s
    assert set(c.mechanism.split(" + ")) == {"plunge", "pitch"}


def test_pk_divergence(pk_solution) -> None:
    d = pk_solution.divergence_points
    assert len(d) == 1
    assert d[0].reduced_velocity == pytest.approx(UD, rel=1e-4)
    assert d[0].frequency_hz == 0.0


@pytest.mark.parametrize(("b", "omega_theta"), [(0.5, 40.0), (2.0, 3.0)])
def test_dimensional_invariance(b: float, omega_theta: float) -> None:
    """Scaling b and omega_theta leaves the reduced flutter speed and frequency ratio."""
    ts = TypicalSection(-0.2, -0.1, 20.0, 0.24, 0.4, b=b, omega_theta=omega_theta, density=1.225)
    c = solve_flutter(ts.problem(), "pk").critical
    assert c is not None
    assert c.reduced_velocity == pytest.approx(c.velocity / (b * omega_theta))
    assert c.reduced_velocity == pytest.approx(UF, rel=0.01)
    assert 2 * np.pi * c.frequency_hz / omega_theta == pytest.approx(WF, rel=0.01)


@pytest.mark.parametrize("method", ["ss", "ss-roger"])
def test_state_space_agrees_with_pk(method: str) -> None:
    """Minimum-state and Roger (4 lags) within 2 % of p-k on the same (40-point) k table."""
    from flutterrisk.aero.theodorsen import default_k_grid

    ts = TypicalSection(-0.2, -0.1, 20.0, 0.24, 0.4)
    pr = ts.problem(np.arange(0.5, 3.5001, 0.05), k=default_k_grid(3.0, 40))
    ref = solve_flutter(pr, "pk").critical
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = solve_flutter(pr, method, n_lags=4)
    c = s.critical
    assert c is not None and ref is not None
    assert ref.reduced_velocity == pytest.approx(UF, rel=0.01)
    assert c.velocity == pytest.approx(ref.velocity, rel=0.02)
    assert c.frequency_hz == pytest.approx(ref.frequency_hz, rel=0.02)
    assert s.fit_error is not None and s.fit_error < 0.01


@pytest.mark.parametrize("method", ["k", "ke"])
def test_k_method(method: str, pk_solution) -> None:
    """k and KE methods: same H&P reference (H&P solve the example by both)."""
    s = solve_flutter(load_case("typical-section"), method)
    c = s.critical
    assert c is not None
    assert c.reduced_velocity == pytest.approx(UF, rel=0.01)
    assert 2 * np.pi * c.frequency_hz == pytest.approx(WF, rel=0.01)
    assert c.velocity == pytest.approx(pk_solution.critical.velocity, rel=1e-3)
