# Scenario of `python -m diagrams dribble-elastic-arm` (the defaults; DribbleElasticArmScenario).
# Run: python -m diagrams dribble-elastic-arm --out DIR --scenario dribble-elastic-arm.yaml [--set PATH=VALUE ...]
duration: 10.0
sigma_deg: 0.0
hand: fingers
seed: 0
params:
  hand_trajectory:
    A: 0.17
    z0: 0.6
    T: 0.52
    p: 0.8
    t0: -0.208
    ramp_duration: 0.0
  ball_start_cycle_K_H: 200.0
  dribble_point: [0.0, 0.4]
  smoothing: 0.02
  K_P: [1000.0, 900.0, 750.0, 750.0, 750.0]
  damping:
    xi_D: 0.5
    xi_KD: 0.7
  k_O: 200.0
  feed_external_torque: true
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
  plate:
    delta_x: 0.04
    radius: 0.12
    contact:
      K: 35000.0
      D: 1600.0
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
  ball_start: [0.0, 0.4, 0.45]
  ball_start_velocity: [0.0, 0.0, 3.5]
  estimate_error: [0.0, -0.03, 0.05]
  joint_torque_noise: 0.0
  follow_omega: 20.0
  stop_when_lost: true
  lag_compensation: true
  vsa_rate: 20.0
  adaptation_tol: 1.0
  adaptation_start: 1.04
  stability_margin: 0.05
  feedback: observer
  ball_cor_error: 0.0
  ball_push: []
  accuracy: 0.0001
compare: true
compare_sigmas: [0.0, 2.5, 5.0, 10.0]
compare_duration: 10.0
