"""Cycle theory (24)-(49): analytic cycle vs Drake simulation, error map vs Poincare multipliers,
stability regions, inscribed circles, Table I columns, energy."""
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams, add_ball_and_hand
from systems.dribbling.cycle import (
    CONDITIONS,
    NoCycleError,
    StabilityRegion,
    analytic_cycle,
    cycle_energy,
    inscribed_circle,
    operating_point_table,
    parabola_fit,
    peak_power_curve,
    poincare_eigenvalues,
    stability_region,
)
from systems.dribbling.hand import HandParams

BALL = BallParams(K_H=200.0)
HAND = HandParams(A=0.17, z0=0.6, T=0.52)  # the Fig. 11 / Fig. 20 hand


def _simulate(ball, hand, t_start, x0, t_end, accuracy=1e-11):
    builder = DiagramBuilder()
    bs, _ = add_ball_and_hand(builder, ball, hand)
    d = builder.Build()
    sim = make_simulator(d, accuracy=accuracy)
    ctx = sim.get_mutable_context()
    ctx.SetTime(t_start)
    bctx = bs.GetMyMutableContextFromRoot(ctx)
    bs.set_ball_state(bctx, *x0)
    sim.Initialize()
    out = []
    for t in np.atleast_1d(t_end):
        sim.AdvanceTo(t)
        out.append(bctx.get_continuous_state_vector().CopyToVector())
    return np.array(out)


def test_parabola_fit_is_least_squares():
    """The residual of (27) is orthogonal to 1 and u^2 on the slow half-wave (normal equations)."""
    A, w = 0.17, np.pi / 0.416
    a_rel, b = parabola_fit(A, w)
    u = np.linspace(-np.pi / (2 * w), np.pi / (2 * w), 200001)
    res = a_rel + b * u**2 - A * np.cos(w * u)
    assert abs(np.trapezoid(res, u)) < 1e-11 and abs(np.trapezoid(res * u**2, u)) < 1e-12
    assert b < 0 and 0.9 * A < a_rel < 1.1 * A


@pytest.mark.parametrize("onset,tol", [("exact", 1e-8), ("parabola", 3e-3)])
def test_analytic_cycle_is_a_periodic_orbit_of_the_simulation(onset, tol):
    """Simulate the Drake diagram from z_BI at the separation time for one period: the state
    returns to z_BI (exactly for the exact onset; up to the parabola error in the paper's)."""
    c = analytic_cycle(BALL, HAND, onset=onset)
    assert 0 < c.t2 < c.t3 < c.T and c.z_BI[1] < 0
    x = _simulate(BALL, HAND, c.t_separation, c.z_BI, [c.t_separation + c.t2 - 1e-6, c.t_separation + c.T])
    assert x[0][0] == pytest.approx(BALL.r_B, abs=1e-5)  # floor impact at t2
    assert np.max(np.abs(x[1] - c.z_BI)) < tol


def test_contact_phase_matches_closed_form_31():
    """The (repaired) closed form (31) of the contact phase equals the simulated contact."""
    c = analytic_cycle(BALL, HAND, onset="exact")
    tt = np.linspace(c.t3, c.T, 12)
    x = _simulate(BALL, HAND, c.t_separation + c.t3, c.z_BIII, c.t_separation + tt[1:])
    z, v = c.ball_state(tt[1:])
    np.testing.assert_allclose(x[:, 0], z, atol=1e-8)
    np.testing.assert_allclose(x[:, 1], v, atol=1e-7)


def test_error_map_structure_and_poincare_cross_check():
    """Every partial map except the floor has det 1, so det(paper) = -COR and
    det(saltation) = COR^2. The saltation map of the exact-onset cycle equals the Poincare
    Jacobian of the Drake diagram (measured agreement ~2e-6); the paper's map (40) does not:
    it predicts an unstable cycle (|lambda| = 1.19 here) where the simulation is stable (0.85)."""
    c = analytic_cycle(BALL, HAND, onset="exact")
    assert np.linalg.det(c.error_map("paper")) == pytest.approx(-BALL.COR)
    assert np.linalg.det(c.error_map("saltation")) == pytest.approx(BALL.COR**2)
    res = poincare_eigenvalues(BALL, HAND)
    assert res.found and res.floor_impacts == 1 and res.hand_contacts == 1
    lam_s = np.sort_complex(c.eigenvalues("saltation"))
    lam_p = np.sort_complex(res.multipliers)
    np.testing.assert_allclose(lam_s, lam_p, atol=2e-5)
    assert res.spectral_radius == pytest.approx(BALL.COR, abs=1e-4)  # complex pair: |lambda| = COR
    assert c.spectral_radius("paper") == pytest.approx(1.227, abs=0.01)
    # The paper's parabola onset moves the eigenvalues of the paper map only a little.
    assert analytic_cycle(BALL, HAND).spectral_radius("paper") == pytest.approx(1.19, abs=0.01)


