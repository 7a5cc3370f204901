"""The 7-DoF arm catch planner (``systems.catching.arm_planner``): the plan checked against the
plant independently of the program (relative normal acceleration by finite differences of the
plant's box frame, torques by the mass matrix and bias terms, limits densely), the box normal at
the catch, the Zeno bound, unreachable throws, warm re-plans, bad input, and the LeafSystem's
schedule with modelled latency."""
from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from diagrams.catching.arm3d import (
    NOMINAL_ARRIVAL,
    NOMINAL_FLIGHT_TIME,
    NOMINAL_PLAN_SIGMAS,
    NOMINAL_PLAN_START,
    NOMINAL_RELEASE_POSITION,
    READY_POSTURE,
    arm_planner_params,
)
from systems.catching import zeno
from systems.catching.arm_planner import (
    ArmCatchPlan,
    ArmCatchPlanner,
    ArmPlannerParams,
    arm_model,
    check_plan,
    least_capacity,
    p3_region,
    plan_arm_catch,
)
from systems.catching.ballistic3d import GRAVITY, Estimate3D, flight_state, pack_estimate
from systems.catching.catch_box import CatchBox3D
from systems.catching.online_planner import SolveTimeModel

#: The nominal human-like throw of the 3-D scene (``diagrams.catching.arm3d``: 4.61 m/s arriving
#: beside the arm), planned from the ready posture with the scene's settings (delta_gamma 5 m/s^2,
#: the planner's module docstring says why).
RELEASE = np.array(NOMINAL_RELEASE_POSITION)
FLIGHT = NOMINAL_FLIGHT_TIME
CATCH_POINT = np.array(NOMINAL_ARRIVAL)
REST = READY_POSTURE
PARAMS = arm_planner_params()
T0 = NOMINAL_PLAN_START
SIGMA_P, SIGMA_V = NOMINAL_PLAN_SIGMAS


def flight(catch=CATCH_POINT, release=RELEASE, T=FLIGHT) -> np.ndarray:
    v0 = (np.asarray(catch) - release - 0.5 * GRAVITY * T * T) / T
    return np.concatenate([release, v0])


def estimate(x=None, sigma_p=SIGMA_P, sigma_v=SIGMA_V) -> Estimate3D:
    return Estimate3D(0.0, flight() if x is None else x, np.diag([sigma_p ** 2] * 3 + [sigma_v ** 2] * 3), True)


@functools.cache
def cold_plan() -> ArmCatchPlan:
    return plan_arm_catch(estimate(), (T0, np.array(REST), np.zeros(7), np.zeros(7)), PARAMS)


def _dense(plan, phase, n=400):
    t0, t1 = plan.phase_times[phase]
    t = np.linspace(t0, t1, n)
    q = np.hstack([plan.trajectory.value(x) for x in t]).T
    return t, q


def test_cold_plan_succeeds_and_spans_the_phases():
    plan = cold_plan()
    assert plan.success, (plan.status, plan.violated_constraints)
    assert plan.failure is None
    assert plan.phase_times["P2"][0] == pytest.approx(T0)
    assert plan.phase_times["P2"][1] == pytest.approx(plan.t_catch)
    assert plan.phase_times["P3"][1] - plan.phase_times["P3"][0] == pytest.approx(plan.t_f)
    assert plan.trajectory.start_time() == pytest.approx(plan.t_start)
    assert plan.trajectory.end_time() == pytest.approx(plan.t_end)
    # the catch point is on the predicted path, h0 ahead of the ball at t_catch
    p, v = flight_state(flight(), 0.0, plan.t_catch).reshape(2, 3)
    assert np.linalg.norm(plan.p_catch - p) == pytest.approx(PARAMS.h0, rel=0.05)
    # starts from the given state, ends at rest
    q0, v0, _ = plan.state(T0)
    assert np.allclose(q0, REST, atol=1e-9) and np.allclose(v0, 0.0, atol=1e-9)
    assert np.allclose(plan.trajectory.EvalDerivative(plan.t_end, 1).ravel(), 0.0, atol=1e-6)


def test_relative_normal_acceleration_in_band_by_plant_kinematics():
    """gamma(t) = n . (a_P - g) along P3 from the plant's box frame at dense samples, a_P by
    central differences of P(t) (not the program's variables, not the plant's Jacobians)."""
    plan, model = cold_plan(), arm_model(PARAMS.box)
    t, q = _dense(plan, "P3", 300)
    h = 2e-4
    gam = []
    for ti in t[1:-1]:
        P = [model.pose(plan.trajectory.value(ti + d).ravel())[0] for d in (-h, 0.0, h)]
        n = model.pose(plan.trajectory.value(ti).ravel())[1]
        aP = (P[0] - 2 * P[1] + P[2]) / h ** 2
        gam.append(n @ (aP - GRAVITY))
    gam = np.array(gam)
    assert plan.gamma_min == pytest.approx(plan.gamma - PARAMS.delta_gamma)
    assert np.all(gam >= plan.gamma_min - 0.05) and np.all(gam <= plan.gamma_max + 0.05), (gam.min(), gam.max())
    # and the band is the one of a UZAS-stable bouncing ball (20)
    assert zeno.uzas_holds(PARAMS.box.rho, plan.gamma_min, plan.gamma_max)


