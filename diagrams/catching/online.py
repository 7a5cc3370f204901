"""Catching what a camera sees: the throw-and-catch diagram with camera -> estimator -> in-flight
re-planning -> catcher (not in Schill and Buss, T-RO 2018, who plan offline for a calibrated,
repeatable throw).

Diagram (``diagrams.catching.throw_and_catch`` with the catcher's trajectory source replaced):

    plant body_poses -> BallCamera (rate, latency, noise, dropouts) -> measurement
      -> BallisticEstimator (least squares of the flight) -> release_estimate, valid
      -> OnlineCatchPlanner (P3 (42) warm-started, P2 rest and P4 in closed form) -> desired_state
      -> catcher joint PD (1 kHz) -> plant;     thrower: its P1 trajectory, as offline.

Choices (the issue leaves them open):
* The catcher starts P2 from the nominal plan before the throw, as offline: P2 must begin about
  half a second before P3, before any estimate of the flight exists; re-plans then replace the
  rest of P2 from the switch time on.
* The thrower is the robot of the offline diagram; the human-like spread of a throw
  (``ThrowSpread``) is applied to the ball 10 ms after the release: its velocity is turned by
  d_angle and scaled by (1 + d_speed), its position shifted by (d_u, d_w). The estimator uses the
  images taken from 1 ms after that instant until the P3 start t = 0 (a camera tracker would detect
  the release and the catch; the robot's release time and the plan stand in for it).
* ``replan=False`` is the paper's route: the offline plan for the calibrated throw, never changed.
"""
from __future__ import annotations

import copy
import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import LogVectorOutput

from diagrams.catching.throw_and_catch import (
    LOW_EDGE,
    BallContact,
    ThrowCatchPlan,
    _build,
    _Handles,
    ball_in_catcher_box,
    plan_throw_and_catch,
)
from systems.catching.camera import BallCamera, CameraParams
from systems.catching.estimator import BallisticEstimator, release_from_theta, update_offset
from systems.catching.online_planner import LATENCIES, OnlineCatchPlanner, nominal_path
from systems.catching.phases import REST_POSITION
from systems.catching.planner import PlanResult, plan_following_motion
from systems.catching.robot import TABLE_I, CatchingRobot
from systems.catching.settings import CatchSettings
from systems.common.failures import BALL_LOST, INFEASIBLE_THROW, PLANNER_FAILED
from systems.common.validation import check_fields, require_int, require_range

_log = logging.getLogger(__name__)

#: The spread is applied this long after the release [s].
PERTURB_DELAY = 0.01


@dataclass(frozen=True)
class ThrowSpread:
    """Spread of a throw: each trial draws uniformly within the bounds below. The defaults are a
    human-like spread; ``ThrowSpread.paper()`` is U1 of the paper (+-1 %, +-0.5 deg).

    Attributes:
        speed: bound of the relative release-speed error [1], >= 0 (0.05: +-5 %).
        angle_deg: bound of the release-angle error [deg], >= 0.
        position: bound of the release-position error per axis (u, w) [m], >= 0.
    """

    speed: float = 0.05
    angle_deg: float = 3.0
    position: float = 0.02

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("ThrowSpread.speed", self.speed, 0.0, 1.0, hi_open=True)
        require_range("ThrowSpread.angle_deg", self.angle_deg, 0.0, 45.0)
        require_range("ThrowSpread.position", self.position, 0.0, None)

    @classmethod
    def paper(cls) -> ThrowSpread:
        """U1 of the paper: +-1 % speed, +-0.5 deg angle, no position error."""
        return cls(speed=0.01, angle_deg=0.5, position=0.0)

    def draw(self, seed: int) -> dict[str, float]:
        """One throw's deviation: ``d_speed`` (relative), ``d_angle`` [rad], ``d_u``, ``d_w`` [m]."""
        rng = np.random.default_rng([int(seed), 1])
        a, b, c, d = rng.uniform(-1.0, 1.0, 4)
        return dict(d_speed=float(a * self.speed), d_angle=float(np.radians(b * self.angle_deg)),
                    d_u=float(c * self.position), d_w=float(d * self.position))


