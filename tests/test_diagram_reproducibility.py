"""Every diagram builder gives identical logs when simulated twice and from a cloned context.

Each runner of ``diagrams/`` builds its diagram, prepares the initial context and simulates. The
test wraps the simulators a runner makes (``make_simulator`` / ``Simulator`` in the runner's
module): at each ``Initialize`` (or ``systems.common.simulation.restart``, or the first
``AdvanceTo``) it clones the prepared initial context, and it records the ``AdvanceTo`` times.
After the run it simulates the SAME diagram once more from that clone, with the same simulator
settings and times (no monitor: a monitor only ends a run, and the replay stops where the run
stopped), and asserts bitwise-equal logs (every ``VectorLogSink`` of the diagram) and states.
Each runner also runs a second time (a new diagram) and returns a bitwise-equal result
(wall-clock fields aside): three simulations from the same initial context, one of them from
``Clone()`` on a used diagram. Where a runner changes its context between two ``AdvanceTo``
calls (the throw's spread 10 ms after release) the replay restarts from a clone of the context
at the start of each such segment.

Durations are short; the catching runs (a full throw each) are marked slow.
"""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import InitializeParams, Simulator
from pydrake.systems.framework import Diagram
from pydrake.systems.primitives import VectorLogSink

import systems.common.simulation as simulation
from tests.test_state_in_context import freeze

_real_make_simulator = simulation.make_simulator


class _Recorded:
    """A simulator made by a runner and what it did, in episodes (an episode starts at each
    ``Initialize``, or at the first ``AdvanceTo``) and segments (a segment starts where the runner
    changed the context since the last ``AdvanceTo``): each segment's initial context (a clone)
    and the times it was advanced to."""

    def __init__(self, sim, diagram, remake):
        self._sim, self.diagram, self.remake = sim, diagram, remake
        self.episodes = []

    def __getattr__(self, name):            # everything else is the simulator's
        return getattr(self._sim, name)

    def _segment(self):
        return dict(initial=self._sim.get_context().Clone(), times=[], end=None)

    def Initialize(self, *args):
        self.episodes.append(dict(segments=[self._segment()], logs=None))
        return self._sim.Initialize(*args)

    def AdvanceTo(self, t):
        ctx = self._sim.get_context()
        if not self.episodes:
            self.episodes.append(dict(segments=[self._segment()], logs=None))
        segs = self.episodes[-1]["segments"]
        if segs[-1]["end"] is not None and _state(ctx) != segs[-1]["end"]:
            segs.append(self._segment())     # the runner changed the context between two calls
        status = self._sim.AdvanceTo(t)
        segs[-1]["times"].append(ctx.get_time())   # where it stopped (a monitor may end it early)
        segs[-1]["end"] = _state(ctx)
        if len(self.episodes) <= MAX_EPISODES:
            self.episodes[-1]["logs"] = _logs(self.diagram, ctx)
        return status

    def restart(self):
        """``systems.common.simulation.restart`` on the recorded simulator: a new episode."""
        self.episodes.append(dict(segments=[self._segment()], logs=None))
        simulation.restart(self._sim)


#: episodes replayed per simulator (a shooting method runs hundreds)
MAX_EPISODES = 3


def _state(ctx):
    xd = tuple(ctx.get_discrete_state(i).CopyToVector() for i in range(ctx.num_discrete_state_groups()))
    return freeze((ctx.get_time(), ctx.get_continuous_state_vector().CopyToVector(), xd))


def _sinks(system):
    if isinstance(system, VectorLogSink):
        return [system]
    if isinstance(system, Diagram):
        return [s for sub in system.GetSystems() for s in _sinks(sub)]
    return []


def _logs(diagram, root):
    return [freeze((s.get_name(), s.FindLog(root).sample_times(), s.FindLog(root).data())) for s in _sinks(diagram)]


@pytest.fixture
def recorder(monkeypatch):
    """Patch the simulator factories of the given modules; returns (patch(modules), records)."""
    records = []

    def make(diagram, config=None, **kw):
        context = kw.pop("context", None)
        rec = _Recorded(_real_make_simulator(diagram, config, context=context, **kw), diagram,
                        lambda c: _real_make_simulator(diagram, config, context=c, **kw))
        records.append(rec)
        return rec

    def plain(diagram, context=None):
        rec = _Recorded(Simulator(diagram) if context is None else Simulator(diagram, context), diagram,
                        lambda c: Simulator(diagram, c))
        records.append(rec)
        return rec

    def restart(sim):
        sim.restart() if isinstance(sim, _Recorded) else simulation.restart(sim)

    def patch(*modules):
        for m in modules:
            if hasattr(m, "restart"):
                monkeypatch.setattr(m, "restart", restart)
            if hasattr(m, "make_simulator"):
                monkeypatch.setattr(m, "make_simulator", make)
            if hasattr(m, "Simulator"):
                monkeypatch.setattr(m, "Simulator", plain)

    return patch, records


