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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import Context, LeafSystem

from systems.common.validation import check_fields, require_positive, require_range
from systems.dribbling.ball1d import BallParams
from systems.dribbling.hand import HAND_STATE_SIZE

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
        check_fields(self)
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


@dataclass(frozen=True)
class ObserverDesign:
    """What the observer gains are designed for (``ObserverGains.design``) and when it declares
    contact. The defaults are the module's: 5 cm, 3 m/s, 80 ms, no filter.

    Attributes:
        e1_max: bound of the position error |e1| at the start of a contact [m], >= 0.
        e2_max: bound of the velocity error |e2| at the start of a contact [m/s], > 0.
        t_converge: the required convergence time of the sliding mode [s], > 0.
        tau_eq: time constant of the equivalent-value filter [s], >= 0 (0: none).
        contact_threshold: force above which the observer declares contact [N], > 0; None:
            max(0.05, 5 x the force-noise std).
    """

    e1_max: float = 0.05
    e2_max: float = 3.0
    t_converge: float = 0.08
    tau_eq: float = 0.0
    contact_threshold: float | None = None

    def __post_init__(self):
        check_fields(self)
        require_range("ObserverDesign.e1_max", self.e1_max, 0.0, None)
        require_positive("ObserverDesign.e2_max", self.e2_max)
        require_positive("ObserverDesign.t_converge", self.t_converge)
        require_range("ObserverDesign.tau_eq", self.tau_eq, 0.0, None)
        if self.contact_threshold is not None:
            require_positive("ObserverDesign.contact_threshold", self.contact_threshold)

    def gains(self, ball: BallParams) -> ObserverGains:
        """``ObserverGains.design`` for ``ball`` with this design's bounds."""
        return ObserverGains.design(ball, self.e1_max, self.e2_max, self.t_converge, self.tau_eq)


def measured_ball_position(ball: BallParams, force: ArrayLike, z_hand: ArrayLike) -> np.ndarray:
    """y_B of (54): ball position from the hand force F (>= 0, compressive) and hand position."""
    return np.asarray(force) / ball.K_H - ball.r_B + np.asarray(z_hand)


def _flight_step(ball: BallParams, z, v, h):
    """Exact free flight (1) over ``h`` with the floor impacts (3) and the Zeno rest rule.

    Every impact within the step is taken (no cap): after an impact at speed v the bounces that
    follow last 2 v COR / (g (1 - COR)) in all (the Zeno time of (3)); when the rest of the step
    covers them the ball is at rest at its end, otherwise each bounce is shorter than the rest
    of the step only finitely often (COR^k v >= v_rest)."""
    g, r = ball.g, ball.r_B
    remaining = h
    while True:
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
        if ball.COR < 1.0 and remaining >= 2.0 * v / (g * (1.0 - ball.COR)):   # all further bounces end in the step
            return r, 0.0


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

    .. pydrake_system::

        name: SlidingModeBallObserver1D
        input_ports:
        - hand_force
        - hand_state
        output_ports:
        - ball_state_estimate
        - observer_mode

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
                 initial_estimate: Sequence[float] | np.ndarray = (0.5, 0.0)) -> None:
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

    def set_initial_estimate(self, context: Context, z_hat: float, zdot_hat: float) -> None:
        """Set the estimate of x(t) at the context's time (mode flight, filter empty)."""
        context.SetDiscreteState(self._estimate, np.array([float(z_hat), float(zdot_hat)]))
        context.SetDiscreteState(self._mode, np.array([float(FLIGHT)]))
        context.SetDiscreteState(self._filter, np.array([0.0]))

    def _update(self, context, discrete_state):
        # ``discrete_state`` arrives holding the context's values: read and write its views.
        est = discrete_state.get_mutable_value(self._estimate)
        mode_v = discrete_state.get_mutable_value(self._mode)
        filt = discrete_state.get_mutable_value(self._filter)
        z, v = est[0], est[1]
        was_contact = mode_v[0] == CONTACT
        w = filt[0]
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
        est[0], est[1] = z, v
        mode_v[0] = mode
        filt[0] = w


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
