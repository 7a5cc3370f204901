"""A bound is not a result (issue 17, item 10): searches and sweeps that stop at the edge of
their range say so, and the Table I grid encloses the regions it reports on."""
import numpy as np
import pytest

from diagrams.esp.experiments import SETTLE_DWELL, settle_time
from systems.dribbling.cycle import inscribed_circle, stability_region
from systems.dribbling.cycle.operating_points import TABLE_I_A_RANGE, TABLE_I_T_RANGE, grid_minimum
from systems.dribbling.cycle.stability import region_edges


def _disc(A, T, centre, radius):
    AA, TT = np.meshgrid(A, T)
    return (AA - centre[0]) ** 2 + (TT - centre[1]) ** 2 <= radius ** 2


def test_inscribed_circle_of_an_enclosed_disc_is_the_disc_and_has_no_edge():
    A, T = np.linspace(0.0, 1.0, 201), np.linspace(0.0, 1.0, 201)
    c = inscribed_circle(A, T, _disc(A, T, (0.5, 0.4), 0.2))
    assert c.edge is None
    assert (c.A_C, c.T_C) == pytest.approx((0.5, 0.4), abs=0.006) and c.r_C == pytest.approx(0.2, abs=0.006)


def test_a_region_cut_by_the_grid_gives_a_circle_marked_with_that_edge():
    """The same disc with the grid starting at T = 0.3 (the disc runs down to 0.2): the largest
    circle of the known points reaches below the grid, where nothing was computed, so it is a
    bound, named "T_min"; the grid's own edge is no border of the region."""
    A, T = np.linspace(0.0, 1.0, 201), np.linspace(0.3, 1.0, 141)
    stable = _disc(A, T, (0.5, 0.4), 0.2)
    c = inscribed_circle(A, T, stable)
    assert c.edge == ("T_min",) and c.T_C - c.r_C < 0.3 - 0.05      # reaches 5 cm and more below the grid
    cb = inscribed_circle(A, T, stable, domain_bounded=True)           # cut by the grid: r_C a lower bound
    assert cb.edge is not None and "T_min" in cb.edge and cb.r_C < 0.2
    assert region_edges(stability_region_like(A, T, stable)) == ("T_min",)


def stability_region_like(A, T, stable):
    from systems.dribbling.cycle import StabilityRegion
    return StabilityRegion(0.0, 0.0, A, T, stable, np.where(stable, 0.5, np.nan), np.zeros(stable.shape, int),
                           "given", "given")


def test_table_i_grid_encloses_every_stable_region_and_the_old_one_did_not():
    """Both error maps at the six stiffnesses on a coarse 50 x 50 version of the Table I grid:
    no stable region reaches an edge, so every circle is inscribed. On the former range
    (A <= 0.40 m, T >= 0.15 s) the exact map's region at K_H = 1000 N/m runs into T = 0.15 s and
    its circle was centred on that edge (the T_C = 0.15 s of the old table)."""
    A, T = np.linspace(*TABLE_I_A_RANGE, 50), np.linspace(*TABLE_I_T_RANGE, 50)
    for K in (100.0, 200.0, 500.0, 1000.0, 5000.0):
        for kw in (dict(variant="paper"), dict(variant="saltation")):
            reg = stability_region(K, 0.6, A, T, **kw)
            assert reg.stable.any() and reg.edges == (), (K, kw, reg.edges)
            assert inscribed_circle(reg).edge is None
    old = stability_region(1000.0, 0.6, np.linspace(0.01, 0.40, 50), np.linspace(0.15, 0.90, 50), variant="saltation")
    c = inscribed_circle(old)
    assert "T_min" in old.edges and c.edge is not None and "T_min" in c.edge and c.T_C == pytest.approx(0.15)


def test_a_grid_minimum_at_the_end_of_the_grid_is_a_bound():
    x = np.geomspace(45.0, 650.0, 14)
    bowl = (np.log(x) - np.log(100.0)) ** 2 + 10.0
    x_opt, bound = grid_minimum(x, bowl, log=True)
    assert bound is None and x_opt == pytest.approx(100.0, rel=1e-9)     # the parabola in log x is exact here
    assert grid_minimum(x, np.log(x)) == (45.0, "lo")
    assert grid_minimum(x, -x) == (650.0, "hi")
    y = bowl.copy()
    y[:5] = np.nan                                 # no cycle below the 6th stiffness: its edge is the region's
    assert grid_minimum(x, y) == (pytest.approx(x[5]), "lo")
    assert grid_minimum(x, np.full(x.size, np.nan))[1] is None


def test_a_settle_time_at_the_end_of_the_run_is_not_settled():
    t = np.arange(0.0, 2.0 + 5e-4, 1e-3)
    err = np.zeros((2, t.size))
    err[1] = np.radians(3.0) * np.exp(-(t - 0.2) / 0.05) * (t >= 0.2)     # decays into the 1 deg band at 0.255 s
    st = settle_time(t, err, 0.2)
    assert st == pytest.approx(0.05 * np.log(3.0), abs=1.5e-3)
    late = err.copy()
    late[0, t > 1.95] = 0.0
    late[0, t <= 1.95] = np.radians(2.0)          # in the band only for the last 50 ms (< the dwell)
    assert 2.0 - 1.95 < SETTLE_DWELL and settle_time(t, late, 0.2) == np.inf
    late[0, t <= 1.85] = np.radians(2.0)
    late[0, t > 1.85] = 0.0                        # 150 ms in the band before the end: settled
    assert settle_time(t, late, 0.2) == pytest.approx(1.851 - 0.2, abs=1e-9)
