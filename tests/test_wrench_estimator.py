"""ContactWrenchEstimator (79)-(83): recovers a known wrench with the true acceleration and with
the observer; model error; (83)."""
import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from systems.sensing import ContactWrenchEstimator, HandLoad
from tests._arm_rig import Q, build_rig, hand_com, hand_force, hand_mass

N = 7


@pytest.fixture(scope="module")
def rig():
    return build_rig()


@pytest.fixture(scope="module")
def est():
    return ContactWrenchEstimator()


def test_default_load_from_urdf(est):
    assert est.load.mass == pytest.approx(hand_mass())
    np.testing.assert_allclose(est.load.com_vector, hand_com(), atol=1e-6)


def test_recovers_known_wrench_with_true_acceleration(rig, est):
    d, parts = rig
    arm, s = parts["arm"], parts["sensor"]
    plant = arm.plant
    rng = np.random.default_rng(4)
    ctx = d.CreateDefaultContext()
    hand = plant.GetBodyByName("hand")
    for _ in range(3):
        q, v = Q + 0.2 * rng.normal(size=N), rng.normal(size=N)
        arm.set_state(ctx, q, v, q + 0.01 * rng.normal(size=N), rng.normal(size=N))
        d.GetInputPort("u").FixValue(ctx, rng.uniform(-10, 10, N))
        f_E, m_E = 10 * rng.normal(size=3), rng.normal(size=3)        # in {EE}, about the EE origin
        pc = plant.GetMyContextFromRoot(ctx)
        R = plant.EvalBodyPoseInWorld(pc, hand).rotation().matrix()
        d.GetInputPort("f").FixValue(ctx, [hand_force(plant, R @ f_E, R @ m_E)])
        w = s.GetOutputPort("wrench_S_ideal").Eval(s.GetMyContextFromRoot(ctx))
        vdot = plant.get_generalized_acceleration_output_port().Eval(pc)
        F_hat, tau_hat, _ = est.estimate(w, q, v, vdot)
        np.testing.assert_allclose(F_hat, np.concatenate([f_E, m_E]), atol=1e-7)
        # (83): J^T F equals the generalized force of the applied spatial force
        J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, hand.body_frame(), np.zeros(3),
                                              plant.world_frame(), plant.world_frame())
        np.testing.assert_allclose(tau_hat, J.T @ np.concatenate([R @ m_E, R @ f_E]), atol=1e-7)


def test_static_no_contact_is_zero_and_model_error(rig, est):
    d, parts = rig
    arm, s = parts["arm"], parts["sensor"]
    ctx = d.CreateDefaultContext()
    arm.set_state(ctx, Q, np.zeros(N), arm.static_equilibrium_motor_positions(Q), np.zeros(N))
    w = s.GetOutputPort("wrench_S_ideal").Eval(s.GetMyContextFromRoot(ctx))
    F_hat, _, load = est.estimate(w, Q, np.zeros(N), np.zeros(N))
    np.testing.assert_allclose(F_hat, 0.0, atol=1e-9)
    np.testing.assert_allclose(load, w, atol=1e-9)
    # a 10 % heavier model mass: the estimate is off by -0.1 m g (in S), exactly
    L = est.load
    wrong = ContactWrenchEstimator(HandLoad(mass=1.1 * L.mass, com=L.com, inertia=L.inertia))
    F_w, _, _ = wrong.estimate(w, Q, np.zeros(N), np.zeros(N))
    np.testing.assert_allclose(F_w[:3], -0.1 * w[:3], atol=1e-9)


def test_with_observer_in_closed_loop():
    """Constant push on the moving arm: sensor (500 Hz lag) + observer (k_O = 50) + estimator
    recover the push within a fraction of its size once the lag and observer transients decay."""
    from diagrams.dribbling.observer_study import Q02, run_observer_study
    r = run_observer_study(q0=Q02, k_O=50.0, compensate=True, duration=0.03, pulse=(15.0, -5.0, 8.0, 0, 0, 0),
                           pulse_window=(0.005, 0.1))
    sel = r.t >= 0.015
    err = np.abs(r.wrench_error[sel, :3]).max(axis=0)
    assert np.abs(r.qddot[sel]).max() > 1.0  # the hand is accelerated by the push
    assert np.all(err < 0.25 * 15.0)
    # without compensation the observed acceleration misses the push's effect: larger error
    r0 = run_observer_study(q0=Q02, k_O=50.0, compensate=False, duration=0.03, pulse=(15.0, -5.0, 8.0, 0, 0, 0),
                            pulse_window=(0.005, 0.1))
    assert np.abs(r0.wrench_error[sel, :3]).mean() > np.abs(r.wrench_error[sel, :3]).mean()


@pytest.mark.parametrize("kw,match", [
    (dict(mass=0.0), "mass"), (dict(mass=-1.0), "mass"), (dict(com=(0.0, 0.0)), "com"),
    (dict(com=(0.0, np.nan, 0.0)), "com"), (dict(inertia=(1.0, 0.0)), "inertia"),
    (dict(inertia=tuple(np.diag([1.0, -1.0, 1.0]).ravel())), "inertia"),
    (dict(inertia=(1.0, 0.2, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)), "inertia"),
])
def test_bad_load(kw, match):
    base = dict(mass=0.66, com=(0.0, 0.0, 0.05), inertia=tuple(np.eye(3).ravel() * 1e-3))
    base.update(kw)
    with pytest.raises(ValueError, match=match):
        HandLoad(**base)


def test_bad_names():
    with pytest.raises(ValueError, match="ee_body"):
        ContactWrenchEstimator(ee_body="nope")
    with pytest.raises(ValueError, match="sensor_joint"):
        ContactWrenchEstimator(sensor_joint="nope")
    with pytest.raises(ValueError, match="sensor_joint"):
        ContactWrenchEstimator(sensor_joint="joint3")
    with pytest.raises(ValueError, match="load"):
        ContactWrenchEstimator(load=1.0)
