"""The elastic arm against the 1-DoF theory: map the arm to the 1-DoF model of
Haddadin et al. (T-RO 2018, Sec. III) with K_H := the hand stiffness the ball sees and the hand
trajectory as commanded, and compare the contact duration and phase, apex, peak contact force,
peak power and the exact-route stability verdict with the simulated arm (and the arm's cycle
period with the hand period: a 1-DoF dribbling orbit has the hand period by construction).

Mapping. The ball sees the arm's closed-loop stiffness K_eff (``effective_hand_stiffness``) at
its contact point, in series with the finger stiffness (17) at the nominal contact point for
the finger hand: K_H = 1 / (1 / K_eff + 1 / K_finger). K_eff is taken as the mean of the logged
K_eff over the hand contacts. The hand trajectory is (22) with the diagram's A, z0, T, p. The
1-DoF floor restitution is the Hunt-Crossley one (7) of the 6-DoF ball at the predicted impact
speed v: COR = 1 - 2 D v / (3 K) (Hunt and Crossley), iterated with the orbit (two passes).

What the 1-DoF model leaves out, and the comparison shows: the link inertia behind the springs
(at an impact the ball meets the hand's effective link mass first: higher, shorter force peaks),
the configuration-dependent K_eff (logged), the blend of the link plan (the fast half-wave is
followed at exp(-(omega sigma_t)^2/2) of its amplitude), the horizontal motion and its coupling
through the lateral compliance, and the arm's own motion in the motor power (so the table also
gives the power the same plan costs without a ball).
"""
from __future__ import annotations

import dataclasses
import logging
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from diagrams.dribbling.elastic_arm import (
    ElasticArmDribbleParams,
    ElasticArmDribbleResult,
    predict_1dof,
    simulate_elastic_arm_dribbling,
)
from systems.common.failures import BALL_LOST, DRIBBLING, check_failure, failure_counts
from systems.common.long_runs import identity_of, open_journal, run_batches
from systems.common.markdown import md_table
from systems.common.progress import progress_or_none
from systems.dribbling.contact import finger_stiffness
from systems.dribbling.hand import HandParams
from systems.elastic.springs import SIGMA_RANGE_DEG

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_log = logging.getLogger(__name__)

PAPER_SIGMAS = (0.0, 2.5, 5.0, 10.0)
METRICS = ("period", "contact_duration", "onset_phase", "apex", "F_max", "P_max")


def cycle_metrics(result: ElasticArmDribbleResult, *, after: float = 3.0,
                  hand: HandParams | None = None) -> dict[str, float]:
    """Per-cycle means of a run after ``after`` seconds: ``period`` [s] (between hand-contact
    onsets), ``contact_duration`` [s] (hand-contact samples per cycle), ``onset_phase`` [s] (the
    onsets as phases t - t0 mod T of the hand trajectory ``hand`` (a ``HandParams``), circular
    mean; NaN without ``hand``), ``apex`` [m] (ball centre), ``F_max`` [N] (peak |contact
    force|), ``P_max`` [W] (peak motor power sum u thetadot), ``K_eff`` [N/m] (mean over contact
    samples) and the number of ``cycles``; NaN where the run has fewer than two cycles after
    ``after``."""
    t = result.t
    onset = np.where(np.diff(result.contact_flags[:, 1]) > 0.5)[0] + 1
    onset = onset[t[onset] >= after]
    out: dict[str, float] = dict(period=np.nan, contact_duration=np.nan, onset_phase=np.nan, apex=np.nan,
                                 F_max=np.nan, P_max=np.nan, K_eff=np.nan, cycles=0)
    if onset.size < 3:
        return out
    spans = list(zip(onset[:-1], onset[1:]))
    F = np.linalg.norm(result.contact_force, axis=1)
    z = result.ball_position[:, 2]
    contact = result.contact_flags[:, 1] > 0.5
    dt = float(np.median(np.diff(t)))
    if hand is not None:
        ang = 2 * np.pi * (t[onset] - hand.t0) / hand.T
        out["onset_phase"] = float(np.mod(np.angle(np.exp(1j * ang).mean()), 2 * np.pi) * hand.T / (2 * np.pi))
    out.update(period=float(np.mean(np.diff(t[onset]))), apex=float(np.mean([z[a:b].max() for a, b in spans])),
               contact_duration=float(np.mean([np.count_nonzero(contact[a:b]) * dt for a, b in spans])),
               F_max=float(np.mean([F[a:b].max() for a, b in spans])),
               P_max=float(np.mean([result.motor_power[a:b].max() for a, b in spans])),
               K_eff=float(np.mean(result.K_eff[onset[0]:][contact[onset[0]:]])), cycles=len(spans))
    return out


