"""Every flutter method of the registry on every shipped deck kind (issue 9).

Deck kinds: bah_plane_qhh.bdf subcase 2 (PK, speeds 30..450 m/s), two_mode_flutter
0012_flutter.bdf (PKNL, matched triples), pt145.bdf (KE, reduced frequencies). Each
(deck, method) either gives a flutter point consistent with the deck's own method and
with NASTRAN's f06, or is refused with an InputError naming the deck, the FLUTTER card,
its FLFACT and the method. References (parsed, the lines cited for the reader):

- bah_plane_qhh.f06:2174-2175 (SUBCASE 2, POINT 4, PK): g = -1.49e-3 at 392.07 m/s,
  +9.52e-3 at 406.55 m/s -> 394.03 m/s, 3.178 Hz by linear interpolation;
- 0012_flutter.f06:556 (POINT 2, PKNL): crossing at 149.29 m/s, 6.22 Hz, density
  ratio 0.4068 (issue 4's bracket 0.387-0.422 over both f06 files);
- pt145.f06:269-270 (POINT 2, KE): g = +1.09e-2 at k 0.1429 (6112.9 in/s),
  -1.72e-2 at k 0.1667 (5831.8 in/s) -> ~6004 in/s, ~140 Hz.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.aero.aic_cache import AICCache
from flutterrisk.cli import main
from flutterrisk.errors import InputError
from flutterrisk.flutter.conditions import K_MARGIN, reduced_frequency_range
from flutterrisk.flutter.methods import METHODS, method_names
from flutterrisk.io.f06 import flutter_crossings, read_flutter_summaries
from flutterrisk.problems.deck import DeckAnalysis, flutter_deck

DECKS = {
    "bah": ("bah_plane/bah_plane_qhh.bdf", 2),
    "two_mode": ("two_mode_flutter/0012_flutter.bdf", None),
    "pt145": ("pt145/pt145.bdf", None),
}

#: (deck, method) -> "flutter" or the refusal's message (regex)
_PKNL_REFUSAL = (r"0012_flutter\.bdf: FLUTTER 50 is PKNL \(FLFACT 53 lists matched "
                 r"\(density, Mach, velocity\) triples\); method '{m}' needs")
_KE_REFUSAL = (r"pt145\.bdf: FLUTTER 30 is KE \(FLFACT 3 lists reduced frequencies\); "
               r"method '{m}' needs")
EXPECT = {
    "bah": dict.fromkeys(METHODS, "flutter"),
    "two_mode": {m: "flutter" if m in ("pk", "pknl") else _PKNL_REFUSAL.format(m=m)
                 for m in METHODS},
    "pt145": {m: "flutter" if m in ("k", "ke") else _KE_REFUSAL.format(m=m)
              for m in METHODS},
}


@pytest.fixture(scope="module")
def analyses(nastran_dir):
    cache = AICCache()
    return {name: DeckAnalysis.from_file(nastran_dir / p, cache=cache)
            for name, (p, _) in DECKS.items()}


_SOLVED: dict[tuple[str, str | None], object] = {}


def _solve(da, deck, method):
    """The deck's flutter by ``method`` with default options (cached per module run:
    the state-space fit range, for one, is the solver's own choice, statespace.auto_fit)."""
    key = (deck, method)
    if key not in _SOLVED:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _SOLVED[key] = da.flutter(subcase=DECKS[deck][1], method=method)
    return _SOLVED[key]


def _first(points):
    """Lowest-speed flutter crossing (no solver reports zero-frequency ones as flutter)."""
    assert all(p.frequency_hz > 0 for p in points)
    return min(points, key=lambda p: p.velocity)


@pytest.mark.parametrize(("deck", "method"),
                         [(d, m) for d in DECKS for m in METHODS])
