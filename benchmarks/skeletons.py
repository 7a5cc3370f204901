"""Skeleton diagrams: the ceiling of a pydrake design (benchmarks only, not tests).

A skeleton has the same systems, ports (names, sizes, types), direct feedthrough, states
(continuous, discrete groups, abstract), periodic event rates, witness functions and loggers as a
project diagram, but every Python callback does nothing beyond what Drake needs (outputs set from
a constant, zero derivatives, update handlers that return at once, witnesses that return a
constant). C++ systems (MultibodyPlant, Drake primitives, loggers) stay as they are. Simulated
with the same integrator settings, it shows how fast the design can be in pydrake at all: what
the project's callbacks cost on top of pydrake's own per-call overhead.

Every skeleton is ``skeleton_of`` a built project diagram (``GenericSkeleton`` per Python
LeafSystem), so it cannot drift from the diagram it mimics; ``tests/test_skeletons.py`` checks
the structure of each benchmarked pair, and the event times of every discrete system alone.
pydrake does not list a system's periodic events, only its unique periodic discrete update:
periodic unrestricted updates (``BallCamera``, ``OnlineCatchPlanner``) are named by the caller
(``skeleton_of(..., unrestricted=...)``).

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


class GenericSkeleton(LeafSystem):
    """The skeleton of a Python LeafSystem ``real``, built from its ports and its ``context`` (in a
    context of the real diagram): the same input and output ports (names, vector sizes, abstract
    values), direct feedthrough, continuous state size, discrete groups, abstract states (holding
    the real values), unique periodic discrete update and the periodic unrestricted updates named
    in ``unrestricted``; derivatives zero, abstract outputs the real system's present value, vector
    outputs zero (``outputs="zero"``) or the real system's present value (``outputs="present"``:
    e.g. a transmission's joint torque that holds the links, so that the plant rests as it does
    under the real controller). ``WitnessedSkeleton`` adds the real system's witness functions.

    Args:
        real: the Python LeafSystem; context: its context within a context of the real diagram.
        outputs: "zero" or "present" (see above).
        unrestricted: (period, offset) of each periodic unrestricted update of ``real``.
    """

    def __init__(self, real, context, *, outputs: str = "zero", unrestricted=()):
        super().__init__()
        from pydrake.systems.framework import PortDataType

        if outputs not in ("zero", "present"):
            raise ValueError(f"outputs = {outputs!r} is not one of ('zero', 'present')")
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
                value = np.zeros(p.size()) if outputs == "zero" else np.array(p.Eval(context), float)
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
        for k in range(context.num_abstract_states()):
            self.DeclareAbstractState(context.get_abstract_state(k).Clone())
        event = real.GetUniquePeriodicDiscreteUpdateAttribute()
        if event is not None:
            self.DeclarePeriodicDiscreteUpdateEvent(event.period_sec(), event.offset_sec(), self._update)
        for period, offset in unrestricted:
            self.DeclarePeriodicUnrestrictedUpdateEvent(float(period), float(offset), self._unrestricted_update)

    def _read(self, context):
        for port in self._inputs:
            if port.HasValue(context):
                port.Eval(context)

    def _update(self, context, discrete_state):
        self._read(context)

    def _unrestricted_update(self, context, state):
        self._read(context)

    def DoCalcTimeDerivatives(self, context, derivatives):
        self._read(context)
        derivatives.get_mutable_vector().SetFromVector(self._zero)


class WitnessedSkeleton(GenericSkeleton):
    """A ``GenericSkeleton`` with as many witness functions as ``real`` has in ``context``; they
    never trigger (a constant value) and their events do nothing. (A separate class: a Python
    ``DoGetWitnessFunctions`` is called at every step, which the real systems without witnesses
    do not pay.)"""

    def __init__(self, real, context, **kwargs):
        super().__init__(real, context, **kwargs)
        self._witnesses = [self.MakeWitnessFunction(f"w{k}", WitnessFunctionDirection.kPositiveThenNonPositive,
                                                    lambda c: 1.0, PublishEvent(lambda c, e: None))
                           for k in range(len(real.GetWitnessFunctions(context)))]

    def DoGetWitnessFunctions(self, context):
        return self._witnesses


def skeleton_of(diagram, root_context, cpp_systems, *, outputs: str = "zero", unrestricted=None):
    """The skeleton of a built flat ``diagram``: every Python LeafSystem replaced by its
    ``GenericSkeleton`` (``WitnessedSkeleton`` if it has witness functions; ``outputs`` as there,
    ``unrestricted``: {system name: [(period, offset), ...]} of periodic unrestricted updates),
    the C++ systems by those ``cpp_systems(builder)`` adds anew (a dict name -> system, built the
    same way so their ports match by index; the connections they make among themselves, e.g.
    plant and scene graph, are theirs), loggers by copies (``Clone``: the same publish period),
    every other connection of ``diagram`` repeated. Returns ``(skeleton diagram, cpp dict)``."""
    from pydrake.systems.primitives import VectorLogSink

    unrestricted = dict(unrestricted or {})
    b = DiagramBuilder()
    cpp = cpp_systems(b)
    new = {}
    for s in diagram.GetSystems():
        if s.get_name() in cpp:
            new[s] = cpp[s.get_name()]
        elif isinstance(s, VectorLogSink):
            new[s] = b.AddSystem(s.Clone())
        else:
            ctx = s.GetMyContextFromRoot(root_context)
            cls = WitnessedSkeleton if s.GetWitnessFunctions(ctx) else GenericSkeleton
            new[s] = b.AddSystem(cls(s, ctx, outputs=outputs, unrestricted=unrestricted.pop(s.get_name(), ())))
    if unrestricted:
        raise ValueError(f"unrestricted names systems that are not Python systems of the diagram: {sorted(unrestricted)}")
    for (in_sys, in_idx), (out_sys, out_idx) in diagram.connection_map().items():
        if not b.IsConnectedOrExported(new[in_sys].get_input_port(int(in_idx))):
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
