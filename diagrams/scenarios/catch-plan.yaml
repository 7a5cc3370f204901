# Scenario of `python -m diagrams catch-plan` (CatchPlanScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams catch-plan --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario catch-plan [--scenario FILE] [--set PATH=VALUE ...]
# Table I, the Table II bounds and the solver limits (e.g. --set settings.nu_r=4.6).
settings:
  # length of the robot's first link [m] (Table I: 0.315).
  l1: 0.315
  # length of the robot's second link [m] (Table I: 0.32).
  l2: 0.32
  # restitution of the ball on the box [1], in (0, 1) (Table I: 0.35).
  rho: 0.35
  # radius of the ball [m] (Table I: 0.015).
  r: 0.015
  # gravity [m/s^2].
  g: 9.81
  # half-width of the band of the relative acceleration in P3 [m/s^2]: gamma +- delta_gamma.
  delta_gamma: 10.0
  # angle of the ballistic path at release [rad] (Table I: 37 deg).
  alpha_r: 0.6457718232379019
  # time of the release [s] (before the start of P3 at t = 0; Table I: -0.534).
  t_r: -0.534
  # horizontal release position [m] (Table I: -1.77).
  u_r: -1.77
  # vertical release position [m] (Table I: 0.525).
  w_r: 0.525
  # release speed [m/s] (Table I: 4.5).
  nu_r: 4.5
  # relative distance h of ball and box at the start of P3 [m].
  x1_0: 0.02
  # relative velocity of ball and box at the start of P3 [m/s].
  x2_0: -0.68
  # torque limit of each joint [N m].
  tau_max: [54.0, 38.0]
  # transition joint speed at the end of P3 [rad/s].
  qdot_min: 0.4
  # joint speed limit [rad/s].
  qdot_max: 6.5
  # power limit of each joint [W].
  P_max: 120.0
  # lower limit of the box orientation q1 + q2 [rad].
  q_min: 0.0
  # upper limit of the box orientation q1 + q2 [rad].
  q_max: 1.5707963267948966
  # upper limit of the virtual joint q3 (the ball's position in the box) [m].
  q3_max: 0.015
  # height of the box [m].
  h_max: 0.005
  # constraint samples of the program (42), integer.
  N: 50
  # Table II lower bounds of z = [p1, p2, p3, p4, t_f [s], gamma [m/s^2]].
  lower: [0.0, 0.0, -2.0, -2.0, 0.05, 15.0]
  # Table II upper bounds of z = [p1, p2, p3, p4, t_f [s], gamma [m/s^2]].
  upper: [0.015, 0.015, 2.0, 2.0, 0.25, 45.0]
  # the solver's initial z = [p1, p2, p3, p4, t_f [s], gamma [m/s^2]].
  initial_guess: [0.0075, 0.0075, 0.0, 0.0, 0.1, 30.0]
  # the solver tried first, snopt or ipopt (the other is the fallback).
  solver: snopt
  # feasibility tolerance [1], relative to each constraint row's scale, > 0.
  tolerance: 1.0e-06
  # iteration limit of each solver, integer >= 1.
  max_iterations: 200
