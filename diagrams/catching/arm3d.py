"""Catching in 3-D with the 7-DoF LWR: the scene, the throws and (once wired) the run.

Scene (``build_arm_scene``): the flexible-joint LWR of the dribbling diagram
(``ElasticJointArm(lwr_arm_params())``, ``urdf/lwr3_7dof.urdf``, eqs. (18)-(20) of Haddadin et
al., T-RO 2018) under joint impedance control (``systems.control.joint_impedance``) tracking
``q_desired`` / ``v_desired`` / ``a_desired``; the catching box (``CatchBox3D``) welded to its
hand; a ball in full 3-D (``ArmBoxBall3D``: free flight under gravity and a linear spring-dashpot
contact with the box's bottom and walls whose restitution is Table I's rho = 0.35 at every impact
speed, regularised Coulomb friction; the force acts back on the hand). Schill and Buss (T-RO
2018) catch with a planar 2-DoF robot; the phases and the box goal are theirs, the arm and the
3-D scene are ours.

Throws (``ThrowSpread3D``): a human-like thrower 2.1 m in front of the arm's base, 0.55 m to its
side, releases the ball at ``NOMINAL_RELEASE_POSITION`` = (2.0, 0.55, 1.6) m (about shoulder
height of a standing adult) so that it passes through ``NOMINAL_ARRIVAL`` = (0.1, 0.6, 1.35) m
beside the arm (0.6 m to the side of the base, 0.04 m above the shoulder joint J2) after
``NOMINAL_FLIGHT_TIME`` = 0.62 s: release speed 4.04 m/s, elevation 40.7 deg, azimuth 178.5 deg
(towards the arm); the ball arrives at 4.61 m/s, 48.3 deg below the horizontal. Table I's robot
throw is 4.5 m/s at 37 deg. Why beside the arm: the box must run along the ball's path at the
start of P3 (``systems.catching.arm_planner``, "What the LWR can catch": for a ball arriving at
4.4-4.9 m/s the box needs 1.6-1.8 m/s along the path at delta_gamma = 5 m/s^2). A throw that
passes in front of the base heading at it (the earlier nominal (2.5, 0.25, 1.6) -> (0.7, 0, 1.45)
m) moves radially, where only the elbow moves the box along the path: at most 1.07 m/s on its
reachable part (200 IK seeds per point), so no P3 exists; beside the arm the path is tangential
to the base and shoulder rotations and the box reaches 2.0-2.2 m/s. Each trial draws the release
speed (relative), azimuth, elevation and position (per axis) uniformly within +- the spread's
bounds around the nominal throw. ``READY_POSTURE`` (``systems.catching.arm_planner``) is where
the arm waits: the box at the nominal arrival point, open against the arriving ball. The flight
time is a choice within the 0.5-0.8 s of a human throw over this distance, not fitted to the
success rate: with the throw known exactly and planned from rest at 0.25 s, 15 of the spread's
first 30 throws have a plan at 0.62 s, 1 at 0.55 s and 9 at 0.70 s (the same arrival point, the
ready posture re-solved for the arrival direction; ``systems.catching.arm_planner``, "Where the
human-like spread fails").

Time: t = 0 at the release (the thrower is not simulated: the ball starts in flight).
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import VectorLogSink

from systems.catching.arm_planner import READY_POSTURE, ArmCatchPlan, ArmCatchPlanner, ArmPlannerParams, plan_arm_catch
from systems.catching.ballistic3d import GRAVITY, Estimate3D, flight_state, unpack_estimate
from systems.catching.catch_box import ArmBoxBall3D, BallBoxContact, CatchBox3D, add_catch_box
from systems.catching.estimator3d import BallisticEstimator3D
from systems.catching.stereo import StereoBallCamera, StereoParams
from systems.common.failures import ARM_CATCHING, BOUNCED_OUT, DROPPED, PLANNER, UNREACHABLE, check_failure
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.common.validation import check_fields, require_bool, require_int, require_range, require_vector
from systems.control.joint_impedance import JointImpedanceController, JointImpedanceParams
from systems.elastic.arm import ArmParams, ElasticJointArm, lwr_arm_params

#: Where the nominal throw leaves the thrower's hand [m] (world, z up; the arm's base at the origin).
NOMINAL_RELEASE_POSITION = (2.0, 0.55, 1.6)
#: Where the nominal throw passes through the arm's workspace [m].
NOMINAL_ARRIVAL = (0.1, 0.6, 1.35)
#: Time of flight from the release to ``NOMINAL_ARRIVAL`` [s].
NOMINAL_FLIGHT_TIME = 0.62
#: Log period of the scene's signals [s].
LOG_PERIOD = 1e-3


def nominal_release_velocity() -> NDArray[np.float64]:
    """The release velocity [m/s] that carries the ball from ``NOMINAL_RELEASE_POSITION`` to
    ``NOMINAL_ARRIVAL`` in ``NOMINAL_FLIGHT_TIME`` under gravity: (p_a - p_r) / T - g T / 2."""
    T = NOMINAL_FLIGHT_TIME
    out: NDArray[np.float64] = (np.subtract(NOMINAL_ARRIVAL, NOMINAL_RELEASE_POSITION) / T - 0.5 * GRAVITY * T)
    return out


def speed_azimuth_elevation(v: NDArray[np.float64]) -> tuple[float, float, float]:
    """(|v| [m/s], azimuth [rad] of the horizontal part about z from x, elevation [rad] above the
    horizontal) of a velocity."""
    v = np.asarray(v, float)
    return float(np.linalg.norm(v)), float(math.atan2(v[1], v[0])), float(math.atan2(v[2], math.hypot(v[0], v[1])))


def velocity_from(speed: float, azimuth: float, elevation: float) -> NDArray[np.float64]:
    """Inverse of ``speed_azimuth_elevation``."""
    ce = math.cos(elevation)
    return speed * np.array([ce * math.cos(azimuth), ce * math.sin(azimuth), math.sin(elevation)])


@dataclass(frozen=True)
class ThrowSpread3D:
    """Spread of a human-like throw around the nominal throw (module docstring): each trial draws
    uniformly within +- the four bounds around the centre (d_speed, d_azimuth_deg,
    d_elevation_deg, d_position), zero by default; ``ThrowSpread3D.fixed(...)`` is one exact throw.

    Attributes:
        speed: bound of the relative release-speed deviation [1], in [0, 1) (0.05: +-5 %).
        azimuth_deg: bound of the azimuth deviation [deg], in [0, 45].
        elevation_deg: bound of the elevation deviation [deg], in [0, 45].
        position: bound of the release-position deviation per axis (x, y, z) [m], in [0, 1].
        d_speed: centre of the relative speed deviation [1]; |d_speed| + speed < 1.
        d_azimuth_deg: centre of the azimuth deviation [deg], in [-180, 180].
        d_elevation_deg: centre of the elevation deviation [deg]; the nominal elevation plus
            d_elevation_deg +- elevation_deg stays within (-90, 90) deg.
        d_position: centre of the release-position deviation (x, y, z) [m], each in [-1, 1].
    """

    speed: float = 0.05
    azimuth_deg: float = 3.0
    elevation_deg: float = 3.0
    position: float = 0.02
    d_speed: float = 0.0
    d_azimuth_deg: float = 0.0
    d_elevation_deg: float = 0.0
    d_position: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("ThrowSpread3D.speed", self.speed, 0.0, 1.0, hi_open=True)
        require_range("ThrowSpread3D.azimuth_deg", self.azimuth_deg, 0.0, 45.0)
        require_range("ThrowSpread3D.elevation_deg", self.elevation_deg, 0.0, 45.0)
        require_range("ThrowSpread3D.position", self.position, 0.0, 1.0)
        require_range("ThrowSpread3D.d_speed", self.d_speed, -1.0 + self.speed, 1.0 - self.speed,
                      lo_open=True, hi_open=True, lo_name="-1 + speed", hi_name="1 - speed")
        require_range("ThrowSpread3D.d_azimuth_deg", self.d_azimuth_deg, -180.0, 180.0)
        el0 = math.degrees(speed_azimuth_elevation(nominal_release_velocity())[2])
        lo, hi = -90.0 - el0 + self.elevation_deg, 90.0 - el0 - self.elevation_deg
        require_range("ThrowSpread3D.d_elevation_deg", self.d_elevation_deg, lo, hi, lo_open=True, hi_open=True,
                      lo_name="-90 deg - nominal elevation + elevation_deg",
                      hi_name="90 deg - nominal elevation - elevation_deg")
        require_vector("ThrowSpread3D.d_position", self.d_position, 3, -1.0, 1.0)

    @classmethod
    def fixed(cls, d_speed: float = 0.0, d_azimuth_deg: float = 0.0, d_elevation_deg: float = 0.0,
              d_position: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> ThrowSpread3D:
        """One exact throw: the nominal throw with these deviations, the same for every seed."""
        return cls(speed=0.0, azimuth_deg=0.0, elevation_deg=0.0, position=0.0, d_speed=d_speed,
                   d_azimuth_deg=d_azimuth_deg, d_elevation_deg=d_elevation_deg, d_position=d_position)

    def draw(self, seed: int) -> dict[str, Any]:
        """One throw's deviation for ``seed``: ``d_speed`` (relative), ``d_azimuth``,
        ``d_elevation`` [rad], ``d_position`` (3,) [m]; seeded (``numpy`` generator of
        [seed, 20]) and independent of the spread's bounds' values for the uniform draws."""
        seed = require_int("seed", seed, 0)
        a = np.random.default_rng([seed, 20]).uniform(-1.0, 1.0, 6)
        return dict(d_speed=float(self.d_speed + a[0] * self.speed),
                    d_azimuth=float(math.radians(self.d_azimuth_deg + a[1] * self.azimuth_deg)),
                    d_elevation=float(math.radians(self.d_elevation_deg + a[2] * self.elevation_deg)),
                    d_position=np.asarray(self.d_position, float) + a[3:] * self.position)

    def release(self, seed: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The drawn throw's release position and velocity (world) for ``seed``."""
        d = self.draw(seed)
        speed, az, el = speed_azimuth_elevation(nominal_release_velocity())
        p = np.asarray(NOMINAL_RELEASE_POSITION, float) + d["d_position"]
        v = velocity_from(speed * (1.0 + d["d_speed"]), az + d["d_azimuth"], el + d["d_elevation"])
        return p, v


