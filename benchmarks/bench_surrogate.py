"""Benchmark: surrogate accuracy on a run store and prediction throughput.

Splits a run store (``--runs``) into training and held-out runs, fits a single GP
(without reduction, with PLS, with an active subspace from GP gradients) and the
mixture of experts (classifier + one GP per mechanism; the min of experts needs the
store's ``class_flutter_speed``, used when present), and prints, per model, the
held-out class accuracy, RMSE and Q^2 per mechanism and the KS distance of the
population CDF; then prediction samples/s (mean only, and mean + std) against a
baseline: scikit-learn's plain GaussianProcessRegressor.predict on the same inputs.

Usage: python benchmarks/bench_surrogate.py --runs runs.nc [--n-train 200]
Without --runs, a synthetic two-mechanism store is used (known truth).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, DotProduct, WhiteKernel

from flutterrisk.surrogates import (
    FlutterGPRegressor,
    MinOfExpertsGP,
    MixtureOfExpertsGP,
    OutOfDomainWarning,
)
from flutterrisk.surrogates.data import TrainingData, from_store
from flutterrisk.surrogates.metrics import validation_metrics

#: a linear trend plus an isotropic RBF (with many features and few runs the response is
#: close to linear; an RBF alone does not extrapolate the trend)
LINEAR_RBF = (ConstantKernel(0.1, (1e-4, 1e2)) * DotProduct(1.0, "fixed")
              + ConstantKernel(1.0, (1e-3, 1e3)) * RBF(1.0, (1e-2, 1e3))
              + WhiteKernel(1e-2, (1e-8, 1.0)))


def _synthetic(n: int, seed: int) -> TrainingData:
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 8))
    v1 = 1.0 + 0.08 * X[:, 0] + 0.04 * X[:, 1] + 0.01 * X[:, 0] ** 2
    v2 = 1.08 + 0.010 * X[:, 2] + 0.005 * X[:, 3]
    lab = np.where(v1 < v2, "fin", "rudder").astype(object)
    return TrainingData(X=X, y=np.minimum(v1, v2), mechanism=lab,
                        feature_names=[f"x{i}" for i in range(8)], run=np.arange(n),
                        v_max=None, class_names=["fin", "rudder"], class_speeds=np.c_[v1, v2])


def _split(td: TrainingData, n_train: int) -> tuple[TrainingData, TrainingData]:
    def take(idx):
        return TrainingData(
            X=td.X[idx], y=td.y[idx], mechanism=td.mechanism[idx],
            feature_names=td.feature_names, run=td.run[idx], v_max=td.v_max,
            class_names=td.class_names,
            class_speeds=None if td.class_speeds is None else td.class_speeds[idx])
    n = td.y.size
    return take(np.arange(min(n_train, n - 10))), take(np.arange(min(n_train, n - 10), n))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", default=None)
    ap.add_argument("--n-train", type=int, default=200)
    args = ap.parse_args()
    td = _synthetic(2200, 0) if args.runs is None else from_store(args.runs)
    tr, te = _split(td, args.n_train)
    print(f"store: {args.runs or 'synthetic'}; {tr.y.size} training / {te.y.size} held-out "
          f"runs, {tr.X.shape[1]} features")
    models = {
        "GP (no reduction)": FlutterGPRegressor(v_max=td.v_max, random_state=0),
        "GP + PLS(3)": FlutterGPRegressor(reduction="pls", n_components=3, v_max=td.v_max,
                                          random_state=0),
        "GP + active subspace": FlutterGPRegressor(reduction="active_subspace",
                                                   v_max=td.v_max, random_state=0),
        "mixture of experts": MixtureOfExpertsGP(v_max=td.v_max, random_state=0),
        "mixture of experts + PLS(3)": MixtureOfExpertsGP(
            FlutterGPRegressor(reduction="pls", n_components=3), v_max=td.v_max,
            random_state=0),
        "mixture of experts, linear+RBF kernel": MixtureOfExpertsGP(
            FlutterGPRegressor(kernel=LINEAR_RBF), v_max=td.v_max, random_state=0),
    }
    if tr.class_speeds is not None:
        models["min of experts"] = MinOfExpertsGP(v_max=td.v_max, random_state=0)
    fitted = {}
    for name, m in models.items():
        t = time.perf_counter()
        if isinstance(m, MinOfExpertsGP):
            m.fit(tr.X, tr.class_speeds, class_names=tr.class_names)
        elif isinstance(m, MixtureOfExpertsGP):
            m.fit(tr.X, tr.y, mechanism=tr.mechanism)
        else:
            m.fit(tr.X, tr.y)
        t_fit = time.perf_counter() - t
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", OutOfDomainWarning)
            met = validation_metrics(m, te.X, te.y, te.mechanism, te.v_max)
        fitted[name] = m
        per = "  ".join(
            f"{c}: n={v.n} rmse={v.rmse:.4g} Q2={v.q2:.3f}"
            + (f" (expert Q2={v.expert_q2:.3f})" if v.expert_q2 is not None else "")
            for c, v in (met.per_mechanism or {}).items())
        acc = met.class_accuracy
        print(f"{name:28s} fit {t_fit:6.1f} s  RMSE {met.rmse:.4g}  Q2 {met.q2:.3f}  "
              f"KS {met.ks_distance:.3f}  class acc "
              f"{'-' if acc is None else f'{acc:.3f}'}\n{'':28s} {per}")
    # throughput
    gp = fitted["GP + PLS(3)"]
    rng = np.random.default_rng(1)
    Xp = tr.X[rng.integers(0, tr.y.size, 100_000)] + 0.01 * rng.standard_normal(
        (100_000, tr.X.shape[1]))
    gp.set_params(out_of_domain="ignore")
    t = time.perf_counter()
    gp.predict(Xp)
    t_m = time.perf_counter() - t
    t = time.perf_counter()
    gp.predict(Xp[:20_000], return_std=True)
    t_s = (time.perf_counter() - t) * 5
    T = (Xp - gp.x_mean_) / gp.x_scale_ @ gp.projection_
    t = time.perf_counter()
    gp.gp_.predict(T)
    t_b = time.perf_counter() - t
    print(f"prediction (GP + PLS(3), {tr.y.size} training runs): mean {1e5 / t_m:.3g} "
          f"samples/s, mean+std {1e5 / t_s:.3g} samples/s; baseline sklearn "
          f"GaussianProcessRegressor.predict on the reduced inputs {1e5 / t_b:.3g} samples/s "
          f"(ratio {t_b / t_m:.2f})")
    print("(shared 2-core machine; timings inflated by other jobs)")


if __name__ == "__main__":
    main()
