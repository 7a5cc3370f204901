"""The 3-D free-flight flow and the measurement/estimate layouts of systems.catching.ballistic3d."""
import numpy as np
import pytest

from systems.catching.ballistic3d import (
    ESTIMATE3D_SIZE,
    GRAVITY,
    MEASUREMENT3D_SIZE,
    flight_state,
    pack_estimate,
    pack_measurement,
    propagate_covariance,
    transition,
    unpack_estimate,
    unpack_measurement,
)


def test_the_flow_solves_the_equations_of_motion_and_composes():
    x0 = np.array([0.1, -0.2, 1.0, 2.0, 0.5, 3.0])
    # d/dt x = (v, g): central differences of the closed form equal the right-hand side.
    h = 1e-5
    for t in (0.0, 0.3, 0.7):
        dx = (flight_state(x0, 0.0, t + h) - flight_state(x0, 0.0, t - h)) / (2 * h)
        x = flight_state(x0, 0.0, t)
        np.testing.assert_allclose(dx, np.concatenate([x[3:], GRAVITY]), atol=1e-8)
    # Flow property: going 0.2 s then 0.5 s is going 0.7 s; backwards returns to the start.
    np.testing.assert_allclose(flight_state(flight_state(x0, 1.0, 1.2), 1.2, 1.7), flight_state(x0, 1.0, 1.7))
    np.testing.assert_allclose(flight_state(flight_state(x0, 0.0, 0.4), 0.4, 0.0), x0, atol=1e-12)
    # Apex height v_z^2 / (2 g) above the start.
    t_apex = x0[5] / 9.81
    assert flight_state(x0, 0.0, t_apex)[2] == pytest.approx(x0[2] + x0[5] ** 2 / (2 * 9.81))
    assert flight_state(x0, 0.0, np.linspace(0, 1, 7)).shape == (7, 6)


def test_the_covariance_is_that_of_the_linear_map_of_samples():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(6, 6))
    P = A @ A.T + 0.1 * np.eye(6)
    samples = rng.multivariate_normal(np.zeros(6), P, size=200_000)
    moved = samples @ transition(0.35).T          # gravity shifts the mean only
    np.testing.assert_allclose(np.cov(moved.T), propagate_covariance(P, 0.35), rtol=0.03, atol=0.03)
    # The transition is the flow's derivative with respect to the initial state.
    x0 = rng.normal(size=6)
    J = np.column_stack([(flight_state(x0 + e, 0.0, 0.35) - flight_state(x0 - e, 0.0, 0.35)) / 2e-6
                         for e in 1e-6 * np.eye(6)])
    np.testing.assert_allclose(J, transition(0.35), atol=1e-8)


def test_layouts_round_trip_and_refuse_wrong_sizes():
    P3 = np.arange(9.0).reshape(3, 3)
    m = unpack_measurement(pack_measurement(0.25, [1, 2, 3], P3, True))
    assert m.t_capture == 0.25 and m.valid and m.position.tolist() == [1, 2, 3]
    np.testing.assert_array_equal(m.covariance, P3)
    assert pack_measurement(0.0, np.zeros(3), np.eye(3), False).size == MEASUREMENT3D_SIZE
    P6 = np.arange(36.0).reshape(6, 6)
    e = unpack_estimate(pack_estimate(0.5, np.arange(6.0), P6, False))
    assert e.t_ref == 0.5 and not e.valid and e.x_ref.tolist() == list(range(6))
    np.testing.assert_array_equal(e.covariance, P6)
    assert pack_estimate(0.0, np.zeros(6), np.eye(6), True).size == ESTIMATE3D_SIZE
    with pytest.raises(ValueError, match="measurement vector has 13 entries"):
        unpack_measurement(np.zeros(13))
    with pytest.raises(ValueError, match="estimate vector has 45 entries"):
        unpack_estimate(np.zeros(45))
