# Scenario of `python -m diagrams esp-tracking` (EspTrackingScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams esp-tracking --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario esp-tracking [--scenario FILE] [--set PATH=VALUE ...]
# the stiffness setting: soft, medium or stiff (sigma 0, 5, 10 deg).
stiffness: medium
# the controllers to run, among esp, esp+, tomei.
controllers: [esp, esp+, tomei]
# the simulator of the tracking and disturbance runs (the quasi-rigid limit keeps its own, accuracy
# 1e-9).
simulator_config:
  # Drake's integrator name (GetIntegrationSchemes()), e.g. runge_kutta3 (error-controlled, the
  # default) or runge_kutta5.
  integration_scheme: runge_kutta3
  # largest integrator step [s], > 0.
  max_step_size: 0.001
  # target accuracy of the error-controlled integrator [1] (relative, per unit of the state), > 0;
  # also the context accuracy, to which witnesses are isolated.
  accuracy: 1.0e-06
  # true: steps adapt to reach accuracy; false: fixed steps of max_step_size.
  use_error_control: true
  # pace the simulation at this multiple of real time [1], >= 0 (0: as fast as possible).
  target_realtime_rate: 0.0
  # publish events (e.g. visualizers) after every step, not only at their own periods.
  publish_every_time_step: false