def nominal_flight(t: float | NDArray[np.float64]) -> NDArray[np.float64]:
    """The nominal throw's state (p, v) at time ``t`` after the release (``flight_state``)."""
    x0 = np.concatenate([NOMINAL_RELEASE_POSITION, nominal_release_velocity()])
    return flight_state(x0, 0.0, t)


# ==== the scene =====================================================================================

@dataclass
class ArmScene:
    """The parts of a built scene (``build_arm_scene``): ``arm`` (``ElasticJointArm``: ``plant``,
    ``ports``), ``ball`` (``ArmBoxBall3D``), ``controller`` (``JointImpedanceController``, whose
    inputs ``q_desired``, ``v_desired``, ``a_desired`` the caller connects), ``logs`` (name ->
    ``VectorLogSink``: ``ball`` (6), ``box_pose`` (12), ``arm`` (14: q, v), ``torque`` (7: the
    applied motor torque), ``contact`` (1)), ``box``, ``contact``."""

    arm: ElasticJointArm
    ball: ArmBoxBall3D
    controller: JointImpedanceController
    logs: dict[str, VectorLogSink]
    box: CatchBox3D
    contact: BallBoxContact


def build_arm_scene(builder: DiagramBuilder, *, box: CatchBox3D = CatchBox3D(),
                    contact: BallBoxContact = BallBoxContact(), arm: ArmParams | None = None,
                    impedance: JointImpedanceParams = JointImpedanceParams(),
                    log_period: float = LOG_PERIOD) -> ArmScene:
    """Add the scene of the module docstring to ``builder``: the flexible-joint LWR with the box on
    its hand, the ball, the joint impedance controller (its desired-trajectory inputs left for the
    caller) and 1 ms logs."""
    arm_params = lwr_arm_params() if arm is None else arm
    if not isinstance(box, CatchBox3D):
        raise ValueError(f"box = {box!r} must be a CatchBox3D")
    require_range("log_period", log_period, 0.0, None, lo_open=True)
    arm_sys = ElasticJointArm(arm_params, builder=builder, add_models=lambda plant, _sg: add_catch_box(plant, box))
    plant = arm_sys.plant
    ball = builder.AddNamedSystem("ball", ArmBoxBall3D(plant, box, contact))
    builder.Connect(plant.get_state_output_port(), ball.GetInputPort("plant_state"))
    builder.Connect(ball.GetOutputPort("hand_spatial_force"), arm_sys.ports["external_spatial_force"])
    ctrl = builder.AddNamedSystem("joint_impedance", JointImpedanceController(
        arm_params, impedance, payload=lambda p: add_catch_box(p, box)))
    builder.Connect(arm_sys.ports["motor_state"], ctrl.GetInputPort("motor_state"))
    builder.Connect(ctrl.GetOutputPort("motor_torque"), arm_sys.ports["motor_torque"])
    logs = {}
    for name, port in (("ball", ball.GetOutputPort("ball_state")), ("box_pose", ball.GetOutputPort("box_pose")),
                       ("arm", arm_sys.ports["link_state"]), ("torque", arm_sys.ports["applied_motor_torque"]),
                       ("contact", ball.GetOutputPort("in_contact"))):
        sink = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), log_period))
        builder.Connect(port, sink.get_input_port())
        logs[name] = sink
    return ArmScene(arm=arm_sys, ball=ball, controller=ctrl, logs=logs, box=box, contact=contact)


