# Scenario of `python -m diagrams demo` (DemoScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams demo --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario demo [--scenario FILE] [--set PATH=VALUE ...]
# the 1-DoF dribbling run (Fig. 20, dribble-1dof).
dribble_1dof:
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
# the cycle analysis (dribble-cycle).
dribble_cycle:
  # points per axis of the (A, T) maps of Figs. 15-16 and Table I, integer >= 10.
  grid: 100
  # points per axis of a Poincare-route map compared with the analytic routes (about 50-80 ms per
  # point), integer >= 0 (0: skip it).
  poincare_grid: 0
  # the hand stiffnesses K_H of Figs. 11, 13-14 [N/m], each > 0.
  fig11_stiffnesses: [50.0, 100.0, 200.0, 500.0]
  # the hand stiffnesses K_H of Figs. 15-16 and Table I [N/m], each > 0.
  table_stiffnesses: [50.0, 100.0, 200.0, 500.0, 1000.0, 5000.0]
  # the observer's error bound epsilon of Fig. 19 [m], > 0.
  observer_eps: 1.0
# the ESP gain maps (esp-gains).
esp_gains:
  # points per axis of the (M, K) grid, integer >= 5.
  n: 60
# the impact experiment (esp-impact).
esp_impact:
  # the stiffness settings to run, among soft, medium, stiff (sigma 0, 5, 10 deg).
  stiffnesses: [medium]
  # the controllers to run, among esp, esp+, tomei.
  controllers: [esp, esp+, tomei]
  # simulated time of each run [s], > 0.
  duration: 1.5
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
# the catching theory figures (catch-theory).
catch_theory:
  # restitution of the relative ball [1], in (0, 1) (Table I: 0.35).
  rho: 0.35
