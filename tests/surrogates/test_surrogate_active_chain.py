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
from flutterrisk.virtual_tests.sample import run_rng, sample_virtual_tests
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
    assert res.converged and res.method == "ak-mcs"
    assert res.n_calls == chain.calls == res.n_solved <= 80
    assert res.cov <= 0.05
    assert abs(res.pof - REF_POF) <= 4 * res.cov * REF_POF, (res.pof, REF_POF)
    ds = load_store(store)
    assert ds.sizes["run"] == res.n_calls
    assert ds.attrs["active_n_dim"] == 2 and ds.attrs["active_margin"] == 1.15
    np.testing.assert_array_equal(ds["features"].values[:, 2], 0.0)  # z3 at its mean


def test_resume_and_replay_give_the_same_estimate(first_run) -> None:
    store, _, res = first_run
    chain = ChainToy()
    again = run_active_learning(evaluator=chain, runs=store, budget=80, seed=3, n_dim=2)
    assert chain.calls == 0 and again.n_replayed == res.n_calls
    assert again.pof == res.pof and again.n_calls == res.n_calls
    replay = run_active_learning(None, runs=store, budget=80, seed=3)
    assert replay.pof == res.pof and replay.n_solved == 0


def test_interrupted_run_resumes(first_run, tmp_path) -> None:
    """Stopped by a small budget, then continued: the first solves come from the store
    and the estimate is the one-shot estimate."""
    _, _, res = first_run
    store = tmp_path / "runs.nc"
    part = run_active_learning(evaluator=ChainToy(), runs=store, budget=15, seed=3, n_dim=2)
    assert not part.converged and part.n_calls == 15
    chain = ChainToy()
    full = run_active_learning(evaluator=chain, runs=store, budget=80, seed=3, n_dim=2)
    assert full.n_replayed == 15 and chain.calls == full.n_calls - 15
    assert full.pof == res.pof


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
    assert res.converged
    assert abs(res.pof - REF_POF) <= 4 * res.cov * REF_POF
    assert math.isfinite(res.beta)


class PopulationToy(ChainToy):
    """The toy chain with a field residual and sampler runs: run ``i`` draws
    ``z ~ N(0, I_3)`` then a residual ``r ~ N(0, 1)`` from ``run_rng(seed, i)``;
    ``V_1 = 300 (1 + 0.06 z1 + noise r)``: with ``noise > 0`` the residual is noise to
    the features (which full-space kriging, interpolating, cannot learn)."""

    def __init__(self, seed: int = 0, noise: float = 0.0) -> None:
        super().__init__()
        self.seed, self.noise = seed, noise

    def _result(self, index: int, z: np.ndarray, r: float) -> RunResult:
        self.calls += 1
        v1, v2 = 300.0 * (1 + 0.06 * z[0] + self.noise * r), 330.0 * (1 + 0.01 * z[1])
        fin = v1 < v2
        return RunResult(index, z, "ok", min(v1, v2), 13.0 if fin else 15.0,
                         "fin" if fin else "rudder", "fin" if fin else "rudder",
                         natural_frequencies=np.array([5.0, 16.0]))

    def __call__(self, index: int) -> RunResult:
        rng = run_rng(self.seed, index)
        z = rng.standard_normal(3)
        return self._result(index, z, float(rng.standard_normal()))

    def evaluate_features(self, features: np.ndarray, rng=None) -> RunResult:
        z = np.asarray(features, dtype=float)
        if rng is not None:
            rng.standard_normal(3)  # as the field model: skip the feature block
        return self._result(-1, z, 0.0 if rng is None else float(rng.standard_normal()))


@pytest.fixture(scope="module")
def population(tmp_path_factory):
    out = tmp_path_factory.mktemp("pop") / "pop.nc"
    sample_virtual_tests(n=1000, out=out, seed=8, evaluator=PopulationToy(seed=8),
                         progress=False)
    return out


def test_population_store_estimate_against_its_own_direct_count(population, tmp_path) -> None:
    """Candidates = the store's 1000 runs, each re-solved as that run (same residual): the
    estimate is the store's direct fraction up to the kriging's misclassification
    (a noise-free limit state: within 5 %), the re-solved
    speeds equal the stored ones, and far fewer than 1000 solves were needed."""
    ds = load_store(population)
    v = ds["flutter_speed"].values
    direct = float(np.mean(v <= 270.0))
    chain = PopulationToy(seed=0)  # the seed of the active learning, not of the store
    res = run_active_learning(evaluator=chain, runs=tmp_path / "al.nc", budget=150, seed=2,
                              population=population, subspace="none")
    d = res.population_direct
    assert d.n == 1000 and d.pof == pytest.approx(direct, abs=1e-15) and d.seed == 8
    assert d.wilson95[0] < direct < d.wilson95[1]
    assert res.n_candidates == 1000 and res.n_calls <= 150 < 1000
    assert abs(res.pof / direct - 1) <= 0.05, (res.pof, direct)
    rep = res.population_reproduction
    assert rep.n == res.n_solved > 0 and rep.max_rel_diff == 0.0
    # every solve is a run of the population: its features are a row of the store
    al = load_store(tmp_path / "al.nc")
    rows = {f.tobytes() for f in ds["features"].values}
    assert all(f.tobytes() in rows for f in al["features"].values)


def test_population_store_of_another_model_is_refused(population, tmp_path) -> None:
    class Other(PopulationToy):
        def identity(self) -> dict:
            return {**super().identity(), "deck_sha256": "another deck"}

    with pytest.raises(InputError, match="deck_sha256"):
        run_active_learning(evaluator=Other(), budget=40, population=population)
    with pytest.raises(InputError, match="give the model"):
        run_active_learning(None, runs=tmp_path / "x.nc", budget=40, population=population)
    with pytest.raises(InputError, match="all of them must vary"):
        run_active_learning(evaluator=PopulationToy(), budget=40, population=population,
                            n_dim=2)


def test_residual_draws_are_a_deterministic_function_of_the_point(tmp_path) -> None:
    """With residual=True (the default) the point's residual comes from (seed, hash of
    the point): the same points give the same values again, residual=False (the
    conditional-mean field) other values; a store of one kind refuses the other."""
    a = run_active_learning(evaluator=PopulationToy(noise=0.01), runs=tmp_path / "r.nc",
                            budget=30, seed=3, n_dim=2, residual=True)
    again = run_active_learning(evaluator=PopulationToy(noise=0.01), runs=tmp_path / "r2.nc",
                                budget=30, seed=3, n_dim=2, residual=True)
    assert again.pof == a.pof
    s1 = load_store(tmp_path / "r.nc")["flutter_speed"].values
    s2 = load_store(tmp_path / "r2.nc")["flutter_speed"].values
    np.testing.assert_array_equal(s1, s2)
    run_active_learning(evaluator=PopulationToy(noise=0.01), runs=tmp_path / "n.nc",
                        budget=30, seed=3, n_dim=2, residual=False)
    s0 = load_store(tmp_path / "n.nc")["flutter_speed"].values
    k = min(s0.size, s1.size, 12)  # the initial design: the same points
    assert not np.array_equal(s0[:k], s1[:k])
    with pytest.raises(InputError, match="active_residual"):
        run_active_learning(None, runs=tmp_path / "r.nc", budget=30, seed=3, residual=False)
    with pytest.raises(InputError, match="subspace must be 'auto', 'none' or 'gradient'"):
        run_active_learning(evaluator=PopulationToy(), budget=60, subspace="pls")
