"""The catching box of the 3-D arm catch: a square open box welded to the LWR's hand body.

Schill and Buss (T-RO 2018) catch with a nonactuated box end-effector (Sec. VI-A, Fig. 18); the
ball bounces in it with restitution rho and, when the box's normal acceleration relative to the
ball stays in [gamma_min, gamma_max] during P3, comes to rest within the Zeno time bound (27).
Table I gives rho = 0.35, the ball radius r = 0.015 m and, for the planar robot, a landing range
q3_max = 0.015 m along the box and a box height h_max = 0.005 m.

Box size (our choice, larger than Table I's): Table I's 15 mm landing range is the spread of a
repeatable *robot* throw caught in a known vertical plane. In 3-D the ball lands anywhere in a
patch of the box bottom whose size is set by the in-flight estimate of the catch point (3 mm
stereo noise gives a predicted catch point uncertain by several mm, a 3-sigma patch of 1-2 cm
in each tangential direction) plus the tracking error of the flexible-joint arm under joint
impedance (mm to cm at the P3 speeds). ``inner_size`` = 0.10 m (square bottom) leaves the ball's
centre +-0.035 m of play in both tangential directions. The walls are 0.05 m high (3.3 r), ten
times Table I's h_max: the paper's robot moves its box at nearly the ball's speed in P3 (it
turns at up to 6.5 rad/s, Table I), so the ball lands at 0.68 m/s relative to the box; the LWR's
joints turn at 1.96-3.93 rad/s (datasheet), about 2-2.5 m/s at the box, against the ball's
4.9 m/s arrival, so the ball lands at 2.5-4 m/s relative to the box. By Corollary 1 (24) the first
rebound then rises (rho nu)^2 / (2 gamma_min) = 16-28 mm at gamma_min = 35 m/s^2 (Table II's
upper gamma less Table I's delta_gamma) for nu = 3-4 m/s: walls of 0.05 m hold it (the ball's
centre, at r above the bottom, stays below their top). The throw-and-catch diagram also found
that with Table I's 5 mm walls a ball that lands off-centre rolls out during P3/P4.

Frames: B is the box frame, origin at the centre of the inner bottom surface, z the bottom's
normal pointing out of the box's opening, x and y along the walls. The box is welded to the
hand body H of ``urdf/lwr3_7dof.urdf`` (``body`` = "hand": the end-effector frame {EE}, whose
x axis is the tool axis, pointing away from the flange) at ``X_HB``: by default B's z along H's x
(the box opens along the tool axis), the bottom's inner surface ``position_in_body`` = 0.026 m
beyond the hand origin (in front of the hand's 6 mm mounting plate at x = 0.02 m, plus the
bottom's 3 mm). A ball resting on the bottom has its centre at z_B = ``ball_radius``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.common.value import AbstractValue
from pydrake.geometry import Box as BoxShape
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import RigidBody, SpatialInertia
from pydrake.systems.framework import Context, ContinuousState, LeafSystem, ValueProducer

from systems.catching.ballistic3d import GRAVITY
from systems.catching.robot import TABLE_I
from systems.common.poses import POSE_SIZE
from systems.common.validation import check_fields, require_positive, require_range, require_vector
from systems.dribbling.hand_kinematics import BodyFrameKinematics

#: The LWR body the box is welded to (``urdf/lwr3_7dof.urdf``: the hand behind the wrist sensor).
BOX_BODY = "hand"


@dataclass(frozen=True)
class CatchBox3D:
    """Geometry, restitution and mounting of the catching box (module docstring).

    Attributes:
        inner_size: inner side length of the square bottom [m], > 2 ball_radius (default 0.10:
            larger than Table I's 0.015 m landing range; the module docstring says why).
        wall_height: height of the walls above the inner bottom surface [m], > 0 (default 0.05:
            ten times Table I's h_max, for the LWR's slower box; the module docstring says why).
        rho: coefficient of restitution of the ball on the box, in (0, 1) (Table I: 0.35).
        ball_radius: radius of the ball [m], > 0 (Table I: 0.015).
        thickness: thickness of the bottom and the walls [m], > 0.
        mass: mass of the box [kg], > 0 (a 3 mm aluminium box of this size: about 0.15 kg).
        body: name of the LWR body the box is welded to (default "hand").
        position_in_body: the box frame's origin (centre of the inner bottom surface) in the body
            frame [m].
        rpy_in_body: roll, pitch, yaw [rad] of the box frame in the body frame (default
            (0, pi/2, 0): the box's normal z_B along the hand's tool axis x_H).
        name: name of the box (its body and geometry names start with it).
    """

    inner_size: float = 0.10
    wall_height: float = 0.05
    rho: float = TABLE_I["rho"]
    ball_radius: float = TABLE_I["r"]
    thickness: float = 0.003
    mass: float = 0.15
    body: str = BOX_BODY
    position_in_body: tuple[float, float, float] = (0.026, 0.0, 0.0)
    rpy_in_body: tuple[float, float, float] = (0.0, math.pi / 2, 0.0)
    name: str = "catch_box"

    def __post_init__(self) -> None:
        check_fields(self)
        for f in ("wall_height", "ball_radius", "thickness", "mass"):
            require_positive(f"CatchBox3D.{f}", getattr(self, f))
        require_range("CatchBox3D.inner_size", self.inner_size, 2.0 * self.ball_radius, None, lo_open=True,
                      lo_name="2 ball_radius")
        require_range("CatchBox3D.rho", self.rho, 0.0, 1.0, lo_open=True, hi_open=True)
        require_vector("CatchBox3D.position_in_body", self.position_in_body, 3)
        require_vector("CatchBox3D.rpy_in_body", self.rpy_in_body, 3)
        if not self.body:
            raise ValueError(f"CatchBox3D.body = {self.body!r} must name a body of the arm")
        if not self.name:
            raise ValueError(f"CatchBox3D.name = {self.name!r} must be a non-empty string")

    # ---- derived geometry --------------------------------------------------------------------
    @property
    def play(self) -> float:
        """Half the square the ball's centre can take on the bottom: inner_size / 2 - ball_radius [m]."""
        return 0.5 * self.inner_size - self.ball_radius

    def X_HB(self) -> RigidTransform:
        """Pose of the box frame B in the frame of ``body``."""
        return RigidTransform(RollPitchYaw(np.asarray(self.rpy_in_body)), np.asarray(self.position_in_body))

    def normal_in_body(self) -> NDArray[np.float64]:
        """The box's opening normal z_B in the body frame."""
        out: NDArray[np.float64] = self.X_HB().rotation().matrix()[:, 2].copy()
        return out

    def ball_in_box(self, p_B: ArrayLike, *, tol: float = 0.0) -> bool:
        """Whether a ball centre at ``p_B`` (box frame) lies within the inner volume: over the
        bottom with the ball clear of the walls (|x|, |y| <= play + tol) and between the bottom
        (z >= ball_radius - tol) and the top of the walls (z <= wall_height)."""
        p = np.asarray(p_B, float).reshape(3)
        return bool(abs(p[0]) <= self.play + tol and abs(p[1]) <= self.play + tol
                    and self.ball_radius - tol <= p[2] <= self.wall_height)

    def collision_boxes(self) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float]]]:
        """The box's solid parts as (name, size (3), centre in B (3)): the bottom and four walls,
        each ``thickness`` thick, the walls standing on the bottom's rim (outer size
        inner_size + 2 thickness)."""
        s, t, h = self.inner_size, self.thickness, self.wall_height
        outer = s + 2.0 * t
        parts = [(f"{self.name}_bottom", (outer, outer, t), (0.0, 0.0, -0.5 * t))]
        off = 0.5 * (s + t)
        parts += [(f"{self.name}_wall_xp", (t, outer, h), (off, 0.0, 0.5 * h)),
                  (f"{self.name}_wall_xn", (t, outer, h), (-off, 0.0, 0.5 * h)),
                  (f"{self.name}_wall_yp", (s, t, h), (0.0, off, 0.5 * h)),
                  (f"{self.name}_wall_yn", (s, t, h), (0.0, -off, 0.5 * h))]
        return parts


