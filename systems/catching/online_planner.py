"""In-flight re-planning of the catch (not in Schill and Buss, T-RO 2018, who plan offline).

``OnlineCatchPlanner`` drives the catcher's joint PD with a desired joint state. It starts on a
nominal plan (P2, P3, P4 computed before the throw for the expected flight) and, while the ball
flies, re-plans whenever the camera's release estimate has moved by more than ``tolerance``:

1. P3 (42) for the estimate, warm-started from the current P3 solution and kept near it
   (``plan_following_motion`` with ``proximity``);
2. the switch time t_s = t + max(planning budget, solve time), on the 1 ms output grid: the plan
   computed from the estimate at t is used from t_s, never earlier (no planning in zero time); the
   solve time is modelled by default (see "Latency");
3. the rest of P2 and the P4 in closed form (``systems.catching.joint_path.corrected_segment``):
   the active plan's P2 from t_s plus the quintic that moves its end onto the new P3 start
   (position and velocity), and the active P4 shifted to the new t_f plus the quintic that takes
   the new P3 end's offset back to zero; both checked against the limits of (43). The phase
   programs (DirectCollocation) take about a second, too long for the flight; a correction of a
   feasible motion stays feasible for the small changes a re-estimate brings, and where it does
   not, the check says so.

Re-plans are attempted only while the switch can still come before P3 (t + budget < 0), at most
every ``min_interval``, and with at most ``max_iterations`` per solver (a hopeless estimate fails
quickly). The switch is continuous in position, velocity and acceleration (the new P2 segment
equals the active plan at t_s). A plan whose P3 fails, whose switch would come at or after the
P3 start (t = 0), or whose P2/P4 segment violates a limit is refused and recorded; the previous
plan stays.

Latency. ``latency="modelled"`` (the default) gives a re-plan the solve time of
``SolveTimeModel``: a function of the solve's work alone, the constraint evaluations the solvers
asked for (``PlanResult.gradient_evaluations``, each a batch of 13 motions for the central
differences, and ``value_evaluations``), so the switch times, and with them the whole run, are
the same on any machine under any load. The default model, 5.0 ms per gradient evaluation and
5.3 ms per value-only evaluation (IPOPT's fallback solves; it absorbs IPOPT's own overhead), no
constant, is the least-squares fit to 51 re-plans of 10 online trials (human-like and U1 throws,
sigma = 3 mm), each solve repeated five times and timed by its thread's CPU time (the least of
the five: the machine was shared): R^2 0.955, median |residual| 14 % of the solve, largest 50 %.
A wall-clock fit on the same solves gave R^2 0.71 (its times spread 1.3x between repeats, CPU
times 1.2x); the evaluation count alone explains 0.76 (10.2 ms each). The warm solves that
succeed take 5-30 gradient evaluations: 25-150 ms, the 35-110 ms measured on a quiet machine
before; the hopeless ones (SNOPT and IPOPT both at the in-flight limit) about 1 s.
``latency="measured"`` uses the solve's wall-clock time instead:
for hardware-in-the-loop studies, where the computer's real speed is the point; its runs depend
on the machine and its load. Both times are logged with every plan (``plans``), with the CPU
time, as metadata.
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.estimator import RELEASE_SIZE
from systems.catching.joint_path import JointPath, Segment, corrected_segment, trajectory_segment
from systems.catching.phases import GAMMA_MIN_P14, PhaseResult
from systems.catching.planner import PlanResult, plan_following_motion
from systems.catching.robot import CatchingRobot
from systems.catching.settings import CatchSettings
from systems.common.validation import check_fields, require_finite, require_int, require_positive, require_range

_log = logging.getLogger(__name__)

#: The two latency modes of ``OnlineCatchPlanner`` (module docstring, "Latency").
LATENCIES = ("modelled", "measured")


@dataclass(frozen=True)
class SolveTimeModel:
    """Modelled duration [s] of one in-flight P3 solve from its work alone: ``overhead`` plus
    ``per_gradient`` per constraint evaluation with gradient (13 motions) plus ``per_value`` per
    evaluation without (``PlanResult.gradient_evaluations`` / ``value_evaluations``). The
    defaults are calibrated on this project's machine (module docstring, "Latency")."""

    overhead: float = 0.0
    per_gradient: float = 5.0e-3
    per_value: float = 5.3e-3

    def __post_init__(self):
        check_fields(self)
        for name in ("overhead", "per_gradient", "per_value"):
            require_range(f"SolveTimeModel.{name}", getattr(self, name), 0.0, None)

    def seconds(self, gradient_evaluations: int, value_evaluations: int) -> float:
        return self.overhead + self.per_gradient * gradient_evaluations + self.per_value * value_evaluations


