#!/usr/bin/env python
"""Virtual-test cost on the tail model: per variant on one core, and 1 vs 2 workers.

Default model: tail-gen 2 (``models/tail/tail2.bdf``, PKNL matched point at M 0.89).
Prints, in the same run:

* tail-gen 2 (matched point): CPU and wall time of one whole run (``TailEvaluator(i)``:
  sample + replacement cards -> ``FEModel.with_properties`` -> the LMODES modes ->
  ``Q_hh`` from the cached AIC factors -> the matched-point search, p-k sweeps
  restarted from the previous sweep's end state), split into its stages (target
  <= 0.4 s CPU); then the **previous path** (main at fd41505: every p-k sweep started
  from the in-vacuo roots, ``Q_hh`` by one complex LU per k with ``threadpool_limits``
  entered per k, the CSR positions of the changed elements gathered per update), on
  the same variants, the ratio previous/ours and the largest
  relative difference of their flutter speeds;
* a deck without a matched point (tail-gen 1.1, ``--model models/tail/tail.bdf``): the
  stages of the batch p-k path, the previous single-solution path (the deck's EIGRL
  modes, ``DeckAnalysis.flutter_for_fe`` -> ``solve_pk``) and the rebuild of the FE
  model from the modified deck, with the ratios;
* throughput with 1 and 2 local workers (joblib/loky, workers warmed up first so
  their one-off chain build is not timed; best of ``--repeat`` runs of ``--n-throughput``
  new variants each), and the ratio (target >= 1.8x).

Timings on a machine shared with other jobs are inflated (wall more than CPU); the
script prints the CPU count and the load average before and after.

Usage: ``python benchmarks/bench_sample.py [--model PATH] [--n-variants 16]
[--n-throughput 48] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from flutterrisk.settings import REPO_ROOT


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", type=Path, default=REPO_ROOT / "models" / "tail" / "tail2.bdf")
    ap.add_argument("--n-variants", type=int, default=16)
    ap.add_argument("--n-throughput", type=int, default=48)
    ap.add_argument("--repeat", type=int, default=3,
                    help="timed throughput runs per worker count; the best is reported")
    ap.add_argument("--blas-threads", type=int, default=1,
                    help="BLAS threads per variant (0: the library's default)")
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore")

    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator
    from flutterrisk.virtual_tests.runner import run_batch

    print(f"CPUs visible: {os.cpu_count()}, load average {os.getloadavg()[0]:.1f} "
          "(timings inflated when the machine is shared)")
    threads = args.blas_threads or None
    print(f"BLAS threads per variant: {threads or 'library default'}")
    ev = TailEvaluator(args.model, seed=99, blas_threads=threads)
    t0 = time.perf_counter()
    ch = ev.chain()
    ev(10_000)  # warm: numba kernels, AICs for every k in the cache
    print(f"one-off set-up (deck, FE model, aero mesh, splines, AICs, first run): "
          f"{time.perf_counter() - t0:.2f} s")

    if ev.matched_settings() is not None:
        _matched(ev, args.n_variants)
    else:
        _unmatched(ev, ch, args.n_variants, threads)

    n = args.n_throughput
    res = {}
    for workers in (1, 2):
        run_batch(ev, range(20_000, 20_000 + 4 * workers), len(ev.feature_names),
                  workers=workers, progress=False)  # warm the workers
        rates = []
        for rep in range(args.repeat):
            start = 30_000 + rep * n  # new variants each time (same for 1 and 2 workers)
            t = time.perf_counter()
            run_batch(ev, range(start, start + n), len(ev.feature_names), workers=workers,
                      progress=False)
            rates.append(n / (time.perf_counter() - t))
        res[workers] = max(rates)
        print(f"throughput, {workers} worker(s): {res[workers]:.3f} variants/s (best of "
              f"{args.repeat}: " + ", ".join(f"{r:.3f}" for r in rates) + ")")
    print(f"2 workers / 1 worker = {res[2] / res[1]:.2f}x (target >= 1.8x)")
    _cpu_scaling(ev, max(8, n // 4))
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return 0


def _cpu_block(ev: Any, indices: list[int]) -> tuple[float, float]:
    """CPU and wall seconds of ``indices`` run one after the other in this process."""
    c0, t0 = time.process_time(), time.perf_counter()
    for i in indices:
        ev(i)
    return time.process_time() - c0, time.perf_counter() - t0


def _cpu_scaling(ev: Any, n: int) -> None:
    """Load-robust proxy of the 2-worker speed-up: CPU time per variant in a worker
    running alone vs in each of 2 workers running at once.

    On a shared machine the wall-clock ratio measures the other jobs; the CPU time a
    variant costs in a worker while a second worker runs measures what two workers
    cost each other (memory bandwidth, shared cache), which is what bounds the
    speed-up on 2 idle cores: ``2 * cpu_alone / cpu_concurrent``.
    """
    from joblib import Parallel, delayed

    with Parallel(n_jobs=2, backend="loky") as par:
        par(delayed(_cpu_block)(ev, [40_000 + w]) for w in range(2))  # warm both
        alone = par(delayed(_cpu_block)(ev, list(range(41_000, 41_000 + n))) for _ in [0])
        both = par(delayed(_cpu_block)(ev, list(range(42_000 + w * n, 42_000 + (w + 1) * n)))
                   for w in range(2))
    a = alone[0][0] / n
    b = sum(c for c, _ in both) / (2 * n)
    print(f"CPU per variant in a loky worker ({n} variants each): alone {a:.3f} s, with a "
          f"second worker running {b:.3f} s; load-robust 2-worker bound "
          f"2 x {a:.3f} / {b:.3f} = {2 * a / b:.2f}x")


def _matched(ev: Any, n_var: int) -> None:
    """Whole runs of a matched-point deck: ours, split in stages, and the previous path."""
    stages = _StageTimer()
    ours = np.zeros((n_var, 2))
    v_ours = np.zeros(n_var)
    prev = np.zeros((n_var, 2))
    v_prev = np.zeros(n_var)

    def run(n: int, out: np.ndarray, v: np.ndarray) -> None:
        c0, t0 = time.process_time(), time.perf_counter()
        v[n] = ev(n).flutter_speed
        out[n] = (time.process_time() - c0, time.perf_counter() - t0)

    # the two paths alternate variant by variant (and in which goes first), so that a
    # change of the machine's load affects both alike
    for n in range(n_var):
        for path in ((0, 1) if n % 2 == 0 else (1, 0)):
            if path == 0:
                with stages:
                    run(n, ours, v_ours)
            else:
                with _previous_path():
                    run(n, prev, v_prev)
    print(f"per variant (tail-gen 2 matched point), one core, mean of {n_var}: ours "
          f"{ours[:, 0].mean():.3f} s CPU (median {np.median(ours[:, 0]):.3f}), "
          f"{ours[:, 1].mean():.3f} s wall (target <= 0.4 s)"
          f" = " + ", ".join(f"{k} {v / n_var:.3f}" for k, v in stages.totals.items())
          + " (wall)")
    print(f"previous path (fd41505: sweeps restarted from in-vacuo roots, Q_hh by an LU "
          f"per k and threadpool_limits per k, CSR positions gathered per update): "
          f"{prev[:, 0].mean():.3f} s CPU (median {np.median(prev[:, 0]):.3f}), "
          f"{prev[:, 1].mean():.3f} s wall; ratio previous/ours = "
          f"{prev[:, 0].mean() / ours[:, 0].mean():.2f}x CPU, "
          f"{prev[:, 1].mean() / ours[:, 1].mean():.2f}x wall")
    both = np.isfinite(v_ours) & np.isfinite(v_prev)
    same_nan = bool(np.all(np.isfinite(v_ours) == np.isfinite(v_prev)))
    diff = float(np.max(np.abs(v_ours[both] / v_prev[both] - 1))) if both.any() else 0.0
    print(f"flutter EAS ours vs previous: largest relative difference {diff:.2e} over "
          f"{int(both.sum())} runs; same no-flutter runs: {same_nan}")


class _StageTimer:
    """Wall time of the stages of a run (wrappers installed while in the ``with``)."""

    def __init__(self) -> None:
        from flutterrisk.problems.deck import DeckAnalysis
        from flutterrisk.structures.fe.model import FEModel
        from flutterrisk.virtual_tests import deck_evaluator

        self.targets = [(deck_evaluator.TailEvaluator, "variant", "sample+cards"),
                        (FEModel, "with_properties", "with_properties"),
                        (FEModel, "modes", "modes"),
                        (DeckAnalysis, "qhh", "Q_hh"),
                        (deck_evaluator, "matched_search", "matched search")]
        self.totals: dict[str, float] = {name: 0.0 for _, _, name in self.targets}
        self._saved: list[tuple[Any, str, Any]] = []

    def __enter__(self) -> _StageTimer:
        for obj, attr, name in self.targets:
            f = getattr(obj, attr)
            self._saved.append((obj, attr, f))

            def timed(*a: Any, _f: Any = f, _n: str = name, **k: Any) -> Any:
                t = time.perf_counter()
                try:
                    return _f(*a, **k)
                finally:
                    self.totals[_n] += time.perf_counter() - t

            setattr(obj, attr, timed)
        return self

    def __exit__(self, *exc: Any) -> None:
        for obj, attr, f in reversed(self._saved):
            setattr(obj, attr, f)
        self._saved.clear()


@contextlib.contextmanager
def _previous_path() -> Iterator[None]:
    """The matched path as it was at fd41505 (the named baseline).

    Every p-k sweep starts from the in-vacuo roots (also the restarts above a
    crossing), ``Q_hh`` is formed by one ``numpy.linalg.solve`` of the AIC per k
    inside ``threadpoolctl.threadpool_limits`` entered per k (the AIC cache as now),
    and the FE update gathers the CSR positions of the changed elements every time.
    """
    from threadpoolctl import threadpool_limits

    import flutterrisk.problems.deck as deck_mod
    from flutterrisk.aero import qhh
    from flutterrisk.aero.aic_cache import default_cache
    from flutterrisk.aero.gaf import GAFTable
    from flutterrisk.structures.fe.assembly import Assembler
    from flutterrisk.virtual_tests import matched

    def gaf_table(mesh: Any, spl: Any, phi: Any, mach: float, ks: Any, semichord: float,
                  symmetry: int = 0, cache: Any = None, name: str = "",
                  kernel: str = "quartic") -> Any:
        ks = np.unique(np.asarray(ks, dtype=float))
        cache = default_cache() if cache is None else cache
        if ks[-1] > qhh.max_resolved_k(mesh, semichord):
            warnings.warn("aero resolution", qhh.AeroResolutionWarning, stacklevel=2)
        hd, sd, hf, sf = qhh.box_motion(spl, phi)
        mats = np.empty((ks.size, hd.shape[1], hd.shape[1]), dtype=complex)
        aics = cache.get_many(mesh, mach, ks, semichord, symmetry, kernel)
        c4 = 0.25 * mesh.chord[:, None]
        for i, k in enumerate(ks):
            w = sd + 1j * (k / semichord) * (hd + sd * c4)
            with threadpool_limits(1, user_api="blas"):
                cp = np.linalg.solve(aics[i], w)
            mats[i] = ((hf - sf * c4) * mesh.area[:, None]).T @ cp
        return GAFTable(ks, mats, semichord, mach, name or f"DLM M={mach:g}")

    real_call = matched._WarmSolver.__call__

    def cold(self: Any, prob: Any, key: float, warm: bool) -> Any:
        return real_call(self, prob, key, False)

    def positions(self: Any, group: Any, idx: Any) -> Any:  # the gather, every time
        nd2 = group.dofs.shape[1] ** 2
        local = np.asarray(idx)[:, None] * nd2 + np.arange(nd2)[None, :]
        return self.scatter[self.slices[group.name].start + local]

    saved = deck_mod.gaf_table
    saved_pos = Assembler.positions
    deck_mod.gaf_table = gaf_table  # type: ignore[assignment]
    matched._WarmSolver.__call__ = cold  # type: ignore[method-assign]
    Assembler.positions = positions  # type: ignore[method-assign]
    try:
        yield
    finally:
        deck_mod.gaf_table = saved
        matched._WarmSolver.__call__ = real_call  # type: ignore[method-assign]
        Assembler.positions = saved_pos  # type: ignore[method-assign]


def _unmatched(ev: Any, ch: Any, n_var: int, threads: int | None) -> None:
    """Stages of the batch p-k path of a deck without a matched point, and baselines."""
    from flutterrisk.structures.fe import FEModel
    from flutterrisk.virtual_tests.deck_evaluator import _blas_limit

    args = argparse.Namespace(n_variants=n_var)
    stages = np.zeros((args.n_variants, 4))
    cpu = np.zeros(args.n_variants)
    old = np.zeros((args.n_variants, 2))
    base = np.zeros(args.n_variants)
    limit = _blas_limit(threads)
    limit.__enter__()
    for n in range(args.n_variants):
        c0 = time.process_time()
        t = time.perf_counter()
        _, var = ev.variant(n)
        t1 = time.perf_counter()
        fe = ch.fe.with_properties(var.properties, var.materials, var.conm2)
        t2 = time.perf_counter()
        modes = fe.modes(n_modes=ev.n_modes_needed())
        t3 = time.perf_counter()
        fast = ev._batch_flutter(ch, fe, modes)
        t4 = time.perf_counter()
        cpu[n] = time.process_time() - c0
        if fast is None:
            print(f"variant {n}: batch kernel failed, the run would use solve_pk")
        stages[n] = (t1 - t, t2 - t1, t3 - t2, t4 - t3)
        # previous path: the deck's EIGRL modes, flutter_for_fe -> solve_pk
        to = time.perf_counter()
        modes_o = fe.modes()
        to1 = time.perf_counter()
        ch.analysis.flutter_for_fe(modes_o)
        old[n] = (to1 - to, time.perf_counter() - to1)
        # baseline: rebuild the FE model from the modified deck
        tb = time.perf_counter()
        fe_b = FEModel.from_deck(var.apply_to(ch.deck))
        ch.analysis.flutter_for_fe(fe_b.modes())
        base[n] = time.perf_counter() - tb
    limit.__exit__(None, None, None)
    per = stages.sum(axis=1)
    names = ("sample+cards", "with_properties", "modes", "flutter (projection+batch p-k)")
    print(f"per variant, one core, mean of {args.n_variants}: ours {per.mean():.3f} s wall, "
          f"{cpu.mean():.3f} s CPU (target <= 0.5 s) = "
          + ", ".join(f"{k} {v:.3f}" for k, v in zip(names, stages.mean(axis=0))))
    per_old = stages[:, :2].sum(axis=1) + old.sum(axis=1)
    print(f"previous path (EIGRL modes {old[:, 0].mean():.3f} s + flutter_for_fe/solve_pk "
          f"{old[:, 1].mean():.3f} s): {per_old.mean():.3f} s; ratio previous/ours = "
          f"{per_old.mean() / per.mean():.2f}x")
    print(f"baseline (FEModel.from_deck per variant): {base.mean():.3f} s; "
          f"ratio baseline/ours = {base.mean() / per.mean():.2f}x")


if __name__ == "__main__":
    sys.exit(main())
