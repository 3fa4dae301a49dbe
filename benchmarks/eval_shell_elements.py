"""Evaluation of shell elements (ours: CQUAD4 MITC4+RBF / MITC3; pyfe3d 0.11 Quad4/Tria3DSG).

Run: ``.venv/bin/python benchmarks/eval_shell_elements.py``. Prints the tables quoted in
docs/decisions/fe-shell-elements.md. References:
(a) simply supported square plate, Kirchhoff: omega_mn = pi^2 (m^2/a^2 + n^2/b^2) sqrt(D/(rho h))
    (Leissa 1969, NASA SP-160, eq. 4.20);
(b) cantilever square plate (CFFF), nu = 0.3, lambda = omega a^2 sqrt(rho h / D):
    3.492, 8.525, 21.43, 27.33, 31.11 (Leissa 1969, Table 4.48 / Leissa 1973 J. Sound Vib. 31);
(d) orthotropic SS plate: rho h omega^2 = pi^4 [D11 (m/a)^4 + 2 (D12 + 2 D66) (m n / a b)^2
    + D22 (n/b)^4] (Leissa 1969 eq. 11.5; Whitney);
(e) Mindlin SS plate (hard support), the 2x2 eigenproblem for mode (m, n) with
    k^2 = (m pi/a)^2 + (n pi/b)^2:  K = [[kGh k^2, kGh k^2], [kGh k^2, D k^4 + kGh k^2]],
    M = diag(rho h, rho h^3/12 k^2)  (Mindlin 1951; exact for SS hard edges).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import numpy as np

from flutterrisk.io.material_cards import Mat1, Mat8, PShell
from flutterrisk.structures.fe import _shell_reference as ref
from flutterrisk.structures.fe.shells import quad4_matrices, shell_section, tria3_matrices

E, NU, RHO = 70e9, 0.3, 2700.0


def pyfe3d_elements(sec, tria=False):
    """Element matrix function built on pyfe3d's Quad4 / Tria3DSG (drilling model default)."""
    from pyfe3d import DOF, INT, Quad4, Quad4Data, Quad4Probe, Tria3DSG, Tria3DSGData, Tria3DSGProbe
    from pyfe3d.shellprop import ShellProp

    prop = ShellProp()
    for nm, mat in (("A", sec.a), ("B", sec.b), ("D", sec.d)):
        for (i, j), key in (((0, 0), "11"), ((0, 1), "12"), ((0, 2), "16"), ((1, 1), "22"),
                            ((1, 2), "26"), ((2, 2), "66")):
            setattr(prop, nm + key, float(mat[i, j]))
    prop.A44 = float(sec.gs[1, 1])
    prop.A55 = float(sec.gs[0, 0])
    prop.A45 = float(sec.gs[0, 1])
    prop.h = sec.t
    prop.intrho = sec.mass_area
    prop.intrhoz = 0.0
    prop.intrhoz2 = sec.rot_inertia
    data = Tria3DSGData() if tria else Quad4Data()
    probe = Tria3DSGProbe() if tria else Quad4Probe()
    nn = 3 if tria else 4
    cls = Tria3DSG if tria else Quad4

    def fn(xyz):
        el = cls(probe)
        el.c1, el.c2, el.c3 = 0, DOF, 2 * DOF
        if not tria:
            el.c4 = 3 * DOF
        el.init_k_KC0 = 0
        el.init_k_M = 0
        x = np.ascontiguousarray(xyz, dtype=float).ravel()
        el.update_rotation_matrix(x)
        el.update_probe_xe(x)
        el.update_area()
        out = []
        for size, upd in ((data.KC0_SPARSE_SIZE, el.update_KC0), (data.M_SPARSE_SIZE, el.update_M)):
            r = np.zeros(size, INT)
            c = np.zeros(size, INT)
            v = np.zeros(size)
            upd(r, c, v, prop)
            mat = np.zeros((6 * nn, 6 * nn))
            np.add.at(mat, (r, c), v)
            out.append(mat)
        return out[0], out[1]

    return fn


