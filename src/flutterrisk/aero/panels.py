"""Aerodynamic box meshes of trapezoidal lifting surfaces (NASTRAN CAERO1 panels).

All coordinates are in the *aerodynamic* frame: ``x`` points downstream (the
free stream flows along ``+x``), ``z`` is "up" for a horizontal surface. A
CAERO1 panel is given by its inboard leading-edge point ``p1``, inboard chord
``x12``, outboard leading-edge point ``p4`` and outboard chord ``x43``; the
chords are parallel to ``x``. It is divided into ``nspan`` strips and
``nchord`` boxes per strip (uniformly, or at the fractions of AEFACT lists,
NASTRAN's LSPAN/LCHORD). Boxes are numbered as NASTRAN numbers them: starting
at the panel's EID, chordwise first (leading edge to trailing edge), then
strip by strip from the inboard edge (1-4 side) outwards.

Box corners are ordered 1 (inboard leading edge), 2 (inboard trailing edge),
3 (outboard trailing edge), 4 (outboard leading edge). Each box carries a
doublet (bound-vortex) line on its 1/4-chord line and a collocation
(downwash) point at 3/4 of its mid-span chord; its normal is
``x`` cross the span direction, ``(0, -sin(gamma), cos(gamma))`` for dihedral
``gamma``, i.e. ``+z`` for a horizontal panel defined from left (1) to right (4).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from flutterrisk.errors import DeckError, InputError

__all__ = [
    "AeroMesh",
    "CAERO1Geometry",
    "aero_frame",
    "mesh_from_deck",
]


#: relative tolerance below which a length or an area counts as zero
_ZERO_TOL = 1e-9


def _divisions(n: int | None, fractions: Sequence[float] | None, what: str,
               caero_id: int) -> np.ndarray:
    """Station fractions 0..1 (``n + 1`` of them) along span or chord."""
    if fractions is not None:
        f = np.asarray(fractions, dtype=float).reshape(-1)
        if f.size < 2 or not np.all(np.isfinite(f)):
            raise DeckError(f"{what} division list must have >= 2 finite values, got {f!r}",
                            card="CAERO1", card_id=caero_id,
                            field="LSPAN" if what == "span" else "LCHORD")
        if abs(f[0]) > 1e-12 or abs(f[-1] - 1.0) > 1e-12 or np.any(np.diff(f) <= 0):
            raise DeckError(f"{what} divisions must increase strictly from 0.0 to 1.0, got "
                            f"{f.tolist()}", card="CAERO1", card_id=caero_id,
                            field="LSPAN" if what == "span" else "LCHORD")
        return f
    if n is None or int(n) != n or n < 1:
        raise DeckError(f"number of {what}wise boxes must be a positive integer, got {n!r}",
                        card="CAERO1", card_id=caero_id,
                        field="NSPAN" if what == "span" else "NCHORD")
    return np.linspace(0.0, 1.0, int(n) + 1)


@dataclass(frozen=True)
class CAERO1Geometry:
    """Planform of one CAERO1 panel in the aerodynamic frame.

    Parameters
    ----------
    caero_id : int
        EID of the CAERO1 card; the first box id.
    p1, p4 : (3,) array_like
        Inboard and outboard leading-edge points [deck length unit].
    x12, x43 : float
        Inboard and outboard chords along ``x`` (>= 0, not both zero).
    nspan, nchord : int, optional
        Uniform numbers of strips and of boxes per strip.
    span_fractions, chord_fractions : sequence of float, optional
        Division stations 0..1 (AEFACT of LSPAN/LCHORD); override ``nspan``/``nchord``.
    igroup : int
        Interference group (kept for reference; all groups interfere here).
    """

    caero_id: int
    p1: np.ndarray
    x12: float
    p4: np.ndarray
    x43: float
    nspan: int | None = None
    nchord: int | None = None
    span_fractions: Sequence[float] | None = None
    chord_fractions: Sequence[float] | None = None
    igroup: int = 1


@dataclass(frozen=True)
class AeroMesh:
    """Doublet-lattice box mesh (one or several panels).

    Attributes
    ----------
    corners : (n, 4, 3) ndarray
        Box corners 1, 2, 3, 4 [length].
    box_ids : (n,) ndarray of int
        NASTRAN box ids (CAERO1 EID + local index, chordwise first).
    panel_ids : (n,) ndarray of int
        CAERO1 id each box belongs to.
    """

    corners: np.ndarray
    box_ids: np.ndarray
    panel_ids: np.ndarray
    _derived: dict[str, np.ndarray] = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self) -> None:
        c = np.asarray(self.corners, dtype=float)
        if c.ndim != 3 or c.shape[1:] != (4, 3):
            raise InputError(f"corners must have shape (n, 4, 3), got {c.shape}")
        if c.shape[0] == 0:
            raise InputError("an aerodynamic mesh needs at least one box")
        if not np.all(np.isfinite(c)):
            raise InputError("corners contain non-finite coordinates")
        ids = np.asarray(self.box_ids, dtype=np.int64).reshape(-1)
        pids = np.asarray(self.panel_ids, dtype=np.int64).reshape(-1)
        if ids.shape != (c.shape[0],) or pids.shape != (c.shape[0],):
            raise InputError("box_ids and panel_ids must have one entry per box")
        if np.unique(ids).size != ids.size:
            dup = ids[np.argmax(np.bincount(np.searchsorted(np.unique(ids), ids)))]
            raise InputError(f"box id {int(dup)} appears twice: CAERO1 box ranges overlap")
        c.setflags(write=False)
        object.__setattr__(self, "corners", c)
        object.__setattr__(self, "box_ids", ids)
        object.__setattr__(self, "panel_ids", pids)
        self._compute()

    # ------------------------------------------------------------------ geometry
    def _compute(self) -> None:
        c = self.corners
        c1, c2, c3, c4 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        le_mid = 0.5 * (c1 + c4)
        te_mid = 0.5 * (c2 + c3)
        p1 = c1 + 0.25 * (c2 - c1)
        p3 = c4 + 0.25 * (c3 - c4)
        d = self._derived
        d["doublet_p1"] = p1
        d["doublet_p3"] = p3
        d["doublet_mid"] = 0.5 * (p1 + p3)
        d["collocation"] = le_mid + 0.75 * (te_mid - le_mid)
        d["chord"] = te_mid[:, 0] - le_mid[:, 0]
        dy = p3[:, 1] - p1[:, 1]
        dz = p3[:, 2] - p1[:, 2]
        width = np.hypot(dy, dz)
        d["semiwidth"] = 0.5 * width
        with np.errstate(divide="ignore", invalid="ignore"):
            d["dihedral"] = np.arctan2(dz, dy)
            d["tan_sweep"] = np.where(width > 0, (p3[:, 0] - p1[:, 0]) / width, 0.0)
        g = d["dihedral"]
        d["normal"] = np.stack([np.zeros_like(g), -np.sin(g), np.cos(g)], axis=1)
        # trapezoid area from the two diagonals
        cr = np.cross(c3 - c1, c4 - c2)
        d["area"] = 0.5 * np.linalg.norm(cr, axis=1)
        for v in d.values():
            v.setflags(write=False)

    @property
    def n_boxes(self) -> int:
        """Number of boxes."""
        return int(self.corners.shape[0])

    @property
    def doublet_p1(self) -> np.ndarray:
        """(n, 3) inboard end of each box's 1/4-chord doublet line."""
        return self._derived["doublet_p1"]

    @property
    def doublet_p3(self) -> np.ndarray:
        """(n, 3) outboard end of each box's 1/4-chord doublet line."""
        return self._derived["doublet_p3"]

    @property
    def doublet_mid(self) -> np.ndarray:
        """(n, 3) mid-point of the doublet line (the sending point)."""
        return self._derived["doublet_mid"]

    @property
    def collocation(self) -> np.ndarray:
        """(n, 3) downwash (receiving) points: 3/4 of the mid-span chord."""
        return self._derived["collocation"]

    @property
    def chord(self) -> np.ndarray:
        """(n,) box chord at mid-span [length]."""
        return self._derived["chord"]

    @property
    def semiwidth(self) -> np.ndarray:
        """(n,) half of the doublet line's length in the y-z plane [length]."""
        return self._derived["semiwidth"]

    @property
    def span(self) -> np.ndarray:
        """(n,) box width in the y-z plane [length]."""
        return 2.0 * self._derived["semiwidth"]

    @property
    def dihedral(self) -> np.ndarray:
        """(n,) dihedral angle of each box [rad]."""
        return self._derived["dihedral"]

    @property
    def tan_sweep(self) -> np.ndarray:
        """(n,) tangent of the 1/4-chord sweep angle of each box."""
        return self._derived["tan_sweep"]

    @property
    def normal(self) -> np.ndarray:
        """(n, 3) unit normals ``(0, -sin gamma, cos gamma)``."""
        return self._derived["normal"]

    @property
    def area(self) -> np.ndarray:
        """(n,) box areas [length^2]."""
        return self._derived["area"]

    def fingerprint(self) -> str:
        """SHA-256 of the geometry (corners and ids): the AIC cache key part."""
        h = hashlib.sha256()
        h.update(np.ascontiguousarray(np.round(self.corners, 12)).tobytes())
        h.update(np.ascontiguousarray(self.box_ids).tobytes())
        return h.hexdigest()

    def box_index(self, box_ids: Sequence[int] | np.ndarray) -> np.ndarray:
        """0-based row of each given box id; InputError naming an unknown id."""
        ids = np.asarray(box_ids, dtype=np.int64).reshape(-1)
        order = np.argsort(self.box_ids)
        pos = np.searchsorted(self.box_ids, ids, sorter=order)
        pos = np.clip(pos, 0, self.n_boxes - 1)
        idx = order[pos]
        bad = self.box_ids[idx] != ids
        if np.any(bad):
            raise InputError(f"aerodynamic box id {int(ids[np.argmax(bad)])} does not exist")
        return idx

    def mirrored_xz(self) -> AeroMesh:
        """Image mesh in the plane ``y = 0`` (corner order kept left-to-right).

        The image box of ``1, 2, 3, 4`` is ``4', 3', 2', 1'`` (primes: ``y -> -y``),
        so that its doublet line again runs from its left (1) to its right (4) end
        and its normal is the mirror image of the original normal.
        """
        c = self.corners.copy()
        c[:, :, 1] *= -1.0
        img = c[:, [3, 2, 1, 0], :]
        return AeroMesh(img, self.box_ids, self.panel_ids)

    @classmethod
    def combine(cls, meshes: Sequence[AeroMesh]) -> AeroMesh:
        """One mesh from several (e.g. wing + tail); box ids must not collide."""
        if len(meshes) == 0:
            raise InputError("no aerodynamic panels to combine")
        return cls(
            np.concatenate([m.corners for m in meshes], axis=0),
            np.concatenate([m.box_ids for m in meshes]),
            np.concatenate([m.panel_ids for m in meshes]),
        )

    @classmethod
    def from_caero1(cls, panels: CAERO1Geometry | Sequence[CAERO1Geometry]) -> AeroMesh:
        """Mesh of one or several CAERO1 panels.

        Raises
        ------
        DeckError
            For a zero-span or zero-chord (zero-area) panel, naming the CAERO1 id.
        """
        if isinstance(panels, CAERO1Geometry):
            panels = [panels]
        meshes = [_caero1_mesh(p) for p in panels]
        return cls.combine(meshes)


