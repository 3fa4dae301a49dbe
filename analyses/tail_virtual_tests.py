#!/usr/bin/env python
"""Virtual tests of the composite tail: flutter-speed distributions with and without damage.

Runs (or resumes) experiments on a tail deck (default ``models/tail/tail2.bdf``,
tail-gen 2; ``--model models/tail/tail.bdf`` for tail-gen 1.1) through
:func:`flutterrisk.virtual_tests.sample.sample_virtual_tests`:

1. ``--n`` undamaged variants (METHOD.md sec. 6 scatter);
2. the damage sweep: for every size of ``--damage-sizes`` and type of
   ``--damage-types``, ``--n-damaged`` variants with that damage at a random
   torsion-box skin element (METHOD.md sec. 7), and for every size of
   ``--zone-sizes`` the same restricted to the lowest ``--zone`` fraction of the
   box's height (the root, the most strained part of the clamped box); every run is
   paired with the undamaged run of the same index (same random fields);
3. the elasticity of the nominal flutter speed to each random-field group
   (:func:`group_elasticities`).

For each: the empirical CDF and a histogram of the normalised flutter speed
``V_f / V_D`` coloured by flutter mechanism (PNG), mean and COV overall and per
mechanism, and the first-order second-moment (FOSM) estimate: ``V_f`` and its
gradient with respect to the named standard-normal features at the mean point (forward
differences of step ``--fd-step``), ``Var = sum (dV/dz_i)^2`` -- the linearised
estimate METHOD.md sec. 4 says fails where the mechanism switches. The FOSM normal CDF
is drawn on the CDF plot. Both experiments draw run ``i``'s random fields from the same
stream, so the damage effect is also given run by run (paired differences). Everything
is written to ``--out-dir`` with a ``summary.json``.

Usage (the issue-10 study, 2 x 2000 runs and the sweep)::

    python analyses/tail_virtual_tests.py --n 2000 --n-damaged 2000 --workers 2 \
        --out-dir out/tail_vt_gen2 --summary-dir docs/results/tail_virtual_tests_gen2
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from flutterrisk.settings import REPO_ROOT


def fosm(evaluator, fd_step: float, which: str = "means") -> dict:
    """FOSM estimate at the mean point of the named features (residual fields zero).

    ``which="means"``: derivatives for the panel-mean and bush features only (the
    panel-level scatter; element-level KL and lumped-mass terms are left out, which
    under-estimates the variance); ``"all"``: every named feature.
    """
    from flutterrisk.reliability.fosm import fosm as fosm_moments

    names = evaluator.field_model.feature_names
    nf = len(names)
    t0 = time.perf_counter()
    use = [i for i, n in enumerate(names)
           if which == "all" or n.endswith(".mean") or n.split(".")[1] == "k"]
    runs = []

    def v_f(x):
        z = np.zeros(nf)
        z[use] = x
        runs.append(evaluator.evaluate_features(z))
        return runs[-1].flutter_speed

    # standard-normal features: mean 0, SD 1, forward step fd_step (one run per feature)
    res = fosm_moments(v_f, np.zeros(len(use)), np.ones(len(use)), rel_step=fd_step,
                       scheme="forward")
    r0, v0 = runs[0], res.mean  # the mean point is evaluated first
    grad = np.zeros(nf)
    grad[use] = res.gradient
    # a perturbed run without flutter (NaN) is left out of the variance
    sd = res.std if np.isfinite(res.std) else float(np.sqrt(np.nansum(grad**2)))
    order = np.argsort(-np.abs(np.nan_to_num(grad)))[:10]
    return {"mean": float(v0), "std": sd, "cov": sd / v0 if v0 else float("nan"),
            "mechanism": r0.mechanism_class, "n_evaluations": len(use) + 1,
            "features_differentiated": which,
            "seconds": time.perf_counter() - t0,
            "largest_sensitivities": {evaluator.field_model.feature_names[i]: float(grad[i])
                                      for i in order}}


def paired_damage_effect(undamaged, damaged) -> dict:
    """Damage effect run by run: both experiments draw run ``i``'s random fields from the
    same ``(seed, i)`` stream before the damage, so run ``i`` differs only by its damage.

    Returns the relative change ``V_dam / V_undam - 1`` (mean, SD, extremes), the
    largest drop with its element, and how many runs changed mechanism class.
    """
    common = np.intersect1d(undamaged["run"].values, damaged["run"].values)
    u = undamaged.sel(run=common)
    d = damaged.sel(run=common)
    vu = u["flutter_speed"].values
    vd = d["flutter_speed"].values
    ok = np.isfinite(vu) & np.isfinite(vd)
    if not ok.any():
        return {"n": 0}
    r = vd[ok] / vu[ok] - 1.0
    names = [str(x) for x in d["feature"].values]
    elem = d["features"].values[ok][:, names.index("damage.element")] \
        if "damage.element" in names else np.full(r.size, np.nan)
    i = int(np.argmin(r))
    switched = (u["mechanism_class"].values.astype(str)[ok]
                != d["mechanism_class"].values.astype(str)[ok])
    return {"n": int(ok.sum()), "mean": float(r.mean()), "sd": float(r.std(ddof=1)),
            "min": float(r.min()), "max": float(r.max()),
            "largest_drop_element": int(elem[i]) if np.isfinite(elem[i]) else None,
            "mechanism_switches": int(switched.sum())}


def plot(ds, v_dive: float, title: str, path: Path, fosm_est: dict | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.stats import norm

    v = ds["flutter_speed"].values / v_dive
    cls = ds["mechanism_class"].values.astype(str)
    ok = np.isfinite(v)
    classes = sorted(set(cls[ok]))
    colors = dict(zip(classes, ["tab:blue", "tab:orange", "tab:green", "tab:red"]))
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.2))
    xs = np.sort(v[ok])
    ps = (np.arange(1, xs.size + 1) - 0.5) / xs.size
    cs = np.array([colors[c] for c in cls[ok][np.argsort(v[ok])]])
    a1.scatter(xs, ps, c=cs, s=4)
    if fosm_est is not None and np.isfinite(fosm_est["std"]) and fosm_est["std"] > 0:
        grid = np.linspace(xs.min(), xs.max(), 200)
        a1.plot(grid, norm.cdf(grid, fosm_est["mean"] / v_dive, fosm_est["std"] / v_dive),
                "k--", lw=1, label="FOSM (normal)")
        a1.legend(loc="lower right")
    a1.set_xlabel("V_f / V_D")
    a1.set_ylabel("empirical CDF")
    a1.grid(alpha=0.3)
    bins = np.linspace(xs.min(), xs.max(), 50)
    a2.hist([v[ok & (cls == c)] for c in classes], bins=bins, stacked=True,
            color=[colors[c] for c in classes], label=[f"{c} ({np.sum(ok & (cls == c))})"
                                                        for c in classes])
    a2.set_xlabel("V_f / V_D")
    a2.set_ylabel("runs")
    a2.legend()
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)



#: random-field groups of the elasticity table: (label, panel kind, name filter, props)
GROUPS: tuple[tuple[str, str, str, tuple[str, ...]], ...] = (
    ("skins t", "shell", "skin", ("t",)),
    ("skins G11", "shell", "skin", ("g11",)),
    ("skins G22", "shell", "skin", ("g22",)),
    ("skins G12", "shell", "skin", ("g12",)),
    ("ribs (t, G)", "shell", "rib", ("t", "g11", "g22", "g12")),
    ("spar webs (t, G)", "shear", "", ("t", "g12")),
    ("caps (A, E)", "bar", "", ("area", "e")),
    ("stringers, rib caps (A, E)", "rod", "", ("area", "e")),
    ("lumped masses", "conm2", "", ("mass",)),
    ("hinges", "pbush", "hinges", ("k",)),
    ("actuators", "pbush", "actuator", ("k",)),
)


def group_elasticities(evaluator, step: float = 1.0) -> list[dict]:
    """Elasticity ``d ln V_f / d ln p`` of the flutter speed to each random-field group.

    For group ``g`` every panel-level feature ``<panel>.<prop>.mean`` (for the lumped
    masses and bushes, which scatter per element, every element feature) of its panels
    is raised by ``step`` standard deviations at once, the field rebuilt with the
    residual at zero; ``delta_g`` is the mean change of ``ln(factor)`` over the group's
    elements and ``e_g = (ln V_1 - ln V_0) / delta_g``. The first-order COV
    contribution ``|e_g| COV_g`` uses the group's COV of the mean factor over its
    independent panels, ``COV_g = COV_panel / sqrt(n_panels)`` (element-level scatter
    averages out over the many elements of a panel), or ``COV_element / sqrt(n)`` for
    per-element groups.
    """
    fm = evaluator.field_model
    names = fm.feature_names
    z0 = np.zeros(len(names))
    r0 = evaluator.evaluate_features(z0)
    f0 = fm.field_from_features(z0).factors
    out = []
    for label, kind, filt, props in GROUPS:
        panels = [p for p, _ in {(k[0], k[1]) for k in f0}
                  if fm.panel(p).kind == kind and filt in p]
        keys = [k for k in f0 if k[0] in panels and k[1] in props]
        if not keys:
            continue
        z = z0.copy()
        for i, n in enumerate(names):
            parts = n.split(".")
            if len(parts) >= 3 and parts[0] in panels and parts[1] in props \
                    and (parts[2] == "mean" or parts[2].isdigit()):
                z[i] += step
        f1 = fm.field_from_features(z).factors
        delta = float(np.mean(np.concatenate([np.log(f1[k]) - np.log(f0[k]) for k in keys])))
        if delta == 0:
            continue
        r1 = evaluator.evaluate_features(z)
        e = math.log(r1.flutter_speed / r0.flutter_speed) / delta
        n_el = sum(f0[k].size for k in keys)
        if kind in ("conm2", "pbush"):
            cov_g = 0.02 / math.sqrt(max(n_el, 1))
        else:
            cov_p = 0.05 if any(p in ("g11", "g22", "g12") for p in props) else \
                (0.03 if "t" in props else 0.02)
            cov_g = cov_p / math.sqrt(len({k[0] for k in keys}))
        out.append({"group": label, "elasticity": e, "delta_ln_factor": delta,
                    "n_panels": len({k[0] for k in keys}), "n_elements": int(n_el),
                    "cov_group_mean": cov_g, "cov_contribution": abs(e) * cov_g,
                    "class_at_plus": r1.mechanism_class, "class_at_nominal": r0.mechanism_class})
    return out


def sweep_row(label: str, size_mm: float, kind: str, undamaged, damaged, v_dive: float) -> dict:
    """One row of the damage-sweep table (mean, COV, paired change, switches)."""
    from flutterrisk.virtual_tests.sample import summarize

    s = summarize(damaged).to_dict()
    pair = paired_damage_effect(undamaged, damaged)
    common = np.intersect1d(undamaged["run"].values, damaged["run"].values)
    u = summarize(undamaged.sel(run=common)).flutter_speed.to_dict()
    return {"experiment": label, "size_mm": size_mm, "type": kind,
            "n": s["flutter_speed"]["n"],
            "mean_vf_vd": s["flutter_speed"]["mean"] / v_dive,
            "cov": s["flutter_speed"]["cov"],
            "undamaged_same_runs": {"n": u["n"], "mean_vf_vd": u["mean"] / v_dive,
                                    "cov": u["cov"]},
            "paired": pair}


def plot_sweep(rows: list[dict], base: dict, changes: dict, path: Path) -> None:
    """Mean and COV of V_f/V_D against damage size, and the paired changes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(14, 4.2))
    for kind, mk in (("hole", "o-"), ("delamination", "s-"), ("zone", "^-"),
                     ("random", "d-")):
        rr = sorted([r for r in rows if r["type"] == kind], key=lambda r: r["size_mm"])
        if not rr:
            continue
        x = [0.0] + [r["size_mm"] for r in rr]
        u0 = rr[0].get("undamaged_same_runs", {"mean_vf_vd": base["mean"],
                                               "cov": base["cov"]})
        a1.plot(x, [u0["mean_vf_vd"]] + [r["mean_vf_vd"] for r in rr], mk, label=kind)
        a2.plot(x, [100 * u0["cov"]] + [100 * r["cov"] for r in rr], mk, label=kind)
    a1.set_xlabel("damage size W_D [mm] (0: the same runs undamaged)")
    a1.set_ylabel("mean V_f / V_D")
    a2.set_xlabel("damage size W_D [mm]")
    a2.set_ylabel("COV of V_f [%]")
    labels = list(changes)
    a3.boxplot([100 * np.asarray(changes[k]) for k in labels], showfliers=True)
    a3.set_xticks(range(1, len(labels) + 1), labels, rotation=60, fontsize=7)
    a3.set_ylabel("paired change V_dam / V_undam - 1 [%]")
    for a in (a1, a2, a3):
        a.grid(alpha=0.3)
    a1.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _paired_changes(undamaged, damaged) -> np.ndarray:
    common = np.intersect1d(undamaged["run"].values, damaged["run"].values)
    vu = undamaged.sel(run=common)["flutter_speed"].values
    vd = damaged.sel(run=common)["flutter_speed"].values
    ok = np.isfinite(vu) & np.isfinite(vd)
    return vd[ok] / vu[ok] - 1.0


