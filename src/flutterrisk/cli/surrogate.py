"""``flutterrisk surrogate train|validate|info|retrain|active|chain-pof``: flutter-speed
surrogates, and small POFs on the direct chain.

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
  [--subspace auto|none|gradient] [--population STORE] [--no-residual]
  [--target-cov C] [--seed S] [--v-max V]``: AK-MCS estimate of the POF
  ``P[V_f <= M V_D]`` with the direct chain as the oracle, every solve kept in the run
  store ``--runs`` (resumable; without ``--model`` the store is replayed)
  (:func:`~flutterrisk.surrogates.active_chain.run_active_learning`);
- ``surrogate chain-pof --model tail.bdf --margin M --budget N [--method lines|importance]
  [--runs DIR] [--target-cov C] [--restarts K] [--no-residual] [--seed S] [--v-max V]``:
  ``P[V_f <= M V_D]`` on the direct chain without a kriging model: the design point of
  each mechanism class from the chain's analytic gradients, a region search by
  restarts, then line sampling (default) or importance sampling at the design points
  (:func:`~flutterrisk.surrogates.chain_importance.form_line_sampling`,
  :func:`~flutterrisk.surrogates.chain_importance.form_importance_sampling`; the
  importance samples are kept in ``--runs``, resumable). For POFs near 1e-7, where the
  kriging's work dominates active learning. ``--e9 V_S``: the margins stage's [E9] at
  ``Y = 1`` instead, ``P[V_a > M V_f / V_S]`` with the flaps-retracted Gumbel airspeed
  integrated along each line (:func:`~flutterrisk.surrogates.chain_e9.e9_line_sampling`).

Each action is an argparse sub-command of ``surrogate`` with its own positionals,
options and help (``flutterrisk surrogate ACTION --help``); an option of another action
is a usage error (``unrecognized arguments``). ``NAME`` is the artifact folder (or
``surrogates/NAME`` when only a name is given).
Thin layer over :func:`~flutterrisk.surrogates.artifact.train_surrogate`,
:func:`~flutterrisk.surrogates.artifact.validate_surrogate`,
:func:`~flutterrisk.surrogates.plots.plot_validation` and
:func:`~flutterrisk.surrogates.artifact.load_surrogate`.

Exit status: 0 ok, 1 input error (store or artifact missing, unreadable, of another
schema, edited, holding types outside the allow-list, other features or
another deck; unwritable output, ``--plot`` an existing file), 2 usage,
3 ``active`` stopped by the budget before its stopping rules held, or ``chain-pof``
not converged or not trusted.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from flutterrisk.cli.common import (
    UsageError,
    add_json_option,
    emit_json,
    out_is_a_folder,
    setup,
)

if TYPE_CHECKING:
    from flutterrisk.surrogates.active_chain import ChainActiveLearning
    from flutterrisk.surrogates.chain_importance import ChainImportanceSampling, ChainLineSampling

__all__ = [
    "ACTIONS",
    "EXPERTS",
    "HELP",
    "MODELS",
    "REDUCTIONS",
    "add_arguments",
    "finalize",
    "run",
]


HELP = ("train, validate, describe and retrain surrogates of the flutter speed (skops + "
        "JSON card); active learning of the POF on the direct chain")

#: action -> its one-line help; each action is an argparse sub-command of ``surrogate``
#: with its own positionals and options
ACTIONS: dict[str, str] = {
    "train": "fit a surrogate on a run store, measure it on held-out runs, save it",
    "validate": "the card's metrics on another run store (optionally with figures)",
    "info": "check an artifact (card and model hashes, allowed types) and print its card",
    "retrain": "refit an artifact's configuration on its training store plus others",
    "active": "AK-MCS estimate of the POF with the direct chain as the oracle",
    "chain-pof": "small POF on the direct chain: FORM design points, then line or "
                 "importance sampling",
}

#: the choices of artifact.MODELS / artifact.EXPERTS / artifact.REDUCTIONS, repeated here
#: so that building the parser does not import the estimators (a test keeps them equal)
MODELS = ("min-of-experts", "mixture", "gp")
EXPERTS = ("hump-linear", "linear", "gp", "hump-gp")
REDUCTIONS = ("none", "pls", "pca", "active_subspace")

_FAILED = ("surrogate active: the budget stopped the learning before its stopping rules "
           "held (the estimate is reported, not converged)")


_FAILED_CHAIN = ("surrogate chain-pof: not converged within the budget, or not trusted "
                 "(the estimate is reported with its flags)")


def _name(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", metavar="NAME",
                   help="artifact folder (or surrogates/NAME when only a name is given)")


def _add_train(p: argparse.ArgumentParser) -> None:
    p.add_argument("runs", metavar="RUNS", help="run store to train on")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="artifact folder to write (e.g. surrogates/NAME)")
    out_is_a_folder(p, "the surrogate artifact (model.skops and card.json)")
    p.add_argument("--model", default="min-of-experts", choices=MODELS,
                   help="estimator: min-of-experts (default; needs the store's "
                        "class_flutter_speed), mixture, gp")
    p.add_argument("--expert", default=None, choices=EXPERTS,
                   help="the per-mechanism expert (default hump-linear; 'gp' for --model "
                        "gp): Bayesian linear or GP regression, of the speed or of the "
                        "hump latent that lets a crossing disappear")
    p.add_argument("--reduction", default=None, choices=REDUCTIONS,
                   help="GP experts: dimension reduction of the inputs (default pls)")
    p.add_argument("--n-components", type=int, default=None, metavar="K",
                   help="GP experts: reduced dimension (default: the GP's own choice)")
    p.add_argument("--holdout", type=float, default=0.2, metavar="FRAC",
                   help="fraction of runs held out for the card's metrics (default 0.2)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the split and the estimator (default 0)")
    p.add_argument("--v-max", type=float, default=None, metavar="V",
                   help="top of the analysed speed range [deck units], for runs without "
                        "flutter (censored), when the store has no v_max attribute")
    add_json_option(p, "the card")


def _add_validate(p: argparse.ArgumentParser) -> None:
    _name(p)
    p.add_argument("runs", metavar="RUNS",
                   help="run store to validate on (the card's features and deck)")
    p.add_argument("--plot", dest="plot_dir", default=None, metavar="DIR",
                   help="write the validation figures (PNG) into DIR (created): predicted "
                        "vs direct, population CDF and density, POF against margin, "
                        "per-mechanism experts")
    add_json_option(p, "the metrics and the written figures")


def _add_info(p: argparse.ArgumentParser) -> None:
    _name(p)
    add_json_option(p, "the card")


def _add_retrain(p: argparse.ArgumentParser) -> None:
    _name(p)
    p.add_argument("runs", nargs="+", metavar="RUNS",
                   help="run store(s) added to the training data")
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write the retrained artifact there instead of replacing NAME")
    out_is_a_folder(p, "the surrogate artifact (model.skops and card.json)")
    p.add_argument("--no-original", action="store_true",
                   help="train on the given stores only, not on the artifact's original "
                        "training store")
    add_json_option(p, "the new card")


def _add_active(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=None, metavar="DECK",
                   help="the tail model's deck (the direct chain)")
    p.add_argument("--budget", type=int, required=True, metavar="N",
                   help="most flutter solves")
    p.add_argument("--runs", default=None, metavar="DIR",
                   help="run store of the solves (resumable; replayed without --model)")
    p.add_argument("--margin", type=float, default=1.15,
                   help="m of the limit state V_f / (m V_D) - 1 (default 1.15)")
    p.add_argument("--n-dim", type=int, default=None, metavar="K",
                   help="leading field features varied (default all)")
    p.add_argument("--subspace", default="auto", choices=("auto", "none", "gradient"),
                   help="kriging on all features (none) or in the subspace of the "
                        "mechanisms' analytic flutter-speed gradients (gradient; "
                        "matched-point decks such as tail2.bdf); default auto: gradient "
                        "for such a deck with >= 10 features varied")
    p.add_argument("--population", default=None, metavar="STORE",
                   help="the runs of a 'flutterrisk sample' store on the same deck are the "
                        "candidates, each solved as that run; the result sets the estimate "
                        "against the store's own Monte Carlo POF")
    p.add_argument("--no-residual", action="store_true",
                   help="field residual 0 (the conditional-mean field of the features); "
                        "default: drawn, the full random model of 'flutterrisk sample'")
    p.add_argument("--target-cov", type=float, default=0.05, metavar="C",
                   help="target c.o.v. of the POF estimate (default 0.05)")
    p.add_argument("--v-max", type=float, default=None, metavar="V",
                   help="top of the analysed speed range [deck units], for runs without "
                        "flutter (censored)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the candidates and the kriging (default 0)")
    add_json_option(p, "the POF estimate")


def _add_chain_pof(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", required=True, metavar="DECK",
                   help="a matched-point deck (a PKNL FLUTTER card at one Mach number, as "
                        "tail2.bdf): the direct chain and its analytic gradients")
    p.add_argument("--margin", type=float, required=True, metavar="M",
                   help="m of P[V_f <= m V_D]")
    p.add_argument("--budget", type=int, default=500, metavar="N",
                   help="most flutter solves, the design points' included (default 500)")
    p.add_argument("--method", default="lines", choices=("lines", "importance"),
                   help="line sampling along each design point (default) or importance "
                        "sampling at them")
    p.add_argument("--runs", default=None, metavar="DIR",
                   help="run store of the importance samples (resumable; importance only)")
    p.add_argument("--target-cov", type=float, default=0.1, metavar="C",
                   help="stop at this c.o.v. (default 0.1)")
    p.add_argument("--restarts", type=int, default=3, metavar="K",
                   help="restarts of the region search (default 3; 0: none, and the "
                        "result is not trusted)")
    p.add_argument("--no-residual", action="store_true",
                   help="field residual 0; default: drawn, the full random model")
    p.add_argument("--v-max", type=float, default=None, metavar="V",
                   help="top of the analysed speed range [deck units], for samples "
                        "without flutter (importance only)")
    p.add_argument("--e9", type=float, default=None, metavar="V_S",
                   help="[E9] at Y = 1 instead: P[V_a > M V_f / V_S], V_a the flaps-"
                        "retracted Gumbel airspeed (units of V_D), V_S the flutter speed "
                        "at U = 1 [deck units] (lines only)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the restarts, lines or samples (default 0)")
    add_json_option(p, "the POF estimate")


_ADDERS: dict[str, Callable[[argparse.ArgumentParser], None]] = {
    "train": _add_train, "validate": _add_validate, "info": _add_info,
    "retrain": _add_retrain, "active": _add_active, "chain-pof": _add_chain_pof}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``flutterrisk surrogate ACTION ...``: one sub-command per action.

    Each action of :data:`ACTIONS` is an argparse sub-parser with its own positionals,
    options and ``--help`` (see the module docstring).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the actions are added.
    """
    setup(parser, failed=_FAILED)
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True,
                                title="actions (flutterrisk surrogate ACTION --help)")
    for action, help_line in ACTIONS.items():
        p = sub.add_parser(action, help=help_line, description=help_line)
        setup(p, failed=_FAILED if action == "active" else
              _FAILED_CHAIN if action == "chain-pof" else None)
        _ADDERS[action](p)
        p.set_defaults(_parser=p)


