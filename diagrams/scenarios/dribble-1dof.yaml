# Scenario of `python -m diagrams dribble-1dof` (the defaults; Dribble1DofScenario).
# Run: python -m diagrams dribble-1dof --out DIR --scenario dribble-1dof.yaml [--set PATH=VALUE ...]
ball:
  m_B: 0.6
  r_B: 0.121
  COR: 0.85
  K_H: 200.0
  g: 9.81
  v_rest: 0.01
hand:
  A: 0.17
  z0: 0.6
  T: 0.52
  p: 0.8
  t0: 0.0
  ramp_duration: 0.5
  z_start: 0.6
observer:
  e1_max: 0.05
  e2_max: 3.0
  t_converge: 0.08
  tau_eq: 0.0
duration: 6.0
ball_initial_state: [0.45, 3.5]
observer_initial_state: [0.45, 6.0]
force_noise_std: 0.0
seed: 0
accuracy: 1.0e-06
ball_model: exact
