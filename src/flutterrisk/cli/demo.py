"""``flutterrisk demo [--json OUT|-]``: the validation cases, ours vs reference.

(``make demo`` runs the main job, ``flutterrisk run models/tail/demo/tail_job.toml``; this
command is the validation table, ``make validate``.)

Runs the typical section (Hodges & Pierce), Goland's wing (beam FE + strip theory)
and the BAH wing Q_hh replay of NASTRAN (bah_plane_qhh.op4/.f06), and prints
one row per case and method with our flutter speed and frequency, the reference,
the error and where the reference comes from. A thin layer over
:func:`flutterrisk.problems.cases.validation_table`.
"""

from __future__ import annotations

import argparse
import time

from flutterrisk.cli.common import EXIT_FAILED, add_json_option, emit_json, setup

__all__ = [
    "HELP",
    "add_arguments",
    "run",
]


HELP = "run the bundled validation cases and print ours vs reference"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Command-line options.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The command's parser, to which the options are added.
    """
    setup(parser, failed="a validation case failed or is off its tolerance")
    add_json_option(parser, "the rows {'rows': [...], 'elapsed_s': ...}")


def _fmt(v: object, spec: str = ".5g") -> str:
    width = "".join(ch for ch in spec.split(".")[0] if ch.isdigit())
    return format("-", f">{width}") if v is None else format(v, spec)


def run(args: argparse.Namespace) -> int:
    """Print the table (exit status 3 if a case failed or is off its tolerance).

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`add_arguments`).

    Returns
    -------
    int
        The exit status: 0, or 3 (``EXIT_FAILED``) when a case failed or is off its tolerance.
    """
    from flutterrisk.problems.cases import load_case, validation_table

    t0 = time.perf_counter()
    rows = validation_table()
    elapsed = time.perf_counter() - t0
    tol = {c: load_case(c).reference.get("tolerance") for c in {r["case"] for r in rows}}
    hdr = (f"{'case':16s} {'method':8s} {'kind':10s} {'ours V':>9s} {'ours f':>8s} "
           f"{'ref V':>9s} {'ref f':>8s} {'err V %':>8s} {'err f %':>8s}  units")
    print("flutterrisk validation: ours vs reference")
    print(hdr)
    print("-" * len(hdr))
    ok = True
    for r in rows:
        if "error" in r:
            ok = False
            print(f"{r['case']:16s} {r['method']:8s} {r['kind']:10s} FAILED: {r['error']}")
            continue
        t = tol.get(r["case"])
        flag = ""
        if t is not None and r["kind"] == "flutter":
            bad = [abs(r[k]) > 100 * t for k in ("error_velocity_pct", "error_frequency_pct")
                   if r.get(k) is not None]
            if any(bad):
                ok = False
                flag = f"  > {100 * t:g} %"
        print(f"{r['case']:16s} {r['method']:8s} {r['kind']:10s} {_fmt(r['velocity'], '9.5g')} "
              f"{_fmt(r['frequency'], '8.4g')} {_fmt(r['reference_velocity'], '9.5g')} "
              f"{_fmt(r['reference_frequency'], '8.4g')} "
              f"{_fmt(r.get('error_velocity_pct'), '8.3f')} "
              f"{_fmt(r.get('error_frequency_pct'), '8.3f')}  "
              f"{r['velocity_unit']}, {r['frequency_unit']}{flag}")
    print()
    print("references:")
    seen = set()
    for r in rows:
        if r["case"] not in seen:
            seen.add(r["case"])
            print(f"  {r['case']}: {r['source']}")
    print(f"({elapsed:.1f} s)")
    emit_json(args, {"rows": rows, "elapsed_s": elapsed})
    return 0 if ok else EXIT_FAILED
