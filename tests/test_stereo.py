"""StereoParams and StereoBallCamera: the rig's geometry, projection and triangulation inverse to
each other, the first-order covariance against its closed form on the axis and against sampled
statistics, the default pixel noise (about 3 mm at the catch depth), seeded dropouts and
spurious detections, and the system's sampling, latency and determinism in a diagram."""
import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.catching.arm3d import NOMINAL_FLIGHT_TIME, NOMINAL_RELEASE_POSITION, nominal_release_velocity
from systems.catching.ballistic3d import GRAVITY, MEASUREMENT3D_SIZE, flight_state, unpack_measurement
from systems.catching.stereo import (
    CATCH_DEPTH,
    StereoBallCamera,
    StereoParams,
    pixel_sigma_for,
    project,
    stereo_sample,
    triangulate,
)
from systems.common.simulation import make_simulator

#: The nominal throw of the 3-D catching scene the default rig is placed for (stereo module
#: docstring): released at (2.0, 0.55, 1.6) m, through (0.1, 0.6, 1.35) m after T_CATCH = 0.62 s
#: (depth 3.4 m to 1.53 m from the rig).
T_CATCH = NOMINAL_FLIGHT_TIME
X0 = np.concatenate([NOMINAL_RELEASE_POSITION, nominal_release_velocity()])


def on_axis(params: StereoParams, depth: float, across=(0.0, 0.0)) -> np.ndarray:
    """The point at ``depth`` on the rig's axis, moved ``across`` (right, down) [m]."""
    (R, o_l), (_, o_r) = params.camera_poses()
    return 0.5 * (o_l + o_r) + R @ np.array([across[0], across[1], depth])


def flight_source(x0=X0, t_end=1.0):
    """A TrajectorySource of (p, v) of the free flight from x0 at t = 0 (a cubic Hermite spline:
    exact for the quadratic p and the linear v)."""
    ts = np.linspace(0.0, t_end, 9)
    X = flight_state(x0, 0.0, ts)
    dX = np.hstack([X[:, 3:], np.tile(GRAVITY, (ts.size, 1))])
    return TrajectorySource(PiecewisePolynomial.CubicHermite(ts, X.T, dX.T))


def camera_log(params, seed, t_end, clock_offset=0.0):
    b = DiagramBuilder()
    src = b.AddSystem(flight_source())
    cam = b.AddSystem(StereoBallCamera(params, seed, clock_offset=clock_offset))
    b.Connect(src.get_output_port(), cam.get_input_port())
    log = LogVectorOutput(cam.get_output_port(), b, 1e-3)
    sim = make_simulator(b.Build())
    sim.Initialize()
    sim.AdvanceTo(t_end)
    L = log.FindLog(sim.get_context())
    return L.sample_times(), L.data()


# ---- parameters ---------------------------------------------------------------------------

@pytest.mark.parametrize("field, value", [
    ("rate", 0.0), ("rate", -5.0), ("latency", -1e-3), ("pixel_sigma", -0.1), ("pixel_sigma", 1e3),
    ("baseline", 0.0), ("dropout", 1.0), ("dropout", -0.1), ("outlier_rate", 1.0), ("focal_length", 1.0),
    ("image_size", (1280, 1)), ("image_size", (1280.5, 1024)), ("rig_position", (0.0, 0.0)),
    ("rig_position", (0.0, np.nan, 1.0)), ("rig_target", (1e4, 0.0, 0.0)), ("outlier_depth", (2.0, 1.0)),
    ("outlier_depth", (0.0, 1.0)), ("rate", "200"),
])
def test_bad_parameters_name_the_field_and_the_range(field, value):
    with pytest.raises(ValueError, match=f"StereoParams.{field}") as info:
        StereoParams(**{field: value})
    assert "\n" not in str(info.value)


def test_a_rig_without_a_horizontal_axis_is_refused_naming_both_points():
    for target in ((-1.0, 0.0, 1.5), (-1.0, 0.0, 3.0), (-1.0, 0.0, -2.0)):
        with pytest.raises(ValueError, match="StereoParams.rig_target.*StereoParams.rig_position"):
            StereoParams(rig_position=(-1.0, 0.0, 1.5), rig_target=target)


