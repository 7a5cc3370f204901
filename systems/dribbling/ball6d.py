"""Free 6-DoF dribbling ball with floor and finger contact, Sec. II-B, eqs. (4)-(17) of
Haddadin et al. (T-RO 2018).

``Ball6DParams`` holds the ball alone (mass, radius, gravity, inertia); the contact laws and
their parameters live in ``systems.dribbling.contact`` and are shared with the observers.
``cylindrical_coordinates`` is (5).
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem, ValueProducer

from systems.common.poses import POSE_SIZE, pose_from_vector
from systems.common.validation import require_positive, require_range
from systems.common.vec3 import cross
from systems.dribbling.contact import (
    ContactParams,
    PlateParams,
    finger_contact,
    finger_stiffness,
    hunt_crossley_force,
    lugre_tangential_force,
    plate_contact,
)


@dataclass(frozen=True)
class Ball6DParams:
    """The free ball of (4).

    Attributes:
        m_B: ball mass [kg] (paper gives none; FIBA size-7 ball, 0.6 kg).
        r_B: ball radius [m] (0.121 m, size 7).
        g: gravity [m/s^2], > 0.
        inertia_factor: I_B / (m_B r_B^2), in (0, 1]; 2/3 for a thin spherical shell (a
            basketball), the diagonal inertia of (4).
    """

    m_B: float = 0.6
    r_B: float = 0.121
    g: float = 9.81
    inertia_factor: float = 2.0 / 3.0

    def __post_init__(self):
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

    def with_(self, **changes) -> "Ball6DParams":
        """A copy with some fields replaced (validated)."""
        return replace(self, **changes)


_ZERO3 = np.zeros(3)
#: Layout of ``Ball6D``'s state and ``ball_state`` output.
BALL6D_STATE_SIZE = 13  # [x_B (3), xi_B (4, w x y z), xdot_B (3), omega_B (3)] in {W}


def cylindrical_coordinates(x_B):
    """(5): [phi_B, d_B, z_B] = [atan2(-x_B, y_B), sqrt(x_B^2 + y_B^2), z_B], vectorised over rows."""
    x_B = np.asarray(x_B, float)
    return np.stack([np.arctan2(-x_B[..., 0], x_B[..., 1]), np.hypot(x_B[..., 0], x_B[..., 1]),
                     x_B[..., 2]], axis=-1)


def quaternion_rate(xi, omega_W) -> np.ndarray:
    """xi_dot = 1/2 Q(xi) omega of (4) for the world-frame angular velocity: 1/2 [0, omega] (x) xi."""
    w, u = xi[0], xi[1:]
    return 0.5 * np.concatenate([[-float(omega_W @ u)], w * omega_W + cross(omega_W, u)])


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
        - hand_spatial_force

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
        ``hand_spatial_force`` (abstract, only with ``hand_body_index``): the same contact force
            as ``ExternallyAppliedSpatialForce`` on that body, for the plant's applied spatial
            force input (``X_BodyEE`` is the pose of {EE} in that body's frame).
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
    """

    QUAT_STABILISATION = 10.0

    def __init__(self, params: Ball6DParams = Ball6DParams(), contact: ContactParams | None = None, *,
                 hand_body_index=None, X_BodyEE=None, plate: PlateParams | None = None):
        super().__init__()
        if not isinstance(params, Ball6DParams):
            raise ValueError(f"params must be a Ball6DParams, got {type(params).__name__}")
        contact = ContactParams() if contact is None else contact
        if not isinstance(contact, ContactParams):
            raise ValueError(f"contact must be a ContactParams, got {type(contact).__name__}")
        if plate is not None and not isinstance(plate, PlateParams):
            raise ValueError(f"plate = {plate!r} must be a PlateParams or None")
        self.params, self.contact, self.plate = params, contact, plate
        self._m, self._r = params.m_B, params.r_B
        self._I = params.inertia
        self._gvec = np.array([0.0, 0.0, -params.g])
        self.DeclareContinuousState(BALL6D_STATE_SIZE + 2)
        self._pose_port = self.DeclareVectorInputPort("hand_pose", POSE_SIZE)
        self._vel_port = self.DeclareVectorInputPort("hand_spatial_velocity", 6)
        # one evaluation of the contact laws per change of state or inputs, shared by the
        # derivatives and every output (the plant evaluates the hand force at each of its stages)
        self._terms_cache = self.DeclareCacheEntry(
            "contact_terms", ValueProducer(allocate=AbstractValue.Make(dict()).Clone, calc=self._calc_terms),
            {self.xc_ticket(), self._pose_port.ticket(), self._vel_port.ticket()})
        self.DeclareVectorOutputPort("ball_state", BALL6D_STATE_SIZE, self._calc_state)
        self.DeclareVectorOutputPort("contact_wrench_EE", 6, self._calc_wrench)
        self.DeclareVectorOutputPort("contact_flags", 2, self._calc_flags)
        self.DeclareVectorOutputPort("ball_cylindrical", 3, self._calc_cyl)
        self._hand_body_index = hand_body_index
        if hand_body_index is not None:
            X_BE = RigidTransform() if X_BodyEE is None else RigidTransform(X_BodyEE)
            self._R_BE, self._p_BE = X_BE.rotation().matrix(), X_BE.translation()
            self.DeclareAbstractOutputPort(
                "hand_spatial_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                self._calc_spatial_force)

    # ---- contact evaluation (one place for derivatives and outputs) ---------------------------
    def contact_terms(self, x, hand_pose, hand_velocity) -> dict:
        """Forces of (6)-(17) for ball state ``x`` (15) and hand pose/velocity; see the class doc.

        Returns a dict with ``force_W``, ``torque_W`` (on the ball), ``sdot`` (2), ``flags`` (2),
        ``wrench_EE`` (on the hand), ``hand_force_W`` and ``contact_point_W``.
        """
        cp = self.contact
        r = self._r
        pos, vel, omega = x[0:3], x[7:10], x[10:13]
        s_floor, s_hand = x[13], x[14]
        force = np.zeros(3)
        torque = np.zeros(3)
        sdot = np.zeros(2)
        flags = np.zeros(2)
        # Floor (6)-(12)
        delta = r - pos[2]
        if delta > 0.0:
            fn = float(hunt_crossley_force(delta, -vel[2], cp.floor))
            r_cp = np.array([0.0, 0.0, -r])
            v_r = vel + cross(omega, r_cp)  # material velocity of the contact point, (12)
            v_r[2] = 0.0
            f_t, sdot[0] = lugre_tangential_force(s_floor, v_r, fn, cp.floor_friction)
            force += f_t
            force[2] += fn
            torque += cross(r_cp, f_t)
            flags[0] = 1.0
        else:
            sdot[0] = -cp.floor_friction.sigma_0 * s_floor  # slip relaxes out of contact
        # Hand (13)-(17)
        p_WE, R_WE = pose_from_vector(hand_pose)
        p_EB = R_WE.T @ (pos - p_WE)
        if self.plate is None:
            d, r_C, z_F = finger_contact(p_EB, cp.finger, r)
        else:
            d, r_C = plate_contact(p_EB, self.plate, r)
        wrench = np.zeros(6)
        hand_force_W = np.zeros(3)
        p_C_W = p_WE + R_WE @ r_C
        if d > 0.0:
            n_W = R_WE[:, 0]
            w_E, v_E = hand_velocity[:3], hand_velocity[3:]
            v_hand_pt = v_E + cross(w_E, p_C_W - p_WE)
            if self.plate is None:
                fn = float(finger_stiffness(z_F, cp.finger)) * d  # (14), (17)
            else:  # Hunt-Crossley (7) on the rigid plate, ddot = -n . (v_B - v_hand(r_C))
                fn = float(hunt_crossley_force(d, -float(n_W @ (vel - v_hand_pt)), self.plate.contact))
            r_bp = -r * n_W
            v_ball_pt = vel + cross(omega, r_bp)
            v_r = v_ball_pt - v_hand_pt
            v_r = v_r - (v_r @ n_W) * n_W
            f_t, sdot[1] = lugre_tangential_force(s_hand, v_r, fn, cp.hand_friction)
            f_ball = fn * n_W + f_t
            force += f_ball
            torque += cross(r_bp, f_t)
            hand_force_W = -f_ball
            f_E = R_WE.T @ hand_force_W
            wrench = np.concatenate([f_E, cross(r_C, f_E)])
            flags[1] = 1.0
        else:
            sdot[1] = -cp.hand_friction.sigma_0 * s_hand
        return dict(force_W=force, torque_W=torque, sdot=sdot, flags=flags, wrench_EE=wrench,
                    hand_force_W=hand_force_W, contact_point_W=p_C_W)

    def _calc_terms(self, context, value):
        value.set_value(self.contact_terms(context.get_continuous_state_vector().CopyToVector(),
                                           self._pose_port.Eval(context), self._vel_port.Eval(context)))

    def _terms(self, context) -> dict:
        """``contact_terms`` of the context's state and inputs (cached)."""
        return self._terms_cache.Eval(context)

    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        t = self._terms(context)
        xi, vel, omega = x[3:7], x[7:10], x[10:13]
        xi_dot = quaternion_rate(xi, omega) + self.QUAT_STABILISATION * (1.0 - float(xi @ xi)) * xi
        acc = t["force_W"] / self._m + self._gvec  # (4)
        alpha = t["torque_W"] / self._I  # (4), I_B = I 1 (sphere: no gyroscopic term)
        derivatives.get_mutable_vector().SetFromVector(np.concatenate([vel, xi_dot, acc, alpha, t["sdot"]]))

    # ---- outputs ---------------------------------------------------------------------------
    def _calc_state(self, context, output):
        x = context.get_continuous_state_vector().CopyToVector()[:BALL6D_STATE_SIZE]
        x[3:7] /= np.linalg.norm(x[3:7])
        output.SetFromVector(x)

    def _calc_wrench(self, context, output):
        output.SetFromVector(self._terms(context)["wrench_EE"])

    def _calc_flags(self, context, output):
        output.SetFromVector(self._terms(context)["flags"])

    def _calc_cyl(self, context, output):
        output.SetFromVector(cylindrical_coordinates(context.get_continuous_state_vector().CopyToVector()[:3]))

    def _calc_spatial_force(self, context, output):
        t = self._terms(context)
        p_WE, R_WE = pose_from_vector(self._pose_port.Eval(context))
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._hand_body_index
        # contact point in the body frame: X_BE * r_C, r_C = R_WE^T (p_C - p_WE)
        r_C_E = R_WE.T @ (t["contact_point_W"] - p_WE)
        f.p_BoBq_B = self._R_BE @ r_C_E + self._p_BE
        f.F_Bq_W = SpatialForce(_ZERO3, t["hand_force_W"])
        output.set_value([f])

    # ---- convenience -----------------------------------------------------------------------
    def set_ball_state(self, context, position, velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0),
                       quaternion=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Set the ball's state (slips zero); rejects non-finite values and a ball below the floor."""
        parts = [np.asarray(v, float).ravel() for v in (position, quaternion, velocity, omega)]
        for name, v, n in zip(("position", "quaternion", "velocity", "omega"), parts, (3, 4, 3, 3)):
            if v.size != n or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} = {v.tolist()!r} must be {n} finite values")
        if parts[0][2] < 0.0:
            raise ValueError(f"position z = {parts[0][2]!r} is below the floor; valid range [0, inf)")
        q = parts[1] / np.linalg.norm(parts[1])
        context.SetContinuousState(np.concatenate([parts[0], q, parts[2], parts[3], [0.0, 0.0]]))
