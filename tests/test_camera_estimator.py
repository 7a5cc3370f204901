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
from systems.catching.estimator import BallisticEstimator, least_squares_theta, release_from_theta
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
    sim = make_simulator(d, accuracy=1e-10, integrator="runge_kutta5", max_step_size=1e-3)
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


def test_noisy_estimate_has_the_least_squares_covariance():
    """theta-hat = S^-1 A^T y is unbiased with covariance sigma^2 S^-1 per axis: checked over 400
    seeds of the same 20 images against the closed form (and the reported covariance)."""
    sigma, g = 0.003, 9.81
    est = BallisticEstimator(_true_release(), sigma=sigma, g=g)
    times = -0.5 + np.arange(20) / 200.0
    u, w = PATH.position(times)
    thetas, reported = [], None
    for seed in range(400):
        state = np.concatenate([np.zeros(7), [0.0, -np.inf]])
        for k, t in enumerate(times):
            um, wm, _ = camera_sample(CameraParams(sigma=sigma), seed, k, u[k], w[k])
            state = est.add_measurement(state, t, um, wm)
        theta, Sinv = least_squares_theta(state[:7])
        thetas.append(theta)
        reported = est.estimate(state)[1]
    thetas = np.array(thetas)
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
    # error shrinks like sigma / sqrt(n): four times the images on the same spacing and window start
    times4 = -0.5 + np.arange(80) / 800.0
    tau4 = times4 - PATH.t_r
    S4 = np.array([[tau4.size, tau4.sum()], [tau4.sum(), (tau4 ** 2).sum()]])
    assert np.sqrt(np.linalg.inv(S4)[0, 0] / np.linalg.inv(S)[0, 0]) == pytest.approx(0.5, rel=0.02)


def test_release_map_round_trip():
    vu, vw = PATH.velocity(PATH.t_r)
    u, w = PATH.position(PATH.t_r)
    np.testing.assert_allclose(release_from_theta([u, vu, w, vw], PATH.t_r),
                               [PATH.u_r, PATH.w_r, PATH.nu_r, PATH.alpha_r, PATH.t_r], atol=1e-12)


def test_bad_estimator_arguments():
    with pytest.raises(ValueError, match="prior"):
        BallisticEstimator([0.0, 1.0, np.nan, 0.0, -0.5])
    with pytest.raises(ValueError, match="min_measurements"):
        BallisticEstimator(_true_release(), min_measurements=1)
    with pytest.raises(ValueError, match="sigma"):
        BallisticEstimator(_true_release(), sigma=-1.0)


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
