"""Robot-robot throw and catch (Schill and Buss, T-RO 2018, Sections V-D and VI-A) as one Drake
diagram: two symmetric 2-DoF robots (``urdf/catching_robot_2dof.urdf``) in the vertical x-z plane
(u = x, w = z; the catcher's base at the origin, the thrower's at (u_T, 0) turned by pi about z,
i.e. mirrored), each under the joint PD law tau = K_P e + K_D edot (K_P = 12000, K_D = 100) at
1 kHz tracking its planned P1 or P2-P3-P4 trajectory; a ball (r = 0.015 m) in MultibodyPlant
point contact with the box end-effectors.

Timeline (t = 0 at the start of P3, as in the paper): the thrower rests, runs P1 and stops at the
release time t_r (desired velocities reset to zero, the release angles held); the catcher runs P2
so that it reaches the P3 start state at t = 0, follows (P3) until t_f and decelerates (P4) to
rest. The simulation starts ``SETTLE`` before P1 with the ball resting in the thrower's box.

Throw calibration (the paper calibrates its release angle and speed once, Section VI-A): the
thrown ball does not leave exactly in the planned state (contact compliance, PD tracking error),
so ``plan_throw_and_catch(calibrate=True)`` simulates the throw once, reads the flight path from
the ball state 0.2 s after release, and plans P3, P2, P4 for that path. Without calibration the
catcher plans for the nominal Table I path.

Contact (our choices; the paper has a real ball): ball mass 0.03 kg; compliant point contact,
stiffness 2e4 N/m, Hunt-Crossley dissipation calibrated (``calibrate_dissipation``) so that the
measured normal restitution at the Table I relative impact speed 0.68 m/s is 0.35 (Table I rho);
Coulomb friction 0.5. Catcher box: the plate spans the landing range q3 in [0, q3_max] plus one
ball radius on each side, with walls of height ``wall_height`` at both ends (default
``LOW_EDGE`` = r; with 5 mm walls the ball, which lands near q3 = 0 and rolls in the box during
P3/P4, leaves the box). Thrower: a pocket (``THROWER_POCKET``) in the role of the paper's Fig. 16
end-effector, which holds the ball at a known place (q3 = 0 of P1) while P1 presses it in. Plant time
step 1e-4 s (38 steps per contact), discrete approximation "lagged" (Hunt-Crossley dissipation).

Success: at the end (0.3 s after P4) the ball rests in the catcher's box: centre over the plate,
within 2 mm of the resting height (``ball_in_catcher_box``).

Torques: the PD is not saturated. The catcher stays within Table I's limits (peak 27 Nm); the
thrower's stop at release (desired velocities reset to zero) asks for up to 600 Nm for a few
milliseconds, which real drives would clip.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeAlias

import numpy as np
from numpy.typing import ArrayLike
from pydrake.geometry import AddContactMaterial, Box, ProximityProperties, SceneGraph, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, CoulombFriction, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex, RigidBody, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort
from pydrake.systems.primitives import (
    Adder,
    Gain,
    LogVectorOutput,
    MatrixGain,
    TrajectorySource,
    ZeroOrderHold,
)
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.ballistic import BallisticPath
from systems.catching.phases import (
    GAMMA_MIN_P14,
    REST_POSITION,
    PhaseResult,
    catch_acceleration,
    catch_deceleration,
    throw_acceleration,
    thrower_base,
)
from systems.catching.planner import PlanResult, plan_following_motion, status_text
from systems.catching.robot import TABLE_I, CatchingRobot, add_catching_robot
from systems.common.failures import BALL_LOST
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.common.validation import check_fields, require_positive, require_range

K_P, K_D = 12000.0, 100.0
CONTROL_PERIOD = 1e-3
SETTLE = 0.05
#: The thrower's end-effector (the role of the paper's Fig. 16 design, which holds the ball in a
#: known place during P1): a pocket with 1 mm of tangential play and walls of 9 mm (0.6 r).
THROWER_POCKET = (1e-3, 0.009)
#: Catcher box wall height: a low-edge box (paper, footnote 8: edges no higher than the distance
#: from the object's centre of mass to its farthest surface point, r for the ball; h_max = 0 in
#: the theory, as for sets a-c, e, f).
LOW_EDGE = TABLE_I["r"]


#: The simulator of the throw-and-catch runs: Drake's defaults for a ``Simulator`` (what a plain
#: ``Simulator(diagram)`` uses); the diagram is discrete, so the integrator settings do not act.
SIMULATOR_CONFIG = SimulatorSettings(integration_scheme="runge_kutta3", max_step_size=0.1, accuracy=1e-4)


@dataclass(frozen=True)
class BallContact:
    """Ball and contact parameters (module docstring).

    Attributes:
        mass: the ball's mass [kg], > 0.
        radius: the ball's radius [m], > 0 (Table I: 0.015 m).
        stiffness: point-contact stiffness of the ball [N/m], > 0.
        dissipation: Hunt-Crossley dissipation [s/m], >= 0, from ``calibrate_dissipation()``:
            restitution 0.35 at 0.68 m/s (0.55 at 0.3 m/s, 0.19 at 1.5 m/s: Hunt-Crossley
            restitution falls with impact speed; without dissipation the discrete contact
            returns 0.91).
        friction: Coulomb friction coefficient of the contacts [1], >= 0.
        time_step: time step of the discrete MultibodyPlant [s], > 0.
    """

    mass: float = 0.03
    radius: float = TABLE_I["r"]
    stiffness: float = 2e4
    dissipation: float = 3.52
    friction: float = 0.5
    time_step: float = 1e-4

    def __post_init__(self) -> None:
        check_fields(self)
        self.validate()

    def validate(self) -> BallContact:
        """Raise ValueError naming the first field out of its range; returns ``self``."""
        for name in ("mass", "radius", "stiffness", "time_step"):
            require_positive(f"BallContact.{name}", getattr(self, name))
        require_range("BallContact.dissipation", self.dissipation, 0.0, None)
        require_range("BallContact.friction", self.friction, 0.0, None)
        return self


def contact_properties(c: BallContact) -> ProximityProperties:
    """Point-contact properties (stiffness, Hunt-Crossley dissipation, friction) of ``c``."""
    props = ProximityProperties()
    AddContactMaterial(dissipation=c.dissipation, point_stiffness=c.stiffness,
                       friction=CoulombFriction(c.friction, c.friction), properties=props)
    return props


def _make_plant(builder: DiagramBuilder, c: BallContact) -> tuple[MultibodyPlant, SceneGraph]:
    cfg = MultibodyPlantConfig(time_step=c.time_step, contact_model="point", discrete_contact_approximation="lagged")
    return AddMultibodyPlant(cfg, builder)


def add_ball(plant: MultibodyPlant, c: BallContact) -> RigidBody:
    """A free sphere body ``ball`` with collision geometry; returns the body."""
    inertia = SpatialInertia(c.mass, np.zeros(3), UnitInertia.SolidSphere(c.radius))
    inst = plant.AddModelInstance("ball")
    ball = plant.AddRigidBody("ball", inst, inertia)
    plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(c.radius), "ball_collision", contact_properties(c))
    return ball


def add_box_collision(plant: MultibodyPlant, body: RigidBody, c: BallContact, *, wall_height: float = TABLE_I["h_max"],
                      q3_max: float = TABLE_I["q3_max"], X_BF: RigidTransform | None = None) -> None:
    """Box end-effector geometry on ``body`` (frame F = the box frame: x along link 2 from its
    tip, z the box-bottom normal, bottom surface at z = 0): plate over x in [-r, q3_max + r] and
    walls of ``wall_height`` at both ends (none if 0)."""
    X_BF = X_BF or RigidTransform()
    t, depth, r = 0.002, 0.04, c.radius
    length = q3_max + 2 * r
    plate = RigidTransform([0.5 * q3_max, 0.0, -0.5 * t])
    plant.RegisterCollisionGeometry(body, X_BF @ plate, Box(length, depth, t), f"{body.name()}_plate", contact_properties(c))
    if wall_height > 0:
        for k, x in enumerate((-r - 0.5 * t, q3_max + r + 0.5 * t)):
            X = RigidTransform([x, 0.0, 0.5 * wall_height])
            plant.RegisterCollisionGeometry(body, X_BF @ X, Box(t, depth, wall_height), f"{body.name()}_wall{k}",
                                            contact_properties(c))


def measure_restitution(contact: BallContact = BallContact(), impact_speed: float = 0.68) -> float:
    """Drop test without gravity: the ball hits a welded plate at ``impact_speed``; returns the
    ratio of the separation speed (ball centre leaves the contact band) to the impact speed."""
    contact.validate()
    require_positive("impact_speed", impact_speed)
    b = DiagramBuilder()
    plant, _ = _make_plant(b, contact)
    plant.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    plate = plant.AddRigidBody("plate", plant.AddModelInstance("plate"),
                               SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidBox(0.1, 0.1, 0.01)))
    plant.WeldFrames(plant.world_frame(), plate.body_frame())
    add_box_collision(plant, plate, contact, wall_height=0.0)
    ball = add_ball(plant, contact)
    plant.Finalize()
    d = b.Build()
    sim = Simulator(d)
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.SetFreeBodyPose(ctx, ball, RigidTransform([0.0075, 0.0, contact.radius + 1e-4]))
    plant.SetFreeBodySpatialVelocity(ctx, ball, SpatialVelocity(np.zeros(3), [0.0, 0.0, -impact_speed]))
    t, vz = 0.0, -impact_speed
    while t < 0.05:
        t += contact.time_step
        sim.AdvanceTo(t)
        z = plant.EvalBodyPoseInWorld(ctx, ball).translation()[2]
        vz = plant.EvalBodySpatialVelocityInWorld(ctx, ball).translational()[2]
        if z > contact.radius + 1e-4 and vz > 0:
            break
    return float(vz / impact_speed)


def calibrate_dissipation(target: float = TABLE_I["rho"], impact_speed: float = 0.68,
                          contact: BallContact = BallContact(), tol: float = 1e-3) -> float:
    """Hunt-Crossley dissipation [s/m] giving ``measure_restitution == target`` (bisection;
    restitution falls monotonically with dissipation)."""
    if not 0 < target < 1:
        raise ValueError(f"target = {target!r} must lie in (0, 1)")
    lo, hi = 0.0, 20.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        e = measure_restitution(replace(contact, dissipation=mid), impact_speed)
        if abs(e - target) < tol:
            return mid
        lo, hi = (mid, hi) if e > target else (lo, mid)
    return 0.5 * (lo + hi)


# ---- planning ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ThrowCatchPlan:
    """Plans of all phases, the thrower's base ``u_T``, the ball's flight path (catcher frame)
    the catcher planned for, the simulation start ``t_start`` (global time, t = 0 at the start
    of P3) and the desired joint states [q; qdot] of both robots as trajectories in simulation
    time s = t - t_start."""

    u_T: float
    t_r: float
    path: BallisticPath
    p1: PhaseResult
    p2: PhaseResult
    p3: PlanResult
    p4: PhaseResult
    t_start: float
    t_end: float
    thrower_desired: PiecewisePolynomial
    catcher_desired: PiecewisePolynomial
    calibrated: bool


#: A stretch of a desired trajectory: ``(t_begin, t_end, t -> [q; qdot])``.
_Segment = tuple[float, float, Callable[[float], np.ndarray]]


def _desired_samples(t_grid: np.ndarray, segments: Sequence[_Segment], rest: ArrayLike) -> np.ndarray:
    """[q; qdot] (4 x len(t_grid)) from consecutive (t_begin, t_end, fn(t) -> 4-vector)
    segments: the rest position before the first; after a segment (and before the next) its end
    position with zero velocity (the paper's stop at release: desired velocities reset to zero,
    angles held)."""
    X = np.empty((4, t_grid.size))
    for k, t in enumerate(t_grid):
        x = np.r_[rest, 0.0, 0.0]
        for t0, t1, fn in segments:
            if t0 <= t < t1:
                x = fn(t)
                break
            if t >= t1:
                x = np.r_[fn(t1)[:2], 0.0, 0.0]
        X[:, k] = x
    return X


def _p3_state(p3: PlanResult) -> Callable[[float], np.ndarray]:
    q = PiecewisePolynomial.CubicHermite(p3.t, p3.q, p3.qdot)
    qd = q.derivative(1)
    return lambda t: np.r_[q.value(t).ravel(), qd.value(t).ravel()]


def _phase_fn(result: PhaseResult, t_begin: float) -> Callable[[float], np.ndarray]:
    return lambda t: result.state_trajectory.value(float(np.clip(t - t_begin, 0.0, result.duration))).ravel()


def _trajectory(t_grid: np.ndarray, X: np.ndarray, t_start: float) -> PiecewisePolynomial:
    return PiecewisePolynomial.FirstOrderHold(t_grid - t_start, X)


@dataclass(frozen=True)
class Throw:
    """The thrower's P1 plan, its base ``u_T``, P1 start ``t1``, simulation start ``t_start`` and
    the flight ``path`` (catcher frame) the catcher plans for: measured or nominal."""

    u_T: float
    p1: PhaseResult
    t1: float
    t_start: float
    path: BallisticPath
    calibrated: bool

    def segments(self) -> list[_Segment]:
        """The thrower's desired trajectory: P1 from ``t1`` to the release."""
        return [(self.t1, float(TABLE_I["t_r"]), _phase_fn(self.p1, self.t1))]


