"""Model-based link quantities and their time derivatives for the ESP controllers.

Footnote 13 of Keppler et al. (T-RO 2018): higher derivatives of q are computed from the plant
model, never by differentiating measurements. ``LinkModel`` holds an arm-only MultibodyPlant
(double and AutoDiffXd, built from the arm's model file) and provides, for the link dynamics
M(q) qddot + C(q, qdot) qdot + g(q) = tau (1):

    qddot(q, v, tau)                                 forward dynamics (tau_ext = 0)
    qdddot(q, v, qddot, tau_dot)                     its time derivative (AutoDiffXd, exact)
    F(q, v, a, w) = g(q) + M(q) a + C(q, v) w        the model part of n in (39)
    F_derivatives(...) -> F, dF/dt, d^2F/dt^2        along the model trajectory

C(q, v) w with the Christoffel-symbol C follows from inverse dynamics by polarisation:
M a + C(q, v) w = (ID(q, v + w, 2a) - ID(q, v - w, -2a)) / 4 with ID = M vdot + C(q, v) v.

Two methods (``derivatives=``):

* ``"autodiff"`` (default): qdddot and dF/dt are exact (forward-mode AutoDiffXd with the time
  derivatives of (q, v, a, w) as seed). pydrake's AutoDiffXd is first order, so d^2F/dt^2 is
  the central difference of those exact first derivatives at t +- h along the model-predicted
  trajectory (q, v from their Taylor expansions with qddot and qdddot, a and w from the desired
  trajectory; the prediction is exact to the order that d^2F/dt^2 needs), h = ``AUTODIFF_STEP``
  = 1e-6 s. Its truncation error h^2/6 d^4F/dt^4 is largest right after an impact (qdddot ~ 5e3
  rad/s^3): against a four-point stencil of the exact dF/dt the ESP torque is off by 6e-11 Nm at
  h = 1e-6 s, by 7e-9 Nm at 1e-5 s and by 7e-7 Nm at 1e-4 s (the step used before).
* ``"stencil"``: the same time derivatives from double-precision model evaluations along the
  same model-predicted trajectory, at the four offsets s = +-h, +-2h (h = ``STENCIL_STEP`` =
  2e-4 s) of q~(s) = q + v s + qddot s^2/2, v~(s) = v + qddot s: qdddot from the four-point
  stencil of inverse dynamics H(s) = M qddot + C v~ + g (a central difference is
  truncation-bound right after an impact), dF/dt and d^2F/dt^2 from the five-point stencils of
  F~(s) = F(q~, v~, a, w) with the centre F(q, v, a, w) plus C(q, qdddot) qdot_d for the
  qdddot s^2/2 term that v~ lacks (F is bilinear in (v, w)). Each offset costs one
  SetPositionsAndVelocities, one force-element evaluation (gravity, taken up by the inverse
  dynamics) and three inverse dynamics calls (``_points``). Several times cheaper than "autodiff" (an AutoDiffXd plant call costs more than ten double ones; docs/benchmarks.md). The ESP torques of the two routes agree to below 1e-9 Nm along the impact and
  tracking experiments (tests check 1e-8 Nm along a closed-loop trajectory).

``trajectory_terms`` evaluates everything one controller tick needs with the fewest plant calls
(M, C v and g once, one Cholesky factor of M shared by qddot, qdddot and the caller's damping
design, the centre of the stencil at the positions and velocities already set; a resting desired
trajectory needs no inverse dynamics for F).

Neither differentiates a measured signal: every difference is taken of the model along its own
predicted trajectory.
"""
from __future__ import annotations

import functools
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_

from systems.common import small_linalg
from systems.common.models import add_model

if TYPE_CHECKING:
    from systems.elastic.arm import ElasticJointArm

