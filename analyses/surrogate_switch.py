#!/usr/bin/env python
"""Single GP vs min of experts vs mixture of experts on a mechanism switch (PNG + JSON).

Synthetic two-mechanism problem with a known truth (METHOD.md sec. 6: a broad
mechanism and a narrow one in the upper part of its spread), five standard-normal
features, the last one inert::

    V_1 = 1.00 + 0.08 x0 + 0.04 x1 + 0.01 x0^2      ("fin", broad, sd ~ 0.09)
    V_2 = 1.08 + 0.010 x2 + 0.005 x3                 ("rudder", narrow, sd ~ 0.011)
    V_f = min(V_1, V_2)

``--n-train`` training runs (the layout of a run store: each mechanism's own speed and
the critical class), ``--n-test`` held-out runs. Models: a single
:class:`~flutterrisk.surrogates.FlutterGPRegressor` on ``V_f``;
:class:`~flutterrisk.surrogates.MinOfExpertsGP` (one GP per mechanism, min);
:class:`~flutterrisk.surrogates.MixtureOfExpertsGP` (logistic classifier + one GP per
mechanism). Figures:

1. ``switch_slice.png``: the predictive mean and 95 % band along ``x0`` (the other
   features 0) across the switch at ``x0 ~ 0.9``; the single GP smooths the kink;
2. ``switch_density.png``: the held-out population's flutter-speed histogram and each
   model's predictive population (histogram of its draws, same bins); the narrow peak
   at ``V_2`` is where the single GP smears;
3. ``switch_cdf_tail.png``: the population CDF on a log scale (the low tail that
   decides the POF), truth from ``--n-truth`` exact draws.

Numbers (printed and in ``switch.json``): Q^2 and RMSE on the held-out runs, the KS
distance of each model's population CDF to the held-out truth, and the narrow peak: each
model's population probability within +-0.005 of the held-out speeds' mode near
``V_2``, relative to the held-out fraction there.

Usage::

    python analyses/surrogate_switch.py --out-dir out/surrogate_switch
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import numpy as np


def truth(X: np.ndarray) -> np.ndarray:
    v1 = 1.0 + 0.08 * X[:, 0] + 0.04 * X[:, 1] + 0.01 * X[:, 0] ** 2
    v2 = 1.08 + 0.010 * X[:, 2] + 0.005 * X[:, 3]
    return np.c_[v1, v2]


def main() -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flutterrisk.jsonio import write_json
    from flutterrisk.surrogates import FlutterGPRegressor, MinOfExpertsGP, MixtureOfExpertsGP
    from flutterrisk.surrogates.metrics import ks_distance, q2

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n-train", type=int, default=200)
    p.add_argument("--n-test", type=int, default=2000)
    p.add_argument("--n-truth", type=int, default=200_000)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out-dir", type=Path, default=Path("out/surrogate_switch"))
    a = p.parse_args()
    warnings.simplefilter("ignore")
    a.out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(a.seed)
    X = rng.standard_normal((a.n_train, 5))
    V = truth(X)
    Xt = rng.standard_normal((a.n_test, 5))
    Vt = truth(Xt)
    vt = Vt.min(axis=1)
    t0 = time.perf_counter()
    models = {
        "single GP": FlutterGPRegressor(random_state=0).fit(X, V.min(axis=1)),
        "min of experts": MinOfExpertsGP(random_state=0).fit(X, V,
                                                             class_names=["fin", "rudder"]),
        "mixture of experts": MixtureOfExpertsGP(random_state=0).fit(
            X, V, class_names=["fin", "rudder"]),
    }
    t_fit = time.perf_counter() - t0
    colors = {"single GP": "tab:red", "min of experts": "tab:blue",
              "mixture of experts": "tab:green"}
    out: dict = {"n_train": a.n_train, "n_test": a.n_test, "seed": a.seed,
                 "fit_seconds": t_fit, "models": {}}

    # 1. slice across the switch
    s = np.linspace(-3, 3, 401)
    Xs = np.zeros((s.size, 5))
    Xs[:, 0] = s
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.plot(s, truth(Xs).min(axis=1), "k-", lw=2, label="truth min(V1, V2)")
    for name, m in models.items():
        mu, sd = m.predict(Xs, return_std=True)
        ax.plot(s, mu, color=colors[name], label=name)
        ax.fill_between(s, mu - 2 * sd, mu + 2 * sd, color=colors[name], alpha=0.15)
    ax.set_xlabel("x0 (other features 0)")
    ax.set_ylabel("flutter speed [deck units]")
    ax.set_title("Predictive mean and 95 % band across the mechanism switch")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out_dir / "switch_slice.png", dpi=120)
    plt.close(fig)

    # 2. population density, 3. low-tail CDF
    grid = np.linspace(vt.min() - 0.05, vt.max() + 0.03, 4000)
    Xtr = rng.standard_normal((a.n_truth, 5))
    vtr = np.sort(truth(Xtr).min(axis=1))
    fig, ax = plt.subplots(figsize=(7, 4.2))
    ax.hist(vt, bins=np.histogram_bin_edges(vt, bins=120), density=True, color="0.75",
            label="held-out truth")
    fig2, ax2 = plt.subplots(figsize=(7, 4.2))
    ecdf = np.arange(1, vtr.size + 1) / vtr.size
    ax2.semilogy(vtr, ecdf, "k-", lw=2, label=f"truth ({a.n_truth} draws)")
    hist, edges = np.histogram(vt, bins=120, density=True)
    centres = 0.5 * (edges[1:] + edges[:-1])
    near = np.abs(centres - 1.08) < 0.03
    v_peak = float(centres[near][np.argmax(hist[near])])
    # the narrow peak as a probability mass (a density at one point is meaningless for
    # a population of nearly exact, very narrow predictive members)
    lo_p, hi_p = v_peak - 0.005, v_peak + 0.005
    peak_true = float(np.mean((vt >= lo_p) & (vt <= hi_p)))
    for name, m in models.items():
        dist = m.predictive_distribution(Xt)
        # histogram of draws from the predictive population (the same bins as the truth):
        # a nearly exact surrogate's population is a sum of very narrow members whose
        # density, drawn on a grid, would be a comb of spikes
        draws = dist.sample(20 * a.n_test, rng)
        ax.hist(draws, bins=edges, density=True, histtype="step", color=colors[name],
                lw=1.4, label=name)
        cdf = np.exp(np.asarray(dist.logcdf(grid), dtype=float))
        ax2.semilogy(grid, cdf, color=colors[name], label=name)
        pred = m.predict(Xt)
        peak = float(np.diff(np.asarray(dist.cdf(np.array([lo_p, hi_p])), dtype=float))[0])
        out["models"][name] = {
            "q2": q2(vt, pred), "rmse": float(np.sqrt(np.mean((pred - vt) ** 2))),
            "ks_distance": ks_distance(dist, vt),
            "narrow_peak_mass": peak, "narrow_peak_ratio": peak / peak_true,
        }
    out["narrow_peak"] = {"speed": v_peak, "window": [lo_p, hi_p], "truth_mass": peak_true}
    ax.set_xlabel("flutter speed [deck units]")
    ax.set_ylabel("density")
    ax.set_title("Population flutter-speed density: the narrow second peak")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(a.out_dir / "switch_density.png", dpi=120)
    plt.close(fig)
    ax2.set_xlim(grid[0], 1.1)
    ax2.set_ylim(1e-5, 1.0)
    ax2.set_xlabel("flutter speed [deck units]")
    ax2.set_ylabel("CDF")
    ax2.set_title("Population CDF, low tail")
    ax2.legend(fontsize=8)
    fig2.tight_layout()
    fig2.savefig(a.out_dir / "switch_cdf_tail.png", dpi=120)
    plt.close(fig2)

    print(f"{a.n_train} training runs, {a.n_test} held-out runs (fit {t_fit:.1f} s)")
    print(f"narrow peak: held-out mass {peak_true:.4f} within +-0.005 of {v_peak:.4f}")
    print(f"{'model':22s}{'Q2':>9s}{'RMSE':>10s}{'KS':>9s}{'peak/true':>11s}")
    for name, r in out["models"].items():
        print(f"{name:22s}{r['q2']:9.4f}{r['rmse']:10.5f}{r['ks_distance']:9.4f}"
              f"{r['narrow_peak_ratio']:11.3f}")
    write_json(a.out_dir / "switch.json", out)
    print(f"wrote {a.out_dir}/switch_slice.png, switch_density.png, switch_cdf_tail.png, "
          "switch.json")


if __name__ == "__main__":
    main()
