"""solve_flutter dispatch: every method name reaches its solver."""

from __future__ import annotations

import pytest

from flutterrisk.errors import InputError
from flutterrisk.flutter.solve import PROBLEM_METHODS, solve_flutter

from ._sections import typical_section_problem


@pytest.mark.parametrize("method", sorted(PROBLEM_METHODS))
def test_every_method_solves_the_typical_section(method):
    # Hodges & Pierce example: every method finds U/(b omega_theta) ~ 2.18 (+-1 %)
    s = solve_flutter(typical_section_problem(), method)
    assert s.critical is not None
    assert s.critical.velocity == pytest.approx(2.18, rel=0.01)
    assert s.method in {"pk", "k", "ke", "ss-minimum-state", "ss-roger"}


def test_unknown_method_lists_valid_names():
    with pytest.raises(InputError, match="ss-roger"):
        solve_flutter(typical_section_problem(), "pknl")
