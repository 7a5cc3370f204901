"""Experiments of Sec. VII-B: impact, tracking, disturbance (short runs)."""
import numpy as np
import pytest

from diagrams.esp.experiments import (
    PAPER_TRACKING_SPEEDS_DEG,
    ImpactParams,
    run_disturbance_experiment,
    run_impact_experiment,
    run_tracking_experiment,
    settle_time,
)


def test_settle_time_definition():
    t = np.linspace(0, 1, 101)
    e = np.radians(np.where(t < 0.42, 2.0, 0.5))[None, :] * np.ones((2, 1))
    assert settle_time(t, e, 0.2) == pytest.approx(0.42 - 0.2, abs=0.011)
    assert settle_time(t, np.radians(2.0) * np.ones((1, 101)), 0.2) == np.inf
    assert settle_time(t, np.zeros((1, 101)), 0.2) == 0.0


@pytest.fixture(scope="module")
def impacts():
    return {c: run_impact_experiment(controller=c, stiffness="medium", duration=1.2) for c in ("esp+", "tomei")}


def test_impact_impulse_and_esp_damping(impacts):
    r = impacts["esp+"]
    m = r.metadata
    imp = ImpactParams()
    assert m["impact_speed"] == pytest.approx(np.sqrt(2 * 9.81 * (1 - np.cos(np.radians(30)))))
    expected = (1 + imp.restitution) * imp.mass * m["effective_mass"] / (imp.mass + m["effective_mass"]) * m["impact_speed"]
    assert m["impulse"] == pytest.approx(expected)
    assert np.abs(r.error_deg).max() > 1.0            # the impact really deflects the arm
    assert r.settle_time < 0.4                          # paper: < 0.25 s at medium stiffness
    assert np.all(r.peak_torque <= np.array([65, 65, 65, 65, 4]) + 1e-9)   # saturations active
    # Tomei's motor PD has no link-side damping: it does not settle within the same window.
    assert impacts["tomei"].settle_time > 2 * r.settle_time
    np.testing.assert_allclose(r.q_desired[:, -1], r.q_desired[:, 0])


def test_tracking_speeds_and_exact_model_tracking():
    r = run_tracking_experiment(controller="esp", stiffness="stiff", duration=2.8)
    np.testing.assert_allclose(r.metadata["peak_speed_deg"], PAPER_TRACKING_SPEEDS_DEG, rtol=0.01)
    assert max(r.metadata["max_error_deg"]) < 0.05  # plant = model: tracking up to integration error
    rf = run_tracking_experiment(controller="esp", stiffness="stiff", duration=2.8, friction=True)
    assert max(rf.metadata["max_error_deg"]) > max(r.metadata["max_error_deg"])


def test_disturbance_is_rejected():
    r = run_disturbance_experiment(controller="esp", stiffness="medium", duration=2.0)
    assert np.abs(r.error_deg).max() > 1.0 and r.settle_time < 0.35   # paper: about 0.3 s


@pytest.mark.parametrize("kw,match", [
    (dict(controller="pid", stiffness="medium"), "controller"),
    (dict(controller="esp", stiffness="jelly"), "stiffness"),
    (dict(controller="esp", stiffness="medium", duration=0.0), "duration"),
])
def test_bad_input(kw, match):
    with pytest.raises(ValueError, match=match):
        run_impact_experiment(**kw)


def test_stencil_route_gives_the_autodiff_torques_through_the_impact(impacts):
    """States of the ESP+ impact run (velocities from the 1 ms logs) around and after the
    impact, where qdddot reaches ~5e3 rad/s^3: the two derivative routes' torques agree to 1e-8 Nm."""
    from systems.elastic.arm import ElasticJointArm, hasy_arm_params
    from systems.elastic.esp import PAPER_K_P, EspController, ModalDamping
    from systems.elastic.trajectory import ConstantTrajectory

    r = impacts["esp+"]
    arm = ElasticJointArm(hasy_arm_params("medium"))
    make = lambda route: EspController(arm, "esp+", K_P=np.array(PAPER_K_P), damping=ModalDamping(),  # noqa: E731
                                       derivatives=route)
    st, ad = make("stencil"), make("autodiff")
    qd, thd = np.gradient(r.q, r.t, axis=1), np.gradient(r.theta, r.t, axis=1)
    des = ConstantTrajectory(r.q_desired[:, 0]).derivatives(0.0)
    du = [np.max(np.abs(st.compute(r.q[:, k], qd[:, k], r.theta[:, k], thd[:, k], des).u
                        - ad.compute(r.q[:, k], qd[:, k], r.theta[:, k], thd[:, k], des).u))
          for k in range(190, 400, 3)]
    assert max(du) < 1e-8
