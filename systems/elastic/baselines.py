"""Baseline controllers of Keppler et al. (T-RO 2018), discrete at 1 kHz.

``TomeiMotorPD``: Tomei's motor PD with static gravity compensation [4] (reference of the impact
experiment, Fig. 12): u = -K_P (theta - theta_d) - K_D thetadot + g(q_d) with the motor
set-point theta_d = q_d + psi^-1(g(q_d)) (for linear springs psi^-1(g) = K^-1 g, Tomei's
form). Its only equilibrium with q = q_d is theta = theta_d: psi(theta_d - q_d) = g(q_d) holds
the links and the PD term vanishes. Regulation only: q_d is the (constant) first block of the
desired trajectory input.

``PDPlus``: the PD+ controller of Paden and Panja [27] for rigid robots,
u = M(q) qddot_d + C(q, qdot) qdot_d + g(q) - K_P (q - q_d) - K_D (qdot - qdot_d), which is
the quasi-rigid limit of ESP/ESP+ (Sec. IV-F). C(q, qdot) qdot_d with Christoffel-symbol C is
obtained from Drake's bias term c(q, v) = C(q, v) v by polarisation:
C(q, a) b = (c(q, a + b) - c(q, a - b)) / 4 (C is bilinear and symmetric in its arguments); this
is ``LinkModel.F``.

Both read ``link_state`` [q, qdot] (PD+) or ``motor_state`` [theta, thetadot] (Tomei) and
``desired_trajectory`` (5n, see ``systems.elastic.trajectory``) and output ``motor_torque``
(held between the 1 kHz updates). Model terms come from ``systems.elastic.link_model.LinkModel``.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common.validation import real_array
from systems.elastic.gains import fl_reference_gains
from systems.elastic.link_model import LinkModel
from systems.elastic.springs import LinearSpring

if TYPE_CHECKING:
    from systems.elastic.arm import ElasticJointArm

CONTROL_PERIOD = 1e-3


def spd_matrix(name: str, value: object, n: int) -> np.ndarray:
    """``value`` (scalar, length-n vector or n x n matrix) as a symmetric positive definite
    n x n matrix; ``ValueError`` naming ``name`` otherwise."""
    a = real_array(name, value)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.ndim == 1:
        if a.size != n:
            raise ValueError(f"{name} has {a.size} entries; expected {n}")
        a = np.diag(a)
    if a.shape != (n, n) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite scalar, length-{n} vector or {n}x{n} matrix; got shape {a.shape}")
    if not np.allclose(a, a.T, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ValueError(f"{name} must be symmetric")
    lam = np.linalg.eigvalsh(a)
    if lam.min() <= 0:
        raise ValueError(f"{name} must be positive definite; smallest eigenvalue {lam.min():.3g}")
    return a


class _GainController(LeafSystem):
    """Shared set-up of the 1 kHz baselines: link model, SPD gains, held torque output."""

    def __init__(self, arm, K_P, K_D, period: float):
        super().__init__()
        self.model = LinkModel(arm)
        n = self.model.n
        self.n = n
        self.K_P = spd_matrix("K_P", K_P, n)
        self.K_D = spd_matrix("K_D", K_D, n)
        self.period = float(period)
        self._des = self.DeclareVectorInputPort("desired_trajectory", 5 * n)
        self._u = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, 0.0, self._update)
        self.DeclareStateOutputPort("motor_torque", self._u)

    def _update(self, context, discrete_state):  # pragma: no cover - overridden
        raise NotImplementedError


class TomeiMotorPD(_GainController):
    """Tomei's motor PD with gravity compensation (see module docstring).

    .. pydrake_system::

        name: TomeiMotorPD
        input_ports:
        - desired_trajectory
        - motor_state
        output_ports:
        - motor_torque

    Args:
        arm: ``ElasticJointArm`` (model of g and the springs).
        K_P, K_D: motor gains (scalar, vector or SPD matrix) [Nm/rad], [Nm s/rad].
        period: control period [s].
    """

    def __init__(self, arm: ElasticJointArm, K_P: ArrayLike, K_D: ArrayLike, *, period: float = CONTROL_PERIOD) -> None:
        super().__init__(arm, K_P, K_D, period)
        self._inverse = arm.transmission.spring_inverse
        self._motor = self.DeclareVectorInputPort("motor_state", 2 * self.n)

    def motor_setpoint(self, q_d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """theta_d = q_d + psi^-1(g(q_d)) and g(q_d)."""
        g = self.model.terms(q_d, np.zeros(self.n))[2]
        return q_d + self._inverse(g), g

    def control(self, theta: np.ndarray, thetadot: np.ndarray, q_d: np.ndarray) -> np.ndarray:
        """u = -K_P (theta - theta_d) - K_D thetadot + g(q_d)."""
        theta_d, g = self.motor_setpoint(q_d)
        return -self.K_P @ (theta - theta_d) - self.K_D @ thetadot + g

    def _update(self, context, discrete_state):
        n = self.n
        xm = self._motor.Eval(context)
        q_d = self._des.Eval(context)[:n]
        discrete_state.get_mutable_vector(self._u).SetFromVector(self.control(xm[:n], xm[n:], q_d))


class PDPlus(_GainController):
    """PD+ of Paden and Panja (rigid-robot tracking), the quasi-rigid limit of ESP.

    .. pydrake_system::

        name: PDPlus
        input_ports:
        - desired_trajectory
        - link_state
        output_ports:
        - motor_torque

    Args:
        arm: ``ElasticJointArm`` (its link model gives M, C, g).
        K_P, K_D: link-side gains (scalar, vector or SPD matrix).
    """

    def __init__(self, arm: ElasticJointArm, K_P: ArrayLike, K_D: ArrayLike, *, period: float = CONTROL_PERIOD,
                 motor_inertia: ArrayLike | None = None) -> None:
        super().__init__(arm, K_P, K_D, period)
        n = self.n
        # Optional reflected motor inertias added to M (the rigid limit of an elastic arm).
        self.motor_inertia = np.zeros(n) if motor_inertia is None else np.asarray(motor_inertia, float).reshape(n)
        self._link = self.DeclareVectorInputPort("link_state", 2 * n)

    def control(self, q: np.ndarray, qdot: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """u = M qddot_d + C(q, qdot) qdot_d + g - K_P qtilde - K_D qtildedot."""
        q_d, qdot_d, qddot_d = desired[0], desired[1], desired[2]
        # g + M qddot_d + C(q, qdot) qdot_d is F of the link model, plus B qddot_d
        return (self.model.F(q, qdot, qddot_d, qdot_d) + self.motor_inertia * qddot_d
                - self.K_P @ (q - q_d) - self.K_D @ (qdot - qdot_d))

    def _update(self, context, discrete_state):
        n = self.n
        x = self._link.Eval(context)
        d = self._des.Eval(context).reshape(5, n)
        discrete_state.get_mutable_vector(self._u).SetFromVector(self.control(x[:n], x[n:], d))


class FeedbackLinearizationFSF(LeafSystem):
    """Feedback-linearisation full-state feedback (24)-(28) for one elastic joint with a linear
    spring K and no gravity, regulating q to 0: with x = [q, qdot, qddot, q^(3)] and
    qddot = K (theta - q)/M, q^(3) = K (thetadot - qdot)/M (the joint model),
    u = B M / K v + (B + M) qddot, v = -k x   (25), (27).

    .. pydrake_system::

        name: FeedbackLinearizationFSF
        input_ports:
        - link_state
        - motor_state
        output_ports:
        - motor_torque

    Inputs ``link_state`` (2) = [q, qdot], ``motor_state`` (2) = [theta, thetadot]; output
    ``motor_torque`` (1) = u, held between the updates (period ``period``).

    The default gains k are matched to the ESP gains at (M_ref, K_ref) (``gains.fl_reference_gains``).
    """

    def __init__(self, arm: ElasticJointArm, k: ArrayLike | None = None, *, period: float = CONTROL_PERIOD) -> None:
        super().__init__()
        if arm.params.n != 1 or not isinstance(arm.params.springs[0], LinearSpring):
            raise ValueError("FeedbackLinearizationFSF needs a one-joint arm with a LinearSpring")
        M, _, _ = LinkModel(arm).terms(np.zeros(1), np.zeros(1))
        self.M = float(M[0, 0])
        self.K = float(arm.params.springs[0].K)
        self.B = float(arm.params.vector("B")[0])
        self.k = np.asarray(fl_reference_gains(B=self.B) if k is None else k, float).reshape(4)
        self._link = self.DeclareVectorInputPort("link_state", 2)
        self._motor = self.DeclareVectorInputPort("motor_state", 2)
        self._u = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(float(period), 0.0, self._update)
        self.DeclareStateOutputPort("motor_torque", self._u)

    def control(self, q: float, qdot: float, theta: float, thetadot: float) -> float:
        M, K, B = self.M, self.K, self.B
        x = np.array([q, qdot, K * (theta - q) / M, K * (thetadot - qdot) / M])
        return B * M / K * float(-self.k @ x) + (B + M) * x[2]

    def _update(self, context, discrete_state):
        xl = self._link.Eval(context)
        xm = self._motor.Eval(context)
        discrete_state.get_mutable_vector(self._u).SetAtIndex(0, self.control(xl[0], xl[1], xm[0], xm[1]))
