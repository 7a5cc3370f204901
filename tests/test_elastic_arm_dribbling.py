"""Issue 10: the elastic arm's link plan, joint-torque sensing, task correction and the
dribbling diagram, each against a closed form or an independent route."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from diagrams.dribbling.elastic_arm import (
    MODEL,
    X_HAND_EE,
    ElasticArmDribbleParams,
    link_plan,
    simulate_elastic_arm_dribbling,
)
from systems.common.simulation import make_simulator
from systems.elastic.arm import ElasticJointArm, hasy_arm_params, hasy_springs
from systems.elastic.esp import PAPER_K_P, EspController
from systems.elastic.hand_path import HandPathError, HandPathIK, plan_torques
from systems.elastic.task_correction import TaskCorrectedTrajectory, filter_discretisation
from systems.elastic.trajectory import DesiredTrajectorySource, SmoothedSampledTrajectory
from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator

PERIOD = 1e-3
PLATE_POINT_H = X_HAND_EE.multiply([0.04, 0.0, 0.0])
NORMAL_H = X_HAND_EE.rotation().matrix()[:, 0]


def test_smoothed_samples_are_a_gaussian_blend_with_exact_derivatives():
    dt, sigma, w = 1e-3, 0.01, 3.0
    t = np.arange(0.0, 2.0, dt)
    tr = SmoothedSampledTrajectory(0.0, dt, np.column_stack([np.sin(w * t), 2.0 + 0.5 * t]), sigma)
    a = np.exp(-0.5 * (w * sigma) ** 2)     # the blend's amplitude factor at omega
    for tt in (0.5, 1.0, 1.37):
        d = tr.derivatives(tt)
        exact = a * np.array([np.sin(w * tt), w * np.cos(w * tt), -w**2 * np.sin(w * tt),
                              -w**3 * np.cos(w * tt), w**4 * np.sin(w * tt)])
        np.testing.assert_allclose(d[:, 0], exact, atol=1e-6 * np.abs(exact).max() + 1e-9)
        np.testing.assert_allclose(d[:, 1], [2.0 + 0.5 * tt, 0.5, 0, 0, 0], atol=2e-6)   # lines stay lines
    h = 1e-6
    for k in range(3):    # each row is the derivative of the previous one
        fd = (tr.derivatives(0.7 + h)[k] - tr.derivatives(0.7 - h)[k]) / (2 * h)
        np.testing.assert_allclose(fd, tr.derivatives(0.7)[k + 1], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(tr.derivatives(-5.0)[0], [0.0, 2.0], atol=1e-12)    # the ends are held
    np.testing.assert_allclose(tr.derivatives(-5.0)[1:], 0.0, atol=1e-5)   # round-off of sigma^-4 sums
    with pytest.raises(ValueError, match="sigma"):
        SmoothedSampledTrajectory(0.0, dt, np.zeros((10, 2)), 2e-3)


def test_hand_path_ik_reaches_every_sample_and_names_the_unreachable_time():
    ik = HandPathIK(MODEL, "hand", PLATE_POINT_H, NORMAL_H)
    t = np.linspace(0.0, 0.2, 21)
    P = np.column_stack([np.zeros_like(t), np.full_like(t, 0.4), 0.6 + 0.1 * t])
    N = np.tile([0.0, 0.0, -1.0], (t.size, 1))
    q = ik.path(t, P, N, [np.array([np.pi / 2, 0.3, 0.0, -1.2, 0.0])])
    for qk, pk in zip(q, P):
        p, nrm, _ = ik.task(qk)
        np.testing.assert_allclose(p, pk, atol=1e-9)
        np.testing.assert_allclose(nrm, [0, 0, -1.0], atol=1e-9)
    P[15, 1] = 2.0        # far outside the 0.86 m arm
    with pytest.raises(HandPathError, match=r"t = 0\.1500 s"):
        ik.path(t, P, N, [np.array([np.pi / 2, 0.3, 0.0, -1.2, 0.0])])


def _esp_tracking_run(trajectory, sigma_deg, duration, k_O=200.0):
    """ESP+ on the dribbling arm following ``trajectory`` with no ball, plus the joint-torque
    estimator; returns the logs."""
    params = hasy_arm_params(sigma_deg=sigma_deg, model=MODEL)
    b = DiagramBuilder()
    arm = ElasticJointArm(params, builder=b)
    esp = b.AddSystem(EspController(arm, "esp+", K_P=np.array(PAPER_K_P), derivatives="stencil", eta_max_iter=60, period=PERIOD))
    src = b.AddSystem(DesiredTrajectorySource(trajectory))
    b.Connect(src.get_output_port(), esp.GetInputPort("desired_trajectory"))
    b.Connect(arm.ports["link_state"], esp.GetInputPort("link_state"))
    b.Connect(arm.ports["motor_state"], esp.GetInputPort("motor_state"))
    b.Connect(esp.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    est = b.AddSystem(JointTorqueWrenchEstimator(k_O, model=MODEL, X_BodyEE=X_HAND_EE))
    b.Connect(arm.ports["link_state"], est.GetInputPort("link_state"))
    b.Connect(arm.ports["joint_torque"], est.GetInputPort("joint_torque"))
    logs = {}
    for name, port in (("u", arm.ports["applied_motor_torque"]), ("x", arm.ports["link_state"]),
                       ("tau", est.GetOutputPort("tau_ext_estimate")), ("w", est.GetOutputPort("contact_wrench_EE"))):
        logs[name] = b.AddSystem(VectorLogSink(port.size(), 1e-3))
        b.Connect(port, logs[name].get_input_port())
    sim = make_simulator(b.Build(), accuracy=1e-6, max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    d0 = trajectory.derivatives(0.0)
    arm.set_state(ctx, d0[0], d0[1], arm.static_equilibrium_motor_positions(d0[0]), d0[1])
    sim.AdvanceTo(duration)
    out = {k: v.FindLog(ctx).data().T for k, v in logs.items()}
    out["t"] = logs["u"].FindLog(ctx).sample_times()
    return out, params


def test_plan_torques_equal_what_esp_plus_applies_and_the_joint_torque_estimate_is_zero_in_free_motion():
    """Two routes to the motor torque of the dribbling plan: (2) with theta = q + psi^-1(tau)
    on the plan (``plan_torques``), and the ESP+ controller tracking it in simulation. And with
    no contact the momentum observer's tau_ext estimate stays at round-off of the motion."""
    trajectory, _, _ = link_plan("plate", duration=1.2)
    logs, params = _esp_tracking_run(trajectory, 5.0, 1.2)
    sel = (logs["t"] > 0.5) & (logs["t"] < 1.2)   # after the start transient (the springs start unloaded by the acceleration)
    plan = plan_torques(params, trajectory, logs["t"][sel])
    err = np.abs(plan.motor_torque - logs["u"][sel])
    # the controller holds u for 1 ms: the routes differ by 1.7 % of the peak at the fast
    # half-wave, first order in the hold (0.4 % with a 0.25 ms controller)
    assert err.max() < 0.025 * np.abs(plan.motor_torque).max()
    q_plan = np.array([trajectory.derivatives(t)[0] for t in logs["t"][sel]])
    assert np.abs(logs["x"][sel, :5] - q_plan).max() < 2e-3
    assert np.abs(logs["tau"][sel]).max() < 0.02          # Nm, during the full dribbling motion
    assert np.abs(logs["w"][sel, :3]).max() < 0.2         # N at the hand


