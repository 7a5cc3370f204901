"""BallisticEstimator3D: exact without noise, unbiased with noise and with a consistent
covariance (the normalised estimation error squared is chi-square with 6 degrees of freedom),
outliers and dropouts survived through the innovation gate and the robust start, the valid rule
(no NaN ever, none as valid), determinism in a diagram, and bad arguments refused."""
import functools
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.catching.ballistic3d import flight_state, pack_measurement, propagate_covariance, unpack_estimate
from systems.catching.estimator3d import BallisticEstimator3D, chi2_cdf_3, chi2_quantile_3
from systems.catching.stereo import StereoBallCamera, StereoParams, project, stereo_sample, triangulate
from systems.common.simulation import make_simulator
from tests.test_stereo import T_CATCH, X0, flight_source

CHI2_6_MEAN, CHI2_6_VAR = 6.0, 12.0


def fresh_state(est):
    return est.CreateDefaultContext().get_discrete_state_vector().CopyToVector()


def truth_at(t, x0=X0):
    return flight_state(x0, 0.0, t)


def camera_covariance(params, p):
    """The camera's first-order covariance of a ball at p (exact pixels)."""
    return triangulate(params, project(params, p)[0])[1]


def synthetic_fit(est, x0, times, seed, params=StereoParams()):
    """The estimator's state after Gaussian measurements y_k ~ N(p(t_k), R_k) with R_k the
    camera's covariance at p(t_k): the estimator in isolation from the triangulation."""
    rng = np.random.default_rng([seed, 99])
    x = fresh_state(est)
    for t, p, R, L in _truth_and_covariances(tuple(x0), tuple(times), params):
        x = est.add_measurement(x, t, p + L @ rng.normal(size=3), R)
    return x


@functools.cache
def _truth_and_covariances(x0, times, params):
    out = []
    for t in times:
        p = truth_at(t, np.array(x0))[:3]
        R = camera_covariance(params, p)
        out.append((t, p, R, np.linalg.cholesky(R)))
    return out


def camera_fit(est, params, seed, times, x0=X0):
    """The estimator's state after the stereo camera's images of the flight at ``times`` (the
    pure functions of the system: ``stereo_sample`` per image, ``add_measurement``) and the
    number of delivered detections that lie more than 0.1 m from the ball (spurious objects)."""
    x = fresh_state(est)
    spurious = 0
    for t in times:
        p_true = truth_at(t, x0)[:3]
        p, R, valid = stereo_sample(params, seed, int(round(t * params.rate)), p_true)
        if valid:
            spurious += int(np.linalg.norm(p - p_true) > 0.1)
            x = est.add_measurement(x, t, p, R)
    return x, spurious


def error_and_nees(est, x, x0=X0, t=None):
    """(state error, normalised error squared) of the estimate in state ``x``, at its t_ref or
    propagated to ``t``."""
    e = unpack_estimate(est.estimate(x))
    assert e.valid
    P = e.covariance
    if t is not None:
        xt = flight_state(e.x_ref, e.t_ref, t)
        P = propagate_covariance(P, t - e.t_ref)
    else:
        t, xt = e.t_ref, e.x_ref
    err = xt - truth_at(t, x0)
    return err, float(err @ np.linalg.solve(P, err))


# ---- the gate's threshold -----------------------------------------------------------------

def test_the_chi_square_quantile_of_3_degrees_of_freedom():
    assert chi2_quantile_3(0.999) == pytest.approx(16.2662, abs=1e-4)      # tables
    assert chi2_quantile_3(0.95) == pytest.approx(7.8147, abs=1e-4)
    for p in (0.01, 0.5, 0.9, 0.999, 1 - 1e-9):
        assert chi2_cdf_3(chi2_quantile_3(p)) == pytest.approx(p, abs=1e-12)
    # the closed-form distribution function against a numerical integral of the density
    x = np.linspace(0.0, 16.2662, 200001)
    density = np.sqrt(x) * np.exp(-x / 2) / (2 ** 1.5 * math.gamma(1.5))
    assert chi2_cdf_3(16.2662) == pytest.approx(np.trapezoid(density, x), abs=1e-6)
    with pytest.raises(ValueError, match="probability"):
        chi2_quantile_3(1.0)


