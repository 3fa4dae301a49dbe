"""Fuzz of the aero part of the deck pipeline: mutated aero cards give a clear error
or a finite result, never a hang, an unhandled exception or a NaN.

Each case copies a validation deck with its includes to ``tmp_path``, garbles,
blanks, drops, duplicates or truncates 1-3 lines among the aeroelastic cards
(AERO, CAERO1, PAERO1, SPLINE*, SET1, MKAERO1, FLFACT, FLUTTER and their
continuations) with a seeded RNG, then builds the DeckAnalysis (mesh, splines),
the modes and one Q_hh at the smallest positive MKAERO k.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from _timeouts import time_limit
from flutterrisk.aero.aic_cache import AICCache
from flutterrisk.errors import FlutterRiskError
from flutterrisk.problems.deck import DeckAnalysis

DECKS = [("pt145", "pt145.bdf"), ("two_mode_flutter", "0012_flutter.bdf"),
         ("bah_plane", "bah_plane.bdf")]
AERO_CARDS = ("AERO", "CAERO1", "PAERO1", "SPLINE", "SET1", "MKAERO", "FLFACT", "FLUTTER",
              "AEFACT")
GARBAGE = ["abc", "-1", "0", "0.", "1.e400", "", "99999", "-2.5", "1e-30", "3", "1001"]
TIME_LIMIT_S = 120


def _aero_lines(lines: list[str]) -> list[int]:
    out, inside = [], False
    for i, ln in enumerate(lines):
        head = ln.lstrip().upper()
        if not head or head.startswith("$"):
            continue
        if head[0] in "+*," or (ln.startswith(" ") and inside):
            if inside:
                out.append(i)
            continue
        inside = head.startswith(AERO_CARDS)
        if inside:
            out.append(i)
    return out


def _garble(line: str, rng: np.random.Generator) -> str:
    if "," in line:
        f = line.split(",")
        f[int(rng.integers(1, len(f))) if len(f) > 1 else 0] = str(rng.choice(GARBAGE))
        return ",".join(f)
    n = max(1, (len(line) + 7) // 8)
    k = int(rng.integers(1, n)) if n > 1 else 0
    return (line.ljust(n * 8)[: 8 * k] + str(rng.choice(GARBAGE)).ljust(8)[:8]
            + line[8 * (k + 1):]).rstrip()


def _mutate(folder: Path, rng: np.random.Generator) -> bool:
    files = sorted(p for p in folder.iterdir() if p.suffix in (".bdf", ".inc"))
    cands = [(p, i) for p in files for i in _aero_lines(p.read_text().splitlines())]
    if not cands:
        return False
    for _ in range(int(rng.integers(1, 4))):
        p, i = cands[int(rng.integers(0, len(cands)))]
        lines = p.read_text().splitlines()
        if i >= len(lines):
            continue
        op = int(rng.integers(0, 4))
        if op == 0:
            lines[i] = _garble(lines[i], rng)
        elif op == 1:
            del lines[i]
        elif op == 2:
            lines.insert(i, lines[i])
        else:
            lines[i] = lines[i][: int(rng.integers(0, max(1, len(lines[i]))))]
        p.write_text("\n".join(lines) + "\n")
    return True


def _run(nastran_dir: Path, tmp_path: Path, seed: int) -> None:
    folder, main = DECKS[seed % len(DECKS)]
    for f in (nastran_dir / folder).iterdir():
        if f.suffix in (".bdf", ".inc"):
            shutil.copy(f, tmp_path / f.name)
    assert _mutate(tmp_path, np.random.default_rng(seed))
    with time_limit(TIME_LIMIT_S):
        try:
            da = DeckAnalysis.from_file(tmp_path / main, cache=AICCache())
            modes = da.modes()
            mach = float(da.mkaero_machs()[0])
            ks = [k for k in da.k_list(mach) if k > 0][:1] or [0.1]
            tab = da.qhh(min(max(mach, 0.0), 0.95), modes, ks)
        except FlutterRiskError as exc:
            assert str(exc)
            return
    assert np.all(np.isfinite(tab.matrices))


@pytest.mark.parametrize("seed", range(6))
def test_mutated_aero_cards(nastran_dir, tmp_path, seed):
    _run(nastran_dir, tmp_path, seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6, 156))
def test_mutated_aero_cards_extended(nastran_dir, tmp_path, seed):
    _run(nastran_dir, tmp_path, seed)
