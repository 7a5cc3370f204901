"""Dribbling with an intrinsically elastic arm: the 5-DoF Hand Arm System-like arm under ESP+,
its joint springs as the hand's elasticity, sensed through its joint torques.

The dribbling paper interfaces a rigid LWR-III through Cartesian impedance control "in order to
prepare future experiments with intrinsically elastic systems such as the DLR hand-arm system"
(Haddadin et al., T-RO 2018, Sec. IV-F); the ESP paper (Keppler et al., T-RO 2018) controls that
arm. This diagram combines them:

    DesiredTrajectorySource (q_d from the hand trajectory by IK, C^infinity blend)
      -> TaskCorrectedTrajectory (+ the horizontal following of DribblingController (85)-(87))
      -> EspController("esp+") (53)-(60), tau_ext from the joint torques (footnote 13 relaxed)
      -> ElasticJointArm(hasy springs at sigma) (1)-(2), hand = rigid plate or elastic fingers
      -> ArmBall6D (4)-(17) (plate: Hunt-Crossley (7))  -> contact force on the hand body
    joint torques psi(theta - q) -> JointTorqueWrenchEstimator (momentum form of (66)-(70))
      -> BallObserver3D (64)-(65) (the ball estimate; no true ball state enters the loop)
      -> DribblingController;  optional StiffnessAdaptation -> sigma(t) (``adapt_stiffness``)

Hand trajectory (22) with p = 4/5 (84), the Fig. 11 cycle (A 0.17 m, z0 0.6 m, T 0.52 s), shifted
so that the run starts at the hand's apex at rest, the ball in flight where the 1-DoF cycle
(K_H = 200 N/m) has it: z(t) is the height of the plate (or of the finger contact point) above
the ball. Vertically the hand follows (22); horizontally it stays
above the ball: the horizontal following (85) and the tilts (86)-(87) of ``DribblingController``
on the ball estimate, mapped to a joint correction of the plan (``TaskCorrectedTrajectory``);
``meta["ball_drift"]`` reports how far the ball wandered from the dribbling point (0, 0.4 m).

Placement (stated, as the issue asks). ``urdf/hasy_arm_5dof_dribbling.urdf`` welds the base 0.8 m
above the floor (the ESP experiments' 1.2 m leaves the 0.42 m upper arm plus the 0.44 m forearm
and hand nearly stretched at the trajectory's low point, z = z0 - A (1 - p)/p = 0.5575 m, and
the plate could not stay horizontal there). The plate {EE} sits 0.10 m down the hand, its normal
x_EE perpendicular to the hand axis: the forearm is held roughly horizontal, palm down, like a
waiter's, the dribbling point 0.4 m from the base axis. Over a cycle of the plate hand's plan
joint 2 (shoulder) moves 0.51 rad, joint 3 (humeral rotation) 0.28 rad, joint 5 (forearm
rotation, keeping the palm level) 0.58 rad and the elbow only 0.05 rad (fingers hand: 0.51,
0.62, 0.80 and 0.05 rad).

Why the link-side plan is blended. ESP/ESP+ need q_d in C^4 (Assumption 3), the hand trajectory
(22) is only C^2 (its jerk jumps at t* = pT and T), and the motor must deflect the springs ahead
of the link: u = B thetaddot + tau with theta = q + psi^-1(tau) contains B M q^(4) / kappa.
Followed nearly as sampled (a 4 ms blend), the Fig. 11 cycle needs 119 Nm at the shoulder for
sigma = 10 deg and 302 Nm for sigma = 0 (limit 65 Nm; 918-5822 Nm with the base at 1.0 m). The IK
samples are therefore blended by a Gaussian of sigma_t = 20 ms (``SmoothedSampledTrajectory``):
amplitude factor exp(-(omega sigma_t)^2/2) = 0.84 at the fast half-wave's 30 rad/s. With it the
plan needs 47-58 Nm, at most 0.89 of the motor torque limits, for every sigma (``plan_torques``,
reported in ``meta["plan_report"]``; a plan above a limit is reported, the transmission
saturates, nothing is silently changed).
"""
from __future__ import annotations

import dataclasses
import os
import time as _time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.analysis import Simulator, SimulatorStatus
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    FirstOrderLowPassFilter,
    Gain,
    MatrixGain,
    PassThrough,
    RandomSource,
    VectorLogSink,
)

from diagrams.dribbling.arm import (
    LOG_PERIOD,
    add_cor_regulator,
    add_loss_supervisor,
    advance_with_push,
    ball_disturbances,
    connect_ball_feedback,
    lost_ball_monitor,
    safe_hold_report,
)
from systems.common.failures import BALL_LOST, CONTROLLER, DRIBBLING, check_failure
from systems.common.simulation import SimulatorSettings, make_simulator
from systems.common.validation import check_fields, require_int, require_positive, require_range, require_vector
from systems.dribbling.ball1d import BallParams
from systems.dribbling.ball6d import ArmBall6D, Ball6DParams
from systems.dribbling.contact import (
    ContactParams,
    FingerParams,
    PlateParams,
    finger_stiffness,
    hunt_crossley_restitution,
)
from systems.dribbling.controller import DribblingController, DribblingControllerParams, SetpointSchedule
from systems.dribbling.cycle import analytic_cycle, limit_cycle
from systems.dribbling.energy_regulation import AmplitudeScaledTrajectory
from systems.dribbling.hand import HandParams, hand_state
from systems.dribbling.hand_kinematics import HandKinematics
from systems.dribbling.model_errors import ModelErrors
from systems.dribbling.observer1d import ObserverGains
from systems.dribbling.observer3d import BallObserver3D, BallObserver3DParams
from systems.dribbling.safe_hold import HoldingTrajectory, safe_hold_params_for
from systems.elastic.arm import ArmParams, ElasticJointArm, hasy_arm_params, hasy_springs
from systems.elastic.esp import PAPER_K_P, EspController, EtaSolverError, ModalDamping
from systems.elastic.hand_path import HandPathIK, TorquePlan, plan_torques
from systems.elastic.hand_stiffness import HandStiffnessModel
from systems.elastic.springs import SIGMA_RANGE_DEG, LinearSpring
from systems.elastic.stiffness_adaptation import StiffnessAdaptation
from systems.elastic.task_correction import TaskCorrectedTrajectory
from systems.elastic.torque_filter import NOISE_BUDGET, ExternalTorqueFilter, noise_budget_poles, pole_corner
from systems.elastic.trajectory import DesiredTrajectorySource, SmoothedSampledTrajectory
from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
from systems.sensing.sensor_faults import SensorFaultParams, insert_sensor_fault

MODEL = "hasy_arm_5dof_dribbling.urdf"
HANDS = ("plate", "fingers")
#: {EE} in the hand body frame: 0.10 m down the hand axis, x_EE = x_H (the palm normal, towards
#: the ball), z_EE = -z_H (along the hand, outwards), y_EE = -y_H.
X_HAND_EE = RigidTransform(RotationMatrix(np.array([[1.0, 0, 0], [0, -1.0, 0], [0, 0, -1.0]])), [0.0, 0.0, -0.10])
#: The COR regulator's amplitude dead band on this arm (``CorRegulatorParams.dead_band``): its
#: identification from the joint torques scatters by -0.053 to -0.002 about the model floor's COR
#: in the nominal run (fingers, sigma = 0 deg, 10 s, seed 0), twice the LWR's, which the default
#: 0.03 would follow (the nominal run was then lost at 5.9 s).
ELASTIC_COR_DEAD_BAND = 0.06
#: The IK seed: shoulder turned towards +y, upper arm raised, elbow bent, palm down.
Q_SEED = (np.pi / 2, 0.3, 0.0, -1.2, 0.0)
#: Tolerance and iteration bound of the fixed point (38) over the modal damping D(q, eta); after
#: ball impacts the iteration contracts slowly (200 steps left 1.6e-8 rad at sigma = 0) or not at
#: all, and ``EspController`` finishes (38) with its damped Newton after ``ETA_MAX_ITER`` steps.
ETA_TOL = 1e-9
ETA_MAX_ITER = 40


