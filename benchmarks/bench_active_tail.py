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
import math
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
    ap.add_argument("--store-oracle", action="store_true",
                    help="answer the limit state from the stores' own speeds (see lean())")
    ap.add_argument("--noise", default="single", choices=["local", "single"])
    ap.add_argument("--subspace-cache", default=None, metavar="DIR")
    ap.add_argument("--mean", default="constant", choices=["constant", "linear"])
    ap.add_argument("--u-stop", type=float, default=2.0,
                    help="--store-oracle: estimate_pof's u_stop (0: the candidates in doubt "
                         "are left to the model, as before issue 25 sec. 3's fix)")
    args = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if args.store_oracle:
        for m in args.margins:
            lean(args.population, m, args.seeds, args.budget, args.v_max, args.noise,
                 args.subspace_cache, args.mean, args.u_stop)
        return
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
                d = r.population_direct
                rep = r.population_reproduction
                assert d is not None and rep is not None
                assert rep.n == 0 or (rep.max_rel_diff is not None
                                      and rep.max_rel_diff <= 1e-9), rep
                print(f"{Path(store).name:>24} {m:5.2f} {seed:4d} | {r.pof:8.4f} "
                      f"{r.cov:6.3f} {r.n_calls:6d} | {d.pof:10.4f} "
                      f"[{d.wilson95[0]:.4f}, {d.wilson95[1]:.4f}] {d.n:6d} | "
                      f"{r.pof / d.pof:6.3f} {d.n / r.n_calls:11.1f}x "
                      f"{wall:7.1f}" + ("" if r.converged else "  (not converged)"))



