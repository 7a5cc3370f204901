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
  trajectory): truncation O(h^2) (the state prediction lacks q^(4)), h = 1e-4 s, relative
  error ~1e-6 on d^2F/dt^2 (an effect of ~1e-5 Nm on the ESP torque).
* ``"stencil"``: the same time derivatives from double-precision model evaluations along the
  same model-predicted trajectory (central differences for qdddot, five-point stencils for
  dF/dt and d^2F/dt^2), several times cheaper (an AutoDiffXd plant call costs more than
  ten double ones; README, "Benchmarks"); the two agree to 1e-6 (tests).

Neither differentiates a measured signal: every difference is taken of the model along its own
predicted trajectory.
"""
from __future__ import annotations

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_

from systems.common.models import add_model

FD_STEP = 1e-4


class LinkModel:
    """Arm-only link dynamics of an ``ElasticJointArm`` (or a model file) for controllers."""

    def __init__(self, arm=None, *, model: str | None = None, gravity: bool | None = None,
                 derivatives: str = "autodiff"):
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
        plant.Finalize()
        self.plant = plant
        self.n = plant.num_velocities()
        self.context = plant.CreateDefaultContext()
        self.plant_ad = plant.ToAutoDiffXd()
        self.context_ad = self.plant_ad.CreateDefaultContext()
        self._forces = MultibodyForces_[float](plant)
        self._forces_ad = MultibodyForces_[AutoDiffXd](self.plant_ad)
        self._instance = inst

    # ---- double ----------------------------------------------------------------------
    def _set(self, q, v):
        self.plant.SetPositions(self.context, q)
        self.plant.SetVelocities(self.context, v)

    def terms(self, q, v):
        """M(q), C(q, v) v, g(q) (g as in (1): M qddot + C qdot + g = tau)."""
        self._set(q, v)
        return (self.plant.CalcMassMatrix(self.context), self.plant.CalcBiasTerm(self.context),
                -self.plant.CalcGravityGeneralizedForces(self.context))

    def qddot(self, q, v, tau):
        """Forward dynamics qddot = M^-1 (tau - C v - g)."""
        M, Cv, g = self.terms(q, v)
        return np.linalg.solve(M, tau - Cv - g)

    def _id(self, q, v, vdot):
        self._set(q, v)
        return self.plant.CalcInverseDynamics(self.context, vdot, self._forces)

    def F(self, q, v, a, w):
        """g(q) + M(q) a + C(q, v) w (polarised inverse dynamics)."""
        self.plant.SetPositions(self.context, q)
        g = -self.plant.CalcGravityGeneralizedForces(self.context)
        return 0.25 * (self._id(q, v + w, 2 * a) - self._id(q, v - w, -2 * a)) + g

    def coriolis(self, q, v, w):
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

    def qdddot(self, q, v, qdd, tau_dot):
        """d/dt qddot along the trajectory: from M qddot + C v + g = tau,
        M qdddot = tau_dot - [Mdot qddot + d/dt (C v) + d/dt g] (AutoDiffXd, or the central
        difference of H(s) = M(q(s)) qddot + C(q(s), v(s)) v(s) + g(q(s)) with the stencil)."""
        if self.derivatives == "stencil":
            h = 1e-5  # first difference: truncation 8e-9, round-off ~1e-10 (relative)
            Hp = self.F(q + v * h + qdd * h * h / 2, v + qdd * h, qdd, v + qdd * h)
            Hm = self.F(q - v * h + qdd * h * h / 2, v - qdd * h, qdd, v - qdd * h)
            M, _, _ = self.terms(q, v)
            return np.linalg.solve(M, tau_dot - (Hp - Hm) / (2 * h))
        qa, va = self._ad(q, v), self._ad(v, qdd)
        self._set_ad(qa, va)
        M = self.plant_ad.CalcMassMatrix(self.context_ad)
        Cv = self.plant_ad.CalcBiasTerm(self.context_ad)
        g = -self.plant_ad.CalcGravityGeneralizedForces(self.context_ad)
        M0, Md = self._split(M)
        _, Cvd = self._split(Cv)
        _, gd = self._split(g)
        return np.linalg.solve(M0, tau_dot - Md @ qdd - Cvd - gd)

    def F_dot(self, x, xdot):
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

    def F_derivatives(self, q, v, qdd, qddd, des, h: float = FD_STEP):
        """F, dF/dt, d^2F/dt^2 with a = qddot_d, w = qdot_d along the model trajectory.

        ``des`` is the (5, n) desired-trajectory array [q_d, qdot_d, qddot_d, q_d3, q_d4].
        """
        _, qdot_d, qddot_d, q_d3, q_d4 = des

        def state(s):
            x = (q + v * s + qdd * s * s / 2 + qddd * s**3 / 6, v + qdd * s + qddd * s * s / 2,
                 qddot_d + q_d3 * s + q_d4 * s * s / 2, qdot_d + qddot_d * s + q_d3 * s * s / 2)
            xd = (v + qdd * s + qddd * s * s / 2, qdd + qddd * s, q_d3 + q_d4 * s,
                  qddot_d + q_d3 * s + q_d4 * s * s / 2)
            return x, xd

        if self.derivatives == "stencil":
            Fs = [self.F(*state(k * h)[0]) for k in (-2, -1, 0, 1, 2)]
            F1 = (Fs[0] - 8 * Fs[1] + 8 * Fs[3] - Fs[4]) / (12 * h)
            F2 = (-Fs[0] + 16 * Fs[1] - 30 * Fs[2] + 16 * Fs[3] - Fs[4]) / (12 * h * h)
            return Fs[2], F1, F2
        F0, F1 = self.F_dot(*state(0.0))
        _, Fp = self.F_dot(*state(h))
        _, Fm = self.F_dot(*state(-h))
        return F0, F1, (Fp - Fm) / (2 * h)