def _caero1_mesh(p: CAERO1Geometry) -> AeroMesh:
    cid = int(p.caero_id)
    p1 = np.asarray(p.p1, dtype=float).reshape(-1)
    p4 = np.asarray(p.p4, dtype=float).reshape(-1)
    if p1.shape != (3,) or p4.shape != (3,) or not (np.all(np.isfinite(p1))
                                                    and np.all(np.isfinite(p4))):
        raise DeckError("corner points must be 3 finite coordinates", card="CAERO1",
                        card_id=cid, field="X1-Z4")
    x12, x43 = float(p.x12), float(p.x43)
    if not (np.isfinite(x12) and np.isfinite(x43)) or x12 < 0 or x43 < 0:
        raise DeckError(f"chords must be finite and >= 0, got X12={x12}, X43={x43}",
                        card="CAERO1", card_id=cid, field="X12/X43")
    width = float(np.hypot(p4[1] - p1[1], p4[2] - p1[2]))
    scale = max(abs(x12), abs(x43), width, 1.0)
    if width <= _ZERO_TOL * scale:
        raise DeckError(f"zero span: points 1 and 4 have the same y and z ({p1.tolist()}, "
                        f"{p4.tolist()}), the panel has no area", card="CAERO1", card_id=cid,
                        field="Y4/Z4")
    if max(x12, x43) <= _ZERO_TOL * scale:
        raise DeckError("zero chord at both edges (X12 = X43 = 0): the panel has no area",
                        card="CAERO1", card_id=cid, field="X12/X43")
    fs = _divisions(p.nspan, p.span_fractions, "span", cid)
    fc = _divisions(p.nchord, p.chord_fractions, "chord", cid)
    ns, nc = fs.size - 1, fc.size - 1
    p2 = p1 + np.array([x12, 0.0, 0.0])
    p3 = p4 + np.array([x43, 0.0, 0.0])
    # leading and trailing edge points at each span station
    le = p1[None, :] + fs[:, None] * (p4 - p1)[None, :]
    te = p2[None, :] + fs[:, None] * (p3 - p2)[None, :]
    # grid[i_span, j_chord]
    grid = le[:, None, :] + fc[None, :, None] * (te - le)[:, None, :]
    corners = np.empty((ns * nc, 4, 3))
    m = 0
    for i in range(ns):
        for j in range(nc):
            corners[m, 0] = grid[i, j]
            corners[m, 1] = grid[i, j + 1]
            corners[m, 2] = grid[i + 1, j + 1]
            corners[m, 3] = grid[i + 1, j]
            m += 1
    mesh = AeroMesh(corners, cid + np.arange(ns * nc), np.full(ns * nc, cid))
    if np.any(mesh.area <= _ZERO_TOL * scale**2) or np.any(mesh.chord <= _ZERO_TOL * scale):
        bad = int(mesh.box_ids[np.argmin(np.minimum(mesh.area, mesh.chord))])
        raise DeckError(f"box {bad} has zero area or zero mid-span chord (degenerate "
                        f"planform)", card="CAERO1", card_id=cid)
    return mesh


