#!/usr/bin/env python
"""Posterior life POF of a fleet from synthetic maintenance records and hit/miss data.

1. A synthetic fleet with known damage process and instrumental POD
   (``flutterrisk.bayes.life_records.synthetic_records``): ``--aircraft`` aircraft of
   ``--hours`` FH each, 12 m^2 torsion-box skin, instrumental (ultrasonic) inspection
   every 6,000 FH (POD unknown to the analyst) and detailed visual every 1,500 FH
   (POD known); the truth: holes 8e-7 /m^2/FH with mean excess size 12 mm,
   delaminations 3e-6 /m^2/FH with 30 mm, instrumental POD log-logistic a50 = 14 mm,
   slope 2.2. Plus ``--hit-miss`` hit/miss trials of the instrumental method
   (``flutterrisk.bayes.life_pod.synthetic_hit_miss``).
2. The joint PyMC model (``build_joint_life_model``: damage rates, size scales and the
   instrumental POD, detection censoring included), priors centred on the assumed
   defaults of ``flutterrisk.life.model``; NUTS with ArviZ diagnostics.
3. ``--pof-draws`` posterior draws pushed through the life Monte Carlo
   (``posterior_life_pof``, conditional estimator, ``--lives`` lives each) for the
   default life (60,000 FH, pre-flight visual, instrumental every
   ``--interval`` FH, margin ``--margin``): the posterior predictive life POF with its
   credible interval, beside the POF at the prior centres (the assumed defaults) and
   at the truth.

Writes ``life_posterior.json`` (flutterrisk.jsonio), ``life_posterior.csv`` (one row
per posterior draw: parameters and life POF), the records and hit/miss tables as CSV,
and ``life_posterior.png`` to ``--out-dir``.

Usage::

    python analyses/life_posterior.py --aircraft 60 --pof-draws 40 --lives 200000 \
        --out-dir out/life_posterior
"""

from __future__ import annotations

import argparse
import csv
import math
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from flutterrisk.bayes.diagnostics import diagnose
from flutterrisk.bayes.life_model import posterior_life_pof
from flutterrisk.bayes.life_pod import build_joint_life_model, synthetic_hit_miss
from flutterrisk.bayes.life_records import TrueDamageProcess, synthetic_records
from flutterrisk.jsonio import write_json
from flutterrisk.life.model import (
    INSTRUMENTAL_POD,
    Inspection,
    PODCurve,
    default_damage_types,
    visual_inspection,
)
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives

TRUTH = TrueDamageProcess(rate={"hole": 8e-7, "delamination": 3e-6},
                          size_scale={"hole": 12.0, "delamination": 30.0},
                          size_threshold={"hole": 5.0, "delamination": 5.0})
TRUE_POD = PODCurve.from_slope(14.0, 2.2)
VISUAL_DETAILED = PODCurve(40.0, 0.4, "probit")
SCHEDULE = {"instrumental": 6000.0, "detailed_visual": 1500.0}


