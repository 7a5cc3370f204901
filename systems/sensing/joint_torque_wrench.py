"""The contact wrench on the hand from joint-torque sensing, without a wrist sensor: the
Hand Arm System's measurement tau_J = psi(theta - q) with the link-side model removed.

External joint torque: the velocity disturbance observer (66)-(70) in its momentum form
(generalized-momentum observer, De Luca and Mattone, ICRA 2005). With p = M(q) qdot and the
link dynamics M qddot + C qdot + g = tau_J + tau_ext (1), Mdot = C + C^T gives
pdot = tau_J + tau_ext + C^T qdot - g, and the residual

    r(t) = K_O (p(t) - p(0) - int_0^t (tau_J + C^T qdot - g + r) ds)                         (i)

obeys rdot = K_O (tau_ext - r): a first-order lag of tau_ext with time constant 1 / K_O,
the same error dynamics as (69)-(70) of the velocity form (there M^-1 K_O), but without any
acceleration and without sampling lag: the velocity form's backward-Euler update uses qdot at
t_k for the step to t_{k+1}, which in the dribbling motion leaves errors of K_O h qddot
(measured 8.6 Nm at joint 2 for K_O = 100 Nm s/rad, i.e. 50 N at the hand). Here (i) is
sampled with the trapezoidal rule (second order, A-stable for every K_O h):

    I_{k+1} = I_k + h/2 (f_k + f_{k+1}),   f = beta + r,   beta = tau_J + C^T qdot - g
    r_{k+1} (1 + K_O h / 2) = K_O (p_{k+1} - p_0 - I_k - h/2 (f_k + beta_{k+1})).

Time-stamped packets (a sampled sensor with latency or lost packets, ``SensorFault``). The
residual (i) is exact only when tau_J, q and qdot are of the same instant: a tau_J packet L late
against the present q, qdot leaves an error of about L tau_J' in r (the step's torque change;
1 ms at the elastic arm's 620 Nm/s on the shoulder: 0.6 Nm), and a held packet one of h tau_J'
on that step. With the packets' sample times (input ``joint_torque_sample_time``) the update
pairs each packet with the link state of its sample time (kept for ``max_sample_delay``) and
skips a packet it has already used (a held one); the next new packet closes the gap with one
trapezoidal step of length dt = (its sample index - the last one) h:

    r_new (1 + K_O dt / 2) = K_O (p_new - p_0 - I - dt/2 (f_last + beta_new)),

so the residual is that of the fault-free sensor at the packets' sample times (delayed by the
latency; across a gap of g packets the trapezoidal rule over g h, error O((g h)^3) in the
integral), and the outputs hold during a gap. Unconnected, every packet is taken as sampled at
its tick (the former update, bitwise).

C^T qdot = Mdot qdot - C qdot, with Mdot qdot the central difference of M along qdot
(M(q + eps qdot) - M(q - eps qdot)) qdot / (2 eps) and C qdot Drake's bias term.

Wrench at {EE}. A 5-DoF arm gives five equations tau_ext = J_v^T F + J_w^T M for the six
wrench components (J the {EE}-origin Jacobian). The plate transmits no moment about its normal
(no torsional friction): M . x_EE = 0. With F = R_WE F_E, M = R_WE M_E and M_E,x = 0 the five
unknowns [F_E (3), M_E,y, M_E,z] solve

    [J_v^T R_WE,  J_w^T R_WE[:, 1:3]] x = tau_ext_hat

(least squares for a redundant arm; the condition number is an output). The result is the
wrench the environment exerts on the hand, force first, about the {EE} origin, in {EE}: the
input of ``BallObserver3D`` and its solidification (64).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import RigidTransform
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import LeafSystem

from systems.common import small_linalg
from systems.common.validation import require_positive
from systems.sensing.acceleration_observer import make_private_plant
from systems.sensing.sensor_faults import SampleHistory, sample_index

MDOT_STEP = 1e-6


class JointTorqueWrenchEstimator(LeafSystem):
    """tau_ext and the hand wrench from the measured joint torques (module docstring).

    .. pydrake_system::

        name: JointTorqueWrenchEstimator
        input_ports:
        - link_state
        - joint_torque
        - joint_torque_sample_time
        output_ports:
        - tau_ext_estimate
        - contact_wrench_EE
        - condition_number

    Inputs: ``link_state`` (2n) [q, qdot] measured; ``joint_torque`` (n) tau_J = psi(theta - q)
    (measured, e.g. with noise); optional ``joint_torque_sample_time`` (1) [s], the time at which
    the present tau_J packet was sampled (``SensorFault``'s ``sample_time``; unconnected: the
    tick itself). Outputs: ``tau_ext_estimate`` (n) r of (i); ``contact_wrench_EE``
    (6) [F; M] on the hand at the {EE} origin in {EE}, M_x = 0; ``condition_number`` (1) of
    the 5-column map. Discrete (``period``): state [r (n), I (n), f (n), p_0 (n), started (1),
    wrench (6), condition (1), last sample index (1), stored link states (1), link-state
    buffer ((D + 1) 2n, newest first)]; the outputs are state, so none has direct feedthrough.

    Args:
        k_O: observer gain K_O [1/s] (scalar or per joint): the estimate lags tau_ext by 1/K_O.
        model: URDF of the arm; ee_body: the hand body; X_BodyEE: {EE} in the body frame.
        period: sampling period [s] (1 ms).
        max_sample_delay: the largest age [s] of a tau_J packet the reader pairs with the link
            state of its sample time (the sensor's stated latency; D = max_sample_delay / period
            link states are kept), >= 0. An older packet is paired with the oldest link state kept.

    Its private plant context (``make_private_plant``) is set before each read:
    ``momentum_terms`` sets the positions of each mass-matrix evaluation and q, qdot before the
    bias and gravity terms (and leaves them at q); ``wrench`` sets q and reads only position
    kinematics; the update reads the wrench right after ``momentum_terms``, at the q it set.
    Order-independent.
    """

    def __init__(self, k_O: float | ArrayLike, *, model: str, ee_body: str = "hand",
                 X_BodyEE: RigidTransform | None = None, period: float = 1e-3,
                 max_sample_delay: float = 0.0) -> None:
        super().__init__()
        self._plant, self._ctx = make_private_plant(model)
        n = self._plant.num_velocities()
        self.n = n
        k = np.atleast_1d(np.asarray(k_O, float)).ravel()
        k = np.full(n, k[0]) if k.size == 1 else k
        if k.size != n:
            raise ValueError(f"k_O has {k.size} entries; expected 1 or {n}")
        for v in k:
            require_positive("k_O", v)
        self.k_O = k
        self._h = require_positive("period", period)
        self._frame = self._plant.GetBodyByName(ee_body).body_frame()
        self._X_BE = RigidTransform() if X_BodyEE is None else RigidTransform(X_BodyEE)
        self._history = SampleHistory(2 * n, max_sample_delay, self._h)   # the link states, newest first
        self.buffer_samples = self._history.samples
        self._x = self.DeclareVectorInputPort("link_state", 2 * n)
        self._tau = self.DeclareVectorInputPort("joint_torque", n)
        self._ts = self.DeclareVectorInputPort("joint_torque_sample_time", 1)
        self._k_last = 4 * n + 8
        self._link = slice(4 * n + 9, 4 * n + 9 + self._history.size)    # [stored, link-state buffer]
        self._state = self.DeclareDiscreteState(self._link.stop)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        lo = 4 * n + 1
        for name, a, b in (("tau_ext_estimate", 0, n), ("contact_wrench_EE", lo, lo + 6),
                           ("condition_number", lo + 6, lo + 7)):
            self.DeclareVectorOutputPort(name, b - a, lambda c, o, a=a, b=b: o.SetFromVector(
                c.get_discrete_state(self._state).get_value()[a:b]), prerequisites_of_calc={self.xd_ticket()})

    def momentum_terms(self, q: np.ndarray, v: np.ndarray, tau_J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(p, beta) = (M(q) qdot, tau_J + C^T qdot - g) of (i)."""
        plant, ctx = self._plant, self._ctx
        plant.SetPositions(ctx, q + MDOT_STEP * v)
        M_plus = plant.CalcMassMatrix(ctx)
        plant.SetPositions(ctx, q - MDOT_STEP * v)
        M_minus = plant.CalcMassMatrix(ctx)
        plant.SetPositions(ctx, q)
        plant.SetVelocities(ctx, v)
        M = plant.CalcMassMatrix(ctx)
        Mdot_v = (M_plus - M_minus) @ v / (2.0 * MDOT_STEP)
        CT_v = Mdot_v - plant.CalcBiasTerm(ctx)
        return M @ v, tau_J + CT_v + plant.CalcGravityGeneralizedForces(ctx)

    def wrench(self, q: ArrayLike, tau_ext: np.ndarray) -> tuple[np.ndarray, float]:
        """(wrench_EE (6), condition number) of the map in the module docstring at q (set here:
        the pose and the Jacobian depend on the positions only)."""
        self._plant.SetPositions(self._ctx, q)
        return self._wrench_here(tau_ext)

    def _wrench_here(self, tau_ext: np.ndarray) -> tuple[np.ndarray, float]:
        """``wrench`` at the positions already set in the private context."""
        plant, ctx = self._plant, self._ctx
        X_WE = self._frame.CalcPoseInWorld(ctx).multiply(self._X_BE)
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._frame, self._X_BE.translation(),
                                              plant.world_frame(), plant.world_frame())
        R = X_WE.rotation().matrix()
        A = np.concatenate((J[3:].T @ R, J[:3].T @ R[:, 1:3]), axis=1)
        x = small_linalg.lstsq(A, np.asarray(tau_ext, float))
        return np.array([x[0], x[1], x[2], 0.0, x[3], x[4]]), small_linalg.cond(A)

    def residual_noise_gain(self) -> np.ndarray:
        """Variance gain (per joint) from white noise on the measured tau_J to the residual r.
        The noise n enters beta only, and r = K_O (p - p_0 - I) makes the trapezoidal update
        the Tustin image of r' = K_O (tau_ext - r - n):

            r_{k+1} (1 + c) = r_k (1 - c) - c (n_k + n_{k+1}),   c = K_O h / 2,

        whose impulse response a, a (1 + b), a (1 + b) b, ... (a = c / (1 + c), b = (1 - c) /
        (1 + c)) has the squared sum 2 a^2 / (1 - b) = c / (1 + c)."""
        c = 0.5 * self.k_O * self._h
        return c / (1.0 + c)

    def wrench_noise_std(self, q: ArrayLike, tau_noise_std: float | ArrayLike) -> np.ndarray:
        """Standard deviation (6, [F; M] in {EE}) of the ``contact_wrench_EE`` output at the
        posture q for white joint-torque noise of std ``tau_noise_std`` [Nm] (scalar or per
        joint) at the sampling period: the residual's noise (``residual_noise_gain``) through
        the least-squares map of the module docstring, cov = A^+ diag(G sigma^2) A^+^T (M_x = 0:
        none). The noise is confined below K_O (the residual is a lag of corner K_O), so a
        filter with a corner above K_O / (2 pi) removes little of it; as a white-noise model
        (``BallObserver3DParams.wrench_noise``) this std understates what reaches such a
        filter's output by up to 1 / sqrt(its variance gain)."""
        sig = np.broadcast_to(np.asarray(tau_noise_std, float), (self.n,))
        if not np.all(np.isfinite(sig)) or np.any(sig < 0):
            raise ValueError(f"tau_noise_std = {tau_noise_std!r} must be finite and >= 0 (scalar or {self.n} values)")
        plant, ctx = self._plant, self._ctx
        plant.SetPositions(ctx, np.asarray(q, float))
        X_WE = self._frame.CalcPoseInWorld(ctx).multiply(self._X_BE)
        J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, self._frame, self._X_BE.translation(),
                                              plant.world_frame(), plant.world_frame())
        R = X_WE.rotation().matrix()
        P = np.linalg.pinv(np.hstack([J[3:].T @ R, J[:3].T @ R[:, 1:3]]))
        std = np.sqrt(np.clip(np.diag(P @ np.diag(self.residual_noise_gain() * sig ** 2) @ P.T), 0.0, None))
        return np.array([std[0], std[1], std[2], 0.0, std[3], std[4]])

    def _update(self, context, discrete_state):
        n, h, K = self.n, self._h, self.k_O
        s = context.get_discrete_state(self._state).get_value()
        xl = np.asarray(self._x.Eval(context), float)
        k = sample_index(context.get_time(), h)
        k_s = sample_index(float(self._ts.Eval(context)[0]), h) if self._ts.HasValue(context) else k
        link = self._history.push(s[self._link], xl)   # the link states of the last ticks, newest first
        I, f, p0, started = s[n:2 * n], s[2 * n:3 * n], s[3 * n:4 * n], s[4 * n] > 0.5
        gap = k_s - int(s[self._k_last])
        out = s.copy()
        out[self._link] = link
        if started and gap <= 0:              # a held packet: nothing new to integrate
            discrete_state.get_mutable_vector(self._state).SetFromVector(out)
            return
        xs = self._history.at_age(link, k - k_s)   # the link state at the packet's sample time
        assert xs is not None                  # this tick's state was pushed above
        q, v = xs[:n], xs[n:]
        p, beta = self.momentum_terms(q, v, self._tau.Eval(context))
        if not started:           # the first sample defines p(0); r = 0 there
            r_new, I_new, p0 = np.zeros(n), np.zeros(n), p
        else:
            dt = gap * h
            r_new = K * (p - p0 - I - 0.5 * dt * (f + beta)) / (1.0 + 0.5 * dt * K)
            I_new = I + 0.5 * dt * (f + beta + r_new)
        w, cond = self._wrench_here(r_new)    # momentum_terms left the positions at q
        out[:self._k_last] = np.concatenate([r_new, I_new, beta + r_new, p0, [1.0], w, [cond]])
        out[self._k_last] = k_s
        discrete_state.get_mutable_vector(self._state).SetFromVector(out)
