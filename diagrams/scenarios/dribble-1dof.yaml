# Scenario of `python -m diagrams dribble-1dof` (Dribble1DofScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams dribble-1dof --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario dribble-1dof [--scenario FILE] [--set PATH=VALUE ...]
# the ball and the hand spring (K_H [N/m]).
ball:
  # ball mass [kg] (paper gives none; FIBA size-7 ball, 0.6 kg).
  m_B: 0.6
  # ball radius [m] (0.121 m, size 7).
  r_B: 0.121
  # coefficient of restitution (3) [1], in (0, 1); 0.85 per the FIBA inflation rule [20].
  COR: 0.85
  # hand stiffness [N/m], > 0. The paper studies 50 ... 5000 N/m (Table I).
  K_H: 200.0
  # gravity [m/s^2], > 0.
  g: 9.81
  # impact speed [m/s] below which the ball comes to rest (Zeno threshold), > 0.
  v_rest: 0.01
# the hand trajectory (22) and its ramp-in.
hand:
  # amplitude of the slow half-wave [m], > 0 (Fig. 11: 0.17 m).
  A: 0.17
  # offset [m] (Fig. 11: 0.6 m).
  z0: 0.6
  # period [s], > 0 (Fig. 11: 0.52 s).
  T: 0.52
  # share of the period taken by the slow half-wave [1], in [0.5, 1) (paper: 4/5).
  p: 0.8
  # time shift (21) [s].
  t0: 0.0
  # length of the fifth-order ramp-in from rest [s]; 0 disables it.
  ramp_duration: 0.5
  # hand height at rest at t = 0 when a ramp is used [m]; None means z0.
  z_start: 0.6
# what the observer gains are designed for, and its contact threshold.
observer:
  # bound of the position error |e1| at the start of a contact [m], >= 0.
  e1_max: 0.05
  # bound of the velocity error |e2| at the start of a contact [m/s], > 0.
  e2_max: 3.0
  # the required convergence time of the sliding mode [s], > 0.
  t_converge: 0.08
  # time constant of the equivalent-value filter [s], >= 0 (0: none).
  tau_eq: 0.0
# simulated time [s], > 0.
duration: 6.0
# the ball's [z [m], zdot [m/s]] at t = 0, z >= r_B.
ball_initial_state: [0.45, 3.5]
# the observer's initial estimate [z [m], zdot [m/s]].
observer_initial_state: [0.45, 6.0]
# standard deviation of the hand-force sensor noise [N], >= 0.
force_noise_std: 0.0
# seed of the sensor noise, integer >= 0.
seed: 0
# the simulator (acts on the "hybrid" ball; the "exact" one is discrete).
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
# "exact" (ExactBall1D, closed-form flow at 1 kHz) or "hybrid" (HybridBall1D, integrated with
# witness-located impacts).
ball_model: exact
