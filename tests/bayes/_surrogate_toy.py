"""A cheap synthetic surrogate problem with a known truth (tests and the benchmark).

Three standardised structural features ``x ~ N(0, I)``; two flutter mechanisms
(deck units, ``V_DFS`` ~ 1):

    V_1 = 1.00 + 0.08 x0 + 0.04 x1          (broad, "fin")
    V_2 = 1.06 + 0.010 x2                   (narrow, "rudder")

and three natural frequencies [Hz] a ground vibration test measures:

    f_1 = 16.3 (1 + 0.03 x0 + 0.01 x2)
    f_2 = 18.2 (1 + 0.02 x1 - 0.015 x0)
    f_3 = 13.0 (1 + 0.02 x2 + 0.01 x1)

The GPs are trained on ``n_train`` runs with label noise 1e-3 (so the fitted white
noise stays off its bound). Fitting them takes about a second.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from flutterrisk.surrogates import FlutterGPRegressor, MinOfExpertsGP, MixtureOfExpertsGP

N_FEATURES = 3
CLASSES = ("fin", "rudder")
MODES = ("mode_1", "mode_2", "mode_3")


def speeds(X: np.ndarray) -> np.ndarray:
    return np.c_[1.0 + 0.08 * X[:, 0] + 0.04 * X[:, 1], 1.06 + 0.010 * X[:, 2]]


def frequencies(X: np.ndarray) -> np.ndarray:
    return np.c_[16.3 * (1 + 0.03 * X[:, 0] + 0.01 * X[:, 2]),
                 18.2 * (1 + 0.02 * X[:, 1] - 0.015 * X[:, 0]),
                 13.0 * (1 + 0.02 * X[:, 2] + 0.01 * X[:, 1])]


@dataclass
class Toy:
    X: np.ndarray
    min_of_experts: MinOfExpertsGP
    gp: FlutterGPRegressor
    frequency: dict[str, FlutterGPRegressor]
    mixture: Any = None


def make_toy(n_train: int = 40, seed: int = 0, mixture: bool = False,
             n_modes: int = 3) -> Toy:
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n_train, N_FEATURES))
    V = speeds(X) + 1e-3 * rng.standard_normal((n_train, 2))
    F = frequencies(X) + 1e-3 * rng.standard_normal((n_train, 3))
    moe = MinOfExpertsGP(random_state=0).fit(X, V, class_names=list(CLASSES))
    gp = FlutterGPRegressor(random_state=0).fit(X, V.min(axis=1))
    freq = {MODES[i]: FlutterGPRegressor(random_state=0).fit(X, F[:, i])
            for i in range(n_modes)}
    mix = MixtureOfExpertsGP(random_state=0).fit(X, V, class_names=list(CLASSES)) \
        if mixture else None
    return Toy(X, moe, gp, freq, mix)