def test_joint_torque_observer_converges_with_its_closed_form_and_the_wrench_map_inverts_j_transpose():
    """At rest under a constant tau_ext (tau_J = g(q) - tau_ext) the trapezoidal momentum
    observer gives r_k = tau_ext (1 - ((1 - K h / 2) / (1 + K h / 2))^k); the 5-column map
    returns a wrench [F; 0, M_y, M_z] from tau = J_v^T F + J_w^T M."""
    K, h = 200.0, 1e-3
    est = JointTorqueWrenchEstimator(K, model=MODEL, X_BodyEE=X_HAND_EE)
    ik = HandPathIK(MODEL, "hand", PLATE_POINT_H, NORMAL_H)
    q = ik.path([0.0], [[0.0, 0.4, 0.65]], [[0, 0, -1.0]], [np.array([np.pi / 2, 0.3, 0.0, -1.2, 0.0])])[0]
    plant, ctx = est._plant, est._ctx
    plant.SetPositions(ctx, q)
    g = -plant.CalcGravityGeneralizedForces(ctx)
    from pydrake.multibody.tree import JacobianWrtVariable
    frame = plant.GetBodyByName("hand").body_frame()
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, frame, X_HAND_EE.translation(),
                                          plant.world_frame(), plant.world_frame())
    R = frame.CalcPoseInWorld(ctx).multiply(X_HAND_EE).rotation().matrix()
    F_E, M_E = np.array([-12.0, 1.5, 0.8]), np.array([0.0, 0.3, -0.2])
    tau_ext = J[3:].T @ R @ F_E + J[:3].T @ R @ M_E
    b = DiagramBuilder()
    s = b.AddSystem(est)
    b.Connect(b.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(5)]))).get_output_port(),
              s.GetInputPort("link_state"))
    b.Connect(b.AddSystem(ConstantVectorSource(g - tau_ext)).get_output_port(), s.GetInputPort("joint_torque"))
    sim = make_simulator(b.Build())
    sc = s.GetMyContextFromRoot(sim.get_context())
    rho = (1 - K * h / 2) / (1 + K * h / 2)
    for k in (1, 5, 20, 100):
        sim.AdvanceTo(k * h + 1e-9)   # the update at t = k h is the k-th after the first (r = 0 there)
        np.testing.assert_allclose(s.GetOutputPort("tau_ext_estimate").Eval(sc), tau_ext * (1 - rho ** k),
                                   rtol=1e-9, atol=1e-9)
    w = s.GetOutputPort("contact_wrench_EE").Eval(sc)
    np.testing.assert_allclose(w, np.concatenate([F_E, M_E]) * (1 - rho ** 100), atol=1e-8)
    assert s.GetOutputPort("condition_number").Eval(sc)[0] < 100


