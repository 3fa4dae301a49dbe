"""``flutterrisk fleet CASE [--method mc|bayes|grid] [--seed S] [--out FILE.nc] [--json OUT|-]``.

Fleet POF from a small case file; thin layer over
:func:`flutterrisk.bayes.fleet_case.run_fleet_case`.
"""

from __future__ import annotations

import argparse

from flutterrisk.cli.common import EXIT_FAILED, add_json_option, emit_json, setup

__all__ = [
    "HELP",
    "add_arguments",
    "run",
]


HELP = "fleet probability of flutter failure from a small TOML/YAML case (mc, bayes, grid)"

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of the ``fleet`` command.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser, failed="a bayes run does not meet the convergence diagnostics "
                         "(r_hat <= 1.01, ESS >= 400, no divergences)")
    parser.add_argument("case", help="case file (.toml, .yaml/.yml or .json)")
    parser.add_argument("--method", choices=("mc", "bayes", "grid"),
                        help="override the case's method: mc (redesign Monte Carlo), "
                             "bayes (PyMC hierarchical model), grid (exact, one fleet)")
    parser.add_argument("--seed", type=int, help="override the case's random seed")
    parser.add_argument("--out", metavar="FILE.nc", default=None,
                        help="(bayes) save the InferenceData as NetCDF")
    add_json_option(parser, "the result")


def run(args: argparse.Namespace) -> int:
    """Run the case, print a summary, write ``--json``.

    Exit status 0; 1 for bad input (by the dispatcher); 3 when a bayes run does not
    meet the convergence diagnostics (r_hat <= 1.01, ESS >= 400, no divergences).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0, or 3 (``EXIT_FAILED``) when a bayes run does not meet the
        convergence diagnostics.
    """
    from flutterrisk.bayes.fleet_case import format_result, run_fleet_case

    res = run_fleet_case(args.case, method=args.method, seed=args.seed, netcdf=args.out)
    print(format_result(res))
    emit_json(args, res.to_dict())
    diag = res.diagnostics
    return 0 if diag is None or diag["passed"] else EXIT_FAILED
