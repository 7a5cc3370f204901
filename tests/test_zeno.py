"""Zeno theory (20)-(30) and the hybrid bouncing ball (3)-(8) against simulation."""
import warnings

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
    most_unstable_flow,
    p,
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
    sim = make_simulator(d, accuracy=1e-10, integration_scheme="runge_kutta5", max_step_size=1e-3)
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


def test_uzas_boundary_p_at_rest_and_scalar_results():
    """(20) is strict: at rho^2 = gamma_min / gamma_max it fails and kappa = 0; p(0) is gamma_max
    (21: nu <= 0); gamma_min = gamma_max and gamma_min < 1 are valid bounds; scalars in, scalars out."""
    assert not uzas_holds(0.5, 1.0, 4.0) and kappa(0.5, 1.0, 4.0) == 0.0
    assert uzas_holds(0.5, 1.0, 4.0 - 1e-9)
    assert p(0.0, GMIN, GMAX) == GMAX and p(1e-12, GMIN, GMAX) == GMIN and p(-1e-12, GMIN, GMAX) == GMAX
    assert uzas_holds(0.3, 25.0, 25.0) and uzas_holds(0.3, 0.5, 0.6)
    for value in (uzas_holds(RHO, GMIN, GMAX), kappa(RHO, GMIN, GMAX), lyapunov(0.01, 0.2, RHO, GMIN, GMAX),
                  zeno_time_max(0.01, 0.2, RHO, GMIN, GMAX), rebound_bound(0.01, 0.2, RHO, GMIN, GMAX)):
        assert isinstance(value, (bool, float))


def test_zeno_time_max_closed_forms():
    """(27)-(28) where the maximal Zeno time is known: a constant gamma (gamma_min = gamma_max) is
    the geometric series (nu + U (1 + rho) / (1 - rho)) / gamma from the first impact speed
    U = sqrt(nu^2 + 2 gamma h); rho = 0 is the slowest landing, rise and fall at gamma_min. The two
    cases of (27) meet at nu_c (continuous), and the most unstable pattern (closed form) stays below
    and within 20 % of it for [20, 30] and within 6 % for [20, 30] at rho = 0.35."""
    rng = np.random.default_rng(4)
    h, nu = rng.uniform(0.0, 0.3, 300), rng.uniform(-3.0, 3.0, 300)
    for rho in (0.0, 0.2, 0.6, 0.9):
        for gamma in (4.0, 25.0):
            U = np.sqrt(nu * nu + 2 * gamma * h)
            np.testing.assert_allclose(zeno_time_max(h, nu, rho, gamma, gamma), (nu + U * (1 + rho) / (1 - rho)) / gamma,
                                       rtol=1e-12)
    np.testing.assert_allclose(zeno_time_max(h, nu, 0.0, GMIN, GMAX), (nu + np.sqrt(nu * nu + 2 * GMIN * h)) / GMIN,
                               rtol=1e-12)
    for rho, gmin, gmax in ((RHO, GMIN, GMAX), (0.2, 4.0, 20.0), (0.1, 10.0, 11.0)):
        beta = 2 * rho * (1 + rho) / (1 - rho * rho * gmax / gmin)
        sigma2 = 1 + 2 * beta + gmax / gmin * beta * beta
        for hc in (0.01, 0.1):
            nu_c = -np.sqrt(2 * gmin * hc / (sigma2 - 1))
            above, below = (zeno_time_max(hc, nu_c * (1 - s), rho, gmin, gmax) for s in (1e-9, -1e-9))
            assert abs(above - below) < 1e-9 * above
            # no jump anywhere in nu (second differences of a smooth function on a 1e-4 grid)
            zz = np.asarray(zeno_time_max(hc, np.linspace(-3.0, 1.0, 40001), rho, gmin, gmax))
            assert np.abs(np.diff(zz, 2)).max() < 1e-6
        z = np.asarray(zeno_time_max(h, nu, rho, gmin, gmax))
        worst = np.asarray(most_unstable_flow(h, nu, 100.0, rho, gmin, gmax)[2])
        assert np.all(worst <= z * (1 + 1e-12)) and np.all(worst >= 0.8 * z)
    worst = np.asarray(most_unstable_flow(h, nu, 100.0, RHO, GMIN, GMAX)[2])
    assert np.all(worst >= 0.94 * np.asarray(zeno_time_max(h, nu, RHO, GMIN, GMAX)))


