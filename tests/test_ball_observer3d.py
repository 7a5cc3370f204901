"""BallObserver3D (Sec. IV-D): finite-time convergence in contact, exact flight/floor prediction."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.common.poses import pose_vector
from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams
from systems.dribbling.ball6d import Ball6D, Ball6DParams
from systems.dribbling.contact import FingerParams, finger_contact, finger_stiffness
from systems.dribbling.observer3d import BallObserver3D, BallObserver3DParams

R_UP = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])


def test_converges_on_a_ball_resting_in_the_hand():
    """Static ball on an upward hand: the wrench is -m g x_EE at r_C. From a 3 cm / 0.5 m/s
    error the sliding mode reaches the true centre (to 1e-6 m) and zero velocity."""
    ball, fp = Ball6DParams(), FingerParams()
    m, g, r = ball.m_B, ball.g, ball.r_B
    p_WE = np.array([0.1, 0.2, 0.4])
    z_F = 0.15
    K = float(finger_stiffness(z_F, fp))
    d = m * g / K
    c_E = np.array([fp.delta_x + r - d, 0.01, fp.delta_z + z_F])
    c_W = p_WE + R_UP @ c_E
    _, r_C, _ = finger_contact(c_E, fp, r)
    F = np.array([-m * g, 0.0, 0.0])
    wrench = np.concatenate([F, np.cross(r_C, F)])
    # the static contact force m g = 5.9 N is below the default lateral threshold (10 N)
    obs = BallObserver3D(ball, fp, BallObserver3DParams(post_filter_hz=50.0, lateral_threshold=1.0),
                         initial_estimate=(c_W + [0.03, -0.02, 0.03], (0.5, 0.0, -0.3)))
    ctx = obs.CreateDefaultContext()
    obs.GetInputPort("contact_wrench_EE").FixValue(ctx, wrench)
    obs.GetInputPort("hand_pose").FixValue(ctx, pose_vector(p_WE, R_UP))
    sim = Simulator(obs, ctx)
    bound = obs.gains.convergence_time(BallParams(m_B=ball.m_B, r_B=ball.r_B, g=ball.g, K_H=float(finger_stiffness(fp.nominal_contact, fp))), 0.05, 3.0)
    sim.AdvanceTo(1.0)
    est = obs.GetOutputPort("ball_state_estimate").Eval(ctx)
    assert np.allclose(est[:3], c_W, atol=1e-6)
    assert np.allclose(est[3:], 0.0, atol=1e-4)
    assert obs.GetOutputPort("observer_mode").Eval(ctx)[0] == 1.0
    assert bound < 0.3
    # the third-order post-filter converges to the same point
    sim.AdvanceTo(1.5)
    assert np.allclose(obs.GetOutputPort("ball_position_filtered").Eval(ctx), c_W, atol=1e-5)
    assert np.allclose(obs.GetOutputPort("ball_velocity_filtered").Eval(ctx), 0.0, atol=1e-3)


def _ball_far_from_hand(ball):
    """Diagram builder with a Ball6D whose hand is far away (no hand contact) and the sources."""
    b = DiagramBuilder()
    plant = b.AddSystem(Ball6D(ball))
    far = b.AddSystem(ConstantVectorSource(pose_vector([10, 10, 10], np.eye(3))))
    zero6 = b.AddSystem(ConstantVectorSource(np.zeros(6)))
    b.Connect(far.get_output_port(), plant.GetInputPort("hand_pose"))
    b.Connect(zero6.get_output_port(), plant.GetInputPort("hand_spatial_velocity"))
    return b, plant, far, zero6


def test_flight_prediction_matches_ball6d_including_floor_bounce():
    """No hand contact: the observer's prediction (free flight + the shared Hunt-Crossley floor
    law) follows the simulated Ball6D drop, vertical and horizontal (no spin), to < 1 mm."""
    ball = Ball6DParams()
    b, plant, far, zero6 = _ball_far_from_hand(ball)
    x0, v0 = np.array([0.0, 0.5, 1.0]), np.array([0.0, 0.0, -1.0])
    obs = b.AddSystem(BallObserver3D(ball, initial_estimate=(x0, v0)))
    b.Connect(plant.GetOutputPort("contact_wrench_EE"), obs.GetInputPort("contact_wrench_EE"))
    b.Connect(far.get_output_port(), obs.GetInputPort("hand_pose"))
    d = b.Build()
    sim = make_simulator(d, accuracy=1e-9, max_step_size=1e-4)
    root = sim.get_mutable_context()
    plant.set_ball_state(plant.GetMyMutableContextFromRoot(root), x0, velocity=v0)
    worst = 0.0
    bounced = False
    prev_est = None
    for k in range(1, 900):
        sim.AdvanceTo(k * 1e-3 + 1e-7)
        est = obs.GetOutputPort("ball_state_estimate").Eval(obs.GetMyContextFromRoot(root))
        # predictor form: the state updated at t_k holds the estimate of x(t_k + h)
        if prev_est is not None:
            worst = max(worst, float(np.abs(prev_est[:3] - plant.GetOutputPort("ball_state").Eval(
                plant.GetMyContextFromRoot(root))[:3]).max()))
        prev_est = est.copy()
        bounced |= plant.GetOutputPort("contact_flags").Eval(plant.GetMyContextFromRoot(root))[0] > 0
    assert bounced
    assert worst < 1e-3


@pytest.mark.parametrize("field,value", [("pre_filter_hz", 0.0), ("post_filter_hz", 600.0),
                                         ("contact_threshold", 0.0), ("lateral_threshold", -1.0),
                                         ("period", 0.0), ("gains", 3)])
def test_bad_params(field, value):
    with pytest.raises(ValueError, match=field):
        BallObserver3DParams(**{field: value})


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="finger"):
        BallObserver3D(finger="x")
    with pytest.raises(ValueError, match="initial_estimate"):
        BallObserver3D(initial_estimate=((0, 0), (0, 0, 0)))
    with pytest.raises(ValueError, match="floor"):
        BallObserver3D(floor=1.0)


def test_weak_contact_corrects_only_the_vertical_channel():
    """Below lateral_threshold the horizontal estimate is left to the model (documented)."""
    ball, fp = Ball6DParams(), FingerParams()
    m, g, r = ball.m_B, ball.g, ball.r_B
    p_WE = np.array([0.1, 0.2, 0.4])
    K = float(finger_stiffness(0.15, fp))
    c_E = np.array([fp.delta_x + r - m * g / K, 0.01, fp.delta_z + 0.15])
    c_W = p_WE + R_UP @ c_E
    _, r_C, _ = finger_contact(c_E, fp, r)
    F = np.array([-m * g, 0.0, 0.0])
    start = c_W + [0.03, -0.02, 0.03]
    obs = BallObserver3D(ball, fp, initial_estimate=(start, (0.0, 0.0, 0.0)))
    ctx = obs.CreateDefaultContext()
    obs.GetInputPort("contact_wrench_EE").FixValue(ctx, np.concatenate([F, np.cross(r_C, F)]))
    obs.GetInputPort("hand_pose").FixValue(ctx, pose_vector(p_WE, R_UP))
    Simulator(obs, ctx).AdvanceTo(0.5)
    est = obs.GetOutputPort("ball_state_estimate").Eval(ctx)
    # R_UP maps world x, y to the finger plane: those stay at the start; world z converges
    assert np.allclose(est[:2], start[:2], atol=1e-9)
    assert est[2] == pytest.approx(c_W[2], abs=1e-6)


@pytest.mark.parametrize("spin_model", [True, False])
def test_floor_bounce_with_spin_against_ball6d(spin_model):
    """A spinning ball bouncing on the floor (Ball6D with LuGre friction) and the observer's
    prediction (ideal rolling: v+ = v- - k/(1+k) v_c, k = 2/3): the horizontal velocity after
    the bounce agrees to 3 % of the change with the spin model; without it the change is missed."""
    ball = Ball6DParams()
    b, plant, far, zero6 = _ball_far_from_hand(ball)
    obs = b.AddSystem(BallObserver3D(ball, params=BallObserver3DParams(spin_model=spin_model)))
    b.Connect(plant.GetOutputPort("contact_wrench_EE"), obs.GetInputPort("contact_wrench_EE"))
    b.Connect(far.get_output_port(), obs.GetInputPort("hand_pose"))
    b.Connect(zero6.get_output_port(), obs.GetInputPort("hand_spatial_velocity"))
    d = b.Build()
    sim = make_simulator(d, accuracy=1e-8, max_step_size=1e-4)
    root = sim.get_mutable_context()
    x0, v0, w0 = np.array([0.0, 0.5, 0.5]), np.array([0.3, -0.2, -1.0]), np.array([8.0, 3.0, 0.0])
    plant.set_ball_state(plant.GetMyMutableContextFromRoot(root), x0, velocity=v0, omega=w0)
    obs.set_initial_estimate(obs.GetMyMutableContextFromRoot(root), x0, v0, omega=w0)
    sim.AdvanceTo(0.5)
    true_v = plant.GetOutputPort("ball_state").Eval(plant.GetMyContextFromRoot(root))[7:9]
    est_v = obs.GetOutputPort("ball_state_estimate").Eval(obs.GetMyContextFromRoot(root))[3:5]
    change = np.linalg.norm(true_v - v0[:2])
    assert change > 0.3  # the spin matters: r omega ~ 1 m/s at the contact point
    if spin_model:
        assert np.linalg.norm(est_v - true_v) < 0.03 * change
    else:
        assert np.allclose(est_v, v0[:2]) and np.linalg.norm(est_v - true_v) > 0.9 * change


def test_lag_compensation_is_exact_on_a_parabola():
    """The post filter (three lags) delays a parabola by 3 tau xdot - 6 tau^2 a; the lag
    compensation p = y + 3 tau v + 3 tau^2 a, v = v3 + 3 tau a removes it (free flight, the
    observer predicting from the true initial state)."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from systems.common.poses import pose_vector
    from systems.common.simulation import make_simulator
    from systems.dribbling.ball6d import Ball6DParams
    from systems.dribbling.observer3d import BallObserver3D, BallObserver3DParams

    g = Ball6DParams().g
    p0, v0 = np.array([0.1, 0.5, 3.0]), np.array([0.3, -0.2, 2.0])
    errors = {}
    for comp in (False, True):
        b = DiagramBuilder()
        obs = b.AddSystem(BallObserver3D(Ball6DParams(), params=BallObserver3DParams(lag_compensation=comp),
                                         initial_estimate=(p0, v0)))
        b.Connect(b.AddSystem(ConstantVectorSource(np.zeros(6))).get_output_port(), obs.GetInputPort("contact_wrench_EE"))
        b.Connect(b.AddSystem(ConstantVectorSource(pose_vector([9, 9, 9], np.eye(3)))).get_output_port(),
                  obs.GetInputPort("hand_pose"))
        sim = make_simulator(b.Build())
        ctx = obs.GetMyContextFromRoot(sim.get_context())
        t = 0.4          # the filters (tau = 6.4 ms) have settled; the ball is still in the air
        sim.AdvanceTo(t + 1e-9)
        # the last update at t wrote the prediction for t + 1 ms (predictor form)
        tp = t + 1e-3
        truth_p = p0 + v0 * tp + 0.5 * np.array([0, 0, -g]) * tp ** 2
        truth_v = v0 + np.array([0, 0, -g]) * tp
        errors[comp] = (np.linalg.norm(obs.GetOutputPort("ball_position_filtered").Eval(ctx) - truth_p),
                        np.linalg.norm(obs.GetOutputPort("ball_velocity_filtered").Eval(ctx) - truth_v))
    assert errors[False][0] > 0.01                     # 3 tau |v| = 19 ms x 2.1 m/s
    assert errors[True][0] < 1e-9 and errors[True][1] < 1e-8        # exact for the sampled lags
