"""The re-entry to the dribbling orbit (systems.dribbling.cycle.reentry): on the exact 1-DoF flow
(closed form, systems.dribbling.exact_flow) a release off the orbit, met by the shifted hand,
leaves the next contact with the orbit's release velocity and the orbit's release height plus
the shift, and the height shift contracts by e^2 per cycle; the flight apex against the exact
flow; the controller's shift input against finite differences of the shifted reference; the
regulator's blend reaches its target with a C^2 hand."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.dribbling.ball1d import BallParams
from systems.dribbling.controller import DribblingController
from systems.dribbling.cycle.analytic import analytic_cycle
from systems.dribbling.cycle.reentry import dead_zone, flight_apex, orbit_apex, reentry_shift
from systems.dribbling.energy_regulation import CorEnergyRegulator, CorRegulatorParams
from systems.dribbling.exact_flow import CONTACT_END, FLIGHT, FLOOR_IMPACT, BallFlow
from systems.dribbling.hand import HandParams

BALL = BallParams(K_H=196.875, COR=0.889)     # the finger's stiffness at its nominal contact
HAND = HandParams()                            # the Fig. 11 hand (A 0.17 m, z0 0.6 m, T 0.52 s)


def _next_release(hand, t, z, v):
    """The release (t, z, zdot) that ends the next hand contact of the exact flow from a ball in
    flight at (t, z, v) under ``hand``."""
    flow = BallFlow(BALL, hand)
    events = []
    flow.advance(t, z, v, FLIGHT, 1.5, events=events)
    t_end = next(te for te, kind in events if kind == CONTACT_END)
    x = flow.advance(t, z, v, FLIGHT, t_end - t)
    return t_end, x[0], x[1]


def test_flight_apex_is_the_exact_flow():
    t1, z1, v1 = 0.37, 0.53, -2.4
    flow = BallFlow(BALL, HAND.with_(z0=50.0))      # the hand far above: free flight and the floor only
    events = []
    flow.advance(t1, z1, v1, FLIGHT, 1.0, events=events)
    t_imp = next(te for te, kind in events if kind == FLOOR_IMPACT)
    t_a, z_a = flight_apex(t1, z1, v1, cor=BALL.COR, r_B=BALL.r_B, g=BALL.g, floor_contact_time=0.0)
    z, v = flow.advance(t1, z1, v1, FLIGHT, t_a - t1)[:2]
    assert v == pytest.approx(0.0, abs=1e-9) and z == pytest.approx(z_a, abs=1e-12)
    assert t_imp < t_a
    # the floor's contact time only delays the apex
    assert flight_apex(t1, z1, v1, cor=BALL.COR, r_B=BALL.r_B, g=BALL.g, floor_contact_time=0.013)[0] == \
        pytest.approx(t_a + 0.013, abs=1e-15)


@pytest.mark.parametrize("dz0, dv0", [(0.05, 0.3), (-0.04, -0.2)])
def test_reentry_meets_the_ball_as_the_orbit_and_contracts_by_e_squared(dz0, dv0):
    phase, height = orbit_apex(BALL, HAND, "exact")
    orbit = analytic_cycle(BALL, HAND, onset="exact")
    t, z, v = orbit.t_separation, orbit.z_BI[0] + dz0, orbit.z_BI[1] + dv0   # a release off the orbit
    shifts = []
    for _ in range(6):
        t_a, z_a = flight_apex(t, z, v, cor=BALL.COR, r_B=BALL.r_B, g=BALL.g, floor_contact_time=0.0)
        tau, dz = reentry_shift(t_a, z_a, phase, height, HAND.T)
        t, z, v = _next_release(HAND.with_(t0=tau, z0=HAND.z0 + dz), t, z, v)
        shifts.append(dz)
        # the contact is the orbit's, translated: its release velocity and height (plus dz)
        assert v == pytest.approx(orbit.z_BI[1], abs=1e-5)
        assert z - dz == pytest.approx(orbit.z_BI[0], abs=1e-5)
        assert (t - tau - orbit.t_separation + 0.5 * HAND.T) % HAND.T - 0.5 * HAND.T == pytest.approx(0.0, abs=1e-5)
    # the height shift contracts by e^2 per cycle (the fall from dz higher, the bounce)
    ratios = np.array(shifts[1:]) / np.array(shifts[:-1])
    assert ratios == pytest.approx(BALL.COR ** 2, rel=1e-4)


def test_open_loop_hand_leaves_the_perturbed_ball_off_the_orbit():
    """The same perturbed release under the unshifted hand: its release velocity stays off the
    orbit's after six cycles (the open-loop map's spectral radius is near 1)."""
    orbit = analytic_cycle(BALL, HAND, onset="exact")
    assert orbit.spectral_radius() > 0.95
    t, z, v = orbit.t_separation, orbit.z_BI[0] + 0.05, orbit.z_BI[1] + 0.3
    for _ in range(6):
        t, z, v = _next_release(HAND, t, z, v)
    assert abs(v - orbit.z_BI[1]) > 1e-2


def test_reentry_shift_wraps_and_dead_zone():
    T = HAND.T
    assert reentry_shift(0.3 + 5 * T, 0.8, 0.3, 0.7, T) == pytest.approx((0.0, 0.1), abs=1e-12)
    assert reentry_shift(0.3 + 0.6 * T, 0.7, 0.3, 0.7, T)[0] == pytest.approx(-0.4 * T, abs=1e-12)
    assert reentry_shift(0.35, 0.75, 0.3, 0.7, T, (0.02, 0.03)) == pytest.approx((0.02, 0.03), abs=1e-12)
    assert dead_zone(0.01, 0.02) == 0.0 and dead_zone(-0.05, 0.02) == pytest.approx(-0.03)


def test_controller_shift_input_is_the_shifted_reference():
    """z(t) = z_nom(t - tau(t)) + dz(t) with tau, dz quadratic in t: the shift input's derivative
    terms against central differences of z."""
    ctrl = DribblingController()
    a = np.array([0.03, 0.2, -0.4, -0.02, 0.1, 0.3])   # tau0, taud0, taudd, dz0, dzd0, dzdd

    def shift(t):
        return [a[0] + a[1] * t + 0.5 * a[2] * t * t, a[1] + a[2] * t, a[2],
                a[3] + a[4] * t + 0.5 * a[5] * t * t, a[4] + a[5] * t, a[5]]

    def z(t):
        return ctrl.hand_height(t, None, None, shift(t))[0]

    for t in (0.6, 0.75, 0.93):
        zz, zd, zdd = ctrl.hand_height(t, None, None, shift(t))
        z_nom = ctrl.hand_height(t - shift(t)[0])[0]
        assert zz == pytest.approx(z_nom + shift(t)[3], abs=1e-15)
        h = 1e-5
        assert zd == pytest.approx((z(t + h) - z(t - h)) / (2 * h), abs=1e-6)
        h = 1e-4
        assert zdd == pytest.approx((z(t + h) - 2 * z(t) + z(t - h)) / (h * h), abs=1e-3)
    assert ctrl.hand_height(0.8, None, None, np.zeros(6)) == pytest.approx(ctrl.hand_height(0.8), abs=1e-15)


def test_regulator_blends_to_the_reentry_shift():
    """A synthetic release off the orbit: within ``reentry_blend`` the regulator's shift reaches
    ``reentry_targets`` of that release, at rest, through a C^2 quintic."""
    pr = CorRegulatorParams(K_H=BALL.K_H, reentry=True, reentry_start=0.0, reentry_gain=(1.0, 1.0))
    reg = CorEnergyRegulator(pr)
    sim = Simulator(reg)
    ctx = sim.get_mutable_context()
    from systems.common.poses import pose_vector
    from systems.dribbling.controller import R_0
    reg.GetInputPort("hand_pose").FixValue(ctx, pose_vector(np.array([0.0, 0.6, 0.9]), R_0))
    z1, v1, t1 = 0.50, -2.0, 0.1
    reg.GetInputPort("ball_state_estimate").FixValue(ctx, [0, 0.6, z1, 0, 0, v1])
    reg.GetInputPort("observer_mode").FixValue(ctx, [1.0])
    sim.AdvanceTo(t1 - 0.5 * pr.period)
    reg.GetInputPort("observer_mode").FixValue(ctx, [0.0])
    sim.AdvanceTo(t1 + 0.5 * pr.period)
    t_rel = ctx.get_time() - 0.5 * pr.period
    e = reg.model_restitution(math.sqrt(v1 ** 2 + 2 * 9.81 * (z1 - pr.r_B)))
    target = reg.reentry_targets(t_rel, z1, v1, e, reg.model_restitution(4.0), pr.hand.A, 0.0)
    assert target is not None and abs(target[0]) > 0.01 and abs(target[1]) > 0.01
    D = min(pr.reentry_blend, max(target[2] - pr.reentry_lead - t_rel, 0.5 * pr.reentry_blend))
    target = target[:2]
    samples = []
    for t in np.arange(t1 + 1e-3, t1 + D + 0.05, 1e-3):
        sim.AdvanceTo(t)
        samples.append(reg.GetOutputPort("hand_shift").Eval(ctx).copy())
    s = np.array(samples)
    assert s[-1] == pytest.approx([target[0], 0, 0, target[1], 0, 0], abs=1e-12)
    assert np.abs(np.diff(s[:, [0, 3]], axis=0)).max() < 1e-3 * 2.0 * max(map(abs, target)) / D
    assert np.abs(np.diff(s[:, [1, 4]], axis=0)).max() < 0.05    # the rate continuous
    assert reg.GetOutputPort("hand_offset").Eval(ctx) == pytest.approx([0.0, 0.0])   # no catch offset


def test_reentry_targets_fall_back_to_the_model_orbit():
    """Where the analytic orbit of (e_hat, A) does not exist, the re-entry aims at the model floor's
    orbit at A_nom rather than not acting."""
    reg = CorEnergyRegulator(CorRegulatorParams(K_H=BALL.K_H, reentry=True))
    assert reg.orbit_target(0.7, 0.17) is None          # no analytic cycle this far below the model floor
    e_nom = reg.model_restitution(4.0)
    got = reg.reentry_targets(0.53, 0.50, -1.24, 0.789, 0.7, 0.17, 0.0)
    assert got == reg.reentry_targets(0.53, 0.50, -1.24, 0.789, e_nom, reg.A_nom, 0.0)
    phase, height = reg.orbit_target(e_nom, reg.A_nom)
    t_a, z_a = flight_apex(0.53, 0.50, -1.24, cor=0.789, r_B=reg.params.r_B, g=reg.params.g,
                           floor_contact_time=reg.floor_contact_time)
    gain, band = reg.params.reentry_gain[0], reg.params.reentry_dead_band[0]
    assert got[1] == pytest.approx(max(-reg.params.reentry_max_offset, gain * dead_zone(z_a - height, band)), abs=1e-12)
