"""Command-line interface: ``flutterrisk <command> ...``.

Each command lives in its own module ``flutterrisk.cli.<name>`` exposing

- ``HELP: str`` one-line description,
- ``add_arguments(parser: argparse.ArgumentParser) -> None``,
- ``run(args: argparse.Namespace) -> int`` (exit status), a thin layer over a
  library function that can be called from Python directly,
- optionally ``finalize(args)``: checks across arguments, raising
  :class:`~flutterrisk.cli.common.UsageError` (exit status 2).

A command with actions (``surrogate train|validate|info|retrain|active``, ``store
compact``) adds them in ``add_arguments`` as argparse sub-commands, each with its own
options and ``--help``, and sets ``_parser`` on each so that usage errors print the
action's usage.

The conventions they share (positional model, ``--n-modes``/``--n-runs``, ``--out``
for data files, ``--json OUT``/``--json -``, ``--subcase`` default, exit status
0/1/2/3) are in :mod:`flutterrisk.cli.common`. Before a
command runs, its output paths (``--json``, ``--out``, ``--plot``) are checked to be
writable, so a bad path fails in a second, not after the computation. The folder of a
``--json OUT`` or ``--plot FILE`` must exist (a mistyped folder is an error, as in a
shell redirection); an ``--out`` store or folder is created with its parents.

Modules are imported only when their command is used, so ``flutterrisk --help``
stays fast.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import warnings
from collections.abc import Iterator, Sequence
from typing import TextIO

from flutterrisk import __version__
from flutterrisk.cli.common import EXIT_INPUT, JSON_STREAM_ATTR, UsageError, check_out_folder
from flutterrisk.errors import ArtifactVersionWarning, FlutterRiskError, Terminated

__all__ = [
    "COMMANDS",
    "ONE_LINE_WARNINGS",
    "build_parser",
    "main",
]


#: exit statuses of a command stopped by SIGINT / SIGTERM (128 + the signal number)
EXIT_SIGINT, EXIT_SIGTERM = 130, 143

#: command name -> module name below ``flutterrisk.cli``
COMMANDS: dict[str, str] = {
    "demo": "demo",
    "init": "init",
    "flutter": "flutter",
    "modes": "modes",
    "fleet": "fleet",
    "sample": "sample",
    "store": "store",
    "life": "life",
    "surrogate": "surrogate",
    "run": "run",
}

_HELP_FALLBACK = {
    "demo": "run the bundled validation cases and print ours vs reference",
    "init": "draft the panel side file and a runnable job.toml from a SOL 145 deck",
    "flutter": "flutter analysis of a built-in case or a NASTRAN SOL 145 deck",
    "modes": "natural frequencies of a NASTRAN deck",
    "fleet": "fleet probability of flutter failure from a small TOML/YAML case",
    "sample": "virtual tests: Monte Carlo structural variants into a NetCDF run store",
    "store": "run-store maintenance (compact a store folder into one NetCDF file)",
    "life": "service-life POF of a given history ([E13])",
    "surrogate": ("train, validate, describe and retrain flutter-speed surrogates (skops + "
                  "JSON card); active learning of the POF on the direct chain"),
    "run": "the main job: deck in, fleet and life POF out, with an HTML report",
}


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """Argument parser; ``commands`` restricts which command modules are imported.

    Parameters
    ----------
    commands : sequence of str, optional
        Command names whose modules are imported and whose options are added; the
        other commands get a placeholder subparser (their help line only). Default all.

    Returns
    -------
    argparse.ArgumentParser
        The ``flutterrisk`` parser with one subparser per command.
    """
    from flutterrisk.cli.common import epilog

    parser = argparse.ArgumentParser(
        prog="flutterrisk",
        description="Probability of flutter failure of a fleet, from aeroelastic models.",
        epilog=epilog("the command's checks failed (see each command's --help)"),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"flutterrisk {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        if commands is not None and name not in commands:
            sub.add_parser(name, help=_HELP_FALLBACK.get(name, ""), add_help=False)
            continue
        mod = importlib.import_module(f"flutterrisk.cli.{module}")
        p = sub.add_parser(name, help=getattr(mod, "HELP", _HELP_FALLBACK.get(name, "")),
                           description=getattr(mod, "HELP", None))
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run, _parser=p, _finalize=getattr(mod, "finalize", None))
    return parser


#: output options checked before a command runs: attribute -> (name, a directory is ok,
#: missing parent directories are created). One file written at the end (``--json``,
#: ``--plot FILE``) needs its folder to exist, as a shell redirection does; a data store
#: or an output folder (``--out``) is created with its parents, as ``mkdir -p`` does.
_OUTPUTS = {"json": ("--json file", False, False), "out": ("--out file", True, True),
            "plot": ("--plot file", False, False)}


#: warnings printed as one line ``flutterrisk COMMAND: warning: ...`` (no source line)
ONE_LINE_WARNINGS: tuple[type[Warning], ...] = (ArtifactVersionWarning,)


@contextlib.contextmanager
def _one_line_warnings(command: str) -> Iterator[None]:
    """Show :data:`ONE_LINE_WARNINGS` as ``flutterrisk COMMAND: warning: MESSAGE``."""
    with warnings.catch_warnings():  # restores showwarning on exit
        default = warnings.showwarning

        def show(message: Warning | str, category: type[Warning], filename: str,
                 lineno: int, file: TextIO | None = None, line: str | None = None) -> None:
            if issubclass(category, ONE_LINE_WARNINGS):
                print(f"flutterrisk {command}: warning: {message}", file=sys.stderr)
            else:
                default(message, category, filename, lineno, file, line)

        warnings.showwarning = show
        yield


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``flutterrisk`` console script; returns the exit status.

    Usage errors raise ``SystemExit(2)`` (argparse); input errors print one line
    ``flutterrisk COMMAND: error: ...`` on stderr and return 1. A command stopped by
    Ctrl-C (or by SIGTERM while it runs workers, see
    :func:`flutterrisk.virtual_tests.runner.terminate_as_interrupt`) prints one line
    and returns 130 (143).

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: the command's (0 ok, 3 its checks failed), 1 bad input or a
        file that could not be read or written, 2 no command given (the help is
        printed), 130/143 interrupted.
    """
    from flutterrisk.jsonio import check_writable

    argv = list(sys.argv[1:] if argv is None else argv)
    wanted = [a for a in argv if a in COMMANDS][:1]
    parser = build_parser(wanted if wanted else [])
    args, extra = parser.parse_known_args(argv)
    if extra:  # the usage of the (sub-)command that was parsed, not the top one
        (getattr(args, "_parser", None) or parser).error(
            f"unrecognized arguments: {' '.join(extra)}")
    if getattr(args, "_run", None) is None:
        parser.print_help()
        return 2
    try:
        if args._finalize is not None:
            args._finalize(args)
    except UsageError as exc:
        args._parser.error(str(exc))  # SystemExit(2)
    try:
        with _one_line_warnings(args.command):
            for attr, (what, directory_ok, parents) in _OUTPUTS.items():
                target = getattr(args, attr, None)
                if target is not None and str(target) != "-":
                    check_writable(target, what, directory_ok=directory_ok, parents=parents)
            check_out_folder(args)
            if str(getattr(args, "json", None)) == "-":
                setattr(args, JSON_STREAM_ATTR, sys.stdout)
                with contextlib.redirect_stdout(sys.stderr):
                    return int(args._run(args) or 0)
            return int(args._run(args) or 0)
    except FlutterRiskError as exc:
        print(f"flutterrisk {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except OSError as exc:  # a file the command could not read or write
        where = f" {exc.filename!r}" if exc.filename else ""
        print(f"flutterrisk {args.command}: error:{where} {exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_INPUT
    except (KeyboardInterrupt, Terminated) as exc:  # the workers are stopped by now
        term = isinstance(exc, Terminated)
        print(f"flutterrisk {args.command}: stopped by {'SIGTERM' if term else 'SIGINT'}",
              file=sys.stderr)
        return EXIT_SIGTERM if term else EXIT_SIGINT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
