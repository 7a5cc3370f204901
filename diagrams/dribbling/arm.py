"""6-DoF dribbling diagrams, Sec. V-C to V-E of Haddadin et al. (T-RO 2018).

* ``simulate_dribbling_planar``: Fig. 32, the hand an ideal position/velocity source (Sec. V-C):
  ``DribblingController`` -> hand pose/velocity -> ``Ball6D`` -> contact wrench ->
  ``BallObserver3D`` -> controller. The ball starts in the y-z plane with no spin about
  other axes and the set-point is phi_B = 0, so by symmetry it stays a 3-DoF ball (y, z and
  the rotation about x), the paper's planar case.

Only force information reaches the controller: the observer sees the contact wrench and the
hand pose, never the ball state.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time as _time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.math import RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import MultibodyPlant
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, EventStatus, OutputPort
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, TrajectorySource, VectorLogSink
from pydrake.trajectories import PiecewisePolynomial

from diagrams.dribbling.replay import dribbling_arm_replay
from systems.common.failures import BALL_LOST, DRIBBLING, check_failure
from systems.common.poses import POSE_SIZE, pose_from_vector
from systems.common.progress import Progress
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.common.validation import (
    check_fields,
    require_bool,
    require_int,
    require_positive,
    require_range,
    require_vector,
)
from systems.control.impedance import CartesianImpedanceController, ImpedanceParams
from systems.dribbling.ball6d import ArmBall6D, Ball6D, Ball6DParams, cylindrical_coordinates
from systems.dribbling.contact import (
    ContactParams,
    FingerParams,
    HuntCrossleyParams,
    finger_stiffness,
    floor_with_cor_error,
)
from systems.dribbling.controller import DribblingController, DribblingControllerParams, SetpointSchedule
from systems.dribbling.energy_regulation import APEX_FEEDBACK, CorEnergyRegulator, CorRegulatorParams
from systems.dribbling.hand import HandParams
from systems.dribbling.hand_kinematics import HandKinematics
from systems.dribbling.model_errors import ModelErrors, same_geometry
from systems.dribbling.observer1d import OBSERVER_PERIOD
from systems.dribbling.observer3d import BallObserver3D, BallObserver3DParams, with_wrench_noise
from systems.dribbling.safe_hold import HOLD_REASONS, BallLossSupervisor, SafeHoldParams, safe_hold_params_for
from systems.elastic.arm import ArmParams, ElasticJointArm, lwr_arm_params
from systems.sensing import (
    AccelerationObserver,
    ContactWrenchEstimator,
    ForceSensorParams,
    SensorFaultParams,
    add_wrist_sensor,
)
from systems.sensing.sensor_faults import SensorFault, insert_sensor_fault

if TYPE_CHECKING:
    from matplotlib.figure import Figure

LOG_PERIOD = 1e-3

#: The LWR diagram's ball observer (``simulate_dribbling_arm``, ``DribbleArmScenario.arm_observer``, the fault
#: campaign's ``lwr`` loop): (64)-(65) with the horizontal Kalman update
#: (``BallObserver3DParams.lateral_update = "kalman"``) in place of the sliding mode gated at 10 N, whose weak
#: contacts lock the horizontal estimate out under the wrist-sensor noise. Measured (seed 0 unless stated, RMS
#: after 3 s; "kalman" against "sliding"): nominal 30 s 0.326 against 0.382 cm; noise x1 (0.5 N / 0.05 Nm) 30
#: s kept, 0.80 cm, against lost at 9.33 s (10 s); x1 10 s seeds 1-2 kept, 0.76 / 0.98 cm, against lost at
#: 8.28 / 4.64 s; noise x2 30 s kept, 2.15 cm, against lost at 6.22 s (10 s); x2 10 s seeds 1-2 kept, 2.18 /
#: 2.38 cm, against 5.97 / 4.69 cm. The ideal hand and the elastic arm keep the class default, the sliding
#: mode (the elastic arm loses its ball with the Kalman update: its weak contacts' (64) points carry a bias,
#: which the update's variance model does not hold).
LWR_BALL_OBSERVER = BallObserver3DParams(lateral_update="kalman")


@dataclass
class DribblingArmResult:
    """Logs of a 6-DoF dribbling run (1 ms samples).

    Attributes:
        t (N,), ball_position (N, 3) true, {W}; ball_position_estimate (N, 3) observer output
        (post-filtered), {W}; hand_pose (N, 12) p_WE + R_WE column-major; contact_wrench (N, 6)
        ball on hand, force first, {EE} (true, from the contact model); contact_flags (N, 2)
        [floor, hand]; tilts (N, 2) [beta, gamma]; ball_velocity (N, 3) true; observer_raw
        (N, 6) unfiltered observer [x, xdot]; observer_mode (N,) 0 flight, 1 contact;
        ball_quaternion (N, 4); arm_q (N, 7) link positions (full case only); ball_lost (bool): no hand contact for longer
        than two nominal cycles (the run then stops); failure: None or ``"ball_lost"``
        (``systems.common.failures``; these runs have no other way to fail) and reason (when
        the loss was detected; None on success); setpoints (N, 2) [phi_des, d_des];
        wall_time [s]; meta (dict).
    """

    t: np.ndarray
    ball_position: np.ndarray
    ball_position_estimate: np.ndarray
    hand_pose: np.ndarray
    contact_wrench: np.ndarray
    contact_flags: np.ndarray
    tilts: np.ndarray
    setpoints: np.ndarray
    ball_lost: bool
    wall_time: float
    ball_velocity: np.ndarray | None = None
    ball_quaternion: np.ndarray | None = None
    observer_raw: np.ndarray | None = None
    observer_mode: np.ndarray | None = None
    arm_q: np.ndarray | None = None
    failure: str | None = None
    reason: str | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        check_failure(self.failure, DRIBBLING)
        if self.ball_lost != (self.failure == BALL_LOST):
            raise ValueError(f"ball_lost = {self.ball_lost} contradicts failure = {self.failure!r}")

    @property
    def ball_cylindrical(self) -> np.ndarray:
        return cylindrical_coordinates(self.ball_position)

    @property
    def estimate_cylindrical(self) -> np.ndarray:
        return cylindrical_coordinates(self.ball_position_estimate)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Every array field, ``failure`` and ``reason`` ("" on success), ``ball_lost``,
        ``wall_time`` and the array-valued ``meta`` entries (prefixed ``meta_``, e.g.
        ``meta_contact_wrench_estimate`` of the arm case)."""
        arrays = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                  if isinstance(getattr(self, f.name), np.ndarray)}
        arrays.update({f"meta_{k}": v for k, v in self.meta.items() if isinstance(v, np.ndarray)})
        np.savez(path, failure=self.failure or "", reason=self.reason or "", ball_lost=self.ball_lost,
                 wall_time=self.wall_time, **arrays)


def lost_ball_monitor(ball: Ball6D | ArmBall6D, T: float, t_first_contact_max: float = 3.0,
                      check_period: float = LOG_PERIOD, hold_duration: float = 0.0
                      ) -> tuple[Callable[[Context], EventStatus], dict[str, Any]]:
    """Simulator monitor: stop when no hand contact for longer than 2 T (after a first contact),
    or ``hold_duration`` [s] after that (the arm's safe hold then runs on; ``memory["lost_time"]``
    is when the loss was detected).

    The hand-contact flag is read at the first step end at or after each multiple of
    ``check_period`` (1 ms, the log period), not after every integrator step (about 3 per ms):
    reading it costs one evaluation of the contact laws and the hand kinematics at the step's
    end state, which the next step does not reuse. A contact lasts about 0.1 s, so none is
    missed; the monitor never changes the trajectory."""
    memory: dict[str, Any] = {"last": None, "lost": False, "next": 0.0, "lost_time": None}

    def monitor(root_context):
        t = root_context.get_time()
        if memory["lost"]:
            if t >= memory["lost_time"] + hold_duration - 1e-12:
                return EventStatus.ReachedTermination(None, "ball lost: no hand contact for more than two cycles")
            return EventStatus.Succeeded()
        if t < memory["next"]:
            return EventStatus.Succeeded()
        memory["next"] = (math.floor(t / check_period + 1e-9) + 1.0) * check_period
        ctx = ball.GetMyContextFromRoot(root_context)
        if ball.GetOutputPort("contact_flags").Eval(ctx)[1] > 0.5:
            memory["last"] = t
        last = memory["last"]
        if (last is None and t > t_first_contact_max) or (last is not None and t - last > 2.0 * T):
            memory["lost"], memory["lost_time"] = True, t
            if hold_duration <= 0.0:
                return EventStatus.ReachedTermination(None, "ball lost: no hand contact for more than two cycles")
        return EventStatus.Succeeded()

    return monitor, memory


