"""The 1-DoF dribbling diagram and runner (Fig. 20): dribbling, observer, energy, bad input."""
import numpy as np
import pytest

from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
from systems.common.simulation import SimulatorSettings
from systems.dribbling.ball1d import BallParams, BallPhase
from systems.dribbling.cycle import analytic_cycle, energy_terms
from systems.dribbling.hand import HandParams
from systems.dribbling.observer1d import ObserverGains

FIG20 = Dribble1DofScenario()


@pytest.fixture(scope="module")
def fig20():
    return simulate_dribbling_1dof(**FIG20.simulate_kwargs())


def test_fig20_dribbles_and_events_are_consistent(fig20):
    r = fig20
    assert not r.came_to_rest
    T = FIG20.hand.T
    # After the transient: one floor impact and one contact per hand period.
    late = r.floor_impact_times[r.floor_impact_times > 2.0]
    np.testing.assert_allclose(np.diff(late), T, atol=0.03)
    assert len(r.floor_impact_times) == r.n_floor_impacts
    # Contact intervals alternate with impacts and match the logged phase.
    for s, e in zip(r.contact_start_times, r.contact_end_times):
        assert e > s
        mid = np.searchsorted(r.t, 0.5 * (s + e))
        assert r.phase[mid] == BallPhase.HAND_CONTACT
    # Impact times: the sample before each impact predicts it exactly (free flight).
    pr = FIG20.ball
    for ti in r.floor_impact_times:
        k = np.searchsorted(r.t, ti) - 1
        assert r.z_ball[k] - pr.r_B < 4.0 * 1e-3 * 5.0


def test_observer_converges_in_first_contact_then_tracks(fig20):
    r = fig20
    s0, e0 = r.contact_start_times[0], r.contact_end_times[0]
    err_v = np.abs(r.zdot_hat - r.zdot_ball)
    err_z = np.abs(r.z_hat - r.z_ball)
    assert err_v[0] == pytest.approx(2.5)
    # Within the first contact the estimate becomes exact to 1e-6 (finite-time convergence).
    in_first = (r.t > s0) & (r.t < e0)
    conv = np.where(in_first & (err_v < 1e-6) & (err_z < 1e-7))[0]
    assert conv.size > 0
    t_conv = r.t[conv[0]]
    gains = ObserverGains.design(FIG20.ball)
    assert t_conv - s0 <= gains.convergence_time(FIG20.ball, 0.05, 3.0) + 2e-3
    # Afterwards it tracks: flight prediction plus re-convergence in every contact. The only
    # visible errors are one-sample transients where contact starts between two samples
    # (measured max 0.053 m/s, decaying within the contact).
    after = r.t > e0
    assert err_z[after].max() < 2e-4
    assert err_v[after].max() < 0.1
    assert np.mean(err_v[after] > 0.01) < 0.02
    for s, e in zip(r.contact_start_times[1:], r.contact_end_times[1:]):
        k = np.searchsorted(r.t, e) - 2
        assert err_v[k] < 1e-6 and err_z[k] < 1e-7


def test_limit_cycle_energy_balance():
    """(46): E_B + E_S - E_0 = W_S between impacts; over one period of the limit cycle the
    work of the hand equals the impact loss m v^2 (1 - COR^2) / 2."""
    ball = BallParams(K_H=200.0)
    hand = HandParams()
    cyc = analytic_cycle(ball, hand, onset="exact")
    # Simulate from the separation state of the (approximate) analytic cycle for several periods.
    r = simulate_dribbling_1dof(ball=ball, hand=hand.with_(t0=-cyc.t_separation), duration=12 * hand.T,
                                ball_initial_state=cyc.z_BI, log_period=1e-4,
                                simulator_config=SimulatorSettings(accuracy=1e-9, max_step_size=1e-3))
    k0 = np.searchsorted(r.t, 10 * hand.T)
    k1 = np.searchsorted(r.t, 11 * hand.T)
    e = energy_terms(ball, r.t[k0:k1 + 1], r.z_ball[k0:k1 + 1], r.zdot_ball[k0:k1 + 1],
                     r.z_hand[k0:k1 + 1], r.zdot_hand[k0:k1 + 1])
    imp = r.floor_impact_times[(r.floor_impact_times > r.t[k0]) & (r.floor_impact_times < r.t[k1])]
    assert imp.size == 1
    # Before the impact (46) holds to quadrature accuracy.
    ki = np.searchsorted(r.t[k0:k1 + 1], imp[0]) - 1
    bal = e["E_total"][:ki] - e["E_total"][0] - e["W_S"][:ki]
    assert np.max(np.abs(bal)) < 1e-5
    # Over the period: W_S = impact loss (the cycle is periodic).
    v_minus = -np.sqrt(cyc.z_BI[1] ** 2 + 2 * ball.g * (cyc.z_BI[0] - ball.r_B))
    loss = 0.5 * ball.m_B * v_minus**2 * (1 - ball.COR**2)
    assert e["W_S"][-1] == pytest.approx(loss, rel=2e-3)
    assert e["E_total"][-1] == pytest.approx(e["E_total"][0], abs=2e-3)


def test_hand_that_never_reaches_the_ball_is_not_an_error():
    r = simulate_dribbling_1dof(hand=HandParams(z0=3.0), duration=6.0, ball_initial_state=(1.0, 0.0))
    assert r.came_to_rest and np.isfinite(r.rest_time)
    assert r.z_ball.min() >= BallParams().r_B - 1e-9
    assert r.z_ball[-1] == BallParams().r_B and r.phase[-1] == BallPhase.RESTING
    assert r.contact_start_times.size == 0


def test_noise_is_seeded():
    """Same seed, same numbers. With force noise the equivalent value needs the low-pass
    filter (tau_eq = 20 ms here; without it the 1/h velocity estimate amplifies the noise)."""
    gains = ObserverGains.design(FIG20.ball, tau_eq=0.02)
    kw = dict(FIG20.simulate_kwargs(), duration=1.5, force_noise_std=0.05, gains=gains)
    a = simulate_dribbling_1dof(**dict(kw, seed=3))
    b = simulate_dribbling_1dof(**dict(kw, seed=3))
    c = simulate_dribbling_1dof(**dict(kw, seed=4))
    np.testing.assert_array_equal(a.measured_force, b.measured_force)
    assert not np.array_equal(a.measured_force, c.measured_force)
    noise = a.measured_force + a.contact_force
    assert 0.03 < np.std(noise) < 0.07
    # The noisy observer still tracks (position error bounded by a few noise levels / K_H).
    after = a.t > a.contact_end_times[0]
    assert np.max(np.abs(a.z_hat - a.z_ball)[after]) < 6e-3


@pytest.mark.parametrize("kw,match", [
    (dict(duration=0.0), "duration"),
    (dict(duration=-1.0), "duration"),
    (dict(ball_initial_state=(0.05, 0.0)), "below the floor"),
    (dict(ball_initial_state=(np.nan, 0.0)), "ball_initial_state"),
    (dict(force_noise_std=-0.1), "force_noise_std"),
    (dict(seed=-1), "seed"),
])
def test_bad_input(kw, match):
    args = dict(duration=1.0, ball_initial_state=(0.4, 0.0))
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        simulate_dribbling_1dof(**args)


def test_save_roundtrip(tmp_path, fig20):
    p = fig20.save(tmp_path / "r.npz")
    d = np.load(p)
    np.testing.assert_array_equal(d["z_ball"], fig20.z_ball)
    assert int(d["n_floor_impacts"]) == fig20.n_floor_impacts
