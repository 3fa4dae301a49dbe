"""Load the repository's scripts (``models/``, ``analyses/``) as modules in tests."""

from __future__ import annotations

import importlib.util
import sys
from types import ModuleType

from flutterrisk.settings import REPO_ROOT


def load_script(relpath: str, name: str) -> ModuleType:
    """Import ``REPO_ROOT / relpath`` as module ``name`` (registered in ``sys.modules``,
    which dataclasses defined in the script need)."""
    spec = importlib.util.spec_from_file_location(name, REPO_ROOT / relpath)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


def load_tail_generator() -> ModuleType:
    """``models/tail/generate_tail.py``."""
    return load_script("models/tail/generate_tail.py", "generate_tail")
