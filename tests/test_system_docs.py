"""Every LeafSystem of ``systems/`` documents its ports in a ``.. pydrake_system::`` block of its
class docstring (the format of pydrake's own Python systems), and the block matches the ports
the constructor declares: the same names in the same order. Systems with conditional ports are
built in the configuration that declares them."""
import functools
import importlib
import inspect
import pkgutil

import numpy as np
import pytest
from pydrake.systems.framework import LeafSystem

import systems
from systems.catching.ballistic import BallisticPath
from systems.catching.camera import BallCamera
from systems.catching.estimator import BallisticEstimator
from systems.catching.joint_path import JointPath, Segment, quintic_coefficients
from systems.catching.motion_generator import EndEffectorMotionGenerator
from systems.catching.online_planner import OnlineCatchPlanner
from systems.catching.planner import CatchPlanner, plan_following_motion
from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.settings import CatchSettings
from systems.control.impedance import CartesianImpedanceController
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
from systems.dribbling.exact_ball1d import ExactBall1D
from systems.dribbling.hand import HandTrajectory
from systems.dribbling.hand_kinematics import BodyFrameKinematics, HandKinematics
from systems.dribbling.observer1d import SlidingModeBallObserver1D
from systems.dribbling.observer3d import BallObserver3D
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
from systems.elastic.trajectory import ConstantTrajectory, DesiredTrajectorySource
from systems.sensing.acceleration_observer import AccelerationObserver
from systems.sensing.force_sensor import WristForceTorqueSensor
from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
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
    "BallisticEstimator": lambda: BallisticEstimator([-1.77, 0.525, 4.5, 0.65, -0.534]),
    "ElasticTransmission": lambda: ElasticTransmission(hasy_arm_params(), spring_family=hasy_springs),
    "EspController": lambda: EspController(ElasticJointArm(hasy_arm_params(), spring_family=hasy_springs),
                                           external_torque_input=True, stiffness_input=True),
    "DesiredTrajectorySource": lambda: DesiredTrajectorySource(ConstantTrajectory(np.zeros(5))),
    "TomeiMotorPD": lambda: TomeiMotorPD(_hasy(), K_P=200.0, K_D=10.0),
    "PDPlus": lambda: PDPlus(_hasy(), K_P=300.0, K_D=20.0),
    "FeedbackLinearizationFSF": lambda: FeedbackLinearizationFSF(_one_joint()),
    "Ball6D": lambda: Ball6D(),
    "ArmBall6D": lambda: ArmBall6D(BodyFrameKinematics(_lwr().plant, _hand())),
    "DribblingController": lambda: DribblingController(),
    "SetpointSchedule": lambda: SetpointSchedule([(0.0, 0.0, 0.6)]),
    "SlidingModeBallObserver1D": lambda: SlidingModeBallObserver1D(),
    "HandTrajectory": lambda: HandTrajectory(),
    "HandKinematics": lambda: HandKinematics(_lwr().plant, _hand()),
    "BallObserver3D": lambda: BallObserver3D(),
    "HybridBall1D": lambda: HybridBall1D(),
    "ExactBall1D": lambda: ExactBall1D(),
    "ContactWrenchEstimator": lambda: ContactWrenchEstimator(),
    "JointTorqueWrenchEstimator": lambda: JointTorqueWrenchEstimator(50.0, model="hasy_arm_5dof.urdf"),
    "StiffnessAdaptation": lambda: StiffnessAdaptation(5, 0.0, 0.0, 10.0, cycle=0.52),
    "TaskCorrectedTrajectory": lambda: TaskCorrectedTrajectory("hasy_arm_5dof.urdf", "hand", [0, 0, -0.1], [1, 0, 0]),
    "WristForceTorqueSensor": lambda: WristForceTorqueSensor(_lwr().plant),
    "AccelerationObserver": lambda: AccelerationObserver(),
    "CartesianImpedanceController": lambda: CartesianImpedanceController(lwr_arm_params()),
    "WrenchPulse": lambda: WrenchPulse(_lwr().plant, "hand", np.zeros(6), (0.0, 0.1)),
    "ForcePulse": lambda: ForcePulse(_hand().index(), np.zeros(3), [0.0, 0.0, 1.0], 10.0, 0.0, 0.1),
    "AccelerationPattern": lambda: AccelerationPattern(lambda t: (20.0, 30.0)),
    "RandomAcceleration": lambda: RandomAcceleration(AccelerationProfile(5.0, 6.0, 1.0, (50.0,), (0.0,))),
}