def aero_frame(deck: object) -> tuple[int, np.ndarray, np.ndarray]:
    """``(acsid, origin, axes)`` of a deck's aerodynamic coordinate system.

    ``axes`` rows are the aero x, y, z unit vectors in basic; a basic point ``p``
    has aero coordinates ``(p - origin) @ axes.T``. AEROS's ACSID wins over AERO's
    (SOL 144/146 vs 145 decks normally have one of them); no card: basic.

    Parameters
    ----------
    deck : NastranDeck
        The deck.

    Returns
    -------
    acsid : int
        The aerodynamic coordinate system's id (0: basic).
    origin : (3,) ndarray
        Its origin in basic.
    axes : (3, 3) ndarray
        Its unit vectors (rows) in basic.
    """
    ref = getattr(deck, "aeros", None) or getattr(deck, "aero", None)
    acsid = int(getattr(ref, "acsid", 0) or 0)
    coords = getattr(deck, "coords", {})
    if acsid == 0:
        return 0, np.zeros(3), np.eye(3)
    if acsid not in coords:
        raise DeckError(f"aerodynamic coordinate system {acsid} is not defined",
                        card="AERO", field="ACSID")
    c = coords[acsid]
    if getattr(c, "kind", "R") != "R":
        raise DeckError(f"aerodynamic coordinate system {acsid} must be rectangular",
                        card="AERO", field="ACSID")
    return acsid, np.asarray(c.origin, dtype=float), np.asarray(c.axes, dtype=float)