def p3_segment(p3: PlanResult) -> Segment:
    """P3 as a segment on [0, t_f]: the cubic Hermite through the planned samples."""
    return trajectory_segment(PiecewisePolynomial.CubicHermite(p3.t, p3.q, p3.qdot), 0.0)


def nominal_path(p2: PhaseResult, p3: PlanResult, p4: PhaseResult) -> JointPath:
    """The offline plan as a ``JointPath``: P2 (its DirectCollocation trajectory) ending at t = 0,
    P3 on [0, t_f], P4 after it (``PhaseResult``s of ``systems.catching.phases``)."""
    def phase(res, t0):
        traj = res.state_trajectory   # cubic in [q; qdot]: resampled as a Hermite spline of q
        knots = np.linspace(traj.start_time(), traj.end_time(), 41)
        X = np.hstack([traj.value(t) for t in knots])
        return trajectory_segment(PiecewisePolynomial.CubicHermite(knots, X[:2], X[2:]), t0)

    return JointPath((phase(p2, -p2.duration), p3_segment(p3), phase(p4, p3.t_f)))


class OnlineCatchPlanner(LeafSystem):
    """The catcher's desired joint state from a nominal plan and in-flight re-plans (module docstring).

    .. pydrake_system::

        name: OnlineCatchPlanner
        input_ports:
        - release_estimate
        - estimate_valid
        output_ports:
        - desired_state

    Inputs: ``release_estimate`` (5) [u_r, w_r, nu_r, alpha_r, t_r] and ``estimate_valid`` (1)
    (``BallisticEstimator``). Output ``desired_state`` (4): [q; qdot] of the active plan at the
    last 1 ms update (held). Abstract state: the active plan, a pending plan with its switch time,
    the last planned estimate, the warm start (the current P3's z) and the log of plans
    (``plans(context)``). The plans are immutable objects, shared (not copied) between states.

    Args:
        settings: ``CatchSettings`` of P3 (its release is replaced by the estimate).
        nominal: the offline ``JointPath``; nominal_p3: its P3 ``PlanResult`` (warm start).
        replan: False follows the nominal plan throughout (the paper's route).
        clock_offset: catching time minus simulation time [s] (as ``BallCamera``).
        tolerance: max-norm change of the estimate that triggers a re-plan.
        budget: time a plan is assumed to take at least [s] (used from t + budget at the earliest).
        latency: "modelled" (default: the solve time of ``solve_time_model``) or "measured" (its
            wall-clock time); the module docstring, "Latency".
        solve_time_model: the ``SolveTimeModel`` of the modelled latency.
        period: output update period [s]; plan_period: period of the plan logic (switches and
            re-plan attempts) [s], 5 ms (a 200 Hz camera's pace); gamma_min: P4's pressing bound [m/s^2].
        min_interval: least time between re-plan attempts [s]; max_iterations: per solver in flight.
        proximity: weight of the spline's distance to the current plan in the P3 cost
            (``plan_following_motion``): picks, among the equivalent optima of (42), the one nearest
            the motion already under way, which also keeps SNOPT from wandering (warm solves
            35-110 ms instead of up to 0.8 s with IPOPT as the fallback, measured).
    """

    def __init__(self, settings: CatchSettings, nominal: JointPath, nominal_p3: PlanResult, *,
                 replan: bool = True, clock_offset: float = 0.0, tolerance: float = 2e-3, budget: float = 0.1,
                 period: float = 1e-3, plan_period: float = 5e-3, gamma_min: float = GAMMA_MIN_P14,
                 min_interval: float = 0.02,
                 max_iterations: int = 60, proximity: float = 1e-3, latency: str = "modelled",
                 solve_time_model: SolveTimeModel = SolveTimeModel(), robot: CatchingRobot | None = None):
        super().__init__()
        if not isinstance(settings, CatchSettings):
            raise ValueError(f"settings must be a CatchSettings, got {type(settings).__name__}")
        if not isinstance(nominal, JointPath):
            raise ValueError(f"nominal must be a JointPath, got {type(nominal).__name__}")
        self.settings, self.replan = settings, bool(replan)
        self.robot = robot or CatchingRobot(l1=settings.l1, l2=settings.l2)
        self.clock_offset = require_finite("clock_offset", clock_offset)
        self.tolerance = require_range("tolerance", tolerance, 0.0, None)
        self.budget = require_range("budget", budget, 0.0, None)
        self.period = require_positive("period", period)
        self.plan_period = require_positive("plan_period", plan_period)
        self.gamma_min = require_positive("gamma_min", gamma_min)
        self.min_interval = require_range("min_interval", min_interval, 0.0, None)
        self.max_iterations = require_int("max_iterations", max_iterations, 1)
        self.proximity = require_range("proximity", proximity, 0.0, None)
        if latency not in LATENCIES:
            raise ValueError(f"latency = {latency!r} is not one of {LATENCIES}")
        if not isinstance(solve_time_model, SolveTimeModel):
            raise ValueError(f"solve_time_model must be a SolveTimeModel, got {type(solve_time_model).__name__}")
        self.latency, self.solve_time_model = latency, solve_time_model
        if len(nominal.segments) < 3:
            raise ValueError("nominal must end with its P3 and P4 segments (see nominal_path)")
        self._est = self.DeclareVectorInputPort("release_estimate", RELEASE_SIZE)
        self._valid = self.DeclareVectorInputPort("estimate_valid", 1)
        self._plan_state = self.DeclareAbstractState(AbstractValue.Make(dict(
            active=nominal, pending=None, estimate=None, plans=(), last_attempt=-np.inf,
            guess=tuple(np.concatenate([nominal_p3.p, [nominal_p3.t_f, nominal_p3.gamma]])))))
        q0, qd0, _ = nominal.state(self.clock_offset)
        self._out = self.DeclareDiscreteState(np.concatenate([q0, qd0]))
        # the plan logic changes abstract state (copied by every unrestricted update) at the
        # camera's pace; the 1 ms output is a discrete update that only reads it
        self.DeclarePeriodicUnrestrictedUpdateEvent(self.plan_period, 0.0, self._update_plan)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update_output)
        self.DeclareStateOutputPort("desired_state", self._out)

    def plans(self, context: Context) -> tuple:
        """The plans made so far: dicts with ``time`` (estimate time t), ``solve_time`` [s] (the
        one used for the switch: modelled or measured, ``latency``), ``modelled_solve_time``,
        ``measured_solve_time`` (wall clock) and ``measured_cpu_time`` (this thread's CPU time)
        [s], ``gradient_evaluations``, ``value_evaluations``, ``switch_time``, ``t_f``, ``gamma``,
        ``success`` and ``reason``. The measured times are metadata: with the modelled latency
        nothing depends on them."""
        return context.get_abstract_state(int(self._plan_state)).get_value()["plans"]

    def active_path(self, context: Context) -> JointPath:
        return context.get_abstract_state(int(self._plan_state)).get_value()["active"]

    @staticmethod
    def _path_at(st: dict, t: float) -> JointPath:
        """The plan in force at t: the pending one from its switch time on."""
        if st["pending"] is not None and t >= st["pending"][0] - 1e-9:
            return st["pending"][1]
        return st["active"]

    def _update_output(self, context, discrete_state):
        t = context.get_time() + self.clock_offset
        q, qd, _ = self._path_at(context.get_abstract_state(int(self._plan_state)).get_value(), t).state(t)
        discrete_state.get_mutable_vector(int(self._out)).SetFromVector(np.concatenate([q, qd]))

    def _update_plan(self, context, state):
        t = context.get_time() + self.clock_offset
        old = context.get_abstract_state(int(self._plan_state)).get_value()
        st = dict(old)
        if st["pending"] is not None and t >= st["pending"][0] - 1e-9:
            st["active"], st["pending"] = st["pending"][1], None
        if (self.replan and st["pending"] is None and t + self.budget < 0.0
                and t - st["last_attempt"] >= self.min_interval - 1e-9 and self._valid.Eval(context)[0] > 0.5):
            est = np.asarray(self._est.Eval(context), float)
            if st["estimate"] is None or np.max(np.abs(est - st["estimate"])) > self.tolerance:
                st = self._replan(t, est, st)
        if any(st[k] is not old[k] for k in st):
            state.get_mutable_abstract_state(int(self._plan_state)).set_value(st)

    def _replan(self, t: float, est, st: dict) -> dict:
        """A new plan from the estimate at t (see the module docstring); the log records it."""
        guess = st["guess"]
        wall, cpu = time.perf_counter(), time.thread_time()
        try:
            settings = self.settings.with_(u_r=est[0], w_r=est[1], nu_r=est[2], alpha_r=est[3], t_r=est[4],
                                           initial_guess=guess, max_iterations=self.max_iterations)
            p3 = plan_following_motion(settings, proximity=self.proximity)
            error = None
        except ValueError as e:   # an estimate outside the planner's domain (e.g. t_r >= 0)
            p3, error = None, str(e)
        wall, cpu = time.perf_counter() - wall, time.thread_time() - cpu
        n_grad, n_value = (0, 0) if p3 is None else (p3.gradient_evaluations, p3.value_evaluations)
        modelled = self.solve_time_model.seconds(n_grad, n_value)
        solve = modelled if self.latency == "modelled" else wall
        t_s = t + max(self.budget, solve)
        t_s = math.ceil(t_s / self.period - 1e-9) * self.period
        entry = dict(time=float(t), solve_time=float(solve), modelled_solve_time=float(modelled),
                     measured_solve_time=float(wall), measured_cpu_time=float(cpu), gradient_evaluations=int(n_grad),
                     value_evaluations=int(n_value), switch_time=float(t_s), t_f=np.nan, gamma=np.nan,
                     success=False, reason="")
        st = dict(st, estimate=np.array(est), last_attempt=float(t))
        if p3 is None or not p3.success:
            entry["reason"] = f"P3: {error if p3 is None else p3.status}; violated: {[] if p3 is None else p3.violated_constraints}"
        elif t_s >= 0.0:
            entry.update(t_f=p3.t_f, gamma=p3.gamma, reason=f"too late: the switch at {t_s:.3f} s is not before P3 (t = 0)")
        else:
            entry.update(t_f=p3.t_f, gamma=p3.gamma)
            path = st["active"]
            old3, old4 = path.segments[-2], path.segments[-1]   # the active P3 and P4
            new3 = p3_segment(p3)
            # P2 rest: the active motion plus the quintic that moves its end (the old P3 start) to the
            # new P3 start in position and velocity; P4: the active P4 shifted to the new t_f plus the
            # quintic that takes the new P3 end's offset back to the active P4's rest
            a, b = new3.state(0.0), old3.state(old3.t0)
            p2, v2 = corrected_segment(self.robot, self.settings, path, t_s, 0.0,
                                       end_offset=(a[0] - b[0], a[1] - b[1], np.zeros(2)))
            a, b = new3.state(p3.t_f), old4.state(old4.t0)
            p4, v4 = corrected_segment(self.robot, self.settings, old4, p3.t_f, p3.t_f + (old4.t1 - old4.t0),
                                       start_offset=(a[0] - b[0], a[1] - b[1], np.zeros(2)),
                                       shift=p3.t_f - old4.t0, gamma_min=self.gamma_min, q3=float(p3.q3[-1]))
            if v2 or v4:
                entry["reason"] = "; ".join([f"P2 rest: {v2}"] * bool(v2) + [f"P4: {v4}"] * bool(v4))
            else:
                new = JointPath(path.until(t_s) + (p2, new3, p4))
                st.update(pending=(t_s, new), guess=tuple(np.concatenate([p3.p, [p3.t_f, p3.gamma]])))
                entry["success"] = True
        st["plans"] = st["plans"] + (entry,)
        _log.debug("re-plan at t = %.3f s: %s", t, "used from %.3f s" % t_s if entry["success"] else entry["reason"])
        return st
