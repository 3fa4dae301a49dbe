"""Benchmark: a trained surrogate inside PyMC (NUTS) vs the plain hierarchical fleet model.

Ours: :func:`flutterrisk.bayes.surrogate_model.build_surrogate_fleet_model` with a
min-of-experts surrogate (2 GP experts) and 3 natural-frequency GPs, each trained on
``--n-train`` runs of a synthetic 3-feature problem (``V_1 = 1 + 0.08 x0 + 0.04 x1``,
``V_2 = 1.06 + 0.01 x2``, frequencies linear in ``x``; the toy of
``tests/bayes/_surrogate_toy.py``), one fleet with ``--tested`` tested aircraft, each
with a measured flight-test flutter speed and 3 GVT frequencies. Baseline, in the same
run: :func:`flutterrisk.bayes.model.build_fleet_model` on the same flight tests (no
surrogate: ``X | Y`` with a fixed 4 % COV). Reported: build, compile (logp + gradient),
gradient evaluations per second at the initial point, ``pm.sample`` wall time
(2 chains x (tune + draws), 1 core), worst r_hat, bulk ESS per second, divergences,
and the load average (a shared machine: other jobs slow both rows alike).
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np


def toy(n_train: int, seed: int = 0):
    from flutterrisk.surrogates import FlutterGPRegressor, MinOfExpertsGP

    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n_train, 3))
    V = np.c_[1.0 + 0.08 * X[:, 0] + 0.04 * X[:, 1], 1.06 + 0.010 * X[:, 2]]
    F = np.c_[16.3 * (1 + 0.03 * X[:, 0] + 0.01 * X[:, 2]),
              18.2 * (1 + 0.02 * X[:, 1] - 0.015 * X[:, 0]),
              13.0 * (1 + 0.02 * X[:, 2] + 0.01 * X[:, 1])]
    V = V + 1e-3 * rng.standard_normal(V.shape)
    F = F + 1e-3 * rng.standard_normal(F.shape)
    moe = MinOfExpertsGP(random_state=0).fit(X, V, class_names=["fin", "rudder"])
    freq = {f"mode_{i + 1}": FlutterGPRegressor(random_state=0).fit(X, F[:, i])
            for i in range(3)}
    return moe, freq


def timed_model(model, draws: int, tune: int, seed: int, sample) -> dict:
    t0 = time.perf_counter()
    model.compile_logp()
    dlogp = model.compile_dlogp()
    t_compile = time.perf_counter() - t0
    ip = model.initial_point()
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < 2.0:
        dlogp(ip)
        n += 1
    grads = n / (time.perf_counter() - t0)
    post = sample(model, draws=draws, tune=tune, chains=2, cores=1, seed=seed)
    d = post.diagnostics
    return {"compile": t_compile, "grads_per_s": grads, "sample": post.seconds,
            "rhat": d.max_rhat, "ess": d.min_ess_bulk,
            "ess_per_s": d.min_ess_bulk / post.seconds, "div": d.divergences}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-train", type=int, default=60)
    p.add_argument("--tested", type=int, default=3)
    p.add_argument("--draws", type=int, default=500)
    p.add_argument("--tune", type=int, default=500)
    p.add_argument("--seed", type=int, default=1)
    a = p.parse_args()
    warnings.simplefilter("ignore")
    from flutterrisk.bayes.data import FleetData, FlightTest
    from flutterrisk.bayes.model import HierarchicalPriors, build_fleet_model, sample_fleet_model
    from flutterrisk.bayes.surrogate_model import (
        FrequencyTest,
        build_surrogate_fleet_model,
        sample_surrogate_fleet_model,
    )

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    moe, freq = toy(a.n_train)
    t_train = time.perf_counter() - t0
    rng = np.random.default_rng(a.seed)
    x = rng.standard_normal((a.tested, 3))
    mu, _ = moe.expert_predictions(x)
    v = mu.min(axis=1)
    tests = [FlightTest(0, i, float(0.93 * v[i] * (1 + 0.01 * rng.standard_normal())))
             for i in range(a.tested)]
    ftests = []
    for q, g in freq.items():
        f = g.predict(x) + 0.05 * rng.standard_normal(a.tested)
        ftests += [FrequencyTest(0, i, q, float(f[i]), 0.05) for i in range(a.tested)]
    data = FleetData(1, a.tested, tests)
    pr = HierarchicalPriors(learn=False)
    t0 = time.perf_counter()
    ours = build_surrogate_fleet_model(moe, data, frequency_surrogates=freq,
                                       frequency_tests=ftests, priors=pr)
    t_build = time.perf_counter() - t0
    r_ours = timed_model(ours, a.draws, a.tune, a.seed, sample_surrogate_fleet_model)
    t0 = time.perf_counter()
    base = build_fleet_model(data, pr)
    t_build_base = time.perf_counter() - t0
    r_base = timed_model(base, a.draws, a.tune, a.seed, sample_fleet_model)
    load1 = os.getloadavg()[0]
    print(f"surrogate inside PyMC: {a.tested} tested aircraft, {len(ftests)} GVT "
          f"frequencies, min of 2 GP experts + 3 frequency GPs on {a.n_train} runs "
          f"(trained in {t_train:.1f} s); 2 chains x ({a.tune} + {a.draws}), 1 core")
    print(f"{'':28s}{'ours (surrogate)':>18s}{'baseline (fleet)':>18s}{'ratio':>9s}")
    rows = [("build [s]", t_build, t_build_base), ("compile logp+grad [s]",
            r_ours["compile"], r_base["compile"]),
            ("gradient evals / s", r_ours["grads_per_s"], r_base["grads_per_s"]),
            ("pm.sample wall [s]", r_ours["sample"], r_base["sample"]),
            ("worst r_hat", r_ours["rhat"], r_base["rhat"]),
            ("min bulk ESS", r_ours["ess"], r_base["ess"]),
            ("min bulk ESS / s", r_ours["ess_per_s"], r_base["ess_per_s"]),
            ("divergences", r_ours["div"], r_base["div"])]
    for name, o, b in rows:
        ratio = o / b if b else float("nan")
        print(f"{name:28s}{o:18.4g}{b:18.4g}{ratio:9.3g}")
    print(f"(load average {load0:.2f} at start, {load1:.2f} at end, on "
          f"{os.cpu_count()} cores shared with other jobs)")


if __name__ == "__main__":
    main()