def mesh_from_deck(deck: object) -> AeroMesh:
    """Box mesh of every CAERO1 of a :class:`~flutterrisk.io.nastran.NastranDeck`.

    Corners are taken from the reader (basic system) and expressed in the
    aerodynamic frame (AERO/AEROS ACSID); chords run along the aero ``x`` axis.
    LSPAN/LCHORD AEFACT division points are honoured.

    Parameters
    ----------
    deck : NastranDeck
        The deck.

    Returns
    -------
    AeroMesh
        The boxes, in the aerodynamic frame.

    Raises
    ------
    DeckError
        No CAERO1 card, a missing AEFACT, or a degenerate panel (naming the CAERO1).
    """
    caeros = getattr(deck, "caero1", {})
    if not caeros:
        raise DeckError("the deck has no CAERO1 panel: nothing to compute aerodynamics on",
                        card="CAERO1")
    _, origin, axes = aero_frame(deck)
    aefacts = getattr(deck, "aefacts", {})
    geos = []
    for eid in sorted(caeros):
        c = caeros[eid]
        fr: dict[str, list[float] | None] = {"span": None, "chord": None}
        for key, lid in (("span", c.lspan), ("chord", c.lchord)):
            if lid:
                if lid not in aefacts:
                    raise DeckError(f"AEFACT {lid} (division points) is not defined",
                                    card="CAERO1", card_id=eid,
                                    field="LSPAN" if key == "span" else "LCHORD")
                fr[key] = list(np.asarray(aefacts[lid].factors, dtype=float))
        p1 = (np.asarray(c.p1, dtype=float) - origin) @ axes.T
        p4 = (np.asarray(c.p4, dtype=float) - origin) @ axes.T
        p2 = (np.asarray(c.p2, dtype=float) - origin) @ axes.T
        p3 = (np.asarray(c.p3, dtype=float) - origin) @ axes.T
        # chords along the aero x axis (NASTRAN); the reader's P2/P3 give their length
        x12 = float(p2[0] - p1[0]) if c.x12 > 0 else 0.0
        x43 = float(p3[0] - p4[0]) if c.x43 > 0 else 0.0
        if x12 < 0 or x43 < 0:
            raise DeckError("chords point upstream in the aerodynamic frame (the CP x "
                            "axis opposes the ACSID x axis)", card="CAERO1", card_id=eid,
                            field="X12/X43")
        geos.append(CAERO1Geometry(eid, p1, x12, p4, x43,
                                   nspan=c.nspan or None, nchord=c.nchord or None,
                                   span_fractions=fr["span"], chord_fractions=fr["chord"],
                                   igroup=c.igid))
    return AeroMesh.from_caero1(geos)