def lean(stores: list[str], margin: float, seeds: list[int], budget: int, v_max: float,
         noise: str, cache_dir: str | None = None, mean: str = "constant",
         u_stop: float = 2.0) -> None:
    """``--store-oracle``: the lean of the subspace AK-MCS (issue 25, sec. 3) on several
    stores at low cost. The limit state is answered from each store's own flutter speeds
    (the re-solve of a run reproduces its stored speed exactly, checked by the default
    mode above), so a run of active learning costs only the gradient subspace, computed
    once for the deck and margin (its solves are counted in each run's calls, as the
    chain's are; ``--subspace-cache DIR`` keeps it between invocations). ``--noise``:
    the subspace kriging's noise model (``"local"`` or ``"single"``); ``--mean``: its
    mean model (``"constant"`` or ``"linear"``); ``--u-stop``: below it, a candidate in
    doubt is evaluated (0: left to the model). Beside each ratio: the mean
    standardised residual of the uncalled runs near the limit state on the final
    design (:func:`_bias_near_limit_state`)."""
    import numpy as np

    from flutterrisk.surrogates.active import estimate_pof
    from flutterrisk.surrogates.active_chain import (
        SubspaceInfo,
        gradient_subspace,
        n_field_features,
    )
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
    from flutterrisk.virtual_tests.store import load_store

    deck = ROOT / "models" / "tail" / "tail2.bdf"
    ev = TailEvaluator(deck, damage="none", seed=0)
    v_d = float(ev.v_dive)
    t0 = time.perf_counter()
    cache = None if cache_dir is None else Path(cache_dir) / f"subspace_m{margin:.4f}.npz"
    if cache is not None and cache.is_file():
        with np.load(cache) as f:
            w, info = f["w"], SubspaceInfo(n_solves=int(f["n_solves"]))
    else:
        w, info = gradient_subspace(ev, margin=margin, v_dive=v_d,
                                    n_dim=n_field_features(ev))
        if cache is not None:
            np.savez(cache, w=w, n_solves=info.n_solves)
    print(f"gradient subspace: {w.shape[1]} directions, {info.n_solves} solves, "
          f"{time.perf_counter() - t0:.0f} s", flush=True)
    ratios, biases, per_store = [], [], {}
    print(f"{'store':>10} {'runs':>5} {'seed':>4} | {'AL POF':>8} {'c.o.v.':>6} {'calls':>5} | "
          f"{'direct':>8} {'fails':>5} | {'ratio':>6} {'noise':>6} {'z_mean':>6} {'n':>4} "
          f"{'sum_p':>6} {'fail':>4}  (uncalled runs with |mu|/s < 2)")
    for store in stores:
        ds = load_store(store)
        feats = np.asarray(ds["features"].values, dtype=float)[:, : w.shape[0]]
        status = ds["status"].values.astype(str)
        v = np.where(status == "no_flutter", v_max,
                     np.asarray(ds["flutter_speed"].values, dtype=float))
        g_runs = v / (margin * v_d) - 1.0
        lut = {np.ascontiguousarray(f).tobytes(): i for i, f in enumerate(feats)}

        def g(u, lut=lut, g_runs=g_runs):
            return np.array([g_runs[lut[np.ascontiguousarray(r).tobytes()]] for r in u])

        k = int(np.sum(g_runs <= 0))
        for s in seeds:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = estimate_pof(g, feats.shape[1], target_cov=0.05, random_state=s,
                                 subspace=w, candidates=feats,
                                 max_calls=budget - info.n_solves,
                                 subspace_noise=noise, subspace_mean=mean, u_stop=u_stop)
            ratio = r.pof / (k / feats.shape[0])
            ratios.append(ratio)
            per_store.setdefault(Path(store).name, []).append((ratio, r.n_calls + info.n_solves))
            bias = _bias_near_limit_state(r, w, feats, g_runs, noise, mean)
            biases.append(bias)
            print(f"{Path(store).name:>10} {feats.shape[0]:5d} {s:4d} | {r.pof:8.4f} "
                  f"{r.cov:6.3f} {r.n_calls + info.n_solves:5d} | "
                  f"{k / feats.shape[0]:8.4f} {k:5d} | {ratio:6.3f} {noise[:3]}/{mean[:3]} "
                  f"{bias['z_mean']:+6.2f} {bias['n']:4d} {bias['sum_p']:6.1f} "
                  f"{bias['n_fail']:4d}", flush=True)
    zb = np.array([b["z_mean"] for b in biases])
    print(f"standardised residual (g - mu) / s of the uncalled runs near the limit state: "
          f"mean over runs {np.nanmean(zb):+.2f}")
    for name, rc in per_store.items():
        ra, ca = np.array([x[0] for x in rc]), np.array([x[1] for x in rc])
        print(f"{name:>12}: ratio mean {ra.mean():.3f}, range {ra.min():.3f}-{ra.max():.3f}, "
              f"calls {ca.mean():.0f}")
    a = np.asarray(ratios)
    print(f"rms error of the ratio {math.sqrt(float(np.mean((a - 1) ** 2))):.4f}; "
          f"u_stop {u_stop}")
    print(f"ratio over {a.size} runs: mean {a.mean():.3f}, sd {a.std(ddof=1):.3f}, "
          f"standard error of the mean {a.std(ddof=1) / math.sqrt(a.size):.3f}")


def _bias_near_limit_state(r, w, feats, g_runs, noise: str, mean: str) -> dict:
    """Refit the subspace kriging on the run's design and compare it with the truth on
    the runs it did not call whose sign is in doubt (``|mu| / s < 2``, ``s`` the total
    predictive sd): the mean standardised residual ``(g - mu) / s`` (negative: the
    kriging mean sits high), their count, the sum of their model failure
    probabilities and how many of them fail."""
    import numpy as np

    from flutterrisk.surrogates.active_subspace import subspace_kriging_prediction

    q = np.linalg.qr(w)[0]
    z = feats @ q
    pr = subspace_kriging_prediction(r.doe @ q, r.doe_values, z, noise=noise, mean=mean,
                                     seed=0)
    mu, sf, sn = pr.mean, pr.sd_latent, pr.sd_noise
    s = np.sqrt(sf * sf + sn * sn)
    called = {np.ascontiguousarray(x).tobytes() for x in r.doe}
    unc = np.array([np.ascontiguousarray(x).tobytes() not in called for x in feats])
    near = unc & (np.abs(mu) / s < 2)
    p = pr.p_fail
    zr = (g_runs[near] - mu[near]) / s[near]
    return {"z_mean": float(np.mean(zr)) if zr.size else float("nan"), "n": int(near.sum()),
            "sum_p": float(p[near].sum()), "n_fail": int(np.sum(g_runs[near] <= 0))}


if __name__ == "__main__":
    main()
