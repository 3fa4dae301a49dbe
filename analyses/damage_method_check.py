"""Tail-gen 2 against METHOD.md sec. 7 and 8 (issue 23, sec. 5): measured, not tuned.

    python analyses/damage_method_check.py --undamaged U.nc --single S.nc \
        --out-dir docs/results/damage_campaign [--job-summary out/demo/summary.json]

Sec. 7, "for a large (~150 mm) damage the mean flutter speed barely moves but its COV
grows markedly":

- paired runs: the 2000 runs of ``../tail_virtual_tests_gen2`` with a 150 mm hole on the
  fin box skins (their summary), and the campaign's unrepaired holes of 100-200 mm in
  each zone (same variants with and without the damage);
- the life model: ``V = X r`` with ``X`` the campaign's undamaged ``V_f/V_D`` (1000
  variants) and ``r`` the life stage's ratio (the damage surrogate tabulated as the job
  does) for one 150 mm hole placed uniformly over a zone's elements, each variant with
  its own location (seed 0);
- the elasticities that explain the size: the element elasticities
  ``d ln V_c / d ln k_e = -d ln V_c / d loss`` of the nominal design (the surrogate's
  physical input), summed by zone, against the panel-group elasticities of the
  tail-gen 2 virtual tests.

Sec. 8, the extra margin of "about 5 %": the job's value and interval
(``margins.extra_margin_for_damage`` of a job summary, when given) and
``extra_margin.json`` (analyses/damage_extra_margin.py).

Writes ``method_check.json`` and ``method_check.png``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from flutterrisk.io.nastran import read_deck  # noqa: E402
from flutterrisk.life.damage_effect import (  # noqa: E402
    damage_residual_model,
    damage_skin_area,
    life_coordinates,
    load_damage_surrogate,
)
from flutterrisk.life.model import RuleOfMixturesModel  # noqa: E402
from flutterrisk.life.residual import single_damage_ratios  # noqa: E402
from flutterrisk.life.simulate import LifeConfig  # noqa: E402
from flutterrisk.surrogates.damage import (  # noqa: E402
    ElementSensitivities,
    ZoneFrame,
    paired_ratios,
    slot_features,
)
from flutterrisk.uncertainty.damage import read_damage_zones  # noqa: E402
from flutterrisk.virtual_tests.store import load_store  # noqa: E402

GEN2 = ROOT / "docs" / "results" / "tail_virtual_tests_gen2" / "summary.json"


def _cov(v: np.ndarray) -> float:
    return float(100 * np.std(v, ddof=1) / np.mean(v))


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--undamaged", type=Path, required=True)
    ap.add_argument("--single", type=Path, required=True)
    ap.add_argument("--surrogate", type=Path, default=ROOT / "surrogates" / "tail2_damage")
    ap.add_argument("--sensitivities", type=Path, required=True,
                    help="element sensitivities JSON (analyses/damage_campaign.py)")
    ap.add_argument("--deck", type=Path, default=ROOT / "models" / "tail" / "tail2.bdf")
    ap.add_argument("--job-summary", type=Path, default=None)
    ap.add_argument("--out-dir", type=Path, required=True)
    a = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    side = json.loads(a.deck.with_name(f"{a.deck.stem}_panels.json").read_text())
    v_d = float(side.get("v_dive", 1.0))
    unit_mm = float(side["units"].get("length_unit_m", 1.0)) * 1000.0
    zones = read_damage_zones(side, read_deck(a.deck))
    frames = [ZoneFrame.from_zone(z) for z in zones.values()]
    names = [f.name for f in frames]
    es = ElementSensitivities.from_dict(json.loads(a.sensitivities.read_text()))
    gen2 = json.loads(GEN2.read_text())
    out: dict = {}

    # ---- sec. 7 (a): paired runs
    sw = next(s for s in gen2["damage_sweep"] if s["experiment"] == "hole_150mm")
    paired = {"gen2_fin_box_hole_150mm": {
        "n": sw["n"], "source": "docs/results/tail_virtual_tests_gen2/summary.json",
        "cov_undamaged_pct": 100 * sw["undamaged_same_runs"]["cov"],
        "cov_damaged_pct": 100 * sw["cov"],
        "mean_change_pct": 100 * sw["paired"]["mean"],
        "sd_change_pct": 100 * sw["paired"]["sd"], "worst_pct": 100 * sw["paired"]["min"]}}
    U, S = load_store(a.undamaged), load_store(a.single)
    runs, ratio = paired_ratios(S, U)
    Ss = S.sel(run=runs)
    F = slot_features(Ss, frames, 1)
    fi = {str(n): i for i, n in enumerate(S["feature"].values)}
    fv = Ss["features"].values
    size = fv[:, fi["damage1.size"]] * unit_mm
    hole = (fv[:, fi["damage1.hole"]] > 0.5) & (fv[:, fi["damage1.repaired"]] < 0.5)
    vu = U["flutter_speed"].sel(run=runs).values / v_d
    for k, n in enumerate(names, 1):
        s = (F[:, 0] == k) & hole & (size > 100) & (size <= 200)
        if s.sum() >= 5:
            paired[f"campaign_{n}_hole_100_200mm"] = {
                "n": int(s.sum()), "cov_undamaged_pct": _cov(vu[s]),
                "cov_damaged_pct": _cov(vu[s] * ratio[s]),
                "mean_change_pct": float(100 * (ratio[s].mean() - 1)),
                "sd_change_pct": float(100 * ratio[s].std(ddof=1)),
                "worst_pct": float(100 * (ratio[s].min() - 1))}
    out["sec7_paired_runs"] = paired

    # ---- sec. 7 (b): the life model, X r with r at a random element of a zone
    art, fr = load_damage_surrogate(a.surrogate)
    rom = RuleOfMixturesModel()
    base = dataclasses.replace(LifeConfig(), skin_area=damage_skin_area(fr, 1.0))
    tab = damage_residual_model(art, fr, base, damping_growth=rom.damping_growth,
                                damping_sensitivity=rom.damping_sensitivity)
    rng = np.random.default_rng(0)
    life: dict = {"x": f"campaign undamaged V_f/V_D ({vu.size} variants), one 150 mm hole "
                       "per variant at a random element of the zone",
                  "cov_undamaged_pct": _cov(vu), "mean_undamaged": float(vu.mean())}
    for n in names:
        cx, cy = life_coordinates(fr, n, np.asarray(zones[n].centroids))
        r_el = single_damage_ratios(tab, cx, cy, 150.0, "hole", base)
        r = r_el[rng.integers(0, r_el.size, vu.size)]
        life[n] = {"cov_damaged_pct": _cov(vu * r), "mean_damaged": float(np.mean(vu * r)),
                   "ratio_mean": float(r_el.mean()), "ratio_sd": float(r_el.std(ddof=1)),
                   "ratio_worst": float(r_el.min())}
    out["sec7_life_model"] = life

    # ---- elasticities: element (first order, nominal) summed by zone, and panel groups
    el: dict = {}
    for k, n in enumerate(names, 1):
        s = es.zone == k
        el[n] = {c: {"sum": float(-es.loss[s, j].sum()),
                     "largest_element": float(-es.loss[s, j].min()),
                     "median_element": float(np.median(-es.loss[s, j])),
                     "n_elements": int(s.sum())} for j, c in enumerate(es.classes)}
    out["element_elasticities"] = {
        "definition": "d ln V_c / d ln k_e = -d ln V_c / d loss of element e (all its "
                      "moduli), nominal design, fixed mode shapes; summed by zone",
        "classes": list(es.classes), "nominal_eas": es.eas.tolist(), "by_zone": el,
        "panel_groups_gen2": {e["group"]: e["elasticity"]
                              for e in gen2["undamaged"]["elasticities"]}}

    # ---- sec. 8
    em = ROOT / "docs" / "results" / "damage_campaign" / "extra_margin.json"
    sec8: dict = {"method_expects_pct": 5.0}
    if em.is_file():
        e = json.loads(em.read_text())
        for key in ("surrogate", "rule_of_mixtures"):
            if key in e:
                x = e[key]["extra_margin"]
                sec8[f"extra_margin_json_{key}"] = {
                    "value_pct": 100 * x["value"], "ci_pct": [100 * x["ci_low"],
                                                              100 * x["ci_high"]],
                    "lives": e["lives"]}
    if a.job_summary is not None and a.job_summary.is_file():
        js = json.loads(a.job_summary.read_text())
        x = js["margins"]["extra_margin_for_damage"]
        sec8["job"] = {"value_pct": 100 * x["value"],
                       "ci_pct": [100 * x["ci_low"], 100 * x["ci_high"]],
                       "damage_model": js["margins"].get("damage_model"),
                       "source": "margins.extra_margin_for_damage of the job summary "
                                 f"{a.job_summary.name} (make demo)"}
    out["sec8_extra_margin"] = sec8

    # ---- figure
    fig, axs = plt.subplots(1, 3, figsize=(14, 4.3))
    ax = axs[0]
    for k, n in enumerate(names, 1):
        s = es.zone == k
        j = list(es.classes).index("torsion_rudder") if "torsion_rudder" in es.classes else 0
        ax.plot(es.span[s], -es.loss[s, j], ".", ms=4, label=n)
    ax.set_xlabel("spanwise position in the zone (0 root, 1 tip)")
    ax.set_ylabel("element elasticity d ln V / d ln k_e")
    ax.set_title(f"element elasticities, {es.classes[j]} (nominal)", fontsize=10)
    ax.legend(fontsize=7, markerscale=2)
    ax = axs[1]
    zs = [n for n in names]
    width = 0.38
    xs = np.arange(len(zs))
    for j, c in enumerate(es.classes):
        ax.bar(xs + (j - 0.5) * width, [el[n][c]["sum"] for n in zs], width, label=c)
    ax.set_xticks(xs, [n.replace("_", "\n") for n in zs], fontsize=8)
    ax.set_ylabel("sum of the zone's element elasticities")
    ax.set_title("zone elasticities (all moduli of the zone)", fontsize=10)
    ax.axhline(0, color="k", lw=0.6)
    ax.legend(fontsize=7)
    ax = axs[2]
    cases = [("fin box 150 mm (gen2)", paired["gen2_fin_box_hole_150mm"])] + [
        (k.replace("campaign_", "").replace("_hole_100_200mm", "\n100-200 mm"), v)
        for k, v in paired.items() if k.startswith("campaign_")]
    xs = np.arange(len(cases))
    ax.bar(xs - 0.2, [c[1]["cov_undamaged_pct"] for c in cases], 0.4, label="undamaged")
    ax.bar(xs + 0.2, [c[1]["cov_damaged_pct"] for c in cases], 0.4, label="with the hole")
    ax.set_xticks(xs, [c[0].replace("_", " ") for c in cases], fontsize=7, rotation=30,
                  ha="right")
    ax.set_ylabel("COV of V_f over the same variants (%)")
    ax.set_title("sec. 7: COV with and without a large hole (paired runs)", fontsize=10)
    ax.legend(fontsize=7)
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    a.out_dir.mkdir(parents=True, exist_ok=True)
    fig.savefig(a.out_dir / "method_check.png", dpi=110)
    plt.close(fig)
    (a.out_dir / "method_check.json").write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