def add_catch_box(plant: MultibodyPlant, box: CatchBox3D = CatchBox3D()) -> RigidBody:
    """Weld the box to ``box.body`` of ``plant`` (before ``Finalize``): a rigid body named
    ``box.name`` whose body frame is the box frame B at ``X_HB``, with the box's mass spread over
    its five parts in proportion to their volumes (bottom and walls as solid plates), and, when
    the plant has a SceneGraph, the parts as visual geometry. No collision geometry: the ball
    contact is computed by ``BoxBall3D`` / ``ArmBoxBall3D``. Returns the box body."""
    if not isinstance(box, CatchBox3D):
        raise ValueError(f"box = {box!r} must be a CatchBox3D")
    if not plant.HasBodyNamed(box.body):
        raise ValueError(f"CatchBox3D.body = {box.body!r} is not a body of the plant")
    parts = box.collision_boxes()
    volumes = np.array([np.prod(size) for _, size, _ in parts])
    inertia = SpatialInertia.Zero()
    for (_, size, centre), vol in zip(parts, volumes):
        part = SpatialInertia.SolidBoxWithMass(float(box.mass * vol / volumes.sum()), *size)
        inertia += part.Shift(-np.asarray(centre))     # about B's origin
    parent = plant.GetBodyByName(box.body)
    body = plant.AddRigidBody(box.name, parent.model_instance(), inertia)
    plant.WeldFrames(parent.body_frame(), body.body_frame(), box.X_HB())
    if plant.geometry_source_is_registered():
        for name, size, centre in parts:
            plant.RegisterVisualGeometry(body, RigidTransform(np.asarray(centre)), BoxShape(*size), name,
                                         np.array([0.85, 0.55, 0.2, 0.6]))
    return body


