"""Structure-to-aerodynamics interpolation (NASTRAN SPLINE1/2/4/5) -> ``G_kg``.

For every aerodynamic box the splines give, as linear functions of the
structural grid DOFs, the two "k-set" quantities NASTRAN's doublet-lattice
method uses at the box reference point (mid-span, mid-chord):

- ``h``: displacement along the box normal;
- ``s = dh/dx``: streamwise slope (``-theta`` for a nose-up pitch ``theta``).

``G`` has shape ``(2 n_box, 6 n_grid)``; rows ``2 b`` and ``2 b + 1`` are ``h`` and
``s`` of box ``b`` (mesh order), columns ``6 g + c`` are component ``c`` (T1, T2,
T3, R1, R2, R3, in the *aerodynamic frame*) of grid ``g`` (:attr:`SplineMatrix.grid_ids`
order). Forces go back as NASTRAN does, with the transpose (``G^T``) of the
force-usage matrix.

Splines
-------
SPLINE1 / SPLINE4 (METHOD=IPS): infinite plate (Harder & Desmarais 1972),
    ``w = a0 + a1 x + a2 y + sum_i P_i r_i^2 ln r_i^2 / (16 pi)`` in the plane of
    the panel, ``sum P = sum P x = sum P y = 0``, attachment flexibility
    ``w_i + DZ P_i = u_i``; uses the grids' normal translations.
SPLINE2 / SPLINE5 (beam): a free-free beam (EI = 1) along the ``y`` axis of CID
    (projected on the panel plane) for bending (``w``: cubic, natural ends),
    a torsion bar (GJ = 1 / DTOR) for the twist ``theta`` (piecewise linear);
    grids are projected on the axis; attachment flexibilities DZ (displacement),
    DTHX (bending slope; None/-1: slope not attached), DTHY (twist; None/-1:
    no twist). Box displacement ``h = w(eta) - theta(eta) xi`` with
    ``(xi, eta)`` the box point in the spline frame (``xi`` along ``y_s x z_s``).
    A :class:`~flutterrisk.errors.DeckWarning` names a beam spline whose grids lie
    more than :data:`OFF_AXIS_FRACTION` of the boxes' chord from its axis
    (:func:`beam_axis_offset`).
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from flutterrisk.aero.panels import AeroMesh
from flutterrisk.errors import DeckError, DeckWarning

__all__ = [
    "OFF_AXIS_FRACTION",
    "SplineMatrix",
    "SplineSpec",
    "assemble",
    "beam_axis_offset",
    "beam_bending",
    "beam_torsion",
    "box_block",
    "ips_coefficients",
    "ips_evaluate",
    "specs_from_deck",
]


_USAGES = ("FORCE", "DISP", "BOTH")


@dataclass(frozen=True)
class SplineMatrix:
    """Assembled spline matrices of a mesh.

    Attributes
    ----------
    grid_ids : (n_g,) ndarray of int
        Structural grids used by any spline (column blocks of 6).
    g_disp : (2 n_box, 6 n_g) ndarray
        Displacement interpolation (USAGE = DISP or BOTH).
    g_force : (2 n_box, 6 n_g) ndarray
        Force transfer matrix, applied transposed (USAGE = FORCE or BOTH).
    splined : (n_box,) ndarray of bool
        Boxes covered by a displacement spline.
    """

    grid_ids: np.ndarray
    g_disp: np.ndarray
    g_force: np.ndarray
    splined: np.ndarray


# ----------------------------------------------------------------------------- kernels
def ips_coefficients(xy_grid: np.ndarray, dz: float = 0.0) -> np.ndarray:
    """Inverse of the infinite-plate system: ``coef = C @ w_grid`` -> (n + 3, n).

    ``coef[:n]`` are the point forces ``P``, ``coef[n:]`` are ``a0, a1, a2``.

    Parameters
    ----------
    xy_grid : (n, 2) ndarray
        Grid positions in the spline plane.
    dz : float
        Attachment flexibility (smoothing; 0 interpolates).

    Returns
    -------
    numpy.ndarray
        ``C``, ``(n + 3, n)``.
    """
    xy = np.asarray(xy_grid, dtype=float)
    n = xy.shape[0]
    d2 = np.sum((xy[:, None, :] - xy[None, :, :]) ** 2, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(d2 > 0, d2 * np.log(d2), 0.0) / (16.0 * np.pi)
    a = np.zeros((n + 3, n + 3))
    a[:n, :n] = k + dz * np.eye(n)
    poly = np.column_stack([np.ones(n), xy])
    a[:n, n:] = poly
    a[n:, :n] = poly.T
    rhs = np.zeros((n + 3, n))
    rhs[:n] = np.eye(n)
    return np.linalg.solve(a, rhs)


def ips_evaluate(xy_grid: np.ndarray, xy_points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows of ``w`` and ``dw/dx`` at points per unit coefficient -> two (m, n + 3).

    Parameters
    ----------
    xy_grid : (n, 2) ndarray
        Grid positions in the spline plane.
    xy_points : (m, 2) ndarray
        Where to evaluate.

    Returns
    -------
    W, Wx : ndarray
        ``(m, n + 3)`` each.
    """
    xy = np.asarray(xy_grid, dtype=float)
    p = np.asarray(xy_points, dtype=float)
    dx = p[:, None, 0] - xy[None, :, 0]
    dy = p[:, None, 1] - xy[None, :, 1]
    r2 = dx**2 + dy**2
    with np.errstate(divide="ignore", invalid="ignore"):
        lg = np.where(r2 > 0, np.log(r2), 0.0)
    w = np.concatenate([r2 * lg / (16.0 * np.pi), np.ones((p.shape[0], 1)), p], axis=1)
    wx = np.concatenate([2.0 * dx * (lg + 1.0) * (r2 > 0) / (16.0 * np.pi),
                         np.zeros((p.shape[0], 1)), np.ones((p.shape[0], 1)),
                         np.zeros((p.shape[0], 1))], axis=1)
    return w, wx


