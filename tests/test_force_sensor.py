"""WristForceTorqueSensor, eqs. (77)-(78): weld reaction, sign convention, Newton-Euler, lag, noise."""
import math

import numpy as np
import pytest
from pydrake.multibody.math import SpatialForce

from systems.common.simulation import make_simulator
from systems.sensing import ForceSensorParams, WristForceTorqueSensor
from tests._arm_rig import Q, build_rig, hand_force, hand_mass, newton_euler_reading


@pytest.fixture(scope="module")
def rig():
    return build_rig()


def _static(rig, q=Q):
    d, parts = rig
    arm = parts["arm"]
    ctx = d.CreateDefaultContext()
    arm.set_state(ctx, q, np.zeros(7), arm.static_equilibrium_motor_positions(q), np.zeros(7))
    d.GetInputPort("u").FixValue(ctx, arm.ports["joint_torque"].Eval(arm.transmission.GetMyContextFromRoot(ctx)))
    return ctx


def test_ports(rig):
    s = rig[1]["sensor"]
    assert s.GetOutputPort("wrench_S").size() == 6
    assert s.GetOutputPort("wrench_S_ideal").size() == 6
    assert s.num_continuous_states() == 6
    assert s.X_BS.IsExactlyIdentity()  # {S} = {EE} for lwr3_7dof.urdf


