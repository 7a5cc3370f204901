"""Disturbances and excitation patterns shared by diagrams and tests (one copy of each).

* ``WrenchPulse``: a wrench on a plant body over a time window (observer study, Figs. 22-23 of
  Haddadin et al., T-RO 2018; the impedance tests).
* ``ForcePulse``: a half-sine force on a body point (the impact experiments of the ESP paper,
  Keppler et al., T-RO 2018, Sec. VI).
* ``AccelerationPattern``: the most unstable relative acceleration p(nu) of Schill and Buss
  (T-RO 2018, Fig. 6) or a fast sine between time-dependent bounds (Example 1, Fig. 7).
* ``AccelerationProfile`` / ``RandomAcceleration``: the bounded random relative acceleration U2 of
  the catching Monte Carlo (Table III) in P3 and P4.

Spatial forces of the plant side are Drake's ``ExternallyAppliedSpatialForce`` (torque first in
``SpatialForce``); the 6-vector ports of this module name their order in their docstrings.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from systems.common.validation import check_fields, require_positive, require_range

#: Bounds of the relative acceleration gamma during the deceleration phase P4 [m/s^2]
#: (Example 1 of Schill and Buss).
P4_BAND = (4.0, 20.0)


class WrenchPulse(LeafSystem):
    """A wrench [f; m] given in the frame of ``body`` (about its origin), active on
    [t0, t1). The on/off flag is discrete state switched at the ``period`` grid (the pulse
    edges must lie on it), so every integration step sees a constant wrench.

    .. pydrake_system::

        name: WrenchPulse
        input_ports:
        - body_poses
        output_ports:
        - spatial_forces
        - wrench_B

    Input ``body_poses`` (abstract, the plant's). Outputs ``spatial_forces`` (abstract list of
    ExternallyAppliedSpatialForce, force in world) and ``wrench_B`` (6, the wrench in the body
    frame, i.e. the true contact wrench when ``body`` is the hand).
    """

    def __init__(self, plant: MultibodyPlant, body_name: str, wrench_B: ArrayLike, window: tuple[float, float], *,
                 period: float = 1e-3) -> None:
        super().__init__()
        self._body = plant.GetBodyByName(body_name)
        self._idx = int(self._body.index())
        self._w = np.asarray(wrench_B, float)
        self._t0, self._t1 = float(window[0]), float(window[1])
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self._half = 0.5 * period
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_forces)
        self.DeclareVectorOutputPort("wrench_B", 6, lambda c, o: o.SetFromVector(self._on(c) * self._w),
                                     prerequisites_of_calc={self.xd_ticket()})

    def _on(self, context):
        return float(context.get_discrete_state(0).get_value()[0])

    def _update(self, context, state):
        t = context.get_time()
        state.set_value(0, [1.0 if (self._t0 - self._half <= t < self._t1 - self._half) else 0.0])

    def _calc_forces(self, context, output):
        R = self._poses.Eval(context)[self._idx].rotation().matrix()
        w = self._on(context) * self._w
        F = ExternallyAppliedSpatialForce()
        F.body_index = self._body.index()
        F.p_BoBq_B = np.zeros(3)
        F.F_Bq_W = SpatialForce(R @ w[3:], R @ w[:3])
        output.set_value([F])


class ForcePulse(LeafSystem):
    """Half-sine force ``F(t) = F_peak sin(pi (t - t0) / tau)`` on a body point.

    .. pydrake_system::

        name: ForcePulse
        output_ports:
        - spatial_forces

    ``spatial_forces`` (abstract): a one-element list of ``ExternallyAppliedSpatialForce`` for a
    MultibodyPlant's applied spatial force input: force F(t) along ``direction_W`` (in world)
    at the point ``p_BoBq_B`` of the body ``body_index``, no moment.
    """

    def __init__(self, body_index: BodyIndex, p_BoBq_B: ArrayLike, direction_W: ArrayLike, peak: float, t0: float,
                 tau: float) -> None:
        super().__init__()
        self._body = body_index
        self._p = np.asarray(p_BoBq_B, float)
        self._d = np.asarray(direction_W, float) / np.linalg.norm(direction_W)
        self.peak, self.t0, self.tau = float(peak), float(t0), float(tau)
        # outside the pulse the output is this prebuilt zero force (the plant reads the port at
        # every integrator stage: building the force there cost about 8 us a call)
        self._quiet = [self._spatial_force(0.0)]
        # the output depends on time only (a time-only prerequisite keeps its cache entry valid
        # when only the state changes, e.g. after the controllers' discrete updates)
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc, prerequisites_of_calc={self.time_ticket()})

    def force(self, t: float) -> float:
        s = (t - self.t0) / self.tau
        return self.peak * math.sin(math.pi * s) if 0.0 <= s <= 1.0 else 0.0

    def _spatial_force(self, magnitude: float) -> ExternallyAppliedSpatialForce:
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body
        f.p_BoBq_B = self._p
        f.F_Bq_W = SpatialForce(np.zeros(3), magnitude * self._d)
        return f

    def _calc(self, context, output):
        F = self.force(context.get_time())
        output.set_value([self._spatial_force(F)] if F != 0.0 else self._quiet)


class AccelerationPattern(LeafSystem):
    """gamma(t): the most unstable pattern p(nu) or a fast sine between time-dependent bounds
    ``bounds(t) -> (gamma_min, gamma_max)``; input the relative state, output gamma.

    .. pydrake_system::

        name: AccelerationPattern
        input_ports:
        - relative_state
        output_ports:
        - gamma

    Input ``relative_state`` (2) = [h, nu] (``kind="unstable"`` reads nu, the sine ignores it:
    then ``gamma`` has no direct feedthrough, its only prerequisite being time); output
    ``gamma`` (1) [m/s^2].
    """

    def __init__(self, bounds: Callable[[float], tuple[float, float]], kind: str = "unstable", freq: float = 150.0) -> None:
        super().__init__()
        if kind not in ("unstable", "sine"):
            raise ValueError(f"kind = {kind!r} is not one of ('unstable', 'sine')")
        self.bounds, self.kind, self.freq = bounds, kind, float(freq)
        self._x = self.DeclareVectorInputPort("relative_state", 2)
        deps = {self.time_ticket()} | ({self._x.ticket()} if kind == "unstable" else set())
        self.DeclareVectorOutputPort("gamma", 1, self._calc, prerequisites_of_calc=deps)

    def _calc(self, context, output):
        lo, hi = self.bounds(context.get_time())
        if self.kind == "unstable":
            output.SetAtIndex(0, hi if self._x.Eval(context)[1] <= 0 else lo)
        else:
            output.SetAtIndex(0, lo + (hi - lo) * 0.5 * (1 + np.sin(2 * np.pi * self.freq * context.get_time())))


@dataclass(frozen=True)
class AccelerationProfile:
    """U2: gamma(t) = c_k + b_k s(t) with s(t) = mean_i sin(omega_i t + phi_i) in [-1, 1]:
    phase P3 (k = 0, t < t_f) with the set's centre and band, phase P4 (k = 1) in [4, 20] m/s^2.
    The primitives S1 (gamma) and S2 (S1) are closed form, which the event-driven route uses."""

    centre: float
    band: float
    t_f: float
    freqs: tuple[float, ...]
    phases: tuple[float, ...]

    def __post_init__(self):
        check_fields(self)
        require_range("AccelerationProfile.band", self.band, 0.0, None)
        require_range("AccelerationProfile.t_f", self.t_f, 0.0, None)
        if not self.freqs or len(self.phases) != len(self.freqs):
            raise ValueError(f"AccelerationProfile.freqs = {self.freqs!r} and AccelerationProfile.phases = "
                             f"{self.phases!r} must be non-empty and of one length")
        for i, f in enumerate(self.freqs):
            require_positive(f"AccelerationProfile.freqs[{i}]", f)

    def phase(self, t: float) -> int:
        return 0 if t < self.t_f else 1

    def centre_band(self, k: int) -> tuple[float, float]:
        if k == 0:
            return self.centre, self.band
        lo, hi = P4_BAND
        return 0.5 * (lo + hi), 0.5 * (hi - lo)

    def bounds(self, k: int) -> tuple[float, float]:
        c, b = self.centre_band(k)
        return c - b, c + b

    def signal(self, t: float) -> float:
        return sum(math.sin(2 * math.pi * f * t + ph) for f, ph in zip(self.freqs, self.phases)) / len(self.freqs)

    def value(self, t: float, k: int | None = None) -> float:
        c, b = self.centre_band(self.phase(t) if k is None else k)
        return c + b * self.signal(t)

    def primitives(self, t: float, k: int) -> tuple[float, float]:
        """(S1, S2) of phase k's formula at t: S1' = gamma, S2' = S1."""
        c, b = self.centre_band(k)
        s1 = s2 = 0.0
        for f, ph in zip(self.freqs, self.phases):
            w = 2 * math.pi * f
            s1 -= math.cos(w * t + ph) / w
            s2 -= math.sin(w * t + ph) / (w * w)
        n = len(self.freqs)
        return c * t + b * s1 / n, 0.5 * c * t * t + b * s2 / n


class RandomAcceleration(LeafSystem):
    """The ``AccelerationProfile`` as a Drake source of gamma(t) (output 0).

    .. pydrake_system::

        name: RandomAcceleration
        output_ports:
        - gamma

    ``gamma`` (1) [m/s^2], a function of time only.
    """

    def __init__(self, profile: AccelerationProfile):
        super().__init__()
        self.profile = profile
        self.DeclareVectorOutputPort("gamma", 1, lambda c, o: o.SetAtIndex(0, profile.value(c.get_time())),
                                     prerequisites_of_calc={self.time_ticket()})

