"""SlidingModeBallObserver1D (51)-(55), gain condition, and the bound (57)-(63)."""
import numpy as np
import pytest

from systems.dribbling.ball1d import BallParams
from systems.dribbling.observer1d import (
    CONTACT,
    FLIGHT,
    ObserverGains,
    SlidingModeBallObserver1D,
    _contact_step,
    observer_delta,
    observer_error_map,
)


def _step(obs, ctx, force, hand):
    obs.GetInputPort("hand_force").FixValue(ctx, [force])
    obs.GetInputPort("hand_state").FixValue(ctx, list(hand))
    new = obs.EvalUniquePeriodicDiscreteUpdate(ctx)
    for i in range(ctx.num_discrete_state_groups()):
        ctx.SetDiscreteState(i, new.get_vector(i).CopyToVector())
    return obs.GetOutputPort("ball_state_estimate").Eval(ctx).copy()


def test_ports_and_period():
    obs = SlidingModeBallObserver1D(BallParams())
    assert obs.GetInputPort("hand_force").size() == 1
    assert obs.GetInputPort("hand_state").size() == 3
    assert obs.GetOutputPort("ball_state_estimate").size() == 2
    attr = obs.GetUniquePeriodicDiscreteUpdateAttribute()
    assert (attr.period_sec(), attr.offset_sec()) == (1e-3, 0.0)


def test_flight_prediction_is_the_parabola_with_floor_reset():
    pr = BallParams()
    obs = SlidingModeBallObserver1D(pr)
    ctx = obs.CreateDefaultContext()
    obs.set_initial_estimate(ctx, 0.5, 1.0)
    h = 1e-3
    x = None
    for _ in range(100):
        x = _step(obs, ctx, 0.0, (2.0, 0.0, 0.0))
    t = 0.1
    np.testing.assert_allclose(x, [0.5 + t - 0.5 * pr.g * t * t, 1.0 - pr.g * t], atol=1e-12)
    # Through the floor: impact velocity from energy, rebound with COR.
    obs.set_initial_estimate(ctx, pr.r_B + 0.002, -2.0)
    x = _step(obs, ctx, 0.0, (2.0, 0.0, 0.0))
    v_imp = -np.sqrt(4.0 + 2 * pr.g * 0.002)
    tau = (-2.0 + np.sqrt(4.0 + 2 * pr.g * 0.002)) / pr.g
    rest = h - tau
    np.testing.assert_allclose(x, [pr.r_B - pr.COR * v_imp * rest - 0.5 * pr.g * rest**2,
                                   -pr.COR * v_imp - pr.g * rest], atol=1e-12)
    assert ctx.get_discrete_state(1).GetAtIndex(0) == FLIGHT


def test_contact_prediction_is_exact_for_quadratic_hand():
    """_contact_step equals a fine RK4 integration of (2) with z(t) = a0 + a1 t + a2 t^2 / 2."""
    pr = BallParams(K_H=500.0)
    hand = (0.7, -0.8, 5.0)
    z, v = 0.62, -0.3
    h = 1e-3
    zn, vn = _contact_step(pr, z, v, h, hand)
    n = 2000
    dt = h / n
    c2 = pr.K_H / pr.m_B

    def f(t, x):
        zh = hand[0] + hand[1] * t + 0.5 * hand[2] * t * t
        return np.array([x[1], -c2 * (x[0] + pr.r_B - zh) - pr.g])

    x = np.array([z, v])
    t = 0.0
    for _ in range(n):
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    np.testing.assert_allclose([zn, vn], x, atol=1e-13)


def test_gain_design_meets_drakunov_condition():
    pr = BallParams(K_H=200.0)
    g = ObserverGains.design(pr, e1_max=0.05, e2_max=3.0, t_converge=0.08)
    assert g.satisfies_condition(pr, 0.05, 3.0)
    assert g.convergence_time(pr, 0.05, 3.0) <= 0.08
    # Violating m1 > e2_max gives an infinite bound.
    assert ObserverGains(m1=2.0, m2=100.0).convergence_time(pr, 0.05, 3.0) == np.inf
    with pytest.raises(ValueError, match="m1"):
        ObserverGains(m1=0.0)
    with pytest.raises(ValueError, match="t_converge"):
        ObserverGains.design(pr, t_converge=-1)


def test_sliding_mode_converges_in_finite_time_within_bound():
    """Ball rising into a motionless hand (harmonic closed form about z_eq = z - r_B - g/c^2);
    the observer starts with errors at the design bound and must be exact (to round-off)
    before the convergence-time bound, i.e. within this one contact."""
    pr = BallParams(K_H=200.0)
    e1, e2 = 0.04, 3.0
    gains = ObserverGains.design(pr, e1_max=e1, e2_max=e2, t_converge=0.08)
    bound = gains.convergence_time(pr, e1, e2)
    obs = SlidingModeBallObserver1D(pr, gains)
    ctx = obs.CreateDefaultContext()
    c = pr.contact_frequency
    z_hand = 0.8
    z_c, v_c = z_hand - pr.r_B, 2.0  # contact starts at t = 0 moving up at 2 m/s
    z_eq = z_c - pr.g / c**2

    def truth(t):
        return (z_eq + (z_c - z_eq) * np.cos(c * t) + v_c / c * np.sin(c * t),
                -(z_c - z_eq) * c * np.sin(c * t) + v_c * np.cos(c * t))

    obs.set_initial_estimate(ctx, z_c + e1, v_c - e2)
    t_conv = None
    k = 1
    while True:
        t = k * 1e-3
        z, _ = truth(t)
        force = pr.K_H * (z + pr.r_B - z_hand)
        if force <= 0:
            break
        est = _step(obs, ctx, force, (z_hand, 0.0, 0.0))
        assert ctx.get_discrete_state(1).GetAtIndex(0) == CONTACT
        zt, vt = truth(t + 1e-3)
        if t_conv is None and abs(est[0] - zt) < 1e-9 and abs(est[1] - vt) < 1e-9:
            t_conv = t
        if t_conv is not None:  # stays on the sliding surface
            np.testing.assert_allclose(est, [zt, vt], atol=1e-9)
        k += 1
    contact_duration = t
    assert contact_duration > 0.12
    assert t_conv is not None and t_conv <= bound < contact_duration


def test_observer_delta_eq_63():
    """delta = eps a1: every error on the circle of radius delta at t1 maps into the closed
    eps-ball at t3 under (58), and one direction reaches its border."""
    COR, t3, eps = 0.85, 0.37, 0.5
    M = observer_error_map(COR, t3)
    np.testing.assert_allclose(M, [[-1, -COR * t3], [0, -COR]])
    # (60): M^T M as printed.
    np.testing.assert_allclose(M.T @ M, [[1, COR * t3], [COR * t3, COR**2 * (1 + t3**2)]])
    delta = observer_delta(eps, COR, t3)
    phi = np.linspace(0, 2 * np.pi, 20001)
    e_I = delta * np.stack([np.cos(phi), np.sin(phi)])
    norms = np.linalg.norm(M @ e_I, axis=0)
    assert norms.max() == pytest.approx(eps, rel=1e-6)
    assert delta < eps * 1.0 + 1e-12  # a1 <= 1 here (the map expands some direction)
    with pytest.raises(ValueError, match="COR"):
        observer_delta(1.0, 1.5, 0.3)