def observer_on_packet_clock(observer: BallObserver3D, latency: float) -> Diagram:
    """``observer`` on the clock of wrench packets ``latency`` [s] late: a Diagram with the
    observer's ports (the same names) in which its ``hand_pose`` and ``hand_spatial_velocity``
    pass a ``SensorFault`` of the same latency, so that each wrench packet meets the hand's pose
    and twist of its sample time (the solidification (64), the ball from the wrench (65) and the
    contact model (4) of one instant: the observer estimates the ball at t - L), and whose position
    outputs are extrapolated over the latency at the estimated velocity, x(t) = x(t - L) + L
    xdot(t - L) (``ball_state_estimate`` [x, xdot] and ``ball_position_filtered`` with
    ``ball_velocity_filtered``; the velocities and ``observer_mode`` are those of t - L, the
    extrapolation neglects the acceleration: L^2 g / 2 = 0.12 mm at 5 ms).

    Why (the LWR, wrist readings 5 ms late, their load compensated at their sample time): the
    observer took each late contact as present, its contact and release 5 ms late; at the falling
    edge the late, larger force drove the model (4) on after the release (the raw estimate 2.0-2.7
    cm and 0.14-0.26 m/s vertically off 30 ms after each release, against 0.2-0.7 cm and 0.1 m/s
    without latency), the horizontal following drifted and the contacts weakened under the
    observer's lateral threshold: lost at 6.73 s. On the packets' clock: kept 10 s (0.51 cm RMS
    after 3 s) and 30 s; at +1 ms it lost the ball at 4.13 s, which the load fix alone kept (the
    default "sliding" channel's horizontal lock-out; docs/capabilities/fault-campaign.md).

    ``latency``: in [0, ``MAX_LATENCY``], a multiple of the 1 ms packet period (``SensorFaultParams``)."""
    params = SensorFaultParams(latency=latency)
    L = float(params.latency)
    b = DiagramBuilder()
    obs = b.AddNamedSystem("ball_observer_3d", observer)
    b.ExportInput(obs.GetInputPort("contact_wrench_EE"), "contact_wrench_EE")
    for name, size in (("hand_pose", POSE_SIZE), ("hand_spatial_velocity", 6)):
        delay = b.AddNamedSystem(f"{name}_on_packet_clock", SensorFault(size, params))
        b.ExportInput(delay.get_input_port(), name)
        b.Connect(delay.GetOutputPort("faulty_signal"), obs.GetInputPort(name))
    ahead = np.block([[np.eye(3), L * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])   # [x, xdot] -> [x + L xdot, xdot]
    raw = b.AddNamedSystem("ball_state_ahead", MatrixGain(ahead))
    b.Connect(obs.GetOutputPort("ball_state_estimate"), raw.get_input_port())
    b.ExportOutput(raw.get_output_port(), "ball_state_estimate")
    mux = b.AddNamedSystem("ball_filtered_state", Multiplexer([3, 3]))
    b.Connect(obs.GetOutputPort("ball_position_filtered"), mux.get_input_port(0))
    b.Connect(obs.GetOutputPort("ball_velocity_filtered"), mux.get_input_port(1))
    pos = b.AddNamedSystem("ball_position_ahead", MatrixGain(ahead[:3]))
    b.Connect(mux.get_output_port(), pos.get_input_port())
    b.ExportOutput(pos.get_output_port(), "ball_position_filtered")
    b.ExportOutput(obs.GetOutputPort("ball_velocity_filtered"), "ball_velocity_filtered")
    b.ExportOutput(obs.GetOutputPort("observer_mode"), "observer_mode")
    diagram = b.Build()
    diagram.set_name("ball_observer_on_packet_clock")
    return diagram


def add_loss_supervisor(b: DiagramBuilder, params: SafeHoldParams, observer: BallObserver3D | Diagram,
                        setpoint_port: OutputPort) -> BallLossSupervisor:
    """A ``BallLossSupervisor`` fed by the ball observer's mode and filtered estimate and the
    set-point; returns it (its ``hold`` goes to the arm's controller)."""
    sup = b.AddNamedSystem("ball_loss_supervisor", BallLossSupervisor(params))
    b.Connect(observer.GetOutputPort("observer_mode"), sup.GetInputPort("observer_mode"))
    b.Connect(observer.GetOutputPort("ball_position_filtered"), sup.GetInputPort("ball_position_estimate"))
    b.Connect(setpoint_port, sup.GetInputPort("setpoint"))
    return sup


def add_cor_regulator(b: DiagramBuilder, observer: BallObserver3D | Diagram, hand_pose_port: OutputPort, *,
                      hand: HandParams,
                      contact_point_EE: ArrayLike, K_H: float, surface_stiffness: float | None,
                      floor: HuntCrossleyParams, desired_pose_port: OutputPort | None = None,
                      dead_band: float | None = None, reentry_start: float | None = None,
                      observer_model: BallObserver3D | None = None, apex_feedback: bool = False) -> CorEnergyRegulator:
    """A ``CorEnergyRegulator`` (``systems.dribbling.energy_regulation``) fed by the ball observer's
    raw estimate and mode and the measured hand pose ({EE}, x_EE the palm normal); the caller
    connects its ``hand_amplitude`` (and its ``hand_offset``, the catch offset, when it passes the
    commanded pose ``desired_pose_port``, from which the regulator measures the hand's lag). Its model: the observer's ball, the model ``floor``, the
    hand trajectory ``hand`` (22), the hand's contact point ``contact_point_EE`` in {EE}, the
    1-DoF map's stiffness ``K_H`` [N/m]; the ball's compression at detection is the observer's
    contact threshold over ``surface_stiffness`` (the finger's (17) at its nominal contact; None:
    a rigid plate, no compression), the detection delay the observer's pre-filter group delay 2 tau.
    ``dead_band``: the amplitude's dead band (``CorRegulatorParams.dead_band``; None: its default);
    without ``desired_pose_port`` the catch offset is off (``max_offset`` 0). ``reentry_start`` [s]: the
    re-entry to the orbit from that time on instead of the catch offset (``CorRegulatorParams.reentry``;
    the caller connects ``hand_shift``); None: off. ``observer_model``: the ``BallObserver3D`` whose
    ball, contact threshold and pre-filter the model takes when ``observer`` is a Diagram around
    one (``observer_on_packet_clock``); None: ``observer`` itself. ``apex_feedback``: the re-entry with
    the apex-energy feedback (``APEX_FEEDBACK``; needs ``reentry_start``)."""
    model = observer if observer_model is None else observer_model
    if not isinstance(model, BallObserver3D):
        raise ValueError(f"observer_model = {observer_model!r} must be the BallObserver3D that the observer "
                         f"{type(observer).__name__} wraps")
    ball = model.ball
    compression = 0.0 if surface_stiffness is None else model.params.contact_threshold / float(surface_stiffness)
    params = CorRegulatorParams(
        hand=HandParams(A=hand.A, z0=hand.z0, T=hand.T, p=hand.p), K_H=float(K_H), m_B=ball.m_B, r_B=ball.r_B,
        g=ball.g, floor=floor, contact_point_EE=tuple(float(v) for v in np.asarray(contact_point_EE, float)),
        onset_compression=compression, detection_delay=2.0 / (2.0 * math.pi * model.pre_filter_hz),
        dead_band=CorRegulatorParams.dead_band if dead_band is None else float(dead_band),
        max_offset=CorRegulatorParams.max_offset if desired_pose_port is not None else 0.0,
        reentry_start=0.0 if reentry_start is None else float(reentry_start),
        **(dict(APEX_FEEDBACK) if apex_feedback else dict(reentry=reentry_start is not None)))
    reg = b.AddNamedSystem("cor_regulator", CorEnergyRegulator(params))
    b.Connect(observer.GetOutputPort("ball_state_estimate"), reg.GetInputPort("ball_state_estimate"))
    b.Connect(observer.GetOutputPort("observer_mode"), reg.GetInputPort("observer_mode"))
    b.Connect(hand_pose_port, reg.GetInputPort("hand_pose"))
    if desired_pose_port is not None:
        b.Connect(desired_pose_port, reg.GetInputPort("desired_hand_pose"))
    return reg


def check_feedback_choice(apex_feedback: bool, cor_regulation: bool, cycle_feedback: bool, prefix: str = "") -> None:
    """The LWR's cycle feedback is one of: the apex-energy feedback (``apex_feedback``, the default; it
    contains the re-entry), the re-entry alone (``cycle_feedback`` with ``apex_feedback`` False), the COR
    regulation alone (``cor_regulation`` with ``apex_feedback`` False), none. ``ValueError`` when an
    earlier regulator is asked for with the apex-energy feedback on (it would be replaced silently)."""
    for name, on in (("cor_regulation", cor_regulation), ("cycle_feedback", cycle_feedback)):
        if on and apex_feedback:
            raise ValueError(f"{prefix}{name} = True selects that regulator without the apex-energy feedback, but "
                             f"{prefix}apex_feedback = True (the default): set {prefix}apex_feedback = False")


def safe_hold_report(t: ArrayLike, hold_state: ArrayLike, *, motor_torque: ArrayLike, joint_speed: ArrayLike,
                     hand_position: ArrayLike) -> dict:
    """The safe hold of a run from its 1 ms logs: ``onset`` [s] (None: no hold) and ``reason``
    (``HOLD_REASONS``), ``held`` [s] (logged time from the onset to the run's end), ``peak_motor_torque``
    (n, max |u| after the onset) against ``peak_motor_torque_before`` (n, before it),
    ``peak_joint_speed`` [rad/s] (n) and ``peak_hand_speed`` [m/s] after the onset (the hand's
    speed by differences of the logged position) with ``..._before`` the same before it, and
    ``final_hand_speed`` [m/s] (the last 0.1 s, mean) and ``final_joint_speed`` [rad/s] (max |qdot|
    over the last 0.1 s)."""
    t = np.asarray(t, float)
    hs = np.asarray(hold_state, float)
    on = np.where(hs[:, 0] > 0.5)[0]
    speed = np.r_[0.0, np.linalg.norm(np.diff(hand_position, axis=0), axis=1) / np.maximum(np.diff(t), 1e-12)]
    u, qd = np.abs(np.asarray(motor_torque, float)), np.abs(np.asarray(joint_speed, float))
    if on.size == 0:
        return dict(onset=None, reason=None, held=0.0, peak_motor_torque_before=u.max(axis=0).tolist(),
                    peak_hand_speed_before=float(speed.max()))
    k = int(on[0])
    onset = float(hs[k, 1])
    last = t >= t[-1] - 0.1
    before = slice(0, max(k, 1))
    return dict(onset=onset, reason=HOLD_REASONS[int(round(hs[k, 2]))],
                held=float(max(0.0, t[-1] - onset)),
                peak_motor_torque=u[k:].max(axis=0).tolist(), peak_motor_torque_before=u[before].max(axis=0).tolist(),
                peak_joint_speed=qd[k:].max(axis=0).tolist(), peak_joint_speed_before=qd[before].max(axis=0).tolist(),
                peak_hand_speed=float(speed[k:].max()), peak_hand_speed_before=float(speed[before].max()),
                final_hand_speed=float(speed[last].mean()), final_joint_speed=float(qd[last].max()))


def add_logs(b: DiagramBuilder, ports: dict[str, OutputPort]) -> dict[str, VectorLogSink]:
    """A 1 ms ``VectorLogSink`` per named output port."""
    logs = {}
    for name, port in ports.items():
        sink = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), LOG_PERIOD))
        b.Connect(port, sink.get_input_port())
        logs[name] = sink
    return logs


