"""Losing gracefully: detect a lost ball from the arm's own sensing and hold the arm safely.

``BallLossSupervisor`` (1 kHz, discrete) decides from what the controller knows (the ball
observer's contact mode, i.e. the measured contact force, and its ball estimate) that the ball
is lost:

* no contact: no hand contact for ``no_contact_cycles`` (2) hand periods T after the last one,
  or none at all by ``first_contact_time`` (the ramp-in and three periods), the same rule as the
  simulations' lost-ball monitor but on the estimated contact, not the true one;
* out of reach: the ball estimate more than ``reach_radius`` horizontally from the set-point's
  path: the arc in (phi_des, d_des) of (85) from the previous set-point to the present one (just
  the present one before the first change). A commanded set-point change (Fig. 35: 45 deg in
  phi_B, 0.49 m away) moves the goal, not the ball; while the following of (85)-(87) steers the
  ball along that arc it is in reach, and out of it only when it leaves the region the hand is
  commanded through (the hand would have to chase it out of its workspace).

The decision latches: the output ``hold`` switches to 1 and stays. The arm controllers then stop
chasing (``DribblingController``'s ``hold`` input for the Cartesian LWR loop, ``HoldingTrajectory``
for the joint-space plan of the elastic arm): the reference leaves its motion on a two-point
Hermite polynomial (``systems.common.hermite.stop_polynomial``) that matches its derivatives
at the switch and comes to rest within ``DribblingControllerParams.hold_stop_duration`` at a
rest pose the arm started from,
so speeds and torques stay bounded by the stop's polynomial and no longer follow the ball.

The paper (Haddadin et al., T-RO 2018) has no loss handling; the rule, the latching and the
defaults are this library's choices.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common.hermite import bounded_stop, polynomial_derivatives
from systems.common.validation import check_fields, require_positive, require_range, require_vector
from systems.dribbling.hand import HandParams

#: Reasons of a hold (``BallLossSupervisor``'s ``hold_state`` [2]).
HOLD_REASONS = {0: None, 1: "no_contact", 2: "out_of_reach"}


@dataclass(frozen=True)
class SafeHoldParams:
    """When the ball counts as lost and how the arm stops.

    Attributes:
        cycle: the hand period T [s] (0.52, the Fig. 11 cycle), > 0.
        no_contact_cycles: periods without estimated hand contact after which the ball is lost
            (2), > 0.
        first_contact_time: time [s] by which the first contact must have come (2.06: the
            0.5 s ramp-in and three periods), >= 0.
        reach_radius: horizontal distance [m] of the ball estimate from the set-point's path
            (module docstring) beyond which the ball is out of reach (0.25 m: twice the nominal drift bound of the
            elastic arm, 0.12 m; the LWR's hand stays within 0.4 m of its nominal posture), > 0.
        period: update period [s] (1 ms).

    The stop's duration is ``DribblingControllerParams.hold_stop_duration`` (one value for both
    arms).
    """

    cycle: float = 0.52
    no_contact_cycles: float = 2.0
    first_contact_time: float = 2.06
    reach_radius: float = 0.25
    period: float = 1e-3

    def __post_init__(self):
        check_fields(self)
        require_positive("SafeHoldParams.cycle", self.cycle)
        require_positive("SafeHoldParams.no_contact_cycles", self.no_contact_cycles)
        require_range("SafeHoldParams.first_contact_time", self.first_contact_time, 0.0, None)
        require_positive("SafeHoldParams.reach_radius", self.reach_radius)
        require_positive("SafeHoldParams.period", self.period)


def safe_hold_params_for(hand: HandParams) -> SafeHoldParams:
    """The ``SafeHoldParams`` of a hand trajectory ``hand`` (a ``HandParams``): its period and
    the first contact due by the ramp-in plus three periods (the lost-ball monitor's rule)."""
    return SafeHoldParams(cycle=hand.T, first_contact_time=hand.ramp_duration + 3.0 * hand.T)


class BallLossSupervisor(LeafSystem):
    """Latches ``hold`` when the ball is lost (module docstring).

    .. pydrake_system::

        name: BallLossSupervisor
        input_ports:
        - observer_mode
        - ball_position_estimate
        - setpoint
        output_ports:
        - hold
        - hold_state

    Input ports:
        ``observer_mode`` (1): the ball observer's mode, 1 in hand contact (``BallObserver3D``).
        ``ball_position_estimate`` (3): the observed ball in {W} [m].
        ``setpoint`` (2): [phi_des rad, d_des m] of (85).
    Output ports:
        ``hold`` (1): 1 once the ball is lost, else 0.
        ``hold_state`` (4): [hold, onset time (-1 before), reason (``HOLD_REASONS``), last
            contact time (-1 before the first)].
    Discrete state: ``hold_state`` (4) and the set-point memory (4): [phi, d] of the previous
    and of the present set-point (NaN before the first update).
    """

    def __init__(self, params: SafeHoldParams | None = None) -> None:
        super().__init__()
        params = SafeHoldParams() if params is None else params
        if not isinstance(params, SafeHoldParams):
            raise ValueError(f"params must be a SafeHoldParams, got {type(params).__name__}")
        self.params = params
        self._state = self.DeclareDiscreteState(np.array([0.0, -1.0, 0.0, -1.0]))
        self._memory = self.DeclareDiscreteState(np.full(4, np.nan))
        self._mode = self.DeclareVectorInputPort("observer_mode", 1)
        self._pos = self.DeclareVectorInputPort("ball_position_estimate", 3)
        self._sp = self.DeclareVectorInputPort("setpoint", 2)
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._update)
        self.DeclareVectorOutputPort("hold", 1, lambda c, o: o.SetFromVector(c.get_discrete_state(self._state).get_value()[:1]),
                                     prerequisites_of_calc={self.xd_ticket()})
        self.DeclareStateOutputPort("hold_state", self._state)

    @staticmethod
    def remember(memory: ArrayLike, setpoint: ArrayLike) -> np.ndarray:
        """The next set-point memory [previous phi, d, present phi, d] (a pure function)."""
        m = np.array(memory, float)
        sp = np.asarray(setpoint, float)
        if np.isnan(m[2]):
            return np.concatenate([sp, sp])
        if not np.array_equal(m[2:], sp):
            return np.concatenate([m[2:], sp])
        return m

    @staticmethod
    def distance_to_path(x_B: ArrayLike, setpoint: ArrayLike, previous: ArrayLike | None = None,
                         samples: int = 33) -> float:
        """Horizontal distance [m] of ``x_B`` from the set-point positions (-d sin(phi), d cos(phi))
        along the arc from ``previous`` to ``setpoint`` (linear in phi and d; the set-point alone
        when ``previous`` is None), sampled at ``samples`` points."""
        x = np.asarray(x_B, float)
        a = np.asarray(setpoint, float)
        b = a if previous is None else np.asarray(previous, float)
        s = np.linspace(0.0, 1.0, samples)[:, None]
        phi_d = b + s * (a - b)
        pts = np.column_stack([-phi_d[:, 1] * np.sin(phi_d[:, 0]), phi_d[:, 1] * np.cos(phi_d[:, 0])])
        return float(np.min(np.hypot(pts[:, 0] - x[0], pts[:, 1] - x[1])))

    def decide(self, t: float, state: ArrayLike, in_contact: bool, x_B: ArrayLike, setpoint: ArrayLike,
               previous_setpoint: ArrayLike | None = None) -> np.ndarray:
        """The next ``hold_state`` from the present one (a pure function, also for tests);
        ``previous_setpoint`` starts the set-point's path (module docstring)."""
        p = self.params
        s = np.array(state, float)
        x_B = np.asarray(x_B, float)
        setpoint = np.asarray(setpoint, float)
        if in_contact:
            s[3] = t
        if s[0] > 0.5:
            return s
        last = s[3]
        reason = 0
        if (last < 0 and t > p.first_contact_time) or (last >= 0 and t - last > p.no_contact_cycles * p.cycle):
            reason = 1
        else:
            if self.distance_to_path(x_B, setpoint, previous_setpoint) > p.reach_radius:
                reason = 2
        if reason:
            s[0], s[1], s[2] = 1.0, t, float(reason)
        return s

    def _update(self, context, discrete_state):
        setpoint = self._sp.Eval(context)
        memory = self.remember(context.get_discrete_state(self._memory).get_value(), setpoint)
        s = self.decide(context.get_time(), context.get_discrete_state(self._state).get_value(),
                        bool(self._mode.Eval(context)[0] > 0.5), self._pos.Eval(context), setpoint,
                        previous_setpoint=memory[:2])
        discrete_state.get_mutable_vector(self._state).SetFromVector(s)
        discrete_state.get_mutable_vector(self._memory).SetFromVector(memory)


