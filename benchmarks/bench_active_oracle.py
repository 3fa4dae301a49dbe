"""Benchmark: active learning against a direct Monte Carlo of 1e8 rows on the tail's own
case, an oracle whose POF is computable (issue 25, sec. 2).

The oracle (:class:`flutterrisk.surrogates.limit_states.SurrogateOracle`) is the shipped
surrogate ``surrogates/tail2``'s predictive draw as a deterministic limit state of
``u = (x, z_TR, z_BT, r_BT)`` (160 standard-normal inputs: the 157 field features, one
latent draw per mechanism, and the bending-torsion hurdle's draw):

    g(u) = min(V_f(u), v_max) / V_D - m,   V_D = 185.2 m/s (tail2_panels.json)

``--direct N``: ``N`` rows, counted at every margin of ``--margins`` in one pass
(chunks of 100,000 rows, ~130 MB), written to ``--out`` as JSON with the rows/s.
``--active``: ``estimate_pof`` on the same function at each margin (subspace
importance sampling on the oracle's directions, ``target_cov`` 0.1, at most
``--max-calls`` calls and 200,000 candidates of 160 inputs, ~260 MB), over
``--seeds``; with ``--direct-json`` the direct counts are printed beside it.

Usage::

    python benchmarks/bench_active_oracle.py --direct 100000000 --out direct.json
    python benchmarks/bench_active_oracle.py --active --direct-json direct.json
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
V_DIVE = 185.2  # models/tail/tail2_panels.json "v_dive" [m/s EAS]


def oracle(margin: float):
    from flutterrisk.surrogates.artifact import load_surrogate
    from flutterrisk.surrogates.limit_states import SurrogateOracle

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        art = load_surrogate(ROOT / "surrogates" / "tail2")
    return SurrogateOracle(art.model, v_dive=V_DIVE, margin=margin,
                           v_max=float(art.card["v_max"]))


def direct(n: int, margins: list[float], seed: int, out: str, chunk: int) -> None:
    o = oracle(margins[0])
    rng = np.random.default_rng(seed)
    k = np.zeros(len(margins), dtype=np.int64)
    done, t0 = 0, time.perf_counter()
    while done < n:
        m = min(chunk * 50, n - done)
        k += o.direct_pof(m, rng, margins=margins, chunk=chunk)
        done += m
        dt = time.perf_counter() - t0
        rec = {"n": done, "seed": seed, "margins": margins, "failures": k.tolist(),
               "pof": (k / done).tolist(), "seconds": dt, "rows_per_s": done / dt}
        Path(out).write_text(json.dumps(rec, indent=1))
        print(f"{done:.3g} rows, {done / dt:.3g} rows/s, failures {k.tolist()}", flush=True)


def active(margins: list[float], seeds: list[int], ref: dict | None, max_calls: int,
           noise: str, mean: str = "constant") -> None:
    from flutterrisk.surrogates.active import estimate_pof

    print(f"{'m':>5} {'seed':>4} | {'AL POF':>9} {'c.o.v.':>6} {'calls':>5} {'regions':>7} "
          f"{'trusted':>7} | {'direct':>9} {'95 % (Poisson)':>21} {'rows':>8} | {'ratio':>6}")
    for m in margins:
        o = oracle(m)
        w = o.directions()
        for s in seeds:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                r = estimate_pof(o, o.n_dim, target_cov=0.1, random_state=s, subspace=w,
                                 max_calls=max_calls, max_candidates=200_000,
                                 subspace_noise=noise, subspace_mean=mean)
            wall = time.perf_counter() - t0
            line = (f"{m:5.2f} {s:4d} | {r.pof:9.3e} {r.cov:6.3f} {r.n_calls:5d} "
                    f"{0 if r.design_points is None else len(r.design_points):7d} "
                    f"{r.trusted!s:>7} |")
            if ref is not None and m in ref["margins"]:
                j = ref["margins"].index(m)
                k, n = int(ref["failures"][j]), int(ref["n"])
                lo = 0.5 * _chi2(0.025, 2 * k) / n if k else 0.0
                hi = 0.5 * _chi2(0.975, 2 * k + 2) / n
                line += (f" {k / n:9.3e} [{lo:9.3e}, {hi:9.3e}] {n:8.2g} | "
                         f"{r.pof / (k / n) if k else math.nan:6.3f}")
            print(line + f"  {wall:.0f} s {noise}/{mean}"
                  + ("" if r.converged else " (not converged)"), flush=True)


def _chi2(q: float, dof: int) -> float:
    from scipy import stats

    return float(stats.chi2.ppf(q, dof))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--direct", type=int, default=0, metavar="N")
    ap.add_argument("--active", action="store_true")
    ap.add_argument("--margins", nargs="+", type=float,
                    default=[1.69, 1.70, 1.71, 1.72, 1.73, 1.74, 1.75])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1])
    ap.add_argument("--seed", type=int, default=2025, help="seed of the direct rows")
    ap.add_argument("--chunk", type=int, default=100_000)
    ap.add_argument("--out", default="oracle_direct.json")
    ap.add_argument("--direct-json", default=None)
    ap.add_argument("--max-calls", type=int, default=500)
    ap.add_argument("--noise", default="single", choices=["single", "local"])
    ap.add_argument("--mean", default="constant", choices=["constant", "linear"])
    args = ap.parse_args()
    if args.direct:
        direct(args.direct, args.margins, args.seed, args.out, args.chunk)
    if args.active:
        ref = None if args.direct_json is None else json.loads(Path(args.direct_json)
                                                                .read_text())
        active(args.margins, args.seeds, ref, args.max_calls, args.noise, args.mean)


if __name__ == "__main__":
    main()
