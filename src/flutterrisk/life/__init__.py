"""Service life of a damage-tolerant composite structure: damage, inspection, repair.

- :mod:`flutterrisk.life.history`: formulation 1, the POF of a given history [E13];
- :mod:`flutterrisk.life.model`: damage types, POD curves, inspections, repair and the
  residual flutter-speed model protocol (default: rule of mixtures [E12]);
- :mod:`flutterrisk.life.simulate`: formulation 2, Monte Carlo of random histories;
- :mod:`flutterrisk.life.residual`: residual flutter speeds from a fitted surrogate or
  the direct chain (feature rows of the run stores' damage features), and
  :class:`~flutterrisk.life.residual.TabulatedResidual`, a surrogate tabulated once
  over the damage state for the numba kernel.
"""

from flutterrisk.life.history import HistoryResult, history_pof, parse_history
from flutterrisk.life.model import (
    DamageState,
    DamageType,
    Inspection,
    PODCurve,
    Repair,
    ResidualFlutterModel,
    RuleOfMixturesModel,
    default_damage_types,
    default_inspections,
)
from flutterrisk.life.residual import (
    DamageFeatureMap,
    FeatureResidualModel,
    TabulatedResidual,
    chain_residual_model,
    surrogate_residual_model,
    tail_chain,
)
from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives

__all__ = [
    "DamageFeatureMap",
    "DamageState",
    "DamageType",
    "FeatureResidualModel",
    "HistoryResult",
    "ImportanceSampling",
    "Inspection",
    "LifeConfig",
    "PODCurve",
    "Repair",
    "ResidualFlutterModel",
    "RuleOfMixturesModel",
    "TabulatedResidual",
    "chain_residual_model",
    "default_damage_types",
    "default_inspections",
    "history_pof",
    "parse_history",
    "simulate_lives",
    "surrogate_residual_model",
    "tail_chain",
]
