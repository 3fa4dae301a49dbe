"""A ground-vibration test (GVT) of a known structural variant, made on the direct chain.

:func:`make_gvt` takes run ``index`` of a virtual-test experiment with ``seed`` (the
:class:`~flutterrisk.virtual_tests.deck_evaluator.TailEvaluator` run: random fields with their
residual, FE normal modes, flutter by the deck's method), and returns its natural
frequencies with a seeded relative measurement error (the GVT) and its flutter speed
(the truth the posterior is judged against). The variant is an aircraft of the same
population the run store samples, but not one of its runs when ``seed`` differs from the
store's (so the frequency surrogates are not trained on it).

One solve is about 1 s warm (5 s with the first solve's set-up, measured on the
tail-gen 2 deck, 2-core machine at load 3-4), so the job's stage makes it each time.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from flutterrisk.checks import positive
from flutterrisk.errors import InputError

__all__ = ["GroundVibrationTest", "make_gvt", "measure_frequencies"]


@dataclass(frozen=True)
class GroundVibrationTest:
    """Measured natural frequencies of one aircraft and its direct-chain truth.

    Attributes
    ----------
    modes : tuple of int
        Store modes measured (1-based, ascending frequency order of the FE modes).
    measured_hz : tuple of float
        Measured frequencies [Hz]: ``true (1 + rel_error eps)``, ``eps ~ N(0, 1)``.
    sd_hz : tuple of float
        Measurement standard deviations [Hz] (``rel_error`` x measured).
    rel_error : float
        Relative measurement error (sd), e.g. 0.01.
    true_hz : tuple of float
        The direct chain's frequencies [Hz].
    flutter_speed : float
        The direct chain's flutter speed of the variant [deck velocity unit].
    mechanism_class : str
        Its critical mechanism class.
    features : ndarray (n_features,)
        The variant's structural features (the latent truth of the PyMC model).
    variant_seed, variant_index : int
        Experiment seed and run index of the variant.
    noise_seed : int
        Seed of the measurement errors.
    source : str
        How it was made.
    """

    modes: tuple[int, ...]
    measured_hz: tuple[float, ...]
    sd_hz: tuple[float, ...]
    rel_error: float
    true_hz: tuple[float, ...]
    flutter_speed: float
    mechanism_class: str
    features: NDArray[np.float64] = field(repr=False)
    variant_seed: int = 0
    variant_index: int = 0
    noise_seed: int = 0
    source: str = "direct chain"

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready (without the feature vector)."""
        return {"modes": list(self.modes), "measured_hz": list(self.measured_hz),
                "sd_hz": list(self.sd_hz), "rel_error": self.rel_error,
                "true_hz": list(self.true_hz), "flutter_speed": self.flutter_speed,
                "mechanism_class": self.mechanism_class, "variant_seed": self.variant_seed,
                "variant_index": self.variant_index, "noise_seed": self.noise_seed,
                "n_features": int(np.asarray(self.features).size), "source": self.source}


def measure_frequencies(true_hz: ArrayLike, rel_error: float,
                        rng: np.random.Generator) -> tuple[NDArray[np.float64],
                                                           NDArray[np.float64]]:
    """``(measured, sd)``: ``true (1 + rel_error eps)`` and ``rel_error`` x measured [Hz].

    Parameters
    ----------
    true_hz : array_like, shape (n,)
        The true frequencies [Hz] (> 0).
    rel_error : float
        Relative measurement error (sd), in (0, 1).
    rng : numpy.random.Generator
        Source of ``eps ~ N(0, 1)``.

    Returns
    -------
    measured, sd : ndarray, shape (n,)
        The measured frequencies and their standard deviations [Hz].
    """
    f = np.asarray(true_hz, dtype=float)
    if f.ndim != 1 or not f.size or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(f"true frequencies must be finite values > 0 [Hz], got {true_hz!r}")
    e = positive("rel_error", rel_error)
    if e >= 1:
        raise InputError(f"rel_error is a fraction (0.01 = 1 %), got {rel_error!r}")
    m = f * (1.0 + e * rng.standard_normal(f.size))
    return m, e * m


def make_gvt(deck: str | Path, *, seed: int, index: int, modes: Sequence[int] = (1, 2, 3),
             rel_error: float = 0.01, noise_seed: int = 0,
             side_file: str | Path | None = None, evaluator: Any = None
             ) -> GroundVibrationTest:
    """Solve run ``index`` of experiment ``seed`` on the direct chain and measure its GVT.

    Parameters
    ----------
    deck : path
        NASTRAN deck (with its panel side file).
    seed, index : int
        The variant: :meth:`TailEvaluator.variant` ``(index)`` of an evaluator with
        ``seed`` (undamaged).
    modes : sequence of int
        1-based modes measured.
    rel_error : float
        Relative measurement error (sd).
    noise_seed : int
        Seed of the measurement errors (``numpy.random.default_rng``).
    side_file : path, optional
        Panel side file (default next to the deck).
    evaluator : TailEvaluator, optional
        An evaluator to reuse (its seed must be ``seed``).

    Returns
    -------
    GroundVibrationTest
        The measured frequencies and their sd, the true ones, and the variant's
        flutter speed, mechanism class and features.

    Raises
    ------
    InputError
        Bad modes, a failed solve or a variant without flutter in the speed range.
    """
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    ms = tuple(int(m) for m in modes)
    if not ms or any(m < 1 for m in ms) or len(set(ms)) != len(ms):
        raise InputError(f"GVT modes must be distinct integers >= 1, got {list(modes)}")
    ev = evaluator if evaluator is not None else TailEvaluator(
        deck, damage="none", seed=int(seed), n_freq=max(ms), side_file=side_file)
    if int(getattr(ev, "seed", seed)) != int(seed):
        raise InputError(f"evaluator has seed {ev.seed}, the GVT variant asks for {seed}")
    res = ev(int(index))
    if res.status != "ok" or not np.isfinite(res.flutter_speed):
        raise InputError(f"GVT variant (seed {seed}, index {index}): the direct chain gave "
                         f"status {res.status!r}{' (' + res.reason + ')' if res.reason else ''}"
                         ", no flutter speed to compare with: choose another variant")
    nf = np.asarray(res.natural_frequencies, dtype=float)
    if nf.size < max(ms):
        raise InputError(f"GVT variant: {nf.size} natural frequencies, mode {max(ms)} asked")
    true = nf[[m - 1 for m in ms]]
    meas, sd = measure_frequencies(true, rel_error, np.random.default_rng(int(noise_seed)))
    return GroundVibrationTest(ms, tuple(float(v) for v in meas), tuple(float(v) for v in sd),
                               float(rel_error), tuple(float(v) for v in true),
                               float(res.flutter_speed), str(res.mechanism_class),
                               np.asarray(res.features, dtype=float), int(seed), int(index),
                               int(noise_seed),
                               f"direct chain: TailEvaluator({Path(deck).name}, seed {seed}) "
                               f"run {index}")