def measure_throw(*, calibrate: bool = True, contact: BallContact = BallContact()) -> Throw:
    """Plan P1 and, with ``calibrate``, simulate the throw alone (catcher at rest) and read the
    flight path from the ball state 0.2 s after release; otherwise the nominal Table I path."""
    contact.validate()
    robot = CatchingRobot()
    u_T = thrower_base(robot)
    p1 = throw_acceleration(u_T=u_T, robot=robot)
    _require(p1, "P1")
    T = TABLE_I
    t_r = float(T["t_r"])
    t1 = t_r - p1.duration
    t_start = float(np.floor((t1 - SETTLE) / CONTROL_PERIOD) * CONTROL_PERIOD)
    throw = Throw(u_T=u_T, p1=p1, t1=t1, t_start=t_start, calibrated=bool(calibrate),
                  path=BallisticPath(u_r=T["u_r"], w_r=T["w_r"], nu_r=T["nu_r"], alpha_r=T["alpha_r"], t_r=t_r))
    if calibrate:
        t_m = t_r + 0.2
        grid = np.arange(t_start, t_m + 2 * CONTROL_PERIOD, CONTROL_PERIOD)
        thrower_desired = _trajectory(grid, _desired_samples(grid, throw.segments(), REST_POSITION), t_start)
        catcher_desired = _trajectory(grid, _desired_samples(grid, [], REST_POSITION), t_start)
        sim, h = _build(u_T, thrower_desired, catcher_desired, contact, LOW_EDGE, t_start, REST_POSITION)
        sim.AdvanceTo(t_m - t_start)
        p_b, v_b = h.ball_position_velocity(sim.get_context())
        throw = replace(throw, path=BallisticPath(u_r=p_b[0], w_r=p_b[2], nu_r=float(np.hypot(v_b[0], v_b[2])),
                                                  alpha_r=float(np.arctan2(v_b[2], v_b[0])), t_r=t_m))
    return throw


