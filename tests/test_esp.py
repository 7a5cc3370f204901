"""ESP / ESP+ (46)-(60): the closed loop realises (37), (52), (60); Lyapunov (74)-(75);
passivity (71); linear-spring form (Fig. 9); quasi-rigid limit; eta solver; bad input."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.simulation import make_simulator
from systems.elastic.arm import ArmParams, ElasticJointArm, hasy_arm_params
from systems.elastic.baselines import PDPlus
from systems.elastic.esp import ConstantDamping, EspController, EtaSolverError, ModalDamping
from systems.elastic.springs import LinearSpring
from systems.elastic.trajectory import DesiredTrajectorySource, SinusoidTrajectory

Q_D = np.array([0.3, 0.9, -0.2, 1.0, 0.2])
TRAJ = SinusoidTrajectory(Q_D, 0.15, 2.5)
CONST = ConstantDamping(D=np.diag([3.0, 3.0, 1.0, 1.5, 0.2]), K_D=np.diag([20.0, 20.0, 15.0, 15.0, 2.0]))
K_P = np.array([300.0, 300.0, 200.0, 200.0, 20.0])


def _loop(variant, damping=CONST, params=None, period=0.0, dt=2e-4, duration=0.4, x0_offset=0.05,
          tau_ext=None):
    builder = DiagramBuilder()
    # The theory has no input saturation: the structural checks use the arm without torque limits.
    arm = ElasticJointArm(params or hasy_arm_params("medium", torque_limits=()), builder=builder)
    ctrl = builder.AddSystem(EspController(arm, variant, K_P=K_P, damping=damping, period=period,
                                           derivatives="stencil", external_torque_input=tau_ext is not None))
    src = builder.AddSystem(DesiredTrajectorySource(TRAJ))
    builder.Connect(src.get_output_port(), ctrl.GetInputPort("desired_trajectory"))
    builder.Connect(arm.ports["link_state"], ctrl.GetInputPort("link_state"))
    builder.Connect(arm.ports["motor_state"], ctrl.GetInputPort("motor_state"))
    builder.Connect(ctrl.GetOutputPort("motor_torque"), arm.ports["motor_torque"])
    logs = {k: LogVectorOutput(arm.ports[k], builder, dt) for k in ("link_state", "motor_state")}
    diagram = builder.Build()
    sim = make_simulator(diagram, accuracy=1e-9, integration_scheme="runge_kutta5", max_step_size=dt)
    ctx = sim.get_mutable_context()
    if tau_ext is not None:  # applied to the links and known to the controller
        arm.ports["external_generalized_force"].FixValue(arm.plant.GetMyMutableContextFromRoot(ctx), tau_ext)
        ctrl.GetInputPort("external_torque").FixValue(ctrl.GetMyMutableContextFromRoot(ctx), tau_ext)
    th = arm.static_equilibrium_motor_positions(Q_D)
    arm.set_state(ctx, Q_D + x0_offset, np.zeros(5), th + x0_offset, np.zeros(5))
    sim.AdvanceTo(duration)
    L, Mo = logs["link_state"].FindLog(ctx), logs["motor_state"].FindLog(ctx)
    return arm, ctrl, L.sample_times(), L.data(), Mo.data()


@pytest.fixture(scope="module", params=["esp", "esp+"])
def loop(request):
    return request.param, _loop(request.param)


def _terms_along(ctrl, t, X, Th, tau_ext=None):
    out = []
    for k in range(t.size):
        out.append(ctrl.compute(X[:5, k], X[5:, k], Th[:5, k], Th[5:, k], TRAJ.derivatives(t[k]), tau_ext=tau_ext))
    return out


def test_closed_loop_realises_37_and_52_or_60(loop):
    """Along the simulation the link dynamics (37) and the motor dynamics (52) (ESP) / (60)
    (ESP+) hold to the accuracy of the second-order differences of the logs used here
    (measured: 2.1e-5 and 1.3e-4 / 2.0e-4 Nm against spring torques up to 2.45 Nm)."""
    variant, (arm, ctrl, t, X, Th) = loop
    T = _terms_along(ctrl, t, X, Th)
    dt = t[1] - t[0]
    eta = np.array([x.eta for x in T])
    etad = np.array([x.etadot for x in T])
    qtd = np.array([x.qtildedot for x in T])
    A = np.array([x.A for x in T])
    psi_e = np.array([x.extra["psi_e"] for x in T])
    # (40)-(41): etadot is the derivative of eta.
    np.testing.assert_allclose(np.gradient(eta, dt, axis=0)[2:-2], etad[2:-2], atol=5e-5 * np.abs(etad).max() + 1e-9)
    # (37) with qtildeddot from differences of the logged qtildedot.
    qtdd = np.gradient(qtd, dt, axis=0)
    model = ctrl.model
    B = ctrl.B
    scale = np.abs(psi_e).max()
    r37, r_motor = [], []
    etadd = np.gradient(etad, dt, axis=0)
    Adot = np.gradient(A, dt, axis=0)
    for k in range(5, t.size - 5):
        q, qd = X[:5, k], X[5:, k]
        M, _, _ = model.terms(q, qd)
        Cqt = model.coriolis(q, qd, qtd[k])
        r37.append(M @ qtdd[k] + Cqt + CONST.D @ qtd[k] - psi_e[k])
        rhs = -CONST.K_D @ etad[k] - K_P * eta[k]
        if variant == "esp":
            r_motor.append(B * etadd[k] + psi_e[k] - rhs)
        else:
            r_motor.append(A[k] * B * A[k] * etadd[k] + A[k] * B * Adot[k] * etad[k] + psi_e[k] - rhs)
    assert np.max(np.abs(r37)) < 5e-5 * scale
    assert np.max(np.abs(r_motor)) < 2e-4 * scale
    # ... and tracking converges.
    e_end = X[:5, -1] - TRAJ.derivatives(t[-1])[0]
    assert np.max(np.abs(e_end)) < 0.05 * 0.05 + 1e-3


def test_lyapunov_74_75(loop):
    """V = q~'M q~'/2 + eta' B_eta eta'/2 + U_s(eta - q~) + eta'K_P eta/2 decreases with
    dV/dt = -q~' D q~' - eta' K_D eta' (75)."""
    variant, (arm, ctrl, t, X, Th) = loop
    T = _terms_along(ctrl, t, X, Th)
    S = ctrl.springs
    V, Vdot = [], []
    for k, x in enumerate(T):
        M, _, _ = ctrl.model.terms(X[:5, k], X[5:, k])
        Beta = ctrl.B if variant == "esp" else x.A * ctrl.B * x.A
        V.append(0.5 * x.qtildedot @ M @ x.qtildedot + 0.5 * np.sum(Beta * x.etadot**2)
                 + np.sum(S.potential(x.eta - x.qtilde)) + 0.5 * np.sum(K_P * x.eta**2))
        Vdot.append(-x.qtildedot @ CONST.D @ x.qtildedot - x.etadot @ CONST.K_D @ x.etadot)
    V, Vdot = np.array(V), np.array(Vdot)
    assert np.all(np.diff(V) <= 1e-9 * V[0])
    np.testing.assert_allclose(np.gradient(V, t)[3:-3], Vdot[3:-3], atol=2e-3 * np.abs(Vdot).max())


def test_passivity_71_with_external_torque():
    """S(t) - S(0) <= int q~'^T tau_ext dt (71) with a constant external torque on the links
    (known to the controller's model, as the passivity analysis assumes)."""
    tau = np.array([2.0, -3.0, 1.0, 2.0, 0.2])
    arm, ctrl, t, X, Th = _loop("esp+", tau_ext=tau, duration=0.3, x0_offset=0.0)
    T = _terms_along(ctrl, t, X, Th, tau_ext=tau)
    S = ctrl.springs
    stor = []
    for k, x in enumerate(T):
        M, _, _ = ctrl.model.terms(X[:5, k], X[5:, k])
        stor.append(0.5 * x.qtildedot @ M @ x.qtildedot + 0.5 * np.sum(x.A * ctrl.B * x.A * x.etadot**2)
                    + np.sum(S.potential(x.eta - x.qtilde)) + 0.5 * np.sum(K_P * x.eta**2))
    dt = t[1] - t[0]
    p = np.array([x.qtildedot @ tau for x in T])
    d = np.array([x.qtildedot @ CONST.D @ x.qtildedot + x.etadot @ CONST.K_D @ x.etadot for x in T])
    supply = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * dt)])
    dissip = np.concatenate([[0.0], np.cumsum(0.5 * (d[1:] + d[:-1]) * dt)])
    stor = np.array(stor) - stor[0]
    assert np.all(stor <= supply + 1e-6)
    np.testing.assert_allclose(stor, supply - dissip, atol=2e-3 * max(1e-3, np.abs(supply).max()))