def check_ball_push(name: str, push: Iterable[float]) -> tuple[float, ...]:
    """A horizontal push of the ball, ``(t [s], dv_x, dv_y [m/s])`` with t >= 0 (its horizontal
    velocity in {W} changes by (dv_x, dv_y) at t), or ``()`` for none; returned as a tuple of
    floats. ``ValueError`` naming ``name`` otherwise."""
    given = tuple(push)
    if not given:
        return ()
    try:
        values = np.asarray(given, float)
    except (TypeError, ValueError):
        values = np.full(1, np.nan)
    if values.shape != (3,) or not np.all(np.isfinite(values)) or values[0] < 0:
        raise ValueError(f"{name} = {given!r} must be (t >= 0, dv_x, dv_y) (finite, s and m/s) or () for none")
    return tuple(float(v) for v in values)


def push_ball(ball_sys: Ball6D | ArmBall6D, root_context: Context, dv_xy: ArrayLike) -> None:
    """Add ``dv_xy`` (2) [m/s] to the horizontal velocity of ``ball_sys`` (a ``Ball6D``) in the
    root context: an impulsive horizontal push, everything else of the ball state kept."""
    bc = ball_sys.GetMyMutableContextFromRoot(root_context)
    x = bc.get_continuous_state_vector().CopyToVector()
    x[7:9] += np.asarray(dv_xy, float)
    bc.SetContinuousState(x)


def advance_with_push(sim: Simulator, ball_sys: Ball6D | ArmBall6D, duration: float, push: Iterable[float] = (), *,
                      pieces: Iterable[float] = (), on_piece: Callable[[float], object] | None = None
                      ) -> SimulatorStatus:
    """``sim.AdvanceTo(duration)`` through the times ``pieces`` (< duration) and the push time,
    applying ``push`` = (t, dv_x, dv_y) (``check_ball_push``) to ``ball_sys`` at t when t <
    duration; ``on_piece(t)`` after each piece. Stops at a termination (the monitor) and returns
    the last ``SimulatorStatus``. The push time is an extra integrator step end."""
    kick = check_ball_push("ball_push", push)
    ends = {float(t) for t in pieces if t < duration} | {float(duration)}
    if kick and kick[0] < duration:
        ends.add(kick[0])
    status = None
    for t_end in sorted(ends):
        status = sim.AdvanceTo(t_end)
        if on_piece is not None:
            on_piece(sim.get_context().get_time())
        if status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            break
        if kick and t_end == kick[0]:
            push_ball(ball_sys, sim.get_mutable_context(), kick[1:3])
    return status


def ball_disturbances(contact: ContactParams, ball: Ball6DParams, ball_push: Iterable[float] = (), ball_cor_error: float = 0.0,
                      prefix: str = "") -> tuple[tuple[float, ...], ContactParams]:
    """The checked push (``check_ball_push``) and the true ball's contact laws: ``contact`` with
    the floor restitution for ``ball`` off by ``ball_cor_error`` (``floor_with_cor_error``).
    ``prefix`` prefixes the names in the errors (e.g. ``"DribbleArmScenario."``)."""
    push = check_ball_push(f"{prefix}ball_push", ball_push)
    floor = floor_with_cor_error(contact.floor, ball_cor_error, m_B=ball.m_B, g=ball.g, name=f"{prefix}ball_cor_error")
    return push, contact if floor is contact.floor else dataclasses.replace(contact, floor=floor)


def _run(sim, ball_sys, ctrl_params, duration, progress=False, push=(), hold_duration=0.0):
    """Advance with the lost-ball monitor (and the ``push`` of ``advance_with_push``); returns
    (wall time [s], ball_lost). With ``progress`` the run advances in 0.5 s pieces and reports
    each (the piece ends are extra integrator step ends, so the trajectory differs from an
    uninterrupted run at round-off level)."""
    hand = ctrl_params.hand
    monitor, memory = lost_ball_monitor(ball_sys, hand.T, t_first_contact_max=hand.ramp_duration + 3 * hand.T,
                                        hold_duration=hold_duration)
    sim.set_monitor(monitor)
    wall = _time.perf_counter()
    if progress:
        bar = Progress(duration, "dribbling arm, simulated", unit=" s")
        status = advance_with_push(sim, ball_sys, duration, push, pieces=np.arange(0.5, duration, 0.5),
                                   on_piece=bar.update)
        bar.close()
    else:
        status = advance_with_push(sim, ball_sys, duration, push)
    wall = _time.perf_counter() - wall
    lost = memory["lost"] or status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition
    lost_time = memory["lost_time"] if memory["lost_time"] is not None else sim.get_context().get_time()
    return wall, bool(lost), float(lost_time)


def _result(logs, root, sim, wall, lost, lost_time=None, **meta) -> DribblingArmResult:
    """The common result fields from the logs ``ball, est, raw, mode, pose, wrench, flags, tilts, sp``."""
    def data(name):
        return logs[name].FindLog(root).data().T

    ball_log = data("ball")
    meta.update(simulated=float(root.get_time()), steps=sim.get_num_steps_taken(),
                derivative_evaluations=sim.get_integrator().get_num_derivative_evaluations())
    return DribblingArmResult(
        t=logs["ball"].FindLog(root).sample_times(), ball_position=ball_log[:, :3],
        ball_position_estimate=data("est"), hand_pose=data("pose"), contact_wrench=data("wrench"),
        contact_flags=data("flags"), tilts=data("tilts"), setpoints=data("sp"), ball_lost=lost, wall_time=wall,
        ball_velocity=ball_log[:, 7:10], ball_quaternion=ball_log[:, 3:7], observer_raw=data("raw"),
        observer_mode=data("mode")[:, 0], arm_q=data("x")[:, :7] if "x" in logs else None,
        failure=BALL_LOST if lost else None,
        reason=f"no hand contact for more than two cycles (detected at t = "
               f"{root.get_time() if lost_time is None else lost_time:.3f} s)" if lost else None,
        meta=meta)


def connect_ball_feedback(b: DiagramBuilder, feedback: str, obs: BallObserver3D | Diagram, ball_sys: Ball6D | ArmBall6D,
                          ctrl: DribblingController) -> None:
    """Observer estimate -> controller, or (ablation ``feedback="truth"``) the true ball state."""
    if feedback == "observer":
        b.Connect(obs.GetOutputPort("ball_position_filtered"), ctrl.GetInputPort("ball_position_estimate"))
        b.Connect(obs.GetOutputPort("ball_velocity_filtered"), ctrl.GetInputPort("ball_velocity_estimate"))
        return
    sel_p = np.zeros((3, 13))
    sel_p[:, 0:3] = np.eye(3)
    sel_v = np.zeros((3, 13))
    sel_v[:, 7:10] = np.eye(3)
    gp = b.AddNamedSystem("true_position", MatrixGain(sel_p))
    gv = b.AddNamedSystem("true_velocity", MatrixGain(sel_v))
    b.Connect(ball_sys.GetOutputPort("ball_state"), gp.get_input_port())
    b.Connect(ball_sys.GetOutputPort("ball_state"), gv.get_input_port())
    b.Connect(gp.get_output_port(), ctrl.GetInputPort("ball_position_estimate"))
    b.Connect(gv.get_output_port(), ctrl.GetInputPort("ball_velocity_estimate"))


#: The simulator of the 6-DoF dribbling runs: Runge-Kutta 3, error controlled at accuracy 1e-4,
#: steps of at most 1 ms (the controllers' period).
SIMULATOR_CONFIG = SimulatorSettings(accuracy=1e-4, max_step_size=1e-3)


#: How far [m] a missed contact lifts the ideal hand above its command (``missed_contacts``):
#: more than the ball's apex rises above the hand's low point, so the ball cannot reach it.
MISSED_CONTACT_LIFT = 0.5