#: ``ElasticArmDribbleParams.sensing_ablation``: which consumer of the joint-torque reader gets a
#: fault-free one (none; the ball observer; ESP+).
SENSING_ABLATIONS = ("none", "clean_observer", "clean_esp")

#: The simulator of the elastic-arm runs: Runge-Kutta 3, error controlled at accuracy 1e-4, steps
#: of at most 1 ms (the controllers' period).
SIMULATOR_CONFIG = SimulatorSettings(accuracy=1e-4, max_step_size=1e-3)


@dataclass(frozen=True)
class ElasticArmDribbleParams:
    """Everything of ``simulate_elastic_arm_dribbling`` besides its headline arguments.

    Attributes:
        hand_trajectory: (22)/(84), the Fig. 11 cycle (A 0.17, z0 0.6, T 0.52, p 0.8), shifted
            (t0 = -pT/2) so that the run starts at the hand's apex, at rest (a ramp-in from rest,
            ``ramp_duration``, is allowed too).
        ball_start_cycle_K_H: start the ball where the 1-DoF analytic cycle with this hand
            stiffness [N/m] has it at t = 0 (default 200 N/m, the Fig. 11 cycle: in flight,
            rising), so every stiffness setting starts from the same ball state; None uses
            ``ball_start`` / ``ball_start_velocity``.
        dribble_point: horizontal position (x, y) [m] of the ball and the hand (0, 0.4).
        smoothing: the Gaussian blend sigma_t [s] of the link-side plan (20 ms, module docstring).
        K_P: ESP+ motor-side stiffness (the paper's diag(1000, 900, 750, 750, 750)) [Nm/rad].
        damping: ``ModalDamping`` (xi_D 0.5, xi_KD 0.7, Sec. VII-B).
        k_O: gain of the joint-torque momentum observer [1/s] (200: the estimate lags tau_ext
            by 5 ms, against ball contacts of about 0.1 s).
        feed_external_torque: give ESP+ the estimated tau_ext (its ``external_torque`` input);
            without it the static hand stiffness is 34 % below K_eff (``hand_stiffness``).
        external_torque_noise_budget: with a stated joint-torque noise (``joint_torque_noise``,
            ``sensor_fault.noise_std``) the tau_ext that ESP+ reads passes an
            ``ExternalTorqueFilter`` whose per-joint poles keep the motor-torque noise each
            channel causes within this share of the torque limits (``noise_budget_poles``, the
            sensitivity du/dtau_ext at the start posture); > 0 (default ``NOISE_BUDGET``, 5 %).
            Without stated noise no filter is built. ``meta["external_torque_filter_corners"]``
            [rad/s] reports the corners (inf: unfiltered).
        ball: the ball (mass, radius, inertia).
        contact: the floor laws and the hand friction.
        plate: the rigid plate (``hand="plate"``).
        finger: the elastic hand's geometry (``hand="fingers"``).
        ball_start: the ball's initial position [m] when ``ball_start_cycle_K_H`` is None
            (default: thrown up into the hand as in Fig. 20).
        ball_start_velocity: the ball's initial velocity [m/s] when ``ball_start_cycle_K_H`` is None.
        estimate_error: the observer's initial position error [m].
        joint_torque_noise: white noise std [Nm] on the measured joint torques (seeded).
        simulator_config: the simulator (Runge-Kutta 3, error controlled at accuracy 1e-4, steps
            of at most 1 ms: ``SIMULATOR_CONFIG``).
        eta_tol: ESP+'s tolerance of the fixed point (38) [rad] (``ETA_TOL``); a step that cannot
            meet it within ``eta_max_iter`` iterations ends the run with ``failure="controller"``.
        eta_max_iter: ESP+'s iteration bound of the fixed point (38) (``ETA_MAX_ITER``), >= 1.
        sensing_ablation: which consumer of the measured joint torques sees the noise and the
            ``sensor_fault`` (the ablation that locates the channel a sensor fault acts through):
            "none" (default) both; "clean_observer": the ball observer reads the wrench of a
            second, fault-free ``JointTorqueWrenchEstimator`` (noise, faults reach ESP+'s tau_ext
            only); "clean_esp": ESP+ reads that reader's tau_ext (they reach the ball observer
            only). Each consumer's filter follows the noise it reads: the observer's wrench noise
            model and ESP+'s ``ExternalTorqueFilter`` (not built for a fault-free reading).
            ``contact_wrench_estimate`` logs the wrench the observer reads.
        follow_omega: corner [rad/s] of the filter of the horizontal following (``TaskCorrectedTrajectory``).
        stop_when_lost: end the run when the hand has had no contact for two cycles (or
            ``hold_duration`` after that).
        hold_duration: with ``stop_when_lost``, simulate this long [s] after the loss is detected,
            so the safe hold (``HoldingTrajectory``) is simulated and reported (0: stop there), >= 0.
        vsa_rate: the stiffness adjusters' rate [deg/s] for ``adapt_stiffness`` (20: the full
            range in 0.5 s; an assumption, the paper states none).
        adaptation_tol: bracket [deg] at which the golden-section search stops (1).
        adaptation_start: time [s] of the first cycle boundary of the adaptation (two periods).
        stability_margin: admissible settings have a 1-DoF spectral radius <= 1 - margin [1] (0.05).
        feedback: "observer" (default: the dribbling controller follows the ball estimate from
            the joint torques) or "truth" (the ablation: it gets the true ball position and
            velocity; ESP+ still gets the estimated tau_ext).
        rigid_stiffness: the quasi-rigid limit [Nm/rad]: linear joint springs of this stiffness
            replace the HASy springs (``sigma_deg`` is then unused); ESP+ on them tends to PD+ on
            the rigid arm as the stiffness grows (Sec. IV-F; ``diagrams.esp.figures.quasi_rigid_limit``).
            PD+ itself (``PDPlus``, link-side feedback through the stiff springs, 1 kHz) was
            unstable in this loop at 2e4 Nm/rad: joint errors of 2 rad within 1.3 s.
        ball_cor_error: relative error [1] of the true ball's floor restitution against the model
            (-0.2: the ball bounces with 0.8 of the nominal COR at 4 m/s, ``floor_with_cor_error``;
            the plan and the observer keep the nominal floor law).
        ball_push: (t [s], dv_x, dv_y [m/s]): the ball's horizontal velocity changes by
            (dv_x, dv_y) at t (a push); () for none.
        sensor_fault: faults of the joint-torque measurement (``SensorFault`` between the joint
            torques and the wrench estimator: dropouts, extra latency, bias, noise; per joint, Nm),
            None for none. Its latency is stated to the wrench estimator (it keeps that long a
            history of the link state, ``max_sample_delay``).
        time_stamped_joint_torques: with a ``sensor_fault``, the wrench estimator reads the
            packets' sample times (``SensorFault``'s ``sample_time``) and pairs each joint-torque
            packet with the link state of its sample time, skipping held packets
            (``JointTorqueWrenchEstimator``); False: it takes every packet as sampled at its tick
            (the former reader: with 1 ms of latency the residual is off by L tau_J', 0.6 Nm on
            the shoulder, and the ball was lost at 1.3 s).
        model_errors: the simulated plant's errors against the model (``ModelErrors``: the true
            ball mass, the finger stiffness, the motor torque limits), None for none.
        lag_compensation: the ball observer's post-filter delay compensation, along gravity
            with the filtered model acceleration and horizontally with the raw one
            (``BallObserver3DParams.lag_compensation`` and ``horizontal_lag_compensation``; the
            horizontal loop of this diagram was built and measured with the latter: without it
            the ball was lost at 4.4 s with 0.05 Nm joint-torque noise; estimate RMS after 3 s at
            sigma = 0 with the fingers: 1.4 cm with the former all-axis lead, 3.6 cm without).
        cor_regulation: the vertical energy regulation (``diagrams.dribbling.arm.add_cor_regulator``,
            ``systems.dribbling.energy_regulation``): the floor's COR identified per cycle, the
            plan's amplitude scaled about z0 (``AmplitudeScaledTrajectory``) from the 1-DoF cycle
            map at K_H = the hand's nominal stiffness, outside the dead band
            ``ELASTIC_COR_DEAD_BAND`` (no catch offset: the plan is in joint space);
            ``meta["cor_estimate"]`` (N, 3) and ``meta["hand_amplitude"]`` (N, 2) log it. Off by
            default (measured: it does not keep the ball under a COR error of +-10 %; the figures
            in ``systems.dribbling.energy_regulation``).
    """

    hand_trajectory: HandParams = HandParams(t0=-0.208)   # -pT/2: start at the apex
    ball_start_cycle_K_H: float | None = 200.0
    dribble_point: tuple[float, ...] = (0.0, 0.4)
    smoothing: float = 0.02
    K_P: tuple[float, ...] = PAPER_K_P
    damping: ModalDamping = ModalDamping(0.5, 0.7)
    k_O: float = 200.0
    feed_external_torque: bool = True
    external_torque_noise_budget: float = NOISE_BUDGET
    ball: Ball6DParams = Ball6DParams()
    contact: ContactParams = ContactParams()
    plate: PlateParams = PlateParams()
    finger: FingerParams = FingerParams()
    ball_start: tuple[float, ...] = (0.0, 0.4, 0.45)
    ball_start_velocity: tuple[float, ...] = (0.0, 0.0, 3.5)
    estimate_error: tuple[float, ...] = (0.0, -0.03, 0.05)
    joint_torque_noise: float = 0.0
    follow_omega: float = 20.0
    stop_when_lost: bool = True
    hold_duration: float = 0.0
    lag_compensation: bool = True
    rigid_stiffness: float | None = None
    vsa_rate: float = 20.0
    adaptation_tol: float = 1.0
    adaptation_start: float = 1.04
    stability_margin: float = 0.05
    feedback: str = "observer"
    ball_cor_error: float = 0.0
    ball_push: tuple[float, ...] = ()
    sensor_fault: SensorFaultParams | None = None
    time_stamped_joint_torques: bool = True
    model_errors: ModelErrors | None = None
    simulator_config: SimulatorSettings = SIMULATOR_CONFIG
    cor_regulation: bool = False
    eta_tol: float = ETA_TOL
    eta_max_iter: int = ETA_MAX_ITER
    sensing_ablation: str = "none"

    def __post_init__(self):
        check_fields(self)
        if self.sensing_ablation not in SENSING_ABLATIONS:
            raise ValueError(f"ElasticArmDribbleParams.sensing_ablation = {self.sensing_ablation!r} must be one of "
                             f"{SENSING_ABLATIONS}")
        if self.rigid_stiffness is not None:
            require_positive("ElasticArmDribbleParams.rigid_stiffness", self.rigid_stiffness)
        if self.ball_start_cycle_K_H is not None:
            require_positive("ElasticArmDribbleParams.ball_start_cycle_K_H", self.ball_start_cycle_K_H)
        require_vector("ElasticArmDribbleParams.K_P", self.K_P, len(PAPER_K_P), 0.0, None, lo_open=True)
        require_positive("ElasticArmDribbleParams.follow_omega", self.follow_omega)
        ball_disturbances(self.contact, self.ball, self.ball_push, self.ball_cor_error, prefix="ElasticArmDribbleParams.")
        require_positive("ElasticArmDribbleParams.vsa_rate", self.vsa_rate)
        require_range("ElasticArmDribbleParams.hold_duration", self.hold_duration, 0.0, None)
        if self.feedback not in ("observer", "truth"):
            raise ValueError(f"ElasticArmDribbleParams.feedback = {self.feedback!r} must be 'observer' or 'truth'")
        require_positive("ElasticArmDribbleParams.adaptation_tol", self.adaptation_tol)
        require_range("ElasticArmDribbleParams.adaptation_start", self.adaptation_start, 0.0, None)
        require_range("ElasticArmDribbleParams.stability_margin", self.stability_margin, 0.0, 1.0, hi_open=True)
        require_positive("ElasticArmDribbleParams.eta_tol", self.eta_tol)
        require_int("ElasticArmDribbleParams.eta_max_iter", self.eta_max_iter, 1)
        if len(self.dribble_point) != 2 or not np.all(np.isfinite(self.dribble_point)):
            raise ValueError(f"ElasticArmDribbleParams.dribble_point = {self.dribble_point!r} must be (x, y) [m]")
        require_positive("ElasticArmDribbleParams.smoothing", self.smoothing)
        require_positive("ElasticArmDribbleParams.k_O", self.k_O)
        require_positive("ElasticArmDribbleParams.external_torque_noise_budget", self.external_torque_noise_budget)
        require_range("ElasticArmDribbleParams.joint_torque_noise", self.joint_torque_noise, 0.0, None)
        for name in ("ball_start", "ball_start_velocity", "estimate_error"):
            v = getattr(self, name)
            if len(v) != 3 or not np.all(np.isfinite(v)):
                raise ValueError(f"ElasticArmDribbleParams.{name} = {v!r} must be 3 finite values")
        if self.ball_start[2] < self.ball.r_B:
            raise ValueError(f"ElasticArmDribbleParams.ball_start = {self.ball_start!r}: z below r_B = {self.ball.r_B}")


