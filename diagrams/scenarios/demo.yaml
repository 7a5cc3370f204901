# Scenario of `python -m diagrams demo` (the defaults; DemoScenario).
# Run: python -m diagrams demo --out DIR --scenario demo.yaml [--set PATH=VALUE ...]
dribble_1dof:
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
dribble_cycle:
  grid: 100
  poincare_grid: 0
  fig11_stiffnesses: [50.0, 100.0, 200.0, 500.0]
  table_stiffnesses: [50.0, 100.0, 200.0, 500.0, 1000.0, 5000.0]
  observer_eps: 1.0
esp_gains:
  n: 60
esp_impact:
  stiffnesses: [medium]
  controllers: [esp, esp+, tomei]
  duration: 1.5
  impact:
    mass: 3.0
    rope_length: 1.0
    release_angle_deg: 30.0
    restitution: 0.5
    duration: 0.01
    time: 0.2
    point_below_elbow: 0.2
catch_theory:
  rho: 0.35
throw_and_catch:
  calibrate: true
  contact:
    mass: 0.03
    radius: 0.015
    stiffness: 20000.0
    dissipation: 3.52
    friction: 0.5
    time_step: 0.0001
  wall_height: 0.015
dribble_arm:
  duration: 6.0
  seed: 0
  ball:
    m_B: 0.6
    r_B: 0.121
    g: 9.81
    inertia_factor: 0.6666666666666666
  contact:
    floor:
      K: 35000.0
      D: 1600.0
    floor_friction:
      sigma_0: 1000.0
      sigma_1: 100.0
      sigma_2: 0.1
      mu_c: 0.8
      mu_s: 0.9
      v_s: 20.0
      alpha: 1.0
      v_reg: 0.01
    finger:
      E: 210000000000.0
      b: 0.03
      h: 0.001
      length: 0.3
      width: 0.1
      delta_x: 0.03
      delta_z: 0.05
      z_F_min: 0.02
      nominal_contact: 0.2
    hand_friction:
      sigma_0: 1000.0
      sigma_1: 1.0
      sigma_2: 0.1
      mu_c: 0.8
      mu_s: 0.9
      v_s: 20.0
      alpha: 1.0
      v_reg: 0.01
  controller:
    hand:
      A: 0.17
      z0: 0.6
      T: 0.52
      p: 0.8
      t0: 0.0
      ramp_duration: 0.5
      z_start: 0.6
    finger:
      E: 210000000000.0
      b: 0.03
      h: 0.001
      length: 0.3
      width: 0.1
      delta_x: 0.03
      delta_z: 0.05
      z_F_min: 0.02
      nominal_contact: 0.2
    phi_des: 0.0
    d_des: 0.6
    K_P_beta: 0.15
    K_I_beta: 0.03
    K_D_beta: 0.15
    K_P_gamma: 0.09
    K_I_gamma: 0.003
    K_D_gamma: 0.1
    max_tilt: 0.35
    max_follow_speed: 0.3
    integral_limit: 0.1
    period: 0.001
  observer:
    pre_filter_hz: 200.0
    post_filter_hz: 25.0
    contact_threshold: 3.0
    lateral_threshold: 10.0
    lateral_fraction: 0.6
    lateral_tau_eq: 0.1
    spin_model: true
    tau_eq: 0.02
    period: 0.001
  impedance:
    K_x: [1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0]
    damping_ratio: 0.7
    nominal_mass: 8.0
    nominal_inertia: 0.3
    nullspace_damping: 5.0
    period: 0.001
    static_iterations: 10
  k_O: 50.0
  compensate_external_torque: true
  sensor_noise: [0.0, 0.0]
  ball_start: [0.0, 0.65, 0.45]
  ball_start_velocity: [0.0, 0.0, 3.5]
  estimate_error: [0.0, -0.03, 0.05]
  acceleration_feedforward: true
  feedback: observer
  accuracy: 0.0001
  tracking_time: 4.0
  tracking_phi_deg: 45.0
  tracking_d: 0.67
  tracking_duration: 14.0
