"""Acceleration and deceleration phases P1, P2, P4 of Schill and Buss (T-RO 2018), Section V-D:
the optimal-control problem (43)

    minimise 1/2 int tau^T tau dt   s.t. (35),  h(q, qdot, tau) <= 0,  h^(1,4)(t, q, qdot, tau) <= 0,
                                         h_0(q, qdot, t_0, t_f) = 0                          (43)

solved with Drake's ``DirectCollocation`` (Hermite-Simpson) on the MultibodyPlant of the 2-DoF
robot (``systems.catching.robot``, reflected rotor inertias included), SNOPT (IPOPT fallback).

* (35) the plant dynamics (collocation constraints).
* h of (40), all phases, at every knot: |tau_i| <= tau_max_i, |qdot_i| <= qdot_max,
  tau_i qdot_i <= P_max (Table I).
* h^(1,4), P1 (throwing) and P4 (catching deceleration): negative relative normal acceleration
  of the ball resting on the box bottom, at every knot (``relative_normal_acceleration``):
  hddot = n . (g - a_P) <= -gamma_min, with n the box-bottom normal and a_P the acceleration of
  the box-fixed point at the ball centre. The paper gives no margin; we use gamma_min = 4 m/s^2,
  Example 1's lower P4 acceleration (a documented choice).
* h_0: the boundary states. P1 from the rest position to the release state of the ball (Table I
  release, thrower frame); P2 from rest to the P3 start state of a ``PlanResult``; P4 from the
  P3 end state to rest.

Free choices (the paper states none): the rest position ``REST_POSITION`` (link 1 at 60 deg, the
box bottom horizontal), the phase duration as a decision variable in ``duration`` (default
0.2-0.8 s; for P1 and P2 the effort falls with duration and the optimum lies on the upper
bound, for P4 inside it: 0.57 s), N = 21 knots, and the thrower's base (``thrower_base``): both robots on the w = 0
line, mirrored (the thrower's x axis points along -u); its u position minimises the largest
release joint speed of the Table I throw (the exact mirror about the apex needs 8.0 rad/s,
beyond qdot_max = 6.5 rad/s).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.planning import DirectCollocation
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.robot import TABLE_I, CatchingRobot
from systems.catching.settings import CatchSettings
from systems.common.solvers import solve_with_fallback
from systems.common.validation import require_positive

if TYPE_CHECKING:
    from systems.catching.planner import PlanResult

#: Rest position [rad] at the start of P1/P2 and the end of P4 (box bottom horizontal, open up).
REST_POSITION = np.array([np.pi / 3, -np.pi / 3])
#: Lower bound of the ball's normal pressing acceleration in P1 and P4 [m/s^2] (Example 1, P4).
GAMMA_MIN_P14 = 4.0
PHASES = ("P1", "P2", "P4")


@dataclass
class PhaseResult:
    """Outcome of ``plan_phase``: the knots ``t`` (N), ``q``, ``qdot``, ``qddot``, ``tau`` (2 x N),
    ``normal_acceleration`` hddot of the resting ball at the knots (N), ``cost`` 1/2 int tau^T tau,
    ``duration``, trajectories (``state_trajectory`` cubic in [q; qdot], ``input_trajectory``
    first-order hold of tau), solver ``status`` and ``violated_constraints`` (empty on success)."""

    phase: str
    success: bool
    status: str
    solver: str
    duration: float
    cost: float
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray
    normal_acceleration: np.ndarray
    state_trajectory: PiecewisePolynomial
    input_trajectory: PiecewisePolynomial
    violated_constraints: list = field(default_factory=list)


def relative_normal_acceleration(robot: CatchingRobot, q: np.ndarray, qdot: np.ndarray, qddot: np.ndarray, *,
                                 q3: float = 0.0, r: float = TABLE_I["r"], g: float = TABLE_I["g"]) -> np.ndarray:
    """hddot = n . (g - a_P) of a ball (radius r) resting on the box bottom at distance q3 beyond
    the link-2 tip, with n = e_perp(q1 + q2) the box-bottom normal and a_P the acceleration of the
    box-fixed point at the ball centre p_P = l1 e(q1) + (l2 + q3) e(q1 + q2) + r n:

        hddot = -g cos(q1 + q2) - l1 (q1ddot cos q2 + q1dot^2 sin q2) - (l2 + q3)(q1ddot + q2ddot)
                + r (q1dot + q2dot)^2.

    Negative: the free ball would accelerate into the box, i.e. the box presses it (h^(1,4) of
    (43)). Elementwise over trailing axes; floats, AutoDiffXd or symbolic expressions."""
    q, qd, qdd = np.asarray(q), np.asarray(qdot), np.asarray(qddot)
    L = robot.l2 + q3
    return (-g * np.cos(q[0] + q[1]) - robot.l1 * (qdd[0] * np.cos(q[1]) + qd[0] ** 2 * np.sin(q[1]))
            - L * (qdd[0] + qdd[1]) + r * (qd[0] + qd[1]) ** 2)


def ball_centre(robot: CatchingRobot, q: np.ndarray, q3: float = 0.0, r: float = TABLE_I["r"]) -> np.ndarray:
    """p_P of ``relative_normal_acceleration``: the ball centre for the ball resting on the box."""
    q = np.asarray(q, float)
    a12 = q[0] + q[1]
    return robot.contact_point(q, q3) + r * np.stack([-np.sin(a12), np.cos(a12)])


def ball_centre_inverse_kinematics(robot: CatchingRobot, p: ArrayLike, v: ArrayLike, *, q3: float = 0.0,
                                   r: float = TABLE_I["r"]) -> tuple[np.ndarray, np.ndarray]:
    """Joint state (q, qdot) that puts the resting ball's centre at p with velocity v (elbow-up
    branch): the centre is the tip of a 2R arm with second link sqrt((l2 + q3)^2 + r^2) turned by
    phi = atan2(r, l2 + q3), so q2 = q2' - phi."""
    L = robot.l2 + q3
    Lp, phi = np.hypot(L, r), np.arctan2(r, L)
    qp = robot.inverse_kinematics(np.asarray(p, float), Lp - robot.l2)
    qdot = np.linalg.solve(robot.jacobian(qp, Lp - robot.l2), np.asarray(v, float))
    return np.array([qp[0], qp[1] - phi]), qdot


