"""Every LeafSystem of ``systems/`` documents its ports in a ``.. pydrake_system::`` block of its
class docstring (the format of pydrake's own Python systems), and the block matches the ports
the constructor declares: the same names in the same order. Systems with conditional ports are
built in the configuration that declares them. Every output's direct feedthrough matches a
stated table (``FEEDTHROUGH``)."""
import importlib
import inspect
import pkgutil

import numpy as np
import pytest
from pydrake.systems.framework import LeafSystem

import systems
from systems.disturbances import AccelerationPattern
from systems.elastic.arm import ElasticJointArm, ElasticTransmission, hasy_arm_params, hasy_springs
from systems.elastic.esp import EspController
from tests._system_cases import FACTORIES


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


# ---- honest feedthrough ----------------------------------------------------------------------
# Per system case of FACTORIES: output -> the inputs it has direct feedthrough from; an output not
# listed has none (it is a function of state and time). Outputs that are held discrete state (the
# 1 kHz controllers and observers) have none by construction: that is what keeps the (83)
# compensation loop and the controller-plant loops free of algebraic loops.
FEEDTHROUGH = {
    "AccelerationObserver": {},
    "AccelerationPattern": {"gamma": {"relative_state"}},     # kind="unstable": reads nu
    # the contact laws read the hand's pose and twist at this instant (a plant state for ArmBall6D)
    "ArmBall6D": {out: {"plant_state"} for out in ("contact_wrench_EE", "contact_flags", "hand_spatial_force")},
    "Ball6D": {out: {"hand_pose", "hand_spatial_velocity"} for out in ("contact_wrench_EE", "contact_flags")},
    # the ball-box contact reads the box's pose and twist at this instant (a plant state for ArmBoxBall3D)
    "BoxBall3D": {out: {"box_pose", "box_spatial_velocity"} for out in ("box_force", "in_contact")},
    "ArmBoxBall3D": {out: {"plant_state"} for out in ("box_force", "in_contact", "box_pose", "hand_spatial_force")},
    "JointImpedanceController": {},
    "BallCamera": {},                                          # delivered images are state
    "BallObserver3D": {},
    "BallisticEstimator": {},
    "BallisticEstimator3D": {},                                # the estimate is a function of the state
    "CartesianImpedanceController": {},
    "CatchPlanner": {},                                        # the plan is abstract state
    # (79)-(83): the sensor reading minus the load (81) of the reading's sample time; the load
    # needs no sensor reading
    "ContactWrenchEstimator": {"contact_wrench_EE": {"wrench_S", "link_state", "joint_acceleration", "wrench_sample_time"},
                               "tau_ext_estimate": {"wrench_S", "link_state", "joint_acceleration", "wrench_sample_time"},
                               "load_wrench_S": {"link_state", "joint_acceleration", "wrench_sample_time"}},
    "DesiredTrajectorySource": {},
    "DribblingController": {"desired_hand_acceleration": {"hand_amplitude", "hand_shift"}},   # (84) at t, the inputs' A and shift
    "CorEnergyRegulator": {},
    "AmplitudeScaledTrajectory": {"desired_trajectory": {"nominal_trajectory"}},   # nominal scaled by the held k
    "BallLossSupervisor": {},
    "HoldingTrajectory": {"desired_trajectory": {"desired_trajectory"}},   # the pass-through before a hold
    # psi(theta - q) reads the link state (and the setting), never the motor torque; sat(u) is
    # the motor torque itself
    "ElasticTransmission": {"joint_torque": {"link_state", "stiffness_setting"},
                            "applied_motor_torque": {"motor_torque"}},
    "EndEffectorMotionGenerator": {"end_effector_kinematics": {"gamma"}},   # gamma_E of (17)
    "EspController": {},                                       # period 1 ms: held torque
    "ExactBall1D": {},
    "ExternalTorqueFilter": {"tau_ext_filtered": {"tau_ext_estimate"}},   # a s + (1 - a) x of the present sample
    "FeedbackLinearizationFSF": {},
    "ForcePulse": {},
    "HandKinematics": {"hand_pose": {"plant_state"}, "hand_spatial_velocity": {"plant_state"}},
    "HandTrajectory": {},
    "HybridBall1D": {"contact_force": {"hand_state"}, "phase": {"hand_state"}},   # the hand spring
    "JointTorqueWrenchEstimator": {},
    "OnlineCatchPlanner": {},
    "ArmCatchPlanner": {},
    "PDPlus": {},
    "RandomAcceleration": {},
    "RelativeBouncingBall": {},
    "SensorFault": {"faulty_signal": {"signal"}},          # with no latency the packet is the signal itself (its time stamp is state and time)
    "SetpointSchedule": {},
    "SlidingModeBallObserver1D": {},
    "StereoBallCamera": {},                                    # delivered image pairs are state
    "StiffnessAdaptation": {},
    "TaskCorrectedTrajectory": {"desired_trajectory": {"nominal_trajectory"}},   # nominal + held dq
    "TomeiMotorPD": {},
    "WrenchPulse": {"spatial_forces": {"body_poses"}},         # the body-frame wrench rotated to {W}
    "WristForceTorqueSensor": {"wrench_S_ideal": {"reaction_forces"}},   # the lag-free reading
}