def test_torques_are_inverse_dynamics_and_limits_hold_densely():
    plan, model = cold_plan(), arm_model(PARAMS.box)
    plant = model.plant
    ctx = plant.CreateDefaultContext()
    forces = MultibodyForces(plant)
    acc_lim = np.asarray(PARAMS.acceleration_limits)
    for phase in ("P2", "P3", "P4"):
        t, q = _dense(plan, phase, 300)
        for ti, qi in zip(t, q):
            v = plan.trajectory.EvalDerivative(ti, 1).ravel()
            a = plan.trajectory.EvalDerivative(ti, 2).ravel()
            plant.SetPositionsAndVelocities(ctx, np.concatenate([qi, v]))
            # (35) by M(q) a + C(q, v) v - tau_g(q), a second route to CalcInverseDynamics
            tau = plant.CalcMassMatrix(ctx) @ a + plant.CalcBiasTerm(ctx) - plant.CalcGravityGeneralizedForces(ctx)
            plant.CalcForceElementsContribution(ctx, forces)
            assert np.allclose(tau, plant.CalcInverseDynamics(ctx, a, forces), atol=1e-8)
            assert np.all(np.abs(tau) <= model.tau_max + 1e-6), (phase, ti, tau)
            assert np.all(np.abs(v) <= model.v_max + 1e-6), (phase, ti, v)
            assert np.all(np.abs(a) <= acc_lim + 1e-6), (phase, ti, a)
            assert np.all(qi <= model.q_upper + 1e-9) and np.all(qi >= model.q_lower - 1e-9)
    # the planner's own dense check agrees: nothing beyond a limit
    assert max(check_plan(plan, PARAMS).values()) <= 1e-6


def _box_speed_and_pressing(plan, model, t, h=2e-4):
    """|Pdot| and n . (a_P - g) of the box point at the times t by central differences of the
    plant's box frame (not the program's variables, not the plant's Jacobians)."""
    speed, press = [], []
    for ti in t:
        P = [model.pose(plan.trajectory.value(ti + d).ravel())[0] for d in (-h, 0.0, h)]
        n = model.pose(plan.trajectory.value(ti).ravel())[1]
        speed.append(np.linalg.norm(P[2] - P[0]) / (2 * h))
        press.append(n @ ((P[0] - 2 * P[1] + P[2]) / h ** 2 - GRAVITY))
    return np.array(speed), np.array(press)


def test_p4_brakes_the_run_back_at_once_with_the_ball_pressed():
    """P4 starts decelerating the box's run-back up the path at once: the box point's speed
    never exceeds its speed at the end of P3 by more than the ramp of the path acceleration
    from gamma_O - gamma (17) to the braking allows (|gamma_O - gamma| p4_ramp / 2, the area of
    the ramp's triangle), falls monotonically after the ramp and is zero at the end; the ball is
    pressed, n . (a_P - g) >= gamma_min_p4, throughout (h^(1,4) of (43))."""
    plan, model = cold_plan(), arm_model(PARAMS.box)
    t3, t4 = plan.phase_times["P4"]
    h = 2e-4
    t = np.linspace(t3 + h, t4 - h, 400)
    speed, press = _box_speed_and_pressing(plan, model, t, h)
    s0 = _box_speed_and_pressing(plan, model, [t3 - h], h)[0][0]
    n3 = model.pose(plan.trajectory.value(t3).ravel())[1]
    a0 = float(GRAVITY @ -n3) - plan.gamma          # nu_E' at the end of P3, (17) with e = -n
    assert a0 < 0.0 and s0 > 0.5                      # the box runs back up the path, speeding up
    assert speed.max() <= s0 + 0.5 * abs(a0) * PARAMS.p4_ramp + 0.02, (speed.max(), s0, a0)
    after = speed[t >= t3 + PARAMS.p4_ramp]
    assert np.all(np.diff(after) <= 2e-3), np.diff(after).max()
    assert speed[-1] < 0.01
    assert press.min() >= PARAMS.gamma_min_p4 - 0.05, press.min()


