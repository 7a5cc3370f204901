"""ExactBall1D and its closed-form flow (systems/dribbling/exact_flow.py), eqs. (1)-(3) with the
hand (21)-(23): cross-checks against HybridBall1D integrated tightly on the same hand, against
the repaired contact solution (31) of the analytic cycle, and the 1 kHz system against the
event-to-event flow."""
import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams, BallPhase, add_ball_and_hand
from systems.dribbling.cycle import analytic_cycle
from systems.dribbling.exact_ball1d import ExactBall1D
from systems.dribbling.exact_flow import CONTACT_END, CONTACT_START, FLOOR_IMPACT, BallFlow, EventSearchError
from systems.dribbling.hand import HandParams, hand_state

FIG11 = HandParams(A=0.17, z0=0.6, T=0.52)
FIG20 = HandParams(A=0.17, z0=0.6, T=0.52, ramp_duration=0.5, z_start=0.6)


def _hybrid(ball, hand, x0, ts, accuracy=1e-12):
    """HybridBall1D (both witnesses on) on the HandTrajectory of ``hand``: states at ``ts``
    and the floor-impact times from its discrete state."""
    b = DiagramBuilder()
    bs, _ = add_ball_and_hand(b, ball, hand)
    d = b.Build()
    sim = make_simulator(d, accuracy=accuracy, integration_scheme="runge_kutta5", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    bctx = bs.GetMyMutableContextFromRoot(ctx)
    bs.set_ball_state(bctx, *x0)
    sim.Initialize()
    out, impacts = [], []
    for t in ts:
        sim.AdvanceTo(t)
        out.append(bs.ball_state(bctx))
        _, n, t_imp = bs.floor_events(bctx)
        if n > len(impacts):
            impacts.append(t_imp)
    return np.array(out), np.array(impacts)


def _stepped(flow, x0, ts):
    """The flow sampled at ``ts`` (one advance per sample, as ExactBall1D does) with all events."""
    t, (z, v) = 0.0, x0
    phase = flow.phase_of(t, z, v)
    out, events = [], []
    for tk in ts:
        z, v, phase, *_ = flow.advance(t, z, v, phase, tk - t, events)
        t = tk
        out.append((z, v))
    return np.array(out), events


@pytest.mark.parametrize("K_H, hand", [
    (200.0, FIG20),                                        # the Fig. 20 hand, quintic ramp-in
    (500.0, FIG11),
    (0.6 * FIG11.omega1 ** 2, FIG11),                      # resonance c = w1 of the slow half-wave
    (2000.0, HandParams(A=0.12, z0=0.55, T=0.4, p=0.7)),
])
def test_flow_matches_hybrid_ball_on_the_same_hand(K_H, hand):
    """States every 1 ms over 3 s, bounce times and apex heights agree with HybridBall1D
    integrated at accuracy 1e-12 (both witnesses localised) to 5e-8 m, 1e-6 m/s and 1e-7 s."""
    ball = BallParams(K_H=K_H)
    flow = BallFlow(ball, hand)
    x0 = (0.45, 3.5)
    ts = np.arange(1, 3001) * 1e-3
    ex, events = _stepped(flow, x0, ts)
    ref, ref_impacts = _hybrid(ball, hand, x0, ts)
    assert np.max(np.abs(ex[:, 0] - ref[:, 0])) < 5e-8
    assert np.max(np.abs(ex[:, 1] - ref[:, 1])) < 1e-6
    impacts = np.array([t for t, k in events if k == FLOOR_IMPACT])
    assert impacts.size == ref_impacts.size >= 4
    np.testing.assert_allclose(impacts, ref_impacts, atol=1e-7)
    kinds = [k for _, k in events]
    assert CONTACT_START in kinds and CONTACT_END in kinds
    # apex heights z + zdot^2 / (2 g) of each rebound, from the first sample after the impact
    # (free flight: no contact between the impact and that sample)
    contact_starts = np.array([t for t, kind in events if kind == CONTACT_START])
    for t_imp in impacts:
        k = int(np.searchsorted(ts, t_imp))
        if k < ts.size and not np.any((contact_starts > t_imp) & (contact_starts <= ts[k])):
            apex_ex = ex[k, 0] + ex[k, 1] ** 2 / (2 * ball.g)
            apex_ref = ref[k, 0] + ref[k, 1] ** 2 / (2 * ball.g)
            assert apex_ex == pytest.approx(apex_ref, abs=1e-7)


def test_event_to_event_flow_equals_the_1khz_stepping():
    """One advance over 3 s and 3000 advances of 1 ms give the same state and events to round-off."""
    ball, x0 = BallParams(K_H=200.0), (0.45, 3.5)
    flow = BallFlow(ball, FIG20)
    stepped, ev_s = _stepped(flow, x0, np.arange(1, 3001) * 1e-3)
    ev_1 = []
    z, v, *_ = flow.advance(0.0, *x0, flow.phase_of(0.0, *x0), 3.0, ev_1)
    assert abs(z - stepped[-1, 0]) < 1e-12 and abs(v - stepped[-1, 1]) < 1e-11
    assert [k for _, k in ev_1] == [k for _, k in ev_s]
    np.testing.assert_allclose([t for t, _ in ev_1], [t for t, _ in ev_s], atol=1e-12)


def test_contact_phase_equals_the_closed_form_31_of_the_analytic_cycle():
    """From state III (contact start) of the exact-onset analytic cycle the flow follows (31)
    and leaves the hand at the cycle's separation, one period after it, in state I."""
    ball = BallParams(K_H=200.0)
    c = analytic_cycle(ball, FIG11, onset="exact")
    flow = BallFlow(ball, FIG11)
    t3 = c.t_separation + c.t3
    tt = np.linspace(c.t3, c.T, 9)[1:-1]
    for s in tt:
        z, v, phase, *_ = flow.advance(t3, *c.z_BIII, BallPhase.HAND_CONTACT, s - c.t3)
        zc, vc = c.ball_state(s)
        assert phase == BallPhase.HAND_CONTACT
        assert z == pytest.approx(float(zc), abs=1e-12) and v == pytest.approx(float(vc), abs=1e-11)
    ev = []
    z, v, *_ = flow.advance(t3, *c.z_BIII, BallPhase.HAND_CONTACT, c.T - c.t3 + 1e-3, ev)
    assert ev[0][1] == CONTACT_END and ev[0][0] == pytest.approx(c.t_separation + c.T, abs=1e-12)


def test_flight_parabola_impact_law_and_zeno_rest():
    """A ball dropped below a hand it never reaches: impacts at the closed-form times of (1),
    (3), then RESTING at the first impact slower than v_rest (as HybridBall1D)."""
    ball = BallParams()
    flow = BallFlow(ball, HandParams(z0=3.0))
    h = 1.0
    ev = []
    z, v, phase, n, t_last, n_con = flow.advance(0.0, h, 0.0, BallPhase.FREE_FLIGHT, 10.0, ev)
    v_k, t_k, expected = math.sqrt(2 * ball.g * (h - ball.r_B)), math.sqrt(2 * (h - ball.r_B) / ball.g), []
    while v_k >= ball.v_rest:
        expected.append(t_k)
        v_k *= ball.COR
        t_k += 2 * v_k / ball.g
    expected.append(t_k)
    impacts = [t for t, k in ev if k in (FLOOR_IMPACT, "rest")]
    np.testing.assert_allclose(impacts, expected, rtol=1e-12)
    assert (z, v, phase, n_con) == (ball.r_B, 0.0, BallPhase.RESTING, 0) and n == len(expected)


def test_exact_ball_system_outputs_the_flow_at_its_samples():
    ball = BallParams(K_H=200.0)
    sys_ = ExactBall1D(ball, FIG20)
    assert sys_.num_input_ports() == 0
    assert [sys_.get_output_port(i).get_name() for i in range(3)] == ["ball_state", "contact_force", "phase"]
    assert sys_.num_continuous_states() == 0
    b = DiagramBuilder()
    bs = b.AddSystem(sys_)
    logs = [LogVectorOutput(bs.get_output_port(i), b, 1e-3) for i in range(3)]
    d = b.Build()
    sim = make_simulator(d)
    ctx = sim.get_mutable_context()
    bctx = bs.GetMyMutableContextFromRoot(ctx)
    bs.set_ball_state(bctx, 0.45, 3.5)
    sim.Initialize()
    sim.AdvanceTo(2.0)
    t = logs[0].FindLog(ctx).sample_times()
    ref, _ = _stepped(BallFlow(ball, FIG20), (0.45, 3.5), t[1:])
    x = logs[0].FindLog(ctx).data()
    np.testing.assert_allclose(x[:, 1:].T, ref, atol=1e-14)
    z_hand = hand_state(FIG20, t)[0]
    d_comp = x[0] + ball.r_B - z_hand
    np.testing.assert_allclose(logs[1].FindLog(ctx).data()[0], np.where(d_comp > 0, -ball.K_H * d_comp, 0.0),
                               atol=1e-9)
    phase = logs[2].FindLog(ctx).data()[0]
    assert set(np.unique(phase)) == {BallPhase.FREE_FLIGHT, BallPhase.HAND_CONTACT}
    np.testing.assert_array_equal(phase == BallPhase.HAND_CONTACT, d_comp > 0)
    resting, n, _ = bs.floor_events(bctx)
    assert not resting and n >= 3


def test_fig20_diagram_exact_and_hybrid_balls_agree():
    """The Fig. 20 run with either ball: the same bounce and contact times (the hybrid ball at
    its default accuracy 1e-6, without the contact witness, to 2e-6 s), heights to 5e-6 m and
    observer estimates to 2e-5 m."""
    kw = dict(Dribble1DofScenario().simulate_kwargs(), duration=3.0)
    ex = simulate_dribbling_1dof(**kw)
    hy = simulate_dribbling_1dof(**dict(kw, ball_model="hybrid"))
    assert ex.metadata["ball_model"] == "exact" and hy.metadata["ball_model"] == "hybrid"
    assert ex.n_floor_impacts == hy.n_floor_impacts >= 5
    np.testing.assert_allclose(ex.floor_impact_times, hy.floor_impact_times, atol=2e-6)
    np.testing.assert_allclose(ex.contact_start_times, hy.contact_start_times, atol=2e-6)
    np.testing.assert_allclose(ex.contact_end_times, hy.contact_end_times, atol=2e-6)
    np.testing.assert_allclose(ex.z_ball, hy.z_ball, atol=5e-6)
    np.testing.assert_allclose(ex.z_hat, hy.z_hat, atol=2e-5)


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="period"):
        ExactBall1D(BallParams(), FIG11, period=0.0)
    with pytest.raises(ValueError, match="hand must be a HandParams"):
        ExactBall1D(BallParams(), hand=None)
    sys_ = ExactBall1D()
    with pytest.raises(ValueError, match="below the floor"):
        sys_.set_ball_state(sys_.CreateDefaultContext(), 0.0, 0.0)
    with pytest.raises(ValueError, match="ball_model"):
        simulate_dribbling_1dof(duration=0.1, ball_initial_state=(0.5, 0.0), ball_model="nope")
    with pytest.raises(ValueError, match="log_period"):
        simulate_dribbling_1dof(duration=0.1, ball_initial_state=(0.5, 0.0), log_period=3e-4)