def test_no_cycle_is_a_clear_value_error():
    with pytest.raises(NoCycleError) as err:
        analytic_cycle(BALL, HAND.with_(z0=3.0))
    assert isinstance(err.value, ValueError)
    assert err.value.condition in {v[0] for v in CONDITIONS.values()}
    assert "K_H=200" in str(err.value)


def test_poincare_reports_no_orbit_without_raising():
    res = poincare_eigenvalues(BALL, HAND.with_(z0=3.0), transient_periods=4)
    assert not res.found and np.all(np.isnan(res.multipliers))
    assert "rest" in res.reason or "never reaches the hand" in res.reason


def test_stability_region_grid_and_inscribed_circle():
    A = np.linspace(0.02, 0.4, 40)
    T = np.linspace(0.2, 0.8, 36)
    reg = stability_region(200.0, 0.6, A, T)
    assert reg.exists.shape == (36, 40) and reg.spectral_radius.shape == (36, 40)
    assert np.all(reg.stable <= reg.exists)
    assert np.all(np.isnan(reg.spectral_radius[~reg.exists]))
    # Cross-check one grid point against the scalar route.
    i, j = np.argwhere(reg.exists)[0]
    c = analytic_cycle(BALL, HandParams(A=A[j], z0=0.6, T=T[i]))
    assert reg.spectral_radius[i, j] == pytest.approx(c.spectral_radius("paper"), rel=1e-6)
    circ = inscribed_circle(reg)
    k = np.argmin(np.abs(A - circ.A_C)), np.argmin(np.abs(T - circ.T_C))
    assert reg.stable[k[1], k[0]] and circ.r_C > 0


def test_inscribed_circle_of_a_disc():
    A = np.linspace(0.0, 1.0, 201)
    T = np.linspace(0.0, 1.0, 201)
    AA, TT = np.meshgrid(A, T)
    mask = (AA - 0.4) ** 2 + (TT - 0.55) ** 2 < 0.3**2
    reg = StabilityRegion(1.0, 0.6, A, T, mask, np.where(mask, 0.5, np.nan), np.zeros(mask.shape, int),
                          "analytic", "paper")
    c = inscribed_circle(reg)
    assert c.A_C == pytest.approx(0.4, abs=0.01) and c.T_C == pytest.approx(0.55, abs=0.01)
    assert c.r_C == pytest.approx(0.3, abs=0.01)


def test_energy_over_the_analytic_cycle():
    """(46)-(49) on the analytic cycle: the work of the hand over a period equals the impact
    loss m v2-^2 (1 - COR^2) / 2; F = K_H * compression; P_S = -K_H d zdot."""
    e = cycle_energy(BALL, HAND, onset="exact")
    c = e["cycle"]
    loss = 0.5 * BALL.m_B * c.z_BII_minus[1] ** 2 * (1 - BALL.COR**2)
    assert e["W_S"][-1] == pytest.approx(loss, rel=1e-4)
    # Between impacts the total energy changes only by the hand's work.
    i2 = np.searchsorted(e["t"], c.t2)
    after = slice(i2 + 1, None)
    drift = (e["E_total"][after] - e["E_total"][i2 + 1]) - (e["W_S"][after] - e["W_S"][i2 + 1])
    assert np.max(np.abs(drift)) < 1e-4
    assert e["F_max"] > 0 and e["P_max"] > 0


def test_peak_power_curve_has_interior_minimum():
    curve = peak_power_curve([150, 200, 300, 500, 800], HAND)
    ok = np.isfinite(curve["P_max"])
    assert ok.sum() >= 3 and np.isfinite(curve["K_H_opt"])