def finalize(args: argparse.Namespace) -> None:
    """The checks across options argparse does not make: ``active`` needs a deck or a
    store to replay; ``chain-pof``'s store options go with importance sampling.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`), checked before :func:`run`.

    Raises
    ------
    UsageError
        ``surrogate active`` with neither ``--model`` nor ``--runs``; ``surrogate
        chain-pof --method lines`` with ``--runs`` or ``--v-max``.
    """
    if args.action == "active" and args.model is None and args.runs is None:
        raise UsageError("surrogate active needs --model DECK (the direct chain) or "
                         "--runs DIR (an active-learning run store to replay)")
    if (args.action == "chain-pof" and args.method == "lines"
            and (args.runs is not None or args.v_max is not None)):
        raise UsageError("surrogate chain-pof: --runs and --v-max are options of --method "
                         "importance (line sampling keeps no run store)")
    if args.action == "chain-pof" and args.e9 is not None and args.method != "lines":
        raise UsageError("surrogate chain-pof: --e9 goes with --method lines (the airspeed "
                         "is integrated along each line)")


def _fmt(x: Any) -> str:
    return "n/a" if x is None else f"{x:.4g}"


def _print_metrics(m: dict[str, Any]) -> None:
    """Print a card's metrics: per mechanism class (a speed surrogate: ``q2`` and
    ``rmse`` are dicts by class) or one number (a damage-ratio surrogate: ``q2`` and
    ``rmse_pct`` are scalars, ``q2_by_zone`` a dict by damage zone)."""
    if isinstance(m.get("q2"), dict) or "q2_all" in m:
        _print_class_metrics(m)
    else:
        _print_scalar_metrics(m)
    if m.get("n_out_of_domain"):
        print(f"  {m['n_out_of_domain']} runs lie outside the training box (extrapolated)")


