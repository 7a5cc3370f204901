"""HybridBall1D, eqs. (1)-(3): flight, impact law, contact closed form, Zeno rest, bad input."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams, BallPhase, HybridBall1D, hand_force_on_ball

FAR = 100.0  # hand height that the ball never reaches


def _fixed_hand_sim(params, z_hand, x0, accuracy=1e-9):
    builder = DiagramBuilder()
    ball = builder.AddSystem(HybridBall1D(params))
    src = builder.AddSystem(ConstantVectorSource([z_hand, 0.0, 0.0]))
    builder.Connect(src.get_output_port(), ball.GetInputPort("hand_state"))
    log = LogVectorOutput(ball.GetOutputPort("ball_state"), builder, 1e-3)
    diagram = builder.Build()
    sim = make_simulator(diagram, accuracy=accuracy)
    ctx = sim.get_mutable_context()
    bctx = ball.GetMyMutableContextFromRoot(ctx)
    ball.set_ball_state(bctx, *x0)
    return sim, ball, bctx, log


def test_ports():
    ball = HybridBall1D(BallParams())
    assert ball.num_input_ports() == 1 and ball.GetInputPort("hand_state").size() == 3
    assert [ball.get_output_port(i).get_name() for i in range(3)] == ["ball_state", "contact_force", "phase"]
    assert ball.num_continuous_states() == 2


def test_derivatives_match_eqs_1_and_2():
    pr = BallParams(K_H=300.0)
    ball = HybridBall1D(pr)
    ctx = ball.CreateDefaultContext()
    z_hand = 0.7
    ball.GetInputPort("hand_state").FixValue(ctx, [z_hand, 0.3, -1.0])
    # Free flight (1).
    ctx.SetContinuousState([0.4, -1.2])
    d = ball.EvalTimeDerivatives(ctx).CopyToVector()
    np.testing.assert_allclose(d, [-1.2, -pr.g])
    assert ball.GetOutputPort("phase").Eval(ctx)[0] == BallPhase.FREE_FLIGHT
    assert ball.GetOutputPort("contact_force").Eval(ctx)[0] == 0.0
    # Hand contact (2): z_B + r_B >= z.
    zb = 0.62
    ctx.SetContinuousState([zb, 0.5])
    d = ball.EvalTimeDerivatives(ctx).CopyToVector()
    comp = zb + pr.r_B - z_hand
    np.testing.assert_allclose(d, [0.5, -pr.K_H / pr.m_B * comp - pr.g])
    assert ball.GetOutputPort("phase").Eval(ctx)[0] == BallPhase.HAND_CONTACT
    f = ball.GetOutputPort("contact_force").Eval(ctx)[0]
    assert f == pytest.approx(-pr.K_H * comp) and f < 0
    assert f == pytest.approx(hand_force_on_ball(pr, zb, z_hand))


def test_free_flight_parabola_impact_time_and_cor_rebound():
    pr = BallParams()
    h = 1.3
    sim, ball, bctx, log = _fixed_hand_sim(pr, FAR, (h, 0.0))
    t_imp = np.sqrt(2 * (h - pr.r_B) / pr.g)
    sim.AdvanceTo(0.5 * t_imp)
    z, v = bctx.get_continuous_state_vector().CopyToVector()
    t = 0.5 * t_imp
    assert z == pytest.approx(h - 0.5 * pr.g * t * t, abs=1e-9)
    assert v == pytest.approx(-pr.g * t, abs=1e-9)
    sim.AdvanceTo(t_imp + 0.05)
    xd = bctx.get_discrete_state_vector().CopyToVector()
    assert xd[HybridBall1D.DISCRETE_N_IMPACTS] == 1
    assert xd[HybridBall1D.DISCRETE_T_IMPACT] == pytest.approx(t_imp, abs=1e-6)
    # Rebound (3): velocity right after the impact is -COR times the impact velocity.
    v_minus = -pr.g * t_imp
    z, v = bctx.get_continuous_state_vector().CopyToVector()
    dt = 0.05
    assert v == pytest.approx(-pr.COR * v_minus - pr.g * dt, abs=1e-6)
    # Apex after the bounce: r_B + COR^2 (h - r_B).
    sim.AdvanceTo(t_imp + (-pr.COR * v_minus) / pr.g)
    z, v = bctx.get_continuous_state_vector().CopyToVector()
    assert z == pytest.approx(pr.r_B + pr.COR**2 * (h - pr.r_B), abs=1e-6)


def test_contact_with_fixed_hand_is_harmonic():
    """With a motionless hand, contact is the harmonic solution about the static deflection."""
    pr = BallParams(K_H=400.0)
    z_hand = 0.9
    x0 = (0.70, 1.5)  # below the hand, moving up into it
    sim, ball, bctx, log = _fixed_hand_sim(pr, z_hand, x0, accuracy=1e-10)
    c = pr.contact_frequency
    # Time to reach the hand in free flight, then harmonic motion in contact.
    gap0 = z_hand - pr.r_B - x0[0]
    v0 = x0[1]
    t_c = (v0 - np.sqrt(v0 * v0 - 2 * pr.g * gap0)) / pr.g
    v_c = v0 - pr.g * t_c
    z_c = z_hand - pr.r_B
    z_eq = z_hand - pr.r_B - pr.g / c**2
    tt = t_c + np.linspace(0.0, 0.9 * np.pi / c, 9)[1:]
    for t in tt:
        sim.AdvanceTo(t)
        s = t - t_c
        z_exp = z_eq + (z_c - z_eq) * np.cos(c * s) + v_c / c * np.sin(c * s)
        if z_exp + pr.r_B < z_hand:
            break
        assert bctx.get_continuous_state_vector()[0] == pytest.approx(z_exp, abs=1e-7)


def test_ball_comes_to_rest_without_crossing_the_floor():
    """Zeno completion: the bounce sequence accumulates at t_Z; the ball then rests at r_B."""
    pr = BallParams()
    h = 1.0
    sim, ball, bctx, log = _fixed_hand_sim(pr, FAR, (h, 0.0))
    sim.AdvanceTo(12.0)
    xd = bctx.get_discrete_state_vector().CopyToVector()
    assert xd[HybridBall1D.DISCRETE_RESTING] == 1.0
    z, v = bctx.get_continuous_state_vector().CopyToVector()
    assert (z, v) == (pr.r_B, 0.0)
    data = log.FindLog(sim.get_context()).data()
    assert data[0].min() >= pr.r_B - 1e-9
    # Closed form: impacts k >= 1 at speeds v1 COR^(k-1); the switch happens at the first
    # impact slower than v_rest; the Zeno time t_Z = t1 + 2 v1 COR / (g (1 - COR)).
    v1 = np.sqrt(2 * pr.g * (h - pr.r_B))
    t1 = v1 / pr.g
    n_expected = int(np.floor(np.log(pr.v_rest / v1) / np.log(pr.COR))) + 2
    assert xd[HybridBall1D.DISCRETE_N_IMPACTS] == n_expected
    k = n_expected - 1  # bounces flown before resting
    t_rest = t1 + 2 * v1 * pr.COR * (1 - pr.COR**k) / (pr.g * (1 - pr.COR))
    assert xd[HybridBall1D.DISCRETE_T_IMPACT] == pytest.approx(t_rest, abs=1e-4)
    t_zeno = t1 + 2 * v1 * pr.COR / (pr.g * (1 - pr.COR))
    assert 0 < t_zeno - t_rest < 2 * pr.v_rest / (pr.g * (1 - pr.COR)) + 1e-9
    assert ball.GetOutputPort("phase").Eval(bctx)[0] == BallPhase.RESTING


def test_resting_is_absorbing_even_when_pressed():
    pr = BallParams()
    ball = HybridBall1D(pr)
    ctx = ball.CreateDefaultContext()
    ball.GetInputPort("hand_state").FixValue(ctx, [0.2, 0.0, 0.0])
    ctx.SetContinuousState([pr.r_B, 0.0])
    ctx.SetDiscreteState(np.array([1.0, 5.0, 1.0]))
    np.testing.assert_allclose(ball.EvalTimeDerivatives(ctx).CopyToVector(), [0.0, 0.0])
    # The hand still presses the ball: the force is reported.
    assert ball.GetOutputPort("contact_force").Eval(ctx)[0] == pytest.approx(-pr.K_H * (2 * pr.r_B - 0.2))


@pytest.mark.parametrize("field,value", [
    ("COR", 0.0), ("COR", 1.0), ("COR", 1.2), ("K_H", 0.0), ("K_H", -5.0), ("m_B", 0.0),
    ("r_B", -0.1), ("g", 0.0), ("m_B", np.nan), ("K_H", np.inf), ("v_rest", 0.0),
])
def test_bad_params(field, value):
    with pytest.raises(ValueError, match=field):
        BallParams(**{field: value})


def test_ball_below_floor_rejected():
    ball = HybridBall1D(BallParams())
    ctx = ball.CreateDefaultContext()
    with pytest.raises(ValueError, match="below the floor"):
        ball.set_ball_state(ctx, 0.05, 0.0)
