"""The 3-D arm catch (diagrams/catching/arm3d.py): the human-like throws around the nominal throw,
and the scene (flexible-joint LWR under joint impedance, the box on its hand, the ball)."""
import functools
import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.catching.arm3d import (
    NOMINAL_ARRIVAL,
    NOMINAL_FLIGHT_TIME,
    NOMINAL_RELEASE_POSITION,
    READY_POSTURE,
    ThrowSpread3D,
    build_arm_scene,
    nominal_flight,
    nominal_release_velocity,
    set_scene_state,
    speed_azimuth_elevation,
)
from systems.catching.ballistic3d import GRAVITY, flight_state
from systems.catching.catch_box import CatchBox3D, add_catch_box
from systems.catching.zeno import zeno_time_max
from systems.common.models import add_model
from systems.common.poses import pose_from_vector
from systems.common.simulation import SimulatorSettings, make_simulator


def _wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_nominal_throw_is_human_like_and_arrives_in_the_workspace_after_its_flight_time():
    p_r, v_r = np.array(NOMINAL_RELEASE_POSITION), nominal_release_velocity()
    x = nominal_flight(NOMINAL_FLIGHT_TIME)
    np.testing.assert_allclose(x[:3], NOMINAL_ARRIVAL, atol=1e-12)
    # closed form of the vertical motion: z(T) = z_r + vz T - g T^2 / 2
    T = NOMINAL_FLIGHT_TIME
    assert x[2] == pytest.approx(p_r[2] + v_r[2] * T + 0.5 * GRAVITY[2] * T ** 2, abs=1e-12)
    assert 0.5 <= T <= 0.8
    assert 2.0 <= np.linalg.norm(p_r[:2]) <= 4.0                  # the thrower 2-4 m from the arm's base
    speed, az, el = speed_azimuth_elevation(v_r)
    assert 3.0 < speed < 6.0 and 20.0 < math.degrees(el) < 45.0    # a human throw (Table I's robot: 4.5 m/s, 37 deg)
    assert speed == pytest.approx(4.04, abs=0.01) and math.degrees(el) == pytest.approx(40.7, abs=0.05)
    # the arrival is within reach: the box of the ready posture holds a ball at NOMINAL_ARRIVAL,
    # open against the arriving ball (forward kinematics of the rigid model with the box)
    box = CatchBox3D()
    plant = MultibodyPlant(0.0)
    add_model(plant, "lwr3_7dof.urdf")
    body = add_catch_box(plant, box)
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    plant.SetPositions(ctx, READY_POSTURE)
    X = plant.EvalBodyPoseInWorld(ctx, body)
    n = X.rotation().matrix()[:, 2]
    np.testing.assert_allclose(X.translation() + box.ball_radius * n, NOMINAL_ARRIVAL, atol=2e-5)
    v_a = x[3:]
    assert math.degrees(math.acos(-n @ v_a / np.linalg.norm(v_a))) < 0.01
    lower, upper = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    # (the fastest box along the path of the IK solutions there sits 0.43 rad from a joint limit)
    assert np.all(READY_POSTURE > lower + 0.4) and np.all(READY_POSTURE < upper - 0.4)


def test_throw_spread_draws_uniformly_within_bounds_and_is_seeded():
    s = ThrowSpread3D()
    assert (s.speed, s.azimuth_deg, s.elevation_deg, s.position) == (0.05, 3.0, 3.0, 0.02)
    draws = [s.draw(k) for k in range(400)]
    ds = np.array([d["d_speed"] for d in draws])
    da = np.degrees([d["d_azimuth"] for d in draws])
    de = np.degrees([d["d_elevation"] for d in draws])
    dp = np.array([d["d_position"] for d in draws])
    for values, bound in ((ds, 0.05), (da, 3.0), (de, 3.0), (dp.ravel(), 0.02)):
        assert np.abs(values).max() <= bound and np.abs(values).max() > 0.95 * bound
        # uniform on [-b, b]: mean 0 (+- 4 sigma of the sample mean), variance b^2 / 3
        assert abs(values.mean()) < 4 * bound / math.sqrt(3 * values.size)
        assert values.var() == pytest.approx(bound ** 2 / 3, rel=0.2)
    assert s.draw(7)["d_speed"] == s.draw(7)["d_speed"] and s.draw(7)["d_speed"] != s.draw(8)["d_speed"]
    p, v = s.release(3)
    d = s.draw(3)
    speed0, az0, el0 = speed_azimuth_elevation(nominal_release_velocity())
    speed, az, el = speed_azimuth_elevation(v)
    assert speed == pytest.approx(speed0 * (1 + d["d_speed"]), rel=1e-12)
    assert _wrap(az - az0 - d["d_azimuth"]) == pytest.approx(0.0, abs=1e-12) and el == pytest.approx(el0 + d["d_elevation"], abs=1e-12)
    np.testing.assert_allclose(p, np.add(NOMINAL_RELEASE_POSITION, d["d_position"]), atol=1e-15)


