"""1-DoF elastic dribbling diagram: hand trajectory -> hybrid ball -> (noisy) hand force ->
sliding-mode observer (Fig. 18), and its runner ``simulate_dribbling_1dof`` (Fig. 20).

Two ball models (``ball_model``): ``"exact"`` (default) is ``ExactBall1D``, the ball advanced by
its exact closed-form flow for the known hand trajectory as a 1 kHz discrete system, so the
diagram has no continuous state and no integrator; ``"hybrid"`` is ``HybridBall1D`` driven by
the hand's output port and integrated (``simulator_config``: Runge-Kutta 3, error control at
accuracy 1e-6 by default, the floor witness). Both simulate (1)-(3); the exact one is about three times faster and exact at the
samples.

Diagram::

    HandTrajectory --hand_state--> HybridBall1D --contact_force--> Gain(-1) --+--> Adder --hand_force--> Observer
          |                                                RandomSource*std --+                         ^
          +-------------------------------------------------------------------------hand_state---------+

The force sensor measures the force the ball exerts on the hand, F = -contact_force >= 0,
plus zero-mean Gaussian noise (``force_noise_std``, a Drake ``RandomSource`` sampled at the
observer period, seeded by ``seed``). The observer runs at 1 kHz.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, Gain, LogVectorOutput, RandomSource

from systems.common.failures import BALL_LOST, DRIBBLING, check_failure
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.common.validation import check_fields, require_int, require_positive, require_range
from systems.dribbling.ball1d import BallParams, BallPhase, add_ball_and_hand
from systems.dribbling.exact_ball1d import ExactBall1D
from systems.dribbling.hand import HandParams, HandTrajectory
from systems.dribbling.model_errors import ModelErrors, ball1d_with_cor_error
from systems.dribbling.observer1d import OBSERVER_PERIOD, ObserverDesign, ObserverGains, SlidingModeBallObserver1D
from systems.sensing.sensor_faults import SensorFaultParams, insert_sensor_fault

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@dataclass
class DribblingResult:
    """Logs of ``simulate_dribbling_1dof`` (arrays sampled every ``log_period``).

    Arrays: ``t, z_ball, zdot_ball, z_hand, zdot_hand, z_hat, zdot_hat, contact_force`` (force
    of the hand on the ball, world +z, <= 0), ``measured_force`` (observer input, >= 0 plus
    noise), ``phase`` (``BallPhase`` values), ``observer_mode`` (0 flight, 1 contact).
    Events: ``floor_impact_times`` (exact, from the free-flight parabola of the sample before
    each impact; impacts closer than one log period, as in the Zeno tail, are merged),
    ``n_floor_impacts`` (exact count from the ball's state), ``contact_start_times`` and
    ``contact_end_times`` (Hermite interpolation of the sampled gap), ``came_to_rest`` and
    ``rest_time`` (NaN unless the ball came to rest).
    Outcome: ``failure`` None or ``"ball_lost"`` (``systems.common.failures``): the ball came to
    rest, or had no hand contact for more than two hand periods after a contact (or none by the
    end of the ramp-in plus three periods), the rule of the 6-DoF runs' monitor; ``reason`` says
    which and when (None on success); ``ball_lost`` is ``failure == "ball_lost"``.
    """

    t: np.ndarray
    z_ball: np.ndarray
    zdot_ball: np.ndarray
    z_hand: np.ndarray
    zdot_hand: np.ndarray
    z_hat: np.ndarray
    zdot_hat: np.ndarray
    contact_force: np.ndarray
    measured_force: np.ndarray
    phase: np.ndarray
    observer_mode: np.ndarray
    floor_impact_times: np.ndarray
    n_floor_impacts: int
    contact_start_times: np.ndarray
    contact_end_times: np.ndarray
    came_to_rest: bool
    rest_time: float
    failure: str | None = None
    reason: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_failure(self.failure, DRIBBLING)

    @property
    def ball_lost(self) -> bool:
        return self.failure == BALL_LOST

    @property
    def event_times(self) -> dict[str, np.ndarray]:
        return dict(floor_impact=self.floor_impact_times, contact_start=self.contact_start_times,
                    contact_end=self.contact_end_times)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write all arrays, ``failure`` and ``reason`` ("" on success) and the metadata (JSON
        string) to an ``.npz`` file."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in asdict(self).items() if isinstance(v, np.ndarray)}
        np.savez(path, failure=self.failure or "", reason=self.reason or "",
                 came_to_rest=self.came_to_rest, rest_time=self.rest_time,
                 n_floor_impacts=self.n_floor_impacts,
                 metadata=json.dumps(self.metadata), allow_pickle=True, **arrays)
        return path


BALL_MODELS = ("exact", "hybrid")


def exact_ball_period(log_period: float) -> float:
    """Sample period of ``ExactBall1D`` in the diagram: the observer's 1 ms, or the log period
    when that is shorter, so that every reader (observer, loggers) samples the ball on its grid
    (the ball is exact at its samples and holds the next one in between). ``log_period`` must
    be 1 ms times or divided by an integer."""
    ratio = OBSERVER_PERIOD / log_period if log_period < OBSERVER_PERIOD else log_period / OBSERVER_PERIOD
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(f"log_period = {log_period!r} must be {OBSERVER_PERIOD:g} s times or divided by an "
                         f"integer with ball_model='exact' (the ball is sampled on the observer's grid)")
    return min(log_period, OBSERVER_PERIOD)


def build_dribbling_1dof_diagram(ball: BallParams, hand: HandParams, *, gains: ObserverGains | None = None,
                                 force_noise_std: float = 0.0, contact_threshold: float | None = None,
                                 log_period: float = OBSERVER_PERIOD, ball_model: str = "exact",
                                 true_ball: BallParams | None = None,
                                 sensor_fault: SensorFaultParams | None = None) -> tuple[Diagram, dict[str, Any]]:
    """Build the diagram; returns ``(diagram, systems)`` with ``systems`` a dict of the parts
    and loggers (keys: ball, hand, observer, and ``log_<name>``). ``ball_model`` is "exact"
    (``ExactBall1D``, 1 kHz) or "hybrid" (``HybridBall1D``, continuous). ``true_ball``: the
    simulated ball and hand spring when they differ from the observer's model ``ball`` (default
    ``ball``); ``sensor_fault``: a ``SensorFault`` between the force sensor and the observer."""
    builder = DiagramBuilder()
    plant_ball = ball if true_ball is None else true_ball
    if ball_model == "hybrid":
        ball_sys, hand_sys = add_ball_and_hand(builder, plant_ball, hand, localize_contact=False)
    elif ball_model == "exact":
        hand_sys = builder.AddNamedSystem("hand", HandTrajectory(hand))
        ball_sys = builder.AddNamedSystem("ball", ExactBall1D(plant_ball, hand, period=exact_ball_period(log_period)))
    else:
        raise ValueError(f"ball_model = {ball_model!r} is not one of {BALL_MODELS}")
    if contact_threshold is None:
        contact_threshold = max(0.05, 5.0 * force_noise_std)
    observer = builder.AddNamedSystem("observer", SlidingModeBallObserver1D(
        ball, gains, contact_threshold=contact_threshold))
    negate = builder.AddNamedSystem("force_sensor_sign", Gain(-1.0, 1))
    builder.Connect(ball_sys.GetOutputPort("contact_force"), negate.get_input_port())
    force_port = negate.get_output_port()
    if force_noise_std > 0.0:
        noise = builder.AddNamedSystem("force_noise", RandomSource(
            RandomDistribution.kGaussian, 1, OBSERVER_PERIOD))
        scale = builder.AddNamedSystem("force_noise_std", Gain(float(force_noise_std), 1))
        add = builder.AddNamedSystem("force_sensor", Adder(2, 1))
        builder.Connect(noise.get_output_port(), scale.get_input_port())
        builder.Connect(force_port, add.get_input_port(0))
        builder.Connect(scale.get_output_port(), add.get_input_port(1))
        force_port = add.get_output_port()
    force_port = insert_sensor_fault(builder, force_port, sensor_fault, "force_fault")
    builder.Connect(force_port, observer.GetInputPort("hand_force"))
    builder.Connect(hand_sys.get_output_port(), observer.GetInputPort("hand_state"))
    parts = dict(ball=ball_sys, hand=hand_sys, observer=observer)
    for name, port in (("ball_state", ball_sys.GetOutputPort("ball_state")),
                       ("hand_state", hand_sys.get_output_port()),
                       ("contact_force", ball_sys.GetOutputPort("contact_force")),
                       ("phase", ball_sys.GetOutputPort("phase")),
                       ("estimate", observer.GetOutputPort("ball_state_estimate")),
                       ("observer_mode", observer.GetOutputPort("observer_mode")),
                       ("measured_force", force_port)):
        parts["log_" + name] = LogVectorOutput(port, builder, log_period)
    diagram = builder.Build()
    diagram.set_name("dribbling_1dof")
    return diagram, parts


def _gap_crossings(t: ArrayLike, gap: ArrayLike, gap_rate: ArrayLike, rising: bool) -> np.ndarray:
    """Zero crossings of the sampled contact gap, located on the cubic Hermite interpolant of
    (gap, gap_rate) between samples (error O(h^4) for a smooth gap)."""
    t, g, d = (np.asarray(a, float) for a in (t, gap, gap_rate))
    if t.size < 2:
        return np.array([])
    if rising:
        idx = np.where((g[:-1] <= 0) & (g[1:] > 0))[0]
    else:
        idx = np.where((g[:-1] > 0) & (g[1:] <= 0))[0]
    h = t[idx + 1] - t[idx]
    g0, g1, d0, d1 = g[idx], g[idx + 1], d[idx] * h, d[idx + 1] * h
    s = np.where(g1 != g0, -g0 / np.where(g1 != g0, g1 - g0, 1.0), 0.0)
    for _ in range(8):
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        f = h00 * g0 + h10 * d0 + h01 * g1 + h11 * d1
        df = (6 * s**2 - 6 * s) * g0 + (3 * s**2 - 4 * s + 1) * d0 + (-6 * s**2 + 6 * s) * g1 + (3 * s**2 - 2 * s) * d1
        s = np.clip(s - np.where(df != 0, f / np.where(df != 0, df, 1.0), 0.0), 0.0, 1.0)
    return t[idx] + s * h


def _floor_impacts(ball: BallParams, t: ArrayLike, z: ArrayLike, v: ArrayLike, phase: ArrayLike) -> np.ndarray:
    """Floor impact times from the logs: a velocity jump from down to up between two samples in
    free flight; the exact time follows from the free-flight parabola of the earlier sample."""
    t, z, v = (np.asarray(a, float) for a in (t, z, v))
    if t.size < 2:
        return np.array([])
    flight = np.asarray(phase)[:-1] != int(BallPhase.HAND_CONTACT)
    idx = np.where((v[:-1] < 0) & (v[1:] >= 0) & flight)[0]
    disc = v[idx] ** 2 + 2 * ball.g * np.maximum(z[idx] - ball.r_B, 0.0)
    tau = (v[idx] + np.sqrt(disc)) / ball.g
    ok = tau <= (t[idx + 1] - t[idx]) + 1e-12
    return (t[idx] + tau)[ok]


def _ball_lost(t: np.ndarray, phase: np.ndarray, hand: HandParams, came_to_rest: bool,
               rest_time: float) -> tuple[str, str] | tuple[None, None]:
    """(failure, reason) of a 1-DoF run from its logs (``DribblingResult``'s outcome rule)."""
    if came_to_rest:
        return BALL_LOST, f"the ball came to rest on the floor at t = {rest_time:.3f} s"
    contact = np.asarray(phase) == int(BallPhase.HAND_CONTACT)
    t_end = float(t[-1]) if len(t) else 0.0
    if not contact.any():
        if t_end > hand.ramp_duration + 3 * hand.T:
            return BALL_LOST, f"no hand contact within the ramp-in and three periods ({hand.ramp_duration + 3 * hand.T:.3f} s)"
        return None, None
    last = float(np.asarray(t)[contact][-1])
    if t_end - last > 2.0 * hand.T:
        return BALL_LOST, f"no hand contact for more than two periods after t = {last:.3f} s"
    return None, None


#: The simulator of the 1-DoF diagram: Runge-Kutta 3, error controlled at accuracy 1e-6,
#: steps of at most the observer period (1 ms).
SIMULATOR_CONFIG = SimulatorSettings(accuracy=1e-6, max_step_size=OBSERVER_PERIOD)


def simulate_dribbling_1dof(*, ball: BallParams = BallParams(), hand: HandParams = HandParams(),
                            duration: float, ball_initial_state: ArrayLike,
                            observer_initial_state: ArrayLike | None = None,
                            force_noise_std: float = 0.0, seed: int = 0,
                            gains: ObserverGains | None = None, contact_threshold: float | None = None,
                            log_period: float = OBSERVER_PERIOD,
                            simulator_config: SimulatorSettings = SIMULATOR_CONFIG,
                            ball_model: str = "exact", sensor_fault: SensorFaultParams | None = None,
                            model_errors: ModelErrors | None = None, ball_cor_error: float = 0.0) -> DribblingResult:
    """Simulate the 1-DoF dribbling diagram from t = 0 to ``duration``.

    Args:
        ball, hand: model parameters.
        duration: simulated time [s], > 0.
        ball_initial_state: ``[z_B, zdot_B]`` at t = 0 (z_B >= r_B).
        observer_initial_state: ``[zhat_B, zhatdot_B]``; default the true initial state.
        force_noise_std: standard deviation of the force-sensor noise [N] (>= 0).
        seed: seed of the noise (same seed, same numbers).
        gains: observer gains (default ``ObserverGains.design(ball)``).
        contact_threshold: force above which the observer declares contact [N]
            (default max(0.05, 5 force_noise_std)).
        log_period: sampling period of the returned arrays [s].
        simulator_config: the simulator's integrator settings (default ``SIMULATOR_CONFIG``:
            Runge-Kutta 3, error controlled at accuracy 1e-6, steps of at most 1 ms); they act on
            the "hybrid" ball (the "exact" one is discrete).
        ball_model: "exact" (``ExactBall1D``, default) or "hybrid" (``HybridBall1D``).
        sensor_fault: faults of the force measurement (``SensorFault`` between the sensor and
            the observer: dropouts, latency, bias, noise [N]), None for none.
        model_errors: the simulated ball's mass and hand spring K_H differ from the observer's
            model ``ball`` (``ModelErrors``: ``ball_mass``, ``finger_stiffness``; the hand is a
            trajectory, so ``torque_limit`` must be 0).
        ball_cor_error: relative error of the simulated ball's COR (3) against ``ball.COR``.

    A hand that never reaches the ball is not an error: the ball comes to rest on the floor
    and the result says so (``came_to_rest``, ``rest_time``, ``failure="ball_lost"``).
    """
    if not isinstance(ball, BallParams) or not isinstance(hand, HandParams):
        raise ValueError("ball must be a BallParams and hand a HandParams")
    require_positive("duration", duration)
    require_range("force_noise_std", force_noise_std, 0.0, None)
    require_positive("log_period", log_period)
    if not isinstance(simulator_config, SimulatorSettings):
        raise ValueError(f"simulator_config = {simulator_config!r} must be a SimulatorSettings")
    x0 = np.asarray(ball_initial_state, dtype=float).ravel()
    if x0.size != 2 or not np.all(np.isfinite(x0)):
        raise ValueError(f"ball_initial_state = {ball_initial_state!r} must be two finite numbers [z_B, zdot_B]")
    if x0[0] < ball.r_B:
        raise ValueError(f"ball_initial_state z_B = {x0[0]!r} is below the floor; valid range [r_B = {ball.r_B}, inf)")
    xh0 = x0 if observer_initial_state is None else np.asarray(observer_initial_state, dtype=float).ravel()
    if xh0.size != 2 or not np.all(np.isfinite(xh0)):
        raise ValueError(f"observer_initial_state = {observer_initial_state!r} must be two finite numbers")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed = {seed!r} must be a non-negative integer")
    errors = ModelErrors() if model_errors is None else model_errors
    if not isinstance(errors, ModelErrors):
        raise ValueError(f"model_errors = {model_errors!r} must be a ModelErrors or None")
    if errors.torque_limit != 0.0:
        raise ValueError(f"model_errors.torque_limit = {errors.torque_limit!r}: the 1-DoF hand is a trajectory "
                         "with no motor; valid value 0")
    require_range("ball_cor_error", ball_cor_error, -0.9, 0.1)
    true_ball = ball1d_with_cor_error(errors.ball1d(ball), ball_cor_error) if ball_cor_error else errors.ball1d(ball)

    diagram, parts = build_dribbling_1dof_diagram(
        ball, hand, gains=gains, force_noise_std=force_noise_std,
        contact_threshold=contact_threshold, log_period=log_period, ball_model=ball_model,
        true_ball=None if true_ball == ball else true_ball, sensor_fault=sensor_fault)
    simulator = make_simulator(diagram, simulator_config)
    context = simulator.get_mutable_context()
    diagram.SetRandomContext(context, RandomGenerator(int(seed)))
    ball_sys = parts["ball"]
    obs: SlidingModeBallObserver1D = parts["observer"]
    bctx = ball_sys.GetMyMutableContextFromRoot(context)
    ball_sys.set_ball_state(bctx, x0[0], x0[1])
    obs.set_initial_estimate(obs.GetMyMutableContextFromRoot(context), xh0[0], xh0[1])

    simulator.Initialize()
    simulator.AdvanceTo(float(duration))

    def log(name: str) -> Any:
        return parts["log_" + name].FindLog(context)

    lb = log("ball_state")
    t = lb.sample_times()
    came_to_rest, n_impacts, t_impact = ball_sys.floor_events(bctx)
    rest_time = t_impact if came_to_rest else float("nan")
    hand_data = log("hand_state").data()
    phase = log("phase").data()[0].astype(int)
    z_ball, zdot_ball = lb.data()[0], lb.data()[1]
    gap = z_ball + ball.r_B - hand_data[0]
    gap_rate = zdot_ball - hand_data[1]
    est = log("estimate").data()
    meta = dict(ball=asdict(ball), hand=asdict(hand), duration=float(duration),
                force_noise_std=float(force_noise_std), seed=int(seed),
                gains=asdict(obs.gains), contact_threshold=obs.contact_threshold,
                ball_initial_state=x0.tolist(), observer_initial_state=xh0.tolist(), ball_model=ball_model,
                integrator_steps=int(simulator.get_num_steps_taken()))
    return DribblingResult(
        t=t, z_ball=z_ball, zdot_ball=zdot_ball, z_hand=hand_data[0], zdot_hand=hand_data[1],
        z_hat=est[0], zdot_hat=est[1], contact_force=log("contact_force").data()[0],
        measured_force=log("measured_force").data()[0], phase=phase,
        observer_mode=log("observer_mode").data()[0].astype(int),
        floor_impact_times=_floor_impacts(ball, t, z_ball, zdot_ball, phase),
        n_floor_impacts=n_impacts,
        contact_start_times=_gap_crossings(t, gap, gap_rate, rising=True),
        contact_end_times=_gap_crossings(t, gap, gap_rate, rising=False),
        came_to_rest=came_to_rest, rest_time=rest_time, metadata=meta,
        **dict(zip(("failure", "reason"), _ball_lost(t, phase, hand, came_to_rest, rest_time))))


def plot_dribbling(result: DribblingResult, path: str | os.PathLike[str] | None = None, *,
                   title: str | None = None) -> Figure:
    """Fig. 20 style plot: hand (shifted by -r_B), ball and observer position and velocity; the
    hand-contact intervals (``phase`` == HAND_CONTACT) shaded, legends outside the axes."""
    import matplotlib.pyplot as plt

    r_B = result.metadata.get("ball", {}).get("r_B", BallParams().r_B)
    fig, ax = plt.subplots(2, 1, figsize=(10.5, 6), sharex=True)
    ax[0].plot(result.t, result.z_hand - r_B, "k", lw=1, label="hand z - r_B")
    ax[0].plot(result.t, result.z_ball, "b", lw=1.2, label="ball z_B")
    ax[0].plot(result.t, result.z_hat, "r--", lw=1, label="observer")
    ax[0].set_ylabel("position [m]")
    ax[1].plot(result.t, result.zdot_hand, "k", lw=1, label="hand")
    ax[1].plot(result.t, result.zdot_ball, "b", lw=1.2, label="ball")
    ax[1].plot(result.t, result.zdot_hat, "r--", lw=1, label="observer")
    ax[1].set_ylabel("velocity [m/s]")
    ax[1].set_xlabel("t [s]")
    t = np.asarray(result.t, float)
    contact = np.asarray(result.phase) == int(BallPhase.HAND_CONTACT)
    edges = np.diff(np.concatenate(([0], contact.astype(int), [0])))
    starts, ends = np.where(edges == 1)[0], np.where(edges == -1)[0]   # run [start, end) of samples
    spans = [(t[a], t[min(b, t.size - 1)]) for a, b in zip(starts, ends)]
    for a in ax:
        for k, (t0, t1) in enumerate(spans):
            a.axvspan(t0, t1, color="0.85", lw=0, zorder=0, label="hand contact" if k == 0 else None)
        a.grid(alpha=0.3)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    ax[0].set_title(title or "1-DoF elastic dribbling with force-only sliding-mode observer (cf. Fig. 20)")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


@dataclass(frozen=True)
class Dribble1DofScenario:
    """The Fig. 20 reproduction (CLI ``dribble-1dof``): the paper's hand (A = 0.17 m, z0 = 0.6 m,
    T = 0.52 s, p = 4/5) with a 0.5 s fifth-order ramp-in from rest, K_H = 200 N/m. The ball is
    thrown up into the hand at t = 0 (first contact after 10 ms, during the ramp); the observer
    starts at the true height with a +2.5 m/s velocity error.

    Attributes:
        ball: the ball and the hand spring (K_H [N/m]).
        hand: the hand trajectory (22) and its ramp-in.
        observer: what the observer gains are designed for, and its contact threshold.
        duration: simulated time [s], > 0.
        ball_initial_state: the ball's [z [m], zdot [m/s]] at t = 0, z >= r_B.
        observer_initial_state: the observer's initial estimate [z [m], zdot [m/s]].
        force_noise_std: standard deviation of the hand-force sensor noise [N], >= 0.
        seed: seed of the sensor noise, integer >= 0.
        simulator_config: the simulator (acts on the "hybrid" ball; the "exact" one is discrete).
        ball_model: "exact" (``ExactBall1D``, closed-form flow at 1 kHz) or "hybrid"
            (``HybridBall1D``, integrated with witness-located impacts).
    """

    ball: BallParams = BallParams(K_H=200.0)
    hand: HandParams = HandParams(A=0.17, z0=0.6, T=0.52, p=0.8, ramp_duration=0.5, z_start=0.6)
    observer: ObserverDesign = ObserverDesign()
    duration: float = 6.0
    ball_initial_state: tuple[float, ...] = (0.45, 3.5)
    observer_initial_state: tuple[float, ...] = (0.45, 6.0)
    force_noise_std: float = 0.0
    seed: int = 0
    simulator_config: SimulatorSettings = SIMULATOR_CONFIG
    ball_model: str = "exact"

    def __post_init__(self) -> None:
        check_fields(self)
        if self.ball_model not in BALL_MODELS:
            raise ValueError(f"Dribble1DofScenario.ball_model = {self.ball_model!r} is not one of {BALL_MODELS}")
        require_positive("Dribble1DofScenario.duration", self.duration)
        require_range("Dribble1DofScenario.force_noise_std", self.force_noise_std, 0.0, None)
        require_int("Dribble1DofScenario.seed", self.seed, 0)
        for name in ("ball_initial_state", "observer_initial_state"):
            v = getattr(self, name)
            if len(v) != 2 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"Dribble1DofScenario.{name} = {list(v)!r} must be [z [m], zdot [m/s]], finite")
        self._check_observer_design()
        if self.ball_initial_state[0] < self.ball.r_B:
            raise ValueError(f"Dribble1DofScenario.ball_initial_state z = {self.ball_initial_state[0]!r} is below the "
                             f"floor; valid range [r_B = {self.ball.r_B}, inf)")

    def _check_observer_design(self) -> None:
        """The observer gains exist for this ball (``ObserverGains.design`` needs K_H / m_B and the
        error bounds to allow the convergence time): else ValueError naming the fields, so a
        scenario that loads also runs."""
        try:
            self.observer.gains(self.ball)
        except ValueError as e:
            try:
                ObserverDesign().gains(self.ball)
            except ValueError:
                b = self.ball
                raise ValueError(f"Dribble1DofScenario.ball.m_B = {b.m_B!r} with ball.K_H = {b.K_H!r} (K_H / m_B = "
                                 f"{b.K_H / b.m_B:.3g} 1/s^2): no observer gains exist for this ball ({e})") from None
            o = self.observer
            raise ValueError(f"Dribble1DofScenario.observer.t_converge = {o.t_converge!r} s is too short for "
                             f"observer.e1_max = {o.e1_max!r} m and observer.e2_max = {o.e2_max!r} m/s with this ball "
                             f"({e})") from None

    def simulate_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of ``simulate_dribbling_1dof`` for this scenario."""
        return dict(ball=self.ball, hand=self.hand, duration=self.duration,
                    ball_initial_state=self.ball_initial_state, observer_initial_state=self.observer_initial_state,
                    force_noise_std=self.force_noise_std, seed=self.seed, gains=self.observer.gains(self.ball),
                    contact_threshold=self.observer.contact_threshold,
                    simulator_config=self.simulator_config,
                    ball_model=self.ball_model)

    def simulate(self) -> DribblingResult:
        return simulate_dribbling_1dof(**self.simulate_kwargs())
