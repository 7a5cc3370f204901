"""The apex-energy feedback (systems.dribbling.cycle.reentry.apex_energy_command, in
CorEnergyRegulator with ``apex_feedback``) on the exact 1-DoF flow (closed form,
systems.dribbling.exact_flow): the apex error contracts by the closed loop's stated spectral radius,
the integral action rejects a floor COR 10 % below the model's (the ball kept, the apex back on
the orbit's) where the same loop without it loses the ball; the law's bounds and back-calculation;
the regulator applies the law at a release."""
import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from systems.common.poses import pose_vector
from systems.dribbling.ball1d import BallParams
from systems.dribbling.controller import R_0
from systems.dribbling.cycle.reentry import (
    apex_energy_command,
    apex_sensitivity,
    dead_zone,
    exact_next_apex,
    flight_apex,
    orbit_apex,
)
from systems.dribbling.energy_regulation import APEX_FEEDBACK, CorEnergyRegulator, CorRegulatorParams
from systems.dribbling.hand import HandParams

BALL = BallParams(K_H=196.875, COR=0.889)     # the finger's stiffness at its nominal contact
HAND = HandParams()                            # the Fig. 11 hand (A 0.17 m, z0 0.6 m, T 0.52 s)
GAINS = (0.0, 0.5)
A_BOUNDS = ((APEX_FEEDBACK["amplitude_range"][0] - 1.0) * HAND.A, (APEX_FEEDBACK["amplitude_range"][1] - 1.0) * HAND.A)
HEIGHT_BAND = APEX_FEEDBACK["reentry_dead_band"][0]


def _closed_loop(true_ball: BallParams, eps0: float, gains, cycles: int, height_shift: bool = True):
    """The apex errors z_a - z* of the exact flow of ``true_ball`` under the law designed on the
    model ``BALL``: per apex, the clock aligned to it (the re-entry's tau), the height shift beyond
    the dead zone (bounded 0.15 m), the amplitude A + dA of ``apex_energy_command``. A list that
    ends with None when the ball misses the hand (lost)."""
    phase, height = orbit_apex(BALL, HAND, "exact")
    beta = apex_sensitivity(BALL, HAND)[1]
    t_a, z_a, integral, errors = phase, height + eps0, 0.0, []
    for _ in range(cycles):
        eps = z_a - height
        errors.append(eps)
        dA, integral = apex_energy_command(eps, integral, gains=gains, sensitivity=beta, bounds=A_BOUNDS)
        dz = min(max(dead_zone(eps, HEIGHT_BAND), -0.15), 0.15) if height_shift else 0.0
        try:
            t_a, z_a, _ = exact_next_apex(true_ball, HAND.with_(A=HAND.A + dA, t0=t_a - phase, z0=HAND.z0 + dz),
                                          t_a, z_a)
        except ValueError:
            errors.append(None)
            break
    return errors


def test_exact_next_apex_returns_the_orbit_and_sensitivities():
    """The orbit's apex is a fixed point of the exact apex map; lambda and beta of
    ``apex_sensitivity`` against secants over +-2 mm (the map is smooth there)."""
    phase, height = orbit_apex(BALL, HAND, "exact")
    t_a, z_a, (t1, z1, v1) = exact_next_apex(BALL, HAND, phase, height)
    assert z_a == pytest.approx(height, abs=1e-9)
    assert (t_a - phase) % HAND.T == pytest.approx(0.0, abs=1e-9) or (t_a - phase) % HAND.T == pytest.approx(HAND.T)
    assert v1 < 0.0 and z1 > BALL.r_B
    lam, beta = apex_sensitivity(BALL, HAND)
    h = 2e-3
    lam_s = (exact_next_apex(BALL, HAND, phase, height + h)[1] - exact_next_apex(BALL, HAND, phase, height - h)[1]) / (2 * h)
    beta_s = (exact_next_apex(BALL, HAND.with_(A=HAND.A + h), phase, height)[1]
              - exact_next_apex(BALL, HAND.with_(A=HAND.A - h), phase, height)[1]) / (2 * h)
    assert lam == pytest.approx(lam_s, abs=0.02) and beta == pytest.approx(beta_s, rel=0.02)
    assert beta > 1.0 and abs(lam) < 0.3      # the amplitude is a strong energy actuator; the aligned clock contracts


def test_apex_error_contracts_by_the_stated_spectral_radius():
    """From a 1 cm deficit on the model floor the error ratio per cycle tends to the spectral radius
    of the closed loop [[lambda - g_P - g_I, -g_I], [1, 1]] (0.57 at the default gains)."""
    lam, _ = apex_sensitivity(BALL, HAND)
    g_p, g_i = GAINS
    rho = max(abs(np.linalg.eigvals([[lam - g_p - g_i, -g_i], [1.0, 1.0]])))
    assert rho == pytest.approx(0.57, abs=0.01)
    errors = _closed_loop(BALL, -0.01, GAINS, 12, height_shift=False)
    assert None not in errors
    ratios = np.array(errors[5:]) / np.array(errors[4:-1])
    assert ratios == pytest.approx(rho, abs=0.02)
    assert abs(errors[-1]) < 2e-4


