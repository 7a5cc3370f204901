"""Hybrid ball observer from contact force only, Section IV-A/B and Fig. 18 of Haddadin et al.
(T-RO 2018).

In hand contact the observer is Drakunov's sliding-mode observer (51)-(53) with the model
(55). For the ball, ``x = [z_B, zdot_B]``, the measured output (54) is the ball position
recovered from the hand force, ``y_B = F / K_H - r_B + z(t)``, so h(x) = z_B,
H(x) = [z_B, zdot_B] and dH/dx = I. With the model f2 (2) included, (55) becomes::

    d/dt zhat_1 = zhat_2                                 + m1 sgn(y_B - zhat_1)
    d/dt zhat_2 = -(K_H/m_B)(zhat_1 + r_B - z(t)) - g    + m2 sgn(v_2 - zhat_2),

with v_2 = zhat_2 + {m1 sgn(y_B - zhat_1)}_eq: on the first sliding surface (zhat_1 = y_B =
z_B) the equivalent value of the first switching term equals the velocity error
e_2 = zdot_B - zhat_2, so v_2 is the velocity the measurement implies (Drakunov's recursion
(53) with the model prediction h_2(xhat) = zhat_2 added).

Finite-time convergence (the condition of [30] for the stated error bound). Let the errors at
the start of contact satisfy |e_1| <= e1_max, |e_2| <= e2_max and c^2 = K_H / m_B.
Stage 1: while the first surface is not reached, |e_2(t)| <= e2_max + (m2 + c^2 e1_max) t, so
|e_1| reaches 0 no later than the smallest root t_1 of
``e1_max = (m1 - e2_max) t - (m2 + c^2 e1_max) t^2 / 2``, which exists iff
``(m1 - e2_max)^2 >= 2 e1_max (m2 + c^2 e1_max)`` (the gain condition; it also guarantees
|e_2| < m1 throughout stage 1). Stage 2: on e_1 = 0 the velocity error obeys
de_2/dt = -m2 sgn(e_2) and vanishes after at most |e_2(t_1)| / m2. The bound
``t_conv = t_1 + (e2_max + (m2 + c^2 e1_max) t_1) / m2`` is ``ObserverGains.convergence_time``;
``ObserverGains.design`` picks m1, m2 so that it is below a requested time (a fraction of the
contact duration).

Discrete implementation (1 kHz, as on the robot). The sign functions are discretised
implicitly (Acary & Brogliato, Syst. Control Lett. 59, 2010): ``x+ = x + h m sgn(target - x+)``
has the unique solution ``x+ = x + clip(target - x, -h m, h m)``, which reaches the surface in
finite time and stays on it without numerical chattering. The equivalent value of stage 1 is
then exactly the applied correction rate; it is optionally smoothed by a first-order filter of
time constant ``tau_eq`` (useful with force noise). In flight the observer predicts with the
model of Fig. 3: free flight (1) and the floor impact (3), with the same Zeno rest threshold
as the plant. Contact is declared when the measured force exceeds ``contact_threshold``.

Also here: the error bound of Section IV-B, ``observer_error_map`` (58) and ``observer_delta``
(57)-(63).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from systems._validation import require_positive, require_range
from systems.dribbling.ball import BallParams
from systems.dribbling.hand import HAND_STATE_SIZE
from systems.vec3 import cross

OBSERVER_PERIOD = 1e-3

FLIGHT = 0
CONTACT = 1


@dataclass(frozen=True)
class ObserverGains:
    """Gains M = diag(m1, m2) of (51)-(55) (constant, a special case of M(xhat)).

    Attributes:
        m1: gain of the position surface [m/s]; must exceed the velocity error bound.
        m2: gain of the velocity surface [m/s^2].
        tau_eq: time constant of the equivalent-value filter [s]; 0 = no filter.
    """

    m1: float = 12.0
    m2: float = 150.0
    tau_eq: float = 0.0

    def __post_init__(self):
        require_positive("ObserverGains.m1", self.m1)
        require_positive("ObserverGains.m2", self.m2)
        require_range("ObserverGains.tau_eq", self.tau_eq, 0.0, None)

    def satisfies_condition(self, ball: BallParams, e1_max: float, e2_max: float) -> bool:
        """The finite-time condition (m1 - e2_max)^2 >= 2 e1_max (m2 + c^2 e1_max), m1 > e2_max."""
        c2 = ball.K_H / ball.m_B
        return self.m1 > e2_max and (self.m1 - e2_max) ** 2 >= 2 * e1_max * (self.m2 + c2 * e1_max)

    def convergence_time(self, ball: BallParams, e1_max: float, e2_max: float) -> float:
        """Upper bound of the convergence time in contact (module docstring); inf if the
        condition fails."""
        require_range("e1_max", e1_max, 0.0, None)
        require_range("e2_max", e2_max, 0.0, None)
        if not self.satisfies_condition(ball, e1_max, e2_max):
            return float("inf")
        c2 = ball.K_H / ball.m_B
        a = 0.5 * (self.m2 + c2 * e1_max)
        b = self.m1 - e2_max
        t1 = 0.0 if e1_max == 0 else (b - np.sqrt(max(b * b - 4 * a * e1_max, 0.0))) / (2 * a)
        return float(t1 + (e2_max + 2 * a * t1) / self.m2)

    @classmethod
    def design(cls, ball: BallParams, e1_max: float = 0.05, e2_max: float = 3.0,
               t_converge: float = 0.08, tau_eq: float = 0.0) -> "ObserverGains":
        """Gains whose convergence-time bound is at most ``t_converge`` for the error bound
        (|e1| <= e1_max [m], |e2| <= e2_max [m/s]); ``ValueError`` if no gains up to 1e4 x do."""
        require_range("e1_max", e1_max, 0.0, None)
        require_positive("e2_max", e2_max)
        require_positive("t_converge", t_converge)
        c2 = ball.K_H / ball.m_B
        m2 = 3.0 * e2_max / t_converge
        for _ in range(40):
            m1 = e2_max + 2.0 * np.sqrt(2 * e1_max * (m2 + c2 * e1_max)) + 1e-9
            gains = cls(m1=float(m1), m2=float(m2), tau_eq=tau_eq)
            if gains.convergence_time(ball, e1_max, e2_max) <= t_converge:
                return gains
            m2 *= 1.3
        raise ValueError(f"t_converge = {t_converge} s is too short for e1_max = {e1_max} m, "
                         f"e2_max = {e2_max} m/s (no gains found)")


def measured_ball_position(ball: BallParams, force, z_hand):
    """y_B of (54): ball position from the hand force F (>= 0, compressive) and hand position."""
    return np.asarray(force) / ball.K_H - ball.r_B + np.asarray(z_hand)


def _flight_step(ball: BallParams, z, v, h):
    """Exact free flight (1) over ``h`` with the floor impact (3) and the Zeno rest rule."""
    g, r = ball.g, ball.r_B
    remaining = h
    for _ in range(8):
        z_end = z + v * remaining - 0.5 * g * remaining * remaining
        if z_end >= r:
            return z_end, v - g * remaining
        # Impact within the step.
        s = math.sqrt(max(v * v + 2 * g * (z - r), 0.0))
        tau = min(max((v + s) / g, 0.0), remaining)
        v_minus = -s
        remaining -= tau
        if -v_minus < ball.v_rest:
            return r, 0.0
        z, v = r, -ball.COR * v_minus
    return max(z, r), v


def _contact_step(ball: BallParams, z, v, h, hand):
    """Exact solution of (2) over [t, t + h] for the hand z(t + s) = z + zdot s + zddot s^2/2.

    With the polynomial forcing the particular solution is x_p = al0 + a1 s + a2 s^2,
    al0 = a0 - r_B - g/c^2 - 2 a2/c^2, plus the homogeneous C cos(cs) + D sin(cs).
    """
    a0, a1, a2 = hand[0], hand[1], 0.5 * hand[2]
    c = math.sqrt(ball.K_H / ball.m_B)
    al0 = a0 - ball.r_B - ball.g / (c * c) - 2 * a2 / (c * c)
    C = z - al0
    D = (v - a1) / c
    ch, sh = math.cos(c * h), math.sin(c * h)
    z_new = al0 + a1 * h + a2 * h * h + C * ch + D * sh
    v_new = a1 + 2 * a2 * h - C * c * sh + D * c * ch
    return z_new, v_new


class SlidingModeBallObserver1D(LeafSystem):
    """Hybrid observer of Fig. 18: sliding mode (51)-(55) in contact, prediction in flight.

    Discrete system with period ``period`` (default 1 ms), in predictor form: the update at
    t_k corrects the estimate of x(t_k) with the sample y(t_k) and stores the model prediction
    of x(t_k + h). The output during [t_k, t_k + h) is therefore the estimate for the next
    sample instant, which is what another 1 kHz system (or a logger) reads at t_k + h.

    Input ports:
        ``hand_force`` (1): measured force F [N] the ball exerts on the hand, world +z,
            compressive positive: F = K_H (z_B + r_B - z) in contact (the negative of the
            ball's ``contact_force``), plus sensor noise.
        ``hand_state`` (3): ``[z, zdot, zddot]`` of the hand-spring anchor.
    Output ports:
        ``ball_state_estimate`` (2): ``[zhat_B, zhatdot_B]``.
        ``observer_mode`` (1): 0 flight (prediction), 1 contact (sliding mode).
    Discrete state groups: estimate ``[zhat_B, zhatdot_B]``; mode; ``w``, the filtered
        equivalent value (estimate of the velocity error).
    """

    def __init__(self, ball: BallParams = BallParams(), gains: ObserverGains | None = None, *,
                 period: float = OBSERVER_PERIOD, contact_threshold: float = 0.05,
                 initial_estimate=(0.5, 0.0)):
        super().__init__()
        if not isinstance(ball, BallParams):
            raise ValueError(f"ball must be a BallParams, got {type(ball).__name__}")
        self.ball = ball
        self.gains = gains if gains is not None else ObserverGains.design(ball)
        self.period = require_positive("period", period)
        self.contact_threshold = require_range("contact_threshold", contact_threshold, 0.0, None)
        z0, v0 = (float(initial_estimate[0]), float(initial_estimate[1]))
        self._estimate = self.DeclareDiscreteState(np.array([z0, v0]))
        self._mode = self.DeclareDiscreteState(np.array([float(FLIGHT)]))
        self._filter = self.DeclareDiscreteState(np.array([0.0]))
        self._force_port = self.DeclareVectorInputPort("hand_force", 1)
        self._hand_port = self.DeclareVectorInputPort("hand_state", HAND_STATE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.DeclareStateOutputPort("ball_state_estimate", self._estimate)
        self.DeclareStateOutputPort("observer_mode", self._mode)
        # Constants of the 1 kHz update.
        h = self.period
        self._lim1 = h * self.gains.m1
        self._lim2 = h * self.gains.m2
        self._alpha = 1.0 if self.gains.tau_eq == 0 else h / (self.gains.tau_eq + h)

    def set_initial_estimate(self, context, z_hat: float, zdot_hat: float) -> None:
        """Set the estimate of x(t) at the context's time (mode flight, filter empty)."""
        context.SetDiscreteState(self._estimate, np.array([float(z_hat), float(zdot_hat)]))
        context.SetDiscreteState(self._mode, np.array([float(FLIGHT)]))
        context.SetDiscreteState(self._filter, np.array([0.0]))

    def _update(self, context, discrete_state):
        est = context.get_discrete_state(self._estimate)
        z, v = est.GetAtIndex(0), est.GetAtIndex(1)
        was_contact = context.get_discrete_state(self._mode).GetAtIndex(0) == CONTACT
        w = context.get_discrete_state(self._filter).GetAtIndex(0)
        force = self._force_port.Eval(context)[0]
        hand = self._hand_port.Eval(context)
        h = self.period
        b = self.ball
        if force > self.contact_threshold:
            mode = CONTACT
            if not was_contact:
                w = 0.0
            y = force / b.K_H - b.r_B + hand[0]            # (54)
            dz = min(max(y - z, -self._lim1), self._lim1)  # implicit m1 sgn(y - zhat1)
            z += dz
            w += self._alpha * (dz / h - w)                # equivalent value of stage 1
            dv = min(max(w, -self._lim2), self._lim2)      # implicit m2 sgn(v2 - zhat2)
            v += dv
            w -= dv
            z, v = _contact_step(b, z, v, h, hand)         # model part of (55): predict t_k + h
        else:
            mode = FLIGHT
            w = 0.0
            z, v = _flight_step(b, z, v, h)
        discrete_state.get_mutable_vector(self._estimate).SetFromVector([z, v])
        discrete_state.get_mutable_vector(self._mode).SetAtIndex(0, float(mode))
        discrete_state.get_mutable_vector(self._filter).SetAtIndex(0, w)


# ---- Observer stability over the unobserved phase, Section IV-B -------------------------

def observer_error_map(COR: float, t3: float) -> np.ndarray:
    """III_M_I of (58) as printed: [[-1, -COR t3], [0, -COR]].

    (The product (43)(40)(35) of the printed partial maps is [[-1, COR (t3 - t2) - t2],
    [0, COR]]; the paper's (58) and (60) use the form above, which is what (63) is built on.)
    """
    require_range("COR", COR, 0.0, 1.0, lo_open=True, hi_open=True)
    require_range("t3", t3, 0.0, None)
    return np.array([[-1.0, -COR * t3], [0.0, -COR]])


def observer_delta(eps: float, COR: float, t3: float) -> float:
    """delta(eps) = eps a1 of (63).

    B_III (radius eps at contact start t3) maps back to t1 as the ellipse (60)-(61),
    e_I^T M^T M e_I = eps^2 with M = (58); its smaller semi-axis is eps a1 with
    a1 = 1 / sqrt(lambda_max(M^T M)). Any initial error in the ball of radius delta at t1
    stays within eps at t3 (Definition 1).
    """
    require_positive("eps", eps)
    M = observer_error_map(COR, t3)
    lam_max = float(np.max(np.linalg.eigvalsh(M.T @ M)))
    return float(eps / np.sqrt(lam_max))



# ==== 3-D ball observer from the contact wrench, Sec. IV-D =================================
def _pt1_alpha(cutoff_hz: float, h: float) -> float:
    """Step factor of a first-order lag 1 / (tau s + 1), tau = 1 / (2 pi f), discretised exactly (ZOH)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * h)


@dataclass(frozen=True)
class BallObserver3DParams:
    """Parameters of ``BallObserver3D``.

    Attributes:
        pre_filter_hz: corner of the second-order delay element (two equal first-order lags,
            critically damped) on the raw wrench [Hz] (Sec. IV-D: "second-order delay
            element"; the corner is not stated; 200 Hz keeps the group delay at 1.6 ms).
        post_filter_hz: corner of the third-order delay element (three equal first-order
            lags) on the position estimate [Hz] (not stated; 25 Hz: group delay 19 ms).
        contact_threshold: |F| [N] above which the hand is in contact (sliding mode); 3 N is
            above the wrench estimator's error out of contact in the arm simulation (1.4 N max).
        lateral_threshold: |F| [N] below which only the vertical channel is corrected (10 N):
            the contact point of (64) moves by |Delta M| / |F| for a moment error Delta M of the
            estimated wrench; in the full arm simulation the horizontal error of (64)-(65) is
            up to 27 mm for |F| = 3-5 N, 17 mm for 8-12 N, 7 mm for 12-20 N and 0.7 mm above 20 N.
        lateral_tau_eq: equivalent-value filter of the horizontal channels [s] (0.1 s): their
            measurement (64) scatters by ~1 cm between samples at moderate forces, which the
            vertical channel's 20 ms filter would turn into velocity errors of ~0.5 m/s; the
            horizontal ball velocity changes slowly (only through the hand tilt).
        spin_model: predict the ball's spin and its effect on the floor bounce (needs the
            ``hand_spatial_velocity`` input; see the class docstring). Not in the paper.
        inertia_factor: I_B / (m_B r_B^2) of the ball (2/3, thin shell, as ``Ball6D``).
        lateral_fraction: the horizontal channels are also off while |F| is below this share of
            the largest |F| of the current contact (0.6): the falling edge of a contact, where the
            load-compensation error is largest relative to |F|.
        gains: sliding-mode gains (m1, m2) per axis; default ``ObserverGains.design`` for the
            finger stiffness at the nominal contact point with ``tau_eq``.
        tau_eq: equivalent-value filter time constant [s] of the default gains (20 ms, the
            1-DoF observer's recommendation with a noisy force: the contact point of (64) moves
            by |Delta M| / |F| for a moment error Delta M of the estimated wrench, and without the
            filter a 1 cm jump at the end of a contact becomes a 1 m/s velocity error).
        period: update period [s] (1 ms).
    """

    pre_filter_hz: float = 200.0
    post_filter_hz: float = 25.0
    contact_threshold: float = 3.0
    lateral_threshold: float = 10.0
    lateral_fraction: float = 0.6
    lateral_tau_eq: float = 0.1
    spin_model: bool = True
    inertia_factor: float = 2.0 / 3.0
    gains: ObserverGains | None = None
    tau_eq: float = 0.02
    period: float = OBSERVER_PERIOD

    def __post_init__(self):
        require_positive("BallObserver3DParams.pre_filter_hz", self.pre_filter_hz)
        require_positive("BallObserver3DParams.post_filter_hz", self.post_filter_hz)
        require_range("BallObserver3DParams.contact_threshold", self.contact_threshold, 0.0, None, lo_open=True)
        require_range("BallObserver3DParams.lateral_threshold", self.lateral_threshold, 0.0, None)
        require_range("BallObserver3DParams.lateral_fraction", self.lateral_fraction, 0.0, 1.0)
        require_range("BallObserver3DParams.lateral_tau_eq", self.lateral_tau_eq, 0.0, None)
        require_range("BallObserver3DParams.inertia_factor", self.inertia_factor, 0.0, 1.0, lo_open=True)
        require_range("BallObserver3DParams.tau_eq", self.tau_eq, 0.0, None)
        require_positive("BallObserver3DParams.period", self.period)
        nyquist = 0.5 / self.period
        for f in ("pre_filter_hz", "post_filter_hz"):
            if getattr(self, f) >= nyquist:
                raise ValueError(f"BallObserver3DParams.{f} = {getattr(self, f)!r} must be below the "
                                 f"Nyquist frequency {nyquist:g} Hz of period {self.period!r} s")
        if self.gains is not None and not isinstance(self.gains, ObserverGains):
            raise ValueError(f"BallObserver3DParams.gains = {self.gains!r} must be an ObserverGains")


class BallObserver3D(LeafSystem):
    """Hybrid 3-D ball observer from the contact wrench only (Sec. IV-D, Fig. 24 Sigma_Fil, Sigma_Obs).

    Every 1 ms (predictor form, as ``SlidingModeBallObserver1D``):
      1. the raw wrench is filtered by the second-order delay element (Sigma_Fil);
      2. in contact (|F| > threshold) the contact point follows from solidification (64) and
         the ball centre from (65) (``systems.dribbling.contact.ball_position_from_wrench``),
         mapped to {W} with the hand pose; each translation gets the sliding-mode correction of
         (51)-(55) (implicit sign discretisation, equivalent value as the velocity
         correction), then the model (4) predicts the next sample with the measured normal
         force: xddot = g + max(-F_x, 0) x_EE / m_B (the finger pushes the ball along +x_EE with
         minus the wrench's normal component; its tangential part is not used, see ``_update``);
      3. in flight the model predicts: free flight and the plant's Hunt-Crossley floor law (7)
         vertically (``floor``), constant horizontal velocity (the observer knows no spin, so the floor's
         friction on the horizontal motion is left to the next contact's correction);
      4. the position estimate passes the third-order delay element (three equal first-order
         lags); its velocity output is the exact derivative of the last lag,
         (y_2 - y_3) / tau, so position and velocity of the filtered estimate are consistent.

    Input ports:
        ``contact_wrench_EE`` (6): wrench of the ball on the hand, force first, about the {EE}
            origin, in {EE} (``ContactWrenchEstimator`` output or ``Ball6D.contact_wrench_EE``).
        ``hand_pose`` (12): p_WE, R_WE column-major of {EE} (measured).
        ``hand_spatial_velocity`` (6, optional): [omega_WE, v_WE] of {EE} (measured); enables
            the spin model (``BallObserver3DParams.spin_model``): in contact the ball is taken
            to roll on the finger (its surface point moves with the finger), which fixes the
            spin components perpendicular to the finger normal; at the predicted floor bounce
            the horizontal velocity changes as for a ball that reaches rolling on the floor,
            v+ = v- - k / (1 + k) v_c with v_c the contact-point velocity (12). Without it the
            finger friction's spin, turned into horizontal velocity at each bounce, makes the
            horizontal prediction drift (measured: 0.05-0.08 m/s per bounce in the arm case).
    Output ports:
        ``ball_state_estimate`` (6): [x_B_hat, xdot_B_hat] in {W} (raw observer).
        ``ball_position_filtered`` (3), ``ball_velocity_filtered`` (3): post-filtered, {W}.
        ``observer_mode`` (1): 0 flight (prediction), 1 contact (sliding mode).
    """

    FLOOR_SUBSTEPS = 8

    def __init__(self, ball: BallParams = BallParams(), finger=None, params: BallObserver3DParams | None = None, *,
                 floor=None, initial_estimate=((0.0, 0.6, 0.6), (0.0, 0.0, 0.0))):
        super().__init__()
        from systems.dribbling.contact import FingerParams, HuntCrossleyParams, finger_stiffness

        self.floor = HuntCrossleyParams() if floor is None else floor
        if not isinstance(self.floor, HuntCrossleyParams):
            raise ValueError(f"floor must be a HuntCrossleyParams, got {type(self.floor).__name__}")

        if not isinstance(ball, BallParams):
            raise ValueError(f"ball must be a BallParams, got {type(ball).__name__}")
        finger = FingerParams() if finger is None else finger
        if not isinstance(finger, FingerParams):
            raise ValueError(f"finger must be a FingerParams, got {type(finger).__name__}")
        params = BallObserver3DParams() if params is None else params
        if not isinstance(params, BallObserver3DParams):
            raise ValueError(f"params must be a BallObserver3DParams, got {type(params).__name__}")
        self.ball, self.finger, self.params = ball, finger, params
        K_nom = float(finger_stiffness(finger.nominal_contact, finger))
        self.gains = params.gains or ObserverGains.design(ball.with_(K_H=K_nom), tau_eq=params.tau_eq)
        x0 = np.concatenate([np.asarray(initial_estimate[0], float), np.asarray(initial_estimate[1], float)])
        if x0.size != 6 or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_estimate = {initial_estimate!r} must be (position (3), velocity (3)), finite")
        h = params.period
        self._h = h
        self._a_pre = _pt1_alpha(params.pre_filter_hz, h)
        self._a_post = _pt1_alpha(params.post_filter_hz, h)
        self._tau_post = 1.0 / (2.0 * math.pi * params.post_filter_hz)
        self._lim1 = h * self.gains.m1
        self._lim2 = h * self.gains.m2
        self._alpha_eq = 1.0 if self.gains.tau_eq == 0 else h / (self.gains.tau_eq + h)
        self._gvec = np.array([0.0, 0.0, -ball.g])
        self._lateral_threshold2 = params.lateral_threshold ** 2
        a_lat = h / (params.lateral_tau_eq + h)
        self._alpha_eq_axes = np.array([a_lat, a_lat, self._alpha_eq])
        self._est = self.DeclareDiscreteState(x0)
        self._mode = self.DeclareDiscreteState(np.array([float(FLIGHT)]))
        self._w = self.DeclareDiscreteState(np.zeros(3))
        self._pre = self.DeclareDiscreteState(np.zeros(12))
        self._post = self.DeclareDiscreteState(np.tile(x0[:3], 3))
        self._peak = self.DeclareDiscreteState(np.zeros(1))  # largest |F| of the current contact
        self._wrench_port = self.DeclareVectorInputPort("contact_wrench_EE", 6)
        self._pose_port = self.DeclareVectorInputPort("hand_pose", 12)
        self._hvel_port = self.DeclareVectorInputPort("hand_spatial_velocity", 6)
        self._spin = self.DeclareDiscreteState(np.zeros(4))  # [omega_hat (3), on-floor flag]
        self._k_roll = params.inertia_factor / (1.0 + params.inertia_factor)
        self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._update)
        self.DeclareStateOutputPort("ball_state_estimate", self._est)
        deps = {self.xd_ticket()}  # outputs are functions of the state only
        self.DeclareVectorOutputPort("ball_position_filtered", 3, self._calc_pos, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("ball_velocity_filtered", 3, self._calc_vel, prerequisites_of_calc=deps)
        self.DeclareStateOutputPort("observer_mode", self._mode)

    def set_initial_estimate(self, context, position, velocity=(0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)) -> None:
        """Estimate of the ball at the context's time (flight mode, filters at rest there;
        ``omega`` the spin estimate of the spin model)."""
        p = np.asarray(position, float)
        context.SetDiscreteState(self._est, np.concatenate([p, np.asarray(velocity, float)]))
        context.SetDiscreteState(self._mode, np.array([float(FLIGHT)]))
        context.SetDiscreteState(self._w, np.zeros(3))
        context.SetDiscreteState(self._pre, np.zeros(12))
        context.SetDiscreteState(self._post, np.tile(p, 3))
        context.SetDiscreteState(self._peak, np.zeros(1))
        context.SetDiscreteState(self._spin, np.concatenate([np.asarray(omega, float), [0.0]]))

    def _vertical_flight_step(self, z, v, h):
        """Vertical prediction over h: free flight (4) and, below z = r_B, the same Hunt-Crossley
        floor law (7) as the plant (``contact.hunt_crossley_force``), integrated with RK4 on
        ``FLOOR_SUBSTEPS`` substeps (the floor contact lasts ~13 ms; its period 26 ms)."""
        from systems.dribbling.contact import hunt_crossley_force

        r, g, m, hc = self.ball.r_B, self.ball.g, self.ball.m_B, self.floor
        z_free = z + v * h - 0.5 * g * h * h
        if z >= r and z_free >= r:
            return z_free, v - g * h

        def acc(zz, vv):
            return -g + float(hunt_crossley_force(r - zz, -vv, hc)) / m

        dt = h / self.FLOOR_SUBSTEPS
        for _ in range(self.FLOOR_SUBSTEPS):
            k1z, k1v = v, acc(z, v)
            k2z, k2v = v + 0.5 * dt * k1v, acc(z + 0.5 * dt * k1z, v + 0.5 * dt * k1v)
            k3z, k3v = v + 0.5 * dt * k2v, acc(z + 0.5 * dt * k2z, v + 0.5 * dt * k2v)
            k4z, k4v = v + dt * k3v, acc(z + dt * k3z, v + dt * k3v)
            z += dt * (k1z + 2 * k2z + 2 * k3z + k4z) / 6.0
            v += dt * (k1v + 2 * k2v + 2 * k3v + k4v) / 6.0
        return z, v

    def _calc_pos(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._post).get_value()[6:9])

    def _calc_vel(self, context, output):
        y = context.get_discrete_state(self._post).get_value()
        output.SetFromVector((y[3:6] - y[6:9]) / self._tau_post)

    def _update(self, context, discrete_state):
        from systems.dribbling.ball import pose_from_vector
        from systems.dribbling.contact import ball_position_from_wrench

        est = context.get_discrete_state(self._est).get_value().copy()
        pos, vel = est[:3], est[3:]
        was_contact = context.get_discrete_state(self._mode).GetAtIndex(0) == CONTACT
        w = context.get_discrete_state(self._w).get_value().copy()
        pre = context.get_discrete_state(self._pre).get_value().copy()
        post = context.get_discrete_state(self._post).get_value().copy()
        raw = self._wrench_port.Eval(context)
        p_WE, R_WE = pose_from_vector(self._pose_port.Eval(context))
        h, b = self._h, self.ball
        # 1. second-order delay element on the raw wrench
        pre[:6] += self._a_pre * (raw - pre[:6])
        pre[6:] += self._a_pre * (pre[:6] - pre[6:])
        wrench = pre[6:]
        r_EB = None
        F2 = float(wrench[:3] @ wrench[:3])
        if F2 > self.params.contact_threshold ** 2:
            r_EB = ball_position_from_wrench(wrench, self.finger, b.r_B)  # (64)-(65)
        peak = context.get_discrete_state(self._peak).GetAtIndex(0)
        spin = context.get_discrete_state(self._spin).get_value()
        omega, on_floor = spin[:3].copy(), spin[3] > 0.5
        use_spin = self.params.spin_model and self._hvel_port.HasValue(context)
        if r_EB is not None:
            mode = CONTACT
            if not was_contact:
                w[:] = 0.0
            y = p_WE + R_WE @ r_EB
            e1 = y - pos
            dz = np.clip(e1, -self._lim1, self._lim1)        # implicit m1 sgn(y - xhat1)
            pos = pos + dz
            # equivalent value: defined on the first sliding surface only (the step reached it);
            # off the surface the saturated rate m1 says nothing about the velocity error
            on_surface = np.abs(e1) <= self._lim1
            w = np.where(on_surface, w + self._alpha_eq_axes * (dz / h - w), 0.0)
            F_abs = math.sqrt(F2)
            peak = F_abs if not was_contact else max(peak, F_abs)
            if F2 < self._lateral_threshold2 or F_abs < self.params.lateral_fraction * peak:
                # weak contact: (65) is unreliable tangentially (see lateral_threshold): no
                # horizontal correction and no remaining horizontal equivalent value
                pos[:2] -= dz[:2]
                w[:2] = 0.0
            dv = np.clip(w, -self._lim2, self._lim2)         # implicit m2 sgn(v2 - xhat2)
            vel = vel + dv
            w -= dv
            # model (4) driven by the measured normal force (the finger pushes along +x_EE);
            # the tangential part of an estimated wrench is mostly load-compensation error
            # (~1 N in the arm simulation, i.e. 1.7 m/s^2 of spurious lateral acceleration)
            acc = self._gvec + max(-float(wrench[0]), 0.0) * R_WE[:, 0] / b.m_B
            pos = pos + vel * h + 0.5 * acc * h * h
            vel = vel + acc * h
            if use_spin:
                # spin model: the ball rolls on (sticks to) the finger, so its surface point at
                # the contact moves with the finger: r n x omega = (v_finger - v_ball)_t, i.e.
                # omega_perp = -n x (v_finger - v_ball)_t / r (the part along n is unobservable)
                n = R_WE[:, 0]
                hv = self._hvel_port.Eval(context)
                p_c = pos - b.r_B * n
                dv_t = hv[3:] + cross(hv[:3], p_c - p_WE) - vel
                dv_t = dv_t - (dv_t @ n) * n
                omega = -cross(n, dv_t) / b.r_B + (omega @ n) * n
        else:
            mode = FLIGHT
            w[:] = 0.0
            pos[:2] = pos[:2] + vel[:2] * h
            pos[2], vel[2] = self._vertical_flight_step(pos[2], vel[2], h)
            if use_spin:
                if pos[2] < b.r_B and not on_floor:
                    # floor bounce with friction (12): the contact point's horizontal velocity
                    # v_c = v + omega x (0, 0, -r) goes to zero (rolling), the ball keeping
                    # k / (1 + k) of it as a change of its velocity, k = I / (m r^2)
                    v_c = np.array([vel[0] - b.r_B * omega[1], vel[1] + b.r_B * omega[0]])
                    vel[:2] -= self._k_roll * v_c
                    omega[0], omega[1] = -vel[1] / b.r_B, vel[0] / b.r_B
                    on_floor = True
                elif pos[2] >= b.r_B:
                    on_floor = False
        # 4. third-order delay element on the position estimate
        post[0:3] += self._a_post * (pos - post[0:3])
        post[3:6] += self._a_post * (post[0:3] - post[3:6])
        post[6:9] += self._a_post * (post[3:6] - post[6:9])
        discrete_state.get_mutable_vector(self._est).SetFromVector(np.concatenate([pos, vel]))
        discrete_state.get_mutable_vector(self._mode).SetAtIndex(0, float(mode))
        discrete_state.get_mutable_vector(self._w).SetFromVector(w)
        discrete_state.get_mutable_vector(self._pre).SetFromVector(pre)
        discrete_state.get_mutable_vector(self._post).SetFromVector(post)
        discrete_state.get_mutable_vector(self._peak).SetAtIndex(0, peak if mode == CONTACT else 0.0)
        discrete_state.get_mutable_vector(self._spin).SetFromVector(np.concatenate([omega, [float(on_floor)]]))