def test_task_correction_filter_is_the_fourth_order_lag():
    w, h = 20.0, 1e-3
    Ad, Bd, c4 = filter_discretisation(w, h)
    x = np.zeros(4)
    for _ in range(200):
        x = Ad @ x + Bd * 1.0
    t = 0.2
    wt = w * t
    exact = 1 - np.exp(-wt) * (1 + wt + wt**2 / 2 + wt**3 / 6)      # step response of w^4/(s+w)^4
    exact_d1 = w * np.exp(-wt) * wt**3 / 6
    assert x[0] == pytest.approx(exact, abs=1e-12)
    assert x[1] == pytest.approx(exact_d1, abs=1e-10)
    d4 = c4 @ np.concatenate([x, [1.0]])
    exact_d4 = w**4 * np.exp(-wt) * (1 - 3 * wt + 1.5 * wt**2 - wt**3 / 6)
    assert d4 == pytest.approx(exact_d4, rel=1e-8)


def test_task_correction_moves_the_hand_towards_the_target():
    sys_ = TaskCorrectedTrajectory(MODEL, "hand", PLATE_POINT_H, NORMAL_H)
    ik = sys_.ik
    q0 = ik.path([0.0], [[0.0, 0.4, 0.65]], [[0, 0, -1.0]], [np.array([np.pi / 2, 0.3, 0.0, -1.2, 0.0])])[0]
    target = np.array([0.01, 0.41, 0.9, 0.0, 0.0, -1.0])      # 1 cm in x and y; z is not corrected
    dq = sys_.correction(q0, target)
    p, nrm, _ = ik.task(q0 + dq)
    np.testing.assert_allclose(p[:2], [0.01, 0.41], atol=5e-4)   # first order in 1.4 cm
    assert abs(p[2] - 0.65) < 5e-4 and np.linalg.norm(nrm - [0, 0, -1]) < 5e-3
    # in a diagram the output converges to nominal + correction
    b = DiagramBuilder()
    s = b.AddSystem(sys_)
    nom = np.concatenate([q0, np.zeros(20)])
    b.Connect(b.AddSystem(ConstantVectorSource(nom)).get_output_port(), s.GetInputPort("nominal_trajectory"))
    b.Connect(b.AddSystem(ConstantVectorSource(target)).get_output_port(), s.GetInputPort("task_target"))
    sim = make_simulator(b.Build())
    sim.AdvanceTo(2.0)
    out = s.GetOutputPort("desired_trajectory").Eval(s.GetMyContextFromRoot(sim.get_context()))
    np.testing.assert_allclose(out[:5], q0 + dq, atol=1e-6)
    np.testing.assert_allclose(out[5:], 0.0, atol=1e-4)


