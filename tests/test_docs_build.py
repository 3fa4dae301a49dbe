"""``make docs`` in the slow suite: the Sphinx build of the API documentation, warnings
as errors (a clean build takes 34-51 s wall on 2 loaded cores, over the default suite's
~30 s budget for one test; the numpydoc validation of the same docstrings is in the
default suite, tests/test_docstrings.py)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_docs_build_without_warnings(tmp_path: Path) -> None:
    out = tmp_path / "html"
    proc = subprocess.run(
        [sys.executable, "-m", "sphinx", "-b", "html", "-W", "--keep-going", "-q",
         "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"), str(out)],
        capture_output=True, text=True, cwd=ROOT, timeout=900, check=False)
    assert proc.returncode == 0, proc.stderr[-4000:]
    pages = {p.stem for p in (out / "api").glob("*.html")}
    assert {"flutter", "surrogates", "bayes", "core"} <= pages
    assert (out / "analyses" / "index.html").is_file()
