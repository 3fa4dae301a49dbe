"""Random fields of structural properties (METHOD.md sec. 6).

Model
-----
The structure is split into *panels* (groups of elements manufactured together,
listed in a side file such as ``models/tail/tail_panels.json``). Panels are mutually
independent. For a property ``a`` of panel ``p`` (shell thickness ``t``, the in-plane
stiffnesses ``g11``, ``g22``, ``g12``, bar/rod ``area`` and ``e``, lumped ``mass``,
bush stiffness ``k``) the multiplicative factor on the nominal value of element ``i``
is

* ``distribution="lognormal"`` (default, factors always positive, mean exactly 1)::

      f_i = exp(s_p z_p - s_p^2 / 2) * exp(s_e g_i - s_e^2 / 2),
      s_p^2 = ln(1 + COV_p^2),  s_e^2 = ln(1 + COV_e^2)

* ``distribution="normal"``::

      f_i = (1 + COV_p z_p) * (1 + COV_e g_i)

with ``z_p ~ N(0, 1)`` the panel-to-panel variable and ``g_i`` a zero-mean,
unit-variance Gaussian field over the element centroids with the exponential
(Markov) correlation [E11] ``rho(x, x') = exp(-|x - x'| / R_cor)``. Different
properties are independent of each other.

Field sampling
--------------
``method="kl"`` (default): Karhunen-Loeve expansion of the correlation matrix of each
panel, ``g = sum_k sqrt(lambda_k) phi_k xi_k`` truncated to the fewest terms whose
eigenvalues keep the fraction ``energy`` (default 0.95) of the trace (the total
variance); each element's truncated variance is then rescaled to exactly 1
("variance-corrected" KL), so the COV of every element is the nominal one.
``method="cholesky"``: exact sampling ``g = L xi`` with ``L L^T = rho`` (no
truncation; no KL features).

Named features
--------------
The surrogates of step 5 learn from a small set of named, standard-normal features:
per panel and property the panel variable ``<panel>.<prop>.mean`` (= ``z_p``) and the
leading ``n_kl_features`` KL coefficients ``<panel>.<prop>.kl1``, ...; per element for
groups declared ``named_elements`` (the lumped masses, the bush cards) one feature per
element ``<panel>.<prop>.<id>``. All other standard-normal variables (the remaining KL
coefficients, Cholesky variables, unnamed element scatter) are the *residual*.

Reproducibility: :meth:`RandomFieldModel.sample` draws the ``n_features`` feature
values, then the ``n_residual`` residual values, from the given generator, in this
fixed order. :meth:`RandomFieldModel.field_from_features` rebuilds the full field
from (possibly modified) features and a generator in the same initial state (it draws
and discards the feature block, then draws the residual), or with the residual set to
zero (the conditional-mean field given the features).

Units: correlation radii are in the deck's length unit; the METHOD.md table (inches)
is converted with ``length_unit_m`` (metres per deck length unit).
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import scipy.linalg
from scipy.spatial.distance import cdist

from flutterrisk.errors import InputError

INCH = 0.0254  # [m]

Distribution = Literal["lognormal", "normal"]
Method = Literal["kl", "cholesky"]

#: properties varied per kind of panel (the FE card fields they act on: see variants.py)
KIND_PROPERTIES: dict[str, tuple[str, ...]] = {
    "shell": ("t", "g11", "g22", "g12"),
    "shear": ("t", "g12"),
    "bar": ("area", "e"),
    "rod": ("area", "e"),
    "conm2": ("mass",),
    "pbush": ("k",),
    "laminate": ("t", "e1", "e2", "g12", "e"),  # per ply: see panel_properties
}

#: per-ply properties of a ``laminate`` panel's MAT8 ply: the ply thickness and its
#: MAT8 E1, E2, G12
PLY_PROPERTIES: tuple[str, ...] = ("t", "e1", "e2", "g12")
#: per-ply properties of a MAT1 (isotropic) ply: thickness and E (G scaled with it, so
#: NU is kept: G from NU)
ISO_PLY_PROPERTIES: tuple[str, ...] = ("t", "e")
#: ply material cards a laminate panel scatters
PLY_MATERIALS = ("MAT8", "MAT1")


def panel_properties(kind: str, plies: int = 0,
                     ply_materials: Sequence[str] = ()) -> tuple[str, ...]:
    """Properties a panel varies: ``KIND_PROPERTIES[kind]``, or for a ``laminate`` of
    ``plies`` plies ``ply1.t, ply1.e1, ..., ply<n>.g12`` (every ply its own field; a
    MAT1 ply, ``ply_materials[k - 1] == "MAT1"``, has ``ply<k>.t, ply<k>.e``).

    Parameters
    ----------
    kind : str
        The panel kind, a key of ``KIND_PROPERTIES``.
    plies : int, optional
        Number of plies of a ``laminate`` panel (unused for other kinds).
    ply_materials : sequence of str, optional
        Material card per ply (``"MAT8"`` or ``"MAT1"``, bottom first); empty for all
        MAT8.

    Returns
    -------
    tuple of str
        The property names, in field order.
    """
    if kind == "laminate":
        mats = list(ply_materials) or ["MAT8"] * int(plies)
        return tuple(f"ply{k}.{q}" for k in range(1, int(plies) + 1)
                     for q in (ISO_PLY_PROPERTIES if mats[k - 1] == "MAT1"
                               else PLY_PROPERTIES))
    return KIND_PROPERTIES[kind]


def base_property(prop: str) -> str:
    """``ply3.e1`` -> ``e1`` (the key of the per-kind table); other names unchanged.

    Parameters
    ----------
    prop : str
        A property name, per-ply (``ply<k>.<q>``) or not.

    Returns
    -------
    str
        The part after the last ``.``.
    """
    return prop.rsplit(".", 1)[-1]


@dataclass(frozen=True)
class PropertySpec:
    """Scatter of one property.

    Parameters
    ----------
    panel_cov : float
        Panel-to-panel coefficient of variation (>= 0).
    element_cov : float
        Element-to-element COV inside a panel (>= 0).
    corr_radius : float or None
        Correlation radius ``R_cor`` of [E11] [deck length unit], > 0; ``None`` means
        independent elements (white noise).
    named_elements : bool
        Make every element's variable a named feature (small groups only).
    """

    panel_cov: float
    element_cov: float = 0.0
    corr_radius: float | None = None
    named_elements: bool = False

    def __post_init__(self) -> None:
        for name in ("panel_cov", "element_cov"):
            v = getattr(self, name)
            if not np.isfinite(v) or v < 0:
                raise InputError(f"{name} must be finite and >= 0, got {v!r}")
        if self.corr_radius is not None and (
            not np.isfinite(self.corr_radius) or self.corr_radius <= 0
        ):
            raise InputError(f"corr_radius must be > 0 (or None), got {self.corr_radius!r}")


def default_specs(length_unit_m: float = 1.0) -> dict[str, dict[str, PropertySpec]]:
    """METHOD.md sec. 6 defaults, per panel kind and property.

    Shell thickness 0.03/0.01/10 in; G11, G22, G12 0.05/0.02/100 in; PBAR/PROD area
    and E COV 0.02 (taken as panel-level: the caps or rods of one group share a
    manufacturing lot); CONM2 COV 0.02 per mass; CSHEAR webs as the shells' ``t`` and
    ``g12``. PBUSH stiffness COV 0.02 per card is our assumption (METHOD.md only says
    hinge and actuator stiffness "scatter little").

    Parameters
    ----------
    length_unit_m : float
        Metres per deck length unit (1.0 for SI decks, 0.0254 for inch decks).

    Returns
    -------
    dict
        ``{kind: {prop: PropertySpec}}`` for the kinds ``shell``, ``shear``, ``bar``,
        ``rod``, ``conm2``, ``pbush``, ``laminate``; correlation radii in the deck
        length unit.
    """
    if not np.isfinite(length_unit_m) or length_unit_m <= 0:
        raise InputError(f"length_unit_m must be > 0, got {length_unit_m!r}")
    r10 = 10 * INCH / length_unit_m
    r100 = 100 * INCH / length_unit_m
    g = PropertySpec(0.05, 0.02, r100)
    return {
        "shell": {"t": PropertySpec(0.03, 0.01, r10), "g11": g, "g22": g, "g12": g},
        "shear": {"t": PropertySpec(0.03, 0.01, r10), "g12": g},
        "bar": {"area": PropertySpec(0.02), "e": PropertySpec(0.02)},
        "rod": {"area": PropertySpec(0.02), "e": PropertySpec(0.02)},
        "conm2": {"mass": PropertySpec(0.0, 0.02, None, named_elements=True)},
        "pbush": {"k": PropertySpec(0.0, 0.02, None, named_elements=True)},
        # every ply of a PCOMP as a shell of METHOD.md's table (our assumption: the table
        # is for the laminate; plies scattering independently give the laminate a COV
        # about 1/sqrt(n_plies) of it)
        # (a MAT1 ply's E, with G: the shells' moduli row, as e1)
        "laminate": {"t": PropertySpec(0.03, 0.01, r10), "e1": g, "e2": g, "g12": g,
                     "e": g},
    }


@dataclass(frozen=True)
class Panel:
    """A separately manufactured group of elements (or of cards for ``pbush``).

    Parameters
    ----------
    name : str
        The panel's name.
    kind : str
        Its kind, a key of ``KIND_PROPERTIES`` (``shell``, ``shear``, ``bar``, ``rod``,
        ``conm2``, ``pbush``, ``laminate``).
    elements : ndarray of int, shape (n,)
        Element IDs (card IDs for ``conm2`` and ``pbush``); at least one.
    centroids : ndarray of float, shape (n, 3)
        Element centroids (deck length unit), the points of the correlated field; empty
        for zeros.
    plies : int, optional
        Number of plies of a ``laminate`` panel (its PCOMPs, SYM expanded; every
        element of the panel must have that many), 0 for the other kinds.
    ply_materials : tuple of str, optional
        The material card of each ply (``"MAT8"`` or ``"MAT1"``, bottom first), empty
        for all MAT8.
    """

    name: str
    kind: str
    elements: np.ndarray
    centroids: np.ndarray
    plies: int = 0
    ply_materials: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KIND_PROPERTIES:
            raise InputError(
                f"panel {self.name!r}: unknown kind {self.kind!r}; known: "
                f"{sorted(KIND_PROPERTIES)}"
            )
        el = np.asarray(self.elements, dtype=np.int64).reshape(-1)
        if el.size == 0:
            raise InputError(f"panel {self.name!r} has no elements")
        c = np.asarray(self.centroids, dtype=float)
        if c.size == 0:
            c = np.zeros((el.size, 3))
        if c.shape != (el.size, 3):
            raise InputError(
                f"panel {self.name!r}: centroids shape {c.shape}, expected ({el.size}, 3)"
            )
        if self.kind == "laminate" and (int(self.plies) != self.plies or self.plies < 1):
            raise InputError(f"panel {self.name!r}: a laminate panel needs 'plies' >= 1 (the "
                             f"plies of its PCOMP), got {self.plies!r}")
        if self.kind != "laminate" and self.plies:
            raise InputError(f"panel {self.name!r}: 'plies' is for laminate panels only "
                             f"(kind {self.kind!r})")
        mats = tuple(str(m).upper() for m in self.ply_materials)
        if mats and (self.kind != "laminate" or len(mats) != self.plies
                     or any(m not in PLY_MATERIALS for m in mats)):
            raise InputError(f"panel {self.name!r}: 'ply_materials' must list one of "
                             f"{list(PLY_MATERIALS)} per ply of a laminate panel "
                             f"({self.plies} plies), got {list(self.ply_materials)!r}")
        object.__setattr__(self, "elements", el)
        object.__setattr__(self, "centroids", c)
        object.__setattr__(self, "plies", int(self.plies))
        object.__setattr__(self, "ply_materials", mats)

    @property
    def properties(self) -> tuple[str, ...]:
        """The properties this panel varies (:func:`panel_properties`)."""
        return panel_properties(self.kind, self.plies, self.ply_materials)


def load_panels(path: str | Path) -> tuple[list[Panel], dict]:
    """Read panels from a side file (``tail_panels.json`` layout).

    Parameters
    ----------
    path : str or Path
        The side file (JSON with a ``panels`` table).

    Returns
    -------
    panels : list of Panel
        The panels of the ``panels`` table, in file order.
    meta : dict
        The whole file as read (units, damage zone, design data, ...).

    Raises
    ------
    InputError
        The file is missing, not JSON, has no ``panels`` table, or a panel is invalid.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except FileNotFoundError:
        raise InputError(f"panel side file {str(p)!r} not found") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"panel side file {str(p)!r} is not valid JSON: {exc}") from None
    if "panels" not in data or not isinstance(data["panels"], dict):
        raise InputError(f"panel side file {str(p)!r} has no 'panels' table")
    panels = [
        Panel(name, d["kind"], np.asarray(d["elements"]), np.asarray(d.get("centroids", [])),
              _plies(name, d), _ply_materials(name, d))
        for name, d in data["panels"].items()
    ]
    return panels, data


