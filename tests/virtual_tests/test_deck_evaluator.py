"""TailEvaluator on a coarse tail (mesh scale 0.5): the whole chain, reproducibly."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from flutterrisk.errors import InputError, StoreError
from flutterrisk.flutter import solve_pk
from flutterrisk.uncertainty.damage import damage_features
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
from flutterrisk.virtual_tests.sample import run_rng, sample_virtual_tests
from virtual_tests import _decks

coarse_deck, coarse_deck2 = _decks.coarse_deck, _decks.coarse_deck2  # shared fixtures
EPS = float(np.finfo(float).eps)


def test_runs_are_reproducible_and_stored(coarse_deck, tmp_path) -> None:
    ev = TailEvaluator(coarse_deck, damage="size=100mm", seed=3, n_freq=6)
    n_field = len(ev.field_model.feature_names)
    assert ev.feature_names[n_field:] == list(damage_features(None))
    ds = sample_virtual_tests(n=2, damage="size=100mm", out=tmp_path / "t.nc", seed=3,
                              evaluator=ev, progress=False)
    assert ds.sizes["run"] == 2 and ds.sizes["mode"] == 6
    assert set(ds["status"].values.astype(str)) <= {"ok", "no_flutter"}, ds["reason"].values
    f = ds["natural_frequencies"].values
    assert np.all(f > 0) and np.all(np.diff(f, axis=1) >= 0)
    ok = ds["status"].values.astype(str) == "ok"
    assert np.all(ds["flutter_speed"].values[ok] > 0)
    assert set(ds["mechanism_class"].values[ok].astype(str)) <= {"fin", "rudder"}
    feats = ds["features"].sel(run=1).values
    assert feats[n_field + list(damage_features(None)).index("damage.present")] == 1.0
    # the same run again: identical result, bit for bit (rng from (seed, index) only,
    # BLAS on one thread: the store's promise)
    again = ev(1)
    np.testing.assert_array_equal(again.flutter_speed, ds["flutter_speed"].sel(run=1).values)
    np.testing.assert_array_equal(again.features, feats)
    # the field is rebuilt from the stored features and the run's rng
    fm = ev.field_model
    rebuilt = fm.field_from_features(feats[:n_field], run_rng(3, 1))
    direct = fm.sample(run_rng(3, 1))
    for key, val in direct.factors.items():
        np.testing.assert_array_equal(rebuilt.factors[key], val)
    assert ds.attrs["deck_sha256"] == ev.deck_sha
    assert ds.attrs["model_generator_version"].startswith("tail-gen")


def test_store_of_another_deck_is_refused(coarse_deck, tmp_path) -> None:
    out = tmp_path / "runs.nc"
    ev = TailEvaluator(coarse_deck, seed=0)
    sample_virtual_tests(n=1, out=out, evaluator=ev, progress=False)
    other = tmp_path / "other.bdf"
    other.write_text(coarse_deck.read_text().replace("PK FLUTTER", "PK FLUTTER (edited)"))
    (tmp_path / "other_panels.json").write_text(
        coarse_deck.with_name("tail_coarse_panels.json").read_text())
    with pytest.raises(StoreError, match="deck_sha256"):
        sample_virtual_tests(n=2, out=out, evaluator=TailEvaluator(other, seed=0),
                             progress=False)


def test_bad_inputs(coarse_deck, tmp_path) -> None:
    with pytest.raises(InputError, match="deck not found"):
        TailEvaluator(tmp_path / "missing.bdf")
    lone = tmp_path / "lone.bdf"
    lone.write_text(coarse_deck.read_text())
    with pytest.raises(InputError, match="panel side file"):
        TailEvaluator(lone)
    with pytest.raises(InputError, match="wider than damage-zone element"):
        TailEvaluator(coarse_deck, damage="size=2m")
    with pytest.raises(InputError, match="--damage"):
        TailEvaluator(coarse_deck, damage="size=abc")
    with pytest.raises(InputError, match="blas_threads"):
        TailEvaluator(coarse_deck, blas_threads=0)


def _counting(func, calls):
    def wrapped(*args, **kwargs):
        calls.append(1)
        return func(*args, **kwargs)
    return wrapped


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_batch_kernel_path_equals_solve_pk_path(coarse_deck) -> None:
    """20 variants (10 with damage): the numba batch p-k critical point vs the old path.

    Reference: ``evaluate_variant_reference`` (deck EIGRL modes -> ``flutter_for_fe``
    -> ``solve_pk``, NumPy roots). The batch kernel refines the crossing to
    ``speed_tol = 1e-3`` relative, so speeds and frequencies agree within 0.1 %;
    the flutter eigenvector's participation to 1e-3; mechanism class and status must
    be identical, and the branch number too but for one relabelling (see the end).
    """
    n_ok = relabelled = 0
    for damage, seed in (("none", 11), ("size=100mm", 12)):
        ev = TailEvaluator(coarse_deck, damage=damage, seed=seed, n_freq=6)
        calls: list[int] = []
        ev._evaluate_reference = _counting(ev._evaluate_reference, calls)
        for i in range(10):
            feats, var = ev.variant(i)
            fast = ev.evaluate_variant(i, feats, var)
            assert len(calls) == i  # the batch path was taken (no fallback)
            ref = ev.evaluate_variant_reference(i, feats, var)
            assert len(calls) == i + 1
            assert fast.status == ref.status
            np.testing.assert_allclose(fast.natural_frequencies, ref.natural_frequencies,
                                       rtol=1e-6)
            if ref.status == "ok":
                n_ok += 1
                assert fast.flutter_speed == pytest.approx(ref.flutter_speed, rel=1e-3)
                assert fast.flutter_frequency == pytest.approx(ref.flutter_frequency,
                                                               rel=1e-3)
                # the flutter eigenvector itself: refined to speed_tol, so its
                # participation agrees to O(speed_tol)
                np.testing.assert_allclose(fast.participation, ref.participation,
                                           atol=1e-3)
                relabelled += fast.critical_mode != ref.critical_mode
                # one crossing rule (flutter.crossing) on both paths: the same soft call
                assert fast.soft == ref.soft
                assert fast.mechanism_class == ref.mechanism_class
    assert n_ok >= 15
    # The branch number is the in-vacuo mode a branch was tracked from. Variant 5
    # (no damage, seed 11) crosses on the same root at 333.50 m/s on both paths
    # (participation equal to 1e-5), but solve_pk's MAC tracking carries in-vacuo
    # modes 8 and 9 on one root through 240-260 m/s and separates them the other
    # way round (issue 20: before the duplicate-exclusion fix it lost that root and
    # reported 341.95 m/s). One such relabelling is tolerated, not more.
    assert relabelled <= 1


def test_batch_failure_falls_back_to_solve_pk(coarse_deck, monkeypatch) -> None:
    """A ``"failed: ..."`` batch status makes the run use the solve_pk path."""
    import flutterrisk.flutter.batch as batch

    ev = TailEvaluator(coarse_deck, seed=5)
    feats, var = ev.variant(0)
    ref = ev.evaluate_variant_reference(0, feats, var)
    real = batch.solve_batch

    def failing(*args, **kwargs):
        out = real(*args, **kwargs)
        out.status = ["failed: mode tracking lost the branch"]
        out.flutter_speed[:] = 1.0  # would be visible if used
        return out

    monkeypatch.setattr(batch, "solve_batch", failing)
    got = ev.evaluate_variant(0, feats, var)
    # the fallback is the reference path (solve_pk) on the run's modes (PARAM LMODES
    # modes, the reference the deck's EIGRL): the shapes differ within Lanczos's 1e-10
    # over the gaps (3.6e-10 in speed measured), and each solve_pk refines its crossing
    # by Brent to xtol = tol * V: two paths agree to twice solve_pk's tol
    assert got.flutter_speed == pytest.approx(ref.flutter_speed, nan_ok=True,
                                              rel=2 * inspect.signature(solve_pk)
                                              .parameters["tol"].default)
    assert got.critical_mode == ref.critical_mode


def test_unpickled_evaluator_reuses_the_process_models(coarse_deck) -> None:
    """Workers unpickle an evaluator per task: the KL bases must not be rebuilt each time
    (that cost 0.12 s of a 0.49 s run on the full tail and held 2 workers to 1.4x)."""
    import pickle

    ev = TailEvaluator(coarse_deck, damage="size=100mm", seed=3)
    clone = pickle.loads(pickle.dumps(ev))
    assert clone.field_model is ev.field_model
    assert clone._damage is ev._damage
    other = TailEvaluator(coarse_deck, damage="none", seed=3, energy=0.9)
    assert other.field_model is not ev.field_model and other._damage is None


def test_matched_search_equals_the_decks_pknl(coarse_deck2) -> None:
    """The matched-point search (batch p-k over densities at M 0.89) against the deck's
    own PKNL list solved by ``flutter_for_fe`` (solve_pk at each (rho, M, V) triple,
    crossing interpolated linearly between list points 0.0525 V_D apart): EAS and
    frequency within 0.2 %, same class."""
    ev = TailEvaluator(coarse_deck2, seed=21, n_freq=10)
    assert ev.matched_settings() is not None and ev.matched_settings()["mach"] == 0.89
    n_ok = 0
    for i in range(3):
        feats, var = ev.variant(i)
        fast = ev.evaluate_variant(i, feats, var)
        ref = ev.evaluate_variant_reference(i, feats, var)
        assert fast.status == ref.status
        if ref.status == "ok":
            n_ok += 1
            assert fast.flutter_speed == pytest.approx(ref.flutter_speed, rel=2e-3)
            assert fast.flutter_frequency == pytest.approx(ref.flutter_frequency, rel=2e-3)
            assert fast.mechanism_class == ref.mechanism_class
            # the critical class's lowest speed is the critical speed
            assert fast.class_flutter_speed[fast.mechanism_class] == fast.flutter_speed
            # participations sum to 1 (the PKNL reference normalises |eigenvector|
            # instead of the kernel's energy weights: the values differ by definition),
            # to the round-off of n divisions by their sum and of summing n terms
            n = fast.participation.size
            assert fast.participation.sum() == pytest.approx(1.0, abs=2 * n * EPS)
            assert np.argmax(fast.participation) == np.argmax(ref.participation)
    assert n_ok >= 2


def test_store_keeps_class_speeds_and_participation(coarse_deck2, tmp_path) -> None:
    ev = TailEvaluator(coarse_deck2, damage="size=150mm,type=hole", seed=4, n_freq=10)
    ds = sample_virtual_tests(n=2, damage="size=150mm,type=hole", out=tmp_path / "r.nc",
                              seed=4, evaluator=ev, progress=False, n_freq=10)
    assert ds.attrs["speed_kind"] == "EAS"
    assert ds["class_flutter_speed"].dims == ("run", "mech_class")
    # tail-gen 2 declares its classes in the side file (first-mode participation rule)
    assert list(ds["mech_class"].values) == ["bending_torsion", "torsion_rudder"]
    assert ds["participation"].dims == ("run", "mode")
    ok = ds["status"].values.astype(str) == "ok"
    assert ok.any()
    v = ds["flutter_speed"].values[ok]
    lowest = np.nanmin(ds["class_flutter_speed"].values[ok], axis=1)
    # the critical speed is the lowest class's value itself (copied, not recomputed)
    np.testing.assert_array_equal(lowest, v)
    part = ds["participation"].values[ok]
    # normalised to sum 1: round-off of n divisions and of summing n terms
    np.testing.assert_allclose(part.sum(axis=1), 1.0, rtol=0, atol=2 * part.shape[1] * EPS)
    names = list(ds["feature"].values)
    for f in ("damage.size", "damage.hole", "damage.x", "damage.y", "damage.z",
              "damage.repaired", "damage.element"):
        assert f in names
    assert np.all(ds["features"].sel(feature="damage.size").values == pytest.approx(0.15))


def test_damage_zone_option_and_too_large_damage(coarse_deck2) -> None:
    import json

    side = json.loads(coarse_deck2.with_name("tail2_coarse_panels.json").read_text())
    ev = TailEvaluator(coarse_deck2, damage="size=100mm,zone=0.333", seed=1)
    zone = set(ev._damage.elements)
    cz = {int(e): c[2] for p in side["panels"].values()
          for e, c in zip(p["elements"], p["centroids"])}
    z_all = [cz[int(e)] for e in side["damage_zone"]["elements"]]
    top = min(z_all) + 0.333 * (max(z_all) - min(z_all))
    assert zone and all(cz[e] <= top + 1e-9 for e in zone)
    assert len(zone) < len(z_all)
    w_max = max(side["damage_zone"]["width"])
    with pytest.raises(InputError, match="wider than damage-zone element"):
        TailEvaluator(coarse_deck2, damage=f"size={1000 * w_max + 1:.0f}mm")
    with pytest.raises(InputError, match="zone must be a fraction"):
        TailEvaluator(coarse_deck2, damage="size=100mm,zone=1.5")