def test_approach_holds_then_meets_the_p3_start_state():
    """P2 (``approach_motion``): from rest the arm is held for d, then the shaped septic reaches
    the P3 start state (q, qdot, qddot) at T exactly; it never peaks above the plain quintic
    through the same end states for any held time of the grid (the bumps' zero amplitudes and
    d = 0 are on the grids); from a moving state d = 0 and the start state is met."""
    from systems.catching.arm_planner import _P2_DELAYS, _Start, approach_eval, approach_motion
    from systems.catching.joint_path import quintic_coefficients, quintic_eval
    model = arm_model(PARAMS.box)
    rng = np.random.default_rng(3)
    q0 = np.array(REST)
    a_lim = np.asarray(PARAMS.acceleration_limits)

    def peak(v_, a_):
        return max(np.max(np.abs(v_).T / model.v_max), np.max(np.abs(a_).T / a_lim))

    T = 0.38
    s = np.linspace(0.0, T, 801)
    for spread in (0.05, 0.6):
        q1 = q0 + rng.uniform(-spread, spread, 7)
        v1, a1 = rng.uniform(-1.5, 1.5, 7), rng.uniform(-10.0, 10.0, 7)
        d, c = approach_motion(_Start(0.0, q0, np.zeros(7), np.zeros(7)), q1, v1, a1, T, model.v_max, a_lim,
                               PARAMS.min_approach)
        assert 0.0 <= d <= T - PARAMS.min_approach + 1e-12
        q, v, a = approach_eval(q0, d, c, s)
        assert np.allclose(q[:, s < d], q0[:, None]) and np.all(v[:, s < d] == 0.0)
        qe, ve, ae = approach_eval(q0, d, c, np.array([T]))
        assert np.allclose(qe.ravel(), q1, atol=1e-9) and np.allclose(ve.ravel(), v1, atol=1e-8)
        assert np.allclose(ae.ravel(), a1, atol=1e-6)
        quintic = []
        for dd in np.linspace(0.0, T - PARAMS.min_approach, _P2_DELAYS):
            _, vq, aq = quintic_eval(quintic_coefficients(q0, 0 * q0, 0 * q0, q1, v1, a1, T - dd), np.maximum(s - dd, 0))
            vq[:, s < dd], aq[:, s < dd] = 0.0, 0.0
            quintic.append(peak(vq, aq))
        assert peak(v, a) <= min(quintic) * (1 + 0.02), (peak(v, a), min(quintic))
    moving = _Start(0.0, q0, 0.1 * np.ones(7), np.zeros(7))
    d, c = approach_motion(moving, q1, v1, a1, T, model.v_max, a_lim, PARAMS.min_approach)
    assert d == 0.0
    qs, vs, as_ = approach_eval(q0, d, c, np.array([0.0]))
    assert np.allclose(qs.ravel(), q0) and np.allclose(vs.ravel(), 0.1) and np.allclose(as_.ravel(), 0.0, atol=1e-9)


def test_shaped_approach_flattens_the_quintic_speed_bell():
    """The shaping bumps of ``approach_motion``: a rest-to-rest move of D in T with the
    acceleration not binding peaks at 1.875 D / T as the quintic (its closed form); the septic of
    least peak speed lies between the mean speed D / T (no motion does better) and 1.875 D / T,
    measurably below the quintic (1.39 D / T)."""
    from systems.catching.arm_planner import _Start, approach_eval, approach_motion
    q0, D, T = np.array(REST), 0.5, 1.0
    d, c = approach_motion(_Start(0.0, q0, np.zeros(7), np.zeros(7)), q0 + D, np.zeros(7), np.zeros(7), T,
                           np.full(7, 10.0), np.full(7, 1e6), T)
    assert d == 0.0
    _, v, _ = approach_eval(q0, d, c, np.linspace(0.0, T, 4001))
    ratio = np.max(np.abs(v), axis=1) / (D / T)
    assert np.all(ratio >= 1.0) and np.all(ratio <= 0.8 * 1.875), ratio


def test_box_normal_along_the_path_at_the_catch_and_zeno_bound():
    plan, model = cold_plan(), arm_model(PARAMS.box)
    P, n = model.pose(plan.trajectory.value(plan.t_catch).ravel())
    tau0 = plan.t_catch + PARAMS.h0 / np.linalg.norm(flight_state(flight(), 0.0, plan.t_catch)[3:])
    p_path, v_path = flight_state(flight(), 0.0, tau0).reshape(2, 3)
    e = v_path / np.linalg.norm(v_path)
    assert math.degrees(math.acos(min(1.0, float(-n @ e)))) <= PARAMS.normal_tolerance_deg
    assert np.linalg.norm(P - p_path) <= PARAMS.tracking_tolerance
    # (29): the ball is at rest in the box by the end of P3, checked by the closed-form most
    # unstable flow (an independent route to (27))
    assert plan.zeno_time_max <= plan.t_f * (1 + 1e-5)
    _, _, z = zeno.most_unstable_flow(plan.h0, plan.nu0, plan.t_f, PARAMS.box.rho, plan.gamma_min, plan.gamma_max)
    assert z <= plan.zeno_time_max + 1e-9
    # the first rebound stays below the walls (24)
    top = PARAMS.box.wall_height - PARAMS.box.ball_radius
    assert zeno.rebound_bound(0.0, -abs(plan.nu0), PARAMS.box.rho, plan.gamma_min, plan.gamma_max) < top


