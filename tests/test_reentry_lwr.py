"""The re-entry alone on the flexible-joint LWR (simulate_dribbling_arm(cycle_feedback=True,
apex_feedback=False)), ball 10 % heavier than the model, one 3.5 s run at the diagram's defaults
otherwise (the ball observer's horizontal Kalman update, ``LWR_BALL_OBSERVER``).

What the re-entry does (``systems.dribbling.cycle.reentry``): at each release it predicts the ball's
next free-flight apex (t_a, z_a) from the observer's release estimate (``flight_apex``: the fall
(24), the floor bounce (25), the rise (26)) and shifts the hand's trajectory (84) by tau in time and
dz in height towards the 1-DoF orbit's apex (phi*, z*) (``reentry_shift``; on the LWR dz at half
gain beyond a 3 cm dead zone, bounded to 0.15 m). The tests check that chain on the closed loop:
the prediction it acts on is the true ball's (the release estimate is good to the observer's
accuracy), and the logged shift is the law applied to that prediction."""
import numpy as np
import pytest

from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_arm
from systems.dribbling.contact import finger_stiffness
from systems.dribbling.cycle.reentry import dead_zone, flight_apex
from systems.dribbling.energy_regulation import CorEnergyRegulator, CorRegulatorParams
from systems.dribbling.model_errors import ModelErrors


@pytest.fixture(scope="module")
def heavier_ball_run():
    return simulate_dribbling_arm(duration=3.5, model_errors=ModelErrors(ball_mass=0.1), cycle_feedback=True,
                                  apex_feedback=False)


def _regulator() -> CorEnergyRegulator:
    """The regulator's model as ``add_cor_regulator`` builds it (the model ball, floor and finger)."""
    s = DribbleArmScenario()
    fp = s.controller.finger
    return CorEnergyRegulator(CorRegulatorParams(hand=s.controller.hand, K_H=float(finger_stiffness(fp.nominal_contact, fp)),
                                                 m_B=s.ball.m_B, r_B=s.ball.r_B, floor=s.contact.floor))


@pytest.mark.slow
def test_reentry_keeps_the_heavier_ball_and_shifts_the_hand_after_the_ramp_in(heavier_ball_run):
    r = heavier_ball_run
    assert not r.ball_lost
    shift = r.meta["hand_shift"]
    assert np.all(shift[r.t < 0.5] == 0.0)                        # nothing during the ramp-in
    assert shift[:, 0].max() > 0.05 and shift[:, 3].min() < -0.03   # the clock shifted later, the hand lowered


@pytest.mark.slow
def test_reentry_acts_on_the_true_balls_next_apex(heavier_ball_run):
    """The free-flight apex predicted from the observer's estimate at each release after the first
    shifted contact (t > 1.2 s) is the one predicted from the true ball's release state within
    1 cm and 5 ms (measured: 0.0-0.2 cm, <= 1 ms; with the sliding-mode channel up to 3.6 cm, its
    release velocity up to 0.24 m/s off). Both on the model floor (at 4 m/s; the 10 % heavier
    ball's restitution differs from it by 1e-4)."""
    r = heavier_ball_run
    reg = _regulator()
    off = np.where(np.diff(r.contact_flags[:, 1]) < -0.5)[0] + 1
    off = off[r.t[off] > 1.2]
    assert off.size >= 3
    kw = dict(cor=reg.model_restitution(4.0), r_B=reg.params.r_B, g=reg.params.g,
              floor_contact_time=reg.floor_contact_time)
    for k in off:
        t_true, z_true = flight_apex(r.t[k], r.ball_position[k, 2], r.ball_velocity[k, 2], **kw)
        t_est, z_est = flight_apex(r.t[k], r.observer_raw[k, 2], r.observer_raw[k, 5], **kw)
        assert abs(z_est - z_true) < 0.01, (r.t[k], z_est, z_true)
        assert abs(t_est - t_true) < 0.005, (r.t[k], t_est, t_true)


@pytest.mark.slow
def test_reentry_height_shift_is_the_law_on_the_predicted_apex(heavier_ball_run):
    """At each release the regulator sees (its observer mode leaving contact), the height shift
    reached 0.31 s later (its blend lasts at most 0.3 s) is dz = 0.5 deadzone(z_a - z*, 3 cm),
    bounded to 0.15 m, with z_a the apex predicted from the logged release estimate and the
    identified COR, z* the model orbit's apex: the law recomputed from the logs, within 5 mm
    (measured: within 0.1 mm but for one release, 3.8 mm; the log and the regulator may see
    the release a sample apart)."""
    r = heavier_ball_run
    reg = _regulator()
    pr = reg.params
    _, z_star = reg.orbit_target(reg.model_restitution(4.0), reg.A_nom)
    mode, raw, cor, shift = r.observer_mode, r.observer_raw, r.meta["cor_estimate"], r.meta["hand_shift"]
    rel = np.where((mode[:-1] == 1) & (mode[1:] != 1))[0] + 1
    rel = rel[(r.t[rel] >= pr.hand.ramp_duration) & (r.t[rel] < r.t[-1] - 0.32)]
    assert rel.size >= 4
    for k in rel:
        _, z_a = flight_apex(r.t[k], raw[k, 2], raw[k, 5], cor=cor[k, 0], r_B=pr.r_B, g=pr.g,
                             floor_contact_time=reg.floor_contact_time)
        dz = float(np.clip(pr.reentry_gain[0] * dead_zone(z_a - z_star, pr.reentry_dead_band[0]),
                           -pr.reentry_max_offset, pr.reentry_max_offset))
        j = int(np.searchsorted(r.t, r.t[k] + 0.31))
        assert shift[j, 3] == pytest.approx(dz, abs=0.005), r.t[k]
