"""Failures are named (issue 17, item 5): a lost ball and a controller failure are different
outcomes of a dribbling or ESP run, each with its documented name, and tables count them apart."""
import numpy as np
import pytest

from systems.common.failures import (
    ARM_CATCHING,
    BALL_LOST,
    CATCHING,
    CONTROLLER,
    DRIBBLING,
    FAILURES,
    INFEASIBLE_THROW,
    LABELS,
    PLANNER_FAILED,
    check_failure,
    failure_counts,
    failure_summary,
)

#: The elastic arm with the ball resting on the floor below the hand: the hand never touches it.
BALL_ON_FLOOR = dict(ball_start_cycle_K_H=None, ball_start=(0.0, 0.4, 0.121), ball_start_velocity=(0.0, 0.0, 0.0),
                     estimate_error=(0.0, 0.0, 0.0))


def test_the_failure_names_are_one_documented_set():
    assert set(FAILURES) == {BALL_LOST, CONTROLLER, PLANNER_FAILED, INFEASIBLE_THROW, *ARM_CATCHING} == {
        *DRIBBLING, *CATCHING, *ARM_CATCHING}
    assert set(ARM_CATCHING) == {"unreachable", "planner", "bounced_out", "dropped"}
    assert len(set(LABELS.values())) == len(LABELS) == len(FAILURES)   # one label per name, no two alike
    assert check_failure(None) is None and check_failure("controller") == "controller"
    with pytest.raises(ValueError, match="ball_lost"):
        check_failure("lost")
    assert failure_counts([None, "ball_lost", None, "controller"], DRIBBLING) == {"ok": 2, "ball_lost": 1, "controller": 1}
    counts = failure_counts(["planner_failed", None, "infeasible_throw", "planner_failed"], CATCHING)
    assert counts == {"ok": 1, "ball_lost": 0, "planner_failed": 2, "infeasible_throw": 1}
    assert failure_summary(counts) == "lost 0, planner 2, infeasible 1"
    with pytest.raises(ValueError, match="controller"):
        failure_counts(["controller"], CATCHING)   # a catching run has no ESP controller


def test_elastic_arm_table_keeps_a_controller_failure_apart_from_a_lost_ball(tmp_path):
    """ESP+ asked for a fixed-point tolerance below round-off (1e-99 rad) cannot solve (38):
    the run stops with failure "controller" at the first tick, the ball is not lost (it used to
    be reported as ball_lost=True). A ball left on the floor is lost (no contact within the
    ramp-in and three cycles). The benefit table and its outcome counts keep them apart."""
    import dataclasses

    from diagrams.dribbling.elastic_arm import ElasticArmDribbleParams, simulate_elastic_arm_dribbling
    from diagrams.dribbling.elastic_arm_study import benefit_table, format_benefit

    rows = benefit_table({"tolerance below round-off": (0.0, dict(eta_tol=1e-99)), "ball on the floor": (0.0, BALL_ON_FLOOR)},
                         duration=2.0, disturbances=["nominal"])
    bad, lost = rows
    assert bad["failure"] == CONTROLLER and "(38) not solved" in bad["reason"] and np.isnan(bad["lost_time"])
    assert lost["failure"] == BALL_LOST and 1.5 < lost["lost_time"] < 1.7      # ramp-in 0 + 3 T = 1.56 s, checked each ms
    assert not bad["kept"] and not lost["kept"]
    table = format_benefit(rows)
    assert "controller failed at 0.001 s" in table and "lost at 1.6 s" in table
    assert "0 kept, 1 ball lost, 1 controller" in table
    r = simulate_elastic_arm_dribbling(duration=0.05, sigma_deg=0.0, hand="fingers",
                                       params=ElasticArmDribbleParams(eta_tol=1e-99))
    assert r.failure == CONTROLLER and not r.ball_lost and r.meta["simulated"] < 0.01
    r.save(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as d:
        assert str(d["failure"]) == "controller" and not bool(d["ball_lost"]) and "(38)" in str(d["reason"])
    with pytest.raises(ValueError, match="contradicts"):
        dataclasses.replace(r, ball_lost=True)


def test_esp_experiment_controller_failure_is_named_and_has_no_settle_time():
    from diagrams.esp.experiments import run_impact_experiment
    from diagrams.esp.figures import format_settle_time

    ok = run_impact_experiment(controller="esp+", stiffness="medium", duration=0.4)
    assert ok.failure is None and ok.reason is None and ok.t[-1] == pytest.approx(0.4, abs=1e-3)
    bad = run_impact_experiment(controller="esp+", stiffness="medium", duration=0.4, esp_options=dict(eta_tol=1e-99))
    assert bad.failure == CONTROLLER and "esp+ failed at t = " in bad.reason and bad.t[-1] < 0.01
    assert np.isnan(bad.settle_time) and not bad.settled and format_settle_time(bad.settle_time, failure=bad.failure) \
        == "controller failed"
    with pytest.raises(ValueError, match="esp_options"):
        run_impact_experiment(controller="tomei", stiffness="medium", duration=0.1, esp_options=dict(eta_tol=1e-9))


def test_one_dof_run_names_a_lost_ball():
    from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
    from systems.dribbling.hand import HandParams

    r = Dribble1DofScenario(duration=3.0).simulate()
    assert r.failure is None and not r.ball_lost and r.contact_start_times.size >= 4
    never = simulate_dribbling_1dof(hand=HandParams(z0=3.0), duration=6.0, ball_initial_state=(1.0, 0.0))
    assert never.failure == BALL_LOST and never.came_to_rest and "came to rest" in never.reason
    # a hand that stops reaching the ball: it dribbles, then the hand is raised above it for good
    # (hand offset 0.95 m: the Fig. 20 throw reaches it, the rebound after the floor does not)
    once = simulate_dribbling_1dof(hand=HandParams(z0=0.95, A=0.1, T=0.52), duration=3.0, ball_initial_state=(0.45, 3.5))
    assert once.contact_start_times.size >= 1
    assert once.failure == BALL_LOST and ("two periods" in once.reason or "came to rest" in once.reason)


def test_planar_arm_run_names_a_lost_ball():
    from diagrams.dribbling.arm import simulate_dribbling_planar

    r = simulate_dribbling_planar(duration=2.2, ball_start=(0.0, 0.65, 0.121), ball_start_velocity=(0.0, 0.0, 0.0),
                                  estimate_error=(0.0, 0.0, 0.0))
    assert r.ball_lost and r.failure == BALL_LOST and "detected at t = " in r.reason and r.t[-1] < 2.2