@dataclass
class PredictionRow:
    """One stiffness setting: ``sigma_deg``, the simulated ``simulated`` metrics
    (``cycle_metrics``), ``failure`` / ``reason`` of the run with the ball (None on success;
    ``systems.common.failures``), ``P_max_no_ball`` [W] (the same plan without a ball; NaN if
    that run failed too), the mapped ``K_H`` [N/m] and the ``predicted`` dict (``predict_1dof``)."""

    sigma_deg: float
    simulated: dict
    failure: str | None
    reason: str | None
    P_max_no_ball: float
    K_H: float
    predicted: dict

    def __post_init__(self):
        check_failure(self.failure, DRIBBLING)

    @property
    def ball_lost(self) -> bool:
        return self.failure == BALL_LOST


def _prediction_row(task) -> dict:
    """One row of ``prediction_table`` as plain data (a journal batch)."""
    s, hand, duration, params = task
    r = simulate_elastic_arm_dribbling(duration=duration, sigma_deg=s, hand=hand, params=params)
    m = cycle_metrics(r, hand=params.hand_trajectory)
    T = params.hand_trajectory.T
    free = simulate_elastic_arm_dribbling(duration=min(duration, 3.0 + 2 * T), sigma_deg=s, hand=hand,
                                          params=without_ball(params))
    fm = cycle_metrics_free(free, T) if free.failure is None else float("nan")
    K_eff = m["K_eff"] if np.isfinite(m["K_eff"]) else r.meta["K_eff_nominal"]
    K_H = K_eff if hand == "plate" else 1.0 / (1.0 / K_eff + 1.0 / float(
        finger_stiffness(params.finger.nominal_contact, params.finger)))
    _log.info("prediction table: sigma %g deg done (%s)", s, r.failure or "kept")
    return dict(sigma_deg=float(s), simulated=m, failure=r.failure, reason=r.reason, P_max_no_ball=fm,
                K_H=float(K_H), predicted=predict_1dof(K_H, params))


def prediction_table(sigmas: Iterable[float] = PAPER_SIGMAS, *, hand: str = "fingers", duration: float = 10.0,
                     params: ElasticArmDribbleParams | None = None, journal: str | os.PathLike[str] | None = None,
                     resume: bool = False, progress: bool = False) -> list[PredictionRow]:
    """Simulate the arm at each ``sigma_deg`` and predict it with the 1-DoF model (module docstring).

    ``journal``: a path where each finished setting is written as it finishes
    (``systems.common.long_runs``); ``resume=True`` continues the journal of an interrupted run
    with the same arguments and computes only the missing settings (the table equals that of
    an uninterrupted run). ``progress=True`` reports the finished settings on stderr
    (``systems.common.progress``: a bar on a terminal, a line per setting in a log)."""
    params = ElasticArmDribbleParams() if params is None else params
    lo, hi = SIGMA_RANGE_DEG
    for s in sigmas:
        if not lo <= s <= hi:
            raise ValueError(f"sigmas contains {s!r}, outside the valid range [{lo}, {hi}] deg")
    j = open_journal(journal, dict(runner="prediction_table", sigmas=[float(s) for s in sigmas], hand=hand,
                                   duration=float(duration), params=identity_of(params)), resume=resume)
    tasks = [(k, (float(s), hand, float(duration), params)) for k, s in enumerate(sigmas)]
    bar = progress_or_none(progress, len(tasks), "prediction table, stiffness settings")
    try:
        rows = run_batches(_prediction_row, tasks, journal=j, progress=bar)
    finally:
        if bar is not None:
            bar.close()
    return [PredictionRow(**row) for row in rows]