def _lift_hand(b, pose_port, starts, period):
    """The hand pose ``pose_port`` (12: p_WE, R_WE) with p_WE raised by ``MISSED_CONTACT_LIFT`` on
    [t, t + period) for each t of ``starts``: a zero-order-hold offset (a function of time)
    added to the pose."""
    starts = np.sort(np.asarray(starts, float))
    breaks, values = [0.0], [0.0]
    for t in starts:
        breaks += [float(t), float(t) + period]
        values += [MISSED_CONTACT_LIFT, 0.0]
    breaks.append(breaks[-1] + 1.0)
    if np.any(np.diff(breaks) <= 0):
        raise ValueError(f"missed_contacts = {starts.tolist()!r} must lie at least one hand period "
                         f"({period:g} s) apart and after t = 0")
    offsets = np.zeros((POSE_SIZE, len(breaks)))
    offsets[2, :-1] = values
    src = b.AddNamedSystem("missed_contact_lift", TrajectorySource(PiecewisePolynomial.ZeroOrderHold(breaks, offsets)))
    add = b.AddNamedSystem("lifted_hand_pose", Adder(2, POSE_SIZE))
    b.Connect(pose_port, add.get_input_port(0))
    b.Connect(src.get_output_port(), add.get_input_port(1))
    return add.get_output_port()


def simulate_dribbling_planar(*, duration: float = 10.0, setpoints: Iterable[Sequence[float]] | None = None, seed: int = 0,
                              ball: Ball6DParams | None = None, contact: ContactParams | None = None,
                              controller: DribblingControllerParams | None = None,
                              observer: BallObserver3DParams | None = None,
                              ball_start: ArrayLike = (0.0, 0.65, 0.45), ball_start_velocity: ArrayLike = (0.0, 0.0, 3.5),
                              estimate_error: ArrayLike = (0.0, -0.03, 0.05), feedback: str = "observer",
                              simulator_config: SimulatorSettings = SIMULATOR_CONFIG,
                              progress: bool = False, ball_push: Iterable[float] = (), ball_cor_error: float = 0.0,
                              sensor_fault: SensorFaultParams | None = None, model_errors: ModelErrors | None = None,
                              missed_contacts: tuple[float, ...] = ()) -> DribblingArmResult:
    """Fig. 32: dribbling with the hand as an ideal position/velocity source (Sec. V-C).

    The ball is released below the hand at ``ball_start`` (world, in the y-z plane) with
    ``ball_start_velocity``; the observer starts with ``estimate_error`` on the position.
    ``setpoints``: optional schedule [(t, phi_des, d_des), ...]. ``seed`` is unused here
    (no noise in the ideal case) and kept for the common signature. ``feedback="truth"``
    feeds the true ball position/velocity to the controller instead of the observer's
    estimate (an ablation; the observer still runs and is logged). ``ball_push`` and
    ``ball_cor_error``: the disturbances of ``simulate_dribbling_arm``.

    Faults (the fault campaign, ``diagrams.dribbling.faults``): ``sensor_fault`` puts a
    ``SensorFault`` (dropouts, latency, bias, noise; force first, N and Nm) between the contact
    wrench and the observer; its noise is stated to the observer (``with_wrench_noise``: the
    pre-filter follows it unless ``observer`` states a noise). ``model_errors``: the simulated ball and finger differ from the
    model (``ModelErrors``; the observer and the controller keep ``ball`` and
    ``controller.finger``, ``contact.finger`` must have the controller's geometry and may differ
    in its stiffness). ``missed_contacts``: start times [s] of windows of one hand period in
    which the hand is lifted ``MISSED_CONTACT_LIFT`` above its command, so it skips that
    period's contact (the hand's pose seen by the observer is the lifted one: the hand really
    was there).
    """
    if feedback not in ("observer", "truth"):
        raise ValueError(f"feedback = {feedback!r} must be 'observer' or 'truth'")
    require_positive("duration", duration)
    ball = Ball6DParams() if ball is None else ball
    contact = ContactParams() if contact is None else contact
    ctrl_params = DribblingControllerParams(finger=contact.finger) if controller is None else controller
    errors = ModelErrors() if model_errors is None else model_errors
    if not isinstance(errors, ModelErrors):
        raise ValueError(f"model_errors = {model_errors!r} must be a ModelErrors or None")
    if not same_geometry(ctrl_params.finger, contact.finger):
        raise ValueError("controller.finger must equal contact.finger but for the stiffness E (one hand geometry)")
    start = np.asarray(ball_start, float)
    if start.shape != (3,) or start[2] < ball.r_B:
        raise ValueError(f"ball_start = {ball_start!r} must be 3 values with z >= r_B = {ball.r_B}")
    misses = require_vector("missed_contacts", missed_contacts, None, 0.0, None)
    true_ball = errors.ball6d(ball)
    push, true_contact = ball_disturbances(contact, true_ball, ball_push, ball_cor_error)
    true_contact = dataclasses.replace(true_contact, finger=errors.finger(contact.finger))
    b = DiagramBuilder()
    ball_sys = b.AddNamedSystem("ball", Ball6D(true_ball, true_contact))
    if sensor_fault is not None and np.any(np.asarray(sensor_fault.noise_std, float) > 0):
        # the fault's noise is the wrench noise this scenario states: the pre-filter follows it
        std = np.broadcast_to(np.asarray(sensor_fault.noise_std, float), (6,))
        observer = with_wrench_noise(observer, (float(std[:3].max()), float(std[3:].max())))
    obs = b.AddNamedSystem("observer", BallObserver3D(ball, ctrl_params.finger, observer,
                                                      initial_estimate=(start + np.asarray(estimate_error, float),
                                                                        ball_start_velocity)))
    ctrl = b.AddNamedSystem("controller", DribblingController(ctrl_params))
    pose_port = ctrl.GetOutputPort("desired_hand_pose")
    if misses.size:   # the hand lifted for one period from each start time (it skips a contact)
        pose_port = _lift_hand(b, pose_port, misses, ctrl_params.hand.T)
    b.Connect(pose_port, ball_sys.GetInputPort("hand_pose"))
    b.Connect(ctrl.GetOutputPort("desired_hand_velocity"), ball_sys.GetInputPort("hand_spatial_velocity"))
    wrench_port = ball_sys.GetOutputPort("contact_wrench_EE")
    wrench_port = insert_sensor_fault(b, wrench_port, sensor_fault, "wrench_fault")
    b.Connect(wrench_port, obs.GetInputPort("contact_wrench_EE"))
    b.Connect(pose_port, obs.GetInputPort("hand_pose"))
    b.Connect(ctrl.GetOutputPort("desired_hand_velocity"), obs.GetInputPort("hand_spatial_velocity"))
    connect_ball_feedback(b, feedback, obs, ball_sys, ctrl)
    sp = b.AddNamedSystem("setpoints", SetpointSchedule(
        setpoints if setpoints is not None else [(0.0, ctrl_params.phi_des, ctrl_params.d_des)]))
    b.Connect(sp.get_output_port(), ctrl.GetInputPort("setpoint"))
    logs = add_logs(b, {"ball": ball_sys.GetOutputPort("ball_state"),
                         "est": obs.GetOutputPort("ball_position_filtered"),
                         "raw": obs.GetOutputPort("ball_state_estimate"),
                         "mode": obs.GetOutputPort("observer_mode"),
                         "pose": pose_port,
                         "vel": ctrl.GetOutputPort("desired_hand_velocity"),
                         "wrench": ball_sys.GetOutputPort("contact_wrench_EE"),
                         "flags": ball_sys.GetOutputPort("contact_flags"),
                         "tilts": ctrl.GetOutputPort("tilts"),
                         "sp": sp.get_output_port()})
    diagram = b.Build()
    sim = make_simulator(diagram, simulator_config)
    root = sim.get_mutable_context()
    ball_sys.set_ball_state(ball_sys.GetMyMutableContextFromRoot(root), start, velocity=ball_start_velocity)
    wall, lost, lost_time = _run(sim, ball_sys, ctrl_params, duration, progress, push)
    return _result(logs, root, sim, wall, lost, lost_time, case="planar", duration=duration, seed=seed,
                   ball_push=push, ball_cor_error=float(ball_cor_error),
                   hand_spatial_velocity=logs["vel"].FindLog(root).data().T, observer_pre_filter_hz=obs.pre_filter_hz)


def hand_contact_point_height(result: DribblingArmResult, finger: FingerParams | None = None) -> np.ndarray:
    """Height of the intended contact point (delta_x, 0, Delta_H) of {EE} in {W} (the finger
    plane's height above the ball), from the logged hand pose."""
    fp = FingerParams() if finger is None else finger
    R = result.hand_pose[:, 3:12].reshape(-1, 3, 3, order="F")
    return result.hand_pose[:, 2] + R[:, 2, :] @ np.array([fp.delta_x, 0.0, fp.Delta_H])


#: The per-cycle metrics of ``cycle_metrics``.
CYCLE_METRICS = ("apex", "peak_force", "d_B", "phi_B")


