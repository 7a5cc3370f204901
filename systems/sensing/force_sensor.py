"""Wrist force/torque sensor between flange and hand, eqs. (77)-(78) of Haddadin et al. (T-RO 2018).

What is measured. The hand is attached to the flange by the weld joint ``wrist_sensor``.
MultibodyPlant's ``get_reaction_forces_output_port()`` reports, per joint, F_CJc_Jc: the
spatial force the parent (flange) exerts ON THE CHILD body (hand), applied at the origin of the
joint's child frame Jc and expressed in Jc. It is what the physics produces: inertia of the
accelerated hand, its weight and every force applied to the hand (contact, and also
``ExternallyAppliedSpatialForce`` entries of the plant's applied-spatial-force input: checked by
experiment and by ``tests/test_force_sensor.py`` against Newton-Euler for a continuous plant).

Sign convention (document of record). The sensor frame {S} is Jc; for ``lwr3_7dof.urdf`` Jc is
the hand body frame, so {S} = {EE} (EE x = palm normal = flange z, fingers along EE z). The
sensor reports the wrench that the HAND exerts ON THE FLANGE, about the origin of {S},
expressed in {S}:

    wrench_S = -F_CJc_Jc = [f; m]     (FORCE FIRST)

so, static and without contact, f = m_hand * g expressed in {S} (pointing down in the world)
and m = p_SoHcm x (m_hand g); a ball pushing the hand with force F (at the EE origin) adds +F.
Newton-Euler (hand COM c, offset r = p_SoC):
    f = F_ext + m (g - a_C),   m = M_ext + r x m (g - a_C) - (I_C alpha + omega x I_C omega).

Dynamics. A first-order lag of bandwidth ``bandwidth_hz`` (paper, Sec. IV-D: 500 Hz): state
w (6), dw/dt = (wrench_S_ideal - w) / T with T = 1 / (2 pi bandwidth_hz). The context holds
w / ``STATE_UNIT`` (10 N, 10 Nm): Drake's error-controlled integrators weigh every such state
alike, so a wrench in N would be integrated to the accuracy of a length in m (1e-4 N at the
dribbling runs' 1e-4) and its fast lag would set the step size of the whole diagram (14 500
steps for 3 s of the 6-DoF dribbling run; 8 400 with the unit, the ball within 1.5 mm of a
1e-5 reference run; 100 N per unit lets the run drift by 4 cm). Ports and ``set_wrench``
use N and Nm. Optional Gaussian
noise, zero-order held at ``noise_rate_hz``: sample k (t in [k/rate, (k+1)/rate)) is drawn
from ``numpy.random.default_rng([seed, k])``, so the same seed gives the same numbers and no
generator lives on ``self``. Noise off (std 0) by default; then no discrete update exists.

Ports: input ``reaction_forces`` (abstract, list of SpatialForce indexed by JointIndex: connect
the plant's reaction-forces output); outputs ``wrench_S`` (6, lagged + noise, derived from
state only) and ``wrench_S_ideal`` (6, instantaneous, no lag, no noise).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, ContinuousState, DiagramBuilder, LeafSystem

from systems.common.validation import check_fields, require_positive, require_range


@dataclass(frozen=True)
class ForceSensorParams:
    """Wrist F/T sensor model.

    Attributes:
        bandwidth_hz: first-order lag bandwidth [Hz], > 0 (paper: 500 Hz).
        noise_std_force: std of the additive force noise [N], >= 0.
        noise_std_torque: std of the additive torque noise [Nm], >= 0.
        noise_rate_hz: rate at which a new noise sample is drawn and held [Hz], > 0.
        seed: integer seed of the noise, >= 0.
    """

    bandwidth_hz: float = 500.0
    noise_std_force: float = 0.0
    noise_std_torque: float = 0.0
    noise_rate_hz: float = 1000.0
    seed: int = 0

    def __post_init__(self):
        check_fields(self)
        require_positive("ForceSensorParams.bandwidth_hz", self.bandwidth_hz)
        require_range("ForceSensorParams.noise_std_force", self.noise_std_force, 0.0, None)
        require_range("ForceSensorParams.noise_std_torque", self.noise_std_torque, 0.0, None)
        require_positive("ForceSensorParams.noise_rate_hz", self.noise_rate_hz)
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise ValueError(f"ForceSensorParams.seed = {self.seed!r} must be an integer in [0, inf)")

    @property
    def time_constant(self) -> float:
        return 1.0 / (2.0 * math.pi * self.bandwidth_hz)

    @property
    def has_noise(self) -> bool:
        return self.noise_std_force > 0.0 or self.noise_std_torque > 0.0

    def white_noise_std(self, period: float) -> tuple[float, float]:
        """(force std [N], torque std [Nm]) of the white noise at ``period`` [s] with the same
        low-frequency power as this sensor's noise, the noise model a consumer sampling at
        ``period`` states (``BallObserver3DParams.wrench_noise``). A sample held for m =
        1 / (rate period) >= 1 periods has m times the power density of white noise of the
        same std at ``period`` (std x sqrt(m)); a faster noise sampled every ``period`` is white
        with its own std. The sensor's 500 Hz lag is left out (it lowers the noise at the
        pre-filter's corner by at most 1 - 1 / sqrt(1 + (f / 500 Hz)^2), 7 % at 200 Hz):
        the stated noise is an upper bound."""
        require_positive("period", period)
        m = max(1.0, 1.0 / (self.noise_rate_hz * period))
        return self.noise_std_force * math.sqrt(m), self.noise_std_torque * math.sqrt(m)


class WristForceTorqueSensor(LeafSystem):
    """Wrist F/T sensor on the weld joint ``joint_name`` of ``plant`` (see module docstring).

    .. pydrake_system::

        name: WristForceTorqueSensor
        input_ports:
        - reaction_forces
        output_ports:
        - wrench_S
        - wrench_S_ideal

    Args:
        plant: the (finalised) MultibodyPlant holding the weld joint.
        joint_name: name of the weld joint between flange (parent) and hand (child).
        params: ``ForceSensorParams``.

    Ports: input ``reaction_forces`` (abstract); outputs ``wrench_S`` (6, [f; m], hand on
    flange, about So, in {S}), ``wrench_S_ideal`` (6, same without lag and noise).
    Continuous state: the lagged wrench (6) divided by ``STATE_UNIT``, zero by default (use
    ``set_wrench``).
    """

    #: Unit of the lag state [N, Nm] (see the module docstring).
    STATE_UNIT = 10.0

    def __init__(self, plant: MultibodyPlant, *, joint_name: str = "wrist_sensor", params: ForceSensorParams = ForceSensorParams()):
        super().__init__()
        if not isinstance(params, ForceSensorParams):
            raise ValueError(f"params must be a ForceSensorParams, got {type(params).__name__}")
        if not plant.HasJointNamed(joint_name):
            raise ValueError(f"joint_name = {joint_name!r}: the plant has no such joint")
        joint = plant.GetJointByName(joint_name)
        if joint.num_velocities() != 0:
            raise ValueError(f"joint_name = {joint_name!r} is a {joint.type_name()} joint, not a weld")
        self.params = params
        self.joint_name = joint_name
        self._joint_index = int(joint.index())
        self._inv_T = 1.0 / params.time_constant
        self._rate_gain = self._inv_T / self.STATE_UNIT   # d(w/U)/dt = (w_ideal - w) / (T U)
        self._std = np.array([params.noise_std_force] * 3 + [params.noise_std_torque] * 3)
        self._rate = float(params.noise_rate_hz)
        self._seed = int(params.seed)
        #: Pose of {S} (= Jc) in the child body frame and the names of child/parent bodies.
        self.X_BS = joint.frame_on_child().GetFixedPoseInBodyFrame()
        self.child_body_name = joint.child_body().name()
        self._rf_port = self.DeclareAbstractInputPort("reaction_forces", AbstractValue.Make([SpatialForce()]))
        self._xc = self.DeclareContinuousState(6)
        deps = {self.xc_ticket()}
        if params.has_noise:
            self._xd = self.DeclareDiscreteState(6)
            self.DeclarePeriodicDiscreteUpdateEvent(1.0 / self._rate, 0.0, self._update_noise)
            deps.add(self.xd_ticket())
        self.DeclareVectorOutputPort("wrench_S", 6, self._calc_wrench, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("wrench_S_ideal", 6, self._calc_ideal)

    # ---- model ------------------------------------------------------------------------------
    def ideal_wrench(self, reaction_forces: list[SpatialForce]) -> np.ndarray:
        """-F_CJc_Jc as [f; m]: the hand's wrench on the flange about So, in {S}."""
        c = reaction_forces[self._joint_index].get_coeffs()    # [m; f] (Drake's order)
        w = np.array((-c[3], -c[4], -c[5], -c[0], -c[1], -c[2]))
        if not math.isfinite(w.dot(w)):      # one check per stage (np.all(np.isfinite) costs 9 us)
            raise RuntimeError(f"WristForceTorqueSensor: non-finite reaction at joint {self.joint_name!r}: {w}")
        return w

    def noise_sample(self, k: int) -> np.ndarray:
        """The k-th held noise sample (deterministic in ``seed`` and k)."""
        return self._std * np.random.default_rng([self._seed, int(k)]).standard_normal(6)

    def set_wrench(self, context: Context, wrench_S: ArrayLike) -> None:
        """Set the lag state (e.g. to the static reading, to start without a transient)."""
        context.SetContinuousState(np.asarray(wrench_S, float) / self.STATE_UNIT)

    # ---- calcs ------------------------------------------------------------------------------
    def _calc_ideal(self, context, output: BasicVector):
        output.SetFromVector(self.ideal_wrench(self._rf_port.Eval(context)))

    def _calc_wrench(self, context, output: BasicVector):
        w = self.STATE_UNIT * context.get_continuous_state_vector().CopyToVector()
        if self.params.has_noise:
            w = w + context.get_discrete_state(0).get_value()
        output.SetFromVector(w)

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        x = context.get_continuous_state_vector().CopyToVector()
        target = self.ideal_wrench(self._rf_port.Eval(context))
        derivatives.get_mutable_vector().SetFromVector(self._rate_gain * target - self._inv_T * x)

    def _update_noise(self, context, discrete_state):
        k = int(round(context.get_time() * self._rate))
        discrete_state.set_value(0, self.noise_sample(k))


def add_wrist_sensor(builder: DiagramBuilder, plant: MultibodyPlant, *, joint_name: str = "wrist_sensor",
                     params: ForceSensorParams = ForceSensorParams(), name: str = "wrist_ft_sensor") -> WristForceTorqueSensor:
    """Add a ``WristForceTorqueSensor`` to ``builder`` and connect the plant's reaction forces."""
    sensor = builder.AddNamedSystem(name, WristForceTorqueSensor(plant, joint_name=joint_name, params=params))
    builder.Connect(plant.get_reaction_forces_output_port(), sensor.GetInputPort("reaction_forces"))
    return sensor
