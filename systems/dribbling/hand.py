"""Hand reference trajectory of the elastic dribbling hand, eqs. (21)-(23) of Haddadin et al.
(T-RO 2018), with an optional fifth-order polynomial ramp-in from rest (used for Fig. 20).

The trajectory is the position ``z(t)`` of the anchor of the hand spring (world vertical, m).
With ``t* = (t - t0) mod T`` (21) it is a slow positive sine half-wave followed by a fast
negative one (22)::

    z = A sin(w1 t*) + z0                    for t* in [0, pT]
    z = -q A sin(w2 (t* - pT)) + z0          for t* in (pT, T)

    w1 = pi / (pT),   w2 = pi / ((1 - p) T),   q = w1 / w2 = (1 - p) / p.

The choice of q makes z continuous and continuously differentiable at t* = pT (and at t* = T);
the acceleration vanishes at both junctions, so z is even C^2 (only the jerk jumps).
``p = 4/5, t0 = 0`` gives (23).

Ramp-in (optional, ``ramp_duration > 0``): for ``t < ramp_duration`` the hand follows the
fifth-order polynomial that starts at rest at ``z_start`` (zero velocity and acceleration) and
reaches position, velocity and acceleration of (22) at ``t = ramp_duration``, so the complete
trajectory stays C^2. The paper uses such a ramp for ``t <= 0.5 s`` in Fig. 20 without giving
its start point; ``z_start`` defaults to ``z0``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common.validation import check_fields, require_finite, require_positive, require_range

HAND_STATE_SIZE = 3  # [z, zdot, zddot]


@dataclass(frozen=True)
class HandParams:
    """Parameters of the hand trajectory (22).

    Attributes:
        A: amplitude of the slow half-wave [m], > 0 (Fig. 11: 0.17 m).
        z0: offset [m] (Fig. 11: 0.6 m).
        T: period [s], > 0 (Fig. 11: 0.52 s).
        p: share of the period taken by the slow half-wave [1], in [0.5, 1) (paper: 4/5).
        t0: time shift (21) [s].
        ramp_duration: length of the fifth-order ramp-in from rest [s]; 0 disables it.
        z_start: hand height at rest at t = 0 when a ramp is used [m]; None means ``z0``.
    """

    A: float = 0.17
    z0: float = 0.6
    T: float = 0.52
    p: float = 0.8
    t0: float = 0.0
    ramp_duration: float = 0.0
    z_start: float | None = None

    def __post_init__(self):
        check_fields(self)
        self.validate()

    def validate(self) -> None:
        require_positive("HandParams.A", self.A)
        require_finite("HandParams.z0", self.z0)
        require_positive("HandParams.T", self.T)
        require_range("HandParams.p", self.p, 0.5, 1.0, hi_open=True)
        require_finite("HandParams.t0", self.t0)
        require_range("HandParams.ramp_duration", self.ramp_duration, 0.0, None)
        if self.z_start is not None:
            require_finite("HandParams.z_start", self.z_start)

    # Derived quantities of (22).
    @property
    def omega1(self) -> float:
        """Angular frequency of the slow half-wave, w1 = pi / (pT)."""
        return np.pi / (self.p * self.T)

    @property
    def omega2(self) -> float:
        """Angular frequency of the fast half-wave, w2 = pi / ((1 - p) T)."""
        return np.pi / ((1.0 - self.p) * self.T)

    @property
    def q(self) -> float:
        """Amplitude ratio q = w1 / w2 of the fast half-wave."""
        return self.omega1 / self.omega2

    def with_(self, **changes: Any) -> HandParams:
        """A copy with some fields replaced (validated)."""
        return replace(self, **changes)


def periodic_hand_state(params: HandParams, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity and acceleration of (22) at time(s) ``t`` (no ramp).

    Vectorised over ``t``; returns three arrays of ``t``'s shape.
    """
    t = np.asarray(t, dtype=float)
    A, z0, T, p = params.A, params.z0, params.T, params.p
    w1, w2, q = params.omega1, params.omega2, params.q
    ts = np.mod(t - params.t0, T)
    slow = ts <= p * T
    s1 = w1 * ts
    s2 = w2 * (ts - p * T)
    z = np.where(slow, A * np.sin(s1), -q * A * np.sin(s2)) + z0
    zd = np.where(slow, A * w1 * np.cos(s1), -q * A * w2 * np.cos(s2))
    zdd = np.where(slow, -A * w1**2 * np.sin(s1), q * A * w2**2 * np.sin(s2))
    return z, zd, zdd