def test_fixed_throw_is_exact_for_every_seed():
    p0, v0 = ThrowSpread3D.fixed().release(0)
    np.testing.assert_allclose(p0, NOMINAL_RELEASE_POSITION, atol=0)
    np.testing.assert_allclose(v0, nominal_release_velocity(), atol=1e-12)
    f = ThrowSpread3D.fixed(d_speed=0.1, d_azimuth_deg=-20.0, d_elevation_deg=5.0, d_position=(0.0, 0.5, -0.1))
    for seed in (0, 1, 99):
        p, v = f.release(seed)
        speed, az, el = speed_azimuth_elevation(v)
        s0, az0, el0 = speed_azimuth_elevation(nominal_release_velocity())
        assert speed == pytest.approx(1.1 * s0, rel=1e-12)
        assert math.degrees(_wrap(az - az0)) == pytest.approx(-20.0, abs=1e-9)
        assert math.degrees(el - el0) == pytest.approx(5.0, abs=1e-9)
        np.testing.assert_allclose(p, np.add(NOMINAL_RELEASE_POSITION, (0.0, 0.5, -0.1)), atol=1e-15)


@pytest.mark.parametrize("kwargs, match", [
    (dict(speed=-0.01), r"ThrowSpread3D.speed = -0.01 is outside the valid range \[0, 1\)"),
    (dict(speed=1.0), "ThrowSpread3D.speed"),
    (dict(azimuth_deg=50.0), r"ThrowSpread3D.azimuth_deg = 50.0 is outside the valid range \[0, 45\]"),
    (dict(elevation_deg=math.nan), "ThrowSpread3D.elevation_deg"),
    (dict(position=-0.1), "ThrowSpread3D.position"),
    (dict(position="0.02"), "ThrowSpread3D.position"),
    (dict(d_speed=0.96), r"ThrowSpread3D.d_speed = 0.96 is outside the valid range \(-1 \+ speed"),
    (dict(d_azimuth_deg=200.0), "ThrowSpread3D.d_azimuth_deg"),
    (dict(d_elevation_deg=60.0), "ThrowSpread3D.d_elevation_deg = 60.0"),
    (dict(d_position=(0.0, 0.0)), "ThrowSpread3D.d_position"),
    (dict(d_position=(0.0, 2.0, 0.0)), r"ThrowSpread3D.d_position\[1\]"),
])
def test_bad_throw_spreads_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ThrowSpread3D(**kwargs)


def test_bad_seed_and_fixed_values_name_the_parameter():
    with pytest.raises(ValueError, match="seed = -1"):
        ThrowSpread3D().draw(-1)
    with pytest.raises(ValueError, match="ThrowSpread3D.d_speed = -1.5"):
        ThrowSpread3D.fixed(d_speed=-1.5)


# ---- the scene -----------------------------------------------------------------------------------

def _held_scene(q_hold, duration, ball_offset):
    """Development scaffolding: the scene with the arm holding ``q_hold`` (constant references),
    the ball released at rest ``ball_offset`` above the box along its normal."""
    b = DiagramBuilder()
    scene = build_arm_scene(b)
    q_hold = np.asarray(q_hold, float)
    for name, value in (("q_desired", q_hold), ("v_desired", np.zeros(7)), ("a_desired", np.zeros(7))):
        src = b.AddSystem(ConstantVectorSource(value))
        b.Connect(src.get_output_port(), scene.controller.GetInputPort(name))
    diagram = b.Build()
    sim = make_simulator(diagram, SimulatorSettings(accuracy=1e-4, max_step_size=1e-3))
    root = sim.get_mutable_context()
    scene.arm.set_state(root, q_hold, np.zeros(7), q_hold, np.zeros(7))
    p, R = pose_from_vector(scene.ball.GetOutputPort("box_pose").Eval(scene.ball.GetMyContextFromRoot(root)))
    start = p + R[:, 2] * (scene.box.ball_radius + ball_offset)
    set_scene_state(scene, diagram, root, q_hold, start, np.zeros(3))
    sim.AdvanceTo(duration)
    logs = {k: v.FindLog(root) for k, v in scene.logs.items()}
    return scene, logs, (p, R)