def test_bad_input_is_refused_before_simulating():
    with pytest.raises(ValueError, match="sigma_deg"):
        simulate_elastic_arm_dribbling(duration=1.0, sigma_deg=10.5)
    with pytest.raises(ValueError, match="hand"):
        simulate_elastic_arm_dribbling(duration=1.0, sigma_deg=0.0, hand="glove")
    with pytest.raises(ValueError, match="duration"):
        simulate_elastic_arm_dribbling(duration=-1.0, sigma_deg=0.0)
    with pytest.raises(HandPathError, match="out of reach"):
        simulate_elastic_arm_dribbling(duration=1.0, sigma_deg=0.0,
                                       params=ElasticArmDribbleParams(dribble_point=(0.0, 1.5)))
    with pytest.raises(ValueError, match="vsa_rate"):
        ElasticArmDribbleParams(vsa_rate=0.0)
    with pytest.raises(ValueError, match="ball_push"):
        ElasticArmDribbleParams(ball_push=(1.0, 0.5))


def test_fingers_dribble_from_joint_torques_with_k_eff_logged():
    """3 s at sigma = 0 with the elastic fingers: the ball keeps bouncing between the floor
    and the hand, the hand follows it horizontally, the logged K_eff is the model's at the
    logged configuration, and the contact wrench estimated from the joint torques follows
    the true contact force."""
    r = simulate_elastic_arm_dribbling(duration=3.0, sigma_deg=0.0, hand="fingers")
    assert not r.ball_lost and r.failure is None
    t = r.t
    hand_contacts = np.diff(r.contact_flags[:, 1]) > 0.5
    assert hand_contacts.sum() >= 5                     # one hand contact per 0.52 s cycle
    assert r.meta["ball_drift"] < 0.12
    # the logged K_eff against the closed form of the springs in series (K_P^-1 + 1/kappa per
    # joint, mapped by the lever arm dz/dq_i of the finger contact point), with the lever arms
    # by finite differences of the point's height on a plant of our own and kappa by finite
    # differences of the HASy torque curves at sigma = 0: 1/K = sum_i (dz/dq_i)^2 (1/K_P,i + 1/kappa_i)
    fp = ElasticArmDribbleParams().finger
    height = _point_height(X_HAND_EE.multiply([fp.delta_x, 0.0, fp.Delta_H]))
    kappa = np.array([(s.torque(1e-6) - s.torque(-1e-6)) / 2e-6 for s in hasy_springs(0.0, 5)])
    for k in (500, 1500, 2500):      # samples where K_eff is evaluated, not interpolated
        h = 1e-6
        lever = np.array([(height(r.q[k] + h * e) - height(r.q[k] - h * e)) / (2 * h) for e in np.eye(5)])
        K_series = 1.0 / np.sum(lever ** 2 * (1.0 / np.array(PAPER_K_P) + 1.0 / kappa))
        assert r.K_eff[k] == pytest.approx(K_series, rel=1e-6)
    # estimated normal force (on the hand, -x_EE) against the true one, in contact, after the start
    R = r.hand_pose[:, 3:12].reshape(-1, 3, 3, order="F")
    f_true = np.einsum("kji,kj->ki", R, r.contact_force)[:, 0]
    sel = (t > 1.0) & (r.contact_flags[:, 1] > 0.5)
    err = np.abs(r.contact_wrench_estimate[sel, 0] - f_true[sel])
    assert np.median(err) < 0.15 * np.abs(f_true[sel]).max()
    assert np.all(np.isfinite(r.motor_power)) and r.sigma_deg.shape == t.shape


