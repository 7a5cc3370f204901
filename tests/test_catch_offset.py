"""The COR regulator's catch offset and amplitude dead band (systems.dribbling.energy_regulation):
the next apex against an integrated bounce, the hand's lowest plane against the sampled (22), the
offset's overlap condition, the LeafSystem's lag and rate limit on a synthetic release, the
controller's offset input."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.common.poses import pose_vector
from systems.dribbling.controller import R_0, DribblingController
from systems.dribbling.energy_regulation import CorEnergyRegulator, CorRegulatorParams
from systems.dribbling.hand import HandParams, periodic_hand_state

G, R = 9.81, 0.121


def _integrated_apex(z1, v1, e, h=1e-5):
    """The apex after one floor bounce by time stepping (velocity Verlet, exact under constant
    gravity between events; the floor crossing interpolated linearly, v -> -e v there)."""
    z, v, bounced, top = z1, v1, False, -np.inf
    while True:
        z_n, v_n = z + h * v - 0.5 * G * h * h, v - G * h
        if not bounced and z_n < R:
            s = (z - R) / (z - z_n)                      # the crossing's share of the step
            v_hit = v - G * h * s
            z, v, bounced = R, -e * v_hit, True
            z_n, v_n = z + h * (1 - s) * v - 0.5 * G * (h * (1 - s)) ** 2, v - G * h * (1 - s)
        if bounced and v_n < 0:
            return max(top, z + v * v / (2 * G))        # the apex inside the last step
        z, v = z_n, v_n
        if bounced:
            top = max(top, z)


@pytest.mark.parametrize("z1, v1, e", [(0.5, -1.4, 0.8), (0.54, -2.6, 0.889), (0.45, 0.3, 0.97)])
def test_next_apex_is_the_integrated_bounce(z1, v1, e):
    reg = CorEnergyRegulator()
    assert reg.next_apex(z1, v1, e) == pytest.approx(_integrated_apex(z1, v1, e), abs=2e-5)


def test_lowest_plane_is_the_minimum_of_the_hand_trajectory_and_the_offset_meets_the_ball():
    hand = HandParams()
    reg = CorEnergyRegulator(CorRegulatorParams(hand=hand, catch_depth=0.02, max_offset=0.1))
    t = np.linspace(0.0, hand.T, 20001)
    for A in (0.17, 0.21):
        z_min = periodic_hand_state(hand.with_(A=A), t)[0].min()
        assert reg.lowest_plane(A, 0.0) == pytest.approx(z_min, abs=1e-8)
        assert reg.lowest_plane(A, 0.023) == pytest.approx(z_min + 0.023, abs=1e-8)
    A, lag = 0.17, 0.023
    low = reg.lowest_plane(A, lag)
    # a ball whose top overlaps the lowest plane by more than catch_depth: no offset
    assert reg.offset_for(low - R + 0.05, A, lag) == 0.0
    # one that does not: the offset lowers the plane until the overlap is catch_depth exactly
    apex = low - R - 0.01
    dz = reg.offset_for(apex, A, lag)
    assert dz < 0 and (apex + R) - (low + dz) == pytest.approx(0.02, abs=1e-14)
    # bounded
    assert reg.offset_for(apex - 1.0, A, lag) == pytest.approx(-0.1, abs=1e-15)


def test_dead_band_keeps_the_nominal_amplitude_within_the_identifications_scatter():
    reg = CorEnergyRegulator(CorRegulatorParams(dead_band=0.03))
    reg0 = CorEnergyRegulator(CorRegulatorParams(dead_band=0.0))
    v = 4.0
    e_m = reg.model_restitution(v)
    for de in (-0.029, -0.01, 0.02, 0.0299):
        assert reg.amplitude_for(e_m + de, v) == reg.A_nom
        assert reg0.amplitude_for(e_m + de, v) != reg.A_nom   # the map itself moves
    for de in (-0.09, -0.031, 0.05):
        assert reg.amplitude_for(e_m + de, v) == reg0.amplitude_for(e_m + de, v)
    with pytest.raises(ValueError, match="dead_band"):
        CorRegulatorParams(dead_band=-0.01)
    with pytest.raises(ValueError, match="catch_depth"):
        CorRegulatorParams(catch_depth=0.5)
    with pytest.raises(ValueError, match="max_offset"):
        CorRegulatorParams(max_offset=-0.1)
    with pytest.raises(ValueError, match="offset_rate"):
        CorRegulatorParams(offset_rate=0.0)


def test_regulator_measures_the_lag_and_commands_the_offset_at_its_rate_limit():
    """A contact until t1 with the measured hand `lag` above the commanded one, then a release
    whose next apex lies below the hand's reach: the offset's target is offset_for(next apex, A,
    lag), approached at offset_rate."""
    cp = (0.02, 0.0, 0.05)
    pr = CorRegulatorParams(contact_point_EE=cp, catch_depth=0.02, max_offset=0.2, offset_rate=0.3)
    reg = CorEnergyRegulator(pr)
    ctx = reg.CreateDefaultContext()
    sim = Simulator(reg, ctx)
    lag, plane_cmd = 0.023, 0.56
    for name, plane in (("desired_hand_pose", plane_cmd), ("hand_pose", plane_cmd + lag)):
        p_E = np.array([0.0, 0.6, plane]) - R_0 @ np.array(cp)
        reg.GetInputPort(name).FixValue(ctx, pose_vector(p_E, R_0))
    z1, v1, t1 = 0.35, -1.0, 0.1
    reg.GetInputPort("ball_state_estimate").FixValue(ctx, [0, 0.6, z1, 0, 0, v1])
    reg.GetInputPort("observer_mode").FixValue(ctx, [1.0])
    sim.AdvanceTo(t1 - 0.5 * pr.period)
    reg.GetInputPort("observer_mode").FixValue(ctx, [0.0])
    e_model = reg.model_restitution(math.sqrt(v1 ** 2 + 2 * G * (z1 - R)))
    target = reg.offset_for(reg.next_apex(z1, v1, e_model), reg.A_nom, lag)
    assert -0.2 < target < -0.1
    sim.AdvanceTo(t1 + 0.1 + 0.5 * pr.period)      # 0.1 s at the rate limit (the release sample first)
    dz, dzdot = reg.GetOutputPort("hand_offset").Eval(ctx)
    assert dz == pytest.approx(-0.3 * 0.1, abs=pr.offset_rate * pr.period + 1e-12)
    assert dzdot == pytest.approx(-0.3, abs=1e-12)
    sim.AdvanceTo(t1 + 1.0)
    dz, dzdot = reg.GetOutputPort("hand_offset").Eval(ctx)
    assert dz == pytest.approx(target, abs=1e-12) and dzdot == 0.0
    # without the commanded pose no lag is measured: the same release asks for a smaller offset
    assert reg.offset_for(reg.next_apex(z1, v1, e_model), reg.A_nom, 0.0) > target


def test_controller_offset_input_shifts_the_plane_without_acceleration():
    ctrl = DribblingController()
    for t in (0.2, 0.7, 1.03):
        z, zd, zdd = ctrl.hand_height(t)
        assert ctrl.hand_height(t, None, [-0.04, -0.3]) == pytest.approx((z - 0.04, zd - 0.3, zdd), abs=1e-15)
        za, zda, zdda = ctrl.hand_height(t, [0.2, 0.1])
        assert ctrl.hand_height(t, [0.2, 0.1], [0.01, 0.0]) == pytest.approx((za + 0.01, zda, zdda), abs=1e-15)
    # the pose's finger plane moves by dz
    x_B, v_B = np.array([0.0, 0.6, 0.3]), np.zeros(3)
    p0 = ctrl.reference(0.8, x_B, v_B, np.zeros(2), (0.0, 0.6))[0]
    p1 = ctrl.reference(0.8, x_B, v_B, np.zeros(2), (0.0, 0.6), None, [-0.05, 0.0])[0]
    assert p1[2] - p0[2] == pytest.approx(-0.05, abs=1e-14) and np.allclose(p1[3:], p0[3:])
