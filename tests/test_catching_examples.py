"""Catching theory examples: Example 1 (Fig. 7) and the contour maps of Figs. 8, 11, 15."""
import numpy as np
import pytest

from diagrams.catching.figures import fig7, fig8, fig11, fig15
from diagrams.cli import main
from systems.catching.zeno import zeno_time_max


def test_example1_zeno_times(tmp_path):
    z = fig7(tmp_path)
    assert z["unstable"] == pytest.approx(0.34, abs=0.015)      # paper: 0.34 s
    assert z["sine"] < z["unstable"]                           # any pattern converges no later
    assert (tmp_path / "fig07_example1.png").exists()


def test_zeno_contours_fig8_fig15(tmp_path):
    """Paper: the largest Z_max in the depicted subspace drops from 0.28 s (Fig. 8) to 0.22 s
    (Fig. 15); measured 0.289 s and 0.214 s on x1 in [0, 30] mm, x2 in [-1.5, 1.5] m/s."""
    r8, r15 = fig8(tmp_path, n=61), fig15(tmp_path, n=61)
    assert r8["max_Z"] == pytest.approx(0.28, abs=0.015)
    assert r15["max_Z"] == pytest.approx(0.22, abs=0.015)
    assert r15["admissible_fraction"] > r8["admissible_fraction"]   # larger admissible set
    # the contour map is Z_max itself
    i, j = 10, 20
    assert r8["Z_max"][i, j] == pytest.approx(zeno_time_max(r8["x1"][j], r8["x2"][i], 0.35, 20.0, 30.0))


def test_rebound_contours_fig11(tmp_path):
    """States whose most-unstable Zeno time is below t_f are in contact at t_f (bound 0 mm)."""
    r = fig11(tmp_path, n=41)
    X1, X2 = np.meshgrid(r["x1"], r["x2"])
    Z = np.asarray(zeno_time_max(X1, X2, 0.35, 20.0, 30.0))
    assert np.all(r["rebound_mm"][Z < 0.1] <= 1e-9)
    assert 0.1 < r["zero_fraction"] < 0.9


def test_catch_theory_cli(tmp_path):
    assert main(["catch-theory", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "fig15_zeno_contours_example3.png").exists()


@pytest.fixture(scope="module")
def example2_runs():
    from diagrams.catching.examples import example2

    return {s: example2(s) for s in ("0", "a", "b", "c", "d")}


def test_example2_flight_matches_kinematics(example2_runs):
    """Before the first impact, h(t) of the MultibodyPlant simulation equals the kinematic
    route: the cube on its parabola (spinning at a constant rate) against the reference plate
    motion from the motion generator (17)-(18)."""
    from diagrams.catching.examples import EXAMPLE2, EXAMPLE2_SCENARIOS, _example2_path

    E = EXAMPLE2
    path = _example2_path(E["nu_O"], E["alpha0"])
    a = E["edge"]
    for s in ("0", "a", "d"):
        r = example2_runs[s]
        sc = EXAMPLE2_SCENARIOS[s]
        t = r["t"]
        pre = t < r["first_impact"] - 1e-3
        al = E["alpha0"]
        v0 = E["nu_O"] * np.array([np.cos(al), np.sin(al)]) + sc["v_perp"] * np.array([-np.sin(al), np.cos(al)])
        centre = np.array(path.position(0.0))[:, None] + v0[:, None] * t + np.array([0, -4.905])[:, None] * t**2
        th0 = r["plate_q_desired"][2, 0]
        h = np.full(t.size, np.inf)
        for cx in (-0.5, 0.5):
            for cz in (-0.5, 0.5):
                phi = th0 + sc["omega"] * t          # cube turned like the plate, spinning about -y
                corner = a * np.array([cx * np.cos(phi) - cz * np.sin(phi), cx * np.sin(phi) + cz * np.cos(phi)])
                pv = centre + corner
                th = r["plate_q_desired"][2]
                n = np.array([-np.sin(th), np.cos(th)])
                h = np.minimum(h, np.sum(n * (pv - r["plate_q_desired"][:2]), axis=0))
        np.testing.assert_allclose(r["h"][pre], h[pre], atol=2e-5)


def test_example2_relative_acceleration_ranges(example2_runs):
    """Reference: gamma within 1.5 m/s^2 of gamma* = 25 (the motion generator's small-offset
    approximation); perpendicular motion shifts gamma by a few m/s^2 in opposite directions for
    +-1.4 m/s (paper: at most 5); a 40 rad/s spin violates the Example 1 band [20, 30] for the
    whole flight (paper, Fig. 9(d)), 20 rad/s less."""
    rng = {s: r["gamma_range_before_impact"] for s, r in example2_runs.items()}
    assert 23.5 < rng["0"][0] and rng["0"][1] < 26.5
    assert rng["a"][1] < rng["0"][0] and rng["b"][0] > rng["0"][1]
    assert 25 - 8 < rng["a"][0] and rng["b"][1] < 25 + 8
    assert rng["d"][1] < 20.0
    assert rng["c"][0] > rng["d"][1]