def plan_throw_and_catch(*, calibrate: bool = True, contact: BallContact = BallContact(), throw: Throw | None = None,
                         t_after: float = 0.3, p4_gamma_min: float = GAMMA_MIN_P14,
                         **p3_overrides: Any) -> ThrowCatchPlan:
    """P1 for the thrower (base at ``thrower_base()``), then P3 (42), P2 and P4 (43) for the
    catcher for the flight path of ``throw`` (default ``measure_throw(calibrate=...)``, module
    docstring). ``p3_overrides`` go to ``plan_following_motion`` (e.g. ``x1_0``, ``x2_0``);
    ``p4_gamma_min`` is P4's pressing bound [m/s^2] (a larger one leaves a margin for in-flight
    corrections of P4, ``diagrams.catching.online``).
    ``RuntimeError`` (with the solver status and violated constraints) if a phase fails."""
    throw = throw or measure_throw(calibrate=calibrate, contact=contact)
    robot = CatchingRobot()
    path = throw.path
    p3 = plan_following_motion(u_r=path.u_r, w_r=path.w_r, nu_r=path.nu_r, alpha_r=path.alpha_r, t_r=path.t_r,
                               **p3_overrides)
    _require(p3, "P3")
    p2 = catch_acceleration(p3, robot=robot)
    _require(p2, "P2")
    p4 = catch_deceleration(p3, robot=robot, gamma_min=p4_gamma_min)
    _require(p4, "P4")
    seg_catcher = [(-p2.duration, 0.0, _phase_fn(p2, -p2.duration)), (0.0, p3.t_f, _p3_state(p3)),
                   (p3.t_f, p3.t_f + p4.duration, _phase_fn(p4, p3.t_f))]
    t_start = throw.t_start
    t_end = p3.t_f + p4.duration + float(t_after)
    grid = np.arange(t_start, t_end + 2 * CONTROL_PERIOD, CONTROL_PERIOD)
    return ThrowCatchPlan(u_T=throw.u_T, t_r=float(TABLE_I["t_r"]), path=path, p1=throw.p1, p2=p2, p3=p3, p4=p4,
                          t_start=t_start, t_end=float(t_end),
                          thrower_desired=_trajectory(grid, _desired_samples(grid, throw.segments(), REST_POSITION),
                                                      t_start),
                          catcher_desired=_trajectory(grid, _desired_samples(grid, seg_catcher, REST_POSITION), t_start),
                          calibrated=throw.calibrated)


