"""6-DoF dribbling diagrams (Sec. V-C to V-E): closed loop from force information only."""
import numpy as np
import pytest

from diagrams.dribbling.arm import observer_errors, simulate_dribbling_planar


@pytest.fixture(scope="module")
def planar():
    return simulate_dribbling_planar(duration=4.0)


def test_planar_dribbling_keeps_the_ball_and_converges_laterally(planar):
    r = planar
    assert not r.ball_lost
    assert r.t[-1] == pytest.approx(4.0, abs=2e-3)
    # one hand contact per 0.52 s cycle: count rising edges of the hand-contact flag
    rises = np.sum(np.diff(r.contact_flags[:, 1]) > 0.5)
    assert rises >= int(4.0 / 0.52) - 1
    # the ball stays in the y-z plane (3-DoF ball by symmetry)
    assert np.abs(r.ball_position[:, 0]).max() < 1e-9
    # lateral error shrinks from 5 cm at release
    d = r.ball_cylindrical[:, 1]
    assert abs(d[0] - 0.6) > 0.04
    assert np.abs(d[r.t > 3.0] - 0.6).max() < 0.01


def test_planar_observer_tracks_the_ball_from_force_only(planar):
    e = observer_errors(planar, after=1.0)
    assert e["raw_contact"] < 0.015
    assert e["raw_all"] < 0.03


def test_bad_arguments():
    with pytest.raises(ValueError, match="duration"):
        simulate_dribbling_planar(duration=0.0)
    with pytest.raises(ValueError, match="feedback"):
        simulate_dribbling_planar(duration=1.0, feedback="camera")
    with pytest.raises(ValueError, match="ball_start"):
        simulate_dribbling_planar(duration=1.0, ball_start=(0, 0.6, 0.05))
    with pytest.raises(ValueError, match="setpoints"):
        simulate_dribbling_planar(duration=1.0, setpoints=[])


def test_hand_urdf_matches_the_contact_model():
    """The finger plate drawn and weighed in urdf/lwr3_7dof.urdf is the FingerParams plane."""
    import re
    from pathlib import Path

    from systems.dribbling.contact import FingerParams

    fp = FingerParams()
    text = (Path(__file__).resolve().parent.parent / "urdf" / "lwr3_7dof.urdf").read_text()
    m = re.search(r'<visual name="spring_steel_fingers"><origin xyz="([^"]+)"[^>]*/><geometry><box size="([^"]+)"', text)
    assert m, "finger visual missing"
    c = np.array(m.group(1).split(), float)
    size = np.array(m.group(2).split(), float)
    assert c[0] + size[0] / 2 == pytest.approx(fp.delta_x)  # foam face on the contact plane
    assert c[2] - size[2] / 2 == pytest.approx(fp.delta_z) and size[2] == pytest.approx(fp.length)
    assert size[1] == pytest.approx(fp.width)


@pytest.fixture(scope="module")
def arm_run():
    from diagrams.dribbling.arm import simulate_dribbling_arm

    return simulate_dribbling_arm(duration=2.0)


def test_full_arm_diagram_dribbles_from_force_only(arm_run):
    """Flexible-joint LWR + impedance control + sensor + observers (Figs. 33-34), 2 s."""
    r = arm_run
    assert not r.ball_lost and r.t[-1] == pytest.approx(2.0, abs=2e-3)
    rises = np.sum(np.diff(r.contact_flags[:, 1]) > 0.5)
    assert rises >= 3
    # the estimated contact wrench (sensor + acceleration observer + load compensation) follows
    # the true one: errors of the order of the load-compensation error, far below the peak force
    W, Wh = r.contact_wrench, r.meta["contact_wrench_estimate"]
    err = np.linalg.norm(Wh[:, :3] - W[:, :3], axis=1)
    contact = np.linalg.norm(W[:, :3], axis=1) > 0
    assert np.abs(W[:, 0]).max() > 10.0
    assert np.median(err[contact]) < 1.5  # measured 0.9 N (peaks: wrist ringing, stick-slip)
    assert np.percentile(err[~contact], 99) < 3.0  # no phantom contact above the 3 N threshold
    # the contact force acts along -x_EE (the ball pushes the hand back)
    assert W[:, 0].max() <= 1e-9
    e = observer_errors(r, after=0.5)
    assert e["raw_contact"] < 0.1


def test_arm_estimate_is_free_of_the_post_filter_lag_along_gravity(arm_run):
    """The lag compensation along gravity: the post filter alone (three 25 Hz lags) delays the
    TRUE vertical ball motion by ~19 ms, 4.1 cm RMS at the ball's 2-4 m/s; the filtered estimate
    must beat that lag by far (measured after 1 s: 1.1 cm against 4.1 cm, the rest the raw
    observer's convergence from the start error; 0.4 cm against 4.1 cm after 3 s)."""
    import math

    r = arm_run
    a = 1.0 - math.exp(-2.0 * math.pi * 25.0 * 1e-3)
    y = np.tile(r.ball_position[0], (3, 1))
    lagged = np.empty_like(r.ball_position)
    for k, p in enumerate(r.ball_position):   # the log at t_k holds the filter before its update at t_k
        lagged[k] = y[2]
        y[0] += a * (p - y[0])
        y[1] += a * (y[0] - y[1])
        y[2] += a * (y[1] - y[2])
    sel = r.t >= 1.0
    lag_rms = np.sqrt(np.mean((lagged - r.ball_position)[sel, 2] ** 2))
    est_rms = np.sqrt(np.mean((r.ball_position_estimate - r.ball_position)[sel, 2] ** 2))
    assert lag_rms > 0.03
    assert est_rms < 0.4 * lag_rms


