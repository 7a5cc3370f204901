"""The 1-DoF dribbling ball (1)-(3) of Haddadin et al. (T-RO 2018) for a known hand trajectory
(21)-(23) (with the optional ramp-in of Fig. 20), advanced by its exact closed-form flow between
events as a discrete system (``systems.dribbling.exact_flow.BallFlow``).

``HybridBall1D`` is the general component: its hand is an input, so it accepts any hand, and it
is integrated with witness-localised events. When the hand is the trajectory of a
``HandParams``, ``ExactBall1D`` computes the same motion without an integrator: at every sample
instant it holds the exact state (up to round-off; event times to about 1e-15 s), and a diagram
of 1 kHz systems around it has no continuous state, so no integrator stages, error control or
witness evaluations. It has no hand input; connect a ``HandTrajectory`` of the same
``HandParams`` wherever another system needs the hand.

An event search of the flow that stops at its iteration cap (a grazing touch of the hand) raises
``exact_flow.EventSearchError`` from the discrete update: the simulation stops with that error
instead of sampling a guessed event.
"""
from __future__ import annotations

import math

import numpy as np
from pydrake.systems.framework import Context, LeafSystem

from systems.common.validation import require_positive
from systems.dribbling.ball1d import BallParams, BallPhase
from systems.dribbling.exact_flow import CONTACT, RESTING, BallFlow
from systems.dribbling.hand import HandParams

#: Sample period of ``ExactBall1D`` in the Fig. 20 diagram [s] (that of the 1 kHz observer).
EXACT_BALL_PERIOD = 1e-3


class ExactBall1D(LeafSystem):
    """The hybrid ball of Fig. 3 with the elastic hand (1)-(3), sampled exactly every ``period``.

    .. pydrake_system::

        name: ExactBall1D
        output_ports:
        - ball_state
        - contact_force
        - phase

    Output ports (the same as ``HybridBall1D``'s):
        ``ball_state`` (2): ``[z_B, zdot_B]`` [m, m/s].
        ``contact_force`` (1): force the hand exerts on the ball, world +z [N]; <= 0 in hand
        contact (pushes down), 0 otherwise.
        ``phase`` (1): ``BallPhase`` value (0 free flight, 1 hand contact, 2 resting).
    Discrete state groups: ``[z_B, zdot_B]``; ``[contact_force]``; ``[phase]``; ``[resting,
    n_floor_impacts, t_last_floor_impact, t_state]`` (the first three as in ``HybridBall1D``).
    Each holds the ball at ``t_state``.

    Predictor form (as ``SlidingModeBallObserver1D``): the periodic update at ``t_k`` advances
    the state from ``t_state`` (= ``t_k`` in a simulation started on the sample grid) by the
    exact flow to ``t_k + period``. The outputs are therefore exact at every sample instant,
    which is when 1 kHz systems and loggers read them; in between they hold the next sample.
    Every output is a state output port (no Python callback when it is read).
    """

    GROUP_STATE, GROUP_FORCE, GROUP_PHASE, GROUP_EVENTS = 0, 1, 2, 3
    DISCRETE_RESTING = 0
    DISCRETE_N_IMPACTS = 1
    DISCRETE_T_IMPACT = 2
    DISCRETE_T_STATE = 3

    def __init__(self, ball: BallParams = BallParams(), hand: HandParams = HandParams(), *,
                 period: float = EXACT_BALL_PERIOD):
        super().__init__()
        if not isinstance(ball, BallParams):
            raise ValueError(f"ball must be a BallParams, got {type(ball).__name__}")
        if not isinstance(hand, HandParams):
            raise ValueError(f"hand must be a HandParams, got {type(hand).__name__}")
        self.params, self.hand = ball, hand
        self.period = require_positive("period", period)
        self.flow = BallFlow(ball, hand)
        z0 = max(ball.r_B, hand.z0 - ball.r_B)
        self._state = self.DeclareDiscreteState(np.array([z0, 0.0]))
        self._force = self.DeclareDiscreteState(np.array([0.0]))
        self._phase = self.DeclareDiscreteState(np.array([float(BallPhase.FREE_FLIGHT)]))
        self._events = self.DeclareDiscreteState(np.array([0.0, 0.0, np.nan, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.DeclareStateOutputPort("ball_state", self._state)
        self.DeclareStateOutputPort("contact_force", self._force)
        self.DeclareStateOutputPort("phase", self._phase)
        self._K_H, self._r = ball.K_H, ball.r_B

    def _update(self, context, discrete_state):
        # ``discrete_state`` arrives holding the context's values: read and write its views
        # (a third of the cost of reading the context and setting vectors).
        ev = discrete_state.get_mutable_value(self._events)
        if ev[0] > 0.5:            # RESTING is absorbing; the state does not change
            return
        x = discrete_state.get_mutable_value(self._state)
        ph = discrete_state.get_mutable_value(self._phase)
        t_from, t_to = ev[3], context.get_time() + self.period
        z, v, phase, n_imp, t_imp, _ = self.flow.advance(t_from, x[0], x[1], int(ph[0]), t_to - t_from)
        d = z + self._r - self.flow.hand_z(t_to) if phase == CONTACT else 0.0
        x[0], x[1], ph[0], ev[3] = z, v, phase, t_to
        discrete_state.get_mutable_value(self._force)[0] = -self._K_H * d if d > 0.0 else 0.0
        if n_imp:
            ev[0], ev[1], ev[2] = (1.0 if phase == RESTING else 0.0), ev[1] + n_imp, t_imp

    # ---- convenience ---------------------------------------------------------------------
    def set_ball_state(self, context: Context, z_ball: float, zdot_ball: float) -> None:
        """Set ``[z_B, zdot_B]`` at the context's time (set the time first); rejects a ball
        below the floor. The phase follows from the state (contact iff d > 0)."""
        pr = self.params
        z_ball, zdot_ball = float(z_ball), float(zdot_ball)
        if not (math.isfinite(z_ball) and math.isfinite(zdot_ball)):
            raise ValueError(f"ball state ({z_ball!r}, {zdot_ball!r}) must be finite")
        if z_ball < pr.r_B:
            raise ValueError(
                f"ball height z_B = {z_ball!r} is below the floor; valid range [r_B = {pr.r_B}, inf)")
        t = context.get_time()
        d = self.flow.gap(t, z_ball)
        context.SetDiscreteState(self._state, np.array([z_ball, zdot_ball]))
        context.SetDiscreteState(self._force, np.array([-pr.K_H * d if d > 0.0 else 0.0]))
        context.SetDiscreteState(self._phase, np.array([float(self.flow.phase_of(t, z_ball, zdot_ball))]))
        context.SetDiscreteState(self._events, np.array([0.0, 0.0, np.nan, t]))

    def ball_state(self, context: Context) -> np.ndarray:
        """``[z_B, zdot_B]`` held in ``context`` (the ball at ``t_state``)."""
        return context.get_discrete_state(self._state).CopyToVector()

    def floor_events(self, context: Context) -> tuple[bool, int, float]:
        """``(resting, n_floor_impacts, t_last_floor_impact)`` (NaN time before any impact)."""
        ev = context.get_discrete_state(self._events).CopyToVector()
        return bool(ev[0] > 0.5), int(round(ev[1])), float(ev[2])
