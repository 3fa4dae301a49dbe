"""The paired damage campaign of tail-gen 2 (issue 23): figures, damage surrogate, card.

    python analyses/damage_campaign.py --undamaged U.nc --single S.nc --multi M.nc \
        --out-dir docs/results/damage_campaign --surrogate surrogates/tail2_damage

Reads three run stores made with the same seed (so run ``i`` is the same structural
variant in each; see :mod:`flutterrisk.surrogates.damage`):

- ``U``: undamaged (``--damage none``);
- ``S``: one damage per variant over every zone
  (``zone=all,size=10-400mm,p_repair=0.3,repair=0.5-1,mass=0.1-1,weights=equal``);
- ``M``: 2-5 damages per variant (the same with ``count=2-5``).

Writes ``summary.json`` and the figures into ``--out-dir``; computes the element
sensitivities of the nominal design (:func:`~flutterrisk.surrogates.damage.
element_sensitivities`, ~5 min; ``--sensitivities FILE`` caches them as JSON), compares
the input sets of :data:`DESIGNS` for
:class:`~flutterrisk.surrogates.damage.DamageRatioGP` by 5-fold cross-validation (the
same folds for each; held-out Q^2, by zone, RMSE, the 1 % worst drops), ships the one
with the highest held-out Q^2 (the rule fixed before the comparison) and saves it with
its card to ``--surrogate``. A diagnostic adds the variant's own mechanism gap
``ln(V_bt / V_tr)`` to the shipped set (``variant_gap_diagnostic``). The multi-damage runs test the
life model's interval combination rules (``loss_sum``, ``product``, ``min``) of the
surrogate's single-damage ratios against the direct chain.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from flutterrisk.io.nastran import read_deck  # noqa: E402
from flutterrisk.surrogates.damage import (  # noqa: E402
    FEATURES,
    DamageRatioGP,
    ElementSensitivities,
    ZoneFrame,
    combine_ratios,
    element_sensitivities,
    paired_ratios,
    q2_score,
    slot_features,
)
from flutterrisk.uncertainty.damage import read_damage_zones  # noqa: E402
from flutterrisk.virtual_tests.store import load_store, store_sha256  # noqa: E402

SIZE_BINS_MM = (0, 50, 100, 150, 200, 300, 400)
RULES = ("loss_sum", "product", "min")
#: life-table resolution the card asks for (``damage_residual_model``): element-wise
#: inputs change from one element to the next, so several table nodes per element
#: station (40 spanwise stations in the fin box, 35 on the rudder; at most 4
#: element columns per zone)
TABLE_X_POINTS = 129
TABLE_CHORD_POINTS = 7
#: GP input sets compared (the first is the surrogate before the element sensitivities)
DESIGNS: dict[str, tuple[tuple[str, ...], str]] = {
    "geometric": (FEATURES, "zero"),
    "geometric+first_order": ((*FEATURES, "first_order"), "zero"),
    "geometric+first_order+strain_energy": ((*FEATURES, "first_order", "strain_energy"),
                                            "zero"),
    "physical_mean+geometric+first_order": ((*FEATURES, "first_order"), "first_order"),
    "physical_mean+geometric+first_order+strain_energy": (
        (*FEATURES, "first_order", "strain_energy"), "first_order"),
    "physical_mean+zone+first_order+loss+mass": (("zone", "first_order", "loss", "mass"),
                                                 "first_order"),
}


def _stats(r: np.ndarray) -> dict[str, float]:
    c = 100.0 * (r - 1.0)
    return {"n": int(r.size), "mean_pct": float(c.mean()) if r.size else float("nan"),
            "sd_pct": float(c.std(ddof=1)) if r.size > 1 else float("nan"),
            "worst_pct": float(c.min()) if r.size else float("nan"),
            "best_pct": float(c.max()) if r.size else float("nan")}


def _content_sha(ds) -> str:  # type: ignore[no-untyped-def]
    """SHA-256 of a store's physics: runs, feature names and values, flutter speeds.

    The files' own hash is not reproducible (the store keeps each run's elapsed time,
    an update timestamp, and parts whose boundaries depend on timing); these arrays are.
    """
    import hashlib

    h = hashlib.sha256()
    for name in ("run", "feature"):
        h.update("\n".join(str(v) for v in ds[name].values).encode())
    for name in ("features", "flutter_speed"):
        h.update(np.ascontiguousarray(ds[name].values, dtype="<f8").tobytes())
    return h.hexdigest()


def _parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--undamaged", type=Path, required=True)
    ap.add_argument("--single", type=Path, required=True)
    ap.add_argument("--multi", type=Path, default=None)
    ap.add_argument("--deck", type=Path, default=ROOT / "models" / "tail" / "tail2.bdf")
    ap.add_argument("--out-dir", type=Path, required=True)
    ap.add_argument("--surrogate", type=Path, default=None)
    ap.add_argument("--folds", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sensitivities", type=Path, default=None,
                    help="element sensitivities JSON: read if it exists, else computed "
                         "and written there")
    ap.add_argument("--max-train", type=int, default=500,
                    help="pairs a GP is fitted on (random subset; its n x n Cholesky factor "
                         "is stored: 500 pairs ~2 MB)")
    return ap.parse_args(argv)


def _sensitivities(a: argparse.Namespace, seed: int, zones, frames) -> ElementSensitivities:
    """The element sensitivities of the nominal design: read from ``--sensitivities`` if
    that file exists, else computed (and written there when given)."""
    if a.sensitivities is not None and a.sensitivities.is_file():
        return ElementSensitivities.from_dict(json.loads(a.sensitivities.read_text()))
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    ev = TailEvaluator(a.deck, damage="none", seed=seed, n_freq=10)
    es = element_sensitivities(ev, zones, frames)
    if a.sensitivities is not None:
        a.sensitivities.write_text(json.dumps(es.to_dict()))
    return es


def _gap_held_out(a: argparse.Namespace, F: np.ndarray, ratio: np.ndarray, gap: np.ndarray,
                  fold: np.ndarray, subsets: list[np.ndarray], es: ElementSensitivities,
                  n_zones: int, design: tuple[tuple[str, ...], str]) -> np.ndarray:
    """k-fold held-out ratios of the chosen design's GP with the variant's mechanism gap
    ``gap`` as one more input (the ``variant_gap_diagnostic``)."""
    pg = np.empty(ratio.size)  # one per pair
    for k in range(a.folds):
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
        from sklearn.pipeline import Pipeline
        from sklearn.preprocessing import StandardScaler

        m = DamageRatioGP(n_zones=n_zones, n_restarts=0, random_state=a.seed,
                          inputs=design[0], mean=design[1])
        m.fit(F[subsets[k]][:3], ratio[subsets[k]][:3], sensitivities=es)  # tables only
        Dk = np.column_stack([m._design(F), gap])
        off = m._offset(F)
        tr = subsets[k]
        gp = Pipeline([("s", StandardScaler()), ("gp", GaussianProcessRegressor(
            ConstantKernel(1.0, (1e-4, 1e4)) * RBF(np.ones(Dk.shape[1]), (1e-2, 1e3))
            + WhiteKernel(0.1, (1e-6, 1e2)), normalize_y=True, random_state=a.seed))])
        import warnings

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gp.fit(Dk[tr], 100 * (ratio[tr] - 1) - off[tr])
        te = fold == k
        pg[te] = 1 + (gp.predict(Dk[te]) + off[te]) / 100
    return pg


def _multi_damage_rules(M, U, frames: list[ZoneFrame], model: DamageRatioGP
                        ) -> tuple[dict, np.ndarray, dict[str, np.ndarray]]:
    """The combination rules of the surrogate's single-damage ratios against the direct
    chain's multi-damage ratios: ``(summary entry, direct ratios, combined per rule)``."""
    mr, mratio = paired_ratios(M, U)
    Ms = M.sel(run=mr)
    cnt = Ms["features"].sel(feature="damage.count").values.astype(int)
    singles = []
    for s in range(1, 6):
        Fs = slot_features(Ms, frames, s)
        empty = Fs[:, 0] == 0  # no damage in this slot: not combined, any zone will do
        Fs[empty] = [1.0, 0.0, 0.0, 0.0, 0.0]
        singles.append(model.predict(Fs))
    comb = {r: np.array([combine_ratios([singles[s][i] for s in range(cnt[i])], r)
                         for i in range(mr.size)]) for r in RULES}
    multi = {"n_pairs": int(mr.size), "damage": str(M.attrs["damage"]),
             "direct": _stats(mratio),
             "rules": {r: {"bias_pct": float(100 * np.mean(comb[r] - mratio)),
                           "rmse_pct": float(100 * np.sqrt(np.mean(
                               (comb[r] - mratio) ** 2))),
                           "q2": q2_score(mratio, comb[r]),
                           "share_direct_below": float(np.mean(mratio < comb[r]))}
                       for r in RULES},
             "by_count": {int(c): _stats(mratio[cnt == c]) for c in range(2, 6)}}
    return multi, mratio, comb


