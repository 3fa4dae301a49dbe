"""State-space batch flutter speeds: numba kernel vs its NumPy reference, BAH-sized model.

Times ``batch_flutter_speeds`` (sweep + golden-section refinement to 0.1 % in speed)
on structural variants of a 10-mode model with a 4-state minimum-state RFA, against
the plain NumPy implementation of the same algorithm
(``flutterrisk.flutter._ss_reference``), in the same run; prints solutions/s and the
ratio. The model is the Goland wing (A3's beam FE + strip theory) with 10 modes and
+-3 % random stiffness and mass scatter; a plain (not root-optimised) 4-state
minimum-state fit: the RFA's accuracy is not the point here, the cost per solution is.
Numbers on a shared machine are inflated by other load.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from flutterrisk.aero.rfa import fit_minimum_state
from flutterrisk.flutter import _ss_reference
from flutterrisk.flutter.statespace import _k_limit, _k_low, batch_flutter_speeds
from flutterrisk.problems.cases import _goland


def main(n_variants: int = 400, n_reference: int = 20, seed: int = 0) -> None:
    warnings.simplefilter("ignore")
    pr = _goland(n_modes=10)
    rfa = fit_minimum_state(pr.gaf, n_lags=4)
    rng = np.random.default_rng(seed)
    n = pr.model.n_modes
    ms = np.repeat(pr.model.mass[None], n_variants, axis=0)
    ks = np.repeat(pr.model.stiffness[None], n_variants, axis=0)
    for i in range(n_variants):
        f = 1 + 0.03 * rng.standard_normal(n)
        ks[i] = ks[i] * np.sqrt(np.outer(f, f))
        ms[i] = ms[i] * (1 + 0.03 * rng.standard_normal())
    v_lo, v_hi = float(pr.velocities[0]), float(pr.velocities[-1])
    batch_flutter_speeds(rfa, ms[:2], ks[:2], None, pr.density, v_lo, v_hi)  # compile
    t0 = time.perf_counter()
    sp, _, _, st = batch_flutter_speeds(rfa, ms, ks, None, pr.density, v_lo, v_hi, tol=1e-3)
    t_kernel = time.perf_counter() - t0
    t0 = time.perf_counter()
    ref = _ss_reference.batch_reference(
        ms[:n_reference], ks[:n_reference], np.zeros_like(ms[:n_reference]), rfa.a0, rfa.a1,
        rfa.a2, rfa.d, rfa.e, rfa.r, pr.density, rfa.semichord, v_lo, v_hi, 1e-3, 40,
        _k_limit(rfa), _k_low(rfa))
    t_ref = time.perf_counter() - t0
    assert np.allclose(ref[0], sp[:n_reference], rtol=1e-9, equal_nan=True)
    rate_k = n_variants / t_kernel
    rate_r = n_reference / t_ref
    print(f"state space, 10 modes, 4 min-state lags, {n_variants} variants, tol 0.1 %")
    print(f"  numba kernel : {rate_k:9.1f} solutions/s (1 thread)")
    print(f"  NumPy ref.   : {rate_r:9.1f} solutions/s")
    print(f"  ratio        : {rate_k / rate_r:9.1f}x   status counts {np.bincount(st)}")
    batch_flutter_speeds(rfa, ms[:2], ks[:2], None, pr.density, v_lo, v_hi, parallel=True)
    t0 = time.perf_counter()
    batch_flutter_speeds(rfa, ms, ks, None, pr.density, v_lo, v_hi, tol=1e-3, parallel=True)
    print(f"  numba prange : {n_variants / (time.perf_counter() - t0):9.1f} solutions/s "
          "(all cores)")


def main_bah(n_variants: int = 200, seed: int = 1) -> None:
    """BAH Q_hh (10 modes, 2 rigid-body): minimum state, 4 lags fitted over k <= 0.2."""
    from flutterrisk.flutter.pk import solve_pk
    from flutterrisk.flutter.statespace import fit_range, fit_rfa
    from flutterrisk.problems.cases import load_case

    warnings.simplefilter("ignore")
    pr = load_case("bah-qhh")
    v_lo, v_hi = 300.0, 450.0
    rfa = fit_rfa(pr.gaf, "minimum-state", 4,
                  k_fit_max=fit_range(pr.model, pr.semichord, v_lo, modes=4))
    rng = np.random.default_rng(seed)
    n = pr.model.n_modes
    ms = np.repeat(pr.model.mass[None], n_variants, axis=0)
    ks = np.repeat(pr.model.stiffness[None], n_variants, axis=0)
    for i in range(1, n_variants):  # variant 0 is the nominal structure
        f = 1 + 0.03 * rng.standard_normal(n)
        ks[i] = ks[i] * np.sqrt(np.outer(f, f))
    batch_flutter_speeds(rfa, ms[:2], ks[:2], None, pr.density, v_lo, v_hi)  # compile
    t0 = time.perf_counter()
    sp, _, _, st = batch_flutter_speeds(rfa, ms, ks, None, pr.density, v_lo, v_hi, tol=1e-3)
    t_kernel = time.perf_counter() - t0
    t0 = time.perf_counter()
    vpk = solve_pk(pr, extrapolate=True).critical.velocity
    t_pk = time.perf_counter() - t0
    print(f"BAH Q_hh, 10 modes, 4 min-state lags over k <= {rfa.reduced_frequencies[-1]:g} "
          f"(fit error {100 * rfa.fit_error:.3f} %), {n_variants} variants, tol 0.1 %")
    print(f"  numba kernel : {n_variants / t_kernel:9.1f} solutions/s (1 thread), "
          f"status counts {np.bincount(st)}")
    print(f"  nominal ss   : {sp[0]:.2f} vs p-k {vpk:.2f} m/s; "
          f"one solve_pk call {t_pk:.2f} s (V-g table + crossing)")


if __name__ == "__main__":
    main()
    main_bah()
