"""Shell elements CQUAD4 (MITC4 + residual bending flexibility) and CTRIA3 (MITC3) over PSHELL.

Formulation (decision and evidence: ``docs/decisions/fe-shell-elements.md``)
----------------------------------------------------------------------------
First-order shear deformation (Reissner-Mindlin) flat shell, 6 DOF per node,
NASTRAN sign convention: the displacement at a distance ``z`` from the reference
plane is ``u + z R2``, ``v - z R1``, ``w``; curvatures
``kappa = [R2,x, -R1,y, R2,y - R1,x]``; transverse shear strains
``gamma = [w,x + R2, w,y - R1]`` (xz, yz); resultants ``[N; M] = [[A, B], [B, D]]
[eps; kappa]`` and ``Q = Gs gamma``.

* CQUAD4 (close to MSC's QUAD4, MacNeal 1978): bilinear isoparametric membrane and
  bending; transverse shear by the MITC4 assumed covariant strain of Bathe & Dvorkin
  (1985) (``gamma_xi`` tied at the mid-points of the edges ``eta = -1, +1``,
  ``gamma_eta`` at ``xi = -1, +1``), so thin plates do not lock and the element has
  exactly the six rigid-body modes. Two MacNeal (1978) relaxations make the bending
  accurate on coarse meshes: (i) *residual bending flexibility*: the area-mean
  (constant) transverse shear strain sees ``Geff = (Gs^-1 + S)^-1`` with
  ``S = sum_dir L^2/12 (m^T Ds^-1 m) e e^T`` over the two element directions ``e``
  (``L`` the element length along ``e``, ``m = [ex^2, ey^2, ex ey]``, ``Ds`` the bending
  stiffness with free membrane strains at the centre): the bending compliance a
  bilinear-rotation element misses under a linearly varying moment; the varying part
  of the MITC4 shear keeps ``Gs``; (ii) the twist terms of D (row/column of
  ``kappa_xy``) are integrated at the centre, the normal-curvature terms with 2x2 Gauss
  points. Evidence (ha145e, NASTRAN's own eigenvectors): NASTRAN's transverse shear
  strains are ~100x the physical ones and correlate 0.97-0.99 with (i); modes 1-4 agree
  within 0.4 %. The membrane field is enriched with the
  QM6 incompatible modes ``(1 - xi^2), (1 - eta^2)`` of Taylor, Beresford & Wilson
  (1976) (derivatives from the centre Jacobian scaled by ``det J0 / det J``, so the
  patch test is passed), condensed per element: in-plane bending of rectangles is
  then nearly exact instead of locking (MacNeal-Harder cantilever 0.993 vs 0.093).
* CTRIA3: constant-strain membrane, linear rotations (constant curvature) and the
  MITC3 transverse shear of Lee & Bathe (2004) (tangential shear constant along
  each edge, tied at the edge mid-points), 3-point rule. MITC3 alone locks for
  thin plates (+390 % on the first SS-plate mode at a/h = 1000, 8x8 mesh), so the
  shear stiffness is stabilised as Lyly, Stenberg & Vihinen (1993):
  ``Gs_eff^-1 = Gs^-1 + TRIA_SHEAR_STAB h^2 / D_m`` (h longest edge,
  ``D_m = (D11 + D22)/2``), their ``alpha = 0.1`` for an isotropic plate.
* Drilling rotation R3 (about the element normal): not part of the shell
  kinematics; a penalty ``0.5 * drill * A66 * integral (R3 - omega)^2 dA`` with
  ``omega = (v,x - u,y) / 2`` (the Hughes-Brezzi functional used as NASTRAN's
  K6ROT penalty) makes flat assemblies non-singular without stiffening rigid
  rotations. Default ``drill = 1e-4`` (= NASTRAN's K6ROT = 100 times 1e-6);
  ``A66`` (at the element-mean thickness) is replaced by ``12 D66 / area`` for
  bending-only sections.
* Mass: consistent (COUPMASS) from the bilinear/linear shape functions, or
  row-sum lumped; translational ``rho t + NSM``, rotary ``rho t^3 / 12`` about
  the in-plane axes, no drilling inertia (the eigen solver must accept massless
  R3 DOF, as NASTRAN's). ZOFFS moves the reference plane: ``B' = B + z0 A``,
  ``D' = D + 2 z0 B + z0^2 A`` and the mass gets its first and second moments.
* Corner thicknesses (CQUAD4/CTRIA3 T1..T4) are interpolated (``r = t / T``) to each
  integration point. CQUAD4: membrane ``A r``, coupling ``B r^2``, normal-curvature
  bending ``D r^3`` and mass ``rho T r + NSM`` there; the centre terms (twist, residual
  bending flexibility) and the transverse shear ``Gs`` use the centre value ``rm`` (the
  mean of the corner ratios). The interpolated mass is NASTRAN's: it reproduces the
  ha145e f06 generalized masses of NASTRAN's own eigenvectors to 0.04 % (element-mean
  thickness: up to 2.8 % off). CTRIA3: membrane and mass at the point (mass exactly
  integrated), bending and shear at ``rm``.

Element coordinate system (as NASTRAN's): CQUAD4 ``z`` along ``d13 x d24`` (the
diagonals), ``x`` along the bisector of the diagonals
(``unit(G3 - G1) + unit(G2 - G4)``), ``y = z x x``. CTRIA3 ``x`` along G1 -> G2, ``z`` along
``(G2 - G1) x (G3 - G1)``. A warped CQUAD4 is formed on the mean plane and joined to
its grids by rigid links (``u_p = u + theta x (p - x)``), which keeps rigid-body
motions stress-free; its mass stays at the grids. The material angle THETA (degrees,
as on the card) is measured from the G1 -> G2 side; MCID is turned into THETA by
:func:`mcid_theta`.

All matrices are returned in GLOBAL (basic) coordinates, DOF ordered
``[T1, T2, T3, R1, R2, R3]`` node by node.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from flutterrisk.errors import DeckError, InputError
from flutterrisk.io.material_cards import Mat1, Mat2, Mat8, Material, PShell
from flutterrisk.structures.fe import _shell_kernels as _k

__all__ = [
    "DRILL_FACTOR",
    "RIGID_SHEAR_FACTOR",
    "TRIA_SHEAR_STAB",
    "ShellSection",
    "mat8_plane_stress",
    "mcid_theta",
    "quad4_matrices",
    "quad4_matrices_batch",
    "rotate_section",
    "shell_section",
    "shell_section_arrays",
    "tria3_matrices",
    "tria3_matrices_batch",
]

#: Drilling penalty factor (times A66): NASTRAN's default K6ROT = 100 times 1e-6.
DRILL_FACTOR = 1.0e-4
#: Transverse shear stiffness used when NASTRAN means "no shear flexibility"
#: (MID3 blank, or MAT8 with blank G1Z/G2Z): ``Gs = RIGID_SHEAR_FACTOR * 12 D / T^2``,
#: i.e. a shear stiffness that many times the bending stiffness of one thickness. The
#: frequency change vs truly rigid shear is ~ (pi t / wavelength)^2 / (12 * factor), below
#: 1e-4 for wavelengths over 3 thicknesses, while the conditioning of K stays moderate.
RIGID_SHEAR_FACTOR = 1.0e2
#: CTRIA3 shear stabilisation (Lyly, Stenberg & Vihinen 1993), see the module notes.
TRIA_SHEAR_STAB = 0.03


def _z33() -> np.ndarray:
    return np.zeros((3, 3))


@dataclass(frozen=True)
class ShellSection:
    """Through-thickness resultant stiffness and inertia of a shell property.

    Attributes
    ----------
    a, b, d : ndarray (3, 3)
        Membrane [force/length], coupling [force], bending [force*length] stiffness,
        ``[N; M] = [[A, B], [B, D]] [eps; kappa]``, engineering shear strain.
    gs : ndarray (2, 2)
        Transverse shear stiffness [force/length], order ``[xz, yz]``, TS/T included.
    t : float
        Nominal (PSHELL) thickness T [length]; corner thicknesses scale from it.
    mass_area : float
        ``rho T + NSM`` [mass/area].
    nsm : float
        Non-structural mass per area (part of ``mass_area`` that does not scale
        with the corner thicknesses).
    rot_inertia : float
        Rotary inertia per area ``rho T^3 / 12`` [mass].
    theta : float
        Angle [deg] by which the matrices were already rotated: the material
        1-axis lies at ``theta`` from the x axis of the frame the matrices are in.
    pid : int or None
        PSHELL id, for messages.
    t_given : bool
        False when PSHELL T is blank: the matrices are then for the reference
        thickness ``t = 1`` and every element must give absolute corner thicknesses.
    """

    a: np.ndarray = field(default_factory=_z33)
    b: np.ndarray = field(default_factory=_z33)
    d: np.ndarray = field(default_factory=_z33)
    gs: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    t: float = 1.0
    mass_area: float = 0.0
    nsm: float = 0.0
    rot_inertia: float = 0.0
    theta: float = 0.0
    pid: int | None = None
    t_given: bool = True

    @property
    def structural_mass_area(self) -> float:
        """``rho T`` [mass/area] (scales with the corner thicknesses)."""
        return self.mass_area - self.nsm


def _rot_plane(q: np.ndarray, theta_deg: float) -> np.ndarray:
    out = np.empty((3, 3))
    t = np.radians(theta_deg)
    _k._rotate_plane(np.ascontiguousarray(q, dtype=float), np.cos(t), np.sin(t), out)
    return out


def _rot_shear(g: np.ndarray, theta_deg: float) -> np.ndarray:
    out = np.empty((2, 2))
    t = np.radians(theta_deg)
    _k._rotate_shear(np.ascontiguousarray(g, dtype=float), np.cos(t), np.sin(t), out)
    return out


def rotate_section(section: ShellSection, theta: float) -> ShellSection:
    """Express ``section`` in axes whose x is ``theta`` degrees clockwise of the current x.

    I.e. the material 1-axis ends up at ``section.theta + theta`` from the new x axis.

    Parameters
    ----------
    section : ShellSection
        The section.
    theta : float
        The rotation [deg].

    Returns
    -------
    ShellSection
        A new section: ``a``, ``b``, ``d``, ``gs`` rotated, ``theta`` increased by
        ``theta``, the rest unchanged.
    """
    return ShellSection(
        a=_rot_plane(section.a, theta),
        b=_rot_plane(section.b, theta),
        d=_rot_plane(section.d, theta),
        gs=_rot_shear(section.gs, theta),
        t=section.t,
        mass_area=section.mass_area,
        nsm=section.nsm,
        rot_inertia=section.rot_inertia,
        theta=section.theta + theta,
        pid=section.pid,
        t_given=section.t_given,
    )


def _material(
    materials: Mapping[int, Material], mid: int, pid: int, fld: str
) -> Material:
    try:
        mat = materials[mid]
    except KeyError:
        raise DeckError(
            f"material {mid} referenced by {fld} is not defined (no MAT1/MAT2/MAT8 {mid})",
            card="PSHELL",
            card_id=pid,
            field=fld,
        ) from None
    if not isinstance(mat, (Mat1, Mat2, Mat8)):
        raise DeckError(
            f"material {mid} referenced by {fld} is a {type(mat).__name__}; "
            "PSHELL needs MAT1, MAT2 or MAT8",
            card="PSHELL",
            card_id=pid,
            field=fld,
        )
    return mat


def _present(mid: int | None) -> bool:
    return mid is not None and mid > 0


def _finite(arr: np.ndarray, what: str, mid: int) -> np.ndarray:
    arr = np.asarray(arr, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise DeckError(f"non-finite {what}: {arr.tolist()}", card="MAT", card_id=mid)
    return arr


def _section_thickness(pshell: PShell) -> tuple[float, bool]:
    """(T, whether T was given): a blank or zero T is the reference thickness 1 (the
    elements give T1..T4, as NASTRAN); a given T must be finite and > 0."""
    t = pshell.t
    t_given = not (t is None or t == 0.0)
    if not t_given:
        t = 1.0  # T blank: reference thickness; the elements give T1..T4 (NASTRAN)
    if not np.isfinite(t) or t <= 0.0:
        raise DeckError(f"thickness T must be > 0 or blank, got {t!r}", "PSHELL",
                        pshell.pid, "T")
    return float(t), t_given


def _transverse_shear(pshell: PShell, materials: Mapping[int, Material], t: float,
                      d: np.ndarray) -> np.ndarray:
    """Gs = (TS/T) T G3 from MID3; MID3 blank, or a MAT8 with blank G1Z/G2Z, means no
    shear flexibility: the stiff ``RIGID_SHEAR_FACTOR * 12 D / T^2``."""
    pid = pshell.pid
    if _present(pshell.mid3):
        assert pshell.mid3 is not None
        tsr = pshell.ts_ratio
        if tsr is None or not np.isfinite(tsr) or tsr <= 0.0:
            raise DeckError(f"TS/T must be > 0, got {tsr!r}", "PSHELL", pid, "TS/T")
        m3 = _material(materials, pshell.mid3, pid, "MID3")
        if not (isinstance(m3, Mat8) and not (m3.g1z and m3.g2z)):
            return tsr * t * _finite(m3.transverse_shear(), "transverse shear", m3.mid)
        # MAT8 with blank G1Z/G2Z: no shear flexibility
    dm = 0.5 * (d[0, 0] + d[1, 1])
    return RIGID_SHEAR_FACTOR * 12.0 * dm / t**2 * np.eye(2)


def _bending(pshell: PShell, materials: Mapping[int, Material],
             t: float) -> tuple[np.ndarray, np.ndarray, float]:
    """(D, Gs, RHO of MID2) of a PSHELL with MID2: ``D = (12I/T^3) T^3/12 G2``."""
    assert pshell.mid2 is not None
    pid = pshell.pid
    ratio = pshell.bending_ratio
    if ratio is None or not np.isfinite(ratio) or ratio < 0.0:
        raise DeckError(f"12I/T^3 must be >= 0, got {ratio!r}", "PSHELL", pid, "12I/T**3")
    m2 = _material(materials, pshell.mid2, pid, "MID2")
    d = ratio * t**3 / 12.0 * _finite(m2.plane_stress(), "plane-stress matrix", m2.mid)
    return d, _transverse_shear(pshell, materials, t, d), m2.rho


def _check_section_mids(pshell: PShell) -> None:
    """MID2 < 0 (plane strain) is refused, and MID1 or MID2 must be given."""
    if pshell.mid2 is not None and pshell.mid2 < 0:
        raise DeckError(
            f"MID2 = {pshell.mid2} (plane strain) is not supported", "PSHELL", pshell.pid,
            "MID2"
        )
    if not (_present(pshell.mid1) or _present(pshell.mid2)):
        raise DeckError("neither MID1 (membrane) nor MID2 (bending) given", "PSHELL",
                        pshell.pid)


def shell_section(
    pshell: PShell, materials: Mapping[int, Material], theta: float = 0.0
) -> ShellSection:
    """Resultant stiffness of a PSHELL with NASTRAN's MID1..MID4 semantics.

    Parameters
    ----------
    pshell : PShell
        The property card. MID1 membrane (``A = T G1``), MID2 bending
        (``D = (12I/T^3) T^3/12 G2``), MID3 transverse shear (``Gs = (TS/T) T G3``),
        MID4 membrane-bending coupling (``B = T^2 G4``); blank/0 = absent.
        MID3 blank with MID2 given means no transverse shear flexibility
        (Kirchhoff): a stiff shear ``RIGID_SHEAR_FACTOR * 12 D / T^2`` is used.
    materials : mapping of int to Mat1, Mat2 or Mat8
        Materials by MID.
    theta : float, optional
        Rotate the result by this angle [deg] (see :func:`rotate_section`); the
        default 0 keeps the matrices in the material axes, and the element
        routines rotate them by the element's THETA.

    Returns
    -------
    ShellSection

    Raises
    ------
    DeckError
        Non-positive T, missing material, negative 12I/T^3 or TS/T, MID4 without
        MID1 and MID2, no membrane and no bending material.
    """
    pid = pshell.pid
    t, t_given = _section_thickness(pshell)
    _check_section_mids(pshell)
    has1, has2, has4 = _present(pshell.mid1), _present(pshell.mid2), _present(pshell.mid4)
    a = np.zeros((3, 3))
    b = np.zeros((3, 3))
    d = np.zeros((3, 3))
    gs = np.zeros((2, 2))
    rho = 0.0
    if has1:
        assert pshell.mid1 is not None
        m1 = _material(materials, pshell.mid1, pid, "MID1")
        a = t * _finite(m1.plane_stress(), "plane-stress matrix", m1.mid)
        rho = m1.rho
    if has2:
        d, gs, rho2 = _bending(pshell, materials, t)
        if not has1:
            rho = rho2
    if has4:
        assert pshell.mid4 is not None
        if not (has1 and has2):
            raise DeckError("MID4 (coupling) needs MID1 and MID2", "PSHELL", pid, "MID4")
        m4 = _material(materials, pshell.mid4, pid, "MID4")
        b = t**2 * _finite(m4.plane_stress(), "plane-stress matrix", m4.mid)
    nsm = float(pshell.nsm or 0.0)
    if not np.isfinite(nsm) or nsm < 0.0:
        raise DeckError(f"NSM must be >= 0, got {nsm!r}", "PSHELL", pid, "NSM")
    if rho < 0.0 or not np.isfinite(rho):
        raise DeckError(f"RHO must be >= 0, got {rho!r}", "MAT", pshell.mid1 or pshell.mid2)
    sec = ShellSection(
        a=a, b=b, d=d, gs=gs, t=float(t), mass_area=rho * t + nsm, nsm=nsm,
        rot_inertia=rho * t**3 / 12.0, theta=0.0, pid=pid, t_given=t_given,
    )
    return rotate_section(sec, theta) if theta else sec


# --------------------------------------------------------------------------- vectorised


def mat8_plane_stress(e1: np.ndarray, e2: np.ndarray, nu12: np.ndarray,
                      g12: np.ndarray) -> np.ndarray:
    """Reduced stiffness Q (ne, 3, 3) of many MAT8 cards (material axes).

    Parameters
    ----------
    e1, e2, nu12, g12 : array_like (ne,)
        MAT8 fields [force/area; -].

    Returns
    -------
    ndarray (ne, 3, 3)
        ``Q`` of each card [force/area], ``[sigma_1, sigma_2, tau_12]`` (engineering
        shear).

    Raises
    ------
    InputError
        Non-positive E1, E2, G12 or ``nu12^2 E2 / E1 >= 1``.
    """
    e1, e2, nu12, g12 = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                              for x in (e1, e2, nu12, g12)))
    if np.any(~np.isfinite(e1 + e2 + nu12 + g12)) or np.any(e1 <= 0) or np.any(e2 <= 0) \
            or np.any(g12 <= 0):
        raise InputError("MAT8 E1, E2, G12 must be finite and > 0")
    den = 1.0 - nu12**2 * e2 / e1
    if np.any(den <= 0):
        raise InputError("MAT8: nu12^2 E2 / E1 must be < 1")
    q = np.zeros((*e1.shape, 3, 3))
    q[..., 0, 0] = e1 / den
    q[..., 1, 1] = e2 / den
    q[..., 0, 1] = q[..., 1, 0] = nu12 * e2 / den
    q[..., 2, 2] = g12
    return q


def shell_section_arrays(
    t: np.ndarray,
    g_membrane: np.ndarray | None,
    g_bending: np.ndarray | None = None,
    g_shear: np.ndarray | None = None,
    g_coupling: np.ndarray | None = None,
    *,
    bending_ratio: np.ndarray | float = 1.0,
    ts_ratio: np.ndarray | float = 0.833333,
    rho: np.ndarray | float = 0.0,
    nsm: np.ndarray | float = 0.0,
) -> dict[str, np.ndarray]:
    """PSHELL resultants of many elements at once (NASTRAN MID1..MID4 semantics).

    The vectorised counterpart of :func:`shell_section` for Monte Carlo variants
    (every element its own T and material matrices); the result feeds
    :func:`quad4_matrices_batch` / :func:`tria3_matrices_batch` directly
    (``**result``).

    Parameters
    ----------
    t : array_like (ne,)
        PSHELL T [length], > 0.
    g_membrane : ndarray (ne, 3, 3) or None
        MID1 plane-stress matrix in the material axes (None: no membrane).
    g_bending : ndarray (ne, 3, 3) or None
        MID2 matrix (None: no bending).
    g_shear : ndarray (ne, 2, 2) or None
        MID3 transverse shear matrix; None with bending = rigid shear, as MID3 blank.
    g_coupling : ndarray (ne, 3, 3) or None
        MID4 matrix (``B = T^2 G4``).
    bending_ratio, ts_ratio : array_like (ne,) or float
        12I/T^3 and TS/T.
    rho, nsm : array_like (ne,) or float
        Density of MID1 (of MID2 without membrane) and NSM.

    Returns
    -------
    dict
        ``a, b, d, gs, mass_area, nsm, rot_inertia`` arrays.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    ne = t.shape[0]
    if np.any(~np.isfinite(t)) or np.any(t <= 0):
        raise InputError("PSHELL T must be finite and > 0 for every element")
    if g_membrane is None and g_bending is None:
        raise InputError("neither a membrane nor a bending material given")

    def mats(g: np.ndarray | None, shape: tuple[int, ...], name: str) -> np.ndarray | None:
        if g is None:
            return None
        g = np.asarray(g, dtype=float)
        g = np.broadcast_to(g, (ne, *shape))
        if not np.all(np.isfinite(g)):
            raise InputError(f"{name} has non-finite entries")
        return g

    gm = mats(g_membrane, (3, 3), "g_membrane")
    gb = mats(g_bending, (3, 3), "g_bending")
    gsh = mats(g_shear, (2, 2), "g_shear")
    gc = mats(g_coupling, (3, 3), "g_coupling")
    br = np.broadcast_to(np.asarray(bending_ratio, dtype=float), (ne,))
    tsr = np.broadcast_to(np.asarray(ts_ratio, dtype=float), (ne,))
    rho_ = np.broadcast_to(np.asarray(rho, dtype=float), (ne,))
    nsm_ = np.broadcast_to(np.asarray(nsm, dtype=float), (ne,))
    if np.any(br < 0) or np.any(tsr <= 0) or np.any(rho_ < 0) or np.any(nsm_ < 0):
        raise InputError("12I/T^3 >= 0, TS/T > 0, RHO >= 0 and NSM >= 0 are required")
    a = np.zeros((ne, 3, 3)) if gm is None else t[:, None, None] * gm
    d = np.zeros((ne, 3, 3)) if gb is None else (br * t**3 / 12.0)[:, None, None] * gb
    if gb is None:
        gs = np.zeros((ne, 2, 2))
    elif gsh is None:
        dm = 0.5 * (d[:, 0, 0] + d[:, 1, 1])
        gs = (RIGID_SHEAR_FACTOR * 12.0 * dm / t**2)[:, None, None] * np.eye(2)
    else:
        gs = (tsr * t)[:, None, None] * gsh
    if gc is not None and (gm is None or gb is None):
        raise InputError("a coupling (MID4) material needs membrane and bending materials")
    b = np.zeros((ne, 3, 3)) if gc is None else (t**2)[:, None, None] * gc
    return {
        "a": a, "b": b, "d": d, "gs": gs,
        "mass_area": rho_ * t + nsm_, "nsm": np.array(nsm_),
        "rot_inertia": rho_ * t**3 / 12.0,
    }


