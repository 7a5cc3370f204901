"""BallCamera and BallisticEstimator: sampling, latency and dropouts against a free-flying ball
in a MultibodyPlant; the estimate exact without noise and with the covariance of linear least
squares (sigma^2 S^-1) under noise; no NaN before enough measurements."""
import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.catching.ballistic import BallisticPath
from systems.catching.camera import BallCamera, CameraParams, camera_sample
from systems.catching.estimator import (
    BallisticEstimator,
    least_squares_theta,
    release_from_theta,
    release_jacobian,
)
from systems.common.simulation import make_simulator

PATH = BallisticPath(u_r=-1.77, w_r=0.525, nu_r=4.5, alpha_r=np.radians(37.0), t_r=-0.534)
T0 = -0.5  # simulation start (the ball has flown 34 ms)


def _true_release(t_ref=PATH.t_r):
    u, w = PATH.position(t_ref)
    vu, vw = PATH.velocity(t_ref)
    return np.array([u, w, np.hypot(vu, vw), np.arctan2(vw, vu), t_ref])


def _flight_diagram(camera: CameraParams, *, seed=0, sigma_assumed=None, log=True):
    """A free ball (no contact) flying along PATH, watched by the camera, fitted by the estimator."""
    b = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(b, 0.0)
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(0.03, 0.015))
    plant.Finalize()
    cam = b.AddSystem(BallCamera(camera, body_index=ball.index(), seed=seed, clock_offset=T0))
    b.Connect(plant.get_body_poses_output_port(), cam.get_input_port())
    prior = _true_release() + np.array([0.05, -0.05, 0.2, 0.05, 0.0])
    est = b.AddSystem(BallisticEstimator(prior, sigma=camera.sigma if sigma_assumed is None else sigma_assumed))
    b.Connect(cam.get_output_port(), est.get_input_port())
    logs = {}
    if log:
        logs["m"] = LogVectorOutput(cam.get_output_port(), b, 1e-3)
        logs["valid"] = LogVectorOutput(est.GetOutputPort("valid"), b, 1e-3)
        logs["release"] = LogVectorOutput(est.GetOutputPort("release_estimate"), b, 1e-3)
    d = b.Build()
    sim = make_simulator(d, accuracy=1e-10, integration_scheme="runge_kutta5", max_step_size=1e-3)
    ctx = sim.get_mutable_context()   # simulation time 0 is T0 on the catching clock
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    u, w = PATH.position(T0)
    vu, vw = PATH.velocity(T0)
    plant.SetFreeBodyPose(pctx, ball, RigidTransform([float(u), 0.0, float(w)]))
    plant.SetFreeBodySpatialVelocity(pctx, ball, SpatialVelocity(np.zeros(3), [float(vu), 0.0, float(vw)]))
    sim.Initialize()
    return sim, cam, est, logs


def test_bad_camera_parameters_name_the_field():
    for kw, name in ((dict(rate=0.0), "rate"), (dict(latency=-1e-3), "latency"), (dict(sigma=-1.0), "sigma"),
                     (dict(dropout=1.0), "dropout"), (dict(dropout=-0.1), "dropout")):
        with pytest.raises(ValueError, match=f"CameraParams.{name}"):
            CameraParams(**kw)


@pytest.mark.parametrize("latency", [0.01, 0.0, 0.0123])
def test_camera_samples_at_its_rate_and_delivers_after_the_latency(latency):
    cam = CameraParams(rate=200.0, latency=latency, sigma=0.0)
    sim, _, _, logs = _flight_diagram(cam)
    sim.AdvanceTo(-0.3 - T0)
    L = logs["m"].FindLog(sim.get_context())
    t, m = L.sample_times() + T0, L.data()
    seen = m[3] > 0.5
    # every image delivered before the end (k / rate + latency < end) is seen, one after another
    assert len(np.unique(m[0, seen])) == int(np.ceil((-0.3 - latency - T0) * 200 - 1e-9))
    # every held measurement was taken on the camera's grid, and at least `latency` earlier
    tc = m[0, seen]
    np.testing.assert_allclose(tc * 200.0, np.round(tc * 200.0), atol=1e-6)
    assert np.all(t[seen] - tc >= latency - 1e-9)
    # ... and is the newest one delivered by then: less than latency + one period old
    assert np.all(t[seen] - tc < latency + 1.0 / 200.0 + 1e-9)
    # positions are the flight path at the capture time (no noise)
    u, w = PATH.position(tc)
    np.testing.assert_allclose(m[1, seen], u, atol=1e-8)
    np.testing.assert_allclose(m[2, seen], w, atol=1e-8)


