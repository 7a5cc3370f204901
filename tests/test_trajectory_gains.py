"""C^4 trajectories (Assumption 3) and the gain analysis (18)-(28)."""
import numpy as np
import pytest

from systems.elastic.gains import (
    B_DEFAULT,
    K_P_DEFAULT,
    K_REF,
    M_REF,
    esp_gains,
    fl_gains,
    fl_reference_gains,
    joint_closed_loop_matrix,
)
from systems.elastic.trajectory import (
    ConstantTrajectory,
    DesiredTrajectorySource,
    PointToPointTrajectory,
    SinusoidTrajectory,
    SumTrajectory,
    check_trajectory,
)

TRAJS = [SinusoidTrajectory([0.1, -0.2], [0.3, 0.1], [2.0, 5.0], [0.0, 1.0]),
         PointToPointTrajectory([0.0, 0.5], [1.0, -0.5], t_start=0.2, duration=0.7),
         SumTrajectory(PointToPointTrajectory([0.0], [1.0], 0.1, 0.5), SinusoidTrajectory([0.0], 0.05, 7.0))]


@pytest.mark.parametrize("traj", TRAJS, ids=["sine", "p2p", "sum"])
def test_derivatives_are_consistent(traj):
    h = 1e-6
    for t in np.linspace(0.013, 1.19, 25):  # avoids the move edges, where q^(5) jumps
        d = traj.derivatives(t)
        fd = (traj.derivatives(t + h) - traj.derivatives(t - h)) / (2 * h)
        scale = np.max(np.abs(d), axis=1, keepdims=True)[1:] + 1.0
        assert np.all(np.abs(fd[:-1] - d[1:]) <= 2e-5 * scale)


def test_point_to_point_is_c4_and_rest_to_rest():
    tr = PointToPointTrajectory([0.0, 1.0], [2.0, -1.0], t_start=0.5, duration=1.0)
    for t_edge in (0.5, 1.5):
        left, right = tr.derivatives(t_edge - 1e-12), tr.derivatives(t_edge + 1e-12)
        np.testing.assert_allclose(left, right, atol=1e-5)
    np.testing.assert_allclose(tr.derivatives(0.0)[0], [0.0, 1.0])
    np.testing.assert_allclose(tr.derivatives(2.0)[0], [2.0, -1.0])
    assert tr.derivatives(1.0)[1] == pytest.approx(315 / 128 * np.array([2.0, -2.0]))


def test_source_and_checks():
    src = DesiredTrajectorySource(TRAJS[0])
    ctx = src.CreateDefaultContext()
    ctx.SetTime(0.3)
    np.testing.assert_allclose(src.get_output_port().Eval(ctx), TRAJS[0].derivatives(0.3).ravel())

    class OnlyTwo:
        n = 1

        def derivatives(self, t):
            return np.zeros((3, 1))

    with pytest.raises(ValueError, match="shape"):
        check_trajectory(OnlyTwo())
    with pytest.raises(ValueError, match="joints"):
        check_trajectory(ConstantTrajectory([0.0, 0.0]), n=3)
    with pytest.raises(ValueError, match="duration"):
        PointToPointTrajectory([0.0], [1.0], 0.0, 0.0)


def test_esp_gains_equal_the_substituted_control_law():
    """(20)-(23) against substituting (18) into (15) and (12) for random states."""
    rng = np.random.default_rng(0)
    B, KP, xi = B_DEFAULT, K_P_DEFAULT, 0.7
    for M, K in ((0.01, 40.0), (0.1, 200.0), (1.1, 900.0)):
        D, KD = 2 * xi * np.sqrt(M * K), 2 * xi * np.sqrt(B * K)
        k = esp_gains(M, K, B, KP)
        for _ in range(5):
            q, qd, qdd, q3 = rng.normal(size=4)
            eta = (M * qdd + D * qd) / K + q
            etad = (M * q3 + D * qdd) / K + qd
            u = -KD * etad - KP * eta - B * D / K * q3 - D * qd
            assert -k @ [q, qd, qdd, q3] == pytest.approx(u, rel=1e-12, abs=1e-12)


def test_fl_gains_match_at_reference_and_give_invariant_closed_loop():
    k = fl_reference_gains()
    np.testing.assert_allclose(fl_gains(M_REF, K_REF, k), esp_gains(M_REF, K_REF), rtol=1e-12)
    target = np.sort_complex(np.roots([1.0, k[3], k[2], k[1], k[0]]))
    for M, K in ((0.01, 40.0), (0.1, 200.0), (1.1, 900.0), (0.5, 60.0)):
        A = joint_closed_loop_matrix(M, K, B_DEFAULT, fl_gains(M, K, k))
        np.testing.assert_allclose(np.sort_complex(np.linalg.eigvals(A)), target, rtol=1e-6, atol=1e-6)


def test_esp_closed_loop_lyapunov_footnote_5():
    """V = (M qdot^2 + B etadot^2 + K (eta - q)^2 + K_P eta^2)/2 with dV/dt = -D qdot^2 - K_D etadot^2
    along (16)-(17), for an inertia/stiffness pair far from the reference."""
    M, K, B, KP, xi = 1.1, 40.0, B_DEFAULT, K_P_DEFAULT, 0.7
    D, KD = 2 * xi * np.sqrt(M * K), 2 * xi * np.sqrt(B * K)
    A = joint_closed_loop_matrix(M, K, B, esp_gains(M, K, B, KP))
    assert np.all(np.linalg.eigvals(A).real < 0)
    z0 = np.array([0.3, -1.0, 0.1, 2.0])
    lam, V_ = np.linalg.eig(A)
    c = np.linalg.solve(V_, z0)
    t = np.linspace(0, 2.0, 4001)
    Z = np.real(V_ @ (c[:, None] * np.exp(lam[:, None] * t[None])))
    q, qd, th, thd = Z
    qdd = K * (th - q) / M
    eta = th + D * qd / K
    etad = thd + D * qdd / K
    Vf = 0.5 * (M * qd**2 + B * etad**2 + K * (eta - q) ** 2 + KP * eta**2)
    Vdot = -D * qd**2 - KD * etad**2
    assert np.all(np.diff(Vf) <= 1e-12)
    np.testing.assert_allclose(np.gradient(Vf, t)[5:-5], Vdot[5:-5], rtol=2e-3, atol=1e-3 * np.max(np.abs(Vdot)))


def test_fl_gains_vary_much_more_than_esp_gains():
    """Fig. 5: over M in [0.01, 1.1] and K in [40, 900] every FL gain spans a wider range than
    the ESP gain (measured: k1 constant vs 22 ... 5.5e4, k2 22 ... 246 vs 1.1 ... 2.7e3,
    k3 0.12 ... 28.6 vs -0.28 ... 66.8, k4 0.0017 ... 0.20 vs 0.0003 ... 0.82); the paper's
    remark that q and qdot gains reach 5e4 and 3e3 for FL holds."""
    MM, KK = np.meshgrid(np.geomspace(0.01, 1.1, 30), np.geomspace(40, 900, 30))
    kd = esp_gains(MM, KK)
    kf = fl_gains(MM, KK, fl_reference_gains())
    spans = [(np.ptp(kd[..., i]), np.ptp(kf[..., i])) for i in range(4)]
    assert spans[0][0] == 0.0 and spans[0][1] > 5e4
    assert spans[1][1] > 10 * spans[1][0] and kf[..., 1].max() > 2.5e3
    assert spans[2][1] > 2 * spans[2][0] and spans[3][1] > 2 * spans[3][0]