#: Step [s] of the central difference of the exact (AutoDiffXd) dF/dt for d^2F/dt^2.
AUTODIFF_STEP = 1e-6
#: Step [s] of the stencils of the ``"stencil"`` route (qdddot, dF/dt, d^2F/dt^2).
STENCIL_STEP = 2e-4
#: The stencil points s = k h (k in steps), the centre s = 0 included.
_POINTS = (-2.0, -1.0, 0.0, 1.0, 2.0)
#: Weights on the points: 12 h dY/ds = _D1 @ Y (truncation h^4/30 Y^(5), round-off ~1.5 eps
#: |Y| / h); 12 h^2 d^2Y/ds^2 = _D2 @ Y (truncation h^4/90 Y^(6)).
_D1 = np.array([1.0, -8.0, 0.0, 8.0, -1.0])
_D2 = np.array([-1.0, 16.0, -30.0, 16.0, -1.0])
_CENTRE = 2
_D1.flags.writeable = _D2.flags.writeable = False


def _read_only(a: np.ndarray) -> np.ndarray:
    """``a`` made read-only: the lru caches below hand the same array to every caller and context."""
    a.flags.writeable = False
    return a


@functools.lru_cache(maxsize=8)
def _taylor(h: float) -> np.ndarray:
    """Rows [1, s, s^2/2] at the points s = k h (Taylor coefficients of the model trajectory)."""
    return _read_only(np.array([[1.0, k * h, (k * h) ** 2 / 2] for k in _POINTS]))


@functools.lru_cache(maxsize=8)
def _point_map(n: int) -> np.ndarray:
    """[q, v, w, a] -> [q, v, v + w/4, v - w/4, a/2, -a/2] (blocks of n): the positions, velocities
    and accelerations of a point's inverse dynamics calls (``LinkModel._points``)."""
    I, Z = np.eye(n), np.zeros((n, n))
    return _read_only(np.block([[I, Z, Z, Z, Z, Z], [Z, I, I, I, Z, Z], [Z, Z, I / 4, -I / 4, Z, Z],
                                [Z, Z, Z, Z, I / 2, -I / 2]]))


#: the order in which ``LinkModel._points`` visits the points: the centre first (with
#: ``centre_set`` the context holds its positions and velocities)
_ORDER = (_CENTRE, 0, 1, 3, 4)


@functools.lru_cache(maxsize=8)
def _weights(h: float, moving: bool) -> np.ndarray:
    """Rows F(0), dF/dt, d^2F/dt^2, dH/dt as weights on the plant outputs of the five points
    stacked in the order ``_ORDER`` (``LinkModel._points``): moving, per point [ID_H, E_+, E_-]
    with H = ID_H and F~ = E_+ - E_-; resting, per point [-g, ID_H] with H = ID_H + g, F~ = g."""
    d1, d2 = _D1 / (12 * h), _D2 / (12 * h * h)
    c = np.zeros(5)
    c[_CENTRE] = 1.0
    per = (np.array([[1.0, 0, 0], [0, 1, -1], [0, 1, -1], [0, 1, -1]]) if moving else
           np.array([[-1.0, 1], [-1, 0], [-1, 0], [-1, 0]]))
    k = list(_ORDER)
    return _read_only(np.array([np.kron(w[k], p) for w, p in zip((c, d1, d2, d1), per[[3, 1, 2, 0]])]))


class ModelTerms(NamedTuple):
    """What ``LinkModel.trajectory_terms`` returns: M(q) and its Cholesky factor L (M = L L^T)
    with L^-1, qddot, qdddot, and the rows F, dF/dt, d^2F/dt^2 along the model trajectory
    (``F_rows``, (3, n); also as ``F``, ``F_dot``, ``F_ddot``)."""

    M: np.ndarray
    L: np.ndarray
    L_inv: np.ndarray
    qddot: np.ndarray
    qdddot: np.ndarray
    F_rows: np.ndarray

    @property
    def F(self) -> np.ndarray:
        return self.F_rows[0]

    @property
    def F_dot(self) -> np.ndarray:
        return self.F_rows[1]

    @property
    def F_ddot(self) -> np.ndarray:
        return self.F_rows[2]


