"""analyses/tail_virtual_tests.py end to end on a coarse tail, and its paired damage effect."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from _scripts import load_script, load_tail_generator
from flutterrisk.virtual_tests.store import load_store


@pytest.fixture(scope="module")
def script():
    return load_script("analyses/tail_virtual_tests.py", "tail_virtual_tests")


def _store(runs, v, cls, elements=None):
    names = ["a"] + (["damage.element"] if elements is not None else [])
    feats = np.zeros((len(runs), len(names)))
    if elements is not None:
        feats[:, 1] = elements
    return xr.Dataset(
        {"flutter_speed": ("run", np.asarray(v, float)),
         "mechanism_class": ("run", np.asarray(cls)),
         "features": (("run", "feature"), feats)},
        coords={"run": np.asarray(runs), "feature": names})


def test_paired_effect_closed_form(script) -> None:
    """Damaged = undamaged x (1 - 0.01 i) on common runs: mean/min/max of those factors."""
    u = _store([0, 1, 2, 3], [400.0, 410.0, 420.0, np.nan], ["fin"] * 4)
    d = _store([3, 2, 1, 0, 7], [390.0, 420.0 * 0.98, 410.0 * 0.99, 400.0, 1.0],
               ["fin", "fin", "rudder", "fin", "fin"], elements=[5, 6, 7, 8, 9])
    e = script.paired_damage_effect(u, d)
    assert e["n"] == 3  # run 3 is NaN undamaged, run 7 only damaged
    assert e["mean"] == pytest.approx(-0.01)
    assert e["min"] == pytest.approx(-0.02) and e["max"] == pytest.approx(0.0, abs=1e-15)
    assert e["sd"] == pytest.approx(0.01)
    assert e["largest_drop_element"] == 6
    assert e["mechanism_switches"] == 1


@pytest.mark.e2e
@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_script_end_to_end_on_a_coarse_tail(script, tmp_path) -> None:
    gen = load_tail_generator()
    deck, _ = gen.generate(tmp_path / "m", scale=0.4, name="tail_coarse")
    out = tmp_path / "out"
    assert script.main(["--model", str(deck), "--n", "3", "--no-fosm", "--out-dir",
                        str(out), "--damage-size", "120mm", "--seed", "5"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["undamaged"]["n_runs"] == 3 and s["damaged"]["n_runs"] == 3
    assert (out / "cdf_hist_undamaged.png").stat().st_size > 1000
    assert (out / "cdf_hist_damaged.png").stat().st_size > 1000
    pair = s["damage_effect_paired"]
    u, d = load_store(out / "runs_undamaged.nc"), load_store(out / "runs_damaged.nc")
    both = (np.isfinite(u["flutter_speed"].sortby("run").values)
            & np.isfinite(d["flutter_speed"].sortby("run").values))
    assert pair["n"] == int(both.sum())
    if pair["n"] >= 2:
        assert -0.5 < pair["min"] <= pair["mean"] <= pair["max"] < 0.5
    # n_damaged 0 skips the damaged experiment
    out2 = tmp_path / "out2"
    assert script.main(["--model", str(deck), "--n", "2", "--n-damaged", "0", "--no-fosm",
                        "--out-dir", str(out2), "--seed", "5"]) == 0
    s2 = json.loads((out2 / "summary.json").read_text())
    assert "damaged" not in s2 and s2["damage_effect_paired"] == {"n": 0}


def test_fosm_forward_differences_on_the_panel_means(script) -> None:
    """FOSM of the script (reliability.fosm, forward step h on the ".mean" and ".k"
    features only): V = 400 + 3 z_a + 2 z_b^2 - 5 z_e at z = 0 gives dV/dz_a = 3,
    dV/dz_b = 2 h (forward difference of z^2), z_e (element term) left out."""
    from types import SimpleNamespace

    names = ["skin.E.mean", "spar.t.mean", "bush.k", "skin.E.e1"]
    coef = {0: 3.0, 3: -5.0}

    class Ev:
        field_model = SimpleNamespace(feature_names=names)

        def evaluate_features(self, z):
            v = 400.0 + sum(c * z[i] for i, c in coef.items()) + 2.0 * z[1] ** 2
            return SimpleNamespace(flutter_speed=float(v), mechanism_class="fin")

    h = 0.5
    f = script.fosm(Ev(), h)
    assert f["mean"] == 400.0 and f["n_evaluations"] == 4 and f["mechanism"] == "fin"
    assert f["std"] == pytest.approx(np.hypot(3.0, 2.0 * h), rel=1e-12)
    assert f["largest_sensitivities"]["skin.E.mean"] == pytest.approx(3.0)
    assert f["largest_sensitivities"]["spar.t.mean"] == pytest.approx(2.0 * h)
    assert f["largest_sensitivities"]["skin.E.e1"] == 0.0


@pytest.mark.e2e
def test_damage_sweep_on_a_coarse_tail_gen_2(script, tmp_path) -> None:
    """The sweep (one hole size, one root-zone size) paired with the undamaged runs: one
    table row per experiment, a plot, EAS speeds and per-class speeds in the summary."""
    gen = load_tail_generator()
    deck, _ = gen.generate(tmp_path / "m", scale=0.5, name="tail2_coarse", version="2")
    out = tmp_path / "out"
    assert script.main(["--model", str(deck), "--n", "2", "--n-damaged", "2", "--no-fosm",
                        "--no-elasticity", "--damage-sizes", "100", "--damage-types", "hole",
                        "--zone-sizes", "100", "--out-dir", str(out), "--seed", "3"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["undamaged"]["speed_kind"] == "EAS"
    rows = {r["experiment"]: r for r in s["damage_sweep"]}
    assert set(rows) == {"hole_100mm", "zone_100mm"}
    for r in rows.values():
        assert r["size_mm"] == 100 and r["paired"]["n"] <= 2
        assert r["type"] in ("hole", "zone")
    assert (out / "damage_sweep.png").stat().st_size > 1000
    # tail-gen 2's side file declares its classes (first-mode participation rule)
    assert set(s["undamaged"]["class_flutter_speed_over_vd"]) == {"bending_torsion",
                                                                 "torsion_rudder"}
