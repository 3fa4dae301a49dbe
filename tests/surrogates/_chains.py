"""Analytic direct chains with ``TailEvaluator``'s interface, for
:mod:`flutterrisk.surrogates.chain_importance`: each mechanism class's matched speed
is a function of the standard-normal features, ``V_f`` their minimum, and ``gradient``
gives the classes' speed gradients (as
:func:`~flutterrisk.virtual_tests.gradients.class_speed_gradients` does on a deck)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flutterrisk.virtual_tests.store import RunResult

V_D = 185.2


@dataclass
class Grad:
    classes: tuple[str, ...]
    eas: np.ndarray
    grads: np.ndarray  # (n_classes, n_features) of the speeds

    def directions(self) -> np.ndarray:
        return (self.grads / np.linalg.norm(self.grads, axis=1, keepdims=True)).T

    @property
    def gradients(self) -> np.ndarray:
        return self.grads


class Chain:
    """Classes ``c`` with ``V_c(u) = v0_c (1 - cov_c * h_c(u))``; ``h_c`` and its
    gradient given."""

    n_freq = 2
    v_dive = V_D

    def __init__(self, n: int, classes: dict) -> None:  # type: ignore[type-arg]
        self.n = n
        self.classes = classes  # name -> (v0, cov, h, dh)
        self.feature_names = [f"z{i}" for i in range(n)]
        self.calls = 0
        self.grad_calls = 0

    def identity(self) -> dict:  # type: ignore[type-arg]
        return {"deck_sha256": "toy-chain", "model_generator_version": "toy 1",
                "v_dive": self.v_dive}

    def speeds(self, u: np.ndarray) -> dict[str, float]:
        return {c: v0 * (1 - cv * h(u)) for c, (v0, cv, h, _) in self.classes.items()}

    def evaluate_features(self, features: np.ndarray, rng=None) -> RunResult:  # type: ignore[no-untyped-def]
        self.calls += 1
        u = np.asarray(features, dtype=float)
        cs = self.speeds(u)
        c = min(cs, key=lambda k: cs[k])
        return RunResult(-1, u, "ok", cs[c], 10.0, c, c, class_flutter_speed=cs,
                         natural_frequencies=np.array([5.0, 16.0]))

    def gradient(self, u: np.ndarray) -> Grad:
        self.grad_calls += 1
        self.calls += 1  # its matched search
        names = tuple(self.classes)
        cs = self.speeds(u)
        return Grad(names, np.array([cs[c] for c in names]),
                    np.stack([-v0 * cv * dh(u) for v0, cv, _, dh in
                              (self.classes[c] for c in names)]))


def linear(a: np.ndarray):  # type: ignore[no-untyped-def]
    a = a / np.linalg.norm(a)
    return (lambda u: float(a @ u)), (lambda u: a)


def two_branch_chain(n: int, beta1: float, beta2: float, m: float) -> Chain:
    """Two linear classes along z0 and z1 (orthogonal), failing at ``beta_k``."""
    target = m * V_D
    cls = {}
    for name, beta, i, cv in (("fin", beta1, 0, 0.03), ("rudder", beta2, 1, 0.02)):
        e = np.zeros(n)
        e[i] = 1.0
        v0 = target / (1 - cv * beta)  # V = target where z_i = beta
        h, dh = linear(e)
        cls[name] = (v0, cv, h, dh)
    return Chain(n, cls)
