"""Benchmark: the tail's POF near 1e-7 on the direct chain (issue 25 sec. 4): FORM design
points with line sampling against importance sampling at the same design points, or
active learning in the gradient subspace checked by importance sampling.

Default (``--method compare``, ``--margin 1.74``, where the chain's POF is ~1.7e-7):
line sampling and importance sampling on the chain, each within ``--budget`` solves,
side by side, with their ratio and its z (results: ``docs/results/tail_small_pof``).

The limit state is the direct chain's (``run_active_learning``, no surrogate):

    g(u) = V_f(u) / (m V_D) - 1,   u the 157 standard-normal field features of
    models/tail/tail2.bdf, the field residual drawn (the full random model of
    ``flutterrisk sample``), V_D = 185.2 m/s EAS

``--method al``: at a margin ``m`` (1.70 in session 12, where the shipped surrogate's
predictive draw puts the POF at 2.7e-7, ``limit_states.SurrogateOracle``, 1e8 direct
rows, 27 failures; the chain is at ~2e-11 there): active learning
(``subspace="gradient"``, method ``ak-is-subspace`` when the POF is below what Monte
Carlo candidates resolve) within ``--budget`` flutter solves (default 500, the gradient
subspace's included) at ``target_cov`` 0.1.

Check (``--is-solves N``, default 300; 0: none): importance sampling on the chain
itself, independent of the kriging: ``N`` points drawn from ``h = N(u*, I)`` (an equal
mixture over every design point the learning found, ``u*`` in the 157 features; the
residual is drawn from its own law, not importance sampled), each solved on the chain,
``P = mean(1[g <= 0] phi(u) / h(u))`` with its standard error. The design points come
from the learning, so the check is of the estimate of the POF given the regions found,
not of the search for regions.

The surrogate-oracle count at the same margin is printed beside it (read from
``--oracle-json``, the JSON of ``bench_active_oracle.py --direct``, when given); it is a
different function (the surrogate's model of the chain), so it is a plausibility check,
not a reference.

Usage::

    python benchmarks/bench_tail_small_pof.py [--margin 1.70] [--seed 0] [--budget 500]
        [--is-solves 300] [--out DIR] [--oracle-json direct.json] [--is-only]

(``--is-only``: the check alone, on the learning's ``DIR/result.json``.)

``--method form-is``: no kriging. The design point of each mechanism class from the
chain's analytic gradients (ray iteration), then importance sampling on the chain at
those points until the c.o.v. reaches ``--target-cov`` or ``--budget`` is spent
(:func:`flutterrisk.surrogates.chain_importance.form_importance_sampling`); writes
``DIR/form_is.json``, its samples in ``DIR/form_is_runs`` (resumable).
``--method form-lines``: the same design points, then line sampling along each
(:func:`flutterrisk.surrogates.chain_importance.form_line_sampling`); writes
``DIR/form_lines.json`` (not resumable: its solves are not stored).

``--method e9-lines`` / ``e9-kriging`` / ``e9-compare``: the margins stage's [E9] at
``Y = 1``, ``P[V_a > m V_f / V_s]`` with the FLAPS_RETRACTED Gumbel airspeed and
``V_s = --v-scale`` (default 362.88 m/s EAS, the demo runs' mean), on the chain: line
sampling with the airspeed integrated along each line
(:func:`flutterrisk.surrogates.chain_e9.e9_line_sampling`), active learning in the
gradient subspace (:func:`flutterrisk.surrogates.active_chain.e9_active_learning`), or
both side by side with their ratio; writes ``DIR/e9_lines.json`` / ``DIR/e9_kriging.json``.

Writes ``DIR/result.json`` (and the solves, resumable, in ``DIR/al_runs`` and
``DIR/is_runs``).
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
V_MAX = 481.52006765751406  # top of tail2.bdf's PKNL speed list [m/s EAS] (surrogates/tail2)


def importance_check(ev, centres: np.ndarray, *, margin: float, n: int, seed: int,
                     runs: Path | None) -> dict:
    """Importance sampling of ``P[V_f <= m V_D]`` on the chain with the mixture density
    of ``N(c_k, I)`` over the rows of ``centres`` (equal weights)."""
    from scipy import special

    from flutterrisk.surrogates.active_chain import ACTIVE_SAMPLER_VERSION, ChainOracle

    n_feat = centres.shape[1]
    rng = np.random.default_rng(seed)
    k = rng.integers(centres.shape[0], size=n)
    u = centres[k] + rng.standard_normal((n, n_feat))
    attrs = {**dict(ev.identity()), "sampler_version": ACTIVE_SAMPLER_VERSION,
             "seed": int(seed), "damage": "none", "active_margin": float(margin),
             "active_n_dim": n_feat, "active_subspace": "importance_check",
             "active_residual": 1, "v_dive": float(ev.v_dive),
             "title": "importance-sampling check of active learning"}
    oracle = ChainOracle(ev, runs, n_dim=n_feat, n_features=n_feat, margin=margin,
                         v_dive=float(ev.v_dive), v_max=V_MAX, attrs=attrs,
                         feature_names=list(ev.feature_names), n_freq=int(ev.n_freq),
                         residual=True, seed=int(seed))
    try:
        g = np.concatenate([oracle(u[s:s + 10]) for s in range(0, n, 10)])
    finally:
        oracle.close()
    # log phi(u) - log h(u), h the equal mixture of N(c_k, I)
    lphi = -0.5 * np.einsum("ij,ij->i", u, u)
    lh = special.logsumexp(np.stack([-0.5 * np.einsum("ij,ij->i", u - c, u - c)
                                     for c in centres]), axis=0) - math.log(centres.shape[0])
    w = np.exp(lphi - lh)
    f = (g <= 0) * w
    p = float(f.mean())
    se = float(f.std(ddof=1) / math.sqrt(n))
    return {"pof": p, "se": se, "cov": se / p if p > 0 else math.inf, "n": n,
            "failures": int(np.sum(g <= 0)), "n_centres": int(centres.shape[0]),
            "centre_norms": [float(np.linalg.norm(c)) for c in centres],
            "n_solved": oracle.n_solved, "n_replayed": oracle.n_replayed}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--margin", type=float, default=1.74)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--budget", type=int, default=500)
    ap.add_argument("--target-cov", type=float, default=0.1)
    ap.add_argument("--is-solves", type=int, default=300)
    ap.add_argument("--out", default="out/tail_small_pof")
    ap.add_argument("--oracle-json", default=None)
    ap.add_argument("--v-scale", type=float, default=362.88,
                    help="V_s of [E9] (--method e9-*) [m/s EAS]")
    ap.add_argument("--method", choices=("compare", "al", "form-is", "form-lines",
                                         "e9-lines", "e9-kriging", "e9-compare"),
                    default="compare",
                    help="compare: form-lines and form-is side by side; al: active "
                         "learning + the IS check; form-is / form-lines: FORM design "
                         "points + importance / line sampling on the chain")
    ap.add_argument("--is-only", action="store_true",
                    help="skip the learning: read its result from DIR/result.json")
    args = ap.parse_args()
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    deck = ROOT / "models" / "tail" / "tail2.bdf"
    ev = TailEvaluator(deck, damage="none", seed=args.seed)
    if args.method in ("form-is", "form-lines"):
        _form_is(ev, args, out)
        return
    if args.method.startswith("e9-"):
        runs = {m: _e9(ev, args, out, m) for m in (("lines", "kriging")
                                                  if args.method == "e9-compare"
                                                  else (args.method[3:],))}
        if len(runs) == 2:
            a, b = runs["lines"], runs["kriging"]
            z = (a["pof"] - b["pof"]) / math.hypot(a["pof"] * a["cov"], b["pof"] * b["cov"])
            print(f"[E9] lines / kriging = {a['pof'] / b['pof']:.3f} (z {z:+.2f}); solves "
                  f"{a['n_calls']} / {b['n_calls']}, c.o.v. {a['cov']:.3f} / "
                  f"{b['cov']:.3f}", flush=True)
        return
    if args.method == "compare":
        a = _form_is(ev, argparse.Namespace(**{**vars(args), "method": "form-lines"}), out)
        b = _form_is(ev, argparse.Namespace(**{**vars(args), "method": "form-is"}), out)
        z = (a.pof - b.pof) / math.hypot(a.se, b.se)
        print(f"lines / importance sampling = {a.pof / b.pof:.3f} (z {z:+.2f}); solves "
              f"{a.n_solves} / {b.n_solves}, c.o.v. {a.cov:.3f} / {b.cov:.3f}", flush=True)
        return
    if args.is_only:
        rec = json.loads((out / "result.json").read_text())
        r = rec["active_learning"]
    else:
        rec, r = _learn(ev, args, out)
    if args.is_solves and r.get("design_points"):
        t1 = time.perf_counter()
        c = importance_check(ev, np.asarray(r["design_points"], dtype=float),
                             margin=args.margin, n=args.is_solves, seed=args.seed + 1000,
                             runs=out / "is_runs")
        c["seconds"] = time.perf_counter() - t1
        rec["importance_check"] = c
        z = (r["pof"] - c["pof"]) / math.hypot(c["se"], r["pof"] * r["cov"])
        rec["z_al_minus_is"] = z
        print(f"importance sampling on the chain: POF {c['pof']:.3e} +- {c['se']:.1e} "
              f"(c.o.v. {c['cov']:.3f}, {c['failures']} of {c['n']} fail, centres at "
              f"|u| {', '.join(f'{x:.2f}' for x in c['centre_norms'])}, {c['seconds']:.0f} s);"
              f" AL - IS = {z:+.2f} combined SD", flush=True)
    _oracle_count(args, rec)
    (out / "result.json").write_text(json.dumps(rec, indent=1, default=float))


def _oracle_count(args, rec: dict) -> None:
    """The surrogate oracle's direct count at the margin (``--oracle-json``), into
    ``rec`` and printed."""
    if args.oracle_json:
        d = json.loads(Path(args.oracle_json).read_text())
        if args.margin in d["margins"]:
            j = d["margins"].index(args.margin)
            k, n = int(d["failures"][j]), int(d["n"])
            rec["surrogate_oracle_direct"] = {"failures": k, "n": n, "pof": k / n}
            print(f"surrogate oracle, direct: {k} of {n:.3g} rows = {k / n:.3e}")


def _form_is(ev, args, out: Path):
    """FORM design points, then importance or line sampling on the chain;
    ``out/form_is.json`` or ``out/form_lines.json``."""
    from flutterrisk.surrogates.chain_importance import form_importance_sampling, form_line_sampling

    t0 = time.perf_counter()
    say = lambda s: print("  " + s, flush=True)  # noqa: E731
    if args.method == "form-is":
        r = form_importance_sampling(ev, margin=args.margin, budget=args.budget,
                                     target_cov=args.target_cov, seed=args.seed,
                                     runs=out / "form_is_runs", v_max=V_MAX, residual=True,
                                     progress=say)
        what = (f"{r.failures} of {r.n_samples} fail, shares {r.region_share}, k-hat "
                f"{r.pareto_k}")
    else:
        r = form_line_sampling(ev, margin=args.margin, budget=args.budget,
                               target_cov=args.target_cov, seed=args.seed, residual=True,
                               progress=say)
        what = ", ".join(f"{g.mechanism_class}: {g.pof:.3e} from {g.n_lines} lines "
                         f"({g.n_solves} solves)" for g in r.regions)
    t = time.perf_counter() - t0
    key = "form_is" if args.method == "form-is" else "form_lines"
    rec = {"margin": args.margin, "seed": args.seed, "budget": args.budget,
           "target_cov": args.target_cov, "seconds": t, key: r.to_dict()}
    print(f"{args.method} on the chain, m {args.margin}: POF {r.pof:.3e} +- {r.se:.1e} "
          f"(c.o.v. {r.cov:.3f}; {what}), {r.n_solves} solves ({r.n_design_solves} for "
          f"the design points: beta {[d.beta for d in r.design_points]}), converged "
          f"{r.converged}, trusted {r.trusted} {r.flags}, {t:.0f} s", flush=True)
    _oracle_count(args, rec)
    (out / f"{key}.json").write_text(json.dumps(rec, indent=1, default=float))
    return r


def _e9(ev, args, out: Path, method: str) -> dict:
    """[E9] at Y = 1 on the chain by ``method`` (lines or kriging); ``out/e9_<method>.json``."""
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.surrogates.active_chain import e9_active_learning
    from flutterrisk.surrogates.chain_e9 import e9_line_sampling

    t0 = time.perf_counter()
    kw = {"margin": args.margin, "v_scale": args.v_scale, "airspeed": FLAPS_RETRACTED,
          "budget": args.budget, "target_cov": args.target_cov, "seed": args.seed}
    if method == "lines":
        r = e9_line_sampling(ev, **kw, progress=lambda s: print("  " + s, flush=True))
    else:
        r = e9_active_learning(ev, **kw, v_max=V_MAX)
    d = r.to_dict()
    t = time.perf_counter() - t0
    print(f"[E9] at Y = 1, m {args.margin}, {method}: {d['pof']:.3e} (c.o.v. "
          f"{d['cov']:.3f}), {d['n_calls']} solves, resolved {d['resolved']} {d['why']}, "
          f"{t:.0f} s", flush=True)
    rec = {"margin": args.margin, "seed": args.seed, "budget": args.budget,
           "target_cov": args.target_cov, "v_scale": args.v_scale, "seconds": t,
           f"e9_{method}": d}
    (out / f"e9_{method}.json").write_text(json.dumps(rec, indent=1, default=float))
    return d


def _learn(ev, args, out: Path) -> tuple[dict, dict]:
    """Active learning on the chain; its record (written to ``out/result.json``)."""
    from flutterrisk.surrogates.active_chain import run_active_learning

    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = run_active_learning(evaluator=ev, runs=out / "al_runs", budget=args.budget,
                                margin=args.margin, target_cov=args.target_cov,
                                seed=args.seed, v_max=V_MAX, subspace="gradient",
                                residual=True)
    t_al = time.perf_counter() - t0
    rec = {"margin": args.margin, "seed": args.seed, "budget": args.budget,
           "target_cov": args.target_cov, "al_seconds": t_al,
           "warnings": sorted({str(w.message) for w in caught}),
           "active_learning": {k: v for k, v in r.to_dict().items() if k != "history"},
           "history_tail": r.history[-3:]}
    print(f"active learning m {args.margin}: POF {r.pof:.3e}, c.o.v. {r.cov:.3f}, "
          f"{r.n_calls} solves ({r.n_subspace_solves} for the subspace), method "
          f"{r.method}, converged {r.converged}, trusted {r.trusted} "
          f"{r.flags}, regions {r.n_regions} {r.region_share}, {t_al:.0f} s",
          flush=True)
    (out / "result.json").write_text(json.dumps(rec, indent=1, default=float))
    return rec, r.to_dict()  # as the --is-only path reads it back from result.json


if __name__ == "__main__":
    main()