def test_arm_holds_its_pose_and_a_ball_dropped_into_its_box_comes_to_rest_inside():
    """The LWR under joint impedance at the ready posture: it rests there (static equilibrium, exact
    gravity compensation); a ball released 3 cm above the box (tilted 48.3 deg: the box opens against
    the nominal throw) bounces, slides to the lower wall and rests in the box, its first bounces
    within the Zeno bound (27) of gravity along the normal (g cos 48.3 deg) plus one contact time each
    (and 50 ms for the slide down to the wall)."""
    scene, logs, (p_box, R_box) = _held_scene(READY_POSTURE, 0.8, 0.03)
    q = logs["arm"].data().T[:, :7]
    assert np.abs(q - READY_POSTURE).max() < 1e-3           # the ball's impacts move the joints by < 1 mrad
    X = logs["ball"].data().T
    P = logs["box_pose"].data().T
    end_B = pose_from_vector(P[-1])[1].T @ (X[-1, :3] - P[-1, :3])
    box = scene.box
    # on the bottom against the lower wall, creeping along it (about 1 cm/s) to the lowest corner:
    # the ready posture's rotation about the box normal is free in the catch inverse kinematics,
    # so the walls are not level
    assert box.ball_in_box(end_B, tol=2e-4) and np.abs(X[-1, 3:]).max() < 0.02
    assert end_B[2] == pytest.approx(box.ball_radius, abs=1e-4)
    n = logs["contact"].data()[0]
    t = logs["contact"].sample_times()
    rest = t[np.flatnonzero(n == 0)[-1] + 1]
    gamma = 9.81 * R_box[2, 2]                               # gravity along the box normal
    Z = float(zeno_time_max(0.03, 0.0, box.rho, gamma, gamma))
    onsets = np.count_nonzero(np.diff((n > 0).astype(int)) == 1)
    assert math.sqrt(2 * 0.03 / gamma) < rest <= Z + onsets * 0.0042 + 0.05   # + sliding down to the wall


# ---- the trial's classification and machinery ------------------------------------------------------

def _Plan(failure, status="solver status", made=0.1):
    return (made, failure, status)


def _samples(z_B, contact=None, x_B=0.0):
    t = np.arange(len(z_B)) * 1e-3
    p_B = np.column_stack([np.full(len(z_B), x_B), np.zeros(len(z_B)), z_B])
    return t, p_B, np.asarray(contact if contact is not None else (np.asarray(z_B) < 0.0151), float)


def test_classify_catch_names_every_outcome():
    from diagrams.catching.arm3d import classify_catch
    box = CatchBox3D()
    r = box.ball_radius
    rest = np.full(300, r)
    t, p_B, c = _samples(np.concatenate([np.linspace(0.2, r, 100), rest[:200]]))
    assert classify_catch(box, t, p_B, c, [_Plan(None)], 0.15) == (None, None)
    # no plan in use: the planner's verdict, or "planner" with no plan at all
    assert classify_catch(box, t, p_B, c, [_Plan("unreachable")], None)[0] == "unreachable"
    assert classify_catch(box, t, p_B, c, [_Plan("planner")], None)[0] == "planner"
    assert classify_catch(box, t, p_B, c, [], None)[0] == "planner"
    # missed: never touched
    t, p_B, c = _samples(np.linspace(0.2, -0.5, 300), contact=np.zeros(300))
    assert classify_catch(box, t, p_B, c, [_Plan(None)], 0.15)[0] == "dropped"
    # missed on a plan made for an earlier estimate, the last re-plan failed: the planner's verdict
    failure, reason = classify_catch(box, t, p_B, c, [_Plan(None, "accepted"), _Plan("planner", made=0.3)], 0.15)
    assert failure == "planner" and "missed" in reason
    assert classify_catch(box, t, p_B, c, [_Plan("planner"), _Plan(None, "accepted", 0.3)], 0.15)[0] == "dropped"
    # touched, never at rest (one sample at the resting height within an impact is no rest)
    z = np.concatenate([np.linspace(0.1, r, 50), np.linspace(r, 0.2, 250)])
    t, p_B, c = _samples(z)
    assert classify_catch(box, t, p_B, c, [_Plan(None)], 0.15)[0] == "bounced_out"
    # ... on a plan made for an earlier estimate whose last re-plan failed: the planner's verdict
    failure, reason = classify_catch(box, t, p_B, c, [_Plan(None, "accepted"), _Plan("planner", made=0.3)], 0.15)
    assert failure == "planner" and "never came to rest" in reason
    # at rest for 100 ms, then out of the box during P4
    z = np.concatenate([np.linspace(0.1, r, 50), np.full(100, r), np.linspace(r, 0.3, 150)])
    t, p_B, c = _samples(z)
    failure, reason = classify_catch(box, t, p_B, c, [_Plan(None)], 0.25)
    assert failure == "dropped" and "came to rest" in reason
    # (a failed last re-plan does not make a ball that came to rest and left the planner's)
    failure, _ = classify_catch(box, t, p_B, c, [_Plan(None, "accepted"), _Plan("planner", made=0.3)], 0.25)
    assert failure == "dropped"
    # at the resting height beyond the play is not in the box: touched it, never rested in it
    t, p_B, c = _samples(rest, contact=np.ones(300), x_B=box.play + 0.01)
    assert classify_catch(box, t, p_B, c, [_Plan(None)], 0.1)[0] == "bounced_out"
    t, p_B, c = _samples(rest, x_B=box.play - 0.001)
    assert classify_catch(box, t, p_B, c, [_Plan(None)], 0.1) == (None, None)