def _binned(names: list[str], bins: list[tuple[int, int]], F: np.ndarray,
            size_mm: np.ndarray, rep: np.ndarray, ratio: np.ndarray, model: DamageRatioGP
            ) -> list[dict]:
    """Direct against surrogate mean ratio per zone and size bin of the unrepaired
    single damages (bins with >= 3 pairs): the card's ``binned`` entry."""
    binned = []
    for k, n in enumerate(names, 1):
        for lo, hi in bins:
            s = (F[:, 0] == k) & (size_mm > lo) & (size_mm <= hi) & ~rep
            if s.sum() >= 3:
                binned.append({"zone": n, "size_mm": [lo, hi], "n": int(s.sum()),
                               "direct_mean": float(ratio[s].mean()),
                               "direct_min": float(ratio[s].min()),
                               "direct_max": float(ratio[s].max()),
                               "features_mean": F[s].mean(axis=0).tolist(),
                               "surrogate_mean": float(model.predict(F[s]).mean())})
    return binned


def main(argv: list[str] | None = None) -> dict:
    a = _parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    side = json.loads(a.deck.with_name(f"{a.deck.stem}_panels.json").read_text())
    v_d = float(side.get("v_dive", 1.0))
    zones = read_damage_zones(side, read_deck(a.deck))
    frames = [ZoneFrame.from_zone(z) for z in zones.values()]
    names = [f.name for f in frames]
    U = load_store(a.undamaged)
    S = load_store(a.single)
    runs, ratio = paired_ratios(S, U)
    Ss = S.sel(run=runs)
    F = slot_features(Ss, frames, 1)
    feat = {str(n): i for i, n in enumerate(S["feature"].values)}
    fv = Ss["features"].values
    size_mm = fv[:, feat["damage1.size"]] * float(side["units"].get("length_unit_m", 1.0)) \
        * 1000.0
    hole = fv[:, feat["damage1.hole"]] > 0.5
    rep = fv[:, feat["damage1.repaired"]] > 0.5
    vu = U["flutter_speed"].sel(run=runs).values / v_d
    vdm = S["flutter_speed"].sel(run=runs).values / v_d
    cls_u = U["mechanism_class"].sel(run=runs).values.astype(str)
    cls_d = S["mechanism_class"].sel(run=runs).values.astype(str)
    out: dict = {"n_pairs_single": int(runs.size),
                 "n_failed_or_no_flutter_single": int(S.sizes["run"] - runs.size),
                 "seed": int(S.attrs["seed"]), "damage_single": str(S.attrs["damage"]),
                 "v_dive": v_d, "zones": [z.to_dict() for z in zones.values()]}
    out["all"] = _stats(ratio)
    out["by_zone"] = {n: _stats(ratio[F[:, 0] == k]) for k, n in enumerate(names, 1)}
    out["by_type"] = {"hole": _stats(ratio[hole & ~rep]),
                      "delamination": _stats(ratio[~hole & ~rep]),
                      "repaired": _stats(ratio[rep])}
    bins = list(itertools.pairwise(SIZE_BINS_MM))
    out["by_size_mm"] = {f"{lo}-{hi}": _stats(ratio[(size_mm > lo) & (size_mm <= hi) & ~rep])
                         for lo, hi in bins}
    out["by_zone_size_mm"] = {n: {f"{lo}-{hi}": _stats(ratio[(F[:, 0] == k) & (size_mm > lo)
                                                            & (size_mm <= hi) & ~rep])
                                  for lo, hi in bins} for k, n in enumerate(names, 1)}
    out["mechanism_switches"] = int(np.sum(cls_u != cls_d))
    out["cov"] = {"undamaged_pct": float(100 * vu.std(ddof=1) / vu.mean()),
                  "damaged_pct": float(100 * vdm.std(ddof=1) / vdm.mean()),
                  "mean_undamaged": float(vu.mean()), "mean_damaged": float(vdm.mean())}

    # ---- element sensitivities of the nominal design (the physical predictor)
    es = _sensitivities(a, int(S.attrs["seed"]), zones, frames)
    w_el = es.lookup(F[:, 0], F[:, 1], F[:, 2])
    lin = es.predicted_ratio(w_el, F[:, 3], F[:, 4])
    cls_names = list(es.classes)
    out["element_sensitivities"] = {
        "classes": cls_names, "nominal_eas": es.eas.tolist(),
        "eas_factor": es.eas_factor.tolist(),
        "by_zone": {n: {c: {"min": float(es.loss[es.zone == k, j].min()),
                            "max": float(es.loss[es.zone == k, j].max()),
                            "mass_min_per_kg": float(es.mass[es.zone == k, j].min())}
                        for j, c in enumerate(cls_names)} for k, n in enumerate(names, 1)},
        "first_order_alone": {"q2": q2_score(ratio, lin),
                              "corr": float(np.corrcoef(ratio, lin)[0, 1])}}

    # ---- surrogate: k-fold held-out predictions of each input set, then the model
    rng = np.random.default_rng(a.seed)
    fold = rng.permutation(runs.size) % a.folds
    worst = np.argsort(ratio)[: max(1, round(0.01 * runs.size))]
    subsets = [np.sort(rng.choice(np.flatnonzero(fold != k), a.max_train, replace=False))
               if np.sum(fold != k) > a.max_train else np.flatnonzero(fold != k)
               for k in range(a.folds)]
    tr_all = (np.sort(rng.choice(runs.size, a.max_train, replace=False))
              if runs.size > a.max_train else np.arange(runs.size))

    def held_out(inputs: tuple[str, ...], mean: str) -> dict:
        pred = np.empty(runs.size)
        for k in range(a.folds):
            m = DamageRatioGP(n_zones=len(frames), n_restarts=0, random_state=a.seed,
                              inputs=inputs, mean=mean).fit(F[subsets[k]],
                                                            ratio[subsets[k]],
                                                            sensitivities=es)
            pred[fold == k] = m.predict(F[fold == k])
        resid = ratio - pred
        return {"inputs": list(inputs), "mean": mean, "q2": q2_score(ratio, pred),
                "rmse_pct": float(100 * np.sqrt(np.mean(resid ** 2))),
                "q2_by_zone": {n: q2_score(ratio[F[:, 0] == k], pred[F[:, 0] == k])
                               for k, n in enumerate(names, 1)},
                "worst_1pct_surrogate_pct": (100 * (pred[worst] - 1)).round(4).tolist(),
                "pred": pred}

    designs = {name: held_out(*d) for name, d in DESIGNS.items()}
    chosen = max(designs, key=lambda n: designs[n]["q2"])
    pred = designs[chosen]["pred"]
    model = DamageRatioGP(n_zones=len(frames), random_state=a.seed,
                          inputs=DESIGNS[chosen][0], mean=DESIGNS[chosen][1]).fit(
        F[tr_all], ratio[tr_all], sensitivities=es)
    # diagnostic: the variant's own features (the gap between its two mechanisms' speeds,
    # ln(V_bt / V_tr), a class that does not cross set at v_max) added to the chosen set
    cs = U["class_flutter_speed"].sel(run=runs).values
    cs = np.where(np.isfinite(cs), cs, float(U.attrs.get("v_max", np.nanmax(cs))))
    gap = np.log(cs[:, 0] / cs[:, 1])
    pg = _gap_held_out(a, F, ratio, gap, fold, subsets, es, len(frames), DESIGNS[chosen])
    out["variant_gap_diagnostic"] = {
        "inputs": [*DESIGNS[chosen][0], "ln(V_bt/V_tr) of the undamaged variant"],
        "mean": DESIGNS[chosen][1], "q2": q2_score(ratio, pg),
        "rmse_pct": float(100 * np.sqrt(np.mean((ratio - pg) ** 2))),
        "q2_by_zone": {n: q2_score(ratio[F[:, 0] == k], pg[F[:, 0] == k])
                       for k, n in enumerate(names, 1)}}
    resid = ratio - pred
    out["surrogate_designs"] = {n: {k: v for k, v in d.items() if k != "pred"}
                                for n, d in designs.items()}
    out["surrogate"] = {
        "held_out": f"{a.folds}-fold cross-validation over the {runs.size} single-damage "
                    f"pairs (each fold's GP on a random {a.max_train} of its training "
                    "pairs, as the shipped one)",
        "design": chosen, "inputs": list(DESIGNS[chosen][0]), "mean": DESIGNS[chosen][1],
        "n_train_shipped": int(tr_all.size),
        "q2": q2_score(ratio, pred), "rmse_pct": float(100 * np.sqrt(np.mean(resid ** 2))),
        "q2_by_zone": {n: q2_score(ratio[F[:, 0] == k], pred[F[:, 0] == k])
                       for k, n in enumerate(names, 1)},
        "noise_sd_pct": 100 * model.noise_sd_,
        "worst_1pct": {"n": int(worst.size),
                       "direct_pct": (100 * (ratio[worst] - 1)).round(4).tolist(),
                       "surrogate_pct": (100 * (pred[worst] - 1)).round(4).tolist(),
                       "first_order_pct": (100 * (lin[worst] - 1)).round(4).tolist(),
                       "zones": [names[int(F[i, 0]) - 1] for i in worst],
                       "size_mm": size_mm[worst].round(1).tolist(),
                       "mechanism_switch": [bool(cls_u[i] != cls_d[i]) for i in worst]},
        "kernel": str(model.gp_.named_steps["gp"].kernel_)}
    # ---- multi-damage runs: combination rules against the direct chain
    if a.multi is not None:
        out["multi"], mratio, comb = _multi_damage_rules(load_store(a.multi), U, frames, model)

    # ---- figures
    a.out_dir.mkdir(parents=True, exist_ok=True)
    fig, axs = plt.subplots(1, 3, figsize=(13, 4.2))
    ax = axs[0]
    data = [100 * (ratio[F[:, 0] == k] - 1) for k in range(1, len(names) + 1)]
    ax.boxplot(data, showfliers=True, whis=(1, 99))
    ax.set_xticks(range(1, len(names) + 1), [n.replace("_", "\n") for n in names], fontsize=8)
    ax.set_ylabel("V_damaged / V_undamaged - 1 (%)")
    ax.set_title("by zone (whiskers 1-99 %)", fontsize=10)
    ax = axs[1]
    for k, n in enumerate(names, 1):
        s = (F[:, 0] == k) & ~rep
        ax.plot(size_mm[s], 100 * (ratio[s] - 1), ".", ms=3, label=n)
    ax.set_xlabel("damage size (mm; capped at the element width)")
    ax.set_title("by size (unrepaired)", fontsize=10)
    ax.legend(fontsize=7, markerscale=2)
    ax = axs[2]
    for lab, s in (("hole", hole & ~rep), ("delamination", ~hole & ~rep), ("repaired", rep)):
        ax.plot(F[s, 3], 100 * (ratio[s] - 1), ".", ms=3, label=lab)
    ax.set_xlabel("element stiffness loss 1 - factor")
    ax.set_title("by type (repaired: restored fraction 0.5-1, 0.1-1 kg)", fontsize=10)
    ax.legend(fontsize=7, markerscale=2)
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.suptitle(f"tail-gen 2: {runs.size} paired runs, one damage each (seed "
                 f"{out['seed']})", fontsize=10)
    fig.tight_layout()
    fig.savefig(a.out_dir / "drop_by_zone_size_type.png", dpi=110)
    plt.close(fig)

    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    ax = axs[0]
    edges = np.linspace(min(vu.min(), vdm.min()), max(vu.max(), vdm.max()), 41)
    ax.hist(vu, bins=edges, histtype="step",
            label=f"undamaged, COV {out['cov']['undamaged_pct']:.2f} %")
    ax.hist(vdm, bins=edges, histtype="step",
            label=f"one damage, COV {out['cov']['damaged_pct']:.2f} %")
    ax.set_xlabel("V_f / V_D")
    ax.legend(fontsize=8)
    ax.set_title("flutter speed with and without damage (same variants)", fontsize=10)
    ax = axs[1]
    ax.plot(100 * (ratio - 1), 100 * (pred - 1), ".", ms=3)
    lim = [100 * (min(ratio.min(), pred.min()) - 1), 100 * (max(ratio.max(), pred.max()) - 1)]
    ax.plot(lim, lim, "k-", lw=0.8)
    ax.plot(100 * (ratio[worst] - 1), 100 * (pred[worst] - 1), "rs", mfc="none",
            label="1 % worst drops")
    ax.set_xlabel("direct chain (%)")
    ax.set_ylabel("surrogate, held out (%)")
    ax.set_title(f"damage surrogate: Q^2 {out['surrogate']['q2']:.3f}", fontsize=10)
    ax.legend(fontsize=8)
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.out_dir / "cov_and_surrogate.png", dpi=110)
    plt.close(fig)

    if "multi" in out:
        fig, ax = plt.subplots(figsize=(5.5, 4.5))
        for r in RULES:
            ax.plot(100 * (mratio - 1), 100 * (comb[r] - 1), ".", ms=4,
                    label=f"{r}: bias {out['multi']['rules'][r]['bias_pct']:+.3f} %")
        lim = [100 * (mratio.min() - 1), 100 * (mratio.max() - 1)]
        ax.plot(lim, lim, "k-", lw=0.8)
        ax.set_xlabel("direct chain, 2-5 damages (%)")
        ax.set_ylabel("surrogate singles combined (%)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(a.out_dir / "multi_damage_rules.png", dpi=110)
        plt.close(fig)

    # ---- the binned comparison the job's damage-effect figure draws (card entry)
    binned = _binned(names, bins, F, size_mm, rep, ratio, model)
    out["binned"] = binned
    (a.out_dir / "summary.json").write_text(json.dumps(out, indent=1) + "\n")

    if a.surrogate is not None:
        from flutterrisk.surrogates.artifact import save_surrogate

        metrics = {k: out["surrogate"][k] for k in ("held_out", "q2", "rmse_pct",
                                                     "q2_by_zone", "noise_sd_pct")}
        metrics["worst_1pct"] = out["surrogate"]["worst_1pct"]
        metrics["design"] = out["surrogate"]["design"]
        metrics["designs_held_out"] = {
            n: {k: d[k] for k in ("inputs", "mean", "q2", "rmse_pct", "q2_by_zone")}
            for n, d in out["surrogate_designs"].items()}
        if "multi" in out:
            metrics["multi_damage_rules"] = out["multi"]["rules"]
        save_surrogate(model, a.surrogate, feature_names=list(FEATURES), X_train=F[tr_all],
                       training_store_sha256=store_sha256(a.single),
                       deck_sha256=str(S.attrs["deck_sha256"]), metrics=metrics,
                       extra={"kind": "damage_ratio",
                              "target": "V_damaged / V_undamaged (one damage)",
                              "zones": [f.to_dict() for f in frames],
                              "length_unit_m": float(side["units"].get("length_unit_m", 1.0)),
                              "mass_unit_kg": 1.0,
                              "undamaged_store_sha256": store_sha256(a.undamaged),
                              "store_content_sha256": {
                                  "single": _content_sha(S), "undamaged": _content_sha(U),
                                  "note": "runs, feature names and values, flutter "
                                          "speeds: reproducible from the seed, unlike "
                                          "the files' hashes (timings, timestamps)"},
                              "campaign": {"seed": out["seed"], "damage": out["damage_single"],
                                           "n_pairs": int(runs.size)},
                              "noise_sd": model.noise_sd_, "binned": binned,
                              "inputs": list(DESIGNS[chosen][0]),
                              "mean": DESIGNS[chosen][1],
                              "element_sensitivities": {
                                  k: out["element_sensitivities"][k]
                                  for k in ("classes", "nominal_eas", "eas_factor")},
                              "table": {"x_points": TABLE_X_POINTS,
                                        "chord_points": TABLE_CHORD_POINTS}})
    return out


if __name__ == "__main__":
    res = main()
    print(json.dumps({k: res[k] for k in ("n_pairs_single", "all", "cov")}, indent=1))
    print(json.dumps(res["surrogate"], indent=1)[:3000])
