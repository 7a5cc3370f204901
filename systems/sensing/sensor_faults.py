"""Faults of a sampled sensor: lost packets (last value held), extra latency, bias and noise.

Not in the dribbling paper (Haddadin et al., T-RO 2018), whose sensors are ideal apart from the
wrist sensor's 500 Hz lag (Sec. IV-D); this is the fault model of the fault campaign
(``diagrams.dribbling.faults``). ``SensorFault`` sits between a sensor and its reader (the
hand-force sensor and the sliding-mode observer of Fig. 18, the wrist sensor (77)-(78) and the
wrench estimator (79)-(83), the joint torques and the joint-torque wrench estimator) and passes
the measurement on as packets of period ``period`` (1 ms, the controllers' rate):

* packet k covers t in [t_k, t_{k+1}), t_k = k ``period``;
* latency L = m ``period`` (m >= 0 an integer): packet k carries the measurement sampled at
  t_k - L (m samples kept in the state), zero-order held over the packet; with L = 0 the packet
  carries the measurement itself (no sampling: a fault-free ``SensorFault`` is a pass-through);
* dropout p: packet k is lost with probability p, and the reader keeps the value of the last
  packet delivered (as it was at that packet's start, t_i for the last delivered i < k);
* bias b: a constant offset added to every delivered value;
* noise sigma: independent Gaussian noise of standard deviation sigma per channel, one draw per
  packet (held over it).

Every packet carries its sample time (output ``sample_time``, as the time stamp of a real
sensor's packet): t_k - L for a packet delivered at t_k (t itself with L = 0: the measurement
passes live), and for a lost packet the sample time of the held value. A reader that pairs the
packet with other signals (``JointTorqueWrenchEstimator``: the link state of the same instant;
``ContactWrenchEstimator``: the hand load's inputs of the same instant) reads it, keeping the
signals of the last ticks in a ``SampleHistory``; the faults are not stated to it otherwise.

The dropout and the noise of packet k are functions of (seed, k) only
(``numpy.random.default_rng([seed, k])``, like ``systems.catching.camera.camera_sample``): the same
seed gives the same faults whatever else the diagram does, and nothing random lives on the
system. Before the first packet of the run (t = 0, before the update) the measurement itself
passes, as it does before the m-th sample when the latency has no older sample yet (the sensor
"has read" the initial value).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import BasicVector, Context, DiagramBuilder, DiscreteValues, LeafSystem, OutputPort

from systems.common.validation import check_fields, require_int, require_positive, require_range, require_vector

#: The largest extra latency [s] a ``SensorFaultParams`` accepts (0.1 s: a fifth of a dribbling
#: cycle; beyond it no loop of this library is meant to close).
MAX_LATENCY = 0.1


@dataclass(frozen=True)
class SensorFaultParams:
    """Faults of one sampled sensor (module docstring).

    Attributes:
        period: packet period [s], > 0 (1 ms: the controllers' rate).
        latency: extra delay [s] in [0, ``MAX_LATENCY``], an integer multiple of ``period``.
        dropout: probability [1] that a packet is lost (the last delivered value is held), in [0, 1).
        bias: offset added to every channel [the sensor's units]: () for none, else one finite
            value per channel.
        noise_std: standard deviation of the added Gaussian noise per channel [the sensor's units],
            >= 0: () for none, else one value per channel.
        seed: seed of the dropouts and the noise, integer >= 0.
    """

    period: float = 1e-3
    latency: float = 0.0
    dropout: float = 0.0
    bias: tuple[float, ...] = ()
    noise_std: tuple[float, ...] = ()
    seed: int = 0

    def __post_init__(self) -> None:
        check_fields(self)
        require_positive("SensorFaultParams.period", self.period)
        require_range("SensorFaultParams.latency", self.latency, 0.0, MAX_LATENCY)
        m = self.latency / self.period
        if abs(m - round(m)) > 1e-6 * max(1.0, m):
            raise ValueError(f"SensorFaultParams.latency = {self.latency!r} must be an integer multiple of "
                             f"SensorFaultParams.period = {self.period!r} (the packets' grid)")
        require_range("SensorFaultParams.dropout", self.dropout, 0.0, 1.0, hi_open=True)
        require_vector("SensorFaultParams.bias", self.bias)
        require_vector("SensorFaultParams.noise_std", self.noise_std, None, 0.0, None)
        require_int("SensorFaultParams.seed", self.seed, 0)

    @property
    def latency_samples(self) -> int:
        """m = latency / period."""
        return int(round(self.latency / self.period))

    @property
    def is_null(self) -> bool:
        """No fault at all: the system would pass the measurement through unchanged."""
        return (self.latency_samples == 0 and self.dropout == 0.0 and not any(self.bias)
                and not any(self.noise_std))


def fault_sample(params: SensorFaultParams, k: int, size: int) -> tuple[bool, np.ndarray]:
    """Packet ``k``'s faults: ``(lost, noise)`` with ``noise`` the (size,) noise added to it
    (zeros without ``noise_std``); a function of (``params.seed``, k) only."""
    if params.dropout == 0.0 and not any(params.noise_std):
        return False, np.zeros(size)
    rng = np.random.default_rng([int(params.seed), int(k)])
    lost = bool(rng.uniform() < params.dropout)
    std = np.asarray(params.noise_std, float) if params.noise_std else np.zeros(size)
    return lost, std * rng.standard_normal(size)


class SensorFault(LeafSystem):
    """A sensor's measurement with dropouts, extra latency, bias and noise (module docstring).

    .. pydrake_system::

        name: SensorFault
        input_ports:
        - signal
        output_ports:
        - faulty_signal
        - sample_time

    Input ``signal`` (size, the sensor's measurement) and outputs ``faulty_signal`` (size), in
    the sensor's units, and ``sample_time`` (1) [s], the time at which the delivered value was
    measured (module docstring). Discrete state [k_last, samples, held_valid, held (size),
    buffer ((m + 1) size), held_time], updated at every packet start: the index of the last
    packet, the number of samples in the buffer (at most m + 1), whether a packet has been
    delivered, the last delivered value, the last m + 1 samples of the measurement (newest
    first) and the sample time of the held value. ``faulty_signal`` reads time, state and (with
    L = 0, and before the buffer holds the sample it needs) the input; ``sample_time`` reads
    time and state only.

    Args:
        size: number of channels, >= 1.
        params: ``SensorFaultParams`` (``bias`` and ``noise_std`` of length ``size`` or empty).
    """

    def __init__(self, size: int, params: SensorFaultParams = SensorFaultParams()) -> None:
        super().__init__()
        self.size = require_int("size", size, 1)
        if not isinstance(params, SensorFaultParams):
            raise ValueError(f"params must be a SensorFaultParams, got {type(params).__name__}")
        for name in ("bias", "noise_std"):
            v = getattr(params, name)
            if v and len(v) != self.size:
                raise ValueError(f"SensorFaultParams.{name} = {v!r} must have {self.size} entries (one per "
                                 "channel) or none")
        self.params = params
        self._m = params.latency_samples
        self._h = float(params.period)
        self._bias = np.asarray(params.bias, float) if params.bias else np.zeros(self.size)
        n = self.size
        self._held = slice(3, 3 + n)
        self._buf = slice(3 + n, 3 + n + (self._m + 1) * n)
        self._held_time = 3 + n + (self._m + 1) * n
        x0 = np.zeros(self._held_time + 1)
        x0[0] = -1.0
        self._in = self.DeclareVectorInputPort("signal", n)
        self._xd = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(self._h, 0.0, self._update)
        self.DeclareVectorOutputPort("faulty_signal", n, self._calc,
                                     prerequisites_of_calc={self.time_ticket(), self.xd_ticket(), self._in.ticket()})
        self.DeclareVectorOutputPort("sample_time", 1, self._calc_time,
                                     prerequisites_of_calc={self.time_ticket(), self.xd_ticket()})

    # ---- model ------------------------------------------------------------------------------
    def packet_index(self, t: float) -> int:
        """k with t in [t_k, t_{k+1}) (to within 1e-6 of a period)."""
        return int(math.floor(t / self._h + 1e-6))

    def _live_index(self, x: np.ndarray, k: int) -> int | None:
        """Buffer index of packet k's sample in the state ``x`` (before or after the update at
        t_k); None when the measurement itself passes (L = 0, or an empty buffer)."""
        n_samples = int(x[1])
        if self._m == 0 or n_samples == 0:
            return None
        return min(self._m - (k - int(x[0])), n_samples - 1)

    def _live_time(self, x: np.ndarray, k: int, t: float) -> float:
        """The sample time of packet k's live value: t for the measurement itself, else the
        time t_{k_last - idx} of its buffer sample."""
        idx = self._live_index(x, k)
        return float(t) if idx is None else self._h * (x[0] - idx)

    def _live(self, x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        """Packet k's value from the state ``x`` (before or after the update at t_k) and the input."""
        lost, noise = fault_sample(self.params, k, self.size)
        del lost
        idx = self._live_index(x, k)
        if idx is None:
            value = u
        else:
            value = x[self._buf][idx * self.size:(idx + 1) * self.size]
        return value + self._bias + noise

    def _output(self, x: np.ndarray, u: np.ndarray, k: int) -> np.ndarray:
        lost, _ = fault_sample(self.params, k, self.size)
        if lost and x[2] > 0.5:
            return x[self._held].copy()
        return self._live(x, u, k)

    def _sample_time(self, x: np.ndarray, k: int, t: float) -> float:
        """The sample time of the value ``_output`` delivers in packet k at time t."""
        lost, _ = fault_sample(self.params, k, self.size)
        if lost and x[2] > 0.5:
            return float(x[self._held_time])
        return self._live_time(x, k, t)

    # ---- Drake ------------------------------------------------------------------------------
    def _calc(self, context: Context, output: BasicVector) -> None:
        x = context.get_discrete_state(0).get_value()
        output.SetFromVector(self._output(x, self._in.Eval(context), self.packet_index(context.get_time())))

    def _calc_time(self, context: Context, output: BasicVector) -> None:
        x = context.get_discrete_state(0).get_value()
        t = context.get_time()
        output.SetAtIndex(0, self._sample_time(x, self.packet_index(t), t))

    def _update(self, context: Context, discrete_state: DiscreteValues) -> None:
        x = context.get_discrete_state(0).get_value().copy()
        u = np.asarray(self._in.Eval(context), float)
        k = self.packet_index(context.get_time())
        n = self.size
        buf = x[self._buf].copy()
        buf[n:] = buf[:-n]          # shift: newest first
        buf[:n] = u
        x[self._buf] = buf
        x[1] = min(x[1] + 1.0, self._m + 1.0)
        x[0] = float(k)
        lost, _ = fault_sample(self.params, k, n)
        if not lost:
            x[self._held] = self._live(x, u, k)
            x[self._held_time] = self._live_time(x, k, k * self._h)
            x[2] = 1.0
        discrete_state.set_value(0, x)

    def set_initial_measurement(self, context: Context, value: ArrayLike) -> None:
        """Start as if the sensor had read ``value`` for the last m + 1 packets (no start-up gap)."""
        v = require_vector("value", value, self.size)
        x = context.get_discrete_state(0).get_value().copy()
        x[self._buf] = np.tile(v, self._m + 1)
        x[1] = self._m + 1.0
        x[0] = -1.0
        x[self._held_time] = -self._h * (self._m + 1)
        context.SetDiscreteState(0, x)


def insert_sensor_fault(builder: DiagramBuilder, port: OutputPort, params: SensorFaultParams | None,
                        name: str) -> OutputPort:
    """``port`` passed through a ``SensorFault`` named ``name`` added to ``builder`` (``port``
    itself when ``params`` is None): the one way every dribbling diagram inserts its sensor fault.
    The packets' time stamps are the fault's ``sample_time`` output (``builder.GetSubsystemByName(name)``)."""
    if params is None:
        return port
    fault = builder.AddNamedSystem(name, SensorFault(port.size(), params))
    builder.Connect(port, fault.get_input_port())
    return fault.GetOutputPort("faulty_signal")


def sample_index(t: float, period: float) -> int:
    """The packet grid index of a sample time (or a tick) ``t``: round(t / period)."""
    return int(math.floor(t / period + 0.5))


class SampleHistory:
    """The last D + 1 per-tick samples of a signal, newest first, kept in a slice of a reader's
    discrete state: what a reader of time-stamped packets (``SensorFault``'s ``sample_time``)
    needs to pair a packet that is up to ``max_sample_delay`` old with the signal's value at the
    packet's sample time (``JointTorqueWrenchEstimator``: the link state; ``ContactWrenchEstimator``:
    the inputs of the hand's load (81)).

    Layout of the ``size`` = 1 + (D + 1) ``width`` values: [stored (1), samples ((D + 1) width),
    newest first], D = ceil(``max_sample_delay`` / ``period``); ``stored`` counts the samples
    pushed (at most D + 1). Pure functions of the slice: nothing lives on the object but its
    sizes.

    Args:
        width: the signal's size, >= 1.
        max_sample_delay: the largest packet age [s] to cover, >= 0.
        period: the packets' (and the reader's ticks') period [s], > 0.
    """

    def __init__(self, width: int, max_sample_delay: float, period: float) -> None:
        self.width = require_int("width", width, 1)
        h = require_positive("period", period)
        require_range("max_sample_delay", max_sample_delay, 0.0, None)
        #: D: the number of ticks the oldest kept sample lies behind the newest
        self.samples = int(math.ceil(max_sample_delay / h - 1e-6))
        self.size = 1 + (self.samples + 1) * self.width

    def push(self, segment: np.ndarray, value: ArrayLike) -> np.ndarray:
        """The slice after pushing this tick's ``value`` (a new array; the oldest sample drops out)."""
        w = self.width
        out = np.array(segment, dtype=float, copy=True)
        buf = out[1:]
        buf[w:] = buf[:-w]
        buf[:w] = value
        out[0] = min(int(segment[0]) + 1, self.samples + 1)
        return out

    def stored(self, segment: np.ndarray) -> int:
        """The number of samples kept."""
        return int(segment[0])

    def at_age(self, segment: np.ndarray, age: int) -> np.ndarray | None:
        """The sample ``age`` >= 0 ticks older than the newest (the oldest kept when ``age`` reaches
        beyond it); None when nothing has been pushed."""
        stored = int(segment[0])
        if stored == 0:
            return None
        a = min(max(int(age), 0), stored - 1)
        return segment[1 + a * self.width:1 + (a + 1) * self.width]
