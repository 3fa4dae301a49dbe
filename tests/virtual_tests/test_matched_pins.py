"""The tail-gen 2 matched-point path keeps its results through the speed-ups.

Two checks:

* pinned values: a frozen copy of the coarse tail-gen 2 deck (``data/tail2_pin.bdf.gz``
  + panels: ``generate_tail.generate(scale=0.5, version="2")`` at commit fd41505,
  sha256 of the deck 5d1ed7c1...) and the matched flutter EAS / frequency of a few
  runs of seed 5, computed with the main code at fd41505, BEFORE the cost work of
  issue #10 (warm restarts of the p-k sweeps, one BLAS limit per Q_hh table...). The
  frozen deck keeps the pins valid while tail-gen 2's design values change; held to
  1e-5 relative (inside the search's bracket, see the test);
* on the deck the generator makes today: the warm-restarted search equals the
  search restarting every sweep from the in-vacuo roots (the code before), computed
  here, to 1e-6 relative.
"""

from __future__ import annotations

import gzip
import math
import shutil
from pathlib import Path

import pytest

from flutterrisk.virtual_tests import matched
from flutterrisk.virtual_tests.tail import TailEvaluator
from virtual_tests import _decks

DATA = Path(__file__).with_name("data")

#: (damage, run) -> (flutter EAS [m/s], flutter frequency [Hz], class, fin EAS, rudder
#: EAS); TailEvaluator(tail2_pin.bdf, seed=5, n_freq=10, damage=...)(run) at fd41505
PINS = {
    ("none", 0): (248.55834799347835, 12.390096010331305, "rudder", math.nan,
                  248.55834799347835),
    ("none", 1): (246.9540607626503, 12.194829742158667, "rudder", math.nan,
                  246.9540607626503),
    ("none", 2): (249.74851445032715, 12.297265665607945, "rudder", math.nan,
                  249.74851445032715),
    ("none", 3): (247.32427312484197, 12.195763124947263, "rudder", math.nan,
                  247.32427312484197),
    ("size=150mm", 0): (248.2248710952538, 12.373512627966823, "rudder", math.nan,
                        248.2248710952538),
    ("size=150mm", 1): (246.86106931720212, 12.193409007210578, "rudder", math.nan,
                        246.86106931720212),
}


@pytest.fixture(scope="module")
def pin_deck(tmp_path_factory):
    out = tmp_path_factory.getbasetemp() / "tail2_pin_shared"
    out.mkdir(exist_ok=True)
    for name in ("tail2_pin.bdf", "tail2_pin_panels.json"):
        if not (out / name).exists():
            with gzip.open(DATA / f"{name}.gz", "rb") as src, open(out / name, "wb") as dst:
                shutil.copyfileobj(src, dst)
    return out / "tail2_pin.bdf"


def _close(a: float, b: float, rel: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=rel)


@pytest.mark.parametrize("damage", ["none", "size=150mm"])
def test_pinned_matched_flutter(pin_deck, damage) -> None:
    ev = TailEvaluator(pin_deck, seed=5, n_freq=10, damage=damage)
    for (dmg, i), (v, f, cls, v_fin, v_rud) in PINS.items():
        if dmg != damage:
            continue
        r = ev(i)
        assert r.status == "ok"
        # 1e-5 relative: last-bit differences of the numerics (this session's machine,
        # 2026-12-23, on Python 3.11 at 2ab98ac..27acb15 as on 3.12's numpy 2.5 / numba
        # 0.68) move the refined crossing inside its bracket (speed_tol 1e-4 of the
        # matched search's p-k sweeps; Newton tolerance 1e-6 on k): run 1's frequency
        # 1.5e-6 (3.11) and 1.2e-6 (3.12) from its pin, run 2's speed 2.7e-6 (3.12).
        # 1e-5 is ten times tighter than the bracket; on one machine the warm/cold test
        # below still holds the search to 1e-6.
        assert r.flutter_speed == pytest.approx(v, rel=1e-5)
        assert r.flutter_frequency == pytest.approx(f, rel=1e-5)
        assert r.mechanism_class == cls
        assert _close(r.class_flutter_speed["fin"], v_fin, 1e-5)
        assert _close(r.class_flutter_speed["rudder"], v_rud, 1e-5)


coarse_deck2 = _decks.coarse_deck2  # shared fixture (tail-gen 2 as the generator makes it now)


def test_warm_restarts_equal_cold_restarts_on_the_current_deck(coarse_deck2,
                                                               monkeypatch) -> None:
    ev = TailEvaluator(coarse_deck2, seed=8, n_freq=10)
    warm = [ev(i) for i in range(3)]
    real = matched._WarmSolver.__call__

    def cold(self, prob, key, warm_start):
        return real(self, prob, key, False)

    monkeypatch.setattr(matched._WarmSolver, "__call__", cold)
    for i, w in enumerate(warm):
        c = ev(i)
        assert c.status == w.status
        assert _close(c.flutter_speed, w.flutter_speed, 1e-6)
        assert _close(c.flutter_frequency, w.flutter_frequency, 1e-6)
        assert c.mechanism_class == w.mechanism_class
        for k in c.class_flutter_speed:
            assert _close(c.class_flutter_speed[k], w.class_flutter_speed[k], 1e-6)