class _HoldPlanner:
    """A stand-in with the planner's ports that holds the ready posture (a static box)."""

    def __new__(cls, box, replan):
        from pydrake.systems.framework import LeafSystem

        class Hold(LeafSystem):
            def __init__(self):
                super().__init__()
                self.DeclareVectorInputPort("estimate", 44)
                self.DeclareVectorInputPort("arm_state", 14)
                q = np.array(READY_POSTURE)
                self.DeclareVectorOutputPort("q_desired", 7, lambda c, o: o.SetFromVector(q))
                self.DeclareVectorOutputPort("v_desired", 7, lambda c, o: o.SetFromVector(np.zeros(7)))
                self.DeclareVectorOutputPort("a_desired", 7, lambda c, o: o.SetFromVector(np.zeros(7)))
        return Hold()


def test_a_static_box_at_the_arrival_point_does_not_catch_and_the_estimate_converges():
    """The paper's point for nonprehensile catching (Sec. VI-A: "any static catching approach would
    result in a success rate of 0 %"): the box held still at the nominal arrival point, open against
    the ball, is hit at 4.4 m/s and the ball bounces out. The stereo estimate of the flight just
    before the impact matches the true flight within 3 of its own standard deviations."""
    from diagrams.catching.arm3d import (
        ball_in_box_frame,
        build_arm_trial,
        classify_catch,
        trial_estimates,
        trial_samples,
    )
    from systems.catching.stereo import StereoParams

    trial = build_arm_trial(throw=ThrowSpread3D.fixed(), cameras=StereoParams(), replan=True, seed=0,
                            planner_factory=_HoldPlanner)
    trial.simulator.AdvanceTo(0.8)
    t, ball, pose, q, contact, torque = trial_samples(trial)
    assert ball.shape == (t.size, 3) and pose.shape == (t.size, 12) and q.shape == (t.size, 7)
    failure, _ = classify_catch(trial.scene.box, t, ball_in_box_frame(ball, pose), contact, [_Plan(None)], 0.7)
    assert failure == "bounced_out"
    time_, t_ref, x_ref, P = trial_estimates(trial)[-1]
    assert time_ < NOMINAL_FLIGHT_TIME + 0.05 and x_ref.shape == (6,) and P.shape == (6, 6)
    err = x_ref - flight_state(trial.true_release, 0.0, t_ref)
    assert np.all(np.abs(err) <= 3 * np.sqrt(np.diag(P)) + 1e-9)
    assert np.abs(err[:3]).max() < 0.005


# ---- run_arm_catch ---------------------------------------------------------------------------------

def test_a_throw_far_to_the_side_is_unreachable_before_the_ball_arrives():
    """30 deg off in azimuth (away from the arm's side) the ball passes more than a metre beside the arm: the planner reports
    "unreachable" from its first estimate, long before the ball passes, and the arm stays at rest."""
    from diagrams.catching.arm3d import run_arm_catch

    r = run_arm_catch(throw=ThrowSpread3D.fixed(d_azimuth_deg=-30.0), seed=1)
    assert not r.success and r.failure == "unreachable"
    # the ball's closest approach to the shoulder (J2 at 1.11 m above the base)
    k = int(np.argmin(np.linalg.norm(r.ball_position - [0.0, 0.0, 1.11], axis=1)))
    assert np.linalg.norm(r.ball_position[k] - [0.0, 0.0, 1.11]) > 1.0
    first = min(e["time"] for e in r.plans if e["plan"].failure == "unreachable")
    assert first < r.t[k] - 0.2
    assert not any(e["accepted"] for e in r.plans)
    assert np.abs(r.q - READY_POSTURE).max() < 1e-3
    assert r.ball_position.shape == (r.t.size, 3) and r.box_pose.shape == (r.t.size, 12)
    assert r.q.shape == (r.t.size, 7) and r.peak_torque.shape == (7,) and r.true_release.shape == (6,)
    assert all(len(e) == 4 and e[2].shape == (6,) and e[3].shape == (6, 6) for e in r.estimates)