def test_operating_point_table_columns():
    A = np.linspace(0.02, 0.4, 30)
    T = np.linspace(0.2, 0.8, 30)
    tab = operating_point_table([200.0, 500.0], z0=0.6, A_values=A, T_values=T)
    for k in ("K_H", "A_C", "T_C", "f_C", "r_C", "zdot_Cmax", "zddot_Cmax", "P_max", "F_max"):
        assert tab[k].shape == (2,)
    p = 0.8
    np.testing.assert_allclose(tab["f_C"], 1 / (p * tab["T_C"]))
    np.testing.assert_allclose(tab["zdot_Cmax"], tab["A_C"] * np.pi / (p * tab["T_C"]))
    np.testing.assert_allclose(tab["zddot_Cmax_fast"] / tab["zddot_Cmax"], p / (1 - p))


def test_peak_power_two_routes_agree_where_both_exist():
    """P_max and F_max of the Fig. 11 cycle: analytic (exact onset) and Drake limit cycle."""
    sim = peak_power_curve([100.0, 200.0], HAND, route="simulation")
    ana = peak_power_curve([100.0, 200.0], HAND, route="analytic", onset="exact")
    assert np.isnan(ana["P_max"][0]) and np.isfinite(sim["P_max"][0])  # K_H = 100: analytic invalid
    assert sim["P_max"][1] == pytest.approx(ana["P_max"][1], rel=2e-3)
    assert sim["F_max"][1] == pytest.approx(ana["F_max"][1], rel=2e-3)
    with pytest.raises(ValueError, match="route"):
        peak_power_curve([100.0], HAND, route="nope")


def test_result_conveniences():
    res = poincare_eigenvalues(BALL, HAND)
    np.testing.assert_array_equal(np.asarray(res), res.multipliers)
    assert len(res) == 2 and np.max(np.abs(res)) == pytest.approx(res.spectral_radius)
    c = analytic_cycle(BALL, HAND)
    assert set(c.states) == {"I", "II-", "II+", "III", "IV"}
    np.testing.assert_allclose(c.states["IV"], c.states["I"], atol=1e-9)  # periodicity
    A = np.linspace(0, 1, 51)
    mask = np.zeros((51, 51), bool)
    mask[10:41, 10:41] = True
    circ = inscribed_circle(A, A, mask)
    assert circ.A_C == pytest.approx(0.5) and circ.r_C == pytest.approx(0.32, abs=0.02)
    with pytest.raises(ValueError, match="shape"):
        inscribed_circle(A, A[:-1], mask)


def test_coexisting_orbits_limit_cycle_returns_the_attracting_one():
    """For the Fig. 11 hand at K_H = 500 an unstable orbit (reached by continuation from
    K_H = 200 on the Drake engine; the event engine's Newton, with its exact Jacobian, goes to
    the attracting one from there) coexists with the attracting one; both engines find the
    unstable orbit's multipliers alike; limit_cycle returns the attracting one."""
    from systems.dribbling.cycle.poincare import limit_cycle

    b500 = BallParams(K_H=500.0)
    prev = poincare_eigenvalues(BALL, HAND, engine="drake")
    cont = poincare_eigenvalues(b500, HAND, initial_state=prev.fixed_point, initial_time=prev.section_time,
                                engine="drake")
    direct = poincare_eigenvalues(b500, HAND)
    assert cont.found and direct.found
    assert cont.spectral_radius > 1.0 > direct.spectral_radius
    same = poincare_eigenvalues(b500, HAND, initial_state=cont.fixed_point, initial_time=cont.section_time)
    assert same.spectral_radius == pytest.approx(cont.spectral_radius, abs=1e-4)
    o = limit_cycle(b500, HAND, previous=prev)
    assert o["stable"] and o["spectral_radius"] == pytest.approx(direct.spectral_radius)


