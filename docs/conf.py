"""Sphinx configuration of the flutterrisk API documentation (``make docs``).

The API pages (``docs/api/*.rst``) document every public module with ``automodule``,
whose members are the module's ``__all__``; the docstrings are numpydoc
(:mod:`numpydoc`). The analyses' pages (``docs/analyses/*.rst``) are written here, at
build time, from ``analyses/*.py``: each script's docstring and its source, so they
cannot drift from the scripts. ``make docs`` builds with ``-W --keep-going``: any
warning fails the build.
"""

from __future__ import annotations

import ast
import inspect
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT / "src"))

import flutterrisk  # noqa: E402

project = "flutterrisk"
author = "flutterrisk developers"
copyright = "flutterrisk developers, BSD-3-Clause"
release = version = flutterrisk.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
]
# the Markdown documents of docs/ (DESIGN.md, ...) are read on GitHub, not built here
exclude_patterns = ["_build", "**/*.md", "decisions", "results"]
root_doc = "index"
html_theme = "alabaster"
html_static_path: list[str] = []

autodoc_default_options = {"members": True, "member-order": "bysource",
                           "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
numpydoc_show_class_members = False  # autodoc lists the members; no autosummary stubs
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False


def _analysis_pages() -> None:
    """``docs/analyses/<script>.rst`` (docstring + source) and their index."""
    out = DOCS / "analyses"
    out.mkdir(exist_ok=True)
    rows = []
    for script in sorted((ROOT / "analyses").glob("*.py")):
        doc = ast.get_docstring(ast.parse(script.read_text(encoding="utf-8"))) or ""
        summary = doc.strip().splitlines()[0] if doc.strip() else script.stem
        rows.append((script.stem, summary))
        title = f"``analyses/{script.name}``"
        body = "\n".join(doc.strip().splitlines()[1:]).strip()
        text = (f"{title}\n{'=' * len(title)}\n\n{summary}\n\n{body}\n\n"
                f"Source\n------\n\n.. literalinclude:: ../../analyses/{script.name}\n"
                f"   :language: python\n   :linenos:\n")
        page = out / f"{script.stem}.rst"
        if not page.is_file() or page.read_text(encoding="utf-8") != text:
            page.write_text(text, encoding="utf-8")
    lines = ["Worked examples: the analyses", "=" * 29, "",
             "Each script of ``analyses/`` is a worked example of the library: it runs one",
             "analysis end to end and writes its figures and JSON (the shipped results are",
             "in ``docs/results/``). Every page below shows the script's docstring (what it",
             "computes and how to run it) and its source.", "",
             ".. toctree::", "   :maxdepth: 1", ""]
    lines += [f"   {stem}" for stem, _ in rows]
    lines += ["", ".. list-table::", "   :header-rows: 1", "", "   * - script",
              "     - what it computes"]
    for stem, summary in rows:
        lines += [f"   * - :doc:`analyses/{stem}.py <{stem}>`", f"     - {summary}"]
    index = out / "index.rst"
    text = "\n".join(lines) + "\n"
    if not index.is_file() or index.read_text(encoding="utf-8") != text:
        index.write_text(text, encoding="utf-8")


_analysis_pages()

# Docstrings of objects in files that other branches are editing now (issue 26): their
# reST warnings are fixed there, so until they merge these docstrings are shown
# verbatim (a literal block) instead of parsed. Empty this after the merge.
PENDING_VERBATIM: set[str] = set()


def _skip_member(app, what, name, obj, skip, options):
    # scikit-learn's metadata-routing setters (set_fit_request, ...) are generated on
    # every estimator class; they are sklearn's API, documented there
    if name.startswith("set_") and name.endswith("_request"):
        return True
    return None


def _verbatim_pending(app, what, name, obj, options, lines):
    if name in PENDING_VERBATIM:
        doc = (inspect.getdoc(obj) or "").splitlines()
        lines[:] = ["::", ""] + ["    " + line for line in doc] + [""]


def setup(app):
    app.connect("autodoc-skip-member", _skip_member)
    # after numpydoc (priority 500): its output replaced by the raw docstring
    app.connect("autodoc-process-docstring", _verbatim_pending, priority=900)
