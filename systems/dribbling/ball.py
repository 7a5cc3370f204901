"""Hybrid 1-DoF dribbling ball, eqs. (1)-(3) and Figs. 2-3 of Haddadin et al. (T-RO 2018).

The ball is a point mass ``m_B`` of radius ``r_B`` moving along the world vertical (+z up).
State ``z_B = [z_B, zdot_B]`` (height of the ball centre above the floor, vertical velocity).

Phases (``BallPhase``):
    FREE_FLIGHT,  eq. (1):  zddot_B = -g.
    HAND_CONTACT, eq. (2):  zddot_B = -(K_H/m_B) (z_B + r_B - z(t)) - g  while  z_B + r_B >= z(t).
                  The massless elastic hand is a linear spring K_H whose anchor follows z(t);
                  it can only push the ball down.
    RESTING       : the ball lies on the floor (z_B = r_B, zdot_B = 0); see "Zeno" below.
Floor impact (3): when z_B reaches r_B moving down, zdot_B+ = -COR zdot_B-. The guard is a
Drake witness function, the reset an unrestricted update (as in Drake's bouncing-ball and
rimless-wheel examples). After the reset the ball is put ``FLOOR_EPSILON`` above the floor,
strictly inside the flow set.

Zeno: a ball that keeps bouncing with COR < 1 makes infinitely many impacts in finite time.
When an impact happens with a speed below ``BallParams.v_rest`` (default 0.01 m/s: remaining
bounce height v^2/(2g) = 5 um, remaining bounce time 2 v COR / (g (1 - COR)) = 12 ms for
COR = 0.85) the ball switches to RESTING: it stays on the floor at zero velocity. The hand can
only push downwards, so RESTING is absorbing for this model.

The hand contact switch needs no reset (the spring force is zero on the switching surface).
With ``localize_contact=True`` (default) a second witness function localises it so that the
integrator never steps across the kink of the vector field; error control alone handles the
kink to the requested accuracy, which is cheaper at 1 kHz (the dribbling diagram turns the
witness off; measured event-time differences < 1e-6 s at accuracy 1e-6).
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import (
    ContinuousStateIndex,
    LeafSystem,
    PublishEvent,
    UnrestrictedUpdateEvent,
    ValueProducer,
    WitnessFunctionDirection,
)

from systems._validation import require_positive, require_range
from systems.dribbling.hand import HAND_STATE_SIZE
from systems.poses import POSE_SIZE, pose_from_vector, pose_vector  # noqa: F401  (pose layout, re-exported)
from systems.vec3 import cross

#: Height above the floor [m] at which the ball is put after an impact reset.
FLOOR_EPSILON = 1e-10


class BallPhase(enum.IntEnum):
    """Value of the ``phase`` output port (and of ``DribblingResult.phase``)."""

    FREE_FLIGHT = 0
    HAND_CONTACT = 1
    RESTING = 2


@dataclass(frozen=True)
class BallParams:
    """Ball and hand-spring parameters of the 1-DoF model.

    Attributes:
        m_B: ball mass [kg] (paper gives none; FIBA size-7 ball, 0.6 kg).
        r_B: ball radius [m] (0.121 m, size 7).
        COR: coefficient of restitution (3), in (0, 1); 0.85 per the FIBA inflation rule [20].
        K_H: hand stiffness [N/m], > 0. The paper studies 50 ... 5000 N/m (Table I).
        g: gravity [m/s^2], > 0.
        v_rest: impact speed [m/s] below which the ball comes to rest (Zeno threshold), > 0.
    """

    m_B: float = 0.6
    r_B: float = 0.121
    COR: float = 0.85
    K_H: float = 200.0
    g: float = 9.81
    v_rest: float = 0.01

    def __post_init__(self):
        self.validate()

    def validate(self) -> None:
        require_positive("BallParams.m_B", self.m_B)
        require_positive("BallParams.r_B", self.r_B)
        require_range("BallParams.COR", self.COR, 0.0, 1.0, lo_open=True, hi_open=True)
        require_positive("BallParams.K_H", self.K_H)
        require_positive("BallParams.g", self.g)
        require_positive("BallParams.v_rest", self.v_rest)

    @property
    def contact_frequency(self) -> float:
        """c = sqrt(K_H / m_B) [rad/s], the natural frequency of the ball on the hand spring."""
        return float(np.sqrt(self.K_H / self.m_B))

    def with_(self, **changes) -> "BallParams":
        """A copy with some fields replaced (validated)."""
        return replace(self, **changes)


def hand_compression(params: BallParams, z_ball, z_hand):
    """Spring compression ``z_B + r_B - z`` [m] (positive in hand contact), vectorised."""
    return np.asarray(z_ball) + params.r_B - np.asarray(z_hand)


def hand_force_on_ball(params: BallParams, z_ball, z_hand):
    """Vertical force the elastic hand exerts on the ball [N], world +z: ``-K_H max(0, d)``.

    It is <= 0 (the hand pushes down) and zero out of contact; the force the ball exerts on
    the hand, which a hand sensor measures and the observer's (54) uses, is its negative.
    """
    return -params.K_H * np.maximum(0.0, hand_compression(params, z_ball, z_hand))


class HybridBall1D(LeafSystem):
    """The hybrid 1-DoF ball of Fig. 3 with the elastic hand (1)-(3).

    Input port:
        ``hand_state`` (3): ``[z, zdot, zddot]`` of the hand-spring anchor, world vertical
        (the layout ``HandTrajectory`` outputs); only ``z`` enters the dynamics.
    Output ports:
        ``ball_state`` (2): ``[z_B, zdot_B]`` [m, m/s].
        ``contact_force`` (1): force the hand exerts on the ball, world +z [N]; <= 0 in hand
        contact (pushes down), 0 otherwise.
        ``phase`` (1): ``BallPhase`` value (0 free flight, 1 hand contact, 2 resting).
    State:
        continuous ``[z_B, zdot_B]``; discrete ``[resting, n_floor_impacts,
        t_last_floor_impact]`` changed only by the floor-impact reset (``resting`` is 0/1).
    """

    DISCRETE_RESTING = 0
    DISCRETE_N_IMPACTS = 1
    DISCRETE_T_IMPACT = 2

    def __init__(self, params: BallParams = BallParams(), *, localize_contact: bool = True):
        super().__init__()
        if not isinstance(params, BallParams):
            raise ValueError(f"params must be a BallParams, got {type(params).__name__}")
        self.params = params
        self._r, self._g, self._k_over_m = params.r_B, params.g, params.K_H / params.m_B
        self.DeclareContinuousState(1, 1, 0)
        self._discrete = self.DeclareDiscreteState(np.array([0.0, 0.0, np.nan]))
        self._hand_port = self.DeclareVectorInputPort("hand_state", HAND_STATE_SIZE)
        self.DeclareStateOutputPort("ball_state", ContinuousStateIndex(0))
        self.DeclareVectorOutputPort("contact_force", 1, self._calc_contact_force)
        self.DeclareVectorOutputPort("phase", 1, self._calc_phase)
        self._floor_witness = self.MakeWitnessFunction(
            "floor impact", WitnessFunctionDirection.kPositiveThenNonPositive,
            self._floor_gap, UnrestrictedUpdateEvent(self._floor_reset))
        # Localises the contact switch; the event itself does nothing.
        self._hand_witness = self.MakeWitnessFunction(
            "hand contact switch", WitnessFunctionDirection.kCrossesZero,
            self._hand_gap, PublishEvent(self._noop))
        self._witnesses = [self._floor_witness] + ([self._hand_witness] if localize_contact else [])

    # ---- helpers -------------------------------------------------------------------------
    def _is_resting(self, context) -> bool:
        return context.get_discrete_state(self._discrete).GetAtIndex(self.DISCRETE_RESTING) > 0.5

    def _hand_z(self, context) -> float:
        return self._hand_port.Eval(context)[0]

    # ---- dynamics ------------------------------------------------------------------------
    def DoCalcTimeDerivatives(self, context, derivatives):
        v = derivatives.get_mutable_vector()
        if self._is_resting(context):
            v.SetFromVector([0.0, 0.0])
            return
        x = context.get_continuous_state_vector()
        d = x.GetAtIndex(0) + self._r - self._hand_port.Eval(context)[0]
        acc = -self._g - self._k_over_m * d if d > 0.0 else -self._g  # (2) / (1)
        v.SetFromVector([x.GetAtIndex(1), acc])

    # ---- guards and resets ---------------------------------------------------------------
    def DoGetWitnessFunctions(self, context):
        if self._is_resting(context):
            return []
        return self._witnesses

    def _floor_gap(self, context) -> float:
        return context.get_continuous_state_vector().GetAtIndex(0) - self.params.r_B

    def _hand_gap(self, context) -> float:
        return context.get_continuous_state_vector().GetAtIndex(0) + self.params.r_B - self._hand_z(context)

    def _noop(self, context, event):
        pass

    def _floor_reset(self, context, event, state):
        """Impact law (3), or the switch to RESTING below ``v_rest`` (Zeno completion)."""
        pr = self.params
        v_minus = context.get_continuous_state_vector().GetAtIndex(1)
        xd = context.get_discrete_state(self._discrete).CopyToVector()
        xd[self.DISCRETE_N_IMPACTS] += 1.0
        xd[self.DISCRETE_T_IMPACT] = context.get_time()
        if v_minus > -pr.v_rest:
            xd[self.DISCRETE_RESTING] = 1.0
            new_x = [pr.r_B, 0.0]
        else:
            new_x = [pr.r_B + FLOOR_EPSILON, -pr.COR * v_minus]
        state.get_mutable_continuous_state().get_mutable_vector().SetFromVector(new_x)
        state.get_mutable_discrete_state(self._discrete).SetFromVector(xd)

    # ---- outputs -------------------------------------------------------------------------
    def _calc_contact_force(self, context, output):
        zb = context.get_continuous_state_vector().GetAtIndex(0)
        d = zb + self.params.r_B - self._hand_z(context)
        output.SetAtIndex(0, -self.params.K_H * d if d > 0.0 else 0.0)

    def _calc_phase(self, context, output):
        if self._is_resting(context):
            phase = BallPhase.RESTING
        elif self._hand_gap(context) > 0.0:
            phase = BallPhase.HAND_CONTACT
        else:
            phase = BallPhase.FREE_FLIGHT
        output.SetAtIndex(0, float(phase))

    # ---- convenience ---------------------------------------------------------------------
    def set_ball_state(self, context, z_ball: float, zdot_ball: float) -> None:
        """Set ``[z_B, zdot_B]`` in this system's context; rejects a ball below the floor."""
        pr = self.params
        z_ball = float(z_ball)
        zdot_ball = float(zdot_ball)
        if not (np.isfinite(z_ball) and np.isfinite(zdot_ball)):
            raise ValueError(f"ball state ({z_ball!r}, {zdot_ball!r}) must be finite")
        if z_ball < pr.r_B:
            raise ValueError(
                f"ball height z_B = {z_ball!r} is below the floor; valid range [r_B = {pr.r_B}, inf)")
        context.SetContinuousState([z_ball, zdot_ball])
        context.SetDiscreteState(self._discrete, np.array([0.0, 0.0, np.nan]))


