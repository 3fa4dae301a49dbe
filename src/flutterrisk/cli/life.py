"""``flutterrisk life --history "0:1.15,0.4:1.075,0.6:1.10"``: POF of a given history [E13].

Exit status: 0 ok, 1 input error (bad history, airspeed parameters), 2 usage error
(argparse).
"""

from __future__ import annotations

import argparse

from flutterrisk.cli.common import add_json_option, emit_json, setup

__all__ = [
    "HELP",
    "add_arguments",
    "run",
]


HELP = "service-life POF of a given history of constant flutter speeds ([E13])"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Arguments of the ``life`` command.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser)
    parser.add_argument(
        "--history", required=True, metavar="T:V,...",
        help="intervals as 'start:flutter_speed' pairs, start as a fraction of the life in "
             "[0, 1) (first 0, strictly increasing), flutter speed in units of V_D, e.g. "
             "'0:1.15,0.4:1.075,0.6:1.10'")
    parser.add_argument("--flaps", choices=("retracted", "extended"), default="retracted",
                        help="design airspeed case: retracted [E7] mu=1, beta=0.0063; "
                             "extended [E8] mu=1, beta=0.038 (default retracted)")
    parser.add_argument("--beta", type=float, default=None,
                        help="Gumbel scale of the life-maximum airspeed (default from --flaps)")
    parser.add_argument("--mu", type=float, default=None,
                        help="Gumbel location (mode) of the life-maximum airspeed, in units "
                             "of V_D (V_DF for flaps extended), > 0 (default from --flaps: "
                             "1.0)")
    add_json_option(parser, "{pof, intervals: [{start, end, flutter_speed, pof}], airspeed}")


def run(args: argparse.Namespace) -> int:
    """Print the POF of each interval and of the life; write ``--json``.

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
    from flutterrisk.life.history import FLAPS, history_pof, parse_history
    from flutterrisk.reliability.airspeed import Gumbel

    base = FLAPS[args.flaps]
    mu = base.mu if args.mu is None else args.mu
    if not mu > 0:  # also NaN; an airspeed over V_D is positive
        raise InputError(f"--mu must be > 0: the mode of the life-maximum airspeed, in "
                         f"units of V_D (default {base.mu:g} for flaps {args.flaps}), got "
                         f"{mu:g}")
    beta = base.beta if args.beta is None else args.beta
    try:
        airspeed = Gumbel(mu, beta)
    except InputError as exc:
        raise InputError(f"airspeed (--mu/--beta): {exc}") from None
    starts, speeds = parse_history(args.history)
    res = history_pof(starts, speeds, airspeed)
    print(f"airspeed: Gumbel mu={airspeed.mu:g} beta={airspeed.beta:g} (flaps {args.flaps})")
    print(f"{'start':>8} {'end':>8} {'V_f/V_D':>9} {'POF':>12}")
    for row in res.to_dict()["intervals"]:
        print(f"{row['start']:8.4g} {row['end']:8.4g} {row['flutter_speed']:9.5g} "
              f"{row['pof']:12.4e}")
    print(f"life POF: {res.pof:.4e}")
    out = res.to_dict()
    out["airspeed"] = {"mu": airspeed.mu, "beta": airspeed.beta, "flaps": args.flaps}
    emit_json(args, out)
    return 0
