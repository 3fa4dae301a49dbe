"""Every shipped case (analyses/cases/*) samples with PyMC's NUTS and with nutpie (both
locked) from the sampler's default start (no initvals): r_hat <= 1.01 and no
divergences, free and derived (POF) variables alike. The default run checks one small
case with short chains; the full check (every case, three seeds, 4 chains x 1000 draws)
is marked slow."""

from __future__ import annotations

from pathlib import Path

import pytest

from flutterrisk.bayes.fleet_case import read_fleet_case, run_fleet_case

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                                        "ignore::RuntimeWarning")

CASES = sorted((Path(__file__).resolve().parents[2] / "analyses" / "cases").glob("*.*"))


def _run(path: Path, seed: int, draws: int, chains: int, sampler: str = "pymc") -> dict:
    cfg = read_fleet_case(path)
    cfg["method"] = "bayes"
    cfg["bayes"] = {**cfg.get("bayes", {}), "draws": draws, "tune": 1000,
                    "chains": chains, "cores": min(chains, 2), "sampler": sampler}
    return run_fleet_case(cfg, seed=seed).to_dict()


@pytest.mark.pymc
def test_shipped_case_converges_short() -> None:
    res = _run(next(p for p in CASES if p.name == "redesigned_fleet.toml"), 0, 500, 2)
    d = res["diagnostics"]
    assert d["max_rhat"] <= 1.01 and d["divergences"] == 0, d
    assert set(d["pof"]) == {"pof_flaps_retracted", "pof_flaps_extended"}
    post = res["posterior"]
    # MCSE printed and stored beside each posterior POF mean
    assert 0 < post["pof_flaps_retracted"]["mcse"] < post["pof_flaps_retracted"]["mean"]


@pytest.mark.slow
@pytest.mark.parametrize("sampler", ["pymc", "nutpie"])
@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("path", CASES, ids=[p.name for p in CASES])
def test_every_shipped_case_converges(path: Path, seed: int, sampler: str) -> None:
    d = _run(path, seed, 1000, 4, sampler)["diagnostics"]
    print(f"{path.name} seed {seed} {sampler}: r_hat max {d['max_rhat']:.4f}, ESS bulk min "
          f"{d['min_ess_bulk']:.0f}, tail min {d['min_ess_tail']:.0f}, divergences "
          f"{d['divergences']}")
    assert d["max_rhat"] <= 1.01 and d["divergences"] == 0, d
    assert d["min_ess_bulk"] >= 400 and d["min_ess_tail"] >= 400, d
