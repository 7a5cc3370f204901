"""Ballistic path (9)-(16) and the end-effector motion generator (17)-(18)."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from systems.catching.ballistic import BallisticPath
from systems.catching.motion_generator import EndEffectorMotionGenerator, initial_end_effector_state
from systems.common.simulation import make_simulator

PATH = BallisticPath(u_r=0.1, w_r=0.2, nu_r=3.5, alpha_r=np.radians(50), t_r=-0.35)


def test_parameterisation_is_consistent_with_the_parabola():
    t = np.linspace(-0.3, 0.2, 51)
    u, w = PATH.position(t)
    ud, wd = PATH.velocity(t)
    np.testing.assert_allclose(PATH.time_of_u(u), t, atol=1e-12)                     # (11)
    np.testing.assert_allclose(PATH.wdot_of_u(u), wd, atol=1e-12)                    # (12)
    np.testing.assert_allclose(PATH.alpha_of_u(u), np.arctan2(wd, ud), atol=1e-12)   # (14)
    np.testing.assert_allclose(PATH.nu_O(u), np.hypot(ud, wd), atol=1e-12)           # (16)
    # (15): the acceleration along the path is the projection of gravity on the velocity
    np.testing.assert_allclose(PATH.gamma_O(u), (wd * -PATH.g) / np.hypot(ud, wd), atol=1e-12)
    with pytest.raises(ValueError, match="t_r"):
        BallisticPath(t_r=0.1)
    with pytest.raises(ValueError, match="nu_r"):
        BallisticPath(nu_r=0.0)


def _run(x0, r, gstar, T=0.1):
    b = DiagramBuilder()
    mg = b.AddSystem(EndEffectorMotionGenerator(PATH, x0=x0, r=r))
    src = b.AddSystem(ConstantVectorSource([gstar]))
    b.Connect(src.get_output_port(), mg.get_input_port(0))
    log = LogVectorOutput(mg.GetOutputPort("end_effector_state"), b, 1e-3)
    sim = make_simulator(b.Build(), accuracy=1e-11, integration_scheme="runge_kutta5")
    sim.AdvanceTo(T)
    L = log.FindLog(sim.get_context())
    return L.sample_times(), L.data()


def test_end_effector_on_the_object_follows_the_parabola_exactly():
    t, xi = _run((0.0, 0.0), 0.0, 0.0)
    u, w = PATH.position(t)
    np.testing.assert_allclose(xi[1], u, atol=1e-9)
    np.testing.assert_allclose(xi[2], w, atol=1e-9)
    np.testing.assert_allclose(xi[0], PATH.nu_O(u), atol=1e-9)


@pytest.mark.parametrize("x0,gstar", [((0.0, -0.3), 0.0), ((0.0, -0.3), 39.5), ((0.02, 0.5), 25.0)])
def test_relative_motion_is_the_bouncing_ball_flow(x0, gstar):
    """h = distance along the path minus r follows x1 + x2 t - gamma* t^2 / 2 (the flow (3))
    up to the path-curvature effect of the offset x1 + r (measured 0.3-2.6 mm over 0.1 s)."""
    r = 0.015
    t, xi = _run(x0, r, gstar)
    np.testing.assert_allclose(xi[:, 0], initial_end_effector_state(PATH, x0, r), atol=1e-12)
    u, w = PATH.position(t)
    a = PATH.alpha_of_u(u)
    h = (xi[1] - u) * np.cos(a) + (xi[2] - w) * np.sin(a) - r
    assert np.max(np.abs(h - (x0[0] + x0[1] * t - 0.5 * gstar * t * t))) < 3e-3


def test_bad_input():
    with pytest.raises(ValueError, match="h"):
        EndEffectorMotionGenerator(PATH, x0=(-0.1, 0.0))
    with pytest.raises(ValueError, match="path"):
        EndEffectorMotionGenerator("parabola")