def cycle_metrics(result: Any, *, after: float = 3.0) -> dict[str, np.ndarray]:
    """Per-cycle metrics of a dribbling run after ``after`` seconds, a cycle running from one
    onset of hand contact to the next: ``apex`` [m] (highest ball centre), ``peak_force`` [N]
    (largest |contact force| on the hand), ``d_B`` [m] and ``phi_B`` [rad] (means of (5) over
    the cycle, phi_B the circular mean), each an array with one value per whole cycle (empty
    when the run has fewer than two onsets after ``after``), plus ``onsets`` [s]. ``result``: a
    ``DribblingArmResult`` or anything with its ``t``, ``ball_position``, ``contact_wrench`` and
    ``contact_flags``.

    The closed loop amplifies round-off (a change of summation order moves the ball by 1e-4 m
    within 3 s), so two runs are compared by these distributions, not sample by sample
    (``benchmarks/dribbling_arm_spread.py``)."""
    t = result.t
    onset = np.where(np.diff(result.contact_flags[:, 1]) > 0.5)[0] + 1
    onset = onset[t[onset] >= after]
    spans = list(zip(onset[:-1], onset[1:]))
    F = np.linalg.norm(result.contact_wrench[:, :3], axis=1)
    cyl = cylindrical_coordinates(result.ball_position)
    out = {"onsets": t[onset]}
    out["apex"] = np.array([result.ball_position[a:b, 2].max() for a, b in spans])
    out["peak_force"] = np.array([F[a:b].max() for a, b in spans])
    out["d_B"] = np.array([cyl[a:b, 1].mean() for a, b in spans])
    out["phi_B"] = np.array([np.angle(np.exp(1j * cyl[a:b, 0]).mean()) for a, b in spans])   # circular mean
    return out


def observer_errors(result: DribblingArmResult, *, after: float = 1.0) -> dict:
    """Errors of the observer against the truth after ``after`` seconds [m].

    ``raw_contact``: max |raw estimate - truth| over samples in hand contact; ``raw_all``: max
    over all samples; ``filtered_rms``: RMS of the post-filtered estimate. The raw estimate
    written by the update at t_{k-1} is the prediction for t_k, and a 1 ms log at t_k records the
    discrete state before the update at t_k (Drake publishes before the discrete update at the
    same time): sample k of the log is compared with the truth at t_k.
    """
    if result.observer_raw is None:
        raise ValueError("result.observer_raw = None: observer_errors needs the run's unfiltered observer log")
    t = result.t
    sel = t >= after
    err = np.linalg.norm(result.observer_raw[:, :3] - result.ball_position, axis=1)
    contact = result.contact_flags[:, 1] > 0.5
    filt = np.linalg.norm(result.ball_position_estimate - result.ball_position, axis=1)[t >= after]
    return dict(raw_contact=float(err[sel & contact].max()) if np.any(sel & contact) else float("nan"),
                raw_all=float(err[sel].max()) if np.any(sel) else float("nan"),
                filtered_rms=float(np.sqrt(np.mean(filt ** 2))) if filt.size else float("nan"))


#: A phi_B panel whose curves all stay within this [deg] of zero is left out of ``plot_dribbling``.
FLAT_PHI_DEG = 1e-3


def plot_dribbling(result: DribblingArmResult, path: str | os.PathLike[str] | None = None, *, title: str = "",
                   forces: bool = False) -> Figure:
    """Figs. 32-35: d_B, phi_B and z_B of the ball (true, observed, set-point) and the hand;
    with ``forces`` a fourth panel of the contact force in {EE} (Fig. 34). When phi_B, its
    estimate and its set-point all stay within ``FLAT_PHI_DEG`` of zero (the planar case) the
    phi_B panel is left out and the d_B panel says so."""
    import matplotlib.pyplot as plt

    t = result.t
    cyl, cyl_hat = result.ball_cylindrical, result.estimate_cylindrical
    phis = [np.degrees(cyl[:, 0]), np.degrees(cyl_hat[:, 0]), np.degrees(result.setpoints[:, 0])]
    phi_peak = max(float(np.max(np.abs(p))) for p in phis)
    show_phi = phi_peak >= FLAT_PHI_DEG
    n = 2 + show_phi + bool(forces)
    fig, ax = plt.subplots(n, 1, figsize=(11, 2.3 * n + 0.3), sharex=True)
    ax_d, ax_z = ax[0], ax[1 + show_phi]
    ax_d.plot(t, cyl[:, 1], label="ball d_B")
    ax_d.plot(t, cyl_hat[:, 1], "--", label="observer")
    ax_d.plot(t, result.setpoints[:, 1], "k:", label="set-point")
    ax_d.plot(t, np.hypot(result.hand_pose[:, 0], result.hand_pose[:, 1]), alpha=0.6, label="hand {EE} origin")
    ax_d.set_ylabel("d_B [m]")
    if show_phi:
        ax[1].plot(t, phis[0], label="ball phi_B")
        ax[1].plot(t, phis[1], "--", label="observer")
        ax[1].plot(t, phis[2], "k:", label="set-point")
        ax[1].set_ylabel("phi_B [deg]")
    else:
        ax_d.set_title(f"phi_B (ball, estimate, set-point) stays 0 (max |phi_B| = {phi_peak:.1g} deg): no panel for it",
                       fontsize=8, loc="right")
    ax_z.plot(t, cyl[:, 2], label="ball z_B")
    ax_z.plot(t, cyl_hat[:, 2], "--", label="observer")
    ax_z.plot(t, hand_contact_point_height(result), alpha=0.6, label="finger contact point")
    ax_z.set_ylabel("z [m]")
    if forces:
        for i, lab in enumerate("xyz"):
            ax[-1].plot(t, result.contact_wrench[:, i], label=f"F_{lab} (EE)")
        ax[-1].set_ylabel("contact force [N]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)   # outside: no data hidden
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title or f"dribbling ({result.meta.get('case', '')})" + (" - ball lost" if result.ball_lost else ""))
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


# ==== full case: flexible-joint arm + impedance control (Sec. V-D, Figs. 33-35) ============
#: Nominal arm posture [rad], the IK seed and the posture cost's centre: joint 1 turned towards
#: +y (phi = 0), the upper arm horizontal (q2), the forearm down (q4), the palm down
#: (q2 + q4 + q6 = pi), i.e. the planar solution for the hand at d = 0.37 m, z = 0.63 m. The paper
#: shows no joint values.
NOMINAL_POSTURE = (np.pi / 2, 1.555, 0.0, 1.663, 0.0, -0.077, 0.0)


def hand_inverse_kinematics(plant: MultibodyPlant, p_WE: ArrayLike, R_WE: ArrayLike, *,
                            q_nominal: ArrayLike = NOMINAL_POSTURE, tol: float = 1e-6) -> np.ndarray:
    """Arm configuration q with the hand frame at (p_WE, R_WE): Drake's InverseKinematics with
    exact position/orientation constraints (tolerance ``tol``) and the cost |q - q_nominal|^2
    (the 7th DoF). ``ValueError`` with the solver status when no solution is found."""
    ctx = plant.CreateDefaultContext()
    ik = InverseKinematics(plant, ctx)
    hand = plant.GetFrameByName("hand")
    ik.AddPositionConstraint(hand, np.zeros(3), plant.world_frame(), np.asarray(p_WE) - tol, np.asarray(p_WE) + tol)
    ik.AddOrientationConstraint(hand, RotationMatrix(), plant.world_frame(), RotationMatrix(np.asarray(R_WE)), tol)
    q = ik.q()
    qn = np.asarray(q_nominal, float)
    ik.prog().AddQuadraticErrorCost(np.eye(qn.size), qn, q)
    rng = np.random.default_rng(0)
    seeds = [qn] + [qn + rng.uniform(-0.6, 0.6, qn.size) for _ in range(15)]
    best = None
    for seed in seeds:  # multistart: the nonlinear constraints need a seed in the right basin
        res = Solve(ik.prog(), seed)
        if res.is_success() and (best is None or res.get_optimal_cost() < best.get_optimal_cost()):
            best = res
    if best is None:
        raise ValueError(f"hand pose p_WE = {np.round(np.asarray(p_WE, float), 4).tolist()} is not reachable "
                         f"(IK from {len(seeds)} seeds: {res.get_solution_result()})")
    return best.GetSolution(q)


