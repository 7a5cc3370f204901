"""A link-side trajectory that follows a moving task target: a nominal plan (e.g. the IK of the
dribbling hand path, ``systems.elastic.hand_path``) plus a joint correction that moves a body
point and a body-fixed direction towards an online target (the horizontal following (85) and
the tilts (86)-(87) of Haddadin et al., T-RO 2018, for the elastic arm).

Correction. At each sample t_k, with q_n the nominal configuration and [p(q); n(q)] the task of
``HandPathIK`` (point and direction, 6 rows, Jacobian J (6 x n)), the target change
Delta = S ([p*; n*] - [p(q_n); n(q_n)]) (S masks the task rows to correct: by default the
horizontal point coordinates and the direction) is mapped to joints by the least-squares
solution dq* = J(q_n)^+ Delta (first order: the correction is small against the arm).

Smoothness (Assumption 3 of Keppler et al., T-RO 2018): dq* is a sampled signal; ESP/ESP+ need
q_d with four derivatives. dq* therefore passes a critically damped fourth-order low-pass per
joint, omega^4 / (s + omega)^4, whose state holds dq, dq', dq'', dq''' and whose equation gives
dq'''' = omega^4 (dq* - dq) - 4 omega^3 dq''' - 6 omega^2 dq'' - 4 omega dq', so the corrected
trajectory q_d = q_nominal + dq has continuous derivatives up to order three and a bounded
fourth derivative (steps of omega^4 times the sample-to-sample change of dq*). The filter is
discretised exactly (zero-order hold, matrix exponential). Its lag, about 4 / omega (0.2 s at
omega = 20 rad/s), suits the slow horizontal following; the vertical dribbling motion is in the
nominal plan and not delayed.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common import small_linalg
from systems.common.validation import require_positive
from systems.elastic.hand_path import HandPathIK
from systems.elastic.trajectory import N_DERIVATIVES

#: Default task rows corrected: point x, y (not z) and the three direction components.
HORIZONTAL_AND_DIRECTION = (True, True, False, True, True, True)


def expm(M: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a 20-term Taylor series (small matrices)."""
    M = np.asarray(M, float)
    nrm = np.linalg.norm(M, 1)
    s = max(0, int(np.ceil(np.log2(nrm))) + 1) if nrm > 0 else 0
    X = M / 2.0 ** s
    E = np.eye(M.shape[0])
    term = np.eye(M.shape[0])
    for k in range(1, 21):
        term = term @ X / k
        E = E + term
    for _ in range(s):
        E = E @ E
    return E


def filter_discretisation(omega: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Ad, Bd, c4) of omega^4 / (s + omega)^4 in the state [y, y', y'', y'''] with zero-order
    hold over h; c4 is the row giving y'''' = c4 . [y, y', y'', y''', u]."""
    w = require_positive("omega", omega)
    A = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [-w ** 4, -4 * w ** 3, -6 * w ** 2, -4 * w]], float)
    B = np.array([0, 0, 0, w ** 4], float)
    aug = np.zeros((5, 5))
    aug[:4, :4], aug[:4, 4] = A, B
    E = expm(aug * require_positive("h", h))
    return E[:4, :4], E[:4, 4], np.concatenate([A[3], [w ** 4]])


class TaskCorrectedTrajectory(LeafSystem):
    """q_d = nominal + filtered IK correction towards a task target (module docstring).

    .. pydrake_system::

        name: TaskCorrectedTrajectory
        input_ports:
        - nominal_trajectory
        - task_target
        output_ports:
        - desired_trajectory

    Inputs: ``nominal_trajectory`` (5n) [q, ..., q^(4)] (e.g. ``DesiredTrajectorySource``);
    ``task_target`` (6) [p* (3); n* (3)] in {W} (unconnected: no correction).
    Output: ``desired_trajectory`` (5n), the nominal input plus the filter state and its fourth
    derivative (direct feedthrough of the nominal only; the correction is discrete state).

    Args:
        model, body, point_B, normal_B: the task, as in ``HandPathIK``.
        omega: corner of the fourth-order filter [rad/s] (20).
        mask: which of the 6 task rows to correct (default horizontal point and direction).
        max_correction: bound on |dq*| per joint [rad] (0.5), a guard against a target far
            outside the linearisation.
        period: sample period [s] (1 ms).

    The update evaluates the task in ``HandPathIK``'s scratch plant context, whose positions it
    sets before every read (order-independent).
    """

    def __init__(self, model: str, body: str, point_B: ArrayLike, normal_B: ArrayLike, *, omega: float = 20.0,
                 mask: ArrayLike = HORIZONTAL_AND_DIRECTION, max_correction: float = 0.5, period: float = 1e-3) -> None:
        super().__init__()
        self.ik = HandPathIK(model, body, point_B, normal_B)
        n = self.ik.n
        self.n = n
        self.mask = np.asarray(mask, bool)
        if self.mask.shape != (6,):
            raise ValueError(f"mask = {mask!r} must be 6 booleans (point x, y, z, direction x, y, z)")
        self.max_correction = require_positive("max_correction", max_correction)
        self._Ad, self._Bd, self._c4 = filter_discretisation(omega, period)
        self._nominal = self.DeclareVectorInputPort("nominal_trajectory", (N_DERIVATIVES + 1) * n)
        self._target = self.DeclareVectorInputPort("task_target", 6)
        self._state = self.DeclareDiscreteState(5 * n)   # filter state (4n) and the held input dq* (n)
        self.DeclarePeriodicDiscreteUpdateEvent(require_positive("period", period), 0.0, self._update)
        self.DeclareVectorOutputPort("desired_trajectory", (N_DERIVATIVES + 1) * n, self._calc,
                                     prerequisites_of_calc={self._nominal.ticket(), self.xd_ticket()})

    def correction(self, q_nominal: ArrayLike, target: ArrayLike) -> np.ndarray:
        """dq* = J^+ S ([p*; n*] - [p; n](q_nominal)), clipped to +-max_correction."""
        p, nrm, J = self.ik.task(np.asarray(q_nominal, float))
        delta = (np.asarray(target, float) - np.concatenate([p, nrm])) * self.mask
        dq = small_linalg.lstsq(J * self.mask[:, None], delta)
        return np.minimum(np.maximum(dq, -self.max_correction), self.max_correction)   # clip, bitwise

    def _update(self, context, discrete_state):
        n = self.n
        s = context.get_discrete_state(self._state).get_value()
        X = s[:4 * n].reshape(4, n)
        if self._target.HasValue(context):
            u = self.correction(self._nominal.Eval(context)[:n], self._target.Eval(context))
        else:
            u = np.zeros(n)
        X = self._Ad @ X + np.outer(self._Bd, u)
        discrete_state.get_mutable_vector(self._state).SetFromVector(np.concatenate([X.ravel(), u]))

    def _calc(self, context, output):
        n = self.n
        s = context.get_discrete_state(self._state).get_value()
        X = s[:4 * n].reshape(4, n)
        d4 = self._c4[:4] @ X + self._c4[4] * s[4 * n:]
        out = self._nominal.Eval(context).reshape(N_DERIVATIVES + 1, n).copy()
        out[:4] += X
        out[4] += d4
        output.SetFromVector(out.ravel())
