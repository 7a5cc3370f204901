"""One place that configures Drake simulators for the project.

Drake's default ``Simulator`` integrator keeps its own target accuracy (1e-4) even when the
context accuracy is set later, so every simulator is made here: the integrator scheme,
accuracy, maximum step, error control, target real-time rate and publishing come from one
``SimulatorSettings`` (the fields of Drake's ``SimulatorConfig``, applied with
``ApplySimulatorConfig``) and the context accuracy is set to the same value
(``docs/architecture.md``: error-controlled integrators need ``context.SetAccuracy``).
``restart`` starts a new run on a used simulator as a new simulator would.

The scenarios (``diagrams/scenarios/``) embed a ``SimulatorSettings`` as their field
``simulator_config`` wherever they simulate; in YAML it reads as Drake's own
``SimulatorConfig`` block (same keys, same values)::

    simulator_config:
      integration_scheme: runge_kutta3
      max_step_size: 0.001
      accuracy: 1.0e-06
      use_error_control: true
      target_realtime_rate: 0.0
      publish_every_time_step: false
"""
from __future__ import annotations

import dataclasses
from typing import Any

from pydrake.systems.analysis import (
    ApplySimulatorConfig,
    ExtractSimulatorConfig,
    GetIntegrationSchemes,
    Simulator,
    SimulatorConfig,
)
from pydrake.systems.framework import Context, System

from systems.common.validation import check_fields, require_choice, require_positive, require_range

#: The integration schemes Drake's ``ApplySimulatorConfig`` accepts (``GetIntegrationSchemes()``).
INTEGRATION_SCHEMES: tuple[str, ...] = tuple(GetIntegrationSchemes())


@dataclasses.dataclass(frozen=True)
class SimulatorSettings:
    """Drake's ``SimulatorConfig`` as a frozen, validated parameter class (the scenarios' field
    ``simulator_config``): the same field names and meanings, without ``start_time`` (a
    simulator made by ``make_simulator`` starts at its context's time). The defaults are the
    project's (``make_simulator``'s), not Drake's (accuracy 1e-4, maximum step 0.1 s).

    A frozen dataclass and not Drake's class itself: ``SimulatorConfig`` is mutable and
    compares by identity, so a scenario holding one could be changed after validation and
    would never equal its own YAML round trip. ``drake()`` gives the ``SimulatorConfig``.

    Attributes:
        integration_scheme: Drake's integrator name (``GetIntegrationSchemes()``), e.g.
            runge_kutta3 (error-controlled, the default) or runge_kutta5.
        max_step_size: largest integrator step [s], > 0.
        accuracy: target accuracy of the error-controlled integrator [1] (relative, per unit of
            the state), > 0; also the context accuracy, to which witnesses are isolated.
        use_error_control: true: steps adapt to reach ``accuracy``; false: fixed steps of
            ``max_step_size``.
        target_realtime_rate: pace the simulation at this multiple of real time [1], >= 0 (0: as
            fast as possible).
        publish_every_time_step: publish events (e.g. visualizers) after every step, not only
            at their own periods.
    """

    integration_scheme: str = "runge_kutta3"
    max_step_size: float = 0.01
    accuracy: float = 1e-6
    use_error_control: bool = True
    target_realtime_rate: float = 0.0
    publish_every_time_step: bool = False

    def __post_init__(self):
        check_fields(self)
        require_choice("SimulatorSettings.integration_scheme", self.integration_scheme, INTEGRATION_SCHEMES)
        require_positive("SimulatorSettings.max_step_size", self.max_step_size)
        require_positive("SimulatorSettings.accuracy", self.accuracy)
        require_range("SimulatorSettings.target_realtime_rate", self.target_realtime_rate, 0.0, None)

    def drake(self, start_time: float = 0.0) -> SimulatorConfig:
        """These settings as Drake's ``SimulatorConfig`` starting at ``start_time`` [s]."""
        return SimulatorConfig(start_time=float(start_time),
                               **{f.name: getattr(self, f.name) for f in dataclasses.fields(self)})

    @classmethod
    def from_drake(cls, config: SimulatorConfig) -> "SimulatorSettings":
        """The settings of Drake's ``config`` (its ``start_time`` dropped), validated."""
        return cls(**{f.name: getattr(config, f.name) for f in dataclasses.fields(cls)})


def make_simulator(diagram: System, config: SimulatorSettings | SimulatorConfig | None = None, *,
                   context: Context | None = None, **fields: Any) -> Simulator:
    """A ``Simulator`` for ``diagram`` configured by ``config`` (``SimulatorSettings``, or Drake's
    ``SimulatorConfig``, whose ``start_time`` is then ignored; default ``SimulatorSettings()``:
    error-controlled Runge-Kutta 3 at accuracy 1e-6, steps of at most 0.01 s) with the
    ``SimulatorSettings`` fields given as keywords replaced (``accuracy=1e-8``,
    ``integration_scheme="runge_kutta5"``, ``max_step_size=1e-3`` ...); the context accuracy is
    set to the integrator's.

    A given ``context`` keeps its time: ``ApplySimulatorConfig`` sets the context's time to the
    config's ``start_time`` (0 by default), which silently moved a context prepared at t0 != 0
    (a cloned mid-run context, the Poincare section) back to t = 0."""
    if config is None:
        config = SimulatorSettings()
    elif isinstance(config, SimulatorConfig):
        config = SimulatorSettings.from_drake(config)
    elif not isinstance(config, SimulatorSettings):
        raise ValueError(f"config = {config!r} must be a SimulatorSettings or a pydrake SimulatorConfig")
    unknown = sorted(set(fields) - {f.name for f in dataclasses.fields(SimulatorSettings)})
    if unknown:
        raise ValueError(f"make_simulator: unknown settings {unknown}; valid: "
                         f"{[f.name for f in dataclasses.fields(SimulatorSettings)]}")
    if fields:
        config = dataclasses.replace(config, **fields)
    simulator = Simulator(diagram) if context is None else Simulator(diagram, context)
    ApplySimulatorConfig(config.drake(start_time=simulator.get_context().get_time()), simulator)
    simulator.get_mutable_context().SetAccuracy(config.accuracy)
    return simulator


def restart(simulator: Simulator) -> None:
    """Initialize a used ``simulator`` for a new run from its context as it is (set the time and
    state first), with a new integrator of the same settings. ``Initialize`` alone keeps the
    integrator, whose carried-over step size makes the run differ from a new simulator's in the
    last bits (measured: 2e-14 m/s after one period of the 1-DoF ball at accuracy 1e-10), so a
    result would depend on the runs before it; after ``restart`` it is bitwise a new simulator's."""
    config = ExtractSimulatorConfig(simulator)
    config.start_time = simulator.get_context().get_time()
    ApplySimulatorConfig(config, simulator)
    simulator.Initialize()
