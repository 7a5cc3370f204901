"""In-flight re-planning: the closed-form segments, the OnlineCatchPlanner system, and the online
throw-and-catch diagram (offline plan vs camera + estimator + re-planning)."""
import math

import numpy as np
import pytest

from diagrams.catching.online import (
    PERTURB_DELAY,
    ThrowSpread,
    nominal_plan,
    release_in_convention,
    run_online_catch,
    throw_is_feasible,
)
from systems.catching.camera import CameraParams
from systems.catching.estimator import release_from_theta
from systems.catching.joint_path import (
    JointPath,
    Segment,
    check_motion,
    check_segment,
    corrected_segment,
    quintic_coefficients,
    quintic_eval,
)
from systems.catching.online_planner import OnlineCatchPlanner, SolveTimeModel, nominal_path
from systems.catching.robot import TABLE_I, CatchingRobot
from systems.catching.settings import CatchSettings
from systems.common.failures import BALL_LOST, INFEASIBLE_THROW


def test_quintic_meets_its_boundary_states_and_is_a_quintic():
    x0, v0, a0 = np.array([0.1, -0.2]), np.array([1.0, 0.3]), np.array([-2.0, 4.0])
    x1, v1, a1 = np.array([0.4, 0.1]), np.array([0.0, -0.5]), np.array([1.0, 0.0])
    T = 0.37
    c = quintic_coefficients(x0, v0, a0, x1, v1, a1, T)
    for got, want in zip(quintic_eval(c, 0.0), (x0, v0, a0)):
        np.testing.assert_allclose(got, want, atol=1e-12)
    for got, want in zip(quintic_eval(c, T), (x1, v1, a1)):
        np.testing.assert_allclose(got, want, atol=1e-10)
    # the derivatives are the derivatives (central differences), the 6th derivative is zero
    s, h = 0.2, 1e-6
    x_p, v_p, _ = quintic_eval(c, s + h)
    x_m, v_m, _ = quintic_eval(c, s - h)
    _, v, a = quintic_eval(c, s)
    np.testing.assert_allclose((x_p - x_m) / (2 * h), v, rtol=1e-7)
    np.testing.assert_allclose((v_p - v_m) / (2 * h), a, rtol=1e-6)
    ss = np.linspace(0, T, 9)
    X = quintic_eval(c, ss)[0]
    assert np.allclose(np.polyfit(ss, X[0], 6)[0], 0.0, atol=1e-6)


@pytest.fixture(scope="module")
def plan():
    return nominal_plan()


def test_nominal_path_and_a_zero_correction(plan):
    path = nominal_path(plan.p2, plan.p3, plan.p4)
    # continuous in position and velocity at the phase junctions (t = 0 and t_f)
    for t in (0.0, plan.p3.t_f):
        before, after = path.state(t - 1e-9), path.state(t + 1e-9)
        np.testing.assert_allclose(before[0], after[0], atol=1e-6)
        np.testing.assert_allclose(before[1], after[1], atol=1e-3)
    # before P2: its start held at rest; after P4: the rest position
    q, qd, _ = path.state(-5.0)
    np.testing.assert_allclose(qd, 0.0)
    q_end, qd_end, _ = path.state(10.0)
    np.testing.assert_allclose(q_end, path.state(path.t_end)[0])
    np.testing.assert_allclose(qd_end, 0.0)
    # a correction with zero offsets is the base motion, and within the limits of (43)
    seg, violated = corrected_segment(CatchingRobot(), CatchSettings(), path, -0.3, 0.0)
    assert violated == []
    for t in np.linspace(-0.3, 0.0, 7):
        for a, b in zip(seg.state(t), path.state(t)):
            np.testing.assert_allclose(a, b, atol=1e-12)
    with pytest.raises(ValueError, match="consecutive"):
        JointPath((Segment(0.0, 1.0, "quintic", seg.data[2]), Segment(1.5, 2.0, "quintic", seg.data[2])))


