"""HandTrajectory, eqs. (21)-(23): closed form, continuity at pT, ramp-in."""
import numpy as np
import pytest

from systems.dribbling.hand import HandParams, HandReference, HandTrajectory, hand_state, periodic_hand_state


def test_paper_form_23():
    """p = 4/5, t0 = 0 gives (23): A sin(5 pi t /(4T)) + z0 and -A/4 sin(5 pi t / T) + z0."""
    hp = HandParams(A=0.17, z0=0.6, T=0.52)
    t1 = np.linspace(0, 0.8 * hp.T, 50)
    t2 = np.linspace(0.8 * hp.T + 1e-6, hp.T - 1e-6, 50)
    z1, _, _ = periodic_hand_state(hp, t1)
    z2, _, _ = periodic_hand_state(hp, t2)
    np.testing.assert_allclose(z1, hp.A * np.sin(5 * np.pi * t1 / (4 * hp.T)) + hp.z0, atol=1e-12)
    np.testing.assert_allclose(z2, -0.25 * hp.A * np.sin(5 * np.pi * t2 / hp.T) + hp.z0, atol=1e-12)
    assert hp.q == pytest.approx(0.25)


@pytest.mark.parametrize("p", [0.5, 0.6, 0.8, 0.95])
def test_continuity_at_pT_and_T(p):
    hp = HandParams(A=0.2, z0=0.5, T=0.4, p=p, t0=0.03)
    eps = 1e-9
    for tj in (hp.t0 + p * hp.T, hp.t0 + hp.T):
        left = np.array(periodic_hand_state(hp, tj - eps))
        right = np.array(periodic_hand_state(hp, tj + eps))
        # position and velocity continuous (C^1), acceleration also vanishes on both sides.
        np.testing.assert_allclose(left[:2], right[:2], atol=1e-6)
        acc_scale = hp.A * hp.omega2**2
        assert abs(left[2]) < 1e-6 * acc_scale and abs(right[2]) < 1e-6 * acc_scale


def test_derivatives_are_consistent():
    """zdot and zddot equal central differences of z and zdot."""
    hp = HandParams(A=0.17, z0=0.6, T=0.52, p=0.7, t0=0.1, ramp_duration=0.5, z_start=0.4)
    t = np.linspace(0.0, 2.0, 4001)[1:-1]
    h = 1e-6
    z_p, zd_p, _ = hand_state(hp, t + h)
    z_m, zd_m, _ = hand_state(hp, t - h)
    _, zd, zdd = hand_state(hp, t)
    np.testing.assert_allclose(zd, (z_p - z_m) / (2 * h), atol=1e-5)
    np.testing.assert_allclose(zdd, (zd_p - zd_m) / (2 * h), atol=2e-3)


def test_ramp_starts_at_rest_and_joins_c2():
    hp = HandParams(ramp_duration=0.5, z_start=0.45)
    z, zd, zdd = hand_state(hp, 0.0)
    assert (float(z), float(zd), float(zdd)) == pytest.approx((0.45, 0.0, 0.0), abs=1e-12)
    tr = hp.ramp_duration
    left = np.array(hand_state(hp, tr - 1e-9))
    right = np.array(periodic_hand_state(hp, tr + 1e-9))
    np.testing.assert_allclose(left, right, atol=1e-5)


def test_leaf_system_matches_function():
    hp = HandParams(A=0.15, z0=0.55, T=0.45, p=0.75, t0=0.05, ramp_duration=0.3)
    sys = HandTrajectory(hp)
    ctx = sys.CreateDefaultContext()
    port = sys.GetOutputPort("hand_state")
    assert port.size() == 3
    for t in np.linspace(0, 1.5, 37):
        ctx.SetTime(t)
        np.testing.assert_allclose(port.Eval(ctx), np.array(hand_state(hp, t)).ravel(), atol=1e-12)


@pytest.mark.parametrize("ramp", [0.0, 0.3])
def test_scalar_reference_equals_vectorised_hand_state(ramp):
    hp = HandParams(A=0.17, z0=0.6, T=0.52, p=0.8, t0=-0.1, ramp_duration=ramp, z_start=0.5 if ramp else None)
    ref = HandReference(hp)
    t = np.concatenate([[-0.2, 0.0, ramp, hp.t0 + hp.p * hp.T, hp.t0 + hp.T], np.linspace(-0.1, 2.0, 401)])
    got = np.array([ref(float(tk)) for tk in t])
    np.testing.assert_allclose(got, np.array(hand_state(hp, t)).T, rtol=1e-13, atol=1e-11)


@pytest.mark.parametrize("field,value", [
    ("A", 0.0), ("A", -0.1), ("T", 0.0), ("p", 0.49), ("p", 1.0), ("z0", np.nan),
    ("t0", np.inf), ("ramp_duration", -1.0), ("A", "big"),
])
def test_bad_input(field, value):
    with pytest.raises(ValueError, match=field):
        HandParams(**{field: value})
