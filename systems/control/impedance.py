"""Cartesian impedance control of an elastic-joint arm on the motor side, eq. (88) of Haddadin et
al. (T-RO 2018), Sec. IV-F (after Albu-Schaeffer, Ott, Hirzinger, IJRR 2007):

    u = -J(qbar)^T (K_x xtilde(qbar) + D_x xtilde_dot(qbar)) + gbar(theta)   [+ u_null]   (88)

* Static equivalent qbar = h^-1(theta): the link position that the motor position theta holds
  in a static equilibrium, theta = qbar + psi^-1(g(qbar)) (for linear springs
  theta = qbar + K_J^-1 g(qbar), (20)). Solved by the fixed-point iteration
  qbar <- theta - psi^-1(g(qbar)) from qbar = theta; it contracts with the factor
  ||K_J^-1 dg/dq|| (< 0.05 for the LWR), stops when the step is below 1e-12 rad or after
  ``static_iterations`` iterations (10 by default; 4-5 are used in practice).
* gbar(theta) = g(qbar): exact gravity compensation in the static case. Statics without
  external load: tau_J = u = g(q) with theta = q + K_J^-1 g(q), so qbar = q and J^T K_x xtilde =
  0, i.e. the arm rests exactly at the desired pose (J of full rank).
* xtilde(qbar) = [p(qbar) - p_d; e_o] in the world frame, with the orientation error e_o =
  R_d (2 eps), eps the vector part of the unit quaternion (eta >= 0) of R_d^T R(qbar) (for small
  errors the rotation vector of R_d^T R, rotated to world).
* xtilde_dot = J(qbar) thetadot - [v_d; omega_d] (velocity from the motor velocities).
* K_x: SPD 6x6 (diagonal by default: 1500 N/m, 200 Nm/rad, the paper's values), in world.
  D_x: SPD 6x6; default from the damping ratio zeta with the factorisation design
  D_x = zeta (Lambda0^1/2 K_x^1/2 + K_x^1/2 Lambda0^1/2) for a constant nominal apparent inertia
  Lambda0 = diag(m0, m0, m0, I0, I0, I0) (m0 = 8 kg, I0 = 0.3 kg m^2: the order of the
  motor-side Cartesian inertia (J (M + B)^-1 J^T)^-1 of the LWR model away from
  singularities); for diagonal K_x this is D_ii = 2 zeta sqrt(K_ii Lambda0_ii). A constant D_x
  is used because the paper's q01 = 0 is a singular configuration where the configuration
  dependent Lambda(q) does not exist.
* Nullspace damping: the 7th DoF (and, at singular poses, more) is not constrained by the 6-D
  impedance; gravity is compensated there, so it would drift neutrally. u_null =
  -d_null (I - J^+ J) thetadot, with J^+ the SVD pseudo-inverse (rcond 1e-6), damps it.
* Runs at 1 kHz (``period``): u is discrete state, computed at t_k from inputs at t_k and held
  (output ``motor_torque`` has no direct feedthrough).

Ports:
    input  ``motor_state`` (2n): [theta, thetadot].
    input  ``desired_pose`` (12): p_d (3, world) followed by R_d (3x3, world from desired
           frame) flattened COLUMN-MAJOR (R_d[:, 0], R_d[:, 1], R_d[:, 2]); see ``pose_vector``.
    input  ``desired_velocity`` (6): [omega_d; v_d] in world (Drake's SpatialVelocity order).
    input  ``desired_acceleration`` (6, optional): [alpha_d; a_d] in world (Drake's
           SpatialAcceleration order). When connected, the
           feed-forward (M(qbar) + B) J^+ (a_d - Jdot thetadot) is added (not part of (88): the
           paper's "simplified view" (footnote 8) omits the lower-level full-state controller
           and the feed-forward that let the real LWR follow the dribbling trajectory; with (88)
           alone and K_x = 1500 N/m the hand lags the fast half-wave (38 m/s^2) by up to 23 cm
           in the full dribbling simulation).
    output ``motor_torque`` (n): u, to ``ElasticJointArm``'s ``motor_torque``.
    output ``static_equivalent_position`` (n): qbar at the last update.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Context, LeafSystem

from systems.common import small_linalg
from systems.common.poses import pose_vector  # noqa: F401  (the pose layout of desired_pose, re-exported)
from systems.common.validation import check_fields, real_array, require_positive, require_range
from systems.elastic.arm import ArmParams
from systems.elastic.springs import LinearSpring, SpringSet
from systems.sensing.acceleration_observer import make_private_plant

_ZERO3 = np.zeros(3)
_ZERO3.flags.writeable = False     # shared by every context: read-only
DEFAULT_STIFFNESS = (1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0)


def _spd(name, value):
    M = real_array(name, value)
    if M.ndim == 1 and M.size == 6:
        M = np.diag(M)
    if M.shape != (6, 6) or not np.all(np.isfinite(M)):
        raise ValueError(f"{name} = {value!r} must be 6 diagonal values or a finite 6x6 matrix")
    if not np.allclose(M, M.T, rtol=0, atol=1e-9 * max(1.0, np.abs(M).max())):
        raise ValueError(f"{name} = {value!r} is not symmetric (must be symmetric positive definite)")
    ev = np.linalg.eigvalsh(M)
    if ev.min() <= 0:
        raise ValueError(f"{name} = {value!r} is not positive definite (min eigenvalue {ev.min():.3g}; "
                         "valid: eigenvalues in (0, inf))")
    return M


def _sqrtm_spd(M):
    ev, V = np.linalg.eigh(M)
    return (V * np.sqrt(ev)) @ V.T


@dataclass(frozen=True)
class ImpedanceParams:
    """Parameters of ``CartesianImpedanceController`` (88).

    Attributes:
        K_x: Cartesian stiffness, 6 diagonal values or 6x6 SPD [N/m, Nm/rad] (translation first).
        D_x: Cartesian damping, 6 values or 6x6 SPD [N s/m, Nm s/rad]; None: from damping_ratio.
        damping_ratio: zeta of the default D_x [1], > 0.
        nominal_mass: m0 of the default D_x [kg], > 0.
        nominal_inertia: I0 of the default D_x [kg m^2], > 0.
        nullspace_damping: d_null [Nm s/rad], >= 0.
        period: controller period [s], > 0.
        static_iterations: maximum fixed-point iterations for qbar, integer >= 1.
    """

    K_x: tuple = DEFAULT_STIFFNESS
    D_x: tuple | None = None
    damping_ratio: float = 0.7
    nominal_mass: float = 8.0
    nominal_inertia: float = 0.3
    nullspace_damping: float = 5.0
    period: float = 1e-3
    static_iterations: int = 10

    def __post_init__(self):
        check_fields(self)
        _spd("ImpedanceParams.K_x", self.K_x)
        if self.D_x is not None:
            _spd("ImpedanceParams.D_x", self.D_x)
        require_positive("ImpedanceParams.damping_ratio", self.damping_ratio)
        require_positive("ImpedanceParams.nominal_mass", self.nominal_mass)
        require_positive("ImpedanceParams.nominal_inertia", self.nominal_inertia)
        require_range("ImpedanceParams.nullspace_damping", self.nullspace_damping, 0.0, None)
        require_positive("ImpedanceParams.period", self.period)
        it = self.static_iterations
        if isinstance(it, bool) or not isinstance(it, (int, np.integer)) or it < 1:
            raise ValueError(f"ImpedanceParams.static_iterations = {it!r} must be an integer in [1, inf)")

    def stiffness(self) -> np.ndarray:
        return _spd("ImpedanceParams.K_x", self.K_x)

    def damping(self) -> np.ndarray:
        if self.D_x is not None:
            return _spd("ImpedanceParams.D_x", self.D_x)
        K = self.stiffness()
        L = np.diag([self.nominal_mass] * 3 + [self.nominal_inertia] * 3)
        Ls, Ks = _sqrtm_spd(L), _sqrtm_spd(K)
        return self.damping_ratio * (Ls @ Ks + Ks @ Ls)


def quaternion_vector_part(R: np.ndarray) -> np.ndarray:
    """eps of the unit quaternion (eta, eps), eta >= 0, of rotation matrix R (Shepperd)."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(R, float).tolist()
    tr = r00 + r11 + r22
    if tr >= r00 and tr >= r11 and tr >= r22:
        s = 2.0 * math.sqrt(1.0 + tr)
        w, x, y, z = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 >= r11 and r00 >= r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        w, x, y, z = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 >= r22:
        s = 2.0 * math.sqrt(1.0 - r00 + r11 - r22)
        w, x, y, z = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(1.0 - r00 - r11 + r22)
        w, x, y, z = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    return np.array([-x, -y, -z] if w < 0 else [x, y, z])


