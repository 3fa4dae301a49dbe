"""``flutterrisk init DECK [--out DIR] [--v-dive V] [--n-runs N] [--subcase ID] ...``.

Drafts the panel side file and a runnable job config (``DIR/job.toml``) from a NASTRAN
SOL 145 deck alone, and prints what it assumed and where to change it; thin layer over
:func:`flutterrisk.virtual_tests.draft.draft_job`.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from flutterrisk.cli.common import (
    add_json_option,
    add_subcase_option,
    emit_json,
    out_is_a_folder,
    setup,
)

__all__ = [
    "HELP",
    "add_arguments",
    "run",
]

HELP = "draft the panel side file and a runnable job.toml from a SOL 145 deck"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``flutterrisk init``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The subcommand's parser, to which the options are added.
    """
    setup(parser)
    parser.add_argument("deck", type=Path, metavar="DECK", help="NASTRAN SOL 145 deck (.bdf)")
    parser.add_argument("--out", type=Path, default=Path("flutterrisk_job"), metavar="DIR",
                        help="folder of the drafted files (default flutterrisk_job)")
    out_is_a_folder(parser, "the drafted side file and job.toml")
    parser.add_argument("--v-dive", type=float, default=None, dest="v_dive", metavar="V",
                        help="design dive speed V_D in the deck's velocity unit (required: "
                             "no NASTRAN card states it)")
    parser.add_argument("--n-runs", type=int, default=240, dest="n_runs", metavar="N",
                        help="virtual tests of the job (virtual_tests.n_runs, default 240)")
    add_subcase_option(parser, "the deck's first subcase with an FMETHOD")
    parser.add_argument("--fmethod", type=int, default=None, metavar="SID",
                        help="analyse FLUTTER SID instead of the case control's FMETHOD "
                             "(in memory: the deck is not rewritten)")
    parser.add_argument("--length-unit", type=float, default=None, dest="length_unit_m",
                        metavar="M", help="metres per deck length unit (default: from AERO "
                                          "RHOREF's unit system)")
    parser.add_argument("--pilot", type=int, default=30, metavar="N",
                        help="pilot runs that decide the mechanism classes (default 30; 0: "
                             "one class)")
    parser.add_argument("--seed", type=int, default=0, help="pilot sample seed (default 0)")
    parser.add_argument("--workers", type=int, default=2,
                        help="virtual_tests.workers of the job (default 2)")
    parser.add_argument("--damage-zone", action="append", default=[], dest="damage_zone",
                        metavar="NAME=RULE",
                        help="a damage zone of shell elements by rule, repeatable: "
                             "pid:1,2 | elements:1-40 | box:x0,y0,z0,x1,y1,z1 (terms joined "
                             "by ';' must all hold); default none")
    parser.add_argument("--panel", action="append", default=[], dest="panel",
                        metavar="NAME=RULE",
                        help="a panel of elements by rule, repeatable, taken out of the "
                             "per-card panels: pid:1,2 | elements:1-40 | box:x0,y0,z0,x1,y1,"
                             "z1 (terms joined by ';' must all hold)")
    parser.add_argument("--matched", action="store_true",
                        help="virtual tests at the matched point of the FLUTTER card's one "
                             "Mach (EAS, ISA; SI decks), not at the card's density")
    parser.add_argument("--force", action="store_true",
                        help="replace drafted files already in DIR")
    add_json_option(parser, "what was drafted (files, assumptions, nominal flutter)")


def run(args: argparse.Namespace) -> int:
    """Draft the files and print the assumptions.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of :func:`add_arguments`.

    Returns
    -------
    int
        The exit status, 0 (bad input raises :class:`~flutterrisk.errors.InputError`).
    """
    from flutterrisk.errors import InputError
    from flutterrisk.virtual_tests.draft import draft_job
    from flutterrisk.virtual_tests.zones import parse_zone_rule

    zones: dict = {}
    for text in args.damage_zone:
        name, rule = parse_zone_rule(text)
        if name in zones:
            raise InputError(f"--damage-zone: zone {name!r} given twice")
        zones[name] = rule
    rules: dict = {}
    for text in args.panel:
        name, rule = parse_zone_rule(text, "--panel")
        if name in rules:
            raise InputError(f"--panel: panel {name!r} given twice")
        rules[name] = rule
    d = draft_job(args.deck, args.out, v_dive=args.v_dive, n_runs=args.n_runs,
                  subcase=args.subcase, fmethod=args.fmethod,
                  length_unit_m=args.length_unit_m, workers=args.workers,
                  overwrite=args.force, pilot=args.pilot, seed=args.seed,
                  damage_zones=zones, matched=args.matched, panel_rules=rules)
    n = d.nominal
    u = n["unit"]
    print(f"wrote {d.side_file}")
    print(f"wrote {d.job_file}")
    c = n["chain"]
    print(f"nominal flutter: {n['deck']['speed']:.6g} {u}, {n['deck']['frequency_hz']:.4g} Hz "
          f"({n['deck']['mechanism']}); through the sampler's chain: "
          + (f"{c['speed']:.6g} {u}" if c["status"] == "ok" else c["status"])
          + f"; {n['n_features']} random-field features")
    print("assumed (change it in):")
    for line in d.assumptions:
        print(f"  - {line}")
    print(f"next: flutterrisk run {d.job_file} --out {d.job_file.parent / 'report'}")
    emit_json(args, {"side_file": str(d.side_file), "job_file": str(d.job_file),
                     "assumptions": d.assumptions, "nominal": d.nominal})
    return 0
