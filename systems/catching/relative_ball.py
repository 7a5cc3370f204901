"""Relative 1-D bouncing ball H = (C, D, f, g), eqs. (3)-(8) of Schill and Buss (T-RO 2018).

State x = [h, nu]: distance between object and catching surface and its rate. Flow (3)
xdot = [nu, -gamma(t)] on C = {h >= 0} (5) with the relative acceleration gamma as input; jump
(4) nu+ = -rho nu- on D = {h = 0, nu <= 0} (6), guarded by a Drake witness function and
applied by an unrestricted update (Drake's bouncing-ball pattern); after each impact the ball
is put ``FLOW_EPSILON`` above the surface, strictly inside the flow set.

Zeno completion. With gamma > 0 the impacts accumulate at the Zeno time. When an impact
happens with |nu-| < ``v_zeno`` (default 1e-4 m/s; the remaining bounce heights are below
rho^2 v_zeno^2 / (2 gamma) < 1e-9 m) the system switches to persistent contact (h = 0,
nu = 0, flow stopped) and records the Zeno time, extrapolated from that impact with the
current gamma as t + 2 rho |nu-| / (gamma (1 - rho)) (the geometric series of the remaining
flight times; exact for constant gamma). Contact is unilateral: if gamma becomes <= 0 the
object separates again (a witness on gamma), which the paper's setting (gamma > 0) excludes.

Ports: input 0 ``gamma`` (1) [m/s^2]; output 0 ``relative_state`` (2) = [h, nu] (the continuous
state); output ``in_contact`` (1). ``zeno_time(context)`` returns the recorded Zeno time or None.
"""
from __future__ import annotations

import numpy as np
from pydrake.systems.framework import (
    Context,
    ContinuousState,
    ContinuousStateIndex,
    LeafSystem,
    UnrestrictedUpdateEvent,
    WitnessFunction,
    WitnessFunctionDirection,
)

from systems.common.validation import require_positive, require_range

_CONTACT, _N, _ZENO = 0, 1, 2
#: Height [m] at which the ball is put after an impact, strictly inside the flow set so that the
#: witness sees the next impact (a bounce at v_zeno = 1e-4 m/s still rises 1.7e-10 m at 30 m/s^2).
FLOW_EPSILON = 1e-12