def _plies(name: str, d: Mapping) -> int:
    v = d.get("plies", 0)
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"side file: panels.{name}.plies must be an integer, got {v!r}")
    return v


def _ply_materials(name: str, d: Mapping) -> tuple[str, ...]:
    v = d.get("ply_materials", [])
    if not isinstance(v, list) or not all(isinstance(m, str) for m in v):
        raise InputError(f"side file: panels.{name}.ply_materials must be a list of "
                         f"{list(PLY_MATERIALS)}, got {v!r}")
    return tuple(v)


def _spec_from(where: str, d: object, base: PropertySpec | None) -> PropertySpec:
    if not isinstance(d, Mapping):
        raise InputError(f"side file: {where} must be a table of panel_cov, element_cov, "
                         f"corr_radius, named_elements, got {d!r}")
    allowed = {"panel_cov", "element_cov", "corr_radius", "named_elements"}
    bad = sorted(set(d) - allowed)
    if bad:
        raise InputError(f"side file: {where}: unknown keys {bad}; allowed {sorted(allowed)}")
    start = base or PropertySpec(0.0)
    vals = {k: d.get(k, getattr(start, k)) for k in sorted(allowed)}
    for k in ("panel_cov", "element_cov"):
        v = vals[k]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InputError(f"side file: {where}.{k} must be a number >= 0, got {v!r}")
    try:
        return PropertySpec(float(vals["panel_cov"]), float(vals["element_cov"]),
                            None if vals["corr_radius"] is None else float(vals["corr_radius"]),
                            bool(vals["named_elements"]))
    except InputError as exc:
        raise InputError(f"side file: {where}: {exc}") from None


