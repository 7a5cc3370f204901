"""Observer study (Figs. 22-23): compensation helps, q01 is singular for the pulse, plots."""
import numpy as np
import pytest

from diagrams.dribbling.observer_study import Q01, Q02, plot_observer_study, run_observer_study
from systems.control import CartesianImpedanceController
from systems.elastic.arm import lwr_arm_params


@pytest.fixture(scope="module")
def q02_runs():
    return {c: run_observer_study(q0=Q02, k_O=50.0, compensate=c, duration=0.05) for c in (False, True)}


def test_result_arrays(q02_runs):
    r = q02_runs[False]
    n = len(r.t)
    assert r.qddot.shape == (n, 7) and r.qddot_hat.shape == (n, 7)
    assert r.contact_wrench_true.shape == (n, 6) and r.contact_wrench_estimate.shape == (n, 6)
    on = (r.t >= 0.0105) & (r.t < 0.0295)
    np.testing.assert_allclose(r.contact_wrench_true[on], np.tile([20, 10, 0, 0, 0, 0], (on.sum(), 1)))
    assert np.all(r.contact_wrench_true[r.t < 0.0095] == 0)
    # before the pulse everything is at rest: estimates exact
    pre = r.t < 0.0095
    assert np.abs(r.qddot[pre]).max() < 1e-6 and np.abs(r.wrench_error[pre]).max() < 1e-6
    assert np.all(np.isfinite(r.qddot_hat)) and np.all(np.isfinite(r.contact_wrench_estimate))


def test_compensation_improves_acceleration_and_wrench(q02_runs):
    """Fig. 23: feeding tau_ext_hat back (83) reduces the acceleration errors of axes 2-4 and the
    wrench estimation error during the pulse."""
    rms = {}
    for c, r in q02_runs.items():
        tk, _, _ = r.sampled()
        sel = (tk >= 0.01) & (tk < 0.04)
        rms[c] = np.sqrt(np.mean(r.sampled_acceleration_error[sel] ** 2, axis=0))
    # RMS over the pulse and its decay (the peak of axis 4 sits on a pulse edge, where the
    # one-sample delay of the fed-back tau_ext_hat can make it larger; see docs/papers/dribbling.md)
    assert np.all(rms[True][1:4] < 0.8 * rms[False][1:4])
    r0, r1 = q02_runs[False], q02_runs[True]
    during = (r0.t >= 0.013) & (r0.t < 0.03)
    e0 = np.abs(r0.wrench_error[during, :2]).mean()
    e1 = np.abs(r1.wrench_error[during, :2]).mean()
    assert e1 < 0.6 * e0


def test_q01_is_singular_for_the_pulse():
    """At q01 = 0 (stretched up) the pulse (20 N along EE x = up, 10 N along EE y) at the EE origin
    maps to J^T F = 0: the links do not accelerate and the estimate equals the sensed push once the
    500 Hz lag has settled."""
    c = CartesianImpedanceController(lwr_arm_params())
    p, R = c.ee_pose(Q01)
    F_W = R @ np.array([20.0, 10.0, 0.0])
    assert np.abs(c.jacobian(Q01).T @ np.concatenate([F_W, np.zeros(3)])).max() < 1e-12
    r = run_observer_study(q0=Q01, duration=0.04)
    assert np.abs(r.qddot).max() < 1e-6
    s = r.summary()
    T = 1.0 / (2 * np.pi * 500.0)  # first-order lag: the residual after 2 ms is |F_i| exp(-2 ms / T)
    np.testing.assert_allclose(s["settled_peak_force_error"], np.array([20.0, 10.0, 0.0]) * np.exp(-2e-3 / T),
                               rtol=0.02, atol=1e-9)
    assert s["peak_force_error"][0] == pytest.approx(20.0, rel=0.05)  # at the edges: the sensor lag


def test_small_gain_is_slower(q02_runs):
    """k_O = 5 (Fig. 22 text): the static disturbance gain K_O^-1 is 10x larger, the errors grow."""
    r5 = run_observer_study(q0=Q02, k_O=5.0, compensate=False, duration=0.05)
    assert r5.summary()["peak_acc_error"][2] > q02_runs[False].summary()["peak_acc_error"][2]


def test_plot(tmp_path, q02_runs):
    path = plot_observer_study([q02_runs[False], q02_runs[True]], tmp_path / "fig23.png")
    assert path.exists() and path.stat().st_size > 10_000