@dataclass
class OnlineCatchResult:
    """Outcome of ``run_online_catch``.

    ``t`` (N,) catching time [s] (t = 0 at the start of P3); ``ball_position`` (N, 2) and
    ``box_position`` (N, 2) [m]: the ball centre and the catcher's box point (37) in the plane of
    flight (u, w); ``estimates``: list of (time [s], release estimate (5), covariance (5 x 5)) at
    each change of the estimate; ``plans``: the planner's log (``OnlineCatchPlanner.plans``:
    time made, the solve time used, its modelled and measured values, switch time, t_f, gamma,
    success, reason); ``true_release`` (5): the thrown ball's release in the estimator's
    convention [u_r, w_r, nu_r, alpha_r, t_r]; ``peak_torque`` (2,) [N m] of the catcher;
    ``success``: the ball rests in the box at the end; ``failure``: None on success, else a name
    of ``systems.common.failures`` (ball lost, planner failed, infeasible throw); ``reason``:
    the detail (None on success); ``latency``: the planner's latency mode. ``wall_time`` [s] (the simulation's
    duration on this machine) is metadata: nothing is decided from it.
    """

    success: bool
    failure: str | None
    t: np.ndarray
    ball_position: np.ndarray
    box_position: np.ndarray
    estimates: list[tuple[float, np.ndarray, np.ndarray]]
    plans: list[dict[str, Any]]
    true_release: np.ndarray
    peak_torque: np.ndarray
    replan: bool
    reason: str | None = None
    throw: dict[str, float] = field(default_factory=dict)
    latency: str = "modelled"
    wall_time: float = float("nan")


_PLAN_CACHE: dict[BallContact, ThrowCatchPlan] = {}
#: P4 of the nominal plan presses with at least this [m/s^2]; in flight P4 is checked against the
#: paper's 4 m/s^2 (``GAMMA_MIN_P14``): the margin lets corrected P4s stay feasible.
NOMINAL_P4_GAMMA_MIN = 6.0


def nominal_plan(contact: BallContact = BallContact()) -> ThrowCatchPlan:
    """The offline plan for the calibrated robot throw, with P4 pressing at
    ``NOMINAL_P4_GAMMA_MIN``. Planned once per contact and process (it costs about 2 s); every
    call returns its own deep copy, so a caller that changes the plan's arrays or trajectories
    changes no other run."""
    if contact not in _PLAN_CACHE:
        _PLAN_CACHE[contact] = plan_throw_and_catch(calibrate=True, contact=contact,
                                                    p4_gamma_min=NOMINAL_P4_GAMMA_MIN)
    return copy.deepcopy(_PLAN_CACHE[contact])


def throw_is_feasible(release: Sequence[float] | np.ndarray, nominal_p3: PlanResult) -> tuple[bool, str]:
    """Whether P3 (42) has a feasible plan for the release [u_r, w_r, nu_r, alpha_r, t_r] within
    Table I's limits and Table II's bounds, as the offline solver finds it (SNOPT, IPOPT as
    fallback, ``MAX_ITERATIONS`` each) from the nominal plan's solution and, failing that, from
    the default initial guess: ``(feasible, detail)`` (``systems.common.failures``,
    ``INFEASIBLE_THROW``)."""
    u_r, w_r, nu_r, alpha_r, t_r = (float(x) for x in release)
    base = CatchSettings()
    details = []
    for name, guess in (("nominal plan", tuple(np.concatenate([nominal_p3.p, [nominal_p3.t_f, nominal_p3.gamma]]))),
                        ("default guess", base.initial_guess)):
        try:
            res = plan_following_motion(base.with_(u_r=u_r, w_r=w_r, nu_r=nu_r, alpha_r=alpha_r, t_r=t_r,
                                                   initial_guess=guess))
        except ValueError as e:      # a release outside the planner's domain
            return False, f"P3 for the true release: {e}"
        if res.success:
            return True, f"P3 for the true release solved from the {name} ({res.solver})"
        details.append(f"from the {name}: {res.status}, violated {res.violated_constraints}")
    return False, "P3 for the true release has no feasible solution (" + "; ".join(details) + ")"


def release_in_convention(p: ArrayLike, v: ArrayLike, t_p: float, t_ref: float, g: float = TABLE_I["g"]) -> np.ndarray:
    """[u_r, w_r, nu_r, alpha_r, t_r = t_ref] of the ballistic flight through (p, v) at t_p ((u, w))."""
    dt = t_ref - t_p
    p, v = np.asarray(p, float), np.asarray(v, float)
    theta = np.array([p[0] + v[0] * dt, v[0], p[1] + v[1] * dt - 0.5 * g * dt * dt, v[1] - g * dt])
    return release_from_theta(theta, t_ref)