def test_arm_diagram_rejects_bad_input():
    from diagrams.dribbling.arm import simulate_dribbling_arm

    with pytest.raises(ValueError, match="duration"):
        simulate_dribbling_arm(duration=-1.0)
    with pytest.raises(ValueError, match="sensor_noise"):
        simulate_dribbling_arm(duration=1.0, sensor_noise=(-1.0, 0.0))
    with pytest.raises(ValueError, match="arm"):
        simulate_dribbling_arm(duration=1.0, arm="lwr")
    with pytest.raises(ValueError, match="feedback"):
        simulate_dribbling_arm(duration=1.0, feedback="vision")
    with pytest.raises(ValueError, match="impedance"):
        simulate_dribbling_arm(duration=1.0, impedance={"K_x": 1})
    with pytest.raises(ValueError, match="observer = 'kalman' must be a BallObserver3DParams"):
        simulate_dribbling_arm(duration=1.0, observer="kalman")


@pytest.mark.slow
def test_full_arm_dribbles_30_s_and_follows_a_setpoint_change():
    """Issue acceptance: the full diagram dribbles >= 30 s from force sensing only (no ball state
    reaches the controller), with the observer within a stated error, and follows the online
    set-point change of Fig. 35 (45 deg in phi_B, 7 cm in d_B at t = 12 s). About 75 s."""
    from diagrams.dribbling.arm import simulate_dribbling_arm

    r = simulate_dribbling_arm(duration=30.0, setpoints=[(0.0, 0.0, 0.6), (12.0, np.radians(45.0), 0.67)])
    assert not r.ball_lost and r.t[-1] == pytest.approx(30.0, abs=2e-3)
    assert np.sum(np.diff(r.contact_flags[:, 1]) > 0.5) >= int(30.0 / 0.52) - 2  # one contact per cycle
    e = observer_errors(r, after=1.0)
    assert e["raw_contact"] < 0.05  # measured 0.011 m (0.020 m with the sliding-mode channel)
    assert e["filtered_rms"] < 0.02  # the post filter's lag removed along gravity (0.042 m without)
    cyl = r.ball_cylindrical
    before = cyl[(r.t > 9.0) & (r.t < 12.0)]
    last = cyl[r.t > 26.0]
    assert abs(np.degrees(before[:, 0]).mean()) < 1.0
    assert abs(np.degrees(last[:, 0]).mean() - 45.0) < 8.0  # measured 49.8 deg (overshoot decaying)
    assert last[:, 1].mean() - before[:, 1].mean() > 0.035  # measured +0.069 m of the 0.07 m step
    # contact force in the cycle (paper: about 20 N along x of EE)
    F = np.abs(r.contact_wrench[r.t > 3.0, 0])
    assert 8.0 < F.max() < 25.0


def test_cycle_metrics_of_a_synthetic_run():
    """Per-cycle apex, peak force, d_B and phi_B (circular mean across +-pi) from onsets of hand
    contact, on logs built with known values."""
    from types import SimpleNamespace

    from diagrams.dribbling.arm import cycle_metrics

    t = np.arange(0.0, 10.0, 1e-3)
    period, k = 0.5, np.floor((t - 0.2) / 0.5)
    phase = (t - 0.2) - k * period
    hand = ((phase >= 0) & (phase < 0.1) & (t >= 0.2)).astype(float)
    apex = 0.6 + 0.01 * k                       # cycle k: apex 0.6 + 0.01 k at mid-cycle
    z = apex - 4.0 * (phase - 0.3) ** 2
    phi = np.pi - 0.01 + 0.02 * (phase > 0.25)  # straddles +-pi: circular mean pi
    d = 0.55 + 0.02 * np.sin(2 * np.pi * phase / period)
    pos = np.column_stack([-d * np.sin(phi), d * np.cos(phi), z])
    F = np.zeros((t.size, 6))
    F[:, 0] = hand * (10.0 + k)                  # peak 10 + k in cycle k
    flags = np.column_stack([np.zeros_like(t), hand])
    m = cycle_metrics(SimpleNamespace(t=t, ball_position=pos, contact_wrench=F, contact_flags=flags), after=3.0)
    ks = np.arange(6, 19)                        # whole cycles starting at 3.2 s ... 9.2 s
    np.testing.assert_allclose(m["onsets"][:-1], 0.2 + 0.5 * ks, atol=1.5e-3)   # within a sample
    np.testing.assert_allclose(m["apex"], 0.6 + 0.01 * ks, atol=1e-5)
    np.testing.assert_allclose(m["peak_force"], 10.0 + ks)
    np.testing.assert_allclose(m["d_B"], 0.55, atol=1e-4)
    np.testing.assert_allclose(np.abs(m["phi_B"]), np.pi, atol=1e-3)
    assert cycle_metrics(SimpleNamespace(t=t, ball_position=pos, contact_wrench=F, contact_flags=flags),
                         after=9.8)["apex"].size == 0


def test_observer_errors_of_a_result_without_the_raw_observer_log_name_the_field():
    """A result without ``observer_raw`` (the field is optional) cannot give the raw errors:
    ``ValueError`` naming the field, not an error from indexing None."""
    from diagrams.dribbling.arm import DribblingArmResult

    n = 5
    r = DribblingArmResult(t=np.arange(n) * 1e-3, ball_position=np.zeros((n, 3)), ball_position_estimate=np.zeros((n, 3)),
                           hand_pose=np.zeros((n, 12)), contact_wrench=np.zeros((n, 6)), contact_flags=np.zeros((n, 2)),
                           tilts=np.zeros((n, 2)), setpoints=np.zeros((n, 2)), ball_lost=False, wall_time=0.0)
    with pytest.raises(ValueError, match="observer_raw"):
        observer_errors(r, after=0.0)
