"""``flutterrisk sample MODEL [--n-runs N] [--damage D] [--out runs.nc] [--json OUT|-] ...``.

Virtual tests (Monte Carlo structural variants) into a run store; thin layer over
:func:`flutterrisk.virtual_tests.sample.sample_virtual_tests`. Exit status 3 when
some runs failed (their reasons are in the store's ``reason`` variable).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from flutterrisk.cli.common import (
    EXIT_FAILED,
    add_json_option,
    emit_json,
    setup,
)

__all__ = [
    "HELP",
    "add_arguments",
    "run",
]


HELP = "virtual tests: Monte Carlo structural variants into a NetCDF run store"

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``flutterrisk sample``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser, failed="some runs failed (reasons in the store's 'reason' variable)")
    parser.add_argument("model", type=Path, metavar="MODEL",
                        help="NASTRAN deck (e.g. models/tail/tail.bdf); its side file "
                             "<stem>_panels.json sits next to it, or give --panels")
    parser.add_argument("--panels", type=Path, default=None, metavar="FILE",
                        help="panel side file (default <stem>_panels.json next to MODEL; "
                             "'flutterrisk init' drafts one)")
    parser.add_argument("--n-runs", type=int, default=2000, dest="n_runs", metavar="N",
                        help="total number of runs (default 2000)")
    parser.add_argument("--damage", default="none",
                        help="none | random | size=150mm[,type=hole|delamination]"
                             "[,repair=FRACTION][,mass=KG] (one damage on the fin box "
                             "skins) | zone=NAME[+NAME]|all,size=A-Bmm[,count=A-B]"
                             "[,p_repair=P][,repair=A-B][,mass=A-B][,weights=area|equal] "
                             "(1-5 damages over the side file's damage_zones; default "
                             "none)")
    parser.add_argument("--out", type=Path, default=Path("runs.nc"),
                        help="NetCDF run store, created or resumed (default runs.nc)")
    par = parser.add_mutually_exclusive_group()
    par.add_argument("--workers", type=int, default=1, help="local worker processes")
    par.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                     help="Dask distributed scheduler address")
    parser.add_argument("--wait-lock", type=float, nargs="?", const=math.inf, default=0.0,
                        dest="wait_lock", metavar="SECONDS",
                        help="when another process writes --out, wait for it to finish "
                             "(up to SECONDS; without a value, as long as it takes) "
                             "instead of refusing at once; the runs it wrote are then "
                             "not computed again")
    parser.add_argument("--seed", type=int, default=0, help="experiment seed (default 0)")
    parser.add_argument("--chunk-size", type=int, default=None,
                        help="runs per atomic write of the store")
    parser.add_argument("--n-freq", type=int, default=8,
                        help="natural frequencies kept per run (default 8)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json_option(parser, "a summary (counts, mean/COV overall and per mechanism)")


#: first bytes of the files a run store can be: NetCDF-4 (HDF5) and NetCDF classic
_STORE_SIGNATURES = (b"\x89HDF\r\n\x1a\n", b"CDF\x01", b"CDF\x02", b"CDF\x05")


def _check_out_store(out: Path) -> None:
    """Refuse an ``--out`` that is an existing file but no NetCDF file (no run store)."""
    from flutterrisk.errors import InputError

    if not out.is_file():
        return
    with out.open("rb") as fh:
        head = fh.read(8)
    if not head.startswith(_STORE_SIGNATURES):
        raise InputError(f"--out {str(out)!r} is an existing file that is not a NetCDF run "
                         "store; expected a run store to resume (a folder written by "
                         "'flutterrisk sample', or one NetCDF file) or a new path")


def run(args: argparse.Namespace) -> int:
    """Run or resume the virtual tests and print a summary (exit 3 if runs failed).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0, or 3 (``EXIT_FAILED``) when runs failed.
    """
    from flutterrisk.errors import InputError, Terminated
    from flutterrisk.virtual_tests.sample import sample_virtual_tests, summarize

    if args.model.is_dir():
        raise InputError(f"MODEL {str(args.model)!r} is a directory; expected a NASTRAN deck "
                         "file (e.g. models/tail/tail.bdf)")
    if not args.model.is_file():
        raise InputError(f"MODEL {str(args.model)!r}: deck not found")
    _check_out_store(args.out)
    try:
        ds = sample_virtual_tests(
            args.model, n=args.n_runs, damage=args.damage, out=args.out,
            workers=args.workers, scheduler=args.scheduler, seed=args.seed,
            chunk_size=args.chunk_size, progress=not args.no_progress, n_freq=args.n_freq,
            wait_lock=args.wait_lock, side_file=args.panels,
        )
    except (KeyboardInterrupt, Terminated):
        _tell_stored(args.out)
        raise
    s = summarize(ds).to_dict()
    fs = s["flutter_speed"]
    print(f"{args.out}: {s['n_runs']} runs ({s['n_ok']} ok, {s['n_no_flutter']} without "
          f"flutter below V_max, {s['n_failed']} failed)")
    if fs["n"]:
        print(f"flutter speed: mean {fs['mean']:.6g}, COV {100 * fs['cov']:.3g} % "
              f"over {fs['n']} runs")
        for name, st in s["by_mechanism"].items():
            print(f"  {name:>12s}: {st['n']:6d} runs, mean {st['mean']:.6g}, "
                  f"COV {100 * st['cov']:.3g} %")
    emit_json(args, {"store": str(args.out), "attrs": dict(ds.attrs), **s})
    failed = int(s["n_failed"])
    if failed:
        print(f"{failed} runs failed; their reasons are in the store's 'reason' variable",
              file=sys.stderr)
        return EXIT_FAILED
    return 0


def _tell_stored(out: Path) -> None:
    """After an interrupt: how many runs the store holds, and how to go on."""
    from flutterrisk.errors import FlutterRiskError
    from flutterrisk.virtual_tests.store import load_store

    try:
        n = int(load_store(out).sizes["run"])
    except FlutterRiskError:
        n = 0
    print(f"{out}: {n} finished runs on disk; rerun the same command to compute the rest",
          file=sys.stderr)
