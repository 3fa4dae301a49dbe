"""Benchmark: active learning of the tail's flutter POF against direct Monte Carlo.

Issue #11's target: active learning on the tail within 10 % of direct Monte Carlo with at
most 300 flutter solves. Both are run on the *same* structures: the candidates of
``run_active_learning(population=STORE, subspace="gradient")`` are the runs of a
``flutterrisk sample`` store of ``models/tail/tail2.bdf`` (157 random-field features
plus the field residual), and every point the learning asks for is solved again as that
very run (same seed, same residual; the re-solved speeds are compared with the stored
ones). So the two estimates differ only by the learning's classification error, not by
sampling: the baseline is the store's own count of ``V_f <= m V_D``, which cost one
flutter solve per run.

The stores are not in the repository (see ``surrogates/tail2/README.md`` for the
commands; seed 11 with 2000 runs and seed 12 with 1000 runs are the training and
held-out stores of the shipped surrogate, about 0.4-0.8 s per run on one core).

Usage::

    python benchmarks/bench_active_tail.py --population runs_seed11.nc [runs_seed12.nc]
        [--margins 1.85 1.90] [--seeds 0 1 2] [--budget 300]
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--population", nargs="+", required=True, metavar="STORE",
                    help="run stores of flutterrisk sample on tail2.bdf")
    ap.add_argument("--margins", nargs="+", type=float, default=[1.85])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0])
    ap.add_argument("--budget", type=int, default=300)
    ap.add_argument("--v-max", type=float, default=481.52006765751406,
                    help="top of tail2.bdf's PKNL speed list [m/s EAS]")
    args = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from flutterrisk.surrogates.active_chain import run_active_learning

    deck = ROOT / "models" / "tail" / "tail2.bdf"
    print(f"{'store':>24} {'m':>5} {'seed':>4} | {'AL POF':>8} {'c.o.v.':>6} {'solves':>6} | "
          f"{'direct POF':>10} {'95 % Wilson':>17} {'solves':>6} | {'ratio':>6} "
          f"{'solves ratio':>12} {'wall s':>7}")
    for store in args.population:
        for m in args.margins:
            for seed in args.seeds:
                t0 = time.perf_counter()
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    r = run_active_learning(deck, budget=args.budget, margin=m, seed=seed,
                                            v_max=args.v_max, subspace="gradient",
                                            population=store)
                wall = time.perf_counter() - t0
                d = r["population_direct"]
                rep = r["population_reproduction"]
                assert rep["n"] == 0 or rep["max_rel_diff"] <= 1e-9, rep
                print(f"{Path(store).name:>24} {m:5.2f} {seed:4d} | {r['pof']:8.4f} "
                      f"{r['cov']:6.3f} {r['n_calls']:6d} | {d['pof']:10.4f} "
                      f"[{d['wilson95'][0]:.4f}, {d['wilson95'][1]:.4f}] {d['n']:6d} | "
                      f"{r['pof'] / d['pof']:6.3f} {d['n'] / r['n_calls']:11.1f}x "
                      f"{wall:7.1f}" + ("" if r["converged"] else "  (not converged)"))


if __name__ == "__main__":
    main()
