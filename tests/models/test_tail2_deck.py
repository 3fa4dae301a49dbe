"""tail-gen 2 (models/tail/tail2.bdf): generated, built as a structure (issue #10).

Checks: the shipped deck is the generator's output; the skins' equivalent MAT8 is the
classical-lamination-theory membrane stiffness of the stated laminate (checked
against :func:`flutterrisk.structures.fe.laminate.laminate_section` and the closed
form of a +-45 laminate); mass only in CONM2s; damage-zone widths in METHOD.md's
250-450 mm; bad ``--set`` values give errors naming the parameter.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from _scripts import load_tail_generator
from flutterrisk.io.deck_cards import PComp
from flutterrisk.io.material_cards import Mat8
from flutterrisk.settings import REPO_ROOT
from flutterrisk.structures.fe.laminate import laminate_section, rotate_plane_stress

TAIL = REPO_ROOT / "models" / "tail"


@pytest.fixture(scope="module")
def gen():
    return load_tail_generator()


@pytest.mark.parametrize(("version", "name"), [("1.1", "tail"), ("2", "tail2")])
def test_shipped_decks_are_the_generators_output(gen, tmp_path, version, name) -> None:
    """Both versions regenerate their shipped deck byte for byte, and their side file
    key for key and value for value: exactly, except the laminates' equivalent moduli
    (``laminates.*.e_x`` ..., tail-gen 2 only, not written to the deck), which come out
    of a LAPACK inverse and are held to the bound :func:`_moduli_rtol` derives from it.

    The exact values are inputs (``design``), values rounded to 6 decimals as in the
    deck (``centroids``, ``width``, ``mass_budget``) or IEEE products of inputs
    (``matched_point``: ``linspace`` ends exactly at its stop). The moduli differ in the last
    bit from the shipped file on another machine (2026-12-23, Python 3.11 / numpy 2.4
    and 3.12 / numpy 2.5 alike): skin E_x 45604340058.212975 against ...21297, 1 ulp
    (1.7e-16 relative), against a bound of 2.6e-13 for the skin's A."""
    deck, side = gen.generate(tmp_path, 1.0, name, version=version)
    assert deck.read_bytes() == (TAIL / f"{name}.bdf").read_bytes()
    got = json.loads(side.read_text())
    want = json.loads((TAIL / f"{name}_panels.json").read_text())
    rtol = {f".laminates.{lam}.{key}": _moduli_rtol(_membrane_a(want, lam))
            for lam in want.get("laminates", {}) for key in _MODULI}
    _assert_same_tree(got, want, "", rtol)


#: the laminate-equivalent values of ``laminate_equivalent`` computed from ``inv(A)``
_MODULI = ("e_x", "e_y", "g_xy", "nu_xy", "nu_yx")


def _membrane_a(side: dict, lam: str) -> np.ndarray:
    """``A / t`` of laminate ``lam`` of a side file, as ``laminate_equivalent`` builds it."""
    e1, e2, nu12, g12 = side["design"]["ply"]
    d = side["laminates"][lam]
    half = [(1, 0.5 * f, a) for a, f in zip(d["angles"], d["fractions"]) if f > 0]
    sec = laminate_section(PComp(1, tuple(half + half[::-1]), -0.5),
                           {1: Mat8(1, e1, e2, nu12, g12)})
    return np.asarray(sec.a / sec.thickness, dtype=float)


def _moduli_rtol(a: np.ndarray, ulp_a: float = 8.0, nu_min: float = 0.4) -> float:
    """Relative bound on the difference of a laminate's moduli between two machines.

    The moduli are ``1/inv[i, i]`` and ``-inv[0, 1]/inv[i, i]`` of ``inv = inv(A)``
    (LAPACK LU; its kernels and NumPy's SIMD ``sin``/``cos`` differ by CPU and version).
    To first order, per machine: ``A``'s entries carry ``ulp_a`` units of roundoff (the
    ply rotation's ``sin``/``cos``, up to 4 ulp in NumPy's SIMD loops, and the stack's
    products and sums); the LU inverse adds ``n`` (Higham, *Accuracy and Stability of
    Numerical Algorithms*, 2nd ed., section 14.1, with c_n taken as n), both amplified
    by ``kappa = cond_inf(A)`` in norm. An entry relative to itself costs another
    ``kappa`` (``inv[i, i] >= 1/A[i, i] >= 1/||A||`` for an SPD ``A``) and
    ``1/nu_min`` for ``inv[0, 1] = -nu inv[0, 0]`` (``nu`` 0.41-0.55 in the shipped
    laminates); a ratio adds two entries' errors and two machines double it:
    ``2 * 2 * (n + ulp_a) * kappa**2 / nu_min * eps``.
    """
    n = a.shape[0]
    kappa = float(np.linalg.cond(a, np.inf))
    return 2 * 2 * (n + ulp_a) * kappa**2 / min(1.0, nu_min) * float(np.finfo(float).eps)