def test_every_method_on_every_deck_kind(analyses, nastran_dir, deck, method):
    da = analyses[deck]
    expect = EXPECT[deck][method]
    if expect != "flutter":
        with pytest.raises(InputError, match=expect):
            _solve(da, deck, method)
        return
    own = _first(_solve(da, deck, None).subcases[0].flutter_points)
    sc = _solve(da, deck, method).subcases[0]
    p = _first(sc.flutter_points)
    folder = nastran_dir / Path(DECKS[deck][0]).parent
    if deck == "bah":
        # consistent with our PK of the same deck (p-k, k and KE roots coincide at
        # g = 0; the state-space fit moves it by 0.2 %) and with NASTRAN's PK
        ref = next(c for c in flutter_crossings(read_flutter_summaries(
            folder / "bah_plane_qhh.f06")) if c.subcase == 2 and c.point == 4)
        assert p.velocity == pytest.approx(own.velocity, rel=0.005)
        assert p.frequency_hz == pytest.approx(own.frequency_hz, rel=0.005)
        assert p.velocity == pytest.approx(ref.v_interp, rel=0.02)
        assert p.frequency_hz == pytest.approx(ref.f_interp, rel=0.02)
        assert 30.0 <= min(q.velocity for q in sc.flutter_points)  # none at ~1 m/s
    elif deck == "two_mode":
        # pk keeps NASTRAN's PKNL pairing: the same solution as the deck's own PKNL
        assert sc.method == "PKNL"
        assert (p.velocity, p.frequency_hz, p.density) == (
            own.velocity, own.frequency_hz, own.density)
        ref = flutter_crossings(read_flutter_summaries(folder / "0012_flutter.f06"))[0]
        assert p.velocity == pytest.approx(ref.v_interp, rel=0.01)
    else:
        v_ref = 6004.0  # pt145.f06:269-270 interpolated (tests/problems/test_deck_pt145.py)
        q = next(x for x in sc.flutter_points if x.mode == 2)
        assert q.velocity == pytest.approx(own.velocity, rel=1e-9)
        assert q.velocity == pytest.approx(v_ref, rel=0.03)
        assert q.frequency_hz == pytest.approx(140.0, rel=0.03)
    assert sc.method == ("PKNL" if method == "pknl" or deck == "two_mode"
                         else method.upper())


def test_k_on_a_pk_deck_uses_the_k_range_of_its_speeds(analyses):
    """--method k on a PK deck: the k list spans omega_i b / V for the deck's elastic
    modes and speeds (widened by K_MARGIN), not the speed list itself."""
    da = analyses["bah"]
    modes = da.modes(2)
    sol = _solve(da, "bah", "k").solutions[0]
    ks = 2 * np.pi * sol.frequency_hz * da.semichord / sol.branch_velocities
    f = modes.frequencies_hz[modes.frequencies_hz > 1e-3]     # elastic (1, 2 rigid)
    k_lo = 2 * np.pi * f.min() * da.semichord / 450.0 / K_MARGIN   # FLFACT 6: 30..450
    k_hi = 2 * np.pi * f.max() * da.semichord / 30.0 * K_MARGIN
    col_k = np.nanmedian(ks, axis=0)
    assert col_k.min() == pytest.approx(k_lo, rel=1e-6)
    assert col_k.max() == pytest.approx(k_hi, rel=1e-6)
    assert any("k range" in w for w in sol.warnings)


def test_reduced_frequency_range_covers_every_mode_and_speed():
    v = np.array([30.0, 100.0, 450.0])
    f = np.array([1e-6, 2.0, 9.0])            # a rigid-body mode is ignored
    ks = reduced_frequency_range(v, f, 2.0)
    for fi in f[1:]:
        for vi in v:
            assert ks[0] < 2 * np.pi * fi * 2.0 / vi < ks[-1]
    assert np.all(np.diff(np.log10(ks)) <= 1.0 / 20 + 1e-12)   # 20 per decade
    with pytest.raises(InputError, match="velocities"):
        reduced_frequency_range([0.0, 1.0], f, 2.0)


def test_cli_pknl_on_the_two_mode_deck(nastran_dir, tmp_path, capsys):
    """`flutterrisk flutter 0012_flutter.bdf --method pknl` (refused before issue 9)."""
    deck = nastran_dir / "two_mode_flutter" / "0012_flutter.bdf"
    out = tmp_path / "pknl.json"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["flutter", str(deck), "--method", "pknl", "--json", str(out)]) == 0
        own = flutter_deck(deck).subcases[0].flutter_points
    assert "SUBCASE 1" in capsys.readouterr().out
    sc = json.loads(out.read_text())["subcases"][0]
    assert sc["method"] == "PKNL"
    got = sorted((p["velocity"], p["density"]) for p in sc["flutter_points"])
    want = sorted((p.velocity, p.density) for p in own)
    assert len(got) == len(want) >= 1
    assert np.allclose(got, want, rtol=1e-12)
    # 0012_flutter.f06:556, POINT 2: 149.29 m/s
    ref = flutter_crossings(read_flutter_summaries(deck.with_name("0012_flutter.f06")))[0]
    assert got[0][0] == pytest.approx(ref.v_interp, rel=0.01)