# ---- iteration caps of the event searches (issue 17, item 5) ----------------------------------
def _grazing_start(ball, hand, a, lead):
    """A free flight that touches the hand tangentially at t* (same height and velocity) with
    the gap's second derivative 2 a there (a > 0: the ball only grazes), started ``lead`` s
    before t* on the slow half-wave (rising, decelerating hand)."""
    w, A = hand.omega1, hand.A
    t_star = hand.t0 + math.asin((ball.g - 2.0 * a) / (A * w * w)) / w
    z_h = hand.z0 + A * math.sin(w * (t_star - hand.t0))
    v_h = A * w * math.cos(w * (t_star - hand.t0))
    z_star = z_h - ball.r_B
    return t_star, t_star - lead, z_star - v_h * lead - 0.5 * ball.g * lead ** 2, v_h + ball.g * lead


@pytest.mark.parametrize("a, search", [(1e-3, CONTACT_START), (0.1, CONTACT_END)])
def test_grazing_touch_raises_instead_of_guessing_an_event(a, search):
    """A flight tangent to the hand (gap curvature 2a much below the search's bound |B| w^2 - g)
    makes conservative advancement creep geometrically: the search stops at its cap, before the
    tangency (a = 1e-3: ahead of the contact start) or on it (a = 0.1: the contact it entered does
    not end within the cap). It raises EventSearchError with the state it reached, which lies on
    the flight parabola within 1e-5 s of the tangency; no event is reported."""
    ball, hand = BallParams(K_H=500.0), HandParams(A=0.3, z0=0.6, T=0.52)
    flow = BallFlow(ball, hand)
    t_star, t, z, v = _grazing_start(ball, hand, a, 0.05)
    assert flow.gap(t, z) < -1e-3                                  # in flight, clear of the hand
    events = []
    with pytest.raises(EventSearchError) as err:
        flow.advance(t, z, v, flow.phase_of(t, z, v), 0.1, events)
    e = err.value
    assert e.search == search and e.iterations == 200 and abs(e.t - t_star) < 1e-5
    assert abs(e.distance) < 1e-12                                 # creeping along the tangency
    s = e.t - t
    assert e.z == pytest.approx(z + v * s - 0.5 * ball.g * s * s, abs=1e-12)
    assert e.zdot == pytest.approx(v - ball.g * s, abs=1e-9)
    assert search in str(e) and "no event is reported" in str(e)
    assert [k for _, k in events] == ([] if search == CONTACT_START else [CONTACT_START])