@dataclass
class ElasticArmDribbleResult:
    """Logs of ``simulate_elastic_arm_dribbling`` (1 ms samples, {W}, SI units).

    Attributes:
        t (N,); ball_position (N, 3) true; ball_position_estimate (N, 3) observer (filtered);
        hand_pose (N, 12) {EE} p_WE + R_WE column-major (measured, link side); q, theta (N, n)
        link and motor positions; q_desired (N, n) the plan; joint_torque (N, n) psi(theta - q);
        motor_torque (N, n) applied (saturated) u; motor_power (N,) sum_i u_i thetadot_i [W];
        contact_force (N, 3) force of the ball on the hand; contact_flags (N, 2) [floor, hand];
        contact_wrench_estimate (N, 6) from the joint torques, {EE}; sigma_deg (N,) the
        stiffness setting; K_eff (N,) the arm's vertical closed-loop stiffness at the hand's
        contact point and the measured q (``effective_hand_stiffness``) [N/m] (with the fingers
        the ball sees it in series with the finger stiffness (17): ``meta["K_hand_nominal"]``);
        failure: None, ``"ball_lost"`` or ``"controller"`` (``systems.common.failures``; the run
        stops at either) and reason (the detail, None on success); ball_lost (bool, True exactly
        when failure is "ball_lost", never for a controller failure) and lost_time [s] (when
        the loss was detected: no hand contact for two cycles; NaN unless lost); wall_time [s];
        meta (dict: the plan's torque report, integrator steps, ...).
    """

    t: np.ndarray
    ball_position: np.ndarray
    ball_position_estimate: np.ndarray
    hand_pose: np.ndarray
    q: np.ndarray
    theta: np.ndarray
    q_desired: np.ndarray
    joint_torque: np.ndarray
    motor_torque: np.ndarray
    motor_power: np.ndarray
    contact_force: np.ndarray
    contact_flags: np.ndarray
    contact_wrench_estimate: np.ndarray
    sigma_deg: np.ndarray
    K_eff: np.ndarray
    ball_lost: bool
    lost_time: float
    wall_time: float
    failure: str | None = None
    reason: str | None = None
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        check_failure(self.failure, DRIBBLING)
        if self.ball_lost != (self.failure == BALL_LOST):
            raise ValueError(f"ball_lost = {self.ball_lost} contradicts failure = {self.failure!r}")

    def save(self, path: str | os.PathLike[str]) -> None:
        """Every array field, ``failure`` and ``reason`` ("" on success), ``ball_lost``,
        ``lost_time`` and ``wall_time`` as an ``.npz``."""
        arrays = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                  if isinstance(getattr(self, f.name), np.ndarray)}
        np.savez(path, failure=self.failure or "", reason=self.reason or "", ball_lost=self.ball_lost,
                 lost_time=self.lost_time, wall_time=self.wall_time, **arrays)


