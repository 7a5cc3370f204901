"""Skeleton diagrams: the ceiling of a pydrake design (benchmarks only, not tests).

A skeleton has the same systems, ports, port sizes, state sizes, event rates, witness functions and
loggers as a project diagram, but every Python callback does nothing beyond what Drake needs
(outputs set from a constant, zero derivatives, update handlers that return at once, witnesses
that return a constant). C++ systems (MultibodyPlant, Drake primitives, loggers) stay as they are.
Simulated with the same integrator settings, it shows how fast the design can be in pydrake at
all: what the project's callbacks cost on top of pydrake's own per-call overhead.

The continuous skeletons' zero derivatives change the integrator's step sequence, so the
ceiling is reported at the project's step count: the skeleton's wall time per integrator step
times the project's steps (``ceiling_rtf``).
"""
from __future__ import annotations

import time

import numpy as np
from pydrake.systems.framework import (
    DiagramBuilder,
    InputPortIndex,
    LeafSystem,
    PublishEvent,
    WitnessFunctionDirection,
)
from pydrake.systems.primitives import Gain, LogVectorOutput


class SkeletonSource(LeafSystem):
    """A source whose output (``size``) depends on time only and is a constant."""

    def __init__(self, size: int, name: str = "source"):
        super().__init__()
        self.set_name(name)
        value = np.zeros(size)
        self.DeclareVectorOutputPort("y", size, lambda c, o: o.SetFromVector(value),
                                     prerequisites_of_calc={self.time_ticket()})


class SkeletonContinuous(LeafSystem):
    """``n`` continuous states with zero derivatives, vector inputs, a state output plus constant
    outputs (zeros, or ``values``), and ``witnesses`` witness functions that never trigger."""

    def __init__(self, n: int, inputs, outputs, *, values=None, witnesses: int = 0, name: str = "continuous"):
        super().__init__()
        self.set_name(name)
        self.DeclareContinuousState(n)
        self._inputs = [self.DeclareVectorInputPort(f"u{k}", m) for k, m in enumerate(inputs)]
        self.DeclareVectorOutputPort("x", n, lambda c, o: o.SetFromVector(c.get_continuous_state_vector().CopyToVector()),
                                     prerequisites_of_calc={self.xc_ticket()})
        for k, m in enumerate(outputs):
            value = np.zeros(m) if values is None or values[k] is None else np.asarray(values[k], float)
            # like the project's outputs, each depends on the state and the inputs
            self.DeclareVectorOutputPort(f"y{k}", m, lambda c, o, v=value: o.SetFromVector(v))
        self._zero = np.zeros(n)
        self._witnesses = [self.MakeWitnessFunction(f"w{k}", WitnessFunctionDirection.kPositiveThenNonPositive,
                                                    lambda c: 1.0, PublishEvent(lambda c, e: None))
                           for k in range(witnesses)]

    def DoCalcTimeDerivatives(self, context, derivatives):
        for port in self._inputs:     # the project's systems read their inputs at every stage
            port.Eval(context)
        derivatives.get_mutable_vector().SetFromVector(self._zero)

    def DoGetWitnessFunctions(self, context):
        return self._witnesses


class SkeletonDiscrete(LeafSystem):
    """Discrete state groups of the given sizes, vector inputs, a periodic discrete update every
    ``period`` that reads its inputs and returns, and one state output per group."""

    def __init__(self, groups, inputs, period: float, *, name: str = "discrete"):
        super().__init__()
        self.set_name(name)
        self._inputs = [self.DeclareVectorInputPort(f"u{k}", m) for k, m in enumerate(inputs)]
        idx = [self.DeclareDiscreteState(m) for m in groups]
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        for k, g in enumerate(idx):
            self.DeclareStateOutputPort(f"x{k}", g)

    def _update(self, context, discrete_state):
        for port in self._inputs:
            port.Eval(context)


def run(diagram, simulator_factory, duration: float, prepare=None):
    """(real-time factor, integrator steps, wall time per step) of ``duration`` from t = 0;
    ``prepare(simulator)`` may set the initial state."""
    sim = simulator_factory(diagram)
    if prepare is not None:
        prepare(sim)
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    steps = sim.get_num_steps_taken()
    return duration / wall, steps, wall / max(steps, 1)