def specs_from_side(side: Mapping, length_unit_m: float = 1.0
                    ) -> tuple[dict[str, dict[str, PropertySpec]],
                               dict[str, dict[str, PropertySpec]]]:
    """Scatter of a side file: per-kind table and per-panel overrides.

    ``side["random_field"]`` (``{kind: {prop: {panel_cov, element_cov, corr_radius,
    named_elements}}}``) replaces :func:`default_specs` key by key (a key left out keeps
    its default); a panel's ``"cov"`` entry (``{prop: {...}}``) overrides its own
    properties. Correlation radii are in the deck's length unit.

    Parameters
    ----------
    side : mapping
        The side file (``random_field``, ``panels`` with their ``cov``).
    length_unit_m : float
        Metres per deck length unit (the default correlation radii, :func:`default_specs`,
        are converted with it).

    Returns
    -------
    specs, panel_specs
        For :class:`RandomFieldModel`.

    Raises
    ------
    InputError
        Unknown kind, property or key, or a bad value (the message names its place).
    """
    specs = default_specs(length_unit_m)
    table = side.get("random_field") or {}
    if not isinstance(table, Mapping):
        raise InputError(f"side file: random_field must be a table, got {table!r}")
    for kind, props in table.items():
        if kind not in KIND_PROPERTIES:
            raise InputError(f"side file: random_field.{kind}: unknown panel kind; known "
                             f"{sorted(KIND_PROPERTIES)}")
        if not isinstance(props, Mapping):
            raise InputError(f"side file: random_field.{kind} must be a table, got {props!r}")
        for prop, d in props.items():
            if prop not in KIND_PROPERTIES[kind]:
                raise InputError(f"side file: random_field.{kind}.{prop}: unknown property; "
                                 f"known {list(KIND_PROPERTIES[kind])}")
            specs[kind][prop] = _spec_from(f"random_field.{kind}.{prop}", d,
                                           specs[kind].get(prop))
    per: dict[str, dict[str, PropertySpec]] = {}
    for name, p in (side.get("panels") or {}).items():
        cov = p.get("cov") if isinstance(p, Mapping) else None
        if not cov:
            continue
        kind = p.get("kind")
        if not isinstance(cov, Mapping):
            raise InputError(f"side file: panels.{name}.cov must be a table, got {cov!r}")
        known = list(KIND_PROPERTIES.get(kind, ()))
        if kind == "laminate":  # a ply's own entry, or one for every ply
            known += list(panel_properties(kind, _plies(name, p), _ply_materials(name, p)))
        for prop, d in cov.items():
            if prop not in known:
                raise InputError(f"side file: panels.{name}.cov.{prop}: unknown property of "
                                 f"a {kind} panel; known {known}")
            per.setdefault(name, {})[prop] = _spec_from(
                f"panels.{name}.cov.{prop}", d, specs.get(kind, {}).get(base_property(prop)))
    return specs, per