def ours(sec, tria=False):
    if tria:
        return lambda x: tria3_matrices(x, sec)
    return lambda x: quad4_matrices(x, sec)


def iso_section(h):
    return shell_section(PShell(1, 1, h, 1, 1.0, 1), {1: Mat1(1, E, E / (2 * (1 + NU)), NU, RHO)})


def freqs(fn, a, b, n, bc, tria=False, skew=0.0, nmodes=6):
    xyz, conn = ref.plate_mesh(a, b, n, n, tria=tria, skew=skew)
    k, m = ref.assemble(xyz, conn, fn)
    return ref.modes(k, m, ref.plate_fixed_dofs(xyz, a, b, bc), nmodes)


def ss_exact(a, b, h, nmodes=6):
    d = E * h**3 / (12 * (1 - NU**2))
    om = sorted(np.pi**2 * (m**2 / a**2 + n**2 / b**2) * np.sqrt(d / (RHO * h))
                for m in range(1, 6) for n in range(1, 6))
    return np.array(om[:nmodes])


def mindlin_ss(a, b, h, m, n, kappa=0.833333):
    g = E / (2 * (1 + NU))
    d = E * h**3 / (12 * (1 - NU**2))
    k2 = (m * np.pi / a) ** 2 + (n * np.pi / b) ** 2
    kg = kappa * g * h
    kk = np.array([[kg * k2, kg * k2], [kg * k2, d * k2**2 + kg * k2]])
    mm = np.diag([RHO * h, RHO * h**3 / 12 * k2])
    import scipy.linalg as la

    return np.sqrt(la.eigh(kk, mm, eigvals_only=True)[0])


def cantilever(fn, skew=0.0, n=6):
    """MacNeal-Harder straight cantilever (L 6, h 0.2): tip deflection / 0.1081."""
    length, h = 6.0, 0.2
    xs = np.linspace(0, length, n + 1)
    top = xs + np.array([0.0] + [skew * (-1) ** i for i in range(1, n)] + [0.0])
    xyz = np.array([[x, 0, 0] for x in xs] + [[x, h, 0] for x in top])
    conn = [[i, i + 1, n + 2 + i, n + 1 + i] for i in range(n)]
    k = ref.assemble(xyz, conn, fn)[0].toarray()
    fixed = [6 * i + c for i in range(len(xyz)) for c in (2, 3, 4)]
    fixed += [0, 1, 6 * (n + 1), 6 * (n + 1) + 1]
    free = np.setdiff1d(np.arange(k.shape[0]), fixed)
    f = np.zeros(k.shape[0])
    f[6 * n + 1] = f[6 * (2 * n + 1) + 1] = 0.5
    u = np.zeros_like(f)
    u[free] = np.linalg.solve(k[np.ix_(free, free)], f[free])
    return 0.5 * (u[6 * n + 1] + u[6 * (2 * n + 1) + 1]) / 0.1081


def row(label, got, exact):
    err = 100 * (np.asarray(got) / np.asarray(exact) - 1)
    print(f"  {label:<28s}" + " ".join(f"{e:+7.2f}" for e in err))


def _ss_plate(a, b, h, sec):
    """(a) SS square plate."""
    print("(a) SS square plate a/h = 100, error % of modes 1..6 vs Kirchhoff closed form")
    ex = ss_exact(a, b, h)
    for n in (4, 8, 16):
        for name, fn, tria in (("ours CQUAD4", ours(sec), False),
                               ("pyfe3d Quad4", pyfe3d_elements(sec), False),
                               ("ours MITC3", ours(sec, True), True),
                               ("pyfe3d Tria3DSG", pyfe3d_elements(sec, True), True)):
            row(f"{name} {n}x{n}", freqs(fn, a, b, n, "ssss", tria), ex)
    print("    distorted mesh (skew 0.3), 8x8")
    for name, fn in (("ours CQUAD4", ours(sec)), ("pyfe3d Quad4", pyfe3d_elements(sec))):
        row(f"{name} 8x8 skew", freqs(fn, a, b, 8, "ssss", skew=0.3), ex)