class HoldingTrajectory(LeafSystem):
    """A link-side trajectory [q, q', q'', q''', q''''] (5n) that, once ``hold`` is 1, leaves the
    input trajectory on the C^4 stop polynomial (degree 9, ``stop_polynomial`` with m = 5) from
    the input's derivatives at the switch to rest at ``q_rest`` within ``stop_duration``,
    stretched in time until no joint moves faster than ``max_speed`` (n, rad/s: the plan's
    peak speeds) or its speed at the switch (``bounded_stop``), and
    holds ``q_rest`` afterwards (module docstring). Before the hold it passes the input through.

    .. pydrake_system::

        name: HoldingTrajectory
        input_ports:
        - desired_trajectory
        - hold
        output_ports:
        - desired_trajectory

    Input ports:
        ``desired_trajectory`` (5n): the moving plan (e.g. ``TaskCorrectedTrajectory``).
        ``hold`` (1): ``BallLossSupervisor``'s output.
    Output ports:
        ``desired_trajectory`` (5n): the plan, or the stop and the hold.
    Discrete state (2 + 10n): [switch time (-1 before), the stop's duration, its coefficients (10 x n)].
    The output has direct feedthrough from ``desired_trajectory`` (the pass-through).
    """

    ORDER = 5   # q and four derivatives (systems.elastic.trajectory.N_DERIVATIVES + 1)

    def __init__(self, q_rest: ArrayLike, max_speed: ArrayLike, stop_duration: float = 0.5, period: float = 1e-3) -> None:
        super().__init__()
        self.q_rest = np.asarray(q_rest, float).ravel()
        if not np.all(np.isfinite(self.q_rest)):
            raise ValueError(f"q_rest = {q_rest!r} must be finite")
        n = self.n = self.q_rest.size
        self.max_speed = np.asarray(require_vector("max_speed", max_speed, n, 0.0, None), float)
        self.stop_duration = require_positive("stop_duration", stop_duration)
        self._state = self.DeclareDiscreteState(np.concatenate([[-1.0, 0.0], np.zeros(2 * self.ORDER * n)]))
        self._traj = self.DeclareVectorInputPort("desired_trajectory", self.ORDER * n)
        self._hold = self.DeclareVectorInputPort("hold", 1)
        self.DeclarePeriodicDiscreteUpdateEvent(require_positive("period", period), 0.0, self._update)
        self.DeclareVectorOutputPort("desired_trajectory", self.ORDER * n, self._calc, prerequisites_of_calc={
            self.time_ticket(), self.xd_ticket(), self.input_port_ticket(self._traj.get_index())})

    def _update(self, context, discrete_state):
        s = context.get_discrete_state(self._state).get_value()
        if s[0] < 0 and self._hold.Eval(context)[0] > 0.5:
            c, D = bounded_stop(self._traj.Eval(context).reshape(self.ORDER, self.n), self.q_rest, self.stop_duration,
                                self.max_speed)
            discrete_state.get_mutable_vector(self._state).SetFromVector(np.concatenate([[context.get_time(), D], c.ravel()]))

    def stop(self, c: np.ndarray, D: float, s: float) -> np.ndarray:
        """The stop's derivatives 0-4 (5, n) at s >= 0 after the switch (``c``: its coefficients,
        ``D`` its duration)."""
        if s >= D:
            out = np.zeros((self.ORDER, self.n))
            out[0] = self.q_rest
            return out
        return polynomial_derivatives(c, s, self.ORDER - 1)

    def _calc(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        if s[0] < 0:
            output.SetFromVector(self._traj.Eval(context))
            return
        c = s[2:].reshape(2 * self.ORDER, self.n)
        output.SetFromVector(self.stop(c, s[1], context.get_time() - s[0]).ravel())