def test_a_correction_reaches_the_new_boundary_state_and_is_checked(plan):
    path = nominal_path(plan.p2, plan.p3, plan.p4)
    off = (np.array([0.01, -0.02]), np.array([0.05, 0.1]), np.zeros(2))
    seg, violated = corrected_segment(CatchingRobot(), CatchSettings(), path, -0.3, 0.0, end_offset=off)
    assert violated == []
    end, base = seg.state(0.0), path.state(0.0)
    for k in range(3):
        np.testing.assert_allclose(end[k] - base[k], off[k], atol=1e-9)
    start, base0 = seg.state(-0.3), path.state(-0.3)
    for k in range(3):
        np.testing.assert_allclose(start[k], base0[k], atol=1e-9)   # continuous where it starts
    # the same offset in 20 ms needs far more than the torque limits allow: refused, not clipped
    _, violated = corrected_segment(CatchingRobot(), CatchSettings(), path, -0.02, 0.0, end_offset=off)
    assert any(v.startswith("torque") or v.startswith("speed") for v in violated)


def _dense_excess(seg, settings, samples=20001, **kw):
    """The limits' largest excesses on a dense grid (brute force, the reference for check_segment)."""
    ts = np.linspace(seg.t0, seg.t1, samples)
    q, qd, qdd = (np.stack(a, axis=1) for a in zip(*(seg.state(t) for t in ts)))
    from systems.catching.joint_path import _excesses
    return _excesses(CatchingRobot(), settings, q, qd, qdd, kw.get("gamma_min"), kw.get("q3", 0.0), reduce=True)


def test_segment_limits_are_checked_between_samples(plan):
    """check_segment finds each limit's largest excess over the whole segment: never below a
    20001-point brute force and within 1e-7 of it (the speed exactly, from the roots of qddot);
    where a limit lies between the 41-sample maximum (the old check) and the true one, the old
    check passed the segment and check_segment refuses it."""
    path = nominal_path(plan.p2, plan.p3, plan.p4)
    settings = CatchSettings()
    off = (np.array([0.01, -0.02]), np.array([0.05, 0.1]), np.zeros(2))
    p2, _ = corrected_segment(CatchingRobot(), settings, path, -0.6, 0.0, end_offset=off)
    old4 = path.segments[-1]
    q3 = float(plan.p3.q3[-1])
    p4, _ = corrected_segment(CatchingRobot(), settings, old4, plan.p3.t_f, old4.t1, gamma_min=4.0, q3=q3,
                              start_offset=(np.array([2e-3, -1e-3]), np.array([0.02, 0.0]), np.zeros(2)))
    for seg, kw in ((p2, {}), (p4, dict(gamma_min=4.0, q3=q3))):
        assert len(seg.breaks()) > 3           # several polynomial pieces
        _, exact = check_segment(CatchingRobot(), settings, seg, **kw)
        dense = _dense_excess(seg, settings, **kw)
        for k in dense:
            assert dense[k] - 1e-9 <= exact[k] <= dense[k] + 1e-7, (k, exact[k], dense[k])
    # limits between the 41-sample maximum and the true maximum of the P4 correction (its speed
    # and torque peak between samples; P2's lie at its end, t = 0)
    kw = dict(gamma_min=4.0, q3=q3)
    ts = np.linspace(p4.t0, p4.t1, 41)
    q, qd, qdd = (np.stack(a, axis=1) for a in zip(*(p4.state(t) for t in ts)))
    tau = CatchingRobot().inverse_dynamics(q, qd, qdd)
    sampled_speed, sampled_torque = np.max(np.abs(qd)), np.max(np.abs(tau), axis=1)
    _, exact = check_segment(CatchingRobot(), settings, p4, **kw)
    true_speed = exact["speed"] + settings.qdot_max
    assert true_speed > sampled_speed + 1e-4
    tight = settings.with_(qdot_max=0.5 * (sampled_speed + true_speed))
    assert check_motion(CatchingRobot(), tight, q, qd, qdd, **kw) == []             # the 41 samples pass it
    assert [v for v in check_segment(CatchingRobot(), tight, p4, **kw)[0] if v.startswith("speed")]
    worst = int(np.argmax(sampled_torque - np.asarray(settings.tau_max)))
    true_torque = exact["torque"] + settings.tau_max[worst]
    assert true_torque > sampled_torque[worst] + 1e-6
    limits = list(settings.tau_max)
    limits[worst] = 0.5 * (sampled_torque[worst] + true_torque)
    tight = settings.with_(tau_max=tuple(limits))
    assert check_motion(CatchingRobot(), tight, q, qd, qdd, **kw) == []
    assert [v for v in check_segment(CatchingRobot(), tight, p4, **kw)[0] if v.startswith("torque")]