def test_integral_action_rejects_a_lower_floor_cor():
    """The true floor bounces with 0.80 (the model's 0.889, -10 %): with the feedback the ball is
    kept and the apex error falls below 1 cm (the amplitude near its 1.3 A_nom bound); without it
    (the same clock and height shift, the amplitude fixed) the apex sinks and the ball is lost."""
    lower = BallParams(K_H=BALL.K_H, COR=0.80)
    kept = _closed_loop(lower, 0.0, GAINS, 16)
    assert None not in kept and abs(kept[-1]) < 0.01
    off = _closed_loop(lower, 0.0, (0.0, 0.0), 16)
    assert off[-1] is None and min(e for e in off if e is not None) < -0.25


def test_apex_energy_command_bounds_and_back_calculation():
    dA, integral = apex_energy_command(-0.02, -0.01, gains=(0.2, 0.5), sensitivity=2.0)
    assert integral == pytest.approx(-0.03) and dA == pytest.approx((0.2 * 0.02 + 0.5 * 0.03) / 2.0)
    dA, integral = apex_energy_command(-0.3, 0.0, gains=(0.2, 0.5), sensitivity=2.0, bounds=(-0.03, 0.05))
    assert dA == 0.05 and -(0.2 * -0.3 + 0.5 * integral) / 2.0 == pytest.approx(0.05)   # at the bound, no wind-up
    assert apex_energy_command(0.01, 0.0, gains=(1.0, 1.0), sensitivity=2.0, band=0.02) == (0.0, 0.0)


def test_regulator_applies_the_apex_law_at_a_release():
    """A synthetic release with a low apex: the regulator's target amplitude is A_nom + dA of the law
    for the apex predicted from the release (the model floor's restitution) and its output
    ``apex_error`` is [eps, I]; the amplitude moves towards it at the rate limit."""
    pr = CorRegulatorParams(K_H=BALL.K_H, reentry_start=0.0, **dict(APEX_FEEDBACK))
    reg = CorEnergyRegulator(pr)
    sim = Simulator(reg)
    ctx = sim.get_mutable_context()
    reg.GetInputPort("hand_pose").FixValue(ctx, pose_vector(np.array([0.0, 0.6, 0.9]), R_0))
    z1, v1, t1 = 0.50, -2.0, 0.1
    reg.GetInputPort("ball_state_estimate").FixValue(ctx, [0, 0.6, z1, 0, 0, v1])
    reg.GetInputPort("observer_mode").FixValue(ctx, [1.0])
    sim.AdvanceTo(t1 - 0.5 * pr.period)
    reg.GetInputPort("observer_mode").FixValue(ctx, [0.0])
    sim.AdvanceTo(t1 + 0.5 * pr.period)
    e = reg.model_restitution(math.sqrt(v1 ** 2 + 2 * 9.81 * (z1 - pr.r_B)))
    z_a = flight_apex(0.0, z1, v1, cor=e, r_B=pr.r_B, g=pr.g, floor_contact_time=0.0)[1]
    z_star = reg.orbit_target(reg.model_restitution(4.0), reg.A_nom)[1]
    dA, integral = apex_energy_command(z_a - z_star, 0.0, gains=pr.apex_gains, sensitivity=reg.apex_sensitivity,
                                       bounds=((pr.amplitude_range[0] - 1) * reg.A_nom, (pr.amplitude_range[1] - 1) * reg.A_nom))
    assert z_a - z_star < -0.05 and dA > 0.0
    assert reg.GetOutputPort("apex_error").Eval(ctx) == pytest.approx([z_a - z_star, integral], abs=1e-12)
    sim.AdvanceTo(t1 + 0.4)
    assert reg.GetOutputPort("hand_amplitude").Eval(ctx)[0] == pytest.approx(reg.A_nom + dA, abs=1e-9)


def test_apex_feedback_needs_the_reentry():
    with pytest.raises(ValueError, match="apex_feedback"):
        CorRegulatorParams(apex_feedback=True)
    with pytest.raises(ValueError, match="apex_gains"):
        CorRegulatorParams(reentry=True, apex_feedback=True, apex_gains=(0.0, -1.0))


def test_lwr_feedback_choice_is_explicit():
    """The apex-energy feedback is the LWR's default; asking for the earlier regulators alone with it
    on raises (naming the field) before anything is built, instead of replacing them silently."""
    from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_arm

    with pytest.raises(ValueError, match="cor_regulation = True .* apex_feedback = False"):
        simulate_dribbling_arm(duration=0.1, cor_regulation=True)
    with pytest.raises(ValueError, match="DribbleArmScenario.cycle_feedback"):
        DribbleArmScenario(cycle_feedback=True)
    assert DribbleArmScenario().apex_feedback and DribbleArmScenario(cycle_feedback=True, apex_feedback=False).arm_kwargs()[
        "cycle_feedback"]