def parse_pydrake_system(doc: str) -> dict:
    """The ``.. pydrake_system::`` block of ``doc`` as {"name": str, "input_ports": [...],
    "output_ports": [...]} (missing port lists are empty). The block is the lines indented
    deeper than the directive after it."""
    lines = (doc or "").expandtabs().splitlines()
    starts = [i for i, line in enumerate(lines) if line.strip() == ".. pydrake_system::"]
    if len(starts) != 1:
        raise ValueError(f"expected one '.. pydrake_system::' block, found {len(starts)}")
    indent = len(lines[starts[0]]) - len(lines[starts[0]].lstrip())
    out = {"name": None, "input_ports": [], "output_ports": []}
    key = None
    for line in lines[starts[0] + 1:]:
        text = line.strip()
        if not text:
            continue
        if len(line) - len(line.lstrip()) <= indent:
            break
        if text.startswith("name:"):
            out["name"], key = text[len("name:"):].strip(), None
        elif text in ("input_ports:", "output_ports:"):
            key = text[:-1]
        elif text.startswith("- ") and key is not None:
            out[key].append(text[2:].strip())
        else:
            raise ValueError(f"unexpected line in the pydrake_system block: {text!r}")
    return out


def _port_names(system):
    return ([system.get_input_port(i).get_name() for i in range(system.num_input_ports())],
            [system.get_output_port(i).get_name() for i in range(system.num_output_ports())])


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_docstring_lists_the_declared_ports(name):
    system = FACTORIES[name]()
    assert type(system).__name__ == name
    block = parse_pydrake_system(type(system).__doc__)
    inputs, outputs = _port_names(system)
    assert block["name"] == name
    assert block["input_ports"] == inputs
    assert block["output_ports"] == outputs


def test_every_leaf_system_of_systems_is_covered():
    """A new LeafSystem anywhere in ``systems/`` needs a factory above (private bases such as
    ``_GainController`` are skipped: their concrete subclasses document the ports)."""
    found = set()
    for info in pkgutil.walk_packages(systems.__path__, "systems."):
        mod = importlib.import_module(info.name)
        found |= {cls.__name__ for _, cls in inspect.getmembers(mod, inspect.isclass)
                  if issubclass(cls, LeafSystem) and cls.__module__ == mod.__name__
                  and not cls.__name__.startswith("_")}
    assert found == set(FACTORIES)


def test_parser_reads_the_block_and_rejects_a_renamed_port():
    doc = """Summary.

    .. pydrake_system::

        name: Demo
        input_ports:
        - u
        output_ports:
        - y
        - z

    Prose.
    """
    assert parse_pydrake_system(doc) == {"name": "Demo", "input_ports": ["u"], "output_ports": ["y", "z"]}
    assert parse_pydrake_system(doc.replace("- u\n", "")) == {"name": "Demo", "input_ports": [],
                                                              "output_ports": ["y", "z"]}
    with pytest.raises(ValueError, match="one"):
        parse_pydrake_system("no block")

    class Renamed(LeafSystem):
        __doc__ = doc.replace("Demo", "Renamed")

        def __init__(self):
            super().__init__()
            self.DeclareVectorInputPort("u", 1)
            self.DeclareVectorOutputPort("y", 1, lambda c, o: None)
            self.DeclareVectorOutputPort("w", 1, lambda c, o: None)  # documented as "z"

    block = parse_pydrake_system(Renamed.__doc__)
    inputs, outputs = _port_names(Renamed())
    assert block["input_ports"] == inputs and block["output_ports"] != outputs