def test_warm_replan_is_cheaper_and_catches_at_the_same_point():
    cold = cold_plan()
    x = flight() + np.array([0.002, -0.001, 0.001, 0.005, 0.0, -0.005])
    t_s = 0.35
    q, v, a = cold.state(t_s)
    warm = plan_arm_catch(estimate(x), (t_s, q, v, a), PARAMS, warm=cold)
    assert warm.success, (warm.status, warm.violated_constraints)
    assert warm.t_catch == cold.t_catch
    # the catch point moves with the predicted ball (to 1 mm), nothing else
    shift = flight_state(x, 0.0, cold.t_catch)[:3] - flight_state(flight(), 0.0, cold.t_catch)[:3]
    assert np.linalg.norm(warm.p_catch - cold.p_catch - shift) < 1e-3
    assert abs(warm.gamma - cold.gamma) < 3.0 and abs(warm.t_f - cold.t_f) < 0.03
    # never more work than the cold plan (which, for the nominal throw, finds the region's first
    # point feasible: one evaluation, no repair)
    model = SolveTimeModel(per_gradient=1.0, per_value=0.2)
    assert warm.gradient_evaluations == 0
    assert (model.seconds(warm.gradient_evaluations, warm.value_evaluations)
            <= model.seconds(cold.gradient_evaluations, cold.value_evaluations))
    # the re-plan starts where the active plan is at the switch: continuous in q, v, a
    q1, v1, a1 = warm.state(t_s)
    assert np.allclose(q1, q, atol=1e-9) and np.allclose(v1, v, atol=1e-6)


def test_unreachable_throw_is_reported_before_the_ball_arrives():
    # a throw landing 2.5 m in front of the robot, never within reach
    x = flight(catch=np.array([2.5, -1.5, 0.9]), release=np.array([5.0, -1.5, 1.2]), T=0.7)
    plan = plan_arm_catch(estimate(x), (T0, np.array(REST), np.zeros(7), np.zeros(7)), PARAMS)
    assert not plan.success and plan.failure == "unreachable"
    assert plan.trajectory is None and plan.gradient_evaluations == 0


def test_bad_input():
    with pytest.raises(ValueError, match="ArmPlannerParams.delta_gamma"):
        ArmPlannerParams(delta_gamma=-1.0)
    with pytest.raises(ValueError, match="ArmPlannerParams.gamma_bounds"):
        ArmPlannerParams(gamma_bounds=(6.0, 45.0))      # (20) fails at the lower bound for delta_gamma 5
    with pytest.raises(ValueError, match="ArmPlannerParams.h0"):
        ArmPlannerParams(h0=0.05)
    with pytest.raises(ValueError, match="ArmPlannerParams.box"):
        ArmPlannerParams(box="box")
    with pytest.raises(ValueError, match="ArmPlannerParams.margin"):
        ArmPlannerParams(margin=0.7)
    with pytest.raises(ValueError, match="ArmPlannerParams.acceleration_limits"):
        ArmPlannerParams(acceleration_limits=(1.0, 2.0))
    with pytest.raises(ValueError, match="ArmPlannerParams.p4_braking"):
        ArmPlannerParams(p4_braking=(0.8, 1.5))
    with pytest.raises(ValueError, match="ArmPlannerParams.p4_steps"):
        ArmPlannerParams(p4_steps=3)
    with pytest.raises(ValueError, match="ArmPlannerParams.p4_ramp"):
        ArmPlannerParams(p4_ramp=0.0)
    with pytest.raises(ValueError, match="ArmPlannerParams.T4_bounds"):
        ArmPlannerParams(p4_settle=0.3)     # the braking needs more than the settle within T4's lower bound
    with pytest.raises(ValueError, match="latency"):
        ArmCatchPlanner(latency="fast")
    with pytest.raises(ValueError, match="replan_period"):
        ArmCatchPlanner(replan_period=0.0)
    bad = Estimate3D(0.0, np.full(6, np.nan), np.eye(6), True)
    with pytest.raises(ValueError, match="non-finite"):
        plan_arm_catch(bad, (0.0, np.zeros(7), np.zeros(7), np.zeros(7)))
    assert CatchBox3D().rho == ArmPlannerParams().box.rho


