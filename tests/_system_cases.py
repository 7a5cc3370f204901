"""The LeafSystem cases of the project, shared by the tests over every system
(``test_system_docs.py``: port blocks and feedthrough; ``test_state_in_context.py``: results
independent of the call order). One small construction per system; conditional ports switched on
(EspController's ``external_torque`` and ``stiffness_setting``, ...)."""
import functools

import numpy as np

from systems.catching.arm_planner import ArmCatchPlanner
from systems.catching.ballistic import BallisticPath
from systems.catching.camera import BallCamera
from systems.catching.catch_box import ArmBoxBall3D, BoxBall3D
from systems.catching.estimator import BallisticEstimator
from systems.catching.estimator3d import BallisticEstimator3D
from systems.catching.joint_path import JointPath, Segment, quintic_coefficients
from systems.catching.motion_generator import EndEffectorMotionGenerator
from systems.catching.online_planner import OnlineCatchPlanner
from systems.catching.planner import CatchPlanner, plan_following_motion
from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.settings import CatchSettings
from systems.catching.stereo import StereoBallCamera, StereoParams
from systems.control.impedance import CartesianImpedanceController
from systems.control.joint_impedance import JointImpedanceController
from systems.disturbances import (
    AccelerationPattern,
    AccelerationProfile,
    ForcePulse,
    RandomAcceleration,
    WrenchPulse,
)
from systems.dribbling.ball1d import HybridBall1D
from systems.dribbling.ball6d import ArmBall6D, Ball6D
from systems.dribbling.controller import DribblingController, SetpointSchedule
from systems.dribbling.energy_regulation import AmplitudeScaledTrajectory, CorEnergyRegulator
from systems.dribbling.exact_ball1d import ExactBall1D
from systems.dribbling.hand import HandTrajectory
from systems.dribbling.hand_kinematics import BodyFrameKinematics, HandKinematics
from systems.dribbling.observer1d import SlidingModeBallObserver1D
from systems.dribbling.observer3d import BallObserver3D, BallObserver3DParams
from systems.dribbling.safe_hold import BallLossSupervisor, HoldingTrajectory
from systems.elastic.arm import (
    ArmParams,
    ElasticJointArm,
    ElasticTransmission,
    hasy_arm_params,
    hasy_springs,
    lwr_arm_params,
)
from systems.elastic.baselines import FeedbackLinearizationFSF, PDPlus, TomeiMotorPD
from systems.elastic.esp import EspController
from systems.elastic.springs import LinearSpring
from systems.elastic.stiffness_adaptation import StiffnessAdaptation
from systems.elastic.task_correction import TaskCorrectedTrajectory
from systems.elastic.torque_filter import ExternalTorqueFilter
from systems.elastic.trajectory import DesiredTrajectorySource, SinusoidTrajectory
from systems.sensing.acceleration_observer import AccelerationObserver
from systems.sensing.force_sensor import WristForceTorqueSensor
from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
from systems.sensing.sensor_faults import SensorFault, SensorFaultParams
from systems.sensing.wrench_estimator import ContactWrenchEstimator


@functools.cache
def _hasy():
    return ElasticJointArm(hasy_arm_params())


@functools.cache
def _lwr():
    return ElasticJointArm(lwr_arm_params())


def _one_joint():
    return ElasticJointArm(ArmParams(springs=(LinearSpring(200.0),), B=(0.5,),
                                     model="single_elastic_joint.urdf", name="joint"))


def _online_planner():
    c = quintic_coefficients(np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2), np.zeros(2), np.zeros(2), 0.5)
    path = JointPath(tuple(Segment(t, t + 0.5, "quintic", c) for t in (-0.5, 0.0, 0.5)))
    return OnlineCatchPlanner(CatchSettings(), path, plan_following_motion())


def _hand():
    return _lwr().plant.GetBodyByName("hand")


