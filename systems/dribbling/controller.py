"""6-DoF dribbling reference control, Sec. IV-E (eqs. 84-87, Figs. 6, 24) of Haddadin et al. (T-RO 2018).

The hand is commanded as a frame {EE} (Fig. 6). Its finger plane (x_EE = delta_x, x_EE the palm
normal towards the ball) is kept at the height of the 1-DoF hand trajectory (84), i.e. (22)
with p = 4/5 and t0 = 0 (``systems.dribbling.hand``, including its optional ramp-in):

    z_plane(t) = z(t),   p_WE,z = z(t) + delta_x cos(tilt)   (the plane lies delta_x below {EE}).

Horizontally the hand follows the observed ball in cylindrical coordinates (5), (85):

    [x_des, y_des] = (d_B - Delta_H) [-sin phi_B, cos phi_B],   phi_des = phi_B,

with Delta_H the offset from {EE} to the intended contact point on the finger
(``FingerParams.Delta_H``): the fingers point radially outwards (z_EE), so the contact point
sits above the ball. The two remaining rotations are PID laws (86)-(87):

    beta  = K_Pb (d_des - d_B) + K_Db (ddot_des - ddot_B) + K_Ib int (d_des - d_B)
    gamma = K_Pg (phi_des - phi_B) + K_Dg (phidot_des - phidot_B) + K_Ig int (phi_des - phi_B)

((86) prints K_D_gamma and phidot in the beta law; the derivative of the controlled
coordinate d_B is meant). Rotation order of Fig. 6 (intrinsic, about the hand's own axes):

    R_WE = R_z(phi_des) R_0 R_y(-beta) R_z(gamma),   R_0 = [x_E, y_E, z_E] = [-e_z, -e_x, e_y],

R_0 the nominal hand at phi = 0 (palm down, fingers along +y_W). The signs are chosen so that
positive beta tilts the palm normal (the direction the finger pushes the ball) towards larger
d_B and positive gamma towards larger phi_B. Tilts are limited to +-``max_tilt``.

The controller is a 1 kHz discrete system. Between samples its outputs extrapolate the sampled
set-point with the sampled velocity (first-order hold), so an ideal position/velocity source
(Sec. V-C) moves smoothly; an impedance controller reads them at its own 1 kHz samples.

Safe hold (not in the paper; ``systems.dribbling.safe_hold``): once the optional ``hold`` input
is 1 the controller stops following the ball. From the sample at the switch, the hand position
leaves (84)-(85) on the quintic ``stop_polynomial`` (m = 3) that matches the position, the
velocity and the vertical acceleration there and comes to rest within ``hold_stop_duration`` at
the same horizontal position with the finger plane at the rest height ``hand.z_start`` (``z0``
when None; the pose the arm ramped in from); the orientation stays that of the switch. Where that quintic would move
the hand faster than (84) ever does (A 5 pi / (4 T), the peak speed of both half-waves, or the
speed at the switch if higher) it is stretched in time until it does not (``bounded_stop``).

Amplitude correction (not in the paper; ``systems.dribbling.energy_regulation``): the optional
``hand_amplitude`` input [A, Adot] replaces the amplitude of (84). (22) is z = z0 + A s(t) with
a unit shape s, so with k = A / A_nom the finger plane follows (the ramp-in's deviation from z0
scaled alike, so an amplitude identified during the ramp acts on its last contact)

    z = z0 + k (z_nom - z0),   zdot = k zdot_nom + kdot (z_nom - z0),   zddot = k zddot_nom + 2 kdot zdot_nom

(kddot = 0: the input's A is rate limited, piecewise linear).

Catch offset (not in the paper; ``systems.dribbling.energy_regulation``): the optional
``hand_offset`` input [dz, dzdot] shifts the finger plane's trajectory by dz (z + dz, zdot +
dzdot; dz rate limited, so no acceleration), which lowers the hand to meet an under-energised ball.

Re-entry shift (not in the paper; ``systems.dribbling.cycle.reentry``): the optional
``hand_shift`` input [tau, taudot, tauddot, dz, dzdot, dzddot] runs (84) on the shifted clock
s = t - tau and raises it by dz: with sdot = 1 - taudot,

    z = z_nom(s) + dz,   zdot = sdot z_nom'(s) + dzdot,   zddot = sdot^2 z_nom''(s) - tauddot z_nom'(s) + dzddot

(the amplitude scaling above acting on z_nom(s)), so that the hand's next contact is the 1-DoF
orbit's.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem

from systems.common.hermite import bounded_stop, polynomial_derivatives
from systems.common.poses import pose_vector
from systems.common.validation import check_fields, require_finite, require_positive, require_range
from systems.dribbling.contact import FingerParams
from systems.dribbling.hand import HandParams, HandReference

CONTROL_PERIOD = 1e-3
R_0 = np.column_stack([[0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
R_0.flags.writeable = False


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def hand_rotation(phi: float, beta: float, gamma: float) -> np.ndarray:
    """R_WE of Fig. 6: R_z(phi) R_0 R_y(-beta) R_z(gamma) (see the module docstring)."""
    return rot_z(phi) @ R_0 @ rot_y(-beta) @ rot_z(gamma)


@dataclass(frozen=True)
class DribblingControllerParams:
    """Parameters of ``DribblingController``.

    Attributes:
        hand: vertical trajectory (84) = (22) with p = 4/5 (A, z0, T, ramp); z is the height
            of the finger plane. Default: the Fig. 11 cycle (A 0.17 m, z0 0.6 m, T 0.52 s) with
            the 0.5 s ramp-in from rest at 0.6 m of the 1-DoF Fig. 20 scenario.
        finger: hand geometry (delta_x, Delta_H).
        phi_des, d_des: default set-point [rad, m] (the ``setpoint`` input overrides it).
        K_P_beta, K_I_beta, K_D_beta: PID gains of (86) [rad/m, rad/(m s), rad s/m].
        K_P_gamma, K_I_gamma, K_D_gamma: PID gains of (87) [1, 1/s, s].
        max_tilt: limit of |beta|, |gamma| [rad] (0.35 rad = 20 deg).
        max_follow_speed: rate limit [m/s] of the horizontal hand reference of (85) (not in the
            paper; 0.3 m/s, inf disables it). The observer's horizontal estimate can jump by a
            few cm when a contact begins; following such a jump at once slides the finger under
            the ball, and the finger's friction drags the ball along (measured in the arm
            simulation: 5 cm in 50 ms, then the ball is lost within 3 s).
        integral_limit: anti-windup bound of the integrals (|K_I int| <= this) [rad].
        hold_stop_duration: time [s] in which the hand comes to rest after ``hold`` (0.5 s).
        period: update period [s].
    """

    hand: HandParams = field(default_factory=lambda: HandParams(ramp_duration=0.5, z_start=0.6))
    finger: FingerParams = FingerParams()
    phi_des: float = 0.0
    d_des: float = 0.6
    K_P_beta: float = 0.15
    K_I_beta: float = 0.03
    K_D_beta: float = 0.15
    K_P_gamma: float = 0.09
    K_I_gamma: float = 0.003
    K_D_gamma: float = 0.10
    max_tilt: float = 0.35
    max_follow_speed: float = 0.3
    integral_limit: float = 0.1
    hold_stop_duration: float = 0.5
    period: float = CONTROL_PERIOD

    def __post_init__(self):
        check_fields(self, allow_inf=("max_follow_speed",))
        if not isinstance(self.hand, HandParams):
            raise ValueError(f"DribblingControllerParams.hand = {self.hand!r} must be a HandParams")
        if abs(self.hand.p - 0.8) > 1e-12 or self.hand.t0 != 0.0:
            raise ValueError(f"DribblingControllerParams.hand.p = {self.hand.p!r}, t0 = {self.hand.t0!r}: "
                             "(84) fixes p = 4/5 and t0 = 0")
        if not isinstance(self.finger, FingerParams):
            raise ValueError(f"DribblingControllerParams.finger = {self.finger!r} must be a FingerParams")
        require_finite("DribblingControllerParams.phi_des", self.phi_des)
        require_range("DribblingControllerParams.d_des", self.d_des, self.finger.Delta_H, None, lo_open=True,
                      lo_name="finger.Delta_H (DribblingControllerParams.finger)")
        for f in ("K_P_beta", "K_I_beta", "K_D_beta", "K_P_gamma", "K_I_gamma", "K_D_gamma"):
            require_range(f"DribblingControllerParams.{f}", getattr(self, f), 0.0, None)
        require_range("DribblingControllerParams.max_tilt", self.max_tilt, 0.0, math.pi / 2, lo_open=True, hi_open=True)
        require_range("DribblingControllerParams.integral_limit", self.integral_limit, 0.0, None)
        if not (self.max_follow_speed > 0):
            raise ValueError(f"DribblingControllerParams.max_follow_speed = {self.max_follow_speed!r} "
                             "is outside the valid range (0, inf]")
        require_positive("DribblingControllerParams.hold_stop_duration", self.hold_stop_duration)
        require_positive("DribblingControllerParams.period", self.period)


class DribblingController(LeafSystem):
    """Trajectory generator of Fig. 24: (84) vertically, (85) following the ball, (86)-(87) tilts.

    .. pydrake_system::

        name: DribblingController
        input_ports:
        - ball_position_estimate
        - ball_velocity_estimate
        - setpoint
        - hold
        - hand_amplitude
        - hand_offset
        - hand_shift
        output_ports:
        - desired_hand_pose
        - desired_hand_velocity
        - desired_hand_acceleration
        - tilts

    Input ports:
        ``ball_position_estimate`` (3), ``ball_velocity_estimate`` (3): observed ball in {W}
            (``BallObserver3D`` filtered outputs); never the true ball.
        ``setpoint`` (2, optional): [phi_B_des, d_B_des]; unconnected -> the params' values.
        ``hold`` (1, optional): 1 -> stop and hold (module docstring; ``BallLossSupervisor``);
            unconnected -> never.
        ``hand_amplitude`` (2, optional): [A [m], Adot [m/s]] of (84) (module
            docstring; ``CorEnergyRegulator``); unconnected -> ``hand.A``.
        ``hand_offset`` (2, optional): [dz [m], dzdot [m/s]] of the finger plane (module
            docstring; ``CorEnergyRegulator``); unconnected -> 0.
        ``hand_shift`` (6, optional): [tau [s], taudot, tauddot [1/s], dz [m], dzdot, dzddot] the
            re-entry shift of (84) (module docstring; ``CorEnergyRegulator`` with ``reentry``);
            unconnected -> 0.
    Output ports:
        ``desired_hand_pose`` (12): p_WE, R_WE column-major (first-order hold between samples).
        ``desired_hand_velocity`` (6): [omega_WE, v_WE] (Drake order).
        ``desired_hand_acceleration`` (6): [alpha, a], only the vertical zddot(t) of (84).
        ``tilts`` (2): [beta, gamma] [rad].
    Discrete state: sampled pose (12) and velocity (6), sample time, integrals (2), tilts (2),
    the hold (20: switch time, -1 before; the stop's duration; its quintic's coefficients, 6 x 3).
    """

    def __init__(self, params: DribblingControllerParams | None = None) -> None:
        super().__init__()
        params = DribblingControllerParams() if params is None else params
        if not isinstance(params, DribblingControllerParams):
            raise ValueError(f"params must be a DribblingControllerParams, got {type(params).__name__}")
        self.params = params
        self._hand_reference = HandReference(params.hand)
        p0, v0 = self.reference(0.0, np.array([0.0, params.d_des, 0.3]), np.zeros(3), np.zeros(2),
                                (params.phi_des, params.d_des))[:2]
        # sample time -1 marks "no sample yet" (the first update is not rate limited)
        self._sample = self.DeclareDiscreteState(np.concatenate([p0, v0, [-1.0]]))
        self._integral = self.DeclareDiscreteState(np.zeros(2))
        self._tilts = self.DeclareDiscreteState(np.zeros(2))
        self._hold = self.DeclareDiscreteState(np.concatenate([[-1.0, 0.0], np.zeros(18)]))
        self._pos_port = self.DeclareVectorInputPort("ball_position_estimate", 3)
        self._vel_port = self.DeclareVectorInputPort("ball_velocity_estimate", 3)
        self._sp_port = self.DeclareVectorInputPort("setpoint", 2)
        self._hold_port = self.DeclareVectorInputPort("hold", 1)
        self._amp_port = self.DeclareVectorInputPort("hand_amplitude", 2)
        self._offset_port = self.DeclareVectorInputPort("hand_offset", 2)
        self._clock_port = self.DeclareVectorInputPort("hand_shift", 6)
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._update)
        deps = {self.time_ticket(), self.xd_ticket()}  # no direct feedthrough (no algebraic loops)
        self.DeclareVectorOutputPort("desired_hand_pose", 12, self._calc_pose, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("desired_hand_velocity", 6, self._calc_vel, prerequisites_of_calc=deps)
        # the acceleration of (84) at t reads the amplitude input (a state output of the regulator)
        self.DeclareVectorOutputPort("desired_hand_acceleration", 6, self._calc_acc, prerequisites_of_calc=deps | {
            self.input_port_ticket(self._amp_port.get_index()), self.input_port_ticket(self._clock_port.get_index())})
        self.DeclareStateOutputPort("tilts", self._tilts)

    # ---- the control law, a pure function (used by the update and by tests) ------------------
    def hand_height(self, t: float, amplitude: Sequence[float] | np.ndarray | None = None,
                    offset: Sequence[float] | np.ndarray | None = None,
                    clock: Sequence[float] | np.ndarray | None = None) -> tuple[float, float, float]:
        """(z, zdot, zddot) of the finger plane (84) at t, with ``amplitude`` = [A, Adot] replacing
        the amplitude, ``offset`` = [dz, dzdot] shifting it and ``clock`` = [tau, taudot, tauddot,
        dz, dzdot, dzddot] the re-entry shift (module docstring); None: the nominal (22)."""
        if clock is None:
            z, zd, zdd = self._hand_reference(t)
        else:
            sd = 1.0 - float(clock[1])
            z, zd, zdd = self._hand_reference(t - float(clock[0]))
            zd, zdd = sd * zd, sd * sd * zdd - float(clock[2]) * zd   # zd still z_nom'(s) on the right
        hp = self.params.hand
        if amplitude is not None:
            k, kd = float(amplitude[0]) / hp.A, float(amplitude[1]) / hp.A
            z, zd, zdd = hp.z0 + k * (z - hp.z0), k * zd + kd * (z - hp.z0), k * zdd + 2.0 * kd * zd
        if offset is not None:
            z, zd = z + float(offset[0]), zd + float(offset[1])
        if clock is not None:
            z, zd, zdd = z + float(clock[3]), zd + float(clock[4]), zdd + float(clock[5])
        return z, zd, zdd

    def _amplitude(self, context) -> np.ndarray | None:
        return self._amp_port.Eval(context) if self._amp_port.HasValue(context) else None

    def _offset(self, context) -> np.ndarray | None:
        return self._offset_port.Eval(context) if self._offset_port.HasValue(context) else None

    def _clock(self, context) -> np.ndarray | None:
        return self._clock_port.Eval(context) if self._clock_port.HasValue(context) else None

    def reference(self, t: float, x_B: np.ndarray, xdot_B: np.ndarray, integral: np.ndarray,
                  setpoint: Sequence[float] | np.ndarray, amplitude: Sequence[float] | np.ndarray | None = None,
                  offset: Sequence[float] | np.ndarray | None = None,
                  clock: Sequence[float] | np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(84)-(87) at time t for the observed ball; returns (pose (12), velocity (6), tilts, errors).
        ``amplitude``: [A, Adot] of (84), ``offset``: [dz, dzdot], ``clock``: [tau, taudot]
        (``hand_height``), None: nominal."""
        pr = self.params
        fp = pr.finger
        phi_des, d_des = float(setpoint[0]), float(setpoint[1])
        x, y = float(x_B[0]), float(x_B[1])
        d_B = math.hypot(x, y)
        phi_B = math.atan2(-x, y)  # (5)
        if d_B > 1e-9:
            d_dot = (x * xdot_B[0] + y * xdot_B[1]) / d_B
            phi_dot = (-y * xdot_B[0] + x * xdot_B[1]) / (d_B * d_B)
        else:
            d_dot = phi_dot = 0.0
        e_d = d_des - d_B
        e_phi = math.atan2(math.sin(phi_des - phi_B), math.cos(phi_des - phi_B))
        beta = pr.K_P_beta * e_d - pr.K_D_beta * d_dot + pr.K_I_beta * integral[0]      # (86), d_des const
        gamma = pr.K_P_gamma * e_phi - pr.K_D_gamma * phi_dot + pr.K_I_gamma * integral[1]  # (87)
        beta = min(max(beta, -pr.max_tilt), pr.max_tilt)
        gamma = min(max(gamma, -pr.max_tilt), pr.max_tilt)
        R = hand_rotation(phi_B, beta, gamma)
        z, zd, _ = self.hand_height(t, amplitude, offset, clock)
        rho = d_B - fp.Delta_H  # (85)
        s, c = math.sin(phi_B), math.cos(phi_B)
        # (85) with the finger plane at z(t): the intended contact point r_C = (delta_x, 0,
        # Delta_H) of {EE} is put above the ball at height z(t); untilted this is exactly
        # p_WE = [-(d_B - Delta_H) sin phi_B, (d_B - Delta_H) cos phi_B, z + delta_x].
        p = np.array([-d_B * s, d_B * c, float(z)]) - R @ np.array([fp.delta_x, 0.0, fp.Delta_H])
        v = np.array([-d_dot * s - rho * c * phi_dot, d_dot * c - rho * s * phi_dot, float(zd)])
        omega = np.array([0.0, 0.0, phi_dot])
        return pose_vector(p, R), np.concatenate([omega, v]), np.array([beta, gamma]), np.array([e_d, e_phi])

    def _setpoint(self, context):
        if self._sp_port.HasValue(context):
            return self._sp_port.Eval(context)
        return (self.params.phi_des, self.params.d_des)

    def _holding(self, context, discrete_state) -> bool:
        """The hold (module docstring): True when the hold is (or becomes) active; the sample
        then holds the stop quintic at t."""
        h = context.get_discrete_state(self._hold).get_value()
        if h[0] < 0 and not (self._hold_port.HasValue(context) and self._hold_port.Eval(context)[0] > 0.5):
            return False
        t = context.get_time()
        prev = context.get_discrete_state(self._sample).get_value()
        if h[0] < 0:     # the switch: the stop starts from the sample extrapolated to t
            p0 = prev[0:3] + prev[15:18] * (t - prev[18]) if prev[18] >= 0 else prev[0:3]
            zdd = self.hand_height(t, self._amplitude(context), None, self._clock(context))[2]
            fp = self.params.finger
            R = prev[3:12].reshape(3, 3, order="F")
            hp = self.params.hand
            z_rest = hp.z0 if hp.z_start is None else hp.z_start
            p1 = np.array([p0[0], p0[1], z_rest - float(R[2] @ np.array([fp.delta_x, 0.0, fp.Delta_H]))])
            c, D = bounded_stop(np.vstack([p0, prev[15:18], [0.0, 0.0, float(zdd)]]), p1, self.params.hold_stop_duration,
                                hp.A * 5.0 * math.pi / (4.0 * hp.T), euclidean=True)
            h = np.concatenate([[t, D], c.ravel()])
            discrete_state.get_mutable_vector(self._hold).SetFromVector(h)
        x, v = self._stop(h, t)[:2]
        pose = prev[:12].copy()
        pose[:3] = x
        discrete_state.get_mutable_vector(self._sample).SetFromVector(np.concatenate([pose, [0.0, 0.0, 0.0], v, [t]]))
        return True

    def _stop(self, h: np.ndarray, t: float) -> np.ndarray:
        """[x, v, a] (3, 3) of the stop quintic of the hold state ``h`` at t (at rest after it)."""
        c = h[2:].reshape(6, 3)
        s = t - h[0]
        if s >= h[1]:
            out = np.zeros((3, 3))
            out[0] = polynomial_derivatives(c, h[1], 0)[0]
            return out
        return polynomial_derivatives(c, s, 2)

    def _update(self, context, discrete_state):
        if self._holding(context, discrete_state):
            return
        t = context.get_time()
        integral = context.get_discrete_state(self._integral).get_value().copy()
        pose, vel, tilts, err = self.reference(t, self._pos_port.Eval(context), self._vel_port.Eval(context),
                                               integral, self._setpoint(context), self._amplitude(context),
                                               self._offset(context), self._clock(context))
        pr = self.params
        integral += pr.period * err
        lim = pr.integral_limit
        if pr.K_I_beta > 0:
            integral[0] = min(max(integral[0], -lim / pr.K_I_beta), lim / pr.K_I_beta)
        if pr.K_I_gamma > 0:
            integral[1] = min(max(integral[1], -lim / pr.K_I_gamma), lim / pr.K_I_gamma)
        prev = context.get_discrete_state(self._sample).get_value()
        if prev[18] >= 0.0 and pr.max_follow_speed < math.inf:
            # rate limit of the horizontal following (85): see DribblingControllerParams
            xy_prev = prev[0:2] + prev[15:17] * (t - prev[18])
            step = pose[0:2] - xy_prev
            n = math.hypot(step[0], step[1])
            lim = pr.max_follow_speed * pr.period
            if n > lim:
                pose[0:2] = xy_prev + step * (lim / n)
            v = vel[3:5]
            nv = math.hypot(v[0], v[1])
            if nv > pr.max_follow_speed:
                vel[3:5] = v * (pr.max_follow_speed / nv)
        discrete_state.get_mutable_vector(self._sample).SetFromVector(np.concatenate([pose, vel, [t]]))
        discrete_state.get_mutable_vector(self._integral).SetFromVector(integral)
        discrete_state.get_mutable_vector(self._tilts).SetFromVector(tilts)

    def _calc_pose(self, context, output):
        s = context.get_discrete_state(self._sample).get_value()
        dt = context.get_time() - s[18]
        pose = s[:12].copy()
        pose[:3] += s[15:18] * dt
        output.SetFromVector(pose)

    def _calc_acc(self, context, output):
        """[alpha; a] = [0, 0, 0, 0, 0, zddot(t)]: the vertical acceleration of (84) (the
        horizontal following (85) and the tilts change slowly and are not fed forward)."""
        h = context.get_discrete_state(self._hold).get_value()
        if h[0] >= 0:   # the hold's quintic
            output.SetFromVector(np.concatenate([np.zeros(3), self._stop(h, context.get_time())[2]]))
            return
        zdd = self.hand_height(context.get_time(), self._amplitude(context), None, self._clock(context))[2]
        output.SetFromVector([0.0, 0.0, 0.0, 0.0, 0.0, zdd])

    def _calc_vel(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._sample).get_value()[12:18])