def _cantilever_plate(a, b, h, sec):
    """(b) cantilever square plate CFFF."""
    print("(b) cantilever square plate CFFF, nu = 0.3, error % vs Leissa lambda")
    lam = np.array([3.492, 8.525, 21.43, 27.33, 31.11])
    d = E * h**3 / (12 * (1 - NU**2))
    ex_c = lam / a**2 * np.sqrt(d / (RHO * h))
    for n in (8, 16):
        for name, fn, tria in (("ours CQUAD4", ours(sec), False),
                               ("pyfe3d Quad4", pyfe3d_elements(sec), False),
                               ("ours MITC3", ours(sec, True), True),
                               ("pyfe3d Tria3DSG", pyfe3d_elements(sec, True), True)):
            row(f"{name} {n}x{n}", freqs(fn, a, b, n, "cfff", tria, nmodes=5), ex_c)


def _orthotropic_plate(a, b, h):
    """(d) orthotropic SS plate."""
    print("(d) orthotropic SS plate (MAT8 E1=140 GPa E2=10 G12=5 nu12=0.3, theta 0 and 90),"
          " error % modes 1..4; pyfe3d gets the same A, B, D from our section")
    mat8 = Mat8(8, 140e9, 10e9, 0.3, 5e9, 5e9, 3e9, 1600.0)
    for theta in (0.0, 90.0):
        s8 = shell_section(PShell(2, 8, h, 8, 1.0, 8), {8: mat8})
        s8r = shell_section(PShell(2, 8, h, 8, 1.0, 8), {8: mat8}, theta)
        dd = s8r.d
        om = sorted(np.pi**2 * np.sqrt((dd[0, 0] * (m / a) ** 4 + 2 * (dd[0, 1] + 2 * dd[2, 2])
                                        * (m * n / (a * b)) ** 2 + dd[1, 1] * (n / b) ** 4)
                                       / s8.mass_area) for m in range(1, 8) for n in range(1, 8))

        def fn_theta(x, sec8=s8, th=theta):
            return quad4_matrices(x, sec8, theta=th)

        row(f"ours CQUAD4 16x16 th={theta:.0f}", freqs(fn_theta, a, b, 16, "ssss", nmodes=4),
            om[:4])
        row(f"pyfe3d Quad4 16x16 th={theta:.0f}",
            freqs(pyfe3d_elements(s8r), a, b, 16, "ssss", nmodes=4), om[:4])


def _mindlin_plate(a, b):
    """(e) Mindlin SS plate, mode (1,1)."""
    print("(e) Mindlin SS plate, error % of mode (1,1) vs Mindlin closed form (hard SS)")
    for hh in (0.2, 0.1, 0.01, 0.001, 1e-4):
        s = iso_section(hh)
        ex1 = mindlin_ss(a, b, hh, 1, 1)
        res = []
        for i, fn in enumerate((ours(s), pyfe3d_elements(s), ours(s, True),
                                pyfe3d_elements(s, True))):
            res.append(freqs(fn, a, b, 8, "ssss", i >= 2, nmodes=1)[0])
        print(f"  a/h={a / hh:>7.0f}  CQUAD4 {100 * (res[0] / ex1 - 1):+7.2f}  pyfe3d Quad4 "
              f"{100 * (res[1] / ex1 - 1):+7.2f}  MITC3 {100 * (res[2] / ex1 - 1):+7.2f}  "
              f"pyfe3d Tria3DSG {100 * (res[3] / ex1 - 1):+7.2f}   (8x8)")