def set_scene_state(scene: ArmScene, diagram: Diagram, root_context: Any, q: Any, ball_position: Any,
                    ball_velocity: Any) -> None:
    """The arm at rest at ``q`` in static equilibrium (motors at the positions whose springs carry
    gravity), the controller's held torque computed for that state and its current inputs, and
    the ball at ``ball_position`` with ``ball_velocity`` (world)."""
    q = require_vector("q", q, scene.arm.params.n)
    arm = scene.arm
    theta = arm.static_equilibrium_motor_positions(q)
    arm.set_state(root_context, q, np.zeros(q.size), theta, np.zeros(q.size))
    scene.ball.set_ball_state(scene.ball.GetMyMutableContextFromRoot(root_context), ball_position, ball_velocity)
    scene.controller.initialize(scene.controller.GetMyMutableContextFromRoot(root_context), theta)


# ==== one trial: throw, stereo cameras, estimator, planner, arm =====================================

#: After the end of P4 the ball must stay in the box this long [s] ("and stays there").
HOLD = 0.3
#: Longest simulated time of a trial [s] (a caught ball is at rest in the box well before).
HORIZON = 2.0
#: A ball centre within this of the resting height r above the bottom (and over it, clear of the
#: walls) rests in the box [m]: above the compliance (m g / k = 15 um, 60 um pressed by P4) and
#: below any bounce that matters.
REST_TOLERANCE = 1e-3
#: A ball that rests in the box this long [s] has come to rest (not one sample of an impact).
REST_DWELL = 0.02
#: The simulator of the trials: error-controlled Runge-Kutta 3 at accuracy 1e-4, steps of at most
#: 1 ms (the controllers' and loggers' period), as the 6-DoF dribbling runs.
SIMULATOR_CONFIG = SimulatorSettings(accuracy=1e-4, max_step_size=1e-3)


