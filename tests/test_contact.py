"""Contact laws of the 6-DoF model (systems.dribbling.contact), against closed forms."""
import numpy as np
import pytest

from systems.dribbling.contact import (
    ContactParams,
    FingerParams,
    HuntCrossleyParams,
    LuGreParams,
    ball_position_from_wrench,
    beam_deflection_numeric,
    finger_contact,
    finger_stiffness,
    finger_stiffness_printed,
    hunt_crossley_force,
    lugre_g,
    lugre_slip_rate,
    lugre_steady_state,
    lugre_tangential_force,
    solidification_contact_point,
)


def _rk4(f, y0, dt, n_max, stop=None):
    """Fixed-step RK4 of y' = f(y); stops after the step where ``stop(y)`` becomes true and
    returns the trajectory (the last state linearly interpolated onto stop's boundary by the caller)."""
    ys = [np.asarray(y0, float)]
    y = ys[0]
    for _ in range(n_max):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
        ys.append(y)
        if stop is not None and stop(y):
            break
    return np.array(ys)


def test_beam_stiffness_matches_integrated_bending_line():
    p = FingerParams()
    for z_F in (0.05, 0.1, 0.2, 0.25):
        w = beam_deflection_numeric(1.0, z_F, p)
        K_numeric = 1.0 / abs(w)
        assert K_numeric == pytest.approx(float(finger_stiffness(z_F, p)), rel=1e-5)
        # the printed (17) is exactly 9 times softer
        assert float(finger_stiffness_printed(z_F, p)) * 9 == pytest.approx(float(finger_stiffness(z_F, p)))
    # paper's material numbers: E I = 210e9 * 0.03 * 1e-3^3 / 12 = 0.525 N m^2
    assert p.E * p.I_y == pytest.approx(0.525)
    assert float(finger_stiffness(0.2, p)) == pytest.approx(3 * 0.525 / 0.008)


def test_hunt_crossley_drop_energy_and_restitution():
    """Dissipative (7): energy decreases monotonically during contact; the restitution follows
    Hunt and Crossley's e ~ 1 - 2 D v / (3 K) for small D v / K; the printed sign gains energy."""
    hc = HuntCrossleyParams()
    m = 0.6

    def run(sign):
        def f(y):
            d, dd = y
            F = hc.K * d + sign * hc.D * d * dd
            return np.array([dd, -F / m])
        ys = _rk4(f, [0.0, 2.0], 1e-6, 200000, stop=lambda y: y[0] < 0.0)
        a, b = ys[-2], ys[-1]  # interpolate the exit velocity at d = 0
        return ys, a[1] + (b[1] - a[1]) * a[0] / (a[0] - b[0])
    ys, v_out = run(+1.0)
    E = 0.5 * m * ys[:, 1] ** 2 + 0.5 * hc.K * ys[:, 0] ** 2
    assert np.all(np.diff(E) <= 1e-12)
    e = -v_out / 2.0
    assert e == pytest.approx(1 - 2 * hc.D * 2.0 / (3 * hc.K), abs=0.01)
    _, v_printed = run(-1.0)
    assert -v_printed > 2.0  # the printed sign adds energy
    # the clip: no pull while separating fast; zero outside contact
    assert float(hunt_crossley_force(1e-3, -100.0, hc)) == 0.0
    assert float(hunt_crossley_force(-1e-3, 1.0, hc)) == 0.0


def test_lugre_steady_state_and_rate():
    p = LuGreParams()
    for v in (0.01, 0.5, 3.0):
        s_ss, mu = lugre_steady_state(v, p)
        assert float(lugre_slip_rate(s_ss, v, p)) == pytest.approx(0.0, abs=1e-12)
        F, sdot = lugre_tangential_force(float(s_ss), np.array([v, 0.0, 0.0]), 10.0, p)
        assert sdot == pytest.approx(0.0, abs=1e-12)
        assert F[0] == pytest.approx(-10.0 * (float(lugre_g(v, p)) + p.sigma_2 * v))
        assert F[1] == 0.0
    # (10) at the limits: mu_s at zero speed, -> mu_c for |v| >> v_s
    assert float(lugre_g(0.0, p)) == pytest.approx(p.mu_s)
    assert float(lugre_g(1e4, p)) == pytest.approx(p.mu_c)
    # (8) integrates to its closed form at constant speed: s(t) = s_ss (1 - exp(-sigma0 v t / g))
    v = 0.7
    s_ss, _ = lugre_steady_state(v, p)
    ys = _rk4(lambda s: np.array([float(lugre_slip_rate(s[0], v, p))]), [0.0], 1e-6, 3000)
    g = float(lugre_g(v, p))
    assert ys[-1, 0] == pytest.approx(float(s_ss) * (1 - np.exp(-p.sigma_0 * v * 3e-3 / g)), rel=1e-6)


