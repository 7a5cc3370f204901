"""Desired link trajectories q_d(t) in C^4 with analytic derivatives up to order 4
(Assumption 3 of Keppler et al., T-RO 2018), and the Drake source system that outputs them.

A trajectory object provides ``derivatives(t) -> array (5, n)`` with rows
q_d, qdot_d, qddot_d, q_d^(3), q_d^(4) and the attribute ``n`` (number of joints).

    ConstantTrajectory(q)                       holds a pose (all derivatives zero).
    SinusoidTrajectory(q0, amplitude, omega)    q0 + a sin(w t + phase), C^infinity.
    PointToPointTrajectory(q_start, q_goal, t_start, duration)
                                                rest-to-rest ninth-order polynomial with zero
                                                velocity ... fourth derivative at both ends, so
                                                the whole trajectory (holds + move) is C^4.
    SumTrajectory(a, b)                         a + b (e.g. a move plus a small sinusoid).
    SmoothedSampledTrajectory(t0, dt, samples, sigma)
                                                samples q_j at t_j = t0 + j dt (e.g. inverse
                                                kinematics of a hand path) blended by a Gaussian
                                                of width sigma: C^infinity with exact derivatives.

``DesiredTrajectorySource(trajectory)`` outputs ``desired_trajectory`` (5n): the rows above
concatenated, [q_d, qdot_d, qddot_d, q_d3, q_d4].
"""
from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common.validation import require_positive

N_DERIVATIVES = 4


def _vector(name, value, n=None) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} = {value!r} must be finite")
    if n is not None and v.size != n:
        raise ValueError(f"{name} has {v.size} entries; expected {n}")
    return v


class Trajectory(Protocol):
    """What the controllers and ``DesiredTrajectorySource`` read: ``n`` joints and
    ``derivatives(t)``, the (5, n) array [q_d, ..., q_d^(4)] at time t."""

    n: int

    def derivatives(self, t: float) -> np.ndarray: ...


class ConstantTrajectory:
    """q_d(t) = q (a pose to hold)."""

    def __init__(self, q: ArrayLike) -> None:
        self.q = _vector("q", q)
        self.n = self.q.size

    def derivatives(self, t: float) -> np.ndarray:
        out = np.zeros((N_DERIVATIVES + 1, self.n))
        out[0] = self.q
        return out


class SinusoidTrajectory:
    """q_d(t) = q0 + amplitude * sin(omega t + phase) per joint (C^infinity)."""

    def __init__(self, q0: ArrayLike, amplitude: ArrayLike, omega: ArrayLike, phase: ArrayLike = 0.0) -> None:
        self.q0 = _vector("q0", q0)
        self.n = self.q0.size
        self.amplitude = _vector("amplitude", np.broadcast_to(amplitude, (self.n,)), self.n)
        self.omega = _vector("omega", np.broadcast_to(omega, (self.n,)), self.n)
        self.phase = _vector("phase", np.broadcast_to(phase, (self.n,)), self.n)

    def derivatives(self, t: float) -> np.ndarray:
        s = self.omega * t + self.phase
        a, w = self.amplitude, self.omega
        sn, cs = np.sin(s), np.cos(s)
        return np.stack([self.q0 + a * sn, a * w * cs, -a * w**2 * sn, -a * w**3 * cs, a * w**4 * sn])


# Ninth-order rest-to-rest profile: s(0) = 0, s(1) = 1, derivatives 1..4 zero at both ends.
# s(x) = x^5 (126 - 420 x + 540 x^2 - 315 x^3 + 70 x^4).
_P9 = np.array([0, 0, 0, 0, 0, 126, -420, 540, -315, 70], dtype=float)
_P9.flags.writeable = False


def _poly_derivs(coeffs, x, order):
    """[p(x), p'(x), ..., p^(order)(x)] for p = sum_k coeffs[k] x^k, by Horner's scheme in scalar
    math (the operations of ``np.polyval``, without its per-call array overhead)."""
    out = []
    c = [float(v) for v in coeffs]
    x = float(x)
    for _ in range(order + 1):
        y = 0.0
        for pv in reversed(c):
            y = y * x + pv
        out.append(y)
        c = [c[k] * k for k in range(1, len(c))]
    return out


