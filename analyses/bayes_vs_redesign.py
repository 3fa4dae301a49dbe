"""Bayesian model vs the redesign Monte Carlo: one flight test, or the five design cases.

    python analyses/bayes_vs_redesign.py --case metal_unconservative \
        --out out/bayes_vs_redesign.json
    python analyses/bayes_vs_redesign.py --five-cases --replicates 20 --jobs 2 \
        --out out/bayes_vs_redesign_cases.json

The first writes the JSON and a PNG next to it (``<stem>.png``): how one passing test
moves a fleet's POF (:func:`flutterrisk.bayes.compare.one_test_comparison`). The second
(:func:`flutterrisk.bayes.compare.five_case_comparison`) gives each fleet's whole
design history (test on design d, redesign by 1 / X_m, test on design d + 1, ...) to
the Bayesian model and shows, per design case, the Monte Carlo flight-tested population
and the Bayesian posterior predictive of the same certified fleets side by side (bands
over replicates), plus a PyMC check on the first fleets of one population.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from flutterrisk.bayes.compare import (
    five_case_comparison,
    one_test_comparison,
    plot_one_test_comparison,
)


def _five_cases(a: argparse.Namespace) -> int:
    res = five_case_comparison(a.fleets, a.aircraft, a.replicates, a.seed, a.pymc_fleets,
                               n_jobs=a.jobs)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_name(a.out.name + ".tmp")
    tmp.write_text(json.dumps(res.to_dict(), indent=1) + "\n")
    tmp.replace(a.out)
    s = res.settings
    print(f"{s['fleets']} fleets x {s['aircraft']} aircraft, {s['replicates']} replicates; "
          "mean [5 %, 95 %] over the replicates")
    for name, row in res.cases.items():
        for stage, label in (("analysis_only", "analysis only"),
                             ("flight_tested", "MC flight-tested"),
                             ("bayes_flight_tested", "Bayes, same fleets")):
            b = row[stage]
            cells = [f"{q.replace('pof_flaps_', 'POF ')} {b[q]['mean']:.3e} "
                     f"[{b[q]['q05']:.2e}, {b[q]['q95']:.2e}]"
                     for q in ("pof_flaps_retracted", "pof_flaps_extended")]
            print(f"  {name:26s} {label:18s} mean {b['mean']['mean']:.4f} COV "
                  f"{100 * b['cov']['mean']:.2f} %; " + "; ".join(cells))
        if "pymc_check" in row:
            c = row["pymc_check"]
            d = c["diagnostics"]
            print(f"  {'':26s} PyMC, {s['pymc_fleets']} fleets ({c['redesigned_fleets']} "
                  f"redesigned): POF retracted {c['flaps_retracted']['pymc_mean']:.3e} +- "
                  f"{c['flaps_retracted']['pymc_mcse']:.1e} (grid "
                  f"{c['flaps_retracted']['grid_mean']:.3e}, MC "
                  f"{c['flaps_retracted']['mc_mean']:.3e}); extended "
                  f"{c['flaps_extended']['pymc_mean']:.3e} (grid "
                  f"{c['flaps_extended']['grid_mean']:.3e}); r_hat {d['max_rhat']:.4f}, "
                  f"divergences {d['divergences']}")
    print(f"wrote {a.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="metal_unconservative")
    p.add_argument("--fleets", type=int, default=20_000)
    p.add_argument("--aircraft", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--pymc-at", type=float, default=1.02,
                   help="measured value for the PyMC check (negative: skip)")
    p.add_argument("--out", type=Path, default=None,
                   help="JSON (default out/bayes_vs_redesign[_cases].json)")
    p.add_argument("--five-cases", action="store_true",
                   help="the five design cases with redesign histories")
    p.add_argument("--replicates", type=int, default=20, help="(five cases) replicates")
    p.add_argument("--pymc-fleets", type=int, default=20,
                   help="(five cases) fleets in the PyMC check (0: skip)")
    p.add_argument("--jobs", type=int, default=1, help="(five cases) joblib workers")
    a = p.parse_args(argv)
    if a.five_cases:
        if "--fleets" not in (argv or sys.argv):
            a.fleets = 100
        a.out = a.out or Path("out/bayes_vs_redesign_cases.json")
        return _five_cases(a)
    a.out = a.out or Path("out/bayes_vs_redesign.json")
    res = one_test_comparison(a.case, a.fleets, a.aircraft, a.seed,
                              pymc_at=None if a.pymc_at < 0 else a.pymc_at)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(res.to_dict(), indent=1) + "\n")
    plot_one_test_comparison(res, a.out.with_suffix(".png"))
    print(f"case {res.case}: {100 * res.first_pass_fraction:.1f} % of fleets pass "
          "their first flight test")
    for key in ("flaps_retracted", "flaps_extended"):
        mc = res.mc[key]
        print(f"  {key}: prior POF {res.prior_pof[key]:.3e}; MC flight-tested "
              f"{mc['flight_tested']:.3e} (first-pass fleets {mc['first_pass_fleets']:.3e}, "
              f"redesigned {mc['redesigned_fleets']:.3e})")
    print(f"  {'X_m bin':13s} {'fleets':>6s} {'MC POF':>10s} {'+-se':>9s} {'Bayes POF':>10s}")
    for b in res.bins:
        r = b["flaps_retracted"]
        print(f"  {b['x_m_low']:.2f}-{b['x_m_high']:.2f}    {b['n_fleets']:6d} "
              f"{r['mc_mean']:10.3e} {r['mc_se']:9.1e} {r['bayes_mean']:10.3e}")
    if res.pymc_check is not None:
        c = res.pymc_check
        print(f"  PyMC at X_m = {c['x_m']}: Y {c['pymc']['y_mean']:.4f} +- "
              f"{c['pymc']['y_sd']:.4f} (grid {c['grid']['y_mean']:.4f} +- "
              f"{c['grid']['y_sd']:.4f}); POF retracted "
              f"{c['pymc']['flaps_retracted']['mean']:.3e} "
              f"(grid {c['grid']['flaps_retracted']['mean']:.3e}); diagnostics "
              f"{'met' if c['diagnostics']['passed'] else 'NOT met'}")
    print(f"wrote {a.out} and {a.out.with_suffix('.png')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
