"""effective_hand_stiffness: the static closed-loop stiffness of ESP+ at the hand, checked
against a static push on the simulated arm (issue 10, item 3)."""
import dataclasses

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantValueSource, ConstantVectorSource

from systems.common.simulation import make_simulator
from systems.elastic.arm import ElasticJointArm, hasy_arm_params, hasy_springs, lwr_arm_params
from systems.elastic.esp import PAPER_K_P, EspController
from systems.elastic.hand_stiffness import HAND_TIP_H, HandStiffnessModel, effective_hand_stiffness
from systems.elastic.trajectory import ConstantTrajectory, DesiredTrajectorySource

Q = np.array([0.0, 0.5, 0.0, 1.2, 0.0])


def _static_push(sigma_deg, force_W, *, know_external_torque=True, duration=5.0):
    """Displacement of the hand tip when ESP+ holds Q and a constant force pushes the tip."""
    params = hasy_arm_params(sigma_deg=sigma_deg)
    b = DiagramBuilder()
    arm = ElasticJointArm(params, builder=b)
    plant = arm.plant
    ctrl = b.AddSystem(EspController(arm, "esp+", K_P=np.array(PAPER_K_P), derivatives="stencil",
                                     external_torque_input=know_external_torque))
    src = b.AddSystem(DesiredTrajectorySource(ConstantTrajectory(Q)))
    b.Connect(src.get_output_port(), ctrl.GetInputPort("desired_trajectory"))
    b.Connect(arm.ports["link_state"], ctrl.GetInputPort("link_state"))
    b.Connect(arm.ports["motor_state"], ctrl.GetInputPort("motor_state"))
    b.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    hand = plant.GetBodyByName("hand")
    f = ExternallyAppliedSpatialForce()
    f.body_index = hand.index()
    f.p_BoBq_B = np.array(HAND_TIP_H)
    f.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force_W, float))
    push = b.AddSystem(ConstantValueSource(AbstractValue.Make([f])))
    b.Connect(push.get_output_port(), arm.ports["external_spatial_force"])
    model = HandStiffnessModel(params, PAPER_K_P)
    before = model.at(Q, sigma_deg)
    if know_external_torque:   # the torque the push exerts at Q (known to the controller)
        ext = b.AddSystem(ConstantVectorSource(before.jacobian.T @ np.asarray(force_W, float)))
        b.Connect(ext.get_output_port(), ctrl.GetInputPort("external_torque"))
    sim = make_simulator(b.Build(), accuracy=1e-8, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    arm.set_state(ctx, Q, np.zeros(5), arm.static_equilibrium_motor_positions(Q), np.zeros(5))
    sim.AdvanceTo(duration)
    q_end = plant.GetPositions(plant.GetMyContextFromRoot(ctx))
    v_end = plant.GetVelocities(plant.GetMyContextFromRoot(ctx))
    assert np.max(np.abs(v_end)) < 1e-4, "the push did not come to rest"
    return model.at(q_end, sigma_deg).point_W - before.point_W, before


@pytest.mark.parametrize("sigma_deg", [0.0, 10.0])
def test_static_push_gives_the_predicted_deflection(sigma_deg):
    F = np.array([0.0, 0.0, 0.3])
    dx, pred = _static_push(sigma_deg, F)
    # the vertical push moves the tip by C_x F: vertically 1 / K_eff per newton, to 2 %
    assert dx[2] == pytest.approx(F[2] / pred.K_eff, rel=0.02)
    np.testing.assert_allclose(dx, pred.deflection(F), atol=0.02 * np.linalg.norm(pred.deflection(F)))


def test_unknown_external_torque_softens_the_loop():
    """With tau_ext = 0 assumed (footnote 13) the model's qddot = -M^-1 tau_ext shifts the
    equilibrium: the same push deflects the hand more than the series stiffness predicts."""
    F = np.array([0.0, 0.0, 0.3])
    dx, pred = _static_push(0.0, F, know_external_torque=False)
    assert dx[2] > 1.15 * F[2] / pred.K_eff


def test_series_stiffness_closed_forms():
    params = hasy_arm_params()
    K_P = np.array(PAPER_K_P)
    h = effective_hand_stiffness(params, Q, 0.0, K_P)
    kappa0 = np.array([s.stiffness(0.0) for s in hasy_springs(0.0)])
    np.testing.assert_allclose(h.spring_stiffness, kappa0)
    np.testing.assert_allclose(h.C_joint, np.diag(1 / K_P + 1 / kappa0))
    assert float(h) == h.K_eff
    # a much stiffer motor side leaves the springs alone: K_eff approaches the springs' value
    stiff_motor = effective_hand_stiffness(params, Q, 0.0, 1e9)
    springs_only = 1.0 / (h.jacobian @ np.diag(1 / kappa0) @ h.jacobian.T)[2, 2]
    assert float(stiff_motor) == pytest.approx(springs_only, rel=1e-6)
    # the stiffness grows with the setting sigma, and with load on the progressive springs
    values = [float(effective_hand_stiffness(params, Q, s, K_P)) for s in (0.0, 2.5, 5.0, 10.0)]
    assert np.all(np.diff(values) > 0)
    assert float(effective_hand_stiffness(params, Q, 0.0, K_P, load_W=[0, 0, 20.0])) > values[0]
    # None takes the ArmParams' own springs (medium = 5 deg)
    assert float(effective_hand_stiffness(params, Q, None, K_P)) == pytest.approx(values[2])


def _series_push(model, q, sigma_deg, K_P, force_W, load_W=np.zeros(3)):
    """Hand-point displacement when the force ``force_W`` is added to ``load_W`` already acting
    at the point in the configuration ``q``, from forward kinematics alone: the Jacobian by
    central differences of the point's position, the joint deflection K_P^-1 tau + psi^-1(tau)
    of the motor side and the springs in series (psi^-1 of each spring, not its stiffness), and
    the displacement as a central difference of the point's position over load_W +- force_W
    (second-order terms cancel; the torque J^T F at q, as in the model: no geometric stiffness)."""
    h = 1e-6
    J = np.column_stack([(model.at(q + h * e, sigma_deg).point_W - model.at(q - h * e, sigma_deg).point_W) / (2 * h)
                         for e in np.eye(q.size)])
    springs = hasy_springs(sigma_deg, q.size)

    def deflection(f):
        tau = J.T @ f
        return tau / K_P + np.array([s.inverse(t) for s, t in zip(springs, tau)])

    q0 = deflection(load_W)
    return 0.5 * (model.at(q + deflection(load_W + force_W) - q0, sigma_deg).point_W
                  - model.at(q + deflection(load_W - force_W) - q0, sigma_deg).point_W), J


@pytest.mark.parametrize("sigma_deg", [0.0, 10.0])
def test_cartesian_compliance_against_the_series_springs_and_forward_kinematics(sigma_deg):
    """C_x = J C_q J^T and K_eff = 1 / C_x[2, 2] against an independent route (``_series_push``):
    a small push (0.02 N) in each direction moves the point by C_x F to 1e-5 of |C_x F|, a
    vertical push by F / K_eff vertically; J against central differences of the position."""
    params = hasy_arm_params()
    K_P = np.array(PAPER_K_P)
    model = HandStiffnessModel(params, K_P)
    h = model.at(Q, sigma_deg)
    for axis in range(3):
        F = 0.02 * np.eye(3)[axis]
        dx, J = _series_push(model, Q, sigma_deg, K_P, F)
        np.testing.assert_allclose(h.jacobian, J, atol=1e-8)
        np.testing.assert_allclose(h.deflection(F), dx, rtol=0, atol=1e-5 * np.linalg.norm(dx))
        if axis == 2:
            assert dx[2] == pytest.approx(F[2] / h.K_eff, rel=1e-5)
    np.testing.assert_allclose(h.K_cartesian @ h.C_cartesian, np.eye(3), atol=1e-9)
    # linearised at a 20 N load on the progressive springs: stiffer, and the same route agrees
    load = np.array([0.0, 0.0, 20.0])
    hl = model.at(Q, sigma_deg, load_W=load)
    dx, _ = _series_push(model, Q, sigma_deg, K_P, np.array([0.0, 0.0, 0.02]), load)
    assert dx[2] == pytest.approx(0.02 / hl.K_eff, rel=1e-6)
    assert hl.K_eff > 1.01 * h.K_eff


def test_another_point_body_and_arm():
    """The same independent route for a point on the forearm and for the 7-DoF LWR-class arm with
    HASy springs (seven of them) at sigma = 5 deg: the vertical push gives F / K_eff."""
    K_P = np.array(PAPER_K_P)
    point, body = (0.0, 0.0, -0.1), "forearm"
    h = effective_hand_stiffness(hasy_arm_params(), Q, 0.0, K_P, point_H=point, body=body)
    dx, _ = _series_push(HandStiffnessModel(hasy_arm_params(), K_P, point_H=point, body=body), Q, 0.0, K_P,
                         np.array([0.0, 0.0, 0.02]))
    assert dx[2] == pytest.approx(0.02 / h.K_eff, rel=1e-5)
    assert h.K_eff > 1.2 * float(effective_hand_stiffness(hasy_arm_params(), Q, 0.0, K_P))   # nearer the shoulder
    q7 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.6, 0.0])
    h7 = effective_hand_stiffness(lwr_arm_params(), q7, 5.0, 1000.0)
    assert h7.spring_stiffness.shape == (7,)
    dx, _ = _series_push(HandStiffnessModel(lwr_arm_params(), 1000.0), q7, 5.0, 1000.0, np.array([0.0, 0.0, 0.02]))
    assert dx[2] == pytest.approx(0.02 / h7.K_eff, rel=1e-5)