def class_summary(ds, v_dive: float) -> dict:
    """Per-class lowest flutter speed (store ``class_flutter_speed``) over V_D."""
    if "class_flutter_speed" not in ds:
        return {}
    out = {}
    for c in ds["mech_class"].values:
        v = ds["class_flutter_speed"].sel(mech_class=c).values / v_dive
        ok = np.isfinite(v)
        out[str(c)] = {"n_found": int(ok.sum()),
                       "mean": float(v[ok].mean()) if ok.any() else None,
                       "cov": float(v[ok].std(ddof=1) / v[ok].mean()) if ok.sum() > 1
                       else None}
    return out


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, default=REPO_ROOT / "models" / "tail" / "tail2.bdf")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--damage-size", default=None,
                    help="one damage size (tail-gen 1.1 study; e.g. 150mm): overrides "
                         "--damage-sizes and --zone-sizes")
    ap.add_argument("--damage-sizes", default="50,100,150,200,300",
                    help="damage sizes of the sweep [mm], comma-separated")
    ap.add_argument("--damage-types", default="hole,delamination")
    ap.add_argument("--zone", type=float, default=1.0 / 3.0,
                    help="height fraction of the critical zone (root of the box)")
    ap.add_argument("--zone-sizes", default="150,300")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--n-freq", type=int, default=10)
    ap.add_argument("--fd-step", type=float, default=0.5)
    ap.add_argument("--no-fosm", action="store_true")
    ap.add_argument("--fosm-features", choices=("means", "all"), default="means")
    ap.add_argument("--no-elasticity", action="store_true")
    ap.add_argument("--n-damaged", type=int, default=None,
                    help="runs of each damaged experiment (default: --n; 0: skip them)")
    ap.add_argument("--out-dir", type=Path, default=REPO_ROOT / "out" / "tail_virtual_tests")
    ap.add_argument("--summary-dir", type=Path, default=None,
                    help="where summary.json and the PNGs go (default: --out-dir)")
    return ap.parse_args(argv)