def _point_height(point_H):
    """z [m] in {W} of ``point_H`` (hand frame) at q, on a plant of the test's own."""
    from pydrake.multibody.plant import MultibodyPlant

    from systems.common.models import add_model
    plant = MultibodyPlant(0.0)
    add_model(plant, MODEL)
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    frame = plant.GetBodyByName("hand").body_frame()

    def height(q):
        plant.SetPositions(ctx, q)
        return float(plant.CalcPointsPositions(ctx, frame, point_H, plant.world_frame())[2, 0])

    return height


def test_admissible_stiffness_follows_the_1dof_map():
    """The plate hand: K_H = K_eff grows from ~230 N/m (sigma 0) to above 1000 N/m (sigma 10),
    where the Fig. 11 cycle is gone. Checked against an independent route: K_H from the springs
    in series at the start posture (finite differences of the contact point's height and of the
    torque curves) and the spectral radius of the analytic cycle with the exact onset and the
    exact impact map (the route the Poincare multipliers agree with to 2e-9, docs/papers/dribbling.md), the floor
    restitution from the Hunt-Crossley law at the cycle's impact speed: the same admissible
    settings, spectral radii within 0.03."""
    from diagrams.dribbling.elastic_arm import admissible_stiffness, predict_1dof
    from systems.dribbling.ball1d import BallParams
    from systems.dribbling.cycle import NoCycleError, analytic_cycle
    from systems.dribbling.hand import HandParams
    params = ElasticArmDribbleParams()
    trajectory, _, _ = link_plan("plate", params, duration=0.1)
    q0 = trajectory.derivatives(0.0)[0]
    lo, hi, grid, rho = admissible_stiffness("plate", params, q0)
    height = _point_height(X_HAND_EE.multiply([params.plate.delta_x, 0.0, 0.0]))
    lever = np.array([(height(q0 + 1e-6 * e) - height(q0 - 1e-6 * e)) / 2e-6 for e in np.eye(5)])
    hp, b, floor = params.hand_trajectory, params.ball, params.contact.floor
    hand = HandParams(A=hp.A, z0=hp.z0, T=hp.T, p=hp.p)
    indep = []
    for s in grid:
        kappa = np.array([(sp.torque(1e-6) - sp.torque(-1e-6)) / 2e-6 for sp in hasy_springs(float(s), 5)])
        K = 1.0 / np.sum(lever ** 2 * (1.0 / np.array(PAPER_K_P) + 1.0 / kappa))
        cor, r = 0.85, np.inf
        for _ in range(2):
            try:
                c = analytic_cycle(BallParams(m_B=b.m_B, r_B=b.r_B, g=b.g, K_H=K, COR=cor), hand, onset="exact")
            except NoCycleError:
                r = np.inf
                break
            r = c.spectral_radius("saltation")
            v = -c.z_BII_minus[1]                                          # impact speed
            cor = float(np.clip(1.0 - 2.0 * floor.D * v / (3.0 * floor.K), 0.05, 0.99))
        indep.append(r)
    indep = np.array(indep)
    admissible = (grid >= lo) & (grid <= hi)
    assert lo == 0.0 and hi < 10.0
    np.testing.assert_array_equal(admissible, indep <= 1.0 - params.stability_margin)
    assert np.all(np.abs(rho[admissible] - indep[admissible]) < 0.03)
    assert np.all(~np.isfinite(rho) == ~np.isfinite(indep))            # the cycle ends at the same setting
    assert predict_1dof(200.0, params)["stable"]


