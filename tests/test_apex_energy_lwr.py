"""The apex-energy feedback on the flexible-joint LWR (simulate_dribbling_arm(apex_feedback=True)),
the fingers 20 % softer than the model, one 4 s run at the diagram's defaults otherwise.

Without the feedback this run loses the ball at 3.10 s (the fault campaign's row: the releases
fall 1.86 / 1.56 / 1.31 / 0.86 m/s, the apexes 0.58 / 0.52 / 0.48 / 0.43 m). With it the
amplitude of (84) rises by the integral action on the predicted apex error
(``systems.dribbling.cycle.reentry.apex_energy_command``) and the ball is kept. The tests check
that, and that the logged apex error is the law's input recomputed from the logged release
estimate."""
import numpy as np
import pytest

from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_arm
from systems.dribbling.contact import finger_stiffness
from systems.dribbling.cycle.reentry import flight_apex
from systems.dribbling.energy_regulation import CorEnergyRegulator, CorRegulatorParams
from systems.dribbling.model_errors import ModelErrors


def _regulator() -> CorEnergyRegulator:
    """The regulator's model as ``add_cor_regulator`` builds it (the model ball, floor and finger)."""
    s = DribbleArmScenario()
    fp = s.controller.finger
    return CorEnergyRegulator(CorRegulatorParams(hand=s.controller.hand, K_H=float(finger_stiffness(fp.nominal_contact, fp)),
                                                 m_B=s.ball.m_B, r_B=s.ball.r_B, floor=s.contact.floor))


@pytest.fixture(scope="module")
def softer_finger_run():
    return simulate_dribbling_arm(duration=4.0, model_errors=ModelErrors(finger_stiffness=-0.2), apex_feedback=True)


@pytest.mark.slow
def test_apex_feedback_keeps_the_softer_finger_and_raises_the_amplitude(softer_finger_run):
    r = softer_finger_run
    assert not r.ball_lost
    A = r.meta["hand_amplitude"][:, 0]
    assert np.all(A[r.t < 0.5] == pytest.approx(0.17))                 # nothing during the ramp-in
    assert A[r.t > 1.0].min() > 0.185 and A.max() <= 1.3 * 0.17 + 1e-12  # more energy, within the bound
    eps = r.meta["apex_error"][:, 0]
    assert eps[r.t < 0.6].min() < -0.1 and abs(eps[-1]) < 0.03           # the deficit after the ramp-in, closed


@pytest.mark.slow
def test_logged_apex_error_is_the_predicted_apex_of_the_release_estimate(softer_finger_run):
    """At each release the regulator sees (its observer mode leaving contact) after the ramp-in, the
    logged apex error 5 ms later is z_a - z* with z_a from the logged release estimate and the logged
    COR estimate (the model floor's before the first identification; ``flight_apex``) and z* the model orbit's apex, within 1 mm (the log and the
    regulator may see the release a sample apart)."""
    r = softer_finger_run
    reg = _regulator()
    pr = reg.params
    _, z_star = reg.orbit_target(reg.model_restitution(4.0), reg.A_nom)
    mode, raw, cor, eps = r.observer_mode, r.observer_raw, r.meta["cor_estimate"], r.meta["apex_error"][:, 0]
    rel = np.where((mode[:-1] == 1) & (mode[1:] != 1))[0] + 1
    rel = rel[(r.t[rel] >= pr.hand.ramp_duration) & (r.t[rel] < r.t[-1] - 0.01)]
    assert rel.size >= 5
    for k in rel:
        v_d = np.sqrt(raw[k, 5] ** 2 + 2.0 * pr.g * (raw[k, 2] - pr.r_B))
        e = cor[k, 0] if cor[k, 2] > 0 else reg.model_restitution(v_d)     # the model's before an identification
        z_a = flight_apex(0.0, raw[k, 2], raw[k, 5], cor=e, r_B=pr.r_B, g=pr.g, floor_contact_time=0.0)[1]
        assert eps[k + 5] == pytest.approx(z_a - z_star, abs=1e-3), r.t[k]
