"""k method (V-g) and KE: agreement with p-k at g = 0, tracking, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.flutter.kmethod import solve_k, solve_ke
from flutterrisk.flutter.pk import solve_pk
from flutterrisk.flutter.solve import solve_flutter

from ._sections import typical_section_problem


@pytest.fixture(scope="module")
def ks():
    return solve_k(typical_section_problem())


def test_k_method_hodges_pierce(ks):
    # Hodges & Pierce sec. 5.x example: U/(b omega_theta) ~ 2.18, Omega/omega_theta ~ 0.65
    c = ks.critical
    assert c.reduced_velocity == pytest.approx(2.18, abs=0.015)
    assert 2 * math.pi * c.frequency_hz == pytest.approx(0.65, abs=0.01)
    assert c.mode == 2 and c.mechanism == "plunge + pitch"


def test_k_equals_pk_at_neutral_point(ks):
    # at g = 0 the k-method and p-k equations are identical (same Q interpolation),
    # so the two refined flutter points coincide to the root-finding tolerances
    pk = solve_pk(typical_section_problem()).critical
    assert ks.critical.velocity == pytest.approx(pk.velocity, rel=1e-5)
    assert ks.critical.frequency_hz == pytest.approx(pk.frequency_hz, rel=1e-5)
    assert ks.critical.reduced_frequency == pytest.approx(pk.reduced_frequency, rel=1e-5)


def test_branch_velocities_consistent(ks):
    # V = omega b / k for every finite entry
    kk = np.sort(typical_section_problem().gaf.reduced_frequencies[1:])[::-1]
    om = 2 * math.pi * ks.frequency_hz
    ok = np.isfinite(ks.branch_velocities)
    np.testing.assert_allclose(ks.branch_velocities[ok], (om / kk[None, :])[ok], rtol=1e-12)
    assert ks.method == "k" and ks.eigenvectors is not None


def test_ke_same_crossing_without_vectors():
    s = solve_ke(typical_section_problem())
    assert s.method == "ke" and s.eigenvectors is None
    assert s.critical.velocity == pytest.approx(2.1839, rel=1e-4)


def test_k_divergence_closed_form(ks):
    # sqrt(mu r^2 / (1 + 2a)) = sqrt(8)
    assert ks.divergence_points[0].velocity == pytest.approx(math.sqrt(8.0), rel=1e-10)


def test_linear_interpolation_of_crossing():
    s = solve_k(typical_section_problem(), refine=False)
    assert s.critical.velocity == pytest.approx(2.1839, rel=5e-3)


@pytest.mark.parametrize("bad", [[0.0, 0.5], [float("nan"), 0.4], [0.4], [20.0, 0.3]])
def test_bad_reduced_frequencies(bad):
    with pytest.raises(InputError):
        solve_k(typical_section_problem(), reduced_frequencies=np.array(bad))


def test_dispatch():
    prob = typical_section_problem()
    assert solve_flutter(prob, "k").method == "k"
    assert solve_flutter(prob, "KE").method == "ke"
    assert solve_flutter(prob, "pk", refine=False).method == "pk"
    with pytest.raises(InputError, match="valid: pk, k, ke"):
        solve_flutter(prob, "p-k-nl")


def test_viscous_damping_k_equals_pk_at_neutral_point():
    # with modal viscous damping (zeta = 3 %) the k method corrects each root for
    # i omega C; at g = 0 it must coincide with p-k, which has C exactly
    from flutterrisk.flutter.problem import FlutterProblem
    from flutterrisk.modal import ModalModel

    p = typical_section_problem()
    w = np.sqrt(np.diag(p.model.stiffness) / np.diag(p.model.mass))
    c = np.diag(2 * 0.03 * w * np.diag(p.model.mass))
    pd = FlutterProblem(ModalModel(p.model.mass, p.model.stiffness, c,
                                   mode_names=p.model.names), p.gaf, 1.0, p.velocities)
    kc, pc = solve_k(pd).critical, solve_pk(pd).critical
    assert kc.velocity == pytest.approx(pc.velocity, rel=1e-5)
    assert kc.frequency_hz == pytest.approx(pc.frequency_hz, rel=1e-5)
    # damping raises the flutter speed of this case (2.18 -> 2.26)
    assert kc.velocity > solve_pk(p).critical.velocity * 1.02


@pytest.mark.parametrize("method", ["k", "ke"])
def test_rigid_body_roots_are_not_flutter(method):
    # BAH Q_hh replay has two free-free (0 Hz) modes; their k-method "damping" changes sign
    # at V = omega b / k ~ 0, which once became the critical point. NASTRAN's crossing of
    # mode 4 at ~394.0 m/s, 3.18 Hz (bah_plane_qhh.f06, SUBCASE 2 POINT 4) must stay critical.
    from flutterrisk.problems.cases import load_case

    sol = solve_flutter(load_case("bah-qhh"), method=method)
    assert all(p.velocity > 1.0 for p in sol.flutter_points)
    crit = sol.critical
    assert crit is not None and crit.mode == 4
    assert crit.velocity == pytest.approx(394.03, rel=0.01)
    assert crit.frequency_hz == pytest.approx(3.178, rel=0.01)