def _experiments(args: argparse.Namespace) -> list[tuple[str, str, float, str, int]]:
    """``(label, damage spec, size [mm], kind, runs)`` of each experiment, undamaged first."""
    n_dam = args.n if args.n_damaged is None else args.n_damaged
    experiments = [("undamaged", "none", 0.0, "none", args.n)]
    if args.damage_size is not None:
        experiments.append(("damaged", f"size={args.damage_size}", float("nan"), "random",
                            n_dam))
    else:
        for t in [x for x in args.damage_types.split(",") if x]:
            for sz in [float(x) for x in args.damage_sizes.split(",") if x]:
                experiments.append((f"{t}_{sz:g}mm", f"size={sz:g}mm,type={t}", sz, t, n_dam))
        for sz in [float(x) for x in args.zone_sizes.split(",") if x]:
            experiments.append((f"zone_{sz:g}mm", f"size={sz:g}mm,zone={args.zone:.6g}", sz,
                                "zone", n_dam))
    return experiments


def _add_over_vd(s: dict, ds, v_dive: float) -> None:
    """Speeds of an experiment's summary ``s`` over ``V_D`` (in place)."""
    s["v_dive"] = v_dive
    s["speed_kind"] = str(ds.attrs.get("speed_kind", "TAS"))
    s["flutter_speed_over_vd"] = {k: (v / v_dive if k == "mean" else v)
                                  for k, v in s["flutter_speed"].items()}
    s["by_mechanism_over_vd"] = {c: {**st, "mean": st["mean"] / v_dive}
                                 for c, st in s["by_mechanism"].items()}
    s["class_flutter_speed_over_vd"] = class_summary(ds, v_dive)


