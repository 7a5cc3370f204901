"""The elastic arm's plan check (``plan_torques`` over ``plan_check_window``) sees every value of
the plan: the link plan is T-periodic after the blend's reach, so the window's torques are the
whole run's."""
import numpy as np

from diagrams.dribbling.elastic_arm import LOG_PERIOD, MODEL, ElasticArmDribbleParams, link_plan, plan_check_window
from systems.elastic.arm import hasy_arm_params
from systems.elastic.hand_path import plan_torques
from systems.elastic.trajectory import SmoothedSampledTrajectory


def test_the_plan_is_periodic_after_the_window_start_and_the_window_holds_the_whole_runs_peaks():
    params = ElasticArmDribbleParams()
    T = params.hand_trajectory.T
    window = plan_check_window(params)
    m = int(np.ceil(SmoothedSampledTrajectory.CUT * params.smoothing / LOG_PERIOD))
    t_periodic = params.hand_trajectory.ramp_duration + (m + 1) * LOG_PERIOD
    assert window == t_periodic + LOG_PERIOD + T
    duration = window + 1.5 * T
    trajectory, t_plan, _ = link_plan("fingers", params, duration=duration)
    arm = hasy_arm_params(sigma_deg=0.0, model=MODEL)
    n_per = int(round(T / LOG_PERIOD))
    t = t_plan[t_plan <= duration - T]
    whole = plan_torques(arm, trajectory, np.concatenate([t, t + n_per * LOG_PERIOD]))
    u0, u1 = whole.motor_torque[:t.size], whole.motor_torque[t.size:]
    scale = np.abs(whole.motor_torque).max()
    late = t >= t_periodic - 1e-12
    # periodic from t_periodic on, to the stencil's round-off (eps theta / h^2, about 1e-8 of the peak);
    # not before (the hand is held at its start before t = 0)
    assert np.abs(u1[late] - u0[late]).max() < 1e-7 * scale
    assert np.abs(u1[~late] - u0[~late]).max() > 1e-3 * scale
    short = plan_torques(arm, trajectory, t_plan[t_plan <= window])
    full = plan_torques(arm, trajectory, t_plan[t_plan <= duration])
    np.testing.assert_allclose(short.peak_ratio, full.peak_ratio, rtol=1e-7)
    np.testing.assert_allclose(short.link_peak_ratio, full.link_peak_ratio, rtol=1e-7)
