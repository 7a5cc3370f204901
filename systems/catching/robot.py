"""The 2-DoF catching robot of Schill and Buss (T-RO 2018): Table I parameters, augmented
kinematics (37)-(39) with the virtual prismatic joint q3, and the inverse dynamics (35) from a
MultibodyPlant (``urdf/catching_robot_2dof.urdf``).

Geometry (planar, the plane of flight u-w = world x-z): joint angles q1 (link 1 from the u axis)
and q2 (link 2 relative to link 1), counter-clockwise positive. The contact point of the ball on
the box bottom lies q3 in [0, q3_max] beyond the link-2 tip along the link-2 axis (the
augmentation of Fig. 10: the ball may land anywhere on the box surface), so the augmented
kinematics are those of a two-link arm with a second link of length l2 + q3:

    p(q, q3) = l1 e(q1) + (l2 + q3) e(q1 + q2),  e(a) = [cos a, sin a]            (37)
    qdot  = J^-1 (pdot - q3dot e12)                                             (38)
    qddot = J^-1 (pddot - Jdot qdot - q3ddot e12 - q3dot (q1dot + q2dot) e12_perp)   (39)

with J = [l1 e1_perp + L2 e12_perp, L2 e12_perp], L2 = l2 + q3, and
Jdot qdot = -l1 q1dot^2 e1 - L2 (q1dot + q2dot)^2 e12 + q3dot (q1dot + q2dot) e12_perp.
The inverse kinematics use the overarm (elbow-up) branch.

Motor side: reflected rotor inertia (Harmonic Drive 1:100 behind a 1e-5 kg m^2 rotor: 0.1 kg m^2
per joint) set on the plant's joint actuators, so it is part of M in (35).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex, MultibodyForces_

from systems.common.models import add_model

#: Table I of the paper.
TABLE_I = dict(
    l1=0.315, l2=0.320, rho=0.35, r=0.015, g=9.81, delta_gamma=10.0, alpha_r=np.radians(37.0), t_r=-0.534,
    u_r=-1.770, w_r=0.525, nu_r=4.50, x1_0=0.02, x2_0=-0.68, tau_max=(54.0, 38.0), qdot_min=0.4, qdot_max=6.5,
    P_max=120.0, q_min=0.0, q_max=np.radians(90.0), q3_max=0.015, h_max=0.005, N=50)
ROTOR_INERTIA = 1e-5
GEAR_RATIO = 100.0


def add_catching_robot(plant: MultibodyPlant, name: str | None = None, X_WB: RigidTransform | None = None, *,
                       rotor_inertia: float = ROTOR_INERTIA, gear_ratio: float = GEAR_RATIO) -> ModelInstanceIndex:
    """Add one robot of ``urdf/catching_robot_2dof.urdf`` to an unfinalised ``plant``: base
    welded at ``X_WB`` (a RigidTransform; identity by default), joint actuators with the
    reflected rotor inertia (rotor inertia x gear ratio^2). Returns the model instance."""
    inst = add_model(plant, "catching_robot_2dof.urdf", model_name=name)[0]
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", inst), X_WB or RigidTransform())
    for joint in ("joint1", "joint2"):
        act = plant.AddJointActuator(f"{joint}_motor" if name is None else f"{name}_{joint}_motor",
                                     plant.GetJointByName(joint, inst))
        act.set_default_rotor_inertia(float(rotor_inertia))
        act.set_default_gear_ratio(float(gear_ratio))
    return inst


def _e(a):
    return np.stack([np.cos(a), np.sin(a)])


def _e_perp(a):
    return np.stack([-np.sin(a), np.cos(a)])


class CatchingRobot:
    """Kinematics and dynamics of the 2-DoF robot (see module docstring).

    Its plant context and force buffer are scratch space (the planners run inside system
    callbacks): ``inverse_dynamics_plant`` sets q, qdot and refills the forces per sample,
    ``mass_matrix`` sets q before reading it. Order-independent."""

    def __init__(self, *, rotor_inertia: float = ROTOR_INERTIA, gear_ratio: float = GEAR_RATIO,
                 l1: float = TABLE_I["l1"], l2: float = TABLE_I["l2"]):
        self.l1, self.l2 = float(l1), float(l2)
        plant = MultibodyPlant(0.0)
        inst = add_catching_robot(plant, rotor_inertia=rotor_inertia, gear_ratio=gear_ratio)
        plant.Finalize()
        self.plant, self.instance = plant, inst
        self.context = plant.CreateDefaultContext()
        self._forces = MultibodyForces_[float](plant)
        self.reflected_inertia = float(rotor_inertia) * float(gear_ratio) ** 2
        self.base_parameters = self._identify_base_parameters()

    # ---- kinematics (37)-(39) ----------------------------------------------------------
    def contact_point(self, q: ArrayLike, q3: ArrayLike = 0.0) -> np.ndarray:
        """p(q, q3) of (37); q has shape (2, ...)."""
        q = np.asarray(q, float)
        return self.l1 * _e(q[0]) + (self.l2 + np.asarray(q3, float)) * _e(q[0] + q[1])

    def inverse_kinematics(self, p: ArrayLike, q3: ArrayLike = 0.0) -> np.ndarray:
        """Overarm (elbow-up) solution q of p(q, q3) = p; ``ValueError`` if out of reach."""
        p = np.asarray(p, float)
        L2 = self.l2 + np.asarray(q3, float)
        d2 = p[0] ** 2 + p[1] ** 2
        c2 = (d2 - self.l1**2 - L2**2) / (2 * self.l1 * L2)
        if np.any(np.abs(c2) > 1.0):
            raise ValueError(f"contact point {p!r} is out of reach for q3 = {q3!r}")
        q2 = -np.arccos(c2)  # elbow up for targets on the right of the base
        q1 = np.arctan2(p[1], p[0]) - np.arctan2(L2 * np.sin(q2), self.l1 + L2 * np.cos(q2))
        return np.stack([q1, q2])

    def jacobian(self, q: ArrayLike, q3: ArrayLike = 0.0) -> np.ndarray:
        q = np.asarray(q, float)
        L2 = self.l2 + np.asarray(q3, float)
        a12 = q[0] + q[1]
        c0 = self.l1 * _e_perp(q[0]) + L2 * _e_perp(a12)
        c1 = L2 * _e_perp(a12)
        return np.stack([c0, c1], axis=1)  # shape (2, 2, ...)

    def differential_ik(self, q: ArrayLike, q3: ArrayLike, q3d: ArrayLike, q3dd: ArrayLike, pdot: ArrayLike,
                        pddot: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """qdot (38) and qddot (39) for the augmented kinematics (vectorised over time)."""
        q = np.asarray(q, float)
        J = self.jacobian(q, q3)
        a12 = q[0] + q[1]
        e12, e12p = _e(a12), _e_perp(a12)
        rhs1 = np.asarray(pdot, float) - q3d * e12
        qd = _solve2(J, rhs1)
        s = qd[0] + qd[1]
        L2 = self.l2 + np.asarray(q3, float)
        Jdqd = -self.l1 * qd[0] ** 2 * _e(q[0]) - L2 * s**2 * e12 + q3d * s * e12p
        rhs2 = np.asarray(pddot, float) - Jdqd - q3dd * e12 - q3d * s * e12p
        return qd, _solve2(J, rhs2)

    # ---- dynamics (35) -----------------------------------------------------------------
    def inverse_dynamics(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> np.ndarray:
        """tau = M(q) qddot + C(q, qdot) qdot + G(q) (35), vectorised over samples (arrays of
        shape (2, ...); a single sample of shape (2,) gives shape (2, 1)): tau = Y(q, qdot,
        qddot) theta with the base parameters theta identified from the plant (see
        ``_identify_base_parameters``)."""
        shape = np.shape(q)
        q, qd, qdd = (np.asarray(a, float).reshape(2, -1) for a in (q, qdot, qddot))
        tau = np.tensordot(_regressor(q, qd, qdd), self.base_parameters, axes=([1], [0]))
        return tau.reshape(shape) if len(shape) > 1 else tau

    def forward_dynamics(self, q: ArrayLike, qdot: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """qddot = M(q)^-1 (tau - C(q, qdot) qdot - G(q)) of (35) in closed form from the base
        parameters: M11 = t1 + 2 beta, M12 = t4 + beta, M22 = t5, beta = t2 cos q2 - t3 sin q2.
        Elementwise over trailing axes; works on floats, AutoDiffXd and symbolic expressions."""
        th = self.base_parameters
        q, qdot, tau = np.asarray(q), np.asarray(qdot), np.asarray(tau)
        beta = th[1] * np.cos(q[1]) - th[2] * np.sin(q[1])
        M11, M12, M22 = th[0] + 2 * beta, th[3] + beta, th[4]
        bias = np.tensordot(_regressor(q, qdot, 0 * qdot), th, axes=([1], [0]))
        r0, r1 = tau[0] - bias[0], tau[1] - bias[1]
        det = M11 * M22 - M12 * M12
        return np.stack([(M22 * r0 - M12 * r1) / det, (-M12 * r0 + M11 * r1) / det])

    def inverse_dynamics_plant(self, q: ArrayLike, qdot: ArrayLike, qddot: ArrayLike) -> np.ndarray:
        """(35) directly from ``MultibodyPlant.CalcInverseDynamics`` (M includes the reflected
        rotor inertias), one sample at a time: the reference route of ``inverse_dynamics``."""
        q, qd, qdd = (np.atleast_2d(np.asarray(a, float).reshape(2, -1)) for a in (q, qdot, qddot))
        tau = np.empty_like(q)
        for k in range(q.shape[1]):
            self.plant.SetPositions(self.context, q[:, k])
            self.plant.SetVelocities(self.context, qd[:, k])
            self._forces.SetZero()
            self.plant.CalcForceElementsContribution(self.context, self._forces)  # gravity
            tau[:, k] = self.plant.CalcInverseDynamics(self.context, qdd[:, k], self._forces)
        return tau

    def _identify_base_parameters(self, samples: int = 40, seed: int = 0) -> np.ndarray:
        """The 9 base parameters of a planar 2R arm with arbitrary centres of mass and rotor
        inertias, by least squares on plant inverse dynamics at random states. The dynamics
        are exactly linear in them, so the fit residual is at round-off; a larger residual
        (e.g. joint friction added to the URDF) raises, since the regressor would be wrong."""
        rng = np.random.default_rng(seed)
        q, qd, qdd = (rng.uniform(-3, 3, (2, samples)) for _ in range(3))
        tau = self.inverse_dynamics_plant(q, qd, qdd)
        Y = _regressor(q, qd, qdd)                      # (2, 9, samples)
        A = np.concatenate([Y[0].T, Y[1].T])
        b = np.concatenate([tau[0], tau[1]])
        theta = np.linalg.lstsq(A, b, rcond=None)[0]
        residual = np.max(np.abs(A @ theta - b))
        if residual > 1e-9 * max(1.0, np.max(np.abs(b))):
            raise RuntimeError(f"the plant's dynamics are not those of a planar 2R arm (residual {residual:.3g} N m)")
        return theta

    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        self.plant.SetPositions(self.context, np.asarray(q, float))
        return self.plant.CalcMassMatrix(self.context)


def _regressor(q, qd, qdd):
    """Y (2, 9, N) with tau = Y theta for a planar 2R arm: M11 = t1 + 2 beta, M12 = t4 + beta,
    M22 = t5, beta = t2 cos q2 - t3 sin q2, Coriolis from beta' (Christoffel symbols), gravity
    t6..t9 on cos/sin of q1 and q1 + q2."""
    c, s = np.cos(q[1]), np.sin(q[1])
    c1, s1, c12, s12 = np.cos(q[0]), np.sin(q[0]), np.cos(q[0] + q[1]), np.sin(q[0] + q[1])
    a1 = 2 * qd[0] * qd[1] + qd[1] ** 2
    a2 = qd[0] ** 2
    z = np.zeros_like(c)
    row1 = [qdd[0], 2 * c * qdd[0] + c * qdd[1] - s * a1, -2 * s * qdd[0] - s * qdd[1] - c * a1, qdd[1], z,
            c1, s1, c12, s12]
    row2 = [z, c * qdd[0] + s * a2, -s * qdd[0] + c * a2, qdd[0], qdd[1], z, z, c12, s12]
    return np.stack([np.stack(row1), np.stack(row2)])


def _solve2(J, b):
    """Solve the 2x2 systems J x = b with J of shape (2, 2, ...) and b of shape (2, ...)."""
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    if np.any(np.abs(det) < 1e-12):
        raise ValueError("singular configuration (det J = 0)")
    return np.stack([(J[1, 1] * b[0] - J[0, 1] * b[1]) / det, (-J[1, 0] * b[0] + J[0, 0] * b[1]) / det])