# --------------------------------------------------------------------------- geometry


def _check_xyz(xyz: np.ndarray, nn: int, what: str) -> np.ndarray:
    arr = np.asarray(xyz, dtype=float)
    if arr.shape != (nn, 3):
        raise InputError(f"{what}: xyz must have shape ({nn}, 3), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{what}: non-finite grid coordinates {arr.tolist()}")
    return np.ascontiguousarray(arr)


def _tratio(
    thickness: np.ndarray | None, section: ShellSection, nn: int, what: str,
    flag_relative: bool
) -> np.ndarray:
    t = section.t
    if not section.t_given and (thickness is None or flag_relative):
        raise InputError(f"{what}: PSHELL {section.pid} has T blank, so absolute corner "
                         "thicknesses T1..Tn (TFLAG 0) are required")
    if thickness is None:
        return np.ones(nn)
    ti = np.asarray(thickness, dtype=float)
    if ti.shape != (nn,):
        raise InputError(f"{what}: corner thicknesses must have shape ({nn},), got {ti.shape}")
    if not np.all(np.isfinite(ti)) or np.any(ti < 0.0) or not np.any(ti > 0.0):
        raise InputError(f"{what}: corner thicknesses T1..T{nn} must be >= 0, not all 0: {ti}")
    return ti.copy() if flag_relative else ti / t