@functools.cache
def _nominal_run(replan: bool):
    from diagrams.catching.arm3d import run_arm_catch

    return run_arm_catch(throw=ThrowSpread3D.fixed(), replan=replan, seed=0)


@pytest.mark.parametrize("replan", [True, False])
def test_the_nominal_throw_is_caught_and_the_ball_rests_within_the_zeno_bound(replan):
    """``ThrowSpread3D.fixed()``, seed 0, on the nominal plan (``replan`` False: the offline route)
    and with warm re-plans in flight: the ball rests in the box at the end of P4 and stays (the
    classification), it came to rest (``REST_DWELL``) within the plan's Zeno bound after the start
    of P3 (29), the box never left it, and the motors never reached their saturation (the logged
    torque is the applied one, clipped at the datasheet's limits: measured peak 0.60 of a limit)."""
    from diagrams.catching.arm3d import REST_DWELL, _settled, ball_in_box_frame, resting_in_box
    from systems.elastic.arm import LWR_TORQUE_LIMITS

    r = _nominal_run(replan)
    assert r.success and r.failure is None, r.reason
    plan = [e["plan"] for e in r.plans if e["accepted"]][-1] if any(e["accepted"] for e in r.plans) else None
    from diagrams.catching.arm3d import nominal_arm_plan

    plan = plan or nominal_arm_plan()
    box = CatchBox3D()
    p_B = ball_in_box_frame(r.ball_position, r.box_pose)
    settled = _settled(r.t, resting_in_box(box, p_B))
    t_rest = r.t[int(np.argmax(settled))]
    t3 = plan.phase_times["P3"][0]
    assert settled.any() and t3 < t_rest <= t3 + plan.zeno_time_max + REST_DWELL, (t_rest, t3, plan.zeno_time_max)
    after = r.t >= t_rest
    assert all(box.ball_in_box(p, tol=1e-3) for p in p_B[after])
    assert np.all(r.peak_torque <= 0.9 * np.asarray(LWR_TORQUE_LIMITS)), r.peak_torque / np.asarray(LWR_TORQUE_LIMITS)
    assert r.t[-1] >= plan.t_end + 0.29     # held for HOLD after the end of P4
    if not replan:
        assert r.plans == []


def test_the_nominal_throw_is_caught_through_20_percent_dropouts_and_5_percent_outliers():
    """The cameras lose 20 % of their frames and 5 % of the rest are spurious detections drawn
    uniformly in the image: the estimator gates the outliers on their innovation, so every valid
    estimate stays consistent with its covariance (the 6-D error at its t_ref within the 99.9 %
    chi-square bound, 22.46; an accepted outlier, up to metres off, breaks it), the last ten lie
    within 3 mm of the true flight (measured 1.1 mm, as without the faults), and the warm re-plans
    catch the ball."""
    from diagrams.catching.arm3d import run_arm_catch
    from systems.catching.stereo import StereoParams

    r = run_arm_catch(throw=ThrowSpread3D.fixed(), cameras=StereoParams(dropout=0.2, outlier_rate=0.05), seed=0)
    assert r.success and r.failure is None, r.reason
    e = [(x - flight_state(r.true_release, 0.0, t_ref), P) for _, t_ref, x, P in r.estimates]
    d2 = np.array([d @ np.linalg.solve(P, d) for d, P in e])
    err = np.array([np.linalg.norm(d[:3]) for d, _ in e])
    assert len(e) > 20 and d2.max() < 22.46, d2.max()
    assert err[-10:].max() < 0.003, err[-10:]


@pytest.mark.parametrize("kwargs, match", [
    (dict(throw="nominal"), "throw must be a ThrowSpread3D"),
    (dict(cameras=None), "cameras must be a StereoParams"),
    (dict(seed=-1), "seed = -1"),
    (dict(seed=1.5), "seed = 1.5"),
    (dict(replan="yes"), "replan = 'yes'"),
])
def test_run_arm_catch_refuses_bad_input_before_simulating(kwargs, match):
    from diagrams.catching.arm3d import run_arm_catch

    with pytest.raises(ValueError, match=match):
        run_arm_catch(**kwargs)