@dataclass
class ArmCatchResult:
    """Outcome of ``run_arm_catch`` (1 ms samples; time t = 0 at the release).

    Attributes:
        success: the ball rests in the box at the end of P4 and stays there for ``HOLD``.
        failure: None on success, else one of ``systems.common.failures.ARM_CATCHING``
            ("unreachable", "planner", "bounced_out", "dropped").
        t (N,) [s]; ball_position (N, 3) [m] (world, z up); box_pose (N, 12): p_WB and R_WB
            column-major of the box frame (``CatchBox3D``); q (N, 7) [rad] the arm's link positions.
        estimates: list of (time [s], t_ref [s], x_ref (6) [m, m/s], covariance (6, 6)) at each
            change of the flight estimate while valid.
        plans: the planner's attempts in the order they were made (``ArmCatchPlanner.plans``:
            dicts with ``time``, ``switch_time``, ``solve_time``, ``accepted``, ``reason`` and
            ``plan``, the ``ArmCatchPlan``).
        true_release (6): the ball's position and velocity at the release (t = 0).
        peak_torque (7,) [N m]: the largest applied motor torque of each joint.
        reason: the failure in words (None on success); throw: the throw's deviation
            (``ThrowSpread3D.draw``); wall_time [s]: metadata, nothing is decided from it.
    """

    success: bool
    failure: str | None
    t: NDArray[np.float64]
    ball_position: NDArray[np.float64]
    box_pose: NDArray[np.float64]
    q: NDArray[np.float64]
    estimates: list[tuple[float, float, NDArray[np.float64], NDArray[np.float64]]]
    plans: list[Any]
    true_release: NDArray[np.float64]
    peak_torque: NDArray[np.float64]
    reason: str | None = None
    throw: dict[str, Any] = field(default_factory=dict)
    wall_time: float = float("nan")

    def __post_init__(self) -> None:
        check_failure(self.failure, ARM_CATCHING)
        if self.success != (self.failure is None):
            raise ValueError(f"success = {self.success} contradicts failure = {self.failure!r}")


