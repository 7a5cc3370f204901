"""The fault injections of the fault campaign, each on its own: SensorFault's latency, dropout,
bias and noise (systems/sensing/sensor_faults.py) and the plant's model errors
(systems/dribbling/model_errors.py)."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import DiscreteTimeDelay, Sine, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from systems.dribbling.ball1d import BallParams
from systems.dribbling.ball6d import Ball6DParams
from systems.dribbling.contact import FingerParams, finger_stiffness
from systems.dribbling.model_errors import ModelErrors, ball1d_with_cor_error, same_geometry
from systems.elastic.arm import LWR_TORQUE_LIMITS, ElasticTransmission, lwr_arm_params
from systems.sensing.sensor_faults import SensorFault, SensorFaultParams, fault_sample

H = 1e-3


def _run(params, source, size=1, duration=0.05, reader=False):
    """Logs (1 ms, after the updates) of the input, the fault's output and (``reader``) of a
    discrete 1 kHz reader of the output (a one-step delay: what it read at the previous tick)."""
    b = DiagramBuilder()
    src = b.AddSystem(source)
    f = b.AddSystem(SensorFault(size, params))
    b.Connect(src.get_output_port(0), f.get_input_port())
    logs = {}
    for name, port in (("u", src.get_output_port(0)), ("y", f.GetOutputPort("faulty_signal"))):
        logs[name] = b.AddSystem(VectorLogSink(size, H))
        b.Connect(port, logs[name].get_input_port())
    if reader:
        d = b.AddSystem(DiscreteTimeDelay(H, 1, size))
        b.Connect(f.GetOutputPort("faulty_signal"), d.get_input_port())
        logs["r"] = b.AddSystem(VectorLogSink(size, H))
        b.Connect(d.get_output_port(), logs["r"].get_input_port())
    sim = Simulator(b.Build())
    sim.AdvanceTo(duration)
    ctx = sim.get_context()
    t = logs["u"].FindLog(ctx).sample_times()
    return t, {k: v.FindLog(ctx).data() for k, v in logs.items()}


def _sine():
    return Sine([1.0], [7.0], [0.3], True)


def _ramp(duration):
    """u(t) = t, strictly increasing, so a held value is recognisable."""
    return TrajectorySource(PiecewisePolynomial.FirstOrderHold([0.0, duration + 1.0], np.array([[0.0, duration + 1.0]])))


@pytest.mark.parametrize("m", [0, 1, 5])
def test_latency_delays_by_exactly_m_packets(m):
    """Output at t_k = the input at t_k - m h (exactly, for the continuous reader of the logs);
    a discrete 1 kHz reader sees the same shift against the pass-through (m = 0)."""
    t, logs = _run(SensorFaultParams(latency=m * H), _sine(), reader=True)
    ref = np.sin(7.0 * np.maximum(t - m * H, 0.0) + 0.3)
    np.testing.assert_allclose(logs["y"][0][m:], ref[m:], rtol=0, atol=1e-15)
    _, through = _run(SensorFaultParams(), _sine(), reader=True)
    np.testing.assert_allclose(logs["r"][0][m + 2:], through["r"][0][2:len(t) - m], rtol=0, atol=1e-15)


def _stepped(params, u, n_packets, size=1):
    """Step a SensorFault by hand: at each packet start t_k its output before the update (what a
    discrete reader at t_k sees) and after it, half a packet later (what a continuous reader
    sees between the ticks), the input being ``u(t)``."""
    f = SensorFault(size, params)
    ctx = f.CreateDefaultContext()
    port = f.get_input_port()
    before, between = [], []
    for k in range(n_packets):
        t = k * H
        ctx.SetTime(t)
        port.FixValue(ctx, u(t))
        before.append(f.GetOutputPort("faulty_signal").Eval(ctx).copy())
        ctx.SetDiscreteState(f.EvalUniquePeriodicDiscreteUpdate(ctx))
        ctx.SetTime(t + 0.5 * H)
        port.FixValue(ctx, u(t + 0.5 * H))
        between.append(f.GetOutputPort("faulty_signal").Eval(ctx).copy())
    return np.array(before)[:, 0], np.array(between)[:, 0]


@pytest.mark.parametrize("m", [0, 1, 5])
def test_latency_is_exact_before_and_after_each_update(m):
    """Both readers see the sample taken m packets earlier (m = 0: the measurement itself)."""
    def u(t):
        return [np.sin(7.0 * t + 0.3)]

    before, between = _stepped(SensorFaultParams(latency=m * H), u, 40)
    tk = np.arange(40) * H
    ref = np.sin(7.0 * np.maximum(tk - m * H, 0.0) + 0.3)
    np.testing.assert_allclose(before[m + 1:], ref[m + 1:], rtol=0, atol=1e-15)
    if m == 0:
        np.testing.assert_allclose(between, np.sin(7.0 * (tk + 0.5 * H) + 0.3), rtol=0, atol=1e-15)
    else:
        np.testing.assert_allclose(between[m:], ref[m:], rtol=0, atol=1e-15)


def test_dropout_holds_between_the_ticks_too():
    params = SensorFaultParams(dropout=0.3, seed=2)
    before, between = _stepped(params, lambda t: [t], 300)
    lost = np.array([fault_sample(params, k, 1)[0] for k in range(300)])
    tk = np.arange(300) * H
    last = np.maximum.accumulate(np.where(~lost, np.arange(300), 0))
    np.testing.assert_allclose(between[~lost], tk[~lost] + 0.5 * H, rtol=0, atol=1e-15)
    held = lost & (np.arange(300) > np.argmax(~lost))     # before the first delivery the measurement passes
    assert held.sum() > 50
    np.testing.assert_allclose(between[held], tk[last[held]], rtol=0, atol=1e-15)
    np.testing.assert_allclose(before[held], tk[last[held]], rtol=0, atol=1e-15)


def test_latency_zero_passes_the_measurement_through():
    t, logs = _run(SensorFaultParams(), _sine())
    np.testing.assert_array_equal(logs["y"], logs["u"])


def test_dropout_holds_the_last_delivered_value_with_the_stated_probability():
    """A strictly increasing input: a lost packet repeats the previous packet's value; the lost
    packets are those ``fault_sample`` draws, and their share is p within 4 binomial sigmas."""
    p, duration = 0.1, 4.0
    params = SensorFaultParams(dropout=p, seed=11)
    t, logs = _run(params, _ramp(duration), duration=duration)
    y, u = logs["y"][0], logs["u"][0]
    k = np.rint(t / H).astype(int)
    lost = np.array([fault_sample(params, int(i), 1)[0] for i in k])
    held = np.r_[False, y[1:] == y[:-1]]             # the output repeats: a packet was lost
    np.testing.assert_array_equal(held[1:], lost[1:])
    delivered = ~lost
    np.testing.assert_array_equal(y[delivered], u[delivered])
    last = np.maximum.accumulate(np.where(delivered, np.arange(k.size), 0))   # index of the last delivery
    np.testing.assert_array_equal(y, u[last])
    n = k.size
    assert abs(lost.mean() - p) < 4.0 * math.sqrt(p * (1 - p) / n)


def test_bias_offsets_exactly_and_noise_has_the_stated_std():
    bias = (0.5, -0.05)
    t, logs = _run(SensorFaultParams(bias=bias), Sine([1.0, 2.0], [7.0, 3.0], [0.3, 0.1], True), size=2)
    np.testing.assert_allclose(logs["y"] - logs["u"], np.tile(np.array(bias)[:, None], (1, t.size)), rtol=0, atol=1e-15)
    std = (0.5, 0.05)
    t, logs = _run(SensorFaultParams(noise_std=std, seed=3), Sine([1.0, 2.0], [7.0, 3.0], [0.3, 0.1], True), size=2,
                   duration=5.0)
    e = logs["y"] - logs["u"]
    n = t.size
    for i in range(2):
        assert abs(e[i].std() / std[i] - 1.0) < 4.0 / math.sqrt(2 * n)
        assert abs(e[i].mean()) < 4.0 * std[i] / math.sqrt(n)
    _, again = _run(SensorFaultParams(noise_std=std, seed=3), Sine([1.0, 2.0], [7.0, 3.0], [0.3, 0.1], True), size=2,
                    duration=5.0)
    np.testing.assert_array_equal(again["y"], logs["y"])      # the same seed, the same noise
    _, other = _run(SensorFaultParams(noise_std=std, seed=4), Sine([1.0, 2.0], [7.0, 3.0], [0.3, 0.1], True), size=2,
                    duration=5.0)
    assert not np.array_equal(other["y"], logs["y"])


@pytest.mark.parametrize("kw, field", [
    (dict(dropout=1.0), "SensorFaultParams.dropout"), (dict(dropout=-0.1), "SensorFaultParams.dropout"),
    (dict(latency=0.0015), "SensorFaultParams.latency"), (dict(latency=0.2), "SensorFaultParams.latency"),
    (dict(latency=-1e-3), "SensorFaultParams.latency"), (dict(noise_std=(-0.1,)), "SensorFaultParams.noise_std"),
    (dict(bias=(math.nan,)), "SensorFaultParams.bias"), (dict(period=0.0), "SensorFaultParams.period"),
    (dict(seed=-1), "SensorFaultParams.seed")])
def test_bad_sensor_fault_parameters_name_the_field(kw, field):
    with pytest.raises(ValueError, match=field.replace(".", r"\.")):
        SensorFaultParams(**kw)


def test_channel_count_must_match():
    with pytest.raises(ValueError, match="bias"):
        SensorFault(6, SensorFaultParams(bias=(0.5,)))


def test_torque_limit_error_clips_the_applied_motor_torque():
    """ModelErrors(torque_limit=-0.2): the arm's transmission saturates at 0.8 of the LWR limits."""
    arm_params = ModelErrors(torque_limit=-0.2).arm(lwr_arm_params())
    np.testing.assert_allclose(arm_params.vector("torque_limits"), 0.8 * np.array(LWR_TORQUE_LIMITS), rtol=1e-15)
    tr = ElasticTransmission(arm_params)
    ctx = tr.CreateDefaultContext()
    u = np.array([1e3, -1e3, 50.0, 1e3, -1e3, 1e3, -20.0])
    tr.GetInputPort("motor_torque").FixValue(ctx, u)
    applied = tr.GetOutputPort("applied_motor_torque").Eval(ctx)
    np.testing.assert_allclose(applied, np.clip(u, -0.8 * np.array(LWR_TORQUE_LIMITS), 0.8 * np.array(LWR_TORQUE_LIMITS)))