class RelativeBouncingBall(LeafSystem):
    """The hybrid bouncing ball (3)-(8) with relative acceleration input (see module docstring).

    .. pydrake_system::

        name: RelativeBouncingBall
        input_ports:
        - gamma
        output_ports:
        - relative_state
        - in_contact

    ``gamma`` (1): relative acceleration [m/s^2]; ``relative_state`` (2): [h, nu] (the
    continuous state); ``in_contact`` (1): 1 in persistent contact (the impacts have
    accumulated, see "Zeno completion" in the module docstring), else 0.

    Simulator accuracy. The simulator isolates the ``impact`` and ``release`` witnesses to
    0.01 x the context's accuracy, so with an error-controlled integrator (the default RK3 of a
    plain ``Simulator``) ``AdvanceTo`` raises "Integrator is not operating in fixed step mode
    and accuracy is not set in the context" at the first impact unless the ROOT context's
    accuracy is set (a LeafSystem cannot set it: ``SetAccuracy`` is allowed only on the root
    context, and no system hook provides a default). Either set it on the simulator's context::

        simulator.get_mutable_context().SetAccuracy(1e-8)

    (this sets the witness isolation only; the integrator keeps its own target accuracy, 1e-4
    by default), or build the simulator with ``systems.common.simulation.make_simulator``,
    which sets the integrator's and the context's accuracy together::

        simulator = make_simulator(diagram, accuracy=1e-8)
    """

    def __init__(self, rho: float, *, v_zeno: float = 1e-4):
        super().__init__()
        self.rho = require_range("rho", rho, 0.0, 1.0, hi_open=True)
        self.v_zeno = require_positive("v_zeno", v_zeno)
        self.DeclareContinuousState(1, 1, 0)
        self._gamma = self.DeclareVectorInputPort("gamma", 1)
        self.DeclareStateOutputPort("relative_state", ContinuousStateIndex(0))
        self._d = self.DeclareDiscreteState(np.array([0.0, 0.0, np.nan]))
        self.DeclareVectorOutputPort("in_contact", 1, lambda c, o: o.SetAtIndex(0, self._in_contact(c)),
                                     prerequisites_of_calc={self.xd_ticket()})
        self._impact = self.MakeWitnessFunction("impact", WitnessFunctionDirection.kPositiveThenNonPositive,
                                                self._h, UnrestrictedUpdateEvent(self._reset))
        self._release = self.MakeWitnessFunction("release", WitnessFunctionDirection.kPositiveThenNonPositive,
                                                 lambda c: self._gamma.Eval(c)[0], UnrestrictedUpdateEvent(self._leave))

    def _in_contact(self, context) -> float:
        return context.get_discrete_state(self._d).GetAtIndex(_CONTACT)

    def _h(self, context) -> float:
        return context.get_continuous_state_vector().GetAtIndex(0)

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        v = derivatives.get_mutable_vector()
        if self._in_contact(context) > 0.5:
            v.SetFromVector([0.0, 0.0])
            return
        x = context.get_continuous_state_vector()
        v.SetFromVector([x.GetAtIndex(1), -self._gamma.Eval(context)[0]])

    def DoGetWitnessFunctions(self, context: Context) -> list[WitnessFunction]:
        return [self._release] if self._in_contact(context) > 0.5 else [self._impact]

    def _reset(self, context, event, state):
        nu_minus = context.get_continuous_state_vector().GetAtIndex(1)
        d = context.get_discrete_state(self._d).CopyToVector()
        d[_N] += 1
        gamma = self._gamma.Eval(context)[0]
        if -nu_minus < self.v_zeno and gamma > 0:
            d[_CONTACT] = 1.0
            if not np.isfinite(d[_ZENO]):
                d[_ZENO] = context.get_time() + 2 * self.rho * abs(nu_minus) / (gamma * (1 - self.rho))
            x = [0.0, 0.0]
        else:
            x = [FLOW_EPSILON, -self.rho * nu_minus]   # (4), strictly inside the flow set
        state.get_mutable_continuous_state().get_mutable_vector().SetFromVector(x)
        state.get_mutable_discrete_state(self._d).SetFromVector(d)

    def _leave(self, context, event, state):
        d = context.get_discrete_state(self._d).CopyToVector()
        d[_CONTACT] = 0.0
        state.get_mutable_discrete_state(self._d).SetFromVector(d)

    # ---- queries -----------------------------------------------------------------------
    def _own(self, context):
        try:
            return self.GetMyContextFromRoot(context)
        except RuntimeError:
            return context

    def zeno_time(self, context: Context) -> float | None:
        """The recorded Zeno time [s], or None if the impacts have not accumulated (yet)."""
        z = self._own(context).get_discrete_state(self._d).GetAtIndex(_ZENO)
        return None if not np.isfinite(z) else float(z)

    def num_impacts(self, context: Context) -> int:
        return int(self._own(context).get_discrete_state(self._d).GetAtIndex(_N))

    def set_relative_state(self, context: Context, h: float, nu: float) -> None:
        """Set [h, nu] (h >= 0) and clear the contact flag, impact count and Zeno time.

        A state in the jump set D (h = 0, nu < 0) jumps first: it is stored as
        [FLOW_EPSILON, -rho nu] with one impact counted (or as resting contact with the Zeno
        time at the context's time if |nu| < v_zeno)."""
        if h < 0 or not np.isfinite(h) or not np.isfinite(nu):
            raise ValueError(f"relative state ({h!r}, {nu!r}) must be finite with h >= 0 (flow set (5))")
        ctx = self._own(context)
        h, nu = float(h), float(nu)
        d = np.array([0.0, 0.0, np.nan])
        if h == 0.0 and nu < 0.0:
            d[_N] = 1.0
            if -nu < self.v_zeno:
                d[_CONTACT], d[_ZENO] = 1.0, ctx.get_time()
                h, nu = 0.0, 0.0
            else:
                h, nu = FLOW_EPSILON, -self.rho * nu
        ctx.SetContinuousState([h, nu])
        ctx.SetDiscreteState(self._d, d)