class SetpointSchedule(LeafSystem):
    """Piecewise-constant set-point schedule of the ``DribblingController`` (Fig. 35).

    ``schedule``: rows ``(t, phi_des [rad], d_des [m])``; from time t on the row's set-point
    holds (the first row also before its time).

    .. pydrake_system::

        name: SetpointSchedule
        output_ports:
        - setpoint

    ``setpoint`` (2): [phi_des, d_des], a function of time only.
    """

    def __init__(self, schedule: Iterable[Sequence[float]]) -> None:
        super().__init__()
        rows = sorted((float(t), float(p), float(d)) for (t, p, d) in schedule)
        if not rows:
            raise ValueError("setpoints must hold at least one (t, phi_des, d_des) row")
        for row in rows:
            if not all(math.isfinite(v) for v in row):
                raise ValueError(f"setpoints row {row!r} must be finite")
        self.rows = tuple(rows)
        self.DeclareVectorOutputPort("setpoint", 2, lambda c, o: o.SetFromVector(self.value(c.get_time())),
                                     prerequisites_of_calc={self.time_ticket()})

    def value(self, t: float) -> np.ndarray:
        """[phi_des, d_des] at time ``t``."""
        out = self.rows[0][1:]
        for row in self.rows:
            if t >= row[0]:
                out = row[1:]
        return np.array(out)
