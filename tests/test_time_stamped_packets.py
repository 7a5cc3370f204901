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
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
from systems.sensing.sensor_faults import SensorFault, SensorFaultParams, fault_sample

H = 1e-3


def _simulate_logged(b, ports, duration):
    """Log ``ports`` every H, build, simulate ``duration`` s; the logs side by side (samples x values)."""
    logs = []
    for port in ports:
        log = b.AddSystem(VectorLogSink(port.size(), H))
        b.Connect(port, log.get_input_port())
        logs.append(log)
    sim = Simulator(b.Build())
    sim.AdvanceTo(duration)
    return np.hstack([log.FindLog(sim.get_context()).data().T for log in logs])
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


# ---- the LWR's wrist-sensor reader: ContactWrenchEstimator (79)-(83) on time-stamped packets ----
Q7 = np.array([0.3, 1.0, -0.2, 1.2, 0.4, 0.8, 0.1])


def _wrist_signals(duration):
    """Smooth inputs of the wrench estimator on a 1 ms grid: the link state [q, qdot] of a hand
    swinging at 3 Hz, its acceleration and a wrist reading with a 0-25 N force pulse."""
    T = np.arange(0.0, duration + 0.05, 1e-3)
    w = 2 * np.pi * 3.0
    amp = np.array([0.2, 0.3, -0.2, 0.4, 0.5, 0.6, 0.3])
    q = Q7[:, None] + amp[:, None] * np.sin(w * T)
    v = amp[:, None] * w * np.cos(w * T)
    a = -amp[:, None] * w * w * np.sin(w * T)
    pulse = 25.0 * np.sin(np.pi * np.clip(T / 0.2, 0.0, 1.0)) ** 2
    wS = np.vstack([0.2 * pulse, -0.1 * pulse, -pulse + 9.0, 0.01 * pulse, 0.02 * pulse, -0.003 * pulse])
    return T, np.vstack([q, v, a]), wS


def _wrist_estimates(fault, *, stamped, duration=0.25):
    """Rows (after each update, 1 ms): [contact_wrench_EE (6), tau_ext_estimate (7), load_wrench_S
    (6), the packet's sample time (1)] of the LWR's wrench estimator fed through ``fault`` (None:
    no fault; ``stamped``: its ``sample_time`` connected)."""
    from systems.sensing.wrench_estimator import ContactWrenchEstimator

    T, xa, wS = _wrist_signals(duration)
    b = DiagramBuilder()
    delay = 0.0 if fault is None else fault.latency
    est = b.AddSystem(ContactWrenchEstimator(max_sample_delay=delay))
    src = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(T, xa)))
    dmx = b.AddSystem(Demultiplexer([14, 7]))
    b.Connect(src.get_output_port(), dmx.get_input_port())
    b.Connect(dmx.get_output_port(0), est.GetInputPort("link_state"))
    b.Connect(dmx.get_output_port(1), est.GetInputPort("joint_acceleration"))
    port = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(T, wS))).get_output_port()
    stamp = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(T[[0, -1]], T[None, [0, -1]]))).get_output_port()
    if fault is not None:
        f = b.AddSystem(SensorFault(6, fault))
        b.Connect(port, f.get_input_port())
        port, stamp = f.GetOutputPort("faulty_signal"), f.GetOutputPort("sample_time")
        if stamped:
            b.Connect(stamp, est.GetInputPort("wrench_sample_time"))
    b.Connect(port, est.GetInputPort("wrench_S"))
    return _simulate_logged(b, (est.GetOutputPort("contact_wrench_EE"), est.GetOutputPort("tau_ext_estimate"),
                                est.GetOutputPort("load_wrench_S"), stamp), duration)


def test_wrist_reader_compensates_a_late_packet_with_the_load_of_its_sample_time():
    """(79) with a reading m packets late: with the stamps every output (the contact wrench, tau_ext
    (83), the load (81)) is the fault-free one of m ticks before, bit for bit (the same reading,
    the same load inputs); the reader without them subtracts the present load from the late
    reading: its load is the fault-free one undelayed, and its contact wrench is off by the
    load's change over L (here up to several N: the swinging hand's inertia)."""
    m = 3
    clean = _wrist_estimates(None, stamped=False)
    late = _wrist_estimates(SensorFaultParams(latency=m * H), stamped=True)
    plain = _wrist_estimates(SensorFaultParams(latency=m * H), stamped=False)
    k = np.arange(clean.shape[0])
    np.testing.assert_allclose(late[m:, 19], k[:-m] * H, rtol=0, atol=1e-12)       # stamped m ticks back
    np.testing.assert_array_equal(late[m:, :19], clean[:-m, :19])
    np.testing.assert_array_equal(plain[m:, 13:19], clean[m:, 13:19])             # the present load
    load_change = np.linalg.norm(clean[m:, 13:16] - clean[:-m, 13:16], axis=1)
    force_error = np.linalg.norm(plain[m:, :3] - clean[:-m, :3], axis=1)
    np.testing.assert_allclose(force_error, load_change, rtol=1e-9, atol=1e-9)     # {S} = {EE}: a rotation-free shift
    assert load_change.max() > 1.0