# ---- geometry -----------------------------------------------------------------------------

@pytest.mark.parametrize("params", [StereoParams(), StereoParams(baseline=0.12, rig_position=(0.3, -2.0, 1.1),
                                                                 rig_target=(1.0, 1.0, 0.4), focal_length=800.0)])
def test_the_rig_is_two_parallel_cameras_a_baseline_apart_looking_at_the_target(params):
    (R_l, o_l), (R_r, o_r) = params.camera_poses()
    for R in (R_l, R_r):
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_array_equal(R_l, R_r)
    axis = np.subtract(params.rig_target, params.rig_position)
    np.testing.assert_allclose(R_l[:, 2], axis / np.linalg.norm(axis), atol=1e-15)
    assert R_l[2, 0] == pytest.approx(0.0, abs=1e-15)       # image rows are horizontal in {W}
    assert R_l[2, 1] < 0.0                                  # image y points down
    np.testing.assert_allclose(o_r - o_l, params.baseline * R_l[:, 0], atol=1e-15)   # right camera on the right
    np.testing.assert_allclose(0.5 * (o_l + o_r), params.rig_position, atol=1e-15)
    # the target: on the axis, at disparity f b / Z, in the middle row
    Z = np.linalg.norm(axis)
    px, visible = project(params, params.rig_target)
    w, h = params.image_size
    np.testing.assert_allclose(px, [w / 2 + params.focal_length * params.baseline / (2 * Z), h / 2,
                                    w / 2 - params.focal_length * params.baseline / (2 * Z), h / 2], atol=1e-9)
    assert visible


def test_triangulation_inverts_the_projection():
    """Projecting random points in view and triangulating the exact pixels returns the points to
    round-off (two routes: the pinhole map forward, Gauss-Newton on it backward)."""
    params = StereoParams()
    rng = np.random.default_rng(0)
    for _ in range(50):
        depth = rng.uniform(0.6, 5.0)
        p = on_axis(params, depth, depth * rng.uniform(-0.35, 0.35, 2))
        px, visible = project(params, p)
        assert visible
        q, _ = triangulate(params, px)
        np.testing.assert_allclose(q, p, atol=1e-12 * np.linalg.norm(p - params.rig_position) + 1e-13)


def test_triangulation_minimises_the_reprojection_error():
    """For noisy (inconsistent) pixels the triangulated point is the least-squares point of the
    reprojection error: no nearby point reprojects closer (the maximum-likelihood point the
    first-order covariance belongs to; the rectified closed form alone is not)."""
    params = StereoParams()
    rng = np.random.default_rng(2)

    def reprojection(q, px):
        return np.sum((project(params, q)[0] - px) ** 2)

    for depth in (1.0, 3.0):
        p = on_axis(params, depth, (0.3 * depth, -0.25 * depth))
        px = project(params, p)[0] + rng.normal(0.0, 2.0, 4)
        q, cov = triangulate(params, px)
        best = reprojection(q, px)
        for step in rng.normal(0.0, 1.0, (200, 3)) * np.sqrt(np.diag(cov)) * 0.05:
            assert reprojection(q + step, px) >= best - 1e-12


def test_points_outside_the_images_or_behind_the_rig_are_not_seen():
    params = StereoParams(pixel_sigma=0.0)
    behind = on_axis(params, -1.0)
    aside = on_axis(params, 1.0, (2.0, 0.0))       # 63 degrees off the axis: outside the 60-degree view
    for p in (behind, aside):
        assert not project(params, p)[1]
        _, _, valid = stereo_sample(params, 0, 0, p)
        assert not valid
    with pytest.raises(ValueError, match="disparity"):
        triangulate(params, [600.0, 500.0, 610.0, 500.0])


