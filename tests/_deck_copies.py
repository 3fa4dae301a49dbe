"""Edited copies of the shipped validation decks, for tests of bad or altered input."""

from __future__ import annotations

import shutil
from pathlib import Path

#: the BAH wing deck and its include files (../shared/validation/nastran/bah_plane)
BAH_FILES = ("structure_bah.inc", "interface_bah.inc", "aero_bah.inc", "bah_plane.bdf")


def bah_copy(nastran_dir: Path, tmp_path: Path, edit: list[tuple[str, str, str]]) -> Path:
    """Copy the BAH deck into ``tmp_path`` with ``(file, old, new)`` text edits applied.

    Each ``old`` must occur in its file (the edit would otherwise silently do nothing).
    Returns the path of the copied ``bah_plane.bdf``.
    """
    src = nastran_dir / "bah_plane"
    tmp_path.mkdir(parents=True, exist_ok=True)
    for f in BAH_FILES:
        shutil.copy(src / f, tmp_path / f)
    for name, old, new in edit:
        p = tmp_path / name
        text = p.read_text()
        assert old in text, (name, old)
        p.write_text(text.replace(old, new))
    return tmp_path / "bah_plane.bdf"
