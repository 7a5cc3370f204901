"""The horizontal channel of ``BallObserver3D``: a per-axis Kalman update of position and velocity
with the (64)-(65) point as measurement of variance R(|F|) (``lateral_measurement_variance``)."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.common.poses import pose_vector
from systems.dribbling.ball6d import Ball6DParams
from systems.dribbling.contact import FingerParams, ball_position_from_wrench, finger_contact, finger_stiffness
from systems.dribbling.observer3d import (
    BallObserver3D,
    BallObserver3DParams,
    compression_at_estimate,
    hand_lever,
    kalman_horizontal_acceleration,
    kalman_predict,
    kalman_update,
    lateral_measurement_variance,
)

R_UP = np.column_stack([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]])
H = 1e-3


def _riccati(P, q, R, h, steps):
    """The textbook recursion with full matrices: P+ = (I - K H) P, P- = A P+ A^T + Q."""
    A = np.array([[1.0, h], [0.0, 1.0]])
    Q = q * np.array([[h ** 3 / 3, h ** 2 / 2], [h ** 2 / 2, h]])
    Hm = np.array([[1.0, 0.0]])
    for _ in range(steps):
        K = P @ Hm.T / (Hm @ P @ Hm.T + R)
        P = (np.eye(2) - K @ Hm) @ P
        P = A @ P @ A.T + Q
    return P


def test_covariance_is_the_riccati_recursion_and_the_estimate_unbiased():
    """A constant-velocity ball measured in Gaussian noise of known R, on many independent axes at
    once: the filter's covariance is the Riccati recursion's (exact), and over the axes the
    estimate's error has mean zero and the covariance the filter states (Monte Carlo, 4000 axes)."""
    rng = np.random.default_rng(1)
    n, q, R, steps = 4000, 0.0, 0.02 ** 2, 150
    P0 = np.array([0.05 ** 2, 0.0, 0.2 ** 2])
    truth = np.column_stack([rng.normal(0.0, 0.05, n), rng.normal(0.0, 0.2, n)])   # drawn from the prior
    x = np.zeros((n, 2))
    P = np.tile(P0, (n, 1))
    for _ in range(steps):
        kalman_update(x, P, truth[:, 0] + rng.normal(0.0, math.sqrt(R), n), R)
        kalman_predict(x, P, np.zeros(n), H, q)
        truth[:, 0] += truth[:, 1] * H
    ref = _riccati(np.array([[P0[0], P0[1]], [P0[1], P0[2]]]), q, R, H, steps)
    np.testing.assert_allclose(P[0], [ref[0, 0], ref[0, 1], ref[1, 1]], rtol=1e-10)
    err = x - truth
    se = np.sqrt(np.array([P[0, 0], P[0, 2]]) / n)
    assert np.all(np.abs(err.mean(axis=0)) < 4.0 * se)                     # unbiased
    C = np.cov(err.T)
    np.testing.assert_allclose([C[0, 0], C[0, 1], C[1, 1]], P[0], rtol=0.1)  # the stated covariance
    assert P[0, 0] < 0.3 * R                                                  # it averaged the samples


def test_prediction_with_process_noise_and_a_known_acceleration():
    """kalman_predict over h: x + v h + a h^2 / 2, v + a h; P = A P A^T + q [[h^3/3, h^2/2], [h^2/2, h]]."""
    x = np.array([[0.1, -0.4]])
    P = np.array([[1e-4, 2e-5, 3e-3]])
    h, q, a = 0.01, 0.5, 2.0
    kalman_predict(x, P, np.array([a]), h, q)
    np.testing.assert_allclose(x[0], [0.1 - 0.4 * h + 0.5 * a * h * h, -0.4 + a * h], rtol=1e-14)
    A = np.array([[1.0, h], [0.0, 1.0]])
    ref = A @ np.array([[1e-4, 2e-5], [2e-5, 3e-3]]) @ A.T + q * np.array([[h ** 3 / 3, h ** 2 / 2], [h ** 2 / 2, h]])
    np.testing.assert_allclose(P[0], [ref[0, 0], ref[0, 1], ref[1, 1]], rtol=1e-14)