def _same(a, b) -> bool:
    """The same plan (the abstract output port hands out a copy)."""
    return (a.t_catch, a.gamma, a.t_f, a.nu0, a.T4, a.estimate_time) == (b.t_catch, b.gamma, b.t_f, b.nu0, b.T4,
                                                                         b.estimate_time)


def _run_system(est_vector, t_end, t0=0.0, **kw):
    builder = DiagramBuilder()
    planner = builder.AddSystem(ArmCatchPlanner(PARAMS, **kw))
    src = builder.AddSystem(ConstantVectorSource(est_vector))
    arm = builder.AddSystem(ConstantVectorSource(np.concatenate([REST, np.zeros(7)])))
    builder.Connect(src.get_output_port(), planner.GetInputPort("estimate"))
    builder.Connect(arm.get_output_port(), planner.GetInputPort("arm_state"))
    diagram = builder.Build()
    sim = Simulator(diagram)
    sim.get_mutable_context().SetTime(t0)
    sim.Initialize()
    sim.AdvanceTo(t0 + t_end)
    ctx = planner.GetMyContextFromRoot(sim.get_context())
    return planner, ctx


def test_system_ignores_invalid_nan_and_uncertain_estimates():
    for vec in (pack_estimate(0.0, flight(), estimate().covariance, False),
                pack_estimate(0.0, np.r_[flight()[:5], np.nan], estimate().covariance, True),
                pack_estimate(0.0, flight(), np.eye(6) * 0.05 ** 2, True)):     # 5 cm > max_position_sigma
        planner, ctx = _run_system(vec, 0.06)
        assert planner.plans(ctx) == ()
        assert planner.GetOutputPort("plan").Eval(ctx) is None
        assert np.allclose(planner.GetOutputPort("q_desired").Eval(ctx), REST)


def test_system_replans_on_schedule_with_modelled_latency():
    """On the nominal (offline) plan, warm re-plans every replan_period from an estimate of a
    slightly different throw; each used from its switch time t + warm_budget, its solve time
    modelled from its work; a late solve is refused."""
    model = SolveTimeModel(per_gradient=1e-4, per_value=1e-4)
    x = flight() + np.array([0.003, 0.0, -0.002, 0.0, 0.01, 0.0])
    vec = pack_estimate(0.0, x, estimate().covariance, True)
    t0 = 0.3      # in P2 of the nominal plan (the arm moving)
    planner, ctx = _run_system(vec, 0.11, t0, nominal=cold_plan(), replan_period=0.05, warm_budget=0.05,
                               solve_time_model=model)
    log = planner.plans(ctx)
    # attempts at t0 (switch t0 + 0.05), then at each tick once the pending plan is in force
    assert [e["time"] for e in log] == pytest.approx([t0, t0 + 0.05, t0 + 0.1])
    assert [e["switch_time"] for e in log] == pytest.approx([t0 + 0.05, t0 + 0.1, t0 + 0.15])
    for e in log:
        assert e["warm"] and e["accepted"], e["reason"]
        assert e["solve_time"] == pytest.approx(model.seconds(e["plan"].gradient_evaluations,
                                                              e["plan"].value_evaluations))
        assert e["plan"].t_catch == cold_plan().t_catch
    # the outputs follow the plan in force (the re-plan of 0.05, in force from 0.1)
    plan = planner.GetOutputPort("plan").Eval(ctx)
    assert _same(plan, log[1]["plan"])
    # the last 1 ms output update before the simulation's end time
    q, v, a = plan.state(t0 + 0.109)
    assert np.allclose(planner.GetOutputPort("q_desired").Eval(ctx), q, rtol=0, atol=1e-12)
    assert np.allclose(planner.GetOutputPort("v_desired").Eval(ctx), v, rtol=0, atol=1e-12)
    assert np.allclose(planner.GetOutputPort("a_desired").Eval(ctx), a, rtol=0, atol=1e-12)
    # the re-plan moved the catch point with the estimate
    shift = flight_state(x, 0.0, plan.t_catch)[:3] - flight_state(flight(), 0.0, plan.t_catch)[:3]
    assert np.linalg.norm(plan.p_catch - cold_plan().p_catch - shift) < 1e-3
    # a solve that outlasts its budget is refused (late): the nominal plan stays in force
    slow = SolveTimeModel(overhead=1.0)
    planner, ctx = _run_system(vec, 0.01, t0, nominal=cold_plan(), replan_period=0.05, solve_time_model=slow)
    (entry,) = planner.plans(ctx)
    assert not entry["accepted"] and entry["reason"].startswith("late")
    assert _same(planner.GetOutputPort("plan").Eval(ctx), cold_plan())
    # replan False: the nominal plan throughout, nothing attempted
    planner, ctx = _run_system(vec, 0.06, nominal=cold_plan(), replan=False)
    assert planner.plans(ctx) == () and _same(planner.GetOutputPort("plan").Eval(ctx), cold_plan())


