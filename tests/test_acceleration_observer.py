"""AccelerationObserver (66): error dynamics (69)-(70), compensation (83), (76), closed loop."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.common.simulation import make_simulator
from systems.sensing import AccelerationObserver, AccelerationObserverParams
from tests._arm_rig import Q, build_rig

N = 7


def _observer_alone(obs, q, tau, e0, tau_ext_hat=None):
    ctx = obs.CreateDefaultContext()
    obs.GetInputPort("link_state").FixValue(ctx, np.concatenate([q, np.zeros(N)]))
    obs.GetInputPort("joint_torque").FixValue(ctx, tau)
    if tau_ext_hat is not None:
        obs.GetInputPort("tau_ext_estimate").FixValue(ctx, tau_ext_hat)
    obs.set_initial_velocity_estimate(ctx, e0)
    return ctx, Simulator(obs, ctx)


def test_ports():
    obs = AccelerationObserver()
    assert obs.GetInputPort("link_state").size() == 14
    assert obs.GetInputPort("joint_torque").size() == 7
    assert obs.GetInputPort("tau_ext_estimate").size() == 7
    assert obs.GetOutputPort("joint_acceleration").size() == 7
    assert obs.GetOutputPort("ee_acceleration").size() == 6
    assert not obs.HasDirectFeedthrough(0, 0) and not obs.HasDirectFeedthrough(2, 0)


def test_ideal_error_dynamics_discrete_and_closed_form():
    """Exact model, link at rest (tau = g(q), qddot = 0): e[k+1] = (M + h K)^-1 M e[k] exactly,
    and for a small period the solution of (69), e(t) = expm(-M^-1 K_O t) e0."""
    q = Q
    e0 = np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.05, 0.1])
    for h, tol in ((1e-3, 1e-12), (2e-6, None)):
        obs = AccelerationObserver(50.0, period=h)
        M, n = obs.model_terms(q, np.zeros(N))
        ctx, sim = _observer_alone(obs, q, n, e0)  # n = g(q) at rest
        K = 50.0 * np.eye(N)
        steps = 5 if tol else 500
        sim.AdvanceTo(steps * h - 0.5 * h)  # updates at 0 .. (steps-1) h
        e = ctx.get_discrete_state(0).get_value()[:N]
        if tol:
            ref = e0.copy()
            for _ in range(steps):
                ref = np.linalg.solve(M + h * K, M @ ref)
            np.testing.assert_allclose(e, ref, atol=tol)
            # qddot_hat = -M^-1 K e[k+1] (66) with qddot = 0
            np.testing.assert_allclose(obs.GetOutputPort("joint_acceleration").Eval(ctx), -np.linalg.solve(M, K @ e),
                                       rtol=1e-9, atol=1e-9)
        else:
            # exact flow of (69) through the symmetric form (71)-(73): M^-1 K = K^-1/2 S K^1/2
            # with S = K^1/2 M^-1 K^1/2 symmetric positive definite (K diagonal)
            ks = np.sqrt(np.diag(K))
            S = (ks[:, None] * np.linalg.inv(M)) * ks[None, :]
            lam_S, V = np.linalg.eigh(S)
            ref = (V @ (np.exp(-lam_S * steps * h) * (V.T @ (ks * e0)))) / ks
            lam = np.max(np.linalg.eigvals(np.linalg.solve(M, K)).real)
            assert lam * h < 0.1  # backward Euler within a few % of the exact flow
            np.testing.assert_allclose(e, ref, atol=0.05 * np.abs(e0).max())
            assert np.linalg.norm(e) < 0.9 * np.linalg.norm(e0)


@pytest.mark.parametrize("k_O", [50.0, (30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0)])
def test_steady_error_is_minus_KO_inverse_tau_ext(k_O):
    """Link at rest under tau_J + tau_ext = g: e -> -K_O^-1 tau_ext (70), qddot_hat -> 0 = qddot."""
    obs = AccelerationObserver(k_O)
    K = obs.params.gains(N)
    tau_ext = np.array([3.0, -2.0, 1.0, 0.5, -0.4, 0.2, 0.1])
    _, n = obs.model_terms(Q, np.zeros(N))
    ctx, sim = _observer_alone(obs, Q, n - tau_ext, np.zeros(N))
    sim.AdvanceTo(2.0)
    np.testing.assert_allclose(ctx.get_discrete_state(0).get_value()[:N], -tau_ext / K, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(obs.GetOutputPort("joint_acceleration").Eval(ctx), 0.0, atol=1e-6)


def test_compensation_removes_the_offset():
    tau_ext = np.array([3.0, -2.0, 1.0, 0.5, -0.4, 0.2, 0.1])
    obs = AccelerationObserver(50.0, compensate_external_torque=True)
    _, n = obs.model_terms(Q, np.zeros(N))
    ctx, sim = _observer_alone(obs, Q, n - tau_ext, np.zeros(N), tau_ext_hat=tau_ext)
    sim.AdvanceTo(2.0)
    np.testing.assert_allclose(ctx.get_discrete_state(0).get_value()[:N], 0.0, atol=1e-9)
    # without the flag the same input is ignored
    obs2 = AccelerationObserver(50.0)
    ctx2, sim2 = _observer_alone(obs2, Q, n - tau_ext, np.zeros(N), tau_ext_hat=tau_ext)
    sim2.AdvanceTo(2.0)
    np.testing.assert_allclose(ctx2.get_discrete_state(0).get_value()[:N], -tau_ext / 50.0, rtol=1e-6)


def test_ee_acceleration_is_eq_76():
    d, parts = build_rig()
    arm = parts["arm"]
    plant = arm.plant
    obs = AccelerationObserver()
    rng = np.random.default_rng(2)
    ctx = d.CreateDefaultContext()
    q, v = Q + 0.1 * rng.normal(size=N), rng.normal(size=N)
    arm.set_state(ctx, q, v, q + 0.01 * rng.normal(size=N), np.zeros(N))
    d.GetInputPort("u").FixValue(ctx, np.zeros(N))
    d.GetInputPort("f").FixValue(ctx, [])
    pc = plant.GetMyContextFromRoot(ctx)
    vdot = plant.get_generalized_acceleration_output_port().Eval(pc)
    A = plant.EvalBodySpatialAccelerationInWorld(pc, plant.GetBodyByName("hand"))
    np.testing.assert_allclose(obs.ee_acceleration(q, v, vdot), np.concatenate([A.rotational(), A.translational()]),
                               rtol=1e-9, atol=1e-8)


def test_converges_to_true_acceleration_in_closed_loop():
    """Arm driven by a smooth motor torque, tau_ext = 0: qddot_hat[k] -> qddot(t_k)."""
    def extra(b, arm, sensor):
        obs = b.AddSystem(AccelerationObserver(50.0))
        b.Connect(arm.ports["link_state"], obs.GetInputPort("link_state"))
        b.Connect(arm.ports["joint_torque"], obs.GetInputPort("joint_torque"))
        return dict(observer=obs)

    d, parts = build_rig(extra=extra)
    arm, obs = parts["arm"], parts["observer"]
    sim = make_simulator(d, accuracy=1e-7, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    arm.set_state(ctx, Q, np.zeros(N), arm.static_equilibrium_motor_positions(Q), np.zeros(N))
    d.GetInputPort("f").FixValue(ctx, [])
    u = arm.ports["joint_torque"].Eval(arm.transmission.GetMyContextFromRoot(ctx)) + np.array([8, 8, 4, 4, 1, 0.5, 0.5])
    d.GetInputPort("u").FixValue(ctx, u)
    pc, oc = arm.plant.GetMyContextFromRoot(ctx), obs.GetMyContextFromRoot(ctx)
    errs, accs = [], []
    for k in range(80):
        sim.AdvanceTo(k * 1e-3)
        true = arm.plant.get_generalized_acceleration_output_port().Eval(pc).copy()
        sim.AdvanceTo(k * 1e-3 + 1e-5)  # just after the update at t_k
        if k >= 30:
            errs.append(obs.GetOutputPort("joint_acceleration").Eval(oc) - true)
            accs.append(true)
    errs, accs = np.array(errs), np.array(accs)
    assert np.abs(accs[:, :4]).max() > 1.0
    # the joints 1-4 follow within a few per cent of their acceleration scale
    assert np.abs(errs[:, :4]).max() < 0.1 * np.abs(accs[:, :4]).max()


@pytest.mark.parametrize("kw,match", [
    (dict(k_O=0.0), "k_O"), (dict(k_O=-5.0), "k_O"), (dict(k_O=float("inf")), "k_O"),
    (dict(k_O=(50.0, 0.0)), "k_O"), (dict(period=0.0), "period"),
])
def test_bad_params(kw, match):
    with pytest.raises(ValueError, match=match):
        AccelerationObserverParams(**kw)
    with pytest.raises(ValueError, match=match):
        AccelerationObserver(**kw)


def test_bad_gain_length_and_body():
    with pytest.raises(ValueError, match="k_O"):
        AccelerationObserver((50.0, 40.0))
    with pytest.raises(ValueError, match="ee_body"):
        AccelerationObserver(ee_body="nope")
