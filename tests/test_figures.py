"""What the figures show: legends, labels, titles and colour keys of the drawn matplotlib figures
(from small synthetic or short real inputs; nothing here checks the physics)."""
import base64
import re
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
import matplotlib.colors as mcolors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def legend_texts(fig) -> list[str]:
    """Texts of every legend of ``fig`` (figure legends and axes legends)."""
    legends = list(fig.legends) + [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    return [t.get_text() for lg in legends for t in lg.get_texts()]


def all_titles(fig) -> list[str]:
    out = [a.get_title() for a in fig.axes]
    if fig._suptitle is not None:
        out.append(fig._suptitle.get_text())
    return out


# ---- ESP: Figs. 12-15 -------------------------------------------------------------------
def _esp_result(settle_time, n_joints=5, n=200, failure=None):
    from diagrams.esp.experiments import ExperimentResult

    t = np.linspace(0.0, 1.0, n)
    q_d = np.zeros((n_joints, n))
    q = 0.01 * np.sin(np.outer(np.arange(1, n_joints + 1), 6 * t))
    return ExperimentResult(t=t, q=q, q_desired=q_d, theta=q + 0.001, u=np.cos(q), joint_torque=np.sin(q),
                            settle_time=settle_time, peak_torque=np.ones(n_joints), failure=failure,
                            reason=None if failure is None else "esp+ failed at t = 0.300 s: (38) not solved",
                            metadata=dict(max_error_deg=[0.0021, 0.0004], peak_speed_deg=[218.0, 79.0, 117.0]))


def test_impact_figures_name_the_joints_and_write_not_settled_like_the_table():
    from diagrams.esp.figures import draw_impact_figures, format_settle_time, settle_table_markdown

    controllers, stiffnesses = ("esp", "tomei", "esp+"), ("medium",)
    res = {("esp", "medium"): _esp_result(0.255), ("tomei", "medium"): _esp_result(np.inf),
           ("esp+", "medium"): _esp_result(np.nan, failure="controller")}
    fig12, fig13 = draw_impact_figures(res, controllers, stiffnesses)
    for fig in (fig12, fig13):
        labels = legend_texts(fig)
        assert [f"joint {k}" for k in range(1, 5)] == labels[:4] and len(labels) == 5
        assert labels[4].startswith("joint 5") and "not in the table" in labels[4]   # the wrist, outside the table
    titles = " ".join(all_titles(fig12))
    assert "not settled" in titles and "inf" not in titles and "0.255 s" in titles and "controller failed" in titles
    table = settle_table_markdown(res, controllers, stiffnesses)
    assert "| not settled / " in table and "controller failed / " in table
    assert "1 settled, 1 not settled, 1 controller failures" in table     # counted apart
    assert format_settle_time(np.inf, " s") == "not settled" and format_settle_time(0.1234, " s") == "0.123 s"
    # Fig. 13 is readable: at least 7 x 4 inches, the suptitle inside the figure
    w, h = fig13.get_size_inches()
    assert w >= 7.0 and h >= 4.0
    fig13.canvas.draw()
    bb = fig13._suptitle.get_window_extent()
    assert bb.x0 >= 0 and bb.x1 <= fig13.bbox.width


def test_tracking_figures_have_units_and_joint_legends():
    from diagrams.esp.figures import draw_tracking_figures

    r = _esp_result(np.inf)
    fig14, fig15 = draw_tracking_figures({"esp": r}, {"esp": r}, {"esp": r}, ("esp",))
    for fig in (fig14, fig15):
        assert "joint 1" in legend_texts(fig)
        assert all(a.get_ylabel().endswith("]") for a in fig.axes)
    assert "[" not in fig14._suptitle.get_text() and "0.0021" in " ".join(all_titles(fig14))   # no numpy repr
    assert "not settled" in " ".join(all_titles(fig15))


# ---- catching: Figs. 7, 13-14, 17 ----------------------------------------------------
def test_fig7_one_colour_per_pattern_in_every_panel():
    from diagrams.catching.examples import RHO, example1_bounds, simulate_relative_ball
    from diagrams.catching.figures import FIG7_COLOURS, draw_fig7

    res = {k: simulate_relative_ball((0.0, 0.9), RHO, example1_bounds, kind=k, duration=0.5)
           for k in ("sine", "unstable")}
    fig = draw_fig7(res)
    for kind, colour in FIG7_COLOURS.items():
        for ax in fig.axes[:3]:     # the three panels (the gamma panel's inset comes after them)
            # the 200 Hz sine's gamma is drawn as its range over each window (a filled band)
            artists = [a for a in (*ax.get_lines(), *ax.collections) if a.get_label().startswith(kind)]
            assert artists, (kind, ax.get_ylabel())
            colours = {mcolors.to_hex(a.get_color() if hasattr(a, "get_linestyle") and a in ax.get_lines()
                                      else a.get_facecolor()[0]) for a in artists}
            assert colours == {mcolors.to_hex(colour)}
        bound = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == f"Corollary 1 bound, {kind}"]
        assert len(bound) == 1 and bound[0].get_linestyle() == "--"
        assert mcolors.to_hex(bound[0].get_color()) == mcolors.to_hex(colour)


