"""Throw-and-catch diagram: contact calibration, a full throw, flight and catch."""
from dataclasses import replace

import numpy as np
import pytest

from diagrams.catching.throw_and_catch import (
    BallContact,
    calibrate_dissipation,
    measure_restitution,
    run_throw_and_catch,
)
from systems.catching.ballistic import BallisticPath
from systems.catching.robot import TABLE_I, CatchingRobot


@pytest.fixture(scope="module")
def result():
    return run_throw_and_catch()


def test_contact_restitution_is_calibrated_to_table_i():
    """The default contact returns rho = 0.35 at the Table I relative impact speed; the
    calibration recovers the default dissipation; Hunt-Crossley restitution falls with speed."""
    assert measure_restitution(BallContact(), 0.68) == pytest.approx(TABLE_I["rho"], abs=0.01)
    assert calibrate_dissipation() == pytest.approx(BallContact().dissipation, rel=0.02)
    e = [measure_restitution(BallContact(), v) for v in (0.3, 0.68, 1.5)]
    assert e[0] > e[1] > e[2]
    assert measure_restitution(replace(BallContact(), dissipation=0.0)) > 0.85   # nearly elastic


def test_full_throw_and_catch_succeeds(result):
    assert result.success and result.failure is None and result.reason is None
    r = TABLE_I["r"]
    assert -r <= result.ball_in_box[0] <= TABLE_I["q3_max"] + r
    assert result.ball_in_box[1] == pytest.approx(r, abs=2e-3)


def test_thrown_ball_follows_the_table_i_flight(result):
    """The physical release (contact, PD tracking) is close to the planned Table I release: the
    measured flight path, extrapolated to t_r, is within 5 mm, 3 % speed and 1 deg of it (this
    project: 2.7 mm, +1.6 %, -0.15 deg; 3.8 cm apart at t = 0, hence the calibration)."""
    T = TABLE_I
    nominal = BallisticPath(u_r=T["u_r"], w_r=T["w_r"], nu_r=T["nu_r"], alpha_r=T["alpha_r"], t_r=T["t_r"])
    measured = result.plan.path
    t_r = T["t_r"]
    assert np.linalg.norm(np.subtract(measured.position(t_r), nominal.position(t_r))) < 5e-3
    v_m, v_n = np.asarray(measured.velocity(t_r)), np.asarray(nominal.velocity(t_r))
    assert np.linalg.norm(v_m) == pytest.approx(np.linalg.norm(v_n), rel=0.03)
    assert abs(np.arctan2(v_m[1], v_m[0]) - np.arctan2(v_n[1], v_n[0])) < np.radians(1.0)
    # the logged ball passes through the measured path
    i = int(np.argmin(np.abs(result.t)))
    np.testing.assert_allclose(result.ball_uw[:, i], measured.position(result.t[i]), atol=2e-3)


def test_pd_tracking_during_p3(result):
    """Paper, Fig. 20: worst-case workspace error below 3 mm during P3 with K_P = 12000,
    K_D = 100; the catcher's PD torques stay within the Table I limits."""
    rb = CatchingRobot()
    i = (result.t >= 0) & (result.t <= result.plan.p3.t_f)
    err = np.linalg.norm(rb.contact_point(result.catcher_q[:, i]) - rb.contact_point(result.catcher_q_desired[:, i]),
                         axis=0)
    assert np.max(err) < 3e-3
    assert np.all(np.abs(result.catcher_tau) <= np.array(TABLE_I["tau_max"])[:, None])


def test_the_ball_leaves_the_box_without_the_catch():
    """Cross-check of the success test: with a 4 % release-speed error the same catch fails."""
    miss = run_throw_and_catch(release_perturbation=(0.0, 0.04))
    assert not miss.success and miss.failure == "ball_lost" and "not at rest in the box" in miss.reason


@pytest.mark.parametrize("kw", [dict(wall_height=-0.01), dict(log_period=0.0)])
def test_bad_input(kw):
    with pytest.raises(ValueError):
        run_throw_and_catch(**kw)


def test_bad_contact_is_refused_when_made():
    with pytest.raises(ValueError, match="BallContact.mass"):
        BallContact(mass=-1.0)
