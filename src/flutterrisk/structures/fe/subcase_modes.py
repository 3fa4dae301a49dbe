"""Normal modes of every subcase of a deck, one solution per distinct constraint set.

:func:`modes_by_subcase` is what ``flutterrisk modes DECK`` computes (the command only
prints it): the deck's subcases grouped by (SPC, MPC, METHOD), since subcases that share
those three have the same normal modes, then one
:class:`~flutterrisk.structures.fe.model.FEModel` and one eigen-solution per group,
optionally with the rigid-body mass properties. The result is typed
(:class:`ModesBySubcase` of :class:`SubcaseModes`); ``to_dict()`` is the command's JSON
document.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from flutterrisk.errors import InputError

if TYPE_CHECKING:
    from flutterrisk.io.nastran import NastranDeck
    from flutterrisk.structures.fe.model import MassProperties, ModesResult

__all__ = ["ModesBySubcase", "SubcaseModes", "modes_by_subcase", "subcase_groups"]


def subcase_groups(deck: NastranDeck, subcase: int | None = None) -> list[list[int | None]]:
    """The deck's subcase ids grouped by (SPC, MPC, METHOD), in the deck's order.

    Parameters
    ----------
    deck : NastranDeck
        The deck (:func:`flutterrisk.io.nastran.read_deck`).
    subcase : int, optional
        Only this subcase (one group of one). Default every subcase.

    Returns
    -------
    list of list of int or None
        One list of subcase ids per group; ``[[None]]`` for a deck without subcases
        (its case control alone).

    Raises
    ------
    InputError
        ``subcase`` is not a subcase of the deck.
    """
    if subcase is not None:
        return [[deck.subcase(subcase).id]]
    subs = list(getattr(deck, "subcases", []) or [])
    if not subs:
        return [[None]]
    groups: dict[tuple[int | None, int | None, int | None], list[int | None]] = {}
    for sc in subs:
        groups.setdefault((sc.spc, sc.mpc, sc.method), []).append(sc.id)
    return list(groups.values())


@dataclass(frozen=True)
class SubcaseModes:
    """The normal modes shared by a group of subcases.

    Attributes
    ----------
    subcases : tuple of int
        The subcase ids of the group (same SPC, MPC and METHOD); empty for a deck
        without subcases.
    modes : ModesResult
        Their normal modes (frequencies [Hz], eigenvalues [(rad/s)^2], generalised
        mass and stiffness, AUTOSPC report, zero-frequency modes).
    mass_properties : MassProperties or None
        Rigid-body mass properties [deck mass units, WTMASS applied], when asked for.
    wtmass : float
        The deck's PARAM WTMASS (1.0 when absent).
    """

    subcases: tuple[int, ...]
    modes: ModesResult
    mass_properties: MassProperties | None
    wtmass: float

    def to_dict(self) -> dict[str, object]:
        """``{"subcases", "normalization", "modes": [{mode, frequency_hz, eigenvalue,
        generalized_mass, generalized_stiffness}], "autospc", "zero_modes"
        [, "mass_properties": {mass, cg, inertia_cg, reference}]}``."""
        res = self.modes
        out: dict[str, object] = {
            "subcases": list(self.subcases),
            "normalization": res.normalization,
            "modes": [
                {"mode": i + 1, "frequency_hz": res.frequencies_hz[i],
                 "eigenvalue": res.eigenvalues[i],
                 "generalized_mass": res.generalized_mass[i],
                 "generalized_stiffness": res.generalized_stiffness[i]}
                for i in range(res.n_modes)
            ],
            "autospc": res.autospc,
            "zero_modes": res.zero_modes,
        }
        mp = self.mass_properties
        if mp is not None:
            out["mass_properties"] = {"mass": mp.mass, "cg": mp.cg, "inertia_cg": mp.inertia,
                                      "reference": mp.reference}
        return out


@dataclass(frozen=True)
class ModesBySubcase:
    """Normal modes of a deck, one :class:`SubcaseModes` per group of subcases.

    Attributes
    ----------
    path : str
        The deck's path.
    subcase : int or None
        The one subcase asked for, or None (every subcase).
    groups : tuple of SubcaseModes
        One entry per (SPC, MPC, METHOD) group, in the deck's subcase order.
    """

    path: str
    subcase: int | None
    groups: tuple[SubcaseModes, ...]

    def to_dict(self) -> dict[str, object]:
        """``{"deck", "subcase", <the first group's keys but "subcases">, "subcases":
        [each group's to_dict()]}`` (the JSON of ``flutterrisk modes``)."""
        entries = [g.to_dict() for g in self.groups]
        first = {k: v for k, v in entries[0].items() if k != "subcases"}
        return {"deck": self.path, "subcase": self.subcase, **first, "subcases": entries}


def modes_by_subcase(path: str | Path, *, n_modes: int | None = None,
                     subcase: int | None = None, norm: str | None = None,
                     mass: bool = False) -> ModesBySubcase:
    """Read a deck and solve the normal modes of each group of its subcases.

    Parameters
    ----------
    path : str or pathlib.Path
        NASTRAN deck (``.bdf``/``.dat``; INCLUDEs resolved).
    n_modes : int, optional
        Number of lowest modes (default: each subcase's EIGRL/EIGR); at least 1.
    subcase : int, optional
        Only this subcase. Default every subcase, grouped by (SPC, MPC, METHOD)
        (:func:`subcase_groups`).
    norm : {"MASS", "MAX"}, optional
        Mode normalisation (default: the method card's NORM).
    mass : bool, default False
        Also compute the rigid-body mass properties (reference PARAM GRDPNT or the
        origin).

    Returns
    -------
    ModesBySubcase
        The modes of every group.

    Raises
    ------
    InputError
        ``n_modes`` below 1, an unknown subcase, or a deck the reader or the FE model
        refuses (missing file, bad card).
    """
    from flutterrisk.io.nastran import read_deck
    from flutterrisk.structures.fe.model import FEModel

    if n_modes is not None and n_modes < 1:
        raise InputError(f"n_modes must be >= 1, got {n_modes}")
    deck = read_deck(path)
    groups = []
    for ids in subcase_groups(deck, subcase):
        model = FEModel.from_deck(deck, subcase=ids[0])
        res = model.modes(n_modes=n_modes, norm=norm)
        mp = model.mass_properties() if mass else None
        groups.append(SubcaseModes(tuple(i for i in ids if i is not None), res, mp,
                                   float(model.wtmass)))
    return ModesBySubcase(str(path), subcase, tuple(groups))
