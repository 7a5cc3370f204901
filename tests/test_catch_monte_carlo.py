"""Monte-Carlo success rates (Table III), relative 1-D route."""
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from diagrams.catching.monte_carlo import (
    MOTIONS,
    SETS,
    Uncertainty,
    _trial,
    perturbed_initial_state,
    predicted_zeno_time,
    relative_events,
    run_success_rates,
    table_iii_markdown,
)
from systems.disturbances import AccelerationProfile


@pytest.fixture(scope="module")
def rates():
    return run_success_rates(trials=20, seed=0)


def test_theory_predicts_the_papers_grouping():
    """Z_max (27) < t_f (29) for the Corollary-2 sets a and e (f), > t_f for b, c (and d, which
    the 5 mm box rescues by Corollary 1)."""
    for name in ("a", "e", "f"):
        assert predicted_zeno_time(name) < MOTIONS[SETS[name]["motion"]]["t_f"]
    for name in ("b", "c", "d"):
        assert predicted_zeno_time(name) > MOTIONS[SETS[name]["motion"]]["t_f"]


def test_success_ordering_follows_the_theory(rates):
    s = {k: v["successes"] for k, v in rates.items()}
    assert s["a"] > s["b"] and s["a"] > s["c"]          # Corollary 2 vs long Zeno time / velocity matching
    assert s["d"] > s["b"]                              # Corollary 1: a 5 mm box rescues set b
    assert s["e"] >= s["a"] and s["e"] == rates["e"]["trials"]
    assert "| e |" in table_iii_markdown(rates)


def test_reproducible_and_executor_independent(rates):
    again = run_success_rates(sets=("b", "c"), trials=20, seed=0)
    with ProcessPoolExecutor(2) as ex:
        par = run_success_rates(sets=("b", "c"), trials=20, seed=0, executor=ex)
    for name in ("b", "c"):
        assert [r["success"] for r in again[name]["results"]] == [r["success"] for r in par[name]["results"]]
    other = run_success_rates(sets=("b",), trials=20, seed=1)
    assert [r["h0"] for r in other["b"]["results"]] != [r["h0"] for r in again["b"]["results"]]


def test_release_uncertainty_mapping():
    np.testing.assert_allclose(perturbed_initial_state((0.02, -0.46), 0.0, 0.0), (0.02, -0.46), atol=1e-12)
    h, nu = perturbed_initial_state((0.02, -0.46), 0.0, 0.01)  # faster throw: the ball is further along
    assert h < 0.02 and nu < -0.46


def test_event_route_matches_the_drake_diagram():
    """Two independent integrations of the same draws: the closed-form event-driven route and
    the RelativeBouncingBall diagram (error-controlled RK3 with witness functions)."""
    unc = Uncertainty()
    for name in SETS:
        for seed in range(4):
            a, b = _trial((name, seed, unc, "events")), _trial((name, seed, unc, "drake"))
            assert a["success"] == b["success"]
            assert (a["zeno_time"] is None) == (b["zeno_time"] is None)
            if a["zeno_time"] is not None:
                assert a["zeno_time"] == pytest.approx(b["zeno_time"], abs=1e-6)
            # exact apex >= the diagram's 2 ms samples of h, and close to them
            assert b["h_peak_after_tf"] - 1e-9 <= a["h_peak_after_tf"] <= b["h_peak_after_tf"] + 2e-4


def test_event_route_constant_acceleration_closed_form():
    """gamma constant (band 0): first landing at t1 = (nu0 + sqrt(nu0^2 + 2 gamma h0)) / gamma
    with speed sqrt(nu0^2 + 2 gamma h0), then the geometric series: Z = t1 + 2 rho v1 /
    (gamma (1 - rho))."""
    g, rho, h0, nu0 = 30.0, 0.35, 0.02, -0.4
    prof = AccelerationProfile(g, 0.0, 5.0, (50.0, 90.0, 130.0), (0.1, 0.2, 0.3))
    z, _ = relative_events(h0, nu0, rho, prof, t_end=5.0)
    v1 = np.sqrt(nu0**2 + 2 * g * h0)
    assert z == pytest.approx((nu0 + v1) / g + 2 * rho * v1 / (g * (1 - rho)), rel=1e-9)
    with pytest.raises(ValueError, match="gamma_min"):
        relative_events(h0, nu0, rho, AccelerationProfile(5.0, 6.0, 1.0, (50.0,), (0.0,)))