def test_most_unstable_flow_tail_vectorisation_and_first_fall():
    """The geometric tail after max_bounces impacts is exact: 1, 2 or 5 bounces give the Zeno time
    of 200 (to 1e-12 s) and the rest state after it; the vectorised call equals the calls per
    state; inside the first fall from a falling start the state is the parabola at gamma_max;
    before the Zeno time the Zeno time is inf."""
    h, nu = np.array([0.0, 0.01, 0.02, 0.0, 0.05, 0.0]), np.array([0.9, -0.5, 0.3, -1.2, 0.0, 0.0])
    h_e, nu_e, zeno = most_unstable_flow(h, nu, 5.0, RHO, GMIN, GMAX)
    for k in range(h.size):
        np.testing.assert_array_equal([h_e[k], nu_e[k], zeno[k]], most_unstable_flow(h[k], nu[k], 5.0, RHO, GMIN, GMAX))
        # mixed: one state before its Zeno time, the others after theirs
        mixed = most_unstable_flow(h, nu, zeno[k] - 1e-3, RHO, GMIN, GMAX)
        np.testing.assert_array_equal([m[k] for m in mixed], most_unstable_flow(h[k], nu[k], zeno[k] - 1e-3, RHO, GMIN,
                                                                                  GMAX))
    assert np.all(h_e == 0.0) and np.all(nu_e == 0.0) and np.all(np.isfinite(zeno))
    for bounces in (1, 2, 5):
        hb, nb, zb = most_unstable_flow(h, nu, 5.0, RHO, GMIN, GMAX, max_bounces=bounces)
        np.testing.assert_allclose(zb, zeno, rtol=0, atol=1e-12)    # 200 bounces stop at 1e-12 m/s
        assert np.all(hb == 0.0) and np.all(nb == 0.0)
    s = 0.004                                         # inside the first fall of (0.01, -0.5)
    hf, vf, zf = most_unstable_flow(0.01, -0.5, s, RHO, GMIN, GMAX)
    assert hf == pytest.approx(0.01 - 0.5 * s - 0.5 * GMAX * s * s, abs=1e-15) and vf == pytest.approx(-0.5 - GMAX * s)
    assert zf == np.inf
    with pytest.raises(ValueError, match="^most_unstable_flow: t_end = 0.14 comes after max_bounces = 1 impacts and "
                                         "before the Zeno time: raise max_bounces$"):
        most_unstable_flow(0.0, 0.9, 0.05 + 2 * 0.9 / GMIN, RHO, GMIN, GMAX, max_bounces=1)
    with pytest.raises(ValueError, match=r"^most_unstable_flow: still bouncing after max_bounces = 20 impacts and \(20\) "
                                         r"rho\^2 < gamma_min / gamma_max fails: the ball does not come to rest$"):
        most_unstable_flow(0.0, 0.9, 100.0, 0.9, GMIN, GMAX, max_bounces=20)
    with pytest.raises(ValueError, match="^h = "):
        most_unstable_flow(-1e-3, 0.0, 1.0, RHO, GMIN, GMAX)


def test_lyapunov_is_invariant_at_jumps_and_decreases_along_flows():
    nu = -np.linspace(0.01, 3.0, 50)
    np.testing.assert_allclose(lyapunov(0.0, nu, RHO, GMIN, GMAX), lyapunov(0.0, -RHO * nu, RHO, GMIN, GMAX))  # (22)
    rng = np.random.default_rng(0)
    h, v, g = rng.uniform(0, 0.1, 500), rng.uniform(-2, 2, 500), rng.uniform(GMIN, GMAX, 500)
    assert np.all(np.asarray(lyapunov_rate(h, v, g, RHO, GMIN, GMAX)) <= flow_decrease_bound(RHO, GMIN, GMAX) + 1e-12)
    # (23) is attained while rising at gamma_min (W constant there): the bound is -kappa gamma_min itself
    np.testing.assert_allclose(lyapunov_rate(h, np.abs(v) + 0.01, GMIN, RHO, GMIN, GMAX),
                               flow_decrease_bound(RHO, GMIN, GMAX), rtol=1e-12)
    assert flow_decrease_bound(RHO, GMIN, GMAX) == pytest.approx(-kappa(RHO, GMIN, GMAX) * GMIN, rel=1e-15)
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