@pytest.mark.slow
def test_thirty_seconds_from_joint_torques_and_the_adapted_stiffness_costs_less_power():
    """Targets of issue 10: 30 s at sigma = 0 from joint-torque sensing only with the estimate
    RMS <= 2 cm after 3 s; with the online adaptation the ball is kept too (20 s: sigma settles at
    1.8 deg after 14 s, measured), sigma settles inside the admissible settings, and its per-cycle
    peak motor power is below the sigma = 0 run's (measured 91 W against 229 W)."""
    from diagrams.dribbling.elastic_arm_study import cycle_metrics
    fixed = simulate_elastic_arm_dribbling(duration=30.0, sigma_deg=0.0, hand="fingers")
    assert not fixed.ball_lost
    err = np.linalg.norm(fixed.ball_position_estimate - fixed.ball_position, axis=1)[fixed.t >= 3.0]
    assert np.sqrt(np.mean(err ** 2)) <= 0.02
    adapted = simulate_elastic_arm_dribbling(duration=20.0, sigma_deg=0.0, hand="fingers", adapt_stiffness=True)
    assert not adapted.ball_lost
    late = adapted.t >= 16.0
    s_end = adapted.sigma_deg[late]
    assert np.ptp(s_end) < 1e-9                              # settled
    lo, hi = adapted.meta["admissible_sigma"]
    assert lo <= s_end[0] <= hi and s_end[0] > 0.0
    assert cycle_metrics(adapted, after=16.0)["P_max"] < cycle_metrics(fixed, after=3.0)["P_max"]


@pytest.mark.slow
def test_joint_torque_noise_elastic_arm_keeps_the_ball():
    """White joint-torque noise at 1 kHz, 0.05 Nm on each joint of the elastic arm: with its
    observer following the stated noise (pre-filter 191 Hz) and ESP+'s tau_ext filtered within its
    noise budget (joint 5 at 4.4 rad/s) the ball is kept. The suite runs 10 s, 19 cycles, with
    seed 0, the fault campaign's noise x1: before the filter that run stopped at 7.03 s (the
    forearm motor saturated under the noise ESP+ read from tau_ext, the arm diverged and (38)
    folded, ``failure="controller"``); the 30 s run keeps the ball (RMS 1.93 cm, December 2026)."""
    r = simulate_elastic_arm_dribbling(duration=10.0, sigma_deg=0.0, hand="fingers", seed=0,
                                       params=ElasticArmDribbleParams(joint_torque_noise=0.05))
    assert r.meta["external_torque_filter_corners"][4] < 10.0
    assert r.failure is None


@pytest.mark.slow
def test_wrist_sensor_noise_lwr_keeps_the_ball_at_twice_the_stated_noise_with_the_defaults():
    """White wrist-sensor noise at 1 kHz, twice the stated 0.5 N / 0.05 Nm per axis, on the LWR
    with its defaults (nothing tuned by the user: the observer's pre-filter derived from the
    noise, the horizontal Kalman update, the apex-energy feedback): the ball is kept with an
    estimate RMS after 3 s within 3 cm (15 s, seed 1: 1.96 cm; at the stated noise 0.68 cm).
    Before the Kalman update the defaults lost it at 6.2 s at the stated noise and needed a
    50 Hz pre-filter set by hand."""
    from diagrams.dribbling.arm import simulate_dribbling_arm
    lwr = simulate_dribbling_arm(duration=10.0, sensor_noise=(1.0, 0.1), seed=1)
    assert not lwr.ball_lost and lwr.failure is None
    err = np.linalg.norm(lwr.ball_position_estimate - lwr.ball_position, axis=1)[lwr.t >= 3.0]
    assert np.sqrt(np.mean(err ** 2)) <= 0.03


def test_truth_ablation_runs_the_same_loop_with_the_true_ball():
    """feedback="truth" gives the dribbling controller the true ball: the hand follows the true
    horizontal position, so the drift from the dribbling point stays at most that of the
    estimate-fed run (both short runs keep the ball)."""
    est = simulate_elastic_arm_dribbling(duration=2.0, sigma_deg=5.0, hand="fingers")
    tru = simulate_elastic_arm_dribbling(duration=2.0, sigma_deg=5.0, hand="fingers",
                                         params=ElasticArmDribbleParams(feedback="truth"))
    assert not est.ball_lost and not tru.ball_lost
    assert tru.meta["ball_drift"] <= est.meta["ball_drift"] + 0.01
    with pytest.raises(ValueError, match="feedback"):
        ElasticArmDribbleParams(feedback="oracle")