@pytest.mark.parametrize("kw,exc", [(dict(route="fast"), ValueError),
                                    (dict(sets=("z",)), ValueError), (dict(trials=0), ValueError),
                                    (dict(engine="scipy"), ValueError)])
def test_bad_input(kw, exc):
    with pytest.raises(exc):
        run_success_rates(**kw)


@pytest.mark.slow
def test_full_route_reproducible_and_nominal_catch_succeeds():
    """The full diagram per trial (throw, flight, catch under U1 and U3): the same seed gives
    the same outcomes and final ball positions; without perturbation the set-e catch succeeds."""
    from diagrams.catching.monte_carlo import full_route_plan, full_route_wall_height
    from diagrams.catching.throw_and_catch import run_throw_and_catch

    a = run_success_rates(sets=("e",), trials=2, route="full", seed=3)
    b = run_success_rates(sets=("e",), trials=2, route="full", seed=3)
    assert [r["ball_in_box"] for r in a["e"]["results"]] == [r["ball_in_box"] for r in b["e"]["results"]]
    assert [r["success"] for r in a["e"]["results"]] == [r["success"] for r in b["e"]["results"]]
    assert len({r["d_speed"] for r in a["e"]["results"]}) == 2
    nominal = run_throw_and_catch(plan=full_route_plan("e"), wall_height=full_route_wall_height("e"))
    assert nominal.success and nominal.failure is None and nominal.reason is None
    # the cached plan is handed out as a copy: writing into one changes no later trial
    mine = full_route_plan("e")
    mine.p3.q[:] = 0.0
    mine.catcher_desired.shiftRight(0.05)
    c = run_success_rates(sets=("e",), trials=1, route="full", seed=3)     # the first of the two seeds
    assert c["e"]["results"][0]["ball_in_box"] == a["e"]["results"][0]["ball_in_box"]
    assert [r["failure"] for r in a["e"]["results"]] == [None if r["success"] else "ball_lost" for r in a["e"]["results"]]


@pytest.mark.parametrize("name,seed", [("b", 10), ("c", 51), ("f", 176)])
def test_event_search_closes_its_bracket(name, seed):
    """Trials whose landing or apex search used to wander: near the root the value is rounding
    noise and Newton steps stayed inside a 1e-13 s bracket until the old cap (100 steps) ended the
    search silently. The safeguarded search bisects and closes the bracket; the trial agrees with
    the Drake diagram."""
    unc = Uncertainty()
    a, b = _trial((name, seed, unc, "events")), _trial((name, seed, unc, "drake"))
    assert a["success"] == b["success"] and a["failure"] == b["failure"]
    if a["zeno_time"] is not None:
        assert a["zeno_time"] == pytest.approx(b["zeno_time"], abs=1e-6)


def test_an_event_search_at_its_cap_raises():
    from diagrams.catching.monte_carlo import EventSearchError, _root

    assert _root(lambda x: (0.3 - x, -1.0), 0.0, 1.0) == pytest.approx(0.3, abs=1e-14)
    with pytest.raises(EventSearchError, match="did not converge"):
        _root(lambda x: (0.3 - x, -1.0), 0.0, 1.0, tol=0.0)


def test_failures_are_named_and_counted(rates):
    from systems.common.failures import BALL_LOST, CATCHING

    for r in rates.values():
        assert set(r["failures"]) == {"ok", *CATCHING}
        assert r["failures"][BALL_LOST] == r["trials"] - r["successes"]
        assert all((t["failure"] is None) == t["success"] for t in r["results"])
    assert "lost" in table_iii_markdown(rates)