def test_p3_region_rows_meet_the_closed_form_conditions_and_capacity_bounds_it():
    """Every row of the analytic P3 region meets (20), (24), (29) and the box speeds (17) at the
    worst corner, checked by the Zeno module's own functions; below ``least_capacity`` it is empty,
    above it not, and a slower box needs a wider band: Table I's delta_gamma = 10 needs more box
    speed than delta_gamma = 5 (the module docstring's feasibility region)."""
    nu_O, gamma_O, sig_s, sig_v = 4.6, 7.4, 0.003, 0.005
    rows = p3_region(nu_O, gamma_O, 1.9, PARAMS, sigma_s=sig_s, sigma_v=sig_v)
    assert rows.shape[0] > 0
    b, k = PARAMS.box, PARAMS.sigmas
    for gamma, t_f, nu0, _T4, _score in rows:
        gmin, gmax = gamma - PARAMS.delta_gamma, gamma + PARAMS.delta_gamma
        assert zeno.uzas_holds(b.rho, gmin, gmax)
        for dh in (-1, 0, 1):
            for dv in (-1, 0, 1):
                h, nu = max(PARAMS.h0 + dh * k * sig_s, 0.0), min(nu0 + dv * k * sig_v, 0.0)
                assert zeno.rebound_bound(h, nu, b.rho, gmin, gmax) <= b.wall_height - b.ball_radius + 1e-12
                assert zeno.zeno_time_max(h, nu, b.rho, gmin, gmax) <= t_f + 1e-12
        v0 = nu_O + nu0
        assert v0 <= 1.9 + 1e-12 and v0 - (gamma - gamma_O) * t_f >= -1.9 - 1e-12
    c5 = least_capacity(nu_O, gamma_O, PARAMS)
    assert p3_region(nu_O, gamma_O, 0.98 * c5, PARAMS).size == 0
    assert p3_region(nu_O, gamma_O, 1.02 * c5, PARAMS).size > 0
    c10 = least_capacity(nu_O, gamma_O, PARAMS.with_(delta_gamma=10.0, gamma_bounds=(13.0, 45.0)))
    assert c10 > c5 + 0.2
    # the throw that passes in front of the base heading at it (4.4 m/s, 46.5 deg down): the box
    # reaches at most 1.07 m/s along that path (200 IK seeds per point), below what P3 needs
    assert least_capacity(4.40, 7.12, PARAMS) > 1.07


def test_a_cold_plan_is_bounded_by_counts():
    """An infeasible but reachable throw (the nominal one 8 % faster from the same place, and the
    planner's band widened to Table I's): "planner" (or "unreachable") after at most
    catch_tries x cold_evaluations search evaluations and the repair's cold_iterations, never an
    unbounded search; the same counts on every call (no wall clock)."""
    x = flight()
    x[3:] *= 1.08
    params = PARAMS.with_(delta_gamma=10.0, gamma_bounds=(13.0, 45.0))
    plans = [plan_arm_catch(estimate(x), (T0, np.array(REST), np.zeros(7), np.zeros(7)), params) for _ in range(2)]
    for plan in plans:
        assert not plan.success and plan.failure in ("planner", "unreachable") and plan.trajectory is None
        # the search's evaluations, the repair's (SNOPT: a few values per major iteration) and
        # its gradients (one per major iteration at most, plus the line searches)
        assert plan.value_evaluations <= params.catch_tries * params.cold_evaluations + 5 * params.cold_iterations + 2
        assert plan.gradient_evaluations <= 3 * params.cold_iterations
    assert (plans[0].value_evaluations, plans[0].gradient_evaluations) == (plans[1].value_evaluations,
                                                                           plans[1].gradient_evaluations)


def test_a_too_fast_throw_is_unreachable_without_a_solve():
    """The nominal throw to the nominal arrival point in 0.45 s instead of 0.62 (flatter, 4.9-5.0
    m/s where the box could meet it): the path passes within reach (12 of 24 candidates have an
    inverse kinematics solution) but the box cannot run fast enough along it there (the P3 region
    is empty at every one), so the planner says "unreachable" at once, no program solved."""
    plan = plan_arm_catch(estimate(flight(T=0.45)), (T0, np.array(REST), np.zeros(7), np.zeros(7)), PARAMS)
    assert not plan.success and plan.failure == "unreachable"
    assert plan.gradient_evaluations == 0 and plan.value_evaluations == 0 and plan.trajectory is None