def test_cli_method_choices_are_the_registry():
    from flutterrisk.cli import flutter as cli_flutter

    assert set(cli_flutter.METHOD_NAMES) == set(method_names(aliases=True))
    assert {"pk", "pknl", "k", "ke", "ss", "ss-roger", "ss-minimum-state", "pks",
            "pknls"} <= set(cli_flutter.METHOD_NAMES)


def test_solutions_carry_the_semichord(analyses):
    """The f06-like table's KFREQ column needs b: a FlutterSolution field now (it was a
    monkey-patched attribute)."""
    for deck in ("two_mode", "pt145"):
        da = analyses[deck]
        res = _solve(da, deck, None)
        assert all(s.semichord == pytest.approx(da.semichord) for s in res.solutions)
        table = res.format_table()
        assert "KFREQ" in table and " nan " not in table.split("KFREQ")[1][:400]


def test_deck_public_signatures_have_no_any():
    import inspect

    import flutterrisk.problems.deck as deck

    names = [n for n in dir(deck) if not n.startswith("_")]
    seen = 0
    for n in names:
        obj = getattr(deck, n)
        if getattr(obj, "__module__", None) != deck.__name__:
            continue
        members = [obj] if inspect.isfunction(obj) else [
            m for k, m in vars(obj).items() if not k.startswith("_") or k == "__init__"
        ] if inspect.isclass(obj) else []
        for m in members:
            f = m.fget if isinstance(m, property) else getattr(m, "__func__", m)
            if not callable(f) or not hasattr(f, "__annotations__"):
                continue
            seen += 1
            for a, t in f.__annotations__.items():
                assert "Any" not in str(t), (n, getattr(f, "__name__", ""), a, t)
        if inspect.isclass(obj):
            for a, t in getattr(obj, "__annotations__", {}).items():
                assert "Any" not in str(t), (n, a, t)
    assert seen > 10


# ---------------------------------------------------------------- every method vs the f06

def _pt145_ke_crossing(path):
    """pt145.f06 POINT 2 (KE): rows in k order, so g = 0 is found along rising speed
    (lines 269-270: g = -1.72e-2 at 5831.8 in/s, +1.09e-2 at 6112.9 in/s)."""
    s = next(x for x in read_flutter_summaries(path) if x.point == 2)
    o = np.argsort(s.velocity)
    v, g, f = s.velocity[o], s.damping[o], s.frequency[o]
    j = int(np.flatnonzero((g[:-1] < 0) & (g[1:] >= 0))[0])
    t = -g[j] / (g[j + 1] - g[j])
    return v[j] + t * (v[j + 1] - v[j]), f[j] + t * (f[j + 1] - f[j])


def _f06_reference(nastran_dir, deck):
    """NASTRAN's critical crossing of the deck: (speed, frequency [Hz])."""
    folder = nastran_dir / Path(DECKS[deck][0]).parent
    if deck == "bah":       # bah_plane_qhh.f06:2174-2175, SUBCASE 2, POINT 4 (PK)
        c = next(c for c in flutter_crossings(read_flutter_summaries(
            folder / "bah_plane_qhh.f06")) if c.subcase == 2 and c.point == 4)
        return c.v_interp, c.f_interp
    if deck == "two_mode":  # 0012_flutter.f06:555-556, POINT 2 (PKNL)
        c = flutter_crossings(read_flutter_summaries(folder / "0012_flutter.f06"))[0]
        return c.v_interp, c.f_interp
    return _pt145_ke_crossing(folder / "pt145.f06")


