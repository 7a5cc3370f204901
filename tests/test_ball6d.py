"""Ball6D (eq. 4 with the contact laws (6)-(17)): each behaviour against a closed form."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.common.poses import pose_vector
from systems.common.simulation import make_simulator
from systems.dribbling.ball6d import Ball6D, Ball6DParams, cylindrical_coordinates
from systems.dribbling.contact import (
    ContactParams,
    FingerParams,
    PlateParams,
    ball_position_from_wrench,
    finger_stiffness,
    plate_ball_position_from_wrench,
)

FAR = pose_vector([10.0, 10.0, 10.0], np.eye(3))
# hand facing up (x_EE = +z_W), fingers along -x_W: a tray under the ball
R_UP = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])


def build(pose=FAR, twist=np.zeros(6), contact=None, plate=None):
    b = DiagramBuilder()
    ball = b.AddSystem(Ball6D(Ball6DParams(), contact, plate=plate))
    src = b.AddSystem(ConstantVectorSource(np.asarray(pose, float)))
    vel = b.AddSystem(ConstantVectorSource(np.asarray(twist, float)))
    b.Connect(src.get_output_port(), ball.GetInputPort("hand_pose"))
    b.Connect(vel.get_output_port(), ball.GetInputPort("hand_spatial_velocity"))
    d = b.Build()
    sim = make_simulator(d, accuracy=1e-8, max_step_size=1e-3)
    return ball, sim


def ball_ctx(ball, sim):
    return ball.GetMyMutableContextFromRoot(sim.get_mutable_context())


def test_ports_and_sizes():
    ball = Ball6D()
    assert ball.GetInputPort("hand_pose").size() == 12
    assert ball.GetInputPort("hand_spatial_velocity").size() == 6
    assert ball.GetOutputPort("ball_state").size() == 13
    assert ball.GetOutputPort("contact_wrench_EE").size() == 6
    assert ball.GetOutputPort("contact_flags").size() == 2
    assert ball.num_continuous_states() == 15


def test_free_flight_parabola_and_spin_quaternion():
    ball, sim = build()
    w = np.array([0.3, -2.0, 5.0])
    ball.set_ball_state(ball_ctx(ball, sim), [0.1, 0.2, 3.0], velocity=[1.0, -0.5, 2.0], omega=w)
    t = 0.6
    sim.AdvanceTo(t)
    x = ball.GetOutputPort("ball_state").Eval(ball_ctx(ball, sim))
    g = Ball6DParams().g
    assert np.allclose(x[:3], [0.1 + 1.0 * t, 0.2 - 0.5 * t, 3.0 + 2.0 * t - 0.5 * g * t * t], atol=1e-7)
    assert np.allclose(x[10:13], w)
    # constant world angular velocity: xi(t) = exp(w t / 2) (x) xi0 (axis-angle closed form)
    ang = np.linalg.norm(w) * t
    q_exact = np.concatenate([[np.cos(ang / 2)], np.sin(ang / 2) * w / np.linalg.norm(w)])
    assert np.allclose(x[3:7], q_exact, atol=1e-6)
    state_norm = np.linalg.norm(sim.get_context().get_continuous_state_vector().CopyToVector()[3:7])
    assert abs(state_norm - 1.0) < 1e-7
    assert np.allclose(cylindrical_coordinates(x[:3]), [np.arctan2(-x[0], x[1]), np.hypot(x[0], x[1]), x[2]])


def test_floor_bounce_rolls_without_slipping():
    """A sliding ball hitting the floor leaves rolling: thin shell v = v0 / (1 + 2/3) when the
    friction (mu ~ 0.8-0.9) is large enough, and the contact-point velocity (12) vanishes."""
    ball, sim = build()
    ball.set_ball_state(ball_ctx(ball, sim), [0.0, 0.0, 0.6], velocity=[1.5, 0.0, 0.0])
    sim.AdvanceTo(0.5)
    x = ball.GetOutputPort("ball_state").Eval(ball_ctx(ball, sim))
    r = Ball6DParams().r_B
    assert x[7] == pytest.approx(1.5 / (1 + 2 / 3), rel=1e-3)
    assert x[7] - r * x[11] == pytest.approx(0.0, abs=1e-4)  # v_x + (omega x r_cp)_x = v_x - r omega_y


def test_floor_restitution_follows_hunt_crossley():
    """Vertical drop: rebound speed ratio ~ 1 - 2 D v / (3 K) (Hunt and Crossley) for (7)."""
    ball, sim = build()
    ctx = ball_ctx(ball, sim)
    r, g = Ball6DParams().r_B, Ball6DParams().g
    h0 = 1.0
    ball.set_ball_state(ctx, [0.0, 0.0, r + h0])
    apex = 0.0
    for t in np.linspace(0.3, 1.2, 901):
        sim.AdvanceTo(t)
        apex = max(apex, ball.GetOutputPort("ball_state").Eval(ctx)[2] - r) if t > 0.5 else apex
    v_in = np.sqrt(2 * g * h0)
    e = np.sqrt(apex / h0)
    hc = ContactParams().floor
    assert e == pytest.approx(1 - 2 * hc.D * v_in / (3 * hc.K), abs=0.03)
    assert 0.8 < e < 0.95


def test_ball_rests_on_upward_hand_at_spring_equilibrium():
    """Static hand contact (14): d = m g / K(z_F); the wrench on the hand is -m g x_EE at r_C and
    (64)-(65) recover the ball centre from it."""
    fp = FingerParams()
    r = Ball6DParams().r_B
    p_WE = np.array([0.0, 0.0, 0.5])
    ball, sim = build(pose_vector(p_WE, R_UP))
    z_F = 0.15
    # ball centre in {EE}: (delta_x + r, 0, delta_z + z_F) -> world
    c_E = np.array([fp.delta_x + r, 0.0, fp.delta_z + z_F])
    ball.set_ball_state(ball_ctx(ball, sim), p_WE + R_UP @ c_E)
    ctx = ball_ctx(ball, sim)
    sim.AdvanceTo(4.0)  # undamped finger: drive to rest by reading the average over a period
    # without damping the ball oscillates about the equilibrium; integrate and average
    K = float(finger_stiffness(z_F, fp))
    m, g = Ball6DParams().m_B, Ball6DParams().g
    zs = []
    for t in np.linspace(4.0, 4.0 + 2 * np.pi * np.sqrt(m / K), 400, endpoint=False):
        sim.AdvanceTo(t)
        zs.append(ball.GetOutputPort("ball_state").Eval(ctx)[2])
    z_eq = (p_WE + R_UP @ c_E)[2] - m * g / K
    assert np.mean(zs) == pytest.approx(z_eq, abs=2e-4)
    # oscillation amplitude is exactly m g / K (released from the unloaded spring, no damping)
    assert (max(zs) - min(zs)) / 2 == pytest.approx(m * g / K, rel=2e-3)
    w = ball.GetOutputPort("contact_wrench_EE").Eval(ctx)
    x = ball.GetOutputPort("ball_state").Eval(ctx)
    c_now = R_UP.T @ (x[:3] - p_WE)
    assert w[1] == pytest.approx(0.0, abs=1e-9) and w[2] == pytest.approx(0.0, abs=1e-6)
    assert np.allclose(ball_position_from_wrench(w, fp, r), c_now, atol=1e-9)
    assert ball.GetOutputPort("contact_flags").Eval(ctx)[1] == 1.0


def test_energy_conserved_on_undamped_finger_without_floor():
    """No damping in the hand (Sec. II-B3): a ball bouncing on the finger spring (no
    tangential motion) keeps m g z + m v^2 / 2 + K d^2 / 2 constant."""
    fp = FingerParams()
    r = Ball6DParams().r_B
    m, g = Ball6DParams().m_B, Ball6DParams().g
    p_WE = np.array([0.0, 0.0, 0.5])
    ball, sim = build(pose_vector(p_WE, R_UP))
    z_F = 0.2
    K = float(finger_stiffness(z_F, fp))
    c_E = np.array([fp.delta_x + r + 0.05, 0.0, fp.delta_z + z_F])
    ctx = ball_ctx(ball, sim)
    ball.set_ball_state(ctx, p_WE + R_UP @ c_E, velocity=[0, 0, 1.0])
    z_touch = (p_WE + R_UP @ np.array([fp.delta_x + r, 0, 0]))[2]

    def energy():
        x = ball.GetOutputPort("ball_state").Eval(ctx)
        d = max(0.0, z_touch - x[2])
        return m * g * x[2] + 0.5 * m * x[7:10] @ x[7:10] + 0.5 * K * d * d
    E0 = energy()
    for t in np.linspace(0.05, 1.5, 30):
        sim.AdvanceTo(t)
        assert energy() == pytest.approx(E0, rel=1e-6)


def test_arm_ball_reads_the_hand_body_and_applies_the_force_there():
    """ArmBall6D: the hand frame {EE} (at an offset X_BodyEE on the LWR's hand body) from the
    plant state, the contact wrench equal to Ball6D's for the same pose and twist, and the
    spatial force on the body at r_C (its moment about the body origin is X_BE r_C x F)."""
    from pydrake.math import RigidTransform, RollPitchYaw

    from systems.dribbling.ball6d import ArmBall6D
    from systems.dribbling.hand_kinematics import BodyFrameKinematics
    from systems.elastic.arm import ElasticJointArm, lwr_arm_params

    arm = ElasticJointArm(lwr_arm_params())
    plant = arm.plant
    body = plant.GetBodyByName("hand")
    X_BE = RigidTransform(RollPitchYaw(0.2, 0.1, -0.3), [0.01, 0.02, 0.05])
    kin = BodyFrameKinematics(plant, body, X_BE)
    ball = ArmBall6D(kin)
    x_plant = np.concatenate([[1.5, 1.4, 0.1, 1.6, 0.1, -0.2, 0.1], 0.3 * np.ones(7)])
    pose, twist = kin(x_plant)
    fp, r = FingerParams(), Ball6DParams().r_B
    p_WE, R_WE = np.array(pose[:3]), np.array(pose[3:]).reshape(3, 3, order="F")
    c_E = np.array([fp.delta_x + r - 0.01, 0.02, fp.delta_z + 0.1])
    ctx = ball.CreateDefaultContext()
    ball.GetInputPort("plant_state").FixValue(ctx, x_plant)
    ball.set_ball_state(ctx, p_WE + R_WE @ c_E, velocity=[0.1, -0.2, 0.3])
    ref = Ball6D()
    rctx = ref.CreateDefaultContext()
    ref.GetInputPort("hand_pose").FixValue(rctx, pose)
    ref.GetInputPort("hand_spatial_velocity").FixValue(rctx, twist)
    ref.set_ball_state(rctx, p_WE + R_WE @ c_E, velocity=[0.1, -0.2, 0.3])
    w = ball.GetOutputPort("contact_wrench_EE").Eval(ctx)
    assert np.array_equal(w, ref.GetOutputPort("contact_wrench_EE").Eval(rctx))
    assert w[0] < -0.5 * float(finger_stiffness(0.1, fp)) * 0.01      # pushed along -x_EE
    f = ball.GetOutputPort("hand_spatial_force").Eval(ctx)[0]
    assert f.body_index == body.index()
    assert np.allclose(f.F_Bq_W.translational(), R_WE @ w[:3], atol=1e-12)
    assert np.allclose(f.F_Bq_W.rotational(), 0.0)
    assert np.allclose(f.p_BoBq_B, X_BE.multiply([fp.delta_x, 0.02, fp.delta_z + 0.1]), atol=1e-12)
    with pytest.raises(ValueError, match="BodyFrameKinematics"):
        ArmBall6D(body)


def test_bad_input_rejected():
    with pytest.raises(ValueError, match="params"):
        Ball6D(params="x")
    with pytest.raises(ValueError, match="contact"):
        Ball6D(contact=3)
    with pytest.raises(ValueError, match="inertia_factor"):
        Ball6DParams(inertia_factor=0.0)
    ball = Ball6D()
    ctx = ball.CreateDefaultContext()
    with pytest.raises(ValueError, match="position"):
        ball.set_ball_state(ctx, [0, 0, -1.0])
    with pytest.raises(ValueError, match="velocity"):
        ball.set_ball_state(ctx, [0, 0, 1.0], velocity=[np.nan, 0, 0])


def test_contact_cache_follows_state_and_inputs():
    """The contact laws are cached per context: after a change of the state or of either input
    alone, the derivatives and outputs equal those of a fresh context with the same values."""
    ball = Ball6D(Ball6DParams())
    ctx = ball.CreateDefaultContext()
    fp, r = FingerParams(), Ball6DParams().r_B
    p_WE = np.array([0.0, 0.0, 0.5])
    pose_in = pose_vector(p_WE, R_UP)  # tray at z = 0.5 m
    on_finger = p_WE + R_UP @ np.array([fp.delta_x + r - 0.01, 0.0, fp.delta_z + 0.15])  # 1 cm deflection

    def check():
        fresh = ball.CreateDefaultContext()
        fresh.SetContinuousState(ctx.get_continuous_state_vector().CopyToVector())
        for port in ("hand_pose", "hand_spatial_velocity"):
            ball.GetInputPort(port).FixValue(fresh, ball.GetInputPort(port).Eval(ctx))
        np.testing.assert_array_equal(ball.EvalTimeDerivatives(ctx).CopyToVector(),
                                      ball.EvalTimeDerivatives(fresh).CopyToVector())
        for port in ("contact_wrench_EE", "contact_flags"):
            np.testing.assert_array_equal(ball.GetOutputPort(port).Eval(ctx), ball.GetOutputPort(port).Eval(fresh))
        return ball.GetOutputPort("contact_wrench_EE").Eval(ctx).copy()

    ball.GetInputPort("hand_pose").FixValue(ctx, FAR)
    ball.GetInputPort("hand_spatial_velocity").FixValue(ctx, np.zeros(6))
    ball.set_ball_state(ctx, [0.0, 0.0, 0.1], velocity=[0.1, 0.0, -1.0], omega=[0.0, 2.0, 0.0])
    check()                                                   # in the floor, no hand
    ball.set_ball_state(ctx, on_finger, velocity=[0.1, 0.0, -1.0], omega=[0.0, 2.0, 0.0])
    assert not np.any(check())                                # state changed: flight
    ball.GetInputPort("hand_pose").FixValue(ctx, pose_in)
    w_static = check()                                        # pose alone changed: hand under the ball
    assert ball.GetOutputPort("contact_flags").Eval(ctx)[1] == 1.0
    ball.GetInputPort("hand_spatial_velocity").FixValue(ctx, [0, 0, 0, 0.5, 0, 0])
    w_sliding = check()                                       # velocity alone changed: friction changes
    assert not np.allclose(w_static, w_sliding)


def _apex_after_drop(ball, sim, start, surface_z, t_end=1.2):
    ctx = ball_ctx(ball, sim)
    ball.set_ball_state(ctx, start)
    apex = -np.inf
    for t in np.linspace(0.3, t_end, 901):
        sim.AdvanceTo(t)
        if t > 0.5:
            apex = max(apex, ball.GetOutputPort("ball_state").Eval(ctx)[2])
    return apex - surface_z


def test_plate_bounce_equals_floor_bounce():
    """A rigid plate facing up uses the ball's Hunt-Crossley law (7): a drop onto it from the
    same height rebounds as from the floor (same law, same impact speed)."""
    r = Ball6DParams().r_B
    plate = PlateParams()
    p_WE = np.array([0.0, 0.0, 0.4 - plate.delta_x])  # plate surface at z = 0.4
    ball, sim = build(pose_vector(p_WE, R_UP), plate=plate)
    on_plate = _apex_after_drop(ball, sim, [0.0, 0.05, 0.4 + r + 1.0], 0.4 + r)
    ball_f, sim_f = build()
    on_floor = _apex_after_drop(ball_f, sim_f, [0.0, 0.0, r + 1.0], r)
    assert on_plate == pytest.approx(on_floor, rel=1e-4)
    assert 0.6 < on_plate < 0.95


def test_plate_wrench_recovers_the_ball_and_misses_off_the_disk():
    """At rest on the plate (ddot = 0) the Hunt-Crossley compression is m g / K, and the
    solidification (64) with that compression returns the ball centre exactly."""
    plate = PlateParams()
    r, m, g = Ball6DParams().r_B, Ball6DParams().m_B, Ball6DParams().g
    p_WE = np.array([0.0, 0.0, 0.5])
    ball, sim = build(pose_vector(p_WE, R_UP), plate=plate)
    ctx = ball_ctx(ball, sim)
    d = m * g / plate.contact.K
    c_E = np.array([plate.delta_x + r - d, 0.04, -0.03])
    ball.set_ball_state(ctx, p_WE + R_UP @ c_E)
    w = ball.GetOutputPort("contact_wrench_EE").Eval(ctx)
    assert w[0] == pytest.approx(-m * g, rel=1e-12)
    assert np.allclose(plate_ball_position_from_wrench(w, plate, r), c_E, atol=1e-12)
    off = np.array([plate.delta_x + r - d, plate.radius + 1e-3, 0.0])   # beyond the rim
    ball.set_ball_state(ctx, p_WE + R_UP @ off)
    assert ball.GetOutputPort("contact_flags").Eval(ctx)[1] == 0.0
    with pytest.raises(ValueError, match="plate"):
        Ball6D(plate=FingerParams())


def _reference_contact_terms(ball, x, hand_pose, hand_velocity):
    """The contact laws (6)-(17) written with 3-vector numpy from the contact module's vector
    functions: an independent route for the scalar per-stage kernel of ``Ball6D``."""
    from systems.common.poses import pose_from_vector
    from systems.dribbling.contact import (
        finger_contact,
        hunt_crossley_force,
        lugre_tangential_force,
        plate_contact,
    )

    cp, r = ball.contact, ball.params.r_B
    pos, vel, omega = x[0:3], x[7:10], x[10:13]
    force, torque, sdot, flags = np.zeros(3), np.zeros(3), np.zeros(2), np.zeros(2)
    if r - pos[2] > 0.0:
        fn = float(hunt_crossley_force(np.array(r - pos[2]), np.array(-vel[2]), cp.floor))
        r_cp = np.array([0.0, 0.0, -r])
        v_r = vel + np.cross(omega, r_cp)
        v_r[2] = 0.0
        f_t, sdot[0] = lugre_tangential_force(x[13], v_r, fn, cp.floor_friction)
        force += f_t + [0.0, 0.0, fn]
        torque += np.cross(r_cp, f_t)
        flags[0] = 1.0
    else:
        sdot[0] = -cp.floor_friction.sigma_0 * x[13]
    p_WE, R_WE = pose_from_vector(hand_pose)
    p_EB = R_WE.T @ (pos - p_WE)
    if ball.plate is None:
        d, r_C, z_F = finger_contact(p_EB, cp.finger, r)
    else:
        d, r_C = plate_contact(p_EB, ball.plate, r)
    wrench, hand_force = np.zeros(6), np.zeros(3)
    if d > 0.0:
        n_W = R_WE[:, 0]
        v_hand = hand_velocity[3:] + np.cross(hand_velocity[:3], R_WE @ r_C)
        if ball.plate is None:
            fn = float(finger_stiffness(np.array(z_F), cp.finger)) * d
        else:
            fn = float(hunt_crossley_force(np.array(d), np.array(-n_W @ (vel - v_hand)), ball.plate.contact))
        r_bp = -r * n_W
        v_r = vel + np.cross(omega, r_bp) - v_hand
        v_r = v_r - (v_r @ n_W) * n_W
        f_t, sdot[1] = lugre_tangential_force(x[14], v_r, fn, cp.hand_friction)
        force += fn * n_W + f_t
        torque += np.cross(r_bp, f_t)
        hand_force = -(fn * n_W + f_t)
        f_E = R_WE.T @ hand_force
        wrench = np.concatenate([f_E, np.cross(r_C, f_E)])
        flags[1] = 1.0
    else:
        sdot[1] = -cp.hand_friction.sigma_0 * x[14]
    return dict(force_W=force, torque_W=torque, sdot=sdot, flags=flags, wrench_EE=wrench,
                hand_force_W=hand_force, contact_point_W=p_WE + R_WE @ r_C, contact_point_EE=r_C)


@pytest.mark.parametrize("plate", [None, PlateParams()])
def test_scalar_contact_kernel_equals_vector_route(plate):
    """The per-stage scalar kernel against the numpy route built from the contact module's
    vector laws, over random hand poses, twists and ball states in and out of contact."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    ball = Ball6D(Ball6DParams(), plate=plate)
    r = ball.params.r_B
    fp = ball.contact.finger
    rng = np.random.default_rng(3)
    kinds = {"floor": 0, "hand": 0, "free": 0}
    for k in range(300):
        q = rng.normal(size=4)
        R = RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix()
        p_WE = rng.uniform(-0.5, 0.5, 3) + [0, 0, 0.8]
        dxp = fp.delta_x if plate is None else plate.delta_x
        # a ball centre near the hand's contact plane (penetration up to 2 cm) or near the floor
        c_E = np.array([dxp + r - rng.uniform(-0.01, 0.02), rng.uniform(-0.06, 0.06),
                        rng.uniform(-0.05, 0.3) if plate is None else rng.uniform(-0.1, 0.1)])
        pos = p_WE + R @ c_E if k % 3 else np.array([*rng.uniform(-1, 1, 2), r - rng.uniform(-0.005, 0.01)])
        x = np.concatenate([pos, q / np.linalg.norm(q), rng.normal(size=3), rng.normal(scale=5.0, size=3),
                            rng.uniform(-1e-3, 1e-3, 2)])
        twist = rng.normal(size=6)
        got = ball.contact_terms(x, pose_vector(p_WE, R), twist)
        ref = _reference_contact_terms(ball, x, pose_vector(p_WE, R), twist)
        for key, value in ref.items():
            assert np.allclose(got[key], value, rtol=1e-12, atol=1e-12), (k, key, got[key], value)
        kinds["hand" if ref["flags"][1] else ("floor" if ref["flags"][0] else "free")] += 1
    assert min(kinds.values()) > 20, kinds     # every branch was exercised
