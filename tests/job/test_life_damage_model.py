"""Which residual model the life stages use (issue 23): the deck's damage surrogate by
default, the rule of mixtures only when named (labelled an assumption)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from flutterrisk.errors import InputError
from flutterrisk.job import run as jr
from flutterrisk.job.config import validate_config
from flutterrisk.life.model import RuleOfMixturesModel
from flutterrisk.life.residual import TabulatedResidual
from flutterrisk.life.simulate import LifeConfig
from flutterrisk.provenance import file_sha256

TINY = Path(__file__).with_name("tiny_job.toml")


def _cfg(**life):  # type: ignore[no-untyped-def]
    raw = tomllib.loads(TINY.read_text())
    raw["life"].update(life)
    return validate_config(raw, base=TINY.parent, source=TINY)


def _deck_sha256(cfg):  # type: ignore[no-untyped-def]
    return file_sha256(cfg.path("model", "deck"))


def test_default_is_the_decks_damage_surrogate() -> None:
    cfg = _cfg()
    folder = jr._damage_surrogate_folder(cfg, _deck_sha256(cfg))
    assert folder is not None and folder.name == "tail2_damage"


def test_rule_of_mixtures_only_when_named_and_labelled() -> None:
    cfg = _cfg(damage_model="rule_of_mixtures")
    dm = jr._life_damage_model(cfg, _deck_sha256(cfg), LifeConfig(), jr._Progress(False))
    res, info = dm.residual, dm.to_dict()
    assert isinstance(res, RuleOfMixturesModel) and info["source"] == "rule_of_mixtures"
    assert info["assumption"].startswith("ASSUMPTION")
    assert "no damage surrogate" not in info["assumption"]
    # its 150 mm hole: sqrt(1 - 0.2 q w(x)) averaged over the span, a ~4 % drop
    assert 0.94 < info["hole_150mm"]["mean_ratio"] < 0.98


def test_no_surrogate_for_another_deck_falls_back_labelled() -> None:
    cfg = _cfg()
    dm = jr._life_damage_model(cfg, "0" * 64, LifeConfig(),
                               jr._Progress(False))
    res, info = dm.residual, dm.to_dict()
    assert isinstance(res, RuleOfMixturesModel)
    assert "no damage surrogate of this deck" in info["assumption"]


def test_surrogate_path_of_another_kind_is_refused() -> None:
    cfg = _cfg(damage_model="../../surrogates/tail2")
    with pytest.raises(InputError, match="is not a damage surrogate"):
        jr._damage_surrogate_folder(cfg, _deck_sha256(cfg))


@pytest.mark.slow  # over 20 s on an idle 2-core machine (budget: docs/DESIGN.md 'Test budget')
def test_named_surrogate_is_tabulated_for_the_life_config() -> None:
    cfg = _cfg(damage_model="../../surrogates/tail2_damage")
    dm = jr._life_damage_model(cfg, _deck_sha256(cfg), LifeConfig(), jr._Progress(False))
    res, base, info = dm.residual, dm.config, dm.to_dict()
    assert isinstance(res, TabulatedResidual)
    res.check_config(base)
    # rates per area: the life model's skin is the zones' total area (m^2)
    assert base.skin_area == pytest.approx(info["skin_area_m2"]) and 24 < base.skin_area < 26
