"""Extended velocity disturbance observer, eqs. (66)-(76) and (83) of Haddadin et al. (T-RO 2018),
Fig. 21 (upper dashed box).

Continuous form (66), with the optional external-torque compensation of Fig. 21 / (83):

    qddot_hat = Mhat^-1(q) (tau - nhat(q, qdot) [+ tau_ext_hat] - K_O (qdot_hat - qdot)),
    d/dt qdot_hat = qddot_hat,

with tau the elastic joint torque tau_J (the transmission's ``joint_torque``, i.e. the torque
acting on the links) and nhat = Chat qdot + ghat from a private MultibodyPlant built from the
same URDF, gravity on, INCLUDING the hand load. In the ideal case (exact model, no
compensation) the error e = qdot_hat - qdot obeys (69)
    e_dot = -M^-1 K_O e - M^-1 tau_ext,
so e -> -K_O^-1 tau_ext (70) for a constant tau_ext, and qddot_hat -> qddot.

Discretisation (1 kHz, period h, as on the robot). The observer gain acts through M^-1 K_O,
whose eigenvalues reach ~1e4 1/s for the wrist joints of the LWR (small link inertias behind
stiff observer gains; the paper's remark after (75)), so explicit Euler (stable only for
h * eig(M^-1 K_O) < 2) diverges at k_O = 50. The K_O term is therefore taken implicitly
(backward Euler), everything else is sampled at t_k and held:

    (Mhat + h K_O) qdot_hat[k+1] = Mhat qdot_hat[k] + h (tau - nhat [+ tau_ext_hat] + K_O qdot),
    qddot_hat[k] = (qdot_hat[k+1] - qdot_hat[k]) / h
                 = Mhat^-1 (tau - nhat [+ tau_ext_hat] - K_O (qdot_hat[k+1] - qdot)),

which is unconditionally stable; in the ideal static case (qdot = 0) the error follows
e[k+1] = (M + h K_O)^-1 (M e[k] - h tau_ext), the backward-Euler image of (69), with the same
fixed point -K_O^-1 tau_ext (70).

The Cartesian acceleration (76), xddot_hat = Jdot qdot + J qddot_hat, is the spatial
acceleration of the origin of the end-effector frame {EE} (the ``hand`` body frame) measured
and expressed in the world frame, computed with Drake's ``CalcBiasSpatialAcceleration`` (the
Jdot qdot term, with the MEASURED qdot) and ``CalcJacobianSpatialVelocity``. Layout as Drake's
SpatialAcceleration, rotational first: [alpha (3); a (3)].

Ports:
    input  ``link_state`` (2n): [q, qdot] measured.
    input  ``joint_torque`` (n): tau_J.
    input  ``tau_ext_estimate`` (n): tau_ext_hat (83); read only when constructed with
           ``compensate_external_torque=True`` (may stay unconnected otherwise).
    output ``joint_acceleration`` (n): qddot_hat[k].
    output ``ee_acceleration`` (6): [alpha; a] of {EE} in world.
    output ``velocity_estimate`` (n): qdot_hat.
All outputs are zero-order held discrete state (updated at t_k from inputs sampled at t_k),
so none has direct feedthrough: the compensation loop through the wrench estimator is not an
algebraic loop.
Discrete state: [qdot_hat (n), qddot_hat (n), ee_acceleration (6)].
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from systems.common import small_linalg
from systems.common.models import add_model, require_model_file
from systems.common.validation import check_fields, real_array, require_positive


@dataclass(frozen=True)
class AccelerationObserverParams:
    """Attributes:
        k_O: observer gain K_O = diag(k_O,i) [Nm s/rad] -- scalar or one value per joint, > 0
             (paper: 50, Fig. 23; 5 in the text of Fig. 22).
        period: update period [s], > 0 (1e-3 on the robot).
        compensate_external_torque: add tau_ext_hat (83) to the observer, Fig. 21.
        model: URDF in ``urdf/`` for the observer's model (hand load included).
        ee_body: body whose frame is {EE}.
    """

    k_O: object = 50.0
    period: float = 1e-3
    compensate_external_torque: bool = False
    model: str = "lwr3_7dof.urdf"
    ee_body: str = "hand"

    def __post_init__(self):
        check_fields(self)
        k = real_array("AccelerationObserverParams.k_O", self.k_O)
        if k.ndim > 1 or k.size == 0 or not np.all(np.isfinite(k)) or np.any(k <= 0):
            raise ValueError(f"AccelerationObserverParams.k_O = {self.k_O!r} must be > 0 (scalar or per joint), "
                             "valid range (0, inf)")
        require_positive("AccelerationObserverParams.period", self.period)
        require_model_file("AccelerationObserverParams.model", self.model)
        if not self.ee_body:
            raise ValueError("AccelerationObserverParams.ee_body = '' must name a body of the model")

    def gains(self, n: int) -> np.ndarray:
        k = np.atleast_1d(np.asarray(self.k_O, dtype=float)).ravel()
        if k.size == 1:
            return np.full(n, k[0])
        if k.size != n:
            raise ValueError(f"AccelerationObserverParams.k_O = {self.k_O!r} must be a scalar or {n} values")
        return k


def make_private_plant(model: str, *, gravity: bool = True) -> tuple[MultibodyPlant, Context]:
    """A finalised continuous MultibodyPlant of ``model`` (for controllers/observers) and a
    context of it that the owning system reuses for every update.

    The context is scratch space shared by every context of the owning system: an owner must set
    all the state it reads (positions, and velocities where it reads them) before each read, so
    that no result depends on the order of calls; each owner's docstring says how it does."""
    plant = MultibodyPlant(0.0)
    add_model(plant, model)
    if not gravity:
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False     # shared by every context: read-only


