"""Free 6-DoF dribbling ball with floor and finger contact, Sec. II-B, eqs. (4)-(17) of
Haddadin et al. (T-RO 2018).

``Ball6DParams`` holds the ball alone (mass, radius, gravity, inertia); the contact laws and
their parameters live in ``systems.dribbling.contact`` and are shared with the observers.
``cylindrical_coordinates`` is (5).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import Context, ContinuousState, LeafSystem, ValueProducer

from systems.common.poses import POSE_SIZE
from systems.common.validation import check_fields, require_positive, require_range
from systems.dribbling.contact import (
    ContactParams,
    PlateParams,
    finger_penetration,
    finger_stiffness,
    hunt_crossley_force,
    lugre_tangential_scale,
    plate_penetration,
)
from systems.dribbling.hand_kinematics import BodyFrameKinematics


@dataclass(frozen=True)
class Ball6DParams:
    """The free ball of (4).

    Attributes:
        m_B: ball mass [kg] (paper gives none; FIBA size-7 ball, 0.6 kg).
        r_B: ball radius [m] (0.121 m, size 7).
        g: gravity [m/s^2], > 0.
        inertia_factor: I_B / (m_B r_B^2) [1], in (0, 1]; 2/3 for a thin spherical shell (a
            basketball), the diagonal inertia of (4).
    """

    m_B: float = 0.6
    r_B: float = 0.121
    g: float = 9.81
    inertia_factor: float = 2.0 / 3.0

    def __post_init__(self):
        check_fields(self)
        self.validate()

    def validate(self) -> None:
        require_positive("Ball6DParams.m_B", self.m_B)
        require_positive("Ball6DParams.r_B", self.r_B)
        require_positive("Ball6DParams.g", self.g)
        require_range("Ball6DParams.inertia_factor", self.inertia_factor, 0.0, 1.0, lo_open=True)

    @property
    def inertia(self) -> float:
        """I_B = inertia_factor m_B r_B^2 [kg m^2]."""
        return self.inertia_factor * self.m_B * self.r_B ** 2

    def with_(self, **changes: Any) -> Ball6DParams:
        """A copy with some fields replaced (validated)."""
        return replace(self, **changes)


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False     # shared by every context: read-only
#: Layout of ``Ball6D``'s state and ``ball_state`` output.
BALL6D_STATE_SIZE = 13  # [x_B (3), xi_B (4, w x y z), xdot_B (3), omega_B (3)] in {W}


def cylindrical_coordinates(x_B: ArrayLike) -> np.ndarray:
    """(5): [phi_B, d_B, z_B] = [atan2(-x_B, y_B), sqrt(x_B^2 + y_B^2), z_B], vectorised over rows."""
    x_B = np.asarray(x_B, float)
    return np.stack([np.arctan2(-x_B[..., 0], x_B[..., 1]), np.hypot(x_B[..., 0], x_B[..., 1]),
                     x_B[..., 2]], axis=-1)


class Ball6D(LeafSystem):
    """Free 6-DoF ball (4) with floor contact (6)-(12) and elastic-hand contact (13)-(17), or
    with a rigid plate hand (``plate=PlateParams()``, ``systems.dribbling.contact``).

    .. pydrake_system::

        name: Ball6D
        input_ports:
        - hand_pose
        - hand_spatial_velocity
        output_ports:
        - ball_state
        - contact_wrench_EE
        - contact_flags
        - ball_cylindrical

    The contact laws live in ``systems.dribbling.contact`` (shared with the observers). The
    ball is a thin spherical shell, I_B = (2/3) m_B r_B^2 (a basketball, ``Ball6DParams.inertia_factor``), diagonal as in (4).

    Input ports:
        ``hand_pose`` (12): p_WE (3), R_WE column-major (9) of the end-effector frame {EE}.
        ``hand_spatial_velocity`` (6): [omega_WE, v_WE] of the {EE} origin in {W} (Drake's
            SpatialVelocity order, rotational first).
    Output ports:
        ``ball_state`` (13): [x_B, xi_B (unit quaternion w x y z), xdot_B, omega_B] in {W}.
        ``contact_wrench_EE`` (6): wrench the ball exerts on the hand, force first
            [F, M], moment about the {EE} origin, expressed in {EE} (EE_F_ext of Sec. II-B3;
            the ball pushes the hand along -x_EE).
        ``contact_flags`` (2): [floor contact (6), hand contact (13)] as 0/1.
        ``ball_cylindrical`` (3): (5) [phi_B, d_B, z_B].
    State (continuous, 15): the 13 of ``ball_state`` (quaternion unnormalised in the state;
    a stabilising term lambda (1 - |xi|^2) xi, lambda = 10 1/s, keeps it on the unit sphere)
    and the LuGre slips [s_floor, s_hand] of (8).

    The hand wrench acts at the contact point projected on the undeflected finger plane,
    r_C = (delta_x, y_B, z_B) of {EE}, as the observer's solidification (64) assumes; the ball's
    friction acts at its surface point, a distance d (the finger's deflection) away, so the
    moment d e_x x F_t is not transmitted to the hand (F_t is small in the cycle).

    With ``plate`` the hand is the rigid disk of ``PlateParams`` in the plane x_EE = delta_x
    (Hunt-Crossley normal force, the hand's LuGre friction); ``contact.finger`` is then unused.

    Contact onsets are not localised by witness functions: the forces are continuous in the
    state (Hunt-Crossley and the finger spring start at zero), so error control handles the
    kinks; set the simulator accuracy accordingly (``make_simulator``).

    A hand that is a body of a MultibodyPlant: ``ArmBall6D`` (the same ball, its hand read from
    the plant's state and the contact force applied back to the body).
    """

    QUAT_STABILISATION = 10.0

    def __init__(self, params: Ball6DParams = Ball6DParams(), contact: ContactParams | None = None, *,
                 plate: PlateParams | None = None):
        super().__init__()
        self._init_model(params, contact, plate)
        self._pose_port = self.DeclareVectorInputPort("hand_pose", POSE_SIZE)
        self._vel_port = self.DeclareVectorInputPort("hand_spatial_velocity", 6)
        self._init_outputs({self._pose_port.ticket(), self._vel_port.ticket()})

    def _init_model(self, params, contact, plate):
        if not isinstance(params, Ball6DParams):
            raise ValueError(f"params must be a Ball6DParams, got {type(params).__name__}")
        contact = ContactParams() if contact is None else contact
        if not isinstance(contact, ContactParams):
            raise ValueError(f"contact must be a ContactParams, got {type(contact).__name__}")
        if plate is not None and not isinstance(plate, PlateParams):
            raise ValueError(f"plate = {plate!r} must be a PlateParams or None")
        self.params, self.contact, self.plate = params, contact, plate
        self._r = params.r_B
        self._g, self._inv_m, self._inv_I = params.g, 1.0 / params.m_B, 1.0 / params.inertia
        self.DeclareContinuousState(BALL6D_STATE_SIZE + 2)

    def _init_outputs(self, hand_tickets):
        # one evaluation of the contact laws per change of state or hand, shared by the
        # derivatives and every output (the plant evaluates the hand force at each of its stages)
        self._terms_cache = self.DeclareCacheEntry(
            "contact_terms", ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc_terms),
            {self.xc_ticket(), *hand_tickets})
        self.DeclareVectorOutputPort("ball_state", BALL6D_STATE_SIZE, self._calc_state,
                                     prerequisites_of_calc={self.xc_ticket()})
        # the contact outputs depend on what the contact terms depend on (not on time)
        self.DeclareVectorOutputPort("contact_wrench_EE", 6, self._calc_wrench,
                                     prerequisites_of_calc={self._terms_cache.ticket()})
        self.DeclareVectorOutputPort("contact_flags", 2, self._calc_flags,
                                     prerequisites_of_calc={self._terms_cache.ticket()})
        self.DeclareVectorOutputPort("ball_cylindrical", 3, self._calc_cyl, prerequisites_of_calc={self.xc_ticket()})

    def _hand(self, context) -> tuple:
        """(pose, twist) of the hand at the context, as lists of floats."""
        return self._pose_port.Eval(context).tolist(), self._vel_port.Eval(context).tolist()

    # ---- contact evaluation (one place for derivatives and outputs) ---------------------------
    def contact_terms(self, x: ArrayLike, hand_pose: ArrayLike, hand_velocity: ArrayLike) -> dict[str, Any]:
        """Forces of (6)-(17) for ball state ``x`` (15) and hand pose/velocity; see the class doc.

        Returns a dict with ``force_W``, ``torque_W`` (on the ball), ``sdot`` (2), ``flags`` (2),
        ``wrench_EE`` (on the hand), ``hand_force_W``, ``contact_point_W`` and
        ``contact_point_EE`` (r_C); the arrays of ``_contact`` (the cached per-stage route).
        """
        c = self._contact(np.asarray(x, float).tolist(), np.asarray(hand_pose, float).tolist(),
                          np.asarray(hand_velocity, float).tolist())
        return dict(force_W=np.array(c[0:3]), torque_W=np.array(c[3:6]), sdot=np.array(c[6:8]),
                    flags=np.array(c[8:10]), wrench_EE=np.array(c[10:16]), hand_force_W=np.array(c[16:19]),
                    contact_point_W=np.array(c[19:22]), contact_point_EE=np.array(c[22:25]))

    def _contact(self, x, P, V) -> tuple:
        """(6)-(17) in scalar arithmetic (it runs at every integrator stage; 3-vector numpy
        costs several times the arithmetic): ``x`` the 15 state values, ``P`` the 12 pose
        values (p_WE, R_WE column-major), ``V`` the 6 twist values [w_E, v_E], all Python
        floats. Returns the 25-tuple (force_W 3, torque_W 3, sdot 2, flags 2, wrench_EE 6,
        hand_force_W 3, contact_point_W 3, contact_point_EE 3)."""
        cp = self.contact
        r = self._r
        px, py, pz, _, _, _, _, vx, vy, vz, wx, wy, wz, s_floor, s_hand = x
        fx = fy = fz = tx = ty = tz = 0.0
        floor_flag = hand_flag = 0.0
        # Floor (6)-(12)
        delta = r - pz
        if delta > 0.0:
            fn = hunt_crossley_force(delta, -vz, cp.floor)
            # material velocity of the contact point (12): xdot + omega x (0, 0, -r), tangential part
            vrx, vry = vx - r * wy, vy + r * wx
            c, sdot_f = lugre_tangential_scale(s_floor, math.sqrt(vrx * vrx + vry * vry), fn, cp.floor_friction)
            ftx, fty = c * vrx, c * vry
            fx, fy, fz = ftx, fty, fn
            tx, ty = r * fty, -r * ftx     # (0, 0, -r) x (ftx, fty, 0)
            floor_flag = 1.0
        else:
            sdot_f = -cp.floor_friction.sigma_0 * s_floor  # slip relaxes out of contact
        # Hand (13)-(17)
        ox, oy, oz, r00, r10, r20, r01, r11, r21, r02, r12, r22 = P
        dx, dy, dz = px - ox, py - oy, pz - oz
        xe = r00 * dx + r10 * dy + r20 * dz   # p_EB = R_WE^T (x_B - p_WE)
        ye = r01 * dx + r11 * dy + r21 * dz
        ze = r02 * dx + r12 * dy + r22 * dz
        if self.plate is None:
            dxp = cp.finger.delta_x
            d, z_F = finger_penetration(xe, ye, ze, cp.finger, r)
        else:
            dxp = self.plate.delta_x
            d = plate_penetration(xe, ye, ze, self.plate, r)
        # contact point r_C = (delta_x, y_E, z_E) on the plane, in {W} relative to p_WE: R r_C
        qx = r00 * dxp + r01 * ye + r02 * ze
        qy = r10 * dxp + r11 * ye + r12 * ze
        qz = r20 * dxp + r21 * ye + r22 * ze
        wrench = (0.0,) * 6
        hfx = hfy = hfz = 0.0
        if d > 0.0:
            nx, ny, nz = r00, r10, r20     # palm normal x_EE in {W}
            awx, awy, awz, avx, avy, avz = V
            # hand material velocity at the contact point: v_E + w_E x (R r_C)
            hx = avx + awy * qz - awz * qy
            hy = avy + awz * qx - awx * qz
            hz = avz + awx * qy - awy * qx
            if self.plate is None:
                fn = finger_stiffness(z_F, cp.finger) * d   # (14), (17)
            else:   # Hunt-Crossley (7) on the rigid plate, ddot = -n . (v_B - v_hand(r_C))
                fn = hunt_crossley_force(d, -(nx * (vx - hx) + ny * (vy - hy) + nz * (vz - hz)), self.plate.contact)
            # ball material velocity at its surface point r_bp = -r n: xdot + omega x r_bp
            bx = vx - r * (wy * nz - wz * ny)
            by = vy - r * (wz * nx - wx * nz)
            bz = vz - r * (wx * ny - wy * nx)
            ux, uy, uz = bx - hx, by - hy, bz - hz
            un = ux * nx + uy * ny + uz * nz
            ux, uy, uz = ux - un * nx, uy - un * ny, uz - un * nz     # tangential relative velocity
            c, sdot_h = lugre_tangential_scale(s_hand, math.sqrt(ux * ux + uy * uy + uz * uz), fn, cp.hand_friction)
            ftx, fty, ftz = c * ux, c * uy, c * uz
            bfx, bfy, bfz = fn * nx + ftx, fn * ny + fty, fn * nz + ftz
            fx, fy, fz = fx + bfx, fy + bfy, fz + bfz
            # torque of the friction at r_bp = -r n: -r n x f_t
            tx -= r * (ny * ftz - nz * fty)
            ty -= r * (nz * ftx - nx * ftz)
            tz -= r * (nx * fty - ny * ftx)
            hfx, hfy, hfz = -bfx, -bfy, -bfz
            ex = r00 * hfx + r10 * hfy + r20 * hfz   # R_WE^T f
            ey = r01 * hfx + r11 * hfy + r21 * hfz
            ez = r02 * hfx + r12 * hfy + r22 * hfz
            wrench = (ex, ey, ez, ye * ez - ze * ey, ze * ex - dxp * ez, dxp * ey - ye * ex)   # [f; r_C x f]
            hand_flag = 1.0
        else:
            sdot_h = -cp.hand_friction.sigma_0 * s_hand
        return (fx, fy, fz, tx, ty, tz, sdot_f, sdot_h, floor_flag, hand_flag) + wrench + (
            hfx, hfy, hfz, ox + qx, oy + qy, oz + qz, dxp, ye, ze)

    def _calc_terms(self, context, value):
        pose, twist = self._hand(context)
        value.set_value(self._contact(context.get_continuous_state_vector().CopyToVector().tolist(), pose, twist))

    def _terms(self, context) -> tuple:
        """``_contact`` of the context's state and inputs (cached)."""
        return self._terms_cache.Eval(context)

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        x = context.get_continuous_state_vector().CopyToVector().tolist()
        c = self._terms_cache.Eval(context)
        qw, qx, qy, qz = x[3:7]
        vx, vy, vz, wx, wy, wz = x[7:13]
        k = self.QUAT_STABILISATION * (1.0 - (qw * qw + qx * qx + qy * qy + qz * qz))
        # (4): xi_dot = 1/2 [0, omega] (x) xi (omega in {W}), plus the stabilising term
        xi_dot = (-0.5 * (wx * qx + wy * qy + wz * qz) + k * qw,
                  0.5 * (qw * wx + wy * qz - wz * qy) + k * qx,
                  0.5 * (qw * wy + wz * qx - wx * qz) + k * qy,
                  0.5 * (qw * wz + wx * qy - wy * qx) + k * qz)
        im, iI = self._inv_m, self._inv_I
        derivatives.get_mutable_vector().SetFromVector(np.array(
            (vx, vy, vz) + xi_dot + (c[0] * im, c[1] * im, c[2] * im - self._g,   # (4)
                                     c[3] * iI, c[4] * iI, c[5] * iI, c[6], c[7])))  # I_B = I 1: no gyroscopic term

    # ---- outputs ---------------------------------------------------------------------------
    def _calc_state(self, context, output):
        x = context.get_continuous_state_vector().CopyToVector()[:BALL6D_STATE_SIZE]
        x[3:7] /= np.linalg.norm(x[3:7])
        output.SetFromVector(x)

    def _calc_wrench(self, context, output):
        output.SetFromVector(np.array(self._terms_cache.Eval(context)[10:16]))

    def _calc_flags(self, context, output):
        output.SetFromVector(np.array(self._terms_cache.Eval(context)[8:10]))

    def _calc_cyl(self, context, output):
        output.SetFromVector(cylindrical_coordinates(context.get_continuous_state_vector().CopyToVector()[:3]))

    # ---- convenience -----------------------------------------------------------------------
    def set_ball_state(self, context: Context, position: ArrayLike, velocity: ArrayLike = (0.0, 0.0, 0.0),
                       omega: ArrayLike = (0.0, 0.0, 0.0), quaternion: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> None:
        """Set the ball's state (slips zero); rejects non-finite values and a ball below the floor."""
        parts = [np.asarray(v, float).ravel() for v in (position, quaternion, velocity, omega)]
        for name, v, n in zip(("position", "quaternion", "velocity", "omega"), parts, (3, 4, 3, 3)):
            if v.size != n or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} = {v.tolist()!r} must be {n} finite values")
        if parts[0][2] < 0.0:
            raise ValueError(f"position z = {parts[0][2]!r} is below the floor; valid range [0, inf)")
        q = parts[1] / np.linalg.norm(parts[1])
        context.SetContinuousState(np.concatenate([parts[0], q, parts[2], parts[3], [0.0, 0.0]]))


class ArmBall6D(Ball6D):
    """``Ball6D`` dribbled by an arm: the hand {EE} is a frame on a body of a MultibodyPlant,
    read from the plant's state, and the contact force acts back on that body.

    .. pydrake_system::

        name: ArmBall6D
        input_ports:
        - plant_state
        output_ports:
        - ball_state
        - contact_wrench_EE
        - contact_flags
        - ball_cylindrical
        - hand_spatial_force

    Args:
        hand: ``BodyFrameKinematics(plant, body, X_BodyEE)`` of the hand frame {EE}.
        params, contact, plate: as ``Ball6D``.

    Input ``plant_state``: the plant's ``get_state_output_port()``. Outputs: those of ``Ball6D``
    and ``hand_spatial_force`` (abstract): the contact force on the hand as an
    ``ExternallyAppliedSpatialForce`` on ``hand.body`` at the contact point r_C, for the plant's
    applied-spatial-force input. The plant evaluates that force at every integrator stage; the
    hand kinematics are computed inside the contact cache (``BodyFrameKinematics``), which
    saves the three callbacks and four port evaluations of a separate kinematics system per
    stage (docs/benchmarks.md). Its private plant context is set in full from ``plant_state``
    before each read, so no result depends on the order of evaluations (``BodyFrameKinematics``).
    """

    def __init__(self, hand: BodyFrameKinematics, params: Ball6DParams = Ball6DParams(),
                 contact: ContactParams | None = None, *, plate: PlateParams | None = None):
        LeafSystem.__init__(self)
        if not isinstance(hand, BodyFrameKinematics):
            raise ValueError(f"hand = {hand!r} must be a BodyFrameKinematics (plant, body, X_BodyEE)")
        self._init_model(params, contact, plate)
        self.hand = hand
        self._state_port = self.DeclareVectorInputPort("plant_state", hand.num_states)
        self._init_outputs({self._state_port.ticket()})
        X_BE = hand.X_BodyEE
        self._R_BE, self._p_BE = X_BE.rotation().matrix(), X_BE.translation()
        self._X_BE_identity = X_BE.IsExactlyIdentity()
        self._body_index = hand.body.index()
        self.DeclareAbstractOutputPort(
            "hand_spatial_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_force, prerequisites_of_calc={self._terms_cache.ticket()})

    def _hand(self, context) -> tuple:
        return self.hand(self._state_port.Eval(context))

    def _calc_spatial_force(self, context, output):
        c = self._terms_cache.Eval(context)
        # a new force per evaluation (a prebuilt one refilled here would be state on ``self``)
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body_index
        # contact point in the body frame: X_BE * r_C
        r_C = np.array(c[22:25])
        f.p_BoBq_B = r_C if self._X_BE_identity else self._R_BE @ r_C + self._p_BE
        f.F_Bq_W = SpatialForce(_ZERO3, np.array(c[16:19]))
        output.set_value([f])
