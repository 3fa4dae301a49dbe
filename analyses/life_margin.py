#!/usr/bin/env python
"""Life POF versus design margin factor, with and without in-service damage.

The undamaged flutter speed ``X = V_f / (m V_D)`` of a new aircraft follows the
distribution of the tail virtual tests (issue 13, "From virtual tests to POF"):

- ``--runs STORE.nc``: the empirical distribution of a ``flutterrisk sample`` run store
  (variable ``flutter_speed``, normalised by its mean);
- default: the two-mechanism normal mixture of the 2000 tail-gen 2 virtual tests in
  ``docs/results/tail_virtual_tests_gen2/summary.json`` (``by_mechanism``:
  bending-torsion and torsion-rudder counts, means and COVs), normalised by the overall
  mean (``--summary`` names another, e.g. tail-gen 1.1's
  ``docs/results/tail_virtual_tests/summary.json``).

For each margin ``m`` (1.15 to 1.6):

- undamaged: [E9] by quadrature with that distribution and the default model's damping
  growth over the life ([E13] on its equal time segments), beside it the FOSM normal
  (``fosm`` mean and SD of the same summary) and a single normal fitted to the runs
  (overall mean and COV), which miss the bimodal left tail;
- damaged: formulation 2 (``flutterrisk.life.simulate_lives``: default damage,
  inspection and repair programme; the residual flutter-speed model of the job's life
  stage by default, the tail-gen 2 damage surrogate ``surrogates/tail2_damage``
  tabulated for the config with the damage zones' skin area
  (:func:`flutterrisk.life.service_life.life_damage_model`); ``--damage-model
  rule_of_mixtures`` takes the assumed rule-of-mixtures model instead, and the output
  labels it an ASSUMPTION; conditional estimator with importance sampling of
  arrivals and sizes, and of ``X`` from the same distribution with ``--x-spread`` times
  wider components), with the same lives without damage as a control variate against
  the exact undamaged POF (same seed, so each life keeps its ``X``): damaged POF =
  exact undamaged + mean(w_damaged P_damaged - w_undamaged P_undamaged).

The extra margin damage needs to keep the undamaged POF is read off by interpolating
``log POF`` of the damaged curve. Writes ``life_margin.png``, ``life_margin.csv`` and
``life_margin.json`` to ``--out-dir``.

Usage::

    python analyses/life_margin.py --lives 400000 --out-dir out/life_margin
"""

from __future__ import annotations

import argparse
import csv
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np

from flutterrisk.jsonio import write_json
from flutterrisk.life.model import DamageType, RuleOfMixturesModel
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED, log1mexp
from flutterrisk.reliability.distributions import Empirical, Normal, NormalMixture
from flutterrisk.reliability.pof import pof_quadrature
from flutterrisk.settings import REPO_ROOT

SUMMARY = REPO_ROOT / "docs" / "results" / "tail_virtual_tests_gen2" / "summary.json"
DECK = REPO_ROOT / "models" / "tail" / "tail2.bdf"
DAMAGE_SURROGATE = REPO_ROOT / "surrogates" / "tail2_damage"
NO_DAMAGE = (DamageType("none", 0.0, 1.0, 1.0),)