def _stated_joint_torque_noise(params: ElasticArmDribbleParams, n: int) -> np.ndarray:
    """The white noise std per joint [Nm] the scenario states on the measured joint torques:
    ``joint_torque_noise`` and the ``sensor_fault``'s ``noise_std`` (independent: in quadrature)."""
    fault = params.sensor_fault
    extra = np.asarray(fault.noise_std, float) if fault is not None and fault.noise_std else np.zeros(n)
    return np.sqrt(params.joint_torque_noise ** 2 + extra ** 2)


def _contact_point_EE(hand: str, params: ElasticArmDribbleParams) -> np.ndarray:
    """The point of {EE} that follows z(t) above the ball: the plate centre or the fingers'
    intended contact point (delta_x, 0, Delta_H)."""
    if hand == "plate":
        return np.array([params.plate.delta_x, 0.0, 0.0])
    return np.array([params.finger.delta_x, 0.0, params.finger.Delta_H])


def _ball_start(params: ElasticArmDribbleParams) -> tuple[np.ndarray, np.ndarray]:
    """Initial ball position and velocity ({W}) of the run (``ball_start_cycle_K_H``)."""
    x, y = params.dribble_point
    if params.ball_start_cycle_K_H is None:
        return np.array(params.ball_start, float), np.array(params.ball_start_velocity, float)
    hp = params.hand_trajectory
    b = params.ball
    cyc = analytic_cycle(BallParams(m_B=b.m_B, r_B=b.r_B, g=b.g, K_H=params.ball_start_cycle_K_H),
                         HandParams(A=hp.A, z0=hp.z0, T=hp.T, p=hp.p))
    z, zd = cyc.ball_state(np.mod(-hp.t0, hp.T))
    return np.array([x, y, float(z)]), np.array([0.0, 0.0, float(zd)])


def predict_1dof(K_H: float, params: ElasticArmDribbleParams | None = None) -> dict:
    """The 1-DoF prediction at hand stiffness ``K_H`` (``elastic_arm_study``'s module docstring):
    ``contact_duration`` [s] (the hand-contact interval of the orbit, spring compression
    z_B + r_B - z_H > 0), ``onset_phase`` [s] (the contact's start as the phase of the hand
    trajectory (22), t - t0 mod T, in [0, T)), ``apex`` [m], ``F_max``, ``P_max`` (the hand's peak power P_S of (49)),
    ``stable``, ``spectral_radius``, ``COR``; NaN and ``stable=False`` where the exact route finds
    no dribbling orbit. (No period: a dribbling orbit of the 1-DoF model has one floor impact and
    one hand contact per hand period T by construction, so its period is T, not a prediction.)"""
    params = ElasticArmDribbleParams() if params is None else params
    hp, b, hc = params.hand_trajectory, params.ball, params.contact.floor
    hand = HandParams(A=hp.A, z0=hp.z0, T=hp.T, p=hp.p)     # its clock: the phase of (22), t0 = 0
    cor = 0.85
    orbit = None
    for _ in range(2):
        ball = BallParams(m_B=b.m_B, r_B=b.r_B, g=b.g, K_H=float(K_H), COR=cor)
        orbit = limit_cycle(ball, hand, previous=orbit["poincare"] if orbit else None)
        if orbit is None:
            break
        v = float(np.sqrt(2 * b.g * max(np.max(orbit["z_ball"]) - b.r_B, 0.0)))
        cor = float(np.clip(hunt_crossley_restitution(v, hc), 0.05, 0.99))
    if orbit is None:
        return dict(contact_duration=np.nan, onset_phase=np.nan, apex=np.nan, F_max=np.nan, P_max=np.nan,
                    stable=False, spectral_radius=np.nan, COR=cor, K_H=float(K_H))
    contact = np.asarray(orbit["z_ball"]) + b.r_B - np.asarray(orbit["z_hand"]) > 0.0
    dt = float(orbit["t"][1] - orbit["t"][0])
    onset = int(np.argmax(contact[1:] & ~contact[:-1])) + 1 if contact.any() else None
    return dict(contact_duration=float(np.count_nonzero(contact) * dt),
                onset_phase=float(np.mod(orbit["t_abs"][onset], hp.T)) if onset else np.nan,
                apex=float(np.max(orbit["z_ball"])), F_max=orbit["F_max"], P_max=orbit["P_max"],
                stable=orbit["stable"], spectral_radius=float(orbit["spectral_radius"]), COR=cor, K_H=float(K_H))


def admissible_stiffness(hand: str, params: ElasticArmDribbleParams, q: ArrayLike, grid: ArrayLike | None = None
                         ) -> tuple[float, float, np.ndarray, np.ndarray]:
    """(lo, hi, grid, spectral radius): the settings sigma whose 1-DoF exact map at
    K_H(sigma) (K_eff at ``q``, in series with the fingers for ``hand="fingers"``) has
    |lambda| <= 1 - stability_margin; the longest run of admissible grid points.
    ``ValueError`` when no setting is admissible. An interval ending at 0 or 10 deg ends at the
    VSA's own range (``SIGMA_RANGE_DEG``), which bounds the hardware, not a search."""
    grid = np.linspace(SIGMA_RANGE_DEG[0], SIGMA_RANGE_DEG[1], 11) if grid is None else np.asarray(grid, float)
    model = HandStiffnessModel(hasy_arm_params(model=MODEL), params.K_P,
                               point_H=X_HAND_EE.multiply(_contact_point_EE(hand, params)))
    radii = []
    for s in grid:
        K = model.at(np.asarray(q, float), float(s)).K_eff
        if hand == "fingers":
            K = 1.0 / (1.0 / K + 1.0 / float(finger_stiffness(params.finger.nominal_contact, params.finger)))
        radii.append(predict_1dof(K, params)["spectral_radius"])
    rho = np.array(radii)
    ok = np.isfinite(rho) & (rho <= 1.0 - params.stability_margin)
    best, start = (0, -1), None
    for i, flag in enumerate(list(ok) + [False]):
        if flag and start is None:
            start = i
        elif not flag and start is not None:
            if i - start > best[0]:
                best = (i - start, start)
            start = None
    if best[0] == 0:
        raise ValueError(f"no stiffness setting in {grid.tolist()} deg keeps the 1-DoF map stable with margin "
                         f"{params.stability_margin} (spectral radii {np.round(rho, 3).tolist()})")
    lo, hi = float(grid[best[1]]), float(grid[best[1] + best[0] - 1])
    if hi - lo < params.adaptation_tol:
        raise ValueError(f"the admissible settings [{lo}, {hi}] deg are narrower than adaptation_tol")
    return lo, hi, grid, rho


def link_plan(hand: str = "plate", params: ElasticArmDribbleParams | None = None, *, duration: float,
              model: str = MODEL) -> tuple[SmoothedSampledTrajectory, np.ndarray, np.ndarray]:
    """IK of the hand path over [0, duration] and its blended C^infinity link trajectory.

    Returns ``(trajectory, samples_t, samples_q)``. The path is periodic after the ramp, so one
    ramp and one period are solved and the rest repeats them. ``HandPathError`` names the first
    unreachable time.
    """
    params = ElasticArmDribbleParams() if params is None else params
    hp = params.hand_trajectory
    dt = LOG_PERIOD
    t_solve = np.arange(0.0, hp.ramp_duration + hp.T + 0.5 * dt, dt)
    z = hand_state(hp, t_solve)[0]
    X = X_HAND_EE
    point_H = X.multiply(_contact_point_EE(hand, params))
    normal_H = X.rotation().matrix()[:, 0]
    ik = HandPathIK(model, "hand", point_H, normal_H)
    P = np.column_stack([np.full_like(z, params.dribble_point[0]), np.full_like(z, params.dribble_point[1]), z])
    normals = np.tile([0.0, 0.0, -1.0], (z.size, 1))
    q_solve = ik.path(t_solve, P, normals, [np.array(Q_SEED)])
    n_total = int(round((duration + 20 * params.smoothing) / dt)) + 1
    t_all = np.arange(n_total) * dt
    n_ramp = int(round(hp.ramp_duration / dt))
    n_per = int(round(hp.T / dt))
    if abs(n_per * dt - hp.T) > 1e-9 or abs(n_ramp * dt - hp.ramp_duration) > 1e-9:
        raise ValueError(f"hand_trajectory.T = {hp.T!r} and ramp_duration = {hp.ramp_duration!r} must be "
                         f"multiples of {dt} s (the plan's grid)")
    idx = np.arange(n_total)
    idx = np.where(idx < n_ramp, idx, n_ramp + (idx - n_ramp) % n_per)
    q_all = q_solve[idx]
    return SmoothedSampledTrajectory(0.0, dt, q_all, params.smoothing), t_all, q_all