def ceiling_rtf(duration: float, project_steps: int, skeleton_wall_per_step: float) -> float:
    """The skeleton's real-time factor at the project's number of integrator steps."""
    return duration / (project_steps * skeleton_wall_per_step)


def dribbling_1dof_skeleton(log_period: float = 1e-3):
    """The Fig. 20 diagram's skeleton (``diagrams.dribbling.one_dof.build_dribbling_1dof_diagram``):
    hand (time-only output, 3), ball (2 continuous states, input 3, outputs 2/1/1, the floor
    witness), Gain(-1), observer (1 kHz, discrete groups 2/1/1, inputs 1 and 3, outputs 2 and 1),
    seven 1 ms loggers on the same ports."""
    b = DiagramBuilder()
    hand = b.AddSystem(SkeletonSource(3, "hand"))
    ball = b.AddSystem(SkeletonContinuous(2, [3], [1, 1], witnesses=1, name="ball"))
    neg = b.AddSystem(Gain(-1.0, 1))
    obs = b.AddSystem(SkeletonDiscrete([2, 1, 1], [1, 3], 1e-3, name="observer"))
    b.Connect(hand.get_output_port(), ball.get_input_port(0))
    b.Connect(ball.GetOutputPort("y0"), neg.get_input_port())
    b.Connect(neg.get_output_port(), obs.get_input_port(0))
    b.Connect(hand.get_output_port(), obs.get_input_port(1))
    for port in (ball.GetOutputPort("x"), hand.get_output_port(), ball.GetOutputPort("y0"), ball.GetOutputPort("y1"),
                 obs.GetOutputPort("x0"), obs.GetOutputPort("x1"), neg.get_output_port()):
        LogVectorOutput(port, b, log_period)
    return b.Build()


class SkeletonSpatialForces(LeafSystem):
    """An abstract output of a constant (empty-force) list of ExternallyAppliedSpatialForce, time-only."""

    def __init__(self, body_index, name: str = "pulse"):
        super().__init__()
        from pydrake.common.value import AbstractValue
        from pydrake.multibody.math import SpatialForce
        from pydrake.multibody.plant import ExternallyAppliedSpatialForce

        self.set_name(name)
        f = ExternallyAppliedSpatialForce()
        f.body_index = body_index
        f.F_Bq_W = SpatialForce(np.zeros(3), np.zeros(3))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([f]),
                                       lambda c, o: o.set_value([f]), prerequisites_of_calc={self.time_ticket()})


