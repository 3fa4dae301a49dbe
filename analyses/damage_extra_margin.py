"""Extra design margin for damage on tail-gen 2: damage surrogate against the assumed model.

    python analyses/damage_extra_margin.py --surrogate surrogates/tail2_damage \
        --store models/tail/demo/runs2.nc --lives 40000 \
        --out docs/results/damage_campaign/extra_margin.json

The job's life configuration (60,000 FH, pre-flight visual and instrumental inspection
every 12,000 FH, repair, importance factors 2 and 3, the undamaged flutter speed from
the run store's runs over their mean, Gaussian KDE) with, in turn:

- the damage surrogate tabulated for it (zones by area, the zones' total skin area);
- the rule-of-mixtures model (the assumption the job used before issue 23), with its
  12 m^2 torsion-box skin;

and for each the extra design margin (:func:`flutterrisk.life.damage_effect.
extra_margin_for_damage`, certification margin 1.15) and the life POF with and without
damage at 1.15, plus the 150 mm hole placed on the fin box skins.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from flutterrisk.io.nastran import read_deck  # noqa: E402
from flutterrisk.life.damage_effect import (  # noqa: E402
    damage_residual_model,
    damage_skin_area,
    extra_margin_for_damage,
    life_coordinates,
    load_damage_surrogate,
    no_damage,
    placed_damage_effect,
)
from flutterrisk.life.model import RuleOfMixturesModel  # noqa: E402
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives  # noqa: E402
from flutterrisk.reliability.distributions import Empirical  # noqa: E402
from flutterrisk.uncertainty.damage import read_damage_zones  # noqa: E402
from flutterrisk.virtual_tests.store import load_store  # noqa: E402


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--surrogate", type=Path, default=ROOT / "surrogates" / "tail2_damage")
    ap.add_argument("--store", type=Path,
                    default=ROOT / "models" / "tail" / "demo" / "runs2.nc")
    ap.add_argument("--deck", type=Path, default=ROOT / "models" / "tail" / "tail2.bdf")
    ap.add_argument("--lives", type=int, default=40_000)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args(argv)
    t0 = time.perf_counter()
    v = load_store(a.store)["flutter_speed"].values
    v = v[np.isfinite(v)]
    x = Empirical(v / v.mean(), smooth="kde")
    base = LifeConfig(flutter_speed=x)
    imp = ImportanceSampling(2.0, 3.0)
    rom = RuleOfMixturesModel()
    art, frames = load_damage_surrogate(a.surrogate)
    unit = float(art.card.get("length_unit_m", 1.0))
    sbase = dataclasses.replace(base, skin_area=damage_skin_area(frames, unit))
    tab = damage_residual_model(art, frames, sbase, damping_growth=rom.damping_growth,
                                damping_sensitivity=rom.damping_sensitivity)
    side = json.loads(a.deck.with_name(f"{a.deck.stem}_panels.json").read_text())
    zones = read_damage_zones(side, read_deck(a.deck))
    cx, cy = life_coordinates(frames, "fin_box_skins",
                              np.asarray(zones["fin_box_skins"].centroids))
    out: dict = {"lives": a.lives, "seed": a.seed, "store": str(a.store.name),
                 "x_distribution": "store runs / their mean, Gaussian KDE",
                 "interpolation_error": tab.interpolation_error,
                 "interpolation_rms": tab.interpolation_rms}
    for name, cfg, model, hx, hy in (
            ("surrogate", sbase, tab, cx, cy),
            ("rule_of_mixtures", base, rom, (np.arange(cx.size) + 0.5) / cx.size,
             np.full(cx.size, 0.5))):
        d = simulate_lives(dataclasses.replace(cfg, margin=1.15), a.lives, model=model,
                           rng=a.seed, estimator="conditional", importance=imp)
        u = simulate_lives(dataclasses.replace(cfg, margin=1.15, damage_types=no_damage()),
                           a.lives, rng=a.seed, estimator="conditional")
        xm = extra_margin_for_damage(cfg, model, a.lives, a.seed, imp,
                                     certification_margin=1.15).to_dict()
        out[name] = {"pof_damaged_1.15": float(d.pof[0]), "se_damaged": float(d.pof_se[0]),
                     "pof_undamaged_1.15": float(u.pof[0]), "se_undamaged": float(u.pof_se[0]),
                     "damages_per_life": float(d.damages.sum()),
                     "skin_area_m2": cfg.skin_area,
                     "hole_150mm": placed_damage_effect(model, cfg, hx, hy).to_dict(),
                     "extra_margin": xm}
    out["elapsed_s"] = time.perf_counter() - t0
    if a.out is not None:
        a.out.write_text(json.dumps(out, indent=1) + "\n")
    return out


if __name__ == "__main__":
    print(json.dumps(main(), indent=1))
