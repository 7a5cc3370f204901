"""Figures of Schill and Buss (T-RO 2018): Example 1 (Fig. 7), the maximal-Zeno-time contours
of Figs. 8 and 15, the rebound-bound contours of Fig. 11, the Example 3 plan (Figs. 13-14),
Example 2 (Fig. 9), the success rates (Fig. 19) and the throw-and-catch snapshots (Fig. 17).
Each function writes PNG/NPZ files into ``out`` and returns its data.

Conventions of the figures: relative initial state x(0) = [x1(0), x2(0)] = [h, nu] on a grid
x1 in [0, 30] mm, x2 in [-1.5, 1.5] m/s. The paper does not state its axes; with this range
the maximal Zeno time in the depicted subspace is 0.289 s for Fig. 8 and 0.214 s for Fig. 15,
matching the paper's "from 0.28 s to 0.22 s" (a narrower x2 range, e.g. [-1.5, 0.5], gives
0.18 and 0.15 s). Example 3 bounds [29.5, 49.5] m/s^2 (gamma* = 39.5 +- 2 Delta gamma) with
t_f = 0.101 s.
"""
from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from diagrams.catching.examples import EXAMPLE2_SCENARIOS, RHO, example1_bounds, example2, simulate_relative_ball
from diagrams.catching.monte_carlo import PAPER_TABLE_III
from diagrams.catching.throw_and_catch import K_D, K_P, ThrowCatchResult
from systems.catching.planner import PAPER_EXAMPLE_3, PlanResult, plan_following_motion, standard_kinematics_violations
from systems.catching.robot import TABLE_I, CatchingRobot
from systems.catching.settings import CatchSettings
from systems.catching.zeno import lyapunov, most_unstable_flow, rebound_bound, robust_initial_velocity, zeno_time_max

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from diagrams.catching.online import OnlineCatchResult

X1_RANGE = (0.0, 0.03)
X2_RANGE = (-1.5, 1.5)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


FIG7_COLOURS = {"sine": "C0", "unstable": "C1"}


#: Window [s] over which Fig. 7 draws the range of the fast sine acceleration (its envelope).
FIG7_ENVELOPE_WINDOW = 5e-3


