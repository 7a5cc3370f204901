"""ElasticJointArm, eqs. (1)-(2): residuals, energy conservation, saturation, model data."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.common.simulation import make_simulator
from systems.elastic.arm import HASY_TORQUE_LIMITS, ArmParams, ElasticJointArm, hasy_arm_params
from systems.elastic.springs import LinearSpring, floating_spring_joint

Q = np.array([0.2, 0.8, -0.3, 0.9, 0.1])


@pytest.fixture(scope="module")
def arm():
    return ElasticJointArm(hasy_arm_params("medium"))


def test_ports(arm):
    d = arm.diagram
    assert d.GetInputPort("motor_torque").size() == 5
    assert d.GetOutputPort("link_state").size() == 10
    assert d.GetOutputPort("motor_state").size() == 10
    assert d.GetOutputPort("joint_torque").size() == 5
    assert d.GetInputPort("external_generalized_force").size() == 5


def test_joint1_inertia_spans_fig4(arm):
    ctx = arm.plant.CreateDefaultContext()
    M_low, _, _ = arm.link_dynamics_terms(ctx, np.zeros(5), np.zeros(5))
    M_high, _, _ = arm.link_dynamics_terms(ctx, [0, np.pi / 2, 0, 0, 0], np.zeros(5))
    assert M_low[0, 0] == pytest.approx(0.01, abs=0.002)
    assert M_high[0, 0] == pytest.approx(1.1, abs=0.02)


def test_derivatives_satisfy_eqs_1_and_2(arm):
    rng = np.random.default_rng(3)
    d = arm.diagram
    ctx = d.CreateDefaultContext()
    pc = arm.plant.CreateDefaultContext()
    springs = arm.params.springs
    B = arm.params.vector("B")
    for _ in range(3):
        q, qd = Q + 0.2 * rng.normal(size=5), rng.normal(size=5)
        th, thd = q + 0.05 * rng.normal(size=5), rng.normal(size=5)
        u = rng.uniform(-3, 3, size=5)
        arm.set_state(ctx, q, qd, th, thd)
        d.GetInputPort("motor_torque").FixValue(ctx, u)
        xdot = d.EvalTimeDerivatives(ctx).CopyToVector()
        # Continuous state order: plant [q, v] then transmission [theta, thetadot].
        qdd, thdd = xdot[5:10], xdot[15:20]
        M, Cv, g = arm.link_dynamics_terms(pc, q, qd)
        psi = np.array([s.torque(p) for s, p in zip(springs, th - q)])
        np.testing.assert_allclose(M @ qdd + Cv, -g + psi, atol=1e-9)          # (1)
        np.testing.assert_allclose(B * thdd + psi, u, atol=1e-9)               # (2)


def test_energy_is_conserved_without_input(arm):
    """u = 0, no damping: link kinetic + gravity + spring potential + motor kinetic energy."""
    sim = make_simulator(arm.diagram, accuracy=1e-9, integration_scheme="runge_kutta5")
    ctx = sim.get_mutable_context()
    arm.diagram.GetInputPort("motor_torque").FixValue(ctx, np.zeros(5))
    arm.set_state(ctx, Q, np.array([0.5, -0.3, 0.2, 0.4, 1.0]), Q + 0.05, np.zeros(5))
    pc = arm.plant.GetMyContextFromRoot(ctx)
    tc = arm.transmission.GetMyContextFromRoot(ctx)
    B = arm.params.vector("B")

    def energy():
        x = tc.get_continuous_state_vector().CopyToVector()
        q = arm.plant.GetPositions(pc, arm.arm_instance)
        Us = sum(s.potential(p) for s, p in zip(arm.params.springs, x[:5] - q))
        return arm.plant.CalcKineticEnergy(pc) + arm.plant.CalcPotentialEnergy(pc) + Us + 0.5 * B @ x[5:] ** 2

    E0 = energy()
    sim.AdvanceTo(0.5)
    assert energy() == pytest.approx(E0, abs=1e-6 * max(1.0, abs(E0)))
    assert np.linalg.norm(arm.ports["link_state"].Eval(ctx)[:5] - Q) > 1e-3  # it moved


def test_saturation_and_equilibrium(arm):
    ctx = arm.diagram.CreateDefaultContext()
    th = arm.static_equilibrium_motor_positions(Q)
    arm.set_state(ctx, Q, np.zeros(5), th, np.zeros(5))
    arm.diagram.GetInputPort("motor_torque").FixValue(ctx, 100.0 * np.ones(5))
    np.testing.assert_allclose(arm.ports["applied_motor_torque"].Eval(ctx), HASY_TORQUE_LIMITS)
    arm.diagram.GetInputPort("motor_torque").FixValue(ctx, arm.ports["joint_torque"].Eval(ctx))
    np.testing.assert_allclose(arm.diagram.EvalTimeDerivatives(ctx).CopyToVector(), 0.0, atol=1e-9)


def test_builder_mode_and_damping():
    """Inside a caller's builder, with joint damping: the damping torque appears in joint_torque."""
    params = ArmParams(springs=(LinearSpring(100.0),) * 4 + (floating_spring_joint(2.0),), B=(0.3,) * 5,
                       joint_damping=2.0)
    builder = DiagramBuilder()
    arm = ElasticJointArm(params, builder=builder)
    src = builder.AddSystem(ConstantVectorSource(np.zeros(5)))
    builder.Connect(src.get_output_port(), arm.ports["motor_torque"])
    d = builder.Build()
    ctx = d.CreateDefaultContext()
    arm.set_state(ctx, np.zeros(5), np.ones(5), np.zeros(5), np.zeros(5))
    tau = arm.ports["joint_torque"].Eval(arm.transmission.GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(tau, -2.0 * np.ones(5))


@pytest.mark.parametrize("kw,match", [
    (dict(springs=()), "springs"),
    (dict(springs=(1.0,) * 5), "SpringCharacteristic"),
    (dict(B=(0.3, 0.3, 0.0, 0.3, 0.3)), "B"),
    (dict(B=(0.3, 0.3)), "B"),
    (dict(joint_damping=-1.0), "joint_damping"),
    (dict(torque_limits=(0.0,) * 5), "torque_limits"),
])
def test_bad_params(kw, match):
    base = dict(springs=(LinearSpring(100.0),) * 5, B=(0.3,) * 5)
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        ArmParams(**base)


def test_bad_stiffness_and_model_mismatch():
    with pytest.raises(ValueError, match="stiffness"):
        hasy_arm_params("wobbly")
    with pytest.raises(ValueError, match="joints"):
        ElasticJointArm(ArmParams(springs=(LinearSpring(1.0),) * 3, B=(1.0,) * 3))


def test_model_loading_never_reaches_drake_models():
    """The project's parser works with DRAKE_ALLOW_NETWORK=none and knows no remote package."""
    import os

    from pydrake.multibody.plant import MultibodyPlant

    from systems.common.models import make_parser

    assert os.environ["DRAKE_ALLOW_NETWORK"] == "none"
    parser = make_parser(MultibodyPlant(0.0))
    assert os.environ["DRAKE_ALLOW_NETWORK"] == "none"
    assert not parser.package_map().Contains("drake_models")
    assert parser.package_map().Contains("compliant_manipulation")