def simulate_dribbling_arm(*, duration: float, setpoints: Iterable[Sequence[float]] | None = None, seed: int = 0,
                           ball: Ball6DParams | None = None, contact: ContactParams | None = None,
                           controller: DribblingControllerParams | None = None,
                           observer: BallObserver3DParams | None = None,
                           impedance: ImpedanceParams | None = None, arm: ArmParams | None = None,
                           k_O: float = 50.0, compensate_external_torque: bool = True,
                           sensor_noise: ArrayLike = (0.0, 0.0), ball_start: ArrayLike = (0.0, 0.65, 0.45),
                           ball_start_velocity: ArrayLike = (0.0, 0.0, 3.5),
                           estimate_error: ArrayLike = (0.0, -0.03, 0.05),
                           acceleration_feedforward: bool = True, feedback: str = "observer",
                           simulator_config: SimulatorSettings = SIMULATOR_CONFIG,
                           html: str | os.PathLike[str] | None = None, progress: bool = False,
                           ball_push: Iterable[float] = (), ball_cor_error: float = 0.0,
                           safe_hold: SafeHoldParams | None = None, hold_duration: float = 0.0,
                           sensor_fault: SensorFaultParams | None = None,
                           model_errors: ModelErrors | None = None, cor_regulation: bool = False,
                           cycle_feedback: bool = False, time_stamped_wrench: bool = True,
                           apex_feedback: bool = True) -> DribblingArmResult:
    """Figs. 33-35: blind 6-DoF dribbling with the flexible-joint 7-DoF arm (Sec. V-D).

    Diagram (Fig. 24 with the robot of Sec. II-B4 and IV-F):
    ``ElasticJointArm(lwr_arm_params())`` (18)-(20) with joint damping and motor friction ->
    ``ArmBall6D`` (hand kinematics from the plant state, contact force applied to the plant's
    ``hand`` body) ->
    plant weld reaction -> ``WristForceTorqueSensor`` (500 Hz lag, optional noise) ->
    ``ContactWrenchEstimator`` (79)-(83) with ``AccelerationObserver`` (66), (76) (k_O, optional
    tau_ext compensation (83)) -> ``BallObserver3D`` (64)-(65) (horizontally a Kalman update) ->
    ``DribblingController`` (84)-(87) -> ``CartesianImpedanceController`` (88) at 1 kHz -> motors.
    ``observer``: None (default) is ``LWR_BALL_OBSERVER``, the horizontal Kalman update.
    Only the estimated contact wrench and the arm's own kinematics reach the observer and the
    controller; no ball state does.

    The ball starts at ``ball_start`` with ``ball_start_velocity`` (thrown up into the hand, as in
    the 1-DoF Fig. 20 scenario); the observer starts with ``estimate_error``; the arm starts at
    rest in static equilibrium at the IK solution of the controller's first set-point.
    ``setpoints``: optional schedule [(t, phi_des, d_des), ...] (Fig. 35). ``sensor_noise``:
    (force std [N], torque std [Nm]) per axis of the wrist sensor (white, 1 kHz), seeded by
    ``seed``; the ball observer's wrench pre-filter follows it (``with_wrench_noise``: the
    sensor's noise model becomes the observer's ``wrench_noise`` unless ``observer`` states one).
    ``acceleration_feedforward``: feed the vertical acceleration of (84) forward through the
    impedance controller's ``desired_acceleration`` input (see ``CartesianImpedanceController``;
    without it (88) cannot follow the fast half-wave). ``html``: path of a
    Meshcat replay to write (needs Meshcat's local server). Returns ``DribblingArmResult`` with
    ``contact_wrench`` the true wrench on the hand, ``meta["contact_wrench_estimate"]`` the
    estimator's, and ``arm_q``. The run stops early with ``ball_lost`` when the hand has no
    contact for more than two nominal cycles.

    Disturbances of the true ball (the controller, the observer and the plan keep the nominal
    model): ``ball_push`` = (t [s], dv_x, dv_y [m/s]) changes the ball's horizontal velocity in
    {W} by (dv_x, dv_y) at t (``()``: none); ``ball_cor_error`` is the relative error of the
    floor's restitution at ``COR_REFERENCE_SPEED`` (-0.1: the ball bounces with 0.9 of the
    nominal COR; ``floor_with_cor_error``). Both as in ``ElasticArmDribbleParams``.

    Losing gracefully (``systems.dribbling.safe_hold``): a ``BallLossSupervisor`` (``safe_hold``,
    default ``safe_hold_params_for(controller.hand)``) decides from the observer's contact mode
    and estimate that the ball is lost (no estimated contact for two cycles, or the estimate out
    of reach) and the dribbling controller stops the hand and holds it. ``hold_duration`` [s]:
    the run goes on this long after the (true) loss is detected, so the hold is simulated
    (0: it stops there). ``meta["safe_hold"]`` reports the hold (``safe_hold_report``).

    Faults (``diagrams.dribbling.faults``): ``sensor_fault`` puts a ``SensorFault`` (dropouts,
    latency, bias, noise; force first, N and Nm) between the wrist sensor and the wrench
    estimator; with ``time_stamped_wrench`` (default) the estimator reads the packets' sample
    times (``SensorFault``'s ``sample_time``) and compensates each reading with the hand's load
    (81) of its sample time (it keeps the stated latency's link states and accelerations,
    ``ContactWrenchEstimator(max_sample_delay=)``; a held reading keeps its own), and with a
    latency the ball observer runs on the late readings' clock (``observer_on_packet_clock``: the
    hand pose it pairs with a reading is that of its sample time, its estimate is extrapolated
    over the latency); False: the present load and the observer as without faults (the former
    readers: 5 ms late, the load's change put 20.7 N RMS of error on the contact force and the
    ball was lost at 1.57 s); ``model_errors`` (``ModelErrors``): the simulated ball, finger and motor torque
    limits differ from the model (the observer, the controllers and the IK keep ``ball``,
    ``controller.finger`` and ``arm``; ``contact.finger`` may differ from the controller's in
    its stiffness only).

    ``cor_regulation``: the vertical energy regulation (``add_cor_regulator``): the floor's COR
    identified per cycle from the observer, the amplitude of (84) corrected from the 1-DoF cycle
    map outside the identification's dead band, and the catch offset that lowers the hand when
    the predicted next apex lies below its measured reach (``systems.dribbling.energy_regulation``);
    ``meta["cor_estimate"]`` (N, 3), ``meta["hand_amplitude"]`` (N, 2) and ``meta["hand_offset"]``
    (N, 2) log it. Off by default (it needs ``apex_feedback=False``; both False: the fixed amplitude of
    ``controller.hand``): measured
    (10 s, seed 0), it keeps the ball neither under a COR error of -10 % (lost at 2.06 s instead
    of 2.03 s without it) nor of +10 % (3.70 s instead of 3.73 s); with the sliding-mode
    channel 2.06 s (1.57 s) and 3.22 s (3.22 s), the nominal run unchanged (the figures and the
    why in ``systems.dribbling.energy_regulation``).

    ``cycle_feedback``: the cycle-to-cycle re-entry to the 1-DoF orbit (``systems.dribbling.cycle.reentry``)
    through the same regulator (with its COR identification and amplitude correction; the re-entry
    replaces the catch offset): after each release from the end of the ramp-in on, the hand's
    trajectory (84) is shifted in time and height so that its next contact is the orbit's;
    ``meta["hand_shift"]`` (N, 6) logs the shift [tau, taudot, tauddot, dz, dzdot, dzddot]. Alone (with
    ``apex_feedback=False``) at half height gain beyond a 3 cm dead zone; measured (10 s, seed 0) it adds the floor COR +10 % to the fault campaign's first
    levels kept but loses the torque limit -20 % (at most 9 of the 12, as without it), and the
    nominal estimate RMS after 3 s rises from 0.34 to 0.51 cm (with the sliding-mode channel 9/12
    against 5/12, 0.40 -> 2.3 cm; docs/capabilities/fault-campaign.md).

    ``apex_feedback`` (default True): the apex-energy feedback
    (``systems.dribbling.cycle.reentry.apex_energy_command``) through the same regulator, with the
    re-entry: after each release from the end of the ramp-in on, integral action of the amplitude of
    (84) (0.8-1.3 A_nom) on the error of the ball's next apex, predicted from the observer's release
    estimate, to the model orbit's; the re-entry's clock shift at full gain, its height shift only
    beyond 10 cm (``systems.dribbling.energy_regulation.APEX_FEEDBACK``); the COR identification
    only for the prediction. ``meta["apex_error"]`` (N, 2) logs [eps, I], and ``hand_amplitude``,
    ``hand_shift``, ``cor_estimate`` as above. Measured (10 s, seed 0): the fault campaign's first
    levels 11 of 12 kept (all but the floor COR -10 %; without it 9 of 12), the nominal estimate RMS
    after 3 s 0.31 cm (0.34 cm without it; docs/capabilities/fault-campaign.md). False with
    ``cor_regulation`` and ``cycle_feedback`` False: the open-loop hand trajectory (84).
    """
    require_positive("duration", duration)
    if feedback not in ("observer", "truth"):
        raise ValueError(f"feedback = {feedback!r} must be 'observer' or 'truth'")
    ball = Ball6DParams() if ball is None else ball
    contact = ContactParams() if contact is None else contact
    observer = LWR_BALL_OBSERVER if observer is None else observer
    if not isinstance(observer, BallObserver3DParams):
        raise ValueError(f"observer = {observer!r} must be a BallObserver3DParams or None (LWR_BALL_OBSERVER)")
    ctrl_params = DribblingControllerParams(finger=contact.finger) if controller is None else controller
    if not same_geometry(ctrl_params.finger, contact.finger):
        raise ValueError("controller.finger must equal contact.finger but for the stiffness E (one hand geometry)")
    errors = ModelErrors() if model_errors is None else model_errors
    if not isinstance(errors, ModelErrors):
        raise ValueError(f"model_errors = {model_errors!r} must be a ModelErrors or None")
    arm_params = lwr_arm_params() if arm is None else arm
    if not isinstance(arm_params, ArmParams):
        raise ValueError(f"arm = {arm!r} must be an ArmParams (e.g. lwr_arm_params())")
    imp_params = ImpedanceParams() if impedance is None else impedance
    if not isinstance(imp_params, ImpedanceParams):
        raise ValueError(f"impedance = {impedance!r} must be an ImpedanceParams")
    noise = np.asarray(sensor_noise, float)
    if noise.shape != (2,) or np.any(~np.isfinite(noise)) or np.any(noise < 0):
        raise ValueError(f"sensor_noise = {sensor_noise!r} must be (force std >= 0, torque std >= 0)")
    start = np.asarray(ball_start, float)
    if start.shape != (3,) or start[2] < ball.r_B:
        raise ValueError(f"ball_start = {ball_start!r} must be 3 values with z >= r_B = {ball.r_B}")
    est0 = start + np.asarray(estimate_error, float)
    push, true_contact = ball_disturbances(contact, errors.ball6d(ball), ball_push, ball_cor_error)
    true_contact = dataclasses.replace(true_contact, finger=errors.finger(contact.finger))
    require_range("hold_duration", hold_duration, 0.0, None)
    require_bool("time_stamped_wrench", time_stamped_wrench)
    check_feedback_choice(require_bool("apex_feedback", apex_feedback), cor_regulation, cycle_feedback)
    cycle_feedback = cycle_feedback or apex_feedback
    hold_params = safe_hold_params_for(ctrl_params.hand) if safe_hold is None else safe_hold
    if not isinstance(hold_params, SafeHoldParams):
        raise ValueError(f"safe_hold = {safe_hold!r} must be a SafeHoldParams")

    b = DiagramBuilder()
    arm_sys = ElasticJointArm(errors.arm(arm_params), builder=b)   # the true motors' torque limits
    plant = arm_sys.plant
    hand = plant.GetBodyByName("hand")
    kin = b.AddNamedSystem("hand_kinematics", HandKinematics(plant, hand))
    b.Connect(plant.get_state_output_port(), kin.GetInputPort("plant_state"))
    ball_sys = b.AddNamedSystem("ball", ArmBall6D(kin.kinematics, errors.ball6d(ball), true_contact))
    b.Connect(plant.get_state_output_port(), ball_sys.GetInputPort("plant_state"))
    b.Connect(ball_sys.GetOutputPort("hand_spatial_force"), arm_sys.ports["external_spatial_force"])
    sensor_params = ForceSensorParams(noise_std_force=float(noise[0]), noise_std_torque=float(noise[1]), seed=int(seed))
    sensor = add_wrist_sensor(b, plant, params=sensor_params)
    acc = b.AddNamedSystem("acceleration_observer", AccelerationObserver(
        k_O, compensate_external_torque=compensate_external_torque, model=arm_params.model))
    b.Connect(arm_sys.ports["link_state"], acc.GetInputPort("link_state"))
    b.Connect(arm_sys.ports["joint_torque"], acc.GetInputPort("joint_torque"))
    # the packets' time stamps pair each wrist reading with the hand's load (81) of its sample
    # time (the stated latency sizes the buffer of link states and accelerations)
    est = b.AddNamedSystem("wrench_estimator", ContactWrenchEstimator(
        model=arm_params.model, max_sample_delay=0.0 if sensor_fault is None else sensor_fault.latency))
    wrench_port = sensor.GetOutputPort("wrench_S")
    wrench_port = insert_sensor_fault(b, wrench_port, sensor_fault, "wrench_fault")
    b.Connect(wrench_port, est.GetInputPort("wrench_S"))
    if sensor_fault is not None and time_stamped_wrench:
        b.Connect(b.GetSubsystemByName("wrench_fault").GetOutputPort("sample_time"),
                  est.GetInputPort("wrench_sample_time"))
    b.Connect(arm_sys.ports["link_state"], est.GetInputPort("link_state"))
    b.Connect(acc.GetOutputPort("joint_acceleration"), est.GetInputPort("joint_acceleration"))
    b.Connect(est.GetOutputPort("tau_ext_estimate"), acc.GetInputPort("tau_ext_estimate"))
    obs_leaf = BallObserver3D(ball, ctrl_params.finger, with_wrench_noise(
        observer, sensor_params.white_noise_std(OBSERVER_PERIOD)), floor=contact.floor,
        initial_estimate=(est0, ball_start_velocity))
    obs_sys: BallObserver3D | Diagram = obs_leaf
    if sensor_fault is not None and time_stamped_wrench and sensor_fault.latency_samples > 0:
        obs_sys = observer_on_packet_clock(obs_leaf, sensor_fault.latency)   # the late wrench's clock
    obs = b.AddNamedSystem("ball_observer", obs_sys)
    b.Connect(est.GetOutputPort("contact_wrench_EE"), obs.GetInputPort("contact_wrench_EE"))
    b.Connect(kin.GetOutputPort("hand_pose"), obs.GetInputPort("hand_pose"))
    b.Connect(kin.GetOutputPort("hand_spatial_velocity"), obs.GetInputPort("hand_spatial_velocity"))
    ctrl = b.AddNamedSystem("dribbling_controller", DribblingController(ctrl_params))
    connect_ball_feedback(b, feedback, obs, ball_sys, ctrl)
    sp = b.AddNamedSystem("setpoints", SetpointSchedule(
        setpoints if setpoints is not None else [(0.0, ctrl_params.phi_des, ctrl_params.d_des)]))
    b.Connect(sp.get_output_port(), ctrl.GetInputPort("setpoint"))
    supervisor = add_loss_supervisor(b, hold_params, obs, sp.get_output_port())
    b.Connect(supervisor.GetOutputPort("hold"), ctrl.GetInputPort("hold"))
    regulator = None
    if cor_regulation or cycle_feedback:   # the vertical energy regulation of (84) (and the re-entry)
        fp = ctrl_params.finger
        K_f = float(finger_stiffness(fp.nominal_contact, fp))
        regulator = add_cor_regulator(b, obs, kin.GetOutputPort("hand_pose"), hand=ctrl_params.hand,
                                      contact_point_EE=(fp.delta_x, 0.0, fp.Delta_H), K_H=K_f, surface_stiffness=K_f,
                                      floor=contact.floor, desired_pose_port=ctrl.GetOutputPort("desired_hand_pose"),
                                      reentry_start=ctrl_params.hand.ramp_duration if cycle_feedback else None,
                                      observer_model=obs_leaf, apex_feedback=apex_feedback)
        b.Connect(regulator.GetOutputPort("hand_amplitude"), ctrl.GetInputPort("hand_amplitude"))
        b.Connect(regulator.GetOutputPort("hand_offset"), ctrl.GetInputPort("hand_offset"))
        if cycle_feedback:
            b.Connect(regulator.GetOutputPort("hand_shift"), ctrl.GetInputPort("hand_shift"))
    imp = b.AddNamedSystem("impedance_controller", CartesianImpedanceController(arm_params, imp_params))
    b.Connect(ctrl.GetOutputPort("desired_hand_pose"), imp.GetInputPort("desired_pose"))
    b.Connect(ctrl.GetOutputPort("desired_hand_velocity"), imp.GetInputPort("desired_velocity"))
    if acceleration_feedforward:
        b.Connect(ctrl.GetOutputPort("desired_hand_acceleration"), imp.GetInputPort("desired_acceleration"))
    b.Connect(arm_sys.ports["motor_state"], imp.GetInputPort("motor_state"))
    b.Connect(imp.GetOutputPort("motor_torque"), arm_sys.ports["motor_torque"])
    logs = add_logs(b, {"ball": ball_sys.GetOutputPort("ball_state"),
                         "est": obs.GetOutputPort("ball_position_filtered"),
                         "raw": obs.GetOutputPort("ball_state_estimate"),
                         "mode": obs.GetOutputPort("observer_mode"),
                         "pose": kin.GetOutputPort("hand_pose"),
                         "wrench": ball_sys.GetOutputPort("contact_wrench_EE"),
                         "wrench_hat": est.GetOutputPort("contact_wrench_EE"),
                         "pose_des": ctrl.GetOutputPort("desired_hand_pose"),
                         "u": imp.GetOutputPort("motor_torque"),
                         "flags": ball_sys.GetOutputPort("contact_flags"),
                         "tilts": ctrl.GetOutputPort("tilts"),
                         "sp": sp.get_output_port(),
                         "hold": supervisor.GetOutputPort("hold_state"),
                         "x": arm_sys.ports["link_state"],
                         "m": arm_sys.ports["motor_state"],
                         "u_applied": arm_sys.ports["applied_motor_torque"]})
    reg_logs = {} if regulator is None else add_logs(b, {"cor": regulator.GetOutputPort("cor_estimate"),
                                                          "amp": regulator.GetOutputPort("hand_amplitude"),
                                                          "offset": regulator.GetOutputPort("hand_offset"),
                                                          "shift": regulator.GetOutputPort("hand_shift"),
                                                          "apex": regulator.GetOutputPort("apex_error")})
    diagram = b.Build()
    diagram.set_name("dribbling_arm")

    # initial state: arm at rest in static equilibrium at the first commanded pose
    p0, R0 = pose_from_vector(DribblingController(ctrl_params).reference(
        0.0, est0, np.asarray(ball_start_velocity, float), np.zeros(2), sp.value(0.0))[0])
    q0 = hand_inverse_kinematics(plant, p0, R0)
    sim = make_simulator(diagram, simulator_config)
    root = sim.get_mutable_context()
    arm_sys.set_state(root, q0, np.zeros(7), arm_sys.static_equilibrium_motor_positions(q0), np.zeros(7))
    ball_sys.set_ball_state(ball_sys.GetMyMutableContextFromRoot(root), start, velocity=ball_start_velocity)
    # the sensor's lag starts at the static reading (the arm has been resting with its hand)
    sctx = sensor.GetMyMutableContextFromRoot(root)
    sensor.set_wrench(sctx, sensor.GetOutputPort("wrench_S_ideal").Eval(sctx))
    wall, lost, lost_time = _run(sim, ball_sys, ctrl_params, duration, progress, push, hold_duration)

    def data(name):
        return logs[name].FindLog(root).data().T

    x_log = data("x")
    pose = data("pose")
    hold = safe_hold_report(logs["x"].FindLog(root).sample_times(), data("hold"), motor_torque=data("u"),
                            joint_speed=x_log[:, 7:14], hand_position=pose[:, :3])
    result = _result(logs, root, sim, wall, lost, lost_time, case="arm", safe_hold=hold, duration=duration, seed=seed,
                     contact_wrench_estimate=data("wrench_hat"), q0=q0, hand_pose_desired=data("pose_des"),
                     motor_torque=data("u"), k_O=k_O, compensate_external_torque=compensate_external_torque,
                     ball_push=push, ball_cor_error=float(ball_cor_error),
                     motor_power=np.sum(data("u_applied") * data("m")[:, 7:], axis=1),
                     **{k: reg_logs[s].FindLog(root).data().T for k, s in (("cor_estimate", "cor"), ("hand_amplitude", "amp"),
                                                                                 ("hand_offset", "offset"),
                                                                                 ("hand_shift", "shift"),
                                                                                 ("apex_error", "apex"))
                        if s in reg_logs})
    if html is not None:
        dribbling_arm_replay(result, html)
    return result