@pytest.mark.slow
def test_prediction_matches_the_simulated_arm_where_the_1dof_model_applies():
    """sigma = 5 deg with the fingers: the 1-DoF orbit at K_H = K_eff (series fingers) predicts
    the contact duration and the apex (measured: 0.185 / 0.185 s, 0.708 / 0.709 m) and the
    contact's phase on the hand trajectory to 20 ms (0.204 / 0.185 s); the arm's cycles keep the
    hand period (0.513 s against T = 0.52 s; the 1-DoF orbit has period T by construction, so
    that is a check of the arm, not a prediction); its contact-force peaks are above the
    massless-hand prediction (link inertia behind the springs)."""
    from diagrams.dribbling.elastic_arm_study import prediction_table
    (row,) = prediction_table((5.0,), duration=8.0)
    sim, pred = row.simulated, row.predicted
    T = ElasticArmDribbleParams().hand_trajectory.T
    assert row.failure is None and pred["stable"] and sim["cycles"] >= 8
    assert sim["period"] == pytest.approx(T, rel=0.015)
    assert sim["contact_duration"] == pytest.approx(pred["contact_duration"], rel=0.02)
    assert abs(sim["onset_phase"] - pred["onset_phase"]) < 0.03
    assert sim["apex"] == pytest.approx(pred["apex"], rel=0.03)
    assert pred["F_max"] < sim["F_max"] < 1.3 * pred["F_max"]
    assert 100.0 < row.K_H < 200.0


def test_joint_torque_noise_reaches_the_wrench_as_its_closed_form():
    """White noise of std sigma on tau_J at rest: the trapezoidal residual is the Tustin lag
    r_{k+1} (1 + c) = r_k (1 - c) - c (n_k + n_{k+1}), c = K h / 2, so its variance is
    sigma^2 c / (1 + c) (a tenth of sigma^2 at K = 200); the wrench output scatters as
    ``wrench_noise_std`` says (the residual's noise through the least-squares map)."""
    from pydrake.common import RandomDistribution, RandomGenerator
    from pydrake.systems.primitives import Adder, Gain, RandomSource, VectorLogSink

    K, h, sigma = 200.0, 1e-3, 0.05
    est = JointTorqueWrenchEstimator(K, model=MODEL, X_BodyEE=X_HAND_EE)
    q = np.array([np.pi / 2, 0.3, 0.0, -1.2, 0.0])
    plant, ctx = est._plant, est._ctx
    plant.SetPositions(ctx, q)
    g = -plant.CalcGravityGeneralizedForces(ctx)
    b = DiagramBuilder()
    s = b.AddSystem(est)
    b.Connect(b.AddSystem(ConstantVectorSource(np.concatenate([q, np.zeros(5)]))).get_output_port(),
              s.GetInputPort("link_state"))
    noise = b.AddSystem(RandomSource(RandomDistribution.kGaussian, 5, h))
    gain = b.AddSystem(Gain(sigma, 5))
    add = b.AddSystem(Adder(2, 5))
    b.Connect(noise.get_output_port(), gain.get_input_port())
    b.Connect(gain.get_output_port(), add.get_input_port(0))
    b.Connect(b.AddSystem(ConstantVectorSource(g)).get_output_port(), add.get_input_port(1))
    b.Connect(add.get_output_port(), s.GetInputPort("joint_torque"))
    log_r = b.AddSystem(VectorLogSink(5, h))
    log_w = b.AddSystem(VectorLogSink(6, h))
    b.Connect(s.GetOutputPort("tau_ext_estimate"), log_r.get_input_port())
    b.Connect(s.GetOutputPort("contact_wrench_EE"), log_w.get_input_port())
    d = b.Build()
    sim = make_simulator(d)
    d.SetRandomContext(sim.get_mutable_context(), RandomGenerator(3))
    sim.AdvanceTo(5.0)
    r = log_r.FindLog(sim.get_context()).data()[:, 100:]
    w = log_w.FindLog(sim.get_context()).data()[:, 100:]
    c = K * h / 2
    assert est.residual_noise_gain() == pytest.approx(c / (1 + c))
    np.testing.assert_allclose(r.std(axis=1), sigma * np.sqrt(c / (1 + c)), rtol=0.1)   # ~500 independent samples
    expect = est.wrench_noise_std(q, sigma)
    np.testing.assert_allclose(w.std(axis=1)[[0, 1, 2, 4, 5]], expect[[0, 1, 2, 4, 5]], rtol=0.1)
    assert w.std(axis=1)[3] == 0.0 and expect[3] == 0.0
    with pytest.raises(ValueError, match="tau_noise_std"):
        est.wrench_noise_std(q, -0.1)


