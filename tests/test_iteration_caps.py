"""Iteration caps flag their results, never pass silently (issue 17, item 5): each search or
solver of the dribbling cycle theory and the stiffness adaptation, driven into its cap."""
import math

import numpy as np
import pytest

import systems.dribbling.cycle.analytic as analytic
from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle import poincare_eigenvalues
from systems.dribbling.cycle.analytic import CONDITIONS, VALID, cycle_grid, solve_cycles
from systems.dribbling.hand import HandParams
from systems.dribbling.observer1d import _flight_step
from systems.elastic.stiffness_adaptation import GoldenSectionSearch

FIG11 = HandParams(A=0.17, z0=0.6, T=0.52, p=0.8)
CODE = {name: k for k, (name, _) in CONDITIONS.items()}


def test_poincare_newton_at_its_cap_is_flagged_or_refused():
    ball = BallParams(K_H=200.0)
    ref = poincare_eigenvalues(ball, FIG11)
    assert ref.found and not ref.capped and ref.residual < 1e-9
    # one Newton step from a start 2 cm off the orbit cannot reach 1e-7: refused, the cap named
    x0 = ref.fixed_point + np.array([0.02, 0.0])
    one = poincare_eigenvalues(ball, FIG11, initial_state=x0, initial_time=ref.section_time, max_iterations=1)
    assert not one.found and "iteration cap (1)" in one.reason
    # a tolerance below round-off: Newton runs to its cap; the orbit is kept (residual < 1e-7) but flagged
    tight = poincare_eigenvalues(ball, FIG11, initial_state=ref.fixed_point, initial_time=ref.section_time,
                                 tol=1e-300, max_iterations=3)
    assert tight.found and tight.capped and tight.iterations == 3 and "iteration cap (3)" in tight.reason
    assert tight.spectral_radius == pytest.approx(ref.spectral_radius, abs=1e-6)


def test_an_unstable_orbit_from_the_exhausted_search_says_so():
    """K_H = 500 N/m, A = 0.33 m, T = 0.34 s: the Poincare search finds a dribbling orbit but no
    attracting one (|lambda| = 1.87); the default search ends at its caps and says it."""
    res = poincare_eigenvalues(BallParams(K_H=500.0), HandParams(A=0.33, z0=0.6, T=0.34, p=0.8))
    assert res.found and res.spectral_radius > 1.0
    assert "no attracting orbit found: the search ended at its caps" in res.reason


def _grid():
    A, T = np.meshgrid(np.linspace(0.05, 0.35, 12), np.linspace(0.3, 0.6, 12))
    return cycle_grid(BallParams(K_H=200.0), HandParams(z0=0.6, p=0.8), A=A, T=T)


def test_analytic_newton_at_its_cap_is_a_named_condition(monkeypatch):
    """With the cap lowered step by step, Newton stops at points whose residual is between its
    tolerance 1e-10 and 1e-7 (accepted as cycles before): they are "newton_cap", never valid,
    and every valid point has converged."""
    (_, _, _, code, _), _ = solve_cycles(_grid(), "exact")
    assert (code == VALID).sum() > 20 and not np.any(code == CODE["newton_cap"])
    seen = 0
    for cap in range(2, 12):
        monkeypatch.setattr(analytic, "_NEWTON_ITERATIONS", cap)
        (_, _, m, c, _), _ = solve_cycles(_grid(), "exact")
        F = np.abs(m["F1"]) + np.abs(m["F2"])
        assert np.all(F[c == VALID] < 1e-10)
        seen += int(np.sum(c == CODE["newton_cap"]))
    assert seen > 0


def test_exact_onset_search_at_its_cap_is_a_named_condition(monkeypatch):
    (_, _, m, code, _), _ = solve_cycles(_grid(), "exact")
    valid = code == VALID
    assert np.all(np.abs(m["onset_gap"][valid]) <= 1e-9)       # converged onsets: the gap is closed
    monkeypatch.setattr(analytic, "_ONSET_ITERATIONS", 1)       # one step from the parabola root
    (_, _, m1, code1, _), _ = solve_cycles(_grid(), "exact")
    assert np.any(code1 == CODE["onset_not_converged"])
    assert np.all(np.abs(m1["onset_gap"][code1 == VALID]) <= 1e-9)


def test_golden_section_result_at_an_end_of_the_interval_is_a_bound():
    for f, end in ((lambda s: s, "lo"), (lambda s: -s, "hi"), (lambda s: (s - 6.3) ** 2, None)):
        search = GoldenSectionSearch(0.0, 10.0, tol=0.5)
        assert search.bound(0.0, 10.0) is None           # running: no verdict yet
        n = 0
        while not search.done:
            search.report(f(search.propose()))
            n += 1
        # no cap: ceil(log(0.5 / 10) / log(0.618)) + 1 evaluations at most
        assert n <= math.ceil(math.log(0.05) / math.log(0.618)) + 1
        assert search.bound(0.0, 10.0) == end
        if end == "lo":
            assert search.propose() < 0.5
        elif end == "hi":
            assert search.propose() > 9.5


def test_observer_flight_step_takes_every_bounce_of_the_zeno_tail():
    """A 1 mm/s Zeno threshold lowered to 1e-9 m/s: a 0.05 m/s bounce makes dozens of impacts
    within 50 ms (the old loop stopped after 8 and returned the state at the 8th impact)."""
    ball = BallParams(v_rest=1e-9)
    g, r, e = ball.g, ball.r_B, ball.COR
    v0, h = 0.05, 0.05
    # independent route: the impact times of (3) from the geometric series, then free flight
    t, v = 0.0, v0
    while t + 2 * v / g <= h:
        t, v = t + 2 * v / g, e * v
    tau = h - t
    z_ref, v_ref = r + v * tau - 0.5 * g * tau * tau, v - g * tau
    z, vz = _flight_step(ball, r, v0, h)
    assert z == pytest.approx(z_ref, abs=1e-12) and vz == pytest.approx(v_ref, abs=1e-9)
    zeno = 2 * v0 / (g * (1 - e))                     # all bounces end within a longer step: at rest
    assert _flight_step(ball, r, v0, 1.01 * zeno) == (r, 0.0)
