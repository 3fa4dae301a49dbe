"""What the surrogate estimators offer beyond the predictive-distribution protocol.

The protocol every surrogate meets is :class:`~flutterrisk.reliability.distributions.
PredictiveModel` (``predictive_mean_std``), and for a flutter-speed surrogate
:class:`~flutterrisk.reliability.distributions.SpeedSurrogate` (``predict``,
``predictive_distribution``); it lives in :mod:`flutterrisk.reliability.distributions`
because the POF quadrature consumes it (:func:`~flutterrisk.reliability.distributions.
from_predictive`) and ``reliability`` may not import ``surrogates``. The capabilities
here are those of the mixture-of-experts estimators only; a consumer asks
``isinstance(model, MechanismClassifier)`` instead of probing attribute names.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["ExpertsModel", "MechanismClassifier"]


@runtime_checkable
class MechanismClassifier(Protocol):
    """A surrogate that names the critical flutter mechanism of each row
    (``MinOfExpertsGP``, ``MixtureOfExpertsGP``)."""

    def predict_mechanism(self, X: ArrayLike) -> NDArray[Any]:
        """Most probable critical mechanism class per row of ``X``."""


@runtime_checkable
class ExpertsModel(MechanismClassifier, Protocol):
    """A :class:`MechanismClassifier` with one expert per mechanism class (fitted
    attributes ``experts_`` and ``classes_``)."""

    def expert_predictions(self, X: ArrayLike
                           ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Each expert's predictive mean and std, arrays ``(n_rows, n_classes)``."""