def test_a_stiff_contact_is_not_ended_by_the_iteration_cap():
    """At K_H = 1e5 N/m the contact search's bound of the compression (its amplitude) decides the
    step: with the ball's height above the hand's centre as the bound (1e5 times too loose) the
    search ran into its cap and reported a contact end with the ball 5.7e-5 m deep in the hand
    (and a contact start at the same instant). Every contact end is where the compression is 0,
    every contact start too, and contact and flight alternate."""
    ball, hand = BallParams(K_H=1e5), HandParams(A=0.4, z0=0.6, T=0.3375, p=0.8)
    flow = BallFlow(ball, hand)
    t0, x0 = 2.19376389854113, (0.8485331819496479, -1.79597159663966)
    assert flow.gap(t0, x0[0]) > 5e-6                        # in the hand
    events = []
    z, v, phase, *_ = flow.advance(t0, *x0, BallPhase.HAND_CONTACT, hand.T, events)
    kinds = [k for _, k in events if k != FLOOR_IMPACT]
    assert kinds[0] == CONTACT_END and len(kinds) >= 6
    assert all(a != b for a, b in zip(kinds[:-1], kinds[1:]))     # contact and flight alternate
    for t_ev, kind in events:
        if kind in (CONTACT_START, CONTACT_END):
            ze, ve, *_ = flow.advance(t0, *x0, BallPhase.HAND_CONTACT, t_ev - t0)
            assert abs(flow.gap(t_ev, ze)) < 1e-10
            rate = ve - flow.hand_zdot(t_ev)                       # d' > 0 entering, < 0 leaving
            assert (rate > 0) if kind == CONTACT_START else (rate < 0)