class CartesianImpedanceController(LeafSystem):
    """Eq. (88) at a fixed period; see the module docstring for ports and conventions.

    .. pydrake_system::

        name: CartesianImpedanceController
        input_ports:
        - motor_state
        - desired_pose
        - desired_velocity
        - desired_acceleration
        output_ports:
        - motor_torque
        - static_equivalent_position

    Args:
        arm_params: the arm's ``ArmParams`` (springs for h^-1, model for J, g, kinematics).
        params: ``ImpedanceParams``.
        ee_body: body whose frame is {EE}.

    Its private plant context (``make_private_plant``) is scratch space: ``gravity``, ``ee_pose``
    and ``jacobian`` set q before reading position kinematics; ``control`` leaves it at qbar
    (``static_equivalent``) before the pose and Jacobian and sets the velocities before the one
    velocity-dependent read (the feed-forward's bias acceleration). Order-independent.
    """

    def __init__(self, arm_params: ArmParams, params: ImpedanceParams = ImpedanceParams(), *, ee_body: str = "hand"):
        super().__init__()
        if not isinstance(arm_params, ArmParams):
            raise ValueError(f"arm_params must be an ArmParams, got {type(arm_params).__name__}")
        if not isinstance(params, ImpedanceParams):
            raise ValueError(f"params must be an ImpedanceParams, got {type(params).__name__}")
        self.arm_params, self.params = arm_params, params
        self._plant, self._pctx = make_private_plant(arm_params.model)
        p = self._plant
        if not p.HasBodyNamed(ee_body):
            raise ValueError(f"ee_body = {ee_body!r} is not a body of {arm_params.model!r}")
        n = p.num_velocities()
        if n != arm_params.n:
            raise ValueError(f"model {arm_params.model!r} has {n} joints but ArmParams has {arm_params.n} springs")
        self.n = n
        self._body = p.GetBodyByName(ee_body)
        self._F, self._W = self._body.body_frame(), p.world_frame()
        self._K = params.stiffness()
        self._D = params.damping()
        self._dnull = float(params.nullspace_damping)
        self._iters = int(params.static_iterations)
        if all(isinstance(s, LinearSpring) for s in arm_params.springs):
            Kj = np.array([s.K for s in arm_params.springs if isinstance(s, LinearSpring)])   # all are
            self._psi_inv = lambda tau: tau / Kj
        else:
            ss = SpringSet(arm_params.springs)
            self._psi_inv = ss.inverse
        self._th_port = self.DeclareVectorInputPort("motor_state", 2 * n)
        self._pose_port = self.DeclareVectorInputPort("desired_pose", 12)
        self._vel_port = self.DeclareVectorInputPort("desired_velocity", 6)
        self._acc_port = self.DeclareVectorInputPort("desired_acceleration", 6)
        self._B = arm_params.vector("B")
        self.DeclareDiscreteState(2 * n)
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._update)
        deps = {self.xd_ticket()}
        self.DeclareVectorOutputPort("motor_torque", n, lambda c, o: o.SetFromVector(c.get_discrete_state(0).get_value()[:n]),
                                     prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("static_equivalent_position", n,
                                     lambda c, o: o.SetFromVector(c.get_discrete_state(0).get_value()[n:]),
                                     prerequisites_of_calc=deps)

    @property
    def stiffness(self) -> np.ndarray:
        return self._K.copy()

    @property
    def damping(self) -> np.ndarray:
        return self._D.copy()

    @property
    def plant(self) -> MultibodyPlant:
        return self._plant

    # ---- model pieces ---------------------------------------------------------------------------
    def gravity(self, q: ArrayLike) -> np.ndarray:
        """g(q) of (18) (= -Drake's tau_g)."""
        self._plant.SetPositions(self._pctx, q)
        return -self._plant.CalcGravityGeneralizedForces(self._pctx)

    def static_equivalent(self, theta: ArrayLike) -> tuple[np.ndarray, np.ndarray, int]:
        """qbar with theta = qbar + psi^-1(g(qbar)); returns (qbar, g(qbar), iterations used)."""
        theta = np.asarray(theta, float)
        qbar = theta.copy()
        g = self.gravity(qbar)
        for it in range(1, self._iters + 1):
            new = theta - self._psi_inv(g)
            step = max(map(abs, (new - qbar).tolist()))     # np.max costs 4 us through its wrappers
            qbar = new
            g = self.gravity(qbar)
            if step < 1e-12:
                break
        return qbar, g, it

    def ee_pose(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(p_WE, R_WE) of {EE} at q."""
        self._plant.SetPositions(self._pctx, q)
        X = self._plant.EvalBodyPoseInWorld(self._pctx, self._body)
        return X.translation().copy(), X.rotation().matrix().copy()

    def jacobian(self, q: ArrayLike) -> np.ndarray:
        """6 x n Jacobian of the {EE} origin in world, rows [v; omega] (translation first)."""
        self._plant.SetPositions(self._pctx, q)
        J = self._plant.CalcJacobianSpatialVelocity(self._pctx, JacobianWrtVariable.kV, self._F, np.zeros(3),
                                                    self._W, self._W)
        return np.vstack([J[3:], J[:3]])

    def pseudo_inverse(self, J: np.ndarray) -> np.ndarray:
        """J^+ of the SVD pseudo-inverse with rcond 1e-6 (``numpy.linalg.pinv(J, rcond=1e-6)``),
        computed as J^T A^+ from the eigen-decomposition of A = J J^T (6 x 6): with
        J = U S W^T, A = U S^2 U^T, so J^T A^+ = W S^+ U^T, the singular values cut at
        s_i <= rcond s_max being the eigenvalues at lambda_i <= rcond^2 lambda_max. A third of
        pinv's cost at 1 kHz (equal to 1e-12 relative on the arm; ``tests/test_impedance.py``)."""
        lam, U = small_linalg.eigh(J @ J.T)
        keep = lam > 1e-12 * lam[-1]
        inv = np.where(keep, 1.0 / np.where(keep, lam, 1.0), 0.0)
        return J.T @ ((U * inv) @ U.T)

    def control(self, theta: ArrayLike, thetadot: np.ndarray, pose12: ArrayLike, vel6: np.ndarray,
                acc6: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """u of (88) (+ nullspace damping, + the optional acceleration feed-forward) and qbar.

        ``vel6`` = [omega_d; v_d] and ``acc6`` = [alpha_d; a_d] in Drake's order (the ports'
        layout); internally (88) works translation first, like ``K_x`` and ``jacobian``.
        """
        qbar, g, _ = self.static_equivalent(theta)   # leaves the private context at qbar
        plant, ctx = self._plant, self._pctx
        X = plant.EvalBodyPoseInWorld(ctx, self._body)
        p, R = X.translation(), X.rotation().matrix()
        pose12 = np.asarray(pose12, float)
        p_d, R_d = pose12[:3], pose12[3:].reshape(3, 3, order="F")
        xt = np.concatenate([p - p_d, R_d @ (2.0 * quaternion_vector_part(R_d.T @ R))])
        Jw = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._F, _ZERO3, self._W, self._W)
        J = np.concatenate((Jw[3:], Jw[:3]))     # rows [v; omega]
        vel6 = np.asarray(vel6, float)
        xt_dot = J @ thetadot - np.concatenate([vel6[3:], vel6[:3]])
        u = -J.T @ (self._K @ xt + self._D @ xt_dot) + g
        Jp = None
        if self._dnull > 0.0 or acc6 is not None:
            Jp = self.pseudo_inverse(J)
        if self._dnull > 0.0:
            assert Jp is not None
            u = u - self._dnull * (thetadot - Jp @ (J @ thetadot))     # (I - J^+ J) thetadot
        if acc6 is not None:
            # feed-forward (M(qbar) + B) qddot_d with qddot_d = J^+ (a_d - Jdot qdot): the rigid-
            # equivalent inertia of links and motors accelerates along the desired path
            plant.SetVelocities(ctx, thetadot)
            bias = plant.CalcBiasSpatialAcceleration(ctx, JacobianWrtVariable.kV, self._F, _ZERO3, self._W, self._W)
            acc6 = np.asarray(acc6, float)
            qdd = Jp @ (np.concatenate([acc6[3:] - bias.translational(), acc6[:3] - bias.rotational()]))
            u = u + plant.CalcMassMatrix(ctx) @ qdd + self._B * qdd
        return u, qbar

    def _update(self, context, discrete_state):
        x = self._th_port.Eval(context)
        n = self.n
        acc = self._acc_port.Eval(context) if self._acc_port.HasValue(context) else None
        u, qbar = self.control(x[:n], x[n:], self._pose_port.Eval(context), self._vel_port.Eval(context), acc)
        discrete_state.set_value(0, np.concatenate([u, qbar]))

    def initialize(self, context: Context, theta: ArrayLike, thetadot: ArrayLike | None = None) -> None:
        """Fill the held output with u at (theta, thetadot) for the CURRENT inputs of
        ``context`` (avoids the zero torque before the first update at t = 0)."""
        n = self.n
        thd = np.zeros(n) if thetadot is None else np.asarray(thetadot, float)
        u, qbar = self.control(np.asarray(theta, float), thd, self._pose_port.Eval(context), self._vel_port.Eval(context))
        context.SetDiscreteState(0, np.concatenate([u, qbar]))
