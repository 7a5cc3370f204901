"""2-DoF catching robot (37)-(39), (35) and the P3 planner (42) (Example 3, Tables I-II)."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from systems.catching.motion_generator import EndEffectorMotionGenerator
from systems.catching.planner import (
    PAPER_EXAMPLE_3,
    FollowingMotion,
    hermite,
    plan_following_motion,
    standard_kinematics_violations,
)
from systems.catching.robot import TABLE_I, CatchingRobot
from systems.catching.settings import TABLE_II_LOWER, TABLE_II_UPPER, CatchSettings
from systems.catching.zeno import kappa
from systems.common.simulation import make_simulator


@pytest.fixture(scope="module")
def robot():
    return CatchingRobot()


@pytest.fixture(scope="module")
def plan():
    return plan_following_motion()


def test_kinematics_round_trip_and_differential_ik(robot):
    rng = np.random.default_rng(0)
    for _ in range(5):
        q3 = rng.uniform(0, 0.015)
        q = np.array([rng.uniform(1.2, 2.0), rng.uniform(-1.2, -0.3)])
        np.testing.assert_allclose(robot.inverse_kinematics(robot.contact_point(q, q3), q3), q, atol=1e-12)
    # (38)-(39) against differences of the inverse kinematics along a smooth path
    traj = lambda t: (np.array([0.3 + 0.1 * np.sin(3 * t), 0.4 + 0.05 * np.cos(2 * t)]), 0.005 + 0.003 * np.sin(5 * t))  # noqa: E731
    t, h = 0.3, 1e-4
    p, q3 = traj(t)
    pd = np.array([0.3 * np.cos(3 * t), -0.1 * np.sin(2 * t)])
    pdd = np.array([-0.9 * np.sin(3 * t), -0.2 * np.cos(2 * t)])
    q3d, q3dd = 0.015 * np.cos(5 * t), -0.075 * np.sin(5 * t)
    qs = [robot.inverse_kinematics(*traj(t + k * h)) for k in (-1, 0, 1)]
    qd, qdd = robot.differential_ik(qs[1], q3, q3d, q3dd, pd, pdd)
    np.testing.assert_allclose(qd, (qs[2] - qs[0]) / (2 * h), rtol=1e-6)
    np.testing.assert_allclose(qdd, (qs[2] - 2 * qs[1] + qs[0]) / h**2, rtol=1e-4)


def test_inverse_dynamics_power_balance(robot):
    """tau . qdot = d/dt (kinetic + potential energy) along a trajectory; Drake's kinetic
    energy includes the reflected rotor inertia, as the mass matrix does."""
    plant, ctx = robot.plant, robot.context

    def state(t):
        return (np.array([1.5 + 0.4 * np.sin(4 * t), -0.8 + 0.3 * np.cos(3 * t)]),
                np.array([1.6 * np.cos(4 * t), -0.9 * np.sin(3 * t)]),
                np.array([-6.4 * np.sin(4 * t), -2.7 * np.cos(3 * t)]))

    def energy(t):
        q, qd, _ = state(t)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, qd)
        return plant.CalcKineticEnergy(ctx) + plant.CalcPotentialEnergy(ctx)

    t, h = 0.37, 1e-5
    q, qd, qdd = state(t)
    tau = robot.inverse_dynamics(q, qd, qdd)[:, 0]
    assert tau @ qd == pytest.approx((energy(t + h) - energy(t - h)) / (2 * h), rel=1e-6)
    assert robot.mass_matrix(q)[1, 1] > robot.reflected_inertia   # reflected inertia is in M


def test_regressor_inverse_dynamics_matches_the_plant(robot):
    """The vectorised route (base parameters identified from the plant) equals
    MultibodyPlant.CalcInverseDynamics at states it was not fitted on, including the reflected
    rotor inertia (a second plant with another gear ratio gives other parameters)."""
    rng = np.random.default_rng(11)
    q, qd, qdd = (rng.uniform(-6, 6, (2, 64)) for _ in range(3))
    np.testing.assert_allclose(robot.inverse_dynamics(q, qd, qdd), robot.inverse_dynamics_plant(q, qd, qdd),
                               atol=1e-11)
    other = CatchingRobot(gear_ratio=50.0)
    dtheta = other.base_parameters - robot.base_parameters
    # rotor inertia enters M11 (theta1) and M22 (theta5) only: 1e-5 (50^2 - 100^2)
    np.testing.assert_allclose(dtheta[[0, 4]], 1e-5 * (50.0**2 - 100.0**2), rtol=1e-9)
    np.testing.assert_allclose(np.delete(dtheta, [0, 4]), 0.0, atol=1e-12)


def test_transition_rows_and_scaling():
    """The two smooth transition rows are |qdot_i(t_f)| - qdot_min, and what the solver sees is
    each row divided by its limit (torques by tau_max of their joint, power by P_max)."""
    s = CatchSettings()
    m = FollowingMotion(s)
    z = np.array([0.01, 0.012, -0.5, 0.05, 0.12, 35.0])
    ev = m.evaluate(z)
    c = ev["constraints"]
    np.testing.assert_allclose(np.maximum(c["transition speed upper"], c["transition speed lower"]),
                               np.abs(ev["qdot"][:, -1]) - s.qdot_min, rtol=0, atol=1e-15)
    sc = m.scaled_constraints(c)
    N = m.N
    np.testing.assert_allclose(sc["torque upper"][:N] * s.tau_max[0], ev["tau"][0] - s.tau_max[0], rtol=1e-12)
    np.testing.assert_allclose(sc["torque upper"][N:] * s.tau_max[1], ev["tau"][1] - s.tau_max[1], rtol=1e-12)
    np.testing.assert_allclose(sc["power"] * s.P_max, c["power"], rtol=1e-12)
    np.testing.assert_array_equal(sc["virtual joint lower"], c["virtual joint lower"])
    np.testing.assert_allclose(m.constraint_vector(z, scaled=True), np.concatenate(list(sc.values())), rtol=0, atol=0)


def test_batched_constraints_equal_row_by_row_evaluation():
    """The finite-difference Jacobian evaluates 13 decision vectors as one batch: rows with
    different t_f, gamma and p must not mix (broadcasting), so a batch equals B single rows."""
    m = FollowingMotion(CatchSettings())
    rng = np.random.default_rng(2)
    lo, hi = np.asarray(TABLE_II_LOWER), np.asarray(TABLE_II_UPPER)
    Z = lo + rng.uniform(0, 1, (5, 6)) * (hi - lo)
    G = m.constraint_matrix(Z)
    for k in range(5):
        np.testing.assert_allclose(G[k], m.constraint_vector(Z[k]), rtol=0, atol=1e-12)


def test_planner_motion_generator_matches_the_drake_system():
    s = CatchSettings()
    m = FollowingMotion(s)
    t, xi, _, _ = m.end_effector(0.12, 35.0)
    b = DiagramBuilder()
    mg = b.AddSystem(EndEffectorMotionGenerator(m.path, x0=(s.x1_0, s.x2_0), r=s.r))
    src = b.AddSystem(ConstantVectorSource([35.0]))
    b.Connect(src.get_output_port(), mg.get_input_port(0))
    sim = make_simulator(b.Build(), accuracy=1e-12, integration_scheme="runge_kutta5")
    sim.AdvanceTo(0.12)
    np.testing.assert_allclose(xi[:, -1], sim.get_context().get_continuous_state_vector().CopyToVector(), atol=1e-9)


def test_hermite_spline_boundary_values():
    p = np.array([0.013, 0.003, -0.57, 0.055])
    q, qd, _ = hermite(np.array([0.0, 0.101]), 0.101, p)
    np.testing.assert_allclose([q[0], q[1], qd[0], qd[1]], p, atol=1e-12)


def test_example3_plan_is_feasible_and_reports_its_objective(plan):
    """Example 3: the program converges to a plan that satisfies (40)-(41) and Table II, and
    whose objective is kappa gamma_min t_f with kappa of (21). The paper reports 0.12 with
    gamma* = 39.5 and t_f = 0.101 s; with this project's (assumed) robot inertias the torque
    limits do not bind and the optimum is 0.148 (gamma* = 36.3, t_f = 0.136 s)."""
    assert plan.success and plan.violated_constraints == []
    s = plan.settings
    assert np.all(np.abs(plan.tau) <= np.array(TABLE_I["tau_max"])[:, None] + 1e-6)
    assert np.all(np.abs(plan.qdot) <= TABLE_I["qdot_max"] + 1e-6)
    assert np.all(np.abs(plan.qdot[:, -1]) <= TABLE_I["qdot_min"] + 1e-6)
    assert np.all((plan.q3 >= -1e-6) & (plan.q3 <= TABLE_I["q3_max"] + 1e-6))  # SNOPT feasibility tol
    z = np.concatenate([plan.p, [plan.t_f, plan.gamma]])
    assert np.all(z >= np.asarray(s.lower) - 1e-9) and np.all(z <= np.asarray(s.upper) + 1e-9)
    k = kappa(TABLE_I["rho"], plan.gamma - 10.0, plan.gamma + 10.0)
    assert plan.objective == pytest.approx(k * (plan.gamma - 10.0) * plan.t_f)
    assert plan.objective == pytest.approx(0.148, abs=0.005)
    # The paper's own solution is (almost) feasible in this model: only the transition speed
    # is exceeded, by < 0.01 rad/s; its objective is 0.12 in the same cost.
    ev = FollowingMotion(s).evaluate(list(PAPER_EXAMPLE_3["p"]) + [PAPER_EXAMPLE_3["t_f"], PAPER_EXAMPLE_3["gamma"]])
    excess = {kk: float(np.max(v)) for kk, v in ev["constraints"].items()}
    assert all(v <= 1e-9 for kk, v in excess.items() if not kk.startswith("transition speed"))
    assert max(excess["transition speed upper"], excess["transition speed lower"]) < 0.01
    assert kappa(0.35, 29.5, 49.5) * 29.5 * 0.101 == pytest.approx(0.12, abs=0.002)


def test_standard_kinematics_are_infeasible(plan):
    """Fig. 13: following with the standard 2-DoF kinematics (q3 = 0) violates the limits."""
    sk = standard_kinematics_violations(plan)
    assert max(sk["excess"].values()) > 0.1


def test_failed_plan_reports_status_and_violations():
    r = plan_following_motion(qdot_max=2.0)   # far too slow to follow the ball
    assert not r.success and r.violated_constraints
    assert any("speed" in v for v in r.violated_constraints)


def test_bad_settings():
    with pytest.raises(ValueError, match="unknown"):
        plan_following_motion(gravity=9.81)
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="max_iterations"):
            plan_following_motion(max_iterations=bad)
    for bad in (0.0, -1e-6, 1.0, float("nan")):
        with pytest.raises(ValueError, match="tolerance"):
            plan_following_motion(tolerance=bad)
    with pytest.raises(ValueError, match="lower"):
        plan_following_motion(lower=[0, 0, 0, 0, 0.3, 15], upper=[0.015, 0.015, 2, 2, 0.25, 45])


def test_catch_planner_system_replans_warm_started(plan):
    """The LeafSystem plans at initialisation, keeps the plan while the estimate is unchanged,
    and re-plans (warm-started) when the release estimate changes."""
    from systems.catching.planner import CatchPlanner
    from systems.common.simulation import make_simulator

    T = TABLE_I
    cp = CatchPlanner(period=0.01)
    ctx = cp.CreateDefaultContext()
    est = np.array([T["u_r"], T["w_r"], T["nu_r"], T["alpha_r"], T["t_r"]])
    cp.get_input_port(0).FixValue(ctx, est)
    sim = make_simulator(cp, context=ctx, max_step_size=0.01)
    sim.Initialize()
    sim.AdvanceTo(0.03)
    p1, n1 = cp.plan(sim.get_context())
    assert n1 == 1 and p1.success and p1.t_f == pytest.approx(plan.t_f, rel=1e-6)
    traj = cp.GetOutputPort("joint_trajectory").Eval(sim.get_context())
    np.testing.assert_allclose(traj.value(p1.t[10]).ravel(), p1.q[:, 10], atol=1e-12)
    info = cp.GetOutputPort("plan_info").Eval(sim.get_context())
    assert info[0] == 1.0 and info[1] == pytest.approx(p1.t_f)
    cp.get_input_port(0).FixValue(sim.get_mutable_context(), est + np.array([0, 0, 0.02, 0, 0]))
    sim.AdvanceTo(0.05)
    p2, n2 = cp.plan(sim.get_context())
    assert n2 == 2 and p2.success and not np.allclose(p2.q, p1.q)


def test_proximity_keeps_the_optimum_and_picks_the_nearest_spline(plan):
    """(42)'s cost depends on t_f and gamma only; the proximity term selects, among (nearly) equal
    optima, the spline nearest the initial guess: same objective, smaller distance to the guess."""
    guess = tuple(np.concatenate([plan.p, [plan.t_f, plan.gamma]]))
    s = CatchSettings().with_(nu_r=0.997 * TABLE_I["nu_r"], initial_guess=guess)
    free = plan_following_motion(s)
    near = plan_following_motion(s, proximity=1e-3)
    assert free.success and near.success
    assert near.objective == pytest.approx(free.objective, abs=2e-4)
    width = np.asarray(s.upper[:4]) - np.asarray(s.lower[:4])
    assert np.linalg.norm((near.p - plan.p) / width) <= np.linalg.norm((free.p - plan.p) / width) + 1e-9
    with pytest.raises(ValueError, match="proximity"):
        plan_following_motion(s, proximity=-1.0)