def beam_bending(eta_g: np.ndarray, eta_p: np.ndarray, dz: float,
                 dthx: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Free-free beam (EI = 1) through grid displacements (and slopes).

    Returns ``(W, Wp)`` with ``w(eta_p) = W @ q`` and ``w'(eta_p) = Wp @ q`` where
    ``q = [w_1..w_n, theta_x1..theta_xn]`` (the slopes only when ``dthx`` is not None;
    otherwise ``q = [w_1..w_n]``).

    Parameters
    ----------
    eta_g : (n,) ndarray
        Grid stations along the beam axis.
    eta_p : (m,) ndarray
        Stations to evaluate (box points).
    dz : float
        NASTRAN DZ: linear attachment flexibility (0: interpolating).
    dthx : float or None
        DTHX: rotational attachment flexibility; None: no slopes used.

    Returns
    -------
    W, Wp : ndarray
        ``(m, len(q))`` rows of ``w`` and ``w'``.
    """
    eg = np.asarray(eta_g, dtype=float)
    ep = np.asarray(eta_p, dtype=float)
    n = eg.size
    slopes = dthx is not None
    d = eg[:, None] - eg[None, :]
    g_ww = np.abs(d) ** 3 / 12.0          # w_i from P_j
    g_wm = d * np.abs(d) / 4.0           # w_i from M_j (moment dipole)
    g_tw = d * np.abs(d) / 4.0           # w'_i from P_j
    g_tm = np.abs(d) / 2.0               # w'_i from M_j
    nm = n if slopes else 0
    size = n + nm + 2
    a = np.zeros((size, size))
    a[:n, :n] = g_ww + dz * np.eye(n)
    a[:n, n + nm] = 1.0
    a[:n, n + nm + 1] = eg
    if dthx is not None:
        a[:n, n:n + nm] = g_wm
        a[n:n + nm, :n] = g_tw
        a[n:n + nm, n:n + nm] = g_tm + float(dthx) * np.eye(n)
        a[n:n + nm, n + nm + 1] = 1.0
    a[n + nm, :n] = 1.0                   # sum P = 0
    a[n + nm + 1, :n] = eg                # sum P eta - sum M = 0 (linear far field)
    if slopes:
        a[n + nm + 1, n:n + nm] = -1.0
    rhs = np.zeros((size, n + nm))
    rhs[: n + nm] = np.eye(n + nm)
    try:
        coef = np.linalg.solve(a, rhs)
    except np.linalg.LinAlgError:
        raise DeckError("beam spline is singular: its grids do not define a line "
                        "(at least two distinct stations along the axis are needed)",
                        card="SPLINE2") from None
    dp = ep[:, None] - eg[None, :]
    e_w = np.concatenate([np.abs(dp) ** 3 / 12.0] + ([dp * np.abs(dp) / 4.0] if slopes else [])
                         + [np.ones((ep.size, 1)), ep[:, None]], axis=1)
    e_p = np.concatenate([dp * np.abs(dp) / 4.0] + ([np.abs(dp) / 2.0] if slopes else [])
                         + [np.zeros((ep.size, 1)), np.ones((ep.size, 1))], axis=1)
    return e_w @ coef, e_p @ coef


def beam_torsion(eta_g: np.ndarray, eta_p: np.ndarray, dtor: float,
                 dthy: float) -> tuple[np.ndarray, np.ndarray]:
    """Torsion bar (GJ = 1/DTOR) through grid twists: ``(T, Tp)`` for theta and theta'.

    Parameters
    ----------
    eta_g : (n,) ndarray
        Grid stations along the beam axis.
    eta_p : (m,) ndarray
        Stations to evaluate.
    dtor : float
        NASTRAN DTOR (torsional flexibility ratio).
    dthy : float
        DTHY: twist attachment flexibility.

    Returns
    -------
    T, Tp : ndarray
        ``(m, n)`` rows of ``theta`` and ``theta'`` per grid twist.
    """
    eg = np.asarray(eta_g, dtype=float)
    ep = np.asarray(eta_p, dtype=float)
    n = eg.size
    flex = 0.5 * max(float(dtor), 0.0)
    a = np.zeros((n + 1, n + 1))
    a[:n, :n] = flex * np.abs(eg[:, None] - eg[None, :]) + dthy * np.eye(n)
    a[:n, n] = 1.0
    a[n, :n] = 1.0
    rhs = np.zeros((n + 1, n))
    rhs[:n] = np.eye(n)
    if flex == 0.0 and dthy == 0.0:
        # rigid bar: least-squares constant twist
        coef_t = np.full((ep.size, n), 1.0 / n)
        return coef_t, np.zeros((ep.size, n))
    coef = np.linalg.solve(a, rhs)
    dp = ep[:, None] - eg[None, :]
    e_t = np.concatenate([flex * np.abs(dp), np.ones((ep.size, 1))], axis=1)
    e_tp = np.concatenate([flex * np.sign(dp), np.zeros((ep.size, 1))], axis=1)
    return e_t @ coef, e_tp @ coef


# ----------------------------------------------------------------------------- helpers
def _panel_frame(mesh: AeroMesh, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean normal and span direction of the boxes ``rows`` (aero frame)."""
    n = mesh.normal[rows].mean(axis=0)
    n /= np.linalg.norm(n)
    g = float(np.mean(mesh.dihedral[rows]))
    return n, np.array([0.0, np.cos(g), np.sin(g)])


def _box_ref_points(mesh: AeroMesh, rows: np.ndarray) -> np.ndarray:
    """Box reference (k-set) points: mid-span of the mid-chord line."""
    c = mesh.corners[rows]
    return 0.5 * (0.5 * (c[:, 0] + c[:, 3]) + 0.5 * (c[:, 1] + c[:, 2]))


def box_block(caero_id: int, nchord: int, n_boxes: int, first: int, last: int,
              card: str, spline_id: int) -> np.ndarray:
    """Local indices of the rectangular block of boxes ``first..last`` of a CAERO1.

    Parameters
    ----------
    caero_id : int
        The CAERO1 EID (box ids start there).
    nchord : int
        Boxes per chordwise strip.
    n_boxes : int
        Boxes of the panel.
    first, last : int
        BOX1 and BOX2 of the spline card (box ids).
    card : str
        The spline card's name, for the message.
    spline_id : int
        Its id, for the message.

    Returns
    -------
    numpy.ndarray
        Local (0-based) box indices, chordwise first.

    Raises
    ------
    DeckError
        ``first``/``last`` outside the panel, or ``last`` before ``first``.
    """
    i1, i2 = first - caero_id, last - caero_id
    if not (0 <= i1 < n_boxes and 0 <= i2 < n_boxes) or i2 < i1:
        raise DeckError(f"box range {first}..{last} is outside CAERO1 {caero_id} "
                        f"(boxes {caero_id}..{caero_id + n_boxes - 1})", card=card,
                        card_id=spline_id, field="BOX1/BOX2")
    s1, c1 = divmod(i1, nchord)
    s2, c2 = divmod(i2, nchord)
    lo, hi = min(c1, c2), max(c1, c2)
    return np.array([s * nchord + c for s in range(s1, s2 + 1) for c in range(lo, hi + 1)])


@dataclass(frozen=True)
class SplineSpec:
    """One spline, with its boxes and grids resolved (deck-independent form).

    Parameters
    ----------
    card : str
        ``"SPLINE1"``, ``"SPLINE2"``, ``"SPLINE4"`` or ``"SPLINE5"``.
    eid : int
        Spline id (for messages).
    box_ids : sequence of int
        Aerodynamic boxes interpolated.
    grid_ids : sequence of int
        Structural grids (SETG).
    grid_xyz : (n, 3) array_like
        Grid positions in the aerodynamic frame.
    kind : {"ips", "beam"}
    dz, dtor, dthx, dthy : float
        Attachment / flexibility parameters (see the module docstring).
    axis : (3,) array_like, optional
        Beam axis direction (CID y axis, aero frame) for beam splines.
    origin : (3,) array_like, optional
        A point of the beam axis (CID origin, aero frame).
    usage : {"FORCE", "DISP", "BOTH"}
    """

    card: str
    eid: int
    box_ids: Sequence[int]
    grid_ids: Sequence[int]
    grid_xyz: np.ndarray
    kind: str = "ips"
    dz: float = 0.0
    dtor: float = 1.0
    dthx: float | None = None
    dthy: float | None = None
    axis: np.ndarray | None = None
    origin: np.ndarray | None = None
    usage: str = "BOTH"


def _spline_rows(mesh: AeroMesh, spec: SplineSpec) -> tuple[np.ndarray, np.ndarray]:
    """Box rows and the ``(2 nb, 6 ng)`` block of one spline."""
    rows = mesh.box_index(spec.box_ids)
    xyz = np.asarray(spec.grid_xyz, dtype=float).reshape(-1, 3)
    ng = xyz.shape[0]
    if ng != len(spec.grid_ids):
        raise DeckError("grid positions and ids differ in number", card=spec.card,
                        card_id=spec.eid)
    nrm, span_dir = _panel_frame(mesh, rows)
    pts = _box_ref_points(mesh, rows)
    nb = rows.size
    block = np.zeros((2 * nb, 6 * ng))
    ex = np.array([1.0, 0.0, 0.0])
    if spec.kind == "ips":
        if ng < 3:
            raise DeckError(f"an infinite-plate spline needs >= 3 grids, SETG has {ng}",
                            card=spec.card, card_id=spec.eid, field="SETG")
        y_dir = span_dir
        origin = pts.mean(axis=0)
        gxy = np.column_stack([(xyz - origin) @ ex, (xyz - origin) @ y_dir])
        pxy = np.column_stack([(pts - origin) @ ex, (pts - origin) @ y_dir])
        span = np.ptp(gxy, axis=0)
        if np.linalg.matrix_rank(np.column_stack([np.ones(ng), gxy]), tol=1e-9
                                 * max(float(span.max()), 1.0)) < 3:
            raise DeckError("SETG grids of the infinite-plate spline are collinear (the "
                            "plate is undetermined); use a beam spline (SPLINE2)",
                            card=spec.card, card_id=spec.eid, field="SETG")
        coef = ips_coefficients(gxy, spec.dz)
        w, wx = ips_evaluate(gxy, pxy)
        hw = w @ coef     # (nb, ng): h per grid normal displacement
        sw = wx @ coef
        for g in range(ng):
            block[0::2, 6 * g:6 * g + 3] = hw[:, g, None] * nrm[None, :]
            block[1::2, 6 * g:6 * g + 3] = sw[:, g, None] * nrm[None, :]
        return rows, block
    # ------------------------------------------------------------------ beam
    ax = np.asarray(spec.axis if spec.axis is not None else [0.0, 1.0, 0.0], dtype=float)
    ys = ax - (ax @ nrm) * nrm
    if np.linalg.norm(ys) < 1e-9:
        raise DeckError("the spline axis (y of CID) is normal to the panel", card=spec.card,
                        card_id=spec.eid, field="CID")
    ys /= np.linalg.norm(ys)
    zs = nrm
    xs = np.cross(ys, zs)
    o = np.asarray(spec.origin if spec.origin is not None else np.zeros(3), dtype=float)
    eta_g = (xyz - o) @ ys
    eta_p = (pts - o) @ ys
    xi_p = (pts - o) @ xs
    _warn_off_axis(spec, (xyz - o) @ xs, mesh.corners[rows], o, xs, ys)
    if np.ptp(eta_g) <= 1e-9 * max(1.0, float(np.abs(eta_g).max())):
        raise DeckError("all SETG grids project on one point of the beam axis", card=spec.card,
                        card_id=spec.eid, field="SETG")
    dthx = None if spec.dthx is None or spec.dthx < 0 else float(spec.dthx)
    wmat, wpmat = beam_bending(eta_g, eta_p, float(spec.dz), dthx)
    dthy = None if spec.dthy is None or spec.dthy < 0 else float(spec.dthy)
    use_twist = dthy is not None
    if dthy is not None:
        tmat, tpmat = beam_torsion(eta_g, eta_p, float(spec.dtor), dthy)
    # streamwise derivative of (xi, eta)
    dxi, deta = ex @ xs, ex @ ys
    rot_x = xs   # rotation about x_s: R-components . xs
    rot_y = ys
    for g in range(ng):
        # bending: displacement dofs
        hcol = wmat[:, g]
        scol = wpmat[:, g] * deta
        block[0::2, 6 * g:6 * g + 3] += hcol[:, None] * zs[None, :]
        block[1::2, 6 * g:6 * g + 3] += scol[:, None] * zs[None, :]
        if dthx is not None:
            hcol = wmat[:, ng + g]
            scol = wpmat[:, ng + g] * deta
            block[0::2, 6 * g + 3:6 * g + 6] += hcol[:, None] * rot_x[None, :]
            block[1::2, 6 * g + 3:6 * g + 6] += scol[:, None] * rot_x[None, :]
        if use_twist:
            # h = -theta xi; dh/dx = -theta dxi - theta' xi deta
            hcol = -tmat[:, g] * xi_p
            scol = -tmat[:, g] * dxi - tpmat[:, g] * xi_p * deta
            block[0::2, 6 * g + 3:6 * g + 6] += hcol[:, None] * rot_y[None, :]
            block[1::2, 6 * g + 3:6 * g + 6] += scol[:, None] * rot_y[None, :]
    return rows, block


def beam_axis_offset(spec: SplineSpec, mesh: AeroMesh) -> tuple[float, float]:
    """Largest chordwise offset of a beam spline's grids from its axis, and the chord.

    The axis of a SPLINE2/SPLINE5 is the y axis of CID through CID's origin
    (projected on the panel plane); each grid's twist is applied about it, so a grid
    at chordwise distance ``d`` from it turns a pure twist into a twist plus a plunge
    ``d theta``. Returns ``(d_max, chord)``: ``d_max`` is the largest ``|xi|`` of the
    grids (in-plane distance normal to the axis), ``chord`` the mean chord along
    ``xi`` of the spline's box strips [aero-frame length].

    Parameters
    ----------
    spec : SplineSpec
        A beam spline (SPLINE2/SPLINE5).
    mesh : AeroMesh
        The boxes.

    Returns
    -------
    d_max, chord : float
        [aero-frame length].
    """
    if spec.kind != "beam":
        raise DeckError("only beam splines (SPLINE2/SPLINE5) have an axis", card=spec.card,
                        card_id=spec.eid)
    rows = mesh.box_index(spec.box_ids)
    nrm, _ = _panel_frame(mesh, rows)
    ax = np.asarray(spec.axis if spec.axis is not None else [0.0, 1.0, 0.0], dtype=float)
    ys = ax - (ax @ nrm) * nrm
    ys /= np.linalg.norm(ys)
    xs = np.cross(ys, nrm)
    o = np.asarray(spec.origin if spec.origin is not None else np.zeros(3), dtype=float)
    xi_g = (np.asarray(spec.grid_xyz, dtype=float).reshape(-1, 3) - o) @ xs
    return _offset_and_chord(xi_g, mesh.corners[rows], o, xs, ys)


#: a beam spline warns when a grid lies farther than this fraction of the boxes' chord
#: from its axis. A wing's elastic axis sits at 25-45 % chord and its beam grids on it;
#: an axis through the grids has offset ~0. At 0.25 chord the twist is applied about a
#: line a quarter chord away from the structure's: the plunge it adds,
#: ``0.25 c theta``, is of the order of the twist's own leading-edge motion, enough to
#: change a bending-torsion flutter completely (issue 9: 0.6 m aft on a plate wing).
OFF_AXIS_FRACTION = 0.25


def _offset_and_chord(xi_g: np.ndarray, corners: np.ndarray, o: np.ndarray,
                      xs: np.ndarray, ys: np.ndarray) -> tuple[float, float]:
    """``(max |xi_g|, mean strip chord)``; strips are the boxes sharing a spanwise
    station, a strip's chord the sum of its boxes' mid-span chords along ``xi`` (mean of
    the side edges 1-2 and 4-3, so neither sweep nor taper counts as chord)."""
    c = np.asarray(corners, dtype=float).reshape(-1, 4, 3)
    xi_c = (c - o) @ xs                                     # (nb, 4)
    box_chord = np.abs(0.5 * ((xi_c[:, 1] - xi_c[:, 0]) + (xi_c[:, 2] - xi_c[:, 3])))
    eta = (0.25 * c.sum(axis=1) - o) @ ys
    span_edge = np.linalg.norm(c[:, 3] - c[:, 0], axis=1)
    tol = 0.25 * float(np.min(span_edge)) if span_edge.size else 0.0
    order = np.argsort(eta, kind="stable")
    chords: list[float] = []
    start = 0
    for i in range(1, order.size + 1):
        if i == order.size or eta[order[i]] - eta[order[i - 1]] > tol:
            grp = order[start:i]
            chords.append(float(np.sum(box_chord[grp])))
            start = i
    return float(np.max(np.abs(xi_g))), float(np.mean(chords)) if chords else 0.0


def _warn_off_axis(spec: SplineSpec, xi_g: np.ndarray, corners: np.ndarray, o: np.ndarray,
                   xs: np.ndarray, ys: np.ndarray) -> None:
    d, chord = _offset_and_chord(xi_g, corners, o, xs, ys)
    if chord > 0 and d > OFF_AXIS_FRACTION * chord:
        g = int(spec.grid_ids[int(np.argmax(np.abs(xi_g)))])
        warnings.warn(
            f"{spec.card} {spec.eid}: grid {g} lies {d:.4g} from the spline axis (y axis "
            f"of CID through its origin), {d / chord:.2f} of the boxes' chord {chord:.4g} "
            f"(> {OFF_AXIS_FRACTION:g}): the twist is applied about that axis, not the "
            f"grids' line; check CID", DeckWarning, stacklevel=4)


def assemble(mesh: AeroMesh, specs: Iterable[SplineSpec]) -> SplineMatrix:
    """``G`` matrices of the mesh from the splines.

    Parameters
    ----------
    mesh : AeroMesh
        The boxes.
    specs : iterable of SplineSpec
        The resolved splines (:func:`specs_from_deck`).

    Returns
    -------
    SplineMatrix
        Displacement and force interpolation of every box.

    Raises
    ------
    DeckError
        A box interpolated by two displacement splines, or by none while others are.
    """
    specs = list(specs)
    if not specs:
        raise DeckError("no spline connects the aerodynamic boxes to the structure",
                        card="SPLINE1")
    gids: list[int] = []
    for s in specs:
        for g in s.grid_ids:
            if g not in gids:
                gids.append(int(g))
    gpos = {g: i for i, g in enumerate(gids)}
    nb, ng = mesh.n_boxes, len(gids)
    gd = np.zeros((2 * nb, 6 * ng))
    gf = np.zeros((2 * nb, 6 * ng))
    owner_d = np.zeros(nb, dtype=np.int64)
    owner_f = np.zeros(nb, dtype=np.int64)
    for s in specs:
        usage = s.usage.upper()
        if usage not in _USAGES:
            raise DeckError(f"USAGE must be FORCE, DISP or BOTH, got {s.usage!r}",
                            card=s.card, card_id=s.eid, field="USAGE")
        rows, block = _spline_rows(mesh, s)
        cols = np.concatenate([6 * gpos[int(g)] + np.arange(6) for g in s.grid_ids])
        r2 = np.empty(2 * rows.size, dtype=np.int64)
        r2[0::2] = 2 * rows
        r2[1::2] = 2 * rows + 1
        for use, mat, owner in (("DISP", gd, owner_d), ("FORCE", gf, owner_f)):
            if usage not in (use, "BOTH"):
                continue
            clash = owner[rows] != 0
            if np.any(clash):
                b = int(mesh.box_ids[rows[np.argmax(clash)]])
                raise DeckError(f"box {b} is already interpolated by SPLINE "
                                f"{int(owner[rows[np.argmax(clash)]])} ({use})",
                                card=s.card, card_id=s.eid, field="BOX1/BOX2")
            owner[rows] = s.eid
            mat[np.ix_(r2, cols)] += block
    return SplineMatrix(np.array(gids, dtype=np.int64), gd, gf, owner_d != 0)


# ----------------------------------------------------------------------------- decks
def _set_grids(deck: object, sid: int, card: str, eid: int, mesh: AeroMesh,
               to_aero) -> list[int]:
    set1 = getattr(deck, "set1", {})
    set2 = getattr(deck, "set2", {})
    grids = getattr(deck, "grids", {})
    if sid in set1:
        ids = [int(g) for g in set1[sid].ids]
    elif sid in set2:
        s2 = set2[sid]
        cae = getattr(deck, "caero1", {}).get(s2.macro)
        if cae is None:
            raise DeckError(f"SET2 {sid} refers to CAERO1 {s2.macro}, which is not defined",
                            card=card, card_id=eid, field="SETG")
        p1, p4 = to_aero(np.asarray(cae.p1)), to_aero(np.asarray(cae.p4))
        p2, p3 = to_aero(np.asarray(cae.p2)), to_aero(np.asarray(cae.p3))
        sdir = p4 - p1
        sdir[0] = 0.0
        slen = float(np.linalg.norm(sdir))
        sdir /= slen
        nrm = np.cross([1.0, 0.0, 0.0], sdir)
        ids = []
        for gid in sorted(grids):
            x = to_aero(np.asarray(grids[gid].xyz))
            eta = float((x - p1) @ sdir) / slen
            le = p1[0] + eta * (p4[0] - p1[0])
            ch = (p2[0] - p1[0]) + eta * ((p3[0] - p4[0]) - (p2[0] - p1[0]))
            xi = (x[0] - le) / ch if ch > 0 else -1.0
            z = float((x - (p1 + eta * (p4 - p1))) @ nrm)
            if not (s2.sp1 - 1e-9 <= eta <= s2.sp2 + 1e-9 and s2.ch1 - 1e-9 <= xi
                    <= s2.ch2 + 1e-9):
                continue
            if s2.zmax is not None and z > s2.zmax:
                continue
            if s2.zmin is not None and z < s2.zmin:
                continue
            ids.append(gid)
        if not ids:
            raise DeckError(f"SET2 {sid} contains no grid", card=card, card_id=eid,
                            field="SETG")
    else:
        raise DeckError(f"SETG {sid} is not a SET1 or SET2", card=card, card_id=eid,
                        field="SETG")
    missing = [g for g in ids if g not in grids]
    if missing:
        raise DeckError(f"SETG {sid} lists grid {missing[0]}, which is not defined",
                        card=card, card_id=eid, field="SETG")
    return ids


def specs_from_deck(deck: object, mesh: AeroMesh) -> list[SplineSpec]:
    """Resolve a NastranDeck's SPLINE1/2/4/5 cards into :class:`SplineSpec`.

    Grid positions, beam axes and origins are expressed in the aerodynamic frame
    (AERO/AEROS ACSID).

    Parameters
    ----------
    deck : NastranDeck
        The deck.
    mesh : AeroMesh
        Its boxes (:func:`flutterrisk.aero.panels.mesh_from_deck`).

    Returns
    -------
    list of SplineSpec
        One per spline card.

    Raises
    ------
    DeckError
        Naming the spline, for a missing CAERO1, SET, AELIST, coordinate system or grid.
    """
    from flutterrisk.aero.panels import aero_frame

    _, origin, axes = aero_frame(deck)

    def to_aero(p: np.ndarray) -> np.ndarray:
        return (np.asarray(p, dtype=float) - origin) @ axes.T

    caeros = getattr(deck, "caero1", {})
    coords = getattr(deck, "coords", {})
    aelists = getattr(deck, "aelists", {})
    grids = getattr(deck, "grids", {})
    specs = []
    for eid in sorted(getattr(deck, "splines", {})):
        sp = deck.splines[eid]  # type: ignore[attr-defined]
        card = type(sp).__name__.upper()
        cae = caeros.get(sp.caero)
        if cae is None:
            raise DeckError(f"CAERO1 {sp.caero} is not defined", card=card, card_id=eid,
                            field="CAERO")
        nbox = (mesh.panel_ids == cae.eid).sum()
        nchord = _nchord(mesh, cae.eid)
        if card in ("SPLINE1", "SPLINE2"):
            b1 = sp.box1 if card == "SPLINE1" else sp.id1
            b2 = sp.box2 if card == "SPLINE1" else sp.id2
            local = box_block(cae.eid, nchord, int(nbox), int(b1), int(b2), card, eid)
            boxes = [cae.eid + int(i) for i in local]
        else:
            al = aelists.get(sp.aelist)
            if al is None:
                raise DeckError(f"AELIST {sp.aelist} is not defined", card=card,
                                card_id=eid, field="AELIST")
            boxes = [int(b) for b in al.elements]
        gids = _set_grids(deck, int(sp.setg), card, eid, mesh, to_aero)
        xyz = np.array([to_aero(grids[g].xyz) for g in gids])
        if card in ("SPLINE1", "SPLINE4"):
            meth = str(getattr(sp, "method", "IPS") or "IPS").upper()
            if meth != "IPS":
                raise DeckError(f"METHOD {meth} is not supported (only IPS)", card=card,
                                card_id=eid, field="METH")
            specs.append(SplineSpec(card, eid, boxes, gids, xyz, "ips", dz=float(sp.dz or 0.0),
                                    usage=str(sp.usage or "BOTH")))
        else:
            cid = int(sp.cid or 0)
            if cid not in coords and cid != 0:
                raise DeckError(f"coordinate system {cid} is not defined", card=card,
                                card_id=eid, field="CID")
            if cid == 0:
                c_ax, c_or = np.eye(3), np.zeros(3)
            else:
                c_ax, c_or = np.asarray(coords[cid].axes), np.asarray(coords[cid].origin)
            axis = c_ax[1] @ axes.T
            specs.append(SplineSpec(card, eid, boxes, gids, xyz, "beam", dz=float(sp.dz or 0.0),
                                    dtor=float(sp.dtor if sp.dtor is not None else 1.0),
                                    dthx=sp.dthx, dthy=sp.dthy, axis=axis,
                                    origin=to_aero(c_or), usage=str(sp.usage or "BOTH")))
    return specs


def _nchord(mesh: AeroMesh, caero_id: int) -> int:
    """Boxes per strip of a CAERO1 in the mesh (chordwise-first numbering)."""
    rows = np.flatnonzero(mesh.panel_ids == caero_id)
    y = mesh.collocation[rows]
    first = y[0]
    same = np.all(np.isclose(y[:, 1:], first[None, 1:], rtol=0, atol=1e-9 * (
        1 + np.abs(first[1:]).max())), axis=1)
    n = int(np.argmin(same)) if not np.all(same) else rows.size
    return max(n, 1)
