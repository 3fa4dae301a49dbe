"""Fuzz: mutated copies of the shipped decks give a flutterrisk error or a result.

Each case copies one validation deck (with its INCLUDE files) to ``tmp_path``,
applies seeded random mutations (drop / duplicate / truncate a line, garble or
blank a field, truncate the file) and runs reader + FE model + modes under a
time limit. Anything but a :class:`~flutterrisk.errors.FlutterRiskError` or a
finite result fails the test.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from _timeouts import time_limit
from flutterrisk.errors import FlutterRiskError
from flutterrisk.io.nastran import deck_from_f06_echo, read_deck
from flutterrisk.structures.fe import FEModel

DECKS = [
    ("bah_plane", "bah_plane.bdf"),
    ("pt145", "pt145.bdf"),
    ("two_mode_flutter", "0012_flutter.bdf"),
    ("ha145e", "ha145e_echo.bdf"),  # rebuilt from the f06 echo (ASET Guyan, MGIV)
]
GARBAGE = ["abc", "-1", "0", "1.e400", "", "99999", "1.5", "-2.5", "*", "+X", "1e-30", "3"]
N_CASES = 24  # default run; the slow test below runs many more
TIME_LIMIT_S = 60  # a hang, not a slow shared machine


def _mutate_line(line: str, rng: np.random.Generator) -> str:
    if "," in line:
        fields = line.split(",")
        k = int(rng.integers(1, len(fields))) if len(fields) > 1 else 0
        fields[k] = str(rng.choice(GARBAGE))
        return ",".join(fields)
    width = 8
    n = max(1, (len(line) + width - 1) // width)
    k = int(rng.integers(1, n)) if n > 1 else 0
    new = str(rng.choice(GARBAGE)).ljust(width)[:width]
    return (line.ljust(n * width)[: k * width] + new + line[(k + 1) * width:]).rstrip()


def _mutate(text: str, rng: np.random.Generator) -> str:
    lines = text.splitlines()
    bulk_start = next((i for i, ln in enumerate(lines) if ln.upper().startswith("BEGIN")), 0)
    cands = [i for i in range(bulk_start + 1, len(lines))
             if lines[i].strip() and not lines[i].lstrip().startswith("$")] or [0]
    for _ in range(int(rng.integers(1, 4))):
        i = int(rng.choice(cands))
        if i >= len(lines):
            continue
        op = int(rng.integers(0, 5))
        if op == 0:
            lines[i] = _mutate_line(lines[i], rng)
        elif op == 1:
            del lines[i]
        elif op == 2:
            lines.insert(i, lines[i])
        elif op == 3:
            lines[i] = lines[i][: int(rng.integers(0, max(1, len(lines[i]))))]
        else:
            lines = lines[: max(1, i)]
    return "\n".join(lines) + "\n"


def _case(seed: int) -> tuple[str, str]:
    return DECKS[seed % len(DECKS)]


@pytest.mark.parametrize("seed", range(N_CASES))
def test_mutated_deck(nastran_dir: Path, tmp_path: Path, seed: int) -> None:
    _run_case(nastran_dir, tmp_path, seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(N_CASES, N_CASES + 300))
def test_mutated_deck_extended(nastran_dir: Path, tmp_path: Path, seed: int) -> None:
    _run_case(nastran_dir, tmp_path, seed)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(12))
def test_mutated_tail_deck(tmp_path: Path, seed: int) -> None:
    """The shipped composite tail model (models/tail), mutated."""
    from flutterrisk.settings import REPO_ROOT

    src = REPO_ROOT / "models" / "tail" / "tail.bdf"  # shipped: missing fails, no skip
    rng = np.random.default_rng(1000 + seed)
    (tmp_path / "tail.bdf").write_text(_mutate(src.read_text(errors="replace"), rng))
    with time_limit(TIME_LIMIT_S * 2):
        try:
            res = FEModel.from_deck(read_deck(tmp_path / "tail.bdf")).modes(n_modes=4)
        except FlutterRiskError as exc:
            assert str(exc)
            return
    assert np.all(np.isfinite(res.frequencies_hz))


def _run_case(nastran_dir: Path, tmp_path: Path, seed: int) -> None:
    folder, main = _case(seed)
    src = nastran_dir / folder
    if folder == "ha145e":
        deck_from_f06_echo(src / "ha145e.f06", tmp_path / main)
    else:
        for f in src.iterdir():
            if f.suffix in (".bdf", ".inc"):
                shutil.copy(f, tmp_path / f.name)
    rng = np.random.default_rng(seed)
    # mutate the main deck or one of its include files
    targets = sorted(p for p in tmp_path.iterdir() if p.suffix in (".bdf", ".inc"))
    target = targets[int(rng.integers(0, len(targets)))]
    target.write_text(_mutate(target.read_text(errors="replace"), rng))
    with time_limit(TIME_LIMIT_S):
        try:
            deck = read_deck(tmp_path / main)
            res = FEModel.from_deck(deck).modes(n_modes=4)
        except FlutterRiskError as exc:
            assert str(exc)  # a message that says something
            return
    assert np.all(np.isfinite(res.frequencies_hz))
    assert np.all(np.isfinite(res.shapes))