class AccelerationObserver(LeafSystem):
    """Velocity disturbance observer (66) at a fixed period; see the module docstring.

    .. pydrake_system::

        name: AccelerationObserver
        input_ports:
        - link_state
        - joint_torque
        - tau_ext_estimate
        output_ports:
        - joint_acceleration
        - ee_acceleration
        - velocity_estimate

    Port layouts: see the module docstring (``tau_ext_estimate`` is read only with
    ``compensate_external_torque=True``).

    ``AccelerationObserver(k_O=50.0, *, compensate_external_torque=False, period=1e-3,
    model="lwr3_7dof.urdf", ee_body="hand")`` or ``AccelerationObserver(params=...)``.

    Its private plant context (``make_private_plant``) is set to the input's [q; qdot] in full
    before every read (update, ``model_terms``, ``ee_acceleration``): order-independent.
    """

    def __init__(self, k_O: float | ArrayLike = 50.0, *, compensate_external_torque: bool = False, period: float = 1e-3,
                 model: str = "lwr3_7dof.urdf", ee_body: str = "hand", params: AccelerationObserverParams | None = None):
        super().__init__()
        if params is None:
            params = AccelerationObserverParams(k_O=k_O, period=period,
                                                compensate_external_torque=bool(compensate_external_torque),
                                                model=model, ee_body=ee_body)
        if not isinstance(params, AccelerationObserverParams):
            raise ValueError(f"params must be an AccelerationObserverParams, got {type(params).__name__}")
        self.params = params
        self._plant, self._pctx = make_private_plant(params.model)
        n = self._plant.num_velocities()
        self.n = n
        self._K = params.gains(n)
        self._h = float(params.period)
        self._hK = self._h * np.diag(self._K)
        self._comp = bool(params.compensate_external_torque)
        if not self._plant.HasBodyNamed(params.ee_body):
            raise ValueError(f"ee_body = {params.ee_body!r} is not a body of {params.model!r}")
        self._frame_EE = self._plant.GetBodyByName(params.ee_body).body_frame()
        self._W = self._plant.world_frame()
        self._x_port = self.DeclareVectorInputPort("link_state", 2 * n)
        self._tau_port = self.DeclareVectorInputPort("joint_torque", n)
        self._ext_port = self.DeclareVectorInputPort("tau_ext_estimate", n)
        self._xd = self.DeclareDiscreteState(2 * n + 6)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        deps = {self.xd_ticket()}
        self.DeclareVectorOutputPort("joint_acceleration", n, self._out(n, 2 * n), prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("ee_acceleration", 6, self._out(2 * n, 2 * n + 6), prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("velocity_estimate", n, self._out(0, n), prerequisites_of_calc=deps)

    @property
    def plant(self) -> MultibodyPlant:
        """The observer's private model plant (read-only use)."""
        return self._plant

    def _out(self, a, b):
        def calc(context, output: BasicVector):
            output.SetFromVector(context.get_discrete_state(0).get_value()[a:b])
        return calc

    def set_initial_velocity_estimate(self, context: Context, qdot_hat: ArrayLike) -> None:
        """qdot_hat at the first update (e.g. the measured initial velocity: no transient)."""
        x = np.zeros(2 * self.n + 6)
        x[: self.n] = qdot_hat
        context.SetDiscreteState(0, x)

    # ---- model terms (shared with tests) --------------------------------------------------
    def model_terms(self, q: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Mhat(q), nhat(q, v) = Chat v + ghat (Drake: C v - tau_g), from the private plant."""
        p, c = self._plant, self._pctx
        p.SetPositions(c, q)
        p.SetVelocities(c, v)
        return p.CalcMassMatrix(c), p.CalcBiasTerm(c) - p.CalcGravityGeneralizedForces(c)

    def ee_acceleration(self, q: ArrayLike, v: ArrayLike, qddot: ArrayLike) -> np.ndarray:
        """(76): Jdot v + J qddot of the {EE} origin in world, [alpha; a]."""
        p, c = self._plant, self._pctx
        p.SetPositions(c, q)
        p.SetVelocities(c, v)
        J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, self._frame_EE, np.zeros(3), self._W, self._W)
        bias = p.CalcBiasSpatialAcceleration(c, JacobianWrtVariable.kV, self._frame_EE, np.zeros(3), self._W, self._W)
        A = J @ qddot
        return A + bias.get_coeffs()

    def _update(self, context, discrete_state):
        n, h, K = self.n, self._h, self._K
        x = self._x_port.Eval(context)
        v = x[n:]
        out = discrete_state.get_mutable_vector(0).get_mutable_value()    # holds qdot_hat of t_k
        qdh = out[:n].copy()
        p, c = self._plant, self._pctx
        p.SetPositionsAndVelocities(c, x)
        M = p.CalcMassMatrix(c)
        rhs = self._tau_port.Eval(context) - p.CalcBiasTerm(c) + p.CalcGravityGeneralizedForces(c)
        if self._comp:
            rhs = rhs + self._ext_port.Eval(context)
        qdh_next = small_linalg.solve(M + self._hK, M @ qdh + h * (rhs + K * v))
        qdd = (qdh_next - qdh) / h
        out[:n] = qdh_next
        out[n:2 * n] = qdd
        # (76) with the context already at (q, v).
        J = p.CalcJacobianSpatialVelocity(c, JacobianWrtVariable.kV, self._frame_EE, _ZERO3, self._W, self._W)
        bias = p.CalcBiasSpatialAcceleration(c, JacobianWrtVariable.kV, self._frame_EE, _ZERO3, self._W, self._W)
        out[2 * n:] = J @ qdd + bias.get_coeffs()
