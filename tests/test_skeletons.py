"""benchmarks/skeletons.py: each benchmarked skeleton has the structure of the diagram it mimics.

A skeleton is the ceiling of a design only if pydrake does the same work around it: the same
systems (by name), input and output ports (names, types, sizes), direct feedthrough, continuous
state size, discrete state groups, abstract states, witness functions, unique periodic discrete
update, connections and loggers as the project diagram, and every discrete system firing its
events at the same times. The event times are measured, not read: each system without
continuous state is simulated alone from its context in the diagram (inputs fixed at their
values there), and the times the simulator stops at are compared (pydrake lists no periodic
events but the unique discrete update, and BallCamera and OnlineCatchPlanner have periodic
unrestricted updates).
"""
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus, PortDataType

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
if str(BENCHMARKS) not in sys.path:     # benchmarks/ is a folder of scripts, not a package
    sys.path.insert(0, str(BENCHMARKS))

#: systems whose events are not measured alone (their inputs are bound to the diagram's scene graph)
_NOT_ALONE = ("MultibodyPlant", "SceneGraph")
HORIZON = 0.012   # [s]: two plan periods and more than two camera periods


def _key(system) -> str:
    """A system's name; a logger is named after the output it logs (its own name is generated)."""
    return system.get_name()


def _event_times(system, context) -> list:
    """Times [s, from the context's time] at which ``system`` alone stops over ``HORIZON``: its
    update and publish events (a system without continuous state steps from event to event)."""
    ctx = system.CreateDefaultContext()
    ctx.SetTimeStateAndParametersFrom(context)
    system.FixInputPortsFrom(system, context, ctx)
    sim = Simulator(system, ctx)
    t0, times = ctx.get_time(), []

    def monitor(c):
        times.append(round(c.get_time() - t0, 12))
        return EventStatus.Succeeded()

    sim.set_monitor(monitor)
    sim.Initialize()
    sim.AdvanceTo(t0 + HORIZON)
    return sorted(set(times))


def structure(diagram, root_context) -> dict:
    """Everything a skeleton must share with its diagram, per system name (module docstring)."""
    from pydrake.systems.primitives import VectorLogSink

    names = {}
    for (in_sys, in_idx), (out_sys, out_idx) in diagram.connection_map().items():
        if isinstance(in_sys, VectorLogSink):
            names[in_sys] = f"log of {out_sys.get_name()}.{out_sys.get_output_port(int(out_idx)).get_name()}"
    out = {}
    for s in diagram.GetSystems():
        ctx = s.GetMyContextFromRoot(root_context)

        def ports(n, get):
            return [(get(i).get_name(), get(i).get_data_type() == PortDataType.kVectorValued,
                     get(i).size()) for i in range(n)]

        event = s.GetUniquePeriodicDiscreteUpdateAttribute()
        info = dict(
            inputs=ports(s.num_input_ports(), s.get_input_port),
            outputs=ports(s.num_output_ports(), s.get_output_port),
            feedthrough=sorted((i, j) for i in range(s.num_input_ports()) for j in range(s.num_output_ports())
                               if s.HasDirectFeedthrough(i, j)),
            continuous=ctx.num_continuous_states(),
            discrete=[ctx.get_discrete_state(g).size() for g in range(ctx.num_discrete_state_groups())],
            abstract=ctx.num_abstract_states(),
            witnesses=len(s.GetWitnessFunctions(ctx)),
            discrete_update=None if event is None else (event.period_sec(), event.offset_sec()),
        )
        if ctx.num_continuous_states() == 0 and type(s).__name__ not in _NOT_ALONE:
            info["event_times"] = _event_times(s, ctx)
        name = names.get(s, s.get_name())
        assert name not in out, f"two systems named {name!r}"
        out[name] = info
    out["connections"] = sorted(
        ((names.get(i, i.get_name()), i.get_input_port(int(ii)).get_name()),
         (o.get_name(), o.get_output_port(int(oi)).get_name()))
        for (i, ii), (o, oi) in diagram.connection_map().items())
    return out


def assert_same_structure(real, real_context, skeleton):
    a = structure(real, real_context)
    b = structure(skeleton, skeleton.CreateDefaultContext())
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name] == b[name], f"{name}: the skeleton differs from the diagram"
    return a