def _replay(rec: _Recorded):
    """One more run of the recorded diagram (the same instance) from a clone of each segment's
    initial context: the recorded segment ends and logs, bitwise. A segment after the first of
    an episode continues a run whose initialization is done (its events are not repeated)."""
    assert rec.episodes
    for episode in rec.episodes[:MAX_EPISODES]:
        for k, seg in enumerate(episode["segments"]):
            sim = rec.remake(seg["initial"].Clone())
            sim.Initialize(InitializeParams(suppress_initialization_events=k > 0))
            for t in seg["times"]:
                sim.AdvanceTo(t)
            assert _state(sim.get_context()) == seg["end"]
        assert _logs(rec.diagram, sim.get_context()) == episode["logs"]


_CLOCK_FIELDS = ("wall", "solve_time", "real_time", "measured")


def _result(r):
    """A run result without its wall-clock fields, frozen for a bitwise comparison."""
    if dataclasses.is_dataclass(r):
        return (type(r).__name__, tuple((f.name, _result(getattr(r, f.name))) for f in dataclasses.fields(r)
                                        if not any(c in f.name for c in _CLOCK_FIELDS)))
    if isinstance(r, dict):
        return tuple((k, _result(v)) for k, v in r.items() if not any(c in str(k) for c in _CLOCK_FIELDS))
    if isinstance(r, (list, tuple)):
        return tuple(_result(v) for v in r)
    return freeze(r)


def _check_runner(recorder, modules, run, n_sims=1):
    """``run()`` twice: equal results; every simulator of the first run replayed from clones."""
    patch, records = recorder
    patch(*modules)
    first = run()
    assert len(records) >= n_sims
    for rec in records:
        _replay(rec)
    del records[:]
    assert _result(run()) == _result(first)
    return first


# ---- dribbling ([D]) ----------------------------------------------------------------------

@pytest.mark.parametrize("ball_model", ["exact", "hybrid"])
def test_one_dof_dribbling(recorder, ball_model):
    import diagrams.dribbling.one_dof as one_dof

    r = _check_runner(recorder, [one_dof], lambda: one_dof.simulate_dribbling_1dof(
        duration=1.0, ball_initial_state=(0.9, 0.0), observer_initial_state=(0.85, 0.1), force_noise_std=0.2,
        seed=3, ball_model=ball_model))
    assert len(r.floor_impact_times) >= 1 and np.ptp(r.measured_force - r.contact_force) > 0   # noise present


def test_planar_dribbling(recorder):
    import diagrams.dribbling.arm as arm

    r = _check_runner(recorder, [arm], lambda: arm.simulate_dribbling_planar(duration=0.4))
    assert r.contact_flags[:, 1].max() == 1.0          # the hand touched the ball


def test_arm_dribbling(recorder):
    import diagrams.dribbling.arm as arm

    _check_runner(recorder, [arm], lambda: arm.simulate_dribbling_arm(duration=0.15, sensor_noise=(0.5, 0.02), seed=2))


def test_observer_study(recorder):
    import diagrams.dribbling.observer_study as study

    _check_runner(recorder, [study], lambda: study.run_observer_study(q0=study.Q02, compensate=True, duration=0.03))