def plan_check_window(params: ElasticArmDribbleParams | None = None) -> float:
    """The length [s] of the start of ``link_plan``'s trajectory that holds every value it takes.

    The samples repeat with the period T after the ramp-in (``link_plan``) and the blend at t
    reads the samples within m + 1 steps of t (m = ceil(CUT sigma_t / dt),
    ``SmoothedSampledTrajectory``), so q_d(t + T) = q_d(t) (and its derivatives, and with them the
    plan's torques) for t >= ramp + (m + 1) dt. [0, ramp + (m + 2) dt + T] then holds one whole
    period of that periodic part (one step more for the stencil of ``plan_torques``): checking
    the plan's torques there checks them for any duration. 0.73 s at the defaults (T = 0.52 s,
    sigma_t = 20 ms, no ramp), against 30 s for a 30 s run, where the check cost more than the
    simulation's first seconds."""
    params = ElasticArmDribbleParams() if params is None else params
    hp, dt = params.hand_trajectory, LOG_PERIOD
    m = int(np.ceil(SmoothedSampledTrajectory.CUT * params.smoothing / dt))
    return hp.ramp_duration + (m + 2) * dt + hp.T


#: Time constant [s] of the stiffness adjusters when the setting is commanded through an input
#: port (``build_elastic_arm_dribbling(inputs=True)``, the playground): a first-order lag whose
#: largest rate, for a step over the whole range (10 deg), is the adjusters' 20 deg/s of
#: ``ElasticArmDribbleParams.vsa_rate`` (an assumption, as that rate is).
VSA_LAG = 0.5


@dataclass
class ElasticArmDribbling:
    """The diagram of ``simulate_elastic_arm_dribbling`` as built (``build_elastic_arm_dribbling``),
    its simulator initialised at t = 0 and the parts a runner reads: ``arm``, ``ball``,
    ``observer``, ``adaptation`` (None without ``adapt_stiffness``), ``logs`` (name -> VectorLogSink
    at 1 ms), ``stiffness`` (the ``HandStiffnessModel``), ``arm_params``, ``trajectory`` (the
    link plan), ``plan`` (its torque report), ``K_eff0`` / ``K_hand0`` [N/m] at the start
    posture, ``adaptation_meta``."""

    diagram: Diagram
    simulator: Simulator
    arm: ElasticJointArm
    ball: ArmBall6D
    observer: BallObserver3D
    adaptation: StiffnessAdaptation | None
    logs: dict[str, VectorLogSink]
    stiffness: HandStiffnessModel
    arm_params: ArmParams
    trajectory: SmoothedSampledTrajectory
    plan: TorquePlan
    K_eff0: float
    K_hand0: float
    adaptation_meta: dict
    external_torque_poles: np.ndarray = field(default_factory=lambda: np.zeros(0))


