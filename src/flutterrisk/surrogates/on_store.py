"""A shipped or trained surrogate checked on the main job's run store (its surrogate stage).

:func:`check_on_store` loads (or, when asked, trains) the artifact, refuses another deck's,
checks the feature names, recovers which of the store's runs the artifact held out (all of
them for an artifact trained on another store), measures the held-out metrics on this store,
and compares the POF at the design margin by the surrogate's predictive population and by a
Gaussian KDE of the runs.
"""

from __future__ import annotations

import warnings
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from flutterrisk.errors import InputError

if TYPE_CHECKING:
    from flutterrisk.surrogates.metrics import ValidationMetrics

__all__ = [
    "RUNS_PER_FEATURE",
    "SurrogateOnStore",
    "check_on_store",
]


#: runs per input a GP of a computer experiment wants (Loeppky, Sacks & Welch 2009,
#: Technometrics 51(4)); below it the fit is trained on what there is and the report says so
RUNS_PER_FEATURE = 10


@dataclass(frozen=True)
class SurrogateOnStore:
    """The surrogate stage's result (``to_dict()``: the summary's ``surrogate``).

    Attributes
    ----------
    artifact : str
        The artifact folder.
    retrained : bool
        Whether this job trained it.
    too_few_runs : str or None
        The note when it was trained on fewer than :data:`RUNS_PER_FEATURE` runs per feature.
    estimator : str or None
        The estimator's class.
    n_train, n_holdout : int or None
        Training and held-out runs, from its card.
    card_metrics : dict
        The card's held-out metrics.
    holdout_split_recovered : bool
        Whether the card's split was found again on this store (its metrics came out again).
    trained_on_this_store : bool or None
        None for a folder store (not hashed).
    held_out_rows : str
        Which runs of this store count as held out.
    store_metrics : dict or None
        Held-out metrics on this store (an artifact trained on another store).
    model_sha256 : str or None
        SHA-256 of the model file.
    pof_at_design_margin : dict
        ``margin``, ``direct_runs_kde`` and ``surrogate_population``: [E9] POFs by quadrature.
    """

    artifact: str
    retrained: bool
    too_few_runs: str | None
    estimator: str | None
    n_train: int | None
    n_holdout: int | None
    card_metrics: dict[str, Any]
    holdout_split_recovered: bool
    trained_on_this_store: bool | None
    held_out_rows: str
    store_metrics: dict[str, Any] | None
    model_sha256: str | None
    pof_at_design_margin: dict[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary."""
        return asdict(self)


def _close(a: Any, b: Any) -> bool:
    try:
        return abs(float(a) - float(b)) <= 1e-9 * max(1.0, abs(float(b)))
    except (TypeError, ValueError):
        return False


def _metrics_on(model: Any, td: Any, rows: NDArray[np.bool_]) -> ValidationMetrics:
    from flutterrisk.surrogates.metrics import validation_metrics

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return validation_metrics(model, td.X[rows], td.y[rows], td.mechanism[rows],
                                  td.v_max)


def check_on_store(folder: str | Path, store: str | Path, *, deck_sha256: str,
                   v_dive: float, design_margin: float, train: dict[str, Any] | None = None,
                   holdout: float = 0.2, say: Any = None) -> tuple[SurrogateOnStore, Any]:
    """Load (or train) a surrogate artifact and check it on a run store.

    Parameters
    ----------
    folder : path
        The artifact folder.
    store : path
        The run store.
    deck_sha256 : str
        SHA-256 of the deck the artifact must be trained on.
    v_dive : float
        Dive speed [store velocity unit].
    design_margin : float
        Nominal ``V_f / V_D`` for the POF comparison.
    train : dict, optional
        ``model``, ``holdout``, ``seed`` of :func:`~flutterrisk.surrogates.artifact.
        train_surrogate`: train into ``folder`` first.
    holdout : float
        Held-out fraction to assume when the card does not record it.
    say : callable, optional
        Progress messages.

    Returns
    -------
    (SurrogateOnStore, dict)
        The result and what the figure needs (:func:`flutterrisk.surrogates.plots.
        store_validation_figure` keyword arguments).
    """
    from flutterrisk.reliability.airspeed import FLAPS_RETRACTED
    from flutterrisk.reliability.distributions import Empirical
    from flutterrisk.reliability.pof import pof_quadrature
    from flutterrisk.surrogates import artifact
    from flutterrisk.surrogates.data import from_store, holdout_split
    from flutterrisk.virtual_tests.store import store_sha256

    folder, store = Path(folder), Path(store)
    if train is not None:
        if say:
            say(f"  training a {train['model']} surrogate into {folder}")
        artifact.train_surrogate(store, folder, model=train["model"],
                                 holdout=train["holdout"], seed=train["seed"])
    art = artifact.load_surrogate(folder)
    card = art.card
    if card.get("deck_sha256") != deck_sha256:
        raise InputError(f"surrogate {str(folder)!r} was trained on another deck: run with "
                         "--regenerate, or point surrogate.artifact at its artifact")
    td = from_store(store)
    artifact.check_features(card, td.feature_names)
    n_tr, n_f = int(card.get("n_train") or 0), len(td.feature_names)
    few = (f"trained on {n_tr} runs for {n_f} features, fewer than the {RUNS_PER_FEATURE} "
           f"per feature a GP wants ({RUNS_PER_FEATURE * n_f}): its metrics and POF are "
           "indicative; raise virtual_tests.n_runs and rerun with --regenerate"
           ) if n_tr < RUNS_PER_FEATURE * n_f else None
    if few and say:
        say(f"  surrogate: {few}")
    # trained on this very store? (single-file stores; a folder store is not hashed here)
    same_store = (store_sha256(store) == card.get("training_store_sha256")
                  if store.is_file() else None)
    if card.get("v_max") is not None and td.v_max is None:
        td.v_max = float(card["v_max"])
    n_runs = td.X.shape[0]
    held = np.zeros(n_runs, dtype=bool)
    if same_store is False:  # trained on another store: every run of this one is held out
        held[:] = True
        split_ok = False
        rows = "all runs (the artifact was trained on another store)"
    else:
        held[holdout_split(n_runs, float(card.get("holdout", holdout)),
                                    card.get("seed"))[1]] = True
        # the split is train_surrogate's only if the card's metrics come out again
        m_held = _metrics_on(art.model, td, held)
        split_ok = (int(held.sum()) == int(card.get("n_holdout", -1))
                    and _close(m_held.ks_distance, card["metrics"].get("ks_distance")))
        rows = ("the card's held-out rows" if split_ok
                else "none (the card's split was not recovered)")
    fin = np.isfinite(td.y)
    nominal = float(np.mean(td.y[fin]))
    with warnings.catch_warnings():  # out-of-domain runs: counted in the card's metrics
        warnings.simplefilter("ignore")
        pop = art.model.predictive_distribution(td.X)
        scaled = art.model.predictive_distribution(td.X, scale=nominal)
    x_direct = Empirical(td.y[fin] / nominal, smooth="kde")
    res = SurrogateOnStore(
        artifact=str(folder), retrained=train is not None, too_few_runs=few,
        estimator=card["estimator"].get("class"), n_train=card.get("n_train"),
        n_holdout=card.get("n_holdout"), card_metrics=card["metrics"],
        holdout_split_recovered=bool(split_ok), trained_on_this_store=same_store,
        held_out_rows=rows,
        store_metrics=(artifact.card_metrics(art.model, td).to_dict() if same_store is False
                       else None),
        model_sha256=card.get("model_sha256"),
        pof_at_design_margin={
            "margin": design_margin,
            "direct_runs_kde": pof_quadrature(x_direct, FLAPS_RETRACTED,
                                              design_margin).to_dict(),
            "surrogate_population": pof_quadrature(scaled, FLAPS_RETRACTED,
                                                   design_margin).to_dict()})
    plot = {"model": art.model, "data": td, "held": held, "split_ok": bool(split_ok),
            "same_store": same_store, "population": pop, "v_dive": v_dive,
            "name": str(card["estimator"]["class"]).rsplit(".", 1)[-1]}
    return res, plot