class SegmentedAirspeed:
    """Airspeed adapter for :func:`pof_quadrature`: the life POF of a structure whose
    flutter speed is ``z f_k`` on ``K`` equal life segments (damping growth of the default
    model), ``sf(z) = 1 - prod_k F_Va(z f_k)^(1/K)`` ([E13])."""

    def __init__(self, f: np.ndarray) -> None:
        self.f = np.asarray(f, dtype=float)
        self.mu, self.beta = FLAPS_RETRACTED.mu, FLAPS_RETRACTED.beta

    def _lc(self, z: np.ndarray) -> np.ndarray:
        zz = np.asarray(z, dtype=float)
        lc = np.asarray(FLAPS_RETRACTED.logcdf(zz[..., None] * self.f))
        return np.asarray(lc.mean(axis=-1))

    def sf(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(-np.expm1(self._lc(z)))

    def logsf(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(log1mexp(self._lc(z)))


def _segments() -> SegmentedAirspeed:
    model = RuleOfMixturesModel()
    kseg = model.time_segments
    tk = (np.arange(kseg) + 0.5) / kseg
    return SegmentedAirspeed(1.0 + model.damping_sensitivity * (model.damping_growth - 1.0)
                             * tk)


#: the default life model without damage: damping growth on its equal time segments
SEGMENTED = _segments()


def undamaged_exact(dist: object, m: float) -> float:
    """Exact life POF without damage under the default model: [E13] over the model's
    equal time segments (damping growth), integrated over ``X`` by :func:`pof_quadrature`."""
    return pof_quadrature(dist, SEGMENTED, m).value  # type: ignore[arg-type]


def damage_model(name: str, base: LifeConfig) -> tuple[object, LifeConfig, dict]:
    """The residual model (None: the rule of mixtures), its config and its label.

    ``"surrogate"`` (default): the tail-gen 2 damage surrogate as the job's life stage
    uses it; ``"rule_of_mixtures"``: the assumed model; else a damage surrogate folder.
    """
    from flutterrisk.life.service_life import life_damage_model

    if name == "rule_of_mixtures":
        lm = life_damage_model(None, base, deck=DECK, side_file=DECK.with_name(
            f"{DECK.stem}_panels.json"), combine="loss_sum", rule_of_mixtures_chosen=True)
        return None, lm.config, lm.info
    folder = DAMAGE_SURROGATE if name == "surrogate" else Path(name)
    lm = life_damage_model(folder, base, deck=DECK,
                           side_file=DECK.with_name(f"{DECK.stem}_panels.json"),
                           combine="loss_sum")
    return lm.residual, lm.config, lm.info


def distributions(runs: str | None, spread: float = 3.0, summary: Path = SUMMARY
                  ) -> dict[str, object]:
    """The flutter-speed distributions: virtual tests, FOSM normal, fitted normal."""
    s = json.loads(summary.read_text())["undamaged"]
    if runs:
        import xarray as xr

        v = xr.open_dataset(runs)["flutter_speed"].values
        v = v[np.isfinite(v)]
        nominal = float(np.mean(v))
        vt: object = Empirical(v / nominal, smooth="kde")
        fitted = Normal(1.0, float(np.std(v, ddof=1)) / nominal)
        proposal = Normal(1.0, spread * float(np.std(v, ddof=1)) / nominal)
        source = runs
    else:
        bm = s["by_mechanism"]
        w = np.array([bm[k]["n"] for k in bm], dtype=float)
        mu = np.array([bm[k]["mean"] for k in bm])
        sd = np.array([bm[k]["cov"] * bm[k]["mean"] for k in bm])
        nominal = float(np.sum(w * mu) / w.sum())
        vt = NormalMixture(mu / nominal, sd / nominal, w)
        proposal = NormalMixture(mu / nominal, spread * sd / nominal, w)
        fitted = Normal(s["flutter_speed"]["mean"] / nominal, s["flutter_speed"]["cov"]
                        * s["flutter_speed"]["mean"] / nominal)
        source = f"{summary.resolve().relative_to(REPO_ROOT)} by_mechanism (normal mixture)"
    f = s["fosm"]
    fosm = Normal(f["mean"] / nominal, f["std"] / nominal)
    return {"virtual_tests": vt, "proposal": proposal, "fosm": fosm, "fitted_normal": fitted,
            "source": source,
            "nominal": nominal}


def crossing(m: np.ndarray, logp: np.ndarray, target: float) -> float:
    """Margin where the (decreasing) log-POF curve reaches ``target`` (linear interp.)."""
    ok = np.isfinite(logp)
    m, logp = m[ok], logp[ok]
    for i in range(m.size - 1):
        if logp[i] >= target >= logp[i + 1]:
            f = (logp[i] - target) / (logp[i] - logp[i + 1])
            return float(m[i] + f * (m[i + 1] - m[i]))
    return math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog="\n".join(__doc__.splitlines()[1:]))
    ap.add_argument("--runs", help="run store (.nc) with a flutter_speed variable")
    ap.add_argument("--margins", default="1.15,1.2,1.25,1.3,1.35,1.4,1.5,1.6",
                    help="comma-separated design margin factors")
    ap.add_argument("--lives", type=int, default=400_000, help="lives per damaged point")
    ap.add_argument("--rate-factor", type=float, default=2.0, help="IS factor on rates")
    ap.add_argument("--size-factor", type=float, default=3.0, help="IS factor on size scale")
    ap.add_argument("--x-spread", type=float, default=3.0,
                    help="IS proposal of X: the distribution with its SDs times this")
    ap.add_argument("--summary", type=Path, default=SUMMARY,
                    help="virtual-test summary.json of the default distribution")
    ap.add_argument("--damage-model", default="surrogate",
                    help="surrogate (the tail-gen 2 damage surrogate, as the job), "
                         "rule_of_mixtures (an ASSUMPTION), or a damage surrogate folder")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--out-dir", default="out/life_margin")
    args = ap.parse_args(argv)
    out = Path(args.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    d = distributions(args.runs, args.x_spread, args.summary)
    residual, dcfg, dinfo = damage_model(args.damage_model,
                                         LifeConfig(flutter_speed=d["virtual_tests"]))
    label = dinfo["assumption"] or dinfo["source"]
    tag = "ASSUMED rule of mixtures" if dinfo["assumption"] else dinfo["source"]
    print(f"damage model: {label}", flush=True)
    margins = np.array([float(x) for x in args.margins.split(",")])
    rows = []
    imp = ImportanceSampling(args.rate_factor, args.size_factor, d["proposal"])
    imp_x = ImportanceSampling(1.0, 1.0, d["proposal"])
    for k, m in enumerate(margins):
        row: dict[str, float] = {"margin": float(m)}
        for name in ("virtual_tests", "fosm", "fitted_normal"):
            r = pof_quadrature(d[name], SEGMENTED, m)  # type: ignore[arg-type]
            row[f"pof_undamaged_{name}"] = r.value
            row[f"log_pof_undamaged_{name}"] = r.log_value
        cfg = replace(dcfg, margin=float(m))
        ds = simulate_lives(cfg, args.lives, model=residual, rng=args.seed + k,
                            importance=imp,
                            estimator="conditional", workers=args.workers, keep_lives=True)
        # control variate: the same lives without damage (same seed: X is drawn first, so
        # every life keeps its X) against the exact undamaged POF of the same model
        # (quadrature of [E13] over X with the damping segments)
        cfg0 = replace(cfg, damage_types=NO_DAMAGE)
        ds0 = simulate_lives(cfg0, args.lives, rng=args.seed + k, estimator="conditional",
                             workers=args.workers, keep_lives=True, importance=imp_x)
        exact0 = undamaged_exact(d["virtual_tests"], float(m))
        y = (ds["weight"].values * ds["conditional_pof"].values
             - ds0["weight"].values * ds0["conditional_pof"].values)
        row["pof_damaged"] = exact0 + float(np.mean(y))
        row["pof_damaged_se"] = float(np.std(y, ddof=1) / math.sqrt(y.size))
        row["pof_damaged_plain_estimate"] = float(ds.pof[0])
        row["pof_damaged_plain_se"] = float(ds.pof_se[0])
        row["repairs_per_life"] = float(ds.repairs.sum())
        row["damages_per_life"] = float(ds.damages.sum())
        rows.append(row)
        print(f"m={m:.3f}  undamaged {row['pof_undamaged_virtual_tests']:.3e} "
              f"(FOSM {row['pof_undamaged_fosm']:.2e}, normal "
              f"{row['pof_undamaged_fitted_normal']:.2e})  damaged [{tag}] "
              f"{row['pof_damaged']:.3e} "
              f"+- {row['pof_damaged_se']:.1e}", flush=True)
    lp_d = np.log([max(r["pof_damaged"], 1e-300) for r in rows])
    extra = []
    for r in rows:
        target = r["log_pof_undamaged_virtual_tests"]
        md = crossing(margins, lp_d, target)
        extra.append({"margin_undamaged": r["margin"], "margin_damaged_same_pof": md,
                      "extra_margin_percent": 100 * (md / r["margin"] - 1)
                      if math.isfinite(md) else math.nan})
    with open(out / "life_margin.csv", "w", newline="") as fh:
        wr = csv.DictWriter(fh, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    summary = {"distribution_source": d["source"], "nominal_flutter_speed": d["nominal"],
               "damage_model": dinfo["source"], "damage_model_assumption": dinfo["assumption"],
               "damage_effect": dinfo,
               "airspeed": {"mu": FLAPS_RETRACTED.mu, "beta": FLAPS_RETRACTED.beta},
               "lives_per_point": args.lives,
               "importance": {"rate_factor": imp.rate_factor, "size_factor": imp.size_factor,
                              "x_spread": args.x_spread},
               "rows": rows, "extra_margin": extra}
    write_json(out / "life_margin.json", summary)
    for e in extra:
        print(f"undamaged m={e['margin_undamaged']:.3f}: damaged [{tag}] needs "
              f"{e['margin_damaged_same_pof']:.4f} ({e['extra_margin_percent']:+.1f} %)")

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, style in (("virtual_tests", "k-o"), ("fosm", "b--"), ("fitted_normal", "g:")):
        ax.semilogy(margins, [r[f"pof_undamaged_{name}"] for r in rows], style,
                    label=f"undamaged, {name.replace('_', ' ')}")
    p = np.array([r["pof_damaged"] for r in rows])
    se = np.array([r["pof_damaged_se"] for r in rows])
    lower = np.minimum(2 * se, 0.9 * p)  # a log axis cannot show p - 2 SE <= 0
    ax.errorbar(margins, p, yerr=np.vstack([lower, 2 * se]), fmt="r-s", capsize=3,
                label="with damage, inspection, repair (+-2 SE)")
    ax.set_xlabel("design margin factor m")
    ax.set_ylabel("life POF")
    ax.set_title("Life POF vs design margin (flaps retracted, [E7])\ndamage model: "
                 + ("ASSUMPTION: rule of mixtures" if dinfo["assumption"] else dinfo["source"]),
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "life_margin.png", dpi=120)
    print(f"wrote {out}/life_margin.png, .csv, .json")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