def test_wrist_reader_holds_a_lost_packet_with_its_own_compensation():
    """Dropouts (alone and with latency): a held reading is compensated with the load inputs of its
    own sample time, however long the gap, so at every tick the stamped reader's outputs are the
    fault-free ones of the packet's sample time, bit for bit; over a gap they hold. The reader
    without the stamps compensates the held reading with the present load (off at the gaps)."""
    clean = _wrist_estimates(None, stamped=False)
    for params in (SensorFaultParams(dropout=0.3, seed=2), SensorFaultParams(latency=2 * H, dropout=0.3, seed=5)):
        stamped = _wrist_estimates(params, stamped=True)
        plain = _wrist_estimates(params, stamped=False)
        k_s = np.rint(stamped[:, 19] / H).astype(int)
        ok = k_s >= 0
        np.testing.assert_array_equal(stamped[ok, :19], clean[k_s[ok], :19])
        k = np.arange(clean.shape[0])
        lost = np.array([fault_sample(params, int(i), 6)[0] for i in k])
        held = np.where(lost[1:] & ok[1:])[0] + 1
        assert held.size > 10
        np.testing.assert_array_equal(stamped[held, :19], stamped[held - 1, :19])   # held over the gap
        assert np.max(np.abs(plain[held, :3] - stamped[held, :3])) > 0.1


def test_wrist_reader_fault_free_stamps_keep_the_former_estimate_bitwise():
    """A fault-free ``SensorFault`` with its stamps connected and no ``SensorFault`` at all give the
    same estimates, bit for bit (each reading is of the present time: the present load)."""
    np.testing.assert_array_equal(_wrist_estimates(SensorFaultParams(), stamped=True)[:, :19],
                                  _wrist_estimates(None, stamped=False)[:, :19])


def test_wrist_reader_max_sample_delay_and_the_diagram_flag_are_checked():
    from diagrams.dribbling.arm import simulate_dribbling_arm
    from systems.sensing.wrench_estimator import ContactWrenchEstimator

    with pytest.raises(ValueError, match="max_sample_delay"):
        ContactWrenchEstimator(max_sample_delay=-1e-3)
    with pytest.raises(ValueError, match="period"):
        ContactWrenchEstimator(period=0.0)
    with pytest.raises(ValueError, match="time_stamped_wrench"):
        simulate_dribbling_arm(duration=0.1, time_stamped_wrench="yes")


def test_lwr_first_contact_with_five_milliseconds_of_wrist_latency():
    """The LWR (the campaign's scenario) with its wrist readings 5 ms late, through the first
    contact (0.01-0.19 s): with the packets' time stamps the estimated contact force is the true
    one of 5 ms before to 1.3 N RMS (measured; the sensor's 500 Hz lag and the acceleration
    observer's errors remain); the reader that compensates the late reading with the present load
    is off by the load's change over 5 ms, 22.5 N RMS (measured; the ball was then lost at 1.57 s)."""
    from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_arm

    kw = DribbleArmScenario(duration=0.25).arm_kwargs()
    m = 5
    errors = {}
    for stamped in (True, False):
        r = simulate_dribbling_arm(**kw, sensor_fault=SensorFaultParams(latency=m * H), time_stamped_wrench=stamped)
        W, W_hat = r.contact_wrench, r.meta["contact_wrench_estimate"]
        i = np.flatnonzero(np.linalg.norm(W[:, :3], axis=1) > 3.0)
        i = i[i >= m]
        assert i.size > 100
        errors[stamped] = np.sqrt(np.mean(np.sum((W_hat[i, :3] - W[i - m, :3]) ** 2, axis=1)))
    assert errors[True] < 3.0
    assert errors[False] > 10.0


