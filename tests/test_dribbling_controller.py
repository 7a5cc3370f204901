"""DribblingController (84)-(87): geometry of (85), tilt signs, first-order hold, set-points."""
import math

import numpy as np
import pytest

from systems.common.poses import pose_from_vector
from systems.dribbling.controller import DribblingController, DribblingControllerParams, hand_rotation
from systems.dribbling.hand import HandParams, hand_state


def test_untilted_reference_is_eq_85_and_contact_point_above_ball():
    ctrl = DribblingController(DribblingControllerParams(K_P_beta=0, K_I_beta=0, K_D_beta=0,
                                                         K_P_gamma=0, K_I_gamma=0, K_D_gamma=0))
    fp = ctrl.params.finger
    for phi, d in ((0.0, 0.6), (0.7, 0.5), (-2.0, 0.8)):
        x_B = np.array([-d * math.sin(phi), d * math.cos(phi), 0.3])
        t = 1.234
        pose, vel, tilts, _ = ctrl.reference(t, x_B, np.zeros(3), np.zeros(2), (phi, d))
        p, R = pose_from_vector(pose)
        z = float(hand_state(ctrl.params.hand, t)[0])
        assert np.allclose(p, [-(d - fp.Delta_H) * math.sin(phi), (d - fp.Delta_H) * math.cos(phi), z + fp.delta_x])
        assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
        assert np.allclose(R[:, 0], [0, 0, -1])  # palm normal (finger push direction) down
        c = p + R @ np.array([fp.delta_x, 0.0, fp.Delta_H])
        assert np.allclose(c[:2], x_B[:2]) and c[2] == pytest.approx(z)
        assert np.allclose(tilts, 0.0)


def test_tilt_signs_push_the_ball_towards_the_setpoint():
    ctrl = DribblingController()
    phi, d = 0.3, 0.5
    radial = np.array([-math.sin(phi), math.cos(phi), 0.0])
    tangential = np.array([-math.cos(phi), -math.sin(phi), 0.0])  # direction of increasing phi
    x_B = d * radial + [0, 0, 0.4]
    # ball too close (d_B < d_des) -> beta > 0 -> push direction has a +radial component
    _, _, tilts, _ = ctrl.reference(0.0, x_B, np.zeros(3), np.zeros(2), (phi, d + 0.1))
    assert tilts[0] > 0 and tilts[1] == pytest.approx(0.0, abs=1e-12)
    n = hand_rotation(phi, tilts[0], 0.0)[:, 0]
    assert n @ radial > 0
    # ball behind in phi -> gamma > 0 -> push towards increasing phi
    _, _, tilts, _ = ctrl.reference(0.0, x_B, np.zeros(3), np.zeros(2), (phi + 0.2, d))
    assert tilts[1] > 0
    assert hand_rotation(phi, 0.0, tilts[1])[:, 0] @ tangential > 0
    # saturation
    _, _, tilts, _ = ctrl.reference(0.0, x_B, np.zeros(3), np.zeros(2), (phi, d + 50.0))
    assert tilts[0] == pytest.approx(ctrl.params.max_tilt)


def test_first_order_hold_and_setpoint_input():
    from pydrake.systems.analysis import Simulator

    ctrl = DribblingController()
    ctx = ctrl.CreateDefaultContext()
    ctrl.GetInputPort("ball_position_estimate").FixValue(ctx, [0.1, 0.6, 0.4])
    ctrl.GetInputPort("ball_velocity_estimate").FixValue(ctx, [0.5, 0.2, 1.0])
    sp = ctrl.GetInputPort("setpoint").FixValue(ctx, [0.0, 0.6])
    sim = Simulator(ctrl, ctx)
    sim.AdvanceTo(0.7 + 1e-9)
    p0 = ctrl.GetOutputPort("desired_hand_pose").Eval(ctx).copy()
    v0 = ctrl.GetOutputPort("desired_hand_velocity").Eval(ctx)
    ctx.SetTime(0.7 + 0.6e-3)
    p1 = ctrl.GetOutputPort("desired_hand_pose").Eval(ctx)
    assert np.allclose(p1[:3] - p0[:3], v0[3:] * (0.6e-3 - 1e-9))
    assert np.allclose(p1[3:], p0[3:])
    # a set-point change shows up in the tilts at the next sample
    ctx.SetTime(0.7 + 1e-9)
    beta_before = ctrl.GetOutputPort("tilts").Eval(ctx)[0]
    sp.GetMutableData().set_value(np.array([0.0, 0.8]))
    sim.AdvanceTo(0.701 + 1e-9)
    beta_after = ctrl.GetOutputPort("tilts").Eval(ctx)[0]
    # (86): the proportional part jumps by K_P_beta * 0.2 (the integral moves by K_I h e only)
    assert beta_after - beta_before == pytest.approx(ctrl.params.K_P_beta * 0.2, rel=1e-2)


@pytest.mark.parametrize("kw,field", [
    (dict(hand=HandParams(p=0.7)), "hand"), (dict(K_P_beta=-1.0), "K_P_beta"), (dict(d_des=0.1), "d_des"),
    (dict(max_tilt=0.0), "max_tilt"), (dict(finger="x"), "finger"), (dict(period=0.0), "period"),
])
def test_bad_params(kw, field):
    with pytest.raises(ValueError, match=field):
        DribblingControllerParams(**kw)