class LinkModel:
    """Arm-only link dynamics of an ``ElasticJointArm`` (or a model file) for controllers.

    Its plant contexts (double and AutoDiffXd) and force buffers are scratch space shared by every
    caller: each method sets the positions and velocities it evaluates at before reading anything
    (the parameters never change), ``CalcForceElementsContribution`` overwrites the buffer it is
    read from in the same call, and the zero-force buffer is never written, so no result depends
    on the order of calls or on the contexts of earlier calls."""

    def __init__(self, arm: ElasticJointArm | None = None, *, model: str | None = None, gravity: bool | None = None,
                 derivatives: str = "autodiff") -> None:
        if derivatives not in ("autodiff", "stencil"):
            raise ValueError(f"derivatives = {derivatives!r} is not one of ('autodiff', 'stencil')")
        self.derivatives = derivatives
        if arm is not None:
            model = arm.params.model
            gravity = arm.gravity
        if model is None:
            raise ValueError("LinkModel needs an ElasticJointArm or a model file name")
        plant = MultibodyPlant(0.0)
        inst = add_model(plant, model)[0]
        if gravity is False:
            plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        for j in plant.GetJointIndices():   # (1) has no joint damping (its terms: never in ID or C v)
            joint = plant.get_joint(j)
            joint.set_default_damping_vector(np.zeros(joint.num_velocities()))
        plant.Finalize()
        self.plant = plant
        self.n = plant.num_velocities()
        self.context = plant.CreateDefaultContext()
        self.plant_ad = plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()
        self._forces = MultibodyForces_[float](plant)
        self._forces_ad = MultibodyForces_[AutoDiffXd](self.plant_ad)
        self._instance = inst
        self._zeros = np.zeros(self.n)
        self._zeros.flags.writeable = False
        self._forces_g = MultibodyForces_[float](plant)
        self._check_force_elements()

    def _check_force_elements(self):
        """The stencil route takes g from the plant's force elements (``_points``): they must be
        gravity alone, as in (1)."""
        rng = np.random.default_rng(0)
        q, v, a = (rng.uniform(-1.0, 1.0, self.n) for _ in range(3))
        self._set(q, v)
        self.plant.CalcForceElementsContribution(self.context, self._forces_g)
        with_fe = self.plant.CalcInverseDynamics(self.context, a, self._forces_g)
        g = -self.plant.CalcGravityGeneralizedForces(self.context)
        ref = self.plant.CalcInverseDynamics(self.context, a, self._forces) + g
        if not np.allclose(with_fe, ref, rtol=1e-12, atol=1e-12 * (1.0 + np.abs(ref).max())):
            raise ValueError("LinkModel: the model's force elements are not gravity alone (model (1) has "
                             "no springs, dampers or bushings on the link side)")

    # ---- double ----------------------------------------------------------------------
    def _set(self, q, v):
        self.plant.SetPositions(self.context, q)
        self.plant.SetVelocities(self.context, v)

    def terms(self, q: ArrayLike, v: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """M(q), C(q, v) v, g(q) (g as in (1): M qddot + C qdot + g = tau)."""
        self._set(q, v)
        return (self.plant.CalcMassMatrix(self.context), self.plant.CalcBiasTerm(self.context),
                -self.plant.CalcGravityGeneralizedForces(self.context))

    def qddot(self, q: ArrayLike, v: ArrayLike, tau: np.ndarray) -> np.ndarray:
        """Forward dynamics qddot = M^-1 (tau - C v - g)."""
        M, Cv, g = self.terms(q, v)
        return np.linalg.solve(M, tau - Cv - g)

    def F(self, q: ArrayLike, v: ArrayLike, a: ArrayLike, w: ArrayLike) -> np.ndarray:
        """g(q) + M(q) a + C(q, v) w (polarised inverse dynamics)."""
        self.plant.SetPositions(self.context, q)
        return self._F_here(v, a, w, -self.plant.CalcGravityGeneralizedForces(self.context))

    def _F_here(self, v, a, w, g):
        """F at the positions already set in the context, whose gravity term is g: the two
        inverse dynamics calls change only the velocities."""
        plant, ctx, forces = self.plant, self.context, self._forces
        plant.SetVelocities(ctx, v + w)
        id1 = plant.CalcInverseDynamics(ctx, 2 * a, forces)
        plant.SetVelocities(ctx, v - w)
        return 0.25 * (id1 - plant.CalcInverseDynamics(ctx, -2 * a, forces)) + g

    def coriolis(self, q: ArrayLike, v: ArrayLike, w: ArrayLike) -> np.ndarray:
        """C(q, v) w with the Christoffel-symbol C (C(q, v) v is the bias term)."""
        z = np.zeros(self.n)
        return self.F(q, v, z, w) - self.F(q, v, z, z)

    # ---- AutoDiffXd (one derivative direction: d/dt) -----------------------------------
    def _ad(self, x, xdot):
        return InitializeAutoDiff(np.asarray(x, float), np.asarray(xdot, float).reshape(-1, 1)).ravel()

    def _set_ad(self, q, v):
        self.plant_ad.SetPositions(self.context_ad, q)
        self.plant_ad.SetVelocities(self.context_ad, v)

    @staticmethod
    def _split(y):
        y = np.asarray(y)
        return ExtractValue(y).reshape(y.shape), ExtractGradient(y.reshape(-1)).reshape(y.shape)

    def qdddot(self, q: ArrayLike, v: ArrayLike, qdd: ArrayLike, tau_dot: np.ndarray) -> np.ndarray:
        """d/dt qddot along the trajectory: from M qddot + C v + g = tau,
        M qdddot = tau_dot - [Mdot qddot + d/dt (C v) + d/dt g] (AutoDiffXd, or the four-point
        stencil of H(s) = M(q(s)) qddot + C(q(s), v(s)) v(s) + g(q(s)), ``_points``)."""
        if self.derivatives == "stencil":
            Y = self._points(q, v, qdd, None, STENCIL_STEP)
            M, _, _ = self.terms(q, v)
            return np.linalg.solve(M, tau_dot - Y[3])
        qa, va = self._ad(q, v), self._ad(v, qdd)
        self._set_ad(qa, va)
        M = self.plant_ad.CalcMassMatrix(self.context_ad)
        Cv = self.plant_ad.CalcBiasTerm(self.context_ad)
        g = -self.plant_ad.CalcGravityGeneralizedForces(self.context_ad)
        M0, Md = self._split(M)
        _, Cvd = self._split(Cv)
        _, gd = self._split(g)
        return np.linalg.solve(M0, tau_dot - Md @ qdd - Cvd - gd)

    def F_dot(self, x: tuple, xdot: tuple) -> tuple[np.ndarray, np.ndarray]:
        """(F, dF/dt) at x = (q, v, a, w) moving with xdot = (qdot, vdot, adot, wdot)."""
        q, v, a, w = (self._ad(xi, xdi) for xi, xdi in zip(x, xdot))
        self.plant_ad.SetPositions(self.context_ad, q)
        g = -self.plant_ad.CalcGravityGeneralizedForces(self.context_ad)
        forces = self._forces_ad
        self.plant_ad.SetVelocities(self.context_ad, v + w)
        id1 = self.plant_ad.CalcInverseDynamics(self.context_ad, 2 * a, forces)
        self.plant_ad.SetVelocities(self.context_ad, v - w)
        id2 = self.plant_ad.CalcInverseDynamics(self.context_ad, -2 * a, forces)
        Fa = 0.25 * (id1 - id2) + g
        return self._split(Fa)

    def F_derivatives(self, q: np.ndarray, v: np.ndarray, qdd: np.ndarray, qddd: np.ndarray, des: np.ndarray,
                      h: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """F, dF/dt, d^2F/dt^2 with a = qddot_d, w = qdot_d along the model trajectory.

        ``des`` is the (5, n) desired-trajectory array [q_d, qdot_d, qddot_d, q_d3, q_d4]; ``h``
        defaults to ``AUTODIFF_STEP`` or ``STENCIL_STEP``.
        """
        if self.derivatives == "stencil":
            h = STENCIL_STEP if h is None else h
            F0, F1, F2, _ = self._points(q, v, qdd, des, h, with_H=False)
            return F0, F1, F2 + self._qdddot_term(q, qddd, des)
        h = AUTODIFF_STEP if h is None else h
        _, qdot_d, qddot_d, q_d3, q_d4 = des

        def state(s):
            x = (q + v * s + qdd * s * s / 2 + qddd * s**3 / 6, v + qdd * s + qddd * s * s / 2,
                 qddot_d + q_d3 * s + q_d4 * s * s / 2, qdot_d + qddot_d * s + q_d3 * s * s / 2)
            xd = (v + qdd * s + qddd * s * s / 2, qdd + qddd * s, q_d3 + q_d4 * s,
                  qddot_d + q_d3 * s + q_d4 * s * s / 2)
            return x, xd

        F0, F1 = self.F_dot(*state(0.0))
        _, Fp = self.F_dot(*state(h))
        _, Fm = self.F_dot(*state(-h))
        return F0, F1, (Fp - Fm) / (2 * h)

    # ---- stencil route and the per-tick bundle ------------------------------------------
    def _points(self, q, v, qdd, des, h, with_H=True, centre_set=False, centre_gravity=None, moving=None):
        """The stencils along q~(s) = q + v s + qddot s^2/2, v~(s) = v + qddot s (the model trajectory
        to the order that qdddot and d^2F/dt^2 need) at s = -2h, -h, 0, h, 2h, of H(s) = M qddot +
        C v~ + g and of F~(s) = F(q~, v~, a(s), w(s)) with a, w from the desired trajectory ``des``
        (None: H only). Returns the rows [F~(0), dF~/dt, d^2F~/dt^2, dH/dt] (4, n) (dH/dt is
        meaningless without ``with_H``, the F rows without ``des``).

        Per offset one SetPositionsAndVelocities and, with the gravity forces of the plant's force
        elements (``CalcForceElementsContribution``, cheaper than the generalized gravity term),
        H = ID(q~, v~, qddot) + g in one inverse dynamics call (the plant's CalcInverseDynamics
        takes gravity from the forces it is given) and F~ by polarisation at a quarter of w,
        E_+ - E_- with E_+ = ID(q~, v~ + w/4, a/2) + g, E_- = ID(q~, v~ - w/4, -a/2): M a + C(v~, w) + g.
        At the centre no H (its weight is 0), and with ``centre_set`` (the context holds q and v;
        for a moving desired trajectory the force elements are filled at q, for a resting one
        ``centre_gravity`` is the plant's gravity output there) no SetPositionsAndVelocities and no
        gravity. ``moving``: whether ``des[1:]`` is nonzero (computed if None). A resting
        desired trajectory (``des[1:]`` = 0: a = w = 0 at every point) makes F~ = g(q~), the
        generalized gravity term, without the pair. The outputs are stacked and combined with the
        stencil weights by one matrix product (``_weights``)."""
        plant, ctx, forces, fg = self.plant, self.context, self._forces, self._forces_g
        set_qv, set_v = plant.SetPositionsAndVelocities, plant.SetVelocities
        inverse_dynamics = plant.CalcInverseDynamics
        n = self.n
        zero = self._zeros
        if moving is None:
            moving = des is not None and bool(des[1:].any())
        P = _taylor(h)                                   # rows [1, s, s^2/2] per point
        if moving:
            # [q~, v~ | v~ + w/4 | v~ - w/4 | a/2 | -a/2] per point, w(s) = qdot_d(s), a(s) = qddot_d(s)
            X = (P @ np.concatenate((q, v, des[1:3].ravel(), v, qdd, des[2:4].ravel(), qdd, zero,
                                     des[3:5].ravel())).reshape(3, 4 * n)) @ _point_map(n)
            pts = tuple(zip(X[:, :2 * n], X[:, 2 * n:3 * n], X[:, 3 * n:4 * n], X[:, 4 * n:5 * n], X[:, 5 * n:]))
            forces_in = plant.CalcForceElementsContribution
            out = []
            for k in _ORDER:
                x, vp, vm, ap, am = pts[k]
                if k == _CENTRE:
                    if not centre_set:
                        set_qv(ctx, x)
                        forces_in(ctx, fg)
                    out.append(zero)
                else:
                    set_qv(ctx, x)
                    forces_in(ctx, fg)
                    out.append(inverse_dynamics(ctx, qdd, fg) if with_H else zero)
                set_v(ctx, vp)
                out.append(inverse_dynamics(ctx, ap, fg))
                set_v(ctx, vm)
                out.append(inverse_dynamics(ctx, am, forces))
        else:
            X = P @ np.concatenate((q, v, v, qdd, qdd, zero)).reshape(3, 2 * n)   # [q~, v~] per point
            gravity = plant.CalcGravityGeneralizedForces
            out = []
            for k in _ORDER:
                x = X[k]
                if k == _CENTRE:
                    if not centre_set:
                        set_qv(ctx, x)
                        out += (gravity(ctx), zero)
                    else:
                        out += (centre_gravity, zero)
                else:
                    set_qv(ctx, x)
                    out += (gravity(ctx), inverse_dynamics(ctx, qdd, forces) if with_H else zero)
        return _weights(h, moving) @ np.array(out)

    def _qdddot_term(self, q, qddd, des):
        """C(q, qdddot) qdot_d: the qdddot s^2/2 term of v(s) that v~ lacks in d^2F/dt^2 (F is
        bilinear in (v, w) through the Christoffel form); two inverse dynamics calls at q (the
        positions are set), none when qdot_d = 0."""
        w = des[1]
        if not w.any():
            return 0.0
        plant, ctx, forces = self.plant, self.context, self._forces
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, qddd + w)
        id1 = plant.CalcInverseDynamics(ctx, self._zeros, forces)
        plant.SetVelocities(ctx, qddd - w)
        return 0.25 * (id1 - plant.CalcInverseDynamics(ctx, self._zeros, forces))

    def trajectory_terms(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray, tau_dot: np.ndarray,
                         des: np.ndarray) -> ModelTerms:
        """Everything a controller tick needs (footnote 13): M(q) = L L^T, qddot = M^-1 (tau - C v
        - g), qdddot (``qdddot``) for d/dt tau = ``tau_dot``, and F, dF/dt, d^2F/dt^2
        (``F_derivatives``) with a = qddot_d, w = qdot_d, ``des`` = [q_d, ..., q_d^(4)] (5, n).

        The same values as those methods with fewer plant calls: M, C v and g once; on the
        stencil route the centre at the positions and velocities set for them, H and F~ sharing
        the positions, velocities and gravity term of each offset (``_points``) and one matrix
        product forming the derivatives of both; one Cholesky factor of M for every solve
        (returned for the caller's damping design)."""
        plant, ctx = self.plant, self.context
        self._set(q, v)
        M = plant.CalcMassMatrix(ctx)
        moving = self.derivatives == "stencil" and bool(des[1:].any())
        if moving:   # C v + g in one call with the force elements, which the stencil's centre reuses
            plant.CalcForceElementsContribution(ctx, self._forces_g)
            G, bias = None, plant.CalcInverseDynamics(ctx, self._zeros, self._forces_g)
        else:
            G = plant.CalcGravityGeneralizedForces(ctx)      # -g
            bias = plant.CalcBiasTerm(ctx) - G               # C v + g
        L = small_linalg.cholesky(M)
        Li = small_linalg.inv(L)
        LiT = Li.T
        qdd = LiT @ (Li @ (tau - bias))
        if self.derivatives == "stencil":
            # rows F, F', F'' (without the qdddot term), H'
            Y = self._points(q, v, qdd, des, STENCIL_STEP, centre_set=True, centre_gravity=G, moving=moving)
            qddd = LiT @ (Li @ (tau_dot - Y[3]))
            F_rows = Y[:3]
            F_rows[2] += self._qdddot_term(q, qddd, des)
        else:
            qddd = self.qdddot(q, v, qdd, tau_dot)
            F_rows = np.array(self.F_derivatives(q, v, qdd, qddd, des))
        return ModelTerms(M, L, Li, qdd, qddd, F_rows)