def life_config(margin: float, interval: float, pod: PODCurve,
                types: tuple | None = None) -> LifeConfig:
    """The life studied: pre-flight visual + instrumental every ``interval`` FH."""
    return LifeConfig(margin=margin,
                      damage_types=types if types is not None else default_damage_types(),
                      inspections=(visual_inspection(2.0),
                                   Inspection("instrumental", pod, interval=interval)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--aircraft", type=int, default=60, help="aircraft in the fleet")
    ap.add_argument("--hours", type=float, default=30_000.0, help="FH flown per aircraft")
    ap.add_argument("--hit-miss", type=int, default=200, help="hit/miss trials")
    ap.add_argument("--draws", type=int, default=1000, help="NUTS draws per chain")
    ap.add_argument("--tune", type=int, default=700, help="NUTS tuning steps")
    ap.add_argument("--chains", type=int, default=2)
    ap.add_argument("--pof-draws", type=int, default=40,
                    help="posterior draws pushed through the life Monte Carlo")
    ap.add_argument("--lives", type=int, default=200_000, help="lives per draw")
    ap.add_argument("--margin", type=float, default=1.15, help="design margin factor m")
    ap.add_argument("--interval", type=float, default=12_000.0,
                    help="instrumental inspection interval of the life (FH)")
    ap.add_argument("--rate-factor", type=float, default=2.0, help="IS factor on rates")
    ap.add_argument("--size-factor", type=float, default=3.0, help="IS factor on size scale")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=2027)
    ap.add_argument("--out-dir", "--out", dest="out_dir", default="out/life_posterior")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    pods_true = {"instrumental": TRUE_POD, "detailed_visual": VISUAL_DETAILED}
    rec = synthetic_records(TRUTH, pods_true, SCHEDULE, n_aircraft=args.aircraft,
                            hours=args.hours, rng=args.seed)
    hm = synthetic_hit_miss({"instrumental": TRUE_POD}, args.hit_miss, rng=args.seed + 1)
    rec.to_csv(out)
    hm.to_csv(out / "hit_miss.csv")
    print(f"records: {len(rec.inspections)} inspections, {len(rec.findings)} findings; "
          f"{len(hm.table)} hit/miss trials ({int(hm.table['hit'].sum())} hits)", flush=True)

    import pymc as pm

    types = default_damage_types()
    prior_pods = {"instrumental": INSTRUMENTAL_POD, "detailed_visual": VISUAL_DETAILED}
    m = build_joint_life_model(rec, types, prior_pods, ["instrumental"], hit_miss=hm)
    with m:
        idata = pm.sample(draws=args.draws, tune=args.tune, chains=args.chains, cores=1,
                          random_seed=args.seed, progressbar=False,
                          compute_convergence_checks=False, nuts_sampler="pymc")
    names = [v.name for v in m.free_RVs]
    diag = diagnose(idata, var_names=names)
    print(f"NUTS: max r_hat {diag.max_rhat:.4f}, min ESS bulk {diag.min_ess_bulk:.0f}, "
          f"tail {diag.min_ess_tail:.0f}, divergences {diag.divergences}", flush=True)
    post = idata.posterior
    summary_params = {}
    truth_vals = {"rate_hole": TRUTH.rate["hole"], "rate_delamination":
                  TRUTH.rate["delamination"], "size_scale_hole": TRUTH.size_scale["hole"],
                  "size_scale_delamination": TRUTH.size_scale["delamination"],
                  "a50": TRUE_POD.a50, "slope": 1.0 / TRUE_POD.sigma}
    for var, true in truth_vals.items():
        x = np.asarray(post[var].values).ravel()
        summary_params[var] = {"truth": true, "mean": float(x.mean()),
                               "q05": float(np.quantile(x, 0.05)),
                               "q95": float(np.quantile(x, 0.95))}
        print(f"  {var:24s} truth {true:.4g}  posterior {x.mean():.4g} "
              f"[{np.quantile(x, 0.05):.4g}, {np.quantile(x, 0.95):.4g}]", flush=True)

    imp = ImportanceSampling(args.rate_factor, args.size_factor)
    cfg = life_config(args.margin, args.interval, INSTRUMENTAL_POD)
    res = posterior_life_pof(idata, cfg, n_draws=args.pof_draws, n_lives=args.lives,
                             rng=args.seed, importance=imp, workers=args.workers)
    true_types = tuple(replace(t, rate=TRUTH.rate[t.name], size_scale=TRUTH.size_scale[t.name])
                       for t in types)
    ref = {}
    for label, c in (("prior_centres", cfg),
                     ("truth", life_config(args.margin, args.interval, TRUE_POD, true_types))):
        ds = simulate_lives(c, args.lives * 4, rng=args.seed + 7, estimator="conditional",
                            importance=imp, workers=args.workers)
        ref[label] = {"pof": float(ds.pof[0]), "pof_se": float(ds.pof_se[0])}
    print(f"life POF: posterior predictive {res.mean:.3e} (90 % credible "
          f"[{res.interval[0]:.3e}, {res.interval[1]:.3e}], between-draw sd "
          f"{res.between_draw_sd:.2e}, mean MC se {res.mean_mc_se:.2e}); at the truth "
          f"{ref['truth']['pof']:.3e}; at the assumed defaults "
          f"{ref['prior_centres']['pof']:.3e}", flush=True)

    rows = [{**d, "pof": p, "pof_se": s} for d, p, s in
            zip(res.draws, res.pof_draws, res.pof_se_draws, strict=True)]
    with open(out / "life_posterior.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    write_json(out / "life_posterior.json", {
        "fleet": {"aircraft": args.aircraft, "hours": args.hours,
                  "inspections": len(rec.inspections), "findings": len(rec.findings),
                  "hit_miss_trials": len(hm.table), "schedule_fh": SCHEDULE},
        "truth": truth_vals, "parameters": summary_params,
        "nuts": {"draws": args.draws, "tune": args.tune, "chains": args.chains,
                 "diagnostics": diag.to_dict()},
        "life": {"margin": args.margin, "life_hours": cfg.life_hours,
                 "instrumental_interval_fh": args.interval, "lives_per_draw": args.lives,
                 "importance": {"rate_factor": args.rate_factor,
                                "size_factor": args.size_factor}},
        "posterior_life_pof": {k: v for k, v in res.to_dict().items() if k != "draws"},
        "reference_pof": ref, "elapsed_s": time.perf_counter() - t0})

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    p = np.asarray(res.pof_draws)
    ax[0].hist(np.log10(p), bins=max(5, int(math.sqrt(p.size))), color="0.7",
               label="posterior draws")
    for label, c, ls in (("truth", "g", "-"), ("prior_centres", "r", "--")):
        ax[0].axvline(math.log10(ref[label]["pof"]), color=c, ls=ls,
                      label=label.replace("_", " "))
    for q in res.interval:
        ax[0].axvline(math.log10(q), color="b", ls=":")
    ax[0].axvline(math.log10(res.mean), color="b", label="posterior predictive mean")
    ax[0].set_xlabel("log10 life POF")
    ax[0].set_ylabel("draws")
    ax[0].legend(fontsize=7)
    a50 = np.asarray(post["a50"].values).ravel()
    slope = np.asarray(post["slope"].values).ravel()
    ax[1].plot(a50, slope, ".", ms=2, alpha=0.4, label="posterior")
    ax[1].plot(TRUE_POD.a50, 1 / TRUE_POD.sigma, "g*", ms=12, label="truth")
    ax[1].plot(INSTRUMENTAL_POD.a50, 1 / INSTRUMENTAL_POD.sigma, "r^", ms=8,
               label="prior centre")
    ax[1].set_xlabel("instrumental a50 (mm)")
    ax[1].set_ylabel("slope (1/ln mm)")
    ax[1].legend(fontsize=7)
    fig.suptitle(f"Posterior life POF, {args.aircraft} aircraft x {args.hours:.0f} FH, "
                 f"m = {args.margin}")
    fig.tight_layout()
    fig.savefig(out / "life_posterior.png", dpi=120)
    print(f"wrote {out}/life_posterior.png, .csv, .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