def ball_in_box_frame(ball_position: NDArray[np.float64], box_pose: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ball centres (N, 3) in the box frame B from world positions (N, 3) and box poses (N, 12)."""
    R = box_pose[:, 3:12].reshape(-1, 3, 3, order="F")
    out: NDArray[np.float64] = np.einsum("nji,nj->ni", R, ball_position - box_pose[:, :3])
    return out


def resting_in_box(box: CatchBox3D, p_B: NDArray[np.float64], tol: float = REST_TOLERANCE) -> NDArray[np.bool_]:
    """Per sample: the ball centre ``p_B`` (N, 3, box frame) is over the bottom clear of the walls
    (``CatchBox3D.ball_in_box`` with ``tol``) at the resting height r (within ``tol``)."""
    return np.array([box.ball_in_box(p, tol=tol) and abs(p[2] - box.ball_radius) <= tol for p in p_B], dtype=bool)


def _settled(t: NDArray[np.float64], rests: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Per sample: the ball rests from here for at least ``REST_DWELL`` (a sample within an impact's
    compression is not a rest)."""
    out = np.zeros(rests.size, dtype=bool)
    run_end = len(t)
    for k in range(len(t) - 1, -1, -1):
        if not rests[k]:
            run_end = k
            continue
        out[k] = t[run_end - 1] - t[k] >= REST_DWELL - 1e-9
    return out


def classify_catch(box: CatchBox3D, t: NDArray[np.float64], p_B: NDArray[np.float64], contact: NDArray[np.float64],
                   attempts: list[tuple[float, str | None, str]], t_end_p4: float | None) -> tuple[str | None, str | None]:
    """(failure, reason) of a trial from its samples: ``t``, the ball in the box frame ``p_B``,
    the number of touching box parts ``contact``, the plan attempts (time made, the plan's failure,
    why it was not used) and the end of P4 of the plan in use (None when no plan was put into use). Success (None, None): the ball rests in the box
    (``resting_in_box``) at the end of P4 and at every sample after it. Otherwise: no plan in use
    -> the last plan's failure ("unreachable" or "planner"; "planner" when no plan was made at
    all); the ball never touched the box while the last re-plan had failed -> that re-plan's
    failure (the plan in force was made for an earlier estimate); the ball never came to rest in
    the box (for ``REST_DWELL``) while the last re-plan had failed -> that re-plan's failure too
    (touched or not: in the five such trials examined the box placed for an earlier estimate was
    met at its rim, 4-6 cm off its axis); the ball never touched the box otherwise, or came to rest in it
    and left it -> "dropped"; touched it and never came to rest -> "bounced_out"."""
    if t_end_p4 is None:
        if not attempts:
            return PLANNER, "no plan was made (no valid flight estimate)"
        made, last_failure, why = attempts[-1]
        failure = last_failure if last_failure in (UNREACHABLE, PLANNER) else PLANNER
        return failure, f"no plan was put into use; the last attempt (t = {made:.3f} s): {why}"
    rests = resting_in_box(box, p_B)
    after = t >= t_end_p4 - 1e-9
    touched = contact > 0
    made, last_failure, why = attempts[-1] if attempts else (0.0, None, "accepted")
    replan_failed = last_failure in (UNREACHABLE, PLANNER) and why != "accepted"
    if replan_failed and not np.any(_settled(t, rests)):
        # the plan in force was made for an earlier estimate (the nominal plan) and every later
        # re-plan for the throw as seen failed; the ball missed the box, or glanced off its rim
        # and walls, and never came to rest in it: the planner's verdict, not a drop or a bounce
        contact_note = "missed the box" if not np.any(touched) else "never came to rest in the box"
        return last_failure, (f"the ball {contact_note} of the plan in force (made for an earlier estimate); "
                              f"the last re-plan (t = {made:.3f} s) failed: {why}")
    if not np.any(after):
        return DROPPED, f"the trial ended at t = {t[-1]:.3f} s, before the end of P4 ({t_end_p4:.3f} s)"
    if np.all(rests[after]):
        return None, None
    if not np.any(touched):
        return DROPPED, "the ball never touched the box (missed it)"
    first = int(np.argmax(touched))
    settled = _settled(t, rests)
    if np.any(settled[first:]):
        k = first + int(np.argmax(settled[first:]))
        lost = k + int(np.argmax(~rests[k:]))
        return DROPPED, (f"the ball came to rest in the box at t = {t[k]:.3f} s and left it at t = {t[lost]:.3f} s "
                         f"(P4 ends at {t_end_p4:.3f} s)")
    return BOUNCED_OUT, (f"the ball touched the box at t = {t[first]:.3f} s and never came to rest in it; at the end "
                         f"it is at {np.round(p_B[-1], 4).tolist()} m in the box frame")


@dataclass
class ArmCatchTrial:
    """A built trial (``build_arm_trial``): ``simulator``, ``scene`` (``ArmScene``), ``camera``,
    ``estimator``, ``planner``, the estimate's log ``estimate_log``, ``true_release`` (6),
    ``throw`` (the deviation drawn), ``seed``."""

    simulator: Any
    scene: ArmScene
    camera: StereoBallCamera
    estimator: BallisticEstimator3D
    planner: Any
    estimate_log: VectorLogSink
    true_release: NDArray[np.float64]
    throw: dict[str, Any]
    seed: int


def build_arm_trial(*, throw: ThrowSpread3D, cameras: StereoParams, replan: bool, seed: int,
                    planner_factory: Any, box: CatchBox3D = CatchBox3D(),
                    contact: BallBoxContact = BallBoxContact()) -> ArmCatchTrial:
    """The scene with the stereo camera (``StereoBallCamera``, seeded by ``seed``) on the ball's
    state, the estimator (``BallisticEstimator3D``) and the planner ``planner_factory(box, replan)``
    (a LeafSystem with inputs ``estimate`` (44), ``arm_state`` (14) and outputs ``q_desired``,
    ``v_desired``, ``a_desired``) driving the joint impedance; the arm at rest at
    ``READY_POSTURE``, the ball at the release drawn from ``throw`` for ``seed``."""
    if not isinstance(throw, ThrowSpread3D):
        raise ValueError(f"throw must be a ThrowSpread3D, got {type(throw).__name__}")
    if not isinstance(cameras, StereoParams):
        raise ValueError(f"cameras must be a StereoParams, got {type(cameras).__name__}")
    seed = require_int("seed", seed, 0)
    replan = require_bool("replan", replan)
    b = DiagramBuilder()
    scene = build_arm_scene(b, box=box, contact=contact)
    camera = b.AddNamedSystem("stereo_camera", StereoBallCamera(cameras, seed))
    b.Connect(scene.ball.GetOutputPort("ball_state"), camera.GetInputPort("ball_state"))
    estimator = b.AddNamedSystem("estimator", BallisticEstimator3D(cameras))
    b.Connect(camera.GetOutputPort("measurement"), estimator.GetInputPort("measurement"))
    planner = b.AddNamedSystem("planner", planner_factory(box, replan))
    b.Connect(estimator.GetOutputPort("estimate"), planner.GetInputPort("estimate"))
    b.Connect(scene.arm.ports["link_state"], planner.GetInputPort("arm_state"))
    for name in ("q_desired", "v_desired", "a_desired"):
        b.Connect(planner.GetOutputPort(name), scene.controller.GetInputPort(name))
    est_port = estimator.GetOutputPort("estimate")
    est_log = b.AddNamedSystem("log_estimate", VectorLogSink(est_port.size(), cameras.period))
    b.Connect(est_port, est_log.get_input_port())
    diagram = b.Build()
    diagram.set_name("arm_catch")
    sim = make_simulator(diagram, SIMULATOR_CONFIG)
    root = sim.get_mutable_context()
    draw = throw.draw(seed)
    p_r, v_r = throw.release(seed)
    set_scene_state(scene, diagram, root, READY_POSTURE, p_r, v_r)
    return ArmCatchTrial(simulator=sim, scene=scene, camera=camera, estimator=estimator, planner=planner,
                         estimate_log=est_log, true_release=np.concatenate([p_r, v_r]), throw=draw, seed=seed)


def trial_estimates(trial: ArmCatchTrial) -> list[tuple[float, float, NDArray[np.float64], NDArray[np.float64]]]:
    """The estimator's valid estimates at each change: (time, t_ref, x_ref (6), covariance (6, 6))."""
    log = trial.estimate_log.FindLog(trial.simulator.get_context())
    out: list[tuple[float, float, NDArray[np.float64], NDArray[np.float64]]] = []
    last = None
    for t, col in zip(log.sample_times(), log.data().T):
        e = unpack_estimate(col)
        if not e.valid:
            continue
        key = (e.t_ref, *e.x_ref.tolist())
        if key != last:
            out.append((float(t), float(e.t_ref), e.x_ref.copy(), e.covariance.copy()))
            last = key
    return out


def trial_samples(trial: ArmCatchTrial) -> tuple[NDArray[np.float64], ...]:
    """The logs of ``trial`` so far: t (N,), ball position (N, 3), box pose (N, 12), q (N, 7), the
    number of touching box parts (N,), the applied motor torque (N, 7)."""
    root = trial.simulator.get_context()
    logs = {k: v.FindLog(root) for k, v in trial.scene.logs.items()}
    return (logs["ball"].sample_times(), logs["ball"].data().T[:, :3].copy(), logs["box_pose"].data().T.copy(),
            logs["arm"].data().T[:, :7].copy(), logs["contact"].data()[0].copy(), logs["torque"].data().T.copy())


def finish_arm_trial(trial: ArmCatchTrial, wall_time: float = float("nan")) -> ArmCatchResult:
    """The ``ArmCatchResult`` of ``trial`` at its present time: logs to arrays, the estimates, the
    planner's attempts and the plan in force, the classification (``classify_catch``)."""
    root = trial.simulator.get_context()
    t, ball, pose, q, contact, torque = trial_samples(trial)
    p_B = ball_in_box_frame(ball, pose)
    pctx = trial.planner.GetMyContextFromRoot(root)
    entries = list(trial.planner.plans(pctx))
    attempts = [(e["time"], e["plan"].failure, e["reason"] or "accepted") for e in entries]
    in_force = trial.planner.GetOutputPort("plan").Eval(pctx)
    t_end_p4 = float(in_force.t_end) if in_force is not None else None
    failure, reason = classify_catch(trial.scene.box, t, p_B, contact, attempts, t_end_p4)
    return ArmCatchResult(success=failure is None, failure=failure, t=t, ball_position=ball, box_pose=pose, q=q,
                          estimates=trial_estimates(trial), plans=entries, true_release=trial.true_release,
                          peak_torque=np.abs(torque).max(axis=0), reason=reason, throw=trial.throw,
                          wall_time=wall_time)


#: Standard deviations of the estimate the nominal plan is made for: 3 mm in position, 0.02 m/s
#: in velocity per axis (the stereo estimate of the 3 mm cameras after about 0.3 s of flight).
NOMINAL_PLAN_SIGMAS = (0.003, 0.005)
#: When the nominal plan leaves ``READY_POSTURE`` [s after the release] (the approach P2 from
#: rest at the catch posture backs the box up its path and brings it up to speed: 0.35-0.4 s).
NOMINAL_PLAN_START = 0.25


def arm_planner_params(box: CatchBox3D = CatchBox3D()) -> ArmPlannerParams:
    """The planner settings of the trials: ``ArmPlannerParams`` for ``box``, resting at
    ``READY_POSTURE``, which also seeds the catch inverse kinematics."""
    return ArmPlannerParams(box=box, rest=READY_POSTURE, catch_seeds=(READY_POSTURE,))


@functools.lru_cache(maxsize=4)
def nominal_arm_plan(box: CatchBox3D = CatchBox3D()) -> ArmCatchPlan:
    """The plan for the nominal throw made before it (the offline plan; the 2-D online loop starts
    on one too): from the arm at rest at ``READY_POSTURE`` at the release (t = 0), for the nominal
    flight with the covariance of ``NOMINAL_PLAN_SIGMAS``. Computed once per box (a cold plan,
    ``plan_arm_catch``); ValueError if it fails (the nominal throw must be catchable)."""
    sp, sv = NOMINAL_PLAN_SIGMAS
    x0 = np.concatenate([NOMINAL_RELEASE_POSITION, nominal_release_velocity()])
    est = Estimate3D(0.0, x0, np.diag([sp * sp] * 3 + [sv * sv] * 3), True)
    q0 = np.asarray(READY_POSTURE, float)
    plan = plan_arm_catch(est, (NOMINAL_PLAN_START, q0, np.zeros(q0.size), np.zeros(q0.size)), arm_planner_params(box))
    if not plan.success:
        raise ValueError(f"no plan for the nominal throw with box {box!r}: {plan.failure}: {plan.status}; "
                         + "; ".join(plan.violated_constraints))
    return plan


def arm_planner(box: CatchBox3D, replan: bool) -> ArmCatchPlanner:
    """The trial's planner: ``ArmCatchPlanner`` for ``box`` resting at ``READY_POSTURE`` and
    starting on the nominal plan (``nominal_arm_plan``, made before the throw); re-planning in
    flight from the estimate (``replan``: warm re-plans of the plan in force, modelled latency)
    or following the nominal plan throughout (the offline route)."""
    return ArmCatchPlanner(arm_planner_params(box), nominal=nominal_arm_plan(box), replan=replan)


def _trial_monitor(trial: ArmCatchTrial, check_period: float = 0.01) -> Any:
    """Simulator monitor: stop ``HOLD`` after the end of P4 of the plan in force, or when the ball
    has fallen below the floor (z < 0: it was not caught), checked every ``check_period``."""
    planner, ball = trial.planner, trial.scene.ball
    memory = {"next": 0.0}

    def monitor(root: Any) -> EventStatus:
        t = root.get_time()
        if t < memory["next"]:
            return EventStatus.Succeeded()
        memory["next"] = (math.floor(t / check_period + 1e-9) + 1.0) * check_period
        plan = planner.GetOutputPort("plan").Eval(planner.GetMyContextFromRoot(root))
        if plan is not None and t >= plan.t_end + HOLD:
            return EventStatus.ReachedTermination(None, "held for HOLD after the end of P4")
        if ball.GetOutputPort("ball_state").Eval(ball.GetMyContextFromRoot(root))[2] < 0.0:
            return EventStatus.ReachedTermination(None, "the ball is on the floor")
        return EventStatus.Succeeded()

    return monitor


def run_arm_catch(*, throw: ThrowSpread3D = ThrowSpread3D(), cameras: StereoParams = StereoParams(),
                  replan: bool = True, seed: int = 0) -> ArmCatchResult:
    """One throw (``throw`` drawn for ``seed``) seen by the stereo cameras (noise, dropouts and
    outliers seeded by ``seed``), estimated in flight (``BallisticEstimator3D``) and caught by the
    LWR with in-flight re-planning (``replan=True``, ``ArmCatchPlanner``) or on the nominal plan
    made before the throw (``replan=False``: the offline route).
    The trial runs until ``HOLD`` after the end of P4 of the plan in force (or ``HORIZON``, or
    until the ball is on the floor). Success: the ball rests in the box at the end of P4 and stays
    (``classify_catch``); the failures are named (``systems.common.failures.ARM_CATCHING``)."""
    trial = build_arm_trial(throw=throw, cameras=cameras, replan=replan, seed=seed, planner_factory=arm_planner)
    sim = trial.simulator
    sim.set_monitor(_trial_monitor(trial))
    wall = time.perf_counter()
    sim.AdvanceTo(HORIZON)
    wall = time.perf_counter() - wall
    return finish_arm_trial(trial, wall)
