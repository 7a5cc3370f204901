"""Contact wrench estimation with load and gravity compensation, eqs. (77)-(83) of Haddadin et al.
(T-RO 2018), Fig. 21 (lower dashed box).

The sensor (``WristForceTorqueSensor``) measures (77)-(78)
    S_F_meas = S_R_EE EE_F_ext + S_F_load,g,
the contact wrench plus what the hand's own inertia and weight put on the sensor. The estimate
(79) is
    EE_F_ext_hat = EE_R_S (S_F_meas - S_F_load,g_hat)
(with the moment shifted from the sensor origin So to the EE origin when they differ; for
``lwr3_7dof.urdf`` {S} = {EE}, so EE_R_S = I and no shift).

S_F_load,g_hat, (80)-(81), is computed here in its COMPLETE Newton-Euler form, from the hand
mass m*, COM c (offset r = p_SoC) and the rotational inertia I_C about the COM, with the
observed joint acceleration qddot_hat turned into the hand's spatial acceleration by (76),
a_Bo = J_v qddot_hat + Jdot_v qdot, alpha = J_w qddot_hat + Jdot_w qdot (Drake
``CalcJacobianSpatialVelocity`` + ``CalcBiasSpatialAcceleration``), and the measured angular
velocity omega:

    a_C   = a_Bo + alpha x r_BoC + omega x (omega x r_BoC)
    f_lg  = m* (g - a_C)                                  (weight minus inertial force)
    m_lg  = r x f_lg - (I_C alpha + omega x I_C omega)    (about So)

in the sensor's sign convention (the wrench the hand exerts on the flange, FORCE FIRST, see
``systems.sensing.force_sensor``). Eq. (81), I*_EE xddot_hat + (m* R g; x_S,EE x m* R g), is the
same expression without the velocity-product terms (omega x (omega x r), omega x I omega) and
with the paper's sign convention for the inertial part (its sensor reports the opposite
inertial sign); here signs follow the physics of the chosen convention.

The external joint torque (83) is tau_ext_hat = J^T EE_F_ext_hat, with J the {EE}-origin
Jacobian (no link contacts, (82)).

Time-stamped packets (a sampled sensor with latency or lost packets, ``SensorFault``). (79) is
exact only when the sensor reading and the load (81) are of the same instant: a reading L late,
compensated with the present q, qdot, qddot_hat, is off by the change of the load over L,
S_F_load,g_hat(t - L) - S_F_load,g_hat(t) (on the LWR's dribbling hand, 5 ms late: 20.7 N RMS,
87 N at most in contact, where the late contact wrench itself differs from the present one by
6.0 N RMS), and a held reading by the load's change since it was taken. With the packets'
sample times (input ``wrench_sample_time``) the estimator pairs each reading with the link state
and qddot_hat of its sample time (kept for ``max_sample_delay``, ``SampleHistory``), and a
held reading with those of its own sample time (the last new packet's, kept whatever the gap):
the estimate is then the fault-free estimate of the packet's sample time, so a latency delays it
and a lost packet holds it, and tau_ext_hat (83) is that instant's (its J). A reading stamped
with the present time (no latency, a delivered packet) or an unconnected stamp is compensated
with the present inputs (the former estimator, bitwise).

Ports:
    input  ``wrench_S`` (6): [f; m] from the sensor, hand on flange, about So, in {S}.
    input  ``link_state`` (2n): [q, qdot].
    input  ``joint_acceleration`` (n): qddot_hat (from ``AccelerationObserver``, or the true
           acceleration for checks).
    output ``contact_wrench_EE`` (6): [f; m], the wrench the environment (ball) exerts ON THE
           HAND, about the EE origin, expressed in {EE}.
    output ``tau_ext_estimate`` (n): J^T EE_F_ext_hat (83) [Nm].
    input  ``wrench_sample_time`` (1, optional): the sample time [s] of the present ``wrench_S``
           packet (``SensorFault``'s ``sample_time``; unconnected: the present time).
    output ``load_wrench_S`` (6): S_F_load,g_hat, [f; m] in {S} (diagnostics), of the packet's
           sample time.
Direct feedthrough; per evaluation one kinematics pass of a private plant. Discrete state (1 ms
ticks, ``period``): the inputs of the load (q, qdot, qddot_hat) of the last ticks and those of the
last new packet's sample time.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Context, DiscreteValues, LeafSystem, ValueProducer

from systems.common.validation import check_fields, real_array, require_positive
from systems.common.vec3 import cross
from systems.sensing.acceleration_observer import make_private_plant
from systems.sensing.sensor_faults import SampleHistory, sample_index


@dataclass(frozen=True)
class HandLoad:
    """Load behind the wrist sensor (m*_EE, COM, I*_EE of (81)), in the {EE} = hand body frame.

    Attributes:
        mass: m* [kg], > 0.
        com: COM position in the hand body frame [m] (3 finite values).
        inertia: rotational inertia about the COM, in the hand body frame [kg m^2] (3x3,
            symmetric positive semidefinite; given as 9 values row-major or a nested tuple).
    """

    mass: float
    com: tuple
    inertia: tuple

    def __post_init__(self):
        check_fields(self)
        require_positive("HandLoad.mass", self.mass)
        c = real_array("HandLoad.com", self.com)
        if c.shape != (3,) or not np.all(np.isfinite(c)):
            raise ValueError(f"HandLoad.com = {self.com!r} must be 3 finite values")
        I = real_array("HandLoad.inertia", self.inertia)
        if I.size != 9 or not np.all(np.isfinite(I)):
            raise ValueError(f"HandLoad.inertia = {self.inertia!r} must be a finite 3x3 matrix")
        I = I.reshape(3, 3)
        if not np.allclose(I, I.T, atol=1e-12) or np.min(np.linalg.eigvalsh(0.5 * (I + I.T))) < -1e-12:
            raise ValueError(f"HandLoad.inertia = {self.inertia!r} must be symmetric positive semidefinite")

    @property
    def com_vector(self) -> np.ndarray:
        return np.asarray(self.com, dtype=float)

    @property
    def inertia_matrix(self) -> np.ndarray:
        return np.asarray(self.inertia, dtype=float).reshape(3, 3)

    @classmethod
    def from_model(cls, model: str = "lwr3_7dof.urdf", body: str = "hand") -> "HandLoad":
        """The inertial data of ``body`` in ``model`` (consistent with the simulated plant)."""
        plant, ctx = make_private_plant(model)
        return cls.from_plant(plant, ctx, body)

    @classmethod
    def from_plant(cls, plant: MultibodyPlant, context: Context, body: str = "hand") -> HandLoad:
        M = plant.GetBodyByName(body).CalcSpatialInertiaInBodyFrame(context)
        c = M.get_com()
        Ic = M.Shift(c).CalcRotationalInertia().CopyToFullMatrix3()
        return cls(mass=float(M.get_mass()), com=tuple(c), inertia=tuple(Ic.ravel()))


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False     # shared by every context: read-only


class ContactWrenchEstimator(LeafSystem):
    """(79)-(83): contact wrench on the hand from the wrist sensor; see the module docstring.

    .. pydrake_system::

        name: ContactWrenchEstimator
        input_ports:
        - wrench_S
        - link_state
        - joint_acceleration
        - wrench_sample_time
        output_ports:
        - contact_wrench_EE
        - tau_ext_estimate
        - load_wrench_S

    Port layouts: see the module docstring. Discrete state, updated every ``period`` from the
    inputs at the tick: [k_last (1), held valid (1), held sample index (1), held inputs (3n),
    ``SampleHistory`` of the inputs [q, qdot, qddot_hat] ((D + 1) 3n + 1)]; the outputs read the
    state only for a reading whose stamp is not the present time.

    Args:
        load: ``HandLoad`` used for compensation; default: the ``ee_body`` of ``model`` (pass
            different values to study model error).
        model: URDF in ``urdf/`` for the kinematics (and the default load).
        ee_body: the hand body, whose frame is {EE}.
        sensor_joint: weld joint of the sensor; its child frame is {S}.
        period: the packets' period and the ticks at which the load's inputs are kept [s], > 0
            (1 ms, ``SensorFaultParams.period``).
        max_sample_delay: the largest age [s] of a reading that is paired with the inputs of its
            sample time (the sensor's stated latency; D = max_sample_delay / period ticks are
            kept), >= 0. An older reading is paired with the oldest inputs kept.

    Its private plant context (``make_private_plant``) is set to [q; qdot] in full
    (``SetPositionsAndVelocities``) at the start of every ``estimate``: order-independent.
    """

    def __init__(self, load: HandLoad | None = None, *, model: str = "lwr3_7dof.urdf", ee_body: str = "hand",
                 sensor_joint: str = "wrist_sensor", period: float = 1e-3, max_sample_delay: float = 0.0):
        super().__init__()
        self._h = require_positive("period", period)
        self._plant, self._pctx = make_private_plant(model)
        p = self._plant
        if not p.HasBodyNamed(ee_body):
            raise ValueError(f"ee_body = {ee_body!r} is not a body of {model!r}")
        if not p.HasJointNamed(sensor_joint):
            raise ValueError(f"sensor_joint = {sensor_joint!r} is not a joint of {model!r}")
        if load is None:
            load = HandLoad.from_plant(p, self._pctx, ee_body)
        if not isinstance(load, HandLoad):
            raise ValueError(f"load must be a HandLoad, got {type(load).__name__}")
        self.load = load
        self._body = p.GetBodyByName(ee_body)
        joint = p.GetJointByName(sensor_joint)
        if joint.child_body().index() != self._body.index():
            raise ValueError(f"sensor_joint = {sensor_joint!r} does not carry ee_body = {ee_body!r}")
        X_BS = joint.frame_on_child().GetFixedPoseInBodyFrame()
        self._R_BS = X_BS.rotation().matrix()
        self._p_BS = X_BS.translation()
        self._m = float(load.mass)
        self._c_B = load.com_vector
        self._Ic_B = load.inertia_matrix
        self._g = np.asarray(p.gravity_field().gravity_vector(), float)
        n = p.num_velocities()
        self.n = n
        self._F = self._body.body_frame()
        self._W = p.world_frame()
        self._w_port = self.DeclareVectorInputPort("wrench_S", 6)
        self._x_port = self.DeclareVectorInputPort("link_state", 2 * n)
        self._a_port = self.DeclareVectorInputPort("joint_acceleration", n)
        self._ts_port = self.DeclareVectorInputPort("wrench_sample_time", 1)
        self._history = SampleHistory(3 * n, max_sample_delay, self._h)
        self._held = slice(3, 3 + 3 * n)
        self._hist = slice(3 + 3 * n, 3 + 3 * n + self._history.size)
        x0 = np.zeros(self._hist.stop)
        x0[0] = -1.0
        self._xd = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        # the hand's load (81) per change of the kinematics (or of the packet's sample time), the
        # estimate per change of the load or the sensor: load_wrench_S has no direct feedthrough
        # from wrench_S
        self._load_cache = self.DeclareCacheEntry(
            "load", ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc_load),
            {self._x_port.ticket(), self._a_port.ticket(), self._ts_port.ticket(), self.time_ticket(),
             self.xd_ticket()})
        self._estimate_cache = self.DeclareCacheEntry(
            "estimate", ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc_estimate),
            {self._w_port.ticket(), self._load_cache.ticket()})
        for i, (name, size) in enumerate((("contact_wrench_EE", 6), ("tau_ext_estimate", n))):
            self.DeclareVectorOutputPort(name, size, lambda c, o, i=i: o.SetFromVector(self._estimate_cache.Eval(c)[i]),
                                         prerequisites_of_calc={self._estimate_cache.ticket()})
        self.DeclareVectorOutputPort("load_wrench_S", 6, lambda c, o: o.SetFromVector(self._load_cache.Eval(c)[0]),
                                     prerequisites_of_calc={self._load_cache.ticket()})

    def estimate(self, wrench_S: ArrayLike, q: ArrayLike, v: ArrayLike,
                 qddot: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(contact_wrench_EE, tau_ext_estimate, load_wrench_S) for given inputs."""
        return self._from_load(wrench_S, *self.load_terms(q, v, qddot))

    def load_terms(self, q: ArrayLike, v: ArrayLike, qddot: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(load_wrench_S, R_WB, J): the hand's gravity and inertia wrench on the sensor (81), in
        {S} about So as [f; m], with the hand's rotation and its spatial-velocity Jacobian
        ([w; v] rows, of the body origin in {W}) at (q, v, qddot)."""
        p, c = self._plant, self._pctx
        p.SetPositionsAndVelocities(c, np.concatenate((q, v)))
        R_WB = p.EvalBodyPoseInWorld(c, self._body).rotation().matrix()
        w = p.EvalBodySpatialVelocityInWorld(c, self._body).rotational()
        J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, self._F, _ZERO3, self._W, self._W)
        bias = p.CalcBiasSpatialAcceleration(c, JacobianWrtVariable.kV, self._F, _ZERO3, self._W, self._W)
        A = J @ qddot
        alpha = A[:3] + bias.rotational()
        a_Bo = A[3:] + bias.translational()
        r = R_WB @ self._c_B                        # Bo -> C, in W
        a_C = a_Bo + cross(alpha, r) + cross(w, cross(w, r))
        Ic = R_WB @ self._Ic_B @ R_WB.T
        f_lg = self._m * (self._g - a_C)
        r_S = R_WB @ (self._c_B - self._p_BS)       # So -> C, in W
        m_lg = cross(r_S, f_lg) - (Ic @ alpha + cross(w, Ic @ w))
        R_WS = R_WB @ self._R_BS
        return np.concatenate([R_WS.T @ f_lg, R_WS.T @ m_lg]), R_WB, J

    def _from_load(self, wrench_S, load_S, R_WB, J):
        """(contact_wrench_EE, tau_ext_estimate, load_wrench_S) from the sensor and the load."""
        ext_S = np.asarray(wrench_S, float) - load_S                      # (79), in {S} about So
        f_B = self._R_BS @ ext_S[:3]
        m_B = self._R_BS @ ext_S[3:] + cross(self._p_BS, f_B)         # about the EE origin
        tau = J[:3].T @ (R_WB @ m_B) + J[3:].T @ (R_WB @ f_B)             # (83)
        return np.concatenate([f_B, m_B]), tau, load_S

    def _stamped_inputs(self, context: Context) -> np.ndarray | None:
        """[q, qdot, qddot_hat] of the present reading's sample time from the state; None when
        the reading is of the present time (or unstamped, or nothing is kept yet): the inputs."""
        if not self._ts_port.HasValue(context):
            return None
        t = context.get_time()
        t_s = float(self._ts_port.Eval(context)[0])
        if abs(t_s - t) <= 1e-9 * self._h:
            return None
        s = context.get_discrete_state(self._xd).get_value()
        k_s = sample_index(t_s, self._h)
        if s[1] > 0.5 and k_s == int(s[2]):          # a held reading: its own sample time's inputs
            return s[self._held]
        age = int(s[0]) - k_s
        if age < 0:
            return None
        return self._history.at_age(s[self._hist], age)

    def _calc_load(self, context, value):
        n = self.n
        kept = self._stamped_inputs(context)
        if kept is None:
            x = self._x_port.Eval(context)
            value.set_value(self.load_terms(x[:n], x[n:], self._a_port.Eval(context)))
        else:
            value.set_value(self.load_terms(kept[:n], kept[n:2 * n], kept[2 * n:]))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        """Keep this tick's load inputs and, for a new packet, those of its sample time."""
        s = context.get_discrete_state(self._xd).get_value().copy()
        t = context.get_time()
        k = sample_index(t, self._h)
        entry = np.concatenate([self._x_port.Eval(context), self._a_port.Eval(context)])
        hist = self._history.push(s[self._hist], entry)
        if self._ts_port.HasValue(context):
            t_s = float(self._ts_port.Eval(context)[0])
            k_s = k if abs(t_s - t) <= 1e-9 * self._h else sample_index(t_s, self._h)
            if s[1] < 0.5 or k_s > int(s[2]):        # a new packet
                kept = self._history.at_age(hist, k - k_s)
                s[self._held] = entry if kept is None or k_s >= k else kept
                s[1], s[2] = 1.0, float(k_s)
        s[0] = float(k)
        s[self._hist] = hist
        discrete_state.set_value(self._xd, s)

    def _calc_estimate(self, context, value):
        value.set_value(self._from_load(self._w_port.Eval(context), *self._load_cache.Eval(context)))