def _require(result: PhaseResult | PlanResult, name: str) -> None:
    if not result.success:
        raise RuntimeError(f"{name} planning failed ({status_text(result.status)}); violated: "
                           f"{', '.join(result.violated_constraints) or 'none reported'}")


# ---- diagram -------------------------------------------------------------------------------
@dataclass
class _Handles:
    plant: MultibodyPlant
    ball: RigidBody
    catcher: ModelInstanceIndex
    thrower: ModelInstanceIndex
    loggers: dict[str, Any] = field(default_factory=dict)

    def ball_position_velocity(self, root_context: Context) -> tuple[np.ndarray, np.ndarray]:
        ctx = self.plant.GetMyContextFromRoot(root_context)
        return (self.plant.EvalBodyPoseInWorld(ctx, self.ball).translation(),
                self.plant.EvalBodySpatialVelocityInWorld(ctx, self.ball).translational())


def add_catch_plant(b: DiagramBuilder, u_T: float, contact: BallContact,
                    wall_height: float) -> tuple[MultibodyPlant, SceneGraph, _Handles]:
    """The diagram's plant (and scene graph) in builder ``b``: both robots, the thrower at u_T
    facing the catcher, their boxes' collision geometry, the ball; finalized. Returns
    (plant, scene_graph, handles)."""
    plant, scene_graph = _make_plant(b, contact)
    catcher = add_catching_robot(plant, "catcher", RigidTransform())
    thrower = add_catching_robot(plant, "thrower", RigidTransform(RotationMatrix.MakeZRotation(np.pi), [u_T, 0.0, 0.0]))
    add_box_collision(plant, plant.GetBodyByName("box", catcher), contact, wall_height=wall_height)
    add_box_collision(plant, plant.GetBodyByName("box", thrower), contact, wall_height=THROWER_POCKET[1],
                      q3_max=THROWER_POCKET[0])
    ball = add_ball(plant, contact)
    plant.Finalize()
    return plant, scene_graph, _Handles(plant, ball, catcher, thrower)


