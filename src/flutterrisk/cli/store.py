"""``flutterrisk store compact STORE OUT.nc [--json OUT]``: run-store maintenance.

A run store written by ``flutterrisk sample`` is a folder of NetCDF parts (append-only,
see :mod:`flutterrisk.virtual_tests.store`). ``compact`` writes all its runs as one
NetCDF file (atomically), readable by any NetCDF tool and itself a valid run store
(thin layer over :func:`flutterrisk.virtual_tests.store.compact_store`).

Exit status: 0 ok, 1 input error (store missing or unreadable, output not writable),
2 usage.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path

from flutterrisk.cli.common import add_json_option, emit_json, setup

__all__ = [
    "ACTIONS",
    "HELP",
    "add_arguments",
    "run",
]


HELP = "run-store maintenance: compact a store folder into one NetCDF file"

#: action -> its one-line help; each action is an argparse sub-command of ``store``
ACTIONS: dict[str, str] = {
    "compact": "write every run of STORE into one NetCDF file OUT.nc",
}


def _add_compact(p: argparse.ArgumentParser) -> None:
    p.add_argument("store", type=Path, metavar="STORE",
                   help="run store (folder written by 'flutterrisk sample', or one file)")
    p.add_argument("out", type=Path, metavar="OUT.nc", help="NetCDF file to write")
    add_json_option(p, "{store, out, n_runs, n_parts}")


_ADDERS: dict[str, Callable[[argparse.ArgumentParser], None]] = {"compact": _add_compact}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``flutterrisk store ACTION ...``: one sub-command per action of :data:`ACTIONS`
    (today ``compact STORE OUT.nc [--json OUT]``).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the actions are added.
    """
    setup(parser)
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True,
                                title="actions (flutterrisk store ACTION --help)")
    for action, help_line in ACTIONS.items():
        p = sub.add_parser(action, help=help_line, description=help_line)
        setup(p)
        _ADDERS[action](p)
        p.set_defaults(_parser=p)


def run(args: argparse.Namespace) -> int:
    """``store compact``: compact the store (thin layer over ``compact_store``).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0 (bad input raises :class:`~flutterrisk.errors.InputError`).
    """
    from flutterrisk.virtual_tests.store import compact_store

    src: Path = args.store
    n_parts = len(list(src.glob("part-*.nc"))) if src.is_dir() else 1
    ds = compact_store(src, args.out)
    n = int(ds.sizes["run"])
    print(f"{args.out}: {n} runs from {src} ({n_parts} part{'s' if n_parts != 1 else ''})")
    emit_json(args, {"store": str(src), "out": str(args.out), "n_runs": n,
                     "n_parts": n_parts})
    return 0
