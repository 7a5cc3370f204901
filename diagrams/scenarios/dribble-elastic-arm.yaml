# Scenario of `python -m diagrams dribble-elastic-arm` (DribbleElasticArmScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams dribble-elastic-arm --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario dribble-elastic-arm [--scenario FILE] [--set PATH=VALUE ...]
# simulated time of the run [s], > 0.
duration: 10.0
# the stiffness setting sigma of the HASy springs [deg], in [0, 10].
sigma_deg: 0.0
# "fingers" (the elastic hand) or "plate" (a rigid plate).
hand: fingers
# seed of the joint-torque noise, integer >= 0.
seed: 0
# everything else of the run (ElasticArmDribbleParams).
params:
  # (22)/(84), the Fig. 11 cycle (A 0.17, z0 0.6, T 0.52, p 0.8), shifted (t0 = -pT/2) so that the
  # run starts at the hand's apex, at rest (a ramp-in from rest, ramp_duration, is allowed too).
  hand_trajectory:
    # amplitude of the slow half-wave [m], > 0 (Fig. 11: 0.17 m).
    A: 0.17
    # offset [m] (Fig. 11: 0.6 m).
    z0: 0.6
    # period [s], > 0 (Fig. 11: 0.52 s).
    T: 0.52
    # share of the period taken by the slow half-wave [1], in [0.5, 1) (paper: 4/5).
    p: 0.8
    # time shift (21) [s].
    t0: -0.208
    # length of the fifth-order ramp-in from rest [s]; 0 disables it.
    ramp_duration: 0.0
  # start the ball where the 1-DoF analytic cycle with this hand stiffness [N/m] has it at t = 0
  # (default 200 N/m, the Fig. 11 cycle: in flight, rising), so every stiffness setting starts from
  # the same ball state; None uses ball_start / ball_start_velocity.
  ball_start_cycle_K_H: 200.0
  # horizontal position (x, y) [m] of the ball and the hand (0, 0.4).
  dribble_point: [0.0, 0.4]
  # the Gaussian blend sigma_t [s] of the link-side plan (20 ms, module docstring).
  smoothing: 0.02
  # ESP+ motor-side stiffness (the paper's diag(1000, 900, 750, 750, 750)) [Nm/rad].
  K_P: [1000.0, 900.0, 750.0, 750.0, 750.0]
  # ModalDamping (xi_D 0.5, xi_KD 0.7, Sec. VII-B).
  damping:
    # damping factor [1] of the link-side damping D (modes of the spring stiffness kappa(e) with the
    # link inertia M), in [0, 1] (paper: 0.5).
    xi_D: 0.5
    # damping factor [1] of K_D (modes of kappa(e) + K_P with the motor inertia), in [0, 1] (paper:
    # 0.7).
    xi_KD: 0.7
  # gain of the joint-torque momentum observer [1/s] (200: the estimate lags tau_ext by 5 ms,
  # against ball contacts of about 0.1 s).
  k_O: 200.0
  # give ESP+ the estimated tau_ext (its external_torque input); without it the static hand
  # stiffness is 34 % below K_eff (hand_stiffness).
  feed_external_torque: true
  # with a stated joint-torque noise (joint_torque_noise, sensor_fault.noise_std) the tau_ext that
  # ESP+ reads passes an ExternalTorqueFilter whose per-joint poles keep the motor-torque noise each
  # channel causes within this share of the torque limits (noise_budget_poles, the sensitivity
  # du/dtau_ext at the start posture); > 0 (default NOISE_BUDGET, 5 %). Without stated noise no
  # filter is built. meta["external_torque_filter_corners"] [rad/s] reports the corners (inf:
  # unfiltered).
  external_torque_noise_budget: 0.05
  # the ball (mass, radius, inertia).
  ball:
    # ball mass [kg] (paper gives none; FIBA size-7 ball, 0.6 kg).
    m_B: 0.6
    # ball radius [m] (0.121 m, size 7).
    r_B: 0.121
    # gravity [m/s^2], > 0.
    g: 9.81
    # I_B / (m_B r_B^2) [1], in (0, 1]; 2/3 for a thin spherical shell (a basketball), the diagonal
    # inertia of (4).
    inertia_factor: 0.6666666666666666
  # the floor laws and the hand friction.
  contact:
    # the floor's normal contact (7).
    floor:
      # stiffness [N/m], > 0.
      K: 35000.0
      # Hunt-Crossley damping [Ns/m^2], >= 0.
      D: 1600.0
    # the floor's LuGre friction (8)-(11), the paper's values (11).
    floor_friction:
      # lumped rubber stiffness [1/m] > 0.
      sigma_0: 1000.0
      # lumped rubber damping [s/m] >= 0.
      sigma_1: 100.0
      # viscous relative damping [s/m] >= 0.
      sigma_2: 0.1
      # normalised Coulomb friction [1], > 0.
      mu_c: 0.8
      # normalised static friction [1], >= mu_c.
      mu_s: 0.9
      # Stribeck velocity [m/s] > 0.
      v_s: 20.0
      # steady-state shape exponent [1], > 0.
      alpha: 1.0
      # regularisation speed [m/s] > 0 of the force direction (not in the paper; 1 cm/s).
      v_reg: 0.01
    # the elastic hand's geometry (13)-(17).
    finger:
      # Young's modulus [N/m^2] (spring steel, 210000 N/mm^2).
      E: 210000000000.0
      # finger cross-section width and thickness [m] (30 mm, 1 mm; Sec. V-C). (b, h)
      b: 0.03
      # finger cross-section width and thickness [m] (30 mm, 1 mm; Sec. V-C). (b, h)
      h: 0.001
      # free finger length L [m] (not stated; 0.30 m).
      length: 0.3
      # lateral extent of the finger plane along y_EE [m] (0.10 m).
      width: 0.1
      # finger plane x_EE = delta_x [m] (0.03 m: mounting plate and foam).
      delta_x: 0.03
      # clamp position along z_EE [m] (0.05 m).
      delta_z: 0.05
      # smallest lever arm [m] used in K(z_F) (K is capped near the clamp, where the mounting is
      # rigid; 0.02 m).
      z_F_min: 0.02
      # distance from the clamp to the intended contact point [m] (0.2 m; Delta_H = delta_z +
      # nominal_contact is the offset of (85)).
      nominal_contact: 0.2
    # the hand's LuGre friction.
    hand_friction:
      # lumped rubber stiffness [1/m] > 0.
      sigma_0: 1000.0
      # lumped rubber damping [s/m] >= 0.
      sigma_1: 1.0
      # viscous relative damping [s/m] >= 0.
      sigma_2: 0.1
      # normalised Coulomb friction [1], > 0.
      mu_c: 0.8
      # normalised static friction [1], >= mu_c.
      mu_s: 0.9
      # Stribeck velocity [m/s] > 0.
      v_s: 20.0
      # steady-state shape exponent [1], > 0.
      alpha: 1.0
      # regularisation speed [m/s] > 0 of the force direction (not in the paper; 1 cm/s).
      v_reg: 0.01
  # the rigid plate (hand="plate").
  plate:
    # plate surface x_EE = delta_x [m] (0.04 m: half the hand's thickness).
    delta_x: 0.04
    # disk radius [m] (0.12 m).
    radius: 0.12
    # Hunt-Crossley normal law (7) of the ball on the plate (default: the floor's, the same ball on
    # a rigid surface).
    contact:
      # stiffness [N/m], > 0.
      K: 35000.0
      # Hunt-Crossley damping [Ns/m^2], >= 0.
      D: 1600.0
  # the elastic hand's geometry (hand="fingers").
  finger:
    # Young's modulus [N/m^2] (spring steel, 210000 N/mm^2).
    E: 210000000000.0
    # finger cross-section width and thickness [m] (30 mm, 1 mm; Sec. V-C). (b, h)
    b: 0.03
    # finger cross-section width and thickness [m] (30 mm, 1 mm; Sec. V-C). (b, h)
    h: 0.001
    # free finger length L [m] (not stated; 0.30 m).
    length: 0.3
    # lateral extent of the finger plane along y_EE [m] (0.10 m).
    width: 0.1
    # finger plane x_EE = delta_x [m] (0.03 m: mounting plate and foam).
    delta_x: 0.03
    # clamp position along z_EE [m] (0.05 m).
    delta_z: 0.05
    # smallest lever arm [m] used in K(z_F) (K is capped near the clamp, where the mounting is
    # rigid; 0.02 m).
    z_F_min: 0.02
    # distance from the clamp to the intended contact point [m] (0.2 m; Delta_H = delta_z +
    # nominal_contact is the offset of (85)).
    nominal_contact: 0.2
  # the ball's initial position [m] when ball_start_cycle_K_H is None (default: thrown up into the
  # hand as in Fig. 20).
  ball_start: [0.0, 0.4, 0.45]
  # the ball's initial velocity [m/s] when ball_start_cycle_K_H is None.
  ball_start_velocity: [0.0, 0.0, 3.5]
  # the observer's initial position error [m].
  estimate_error: [0.0, -0.03, 0.05]
  # white noise std [Nm] on the measured joint torques (seeded).
  joint_torque_noise: 0.0
  # corner [rad/s] of the filter of the horizontal following (TaskCorrectedTrajectory).
  follow_omega: 20.0
  # end the run when the hand has had no contact for two cycles (or hold_duration after that).
  stop_when_lost: true
  # with stop_when_lost, simulate this long [s] after the loss is detected, so the safe hold
  # (HoldingTrajectory) is simulated and reported (0: stop there), >= 0.
  hold_duration: 0.0
  # the ball observer's post-filter delay compensation, along gravity with the filtered model
  # acceleration and horizontally with the raw one (BallObserver3DParams.lag_compensation and
  # horizontal_lag_compensation; the horizontal loop of this diagram was built and measured with the
  # latter: without it the ball was lost at 4.4 s with 0.05 Nm joint-torque noise; estimate RMS
  # after 3 s at sigma = 0 with the fingers: 1.4 cm with the former all-axis lead, 3.6 cm without).
  lag_compensation: true
  # the stiffness adjusters' rate [deg/s] for adapt_stiffness (20: the full range in 0.5 s; an
  # assumption, the paper states none).
  vsa_rate: 20.0
  # bracket [deg] at which the golden-section search stops (1).
  adaptation_tol: 1.0
  # time [s] of the first cycle boundary of the adaptation (two periods).
  adaptation_start: 1.04
  # admissible settings have a 1-DoF spectral radius <= 1 - margin [1] (0.05).
  stability_margin: 0.05
  # "observer" (default: the dribbling controller follows the ball estimate from the joint torques)
  # or "truth" (the ablation: it gets the true ball position and velocity; ESP+ still gets the
  # estimated tau_ext).
  feedback: observer
  # relative error [1] of the true ball's floor restitution against the model (-0.2: the ball
  # bounces with 0.8 of the nominal COR at 4 m/s, floor_with_cor_error; the plan and the observer
  # keep the nominal floor law).
  ball_cor_error: 0.0
  # (t [s], dv_x, dv_y [m/s]): the ball's horizontal velocity changes by (dv_x, dv_y) at t (a push);
  # () for none.
  ball_push: []
  # with a sensor_fault, the wrench estimator reads the packets' sample times (SensorFault's
  # sample_time) and pairs each joint-torque packet with the link state of its sample time, skipping
  # held packets (JointTorqueWrenchEstimator); False: it takes every packet as sampled at its tick
  # (the former reader: with 1 ms of latency the residual is off by L tau_J', 0.6 Nm on the
  # shoulder, and the ball was lost at 1.3 s).
  time_stamped_joint_torques: true
  # the simulator (Runge-Kutta 3, error controlled at accuracy 1e-4, steps of at most 1 ms:
  # SIMULATOR_CONFIG).
  simulator_config:
    # Drake's integrator name (GetIntegrationSchemes()), e.g. runge_kutta3 (error-controlled, the
    # default) or runge_kutta5.
    integration_scheme: runge_kutta3
    # largest integrator step [s], > 0.
    max_step_size: 0.001
    # target accuracy of the error-controlled integrator [1] (relative, per unit of the state), > 0;
    # also the context accuracy, to which witnesses are isolated.
    accuracy: 0.0001
    # true: steps adapt to reach accuracy; false: fixed steps of max_step_size.
    use_error_control: true
    # pace the simulation at this multiple of real time [1], >= 0 (0: as fast as possible).
    target_realtime_rate: 0.0
    # publish events (e.g. visualizers) after every step, not only at their own periods.
    publish_every_time_step: false
  # the vertical energy regulation (diagrams.dribbling.arm.add_cor_regulator,
  # systems.dribbling.energy_regulation): the floor's COR identified per cycle, the plan's amplitude
  # scaled about z0 (AmplitudeScaledTrajectory) from the 1-DoF cycle map at K_H = the hand's nominal
  # stiffness, outside the dead band ELASTIC_COR_DEAD_BAND (no catch offset: the plan is in joint
  # space); meta["cor_estimate"] (N, 3) and meta["hand_amplitude"] (N, 2) log it. Off by default
  # (measured: it does not keep the ball under a COR error of +-10 %; the figures in
  # systems.dribbling.energy_regulation).
  cor_regulation: false
  # ESP+'s tolerance of the fixed point (38) [rad] (ETA_TOL); a step that cannot meet it within
  # eta_max_iter iterations ends the run with failure="controller".
  eta_tol: 1.0e-09
  # ESP+'s iteration bound of the fixed point (38) (ETA_MAX_ITER), >= 1.
  eta_max_iter: 40
  # which consumer of the measured joint torques sees the noise and the sensor_fault (the ablation
  # that locates the channel a sensor fault acts through): "none" (default) both; "clean_observer":
  # the ball observer reads the wrench of a second, fault-free JointTorqueWrenchEstimator (noise,
  # faults reach ESP+'s tau_ext only); "clean_esp": ESP+ reads that reader's tau_ext (they reach the
  # ball observer only). Each consumer's filter follows the noise it reads: the observer's wrench
  # noise model and ESP+'s ExternalTorqueFilter (not built for a fault-free reading).
  # contact_wrench_estimate logs the wrench the observer reads.
  sensing_ablation: none
# also compute the 1-DoF prediction table (one run per compare_sigmas: minutes).
compare: true
# the stiffness settings of the prediction table [deg], each in [0, 10].
compare_sigmas: [0.0, 2.5, 5.0, 10.0]
# simulated time of each run of the table [s], > 0.
compare_duration: 10.0