def test_dropouts_are_seeded_and_at_the_requested_rate():
    p = CameraParams(dropout=0.3, sigma=0.0)
    lost = np.array([not camera_sample(p, 7, k, 0.0, 0.0)[2] for k in range(4000)])
    assert abs(lost.mean() - 0.3) < 3 * np.sqrt(0.3 * 0.7 / 4000)
    again = np.array([not camera_sample(p, 7, k, 0.0, 0.0)[2] for k in range(4000)])
    other = np.array([not camera_sample(p, 8, k, 0.0, 0.0)[2] for k in range(4000)])
    np.testing.assert_array_equal(lost, again)
    assert not np.array_equal(lost, other)


def test_estimate_is_exact_without_noise_despite_latency_and_dropouts():
    sim, cam, est, logs = _flight_diagram(CameraParams(latency=0.0123, sigma=0.0, dropout=0.4), seed=3)
    # before min_measurements valid images: the prior, valid = 0, no NaN
    ctx = est.GetMyContextFromRoot(sim.get_context())
    assert est.GetOutputPort("valid").Eval(ctx)[0] == 0.0
    np.testing.assert_array_equal(est.GetOutputPort("release_estimate").Eval(ctx), est.prior)
    sim.AdvanceTo(-0.35 - T0)
    ctx = est.GetMyContextFromRoot(sim.get_context())
    assert est.GetOutputPort("valid").Eval(ctx)[0] == 1.0
    n = est.measurement_count(ctx)
    images = int(round((-0.35 - 0.0123 - T0) * 200)) + 1
    assert 0.4 * images < n < 0.8 * images    # about 60 % of the images survive the dropouts
    np.testing.assert_allclose(est.GetOutputPort("release_estimate").Eval(ctx), _true_release(), atol=1e-7)
    np.testing.assert_allclose(est.GetOutputPort("release_covariance").Eval(ctx), 0.0, atol=0.0)
    rel = logs["release"].FindLog(sim.get_context()).data()
    assert np.all(np.isfinite(rel))


def _fits(est, times, seeds, sigma):
    """theta-hat of the estimator's recursion and its reported (release, covariance) for the
    images of ``PATH`` at ``times`` with camera noise ``sigma``, one row per seed."""
    u, w = PATH.position(times)
    thetas, releases, reported = [], [], None
    for seed in seeds:
        state = np.concatenate([np.zeros(7), [0.0, -np.inf]])
        for k, t in enumerate(times):
            um, wm, _ = camera_sample(CameraParams(sigma=sigma), seed, k, u[k], w[k])
            state = est.add_measurement(state, t, um, wm)
        theta, _ = least_squares_theta(state[:7])
        thetas.append(theta)
        release, reported, _ = est.estimate(state)
        releases.append(release)
    return np.array(thetas), np.array(releases), reported


def test_noisy_estimate_has_the_least_squares_covariance():
    """theta-hat = S^-1 A^T y is unbiased with covariance sigma^2 S^-1 per axis: checked over 400
    seeds of the same 20 images against the closed form (and the reported covariance, all five
    release rows: nu_r and alpha_r through the Jacobian of the release map)."""
    sigma, g = 0.003, 9.81
    est = BallisticEstimator(_true_release(), sigma=sigma, g=g)
    times = -0.5 + np.arange(20) / 200.0
    thetas, releases, reported = _fits(est, times, range(400), sigma)
    (u_r, w_r), (vu, vw) = PATH.position(PATH.t_r), PATH.velocity(PATH.t_r)
    theta_true = np.array([u_r, vu, w_r, vw], float)
    tau = times - PATH.t_r
    S = np.array([[tau.size, tau.sum()], [tau.sum(), (tau ** 2).sum()]])
    C = sigma ** 2 * np.linalg.inv(S)
    # unbiased: mean within 4 standard errors
    se = np.sqrt(np.diag(np.kron(np.eye(2), C)) / thetas.shape[0])
    assert np.all(np.abs(thetas.mean(axis=0) - theta_true) < 4 * se)
    # covariance of each axis equals sigma^2 S^-1 (sampling error of a 400-sample variance ~7 %)
    for axis in (0, 1):
        emp = np.cov(thetas[:, 2 * axis:2 * axis + 2].T)
        np.testing.assert_allclose(np.diag(emp), np.diag(C), rtol=0.25)
    # the reported release covariance is the same C mapped through the Jacobian (u_r, w_r rows)
    np.testing.assert_allclose(reported[0, 0], C[0, 0], rtol=1e-9)
    np.testing.assert_allclose(reported[1, 1], C[0, 0], rtol=1e-9)
    # ... and the spread of the release estimates themselves, nu_r and alpha_r included (first
    # order in sigma: the delta method is exact to about sigma / (nu_r * tau) = 1e-3 here)
    emp = np.cov(releases[:, :4].T)
    np.testing.assert_allclose(np.diag(emp), np.diag(reported)[:4], rtol=0.25)
    corr = emp[2, 3] / np.sqrt(emp[2, 2] * emp[3, 3])
    corr_reported = reported[2, 3] / np.sqrt(reported[2, 2] * reported[3, 3])
    assert abs(corr - corr_reported) < 0.15        # standard error of a correlation: (1 - r^2) / 20
    assert np.all(reported[4] == 0.0) and np.all(reported[:, 4] == 0.0)   # t_r is chosen


