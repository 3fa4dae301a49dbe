#!/usr/bin/env python
"""Coverage of the joint damage-process/POD credible intervals over repeated data sets.

``--datasets`` K synthetic fleets, each with its own seed
(``flutterrisk.bayes.life_records.synthetic_records``: ``--aircraft`` aircraft of
``--hours`` FH, 12 m^2 skin, instrumental inspection every 6,000 FH with the true POD
(log-logistic a50 = 14 mm, slope 2.2; unknown to the analyst) and detailed visual every
1,500 FH (known); holes 8e-7 /m^2/FH, mean excess size 12 mm; delaminations 3e-6
/m^2/FH, 30 mm: the truth of ``analyses/life_posterior.py``) plus ``--hit-miss``
hit/miss trials of the instrumental method. Each is fitted with the joint PyMC model
(``flutterrisk.bayes.life_pod.build_joint_life_model``, priors centred on the assumed
defaults, not on the truth) by NUTS, and the equal-tailed ``--level`` posterior interval
of each of the six free parameters (log rate and log size scale per type, log a50, log
slope of the instrumental POD) is checked against the truth.

If the intervals are calibrated, the number of data sets whose interval covers the
truth is Binomial(K, level) for each parameter. The check passes when every
parameter's count is at least the Binomial(K, level) quantile at 0.01 / 6 (one-sided,
Bonferroni over the six parameters: a calibrated model fails with probability <= 1 %);
the pooled count over all 6K intervals is reported beside its binomial expectation
(intervals of one data set are correlated, so the pooled spread is only indicative).

Resumable: the per-data-set results go to ``life_coverage_sets.json`` (rewritten
atomically after each fit); a rerun with the same settings continues where it stopped.
Writes ``life_coverage.json`` (summary, flutterrisk.jsonio), ``life_coverage.csv`` (one
row per data set and parameter) and ``life_coverage.png`` to ``--out-dir``.

Usage::

    python analyses/life_coverage.py --datasets 20 --out-dir out/life_coverage
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from flutterrisk.bayes.diagnostics import diagnose
from flutterrisk.bayes.life_pod import build_joint_life_model, synthetic_hit_miss
from flutterrisk.bayes.life_records import TrueDamageProcess, synthetic_records
from flutterrisk.jsonio import write_json
from flutterrisk.life.model import INSTRUMENTAL_POD, PODCurve, default_damage_types

TRUTH = TrueDamageProcess(rate={"hole": 8e-7, "delamination": 3e-6},
                          size_scale={"hole": 12.0, "delamination": 30.0},
                          size_threshold={"hole": 5.0, "delamination": 5.0})
TRUE_POD = PODCurve.from_slope(14.0, 2.2)
VISUAL_DETAILED = PODCurve(40.0, 0.4, "probit")
SCHEDULE = {"instrumental": 6000.0, "detailed_visual": 1500.0}
#: free parameters of the joint model and their true values (log scale)
PARAMS: dict[str, float] = {
    "log_rate_hole": math.log(TRUTH.rate["hole"]),
    "log_rate_delamination": math.log(TRUTH.rate["delamination"]),
    "log_size_scale_hole": math.log(TRUTH.size_scale["hole"]),
    "log_size_scale_delamination": math.log(TRUTH.size_scale["delamination"]),
    "log_a50": math.log(TRUE_POD.a50),
    "log_slope": math.log(2.2),
}


def fit_one(k: int, args: argparse.Namespace) -> dict[str, Any]:
    """Simulate data set ``k`` and fit it; the interval of every parameter."""
    import pymc as pm

    seed = args.seed + 1000 * k
    pods_true = {"instrumental": TRUE_POD, "detailed_visual": VISUAL_DETAILED}
    rec = synthetic_records(TRUTH, pods_true, SCHEDULE, n_aircraft=args.aircraft,
                            hours=args.hours, rng=seed)
    hm = synthetic_hit_miss({"instrumental": TRUE_POD}, args.hit_miss, rng=seed + 1)
    prior_pods = {"instrumental": INSTRUMENTAL_POD, "detailed_visual": VISUAL_DETAILED}
    m = build_joint_life_model(rec, default_damage_types(), prior_pods, ["instrumental"],
                               hit_miss=hm)
    t0 = time.perf_counter()
    with m:
        idata = pm.sample(draws=args.draws, tune=args.tune, chains=args.chains, cores=1,
                          random_seed=seed, progressbar=False,
                          compute_convergence_checks=False, nuts_sampler="pymc")
    diag = diagnose(idata, var_names=[v.name for v in m.free_RVs])
    a = (1.0 - args.level) / 2.0
    out: dict[str, Any] = {"dataset": k, "seed": seed, "findings": len(rec.findings),
                           "seconds": time.perf_counter() - t0,
                           "max_rhat": float(diag.max_rhat),
                           "min_ess_bulk": float(diag.min_ess_bulk),
                           "divergences": int(diag.divergences), "params": {}}
    for var, true in PARAMS.items():
        x = np.asarray(idata.posterior[var].values, dtype=float).ravel()
        lo, hi = (float(v) for v in np.quantile(x, [a, 1.0 - a]))
        out["params"][var] = {"truth": true, "lo": lo, "hi": hi, "mean": float(x.mean()),
                              "sd": float(x.std()), "covered": bool(lo < true < hi)}
    return out


def summarise(sets: list[dict[str, Any]], level: float) -> dict[str, Any]:
    """Coverage counts, the binomial thresholds and the verdict."""
    K = len(sets)
    alpha = 0.01 / len(PARAMS)
    threshold = int(stats.binom.ppf(alpha, K, level))
    per = {}
    for var in PARAMS:
        c = sum(s["params"][var]["covered"] for s in sets)
        per[var] = {"covered": int(c), "of": K,
                    "p_value_low": float(stats.binom.cdf(c, K, level)),
                    "pass": bool(c >= threshold)}
    pooled = sum(p["covered"] for p in per.values())
    n = K * len(PARAMS)
    return {"datasets": K, "level": level, "per_parameter": per,
            "threshold_per_parameter": threshold,
            "threshold_rule": f"Binomial({K}, {level}) quantile at 0.01/{len(PARAMS)}",
            "pooled": {"covered": int(pooled), "of": n, "expected": n * level,
                       "binomial_sd": math.sqrt(n * level * (1 - level))},
            "max_rhat": max(s["max_rhat"] for s in sets),
            "min_ess_bulk": min(s["min_ess_bulk"] for s in sets),
            "divergences": sum(s["divergences"] for s in sets),
            "pass": all(p["pass"] for p in per.values())}


def plot(sets: list[dict[str, Any]], path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True)
    for ax, var in zip(axes.ravel(), PARAMS, strict=True):
        for s in sets:
            p = s["params"][var]
            col = "tab:blue" if p["covered"] else "tab:red"
            ax.plot([s["dataset"]] * 2, [p["lo"] - p["truth"], p["hi"] - p["truth"]], color=col)
        ax.axhline(0.0, color="k", lw=0.8)
        ax.set_title(var, fontsize=9)
    for ax in axes[1]:
        ax.set_xlabel("data set")
    axes[0, 0].set_ylabel("interval - truth (log)")
    axes[1, 0].set_ylabel("interval - truth (log)")
    fig.suptitle("joint damage/POD model: posterior intervals per synthetic data set "
                 "(red: truth outside)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--datasets", type=int, default=20, help="synthetic data sets K")
    ap.add_argument("--aircraft", type=int, default=30, help="aircraft per fleet")
    ap.add_argument("--hours", type=float, default=30_000.0, help="FH flown per aircraft")
    ap.add_argument("--hit-miss", type=int, default=120, help="hit/miss trials per data set")
    ap.add_argument("--draws", type=int, default=400, help="NUTS draws per chain")
    ap.add_argument("--tune", type=int, default=500, help="NUTS tuning steps")
    ap.add_argument("--chains", type=int, default=2)
    ap.add_argument("--level", type=float, default=0.9, help="credible level")
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--out-dir", "--out", dest="out_dir", default="out/life_coverage")
    args = ap.parse_args(argv)
    if args.datasets < 1 or not 0.0 < args.level < 1.0:
        ap.error("--datasets must be >= 1 and --level in (0, 1)")
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    settings = {k: getattr(args, k) for k in ("aircraft", "hours", "hit_miss", "draws",
                                              "tune", "chains", "level", "seed")}
    state_path = out / "life_coverage_sets.json"
    sets: list[dict[str, Any]] = []
    if state_path.exists():
        prev = json.loads(state_path.read_text())
        if prev.get("settings") == settings:
            sets = [s for s in prev["sets"] if s["dataset"] < args.datasets]
            print(f"resuming: {len(sets)} data sets already fitted", flush=True)
    done = {s["dataset"] for s in sets}
    for k in range(args.datasets):
        if k in done:
            continue
        s = fit_one(k, args)
        sets.append(s)
        write_json(state_path, {"settings": settings, "sets": sets})
        miss = [v for v, p in s["params"].items() if not p["covered"]]
        print(f"data set {k}: {s['findings']} findings, {s['seconds']:.0f} s, r_hat "
              f"{s['max_rhat']:.3f}, divergences {s['divergences']}, truth outside: "
              f"{miss or 'none'}", flush=True)
    sets.sort(key=lambda s: s["dataset"])
    summary = summarise(sets, args.level)
    rows = [{"dataset": s["dataset"], "seed": s["seed"], "parameter": var, **p}
            for s in sets for var, p in s["params"].items()]
    with open(out / "life_coverage.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    write_json(out / "life_coverage.json", {"settings": settings, "summary": summary,
                                            "truth": PARAMS})
    plot(sets, out / "life_coverage.png")
    for var, p in summary["per_parameter"].items():
        print(f"  {var:30s} covered {p['covered']:3d} / {p['of']}  (P[X <= c] "
              f"{p['p_value_low']:.3f})")
    pl = summary["pooled"]
    print(f"  pooled {pl['covered']} / {pl['of']} (expected {pl['expected']:.1f}, sd "
          f"{pl['binomial_sd']:.1f}); threshold per parameter "
          f"{summary['threshold_per_parameter']} ({summary['threshold_rule']}): "
          f"{'PASS' if summary['pass'] else 'FAIL'}")
    print(f"wrote {out}/life_coverage.json, .csv, .png")
    return 0 if summary["pass"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
