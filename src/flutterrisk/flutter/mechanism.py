"""Flutter mechanism labels: which natural modes take part in an eigenvector.

Participation measure (documented choice): with the flutter eigenvector ``xi``
in the model's generalised coordinates and the generalised mass diagonal
``M_ii``, mode ``i`` participates with the kinetic-energy-like share::

    w_i = M_ii |xi_i|^2 / sum_j M_jj |xi_j|^2 .

It is independent of the eigenvector's complex scaling and of the units of each
coordinate's mass normalisation; it sums to 1. For mass-normalised modes it is the
plain ``|xi_i|^2`` share.
"""

from __future__ import annotations

import numpy as np

from flutterrisk.errors import InputError
from flutterrisk.modal import ModalModel

__all__ = [
    "label_from_participation",
    "mechanism_label",
    "participation",
]


def participation(eigvec: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """Normalised modal participation ``w_i`` (see module docstring).

    Parameters
    ----------
    eigvec : (n,) array_like of complex
        Eigenvector in generalised coordinates.
    mass : (n, n) array_like
        Generalised mass (only its diagonal is used).

    Returns
    -------
    (n,) ndarray
        Non-negative shares summing to 1 (uniform for a zero vector).
    """
    x = np.asarray(eigvec, dtype=complex).reshape(-1)
    m = np.abs(np.diag(np.asarray(mass, dtype=float)))
    if m.size != x.size:
        raise InputError(f"eigvec has {x.size} entries but the mass is {m.size} x {m.size}")
    if not np.all(np.isfinite(x)):
        raise InputError("eigvec has non-finite entries")
    w = m * np.abs(x) ** 2
    s = float(w.sum())
    if s <= 0:
        return np.full(x.size, 1.0 / x.size)
    return w / s


def mechanism_label(
    eigvec: np.ndarray, model: ModalModel, threshold: float = 0.15
) -> tuple[str, tuple[float, ...]]:
    """Mechanism label and participation of a flutter eigenvector.

    Parameters
    ----------
    eigvec : (n,) array_like of complex
        Flutter eigenvector in the model's generalised coordinates.
    model : ModalModel
        Supplies the generalised mass diagonal and the mode names.
    threshold : float
        Modes whose share is at least ``threshold`` (in ``(0, 1]``) are named;
        the strongest is always named, and so is the runner-up when it alone is
        below ``threshold`` but carries at least ``threshold / 5``.

    Returns
    -------
    label : str
        Names of the participating modes, strongest first, joined by ``" + "``
        (e.g. ``"plunge + pitch"``).
    participation : tuple of float
        Shares of all modes in model order (sum 1).
    """
    w = participation(eigvec, model.mass)
    return label_from_participation(w, model.names, threshold), tuple(float(v) for v in w)


def label_from_participation(
    shares: np.ndarray, names: tuple[str, ...], threshold: float = 0.15
) -> str:
    """Mechanism label from participation shares (the rule of :func:`mechanism_label`).

    Modes with a share of at least ``threshold`` are named, strongest first; the
    strongest is always named. Flutter is a coupling, so when a single mode dominates
    its strongest partner is named too if it carries at least ``threshold / 5``
    (e.g. BAH's flutter: 86 % mode 3, 8 % mode 2).

    Parameters
    ----------
    shares : (n_modes,) ndarray
        Participation shares (:func:`participation`), summing to 1.
    names : tuple of str
        The modes' names.
    threshold : float
        Least share of a named mode.

    Returns
    -------
    str
        The names joined by ``" + "``, strongest first.
    """
    if not (0.0 < float(threshold) <= 1.0):
        raise InputError(f"threshold must be in (0, 1], got {threshold!r}")
    w = np.asarray(shares, dtype=float).reshape(-1)
    if w.size != len(names):
        raise InputError(f"{w.size} participation shares but {len(names)} mode names")
    order = np.argsort(-w, kind="stable")
    chosen = [int(i) for i in order if w[i] >= threshold] or [int(order[0])]
    if len(chosen) == 1 and w.size > 1 and w[order[1]] >= threshold / 5.0:
        chosen.append(int(order[1]))
    return " + ".join(names[i] for i in chosen)
