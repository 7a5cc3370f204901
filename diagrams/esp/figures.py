"""Figures of Keppler et al. (T-RO 2018) from the library: Figs. 5-6 (gain analysis), 12-13
(impact experiment), 14 (tracking), 15 (disturbance while moving), the quasi-rigid limit and
the settle-time table. Each function writes PNG and NPZ files into ``out`` and returns data.
"""
from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from diagrams.esp.experiments import (
    CONTROLLERS,
    SETTLE_DWELL,
    SIMULATOR_CONFIG,
    STIFFNESSES,
    ExperimentResult,
    ImpactParams,
    run_disturbance_experiment,
    run_impact_experiment,
    run_tracking_experiment,
)
from systems.common.failures import DRIBBLING, failure_counts
from systems.common.markdown import md_table
from systems.common.simulation import SimulatorSettings
from systems.elastic.arm import ArmParams, ElasticJointArm, hasy_arm_params
from systems.elastic.baselines import PDPlus
from systems.elastic.esp import ConstantDamping, EspController
from systems.elastic.gains import K_REF, M_REF, esp_gains, fl_gains, fl_reference_gains
from systems.elastic.springs import LinearSpring, SpringSet
from systems.elastic.trajectory import SinusoidTrajectory

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


_logger = logging.getLogger(__name__)


def _log(msg: str) -> None:
    _logger.info(msg)