# ---- exact without noise ------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(5))
def test_three_noise_free_measurements_recover_the_flight_to_round_off(seed):
    rng = np.random.default_rng(seed)
    x0 = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-6, 6, 3)])
    times = np.sort(rng.uniform(0.0, 0.6, 3))
    est = BallisticEstimator3D(min_measurements=3)
    x = fresh_state(est)
    for t in times:
        x = est.add_measurement(x, t, truth_at(t, x0)[:3], 1e-6 * np.eye(3))
    e = unpack_estimate(est.estimate(x))
    assert e.valid and e.t_ref == times[-1]
    np.testing.assert_allclose(e.x_ref, truth_at(times[-1], x0), rtol=0, atol=1e-11 * (1 + np.abs(x0).max()))
    # the whole flight: any time, any state
    np.testing.assert_allclose(flight_state(e.x_ref, e.t_ref, 0.0), x0, atol=1e-10 * (1 + np.abs(x0).max()))


def _diagram(params, seed, est_kwargs=None, t_end=T_CATCH):
    b = DiagramBuilder()
    src = b.AddSystem(flight_source())
    cam = b.AddSystem(StereoBallCamera(params, seed))
    est = b.AddSystem(BallisticEstimator3D(params, **(est_kwargs or {})))
    b.Connect(src.get_output_port(), cam.get_input_port())
    b.Connect(cam.get_output_port(), est.get_input_port())
    log = LogVectorOutput(est.get_output_port(), b, 1e-3)
    sim = make_simulator(b.Build())
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return est, est.GetMyContextFromRoot(sim.get_context()), log.FindLog(sim.get_context())


def test_the_diagram_is_exact_without_noise_and_uses_every_delivered_image_once():
    """Noise-free camera, latency off the camera's grid, 40 % dropouts: the estimate is the flight
    to round-off; the estimator, updating half a period after each delivery, used each delivered
    image exactly once (the count of detections the camera delivered in time)."""
    params = StereoParams(pixel_sigma=0.0, latency=0.0123, dropout=0.4)
    est, ctx, log = _diagram(params, 3)
    e = unpack_estimate(est.get_output_port().Eval(ctx))
    assert e.valid
    np.testing.assert_allclose(e.x_ref, truth_at(e.t_ref), atol=1e-9)
    # images k whose delivery k / 200 + latency came before the last update (T_CATCH - 2.5 ms)
    delivered = [k for k in range(200) if k / 200 + params.latency < T_CATCH - 1e-4
                 and stereo_sample(params, 3, k, truth_at(k / 200)[:3])[2]]
    assert est.measurement_count(ctx) == len(delivered) and est.rejected_count(ctx) == 0
    assert e.t_ref == pytest.approx(delivered[-1] / 200, abs=1e-12)
    # before the fix: valid = 0 with the prior, never NaN
    data = log.data()
    assert np.all(np.isfinite(data))
    assert data[43, 0] == 0.0 and data[43, -1] == 1.0
    np.testing.assert_array_equal(data[:43, data[43] == 0.0], 0.0)


# ---- unbiased and consistent --------------------------------------------------------------

def test_noisy_estimates_are_unbiased_with_the_reported_covariance():
    """400 seeded runs of 25 Gaussian measurements with the camera's depth-dependent covariance:
    the mean error is zero within 4 standard errors (all six components), the sample covariance
    of the errors is the reported one (standard deviations within 15 %: sampling error 3.5 %), and
    the normalised estimation error squared has the chi-square(6) mean 6 (within 4 standard
    errors, sqrt(12 / 400)) and its 95 % quantile 12.59 (coverage 0.95 within 4 standard errors)."""
    est = BallisticEstimator3D()
    times = 0.2 + np.arange(25) / 200.0
    errs, nees = [], []
    for seed in range(400):
        err, n2 = error_and_nees(est, synthetic_fit(est, X0, times, seed))
        errs.append(err)
        nees.append(n2)
    errs, nees = np.array(errs), np.array(nees)
    P = unpack_estimate(est.estimate(synthetic_fit(est, X0, times, 0))).covariance
    se = errs.std(axis=0) / np.sqrt(len(errs))
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * se)
    np.testing.assert_allclose(errs.std(axis=0), np.sqrt(np.diag(P)), rtol=0.15)
    assert nees.mean() == pytest.approx(CHI2_6_MEAN, abs=4 * np.sqrt(CHI2_6_VAR / len(nees)))
    assert np.mean(nees <= 12.5916) == pytest.approx(0.95, abs=4 * np.sqrt(0.95 * 0.05 / len(nees)))