def build_elastic_arm_dribbling(*, duration: float, sigma_deg: float, hand: str = "plate",
                                adapt_stiffness: bool = False, setpoints: Iterable[Sequence[float]] | None = None,
                                seed: int = 0, params: ElasticArmDribbleParams | None = None,
                                inputs: bool = False, torque_check: float | None = None) -> ElasticArmDribbling:
    """Build and initialise the diagram of ``simulate_elastic_arm_dribbling`` (same arguments;
    ``duration`` [s] is the length of the link plan). ``inputs=True``: the springs are variable
    (``hasy_springs``) and the diagram has two input ports instead of sources: ``stiffness_setting``
    (1, the commanded sigma [deg], reaching the springs and ESP+ through the adjusters' lag
    ``VSA_LAG``, which starts at ``sigma_deg``) and ``setpoint`` (2, [phi_des rad, d_des m] of the
    dribbling controller (85)); a runner fixes them (``FixValue``) between its steps.
    ``torque_check`` [s]: the plan is checked against the torque limits (``plan_torques``) over
    [0, ``torque_check``]; None (the default) checks [0, ``plan_check_window(params)``] (at most
    ``duration``), which holds every value the plan takes (the plan is periodic after its ramp-in)."""
    require_positive("duration", duration)
    require_range("sigma_deg", sigma_deg, *SIGMA_RANGE_DEG)
    if hand not in HANDS:
        raise ValueError(f"hand = {hand!r} is not one of {HANDS}")
    params = ElasticArmDribbleParams() if params is None else params
    if not isinstance(params, ElasticArmDribbleParams):
        raise ValueError(f"params = {params!r} must be an ElasticArmDribbleParams")
    if inputs and adapt_stiffness:
        raise ValueError("inputs = True and adapt_stiffness = True exclude each other: the setting comes either "
                         "from the input port or from the adaptation")
    trajectory, t_plan, q_plan_samples = link_plan(hand, params, duration=duration)
    arm_params = hasy_arm_params(sigma_deg=sigma_deg, model=MODEL)
    if params.rigid_stiffness is not None:   # the quasi-rigid limit: stiff linear joints under PD+
        arm_params = dataclasses.replace(arm_params, springs=(LinearSpring(params.rigid_stiffness),) * arm_params.n)
    if torque_check is None:
        torque_check = plan_check_window(params)
    require_positive("torque_check", torque_check)
    plan = plan_torques(arm_params, trajectory, t_plan[t_plan <= min(duration, torque_check)])
    if plan.exceeded:
        warnings.warn(f"the link-side plan exceeds the motor torque limits at joints {plan.exceeded} "
                      f"(the transmission saturates): {plan.report()}", stacklevel=2)

    errors = ModelErrors() if params.model_errors is None else params.model_errors
    if hand == "plate" and errors.finger_stiffness != 0.0:
        raise ValueError(f"ElasticArmDribbleParams.model_errors.finger_stiffness = {errors.finger_stiffness!r}: the "
                         "rigid plate has no finger stiffness (hand = 'fingers' has)")
    b = DiagramBuilder()
    variable = adapt_stiffness or inputs
    # the plant's motors saturate at the true limits (``model_errors.torque_limit``); plan and ESP+ keep the model
    arm = ElasticJointArm(errors.arm(arm_params), builder=b, spring_family=hasy_springs if variable else None)
    plant = arm.plant
    hand_body = plant.GetBodyByName("hand")
    esp = b.AddNamedSystem("esp_plus", EspController(
        arm, "esp+", K_P=np.array(params.K_P), damping=params.damping, derivatives="stencil",
        external_torque_input=True, eta_max_iter=params.eta_max_iter, eta_tol=params.eta_tol,
        stiffness_input=variable))
    src = b.AddNamedSystem("link_plan", DesiredTrajectorySource(trajectory))
    point_H = X_HAND_EE.multiply(_contact_point_EE(hand, params))
    normal_H = X_HAND_EE.rotation().matrix()[:, 0]
    follow = b.AddNamedSystem("hand_following", TaskCorrectedTrajectory(MODEL, "hand", point_H, normal_H,
                                                                          omega=params.follow_omega))
    scaler = None
    if params.cor_regulation:   # the plan's amplitude about z0 from the COR regulator (below)
        hp = params.hand_trajectory
        t_ref = hp.t0 + np.ceil((hp.ramp_duration + hp.T - hp.t0) / hp.T) * hp.T   # a phase of (22) at z0
        scaler = b.AddNamedSystem("amplitude_scaling", AmplitudeScaledTrajectory(trajectory.derivatives(t_ref)[0], hp.A))
        b.Connect(src.get_output_port(), scaler.GetInputPort("nominal_trajectory"))
        b.Connect(scaler.GetOutputPort("desired_trajectory"), follow.GetInputPort("nominal_trajectory"))
    else:
        b.Connect(src.get_output_port(), follow.GetInputPort("nominal_trajectory"))
    # the safe hold: once the supervisor (below) declares the ball lost, the plan stops at its start posture
    plan_speed = np.abs(np.diff(q_plan_samples, axis=0)).max(axis=0) / LOG_PERIOD
    holding = b.AddNamedSystem("safe_hold", HoldingTrajectory(trajectory.derivatives(0.0)[0], plan_speed,
                                                              DribblingControllerParams().hold_stop_duration))
    b.Connect(follow.GetOutputPort("desired_trajectory"), holding.GetInputPort("desired_trajectory"))
    b.Connect(holding.GetOutputPort("desired_trajectory"), esp.GetInputPort("desired_trajectory"))
    b.Connect(arm.ports["link_state"], esp.GetInputPort("link_state"))
    b.Connect(arm.ports["motor_state"], esp.GetInputPort("motor_state"))
    b.Connect(esp.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    kin = b.AddNamedSystem("hand_kinematics", HandKinematics(plant, hand_body, X_BodyEE=X_HAND_EE))
    b.Connect(plant.get_state_output_port(), kin.GetInputPort("plant_state"))
    # the true plant: the model's ball, fingers and floor with ``model_errors`` and ``ball_cor_error``
    contact = params.contact if hand == "plate" else dataclasses.replace(params.contact, finger=errors.finger(params.finger))
    _, contact = ball_disturbances(contact, errors.ball6d(params.ball), params.ball_push, params.ball_cor_error,
                                   prefix="ElasticArmDribbleParams.")
    ball = b.AddNamedSystem("ball", ArmBall6D(kin.kinematics, errors.ball6d(params.ball), contact,
                                              plate=params.plate if hand == "plate" else None))
    b.Connect(plant.get_state_output_port(), ball.GetInputPort("plant_state"))
    b.Connect(ball.GetOutputPort("hand_spatial_force"), arm.ports["external_spatial_force"])
    # joint-torque sensing: psi(theta - q) (+ noise) -> disturbance observer -> tau_ext, wrench
    tau_meas = arm.ports["joint_torque"]
    if params.joint_torque_noise > 0:
        noise = b.AddNamedSystem("joint_torque_noise", RandomSource(RandomDistribution.kGaussian, arm_params.n, LOG_PERIOD))
        scale = b.AddNamedSystem("joint_torque_noise_std", Gain(params.joint_torque_noise, arm_params.n))
        add = b.AddNamedSystem("measured_joint_torque", Adder(2, arm_params.n))
        b.Connect(noise.get_output_port(), scale.get_input_port())
        b.Connect(tau_meas, add.get_input_port(0))
        b.Connect(scale.get_output_port(), add.get_input_port(1))
        tau_meas = add.get_output_port()
    tau_meas = insert_sensor_fault(b, tau_meas, params.sensor_fault, "joint_torque_fault")
    noise_std = _stated_joint_torque_noise(params, arm_params.n)
    # the packets' time stamps pair each tau_J with the link state of its sample time (the
    # residual of time-consistent samples; the stated latency sizes the link-state buffer)
    est = b.AddNamedSystem("wrench_from_joint_torques", JointTorqueWrenchEstimator(
        params.k_O, model=MODEL, X_BodyEE=X_HAND_EE,
        max_sample_delay=0.0 if params.sensor_fault is None else params.sensor_fault.latency))
    b.Connect(arm.ports["link_state"], est.GetInputPort("link_state"))
    b.Connect(tau_meas, est.GetInputPort("joint_torque"))
    # ``sensing_ablation``: one consumer reads a second, fault-free reader of psi(theta - q)
    est_obs, est_esp = est, est
    noise_obs, noise_esp = noise_std, noise_std
    if params.sensing_ablation != "none":
        clean = b.AddNamedSystem("fault_free_wrench_from_joint_torques", JointTorqueWrenchEstimator(
            params.k_O, model=MODEL, X_BodyEE=X_HAND_EE))
        b.Connect(arm.ports["link_state"], clean.GetInputPort("link_state"))
        b.Connect(arm.ports["joint_torque"], clean.GetInputPort("joint_torque"))
        if params.sensing_ablation == "clean_observer":
            est_obs, noise_obs = clean, np.zeros(arm_params.n)
        else:
            est_esp, noise_esp = clean, np.zeros(arm_params.n)
    if params.sensor_fault is not None and params.time_stamped_joint_torques:
        b.Connect(b.GetSubsystemByName("joint_torque_fault").GetOutputPort("sample_time"),
                  est.GetInputPort("joint_torque_sample_time"))
    stiffness = HandStiffnessModel(arm_params, params.K_P, point_H=X_HAND_EE.multiply(_contact_point_EE(hand, params)))
    q0 = trajectory.derivatives(0.0)[0]
    K_eff0 = stiffness.at(q0).K_eff
    K_hand0 = K_eff0 if hand == "plate" else 1.0 / (1.0 / K_eff0 + 1.0 / float(
        finger_stiffness(params.finger.nominal_contact, params.finger)))
    finger_like = params.plate if hand == "plate" else params.finger
    gains = ObserverGains.design(BallParams(m_B=params.ball.m_B, r_B=params.ball.r_B, g=params.ball.g, K_H=K_hand0),
                                 tau_eq=BallObserver3DParams().tau_eq)
    ball_p, ball_v = _ball_start(params)
    est0 = ball_p + np.asarray(params.estimate_error, float)
    # the observer's wrench noise model: the stated joint-torque noise (``joint_torque_noise`` and
    # the ``sensor_fault``'s) through the momentum observer and the wrench map at the start
    # posture (largest force and moment component)
    w_std = est_obs.wrench_noise_std(q0, noise_obs)
    obs = b.AddNamedSystem("ball_observer", BallObserver3D(params.ball, finger_like, BallObserver3DParams(
                                                               gains=gains, lag_compensation=params.lag_compensation,
                                                               horizontal_lag_compensation=params.lag_compensation,
                                                               wrench_noise=(float(w_std[:3].max()),
                                                                             float(w_std[3:].max()))),
                                                           floor=params.contact.floor,
                                                           initial_estimate=(est0, ball_v)))
    b.Connect(est_obs.GetOutputPort("contact_wrench_EE"), obs.GetInputPort("contact_wrench_EE"))
    b.Connect(kin.GetOutputPort("hand_pose"), obs.GetInputPort("hand_pose"))
    b.Connect(kin.GetOutputPort("hand_spatial_velocity"), obs.GetInputPort("hand_spatial_velocity"))
    # (85)-(87): the dribbling controller's hand reference -> target of the contact point and normal
    ctrl_params = DribblingControllerParams(phi_des=float(np.arctan2(-params.dribble_point[0], params.dribble_point[1])),
                                            d_des=float(np.hypot(params.dribble_point[0], params.dribble_point[1])))
    ctrl = b.AddNamedSystem("dribbling_controller", DribblingController(ctrl_params))
    connect_ball_feedback(b, params.feedback, obs, ball, ctrl)
    if inputs:   # the set-point [phi_des, d_des] from the diagram's input port
        sp = b.AddNamedSystem("setpoints", PassThrough(2))
        b.ExportInput(sp.get_input_port(), "setpoint")
    else:
        sp = b.AddNamedSystem("setpoints", SetpointSchedule(
            setpoints if setpoints is not None else [(0.0, ctrl_params.phi_des, ctrl_params.d_des)]))
    b.Connect(sp.get_output_port(), ctrl.GetInputPort("setpoint"))
    supervisor = add_loss_supervisor(b, safe_hold_params_for(params.hand_trajectory), obs, sp.get_output_port())
    regulator = None
    if scaler is not None:
        K_surface = None if hand == "plate" else float(finger_stiffness(params.finger.nominal_contact, params.finger))
        regulator = add_cor_regulator(b, obs, kin.GetOutputPort("hand_pose"), hand=params.hand_trajectory,
                                      contact_point_EE=_contact_point_EE(hand, params), K_H=float(K_hand0),
                                      surface_stiffness=K_surface, floor=params.contact.floor,
                                      dead_band=ELASTIC_COR_DEAD_BAND)
        b.Connect(regulator.GetOutputPort("hand_amplitude"), scaler.GetInputPort("hand_amplitude"))
    b.Connect(supervisor.GetOutputPort("hold"), ctrl.GetInputPort("hold"))
    b.Connect(supervisor.GetOutputPort("hold"), holding.GetInputPort("hold"))
    fp = ctrl_params.finger
    G = np.zeros((6, 12))
    G[0:3, 0:3] = np.eye(3)                      # p_C = p_WE + delta_x x_EE + Delta_H z_EE (85)
    G[0:3, 3:6] = fp.delta_x * np.eye(3)
    G[0:3, 9:12] = fp.Delta_H * np.eye(3)
    G[3:6, 3:6] = np.eye(3)                      # the push direction x_EE, tilted by (86)-(87)
    target = b.AddNamedSystem("hand_target", MatrixGain(G))
    b.Connect(ctrl.GetOutputPort("desired_hand_pose"), target.get_input_port())
    b.Connect(target.get_output_port(), follow.GetInputPort("task_target"))
    d0 = trajectory.derivatives(0.0)
    torque_poles = np.zeros(arm_params.n)
    if params.feed_external_torque:
        tau_ext_port = est_esp.GetOutputPort("tau_ext_estimate")
        if np.any(noise_esp > 0):   # the noise budget of ESP+'s tau_ext (``systems.elastic.torque_filter``)
            G = esp.external_torque_gain(d0[0], d0[1], arm.static_equilibrium_motor_positions(d0[0]), d0[1],
                                         np.asarray(d0[:5]), sigma=float(sigma_deg) if variable else None)
            torque_poles = noise_budget_poles(G, noise_esp, arm_params.vector("torque_limits"), k_O=params.k_O,
                                              period=esp.period, budget=params.external_torque_noise_budget)
        if np.any(torque_poles > 0):
            filt = b.AddNamedSystem("external_torque_filter", ExternalTorqueFilter(torque_poles, esp.period))
            b.Connect(tau_ext_port, filt.get_input_port())
            tau_ext_port = filt.get_output_port()
        b.Connect(tau_ext_port, esp.GetInputPort("external_torque"))
    else:
        zero = b.AddNamedSystem("no_external_torque", ConstantVectorSource(np.zeros(arm_params.n)))
        b.Connect(zero.get_output_port(), esp.GetInputPort("external_torque"))
    adaptation_meta = {}
    if adapt_stiffness:
        lo, hi, grid, rho = admissible_stiffness(hand, params, trajectory.derivatives(0.0)[0])
        adaptation_meta = dict(admissible_sigma=(lo, hi), sigma_grid=grid, sigma_spectral_radius=rho)
        adapt = b.AddNamedSystem("stiffness_adaptation", StiffnessAdaptation(
            arm_params.n, float(np.clip(sigma_deg, lo, hi)), lo, hi, cycle=params.hand_trajectory.T,
            t_first=params.adaptation_start, rate=params.vsa_rate, tol=params.adaptation_tol))
        b.Connect(arm.ports["applied_motor_torque"], adapt.GetInputPort("motor_torque"))
        b.Connect(arm.ports["motor_state"], adapt.GetInputPort("motor_state"))
        b.Connect(adapt.GetOutputPort("stiffness_setting"), arm.ports["stiffness_setting"])
        b.Connect(adapt.GetOutputPort("stiffness_setting"), esp.GetInputPort("stiffness_setting"))
        sigma_port = adapt.GetOutputPort("stiffness_setting")
    elif inputs:   # the commanded setting from the diagram's input port, through the adjusters' lag
        lag = b.AddNamedSystem("stiffness_adjusters", FirstOrderLowPassFilter(VSA_LAG, 1))
        b.ExportInput(lag.get_input_port(), "stiffness_setting")
        b.Connect(lag.get_output_port(), arm.ports["stiffness_setting"])
        b.Connect(lag.get_output_port(), esp.GetInputPort("stiffness_setting"))
        sigma_port = lag.get_output_port()
    else:
        sigma_port = b.AddNamedSystem("stiffness_setting", ConstantVectorSource([float(sigma_deg)])).get_output_port()
    ports = {"ball": ball.GetOutputPort("ball_state"), "sigma": sigma_port, "est": obs.GetOutputPort("ball_position_filtered"),
             "pose": kin.GetOutputPort("hand_pose"), "x": arm.ports["link_state"], "m": arm.ports["motor_state"],
             "tau": arm.ports["joint_torque"], "u": arm.ports["applied_motor_torque"],
             "flags": ball.GetOutputPort("contact_flags"), "wrench": ball.GetOutputPort("contact_wrench_EE"),
             "wrench_hat": est_obs.GetOutputPort("contact_wrench_EE"), "qd": holding.GetOutputPort("desired_trajectory"),
             "hold": supervisor.GetOutputPort("hold_state"),
             "sp": sp.get_output_port()}
    if regulator is not None:
        ports.update(cor=regulator.GetOutputPort("cor_estimate"), amp=regulator.GetOutputPort("hand_amplitude"))
    logs = {}
    for name, port in ports.items():
        sink = b.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), LOG_PERIOD))
        b.Connect(port, sink.get_input_port())
        logs[name] = sink
    diagram = b.Build()
    diagram.set_name("elastic_arm_dribbling")

    sim = make_simulator(diagram, params.simulator_config)
    root = sim.get_mutable_context()
    if params.joint_torque_noise > 0:   # seeds the noise source; it also resets every state: set them after
        diagram.SetRandomContext(root, RandomGenerator(int(seed)))
    arm.set_state(root, d0[0], d0[1], arm.static_equilibrium_motor_positions(d0[0]), d0[1])
    ball.set_ball_state(ball.GetMyMutableContextFromRoot(root), ball_p, velocity=ball_v)
    if inputs:
        lag.set_initial_output_value(lag.GetMyMutableContextFromRoot(root), [float(sigma_deg)])
    return ElasticArmDribbling(diagram=diagram, simulator=sim, arm=arm, ball=ball, observer=obs,
                               adaptation=adapt if adapt_stiffness else None, logs=logs, stiffness=stiffness,
                               arm_params=arm_params, trajectory=trajectory, plan=plan, K_eff0=float(K_eff0),
                               K_hand0=float(K_hand0), adaptation_meta=adaptation_meta,
                               external_torque_poles=torque_poles)


