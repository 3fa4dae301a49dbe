"""Damage zones of a side file: drafted by rule, read in the old and the new layout.

Layout (shared with the bundled tail's side files)::

    "damage_zones": {"<zone name>": {"description": "...", "elements": [EID, ...]}, ...}

The single zone of the earlier layout, ``"damage_zone": {"description", "elements"[,
"width"]}``, reads as one zone named :data:`OLD_ZONE_NAME`. The width of a damage-zone
element along the aircraft x axis (the damage's cross-section ``W``, METHOD.md sec. 7)
is computed from the mesh (:func:`element_width_x`) unless the old layout lists it.

Rules (``flutterrisk init --damage-zone NAME=RULE``): one or more terms separated by
``;``, all of which an element must meet; only shell elements (CQUAD4, CTRIA3) take
damage:

- ``pid:1,2,10-12``: the elements of these property cards;
- ``elements:1-40,45``: these element IDs (a non-shell one is an error);
- ``box:x0,y0,z0,x1,y1,z1``: elements whose centroid lies in the box (deck length unit);
- ``set1:SID``: the IDs of the deck's SET1 card SID, read as element IDs.

The same rules are keys of the job config (``[[panels]]``, ``[[damage_zones]]``: ``pids``,
``elements``, ``set1``, ``box``), read by :func:`rule_from_table` into the same rule
table; :func:`rule_tables_toml` writes a rule table as such a TOML table.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.uncertainty.damage import element_width_x  # the one width rule

__all__ = ["OLD_ZONE_NAME", "RULE_TERMS", "SHELL_CARDS", "element_width_x", "ids_text",
           "parse_zone_rule", "read_damage_zones", "resolve_set1", "rule_from_table",
           "rule_tables_toml", "rule_text", "select_zone", "side_has_damage_zone",
           "zone_widths"]

#: selector keys of a rule table (job config) and their text terms (``init`` options)
RULE_TERMS = {"pids": "pid", "elements": "elements", "set1": "set1", "box": "box"}

#: the name the old single ``damage_zone`` reads as
OLD_ZONE_NAME = "fin_box_skins"
#: element cards that take damage
SHELL_CARDS = ("CQUAD4", "CTRIA3")


def _ids(text: str, where: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        m = re.fullmatch(r"(\d+)(?:\s*-\s*(\d+))?", part)
        if not m:
            raise InputError(f"{where}: cannot read {part!r} (IDs and ranges, e.g. 1,4,10-20)")
        lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
        if hi < lo:
            raise InputError(f"{where}: range {part!r} runs backwards")
        out += range(lo, hi + 1)
    return out


def ids_text(ids: Any) -> str:
    """``[1, 2, 3, 7]`` -> ``"1-3,7"``: IDs as sorted ranges (the form rules read).

    Parameters
    ----------
    ids : iterable of int
        Card IDs (any order, repeats allowed).

    Returns
    -------
    str
        The distinct IDs, sorted, runs of consecutive IDs written ``lo-hi``, joined by
        ``,``; ``""`` for no IDs.
    """
    v = sorted({int(i) for i in ids})
    parts: list[str] = []
    i = 0
    while i < len(v):
        j = i
        while j + 1 < len(v) and v[j + 1] == v[j] + 1:
            j += 1
        parts.append(str(v[i]) if i == j else f"{v[i]}-{v[j]}")
        i = j + 1
    return ",".join(parts)


def rule_text(rule: Mapping[str, Any]) -> str:
    """The text form of a rule table (``pid:1-4;box:...``), as ``init`` takes it.

    Parameters
    ----------
    rule : Mapping
        A rule table (:func:`parse_zone_rule`, :func:`rule_from_table`): any of
        ``pids``, ``elements`` (IDs), ``set1`` (a SET1 card ID) and ``box`` (two corners,
        deck length unit).

    Returns
    -------
    str
        The terms ``pid:``, ``elements:``, ``set1:``, ``box:`` present, in that order,
        joined by ``;``.
    """
    terms = []
    for key in ("pids", "elements"):
        if key in rule:
            terms.append(f"{RULE_TERMS[key]}:{ids_text(rule[key])}")
    if "set1" in rule:
        terms.append(f"set1:{int(rule['set1'])}")
    if "box" in rule:
        terms.append("box:" + ",".join(f"{float(x):g}" for c in rule["box"] for x in c))
    return ";".join(terms)


def _name(where: str, name: Any) -> str:
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise InputError(f"{where}: name {name!r}: letters, digits, _ . - only")
    return name


def rule_from_table(where: str, table: Any, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    """A job config rule table -> the rule table of :func:`parse_zone_rule`.

    Keys: ``name`` (required), one or more of ``pids`` and ``elements`` (a string of IDs
    and ranges, ``"1-40,45"``, or a list of integers), ``set1`` (a SET1 card ID),
    ``box`` (six numbers ``[x0, y0, z0, x1, y1, z1]``, deck length unit), and the keys
    ``extra`` (returned as given, e.g. ``cov``).

    Parameters
    ----------
    where : str
        Where the table is (e.g. ``"[[damage_zones]] 2"``), the start of every error
        message.
    table : Mapping
        The TOML table as read.
    extra : tuple of str, optional
        Further keys allowed and passed through unchanged.

    Returns
    -------
    dict
        ``name``, ``pids`` / ``elements`` (lists of int), ``set1`` (int), ``box`` (two
        corners ``[[x0, y0, z0], [x1, y1, z1]]``, floats, deck length unit) for the keys
        given, the ``extra`` keys given, and ``rule`` (:func:`rule_text` of the rule).

    Raises
    ------
    InputError
        Not a table, unknown key, no name or no selector, a bad ID list or range, a box
        that is not six finite numbers; the message starts with ``where``.
    """
    if not isinstance(table, Mapping):
        raise InputError(f"{where} must be a table, got {table!r}")
    allowed = {"name", *RULE_TERMS, *extra}
    bad = sorted(set(table) - allowed)
    if bad:
        raise InputError(f"{where}: unknown keys {bad}; allowed {sorted(allowed)}")
    if "name" not in table:
        raise InputError(f"{where}: 'name' is required")
    name = _name(where, table["name"])
    where = f"{where} {name!r}"
    if not set(table) & set(RULE_TERMS):
        raise InputError(f"{where}: no selector; give one or more of "
                         f"{sorted(RULE_TERMS)}")
    out: dict[str, Any] = {"name": name}
    for key in ("pids", "elements"):
        if key not in table:
            continue
        v = table[key]
        if isinstance(v, str):
            ids = _ids(v, f"{where}: {key}")
        elif isinstance(v, list) and v and all(
                isinstance(i, int) and not isinstance(i, bool) and i > 0 for i in v):
            ids = [int(i) for i in v]
        else:
            raise InputError(f"{where}: {key} must be IDs and ranges (\"1-40,45\") or a "
                             f"non-empty list of positive integers, got {v!r}")
        out[key] = ids
    if "set1" in table:
        v = table["set1"]
        if isinstance(v, bool) or not isinstance(v, int) or v <= 0:
            raise InputError(f"{where}: set1 must be a SET1 card ID (an integer > 0), got "
                             f"{v!r}")
        out["set1"] = int(v)
    if "box" in table:
        v = table["box"]
        ok = (isinstance(v, list) and len(v) == 6 and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in v)
            and bool(np.all(np.isfinite(np.asarray(v, dtype=float)))))
        if not ok:
            raise InputError(f"{where}: box needs 6 numbers [x0, y0, z0, x1, y1, z1], got "
                             f"{v!r}")
        out["box"] = [[float(x) for x in v[:3]], [float(x) for x in v[3:]]]
    for key in extra:
        if key in table:
            out[key] = table[key]
    out["rule"] = rule_text(out)
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def rule_tables_toml(table: str, rules: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """``[[table]]`` TOML lines of named rule tables (``init`` writes them into job.toml).

    Parameters
    ----------
    table : str
        The name of the TOML array of tables (``"panels"``, ``"damage_zones"``).
    rules : Mapping
        ``{name: rule table}``; each rule's ``pids``, ``elements``, ``set1``, ``box``
        and a non-empty ``cov`` are written.

    Returns
    -------
    list of str
        The TOML lines, one table after another, each followed by an empty line.
    """
    lines: list[str] = []
    for name, rule in rules.items():
        lines += [f"[[{table}]]", f"name = {_toml_value(name)}"]
        for key in ("pids", "elements"):
            if key in rule:
                lines.append(f"{key} = {_toml_value(ids_text(rule[key]))}")
        if "set1" in rule:
            lines.append(f"set1 = {int(rule['set1'])}")
        if "box" in rule:
            lines.append("box = " + _toml_value([float(x) for c in rule["box"] for x in c]))
        if rule.get("cov"):
            lines.append(f"cov = {_toml_value(dict(rule['cov']))}")
        lines.append("")
    return lines


def resolve_set1(deck: Any, where: str, rule: Mapping[str, Any]) -> list[int] | None:
    """The element IDs of a rule's ``set1`` (the SET1 card's IDs), None without one.

    Parameters
    ----------
    deck : Deck
        The parsed deck (its ``set1`` cards).
    where : str
        The start of the error message.
    rule : Mapping
        A rule table.

    Returns
    -------
    list of int or None
        The IDs of SET1 card ``rule["set1"]``, or None when the rule has no ``set1``.

    Raises
    ------
    InputError
        The deck has no SET1 card of that ID.
    """
    if "set1" not in rule:
        return None
    card = getattr(deck, "set1", {}).get(int(rule["set1"]))
    if card is None:
        raise InputError(f"{where}: set1 = {int(rule['set1'])}: the deck has no SET1 "
                         f"{int(rule['set1'])} (it has {sorted(getattr(deck, 'set1', {}))})")
    return [int(i) for i in card.ids]


def parse_zone_rule(text: str, option: str = "--damage-zone") -> tuple[str, dict[str, Any]]:
    """``NAME=RULE`` of ``--damage-zone`` (or ``--panel``) -> (name, rule table).

    The rule table has ``pids``, ``elements`` (lists of int) and ``box`` (two corners)
    for the terms given, and ``rule`` (the text, for the zone's description).

    Parameters
    ----------
    text : str
        ``NAME=RULE``: a name of letters, digits, ``_ . -`` and the rule's terms
        (module docstring), separated by ``;``.
    option : str, optional
        The command-line option the text came from, for the error message.

    Returns
    -------
    name : str
        The zone (or panel) name.
    rule : dict
        ``pids``, ``elements`` (lists of int), ``set1`` (int), ``box`` (two corners, deck
        length unit) for the terms given, and ``rule`` (the rule text).

    Raises
    ------
    InputError
        Not ``NAME=RULE``, a bad name, an unknown or malformed term.
    """
    name, eq, rule = text.partition("=")
    name = name.strip()
    where = f"{option} {text!r}"
    if not eq or not name or not rule.strip():
        raise InputError(f"{where}: expected NAME=RULE, e.g. skins=pid:1,2 or "
                         "le=box:0,0,-1,0.3,5,1")
    if not re.fullmatch(r"[A-Za-z0-9_.-]+", name):
        raise InputError(f"{where}: zone name {name!r}: letters, digits, _ . - only")
    out: dict[str, Any] = {"rule": rule.strip()}
    for term in rule.split(";"):
        key, colon, val = term.strip().partition(":")
        key = key.strip().lower()
        if not colon:
            raise InputError(f"{where}: term {term.strip()!r} is not KEY:VALUES (pid, "
                             "elements, set1, box)")
        if key in ("pid", "pids"):
            out["pids"] = _ids(val, where)
        elif key in ("elements", "eid", "eids"):
            out["elements"] = _ids(val, where)
        elif key == "set1":
            try:
                out["set1"] = int(val)
            except ValueError:
                raise InputError(f"{where}: set1 needs one SET1 card ID, got {val!r}") \
                    from None
        elif key == "box":
            try:
                v = [float(x) for x in val.split(",")]
            except ValueError:
                v = []
            if len(v) != 6 or not np.all(np.isfinite(v)):
                raise InputError(f"{where}: box needs 6 numbers x0,y0,z0,x1,y1,z1, got "
                                 f"{val!r}")
            out["box"] = [v[:3], v[3:]]
        else:
            raise InputError(f"{where}: unknown term {key!r} (pid, elements, set1, box)")
    return name, out


def _centroid(deck: Any, el: Any) -> np.ndarray:
    return np.array([deck.grids[int(n)].xyz for n in el.nids], dtype=float).mean(axis=0)


def select_zone(deck: Any, name: str, rule: Mapping[str, Any]) -> list[int]:
    """Shell elements (CQUAD4/CTRIA3) of ``deck`` that meet every term of ``rule``.

    Parameters
    ----------
    deck : Deck
        The parsed deck (its grids, shell elements and SET1 cards).
    name : str
        The zone's name, for the error messages.
    rule : Mapping
        A rule table (:func:`parse_zone_rule`); a ``box`` selects by element centroid
        (deck length unit, corners in any order, inclusive within 1e-12).

    Returns
    -------
    list of int
        The element IDs, sorted.

    Raises
    ------
    InputError
        The deck has no shell elements, a listed element is not a shell of the deck, or
        no element meets the rule.
    """
    shells = {int(e): el for c in SHELL_CARDS for e, el in deck.elements.get(c, {}).items()}
    if not shells:
        raise InputError(f"damage zone {name!r}: the deck has no shell elements (CQUAD4, "
                         "CTRIA3): damage zones need skins")
    keep = set(shells)
    s1 = resolve_set1(deck, f"damage zone {name!r}", rule)
    if s1 is not None:
        bad = sorted(set(s1) - keep)
        if bad:
            raise InputError(f"damage zone {name!r}: SET1 {rule['set1']} lists {bad[:5]}, "
                             f"not CQUAD4/CTRIA3 elements of the deck ({len(bad)} of "
                             f"{len(s1)})")
        keep &= set(s1)
    if "elements" in rule:
        bad = sorted(set(rule["elements"]) - keep)
        if bad:
            raise InputError(f"damage zone {name!r}: elements {bad[:5]} are not CQUAD4/CTRIA3 "
                             f"elements of the deck ({len(bad)} of {len(rule['elements'])})")
        keep &= set(rule["elements"])
    if "pids" in rule:
        keep = {e for e in keep if int(shells[e].pid) in set(rule["pids"])}
    if "box" in rule:
        lo = np.minimum(*map(np.asarray, rule["box"]))
        hi = np.maximum(*map(np.asarray, rule["box"]))
        keep = {e for e in keep
                if np.all((_centroid(deck, shells[e]) >= lo - 1e-12)
                          & (_centroid(deck, shells[e]) <= hi + 1e-12))}
    if not keep:
        raise InputError(f"damage zone {name!r}: no CQUAD4/CTRIA3 element meets the rule "
                         f"{rule.get('rule', dict(rule))!r}")
    return sorted(keep)


def zone_widths(deck: Any, elements: Any) -> list[float]:
    """Width along the aircraft x axis of each element (:func:`element_width_x`).

    Parameters
    ----------
    deck : Deck
        The parsed deck (its grids and shell elements).
    elements : iterable of int
        CQUAD4/CTRIA3 element IDs.

    Returns
    -------
    list of float
        The widths, in the order of ``elements`` (deck length unit).

    Raises
    ------
    InputError
        An ID that is not a CQUAD4/CTRIA3 of the deck, or a degenerate element.
    """
    shells = {int(e): el for c in SHELL_CARDS for e, el in deck.elements.get(c, {}).items()}
    out = []
    for e in elements:
        el = shells.get(int(e))
        if el is None:
            raise InputError(f"damage-zone element {int(e)} is not a CQUAD4/CTRIA3 of the deck")
        try:
            out.append(element_width_x(np.array([deck.grids[int(n)].xyz for n in el.nids])))
        except InputError as exc:
            raise InputError(f"damage-zone element {int(e)}: {exc}") from None
    return out


def read_damage_zones(side: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """The side file's damage zones, ``{name: {"description", "elements"[, "width"]}}``.

    ``damage_zones`` (the layout above) or the old single ``damage_zone`` (as one zone
    :data:`OLD_ZONE_NAME`); ``{}`` when there is none (absent or null). With both,
    ``damage_zones`` wins, as in :func:`flutterrisk.uncertainty.damage.read_damage_zones`
    (tail-gen 2's side file keeps the old key for older readers).

    Parameters
    ----------
    side : Mapping
        The side file, as read from its JSON.

    Returns
    -------
    dict
        ``{name: zone table}``, the zone tables as in the side file.

    Raises
    ------
    InputError
        A zone that is not a table with a non-empty ``elements`` list.
    """
    new, old = side.get("damage_zones"), side.get("damage_zone")
    zones = dict(new) if new else ({OLD_ZONE_NAME: old} if old else {})
    for name, z in zones.items():
        where = f"side file: damage_zones.{name}" if new else "side file: damage_zone"
        if not isinstance(z, Mapping) or not isinstance(z.get("elements"), list) \
                or not z["elements"]:
            raise InputError(f"{where} must be a table with a non-empty 'elements' list")
        if "width" in z and len(z["width"]) != len(z["elements"]):
            raise InputError(f"{where}: 'width' has {len(z['width'])} values for "
                             f"{len(z['elements'])} elements")
    return zones


def side_has_damage_zone(side_doc: dict) -> bool:
    """Whether a side file lists a damage zone: ``damage_zones`` (named zones) or the old
    single ``damage_zone``; a side file with neither key (written before either existed)
    counts as having one, as before.

    Parameters
    ----------
    side_doc : dict
        The panel side file, as read from its JSON.

    Returns
    -------
    bool
        True when it lists a (non-empty) zone or has neither key.
    """
    if "damage_zones" in side_doc or "damage_zone" in side_doc:
        return bool(side_doc.get("damage_zones") or side_doc.get("damage_zone"))
    return True
