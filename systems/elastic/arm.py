"""Elastic-joint robot arm, eqs. (1)-(2) of Keppler et al. (T-RO 2018), as a Drake Diagram.

    M(q) qddot + C(q, qdot) qdot = -g(q) + psi(theta - q) + d_J (thetadot - qdot) + tau_ext   (1)
    B thetaddot + psi(theta - q) + d_J (thetadot - qdot) = sat(u) - f_M(thetadot)            (2)

Route (``docs/architecture.md``, "Flexible joints", route (a)): the link side is a continuous
MultibodyPlant loaded from ``urdf/`` whose actuation input receives the joint torque; the motor
side (inertia B, springs psi, optional joint damping d_J in parallel to the spring, optional
motor friction f_M, motor torque saturation) is the LeafSystem ``ElasticTransmission``. This
route takes any spring characteristic psi (the DLR FSJ/BAVS springs are nonlinear), so it is
used for every joint type. The all-Drake route (b), rotor bodies with reflected inertia and a
``RevoluteSpring`` per joint, is not used even for linear springs: a rotor body mounted on the
preceding link adds the rotor-link inertial (gyroscopic) coupling of the complete elastic-joint
model, whereas (1)-(2) are the reduced model of [13] ("the angular part of the kinetic energy
of each rotor is due only to its own rotation") that the ESP derivation and the controllers'
model assume. d_J = 0 and f_M = 0 reproduce (1)-(2) exactly.

Diagram ports (``ElasticJointArm``):
    input  ``motor_torque`` (n): u [Nm], saturated at the motor torque limits.
    input  ``external_generalized_force`` (nv of the plant): tau_ext on the link side.
    input  ``external_spatial_force`` (abstract): spatial forces on bodies (contact, pushes).
    input  ``stiffness_setting`` (1, only with ``spring_family``): sigma [deg] of variable springs.
    output ``link_state`` (2n): [q, qdot].
    output ``motor_state`` (2n): [theta, thetadot].
    output ``joint_torque`` (n): psi(theta - q) + d_J (thetadot - qdot), the torque on the links.
    output ``plant_state`` (whole plant, including extra models such as an impactor).
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import (
    BasicVector,
    Context,
    ContinuousState,
    ContinuousStateIndex,
    DiagramBuilder,
    InputPort,
    LeafSystem,
)

from systems.common.models import add_model, require_model_file
from systems.common.validation import check_fields, real_array
from systems.elastic.springs import (
    BAVS_TORQUE_LIMIT,
    FSJ_TORQUE_LIMIT,
    LinearSpring,
    SpringCharacteristic,
    SpringFamily,
    SpringSet,
    bavs_joint,
    family_spring_set,
    floating_spring_joint,
)

#: Stiffness settings of the impact experiment (Sec. VII-B): sigma of Fig. 1 in degrees.
STIFFNESS_SETTINGS = {"soft": 0.0, "medium": 5.0, "stiff": 10.0}
#: Reflected motor inertias [kg m^2] (not stated in the paper): FSJ joints a 1:100 Harmonic
#: Drive behind a ~3e-5 kg m^2 rotor; the smaller BAVS forearm drive 0.02 kg m^2.
HASY_MOTOR_INERTIA = (0.3, 0.3, 0.3, 0.3, 0.02)
HASY_TORQUE_LIMITS = (FSJ_TORQUE_LIMIT,) * 4 + (BAVS_TORQUE_LIMIT,)

#: DLR LWR-III / KUKA LWR4 (``urdf/lwr3_7dof.urdf``), Haddadin et al. T-RO 2018 eqs. (18)-(20).
#: Joint stiffness K_J [Nm/rad]: Harmonic Drive + joint torque sensor of the LWR-III, about 1e4
#: Nm/rad for the big joints (Albu-Schaeffer, Ott, Hirzinger, IJRR 26(1), 2007, report
#: stiffnesses of this order; the value is not given in the dribbling paper); the wrist drives
#: are smaller and softer. Values chosen, not measured.
LWR_JOINT_STIFFNESS = (15000.0, 15000.0, 10000.0, 10000.0, 5000.0, 3000.0, 3000.0)
#: Reflected motor inertias B [kg m^2]: rotor inertia times gear ratio^2 with ratio-160 Harmonic
#: Drives and the three DLR/RoboDrive-class motor sizes of the LWR-III (85, 70, 50 mm; rotor
#: inertias of the order 2.7e-5, 1.2e-5 and 2e-6 kg m^2): 0.7, 0.3, 0.05 kg m^2. Chosen, not
#: measured. An earlier choice of 3 kg m^2 for joints 1-2 made the dribbling trajectory (84)
#: infeasible: following its fast half-wave then needs 515 Nm at joint 2 (limit 176 Nm), and
#: the saturated arm loses the ball after 4 s even with the true ball state fed back.
LWR_MOTOR_INERTIA = (0.7, 0.7, 0.3, 0.3, 0.3, 0.05, 0.05)
#: Viscous joint damping d_J in parallel to the spring [Nm s/rad] (structural damping of the
#: gear/torque sensor; link-mode damping ratios ~0.02 (joint 1) ... 0.14 (joint 7)).
LWR_JOINT_DAMPING = (10.0, 10.0, 5.0, 5.0, 3.0, 1.0, 1.0)
#: Motor viscous [Nm s/rad] and Coulomb [Nm] friction (paper footnote 5: both are simulated).
LWR_MOTOR_VISCOUS = (5.0, 5.0, 3.0, 3.0, 2.0, 1.0, 1.0)
LWR_MOTOR_COULOMB = (1.0, 1.0, 0.6, 0.6, 0.4, 0.2, 0.2)
#: Torque limits of the LWR [Nm].
LWR_TORQUE_LIMITS = (176.0, 176.0, 100.0, 100.0, 100.0, 38.0, 38.0)


def _vec(name, value, n, allow_inf=False):
    v = np.atleast_1d(real_array(name, value)).ravel()
    if v.size == 1:
        v = np.full(n, float(v[0]))
    if v.size != n or np.any(np.isnan(v)) or not np.all(np.isfinite(v) | (allow_inf & (v == np.inf))):
        raise ValueError(f"{name} = {value!r} must be {n} {'values, not NaN' if allow_inf else 'finite values'}")
    return v


@dataclass(frozen=True)
class ArmParams:
    """Motor-side parameters of an n-joint elastic arm.

    Attributes:
        springs: one ``SpringCharacteristic`` per joint (psi_i acts on theta_i - q_i).
        B: reflected motor inertias [kg m^2], > 0 (diagonal B of (2)).
        joint_damping: viscous damping d_J in parallel to each spring [Nm s/rad], >= 0.
        motor_viscous: motor viscous friction [Nm s/rad], >= 0.
        motor_coulomb: motor Coulomb friction [Nm], >= 0 (smoothed: tanh(thetadot / 0.01)).
        torque_limits: |u_i| <= limit_i [Nm], > 0 (inf: no saturation).
        The four motor-side fields take one value per joint, one value for all, or () (none:
        zero; for the torque limits inf).
        model: URDF/SDF file in ``urdf/`` for the link side.
    """

    springs: tuple[SpringCharacteristic, ...]
    B: tuple[float, ...]
    joint_damping: float | tuple[float, ...] = ()
    motor_viscous: float | tuple[float, ...] = ()
    motor_coulomb: float | tuple[float, ...] = ()
    torque_limits: float | tuple[float, ...] = ()
    model: str = "hasy_arm_5dof.urdf"
    name: str = field(default="arm")

    def __post_init__(self):
        check_fields(self, allow_inf=("torque_limits",))
        n = len(self.springs)
        if n == 0:
            raise ValueError("ArmParams.springs = () must hold one spring per joint")
        B = _vec(f"ArmParams.B (one per spring of ArmParams.springs, {n})", self.B, n)
        if np.any(B <= 0):
            raise ValueError(f"ArmParams.B = {self.B!r} must be > 0 for every joint")
        for fname in ("joint_damping", "motor_viscous", "motor_coulomb"):
            v = self._vector(f"ArmParams.{fname} (a scalar or one per spring of ArmParams.springs, {n})", fname)
            if np.any(v < 0):
                raise ValueError(f"ArmParams.{fname} = {getattr(self, fname)!r} must be >= 0")
        lim = self._vector(f"ArmParams.torque_limits (a scalar or one per spring of ArmParams.springs, {n})",
                           "torque_limits")
        if np.any(lim <= 0):
            raise ValueError(f"ArmParams.torque_limits = {self.torque_limits!r} must be > 0")
        require_model_file("ArmParams.model", self.model)

    @property
    def n(self) -> int:
        return len(self.springs)

    def vector(self, fname: str) -> np.ndarray:
        """A motor-side field as an array of length n (defaults filled in: () is 0, for the
        torque limits inf)."""
        return self._vector(fname, fname)

    def _vector(self, label: str, fname: str) -> np.ndarray:
        val = getattr(self, fname)
        if isinstance(val, tuple) and len(val) == 0:
            return np.full(self.n, np.inf if fname == "torque_limits" else 0.0)
        return _vec(label, val, self.n, allow_inf=fname == "torque_limits")


def hasy_springs(sigma_deg: float, n: int = 5) -> tuple:
    """The HASy-like springs at stiffness setting ``sigma_deg`` in [0, 10] deg: FSJ
    characteristics on joints 1 ... n-1 and the BAVS forearm spring on joint n (Fig. 1)."""
    if n < 1:
        raise ValueError(f"n = {n!r} must be >= 1")
    return tuple(floating_spring_joint(sigma_deg) for _ in range(n - 1)) + (bavs_joint(sigma_deg),)


def hasy_arm_params(stiffness: str = "medium", *, sigma_deg: float | None = None, **overrides: Any) -> ArmParams:
    """Parameters of the 5-DoF HASy-like arm: FSJ springs on joints 1-4 and a BAVS spring on
    joint 5 at the stiffness setting "soft" (sigma = 0), "medium" (5 deg) or "stiff" (10 deg),
    or at any ``sigma_deg`` in [0, 10] deg (which then replaces ``stiffness``)."""
    if sigma_deg is None:
        if stiffness not in STIFFNESS_SETTINGS:
            raise ValueError(f"stiffness = {stiffness!r} is not one of {tuple(STIFFNESS_SETTINGS)}")
        sigma_deg = STIFFNESS_SETTINGS[stiffness]
    springs = hasy_springs(sigma_deg)
    kw: dict[str, Any] = dict(springs=springs, B=HASY_MOTOR_INERTIA, torque_limits=HASY_TORQUE_LIMITS)
    kw.update(overrides)
    return ArmParams(**kw)


def lwr_arm_params(**overrides: Any) -> ArmParams:
    """Parameters of the 7-DoF LWR-III-class arm ``urdf/lwr3_7dof.urdf`` with linear joint
    springs, eqs. (18)-(20) of Haddadin et al. (T-RO 2018), plus joint damping and motor
    viscous + Coulomb friction (footnote 5). Values and their reasoning: the ``LWR_*``
    constants of this module. Any ``ArmParams`` field can be overridden."""
    kw: dict[str, Any] = dict(springs=tuple(LinearSpring(k) for k in LWR_JOINT_STIFFNESS), B=LWR_MOTOR_INERTIA,
              joint_damping=LWR_JOINT_DAMPING, motor_viscous=LWR_MOTOR_VISCOUS,
              motor_coulomb=LWR_MOTOR_COULOMB, torque_limits=LWR_TORQUE_LIMITS,
              model="lwr3_7dof.urdf", name="lwr")
    kw.update(overrides)
    return ArmParams(**kw)


class ElasticTransmission(LeafSystem):
    """Motors and springs of (2): state [theta, thetadot]; computes the joint torque fed to the
    link-side MultibodyPlant.

    .. pydrake_system::

        name: ElasticTransmission
        input_ports:
        - motor_torque
        - link_state
        - stiffness_setting
        output_ports:
        - joint_torque
        - motor_state
        - applied_motor_torque

    Inputs ``motor_torque`` (n), ``link_state`` (2n), ``stiffness_setting`` (1, sigma [deg];
    only with ``spring_family``). Outputs ``joint_torque`` (n), ``motor_state`` (2n),
    ``applied_motor_torque`` (n, after saturation).

    Variable stiffness (``spring_family``, a function sigma_deg -> springs, e.g. ``hasy_springs``):
    the springs are psi(phi; sigma) at the input's sigma, the stiffness-adjusting mechanism taken
    as quasi-static (the torque changes with sigma at fixed deflection; the adjuster's own
    dynamics and energy are not modelled). Without it the springs of ``params`` are used.
    """

    def __init__(self, params: ArmParams, *, spring_family: SpringFamily | None = None) -> None:
        super().__init__()
        self.params = params
        n = params.n
        self.n = n
        self._B = params.vector("B")
        self._inv_B = 1.0 / self._B
        self._dJ = params.vector("joint_damping")
        self._fv = params.vector("motor_viscous")
        self._fc = params.vector("motor_coulomb")
        self._lim = params.vector("torque_limits")
        self._springs = params.springs
        try:
            self._spring_set: SpringSet | None = SpringSet(params.springs)
        except ValueError:
            self._spring_set = None  # other characteristics: evaluated joint by joint
        self._K_linear = (np.array([sp.K for sp in params.springs if isinstance(sp, LinearSpring)])
                          if all(isinstance(sp, LinearSpring) for sp in params.springs) else None)
        self.DeclareContinuousState(n, n, 0)
        self._u_port = self.DeclareVectorInputPort("motor_torque", n)
        self._x_port = self.DeclareVectorInputPort("link_state", 2 * n)
        self._family = spring_family
        self._sigma_port = self.DeclareVectorInputPort("stiffness_setting", 1) if spring_family is not None else None
        # psi(theta - q) (+ d_J phidot): the motor state, the link state and the setting, never
        # the motor torque (no direct feedthrough from it; the cache survives a controller tick)
        tau_deps = {self.xc_ticket(), self._x_port.ticket()} | (
            {self._sigma_port.ticket()} if self._sigma_port is not None else set())
        self._tau_port = self.DeclareVectorOutputPort("joint_torque", n, self._calc_joint_torque,
                                                      prerequisites_of_calc=tau_deps)
        self.DeclareStateOutputPort("motor_state", ContinuousStateIndex(0))
        # sat(u) depends on the motor torque input only: with that single prerequisite its cache
        # entry survives the integrator stages between two controller ticks
        self._applied_port = self.DeclareVectorOutputPort(
            "applied_motor_torque", n, self._calc_applied,
            prerequisites_of_calc={self.input_port_ticket(self._u_port.get_index())})
        # terms that vanish for the parameters are skipped (the same values, fewer numpy calls)
        self._has_dJ = bool(np.any(self._dJ))
        self._has_friction = bool(np.any(self._fv) or np.any(self._fc))

    def spring_torque(self, phi: np.ndarray) -> np.ndarray:
        """psi(phi) per joint."""
        if self._spring_set is not None:
            return self._spring_set.torque(phi)
        return np.array([s.torque(p) for s, p in zip(self._springs, phi)], dtype=float)

    def spring_inverse(self, tau: np.ndarray) -> np.ndarray:
        """psi^-1(tau) per joint."""
        if self._spring_set is not None:
            return self._spring_set.inverse(np.asarray(tau, float))
        return np.array([s.inverse(t) for s, t in zip(self._springs, tau)], dtype=float)

    @property
    def spring_family(self) -> SpringFamily | None:
        """The ``spring_family`` (sigma_deg -> springs) or None."""
        return self._family

    def spring_set_at(self, sigma_deg: float) -> SpringSet:
        """The immutable ``SpringSet`` of ``spring_family`` at ``sigma_deg``
        (``systems.elastic.springs.family_spring_set``: cached per value, which cannot change a
        result)."""
        if self._family is None:
            raise ValueError("spring_set_at needs an ElasticTransmission built with spring_family")
        return family_spring_set(self._family, sigma_deg)

    def _joint_torque(self, context):
        x = context.get_continuous_state_vector().get_value()    # a view: only read here
        xl = self._x_port.Eval(context)
        n = self.n
        if self._sigma_port is not None:
            tau = self.spring_set_at(self._sigma_port.Eval(context)[0]).torque(x[:n] - xl[:n])
        elif self._K_linear is not None:     # linear springs (the LWR): psi = K phi, no sinh term
            tau = self._K_linear * (x[:n] - xl[:n])
        else:
            tau = self.spring_torque(x[:n] - xl[:n])
        return tau + self._dJ * (x[n:] - xl[n:]) if self._has_dJ else tau

    def _applied(self, context):
        lim = self._lim
        return np.minimum(np.maximum(self._u_port.Eval(context), -lim), lim)

    def _calc_joint_torque(self, context, output: BasicVector):
        output.SetFromVector(self._joint_torque(context))

    def _calc_applied(self, context, output: BasicVector):
        output.SetFromVector(self._applied(context))

    def DoCalcTimeDerivatives(self, context: Context, derivatives: ContinuousState) -> None:
        """(2): B thetaddot = sat(u) - psi(phi) - d_J phidot - f_M(thetadot)."""
        n = self.n
        thd = context.get_continuous_state_vector().get_value()[n:]
        tau_j = self._tau_port.Eval(context)  # the cached output the plant reads as well
        rhs = self._applied_port.Eval(context) - tau_j
        if self._has_friction:
            rhs = rhs - (self._fv * thd + self._fc * np.tanh(thd * 100.0))   # tanh(thetadot / 0.01)
        xdot = derivatives.get_mutable_vector().get_mutable_value()   # written in place
        xdot[:n] = thd
        xdot[n:] = rhs * self._inv_B


class ElasticJointArm:
    """Builder of the elastic-joint arm Diagram (1)-(2); see the module docstring for ports.

    Args:
        params: ``ArmParams`` (e.g. ``hasy_arm_params("medium")``).
        gravity: include gravity on the link side.
        spring_family: optional sigma_deg -> springs (``hasy_springs``): variable stiffness, an
            input ``stiffness_setting`` (``ElasticTransmission``).
        add_models: optional callback ``f(plant, scene_graph)`` adding further models (an
            impactor, obstacles, contact geometry) before the plant is finalised.
        builder: add into an existing ``DiagramBuilder`` (then ``diagram`` is None and the
            ports are reachable through ``ports``); otherwise a Diagram is built.

    Attributes: ``plant``, ``scene_graph``, ``transmission``, ``arm_instance``, ``diagram``,
    ``ports`` (name -> port of the built diagram or of the subsystems).
    """

    def __init__(self, params: ArmParams, *, gravity: bool = True,
                 add_models: Callable[[MultibodyPlant, SceneGraph], object] | None = None,
                 builder: DiagramBuilder | None = None, spring_family: SpringFamily | None = None) -> None:
        if not isinstance(params, ArmParams):
            raise ValueError(f"params must be an ArmParams, got {type(params).__name__}")
        self.params = params
        self.gravity = bool(gravity)
        own = builder is None
        builder = builder or DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        self.arm_instance = add_model(plant, params.model)[0]
        if plant.num_actuators() == 0:
            for j in _arm_joints(plant, self.arm_instance):
                plant.AddJointActuator(f"{j.name()}_actuator", j)
        if not gravity:
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        if add_models is not None:
            add_models(plant, scene_graph)
        plant.Finalize()
        n = plant.num_positions(self.arm_instance)
        if n != params.n:
            raise ValueError(f"model {params.model!r} has {n} joints but ArmParams has {params.n} springs")
        self.plant, self.scene_graph = plant, scene_graph
        self.transmission = builder.AddNamedSystem(f"{params.name}_transmission",
                                                   ElasticTransmission(params, spring_family=spring_family))
        builder.Connect(plant.get_state_output_port(self.arm_instance), self.transmission.GetInputPort("link_state"))
        builder.Connect(self.transmission.GetOutputPort("joint_torque"), plant.get_actuation_input_port(self.arm_instance))
        internal = {
            "motor_torque": self.transmission.GetInputPort("motor_torque"),
            "external_generalized_force": plant.get_applied_generalized_force_input_port(),
            "external_spatial_force": plant.get_applied_spatial_force_input_port(),
            "link_state": plant.get_state_output_port(self.arm_instance),
            "motor_state": self.transmission.GetOutputPort("motor_state"),
            "joint_torque": self.transmission.GetOutputPort("joint_torque"),
            "applied_motor_torque": self.transmission.GetOutputPort("applied_motor_torque"),
            "plant_state": plant.get_state_output_port(),
        }
        if spring_family is not None:
            internal["stiffness_setting"] = self.transmission.GetInputPort("stiffness_setting")
        self.diagram = None
        if own:
            for name, port in internal.items():
                if isinstance(port, InputPort):
                    builder.ExportInput(port, name)
                else:
                    builder.ExportOutput(port, name)
            self.diagram = builder.Build()
            self.diagram.set_name(f"{params.name}_elastic")
            self.ports = {name: (self.diagram.GetInputPort(name) if self.diagram.HasInputPort(name)
                                 else self.diagram.GetOutputPort(name)) for name in internal}
        else:
            self.ports = internal

    # ---- model quantities used by controllers and tests --------------------------------
    def link_dynamics_terms(self, plant_context: Context, q: ArrayLike,
                            v: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M(q), C(q, v) v, g(q) of (1) (paper's sign: g appears as -g on the RHS)."""
        self.plant.SetPositions(plant_context, self.arm_instance, q)
        self.plant.SetVelocities(plant_context, self.arm_instance, v)
        M = self.plant.CalcMassMatrix(plant_context)
        Cv = self.plant.CalcBiasTerm(plant_context)
        g = -self.plant.CalcGravityGeneralizedForces(plant_context)
        return M, Cv, g

    def set_state(self, root_context: Context, q: ArrayLike, qdot: ArrayLike, theta: ArrayLike,
                  thetadot: ArrayLike) -> None:
        """Set link and motor states in a context of the built diagram."""
        pc = self.plant.GetMyMutableContextFromRoot(root_context)
        self.plant.SetPositions(pc, self.arm_instance, np.asarray(q, float))
        self.plant.SetVelocities(pc, self.arm_instance, np.asarray(qdot, float))
        tc = self.transmission.GetMyMutableContextFromRoot(root_context)
        tc.SetContinuousState(np.concatenate([np.asarray(theta, float), np.asarray(thetadot, float)]))

    def static_equilibrium_motor_positions(self, q: ArrayLike) -> np.ndarray:
        """theta with psi(theta - q) = g(q): the motor positions that hold the links at q."""
        ctx = self.plant.CreateDefaultContext()
        _, _, g = self.link_dynamics_terms(ctx, np.asarray(q, float), np.zeros(self.params.n))
        return np.asarray(q, float) + self.transmission.spring_inverse(g)


def _arm_joints(plant, instance):
    out = []
    for ji in plant.GetJointIndices(instance):
        j = plant.get_joint(ji)
        if j.num_velocities() == 1:
            out.append(j)
    return out