def test_linear_springs_esp_equals_esp_plus_equals_fig9():
    params = ArmParams(springs=(LinearSpring(400.0),) * 4 + (LinearSpring(30.0),), B=(0.3,) * 4 + (0.02,))
    arm = ElasticJointArm(params)
    rng = np.random.default_rng(2)
    esp = EspController(arm, "esp", K_P=K_P, damping=CONST, period=0.0)
    espp = EspController(arm, "esp+", K_P=K_P, damping=CONST, period=0.0)
    for _ in range(3):
        q = Q_D + 0.1 * rng.normal(size=5)
        args = (q, rng.normal(size=5), q + 0.05 * rng.normal(size=5), rng.normal(size=5), TRAJ.derivatives(0.3))
        u1, u2 = esp.compute(*args).u, espp.compute(*args).u
        np.testing.assert_allclose(u1, u2, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(u1, esp._linear_law(*args), rtol=1e-8, atol=1e-7)


def test_quasi_rigid_limit_is_pd_plus():
    """Sec. IV-F: with K -> infinity, ESP tends to PD+ on the rigid robot (links + motor
    inertias) with gains K_P and D + K_D; the difference shrinks like 1/K."""
    diffs = []
    B = np.array([0.3, 0.3, 0.3, 0.3, 0.02])
    for K in (1e4, 1e5, 1e6):
        arm = ElasticJointArm(ArmParams(springs=(LinearSpring(K),) * 5, B=B))
        esp = EspController(arm, "esp", K_P=K_P, damping=CONST, period=0.0)
        pdp = PDPlus(arm, K_P=K_P, K_D=CONST.D + CONST.K_D, motor_inertia=B)
        q, qd = Q_D + 0.02, np.full(5, 0.1)
        des = TRAJ.derivatives(0.2)
        # a quasi-static state: spring deflection from the rigid-body torque at this state
        tau = pdp.control(q, qd, des)
        th = q + tau / K
        u_esp = esp.compute(q, qd, th, qd, des).u
        diffs.append(np.max(np.abs(u_esp - tau)))
    assert diffs[1] < 0.2 * diffs[0] and diffs[2] < 0.2 * diffs[1]
    assert diffs[2] < 0.05


def test_eta_solver_falls_back_to_newton_and_refuses_unconverged():
    """When the fixed point of (38) stops early, Newton finishes it: the same eta as the
    fixed point run to convergence; a Newton that cannot converge raises, never returns."""
    arm = ElasticJointArm(hasy_arm_params("soft"))
    q = Q_D + 0.3
    args = (q, np.full(5, 2.0), q + 0.2, np.zeros(5), TRAJ.derivatives(0.0))
    ref = EspController(arm, "esp", K_P=K_P, damping=ModalDamping(), period=0.0, eta_tol=1e-12).compute(*args)
    short = EspController(arm, "esp", K_P=K_P, damping=ModalDamping(), period=0.0, eta_tol=1e-12, eta_max_iter=1)
    terms = short.compute(*args)
    np.testing.assert_allclose(terms.eta, ref.eta, atol=1e-10)
    np.testing.assert_allclose(terms.u, ref.u, atol=1e-7)
    L = np.linalg.cholesky(short.model.terms(q, args[1])[0])
    with pytest.raises(EtaSolverError, match="not solved"):
        short._eta_newton(L, np.linalg.inv(L), np.full(5, 0.5), np.zeros(5), args[1] - TRAJ.derivatives(0.0)[1], 1.0, max_iter=1)


def test_wrong_sizes_at_evaluation():
    arm = ElasticJointArm(hasy_arm_params("medium"))
    c = EspController(arm, "esp", K_P=K_P)
    good = (Q_D, np.zeros(5), Q_D, np.zeros(5), TRAJ.derivatives(0.0))
    with pytest.raises(ValueError, match="theta"):
        c.compute(good[0], good[1], np.zeros(4), good[3], good[4])
    with pytest.raises(ValueError, match="desired"):
        c.compute(*good[:4], np.zeros((3, 5)))


@pytest.mark.parametrize("kw,match", [
    (dict(variant="esp++"), "variant"),
    (dict(K_P=-np.ones(5)), "positive definite"),
    (dict(K_P=np.ones(3)), "entries"),
    (dict(damping=ModalDamping(xi_D=0.5, xi_KD=0.7), period=-1.0), "period"),
    (dict(damping=ConstantDamping(D=np.eye(3), K_D=np.eye(5))), "D"),
    (dict(damping="lots"), "damping"),
])
def test_bad_input(kw, match):
    arm = ElasticJointArm(hasy_arm_params("medium"))
    args = dict(variant="esp", K_P=K_P)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        EspController(arm, **args)
    with pytest.raises(ValueError, match="xi_D"):
        ModalDamping(xi_D=1.5)
    with pytest.raises(ValueError, match="ConstantDamping.D must be positive definite"):
        ConstantDamping(D=-np.eye(5), K_D=np.eye(5))


@pytest.mark.parametrize("variant", ["esp", "esp+"])
def test_uniform_convergence_from_large_errors(variant):
    """From 0.5 rad link errors (and motors at rest elsewhere) with the paper's modal damping,
    the discrete 1 kHz loop converges to the trajectory (no saturation)."""
    arm, ctrl, t, X, Th = _loop(variant, damping=ModalDamping(), period=1e-3, dt=1e-3, duration=3.0,
                                x0_offset=0.5)
    e = np.abs(X[:5] - np.array([TRAJ.derivatives(tt)[0] for tt in t]).T)
    assert e[:, 0].max() == pytest.approx(0.5)
    assert e[:, t > 2.5].max() < 1e-4


@pytest.mark.parametrize("variant", ["esp", "esp+"])
def test_stencil_route_gives_the_autodiff_torques(variant):
    """Along a simulated 1 kHz loop with modal damping started 0.3 rad off the trajectory (fast
    transients), the stencil route's torques equal the autodiff route's to 1e-8 Nm (measured:
    below 1e-9 Nm), both warm-started from the same eta."""
    arm, ctrl, t, X, Th = _loop(variant, damping=ModalDamping(), period=1e-3, dt=1e-3, duration=0.3,
                                x0_offset=0.3)
    ad = EspController(arm, variant, K_P=K_P, damping=ModalDamping(), period=1e-3, derivatives="autodiff")
    guess, du = None, []
    for k in range(0, t.size, 3):
        args = (X[:5, k], X[5:, k], Th[:5, k], Th[5:, k], TRAJ.derivatives(t[k]))
        s, a = ctrl.compute(*args, eta_guess=guess), ad.compute(*args, eta_guess=guess)
        du.append(np.max(np.abs(s.u - a.u)))
        guess = s.eta
    assert max(du) < 1e-8
    assert np.abs(s.u).max() > 1.0


def test_modal_damping_change_is_the_first_order_change():
    """D at kappa + dkappa from the factors at kappa and the first-order change equals D evaluated
    anew to round-off for relative changes up to 1e-8 (the controller's threshold); the error is
    of second order."""
    from systems.elastic.esp import modal_damping_change, modal_damping_diagonal_stiffness, modal_factors
    from systems.elastic.link_model import LinkModel

    arm = ElasticJointArm(hasy_arm_params("medium"))
    M = LinkModel(arm).terms(Q_D, np.zeros(5))[0]
    L = np.linalg.cholesky(M)
    Li = np.linalg.inv(L)
    kappa = np.array([300.0, 500.0, 120.0, 800.0, 9.0])
    W, r, V = modal_factors(L, 2 * 0.5 * Li, kappa)
    D0 = (W * r) @ W.T
    np.testing.assert_allclose(D0, modal_damping_diagonal_stiffness(L, Li, kappa, 0.5), rtol=1e-14)
    rng = np.random.default_rng(1)
    for eps, tol in ((1e-8, 1e-14), (1e-5, 1e-9)):
        dk = kappa * eps * rng.uniform(-1.0, 1.0, 5)
        D1 = D0 + modal_damping_change(W, r, V, 2 * 0.5 * Li, dk)
        ref = modal_damping_diagonal_stiffness(L, Li, kappa + dk, 0.5)
        assert np.abs(D1 - ref).max() <= tol * np.abs(ref).max()
        assert np.abs(D0 - ref).max() > 10 * np.abs(D1 - ref).max()


def test_eta_solver_from_far_and_near_starts_and_zero_link_damping():
    """The fixed point (38) reaches the same eta from the cold start, from a start 0.2 rad off
    (safeguarded psi^-1 steps) and from its own solution (one iteration); xi_D = 0 gives D = 0."""
    arm = ElasticJointArm(hasy_arm_params("medium"))
    ctrl = EspController(arm, "esp+", K_P=K_P, damping=ModalDamping(), period=0.0, derivatives="stencil")
    q = Q_D + 0.05
    args = (q, np.full(5, 0.5), q + 0.03, np.full(5, -0.2), TRAJ.derivatives(0.1))
    cold = ctrl.compute(*args)
    far = ctrl.compute(*args, eta_guess=cold.eta + 0.2)
    near = ctrl.compute(*args, eta_guess=cold.eta)
    assert near.iterations == 1 and far.iterations > 2
    for x in (far, near):
        np.testing.assert_allclose(x.eta, cold.eta, atol=1e-12)
        np.testing.assert_allclose(x.u, cold.u, atol=1e-8)
    zero = EspController(arm, "esp", K_P=K_P, damping=ModalDamping(xi_D=0.0), period=0.0).compute(*args)
    assert zero.iterations == 1 and not zero.D.any()


# ---- the modal damping design (84)-(87) against independent routes (issue 17, item 7) ---------
def _sqrtm_denman_beavers(X, tol=1e-15, max_iter=100):
    """Principal square root of a matrix with positive real eigenvalues by the Denman-Beavers
    iteration Y <- (Y + Z^-1) / 2, Z <- (Z + Y^-1) / 2 (Y -> X^(1/2), Z -> X^(-1/2)); no eigen
    decomposition, no symmetry assumed."""
    Y, Z = np.array(X, float), np.eye(len(X))
    for _ in range(max_iter):
        Y, Z, Y_old = 0.5 * (Y + np.linalg.inv(Z)), 0.5 * (Z + np.linalg.inv(Y)), Y
        if np.abs(Y - Y_old).max() <= tol * np.abs(Y).max():
            return Y
    raise AssertionError("Denman-Beavers did not converge")


def _modal_damping_reference(M, K, xi):
    """D = 2 xi M (M^-1 K)^(1/2), equal to 2 xi M^(1/2) (M^-1/2 K M^-1/2)^(1/2) M^(1/2) and to
    (85): with Q^T Q = M and K = Q^T Lambda Q, M^-1 K = Q^-1 Lambda Q."""
    return 2.0 * xi * M @ _sqrtm_denman_beavers(np.linalg.solve(M, K))


def _random_spd(rng, n, spread):
    U, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return (U * np.exp(rng.uniform(-spread, spread, n))) @ U.T


def _modal_damping_ratios(M, K, D):
    """(omega, zeta) of every mode of M x'' + D x' + K x = 0 from the eigenvalues of its
    first-order form (complex pairs omega (-zeta +- i sqrt(1 - zeta^2)) when underdamped)."""
    n = len(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    lam = np.linalg.eigvals(A)
    lam = lam[lam.imag > 0]
    order = np.argsort(np.abs(lam))
    return np.abs(lam[order]), -lam[order].real / np.abs(lam[order])


def test_modal_damping_closed_forms_for_diagonal_and_commuting_pairs():
    """Diagonal M, K: D_ii = 2 xi sqrt(m_i k_i). Commuting M = U diag(m) U^T, K = U diag(k) U^T:
    D = U diag(2 xi sqrt(m k)) U^T. Both from modal_damping_matrix and from the diagonal-stiffness
    form the controller uses (modal_damping_diagonal_stiffness with the Cholesky factor)."""
    from systems.elastic.esp import modal_damping_diagonal_stiffness, modal_damping_matrix

    rng = np.random.default_rng(3)
    m, k = rng.uniform(0.01, 3.0, 5), rng.uniform(5.0, 2000.0, 5)
    for xi in (0.0, 0.5, 0.7, 1.0):
        ref = np.diag(2 * xi * np.sqrt(m * k))
        np.testing.assert_allclose(modal_damping_matrix(np.diag(m), np.diag(k), xi), ref, rtol=1e-13, atol=0)
        L = np.diag(np.sqrt(m))
        np.testing.assert_allclose(modal_damping_diagonal_stiffness(L, np.linalg.inv(L), k, xi), ref,
                                   rtol=1e-13, atol=0)
        U, _ = np.linalg.qr(rng.normal(size=(5, 5)))
        ref_c = (U * (2 * xi * np.sqrt(m * k))) @ U.T
        got = modal_damping_matrix((U * m) @ U.T, (U * k) @ U.T, xi)
        np.testing.assert_allclose(got, ref_c, rtol=0, atol=1e-12 * np.abs(ref_c).max() + 1e-300)


def test_modal_damping_against_a_matrix_square_root_and_its_damping_ratios():
    """Random SPD pairs (eigenvalues over three to four decades): D equals 2 xi M (M^-1 K)^(1/2)
    with the square root by Denman-Beavers (no eigh); D is symmetric positive definite; and the
    damped system M x'' + D x' + K x = 0 has damping ratio xi in every mode at the undamped
    frequencies (generalised eigenvalues of (K, M), here from eigvals of M^-1 K)."""
    from systems.elastic.esp import modal_damping_diagonal_stiffness, modal_damping_matrix

    rng = np.random.default_rng(11)
    for trial in range(12):
        n = (2, 3, 5, 7)[trial % 4]
        M, K = _random_spd(rng, n, 2.0), _random_spd(rng, n, 3.5)
        xi = rng.uniform(0.05, 0.95)
        D = modal_damping_matrix(M, K, xi)
        ref = _modal_damping_reference(M, K, xi)
        np.testing.assert_allclose(D, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
        np.testing.assert_allclose(D, D.T, rtol=0, atol=1e-12 * np.abs(D).max())
        assert np.linalg.eigvalsh(D).min() > 0
        omega, zeta = _modal_damping_ratios(M, K, D)
        np.testing.assert_allclose(omega, np.sqrt(np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)), rtol=1e-9)
        np.testing.assert_allclose(zeta, xi, atol=1e-9)
        # the controller's form: diagonal stiffness kappa and the Cholesky factor of M
        kappa = np.exp(rng.uniform(1.0, 7.0, n))
        L = np.linalg.cholesky(M)
        Dk = modal_damping_diagonal_stiffness(L, np.linalg.inv(L), kappa, xi)
        ref_k = _modal_damping_reference(M, np.diag(kappa), xi)
        np.testing.assert_allclose(Dk, ref_k, rtol=0, atol=1e-10 * np.abs(ref_k).max())
        np.testing.assert_allclose(_modal_damping_ratios(M, np.diag(kappa), Dk)[1], xi, atol=1e-9)


@pytest.mark.parametrize("variant", ["esp", "esp+"])
@pytest.mark.parametrize("full_K_P", [False, True])
def test_controller_damping_is_the_modal_design_at_its_eta(variant, full_K_P):
    """The D and K_D one controller evaluation uses are (85) with the link inertia M(q) (from the
    plant, CalcMassMatrix) and kappa(eta - qt) at the eta it solved, and (86)-(87) with the motor
    inertia B (ESP) or B_eta = A^T B A (ESP+) and kappa(eta - qt) + K_P: against the Denman-Beavers
    route (a diagonal K_P has the closed form diag(2 xi sqrt(b (kappa + k_P))), a full one not)."""
    from systems.elastic.springs import SpringSet

    arm = ElasticJointArm(hasy_arm_params("medium"))
    K = np.diag(K_P)
    if full_K_P:
        K = K + 0.3 * np.sqrt(np.outer(K_P, K_P)) * (np.ones((5, 5)) - np.eye(5)) / 4
    damping = ModalDamping(xi_D=0.45, xi_KD=0.8)
    ctrl = EspController(arm, variant, K_P=K, damping=damping, period=0.0, derivatives="stencil")
    q = Q_D + np.array([0.1, -0.05, 0.2, 0.03, -0.1])
    terms = ctrl.compute(q, np.array([0.4, -0.3, 0.2, 0.5, -0.6]), q + 0.02, np.array([0.1, 0.2, -0.3, 0.0, 0.4]),
                         TRAJ.derivatives(0.2))
    plant = arm.plant
    pc = plant.CreateDefaultContext()
    plant.SetPositions(pc, q)
    M = plant.CalcMassMatrix(pc)
    kappa_e = SpringSet(arm.params.springs).stiffness(terms.eta - terms.qtilde)
    ref_D = _modal_damping_reference(M, np.diag(kappa_e), damping.xi_D)
    np.testing.assert_allclose(terms.D, ref_D, rtol=0, atol=1e-9 * np.abs(ref_D).max())
    B = arm.params.vector("B")
    B_m = np.diag(B) if variant == "esp" else np.diag(terms.A * B * terms.A)
    ref_KD = _modal_damping_reference(B_m, np.diag(kappa_e) + K, damping.xi_KD)
    np.testing.assert_allclose(terms.K_D, ref_KD, rtol=0, atol=1e-9 * np.abs(ref_KD).max())
    assert not full_K_P or np.abs(terms.K_D - np.diag(np.diag(terms.K_D))).max() > 1e-3 * np.abs(terms.K_D).max()
    # damping ratio xi_D in every mode of the link-side model (84)
    np.testing.assert_allclose(_modal_damping_ratios(M, np.diag(kappa_e), terms.D)[1], damping.xi_D, atol=1e-8)