@dataclass
class _Block:
    """Sampling data of one (panel, property)."""

    panel: str
    prop: str
    kind: str
    spec: PropertySpec
    n_el: int
    feat: slice  # into the feature vector
    res: slice  # into the residual vector
    basis: np.ndarray | None = None  # (n_el, n_terms) unit-variance-corrected KL / Chol
    n_named_kl: int = 0
    energy_kept: float = 1.0


@dataclass
class FieldSample:
    """One sample: features, residual and the factors per (panel, property).

    Parameters
    ----------
    features : ndarray, shape (n_features,)
        The named standard-normal features (module docstring), in the model's order.
    residual : ndarray, shape (n_residual,)
        The other standard-normal variables.
    factors : dict
        ``{(panel name, property): factors}``, the multiplicative factors on the
        nominal value, one per element of the panel (dimensionless).
    """

    features: np.ndarray
    residual: np.ndarray
    factors: dict[tuple[str, str], np.ndarray] = field(default_factory=dict)


class RandomFieldModel:
    """Panel-to-panel and element-to-element random fields over a set of panels.

    Parameters
    ----------
    panels : sequence of Panel
        The panels (see :func:`load_panels`).
    specs : mapping, optional
        ``{kind: {prop: PropertySpec}}``; defaults to :func:`default_specs`.
    panel_specs : mapping, optional
        Per-panel overrides ``{panel_name: {prop: PropertySpec}}``; an unknown panel
        name or property is an :class:`InputError`.
    method : {"kl", "cholesky"}
        Field sampling method (module docstring).
    energy : float
        KL energy (variance) fraction kept, in (0, 1].
    n_kl_features : int
        Leading KL coefficients per field exposed as named features (>= 0).
    distribution : {"lognormal", "normal"}
        Factor distribution (module docstring).
    length_unit_m : float
        Metres per deck length unit, used for the default radii.
    """

    def __init__(
        self,
        panels: Sequence[Panel],
        specs: Mapping[str, Mapping[str, PropertySpec]] | None = None,
        panel_specs: Mapping[str, Mapping[str, PropertySpec]] | None = None,
        method: Method = "kl",
        energy: float = 0.95,
        n_kl_features: int = 2,
        distribution: Distribution = "lognormal",
        length_unit_m: float = 1.0,
    ) -> None:
        if method not in ("kl", "cholesky"):
            raise InputError(f"method must be 'kl' or 'cholesky', got {method!r}")
        if distribution not in ("lognormal", "normal"):
            raise InputError(f"distribution must be 'lognormal' or 'normal', got {distribution!r}")
        if not (0.0 < energy <= 1.0):
            raise InputError(f"energy must be in (0, 1], got {energy!r}")
        if int(n_kl_features) != n_kl_features or n_kl_features < 0:
            raise InputError(f"n_kl_features must be an integer >= 0, got {n_kl_features!r}")
        if not panels:
            raise InputError("panels is empty")
        names = [p.name for p in panels]
        if len(set(names)) != len(names):
            raise InputError(f"duplicate panel names in {names}")
        self.panels = list(panels)
        self.method: Method = method
        self.energy = float(energy)
        self.n_kl_features = int(n_kl_features)
        self.distribution: Distribution = distribution
        base = {k: dict(v) for k, v in (specs or default_specs(length_unit_m)).items()}
        over = dict(panel_specs or {})
        unknown = sorted(set(over) - set(names))
        if unknown:
            raise InputError(f"unknown panel names {unknown} in panel_specs; known: {names}")
        self._blocks: list[_Block] = []
        self.feature_names: list[str] = []
        nf = nr = 0
        for p in self.panels:
            kind_specs = base.get(p.kind, {})
            pover = over.get(p.name, {})
            known = set(p.properties) | set(KIND_PROPERTIES[p.kind])
            bad = sorted(set(pover) - known)
            if bad:
                raise InputError(
                    f"panel {p.name!r} ({p.kind}): unknown properties {bad}; "
                    f"known: {list(p.properties)}"
                )
            for prop in p.properties:
                # a laminate ply: its own entry, else the panel's for every ply, else kind's
                bprop = base_property(prop)
                spec = pover.get(prop, pover.get(bprop, kind_specs.get(bprop)))
                if spec is None or (spec.panel_cov == 0 and spec.element_cov == 0):
                    continue
                blk, nf, nr = self._make_block(p, prop, spec, nf, nr)
                self._blocks.append(blk)
        self.n_features = nf
        self.n_residual = nr

    # ------------------------------------------------------------------ set-up
    def _make_block(self, p: Panel, prop: str, spec: PropertySpec, nf: int, nr: int
                    ) -> tuple[_Block, int, int]:
        n = p.elements.size
        f0, r0 = nf, nr
        names: list[str] = []
        basis = None
        n_named_kl = 0
        energy_kept = 1.0
        n_res = 0
        if spec.panel_cov > 0:
            names.append(f"{p.name}.{prop}.mean")
        if spec.element_cov > 0:
            if spec.named_elements:
                names += [f"{p.name}.{prop}.{int(e)}" for e in p.elements]
            elif spec.corr_radius is None or n == 1:
                n_res = n
            else:
                basis, energy_kept = self._basis(p.centroids, spec.corr_radius)
                if self.method == "kl":
                    n_named_kl = min(self.n_kl_features, basis.shape[1])
                    names += [f"{p.name}.{prop}.kl{k + 1}" for k in range(n_named_kl)]
                    n_res = basis.shape[1] - n_named_kl
                else:
                    n_res = basis.shape[1]
        self.feature_names += names
        blk = _Block(p.name, prop, p.kind, spec, n, slice(f0, f0 + len(names)),
                     slice(r0, r0 + n_res), basis, n_named_kl, energy_kept)
        return blk, f0 + len(names), r0 + n_res

    def _basis(self, xyz: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
        rho = np.exp(-cdist(xyz, xyz) / radius)
        n = rho.shape[0]
        if self.method == "cholesky":
            return scipy.linalg.cholesky(rho + 1e-10 * np.eye(n), lower=True), 1.0
        lam, phi = np.linalg.eigh(rho)
        lam, phi = lam[::-1].clip(0.0), phi[:, ::-1]
        # deterministic sign: largest-magnitude component of each eigenvector positive
        idx = np.argmax(np.abs(phi), axis=0)
        phi = phi * np.sign(phi[idx, np.arange(n)])
        cum = np.cumsum(lam) / lam.sum()
        m = int(np.searchsorted(cum, self.energy - 1e-12) + 1)
        m = max(min(m, n), min(self.n_kl_features, n))
        b = phi[:, :m] * np.sqrt(lam[:m])
        b /= np.sqrt(np.sum(b * b, axis=1))[:, None]  # variance correction to exactly 1
        return b, float(cum[m - 1])

    # ------------------------------------------------------------------ info
    def kl_summary(self) -> list[dict]:
        """Per field: panel, property, elements, KL terms kept and energy fraction."""
        return [
            {"panel": b.panel, "property": b.prop, "n_elements": b.n_el,
             "n_terms": 0 if b.basis is None else int(b.basis.shape[1]),
             "n_named": b.n_named_kl, "energy_kept": b.energy_kept}
            for b in self._blocks
        ]

    @property
    def fields(self) -> list[tuple[str, str]]:
        """(panel, property) pairs that scatter."""
        return [(b.panel, b.prop) for b in self._blocks]

    def panel(self, name: str) -> Panel:
        """Panel by name (:class:`InputError` listing the known names if absent)."""
        for p in self.panels:
            if p.name == name:
                return p
        raise InputError(f"unknown panel name {name!r}; known: {[p.name for p in self.panels]}")

    # ------------------------------------------------------------------ sampling
    def sample(self, rng: np.random.Generator) -> FieldSample:
        """Draw features then residual from ``rng`` and build the factors."""
        if not isinstance(rng, np.random.Generator):
            raise InputError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        z = rng.standard_normal(self.n_features)
        r = rng.standard_normal(self.n_residual)
        return FieldSample(z, r, self._factors(z, r))

    def field_from_features(
        self,
        features: np.ndarray | Mapping[str, float],
        rng: np.random.Generator | None = None,
    ) -> FieldSample:
        """Full field from named features and the run's generator.

        Parameters
        ----------
        features : array (n_features,) or mapping name -> value
            Standard-normal feature values (a mapping may give a subset; missing
            features are 0, their mean).
        rng : numpy.random.Generator, optional
            A generator in the same initial state as the one given to :meth:`sample`
            (e.g. rebuilt from the run seed): it draws and discards the feature block,
            then draws the residual. ``None``: residual = 0 (conditional mean field).
        """
        if isinstance(features, Mapping):
            z = np.zeros(self.n_features)
            index = {n: i for i, n in enumerate(self.feature_names)}
            bad = sorted(set(features) - set(index))
            if bad:
                raise InputError(f"unknown feature names {bad[:5]} (of {len(bad)})")
            for k, v in features.items():
                z[index[k]] = float(v)
        else:
            z = np.asarray(features, dtype=float).reshape(-1)
            if z.size != self.n_features:
                raise InputError(f"features has {z.size} values, expected {self.n_features}")
        if not np.all(np.isfinite(z)):
            raise InputError("features contain non-finite values")
        if rng is None:
            r = np.zeros(self.n_residual)
        else:
            rng.standard_normal(self.n_features)  # keep the stream aligned with sample()
            r = rng.standard_normal(self.n_residual)
        return FieldSample(z, r, self._factors(z, r))

    def _factors(self, z: np.ndarray, r: np.ndarray) -> dict[tuple[str, str], np.ndarray]:
        out: dict[tuple[str, str], np.ndarray] = {}
        for b in self._blocks:
            zf = z[b.feat]
            rr = r[b.res]
            sp = b.spec
            k = 0
            zp = 0.0
            if sp.panel_cov > 0:
                zp = float(zf[0])
                k = 1
            g = np.zeros(b.n_el)
            if sp.element_cov > 0:
                if sp.named_elements:
                    g = zf[k:k + b.n_el]
                elif b.basis is None:
                    g = rr
                else:
                    xi = np.concatenate([zf[k:k + b.n_named_kl], rr])
                    g = b.basis @ xi
            if self.distribution == "lognormal":
                s_p2 = np.log1p(sp.panel_cov**2)
                s_e2 = np.log1p(sp.element_cov**2)
                f = np.exp(np.sqrt(s_p2) * zp - 0.5 * s_p2 + np.sqrt(s_e2) * g - 0.5 * s_e2)
            else:
                f = (1.0 + sp.panel_cov * zp) * (1.0 + sp.element_cov * g)
                if np.any(f <= 0):
                    raise InputError(
                        f"normal factor <= 0 in panel {b.panel!r}, property {b.prop!r}: "
                        "COV too large for distribution='normal'; use 'lognormal'"
                    )
            out[(b.panel, b.prop)] = f
        return out


def exponential_correlation(xyz: np.ndarray, radius: float) -> np.ndarray:
    """[E11] correlation matrix ``exp(-|x_i - x_j| / R)`` over points ``xyz`` (n, 3).

    Parameters
    ----------
    xyz : ndarray, shape (n, 3)
        The points (deck length unit).
    radius : float
        The correlation radius ``R`` (deck length unit), > 0.

    Returns
    -------
    ndarray, shape (n, n)
        The correlation matrix (Euclidean distances).
    """
    if not np.isfinite(radius) or radius <= 0:
        raise InputError(f"corr_radius must be > 0, got {radius!r}")
    return np.exp(-cdist(np.asarray(xyz, float), np.asarray(xyz, float)) / radius)


def subset_panels(panels: Iterable[Panel], names: Iterable[str]) -> list[Panel]:
    """Panels with the given names, in that order (:class:`InputError` for unknown).

    Parameters
    ----------
    panels : iterable of Panel
        The panels to pick from.
    names : iterable of str
        The names wanted.

    Returns
    -------
    list of Panel
        One panel per name, in the order of ``names``.
    """
    by = {p.name: p for p in panels}
    out = []
    for n in names:
        if n not in by:
            raise InputError(f"unknown panel name {n!r}; known: {sorted(by)}")
        out.append(by[n])
    return out


__all__ = [
    "ISO_PLY_PROPERTIES",
    "PLY_MATERIALS",
    "PLY_PROPERTIES",
    "FieldSample",
    "Panel",
    "PropertySpec",
    "RandomFieldModel",
    "base_property",
    "default_specs",
    "exponential_correlation",
    "load_panels",
    "panel_properties",
    "specs_from_side",
    "subset_panels",
]
