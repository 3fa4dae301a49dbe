#!/usr/bin/env python
"""Spread of both flutter mechanisms of the tail over random structural variants.

For tuning the deck (METHOD.md sec. 6: mechanism 1 broad, mechanism 2 narrow in the
upper part of mechanism 1's spread). Each variant (random fields, no damage) is
solved by ``DeckAnalysis.flutter_for_fe`` (``solve_pk``, every crossing kept); each
crossing is classed ``fin``/``rudder`` by
:func:`flutterrisk.virtual_tests.features.mechanism_class`, and the lowest speed of
each class is ``V1`` (fin) and ``V2`` (rudder). Prints mean, SD, COV, range,
``P(V2 < V1)`` and a histogram of ``Vf = min(V1, V2)``.

Usage: ``python models/tail/mechanism_spread.py N [seed=S] [bins=B] [PARAM=VALUE ...]``
(``seed`` of the random fields, default 2026; ``bins`` of the histogram, default 12;
other keys are TailDesign overrides, the deck is then generated in a temporary folder).
"""

from __future__ import annotations

import importlib.util
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np


def _stats(a: np.ndarray) -> str:
    a = a[np.isfinite(a)]
    if a.size < 2:
        return f"n={a.size}"
    sd = a.std(ddof=1)
    return (f"n={a.size} mean={a.mean():.1f} sd={sd:.2f} cov={sd / a.mean() * 100:.2f}% "
            f"min={a.min():.1f} max={a.max():.1f}")


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if not args:
        print(__doc__)
        return 2
    n = int(args[0])
    over = dict(kv.split("=", 1) for kv in args[1:])
    seed = int(over.pop("seed", 2026))
    bins = int(over.pop("bins", 12))
    warnings.simplefilter("ignore")
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator, _selected_mode_indices
    from flutterrisk.virtual_tests.features import mechanism_class, rudder_energy_fractions

    here = Path(__file__).resolve().parent
    deck = here / "tail.bdf"
    if over:
        spec = importlib.util.spec_from_file_location("generate_tail", here / "generate_tail.py")
        assert spec is not None and spec.loader is not None
        mod = importlib.util.module_from_spec(spec)
        sys.modules["generate_tail"] = mod
        spec.loader.exec_module(mod)
        deck, _ = mod.generate(Path(tempfile.mkdtemp()), 1.0, "tail",
                               {k: float(v) for k, v in over.items()})
    ev = TailEvaluator(deck, seed=seed)
    ch = ev.chain()
    v = np.full((n, 2), np.inf)
    for i in range(n):
        _, var = ev.variant(i)
        fe = ch.fe.with_properties(var.properties, var.materials, var.conm2)
        modes = fe.modes()
        sc = ch.analysis.flutter_for_fe(modes).subcases[0]
        for s in sc.solutions:
            for p in s.flutter_points:
                sel = _selected_mode_indices(sc, modes, len(p.participation))
                fr = rudder_energy_fractions(modes.shapes[:, sel], ch.mass_g, ch.rudder_dofs)
                j = int(mechanism_class(p.participation, fr) == "rudder")
                v[i, j] = min(v[i, j], p.velocity)
    vf = v.min(axis=1)
    print(over or "nominal", f"seed {seed}")
    print(" V1 fin    ", _stats(v[:, 0]))
    print(" V2 rudder ", _stats(v[:, 1]))
    print(" Vf        ", _stats(vf))
    print(f" P(V2 < V1) = {np.mean(v[:, 1] < v[:, 0]):.2f}")
    h, e = np.histogram(vf[np.isfinite(vf)], bins=bins)
    print(" histogram of Vf", h.tolist(), f"[{e[0]:.1f}, {e[-1]:.1f}] m/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
