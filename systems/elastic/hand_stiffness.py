"""Effective Cartesian stiffness of an ESP / ESP+ controlled elastic arm at a point of its hand.

Static equilibrium of the closed loop (Keppler et al., T-RO 2018). The link dynamics (1) at
rest under an external link torque tau_ext give psi(theta - q) = g(q) - tau_ext; with a
constant q_d the coordinate transformation (38) reads psi(eta - qt) = psi(theta - q) - g(q),
so psi(e) = -tau_ext with e = eta - qt; the closed loops (52) (ESP) and (60) (ESP+) at rest give
psi(e) = -K_P eta. Hence, exactly and independent of gravity (n cancels g(q) at the actual q),

    qt = q - q_d = K_P^-1 tau_ext + psi^-1(tau_ext)          (odd springs: psi^-1(-x) = -psi^-1(x))

i.e. the motor-side stiffness K_P and the springs in series. Linearised at a load tau_0
(default 0) the joint compliance is

    C_q = K_P^-1 + diag(1 / kappa(e_0)),   e_0 = psi^-1(-tau_0),

and a force F at the hand point p (translational Jacobian J_p, tau_ext = J_p^T F) moves the
point by dx = J_p C_q J_p^T F: the Cartesian compliance C_x = J_p C_q J_p^T (3 x 3), the
stiffness K_x = C_x^-1. The vertical component used as the 1-DoF hand stiffness K_H is

    K_eff = 1 / (e_z^T C_x e_z),

the stiffness felt by a vertical force when the hand is free to yield sideways (the ball's
contact force on a horizontal plate is vertical). The geometric stiffness d(J_p^T F)/dq is
neglected (an effect of order |dq|: 0.3 % at 1 mm deflection in the tests).

Two conditions make the closed loop this stiff: the controller knows tau_ext (its
``external_torque`` input; with tau_ext = 0 assumed, footnote 13, the model's qddot is
-M^-1 tau_ext instead of 0 and its derivative terms shift the equilibrium: measured 34 % softer
vertically at sigma = 0, ``tests/test_hand_stiffness.py``), and the push is slow compared
with the closed loop's modes. At impacts the link inertia behind the spring adds to this
static picture (``diagrams/dribbling/elastic_arm.py`` compares both).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from systems.common.models import add_model
from systems.elastic.arm import ArmParams, hasy_springs
from systems.elastic.baselines import spd_matrix
from systems.elastic.springs import SpringSet

#: The HASy arm's hand link ends 0.16 m below the wrist (``urdf/hasy_arm_5dof.urdf``).
HAND_TIP_H = (0.0, 0.0, -0.16)


@dataclass(frozen=True)
class HandStiffness:
    """Closed-loop stiffness at a hand point (see the module docstring).

    Attributes:
        K_eff: vertical stiffness 1 / C_x[2, 2] [N/m] (``float(self)`` returns it).
        K_cartesian: K_x = C_x^-1 (3 x 3) [N/m] in {W}; inf where C_x is singular (cond > 1e12).
        C_cartesian: C_x = J_p C_q J_p^T (3 x 3) [m/N] in {W}.
        C_joint: C_q = K_P^-1 + diag(1/kappa(e_0)) (n x n) [rad/Nm].
        spring_stiffness: kappa(e_0) per joint [Nm/rad].
        jacobian: J_p (3 x n), translational, of the point in {W}.
        point_W: the point's position in {W} [m].
    """

    K_eff: float
    K_cartesian: np.ndarray
    C_cartesian: np.ndarray
    C_joint: np.ndarray
    spring_stiffness: np.ndarray
    jacobian: np.ndarray
    point_W: np.ndarray

    def __float__(self) -> float:
        return float(self.K_eff)

    def deflection(self, force_W: ArrayLike) -> np.ndarray:
        """Linear static displacement C_x F [m] of the point under a force F [N] in {W}."""
        return self.C_cartesian @ np.asarray(force_W, float)


class HandStiffnessModel:
    """Reusable evaluator of ``effective_hand_stiffness`` (one plant, built once).

    Args:
        arm_params: ``ArmParams`` of the arm (its model file; its springs unless a
            stiffness setting is given per call).
        K_P: motor-side stiffness gain of ESP / ESP+ (scalar, vector or SPD matrix).
        point_H: the contact point in the frame of ``body`` [m] (default the hand tip).
        body: name of the body carrying the point (default "hand").
    """

    def __init__(self, arm_params: ArmParams, K_P: ArrayLike, *, point_H: ArrayLike = HAND_TIP_H,
                 body: str = "hand") -> None:
        if not isinstance(arm_params, ArmParams):
            raise ValueError(f"arm_params = {arm_params!r} must be an ArmParams")
        self.arm_params = arm_params
        n = arm_params.n
        self.K_P = spd_matrix("K_P", K_P, n)
        self._C_P = np.linalg.inv(self.K_P)
        p = np.asarray(point_H, float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"point_H = {point_H!r} must be 3 finite values [m]")
        self.point_H = p
        plant = MultibodyPlant(0.0)
        add_model(plant, arm_params.model)
        plant.Finalize()
        if plant.num_positions() != n:
            raise ValueError(f"model {arm_params.model!r} has {plant.num_positions()} joints, ArmParams {n}")
        if not plant.HasBodyNamed(body):
            raise ValueError(f"body = {body!r} is not a body of {arm_params.model!r}")
        self.plant = plant
        self.frame = plant.GetBodyByName(body).body_frame()
        self.context = plant.CreateDefaultContext()
        self._springs: dict = {}

    def _spring_set(self, sigma_deg):
        key = None if sigma_deg is None else float(sigma_deg)
        if key not in self._springs:
            if len(self._springs) > 4096:   # settings sampled along an adaptation: keep it bounded
                self._springs.clear()
            springs = self.arm_params.springs if key is None else hasy_springs(key, self.arm_params.n)
            self._springs[key] = SpringSet(springs)
        return self._springs[key]

    def at(self, q: ArrayLike, sigma_deg: float | None = None, *, load_W: ArrayLike | None = None) -> HandStiffness:
        """The stiffness at configuration ``q`` [rad], stiffness setting ``sigma_deg`` [deg]
        (None: the ArmParams' springs), linearised at the static force ``load_W`` [N] on the
        point (default none)."""
        n = self.arm_params.n
        q = np.asarray(q, float)
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise ValueError(f"q = {q!r} must be {n} finite joint angles [rad]")
        S = self._spring_set(sigma_deg)
        self.plant.SetPositions(self.context, q)
        J = self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, self.frame, self.point_H, self.plant.world_frame(),
            self.plant.world_frame())
        point = self.plant.CalcPointsPositions(self.context, self.frame, self.point_H,
                                               self.plant.world_frame()).ravel()
        if load_W is None:
            e0 = np.zeros(n)
        else:
            f = np.asarray(load_W, float)
            if f.shape != (3,) or not np.all(np.isfinite(f)):
                raise ValueError(f"load_W = {load_W!r} must be 3 finite force components [N]")
            e0 = S.inverse(-(J.T @ f))
        kappa = S.stiffness(e0)
        C_q = self._C_P + np.diag(1.0 / kappa)
        C_x = J @ C_q @ J.T
        if C_x[2, 2] <= 0.0:
            raise ValueError(f"the hand point cannot move vertically at q = {q.tolist()} (singular)")
        # at a singular configuration (the point cannot move in some direction) there is no K_x:
        # inf, whether C_x is singular exactly or only to round-off (inv would return 1e17 values)
        K_x = np.linalg.inv(C_x) if np.linalg.cond(C_x) < 1e12 else np.full((3, 3), np.inf)
        return HandStiffness(K_eff=1.0 / C_x[2, 2], K_cartesian=K_x, C_cartesian=C_x, C_joint=C_q,
                             spring_stiffness=kappa, jacobian=J, point_W=point)


def effective_hand_stiffness(arm_params: ArmParams, q: ArrayLike, sigma_deg: float | None, K_P: ArrayLike, *,
                             point_H: ArrayLike = HAND_TIP_H, body: str = "hand",
                             load_W: ArrayLike | None = None) -> HandStiffness:
    """Closed-loop Cartesian stiffness of an ESP / ESP+ arm at a hand point (module docstring).

    Args:
        arm_params: the arm (``hasy_arm_params()``: its model; its springs if ``sigma_deg`` is None).
        q: link configuration [rad] (n).
        sigma_deg: HASy stiffness setting in [0, 10] deg (FSJ springs on joints 1-4, BAVS on
            joint 5; ``hasy_springs``), or None for the springs of ``arm_params``.
        K_P: ESP motor-side stiffness (scalar, n-vector or SPD matrix) [Nm/rad].
        point_H: contact point in the body frame [m]; body: the body's name.
        load_W: optional static force [N] on the point at which the springs are linearised.

    Returns ``HandStiffness`` (``.K_eff`` the vertical stiffness [N/m]). For many
    configurations use ``HandStiffnessModel`` (builds the plant once).
    """
    return HandStiffnessModel(arm_params, K_P, point_H=point_H, body=body).at(q, sigma_deg, load_W=load_W)