def _assert_same_tree(got: object, want: object, where: str, rtol: dict[str, float]
                      ) -> None:
    if isinstance(want, dict):
        assert isinstance(got, dict) and list(got) == list(want), where
        for k, v in want.items():
            _assert_same_tree(got[k], v, f"{where}.{k}", rtol)
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), where
        for i, (g, w) in enumerate(zip(got, want, strict=True)):
            _assert_same_tree(g, w, f"{where}[{i}]", rtol)
    elif where in rtol:
        assert isinstance(got, float) and got == pytest.approx(want, rel=rtol[where], abs=0.0), \
            (where, got, want, rtol[where])
    else:
        assert type(got) is type(want) and got == want, (where, got, want)


def test_cli_version_switch(gen, tmp_path) -> None:
    assert gen.main(["--version", "1.1", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "tail.bdf").read_bytes() == (TAIL / "tail.bdf").read_bytes()
    assert gen.main(["--version", "2", "--out-dir", str(tmp_path)]) == 0
    assert (tmp_path / "tail2.bdf").read_bytes() == (TAIL / "tail2.bdf").read_bytes()


def test_equivalent_skin_mat8_reproduces_the_laminate(gen) -> None:
    """The deck's skin MAT8 (element x chordwise = laminate y) times t gives the A matrix
    of the PCOMP of the same plies, by the package's laminate code."""
    d = gen.TailDesign2()
    e1, e2, nu12, g12 = d.ply
    lam = gen.laminate_equivalent(d.skin_angles, d.skin_fractions, d.ply, "skin")
    t = 2.0e-3
    plies = [(1, f * t / 2, a) for a, f in zip(d.skin_angles, d.skin_fractions)]
    sec = laminate_section(PComp(1, tuple(plies + plies[::-1]), -t / 2),
                           {1: Mat8(1, e1, e2, nu12, g12)})
    eq = Mat8(2, lam["e_y"], lam["e_x"], lam["nu_yx"], lam["g_xy"]).plane_stress() * t
    # the equivalent is in element axes (x chordwise): turn the laminate's A by 90 deg
    a_elem = rotate_plane_stress(sec.a / t, 90.0) * t
    np.testing.assert_allclose(eq, a_elem, rtol=1e-9, atol=1e-6 * np.abs(a_elem).max())
    # the shipped deck's skin MAT8 carries these values; an 8-character field keeps 4
    # significant digits for a 2-digit exponent (2.594+10): relative error <= 5e-4
    text = (TAIL / "tail2.bdf").read_text().splitlines()
    mat8 = next(ln for ln in text if ln.startswith("MAT8"))
    vals = [_nastran_real(mat8[8 * k:8 * k + 8]) for k in (2, 3, 5)]
    np.testing.assert_allclose(vals, [lam["e_y"], lam["e_x"], lam["g_xy"]], rtol=5e-4)


def _nastran_real(field: str) -> float:
    f = field.strip()
    k = max(f.rfind("+"), f.rfind("-"))
    return float(f[:k] + "e" + f[k:]) if k > 0 else float(f)


def test_pm45_laminate_closed_form(gen) -> None:
    """A balanced +-45 laminate: G_xy = (Q11 + Q22 - 2 Q12) / 4 (Jones, Mechanics of
    Composite Materials, eq. 2.85 at 45 deg), E_x = E_y."""
    ply = (135e9, 9.5e9, 0.3, 5.0e9)
    lam = gen.laminate_equivalent((45.0, -45.0), (0.5, 0.5), ply, "web")
    q = Mat8(1, *ply).plane_stress()
    assert lam["g_xy"] == pytest.approx((q[0, 0] + q[1, 1] - 2 * q[0, 1]) / 4, rel=1e-12)
    assert lam["e_x"] == pytest.approx(lam["e_y"], rel=1e-12)


def test_skins_carry_torsion_in_shear_laminates(gen) -> None:
    """The skins are +-45-dominated (>= 50 % of the plies) and their shear modulus is
    several times the UD ply's G12."""
    d = gen.TailDesign2()
    frac45 = sum(f for a, f in zip(d.skin_angles, d.skin_fractions) if abs(abs(a) - 45) < 1)
    assert frac45 >= 0.5
    side = json.loads((TAIL / "tail2_panels.json").read_text())
    assert side["laminates"]["skin"]["g_xy"] > 3 * d.ply[3]


def test_mass_only_in_conm2_and_widths_in_range() -> None:
    side = json.loads((TAIL / "tail2_panels.json").read_text())
    text = (TAIL / "tail2.bdf").read_text().splitlines()
    rho_fields = []
    for ln in text:
        if ln.startswith("MAT8"):
            rho_fields.append(ln[64:72].strip())
        elif ln.startswith("MAT1"):
            rho_fields.append(ln[40:48].strip())
    assert rho_fields and set(rho_fields) == {"0."}
    w = np.asarray(side["damage_zone"]["width"])
    assert w.min() >= 0.25 and w.max() <= 0.45  # METHOD.md sec. 7: W = 250-450 mm
    assert side["speed_kind"] == "EAS"
    assert side["mass_budget"]["fin_structure_lumped"] > 0
    assert side["mass_budget"]["rudder_structure_lumped"] > 0


def test_skin_mass_split_moves_mass_into_mat8(gen, tmp_path) -> None:
    _, side = gen.generate(tmp_path, 0.5, "split", {"skin_mass_fraction": 1.0}, "2")
    _, side0 = gen.generate(tmp_path, 0.5, "nosplit", {}, "2")
    a = json.loads(side.read_text())["mass_budget"]
    b = json.loads(side0.read_text())["mass_budget"]
    assert a["fin_structure_lumped"] < 0.7 * b["fin_structure_lumped"]


@pytest.mark.parametrize(("setting", "message"), [
    ("no_such=1", "unknown design parameter 'no_such'"),
    ("t_box_root=-0.001", "t_box_root"),
    ("t_web_tip=0", "t_web_tip"),
    ("skin_angles=0,45,-45,95", "ply angle 95 deg outside [-90, 90]"),
    ("skin_fractions=0.2,0.3,0.3,0.1", "skin laminate does not close"),
    ("web_fractions=0.1,0.5,0.3,0.1", "web laminate is not balanced"),
    ("rear_spar=0.8", "spars outside the chord"),
    ("front_spar=-0.1", "spars outside the chord"),
    ("skin_mass_fraction=1.5", "skin_mass_fraction"),
    ("mach=1.2", "mach"),
])
def test_bad_set_values_are_named(gen, tmp_path, capsys, setting, message) -> None:
    with pytest.raises(SystemExit):
        gen.main(["--version", "2", "--out-dir", str(tmp_path), "--set", setting])
    assert message in capsys.readouterr().err


def test_isa_matched_line() -> None:
    """ISA: a0 = 340.29 m/s, a = 295.07 m/s above 11 km (ICAO Doc 7488 table values);
    the EAS of Mach M at sea level is M a0."""
    from flutterrisk.virtual_tests.matched import eas_at_sigma, isa_speed_of_sound, sigma_at_eas

    assert isa_speed_of_sound(1.0) == pytest.approx(340.294, abs=2e-3)
    assert isa_speed_of_sound(0.1) == pytest.approx(295.07, abs=1e-2)
    # 9000 m geometric (8987 m geopotential): rho 0.4671 kg/m^3, T 229.73 K, a 303.85 m/s
    assert isa_speed_of_sound(0.4671 / 1.225) == pytest.approx(303.85, abs=0.02)
    assert eas_at_sigma(1.0, 0.5) == pytest.approx(170.147, abs=1e-3)
    for v in (100.0, 250.0, 400.0):
        assert eas_at_sigma(sigma_at_eas(v, 0.89), 0.89) == pytest.approx(v, rel=1e-10)


def test_nominal_has_both_mechanisms_method_picture() -> None:
    """tail-gen 2 nominal: the torsion-rudder mechanism is critical, bending-torsion above.

    Reference values: the generator docstring's nominal (flutterrisk matched search at
    M 0.89, 2026-12-16): torsion_rudder 360.9 m/s EAS at 27.9 Hz, bending_torsion
    378.1 m/s EAS at 12.7 Hz; the matched search converges to eas_tol = 1e-3, hence
    rel 2e-3. METHOD.md sec. 6: the narrow second mechanism on the right of the main one.
    """
    import warnings

    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ev = TailEvaluator(TAIL / "tail2.bdf", seed=0)
        r = ev.evaluate_features(np.zeros(len(ev.field_model.feature_names)))
    assert r.mechanism_class == "torsion_rudder"
    v = r.class_flutter_speed
    assert v["torsion_rudder"] == pytest.approx(360.9, rel=2e-3)
    assert v["bending_torsion"] == pytest.approx(378.1, rel=2e-3)
    assert r.class_flutter_frequency["torsion_rudder"] == pytest.approx(27.9, abs=0.1)
    assert r.class_flutter_frequency["bending_torsion"] == pytest.approx(12.7, abs=0.1)
    assert r.flutter_speed / ev.v_dive == pytest.approx(1.949, abs=3e-3)  # margin: a result
    assert r.participation[0] < 0.5  # the fin bending mode is not what drives it
