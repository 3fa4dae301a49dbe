"""``flutterrisk flutter [DECK] [--case NAME] [--method M] [--subcase ID] [--json OUT] ...``.

Without ``DECK``: solve a built-in validation case (:func:`flutterrisk.problems.cases.load_case`)
and print the velocity-damping-frequency table of every branch and the flutter
points. With ``DECK``: run the NASTRAN SOL 145 deck pipeline
(:func:`flutterrisk.problems.deck.flutter_deck`) and print its table.

JSON of a built-in case (SI units)::

    {"case": ..., "method": ..., "density": ..., "mach": ...,
     "flutter_points": [{"velocity", "frequency_hz", "density", "mach", "mode",
                         "mechanism", ... , "reduced_velocity" (typical section)}],
     "divergence_points": [...], "velocities": [...],
     "modes": [{"mode", "name", "damping": [...], "frequency_hz": [...]}],
     "reference": {...}, "units": {...}}

JSON of a deck: :meth:`flutterrisk.problems.deck.DeckFlutterResult.to_dict`, whose
``"units"`` are the deck's (:func:`flutterrisk.problems.deck.deck_units`: identified from
AERO RHOREF, else "deck length unit/s"). NaN/inf are written as null
(:mod:`flutterrisk.jsonio`).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from flutterrisk.cli.common import add_json_option, add_subcase_option, emit_json, setup
from flutterrisk.flutter.methods import method_names
from flutterrisk.jsonio import to_jsonable
from flutterrisk.problems.cases import CASES, run_flutter_case

HELP = "flutter analysis of a built-in case or a NASTRAN SOL 145 deck"

#: every name and alias of the one registry (:mod:`flutterrisk.flutter.methods`)
METHOD_NAMES = method_names(aliases=True)

__all__ = ["HELP", "add_arguments", "run", "run_flutter_case", "solution_json"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Command-line options.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser)
    parser.add_argument("deck", nargs="?", type=Path, default=None,
                        help="NASTRAN SOL 145 deck (.bdf); omit to run a built-in --case")
    parser.add_argument("--case", choices=CASES, default=None,
                        help="built-in validation case (default typical-section)")
    parser.add_argument("--method", choices=METHOD_NAMES, default=None,
                        help="flutter method (default pk; for a deck: the FLUTTER card's; "
                             "pknl on decks only)")
    add_subcase_option(parser, "subcase of the deck with an FMETHOD")
    parser.add_argument("--tol", type=float, default=None,
                        help="relative tolerance of the flutter speed (solver default)")
    add_json_option(parser, "the flutter points and V-g-f tables (units: the deck's)")
    parser.add_argument("--plot", type=Path, default=None, metavar="FILE.png",
                        help="draw the V-g and V-f diagrams")
    parser.add_argument("--quiet", action="store_true", help="print only the flutter points")


def solution_json(case: str, solution: Any, reference: dict[str, Any] | None = None
                  ) -> dict[str, Any]:
    """The CLI's JSON document of one case's :class:`FlutterSolution`.

    Parameters
    ----------
    case : str
        The case's name.
    solution : FlutterSolution
        The solution (SI units).
    reference : dict, optional
        Reference values to record beside it (default none).

    Returns
    -------
    dict
        ``case``, the solution's :meth:`to_dict` entries, ``reference`` and ``units``
        (velocity m/s, frequency Hz, density kg/m^3, damping g), JSON-ready.
    """
    out = {"case": case, **solution.to_dict()}
    out["reference"] = reference or {}
    out["units"] = {"velocity": "m/s", "frequency_hz": "Hz", "density": "kg/m^3",
                    "damping": "structural damping g = 2 Re(p)/Im(p)"}
    return dict(to_jsonable(out))


def _print_points(sol: Any) -> None:
    print(sol.summary())
    if sol.fit_note():
        print(f"  {sol.fit_note()}")
    for p in sol.points:
        extra = "" if p.reduced_velocity is None else f"  U/(b w_theta) = {p.reduced_velocity:.4f}"
        print(f"  {p.kind:10s} V = {p.velocity:10.5g}  f = {p.frequency_hz:9.4g} Hz  "
              f"mode {p.mode:2d}  {p.mechanism}{extra}")


def run(args: argparse.Namespace) -> int:
    """Solve, print, and write JSON/plot when asked.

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

    opts: dict[str, Any] = {}
    if args.tol is not None:
        if not (math.isfinite(args.tol) and 0 < args.tol < 0.1):
            raise InputError(f"--tol must be in (0, 0.1), got {args.tol}")
        opts["tol"] = args.tol
    if args.deck is not None:
        if args.case is not None:
            raise InputError("give either a DECK or --case, not both")
        from flutterrisk.problems.deck import flutter_deck

        res = flutter_deck(args.deck, subcase=args.subcase, method=args.method)
        print(res.format_table())
        emit_json(args, res.to_dict())
        if args.plot is not None:
            from flutterrisk.flutter.plotting import plot_vg

            sols = list(res.solutions)
            plot_vg(sols, args.plot, title=f"{args.deck.name}",
                    labels=[f"{s.method} M={s.mach:g}" for s in sols] if len(sols) > 1 else None,
                    velocity_unit=str(res.units.get("velocity", "deck units")))
        return 0
    if args.subcase is not None:
        raise InputError("--subcase applies to a DECK only")
    case = args.case or "typical-section"
    method = args.method or "pk"
    from flutterrisk.problems.cases import load_case

    problem = load_case(case)
    sol = run_flutter_case(problem, method, **opts)
    if args.quiet:
        _print_points(sol)
    else:
        print(f"case {case}: {problem.model.n_modes} modes, M = {problem.mach:g}, "
              f"rho = {problem.density:g} kg/m^3, b = {problem.semichord:g} m")
        print(sol.format_table())
        if sol.fit_note():
            print(sol.fit_note())
        if sol.warnings:
            print("warnings:")
            for w in sol.warnings:
                print(f"  {w}")
        ref = problem.reference
        if "flutter_velocity" in ref:
            print(f"reference: V = {ref['flutter_velocity']:.5g}, "
                  f"f = {ref.get('flutter_frequency_hz', float('nan')):.4g} Hz "
                  f"({ref.get('source', '')})")
    emit_json(args, solution_json(case, sol, problem.reference))
    if args.plot is not None:
        from flutterrisk.flutter.plotting import plot_vg

        wt = problem.reference_frequency
        if wt is not None:  # typical section: reduced speed and frequency ratio
            plot_vg(sol, args.plot, title=f"{case} ({method})", velocity_unit="U/(b w_theta)",
                    velocity_scale=1.0 / (problem.semichord * wt),
                    frequency_scale=2.0 * math.pi / wt, frequency_unit="w/w_theta")
        elif "f06" in problem.reference:  # NASTRAN's own table, dashed, for comparison
            from flutterrisk.io.f06 import read_flutter_summaries
            from flutterrisk.problems.nastran_reference import summaries_to_solution

            sub = problem.reference.get("subcase")
            nas = summaries_to_solution(
                [s for s in read_flutter_summaries(problem.reference["f06"]) if s.subcase == sub],
                problem.density)
            plot_vg([sol, nas], args.plot, title=f"{case}: ours ({method}) vs NASTRAN",
                    labels=[f"ours {method}", nas.method])
        else:
            plot_vg(sol, args.plot, title=f"{case} ({method})")
    return 0