def _drive(planner, estimate, valid, t_from, t_to, clock_offset):
    """Run the planner alone with fixed inputs from catching time t_from to t_to; the desired states."""
    from systems.common.simulation import make_simulator

    ctx = planner.CreateDefaultContext()
    planner.GetInputPort("release_estimate").FixValue(ctx, estimate)
    planner.GetInputPort("estimate_valid").FixValue(ctx, [float(valid)])
    sim = make_simulator(planner, context=ctx, max_step_size=1e-3)
    ctx.SetTime(t_from - clock_offset)
    sim.Initialize()
    out = []
    for t in np.arange(t_from, t_to, 1e-3):
        sim.AdvanceTo(t - clock_offset + 1e-7)
        out.append((t, planner.get_output_port().Eval(sim.get_context()).copy()))
    return sim, out


def test_planner_follows_the_nominal_plan_without_re_planning(plan):
    nominal = nominal_path(plan.p2, plan.p3, plan.p4)
    offset = -1.0
    planner = OnlineCatchPlanner(CatchSettings(), nominal, plan.p3, replan=False, clock_offset=offset)
    prior = release_in_convention((plan.path.u_r, plan.path.w_r), plan.path.velocity(plan.path.t_r), plan.path.t_r,
                                  TABLE_I["t_r"])
    sim, out = _drive(planner, prior * 1.05, True, -0.5, -0.3, offset)
    for t, x in out:
        q, qd, _ = nominal.state(round(t, 6))
        np.testing.assert_allclose(x, np.r_[q, qd], atol=1e-9)
    assert planner.plans(sim.get_context()) == ()


def test_re_plan_is_used_from_t_plus_budget_and_switches_continuously(plan):
    nominal = nominal_path(plan.p2, plan.p3, plan.p4)
    offset, budget = -1.0, 0.05
    planner = OnlineCatchPlanner(CatchSettings(), nominal, plan.p3, clock_offset=offset, budget=budget)
    est = release_in_convention((plan.path.u_r, plan.path.w_r), plan.path.velocity(plan.path.t_r), plan.path.t_r,
                                TABLE_I["t_r"])
    est[2] *= 0.997   # a slightly slower throw than planned for
    sim, out = _drive(planner, est, True, -0.45, -0.2, offset)
    plans = planner.plans(sim.get_context())
    assert plans and plans[0]["success"], plans
    first = plans[0]
    assert first["switch_time"] >= first["time"] + max(budget, first["solve_time"]) - 1e-9
    ts = np.array([t for t, _ in out])
    X = np.array([x for _, x in out])
    # before the switch: the nominal plan; after it: a different motion
    before = ts < first["switch_time"] - 1e-9
    for t, x in zip(ts[before], X[before]):
        q, qd, _ = nominal.state(round(t, 6))
        np.testing.assert_allclose(x, np.r_[q, qd], atol=1e-9)
    after = ts > first["switch_time"] + 0.05
    assert np.max(np.abs(X[after, :2] - np.array([nominal.state(round(t, 6))[0] for t in ts[after]]))) > 1e-4
    # continuous across the switch: per 1 ms the desired position moves by about qdot * 1 ms
    dq = np.abs(np.diff(X[:, :2], axis=0))
    assert np.all(dq <= np.abs(X[1:, 2:4]) * 1e-3 + 2e-4)
    # the estimate did not change again: exactly one plan
    assert len(plans) == 1


def test_no_re_plan_once_the_switch_could_not_come_before_p3(plan):
    nominal = nominal_path(plan.p2, plan.p3, plan.p4)
    planner = OnlineCatchPlanner(CatchSettings(), nominal, plan.p3, clock_offset=-1.0, budget=0.05)
    est = release_in_convention((plan.path.u_r, plan.path.w_r), plan.path.velocity(plan.path.t_r), plan.path.t_r,
                                TABLE_I["t_r"]) * 1.01
    sim, _ = _drive(planner, est, True, -0.04, 0.02, -1.0)
    assert planner.plans(sim.get_context()) == ()


