"""Human-dribbling fit (Section V-B, Table II) on synthetic data from the Drake diagram."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams, add_ball_and_hand
from systems.dribbling.cycle import analytic_cycle, fit_hand_model
from systems.dribbling.hand import HandParams, periodic_hand_state

BALL = BallParams(K_H=200.0)
HAND = HandParams(A=0.17, z0=0.6, T=0.52, p=0.8)
RATE = 180.0  # Vicon rate of Section V-A


@pytest.fixture(scope="module")
def synthetic():
    """One segment 'from hand contact until next ground contact' sampled at 180 Hz from a
    simulation of the limit cycle; time measured from the preceding ground contact."""
    cyc = analytic_cycle(BALL, HAND, onset="exact")
    builder = DiagramBuilder()
    bs, _ = add_ball_and_hand(builder, BALL, HAND)
    log = LogVectorOutput(bs.GetOutputPort("ball_state"), builder, 1 / RATE)
    sim = make_simulator(builder.Build(), accuracy=1e-10)
    ctx = sim.get_mutable_context()
    ctx.SetTime(cyc.t_separation)
    bs.set_ball_state(bs.GetMyMutableContextFromRoot(ctx), *cyc.z_BI)
    sim.Initialize()
    sim.AdvanceTo(cyc.t_separation + 2 * HAND.T)
    L = log.FindLog(ctx)
    ta, z = L.sample_times(), L.data()[0]
    t_ground = cyc.t_separation + cyc.t2
    m = (ta >= cyc.t_separation + cyc.t3) & (ta < cyc.t_separation + HAND.T + cyc.t2)
    t0_rel = ((HAND.t0 - t_ground + HAND.T / 2) % HAND.T) - HAND.T / 2
    return ta[m] - t_ground, z[m], t0_rel


def test_two_parameter_fit_recovers_K_H_and_z0(synthetic):
    """Noisy data (1 mm, 48 samples): over 12 seeds the estimates were K_H = 197.3 +- 7.5 N/m
    and z0 = 0.6003 +- 0.0014 m; the test allows three standard deviations."""
    t, z, t0_rel = synthetic
    rng = np.random.default_rng(1)
    sigma = 0.001
    zn = z + rng.normal(0.0, sigma, z.size)
    r = fit_hand_model(t, zn, HAND.T, free=("K_H", "z0"), t0=t0_rel, p=0.8,
                       initial=dict(K_H=100.0, z0=0.75))
    assert r.success, r.status
    assert r.params["K_H"] == pytest.approx(BALL.K_H, abs=3 * 7.5)
    assert r.params["z0"] == pytest.approx(HAND.z0, abs=3 * 1.4e-3)
    assert r.params["A"] == pytest.approx(HAND.A, abs=5e-3)
    assert 0.4 * sigma**2 < r.mse < 1.5 * sigma**2  # residual at the noise level
    # Noise-free data: exact recovery (the fit's RK4 model and Drake agree to < 1e-6 m).
    r0 = fit_hand_model(t, z, HAND.T, free=("K_H", "z0"), t0=t0_rel, p=0.8, initial=dict(K_H=100.0, z0=0.75))
    assert r0.params["K_H"] == pytest.approx(BALL.K_H, rel=1e-3)
    assert r0.params["z0"] == pytest.approx(HAND.z0, abs=1e-4)
    assert r0.mse < 1e-11


def test_a_fit_that_ends_on_its_bound_says_so(synthetic):
    """K_H limited to [100, 150] N/m for data made at 200 N/m: the fit ends on 150 N/m and names
    K_H in ``at_bounds``; the free fit inside the Table II bounds has none."""
    t, z, t0_rel = synthetic
    r = fit_hand_model(t, z, HAND.T, free=("K_H", "z0"), t0=t0_rel, p=0.8, bounds=dict(K_H=(100.0, 150.0)),
                       initial=dict(K_H=120.0, z0=0.75))
    assert r.params["K_H"] == pytest.approx(150.0, abs=1e-4) and r.at_bounds == ("K_H",)
    free = fit_hand_model(t, z, HAND.T, free=("K_H", "z0"), t0=t0_rel, p=0.8, initial=dict(K_H=100.0, z0=0.75))
    assert free.success and free.at_bounds == ()


def test_four_parameter_fit_matches_trajectory_and_hand_arc(synthetic):
    """With t0 and p free the problem is nearly unidentifiable from one contact segment: the fit
    reproduces the ball to < 1e-8 m^2 but (K_H, z0, t0, p) move along a flat valley. What is
    identified is the hand motion during contact, checked here against the truth."""
    t, z, t0_rel = synthetic
    r = fit_hand_model(t, z, HAND.T, free=("K_H", "z0", "t0", "p"), bounds=dict(t0=(-0.26, 0.26)),
                       initial=dict(K_H=170.0, z0=0.62, t0=t0_rel + 0.01, p=0.78))
    assert r.success, r.status
    assert r.mse < 1e-8
    tc = np.linspace(t[0], t[0] + 0.1, 50)  # contact lasts about 0.15 s
    fitted = HandParams(A=r.params["A"], z0=r.params["z0"], T=HAND.T, p=r.params["p"], t0=r.params["t0"])
    true = HAND.with_(t0=t0_rel)
    diff = periodic_hand_state(fitted, tc)[0] - periodic_hand_state(true, tc)[0]
    assert np.max(np.abs(diff)) < 0.01


def test_failed_fit_reports_status_and_violated_constraints(synthetic):
    t, z, t0_rel = synthetic
    # z0 forced above the ball top at contact: the amplitude constraint A > 0 cannot hold.
    r = fit_hand_model(t, z, HAND.T, free=("K_H", "z0"), t0=t0_rel, bounds=dict(z0=(1.5, 1.6)),
                       initial=dict(z0=1.55))
    assert not r.success
    assert "A > 0" in " ".join(r.violated_constraints)
    assert r.status != "SolutionResult.kSolutionFound"


@pytest.mark.parametrize("kw,match", [
    (dict(free=("K_H", "A")), "free"),
    (dict(free=()), "free"),
    (dict(bounds=dict(K_H=(5.0, 1.0))), "bounds"),
    (dict(T=-1.0), "T"),
])
def test_bad_input(synthetic, kw, match):
    t, z, _ = synthetic
    args = dict(t=t, z_ball=z, T=HAND.T)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        fit_hand_model(**args)
