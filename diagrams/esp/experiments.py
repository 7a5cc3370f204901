"""Experiments of Sec. VII-B of Keppler et al. (T-RO 2018) on the 5-DoF HASy-like arm:
impact (Figs. 11-13), tracking (Fig. 14), disturbance while moving (Fig. 15).

Controllers: "esp", "esp+" (``EspController``, modal damping xi_D = 0.5, xi_KD = 0.7,
K_P = diag(1000, 900, 750, 750, 750), the paper's values) and "tomei" (``TomeiMotorPD`` with the
same K_P and K_D = 2 * 0.7 * sqrt(B K_P), a choice: the paper gives no Tomei gains), all at
1 kHz with the motor torque limits (65 Nm FSJ, 4 Nm BAVS) as saturations. Stiffness settings
"soft", "medium", "stiff" = sigma 0, 5, 10 deg (Fig. 1).

Impact model (documented substitute for the rope pendulum): a 3 kg mass on a 1 m rope
released from 30 deg reaches v = sqrt(2 g L (1 - cos 30 deg)) = 1.62 m/s and hits the forearm
0.2 m below the elbow, horizontally and perpendicular to the forearm. With the arm's link-side
effective mass m_eff at that point and direction (computed from the model at the pose) and a
restitution e = 0.5 (padded contact), the impulse is J = (1 + e) m m_eff / (m + m_eff) v,
applied as a half-sine force of 10 ms duration (peak pi J / (2 tau)). During so short a
contact the springs decouple the links from the motors, hence the link-side effective mass.
"""
from __future__ import annotations

import json
import os
from collections.abc import Callable, Collection, Iterable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.failures import CONTROLLER, DRIBBLING, check_failure
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.common.validation import check_fields, require_int, require_positive, require_range
from systems.disturbances import ForcePulse
from systems.elastic.arm import ElasticJointArm, hasy_arm_params
from systems.elastic.baselines import TomeiMotorPD
from systems.elastic.esp import PAPER_K_P, EspController, EtaSolverError, ModalDamping
from systems.elastic.trajectory import (
    ConstantTrajectory,
    DesiredTrajectorySource,
    PointToPointTrajectory,
    SumTrajectory,
    Trajectory,
)

CONTROLLERS = ("esp", "esp+", "tomei")
STIFFNESSES = ("soft", "medium", "stiff")
#: Pose held in the impact experiment (shoulder raised, elbow bent) [rad].
IMPACT_POSE = np.array([0.0, 0.5, 0.0, 1.2, 0.0])
BAND_DEG = 1.0
#: Unmodelled motor friction for ``friction=True`` (the paper's robot ran without friction
#: compensation; its values are not given): viscous [Nm s/rad] and Coulomb [Nm] per joint.
MOTOR_FRICTION: dict[str, Any] = dict(motor_viscous=(0.5, 0.5, 0.5, 0.5, 0.02), motor_coulomb=(0.3, 0.3, 0.3, 0.3, 0.02))
#: Joint speeds of the tracking experiment (Fig. 14) [deg/s].
PAPER_TRACKING_SPEEDS_DEG = np.array([218.0, 79.0, 117.0, 128.0, 329.0])
#: The simulator of the experiments: Runge-Kutta 3, error controlled at accuracy 1e-6, steps of
#: at most 1 ms (the controllers' period).
SIMULATOR_CONFIG = SimulatorSettings(accuracy=1e-6, max_step_size=1e-3)


@dataclass(frozen=True)
class ImpactParams:
    """The pendulum impact (see module docstring).

    Attributes:
        mass: the pendulum's mass [kg], > 0.
        rope_length: its rope length [m], > 0.
        release_angle_deg: its release angle from the vertical [deg], in (0, 90].
        restitution: coefficient of restitution of the (padded) contact [1], in [0, 1].
        duration: length of the half-sine force pulse [s], > 0.
        time: time of the impact [s], >= 0.
        point_below_elbow: where it hits the forearm, below the elbow [m], >= 0.
    """

    mass: float = 3.0
    rope_length: float = 1.0
    release_angle_deg: float = 30.0
    restitution: float = 0.5
    duration: float = 0.01
    time: float = 0.2
    point_below_elbow: float = 0.2

    def __post_init__(self) -> None:
        check_fields(self)
        for name in ("mass", "rope_length", "duration"):
            require_positive(f"ImpactParams.{name}", getattr(self, name))
        require_range("ImpactParams.release_angle_deg", self.release_angle_deg, 0.0, 90.0, lo_open=True)
        require_range("ImpactParams.restitution", self.restitution, 0.0, 1.0)
        require_range("ImpactParams.time", self.time, 0.0, None)
        require_range("ImpactParams.point_below_elbow", self.point_below_elbow, 0.0, None)

    @property
    def speed(self) -> float:
        return float(np.sqrt(2 * 9.81 * self.rope_length * (1 - np.cos(np.radians(self.release_angle_deg)))))