def fig5_6_gains(out: str | os.PathLike[str], n: int = 60) -> dict[str, Any]:
    """Figs. 5-6: ESP gains k^d and FL gains k^f over M in [0.01, 1.1] kg m^2 and
    K in [40, 900] Nm/rad (log colour scale), and cuts through (M_ref, K_ref)."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    M = np.geomspace(0.01, 1.1, n)
    K = np.geomspace(40.0, 900.0, n)
    MM, KK = np.meshgrid(M, K)
    kd = esp_gains(MM, KK)
    kf = fl_gains(MM, KK, fl_reference_gains())
    fig, ax = plt.subplots(2, 4, figsize=(15, 7.5), layout="constrained", sharex=True, sharey=True)
    names = ("k1 (q) [Nm/rad]", "k2 (qdot) [Nm s/rad]", "k3 (qddot) [Nm s^2/rad]", "k4 (q^(3)) [Nm s^3/rad]")
    for i in range(4):
        for row, (kk, label) in enumerate(((kd, "ESP k^d"), (kf, "FL k^f"))):
            a = ax[row, i]
            vals = np.abs(kk[..., i])
            pc = a.pcolormesh(M, K, np.log10(np.maximum(vals, 1e-6)), shading="auto", cmap="viridis",
                              vmin=np.log10(max(np.abs(kf[..., i]).min(), 1e-6)), vmax=np.log10(np.abs(kf[..., i]).max()))
            a.set_xscale("log")
            a.set_yscale("log")
            a.plot(M_REF, K_REF, "wo", mec="k")
            a.set_title(f"{label}: {names[i]}", fontsize=9)
            if row == 1:
                a.set_xlabel("M [kg m^2]")
            if i == 0:
                a.set_ylabel("K [Nm/rad]")
        # both rows of a column share the colour scale: one bar under the column, clear of its neighbours
        unit = names[i][names[i].index("["):]
        fig.colorbar(pc, ax=ax[:, i], location="bottom", shrink=0.9, aspect=30,
                     label=f"log10 |k{i + 1}| (k{i + 1} in {unit[1:-1]})")
    fig.suptitle("Fig. 5: full-state-feedback gains, ESP vs feedback linearisation (equal at the white dot)")
    fig.savefig(out / "fig05_gains.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(2, 4, figsize=(15, 6), layout="constrained")
    for i in range(4):
        ax[0, i].loglog(M, np.abs(esp_gains(M, K_REF)[..., i]), label="ESP")
        ax[0, i].loglog(M, np.abs(fl_gains(M, K_REF, fl_reference_gains())[..., i]), label="FL")
        ax[0, i].axvline(M_REF, color="0.6", ls=":")
        ax[0, i].set_xlabel("M [kg m^2] (K = K_ref)")
        ax[1, i].loglog(K, np.abs(esp_gains(M_REF, K)[..., i]), label="ESP")
        ax[1, i].loglog(K, np.abs(fl_gains(M_REF, K, fl_reference_gains())[..., i]), label="FL")
        ax[1, i].axvline(K_REF, color="0.6", ls=":")
        ax[1, i].set_xlabel("K [Nm/rad] (M = M_ref)")
        ax[0, i].set_title(names[i], fontsize=9)
        ax[0, i].set_ylabel(f"|k{i + 1}|")
        ax[1, i].set_ylabel(f"|k{i + 1}|")
        for a in ax[:, i]:
            a.grid(alpha=0.3, which="both")
    ax[0, 0].legend()
    fig.suptitle("Fig. 6: cuts through the reference point (|gain|, log scales)")
    fig.savefig(out / "fig06_gain_cuts.png", dpi=110)
    plt.close(fig)
    np.savez(out / "fig05_06_gains.npz", M=M, K=K, k_esp=kd, k_fl=kf)
    return dict(M=M, K=K, k_esp=kd, k_fl=kf,
                ranges={"esp": [(float(np.abs(kd[..., i]).min()), float(np.abs(kd[..., i]).max())) for i in range(4)],
                        "fl": [(float(kf[..., i].min()), float(kf[..., i].max())) for i in range(4)]})


def format_settle_time(settle_time: float, unit: str = "", failure: str | None = None) -> str:
    """Settle time as written in the figures and the settle table: the failure's name when the
    run failed (``failure``, or a NaN settle time), "not settled" when the run does not show the
    errors staying in the band before its end (inf), else three decimals followed by ``unit``
    (e.g. " s")."""
    if failure is not None or np.isnan(settle_time):
        return f"{failure or 'run'} failed"
    return "not settled" if not np.isfinite(settle_time) else f"{settle_time:.3f}{unit}"


def joint_labels(n: int) -> list[str]:
    """The legend's joint names; the fifth joint of the HASy-like arm is its wrist, whose motor
    (BAVS, 4 Nm) the tables leave out of their peak torques (joints 1-4, 65 Nm)."""
    return [f"joint {k + 1}" + (" (wrist, 4 Nm motor: not in the table's peak |u|)" if k == 4 else "")
            for k in range(n)]


def _joint_legend(fig, lines, **kw):
    """One legend for the whole figure naming the joints (the line colours are the same in
    every panel), outside the axes."""
    kw.setdefault("loc", "outside lower center")
    return fig.legend(lines, joint_labels(len(lines)), ncol=len(lines), fontsize=8, **kw)


def draw_impact_figures(res: dict[tuple[str, str], ExperimentResult], controllers: Sequence[str],
                        stiffnesses: Sequence[str]) -> tuple[Figure, Figure]:
    """The Fig. 12 and Fig. 13 matplotlib figures of ``fig12_13_impact`` from its results
    ``res[(controller, stiffness)]``; returns ``(fig12, fig13)`` (not saved, not closed)."""
    plt = _plt()
    fig, ax = plt.subplots(2 * len(stiffnesses), len(controllers), figsize=(4.2 * len(controllers), 3.0 * 2 * len(stiffnesses) + 0.5),
                           sharex=True, squeeze=False, layout="constrained")
    lines = []
    for i, s in enumerate(stiffnesses):
        for j, c in enumerate(controllers):
            r = res[(c, s)]
            a, b = ax[2 * i, j], ax[2 * i + 1, j]
            lines = a.plot(r.t, r.error_deg.T)
            a.axhspan(-1, 1, color="0.9")
            a.set_ylim(-10, 10)
            a.set_title(f"{c}, {s}: settle time {format_settle_time(r.settle_time, ' s', r.failure)}", fontsize=9)
            a.set_ylabel("q - q_d [deg]")
            b.plot(r.t, r.u.T)
            b.set_ylabel("u [Nm]")
    for a in ax[-1]:
        a.set_xlabel("t [s]")
    _joint_legend(fig, lines)
    fig.suptitle("Fig. 12: impact on the forearm (3 kg pendulum); ±1 deg band shaded")
    # Fig. 13: local stiffness kappa(theta - q) of each joint (ESP+ runs)
    n = len(stiffnesses)
    fig13, ax = plt.subplots(1, n, figsize=(max(8.0, 5.0 * n), 4.8), squeeze=False, layout="constrained")
    for i, s in enumerate(stiffnesses):
        c = "esp+" if "esp+" in controllers else controllers[0]
        r = res[(c, s)]
        S = SpringSet(hasy_arm_params(s).springs)
        kap = np.array([S.stiffness(r.theta[:, k] - r.q[:, k]) for k in range(r.t.size)]).T
        lines = ax[0, i].semilogy(r.t, kap.T)
        ax[0, i].set_title(f"local stiffness, {c}, {s}", fontsize=9)
        ax[0, i].set_xlabel("t [s]")
        ax[0, i].set_ylabel("kappa [Nm/rad]")
        ax[0, i].grid(alpha=0.3, which="both")
    _joint_legend(fig13, lines)
    fig13.suptitle("Fig. 13: local joint stiffness during the impact experiment", fontsize=11)
    return fig, fig13


def fig12_13_impact(out: str | os.PathLike[str], controllers: Sequence[str] = CONTROLLERS,
                    stiffnesses: Sequence[str] = STIFFNESSES, duration: float = 2.0,
                    impact: ImpactParams = ImpactParams(),
                    simulator_config: SimulatorSettings = SIMULATOR_CONFIG) -> dict[str, Any]:
    """Figs. 12-13: impact experiment; link errors and motor torques per controller and stiffness,
    local spring stiffness over time; returns the results and a settle-time table."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res: dict[tuple[str, str], ExperimentResult] = {}
    for s in stiffnesses:
        for c in controllers:
            _log(f"impact experiment: {c}, {s}")
            res[(c, s)] = run_impact_experiment(controller=c, stiffness=s, duration=duration, impact=impact,
                                                simulator_config=simulator_config)
            res[(c, s)].save(out / f"impact_{c.replace('+', 'plus')}_{s}.npz")
    fig12, fig13 = draw_impact_figures(res, controllers, stiffnesses)
    fig12.savefig(out / "fig12_impact.png", dpi=100)
    fig13.savefig(out / "fig13_local_stiffness.png", dpi=100)
    plt.close(fig12)
    plt.close(fig13)
    table = settle_table_markdown(res, controllers, stiffnesses)
    (out / "impact_settle_times.md").write_text(table)
    return dict(results=res, table=table)