def test_estimates_from_the_stereo_camera_are_unbiased_and_consistent():
    """The whole sensing chain: 150 seeds of the stereo camera's images over the last 0.15 s of
    the flight (depth 1.5-1.9 m; triangulation, depth-dependent covariance): the error at t_ref
    has mean zero within 4 standard errors and a chi-square(6) normalised square (mean 6 within
    4 standard errors)."""
    params = StereoParams()
    est = BallisticEstimator3D(params)
    times = 0.45 + np.arange(30) / 200.0
    errs, nees = [], []
    for seed in range(150):
        err, n2 = error_and_nees(est, camera_fit(est, params, seed, times)[0])
        errs.append(err)
        nees.append(n2)
    errs, nees = np.array(errs), np.array(nees)
    assert np.all(np.abs(errs.mean(axis=0)) < 4 * errs.std(axis=0) / np.sqrt(len(errs)))
    assert nees.mean() == pytest.approx(CHI2_6_MEAN, abs=4 * np.sqrt(CHI2_6_VAR / len(nees)))


# ---- faults -------------------------------------------------------------------------------

def test_outliers_at_5_percent_and_dropouts_at_20_percent_are_survived():
    """30 seeds of the whole flight (0-0.595 s, 120 image pairs) with 20 % dropouts and 5 %
    spurious detections: every run is valid, every spurious detection far from the ball is
    refused (rejected >= spurious, and at most 2 good ones refused besides), the position error
    at the catch (t = 0.6 s) stays within 5 reported standard deviations along the worst axis
    (0.76 mm: 3.8 mm; measured worst 2.8 mm) and the normalised error squared below 27.86 (the
    chi-square(6) 0.9999 quantile) in every run, with mean 6 within 4 standard errors. Without
    the gate (threshold inf) the same images give errors of centimetres and more."""
    params = StereoParams(dropout=0.2, outlier_rate=0.05)
    est = BallisticEstimator3D(params)
    times = np.arange(120) / 200.0
    nees, refused_good = [], []
    for seed in range(30):
        x, spurious = camera_fit(est, params, seed, times)
        err, n2 = error_and_nees(est, x, t=T_CATCH)
        e = unpack_estimate(est.estimate(x))
        P = propagate_covariance(e.covariance, T_CATCH - e.t_ref)[:3, :3]
        assert np.linalg.norm(err[:3]) < 5 * np.sqrt(np.linalg.eigvalsh(P)[-1]), seed
        nees.append(n2)
        rejected = int(round(x[5]))
        assert spurious <= rejected <= spurious + 2, (seed, spurious, rejected)
        refused_good.append(rejected - spurious)
    assert max(nees) < 27.86
    assert np.mean(nees) == pytest.approx(CHI2_6_MEAN, abs=4 * np.sqrt(CHI2_6_VAR / len(nees)))
    ungated = BallisticEstimator3D(params)
    ungated.gate = math.inf
    errors = [np.linalg.norm(error_and_nees(ungated, camera_fit(ungated, params, seed, times)[0], t=T_CATCH)[0][:3])
              for seed in range(5)]
    assert np.median(errors) > 0.05, errors


@pytest.mark.parametrize("bad", [(0,), (0, 1), (1, 3), (0, 2, 5)])
def test_outliers_before_the_first_fix_do_not_poison_it(bad):
    """Spurious positions (a metre off the path, with a small covariance) among the first
    images: the robust start leaves them out, the fix and the final estimate match the fit of
    the good images alone, and exactly the spurious ones are counted as rejected."""
    params = StereoParams()
    est = BallisticEstimator3D(params)
    times = 0.3 + np.arange(20) / 200.0
    rng = np.random.default_rng(1)
    x = fresh_state(est)
    clean = fresh_state(est)
    for k, t in enumerate(times):
        p = truth_at(t)[:3]
        R = camera_covariance(params, p)
        y = rng.multivariate_normal(p, R)
        if k in bad:
            x = est.add_measurement(x, t, p + rng.normal(0.0, 1.0, 3), R)
        else:
            x = est.add_measurement(x, t, y, R)
            clean = est.add_measurement(clean, t, y, R)
    assert int(x[5]) == len(bad) and int(x[4]) == len(times) - len(bad)
    np.testing.assert_allclose(est.estimate(x), est.estimate(clean), rtol=1e-9, atol=1e-12)
    assert error_and_nees(est, x)[1] < 22.46       # the chi-square(6) 0.999 quantile


