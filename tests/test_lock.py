"""The lock file (``locks/py3.12.txt``, written by ``make lock``) against pyproject.toml's
ranges, and against the installed environment when the suite runs from make's venv.

``make`` installs ``.venv`` from the lock and exports ``FLUTTERRISK_LOCK_FILE`` (the lock's
absolute path) to every test target, so in CI (``.ci/run`` is ``make test``)
:func:`test_installed_versions_equal_the_lock` runs and fails on any package that is
missing, extra or at another version. Outside make (a venv of your own, or
``make test-latest``, which sets it empty on purpose) it is skipped, since there the
versions are yours. The static checks of the lock run everywhere.
"""

from __future__ import annotations

import importlib.metadata
import os
import re
import sysconfig
import tomllib
from pathlib import Path

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import InvalidVersion, Version

ROOT = Path(__file__).resolve().parents[1]
LOCKS = sorted((ROOT / "locks").glob("py*.txt"))
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)$")


def read_lock(path: Path) -> dict[str, Version]:
    """``{canonical name: version}`` of a lock file; refuses anything but ``name==version``
    lines, comments and blank lines, and a package pinned twice."""
    out: dict[str, Version] = {}
    for n, raw in enumerate(path.read_text().splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = PIN.match(line)
        assert m, f"{path.name}:{n}: not an exact pin 'name==version': {raw!r}"
        name = canonicalize_name(m.group(1))
        assert name not in out, f"{path.name}:{n}: {name} pinned twice"
        try:
            out[name] = Version(m.group(2))
        except InvalidVersion:
            pytest.fail(f"{path.name}:{n}: invalid version {m.group(2)!r}")
    return out


def lock_python(path: Path) -> str:
    """``"3.12"`` from the lock's file name ``py3.12.txt``."""
    m = re.fullmatch(r"py(\d+\.\d+)\.txt", path.name)
    assert m, f"lock file name {path.name!r} is not py<major>.<minor>.txt"
    return m.group(1)


def project_requirements() -> list[Requirement]:
    """pyproject.toml's dependencies and its [dev] extra."""
    meta = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return [Requirement(r) for r in [*meta["dependencies"],
                                     *meta["optional-dependencies"]["dev"]]]


def test_a_lock_for_the_supported_interpreter() -> None:
    """One lock, for Python 3.12 (the only interpreter make installs and CI tests)."""
    assert [p.name for p in LOCKS] == ["py3.12.txt"]
    assert re.search(r"^LOCK\s*:=\s*locks/py3\.12\.txt$", (ROOT / "Makefile").read_text(),
                     re.MULTILINE)
    # resolved by the interpreter it is named after (make lock writes it in the header)
    head = LOCKS[0].read_text().split("\n", 5)[:4]
    assert any(re.search(r"For Python 3\.12\.\d+ on Linux x86_64\.", h) for h in head), head


@pytest.mark.parametrize("lock", LOCKS, ids=lambda p: p.name)
def test_lock_pins_every_requirement_within_its_range(lock: Path) -> None:
    """Every requirement of pyproject.toml (and of [dev]) is pinned in the lock, at a
    version its range allows, and the requested extras' packages are pinned too."""
    pins = read_lock(lock)
    env = {**default_environment(), "python_version": lock_python(lock)}
    problems = []
    for req in project_requirements():
        if req.marker is not None and not req.marker.evaluate(env):
            continue
        name = canonicalize_name(req.name)
        if name not in pins:
            problems.append(f"{req} not in the lock")
        elif not req.specifier.contains(pins[name], prereleases=True):
            problems.append(f"{req}: locked {pins[name]}")
    # dask[distributed]: the extra's package itself
    if "dask" in pins and "distributed" not in pins:
        problems.append("dask[distributed]: distributed not in the lock")
    assert not problems, f"{lock.name} vs pyproject.toml: " + "; ".join(problems)
    # the lock is a whole environment, not just the direct requirements
    assert len(pins) > 2 * len(project_requirements())
    assert "pip" in pins


def installed_versions() -> dict[str, Version]:
    """``{canonical name: version}`` of every distribution installed in the running
    interpreter's environment, the project itself (installed editable, not locked) left
    out.

    Only the environment's own site-packages are read, not every ``sys.path`` entry:
    once setuptools is imported it appends its vendored packages (``setuptools/_vendor``:
    jaraco.*, zipp, tomli, wheel...) to ``sys.path``, so what ``distributions()`` sees
    depended on which test ran first in the same worker (a fresh-clone ``make test``
    failed that way).
    """
    site = sorted({sysconfig.get_paths()[k] for k in ("purelib", "platlib")})
    out: dict[str, Version] = {}
    for dist in importlib.metadata.distributions(path=site):
        name = canonicalize_name(dist.metadata["Name"])
        out.setdefault(name, Version(dist.version))
    out.pop("flutterrisk", None)
    return out


def differences(pins: dict[str, Version], have: dict[str, Version]) -> list[str]:
    """What differs between a lock and an environment, one entry a package."""
    return sorted([f"missing {n}=={v}" for n, v in pins.items() if n not in have]
                  + [f"not locked {n}=={v}" for n, v in have.items() if n not in pins]
                  + [f"{n}: installed {have[n]}, locked {v}" for n, v in pins.items()
                     if n in have and have[n] != v])


def test_differences_and_bad_lines_are_found(tmp_path: Path) -> None:
    """The comparison and the parser catch what they must (so the check below can fail)."""
    lock = tmp_path / "py3.12.txt"
    lock.write_text("# header\nnumpy==2.5.5\nPyYAML==6.0.5\n\nscipy==1.18.1\n")
    pins = read_lock(lock)
    assert pins == {"numpy": Version("2.5.5"), "pyyaml": Version("6.0.5"),
                    "scipy": Version("1.18.1")}
    have = {"numpy": Version("2.5.4"), "pyyaml": Version("6.0.5"), "rich": Version("15.0")}
    assert differences(pins, have) == ["missing scipy==1.18.1", "not locked rich==15.0",
                                       "numpy: installed 2.5.4, locked 2.5.5"]
    assert differences(pins, dict(pins)) == []
    for bad in ("numpy>=2.5\n", "numpy==2.5.5\nNumPy==2.5.4\n"):
        lock.write_text(bad)
        with pytest.raises(AssertionError):
            read_lock(lock)


def test_installed_versions_equal_the_lock() -> None:
    """In make's venv the installed packages are exactly the lock: same names, same
    versions (nothing missing, nothing extra)."""
    path = os.environ.get("FLUTTERRISK_LOCK_FILE", "")
    if not path:
        pytest.skip("FLUTTERRISK_LOCK_FILE unset or empty: not make's venv (or make test-latest)")
    diff = differences(read_lock(Path(path)), installed_versions())
    assert not diff, f"the environment differs from {path} (run make to re-install): {diff}"