_STATUS = {
    1: "degenerate geometry (zero area or coincident grids)",
    2: "non-positive Jacobian: grids not ordered around the perimeter or interior angle >= 180",
    3: "non-positive interpolated thickness",
}


def _message(status: int) -> str:
    if 10 <= status < 14:
        return (f"interior angle at G{status - 9} is >= 180 deg, the grids are not ordered "
                "around the perimeter, or two grids coincide")
    return _STATUS.get(status, f"element kernel status {status}")


def _fail(status: int, card: str, eid: int | None) -> None:
    raise DeckError(_message(status), card, eid)


def _section_arrays(section: ShellSection) -> tuple[np.ndarray, ...]:
    return (
        np.ascontiguousarray(section.a, dtype=float),
        np.ascontiguousarray(section.b, dtype=float),
        np.ascontiguousarray(section.d, dtype=float),
        np.ascontiguousarray(section.gs, dtype=float),
    )


def quad4_matrices(
    xyz: np.ndarray,
    section: ShellSection,
    theta: float = 0.0,
    zoffs: float = 0.0,
    lumped: bool = False,
    thickness: np.ndarray | None = None,
    tflag_relative: bool = False,
    drill: float = DRILL_FACTOR,
    eid: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass of one CQUAD4 (MITC4 + residual bending flexibility), global axes.

    Parameters
    ----------
    xyz : ndarray (4, 3)
        Basic coordinates of G1..G4 [length].
    section : ShellSection
        From :func:`shell_section` (matrices in the material axes, or pre-rotated).
    theta : float, optional
        Material angle [deg] from the G1 -> G2 side (CQUAD4 THETA); see
        :func:`mcid_theta` for MCID.
    zoffs : float, optional
        ZOFFS [length]: offset of the reference plane from the grids along +z_elem.
    lumped : bool, optional
        Row-sum lumped mass instead of consistent (COUPMASS) mass.
    thickness : ndarray (4,), optional
        Corner thicknesses T1..T4 (absolute, or fractions of T if ``tflag_relative``);
        default: T everywhere.
    tflag_relative : bool, optional
        TFLAG = 1 semantics for ``thickness``.
    drill : float, optional
        Drilling penalty factor (times A66), default :data:`DRILL_FACTOR`.
    eid : int, optional
        Element id, for error messages.

    Returns
    -------
    K, M : ndarray (24, 24)
        Global stiffness and mass, DOF ``[T1, T2, T3, R1, R2, R3]`` per grid.

    Raises
    ------
    DeckError
        Degenerate or badly ordered element, bad thicknesses.
    """
    xyz = _check_xyz(xyz, 4, f"CQUAD4 {eid}")
    try:
        tr = _tratio(thickness, section, 4, f"CQUAD4 {eid}", tflag_relative)
    except InputError as exc:
        raise DeckError(str(exc), "CQUAD4", eid, "T1..T4") from None
    a, b, d, gs = _section_arrays(section)
    k = np.empty((24, 24))
    m = np.empty((24, 24))
    st = _k.quad4_kernel(
        xyz, a, b, d, gs, float(section.structural_mass_area), float(section.nsm),
        float(section.rot_inertia), tr, float(zoffs), float(theta), float(drill),
        bool(lumped), k, m,
    )
    if st:
        _fail(int(st), "CQUAD4", eid)
    return k, m


def tria3_matrices(
    xyz: np.ndarray,
    section: ShellSection,
    theta: float = 0.0,
    zoffs: float = 0.0,
    lumped: bool = False,
    thickness: np.ndarray | None = None,
    tflag_relative: bool = False,
    drill: float = DRILL_FACTOR,
    eid: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass of one CTRIA3 (MITC3 + CST) in global coordinates.

    Same parameters as :func:`quad4_matrices` with three grids; THETA is measured
    from G1 -> G2, which is also the element x axis.

    Parameters
    ----------
    xyz : ndarray (3, 3)
        Basic coordinates of G1..G3 [length].
    section : ShellSection
        From :func:`shell_section`.
    theta : float, optional
        Material angle [deg] from G1 -> G2.
    zoffs : float, optional
        ZOFFS [length].
    lumped : bool, optional
        Row-sum lumped mass instead of consistent mass.
    thickness : ndarray (3,), optional
        Corner thicknesses T1..T3 (absolute, or fractions of T if ``tflag_relative``).
    tflag_relative : bool, optional
        TFLAG = 1 semantics for ``thickness``.
    drill : float, optional
        Drilling penalty factor (times A66).
    eid : int, optional
        Element id, for error messages.

    Returns
    -------
    K, M : ndarray (18, 18)
        Global stiffness and mass, DOF ``[T1, T2, T3, R1, R2, R3]`` per grid.
    """
    xyz = _check_xyz(xyz, 3, f"CTRIA3 {eid}")
    try:
        tr = _tratio(thickness, section, 3, f"CTRIA3 {eid}", tflag_relative)
    except InputError as exc:
        raise DeckError(str(exc), "CTRIA3", eid, "T1..T3") from None
    a, b, d, gs = _section_arrays(section)
    k = np.empty((18, 18))
    m = np.empty((18, 18))
    st = _k.tria3_kernel(
        xyz, a, b, d, gs, float(section.structural_mass_area), float(section.nsm),
        float(section.rot_inertia), tr, float(zoffs), float(theta), float(drill),
        bool(lumped), k, m, TRIA_SHEAR_STAB,
    )
    if st:
        _fail(int(st), "CTRIA3", eid)
    return k, m


# --------------------------------------------------------------------------- batch


def _batch_arg(x: np.ndarray | float | None, shape: tuple[int, ...], name: str,
               default: float) -> np.ndarray:
    if x is None:
        return np.full(shape, default)
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0:
        return np.full(shape, float(arr))
    if arr.shape != shape:
        raise InputError(f"{name} must have shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"{name} has non-finite entries")
    return np.ascontiguousarray(arr)


def _batch(
    nn: int, card: str, xyz: np.ndarray, a: np.ndarray, b: np.ndarray, d: np.ndarray,
    gs: np.ndarray, mass_area: np.ndarray, theta: np.ndarray | float | None,
    nsm: np.ndarray | float | None, rot_inertia: np.ndarray | float | None,
    thickness_ratio: np.ndarray | None, zoffs: np.ndarray | float | None,
    lumped: bool, drill: float, eids: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray]:
    xyz = np.asarray(xyz, dtype=float)
    if xyz.ndim != 3 or xyz.shape[1:] != (nn, 3):
        raise InputError(f"xyz must have shape (ne, {nn}, 3), got {xyz.shape}")
    ne = xyz.shape[0]
    if not np.all(np.isfinite(xyz)):
        raise InputError("xyz has non-finite entries")
    xyz = np.ascontiguousarray(xyz)
    ab, bb, db = (_batch_arg(arr, (ne, 3, 3), name, 0.0)
                  for name, arr in (("a", a), ("b", b), ("d", d)))
    gsb = _batch_arg(gs, (ne, 2, 2), "gs", 0.0)
    ma = _batch_arg(mass_area, (ne,), "mass_area", 0.0)
    ns = _batch_arg(nsm, (ne,), "nsm", 0.0)
    ir = _batch_arg(rot_inertia, (ne,), "rot_inertia", 0.0)
    th = _batch_arg(theta, (ne,), "theta", 0.0)
    z0 = _batch_arg(zoffs, (ne,), "zoffs", 0.0)
    tr = _batch_arg(thickness_ratio, (ne, nn), "thickness_ratio", 1.0)
    if np.any(ma < ns) or np.any(ns < 0.0) or np.any(ir < 0.0):
        raise InputError("mass_area must be >= nsm >= 0 and rot_inertia >= 0")
    k = np.empty((ne, 6 * nn, 6 * nn))
    m = np.empty((ne, 6 * nn, 6 * nn))
    if nn == 4:
        status = _k.quad4_batch_kernel(xyz, ab, bb, db, gsb, ma - ns, ns, ir, tr, z0, th,
                                       float(drill), bool(lumped), k, m)
    else:
        status = _k.tria3_batch_kernel(xyz, ab, bb, db, gsb, ma - ns, ns, ir, tr, z0, th,
                                       float(drill), bool(lumped), k, m, TRIA_SHEAR_STAB)
    bad = np.flatnonzero(status)
    if bad.size:
        i = int(bad[0])
        eid = int(eids[i]) if eids is not None else None
        msg = _message(int(status[i]))
        where = f"element index {i}" if eid is None else f"{card} {eid}"
        raise DeckError(f"{msg} ({bad.size} bad element(s), first: {where})", card, eid)
    return k, m


def quad4_matrices_batch(
    xyz: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    d: np.ndarray,
    gs: np.ndarray,
    mass_area: np.ndarray,
    theta: np.ndarray | float | None = None,
    *,
    nsm: np.ndarray | float | None = None,
    rot_inertia: np.ndarray | float | None = None,
    thickness_ratio: np.ndarray | None = None,
    zoffs: np.ndarray | float | None = None,
    lumped: bool = False,
    drill: float = DRILL_FACTOR,
    eids: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and mass of many CQUAD4 at once (numba loop, no Python per element).

    Parameters
    ----------
    xyz : ndarray (ne, 4, 3)
        Grid coordinates.
    a, b, d : ndarray (ne, 3, 3)
        Section matrices in the material axes (``ShellSection.a`` etc.).
    gs : ndarray (ne, 2, 2)
        Transverse shear stiffness.
    mass_area : ndarray (ne,)
        ``rho T + NSM`` per element [mass/area].
    theta : ndarray (ne,) or float, optional
        Material angle [deg] from G1 -> G2.
    nsm : ndarray (ne,) or float, optional
        Part of ``mass_area`` that is non-structural (not scaled by thickness).
    rot_inertia : ndarray (ne,) or float, optional
        Rotary inertia per area; default 0.
    thickness_ratio : ndarray (ne, 4), optional
        Corner thickness / T; default 1.
    zoffs : ndarray (ne,) or float, optional
        ZOFFS per element.
    lumped, drill
        As in :func:`quad4_matrices`.
    eids : ndarray (ne,), optional
        Element ids for messages.

    Returns
    -------
    K, M : ndarray (ne, 24, 24)
        Global matrices. The geometry checks of :func:`quad4_matrices` reduce
        here to the kernel's Jacobian and area checks.
    """
    return _batch(4, "CQUAD4", xyz, a, b, d, gs, mass_area, theta, nsm, rot_inertia,
                  thickness_ratio, zoffs, lumped, drill, eids)


def tria3_matrices_batch(
    xyz: np.ndarray,
    a: np.ndarray,
    b: np.ndarray,
    d: np.ndarray,
    gs: np.ndarray,
    mass_area: np.ndarray,
    theta: np.ndarray | float | None = None,
    *,
    nsm: np.ndarray | float | None = None,
    rot_inertia: np.ndarray | float | None = None,
    thickness_ratio: np.ndarray | None = None,
    zoffs: np.ndarray | float | None = None,
    lumped: bool = False,
    drill: float = DRILL_FACTOR,
    eids: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Batch CTRIA3: as :func:`quad4_matrices_batch` with ``xyz (ne, 3, 3)``, out (ne, 18, 18).

    Parameters
    ----------
    xyz : ndarray (ne, 3, 3)
        Grid coordinates.
    a, b, d : ndarray (ne, 3, 3)
        Section matrices in the material axes.
    gs : ndarray (ne, 2, 2)
        Transverse shear stiffness.
    mass_area : ndarray (ne,)
        ``rho T + NSM`` per element [mass/area].
    theta : ndarray (ne,) or float, optional
        Material angle [deg] from G1 -> G2.
    nsm : ndarray (ne,) or float, optional
        Part of ``mass_area`` that is non-structural.
    rot_inertia : ndarray (ne,) or float, optional
        Rotary inertia per area; default 0.
    thickness_ratio : ndarray (ne, 3), optional
        Corner thickness / T; default 1.
    zoffs : ndarray (ne,) or float, optional
        ZOFFS per element.
    lumped, drill
        As in :func:`quad4_matrices`.
    eids : ndarray (ne,), optional
        Element ids for messages.

    Returns
    -------
    K, M : ndarray (ne, 18, 18)
        Global matrices.
    """
    return _batch(3, "CTRIA3", xyz, a, b, d, gs, mass_area, theta, nsm, rot_inertia,
                  thickness_ratio, zoffs, lumped, drill, eids)


def mcid_theta(xyz: np.ndarray, axis: np.ndarray) -> float:
    """THETA [deg] equivalent to MCID: angle from G1 -> G2 to the projected axis.

    Parameters
    ----------
    xyz : ndarray (3 or 4, 3)
        Element grids (basic).
    axis : ndarray (3,)
        x axis of the material coordinate system MCID, in basic coordinates.

    Returns
    -------
    float
        THETA [deg].

    Raises
    ------
    InputError
        If the axis is parallel to the element normal.
    """
    xyz = np.asarray(xyz, dtype=float)
    nn = xyz.shape[0]
    lam = np.empty((3, 3))
    xl = np.empty(nn)
    yl = np.empty(nn)
    if _k._frame(np.ascontiguousarray(xyz), nn, lam, xl, yl) == 0.0:
        raise InputError("degenerate element: no normal for MCID projection")
    ax = lam @ np.asarray(axis, dtype=float)
    if np.hypot(ax[0], ax[1]) <= 1e-12 * np.linalg.norm(ax):
        raise InputError("MCID x axis is normal to the element; THETA undefined")
    side = np.arctan2(yl[1] - yl[0], xl[1] - xl[0])
    return float(np.degrees(np.arctan2(ax[1], ax[0]) - side))