@dataclass
class ExperimentResult:
    """Logs (1 ms) and figures of an experiment.

    Arrays: ``t``, ``q`` (n x N), ``q_desired``, ``theta``, ``u`` (applied, saturated motor torque),
    ``joint_torque`` (psi). ``settle_time``: seconds from the event (impact or end of the push)
    until every joint enters and stays in the +-1 deg band (``settle_time``: inf when the run
    does not show it staying there for ``SETTLE_DWELL`` before its end: not settled, never a
    value equal to the run's duration; NaN when the run failed); ``peak_torque``: max |u| per
    joint; ``failure``: None or ``"controller"`` (ESP / ESP+ did not solve its fixed point (38)
    and the run stopped there; ``systems.common.failures``), ``reason`` the detail (None on
    success); ``metadata``.
    """

    t: np.ndarray
    q: np.ndarray
    q_desired: np.ndarray
    theta: np.ndarray
    u: np.ndarray
    joint_torque: np.ndarray
    settle_time: float
    peak_torque: np.ndarray
    failure: str | None = None
    reason: str | None = None
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_failure(self.failure, DRIBBLING)

    @property
    def error_deg(self) -> np.ndarray:
        return np.degrees(self.q - self.q_desired)

    @property
    def settled(self) -> bool:
        """The errors entered the band and stayed there (a finite ``settle_time``)."""
        return bool(np.isfinite(self.settle_time))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """All arrays, ``settle_time``, ``failure`` and ``reason`` ("" on success) and the
        metadata (JSON string) as an ``.npz``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: v for k, v in asdict(self).items() if isinstance(v, np.ndarray)}
        np.savez(path, settle_time=self.settle_time, failure=self.failure or "", reason=self.reason or "",
                 metadata=json.dumps(self.metadata, default=str), allow_pickle=True, **arrays)
        return path


#: How long [s] the errors must be seen inside the band before the end of a run for the run
#: to count as settled: an error that enters the band in the run's last 0.1 s has not shown
#: that it stays there (its "settle time" would be about the run's duration, a bound of the
#: run, not a result).
SETTLE_DWELL = 0.1


def settle_time(t: ArrayLike, error_rad: ArrayLike, t_event: float, band_deg: float = BAND_DEG, *, dwell: float = SETTLE_DWELL) -> float:
    """Time after ``t_event`` from which every joint error stays within +-band; inf (not
    settled) when that time is less than ``dwell`` seconds before the last sample."""
    t = np.asarray(t)
    out = np.any(np.abs(np.degrees(error_rad)) > band_deg, axis=0) & (t >= t_event)
    if t.size == 0 or t[-1] - t_event < dwell:
        return float("inf")
    if not np.any(out):
        return 0.0
    last = np.max(np.where(out)[0])
    if last >= t.size - 1 or t[-1] - t[last + 1] < dwell:
        return float("inf")
    return float(t[last + 1] - t_event)


def make_controller(name: str, arm: ElasticJointArm, *, period: float = 1e-3,
                    esp_options: dict[str, Any] | None = None) -> EspController | TomeiMotorPD:
    """The experiment's controller ``name`` in {"esp", "esp+", "tomei"} for ``arm``;
    ``esp_options``: further keyword arguments of ``EspController`` (e.g. ``eta_tol``,
    ``eta_max_iter``), for "esp" and "esp+" only."""
    if name in ("esp", "esp+"):
        return EspController(arm, name, K_P=np.array(PAPER_K_P), damping=ModalDamping(0.5, 0.7), period=period,
                             derivatives="stencil", **(esp_options or {}))
    if esp_options:
        raise ValueError(f"esp_options = {esp_options!r} are for the ESP controllers, not {name!r}")
    if name == "tomei":
        B = arm.params.vector("B")
        K_P = np.array(PAPER_K_P)
        return TomeiMotorPD(arm, K_P=K_P, K_D=2 * 0.7 * np.sqrt(B * K_P), period=period)
    raise ValueError(f"controller = {name!r} is not one of {CONTROLLERS}")


def _check(controller: str, stiffness: str, duration: float) -> None:
    if controller not in CONTROLLERS:
        raise ValueError(f"controller = {controller!r} is not one of {CONTROLLERS}")
    if stiffness not in STIFFNESSES:
        raise ValueError(f"stiffness = {stiffness!r} is not one of {STIFFNESSES}")
    require_positive("duration", duration)


#: Makes the experiment's disturbance for the arm: ``(system, metadata)``.
_PulseMaker = Callable[[ElasticJointArm], tuple[ForcePulse, dict[str, Any]]]


def _run(controller: str, stiffness: str, trajectory: Trajectory, duration: float, q0: ArrayLike, *,
         pulse: _PulseMaker | None = None, log_period: float = 1e-3, friction: bool = False,
         esp_options: dict[str, Any] | None = None, simulator_config: SimulatorSettings = SIMULATOR_CONFIG,
         ) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any]]:
    """Simulate; returns ``(t, logs, meta)`` with ``meta["failure"]``, ``meta["reason"]`` (the
    run stops at an ``EtaSolverError``: failure "controller", the logs up to there)."""
    builder = DiagramBuilder()
    arm = ElasticJointArm(hasy_arm_params(stiffness, **(MOTOR_FRICTION if friction else {})), builder=builder)
    ctrl = builder.AddNamedSystem("controller", make_controller(controller, arm, esp_options=esp_options))
    src = builder.AddNamedSystem("desired", DesiredTrajectorySource(trajectory))
    builder.Connect(src.get_output_port(), ctrl.GetInputPort("desired_trajectory"))
    for name in ("link_state", "motor_state"):
        if ctrl.HasInputPort(name):
            builder.Connect(arm.ports[name], ctrl.GetInputPort(name))
    builder.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    meta: dict[str, Any] = {}
    if pulse is not None:
        pulse_sys, meta = pulse(arm)
        builder.AddNamedSystem("impact", pulse_sys)
        builder.Connect(pulse_sys.get_output_port(), arm.ports["external_spatial_force"])
    logs = {k: LogVectorOutput(arm.ports[k], builder, log_period)
            for k in ("link_state", "motor_state", "applied_motor_torque", "joint_torque")}
    logs["desired"] = LogVectorOutput(src.get_output_port(), builder, log_period)
    diagram = builder.Build()
    sim = make_simulator(diagram, simulator_config)
    ctx = sim.get_mutable_context()
    th0 = arm.static_equilibrium_motor_positions(q0)
    arm.set_state(ctx, q0, trajectory.derivatives(0.0)[1], th0, trajectory.derivatives(0.0)[1])
    meta["failure"] = meta["reason"] = None
    try:
        sim.AdvanceTo(duration)
    except EtaSolverError as err:
        meta["failure"], meta["reason"] = CONTROLLER, f"{controller} failed at t = {ctx.get_time():.3f} s: {err}"
    meta["integrator_steps"] = int(sim.get_num_steps_taken())
    n = arm.params.n
    L = {k: v.FindLog(ctx) for k, v in logs.items()}
    t = L["link_state"].sample_times()
    return t, dict(q=L["link_state"].data()[:n], theta=L["motor_state"].data()[:n],
                   u=L["applied_motor_torque"].data(), joint_torque=L["joint_torque"].data(),
                   q_desired=L["desired"].data()[:n]), meta


def _impact_pulse(impact: ImpactParams, q_pose: ArrayLike) -> _PulseMaker:
    def make(arm: ElasticJointArm) -> tuple[ForcePulse, dict[str, Any]]:
        plant = arm.plant
        ctx = plant.CreateDefaultContext()
        plant.SetPositions(ctx, arm.arm_instance, q_pose)
        fore = plant.GetBodyByName("forearm", arm.arm_instance)
        p = np.array([0.0, 0.0, -impact.point_below_elbow])
        X = plant.EvalBodyPoseInWorld(ctx, fore)
        axis = X.rotation().matrix()[:, 2]
        d = np.cross([0.0, 0.0, 1.0], axis)
        d /= np.linalg.norm(d)
        J = plant.CalcJacobianTranslationalVelocity(ctx, JacobianWrtVariable.kV, fore.body_frame(), p,
                                                    plant.world_frame(), plant.world_frame())
        M = plant.CalcMassMatrix(ctx)
        m_eff = 1.0 / float(d @ J @ np.linalg.solve(M, J.T) @ d)
        m, v = impact.mass, impact.speed
        impulse = (1 + impact.restitution) * m * m_eff / (m + m_eff) * v
        peak = np.pi * impulse / (2 * impact.duration)
        meta = dict(impact_speed=v, effective_mass=m_eff, impulse=impulse, peak_force=peak,
                    direction=d.tolist(), point_forearm=p.tolist(), impact_time=impact.time)
        return ForcePulse(fore.index(), p, d, peak, impact.time, impact.duration), meta
    return make


def _result(t: np.ndarray, d: dict[str, np.ndarray], meta: dict[str, Any], t_event: float) -> ExperimentResult:
    failure, reason = meta.pop("failure"), meta.pop("reason")
    st = float("nan") if failure else settle_time(t, d["q"] - d["q_desired"], t_event)
    return ExperimentResult(t=t, settle_time=st, peak_torque=np.max(np.abs(d["u"]), axis=1), failure=failure,
                            reason=reason, metadata=meta, **d)


def run_impact_experiment(*, controller: str, stiffness: str, duration: float = 1.5, seed: int = 0,
                          impact: ImpactParams = ImpactParams(), friction: bool = False,
                          esp_options: dict[str, Any] | None = None,
                          simulator_config: SimulatorSettings = SIMULATOR_CONFIG) -> ExperimentResult:
    """Figs. 11-13: the arm holds ``IMPACT_POSE`` and is hit on the forearm (module docstring).

    ``seed`` is accepted for the public API; the experiment is deterministic (no noise model).
    ``friction`` adds the unmodelled motor friction ``MOTOR_FRICTION`` to the plant;
    ``esp_options`` go to ``EspController`` (``make_controller``); ``simulator_config`` is the
    simulator (default ``SIMULATOR_CONFIG``).
    """
    _check(controller, stiffness, duration)
    if not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed = {seed!r} must be an integer")
    t, d, meta = _run(controller, stiffness, ConstantTrajectory(IMPACT_POSE), duration, IMPACT_POSE,
                      pulse=_impact_pulse(impact, IMPACT_POSE), friction=friction, esp_options=esp_options,
                      simulator_config=simulator_config)
    meta.update(controller=controller, stiffness=stiffness, duration=duration, seed=int(seed),
                impact=asdict(impact), settle_from="end of the impact pulse", friction=friction)
    return _result(t, d, meta, impact.time + impact.duration)


def tracking_trajectory(q0: ArrayLike = IMPACT_POSE, speeds_deg: ArrayLike = PAPER_TRACKING_SPEEDS_DEG,
                        move_time: float = 1.0, t_start: float = 0.2, pause: float = 0.4) -> SumTrajectory:
    """Out-and-back ninth-order moves whose peak joint speeds are ``speeds_deg`` (Fig. 14):
    amplitude Delta = v T 128 / 315 per joint."""
    delta = np.radians(speeds_deg) * move_time * 128.0 / 315.0
    q0 = np.asarray(q0, float)
    out = PointToPointTrajectory(q0, q0 + delta, t_start, move_time)
    back = PointToPointTrajectory(np.zeros_like(q0), -delta, t_start + move_time + pause, move_time)
    return SumTrajectory(out, back)


def run_tracking_experiment(*, controller: str, stiffness: str, duration: float = 3.0,
                            friction: bool = False, esp_options: dict[str, Any] | None = None,
                            simulator_config: SimulatorSettings = SIMULATOR_CONFIG) -> ExperimentResult:
    """Fig. 14: out-and-back moves with the paper's peak joint speeds; ``settle_time`` is
    measured from the end of the return move. Without ``friction`` the plant equals the
    controller's model and ESP tracks exactly (up to integration error)."""
    _check(controller, stiffness, duration)
    traj = tracking_trajectory()
    t, d, meta = _run(controller, stiffness, traj, duration, IMPACT_POSE, friction=friction, esp_options=esp_options,
                      simulator_config=simulator_config)
    t_end = 0.2 + 1.0 + 0.4 + 1.0
    e = d["q"] - d["q_desired"]
    meta.update(controller=controller, stiffness=stiffness, duration=duration, friction=friction,
                peak_speed_deg=np.degrees(np.max(np.abs(np.gradient(d["q_desired"], t, axis=1)), axis=1)).tolist(),
                max_error_deg=np.degrees(np.max(np.abs(e), axis=1)).tolist(),
                rms_error_deg=np.degrees(np.sqrt(np.mean(e**2, axis=1))).tolist(), settle_from="end of the return move")
    return _result(t, d, meta, t_end)


