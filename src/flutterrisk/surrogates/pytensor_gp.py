"""A trained :class:`~flutterrisk.surrogates.gp.FlutterGPRegressor` as PyTensor expressions.

:func:`gp_mean_var` builds the predictive mean and variance of a fitted GP (kernel
``C * RBF + White`` evaluated against the stored training set) as symbolic functions
of a PyTensor input matrix, so PyMC models can put priors on the run features and
differentiate through the surrogate (NUTS). The expressions repeat exactly what
:meth:`FlutterGPRegressor.predict` computes::

    z = (x - x_mean) / x_scale,   t = z W            (W: the learned reduction, or I)
    k_i(t) = c exp(-|(t - t_i) / l|^2 / 2)
    mean  = y_mean + y_scale * k(t) . alpha
    var   = y_scale^2 * (c + noise - k(t)^T (K + jitter I)^-1 k(t))

(the variance includes the fitted white noise, as scikit-learn's predictive std does).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import linalg

from flutterrisk.errors import InputError
from flutterrisk.surrogates.gp import FlutterGPRegressor, rbf_parts


def gp_input_map(model: FlutterGPRegressor) -> tuple[np.ndarray, np.ndarray]:
    """The affine map ``t = x A + b`` from run features to the GP's reduced, scaled inputs.

    ``A = diag(1 / x_scale) W`` and ``b = -(x_mean / x_scale) W`` (``W`` the learned
    reduction, or the identity).

    Parameters
    ----------
    model : FlutterGPRegressor
        The fitted surrogate.

    Returns
    -------
    A : ndarray (n_features, n_components)
    b : ndarray (n_components,)
    """
    if not hasattr(model, "gp_"):
        raise InputError("gp_input_map needs a fitted FlutterGPRegressor")
    d = model.x_mean_.size
    W = np.eye(d) if model.projection_ is None else np.asarray(model.projection_, dtype=float)
    A = W / model.x_scale_[:, None]
    b = -(model.x_mean_ / model.x_scale_) @ W
    return A, b


def gp_mean_var_reduced(model: FlutterGPRegressor, t: Any) -> tuple[Any, Any]:
    """Symbolic predictive mean and variance at the GP's own reduced inputs ``t``.

    Parameters
    ----------
    model : FlutterGPRegressor
        Fitted, kernel ``C * RBF + White``.
    t : pytensor TensorVariable (n, n_components)
        Reduced, scaled inputs (``x A + b`` of :func:`gp_input_map`).

    Returns
    -------
    mean, var : TensorVariable (n,)
        [deck units, deck units^2].
    """
    import pytensor.tensor as pt

    if not hasattr(model, "gp_"):
        raise InputError("gp_mean_var needs a fitted FlutterGPRegressor")
    c, ls, noise = rbf_parts(model.gp_.kernel_)
    gp = model.gp_
    Ttr = np.asarray(gp.X_train_, dtype=float)
    ls = np.broadcast_to(ls, (Ttr.shape[1],)).astype(float)
    # L^-1 (not (K + jitter I)^-1): var = c + noise - |L^-1 k|^2 as scikit-learn forms it,
    # without the cancellation of an explicit inverse of an ill-conditioned K
    Linv = linalg.solve_triangular(gp.L_, np.eye(gp.L_.shape[0]), lower=True)
    T = pt.as_tensor_variable(t)
    D = (T[:, None, :] - Ttr[None, :, :]) / ls
    K = c * pt.exp(-0.5 * pt.sum(D * D, axis=2))  # (n, n_train)
    mean = model.y_mean_ + model.y_scale_ * pt.dot(K, gp.alpha_)
    V = pt.dot(K, Linv.T)
    quad = pt.sum(V * V, axis=1)
    var = model.y_scale_**2 * pt.maximum(c + noise - quad, 1e-300)
    return mean, var


def gp_mean_var(model: FlutterGPRegressor, x: Any) -> tuple[Any, Any]:
    """Symbolic predictive mean and variance of ``model`` at inputs ``x``.

    Parameters
    ----------
    model : FlutterGPRegressor
        Fitted, with the default kernel structure ``C * RBF + White``.
    x : pytensor TensorVariable (n, n_features) or (n_features,)
        Run features [the store's feature units].

    Returns
    -------
    mean, var : TensorVariable
        Shape ``(n,)`` (or scalars for a vector ``x``) [deck units, deck units^2].
    """
    import pytensor.tensor as pt

    if not hasattr(model, "gp_"):
        raise InputError("gp_mean_var needs a fitted FlutterGPRegressor")
    vec = getattr(x, "ndim", 2) == 1
    xx = pt.as_tensor_variable(x)
    X2 = xx[None, :] if vec else xx
    Z = (X2 - model.x_mean_) / model.x_scale_
    T = Z if model.projection_ is None else pt.dot(Z, model.projection_)
    mean, var = gp_mean_var_reduced(model, T)
    if vec:
        return mean[0], var[0]
    return mean, var


__all__ = ["gp_input_map", "gp_mean_var", "gp_mean_var_reduced"]
