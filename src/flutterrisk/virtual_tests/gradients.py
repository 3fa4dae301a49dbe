"""Analytic gradients of each mechanism's flutter speed with respect to the run features.

:func:`class_speed_gradients` differentiates the flutter crossing of every mechanism
class of a matched-point deck (tail-gen 2) with respect to the standard-normal
random-field features ``u`` of :class:`~flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`.
It is what an active subspace of the flutter limit state is built from
(:func:`flutterrisk.surrogates.active_chain.run_active_learning`, ``subspace=
"gradient"``): one gradient per mechanism at the nominal structure gives the directions
in the 157-dimensional feature space along which the two flutter speeds change, so a
kriging model of the limit state can work in two coordinates instead of 157.

Method, per class ``c`` with its matched crossing (density ratio ``sigma_c``, true
airspeed ``V_c``, frequency ``f_c``):

1. the modal problem of the variant at the crossing's density, ``T(omega, V) x = 0``
   with the deck's ``Q_hh`` at the matched Mach number;
2. the derivatives of the generalised matrices with the mode shapes ``Phi`` held
   fixed, ``dM_hh/du_j = Phi^T (dM_g/du_j) Phi`` and ``dK_hh/du_j = Phi^T (dK_g/du_j)
   Phi``; ``dM_g/du_j``, ``dK_g/du_j`` are forward differences (step ``step``) of the
   assembled g-set matrices of the variant, since the field -> property -> element
   matrix map (log-normal factors, thickness cubed in bending) has no analytic
   derivative in the FE code. They cost one assembly per feature (~0.15 s each on the
   tail), no eigen or flutter solve;
3. :func:`flutterrisk.flutter.sensitivity.flutter_speed_sensitivity` (``method="pk"``):
   the analytic ``dV/du_j`` of the neutral point at fixed density.

What comes out is the gradient of the crossing's true airspeed **at fixed density**.
The matched equivalent airspeed moves along the Mach line, ``EAS = sqrt(sigma) M
a(sigma)`` with ``V_c(sigma, u) = M a(sigma)``; by the implicit-function theorem its
gradient is the fixed-density gradient times one scalar per class, so the *directions*
are exact (to first order in the fixed mode shapes) and only the lengths differ. The
structural damping's dependence on the modal frequencies (SDAMP) is not differentiated.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flutterrisk.errors import InputError

__all__ = ["ClassSpeedGradients", "class_speed_gradients"]


@dataclass(frozen=True)
class ClassSpeedGradients:
    """Gradients of the mechanism classes' flutter crossings at one point.

    Attributes
    ----------
    features : ndarray (n_features,)
        The standard-normal features of the point.
    classes : tuple of str
        Mechanism classes that cross in the analysed range (one row each below).
    eas : ndarray (n_classes,)
        Matched flutter equivalent airspeed of each class [m/s].
    tas : ndarray (n_classes,)
        True airspeed of the crossing [m/s].
    sigma : ndarray (n_classes,)
        Density ratio of the matched crossing.
    gradients : ndarray (n_classes, n_indices)
        ``dV_tas/du_j`` at the crossing's fixed density [m/s per unit feature], for
        the features ``indices``.
    indices : ndarray of int (n_indices,)
        Features differentiated (all by default).
    """

    features: NDArray[np.float64]
    classes: tuple[str, ...]
    eas: NDArray[np.float64]
    tas: NDArray[np.float64]
    sigma: NDArray[np.float64]
    gradients: NDArray[np.float64]
    indices: NDArray[np.int64]

    def directions(self) -> NDArray[np.float64]:
        """Unit gradient directions, shape ``(n_features, n_classes)``."""
        g = self.gradients
        norm = np.linalg.norm(g, axis=1, keepdims=True)
        return np.asarray((g / np.where(norm > 0, norm, 1.0)).T, dtype=float)


def class_speed_gradients(evaluator: Any, features: NDArray[np.float64] | None = None, *,
                          step: float = 1e-3, indices: Sequence[int] | None = None
                          ) -> ClassSpeedGradients:
    """``dV/du`` of every mechanism class's flutter crossing (see the module doc).

    Parameters
    ----------
    evaluator : TailEvaluator
        Direct chain of a matched-point deck (``evaluator.matched_settings()`` not
        None), no damage features.
    features : ndarray (n_features,), optional
        Standard-normal field features of the point (default: 0, the nominal); the
        field residual is 0 (the conditional-mean field).
    step : float
        Forward-difference step of the assembled matrices in feature units (> 0).
    indices : sequence of int, optional
        Only these features (default all): one assembly each.

    Returns
    -------
    ClassSpeedGradients

    Raises
    ------
    InputError
        Not a matched-point deck, features of the wrong length or non-finite, a bad
        step, or no class crossing at the point.
    """
    ms = evaluator.matched_settings()
    if ms is None:
        raise InputError("class_speed_gradients needs a matched-point deck (a PKNL FLUTTER "
                         "card at one Mach number, as tail2.bdf); this deck has none")
    fm = evaluator.field_model
    n = int(fm.n_features)
    u0 = np.zeros(n) if features is None else np.asarray(features, dtype=float).reshape(-1)
    if u0.size != n:
        raise InputError(f"features has {u0.size} values, the field has {n} features")
    if not np.all(np.isfinite(u0)):
        raise InputError("features contain non-finite values")
    if not (isinstance(step, int | float) and np.isfinite(step) and step > 0):
        raise InputError(f"step must be a finite number > 0, got {step!r}")
    idx = np.arange(n) if indices is None else np.asarray(indices).reshape(-1)
    if idx.size == 0 or not np.issubdtype(idx.dtype, np.integer) or idx.min() < 0 \
            or idx.max() >= n or np.unique(idx).size != idx.size:
        raise InputError(f"indices must be distinct integers in 0..{n - 1}, got "
                         f"{np.asarray(indices).tolist()!r}")
    # on the evaluator's BLAS threads: the base point is then the run's own, bit for bit
    with evaluator.blas_limited():
        return _gradients(evaluator, ms, fm, u0, idx, float(step))


def _gradients(evaluator: Any, ms: dict[str, Any], fm: Any, u0: NDArray[np.float64],
               idx: NDArray[Any], step: float) -> ClassSpeedGradients:
    """The body of :func:`class_speed_gradients` on checked arguments."""
    from flutterrisk.flutter.results import FlutterPoint
    from flutterrisk.flutter.sensitivity import flutter_speed_sensitivity
    from flutterrisk.uncertainty.variants import build_variant
    from flutterrisk.virtual_tests.matched import RHO0, matched_search

    ch = evaluator.chain()

    def variant(u: NDArray[np.float64]) -> Any:
        return build_variant(ch.deck, fm.field_from_features(u), fm)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fe, modes = evaluator.variant_modes(variant(u0))
        mp = evaluator.matched_problem(ch, modes)
        prob, dm = mp["problem"], mp["modes"]
        res = matched_search(prob, ms["mach"], mp["classify"], mp["classes"], ms["v_min_eas"],
                             ms["v_max_eas"], sigma_start=ms["sigma_start"])
    found = [(c, x) for c, x in res.by_class.items() if x is not None]
    if not found:
        raise InputError(f"no mechanism class crosses below {ms['v_max_eas']:.6g} m/s EAS "
                         "at this point: there is no flutter speed to differentiate")
    phi = np.asarray(dm.shapes, dtype=float)
    k0, m0 = fe.assemble_g()
    params: dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for j in idx:
            uj = u0.copy()
            uj[j] += step
            kj, mj = evaluator.variant_fe(variant(uj)).assemble_g()
            params[str(j)] = (phi.T @ ((mj - m0) @ phi) / step,
                              phi.T @ ((kj - k0) @ phi) / step)
    grads = np.empty((len(found), idx.size))
    for r, (_, x) in enumerate(found):
        p = dataclasses.replace(prob, density=RHO0 * x.sigma)
        pt = FlutterPoint(velocity=x.tas, frequency_hz=x.frequency, density=RHO0 * x.sigma,
                          mach=ms["mach"], mode=x.mode, mechanism=x.mechanism,
                          kind="flutter", reduced_frequency=float("nan"),
                          dynamic_pressure=float("nan"), damping_slope=float("nan"))
        sens = flutter_speed_sensitivity(p, params, point=pt, method="pk")
        grads[r] = [sens[str(j)].dv_dtheta for j in idx]
    return ClassSpeedGradients(
        features=u0, classes=tuple(c for c, _ in found),
        eas=np.array([x.eas for _, x in found]), tas=np.array([x.tas for _, x in found]),
        sigma=np.array([x.sigma for _, x in found]), gradients=grads,
        indices=idx.astype(np.int64))
