"""Benchmark: prediction throughput of the shipped surrogate on one core (issue 11).

Target: >= 1e5 samples/s on one core. Ours: ``surrogates/tail2`` (min of two
hump-linear experts on 157 features), per row (a) the point prediction ``predict``,
(b) the experts' predictive Gaussians ``expert_latents`` (what the POF quadrature and
sampling use), (c) one draw of ``V_f`` per row from the predictive distribution and
(d) the mechanism probabilities ``predict_mechanism_proba`` (64-point quadrature).
Baseline, same run: scikit-learn's ``GaussianProcessRegressor.predict`` (mean, and
mean + std) of a GP on the same 1600 training rows reduced to 6 coordinates (the
"single GP (PLS 6)" of ``analyses/surrogate_tail2.py``; fixed kernel, so no fitting
is timed). Inputs: 100,000 rows drawn uniformly in the card's feature ranges.
BLAS is held to one thread (threadpoolctl) so the figures are per core.

Usage: python benchmarks/bench_surrogate_predict.py [--rows 100000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings
from pathlib import Path

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from threadpoolctl import threadpool_limits

from flutterrisk.surrogates import OutOfDomainWarning
from flutterrisk.surrogates.artifact import load_surrogate

ROOT = Path(__file__).resolve().parents[1]


def best(fn, repeat: int) -> float:
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        t.append(time.perf_counter() - t0)
    return min(t)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rows", type=int, default=100_000)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--surrogate", type=Path, default=ROOT / "surrogates" / "tail2")
    a = p.parse_args()
    warnings.simplefilter("ignore", OutOfDomainWarning)
    art = load_surrogate(a.surrogate)
    m = art.model
    lo = np.array([v[0] for v in art.card["feature_ranges"].values()])
    hi = np.array([v[1] for v in art.card["feature_ranges"].values()])
    rng = np.random.default_rng(0)
    X = lo + (hi - lo) * rng.random((a.rows, lo.size))
    n_train = int(art.card["n_train"])
    T_train = rng.standard_normal((n_train, 6))
    gp = GaussianProcessRegressor(ConstantKernel(1.0) * RBF(np.ones(6)) + WhiteKernel(1e-3),
                                  optimizer=None).fit(T_train, rng.standard_normal(n_train))
    T = rng.standard_normal((a.rows, 6))
    print(f"Python {platform.python_version()}, {platform.machine()}, "
          f"{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}; {a.rows} rows, "
          f"{lo.size} features, best of {a.repeat}, BLAS 1 thread")
    rows = []
    with threadpool_limits(1):
        for label, fn in (
                ("ours: predict (point)", lambda: m.predict(X)),
                ("ours: expert_latents (Gaussians)", lambda: m.expert_latents(X)),
                ("ours: one V_f draw per row",
                 lambda: m.predictive_distribution(X).sample(a.rows, rng)),
                ("ours: predict_mechanism_proba", lambda: m.predict_mechanism_proba(X)),
                ("baseline: sklearn GP predict, mean", lambda: gp.predict(T)),
                ("baseline: sklearn GP predict, mean+std",
                 lambda: gp.predict(T, return_std=True))):
            s = best(fn, a.repeat)
            rows.append((label, a.rows / s))
            print(f"  {label:42s} {a.rows / s:12.4g} rows/s")
    ours = rows[1][1]
    print(f"ratio ours (expert_latents) / baseline (GP mean+std): {ours / rows[5][1]:.1f}x; "
          f"target >= 1e5 rows/s: {'met' if min(r[1] for r in rows[:3]) >= 1e5 else 'NOT met'}")


if __name__ == "__main__":
    main()