def simulate_elastic_arm_dribbling(*, duration: float, sigma_deg: float, hand: str = "plate",
                                   adapt_stiffness: bool = False, setpoints: Iterable[Sequence[float]] | None = None,
                                   seed: int = 0, params: ElasticArmDribbleParams | None = None) -> ElasticArmDribbleResult:
    """Dribble with the elastic arm (module docstring) for ``duration`` seconds at the HASy
    stiffness setting ``sigma_deg`` in [0, 10] deg, with the rigid ``"plate"`` or the elastic
    ``"fingers"`` hand.

    ``seed`` seeds the joint-torque noise (``params.joint_torque_noise``). ESP+ receives the
    tau_ext estimated from the joint torques (``params.feed_external_torque``). The run ends early with
    ``ball_lost`` when the hand has had no contact for two cycles. ``setpoints``: a schedule
    [(t, phi_des, d_des), ...] of the horizontal set-point of (85)-(87) (default the dribbling point).

    ``adapt_stiffness``: the springs become variable (``hasy_springs`` at the setting sigma(t),
    ``ElasticTransmission(spring_family=...)``, ESP+ with the same springs each tick) and a
    ``StiffnessAdaptation`` searches, cycle by cycle, the sigma of least measured peak motor power
    within the settings whose 1-DoF exact map (``limit_cycle`` at K_H(sigma), K_eff at the start
    posture, in series with the fingers) has |lambda| <= 1 - ``params.stability_margin``;
    ``sigma_deg`` is the start value. ``meta["admissible_sigma"]`` holds the interval,
    ``meta["sigma_spectral_radius"]`` the map over the sigma grid and ``meta["adaptation"]`` the
    search's outcome at the end of the run: ``sigma`` (its present target or result),
    ``evaluations``, ``done`` (False: the run ended before the search did, ``sigma`` is no
    optimum) and ``bound`` ("lo" / "hi" when the search closed in on an end of the admissible
    interval: the optimum is at or beyond that end, a bound, not an interior minimum; else None).
    """
    built = build_elastic_arm_dribbling(duration=duration, sigma_deg=sigma_deg, hand=hand,
                                        adapt_stiffness=adapt_stiffness, setpoints=setpoints, seed=seed, params=params)
    sim, root, ball, logs = built.simulator, built.simulator.get_mutable_context(), built.ball, built.logs
    stiffness, arm_params, plan, adapt = built.stiffness, built.arm_params, built.plan, built.adaptation
    K_eff0, K_hand0, adaptation_meta = built.K_eff0, built.K_hand0, built.adaptation_meta
    params = ElasticArmDribbleParams() if params is None else params
    hp = params.hand_trajectory
    monitor, memory = lost_ball_monitor(ball, hp.T, t_first_contact_max=hp.ramp_duration + 3 * hp.T,
                                        hold_duration=params.hold_duration)
    if params.stop_when_lost:
        sim.set_monitor(monitor)
    wall = _time.perf_counter()
    failure = reason = None
    try:
        status = advance_with_push(sim, ball, duration, params.ball_push)
        if memory["lost"] or status.reason() == SimulatorStatus.ReturnReason.kReachedTerminationCondition:
            lost_at = memory["lost_time"] if memory["lost_time"] is not None else root.get_time()
            failure, reason = BALL_LOST, f"no hand contact for more than two cycles (detected at t = {lost_at:.3f} s)"
    except EtaSolverError as err:     # the controller cannot solve (38): the run ends there, the ball is not lost
        failure, reason = CONTROLLER, f"ESP+ failed at t = {root.get_time():.3f} s: {err}"
    wall = _time.perf_counter() - wall
    lost = failure == BALL_LOST

    def data(name):
        return logs[name].FindLog(root).data().T

    n = arm_params.n
    t = logs["ball"].FindLog(root).sample_times()
    x, m, u = data("x"), data("m"), data("u")
    wrench = data("wrench")
    pose = data("pose")
    R = pose[:, 3:12].reshape(-1, 3, 3, order="F")
    force_W = np.einsum("kij,kj->ki", R, wrench[:, :3])
    sigma_t = data("sigma")[:, 0]
    if adapt_stiffness:   # the springs at the logged setting
        K_eff = np.array([stiffness.at(qq, ss).K_eff for qq, ss in zip(x[::10, :n], sigma_t[::10])])
    else:                 # the arm's own springs (the HASy ones at sigma_deg, or the quasi-rigid ones)
        K_eff = np.array([stiffness.at(qq).K_eff for qq in x[::10, :n]])
    K_eff = np.interp(t, t[::10], K_eff)
    ball_pos = data("ball")[:, :3]
    if adapt is not None:   # (adapt_stiffness) the search's outcome: a result at an end of the interval is a bound
        st = adapt.GetOutputPort("adaptation_state").Eval(adapt.GetMyContextFromRoot(root))
        adaptation_meta["adaptation"] = dict(sigma=float(st[0]), evaluations=int(st[2]), done=bool(st[3] > 0.5),
                                             bound={-1.0: "lo", 1.0: "hi"}.get(float(st[4])))
    meta = dict(sigma_deg=float(sigma_deg), hand=hand, seed=int(seed), duration=float(duration),
                simulated=float(root.get_time()), steps=int(sim.get_num_steps_taken()),
                plan_peak_ratio=plan.peak_ratio.tolist(), plan_link_peak_ratio=plan.link_peak_ratio.tolist(),
                plan_exceeded=plan.exceeded, plan_report=plan.report(), K_eff_nominal=float(K_eff0),
                K_hand_nominal=float(K_hand0), adapt_stiffness=bool(adapt_stiffness),
                external_torque_filter_corners=pole_corner(built.external_torque_poles, LOG_PERIOD).tolist(),
                **adaptation_meta,
                ball_drift=float(np.max(np.hypot(ball_pos[:, 0] - params.dribble_point[0],
                                                  ball_pos[:, 1] - params.dribble_point[1]))),
                safe_hold=safe_hold_report(t, data("hold"), motor_torque=u, joint_speed=x[:, n:], hand_position=pose[:, :3]),
                **({"cor_estimate": data("cor"), "hand_amplitude": data("amp")} if "cor" in logs else {}))
    return ElasticArmDribbleResult(
        t=t, ball_position=ball_pos, ball_position_estimate=data("est"), hand_pose=pose, q=x[:, :n],
        theta=m[:, :n], q_desired=data("qd")[:, :n], joint_torque=data("tau"), motor_torque=u,
        motor_power=np.sum(u * m[:, n:], axis=1), contact_force=force_W, contact_flags=data("flags"),
        contact_wrench_estimate=data("wrench_hat"), sigma_deg=sigma_t, K_eff=K_eff,
        ball_lost=lost, lost_time=float(memory["lost_time"] if memory["lost_time"] is not None else root.get_time())
        if lost else float("nan"), wall_time=wall,
        failure=failure, reason=reason, meta=meta)