@pytest.mark.parametrize("x0", [(0.0, 0.9), (0.01, -0.5), (0.02, 0.3), (0.0, -1.2), (0.005, -1.5)])
@pytest.mark.parametrize("kind", ["unstable", "sine"])
def test_zeno_time_and_rebound_within_theorem_bounds(x0, kind):
    ball, ctx, t, X = _sim(x0, RHO, (GMIN, GMAX), kind=kind, T=1.0)
    z = ball.zeno_time(ctx)
    assert z is not None and z <= zeno_time_max(*x0, RHO, GMIN, GMAX) + 1e-6
    assert X[0].max() <= rebound_bound(*x0, RHO, GMIN, GMAX) + 1e-9
    if kind == "unstable":  # the most unstable pattern comes close to the bound (measured 3-5 %)
        assert z > 0.9 * zeno_time_max(*x0, RHO, GMIN, GMAX)
        # ... and reaches the rebound bound (24): it is that pattern's highest point (logged every 0.2 ms)
        assert X[0].max() == pytest.approx(rebound_bound(*x0, RHO, GMIN, GMAX), abs=1e-6)


@pytest.mark.parametrize("rho", [RHO, 0.2])
def test_robust_initial_velocity_maximises_the_admissible_height(rho):
    """(30): along the contour Z_max = t_f, h(nu) from (31) peaks at x2_rob (beta = 1.16 and 0.51);
    rho = 0 (no rebound) has no finite optimum: -inf."""
    Z = 0.1
    v_rob = robust_initial_velocity(rho, GMIN, GMAX, Z)
    nus = np.linspace(-2.0, 0.5, 2001)

    def h_on_contour(nu):  # solve Z_max(h, nu) = Z for h by bisection
        lo, hi = 0.0, 1.0
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if zeno_time_max(mid, nu, rho, GMIN, GMAX) < Z else (lo, mid)
        return lo

    hs = np.array([h_on_contour(v) for v in nus[::20]])
    assert nus[::20][np.argmax(hs)] == pytest.approx(v_rob, abs=0.03) and v_rob < 0
    with warnings.catch_warnings():      # rho = 0 (beta = 0) divides by zero on purpose, silently
        warnings.simplefilter("error")
        assert robust_initial_velocity(0.0, GMIN, GMAX, Z) == -np.inf
        assert zeno_time_max(0.01, -0.5, 0.0, GMIN, GMAX) == pytest.approx((-0.5 + np.sqrt(0.25 + 0.02 * GMIN)) / GMIN)


@pytest.mark.parametrize("Z_max", [0.0, -0.1, np.nan, np.inf])
def test_robust_initial_velocity_bad_input(Z_max):
    with pytest.raises(ValueError, match="^Z_max = "):
        robust_initial_velocity(RHO, GMIN, GMAX, Z_max)
    with pytest.raises(ValueError, match=r"^robust_initial_velocity needs the UZAS condition \(20\)"):
        robust_initial_velocity(0.9, GMIN, GMAX, 0.1)


@pytest.mark.parametrize("args,match", [
    ((1.0, 20.0, 30.0), "rho"), ((-0.1, 20.0, 30.0), "rho"), ((0.3, 0.0, 30.0), "gamma_min"),
    ((0.3, 30.0, 20.0), "gamma_max"), ((0.3, np.nan, 30.0), "gamma_min"), ((np.nan, 20.0, 30.0), "rho"),
    ((0.3, 20.0, np.inf), "gamma_max"),
])
def test_bad_arguments(args, match):
    with pytest.raises(ValueError, match=f"^{match} = "):
        uzas_holds(*args)
    with pytest.raises(ValueError, match=r"^zeno_time_max needs the UZAS condition \(20\) rho\^2 < gamma_min"):
        zeno_time_max(0.0, 0.5, 0.9, 20.0, 30.0)
    with pytest.raises(ValueError, match="^h = "):
        zeno_time_max(-1e-3, 0.5, RHO, 20.0, 30.0)
    with pytest.raises(ValueError, match="rho"):
        RelativeBouncingBall(1.0)


@pytest.mark.parametrize("x0", [(0.0, 0.9), (0.01, -0.5), (0.02, 0.3)])
def test_closed_form_most_unstable_flow_matches_simulation(x0):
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