@dataclass
class OnlineTrial:
    """One online trial as built, before or while it runs (``build_online_trial``): the
    ``simulator`` (simulation time s = t - ``plan.t_start``), the diagram's ``handles`` (plant,
    ball, robots, loggers), its ``parts`` (camera, estimator, planner and their loggers), the
    nominal ``plan``, ``t_perturb`` (global time [s] at which the throw is set, 10 ms after the
    release) and the settings it was built with. ``true_release`` and ``throw`` are filled in
    when the throw is set (``spread_throw`` or ``set_throw``)."""

    simulator: Simulator
    handles: _Handles
    parts: dict[str, Any]
    plan: ThrowCatchPlan
    t_perturb: float
    camera: CameraParams
    replan: bool
    seed: int
    contact: BallContact
    latency: str
    true_release: np.ndarray | None = None
    throw: dict[str, float] = field(default_factory=dict)

    @property
    def duration(self) -> float:
        """Simulation time [s] from the trial's start to its end (``plan.t_end``)."""
        return self.plan.t_end - self.plan.t_start

    @property
    def throw_time(self) -> float:
        """Simulation time [s] at which the throw is set (``t_perturb`` - ``plan.t_start``)."""
        return self.t_perturb - self.plan.t_start


def build_online_trial(*, camera: CameraParams = CameraParams(), replan: bool = True, seed: int = 0,
                       contact: BallContact = BallContact(), wall_height: float = LOW_EDGE, budget: float = 0.1,
                       tolerance: float = 2e-3, latency: str = "modelled", min_measurements: int = 10,
                       log_period: float = 1e-3) -> OnlineTrial:
    """The diagram of one online trial (``run_online_catch``'s arguments, the module docstring),
    initialised at its start, the throw not yet set."""
    if not isinstance(camera, CameraParams):
        raise ValueError(f"camera must be a CameraParams, got {type(camera).__name__}")
    seed = require_int("seed", seed, 0)
    if latency not in LATENCIES:
        raise ValueError(f"latency = {latency!r} is not one of {LATENCIES}")
    plan = nominal_plan(contact)
    settings = CatchSettings()
    t_r = float(TABLE_I["t_r"])
    t_perturb = t_r + PERTURB_DELAY
    nominal = nominal_path(plan.p2, plan.p3, plan.p4)
    prior = release_in_convention((plan.path.u_r, plan.path.w_r), plan.path.velocity(plan.path.t_r),
                                  plan.path.t_r, t_r)
    parts: dict[str, Any] = {}

    def catcher_source(b: DiagramBuilder, plant: MultibodyPlant, ball: RigidBody) -> OutputPort:
        cam = b.AddNamedSystem("camera", BallCamera(camera, body_index=ball.index(), seed=seed,
                                                    clock_offset=plan.t_start))
        est = b.AddNamedSystem("estimator", BallisticEstimator(prior, sigma=camera.sigma, g=settings.g,
                                                               t_min=t_perturb + 1e-3, t_max=0.0,
                                                               period=camera.period,
                                                               offset=update_offset(camera.period, camera.latency),
                                                               min_measurements=min_measurements))
        planner = b.AddNamedSystem("online_planner", OnlineCatchPlanner(
            settings, nominal, plan.p3, replan=replan, clock_offset=plan.t_start, tolerance=tolerance,
            budget=budget, latency=latency))
        b.Connect(plant.get_body_poses_output_port(), cam.get_input_port())
        b.Connect(cam.get_output_port(), est.get_input_port())
        b.Connect(est.GetOutputPort("release_estimate"), planner.GetInputPort("release_estimate"))
        b.Connect(est.GetOutputPort("valid"), planner.GetInputPort("estimate_valid"))
        parts.update(camera=cam, estimator=est, planner=planner)
        parts["log_est"] = LogVectorOutput(est.GetOutputPort("release_estimate"), b, log_period)
        parts["log_cov"] = LogVectorOutput(est.GetOutputPort("release_covariance"), b, log_period)
        parts["log_valid"] = LogVectorOutput(est.GetOutputPort("valid"), b, log_period)
        return planner.get_output_port()

    sim, h = _build(plan.u_T, plan.thrower_desired, catcher_source, contact, wall_height, plan.t_start,
                    REST_POSITION, log_period=log_period)
    return OnlineTrial(simulator=sim, handles=h, parts=parts, plan=plan, t_perturb=t_perturb, camera=camera,
                       replan=bool(replan), seed=seed, contact=contact, latency=latency)