@dataclass(frozen=True)
class DribbleElasticArmScenario:
    """The CLI ``dribble-elastic-arm``: one run of ``duration`` s at ``sigma_deg`` with ``hand``
    ("fingers" or "plate") and ``seed``, and (``compare``) the 1-DoF prediction table at
    ``compare_sigmas`` with runs of ``compare_duration`` s (``elastic_arm_study``).

    Attributes:
        duration: simulated time of the run [s], > 0.
        sigma_deg: the stiffness setting sigma of the HASy springs [deg], in [0, 10].
        hand: "fingers" (the elastic hand) or "plate" (a rigid plate).
        seed: seed of the joint-torque noise, integer >= 0.
        params: everything else of the run (``ElasticArmDribbleParams``).
        compare: also compute the 1-DoF prediction table (one run per ``compare_sigmas``:
            minutes).
        compare_sigmas: the stiffness settings of the prediction table [deg], each in [0, 10].
        compare_duration: simulated time of each run of the table [s], > 0.
    """

    duration: float = 10.0
    sigma_deg: float = 0.0
    hand: str = "fingers"
    seed: int = 0
    params: ElasticArmDribbleParams = ElasticArmDribbleParams()
    compare: bool = True
    compare_sigmas: tuple[float, ...] = (0.0, 2.5, 5.0, 10.0)
    compare_duration: float = 10.0

    def __post_init__(self):
        check_fields(self)
        require_positive("DribbleElasticArmScenario.duration", self.duration)
        require_range("DribbleElasticArmScenario.sigma_deg", self.sigma_deg, *SIGMA_RANGE_DEG)
        if self.hand not in HANDS:
            raise ValueError(f"DribbleElasticArmScenario.hand = {self.hand!r} is not one of {HANDS}")
        require_int("DribbleElasticArmScenario.seed", self.seed, 0)
        for s in self.compare_sigmas:
            require_range("DribbleElasticArmScenario.compare_sigmas[i]", s, *SIGMA_RANGE_DEG)
        require_positive("DribbleElasticArmScenario.compare_duration", self.compare_duration)