def test_bad_planner_and_spread_arguments(plan):
    nominal = nominal_path(plan.p2, plan.p3, plan.p4)
    with pytest.raises(ValueError, match="settings"):
        OnlineCatchPlanner(dict(), nominal, plan.p3)
    with pytest.raises(ValueError, match="budget"):
        OnlineCatchPlanner(CatchSettings(), nominal, plan.p3, budget=-1.0)
    for kw, name in ((dict(speed=-0.1), "speed"), (dict(angle_deg=90.0), "angle_deg"), (dict(position=-1.0), "position")):
        with pytest.raises(ValueError, match=f"ThrowSpread.{name}"):
            ThrowSpread(**kw)
    with pytest.raises(ValueError, match="seed"):
        run_online_catch(seed=-1)


def test_draws_are_seeded_and_within_the_spread():
    s = ThrowSpread()
    draws = [s.draw(k) for k in range(200)]
    assert draws[3] == s.draw(3) and draws[3] != draws[4]
    assert max(abs(d["d_speed"]) for d in draws) <= s.speed
    assert max(abs(d["d_angle"]) for d in draws) <= np.radians(s.angle_deg)
    assert max(max(abs(d["d_u"]), abs(d["d_w"])) for d in draws) <= s.position
    assert ThrowSpread.paper() == ThrowSpread(speed=0.01, angle_deg=0.5, position=0.0)


def _closed_form_release_covariance(est, capture_times, sigma):
    """sigma^2 S^-1 per axis (S = sum [1, tau; tau, tau^2] over the images' capture times) mapped to
    the release by a central-difference Jacobian of release_from_theta: the covariance of the least
    squares fit computed without the estimator."""
    t_ref = est[4]
    tau = np.asarray(capture_times) - t_ref
    S = np.array([[tau.size, tau.sum()], [tau.sum(), (tau * tau).sum()]])
    cov_theta = np.zeros((4, 4))
    cov_theta[:2, :2] = cov_theta[2:, 2:] = sigma ** 2 * np.linalg.inv(S)
    theta = np.array([est[0], est[2] * np.cos(est[3]), est[1], est[2] * np.sin(est[3])])
    J = np.zeros((5, 4))
    for k in range(4):
        h = np.zeros(4)
        h[k] = 1e-6
        J[:, k] = (release_from_theta(theta + h, t_ref) - release_from_theta(theta - h, t_ref)) / 2e-6
    return J @ cov_theta @ J.T


@pytest.mark.slow
def test_human_throw_missed_offline_caught_online():
    """A human-like throw (seed 1: 1.7 % slower, 0.7 deg steeper, 14 mm low) misses the offline plan
    (a lost ball: the throw is feasible, the re-planning catches it); with the camera and in-flight
    re-planning the ball is caught. Every plan is used from its estimate time plus max(budget, its
    modelled solve time) on the 1 ms grid; the final estimate is near the true release and its
    covariance is the least-squares closed form over the images taken in flight; the catcher's PD
    torques stay within Table I's limits."""
    camera = CameraParams()
    off = run_online_catch(throw=ThrowSpread(), replan=False, seed=1)
    on = run_online_catch(throw=ThrowSpread(), replan=True, seed=1)
    assert not off.success and on.success
    assert off.failure == BALL_LOST and "solved" in off.reason and on.failure is None and on.reason is None
    assert [p for p in on.plans if p["success"]]
    model = SolveTimeModel()
    for p in on.plans:
        assert p["solve_time"] == p["modelled_solve_time"] == model.seconds(p["gradient_evaluations"],
                                                                            p["value_evaluations"])
        assert p["switch_time"] == math.ceil((p["time"] + max(0.1, p["solve_time"])) / 1e-3 - 1e-9) * 1e-3
    t_last, est, cov = on.estimates[-1]
    err = est - on.true_release
    assert abs(err[2]) < 0.02 and abs(err[3]) < 0.01          # speed [m/s], angle [rad]
    # the covariance against its closed form: the images taken in [t_min, t_max] = [release + 11 ms, 0]
    plan = nominal_plan()
    t_min = TABLE_I["t_r"] + PERTURB_DELAY + 1e-3
    grid = plan.t_start + np.arange(0, 400) * camera.period
    inside = grid[(grid >= t_min + 1e-9) & (grid <= -1e-9)]
    edges = [grid[np.abs(grid - t_min) < 1e-9], grid[np.abs(grid) < 1e-9]]
    options = [np.concatenate([e0, inside, e1]) for e0 in (edges[0][:0], edges[0]) for e1 in (edges[1][:0], edges[1])]
    assert min(np.max(np.abs(cov - _closed_form_release_covariance(est, times, camera.sigma))) for times in options) \
        <= 1e-8 * np.max(np.abs(cov))
    assert np.max(np.abs(cov)) > 0
    # the estimate's error is consistent with it (Mahalanobis distance below the chi^2(4) 99.9 % point)
    d2 = err[:4] @ np.linalg.solve(cov[:4, :4], err[:4])
    assert d2 < 18.47
    assert np.all(on.peak_torque <= np.array(TABLE_I["tau_max"]))
    assert on.ball_position.shape == (on.t.size, 2) and on.box_position.shape == (on.t.size, 2)


