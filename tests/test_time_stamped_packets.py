"""Time-stamped sensor packets: ``SensorFault``'s ``sample_time`` output and the joint-torque
wrench estimator pairing each packet with the link state of its sample time
(systems/sensing/sensor_faults.py, systems/sensing/joint_torque_wrench.py).

Closed forms used: on a ramp input u(t) = t a delivered value equals its sample time; the
momentum residual is the trapezoidal (Tustin) image of r' = K_O (tau_ext - r), whose DC gain is
exactly 1 and which, for an affine tau_ext = -(a + b t), has the affine solution
r = tau_ext + b / K_O, integrated exactly by the trapezoidal rule for any step length."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
from systems.sensing.sensor_faults import SensorFault, SensorFaultParams, fault_sample

H = 1e-3
MODEL = "hasy_arm_5dof.urdf"
Q = np.array([0.3, -0.4, 0.2, -1.0, 0.5])
A0 = np.array([0.5, -1.0, 0.3, 0.2, -0.1])       # tau_J - g(q) = A0 + B0 t  [Nm], [Nm/s]
B0 = np.array([40.0, -600.0, 250.0, 80.0, 5.0])


@pytest.mark.parametrize("params", [SensorFaultParams(latency=3 * H), SensorFaultParams(dropout=0.3, seed=2),
                                    SensorFaultParams(latency=2 * H, dropout=0.3, seed=1), SensorFaultParams()])
def test_a_packet_carries_the_time_it_was_sampled(params):
    """u(t) = t: the delivered value is its own sample time, before each update (the discrete
    reader at t_k) and between the ticks, for latency, dropouts (held values keep their time)
    and both; with latency the stamp is t_k - L once the buffer is full."""
    f = SensorFault(1, params)
    ctx = f.CreateDefaultContext()
    m = params.latency_samples
    for k in range(80):
        for t in (k * H, (k + 0.5) * H):
            ctx.SetTime(t)
            f.get_input_port().FixValue(ctx, [t])
            y = f.GetOutputPort("faulty_signal").Eval(ctx)[0]
            stamp = f.GetOutputPort("sample_time").Eval(ctx)[0]
            assert y == pytest.approx(stamp, abs=1e-15)
            lost = fault_sample(params, k, 1)[0]
            if not lost and k > m and t == k * H:
                assert stamp == pytest.approx((k - m) * H, abs=1e-15)
        ctx.SetTime(k * H)
        f.get_input_port().FixValue(ctx, [k * H])
        ctx.SetDiscreteState(f.EvalUniquePeriodicDiscreteUpdate(ctx))


def _gravity(est):
    plant, ctx = est._plant, est._ctx
    plant.SetPositions(ctx, Q)
    plant.SetVelocities(ctx, np.zeros(5))
    return -plant.CalcGravityGeneralizedForces(ctx)


def _residual(fault, *, stamped, k_O=200.0, duration=0.3):
    """tau_ext_estimate (1 ms, after each update) of the estimator on the resting arm (q = Q,
    qdot = 0) with tau_J = g(Q) + A0 + B0 t, through ``fault`` (None: no fault)."""
    est0 = JointTorqueWrenchEstimator(k_O, model=MODEL)
    g = _gravity(est0)
    b = DiagramBuilder()
    delay = 0.0 if fault is None else fault.latency
    est = b.AddSystem(JointTorqueWrenchEstimator(k_O, model=MODEL, max_sample_delay=delay))
    x = b.AddSystem(ConstantVectorSource(np.concatenate([Q, np.zeros(5)])))
    T = [0.0, duration + 1.0]
    tau = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
        T, np.column_stack([g + A0 + B0 * T[0], g + A0 + B0 * T[1]]))))
    b.Connect(x.get_output_port(), est.GetInputPort("link_state"))
    port = tau.get_output_port()
    if fault is not None:
        f = b.AddSystem(SensorFault(5, fault))
        b.Connect(port, f.get_input_port())
        port = f.GetOutputPort("faulty_signal")
        if stamped:
            b.Connect(f.GetOutputPort("sample_time"), est.GetInputPort("joint_torque_sample_time"))
    b.Connect(port, est.GetInputPort("joint_torque"))
    log = b.AddSystem(VectorLogSink(5, H))
    b.Connect(est.GetOutputPort("tau_ext_estimate"), log.get_input_port())
    sim = Simulator(b.Build())
    sim.AdvanceTo(duration)
    return log.FindLog(sim.get_context()).data().T[1:]      # row k: after the update at t_k (logged at t_k+1)


def test_stamped_latency_gives_the_fault_free_residual_delayed_exactly():
    """With the stamps, a latency of m packets delays the residual by m ticks and changes
    nothing else (the same samples in the same order); without them the residual's steady
    error is b L per joint (a constant torque offset -b L through a DC gain of exactly 1)."""
    m = 3
    clean = _residual(None, stamped=False)
    stamped = _residual(SensorFaultParams(latency=m * H), stamped=True)
    np.testing.assert_allclose(stamped[m:], clean[:-m], rtol=0, atol=1e-9)
    plain = _residual(SensorFaultParams(latency=m * H), stamped=False)
    np.testing.assert_allclose(plain[-1] - clean[-1], B0 * m * H, rtol=1e-6, atol=1e-9)


def test_stamped_dropouts_leave_the_residual_of_the_delivered_packets_exact():
    """tau_ext = -(A0 + B0 t) is affine, and so is the residual's steady response to it
    (r = tau_ext + B0 / K_O), which the trapezoidal step integrates exactly whatever its length:
    after the start transient (e^{-K_O t}) the stamped reader's residual at every delivered
    packet is the fault-free one, and it holds its last value over a gap. The reader that takes a
    held packet as new takes tau_J b h low for one tick: through r_{k+1} (1 + c) = r_k (1 - c)
    - c (n_k + n_{k+1}) (c = K_O h / 2) its residual is off by c/(1 + c) b h at that tick and
    2 c/(1 + c)^2 b h at the next (asserted: above half the first)."""
    k_O = 200.0
    params = SensorFaultParams(dropout=0.2, seed=3)
    clean = _residual(None, stamped=False, k_O=k_O)
    stamped = _residual(params, stamped=True, k_O=k_O)
    plain = _residual(params, stamped=False, k_O=k_O)
    k = np.arange(clean.shape[0])                             # row k: after the update at t_k
    lost = np.array([fault_sample(params, int(i), 5)[0] for i in k])
    late = k * H > 0.15                                       # e^{-30}: the start transient is gone
    np.testing.assert_allclose(stamped[late & ~lost], clean[late & ~lost], rtol=0, atol=1e-8)
    np.testing.assert_allclose(clean[late], -(A0 + B0 * k[late, None] * H) + B0 / k_O, rtol=0, atol=1e-8)
    held = np.where(late & lost)[0]
    held = held[held > 0]
    assert held.size > 10
    np.testing.assert_allclose(stamped[held], stamped[held - 1], rtol=0, atol=0)   # held over the gap
    c = 0.5 * k_O * H
    assert np.max(np.abs(plain[late] - clean[late]), axis=0)[1] > 0.5 * c / (1 + c) * abs(B0[1]) * H


def test_unconnected_stamps_keep_the_former_residual_bitwise():
    """A fault-free ``SensorFault`` with its stamps connected and no ``SensorFault`` at all give
    the same residual, bit for bit."""
    clean = _residual(None, stamped=False)
    through = _residual(SensorFaultParams(), stamped=True)
    np.testing.assert_array_equal(through, clean)


def test_max_sample_delay_is_checked():
    with pytest.raises(ValueError, match="max_sample_delay"):
        JointTorqueWrenchEstimator(200.0, model=MODEL, max_sample_delay=-1e-3)


def test_elastic_arm_first_contact_with_one_millisecond_of_latency():
    """The elastic arm (the campaign's fingers at sigma = 0) with 1 ms of joint-torque latency,
    through its first contact (0.11-0.26 s): with the packets' time stamps the ball estimate
    leaves the contact within 3 cm of the ball (the fault-free run: 2.0 cm at 0.3 s); taking the
    late packets as present put the contact point of (64) 3.6 cm off along the finger and the
    estimate 12.7 cm off at 0.3 s (measured; the ball was then lost at 1.3 s)."""
    import dataclasses

    from diagrams.dribbling.elastic_arm import DribbleElasticArmScenario, simulate_elastic_arm_dribbling

    s = DribbleElasticArmScenario(duration=0.3)
    errors = {}
    for stamped in (True, False):
        params = dataclasses.replace(s.params, sensor_fault=SensorFaultParams(latency=1e-3),
                                     time_stamped_joint_torques=stamped)
        r = simulate_elastic_arm_dribbling(duration=0.3, sigma_deg=s.sigma_deg, hand=s.hand, params=params)
        assert r.failure is None
        errors[stamped] = np.linalg.norm(r.ball_position_estimate[-1] - r.ball_position[-1])
    assert errors[True] < 0.03
    assert errors[False] > 0.08
