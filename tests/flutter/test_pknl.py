"""PKNL (matched density/Mach/velocity triples) and the method registry."""

from __future__ import annotations

import numpy as np
import pytest

from flutterrisk.errors import InputError
from flutterrisk.flutter.methods import METHODS, get_method, method_names, nastran_method
from flutterrisk.flutter.pk import solve_pk
from flutterrisk.flutter.pknl import solve_pknl
from flutterrisk.flutter.results import FlutterSolution
from flutterrisk.flutter.solve import PROBLEM_METHODS, solve_flutter

from ._sections import typical_section_problem


def test_pknl_at_one_density_is_pk_with_linear_crossings():
    """Triples at one density and Mach along a speed table: PKNL is p-k at each speed,
    crossing interpolated linearly, i.e. solve_pk(refine=False) (Hodges & Pierce's
    typical section: U/(b omega_theta) = 2.18, ~1 % off the refined 2.1836 at a 0.1
    table spacing)."""
    prob = typical_section_problem()
    v = prob.velocities
    pk = solve_pk(prob, refine=False).critical
    sol = solve_pknl(prob.model, lambda m: prob.gaf, np.full(v.size, prob.density),
                     np.zeros(v.size), v)
    assert sol.method == "pknl" and sol.semichord == 1.0
    c = sol.critical
    assert c.mode == pk.mode
    assert c.velocity == pytest.approx(pk.velocity, rel=1e-6)
    assert c.frequency_hz == pytest.approx(pk.frequency_hz, rel=1e-6)
    assert c.velocity == pytest.approx(2.18, rel=0.01)
    # the mechanism comes from flutter/mechanism.py: plunge and pitch take part
    assert set(c.mechanism.split(" + ")) == {"plunge", "pitch"}
    assert sum(c.participation) == pytest.approx(1.0)
    assert c.density == pytest.approx(prob.density)


def test_pknl_density_and_mach_interpolated_at_the_crossing():
    """Along a schedule of rising density the flutter point carries the density
    interpolated at g = 0 (between the two triples bracketing the sign change)."""
    prob = typical_section_problem()
    v = np.linspace(1.5, 3.0, 16)
    rho = np.linspace(0.9, 1.1, 16)
    sol = solve_pknl(prob.model, lambda m: prob.gaf, rho, np.zeros(16), v)
    c = sol.critical
    i = int(np.searchsorted(v, c.velocity))
    assert v[i - 1] < c.velocity < v[i]
    assert rho[i - 1] < c.density < rho[i]
    t = (c.velocity - v[i - 1]) / (v[i] - v[i - 1])
    assert c.density == pytest.approx(rho[i - 1] + t * (rho[i] - rho[i - 1]), rel=1e-12)


@pytest.mark.parametrize(("dens", "mach", "vel", "match"), [
    ([1.0, 1.0], [0.0], [1.0, 2.0], "equal length"),
    ([], [], [], "equal length"),
])
def test_pknl_bad_lists(dens, mach, vel, match):
    prob = typical_section_problem()
    with pytest.raises(InputError, match=match):
        solve_pknl(prob.model, lambda m: prob.gaf, dens, mach, vel)


def test_pknl_refuses_refine():
    prob = typical_section_problem()
    with pytest.raises(InputError, match="refine"):
        solve_pknl(prob.model, lambda m: prob.gaf, [1.0, 1.0], [0.0, 0.0], [1.0, 2.0],
                   refine=True)


def test_registry_names_aliases_and_nastran_methods():
    assert tuple(METHODS) == ("pk", "k", "ke", "ss", "ss-minimum-state", "ss-roger", "pknl")
    assert get_method("PKS") is METHODS["pk"] and get_method(" pknls ") is METHODS["pknl"]
    for card, ours in [("PK", "pk"), ("PKS", "pk"), ("PKNL", "pknl"), ("PKNLS", "pknl"),
                       ("K", "k"), ("KE", "ke")]:
        assert nastran_method(card).name == ours
        assert nastran_method(card).nastran == card.replace("PKNLS", "PKNL").replace(
            "PKS", "PK")
    with pytest.raises(InputError, match="FLUTTER 7: METHOD 'SS'"):
        nastran_method("SS", where="FLUTTER 7")
    with pytest.raises(InputError, match="not supported; valid: pk, k, ke"):
        get_method("doublet")
    assert {m.table for m in METHODS.values()} == {"velocities", "reduced-frequencies",
                                                    "matched"}
    assert method_names(solves_problem=False) == ("pknl",)
    assert set(PROBLEM_METHODS) == set(METHODS) - {"pknl"}


def test_solve_flutter_points_pknl_to_its_solver():
    with pytest.raises(InputError, match=r"matched .* triples.*solve_pknl"):
        solve_flutter(typical_section_problem(), "pknl")
    assert solve_flutter(typical_section_problem(), "pks").method == "pk"


def test_flutter_solution_is_keyword_only():
    v = np.array([1.0, 2.0])
    z = np.zeros((1, 2))
    with pytest.raises(TypeError):
        FlutterSolution("pk", v, 1.0, 0.0, z, z, z.astype(complex))  # type: ignore[misc]
    s = FlutterSolution(method="pk", velocities=v, density=1.0, mach=0.0, damping=z,
                        frequency_hz=z, eigenvalues=z.astype(complex))
    assert s.semichord is None and s.critical is None


def test_pknl_divergence_is_static_never_a_zero_frequency_flutter_point():
    """One mode on a spring, Q(ik) = a0 (real, steady): p^2 M + K - q a0 = 0 has an
    oscillatory root below q_D = K / a0 and a real one through p = 0 above it (closed
    form). Along triples of rising density and speed PKNL reports divergence where
    rho V^2 / 2 - q_D changes sign (interpolated linearly between the triples, as the
    crossings), the zero-frequency crossing of g is named in warnings, and there is no
    flutter point (before issue 20 it was one, at 0 Hz)."""
    from flutterrisk.aero.gaf import GAFTable
    from flutterrisk.modal import ModalModel

    kk, a0 = (2 * np.pi) ** 2, 1.0
    model = ModalModel(np.eye(1), np.array([[kk]]))
    table = GAFTable(np.array([0.0, 0.5, 1.0]), np.full((3, 1, 1), a0 + 0j), 1.0)
    v = np.arange(5.0, 13.0)
    rho = np.linspace(1.0, 1.1, v.size)
    sol = solve_pknl(model, lambda m: table, rho, np.zeros(v.size), v)
    assert sol.flutter_points == []
    assert any("zero-frequency (real) root crosses g = 0" in w for w in sol.warnings)
    (d,) = sol.divergence_points
    q_d = kk / a0
    q = 0.5 * rho * v**2
    i = int(np.flatnonzero((q[:-1] < q_d) & (q[1:] >= q_d))[0])
    t = (q_d - q[i]) / (q[i + 1] - q[i])
    assert d.kind == "divergence" and d.frequency_hz == 0.0
    assert d.velocity == pytest.approx(v[i] + t * (v[i + 1] - v[i]), rel=1e-12)
    assert d.density == pytest.approx(rho[i] + t * (rho[i + 1] - rho[i]), rel=1e-12)
    # the exact divergence speed at the interpolated density, within the bracket's
    # linear-interpolation error
    assert d.velocity == pytest.approx(np.sqrt(2 * q_d / d.density), rel=2e-3)
    assert v[i] < d.velocity < v[i + 1]
