"""Acceleration/deceleration phases (43): P1 throw, P2 catch acceleration, P4 deceleration."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource

from systems.catching.phases import (
    GAMMA_MIN_P14,
    REST_POSITION,
    ball_centre,
    ball_centre_inverse_kinematics,
    catch_acceleration,
    catch_deceleration,
    plan_phase,
    relative_normal_acceleration,
    release_state_in_thrower_frame,
    throw_acceleration,
    thrower_base,
)
from systems.catching.planner import plan_following_motion
from systems.catching.robot import TABLE_I, CatchingRobot


@pytest.fixture(scope="module")
def robot():
    return CatchingRobot()


@pytest.fixture(scope="module")
def p3():
    return plan_following_motion()


@pytest.fixture(scope="module")
def phases(robot, p3):
    return dict(P1=throw_acceleration(robot=robot), P2=catch_acceleration(p3, robot=robot),
                P4=catch_deceleration(p3, robot=robot))


def test_closed_form_forward_dynamics_matches_the_plant(robot):
    plant = robot.plant
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v, tau = rng.uniform(-3, 3, 2), rng.uniform(-5, 5, 2), rng.uniform(-40, 40, 2)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        plant.get_actuation_input_port().FixValue(ctx, tau)
        xdot = plant.EvalTimeDerivatives(ctx).CopyToVector()
        np.testing.assert_allclose(robot.forward_dynamics(q, v, tau), xdot[2:], atol=1e-10)


def test_relative_normal_acceleration_against_differentiated_kinematics(robot):
    """hddot = n . (g - a_P) with a_P from a second central difference of the ball-centre
    position p_P(q(t)) along a smooth joint trajectory."""
    q3, h = 0.01, 1e-4

    def q_of(t):
        return np.array([1.2 + 0.5 * np.sin(3 * t), -0.7 + 0.4 * np.cos(5 * t)])

    t = 0.3
    qd = np.array([1.5 * np.cos(3 * t), -2.0 * np.sin(5 * t)])
    qdd = np.array([-4.5 * np.sin(3 * t), -10.0 * np.cos(5 * t)])
    a_P = (ball_centre(robot, q_of(t + h), q3) - 2 * ball_centre(robot, q_of(t), q3) + ball_centre(robot, q_of(t - h), q3)) / h**2
    a12 = q_of(t).sum()
    n = np.array([-np.sin(a12), np.cos(a12)])
    expected = n @ (np.array([0.0, -TABLE_I["g"]]) - a_P)
    assert relative_normal_acceleration(robot, q_of(t), qd, qdd, q3=q3) == pytest.approx(expected, abs=1e-5)


def test_release_state_inverse_kinematics(robot):
    u_T = thrower_base(robot)
    p, v = release_state_in_thrower_frame(u_T)
    q, qd = ball_centre_inverse_kinematics(robot, p, v)
    np.testing.assert_allclose(ball_centre(robot, q), p, atol=1e-12)
    eps = 1e-7
    np.testing.assert_allclose((ball_centre(robot, q + eps * qd) - ball_centre(robot, q - eps * qd)) / (2 * eps), v,
                               rtol=1e-6)
    assert np.max(np.abs(qd)) <= TABLE_I["qdot_max"]
    assert np.linalg.norm(v) == pytest.approx(TABLE_I["nu_r"])


@pytest.mark.parametrize("name", ["P1", "P2", "P4"])
def test_phase_plans_are_dynamically_feasible(name, phases, robot):
    """The plan holds every constraint at its knots, meets its boundary states, and the plant,
    driven open loop by the planned torques, follows the planned states (collocation error)."""
    r = phases[name]
    assert r.success and r.violated_constraints == [], r.violated_constraints
    assert np.all(np.abs(r.tau) <= np.array(TABLE_I["tau_max"])[:, None] + 1e-6)
    assert np.all(np.abs(r.qdot) <= TABLE_I["qdot_max"] + 1e-6)
    assert np.all(r.tau * r.qdot <= TABLE_I["P_max"] + 1e-6)
    if name in ("P1", "P4"):
        assert np.all(r.normal_acceleration <= -GAMMA_MIN_P14 + 1e-6)
    b = DiagramBuilder()
    plant = b.AddSystem(robot.plant.Clone())
    src = b.AddSystem(TrajectorySource(r.input_trajectory))
    b.Connect(src.get_output_port(), plant.get_actuation_input_port())
    d = b.Build()
    sim = Simulator(d)
    ctx = sim.get_mutable_context()
    sim.get_mutable_integrator().set_target_accuracy(1e-9)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(ctx), np.r_[r.q[:, 0], r.qdot[:, 0]])
    sim.AdvanceTo(r.duration)
    x_end = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(ctx))
    np.testing.assert_allclose(x_end[:2], r.q[:, -1], atol=2e-4)      # open loop over 0.5-0.8 s
    np.testing.assert_allclose(x_end[2:], r.qdot[:, -1], atol=1e-3)


def test_phases_connect_to_the_p3_plan(phases, p3):
    np.testing.assert_allclose(phases["P2"].q[:, -1], p3.q[:, 0], atol=1e-6)
    np.testing.assert_allclose(phases["P2"].qdot[:, -1], p3.qdot[:, 0], atol=1e-6)
    np.testing.assert_allclose(phases["P4"].q[:, 0], p3.q[:, -1], atol=1e-6)
    np.testing.assert_allclose(phases["P4"].q[:, -1], REST_POSITION, atol=1e-6)
    np.testing.assert_allclose(phases["P4"].qdot[:, -1], 0.0, atol=1e-6)


def test_infeasible_phase_reports_status_and_constraints(robot):
    """Reaching the release state (up to 5.5 rad/s) in at most 20 ms needs far more than 54/38 Nm."""
    p, v = release_state_in_thrower_frame(thrower_base(robot))
    end = ball_centre_inverse_kinematics(robot, p, v)
    r = plan_phase("P1", (REST_POSITION, np.zeros(2)), end, duration=(0.01, 0.02), robot=robot)
    assert not r.success and "Found" not in r.status
    assert any(c.startswith("dynamics") for c in r.violated_constraints)


@pytest.mark.parametrize("kw", [dict(phase="P5"), dict(duration=(0.5, 0.2)), dict(N=3), dict(gamma_min=-1.0),
                                dict(end=(REST_POSITION, np.array([9.0, 0.0])))])
def test_bad_input(kw, robot):
    args = dict(phase="P4", start=(REST_POSITION, np.zeros(2)), end=(REST_POSITION, np.zeros(2)), robot=robot)
    args.update(kw)
    with pytest.raises(ValueError):
        plan_phase(args.pop("phase"), args.pop("start"), args.pop("end"), **args)
