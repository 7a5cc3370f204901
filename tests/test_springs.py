"""Spring characteristics (3)-(5): psi, kappa, U_s consistent; inverse; Assumption 1."""
import numpy as np
import pytest

from systems.elastic.springs import (
    BAVS_TORQUE_LIMIT,
    FSJ_TORQUE_LIMIT,
    LinearSpring,
    ProgressiveSpring,
    SpringInverseError,
    bavs_joint,
    floating_spring_joint,
)

SPRINGS = [LinearSpring(200.0), ProgressiveSpring(50.0, 3.0, 0.1), floating_spring_joint(0.0),
           floating_spring_joint(5.0), floating_spring_joint(10.0), bavs_joint(0.0), bavs_joint(10.0)]


@pytest.mark.parametrize("spring", SPRINGS, ids=lambda s: repr(s)[:40])
def test_derivative_chain_is_consistent(spring):
    """U_s' = psi, psi' = kappa, and the higher derivatives, by central differences."""
    phi = np.linspace(-0.5, 0.5, 41)
    h = 1e-5
    d = spring.derivatives(phi, 4)
    dp = spring.derivatives(phi + h, 4)
    dm = spring.derivatives(phi - h, 4)
    np.testing.assert_allclose((spring.potential(phi + h) - spring.potential(phi - h)) / (2 * h), d[0],
                               rtol=1e-6, atol=1e-6)
    for k in range(4):
        scale = np.max(np.abs(d[k + 1])) + 1.0
        np.testing.assert_allclose((dp[k] - dm[k]) / (2 * h), d[k + 1], atol=1e-5 * scale)
    assert spring.potential(0.0) == 0.0 and np.all(spring.potential(phi[phi != 0]) > 0)
    assert np.all(d[1] >= spring.min_stiffness - 1e-9)      # (4) strong convexity
    np.testing.assert_allclose(spring.torque(-phi), -spring.torque(phi))  # odd characteristic


@pytest.mark.parametrize("spring", SPRINGS, ids=lambda s: repr(s)[:40])
def test_inverse_is_exact(spring):
    tau = np.linspace(-80.0, 80.0, 33)
    phi = spring.inverse(tau)
    assert np.all(np.abs(spring.torque(phi) - tau) <= 1e-9 * (1 + np.abs(tau)))
    assert spring.inverse(0.0) == 0.0


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
def test_inverse_refuses_unconverged():
    s = ProgressiveSpring(1.0, 1.0, 0.01)  # extremely stiffening
    with pytest.raises(SpringInverseError, match="did not converge"):
        s.inverse(1e6, max_iter=3)


def test_paper_ranges():
    """FSJ: kappa from 40 Nm/rad (sigma = 0, unloaded) to < 900 Nm/rad at the 65 Nm limit;
    stiffness grows with sigma and with load; BAVS reaches its 4 Nm limit in < 0.4 rad."""
    k0 = [floating_spring_joint(s).stiffness(0.0) for s in (0, 2.5, 5, 7.5, 10)]
    assert k0[0] == pytest.approx(40.0) and np.all(np.diff(k0) > 0)
    for s in (0.0, 10.0):
        f = floating_spring_joint(s)
        phi = f.inverse(FSJ_TORQUE_LIMIT)
        assert 40.0 < f.stiffness(phi) <= 900.0 and f.stiffness(phi) > f.stiffness(0.0)
    for s in (0.0, 10.0):
        b = bavs_joint(s)
        assert 0.1 < b.inverse(BAVS_TORQUE_LIMIT) < 0.4


@pytest.mark.parametrize("make,match", [
    (lambda: LinearSpring(0.0), "K"),
    (lambda: LinearSpring(-1.0), "K"),
    (lambda: ProgressiveSpring(0.0, 0.0, 0.1), "strongly convex"),
    (lambda: ProgressiveSpring(-1.0, 1.0, 0.1), "k0"),
    (lambda: ProgressiveSpring(1.0, 1.0, 0.0), "phi_c"),
    (lambda: floating_spring_joint(11.0), "sigma"),
    (lambda: bavs_joint(-1.0), "sigma"),
])
def test_bad_springs(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_spring_set_matches_the_individual_springs():
    from systems.elastic.springs import SpringSet

    springs = [floating_spring_joint(0.0), floating_spring_joint(10.0), LinearSpring(250.0), bavs_joint(5.0)]
    S = SpringSet(springs)
    rng = np.random.default_rng(1)
    phi = rng.uniform(-0.3, 0.3, size=4)
    d = S.derivatives(phi, 4)
    for k in range(5):
        np.testing.assert_allclose(d[k], [s.derivatives(p, 4)[k] for s, p in zip(springs, phi)], rtol=1e-12)
    np.testing.assert_allclose(S.potential(phi), [s.potential(p) for s, p in zip(springs, phi)], rtol=1e-12)
    for tau in (np.array([30.0, -64.0, 10.0, -3.9]), np.zeros(4), np.array([1e-12, 1e3, -1e3, 50.0])):
        x = S.inverse(tau)
        assert np.all(np.abs(S.torque(x) - tau) <= 1e-9 * (1 + np.abs(tau)))
    assert not S.is_linear and SpringSet([LinearSpring(1.0)] * 2).is_linear
    with pytest.raises(ValueError, match="finite"):
        S.inverse(np.array([np.nan, 0, 0, 0]))


def test_spring_set_fast_forms_and_warm_started_inverse():
    """torque_stiffness equals the rows of derivatives(phi, 2); psi^-1 from any guess (wrong sign,
    far beyond the root, zero, the root itself) returns the cold-start root."""
    from systems.elastic.springs import SpringSet

    springs = [floating_spring_joint(5.0), LinearSpring(250.0), bavs_joint(5.0)]
    S = SpringSet(springs)
    phi = np.array([0.2, -0.1, -0.3])
    for row, fast in zip(S.derivatives(phi, 2), S.torque_stiffness(phi)):
        np.testing.assert_allclose(fast, row, rtol=1e-15)
    np.testing.assert_allclose(S.stiffness(phi), S.derivatives(phi, 1)[1], rtol=1e-15)
    tau = np.array([40.0, -12.0, 3.5])
    cold = S.inverse(tau)
    for guess in (-cold, 10 * cold, np.zeros(3), cold, np.array([5.0, 5.0, -5.0])):
        np.testing.assert_allclose(S.inverse(tau, guess=guess), cold, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(S.inverse(np.zeros(3), guess=cold), np.zeros(3))


def test_inverse_and_stiffness_is_inverse_with_kappa_and_step():
    from systems.elastic.springs import SpringSet

    S = SpringSet([floating_spring_joint(5.0), LinearSpring(250.0), bavs_joint(5.0)])
    tau = np.array([40.0, -12.0, 3.5])
    guess = S.inverse(tau) + np.array([1e-3, -2e-3, 5e-4])
    phi, kappa, step = S.inverse_and_stiffness(tau, guess)
    np.testing.assert_array_equal(phi, S.inverse(tau, guess=guess))
    np.testing.assert_allclose(kappa, S.stiffness(phi), rtol=1e-14)
    assert step == np.abs(phi - guess).max()
    # the bound on |kappa'| / kappa that ESP's fixed point relies on
    x = np.linspace(-0.6, 0.6, 121)[:, None] * np.ones(3)
    _, k, dk = S.torque_stiffness(x)
    assert np.abs(dk / k).max() <= S.max_relative_stiffness_slope
