"""Zeno theory (20)-(30) and the hybrid bouncing ball (3)-(8) against simulation."""
import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.zeno import (
    flow_decrease_bound,
    kappa,
    lyapunov,
    lyapunov_rate,
    rebound_bound,
    robust_initial_velocity,
    uzas_holds,
    zeno_time_max,
)
from systems.common.simulation import make_simulator
from systems.disturbances import AccelerationPattern

RHO, GMIN, GMAX = 0.35, 20.0, 30.0


def _sim(x0, rho, b1, b2=None, t_s=np.inf, kind="unstable", T=1.0, dt=2e-4):
    b = DiagramBuilder()
    ball = b.AddSystem(RelativeBouncingBall(rho))
    b2 = b2 or b1
    g = b.AddSystem(AccelerationPattern(lambda t: b1 if t < t_s else b2, kind, freq=200.0))
    b.Connect(ball.get_output_port(0), g.get_input_port(0))
    b.Connect(g.get_output_port(0), ball.get_input_port(0))
    log = LogVectorOutput(ball.get_output_port(0), b, dt)
    d = b.Build()
    sim = make_simulator(d, accuracy=1e-10, integrator="runge_kutta5", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    ball.set_relative_state(ctx, *x0)
    sim.Initialize()
    sim.AdvanceTo(T)
    L = log.FindLog(ctx)
    return ball, ctx, L.sample_times(), L.data()


def test_uzas_condition_and_kappa_sign():
    assert uzas_holds(RHO, GMIN, GMAX) and not uzas_holds(0.9, GMIN, GMAX)
    np.testing.assert_array_equal(uzas_holds(np.array([0.1, 0.85]), 20.0, 30.0), [True, False])
    # kappa > 0 exactly when (20) holds
    rhos = np.linspace(0, 0.99, 100)
    np.testing.assert_array_equal(np.asarray(kappa(rhos, GMIN, GMAX)) > 0, uzas_holds(rhos, GMIN, GMAX))


def test_lyapunov_is_invariant_at_jumps_and_decreases_along_flows():
    nu = -np.linspace(0.01, 3.0, 50)
    np.testing.assert_allclose(lyapunov(0.0, nu, RHO, GMIN, GMAX), lyapunov(0.0, -RHO * nu, RHO, GMIN, GMAX))  # (22)
    rng = np.random.default_rng(0)
    h, v, g = rng.uniform(0, 0.1, 500), rng.uniform(-2, 2, 500), rng.uniform(GMIN, GMAX, 500)
    assert np.all(np.asarray(lyapunov_rate(h, v, g, RHO, GMIN, GMAX)) <= flow_decrease_bound(RHO, GMIN, GMAX) + 1e-12)
    # and the rate matches a finite difference along the flow
    dt = 1e-7
    V0 = lyapunov(h, v, RHO, GMIN, GMAX)
    V1 = lyapunov(h + v * dt - 0.5 * g * dt * dt, v - g * dt, RHO, GMIN, GMAX)
    ok = np.abs(v) > 1e-3
    np.testing.assert_allclose(((V1 - V0) / dt)[ok], np.asarray(lyapunov_rate(h, v, g, RHO, GMIN, GMAX))[ok], rtol=1e-4)


def test_free_flight_impact_and_restitution():
    ball, ctx, t, X = _sim((0.05, 0.0), RHO, (10.0, 10.0), T=0.11)
    t_imp = np.sqrt(2 * 0.05 / 10.0)
    k = np.searchsorted(t, 0.5 * t_imp)
    assert X[0, k] == pytest.approx(0.05 - 5.0 * t[k] ** 2, abs=1e-10)
    assert ball.num_impacts(ctx) == 1
    k = np.searchsorted(t, t_imp + 0.005)
    assert X[1, k] == pytest.approx(RHO * 10.0 * t_imp - 10.0 * (t[k] - t_imp), abs=1e-8)


def test_zeno_time_constant_gamma_is_the_geometric_series():
    gamma = 25.0
    ball, ctx, t, X = _sim((0.0, 0.9), RHO, (gamma, gamma), T=0.5)
    v1 = 0.9  # first impact speed (symmetric flight)
    t_z = 2 * 0.9 / gamma + 2 * RHO * v1 / (gamma * (1 - RHO))
    assert ball.zeno_time(ctx) == pytest.approx(t_z, abs=1e-6)
    assert X[0].min() >= -1e-12 and X[0, -1] == 0.0 and X[1, -1] == 0.0


def test_example1_most_unstable_zeno_time():
    """Example 1 / Fig. 7: x(0) = [0, 0.9], rho = 0.35, bounds [20, 30] in P3 (t < 0.1 s) and
    [4, 20] in P4: the paper reports a Zeno time of 0.34 s for the most unstable pattern."""
    ball, ctx, t, X = _sim((0.0, 0.9), RHO, (20.0, 30.0), (4.0, 20.0), t_s=0.1, T=1.0)
    assert ball.zeno_time(ctx) == pytest.approx(0.34, abs=0.015)
    # Corollary 1 bound from t' = 0.1 s with the P4 bounds holds afterwards.
    k = np.searchsorted(t, 0.1)
    bound = rebound_bound(X[0, k], X[1, k], RHO, 4.0, 20.0)
    assert X[0, k:].max() <= bound + 1e-9


@pytest.mark.parametrize("x0", [(0.0, 0.9), (0.01, -0.5), (0.02, 0.3), (0.0, -1.2)])
@pytest.mark.parametrize("kind", ["unstable", "sine"])
def test_zeno_time_and_rebound_within_theorem_bounds(x0, kind):
    ball, ctx, t, X = _sim(x0, RHO, (GMIN, GMAX), kind=kind, T=1.0)
    z = ball.zeno_time(ctx)
    assert z is not None and z <= zeno_time_max(*x0, RHO, GMIN, GMAX) + 1e-6
    assert X[0].max() <= rebound_bound(*x0, RHO, GMIN, GMAX) + 1e-9
    if kind == "unstable":  # the most unstable pattern comes close to the bound (measured 3-5 %)
        assert z > 0.9 * zeno_time_max(*x0, RHO, GMIN, GMAX)


def test_robust_initial_velocity_maximises_the_admissible_height():
    """(30): along the contour Z_max = t_f, h(nu) from (31) peaks at x2_rob."""
    Z = 0.1
    v_rob = robust_initial_velocity(RHO, GMIN, GMAX, Z)
    nus = np.linspace(-2.0, 0.5, 2001)

    def h_on_contour(nu):  # solve Z_max(h, nu) = Z for h by bisection
        lo, hi = 0.0, 1.0
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if zeno_time_max(mid, nu, RHO, GMIN, GMAX) < Z else (lo, mid)
        return lo

    hs = np.array([h_on_contour(v) for v in nus[::20]])
    assert nus[::20][np.argmax(hs)] == pytest.approx(v_rob, abs=0.03) and v_rob < 0


@pytest.mark.parametrize("args,match", [
    ((1.0, 20.0, 30.0), "rho"), ((-0.1, 20.0, 30.0), "rho"), ((0.3, 0.0, 30.0), "gamma_min"),
    ((0.3, 30.0, 20.0), "gamma_max"), ((0.3, np.nan, 30.0), "gamma_min"),
])
def test_bad_arguments(args, match):
    with pytest.raises(ValueError, match=match):
        uzas_holds(*args)
    with pytest.raises(ValueError, match="UZAS"):
        zeno_time_max(0.0, 0.5, 0.9, 20.0, 30.0)
    with pytest.raises(ValueError, match="rho"):
        RelativeBouncingBall(1.0)


@pytest.mark.parametrize("x0", [(0.0, 0.9), (0.01, -0.5), (0.02, 0.3)])
def test_closed_form_most_unstable_flow_matches_simulation(x0):
    from systems.catching.zeno import most_unstable_flow

    ball, ctx, t, X = _sim(x0, RHO, (GMIN, GMAX), T=0.3)
    for k in [np.searchsorted(t, te) for te in (0.03, 0.07, 0.1)]:
        hk, vk, _ = most_unstable_flow(*x0, t[k], RHO, GMIN, GMAX)
        np.testing.assert_allclose([hk, vk], X[:, k], atol=2e-6)
    assert most_unstable_flow(*x0, 5.0, RHO, GMIN, GMAX)[2] == pytest.approx(ball.zeno_time(ctx), abs=1e-5)


def _constant_gamma_diagram(gamma):
    b = DiagramBuilder()
    ball = b.AddSystem(RelativeBouncingBall(RHO))
    g = b.AddSystem(ConstantVectorSource([gamma]))
    b.Connect(g.get_output_port(0), ball.get_input_port(0))
    return ball, b.Build()


def _plain_simulator_with_context_accuracy(diagram):
    simulator = Simulator(diagram)
    simulator.get_mutable_context().SetAccuracy(1e-8)  # the call of the class docstring
    return simulator


@pytest.mark.parametrize("make", [_plain_simulator_with_context_accuracy,
                                  lambda diagram: make_simulator(diagram, accuracy=1e-8)],
                         ids=["Simulator+SetAccuracy", "make_simulator"])
def test_simulator_recipes_of_the_class_docstring(make):
    """A plain ``Simulator`` raises at the first impact while the context has no accuracy (the
    witnesses are isolated to 0.01 x the accuracy); both documented remedies run to the Zeno time."""
    assert "SetAccuracy(" in RelativeBouncingBall.__doc__ and "make_simulator(" in RelativeBouncingBall.__doc__
    gamma, v1 = 25.0, 0.9
    ball, diagram = _constant_gamma_diagram(gamma)
    bare = Simulator(diagram)
    ball.set_relative_state(bare.get_mutable_context(), 0.0, v1)
    with pytest.raises(RuntimeError, match="accuracy is not set in the context"):
        bare.AdvanceTo(0.5)

    simulator = make(diagram)
    ctx = simulator.get_mutable_context()
    ball.set_relative_state(ctx, 0.0, v1)
    simulator.AdvanceTo(0.5)
    t_z = 2 * v1 / gamma + 2 * RHO * v1 / (gamma * (1 - RHO))
    assert ball.zeno_time(ctx) == pytest.approx(t_z, abs=1e-6)
    assert ball.num_impacts(ctx) > 5
