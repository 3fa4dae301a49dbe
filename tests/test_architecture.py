"""The package's import structure: one-way layers, no cycles, no private names across units.

Every ``import`` / ``from ... import`` in ``src/flutterrisk`` (module level, inside
functions and under ``TYPE_CHECKING`` alike) is parsed with :mod:`ast`. A *unit* is a
subpackage or top-level module of ``flutterrisk`` (``flutterrisk.io``,
``flutterrisk.jsonio``, ...; ``flutterrisk`` itself for its ``__init__``). The rules,
mirrored in docs/DESIGN.md ("Architecture"):

1. a unit imports only units of its own layer or of a lower layer (:data:`LAYERS`);
2. the units' import graph has no cycle;
3. a name starting with ``_`` (a private function/constant, or a private module
   ``_x.py``) is imported only inside its own unit; dunder names
   (``flutterrisk.__version__``) are public;
4. inside a unit, a private *name* (a function, class or constant ``_x``, not a
   module) is imported by no module but its own: what modules of one unit share is
   public in its module, or lives in a private module ``_y.py`` of the unit under a
   public name (``flutter._pk_numpy.quasi_steady_k``, ``surrogates._common``).
   Importing a private module, and its public names, inside the unit stays allowed
   (rule 3 keeps it inside). :data:`PRIVATE_NAMES_ALLOWED` lists what broke the rule
   when it came in (issue 26); it only shrinks (a listed import that is gone fails).

A failure names the file, line and import statement, so it can be fixed or
argued about where it is.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "flutterrisk"

#: Layers from the bottom up. A unit may import its own layer and the layers below.
LAYERS: tuple[tuple[str, frozenset[str]], ...] = (
    ("foundation", frozenset({"flutterrisk", "errors", "settings", "checks", "jsonio",
                             "provenance"})),
    ("io", frozenset({"io"})),
    ("physics", frozenset({"structures", "aero", "modal"})),
    ("flutter", frozenset({"flutter"})),
    ("problems", frozenset({"problems"})),
    ("analyses", frozenset({"uncertainty", "virtual_tests", "reliability", "bayes",
                           "surrogates", "life"})),
    ("application", frozenset({"job", "report"})),
    ("cli", frozenset({"cli", "__main__"})),
)
LAYER_OF = {unit: i for i, (_, units) in enumerate(LAYERS) for unit in units}


@dataclass(frozen=True)
class Import:
    """One imported name: where, what, from which unit into which unit."""

    path: Path
    line: int
    statement: str
    module: str      # absolute module imported from (``flutterrisk.io.f06``)
    name: str | None  # the name taken from it (``from m import name``), else None
    src_unit: str
    dst_unit: str

    def where(self) -> str:
        return f"{self.path.relative_to(PACKAGE.parents[1])}:{self.line}: {self.statement}"


def _module_name(path: Path) -> list[str]:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return parts[:-1] if parts[-1] == "__init__" else parts


def _unit(dotted: list[str]) -> str:
    return dotted[1] if len(dotted) > 1 else "flutterrisk"


def _is_package(path: Path) -> bool:
    return path.name == "__init__.py"


def _submodule_exists(dotted: list[str]) -> bool:
    base = PACKAGE.parent.joinpath(*dotted)
    return base.with_suffix(".py").is_file() or (base / "__init__.py").is_file()


def collect_imports() -> list[Import]:
    """Every import of a ``flutterrisk`` module inside the package."""
    out: list[Import] = []
    for path in sorted(PACKAGE.rglob("*.py")):
        me = _module_name(path)
        pkg = me if _is_package(path) else me[:-1]
        src_unit = _unit(me)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    target = alias.name.split(".")
                    if target[0] != "flutterrisk":
                        continue
                    out.append(Import(path, node.lineno, f"import {alias.name}", alias.name,
                                      None, src_unit, _unit(target)))
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg[: len(pkg) - node.level + 1]
                    target = base + (node.module.split(".") if node.module else [])
                else:
                    target = (node.module or "").split(".")
                if target[0] != "flutterrisk":
                    continue
                module = ".".join(target)
                stmt = f"from {'.' * node.level}{node.module or ''} import "
                for alias in node.names:
                    dst = target
                    if len(target) == 1 and _submodule_exists([*target, alias.name]):
                        dst = [*target, alias.name]  # ``from flutterrisk import deck``
                    out.append(Import(path, node.lineno, stmt + alias.name, module,
                                      alias.name, src_unit, _unit(dst)))
    return out


IMPORTS = collect_imports()


def _private_part(imp: Import) -> str | None:
    parts = imp.module.split(".")[1:] + ([imp.name] if imp.name else [])
    for p in parts:
        if p.startswith("_") and not (p.startswith("__") and p.endswith("__")):
            return p
    return None


def test_every_unit_has_a_layer() -> None:
    units = {i.src_unit for i in IMPORTS} | {i.dst_unit for i in IMPORTS}
    units |= {_unit(_module_name(p)) for p in PACKAGE.rglob("*.py")}
    missing = sorted(units - set(LAYER_OF))
    assert not missing, (f"units {missing} have no layer: add them to LAYERS in "
                         f"tests/test_architecture.py and to docs/DESIGN.md")


def test_imports_follow_the_layer_order() -> None:
    bad = [i for i in IMPORTS
           if i.src_unit in LAYER_OF and i.dst_unit in LAYER_OF
           and LAYER_OF[i.dst_unit] > LAYER_OF[i.src_unit]]
    assert not bad, "imports against the layer order (lower layer imports a higher one):\n" + \
        "\n".join(f"  {i.where()}  [{i.src_unit} ({LAYERS[LAYER_OF[i.src_unit]][0]}) -> "
                  f"{i.dst_unit} ({LAYERS[LAYER_OF[i.dst_unit]][0]})]" for i in bad)


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one unit (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_cycle_between_units() -> None:
    edges: dict[str, set[str]] = {}
    for i in IMPORTS:
        if i.src_unit != i.dst_unit:
            edges.setdefault(i.src_unit, set()).add(i.dst_unit)
    msgs = []
    for comp in _cycles(edges):
        inside = [i for i in IMPORTS if i.src_unit in comp and i.dst_unit in comp
                  and i.src_unit != i.dst_unit]
        msgs.append(f"cycle between {comp}:\n" + "\n".join(f"  {i.where()}" for i in inside))
    assert not msgs, "\n".join(msgs)


def test_no_private_name_imported_from_another_unit() -> None:
    bad = [(i, p) for i in IMPORTS if i.src_unit != i.dst_unit
           and (p := _private_part(i)) is not None]
    assert not bad, "private names imported from another unit (promote them):\n" + \
        "\n".join(f"  {i.where()}  [{p!r} of {i.dst_unit}]" for i, p in bad)


#: (importing module, imported module, private name): rule 4's exceptions when it came
#: in (issue 26), all in modules other branches of issue 26 were editing then (the
#: active-learning loops, one loop being written; the damage effect). Empty it as they
#: go: the test fails on an entry that no longer occurs.
PRIVATE_NAMES_ALLOWED: frozenset[tuple[str, str, str]] = frozenset()


def private_names_across_modules(imports: list[Import]) -> dict[tuple[str, str, str], Import]:
    """Rule 4's violations: ``(importing module, imported module, name)`` -> the import,
    for each private name imported inside its unit from another module."""
    out = {}
    for i in imports:
        if i.src_unit != i.dst_unit or i.name is None or not i.name.startswith("_"):
            continue
        if i.name.startswith("__") and i.name.endswith("__"):
            continue
        if _submodule_exists([*i.module.split("."), i.name]):
            continue  # ``from flutterrisk.flutter import _kernels``: a private module
        me = ".".join(_module_name(i.path))
        if me != i.module:
            out.setdefault((me, i.module, i.name), i)
    return out


def test_no_private_name_imported_from_another_module_of_the_unit() -> None:
    found = private_names_across_modules(IMPORTS)
    bad = {k: i for k, i in found.items() if k not in PRIVATE_NAMES_ALLOWED}
    assert not bad, ("private names imported from another module of the same unit (make "
                     "them public, or move them to a private module of the unit):\n"
                     + "\n".join(f"  {i.where()}" for i in bad.values()))
    gone = sorted(PRIVATE_NAMES_ALLOWED - set(found))
    assert not gone, f"PRIVATE_NAMES_ALLOWED lists imports that are gone (remove them): {gone}"


# ---------------------------------------------------------------- the checker itself


def _graph(tmp_path: Path, files: dict[str, str]) -> list[Import]:
    global PACKAGE
    old = PACKAGE
    root = tmp_path / "src" / "flutterrisk"
    for rel, text in files.items():
        f = root / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    PACKAGE = root
    try:
        return collect_imports()
    finally:
        PACKAGE = old


@pytest.mark.parametrize(("files", "expect"), [
    ({"__init__.py": "", "io/__init__.py": "", "io/a.py": "from ..flutter import x\n",
      "flutter/__init__.py": ""}, ("io", "flutter", "flutterrisk.flutter", "x")),
    ({"__init__.py": "", "aero/__init__.py": "",
      "aero/b.py": "def f():\n    from flutterrisk.structures.beam import _GX\n"},
     ("aero", "structures", "flutterrisk.structures.beam", "_GX")),
    ({"__init__.py": "", "cli/__init__.py": "", "cli/c.py": "from flutterrisk import deck\n",
      "deck.py": ""}, ("cli", "deck", "flutterrisk", "deck")),
    ({"__init__.py": "", "cli/__init__.py": "",
      "cli/d.py": "from flutterrisk import __version__\n"},
     ("cli", "flutterrisk", "flutterrisk", "__version__")),
])
def test_collect_imports_resolves_relative_local_and_submodule_imports(
        tmp_path: Path, files: dict[str, str], expect: tuple[str, str, str, str]) -> None:
    imps = _graph(tmp_path, files)
    assert [(i.src_unit, i.dst_unit, i.module, i.name) for i in imps] == [expect]


def test_checker_finds_a_cycle_and_private_names() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []
    mk = lambda module, name: Import(PACKAGE / "x.py", 1, "", module, name, "a", "b")  # noqa: E731
    assert _private_part(mk("flutterrisk.reliability._checks", "positive")) == "_checks"
    assert _private_part(mk("flutterrisk.aero.rfa", "_one_thread")) == "_one_thread"
    assert _private_part(mk("flutterrisk", "__version__")) is None
    assert _private_part(mk("flutterrisk.io.f06", None)) is None


def test_rule_4_finds_a_private_name_from_a_sibling_module(tmp_path: Path) -> None:
    imps = _graph(tmp_path, {
        "__init__.py": "", "flutter/__init__.py": "", "flutter/_k.py": "def f():\n    pass\n",
        "flutter/pk.py": "def _k_real():\n    pass\n",
        "flutter/batch.py": ("from flutterrisk.flutter.pk import _k_real\n"
                             "from flutterrisk.flutter import _k\n"
                             "from flutterrisk.flutter._k import f\n"),
        "flutter/solve.py": "from .pk import _k_real\n"})
    global PACKAGE
    old, PACKAGE = PACKAGE, tmp_path / "src" / "flutterrisk"
    try:
        found = private_names_across_modules(imps)
    finally:
        PACKAGE = old
    assert sorted(found) == [("flutterrisk.flutter.batch", "flutterrisk.flutter.pk", "_k_real"),
                             ("flutterrisk.flutter.solve", "flutterrisk.flutter.pk", "_k_real")]
