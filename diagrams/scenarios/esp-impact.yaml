# Scenario of `python -m diagrams esp-impact` (EspImpactScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams esp-impact --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario esp-impact [--scenario FILE] [--set PATH=VALUE ...]
# the stiffness settings to run, among soft, medium, stiff (sigma 0, 5, 10 deg).
stiffnesses: [soft, medium, stiff]
# the controllers to run, among esp, esp+, tomei.
controllers: [esp, esp+, tomei]
# simulated time of each run [s], > 0.
duration: 2.0
# the pendulum impact.
impact:
  # the pendulum's mass [kg], > 0.
  mass: 3.0
  # its rope length [m], > 0.
  rope_length: 1.0
  # its release angle from the vertical [deg], in (0, 90].
  release_angle_deg: 30.0
  # coefficient of restitution of the (padded) contact [1], in [0, 1].
  restitution: 0.5
  # length of the half-sine force pulse [s], > 0.
  duration: 0.01
  # time of the impact [s], >= 0.
  time: 0.2
  # where it hits the forearm, below the elbow [m], >= 0.
  point_below_elbow: 0.2
# the simulator of every run.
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