# One small construction per system; conditional ports switched on (EspController's
# ``external_torque``, Ball6D's ``hand_spatial_force``).
FACTORIES = {
    "RelativeBouncingBall": lambda: RelativeBouncingBall(0.35),
    "EndEffectorMotionGenerator": lambda: EndEffectorMotionGenerator(
        BallisticPath(u_r=0.1, w_r=0.2, nu_r=3.5, alpha_r=np.radians(50), t_r=-0.35)),
    "CatchPlanner": lambda: CatchPlanner(),
    "BallCamera": lambda: BallCamera(body_index=_hand().index()),
    "OnlineCatchPlanner": lambda: _online_planner(),
    "ArmCatchPlanner": lambda: ArmCatchPlanner(),
    "BallisticEstimator": lambda: BallisticEstimator([-1.77, 0.525, 4.5, 0.65, -0.534]),
    "StereoBallCamera": lambda: StereoBallCamera(StereoParams(dropout=0.2, outlier_rate=0.05), seed=3),
    "BallisticEstimator3D": lambda: BallisticEstimator3D(StereoParams(), min_measurements=3, init_window=4),
    "ElasticTransmission": lambda: ElasticTransmission(hasy_arm_params(), spring_family=hasy_springs),
    "EspController": lambda: EspController(ElasticJointArm(hasy_arm_params(), spring_family=hasy_springs),
                                           external_torque_input=True, stiffness_input=True),
    "DesiredTrajectorySource": lambda: DesiredTrajectorySource(SinusoidTrajectory(np.zeros(5), 0.1, 3.0)),
    "ExternalTorqueFilter": lambda: ExternalTorqueFilter([0.0, 0.5, 0.99]),
    "TomeiMotorPD": lambda: TomeiMotorPD(_hasy(), K_P=200.0, K_D=10.0),
    "PDPlus": lambda: PDPlus(_hasy(), K_P=300.0, K_D=20.0),
    "FeedbackLinearizationFSF": lambda: FeedbackLinearizationFSF(_one_joint()),
    "Ball6D": lambda: Ball6D(),
    "ArmBall6D": lambda: ArmBall6D(BodyFrameKinematics(_lwr().plant, _hand())),
    "DribblingController": lambda: DribblingController(),
    "CorEnergyRegulator": lambda: CorEnergyRegulator(),
    "AmplitudeScaledTrajectory": lambda: AmplitudeScaledTrajectory(np.zeros(5), 0.17),
    "BallLossSupervisor": lambda: BallLossSupervisor(),
    "HoldingTrajectory": lambda: HoldingTrajectory(np.zeros(5), np.ones(5)),
    "SetpointSchedule": lambda: SetpointSchedule([(0.0, 0.0, 0.6), (5e-4, 0.1, 0.5)]),
    "SlidingModeBallObserver1D": lambda: SlidingModeBallObserver1D(),
    "HandTrajectory": lambda: HandTrajectory(),
    "HandKinematics": lambda: HandKinematics(_lwr().plant, _hand()),
    "BallObserver3D": lambda: BallObserver3D(params=BallObserver3DParams(lateral_update="kalman")),
    "HybridBall1D": lambda: HybridBall1D(),
    "ExactBall1D": lambda: ExactBall1D(),
    "ContactWrenchEstimator": lambda: ContactWrenchEstimator(max_sample_delay=2e-3),
    "JointTorqueWrenchEstimator": lambda: JointTorqueWrenchEstimator(50.0, model="hasy_arm_5dof.urdf", max_sample_delay=2e-3),
    "StiffnessAdaptation": lambda: StiffnessAdaptation(5, 0.0, 0.0, 10.0, cycle=0.52),
    "TaskCorrectedTrajectory": lambda: TaskCorrectedTrajectory("hasy_arm_5dof.urdf", "hand", [0, 0, -0.1], [1, 0, 0]),
    "WristForceTorqueSensor": lambda: WristForceTorqueSensor(_lwr().plant),
    "AccelerationObserver": lambda: AccelerationObserver(),
    "SensorFault": lambda: SensorFault(2, SensorFaultParams(latency=2e-3, dropout=0.3, bias=(0.1, -0.2),
                                                            noise_std=(0.05, 0.0), seed=3)),
    "CartesianImpedanceController": lambda: CartesianImpedanceController(lwr_arm_params()),
    "JointImpedanceController": lambda: JointImpedanceController(lwr_arm_params()),
    "BoxBall3D": lambda: BoxBall3D(),
    "ArmBoxBall3D": lambda: ArmBoxBall3D(_lwr().plant),
    "WrenchPulse": lambda: WrenchPulse(_lwr().plant, "hand", [1.0, 2.0, 3.0, 0.1, 0.2, 0.3], (0.0, 0.1)),
    "ForcePulse": lambda: ForcePulse(_hand().index(), np.zeros(3), [0.0, 0.0, 1.0], 10.0, 0.0, 0.1),
    "AccelerationPattern": lambda: AccelerationPattern(lambda t: (20.0, 30.0)),
    "RandomAcceleration": lambda: RandomAcceleration(AccelerationProfile(5.0, 6.0, 1.0, (50.0,), (0.0,))),
}