# the throw-and-catch run (throw-and-catch).
throw_and_catch:
  # plan the catch for the path measured in a throw-only run (the paper's one-off calibration)
  # instead of the nominal Table I path.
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
  # the simulator of the run (the diagram is discrete, its step contact.time_step: only the
  # real-time rate and publishing act).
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
# the 6-DoF dribbling runs, planar case and observer study (dribble-arm).
dribble_arm:
  # simulated time of each run [s], > 0.
  duration: 6.0
  # seed of the wrist-sensor noise, integer >= 0.
  seed: 0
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
  # the floor, the finger and their friction.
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
  # the dribbling controller (84)-(87); its finger must equal contact.finger (one hand).
  controller:
    # vertical trajectory (84) = (22) with p = 4/5 (A, z0, T, ramp); z is the height of the finger
    # plane. Default: the Fig. 11 cycle (A 0.17 m, z0 0.6 m, T 0.52 s) with the 0.5 s ramp-in from
    # rest at 0.6 m of the 1-DoF Fig. 20 scenario.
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
    # hand geometry (delta_x, Delta_H).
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
    # default set-point [rad, m] (the setpoint input overrides it). (phi_des, d_des)
    phi_des: 0.0
    # default set-point [rad, m] (the setpoint input overrides it). (phi_des, d_des)
    d_des: 0.6
    # PID gains of (86) [rad/m, rad/(m s), rad s/m]. (K_P_beta, K_I_beta, K_D_beta)
    K_P_beta: 0.15
    # PID gains of (86) [rad/m, rad/(m s), rad s/m]. (K_P_beta, K_I_beta, K_D_beta)
    K_I_beta: 0.03
    # PID gains of (86) [rad/m, rad/(m s), rad s/m]. (K_P_beta, K_I_beta, K_D_beta)
    K_D_beta: 0.15
    # PID gains of (87) [1, 1/s, s]. (K_P_gamma, K_I_gamma, K_D_gamma)
    K_P_gamma: 0.09
    # PID gains of (87) [1, 1/s, s]. (K_P_gamma, K_I_gamma, K_D_gamma)
    K_I_gamma: 0.003
    # PID gains of (87) [1, 1/s, s]. (K_P_gamma, K_I_gamma, K_D_gamma)
    K_D_gamma: 0.1
    # limit of |beta|, |gamma| [rad] (0.35 rad = 20 deg).
    max_tilt: 0.35
    # rate limit [m/s] of the horizontal hand reference of (85) (not in the paper; 0.3 m/s, inf
    # disables it). The observer's horizontal estimate can jump by a few cm when a contact begins;
    # following such a jump at once slides the finger under the ball, and the finger's friction
    # drags the ball along (measured in the arm simulation: 5 cm in 50 ms, then the ball is lost
    # within 3 s).
    max_follow_speed: 0.3
    # anti-windup bound of the integrals (|K_I int| <= this) [rad].
    integral_limit: 0.1
    # time [s] in which the hand comes to rest after hold (0.5 s).
    hold_stop_duration: 0.5
    # update period [s].
    period: 0.001
  # the ball observer (64)-(65) of the ideal-hand runs (Figs. 32, 35; the sliding mode).
  observer:
    # (force std [N], moment std [Nm]) per axis of the contact_wrench_EE input, white at period: the
    # noise model the pre-filter follows. The diagrams state it from their sensing chain
    # (ForceSensorParams.white_noise_std, JointTorqueWrenchEstimator.wrench_noise_std).
    wrench_noise: [0.0, 0.0]
    # the scatter [m] (std per axis) that the filtered wrench_noise may cause in the ball position
    # of (64)-(65) at |F| = lateral_threshold, the weakest force whose (64) point is used in every
    # axis (5 mm: a quarter of the 2 cm estimate budget).
    noise_tolerance: 0.005
    # corner of the third-order delay element (three equal first-order lags) on the position
    # estimate [Hz] (not stated; 25 Hz: group delay 19 ms).
    post_filter_hz: 25.0
    # |F| [N] above which the hand is in contact (sliding mode); 3 N is above the wrench estimator's
    # error out of contact in the arm simulation (1.4 N max).
    contact_threshold: 3.0
    # |F| [N] below which only the vertical channel is corrected (10 N): the contact point of (64)
    # moves by |Delta M| / |F| for a moment error Delta M of the estimated wrench; in the full arm
    # simulation the horizontal error of (64)-(65) is up to 27 mm for |F| = 3-5 N, 17 mm for 8-12 N,
    # 7 mm for 12-20 N and 0.7 mm above 20 N.
    lateral_threshold: 10.0
    # the horizontal channels are also off while |F| is below this share [1] of the largest |F| of
    # the current contact (0.6): the falling edge of a contact, where the load-compensation error is
    # largest relative to |F|.
    lateral_fraction: 0.6
    # equivalent-value filter of the horizontal channels [s] (0.1 s): their measurement (64)
    # scatters by ~1 cm between samples at moderate forces, which the vertical channel's 20 ms
    # filter would turn into velocity errors of ~0.5 m/s; the horizontal ball velocity changes
    # slowly (only through the hand tilt).
    lateral_tau_eq: 0.1
    # the horizontal channels' correction: "sliding" (the class default; the ideal hand's and the
    # elastic arm's) the sliding mode (51)-(55) per axis, gated by lateral_threshold; "kalman" (the
    # LWR diagram's) a per-axis Kalman update of position and velocity (kalman_update, not in the
    # paper) with the (64)-(65) point as measurement of variance R(F_n)
    # (lateral_measurement_variance) and no force gate (lateral_threshold then only sets the
    # pre-filter's reference force): weak contacts correct by their small gain, and the covariance
    # keeps the memory of the earlier ones (the sliding mode steps to the latest point, up to 1 cm
    # per sample). In contact the prediction takes the whole estimated force, the finger's friction
    # included (kalman_horizontal_acceleration), and (65)'s compression is taken at the estimate's
    # place on the finger (compression_at_estimate). Measured, LWR diagram (10 s, seed 0, RMS after
    # 3 s): nominal 0.401 ("sliding") -> 0.338 cm; under the wrist noise 0.5 N / 0.05 Nm kept, 0.86
    # cm (seed 0), where "sliding" loses the ball at 9.33 / 8.28 / 4.64 s (seeds 0-2; the weak
    # contacts' lock-out under the gate, docs/architecture.md); 2 s run, vertical RMS after 1 s 0.54
    # cm ("sliding" 0.74); the fault campaign's first levels 9/12 (5/12). The LWR diagram's default
    # (diagrams.dribbling.arm.LWR_BALL_OBSERVER). Not the class default: on the elastic arm, whose
    # (64) points at 3-5 N are biased by 28 mm (0.11 Nm / |F|, a bias the variance model does not
    # hold), the nominal 10 s run loses the ball at 2.32 s (1.866 cm RMS, kept, before the two
    # changes above).
    lateral_update: sliding
    # sigma_0 [Nm] of lateral_measurement_variance ("kalman"): the sensing chain's moment error
    # without noise (0.03 Nm: on the LWR diagram, nominal, the per-sample horizontal error of
    # (64)-(65) times |F| is 0.002-0.016 Nm for 3-15 N and 0.029 Nm for 15-20 N on a contact's
    # rising edge and peak; 0.035-0.06 Nm on its falling edge).
    lateral_model_error: 0.03
    # (q_flight, q_contact) [m^2/s^3] ("kalman"), the power spectral density of the white horizontal
    # acceleration the constant-velocity model leaves out, in flight and in contact. Measured on the
    # LWR diagram (nominal, 10 s; the true ball against the model): the finger's tangential
    # (friction) force changes the horizontal velocity by 0.024-0.032 m/s RMS per 145 ms contact
    # beyond the normal force's share, q_contact = 0.03^2 / 0.15 = 6e-3; the floor's friction by
    # 0.012 m/s RMS per 0.36 s flight, q_flight = 0.012^2 / 0.36 = 4e-4. The contact prediction now
    # carries the estimated tangential force (kalman_horizontal_acceleration), so what it leaves out
    # is that force's estimation error: measured (LWR, 2 s, per contact) 0.004-0.022 m/s against the
    # true impulse, where the normal force alone missed 0.017-0.127 m/s; q_contact is kept at the
    # friction's 6e-3, an upper bound (not re-measured over 10 s).
    lateral_process_noise: [0.0004, 0.006]
    # (position [m], velocity [m/s]) standard deviations per horizontal axis of the initial estimate
    # ("kalman"; initial_estimate, set_initial_estimate): (5 cm, 0.1 m/s), the diagrams' initial
    # estimate errors of 3 cm.
    lateral_initial_std: [0.05, 0.1]
    # predict the ball's spin and its effect on the floor bounce (needs the hand_spatial_velocity
    # input; see the class docstring). Not in the paper.
    spin_model: true
    # remove the post filter's delay from the vertical (gravity-axis) filtered outputs (not in the
    # paper; its 19 ms at 4 m/s are an 8 cm error). Each sampled lag y[k] = y[k-1] + alpha (u[k] -
    # y[k-1]) acts on smooth inputs as 1 - tau_e s + (tau_e h / 2 + tau_e^2) s^2 + ..., tau_e = h (1
    # - alpha) / alpha, so for a motion of constant acceleration a, with v3 = (y2 - y3) / tau_e, x =
    # y3 + 3 tau_e v3 + 3 tau_e^2 a,     xdot = v3 + (3 tau_e + h / 2) a exactly. a is the model
    # acceleration of each update (free fall, the floor law (7) in flight, g + F_n x_EE / m_B in
    # contact) passed through the same three lags, so that the outputs stay as smooth as the post
    # filter makes them (the raw a steps by F_n / m_B ~ 40 m/s^2 when a contact begins, 0.8 m/s in
    # xdot, and follows every wrench error). Vertically the motion is the model's (free fall, the
    # floor, the normal force) and the lag is most of the filtered error (LWR diagram, RMS after 3
    # s: 4.1 of 4.3 cm); horizontally the ball moves at ~0.1 m/s (lag error 2 mm) and its estimate
    # moves mostly by the sliding-mode corrections, which the lead would only sharpen (measured:
    # horizontal RMS 4.4 -> 4.5 mm, and in the closed LWR loop the ball lost at 2.1 s with the lead
    # on all axes), so the horizontal outputs keep the plain post filter. On by default.
    lag_compensation: true
    # the same compensation on the horizontal outputs too, with the raw model acceleration of the
    # last update (the former all-axis lead; not in the paper). Off by default; on in the
    # elastic-arm diagram, whose horizontal loop was built and measured with it (with the noise of
    # 0.05 Nm per joint torque it lost the ball at 4.4 s without it). Independent of
    # lag_compensation, which then still decides the vertical outputs.
    horizontal_lag_compensation: false
    # equivalent-value filter time constant [s] of the default gains (20 ms, the 1-DoF observer's
    # recommendation with a noisy force: the contact point of (64) moves by |Delta M| / |F| for a
    # moment error Delta M of the estimated wrench, and without the filter a 1 cm jump at the end of
    # a contact becomes a 1 m/s velocity error).
    tau_eq: 0.02
    # update period [s] (1 ms).
    period: 0.001
  # the ball observer of the LWR run (Figs. 33-34): LWR_BALL_OBSERVER, the horizontal Kalman update.
  arm_observer:
    # (force std [N], moment std [Nm]) per axis of the contact_wrench_EE input, white at period: the
    # noise model the pre-filter follows. The diagrams state it from their sensing chain
    # (ForceSensorParams.white_noise_std, JointTorqueWrenchEstimator.wrench_noise_std).
    wrench_noise: [0.0, 0.0]
    # the scatter [m] (std per axis) that the filtered wrench_noise may cause in the ball position
    # of (64)-(65) at |F| = lateral_threshold, the weakest force whose (64) point is used in every
    # axis (5 mm: a quarter of the 2 cm estimate budget).
    noise_tolerance: 0.005
    # corner of the third-order delay element (three equal first-order lags) on the position
    # estimate [Hz] (not stated; 25 Hz: group delay 19 ms).
    post_filter_hz: 25.0
    # |F| [N] above which the hand is in contact (sliding mode); 3 N is above the wrench estimator's
    # error out of contact in the arm simulation (1.4 N max).
    contact_threshold: 3.0
    # |F| [N] below which only the vertical channel is corrected (10 N): the contact point of (64)
    # moves by |Delta M| / |F| for a moment error Delta M of the estimated wrench; in the full arm
    # simulation the horizontal error of (64)-(65) is up to 27 mm for |F| = 3-5 N, 17 mm for 8-12 N,
    # 7 mm for 12-20 N and 0.7 mm above 20 N.
    lateral_threshold: 10.0
    # the horizontal channels are also off while |F| is below this share [1] of the largest |F| of
    # the current contact (0.6): the falling edge of a contact, where the load-compensation error is
    # largest relative to |F|.
    lateral_fraction: 0.6
    # equivalent-value filter of the horizontal channels [s] (0.1 s): their measurement (64)
    # scatters by ~1 cm between samples at moderate forces, which the vertical channel's 20 ms
    # filter would turn into velocity errors of ~0.5 m/s; the horizontal ball velocity changes
    # slowly (only through the hand tilt).
    lateral_tau_eq: 0.1
    # the horizontal channels' correction: "sliding" (the class default; the ideal hand's and the
    # elastic arm's) the sliding mode (51)-(55) per axis, gated by lateral_threshold; "kalman" (the
    # LWR diagram's) a per-axis Kalman update of position and velocity (kalman_update, not in the
    # paper) with the (64)-(65) point as measurement of variance R(F_n)
    # (lateral_measurement_variance) and no force gate (lateral_threshold then only sets the
    # pre-filter's reference force): weak contacts correct by their small gain, and the covariance
    # keeps the memory of the earlier ones (the sliding mode steps to the latest point, up to 1 cm
    # per sample). In contact the prediction takes the whole estimated force, the finger's friction
    # included (kalman_horizontal_acceleration), and (65)'s compression is taken at the estimate's
    # place on the finger (compression_at_estimate). Measured, LWR diagram (10 s, seed 0, RMS after
    # 3 s): nominal 0.401 ("sliding") -> 0.338 cm; under the wrist noise 0.5 N / 0.05 Nm kept, 0.86
    # cm (seed 0), where "sliding" loses the ball at 9.33 / 8.28 / 4.64 s (seeds 0-2; the weak
    # contacts' lock-out under the gate, docs/architecture.md); 2 s run, vertical RMS after 1 s 0.54
    # cm ("sliding" 0.74); the fault campaign's first levels 9/12 (5/12). The LWR diagram's default
    # (diagrams.dribbling.arm.LWR_BALL_OBSERVER). Not the class default: on the elastic arm, whose
    # (64) points at 3-5 N are biased by 28 mm (0.11 Nm / |F|, a bias the variance model does not
    # hold), the nominal 10 s run loses the ball at 2.32 s (1.866 cm RMS, kept, before the two
    # changes above).
    lateral_update: kalman
    # sigma_0 [Nm] of lateral_measurement_variance ("kalman"): the sensing chain's moment error
    # without noise (0.03 Nm: on the LWR diagram, nominal, the per-sample horizontal error of
    # (64)-(65) times |F| is 0.002-0.016 Nm for 3-15 N and 0.029 Nm for 15-20 N on a contact's
    # rising edge and peak; 0.035-0.06 Nm on its falling edge).
    lateral_model_error: 0.03
    # (q_flight, q_contact) [m^2/s^3] ("kalman"), the power spectral density of the white horizontal
    # acceleration the constant-velocity model leaves out, in flight and in contact. Measured on the
    # LWR diagram (nominal, 10 s; the true ball against the model): the finger's tangential
    # (friction) force changes the horizontal velocity by 0.024-0.032 m/s RMS per 145 ms contact
    # beyond the normal force's share, q_contact = 0.03^2 / 0.15 = 6e-3; the floor's friction by
    # 0.012 m/s RMS per 0.36 s flight, q_flight = 0.012^2 / 0.36 = 4e-4. The contact prediction now
    # carries the estimated tangential force (kalman_horizontal_acceleration), so what it leaves out
    # is that force's estimation error: measured (LWR, 2 s, per contact) 0.004-0.022 m/s against the
    # true impulse, where the normal force alone missed 0.017-0.127 m/s; q_contact is kept at the
    # friction's 6e-3, an upper bound (not re-measured over 10 s).
    lateral_process_noise: [0.0004, 0.006]
    # (position [m], velocity [m/s]) standard deviations per horizontal axis of the initial estimate
    # ("kalman"; initial_estimate, set_initial_estimate): (5 cm, 0.1 m/s), the diagrams' initial
    # estimate errors of 3 cm.
    lateral_initial_std: [0.05, 0.1]
    # predict the ball's spin and its effect on the floor bounce (needs the hand_spatial_velocity
    # input; see the class docstring). Not in the paper.
    spin_model: true
    # remove the post filter's delay from the vertical (gravity-axis) filtered outputs (not in the
    # paper; its 19 ms at 4 m/s are an 8 cm error). Each sampled lag y[k] = y[k-1] + alpha (u[k] -
    # y[k-1]) acts on smooth inputs as 1 - tau_e s + (tau_e h / 2 + tau_e^2) s^2 + ..., tau_e = h (1
    # - alpha) / alpha, so for a motion of constant acceleration a, with v3 = (y2 - y3) / tau_e, x =
    # y3 + 3 tau_e v3 + 3 tau_e^2 a,     xdot = v3 + (3 tau_e + h / 2) a exactly. a is the model
    # acceleration of each update (free fall, the floor law (7) in flight, g + F_n x_EE / m_B in
    # contact) passed through the same three lags, so that the outputs stay as smooth as the post
    # filter makes them (the raw a steps by F_n / m_B ~ 40 m/s^2 when a contact begins, 0.8 m/s in
    # xdot, and follows every wrench error). Vertically the motion is the model's (free fall, the
    # floor, the normal force) and the lag is most of the filtered error (LWR diagram, RMS after 3
    # s: 4.1 of 4.3 cm); horizontally the ball moves at ~0.1 m/s (lag error 2 mm) and its estimate
    # moves mostly by the sliding-mode corrections, which the lead would only sharpen (measured:
    # horizontal RMS 4.4 -> 4.5 mm, and in the closed LWR loop the ball lost at 2.1 s with the lead
    # on all axes), so the horizontal outputs keep the plain post filter. On by default.
    lag_compensation: true
    # the same compensation on the horizontal outputs too, with the raw model acceleration of the
    # last update (the former all-axis lead; not in the paper). Off by default; on in the
    # elastic-arm diagram, whose horizontal loop was built and measured with it (with the noise of
    # 0.05 Nm per joint torque it lost the ball at 4.4 s without it). Independent of
    # lag_compensation, which then still decides the vertical outputs.
    horizontal_lag_compensation: false
    # equivalent-value filter time constant [s] of the default gains (20 ms, the 1-DoF observer's
    # recommendation with a noisy force: the contact point of (64) moves by |Delta M| / |F| for a
    # moment error Delta M of the estimated wrench, and without the filter a 1 cm jump at the end of
    # a contact becomes a 1 m/s velocity error).
    tau_eq: 0.02
    # update period [s] (1 ms).
    period: 0.001
  # the arm's Cartesian impedance controller (88).
  impedance:
    # Cartesian stiffness, 6 diagonal values or 6x6 SPD [N/m, Nm/rad] (translation first).
    K_x: [1500.0, 1500.0, 1500.0, 200.0, 200.0, 200.0]
    # zeta of the default D_x [1], > 0.
    damping_ratio: 0.7
    # m0 of the default D_x [kg], > 0.
    nominal_mass: 8.0
    # I0 of the default D_x [kg m^2], > 0.
    nominal_inertia: 0.3
    # d_null [Nm s/rad], >= 0.
    nullspace_damping: 5.0
    # controller period [s], > 0.
    period: 0.001
    # maximum fixed-point iterations for qbar, integer >= 1.
    static_iterations: 10
  # gain of the acceleration observer (66) [1/s], > 0.
  k_O: 50.0
  # the acceleration observer compensates tau_ext (83).
  compensate_external_torque: true
  # wrist-sensor noise std [force [N], torque [Nm]], >= 0.
  sensor_noise: [0.0, 0.0]
  # the ball's start position in the world [m]; z >= ball.r_B.
  ball_start: [0.0, 0.65, 0.45]
  # the ball's start velocity in the world [m/s].
  ball_start_velocity: [0.0, 0.0, 3.5]
  # error of the observer's initial position estimate [m].
  estimate_error: [0.0, -0.03, 0.05]
  # feed the vertical acceleration of (84) forward through the impedance controller (without it (88)
  # cannot follow the fast half-wave).
  acceleration_feedforward: true
  # "observer" (the estimate reaches the controller) or "truth" (the ablation).
  feedback: observer
  # the simulator of every run.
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
  # time of the Fig. 35 set-point step [s], >= 0.
  tracking_time: 4.0
  # the step's new azimuth phi_des [deg].
  tracking_phi_deg: 45.0
  # the step's new distance d_des [m], > controller.finger.Delta_H.
  tracking_d: 0.67
  # simulated time of the Fig. 35 run [s], > tracking_time + 2 s.
  tracking_duration: 14.0
  # a horizontal push of the true ball, (t [s], dv_x, dv_y [m/s]); [] for none.
  ball_push: []
  # relative error [1] of the true floor restitution at 4 m/s (-0.1: 10 % less than the model's);
  # the controller and the observer keep the nominal floor.
  ball_cor_error: 0.0
  # the re-entry to the 1-DoF orbit alone (simulate_dribbling_arm(cycle_feedback=), the full arm
  # only; needs apex_feedback false).
  cycle_feedback: false
  # the apex-energy feedback on the measured apex, with the re-entry's clock shift
  # (simulate_dribbling_arm(apex_feedback=), the full arm only; default true).
  apex_feedback: true
