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
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import (
    Context,
    ContinuousState,
    ContinuousStateIndex,
    DiagramBuilder,
    LeafSystem,
    PublishEvent,
    UnrestrictedUpdateEvent,
    WitnessFunction,
    WitnessFunctionDirection,
)

from systems.common.validation import check_fields, require_positive, require_range
from systems.dribbling.hand import HAND_STATE_SIZE, HandParams, HandTrajectory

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
        COR: coefficient of restitution (3) [1], in (0, 1); 0.85 per the FIBA inflation rule [20].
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
        check_fields(self)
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

    def with_(self, **changes: Any) -> BallParams:
        """A copy with some fields replaced (validated)."""
        return replace(self, **changes)


def hand_compression(params: BallParams, z_ball: ArrayLike, z_hand: ArrayLike) -> np.ndarray:
    """Spring compression ``z_B + r_B - z`` [m] (positive in hand contact), vectorised."""
    return np.asarray(z_ball) + params.r_B - np.asarray(z_hand)


def hand_force_on_ball(params: BallParams, z_ball: ArrayLike, z_hand: ArrayLike) -> np.ndarray:
    """Vertical force the elastic hand exerts on the ball [N], world +z: ``-K_H max(0, d)``.

    It is <= 0 (the hand pushes down) and zero out of contact; the force the ball exerts on
    the hand, which a hand sensor measures and the observer's (54) uses, is its negative.
    """
    return -params.K_H * np.maximum(0.0, hand_compression(params, z_ball, z_hand))


class HybridBall1D(LeafSystem):
    """The hybrid 1-DoF ball of Fig. 3 with the elastic hand (1)-(3).

    .. pydrake_system::

        name: HybridBall1D
        input_ports:
        - hand_state
        output_ports:
        - ball_state
        - contact_force
        - phase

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

    The floor-impact and hand-contact witnesses need the root context's accuracy with an
    error-controlled integrator, as for ``RelativeBouncingBall`` (``make_simulator`` sets it).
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
    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        v = derivatives.get_mutable_vector()
        if self._is_resting(context):
            v.SetFromVector([0.0, 0.0])
            return
        x = context.get_continuous_state_vector()
        d = x.GetAtIndex(0) + self._r - self._hand_port.Eval(context)[0]
        acc = -self._g - self._k_over_m * d if d > 0.0 else -self._g  # (2) / (1)
        v.SetFromVector([x.GetAtIndex(1), acc])

    # ---- guards and resets ---------------------------------------------------------------
    def DoGetWitnessFunctions(self, context: Context) -> list[WitnessFunction]:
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
    def set_ball_state(self, context: Context, z_ball: float, zdot_ball: float) -> None:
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

    def ball_state(self, context: Context) -> np.ndarray:
        """``[z_B, zdot_B]`` in ``context``."""
        return context.get_continuous_state_vector().CopyToVector()

    def floor_events(self, context: Context) -> tuple[bool, int, float]:
        """``(resting, n_floor_impacts, t_last_floor_impact)`` (NaN time before any impact)."""
        xd = context.get_discrete_state(self._discrete).CopyToVector()
        return (bool(xd[self.DISCRETE_RESTING] > 0.5), int(round(xd[self.DISCRETE_N_IMPACTS])),
                float(xd[self.DISCRETE_T_IMPACT]))


def add_ball_and_hand(builder: DiagramBuilder, ball: BallParams, hand: HandParams, *,
                      localize_contact: bool = True) -> tuple[HybridBall1D, HandTrajectory]:
    """Add a ``HandTrajectory`` and a ``HybridBall1D`` to ``builder`` and connect them.

    Returns ``(ball_system, hand_system)``. Shared by the dribbling diagram and the Poincare
    shooting so that both simulate the same plant.
    """
    hand_sys = builder.AddNamedSystem("hand", HandTrajectory(hand))
    ball_sys = builder.AddNamedSystem("ball", HybridBall1D(ball, localize_contact=localize_contact))
    builder.Connect(hand_sys.get_output_port(), ball_sys.GetInputPort("hand_state"))
    return ball_sys, hand_sys