def _envelope(t: ArrayLike, x: ArrayLike, window: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_start, min, max)`` of ``x`` over consecutive windows of ``window`` s."""
    t, x = np.asarray(t, float), np.asarray(x, float)
    edges = np.arange(t[0], t[-1] + window, window)
    k = np.searchsorted(t, edges)
    parts = [(t[a], x[a:b].min(), x[a:b].max()) for a, b in zip(k[:-1], k[1:]) if b > a]
    t0, lo, hi = (np.array(v) for v in zip(*parts))
    return np.append(t0, t[-1]), np.append(lo, lo[-1]), np.append(hi, hi[-1])


def draw_fig7(res: Mapping[str, Mapping[str, Any]], rho: float = RHO) -> Figure:
    """The Fig. 7 matplotlib figure of ``fig7`` from its simulations ``res[kind]`` (not saved,
    not closed). Each pattern has one colour in all panels; its Corollary-1 bound is dashed in
    the same colour."""
    plt = _plt()
    fig, ax = plt.subplots(3, 1, figsize=(8, 8.5), sharex=True, layout="constrained")
    for k, style, lw_gamma in (("sine", "-", 0.6), ("unstable", ":", 1.3)):
        r = res[k]
        col = FIG7_COLOURS[k]
        lo = np.where(r["t"] < 0.1, 4.0, 4.0)
        hi = np.where(r["t"] < 0.1, 30.0, 20.0)
        bound = np.array([rebound_bound(h, v, rho, a, b) for h, v, a, b in zip(r["h"], r["nu"], lo, hi)])
        V = np.array([lyapunov(h, v, rho, a, b) for h, v, a, b in zip(r["h"], r["nu"], lo, hi)])
        label = f"{k} (Zeno time {r['zeno_time']:.3f} s)" if r["zeno_time"] else k
        ax[0].plot(r["t"], 1e3 * r["h"], style, color=col, label=label)
        ax[0].plot(r["t"], 1e3 * np.minimum.accumulate(bound), "--", color=col, lw=0.8,
                   label=f"Corollary 1 bound, {k}")
        ax[1].plot(r["t"], V, style, color=col, label=k)
        if k == "sine":   # a 200 Hz sine fills the panel as a solid block: its envelope instead
            t_env, g_lo, g_hi = _envelope(r["t"], r["gamma"], FIG7_ENVELOPE_WINDOW)
            ax[2].fill_between(t_env, g_lo, g_hi, step="post", color=col, alpha=0.3, lw=0,
                               label=f"sine: range over each {1e3 * FIG7_ENVELOPE_WINDOW:g} ms")
        else:
            ax[2].step(r["t"], r["gamma"], where="post", color=col, lw=lw_gamma, label=k, zorder=3)
    t_all = res["sine"]["t"]
    ax[2].step(t_all, np.where(t_all < 0.1, 30.0, 20.0), where="post", color="0.3", lw=0.8, ls="--",
               label="bounds: [4, 30] in P3, [4, 20] in P4")
    ax[2].axhline(4.0, color="0.3", lw=0.8, ls="--")
    ax[0].axhline(1e3 * TABLE_I["h_max"], color="0.5", lw=0.8, label=f"h_max = {1e3 * TABLE_I['h_max']:g} mm")
    ax[0].set_ylabel("h [mm]")
    ax[0].set_ylim(0, 40)
    ax[0].legend(fontsize=8, ncol=2)
    ax[1].set_ylabel("Lyapunov V (21) [m^(1/2)]")
    ax[1].legend(fontsize=8)
    ax[2].legend(fontsize=8, loc="upper center")
    ax[2].set_ylim(0, 34)
    # the sine itself, 30 ms of it (above the P4 band, after the unstable pattern's Zeno time)
    r = res["sine"]
    zoom = (r["t"] >= 0.40) & (r["t"] <= 0.43)
    inset = ax[2].inset_axes([0.74, 0.64, 0.25, 0.33])
    inset.plot(1e3 * r["t"][zoom], r["gamma"][zoom], color=FIG7_COLOURS["sine"], lw=0.8)
    inset.set_title("sine, 30 ms", fontsize=7, pad=2)
    inset.tick_params(labelsize=6)
    inset.set_xlabel("t [ms]", fontsize=6, labelpad=1)
    ax[2].set_ylabel("gamma [m/s^2]")
    ax[2].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    fig.suptitle(f"Fig. 7: Example 1, x(0) = [0, 0.9], rho = {rho:g} (dashed: Corollary 1 bound)")
    return fig


def fig7(out: str | os.PathLike[str], rho: float = RHO) -> dict[str, Any]:
    """Example 1 / Fig. 7: noisy (fast sine) and most unstable accelerations from x(0) = [0, 0.9];
    height with the Corollary-1 bounds, Lyapunov value (21) with the P3 and P4 bounds."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = {k: simulate_relative_ball((0.0, 0.9), rho, example1_bounds, kind=k, duration=0.5) for k in ("sine", "unstable")}
    # Corollary 1 with the conservative Example-1 bounds: [4, 30] in P3, [4, 20] in P4.
    fig = draw_fig7(res, rho)
    fig.savefig(out / "fig07_example1.png", dpi=110)
    plt.close(fig)
    np.savez(out / "fig07_example1.npz", allow_pickle=True, **{f"{k}_{q}": v for k, r in res.items() for q, v in r.items() if isinstance(v, np.ndarray)})
    return {k: r["zeno_time"] for k, r in res.items()}


