"""``flutterrisk modes DECK [--n-modes N] [--subcase ID] [--norm MASS|MAX] [--json OUT]``.

Natural frequencies of a NASTRAN deck from our FE model: prints the tables of
:func:`flutterrisk.structures.fe.subcase_modes.modes_by_subcase` and writes its
``to_dict()``. Without ``--subcase`` every subcase is solved; subcases with the same
SPC, MPC and METHOD share one table.

JSON::

    {"deck", "subcase", "normalization", "modes": [{mode, frequency_hz, eigenvalue,
     generalized_mass, generalized_stiffness}], "autospc", "zero_modes"
     [, "mass_properties"],
     "subcases": [{"subcases": [ids], the same keys}, ...]}

``"subcase"`` is the ``--subcase`` given (null: every subcase); the other top-level
keys repeat the first entry of ``"subcases"``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING

from flutterrisk.cli.common import (
    add_json_option,
    add_subcase_option,
    emit_json,
    setup,
)

if TYPE_CHECKING:
    from flutterrisk.structures.fe.subcase_modes import SubcaseModes

__all__ = [
    "HELP",
    "add_arguments",
    "run",
]


HELP = "natural frequencies of a NASTRAN deck (FE normal modes)"

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Command-line options.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser)
    parser.add_argument("deck", type=Path, help="NASTRAN deck (.bdf/.dat), INCLUDEs allowed")
    parser.add_argument("--n-modes", type=int, default=None, metavar="N", dest="n_modes",
                        help="number of lowest modes (default: the subcase's EIGRL/EIGR)")
    add_subcase_option(parser, "subcase")
    parser.add_argument("--norm", choices=("MASS", "MAX"), default=None,
                        help="mode normalisation (default: the method card's NORM)")
    parser.add_argument("--mass", action="store_true",
                        help="also print the rigid-body mass properties (total mass, c.g., "
                             "inertia about the c.g.; reference PARAM GRDPNT or the origin)")
    add_json_option(parser, "the modes (frequency, eigenvalue, generalised mass and "
                            "stiffness) of every subcase")


def _print_table(path: Path, group: SubcaseModes) -> None:
    res, mp, ids = group.modes, group.mass_properties, group.subcases
    which = "" if not ids else (
        f", subcase{'s' if len(ids) > 1 else ''} {', '.join(str(i) for i in ids)}")
    print(f"REAL EIGENVALUES of {path}{which} ({res.normalization} normalisation)")
    print(f"{'MODE':>6} {'EIGENVALUE':>14} {'RADIANS':>14} {'CYCLES':>14} "
          f"{'GEN. MASS':>14} {'GEN. STIFF.':>14}")
    for i in range(res.n_modes):
        lam = res.eigenvalues[i]
        print(f"{i + 1:>6} {lam:>14.6e} {2 * math.pi * res.frequencies_hz[i]:>14.6e}"
              f" {res.frequencies_hz[i]:>14.6e} {res.generalized_mass[i]:>14.6e}"
              f" {res.generalized_stiffness[i]:>14.6e}")
    if res.autospc:
        print(f"AUTOSPC removed {len(res.autospc)} DOF(s) without stiffness or mass: "
              + "; ".join(res.autospc[:10]) + (" ..." if len(res.autospc) > 10 else ""))
    for z in res.zero_modes:
        print(f"zero-frequency {z}")
    if mp is not None:
        print(f"MASS PROPERTIES (mass units, WTMASS {group.wtmass:g} applied): mass "
              f"{mp.mass:.6e}, c.g. ({mp.cg[0]:.6g}, {mp.cg[1]:.6g}, {mp.cg[2]:.6g})")
        print("  inertia about the c.g. (NASTRAN I(S) convention):")
        for row in mp.inertia:
            print("   " + "  ".join(f"{v:13.6e}" for v in row))


def run(args: argparse.Namespace) -> int:
    """Compute and print the table(s); write JSON when asked (thin layer over
    :func:`~flutterrisk.structures.fe.subcase_modes.modes_by_subcase`).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0 (bad input raises :class:`~flutterrisk.errors.InputError`).
    """
    from flutterrisk.errors import InputError
    from flutterrisk.structures.fe.subcase_modes import modes_by_subcase

    if args.n_modes is not None and args.n_modes < 1:
        raise InputError(f"--n-modes must be >= 1, got {args.n_modes}")
    result = modes_by_subcase(args.deck, n_modes=args.n_modes, subcase=args.subcase,
                              norm=args.norm, mass=args.mass)
    for group in result.groups:
        _print_table(args.deck, group)
    emit_json(args, result.to_dict())
    return 0