#: A desired [q; qdot] of one robot: a trajectory in simulation time, or a function
#: ``(builder, plant, ball_body) -> port`` adding the system that produces it.
_Desired: TypeAlias = PiecewisePolynomial | Callable[[DiagramBuilder, MultibodyPlant, RigidBody], OutputPort]


def _build(u_T: float, thrower_desired: _Desired, catcher_desired: _Desired, contact: BallContact,
           wall_height: float, t_start: float, rest: ArrayLike, log_period: float | None = None,
           simulator_config: SimulatorSettings | None = None) -> tuple[Simulator, _Handles]:
    """The throw-and-catch diagram. ``thrower_desired``/``catcher_desired``: a trajectory of the
    desired [q; qdot] in simulation time, or a function ``(builder, plant, ball_body) -> port`` that
    adds the system producing it (the online catcher)."""
    b = DiagramBuilder()
    plant, _, h = add_catch_plant(b, u_T, contact, wall_height)
    catcher, thrower, ball = h.catcher, h.thrower, h.ball
    K = np.hstack([K_P * np.eye(2), K_D * np.eye(2)])
    for name, inst, desired in (("catcher", catcher, catcher_desired), ("thrower", thrower, thrower_desired)):
        if callable(desired):
            src_port = desired(b, plant, ball)
        else:
            src_port = b.AddSystem(TrajectorySource(desired)).get_output_port()
        neg = b.AddSystem(Gain(-1.0, 4))
        err = b.AddSystem(Adder(2, 4))
        pd = b.AddSystem(MatrixGain(K))
        zoh = b.AddSystem(ZeroOrderHold(CONTROL_PERIOD, 2))   # the 1 kHz PD: tau held for 1 ms
        b.Connect(plant.get_state_output_port(inst), neg.get_input_port())
        b.Connect(src_port, err.get_input_port(0))
        b.Connect(neg.get_output_port(), err.get_input_port(1))
        b.Connect(err.get_output_port(), pd.get_input_port())
        b.Connect(pd.get_output_port(), zoh.get_input_port())
        b.Connect(zoh.get_output_port(), plant.get_actuation_input_port(inst))
        if log_period:
            h.loggers[name] = LogVectorOutput(plant.get_state_output_port(inst), b, log_period)
            h.loggers[name + "_desired"] = LogVectorOutput(src_port, b, log_period)
            h.loggers[name + "_torque"] = LogVectorOutput(zoh.get_output_port(), b, log_period)
    if log_period:
        h.loggers["ball"] = LogVectorOutput(plant.get_state_output_port(plant.GetModelInstanceByName("ball")), b,
                                            log_period)
    diagram = b.Build()
    sim = make_simulator(diagram, simulator_config or SIMULATOR_CONFIG)
    set_start_state(h, sim.get_mutable_context(), rest, contact)
    sim.Initialize()
    return sim, h