def test_model_errors_change_the_plant_by_the_stated_factors():
    e = ModelErrors(ball_mass=0.1, finger_stiffness=-0.2)
    assert e.ball6d(Ball6DParams()).m_B == pytest.approx(1.1 * Ball6DParams().m_B, rel=1e-15)
    assert e.ball6d(Ball6DParams()).inertia == pytest.approx(1.1 * Ball6DParams().inertia, rel=1e-14)
    fp = FingerParams()
    for z in (0.05, 0.2, 0.28):     # (17) is linear in E: every lever arm's stiffness scales by 0.8
        assert finger_stiffness(z, e.finger(fp)) == pytest.approx(0.8 * finger_stiffness(z, fp), rel=1e-12)
    assert same_geometry(fp, e.finger(fp)) and not same_geometry(fp, fp.with_(length=0.25))
    b = e.ball1d(BallParams())
    assert (b.m_B, b.K_H) == pytest.approx((1.1 * BallParams().m_B, 0.8 * BallParams().K_H), rel=1e-15)
    assert ball1d_with_cor_error(BallParams(), -0.1).COR == pytest.approx(0.9 * BallParams().COR, rel=1e-15)
    for bad in (dict(ball_mass=-0.95), dict(torque_limit=-1.0), dict(finger_stiffness=1.5)):
        with pytest.raises(ValueError, match="ModelErrors." + next(iter(bad))):
            ModelErrors(**bad)