def _print_class_metrics(m: dict[str, Any]) -> None:
    print(f"  class_accuracy {_fmt(m.get('class_accuracy'))}, ks_distance "
          f"{_fmt(m.get('ks_distance'))}, q2 {_fmt(m.get('q2_all'))}, rmse "
          f"{_fmt(m.get('rmse_all'))} on {m.get('n')} runs ({m.get('n_censored')} censored)")
    for c in m.get("q2") or {}:
        print(f"  {c}: q2 {_fmt(m['q2'][c])}, rmse {_fmt(m.get('rmse', {}).get(c))} "
              f"({m.get('n_per_mechanism', {}).get(c, '?')} runs)")


def _print_scalar_metrics(m: dict[str, Any]) -> None:
    rmse = (f"rmse {_fmt(m['rmse_pct'])} %" if "rmse_pct" in m
            else f"rmse {_fmt(m.get('rmse'))}")
    line = f"  q2 {_fmt(m.get('q2'))}, {rmse}"
    if "noise_sd_pct" in m:
        line += f", noise sd {_fmt(m['noise_sd_pct'])} %"
    print(line)
    if m.get("held_out"):
        print(f"  held out: {m['held_out']}")
    for zone, q2 in (m.get("q2_by_zone") or {}).items():
        print(f"  {zone}: q2 {_fmt(q2)}")


