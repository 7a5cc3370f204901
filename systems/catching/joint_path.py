"""Joint-space motions of the catcher as piecewise segments, and the closed-form segment used
when P2 and P4 of Schill and Buss (T-RO 2018) must be re-planned in flight.

The phase programs (43) (``systems.catching.phases``, DirectCollocation) take around a second,
longer than the flight after a re-estimate leaves. In flight the project therefore re-plans the
rest of P2 and the P4 as *corrections* of the active (feasible) motion: the active segment plus
a quintic per joint that moves its boundary state by the change the new P3 asks for, matching
position, velocity and acceleration at both ends of the correction (``corrected_segment``).
The result is checked against the same limits as (43): torque |tau_i| <= tau_max_i through the
inverse dynamics (35), speed |qdot_i| <= qdot_max, power tau_i qdot_i <= P_max and, for P4, the
pressing constraint hddot <= -gamma_min of the ball resting at q3(t_f). A segment that violates
a limit is refused, never clipped.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.phases import relative_normal_acceleration
from systems.catching.robot import CatchingRobot
from systems.catching.settings import CatchSettings
from systems.common.validation import check_fields, real_array, require_choice, require_positive


def quintic_coefficients(x0, v0, a0, x1, v1, a1, T: float) -> np.ndarray:
    """Coefficients c (6 x n) of x(s) = sum_k c_k s^k, s in [0, T], with x, xdot, xddot equal to
    (x0, v0, a0) at s = 0 and (x1, v1, a1) at s = T (per component)."""
    T = require_positive("T", T)
    x0, v0, a0, x1, v1, a1 = (np.asarray(a, float) for a in (x0, v0, a0, x1, v1, a1))
    d = x1 - (x0 + v0 * T + 0.5 * a0 * T * T)
    dv = v1 - (v0 + a0 * T)
    da = a1 - a0
    c3 = (10 * d - 4 * dv * T + 0.5 * da * T * T) / T ** 3
    c4 = (-15 * d + 7 * dv * T - da * T * T) / T ** 4
    c5 = (6 * d - 3 * dv * T + 0.5 * da * T * T) / T ** 5
    return np.stack([x0, v0, 0.5 * a0, c3, c4, c5])


def quintic_eval(c: np.ndarray, s):
    """(x, xdot, xddot) of the quintic ``c`` (6 x n) at s: arrays (n,) for a scalar s, (n, m)
    for m sample points."""
    s = np.asarray(s, float)
    scalar = s.ndim == 0
    s = np.atleast_1d(s)
    k = np.arange(6)[:, None]
    P = s[None, :] ** k                                       # s^k
    D1 = k * np.vstack([np.zeros_like(s), P[:-1]])            # k s^(k-1)
    D2 = k * (k - 1) * np.vstack([np.zeros((2, s.size)), P[:-2]])  # k (k-1) s^(k-2)
    x, v, a = c.T @ P, c.T @ D1, c.T @ D2
    return (x[:, 0], v[:, 0], a[:, 0]) if scalar else (x, v, a)


#: What ``Segment.data`` holds per kind: "quintic" a 6 x 2 coefficient array, "corrected" (base
#: with ``.state``, time shift, 6 x 2 quintic), "trajectory" a ``PiecewisePolynomial`` of q.
SEGMENT_KINDS = ("quintic", "corrected", "trajectory")


@dataclass(frozen=True)
class Segment:
    """One piece of a joint motion on [t0, t1] (catching time), evaluated by ``state(t)`` ->
    (q, qdot, qddot), each (2,)."""

    t0: float
    t1: float
    kind: str
    data: object

    def __post_init__(self):
        check_fields(self)
        require_choice("Segment.kind", self.kind, SEGMENT_KINDS)
        if not self.t1 >= self.t0:
            raise ValueError(f"Segment.t1 = {self.t1!r} must be >= Segment.t0 = {self.t0!r}")
        d = self.data
        if self.kind == "quintic":
            c = real_array("Segment.data", d)
            if c.ndim != 2 or c.shape[0] != 6 or not np.all(np.isfinite(c)):
                raise ValueError(f"Segment.data = {d!r} must be a finite 6 x n quintic coefficient array")
        elif self.kind == "corrected":
            if not (isinstance(d, tuple) and len(d) == 3 and hasattr(d[0], "state")):
                raise ValueError(f"Segment.data = {d!r} must be (base with .state, time shift, 6 x n quintic)")
        elif not (hasattr(d, "start_time") and hasattr(d, "end_time")):
            raise ValueError(f"Segment.data = {d!r} must be a PiecewisePolynomial of q")

    def __deepcopy__(self, memo):
        return self   # immutable (its arrays are never written): copies of a state may share it

    def state(self, t: float):
        if self.kind == "quintic":
            return quintic_eval(self.data, t - self.t0)
        if self.kind == "corrected":  # (base with .state, time shift, quintic c): base(t - shift) + c(t - t0)
            base, shift, c = self.data
            q, qd, qdd = base.state(t - shift)
            dq, dqd, dqdd = quintic_eval(c, t - self.t0)
            return q + dq, qd + dqd, qdd + dqdd
        if self.kind == "trajectory":   # a PiecewisePolynomial of q (times relative to t0)
            s = float(np.clip(t - self.t0, self.data.start_time(), self.data.end_time()))
            return (self.data.value(s).ravel(), self.data.EvalDerivative(s, 1).ravel(),
                    self.data.EvalDerivative(s, 2).ravel())
        raise ValueError(f"unknown segment kind {self.kind!r}")


@dataclass(frozen=True)
class JointPath:
    """Consecutive segments; before the first its start state is held, after the last its end
    position with zero velocity."""

    segments: tuple[Segment, ...]

    def __deepcopy__(self, memo):
        return self   # immutable, like its segments

    def __post_init__(self):
        check_fields(self)
        segs = self.segments
        if not segs:
            raise ValueError("JointPath.segments = () must hold at least one segment")
        for a, b in zip(segs[:-1], segs[1:]):
            if abs(a.t1 - b.t0) > 1e-9:
                raise ValueError(f"JointPath.segments must be consecutive: one ends at {a.t1}, the next starts at {b.t0}")

    @property
    def t_end(self) -> float:
        return self.segments[-1].t1

    def state(self, t: float):
        """(q, qdot, qddot) at catching time ``t``."""
        segs = self.segments
        if t < segs[0].t0:
            q, _, _ = segs[0].state(segs[0].t0)
            return q, np.zeros(2), np.zeros(2)
        for seg in segs:
            if t <= seg.t1:
                return seg.state(t)
        q, _, _ = segs[-1].state(segs[-1].t1)
        return q, np.zeros(2), np.zeros(2)

    def until(self, t: float) -> tuple:
        """The segments up to ``t``, the last one cut at ``t``."""
        out = []
        for seg in self.segments:
            if seg.t0 >= t:
                break
            out.append(Segment(seg.t0, min(seg.t1, t), seg.kind, seg.data))
        return tuple(out)


def trajectory_segment(traj: PiecewisePolynomial, t0: float) -> Segment:
    """A segment following the q-trajectory ``traj`` (its own time from 0) from catching time t0."""
    return Segment(float(t0), float(t0 + traj.end_time() - traj.start_time()), "trajectory", traj)


def check_motion(robot: CatchingRobot, settings: CatchSettings, q, qd, qdd, *, gamma_min=None,
                 q3: float = 0.0) -> list:
    """The limits of (43) violated by the sampled motion (names with the excess); [] if none."""
    tau = robot.inverse_dynamics(q, qd, qdd)
    tmax = np.asarray(settings.tau_max, float)[:, None]
    excess = {"torque": float(np.max(np.abs(tau) - tmax)),
              "speed": float(np.max(np.abs(qd) - settings.qdot_max)),
              "power": float(np.max(tau * qd - settings.P_max))}
    if gamma_min is not None:
        hdd = relative_normal_acceleration(robot, q, qd, qdd, q3=q3, r=settings.r, g=settings.g)
        excess["normal acceleration"] = float(np.max(hdd + gamma_min))
    return [f"{k}: max {v:.3g}" for k, v in excess.items() if v > 1e-6]


def corrected_segment(robot: CatchingRobot, settings: CatchSettings, base, t0: float, t1: float, *,
                      start_offset=None, end_offset=None, shift: float = 0.0, gamma_min=None, q3: float = 0.0,
                      samples: int = 41):
    """``base`` (anything with ``state(t)``) shifted by ``shift`` in time, plus the quintic that
    takes the offset (dq, dqdot, dqddot) from ``start_offset`` at t0 to ``end_offset`` at t1 (zeros
    when None): a re-planned segment that stays close to a feasible one when its boundary states
    change a little. Returns ``(Segment, violated)`` like ``quintic_segment``."""
    if not t1 > t0:
        return None, [f"no time left: t0 = {t0:.4f} s >= t1 = {t1:.4f} s"]
    zero = (np.zeros(2), np.zeros(2), np.zeros(2))
    c = quintic_coefficients(*(start_offset or zero), *(end_offset or zero), t1 - t0)
    seg = Segment(float(t0), float(t1), "corrected", (base, float(shift), c))
    ts = np.linspace(t0, t1, int(samples))
    q, qd, qdd = (np.stack(a, axis=1) for a in zip(*(seg.state(t) for t in ts)))
    return seg, check_motion(robot, settings, q, qd, qdd, gamma_min=gamma_min, q3=q3)
