"""Active learning on a direct chain recorded in a run store: the estimate, resume and
replay from the store, and the errors (failed solve, no flutter without v_max, a store
of other settings).

The chain is a cheap analytic evaluator with the interface of ``TailEvaluator``
(``evaluate_features``, ``identity``, ``feature_names``, ``n_freq``, ``v_dive``):
``V_1 = 300 (1 + 0.06 z1)`` ("fin"), ``V_2 = 330 (1 + 0.01 z2)`` ("rudder"),
``V_f = min(V_1, V_2)``, ``V_D = 270 / 1.15`` so that ``m V_D = 270`` at ``m = 1.15``:
``P[V_f <= 270] = Phi(-1/0.6) + P[V_2 <= 270] - ... = Phi(-5/3) = 0.04779`` (the rudder
term ``Phi(-18.2)`` is negligible; closed form).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special

from flutterrisk.errors import InputError, StoreError
from flutterrisk.surrogates.active_chain import run_active_learning
from flutterrisk.virtual_tests.store import RunResult, load_store

REF_POF = float(special.ndtr(-5.0 / 3.0))


class ChainToy:
    n_freq = 2
    v_dive = 270.0 / 1.15

    def __init__(self, fail_below: float | None = None, no_flutter_above: float | None = None
                 ) -> None:
        self.feature_names = ["z1", "z2", "z3"]
        self.calls = 0
        self.fail_below = fail_below
        self.no_flutter_above = no_flutter_above

    def identity(self) -> dict:
        return {"deck_sha256": "toy-chain", "model_generator_version": "toy 1",
                "v_dive": self.v_dive}

    def evaluate_features(self, features: np.ndarray, rng=None) -> RunResult:
        self.calls += 1
        z = np.asarray(features, dtype=float)
        if self.fail_below is not None and z[0] < self.fail_below:
            return RunResult.failed(-1, 3, "toy solver failure", features=z)
        v1, v2 = 300.0 * (1 + 0.06 * z[0]), 330.0 * (1 + 0.01 * z[1])
        if self.no_flutter_above is not None and min(v1, v2) > self.no_flutter_above:
            return RunResult(-1, z, "no_flutter", natural_frequencies=np.array([5.0, 16.0]))
        fin = v1 < v2
        return RunResult(-1, z, "ok", min(v1, v2), 13.0 if fin else 15.0,
                         "fin" if fin else "rudder", "fin" if fin else "rudder",
                         natural_frequencies=np.array([5.0, 16.0]))


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    store = tmp_path_factory.mktemp("active") / "runs.nc"
    chain = ChainToy()
    res = run_active_learning(evaluator=chain, runs=store, budget=80, seed=3, n_dim=2)
    return store, chain, res


def test_estimate_against_the_closed_form(first_run) -> None:
    """POF within 4 reported c.o.v. of Phi(-5/3) (the c.o.v. is the candidates' Monte
    Carlo c.o.v.; target 5 %), converged, every solve in the store."""
    store, chain, res = first_run
    assert res["converged"] and res["method"] == "ak-mcs"
    assert res["n_calls"] == chain.calls == res["n_solved"] <= 80
    assert res["cov"] <= 0.05
    assert abs(res["pof"] - REF_POF) <= 4 * res["cov"] * REF_POF, (res["pof"], REF_POF)
    ds = load_store(store)
    assert ds.sizes["run"] == res["n_calls"]
    assert ds.attrs["active_n_dim"] == 2 and ds.attrs["active_margin"] == 1.15
    np.testing.assert_array_equal(ds["features"].values[:, 2], 0.0)  # z3 at its mean


def test_resume_and_replay_give_the_same_estimate(first_run) -> None:
    store, _, res = first_run
    chain = ChainToy()
    again = run_active_learning(evaluator=chain, runs=store, budget=80, seed=3, n_dim=2)
    assert chain.calls == 0 and again["n_replayed"] == res["n_calls"]
    assert again["pof"] == res["pof"] and again["n_calls"] == res["n_calls"]
    replay = run_active_learning(None, runs=store, budget=80, seed=3)
    assert replay["pof"] == res["pof"] and replay["n_solved"] == 0


def test_interrupted_run_resumes(first_run, tmp_path) -> None:
    """Stopped by a small budget, then continued: the first solves come from the store
    and the estimate is the one-shot estimate."""
    _, _, res = first_run
    store = tmp_path / "runs.nc"
    part = run_active_learning(evaluator=ChainToy(), runs=store, budget=15, seed=3, n_dim=2)
    assert not part["converged"] and part["n_calls"] == 15
    chain = ChainToy()
    full = run_active_learning(evaluator=chain, runs=store, budget=80, seed=3, n_dim=2)
    assert full["n_replayed"] == 15 and chain.calls == full["n_calls"] - 15
    assert full["pof"] == res["pof"]


def test_store_of_other_settings_is_refused(first_run) -> None:
    store, _, _ = first_run
    with pytest.raises(InputError, match="seed"):
        run_active_learning(None, runs=store, budget=80, seed=4)
    with pytest.raises(StoreError, match="seed = "):  # the store's identity check
        run_active_learning(evaluator=ChainToy(), runs=store, budget=80, seed=5, n_dim=2)
    with pytest.raises(InputError, match="other settings"):  # n_dim 3: other points
        run_active_learning(evaluator=ChainToy(), runs=store, budget=80, seed=3, n_dim=3)


def test_bad_inputs(tmp_path) -> None:
    with pytest.raises(InputError, match="flutter solve failed"):
        run_active_learning(evaluator=ChainToy(fail_below=-0.5), runs=tmp_path / "a.nc",
                            budget=40, seed=1, n_dim=2)
    with pytest.raises(InputError, match="v_max"):
        run_active_learning(evaluator=ChainToy(no_flutter_above=305.0), runs=tmp_path / "b.nc",
                            budget=40, seed=1, n_dim=2)
    with pytest.raises(InputError, match="budget"):
        run_active_learning(evaluator=ChainToy(), budget=1)
    with pytest.raises(InputError, match="n_dim"):
        run_active_learning(evaluator=ChainToy(), budget=10, n_dim=7)
    with pytest.raises(InputError, match="replay"):
        run_active_learning(None, runs=tmp_path / "none.nc", budget=10)


def test_no_flutter_runs_count_as_censored(tmp_path) -> None:
    """With v_max the no-flutter variants enter as g = v_max / (m V_D) - 1 > 0: the
    failure domain (V_f <= 270, all below v_max = 305) is unchanged."""
    res = run_active_learning(evaluator=ChainToy(no_flutter_above=305.0), runs=None,
                              budget=80, seed=3, n_dim=2, v_max=305.0)
    assert res["converged"]
    assert abs(res["pof"] - REF_POF) <= 4 * res["cov"] * REF_POF
    assert math.isfinite(res["beta"])