#: The Fig. 35 set-point change: 45 deg / 7 cm at t = 4 s (ideal hand).
FIG35_SETPOINTS = ((0.0, 0.0, 0.6), (4.0, float(np.radians(45.0)), 0.67))


@dataclass(frozen=True)
class DribbleArmScenario:
    """The 6-DoF dribbling runs of the CLI ``dribble-arm`` (Figs. 32-35): the Fig. 20 ball thrown
    up into the hand, the 1-DoF Fig. 11 hand trajectory with a 0.5 s ramp-in, the LWR-III-class
    arm under Cartesian impedance control (full case).

    Attributes:
        duration: simulated time of each run [s], > 0.
        seed: seed of the wrist-sensor noise, integer >= 0.
        ball: the ball (mass, radius, inertia).
        contact: the floor, the finger and their friction.
        controller: the dribbling controller (84)-(87); its ``finger`` must equal
            ``contact.finger`` (one hand).
        observer: the ball observer (64)-(65) of the ideal-hand runs (Figs. 32, 35; the sliding mode).
        arm_observer: the ball observer of the LWR run (Figs. 33-34): ``LWR_BALL_OBSERVER``, the
            horizontal Kalman update.
        impedance: the arm's Cartesian impedance controller (88).
        k_O: gain of the acceleration observer (66) [1/s], > 0.
        compensate_external_torque: the acceleration observer compensates tau_ext (83).
        sensor_noise: wrist-sensor noise std [force [N], torque [Nm]], >= 0.
        ball_start: the ball's start position in the world [m]; z >= ball.r_B.
        ball_start_velocity: the ball's start velocity in the world [m/s].
        estimate_error: error of the observer's initial position estimate [m].
        acceleration_feedforward: feed the vertical acceleration of (84) forward through the
            impedance controller (without it (88) cannot follow the fast half-wave).
        feedback: "observer" (the estimate reaches the controller) or "truth" (the ablation).
        simulator_config: the simulator of every run.
        tracking_time: time of the Fig. 35 set-point step [s], >= 0.
        tracking_phi_deg: the step's new azimuth phi_des [deg].
        tracking_d: the step's new distance d_des [m], > controller.finger.Delta_H.
        tracking_duration: simulated time of the Fig. 35 run [s], > tracking_time + 2 s.
        ball_push: a horizontal push of the true ball, (t [s], dv_x, dv_y [m/s]); [] for none.
        ball_cor_error: relative error [1] of the true floor restitution at 4 m/s (-0.1: 10 % less
            than the model's); the controller and the observer keep the nominal floor.
        cycle_feedback: the re-entry to the 1-DoF orbit alone (``simulate_dribbling_arm(cycle_feedback=)``,
            the full arm only; needs apex_feedback false).
        apex_feedback: the apex-energy feedback on the measured apex, with the re-entry's clock shift
            (``simulate_dribbling_arm(apex_feedback=)``, the full arm only; default true).
    """

    duration: float = 8.0
    seed: int = 0
    ball: Ball6DParams = Ball6DParams()
    contact: ContactParams = ContactParams()
    controller: DribblingControllerParams = DribblingControllerParams()
    observer: BallObserver3DParams = BallObserver3DParams()
    arm_observer: BallObserver3DParams = LWR_BALL_OBSERVER
    impedance: ImpedanceParams = ImpedanceParams()
    k_O: float = 50.0
    compensate_external_torque: bool = True
    sensor_noise: tuple[float, ...] = (0.0, 0.0)
    ball_start: tuple[float, ...] = (0.0, 0.65, 0.45)
    ball_start_velocity: tuple[float, ...] = (0.0, 0.0, 3.5)
    estimate_error: tuple[float, ...] = (0.0, -0.03, 0.05)
    acceleration_feedforward: bool = True
    feedback: str = "observer"
    simulator_config: SimulatorSettings = SIMULATOR_CONFIG
    tracking_time: float = FIG35_SETPOINTS[1][0]
    tracking_phi_deg: float = 45.0
    tracking_d: float = FIG35_SETPOINTS[1][2]
    tracking_duration: float = 14.0
    ball_push: tuple[float, ...] = ()
    ball_cor_error: float = 0.0
    cycle_feedback: bool = False
    apex_feedback: bool = True

    def __post_init__(self):
        check_fields(self)
        require_positive("DribbleArmScenario.duration", self.duration)
        ball_disturbances(self.contact, self.ball, self.ball_push, self.ball_cor_error, prefix="DribbleArmScenario.")
        require_range("DribbleArmScenario.tracking_time", self.tracking_time, 0.0, None)
        if not self.tracking_duration > self.tracking_time + 2.0:
            raise ValueError(f"DribbleArmScenario.tracking_duration = {self.tracking_duration!r} must exceed "
                             f"tracking_time + 2 s = {self.tracking_time + 2.0:g} s (the step and 2 s after it)")
        require_int("DribbleArmScenario.seed", self.seed, 0)
        if self.controller.finger != self.contact.finger:
            a, b = self.controller.finger, self.contact.finger
            diff = ", ".join(f"{f.name} ({getattr(a, f.name)!r} vs {getattr(b, f.name)!r})" for f in dataclasses.fields(a)
                             if getattr(a, f.name) != getattr(b, f.name))
            raise ValueError(f"DribbleArmScenario.controller.finger must equal DribbleArmScenario.contact.finger (one "
                             f"hand); they differ in {diff}: set both when changing the finger")
        if self.feedback not in ("observer", "truth"):
            raise ValueError(f"DribbleArmScenario.feedback = {self.feedback!r} must be 'observer' or 'truth'")
        require_positive("DribbleArmScenario.k_O", self.k_O)
        check_feedback_choice(self.apex_feedback, False, self.cycle_feedback, prefix="DribbleArmScenario.")
        require_vector("DribbleArmScenario.sensor_noise", self.sensor_noise, 2, 0.0, None)
        for name in ("ball_start", "ball_start_velocity", "estimate_error"):
            require_vector(f"DribbleArmScenario.{name}", getattr(self, name), 3)
        if self.ball_start[2] < self.ball.r_B:
            raise ValueError(f"DribbleArmScenario.ball_start = {self.ball_start!r}: z below the floor; valid range "
                             f"[ball.r_B = {self.ball.r_B}, inf)")
        require_range("DribbleArmScenario.tracking_d", self.tracking_d, self.controller.finger.Delta_H, None,
                      lo_open=True, lo_name="controller.finger.Delta_H")

    def _common(self) -> dict:
        return dict(seed=self.seed, ball=self.ball, contact=self.contact, controller=self.controller,
                    observer=self.observer, ball_start=self.ball_start, ball_start_velocity=self.ball_start_velocity,
                    estimate_error=self.estimate_error, feedback=self.feedback,
                    simulator_config=self.simulator_config, ball_push=self.ball_push,
                    ball_cor_error=self.ball_cor_error)

    def planar_kwargs(self) -> dict:
        """Keyword arguments of ``simulate_dribbling_planar`` (Fig. 32)."""
        return dict(self._common(), duration=self.duration)

    def tracking_kwargs(self) -> dict:
        """Keyword arguments of ``simulate_dribbling_planar`` for the Fig. 35 set-point change."""
        c = self.controller
        steps = [(0.0, c.phi_des, c.d_des), (self.tracking_time, float(np.radians(self.tracking_phi_deg)), self.tracking_d)]
        return dict(self._common(), duration=max(self.duration, self.tracking_duration), setpoints=steps)

    def arm_kwargs(self) -> dict:
        """Keyword arguments of ``simulate_dribbling_arm`` (Figs. 33-34)."""
        return dict(self._common(), duration=self.duration, observer=self.arm_observer, impedance=self.impedance, k_O=self.k_O,
                    compensate_external_torque=self.compensate_external_torque, sensor_noise=self.sensor_noise,
                    acceleration_feedforward=self.acceleration_feedforward, cycle_feedback=self.cycle_feedback,
                    apex_feedback=self.apex_feedback)