def _set_ball(trial: OnlineTrial, p_W: ArrayLike, v_W: ArrayLike) -> np.ndarray:
    """Set the ball's position ``p_W`` and velocity ``v_W`` (world, 3) at ``t_perturb`` in the
    plant's context (rotation and angular velocity kept); the true release (``set_throw``)."""
    if abs(trial.simulator.get_context().get_time() - trial.throw_time) > 1e-9:
        raise ValueError(f"the throw is set at t = {trial.throw_time:.4f} s of simulation time; the trial is at "
                         f"{trial.simulator.get_context().get_time():.4f} s")
    h = trial.handles
    ctx = h.plant.GetMyMutableContextFromRoot(trial.simulator.get_mutable_context())
    X = h.plant.EvalBodyPoseInWorld(ctx, h.ball)
    V = h.plant.EvalBodySpatialVelocityInWorld(ctx, h.ball)
    p_W, v_W = np.asarray(p_W, float), np.asarray(v_W, float)
    h.plant.SetFreeBodyPose(ctx, h.ball, type(X)(X.rotation(), p_W))
    h.plant.SetFreeBodySpatialVelocity(ctx, h.ball, SpatialVelocity(V.rotational(), v_W))
    trial.true_release = release_in_convention(p_W[[0, 2]], v_W[[0, 2]], trial.t_perturb, float(TABLE_I["t_r"]),
                                               CatchSettings().g)
    return trial.true_release


def set_throw(trial: OnlineTrial, speed: float, angle_deg: float) -> np.ndarray:
    """Throw the ball of ``trial`` with ``speed`` [m/s] at ``angle_deg`` [deg] above the
    horizontal towards the catcher (the plane of flight u, w), from where the thrower released
    it, at ``t_perturb`` (10 ms after the release; the simulator must be there): the ball's
    velocity in the plant's context (its state) is set, its position kept. Returns and keeps
    (``trial.true_release``) the release [u_r, w_r, nu_r, alpha_r, t_r] of that flight in the
    estimator's convention. ``ValueError`` for a speed outside (0, 20] m/s or an angle outside
    (-90, 90) deg."""
    speed, angle_deg = float(speed), float(angle_deg)
    require_range("speed", speed, 0.0, 20.0, lo_open=True)
    require_range("angle_deg", angle_deg, -90.0, 90.0, lo_open=True, hi_open=True)
    h = trial.handles
    ctx = h.plant.GetMyContextFromRoot(trial.simulator.get_context())
    p = h.plant.EvalBodyPoseInWorld(ctx, h.ball).translation()
    a = np.radians(angle_deg)
    v = np.array([speed * np.cos(a), 0.0, speed * np.sin(a)])
    trial.throw = dict(speed=speed, angle_deg=angle_deg)
    return _set_ball(trial, p, v)


def spread_throw(trial: OnlineTrial, d: Mapping[str, float]) -> np.ndarray:
    """Apply a throw's spread ``d`` (``ThrowSpread.draw``) to the ball of ``trial`` at
    ``t_perturb``: its velocity turned by ``d_angle`` and scaled by (1 + ``d_speed``), its
    position shifted by (``d_u``, ``d_w``); returns the true release (``set_throw``)."""
    h = trial.handles
    ctx = h.plant.GetMyContextFromRoot(trial.simulator.get_context())
    X = h.plant.EvalBodyPoseInWorld(ctx, h.ball)
    V = h.plant.EvalBodySpatialVelocityInWorld(ctx, h.ball)
    R = RotationMatrix.MakeYRotation(-d["d_angle"])     # turns x towards z by d_angle
    v_new = (1.0 + d["d_speed"]) * (R @ V.translational())
    p_new = X.translation() + np.array([d["d_u"], 0.0, d["d_w"]])
    trial.throw = dict(d)
    return _set_ball(trial, p_new, v_new)