@pytest.mark.parametrize("q_catch", [np.zeros(7), np.array([0.0, 0.01, 0.0, 0.01, 0.0, 0.01, 0.0])])
def test_a_diverging_p3_motion_is_infeasible_not_a_crash(q_catch):
    """P3 from a stretched arm (the task Jacobian singular, or nearly: the integrated joint speeds
    grow to hundreds of rad/s): the motion is held at its last finite state and the row
    "P3 integration" marks it infeasible; the plant never sees a non-finite state (it aborts the
    process's simulation on one: a trial of the spread ran into this)."""
    from systems.catching.arm_planner import _Path, _Problem, _Start

    prob = _Problem(arm_model(PARAMS.box), PARAMS, _Path(flight(), 0.0),
                    _Start(T0, np.array(REST), np.zeros(7), np.zeros(7)), 0.63, q_catch, 1e-3, 1e-3)
    cons = prob.constraints(np.array([20.0, 0.2, -2.7, 0.5]))
    assert cons["P3 integration"][0] == 1.0
    assert all(np.all(np.isfinite(v)) for v in cons.values())
    # a regular catch posture integrates: the row is satisfied
    ok = _Problem(arm_model(PARAMS.box), PARAMS, _Path(flight(), 0.0),
                  _Start(T0, np.array(REST), np.zeros(7), np.zeros(7)), cold_plan().t_catch, cold_plan().q_catch,
                  1e-3, 1e-3)
    assert ok.constraints(np.array([cold_plan().gamma, cold_plan().t_f, cold_plan().nu0, cold_plan().T4]))[
        "P3 integration"][0] == -1.0


def test_vectorised_dynamics_equal_the_plants_calls():
    """``ArmModel.dynamics`` (one vectorised Newton-Euler pass over the samples, read from the
    plant) equals the plant's per-sample ``CalcInverseDynamics`` (35) and the box point's
    n . (a_P - g) by the plant's Jacobian and bias, to rounding, over the joint ranges at up to
    the speed and acceleration limits; a sample's result does not depend on the others."""
    model = arm_model(PARAMS.box)
    rng = np.random.default_rng(3)
    n = 60
    Q = rng.uniform(model.q_lower, model.q_upper, (n, 7))
    V = rng.uniform(-1.0, 1.0, (n, 7)) * model.v_max
    A = rng.uniform(-1.0, 1.0, (n, 7)) * np.asarray(PARAMS.acceleration_limits)
    tau, gamma = model.dynamics(Q, V, A)
    assert model.chain is not None and tau.shape == (n, 7) and gamma.shape == (n,)
    ref_tau = np.array([model.inverse_dynamics(*x) for x in zip(Q, V, A)])
    ref_gamma = np.array([model.normal_acceleration(*x) for x in zip(Q, V, A)])
    assert np.max(np.abs(tau - ref_tau)) <= 1e-10 * np.max(np.abs(ref_tau))
    assert np.max(np.abs(gamma - ref_gamma)) <= 1e-10 * np.max(np.abs(ref_gamma))
    one_tau, one_gamma = model.dynamics(Q[7], V[7], A[7])
    assert np.allclose(one_tau[0], tau[7], rtol=0, atol=1e-12) and abs(one_gamma[0] - gamma[7]) <= 1e-12
    # at rest the torques hold the arm against gravity and the box feels -g along its normal
    t0, g0 = model.dynamics(Q, np.zeros((n, 7)), np.zeros((n, 7)))
    n_world = np.array([model.pose(q)[1] for q in Q])
    assert np.allclose(g0, -(n_world @ GRAVITY), atol=1e-12)


def test_repair_budget_bounds_the_gradients_and_keeps_the_feasible_set():
    """The repair stops at ``repair_gradients`` gradient evaluations (a count, not the clock:
    the same plan on every call), and says so in the failed plan's status; the rows it hands
    to SNOPT (``_RepairRows``: the near-active rows one by one, the largest of the others)
    are within their limits exactly when every row of (42) is. The throw: seed 0 of the
    human-like spread, whose exact-throw cold plan goes to the repair and fails there (its P3
    joint accelerations with the walls and the Zeno bound, module docstring)."""
    from diagrams.catching.arm3d import ThrowSpread3D
    from systems.catching.arm_planner import _RepairRows

    p, v = ThrowSpread3D().release(0)
    est = Estimate3D(0.0, np.concatenate([p, v]), np.diag([SIGMA_P ** 2] * 3 + [SIGMA_V ** 2] * 3), True)
    params = PARAMS.with_(repair_gradients=3)
    start = (T0, np.array(REST), np.zeros(7), np.zeros(7))
    plans = [plan_arm_catch(est, start, params) for _ in range(2)]
    for plan in plans:
        assert not plan.success and plan.failure == "planner" and plan.trajectory is None
        assert plan.status == "repair: gradient budget of 3 reached" and plan.gradient_evaluations == 3
        assert plan.violated_constraints
    assert (plans[0].gradient_evaluations, plans[0].value_evaluations, plans[0].gamma) == (
        plans[1].gradient_evaluations, plans[1].value_evaluations, plans[1].gamma)
    rng = np.random.default_rng(5)
    cons0 = {"a": rng.uniform(-1.0, 0.2, 300), "b": rng.uniform(-1.0, -0.5, 40), "c": np.array([-0.1])}
    rows = _RepairRows(cons0)
    assert rows.size == np.sum(cons0["a"] > -0.25) + 1 + 1 + 1 and rows(cons0).size == rows.size
    for _ in range(200):
        cons = {k: v + rng.normal(0.0, 0.4, v.size) for k, v in cons0.items()}
        flat = np.concatenate(list(cons.values()))
        assert np.max(rows(cons)) == np.max(flat)


