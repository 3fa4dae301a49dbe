"""Flight-test Monte Carlo table (METHOD.md sec. 5) for the five design cases.

    python analyses/table2_flight_tests.py --fleets 100 --aircraft 100 --seed 0 \
        --replicates 200 --bayes-replicates 20 --jobs 2 --out out/table2.json

writes the JSON table (schema of issue 3; with ``--replicates R`` each stage also holds
``"bands": {quantity: {"mean", "q05", "q50", "q95"}}`` over R independent replicates,
seeded by ``numpy.random.SeedSequence(seed).spawn(R)``, run in parallel with joblib;
with ``--bayes-replicates`` the stage ``bayes_flight_tested``: the Bayesian posterior
predictive of each replicate's certified fleets given their simulated test and redesign
histories) and one PNG per case next to it (``<stem>_<case>.png``), then prints the
table. ``--y-spread sd|cov`` selects the systemic-scatter convention of ``Y``:

- ``sd`` (default): METHOD.md's table literally, ``Y ~ N(y_mean, y_std)`` with the
  tabulated SD (0.09; A-basis 0.115). The default because it is the project's stated
  input and the Bayesian model's prior uses the same numbers.
- ``cov``: the source's "9 % COV of the model mean" wording, ``y_std = 0.09 y_mean``
  (0.081 at 0.9; 0.0988 conservative metal; 0.1035 A-basis).

Both readings' prior mean / COV per case are printed (and stored under ``y_spread``).
Thin wrapper over :func:`flutterrisk.reliability.flight_tests.write_flight_test_table`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from flutterrisk.bayes.compare import bayes_population_summary
from flutterrisk.reliability.abasis import abasis_ratio
from flutterrisk.reliability.flight_tests import (
    QUANTITIES,
    flight_test_replicates,
    write_flight_test_table,
)


def _fmt(q: str, v: float) -> str:
    return f"{v:.4f}" if q == "mean" else f"{100 * v:.2f}" if q == "cov" else f"{v:.2e}"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fleets", type=int, default=100, help="N fleets (default 100)")
    p.add_argument("--aircraft", type=int, default=100, help="M aircraft per fleet (100)")
    p.add_argument("--seed", type=int, default=0, help="random seed (0)")
    p.add_argument("--replicates", type=int, default=0,
                   help="R independent replicates for the Monte Carlo bands (0: none)")
    p.add_argument("--bayes-replicates", type=int, default=0,
                   help="replicates of the Bayesian counterpart (0: none; ~0.05 s per "
                        "fleet and case)")
    p.add_argument("--y-spread", choices=("sd", "cov"), default="sd",
                   help="systemic-scatter convention of Y (default sd, METHOD.md)")
    p.add_argument("--jobs", type=int, default=1, help="joblib workers (1)")
    p.add_argument("--out", type=Path, default=Path("out/table2_flight_tests.json"))
    p.add_argument("--no-plots", action="store_true", help="skip the PNG files")
    a = p.parse_args(argv)
    written = write_flight_test_table(a.out, a.fleets, a.aircraft, a.seed,
                                      plots=not a.no_plots, replicates=a.replicates,
                                      y_spread=a.y_spread, n_jobs=a.jobs)
    table = written.to_dict()  # the JSON written (the Bayesian bands are added to it)
    if a.bayes_replicates:
        import json

        b = flight_test_replicates(a.bayes_replicates, a.fleets, a.aircraft, a.seed,
                                   a.y_spread, extra=bayes_population_summary,
                                   n_jobs=a.jobs)
        for name, row in table.items():
            for stage in ("flight_tested", "bayes_flight_tested"):
                row.setdefault("bayes_replicates", {})[stage] = {
                    "bands": b.cases[name].stages[stage].to_dict()["bands"],
                    "replicates": a.bayes_replicates}
        tmp = a.out.with_name(a.out.name + ".tmp")
        tmp.write_text(json.dumps(table, indent=2) + "\n")
        tmp.replace(a.out)
    print(f"N = {a.fleets} fleets x M = {a.aircraft} aircraft, seed {a.seed}, Y scatter "
          f"convention {a.y_spread!r}")
    print(f"{'case':28s} {'':14s} {'mean':>7s} {'COV %':>6s} {'POF retr.':>10s} {'POF ext.':>10s}")
    for name, case in written.cases.items():
        for part, v in (("analysis_only", case.analysis_only),
                        ("flight_tested", case.flight_tested)):
            print(f"{name:28s} {part:14s} {v.mean:7.4f} {100 * v.cov:6.2f} "
                  f"{v.pof_flaps_retracted:10.3e} {v.pof_flaps_extended:10.3e}")
    if a.replicates:
        print(f"\nMonte Carlo error: {a.replicates} replicates; each cell mean [5 %, median, "
              "95 %]")
        for name, case in written.cases.items():
            for part in ("analysis_only", "flight_tested"):
                cells = []
                for q in QUANTITIES:
                    bd = case.bands[part][q]
                    cells.append(f"{q.replace('pof_flaps_', 'POF ')} {_fmt(q, bd.mean)} "
                                 f"[{_fmt(q, bd.q05)}, {_fmt(q, bd.q50)}, "
                                 f"{_fmt(q, bd.q95)}]")
                print(f"{name:26s} {part:14s} " + "; ".join(cells))
        print("\nprior of Y and the analysis-only population (mean of the replicates) under "
              "both conventions:")
        for name, case in written.cases.items():
            parts = []
            assert case.y_spread is not None  # written with replicates
            for conv in ("sd", "cov"):
                y = case.y_spread.readings[conv]
                parts.append(f"{conv}: Y ~ N({y.prior.y_mean:.4g}, {y.prior.y_std:.4g}) (COV "
                             f"{100 * y.prior.y_cov:.1f} %), population mean "
                             f"{y.population_mean.mean:.4f} COV "
                             f"{100 * y.population_cov.mean:.2f} %")
            print(f"  {name:26s} " + " | ".join(parts))
    if a.bayes_replicates:
        print(f"\nBayesian counterpart ({a.bayes_replicates} replicates): flight-tested "
              "population, Monte Carlo vs the posterior predictive of the same fleets")
        for name, row in table.items():
            br = row["bayes_replicates"]
            for stage in ("flight_tested", "bayes_flight_tested"):
                cells = [f"{q.replace('pof_flaps_', 'POF ')} "
                         f"{_fmt(q, br[stage]['bands'][q]['mean'])} "
                         f"[{_fmt(q, br[stage]['bands'][q]['q05'])}, "
                         f"{_fmt(q, br[stage]['bands'][q]['q95'])}]" for q in QUANTITIES]
                print(f"  {name:26s} {stage:20s} " + "; ".join(cells))
    ab = abasis_ratio(0.08)
    print(f"A-basis / mean of a Weibull modulus with COV 8 %: {ab.ratio:.4f} "
          f"({ab.method}); flutter margin sqrt(1/r) = {ab.flutter_margin:.3f}")
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
