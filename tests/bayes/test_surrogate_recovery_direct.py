"""Recovery of a known aircraft from a flight test measured on the DIRECT flutter chain,
with the shipped tail-gen 2 surrogate inside the PyMC fleet model (issue #11).

Unlike ``test_surrogate_model.py`` (data simulated through a toy surrogate), the data
here come from the direct solver (:class:`~flutterrisk.virtual_tests.deck_evaluator.TailEvaluator`
on ``models/tail/tail2.bdf``, ``damage="none", seed=0, n_freq=10``), and the model is
the shipped default surrogate ``surrogates/tail2`` (min of a torsion-rudder hump
expert and a bending-torsion hurdle expert, both on Bayesian linear bases over the 157
standard-normal run features).

The known aircraft: ``u_true = u0 + (a - u0 . d_tr) d_tr`` with ``u0`` a standard-normal
draw (``default_rng(2026)``) and ``d_tr`` the unit direction of the torsion-rudder
expert's linear latent in the standard-normal features (``coef_ / x_scale_``,
normalised; the feature prior is ``N(0, I)``, so ``u . d_tr`` is ``N(0, 1)`` a priori),
``a = -1.3``: the projection is moved 1.3 prior SDs towards a lower torsion-rudder
speed. The direct chain gives (measured 2026-12-23 on this tree, reproduced by the
test): ``V_true = 348.0008`` m/s EAS (``1.879 V_D``, ``V_D = 185.2``), critical mechanism
``torsion_rudder`` (bending-torsion at 378.00); the nominal design (``u = 0``) flutters
at ``V_DFS = 360.93`` m/s EAS, which is the model's ``v_ref``. (The surrogate predicts
346.88 +- 2.22 m/s for the same aircraft: its error, 0.5 predictive SD, is part of
what the test checks.)

Synthetic measurements, METHOD.md sec. 5 conventions (``FlightTest`` values in units of
``V_DFS``): the measured (extrapolated) flutter speed ``X_m = Y V_true / v_ref
(1 + 0.01 eps)``, ``eps`` from ``default_rng(7)``, relative error 1 % (the
``FleetData.measurement_error`` default); the data come from the deck itself, so the
fleet's systemic ratio is ``Y = 1``, given to the model as a fleet record ``1.0 +- 0.005``
(the prior of ``Y`` is METHOD.md's N(0.9, 0.09), fixed).

Tolerances (from the stated errors): the speed is measured to
``sqrt(0.01^2 + 0.005^2) = 1.1 %`` = 3.9 m/s, against a prior predictive SD of about
12 m/s. The hump latent is ``w = -(V_p - V)^2`` (``V_p = 400.94``) with slope
``|c| = 1159.9`` per unit of ``u . d_tr`` and residual SD 227: at ``V = 348``,
``dw/dV = 2 (V_p - V) = 106``, so the measurement pins ``u . d_tr`` to about
``sqrt(227^2 + (106 * 3.9)^2) / 1159.9 = 0.41`` (prior SD 1). The bending-torsion
hurdle direction (``d_bt . d_tr = -0.02``) is not informed (its speed, 378 +- 4.6
m/s a priori, is far above the measured one) and must keep its N(0, 1) prior.

The linear experts' predictive variance (``noise + |t Sigma_f|^2``, parameter part ~11 %
of the noise) reads every feature, so the exact reduction keeps all 157 reduced
features of the tested aircraft as free variables (plus ``v_std`` and ``y``).

Measured (2026-12-23, 2-core machine at load ~4, ``OPENBLAS_NUM_THREADS=1``; the whole
test 66 s, NUTS 45 s of it, tree depth 4; results identical over two runs): ``eps =
0.0012`` (``X_m v_ref = 348.005``); max r_hat 1.025 (``features_reduced``), min bulk
ESS 1083, min tail ESS 356, 0 divergences; flutter speed 349.46 +- 3.62, 95 %
[342.16, 356.31] m/s against the prior predictive 95 % [340.87, 382.97] (0.3 % of the
prior aircraft without a crossing); ``u . d_tr`` -1.035 +- 0.347, 95 % [-1.740, -0.360]
(true -1.300; the posterior leans to the prior mean because the surrogate predicts
1.1 m/s below the direct chain at ``u_true``); ``u . d_bt`` 0.018 +- 0.993 (true
-0.012); ``p_mechanism`` torsion_rudder 1.0000.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from flutterrisk.bayes.data import FleetData, FleetRecord, FlightTest
from flutterrisk.bayes.model import HierarchicalPriors
from flutterrisk.bayes.surrogate_model import (
    FeaturePrior,
    build_surrogate_fleet_model,
    sample_surrogate_fleet_model,
)

pytestmark = [pytest.mark.slow,
              pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                                         "ignore::RuntimeWarning")]

ROOT = Path(__file__).resolve().parents[2]
V_D = 185.2  # m/s EAS, the deck's dive speed
#: direct chain, measured 2026-12-23 (see the module docstring)
V_TRUE_REF = 348.0008
V_DFS_REF = 360.9262
SHIFT = -1.3


def _direction(expert) -> np.ndarray:
    b = expert.expert_
    c = np.asarray(b.coef_, dtype=float) / np.asarray(b.x_scale_, dtype=float)
    return c / np.linalg.norm(c)


@pytest.mark.pymc
def test_recovery_from_direct_solver_measurement() -> None:
    """One fleet, one tested aircraft measured on the direct chain; NUTS, 2 chains x
    500 tune / 500 draws (seed 1), from the default start. Checked: no divergences,
    r_hat <= 1.05, bulk ESS >= 100; the latent flutter speed's 95 % interval covers
    ``V_true`` and is less than half as wide as the prior predictive one; the projection
    of ``features`` on ``d_tr`` has a 95 % interval that covers ``u_true . d_tr = -1.3``
    and excludes the prior mean 0, with posterior SD < 0.6 (expected ~0.4); the
    projection on the bending-torsion direction keeps its prior (mean within 0.3 of
    0, SD in [0.8, 1.2]); ``p_mechanism`` puts > 0.95 on torsion_rudder."""
    from flutterrisk.surrogates.artifact import load_surrogate
    from flutterrisk.virtual_tests.deck_evaluator import TailEvaluator

    art = load_surrogate(ROOT / "surrogates" / "tail2")
    sur = art.model
    classes = [str(c) for c in sur.classes_]
    tr, bt = classes.index("torsion_rudder"), classes.index("bending_torsion")
    d_tr, d_bt = _direction(sur.experts_[tr]), _direction(sur.experts_[bt])
    n = d_tr.size
    assert n == 157

    # 1. the known aircraft on the direct chain
    ev = TailEvaluator(ROOT / "models" / "tail" / "tail2.bdf", damage="none", seed=0,
                       n_freq=10)
    u0 = np.random.default_rng(2026).standard_normal(n)
    u_true = u0 + (SHIFT - u0 @ d_tr) * d_tr
    res = ev.evaluate_features(u_true)
    v_true = float(res.flutter_speed)
    v_ref = float(ev.evaluate_features(np.zeros(n)).flutter_speed)  # V_DFS
    print(f"direct: V_true = {v_true:.4f} m/s EAS ({v_true / V_D:.4f} V_D), "
          f"{res.mechanism_class}, per class {res.class_flutter_speed}; V_DFS = {v_ref:.4f}")
    assert res.mechanism_class == "torsion_rudder"
    assert v_true == pytest.approx(V_TRUE_REF, abs=0.01)
    assert v_ref == pytest.approx(V_DFS_REF, abs=0.01)
    assert 1.85 <= v_true / V_D <= 1.90

    # 2. the synthetic flight test (Y = 1) and the fleet record of Y
    xm = v_true / v_ref * (1 + 0.01 * float(np.random.default_rng(7).standard_normal()))
    data = FleetData(1, 1, [FlightTest(0, 0, xm)], [FleetRecord(0, 1.0, 0.005)])

    # 3. the model and NUTS
    model = build_surrogate_fleet_model(
        sur, data, feature_prior=FeaturePrior(np.zeros(n), np.ones(n)),
        feature_names=art.card["feature_names"], v_ref=v_ref,
        priors=HierarchicalPriors(learn=False))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        post = sample_surrogate_fleet_model(model, draws=500, tune=500, chains=2, cores=1,
                                            seed=1)
    print(post.report())
    d = post.diagnostics
    assert d.step_methods == ["NUTS"]
    assert d.divergences == 0, d
    assert d.max_rhat <= 1.05, d
    assert d.min_ess_bulk >= 100, d

    # 4. recovery
    p = post.idata.posterior
    v = np.asarray(p["flutter_speed"].values).reshape(-1)
    rng = np.random.default_rng(0)
    prior_v = sur.predictive_distribution(rng.standard_normal((4000, n))).sample(4000, rng)
    prior_v = np.where(np.isnan(prior_v), np.inf, prior_v)  # NaN: no crossing at all
    p_lo, p_hi = np.quantile(prior_v, [0.025, 0.975])
    v_lo, v_hi = np.quantile(v, [0.025, 0.975])
    print(f"flutter_speed: mean {v.mean():.2f} sd {v.std(ddof=1):.2f} 95 % "
          f"[{v_lo:.2f}, {v_hi:.2f}]; prior predictive 95 % [{p_lo:.2f}, {p_hi:.2f}], "
          f"{np.mean(~np.isfinite(prior_v)):.4f} without flutter")
    assert v_lo <= v_true <= v_hi
    assert v_hi - v_lo < 0.5 * (p_hi - p_lo)

    feats = np.asarray(p["features"].values).reshape(-1, n)
    proj = feats @ d_tr
    lo, hi = np.quantile(proj, [0.025, 0.975])
    print(f"u.d_tr: mean {proj.mean():.3f} sd {proj.std(ddof=1):.3f} 95 % [{lo:.3f}, "
          f"{hi:.3f}] (true {u_true @ d_tr:.3f})")
    assert lo <= u_true @ d_tr <= hi
    assert hi < 0.0  # moved off the prior mean
    assert proj.std(ddof=1) < 0.6
    pb = feats @ d_bt
    print(f"u.d_bt: mean {pb.mean():.3f} sd {pb.std(ddof=1):.3f} (true {u_true @ d_bt:.3f})")
    assert abs(pb.mean()) < 0.3 and 0.8 <= pb.std(ddof=1) <= 1.2

    pm_tr = float(p["p_mechanism"].sel(mechanism="torsion_rudder").mean())
    print(f"p_mechanism torsion_rudder {pm_tr:.4f}")
    assert pm_tr > 0.95