def _trial_record(r):
    """Everything an online trial computes, without the wall-clock metadata."""
    plans = [{k: v for k, v in p.items() if not k.startswith("measured_")} for p in r.plans]
    return dict(success=r.success, failure=r.failure, reason=r.reason, plans=plans, t=r.t.tobytes(),
                ball=r.ball_position.tobytes(), box=r.box_position.tobytes(), torque=r.peak_torque.tobytes(),
                estimates=[(t, e.tobytes(), c.tobytes()) for t, e, c in r.estimates])


@pytest.mark.slow
def test_modelled_latency_gives_the_same_trial_under_load():
    """The same online trial alone and beside two CPU-bound processes (one per core): with the
    modelled latency the logs, plans and outcome are bit-identical (the measured solve times, kept
    as metadata, differ). With latency="measured" the switch times follow the wall clock."""
    import subprocess
    import sys

    kw = dict(throw=ThrowSpread(), seed=1)
    alone = run_online_catch(**kw)
    spin = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(2)]
    try:
        loaded = run_online_catch(**kw)
    finally:
        for p in spin:
            p.kill()
            p.wait()
    assert alone.plans and _trial_record(alone) == _trial_record(loaded)
    assert [p["measured_solve_time"] for p in alone.plans] != [p["measured_solve_time"] for p in loaded.plans]


@pytest.mark.slow
def test_online_success_rates_equal_on_a_dask_cluster_and_serially():
    """The same seed gives the same trials on a LocalCluster of 2 worker processes as in this
    process (the modelled latency keeps the switch times independent of the machine)."""
    distributed = pytest.importorskip("dask.distributed")
    from diagrams.catching.monte_carlo import run_success_rates

    kw = dict(route="online", trials=2, seed=5, throw=ThrowSpread.paper(), batch_size=1)   # one batch per worker
    serial = run_success_rates(**kw)["online"]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
            distributed.Client(cl) as client:
        parallel = run_success_rates(**kw, executor=client.get_executor())["online"]
    assert [r["seed"] for r in parallel["results"]] == [r["seed"] for r in serial["results"]]
    assert [r["success"] for r in parallel["results"]] == [r["success"] for r in serial["results"]]
    assert [r["plans_ok"] for r in parallel["results"]] == [r["plans_ok"] for r in serial["results"]]
    assert [r["switch_times"] for r in parallel["results"]] == [r["switch_times"] for r in serial["results"]]
    assert [r["failure"] for r in parallel["results"]] == [r["failure"] for r in serial["results"]]
    np.testing.assert_array_equal([r["true_release"] for r in parallel["results"]],
                                  [r["true_release"] for r in serial["results"]])
    lo, hi = serial["ci95"]
    assert 0.0 <= lo <= serial["rate"] <= hi <= 1.0


def test_wilson_interval_closed_form():
    from diagrams.catching.monte_carlo import wilson_interval

    lo, hi = wilson_interval(50, 100)
    assert lo == pytest.approx(0.4038, abs=1e-4) and hi == pytest.approx(0.5962, abs=1e-4)
    lo, hi = wilson_interval(100, 100)
    assert hi == pytest.approx(1.0, abs=1e-12) and lo == pytest.approx(0.9630, abs=1e-4)


