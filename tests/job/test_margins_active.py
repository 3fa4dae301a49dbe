"""The margins stage's direct-chain [E9] (``margins.active``, issue 25 sec. 4):
``margins.active_method = "lines"`` runs :func:`flutterrisk.surrogates.chain_e9.
e9_line_sampling` within the stage's budget, counts its solves, and turns a chain the
method cannot use into a not-resolved mark with its reason. The deck's chain is replaced
by an analytic one (tests/surrogates/_chains.py), whose [E9] is a 1-D integral
(tests/surrogates/test_chain_e9.py)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.job import run as job_run
from flutterrisk.job.config import validate_config

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "surrogates"))
from _chains import Chain, linear
from test_chain_e9 import ONE, V_S, _exact


class _Progress:
    def __init__(self) -> None:
        self.lines: list[str] = []

    def say(self, s: str) -> None:
        self.lines.append(s)


MADE: list[Chain] = []


def _toy(*_a, **_k) -> Chain:  # type: ignore[no-untyped-def]
    e = np.zeros(4)
    e[0] = 1.0
    h, dh = linear(e)
    MADE.append(Chain(4, {"torsion_rudder": (V_S, ONE["torsion_rudder"][1], h, dh)}))
    return MADE[-1]


@pytest.fixture
def toy_chain(monkeypatch: pytest.MonkeyPatch) -> None:
    import flutterrisk.virtual_tests.deck_evaluator as de
    import flutterrisk.virtual_tests.gradients as gr

    monkeypatch.setattr(de, "TailEvaluator", _toy)
    # the toy's own exact gradients in place of the deck's analytic ones
    monkeypatch.setattr(gr, "class_speed_gradients",
                        lambda ev, u=None: ev._ev.gradient(np.zeros(4) if u is None else u))


def _cfg(tmp_path: Path, **margins):  # type: ignore[no-untyped-def]
    return validate_config({"model": {"deck": "d.bdf"},
                            "margins": {"active": True, **margins}}, tmp_path)


def test_lines_resolve_e9_within_the_stage_budget(tmp_path: Path, toy_chain: None) -> None:
    cfg = _cfg(tmp_path, active_budget=300, active_min_solves=40, active_target_cov=0.1)
    assert cfg["margins"]["active_method"] == "lines"  # the default
    prog = _Progress()
    run, spent = job_run._margins_active(cfg, None, V_S, 3, prog)  # type: ignore[arg-type]
    a = run(1.15)
    # the linear chain's [E9] at 1.15: 2.2527e-6 (the integral of test_chain_e9)
    assert a["resolved"] and a["pof"] == pytest.approx(_exact(1.15, ONE), rel=1e-4)
    assert "line sampling" in a["method"] and a["n_design_solves"] < a["n_calls"]
    # every solve charged: the estimator's count is the chain's own (the toy counts its
    # solves and gradients alike)
    assert spent["solves"] == a["n_calls"] == MADE[-1].calls and spent["points"] == 1
    assert spent["method"] == "lines"
    assert any("line sampling" in s for s in prog.lines)
    # the next margins share what is left; below active_min_solves they are skipped
    while spent["budget"] - spent["solves"] >= 40:
        run(1.2)
    assert run(1.25) is None and spent["skipped"][-1] == 1.25


def test_a_chain_the_lines_cannot_use_is_marked_with_its_reason(tmp_path: Path,
                                                                toy_chain: None) -> None:
    cfg = _cfg(tmp_path, active_budget=200)
    run, spent = job_run._margins_active(cfg, None, V_S, 3, _Progress())  # type: ignore[arg-type]
    # margin 0.5: T_0 = 2 V_s, above the nominal's speed: no design point to sample along
    a = run(0.5)
    assert a["resolved"] is False and "no mechanism class reaches T_0" in a["why"]
    # what it spent (the nominal's gradient) is charged all the same
    assert a["n_calls"] == spent["solves"] == MADE[-1].calls == 1