def set_start_state(h: _Handles, root_context: Context, rest: ArrayLike, contact: BallContact) -> None:
    """Both robots at ``rest``, the ball resting in the thrower's box."""
    plant = h.plant
    ctx = plant.GetMyMutableContextFromRoot(root_context)
    for inst in (h.catcher, h.thrower):
        plant.SetPositions(ctx, inst, rest)
    X_WBox = plant.EvalBodyPoseInWorld(ctx, plant.GetBodyByName("box", h.thrower))
    plant.SetFreeBodyPose(ctx, h.ball, RigidTransform(X_WBox @ np.array([1e-4, 0.0, contact.radius])))


# ---- running -------------------------------------------------------------------------------
@dataclass
class ThrowCatchResult:
    """Logs at ``log_period`` in global time ``t`` (t = 0 at the start of P3): ball position and
    velocity in the plane (``ball_uw``, ``ball_velocity_uw``, 2 x n), joint positions and their
    desired values, PD torques of both robots; the final ball position in the catcher's box
    frame (``ball_in_box`` = [x, z]), the ball's speed relative to the box there, ``success``,
    ``failure`` (None on success, else ``systems.common.failures.BALL_LOST``: the plan is
    given, so a ball not at rest in the box is a lost ball; a phase that cannot be planned
    raises in ``plan_throw_and_catch``), ``reason`` (None on success) and timing (``wall_time`` [s] of the
    simulation alone, ``real_time_factor``: metadata, never used in a decision)."""

    plan: ThrowCatchPlan
    t: np.ndarray
    ball_uw: np.ndarray
    ball_velocity_uw: np.ndarray
    catcher_q: np.ndarray
    catcher_q_desired: np.ndarray
    catcher_tau: np.ndarray
    thrower_q: np.ndarray
    thrower_q_desired: np.ndarray
    thrower_tau: np.ndarray
    ball_in_box: np.ndarray
    ball_speed_in_box: float
    success: bool
    failure: str | None
    reason: str | None
    wall_time: float
    real_time_factor: float


def ball_in_catcher_box(h: _Handles, root_context: Context, contact: BallContact,
                        q3_max: float = TABLE_I["q3_max"]) -> tuple[np.ndarray, float, bool]:
    """Ball centre [x, z] in the catcher's box frame, its speed relative to the box point there,
    and whether it rests in the box: centre over the plate and within 2 mm of the resting height
    r (in contact with the bottom; a ball in a resting box may still roll slowly between the
    walls, since point contact has no rolling resistance)."""
    pl = h.plant
    ctx = pl.GetMyContextFromRoot(root_context)
    box = pl.GetBodyByName("box", h.catcher)
    X = pl.EvalBodyPoseInWorld(ctx, box)
    V = pl.EvalBodySpatialVelocityInWorld(ctx, box)
    p, v = h.ball_position_velocity(root_context)
    p_B = X.inverse() @ p
    v_point = V.translational() + np.cross(V.rotational(), p - X.translation())
    speed = float(np.linalg.norm(v - v_point))
    r = contact.radius
    rests = bool(-r <= p_B[0] <= q3_max + r and abs(p_B[2] - r) <= 2e-3)
    return p_B[[0, 2]], speed, rests


