"""``flutterrisk modes DECK [--n-modes N] [--subcase ID] [--norm MASS|MAX] [--json OUT]``.

Natural frequencies of a NASTRAN deck from our FE model (thin layer over
:class:`flutterrisk.structures.fe.FEModel`, as
:func:`flutterrisk.structures.fe.compute_modes`). Without ``--subcase`` every
subcase is solved; subcases with the same SPC, MPC and METHOD share one table.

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
from typing import Any

from flutterrisk.cli.common import (
    add_json_option,
    add_subcase_option,
    emit_json,
    setup,
)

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


def _groups(deck: Any, subcase: int | None) -> list[list[int | None]]:
    """Subcase ids to solve, grouped by (SPC, MPC, METHOD)."""
    if subcase is not None:
        return [[deck.subcase(subcase).id]]
    subs = list(getattr(deck, "subcases", []) or [])
    if not subs:
        return [[None]]
    groups: dict[tuple[Any, Any, Any], list[int | None]] = {}
    for sc in subs:
        groups.setdefault((sc.spc, sc.mpc, sc.method), []).append(sc.id)
    return list(groups.values())


def _print_table(path: Path, ids: list[int | None], res: Any, mp: Any, wtmass: float) -> None:
    which = "" if ids == [None] else (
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
        print(f"MASS PROPERTIES (mass units, WTMASS {wtmass:g} applied): mass "
              f"{mp.mass:.6e}, c.g. ({mp.cg[0]:.6g}, {mp.cg[1]:.6g}, {mp.cg[2]:.6g})")
        print("  inertia about the c.g. (NASTRAN I(S) convention):")
        for row in mp.inertia:
            print("   " + "  ".join(f"{v:13.6e}" for v in row))


def _entry(ids: list[int | None], res: Any, mp: Any) -> dict[str, Any]:
    out: dict[str, Any] = {
        "subcases": [] if ids == [None] else ids,
        "normalization": res.normalization,
        "modes": [
            {"mode": i + 1, "frequency_hz": res.frequencies_hz[i],
             "eigenvalue": res.eigenvalues[i], "generalized_mass": res.generalized_mass[i],
             "generalized_stiffness": res.generalized_stiffness[i]}
            for i in range(res.n_modes)
        ],
        "autospc": res.autospc,
        "zero_modes": res.zero_modes,
    }
    if mp is not None:
        out["mass_properties"] = {"mass": mp.mass, "cg": mp.cg, "inertia_cg": mp.inertia,
                                  "reference": mp.reference}
    return out


def run(args: argparse.Namespace) -> int:
    """Compute and print the table(s); write JSON when asked.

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
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.structures.fe import FEModel

    if args.n_modes is not None and args.n_modes < 1:
        raise InputError(f"--n-modes must be >= 1, got {args.n_modes}")
    deck = read_deck(args.deck)
    entries = []
    for ids in _groups(deck, args.subcase):
        model = FEModel.from_deck(deck, subcase=ids[0])
        res = model.modes(n_modes=args.n_modes, norm=args.norm)
        mp = model.mass_properties() if args.mass else None
        _print_table(args.deck, ids, res, mp, model.wtmass)
        entries.append(_entry(ids, res, mp))
    first = {k: v for k, v in entries[0].items() if k != "subcases"}
    emit_json(args, {"deck": str(args.deck), "subcase": args.subcase, **first,
                     "subcases": entries})
    return 0
