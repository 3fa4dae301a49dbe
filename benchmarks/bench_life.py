"""Benchmark: formulation 2 service-life Monte Carlo (target >= 1e7 lives/min on 2 cores).

Prints, in the same run:

1. the lives per second of the numba kernel with the default rule-of-mixtures model
   (1 and 2 worker processes, joblib/loky as ``flutterrisk sample``) and of its plain
   NumPy reference (vectorised, same primitives), with the ratio;
2. the same with a step-7 surrogate as the residual flutter-speed model: a
   :class:`~flutterrisk.surrogates.FlutterGPRegressor` fitted to 250 synthetic runs
   with the run stores' damage features (as in tests/life/test_life_residual.py),
   (a) tabulated once by :meth:`flutterrisk.life.residual.TabulatedResidual.
   from_surrogate` and read by the numba kernel on 1 and 2 workers, (b) called directly
   per interval (:func:`~flutterrisk.life.residual.surrogate_residual_model`, the NumPy
   path), (c) the NumPy reference of the tabulated path; ratios against (b) and (c),
   and the table's build time and interpolation error;
3. the precision per unit time of the life-POF estimators on the default fleet at
   design margin 1.45 (POF below 1e-6, from rare very large damages), with the
   rule-of-mixtures model and with the tabulated surrogate: plain indicator Monte
   Carlo, conditioning on the analytic airspeed CDF, and conditioning plus importance
   sampling of arrivals and sizes. Figure of merit ``1 / (cov^2 t)`` (independent of
   the number of lives); the c.o.v. after one second of sampling is ``1/sqrt(FOM)``.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from typing import Any

import numpy as np

from flutterrisk.life.simulate import ImportanceSampling, LifeConfig, simulate_lives


def _timed(**kw):  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    ds = simulate_lives(**kw)
    return ds, time.perf_counter() - t


def _rate(n: int, repeat: int, **kw: Any) -> float:
    best = math.inf
    for r in range(repeat):
        _, t = _timed(n_lives=n, rng=r, estimator="conditional", **kw)
        best = min(best, t)
    return n / best


def _row(label: str, rate: float, extra: str = "") -> None:
    print(f"  {label:36s} {rate:12.0f} lives/s  ({60 * rate:.3g} lives/min){extra}")


def fit_gp() -> tuple[Any, list[str], float]:
    """The benchmark's GP surrogate (250 synthetic runs, 4 features) and its fit time."""
    from flutterrisk.life.model import torsion_influence
    from flutterrisk.life.residual import DAMAGE_FEATURE_NAMES
    from flutterrisk.surrogates import FlutterGPRegressor

    names = ["field.xi0", "damage.stiffness_factor", "damage.z", "damage.added_mass"]
    assert set(names[1:]) <= set(DAMAGE_FEATURE_NAMES)
    g = np.random.default_rng(3)
    m = 250
    f = np.where(g.random(m) < 0.8, 1 - g.uniform(0, 0.7, m), 1.0)
    X = np.column_stack([g.normal(size=m), f, g.random(m), np.where(g.random(m) < 0.4, 0.3,
                                                                    0.0)])
    y = (300 * np.sqrt(1 - 0.2 * (1 - X[:, 1]) * torsion_influence(X[:, 2]))
         * (1 - 0.005 * X[:, 3]) * (1 + 0.01 * X[:, 0]))
    t0 = time.perf_counter()
    gp = FlutterGPRegressor(reduction=None, random_state=0, out_of_domain="ignore").fit(X, y)
    return gp, names, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lives", type=int, default=4_000_000, help="lives per numba timing")
    ap.add_argument("--ref-lives", type=int, default=400_000, help="lives for the reference")
    ap.add_argument("--repeat", type=int, default=2, help="best of this many timed runs")
    ap.add_argument("--surrogate-lives", type=int, default=100_000,
                    help="lives timed with the direct GP surrogate calls")
    args = ap.parse_args(argv)
    cfg = LifeConfig()
    print(f"service-life Monte Carlo, default fleet ({cfg.life_hours:.0f} FH, "
          f"{cfg.expected_damages().sum():.2f} damages/life, visual each flight + "
          f"instrumental every 12000 FH), load avg {os.getloadavg()[0]:.2f}")
    simulate_lives(cfg, 1000, rng=0)  # compile / load the numba cache
    print("rule-of-mixtures residual model [E12]:")
    rates = {}
    for label, n, kw in [("numba, 1 worker", args.lives, {"workers": 1}),
                         ("numba, 2 workers", args.lives, {"workers": 2}),
                         ("NumPy reference, 1 worker", args.ref_lives, {"engine": "numpy"})]:
        rates[label] = _rate(n, args.repeat, cfg=cfg, **kw)
        _row(label, rates[label])
    r2, ref = rates["numba, 2 workers"], rates["NumPy reference, 1 worker"]
    print(f"  numba 2 workers vs NumPy reference: {r2 / ref:.1f}x; 1 worker vs reference: "
          f"{rates['numba, 1 worker'] / ref:.1f}x; target 1e7/min on 2 cores: "
          f"{'met' if 60 * r2 >= 1e7 else 'MISSED'}")
    table = surrogate_block(args, cfg)
    precision_block(args.lives // 4, None, "rule-of-mixtures model")
    precision_block(args.lives // 4, table, "tabulated GP surrogate")
    print(f"(timings on a shared 2-core machine; other jobs may inflate them; load avg now "
          f"{os.getloadavg()[0]:.2f})")


def surrogate_block(args: argparse.Namespace, cfg: LifeConfig) -> Any:
    """Lives/s with a fitted GP surrogate: tabulated (numba) vs direct calls (NumPy)."""
    from flutterrisk.life.residual import TabulatedResidual, surrogate_residual_model

    gp, names, t_fit = fit_gp()
    t0 = time.perf_counter()
    table = TabulatedResidual.from_surrogate(gp, cfg, names, mass_unit_kg=1.0)
    t_tab = time.perf_counter() - t0
    n_nodes = table.ratio.size
    print(f"GP surrogate as residual model (250 training runs, 4 features; fit {t_fit:.1f} s; "
          f"table {'x'.join(map(str, table.ratio.shape))} = {n_nodes} surrogate calls in "
          f"{t_tab:.2f} s, interpolation error max {table.interpolation_error:.1e} in the "
          "ratio):")
    simulate_lives(cfg, 1000, rng=0, model=table)  # compile / load the numba cache
    rates = {}
    for label, n, kw in [
            ("(a) numba + table, 1 worker", args.lives, {"workers": 1, "model": table}),
            ("(a) numba + table, 2 workers", args.lives, {"workers": 2, "model": table}),
            ("(c) NumPy reference of the table", args.ref_lives,
             {"engine": "numpy", "model": table})]:
        rates[label] = _rate(n, args.repeat, cfg=cfg, **kw)
        _row(label, rates[label])
    direct = surrogate_residual_model(gp, names, mass_unit_kg=1.0)
    rates["direct"] = _rate(args.surrogate_lives, 1, cfg=cfg, model=direct)
    _row("(b) direct GP calls, NumPy, 1 worker", rates["direct"])
    a1, a2 = rates["(a) numba + table, 1 worker"], rates["(a) numba + table, 2 workers"]
    c = rates["(c) NumPy reference of the table"]
    print(f"  table on 2 workers vs direct GP calls: {a2 / rates['direct']:.0f}x (1 worker: "
          f"{a1 / rates['direct']:.0f}x); vs NumPy reference of the table: {a2 / c:.1f}x "
          f"(1 worker: {a1 / c:.1f}x); target 1e7/min on 2 cores with the surrogate: "
          f"{'met' if 60 * a2 >= 1e7 else 'MISSED'}")
    return table


def precision_block(n: int, model: Any, label: str) -> None:
    """c.o.v. per second of plain MC, conditioning, conditioning + IS (1 worker)."""
    print(f"estimator precision per second, {label} (default fleet at m = 1.45, 1 worker, "
          f"{n} lives):")
    cfg = LifeConfig(margin=1.45)
    rows = [("plain MC (indicator)", {"estimator": "plain"}, "plain"),
            ("conditional on airspeed CDF", {"estimator": "conditional"}, "conditional"),
            ("conditional + IS (rate x2, size x4)",
             {"estimator": "conditional", "importance": ImportanceSampling(2.0, 4.0)},
             "conditional")]
    foms, pofs, times = [], [], []
    for name, kw, est in rows:
        ds, t = _timed(cfg=cfg, n_lives=n, rng=100, model=model, **kw)
        p, se = float(ds.pof.sel(estimator=est)), float(ds.pof_se.sel(estimator=est))
        pofs.append(p)
        times.append(t)
        cov = se / p if p > 0 else math.inf
        fom = 1.0 / (cov * cov * t) if p > 0 and se > 0 else 0.0
        foms.append(fom)
        c1 = f"{1 / math.sqrt(fom):8.3g}" if fom > 0 else "     inf"
        print(f"  {name:36s} POF {p:.3e} +- {se:.1e}  c.o.v. {cov:6.3f}  {t:5.1f} s  "
              f"FOM 1/(cov^2 t) {fom:9.3g}/s  c.o.v. after 1 s {c1}")
    # plain MC's FOM follows from its rate and the POF: cov^2 = (1 - p) / (N p), so
    # FOM = (N / t) p / (1 - p); with the IS estimate of p when plain MC saw no failure
    p_is = pofs[2]
    fom_plain = foms[0] if foms[0] > 0 else n / times[0] * p_is / (1.0 - p_is)
    how = "measured" if foms[0] > 0 else f"expected at POF {p_is:.2e}, no failure observed"
    print(f"  plain MC FOM {fom_plain:.3g}/s ({how}; c.o.v. after 1 s "
          f"{1 / math.sqrt(fom_plain):.3g}): conditional + IS {foms[2] / fom_plain:.0f}x, "
          f"conditional alone {foms[1] / fom_plain:.2g}x")


if __name__ == "__main__":
    main()