def _grid(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    x1 = np.linspace(*X1_RANGE, n)
    x2 = np.linspace(*X2_RANGE, n)
    X1, X2 = np.meshgrid(x1, x2)
    return x1, x2, X1, X2


def zeno_contours(out: str | os.PathLike[str], name: str, gmin: float, gmax: float, t_f: float, *, rho: float = RHO,
                  rho_trend: float = 0.2, n: int = 161, title: str = "") -> dict[str, Any]:
    """Contours of the maximal Zeno time (27) over x(0) (Figs. 8 and 15): solid Z_max = t_f, and
    the same contour for a smaller restitution (dash-dotted); marks Corollary 2's x2_rob."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x1, x2, X1, X2 = _grid(n)
    Z = np.asarray(zeno_time_max(X1, X2, rho, gmin, gmax))
    Zt = np.asarray(zeno_time_max(X1, X2, rho_trend, gmin, gmax))
    v_rob = float(robust_initial_velocity(rho, gmin, gmax, t_f))
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    cs = ax.contourf(X2, 1e3 * X1, Z, levels=20, cmap="viridis")
    fig.colorbar(cs, label="Z_max [s]")
    ax.contour(X2, 1e3 * X1, Z, [t_f], colors="w", linewidths=2)
    ax.contour(X2, 1e3 * X1, Zt, [t_f], colors="w", linestyles="-.", linewidths=1.2)
    ax.axvline(v_rob, color="r", ls=":", label=f"Corollary 2: x2_rob = {v_rob:.3f} m/s")
    ax.plot([], [], "w-", lw=2, label=f"Z_max = {t_f:g} s, rho = {rho:g}")
    ax.plot([], [], "w-.", lw=1.2, label=f"Z_max = {t_f:g} s, rho = {rho_trend:g}")
    ax.set_xlabel("x2(0) [m/s]")
    ax.set_ylabel("x1(0) [mm]")
    # below the axes (the contours fill the whole plane); grey so that the white lines show
    fig.legend(*ax.get_legend_handles_labels(), fontsize=8, loc="outside lower center", ncol=3, facecolor="0.55",
               labelcolor="w", framealpha=1.0)
    ax.set_title(title or f"Z_max, gamma in [{gmin:g}, {gmax:g}], rho = {rho}; solid Z_max = {t_f} s, dash-dot rho = {rho_trend}",
                 fontsize=9)
    fig.savefig(out / f"{name}.png", dpi=110)
    plt.close(fig)
    np.savez(out / f"{name}.npz", x1=x1, x2=x2, Z_max=Z, Z_max_trend=Zt, v_rob=v_rob)
    return dict(x1=x1, x2=x2, Z_max=Z, max_Z=float(Z.max()), v_rob=v_rob,
                admissible_fraction=float(np.mean(Z < t_f)))


def fig8(out: str | os.PathLike[str], **kw: Any) -> dict[str, Any]:
    """Fig. 8: ``zeno_contours`` for Example 1 (gamma in [20, 30] m/s^2, t_f = 0.1 s)."""
    return zeno_contours(out, "fig08_zeno_contours", 20.0, 30.0, 0.1,
                         title="Fig. 8: Z_max (27), gamma in [20, 30], rho = 0.35; solid: Z_max = 0.1 s", **kw)


def fig15(out: str | os.PathLike[str], **kw: Any) -> dict[str, Any]:
    """Fig. 15: ``zeno_contours`` for Example 3 (gamma in [29.5, 49.5] m/s^2, t_f = 0.101 s)."""
    return zeno_contours(out, "fig15_zeno_contours_example3", 29.5, 49.5, 0.101,
                         title="Fig. 15: Z_max (27), gamma in [29.5, 49.5], rho = 0.35; solid: Z_max = 0.101 s", **kw)


def fig11(out: str | os.PathLike[str], rho: float = RHO, t_f: float = 0.1, n: int = 121) -> dict[str, Any]:
    """Fig. 11: maximal rebound height (24) at the end of P3 (t' = t_f) over x(0), with the state
    at t_f from the most unstable acceleration in [20, 30] m/s^2 (closed form); contours 0 mm
    (contact established in P3) and 5 mm."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x1, x2, X1, X2 = _grid(n)
    hf, vf, _ = most_unstable_flow(X1, X2, t_f, rho, 20.0, 30.0)
    R = 1e3 * np.asarray(rebound_bound(hf, vf, rho, 20.0, 30.0))
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    cs = ax.contourf(X2, 1e3 * X1, np.minimum(R, 20.0), levels=20, cmap="magma")
    fig.colorbar(cs, label="rebound bound at t_f [mm] (clipped at 20)")
    ax.contour(X2, 1e3 * X1, R, [1e-6], colors="c", linewidths=2)
    ax.contour(X2, 1e3 * X1, R, [5.0], colors="c", linestyles="-.", linewidths=1.2)
    ax.plot([], [], "c-", lw=2, label="bound = 0 mm (contact in P3)")
    ax.plot([], [], "c-.", lw=1.2, label="bound = 5 mm")
    fig.legend(*ax.get_legend_handles_labels(), fontsize=8, loc="outside lower center", ncol=2)
    ax.set_xlabel("x2(0) [m/s]")
    ax.set_ylabel("x1(0) [mm]")
    ax.set_title("Fig. 11: rebound bound (24) at t_f = 0.1 s; solid: 0 mm, dash-dot: 5 mm", fontsize=9)
    fig.savefig(out / "fig11_rebound_contours.png", dpi=110)
    plt.close(fig)
    np.savez(out / "fig11_rebound_contours.npz", x1=x1, x2=x2, rebound_mm=R)
    return dict(x1=x1, x2=x2, rebound_mm=R, zero_fraction=float(np.mean(R <= 1e-6)))


def draw_fig13_14(plan: PlanResult, sk: Mapping[str, Any]) -> tuple[Figure, Figure]:
    """The Fig. 13 and Fig. 14 matplotlib figures of ``fig13_14_plan`` from the plan and the
    standard-kinematics comparison (not saved, not closed): ``(fig13, fig14)``. The arm frames
    are drawn in the robot's plane of motion u-w (world x-z, base at the origin) and coloured
    by time."""
    plt = _plt()
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    for i in range(2):
        ax[i].plot(plan.t, plan.tau[i], label="augmented kinematics (planned)")
        ax[i].plot(sk["t"], sk["tau"][i], "--", label="standard kinematics")
        lim = TABLE_I["tau_max"][i]
        ax[i].axhline(lim, color="r", lw=0.8, label="torque limit (Table I)")
        ax[i].axhline(-lim, color="r", lw=0.8)
        ax[i].set_ylabel(f"tau_{i + 1} [Nm]")
        ax[i].grid(alpha=0.3)
    ax[0].legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 0.08))  # between the data and -tau_max
    ax[1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 13: P3 torques (gamma* = {plan.gamma:.1f} m/s^2, t_f = {plan.t_f:.3f} s)")
    fig14, ax = plt.subplots(1, 2, figsize=(11, 4.5), layout="constrained")
    ax[0].plot(plan.t, 1e3 * plan.q3)
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("q3 [mm]")
    ax[0].set_title("virtual prismatic joint (36)", fontsize=9)
    ax[0].grid(alpha=0.3)
    robot_l1 = TABLE_I["l1"]
    norm = Normalize(float(plan.t[0]), float(plan.t[-1]))
    cmap = plt.cm.viridis
    for k in range(0, plan.t.size, 7):
        q1, q2 = plan.q[:, k]
        elbow = robot_l1 * np.array([np.cos(q1), np.sin(q1)])
        tip = elbow + (TABLE_I["l2"] + plan.q3[k]) * np.array([np.cos(q1 + q2), np.sin(q1 + q2)])
        ax[1].plot([0, elbow[0], tip[0]], [0, elbow[1], tip[1]], "-o", ms=2, color=cmap(norm(plan.t[k])))
    ax[1].plot(plan.end_effector[1], plan.end_effector[2], "k--", lw=0.8, label="end-effector path (17)")
    ax[1].plot(0.0, 0.0, "ks", ms=6, label="base (joint 1)")
    ax[1].set_aspect("equal")
    ax[1].set_xlabel("u [m]")
    ax[1].set_ylabel("w [m]")
    ax[1].legend(fontsize=8, loc="lower right")
    ax[1].grid(alpha=0.3)
    fig14.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax[1], label="t [s] (P3)")
    ax[1].set_title("Fig. 14: arm frames during P3 (plane of motion u-w)", fontsize=9)
    return fig, fig14


