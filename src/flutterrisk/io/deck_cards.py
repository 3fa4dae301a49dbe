"""Plain dataclasses of the NASTRAN bulk-data and case-control cards flutterrisk uses.

:func:`flutterrisk.io.nastran.read_deck` turns a deck into these objects; nothing
downstream depends on pyNastran. Field names follow the MSC Nastran Quick Reference
Guide; ``None`` means a blank field with no default. Units are the deck's.

Geometry is resolved at read time: every :class:`Grid` carries its position in the
basic system (``xyz``) besides its input fields, and :class:`Caero1` carries its four
corner points in the basic system (``p1``..``p4``). Coordinate systems
(:class:`Coord`) expose ``to_basic`` for positions and ``axes_at`` for the
(position-dependent, for cylindrical/spherical systems) displacement directions.

The material and shell property cards (``Mat1``, ``Mat2``, ``Mat8``, ``PShell``,
``PShear``) are those of :mod:`flutterrisk.io.material_cards`, re-exported here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from flutterrisk.io.material_cards import Mat1, Mat2, Mat8, Material, PShear, PShell

__all__ = [
    "Aefact",
    "Aelist",
    "Aero",
    "Aeros",
    "Caero1",
    "Cbar",
    "Cbeam",
    "Cbush",
    "Celas1",
    "Celas2",
    "Cmass1",
    "Cmass2",
    "Conm1",
    "Conm2",
    "Conrod",
    "Coord",
    "Cquad4",
    "Crod",
    "Cshear",
    "Ctria3",
    "Dmig",
    "Eigr",
    "Eigrl",
    "ElementCard",
    "Flfact",
    "Flutter",
    "Grid",
    "MassCard",
    "Mat1",
    "Mat2",
    "Mat8",
    "Material",
    "Mkaero",
    "Mpc",
    "Nsm",
    "PComp",
    "PShear",
    "PShell",
    "Paero1",
    "Param",
    "Pbar",
    "Pbeam",
    "Pbush",
    "Pelas",
    "Pmass",
    "Prod",
    "Property",
    "Rbar",
    "Rbe1",
    "Rbe2",
    "Rbe3",
    "Set1",
    "Set2",
    "Spline1",
    "Spline2",
    "Spline4",
    "Spline5",
    "Subcase",
    "Tabdmp1",
    "components",
]


def components(value: object) -> tuple[int, ...]:
    """Component digits of a NASTRAN DOF field (``"1246"`` or ``1246`` -> (1, 2, 4, 6)).

    ``0``/blank gives ``()`` (a scalar point's component is reported as ``(0,)`` by
    callers that need it).

    Parameters
    ----------
    value : str, int or None
        The field as read.

    Returns
    -------
    tuple of int
        The distinct component digits 1-6 in it, sorted (zeros and non-digits ignored).
    """
    if value is None:
        return ()
    s = str(value).strip()
    if s in ("", "0"):
        return ()
    return tuple(sorted({int(ch) for ch in s if ch.isdigit() and ch != "0"}))


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class Coord:
    """A coordinate system (CORD1R/C/S, CORD2R/C/S), resolved to the basic system.

    Parameters
    ----------
    cid : int
        Coordinate system id (0 is the basic system).
    kind : {"R", "C", "S"}
        Rectangular, cylindrical (r, theta [deg], z) or spherical
        (r, theta [deg], phi [deg]).
    origin : (3,) ndarray
        Origin in the basic system.
    axes : (3, 3) ndarray
        Rows are the unit vectors of the local x, y, z axes in the basic system.
    card : str
        The card that defined it (``"CORD2R"``, ...).
    """

    cid: int
    kind: str
    origin: np.ndarray
    axes: np.ndarray
    card: str = "CORD2R"

    def to_basic(self, xyz_local: np.ndarray) -> np.ndarray:
        """Position(s) ``(..., 3)`` given in this system -> basic coordinates."""
        p = np.asarray(xyz_local, dtype=float)
        if self.kind == "C":
            r, th, z = p[..., 0], np.radians(p[..., 1]), p[..., 2]
            p = np.stack([r * np.cos(th), r * np.sin(th), z], axis=-1)
        elif self.kind == "S":
            r, th, ph = p[..., 0], np.radians(p[..., 1]), np.radians(p[..., 2])
            p = np.stack(
                [r * np.sin(th) * np.cos(ph), r * np.sin(th) * np.sin(ph), r * np.cos(th)],
                axis=-1,
            )
        return self.origin + p @ self.axes

    def axes_at(self, xyz_basic: np.ndarray) -> np.ndarray:
        """(3, 3) rows = unit displacement directions (basic) of this system at a point.

        For a rectangular system these are its axes; for cylindrical ones
        (e_r, e_theta, e_z) and for spherical ones (e_r, e_theta, e_phi) at the point.
        On the axis of a cylindrical/spherical system the angle is taken as 0.
        """
        if self.kind == "R":
            return self.axes
        d = (np.asarray(xyz_basic, dtype=float) - self.origin) @ self.axes.T  # local xyz
        if self.kind == "C":
            th = np.arctan2(d[1], d[0]) if np.hypot(d[0], d[1]) > 0 else 0.0
            loc = np.array(
                [[np.cos(th), np.sin(th), 0.0], [-np.sin(th), np.cos(th), 0.0], [0.0, 0.0, 1.0]]
            )
        else:
            rxy = np.hypot(d[0], d[1])
            ph = np.arctan2(d[1], d[0]) if rxy > 0 else 0.0
            th = np.arctan2(rxy, d[2]) if np.linalg.norm(d) > 0 else 0.0
            loc = np.array(
                [
                    [np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)],
                    [np.cos(th) * np.cos(ph), np.cos(th) * np.sin(ph), -np.sin(th)],
                    [-np.sin(ph), np.cos(ph), 0.0],
                ]
            )
        return loc @ self.axes


@dataclass(frozen=True)
class Grid:
    """GRID point: input position ``xyz_input`` in ``cp``, resolved ``xyz`` (basic).

    ``cd`` is the displacement coordinate system, ``ps`` the permanent single-point
    constraint components.

    Attributes
    ----------
    nid : int
        Grid ID.
    cp : int
        Coordinate system CP of the input position.
    xyz_input : ndarray, shape (3,)
        The input position X1, X2, X3, in ``cp`` [deck length].
    cd : int
        Displacement coordinate system CD.
    ps : tuple of int
        Permanent single-point constraint components PS.
    xyz : ndarray, shape (3,)
        The position in the basic system [deck length].
    """

    nid: int
    cp: int
    xyz_input: np.ndarray
    cd: int
    ps: tuple[int, ...]
    xyz: np.ndarray


# --------------------------------------------------------------------------- elements


@dataclass(frozen=True)
class Cbar:
    """CBAR (also used for CBEAM geometry): orientation ``x`` (in CD of GA unless
    ``offt[0]`` is ``"B"``) or ``g0``; pin flags; offsets ``wa``/``wb`` per ``offt``.

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        Property ID.
    ga, gb : int
        End grids.
    x : ndarray, shape (3,), or None
        Orientation vector X1, X2, X3 (None when ``g0`` is given).
    g0 : int or None
        Orientation grid G0, instead of ``x``.
    offt : str
        OFFT: the systems of the orientation vector and the offsets (``"GGG"`` default).
    pa, pb : tuple of int
        Pin flags at ends A and B (released components).
    wa, wb : ndarray, shape (3,)
        Offset vectors at ends A and B [deck length].
    """

    eid: int
    pid: int
    ga: int
    gb: int
    x: np.ndarray | None
    g0: int | None
    offt: str = "GGG"
    pa: tuple[int, ...] = ()
    pb: tuple[int, ...] = ()
    wa: np.ndarray = field(default_factory=lambda: np.zeros(3))
    wb: np.ndarray = field(default_factory=lambda: np.zeros(3))


@dataclass(frozen=True)
class Cbeam(Cbar):
    """CBEAM: same geometry fields as CBAR (warping/SA/SB scalar points not used).

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        Property ID.
    ga, gb : int
        End grids.
    x : ndarray, shape (3,), or None
        Orientation vector X1, X2, X3 (None when ``g0`` is given).
    g0 : int or None
        Orientation grid G0, instead of ``x``.
    offt : str
        OFFT: the systems of the orientation vector and the offsets (``"GGG"`` default).
    pa, pb : tuple of int
        Pin flags at ends A and B (released components).
    wa, wb : ndarray, shape (3,)
        Offset vectors at ends A and B [deck length].
    """


@dataclass(frozen=True)
class Crod:
    """CROD: rod between ``n1`` and ``n2`` with PROD ``pid``.

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        PROD property ID.
    n1, n2 : int
        End grids.
    """

    eid: int
    pid: int
    n1: int
    n2: int


@dataclass(frozen=True)
class Conrod:
    """CONROD: rod with its own MID, A, J, C, NSM.

    Attributes
    ----------
    eid : int
        Element ID.
    n1, n2 : int
        End grids.
    mid : int
        Material ID.
    a : float
        Cross-section area [deck length^2].
    j : float
        Torsional constant [deck length^4].
    c : float
        Torsional stress recovery coefficient C.
    nsm : float
        Non-structural mass per length [deck mass / deck length].
    """

    eid: int
    n1: int
    n2: int
    mid: int
    a: float
    j: float = 0.0
    c: float = 0.0
    nsm: float = 0.0


@dataclass(frozen=True)
class Celas1:
    """CELAS1: scalar spring with PELAS ``pid`` between (g1, c1) and (g2, c2).

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        PELAS property ID.
    g1, g2 : int or None
        The grid or scalar points connected (None: grounded).
    c1, c2 : int
        Their components (0 for a scalar point).
    """

    eid: int
    pid: int
    g1: int | None
    c1: int
    g2: int | None
    c2: int


@dataclass(frozen=True)
class Celas2:
    """CELAS2: scalar spring of stiffness ``k`` between (g1, c1) and (g2, c2).

    Attributes
    ----------
    eid : int
        Element ID.
    k : float
        Stiffness K.
    g1, g2 : int or None
        The grid or scalar points connected (None: grounded).
    c1, c2 : int
        Their components (0 for a scalar point).
    ge : float
        Structural damping coefficient GE.
    """

    eid: int
    k: float
    g1: int | None
    c1: int
    g2: int | None
    c2: int
    ge: float = 0.0


@dataclass(frozen=True)
class Cbush:
    """CBUSH: generalised spring. Element axes from ``cid`` (>= 0) or GA->GB with
    orientation ``x``/``g0``; spring located at fraction ``s`` of GA->GB.

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        PBUSH property ID.
    ga : int
        End grid A.
    gb : int or None
        End grid B (None: grounded).
    x : ndarray, shape (3,), or None
        Orientation vector X1, X2, X3.
    g0 : int or None
        Orientation grid G0, instead of ``x``.
    cid : int or None
        Element coordinate system CID (>= 0 overrides ``x``/``g0``).
    s : float
        Location of the spring as a fraction of GA->GB.
    """

    eid: int
    pid: int
    ga: int
    gb: int | None
    x: np.ndarray | None
    g0: int | None
    cid: int | None
    s: float = 0.5


@dataclass(frozen=True)
class Cmass1:
    """CMASS1: scalar mass with PMASS ``pid``.

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        PMASS property ID.
    g1, g2 : int or None
        The grid or scalar points connected (None: grounded).
    c1, c2 : int
        Their components (0 for a scalar point).
    """

    eid: int
    pid: int
    g1: int | None
    c1: int
    g2: int | None
    c2: int


@dataclass(frozen=True)
class Cmass2:
    """CMASS2: scalar mass ``mass`` between (g1, c1) and (g2, c2).

    Attributes
    ----------
    eid : int
        Element ID.
    mass : float
        Scalar mass [deck mass].
    g1, g2 : int or None
        The grid or scalar points connected (None: grounded).
    c1, c2 : int
        Their components (0 for a scalar point).
    """

    eid: int
    mass: float
    g1: int | None
    c1: int
    g2: int | None
    c2: int


@dataclass(frozen=True)
class Conm2:
    """CONM2: concentrated mass at ``nid``; offset ``x`` and inertia ``i`` =
    (I11, I21, I22, I31, I32, I33) in ``cid`` (``cid=-1``: ``x`` is the basic position
    of the c.g. and ``i`` is in basic).

    Attributes
    ----------
    eid : int
        Element ID.
    nid : int
        The grid the mass is attached to.
    cid : int
        Coordinate system CID of ``x`` and ``i`` (-1: basic, ``x`` the c.g. position).
    mass : float
        Mass [deck mass].
    x : ndarray, shape (3,)
        Offset of the c.g. from the grid (or its basic position) [deck length].
    i : ndarray, shape (6,)
        Inertias I11, I21, I22, I31, I32, I33 [deck mass deck length^2].
    """

    eid: int
    nid: int
    cid: int
    mass: float
    x: np.ndarray
    i: np.ndarray


@dataclass(frozen=True)
class Conm1:
    """CONM1: 6x6 symmetric mass matrix ``m`` at grid ``nid`` in system ``cid``.

    Attributes
    ----------
    eid : int
        Element ID.
    nid : int
        The grid.
    cid : int
        Coordinate system of ``m`` (0: basic).
    m : (6, 6) ndarray
        The symmetric mass matrix [deck mass and mass-length^2 units].
    """

    eid: int
    nid: int
    cid: int
    m: np.ndarray


@dataclass(frozen=True)
class Cquad4:
    """CQUAD4: four grids, PSHELL ``pid``, ``theta`` [deg] or ``mcid``, ``zoffs``,
    corner thicknesses ``t`` (None = PSHELL T; ``tflag=1`` means factors of T).

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        Property ID (PSHELL or PCOMP).
    nids : tuple of int
        The corner grids, in order.
    theta : float
        Material orientation angle THETA [deg] (0 when ``mcid`` is given).
    mcid : int or None
        Material coordinate system MCID, instead of ``theta``.
    zoffs : float
        Offset of the element reference plane from the grids [deck length].
    tflag : int
        TFLAG: 0, the corner thicknesses are values; 1, factors of the PSHELL T.
    t : tuple of float or None
        Corner thicknesses T1.. [deck length] (None: the PSHELL T).
    """

    eid: int
    pid: int
    nids: tuple[int, int, int, int]
    theta: float = 0.0
    mcid: int | None = None
    zoffs: float = 0.0
    tflag: int = 0
    t: tuple[float | None, ...] = (None, None, None, None)


@dataclass(frozen=True)
class Ctria3:
    """CTRIA3: three grids, otherwise as :class:`Cquad4`.

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        Property ID (PSHELL or PCOMP).
    nids : tuple of int
        The corner grids, in order.
    theta : float
        Material orientation angle THETA [deg] (0 when ``mcid`` is given).
    mcid : int or None
        Material coordinate system MCID, instead of ``theta``.
    zoffs : float
        Offset of the element reference plane from the grids [deck length].
    tflag : int
        TFLAG: 0, the corner thicknesses are values; 1, factors of the PSHELL T.
    t : tuple of float or None
        Corner thicknesses T1.. [deck length] (None: the PSHELL T).
    """

    eid: int
    pid: int
    nids: tuple[int, int, int]
    theta: float = 0.0
    mcid: int | None = None
    zoffs: float = 0.0
    tflag: int = 0
    t: tuple[float | None, ...] = (None, None, None)


@dataclass(frozen=True)
class Cshear:
    """CSHEAR: four-grid shear panel with PSHEAR ``pid``.

    Attributes
    ----------
    eid : int
        Element ID.
    pid : int
        PSHEAR property ID.
    nids : tuple of int
        The four corner grids, in order.
    """

    eid: int
    pid: int
    nids: tuple[int, int, int, int]


# --------------------------------------------------------------------------- properties


@dataclass(frozen=True)
class Pbar:
    """PBAR (and PBARL after section evaluation): A, I1, I2, I12, J, NSM and shear
    factors K1, K2 (``None``: no transverse shear flexibility).

    Attributes
    ----------
    pid : int
        Property ID.
    mid : int
        Material ID.
    a : float
        Cross-section area [deck length^2].
    i1, i2, i12 : float
        Area moments of inertia [deck length^4].
    j : float
        Torsional constant [deck length^4].
    nsm : float
        Non-structural mass per length [deck mass / deck length].
    k1, k2 : float or None
        Shear area factors (None: no transverse shear flexibility).
    card : str
        The card it came from (``"PBAR"``, ``"PBARL"``, ...).
    """

    pid: int
    mid: int
    a: float
    i1: float = 0.0
    i2: float = 0.0
    i12: float = 0.0
    j: float = 0.0
    nsm: float = 0.0
    k1: float | None = None
    k2: float | None = None
    card: str = "PBAR"


@dataclass(frozen=True)
class Pbeam(Pbar):
    """PBEAM: section at end A (``a`` ...) and end B (``*_b``); used as a uniform
    beam with the mean of the two ends. ``k1``/``k2`` default 1.0 as in NASTRAN.

    Attributes
    ----------
    pid : int
        Property ID.
    mid : int
        Material ID.
    a : float
        Cross-section area [deck length^2].
    i1, i2, i12 : float
        Area moments of inertia [deck length^4].
    j : float
        Torsional constant [deck length^4].
    nsm : float
        Non-structural mass per length [deck mass / deck length].
    k1, k2 : float or None
        Shear area factors (None: no transverse shear flexibility).
    card : str
        The card it came from (``"PBAR"``, ``"PBARL"``, ...).
    a_b, i1_b, i2_b, i12_b, j_b, nsm_b : float
        The same section properties at end B.
    """

    a_b: float = 0.0
    i1_b: float = 0.0
    i2_b: float = 0.0
    i12_b: float = 0.0
    j_b: float = 0.0
    nsm_b: float = 0.0


@dataclass(frozen=True)
class Prod:
    """PROD: MID, A, J, C, NSM.

    Attributes
    ----------
    pid : int
        Property ID.
    mid : int
        Material ID.
    a : float
        Cross-section area [deck length^2].
    j : float
        Torsional constant [deck length^4].
    c : float
        Torsional stress recovery coefficient C.
    nsm : float
        Non-structural mass per length [deck mass / deck length].
    """

    pid: int
    mid: int
    a: float
    j: float = 0.0
    c: float = 0.0
    nsm: float = 0.0


@dataclass(frozen=True)
class Pelas:
    """PELAS: K, GE.

    Attributes
    ----------
    pid : int
        Property ID.
    k : float
        Stiffness K.
    ge : float
        Structural damping coefficient GE.
    """

    pid: int
    k: float
    ge: float = 0.0


@dataclass(frozen=True)
class Pmass:
    """PMASS: scalar mass value.

    Attributes
    ----------
    pid : int
        Property ID.
    mass : float
        Scalar mass [deck mass].
    """

    pid: int
    mass: float


@dataclass(frozen=True)
class Pbush:
    """PBUSH: stiffness K1..K6 (element axes), damping B1..B6, GE1.

    Attributes
    ----------
    pid : int
        Property ID.
    k : ndarray, shape (6,)
        Stiffnesses K1..K6 in the element axes (deck force per length, or moment per
        radian).
    b : ndarray, shape (6,)
        Viscous damping B1..B6.
    ge : float
        Structural damping coefficient GE1.
    """

    pid: int
    k: np.ndarray  # (6,)
    b: np.ndarray  # (6,)
    ge: float = 0.0


@dataclass(frozen=True)
class PComp:
    """PCOMP laminate: plies ``(mid, t, theta [deg])`` bottom to top (SYM already
    expanded), Z0 (reference plane to bottom surface), NSM, LAM.

    Attributes
    ----------
    pid : int
        Property ID.
    plies : tuple of (int, float, float)
        ``(mid, t, theta)`` per ply, bottom to top: material ID, thickness [deck
        length], fibre angle [deg].
    z0 : float
        Distance from the reference plane to the bottom surface [deck length].
    nsm : float
        Non-structural mass per area [deck mass/length^2].
    lam : str
        The LAM field as read (``""`` when blank; SYM plies are already expanded).
    """

    pid: int
    plies: tuple[tuple[int, float, float], ...]
    z0: float
    nsm: float = 0.0
    lam: str = ""

    @property
    def thickness(self) -> float:
        """Total laminate thickness."""
        return float(sum(t for _, t, _ in self.plies))


Property = Pbar | Pbeam | Prod | Pelas | Pmass | Pbush | PShell | PShear | PComp
#: mass element cards (``NastranDeck.masses``)
MassCard = Conm2 | Conm1 | Cmass1 | Cmass2
#: structural element cards (``NastranDeck.elements``)
ElementCard = Cbar | Cbeam | Crod | Conrod | Celas1 | Celas2 | Cbush | Cquad4 | Ctria3 | Cshear


# --------------------------------------------------------------------------- constraints


@dataclass(frozen=True)
class Rbe2:
    """RBE2: independent ``gn``, dependent components ``cm`` at grids ``gm``.

    Attributes
    ----------
    eid : int
        Element ID.
    gn : int
        The independent grid.
    cm : tuple of int
        The dependent components.
    gm : tuple of int
        The dependent grids.
    """

    eid: int
    gn: int
    cm: tuple[int, ...]
    gm: tuple[int, ...]


@dataclass(frozen=True)
class Rbar:
    """RBAR: rigid bar GA-GB; independent ``cna``/``cnb``, dependent ``cma``/``cmb``.

    Attributes
    ----------
    eid : int
        Element ID.
    ga, gb : int
        End grids.
    cna, cnb : tuple of int
        Independent components at GA and GB.
    cma, cmb : tuple of int
        Dependent components at GA and GB.
    """

    eid: int
    ga: int
    gb: int
    cna: tuple[int, ...]
    cnb: tuple[int, ...]
    cma: tuple[int, ...]
    cmb: tuple[int, ...]


@dataclass(frozen=True)
class Rbe1:
    """RBE1: rigid body; independent ``(grid, components)`` pairs (six DOFs in all)
    and dependent ``(grid, components)`` pairs (UM).

    Attributes
    ----------
    eid : int
        Element ID.
    independent : tuple of (int, tuple of int)
        ``(grid, components)`` of the independent DOFs (six in all).
    dependent : tuple of (int, tuple of int)
        ``(grid, components)`` of the dependent DOFs (UM).
    """

    eid: int
    independent: tuple[tuple[int, tuple[int, ...]], ...]
    dependent: tuple[tuple[int, tuple[int, ...]], ...]


@dataclass(frozen=True)
class Rbe3:
    """RBE3: reference grid ``refgrid`` (components ``refc`` dependent) as the weighted
    average of ``groups`` = ((weight, components, grids), ...); ``um`` optional
    ((grid, components), ...) moving the dependent set (not supported when given).

    Attributes
    ----------
    eid : int
        Element ID.
    refgrid : int
        The reference (dependent) grid.
    refc : tuple of int
        Its dependent components.
    groups : tuple
        ``((weight, components, grids), ...)``: the weighted independent grids.
    um : tuple
        ``((grid, components), ...)`` moving the dependent set (not supported when
        given).
    """

    eid: int
    refgrid: int
    refc: tuple[int, ...]
    groups: tuple[tuple[float, tuple[int, ...], tuple[int, ...]], ...]
    um: tuple[tuple[int, tuple[int, ...]], ...] = ()


@dataclass(frozen=True)
class Mpc:
    """MPC equation sum_i a_i u(g_i, c_i) = 0; the first term is dependent.

    Attributes
    ----------
    sid : int
        MPC set ID.
    terms : tuple
        ``((grid, component, coefficient), ...)``; the first term is dependent (its
        coefficient is non-zero).
    """

    sid: int
    terms: tuple[tuple[int, int, float], ...]


# --------------------------------------------------------------------------- methods


@dataclass(frozen=True)
class Eigrl:
    """EIGRL: Lanczos; frequency range V1..V2 [Hz], ND roots, NORM (MASS/MAX).

    Attributes
    ----------
    sid : int
        Set ID.
    v1, v2 : float or None
        Frequency range [Hz].
    nd : int or None
        Number of roots wanted.
    norm : str
        Eigenvector normalisation (``MASS`` or ``MAX``).
    """

    sid: int
    v1: float | None = None
    v2: float | None = None
    nd: int | None = None
    norm: str = "MASS"


@dataclass(frozen=True)
class Eigr:
    """EIGR: METHOD, F1..F2 [Hz], NE, ND, NORM (MASS/MAX/POINT), G, C.

    Attributes
    ----------
    sid : int
        Set ID.
    method : str
        Eigenvalue method METHOD.
    f1, f2 : float or None
        Frequency range [Hz].
    ne : int or None
        Estimated number of roots NE.
    nd : int or None
        Number of roots wanted.
    norm : str
        Eigenvector normalisation (``MASS``, ``MAX`` or ``POINT``).
    g, c : int or None
        Grid and component of ``POINT`` normalisation.
    """

    sid: int
    method: str = "LAN"
    f1: float | None = None
    f2: float | None = None
    ne: int | None = None
    nd: int | None = None
    norm: str = "MASS"
    g: int | None = None
    c: int | None = None


# --------------------------------------------------------------------------- aero


@dataclass(frozen=True)
class Aero:
    """AERO: ACSID, VELOCITY, REFC, RHOREF, SYMXZ, SYMXY.

    Attributes
    ----------
    acsid : int
        Aerodynamic coordinate system ACSID.
    velocity : float or None
        VELOCITY [deck velocity unit].
    cref : float
        Reference chord REFC [deck length].
    rho_ref : float
        Reference density RHOREF [deck mass / deck length^3].
    symxz, symxy : int
        Symmetry keys SYMXZ, SYMXY (1 symmetric, -1 antisymmetric, 0 none).
    """

    acsid: int
    velocity: float | None
    cref: float
    rho_ref: float
    symxz: int = 0
    symxy: int = 0


@dataclass(frozen=True)
class Aeros:
    """AEROS: ACSID, RCSID, REFC, REFB, REFS, SYMXZ, SYMXY.

    Attributes
    ----------
    acsid : int
        Aerodynamic coordinate system ACSID.
    rcsid : int
        Reference coordinate system RCSID of the rigid-body motions.
    cref : float
        Reference chord REFC [deck length].
    bref : float
        Reference span REFB [deck length].
    sref : float
        Reference area REFS [deck length^2].
    symxz, symxy : int
        Symmetry keys SYMXZ, SYMXY (1 symmetric, -1 antisymmetric, 0 none).
    """

    acsid: int
    rcsid: int
    cref: float
    bref: float
    sref: float
    symxz: int = 0
    symxy: int = 0


@dataclass(frozen=True)
class Caero1:
    """CAERO1 panel with corners in the basic system.

    ``p1``..``p4`` are the leading-edge inboard, trailing-edge inboard, trailing-edge
    outboard and leading-edge outboard corners (P2 = P1 + X12 e_x(CP), P3 = P4 +
    X43 e_x(CP)). ``nspan``/``nchord`` are box counts (0 when ``lspan``/``lchord``
    give AEFACT ids of division points instead). ``p1_input``, ``p4_input`` keep the
    CP-system values; ``chord_dir`` is the CP x axis in basic.

    Attributes
    ----------
    eid : int
        Element ID (the first box's ID).
    pid : int
        PAERO1 property ID.
    cp : int
        Coordinate system CP of the input corners.
    nspan, nchord : int
        Numbers of spanwise and chordwise boxes (0 when ``lspan``/``lchord`` are given).
    lspan, lchord : int
        AEFACT IDs of the spanwise and chordwise division points (0: none).
    igid : int
        Interference group IGID.
    p1, p2, p3, p4 : ndarray, shape (3,)
        The corners in the basic system [deck length].
    x12, x43 : float
        Edge chords at P1 and P4 [deck length].
    p1_input, p4_input : ndarray, shape (3,)
        P1 and P4 as input, in ``cp`` [deck length].
    chord_dir : ndarray, shape (3,)
        The CP x axis at P1, in basic.
    """

    eid: int
    pid: int
    cp: int
    nspan: int
    nchord: int
    lspan: int
    lchord: int
    igid: int
    p1: np.ndarray
    p2: np.ndarray
    p3: np.ndarray
    p4: np.ndarray
    x12: float
    x43: float
    p1_input: np.ndarray
    p4_input: np.ndarray
    chord_dir: np.ndarray


@dataclass(frozen=True)
class Paero1:
    """PAERO1: associated body ids (unused by the DLM).

    Attributes
    ----------
    pid : int
        Property ID.
    bodies : tuple of int
        Associated CAERO2 body IDs.
    """

    pid: int
    bodies: tuple[int, ...] = ()


@dataclass(frozen=True)
class Spline1:
    """SPLINE1 (surface/infinite plate): boxes BOX1..BOX2 of CAERO, grids SETG.

    Attributes
    ----------
    eid : int
        Spline ID.
    caero : int
        The CAERO card whose boxes it connects.
    box1, box2 : int
        First and last box IDs.
    setg : int
        SET1/SET2 ID of the structural grids.
    dz : float
        Linear attachment flexibility DZ.
    method : str
        METH: ``IPS`` (infinite plate), ``TPS`` or ``FPS``.
    usage : str
        USAGE: ``FORCE``, ``DISP`` or ``BOTH``.
    nelements, melements : int
        NELEM, MELEM: numbers of elements along the spline's x and y axes (FPS).
    """

    eid: int
    caero: int
    box1: int
    box2: int
    setg: int
    dz: float = 0.0
    method: str = "IPS"
    usage: str = "BOTH"
    nelements: int = 10
    melements: int = 10


@dataclass(frozen=True)
class Spline2:
    """SPLINE2 (beam): boxes ID1..ID2, SETG, DZ, DTOR, CID (y axis = beam axis),
    DTHX, DTHY (-1 or None: no attachment of that rotation), USAGE.

    Attributes
    ----------
    eid : int
        Spline ID.
    caero : int
        The CAERO card whose boxes it connects.
    id1, id2 : int
        First and last box IDs.
    setg : int
        SET1/SET2 ID of the structural grids.
    dz : float
        Linear attachment flexibility DZ.
    dtor : float
        Torsional flexibility ratio DTOR.
    cid : int
        Coordinate system CID whose y axis is the beam axis.
    dthx, dthy : float or None
        Rotational attachment flexibilities (-1 or None: no attachment).
    usage : str
        USAGE: ``FORCE``, ``DISP`` or ``BOTH``.
    """

    eid: int
    caero: int
    id1: int
    id2: int
    setg: int
    dz: float = 0.0
    dtor: float = 1.0
    cid: int = 0
    dthx: float | None = None
    dthy: float | None = None
    usage: str = "BOTH"


@dataclass(frozen=True)
class Spline4:
    """SPLINE4: boxes from AELIST, SETG, DZ, METHOD (IPS/TPS/FPS), USAGE.

    Attributes
    ----------
    eid : int
        Spline ID.
    caero : int
        The CAERO card whose boxes it connects.
    aelist : int
        AELIST ID of the boxes.
    setg : int
        SET1/SET2 ID of the structural grids.
    dz : float
        Linear attachment flexibility DZ.
    method : str
        METH: ``IPS``, ``TPS`` or ``FPS``.
    usage : str
        USAGE: ``FORCE``, ``DISP`` or ``BOTH``.
    nelements, melements : int
        NELEM, MELEM: numbers of elements along the spline's x and y axes (FPS).
    """

    eid: int
    caero: int
    aelist: int
    setg: int
    dz: float = 0.0
    method: str = "IPS"
    usage: str = "BOTH"
    nelements: int = 10
    melements: int = 10


@dataclass(frozen=True)
class Spline5:
    """SPLINE5: boxes from AELIST, SETG, DZ, DTOR, CID, DTHX, DTHY, USAGE, METH.

    Attributes
    ----------
    eid : int
        Spline ID.
    caero : int
        The CAERO card whose boxes it connects.
    aelist : int
        AELIST ID of the boxes.
    setg : int
        SET1/SET2 ID of the structural grids.
    dz : float
        Linear attachment flexibility DZ.
    dtor : float
        Torsional flexibility ratio DTOR.
    cid : int
        Coordinate system CID whose y axis is the beam axis.
    dthx, dthy : float or None
        Rotational attachment flexibilities (-1 or None: no attachment).
    usage : str
        USAGE: ``FORCE``, ``DISP`` or ``BOTH``.
    method : str
        METH (``BEAM`` default).
    """

    eid: int
    caero: int
    aelist: int
    setg: int
    dz: float = 0.0
    dtor: float = 1.0
    cid: int = 0
    dthx: float | None = None
    dthy: float | None = None
    usage: str = "BOTH"
    method: str = "BEAM"


@dataclass(frozen=True)
class Set1:
    """SET1: a list of ids (grids or boxes).

    Attributes
    ----------
    sid : int
        Set ID.
    ids : tuple of int
        The IDs.
    """

    sid: int
    ids: tuple[int, ...]


@dataclass(frozen=True)
class Set2:
    """SET2: grids inside a sub-region (SP1, SP2 spanwise, CH1, CH2 chordwise fractions)
    of CAERO ``macro``, between ZMIN and ZMAX.

    Attributes
    ----------
    sid : int
        Set ID.
    macro : int
        The CAERO card whose sub-region it is.
    sp1, sp2 : float
        Spanwise bounds (fractions of the span).
    ch1, ch2 : float
        Chordwise bounds (fractions of the chord).
    zmax, zmin : float or None
        Heights above and below the panel that bound the region [deck length].
    """

    sid: int
    macro: int
    sp1: float
    sp2: float
    ch1: float
    ch2: float
    zmax: float | None = None
    zmin: float | None = None


@dataclass(frozen=True)
class Aelist:
    """AELIST: box ids.

    Attributes
    ----------
    sid : int
        Set ID.
    elements : tuple of int
        The aerodynamic box IDs.
    """

    sid: int
    elements: tuple[int, ...]


@dataclass(frozen=True)
class Aefact:
    """AEFACT: list of factors (division points).

    Attributes
    ----------
    sid : int
        Set ID.
    factors : ndarray
        The factors.
    """

    sid: int
    factors: np.ndarray


@dataclass(frozen=True)
class Flutter:
    """FLUTTER: METHOD (PK, PKNL, K, KE, PKS, PKNLS), FLFACT ids DENS, MACH, RFREQ/VEL,
    IMETH, NVALUE, EPS (OMAX for PKS).

    Attributes
    ----------
    sid : int
        Set ID.
    method : str
        METHOD (upper case).
    density, mach, rfreq_vel : int
        FLFACT IDs of the density ratios, Mach numbers and reduced frequencies or
        velocities.
    imeth : str
        IMETH, the aerodynamic interpolation method.
    nvalue : int or None
        NVALUE, the number of eigenvalues output.
    epsilon : float
        EPS, the convergence tolerance.
    omax : float or None
        OMAX of the PKS methods.
    """

    sid: int
    method: str
    density: int
    mach: int
    rfreq_vel: int
    imeth: str = "L"
    nvalue: int | None = None
    epsilon: float = 1.0e-3
    omax: float | None = None


@dataclass(frozen=True)
class Flfact:
    """FLFACT: list of factors (densities ratios, Mach numbers, velocities or k).

    Attributes
    ----------
    sid : int
        Set ID.
    factors : ndarray
        The factors.
    """

    sid: int
    factors: np.ndarray


@dataclass(frozen=True)
class Mkaero:
    """MKAERO1/MKAERO2: (Mach, k) pairs (MKAERO1 expanded to the full product).

    Attributes
    ----------
    card : str
        ``"MKAERO1"`` or ``"MKAERO2"``.
    machs : ndarray
        Mach numbers.
    rfreqs : ndarray
        Reduced frequencies (MKAERO1: every one with every Mach; MKAERO2: pairwise).
    """

    card: str
    machs: np.ndarray
    rfreqs: np.ndarray

    def pairs(self) -> list[tuple[float, float]]:
        """All (Mach, k) combinations this card defines."""
        if self.card == "MKAERO1":
            return [(float(m), float(k)) for m in self.machs for k in self.rfreqs]
        return [(float(m), float(k)) for m, k in zip(self.machs, self.rfreqs, strict=True)]


@dataclass(frozen=True)
class Tabdmp1:
    """TABDMP1: damping table, TYPE (G, CRIT, Q), frequencies ``f`` [Hz], values ``g``.

    Attributes
    ----------
    tid : int
        Table ID.
    kind : str
        TYPE: ``G``, ``CRIT`` or ``Q``.
    f : ndarray
        Frequencies [Hz].
    g : ndarray
        Damping values, of kind ``kind``.
    """

    tid: int
    kind: str
    f: np.ndarray
    g: np.ndarray

    def __call__(self, freq_hz: np.ndarray | float) -> np.ndarray:
        """Damping at ``freq_hz`` (linear interpolation, end values held outside),
        converted to structural damping g (CRIT -> 2 zeta, Q -> 1/Q)."""
        v = np.interp(np.asarray(freq_hz, dtype=float), self.f, self.g)
        if self.kind == "CRIT":
            return 2.0 * v
        if self.kind == "Q":
            with np.errstate(divide="ignore"):
                return np.where(v != 0.0, 1.0 / v, 0.0)
        return v


@dataclass(frozen=True)
class Param:
    """PARAM: name and values (one value for most parameters).

    Attributes
    ----------
    name : str
        Parameter name (upper case).
    values : tuple
        Its values.
    """

    name: str
    values: tuple[object, ...]

    @property
    def value(self) -> object:
        """The first value."""
        return self.values[0] if self.values else None


# --------------------------------------------------------------------------- case control


@dataclass(frozen=True)
class Subcase:
    """One case-control subcase (global settings already merged in).

    ``method``, ``fmethod``, ``spc``, ``mpc``, ``sdamp``, ``cmethod`` are set ids or
    ``None``; ``options`` holds every case-control entry as ``NAME -> value``.

    Attributes
    ----------
    id : int
        Subcase ID.
    title, subtitle, label : str
        TITLE, SUBTITLE, LABEL.
    method, fmethod, spc, mpc, sdamp, cmethod : int or None
        METHOD, FMETHOD, SPC, MPC, SDAMP, CMETHOD set IDs.
    options : dict
        Every case-control entry, ``NAME -> value``.
    nsm : int or None
        NSM set ID.
    k2gg, m2gg : tuple of str
        K2GG, M2GG matrix names (DMIG).
    """

    id: int
    title: str = ""
    subtitle: str = ""
    label: str = ""
    method: int | None = None
    fmethod: int | None = None
    spc: int | None = None
    mpc: int | None = None
    sdamp: int | None = None
    cmethod: int | None = None
    options: dict[str, object] = field(default_factory=dict)
    nsm: int | None = None
    k2gg: tuple[str, ...] = ()
    m2gg: tuple[str, ...] = ()


@dataclass(frozen=True)
class Dmig:
    """DMIG direct matrix input: ``entries`` = ((GJ, CJ, GI, CI, value), ...) of column
    (GJ, CJ) and row (GI, CI); ``form`` is IFO (6 = symmetric, one triangle given).

    Attributes
    ----------
    name : str
        The matrix name (as K2GG/M2GG select it).
    form : int
        IFO, NASTRAN's matrix form (6: symmetric, one triangle given; the FE model
        takes only 6).
    entries : tuple of (int, int, int, int, float)
        ``(GJ, CJ, GI, CI, value)``: column grid and component, row grid and
        component, the value (units of the matrix it is added to).
    """

    name: str
    form: int
    entries: tuple[tuple[int, int, int, int, float], ...]


@dataclass(frozen=True)
class Nsm:
    """NSM/NSM1 (``lumped=False``: ``value`` per area or length of every selected
    element) or NSML/NSML1 (``lumped=True``: ``value`` is a total mass spread over the
    selected elements in proportion to their areas/lengths). ``target`` is the TYPE
    field (PSHELL, PCOMP, PSHEAR, PBAR, PBARL, PBEAM, PROD, ELEMENT, CONROD, CQUAD4,
    ...); ``ids`` the property/element ids, or ``("ALL",)``.

    Attributes
    ----------
    sid : int
        Set ID (selected by case control NSM).
    target : str
        The TYPE field: a property or element card name, or ``"ELEMENT"``.
    ids : tuple of int or str
        The property or element IDs, or ``("ALL",)``.
    value : float
        Mass per area or length [deck mass/length^2 or /length], or the total mass
        [deck mass] when ``lumped``.
    lumped : bool
        NSML/NSML1 (a total spread by area/length) rather than NSM/NSM1.
    """

    sid: int
    target: str
    ids: tuple[int | str, ...]
    value: float
    lumped: bool = False
