"""numba kernels against their NumPy references (tolerances: round-off of double
precision arithmetic on O(1) quantities unless stated)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.interpolate import CubicSpline

from flutterrisk.flutter import _kernels as K
from flutterrisk.flutter import _pk_numpy as R

from ._sections import typical_section_problem


@pytest.fixture(scope="module")
def ts():
    prob = typical_section_problem()
    aero = R.aero_table(prob.gaf.reduced_frequencies, prob.gaf.matrices)
    return prob, aero


@pytest.mark.parametrize("k", [0.0, 0.003, 0.2, 0.2971, 1.7, 12.0, 15.0])
def test_eval_coefficients_kernel_vs_reference(ts, k):
    _, aero = ts
    out = np.empty((2, 2))
    for c in (aero.cr, aero.ci):
        K.eval_coefficients(aero.kt, c, k, out)
        np.testing.assert_allclose(out, R.eval_coefficients(aero.kt, c, k), rtol=1e-13,
                                   atol=1e-13)


def test_spline_matches_scipy_natural_spline(ts):
    """The natural spline through the data mirrored to k < 0 (Q^R even in k)."""
    prob, aero = ts
    kt = prob.gaf.reduced_frequencies
    q = prob.gaf.matrices
    ks = np.linspace(0.0, 11.9, 37)
    m = slice(None, 0, -1) if kt[0] == 0.0 else slice(None, None, -1)
    cs = CubicSpline(np.concatenate([-kt[m], kt]), np.concatenate([q.real[m], q.real]),
                     axis=0, bc_type="natural")
    for k in ks:
        np.testing.assert_allclose(R.eval_coefficients(aero.kt, aero.cr, k), cs(k),
                                   rtol=1e-12, atol=1e-12)
    # Q^I / k reproduces the table at the knots
    for j in range(1, kt.size):
        np.testing.assert_allclose(R.eval_coefficients(aero.kt, aero.ci, kt[j]),
                                   q[j].imag / kt[j], rtol=1e-12, atol=1e-12)


def test_spline_is_even_below_first_k():
    """Q^R(k) = Q^R(-k): zero slope at k = 0, and the table data are still interpolated."""
    kt = np.array([0.001, 0.05, 0.1, 0.3, 1.0])
    q = (np.cos(3 * kt) + 1j * np.sin(2 * kt))[:, None, None] * np.ones((1, 2, 2))
    aero = R.aero_table(kt, q)
    h = 1e-7
    slope0 = (R.eval_coefficients(aero.kt, aero.cr, h)
              - R.eval_coefficients(aero.kt, aero.cr, 0.0)) / h
    assert np.max(np.abs(slope0)) < 1e-5
    for j, k in enumerate(kt):
        np.testing.assert_allclose(R.interp_q_reference(aero, k)[0], q[j].real, rtol=1e-13)
        np.testing.assert_allclose(R.interp_q_reference(aero, k)[1], q[j].imag / k,
                                   rtol=1e-12)


def test_linear_interpolation_option(ts):
    prob, _ = ts
    kt, q = prob.gaf.reduced_frequencies, prob.gaf.matrices
    lin = R.aero_table(kt, q, "linear")
    k = 0.5 * (kt[10] + kt[11])
    np.testing.assert_allclose(R.eval_coefficients(lin.kt, lin.cr, k),
                               0.5 * (q[10].real + q[11].real), rtol=1e-13)


def test_state_matrix_kernel_vs_reference(ts):
    prob, aero = ts
    m, kk = prob.model.mass, prob.model.stiffness
    c = 0.01 * kk
    qr, qik = R.interp_q_reference(aero, 0.3)
    a_ref = R.pk_state_matrix_reference(np.linalg.inv(m), c, kk, qr, qik, 1.0, 1.0, 2.0)
    a_k = K.pk_state_matrix(np.linalg.inv(m), c, kk, qr, qik, 1.0, 1.0, 2.0)
    np.testing.assert_allclose(a_k, a_ref, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("v", [0.5, 1.5, 2.18, 2.9])
def test_pk_root_eig_and_newton_vs_reference(ts, v):
    prob, aero = ts
    m, kk = prob.model.mass, prob.model.stiffness
    c = np.zeros_like(m)
    minv = np.linalg.inv(m)
    om, phi = R.in_vacuo_modes(m, kk)
    ws = R.omega_scale_of(om)
    # pitch branch: continue from the in-vacuo root with small speed steps
    p, u = 1j * om[1], phi[:, 1]
    for vv in np.linspace(0.1, v, 25):
        p, u, _, _, ok = R.pk_branch_reference(minv, c, kk, aero, 1.0, 1.0, vv, p, u, ws,
                                               1e-10)
        assert ok
    pe, ue, _, _, oke = K.pk_root_eig(minv, c, kk, aero.kt, aero.cr, aero.ci, 1.0, 1.0, v,
                                      p * 1.01, u, ws, 1e-10, 60, 0.0)
    assert oke and abs(pe - p) <= 1e-8 * abs(p)
    assert K._mac(ue, u) > 1 - 1e-10
    qr, qik = np.empty((2, 2)), np.empty((2, 2))
    jac, rhs = np.empty((3, 3), complex), np.empty(3, complex)
    pn, un, okn = K.pk_root_newton(m, c, kk, aero.kt, aero.cr, aero.ci, 1.0, 1.0, v,
                                   p * 1.01, u, u, 1e-12, 60, qr, qik, jac, rhs)
    # the Newton fixed point is the consistent p-k root: equal to the k-iteration's
    assert okn and abs(pn - p) <= 1e-8 * abs(p)
    assert K._mac(un, u) > 1 - 1e-10


def test_in_vacuo_kernel_vs_scipy():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(6, 6))
    m = a @ a.T + 6 * np.eye(6)
    b = rng.normal(size=(6, 6))
    kk = b @ b.T
    om, phi = K.in_vacuo(m, kk)
    w2 = scipy.linalg.eigh(kk, m, eigvals_only=True)
    np.testing.assert_allclose(om, np.sqrt(np.clip(w2, 0, None)), rtol=1e-10)
    np.testing.assert_allclose(phi.T @ m @ phi, np.eye(6), atol=1e-10)


def test_damping_frequency_kernel_vs_reference():
    for p in (complex(-0.1, 20.0), complex(0.3, 0.0), complex(-2.0, 1e-14)):
        assert K.damping_frequency(p, 100.0, 2.0) == pytest.approx(
            R.damping_frequency(p, 100.0, 2.0), rel=1e-14)


def test_solve_inplace_vs_numpy():
    rng = np.random.default_rng(5)
    a = rng.normal(size=(7, 7)) + 1j * rng.normal(size=(7, 7))
    b = rng.normal(size=7) + 1j * rng.normal(size=7)
    x = b.copy()
    assert K._solve_inplace(a.copy(), x)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10)
    assert not K._solve_inplace(np.zeros((3, 3), complex), np.ones(3, complex))