def settle_table_markdown(res: dict[tuple[str, str], ExperimentResult], controllers: Sequence[str],
                          stiffnesses: Sequence[str]) -> str:
    """The settle-time table of ``fig12_13_impact`` (markdown): settle time and peak |u| of joints
    1-4 per stiffness and controller, and the run counts."""
    rows = []
    for s in stiffnesses:
        cells = [s]
        for c in controllers:
            r = res[(c, s)]
            st = format_settle_time(r.settle_time, failure=r.failure)
            cells.append(f"{st} / {np.max(r.peak_torque[:4]):.1f}")
        rows.append(cells)
    lines = md_table(["stiffness"] + [f"{c}: settle [s] / peak |u| joint 1-4 [Nm]" for c in controllers],
                     rows).splitlines()
    runs = [res[(c, s)] for s in stiffnesses for c in controllers]
    counts = failure_counts((r.failure for r in runs), DRIBBLING)
    settled = sum(r.failure is None and r.settled for r in runs)
    lines.append("")
    lines.append("Settle time: from the end of the impact pulse until every joint stays within +-1 deg "
                 f"(paper: < 0.25 s for ESP and ESP+ at medium stiffness); \"not settled\": the errors are not seen "
                 f"inside the band for the last {SETTLE_DWELL:g} s of the run. Peak |u| is limited to 65 Nm. "
                 f"Runs: {settled} settled, {counts['ok'] - settled} not settled, {counts['controller']} controller "
                 "failures (ESP's fixed point (38) not solved; the run stopped there).")
    return "\n".join(lines) + "\n"


