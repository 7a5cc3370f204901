"""Joint impedance control of an elastic-joint arm on the motor side, tracking a joint trajectory
(q_d, v_d, a_d): the joint-space counterpart of ``systems.control.impedance`` (Albu-Schaeffer, Ott,
Hirzinger, IJRR 26(1), 2007, Sec. 4: motor-side PD with gravity compensation; Haddadin et al.,
T-RO 2018, eqs. (18)-(20) for the plant) with the feed-forward of the desired motion.

For the plant (1)-(2) of ``systems.elastic.arm`` with linear springs K_J,

    tau_d   = M(q_d) a_d + C(q_d, v_d) v_d + g(q_d)           (the links' inverse dynamics)
    theta_d = q_d + psi^-1(tau_d)                              (the spring that carries tau_d)
    u       = tau_d + B a_d + f_M(v_d) + K_P (theta_d - theta) + D (v_d - thetadot)

i.e. a motor-side PD about the motor trajectory that makes the springs transmit the desired link
torques, plus the feed-forward of the torque the links and the rotors need (B a_d) and of the
motor friction model f_M at the desired speed (viscous + smoothed Coulomb of ``ArmParams``). At
rest (v_d = a_d = 0) this is the joint impedance of Albu-Schaeffer et al. with exact static
gravity compensation: the arm rests at q_d (tau_J = g(q_d), theta = theta_d). The joint damping
d_J (theta_dot - q_dot) and the change of psi^-1(tau_d) along the path are not fed forward
(second order for the springs' 3000-15000 Nm/rad).

``inverse_dynamics`` is the rigid plant's (Drake's ``CalcInverseDynamics`` of the private plant,
``payload`` included: e.g. the catching box welded to the hand, ``systems.catching.catch_box``).

Runs at ``period`` (1 kHz): u is discrete state, computed at t_k from the inputs at t_k and held
(``motor_torque`` has no direct feedthrough).

Ports:
    input  ``motor_state`` (2n): [theta, thetadot].
    input  ``q_desired``, ``v_desired``, ``a_desired`` (n each): the joint trajectory.
    output ``motor_torque`` (n): u, to ``ElasticJointArm``'s ``motor_torque``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem

from systems.common.models import add_model
from systems.common.validation import check_fields, require_bool, require_positive, require_vector
from systems.elastic.arm import ArmParams
from systems.elastic.springs import LinearSpring, SpringSet

#: Motor-side stiffness K_P [Nm/rad] of the LWR joints (chosen: with the joint springs in series
#: about 4300 / 4300 / 2900 / 2900 / 1700 / 750 / 750 Nm/rad at the links).
LWR_JOINT_IMPEDANCE_STIFFNESS = (6000.0, 6000.0, 4000.0, 4000.0, 2500.0, 1000.0, 1000.0)
#: Motor-side damping D [Nm s/rad] (chosen: damping ratio about 0.7 of each motor on its PD and
#: spring, ``critical_damping`` = 2 zeta sqrt((K_P + K_J) B)).
LWR_JOINT_IMPEDANCE_DAMPING = (170.0, 170.0, 91.0, 91.0, 66.0, 20.0, 20.0)


@dataclass(frozen=True)
class JointImpedanceParams:
    """Gains of the joint impedance controller (module docstring).

    Attributes:
        stiffness: K_P per joint [Nm/rad], > 0.
        damping: D per joint [Nm s/rad], >= 0.
        friction_feedforward: feed the arm model's motor friction f_M(v_d) forward.
        period: control period [s], > 0 (1 ms: the LWR's 1 kHz joint controller).
    """

    stiffness: tuple[float, ...] = LWR_JOINT_IMPEDANCE_STIFFNESS
    damping: tuple[float, ...] = LWR_JOINT_IMPEDANCE_DAMPING
    friction_feedforward: bool = True
    period: float = 1e-3

    def __post_init__(self) -> None:
        check_fields(self)
        require_vector("JointImpedanceParams.stiffness", self.stiffness, None, 0.0, None, lo_open=True)
        if len(self.stiffness) == 0:
            raise ValueError(f"JointImpedanceParams.stiffness = {self.stiffness!r} must have one entry per joint "
                             "(at least one)")
        require_vector("JointImpedanceParams.damping", self.damping, None, 0.0, None)
        if len(self.damping) != len(self.stiffness):
            raise ValueError(f"JointImpedanceParams.damping = {self.damping!r} must have as many entries as "
                             f"JointImpedanceParams.stiffness = {self.stiffness!r} ({len(self.stiffness)}: one per "
                             f"joint), has {len(self.damping)}")
        require_bool("JointImpedanceParams.friction_feedforward", self.friction_feedforward)
        require_positive("JointImpedanceParams.period", self.period)


def make_payload_plant(model: str, payload: Callable[[MultibodyPlant], object] | None = None) -> MultibodyPlant:
    """A finalised continuous MultibodyPlant of ``model`` (a file in ``urdf/``) with what
    ``payload(plant)`` adds before ``Finalize`` (a tool welded to the hand)."""
    plant = MultibodyPlant(0.0)
    add_model(plant, model)
    if payload is not None:
        payload(plant)
    plant.Finalize()
    return plant


class JointImpedanceController(LeafSystem):
    """The joint impedance law of the module docstring at a fixed period.

    .. pydrake_system::

        name: JointImpedanceController
        input_ports:
        - motor_state
        - q_desired
        - v_desired
        - a_desired
        output_ports:
        - motor_torque

    Args:
        arm_params: the arm's ``ArmParams`` (springs, B, motor friction, model).
        params: ``JointImpedanceParams`` (one gain per joint).
        payload: optional ``f(plant)`` adding bodies to the controller's rigid model before it is
            finalised (the catching box: ``lambda p: add_catch_box(p, box)``).

    Its private plant context is scratch space: ``inverse_dynamics`` sets positions and
    velocities before reading, so no result depends on the order of calls.
    """

    def __init__(self, arm_params: ArmParams, params: JointImpedanceParams = JointImpedanceParams(), *,
                 payload: Callable[[MultibodyPlant], object] | None = None) -> None:
        super().__init__()
        if not isinstance(arm_params, ArmParams):
            raise ValueError(f"arm_params must be an ArmParams, got {type(arm_params).__name__}")
        if not isinstance(params, JointImpedanceParams):
            raise ValueError(f"params must be a JointImpedanceParams, got {type(params).__name__}")
        n = arm_params.n
        if len(params.stiffness) != n:
            raise ValueError(f"JointImpedanceParams.stiffness has {len(params.stiffness)} entries; the arm has "
                             f"{n} joints")
        self.arm_params, self.params, self.n = arm_params, params, n
        self._plant = make_payload_plant(arm_params.model, payload)
        if self._plant.num_velocities() != n:
            raise ValueError(f"model {arm_params.model!r} has {self._plant.num_velocities()} joints but ArmParams "
                             f"has {n} springs")
        self._ctx = self._plant.CreateDefaultContext()
        self._forces = MultibodyForces(self._plant)
        if all(isinstance(s, LinearSpring) for s in arm_params.springs):
            Kj = np.array([s.K for s in arm_params.springs if isinstance(s, LinearSpring)])   # all are
            self._psi_inv: Callable[[np.ndarray], np.ndarray] = lambda tau: tau / Kj
        else:
            self._psi_inv = SpringSet(arm_params.springs).inverse
        self._KP = np.asarray(params.stiffness, float)
        self._D = np.asarray(params.damping, float)
        self._B = arm_params.vector("B")
        self._fv = arm_params.vector("motor_viscous")
        self._fc = arm_params.vector("motor_coulomb")
        self._ff = bool(params.friction_feedforward)
        self._th = self.DeclareVectorInputPort("motor_state", 2 * n)
        self._qd = self.DeclareVectorInputPort("q_desired", n)
        self._vd = self.DeclareVectorInputPort("v_desired", n)
        self._ad = self.DeclareVectorInputPort("a_desired", n)
        self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._update)
        self.DeclareVectorOutputPort("motor_torque", n, lambda c, o: o.SetFromVector(c.get_discrete_state(0).get_value()),
                                     prerequisites_of_calc={self.xd_ticket()})

    @property
    def plant(self) -> MultibodyPlant:
        """The controller's rigid model (arm + payload)."""
        return self._plant

    def inverse_dynamics(self, q: ArrayLike, v: ArrayLike, a: ArrayLike) -> np.ndarray:
        """tau = M(q) a + C(q, v) v + g(q) of the rigid model (gravity included)."""
        self._plant.SetPositions(self._ctx, np.asarray(q, float))
        self._plant.SetVelocities(self._ctx, np.asarray(v, float))
        self._forces.SetZero()
        self._plant.CalcForceElementsContribution(self._ctx, self._forces)
        tau: np.ndarray = self._plant.CalcInverseDynamics(self._ctx, np.asarray(a, float), self._forces)
        return tau

    def motor_friction(self, thetadot: np.ndarray) -> np.ndarray:
        """f_M of ``ElasticTransmission``: viscous + Coulomb smoothed with tanh(thetadot / 0.01)."""
        return self._fv * thetadot + self._fc * np.tanh(thetadot / 0.01)

    def control(self, theta: ArrayLike, thetadot: ArrayLike, q_d: ArrayLike, v_d: ArrayLike,
                a_d: ArrayLike) -> np.ndarray:
        """u of the module docstring."""
        q_d, v_d, a_d = (np.asarray(x, float) for x in (q_d, v_d, a_d))
        tau_d = self.inverse_dynamics(q_d, v_d, a_d)
        theta_d = q_d + self._psi_inv(tau_d)
        u = tau_d + self._B * a_d + self._KP * (theta_d - np.asarray(theta, float)) \
            + self._D * (v_d - np.asarray(thetadot, float))
        if self._ff:
            u = u + self.motor_friction(v_d)
        return u

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = self._th.Eval(context)
        n = self.n
        u = self.control(x[:n], x[n:], self._qd.Eval(context), self._vd.Eval(context), self._ad.Eval(context))
        discrete_state.set_value(0, u)

    def initialize(self, context: Context, theta: ArrayLike, thetadot: ArrayLike | None = None) -> None:
        """Fill the held output with u at (theta, thetadot) for the CURRENT inputs of ``context``
        (avoids the zero torque before the first update at t = 0)."""
        thd = np.zeros(self.n) if thetadot is None else np.asarray(thetadot, float)
        u = self.control(theta, thd, self._qd.Eval(context), self._vd.Eval(context), self._ad.Eval(context))
        context.SetDiscreteState(0, u)


def critical_damping(stiffness: ArrayLike, spring: ArrayLike, inertia: ArrayLike, zeta: float = 0.7) -> np.ndarray:
    """2 zeta sqrt((K_P + K_J) B): the motor damping of ratio ``zeta`` on its PD and spring."""
    return 2.0 * zeta * np.sqrt((np.asarray(stiffness, float) + np.asarray(spring, float)) * np.asarray(inertia, float))