def test_the_default_rig_sees_the_whole_nominal_flight_and_the_catch_at_the_catch_depth():
    """The default rig is placed for the 3-D catching scene: every point of the nominal flight
    from the release to the catch projects into both images, and the catch point lies on the
    rig's axis side at about ``CATCH_DEPTH`` (the depth the default noise is stated at)."""
    params = StereoParams(pixel_sigma=0.0)
    for t in np.linspace(0.0, T_CATCH, 63):
        p = flight_state(X0, 0.0, t)[:3]
        assert project(params, p)[1], f"the nominal ball at t = {t:.3f} s is outside the default images"
    (R, _), _ = params.camera_poses()
    q = R.T @ (flight_state(X0, 0.0, T_CATCH)[:3] - np.asarray(params.rig_position))
    assert q[2] == pytest.approx(CATCH_DEPTH, rel=0.05)
    assert np.degrees(np.arctan2(np.hypot(q[0], q[1]), q[2])) < 20.0      # well inside the 30-degree half view


# ---- covariance ---------------------------------------------------------------------------

@pytest.mark.parametrize("depth", [0.8, CATCH_DEPTH, 4.5])
def test_the_covariance_on_the_axis_is_the_closed_form(depth):
    """sigma_Z = sqrt(2) Z^2 sigma / (f b) along the axis, Z sigma / (sqrt(2) f) across it: the
    first-order covariance of the triangulation against the disparity formula."""
    params = StereoParams()
    p = on_axis(params, depth)
    _, cov = triangulate(params, project(params, p)[0])
    (R, _), _ = params.camera_poses()
    C = R.T @ cov @ R         # in the rig frame: diagonal
    f, b, s = params.focal_length, params.baseline, params.pixel_sigma
    np.testing.assert_allclose(np.sqrt(np.diag(C)),
                               [depth * s / (np.sqrt(2) * f)] * 2 + [np.sqrt(2) * depth ** 2 * s / (f * b)], rtol=1e-9)
    np.testing.assert_allclose(C - np.diag(np.diag(C)), 0.0, atol=1e-12 * C[2, 2])
    assert np.sqrt(C[2, 2]) == pytest.approx(params.depth_sigma(depth), rel=1e-9)


def test_the_default_pixel_noise_gives_about_3_mm_at_the_catch_depth():
    params = StereoParams()
    assert params.depth_sigma(CATCH_DEPTH) == pytest.approx(2.89e-3, abs=0.01e-3)
    _, cov = triangulate(params, project(params, on_axis(params, CATCH_DEPTH))[0])
    assert np.sqrt(np.trace(cov)) == pytest.approx(2.94e-3, abs=0.01e-3)      # all three axes
    # noise grows with depth: four times the depth noise at twice the depth
    assert params.depth_sigma(2 * CATCH_DEPTH) == pytest.approx(4 * params.depth_sigma(CATCH_DEPTH))
    # the inverse: the pixel noise of a stated depth noise
    assert pixel_sigma_for(params.depth_sigma(CATCH_DEPTH), CATCH_DEPTH) == pytest.approx(params.pixel_sigma)
    for mm in (1.0, 3.0, 10.0):
        sigma = pixel_sigma_for(mm * 1e-3)
        assert StereoParams(pixel_sigma=sigma).depth_sigma(CATCH_DEPTH) == pytest.approx(mm * 1e-3)
    other = StereoParams(baseline=0.12, focal_length=800.0)
    assert dataclasses.replace(other, pixel_sigma=pixel_sigma_for(0.01, 2.0, other)).depth_sigma(2.0) == pytest.approx(0.01)
    with pytest.raises(ValueError, match="depth"):
        pixel_sigma_for(0.003, 0.0)


