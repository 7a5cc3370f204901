"""One place that configures Drake simulators for the project.

Drake's default ``Simulator`` integrator keeps its own target accuracy (1e-4) even when the
context accuracy is set later, so every simulator is made here: the integrator scheme,
accuracy and maximum step come from one ``SimulatorConfig`` and the context accuracy is set to
the same value (``docs/architecture.md``: error-controlled integrators need ``context.SetAccuracy``).
"""
from __future__ import annotations

from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig

from systems.common.validation import require_positive


def make_simulator(diagram, *, accuracy: float = 1e-6, integrator: str = "runge_kutta3",
                   max_step_size: float = 0.01, context=None) -> Simulator:
    """A ``Simulator`` for ``diagram`` with an error-controlled ``integrator`` at ``accuracy``."""
    require_positive("accuracy", accuracy)
    require_positive("max_step_size", max_step_size)
    simulator = Simulator(diagram) if context is None else Simulator(diagram, context)
    ApplySimulatorConfig(SimulatorConfig(integration_scheme=integrator, accuracy=accuracy,
                                         max_step_size=max_step_size, use_error_control=True),
                         simulator)
    simulator.get_mutable_context().SetAccuracy(accuracy)
    return simulator
