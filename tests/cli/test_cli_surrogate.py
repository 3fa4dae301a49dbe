"""``flutterrisk surrogate train|validate|info|retrain|active`` end to end on a small synthetic
store; each action is an argparse sub-command (issue 26)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from flutterrisk.cli import main
from surrogates._artifact_store import FEATURES, write_store


def _run(args: list[str]) -> int:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return main(args)


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict]:
    """(store, artifact folder, train --json document)."""
    d = tmp_path_factory.mktemp("cli")
    runs = write_store(d / "runs.nc", 30, seed=1)
    out, js = d / "surrogates" / "tail", d / "train.json"
    assert _run(["surrogate", "train", str(runs), "--out", str(out), "--holdout", "0.3",
                 "--seed", "3", "--json", str(js)]) == 0
    return runs, out, json.loads(js.read_text())


def test_train_writes_artifact_and_card(trained: tuple[Path, Path, dict]) -> None:
    runs, out, doc = trained
    assert (out / "model.skops").is_file() and (out / "card.json").is_file()
    assert doc == json.loads((out / "card.json").read_text())
    assert doc["feature_names"] == list(FEATURES) and doc["model"] == "min-of-experts"
    assert doc["n_train"] == 21 and doc["n_holdout"] == 9 and doc["seed"] == 3
    assert doc["deck_sha256"] == "synthetic-deck" and doc["training_store"] == str(runs)
    for key in ("class_accuracy", "ks_distance", "q2", "rmse"):
        assert key in doc["metrics"]


def test_info_prints_the_card(trained: tuple[Path, Path, dict], tmp_path: Path,
                              capsys: pytest.CaptureFixture[str]) -> None:
    _, out, doc = trained
    js = tmp_path / "info.json"
    assert _run(["surrogate", "info", str(out), "--json", str(js)]) == 0
    assert json.loads(js.read_text()) == doc
    text = capsys.readouterr().out
    assert "MinOfExpertsGP" in text and "features (3): x0, x1, x2" in text
    assert "mechanism classes: fin, rudder" in text
    assert f"checked: card_sha256 {doc['card_sha256'][:12]}..." in text


def test_info_json_to_stdout(trained: tuple[Path, Path, dict],
                             capsys: pytest.CaptureFixture[str]) -> None:
    _, out, doc = trained
    assert _run(["surrogate", "info", str(out), "--json", "-"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out) == doc and "MinOfExpertsGP" in cap.err


def test_validate_on_another_store(trained: tuple[Path, Path, dict], tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    _, out, doc = trained
    other = write_store(tmp_path / "holdout.nc", 40, seed=2)
    js = tmp_path / "v.json"
    assert _run(["surrogate", "validate", str(out), str(other), "--json", str(js)]) == 0
    v = json.loads(js.read_text())
    assert v["metrics"]["n"] == 40 and v["card_metrics"] == doc["metrics"]
    assert v["metrics"]["class_accuracy"] >= 0.9
    assert "class_accuracy" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["validate", "{art}", "{bad}"], "run store features do not match the surrogate's card: "
                                     "the store lacks ['x2'] and has extra ['z']"),
    (["info", "{tmp}/none"], "surrogate '{tmp}/none' not found"),
    (["validate", "{art}", "{deck}"], "run store '{deck}' comes from another deck "
                                      "(deck_sha256 another..., the surrogate's synthetic-de...)"),
    (["train", "{tmp}/none.nc", "--out", "{tmp}/s"], "run store '{tmp}/none.nc' not found"),
])
def test_input_errors_exit_1(argv: list[str], message: str,
                             trained: tuple[Path, Path, dict], tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    bad = write_store(tmp_path / "bad.nc", 8, seed=4, features=("x0", "x1", "z"))
    deck = write_store(tmp_path / "deck.nc", 8, seed=4, deck_sha256="another")
    fill = {"art": str(trained[1]), "bad": str(bad), "deck": str(deck),
            "tmp": str(tmp_path)}
    assert _run(["surrogate", *(a.format(**fill) for a in argv)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flutterrisk surrogate: error: ")
    assert message.format(**fill) in err[0]


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "r.nc"], "surrogate train: error: the following arguments are required: --out"),
    (["validate", "s"], "surrogate validate: error: the following arguments are required: RUNS"),
    (["info", "s", "--out", "x"], "surrogate info: error: unrecognized arguments: --out x"),
    (["train", "r.nc", "--out", "s", "--model", "kriging"], "invalid choice: 'kriging'"),
    ([], "surrogate: error: the following arguments are required: ACTION"),
    (["squash", "s"], "invalid choice: 'squash'"),
])
def test_usage_errors_exit_2(argv: list[str], message: str,
                             capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["surrogate", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "message"), [
    (["retrain", "s"], "surrogate retrain: error: the following arguments are required: RUNS"),
    (["active", "--model", "t.bdf"], "the following arguments are required: --budget"),
    (["active", "--budget", "9"], "surrogate active needs --model DECK"),
    (["active", "x", "--budget", "9", "--model", "t.bdf"], "unrecognized arguments: x"),
    (["info", "s", "--budget", "4"], "surrogate info: error: unrecognized arguments: --budget"),
    (["info", "s", "--subspace", "gradient"], "unrecognized arguments: --subspace gradient"),
    (["validate", "s", "r", "--population", "p.nc"],
     "surrogate validate: error: unrecognized arguments: --population p.nc"),
    (["info", "s", "--no-residual"], "unrecognized arguments: --no-residual"),
    (["validate", "s", "r", "--model", "gp"], "unrecognized arguments: --model gp"),
    (["train", "r.nc", "--out", "s", "--no-original"],
     "surrogate train: error: unrecognized arguments: --no-original"),
])
def test_usage_errors_of_retrain_and_active(argv: list[str], message: str,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["surrogate", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_retrain_prints_metric_changes(trained: tuple[Path, Path, dict], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    _, out, doc = trained
    more = write_store(tmp_path / "more.nc", 30, seed=5)
    js = tmp_path / "retrain.json"
    dest = tmp_path / "v2"
    assert _run(["surrogate", "retrain", str(out), str(more), "--out", str(dest),
                 "--json", str(js)]) == 0
    card = json.loads(js.read_text())
    assert card == json.loads((dest / "card.json").read_text())
    assert card["version"] == 2 and card["previous"]["metrics"] == doc["metrics"]
    assert card["n_train"] + card["n_holdout"] == 60
    text = capsys.readouterr().out
    assert "metric changes (new - old):" in text and "ks_distance:" in text
    # another deck: exit 1, one line
    other = write_store(tmp_path / "deck.nc", 10, seed=6, deck_sha256="another")
    assert _run(["surrogate", "retrain", str(out), str(other), "--out", str(dest)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "comes from another deck" in err[0]


def test_active_replays_a_store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``surrogate active --runs DIR`` without a model replays the store of a finished
    run (written here by the library with a cheap analytic chain) to the same estimate."""
    from flutterrisk.surrogates.active_chain import run_active_learning
    from surrogates.test_surrogate_active_chain import ChainToy

    store = tmp_path / "runs.nc"
    ref = run_active_learning(evaluator=ChainToy(), runs=store, budget=80, seed=3, n_dim=2)
    js = tmp_path / "active.json"
    assert _run(["surrogate", "active", "--runs", str(store), "--budget", "80", "--seed", "3",
                 "--json", str(js)]) == 0
    doc = json.loads(js.read_text())
    assert doc["pof"] == ref.pof and doc["n_solved"] == 0
    assert doc["n_replayed"] == ref.n_calls
    assert "POF P[V_f <= 1.15 V_D]" in capsys.readouterr().out
    # a budget below the replayed run's solves stops it unconverged: exit 3
    assert _run(["surrogate", "active", "--runs", str(store), "--budget", "5", "--seed",
                 "3"]) == 3