def test_callers_handle_the_iteration_cap(monkeypatch):
    """With a cap of 1 step every search that needs more stops: ExactBall1D's simulation stops with
    EventSearchError (not with a guessed event); the Poincare search drops every start and scan
    seed that meets it and returns found=False with the reason, without raising."""
    import systems.dribbling.exact_flow as ef
    from systems.dribbling.cycle import poincare_eigenvalues

    monkeypatch.setattr(ef, "_MAX_ITER", 1)
    ball = BallParams(K_H=200.0)
    sys_ = ExactBall1D(ball, FIG11)
    b = DiagramBuilder()
    b.AddSystem(sys_)
    sim = make_simulator(b.Build())
    sys_.set_ball_state(sys_.GetMyMutableContextFromRoot(sim.get_mutable_context()), 0.45, 3.5)
    with pytest.raises(EventSearchError):
        sim.AdvanceTo(1.0)
    res = poincare_eigenvalues(ball, FIG11, scan_speeds=2, scan_phases=2)
    assert not res.found and "iteration cap" in res.reason


def test_phase_from_the_state_and_a_contact_that_starts_by_leaving():
    """The phase of a state is contact exactly when the compression d = z_B + r_B - z(t) is
    positive; a contact phase that starts on the hand's surface with the ball moving away from it
    ends at once (CONTACT_END within 1e-12 s) and the ball follows the flight parabola (1)."""
    ball = BallParams(K_H=500.0)
    flow = BallFlow(ball, FIG11)
    t = 0.13
    z_s, v_h = flow.hand_z(t) - ball.r_B, flow.hand_zdot(t)
    assert flow.phase_of(t, z_s + 1e-9, 0.0) == BallPhase.HAND_CONTACT
    assert flow.phase_of(t, z_s - 1e-9, 0.0) == BallPhase.FREE_FLIGHT
    assert flow.phase_of(t, z_s + 0.5, 0.0) == BallPhase.HAND_CONTACT      # deep in the hand: still contact
    events = []
    v0 = v_h - 0.3                                    # 0.3 m/s away from the hand (downwards)
    s = 0.01
    z, v, phase, *_ = flow.advance(t, z_s, v0, BallPhase.HAND_CONTACT, s, events)
    assert events[0][1] == CONTACT_END and abs(events[0][0] - t) < 1e-12
    assert phase == BallPhase.FREE_FLIGHT and CONTACT_START not in [k for _, k in events]
    assert z == pytest.approx(z_s + v0 * s - 0.5 * ball.g * s * s, abs=1e-12)
    assert v == pytest.approx(v0 - ball.g * s, abs=1e-12)
