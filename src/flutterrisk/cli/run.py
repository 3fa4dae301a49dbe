"""``flutterrisk run CONFIG.toml [--out DIR] [--set TABLE.KEY=VALUE ...] [--json OUT|-]
[--regenerate]``: the main job.

Nominal flutter of the deck, virtual-test summary, surrogate validation, fleet POF with
flight tests (Monte Carlo and Bayesian), service-life POF with damage and inspections,
POF versus design margin; writes the figures, ``summary.json`` and the self-contained
``report.html`` into ``--out``. A thin layer over :func:`flutterrisk.job.run_job` and
:func:`flutterrisk.report.write_report`. The config schema: ``flutterrisk run --schema``
(and :mod:`flutterrisk.job.config`); the shipped example is
``models/tail/demo/tail_job.toml``.

Exit status 3 when the Bayesian diagnostics are not met (r_hat, ESS, divergences) or
some virtual tests of the store failed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flutterrisk.cli.common import (
    EXIT_FAILED,
    UsageError,
    add_json_option,
    emit_json,
    out_is_a_folder,
    setup,
)

__all__ = [
    "HELP",
    "add_arguments",
    "finalize",
    "run",
]


HELP = "the main job: deck in, fleet and life POF out, with an HTML report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``flutterrisk run``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser, failed="the Bayesian diagnostics were not met or virtual tests failed")
    parser.add_argument("config", nargs="?", type=Path, default=None, metavar="CONFIG",
                        help="job config (TOML), e.g. models/tail/demo/tail_job.toml")
    parser.add_argument("--out", type=Path, default=Path("out/run"), metavar="DIR",
                        help="output folder: figures, summary.json, report.html "
                             "(default out/run)")
    out_is_a_folder(parser, "the job's figures, summary.json and report.html")
    parser.add_argument("--regenerate", action="store_true",
                        help="remake the config's run store and surrogate artifact")
    parser.add_argument("--no-report", action="store_true", help="no report.html")
    parser.add_argument("--no-progress", action="store_true", help="no progress output")
    parser.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                        dest="overrides",
                        help="a config setting over the file's (a TOML value; repeatable), "
                             "e.g. --set margins.active=true")
    parser.add_argument("--schema", action="store_true",
                        help="print the config schema (tables, keys, defaults) and exit")
    add_json_option(parser, "the job summary (summary.json)")


def finalize(args: argparse.Namespace) -> None:
    """CONFIG is required unless ``--schema``.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`), checked before :func:`run`.

    Raises
    ------
    UsageError
        No CONFIG and no ``--schema``.
    """
    if args.config is None and not args.schema:
        raise UsageError("the following arguments are required: CONFIG")


def run(args: argparse.Namespace) -> int:
    """Run the job, print its headline, write the report (exit 3: checks not met).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0, or 3 (``EXIT_FAILED``) when the job's checks are not met.
    """
    if args.schema:
        from flutterrisk.job import schema_text

        print(schema_text())
        return 0
    from flutterrisk.job import headline, load_config, run_job

    cfg = load_config(args.config, args.overrides)
    res = run_job(cfg, args.out, regenerate=args.regenerate, progress=not args.no_progress)
    if not args.no_report:
        from flutterrisk.report import write_report

        print(f"report: {write_report(res)}")
    for line in headline(res):
        print(line)
    emit_json(args, res.to_dict())
    s = res.summary
    ok = s["virtual_tests"]["n_failed"] == 0
    if "fleet" in s:
        ok = ok and bool(s["fleet"]["bayes"]["diagnostics"]["passed"])
    return 0 if ok else EXIT_FAILED