def _quintic_coefficients(x0, xf, duration):
    """Coefficients c0..c5 of the quintic with boundary values x0 = (p, v, a) and xf at ``duration``."""
    p0, v0, a0 = x0
    pf, vf, af = xf
    d = duration
    c0, c1, c2 = p0, v0, 0.5 * a0
    # Remaining three from the end conditions (closed form of the 3x3 linear system).
    h = pf - (c0 + c1 * d + c2 * d**2)
    hv = vf - (c1 + 2 * c2 * d)
    ha = af - 2 * c2
    c3 = (10 * h - 4 * hv * d + 0.5 * ha * d**2) / d**3
    c4 = (-15 * h + 7 * hv * d - ha * d**2) / d**4
    c5 = (6 * h - 3 * hv * d + 0.5 * ha * d**2) / d**5
    return np.array([c0, c1, c2, c3, c4, c5])


def ramp_coefficients(params: HandParams) -> np.ndarray | None:
    """Coefficients c0..c5 (ascending powers of t) of the ramp-in quintic, or None without ramp."""
    if params.ramp_duration <= 0.0:
        return None
    z_start = params.z0 if params.z_start is None else params.z_start
    end = [float(v) for v in periodic_hand_state(params, params.ramp_duration)]
    return _quintic_coefficients((z_start, 0.0, 0.0), end, params.ramp_duration)


def hand_state(params: HandParams, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hand state ``[z, zdot, zddot]`` at time(s) ``t`` including the optional ramp-in.

    Returns three arrays of ``t``'s shape.
    """
    t = np.asarray(t, dtype=float)
    z, zd, zdd = periodic_hand_state(params, t)
    c = ramp_coefficients(params)
    if c is not None:
        tr = params.ramp_duration
        ramp = t < tr
        if np.any(ramp):
            tt = np.clip(t, 0.0, tr)
            powers = np.stack([tt**k for k in range(6)])
            zr = np.tensordot(c, powers, axes=1)
            zdr = np.tensordot(c[1:] * np.arange(1, 6), powers[:5], axes=1)
            zddr = np.tensordot(c[2:] * np.array([2.0, 6.0, 12.0, 20.0]), powers[:4], axes=1)
            z = np.where(ramp, zr, z)
            zd = np.where(ramp, zdr, zd)
            zdd = np.where(ramp, zddr, zdd)
    return z, zd, zdd


class HandReference:
    """``hand_state`` at one time in scalar arithmetic: ``HandReference(params)(t)`` returns the
    floats ``(z, zdot, zddot)`` of (22)-(23) with the ramp-in (Horner form of the quintic). The
    per-call route of the systems that read the hand reference at every integrator stage or
    1 kHz tick (``HandTrajectory``, ``DribblingController``): the vectorised ``hand_state``
    costs about 50 us per scalar call, this about 1 us."""

    def __init__(self, params: HandParams):
        self._c = None if (c := ramp_coefficients(params)) is None else tuple(float(v) for v in c)
        self._t_ramp = params.ramp_duration
        self._t0, self._T = params.t0, params.T
        self._consts = (params.A, params.z0, params.omega1, params.omega2, params.q * params.A,
                        params.p * params.T)

    def __call__(self, t: float) -> tuple:
        if self._c is not None and t < self._t_ramp:
            c0, c1, c2, c3, c4, c5 = self._c
            tt = t if t > 0.0 else 0.0
            return (c0 + tt * (c1 + tt * (c2 + tt * (c3 + tt * (c4 + tt * c5)))),
                    c1 + tt * (2 * c2 + tt * (3 * c3 + tt * (4 * c4 + tt * 5 * c5))),
                    2 * c2 + tt * (6 * c3 + tt * (12 * c4 + tt * 20 * c5)))
        A, z0, w1, w2, qA, pT = self._consts
        ts = (t - self._t0) % self._T
        if ts <= pT:
            sn = math.sin(w1 * ts)
            return A * sn + z0, A * w1 * math.cos(w1 * ts), -A * w1 * w1 * sn
        s = w2 * (ts - pT)
        sn = math.sin(s)
        return z0 - qA * sn, -qA * w2 * math.cos(s), qA * w2 * w2 * sn


class HandTrajectory(LeafSystem):
    """Source system of the hand reference (22)-(23) with optional ramp-in.

    .. pydrake_system::

        name: HandTrajectory
        output_ports:
        - hand_state

    Output port ``hand_state`` (size 3): ``[z, zdot, zddot]`` of the spring anchor, world
    vertical (+z up), in m, m/s, m/s^2. It depends on time only.
    """

    def __init__(self, params: HandParams = HandParams()):
        super().__init__()
        if not isinstance(params, HandParams):
            raise ValueError(f"params must be a HandParams, got {type(params).__name__}")
        self.params = params
        self._reference = HandReference(params)
        self.DeclareVectorOutputPort(
            "hand_state", HAND_STATE_SIZE, self._calc_hand_state,
            prerequisites_of_calc={self.time_ticket()})

    def _calc_hand_state(self, context, output):
        output.SetFromVector(np.array(self._reference(context.get_time())))
