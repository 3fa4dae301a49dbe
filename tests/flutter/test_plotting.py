"""V-g / V-f plots."""

from __future__ import annotations

from pathlib import Path

import pytest

from flutterrisk.errors import InputError
from flutterrisk.flutter.plotting import plot_vg
from flutterrisk.problems.cases import run_flutter_case


@pytest.fixture(scope="module")
def sols():
    a = run_flutter_case("typical-section", "pk")
    b = run_flutter_case("typical-section", "pk", refine=False)
    return a, b


def test_two_solutions_svg(tmp_path: Path, sols) -> None:
    out = plot_vg(list(sols), tmp_path / "sub" / "vg.svg", labels=["refined", "table"],
                  title="typical section")
    text = out.read_text()
    assert out.suffix == ".svg" and "typical section" in text and "refined" in text


def test_bad_input(tmp_path: Path, sols) -> None:
    with pytest.raises(InputError, match="at least one"):
        plot_vg([], tmp_path / "a.png")
    with pytest.raises(InputError, match="must end in"):
        plot_vg(sols[0], tmp_path / "a.jpg")
    with pytest.raises(InputError, match="labels has 1"):
        plot_vg(list(sols), tmp_path / "a.png", labels=["x"])
