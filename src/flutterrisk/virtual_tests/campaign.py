"""A run store as the main job reads it: made when asked, checked against the deck,
summarised (the virtual-tests stage of ``flutterrisk run``)."""

from __future__ import annotations

import shutil
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from flutterrisk.errors import InputError

__all__ = [
    "MIN_RUNS_WITH_FLUTTER",
    "CampaignSummary",
    "read_campaign",
    "sample_store",
]


#: fewest runs with flutter below ``v_max`` the job's later stages accept
MIN_RUNS_WITH_FLUTTER = 10


@dataclass(frozen=True)
class CampaignSummary:
    """Counts and flutter-speed statistics of a run store.

    Attributes
    ----------
    store : str
        The store's path.
    regenerated : bool
        Whether this job sampled it.
    attrs : dict
        Provenance attributes of the store (seed, damage option, versions, deck hash).
    n_runs, n_ok, n_no_flutter, n_failed : int
        Runs by status.
    flutter_speed : dict
        ``n``, ``mean`` [deck velocity unit], ``cov`` [-], ``mean_over_vd`` [-] of the runs
        with flutter.
    by_mechanism : dict
        The same per mechanism class.
    quantiles_over_vd : dict
        ``q01`` ... ``q99`` of ``V_f / V_D``.
    """

    store: str
    regenerated: bool
    attrs: dict[str, Any]
    n_runs: int
    n_ok: int
    n_no_flutter: int
    n_failed: int
    flutter_speed: dict[str, float]
    by_mechanism: dict[str, dict[str, float]]
    quantiles_over_vd: dict[str, float]

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly dictionary (the job summary's ``virtual_tests``)."""
        return asdict(self)


def sample_store(deck: str | Path, store: str | Path, *, n_runs: int, damage: str,
                 workers: int, seed: int, side_file: str | Path,
                 progress: bool = False) -> Path:
    """Sample ``n_runs`` virtual tests of ``deck`` into the single-file store ``store``.

    The runs go into ``<store>.parts`` (resumable, :func:`sample_virtual_tests`), then are
    compacted into ``store``, which replaces an earlier one only once complete.

    Parameters
    ----------
    deck : str or Path
        The NASTRAN deck.
    store : str or Path
        The single-file run store to write.
    n_runs : int
        Runs.
    damage : str
        The sampler's damage option (``flutterrisk sample --damage``).
    workers : int
        Local worker processes.
    seed : int
        Experiment seed.
    side_file : str or Path
        The deck's panel side file.
    progress : bool
        Progress bar.

    Returns
    -------
    Path
        ``store``.
    """
    from flutterrisk.virtual_tests.sample import sample_virtual_tests
    from flutterrisk.virtual_tests.store import compact_store

    out = Path(store)
    parts = out.with_name(out.name + ".parts")
    if parts.exists():
        shutil.rmtree(parts)
    sample_virtual_tests(deck, n=n_runs, damage=damage, out=parts, workers=workers,
                         seed=seed, progress=progress, side_file=side_file)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.is_dir():
        shutil.rmtree(out)
    compact_store(parts, out)
    shutil.rmtree(parts)
    return out


def read_campaign(store: str | Path, deck_sha256: str, v_dive: float, *,
                  regenerated: bool = False) -> tuple[CampaignSummary, xr.Dataset]:
    """Open a run store, check it belongs to the deck, and summarise it.

    Parameters
    ----------
    store : path
        The run store.
    deck_sha256 : str
        SHA-256 of the deck the store must come from.
    v_dive : float
        Dive speed [store velocity unit] for the ``V_f / V_D`` statistics.
    regenerated : bool
        Recorded in the summary.

    Returns
    -------
    summary : CampaignSummary
        Counts and statistics.
    runs : xarray.Dataset
        The store's runs, in memory.

    Raises
    ------
    InputError
        Another deck's store, or fewer than :data:`MIN_RUNS_WITH_FLUTTER` runs with flutter.
    """
    from flutterrisk.virtual_tests.sample import summarize
    from flutterrisk.virtual_tests.store import load_store

    ds = load_store(store)
    sha = str(ds.attrs.get("deck_sha256", ""))
    if sha != deck_sha256:
        raise InputError(f"run store {str(store)!r} was made from another deck (deck_sha256 "
                         f"{sha[:12]}..., model.deck has {deck_sha256[:12]}...): "
                         "run with --regenerate, or point virtual_tests.store at its store")
    s = summarize(ds)
    if s.flutter_speed.n < MIN_RUNS_WITH_FLUTTER:
        raise InputError(f"run store {str(store)!r} has {s.flutter_speed.n} runs with "
                         f"flutter below v_max: at least {MIN_RUNS_WITH_FLUTTER} are needed")
    v = ds["flutter_speed"].values
    x = v[np.isfinite(v)] / v_dive
    return CampaignSummary(
        store=str(store), regenerated=regenerated,
        attrs={k: ds.attrs.get(k) for k in ("seed", "damage", "sampler_version",
                                             "model_generator_version", "deck_sha256",
                                             "flutterrisk_version", "n_requested")},
        n_runs=s.n_runs, n_ok=s.n_ok, n_no_flutter=s.n_no_flutter, n_failed=s.n_failed,
        flutter_speed={**s.flutter_speed.to_dict(), "mean_over_vd": s.flutter_speed.mean / v_dive},
        by_mechanism={k: {**st.to_dict(), "mean_over_vd": st.mean / v_dive}
                      for k, st in s.by_mechanism.items()},
        quantiles_over_vd={f"q{int(q * 100):02d}": float(np.quantile(x, q))
                           for q in (0.01, 0.05, 0.5, 0.95, 0.99)}), ds