def test_estimate_error_shrinks_like_sigma_over_root_n():
    """Four times the images over the same window (800 Hz instead of 200 Hz): the estimator's
    reported standard deviation of u_r halves as sigma^2 S^-1 says, and so does the spread of its
    estimates over 400 seeds (each standard deviation has a sampling error of 3.5 %)."""
    sigma = 0.003
    est = BallisticEstimator(_true_release(), sigma=sigma)
    spread, reported = [], []
    for rate, n in ((200.0, 20), (800.0, 80)):
        _, releases, cov = _fits(est, -0.5 + np.arange(n) / rate, range(400), sigma)
        spread.append(releases[:, :2].std(axis=0, ddof=1))
        reported.append(np.sqrt(np.diag(cov)[:2]))
    tau = -0.5 + np.arange(80) / 800.0 - PATH.t_r
    S4 = np.array([[tau.size, tau.sum()], [tau.sum(), (tau ** 2).sum()]])
    np.testing.assert_allclose(reported[1], sigma * np.sqrt(np.linalg.inv(S4)[0, 0]), rtol=1e-9)
    np.testing.assert_allclose(reported[1] / reported[0], 0.5, rtol=0.02)
    np.testing.assert_allclose(spread[1] / spread[0], 0.5, rtol=0.12)
    np.testing.assert_allclose(spread[1], reported[1], rtol=0.12)


def test_release_jacobian_matches_central_differences():
    """d[u_r, w_r, nu_r, alpha_r, t_r] / d[u0, v_u, w0, v_w] of ``release_jacobian`` against
    central differences of ``release_from_theta`` (h = 1e-6, error ~1e-11) at throws in every
    direction of the plane and at speeds from 0.3 to 12 m/s; the nu_r row is the unit velocity
    vector and the alpha_r row is orthogonal to it with length 1 / nu_r."""
    rng = np.random.default_rng(5)
    for _ in range(40):
        nu, alpha = rng.uniform(0.3, 12.0), rng.uniform(-0.97 * np.pi, 0.97 * np.pi)
        theta = np.array([rng.normal(), nu * np.cos(alpha), rng.normal(), nu * np.sin(alpha)])
        J = release_jacobian(theta)
        fd = np.empty((5, 4))
        for j in range(4):
            h = np.zeros(4)
            h[j] = 1e-6
            fd[:, j] = (release_from_theta(theta + h, -0.5) - release_from_theta(theta - h, -0.5)) / 2e-6
        np.testing.assert_allclose(J, fd, rtol=0.0, atol=1e-8 * max(1.0, 1.0 / nu ** 2))
        vel = theta[[1, 3]]
        np.testing.assert_allclose(J[2, [1, 3]], vel / nu, atol=1e-15)
        assert abs(J[3, [1, 3]] @ vel) < 1e-12 and np.linalg.norm(J[3, [1, 3]]) == pytest.approx(1.0 / nu)


def test_release_map_round_trip():
    vu, vw = PATH.velocity(PATH.t_r)
    u, w = PATH.position(PATH.t_r)
    np.testing.assert_allclose(release_from_theta([u, vu, w, vw], PATH.t_r),
                               [PATH.u_r, PATH.w_r, PATH.nu_r, PATH.alpha_r, PATH.t_r], atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    (dict(prior=[0.0, 1.0, np.nan, 0.0, -0.5]), r"^prior = "), (dict(prior=[0.0, 1.0]), r"^prior = "),
    (dict(min_measurements=1), r"^min_measurements = 1 "), (dict(sigma=-1.0), r"^sigma = -1.0 "),
    (dict(g=0.0), r"^g = 0.0 "), (dict(period=0.0), r"^period = 0.0 "),
    (dict(t_min=0.1, t_max=0.1), r"^t_min = 0.1 and t_max = 0.1 "),
])
def test_bad_estimator_arguments(kwargs, match):
    args = dict(prior=_true_release()) | kwargs
    with pytest.raises(ValueError, match=match):
        BallisticEstimator(**args)


