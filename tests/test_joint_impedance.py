"""Joint impedance control of the flexible-joint LWR (systems/control/joint_impedance.py): its
feed-forward is the rigid model's inverse dynamics, the arm rests exactly at q_d, and it tracks a
fast joint trajectory far better with the feed-forward than the PD alone."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from diagrams.catching.arm3d import READY_POSTURE
from systems.catching.catch_box import CatchBox3D, add_catch_box
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.control.joint_impedance import (
    JointImpedanceController,
    JointImpedanceParams,
    critical_damping,
    make_payload_plant,
)
from systems.elastic.arm import LWR_JOINT_STIFFNESS, LWR_MOTOR_INERTIA, ElasticJointArm, lwr_arm_params


def test_inverse_dynamics_is_m_a_plus_bias_plus_gravity_of_the_model_with_its_payload():
    box = CatchBox3D()
    ctrl = JointImpedanceController(lwr_arm_params(), payload=lambda p: add_catch_box(p, box))
    plant = make_payload_plant("lwr3_7dof.urdf", lambda p: add_catch_box(p, box))
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(1)
    q, v, a = rng.uniform(-1, 1, 7), rng.uniform(-2, 2, 7), rng.uniform(-5, 5, 7)
    plant.SetPositions(ctx, q)
    plant.SetVelocities(ctx, v)
    expected = plant.CalcMassMatrix(ctx) @ a + plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
    np.testing.assert_allclose(ctrl.inverse_dynamics(q, v, a), expected, rtol=1e-10, atol=1e-10)
    bare = JointImpedanceController(lwr_arm_params())
    # the box's 0.15 kg on the hand: the static torques differ
    assert np.abs(ctrl.inverse_dynamics(q, 0 * v, 0 * a) - bare.inverse_dynamics(q, 0 * v, 0 * a)).max() > 0.1


def test_default_damping_is_the_stated_ratio():
    p = JointImpedanceParams()
    np.testing.assert_allclose(p.damping, critical_damping(p.stiffness, LWR_JOINT_STIFFNESS, LWR_MOTOR_INERTIA),
                               rtol=0.02)


@pytest.mark.parametrize("kwargs, match", [
    (dict(stiffness=(1.0, -1.0)), r"JointImpedanceParams.stiffness\[1\]"),
    (dict(damping=(1.0,) * 3), "JointImpedanceParams.damping"),
    (dict(period=0.0), "JointImpedanceParams.period"),
    (dict(friction_feedforward=1), "JointImpedanceParams.friction_feedforward"),
])
def test_bad_gains_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        JointImpedanceParams(**kwargs)


def _track(traj, duration, feedforward: bool):
    """The elastic LWR under joint impedance following ``traj`` (q, its derivatives); with
    ``feedforward`` False the controller gets a_d = 0 and v_d = 0 (a motor PD on q_d with static
    gravity compensation only). Returns the max |q - q_d| per joint [rad]."""
    b = DiagramBuilder()
    arm = ElasticJointArm(lwr_arm_params(), builder=b)
    ctrl = b.AddSystem(JointImpedanceController(lwr_arm_params()))
    b.Connect(arm.ports["motor_state"], ctrl.GetInputPort("motor_state"))
    b.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    src = b.AddSystem(TrajectorySource(traj, output_derivative_order=2))
    demux = b.AddSystem(Demultiplexer([7, 7, 7]))
    b.Connect(src.get_output_port(), demux.get_input_port())
    b.Connect(demux.get_output_port(0), ctrl.GetInputPort("q_desired"))
    if feedforward:
        b.Connect(demux.get_output_port(1), ctrl.GetInputPort("v_desired"))
        b.Connect(demux.get_output_port(2), ctrl.GetInputPort("a_desired"))
    else:
        z = b.AddSystem(ConstantVectorSource(np.zeros(7)))
        b.Connect(z.get_output_port(), ctrl.GetInputPort("v_desired"))
        b.Connect(z.get_output_port(), ctrl.GetInputPort("a_desired"))
    log = b.AddSystem(VectorLogSink(14, 1e-3))
    b.Connect(arm.ports["link_state"], log.get_input_port())
    d = b.Build()
    sim = make_simulator(d, SimulatorSettings(accuracy=1e-4, max_step_size=1e-3))
    root = sim.get_mutable_context()
    q0 = traj.value(0.0).ravel()
    th0 = arm.static_equilibrium_motor_positions(q0)
    arm.set_state(root, q0, np.zeros(7), th0, np.zeros(7))
    ctrl.initialize(ctrl.GetMyMutableContextFromRoot(root), th0)
    sim.AdvanceTo(duration)
    L = log.FindLog(root)
    q = L.data()[:7].T
    qd = np.array([traj.value(t).ravel() for t in L.sample_times()])
    return np.abs(q - qd).max(axis=0)


def test_rests_exactly_at_q_desired_and_tracks_a_fast_motion_with_its_feed_forward():
    q0 = np.array(READY_POSTURE)
    rest = PiecewisePolynomial.ZeroOrderHold([0.0, 1.0], np.column_stack([q0, q0]))
    assert _track(rest, 0.2, True).max() < 1e-6        # static equilibrium with exact gravity compensation
    # a 0.3 s point-to-point move of 0.4 rad on every joint (peak 2.5 rad/s, 13 rad/s^2: P2-like)
    q1 = q0 + 0.4
    move = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        [0.0, 0.3, 0.6], np.column_stack([q0, q1, q1]), np.zeros(7), np.zeros(7))
    with_ff = _track(move, 0.6, True)
    without = _track(move, 0.6, False)
    assert with_ff.max() < 0.01                          # < 0.6 deg on every joint
    assert np.all(without > 5 * with_ff)
