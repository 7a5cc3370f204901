# Scenario of `python -m diagrams catch-plan` (the defaults; CatchPlanScenario).
# Run: python -m diagrams catch-plan --out DIR --scenario catch-plan.yaml [--set PATH=VALUE ...]
settings:
  l1: 0.315
  l2: 0.32
  rho: 0.35
  r: 0.015
  g: 9.81
  delta_gamma: 10.0
  alpha_r: 0.6457718232379019
  t_r: -0.534
  u_r: -1.77
  w_r: 0.525
  nu_r: 4.5
  x1_0: 0.02
  x2_0: -0.68
  tau_max: [54.0, 38.0]
  qdot_min: 0.4
  qdot_max: 6.5
  P_max: 120.0
  q_min: 0.0
  q_max: 1.5707963267948966
  q3_max: 0.015
  h_max: 0.005
  N: 50
  lower: [0.0, 0.0, -2.0, -2.0, 0.05, 15.0]
  upper: [0.015, 0.015, 2.0, 2.0, 0.25, 45.0]
  initial_guess: [0.0075, 0.0075, 0.0, 0.0, 0.1, 30.0]
  solver: snopt
  tolerance: 1.0e-06
  max_iterations: 200