def test_measurement_variance_is_the_scatter_of_64_65_under_white_wrench_noise():
    """R(|F|) = (sigma_0^2 + sigma_M^2 + l^2 sigma_F^2) / |F|^2 (sigma_0 = 0): the along-finger
    scatter of ``ball_position_from_wrench`` under white wrench noise at the nominal contact
    point (Monte Carlo, 20000 samples, 10 N and 5 N), and 1 / |F|^2 exactly."""
    fp, r_B = FingerParams(), Ball6DParams().r_B
    K = float(finger_stiffness(fp.nominal_contact, fp))
    rng = np.random.default_rng(0)
    sF, sM = 0.5, 0.05
    for F_n in (10.0, 5.0):
        c_E = np.array([fp.delta_x + r_B - F_n / K, 0.0, fp.Delta_H])
        _, r_C, _ = finger_contact(c_E, fp, r_B)
        F = np.array([-F_n, 0.0, 0.0])
        w0 = np.concatenate([F, np.cross(r_C, F)])
        noise = np.column_stack([rng.normal(0, sF, (20000, 3)), rng.normal(0, sM, (20000, 3))])
        z = np.array([ball_position_from_wrench(w0 + d, fp, r_B)[2] for d in noise])   # along the finger
        R = lateral_measurement_variance(F_n, (sF, sM), lever=hand_lever(fp), model_error=0.0)
        assert z.std() == pytest.approx(math.sqrt(R), rel=0.08)
    assert lateral_measurement_variance(5.0, (sF, sM), lever=0.2, model_error=0.03) == pytest.approx(
        4.0 * lateral_measurement_variance(10.0, (sF, sM), lever=0.2, model_error=0.03), rel=1e-14)
    with pytest.raises(ValueError, match="force"):
        lateral_measurement_variance(0.0, (sF, sM), lever=0.2, model_error=0.03)
    with pytest.raises(ValueError, match="model_error"):
        lateral_measurement_variance(1.0, (sF, sM), lever=0.2, model_error=-1.0)


def _weak_contact(params=None, t_end=0.5, settled_pre_filter=False):
    """The observer on a ball resting on the finger with |F| = m g (5.9 N), started 3 cm off in
    world x and z and 2 cm in y: (observer, context, true centre, start, |F|)."""
    ball, fp = Ball6DParams(), FingerParams()
    m, g, r = ball.m_B, ball.g, ball.r_B
    p_WE = np.array([0.1, 0.2, 0.4])
    K = float(finger_stiffness(0.15, fp))
    c_E = np.array([fp.delta_x + r - m * g / K, 0.01, fp.delta_z + 0.15])
    c_W = p_WE + R_UP @ c_E
    _, r_C, _ = finger_contact(c_E, fp, r)
    F = np.array([-m * g, 0.0, 0.0])
    start = c_W + [0.03, -0.02, 0.03]
    obs = BallObserver3D(ball, fp, params, initial_estimate=(start, (0.0, 0.0, 0.0)))
    ctx = obs.CreateDefaultContext()
    wrench = np.concatenate([F, np.cross(r_C, F)])
    obs.GetInputPort("contact_wrench_EE").FixValue(ctx, wrench)
    obs.GetInputPort("hand_pose").FixValue(ctx, pose_vector(p_WE, R_UP))
    if settled_pre_filter:      # both lags of the pre-filter at the wrench already
        ctx.get_mutable_discrete_state(obs._pre).set_value(np.tile(wrench, 2))
    Simulator(obs, ctx).AdvanceTo(t_end)
    return obs, ctx, c_W, start, m * g


def test_sliding_default_corrects_only_the_vertical_channel_at_a_weak_contact():
    """The default "sliding" channel: below lateral_threshold (10 N) the horizontal estimate is
    left to the model, so at 5.9 N world x, y stay at the start while world z converges."""
    obs, ctx, c_W, start, _ = _weak_contact(BallObserver3DParams(), t_end=0.5)
    est = obs.GetOutputPort("ball_state_estimate").Eval(ctx)
    # R_UP maps world x, y to the finger plane: those stay at the start; world z converges
    assert np.allclose(est[:2], start[:2], atol=1e-9)
    assert est[2] == pytest.approx(c_W[2], abs=1e-6)


