"""Goland wing: beam FE + Theodorsen strip theory against Goland's exact solution.

Reference: Goland, J. Appl. Mech. 12 (1945) A197: flutter at 137.2 m/s, 70.7 rad/s
at sea level (as quoted in SI by Patil, Hodges & Cesnik, J. Aircraft 38(1), 2001).
Tolerance 2 % (issue 2).
"""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.flutter import solve_flutter
from flutterrisk.problems.cases import _goland, load_case

V_REF, W_REF = 137.2, 70.7


def test_goland_pk_within_2_percent() -> None:
    pr = load_case("goland")
    assert pr.reference["flutter_velocity"] == V_REF
    c = solve_flutter(pr, "pk").critical
    assert c is not None
    assert c.velocity == pytest.approx(V_REF, rel=0.02)
    assert 2 * np.pi * c.frequency_hz == pytest.approx(W_REF, rel=0.02)
    assert "1st bending" in c.mechanism and "1st torsion" in c.mechanism
    assert c.density == 1.225


@pytest.mark.parametrize(("n_el", "n_modes"), [(8, 4), (20, 4), (40, 8)])
def test_goland_mesh_and_mode_convergence(n_el: int, n_modes: int) -> None:
    """Flutter speed settles to < 0.3 % once 8 elements and 4 modes are used."""
    base = solve_flutter(load_case("goland"), "pk").critical  # 20 elements, 6 modes
    c = solve_flutter(_goland(n_el, n_modes), "pk").critical
    assert c is not None and base is not None
    assert c.velocity == pytest.approx(base.velocity, rel=3e-3)
    assert c.frequency_hz == pytest.approx(base.frequency_hz, rel=3e-3)


def test_goland_state_space_roger() -> None:
    """Roger RFA (4 lags) state-space within 2 % of the reference and of p-k (issue 2)."""
    import warnings

    pr = load_case("goland")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = solve_flutter(pr, "ss-roger", n_lags=4).critical
    ref = solve_flutter(pr, "pk").critical
    assert c is not None and ref is not None
    assert c.velocity == pytest.approx(V_REF, rel=0.02)
    assert 2 * np.pi * c.frequency_hz == pytest.approx(W_REF, rel=0.02)
    assert c.velocity == pytest.approx(ref.velocity, rel=0.02)


def test_goland_k_method() -> None:
    c = solve_flutter(load_case("goland"), "k").critical
    assert c is not None
    assert c.velocity == pytest.approx(V_REF, rel=0.02)
    assert 2 * np.pi * c.frequency_hz == pytest.approx(W_REF, rel=0.02)