def run_throw_and_catch(*, plan: ThrowCatchPlan | None = None, calibrate: bool = True,
                        contact: BallContact = BallContact(), wall_height: float = LOW_EDGE,
                        log_period: float = 1e-3, release_perturbation: Sequence[float] | None = None,
                        simulator_config: SimulatorSettings = SIMULATOR_CONFIG) -> ThrowCatchResult:
    """Simulate the whole throw, flight and catch (module docstring). ``release_perturbation``
    = (d_alpha [rad], d_speed_rel) turns and scales the ball's velocity 10 ms after release
    (uncertainty U1 of the full Monte-Carlo route); ``simulator_config`` the simulator of the run
    (``SIMULATOR_CONFIG``; the diagram is discrete, so only its real-time rate and publishing act)."""
    contact.validate()
    require_positive("log_period", log_period)
    if not wall_height >= 0:
        raise ValueError(f"wall_height = {wall_height!r} must be >= 0 [m]")
    plan = plan or plan_throw_and_catch(calibrate=calibrate, contact=contact)
    sim, h = _build(plan.u_T, plan.thrower_desired, plan.catcher_desired, contact, wall_height, plan.t_start,
                    REST_POSITION, log_period=log_period, simulator_config=simulator_config)
    t0 = time.perf_counter()
    if release_perturbation is not None:
        d_alpha, d_speed = (float(x) for x in release_perturbation)
        sim.AdvanceTo(plan.t_r + 0.01 - plan.t_start)
        ctx = h.plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        v = h.plant.EvalBodySpatialVelocityInWorld(ctx, h.ball)
        R = RotationMatrix.MakeYRotation(-d_alpha)     # turns x towards z by d_alpha
        h.plant.SetFreeBodySpatialVelocity(ctx, h.ball, SpatialVelocity(v.rotational(),
                                                                         (1 + d_speed) * (R @ v.translational())))
    sim.AdvanceTo(plan.t_end - plan.t_start)
    wall = time.perf_counter() - t0
    p_B, speed, rests = ball_in_catcher_box(h, sim.get_context(), contact)
    logs = {k: lg.FindLog(sim.get_context()) for k, lg in h.loggers.items()}
    ball = logs["ball"].data()
    return ThrowCatchResult(
        plan=plan, t=logs["ball"].sample_times() + plan.t_start, ball_uw=ball[[4, 6]], ball_velocity_uw=ball[[10, 12]],
        catcher_q=logs["catcher"].data()[:2], catcher_q_desired=logs["catcher_desired"].data()[:2],
        catcher_tau=logs["catcher_torque"].data(), thrower_q=logs["thrower"].data()[:2],
        thrower_q_desired=logs["thrower_desired"].data()[:2], thrower_tau=logs["thrower_torque"].data(),
        ball_in_box=p_B, ball_speed_in_box=speed, success=rests, failure=None if rests else BALL_LOST,
        reason=None if rests else (f"the ball is not at rest in the box at the end: at {np.round(1e3 * p_B, 1).tolist()} mm "
                                 f"in the box frame, {speed:.3f} m/s relative to the box"), wall_time=wall,
        real_time_factor=(plan.t_end - plan.t_start) / wall)


@dataclass(frozen=True)
class ThrowAndCatchScenario:
    """The throw-and-catch run of the CLI ``throw-and-catch``.

    Attributes:
        calibrate: plan the catch for the path measured in a throw-only run (the paper's
            one-off calibration) instead of the nominal Table I path.
        contact: the ball and its contact.
        wall_height: height of the catcher box's walls [m], >= 0.
        simulator_config: the simulator of the run (the diagram is discrete, its step
            ``contact.time_step``: only the real-time rate and publishing act).
    """

    calibrate: bool = True
    contact: BallContact = BallContact()
    wall_height: float = LOW_EDGE
    simulator_config: SimulatorSettings = SIMULATOR_CONFIG

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("ThrowAndCatchScenario.wall_height", self.wall_height, 0.0, None)

    def run(self) -> ThrowCatchResult:
        return run_throw_and_catch(calibrate=self.calibrate, contact=self.contact, wall_height=self.wall_height,
                                   simulator_config=self.simulator_config)