def _observer_outputs(latency, *, wrapped, duration=0.3):
    """Rows (1 ms, after each update): [ball_state_estimate (6), ball_position_filtered (3),
    ball_velocity_filtered (3), observer_mode (1)] of the LWR's ball observer under a synthetic
    contact: a hand moving up at 0.8 m/s with a 60 ms force pulse on its finger; the wrench
    ``latency`` late (``SensorFault``), the observer ``wrapped`` on the packets' clock or plain with
    its pose and twist delayed by the same ``SensorFault`` latency."""
    from diagrams.dribbling.arm import observer_on_packet_clock
    from systems.common.poses import pose_vector
    from systems.dribbling.ball6d import Ball6DParams
    from systems.dribbling.controller import DribblingControllerParams
    from systems.dribbling.observer3d import BallObserver3D

    finger = DribblingControllerParams().finger
    T = np.arange(0.0, duration + 0.05, 1e-3)
    p = np.column_stack([0.0 * T, 0.6 + 0.0 * T, 0.5 + 0.8 * T])
    R = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])    # x_EE (the palm normal) up
    poses = np.column_stack([pose_vector(pi, R) for pi in p])
    twist = np.vstack([np.zeros((3, T.size)), np.zeros((2, T.size)), 0.8 * np.ones((1, T.size))])
    F = 12.0 * np.sin(np.pi * np.clip((T - 0.05) / 0.06, 0.0, 1.0)) ** 2
    wrench = np.vstack([-F, 0.0 * F, 0.0 * F, 0.0 * F, -F * (finger.Delta_H + 0.01), 0.0 * F])
    obs = BallObserver3D(Ball6DParams(), finger, initial_estimate=((0.0, 0.6, 0.62), (0.0, 0.0, 0.8)))
    b = DiagramBuilder()
    params = SensorFaultParams(latency=latency)
    sys_ = b.AddSystem(observer_on_packet_clock(obs, latency) if wrapped else obs)
    src = {"contact_wrench_EE": wrench, "hand_pose": poses, "hand_spatial_velocity": twist}
    for name, data in src.items():
        port = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(T, data))).get_output_port()
        if name == "contact_wrench_EE" or not wrapped:
            f = b.AddSystem(SensorFault(data.shape[0], params))
            b.Connect(port, f.get_input_port())
            port = f.GetOutputPort("faulty_signal")
        b.Connect(port, sys_.GetInputPort(name))
    return _simulate_logged(b, [sys_.GetOutputPort(name) for name in (
        "ball_state_estimate", "ball_position_filtered", "ball_velocity_filtered", "observer_mode")], duration)


def test_observer_on_the_packet_clock_is_the_delayed_world_extrapolated_over_the_latency():
    """With the wrench 5 ms late, the observer on the packets' clock is the observer of the world
    of t - L (pose and twist delayed as the wrench) with its positions moved ahead by L xdot:
    raw and filtered positions x + L xdot, velocities and mode unchanged (to rounding); the
    contact's samples reach the contact mode, and the extrapolation is not zero."""
    L = 5 * H
    wrapped = _observer_outputs(L, wrapped=True)
    plain = _observer_outputs(L, wrapped=False)
    np.testing.assert_allclose(wrapped[:, :3], plain[:, :3] + L * plain[:, 3:6], rtol=0, atol=1e-13)
    np.testing.assert_allclose(wrapped[:, 6:9], plain[:, 6:9] + L * plain[:, 9:12], rtol=0, atol=1e-13)
    np.testing.assert_array_equal(wrapped[:, 3:6], plain[:, 3:6])
    np.testing.assert_array_equal(wrapped[:, 9:13], plain[:, 9:13])
    assert np.any(plain[:, 12] > 0.5)
    assert np.max(np.abs(L * plain[:, 3:6])) > 1e-3


def test_observer_on_the_packet_clock_checks_its_latency():
    from diagrams.dribbling.arm import observer_on_packet_clock
    from systems.dribbling.observer3d import BallObserver3D

    with pytest.raises(ValueError, match="latency"):
        observer_on_packet_clock(BallObserver3D(), -1e-3)
    with pytest.raises(ValueError, match="latency"):
        observer_on_packet_clock(BallObserver3D(), 1.5e-3)


def test_energy_regulation_reads_the_wrapped_observer_under_latency():
    """With a latency the ball observer is a Diagram around the BallObserver3D
    (observer_on_packet_clock); the COR regulator's model (its ball, the detection threshold and
    the pre-filter's delay) comes from the wrapped observer, so the regulated loop builds and
    starts at the model's COR and the nominal amplitude."""
    from diagrams.dribbling.arm import simulate_dribbling_arm
    from systems.dribbling.controller import DribblingControllerParams

    r = simulate_dribbling_arm(duration=0.2, sensor_fault=SensorFaultParams(latency=0.005), cor_regulation=True,
                               apex_feedback=False)
    hand = DribblingControllerParams().hand
    np.testing.assert_allclose(r.meta["hand_amplitude"][:, 0], hand.A)
    assert np.all(np.isfinite(r.meta["cor_estimate"]))
