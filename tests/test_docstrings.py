"""The public API: every public module declares ``__all__``, is on an API page of
``make docs``, and its public functions and classes pass numpydoc's validation.

A *public module* is a ``flutterrisk`` module none of whose dotted parts (below the
package) starts with ``_``; its public names are its ``__all__``. Each public function
and class defined in the module (names re-exported from another module are checked
where they are defined) is run through :func:`numpydoc.validate.validate`, and these of
its checks must pass (numpydoc's codes):

- ``GL08``: the object has a docstring;
- ``SS01``: the docstring starts with a summary line;
- ``PR01`` / ``PR02``: its Parameters section documents every parameter of the
  signature (for a class: of its constructor), and no parameter that is not there
  (a dataclass may document its fields under Attributes instead: they are both; a
  :class:`typing.Protocol` has no constructor of its own to document);
- ``RT01``: a function that returns something has a Returns (or Yields) section.

Two lists let the suite pass while that is being fixed, and both only shrink: an entry
that no longer fails is itself a failure ("remove it"), so neither goes stale.

- :data:`OTHER_BRANCHES`: modules that other branches of issue 26 were editing when
  this test was written; they are skipped whole until those branches merge, then the
  entry goes and their failures are fixed (or, at worst, moved to the debt file).
- ``tests/docstring_debt.txt``: ``module.name CODES`` lines, the public callables that
  failed when the check was introduced. Fix a docstring, then delete its line.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
from pathlib import Path

import numpydoc.docscrape
import numpydoc.validate
import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "src" / "flutterrisk"
DEBT = Path(__file__).with_name("docstring_debt.txt")
CHECKS = ("GL08", "SS01", "PR01", "PR02", "RT01")

#: Modules being edited on other branches of issue 26 when the check came in (not to
#: be touched here, not even their docstrings). All have merged: their failures are in
#: the debt file now.
OTHER_BRANCHES: frozenset[str] = frozenset()


def public_modules() -> list[str]:
    """Dotted names of the package's public modules, sorted."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if any(p.startswith("_") for p in parts[1:]):
            continue
        out.append(".".join(parts))
    return out


MODULES = public_modules()


def _declares_all(module: str) -> bool:
    path = PACKAGE.parent.joinpath(*module.split("."))
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in tree.body:
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            return True
    return False


def test_every_public_module_declares_all() -> None:
    missing = [m for m in MODULES if m not in OTHER_BRANCHES and not _declares_all(m)]
    assert not missing, f"public modules without __all__: {missing}"


@pytest.mark.parametrize("module", [m for m in MODULES if m not in OTHER_BRANCHES])
def test_all_names_exist(module: str) -> None:
    mod = importlib.import_module(module)
    absent = [n for n in getattr(mod, "__all__", ()) if not hasattr(mod, n)]
    assert not absent, f"{module}.__all__ names what the module does not have: {absent}"


def _defined_not_in_all(module: str) -> tuple[str, ...]:
    """Public top-level ``def``/``class`` names of the module's source not in its
    ``__all__`` (a module without a literal ``__all__`` list is not checked here)."""
    path = PACKAGE.parent.joinpath(*module.split("."))
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names, listed = [], None
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and not node.name.startswith("_"):
            names.append(node.name)
        targets = (node.targets if isinstance(node, ast.Assign)
                   else [node.target] if isinstance(node, ast.AnnAssign) else [])
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in targets):
            try:
                listed = set(ast.literal_eval(node.value))  # type: ignore[arg-type]
            except ValueError:
                return ()
    return () if listed is None else tuple(sorted(n for n in names if n not in listed))


def test_every_public_definition_is_in_all() -> None:
    """A public function or class defined in a public module is in its ``__all__``
    (``io.deck_cards`` had left out PComp, Conm1, Rbe1, Dmig and Nsm)."""
    found = {m: d for m in MODULES if (d := _defined_not_in_all(m))}
    assert not found, f"public definitions missing from __all__: {found}"


def test_every_public_module_is_on_an_api_page() -> None:
    """``make docs`` documents each public module (``automodule`` in ``docs/api``)."""
    pages = {m for page in (ROOT / "docs" / "api").glob("*.rst")
             for m in re.findall(r"^\.\. automodule:: (\S+)$", page.read_text(), re.M)}
    assert sorted(set(MODULES) - pages) == [], "public modules on no page of docs/api"
    assert sorted(pages - set(MODULES)) == [], "docs/api documents modules that are gone"


def public_callables() -> list[str]:
    """``module.name`` of each public function and class, where it is defined."""
    out = []
    for module in MODULES:
        if module in OTHER_BRANCHES:
            continue
        mod = importlib.import_module(module)
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name, None)
            if ((inspect.isfunction(obj) or inspect.isclass(obj))
                    and getattr(obj, "__module__", None) == module):
                out.append(f"{module}.{name}")
    return out