def _rigid_body_modes(sec, xyz):
    """Zero eigenvalues of a free distorted quad (6 rigid-body modes)."""
    print("free-element zero eigenvalues (rigid body modes; 6 expected), distorted quad")
    for name, fn in (("ours CQUAD4", ours(sec)), ("pyfe3d Quad4", pyfe3d_elements(sec))):
        ev = np.linalg.eigvalsh(fn(xyz)[0])
        print(f"  {name:<14s} {int(np.sum(ev < 1e-10 * ev[-1]))}")


def _membrane_cantilever():
    """(c) MacNeal-Harder straight cantilever."""
    print("(c) membrane: MacNeal-Harder straight cantilever, in-plane tip shear, 6 elements,"
          " tip deflection / 0.1081")
    msec = shell_section(PShell(1, 1, 0.1, 1, 1.0, 1), {1: Mat1(1, 1e7, 1e7 / 2.6, 0.3, 1.0)})
    for name, fn in (("ours MITC4+QM6", ours(msec)), ("pyfe3d Quad4", pyfe3d_elements(msec))):
        print(f"  {name:<16s} rectangular {cantilever(fn):.4f}  trapezoidal (45 deg) "
              f"{cantilever(fn, 0.1):.4f}")


def _ha145e():
    """(f) NASTRAN ha145e."""
    print("(f) NASTRAN ha145e (28 CQUAD4, tapered, 2 point supports, Guyan to T3): "
          "frequency error % vs f06 modes 1..4")
    import importlib.util

    from flutterrisk.settings import nastran_validation_file

    spec = importlib.util.spec_from_file_location(
        "test_shells", Path(__file__).parents[1] / "tests/structures/fe/test_shells.py")
    assert spec is not None and spec.loader is not None
    tmod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tmod)
    f06 = nastran_validation_file("ha145e", "ha145e.f06")

    def pf_thick(x, s, thickness=None):
        tm = float(np.mean(thickness)) if thickness is not None else s.t
        r = tm / s.t
        s2 = dataclasses.replace(s, a=s.a * r, d=s.d * r**3, gs=s.gs * r,
                                 mass_area=s.mass_area * r, rot_inertia=s.rot_inertia * r**3,
                                 t=tm)
        return pyfe3d_elements(s2)(x)

    for name, el in (("ours CQUAD4", quad4_matrices), ("pyfe3d Quad4", pf_thick)):
        with np.errstate(invalid="ignore"):
            got, nas, _, _ = tmod.ha145e_frequencies(f06, el)
        row(name, got, nas)
    chk = tmod.ha145e_vector_checks(f06)
    print("    NASTRAN's eigenvectors 1..4 in our matrices (ours CQUAD4), error %:")
    for lab, col in (("generalized mass", 0), ("generalized stiffness", 1),
                     ("recovered rotations (norm)", 2)):
        print(f"    {lab:<28s}" + " ".join(f"{100 * v:+7.2f}" for v in chk[:, col]))


def _timing(sec, xyz):
    """Element matrices per second (this machine)."""
    print("element matrices per second (K and M, one element per call, this shared machine)")
    for name, fn in (("ours quad4_matrices", ours(sec)),
                     ("pyfe3d Quad4 (+dense)", pyfe3d_elements(sec))):
        fn(xyz)
        t0 = time.perf_counter()
        for _ in range(2000):
            fn(xyz)
        print(f"  {name:<24s} {2000 / (time.perf_counter() - t0):9.0f} /s")


def main():
    a = b = 1.0
    h = 0.01
    sec = iso_section(h)
    xyz = np.array([[0, 0, 0], [1, 0, 0], [1.1, 1.2, 0], [0, 1, 0.0]])
    _ss_plate(a, b, h, sec)
    _cantilever_plate(a, b, h, sec)
    _orthotropic_plate(a, b, h)
    _mindlin_plate(a, b)
    _rigid_body_modes(sec, xyz)
    _membrane_cantilever()
    _ha145e()
    _timing(sec, xyz)


if __name__ == "__main__":
    main()