def _print_experiment(label: str, s: dict, f: dict | None, v_dive: float) -> None:
    fs = s["flutter_speed"]
    print(f"{label}: mean V_f/V_D = {fs['mean'] / v_dive:.4f}, COV {100 * fs['cov']:.2f} %")
    for c, st in s["by_mechanism"].items():
        print(f"   {c}: {st['n']} runs, mean {st['mean'] / v_dive:.4f}, "
              f"COV {100 * st['cov']:.2f} %")
    if f is not None:
        print(f"   FOSM: mean {f['mean'] / v_dive:.4f}, COV {100 * f['cov']:.2f} % "
              f"({f['mechanism']} at the mean point)")
    for e in s.get("elasticities", []):
        print(f"   elasticity {e['group']:28s} {e['elasticity']:+.3f}  "
              f"(COV contribution {100 * e['cov_contribution']:.2f} %)")


def _print_sweep(rows: list[dict]) -> None:
    print("damage sweep: experiment, n, mean V_f/V_D, COV %, paired change mean/SD/min %, "
          "switches")
    for r in rows:
        p = r["paired"]
        if p["n"]:
            print(f"   {r['experiment']:18s} {r['n']:5d} {r['mean_vf_vd']:.4f} "
                  f"{100 * r['cov']:.2f} {100 * p['mean']:+.3f} {100 * p['sd']:.3f} "
                  f"{100 * p['min']:+.3f} {p['mechanism_switches']}")