@pytest.mark.parametrize("adapt", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_elastic_arm_dribbling(recorder, adapt):
    """With ``adapt``: variable springs, ESP+ reading the stiffness setting each tick (about 25 s:
    the admissible settings come from the 1-DoF maps first)."""
    import diagrams.dribbling.elastic_arm as elastic

    params = elastic.ElasticArmDribbleParams()
    _check_runner(recorder, [elastic], lambda: elastic.simulate_elastic_arm_dribbling(
        duration=0.25, sigma_deg=5.0, hand="fingers", adapt_stiffness=adapt, seed=1, params=params))


def test_poincare_drake_engine(recorder):
    """The shooting route's own diagram (``systems/dribbling/cycle/poincare.py``): its period-map
    runs and the sampled orbit."""
    import systems.dribbling.cycle.poincare as poincare
    from systems.dribbling.ball1d import BallParams
    from systems.dribbling.hand import HandParams

    ball, hand = BallParams(), HandParams()
    res = poincare.poincare_eigenvalues(ball, hand)   # the default (event) engine: no diagram
    _check_runner(recorder, [poincare], lambda: poincare.orbit_trajectory(ball, hand, res, engine="drake"))


def test_poincare_period_map_does_not_depend_on_earlier_runs():
    """The drake engine's period map reuses one simulator; each run restarts it with a new
    integrator, so P(x1) after P(x2) is bitwise P(x1) of a new map (with ``Initialize`` alone
    the carried-over step size changed the last bits)."""
    import systems.dribbling.cycle.poincare as poincare
    from systems.dribbling.ball1d import BallParams
    from systems.dribbling.hand import HandParams

    ball, hand = BallParams(), HandParams()
    res = poincare.poincare_eigenvalues(ball, hand)
    x1, x2 = res.fixed_point, res.fixed_point + np.array([0.01, -0.05])
    t = res.section_time
    alone = freeze(poincare._make_period_map(ball, hand, "drake", 1e-10)(t, x1))
    pmap = poincare._make_period_map(ball, hand, "drake", 1e-10)
    pmap(t, x2)
    assert freeze(pmap(t, x1)) == alone
    pmap(t, x2)
    assert freeze(pmap(t, x1)) == alone


# ---- ESP ([E]) -----------------------------------------------------------------------------

@pytest.mark.parametrize("controller", ["esp", "esp+", "tomei"])
def test_esp_impact_experiment(recorder, controller):
    import diagrams.esp.experiments as X

    _check_runner(recorder, [X], lambda: X.run_impact_experiment(controller=controller, stiffness="soft",
                                                                 duration=0.08))


def test_esp_tracking_experiment(recorder):
    import diagrams.esp.experiments as X

    _check_runner(recorder, [X], lambda: X.run_tracking_experiment(controller="esp", stiffness="medium",
                                                                   duration=0.05))


@pytest.mark.parametrize("controller", ["esp", "fl"])
def test_single_joint(recorder, controller):
    import diagrams.esp.single_joint as single

    _check_runner(recorder, [single], lambda: single.simulate_single_joint(controller=controller, duration=0.2))


# ---- catching ([C]) ------------------------------------------------------------------------

def test_relative_ball_examples(recorder):
    import diagrams.catching.examples as ex

    _check_runner(recorder, [ex], lambda: ex.simulate_relative_ball((0.05, 0.0), 0.35, ex.example1_bounds,
                                                                    duration=0.3))


def test_example2_plant(recorder):
    import diagrams.catching.examples as ex

    _check_runner(recorder, [ex], lambda: ex.example2("a", duration=0.05), n_sims=2)


def test_relative_ball_monte_carlo_diagram(recorder):
    import diagrams.catching.monte_carlo as mc

    _check_runner(recorder, [mc], lambda: [mc._trial(("a", seed, mc.Uncertainty(), "drake")) for seed in (0, 1)],
                  n_sims=2)


def test_make_simulator_keeps_the_time_of_a_given_context():
    """``ApplySimulatorConfig`` sets the context's time to the config's start_time; a context
    prepared at t0 (a clone taken mid-run, a Poincare section) used to restart at t = 0."""
    from systems.dribbling.ball1d import HybridBall1D

    ball = HybridBall1D()
    ctx = ball.CreateDefaultContext()
    ctx.SetTime(0.3)
    ball.get_input_port().FixValue(ctx, [0.0, 0.0, 0.0])
    sim = simulation.make_simulator(ball, context=ctx)
    assert sim.get_context().get_time() == 0.3
    simulation.restart(sim)
    assert sim.get_context().get_time() == 0.3


@pytest.mark.slow
def test_throw_and_catch(recorder):
    """The whole throw (a discrete plant at 0.1 ms, 1 kHz PDs), with the release perturbation
    applied 10 ms after release (a second segment)."""
    import diagrams.catching.throw_and_catch as tc

    plan = tc.plan_throw_and_catch()
    r = _check_runner(recorder, [tc], lambda: tc.run_throw_and_catch(plan=plan, release_perturbation=(0.01, 0.01)))
    assert r.success


@pytest.mark.slow
def test_online_catch(recorder):
    """Camera, estimator and the online planner re-planning in flight in the throw-and-catch
    diagram (the modelled latency keeps the switch times off the wall clock, issue 17 item 2)."""
    import diagrams.catching.online as online
    import diagrams.catching.throw_and_catch as tc

    r = _check_runner(recorder, [online, tc], lambda: online.run_online_catch(replan=True, seed=1))
    assert r.estimates and [p for p in r.plans if p["success"]]
