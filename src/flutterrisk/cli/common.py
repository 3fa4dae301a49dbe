"""The conventions every ``flutterrisk`` command shares.

- The model/deck/case file is **positional**.
- Counts say what they count: ``--n-modes`` (modes), ``--n-runs`` (Monte Carlo runs).
- ``--out FILE`` writes the data file (NetCDF); ``--json OUT`` the machine summary
  (``--json -``: to stdout, the human-readable text then goes to stderr).
  JSON goes through :mod:`flutterrisk.jsonio` (atomic, NaN/inf -> null).
- Missing folders: the folder of ``--json OUT`` (and of ``--plot FILE``) must exist,
  else exit 1 naming the missing directory, before anything runs (as a shell
  redirection ``> dir/x.json`` does); ``--out`` (a run store, a NetCDF file, an
  output or artifact folder) is created with its parent folders.
- ``--subcase ID``: one subcase; default every subcase the command applies to.
- Exit status: 0 ok; 1 input error (bad deck, bad value, unwritable path: one line
  on stderr naming the problem); 2 usage (unknown option, missing argument);
  3 the command ran but its checks failed (diagnostics not met, a validation case
  off its tolerance, some Monte Carlo runs failed).
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path
from typing import Any

from flutterrisk.jsonio import write_json

__all__ = ["EXIT_FAILED", "EXIT_INPUT", "EXIT_OK", "EXIT_USAGE",
           "UsageError", "add_json_option", "add_subcase_option", "check_out_folder",
           "emit_json", "epilog", "out_is_a_folder", "setup"]

EXIT_OK = 0
EXIT_INPUT = 1
EXIT_USAGE = 2
EXIT_FAILED = 3

#: attribute of the parsed arguments holding the real stdout when ``--json -``
JSON_STREAM_ATTR = "_json_stream"
#: attribute of the parsed arguments saying what an ``--out`` folder holds (set by the
#: commands whose ``--out`` is a folder: :func:`out_is_a_folder`)
OUT_FOLDER_ATTR = "_out_folder"


class UsageError(Exception):
    """Arguments that parse but do not make a valid command line (exit status 2)."""


def epilog(failed: str | None = None) -> str:
    """The ``--help`` epilog: exit codes and the JSON rules.

    Parameters
    ----------
    failed : str, optional
        What exit status 3 means for the command (default: not used).

    Returns
    -------
    str
        The epilog text (for a raw-description formatter).
    """
    lines = ["exit status:",
             "  0  ok",
             "  1  input error (bad deck or case file, bad value, unwritable output path)",
             "  2  usage error (unknown option, missing argument)"]
    lines += textwrap.wrap(failed or "(not used by this command)", 76, initial_indent="  3  ",
                           subsequent_indent="     ")
    lines += ["", "JSON: --json OUT writes atomically, NaN and infinities as null;",
              "      OUT's folder must exist (it is not created: exit 1);",
              "      --json - prints it on stdout (the text then goes to stderr)."]
    return "\n".join(lines)


def setup(parser: argparse.ArgumentParser, failed: str | None = None) -> None:
    """Give a command's parser the shared epilog (raw formatting).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's (or an action's) parser.
    failed : str, optional
        What exit status 3 means for it (see :func:`epilog`).
    """
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = epilog(failed)


def add_json_option(parser: argparse.ArgumentParser, content: str) -> None:
    """``--json OUT`` (``-`` for stdout).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    content : str
        What the document holds, for the help.
    """
    parser.add_argument("--json", default=None, metavar="OUT",
                        help=f"write {content} as JSON to OUT ('-': stdout)")


def add_subcase_option(parser: argparse.ArgumentParser, which: str) -> None:
    """``--subcase ID``, default every subcase.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    which : str
        Which subcases count, for the help.
    """
    parser.add_argument("--subcase", type=int, default=None, metavar="ID",
                        help=f"only this subcase (default: every {which})")


def out_is_a_folder(parser: argparse.ArgumentParser, holds: str) -> None:
    """Declare that the command's ``--out`` is a folder; ``holds`` says what goes in it.

    An ``--out`` naming an existing file is then refused before the command runs
    (:func:`check_out_folder`), with what was expected.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser.
    holds : str
        What the folder holds, for the message.
    """
    parser.set_defaults(**{OUT_FOLDER_ATTR: holds})


def check_out_folder(args: argparse.Namespace) -> None:
    """Refuse an ``--out`` that names an existing file where a folder is expected.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (their ``out``, and what :func:`out_is_a_folder` set).

    Raises
    ------
    InputError
        One line: the path, that it is a file, and what ``--out`` should be.
    """
    from flutterrisk.errors import InputError

    holds = getattr(args, OUT_FOLDER_ATTR, None)
    target = getattr(args, "out", None)
    if holds is None or target is None:
        return
    p = Path(target)
    if p.exists() and not p.is_dir():
        raise InputError(f"--out {str(target)!r} is an existing file; expected a folder "
                         f"for {holds} (an existing folder, or a new path: it is created)")


def emit_json(args: argparse.Namespace, doc: Any) -> None:
    """Write ``doc`` to ``args.json`` through :func:`flutterrisk.jsonio.write_json`.

    Nothing when ``--json`` was not given; ``-`` writes to the real stdout (the
    dispatcher has redirected the text output to stderr).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed arguments (their ``json``).
    doc : object
        The document (anything :func:`flutterrisk.jsonio.to_jsonable` takes).
    """
    target = getattr(args, "json", None)
    if target is None:
        return
    if str(target) == "-":
        write_json(getattr(args, JSON_STREAM_ATTR, None) or sys.stdout, doc)
        return
    out = write_json(Path(target), doc, what="--json file")
    print(f"wrote {out}")