def _clean(x):
    """``x`` with non-finite floats as None (JSON), through dicts and lists."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_clean(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def main(argv: list[str] | None = None) -> int:
    args = _parse_args(argv)

    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
    from flutterrisk.virtual_tests.sample import sample_virtual_tests, summarize

    args.out_dir.mkdir(parents=True, exist_ok=True)
    sdir = args.summary_dir or args.out_dir
    sdir.mkdir(parents=True, exist_ok=True)
    summary: dict = {"model": str(args.model), "n": args.n, "seed": args.seed}
    experiments = _experiments(args)
    stores = {}
    rows: list[dict] = []
    changes: dict[str, np.ndarray] = {}
    v_dive = float("nan")
    for label, damage, size_mm, kind, n_runs in experiments:
        if n_runs == 0:
            continue
        ev = TailEvaluator(args.model, damage=damage, seed=args.seed, n_freq=args.n_freq)
        v_dive = ev.v_dive
        ds = sample_virtual_tests(n=n_runs, damage=damage, out=args.out_dir / f"runs_{label}.nc",
                                  workers=args.workers, seed=args.seed, evaluator=ev,
                                  n_freq=args.n_freq)
        stores[label] = ds
        s = summarize(ds).to_dict()
        f = None
        if not args.no_fosm and label == "undamaged":
            f = fosm(ev, args.fd_step, args.fosm_features)
            s["fosm"] = f
        _add_over_vd(s, ds, v_dive)
        if label == "undamaged":
            title = f"tail virtual tests, undamaged: {s['flutter_speed']['n']} runs"
            plot(ds, v_dive, title, sdir / "cdf_hist_undamaged.png", f)
            if not args.no_elasticity:
                s["elasticities"] = group_elasticities(ev)
        elif "undamaged" in stores:
            rows.append(sweep_row(label, size_mm, kind, stores["undamaged"], ds, v_dive))
            changes[label] = _paired_changes(stores["undamaged"], ds)
            if args.damage_size is not None:
                plot(ds, v_dive, f"tail virtual tests, {damage}: {s['flutter_speed']['n']} "
                     "runs", sdir / f"cdf_hist_{label}.png", None)
        summary[label] = s
        _print_experiment(label, s, f, v_dive)

    summary["damage_effect_paired"] = {"n": 0}
    if rows:
        summary["damage_sweep"] = rows
        base = summary["undamaged"]["flutter_speed_over_vd"]
        plot_sweep(rows, {"mean": base["mean"], "cov": base["cov"]}, changes,
                   sdir / "damage_sweep.png")
        _print_sweep(rows)
        if args.damage_size is not None:
            summary["damage_effect_paired"] = rows[0]["paired"]

    (sdir / "summary.json").write_text(json.dumps(_clean(summary), indent=2) + "\n")
    print(f"wrote {sdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
