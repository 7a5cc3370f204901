"""LinkModel: forward dynamics, exact first and model-based second time derivatives."""
import numpy as np
import pytest

from systems.elastic.arm import ElasticJointArm, hasy_arm_params
from systems.elastic.link_model import LinkModel


@pytest.fixture(scope="module")
def model():
    return LinkModel(ElasticJointArm(hasy_arm_params("medium")))


def _traj(t):
    """A smooth analytic joint trajectory with its first four derivatives."""
    w = np.array([1.3, 2.1, 0.7, 3.0, 1.7])
    a = np.array([0.4, 0.3, 0.5, 0.6, 0.8])
    base = np.array([0.1, 0.8, -0.2, 0.9, 0.3])
    return np.stack([base + a * np.sin(w * t), a * w * np.cos(w * t), -a * w**2 * np.sin(w * t),
                     -a * w**3 * np.cos(w * t), a * w**4 * np.sin(w * t)])


def test_F_is_g_plus_M_a_plus_C_w(model):
    rng = np.random.default_rng(0)
    q, v, a, w = (rng.normal(size=5) for _ in range(4))
    M, Cv, g = model.terms(q, v)
    np.testing.assert_allclose(model.F(q, v, np.zeros(5), v), Cv + g, atol=1e-12)      # C(q,v) v
    np.testing.assert_allclose(model.F(q, v, a, np.zeros(5)), M @ a + g, atol=1e-12)
    # bilinear and symmetric in (v, w)
    np.testing.assert_allclose(model.F(q, v, 0 * a, w) - g, model.F(q, w, 0 * a, v) - g, atol=1e-12)


def test_time_derivatives_along_an_analytic_trajectory(model):
    """q(t), qdot(t), a(t) = qddot_d(t), w(t) = qdot_d(t) from analytic functions: dF/dt matches a
    fifth-order difference of F(t) to 1e-7 and d^2F/dt^2 to 1e-5 (relative)."""
    t0 = 0.37
    X = _traj(t0)
    D = _traj(t0 + 0.1)  # a different 'desired' trajectory, shifted in time

    def F_at(t):
        x = _traj(t)
        d = _traj(t + 0.1)
        return model.F(x[0], x[1], d[2], d[1])

    h = 1e-3
    Fs = [F_at(t0 + k * h) for k in (-2, -1, 0, 1, 2)]
    d1 = (Fs[0] - 8 * Fs[1] + 8 * Fs[3] - Fs[4]) / (12 * h)
    d2 = (-Fs[0] + 16 * Fs[1] - 30 * Fs[2] + 16 * Fs[3] - Fs[4]) / (12 * h * h)
    F0, F1, F2 = model.F_derivatives(X[0], X[1], X[2], X[3], D)
    np.testing.assert_allclose(F0, Fs[2], atol=1e-12)
    np.testing.assert_allclose(F1, d1, atol=1e-7 * np.abs(d1).max())
    np.testing.assert_allclose(F2, d2, atol=1e-5 * np.abs(d2).max())


def test_qdddot_is_the_derivative_of_forward_dynamics(model):
    t0, h = 0.2, 1e-4
    tau = lambda t: np.array([5.0, 20.0, -3.0, 8.0, 1.0]) * np.cos(2 * t)  # noqa: E731
    taud = lambda t: -2 * np.array([5.0, 20.0, -3.0, 8.0, 1.0]) * np.sin(2 * t)  # noqa: E731
    X = _traj(t0)
    qdd = model.qddot(X[0], X[1], tau(t0))
    # Along a trajectory whose acceleration is the forward dynamics at every instant:
    # d/dt FD(q, v, tau) = dFD/dq v + dFD/dv qddot + dFD/dtau taudot, checked by differences
    # in each argument (independent of AutoDiff).
    def fd(q, v, ta):
        return model.qddot(q, v, ta)

    num = (fd(X[0] + h * X[1], X[1] + h * qdd, tau(t0) + h * taud(t0))
           - fd(X[0] - h * X[1], X[1] - h * qdd, tau(t0) - h * taud(t0))) / (2 * h)
    np.testing.assert_allclose(model.qdddot(X[0], X[1], qdd, taud(t0)), num, atol=1e-5 * np.abs(num).max())


def test_stencil_and_autodiff_routes_agree():
    arm = ElasticJointArm(hasy_arm_params("medium"))
    ad, st = LinkModel(arm), LinkModel(arm, derivatives="stencil")
    X, D = _traj(0.61), _traj(0.2)
    tau_dot = np.array([3.0, -2.0, 1.0, 0.5, 0.1])
    qdd = ad.qddot(X[0], X[1], np.array([1.0, 15.0, -2.0, 6.0, 0.3]))
    a, s = ad.qdddot(X[0], X[1], qdd, tau_dot), st.qdddot(X[0], X[1], qdd, tau_dot)
    np.testing.assert_allclose(s, a, atol=1e-7 * np.abs(a).max())
    ra, rs = ad.F_derivatives(X[0], X[1], qdd, a, D), st.F_derivatives(X[0], X[1], qdd, a, D)
    for x, y, tol in zip(ra, rs, (1e-12, 1e-9, 5e-6)):
        np.testing.assert_allclose(y, x, atol=tol * np.abs(x).max())
    with pytest.raises(ValueError, match="derivatives"):
        LinkModel(arm, derivatives="guess")


@pytest.mark.parametrize("derivatives", ["stencil", "autodiff"])
@pytest.mark.parametrize("resting", [False, True])
def test_trajectory_terms_equal_the_separate_methods(derivatives, resting):
    """The per-tick bundle (shared offsets, the centre from the tick's own plant state, gravity
    from the force elements, no inverse dynamics for a resting desired trajectory) gives what
    qddot, qdddot and F_derivatives give one by one."""
    model = LinkModel(ElasticJointArm(hasy_arm_params("medium")), derivatives=derivatives)
    X = _traj(0.61)
    D = _traj(0.2)
    if resting:
        D[1:] = 0.0
    tau, tau_dot = np.array([1.0, 15.0, -2.0, 6.0, 0.3]), np.array([3.0, -2.0, 1.0, 0.5, 0.1])
    mt = model.trajectory_terms(X[0], X[1], tau, tau_dot, D)
    qdd = model.qddot(X[0], X[1], tau)
    qddd = model.qdddot(X[0], X[1], qdd, tau_dot)
    F0, F1, F2 = model.F_derivatives(X[0], X[1], qdd, qddd, D)
    np.testing.assert_allclose(mt.M, model.terms(X[0], X[1])[0], rtol=1e-14)
    np.testing.assert_allclose(mt.L @ mt.L.T, mt.M, rtol=0, atol=1e-14 * np.abs(mt.M).max())
    np.testing.assert_allclose(mt.L_inv @ mt.L, np.eye(5), atol=1e-13)
    for got, ref in ((mt.qddot, qdd), (mt.qdddot, qddd), (mt.F, F0), (mt.F_dot, F1), (mt.F_ddot, F2)):
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
    if resting and derivatives == "stencil":   # F = g(q) exactly
        np.testing.assert_array_equal(mt.F, model.terms(X[0], X[1])[2])
