"""The tail-gen 2 matched-point path keeps its results through the speed-ups.

Two checks:

* pinned values: a frozen copy of the coarse tail-gen 2 deck (``data/tail2_pin.bdf.gz``
  + panels: ``generate_tail.generate(scale=0.5, version="2")`` at commit fd41505,
  sha256 of the deck 5d1ed7c1...) and the matched flutter EAS / frequency of a few
  runs of seed 5, computed with the main code at fd41505, BEFORE the cost work of
  issue #10 (warm restarts of the p-k sweeps, one BLAS limit per Q_hh table...). The
  frozen deck keeps the pins valid while tail-gen 2's design values change;
* on the deck the generator makes today: the warm-restarted search equals the
  search restarting every sweep from the in-vacuo roots (the code before), computed
  here.

Both are held to the search's own tolerance (:data:`SPEED_RTOL`, :data:`FREQ_RTOL`),
not to a literal: the pins differ from today's numbers only by round-off (machine,
numpy / numba versions, BLAS threads), warm and cold restarts only by the start roots
of the sweeps; either moves a refined crossing inside the regula falsi's stop rule.
Measured: pins up to 2.7e-6 in speed and 1.5e-6 in frequency on one machine
(2026-12-23), 8.3e-6 and 7.3e-6 (run 3) on another (2026-12-24, the same before and
after the random-field bases moved to one BLAS thread), where the earlier literal 1e-5
held with 20 % to spare; warm and cold restarts equal to the last bit on runs 0-2 of
seed 8 (2026-12-24).
"""

from __future__ import annotations

import gzip
import inspect
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.flutter.batch import solve_batch
from flutterrisk.virtual_tests import matched
from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
from virtual_tests import _decks

DATA = Path(__file__).with_name("data")

#: The refinement's Newton step tolerance on a p-k root: ``tol / 10`` of
#: :func:`solve_batch`, whose default ``tol`` the search uses (1e-6).
NEWTON_RTOL = 0.1 * inspect.signature(solve_batch).parameters["tol"].default
#: Slopes of the critical branch at the pins' matched crossings (``solve_pk`` at the
#: converged density, V 0.995-1.005 x the crossing TAS, runs 0-3 of seed 5, measured
#: 2026-12-24): ``V dg/dV`` 1.79-1.83 (a hard crossing), ``d ln f / d ln V`` 0.41-0.43.
V_DG_DV_MIN, DLNF_DLNV_MAX = 1.7, 0.5
#: Relative tolerance of a matched crossing speed (EAS) between two paths that differ
#: in round-off or in the sweeps' start roots. Per path: the p-k kernel's regula falsi
#: stops once a step moves the crossing by <= 0.1 speed_tol (``flutter/_kernels.py``,
#: ``_refine_root``), and the Newton tolerance leaves ``g = 2 Re p / Im p`` uncertain
#: by 2 NEWTON_RTOL, i.e. the crossing by ``2 NEWTON_RTOL / (V dg/dV)``; two paths
#: differ by twice that (2.2e-5 with the search's speed_tol 1e-4). The matched EAS is
#: the crossing EAS at the last density, and the fixed-point / false-position
#: iteration on the density carries the crossing's error, not more, while it takes
#: the same steps.
SPEED_RTOL = 2 * (0.1 * matched.SWEEP_SPEED_TOL + 2 * NEWTON_RTOL / V_DG_DV_MIN)
#: Frequency ``Im p / 2 pi`` at the refined crossing: the speed's error times
#: ``d ln f / d ln V``, plus the Newton tolerance on ``p``, per path and twice for two.
FREQ_RTOL = DLNF_DLNV_MAX * SPEED_RTOL + 2 * NEWTON_RTOL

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
        # the pins were made at fd41505 on another machine's numerics: round-off moves
        # a refined crossing inside the search's stop rule (run 1's frequency 1.5e-6 and
        # 1.2e-6 from its pin on 3.11 and 3.12 there, run 2's speed 2.7e-6 on 3.12)
        assert r.flutter_speed == pytest.approx(v, rel=SPEED_RTOL)
        assert r.flutter_frequency == pytest.approx(f, rel=FREQ_RTOL)
        # the class is a decision on the two most participating modes (their rudder
        # energy fractions): compared only where that pair is not within the
        # participations' tolerance of changing (the speed's error moves them O(1)
        # times it, the eigenvector's Newton tolerance adds 2 NEWTON_RTOL); measured
        # margins 0.030-0.036
        top = np.sort(r.participation)[::-1]
        assert top[1] - top[2] > SPEED_RTOL + 2 * NEWTON_RTOL, top
        assert r.mechanism_class == cls
        assert _close(r.class_flutter_speed["fin"], v_fin, SPEED_RTOL)
        assert _close(r.class_flutter_speed["rudder"], v_rud, SPEED_RTOL)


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
        # the cold sweeps start from the in-vacuo roots: the same crossings to the
        # search's stop rule, as for the pins
        assert _close(c.flutter_speed, w.flutter_speed, SPEED_RTOL)
        assert _close(c.flutter_frequency, w.flutter_frequency, FREQ_RTOL)
        assert c.mechanism_class == w.mechanism_class
        for k in c.class_flutter_speed:
            assert _close(c.class_flutter_speed[k], w.class_flutter_speed[k], SPEED_RTOL)
