"""Named input features of a virtual test and flutter-mechanism classes.

Features are what the surrogates of step 5 learn from: the random-field features of
:class:`~flutterrisk.uncertainty.random_fields.RandomFieldModel` (standard-normal
panel means and leading KL coefficients, lumped-mass and bush factors) followed, when
damage is sampled, by the damage features of
:func:`~flutterrisk.uncertainty.damage.damage_features`.

Mechanism classes: a natural mode is *rudder-dominated* when more than half of its
modal kinetic energy (``phi^T M phi`` restricted to the rudder's DOFs over the total)
sits in the rudder; a flutter point is of class ``"rudder"`` when one of its two most
participating modes is rudder-dominated, else ``"fin"`` (fin bending-torsion).

A deck's side file may declare another rule (``"mechanism_classes"``, see
:func:`mechanism_classifier`): tail-gen 2 classes a flutter point by the
participation of the fin's first bending mode, because both of its mechanisms
involve fin torsion and the rudder, and only the bending share tells them apart.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import scipy.sparse as sp

from flutterrisk.errors import InputError
from flutterrisk.uncertainty.damage import damage_features

__all__ = [
    "DAMAGE_FEATURES",
    "RUDDER_ENERGY_CLASSES",
    "feature_names",
    "group_rigid",
    "mechanism_class",
    "mechanism_classifier",
    "rudder_energy_fractions",
]


DAMAGE_FEATURES: tuple[str, ...] = tuple(damage_features(None))


def feature_names(field_names: Sequence[str], with_damage: bool) -> list[str]:
    """Field feature names, then the damage feature names if ``with_damage``.

    Parameters
    ----------
    field_names : sequence of str
        The random-field feature names.
    with_damage : bool
        Append :data:`DAMAGE_FEATURES`.

    Returns
    -------
    list of str
        The run store's feature names, in order.
    """
    return [*field_names, *(DAMAGE_FEATURES if with_damage else ())]


def rudder_energy_fractions(shapes: np.ndarray, mass: sp.spmatrix | np.ndarray,
                            rudder_dofs: np.ndarray) -> np.ndarray:
    """Fraction of each mode's kinetic energy in the rudder DOFs.

    Parameters
    ----------
    shapes : (n_dof, n_modes) array
        Mode shapes in the DOF set of ``mass``.
    mass : (n_dof, n_dof) sparse or dense matrix
        The mass matrix.
    rudder_dofs : (n_r,) int array
        Indices of the rudder's DOFs in that set.

    Returns
    -------
    ndarray, shape (n_modes,)
        ``phi_r^T M_rr phi_r / phi^T M phi`` of each mode (0 for a mode of zero
        kinetic energy).
    """
    phi = np.asarray(shapes, dtype=float)
    if phi.ndim != 2 or phi.shape[0] != mass.shape[0]:
        raise InputError(f"shapes {phi.shape} do not match the mass matrix {mass.shape}")
    mphi = mass @ phi
    total = np.einsum("ij,ij->j", phi, mphi)
    r = np.asarray(rudder_dofs, dtype=np.int64)
    mask = np.zeros(phi.shape[0], dtype=bool)
    mask[r] = True
    # energy of the rudder part: phi_r^T M_rr phi_r
    m_rr = mass[np.ix_(r, r)] if not sp.issparse(mass) else sp.csr_matrix(mass)[r][:, r]
    part = np.einsum("ij,ij->j", phi[r], m_rr @ phi[r])
    return np.divide(part, total, out=np.zeros_like(total), where=total > 0)


def mechanism_class(participation: Sequence[float], rudder_fraction: np.ndarray,
                    threshold: float = 0.5) -> str:
    """``"rudder"`` if one of the two most participating modes is rudder-dominated.

    Parameters
    ----------
    participation : sequence of float
        Participation of each used mode in the flutter mode.
    rudder_fraction : ndarray
        Rudder energy fraction of each used mode (:func:`rudder_energy_fractions`).
    threshold : float, optional
        Rudder energy fraction above which a mode is rudder-dominated.

    Returns
    -------
    str
        ``"rudder"``, ``"fin"``, or ``""`` for an empty participation.
    """
    p = np.asarray(participation, dtype=float)
    if p.size == 0:
        return ""
    top = np.argsort(-p)[:2]
    return "rudder" if np.any(np.asarray(rudder_fraction)[top] > threshold) else "fin"


RUDDER_ENERGY_CLASSES: tuple[str, ...] = ("fin", "rudder")


def mechanism_classifier(spec: dict | None, rudder_fraction: np.ndarray
                         ) -> tuple[tuple[str, ...], Callable[[Any], str]]:
    """Class names and the participation -> class rule a deck's side file declares.

    Parameters
    ----------
    spec : dict or None
        The side file's ``"mechanism_classes"`` entry. ``None`` (or ``{"rule":
        "rudder_energy"}``): classes ``("fin", "rudder")`` by
        :func:`mechanism_class`. ``{"rule": "first_mode_participation", "names":
        [A, B], "threshold": t}``: class ``A`` when the first (lowest) used mode's
        participation is at least ``t``, else ``B``. ``{"rule": "single", "names":
        [A]}``: one class ``A`` for every run (a deck with one flutter mechanism, or whose
        mechanisms have not been told apart: ``flutterrisk init``'s default).
        ``{"rule": "nearest_centroid", "names": [A, B, ...], "centroids": [[...], ...],
        "rigid_modes": r}``: the class whose centroid (participation over the used modes,
        the first ``r`` summed into one coordinate) is nearest to the run's normalised
        participation (drafted by ``flutterrisk init`` from a pilot sample).
    rudder_fraction : (n_modes,) array
        Rudder energy fraction of each used mode (the ``rudder_energy`` rule).

    Returns
    -------
    classes : tuple of str
        The class names.
    classify : callable
        Participation vector -> class name (``""`` for an empty one).

    Raises
    ------
    InputError
        Unknown rule, or names/threshold missing or malformed (the message names it).
    """
    if spec is None or spec.get("rule", "rudder_energy") == "rudder_energy":
        fr = np.asarray(rudder_fraction, dtype=float)
        return RUDDER_ENERGY_CLASSES, lambda q: mechanism_class(list(q), fr)
    rule = spec.get("rule")
    if rule == "nearest_centroid":
        return _nearest_centroid(spec)
    if rule == "single":
        names = spec.get("names")
        if not (isinstance(names, (list, tuple)) and len(names) == 1
                and isinstance(names[0], str) and names[0]):
            raise InputError(f"mechanism_classes: rule 'single' needs 'names' = [one class "
                             f"name], got {names!r}")
        only = str(names[0])
        return (only,), lambda q: only if np.asarray(q).size else ""
    if rule != "first_mode_participation":
        raise InputError(f"mechanism_classes: unknown rule {rule!r}; valid: "
                         "'rudder_energy', 'first_mode_participation', 'single', "
                         "'nearest_centroid'")
    names = spec.get("names")
    if not (isinstance(names, (list, tuple)) and len(names) == 2
            and all(isinstance(n, str) and n for n in names) and names[0] != names[1]):
        raise InputError(f"mechanism_classes: 'names' must be two distinct class names, "
                         f"got {names!r}")
    t = spec.get("threshold")
    if not isinstance(t, (int, float)) or not 0.0 < float(t) < 1.0:
        raise InputError(f"mechanism_classes: 'threshold' must be in (0, 1), got {t!r}")
    first, other, thr = str(names[0]), str(names[1]), float(t)

    def classify(q: Any) -> str:
        p = np.asarray(q, dtype=float)
        if p.size == 0:
            return ""
        return first if p[0] >= thr else other

    return (first, other), classify


def group_rigid(participation: np.ndarray, rigid_modes: int) -> np.ndarray:
    """Participation with the first ``rigid_modes`` modes summed into one coordinate.

    Rigid-body modes at ~0 Hz span a subspace whose basis is arbitrary: which of them a
    run's flutter picks means nothing.

    Parameters
    ----------
    participation : ndarray, shape (n_runs, n_modes) or (n_modes,)
        Participations (rows: runs, or one run).
    rigid_modes : int
        Leading modes summed (0 or 1: none).

    Returns
    -------
    ndarray
        Shape ``(n_runs, n_modes - rigid_modes + 1)`` (``rigid_modes > 1``), else
        ``(n_runs, n_modes)``; 2-D for one run too. Rows normalised to sum 1 (a zero
        row stays 0).
    """
    p = np.atleast_2d(np.asarray(participation, dtype=float))
    r = int(rigid_modes)
    if r > 1:
        p = np.hstack([p[:, :r].sum(axis=1, keepdims=True), p[:, r:]])
    tot = p.sum(axis=1, keepdims=True)
    return np.divide(p, tot, out=np.zeros_like(p), where=tot > 0)


def _nearest_centroid(spec: dict) -> tuple[tuple[str, ...], Callable[[Any], str]]:
    names, cents = spec.get("names"), spec.get("centroids")
    if not (isinstance(names, (list, tuple)) and len(names) >= 2
            and all(isinstance(n, str) and n for n in names) and len(set(names)) == len(names)):
        raise InputError(f"mechanism_classes: rule 'nearest_centroid' needs 'names' = two or "
                         f"more distinct class names, got {names!r}")
    try:
        c = np.asarray(cents, dtype=float)
    except (TypeError, ValueError):
        c = np.zeros((0, 0))
    if c.ndim != 2 or c.shape[0] != len(names) or c.shape[1] < 1 or not np.isfinite(c).all():
        raise InputError(f"mechanism_classes: 'centroids' must be one list of numbers per "
                         f"class name ({len(names)}), got {cents!r}")
    r = spec.get("rigid_modes", 0)
    if isinstance(r, bool) or not isinstance(r, int) or r < 0:
        raise InputError(f"mechanism_classes: 'rigid_modes' must be an integer >= 0, got {r!r}")
    labels = tuple(str(n) for n in names)

    def classify(q: Any) -> str:
        p = np.asarray(q, dtype=float).reshape(-1)
        if p.size == 0:
            return ""
        g = group_rigid(p, r)[0]
        m = c.shape[1]
        g = np.pad(g, (0, max(0, m - g.size)))[:m]
        return labels[int(np.argmin(((c - g) ** 2).sum(axis=1)))]

    return labels, classify