def finish_online_trial(trial: OnlineTrial, wall_time: float = float("nan")) -> OnlineCatchResult:
    """The ``OnlineCatchResult`` of ``trial`` at its present time (its end, ``plan.t_end``, for
    ``run_online_catch``); ``wall_time`` [s] is metadata."""
    h, parts, plan, contact, replan = trial.handles, trial.parts, trial.plan, trial.contact, trial.replan
    root = trial.simulator.get_context()
    p_B, _, rests = ball_in_catcher_box(h, root, contact)
    logs = {k: lg.FindLog(root) for k, lg in h.loggers.items()}
    t = logs["ball"].sample_times() + plan.t_start
    ball = logs["ball"].data()
    q_c = logs["catcher"].data()[:2]
    box = CatchingRobot().contact_point(q_c).T
    plans = list(parts["planner"].plans(parts["planner"].GetMyContextFromRoot(root)))
    est_log, cov_log, valid_log = (parts[k].FindLog(root) for k in ("log_est", "log_cov", "log_valid"))
    estimates: list[tuple[float, np.ndarray, np.ndarray]] = []
    E, C, Vd = est_log.data(), cov_log.data(), valid_log.data()[0]
    for k in range(E.shape[1]):
        if Vd[k] > 0.5 and (not estimates or np.any(E[:, k] != estimates[-1][1])):
            estimates.append((float(est_log.sample_times()[k] + plan.t_start), E[:, k].copy(),
                              C[:, k].reshape(5, 5).copy()))
    true_release = trial.true_release
    if true_release is None:
        raise ValueError("finish_online_trial: the trial's throw was never set (spread_throw or set_throw)")
    failure, reason = None, None
    if not rests:
        # the throw decides first: a throw no plan can catch is "infeasible_throw" whether or not a
        # re-plan (made from a noisy estimate of it) was put into use
        feasible, detail = throw_is_feasible(true_release, plan.p3)
        used = any(p["success"] for p in plans)   # a successful re-plan switches before P3
        made = ("the offline plan missed the ball" if not replan else
                "a re-plan was in use and the ball is not at rest in the box at the end" if used else
                "no re-plan was made (no valid estimate)" if not plans else
                "every re-plan failed: " + "; ".join(sorted({p["reason"] for p in plans})))
        failure = INFEASIBLE_THROW if not feasible else BALL_LOST if (used or not replan) else PLANNER_FAILED
        reason = f"{made}; {detail}"
        _log.debug("online trial seed %d: %s (%s)", trial.seed, failure, reason)
    return OnlineCatchResult(success=bool(rests), failure=failure, t=t, ball_position=ball[[4, 6]].T, box_position=box,
                             estimates=estimates, plans=plans, true_release=true_release,
                             peak_torque=np.max(np.abs(logs["catcher_torque"].data()), axis=1), replan=bool(replan),
                             reason=reason, throw=trial.throw, latency=trial.latency, wall_time=wall_time)


def run_online_catch(*, throw: ThrowSpread = ThrowSpread(), camera: CameraParams = CameraParams(),
                     replan: bool = True, seed: int = 0, contact: BallContact = BallContact(),
                     wall_height: float = LOW_EDGE, budget: float = 0.1, tolerance: float = 2e-3,
                     latency: str = "modelled", min_measurements: int = 10,
                     log_period: float = 1e-3) -> OnlineCatchResult:
    """One throw with the spread drawn from ``seed``, seen by ``camera`` (noise seeded by ``seed``),
    caught with in-flight re-planning (``replan=True``) or on the offline plan. See the module
    docstring; ``budget``/``tolerance`` are the ``OnlineCatchPlanner``'s, ``min_measurements`` the
    estimator's (10 images: 50 ms of flight at 200 Hz before the first re-plan), ``latency``
    the planner's latency mode ("modelled", the default: a re-plan is used after its modelled
    solve time, the same on any machine under any load; "measured": after its wall-clock solve
    time, for hardware-in-the-loop studies; ``OnlineCatchPlanner``). A ball not caught is named
    (``failure``, ``systems.common.failures``): the true release is planned offline
    (``throw_is_feasible``); a throw no plan catches is an infeasible throw, else a lost ball (a
    plan was followed) or a planner failure (no re-plan was put into use). The steps are
    ``build_online_trial``, ``spread_throw`` at ``t_perturb`` and ``finish_online_trial``."""
    if not isinstance(throw, ThrowSpread):
        raise ValueError(f"throw must be a ThrowSpread, got {type(throw).__name__}")
    trial = build_online_trial(camera=camera, replan=replan, seed=seed, contact=contact, wall_height=wall_height,
                               budget=budget, tolerance=tolerance, latency=latency,
                               min_measurements=min_measurements, log_period=log_period)
    sim = trial.simulator
    wall = time.perf_counter()
    # the throw's spread, 10 ms after the release
    sim.AdvanceTo(trial.throw_time)
    spread_throw(trial, throw.draw(trial.seed))
    sim.AdvanceTo(trial.duration)
    wall = time.perf_counter() - wall
    return finish_online_trial(trial, wall)
