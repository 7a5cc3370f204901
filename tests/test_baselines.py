"""Baselines: Tomei motor PD (regulation with gravity), PD+ (rigid tracking law)."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.simulation import make_simulator
from systems.elastic.arm import ElasticJointArm, hasy_arm_params
from systems.elastic.baselines import PDPlus, TomeiMotorPD, spd_matrix
from systems.elastic.trajectory import ConstantTrajectory, DesiredTrajectorySource, SinusoidTrajectory

Q_D = np.array([0.3, 0.9, -0.2, 1.0, 0.2])


def _closed_loop(controller_factory, trajectory, stiffness="medium"):
    builder = DiagramBuilder()
    arm = ElasticJointArm(hasy_arm_params(stiffness), builder=builder)
    ctrl = builder.AddSystem(controller_factory(arm))
    src = builder.AddSystem(DesiredTrajectorySource(trajectory))
    builder.Connect(src.get_output_port(), ctrl.GetInputPort("desired_trajectory"))
    for name in ("motor_state", "link_state"):
        if ctrl.HasInputPort(name):
            builder.Connect(arm.ports[name], ctrl.GetInputPort(name))
    builder.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    log = LogVectorOutput(arm.ports["link_state"], builder, 1e-3)
    diagram = builder.Build()
    return arm, ctrl, diagram, log


def test_tomei_equilibrium_and_regulation():
    """The set-point theta_d holds the links at q_d under gravity, and from a 0.1 rad offset the
    loop converges to q_d (Tomei's static compensation leaves no steady-state error)."""
    arm, ctrl, diagram, log = _closed_loop(lambda a: TomeiMotorPD(a, K_P=200.0, K_D=10.0),
                                           ConstantTrajectory(Q_D))
    theta_d, g = ctrl.motor_setpoint(Q_D)
    np.testing.assert_allclose([s.torque(p) for s, p in zip(arm.params.springs, theta_d - Q_D)], g, atol=1e-9)
    np.testing.assert_allclose(ctrl.control(theta_d, np.zeros(5), Q_D), g, atol=1e-9)
    sim = make_simulator(diagram, accuracy=1e-6, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    arm.set_state(ctx, Q_D + 0.1, np.zeros(5), theta_d + 0.1, np.zeros(5))
    sim.AdvanceTo(8.0)
    q = log.FindLog(ctx).data()[:5, -1]
    np.testing.assert_allclose(q, Q_D, atol=2e-3)


def test_pd_plus_equals_inverse_dynamics_plus_pd():
    """PD+ torque against M qddot_d + C(q,qdot) qdot_d + g - K_P e - K_D edot built from the plant
    (C(q, qdot) qdot_d checked against the finite-difference definition via Mdot = C + C^T)."""
    arm = ElasticJointArm(hasy_arm_params("stiff"))
    pdp = PDPlus(arm, K_P=300.0, K_D=20.0)
    rng = np.random.default_rng(0)
    q, qd = Q_D + 0.1 * rng.normal(size=5), rng.normal(size=5)
    des = SinusoidTrajectory(Q_D, 0.2, 3.0).derivatives(0.4)
    u = pdp.control(q, qd, des)
    M, Cv, g = pdp.model.terms(q, qd)
    Cqd = pdp.model.coriolis(q, qd, des[1])
    np.testing.assert_allclose(u, M @ des[2] + Cqd + g - 300.0 * (q - des[0]) - 20.0 * (qd - des[1]), atol=1e-9)
    # Christoffel C: C(q, v) v equals the bias term, and Mdot = C + C^T along v.
    np.testing.assert_allclose(pdp.model.coriolis(q, qd, qd), Cv, atol=1e-10)
    h = 1e-6
    Mdot = (pdp.model.terms(q + h * qd, qd)[0] - pdp.model.terms(q - h * qd, qd)[0]) / (2 * h)
    C = np.column_stack([pdp.model.coriolis(q, qd, e) for e in np.eye(5)])
    np.testing.assert_allclose(Mdot, C + C.T, atol=1e-6)


@pytest.mark.parametrize("value,match", [
    (-1.0, "positive definite"), (np.ones(3), "entries"), (np.array([[1.0, 2.0], [0.0, 1.0]]), "symmetric"),
    (np.array([[1.0, 2.0], [2.0, 1.0]]), "positive definite"),
])
def test_gain_validation(value, match):
    n = 2 if np.ndim(value) == 2 else 5
    with pytest.raises(ValueError, match=match):
        spd_matrix("K_P", value, n)