def release_state_in_thrower_frame(u_T: float, *,
                                   settings: CatchSettings | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ball centre position and velocity at release (u_r, w_r, nu_r, alpha_r of ``settings``,
    default Table I) in the frame of a thrower whose base is at (u_T, 0) with its x axis along
    -u (mirrored mounting)."""
    s = settings or CatchSettings()
    p = np.array([u_T - s.u_r, s.w_r])
    v = s.nu_r * np.array([-np.cos(s.alpha_r), np.sin(s.alpha_r)])
    return p, v


def thrower_base(robot: CatchingRobot | None = None, *, settings: CatchSettings | None = None,
                 samples: int = 241) -> float:
    """u position of the thrower's base (on w = 0, mirrored) that minimises the largest release
    joint speed of the Table I throw, scanning u_r -+ 0.6 m (1 = elbow-up reach only)."""
    robot = robot or CatchingRobot()
    s = settings or CatchSettings()
    best, best_u = np.inf, None
    for u_T in np.linspace(s.u_r - 0.6, s.u_r + 0.6, int(samples)):
        p, v = release_state_in_thrower_frame(u_T, settings=s)
        try:
            _, qd = ball_centre_inverse_kinematics(robot, p, v, r=s.r)
        except (ValueError, np.linalg.LinAlgError):
            continue
        if np.max(np.abs(qd)) < best:
            best, best_u = float(np.max(np.abs(qd))), float(u_T)
    if best_u is None:
        raise ValueError("no thrower base position reaches the release point")
    return best_u


def plan_phase(phase: str, start: tuple, end: tuple, *, q3: float = 0.0, gamma_min: float = GAMMA_MIN_P14,
               duration: tuple[float, float] = (0.2, 0.8), N: int = 21, robot: CatchingRobot | None = None,
               settings: CatchSettings | None = None, solver: str = "snopt") -> PhaseResult:
    """Solve (43) for ``phase`` in PHASES between the joint states ``start`` = (q, qdot) and
    ``end`` = (q, qdot); P1 and P4 add the pressing constraint hddot <= -gamma_min for a ball
    q3 beyond the link-2 tip. ``duration`` = (min, max) [s] of the free phase duration."""
    if phase not in PHASES:
        raise ValueError(f"phase = {phase!r} is not one of {PHASES}")
    s = settings or CatchSettings()
    if not isinstance(s, CatchSettings):
        raise ValueError(f"settings must be a CatchSettings, got {type(s).__name__}")
    robot = robot or CatchingRobot(l1=s.l1, l2=s.l2)
    q0, v0 = (np.asarray(a, float).reshape(2) for a in start)
    qf, vf = (np.asarray(a, float).reshape(2) for a in end)
    T_lo, T_hi = (float(x) for x in duration)
    if not 0 < T_lo <= T_hi:
        raise ValueError(f"duration = {duration!r} must satisfy 0 < min <= max [s]")
    if int(N) < 5:
        raise ValueError(f"N = {N!r} must be >= 5")
    if phase in ("P1", "P4"):
        require_positive("gamma_min", gamma_min)
    vmax, tmax, pmax = float(s.qdot_max), np.asarray(s.tau_max, float), float(s.P_max)
    for name, v in (("start", v0), ("end", vf)):
        if np.any(np.abs(v) > vmax + 1e-6):
            raise ValueError(f"{name} joint speeds {v!r} exceed qdot_max = {vmax} rad/s")
    # boundary states on the speed limit within the P3 planner's feasibility tolerance (1e-6)
    # would make the boundary equality and the speed bound contradict each other
    v0, vf = np.clip(v0, -vmax, vmax), np.clip(vf, -vmax, vmax)

    plant = robot.plant
    ctx = plant.CreateDefaultContext()
    dircol = DirectCollocation(plant, ctx, num_time_samples=int(N), minimum_time_step=T_lo / (N - 1),
                               maximum_time_step=T_hi / (N - 1),
                               input_port_index=plant.get_actuation_input_port().get_index())
    prog = dircol.prog()
    dircol.AddEqualTimeIntervalsConstraints()
    x, u = dircol.state(), dircol.input()
    for i in (0, 1):
        dircol.AddConstraintToAllKnotPoints(u[i] <= tmax[i])
        dircol.AddConstraintToAllKnotPoints(-u[i] <= tmax[i])
        dircol.AddConstraintToAllKnotPoints(x[2 + i] <= vmax)
        dircol.AddConstraintToAllKnotPoints(-x[2 + i] <= vmax)
        dircol.AddConstraintToAllKnotPoints(u[i] * x[2 + i] <= pmax)
    if phase in ("P1", "P4"):
        with np.errstate(invalid="ignore"):   # numpy's FP flags on object arrays of Expressions
            qdd = robot.forward_dynamics(x[:2], x[2:], u)
            hdd = relative_normal_acceleration(robot, x[:2], x[2:], qdd, q3=q3, r=s.r, g=s.g)
        dircol.AddConstraintToAllKnotPoints(np.asarray(hdd).item() <= -float(gamma_min))
    prog.AddBoundingBoxConstraint(np.r_[q0, v0], np.r_[q0, v0], dircol.initial_state())
    prog.AddBoundingBoxConstraint(np.r_[qf, vf], np.r_[qf, vf], dircol.final_state())
    with np.errstate(invalid="ignore"):
        dircol.AddRunningCost(0.5 * u.dot(u))
    T0 = 0.5 * (T_lo + T_hi)
    guess = PiecewisePolynomial.CubicHermite([0.0, T0], np.c_[q0, qf], np.c_[v0, vf])
    knots = np.linspace(0.0, T0, int(N))
    xg = np.vstack([np.hstack([guess.value(t) for t in knots]),
                    np.hstack([guess.derivative(1).value(t) for t in knots])])
    dircol.SetInitialTrajectory(PiecewisePolynomial(), PiecewisePolynomial.FirstOrderHold(knots, xg))

    result, used = solve_with_fallback(prog, prefer=solver)
    t = dircol.GetSampleTimes(result)
    X, U = dircol.GetStateSamples(result), dircol.GetInputSamples(result)
    if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U)) and np.all(np.isfinite(t))):
        nan = np.full((2, int(N)), np.nan)
        return PhaseResult(phase=phase, success=False, status=str(result.get_solution_result()), solver=used,
                           duration=np.nan, cost=np.nan, t=t, q=nan, qdot=nan, qddot=nan, tau=nan,
                           normal_acceleration=np.full(int(N), np.nan), state_trajectory=None, input_trajectory=None,
                           violated_constraints=["solver returned non-finite values"])
    q, qd = X[:2], X[2:]
    qdd = robot.forward_dynamics(q, qd, U)
    hdd = relative_normal_acceleration(robot, q, qd, qdd, q3=q3, r=s.r, g=s.g)
    # independent re-evaluation of every constraint at the knots, and of the dynamics (35)
    # through the Hermite-Simpson defect with the closed-form forward dynamics
    excess = {
        "dynamics (collocation defect)": _collocation_defect(robot, t, X, U),
        "torque": np.max(np.abs(U) - tmax[:, None]),
        "speed": np.max(np.abs(qd) - vmax),
        "power": np.max(U * qd - pmax),
        "start state": np.max(np.abs(X[:, 0] - np.r_[q0, v0])),
        "end state": np.max(np.abs(X[:, -1] - np.r_[qf, vf])),
        "duration": max(T_lo - t[-1], t[-1] - T_hi),
    }
    if phase in ("P1", "P4"):
        excess["normal acceleration"] = np.max(hdd + gamma_min)
    violated = [f"{k}: max {v:.3g}" for k, v in excess.items() if v > 1e-5]
    cost = float(np.trapezoid(0.5 * np.sum(U**2, axis=0), t)) if hasattr(np, "trapezoid") else float(
        np.trapz(0.5 * np.sum(U**2, axis=0), t))  # type: ignore[attr-defined]  # numpy < 2 only
    return PhaseResult(phase=phase, success=bool(result.is_success()) and not violated,
                       status=str(result.get_solution_result()), solver=used, duration=float(t[-1]), cost=cost,
                       t=t, q=q, qdot=qd, qddot=qdd, tau=U, normal_acceleration=hdd,
                       state_trajectory=dircol.ReconstructStateTrajectory(result),
                       input_trajectory=dircol.ReconstructInputTrajectory(result), violated_constraints=violated)


def _collocation_defect(robot, t, X, U) -> float:
    """Largest Hermite-Simpson defect |x_{k+1} - x_k - h/6 (f_k + 4 f_c + f_{k+1})|."""
    def f(x, u):
        return np.vstack([x[2:], robot.forward_dynamics(x[:2], x[2:], u)])

    h = np.diff(t)
    F = f(X, U)
    xc = 0.5 * (X[:, :-1] + X[:, 1:]) + h / 8 * (F[:, :-1] - F[:, 1:])
    Fc = f(xc, 0.5 * (U[:, :-1] + U[:, 1:]))
    return float(np.max(np.abs(X[:, 1:] - X[:, :-1] - h / 6 * (F[:, :-1] + 4 * Fc + F[:, 1:]))))


def throw_acceleration(*, u_T: float | None = None, rest: ArrayLike = REST_POSITION, robot: CatchingRobot | None = None,
                       **kw: Any) -> PhaseResult:
    """P1: the thrower (base at (u_T, 0), mirrored; default ``thrower_base()``) accelerates from
    ``rest`` to the Table I release state, pressing the ball into its box throughout."""
    robot = robot or CatchingRobot()
    u_T = thrower_base(robot) if u_T is None else float(u_T)
    p, v = release_state_in_thrower_frame(u_T)
    q_r, qd_r = ball_centre_inverse_kinematics(robot, p, v)
    return plan_phase("P1", (rest, np.zeros(2)), (q_r, qd_r), robot=robot, **kw)


def catch_acceleration(plan: PlanResult, *, rest: ArrayLike = REST_POSITION, **kw: Any) -> PhaseResult:
    """P2: the catcher accelerates from ``rest`` to the start state of the P3 ``PlanResult``."""
    return plan_phase("P2", (rest, np.zeros(2)), (plan.q[:, 0], plan.qdot[:, 0]), **kw)


def catch_deceleration(plan: PlanResult, *, rest: ArrayLike = REST_POSITION, **kw: Any) -> PhaseResult:
    """P4: from the end state of the P3 ``PlanResult`` to ``rest``, keeping the ball (at q3(t_f)
    on the box bottom) pressed: hddot <= -gamma_min."""
    return plan_phase("P4", (plan.q[:, -1], plan.qdot[:, -1]), (rest, np.zeros(2)), q3=float(plan.q3[-1]), **kw)
