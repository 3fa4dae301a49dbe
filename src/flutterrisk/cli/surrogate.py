"""``flutterrisk surrogate train|validate|info|retrain|active``: flutter-speed surrogates.

- ``surrogate train RUNS --out surrogates/NAME [--model min-of-experts|mixture|gp]
  [--expert hump-linear|linear|gp|hump-gp] [--reduction none|pls|pca|active_subspace]
  [--n-components K] [--v-max V] [--holdout 0.2] [--seed S]``: fit on a run store,
  measure on held-out runs, save the artifact (``model.skops`` + ``card.json``,
  :mod:`flutterrisk.surrogates.artifact`);
- ``surrogate validate NAME RUNS [--plot DIR]``: the card's metrics on another run
  store (its features must be the card's, its deck, ``deck_sha256``, the card's);
  ``--plot DIR`` also writes the validation figures (parity, population CDF and
  density, POF against margin, per-mechanism experts) as PNG files into ``DIR``
  (:func:`~flutterrisk.surrogates.plots.plot_validation`);
- ``surrogate info NAME``: check the artifact as ``validate`` does (card and model
  hashes, the allow-list of model types) and print the card;
- ``surrogate retrain NAME RUNS... [--out DIR] [--no-original]``: refit the artifact's
  configuration (estimator, hold-out fraction, seed) on its original training store
  plus the given ones, new ``version`` on the card, and print how each metric changed
  (:func:`~flutterrisk.surrogates.artifact.retrain_surrogate`); a store with other
  features or from another deck is refused;
- ``surrogate active --model tail.bdf --budget N [--runs DIR] [--margin M] [--n-dim K]
  [--target-cov C] [--seed S] [--v-max V]``: AK-MCS estimate of the POF
  ``P[V_f <= M V_D]`` with the direct chain as the oracle, every solve kept in the run
  store ``--runs`` (resumable; without ``--model`` the store is replayed)
  (:func:`~flutterrisk.surrogates.active_chain.run_active_learning`).

``NAME`` is the artifact folder (or ``surrogates/NAME`` when only a name is given).
Thin layer over :func:`~flutterrisk.surrogates.artifact.train_surrogate`,
:func:`~flutterrisk.surrogates.artifact.validate_surrogate`,
:func:`~flutterrisk.surrogates.plots.plot_validation` and
:func:`~flutterrisk.surrogates.artifact.load_surrogate`.

Exit status: 0 ok, 1 input error (store or artifact missing, unreadable, of another
schema, edited, holding types outside the allow-list, other features or
another deck; unwritable output, ``--plot`` an existing file), 2 usage,
3 ``active`` stopped by the budget before its stopping rules held.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from flutterrisk.cli.common import (
    UsageError,
    add_json_option,
    emit_json,
    out_is_a_folder,
    setup,
)

__all__ = [
    "ACTIONS",
    "EXPERTS",
    "HELP",
    "REDUCTIONS",
    "add_arguments",
    "finalize",
    "run",
]


HELP = ("train, validate, describe and retrain surrogates of the flutter speed (skops + "
        "JSON card); active learning of the POF on the direct chain")

#: action -> its positionals ("RUNS..." : one or more)
ACTIONS = {"train": ("RUNS",), "validate": ("NAME", "RUNS"), "info": ("NAME",),
           "retrain": ("NAME", "RUNS..."), "active": ()}


#: the choices of artifact.EXPERTS / artifact.REDUCTIONS, repeated here so that building
#: the parser does not import the estimators (a test keeps them equal)
EXPERTS = ("hump-linear", "linear", "gp", "hump-gp")
REDUCTIONS = ("none", "pls", "pca", "active_subspace")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``flutterrisk surrogate ACTION ...`` (see the module docstring).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser, failed="surrogate active: the budget stopped the learning before its "
                         "stopping rules held (the estimate is reported, not converged)")
    parser.add_argument("action", choices=tuple(ACTIONS),
                        help="train RUNS --out DIR | validate NAME RUNS [--plot DIR] | "
                             "info NAME | "
                             "retrain NAME RUNS... | active --model DECK --budget N")
    parser.add_argument("inputs", nargs="*", metavar="NAME|RUNS",
                        help="artifact folder NAME and/or run store RUNS, as the action needs")
    parser.add_argument("--out", default=None, metavar="DIR",
                        help="train: artifact folder to write (e.g. surrogates/NAME); "
                             "retrain: write the retrained artifact there instead of "
                             "replacing NAME")
    out_is_a_folder(parser, "the surrogate artifact (model.skops and card.json)")
    parser.add_argument("--no-original", action="store_true",
                        help="retrain: train on the given stores only, not on the "
                             "artifact's original training store")
    parser.add_argument("--budget", type=int, default=None, metavar="N",
                        help="active: most flutter solves (required)")
    parser.add_argument("--runs", default=None, metavar="DIR",
                        help="active: run store of the solves (resumable; replayed "
                             "without a model)")
    parser.add_argument("--margin", type=float, default=1.15,
                        help="active: m of the limit state V_f / (m V_D) - 1 (default 1.15)")
    parser.add_argument("--n-dim", type=int, default=None, metavar="K",
                        help="active: leading field features varied (default all)")
    parser.add_argument("--subspace", default=None, choices=("auto", "none", "gradient"),
                        help="active: kriging on all features (none) or in the subspace of "
                             "the mechanisms' analytic flutter-speed gradients (gradient; "
                             "matched-point decks such as tail2.bdf); default auto: "
                             "gradient for such a deck with >= 10 features varied")
    parser.add_argument("--population", default=None, metavar="STORE",
                        help="active: the runs of a 'flutterrisk sample' store on the same "
                             "deck are the candidates, each solved as that run; the result "
                             "sets the estimate against the store's own Monte Carlo POF")
    parser.add_argument("--no-residual", action="store_true",
                        help="active: field residual 0 (the conditional-mean field of the "
                             "features); default: drawn, the full random model of "
                             "'flutterrisk sample'")
    parser.add_argument("--target-cov", type=float, default=0.05, metavar="C",
                        help="active: target c.o.v. of the POF estimate (default 0.05)")
    parser.add_argument("--v-max", type=float, default=None, metavar="V",
                        help="active, train: top of the analysed speed range [deck units], "
                             "for runs without flutter (censored); train: when the store "
                             "has no v_max attribute")
    parser.add_argument("--model", default=None, metavar="KIND|DECK",
                        help="train: estimator, one of min-of-experts (default; needs the "
                             "store's class_flutter_speed), mixture, gp; active: the tail "
                             "model's deck (the direct chain)")
    parser.add_argument("--expert", default=None, choices=EXPERTS,
                        help="train: the per-mechanism expert (default hump-linear; 'gp' "
                             "for --model gp): Bayesian linear or GP regression, of the speed "
                             "or of the hump latent that lets a crossing disappear")
    parser.add_argument("--reduction", default=None, choices=REDUCTIONS,
                        help="train, GP experts: dimension reduction of the inputs "
                             "(default pls)")
    parser.add_argument("--n-components", type=int, default=None, metavar="K",
                        help="train, GP experts: reduced dimension (default: the GP's "
                             "own choice)")
    parser.add_argument("--holdout", type=float, default=0.2, metavar="FRAC",
                        help="train: fraction of runs held out for the card's metrics "
                             "(default 0.2)")
    parser.add_argument("--seed", type=int, default=0,
                        help="train: seed of the split and the estimator; active: seed of "
                             "the candidates and the kriging (default 0)")
    parser.add_argument("--plot", dest="plot_dir", default=None, metavar="DIR",
                        help="validate: write the validation figures (PNG) into DIR "
                             "(created): predicted vs direct, population CDF and "
                             "density, POF against margin, per-mechanism experts")
    add_json_option(parser, "the card (info, train, retrain), the metrics and the "
                            "written figures (validate) or the POF estimate (active)")


def finalize(args: argparse.Namespace) -> None:
    """Positionals as the action needs them; options only with their actions.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`), checked before :func:`run`.

    Raises
    ------
    UsageError
        Positionals or options that the action does not take.
    """
    from flutterrisk.surrogates.artifact import MODELS

    want = ACTIONS[args.action]
    n = len(args.inputs)
    if want and want[-1].endswith("..."):
        if n < len(want):
            raise UsageError(f"surrogate {args.action} takes {' '.join(want)}, got "
                             f"{n} positional argument(s)")
    elif n != len(want):
        raise UsageError(f"surrogate {args.action} takes "
                         f"{' '.join(want) or 'no positional argument'}, got {n} "
                         "positional argument(s)")
    if args.action == "train":
        if args.out is None:
            raise UsageError("surrogate train needs --out DIR (the artifact folder)")
        args.model = args.model or "min-of-experts"
        if args.model not in MODELS:
            raise UsageError(f"argument --model: invalid choice: {args.model!r} (surrogate "
                             f"train: choose from {', '.join(MODELS)})")
    elif args.action == "active":
        if args.budget is None:
            raise UsageError("surrogate active needs --budget N (most flutter solves)")
        if args.model is None and args.runs is None:
            raise UsageError("surrogate active needs --model DECK (the direct chain) or "
                             "--runs DIR (an active-learning run store to replay)")
    elif args.model is not None:
        raise UsageError(f"--model is an option of 'surrogate train' and 'surrogate "
                         f"active', not of '{args.action}'")
    if args.action not in ("train", "retrain") and args.out is not None:
        raise UsageError(f"--out is an option of 'surrogate train' and 'surrogate "
                         f"retrain', not of '{args.action}'")
    train_opts = {"--expert": args.expert is not None,
                  "--reduction": args.reduction is not None,
                  "--n-components": args.n_components is not None}
    if args.action != "train":
        bad = [k for k, v in train_opts.items() if v]
        if bad:
            raise UsageError(f"{', '.join(bad)}: options of 'surrogate train', not of "
                             f"'{args.action}' (retrain keeps the card's options)")
    active_opts = {"--budget": args.budget is not None, "--runs": args.runs is not None,
                   "--n-dim": args.n_dim is not None,
                   "--subspace": args.subspace is not None, "--no-residual": args.no_residual,
                   "--population": args.population is not None,
                   "--v-max": args.v_max is not None and args.action != "train"}
    if args.action != "active":
        bad = [k for k, v in active_opts.items() if v]
        if bad:
            raise UsageError(f"{', '.join(bad)}: options of 'surrogate active', not of "
                             f"'{args.action}'")
    if args.plot_dir is not None and args.action != "validate":
        raise UsageError(f"--plot is an option of 'surrogate validate', not of "
                         f"'{args.action}'")
    if args.no_original and args.action != "retrain":
        raise UsageError(f"--no-original is an option of 'surrogate retrain', not of "
                         f"'{args.action}'")


def _fmt(x: Any) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def _print_metrics(m: dict[str, Any]) -> None:
    print(f"  class_accuracy {_fmt(m.get('class_accuracy'))}, ks_distance "
          f"{_fmt(m.get('ks_distance'))}, q2 {_fmt(m.get('q2_all'))}, rmse "
          f"{_fmt(m.get('rmse_all'))} on {m.get('n')} runs ({m.get('n_censored')} censored)")
    for c in m.get("q2", {}):
        print(f"  {c}: q2 {_fmt(m['q2'][c])}, rmse {_fmt(m['rmse'][c])} "
              f"({m.get('n_per_mechanism', {}).get(c, '?')} runs)")
    if m.get("n_out_of_domain"):
        print(f"  {m['n_out_of_domain']} runs lie outside the training box (extrapolated)")


def run(args: argparse.Namespace) -> int:
    """Dispatch the action.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0, or 3 (``EXIT_FAILED``) when ``active`` learning did not converge within
        its budget.
    """
    from flutterrisk.surrogates import artifact

    if args.action == "train":
        art = artifact.train_surrogate(Path(args.inputs[0]), Path(args.out), model=args.model,
                                       holdout=args.holdout, seed=args.seed,
                                       expert=args.expert, reduction=args.reduction,
                                       n_components=args.n_components, v_max=args.v_max)
        c = art.card
        print(f"{art.path}: {args.model} on {c['n_train']} runs, metrics on "
              f"{c['n_holdout']} held-out runs")
        _print_metrics(c["metrics"])
        emit_json(args, c)
    elif args.action == "validate":
        if args.plot_dir is not None:  # a bad DIR fails before any work
            from flutterrisk.surrogates.plots import check_plot_dir

            check_plot_dir(args.plot_dir)
        art = artifact.load_surrogate(args.inputs[0])
        runs = artifact.validation_data(art, Path(args.inputs[1]))  # read once
        art, m = artifact.validate_surrogate(art, runs)
        print(f"{art.path} on {args.inputs[1]}:")
        _print_metrics(m)
        doc = {"surrogate": str(art.path), "runs": str(args.inputs[1]),
               "metrics": m, "card_metrics": art.card["metrics"]}
        if args.plot_dir is not None:
            from flutterrisk.surrogates.plots import plot_validation

            rep = plot_validation(art, runs, Path(args.plot_dir))
            print(f"  figures in {rep['dir']} (speeds as {rep['speed_label']}):")
            for f in rep["files"]:
                print(f"    {f}")
            for k, why in rep["skipped"].items():
                print(f"    skipped {k}: {why}")
            for note in rep["notes"]:
                print(f"    note: {note}")
            doc.update({"plots": rep["files"], "plots_skipped": rep["skipped"],
                        "plot_notes": rep["notes"], "speed_label": rep["speed_label"],
                        "v_ref": rep["v_ref"], "pof_vs_margin": rep["pof_vs_margin"]})
        emit_json(args, doc)
    elif args.action == "retrain":
        art, changes = artifact.retrain_surrogate(
            args.inputs[0], [Path(r) for r in args.inputs[1:]],
            out=None if args.out is None else Path(args.out),
            include_original=not args.no_original)
        c = art.card
        print(f"{art.path}: {c['model']} retrained (version {c['version']}) on "
              f"{c['n_train']} runs from {len(c['training_stores'])} store(s), metrics on "
              f"{c['n_holdout']} held-out runs")
        _print_metrics(c["metrics"])
        print("  metric changes (new - old):")
        for k, v in changes.items():
            print(f"    {k}: {_fmt(v['old'])} -> {_fmt(v['new'])} "
                  f"({'n/a' if v['change'] is None else format(v['change'], '+.4g')})")
        emit_json(args, c)
    elif args.action == "active":
        from flutterrisk.cli.common import EXIT_FAILED
        from flutterrisk.surrogates.active_chain import run_active_learning

        res = run_active_learning(
            None if args.model is None else Path(args.model),
            runs=None if args.runs is None else Path(args.runs), budget=args.budget,
            margin=args.margin, n_dim=args.n_dim, target_cov=args.target_cov,
            seed=args.seed, v_max=args.v_max, subspace=args.subspace or "auto",
            residual=not args.no_residual,
            population=None if args.population is None else Path(args.population))
        print(f"POF P[V_f <= {args.margin:g} V_D] = {res['pof']:.4g} (c.o.v. "
              f"{res['cov']:.3g}, beta {res['beta']:.3f}) by {res['method']} with "
              f"{res['n_calls']} flutter solves ({res['n_solved']} new, "
              f"{res['n_replayed']} from the store), {res['n_dim']} features varied")
        if res["n_regions"]:
            print(f"  importance sampling over {res['n_regions']} failure region(s), shares "
                  + ", ".join(f"{x:.2f}" for x in res["region_share"]))
        if not res["trusted"]:
            print("  NOT TRUSTED (the c.o.v. is not an error bar): " + "; ".join(res["flags"]))
        if res["subspace"] == "gradient":
            print(f"  kriging in a {res['subspace_dim']}-dimensional gradient subspace "
                  f"({res['n_subspace_solves']} of the solves built it)")
        if "population_direct" in res:
            d, rp = res["population_direct"], res["population_reproduction"]
            print(f"  population: {d['n']} runs of {res['population']}, direct Monte Carlo "
                  f"POF {d['pof']:.4g} ({d['failures']} failures, 95 % Wilson "
                  f"[{d['wilson95'][0]:.4g}, {d['wilson95'][1]:.4g}]); ratio "
                  f"{res['pof'] / d['pof'] if d['pof'] else float('nan'):.4f}")
            if rp["n"]:
                print(f"  {rp['n']} runs solved again: largest relative difference from "
                      f"the store {rp['max_rel_diff']:.3g}")
        if not res["converged"]:
            print(f"  not converged: the budget of {args.budget} solves stopped the learning")
        emit_json(args, res)
        return 0 if res["converged"] else EXIT_FAILED
    else:
        # the whole artifact is checked (card hash, model hash, allow-list), as validate
        art = artifact.load_surrogate(args.inputs[0])
        card = art.card
        print(f"{art.path}: {card['estimator']['class']} "
              f"(schema {card['schema_version']}, created {card['created']})")
        print(f"  checked: card_sha256 {card['card_sha256'][:12]}..., model.skops "
              f"sha256 {card['model_sha256'][:12]}..., types in the allow-list")
        print(f"  features ({len(card['feature_names'])}): "
              + ", ".join(card["feature_names"]))
        if card.get("classes"):
            print("  mechanism classes: " + ", ".join(card["classes"]))
        print(f"  training store sha256 {card['training_store_sha256']}, deck sha256 "
              f"{card['deck_sha256']}")
        print("  versions: " + ", ".join(f"{k} {v}" for k, v in card["versions"].items()))
        _print_metrics(card["metrics"])
        emit_json(args, card)
    return 0
