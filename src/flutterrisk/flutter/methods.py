"""The one registry of flutter solution methods.

Every place that accepts a method name (:func:`flutterrisk.flutter.solve.solve_flutter`,
the deck path :mod:`flutterrisk.problems.deck`, ``flutterrisk flutter --method``,
:func:`flutterrisk.problems.cases.run_flutter_case`) reads :data:`METHODS` here.

Each :class:`FlutterMethod` says

- its name and accepted aliases (NASTRAN's ``PKS``/``PKNLS`` sweep variants map to
  ``pk``/``pknl``: we have no sweep-specific behaviour);
- the NASTRAN FLUTTER method it corresponds to (``PK``, ``PKNL``, ``K``, ``KE``; None for
  our state-space methods, which NASTRAN lacks);
- the flight-condition table it needs (:data:`TableKind`):

  ``"velocities"``
      a speed list, looped over every (density, Mach) (NASTRAN PK looping);
  ``"reduced-frequencies"``
      a list of reduced frequencies ``k = omega b / V`` at each (density, Mach) (K, KE);
  ``"matched"``
      matched (density, Mach, velocity) triples, no looping (PKNL);

- and its solver function (imported lazily so that numba kernels compile only when
  used). Methods on a ``"velocities"`` or ``"reduced-frequencies"`` table solve one
  :class:`~flutterrisk.flutter.problem.FlutterProblem`; PKNL
  (:func:`flutterrisk.flutter.pknl.solve_pknl`) solves a list of triples.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Literal

from flutterrisk.errors import InputError
from flutterrisk.flutter.results import FlutterSolution

TableKind = Literal["velocities", "reduced-frequencies", "matched"]

__all__ = ["METHODS", "FlutterMethod", "TableKind", "get_method", "method_names",
           "nastran_method"]


@dataclass(frozen=True)
class FlutterMethod:
    """One flutter solution method.

    Attributes
    ----------
    name : str
        Canonical (lower-case) name, e.g. ``"pk"``.
    aliases : tuple of str
        Other accepted spellings (lower case).
    nastran : str or None
        The NASTRAN FLUTTER card METHOD it corresponds to (``"PK"``, ``"PKNL"``,
        ``"K"``, ``"KE"``), None for methods NASTRAN does not have.
    table : {"velocities", "reduced-frequencies", "matched"}
        Flight-condition table the method needs (the third FLFACT list of a deck).
    module, function : str
        Where the solver lives.
    fixed : mapping
        Keyword options always passed to the solver (e.g. the RFA kind).
    description : str
        One line for help texts.
    """

    name: str
    aliases: tuple[str, ...]
    nastran: str | None
    table: TableKind
    module: str
    function: str
    fixed: Mapping[str, object] = field(default_factory=dict)
    description: str = ""

    @property
    def solves_problem(self) -> bool:
        """True when the solver takes one :class:`FlutterProblem` (all but PKNL)."""
        return self.table != "matched"

    def solver(self) -> Callable[..., FlutterSolution]:
        """The solver function (module imported on first use)."""
        func: Callable[..., FlutterSolution] = getattr(importlib.import_module(self.module),
                                                       self.function)
        return func


def _entries() -> tuple[FlutterMethod, ...]:
    ss = "flutterrisk.flutter.statespace"
    return (
        FlutterMethod("pk", ("pks",), "PK", "velocities", "flutterrisk.flutter.pk",
                      "solve_pk", description="p-k method (NASTRAN PK/PKS)"),
        FlutterMethod("k", (), "K", "reduced-frequencies", "flutterrisk.flutter.kmethod",
                      "solve_k", description="k (V-g) method, eigenvector tracking"),
        FlutterMethod("ke", (), "KE", "reduced-frequencies", "flutterrisk.flutter.kmethod",
                      "solve_ke", description="NASTRAN KE: k method without eigenvectors"),
        FlutterMethod("ss", (), None, "velocities", ss, "solve_state_space",
                      MappingProxyType({"rfa": "minimum-state"}),
                      "state space, minimum-state rational aerodynamics"),
        FlutterMethod("ss-minimum-state", (), None, "velocities", ss, "solve_state_space",
                      MappingProxyType({"rfa": "minimum-state"}),
                      "state space, minimum-state rational aerodynamics"),
        FlutterMethod("ss-roger", (), None, "velocities", ss, "solve_state_space",
                      MappingProxyType({"rfa": "roger"}),
                      "state space, Roger rational aerodynamics"),
        FlutterMethod("pknl", ("pknls",), "PKNL", "matched", "flutterrisk.flutter.pknl",
                      "solve_pknl",
                      description="p-k at matched density/Mach/velocity (NASTRAN PKNL)"),
    )


#: canonical name -> method, in documentation order
METHODS: Mapping[str, FlutterMethod] = MappingProxyType({m.name: m for m in _entries()})

_BY_SPELLING: dict[str, FlutterMethod] = {
    s: m for m in METHODS.values() for s in (m.name, *m.aliases)}


def method_names(*, aliases: bool = False, solves_problem: bool | None = None
                 ) -> tuple[str, ...]:
    """Method names, canonical first (then aliases when ``aliases``).

    Parameters
    ----------
    aliases : bool
        Also list the aliases (``pks``, ``pknls``).
    solves_problem : bool, optional
        Only methods that do (True) or do not (False) solve one FlutterProblem.

    Returns
    -------
    tuple of str
        The names.
    """
    ms = [m for m in METHODS.values()
          if solves_problem is None or m.solves_problem == solves_problem]
    out = [m.name for m in ms]
    if aliases:
        out += [a for m in ms for a in m.aliases]
    return tuple(out)


def get_method(name: str) -> FlutterMethod:
    """The method of a name or alias (case and surrounding blanks ignored).

    Parameters
    ----------
    name : str
        A name or alias of :data:`METHODS` (``"pk"``, ``"PKS"``, ...).

    Returns
    -------
    FlutterMethod
        Its registry entry.

    Raises
    ------
    InputError
        Unknown name; the message lists the valid names.
    """
    key = str(name).strip().lower()
    m = _BY_SPELLING.get(key)
    if m is None:
        raise InputError(f"flutter method {name!r} is not supported; valid: "
                         f"{', '.join(method_names(aliases=True))}")
    return m


def nastran_method(card_method: str, *, where: str = "FLUTTER") -> FlutterMethod:
    """Our method for a NASTRAN FLUTTER card METHOD field (``PK``, ``PKS``, ``KE``, ...).

    Parameters
    ----------
    card_method : str
        The METHOD field.
    where : str
        The card, for the message (e.g. ``"FLUTTER 30"``).

    Returns
    -------
    FlutterMethod
        Its registry entry.

    Raises
    ------
    InputError
        A METHOD we do not solve (the message names ``where`` and the valid ones).
    """
    key = str(card_method).strip().lower()
    m = _BY_SPELLING.get(key)
    if m is None or m.nastran is None:
        valid = [s.upper() for mm in METHODS.values() if mm.nastran is not None
                 for s in (mm.name, *mm.aliases)]
        raise InputError(f"{where}: METHOD {card_method!r} is not supported; valid: "
                         f"{', '.join(valid)}")
    return m