def test_sensing_ablation_gives_one_consumer_a_fault_free_joint_torque_reader():
    """The measured joint torques reach ESP+ (tau_ext) and the ball observer (the wrench) through
    one momentum observer. ``sensing_ablation`` gives one of them a second, fault-free reader,
    and each consumer's filter follows the noise it reads: the observer's wrench noise model
    (also for a ``sensor_fault``'s per-joint noise, the same model as ``joint_torque_noise``) and
    ESP+'s ``ExternalTorqueFilter`` (built only for a noisy tau_ext). During the first flight
    (no contact, t < 0.11 s) the wrench the observer reads steps from sample to sample by the
    Tustin residual's increments of the noise through the wrench map (closed form from the
    residual's impulse response), or, from the fault-free reader, by less than a tenth of that."""
    from diagrams.dribbling.elastic_arm import DribbleElasticArmScenario, build_elastic_arm_dribbling
    from systems.elastic.torque_filter import momentum_residual_impulse
    from systems.sensing.sensor_faults import SensorFaultParams

    s = DribbleElasticArmScenario(duration=0.1)
    sigma = 0.1

    def build(**kw):
        return build_elastic_arm_dribbling(duration=0.1, sigma_deg=s.sigma_deg, hand=s.hand, seed=0,
                                           params=ElasticArmDribbleParams(**kw))

    both = build(joint_torque_noise=sigma)
    w = np.array(both.observer.params.wrench_noise)
    assert np.all(w > 0) and both.external_torque_poles[4] > 0
    fault = build(sensor_fault=SensorFaultParams(noise_std=(sigma,) * 5))
    np.testing.assert_allclose(fault.observer.params.wrench_noise, w, rtol=1e-12)
    clean_obs = build(joint_torque_noise=sigma, sensing_ablation="clean_observer")
    assert clean_obs.observer.params.wrench_noise == (0.0, 0.0)
    np.testing.assert_array_equal(clean_obs.external_torque_poles, both.external_torque_poles)
    clean_esp = build(joint_torque_noise=sigma, sensing_ablation="clean_esp")
    np.testing.assert_allclose(clean_esp.observer.params.wrench_noise, w, rtol=1e-12)
    assert not np.any(clean_esp.external_torque_poles)

    imp = momentum_residual_impulse(ElasticArmDribbleParams().k_O, 1e-3)
    step_ratio = np.sqrt(np.sum(np.diff(np.r_[0.0, imp]) ** 2) / np.sum(imp ** 2))   # std(r_k+1 - r_k) / std(r)
    q0 = both.trajectory.derivatives(0.0)[0]
    from systems.sensing.joint_torque_wrench import JointTorqueWrenchEstimator
    expect = JointTorqueWrenchEstimator(200.0, model=MODEL, X_BodyEE=X_HAND_EE).wrench_noise_std(q0, sigma)[:3] * step_ratio

    def force_steps(built):
        built.simulator.AdvanceTo(0.1)
        F = built.logs["wrench_hat"].FindLog(built.simulator.get_context()).data()[:3, 10:100]
        return np.diff(F, axis=1).std(axis=1)

    noisy = force_steps(both)
    np.testing.assert_allclose(noisy, expect, rtol=0.25)           # 89 near-independent steps
    assert np.all(force_steps(clean_obs) < 0.1 * noisy)
    np.testing.assert_allclose(force_steps(clean_esp), expect, rtol=0.25)
    with pytest.raises(ValueError, match="sensing_ablation"):
        ElasticArmDribbleParams(sensing_ablation="clean_ball")
