"""Flutter engine throughput on the BAH wing 10-mode model (NASTRAN Q_hh replay).

Complete flutter solutions per second (first crossing bracketed on the case's speed
table, 30 speeds 30..450 m/s, and refined to 0.1 % in speed) for

- batch p-k (numba kernel, ``solve_batch(method="pk")``),
- batch state space (minimum state, 4 lags, ``solve_batch(method="ss")``),
- the straightforward NumPy/SciPy p-k loop (``scipy.linalg.eig`` per iteration,
  Python loops, Brent refinement: ``_pk_numpy.flutter_speed_reference``),

all on the same random stiffness variants, then the ratio and the n_jobs=1 vs 2
scaling. Run: ``python benchmarks/bench_flutter.py [--variants N] [--reference M] [--repeat R]``
(best of R timed runs each).
Timings exclude numba compilation (one warm-up call).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _problem():
    from flutterrisk.problems.cases import load_case

    return load_case("bah-qhh")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variants", type=int, default=2000)
    ap.add_argument("--reference", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed repetitions of each batch; the best is reported")
    args = ap.parse_args(argv)

    from flutterrisk.flutter._pk_numpy import aero_table, flutter_speed_reference
    from flutterrisk.flutter.batch import solve_batch

    prob = _problem()
    n = prob.model.n_modes
    rng = np.random.default_rng(args.seed)
    k0 = prob.model.stiffness
    ks = np.array([np.diag(1 + 0.05 * rng.standard_normal(n)) @ k0
                   @ np.diag(1 + 0.05 * rng.standard_normal(n)) for _ in range(args.variants)])
    ks = 0.5 * (ks + np.swapaxes(ks, 1, 2))
    ms = np.broadcast_to(prob.model.mass, ks.shape).copy()
    print(f"BAH wing, {n} modes, {prob.velocities.size} speeds, {args.variants} variants; "
          f"{os.cpu_count()} cores (shared machine: timings are inflated by other load)")

    cpu_rates: dict[str, float] = {}

    def rate(fn, nvar, label=None):
        """Best of ``--repeat`` runs (wall and CPU), so one stall of a shared machine
        does not decide a rate or a thread-scaling ratio."""
        best_wall = best_cpu = np.inf
        for _ in range(max(1, args.repeat)):
            t0, c0 = time.perf_counter(), time.process_time()
            out = fn()
            best_wall = min(best_wall, time.perf_counter() - t0)
            best_cpu = min(best_cpu, time.process_time() - c0)
        if label:
            cpu_rates[label] = nvar / max(best_cpu, 1e-12)
        return nvar / best_wall, out

    solve_batch(prob, ms[:2], ks[:2], extrapolate=True)  # compile
    r_pk, res_pk = rate(lambda: solve_batch(prob, ms, ks, extrapolate=True), args.variants,
                         "pk")
    solve_batch(prob, ms[:2], ks[:2], extrapolate=True, n_jobs=2)
    r_pk2, res_pk2 = rate(lambda: solve_batch(prob, ms, ks, extrapolate=True, n_jobs=2),
                          args.variants)
    ss_ok = True
    # the case's state-space fit range (cases.CASE_OPTIONS: BAH fitted for k <= 0.2)
    from flutterrisk.problems.cases import CASE_OPTIONS

    ss_opts = CASE_OPTIONS["bah-qhh"]["ss"]
    try:
        solve_batch(prob, ms[:2], ks[:2], method="ss", **ss_opts)
        r_ss, res_ss = rate(lambda: solve_batch(prob, ms, ks, method="ss", **ss_opts),
                            args.variants, "ss")
        solve_batch(prob, ms[:2], ks[:2], method="ss", n_jobs=2, **ss_opts)
        r_ss2, _ = rate(lambda: solve_batch(prob, ms, ks, method="ss", n_jobs=2, **ss_opts),
                        args.variants)
    except (ImportError, AttributeError) as exc:  # state space not available
        ss_ok = False
        print(f"state-space batch unavailable: {exc}")
    aero = aero_table(prob.gaf.reduced_frequencies, prob.gaf.matrices)
    nref = args.reference
    c0 = np.zeros((n, n))
    r_ref, ref = rate(lambda: [flutter_speed_reference(ms[i], ks[i], c0, aero, prob.density,
                                                       prob.semichord, prob.velocities)
                               for i in range(nref)], nref, "loop")
    ok = np.isfinite(res_pk.flutter_speed)
    print(f"p-k batch, n_jobs=1      : {r_pk:9.1f} solutions/s "
          f"({ok.sum()} flutter, {np.sum(~ok)} none; status {sorted(set(res_pk.status))})")
    print(f"p-k batch, n_jobs=2      : {r_pk2:9.1f} solutions/s   scaling x{r_pk2 / r_pk:.2f}; "
          f"identical: {np.array_equal(res_pk.flutter_speed, res_pk2.flutter_speed)}")
    if ss_ok:
        print(f"state space batch (MS, 4): {r_ss:9.1f} solutions/s   n_jobs=2: {r_ss2:9.1f} "
              f"(x{r_ss2 / r_ss:.2f})")
        both = np.isfinite(res_ss.flutter_speed) & np.isfinite(res_pk.flutter_speed)
        d = np.abs(res_ss.flutter_speed[both] - res_pk.flutter_speed[both]) / \
            res_pk.flutter_speed[both]
        print(f"   state space: {both.sum()} of {args.variants} variants with flutter in both; "
              f"status {sorted(set(res_ss.status))}")
        if d.size:
            print(f"   state space vs p-k speed: median {np.median(d):.2%}, max {d.max():.2%}")
    print(f"NumPy/SciPy p-k loop     : {r_ref:9.2f} solutions/s")
    print(f"ratio p-k batch / loop   : {r_pk / r_ref:9.1f} x (n_jobs=1)")
    print("per CPU-second of this process (less sensitive to other load): "
          + ", ".join(f"{k} {v:.1f}/s" for k, v in cpu_rates.items()))
    dv = [abs(ref[i][0] - res_pk.flutter_speed[i]) / ref[i][0] for i in range(nref)
          if np.isfinite(ref[i][0])]
    if dv:
        print(f"   loop vs batch flutter speed: max rel. difference {max(dv):.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
