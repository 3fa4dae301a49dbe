"""Benchmark: AK-MCS/AK-IS against OpenTURNS subset simulation and FORM + importance
sampling, on limit states with exact POFs, including small POFs with several failure
regions (issue 25).

Limit states (standard-normal inputs, failure where g <= 0; references in
``flutterrisk.surrogates.limit_states`` and tests/surrogates/test_active_regions.py):

- ``linear beta=3`` (2-D), ``linear beta=4.75`` (2-D), ``linear beta=5`` (20-D):
  ``Phi(-beta)``, closed form;
- ``four-branch k=6/7`` (Echard, Gayton & Lemaire 2011), ``four-branch b=5 k=10``
  (thresholds moved out, four separate regions): one-dimensional quadrature
  (``four_branch_pof``);
- ``parabolic b=4``: one-dimensional quadrature; ``parabolic 10-D``: ``b = 5``,
  ``kappa = 0.2`` in 10 inputs of which 8 do not enter (1.9127e-5, the same quadrature);
  both have two design points (``_parabola_dp``: ``(0, b)`` is a saddle), so two
  regions (they meet over the vertex);
- ``2 regions`` (2-D, branches 127 degrees apart, beta 3.9/4.0 and 5.7/5.8) and
  ``3-branch 6-D`` (orthogonal, beta 4.5/4.6/4.8): series systems of linear branches,
  inclusion-exclusion / ``1 - prod(1 - Phi(-beta_i))`` (``series_linear_pof``).

Each method runs on every case over several seeds; reported: mean calls, mean
reported c.o.v., the observed relative RMS error against the reference, and how many of
the case's failure regions the method *saw* (the failing points it used, each assigned
to the nearest exact design point; for AK-IS its mixture centres; a region counts when
it holds at least 2 % of them; the worst seed is shown). "calls@cov" scales each
method's calls to the case's target c.o.v. by ``calls (cov / target)^2`` (Monte Carlo
scaling; for AK-MCS/AK-IS the calls are not sampling-bound, so they are shown as run).

- AK: ``estimate_pof(target_cov=T)`` (T = 0.05 for the larger POFs, 0.1 for the small
  ones, as in issue 25), with its ``trusted`` flag;
- SS: OpenTURNS ``SubsetSampling`` (conditional probability 0.1, ``--subset-n``
  samples per level);
- FORM+IS: OpenTURNS ``FORM`` (Abdo-Rackwitz, finite-difference gradients counted as
  calls) then ``ProbabilitySimulationAlgorithm`` with an ``ImportanceSamplingExperiment``
  ``N(u*, I)`` to the target c.o.v. (blocks of 100);
- lines: the direct chain's method (:mod:`flutterrisk.surrogates.chain_importance`,
  what the tail's small POFs use) on the analytic limit state: design points by ray
  iteration (forward-difference gradients, ``n + 1`` calls each, counted), a region
  search of ``--restarts`` restarts from random directions of the full space, then
  line sampling along every design point found, joined by FORM pair intersections;
  the limit state is read as a speed ``100 (1 + g)`` against the target 100
  (``--deflate``: restarts away from the regions found).

Needs ``openturns`` (dev extra) for SS and FORM+IS. Usage: python
benchmarks/bench_active.py [--seeds N] [--cases name,name] [--subset-n N]
[--methods ak,ss,form-is,lines] [--restarts K]
"""

from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np
from scipy import special

from flutterrisk.surrogates.active import estimate_pof
from flutterrisk.surrogates.limit_states import (
    four_branch,
    four_branch_pof,
    linear,
    parabolic,
    series_linear,
    series_linear_pof,
)

_SQ = math.sqrt(0.5)
_D2 = np.array([[1.0, -0.6], [0.0, 0.8]])
_Q6 = np.linalg.qr(np.random.default_rng(5).standard_normal((6, 3)))[0]


def _diag(n: int, beta: float) -> np.ndarray:
    return np.full((1, n), beta / math.sqrt(n))


def _four_dp(b: float, k: float) -> np.ndarray:
    # design points: the curved branches at w = +-b (v = 0), the linear ones at v = +-k/2
    return np.array([[b * _SQ, b * _SQ], [-b * _SQ, -b * _SQ],
                     [k / 2 * _SQ, -k / 2 * _SQ], [-k / 2 * _SQ, k / 2 * _SQ]])