# ==== the ball and its contact with the box ======================================================

def restitution_damping_ratio(rho: float) -> float:
    """Damping ratio zeta of the linear spring-dashpot contact whose restitution is ``rho``:
    a ball of mass m on a spring k and dashpot c = 2 zeta sqrt(k m) that touches while its
    penetration is positive leaves after half a damped period with speed ratio
    rho = exp(-pi zeta / sqrt(1 - zeta^2)), i.e. zeta = -ln(rho) / sqrt(pi^2 + ln(rho)^2),
    whatever the impact speed (the constant restitution of the paper's impact law (5))."""
    rho = require_range("rho", rho, 0.0, 1.0, lo_open=True, hi_open=True)
    lr = math.log(rho)
    return -lr / math.sqrt(math.pi ** 2 + lr ** 2)


@dataclass(frozen=True)
class BallBoxContact:
    """The ball and its compliant contact with the box (our choices; the paper has a real ball).

    The normal force on the ball of each touching part is the linear spring-dashpot
    f_n = k delta + c delta_dot (delta the penetration, c = 2 zeta sqrt(k m) with zeta from the
    box's rho, ``restitution_damping_ratio``): its restitution is rho at every impact speed, as
    in the paper's impact law, whereas the Hunt-Crossley law of the planar throw-and-catch
    diagram returns 0.35 only at 0.68 m/s (0.55 at 0.3 m/s), which lengthens the Zeno time
    beyond the bound (27) that assumes a constant rho. Tangential: regularised Coulomb friction
    -mu max(f_n, 0) v_t / sqrt(|v_t|^2 + v_slip^2). The ball is a point mass with a radius (its
    spin is not modelled: the ball slides, it does not roll).

    Attributes:
        mass: the ball's mass [kg], > 0 (0.03, as in the planar throw-and-catch diagram).
        stiffness: contact stiffness k [N/m], > 0 (2e4, as in the planar diagram: a contact
            lasts pi / omega_d = 4.1 ms; the ball resting in the box sinks m g / k = 15 um).
        friction: Coulomb friction coefficient mu, >= 0.
        slip_speed: regularisation speed v_slip of the friction [m/s], > 0.
    """

    mass: float = 0.03
    stiffness: float = 2e4
    friction: float = 0.5
    slip_speed: float = 0.02

    def __post_init__(self) -> None:
        check_fields(self)
        require_positive("BallBoxContact.mass", self.mass)
        require_positive("BallBoxContact.stiffness", self.stiffness)
        require_range("BallBoxContact.friction", self.friction, 0.0, None)
        require_positive("BallBoxContact.slip_speed", self.slip_speed)

    def damping(self, rho: float) -> float:
        """The dashpot c [N s/m] of restitution ``rho``."""
        return 2.0 * restitution_damping_ratio(rho) * math.sqrt(self.stiffness * self.mass)