def add_ball_and_hand(builder, ball: BallParams, hand, *, localize_contact: bool = True):
    """Add a ``HandTrajectory`` and a ``HybridBall1D`` to ``builder`` and connect them.

    Returns ``(ball_system, hand_system)``. Shared by the dribbling diagram and the Poincare
    shooting so that both simulate the same plant.
    """
    from systems.dribbling.hand import HandTrajectory

    hand_sys = builder.AddNamedSystem("hand", HandTrajectory(hand))
    ball_sys = builder.AddNamedSystem("ball", HybridBall1D(ball, localize_contact=localize_contact))
    builder.Connect(hand_sys.get_output_port(), ball_sys.GetInputPort("hand_state"))
    return ball_sys, hand_sys


# ==== 6-DoF ball, Sec. II-B ===============================================================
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
    """Free 6-DoF ball (4) with floor contact (6)-(12) and elastic-hand contact (13)-(17).

    The contact laws live in ``systems.dribbling.contact`` (shared with the observers). The
    ball is a thin spherical shell, I_B = (2/3) m_B r_B^2 (a basketball), diagonal as in (4).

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

    Contact onsets are not localised by witness functions: the forces are continuous in the
    state (Hunt-Crossley and the finger spring start at zero), so error control handles the
    kinks; set the simulator accuracy accordingly (``make_simulator``).
    """

    QUAT_STABILISATION = 10.0

    def __init__(self, params: BallParams = BallParams(), contact=None, *, inertia_factor: float = 2.0 / 3.0,
                 hand_body_index=None, X_BodyEE=None):
        super().__init__()
        from systems.dribbling.contact import ContactParams

        if not isinstance(params, BallParams):
            raise ValueError(f"params must be a BallParams, got {type(params).__name__}")
        contact = ContactParams() if contact is None else contact
        if not isinstance(contact, ContactParams):
            raise ValueError(f"contact must be a ContactParams, got {type(contact).__name__}")
        require_range("inertia_factor", inertia_factor, 0.0, 1.0, lo_open=True)
        self.params, self.contact = params, contact
        self._m, self._r = params.m_B, params.r_B
        self._I = inertia_factor * params.m_B * params.r_B ** 2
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
        from systems.dribbling.contact import finger_contact, finger_stiffness, hunt_crossley_force, lugre_tangential_force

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
        d, r_C, z_F = finger_contact(p_EB, cp.finger, r)
        wrench = np.zeros(6)
        hand_force_W = np.zeros(3)
        p_C_W = p_WE + R_WE @ r_C
        if d > 0.0:
            n_W = R_WE[:, 0]
            fn = float(finger_stiffness(z_F, cp.finger)) * d  # (14), (17)
            w_E, v_E = hand_velocity[:3], hand_velocity[3:]
            r_bp = -r * n_W
            v_ball_pt = vel + cross(omega, r_bp)
            v_hand_pt = v_E + cross(w_E, p_C_W - p_WE)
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