def test_a_point_that_cannot_move_vertically_is_refused():
    """With every joint at 0 the HASy arm hangs straight: the tip's vertical row of J is zero, so
    C_x[2, 2] = 0 and no vertical stiffness exists."""
    model = HandStiffnessModel(hasy_arm_params(), PAPER_K_P)
    for K_P in (PAPER_K_P, 1000.0):      # bent at the shoulder only: the tip moves in two directions
        planar = HandStiffnessModel(hasy_arm_params(), K_P).at(np.array([0.0, 0.5, 0.0, 0.0, 0.0]), 0.0)
        assert np.isfinite(planar.K_eff) and np.linalg.matrix_rank(planar.jacobian) == 2
        assert planar.K_cartesian.shape == (3, 3) and np.all(np.isinf(planar.K_cartesian))   # no K_x
    assert np.all(np.isfinite(model.at(Q, 0.0).K_cartesian))
    with pytest.raises(ValueError, match=r"^the hand point cannot move vertically at q = \[0.0, 0.0"):
        model.at(np.zeros(5), 0.0)


@pytest.mark.parametrize("kwargs, match", [
    (dict(sigma_deg=-1.0), "^sigma_deg"), (dict(sigma_deg=10.5), "^sigma_deg"),
    (dict(q=np.zeros(4)), "^q = "), (dict(K_P=-1.0), "^K_P "), (dict(load_W=[0, 1]), "^load_W = "),
    (dict(arm_params=None), "^arm_params = None must be an ArmParams"), (dict(point_H=(0.0, 0.1)), "^point_H = "),
    (dict(point_H=(0.0, 0.0, np.nan)), "^point_H = "), (dict(body="nope"), "^body = 'nope' is not a body of"),
    (dict(arm_params=dataclasses.replace(hasy_arm_params(), model="lwr3_7dof.urdf")),
     "^model 'lwr3_7dof.urdf' has 7 joints, ArmParams 5"),
])
def test_bad_input(kwargs, match):
    args = dict(arm_params=hasy_arm_params(), q=Q, sigma_deg=0.0, K_P=PAPER_K_P) | kwargs
    with pytest.raises(ValueError, match=match):
        effective_hand_stiffness(**args)
