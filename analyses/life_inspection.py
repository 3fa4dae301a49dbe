#!/usr/bin/env python
"""Life POF versus instrumental inspection interval: visual-only vs visual + instrumental.

Formulation 2 (``flutterrisk.life.simulate_lives``) on the default fleet (60,000 FH
life, holes and delaminations of the torsion-box skin, sizes doubled, pre-flight
visual every 2 FH flight (latent detectability), repair restoring 80 % of the lost
stiffness with 0.3 kg; all values assumed, see ``flutterrisk.life.model``) at design
margin ``--margin``:

- visual only;
- visual plus a scheduled instrumental (ultrasonic) inspection every ``interval`` FH,
  for each interval of ``--intervals``;
- visual plus a non-uniform instrumental schedule (``--schedule``, e.g. tighter with
  age).

Each point: conditional estimator with importance sampling of arrivals and sizes
(POF with standard error), damages, detections by programme and repairs per life, the
mean fraction of the life below the certification margin 1.15 ``V_D``. Writes
``life_inspection.png``, ``.csv`` and ``.json`` to ``--out-dir``.

Usage::

    python analyses/life_inspection.py --lives 400000 --out-dir out/life_inspection
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import replace
from pathlib import Path

from flutterrisk.jsonio import write_json
from flutterrisk.life.model import INSTRUMENTAL_POD, Inspection, visual_inspection
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives


def run_point(cfg: LifeConfig, label: str, interval: float | None, args: argparse.Namespace,
              seed: int) -> dict[str, object]:
    """One programme: simulate and summarise."""
    ds = simulate_lives(cfg, args.lives, rng=seed, estimator="conditional",
                        importance=ImportanceSampling(args.rate_factor, args.size_factor),
                        workers=args.workers)
    det = {f"detections_{i}": float(ds.detections.sel(inspection=i).sum())
           for i in ds.inspection.values}
    return {"programme": label, "instrumental_interval_fh": interval,
            "pof": float(ds.pof[0]), "pof_se": float(ds.pof_se[0]),
            "damages_per_life": float(ds.damages.sum()),
            "repairs_per_life": float(ds.repairs.sum()),
            "detections_visual": det.get("detections_visual", 0.0),
            "detections_instrumental": det.get("detections_instrumental", 0.0),
            "time_below_margin": float(ds.time_below), "p_below_margin": float(ds.p_below)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--intervals", default="1500,3000,6000,12000,20000,30000",
                    help="comma-separated instrumental intervals (flight hours)")
    ap.add_argument("--schedule", default="24000,40000,48000,54000,58000",
                    help="a non-uniform instrumental schedule (flight hours); '' for none")
    ap.add_argument("--margin", type=float, default=1.15, help="design margin factor m")
    ap.add_argument("--lives", type=int, default=400_000, help="lives per point")
    ap.add_argument("--rate-factor", type=float, default=2.0, help="IS factor on rates")
    ap.add_argument("--size-factor", type=float, default=3.0, help="IS factor on size scale")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=2027)
    ap.add_argument("--out-dir", default="out/life_inspection")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    visual = visual_inspection(2.0)
    base = LifeConfig(margin=args.margin, inspections=(visual,))
    rows = [run_point(base, "visual only", None, args, args.seed)]
    print(f"visual only: POF {rows[0]['pof']:.3e} +- {rows[0]['pof_se']:.1e}", flush=True)
    intervals = [float(x) for x in args.intervals.split(",") if x.strip()]
    for k, iv in enumerate(intervals):
        cfg = replace(base, inspections=(visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                            interval=iv)))
        rows.append(run_point(cfg, "visual + instrumental", iv, args, args.seed + 1 + k))
        print(f"instrumental every {iv:7.0f} FH: POF {rows[-1]['pof']:.3e} +- "
              f"{rows[-1]['pof_se']:.1e}", flush=True)
    if args.schedule.strip():
        times = tuple(float(x) for x in args.schedule.split(","))
        cfg = replace(base, inspections=(visual, Inspection("instrumental", INSTRUMENTAL_POD,
                                                            times=times)))
        rows.append(run_point(cfg, f"visual + instrumental at {list(times)} FH", None, args,
                              args.seed + 99))
        print(f"non-uniform schedule {times}: POF {rows[-1]['pof']:.3e} +- "
              f"{rows[-1]['pof_se']:.1e}", flush=True)
    with open(out / "life_inspection.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    write_json(out / "life_inspection.json", {
        "margin": args.margin, "lives_per_point": args.lives,
        "importance": {"rate_factor": args.rate_factor, "size_factor": args.size_factor},
        "rows": rows})

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    per = [r for r in rows if r["instrumental_interval_fh"] is not None]
    x = [r["instrumental_interval_fh"] for r in per]
    ax.errorbar(x, [r["pof"] for r in per], yerr=[2 * float(r["pof_se"]) for r in per],  # type: ignore[arg-type]
                fmt="b-o", capsize=3, label="visual + instrumental (+-2 SE)")
    v = rows[0]
    ax.axhline(float(v["pof"]), color="r", ls="--", label="visual only")  # type: ignore[arg-type]
    ax.axhspan(float(v["pof"]) - 2 * float(v["pof_se"]), float(v["pof"])  # type: ignore[arg-type]
               + 2 * float(v["pof_se"]), color="r", alpha=0.15)  # type: ignore[arg-type]
    if args.schedule.strip():
        ax.axhline(float(rows[-1]["pof"]), color="g", ls=":",  # type: ignore[arg-type]
                   label="visual + non-uniform instrumental")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("instrumental inspection interval (flight hours)")
    ax.set_ylabel("life POF")
    ax.set_title(f"Life POF vs inspection interval (m = {args.margin})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "life_inspection.png", dpi=120)
    print(f"wrote {out}/life_inspection.png, .csv, .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
