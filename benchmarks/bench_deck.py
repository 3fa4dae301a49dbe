"""Benchmark: full bah_plane deck-to-flutter run (target < 5 s incl. numba warm start).

Runs ``flutterrisk.problems.deck`` on bah_plane_qhh.bdf subcase 2 (M 0.2, PK, 30 speeds,
8 modes, 228 boxes with XZ symmetry, 15 MKAERO k) twice, each in a fresh Python
process (imports, numba kernels loaded from their on-disk cache, pyNastran read,
FE modes, AICs, Q_hh, PK) with the AIC disk cache ``$FLUTTERRISK_AIC_CACHE`` in a
new temporary folder:

1. cold AIC cache: the 15 AICs are computed (and written to the folder);
2. warm AIC cache: a second run of the same deck reads them back (what every run
   after the first one costs, e.g. a Monte Carlo worker or a re-run).

Each run also times, as the in-process baseline, a second solution of the same
structure as a variant (AICs in memory: modal projection + flutter only).
Wall times are inflated on a shared machine; CPU times (all threads) are printed.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

T_START = time.perf_counter()
C_START = time.process_time()


def run_once() -> None:
    """One deck-to-flutter run in this process (timed from interpreter start of main)."""
    import warnings

    from flutterrisk.aero.aic_cache import default_cache
    from flutterrisk.problems.deck import DeckAnalysis
    from flutterrisk.settings import nastran_validation_file

    warnings.simplefilter("ignore")
    t_imp = time.perf_counter()
    path = nastran_validation_file("bah_plane", "bah_plane_qhh.bdf")
    cache = default_cache()
    t0 = time.perf_counter()
    da = DeckAnalysis.from_file(path, cache=cache)
    t1 = time.perf_counter()
    modes = da.modes(2)
    t2 = time.perf_counter()
    da.qhh(0.2, modes)
    t3 = time.perf_counter()
    hits, misses = cache.hits, cache.misses
    res = da.flutter(subcase=2)
    t4 = time.perf_counter()
    c4 = time.process_time()
    res2 = da.flutter_for_fe(modes, subcase=2)
    t5 = time.perf_counter()
    p = next(q for q in res.subcases[0].flutter_points if q.mode == 4)
    state = "warm (read from disk)" if misses == 0 else f"cold ({misses} computed)"
    print(f"  AIC cache {state}, {hits} hits; load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    print(f"    imports                    : {t_imp - T_START:7.3f} s")
    print(f"    read deck + mesh + splines : {t1 - t0:7.3f} s")
    print(f"    FE assembly + modes        : {t2 - t1:7.3f} s")
    print(f"    15 AICs + Q_hh             : {t3 - t2:7.3f} s")
    print(f"    PK flutter                 : {t4 - t3:7.3f} s")
    print(f"    total deck-to-flutter      : {t4 - T_START:7.3f} s   target < 5 s "
          f"(CPU {c4 - C_START:.3f} s incl. imports)")
    print(f"    variant re-run (AICs in memory): {t5 - t4:7.3f} s   ratio "
          f"{(t4 - T_START) / (t5 - t4):.1f}x")
    print(f"    mode 4 flutter: V = {p.velocity:.2f} m/s, f = {p.frequency_hz:.3f} Hz; "
          f"variant: {res2.subcases[0].flutter_points[0].velocity:.2f} m/s")


def main() -> None:
    print("bah_plane_qhh.bdf subcase 2 (M 0.2, PK), each run a fresh process")
    with tempfile.TemporaryDirectory(prefix="flutterrisk-aic-") as d:
        env = dict(os.environ, FLUTTERRISK_AIC_CACHE=d)
        for label in ("run 1 (cold AIC cache)", "run 2 (warm AIC cache)"):
            print(label)
            t = time.perf_counter()
            subprocess.run([sys.executable, __file__, "--once"], env=env, check=True)
            print(f"    process wall time (incl. interpreter start): "
                  f"{time.perf_counter() - t:7.3f} s")


if __name__ == "__main__":
    if "--once" in sys.argv:
        run_once()
    else:
        main()
