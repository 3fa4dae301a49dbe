"""Benchmark: formulation 2 service-life Monte Carlo (target >= 1e7 lives/min on 2 cores).

Prints, in the same run, the lives per second of the numba kernel (1 and 2 worker
processes, joblib/loky as ``flutterrisk sample``) and of the plain NumPy reference
(vectorised, same primitives), with the ratio; then the precision per unit time of
the life-POF estimators on the default fleet at design margin 1.45 (POF below 1e-6,
from rare very large damages): plain indicator Monte Carlo, conditioning on the
analytic airspeed CDF, and conditioning plus importance sampling of arrivals and
sizes. Figure of merit ``1 / (cov^2 t)`` (independent of the number of lives: the
c.o.v. after one second of sampling is ``1/sqrt(FOM)``).

The residual flutter-speed model is the default rule-of-mixtures model inside the
kernel. A step-7 surrogate runs through the NumPy path: the last block times a
:class:`~flutterrisk.surrogates.FlutterGPRegressor` (fitted to 250 synthetic runs with
the run stores' damage features, as in tests/life/test_life_residual.py) plugged in by
:func:`flutterrisk.life.residual.surrogate_residual_model`, beside the NumPy reference
of the rule-of-mixtures model in the same run.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives


def _timed(**kw):  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    ds = simulate_lives(**kw)
    return ds, time.perf_counter() - t


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lives", type=int, default=4_000_000, help="lives per numba timing")
    ap.add_argument("--ref-lives", type=int, default=400_000, help="lives for the reference")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many timed runs")
    ap.add_argument("--surrogate-lives", type=int, default=100_000,
                    help="lives timed with the GP surrogate")
    args = ap.parse_args(argv)
    cfg = LifeConfig()
    print(f"service-life Monte Carlo, default fleet ({cfg.life_hours:.0f} FH, "
          f"{cfg.expected_damages().sum():.2f} damages/life, visual each flight + "
          f"instrumental every 12000 FH), load avg {os.getloadavg()[0]:.2f}")
    simulate_lives(cfg, 1000, rng=0)  # compile / load the numba cache
    rates = {}
    for label, kw in [("numba, 1 worker", {"workers": 1}), ("numba, 2 workers", {"workers": 2}),
                      ("NumPy reference, 1 worker", {"engine": "numpy"})]:
        n = args.ref_lives if "engine" in kw else args.lives
        best = math.inf
        for r in range(args.repeat):
            _, t = _timed(cfg=cfg, n_lives=n, rng=r, estimator="conditional", **kw)
            best = min(best, t)
        rates[label] = n / best
        print(f"  {label:28s} {rates[label]:12.0f} lives/s  ({60 * rates[label]:.3g} lives/min)")
    r2 = rates["numba, 2 workers"]
    print(f"  numba 2 workers vs NumPy reference: {r2 / rates['NumPy reference, 1 worker']:.1f}x;"
          f" 1 worker vs reference: "
          f"{rates['numba, 1 worker'] / rates['NumPy reference, 1 worker']:.1f}x; target 1e7/min "
          f"on 2 cores: {'met' if 60 * r2 >= 1e7 else 'MISSED'}")

    print("estimator precision per second (default fleet at m = 1.45, 1 worker):")
    n = args.lives // 4
    cfg = LifeConfig(margin=1.45)
    rows = [("plain MC (indicator)", {"estimator": "plain"}, "plain"),
            ("conditional on airspeed CDF", {"estimator": "conditional"}, "conditional"),
            ("conditional + IS (rate x2, size x4)",
             {"estimator": "conditional", "importance": ImportanceSampling(2.0, 4.0)},
             "conditional")]
    foms = []
    for label, kw, est in rows:
        ds, t = _timed(cfg=cfg, n_lives=n, rng=100, **kw)
        p, se = float(ds.pof.sel(estimator=est)), float(ds.pof_se.sel(estimator=est))
        cov = se / p if p > 0 else math.inf
        fom = 1.0 / (cov * cov * t) if p > 0 and se > 0 else 0.0
        foms.append(fom)
        print(f"  {label:36s} POF {p:.3e} +- {se:.1e}  c.o.v. {cov:6.3f}  {t:5.1f} s  "
              f"FOM 1/(cov^2 t) {fom:9.3g}/s")
    if foms[1] > 0:
        print(f"  IS + conditioning vs conditioning alone: {foms[2] / foms[1]:.0f}x FOM; "
              f"plain MC: {'no failure observed' if foms[0] == 0 else f'{foms[2] / foms[0]:.0f}x'}")
    surrogate_block(args.surrogate_lives, rates["NumPy reference, 1 worker"])
    print("(timings on a shared 2-core machine; other jobs may inflate them)")


def surrogate_block(n: int, ref_rate: float) -> None:
    """Lives/s with a fitted GP surrogate as the residual flutter-speed model."""
    from flutterrisk.life.model import torsion_influence
    from flutterrisk.life.residual import DAMAGE_FEATURE_NAMES, surrogate_residual_model
    from flutterrisk.surrogates import FlutterGPRegressor

    names = ["field.xi0", "damage.stiffness_factor", "damage.z", "damage.added_mass"]
    g = np.random.default_rng(3)
    m = 250
    f = np.where(g.random(m) < 0.8, 1 - g.uniform(0, 0.7, m), 1.0)
    X = np.column_stack([g.normal(size=m), f, g.random(m), np.where(g.random(m) < 0.4, 0.3,
                                                                    0.0)])
    y = (300 * np.sqrt(1 - 0.2 * (1 - X[:, 1]) * torsion_influence(X[:, 2]))
         * (1 - 0.005 * X[:, 3]) * (1 + 0.01 * X[:, 0]))
    t0 = time.perf_counter()
    gp = FlutterGPRegressor(reduction=None, random_state=0, out_of_domain="ignore").fit(X, y)
    t_fit = time.perf_counter() - t0
    assert set(names[1:]) <= set(DAMAGE_FEATURE_NAMES)
    model = surrogate_residual_model(gp, names, mass_unit_kg=1.0)
    cfg = LifeConfig()
    _, t = _timed(cfg=cfg, n_lives=n, rng=5, estimator="conditional", model=model)
    rate = n / t
    print(f"with a fitted GP surrogate (250 training runs, 4 features; fit {t_fit:.1f} s), "
          "NumPy path, 1 worker:")
    print(f"  {'GP surrogate':28s} {rate:12.0f} lives/s  ({60 * rate:.3g} lives/min); "
          f"rule-of-mixtures NumPy reference {ref_rate:.0f}/s: {rate / ref_rate:.2f}x; "
          f"target 1e7/min: {'met' if 60 * rate * 2 >= 1e7 else 'MISSED'} (x2 workers)")


if __name__ == "__main__":
    main()
