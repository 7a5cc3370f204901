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
                                         ("lateral_update", "median"), ("lateral_model_error", -1.0),
                                         ("lateral_process_noise", (1e-3, -1.0)), ("lateral_initial_std", (0.0, 0.1)),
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
    """The post filter (three sampled lags, tau_e = h (1 - alpha) / alpha) delays a parabola by
    3 tau_e xdot - 6 tau_e^2 a; the lag compensation p = y + 3 tau_e v + 3 tau_e^2 a,
    v = v3 + (3 tau_e + h / 2) a removes it along gravity (free flight, the observer predicting
    from the true initial state); the horizontal outputs are the plain post filter's, or exact too
    with ``horizontal_lag_compensation`` (the constant velocity has no acceleration to lead)."""
    g = Ball6DParams().g
    p0, v0 = np.array([0.1, 0.5, 3.0]), np.array([0.3, -0.2, 2.0])
    out = {}
    for comp in (False, True, "all"):
        b = DiagramBuilder()
        obs = b.AddSystem(BallObserver3D(Ball6DParams(), params=BallObserver3DParams(
                              lag_compensation=bool(comp), horizontal_lag_compensation=comp == "all"),
                                         initial_estimate=(p0, v0)))
        b.Connect(b.AddSystem(ConstantVectorSource(np.zeros(6))).get_output_port(), obs.GetInputPort("contact_wrench_EE"))
        b.Connect(b.AddSystem(ConstantVectorSource(pose_vector([9, 9, 9], np.eye(3)))).get_output_port(),
                  obs.GetInputPort("hand_pose"))
        sim = make_simulator(b.Build())
        ctx = obs.GetMyContextFromRoot(sim.get_context())
        t = 0.4          # the filters (tau = 6.4 ms) have settled; the ball is still in the air
        sim.AdvanceTo(t + 1e-9)
        out[comp] = (obs.GetOutputPort("ball_position_filtered").Eval(ctx).copy(),
                     obs.GetOutputPort("ball_velocity_filtered").Eval(ctx).copy())
    # the last update at t wrote the prediction for t + 1 ms (predictor form)
    tp = t + 1e-3
    truth_p = p0 + v0 * tp + 0.5 * np.array([0, 0, -g]) * tp ** 2
    truth_v = v0 + np.array([0, 0, -g]) * tp
    assert abs(out[False][0][2] - truth_p[2]) > 0.01                        # 3 tau |zdot| = 19 ms x 2.1 m/s
    assert abs(out[True][0][2] - truth_p[2]) < 1e-9 and abs(out[True][1][2] - truth_v[2]) < 1e-8   # exact
    np.testing.assert_array_equal(out[True][0][:2], out[False][0][:2])     # horizontally: the plain filter
    np.testing.assert_array_equal(out[True][1][:2], out[False][1][:2])
    a = 1.0 - np.exp(-2.0 * np.pi * BallObserver3DParams().post_filter_hz * 1e-3)
    np.testing.assert_allclose(out[True][0][:2], truth_p[:2] - 3e-3 * (1.0 - a) / a * v0[:2], atol=1e-9)
    np.testing.assert_allclose(out["all"][0], truth_p, atol=1e-9)
    np.testing.assert_allclose(out["all"][1], truth_v, atol=1e-8)


def _two_lags(x, alpha):
    """The pre-filter (two equal sampled first-order lags) on the rows of x."""
    y1, y2 = np.zeros(x.shape[1:]), np.zeros(x.shape[1:])
    out = np.empty_like(x)
    for k in range(len(x)):
        y1 += alpha * (x[k] - y1)
        y2 += alpha * (y1 - y2)
        out[k] = y2
    return out


@pytest.mark.parametrize("cutoff", [5.0, 50.0, 200.0, 450.0])
def test_pre_filter_noise_gain_is_the_squared_sum_of_its_impulse_response(cutoff):
    """alpha (1 + beta^2) / (1 + beta)^3 against the impulse response of the two lags summed."""
    from systems.dribbling.observer3d import _pt1_alpha, pre_filter_noise_gain

    a = _pt1_alpha(cutoff, 1e-3)
    impulse = np.zeros((20000, 1))
    impulse[0] = 1.0
    h = _two_lags(impulse, a)[:, 0]
    assert pre_filter_noise_gain(cutoff, 1e-3) == pytest.approx(float(h @ h), rel=1e-9)


