"""Dispatch a flutter problem to a solution method by name (:mod:`.methods` registry)."""

from __future__ import annotations

from collections.abc import Mapping

from flutterrisk.errors import InputError
from flutterrisk.flutter.methods import METHODS, FlutterMethod, get_method, method_names
from flutterrisk.flutter.problem import FlutterProblem
from flutterrisk.flutter.results import FlutterSolution

__all__ = [
    "PROBLEM_METHODS",
    "solve_flutter",
]


#: the methods that solve one :class:`FlutterProblem` (every entry of the registry
#: :data:`flutterrisk.flutter.methods.METHODS` but PKNL, which needs matched
#: density/Mach/velocity triples: :func:`.pknl.solve_pknl`). Named ``METHODS`` until
#: issue 26, which shadowed the registry's own name.
PROBLEM_METHODS: Mapping[str, FlutterMethod] = {
    k: m for k, m in METHODS.items() if m.solves_problem}


def solve_flutter(problem: FlutterProblem, method: str = "pk",
                  **options: object) -> FlutterSolution:
    """Solve ``problem`` with the named method.

    Parameters
    ----------
    problem : FlutterProblem
        The flutter problem.
    method : {"pk", "k", "ke", "ss", "ss-minimum-state", "ss-roger"}
        Or an alias of :data:`flutterrisk.flutter.methods.METHODS` (``"pks"``).
        ``"ss"`` is the minimum-state state-space method; state-space options
        (``n_lags``, ``tol``, ...) pass through to
        :func:`flutterrisk.flutter.statespace.solve_state_space`.
    **options
        Keyword options of the chosen solver (e.g. ``tol``, ``refine`` for p-k,
        ``reduced_frequencies`` for k).

    Returns
    -------
    FlutterSolution
        The chosen solver's solution.

    Raises
    ------
    InputError
        Unknown method name, or PKNL (no single problem; the message lists the valid
        names).
    """
    m = get_method(method)
    if not m.solves_problem:
        raise InputError(
            f"flutter method {method!r} needs matched (density, Mach, velocity) triples, "
            f"not one FlutterProblem (use flutterrisk.flutter.pknl.solve_pknl or a deck); "
            f"valid here: {', '.join(method_names(aliases=True, solves_problem=True))}")
    return m.solver()(problem, **{**m.fixed, **options})
