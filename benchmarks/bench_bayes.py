"""Benchmark: PyMC hierarchical fleet model, 100 fleets, 4 chains x 1000 draws, 2 cores.

Target (issue 12): under 60 s wall including compilation, r_hat <= 1.01, bulk and tail
ESS >= 400 over the free and the derived (POF) variables, no divergences, every
sampler from its own default start (no initvals). Rows: the positive-support model of
:mod:`flutterrisk.bayes.model` sampled by PyMC's NUTS (``pm.sample``, ours) and, in the
same run on the same model and data, by nutpie (``nuts_sampler="nutpie"``, a dependency;
``--samplers pymc`` skips it). Data: 100 synthetic fleets of 3 aircraft
slots, 2 flight tests per fleet (25 % censored "no flutter up to V"), records of Y for
half of them (``simulate_fleet_data(100, 3, rng=2026)``); hyperparameters learned.
Prints PyTensor's linker and BLAS flags (the "could not link to a BLAS installation"
warning degrades its C backend).

Measured (session 6, 2026-12-23, the 2-core machine shared with other jobs: load average
5-9, so wall times are inflated ~2-3x; CPU time is the load-robust number; nutpie 0.16.8
in a separate venv with the same PyMC 5.28.5 / PyTensor 2.38.3):

=========================================  ======  ======  =====  =====  =========  =====
row (tune 1000, seed 1)                    wall s  CPU s   steps  r_hat  ESS b/t    load
=========================================  ======  ======  =====  =====  =========  =====
before (log maps, POF traced), C, ta 0.9   226.0   145.6   31     1.005  1312/2177  4-6
nutpie, same model as the row above        235.3   124.4   26     1.005   911/1395  5-8
POF after sampling, C, ta 0.9              206.2    98.4   31     1.005  1312/2177  7-9
+ standardised coordinates, C, ta 0.8      107.4    70.0   15     1.006  2129/2129  7
+ numba backend, ta 0.8 (default)          138.7    47.5   15     1.006  1825/2039  5-8.5
nutpie, same model and data                156.1    52.3   15     1.007  1856/2042  8.5
standardised, numba, ta 0.9                 82.7    57.3   31     1.007  2968/1985  6
final run: numba, ta 0.8 (default)          71.9    42.2   15     1.006  1825/2039  5.1-5.5
final run: nutpie, same model and data      63.8    43.2   15     1.007  1856/2042  5.5-5.2
numba, ta 0.8, seed 2 (PyMC only)           71.0    46.3   15     1.006  1869/1901  4.1-5.3
=========================================  ======  ======  =====  =====  =========  =====

(steps: leapfrog steps per kept draw; ESS b/t: worst bulk / tail ESS over the free and
derived variables; 0 divergences in every row.) Final run: worst-case ESS per wall second
25.4 (PyMC) vs 29.1 (nutpie), ratio 0.87; per CPU second 43.2 vs 43.0. Of PyMC's 71.9 s
at load 5, the NUTS loop took 34 s; compiling (numba: the jitter-check logp and the
logp+gradient, ~10 s each at that load), ArviZ diagnostics (~8 s) and the POFs are serial.
The < 60 s wall target was not measured idle (CPU 42 s over 2 cores, serial ~1/3: about
30-35 s expected). The earlier idle figure was 77.6 s wall,
120.9 s CPU. Where the CPU went before: the two POF deterministics (761-node [E10]
average of 100 fleets, 14 ms a draw) evaluated by PyMC's main process for all 8000
tuning and kept draws; 42,000 leapfrog steps of tuning per chain (the first 100 draws at
the depth-8 limit, unit mass matrix against log-scale sds of 0.01); ~170 us per
logp+gradient with the C backend vs ~50 us with numba.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import time
import warnings

from flutterrisk.bayes.data import simulate_fleet_data
from flutterrisk.bayes.model import build_fleet_model, sample_fleet_model


def run(sampler: str, n_fleets: int, draws: int, chains: int, cores: int,
        target_accept: float, seed: int, tune: int, backend: str) -> dict:
    data, truth = simulate_fleet_data(n_fleets, 3, rng=2026)
    ru0 = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    t0 = time.perf_counter()
    model = build_fleet_model(data)
    post = sample_fleet_model(model, draws=draws, tune=tune, chains=chains, cores=cores,
                              seed=seed, target_accept=target_accept, sampler=sampler,
                              backend=backend)
    total = time.perf_counter() - t0
    ru1 = [resource.getrusage(w) for w in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)]
    cpu = sum(b.ru_utime + b.ru_stime - a.ru_utime - a.ru_stime for a, b in zip(ru0, ru1))
    return {"post": post, "total": total, "truth": truth, "cpu": cpu}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fleets", type=int, default=100)
    p.add_argument("--draws", type=int, default=1000)
    p.add_argument("--chains", type=int, default=4)
    p.add_argument("--cores", type=int, default=2)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--target-accept", type=float, default=0.8)
    p.add_argument("--tune", type=int, default=1000)
    p.add_argument("--backend", default="numba", choices=("c", "numba"),
                   help="PyTensor backend of PyMC's NUTS (nutpie always compiles with numba)")
    p.add_argument("--samplers", default="pymc,nutpie",
                   help="comma list, ours first (default pymc,nutpie)")
    a = p.parse_args()
    warnings.filterwarnings("ignore")
    import pymc as pm
    import pytensor

    print(f"Python {platform.python_version()}, PyMC {pm.__version__}, PyTensor "
          f"{pytensor.__version__}; linker {pytensor.config.linker}, blas__ldflags "
          f"{pytensor.config.blas__ldflags!r}; load average {os.getloadavg()[0]:.2f}")
    samplers = a.samplers.split(",")
    res = {}
    for i, s in enumerate(samplers):
        label = f"{s} ({'ours' if i == 0 else 'baseline'})"
        load0 = os.getloadavg()[0]
        r = run(s, a.fleets, a.draws, a.chains, a.cores, a.target_accept, a.seed, a.tune,
                a.backend)
        d = r["post"].diagnostics
        st = r["post"].idata.sample_stats
        steps = float(st["n_steps"].mean())
        ess = min(d.min_ess_bulk, d.min_ess_tail)
        res[label] = (r, ess)
        print(f"{label:18s} {a.fleets} fleets, {a.chains} chains x {a.draws} draws, "
              f"{a.cores} cores: total with compilation {r['total']:6.1f} s (pm.sample "
              f"{r['post'].seconds:6.1f} s); r_hat max {d.max_rhat:.4f}, ESS bulk min "
              f"{d.min_ess_bulk:.0f}, tail min {d.min_ess_tail:.0f} (worst "
              f"{d.worst['ess_bulk']}), divergences {d.divergences} -> "
              f"{'diagnostics met' if d.passed else 'diagnostics NOT met'}; "
              f"min ESS/s {ess / r['total']:.1f}; target < 60 s: "
              f"{'met' if r['total'] < 60 else 'MISSED'}")
        print(f"{'':18s} CPU time (this process + sampler workers) {r['cpu']:.1f} s = "
              f"{r['cpu'] / a.cores:.1f} s per core: the wall time on {a.cores} idle cores; "
              f"{steps:.1f} leapfrog steps per draw; target_accept {a.target_accept}, tune "
              f"{a.tune}{', backend ' + a.backend if s == 'pymc' else ''}; load average "
              f"{load0:.2f} -> {os.getloadavg()[0]:.2f}")
    labels = list(res)
    (r0, e0) = res[labels[0]]
    for lab in labels[1:]:
        r1, e1 = res[lab]
        print(f"worst-case ESS per second (incl. compilation): {labels[0]} "
              f"{e0 / r0['total']:.1f}, {lab} {e1 / r1['total']:.1f}; ratio "
              f"{(e0 / r0['total']) / max(e1 / r1['total'], 1e-12):.2f}; per CPU second "
              f"{e0 / r0['cpu']:.1f} vs {e1 / r1['cpu']:.1f}")
    print(f"(load average now {os.getloadavg()[0]:.2f}; other jobs on a shared machine "
          "inflate the wall times)")


if __name__ == "__main__":
    main()