@pytest.mark.parametrize("K_H", [45.0, 102.34, 125.68])
def test_attracting_orbit_found_without_continuation(K_H):
    """At these stiffnesses of the Fig. 11 hand the analytic guess and the drops miss the
    attracting orbit (before the post-impact scan, a call for K_H = 125.68 alone returned NaN,
    102.34 an unstable orbit with |lambda| = 1.79, 45 nothing). The call for K_H alone finds
    the same attracting orbit as continuation down from K_H = 200: the same P_max, F_max and
    multipliers (|lambda| = COR, a complex pair)."""
    from systems.dribbling.cycle.poincare import limit_cycle

    ball = BallParams(K_H=K_H)
    direct = limit_cycle(ball, HAND)
    assert direct is not None and direct["stable"]
    assert direct["poincare"].floor_impacts == 1 and direct["poincare"].hand_contacts == 1
    assert direct["spectral_radius"] == pytest.approx(BALL.COR, abs=1e-6)
    prev = poincare_eigenvalues(BALL, HAND)
    for K in np.geomspace(200.0, K_H, 8)[1:]:
        prev = poincare_eigenvalues(BallParams(K_H=float(K)), HAND, initial_state=prev.fixed_point,
                                    initial_time=prev.section_time)
        assert prev.found
    cont = limit_cycle(ball, HAND, previous=prev)
    assert cont["P_max"] == pytest.approx(direct["P_max"], rel=1e-6)
    assert cont["F_max"] == pytest.approx(direct["F_max"], rel=1e-6)
    np.testing.assert_allclose(np.sort_complex(cont["poincare"].multipliers),
                               np.sort_complex(direct["poincare"].multipliers), atol=1e-6)


def test_peak_power_curve_does_not_depend_on_the_first_stiffness():
    a = peak_power_curve([45.0, 102.34, 125.68, 200.0], HAND, route="simulation")
    b = peak_power_curve([200.0, 125.68, 102.34, 45.0], HAND, route="simulation")
    c = peak_power_curve([125.68], HAND, route="simulation")
    assert np.all(np.isfinite(a["P_max"]))
    np.testing.assert_allclose(a["P_max"], b["P_max"][::-1], rtol=1e-7)   # Newton tol 1e-9 on the state
    assert c["P_max"][0] == pytest.approx(a["P_max"][2], rel=1e-7)


def test_event_engine_agrees_with_the_drake_engine():
    """The exact event-driven period map and the HybridBall1D diagram (accuracy 1e-10) give the
    same orbit and multipliers (to the Drake route's finite-difference error)."""
    ev = poincare_eigenvalues(BALL, HAND)
    dr = poincare_eigenvalues(BALL, HAND, engine="drake")
    assert ev.found and dr.found
    assert ev.section_time == pytest.approx(dr.section_time, abs=1e-6)
    np.testing.assert_allclose(ev.fixed_point, dr.fixed_point, atol=1e-7)
    np.testing.assert_allclose(np.sort_complex(ev.multipliers), np.sort_complex(dr.multipliers), atol=2e-5)
    with pytest.raises(ValueError, match="engine"):
        poincare_eigenvalues(BALL, HAND, engine="nope")


def test_analytic_guesses_on_a_grid_equal_the_scalar_guess():
    from systems.dribbling.cycle.poincare import analytic_guesses

    A = np.array([[0.17, 0.05], [0.22, 0.3]])
    T = np.array([[0.52, 0.3], [0.4, 0.6]])
    t, z, v = analytic_guesses(BALL, HAND, A, T)
    for idx in np.ndindex(A.shape):
        hand = HAND.with_(A=float(A[idx]), T=float(T[idx]))
        try:
            cyc = analytic_cycle(BALL, hand, onset="exact")
        except NoCycleError:
            try:
                cyc = analytic_cycle(BALL, hand, onset="parabola")
            except NoCycleError:
                assert np.isnan(t[idx])
                continue
        zz, vv = cyc.ball_state(0.5 * cyc.t2)
        assert t[idx] == pytest.approx(cyc.t_separation + 0.5 * cyc.t2, abs=1e-12)
        assert (z[idx], v[idx]) == pytest.approx((float(zz), float(vv)), abs=1e-12)


def test_poincare_grid_is_the_same_through_an_executor():
    from concurrent.futures import ProcessPoolExecutor

    A = np.linspace(0.1, 0.3, 3)
    T = np.linspace(0.35, 0.6, 3)
    here = stability_region(200.0, 0.6, A, T, method="poincare")
    with ProcessPoolExecutor(max_workers=2) as ex:
        there = stability_region(200.0, 0.6, A, T, method="poincare", executor=ex)
    assert here.exists.any()
    np.testing.assert_array_equal(here.exists, there.exists)
    np.testing.assert_array_equal(here.spectral_radius, there.spectral_radius)
    np.testing.assert_array_equal(here.reason, there.reason)
