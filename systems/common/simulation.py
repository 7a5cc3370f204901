"""One place that configures Drake simulators for the project.

Drake's default ``Simulator`` integrator keeps its own target accuracy (1e-4) even when the
context accuracy is set later, so every simulator is made here: the integrator scheme,
accuracy and maximum step come from one ``SimulatorConfig`` and the context accuracy is set to
the same value (``docs/architecture.md``: error-controlled integrators need ``context.SetAccuracy``).
``restart`` starts a new run on a used simulator as a new simulator would.
"""
from __future__ import annotations

from pydrake.systems.analysis import ApplySimulatorConfig, ExtractSimulatorConfig, Simulator, SimulatorConfig

from systems.common.validation import require_positive


def make_simulator(diagram, *, accuracy: float = 1e-6, integrator: str = "runge_kutta3",
                   max_step_size: float = 0.01, context=None) -> Simulator:
    """A ``Simulator`` for ``diagram`` with an error-controlled ``integrator`` at ``accuracy``.

    A given ``context`` keeps its time: ``ApplySimulatorConfig`` sets the context's time to the
    config's ``start_time`` (0 by default), which silently moved a context prepared at t0 != 0
    (a cloned mid-run context, the Poincare section) back to t = 0."""
    require_positive("accuracy", accuracy)
    require_positive("max_step_size", max_step_size)
    simulator = Simulator(diagram) if context is None else Simulator(diagram, context)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=integrator, accuracy=accuracy,
                                         max_step_size=max_step_size, use_error_control=True,
                                         start_time=simulator.get_context().get_time()),
                         simulator)
    simulator.get_mutable_context().SetAccuracy(accuracy)
    return simulator


def restart(simulator) -> None:
    """Initialize a used ``simulator`` for a new run from its context as it is (set the time and
    state first), with a new integrator of the same settings. ``Initialize`` alone keeps the
    integrator, whose carried-over step size makes the run differ from a new simulator's in the
    last bits (measured: 2e-14 m/s after one period of the 1-DoF ball at accuracy 1e-10), so a
    result would depend on the runs before it; after ``restart`` it is bitwise a new simulator's."""
    config = ExtractSimulatorConfig(simulator)
    config.start_time = simulator.get_context().get_time()
    ApplySimulatorConfig(config, simulator)
    simulator.Initialize()
