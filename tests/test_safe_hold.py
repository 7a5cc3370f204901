"""Losing gracefully: the lost-ball supervisor, the stop polynomials and the arms' safe hold."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.common.hermite import bounded_stop, polynomial_derivatives, stop_polynomial
from systems.dribbling.controller import DribblingController, DribblingControllerParams
from systems.dribbling.safe_hold import BallLossSupervisor, HoldingTrajectory, SafeHoldParams


@pytest.mark.parametrize("m", [3, 5])
def test_stop_polynomial_matches_the_start_and_ends_at_rest(m):
    rng = np.random.default_rng(m)
    d0, x1, T = rng.normal(size=(m, 4)), rng.normal(size=4), 0.37
    c = stop_polynomial(d0, x1, T)
    np.testing.assert_allclose(polynomial_derivatives(c, 0.0, m - 1), d0, atol=1e-10)
    end = np.zeros((m, 4))
    end[0] = x1
    np.testing.assert_allclose(polynomial_derivatives(c, T, m - 1), end, atol=1e-8)
    # the derivatives are those of the polynomial (central differences of the position)
    h, s = 1e-5, 0.2
    fd = (polynomial_derivatives(c, s + h, 0)[0] - polynomial_derivatives(c, s - h, 0)[0]) / (2 * h)
    np.testing.assert_allclose(polynomial_derivatives(c, s, 1)[1], fd, rtol=1e-6, atol=1e-8)


def test_bounded_stop_meets_the_speed_bound_or_reports_the_least_excess():
    d0 = np.array([[0.0], [1.0], [30.0]])         # fast and accelerating away from the rest point
    c, T = bounded_stop(d0, [0.0], 0.5, [1.2])
    s = np.linspace(0.0, T, 400)
    speed = np.abs([polynomial_derivatives(c, si, 1)[1, 0] for si in s])
    assert speed.max() <= 1.2 * (1 + 1e-3)
    c5, T5 = stop_polynomial(d0, [0.0], 0.5), 0.5
    assert np.abs([polynomial_derivatives(c5, si, 1)[1, 0] for si in np.linspace(0, T5, 400)]).max() > 1.2


def test_supervisor_latches_on_a_missing_contact_and_on_a_ball_out_of_reach():
    p = SafeHoldParams(cycle=0.5, no_contact_cycles=2.0, first_contact_time=1.0, reach_radius=0.2)
    sup = BallLossSupervisor(p)
    sp = (0.0, 0.6)                                 # the set-point position (0, 0.6) in {W}
    near = np.array([0.05, 0.6, 0.5])
    s = np.array([0.0, -1.0, 0.0, -1.0])
    s = sup.decide(0.9, s, False, near, sp)
    assert s[0] == 0                                # no contact yet, before first_contact_time
    assert sup.decide(1.001, s, False, near, sp)[2] == 1    # none by then: lost
    s = sup.decide(0.9, s, True, near, sp)          # a contact at 0.9
    assert sup.decide(1.9, s, False, near, sp)[0] == 0      # 1.0 s = 2 cycles: not yet
    lost = sup.decide(1.901, s, False, near, sp)
    assert lost[0] == 1 and lost[1] == pytest.approx(1.901) and lost[2] == 1
    assert sup.decide(2.5, lost, True, near, sp)[0] == 1    # latched, even if a contact comes
    far = sup.decide(1.0, s, True, np.array([0.0, 0.81, 0.5]), sp)
    assert far[0] == 1 and far[2] == 2              # 0.21 m from the set-point: out of reach
    # the reach is measured from the set-point, wherever it is (phi = 90 deg: (-0.6, 0))
    assert sup.decide(1.0, s, True, np.array([-0.6, 0.1, 0.5]), (np.pi / 2, 0.6))[0] == 0


def test_holding_trajectory_leaves_the_plan_continuously_and_holds_at_rest():
    n, q_rest = 2, np.array([0.3, -0.2])
    hold = HoldingTrajectory(q_rest, max_speed=[4.0, 4.0], stop_duration=0.4)
    ctx = hold.CreateDefaultContext()
    w = 3.0

    def plan(t):                                    # a moving plan sin(w t + i) and its four derivatives
        return np.concatenate([w ** k * np.sin(w * t + np.arange(n) + k * np.pi / 2) for k in range(5)])

    port = hold.GetInputPort("desired_trajectory")
    hold.GetInputPort("hold").FixValue(ctx, [0.0])
    sim = Simulator(hold, ctx)
    for t in np.arange(0.0, 0.5, 1e-3):
        port.FixValue(ctx, plan(t))
        sim.AdvanceTo(t)
    np.testing.assert_allclose(hold.GetOutputPort("desired_trajectory").Eval(ctx), plan(ctx.get_time()))
    hold.GetInputPort("hold").FixValue(ctx, [1.0])
    sim.AdvanceTo(ctx.get_time() + 1e-3)            # the update at the present tick switches
    st = ctx.get_discrete_state(0).get_value()
    t_switch, D = st[0], st[1]
    assert t_switch == pytest.approx(0.499)
    stop0 = hold.stop(st[2:].reshape(10, n), D, 0.0).ravel()
    np.testing.assert_allclose(stop0, plan(t_switch), atol=1e-9)    # C^4 at the switch
    port.FixValue(ctx, plan(t_switch + 5.0))                        # the plan moves on: ignored
    speeds = []
    for t in np.arange(t_switch + 0.01, t_switch + 3.0, 1e-2):
        sim.AdvanceTo(t)
        speeds.append(np.abs(hold.GetOutputPort("desired_trajectory").Eval(ctx)[n:2 * n]))
    assert np.max(speeds) <= 4.0 * (1 + 1e-3)
    out = hold.GetOutputPort("desired_trajectory").Eval(ctx)
    np.testing.assert_allclose(out[:n], q_rest)
    np.testing.assert_allclose(out[n:], 0.0)


def test_controller_hold_stops_the_hand_at_the_rest_height():
    """After ``hold`` the dribbling controller no longer follows the ball: from the switch the
    hand position is continuous, its speed stays within the (84) envelope A 5 pi / (4 T), and
    it comes to rest with the finger plane at ``hand.z_start``."""
    pr = DribblingControllerParams()
    c = DribblingController(pr)
    ctx = c.CreateDefaultContext()
    c.GetInputPort("ball_position_estimate").FixValue(ctx, [0.0, 0.65, 0.5])
    c.GetInputPort("ball_velocity_estimate").FixValue(ctx, [0.0, 0.0, 0.0])
    c.GetInputPort("hold").FixValue(ctx, [0.0])
    sim = Simulator(c, ctx)
    sim.AdvanceTo(2.0445)                           # the fast half-wave: the hand moves down fast
    p_before = c.GetOutputPort("desired_hand_pose").Eval(ctx)[:3].copy()
    c.GetInputPort("hold").FixValue(ctx, [1.0])
    c.GetInputPort("ball_position_estimate").FixValue(ctx, [0.3, 0.9, 0.5])   # the ball runs away
    v_max = pr.hand.A * 5 * np.pi / (4 * pr.hand.T)
    prev, speeds = p_before, []
    for t in np.arange(2.0455, 4.0, 1e-3):
        sim.AdvanceTo(t)
        p = c.GetOutputPort("desired_hand_pose").Eval(ctx)[:3].copy()
        speeds.append(np.linalg.norm(p - prev) / 1e-3)
        prev = p
    assert max(speeds) <= v_max * 1.01
    np.testing.assert_allclose(p[:2], p_before[:2], atol=2e-3)    # not chasing the ball
    R = c.GetOutputPort("desired_hand_pose").Eval(ctx)[3:12].reshape(3, 3, order="F")
    plane = p[2] + R[2] @ np.array([pr.finger.delta_x, 0.0, pr.finger.Delta_H])
    assert plane == pytest.approx(pr.hand.z_start, abs=1e-9)
    np.testing.assert_allclose(c.GetOutputPort("desired_hand_velocity").Eval(ctx), 0.0, atol=1e-12)


def test_lwr_holds_safely_after_the_ball_is_knocked_away():
    """The LWR loop with the ball knocked away in flight (3 m/s sideways at 0.6 s): the
    supervisor detects the missing contacts from the estimated force, the hand stops and holds;
    after the hold's onset no joint moves faster, and no motor needs more torque, than while
    dribbling, the hand stays within the (84) speed envelope, and it ends at rest. The hold is
    simulated for 1.5 s: with the apex-energy feedback (the LWR's default) the hand dribbles at a
    larger amplitude (0.20 m at the onset), and 1.0 s after the onset the flexible joints still
    turned at 0.058 rad/s (0.030 rad/s without the feedback), 1.5 s after it at 0.009 rad/s."""
    from diagrams.dribbling.arm import simulate_dribbling_arm

    pr = DribblingControllerParams()
    r = simulate_dribbling_arm(duration=4.0, ball_push=(0.6, 3.0, 0.0), hold_duration=1.5)
    h = r.meta["safe_hold"]
    assert r.ball_lost and h["reason"] == "no_contact"
    last_contact = r.t[np.where(r.contact_flags[:, 1] > 0.5)[0][-1]]
    assert h["onset"] == pytest.approx(last_contact + 2 * pr.hand.T, abs=0.02)
    assert r.t[-1] == pytest.approx(float(r.reason.split("t = ")[1].split(" s")[0]) + 1.5, abs=2e-3)
    before = np.array(h["peak_motor_torque_before"])   # joints 1, 3, 5, 7 carry ~1e-4 Nm (a planar motion)
    assert np.all(np.array(h["peak_motor_torque"]) <= before + 1e-3 * before.max())
    before = np.array(h["peak_joint_speed_before"])
    assert np.all(np.array(h["peak_joint_speed"]) <= before + 1e-3 * before.max())
    assert h["peak_hand_speed"] <= pr.hand.A * 5 * np.pi / (4 * pr.hand.T)
    assert h["final_hand_speed"] < 0.01 and h["final_joint_speed"] < 0.05


@pytest.mark.slow
def test_elastic_arm_holds_at_its_start_posture_after_the_ball_is_knocked_away():
    """The elastic arm (sigma 1.8 deg, the fingers) with the ball knocked away at 1 s: the
    supervisor's hold takes the link plan on the C^4 stop to the start posture, where the arm
    comes to rest; no motor saturates during the hold (the logged torque is the applied one,
    clipped at the limits, so the bound is 90 % of each: measured at most 0.81, joint 2, which
    reached its limit while dribbling; 1.80 s onset; after it the peak joint speeds are up to 1.3
    times those of dribbling, the ESP+ transient of a 0.5 s stop through the springs, and joint 1
    needs 35 Nm against 22 Nm while dribbling)."""
    from diagrams.dribbling.elastic_arm import ElasticArmDribbleParams, simulate_elastic_arm_dribbling
    from systems.elastic.arm import hasy_arm_params

    p = ElasticArmDribbleParams(ball_push=(1.0, 3.0, 0.0), hold_duration=1.5)
    r = simulate_elastic_arm_dribbling(duration=4.0, sigma_deg=1.8, hand="fingers", params=p)
    h = r.meta["safe_hold"]
    assert r.ball_lost and h["reason"] == "no_contact" and h["held"] >= 1.5
    limits = np.array(hasy_arm_params().torque_limits, float)
    assert np.all(np.array(h["peak_motor_torque"]) <= 0.9 * limits), np.array(h["peak_motor_torque"]) / limits
    assert h["final_joint_speed"] < 1e-3 and h["final_hand_speed"] < 1e-3
    np.testing.assert_allclose(r.q[-1], r.q_desired[0], atol=0.02)     # at the plan's start posture


def test_a_commanded_set_point_change_is_not_a_lost_ball():
    """The Fig. 35 change (45 deg in phi_B, 0.6 -> 0.67 m: the goal moves 0.49 m) leaves the ball
    in reach while it is on the set-point's path (the arc from the old to the new set-point), and
    out of reach when it leaves that path by more than reach_radius."""
    p = SafeHoldParams(cycle=0.5, reach_radius=0.25)
    sup = BallLossSupervisor(p)
    old, new = (0.0, 0.6), (np.radians(45.0), 0.67)
    memory = sup.remember(sup.remember(np.full(4, np.nan), old), new)
    np.testing.assert_array_equal(memory, [*old, *new])
    np.testing.assert_array_equal(sup.remember(memory, new), memory)       # unchanged set-point: kept
    s = np.array([0.0, -1.0, 0.0, 0.95])                                   # a contact at 0.95 s
    at_old = np.array([0.0, 0.6, 0.5])                                     # the ball still at the old goal
    assert BallLossSupervisor.distance_to_path(at_old, new) > 0.45         # 0.49 m from the new goal ...
    assert sup.decide(1.0, s, True, at_old, new, previous_setpoint=memory[:2])[0] == 0   # ... but in reach
    assert sup.decide(1.0, s, True, at_old, new)[2] == 2                  # (the old rule: out of reach)
    half = (np.radians(22.5), 0.635)                                      # half-way along the arc
    mid = np.array([-0.635 * np.sin(half[0]), 0.635 * np.cos(half[0]), 0.5])
    assert BallLossSupervisor.distance_to_path(mid, new, old) < 1e-3
    off = mid + np.array([0.0, 0.3, 0.0])                                 # 0.3 m off the path
    assert sup.decide(1.0, s, True, off, new, previous_setpoint=old)[2] == 2


def test_the_supervisor_in_a_diagram_remembers_the_previous_set_point():
    sup = BallLossSupervisor(SafeHoldParams(cycle=0.5, first_contact_time=10.0, reach_radius=0.25))
    ctx = sup.CreateDefaultContext()
    sup.GetInputPort("observer_mode").FixValue(ctx, [1.0])
    sup.GetInputPort("ball_position_estimate").FixValue(ctx, [0.0, 0.6, 0.5])
    sp = sup.GetInputPort("setpoint")
    sp.FixValue(ctx, [0.0, 0.6])
    sim = Simulator(sup, ctx)
    sim.AdvanceTo(0.01)
    sp.FixValue(ctx, [np.radians(45.0), 0.67])                           # the goal jumps 0.5 m
    sim.AdvanceTo(0.02)
    assert sup.GetOutputPort("hold").Eval(ctx)[0] == 0
    sup.GetInputPort("ball_position_estimate").FixValue(ctx, [0.6, 0.6, 0.5])   # 0.6 m to the side
    sim.AdvanceTo(0.03)
    assert sup.GetOutputPort("hold").Eval(ctx)[0] == 1
