"""Single elastic joint (Sec. III): ESP regulation equals the spring-damper closed loop
(16)-(17), footnote-5 Lyapunov function, feedback linearisation gives q'''' = -k x, tracking."""
import numpy as np
import pytest

from diagrams.esp.single_joint import M_JOINT, simulate_single_joint
from systems.elastic.gains import B_DEFAULT, K_P_DEFAULT, fl_reference_gains
from systems.elastic.trajectory import SinusoidTrajectory


def _lin_solution(A, z0, t):
    lam, V = np.linalg.eig(A)
    c = np.linalg.solve(V, z0)
    return np.real(V @ (c[:, None] * np.exp(lam[:, None] * t[None])))


def test_esp_regulation_is_the_closed_loop_16_17():
    K, B, KP = 200.0, B_DEFAULT, K_P_DEFAULT
    r = simulate_single_joint(controller="esp", K=K, duration=1.0, period=0.0)  # continuous: exact
    D, KD = r.gains["D"], r.gains["K_D"]
    # z = [q, qdot, eta, etadot]:  M qdd = K(eta - q) - D qd ;  B etadd = -K(eta - q) - K_D etad - K_P eta
    A = np.array([[0, 1, 0, 0], [-K / M_JOINT, -D / M_JOINT, K / M_JOINT, 0], [0, 0, 0, 1],
                  [K / B, 0, -(K + KP) / B, -KD / B]])
    q0, qd0, th0, thd0 = 0.2, 0.0, 0.2, 0.0
    eta0 = th0 + D * qd0 / K
    etad0 = thd0 + D * (K * (th0 - q0) / M_JOINT) / K
    Z = _lin_solution(A, np.array([q0, qd0, eta0, etad0]), r.t)
    np.testing.assert_allclose(r.q, Z[0], atol=1e-7)
    assert np.all(np.diff(r.V) <= 1e-9 * r.V[0]) and r.V[-1] < 1e-3 * r.V[0]


def test_feedback_linearisation_gives_the_chosen_linear_dynamics():
    """q'''' = -k x for the joint (M = M_ref here, so k^f = k^d: same closed loop as ESP)."""
    K = 200.0
    r = simulate_single_joint(controller="fl", K=K, duration=1.0, period=1e-4)
    k = fl_reference_gains()
    A = np.zeros((4, 4))
    A[0, 1] = A[1, 2] = A[2, 3] = 1.0
    A[3] = -k
    x0 = np.array([0.2, 0.0, 0.0, 0.0])  # theta = q at rest: qddot = q''' = 0
    Z = _lin_solution(A, x0, r.t)
    # The 0.1 ms zero-order hold against a 63 rad/s motor mode costs about 0.1 % here.
    np.testing.assert_allclose(r.q, Z[0], atol=2e-3 * 0.2)
    esp = simulate_single_joint(controller="esp", K=K, duration=1.0, period=1e-4)
    np.testing.assert_allclose(r.q, esp.q, atol=2e-3 * 0.2)   # identical gains at the reference


def test_single_joint_tracking_converges():
    traj = SinusoidTrajectory([0.0], 0.3, 6.0)
    r = simulate_single_joint(controller="esp", trajectory=traj, x0=(0.2, 0.0, 0.2, 0.0), duration=2.0)
    e = np.abs(r.q - r.q_desired)
    assert e[0] == pytest.approx(0.2) and e[r.t > 1.5].max() < 1e-4


def test_bad_controller():
    with pytest.raises(ValueError, match="controller"):
        simulate_single_joint(controller="lqr")