def test_fig14_arm_frames_have_axes_in_the_plane_of_motion_and_a_time_key():
    from diagrams.catching.figures import draw_fig13_14
    from systems.catching.planner import plan_following_motion, standard_kinematics_violations

    plan = plan_following_motion()
    fig13, fig14 = draw_fig13_14(plan, standard_kinematics_violations(plan))
    frames = fig14.axes[1]
    assert frames.get_xlabel() == "u [m]" and frames.get_ylabel() == "w [m]"
    colourbars = [a for a in fig14.axes if a.get_ylabel() == "t [s] (P3)"]
    assert len(colourbars) == 1
    lo, hi = colourbars[0].get_ylim()
    assert lo == pytest.approx(plan.t[0]) and hi == pytest.approx(plan.t[-1])
    assert "torque limit (Table I)" in legend_texts(fig13)


def _fake_throw_and_catch():
    t = np.linspace(-1.4, 1.0, 600)
    ball = np.stack([np.linspace(-1.8, 0.5, t.size), 0.5 + 0.3 * np.sin(np.linspace(0, np.pi, t.size))])
    q = np.stack([0.6 + 0.1 * np.sin(t), 0.8 + 0.1 * np.cos(t)])
    path = SimpleNamespace(position=lambda s: np.array([0.3 * s, 0.5 - 0.2 * s * s]))
    plan = SimpleNamespace(path=path, t_r=-0.534, p1=SimpleNamespace(duration=0.8), p3=SimpleNamespace(t_f=0.135),
                           t_end=0.954, u_T=-1.45)
    return SimpleNamespace(plan=plan, t=t, ball_uw=ball, catcher_q=q, catcher_q_desired=q + 1e-3, thrower_q=q,
                           success=True, ball_in_box=np.array([0.0031, 0.0150]), real_time_factor=1.02)


def test_fig17_title_legend_and_separate_error_axes():
    from diagrams.catching.figures import draw_throw_and_catch, format_ball_in_box

    assert format_ball_in_box(np.array([0.00312, -0.0003])) == "(3.1, -0.3) mm"
    fig = draw_throw_and_catch(_fake_throw_and_catch())
    title = fig._suptitle.get_text()
    assert "[" not in title and "(3.1, 15.0) mm" in title
    snap = fig.axes[0]
    fig.canvas.draw()
    leg = snap.get_legend().get_window_extent()
    assert leg.y1 <= snap.get_window_extent().y0 + 1    # the legend is below the snapshot axes
    ylabels = [a.get_ylabel() for a in fig.axes[1:]]
    assert any("[mrad]" in y and "mm" not in y for y in ylabels)
    assert any("[mm]" in y and "mrad" not in y for y in ylabels)


# ---- dribbling: Figs. 11, 15, 20 and the arm replay camera ---------------------------
def test_fig11_shades_the_hand_contact():
    from diagrams.dribbling.figures import contact_intervals, draw_fig11_13

    assert contact_intervals([0, 1, 2, 3, 4], [True, False, True, True, False]) == [(0.0, 0.0), (2.0, 3.0)]
    t = np.linspace(0.0, 0.52, 521)
    z_hand = 0.6 + 0.05 * np.sin(2 * np.pi * t / 0.52)
    z_ball = 0.121 + 2.0 * t * (0.52 - t) * 4      # above z_hand - r_B in the middle of the cycle
    o = dict(t=t, z_ball=z_ball, z_hand=z_hand, E_total=z_ball, W_S=t, P_S=t)
    fig11, _ = draw_fig11_13({100.0: o, 1000.0: None})
    assert any(s.startswith("hand contact") for s in legend_texts(fig11))
    (t0, t1), = contact_intervals(t, z_ball + 0.121 - z_hand > 0)
    spans = [p for p in fig11.axes[0].patches if p.get_x() == pytest.approx(t0)]
    assert spans and spans[0].get_width() == pytest.approx(t1 - t0)


def test_fig15_stable_band_is_visible_and_keyed():
    from diagrams.dribbling.figures import FIG15_NO_CYCLE, FIG15_STABLE_PAPER, draw_fig15

    A, T = np.linspace(0.01, 0.4, 30), np.linspace(0.15, 0.9, 30)
    AA, TT = np.meshgrid(A, T)
    exists = (AA > 0.1) & (TT < 0.6)
    reg = SimpleNamespace(A_values=A, T_values=T, K_H=200.0, exists=exists, spectral_radius=np.where(exists, 0.9, np.nan),
                          stable=exists & (np.abs(TT - 2 * AA - 0.1) < 0.05))
    empty = SimpleNamespace(A_values=A, T_values=T, K_H=50.0, exists=np.zeros_like(exists),
                            spectral_radius=np.full(exists.shape, np.nan), stable=np.zeros_like(exists))
    fig = draw_fig15([empty, reg], [empty, reg])
    texts = legend_texts(fig)
    assert "no cycle" in texts and "stable, paper's error map (40)" in texts
    white = mcolors.to_rgb("w")
    for c in (FIG15_STABLE_PAPER, FIG15_NO_CYCLE):
        assert mcolors.to_rgb(c) != white
    assert mcolors.to_rgb(fig.axes[1].get_facecolor()) == mcolors.to_rgb(FIG15_NO_CYCLE)


