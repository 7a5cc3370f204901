"""A link-side trajectory for an elastic arm from a hand path: inverse kinematics along the path,
a C^infinity blend of the samples (Assumption 3 of Keppler et al., T-RO 2018, for ESP / ESP+),
and the torques the plan needs, checked against the limits before anything is simulated.

Task (5 conditions for a 5-DoF arm): a point of a body (the plate centre) at p*(t) and a
body-fixed direction (the plate normal) along n*(t). Newton (Gauss-Newton on the 6 residuals
[p(q) - p*; n(q) - n*], Jacobian [J_v; -[n]x J_w]) continues the solution from sample to
sample; the first sample is found by Drake's ``InverseKinematics`` from several seeds. A
sample that does not converge raises ``HandPathError`` naming its time, the target and its
distance from the arm's base.

Torques of the plan, exact for the model (1)-(2) without external forces:
    link torque   tau = M(q) qddot + C(q, qdot) qdot + g(q)           (the spring must deliver it)
    deflection    phi = psi^-1(tau),  theta = q + phi                    (38) with n = tau
    motor torque  u = B thetaddot + tau                                  (2), no friction
(thetaddot by the five-point stencil with h = 0.2 ms of the C^infinity trajectory, evaluated
between the grid samples: truncation h^4 theta^(6) / 90, round-off eps theta / h^2, both far
below 1e-3 rad/s^2).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NoReturn

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import Solve

from systems.common.models import add_model
from systems.elastic.arm import ArmParams

if TYPE_CHECKING:
    from systems.elastic.trajectory import Trajectory
from systems.elastic.link_model import LinkModel
from systems.elastic.springs import SpringInverseError, SpringSet

STENCIL_STEP = 2e-4


class HandPathError(ValueError):
    """The hand path leaves the arm's reach (inverse kinematics fails at a sample)."""


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class HandPathIK:
    """Inverse kinematics of a body point and a body-fixed direction along a path.

    Args:
        model: URDF in ``urdf/`` (its base weld places the arm).
        body: name of the body carrying the point (e.g. "hand").
        point_B: the point in the body frame [m]; normal_B: the direction in the body frame.

    Its plant context is scratch space (``TaskCorrectedTrajectory`` calls ``task`` in its update):
    ``task`` sets the positions before reading position kinematics only. Order-independent.
    """

    def __init__(self, model: str, body: str, point_B: ArrayLike, normal_B: ArrayLike) -> None:
        plant = MultibodyPlant(0.0)
        add_model(plant, model)
        plant.Finalize()
        if not plant.HasBodyNamed(body):
            raise ValueError(f"body = {body!r} is not a body of {model!r}")
        self.plant, self.model = plant, model
        self.n = plant.num_positions()
        self.frame = plant.GetBodyByName(body).body_frame()
        self.context = plant.CreateDefaultContext()
        self.point_B = np.asarray(point_B, float)
        nb = np.asarray(normal_B, float)
        if self.point_B.shape != (3,) or nb.shape != (3,) or not np.isfinite(nb).all() or np.linalg.norm(nb) == 0:
            raise ValueError("point_B and normal_B must be 3 finite values (normal_B non-zero)")
        self.normal_B = nb / np.linalg.norm(nb)
        self._point_B, self._normal_B = tuple(self.point_B.tolist()), tuple(self.normal_B.tolist())
        base = plant.get_body(plant.GetBodyIndices(self.frame.model_instance())[0])  # welded to the world
        self.base_position = plant.EvalBodyPoseInWorld(self.context, base).translation()

    def task(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p(q), n(q), J) with J the 6 x n Jacobian of [p; n]."""
        plant, ctx = self.plant, self.context
        plant.SetPositions(ctx, q)
        # X p_B and R n_B in plain floats (RigidTransform.multiply of a vector costs a Python
        # shape wrapper, several us, per 1 ms tick of TaskCorrectedTrajectory)
        r00, r10, r20, r01, r11, r21, r02, r12, r22, x, y, z = \
            self.frame.CalcPoseInWorld(ctx).GetAsMatrix34().ravel(order="F").tolist()
        a, b, c = self._point_B
        p = np.array([x + (r00 * a + r01 * b + r02 * c), y + (r10 * a + r11 * b + r12 * c),
                      z + (r20 * a + r21 * b + r22 * c)])
        a, b, c = self._normal_B
        nrm = np.array([r00 * a + r01 * b + r02 * c, r10 * a + r11 * b + r12 * c, r20 * a + r21 * b + r22 * c])
        Js = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self.frame, self.point_B,
                                               plant.world_frame(), plant.world_frame())
        return p, nrm, np.vstack([Js[3:], -_skew(nrm) @ Js[:3]])

    def first(self, point_W: ArrayLike, normal_W: ArrayLike, seeds: Sequence[ArrayLike], *,
              tol: float = 1e-9) -> np.ndarray | None:
        """Drake ``InverseKinematics`` from each seed; the solution closest to the first seed."""
        ik = InverseKinematics(self.plant, self.plant.CreateDefaultContext())
        p = np.asarray(point_W, float)
        ik.AddPositionConstraint(self.frame, self.point_B, self.plant.world_frame(), p - tol, p + tol)
        ik.AddAngleBetweenVectorsConstraint(self.frame, self.normal_B, self.plant.world_frame(),
                                            np.asarray(normal_W, float), 0.0, 1e-7)
        seeds = [np.asarray(s, float) for s in seeds]
        ik.prog().AddQuadraticErrorCost(1e-3 * np.eye(self.n), seeds[0], ik.q())
        best = None
        for s in seeds:
            r = Solve(ik.prog(), s)
            if r.is_success() and (best is None or r.get_optimal_cost() < best.get_optimal_cost()):
                best = r
        if best is None:
            return None
        return self.newton(best.GetSolution(ik.q()), point_W, normal_W)

    def newton(self, q: np.ndarray, point_W: ArrayLike, normal_W: ArrayLike, *, tol: float = 1e-10,
               max_iter: int = 20) -> np.ndarray | None:
        """Gauss-Newton from ``q``; the solution or None if the residual stays above ``tol``."""
        q = np.array(q, float)
        pt, nt = np.asarray(point_W, float), np.asarray(normal_W, float)
        for _ in range(max_iter):
            p, nrm, J = self.task(q)
            r = np.concatenate([p - pt, nrm - nt])
            if np.max(np.abs(r)) <= tol:
                return q
            q = q - np.linalg.lstsq(J, r, rcond=None)[0]
        return None

    def path(self, times: ArrayLike, points_W: ArrayLike, normals_W: ArrayLike,
             seeds: Sequence[ArrayLike]) -> np.ndarray:
        """Joint samples (N, n) along the path; ``HandPathError`` at the first unreachable sample.

        The continuation starts at an anchor sample solved by ``first`` from the seeds and 16
        perturbations of the first seed (the first sample, else the next of ten evenly spaced
        ones that succeeds) and runs Newton forwards and backwards from there."""
        times = np.asarray(times, float)
        P = np.asarray(points_W, float)
        Nn = np.asarray(normals_W, float)
        seeds = [np.asarray(s, float) for s in seeds]
        rng = np.random.default_rng(0)
        seeds = seeds + [seeds[0] + rng.uniform(-0.6, 0.6, self.n) for _ in range(16)]
        out = np.empty((times.size, self.n))
        anchor, q = None, None
        for k in np.unique(np.linspace(0, times.size - 1, min(10, times.size)).astype(int)):
            q = self.first(P[k], Nn[k], seeds)
            if q is not None:
                anchor = int(k)
                break
        if anchor is None:
            self._fail(times[0], P[0])
        out[anchor] = q
        for order in (range(anchor + 1, times.size), range(anchor - 1, -1, -1)):
            q = out[anchor]
            for k in order:
                q = self.newton(q, P[k], Nn[k])
                if q is None:
                    self._fail(times[k], P[k])
                out[k] = q
        return out

    def _fail(self, t, p) -> NoReturn:
        dist = float(np.linalg.norm(np.asarray(p) - self.base_position))
        raise HandPathError(f"the hand path is out of reach at t = {t:.4f} s: target {np.round(p, 4).tolist()} m, "
                            f"{dist:.3f} m from the base of {self.model!r} at {np.round(self.base_position, 3).tolist()}")


@dataclass
class TorquePlan:
    """Torques a link-side plan needs (module docstring), sampled on ``t``.

    Attributes: ``t`` (N,), ``link_torque`` (N, n), ``deflection`` (N, n) phi, ``motor_torque``
    (N, n) u, ``limits`` (n,), ``peak_ratio`` (n,) max |u| / limit per joint, ``link_peak_ratio``
    (n,) max |tau| / limit, ``exceeded`` (list of joint numbers, 1-based, where |u| > limit).
    """

    t: np.ndarray
    link_torque: np.ndarray
    deflection: np.ndarray
    motor_torque: np.ndarray
    limits: np.ndarray
    peak_ratio: np.ndarray
    link_peak_ratio: np.ndarray
    exceeded: list

    def report(self) -> str:
        rows = [f"joint {i + 1}: max |u| {np.abs(self.motor_torque[:, i]).max():.1f} Nm "
                f"(limit {self.limits[i]:g}, x{self.peak_ratio[i]:.2f}), max |tau| "
                f"{np.abs(self.link_torque[:, i]).max():.1f} Nm" for i in range(self.limits.size)]
        return "; ".join(rows)


def plan_torques(arm_params: ArmParams, trajectory: Trajectory, t: ArrayLike) -> TorquePlan:
    """Link, spring and motor torques of ``trajectory`` (with ``derivatives(t)``) at the times
    ``t`` for the arm ``arm_params`` (module docstring)."""
    t = np.asarray(t, float)
    if t.ndim != 1 or t.size < 1 or not np.all(np.isfinite(t)):
        raise ValueError("t must be a non-empty 1-D array of finite times")
    model = LinkModel(model=arm_params.model, derivatives="stencil")
    springs = SpringSet(arm_params.springs)

    def link_and_theta(tt):
        d = trajectory.derivatives(tt)
        tau = model.F(d[0], d[1], d[2], d[1])
        try:
            phi = springs.inverse(tau)
        except SpringInverseError as err:
            raise ValueError(f"the plan needs spring torques beyond the springs' range at t = {tt:.4f} s: {err}") from None
        return tau, phi, d[0] + phi

    h = STENCIL_STEP
    tau = np.empty((t.size, arm_params.n))
    phi = np.empty_like(tau)
    thdd = np.empty_like(tau)
    for k, tt in enumerate(t):
        tau[k], phi[k], th0 = link_and_theta(tt)
        th = [link_and_theta(tt + j * h)[2] for j in (-2, -1, 1, 2)]
        thdd[k] = (-th[0] + 16 * th[1] - 30 * th0 + 16 * th[2] - th[3]) / (12 * h * h)
    u = arm_params.vector("B") * thdd + tau
    lim = arm_params.vector("torque_limits")
    ratio = np.abs(u).max(0) / lim
    return TorquePlan(t=t, link_torque=tau, deflection=phi, motor_torque=u, limits=lim, peak_ratio=ratio,
                      link_peak_ratio=np.abs(tau).max(0) / lim, exceeded=[int(i) + 1 for i in np.where(ratio > 1)[0]])