def test_the_comparison_sees_a_difference():
    """A skeleton missing one feature of its diagram fails the comparison (each of: a port name,
    feedthrough, an event rate, a witness, an abstract state)."""
    from pydrake.common.value import AbstractValue
    from pydrake.systems.framework import DiagramBuilder, LeafSystem, PublishEvent, WitnessFunctionDirection
    from skeletons import GenericSkeleton, skeleton_of

    class Real(LeafSystem):
        def __init__(self, name="u", feedthrough=True, witness=True, abstract=True, period=2e-3):
            super().__init__()
            self.set_name("real")
            u = self.DeclareVectorInputPort(name, 2)
            self.DeclareVectorOutputPort("y", 2, lambda c, o: o.SetFromVector(np.zeros(2)),
                                         prerequisites_of_calc={u.ticket()} if feedthrough else {self.time_ticket()})
            self.DeclareDiscreteState(3)
            if abstract:
                self.DeclareAbstractState(AbstractValue.Make(1))
            self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, lambda c, s: None)
            self._w = [self.MakeWitnessFunction("w", WitnessFunctionDirection.kPositiveThenNonPositive,
                                                lambda c: 1.0, PublishEvent(lambda c, e: None))] if witness else []

        def DoGetWitnessFunctions(self, context):
            return self._w

    def diagram(**kw):
        b = DiagramBuilder()
        b.AddSystem(Real(**kw))
        d = b.Build()
        return d, d.CreateDefaultContext()

    d, ctx = diagram()
    good, _ = skeleton_of(d, ctx, lambda b: {}, unrestricted={"real": [(2e-3, 0.0)]})
    assert_same_structure(d, ctx, good)
    for kw in (dict(name="v"), dict(feedthrough=False), dict(period=3e-3), dict(witness=False), dict(abstract=False)):
        other, other_ctx = diagram(**kw)
        with pytest.raises(AssertionError):
            assert_same_structure(other, other_ctx, good)
    # no witness, no periodic unrestricted update unless named: a plain GenericSkeleton misses both
    b = DiagramBuilder()
    b.AddSystem(GenericSkeleton(d.GetSystems()[0], d.GetSystems()[0].GetMyContextFromRoot(ctx)))
    with pytest.raises(AssertionError):
        assert_same_structure(d, ctx, b.Build())


@pytest.mark.parametrize("ball_model", ["exact", "hybrid"])
def test_dribbling_1dof_skeleton(ball_model):
    from dribbling_1dof import design_skeleton

    d, ctx, sk = design_skeleton(ball_model)
    s = assert_same_structure(d, ctx, sk)
    assert s["observer"]["event_times"][:3] == [0.0, 0.001, 0.002]
    assert len([k for k in s if k.startswith("log of ")]) == 7
    if ball_model == "hybrid":
        assert s["ball"]["continuous"] == 2 and s["ball"]["witnesses"] == 1


def test_esp_impact_skeleton():
    """The impact experiment's skeleton; its joint torque holds the links (present values)."""
    from esp import impact_skeleton

    cap, sk, parts = impact_skeleton()
    real_ctx = cap["sim"].get_context()
    s = assert_same_structure(cap["diagram"], real_ctx, sk)
    assert s["controller"]["discrete_update"] == (1e-3, 0.0) and s["controller"]["discrete"] == [5, 10]
    tr = cap["diagram"].GetSubsystemByName("arm_transmission")
    sk_tr = sk.GetSubsystemByName("arm_transmission")
    np.testing.assert_array_equal(sk_tr.GetOutputPort("joint_torque").Eval(sk_tr.CreateDefaultContext()),
                                  tr.GetOutputPort("joint_torque").Eval(tr.GetMyContextFromRoot(real_ctx)))


def test_dribbling_arm_skeleton():
    from dribbling_arm import arm_skeleton

    cap, sk, _ = arm_skeleton()
    assert_same_structure(cap["diagram"], cap["sim"].get_context(), sk)


def test_elastic_arm_skeleton():
    from dribbling_elastic_arm import skeleton

    cap, sk, _ = skeleton()
    assert_same_structure(cap["diagram"], cap["sim"].get_context(), sk)


def test_online_catching_skeleton():
    """The online trial's skeleton: camera (capture and delivery after the latency), estimator and
    planner (1 ms output, 5 ms plans) with the same event times and abstract states. The diagram
    is taken as built, before its simulation."""
    from catching import online_skeleton

    import diagrams.catching.online as O

    class Built(Exception):
        pass

    cap = {}
    orig = O._build

    def grab(*a, **kw):
        built = orig(*a, **kw)
        cap.update(sim=built[0], diagram=built[0].get_system(), args=(a, kw))
        raise Built

    O._build = grab
    try:
        with pytest.raises(Built):
            O.run_online_catch(throw=O.ThrowSpread(), replan=True, seed=1)
    finally:
        O._build = orig
    sk, _ = online_skeleton(cap)
    s = assert_same_structure(cap["diagram"], cap["sim"].get_context(), sk)
    cam = cap["diagram"].GetSubsystemByName("camera").params
    assert s["camera"]["abstract"] == 1 and s["camera"]["discrete_update"] is None
    k = np.arange(0, int(HORIZON / cam.period) + 2)
    expected = np.concatenate([k * cam.period, k * cam.period + cam.latency, [HORIZON]])
    expected = np.unique(np.round(expected[expected <= HORIZON + 1e-12], 12))
    np.testing.assert_allclose(s["camera"]["event_times"], expected, atol=1e-12)
    plans = np.array(s["online_planner"]["event_times"])
    assert s["online_planner"]["discrete_update"] == (1e-3, 0.0) and np.allclose(plans, np.round(plans, 3))


def test_arm3d_catching_skeleton():
    """The 3-D arm catch's skeleton (a throw the arm cannot reach: no plan solve, a short run):
    camera (capture and delivery), estimator, planner (1 ms output, 25 ms plans), joint impedance,
    transmission and ball with the same ports, states and event times."""
    from catching_arm3d import captured_trial, trial_skeleton

    cap = captured_trial(30.0)
    sk, _ = trial_skeleton(cap)
    assert_same_structure(cap["diagram"], cap["sim"].get_context(), sk)