def _parabola_dp(b: float, kappa: float, n_dim: int) -> np.ndarray:
    """Design points of ``g = b - u2 - kappa u1^2``: ``min u1^2 + (b - kappa u1^2)^2``
    is at ``u1 = 0`` only when ``b <= 1 / (2 kappa)``; beyond, ``(0, b)`` is a saddle and
    the two design points are ``(+-sqrt((b - 1/(2 kappa)) / kappa), 1 / (2 kappa))``
    (``b = 5, kappa = 0.2``: ``(+-3.54, 2.5)``, ``|u*| = 4.33``)."""
    out = np.zeros((1 if b <= 0.5 / kappa else 2, n_dim))
    if out.shape[0] == 1:
        out[0, 1] = b
    else:
        out[:, 0] = [math.sqrt((b - 0.5 / kappa) / kappa), -math.sqrt((b - 0.5 / kappa) / kappa)]
        out[:, 1] = 0.5 / kappa
    return out


def _series_dp(betas, dirs) -> np.ndarray:
    a = dirs / np.linalg.norm(dirs, axis=0, keepdims=True)
    return (a * np.asarray(betas)).T


# name, g, n_dim, reference, target c.o.v., exact design points (one per region)
CASES = [
    ("linear beta=3", linear(3.0), 2, float(special.ndtr(-3.0)), 0.05, _diag(2, 3.0)),
    ("four-branch k=6", four_branch(6), 2, four_branch_pof(6), 0.05, _four_dp(3, 6)),
    ("four-branch k=7", four_branch(7), 2, four_branch_pof(7), 0.05, _four_dp(3, 7)),
    ("parabolic b=4", parabolic(4.0, 0.25), 2, 6.945047051628201e-4, 0.05,
     _parabola_dp(4.0, 0.25, 2)),
    ("linear beta=4.75", linear(4.75), 2, float(special.ndtr(-4.75)), 0.05, _diag(2, 4.75)),
    ("2 regions 8e-5", series_linear((3.9, 4.0), _D2), 2, series_linear_pof((3.9, 4.0), _D2),
     0.1, _series_dp((3.9, 4.0), _D2)),
    ("4-branch b5 k10", four_branch(10, 5), 2, four_branch_pof(10, 5), 0.1, _four_dp(5, 10)),
    ("2 regions 9e-9", series_linear((5.7, 5.8), _D2), 2, series_linear_pof((5.7, 5.8), _D2),
     0.1, _series_dp((5.7, 5.8), _D2)),
    ("3-branch 6-D", series_linear((4.5, 4.6, 4.8), _Q6), 6,
     series_linear_pof((4.5, 4.6, 4.8), _Q6), 0.1, _series_dp((4.5, 4.6, 4.8), _Q6)),
    ("linear 20-D b=5", linear(5.0), 20, float(special.ndtr(-5.0)), 0.1, _diag(20, 5.0)),
    # g = 5 - u2 - 0.2 u1^2 with 8 more inputs that do not enter: quadrature as above
    ("parabolic 10-D", lambda u: parabolic(5.0, 0.2)(u), 10, 1.912741574341514e-05, 0.1,
     _parabola_dp(5.0, 0.2, 10)),
]


def _regions_seen(points: np.ndarray, dps: np.ndarray) -> int:
    """Regions (exact design points) holding >= 2 % of ``points`` (nearest-assigned)."""
    if points.size == 0:
        return 0
    d2 = ((points[:, None, :] - dps[None, :, :]) ** 2).sum(axis=2)
    counts = np.bincount(np.argmin(d2, axis=1), minlength=dps.shape[0])
    return int(np.sum(counts >= 0.02 * points.shape[0]))


class _Counted:
    """A vectorised limit state for OpenTURNS that counts calls and keeps failing inputs."""

    def __init__(self, g) -> None:
        self.g, self.calls, self.fail = g, 0, []

    def __call__(self, x):
        a = np.asarray(x, dtype=float)
        self.calls += a.shape[0]
        v = np.asarray(self.g(a), dtype=float)
        self.fail.append(a[v <= 0])
        return v[:, None]

    def failing(self) -> np.ndarray:
        return np.vstack(self.fail) if self.fail else np.zeros((0, 1))


def _event(ot, f: _Counted, n_dim: int):
    fun = ot.PythonFunction(n_dim, 1, func_sample=f)
    return ot.ThresholdEvent(ot.CompositeRandomVector(fun, ot.RandomVector(ot.Normal(n_dim))),
                             ot.LessOrEqual(), 0.0)