def fig13_14_plan(out: str | os.PathLike[str], settings: CatchSettings | None = None) -> dict[str, Any]:
    """Figs. 13-14: the Example 3 plan (P3): joint torques with the augmented kinematics against
    the standard kinematics (q3 = 0) at the same gamma, t_f, and the virtual joint q3(t)."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_following_motion(settings)
    sk = standard_kinematics_violations(plan)
    fig13, fig14 = draw_fig13_14(plan, sk)
    fig13.savefig(out / "fig13_torques.png", dpi=110)
    fig14.savefig(out / "fig14_virtual_joint.png", dpi=110)
    plt.close(fig13)
    plt.close(fig14)
    np.savez(out / "fig13_14_plan.npz", t=plan.t, q=plan.q, qdot=plan.qdot, tau=plan.tau, q3=plan.q3, p=plan.p,
             t_f=plan.t_f, gamma=plan.gamma, objective=plan.objective, tau_standard=sk["tau"])
    return dict(status=plan.status, success=plan.success, solver=plan.solver, objective=plan.objective,
                gamma=plan.gamma, t_f=plan.t_f, p=plan.p, sk_excess=sk["excess"], paper=PAPER_EXAMPLE_3)


def fig19(out: str | os.PathLike[str], rates: Mapping[str, Mapping[str, Any]], route: str = "relative") -> Path:
    """Fig. 19: successful trials per set (project, ``route``) beside Table III."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(rates)
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.bar(x - 0.2, [100 * rates[n]["rate"] for n in names], 0.4, label=f"project ({'relative 1-D' if route == 'relative' else 'full-diagram'} route)")
    ax.bar(x + 0.2, [100 * PAPER_TABLE_III[n] / 80 for n in names], 0.4, label="paper (Table III, robot)")
    ax.set_xticks(x, [f"x_{n}(0)" for n in names])
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 105)
    fig.legend(*ax.get_legend_handles_labels(), fontsize=8, loc="outside lower center", ncol=2)  # bars reach 100 %
    ax.set_title(f"Fig. 19: success rates ({rates[names[0]]['trials']} trials per set)", fontsize=9)
    path = out / ("fig19_success_rates.png" if route == "relative" else f"fig19_success_rates_{route}.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def fig9(out: str | os.PathLike[str], scenarios: Sequence[str] = ("a", "b", "c", "d")) -> dict[str, dict[str, Any]]:
    """Fig. 9: relative acceleration gamma(t) (in flight) and distance h(t) for the Example 2
    scenarios, with the unperturbed reference "0" dashed."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = {s: example2(s) for s in ("0",) + tuple(scenarios)}
    fig, ax = plt.subplots(2, len(scenarios), figsize=(3.2 * len(scenarios), 5), sharex=True, squeeze=False)
    for j, s in enumerate(scenarios):
        r = res[s]
        ax[0, j].plot(res["0"]["t"], res["0"]["gamma"], color="0.5", lw=0.6, ls="--", label="reference (0)")
        ax[0, j].plot(r["t"], r["gamma"], lw=0.8)
        ax[0, j].axhspan(r["gamma_star"] - 5, r["gamma_star"] + 5, color="0.9", label="gamma* ± 5")
        ax[0, j].set_ylim(0, 60)
        ax[0, j].set_title(f"({s}) " + ("v_perp = %+.1f m/s" % EXAMPLE2_SCENARIOS[s]["v_perp"] if EXAMPLE2_SCENARIOS[s]["omega"] == 0
                                        else "omega = %g rad/s" % EXAMPLE2_SCENARIOS[s]["omega"]), fontsize=9)
        ax[1, j].plot(r["t"], 1e3 * r["h"], lw=0.8)
        ax[1, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("gamma [m/s^2] (flight)")
    ax[1, 0].set_ylabel("h [mm]")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "fig09_example2.png", dpi=110)
    plt.close(fig)
    return res


def format_ball_in_box(ball_in_box: ArrayLike) -> str:
    """The ball position [x, z] in the box frame [m] as "(x, z) mm" with 0.1 mm resolution."""
    x, z = (float(v) for v in np.ravel(ball_in_box)[:2])
    return f"({1e3 * x:.1f}, {1e3 * z:.1f}) mm"


def draw_throw_and_catch(result: ThrowCatchResult) -> Figure:
    """The Fig. 17 matplotlib figure of ``plot_throw_and_catch`` (not saved, not closed): left
    the snapshots of both robots and the ball in the plane u-w (legend below the axes), right
    the catcher's joint errors [mrad] and the workspace error of the box point [mm] during P3
    on separate axes."""
    plt = _plt()
    rb = CatchingRobot()
    plan = result.plan
    fig = plt.figure(figsize=(13, 5.6), layout="constrained")
    gs = fig.add_gridspec(2, 2, width_ratios=(1.7, 1.0))
    a = fig.add_subplot(gs[:, 0])
    b = fig.add_subplot(gs[0, 1])
    w = fig.add_subplot(gs[1, 1], sharex=b)
    a.plot(result.ball_uw[0], result.ball_uw[1], "k-", lw=0.8, label="ball")
    a.plot(*np.array([plan.path.position(t) for t in np.linspace(plan.t_r, plan.p3.t_f, 50)]).T, "k:", lw=0.8,
           label="planned flight path")
    times = [plan.t_r - plan.p1.duration, plan.t_r - 0.3, plan.t_r, 0.0, plan.p3.t_f, plan.t_end]
    for k, t in enumerate(times):
        i = int(np.argmin(np.abs(result.t - t)))
        c = plt.cm.viridis(k / (len(times) - 1))
        for q, sign, base in ((result.catcher_q[:, i], 1.0, 0.0), (result.thrower_q[:, i], -1.0, plan.u_T)):
            e1 = rb.l1 * np.array([np.cos(q[0]), np.sin(q[0])])
            e2 = e1 + (rb.l2 + 0.015) * np.array([np.cos(q.sum()), np.sin(q.sum())])
            pts = np.array([[0, 0], e1, e2])
            a.plot(base + sign * pts[:, 0], pts[:, 1], "-o", color=c, ms=3, lw=1.5)
        a.plot(*result.ball_uw[:, i], "o", color=c, ms=6, label=f"t = {t:+.3f} s")
    a.set_aspect("equal")
    a.set_xlabel("u [m]")
    a.set_ylabel("w [m]")
    a.set_title("throw (left robot) and catch (right robot)", fontsize=10)
    a.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=4,
             title="lines: ball; markers and arms: snapshot at time t", title_fontsize=8)
    a.grid(alpha=0.3)
    p3_mask = (result.t >= 0) & (result.t <= plan.p3.t_f)
    err = result.catcher_q[:, p3_mask] - result.catcher_q_desired[:, p3_mask]
    b.plot(result.t[p3_mask], 1e3 * err[0], label="joint 1")
    b.plot(result.t[p3_mask], 1e3 * err[1], label="joint 2")
    b.set_ylabel("joint error q - q_d [mrad]")
    b.set_title(f"P3 tracking, PD K_P = {K_P:g}, K_D = {K_D:g} at 1 kHz", fontsize=10)
    b.legend(fontsize=8)
    b.tick_params(labelbottom=False)
    p = rb.contact_point(result.catcher_q[:, p3_mask])
    pd = rb.contact_point(result.catcher_q_desired[:, p3_mask])
    w.plot(result.t[p3_mask], 1e3 * np.linalg.norm(p - pd, axis=0), "k-", label="box point |p - p_d|")
    w.set_ylabel("workspace error [mm]")
    w.set_xlabel("t [s] (P3)")
    w.set_ylim(bottom=0.0)
    w.legend(fontsize=8)
    for x in (b, w):
        x.grid(alpha=0.3)
    fig.suptitle(f"Fig. 17: success: {result.success}; ball in box at {format_ball_in_box(result.ball_in_box)} "
                 f"(box frame x, z); {result.real_time_factor:.2f}x real time")
    return fig


def plot_throw_and_catch(result: ThrowCatchResult, path: str | os.PathLike[str]) -> None:
    """Fig. 17-like snapshots of both robots and the ball path, and Fig. 20-like catcher joint
    errors during P3 (workspace error of the box point too)."""
    plt = _plt()
    fig = draw_throw_and_catch(result)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def draw_online_catch(offline: OnlineCatchResult, online: OnlineCatchResult) -> Figure:
    """Online catching (not in the paper): the ball and the box point in the plane of flight for
    the offline plan and with re-planning (left), the release estimate's error in speed and angle
    with its 2-sigma band and the plan switch times (right). ``OnlineCatchResult`` objects of the same
    throw."""
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4), layout="constrained")
    a = ax[0]
    for r, name, style in ((offline, "offline plan", "--"), (online, "camera + re-planning", "-")):
        sel = r.t >= -0.6
        a.plot(r.ball_position[sel, 0], r.ball_position[sel, 1], style, color="C0", lw=1.0,
               label=f"ball ({name}): {'caught' if r.success else 'missed'}")
        a.plot(r.box_position[sel, 0], r.box_position[sel, 1], style, color="C3", lw=1.2, label=f"box point ({name})")
    a.set_xlabel("u [m]")
    a.set_ylabel("w [m]")
    a.set_aspect("equal")
    # the workspace: a missed ball falls on (there is no floor in the model)
    top = float(np.max(online.ball_position[:, 1])) + 0.15
    a.set_xlim(float(np.min(online.ball_position[:, 0])) - 0.1, 1.0)
    a.set_ylim(-0.3, top)
    a.grid(alpha=0.3)
    a.legend(fontsize=7, loc="lower left")
    a.set_title("plane of flight (catcher base at the origin)", fontsize=9)
    if online.estimates:
        t = np.array([e[0] for e in online.estimates])
        E = np.array([e[1] for e in online.estimates])
        C = np.array([e[2] for e in online.estimates])
        for k, (i, label, scale, unit) in enumerate(((2, "speed nu_r", 1.0, "m/s"), (3, "angle alpha_r", 1e3, "mrad"))):
            b = ax[1 + k]
            err = (E[:, i] - online.true_release[i]) * scale
            sd = np.sqrt(np.maximum(C[:, i, i], 0.0)) * scale
            b.fill_between(t, -2 * sd, 2 * sd, color="0.85", label="±2 sigma (estimator)")
            b.plot(t, err, color="C2", label="estimate - truth")
            for p in online.plans:
                b.axvline(p["switch_time"] if p["success"] else p["time"], color="C1" if p["success"] else "0.6",
                          lw=0.8, ls="-" if p["success"] else ":")
            b.plot([], [], color="C1", lw=0.8, label="plan switch")
            b.plot([], [], color="0.6", lw=0.8, ls=":", label="refused re-plan")
            b.set_xlabel("t [s] (0: start of P3)")
            b.set_ylabel(f"{label} error [{unit}]")
            lim = 4 * max(float(np.median(sd)), float(np.abs(err[-1])), 1e-12)
            b.set_ylim(-lim, lim)
            b.grid(alpha=0.3)
            b.legend(fontsize=7, loc="upper right")
    fig.suptitle("Online catching: a human-like throw seen by the camera (not in the paper)")
    return fig


def plot_online_catch(offline: OnlineCatchResult, online: OnlineCatchResult, path: str | os.PathLike[str]) -> Path:
    """``draw_online_catch`` saved to ``path``."""
    plt = _plt()
    fig = draw_online_catch(offline, online)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