def test_fig20_shades_the_hand_contact():
    from diagrams.dribbling.one_dof import plot_dribbling, simulate_dribbling_1dof
    from systems.dribbling.ball1d import BallParams
    from systems.dribbling.hand import HandParams

    res = simulate_dribbling_1dof(ball=BallParams(K_H=200.0), duration=1.2, ball_initial_state=(0.45, 3.5),
                                  hand=HandParams(A=0.17, z0=0.6, T=0.52, p=0.8, ramp_duration=0.5, z_start=0.6))
    assert (res.phase == 1).any()
    fig = plot_dribbling(res)
    for ax in fig.axes:
        assert "hand contact" in [t.get_text() for t in ax.get_legend().get_texts()]
    first = res.t[np.argmax(res.phase == 1)]
    assert any(p.get_x() == pytest.approx(first) for p in fig.axes[0].patches)


def _fake_arm_result(n=40):
    t = np.linspace(0.0, 0.6, n)
    hand = np.tile(np.concatenate([[0.0, 0.37, 0.65], np.eye(3).ravel(order="F")]), (n, 1))
    ball = np.stack([np.zeros(n), np.full(n, 0.6), 0.12 + 0.6 * np.abs(np.sin(5 * t))], axis=1)
    return SimpleNamespace(t=t, hand_pose=hand, ball_position=ball, ball_position_estimate=ball,
                           ball_quaternion=np.tile([1.0, 0, 0, 0], (n, 1)), arm_q=None)


def test_arm_replay_camera_frames_ball_and_hand(tmp_path, monkeypatch):
    from diagrams.dribbling.replay import arm_replay_camera, dribbling_arm_replay

    r = _fake_arm_result()
    camera, target = arm_replay_camera(r)
    assert 2.0 <= np.linalg.norm(camera - target) <= 2.5
    lo = np.minimum(r.ball_position.min(0), r.hand_pose[:, :3].min(0))
    hi = np.maximum(r.ball_position.max(0), r.hand_pose[:, :3].max(0))
    assert np.all(target >= lo - 1e-9) and np.all(target <= hi + 1e-9)
    monkeypatch.setenv("DRAKE_ALLOW_NETWORK", "meshcat")
    try:
        path = dribbling_arm_replay(r, tmp_path / "arm.html", fps=30)
    except RuntimeError as err:  # Meshcat could not open its local server here
        pytest.skip(f"Meshcat unavailable: {err}")
    commands = [base64.b64decode(b) for b in re.findall(r"base64,([A-Za-z0-9+/=]+)\"", path.read_text())]
    assert any(b"set_target" in c for c in commands)
    assert any(b"/Cameras/default/rotated/<object>" in c and b"position" in c for c in commands)


def test_online_catch_figure_axes_and_bands():
    from diagrams.catching.figures import draw_online_catch
    from diagrams.catching.online import OnlineCatchResult

    t = np.linspace(-0.6, 0.3, 50)
    ball = np.c_[np.linspace(-1.8, 0.4, 50), 0.5 + 0.3 * np.sin(np.linspace(0, 3, 50))]
    box = np.c_[np.linspace(0.2, 0.4, 50), np.linspace(0.5, 0.3, 50)]
    truth = np.array([-1.77, 0.53, 4.56, 0.64, -0.534])
    est = [(tt, truth + [0, 0, 0.01 * np.exp(-k / 5), 0.002, 0], np.diag([1e-6, 1e-6, 1e-4, 1e-6, 0.0]))
           for k, tt in enumerate(np.linspace(-0.45, -0.1, 10))]
    plans = [dict(time=-0.4, solve_time=0.03, switch_time=-0.3, t_f=0.13, gamma=36.0, success=True, reason=""),
             dict(time=-0.25, solve_time=0.5, switch_time=0.25, t_f=np.nan, gamma=np.nan, success=False, reason="x")]
    r = OnlineCatchResult(success=True, failure=None, t=t, ball_position=ball, box_position=box, estimates=est, plans=plans,
                          true_release=truth, peak_torque=np.zeros(2), replan=True)
    fig = draw_online_catch(r, r)
    labels = [a.get_ylabel() for a in fig.axes]
    assert labels[0] == "w [m]" and "m/s" in labels[1] and "mrad" in labels[2]
    assert all("[" not in a.get_title().replace("[m]", "") for a in fig.axes)
    # the error panels draw the 2-sigma band and mark the used plan's switch
    assert fig.axes[1].collections and any(abs(line.get_xdata()[0] + 0.3) < 1e-12 for line in fig.axes[1].lines
                                           if len(line.get_xdata()) == 2)
