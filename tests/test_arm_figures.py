"""Figures and the replay of the 7-DoF arm catch (diagrams.catching.arm_figures). The trials throw
30 deg off in azimuth (the planner names them "unreachable" at once, about 2 s each): the
estimate figure needs only the estimates and the true flight."""
import numpy as np
import pytest

from diagrams.catching import arm_figures as F
from diagrams.catching.arm3d import ThrowSpread3D, run_arm_catch
from diagrams.catching.monte_carlo import wilson_interval
from systems.catching.ballistic3d import flight_state
from systems.catching.stereo import StereoParams

ASIDE = ThrowSpread3D.fixed(d_azimuth_deg=30.0)


@pytest.fixture(scope="module")
def noisy():
    return run_arm_catch(throw=ASIDE, seed=1)


def test_estimate_errors_vanish_without_camera_noise():
    """Without pixel noise every estimate is the true flight: propagated to the catch it lands
    on the true ball to rounding (a wrong reference time or flow would not)."""
    r = run_arm_catch(throw=ASIDE, cameras=StereoParams(pixel_sigma=0.0), seed=2)
    e = F.estimate_errors(r)
    assert e.time.size > 50 and np.abs(e.error).max() < 1e-6
    truth = flight_state(r.true_release, 0.0, e.t_catch)[:3]
    # the catch time without a plan: the true flight's closest pass by the nominal arrival point
    near = flight_state(r.true_release, 0.0, np.arange(0.0, 2.0, 1e-3))[:, :3]
    assert np.linalg.norm(truth - F.NOMINAL_ARRIVAL) <= np.linalg.norm(near - F.NOMINAL_ARRIVAL, axis=1).min() + 1e-6


def test_estimate_errors_with_noise_lie_within_their_two_sigma_band(noisy):
    e = F.estimate_errors(noisy)
    inside = np.all(np.abs(e.error) <= 2 * e.sigma, axis=1)
    assert e.error.shape == e.sigma.shape == (e.time.size, 3)
    # a 3-D Gaussian lies inside its per-axis 2-sigma box with probability 0.954^3 = 0.87; the
    # successive estimates are correlated, so a loose bound
    assert inside.mean() > 0.75
    assert np.all(np.diff(e.time) > 0) and np.all(e.sigma[-1] < e.sigma[0])
    assert np.abs(e.error[-1]).max() < 3e-3


def test_estimate_and_table_figures_are_written(noisy, tmp_path):
    assert F.plot_arm_estimate(noisy, tmp_path / "est.png").stat().st_size > 20_000
    cell = dict(successes=3, trials=5, rate=0.6, ci95=wilson_interval(3, 5),
                failures={"ok": 3, "unreachable": 1, "planner": 0, "bounced_out": 1, "dropped": 0})
    rows = [dict(spread=s, sigma=sg, offline=cell, online=cell) for s in ("a", "b") for sg in (0.001, 0.01)]
    fig = F.draw_arm_table(rows)
    # every bar stack (caught + each failure) reaches 100 % of its trials
    tops: dict = {}
    for patch in fig.axes[0].patches:
        x = round(patch.get_x(), 6)
        tops[x] = max(tops.get(x, 0.0), patch.get_y() + patch.get_height())
    assert len(tops) == 2 * 3 and all(t == pytest.approx(100.0) for t in tops.values())
    assert F.plot_arm_table(rows, tmp_path / "table.png").stat().st_size > 10_000


def test_ellipsoid_pose_and_estimate_at(noisy):
    P = np.array([[4.0, 1.0, 0.0], [1.0, 3.0, 0.5], [0.0, 0.5, 1.0]]) * 1e-6
    R, axes = F.ellipsoid_pose(P, 2.0)
    assert np.linalg.det(R) == pytest.approx(1.0) and np.allclose(R.T @ R, np.eye(3))
    np.testing.assert_allclose(R @ np.diag((axes / 2.0) ** 2) @ R.T, P, atol=1e-15)
    assert F.estimate_at(noisy, noisy.estimates[0][0] - 1e-3) is None
    p, C = F.estimate_at(noisy, noisy.estimates[-1][0])
    _, t_ref, x_ref, cov = noisy.estimates[-1]
    np.testing.assert_allclose(p, flight_state(x_ref, t_ref, noisy.estimates[-1][0])[:3])
    assert C.shape == (3, 3) and np.all(np.linalg.eigvalsh(C) >= 0)


def test_replay_settings_refuse_bad_values():
    with pytest.raises(ValueError, match="ReplaySettings.fps"):
        F.ReplaySettings(fps=0.0)
    with pytest.raises(ValueError, match="ReplaySettings.sigmas"):
        F.ReplaySettings(sigmas=0.0)


def _meshcat_or_skip(monkeypatch):
    """Meshcat needs its localhost server (only that is allowed); skip only if it cannot start."""
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
    from pydrake.geometry import Meshcat

    try:
        Meshcat()
    except RuntimeError as err:
        if str(err).startswith("Meshcat failed to open a websocket port"):
            pytest.skip(f"Meshcat unavailable: {err}")
        raise


def test_arm_catch_replay_writes_html(noisy, tmp_path, monkeypatch):
    _meshcat_or_skip(monkeypatch)
    html = F.arm_catch_replay(noisy, tmp_path / "replay.html", settings=F.ReplaySettings(fps=20)).read_text()
    assert "<html" in html.lower() and "animation" in html


def test_catch_arm_command_writes_the_replay_with_html(tmp_path, monkeypatch):
    from diagrams.cli import main

    _meshcat_or_skip(monkeypatch)
    assert main(["catch-arm", "--out", str(tmp_path), "--set", "throw.d_azimuth_deg=30.0", "--set",
                 "replay.fps=10", "--html"]) == 0
    assert "<html" in (tmp_path / "arm_catch_replay.html").read_text().lower()
    assert (tmp_path / "arm_catch.png").is_file() and (tmp_path / "arm_catch.npz").is_file()


@pytest.mark.parametrize("trials", [1, 7, 20, 100, 1000])
def test_the_wilson_interval_contains_the_rate_and_the_table_figure_draws_every_cell(trials):
    """The interval holds k / n for every k (exactly 1 at n / n, 0 at 0 / n), so the figure's error
    bars are never negative: the 100/100 cell of the 100-trial table once raised in matplotlib."""
    for k in range(trials + 1):
        lo, hi = wilson_interval(k, trials)
        assert 0.0 <= lo <= k / trials <= hi <= 1.0
    assert wilson_interval(trials, trials)[1] == 1.0 and wilson_interval(0, trials)[0] == 0.0
    cells = [dict(successes=k, trials=trials, rate=k / trials, ci95=wilson_interval(k, trials),
                  failures={"planner": trials - k}) for k in (0, trials)]
    rows = [dict(spread="s", sigma=0.003, offline=cells[0], online=cells[1])]
    F.draw_arm_table(rows)