def test_the_robust_start_tests_each_measurement_against_the_fit_of_the_others():
    """Seven exact images and, last in the buffer, one 7 sigma off along its depth axis: tested
    against the fit of the other seven (leave-one-out: normalised square about 49 / 1.7 = 29 >
    16.27) it is left out; against a fit that includes it, its own weight would pull the residual
    down to about (1 - h)^2 49 / (1 + h) = 12 (leverage h = 0.42 at the end) and keep it."""
    params = StereoParams()
    est = BallisticEstimator3D(params)
    rows = []
    for k in range(8):
        t = 0.3 + 0.005 * k
        p = truth_at(t)[:3]
        R = camera_covariance(params, p)
        if k == 7:
            w, V = np.linalg.eigh(R)
            p = p + 7.0 * np.sqrt(w[-1]) * V[:, -1]
        rows.append(np.concatenate([[t], p, est._covariance(R).ravel()]))
    assert est.consensus(rows) == list(range(7))


def test_no_fix_from_inconsistent_measurements_and_no_nan_ever():
    """Invalid flags, NaN entries, repeated or old stamps and images outside [t_min, t_max] are
    skipped; a buffer of mutually inconsistent positions gives no fix: valid stays 0 with the
    prior (finite) output; consistent ones then give the fix."""
    params = StereoParams()
    prior = (0.1, np.arange(6.0))
    est = BallisticEstimator3D(params, t_min=0.0, t_max=0.5, prior=prior)
    ctx = est.CreateDefaultContext()
    port, inp = est.get_output_port(), est.get_input_port()

    def feed(t, p, valid=True, cov=1e-6 * np.eye(3)):
        inp.FixValue(ctx, pack_measurement(t, p, cov, valid))
        ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().CopyToVector())
        out = port.Eval(ctx)
        assert np.all(np.isfinite(out))
        return unpack_estimate(out)

    e = unpack_estimate(port.Eval(ctx))
    assert not e.valid and e.t_ref == 0.1 and np.array_equal(e.x_ref, prior[1])
    rng = np.random.default_rng(0)
    feed(0.01, truth_at(0.01)[:3], valid=False)
    feed(0.02, [np.nan, 0.0, 1.0])
    feed(-0.01, truth_at(-0.01)[:3])            # before t_min
    feed(0.6, truth_at(0.6)[:3])                # after t_max
    assert est.measurement_count(ctx) == 0 and ctx.get_discrete_state_vector().GetAtIndex(48) == 0
    for k in range(8):                          # eight positions scattered over metres
        e = feed(0.05 + 0.005 * k, rng.uniform(-2, 2, 3))
        assert not e.valid
    feed(0.05, truth_at(0.05)[:3])              # an old stamp: skipped
    assert ctx.get_discrete_state_vector().GetAtIndex(48) == 8
    for k in range(4):                          # the flight: the window slides, four agree
        e = feed(0.1 + 0.005 * k, truth_at(0.1 + 0.005 * k)[:3])
    assert e.valid and est.measurement_count(ctx) == 4
    np.testing.assert_allclose(e.x_ref, truth_at(e.t_ref), atol=1e-9)


def test_the_estimate_is_deterministic_in_a_diagram():
    params = StereoParams(dropout=0.2, outlier_rate=0.05)
    a = _diagram(params, 11, t_end=0.3)[2].data()
    b = _diagram(params, 11, t_end=0.3)[2].data()
    c = _diagram(params, 12, t_end=0.3)[2].data()
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("kwargs, name", [
    (dict(gate_probability=1.0), "gate_probability"), (dict(gate_probability=0.0), "gate_probability"),
    (dict(min_measurements=2), "min_measurements"), (dict(min_measurements=5, init_window=4), "init_window"),
    (dict(position_floor=0.0), "position_floor"), (dict(t_min=1.0, t_max=0.0), "t_min"),
    (dict(g=[0.0, -9.81]), "g"), (dict(prior=(0.0, [1.0, 2.0])), "prior"), (dict(prior=(np.nan, np.zeros(6))), "prior"),
])
def test_bad_arguments_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=name):
        BallisticEstimator3D(**kwargs)
    with pytest.raises(ValueError, match="StereoParams"):
        BallisticEstimator3D(object())