def test_static_reading_is_hand_weight(rig):
    d, parts = rig
    arm, s = parts["arm"], parts["sensor"]
    plant = arm.plant
    ctx = _static(rig)
    d.GetInputPort("f").FixValue(ctx, [])
    pc = plant.GetMyContextFromRoot(ctx)
    hand = plant.GetBodyByName("hand")
    Mi = hand.CalcSpatialInertiaInBodyFrame(pc)
    R = plant.EvalBodyPoseInWorld(pc, hand).rotation().matrix()
    mg_S = R.T @ (Mi.get_mass() * np.array([0, 0, -9.81]))
    w = s.GetOutputPort("wrench_S_ideal").Eval(s.GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(w[:3], mg_S, atol=1e-9)
    np.testing.assert_allclose(w[3:], np.cross(Mi.get_com(), mg_S), atol=1e-9)
    assert np.linalg.norm(w[:3]) == pytest.approx(hand_mass() * 9.81, rel=1e-6)
    # accelerations vanish in the static equilibrium
    assert np.abs(plant.get_generalized_acceleration_output_port().Eval(pc)).max() < 1e-8


def test_push_adds_plus_F(rig):
    """A push F on the hand adds +F (in S) in a static pose with the motors locked by torque."""
    d, parts = rig
    arm, s = parts["arm"], parts["sensor"]
    plant = arm.plant
    ctx = _static(rig)
    sc = s.GetMyContextFromRoot(ctx)
    d.GetInputPort("f").FixValue(ctx, [])
    w0 = s.GetOutputPort("wrench_S_ideal").Eval(sc).copy()
    F = np.array([5.0, -3.0, 8.0])
    d.GetInputPort("f").FixValue(ctx, [hand_force(plant, F)])
    w1 = s.GetOutputPort("wrench_S_ideal").Eval(sc)
    pc = plant.GetMyContextFromRoot(ctx)
    R = plant.EvalBodyPoseInWorld(pc, plant.GetBodyByName("hand")).rotation().matrix()
    # the hand starts to accelerate (the push is not a static load), so compare with Newton-Euler
    np.testing.assert_allclose(w1, newton_euler_reading(plant, pc, F), atol=1e-8)
    # the difference is +F up to the (computed) inertial part of the hand's new acceleration
    ne0 = newton_euler_reading(plant, pc, np.zeros(3))
    np.testing.assert_allclose(w1[:3] - ne0[:3], R.T @ F, atol=1e-9)
    assert np.linalg.norm(w1[:3] - w0[:3] - R.T @ F) < 0.5 * np.linalg.norm(F)


def test_moving_arm_matches_newton_euler(rig):
    """Moving, deflected springs, an applied spatial force at an offset point: the reading is the
    Newton-Euler wrench of the hand (so the reaction port includes applied spatial forces)."""
    d, parts = rig
    arm, s = parts["arm"], parts["sensor"]
    plant = arm.plant
    rng = np.random.default_rng(1)
    ctx = d.CreateDefaultContext()
    for _ in range(3):
        qd = rng.normal(size=7)
        arm.set_state(ctx, Q + 0.2 * rng.normal(size=7), qd, Q + 0.01 * rng.normal(size=7), rng.normal(size=7))
        d.GetInputPort("u").FixValue(ctx, rng.uniform(-20, 20, 7))
        F, M, p = rng.normal(size=3) * 10, rng.normal(size=3), np.array([0.03, 0.0, 0.1])
        d.GetInputPort("f").FixValue(ctx, [hand_force(plant, F, M, p)])
        pc = plant.GetMyContextFromRoot(ctx)
        w = s.GetOutputPort("wrench_S_ideal").Eval(s.GetMyContextFromRoot(ctx))
        np.testing.assert_allclose(w, newton_euler_reading(plant, pc, F, M, p), atol=1e-7, rtol=1e-9)


def test_first_order_lag_closed_form():
    """Sensor alone with a constant reaction: w(t) = w_ss (1 - exp(-t/T)), T = 1/(2 pi 500 Hz)."""
    from tests._arm_rig import build_rig as _b
    d, parts = _b()
    plant = parts["arm"].plant
    s = WristForceTorqueSensor(plant)
    ctx = s.CreateDefaultContext()
    rf = [SpatialForce(np.zeros(3), np.zeros(3))] * plant.num_joints()
    j = int(plant.GetJointByName("wrist_sensor").index())
    rf[j] = SpatialForce([0.1, -0.2, 0.3], [1.0, 2.0, -3.0])
    s.GetInputPort("reaction_forces").FixValue(ctx, rf)
    w_ss = -np.array([1.0, 2.0, -3.0, 0.1, -0.2, 0.3])
    T = 1.0 / (2 * math.pi * 500.0)
    # the state is w / STATE_UNIT (error-control scaling): its rate is w_ss / (T STATE_UNIT)
    np.testing.assert_allclose(s.EvalTimeDerivatives(ctx).CopyToVector(), w_ss / (T * s.STATE_UNIT))
    sim = make_simulator(s, context=ctx, accuracy=1e-10, integration_scheme="runge_kutta5")
    for t in (T, 3 * T):
        sim.AdvanceTo(t)
        np.testing.assert_allclose(s.GetOutputPort("wrench_S").Eval(ctx), w_ss * (1 - math.exp(-t / T)), rtol=1e-7)


def test_lag_settles_while_moving():
    """Closed loop with a slowly varying motor torque: |w - w_ideal| <= T max|dw_ideal/dt| + tol."""
    d, parts = build_rig()
    arm, s = parts["arm"], parts["sensor"]
    sim = make_simulator(d, accuracy=1e-7, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    th = arm.static_equilibrium_motor_positions(Q)
    arm.set_state(ctx, Q, np.zeros(7), th, np.zeros(7))
    d.GetInputPort("f").FixValue(ctx, [])
    d.GetInputPort("u").FixValue(ctx, arm.ports["joint_torque"].Eval(arm.transmission.GetMyContextFromRoot(ctx)) + 2.0)
    sc = s.GetMyContextFromRoot(ctx)
    s.set_wrench(sc, s.GetOutputPort("wrench_S_ideal").Eval(sc))
    T = s.params.time_constant
    prev, errs, rates = None, [], []
    for k in range(1, 61):
        sim.AdvanceTo(k * 1e-3)
        wi = s.GetOutputPort("wrench_S_ideal").Eval(sc).copy()
        errs.append(np.abs(s.GetOutputPort("wrench_S").Eval(sc) - wi))
        if prev is not None:
            rates.append(np.abs(wi - prev) / 1e-3)
        prev = wi
    pl = arm.plant.GetMyContextFromRoot(ctx)
    assert np.linalg.norm(arm.plant.GetVelocities(pl)) > 0.05  # it moves
    assert np.max(errs[5:]) <= 2.0 * T * np.max(rates) + 1e-3


def test_noise_is_seeded_and_held():
    d, parts = build_rig(ForceSensorParams(noise_std_force=0.5, noise_std_torque=0.05, seed=7))
    s = parts["sensor"]
    ks = np.arange(2000)
    n = np.array([s.noise_sample(k) for k in ks])
    assert np.std(n[:, :3]) == pytest.approx(0.5, rel=0.05)
    assert np.std(n[:, 3:]) == pytest.approx(0.05, rel=0.05)
    np.testing.assert_array_equal(n[3], s.noise_sample(3))
    other = WristForceTorqueSensor(parts["arm"].plant, params=ForceSensorParams(noise_std_force=0.5, seed=8))
    assert not np.allclose(other.noise_sample(3)[:3], n[3, :3])
    sc = s.CreateDefaultContext()
    s.GetInputPort("reaction_forces").FixValue(sc, [SpatialForce(np.zeros(3), np.zeros(3))] * parts["arm"].plant.num_joints())
    sim = make_simulator(s, context=sc, accuracy=1e-6, max_step_size=1e-3)
    sim.AdvanceTo(0.0025)  # updates at 0, 1, 2 ms: holds sample 2
    np.testing.assert_allclose(s.GetOutputPort("wrench_S").Eval(sc), s.noise_sample(2), atol=1e-12)


@pytest.mark.parametrize("kw,match", [
    (dict(bandwidth_hz=0.0), "bandwidth_hz"),
    (dict(bandwidth_hz=float("nan")), "bandwidth_hz"),
    (dict(noise_std_force=-1.0), "noise_std_force"),
    (dict(noise_std_torque=-0.1), "noise_std_torque"),
    (dict(noise_rate_hz=0.0), "noise_rate_hz"),
    (dict(seed=-1), "seed"),
    (dict(seed=1.5), "seed"),
])
def test_bad_params(kw, match):
    with pytest.raises(ValueError, match=match):
        ForceSensorParams(**kw)


def test_bad_joint(rig):
    plant = rig[1]["arm"].plant
    with pytest.raises(ValueError, match="joint_name"):
        WristForceTorqueSensor(plant, joint_name="nope")
    with pytest.raises(ValueError, match="joint_name"):
        WristForceTorqueSensor(plant, joint_name="joint3")
    with pytest.raises(ValueError, match="params"):
        WristForceTorqueSensor(plant, params=1.0)


def test_non_finite_reaction_raises(rig):
    plant = rig[1]["arm"].plant
    s = WristForceTorqueSensor(plant)
    ctx = s.CreateDefaultContext()
    rf = [SpatialForce(np.full(3, np.nan), np.zeros(3))] * plant.num_joints()
    s.GetInputPort("reaction_forces").FixValue(ctx, rf)
    with pytest.raises(RuntimeError, match="non-finite"):
        s.EvalTimeDerivatives(ctx)


def test_white_noise_model_of_a_held_noise():
    """A sample held for m = 1 / (rate period) consumer periods has m times the low-frequency
    power of white noise of its std at the consumer's period: std x sqrt(m); a noise at or above
    the consumer's rate is white there with its own std. Cross-check: the mean of m-sample
    blocks of the held noise has the same variance as that of white noise of std x sqrt(m)."""
    p = ForceSensorParams(noise_std_force=0.5, noise_std_torque=0.05, noise_rate_hz=250.0)
    sF, sM = p.white_noise_std(1e-3)
    assert (sF, sM) == pytest.approx((1.0, 0.1))
    assert ForceSensorParams(noise_std_force=0.5, noise_rate_hz=1000.0).white_noise_std(1e-3) == (0.5, 0.0)
    assert ForceSensorParams(noise_std_force=0.5, noise_rate_hz=4000.0).white_noise_std(1e-3) == (0.5, 0.0)
    rng = np.random.default_rng(0)
    held = np.repeat(rng.standard_normal(200000) * 0.5, 4)          # 250 Hz held, sampled at 1 kHz
    block = held.reshape(-1, 64).mean(axis=1)                        # a 64 ms average (low frequencies)
    white = (rng.standard_normal(held.size) * sF).reshape(-1, 64).mean(axis=1)
    assert block.std() == pytest.approx(white.std(), rel=0.03)
    with pytest.raises(ValueError, match="period"):
        p.white_noise_std(0.0)