# Configurations whose feedthrough differs from the FACTORIES case.
FEEDTHROUGH_VARIANTS = {
    "EspController(period=0)": (
        lambda: EspController(ElasticJointArm(hasy_arm_params(), spring_family=hasy_springs), period=0.0,
                              external_torque_input=True, stiffness_input=True),
        {"motor_torque": {"link_state", "motor_state", "desired_trajectory", "external_torque",
                          "stiffness_setting"}}),     # the continuous law is evaluated at every read
    "AccelerationPattern(kind='sine')": (
        lambda: AccelerationPattern(lambda t: (20.0, 30.0), kind="sine"), {}),   # a function of time
    "ElasticTransmission(fixed springs)": (
        lambda: ElasticTransmission(hasy_arm_params()),
        {"joint_torque": {"link_state"}, "applied_motor_torque": {"motor_torque"}}),
}


def _feedthrough(system) -> dict:
    out = {}
    for o in range(system.num_output_ports()):
        ins = {system.get_input_port(i).get_name() for i in range(system.num_input_ports())
               if system.HasDirectFeedthrough(i, o)}
        if ins:
            out[system.get_output_port(o).get_name()] = ins
    return out


def test_feedthrough_table_covers_every_case():
    assert set(FEEDTHROUGH) == set(FACTORIES)


@pytest.mark.parametrize("name", sorted(FACTORIES) + sorted(FEEDTHROUGH_VARIANTS))
def test_direct_feedthrough_is_as_stated(name):
    """HasDirectFeedthrough(input, output) for every pair, against the table: an output that
    depends only on state (and time) reports none, so it can never close a false algebraic loop."""
    if name in FEEDTHROUGH_VARIANTS:
        factory, expected = FEEDTHROUGH_VARIANTS[name]
        system = factory()
    else:
        system, expected = FACTORIES[name](), FEEDTHROUGH[name]
    assert _feedthrough(system) == expected


def test_catch_planner_builds_its_trajectory_once_per_state_change(monkeypatch):
    """The outputs depend on the abstract state alone: new times and a new estimate reuse the
    output's cache; a new state (a new plan) builds the trajectory once more."""
    from pydrake.trajectories import PiecewisePolynomial

    import systems.catching.planner as planner

    built = []

    class Counting:
        def __new__(cls, *args):
            return PiecewisePolynomial(*args)

        @staticmethod
        def CubicHermite(*args):
            built.append(1)
            return PiecewisePolynomial.CubicHermite(*args)

    monkeypatch.setattr(planner, "PiecewisePolynomial", Counting)
    plan = planner.plan_following_motion()
    cp = planner.CatchPlanner()
    ctx = cp.CreateDefaultContext()
    est = np.asarray(plan.settings.release(), float)
    ctx.SetAbstractState(0, {"estimate": est, "plan": plan, "plans": 1})
    port = cp.GetOutputPort("joint_trajectory")
    for k in range(3):
        ctx.SetTime(0.004 * k)
        cp.get_input_port(0).FixValue(ctx, est + 1e-3 * k)
        traj = port.Eval(ctx)
        assert cp.GetOutputPort("plan_info").Eval(ctx)[1] == plan.t_f
    assert len(built) == 1
    np.testing.assert_array_equal(traj.value(plan.t[7]), PiecewisePolynomial.CubicHermite(plan.t, plan.q, plan.qdot).value(plan.t[7]))
    ctx.SetAbstractState(0, {"estimate": est, "plan": plan, "plans": 2})
    port.Eval(ctx)
    assert len(built) == 2