def test_train_options_reach_the_card(tmp_path: Path) -> None:
    """--expert/--reduction/--n-components are kept on the card (and used by retrain)."""
    runs = write_store(tmp_path / "runs.nc", 30, seed=1)
    out, js = tmp_path / "s", tmp_path / "c.json"
    assert _run(["surrogate", "train", str(runs), "--out", str(out), "--expert", "gp",
                 "--reduction", "pls", "--n-components", "2", "--json", str(js)]) == 0
    card = json.loads(js.read_text())
    assert card["model_options"] == {"expert": "gp", "reduction": "pls", "n_components": 2}
    expert = card["estimator"]["params"]["expert"]
    assert expert["class"] == "flutterrisk.surrogates.gp.FlutterGPRegressor"
    assert expert["params"]["reduction"] == "pls" and expert["params"]["n_components"] == 2
    more = write_store(tmp_path / "more.nc", 20, seed=4)
    assert _run(["surrogate", "retrain", str(out), str(more), "--json", str(js)]) == 0
    assert json.loads(js.read_text())["model_options"] == card["model_options"]


def test_cli_choices_are_the_librarys() -> None:
    from flutterrisk.cli import surrogate as cli
    from flutterrisk.surrogates import artifact

    assert cli.EXPERTS == artifact.EXPERTS and cli.REDUCTIONS == artifact.REDUCTIONS
    assert cli.MODELS == artifact.MODELS