@pytest.mark.parametrize("depth, across", [(CATCH_DEPTH, (0.2, 0.15)), (4.0, (-0.5, -0.6))])
def test_the_reported_covariance_matches_sampled_triangulations(depth, across):
    """3000 seeded image pairs of one point: the sample mean is the point (within 4 standard
    errors: the triangulation's bias, sigma_Z^2 / Z, is 0.1 mm at 4 m, below them), the sample
    covariance the reported one (each standard deviation within 6 %, the correlations within
    0.06; sampling error about 1.3 % and 0.02), and the normalised error squared has mean 3."""
    params = StereoParams()
    p = on_axis(params, depth, across)
    samples = np.array([stereo_sample(params, 5, k, p)[0] for k in range(3000)])
    _, cov = triangulate(params, project(params, p)[0])
    sd = np.sqrt(np.diag(cov))
    se = sd / np.sqrt(len(samples))
    assert np.all(np.abs(samples.mean(axis=0) - p) < 4 * se)
    S = np.cov(samples.T)
    np.testing.assert_allclose(np.sqrt(np.diag(S)), sd, rtol=0.06)
    np.testing.assert_allclose(S / np.outer(sd, sd), cov / np.outer(sd, sd), atol=0.06)
    e = samples - p
    nees = np.einsum("ij,jk,ik->i", e, np.linalg.inv(cov), e)
    assert nees.mean() == pytest.approx(3.0, abs=4 * np.sqrt(6.0 / len(samples)))


# ---- dropouts and outliers ----------------------------------------------------------------

def test_dropouts_and_outliers_are_seeded_at_their_rates_and_leave_the_noise_alone():
    base = StereoParams()
    faulty = dataclasses.replace(base, dropout=0.2, outlier_rate=0.05)
    p = on_axis(base, CATCH_DEPTH)
    n = 3000
    clean = [stereo_sample(base, 7, k, p) for k in range(n)]
    got = [stereo_sample(faulty, 7, k, p) for k in range(n)]
    lost = np.array([not g[2] for g in got])
    far = np.array([g[2] and np.linalg.norm(g[0] - p) > 0.05 for g in got])
    assert abs(lost.mean() - 0.2) < 4 * np.sqrt(0.2 * 0.8 / n)
    # spurious objects are uniform over the image and 0.5-6 m deep: most land far from the ball
    delivered = ~lost
    assert abs(far[delivered].mean() - 0.05) < 4 * np.sqrt(0.05 * 0.95 / delivered.sum()) + 0.005
    # the images that are neither lost nor spurious have bitwise the noise of the fault-free camera
    same = [k for k in range(n) if got[k][2] and not far[k]]
    assert len(same) > 0.7 * n
    assert sum(np.array_equal(got[k][0], clean[k][0]) for k in same) >= len(same) - 0.01 * n
    # seeded: the same seed gives the same images, another seed others
    again = [stereo_sample(faulty, 7, k, p)[0] for k in range(50)]
    other = [stereo_sample(faulty, 8, k, p)[0] for k in range(50)]
    np.testing.assert_array_equal(np.array(again), np.array([g[0] for g in got[:50]]))
    assert not np.array_equal(np.array(other), np.array(again))


def test_spurious_detections_fill_the_image_and_the_depth_range():
    params = StereoParams(outlier_rate=0.999999, pixel_sigma=0.0)
    p = on_axis(params, CATCH_DEPTH)
    points = np.array([m for m, _, ok in (stereo_sample(params, 3, k, p) for k in range(2000)) if ok])
    (R, _), _ = params.camera_poses()
    q = (points - params.rig_position) @ R     # rig frame
    u = params.focal_length * (q[:, 0] + params.baseline / 2) / q[:, 2] + params.image_size[0] / 2
    v = params.focal_length * q[:, 1] / q[:, 2] + params.image_size[1] / 2
    width, height = params.image_size
    for coordinate, size in ((u, width), (v, height)):
        assert coordinate.min() >= -1e-6 and coordinate.max() <= size + 1e-6
    # the rows are uniform: mean and standard deviation of a uniform distribution
    assert v.mean() == pytest.approx(height / 2, abs=4 * height / np.sqrt(12 * len(v)))
    assert v.std() == pytest.approx(height / np.sqrt(12), rel=0.05)
    near, far = params.outlier_depth
    assert q[:, 2].min() >= near - 1e-9 and q[:, 2].max() <= far + 1e-9
    # an object is seen by the right camera too iff u_L >= f b / depth: with u_L and the depth
    # uniform, the fraction 1 - (f b / W) ln(far / near) / (far - near) arrives (f b / W < near)
    fb = params.focal_length * params.baseline
    expected = 1.0 - fb / width * np.log(far / near) / (far - near)
    assert len(points) / 2000 == pytest.approx(expected, abs=4 * np.sqrt(expected * (1 - expected) / 2000))
    assert np.all(u >= fb / q[:, 2] - 1e-6)