def run_disturbance_experiment(*, controller: str, stiffness: str, duration: float = 3.0,
                               push_force: float = 40.0, push_time: float = 1.0,
                               push_duration: float = 0.15, friction: bool = False,
                               esp_options: dict[str, Any] | None = None,
                               simulator_config: SimulatorSettings = SIMULATOR_CONFIG) -> ExperimentResult:
    """Fig. 15: a push on the forearm (half-sine, ``push_force`` N peak) during a slower
    out-and-back move (half the Fig. 14 speeds); ``settle_time`` from the end of the push."""
    _check(controller, stiffness, duration)
    traj = tracking_trajectory(speeds_deg=0.5 * PAPER_TRACKING_SPEEDS_DEG, move_time=1.2)

    def pulse(arm: ElasticJointArm) -> tuple[ForcePulse, dict[str, Any]]:
        fore = arm.plant.GetBodyByName("forearm", arm.arm_instance)
        return (ForcePulse(fore.index(), [0.0, 0.0, -0.2], [0.0, 1.0, 0.0], push_force, push_time, push_duration),
                dict(push_force=push_force, push_time=push_time, push_duration=push_duration))

    t, d, meta = _run(controller, stiffness, traj, duration, IMPACT_POSE, pulse=pulse, friction=friction,
                      esp_options=esp_options, simulator_config=simulator_config)
    meta.update(controller=controller, stiffness=stiffness, duration=duration, settle_from="end of the push",
                friction=friction)
    return _result(t, d, meta, push_time + push_duration)