@pytest.mark.parametrize(("argv", "message"), [
    (["train", "r.nc", "--out", "s", "--expert", "kriging"], "invalid choice: 'kriging'"),
    (["info", "s", "--expert", "gp"], "surrogate info: error: unrecognized arguments: --expert"),
    (["retrain", "s", "r.nc", "--reduction", "pls"],
     "surrogate retrain: error: unrecognized arguments: --reduction pls"),
])
def test_train_option_usage_errors(argv: list[str], message: str,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["surrogate", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_linear_expert_with_reduction_is_an_input_error(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    runs = write_store(tmp_path / "runs.nc", 30, seed=1)
    assert _run(["surrogate", "train", str(runs), "--out", str(tmp_path / "s"),
                 "--expert", "linear", "--reduction", "pls"]) == 1
    assert "options of a GP expert" in capsys.readouterr().err


@pytest.mark.parametrize(("damage", "message"), [
    ("model-byte", r"model.skops has SHA-256 .*, the card says"),
    ("edited-metric", "card.json was edited after it was written"),
    ("hostile", "model.skops holds types outside the allow-list of surrogate types, not "
                "loaded (nothing was built): sklearn.preprocessing._function_transformer."
                "FunctionTransformer (ObjectNode)"),
])
def test_info_checks_the_artifact(damage: str, message: str,
                                  trained: tuple[Path, Path, dict], tmp_path: Path,
                                  capsys: pytest.CaptureFixture[str]) -> None:
    """issue 21: info verifies the model as validate does; never exit 0 on a bad one."""
    import re

    import skops.io as sio
    from sklearn.preprocessing import FunctionTransformer

    from flutterrisk.surrogates.artifact import card_digest, load_surrogate

    src = trained[1]
    art = tmp_path / "a"
    art.mkdir()
    for f in ("model.skops", "card.json"):
        (art / f).write_bytes((src / f).read_bytes())
    card = json.loads((art / "card.json").read_text())
    if damage == "model-byte":
        (art / "model.skops").write_bytes((art / "model.skops").read_bytes() + b"\0")
    elif damage == "edited-metric":
        card["metrics"]["q2_all"] = 0.999
        (art / "card.json").write_text(json.dumps(card))
    else:  # a forger who re-hashes both the model and the card
        import hashlib

        model = load_surrogate(src).model
        model.experts_[0].expert_ = FunctionTransformer()
        (art / "model.skops").write_bytes(sio.dumps(model))
        card["model_sha256"] = hashlib.sha256((art / "model.skops").read_bytes()).hexdigest()
        card["card_sha256"] = card_digest(card)
        (art / "card.json").write_text(json.dumps(card))
    assert _run(["surrogate", "info", str(art)]) == 1
    cap = capsys.readouterr()
    err = cap.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("flutterrisk surrogate: error: ")
    assert re.search(message if damage == "model-byte" else re.escape(message), err[0])
    assert "0.999" not in cap.out


def test_other_versions_warn_in_one_line(trained: tuple[Path, Path, dict], tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    """issue 20: a card of other library versions: one warning line of ours on stderr."""
    from flutterrisk.surrogates.artifact import card_digest

    art = tmp_path / "a"
    art.mkdir()
    for f in ("model.skops", "card.json"):
        (art / f).write_bytes((trained[1] / f).read_bytes())
    card = json.loads((art / "card.json").read_text())
    here = card["versions"]["sklearn"]
    card["versions"]["sklearn"] = "1.0.0"
    card["card_sha256"] = card_digest(card)
    (art / "card.json").write_text(json.dumps(card))
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        assert main(["surrogate", "info", str(art)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"flutterrisk surrogate: warning: surrogate {str(art)!r} was written "
                   f"with scikit-learn 1.0.0 (here {here}): its predictions may differ "
                   "slightly; retrain it here ('flutterrisk surrogate retrain') to silence "
                   "this"]


@pytest.mark.parametrize(("action", "has", "lacks"), [
    ("train", ["RUNS", "--out DIR", "--holdout", "--expert", "--reduction"],
     ["--budget", "--plot", "--no-original"]),
    ("validate", ["NAME", "RUNS", "--plot DIR"], ["--out", "--budget", "--holdout"]),
    ("info", ["NAME"], ["--out", "--plot", "--budget", "--seed"]),
    ("retrain", ["NAME", "RUNS", "--out DIR", "--no-original"], ["--expert", "--budget"]),
    ("active", ["--budget N", "--model DECK", "--subspace", "--population"],
     ["--out", "--holdout", "--plot"]),
    ("chain-pof", ["--model DECK", "--margin M", "--method", "--restarts K", "--runs DIR"],
     ["--subspace", "--population", "--holdout"]),
])
def test_each_action_has_its_own_options_and_help(action: str, has: list[str],
                                                  lacks: list[str],
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """``surrogate ACTION --help`` lists that action's options and no other's (before
    issue 26 one parser held every option of every action)."""
    with pytest.raises(SystemExit) as exc:
        main(["surrogate", action, "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: flutterrisk surrogate {action} ")
    assert all(h in text for h in has), text
    assert not [x for x in lacks if x in text], text


_SHIPPED = Path(__file__).resolve().parents[2] / "surrogates"


@pytest.mark.parametrize(("name", "expect"), [
    # the numbers are the shipped cards' metrics (surrogates/<name>/card.json), as _fmt
    # prints them (4 significant digits)
    ("tail2", ["class_accuracy 0.9575, ks_distance 0.05697, q2 0.9682, rmse 2.079 on 400 "
               "runs (0 censored)", "bending_torsion: q2 0.918, rmse 1.292 (108 runs)",
               "torsion_rudder: q2 0.9388, rmse 2.303 (292 runs)"]),
    # a damage-ratio card: q2 is one number, rmse in percent, q2 per damage zone
    ("tail2_damage", ["q2 0.6859, rmse 0.7072 %, noise sd 0.5087 %",
                      "held out: 5-fold cross-validation", "fin_box_skins: q2 0.66",
                      "fittings: q2 0.5699"]),
])
def test_info_on_the_shipped_artifacts(name: str, expect: list[str], tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """``info`` prints the metrics of both shipped cards (tail2_damage's scalar q2 crashed
    it, issue 26); ``--json`` writes the card unchanged."""
    art, js = _SHIPPED / name, tmp_path / "info.json"
    assert _run(["surrogate", "info", str(art), "--json", str(js)]) == 0
    text = capsys.readouterr().out
    for line in expect:
        assert line in text, line
    assert json.loads(js.read_text()) == json.loads((art / "card.json").read_text())


@pytest.fixture
def toy_chain(monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    """``surrogate chain-pof`` on an analytic two-class chain (tests/surrogates/_chains.py:
    linear classes along z0 / z1 failing at beta 3.5 / 3.9 at m 1.7) in place of the
    deck's TailEvaluator and its analytic gradients."""
    import flutterrisk.virtual_tests.deck_evaluator as de
    import flutterrisk.virtual_tests.gradients as gr
    from surrogates._chains import two_branch_chain

    ch = two_branch_chain(6, 3.5, 3.9, 1.7)
    monkeypatch.setattr(de, "TailEvaluator", lambda *a, **k: ch)
    monkeypatch.setattr(gr, "class_speed_gradients", lambda ev, u=None: ch.gradient(u))
    return ch


def test_chain_pof_by_lines_prints_and_writes_json(toy_chain, tmp_path: Path,  # type: ignore[no-untyped-def]
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    from scipy import special

    out = tmp_path / "pof.json"
    code = _run(["surrogate", "chain-pof", "--model", "toy.bdf", "--margin", "1.7",
                 "--budget", "200", "--json", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    d = json.loads(out.read_text())
    p1, p2 = special.ndtr(-3.5), special.ndtr(-3.9)
    # half-spaces: every line crosses at its beta, so the estimate is exact
    assert d["pof"] == pytest.approx(p1 + p2 - p1 * p2, rel=1e-6)
    assert d["resolved"] and d["n_solves"] == toy_chain.calls <= 200
    assert "by FORM design points and line sampling on the direct chain" in text
    assert "fin: beta 3.5000" in text and "rudder: beta 3.9000" in text
    assert "region search: 3 restarts" in text


def test_chain_pof_importance_resumes_and_without_restarts_is_not_trusted(  # type: ignore[no-untyped-def]
        toy_chain, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    runs = tmp_path / "is"
    argv = ["surrogate", "chain-pof", "--model", "toy.bdf", "--margin", "1.7", "--budget",
            "600", "--method", "importance", "--runs", str(runs), "--restarts", "0",
            "--no-residual", "--json", "-"]
    code = _run(argv)
    first = capsys.readouterr()  # --json -: the JSON on stdout, the text on stderr
    # no region search: reported with its flag, exit 3
    assert code == 3
    assert "NOT TRUSTED" in first.err and "no region search" in first.err
    n_first = toy_chain.calls
    assert _run(argv) == 3
    again = capsys.readouterr()
    # the second run solves only the design points (the samples come from the store)
    d1, d2 = json.loads(first.out), json.loads(again.out)
    assert d2["pof"] == d1["pof"] and d2["n_replayed"] == d1["n_samples"]
    assert toy_chain.calls - n_first == d1["n_design_solves"]


def test_chain_pof_e9_integrates_the_airspeed(toy_chain, tmp_path: Path,  # type: ignore[no-untyped-def]
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """``--e9 V_S``: [E9] at Y = 1 on the toy chain, against the 1-D integral over the
    airspeed of ``1 - prod_k (1 - P[V_k < V_S V_a / m])`` (tests/surrogates/
    test_chain_e9.py's reference)."""
    import math

    from scipy import integrate, special

    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED as FR

    vs, m = 362.88, 1.16
    out = tmp_path / "e9.json"
    code = _run(["surrogate", "chain-pof", "--model", "toy.bdf", "--margin", str(m),
                 "--e9", str(vs), "--budget", "300", "--no-residual", "--json", str(out)])
    text = capsys.readouterr().out
    assert code == 0, text
    d = json.loads(out.read_text())

    def f(xi: float) -> float:
        t = vs * (FR.mu - FR.beta * math.log(-float(special.log_ndtr(xi)))) / m
        log_safe = sum(float(special.log_ndtr((1 - t / v0) / cv)) for v0, cv, _, _ in
                       toy_chain.classes.values())
        return math.exp(-0.5 * xi * xi) / math.sqrt(2 * math.pi) * -math.expm1(log_safe)

    exact = integrate.quad(f, -10, 12, points=[0, 2, 4, 6], epsrel=1e-9, limit=400)[0]
    # linear classes: every line alike; the FORM intersection of the two regions
    # through the shared airspeed is the only approximation (2.2e-3 here, 2026-12-25,
    # both regions near 2e-4; 4e-4 in test_chain_e9 at 3e-6)
    assert d["pof"] == pytest.approx(exact, rel=5e-3)
    assert d["resolved"] and "[E9] at Y = 1, P[V_a > 1.16 V_f / 362.88]" in text
    with pytest.raises(SystemExit):
        main(["surrogate", "chain-pof", "--model", "t.bdf", "--margin", "1.2", "--e9", "360",
              "--method", "importance"])
    assert "--e9 goes with --method lines" in capsys.readouterr().err


def test_chain_pof_store_options_need_importance(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["surrogate", "chain-pof", "--model", "t.bdf", "--margin", "1.7", "--runs", "r"])
    assert exc.value.code == 2
    assert "--runs and --v-max are options of --method importance" in capsys.readouterr().err