def _step(est, ctx, measurement):
    """One periodic update of ``est`` alone with ``measurement`` on its input."""
    est.get_input_port().FixValue(ctx, np.asarray(measurement, float))
    ctx.SetDiscreteState(est.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().CopyToVector())


def test_estimator_uses_each_valid_image_in_its_window_once():
    """Images are used once (the camera holds its last image between deliveries), only when valid
    and finite and only when taken in [t_min, t_max] (both ends included); the outputs stay at
    the prior until exactly min_measurements images are in, then give the fit, which is exact
    for noiseless images of the flight from min_measurements = 2 on."""
    t_min, t_max = PATH.t_r + 0.01, PATH.t_r + 0.2

    def image(t, valid=1.0):
        u, w = PATH.position(t)
        return [t, float(u), float(w), valid]

    for n_min in (2, 3):
        est = BallisticEstimator(_true_release() + [0.1, 0.1, 0.1, 0.1, 0.0], min_measurements=n_min,
                                 t_min=t_min, t_max=t_max)
        assert not est.HasAnyDirectFeedthrough()      # outputs are functions of the state alone
        assert [(est.get_output_port(i).get_name(), est.get_output_port(i).size()) for i in range(3)] == [
            ("release_estimate", 5), ("release_covariance", 25), ("valid", 1)]
        assert est.get_input_port().get_name() == "measurement" and est.get_input_port().size() == 4
        ctx = est.CreateDefaultContext()
        valid = est.GetOutputPort("valid")
        assert valid.Eval(ctx)[0] == 0.0 and est.measurement_count(ctx) == 0
        # before the window, invalid, non-finite, after the window: all ignored
        for m in (image(t_min - 1e-6), image(t_min + 0.01, 0.0), [np.nan, 0.0, 0.0, 1.0], image(t_max + 1e-6)):
            _step(est, ctx, m)
        assert est.measurement_count(ctx) == 0
        used = [t_min, t_min + 0.05, t_max]               # the window's ends included
        for k, t in enumerate(used):
            _step(est, ctx, image(t))
            _step(est, ctx, image(t))                     # the same image again: used once
            assert est.measurement_count(ctx) == k + 1
            assert valid.Eval(ctx)[0] == float(k + 1 >= n_min)
            if k + 1 < n_min:
                np.testing.assert_array_equal(est.GetOutputPort("release_estimate").Eval(ctx), est.prior)
        np.testing.assert_allclose(est.GetOutputPort("release_estimate").Eval(ctx), _true_release(), atol=1e-9)


def test_default_estimator_assumes_the_default_camera_noise():
    """The default sigma is the default camera's, so the reported covariance of a default pair is
    that of the least-squares fit of its images (sigma^2 S^-1 for u_r)."""
    est, cam = BallisticEstimator(_true_release()), CameraParams()
    assert est.sigma == cam.sigma and est.min_measurements == 3
    times = PATH.t_r + 0.02 + np.arange(10) / cam.rate
    _, _, cov = _fits(est, times, [0], cam.sigma)
    tau = times - PATH.t_r
    S = np.array([[tau.size, tau.sum()], [tau.sum(), (tau ** 2).sum()]])
    assert cov[0, 0] == pytest.approx(cam.sigma ** 2 * np.linalg.inv(S)[0, 0], rel=1e-12)


def test_camera_on_a_position_input_and_the_default_estimator():
    """Without a plant: ``BallCamera(params, seed)`` reads a ``ball_position`` input; the default
    estimator prior is the Table I release."""
    from pydrake.systems.primitives import ConstantVectorSource

    from systems.catching.settings import CatchSettings

    b = DiagramBuilder()
    src = b.AddSystem(ConstantVectorSource([0.3, 0.1, 0.7]))
    cam = b.AddSystem(BallCamera(CameraParams(sigma=0.0, latency=0.0), 0))
    b.Connect(src.get_output_port(), cam.GetInputPort("ball_position"))
    est = b.AddSystem(BallisticEstimator())
    b.Connect(cam.get_output_port(), est.get_input_port())
    sim = make_simulator(b.Build())
    sim.AdvanceTo(0.0201)
    m = cam.get_output_port().Eval(cam.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_allclose(m, [0.02, 0.3, 0.7, 1.0], atol=1e-12)
    np.testing.assert_array_equal(est.prior, CatchSettings().release())