def _check_names(owner: str, field_name: str, values: Collection[str], valid: Iterable[str]) -> None:
    if not values or any(v not in valid for v in values):
        raise ValueError(f"{owner}.{field_name} = {list(values)!r} must be a non-empty selection of {list(valid)}")


@dataclass(frozen=True)
class EspGainsScenario:
    """Figs. 5-6 (CLI ``esp-gains``): the gain maps over M in [0.01, 1.1] kg m^2 and K in
    [40, 900] Nm/rad on an ``n`` x ``n`` grid.

    Attributes:
        n: points per axis of the (M, K) grid, integer >= 5.
    """

    n: int = 60

    def __post_init__(self) -> None:
        check_fields(self)
        require_int("EspGainsScenario.n", self.n, 5)


@dataclass(frozen=True)
class EspImpactScenario:
    """Figs. 12-13 (CLI ``esp-impact``): the pendulum impact on the forearm for each controller
    and stiffness setting.

    Attributes:
        stiffnesses: the stiffness settings to run, among soft, medium, stiff (sigma 0, 5, 10 deg).
        controllers: the controllers to run, among esp, esp+, tomei.
        duration: simulated time of each run [s], > 0.
        impact: the pendulum impact.
        simulator_config: the simulator of every run.
    """

    stiffnesses: tuple[str, ...] = STIFFNESSES
    controllers: tuple[str, ...] = CONTROLLERS
    duration: float = 2.0
    impact: ImpactParams = ImpactParams()
    simulator_config: SimulatorSettings = SIMULATOR_CONFIG

    def __post_init__(self) -> None:
        check_fields(self)
        _check_names("EspImpactScenario", "stiffnesses", self.stiffnesses, STIFFNESSES)
        _check_names("EspImpactScenario", "controllers", self.controllers, CONTROLLERS)
        require_positive("EspImpactScenario.duration", self.duration)


@dataclass(frozen=True)
class EspTrackingScenario:
    """Figs. 14-15 and the quasi-rigid limit (CLI ``esp-tracking``) at one stiffness setting.

    Attributes:
        stiffness: the stiffness setting: soft, medium or stiff (sigma 0, 5, 10 deg).
        controllers: the controllers to run, among esp, esp+, tomei.
        simulator_config: the simulator of the tracking and disturbance runs (the quasi-rigid
            limit keeps its own, accuracy 1e-9).
    """

    stiffness: str = "medium"
    controllers: tuple[str, ...] = CONTROLLERS
    simulator_config: SimulatorSettings = SIMULATOR_CONFIG

    def __post_init__(self) -> None:
        check_fields(self)
        _check_names("EspTrackingScenario", "stiffness", (self.stiffness,), STIFFNESSES)
        _check_names("EspTrackingScenario", "controllers", self.controllers, CONTROLLERS)