class _TwoRowProblem:
    """A stand-in for the program (42) in ``_repair``: two rows, gamma <= 40 and t_f >= 0.1."""

    def __init__(self, params):
        self.s = params

    def bounds(self):
        s = self.s
        return (np.array([s.gamma_bounds[0], s.t_f_bounds[0], -4.0, s.T4_bounds[0]]),
                np.array([s.gamma_bounds[1], s.t_f_bounds[1], 0.0, s.T4_bounds[1]]))

    def constraints(self, z):
        return {"rows": np.array([(z[0] - 40.0) / 10.0, (0.1 - z[1]) / 0.1])}

    def vector(self, z):
        return np.concatenate(list(self.constraints(z).values()))


@pytest.mark.parametrize("z0, feasible", [((20.0, 0.12, -1.0, 0.5), True), ((44.0, 0.06, -1.0, 0.5), False)])
def test_repair_at_its_gradient_budget_keeps_the_best_point_within_every_row(z0, feasible):
    """At the gradient budget the repair returns the best evaluated point within every row (as
    at SNOPT's iteration limit: "(feasible: kept)", solved), else the least violating one, not
    solved; never more gradient evaluations than the budget."""
    from systems.catching.arm_planner import _repair

    prob = _TwoRowProblem(PARAMS.with_(repair_gradients=1))
    counts = [0, 0]
    z, _, _, status, solved = _repair(prob=prob, z0=np.array(z0), iterations=10, counts=counts)
    assert counts[0] == 1 and status.startswith("repair: gradient budget of 1 reached")
    assert solved == feasible and status.endswith("(feasible: kept)") == feasible
    assert (np.max(prob.vector(z)) <= 0.0) == feasible
    # with the budget out of the way SNOPT solves the two rows (gamma to its cap, t_f to its bound)
    prob = _TwoRowProblem(PARAMS)
    z, _, _, status, solved = _repair(prob=prob, z0=np.array(z0), iterations=10, counts=[0, 0])
    assert solved and np.max(prob.vector(z)) <= 1e-6, status


def test_a_binding_torque_limit_is_named_and_never_returned_as_a_plan():
    """The datasheet's torques are far from binding on the nominal throw (its plan needs at most
    47 % of a limit), so the torque rows are tested on an arm whose joint 2 is rated at 90 % of
    the nominal plan's peak: the dense check of the nominal plan against that arm reports the
    excess (peak - limit, a tenth of the peak), and the planner, whose approach and P3 have no
    freedom to spread that load, returns no plan: failure ``planner`` with the torque row named."""
    from systems.catching.arm_planner import ArmModel

    plan, model = cold_plan(), arm_model(PARAMS.box)
    d1, d2 = plan.trajectory.MakeDerivative(1), plan.trajectory.MakeDerivative(2)
    t = np.linspace(plan.t_start, plan.t_end, 4000)
    tau, _ = model.dynamics(*(x.vector_values(t).T for x in (plan.trajectory, d1, d2)))
    peak = np.abs(tau).max(axis=0)
    assert np.all(peak <= 0.5 * model.tau_max)
    weak = ArmModel(PARAMS.box)
    weak.tau_max = model.tau_max.copy()
    weak.tau_max[1] = 0.9 * peak[1]
    excess = check_plan(plan, PARAMS, model=weak)
    assert excess["torque"] == pytest.approx(0.1 * peak[1], rel=0.02)
    assert check_plan(plan, PARAMS)["torque"] < 0
    weak_plan = plan_arm_catch(estimate(), (T0, np.array(REST), np.zeros(7), np.zeros(7)), PARAMS, model=weak)
    assert not weak_plan.success and weak_plan.failure == "planner", weak_plan
    assert any(c.startswith("torque") for c in weak_plan.violated_constraints), weak_plan.violated_constraints