def without_ball(params: ElasticArmDribbleParams) -> ElasticArmDribbleParams:
    """The same run with the ball at rest on the floor below the hand (its top 0.3 m below the
    hand's lowest point: no contact; the hand keeps following it at the dribbling point)."""
    x, y = params.dribble_point
    return dataclasses.replace(params, ball_start_cycle_K_H=None, ball_start=(x, y, params.ball.r_B),
                               ball_start_velocity=(0.0, 0.0, 0.0), estimate_error=(0.0, 0.0, 0.0),
                               stop_when_lost=False)


def cycle_metrics_free(result: ElasticArmDribbleResult, T: float, *, after: float = 3.0) -> float:
    """Peak motor power per period of a run without ball contacts (mean over whole periods after ``after``)."""
    t = result.t
    peaks = []
    start = after
    while start + T <= t[-1] + 1e-9:
        sel = (t >= start) & (t < start + T)
        peaks.append(result.motor_power[sel].max())
        start += T
    return float(np.mean(peaks)) if peaks else float("nan")


def save_prediction(rows: Sequence[PredictionRow], path: str | os.PathLike[str]) -> None:
    """The prediction table as an ``.npz``: ``sigma_deg``, ``K_H``, ``failure`` ("" where the run
    kept the ball) and ``reason`` per row, ``sim_<metric>`` and ``pred_<metric>`` arrays (NaN
    where missing), ``P_max_no_ball``, ``pred_stable``, ``pred_spectral_radius``, and the counts of
    each outcome (``count_ok``, ``count_ball_lost``, ``count_controller``)."""
    arrays = dict(sigma_deg=np.array([r.sigma_deg for r in rows]), K_H=np.array([r.K_H for r in rows]),
                  failure=np.array([r.failure or "" for r in rows]), reason=np.array([r.reason or "" for r in rows]),
                  P_max_no_ball=np.array([r.P_max_no_ball for r in rows]),
                  pred_stable=np.array([bool(r.predicted["stable"]) for r in rows]),
                  pred_spectral_radius=np.array([r.predicted["spectral_radius"] for r in rows]))
    for k in METRICS:
        arrays[f"sim_{k}"] = np.array([r.simulated[k] for r in rows], float)
        if k != "period":
            arrays[f"pred_{k}"] = np.array([r.predicted[k] for r in rows], float)
    arrays.update({f"count_{k}": v for k, v in failure_counts((r.failure for r in rows), DRIBBLING).items()})
    np.savez(path, allow_pickle=True, **arrays)


def outcome_text(failure: str | None, reason: str | None = None, lost_time: float = float("nan")) -> str:
    """A run's outcome in a table cell: "kept", "lost at 4.2 s" or "controller failed at 0.31 s"."""
    if failure is None:
        return "kept"
    if failure == BALL_LOST:
        return f"lost at {lost_time:.1f} s" if np.isfinite(lost_time) else "lost"
    at = reason.split(" at t = ")[1].split(" s")[0] if reason and " at t = " in reason else None
    return f"{failure} failed" + (f" at {at} s" if at else "")


def counts_text(failures: Iterable[str | None]) -> str:
    """The outcomes of a table's runs, each failure name counted on its own."""
    c = failure_counts(failures, DRIBBLING)
    return ", ".join(f"{v} {'kept' if k == 'ok' else k.replace('_', ' ')}" for k, v in c.items())


def format_table(rows: Sequence[PredictionRow]) -> str:
    """The comparison as a Markdown table (simulated / predicted per metric): the period of the
    arm's cycles beside the hand period T (the 1-DoF orbit has period T by construction), the
    contact duration and onset phase, apex, peak contact force and peak power, simulated / 1-DoF."""
    header = ["sigma [deg]", "K_H [N/m]", "outcome", "period [s] sim", "contact [s] sim / 1-DoF",
              "onset phase [s] sim / 1-DoF", "apex [m] sim / 1-DoF", "F_max [N] sim / 1-DoF",
              "P_max [W] sim (no ball) / 1-DoF P_S", "1-DoF verdict (|lambda|)"]
    cells = []
    for r in rows:
        s, p = r.simulated, r.predicted
        cells.append([f"{r.sigma_deg:g}", f"{r.K_H:.0f}", outcome_text(r.failure, r.reason), f"{s['period']:.3f}",
                      f"{s['contact_duration']:.3f} / {p['contact_duration']:.3f}",
                      f"{s['onset_phase']:.3f} / {p['onset_phase']:.3f}", f"{s['apex']:.3f} / {p['apex']:.3f}",
                      f"{s['F_max']:.1f} / {p['F_max']:.1f}", f"{s['P_max']:.0f} ({r.P_max_no_ball:.0f}) / {p['P_max']:.1f}",
                      f"{'stable' if p['stable'] else 'unstable/none'} ({p['spectral_radius']:.2f})"])
    lines = md_table(header, cells).splitlines()
    lines.append("")
    lines.append(f"Runs: {counts_text(r.failure for r in rows)}. Metrics are per-cycle means after 3 s; the "
                 "1-DoF orbit's period is the hand period by construction.")
    return "\n".join(lines)