class PointToPointTrajectory:
    """Rest-to-rest move from ``q_start`` (held before ``t_start``) to ``q_goal`` (held after
    ``t_start + duration``) with the ninth-order profile s(x), x = (t - t_start)/duration:
    C^4 everywhere, peak velocity 315/128 (q_goal - q_start)/duration at mid-move."""

    def __init__(self, q_start: ArrayLike, q_goal: ArrayLike, t_start: float, duration: float) -> None:
        self.q_start = _vector("q_start", q_start)
        self.n = self.q_start.size
        self.q_goal = _vector("q_goal", q_goal, self.n)
        self.t_start = float(t_start)
        self.duration = require_positive("duration", duration)

    def derivatives(self, t: float) -> np.ndarray:
        x = np.clip((t - self.t_start) / self.duration, 0.0, 1.0)
        inside = 0.0 < (t - self.t_start) / self.duration < 1.0
        d = _poly_derivs(_P9, x, N_DERIVATIVES if inside else 0)   # at rest: position only
        delta = self.q_goal - self.q_start
        out = np.zeros((N_DERIVATIVES + 1, self.n))
        out[0] = self.q_start + d[0] * delta
        if inside:
            for k in range(1, N_DERIVATIVES + 1):
                out[k] = d[k] * delta / self.duration**k
        return out


class SumTrajectory:
    """The sum of two trajectories with the same number of joints."""

    def __init__(self, a: Trajectory, b: Trajectory) -> None:
        if a.n != b.n:
            raise ValueError(f"trajectories have {a.n} and {b.n} joints")
        self.a, self.b, self.n = a, b, a.n

    def derivatives(self, t: float) -> np.ndarray:
        return self.a.derivatives(t) + self.b.derivatives(t)