def _train(args: argparse.Namespace) -> int:
    from flutterrisk.surrogates import artifact

    art = artifact.train_surrogate(Path(args.runs), Path(args.out), model=args.model,
                                   holdout=args.holdout, seed=args.seed,
                                   expert=args.expert, reduction=args.reduction,
                                   n_components=args.n_components, v_max=args.v_max)
    c = art.card
    print(f"{art.path}: {args.model} on {c['n_train']} runs, metrics on "
          f"{c['n_holdout']} held-out runs")
    _print_metrics(c["metrics"])
    emit_json(args, c)
    return 0


def _validate(args: argparse.Namespace) -> int:
    from flutterrisk.surrogates import artifact

    if args.plot_dir is not None:  # a bad DIR fails before any work
        from flutterrisk.surrogates.plots import check_plot_dir

        check_plot_dir(args.plot_dir)
    art = artifact.load_surrogate(args.name)
    runs = artifact.validation_data(art, Path(args.runs))  # read once
    art, m = artifact.validate_surrogate(art, runs)
    print(f"{art.path} on {args.runs}:")
    _print_metrics(m.to_dict())
    doc = {"surrogate": str(art.path), "runs": str(args.runs),
           "metrics": m.to_dict(), "card_metrics": art.card["metrics"]}
    if args.plot_dir is not None:
        from flutterrisk.surrogates.plots import plot_validation

        rep = plot_validation(art, runs, Path(args.plot_dir))
        print(f"  figures in {rep.dir} (speeds as {rep.speed_label}):")
        for f in rep.files:
            print(f"    {f}")
        for k, why in rep.skipped.items():
            print(f"    skipped {k}: {why}")
        for note in rep.notes:
            print(f"    note: {note}")
        doc.update({"plots": rep.files, "plots_skipped": rep.skipped,
                    "plot_notes": rep.notes, "speed_label": rep.speed_label,
                    "v_ref": rep.v_ref,
                    "pof_vs_margin": [r.to_dict() for r in rep.pof_vs_margin]})
    emit_json(args, doc)
    return 0


def _retrain(args: argparse.Namespace) -> int:
    from flutterrisk.surrogates import artifact

    art, changes = artifact.retrain_surrogate(
        args.name, [Path(r) for r in args.runs],
        out=None if args.out is None else Path(args.out),
        include_original=not args.no_original)
    c = art.card
    print(f"{art.path}: {c['model']} retrained (version {c['version']}) on "
          f"{c['n_train']} runs from {len(c['training_stores'])} store(s), metrics on "
          f"{c['n_holdout']} held-out runs")
    _print_metrics(c["metrics"])
    print("  metric changes (new - old):")
    for k, v in changes.changes.items():
        print(f"    {k}: {_fmt(v.old)} -> {_fmt(v.new)} "
              f"({'n/a' if v.change is None else format(v.change, '+.4g')})")
    emit_json(args, c)
    return 0


def _print_active(res: ChainActiveLearning, args: argparse.Namespace) -> None:
    print(f"POF P[V_f <= {args.margin:g} V_D] = {res.pof:.4g} (c.o.v. "
          f"{res.cov:.3g}, beta {res.beta:.3f}) by {res.method} with "
          f"{res.n_calls} flutter solves ({res.n_solved} new, "
          f"{res.n_replayed} from the store), {res.n_dim} features varied")
    if res.n_regions:
        print(f"  importance sampling over {res.n_regions} failure region(s), shares "
              + ", ".join(f"{x:.2f}" for x in res.region_share))
    if not res.trusted:
        print("  NOT TRUSTED (the c.o.v. is not an error bar): " + "; ".join(res.flags))
    if res.subspace == "gradient":
        print(f"  kriging in a {res.subspace_dim}-dimensional gradient subspace "
              f"({res.n_subspace_solves} of the solves built it)")
    d, rp = res.population_direct, res.population_reproduction
    if d is not None and rp is not None:
        print(f"  population: {d.n} runs of {res.population}, direct Monte Carlo "
              f"POF {d.pof:.4g} ({d.failures} failures, 95 % Wilson "
              f"[{d.wilson95[0]:.4g}, {d.wilson95[1]:.4g}]); ratio "
              f"{res.pof / d.pof if d.pof else float('nan'):.4f}")
        if rp.n:
            print(f"  {rp.n} runs solved again: largest relative difference from "
                  f"the store {rp.max_rel_diff:.3g}")
    if not res.converged:
        print(f"  not converged: the budget of {args.budget} solves stopped the learning")