# ---- the system ---------------------------------------------------------------------------

@pytest.mark.parametrize("latency", [0.01, 0.0123, 0.0])
def test_the_camera_samples_at_its_rate_and_delivers_after_the_latency(latency):
    params = StereoParams(latency=latency, pixel_sigma=0.0)
    t_end = 0.1031     # no delivery at the end: 0.1031 - latency is off the 5 ms grid
    t, m = camera_log(params, 0, t_end, clock_offset=0.25)
    t = t + 0.25
    assert m.shape[0] == MEASUREMENT3D_SIZE
    seen = m[13] > 0.5
    tc = m[0, seen]
    assert len(np.unique(tc)) == int(np.floor((t_end - latency) * 200)) + 1    # every delivered image, once
    np.testing.assert_allclose((tc - 0.25) * 200, np.round((tc - 0.25) * 200), atol=1e-6)
    assert np.all(t[seen] - tc >= latency - 1e-9) and np.all(t[seen] - tc < latency + 1 / 200 + 1e-9)
    # no noise: the flight at the capture time (the source's clock is simulation time)
    np.testing.assert_allclose(m[1:4, seen].T, flight_state(X0, 0.0, tc - 0.25)[:, :3], atol=1e-9)
    np.testing.assert_array_equal(m[4:13, seen], 0.0)
    assert np.all(np.isnan(m[1:13, ~seen])) and np.all(m[13, ~seen] == 0.0)


def test_the_camera_reads_a_plant_body_and_is_deterministic():
    """With ``body_index`` the camera reads a free ball of a MultibodyPlant; the same seed gives
    bitwise the same measurements (seeded per image, nothing random on the system), another seed
    other ones, and the measurements are the stereo_sample of the body's flight."""
    def run(seed):
        b = DiagramBuilder()
        plant, _ = AddMultibodyPlantSceneGraph(b, 0.0)
        ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(0.06, 0.03))
        plant.Finalize()
        cam = b.AddSystem(StereoBallCamera(StereoParams(dropout=0.2, outlier_rate=0.05), seed, body_index=ball.index()))
        b.Connect(plant.get_body_poses_output_port(), cam.get_input_port())
        log = LogVectorOutput(cam.get_output_port(), b, 1e-3)
        sim = make_simulator(b.Build(), accuracy=1e-10, integration_scheme="runge_kutta5", max_step_size=1e-3)
        ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        plant.SetFreeBodyPose(ctx, ball, RigidTransform(X0[:3]))
        plant.SetFreeBodySpatialVelocity(ctx, ball, SpatialVelocity(np.zeros(3), X0[3:]))
        sim.Initialize()
        sim.AdvanceTo(0.2)
        return log.FindLog(sim.get_context()).data()
    a, again, other = run(4), run(4), run(5)
    np.testing.assert_array_equal(a, again)
    assert not np.array_equal(np.nan_to_num(a), np.nan_to_num(other))
    params = StereoParams(dropout=0.2, outlier_rate=0.05)
    for col in a.T[a[13] > 0.5][::5]:
        m = unpack_measurement(col)
        k = int(round(m.t_capture * 200))
        p, cov, valid = stereo_sample(params, 4, k, flight_state(X0, 0.0, m.t_capture)[:3])
        assert valid
        np.testing.assert_allclose(m.position, p, atol=1e-8)
        np.testing.assert_allclose(m.covariance, cov, rtol=1e-6)


def test_the_camera_refuses_other_parameters():
    with pytest.raises(ValueError, match="StereoParams"):
        StereoBallCamera(object())
    with pytest.raises(ValueError, match="seed"):
        StereoBallCamera(StereoParams(), -1)