def test_solidification_recovers_contact_point_and_ball():
    """(64)-(65): the wrench a known contact produces gives back its point and the ball centre."""
    p = FingerParams()
    r_B = 0.121
    rng = np.random.default_rng(3)
    for _ in range(20):
        y, z = rng.uniform(-0.04, 0.04), p.delta_z + rng.uniform(0.05, 0.24)
        d = rng.uniform(0.001, 0.05)
        ball = np.array([p.delta_x + r_B - d, y, z])
        d_c, r_C, z_F = finger_contact(ball, p, r_B)
        assert d_c == pytest.approx(d)
        K = float(finger_stiffness(z_F, p))
        # force on the hand (normal -x plus a tangential part in the plane)
        F = np.array([-K * d, rng.uniform(-1, 1), rng.uniform(-1, 1)])
        wrench = np.concatenate([F, np.cross(r_C, F)])
        assert np.allclose(solidification_contact_point(wrench, p), r_C, atol=1e-12)
        F_n_only = np.array([-K * d, 0.0, 0.0])
        est = ball_position_from_wrench(np.concatenate([F_n_only, np.cross(r_C, F_n_only)]), p, r_B)
        assert np.allclose(est, ball, atol=1e-12)
    assert solidification_contact_point(np.zeros(6), p) is None


def test_finger_contact_geometry_limits():
    p = FingerParams()
    r_B = 0.121
    # beyond the finger tip or beside the plane: no contact even when "penetrating"
    assert finger_contact(np.array([0.1, 0.0, p.delta_z + p.length + 0.01]), p, r_B)[0] == 0.0
    assert finger_contact(np.array([0.1, p.width, p.delta_z + 0.1]), p, r_B)[0] == 0.0
    assert finger_contact(np.array([p.delta_x + r_B + 0.01, 0.0, p.delta_z + 0.1]), p, r_B)[0] == 0.0


@pytest.mark.parametrize("cls,field,value", [
    (HuntCrossleyParams, "K", 0.0), (HuntCrossleyParams, "D", -1.0),
    (LuGreParams, "sigma_0", -1.0), (LuGreParams, "mu_s", 0.5), (LuGreParams, "v_s", 0.0),
    (LuGreParams, "sigma_1", -1.0), (LuGreParams, "v_reg", 0.0),
    (FingerParams, "E", -1.0), (FingerParams, "h", 0.0), (FingerParams, "length", 0.0),
    (FingerParams, "nominal_contact", 0.35), (FingerParams, "z_F_min", 0.35),
])
def test_bad_parameters_name_the_field(cls, field, value):
    with pytest.raises(ValueError, match=field):
        cls(**{field: value})


def test_contact_params_type_checked():
    with pytest.raises(ValueError, match="floor"):
        ContactParams(floor=LuGreParams())


def test_ball_position_with_friction_normal_route_exact_force_route_biased():
    """With a tangential force the printed (65) (step along F) is biased by ~ r_B |F_t| / |F|;
    the normal route (centre on the plane normal through r_C) stays exact."""
    p = FingerParams()
    r_B = 0.121
    d, z_F = 0.02, 0.2
    ball = np.array([p.delta_x + r_B - d, 0.01, p.delta_z + z_F])
    _, r_C, _ = finger_contact(ball, p, r_B)
    K = float(finger_stiffness(z_F, p))
    F = np.array([-K * d, 0.0, 0.7 * K * d])  # sliding: |F_t| = 0.7 |F_n|
    wrench = np.concatenate([F, np.cross(r_C, F)])
    assert np.allclose(ball_position_from_wrench(wrench, p, r_B), ball, atol=1e-12)
    biased = ball_position_from_wrench(wrench, p, r_B, direction="force")
    shift = np.linalg.norm(biased - ball)
    assert shift == pytest.approx((r_B - np.linalg.norm(F) / K) * 0.7 / np.sqrt(1.49), rel=0.2)
    assert shift > 0.05
    with pytest.raises(ValueError, match="direction"):
        ball_position_from_wrench(wrench, p, r_B, direction="x")