def _active(args: argparse.Namespace) -> int:
    from flutterrisk.cli.common import EXIT_FAILED
    from flutterrisk.surrogates.active_chain import run_active_learning

    res = run_active_learning(
        None if args.model is None else Path(args.model),
        runs=None if args.runs is None else Path(args.runs), budget=args.budget,
        margin=args.margin, n_dim=args.n_dim, target_cov=args.target_cov,
        seed=args.seed, v_max=args.v_max, subspace=args.subspace,
        residual=not args.no_residual,
        population=None if args.population is None else Path(args.population))
    _print_active(res, args)
    emit_json(args, res.to_dict())
    return 0 if res.converged else EXIT_FAILED


def _print_chain_pof(res: ChainLineSampling | ChainImportanceSampling,
                     args: argparse.Namespace) -> None:
    method = "line sampling" if args.method == "lines" else "importance sampling"
    what = (f"[E9] at Y = 1, P[V_a > {args.margin:g} V_f / {args.e9:g}]"
            if getattr(args, "e9", None) is not None else f"P[V_f <= {args.margin:g} V_D]")
    print(f"POF {what} = {res.pof:.4g} (c.o.v. {res.cov:.3g}) by "
          f"FORM design points and {method} on the direct chain, {res.n_solves} flutter "
          f"solves ({res.n_design_solves} for the design points)")
    for d in res.design_points:
        where = (f"beta {d.beta:.4f} (FORM {d.form_pof:.3g})" if d.beta is not None
                 else d.reason)
        print(f"  {d.mechanism_class or 'restart'}: {where}")
    print(f"  region search: {len(res.restarts_new_regions)} restarts, new regions "
          f"{sum(res.restarts_new_regions)}")
    if not res.trusted:
        print("  NOT TRUSTED (the c.o.v. is not an error bar): " + "; ".join(res.flags))
    if not res.converged:
        print(f"  not converged: the budget of {args.budget} solves stopped it above "
              f"c.o.v. {args.target_cov:g}")
    print(f"  not seen: {res.limitations}")


def _chain_pof(args: argparse.Namespace) -> int:
    from flutterrisk.cli.common import EXIT_FAILED
    from flutterrisk.surrogates import chain_importance
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    ev = TailEvaluator(Path(args.model), damage="none", seed=int(args.seed))
    kw: dict[str, Any] = {"margin": args.margin, "budget": args.budget,
                          "target_cov": args.target_cov, "seed": args.seed,
                          "residual": not args.no_residual, "n_restarts": args.restarts}
    res: ChainLineSampling | ChainImportanceSampling
    if args.e9 is not None:
        from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
        from flutterrisk.surrogates.chain_e9 import e9_line_sampling

        res = e9_line_sampling(ev, v_scale=args.e9, airspeed=FLAPS_RETRACTED, **kw)
    elif args.method == "lines":
        res = chain_importance.form_line_sampling(ev, **kw)
    else:
        res = chain_importance.form_importance_sampling(
            ev, runs=None if args.runs is None else Path(args.runs), v_max=args.v_max, **kw)
    _print_chain_pof(res, args)
    emit_json(args, res.to_dict())
    return 0 if res.resolved else EXIT_FAILED


def _info(args: argparse.Namespace) -> int:
    from flutterrisk.surrogates import artifact

    # the whole artifact is checked (card hash, model hash, allow-list), as validate
    art = artifact.load_surrogate(args.name)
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


_RUNNERS: dict[str, Callable[[argparse.Namespace], int]] = {
    "train": _train, "validate": _validate, "info": _info, "retrain": _retrain,
    "active": _active, "chain-pof": _chain_pof}


def run(args: argparse.Namespace) -> int:
    """Dispatch the action.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0, or 3 (``EXIT_FAILED``) when ``active`` learning did not
        converge within its budget.
    """
    return _RUNNERS[args.action](args)