#: Layout of the ``ball_state`` output: [p (3), v (3)] in the world frame.
BALL_STATE_SIZE = 6


class BoxContactModel:
    """The contact law of ``BallBoxContact`` for one ``CatchBox3D``, with the parts' bounds and the
    dashpot precomputed (it is evaluated at every integrator stage; plain floats, no numpy in the
    loop: about 10 us instead of 300 us with small arrays).

    ``terms(p_W, v_W, pose, twist)`` returns the box's force on the ball (world, 3), the point of
    the box where it acts (in B, 3: the force-weighted contact point, B's origin when there is no
    contact) and the number of touching parts, for a ball at ``p_W`` with velocity ``v_W`` and
    the box frame B at ``pose`` (12, the pose layout of ``systems.common.poses``) moving with
    ``twist`` = [omega_WB; v_WB] (world). Each of the five parts (``CatchBox3D.collision_boxes``)
    is a box in B; its closest point q to the ball centre c (c clipped to the part) gives the
    penetration delta = r - |c - q| and the normal n = (c - q) / |c - q| (for a centre inside a
    part, the face of least depth)."""

    def __init__(self, box: CatchBox3D, contact: BallBoxContact) -> None:
        self.box, self.contact = box, contact
        parts = box.collision_boxes()
        self._lo = [tuple(c[i] - 0.5 * sz[i] for i in range(3)) for _, sz, c in parts]
        self._hi = [tuple(c[i] + 0.5 * sz[i] for i in range(3)) for _, sz, c in parts]
        r = box.ball_radius
        # the ball can touch the box only within this bound of B (all parts, inflated by r)
        self._near_lo = [min(lo[i] for lo in self._lo) - r for i in range(3)]
        self._near_hi = [max(hi[i] for hi in self._hi) + r for i in range(3)]
        self._r, self._k, self._c = r, contact.stiffness, contact.damping(box.rho)
        self._mu, self._vs2 = contact.friction, contact.slip_speed ** 2

    def terms(self, p_W: ArrayLike, v_W: ArrayLike, pose: ArrayLike,
              twist: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
        px, py, pz = _floats(p_W)
        P = _floats(pose)
        # R column-major: R[:, j] = P[3 + 3 j: 6 + 3 j]; c = R^T (p - p_WB)
        dx, dy, dz = px - P[0], py - P[1], pz - P[2]
        c = (P[3] * dx + P[4] * dy + P[5] * dz, P[6] * dx + P[7] * dy + P[8] * dz,
             P[9] * dx + P[10] * dy + P[11] * dz)
        nlo, nhi = self._near_lo, self._near_hi
        if not (nlo[0] < c[0] < nhi[0] and nlo[1] < c[1] < nhi[1] and nlo[2] < c[2] < nhi[2]):
            return np.zeros(3), np.zeros(3), 0
        vx, vy, vz = _floats(v_W)
        T = _floats(twist)
        r = self._r
        fx = fy = fz = 0.0
        qx = qy = qz = 0.0
        weight, touching = 0.0, 0
        for lo, hi in zip(self._lo, self._hi):
            q = [min(max(c[i], lo[i]), hi[i]) for i in range(3)]
            e = [c[i] - q[i] for i in range(3)]
            dist = math.sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
            if dist >= r:
                continue
            touching += 1
            if dist > 1e-12:
                nB = [e[i] / dist for i in range(3)]
                depth = r - dist
            else:   # the centre inside the part: push out through the nearest face
                gaps = [c[i] - lo[i] for i in range(3)] + [hi[i] - c[i] for i in range(3)]
                j = min(range(6), key=gaps.__getitem__)
                nB = [0.0, 0.0, 0.0]
                nB[j % 3] = -1.0 if j < 3 else 1.0
                depth = r + gaps[j]
            # world normal n = R nB, contact point offset from B's origin rq = R q
            n = [P[3] * nB[0] + P[6] * nB[1] + P[9] * nB[2], P[4] * nB[0] + P[7] * nB[1] + P[10] * nB[2],
                 P[5] * nB[0] + P[8] * nB[1] + P[11] * nB[2]]
            rq = [P[3] * q[0] + P[6] * q[1] + P[9] * q[2], P[4] * q[0] + P[7] * q[1] + P[10] * q[2],
                  P[5] * q[0] + P[8] * q[1] + P[11] * q[2]]
            # relative velocity of the ball and the box point: v - (v_B0 + omega x rq)
            wx, wy, wz = T[0], T[1], T[2]
            ux = vx - (T[3] + wy * rq[2] - wz * rq[1])
            uy = vy - (T[4] + wz * rq[0] - wx * rq[2])
            uz = vz - (T[5] + wx * rq[1] - wy * rq[0])
            vn = n[0] * ux + n[1] * uy + n[2] * uz
            fn = self._k * depth - self._c * vn
            tx, ty, tz = ux - vn * n[0], uy - vn * n[1], uz - vn * n[2]
            s = -self._mu * max(fn, 0.0) / math.sqrt(tx * tx + ty * ty + tz * tz + self._vs2)
            fx += fn * n[0] + s * tx
            fy += fn * n[1] + s * ty
            fz += fn * n[2] + s * tz
            wgt = abs(fn) + 1e-12
            qx += wgt * q[0]
            qy += wgt * q[1]
            qz += wgt * q[2]
            weight += wgt
        if touching == 0:
            return np.zeros(3), np.zeros(3), 0
        return np.array([fx, fy, fz]), np.array([qx / weight, qy / weight, qz / weight]), touching


def _floats(x: ArrayLike) -> list[float]:
    out: list[float] = np.asarray(x, dtype=float).ravel().tolist()
    return out


def box_contact_terms(box: CatchBox3D, contact: BallBoxContact, p_W: ArrayLike, v_W: ArrayLike,
                      pose: ArrayLike, twist: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """``BoxContactModel(box, contact).terms(p_W, v_W, pose, twist)``: the box's force on the ball,
    its point in B and the number of touching parts (see ``BoxContactModel``)."""
    return BoxContactModel(box, contact).terms(p_W, v_W, pose, twist)


class BoxBall3D(LeafSystem):
    """A ball in free flight (gravity (0, 0, -9.81)) and in contact with the catching box, whose
    pose and velocity are inputs (``box_contact_terms``, ``BallBoxContact``).

    .. pydrake_system::

        name: BoxBall3D
        input_ports:
        - box_pose
        - box_spatial_velocity
        output_ports:
        - ball_state
        - box_force
        - in_contact

    Inputs: ``box_pose`` (12): p_WB, R_WB column-major; ``box_spatial_velocity`` (6):
    [omega_WB; v_WB] of B's origin in the world. State (continuous, 6): the ball's [p, v] in the
    world. Outputs: ``ball_state`` (6) the state; ``box_force`` (6): the box's force on the ball
    (world, 3) and the point of the box where it acts (in B, 3); ``in_contact`` (1): the number of
    touching box parts.
    """

    def __init__(self, box: CatchBox3D = CatchBox3D(), contact: BallBoxContact = BallBoxContact()) -> None:
        super().__init__()
        self._init_ball(box, contact)
        self._pose_port = self.DeclareVectorInputPort("box_pose", POSE_SIZE)
        self._twist_port = self.DeclareVectorInputPort("box_spatial_velocity", 6)
        self._init_outputs({self._pose_port.ticket(), self._twist_port.ticket()})

    def _init_ball(self, box: CatchBox3D, contact: BallBoxContact) -> None:
        if not isinstance(box, CatchBox3D):
            raise ValueError(f"box = {box!r} must be a CatchBox3D")
        if not isinstance(contact, BallBoxContact):
            raise ValueError(f"contact = {contact!r} must be a BallBoxContact")
        self.box, self.contact = box, contact
        self.model = BoxContactModel(box, contact)
        self.DeclareContinuousState(BALL_STATE_SIZE)

    def _init_outputs(self, box_tickets: set) -> None:
        self._terms = self.DeclareCacheEntry(
            "contact_terms", ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc_terms),
            {self.xc_ticket(), *box_tickets})
        self.DeclareVectorOutputPort("ball_state", BALL_STATE_SIZE,
                                     lambda c, o: o.SetFromVector(c.get_continuous_state_vector().CopyToVector()),
                                     prerequisites_of_calc={self.xc_ticket()})
        deps = {self._terms.ticket()}
        self.DeclareVectorOutputPort("box_force", 6, lambda c, o: o.SetFromVector(np.concatenate(
            self._terms.Eval(c)[:2])), prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("in_contact", 1, lambda c, o: o.SetFromVector([float(self._terms.Eval(c)[2])]),
                                     prerequisites_of_calc=deps)

    def _box_kinematics(self, context: Context) -> tuple:
        return self._pose_port.Eval(context), self._twist_port.Eval(context)

    def _calc_terms(self, context: Context, value: AbstractValue) -> None:
        x = context.get_continuous_state_vector().CopyToVector().tolist()
        pose, twist = self._box_kinematics(context)
        value.set_value(self.model.terms(x[:3], x[3:], pose, twist) + (np.asarray(pose, float),))

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        x = context.get_continuous_state_vector().CopyToVector()
        force = self._terms.Eval(context)[0]
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([x[3:], GRAVITY + force / self.contact.mass]))

    def set_ball_state(self, context: Context, position: ArrayLike, velocity: ArrayLike) -> None:
        """Set the ball's position and velocity (world) in this system's ``context``."""
        p = require_vector("position", position, 3)
        v = require_vector("velocity", velocity, 3)
        context.SetContinuousState(np.concatenate([p, v]))


class ArmBoxBall3D(BoxBall3D):
    """``BoxBall3D`` with the box on a body of a MultibodyPlant (the LWR's hand): the box's pose
    and velocity are read from the plant's state and the contact force acts back on that body.

    .. pydrake_system::

        name: ArmBoxBall3D
        input_ports:
        - plant_state
        output_ports:
        - ball_state
        - box_force
        - in_contact
        - box_pose
        - hand_spatial_force

    Args:
        plant: the finalised plant that carries the box: its own body ``box.name``
            (``add_catch_box``), else the body ``box.body`` (the box frame at ``X_HB`` on it).
        box, contact: as ``BoxBall3D``.

    Input ``plant_state``: the plant's ``get_state_output_port()``. Outputs: those of
    ``BoxBall3D``, ``box_pose`` (12) and ``hand_spatial_force`` (abstract): minus the box's force on
    the ball, as an ``ExternallyAppliedSpatialForce`` on the box's body at the contact point (an
    empty list without contact), for the plant's applied-spatial-force input. The box kinematics come from a ``BodyFrameKinematics``
    (its private plant context is set in full before each read: order-independent).
    """

    def __init__(self, plant: MultibodyPlant, box: CatchBox3D = CatchBox3D(),
                 contact: BallBoxContact = BallBoxContact()) -> None:
        LeafSystem.__init__(self)
        self._init_ball(box, contact)
        if plant.HasBodyNamed(box.name):    # the box's own body (add_catch_box): its frame is B
            body, X = plant.GetBodyByName(box.name), RigidTransform()
        elif plant.HasBodyNamed(box.body):
            body, X = plant.GetBodyByName(box.body), box.X_HB()
        else:
            raise ValueError(f"CatchBox3D.body = {box.body!r} is not a body of the plant")
        self.kinematics = BodyFrameKinematics(plant, body, X)
        self._body_index = body.index()
        self._R_HB, self._p_HB = X.rotation().matrix(), X.translation()
        self._state_port = self.DeclareVectorInputPort("plant_state", self.kinematics.num_states)
        self._init_outputs({self._state_port.ticket()})
        deps = {self._terms.ticket()}
        self.DeclareVectorOutputPort("box_pose", POSE_SIZE, lambda c, o: o.SetFromVector(self._terms.Eval(c)[3]),
                                     prerequisites_of_calc=deps)
        self.DeclareAbstractOutputPort(
            "hand_spatial_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force, prerequisites_of_calc=deps)

    def _box_kinematics(self, context: Context) -> tuple:
        return self.kinematics(self._state_port.Eval(context))

    def _calc_spatial_force(self, context: Context, output: AbstractValue) -> None:
        force, point_B, touching, _ = self._terms.Eval(context)
        if not touching:
            output.set_value([])
            return
        f = ExternallyAppliedSpatialForce()     # a new one per evaluation (no state on self)
        f.body_index = self._body_index
        f.p_BoBq_B = self._R_HB @ point_B + self._p_HB
        f.F_Bq_W = SpatialForce(np.zeros(3), -force)
        output.set_value([f])
