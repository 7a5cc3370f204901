"""Catching theory examples: Example 1 (Fig. 7) and the contour maps of Figs. 8, 11, 15."""
import numpy as np
import pytest

from diagrams.catching_examples import fig7, fig8, fig11, fig15
from diagrams.__main__ import main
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