def test_a_failed_re_plan_is_recorded_and_the_previous_plan_kept(plan):
    nominal = nominal_path(plan.p2, plan.p3, plan.p4)
    planner = OnlineCatchPlanner(CatchSettings(), nominal, plan.p3, clock_offset=-1.0)
    est = release_in_convention((plan.path.u_r, plan.path.w_r), plan.path.velocity(plan.path.t_r), plan.path.t_r,
                                TABLE_I["t_r"])
    est[2] *= 1.08   # far faster than the robot can follow
    sim, out = _drive(planner, est, True, -0.45, -0.3, -1.0)
    plans = planner.plans(sim.get_context())
    assert len(plans) == 1 and not plans[0]["success"] and plans[0]["reason"]
    for t, x in out:
        q, qd, _ = nominal.state(round(t, 6))
        np.testing.assert_allclose(x, np.r_[q, qd], atol=1e-9)


def test_a_changed_plan_changes_no_other_run(plan):
    """nominal_plan hands out copies of its cached plan: a caller that writes into the plan's arrays
    and trajectories (or tries to reassign its fields: frozen) leaves the next run bit-identical to
    the run before (what a fresh process gives)."""
    import dataclasses

    before = _trial_record(run_online_catch(throw=ThrowSpread(), replan=False, seed=3))
    mine = nominal_plan()
    assert mine is not nominal_plan() and mine.p3.q is not nominal_plan().p3.q
    with pytest.raises(dataclasses.FrozenInstanceError):
        mine.t_start = 0.0
    mine.p3.q[:] = 0.0
    mine.p3.p[:] = 1.0
    mine.p2.q[:] *= 2.0
    mine.catcher_desired.shiftRight(0.05)
    mine.p2.state_trajectory.shiftRight(0.05)
    again = nominal_plan()
    assert np.array_equal(again.p3.q, plan.p3.q) and again.catcher_desired.start_time() == plan.catcher_desired.start_time()
    assert _trial_record(run_online_catch(throw=ThrowSpread(), replan=False, seed=3)) == before


@pytest.mark.slow
def test_an_infeasible_throw_is_named_so_even_when_a_re_plan_was_used():
    """A human-like throw (the table's seed 2597619198) that no plan within the limits catches:
    from the camera's noisy estimate (sigma 3 mm) one re-plan succeeds and is put into use, the
    ball is not caught, and the trial is an infeasible throw, not a lost ball (the throw decides
    first). Cross-check: P3 for the true release has no feasible solution."""
    r = run_online_catch(throw=ThrowSpread(), camera=CameraParams(sigma=0.003), replan=True, seed=2597619198)
    assert not r.success and any(p["success"] for p in r.plans)
    assert r.failure == INFEASIBLE_THROW and "a re-plan was in use" in r.reason
    assert throw_is_feasible(r.true_release, nominal_plan().p3)[0] is False


@pytest.mark.slow
def test_online_table_cells_are_the_runs_of_run_success_rates(tmp_path):
    """Each cell of the offline-vs-online table (its batches run round robin over the cells, in
    one journal) holds the trials run_success_rates gives for that spread and camera; the
    failures are counted by name in the markdown."""
    from diagrams.catching.monte_carlo import online_success_table, run_success_rates
    from systems.common.failures import CATCHING

    spread = ThrowSpread.paper()
    table = online_success_table(trials=1, sigmas=(0.003,), spreads=(("U1", spread),), seed=7, batch_size=1,
                                 journal=tmp_path / "j.jsonl")
    (row,) = table["rows"]
    for key, replan in (("offline", False), ("online", True)):
        direct = run_success_rates(route="online", replan=replan, throw=spread, camera=CameraParams(sigma=0.003),
                                   trials=1, seed=7)[key]
        for a, b in zip(row[key]["results"], direct["results"]):
            assert {k: v for k, v in a.items() if not k.startswith(("measured", "wall"))} == \
                {k: v for k, v in b.items() if not k.startswith(("measured", "wall"))} | {"true_release": a["true_release"]}
            assert np.array_equal(a["true_release"], b["true_release"])
        assert row[key]["failures"] == direct["failures"] and set(direct["failures"]) == {"ok", *CATCHING}
    assert len((tmp_path / "j.jsonl").read_text().splitlines()) == 1 + 2
    assert "lost, planner, infeasible" in table["markdown"]
    # the failure cells count the trials not caught, one number per name (no "ok" among them)
    cells = table["markdown"].splitlines()[2].strip("|").split("|")
    for key, text in (("offline", cells[4]), ("online", cells[5])):
        counts = [int(n) for n in text.split(",")]
        assert len(counts) == len(CATCHING) and sum(counts) == row[key]["trials"] - row[key]["successes"]
