"""CartesianImpedanceController (88): static equilibrium at the desired pose with gravity, static
compliance K_x^-1 + J K_J^-1 J^T, qbar/gbar closed forms, parameter checks."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.dribbling.observer_study import Q02
from systems.common.simulation import make_simulator
from systems.control import CartesianImpedanceController, ImpedanceParams, pose_vector
from systems.disturbances import WrenchPulse
from systems.elastic.arm import LWR_JOINT_STIFFNESS, ElasticJointArm, lwr_arm_params

N = 7
Q3 = np.array([0.4, 0.9, -0.3, 1.1, 0.2, 0.9, -0.2])
Q4 = np.array([-0.5, 0.7, 0.4, 1.6, -0.3, 0.6, 0.3])


@pytest.fixture(scope="module")
def ctrl():
    return CartesianImpedanceController(lwr_arm_params())


def _closed_loop(q_d, wrench_EE=None):
    params = lwr_arm_params()
    b = DiagramBuilder()
    arm = ElasticJointArm(params, builder=b)
    c = b.AddSystem(CartesianImpedanceController(params))
    p_d, R_d = c.ee_pose(q_d)
    b.Connect(b.AddSystem(ConstantVectorSource(pose_vector(p_d, R_d))).get_output_port(), c.GetInputPort("desired_pose"))
    b.Connect(b.AddSystem(ConstantVectorSource(np.zeros(6))).get_output_port(), c.GetInputPort("desired_velocity"))
    b.Connect(arm.ports["motor_state"], c.GetInputPort("motor_state"))
    b.Connect(c.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    if wrench_EE is not None:
        pul = b.AddSystem(WrenchPulse(arm.plant, "hand", wrench_EE, (0.0, 1e9)))
        b.Connect(arm.plant.get_body_poses_output_port(), pul.GetInputPort("body_poses"))
        b.Connect(pul.GetOutputPort("spatial_forces"), arm.ports["external_spatial_force"])
    return b.Build(), arm, c, (p_d, R_d)


def _ee(arm, ctx):
    pc = arm.plant.GetMyContextFromRoot(ctx)
    X = arm.plant.EvalBodyPoseInWorld(pc, arm.plant.GetBodyByName("hand"))
    return X.translation(), X.rotation().matrix(), arm.plant.GetPositions(pc)


def test_ports_and_defaults(ctrl):
    assert ctrl.GetInputPort("motor_state").size() == 14
    assert ctrl.GetInputPort("desired_pose").size() == 12
    assert ctrl.GetInputPort("desired_velocity").size() == 6
    assert ctrl.GetOutputPort("motor_torque").size() == 7
    np.testing.assert_allclose(np.diag(ctrl.stiffness), [1500, 1500, 1500, 200, 200, 200])
    D = ctrl.damping
    np.testing.assert_allclose(D, D.T)
    np.testing.assert_allclose(np.diag(D), 2 * 0.7 * np.sqrt(np.diag(ctrl.stiffness) * np.array([8.0] * 3 + [0.3] * 3)))
    assert not ctrl.HasDirectFeedthrough(0, 0)


@pytest.mark.parametrize("q", [Q02, Q3])
def test_static_equivalent_and_gravity_compensation(ctrl, q):
    """At the static equilibrium theta(q) = q + K_J^-1 g(q): qbar = q, u = g(q) at the desired pose."""
    g = ctrl.gravity(q)
    theta = q + g / np.array(LWR_JOINT_STIFFNESS)
    qbar, gbar, it = ctrl.static_equivalent(theta)
    np.testing.assert_allclose(qbar, q, atol=1e-11)
    assert it <= 8
    p, R = ctrl.ee_pose(q)
    u, _ = ctrl.control(theta, np.zeros(N), pose_vector(p, R), np.zeros(6))
    np.testing.assert_allclose(u, g, atol=1e-8)
    # a 1 cm desired offset gives u - g = -J^T K_x dx (static, zero velocity)
    u2, _ = ctrl.control(theta, np.zeros(N), pose_vector(p + [0.01, 0, 0], R), np.zeros(6))
    np.testing.assert_allclose(u2 - g, -ctrl.jacobian(q).T @ (ctrl.stiffness @ [-0.01, 0, 0, 0, 0, 0]), atol=1e-8)


@pytest.mark.parametrize("q_d", [Q02, Q4])
def test_holds_desired_pose_with_gravity(q_d):
    """Start 0.05-0.1 rad away from q_d (motors at that pose's static equilibrium): after settling
    the hand is at the desired pose (position < 1 mm, orientation < 2 mrad)."""
    d, arm, c, (p_d, R_d) = _closed_loop(q_d)
    sim = make_simulator(d, accuracy=1e-5, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    q0 = q_d + np.array([0.05, -0.08, 0.1, 0.06, -0.1, 0.08, 0.05])
    arm.set_state(ctx, q0, np.zeros(N), arm.static_equilibrium_motor_positions(q0), np.zeros(N))
    sim.AdvanceTo(2.0)
    p, R, q = _ee(arm, ctx)
    assert np.linalg.norm(p - p_d) < 1e-3
    ang = np.arccos(np.clip((np.trace(R_d.T @ R) - 1) / 2, -1, 1))
    assert ang < 2e-3


def test_static_compliance_arm_plus_joints():
    """A constant push F at the EE origin: the static deflection is (K_x^-1 + J K_J^-1 J^T) F
    (translational part; the rotation block and gravity-stiffness terms are second order)."""
    F_W = np.array([10.0, -15.0, 20.0])
    q_d = Q02
    c = CartesianImpedanceController(lwr_arm_params())
    p_d, R_d = c.ee_pose(q_d)
    F_E = R_d.T @ F_W  # pulse is given in {EE}; the hand barely rotates
    d, arm, c, _ = _closed_loop(q_d, wrench_EE=np.concatenate([F_E, np.zeros(3)]))
    sim = make_simulator(d, accuracy=1e-5, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    arm.set_state(ctx, q_d, np.zeros(N), arm.static_equilibrium_motor_positions(q_d), np.zeros(N))
    sim.AdvanceTo(2.0)
    p, R, q = _ee(arm, ctx)
    J = c.jacobian(q_d)
    C = np.linalg.inv(c.stiffness) + J @ np.diag(1.0 / np.array(LWR_JOINT_STIFFNESS)) @ J.T
    # the push is applied in the (slightly rotated) hand frame: use its actual world direction
    F_act = R @ F_E
    expected = (C @ np.concatenate([F_act, np.zeros(3)]))[:3]
    dx = p - p_d
    assert np.linalg.norm(dx - expected) < 0.05 * np.linalg.norm(expected)
    # the joint compliance is a visible part of it
    assert np.linalg.norm((J @ np.diag(1.0 / np.array(LWR_JOINT_STIFFNESS)) @ J.T)[:3, :3] @ F_act) > 0.02 * np.linalg.norm(dx)


@pytest.mark.parametrize("kw,match", [
    (dict(K_x=(1500, 1500, 1500, 200, 200, -1)), "K_x"),
    (dict(K_x=np.triu(np.ones((6, 6))) + 5 * np.eye(6)), "K_x"),
    (dict(K_x=(1.0, 2.0)), "K_x"),
    (dict(D_x=(10, 10, 10, 1, 1, 0)), "D_x"),
    (dict(D_x=np.triu(np.ones((6, 6))) + np.eye(6)), "D_x"),
    (dict(damping_ratio=0.0), "damping_ratio"),
    (dict(nominal_mass=0.0), "nominal_mass"),
    (dict(nominal_inertia=-1.0), "nominal_inertia"),
    (dict(nullspace_damping=-1.0), "nullspace_damping"),
    (dict(period=0.0), "period"),
    (dict(static_iterations=0), "static_iterations"),
])
def test_bad_params(kw, match):
    with pytest.raises(ValueError, match=match):
        ImpedanceParams(**kw)


def test_bad_constructor_args():
    with pytest.raises(ValueError, match="arm_params"):
        CartesianImpedanceController(1.0)
    with pytest.raises(ValueError, match="params"):
        CartesianImpedanceController(lwr_arm_params(), 1.0)
    with pytest.raises(ValueError, match="ee_body"):
        CartesianImpedanceController(lwr_arm_params(), ee_body="nope")


def test_pseudo_inverse_equals_svd_pinv(ctrl):
    """J^T (J J^T)^+ from the 6 x 6 eigen-decomposition against numpy's SVD pinv (rcond 1e-6),
    at regular poses and at the stretched singular pose (rank 5), where the cut matters."""
    from systems.control.impedance import quaternion_vector_part

    for q in (Q3, Q4, np.zeros(N)):
        J = ctrl.jacobian(q)
        ref = np.linalg.pinv(J, rcond=1e-6)
        np.testing.assert_allclose(ctrl.pseudo_inverse(J), ref, atol=1e-9 * np.abs(ref).max())
    assert np.linalg.matrix_rank(ctrl.jacobian(np.zeros(N)), tol=1e-9) < 6
    # Shepperd's four branches against the rotation's own quaternion
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    rng = np.random.default_rng(0)
    for q in [*rng.normal(size=(20, 4)), [1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-0.1, 0.9, 0.3, 0.2]]:
        q = np.asarray(q, float) / np.linalg.norm(q)
        q = q if q[0] >= 0 else -q
        eps = quaternion_vector_part(RotationMatrix(Quaternion(q)).matrix())
        if q[0] > 1e-12:
            np.testing.assert_allclose(eps, q[1:], atol=1e-12)
        else:   # eta = 0: eps is defined up to its sign
            assert min(np.abs(eps - q[1:]).max(), np.abs(eps + q[1:]).max()) < 1e-12