def draw_tracking_figures(track: dict[str, ExperimentResult], track_f: dict[str, ExperimentResult],
                          dist: dict[str, ExperimentResult], controllers: Sequence[str]) -> tuple[Figure, Figure]:
    """The Fig. 14 and Fig. 15 matplotlib figures of ``fig14_15_tracking`` (not saved, not
    closed): ``(fig14, fig15)``."""
    plt = _plt()
    fig, ax = plt.subplots(3, len(controllers), figsize=(4.4 * len(controllers), 8.5), sharex=True, squeeze=False,
                           layout="constrained")
    lines = []
    for j, c in enumerate(controllers):
        lines = ax[0, j].plot(track[c].t, np.degrees(track[c].q_desired).T)
        ax[0, j].set_title(f"{c}: desired", fontsize=9)
        ax[1, j].plot(track[c].t, track[c].error_deg.T)
        ax[1, j].set_title(f"error, ideal plant: max {max(track[c].metadata['max_error_deg']):.3g} deg", fontsize=9)
        ax[2, j].plot(track_f[c].t, track_f[c].error_deg.T)
        ax[2, j].set_title(f"error, unmodelled friction: max {max(track_f[c].metadata['max_error_deg']):.3g} deg",
                           fontsize=9)
        ax[2, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("q_d [deg]")
    ax[1, 0].set_ylabel("q - q_d [deg]")
    ax[2, 0].set_ylabel("q - q_d [deg]")
    _joint_legend(fig, lines)
    peak = ", ".join(f"{v:.0f}" for v in np.ravel(track[controllers[0]].metadata["peak_speed_deg"]))
    fig.suptitle(f"Fig. 14: tracking, peak joint speeds ({peak}) deg/s")
    fig15, ax = plt.subplots(2, len(controllers), figsize=(4.4 * len(controllers), 6), sharex=True, squeeze=False,
                             layout="constrained")
    for j, c in enumerate(controllers):
        r = dist[c]
        lines = ax[0, j].plot(r.t, r.error_deg.T)
        ax[0, j].axhspan(-1, 1, color="0.9")
        ax[0, j].set_title(f"{c}: back in ±1 deg after the push: {format_settle_time(r.settle_time, ' s', r.failure)}",
                           fontsize=9)
        ax[1, j].plot(r.t, r.joint_torque.T)
        ax[1, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("q - q_d [deg]")
    ax[1, 0].set_ylabel("joint torque [Nm]")
    _joint_legend(fig15, lines)
    fig15.suptitle("Fig. 15: push on the forearm while moving; ±1 deg band shaded")
    return fig, fig15


def fig14_15_tracking(out: str | os.PathLike[str], controllers: Sequence[str] = CONTROLLERS, stiffness: str = "medium",
                      simulator_config: SimulatorSettings = SIMULATOR_CONFIG) -> dict[str, Any]:
    """Fig. 14 (tracking with the paper's joint speeds, ideal and with unmodelled motor friction)
    and Fig. 15 (push while moving)."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    track: dict[str, ExperimentResult] = {}
    track_f: dict[str, ExperimentResult] = {}
    dist: dict[str, ExperimentResult] = {}
    for c in controllers:
        _log(f"tracking / disturbance experiments: {c}, {stiffness}")
        track[c] = run_tracking_experiment(controller=c, stiffness=stiffness, simulator_config=simulator_config)
        track_f[c] = run_tracking_experiment(controller=c, stiffness=stiffness, friction=True,
                                             simulator_config=simulator_config)
        dist[c] = run_disturbance_experiment(controller=c, stiffness=stiffness, simulator_config=simulator_config)
    fig, fig15 = draw_tracking_figures(track, track_f, dist, controllers)
    fig.savefig(out / "fig14_tracking.png", dpi=100)
    fig15.savefig(out / "fig15_disturbance.png", dpi=100)
    plt.close(fig)
    plt.close(fig15)
    return dict(tracking=track, tracking_friction=track_f, disturbance=dist)


def quasi_rigid_limit(out: str | os.PathLike[str], stiffnesses: Sequence[float] = (1e3, 1e4, 1e5, 1e6)) -> dict[str, Any]:
    """Sec. IV-F: max |u_ESP - u_PD+| along a tracking trajectory as the (linear) joint
    stiffness grows; PD+ on the rigid robot with motor inertias, gains K_P and D + K_D."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    B = (0.3, 0.3, 0.3, 0.3, 0.02)
    K_P = np.array([300.0, 300.0, 200.0, 200.0, 20.0])
    D, K_D = np.diag([3.0, 3.0, 1.0, 1.5, 0.2]), np.diag([20.0, 20.0, 15.0, 15.0, 2.0])
    damp = ConstantDamping(D=D, K_D=K_D)
    traj = SinusoidTrajectory([0.3, 0.9, -0.2, 1.0, 0.2], 0.2, 2.0)
    diffs = []
    for K in stiffnesses:
        arm = ElasticJointArm(ArmParams(springs=(LinearSpring(K),) * 5, B=B))
        esp = EspController(arm, "esp", K_P=K_P, damping=damp, period=0.0, derivatives="stencil")
        pdp = PDPlus(arm, K_P=K_P, K_D=D + K_D, motor_inertia=B)
        worst = 0.0
        for t in np.linspace(0, 2.0, 21):
            des = traj.derivatives(t)
            q, qd = des[0] + 0.02, des[1] + 0.05
            tau = pdp.control(q, qd, des)
            worst = max(worst, float(np.max(np.abs(esp.compute(q, qd, q + tau / K, qd, des).u - tau))))
        diffs.append(worst)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.loglog(stiffnesses, diffs, "o-")
    ax.set_xlabel("joint stiffness K [Nm/rad]")
    ax.set_ylabel("max |u_ESP - u_PD+| [Nm]")
    ax.set_title("Quasi-rigid limit (Sec. IV-F)")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    fig.savefig(out / "quasi_rigid_limit.png", dpi=110)
    plt.close(fig)
    np.savez(out / "quasi_rigid_limit.npz", K=np.array(stiffnesses), max_difference=np.array(diffs))
    return dict(K=np.array(stiffnesses), max_difference=np.array(diffs))