def esp_closed_loop_skeleton(arm_params, q0, log_period: float = 1e-3, holding_torque=None):
    """The impact experiment's skeleton (``diagrams.esp.experiments._run``): the arm's real
    MultibodyPlant; the transmission (2n continuous states, inputs motor_torque n and link_state 2n,
    outputs joint_torque and applied_motor_torque n) and the 1 kHz controller (inputs link_state,
    motor_state 2n each, desired 5n; output n) as skeletons; the desired-trajectory and
    force-pulse sources; five 1 ms loggers. Returns ``(diagram, plant, plant_instance)``."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph

    from systems.common.models import add_model

    b = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(b, 0.0)
    inst = add_model(plant, arm_params.model)[0]
    if plant.num_actuators() == 0:
        for i in plant.GetJointIndices(inst):
            j = plant.get_joint(i)
            if j.num_velocities() == 1:
                plant.AddJointActuator(f"{j.name()}_actuator", j)
    plant.Finalize()
    n = plant.num_positions(inst)
    # the joint-torque output holds the links (``holding_torque``, e.g. g(q0)) or is zero
    tr = b.AddSystem(SkeletonContinuous(2 * n, [n, 2 * n], [n, n], values=[holding_torque, None],
                                        name="transmission"))
    ctrl = b.AddSystem(SkeletonDiscrete([n], [2 * n, 2 * n, 5 * n], 1e-3, name="controller"))
    des = b.AddSystem(SkeletonSource(5 * n, "desired"))
    pulse = b.AddSystem(SkeletonSpatialForces(plant.GetBodyByName("forearm", inst).index()))
    b.Connect(plant.get_state_output_port(inst), tr.get_input_port(1))
    b.Connect(tr.GetOutputPort("y0"), plant.get_actuation_input_port(inst))
    b.Connect(plant.get_state_output_port(inst), ctrl.get_input_port(0))
    b.Connect(tr.GetOutputPort("x"), ctrl.get_input_port(1))
    b.Connect(des.get_output_port(), ctrl.get_input_port(2))
    b.Connect(ctrl.GetOutputPort("x0"), tr.get_input_port(0))
    b.Connect(pulse.get_output_port(), plant.get_applied_spatial_force_input_port())
    for port in (plant.get_state_output_port(inst), tr.GetOutputPort("x"), tr.GetOutputPort("y1"),
                 tr.GetOutputPort("y0"), des.get_output_port()):
        LogVectorOutput(port, b, log_period)
    return b.Build(), plant, inst


class GenericSkeleton(LeafSystem):
    """The skeleton of a Python LeafSystem ``real``, built from its ports and its ``context`` (in a
    context of the real diagram): the same input and output ports (vector sizes, abstract values),
    direct feedthrough, continuous state size, discrete groups and unique periodic discrete update;
    derivatives zero, vector outputs zero, abstract outputs the real system's present value."""

    def __init__(self, real, context):
        super().__init__()
        from pydrake.systems.framework import PortDataType

        self.set_name(real.get_name())
        self._inputs = []
        for i in range(real.num_input_ports()):
            p = real.get_input_port(i)
            if p.get_data_type() == PortDataType.kVectorValued:
                self._inputs.append(self.DeclareVectorInputPort(p.get_name(), p.size()))
            else:
                self._inputs.append(self.DeclareAbstractInputPort(p.get_name(), p.Allocate()))
        for j in range(real.num_output_ports()):
            p = real.get_output_port(j)
            # the same direct feedthrough as the real system (else the skeleton has algebraic loops)
            deps = {self.all_state_ticket(), self.time_ticket()}
            deps |= {self.input_port_ticket(InputPortIndex(i)) for i in range(real.num_input_ports())
                     if real.HasDirectFeedthrough(i, j)}
            if p.get_data_type() == PortDataType.kVectorValued:
                value = np.zeros(p.size())
                self.DeclareVectorOutputPort(p.get_name(), p.size(), lambda c, o, v=value: o.SetFromVector(v),
                                             prerequisites_of_calc=deps)
            else:   # the real system's present value (a valid body index, say), held constant
                model = p.EvalAbstract(context).Clone()
                self.DeclareAbstractOutputPort(p.get_name(), model.Clone, lambda c, o, m=model: o.SetFrom(m),
                                               prerequisites_of_calc=deps)
        n = context.num_continuous_states()
        if n:
            self.DeclareContinuousState(n)
        self._zero = np.zeros(n)
        for g in range(context.num_discrete_state_groups()):
            self.DeclareDiscreteState(context.get_discrete_state(g).size())
        event = real.GetUniquePeriodicDiscreteUpdateAttribute()
        if event is not None:
            self.DeclarePeriodicDiscreteUpdateEvent(event.period_sec(), event.offset_sec(), self._update)

    def _read(self, context):
        for port in self._inputs:
            if port.HasValue(context):
                port.Eval(context)

    def _update(self, context, discrete_state):
        self._read(context)

    def DoCalcTimeDerivatives(self, context, derivatives):
        self._read(context)
        derivatives.get_mutable_vector().SetFromVector(self._zero)


def skeleton_of(diagram, root_context, cpp_systems, log_period: float = 1e-3):
    """The skeleton of a built flat ``diagram``: every Python LeafSystem replaced by its
    ``GenericSkeleton``, the C++ systems by those ``cpp_systems(builder)`` adds anew (a dict
    name -> system, built the same way so their ports match by index; the connections they make
    among themselves, e.g. plant and scene graph, are theirs), loggers re-added with
    ``log_period``, every other connection of ``diagram`` repeated."""
    from pydrake.systems.primitives import VectorLogSink

    b = DiagramBuilder()
    cpp = cpp_systems(b)
    new = {}
    for s in diagram.GetSystems():
        if s.get_name() in cpp:
            new[s] = cpp[s.get_name()]
        elif not isinstance(s, VectorLogSink):
            new[s] = b.AddSystem(GenericSkeleton(s, s.GetMyContextFromRoot(root_context)))
    for (in_sys, in_idx), (out_sys, out_idx) in diagram.connection_map().items():
        if isinstance(in_sys, VectorLogSink):
            LogVectorOutput(new[out_sys].get_output_port(int(out_idx)), b, log_period)
        elif not b.IsConnectedOrExported(new[in_sys].get_input_port(int(in_idx))):
            b.Connect(new[out_sys].get_output_port(int(out_idx)), new[in_sys].get_input_port(int(in_idx)))
    return b.Build(), cpp


