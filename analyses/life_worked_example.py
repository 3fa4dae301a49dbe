#!/usr/bin/env python
"""The worked example of formulation 1 (METHOD.md section 8), flaps retracted and extended.

New structure at 1.15 ``V_D``; impact damage at t = 0.4 of the life drops the flutter
speed to 1.075 ``V_D``; undetected until t = 0.6, then repaired, restored only to
1.10 ``V_D``. [E13] gives the POF of each interval and of the life
(``flutterrisk.life.history_pof``, the same as ``flutterrisk life --history``), for
[E7] (flaps retracted, mu = 1, beta = 0.0063) and [E8] (flaps extended, beta = 0.038),
beside the never-damaged and the never-repaired lives. Writes
``life_worked_example.png``, ``.csv`` and ``.json`` to ``--out-dir``.

Usage::

    python analyses/life_worked_example.py --out-dir out/life_worked_example
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from flutterrisk.jsonio import write_json
from flutterrisk.life.history import FLAPS, history_pof, parse_history


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--history", default="0:1.15,0.4:1.075,0.6:1.10",
                    help="start:flutter_speed pairs (fractions of life : V_D units)")
    ap.add_argument("--out-dir", default="out/life_worked_example")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    starts, speeds = parse_history(args.history)
    cases = {
        "history": (starts, speeds),
        "never damaged": (starts[:1], speeds[:1]),
        "never repaired": (starts[:2], speeds[:2]),
    }
    result: dict[str, dict[str, object]] = {}
    rows = []
    for flaps, airspeed in FLAPS.items():
        result[flaps] = {}
        for name, (s, v) in cases.items():
            r = history_pof(s, v, airspeed)
            result[flaps][name] = r.to_dict()
            for iv in r.to_dict()["intervals"]:
                rows.append({"flaps": flaps, "case": name, **iv, "life_pof": r.pof})
            print(f"flaps {flaps:9s} {name:15s} life POF {r.pof:.4e}  intervals "
                  + ", ".join(f"{p:.3e}" for p in r.interval_pof))
    with open(out / "life_worked_example.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    write_json(out / "life_worked_example.json", {
        "history": args.history,
        "airspeed": {k: {"mu": a.mu, "beta": a.beta} for k, a in FLAPS.items()},
        "results": result})

    import matplotlib.pyplot as plt

    h = history_pof(starts, speeds, FLAPS["retracted"])
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    x = [*h.starts, 1.0]
    a1.step(x, [*h.flutter_speeds, h.flutter_speeds[-1]], where="post", color="k")
    a1.axhline(1.15, color="grey", ls=":", label="1.15 V_D")
    a1.set_xlabel("time (fraction of life)")
    a1.set_ylabel("flutter speed / V_D")
    a1.set_title("Worked example history")
    a1.legend()
    labels = [f"[{s:.2g}, {e:.2g})" for s, e in zip(h.starts, h.ends, strict=True)]
    width = 0.38
    for k, flaps in enumerate(FLAPS):
        r = history_pof(starts, speeds, FLAPS[flaps])
        a2.bar([i + (k - 0.5) * width for i in range(len(labels))], r.interval_pof, width,
               label=f"flaps {flaps}: life POF {r.pof:.3e}")
    a2.set_yscale("log")
    a2.set_xticks(range(len(labels)), labels)
    a2.set_ylabel("interval POF [E13]")
    a2.set_title("POF per interval")
    a2.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "life_worked_example.png", dpi=120)
    print(f"wrote {out}/life_worked_example.png, .csv, .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