def test_a_weak_contact_moves_the_estimate_by_the_gains_share():
    """One update on a 5.9 N contact (under the former 10 N gate) from the prior covariance
    diag(sigma_p^2, sigma_v^2): the horizontal estimate moves by K = sigma_p^2 / (sigma_p^2 + R(|F|))
    of the error (exact); a stiffer sensing-chain error (larger R) moves it less; the velocity
    moves by P_pv / S = 0 (no prior correlation); the covariance state is (1 - K) sigma_p^2 plus
    the prediction's share."""
    p = BallObserver3DParams(lateral_update="kalman")
    obs, ctx, c_W, start, F = _weak_contact(p, t_end=H, settled_pre_filter=True)
    est = obs.GetOutputPort("ball_state_estimate").Eval(ctx)
    R = obs.lateral_variance_at_1N / F ** 2
    s0 = p.lateral_initial_std[0] ** 2
    K = s0 / (s0 + R)
    assert 0.9 < K < 1.0
    np.testing.assert_allclose(est[:2] - start[:2], K * (c_W[:2] - start[:2]), rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(est[3:5], 0.0, atol=1e-15)
    cov = ctx.get_discrete_state(obs._cov).get_value().reshape(2, 3)
    sv2 = p.lateral_initial_std[1] ** 2
    q = p.lateral_process_noise[1]
    pp = (1 - K) * s0 + H * H * sv2 + q * H ** 3 / 3
    np.testing.assert_allclose(cov[:, 0], pp, rtol=1e-12)
    # a noisier chain: the same contact moves the estimate by its smaller gain
    noisy = BallObserver3DParams(lateral_update="kalman", lateral_model_error=0.3)
    obs2, ctx2, _, _, _ = _weak_contact(noisy, t_end=H, settled_pre_filter=True)
    K2 = s0 / (s0 + obs2.lateral_variance_at_1N / F ** 2)
    assert K2 < 0.5 * K
    np.testing.assert_allclose(obs2.GetOutputPort("ball_state_estimate").Eval(ctx2)[:2] - start[:2],
                               K2 * (c_W[:2] - start[:2]), rtol=1e-9, atol=1e-15)


def test_weak_contacts_do_not_lock_the_horizontal_channel_out():
    """A ball resting on the finger at 5.9 N (the former gate locked it out at 10 N): the
    horizontal estimate converges to the (64)-(65) point, and the covariance to the Riccati
    recursion's steady state, also with a chain 10x noisier (it converges, slower)."""
    for error, t_end in ((0.03, 0.5), (0.3, 2.0)):
        p = BallObserver3DParams(lateral_update="kalman", lateral_model_error=error)
        obs, ctx, c_W, start, F = _weak_contact(p, t_end=t_end)
        est = obs.GetOutputPort("ball_state_estimate").Eval(ctx)
        np.testing.assert_allclose(est[:3], c_W, atol=1e-4)
        np.testing.assert_allclose(est[3:], 0.0, atol=1e-3)
        cov = ctx.get_discrete_state(obs._cov).get_value().reshape(2, 3)
        R = obs.lateral_variance_at_1N / F ** 2
        q = p.lateral_process_noise[1]
        sp, sv = p.lateral_initial_std
        # the settled pre-filter: the contact starts once |F| > contact_threshold; compare the
        # steady state (the recursion from any prior, many steps)
        ref = _riccati(np.diag([sp ** 2, sv ** 2]), q, R, H, 20000)
        np.testing.assert_allclose(cov[0], [ref[0, 0], ref[0, 1], ref[1, 1]], rtol=1e-3)
        assert cov[0, 0] < 0.2 * R


def test_set_initial_estimate_resets_the_covariance():
    p = BallObserver3DParams(lateral_update="kalman", lateral_initial_std=(0.02, 0.3))
    obs, ctx, _, _, _ = _weak_contact(p, t_end=0.05)
    assert ctx.get_discrete_state(obs._cov).get_value()[0] < 0.02 ** 2
    obs.set_initial_estimate(ctx, (0.0, 0.6, 0.6))
    np.testing.assert_allclose(ctx.get_discrete_state(obs._cov).get_value(), [4e-4, 0.0, 0.09] * 2)


def _one_update(F_EE):
    """One update of the observer (settled pre-filter) on the wrench of force ``F_EE`` through the
    nominal contact point, from an estimate 3 cm off: (estimate, start, (64)-(65) point in {W})."""
    ball, fp = Ball6DParams(), FingerParams()
    p_WE = np.array([0.1, 0.2, 0.4])
    c_E = np.array([fp.delta_x + ball.r_B - 0.02, 0.0, fp.Delta_H])
    _, r_C, _ = finger_contact(c_E, fp, ball.r_B)
    F = np.asarray(F_EE, float)
    wrench = np.concatenate([F, np.cross(r_C, F)])
    start = p_WE + R_UP @ c_E + [0.03, -0.02, 0.0]
    obs = BallObserver3D(ball, fp, BallObserver3DParams(lateral_update="kalman"), initial_estimate=(start, (0.0, 0.0, 0.0)))
    ctx = obs.CreateDefaultContext()
    obs.GetInputPort("contact_wrench_EE").FixValue(ctx, wrench)
    obs.GetInputPort("hand_pose").FixValue(ctx, pose_vector(p_WE, R_UP))
    ctx.get_mutable_discrete_state(obs._pre).set_value(np.tile(wrench, 2))
    Simulator(obs, ctx).AdvanceTo(H)
    r = ball_position_from_wrench(wrench, fp, ball.r_B)
    return obs, obs.GetOutputPort("ball_state_estimate").Eval(ctx), start, None if r is None else p_WE + R_UP @ r


def test_the_variance_grows_with_the_slope_of_the_line_of_action():
    """R uses the normal force F_n = -F_x: a wrench of |F| = 5.1 N but F_n = 1 N (nearly parallel
    to the finger plane, where (64)'s point is ill-conditioned) moves the estimate by the gain of
    R(1 N), not of R(5.1 N); a wrench that pulls the ball (F_n < 0) does not move it horizontally."""
    s0 = BallObserver3DParams(lateral_update="kalman").lateral_initial_std[0] ** 2
    obs, est, start, y = _one_update((-1.0, 0.0, 5.0))
    K = s0 / (s0 + obs.lateral_variance_at_1N / 1.0)
    # then the prediction over h with the whole force on the ball (kalman_horizontal_acceleration)
    a = kalman_horizontal_acceleration((-1.0, 0.0, 5.0), R_UP, Ball6DParams().m_B)
    np.testing.assert_allclose(a, [5.0 / Ball6DParams().m_B, 0.0], rtol=1e-14)   # z_EE = -x_W, ball pushed by -F
    np.testing.assert_allclose(est[:2] - start[:2], K * (y[:2] - start[:2]) + 0.5 * a * H * H, rtol=1e-9, atol=1e-15)
    assert K < 0.8 * s0 / (s0 + obs.lateral_variance_at_1N / 26.0)
    _, est, start, _ = _one_update((2.0, 0.0, 5.0))
    np.testing.assert_allclose(est[:2], start[:2], atol=1e-15)


def _rolling_under_friction(params, F_t=1.0, t_end=0.3):
    """A ball on the horizontal finger (|F_n| = m g) pushed along it by a constant tangential
    (friction) force F_t [N]: x(t) = x0 + a t^2 / 2 along z_EE, a = F_t / m_B. The observer gets
    the exact wrench of each sample (the moment about {EE} through the ball's contact point) and
    starts at the true state: the errors of its raw velocity estimate along the finger [m/s]
    over the run, and a t_end."""
    ball, fp = Ball6DParams(), FingerParams()
    m, g, r = ball.m_B, ball.g, ball.r_B
    a = F_t / m
    p_WE = np.array([0.1, 0.2, 0.4])
    K = float(finger_stiffness(0.15, fp))
    c0 = np.array([fp.delta_x + r - m * g / K, 0.0, fp.delta_z + 0.12])
    F = np.array([-m * g, 0.0, -F_t])            # on the hand: the ball is pushed by -F, +z_EE by F_t
    obs = BallObserver3D(ball, fp, params, initial_estimate=(p_WE + R_UP @ c0, (0.0, 0.0, 0.0)))
    ctx = obs.CreateDefaultContext()
    obs.GetInputPort("hand_pose").FixValue(ctx, pose_vector(p_WE, R_UP))
    port = obs.GetInputPort("contact_wrench_EE")
    sim = Simulator(obs, ctx)
    errs = []
    n = int(round(t_end / H))
    for k in range(n):
        t = k * H
        c = c0 + np.array([0.0, 0.0, 0.5 * a * t * t])
        _, r_C, _ = finger_contact(c, fp, r)
        w = np.concatenate([F, np.cross(r_C, F)])
        if k == 0:   # the pre-filter at rest on the contact's wrench
            ctx.get_mutable_discrete_state(obs._pre).set_value(np.tile(w, 2))
        port.FixValue(ctx, w)
        sim.AdvanceTo(t)
        v_true = R_UP @ np.array([0.0, 0.0, a * t])
        errs.append(obs.GetOutputPort("ball_state_estimate").Eval(ctx)[3] - v_true[0])
    return np.array(errs), a * t_end


def test_the_prediction_carries_the_fingers_tangential_force():
    """Newton for the ball's centre in contact, m xddot = m g - R_WE F: the horizontal Kalman
    prediction takes the finger's tangential (friction) force too. Under a constant 1 N
    friction force (1.7 m/s^2 along the finger, 0.5 m/s after 0.3 s) the velocity estimate
    stays on the truth (error < 1 % of the reached speed, against the constant-velocity model's
    bias a / k_v of the steady gains, which a normal-force-only prediction leaves: > 5 % here)."""
    p = BallObserver3DParams(lateral_update="kalman")
    errs, v_end = _rolling_under_friction(p)
    assert np.max(np.abs(errs[100:])) < 0.01 * v_end
    # the same run without the force in the model: the same ball seen through (64)-(65) only
    # (the constant-velocity model with the measured process noise) lags by the bias above
    import systems.dribbling.observer3d as o3
    orig = o3.kalman_horizontal_acceleration
    try:
        o3.kalman_horizontal_acceleration = lambda F, R, m: np.zeros(2)
        errs0, _ = _rolling_under_friction(p)
    finally:
        o3.kalman_horizontal_acceleration = orig
    assert np.mean(np.abs(errs0[-50:])) > 0.05 * v_end


def _falling_edge(update, dz_64=0.03):
    """A ball at rest on the finger, first at 15 N (exact wrench, 0.3 s: the estimates settle),
    then at 4 N (a contact's falling edge, below lateral_fraction of its peak) for 30 ms with a
    moment error that puts the (64) point ``dz_64`` [m] off along the finger. The true centre
    is the quasi-static one of each force at the same place: the vertical estimate's error at
    the end [m], the (65) centre's vertical error from the (64) point, and the estimate's
    horizontal error [m]."""
    ball, fp = Ball6DParams(), FingerParams()
    p_WE = np.array([0.1, 0.2, 0.4])
    z_C = fp.delta_z + 0.17
    K = float(finger_stiffness(z_C - fp.delta_z, fp))

    def state(F_n, dz):
        c_E = np.array([fp.delta_x + ball.r_B - F_n / K, 0.0, z_C])
        _, r_C, _ = finger_contact(c_E, fp, ball.r_B)
        F = np.array([-F_n, 0.0, 0.0])
        return p_WE + R_UP @ c_E, np.concatenate([F, np.cross(r_C + [0.0, 0.0, dz], F)])

    c0, w0 = state(15.0, 0.0)
    obs = BallObserver3D(ball, fp, BallObserver3DParams(lateral_update=update), initial_estimate=(c0, (0.0, 0.0, 0.0)))
    ctx = obs.CreateDefaultContext()
    obs.GetInputPort("hand_pose").FixValue(ctx, pose_vector(p_WE, R_UP))
    port = obs.GetInputPort("contact_wrench_EE")
    port.FixValue(ctx, w0)
    ctx.get_mutable_discrete_state(obs._pre).set_value(np.tile(w0, 2))
    sim = Simulator(obs, ctx)
    sim.AdvanceTo(0.3)
    c1, w1 = state(4.0, dz_64)
    port.FixValue(ctx, w1)
    sim.AdvanceTo(0.33)
    est = obs.GetOutputPort("ball_state_estimate").Eval(ctx)
    y = p_WE + R_UP @ ball_position_from_wrench(w1, fp, ball.r_B)
    return est[2] - c1[2], y[2] - c1[2], np.linalg.norm(est[:2] - c1[:2])


def test_the_compression_is_taken_at_the_estimates_place_on_the_finger():
    """(65)'s compression |F_n| / K(z) at the horizontal estimate's place on the finger
    (``compression_at_estimate``): on a falling edge whose (64) point is 3 cm off along the
    finger (4 N, K ~ z_F^-3: the (65) centre 4 mm off vertically), the "kalman" observer's
    height stays on the truth (< 0.3 mm), the "sliding" one's follows the (64) point; the
    closed form: at z_C = the (64) point's own z it is the identity, and elsewhere the shift
    |F_x| (1 / K(z_64) - 1 / K(z_C)) along the normal."""
    ez_k, ey, eh = _falling_edge("kalman")
    ez_s, _, _ = _falling_edge("sliding")
    assert abs(ey) > 3e-3                         # the (64)-(65) point is off by the K(z) error
    assert abs(ez_k) < 3e-4 and eh < 1e-3        # kalman: at the true height, the place kept
    assert abs(ez_s) > 0.7 * abs(ey)             # sliding: the vertical channel follows the point
    fp = FingerParams()
    r = np.array([0.1, 0.0, 0.2])
    np.testing.assert_allclose(compression_at_estimate(r, -5.0, 0.2, fp), r, rtol=0, atol=1e-15)
    Ka, Kb = finger_stiffness(0.2 - fp.delta_z, fp), finger_stiffness(0.23 - fp.delta_z, fp)
    np.testing.assert_allclose(compression_at_estimate(r, -5.0, 0.23, fp), r + [5.0 / Ka - 5.0 / Kb, 0, 0], rtol=1e-14)