def plot_elastic_arm(result: ElasticArmDribbleResult, path: str | os.PathLike[str] | None = None, *,
                     title: str = "") -> Figure:
    """The run over time: ball and hand contact-point height, the contact force (true and from
    the joint torques), the joint torques psi(theta - q), the motor power and K_eff."""
    import matplotlib.pyplot as plt

    t = result.t
    R = result.hand_pose[:, 3:12].reshape(-1, 3, 3, order="F")
    f_true = -np.einsum("kji,kj->ki", R, result.contact_force)[:, 0]     # pushing the ball, along x_EE
    fig, ax = plt.subplots(5, 1, figsize=(11, 11), sharex=True)
    ax[0].plot(t, result.ball_position[:, 2], label="ball z (true)")
    ax[0].plot(t, result.ball_position_estimate[:, 2], "--", label="ball z (observer, joint torques)")
    ax[0].plot(t, result.hand_pose[:, 2], alpha=0.7, label="hand {EE} origin z")
    ax[0].set_ylabel("z [m]")
    ax[1].plot(t, f_true, label="normal force on the ball (true)")
    ax[1].plot(t, -result.contact_wrench_estimate[:, 0], "--", label="estimated from joint torques")
    ax[1].set_ylabel("force [N]")
    for i in range(result.joint_torque.shape[1]):
        ax[2].plot(t, result.joint_torque[:, i], label=f"psi_{i + 1}")
    ax[2].set_ylabel("joint torque [Nm]")
    ax[3].plot(t, result.motor_power, label="sum u thetadot")
    ax[3].set_ylabel("motor power [W]")
    ax[4].plot(t, result.K_eff, label="K_eff (arm, vertical, at the contact point)")
    ax[4].set_ylabel("K_eff [N/m]")
    ax[4].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7)
    lost = f" - ball lost at {result.lost_time:.2f} s" if result.ball_lost else ""
    fig.suptitle(title or f"elastic arm, {result.meta.get('hand')} hand, sigma = {result.meta.get('sigma_deg'):g} deg{lost}")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


def plot_prediction(rows: Iterable[PredictionRow], path: str | os.PathLike[str] | None = None) -> Figure:
    """Simulated against predicted apex, peak contact force and peak power over the mapped K_H
    (the arm's effective hand stiffness at each setting sigma, the x tick labels: K_H and sigma)."""
    import matplotlib.pyplot as plt

    rows = sorted(rows, key=lambda r: r.K_H)
    K = np.array([r.K_H for r in rows])
    fig, ax = plt.subplots(1, 3, figsize=(13, 4.4), layout="constrained")
    for a, key, label in zip(ax, ("apex", "F_max", "P_max"), ("ball apex [m]", "peak contact force [N]",
                                                              "peak power [W]")):
        a.plot(K, [r.simulated[key] for r in rows], "o-", label="elastic arm (simulated)")
        a.plot(K, [r.predicted[key] for r in rows], "s--", label="1-DoF model at the arm's hand stiffness")
        values = [r.simulated[key] for r in rows] + [r.predicted[key] for r in rows]
        if key == "P_max":
            a.plot(K, [r.P_max_no_ball for r in rows], "x:", label="arm, same plan, no ball")
            values += [r.P_max_no_ball for r in rows]
            finite = np.array([v for v in values if np.isfinite(v) and v > 0])
            if finite.size and finite.max() > 10 * finite.min():   # log only where it spans a decade
                a.set_yscale("log")
        # sigma with its K_H as the tick labels: labels never clip at the axes' edge
        a.set_xticks(K, [f"{r.K_H:.0f}\n{r.sigma_deg:g} deg" for r in rows], fontsize=8)
        a.margins(x=0.08)
        a.set_xlabel("mapped K_H [N/m] / stiffness setting sigma")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    missing = [f"{r.sigma_deg:g} deg" for r in rows if not np.isfinite(r.simulated["apex"])]
    note = f"; no simulated cycles after 3 s at {', '.join(missing)}" if missing else ""
    fig.suptitle(f"elastic arm vs the 1-DoF prediction at the mapped hand stiffness{note}")
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig


#: Item 6's disturbances: none, the ball's floor restitution 20 % / 10 % below the model, a
#: horizontal push of 0.5 m/s / 0.2 m/s on the ball at t = 5 s.
DISTURBANCES: dict[str, dict[str, Any]] = {"nominal": {}, "COR -20 %": dict(ball_cor_error=-0.2), "COR -10 %": dict(ball_cor_error=-0.1),
                "push 0.5 m/s": dict(ball_push=(5.0, 0.5, 0.0)), "push 0.2 m/s": dict(ball_push=(5.0, 0.2, 0.0))}


def _benefit_row(task) -> dict:
    name, sigma, dname, hand, duration, p = task
    r = simulate_elastic_arm_dribbling(duration=duration, sigma_deg=sigma, hand=hand, params=p)
    m = cycle_metrics(r)
    _log.info("benefit table: %s, %s done (%s)", name, dname, r.failure or "kept")
    return dict(arm=name, sigma_deg=float(sigma), disturbance=dname, failure=r.failure, reason=r.reason,
                kept=r.failure is None, lost_time=r.lost_time, P_max=m["P_max"], F_max=m["F_max"],
                F_peak=float(np.linalg.norm(r.contact_force, axis=1).max()), wall=r.wall_time)


def benefit_table(arms: Mapping[str, tuple[float, Mapping[str, Any]]], *, hand: str = "fingers",
                  duration: float = 10.0, params: ElasticArmDribbleParams | None = None,
                  disturbances: Iterable[str] | None = None, journal: str | os.PathLike[str] | None = None,
                  resume: bool = False) -> list[dict]:
    """Same ball and hand trajectory for each arm in ``arms`` (name -> (sigma_deg, params
    overrides), e.g. {"elastic": (2.5, {}), "stiff": (10.0, {}), "quasi-rigid": (10.0,
    {"rigid_stiffness": 3e3})}) under each of ``disturbances`` (names of ``DISTURBANCES``,
    default all): peak motor power and contact force (per-cycle means after 3 s), ``failure`` /
    ``reason`` (``kept`` when None), the lost time, the run's wall time.

    ``journal`` / ``resume``: as ``prediction_table``, one batch per (arm, disturbance)."""
    params = ElasticArmDribbleParams() if params is None else params
    names = list(DISTURBANCES if disturbances is None else disturbances)
    for d in names:
        if d not in DISTURBANCES:
            raise ValueError(f"disturbances contains {d!r}, not one of {list(DISTURBANCES)}")
    tasks = []
    for name, (sigma, over) in arms.items():
        for dname in names:
            p = dataclasses.replace(params, **over, **DISTURBANCES[dname])
            tasks.append(((name, dname), (name, float(sigma), dname, hand, float(duration), p)))
    j = open_journal(journal, dict(runner="benefit_table", arms=identity_of(arms), hand=hand, duration=float(duration),
                                   params=identity_of(params), disturbances=names), resume=resume)
    return run_batches(_benefit_row, tasks, journal=j)


def format_benefit(rows: Sequence[Mapping[str, Any]]) -> str:
    lines = md_table(["arm", "sigma [deg]", "disturbance", "outcome", "peak motor power [W]",
                      "peak contact force [N] (largest)"],
                     [[r["arm"], f"{r['sigma_deg']:g}", r["disturbance"], outcome_text(r["failure"], r["reason"], r["lost_time"]),
                       f"{r['P_max']:.0f}", f"{r['F_max']:.1f} ({r['F_peak']:.1f})"] for r in rows]).splitlines()
    lines.append("")
    lines.append(f"Runs: {counts_text(r['failure'] for r in rows)}.")
    return "\n".join(lines)
