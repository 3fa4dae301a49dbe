"""Residual flutter speed of damaged/repaired intervals from a surrogate or the direct chain.

The interface the life Monte Carlo calls is
:class:`~flutterrisk.life.model.ResidualFlutterModel`:
``residual_flutter_speed(damage_state) -> V_f / V_D`` per constant-damage interval
(plus ``time_segments``). This module plugs a fitted step-7 surrogate
(:mod:`flutterrisk.surrogates`, trained on a run store whose features include the
damage features of :func:`flutterrisk.uncertainty.damage.damage_features`) or any
function of the same feature rows (the direct flutter chain on request) into it.

Feature rows
------------
Every damage ``j`` present in an interval becomes one row of the surrogate's features
(:class:`DamageFeatureMap`): ``damage.present = 1``; ``damage.size`` the damage size
(mm, the simulation's size multiplier applied) in deck length units;
``damage.hole`` 1 for the ``"hole"`` type; ``damage.x/y/z`` the deck coordinates of
the life model's skin location ``(x spanwise, y chordwise)`` by a linear map
``origin + x * span + y * chord``; ``damage.stiffness_factor`` the [E12] residual
element stiffness of the life model, ``1 - min(W_D/W, 1)(1 - k_damaged/k)``, after
repair ``f + r (1 - f)``; ``damage.repaired``; ``damage.added_mass`` (deck mass
units, 0 unless repaired); every other feature (random-field coefficients,
``damage.element``) takes its ``baseline`` value (default 0: the nominal structure
of a standardised random field). The undamaged row has the damage features of
``damage_features(None)``.

Several damages in one interval
-------------------------------
The run stores hold one damage per run, so the surrogate knows single damages only.
Interval ratio from the single-damage ratios ``r_j = V(row_j) / V(undamaged)`` (an
assumption; all three agree for one damage):

- ``combine="loss_sum"`` (default): each ratio read as a torsional-stiffness loss
  under the ``V ~ sqrt(GJ)`` law of the rule-of-mixtures model, ``L_j = 1 - r_j^2``,
  the losses added, ``ratio = sqrt(max(1 - sum L_j, 0.01))``: the rule-of-mixtures
  superposition (exactly that model when repairs add no mass), the conservative
  choice;
- ``combine="product"``: ``prod r_j`` (independent effects; higher speeds than
  ``loss_sum`` when damages overlap in time: on the default life the fleet POF was
  0.6 times the loss-sum one, tests/life/test_life_residual.py);
- ``combine="min"``: the worst single damage only (least conservative).

The interval's flutter speed is
``v0[life] * ratio * (1 + damping_sensitivity (damping_growth - 1) t)`` (``v0``: the
sampled undamaged speed in ``V_D`` units, margin included; the damping factor as in
:class:`~flutterrisk.life.model.RuleOfMixturesModel`, off by default). Relative
ratios keep the surrogate's units out of the life model: only ``V_damaged /
V_undamaged`` is used.

Tabulation (the fast path)
--------------------------
A surrogate called per interval from Python runs ~1e4 lives/s. Given the life
configuration, a single damage's feature row is a function of its type, repair state,
size over element width ``q = size / W(x)`` and skin location ``(x, y)`` only (the
residual stiffness, restored fraction and repair mass are the configuration's), so
:class:`TabulatedResidual` evaluates the surrogate's ratio once on a grid over
``(type, repaired, q, x, y)`` (one batch ``predict``; axes the surrogate cannot see
collapse to one node) and the numba kernel
(:func:`flutterrisk.life._kernels.tabulated_kernel`) reads it by trilinear
interpolation inside the life loop, with the same interval combination and damping
factor. The interpolation error (second order in the node spacing, ~1e-4 in the ratio
at the default 33 x 33 x 17 nodes on a smooth surrogate; measured against the model
when the table is built: ``interpolation_error``) moves the speed by that fraction;
through ``POF ~ exp(-(V - mu) / beta)`` the life POF by ~ ``V dr / beta`` relative
(2 % for ``dr = 1e-4``, ``beta = 0.0063 V_D``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.checks import finite_scalar, non_negative, positive
from flutterrisk.errors import InputError
from flutterrisk.life.model import DamageState
from flutterrisk.reliability.distributions import PointPredictor
from flutterrisk.uncertainty.damage import damage_features

__all__ = [
    "DAMAGE_FEATURE_NAMES",
    "DEFAULT_TABLE_POINTS",
    "DamageFeatureMap",
    "FeatureResidualModel",
    "TabulatedResidual",
    "cached",
    "chain_residual_model",
    "combine_intervals",
    "damage_surrogate_table",
    "single_damage_ratios",
    "surrogate_residual_model",
    "tail_chain",
    "zone_edges",
    "zone_of",
]

#: damage feature names of the run stores, in store order
DAMAGE_FEATURE_NAMES: tuple[str, ...] = tuple(damage_features(None))
_COMBINE = ("loss_sum", "product", "min")


def _vec3(name: str, v: ArrayLike) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=float).ravel()
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be 3 finite numbers, got {v!r}")
    return a


@dataclass(frozen=True)
class DamageFeatureMap:
    """Life-model damage -> surrogate feature row (see the module docstring).

    Parameters
    ----------
    feature_names : sequence of str
        The surrogate's features, in its order (e.g. the artifact card's
        ``feature_names``); must contain at least one damage feature.
    length_unit_m : float
        Deck length unit in metres (sizes are converted from mm), default 1e-3 (mm).
    mass_unit_kg : float
        Deck mass unit in kg (repair masses are converted from kg), default 1000
        (the tonne of an mm-t-s deck).
    origin, span, chord : 3 floats
        Deck coordinates of the skin location ``origin + x span + y chord``.
    baseline : mapping, optional
        Values of the other features (default 0 each).
    """

    feature_names: tuple[str, ...]
    length_unit_m: float = 1e-3
    mass_unit_kg: float = 1000.0
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    span: tuple[float, float, float] = (0.0, 0.0, 1.0)
    chord: tuple[float, float, float] = (1.0, 0.0, 0.0)
    baseline: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        names = tuple(str(n) for n in self.feature_names)
        if len(set(names)) != len(names):
            raise InputError("surrogate feature names must be unique")
        if not set(names) & (set(DAMAGE_FEATURE_NAMES) - {"damage.element"}):
            raise InputError("the surrogate has no damage features (damage.size, "
                             "damage.stiffness_factor, ...): it was not trained on damaged "
                             "runs (run store with --damage)")
        unknown = sorted(set(self.baseline) - set(names))
        if unknown:
            raise InputError(f"baseline names features the surrogate lacks: {unknown}")
        object.__setattr__(self, "feature_names", names)
        object.__setattr__(self, "length_unit_m", positive("length_unit_m", self.length_unit_m))
        object.__setattr__(self, "mass_unit_kg", positive("mass_unit_kg", self.mass_unit_kg))
        for k in ("origin", "span", "chord"):
            object.__setattr__(self, k, tuple(_vec3(k, getattr(self, k))))
        object.__setattr__(self, "baseline", {str(k): finite_scalar(f"baseline[{k!r}]", v)
                                              for k, v in self.baseline.items()})

    def _base_row(self) -> NDArray[np.float64]:
        undamaged = damage_features(None)
        return np.array([self.baseline.get(n, undamaged.get(n, 0.0))
                         for n in self.feature_names], dtype=float)

    def undamaged(self) -> NDArray[np.float64]:
        """The feature row of the undamaged structure, shape (1, n_features)."""
        return self._base_row()[None, :]

    def rows(self, state: DamageState) -> NDArray[np.float64]:
        """One feature row per damage-interval pair of ``state`` (pairs order)."""
        j = state.pair_damage
        rep = state.pair_repaired
        X = np.repeat(self._base_row()[None, :], j.size, axis=0)
        ratio = np.minimum(state.size[j] / state.width[j], 1.0)
        f = 1.0 - ratio * (1.0 - state.residual_stiffness[j])
        f = np.where(rep, f + state.restored_fraction[j] * (1.0 - f), f)
        xyz = (np.asarray(self.origin)[None, :] + state.x[j][:, None] * np.asarray(self.span)
               + state.y[j][:, None] * np.asarray(self.chord))
        hole_t = np.array([n == "hole" for n in state.type_names], dtype=bool)
        hole = hole_t[state.damage_type[j]] if hole_t.size else np.zeros(j.size, dtype=bool)
        cols = {"damage.present": np.ones(j.size),
                "damage.size": state.size[j] * 1e-3 / self.length_unit_m,
                "damage.hole": hole.astype(float),
                "damage.x": xyz[:, 0], "damage.y": xyz[:, 1], "damage.z": xyz[:, 2],
                "damage.stiffness_factor": f, "damage.repaired": rep.astype(float),
                "damage.added_mass": np.where(rep, state.added_mass[j], 0.0)
                / self.mass_unit_kg}
        for c, name in enumerate(self.feature_names):
            if name in cols and name not in self.baseline:
                X[:, c] = cols[name]
        return X


@dataclass(frozen=True)
class FeatureResidualModel:
    """A :class:`~flutterrisk.life.model.ResidualFlutterModel` from a function of feature rows.

    Parameters
    ----------
    speed : callable
        ``speed(X) -> V_f`` for feature rows ``X`` (n, n_features), any speed unit
        (only ratios to the undamaged row are used): a surrogate's ``predict`` or the
        direct chain (:func:`cached`).
    features : DamageFeatureMap
    combine : {"loss_sum", "product", "min"}
        How single-damage ratios combine in an interval with several damages (module
        docstring).
    damping_growth, damping_sensitivity : float
        Damping growth over the life (>= 1) and the relative flutter-speed gain per
        unit relative damping increase (>= 0), as in the rule-of-mixtures model;
        defaults 1 and 0 (no time dependence).
    segments : int
        Equal life segments when the damping factor is on.
    """

    speed: Callable[[NDArray[np.float64]], ArrayLike]
    features: DamageFeatureMap
    combine: str = "loss_sum"
    damping_growth: float = 1.0
    damping_sensitivity: float = 0.0
    segments: int = 8

    def __post_init__(self) -> None:
        if not callable(self.speed):
            raise InputError("speed must be callable(X) -> flutter speeds")
        if not isinstance(self.features, DamageFeatureMap):
            raise InputError("features must be a DamageFeatureMap")
        if self.combine not in _COMBINE:
            raise InputError(f"combine must be one of {_COMBINE}, got {self.combine!r}")
        g = finite_scalar("damping_growth", self.damping_growth)
        if g < 1.0:
            raise InputError(f"damping_growth must be >= 1 (damping grows), got {g!r}")
        object.__setattr__(self, "damping_sensitivity",
                           non_negative("damping_sensitivity", self.damping_sensitivity))
        if int(self.segments) != self.segments or self.segments < 1:
            raise InputError(f"segments must be an integer >= 1, got {self.segments!r}")

    @property
    def time_segments(self) -> int:
        """Equal life segments for the damping factor (1 if it is off)."""
        on = self.damping_growth > 1.0 and self.damping_sensitivity > 0.0
        return int(self.segments) if on else 1

    def _predict(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        v = np.asarray(self.speed(X), dtype=float).ravel()
        if v.shape != (X.shape[0],):
            raise InputError(f"speed returned {v.shape[0]} values for {X.shape[0]} rows")
        if not np.all(np.isfinite(v) & (v > 0)):
            bad = int(np.argmax(~(np.isfinite(v) & (v > 0))))
            raise InputError(f"speed returned a non-positive or non-finite flutter speed "
                             f"{v[bad]!r} for feature row {X[bad].tolist()}")
        return v

    def damage_ratios(self, state: DamageState) -> NDArray[np.float64]:
        """``V(damage row) / V(undamaged)`` of each damage-interval pair."""
        v_ref = float(self._predict(self.features.undamaged())[0])
        if state.pair_damage.size == 0:
            return np.zeros(0)
        return self._predict(self.features.rows(state)) / v_ref

    def __call__(self, state: DamageState) -> NDArray[np.float64]:
        """Flutter speed of each interval of ``state`` (units of ``V_D``)."""
        return combine_intervals(state, self.damage_ratios(state), self.combine,
                                  self.damping_growth, self.damping_sensitivity)


def combine_intervals(state: DamageState, r: NDArray[np.float64], combine: str,
                      damping_growth: float, damping_sensitivity: float
                      ) -> NDArray[np.float64]:
    """Flutter speed of each interval of ``state`` from its damages' speed ratios (the
    module docstring's combination rules).

    Parameters
    ----------
    state : DamageState
        The damage state of a block of lives (pairs of interval and damage).
    r : ndarray (n_pairs,)
        ``V_damaged / V_undamaged`` of each pair's damage.
    combine : {"loss_sum", "product", "min"}
        How several damages of one interval combine: summed losses of ``r^2``, the
        product of the ratios, or the smallest ratio.
    damping_growth, damping_sensitivity : float
        Structural-damping growth over the life and the speed's sensitivity to it
        (1 and 0: none).

    Returns
    -------
    ndarray (n_intervals,)
        Interval speeds in units of the lives' undamaged speeds ``state.v0``.
    """
    n = state.n_intervals
    if combine == "loss_sum":
        loss = np.bincount(state.pair_interval, 1.0 - r * r, minlength=n)
        ratio = np.sqrt(np.maximum(1.0 - loss, 0.01))
    elif combine == "product":
        ratio = np.exp(np.bincount(state.pair_interval, np.log(r), minlength=n))
    else:
        ratio = np.full(n, np.inf)
        np.minimum.at(ratio, state.pair_interval, r)
        ratio[~np.isfinite(ratio)] = 1.0
    damp = 1.0 + damping_sensitivity * (damping_growth - 1.0) * state.midpoint
    return np.asarray(state.v0[state.life] * ratio * damp, dtype=float)


def surrogate_residual_model(surrogate: Any, feature_names: Sequence[str] | None = None,
                             **kwargs: Any) -> FeatureResidualModel:
    """The residual model of a fitted surrogate (estimator or loaded artifact).

    Parameters
    ----------
    surrogate : estimator or SurrogateArtifact
        An estimator with ``predict`` or a loaded
        :class:`~flutterrisk.surrogates.artifact.SurrogateArtifact`, fitted on a run
        store with damage features.
    feature_names : sequence of str, optional
        The surrogate's feature order; default the artifact card's ``feature_names``.
    **kwargs
        :class:`DamageFeatureMap` fields (``length_unit_m``, ``mass_unit_kg``,
        ``origin``, ``span``, ``chord``, ``baseline``) and :class:`FeatureResidualModel`
        options (``combine``, ``damping_growth``, ``damping_sensitivity``,
        ``segments``).

    Returns
    -------
    FeatureResidualModel
        The surrogate's ``predict`` on the rows a :class:`DamageFeatureMap` of
        ``feature_names`` writes.
    """
    est = getattr(surrogate, "model", surrogate)
    if feature_names is None:
        card = getattr(surrogate, "card", None)
        if card is None:
            raise InputError("feature_names are needed for a bare estimator (or pass the "
                             "loaded artifact, whose card names them)")
        feature_names = card["feature_names"]
    if not isinstance(est, PointPredictor):
        raise InputError(f"surrogate {type(est).__name__} has no predict method")
    model_keys = {"combine", "damping_growth", "damping_sensitivity", "segments"}
    fm = DamageFeatureMap(tuple(feature_names),
                          **{k: v for k, v in kwargs.items() if k not in model_keys})
    return FeatureResidualModel(est.predict, fm,
                                **{k: v for k, v in kwargs.items() if k in model_keys})


def cached(fn: Callable[[NDArray[np.float64]], float], decimals: int = 12
           ) -> Callable[[NDArray[np.float64]], NDArray[np.float64]]:
    """Row-wise ``fn(row) -> V_f`` (e.g. one run of the direct flutter chain) for a matrix.

    Rows are rounded to ``decimals`` and each distinct row is evaluated once (and
    remembered across calls): the chain is expensive and a life Monte Carlo repeats the
    same damage in every interval it is present in.

    Parameters
    ----------
    fn : callable
        ``fn(row) -> V_f`` for one feature row (any speed unit).
    decimals : int, optional
        Decimals the rows are rounded to before the look-up.

    Returns
    -------
    callable
        ``speed(X) -> ndarray`` of shape ``(n,)`` for rows ``X`` (n, n_features); its
        ``cache`` attribute is the memo (row bytes -> speed).
    """
    memo: dict[bytes, float] = {}

    def speed(X: NDArray[np.float64]) -> NDArray[np.float64]:
        Xr = np.round(np.asarray(X, dtype=float), decimals)
        out = np.empty(Xr.shape[0])
        for i, row in enumerate(Xr):
            key = row.tobytes()
            if key not in memo:
                memo[key] = float(fn(row))
            out[i] = memo[key]
        return out

    speed.cache = memo  # type: ignore[attr-defined]
    return speed


def chain_residual_model(evaluate: Callable[[NDArray[np.float64]], float],
                         feature_names: Sequence[str], **kwargs: Any) -> FeatureResidualModel:
    """The residual model of the direct chain: ``evaluate(feature_row) -> V_f`` per row.

    ``evaluate`` rebuilds and solves the damaged (or repaired) structure of one feature
    row (e.g. a :class:`flutterrisk.virtual_tests.deck_evaluator.TailEvaluator` wrapper); rows
    are cached (:func:`cached`). Use for small Monte Carlo runs or to check a surrogate.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(feature_row) -> V_f`` (any speed unit; only ratios are used).
    feature_names : sequence of str
        The feature order of the rows ``evaluate`` reads.
    **kwargs
        :class:`DamageFeatureMap` fields and :class:`FeatureResidualModel` options, as
        :func:`surrogate_residual_model`.

    Returns
    -------
    FeatureResidualModel
        The model on the cached ``evaluate``.
    """
    model_keys = {"combine", "damping_growth", "damping_sensitivity", "segments"}
    fm = DamageFeatureMap(tuple(feature_names),
                          **{k: v for k, v in kwargs.items() if k not in model_keys})
    return FeatureResidualModel(cached(evaluate), fm,
                                **{k: v for k, v in kwargs.items() if k in model_keys})


def tail_chain(evaluator: Any) -> Callable[[NDArray[np.float64]], float]:
    """``evaluate(feature_row) -> V_f``: the direct chain of a tail model for one row.

    ``evaluator`` is a :class:`flutterrisk.virtual_tests.deck_evaluator.TailEvaluator` built with
    a damage option (so it knows the damage zone). A row (the evaluator's own
    ``feature_names``, as :class:`DamageFeatureMap` writes it) becomes a structural
    variant: the random field from the field features (residual 0: the conditional
    mean field); if ``damage.present``, a :class:`~flutterrisk.uncertainty.damage.
    Damage` in the damage-zone element whose centroid is nearest to ``damage.x/y/z``,
    of size ``damage.size`` (clipped to the element width), of type hole or
    delamination, repaired with the restored fraction that gives the row's
    ``damage.stiffness_factor`` from that element's unrepaired [E12] factor (clipped to
    [0, 1]) and ``damage.added_mass``. The variant is solved by the evaluator's chain;
    a run without flutter in the analysed range or a failed solve is an error (the life
    model needs a speed). Wrap with :func:`chain_residual_model` (cached rows).

    Parameters
    ----------
    evaluator : TailEvaluator
        A tail evaluator built with a damage option.

    Returns
    -------
    callable
        ``evaluate(row) -> float``, the flutter speed of the row's variant (the
        evaluator's speed unit), run on the evaluator's BLAS thread limit.

    Raises
    ------
    InputError
        The evaluator has no damage zone, or a damage-zone element has no centroid in
        the side file (at once); a row of the wrong length or without a flutter speed
        (when called).
    """
    from flutterrisk.uncertainty.damage import Damage
    from flutterrisk.uncertainty.variants import build_variant

    dm = getattr(evaluator, "_damage", None)
    if dm is None:
        raise InputError("the tail evaluator has no damage zone (damage='none'); build it "
                         "with a damage option, e.g. damage='random'")
    ch = evaluator.chain()
    fm = evaluator.field_model
    names = list(evaluator.feature_names)
    col = {n: i for i, n in enumerate(names)}
    nf = len(fm.feature_names)
    els = [int(e) for e in dm.elements]
    widths = np.asarray(dm.widths, dtype=float)
    missing = [e for e in els if e not in ch.centroids]
    if missing:
        raise InputError(f"damage-zone elements {missing[:5]} have no centroid in the side "
                         "file")
    cents = np.array([ch.centroids[e] for e in els], dtype=float)

    def evaluate(row: NDArray[np.float64]) -> float:
        # on the evaluator's BLAS threads, as its runs: the same numbers in any process
        with evaluator.blas_limited():
            return _evaluate(row)

    def _evaluate(row: NDArray[np.float64]) -> float:
        r = np.asarray(row, dtype=float).ravel()
        if r.size != len(names):
            raise InputError(f"feature row has {r.size} values, the evaluator {len(names)}")
        fs = fm.field_from_features(r[:nf], None)
        dmg = None
        if r[col["damage.present"]] > 0.5:
            p = r[[col["damage.x"], col["damage.y"], col["damage.z"]]]
            i = int(np.argmin(np.linalg.norm(cents - p, axis=1)))
            kind = "hole" if r[col["damage.hole"]] > 0.5 else "delamination"
            size = float(min(r[col["damage.size"]], widths[i]))
            base = Damage(els[i], size, kind, float(widths[i]))  # type: ignore[arg-type]
            repaired = bool(r[col["damage.repaired"]] > 0.5)
            f0 = base.stiffness_factor
            rest = (float(np.clip((r[col["damage.stiffness_factor"]] - f0) / (1.0 - f0),
                                  0.0, 1.0)) if repaired and f0 < 1.0 else 0.0)
            dmg = Damage(els[i], size, kind, float(widths[i]),  # type: ignore[arg-type]
                         repaired, rest, float(r[col["damage.added_mass"]]))
        res = evaluator.evaluate_variant(-1, r, build_variant(ch.deck, fs, fm, dmg))
        v = float(res.flutter_speed)
        if res.status != "ok" or not np.isfinite(v):
            raise InputError(f"direct chain: no flutter speed for feature row "
                             f"(status {res.status!r}: {res.reason}); the life model needs "
                             "one for every interval")
        return v

    return evaluate


#: default table resolution: nodes in size/width, spanwise and chordwise location
DEFAULT_TABLE_POINTS: tuple[int, int, int] = (33, 33, 17)
_COORDS = ("damage.x", "damage.y", "damage.z")


def _points(name: str, v: Any) -> int:
    if isinstance(v, bool) or int(v) != v or v < 2:
        raise InputError(f"{name} must be an integer >= 2 (table nodes), got {v!r}")
    return int(v)


@dataclass(frozen=True)
class TabulatedResidual:
    """A surrogate's single-damage ratios tabulated once, read by the numba life kernel.

    ``ratio[t, r, a, b, c]`` is ``V(damage row) / V(undamaged)``
    (:meth:`FeatureResidualModel.damage_ratios`) of a damage of type ``t`` (index into
    ``type_names``), unrepaired (``r = 0``) or repaired (``r = 1``), of size
    ``q_nodes[a]`` times the element width ``W(x)``, at spanwise ``x_nodes[b]`` and
    chordwise ``y_nodes[c]`` skin location, with the damage type's residual stiffness
    and the repair of the :class:`~flutterrisk.life.simulate.LifeConfig` it was built
    for (:meth:`from_model`, :meth:`from_surrogate`). A damage's ratio is the trilinear
    interpolation in ``(size / W, x, y)``, clamped to the node range (sizes above
    ``q_nodes[-1] W`` read the last node); intervals combine ratios and apply the
    damping factor exactly as :class:`FeatureResidualModel`.

    Axes the surrogate cannot see collapse to one node (exactly): ``y`` unless a
    location feature (``damage.x/y/z``, not fixed by ``baseline``) has a chordwise
    component; ``x`` unless one has a spanwise component or ``damage.size`` is a feature
    and the element width varies; sizes beyond ``W`` only matter through
    ``damage.size`` (the [E12] stiffness factor saturates at ``W``), so ``q_nodes``
    end at 1 unless ``damage.size`` is a feature.

    Calling the instance on a :class:`~flutterrisk.life.model.DamageState` is the NumPy
    reference of the kernel (interpolation by :class:`scipy.interpolate.
    RegularGridInterpolator`, an independent implementation).

    Attributes
    ----------
    ratio : ndarray of float, shape (n_types, 2, n_q, n_x, n_y)
        The tabulated ratios (dimensionless, > 0).
    q_nodes, x_nodes, y_nodes : ndarray of float
        The table's nodes (strictly increasing): size over element width, spanwise
        location (0 root .. 1 tip), chordwise location (0 .. 1).
    type_names : tuple of str
        The damage types of the table's first axis.
    residual_stiffness : tuple of float
        Each type's residual stiffness ``k(damaged)/k`` the table was built with.
    restored_fraction : float
        The repair's restored fraction the table was built with.
    added_mass : float
        The repair's added mass the table was built with (kg).
    element_width : (float, float)
        The life model's element width at root and tip (mm).
    combine : {"loss_sum", "product", "min"}
        How single-damage ratios combine in an interval with several damages, as
        :class:`FeatureResidualModel`.
    damping_growth, damping_sensitivity : float
        The damping factor's parameters, as :class:`FeatureResidualModel`.
    segments : int
        Equal life segments when the damping factor is on.
    interpolation_error : float
        Largest ``|ratio(table) - ratio(model)|`` at ``validation_points`` random damage
        states (uniform in the table's domain, both repair states, all types) measured
        when the table was built; NaN if not measured.
    interpolation_rms : float
        The root mean square of the same differences (NaN if not measured).
    """

    ratio: NDArray[np.float64]
    q_nodes: NDArray[np.float64]
    x_nodes: NDArray[np.float64]
    y_nodes: NDArray[np.float64]
    type_names: tuple[str, ...]
    residual_stiffness: tuple[float, ...]
    restored_fraction: float
    added_mass: float
    element_width: tuple[float, float]
    combine: str = "loss_sum"
    damping_growth: float = 1.0
    damping_sensitivity: float = 0.0
    segments: int = 8
    interpolation_error: float = math.nan
    interpolation_rms: float = math.nan

    def __post_init__(self) -> None:
        nodes = []
        for k in ("q_nodes", "x_nodes", "y_nodes"):
            a = np.ascontiguousarray(getattr(self, k), dtype=float).ravel()
            if a.size < 1 or not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0):
                raise InputError(f"{k} must be finite and strictly increasing")
            object.__setattr__(self, k, a)
            nodes.append(a.size)
        nt = len(self.type_names)
        r = np.ascontiguousarray(self.ratio, dtype=float)
        if r.shape != (nt, 2, *nodes):
            raise InputError(f"ratio table has shape {r.shape}, expected {(nt, 2, *nodes)}")
        if not np.all(np.isfinite(r) & (r > 0)):
            raise InputError("ratio table holds non-positive or non-finite values")
        object.__setattr__(self, "ratio", r)
        if len(self.residual_stiffness) != nt:
            raise InputError("residual_stiffness needs one value per damage type")
        if self.combine not in _COMBINE:
            raise InputError(f"combine must be one of {_COMBINE}, got {self.combine!r}")
        if finite_scalar("damping_growth", self.damping_growth) < 1.0:
            raise InputError(f"damping_growth must be >= 1, got {self.damping_growth!r}")
        non_negative("damping_sensitivity", self.damping_sensitivity)
        if int(self.segments) != self.segments or self.segments < 1:
            raise InputError(f"segments must be an integer >= 1, got {self.segments!r}")

    @property
    def time_segments(self) -> int:
        """Equal life segments for the damping factor (1 if it is off)."""
        on = self.damping_growth > 1.0 and self.damping_sensitivity > 0.0
        return int(self.segments) if on else 1

    @classmethod
    def from_model(cls, model: FeatureResidualModel, cfg: Any = None, *,
                   size_points: int = DEFAULT_TABLE_POINTS[0],
                   x_points: int = DEFAULT_TABLE_POINTS[1],
                   y_points: int = DEFAULT_TABLE_POINTS[2],
                   max_size_ratio: float = 4.0, validation_points: int = 512,
                   rng: Any = 0) -> TabulatedResidual:
        """Tabulate a :class:`FeatureResidualModel` for the lives of ``cfg``.

        Parameters
        ----------
        model : FeatureResidualModel
            The surrogate (or direct chain) hook-up; one batch call of its ``speed``.
        cfg : LifeConfig, optional
            The population the table serves (damage types, repair, element widths);
            default ``LifeConfig()``. :func:`~flutterrisk.life.simulate.simulate_lives`
            refuses a table built for another configuration.
        size_points, x_points, y_points : int
            Nodes (>= 2) in size over element width ``[0, 1]``, spanwise ``[0, 1]``,
            chordwise ``[0, 1]``; default 33, 33, 17 (axes the surrogate cannot see get
            one node). Linear interpolation: the error falls as the square of the
            node spacing.
        max_size_ratio : float
            Largest size over element width tabulated (> 1) when ``damage.size`` is a
            feature: ``size_points // 2`` more equally spaced nodes on
            ``(1, max_size_ratio]``; larger damages read the last node. Default 4.
        validation_points : int
            Random damage states at which the table is checked against ``model``
            (``interpolation_error``); 0 skips the check.
        rng : int, Generator or None
            Seed of the validation states.
        """
        from flutterrisk.life.simulate import LifeConfig

        cfg = LifeConfig() if cfg is None else cfg
        if not isinstance(cfg, LifeConfig):
            raise InputError("cfg must be a LifeConfig")
        if not isinstance(model, FeatureResidualModel):
            raise InputError("model must be a FeatureResidualModel (e.g. from "
                             "surrogate_residual_model)")
        nq = _points("size_points", size_points)
        nx = _points("x_points", x_points)
        ny = _points("y_points", y_points)
        if isinstance(validation_points, bool) or int(validation_points) != validation_points \
                or validation_points < 0:
            raise InputError(f"validation_points must be an integer >= 0, got "
                             f"{validation_points!r}")
        fm = model.features
        used = set(fm.feature_names) - set(fm.baseline)
        coords = [c for c, n in enumerate(_COORDS) if n in used]
        size_on = "damage.size" in used
        w0, w1 = cfg.element_width
        q = np.linspace(0.0, 1.0, nq)
        if size_on:
            qmax = finite_scalar("max_size_ratio", max_size_ratio)
            if qmax <= 1.0:
                raise InputError(f"max_size_ratio must be > 1, got {max_size_ratio!r}")
            q = np.concatenate([q, np.linspace(1.0, qmax, max(nq // 2, 1) + 1)[1:]])
        x_on = any(fm.span[c] != 0.0 for c in coords) or (size_on and w0 != w1)
        y_on = any(fm.chord[c] != 0.0 for c in coords)
        xn = np.linspace(0.0, 1.0, nx) if x_on else np.array([0.5])
        yn = np.linspace(0.0, 1.0, ny) if y_on else np.array([0.5])
        types = cfg.damage_types
        k = np.array([d.residual_stiffness for d in types], dtype=float)
        rep = cfg.repair
        T, R, A, B, C = np.meshgrid(np.arange(len(types)), [0, 1], np.arange(q.size),
                                    np.arange(xn.size), np.arange(yn.size), indexing="ij")
        ratios = model.damage_ratios(_synthetic_state(
            T.ravel(), R.ravel().astype(bool), q[A.ravel()], xn[B.ravel()], yn[C.ravel()],
            cfg, k))
        kw = {"combine": model.combine, "damping_growth": model.damping_growth,
              "damping_sensitivity": model.damping_sensitivity, "segments": model.segments}
        tab = cls(ratios.reshape(T.shape), q, xn, yn, cfg.type_names, tuple(k.tolist()),
                  float(rep.restored_fraction), float(rep.added_mass),
                  (float(w0), float(w1)), **kw)  # type: ignore[arg-type]
        m = int(validation_points)
        if m == 0:
            return tab
        g = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        t_v = g.integers(0, len(types), m)
        r_v = g.random(m) < 0.5
        q_v = g.uniform(0.0, q[-1], m)
        x_v, y_v = g.random(m), g.random(m)
        st = _synthetic_state(t_v, r_v, q_v, x_v, y_v, cfg, k)
        err = float(np.max(np.abs(tab.damage_ratios(st) - model.damage_ratios(st))))
        object.__setattr__(tab, "interpolation_error", err)
        return tab

    @classmethod
    def from_surrogate(cls, surrogate: Any, cfg: Any = None,
                       feature_names: Sequence[str] | None = None, *,
                       size_points: int = DEFAULT_TABLE_POINTS[0],
                       x_points: int = DEFAULT_TABLE_POINTS[1],
                       y_points: int = DEFAULT_TABLE_POINTS[2],
                       max_size_ratio: float = 4.0, validation_points: int = 512,
                       rng: Any = 0, **kwargs: Any) -> TabulatedResidual:
        """Tabulate a fitted surrogate: :func:`surrogate_residual_model` then
        :meth:`from_model` (``kwargs``: the feature map and combination options)."""
        model = surrogate_residual_model(surrogate, feature_names, **kwargs)
        return cls.from_model(model, cfg, size_points=size_points, x_points=x_points,
                              y_points=y_points, max_size_ratio=max_size_ratio,
                              validation_points=validation_points, rng=rng)

    def check_config(self, cfg: Any) -> None:
        """Raise :class:`InputError` unless the table was built for ``cfg``'s damage."""
        k = tuple(float(d.residual_stiffness) for d in cfg.damage_types)
        got = {"damage types": cfg.type_names, "residual stiffness": k,
               "restored fraction": float(cfg.repair.restored_fraction),
               "repair mass": float(cfg.repair.added_mass),
               "element width": tuple(float(w) for w in cfg.element_width)}
        want = {"damage types": self.type_names, "residual stiffness": self.residual_stiffness,
                "restored fraction": self.restored_fraction, "repair mass": self.added_mass,
                "element width": self.element_width}
        for key, v in want.items():
            if got[key] != v:
                raise InputError(f"the residual table was built for {key} {v!r}, the life "
                                 f"configuration has {got[key]!r}: rebuild it "
                                 "(TabulatedResidual.from_surrogate(..., cfg))")

    def _grid_value(self, t: NDArray[np.int64], rep: NDArray[np.bool_], q: NDArray[np.float64],
                    x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
        from scipy.interpolate import RegularGridInterpolator

        axes = [(self.q_nodes, q), (self.x_nodes, x), (self.y_nodes, y)]
        keep = [k for k, (nodes, _) in enumerate(axes) if nodes.size > 1]
        pts = np.column_stack([np.clip(axes[k][1], axes[k][0][0], axes[k][0][-1])
                               for k in keep]) if keep else np.zeros((q.size, 0))
        out = np.empty(q.size)
        for ti in range(len(self.type_names)):
            for ri in (0, 1):
                sel = (t == ti) & (rep == bool(ri))
                if not sel.any():
                    continue
                vals = self.ratio[ti, ri]
                if not keep:
                    out[sel] = vals.ravel()[0]
                    continue
                vals = vals.reshape([vals.shape[k] for k in keep])
                f = RegularGridInterpolator([axes[k][0] for k in keep], vals)
                out[sel] = f(pts[sel])
        return out

    def damage_ratios(self, state: DamageState) -> NDArray[np.float64]:
        """Interpolated ``V(damage)/V(undamaged)`` of each damage-interval pair."""
        j = state.pair_damage
        if j.size == 0:
            return np.zeros(0)
        if tuple(state.type_names) and tuple(state.type_names) != self.type_names:
            raise InputError(f"damage types {state.type_names} differ from the table's "
                             f"{self.type_names}")
        k = np.asarray(self.residual_stiffness)[state.damage_type]
        if not np.allclose(state.residual_stiffness, k, rtol=0, atol=1e-12):
            raise InputError("the damage state's residual stiffness differs from the table's")
        return self._grid_value(state.damage_type[j], state.pair_repaired,
                                state.size[j] / state.width[j], state.x[j], state.y[j])

    def __call__(self, state: DamageState) -> NDArray[np.float64]:
        """Flutter speed of each interval of ``state`` (units of ``V_D``): NumPy reference."""
        return combine_intervals(state, self.damage_ratios(state), self.combine,
                                  self.damping_growth, self.damping_sensitivity)

    def kernel_args(self) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                   NDArray[np.float64], NDArray[np.float64], int, float, float]:
        """Table arrays and options in the order the numba kernel reads them."""
        from flutterrisk.life._kernels import COMBINE_CODES

        return (self.ratio, self.q_nodes, self.x_nodes, self.y_nodes,
                COMBINE_CODES[self.combine], float(self.damping_growth),
                float(self.damping_sensitivity))


def _synthetic_state(t: NDArray[np.int64], rep: NDArray[np.bool_], q: NDArray[np.float64],
                     x: NDArray[np.float64], y: NDArray[np.float64], cfg: Any,
                     k: NDArray[np.float64]) -> DamageState:
    """One damage per interval (one life each) at the given table coordinates."""
    m = t.size
    w0, w1 = cfg.element_width
    width = w0 + (w1 - w0) * x
    idx = np.arange(m, dtype=np.int64)
    return DamageState(
        life=idx, start=np.zeros(m), end=np.ones(m), v0=np.ones(m), damage_life=idx,
        damage_type=np.asarray(t, dtype=np.int64), size=q * width, x=np.asarray(x, float),
        y=np.asarray(y, float), width=width, residual_stiffness=k[t],
        restored_fraction=np.full(m, float(cfg.repair.restored_fraction)),
        added_mass=np.full(m, float(cfg.repair.added_mass)), pair_interval=idx,
        pair_damage=idx, pair_repaired=np.asarray(rep, dtype=bool),
        type_names=cfg.type_names)


# ------------------------------------------------------------------ zoned damage surrogate
def zone_edges(areas: Sequence[float]) -> NDArray[np.float64]:
    """Band edges in the life model's chordwise coordinate ``y`` of zones with ``areas``.

    The life model places a damage uniformly on the unit square ``(x, y)``; with zones
    side by side in ``y``, band ``i`` is ``[edges[i], edges[i + 1])`` of width
    ``area_i / sum(area)``, so the zone of a damage has probability proportional to its
    area (METHOD.md sec. 8: rates per skin area) and ``(y - edges[i]) / width_i`` is the
    chordwise position inside zone ``i``.

    Parameters
    ----------
    areas : sequence of float
        The zones' skin areas (any one area unit), > 0.

    Returns
    -------
    ndarray, shape (n_zones + 1,)
        The edges, from 0 to 1.
    """
    a = np.asarray(areas, dtype=float)
    if a.ndim != 1 or a.size == 0 or np.any(~np.isfinite(a)) or np.any(a <= 0):
        raise InputError(f"zone areas must be positive numbers, got {areas!r}")
    return np.concatenate([[0.0], np.cumsum(a) / a.sum()])


def zone_of(y: ArrayLike, edges: NDArray[np.float64]
            ) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """Zone index (0-based) and chordwise position in the zone of life-model ``y``.

    Parameters
    ----------
    y : array_like
        Chordwise life-model coordinate (clipped to [0, 1]).
    edges : ndarray
        The band edges (:func:`zone_edges`).

    Returns
    -------
    zone : ndarray of int
        The zone of each ``y``.
    position : ndarray of float
        The position inside the zone's band, 0 .. 1.
    """
    yy = np.clip(np.asarray(y, dtype=float), 0.0, 1.0)
    i = np.clip(np.searchsorted(edges, yy, side="right") - 1, 0, edges.size - 2)
    return i.astype(np.int64), (yy - edges[i]) / (edges[i + 1] - edges[i])


def damage_surrogate_table(predict: Callable[[NDArray[np.float64]], ArrayLike],
                           frames: Sequence[Any], cfg: Any = None, *,
                           length_unit_m: float = 1.0, combine: str = "loss_sum",
                           size_points: int = 17, max_size_ratio: float = 2.0,
                           x_points: int = 65, chord_points: int = 3,
                           validation_points: int = 512, rng: Any = 0) -> TabulatedResidual:
    """Tabulate a zoned damage surrogate (:mod:`flutterrisk.surrogates.damage`) for the life
    kernel.

    The damage zones lie side by side in the life model's ``y`` (:func:`zone_edges`,
    by area); ``x`` is the spanwise position in the zone (0 root, 1 tip). A damage of
    life size ``d`` (mm, multiplier applied) at ``x`` in zone ``z`` is, in the finite-
    element model, the fraction ``q = min(d / W_z(x), 1)`` of an element of width
    ``W_z(x)`` (the zone's fitted element width, ``frames[z].element_width``); its
    surrogate input ``loss = q (1 - k)`` for the type's residual stiffness ``k``, times
    ``(1 - r)`` once repaired (restored fraction ``r``), with the repair mass. The
    table's size axis is the life model's ``d / W(x)`` (``cfg.element_width``) on
    ``[0, max_size_ratio]`` (``size_points`` nodes; larger sizes read the last node, by
    then ``q = 1`` in every zone whose element is at most ``max_size_ratio`` times the
    life width); its ``y`` axis has ``chord_points`` nodes inside each band, from
    ``1e-4`` of the band width off its edges (so at most ``2e-4`` of the damages, those
    within that distance of a band edge, read a blend of two zones). Each tabulated
    ratio is the surrogate's over its value at the same place without damage (loss 0,
    mass 0), so that no damage is exactly ratio 1.

    Parameters
    ----------
    predict : callable
        ``predict(F) -> ratios`` on rows of the surrogate's features
        (``zone, span, chord, loss, mass``; zone 1-based in ``frames`` order).
    frames : sequence
        Per zone: ``area`` and ``element_width(s)`` [deck length]
        (:class:`~flutterrisk.surrogates.damage.ZoneFrame`).
    cfg : LifeConfig, optional
        Damage types, repair and life element width the table serves.
    length_unit_m : float
        Deck length unit [m] (zone widths are converted to mm).
    combine : {"loss_sum", "product", "min"}
        Combination of several damages in one interval.
    size_points, max_size_ratio, x_points, chord_points : int, float, int, int
        Table resolution (see above).
    validation_points : int
        Random single-damage states at which the table is checked against ``predict``
        (``interpolation_error``; 0 skips).
    rng : int, Generator or None
        Seed of the validation states.

    Returns
    -------
    TabulatedResidual
        The table, with ``interpolation_error`` and ``interpolation_rms`` measured
        (NaN when ``validation_points`` is 0).
    """
    from flutterrisk.life.simulate import LifeConfig

    cfg = LifeConfig() if cfg is None else cfg
    if not isinstance(cfg, LifeConfig):
        raise InputError("cfg must be a LifeConfig")
    if not callable(predict):
        raise InputError("predict must be callable(features) -> ratios")
    fr = list(frames)
    if not fr:
        raise InputError("need at least one damage zone")
    edges = zone_edges([f.area for f in fr])
    nq = _points("size_points", size_points)
    nx = _points("x_points", x_points)
    nc = _points("chord_points", chord_points)
    qmax = positive("max_size_ratio", max_size_ratio)
    unit_mm = positive("length_unit_m", length_unit_m) * 1000.0
    q = np.linspace(0.0, qmax, nq)
    xn = np.linspace(0.0, 1.0, nx)
    yn, yz, yc = [], [], []
    for i in range(len(fr)):
        w = edges[i + 1] - edges[i]
        c = np.linspace(1e-4, 1.0 - 1e-4, nc)
        yn.append(edges[i] + c * w)
        yz.append(np.full(nc, i))
        yc.append(c)
    y_nodes = np.concatenate(yn)
    zi, ci = np.concatenate(yz).astype(np.int64), np.concatenate(yc)
    types = cfg.damage_types
    k = np.array([d.residual_stiffness for d in types], dtype=float)
    rest = float(cfg.repair.restored_fraction)
    mass = float(cfg.repair.added_mass)
    w0, w1 = cfg.element_width

    def rows(t: NDArray[np.int64], rep: NDArray[np.bool_], qq: NDArray[np.float64],
             x: NDArray[np.float64], z: NDArray[np.int64], c: NDArray[np.float64]
             ) -> NDArray[np.float64]:
        w_life = w0 + (w1 - w0) * x
        w_fe = np.empty_like(x)
        for j, f in enumerate(fr):
            s = z == j
            if s.any():
                w_fe[s] = np.asarray(f.element_width(x[s]), dtype=float) * unit_mm
        qfe = np.minimum(qq * w_life / w_fe, 1.0)
        loss = qfe * (1.0 - k[t]) * np.where(rep, 1.0 - rest, 1.0)
        return np.column_stack([z + 1.0, x, c, loss, np.where(rep, mass, 0.0)])

    def ratios(F: NDArray[np.float64]) -> NDArray[np.float64]:
        # over the surrogate at the same place without damage (loss 0, mass 0; one
        # prediction per distinct place): no damage is ratio 1
        places, inv = np.unique(F[:, :3], axis=0, return_inverse=True)
        F0 = np.column_stack([places, np.zeros((places.shape[0], 2))])
        r = np.asarray(predict(np.vstack([F, F0])), dtype=float).ravel()
        n = F.shape[0]
        if r.shape != (n + places.shape[0],) or not np.all(np.isfinite(r) & (r > 0)):
            raise InputError("the damage surrogate returned non-positive or non-finite "
                             "ratios")
        return r[:n] / r[n:][np.asarray(inv).ravel()]

    T, R, A, B, C = np.meshgrid(np.arange(len(types)), [0, 1], np.arange(nq), np.arange(nx),
                                np.arange(y_nodes.size), indexing="ij")
    F = rows(T.ravel(), R.ravel().astype(bool), q[A.ravel()], xn[B.ravel()], zi[C.ravel()],
             ci[C.ravel()])
    tab = TabulatedResidual(ratios(F).reshape(T.shape), q, xn, y_nodes, cfg.type_names,
                            tuple(k.tolist()), rest, mass, (float(w0), float(w1)),
                            combine=combine)
    m = int(validation_points)
    if m <= 0:
        return tab
    g = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    t_v = g.integers(0, len(types), m)
    r_v = g.random(m) < 0.5
    q_v = g.uniform(0.0, qmax, m)
    x_v = g.random(m)
    z_v = g.integers(0, len(fr), m)
    c_v = g.uniform(1e-4, 1.0 - 1e-4, m)
    y_v = edges[z_v] + c_v * (edges[z_v + 1] - edges[z_v])
    st = _synthetic_state(t_v, r_v, q_v, x_v, y_v, cfg, k)
    direct = ratios(rows(t_v, r_v, q_v, x_v, z_v, c_v))
    diff = tab.damage_ratios(st) - direct
    object.__setattr__(tab, "interpolation_error", float(np.max(np.abs(diff))))
    object.__setattr__(tab, "interpolation_rms", float(np.sqrt(np.mean(diff ** 2))))
    return tab


def single_damage_ratios(model: Any, x: ArrayLike, y: ArrayLike, size_mm: float,
                         kind: str, cfg: Any = None, repaired: bool = False
                         ) -> NDArray[np.float64]:
    """``V(one damage) / V(undamaged)`` of a residual model at life locations ``(x, y)``.

    One damage of ``size_mm`` (the simulation's size, multiplier applied) and type
    ``kind`` per location, present over the whole life, over the same interval without
    damage (an unrepaired damage of zero size). Works for any
    :class:`~flutterrisk.life.model.ResidualFlutterModel` (rule of mixtures or a table).

    Parameters
    ----------
    model : ResidualFlutterModel
        The residual model.
    x, y : array_like
        Spanwise (0 root .. 1 tip) and chordwise (0 .. 1) life locations, the same
        number of each.
    size_mm : float
        The damage size (mm).
    kind : str
        The damage type, one of ``cfg``'s type names.
    cfg : LifeConfig, optional
        The life configuration (damage types, repair, element width); default
        ``LifeConfig()``.
    repaired : bool, optional
        Whether the damage is repaired.

    Returns
    -------
    ndarray, shape (n,)
        The ratio at each location (dimensionless).
    """
    from flutterrisk.life.simulate import LifeConfig

    cfg = LifeConfig() if cfg is None else cfg
    names = cfg.type_names
    if kind not in names:
        raise InputError(f"damage type {kind!r} is not one of the life model's {names}")
    xx = np.asarray(x, dtype=float).ravel()
    yy = np.asarray(y, dtype=float).ravel()
    if xx.shape != yy.shape:
        raise InputError("x and y need the same number of locations")
    m = xx.size
    k = np.array([d.residual_stiffness for d in cfg.damage_types], dtype=float)
    t = np.full(m, names.index(kind), dtype=np.int64)
    w0, w1 = cfg.element_width
    width = w0 + (w1 - w0) * xx
    st = _synthetic_state(t, np.full(m, bool(repaired)), float(size_mm) / width, xx, yy,
                          cfg, k)
    st0 = _synthetic_state(t, np.zeros(m, dtype=bool), np.zeros(m), xx, yy, cfg, k)
    # one interval per life over the whole life, v0 = 1; divided by the same interval
    # without damage so that time factors (damping growth) cancel
    return np.asarray(np.asarray(model(st), dtype=float) / np.asarray(model(st0), dtype=float))