def subset(g, n_dim: int, n_per_level: int, seed: int):
    import openturns as ot

    ot.RandomGenerator.SetSeed(seed)
    f = _Counted(g)
    algo = ot.SubsetSampling(_event(ot, f, n_dim))
    algo.setBlockSize(1000)  # samples per level = outer sampling x block size
    algo.setMaximumOuterSampling(max(1, n_per_level // 1000))
    algo.setConditionalProbability(0.1)
    algo.run()
    r = algo.getResult()
    # the failing points of the last level are the ones the estimate rests on
    last = f.failing()[-n_per_level:]
    return r.getProbabilityEstimate(), r.getCoefficientOfVariation(), f.calls, last


def form_is(g, n_dim: int, target_cov: float, seed: int):
    import openturns as ot

    ot.RandomGenerator.SetSeed(seed)
    f = _Counted(g)
    event = _event(ot, f, n_dim)
    solver = ot.AbdoRackwitz()
    solver.setMaximumIterationNumber(100)
    rs = np.random.default_rng(seed)
    solver.setStartingPoint(ot.Point((0.1 * rs.standard_normal(n_dim)).tolist()))
    form = ot.FORM(solver, event)
    form.run()
    dp = np.array(form.getResult().getStandardSpaceDesignPoint())
    f.fail = []
    exp = ot.ImportanceSamplingExperiment(ot.Normal(ot.Point(dp.tolist()),
                                                    ot.CovarianceMatrix(n_dim)))
    algo = ot.ProbabilitySimulationAlgorithm(event, exp)
    algo.setBlockSize(100)
    algo.setMaximumOuterSampling(20_000)
    algo.setMaximumCoefficientOfVariation(target_cov)
    algo.run()
    r = algo.getResult()
    return r.getProbabilityEstimate(), r.getCoefficientOfVariation(), f.calls, f.failing()


class _GChain:
    """An analytic limit state with the direct chain's interface (one class, ``g``):
    speed ``100 (1 + g(u))``, failing at or below 100; every call counted, the
    forward-difference gradients' included."""

    v_dive = 100.0

    def __init__(self, g, n_dim: int) -> None:
        self.g, self.n = g, n_dim
        self.feature_names = [f"u{i}" for i in range(n_dim)]
        self.calls = 0

    def _v(self, u: np.ndarray) -> float:
        self.calls += 1
        return 100.0 * (1.0 + float(np.asarray(self.g(np.asarray(u, dtype=float)[None, :]))[0]))

    def evaluate_features(self, u, rng=None):
        from flutterrisk.virtual_tests.store import RunResult

        v = self._v(u)
        return RunResult(-1, np.asarray(u, dtype=float), "ok", v, 1.0, "g", "g",
                         class_flutter_speed={"g": v})

    def gradient(self, u):
        from types import SimpleNamespace

        u = np.asarray(u, dtype=float)
        v0, h = self._v(u), 1e-6
        grad = np.array([(self._v(u + h * e) - v0) / h for e in np.eye(self.n)])
        d = grad / max(float(np.linalg.norm(grad)), 1e-300)
        return SimpleNamespace(classes=("g",), eas=np.array([v0]), gradients=grad[None, :],
                               directions=lambda d=d: d[:, None])


def lines(g, n_dim: int, target_cov: float, seed: int, restarts: int, deflate: bool):
    """FORM design points with a region search, then line sampling (module doc)."""
    from flutterrisk.surrogates.chain_importance import region_search, sample_lines

    ch = _GChain(g, n_dim)
    rs = region_search(ch, target=100.0, gradient=ch.gradient, n_restarts=restarts,
                       space="full", seed=seed, deflate=deflate)
    found = rs.found
    if not found:
        return 0.0, math.inf, ch.calls, np.zeros((0, n_dim)), False
    v_nom = ch.evaluate_features(np.zeros(n_dim)).class_flutter_speed["g"]
    ls = sample_lines(ch, found, target=100.0, v_nominal=[v_nom] * len(found),
                      budget=100_000, spent=ch.calls, target_cov=target_cov, seed=seed,
                      residual=False, tol=1e-3)
    trusted = not (rs.flags() + ls.flags)
    return ls.pof, ls.cov, ch.calls, np.stack([np.asarray(d.u) for d in found]), trusted


def _row(name: str, ref: float, t: float, k: int, label: str, res: list) -> str:
    a = np.array([(p, c, n) for p, c, n, _ in res], dtype=float)
    rmse = math.sqrt(np.mean((a[:, 0] / ref - 1) ** 2))
    seen = min(s for *_, s in res)
    cov = float(np.mean(a[:, 1]))
    scaled = a[:, 2].mean() * (cov / t) ** 2 if label != "AK" else a[:, 2].mean()
    return (f"{name:17s} {ref:9.3e} {t:4.2f} {label:7s} {a[:, 2].mean():9.0f} {scaled:9.0f} "
            f"{cov:6.3f} {rmse:6.3f} {float(np.mean(a[:, 0]) / ref):6.3f} {seen:d}/{k}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--subset-n", type=int, default=12000, help="samples per subset level")
    ap.add_argument("--cases", default="", help="comma-separated case names (default all)")
    ap.add_argument("--methods", default="ak,ss,form-is",
                    help="comma-separated methods to run (ak, ss, form-is, lines)")
    ap.add_argument("--restarts", type=int, default=6,
                    help="restarts of the lines' region search (default 6)")
    ap.add_argument("--deflate", action="store_true",
                    help="the lines' restarts away from the regions found (region_search "
                         "deflate)")
    args = ap.parse_args()
    methods = {m.strip() for m in args.methods.split(",") if m.strip()}
    try:
        import openturns as ot

        ot_version = ot.__version__
    except ImportError:
        ot_version = None
    want = [c.strip() for c in args.cases.split(",") if c.strip()]
    print(f"AK-MCS/AK-IS (flutterrisk) vs OpenTURNS {ot_version} subset simulation (SS) and "
          f"FORM + importance sampling (FORM+IS), {args.seeds} seeds")
    print(f"{'case':17s} {'ref':>9s} {'tcov':>4s} {'method':7s} {'calls':>9s} "
          f"{'calls@cov':>9s} {'cov':>6s} {'rmse':>6s} {'ratio':>6s} regions")
    for name, g, n_dim, ref, t, dps in CASES:
        if want and name not in want:
            continue
        ak = []
        tic = time.perf_counter()
        trusted = []
        for s in range(args.seeds if "ak" in methods else 0):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                r = estimate_pof(g, n_dim, target_cov=t, random_state=s, max_calls=800)
            pts = (r.design_points if r.design_points is not None
                   else r.doe[r.doe_values <= 0])
            seen = (_regions_seen(pts, dps) if r.design_points is None
                    else len({int(np.argmin(((dps - c) ** 2).sum(axis=1))) for c in pts}))
            ak.append((r.pof, r.cov, r.n_calls, seen))
            trusted.append(r.trusted)
        if ak:
            t_ak = (time.perf_counter() - tic) / args.seeds
            print(_row(name, ref, t, dps.shape[0], "AK", ak)
                  + f"  trusted {sum(trusted)}/{len(trusted)}, {t_ak:.0f} s/run", flush=True)
        if "lines" in methods:
            li, tr = [], []
            for s in range(args.seeds):
                p, c, n, dp_found, ok = lines(g, n_dim, t, 300 + s, args.restarts,
                                              args.deflate)
                li.append((p, c, n, len({int(np.argmin(((dps - x) ** 2).sum(axis=1)))
                                         for x in dp_found})))
                tr.append(ok)
            print(_row(name, ref, t, dps.shape[0], "lines", li)
                  + f"  trusted {sum(tr)}/{len(tr)}", flush=True)
        if ot_version is None:
            continue
        if "ss" in methods:
            ss = []
            for s in range(args.seeds):
                p, c, n, last = subset(g, n_dim, args.subset_n, 100 + s)
                ss.append((p, c, n, _regions_seen(last, dps)))
            print(_row(name, ref, t, dps.shape[0], "SS", ss), flush=True)
        if "form-is" in methods:
            fi = []
            for s in range(args.seeds):
                p, c, n, fail = form_is(g, n_dim, t, 200 + s)
                fi.append((p, c, n, _regions_seen(fail, dps)))
            print(_row(name, ref, t, dps.shape[0], "FORM+IS", fi), flush=True)
    print("calls: limit-state evaluations (mean over seeds); calls@cov: scaled to the target "
          "c.o.v. (SS, FORM+IS); cov: mean reported c.o.v.; rmse: observed relative RMS "
          "error vs the reference; ratio: mean estimate / reference; regions: failure "
          "regions seen / present (worst seed); trusted: AK results without a flag")


if __name__ == "__main__":
    main()
