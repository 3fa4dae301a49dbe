#!/usr/bin/env python
"""The shipped tail-gen 2 surrogate against held-out direct solves (issue 11 validation).

Loads ``surrogates/tail2`` (min of hump-linear experts, trained by
``flutterrisk surrogate train``) and an independent held-out run store, fits on the
surrogate's own training runs the single models it replaces, and writes
``summary.json`` and three figures to ``--out-dir``:

- metrics on the held-out runs: mechanism accuracy, Q^2/RMSE per critical mechanism and
  of each mechanism's expert, KS distance of the population CDF (the surrogate's
  predictive population over the held-out inputs against the empirical CDF of their
  direct flutter speeds);
- POF ``P[V_f <= m V_D]`` at margins ``m`` by the surrogate's population distribution
  and by direct Monte Carlo on the held-out runs with its 95 % Wilson interval. Below
  about 1.85 V_D no held-out run fails, so there the direct value is only an upper bound
  (``3 / n``, the rule of three) and the surrogate's far-tail value is the model's;
- the comparison models on the same training runs: a single linear model and a single
  GP (PLS, 6 components) of the critical speed, and the min of plain (untransformed)
  linear experts with the runs without a crossing censored at ``v_max``.

Figures: ``cdf.png`` (population CDFs, direct and models), ``hist.png`` (held-out
histogram and each model's predictive population, same bins: where a single model
smears the narrow bending-torsion shoulder), ``pof.png`` (POF against margin, log
scale). These compare several models; the figures of the shipped surrogate alone
(parity, population, POF with Wilson intervals, per-mechanism experts) are
``flutterrisk surrogate validate surrogates/tail2 HOLD.nc --plot DIR``
(:func:`flutterrisk.surrogates.plots.plot_validation`).

Usage::

    python analyses/surrogate_tail2.py --holdout HOLD.nc --train TRAIN.nc \
        [--surrogate surrogates/tail2] [--out-dir docs/results/surrogate_tail2]

``TRAIN.nc`` must be the surrogate's training store (its SHA-256 is checked against the
card); both stores come from ``flutterrisk sample models/tail/tail2.bdf`` (seeds 11 and
12, see ``surrogates/tail2/README.md``).
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.jsonio import write_json
from flutterrisk.surrogates import OutOfDomainWarning
from flutterrisk.surrogates.artifact import (
    _subset,
    fit_model,
    load_surrogate,
)
from flutterrisk.surrogates.data import from_store, holdout_split
from flutterrisk.surrogates.metrics import validation_metrics, wilson_interval
from flutterrisk.virtual_tests.store import store_sha256

MARGINS = (1.15, 1.3, 1.5, 1.8, 1.85, 1.9, 1.95, 2.0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--holdout", required=True, type=Path)
    p.add_argument("--train", required=True, type=Path)
    p.add_argument("--surrogate", default=Path("surrogates/tail2"), type=Path)
    p.add_argument("--out-dir", default=Path("docs/results/surrogate_tail2"), type=Path)
    p.add_argument("--no-gp", action="store_true", help="skip the single GP (slow)")
    a = p.parse_args()
    warnings.simplefilter("ignore", OutOfDomainWarning)
    art = load_surrogate(a.surrogate)
    card = art.card
    if store_sha256(a.train) != card["training_store_sha256"]:
        raise SystemExit(f"{a.train} is not the surrogate's training store (SHA-256 differs "
                         "from its card)")
    v_max = float(card["v_max"])
    tr_all = from_store(a.train, v_max=v_max)
    te = from_store(a.holdout, v_max=v_max)
    vd = float(tr_all.attrs["v_dive"])
    tr_rows, _ = holdout_split(tr_all.X.shape[0], float(card["holdout"]), card["seed"])
    train = _subset(tr_all, tr_rows)  # the surrogate's own training runs
    models: dict[str, Any] = {"shipped (min of hump-linear experts)": art.model}
    fit_s: dict[str, float] = {}
    for label, kind, opts in (
            ("single linear of V_f", "gp", {"expert": "linear"}),
            ("min of plain linear experts", "min-of-experts", {"expert": "linear"}),
            ("single GP (PLS 6) of V_f", "gp", {"expert": "gp", "reduction": "pls",
                                               "n_components": 6})):
        if a.no_gp and "GP" in label:
            continue
        t0 = time.perf_counter()
        models[label] = fit_model(kind, train, 0, opts)
        fit_s[label] = time.perf_counter() - t0
        print(f"fitted {label} in {fit_s[label]:.1f} s")
    y, fin = te.y, np.isfinite(te.y)
    out: dict[str, Any] = {"surrogate": str(a.surrogate), "holdout": str(a.holdout),
                           "n_holdout": int(y.size), "n_train": int(train.X.shape[0]),
                           "v_dive": vd, "v_max": v_max, "fit_seconds": fit_s,
                           "models": {}}
    k_fail = {m: int(np.sum(y[fin] <= m * vd)) for m in MARGINS}
    out["pof_direct"] = {str(m): {"k": k_fail[m], "n": int(y.size),
                                  "pof": k_fail[m] / y.size,
                                  "ci95": list(wilson_interval(k_fail[m], int(y.size)))}
                         for m in MARGINS}
    dists = {}
    for label, model in models.items():
        met = validation_metrics(model, te.X, y, te.mechanism, v_max)
        dist = model.predictive_distribution(te.X)
        dists[label] = dist
        lp = {str(m): float(dist.logcdf(m * vd)) for m in MARGINS}
        pof = {k: float(np.exp(v)) for k, v in lp.items()}
        out["models"][label] = {"metrics": met.to_dict(), "pof": pof,
                                "log10_pof": {k: v / math.log(10) for k, v in lp.items()}}
        per = met.per_mechanism or {}
        print(f"{label}: accuracy {met.class_accuracy}, KS {met.ks_distance:.4f}, "
              + ", ".join(f"{c} Q2 {v.q2:.4f}" for c, v in per.items()))
    print("POF P[V_f <= m V_D]: direct (95 % CI) | " + " | ".join(models))
    for m in MARGINS:
        d = out["pof_direct"][str(m)]
        print(f"  m = {m:.2f}: {d['pof']:.3g} [{d['ci95'][0]:.2g}, {d['ci95'][1]:.2g}] | "
              + " | ".join(_fmt(out["models"][lbl], m) for lbl in models))
    a.out_dir.mkdir(parents=True, exist_ok=True)
    write_json(a.out_dir / "summary.json", out, what="surrogate validation summary")
    _plots(a.out_dir, y[fin] / vd, dists, vd)


def _fmt(entry: dict[str, Any], m: float) -> str:
    pof, lg = entry["pof"][str(m)], entry["log10_pof"][str(m)]
    return f"{pof:.3g}" if pof > 1e-300 else f"1e{lg:.0f}"


def _plots(out: Path, v: np.ndarray, dists: dict[str, Any], vd: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(v.min() - 0.03, v.max() + 0.03, 600)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.step(np.sort(v), np.arange(1, v.size + 1) / v.size, where="post", color="k",
            lw=2, label=f"direct, {v.size} held-out runs")
    for label, d in dists.items():
        ax.plot(grid, np.exp(d.logcdf(grid * vd)), label=label)
    ax.set_xlabel("V_f / V_D (EAS)")
    ax.set_ylabel("CDF")
    ax.legend(fontsize=8)
    ax.set_title("tail-gen 2: population CDF, held-out runs")
    fig.tight_layout()
    fig.savefig(out / "cdf.png", dpi=120)
    plt.close(fig)

    bins = np.linspace(v.min() - 0.02, v.max() + 0.02, 60)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.hist(v, bins=bins, density=True, color="0.75", label="direct (held-out)")
    rng = np.random.default_rng(0)
    for label, d in dists.items():
        s = d.sample(200_000, rng) / vd
        ax.hist(s[np.isfinite(s)], bins=bins, density=True, histtype="step", lw=1.5,
                label=label)
    ax.set_xlabel("V_f / V_D (EAS)")
    ax.set_ylabel("density")
    ax.legend(fontsize=8)
    ax.set_title("the narrow bending-torsion shoulder at ~2.03 V_D")
    fig.tight_layout()
    fig.savefig(out / "hist.png", dpi=120)
    plt.close(fig)

    m = np.linspace(1.1, 2.05, 200)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for label, d in dists.items():
        ax.semilogy(m, np.exp(d.logcdf(m * vd)), label=label)
    ks = np.array([np.mean(v <= x) for x in m])
    ax.semilogy(m[ks > 0], ks[ks > 0], "k.", ms=3, label="direct (held-out)")
    ax.set_xlabel("margin m")
    ax.set_ylabel("P[V_f <= m V_D]")
    ax.set_ylim(1e-12, 1.5)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "pof.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
