"""A camera that sees the thrown ball: sampled, delayed, noisy and sometimes blind.

Not in Schill and Buss (T-RO 2018), who plan offline from a calibrated throw; this is the sensor
of the online catching loop (``diagrams.catching.online``). The camera measures the ball's
centre in the plane of flight, (u, w) = (world x, world z), at ``rate`` Hz; each image is
delivered ``latency`` seconds after it was taken, with independent Gaussian noise of standard
deviation ``sigma`` per axis, and lost with probability ``dropout``.

Noise and dropouts are functions of (seed, image index) only (``numpy.random.default_rng([seed,
k])``), so the same seed gives the same numbers whatever else the diagram does, and nothing
random lives on the system object.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from systems.common.validation import check_fields, require_finite, require_int, require_positive, require_range

#: Layout of the ``measurement`` port.
MEASUREMENT_SIZE = 4  # [t_capture [s], u [m], w [m], valid (0/1)]


@dataclass(frozen=True)
class CameraParams:
    """Camera of the online catching loop.

    Attributes:
        rate: image rate [Hz], > 0 (200 Hz: a common high-speed vision rate).
        latency: delay from capture to delivery [s], >= 0 (10 ms: exposure, transfer, detection).
        sigma: noise standard deviation per axis [m], >= 0 (2 mm).
        dropout: probability that an image yields no measurement [1], in [0, 1).
    """

    rate: float = 200.0
    latency: float = 0.01
    sigma: float = 0.002
    dropout: float = 0.0

    def __post_init__(self):
        check_fields(self)
        require_positive("CameraParams.rate", self.rate)
        require_range("CameraParams.latency", self.latency, 0.0, None)
        require_range("CameraParams.sigma", self.sigma, 0.0, None)
        require_range("CameraParams.dropout", self.dropout, 0.0, 1.0, hi_open=True)

    @property
    def period(self) -> float:
        return 1.0 / self.rate


def camera_sample(params: CameraParams, seed: int, k: int, u: float, w: float) -> tuple[float, float, bool]:
    """Image ``k``'s measurement of a ball at (u, w): ``(u_meas, w_meas, valid)``."""
    rng = np.random.default_rng([int(seed), int(k)])
    noise = rng.normal(0.0, 1.0, 2) * params.sigma
    lost = rng.uniform() < params.dropout
    return float(u + noise[0]), float(w + noise[1]), not lost


class _SampledCamera(LeafSystem):
    """The sampling and delivery of a camera (``BallCamera``, ``StereoBallCamera``): image k is
    taken at simulation time k / rate, stamped t_k = k / rate + clock_offset and delivered at
    t_k + latency (a periodic event with that offset); the images in flight live in abstract
    state, the latest delivered one is the discrete state behind the ``measurement`` output
    (``size`` entries, the last one ``valid``; before the first delivery NaN with valid = 0).
    Both events read the state being updated, so a capture and a delivery at the same instant
    (latency a multiple of the period) compose. A subclass gives ``_image(k, t, position)``,
    the measurement tuple of image k of a ball at ``position`` (3, {W}) stamped t."""

    def __init__(self, rate: float, latency: float, size: int, *, seed: int, body_index: BodyIndex | None,
                 vector_input: tuple[str, int], clock_offset: float):
        super().__init__()
        self.seed = require_int("seed", seed, 0)
        self.clock_offset = require_finite("clock_offset", clock_offset)
        self._rate, self._latency = float(rate), float(latency)
        if body_index is None:
            self._idx = None
            self._in = self.DeclareVectorInputPort(*vector_input)
        else:
            self._idx = int(body_index)
            self._in = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._pending = self.DeclareAbstractState(AbstractValue.Make(()))
        self._out = self.DeclareDiscreteState(np.concatenate([np.full(size - 1, np.nan), [0.0]]))
        h = 1.0 / self._rate
        self.DeclarePeriodicUnrestrictedUpdateEvent(h, 0.0, self._capture)
        self.DeclarePeriodicUnrestrictedUpdateEvent(h, self._latency, self._deliver)
        self.DeclareStateOutputPort("measurement", self._out)

    def _image(self, k: int, t: float, position: np.ndarray) -> tuple[float, ...]:
        raise NotImplementedError

    def _position(self, context):
        if self._idx is None:
            return np.asarray(self._in.Eval(context))[:3]
        return self._in.Eval(context)[self._idx].translation()

    def _capture(self, context, state):
        t = context.get_time()
        k = int(round(t * self._rate))
        image = self._image(k, t + self.clock_offset, self._position(context))
        # read what is being written: a delivery at the same instant shares this ``state``
        slot = state.get_mutable_abstract_state(int(self._pending))
        slot.set_value(slot.get_value() + (image,))

    def _deliver(self, context, state):
        t = context.get_time() + self.clock_offset
        slot = state.get_mutable_abstract_state(int(self._pending))
        pending = slot.get_value()
        due = [m for m in pending if m[0] + self._latency <= t + 1e-9]
        if not due:
            return
        slot.set_value(tuple(m for m in pending if m[0] + self._latency > t + 1e-9))
        state.get_mutable_discrete_state(int(self._out)).SetFromVector(np.array(due[-1], float))


class BallCamera(_SampledCamera):
    """Sampled, delayed, noisy measurement of the ball's position in the (u, w) = (x, z) plane.

    .. pydrake_system::

        name: BallCamera
        input_ports:
        - body_poses
        output_ports:
        - measurement

    Input: with ``body_index`` (a plant diagram), ``body_poses``, the plant's body-pose output
    (abstract list of RigidTransform), of which the camera reads that body; without it,
    ``ball_position`` (3), the ball centre in {W}. Output ``measurement`` (4): [t_capture, u, w,
    valid] of the latest delivered image, held between deliveries; before the first delivery
    [nan, nan, nan, 0]. Image k is taken at simulation time k / rate (stamped t_k = k / rate +
    clock_offset) and delivered at t_k + latency (a periodic event with that offset); the images
    in flight live in abstract state. Both events read the state being updated, so a capture
    and a delivery at the same instant (latency a multiple of the period) compose.

    Args:
        params: ``CameraParams``.
        seed: noise and dropout seed, integer >= 0.
        body_index: index of the observed plant body (e.g. ``plant.GetBodyByName("ball").index()``);
            None gives the ``ball_position`` input instead.
        clock_offset: added to the simulation time in the stamp ``t_capture`` [s]. Drake's periodic
            events start at t = 0 (simulation time); a diagram whose own clock starts at t0 != 0
            (the catching diagrams: t = 0 at the start of P3) simulates from 0 and passes
            clock_offset = t0, so the camera stamps in that clock.
    """

    def __init__(self, params: CameraParams = CameraParams(), seed: int = 0, *, body_index: BodyIndex | None = None,
                 clock_offset: float = 0.0):
        if not isinstance(params, CameraParams):
            raise ValueError(f"params must be a CameraParams, got {type(params).__name__}")
        self.params = params
        super().__init__(params.rate, params.latency, MEASUREMENT_SIZE, seed=seed, body_index=body_index,
                         vector_input=("ball_position", 3), clock_offset=clock_offset)

    def _image(self, k: int, t: float, position: np.ndarray) -> tuple[float, ...]:
        u, w, valid = camera_sample(self.params, self.seed, k, position[0], position[2])
        return (t, u, w, float(valid))