def test_pre_filter_corner_follows_the_stated_noise():
    """The derived corner: 200 Hz without noise; with noise the one whose filtered noise moves the
    (64)-(65) ball position by exactly the tolerance at |F| = lateral_threshold, falling as the
    noise grows. Cross-check by Monte Carlo: white wrench noise on a 10 N contact at the nominal
    contact point, filtered at the derived corner, scatters the ball position of
    ``ball_position_from_wrench`` by the tolerance (to the linearisation's accuracy)."""
    from systems.dribbling.contact import ball_position_from_wrench, finger_contact
    from systems.dribbling.observer3d import (
        PRE_FILTER_MAX_HZ,
        _pt1_alpha,
        hand_lever,
        pre_filter_for_noise,
        pre_filter_noise_gain,
    )

    fp, r_B = FingerParams(), Ball6DParams().r_B
    p = BallObserver3DParams()
    assert BallObserver3D(Ball6DParams(), fp, p).pre_filter_hz == PRE_FILTER_MAX_HZ
    lever = hand_lever(fp)
    assert lever == pytest.approx(np.hypot(fp.delta_x, fp.Delta_H))
    corners = []
    for scale in (1.0, 2.0, 4.0):
        sF, sM = 0.5 * scale, 0.05 * scale
        obs = BallObserver3D(Ball6DParams(), fp, BallObserver3DParams(wrench_noise=(sF, sM)))
        f = obs.pre_filter_hz
        corners.append(f)
        G = pre_filter_noise_gain(f, 1e-3)
        assert np.sqrt(G * (sM ** 2 + (lever * sF) ** 2)) / p.lateral_threshold == pytest.approx(p.noise_tolerance,
                                                                                                  rel=1e-6)
        assert f == pytest.approx(pre_filter_for_noise(sF, sM, lever=lever, force=p.lateral_threshold,
                                                       stiffness=float(finger_stiffness(fp.nominal_contact, fp)),
                                                       tolerance=p.noise_tolerance))
    assert corners[0] > corners[1] > corners[2]
    # Monte Carlo at the x1 noise (0.5 N, 0.05 Nm): the ball at the nominal contact point, 10 N
    sF, sM, f = 0.5, 0.05, corners[0]
    G_x1 = pre_filter_noise_gain(f, 1e-3)
    K = float(finger_stiffness(fp.nominal_contact, fp))
    F_n = p.lateral_threshold
    c_E = np.array([fp.delta_x + r_B - F_n / K, 0.0, fp.Delta_H])
    _, r_C, _ = finger_contact(c_E, fp, r_B)
    F = np.array([-F_n, 0.0, 0.0])
    w0 = np.concatenate([F, np.cross(r_C, F)])
    rng = np.random.default_rng(7)
    n = 40000
    noisy = w0 + rng.standard_normal((n, 6)) * np.array([sF] * 3 + [sM] * 3)
    filt = _two_lags(noisy - w0, _pt1_alpha(f, 1e-3)) + w0
    pos = np.array([ball_position_from_wrench(w, fp, r_B) for w in filt[200:]])
    std = pos.std(axis=0)
    # along the finger the bound is tight (lever |r_C|: the normal force's noise tilts the line of
    # action about the {EE} origin); across it the lever is delta_x only; along the normal the
    # compression's noise and the stiffness K(z_F) at the scattered contact point stay below it
    assert std[2] == pytest.approx(p.noise_tolerance, rel=0.1)
    assert std[1] == pytest.approx(np.sqrt(G_x1 * (sM ** 2 + (fp.delta_x * sF) ** 2)) / F_n, rel=0.1)
    assert np.sqrt(G_x1) * sF / K < std[0] < p.noise_tolerance


@pytest.mark.parametrize("kwargs,field", [({"wrench_noise": (-0.1, 0.0)}, "wrench_noise"),
                                          ({"wrench_noise": (0.5,)}, "wrench_noise"),
                                          ({"wrench_noise": (float("nan"), 0.0)}, "wrench_noise"),
                                          ({"noise_tolerance": 0.0}, "noise_tolerance"),
                                          ({"pre_filter_hz": -5.0}, "pre_filter_hz")])
def test_bad_noise_params(kwargs, field):
    with pytest.raises(ValueError, match=field):
        BallObserver3DParams(**kwargs)


def test_with_wrench_noise_states_the_chain_noise_unless_given():
    from systems.dribbling.observer3d import with_wrench_noise

    assert with_wrench_noise(None, (0.5, 0.05)).wrench_noise == (0.5, 0.05)
    own = BallObserver3DParams(wrench_noise=(2.0, 0.2))
    assert with_wrench_noise(own, (0.5, 0.05)) is own
    fixed = BallObserver3DParams(pre_filter_hz=50.0)
    assert BallObserver3D(params=with_wrench_noise(fixed, (0.5, 0.05))).pre_filter_hz == 50.0
    with pytest.raises(ValueError, match="BallObserver3DParams"):
        with_wrench_noise({"pre_filter_hz": 50.0}, (0.5, 0.05))
