"""The vertical energy regulation (systems.dribbling.energy_regulation): the COR identified exactly
on an ideal bounce, the amplitude map against the analytic 1-DoF route, the LeafSystem on a
synthetic ideal bounce, the controller's amplitude input and the scaled joint plan."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.common.poses import pose_vector
from systems.dribbling.ball1d import BallParams
from systems.dribbling.contact import HuntCrossleyParams, floor_bounce, floor_restitution
from systems.dribbling.controller import R_0, DribblingController
from systems.dribbling.cycle import NoCycleError, analytic_cycle
from systems.dribbling.energy_regulation import (
    AmplitudeScaledTrajectory,
    CorEnergyRegulator,
    CorRegulatorParams,
    catch_height,
    identify_restitution,
    most_stable_amplitude,
)
from systems.dribbling.hand import HandParams

G, R = 9.81, 0.121


def _ideal_bounce(z1, v1, e, tau_c, z3):
    """t3 of the ball released at (0, z1, v1) that falls to r, bounces in tau_c with e and rises to z3."""
    v_d = math.sqrt(v1 * v1 + 2 * G * (z1 - R))
    u = e * v_d
    tau = (u - math.sqrt(u * u - 2 * G * (z3 - R))) / G
    return (v_d + v1) / G + tau_c + tau


@pytest.mark.parametrize("z1, v1, e, z3", [(0.54, -2.6, 0.889, 0.45), (0.49, -3.4, 0.80, 0.42), (0.6, -1.8, 0.97, 0.55),
                                           (0.5, 0.4, 0.6, 0.2)])
def test_identification_is_exact_on_an_ideal_bounce(z1, v1, e, z3):
    tau_c = 0.0131
    t3 = _ideal_bounce(z1, v1, e, tau_c, z3)
    e_hat, v_d = identify_restitution(0.2, z1, v1, 0.2 + t3, z3, r_B=R, g=G, floor_contact_time=tau_c)
    assert e_hat == pytest.approx(e, abs=1e-12)
    assert v_d == pytest.approx(math.sqrt(v1 * v1 + 2 * G * (z1 - R)), rel=1e-14)
    # a catch before the ball could have reached the floor is no single bounce
    assert math.isnan(identify_restitution(0.0, z1, v1, 0.05, z3, r_B=R, g=G, floor_contact_time=tau_c)[0])


def test_floor_bounce_of_an_undamped_floor_is_the_closed_form_oscillator():
    """D = 0: the contact is the oscillator d'' = g - (K/m) d about d_s = g / w^2 from d = 0, d' = v:
    it leaves at t = (pi + 2 atan(d_s w / v)) / w with the impact speed (energy conserved)."""
    for K, v in ((35000.0, 4.0), (20000.0, 2.5)):
        w = math.sqrt(K / 0.6)
        d_s = G / w ** 2
        e, dur = floor_bounce(v, HuntCrossleyParams(K=K, D=0.0))
        assert e == pytest.approx(1.0, abs=1e-7)
        assert dur == pytest.approx((math.pi + 2.0 * math.atan(d_s * w / v)) / w, rel=1e-7)
    # damping dissipates and floor_restitution is its first value
    e, dur = floor_bounce(4.0, HuntCrossleyParams())
    assert e < 0.95 and e == floor_restitution(4.0) and 0.01 < dur < 0.02


def test_catch_height_of_a_palm_down_and_a_tilted_hand():
    # palm down (x_EE = -e_z): the ball centre r_B - compression below the plane point
    pose = pose_vector(np.array([0.1, 0.6, 0.7]), R_0)
    cp = (0.02, 0.0, 0.05)
    p_C = np.array([0.1, 0.6, 0.7]) + R_0 @ np.array(cp)
    assert catch_height(pose, p_C[:2], cp, R, 0.015) == pytest.approx(p_C[2] - R + 0.015, abs=1e-14)
    # tilted: the centre is at distance r_B - compression from the plane along its normal
    a = 0.2
    Rt = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]]) @ R_0
    pose = pose_vector(np.array([0.0, 0.6, 0.7]), Rt)
    xy = (0.05, 0.62)
    z = catch_height(pose, xy, cp, R, 0.01)
    c = np.array([xy[0], xy[1], z])
    p_C = np.array([0.0, 0.6, 0.7]) + Rt @ np.array(cp)
    assert Rt[:, 0] @ (c - p_C) == pytest.approx(R - 0.01, abs=1e-12)


def test_most_stable_amplitude_is_the_argmin_of_the_analytic_cycles_spectral_radius():
    """The vectorised map against scalar analytic_cycle calls (an independent route through the
    public facade) for the finger's K_H at three restitutions: the argmin on a 5 mm grid over
    0.10-0.30 m, refined on a 1 mm grid within 5 mm of it."""
    hand = HandParams()

    def rho(A):
        try:
            return analytic_cycle(ball, hand.with_(A=float(A))).spectral_radius()
        except NoCycleError:
            return np.inf

    def argmin(grid):
        return grid[int(np.argmin([rho(A) for A in grid]))]

    for cor in (0.80, 0.889, 0.95):
        ball = BallParams(K_H=196.875, COR=cor)
        A_coarse = argmin(np.arange(0.10, 0.30, 0.005))
        A_ref = argmin(np.arange(A_coarse - 0.005, A_coarse + 0.0051, 0.001))
        A_opt = most_stable_amplitude(ball, hand, [cor], np.arange(0.06, 0.3501, 0.0025))[0]
        assert A_opt == pytest.approx(A_ref, abs=1.5e-3), cor
    # a lower COR needs more energy from the hand each cycle: a larger most stable amplitude
    a = most_stable_amplitude(BallParams(K_H=196.875), hand, [0.8, 0.889], np.arange(0.06, 0.3501, 0.0025))
    assert a[0] > a[1] + 0.03


def test_the_nominal_cor_keeps_the_nominal_amplitude_and_a_lower_one_raises_it():
    reg = CorEnergyRegulator()
    A_nom = reg.A_nom
    for v in (3.5, 4.0, 4.5):
        assert reg.amplitude_for(reg.model_restitution(v), v) == pytest.approx(A_nom, abs=1e-15)
        assert reg.model_restitution(v) == pytest.approx(floor_restitution(v), abs=2e-4)
    e_low = 0.9 * reg.model_restitution(4.0)
    assert reg.amplitude_for(e_low, 4.0) == pytest.approx(A_nom + reg.a_opt(e_low) - reg.a_opt(reg.model_restitution(4.0)))
    assert reg.amplitude_for(e_low, 4.0) > A_nom + 0.03


def _run_regulator(reg, e, comp=0.015, cp=(0.02, 0.0, 0.05)):
    """Drive the regulator with an ideal bounce: contact until t1, flight, contact from t3 on."""
    pr = reg.params
    z1, v1, z3, t1 = 0.54, -2.6, 0.45, 0.1
    t3 = t1 + _ideal_bounce(z1, v1, e, reg.floor_contact_time, z3)
    # a palm-down hand whose plane puts the touching ball centre at z3
    p_E = np.array([0.0, 0.6, z3 + R - comp]) - R_0 @ np.array(cp)
    pose = pose_vector(p_E, R_0)
    ctx = reg.CreateDefaultContext()
    sim = Simulator(reg, ctx)
    reg.GetInputPort("hand_pose").FixValue(ctx, pose)
    h = pr.period
    k = 0
    while k * h < t3 + 0.6:
        t = k * h
        if t < t1 - 1e-12:
            mode, x = 1.0, [0, 0.6, z1, 0, 0, v1]
        elif t < t3 + h - 1e-9:
            s = t - t1
            mode, x = 0.0, [0, 0.6, z1 + v1 * s - 0.5 * G * s * s, 0, 0, v1 - G * s]   # before the floor (unused)
            if t == t1 or abs(t - t1) < 1e-12:
                x = [0, 0.6, z1, 0, 0, v1]
        else:
            mode, x = 1.0, [0, 0.6, z3, 0, 0, 0.5]
        reg.GetInputPort("observer_mode").FixValue(ctx, [mode])
        reg.GetInputPort("ball_state_estimate").FixValue(ctx, x)
        sim.AdvanceTo(t)
        k += 1
    return ctx, t3


def test_regulator_identifies_an_ideal_bounce_and_commands_the_map_amplitude():
    hand = HandParams()
    reg = CorEnergyRegulator(CorRegulatorParams(hand=hand, contact_point_EE=(0.02, 0.0, 0.05), onset_compression=0.015))
    v_d = math.sqrt(2.6 ** 2 + 2 * G * (0.54 - R))
    # t1 and t3 lie on the 1 ms grid only approximately: pick e so that t3 + h is a sample
    e_true = 0.8
    t3 = 0.1 + _ideal_bounce(0.54, -2.6, e_true, reg.floor_contact_time, 0.45)
    t3_grid = round(t3, 3)
    # the e whose catch falls on the grid (the identification is exact for it)
    lo, hi = 0.5, 0.99
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if 0.1 + _ideal_bounce(0.54, -2.6, mid, reg.floor_contact_time, 0.45) > t3_grid else (lo, mid)
    e_grid = 0.5 * (lo + hi)
    ctx, _ = _run_regulator(reg, e_grid)
    e_hat, e_model, n = reg.GetOutputPort("cor_estimate").Eval(ctx)
    assert n == 1
    assert e_hat == pytest.approx(e_grid, abs=1e-9)
    assert e_model == pytest.approx(reg.model_restitution(v_d), abs=1e-12)
    A, Adot = reg.GetOutputPort("hand_amplitude").Eval(ctx)
    assert A == pytest.approx(reg.amplitude_for(e_grid, v_d), abs=1e-12)    # reached within the rate limit
    assert A > hand.A + 0.03 and Adot == 0.0


def test_controller_amplitude_input_scales_the_hand_about_z0_with_consistent_derivatives():
    ctrl = DribblingController()
    hp = ctrl.params.hand
    for t in (0.2, 0.7, 1.03, 1.4):
        z, zd, zdd = ctrl.hand_height(t)
        assert ctrl.hand_height(t, [hp.A, 0.0]) == pytest.approx((z, zd, zdd), abs=1e-15)
        z2 = ctrl.hand_height(t, [1.2 * hp.A, 0.0])[0]
        assert z2 - hp.z0 == pytest.approx(1.2 * (z - hp.z0), abs=1e-14)
    # A(t) = A0 + c t: zdot and zddot are the derivatives of z(t, A(t)) (central differences)
    c, eps = 0.3, 1e-5

    def z_of(t):
        return ctrl.hand_height(t, [hp.A + c * t, c])[0]
    for t in (0.62, 0.9, 1.2):
        zd = ctrl.hand_height(t, [hp.A + c * t, c])[1]
        zdd = ctrl.hand_height(t, [hp.A + c * t, c])[2]
        assert zd == pytest.approx((z_of(t + eps) - z_of(t - eps)) / (2 * eps), abs=1e-6)
        assert zdd == pytest.approx((z_of(t + eps) - 2 * z_of(t) + z_of(t - eps)) / eps ** 2, abs=2e-3)


def test_scaled_plan_derivatives_are_the_product_rule_of_q_ref_plus_k_times_the_deviation():
    q_ref = np.array([0.1, -0.2, 0.3])
    sys = AmplitudeScaledTrajectory(q_ref, 0.17)
    w = np.array([3.0, 5.0, 7.0])

    def q(t, m):      # q_plan = sin(w t) and its m-th derivative
        return w ** m * np.sin(w * t + m * np.pi / 2)

    def kk(t, m):     # k - 1 = 0.2 t^2 + 0.05 t^3 ... derivatives
        coef = np.array([0.0, 0.0, 0.2, 0.05, 0.01])
        return sum(coef[i] * math.perm(i, m) * t ** (i - m) for i in range(m, 5))

    t = 0.37
    nominal = np.array([q(t, m) for m in range(5)])
    y = np.array([kk(t, m) for m in range(5)])
    out = sys.scaled(nominal, y)

    def qd(tt):
        return q_ref + (1.0 + kk(tt, 0)) * (q(tt, 0) - q_ref)
    assert out[0] == pytest.approx(qd(t), abs=1e-14)
    h = 1e-3
    # 4th derivative by the 5-point stencil, 1st and 2nd by central differences
    assert out[1] == pytest.approx((qd(t + h) - qd(t - h)) / (2 * h), abs=1e-4)
    assert out[2] == pytest.approx((qd(t + h) - 2 * qd(t) + qd(t - h)) / h ** 2, abs=1e-3)
    d4 = (qd(t + 2 * h) - 4 * qd(t + h) + 6 * qd(t) - 4 * qd(t - h) + qd(t - 2 * h)) / h ** 4
    assert out[4] == pytest.approx(d4, rel=2e-3, abs=2e-2)


def test_bad_parameters_name_the_field():
    with pytest.raises(ValueError, match="filter_gain"):
        CorRegulatorParams(filter_gain=0.0)
    with pytest.raises(ValueError, match="restitution_range"):
        CorRegulatorParams(restitution_range=(0.9, 0.5))
    with pytest.raises(ValueError, match="amplitude_range"):
        CorRegulatorParams(amplitude_range=(1.1, 1.5))
    with pytest.raises(ValueError, match="onset_compression"):
        CorRegulatorParams(onset_compression=-0.01)