def _fields_documented_as_attributes(name: str) -> bool:
    """A dataclass whose every constructor field is documented under Parameters or
    Attributes (a dataclass's fields are both: its Attributes section documents them)."""
    module, _, attr = name.rpartition(".")
    obj = getattr(importlib.import_module(module), attr)
    if not (inspect.isclass(obj) and dataclasses.is_dataclass(obj)):
        return False
    doc = numpydoc.docscrape.ClassDoc(obj, config={"show_class_members": False})
    documented = {n.strip() for p in (*doc["Parameters"], *doc["Attributes"])
                  for n in p.name.split(",")}
    fields = {f.name for f in dataclasses.fields(obj) if f.init and not f.name.startswith("_")}
    return fields <= documented


def _is_protocol(name: str) -> bool:
    """A :class:`typing.Protocol` (never constructed: its ``__init__`` is typing's)."""
    module, _, attr = name.rpartition(".")
    obj = getattr(importlib.import_module(module), attr)
    return inspect.isclass(obj) and bool(getattr(obj, "_is_protocol", False))


def failures(names: list[str]) -> dict[str, tuple[str, ...]]:
    """``{module.name: failed checks}`` of the names that fail one of :data:`CHECKS`."""
    out = {}
    for name in names:
        codes = {code for code, _ in numpydoc.validate.validate(name)["errors"]}
        if "PR01" in codes and (_fields_documented_as_attributes(name)
                                or _is_protocol(name)):
            codes.discard("PR01")
        failed = tuple(c for c in CHECKS if c in codes)
        if failed:
            out[name] = failed
    return out


def read_debt(path: Path = DEBT) -> dict[str, tuple[str, ...]]:
    """The debt file: ``module.name CODE,CODE`` per line (``#`` comments allowed)."""
    out = {}
    for n, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        name, _, codes = line.partition(" ")
        assert name not in out, f"{path.name}:{n}: {name} listed twice"
        out[name] = tuple(c for c in CHECKS if c in codes.split(","))
        assert out[name], f"{path.name}:{n}: no check code in {raw!r}"
    return out


def test_public_api_passes_numpydoc_validation() -> None:
    found = failures(public_callables())
    debt = read_debt()
    new = {k: sorted(set(v) - set(debt.get(k, ()))) for k, v in found.items()}
    paid = {k: sorted(set(v) - set(found.get(k, ()))) for k, v in debt.items()}
    new = {k: v for k, v in new.items() if v}
    paid = {k: v for k, v in paid.items() if v}
    assert not new, ("public callables failing numpydoc validation (fix the docstring; "
                     "the codes are numpydoc.validate.ERROR_MSGS):\n"
                     + "\n".join(f"  {k}: {', '.join(v)}" for k, v in sorted(new.items())))
    assert not paid, ("tests/docstring_debt.txt lists what passes now or is gone (delete "
                      "the code, or the line): " + "; ".join(f"{k} {','.join(v)}"
                                                   for k, v in sorted(paid.items())))


def test_the_check_can_fail(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A function without Parameters/Returns sections is caught, a documented one
    passes; the debt file's parser refuses duplicates and lines without a code."""
    (tmp_path / "docstring_probe.py").write_text(
        'def bare(x):\n    """Summary line."""\n    return x\n\n\n'
        'def documented(x):\n    """Summary line.\n\n    Parameters\n    ----------\n'
        '    x : float\n        A number.\n\n    Returns\n    -------\n    float\n'
        '        ``x``.\n    """\n    return x\n\n\ndef missing(x):\n    return x\n\n\n'
        'import dataclasses\n\n\n@dataclasses.dataclass\nclass Fields:\n'
        '    """Summary line.\n\n    Attributes\n    ----------\n    a : int\n'
        '        A.\n    """\n\n    a: int\n\n\n@dataclasses.dataclass\nclass Bare:\n'
        '    """Summary line."""\n\n    a: int\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    got = failures(["docstring_probe.bare", "docstring_probe.documented",
                    "docstring_probe.missing", "docstring_probe.Fields",
                    "docstring_probe.Bare"])
    assert got == {"docstring_probe.bare": ("PR01", "RT01"),
                   "docstring_probe.missing": ("GL08",), "docstring_probe.Bare": ("PR01",)}
    f = tmp_path / "debt.txt"
    f.write_text("a.b PR01\na.b RT01\n")
    with pytest.raises(AssertionError, match="twice"):
        read_debt(f)
    f.write_text("a.b XX99\n")
    with pytest.raises(AssertionError, match="no check code"):
        read_debt(f)
