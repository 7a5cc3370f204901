# Scenario of `python -m diagrams throw-and-catch` (ThrowAndCatchScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams throw-and-catch --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario throw-and-catch [--scenario FILE] [--set PATH=VALUE ...]
# plan the catch for the path measured in a throw-only run (the paper's one-off calibration) instead
# of the nominal Table I path.
calibrate: true
# the ball and its contact.
contact:
  # the ball's mass [kg], > 0.
  mass: 0.03
  # the ball's radius [m], > 0 (Table I: 0.015 m).
  radius: 0.015
  # point-contact stiffness of the ball [N/m], > 0.
  stiffness: 20000.0
  # Hunt-Crossley dissipation [s/m], >= 0, from calibrate_dissipation(): restitution 0.35 at 0.68
  # m/s (0.55 at 0.3 m/s, 0.19 at 1.5 m/s: Hunt-Crossley restitution falls with impact speed;
  # without dissipation the discrete contact returns 0.91).
  dissipation: 3.52
  # Coulomb friction coefficient of the contacts [1], >= 0.
  friction: 0.5
  # time step of the discrete MultibodyPlant [s], > 0.
  time_step: 0.0001
# height of the catcher box's walls [m], >= 0.
wall_height: 0.015
# the simulator of the run (the diagram is discrete, its step contact.time_step: only the real-time
# rate and publishing act).
simulator_config:
  # Drake's integrator name (GetIntegrationSchemes()), e.g. runge_kutta3 (error-controlled, the
  # default) or runge_kutta5.
  integration_scheme: runge_kutta3
  # largest integrator step [s], > 0.
  max_step_size: 0.1
  # target accuracy of the error-controlled integrator [1] (relative, per unit of the state), > 0;
  # also the context accuracy, to which witnesses are isolated.
  accuracy: 0.0001
  # true: steps adapt to reach accuracy; false: fixed steps of max_step_size.
  use_error_control: true
  # pace the simulation at this multiple of real time [1], >= 0 (0: as fast as possible).
  target_realtime_rate: 0.0
  # publish events (e.g. visualizers) after every step, not only at their own periods.
  publish_every_time_step: false
