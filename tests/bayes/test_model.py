"""PyMC hierarchical fleet model: likelihood, fixed names, pm.Data updates, diagnostics
(free and derived), grid agreement, redesign history, default-start convergence, NetCDF.

Sampler: PyMC NUTS from ``pm.sample``'s default start (jitter+adapt_diag, no initvals).
Default tests use small one-fleet models; the 100-fleet run is benchmarks/bench_bayes.py
and the several-seed checks on the shipped cases are marked slow.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import special, stats

from flutterrisk.bayes.data import (
    FleetData,
    FleetRecord,
    FlightTest,
    Redesign,
    simulate_fleet_data,
)
from flutterrisk.bayes.diagnostics import DEFAULT_VARS
from flutterrisk.bayes.grid import grid_posterior
from flutterrisk.bayes.model import (
    POF_VARS,
    SAMPLER,
    HierarchicalPriors,
    build_fleet_model,
    centre_measured,
    lognormal_params,
    sample_fleet_model,
    update_fleet_data,
)
from flutterrisk.bayes.pof_expr import log_fleet_pof_np
from flutterrisk.errors import InputError
from flutterrisk.reliability.airspeed import FLAPS_RETRACTED

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning", "ignore::FutureWarning",
                                        "ignore::RuntimeWarning")

# The README's PyMC-vs-grid data: measured 1.02 and 0.98, and "no flutter up to 0.97 V_DFS"
# (1.12 V_D, above the envelope V_D: an extrapolation, so marked as one).
SMALL = FleetData(
    1, 3,
    [FlightTest(0, 0, 1.02), FlightTest(0, 1, 0.98),
     FlightTest(0, 2, 0.97, censored=True, extrapolated=True)],
)


@pytest.fixture(scope="module")
def fixed_posterior():
    model = build_fleet_model(SMALL, HierarchicalPriors(learn=False))
    return sample_fleet_model(model, draws=1000, tune=700, chains=2, cores=1, seed=3)


def _truncnorm_logpdf(v, mu, sd):
    mu, sd = np.asarray(mu, float), np.asarray(sd, float)
    return stats.truncnorm.logpdf(v, -mu / sd, np.inf, loc=mu, scale=sd)


def _raw_point(data: FleetData, y: np.ndarray, x: np.ndarray, cov: float,
               centre: bool = True) -> dict:
    """The model's free coordinates (``y_raw``, ``x_raw``) of the ratios ``y``, ``x``
    (inverse of the maps in flutterrisk.bayes.model, default priors: ln Y = ln 0.9 +
    0.05 y_raw; measured aircraft ln X = ln(v / F) + e x_raw when ``centre``; others
    non-centred)."""
    arr = data.arrays()
    cen = np.zeros(x.shape, bool)
    if centre:
        cen[arr["meas_fleet"], arr["meas_aircraft"]] = True
    anchor = np.zeros(x.shape)
    anchor[arr["meas_fleet"], arr["meas_aircraft"]] = np.log(arr["meas_value"]
                                                             / arr["meas_factor"])
    a = 1 / cov
    zp = (x / y[:, None] - 1) / cov + a
    raw = np.where(cen, (np.log(x) - anchor) / data.measurement_error,
                   np.log(np.expm1(zp)) - a)
    return {"y_raw": (np.log(y) - math.log(0.9)) / 0.05, "x_raw": raw}, cen, raw


def test_measured_aircraft_centred_only_when_the_test_is_the_sharper() -> None:
    # centred on the test when e < COV_X (METHOD.md: 1 % against 4-6 %), else non-centred
    # (0012_flutter.bdf's job: COV_X 0.13 % from its virtual tests)
    assert centre_measured(0.04, 0.01) and centre_measured(0.06, 0.01)
    assert not centre_measured(0.0013, 0.01) and not centre_measured(0.01, 0.01)
    data = FleetData(1, 2, [FlightTest(0, 0, 1.12)])
    assert build_fleet_model(data, HierarchicalPriors(learn=False))._flutterrisk_centred
    assert not build_fleet_model(data, HierarchicalPriors(
        learn=False, cov_x=0.0013))._flutterrisk_centred


@pytest.mark.parametrize("cov", [0.04, 0.005])
def test_log_likelihood_by_hand(cov: float) -> None:
    # logp of the model at a point of its free coordinates = the terms written out with
    # scipy.stats: truncated-Normal priors of Y and X, a measured test on design 1 (factor
    # 1.05), a censored test and a record, plus the Jacobian of each coordinate map
    # (COV_X 0.005 < e: the measured aircraft non-centred too, the same density).
    data = FleetData(2, 2, [FlightTest(0, 0, 1.01, design=1),
                            FlightTest(1, 1, 0.85, censored=True)],
                     [FleetRecord(1, 0.93, 0.02)], redesigns=[Redesign(0, 1, 1.05)])
    pr = HierarchicalPriors(learn=False, y_mean=0.9, y_std=0.09, cov_x=cov)
    model = build_fleet_model(data, pr)
    y = np.array([0.95, 0.88])
    x = np.array([[0.97, 0.9], [0.86, 0.91]]) if cov > 0.01 else \
        y[:, None] * np.array([[1.004, 0.997], [1.002, 1.006]])
    point, cen, raw = _raw_point(data, y, x, cov, centre=cov > 0.01)
    logp = model.compile_logp()(point)
    ref = _truncnorm_logpdf(y, 0.9, 0.09).sum()
    ref += _truncnorm_logpdf(x, y[:, None], cov * y[:, None]).sum()
    ref += stats.norm(1.05 * x[0, 0], 0.01 * 1.05 * x[0, 0]).logpdf(1.01)
    ref += stats.norm(x[1, 1], 0.01 * x[1, 1]).logsf(0.85)  # censored: P(X_m > V)
    ref += stats.norm(y[1], 0.02).logpdf(0.93)
    # Jacobians: dY/dy_raw = 0.05 Y; measured aircraft dX/dx_raw = e X, others
    # Y COV sigmoid(x_raw + 1 / COV)
    ref += np.log(0.05 * y).sum()
    ref += np.where(cen, np.log(0.01 * x),
                    np.log(y[:, None] * cov) + special.log_expit(raw + 1 / cov)).sum()
    assert cen.tolist() == [[cov > 0.01, False], [False, False]]
    assert logp == pytest.approx(ref, rel=1e-9)


def _reference_model(data: FleetData, pr: HierarchicalPriors):
    """The model written with PyMC's own distributions (LogNormal hyperpriors,
    TruncatedNormal Y and X, log transforms): what build_fleet_model must equal."""
    import pymc as pm

    v = data.arrays()
    e = data.measurement_error
    with pm.Model() as m:
        mu = pm.LogNormal("mu_y", *lognormal_params(pr.y_mean, pr.mu_sd))
        sg = pm.LogNormal("sigma_y", math.log(pr.y_std), pr.log_sd)
        cv = pm.LogNormal("cov_x", math.log(pr.cov_x), pr.log_sd)
        y = pm.TruncatedNormal("y", mu, sg, lower=0.0, shape=data.n_fleets)
        x = pm.TruncatedNormal("x", y[:, None], cv * y[:, None], lower=0.0,
                               shape=(data.n_fleets, data.n_aircraft))
        xo = x[v["meas_fleet"], v["meas_aircraft"]] * v["meas_factor"]
        pm.Normal("measured", mu=xo, sigma=e * xo, observed=v["meas_value"])
        xc = x[v["cens_fleet"], v["cens_aircraft"]] * v["cens_factor"]
        pm.Censored("no_flutter_up_to", pm.Normal.dist(mu=xc, sigma=e * xc), lower=None,
                    upper=v["cens_value"], observed=v["cens_value"])
        pm.Normal("fleet_record", mu=y[v["rec_fleet"]], sigma=v["rec_sd"],
                  observed=v["rec_value"])
    return m


def test_standardised_coordinates_are_exactly_the_reference_model() -> None:
    # issue 12 reparameterisation: at random points, logp in the sampler's coordinates =
    # the PyMC-distribution model's logp (in its log coordinates) + ln |d old / d new|,
    # to rounding: the same posterior of every variable.
    data, _ = simulate_fleet_data(6, 3, rng=3)
    data = FleetData(6, 3, [*data.tests, FlightTest(2, 1, 0.99, design=1)], data.records,
                     redesigns=[Redesign(2, 1, 1.04)])
    pr = HierarchicalPriors()
    new = build_fleet_model(data, pr).compile_logp()
    old = _reference_model(data, pr).compile_logp()
    m_mu, s_mu = lognormal_params(pr.y_mean, pr.mu_sd)
    rng = np.random.default_rng(0)
    for _ in range(5):
        r = rng.standard_normal(3)
        cov = math.exp(math.log(pr.cov_x) + pr.log_sd * r[2])
        y = 0.9 * np.exp(0.05 * rng.standard_normal(6))
        x = y[:, None] * (1 + cov * rng.standard_normal((6, 3)))
        point, cen, raw = _raw_point(data, y, x, cov)
        got = new({**point, "mu_y_raw": r[0], "sigma_y_raw": r[1], "cov_x_raw": r[2]})
        ref = old({"mu_y_log__": m_mu + s_mu * r[0],
                   "sigma_y_log__": math.log(pr.y_std) + pr.log_sd * r[1],
                   "cov_x_log__": math.log(cov), "y_interval__": np.log(y),
                   "x_interval__": np.log(x)})
        # d ln(hyper)/dr = s; d ln Y/dy_raw = 0.05; measured d ln X/dx_raw = e; others
        # d ln X/dx_raw = sigmoid(x_raw + 1/COV) / softplus(x_raw + 1/COV)
        a = 1 / cov
        jac = (math.log(s_mu) + 2 * math.log(pr.log_sd) + 6 * math.log(0.05)
               + np.where(cen, math.log(0.01),
                          special.log_expit(raw + a) - np.log(np.logaddexp(0, raw + a))).sum())
        assert cen.sum() > 0 and (~cen).sum() > 0
        assert got == pytest.approx(ref + jac, rel=1e-12, abs=1e-9)


def test_pof_draws_equal_pof_expr() -> None:
    # the numba twin (computed after sampling) = pof_expr's NumPy form, from POF ~ 1 to
    # far below 1e-12, both Gumbel cases
    from flutterrisk.bayes.model import fleet_pof_draws
    from flutterrisk.reliability.airspeed import FLAPS_EXTENDED

    rng = np.random.default_rng(1)
    y = np.concatenate([np.linspace(0.3, 2.5, 300), 0.9 + 0.1 * rng.standard_normal(300)])
    y = y.reshape(6, 100)
    cov = np.abs(0.04 + 0.02 * rng.standard_normal(6))
    for g in (FLAPS_RETRACTED, FLAPS_EXTENDED):
        ref = np.exp(log_fleet_pof_np(y, cov[:, None], g, 1.15))
        got = fleet_pof_draws(y, cov, g, 1.15)
        assert ref.min() < 1e-20 and ref.max() > 0.5
        np.testing.assert_allclose(got, ref, rtol=1e-12)


def test_learned_hyperprior_of_mu_y_keeps_mean_and_sd() -> None:
    m, s = lognormal_params(0.9, 0.03)
    d = stats.lognorm(s, scale=math.exp(m))
    assert d.mean() == pytest.approx(0.9, rel=1e-12)
    assert d.std() == pytest.approx(0.03, rel=1e-12)


def test_names_do_not_depend_on_the_data() -> None:
    a, _ = simulate_fleet_data(3, 4, rng=0)
    b = FleetData(3, 4)  # no observations at all
    c = FleetData(3, 4, [FlightTest(0, 0, 1.01)], [FleetRecord(1, 0.9, 0.02)])
    sets = []
    for data in (a, b, c):
        model = build_fleet_model(data)
        sets.append(({v.name for v in model.free_RVs}, set(model.named_vars)))
        dims = model.named_vars_to_dims
        assert dims["y"] == ("fleet",) and dims["x"] == ("fleet", "aircraft")
        assert all(dims[k] == ("fleet",) for k in ("y_certified", *POF_VARS))
    assert sets[0] == sets[1] == sets[2]
    assert sets[0][0] == {"mu_y_raw", "sigma_y_raw", "cov_x_raw", "y_raw", "x_raw"}
    assert {"mu_y", "sigma_y", "cov_x"} <= sets[0][1]


def test_new_flight_test_updates_without_rebuilding() -> None:
    old = FleetData(2, 2, [FlightTest(0, 0, 1.01)])
    new = FleetData(2, 2, [FlightTest(0, 0, 1.01), FlightTest(1, 1, 0.99),
                           FlightTest(1, 0, 0.86, censored=True)],
                    [FleetRecord(0, 0.95, 0.03)], redesigns=[Redesign(1, 1, 1.02)])
    pr = HierarchicalPriors(learn=False)
    model = build_fleet_model(old, pr)
    point = {"y_raw": np.array([1.5, 0.7]), "x_raw": np.array([[0.3, -0.4], [1.1, 0.2]])}
    before = model.compile_logp()(point)
    update_fleet_data(model, new)
    assert model.compile_logp()(point) == pytest.approx(
        build_fleet_model(new, pr).compile_logp()(point), rel=1e-12)
    assert model.compile_logp()(point) != pytest.approx(before)
    with pytest.raises(InputError, match="fleets x"):
        update_fleet_data(model, FleetData(3, 2))


@pytest.mark.pymc
def test_diagnostics_met_on_free_and_derived(fixed_posterior) -> None:
    d = fixed_posterior.diagnostics
    assert d.passed, d
    assert d.max_rhat <= 1.01
    assert d.min_ess_bulk >= 400 and d.min_ess_tail >= 400
    assert d.divergences == 0
    assert set(POF_VARS) <= set(d.var_names) <= set(DEFAULT_VARS)
    for k in POF_VARS:
        assert d.pof[k]["max_rhat"] <= 1.01 and d.pof[k]["min_ess_bulk"] >= 400
    assert fixed_posterior.sampler == SAMPLER


@pytest.mark.pymc
def test_posterior_matches_brute_force_grid(fixed_posterior) -> None:
    g = grid_posterior(SMALL, y_mean=0.9, y_std=0.09, cov_x=0.04)
    s = fixed_posterior.fleet_summary(0)
    ess = fixed_posterior.diagnostics.min_ess_bulk
    # Monte Carlo standard errors from the effective sample size (4 sigma)
    assert abs(s.y["mean"] - g.mean) < 4 * g.sd / math.sqrt(ess)
    assert abs(s.y["sd"] / g.sd - 1) < 4 / math.sqrt(2 * ess)
    for case in ("flaps_retracted", "flaps_extended"):
        p = getattr(s, f"pof_{case}")
        assert abs(p["mean"] - g.pof[case]["mean"]) < 4 * p["sd"] / math.sqrt(ess)
        # ArviZ's MCSE of the posterior mean: of the order sd / sqrt(ESS)
        assert 0 < p["mcse"] < 2 * p["sd"] / math.sqrt(p["ess"])


@pytest.mark.pymc
def test_pof_deterministic_is_e10_average(fixed_posterior) -> None:
    post = fixed_posterior.idata.posterior
    y = post["y"].values.ravel()
    got = post["pof_flaps_retracted"].values.ravel()
    np.testing.assert_allclose(got, np.exp(log_fleet_pof_np(y, 0.04, FLAPS_RETRACTED, 1.15)),
                               rtol=1e-9)


@pytest.mark.pymc
def test_stored_pof_is_the_model_deterministic(fixed_posterior) -> None:
    # the POFs added after sampling = the model's PyTensor deterministic at those draws
    post = fixed_posterior.idata.posterior
    model = build_fleet_model(SMALL, HierarchicalPriors(learn=False))
    fn = model.compile_fn(inputs=model.free_RVs, outs=model["pof_flaps_extended"],
                          on_unused_input="ignore")
    for c, dr in [(0, 0), (1, 500), (0, 999)]:
        point = {k: post[k].values[c, dr] for k in ("y_raw", "x_raw")}
        np.testing.assert_allclose(post["pof_flaps_extended"].values[c, dr], fn(point),
                                   rtol=1e-12)


@pytest.mark.pymc
def test_netcdf_round_trip(fixed_posterior, tmp_path) -> None:
    # the NetCDF file keeps the draws, the observations and the sampler statistics: the
    # diagnostics recomputed from the file equal those of the run (either ArviZ)
    import arviz as az

    from flutterrisk.bayes.compat import group_names
    from flutterrisk.bayes.diagnostics import diagnose

    path = fixed_posterior.to_netcdf(tmp_path / "fleet.nc")
    back = az.from_netcdf(str(path), engine="h5netcdf")
    np.testing.assert_array_equal(back.posterior["y"].values,
                                  fixed_posterior.idata.posterior["y"].values)
    assert {"posterior", "sample_stats", "observed_data"} <= group_names(back)
    assert diagnose(back) == fixed_posterior.diagnostics


def test_grid_redesign_is_a_rescaled_test() -> None:
    # N(v | F x, (e F x)^2) = N(v / F | x, (e x)^2) / F: a test on design 1 (factor F)
    # measuring v informs Y exactly like a design-0 test measuring v / F; the POF is
    # that of the certified design F Y.
    f = 1 / 0.97
    red = FleetData(1, 2, [FlightTest(0, 0, 0.97), FlightTest(0, 1, 1.02, design=1)],
                    redesigns=[Redesign(0, 1, f)])
    same = FleetData(1, 2, [FlightTest(0, 0, 0.97), FlightTest(0, 1, 1.02 / f)])
    g1, g0 = grid_posterior(red), grid_posterior(same)
    assert g1.mean == pytest.approx(g0.mean, rel=1e-12)
    assert g1.factor == pytest.approx(f)
    ys = g0.y[g0.density > 1e-18 * g0.density.max()]
    ws = g0.density[g0.density > 1e-18 * g0.density.max()]
    p = np.exp(log_fleet_pof_np(ys * f, 0.04, FLAPS_RETRACTED, 1.15))
    assert g1.pof["flaps_retracted"]["mean"] == pytest.approx(
        np.sum(ws * p) / np.sum(ws), rel=1e-9)


@pytest.mark.pymc
def test_pymc_redesign_matches_grid() -> None:
    data = FleetData(1, 2, [FlightTest(0, 0, 0.97), FlightTest(0, 1, 1.02, design=1)],
                     redesigns=[Redesign(0, 1, 1 / 0.97)])
    post = sample_fleet_model(build_fleet_model(data, HierarchicalPriors(learn=False)),
                              draws=1000, tune=700, chains=2, seed=5)
    assert post.diagnostics.passed, post.diagnostics
    g = grid_posterior(data)
    s = post.fleet_summary(0)
    ess = post.diagnostics.min_ess_bulk
    assert abs(s.y["mean"] - g.mean) < 4 * g.sd / math.sqrt(ess)
    assert s.y_certified["mean"] == pytest.approx(s.y["mean"] / 0.97, rel=1e-12)
    p = s.pof_flaps_extended
    assert abs(p["mean"] - g.pof["flaps_extended"]["mean"]) < 4 * p["sd"] / math.sqrt(ess)


@pytest.mark.pymc
@pytest.mark.slow
def test_learned_hyperparameters_recover_truth() -> None:
    data, truth = simulate_fleet_data(8, 3, rng=4, record_fraction=0.75)
    post = sample_fleet_model(build_fleet_model(data), draws=1000, tune=1000, seed=2)
    assert post.diagnostics.passed, post.diagnostics
    h = post.hyperparameters()
    assert abs(h["mu_y"]["mean"] - 0.9) < 3 * h["mu_y"]["sd"] + 0.01
    y_post = post.idata.posterior["y"].mean(("chain", "draw")).values
    y_sd = post.idata.posterior["y"].std(("chain", "draw")).values
    assert np.all(np.abs(y_post - truth["y"]) < 4 * y_sd)


@pytest.mark.pymc
@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_benchmark_data_converges_from_default_start(seed: int) -> None:
    # issue 12: the 100-fleet benchmark data fell into a degenerate region from
    # pm.sample's default start (r_hat 2-4, hundreds of divergences); 40 fleets here.
    data, _ = simulate_fleet_data(40, 3, rng=2026)
    post = sample_fleet_model(build_fleet_model(data), draws=1000, tune=1000, chains=4,
                              cores=2, seed=seed)
    d = post.diagnostics
    assert d.max_rhat <= 1.01 and d.divergences == 0, d
    assert 0.03 < float(post.idata.posterior["cov_x"].max()) < 0.1  # stays near its prior


@pytest.mark.pymc
@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: FleetData(1, 2, [FlightTest(0, 0, 1.8, censored=True)]),
         r"tests\[0\]: censored test .* above the tested speed range"),
        (lambda: FleetData(1, 2, [FlightTest(0, 0, 1.8)]), "above the tested speed range"),
        (lambda: FleetData(1, 2, [FlightTest(0, 0, 0.95, censored=True)]),
         r"tests\[0\]: censored test .* above the flight envelope .* extrapolated"),
        (lambda: FleetData(1, 2, [FlightTest(0, 5, 1.0)]), r"tests\[0\].aircraft=5"),
        (lambda: FleetData(1, 2, [FlightTest(2, 0, 1.0)]), r"tests\[0\].fleet=2"),
        (lambda: FleetData(1, 2, [FlightTest(0, 0, 1.0, design=1)]),
         r"tests\[0\].design=1: fleet 0 has designs 0..0 only"),
        (lambda: FleetData(1, 2, redesigns=[Redesign(0, 1, 0.0)]),
         r"redesigns\[0\].factor=0.0: a redesign factor must be > 0"),
        (lambda: FleetData(1, 2, redesigns=[Redesign(0, 1, -1.1)]), r"redesigns\[0\].factor"),
        (lambda: FleetData(1, 2, redesigns=[Redesign(0, 2, 1.1)]), "numbered 2, expected 1"),
        (lambda: FleetData(1, 2, redesigns=[Redesign(3, 1, 1.1)]), r"redesigns\[0\].fleet=3"),
        (lambda: FleetData(0, 2), "n_fleets"),
        (lambda: FleetData(1, 0), "n_aircraft"),
        (lambda: FleetData(1, 1, measurement_error=-0.01), "measurement_error"),
        (lambda: FleetData(1, 1, records=[FleetRecord(0, 0.9, 0.0)]), r"records\[0\].sd"),
        (lambda: HierarchicalPriors(cov_x=-0.04), "cov_x"),
        (lambda: HierarchicalPriors(y_std=0.0), "y_std"),
        (lambda: sample_fleet_model(build_fleet_model(FleetData(1, 1)), draws=0), "draws"),
        (lambda: sample_fleet_model(build_fleet_model(FleetData(1, 1)), sampler="x"),
         "sampler"),
        (lambda: sample_fleet_model(build_fleet_model(FleetData(1, 1)), backend="jax"),
         "backend"),
        (lambda: build_fleet_model([]), "FleetData"),
    ],
)
def test_bad_input(make, match: str) -> None:
    with pytest.raises(InputError, match=match):
        make()