#: (deck, method, relative tolerance on the speed, on the frequency), by construction
#: only the pairs a deck allows (the refusals are test_every_method_on_every_deck_kind's):
#: - bah (PK, FLFACT 6: 30..450 m/s, M 0.2): every method. The f06 value (394.03 m/s,
#:   3.178 Hz) is NASTRAN's linear interpolation over 392.07..406.55 m/s; our Q_hh (DLM)
#:   is within 1.02 % of NASTRAN's to k = 1.5 (test_deck_bah) and our p-k reproduces
#:   NASTRAN's PK damping to 2.85e-4 on it (flutter/pk.py), 0.4 m/s at this crossing's
#:   dg/dV = 7.6e-4 per m/s: 1 %. p-k, k, KE and PKNL (p-k per speed, NASTRAN's linear
#:   interpolation) have the same roots at g = 0; state space adds its fit error at the
#:   flutter k (<= 0.1 %, statespace.auto_fit): 1 % too. Measured: pk 395.64, k / ke
#:   395.63, pknl 395.71, ss 394.87, ss-roger 394.40 m/s; all 3.175 Hz.
#: - two_mode (PKNL, matched triples): pk and pknl only (ss, k, ke: no fixed density to
#:   sweep). 0012_flutter.f06 crossing 149.29 m/s, 6.22 Hz; NASTRAN's other version
#:   (0012_flutter2.f06) 148.75 m/s, 5.81 Hz: the two coalescing modes' frequency is
#:   7 % apart between versions, so the frequency is held to 10 %, the speed to 1 %
#:   (issue 4's bracket, test_deck_two_mode). Measured 148.72 m/s, 5.69 Hz.
#: - pt145 (KE, reduced frequencies 0.1..0.25): k and ke only (a k list sets no speed
#:   range for pk, pknl, ss). The f06 KE list is coarse (k 0.1429 -> 0.1667 brackets the
#:   crossing): 3 % (issue 4, test_deck_pt145). Measured 6036.5 in/s, 140.4 Hz.
#: - ha145e is not here: ha145.bdf is SOL 103 (modes only, no FLUTTER card) and its f06
#:   has no flutter summary (flutter_deck refuses it, test_deck_errors).
F06_CASES = ([("bah", m, 0.01, 0.02) for m in ("pk", "k", "ke", "pknl", "ss", "ss-roger",
                                              "ss-minimum-state")]
             + [("two_mode", m, 0.01, 0.10) for m in ("pknl", "pk")]
             + [("pt145", m, 0.03, 0.03) for m in ("k", "ke")])


@pytest.mark.parametrize(("deck", "method", "rel_v", "rel_f"), F06_CASES,
                         ids=[f"{d}-{m}" for d, m, _, _ in F06_CASES])
def test_every_method_finds_the_f06_flutter_point(analyses, nastran_dir, deck, method,
                                                   rel_v, rel_f):
    """Each method's critical flutter point against the same f06 line, with default
    options (a method that misses, as ss did on BAH with its old fixed fit range, or
    that reports a zero-frequency crossing as flutter, as pknl did, fails here)."""
    res = _solve(analyses[deck], deck, method)
    pts = res.subcases[0].flutter_points
    assert pts, f"{method} finds no flutter on {deck}"
    assert all(p.frequency_hz > 0 and p.kind == "flutter" for p in pts)
    assert all(p.frequency_hz > 0 for s in res.solutions for p in s.flutter_points)
    v_ref, f_ref = _f06_reference(nastran_dir, deck)
    c = min(pts, key=lambda p: p.velocity)
    assert c.velocity == pytest.approx(v_ref, rel=rel_v)
    assert c.frequency_hz == pytest.approx(f_ref, rel=rel_f)
    if method.startswith("ss"):
        sol = res.solutions[0]
        assert sol.fit_error_at_flutter is not None and sol.fit_error_at_flutter <= 1e-3
        assert "at the flutter k" in (sol.fit_note() or "")


def test_cli_ss_on_bah_finds_flutter_and_prints_its_fit_error(nastran_dir, capsys):
    """`flutterrisk flutter bah_plane_qhh.bdf --subcase 2 --method ss` (issue 20: "no
    flutter in the velocity range" with the old fixed fit range) names the flutter
    point and the RFA's range and error at the flutter k."""
    deck = nastran_dir / "bah_plane" / "bah_plane_qhh.bdf"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["flutter", str(deck), "--subcase", "2", "--method", "ss"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if x.startswith("SUBCASE 2:"))
    v = float(line.split("flutter V = ")[1].split(",")[0])
    assert v == pytest.approx(394.03, rel=0.01)   # bah_plane_qhh.f06:2174-2175
    note = next(x for x in out.splitlines() if "RFA fitted over k <=" in x)
    assert "at the flutter k = 0.1" in note
