"""End-effector motion on the ballistic path, eqs. (17)-(18) of Schill and Buss (T-RO 2018).

Given a relative acceleration gamma*(t) (a solution of the bouncing ball H), the end-effector
state xi = [nu_E, u_E, w_E] follows

    xi1' = gamma_E = gamma_O(xi2) - gamma*(t),  xi2' = xi1 cos(alpha(xi2)),  xi3' = xi1 sin(alpha(xi2))   (17)

from xi_0 = [nu_O(0) + x2(0), u(0) + (x1(0) + r) cos(alpha(0)), w(0) + (x1(0) + r) sin(alpha(0))]   (18)

where x(0) = [h(0), nu(0)] is the initial relative state, r the radius of the object's
circumcircle, and (u(0), w(0)) the object position at t = 0. As in the paper, the end-effector
then moves along the path ahead of the object with the relative motion h'' = -gamma* up to the
small difference gamma_O(u_E) - gamma_O(u) (the paper's assumption of small x1(0) + r).

Ports: input ``gamma`` (1) = gamma*; outputs ``end_effector_state`` (3) = xi and
``end_effector_kinematics`` (6) = [u_E, w_E, udot_E, wdot_E, alpha(u_E), gamma_E].
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pydrake.systems.framework import BasicVector, Context, ContinuousState, ContinuousStateIndex, LeafSystem

from systems.catching.ballistic import BallisticPath
from systems.common.validation import require_range


def initial_end_effector_state(path: BallisticPath, x0: Sequence[float] | np.ndarray, r: float) -> np.ndarray:
    """xi_0 of (18) for the initial relative state x0 = [h(0), nu(0)] and object radius r."""
    h0, nu0 = float(x0[0]), float(x0[1])
    u0, w0 = (float(v) for v in path.position(0.0))
    a0 = float(path.alpha_of_u(u0))
    return np.array([float(path.nu_O(u0)) + nu0, u0 + (h0 + r) * np.cos(a0), w0 + (h0 + r) * np.sin(a0)])


class EndEffectorMotionGenerator(LeafSystem):
    """The dynamical system (17) with initial state (18) (see module docstring).

    .. pydrake_system::

        name: EndEffectorMotionGenerator
        input_ports:
        - gamma
        output_ports:
        - end_effector_state
        - end_effector_kinematics

    Port layouts: see the module docstring.

    Args:
        path: the object's ``BallisticPath``.
        x0: initial relative state [h(0), nu(0)] (h(0) >= 0).
        r: object circumcircle radius [m] (>= 0).
    """

    def __init__(self, path: BallisticPath, x0: Sequence[float] | np.ndarray = (0.0, 0.0), r: float = 0.015) -> None:
        super().__init__()
        if not isinstance(path, BallisticPath):
            raise ValueError(f"path must be a BallisticPath, got {type(path).__name__}")
        require_range("x0[0] (h(0))", x0[0], 0.0, None)
        require_range("r", r, 0.0, None)
        self.path = path
        self.xi0 = initial_end_effector_state(path, x0, r)
        self.DeclareContinuousState(BasicVector(self.xi0))  # default state = (18)
        self._gamma = self.DeclareVectorInputPort("gamma", 1)
        self.DeclareStateOutputPort("end_effector_state", ContinuousStateIndex(0))
        self.DeclareVectorOutputPort("end_effector_kinematics", 6, self._calc_kin)

    def _f(self, context):
        xi = context.get_continuous_state_vector().CopyToVector()
        a = float(self.path.alpha_of_u(xi[1]))
        gE = float(self.path.gamma_O(xi[1])) - self._gamma.Eval(context)[0]
        return xi, a, gE

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        xi, a, gE = self._f(context)
        derivatives.get_mutable_vector().SetFromVector([gE, xi[0] * np.cos(a), xi[0] * np.sin(a)])

    def _calc_kin(self, context, output):
        xi, a, gE = self._f(context)
        output.SetFromVector([xi[1], xi[2], xi[0] * np.cos(a), xi[0] * np.sin(a), a, gE])
