#!/usr/bin/env python
"""Virtual-test cost on the tail model: per variant on one core, and 1 vs 2 workers.

Prints, in the same run:

* cost per variant of our path (replacement cards -> ``FEModel.with_properties``:
  only the changed element matrices recomputed, pattern and constraints reused ->
  the LMODES modes (Lanczos from the nominal shift) -> cached AICs, modal projection
  -> numba batch p-k kernel), split into its stages, wall and CPU (target <= 0.5 s);
* the previous path (the deck's EIGRL modes, ``DeckAnalysis.flutter_for_fe`` ->
  ``solve_pk`` with NumPy roots) and the ratio;
* the baseline: the same variant rebuilt from scratch (``FEModel.from_deck`` of the
  modified deck), same modes and flutter solution, and the ratio;
* throughput with 1 and 2 local workers (joblib/loky, workers warmed up first so
  their one-off chain build is not timed; best of ``--repeat`` runs of ``--n-throughput``
  new variants each), and the ratio (target >= 1.8x).

Timings on a machine shared with other jobs are inflated; the script says how many
CPUs it saw.

Usage: ``python benchmarks/bench_sample.py [--n-variants 4] [--n-throughput 48] [--repeat 2]``
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from flutterrisk.settings import REPO_ROOT


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, default=REPO_ROOT / "models" / "tail" / "tail.bdf")
    ap.add_argument("--n-variants", type=int, default=4)
    ap.add_argument("--n-throughput", type=int, default=48)
    ap.add_argument("--repeat", type=int, default=2,
                    help="timed throughput runs per worker count; the best is reported")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="BLAS threads per variant (0: the library's default)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")

    from flutterrisk.structures.fe import FEModel
    from flutterrisk.virtual_tests.runner import run_batch
    from flutterrisk.virtual_tests.tail import TailEvaluator, _blas_limit

    print(f"CPUs visible: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} "
          "(timings inflated when the machine is shared)")
    threads = args.blas_threads or None
    print(f"BLAS threads per variant: {threads or 'library default'}")
    ev = TailEvaluator(args.model, seed=99, blas_threads=threads)
    t0 = time.perf_counter()
    ch = ev.chain()
    ev(10_000)  # warm: numba kernels, AICs for every k in the cache
    print(f"one-off set-up (deck, FE model, aero mesh, splines, AICs, first run): "
          f"{time.perf_counter() - t0:.2f} s")

    stages = np.zeros((args.n_variants, 4))
    cpu = np.zeros(args.n_variants)
    old = np.zeros((args.n_variants, 2))
    base = np.zeros(args.n_variants)
    limit = _blas_limit(threads)
    limit.__enter__()
    for n in range(args.n_variants):
        c0 = time.process_time()
        t = time.perf_counter()
        _, var = ev.variant(n)
        t1 = time.perf_counter()
        fe = ch.fe.with_properties(var.properties, var.materials, var.conm2)
        t2 = time.perf_counter()
        modes = fe.modes(n_modes=ev.n_modes_needed())
        t3 = time.perf_counter()
        fast = ev._batch_flutter(ch, fe, modes)
        t4 = time.perf_counter()
        cpu[n] = time.process_time() - c0
        if fast is None:
            print(f"variant {n}: batch kernel failed, the run would use solve_pk")
        stages[n] = (t1 - t, t2 - t1, t3 - t2, t4 - t3)
        # previous path: the deck's EIGRL modes, flutter_for_fe -> solve_pk
        to = time.perf_counter()
        modes_o = fe.modes()
        to1 = time.perf_counter()
        ch.analysis.flutter_for_fe(modes_o)
        old[n] = (to1 - to, time.perf_counter() - to1)
        # baseline: rebuild the FE model from the modified deck
        tb = time.perf_counter()
        fe_b = FEModel.from_deck(var.apply_to(ch.deck))
        ch.analysis.flutter_for_fe(fe_b.modes())
        base[n] = time.perf_counter() - tb
    limit.__exit__(None, None, None)
    per = stages.sum(axis=1)
    names = ("sample+cards", "with_properties", "modes", "flutter (projection+batch p-k)")
    print(f"per variant, one core, mean of {args.n_variants}: ours {per.mean():.3f} s wall, "
          f"{cpu.mean():.3f} s CPU (target <= 0.5 s) = "
          + ", ".join(f"{k} {v:.3f}" for k, v in zip(names, stages.mean(axis=0))))
    per_old = stages[:, :2].sum(axis=1) + old.sum(axis=1)
    print(f"previous path (EIGRL modes {old[:, 0].mean():.3f} s + flutter_for_fe/solve_pk "
          f"{old[:, 1].mean():.3f} s): {per_old.mean():.3f} s; ratio previous/ours = "
          f"{per_old.mean() / per.mean():.2f}x")
    print(f"baseline (FEModel.from_deck per variant): {base.mean():.3f} s; "
          f"ratio baseline/ours = {base.mean() / per.mean():.2f}x")

    n = args.n_throughput
    res = {}
    for workers in (1, 2):
        run_batch(ev, range(20_000, 20_000 + 4 * workers), len(ev.feature_names),
                  workers=workers, progress=False)  # warm the workers
        rates = []
        for rep in range(args.repeat):
            start = 30_000 + rep * n  # new variants each time (same for 1 and 2 workers)
            t = time.perf_counter()
            run_batch(ev, range(start, start + n), len(ev.feature_names), workers=workers,
                      progress=False)
            rates.append(n / (time.perf_counter() - t))
        res[workers] = max(rates)
        print(f"throughput, {workers} worker(s): {res[workers]:.3f} variants/s (best of "
              f"{args.repeat}: " + ", ".join(f"{r:.3f}" for r in rates) + ")")
    print(f"2 workers / 1 worker = {res[2] / res[1]:.2f}x (target >= 1.8x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