class SmoothedSampledTrajectory:
    """q_d(t) = sum_j q_j G(t - t_j) dt with G the Gaussian of standard deviation ``sigma``,
    t_j = t0 + j dt; the samples are held constant beyond both ends.

    The sum is an exact C^infinity function, so its derivatives (sum_j q_j G^(k)(t - t_j) dt,
    with G^(k) = He_k-type Hermite polynomials times G) are exact and Assumption 3 holds even
    when the samples come from a trajectory that is only C^2 (the dribbling hand (22): its
    jerk jumps). The blend is a zero-phase low-pass filter: amplitude factor
    exp(-(omega sigma)^2 / 2) at angular frequency omega (0.84 at 30 rad/s for sigma = 20 ms),
    and for sigma >= 3 dt the sum reproduces constants and straight lines to round-off (the
    sampling error of the Gaussian is of order exp(-2 pi^2 sigma^2 / dt^2)). The kernel is cut
    at +-10 sigma (relative weight 2e-22: a cut at 6 sigma left fourth derivatives of order
    q 1e-5 / sigma^4 on a constant offset q).
    """

    CUT = 10.0

    def __init__(self, t0: float, dt: float, samples: ArrayLike, sigma: float) -> None:
        self.t0 = float(t0)
        self.dt = require_positive("dt", dt)
        q = np.asarray(samples, dtype=float)
        if q.ndim != 2 or q.shape[0] < 2 or not np.all(np.isfinite(q)):
            raise ValueError(f"samples must be a finite (N >= 2, n) array; got shape {q.shape}")
        self.sigma = require_positive("sigma", sigma)
        if sigma < 3.0 * dt:
            raise ValueError(f"sigma = {sigma!r} s must be >= 3 dt = {3 * dt:g} s (else the blend is not smooth)")
        self.n = q.shape[1]
        self.m = int(np.ceil(self.CUT * sigma / dt))
        # hold the end values over the kernel's reach
        self._q = np.concatenate([np.repeat(q[:1], self.m + 1, 0), q, np.repeat(q[-1:], self.m + 1, 0)])
        self._offset = self.m + 1
        self.t_end = self.t0 + (q.shape[0] - 1) * dt
        # constants of ``derivatives``: t_j = t0 + j dt of every padded sample (read by slices),
        # the Gaussian's factor and sigma^k (the same expressions as evaluated per call before)
        self._t_j = self.t0 + np.arange(-self._offset, self._q.shape[0] - self._offset) * self.dt
        self._norm = self.dt / (self.sigma * np.sqrt(2.0 * np.pi))
        self._scale = (self.sigma ** np.arange(N_DERIVATIVES + 1))[:, None]
        for a in (self._q, self._t_j, self._scale):
            a.flags.writeable = False

    def derivatives(self, t: float) -> np.ndarray:
        t = float(t)
        c = int(np.floor((t - self.t0) / self.dt))
        lo, hi = c - self.m + self._offset, c + self.m + 2 + self._offset    # samples j = c - m ... c + m + 1
        t_j: np.ndarray
        q: np.ndarray
        if lo >= 0 and hi <= self._q.shape[0]:
            t_j, q = self._t_j[lo:hi], self._q[lo:hi]
        else:   # indices beyond the padding repeat the end values: the hold extends indefinitely
            j = np.arange(c - self.m, c + self.m + 2)
            t_j, q = self.t0 + j * self.dt, self._q[np.clip(j + self._offset, 0, self._q.shape[0] - 1)]
        s = (t - t_j) / self.sigma      # (t - t_j) / sigma
        s2 = s * s
        g = np.exp(-0.5 * s2) * self._norm
        w = np.empty((N_DERIVATIVES + 1, s.size))
        w[0] = g
        np.multiply(-s, g, out=w[1])
        np.multiply(s2 - 1.0, g, out=w[2])
        # s ** 3 and s ** 4 (numpy calls pow per element: most of the remaining cost) stay: a
        # Horner form changes the third and fourth derivatives by round-off (5e-14 relative),
        # and the error-controlled integrator turns any round-off change into other step sizes
        # (1e-5 rad after 3 s of dribbling); the values here are bitwise those of the sum above
        np.multiply(3.0 * s - s ** 3, g, out=w[3])
        np.multiply(s ** 4 - 6.0 * s * s + 3.0, g, out=w[4])
        w /= self._scale
        return w @ q


def check_trajectory(trajectory: Trajectory, n: int | None = None) -> Trajectory:
    """``ValueError`` unless ``trajectory`` provides ``derivatives(t)`` of shape (5, n)."""
    if not hasattr(trajectory, "derivatives") or not hasattr(trajectory, "n"):
        raise ValueError(f"trajectory {trajectory!r} must provide .n and .derivatives(t) up to order 4")
    d = np.asarray(trajectory.derivatives(0.0), dtype=float)
    if d.shape != (N_DERIVATIVES + 1, trajectory.n):
        raise ValueError(f"trajectory.derivatives(t) must return shape (5, n) = (5, {trajectory.n}) "
                         f"[q_d, qdot_d, qddot_d, q_d3, q_d4]; got {d.shape}")
    if n is not None and trajectory.n != n:
        raise ValueError(f"trajectory has {trajectory.n} joints; expected {n}")
    return trajectory


class DesiredTrajectorySource(LeafSystem):
    """Output port ``desired_trajectory`` (5n): [q_d, qdot_d, qddot_d, q_d3, q_d4] at time t.

    .. pydrake_system::

        name: DesiredTrajectorySource
        output_ports:
        - desired_trajectory
    """

    def __init__(self, trajectory: Trajectory) -> None:
        super().__init__()
        self.trajectory = check_trajectory(trajectory)
        n = trajectory.n
        self.DeclareVectorOutputPort("desired_trajectory", (N_DERIVATIVES + 1) * n, self._calc,
                                     prerequisites_of_calc={self.time_ticket()})

    def _calc(self, context, output):
        output.SetFromVector(np.asarray(self.trajectory.derivatives(context.get_time())).ravel())