def cloned_primitives(diagram, builder) -> dict:
    """Copies (``System.Clone``) of the Drake primitives of ``diagram`` (Gain, Adder, MatrixGain,
    ZeroOrderHold, TrajectorySource, ...; not the loggers) added to ``builder`` under their names:
    a part of ``skeleton_of``'s ``cpp_systems``."""
    from pydrake.systems.primitives import VectorLogSink

    out = {}
    for s in diagram.GetSystems():
        if type(s).__module__ == "pydrake.systems.primitives" and not isinstance(s, VectorLogSink):
            c = s.Clone()
            c.set_name(s.get_name())
            out[s.get_name()] = builder.AddSystem(c)
    return out


def captured_run(module, runner, *args, intercept: str = "make_simulator", **kwargs) -> dict:
    """Run ``runner(*args, **kwargs)`` (a project runner that builds its simulator through
    ``module.<intercept>``: ``make_simulator``, or a builder that returns the simulator first, such
    as the catching diagrams' ``_build`` -> (simulator, handles)) and return {"diagram", "sim",
    "result", "built", "args"} of that run ("built": what the intercepted function returned,
    "args": its (positional, keyword) arguments)."""
    out = {}
    orig = getattr(module, intercept)

    def grab(*a, **kw):
        built = orig(*a, **kw)
        sim = built[0] if isinstance(built, tuple) else built
        out.update(sim=sim, diagram=sim.get_system(), built=built, args=(a, kw))
        return built

    setattr(module, intercept, grab)
    try:
        out["result"] = runner(*args, **kwargs)
    finally:
        setattr(module, intercept, orig)
    return out


def tick_costs(diagram, root, calls: dict, n: int = 200) -> dict:
    """Median cost [us] of ``calls`` (subsystem name -> function(system, context)), each on a
    context of its own system whose inputs are fixed at their values in the running ``diagram``
    (time, state and parameters copied from it): only the system's own work is timed, not the
    upstream outputs it reads (no double counting between systems). Time, state and parameters
    are copied in again before each call, so that the system's own cached values are recomputed."""
    out = {}
    for name, call in calls.items():
        sys_ = diagram.GetSubsystemByName(name)
        live = sys_.GetMyContextFromRoot(root)
        ctx = sys_.CreateDefaultContext()
        ctx.SetTimeStateAndParametersFrom(live)
        for i in range(sys_.num_input_ports()):
            port = sys_.get_input_port(i)
            if port.HasValue(live):
                port.FixValue(ctx, port.EvalAbstract(live))
        times = []
        for _ in range(n):
            ctx.SetTimeStateAndParametersFrom(live)     # invalidates the system's own cached values
            t0 = time.perf_counter()
            call(sys_, ctx)
            times.append(time.perf_counter() - t0)
        out[name] = 1e6 * float(np.median(times))
    return out


def discrete_update(system, context):
    """The 1 kHz work of a discrete system (for ``tick_costs``)."""
    system.EvalUniquePeriodicDiscreteUpdate(context)


def time_derivatives(system, context):
    """The per-stage work of a continuous system (for ``tick_costs``)."""
    system.EvalTimeDerivatives(context)


def derivatives_and_outputs(*ports):
    """The per-stage work of a continuous system whose outputs ``ports`` (names) the plant or
    another system reads at every stage as well (for ``tick_costs``)."""
    def call(system, context):
        system.EvalTimeDerivatives(context)
        for name in ports:
            system.GetOutputPort(name).Eval(context)
    return call
