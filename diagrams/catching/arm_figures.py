"""Figures and the 3-D replay of the 7-DoF arm catch (``diagrams.catching.arm3d``): the flight
estimate's error at the catch with its 2-sigma band, the success table as bars with Wilson
intervals and the failures stacked, and a Meshcat HTML replay of one trial (ball, box, arm, the
estimate and its uncertainty ellipsoid, the planned box path). Not in Schill and Buss (T-RO 2018),
who catch open loop with a planar robot.

The estimate figure needs only a trial's ``estimates`` and ``true_release`` (it works whether or
not a plan was made): each estimate (t_ref, x_ref, P_x) is propagated by free flight to the catch
time t_c (``ballistic3d.flight_state``, the covariance by the flow's transition,
``ballistic3d.propagate_covariance``: P(t_c) = Phi P_x Phi^T) and compared with the true flight
from the release at t_c.
"""
from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from diagrams.catching.arm3d import NOMINAL_ARRIVAL, READY_POSTURE, ArmCatchResult, ThrowSpread3D
from systems.catching.ballistic3d import flight_state, propagate_covariance
from systems.catching.catch_box import CatchBox3D
from systems.catching.stereo import StereoParams
from systems.common.failures import ARM_CATCHING, LABELS
from systems.common.validation import check_fields, require_int, require_range

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def accepted_plans(result: ArmCatchResult) -> list[Any]:
    """The plans of ``result`` that were put into use (``ArmCatchPlan``), in the order made."""
    return [e["plan"] for e in result.plans if e["accepted"]]


def catch_time(result: ArmCatchResult) -> float:
    """The catch time t_c [s] of a trial: the start of P3 of the last plan put into use; without
    one, the instant the true flight passes closest to the nominal arrival point
    (``arm3d.NOMINAL_ARRIVAL``; the minimum of a quartic in t, found on a 0.1 ms grid)."""
    plans = accepted_plans(result)
    if plans:
        return float(plans[-1].t_catch)
    t = np.arange(0.0, 2.0, 1e-4)
    p = flight_state(result.true_release, 0.0, t)[:, :3]
    return float(t[int(np.argmin(np.linalg.norm(p - np.asarray(NOMINAL_ARRIVAL), axis=1)))])


@dataclass(frozen=True)
class EstimateErrors:
    """The flight estimates of a trial at the catch time ``t_catch`` [s]: ``time`` (N,) when each
    estimate was available [s], ``error`` (N, 3) the predicted minus the true ball position at
    t_catch [m] (world), ``sigma`` (N, 3) the predicted standard deviation per axis [m]."""

    t_catch: float
    time: NDArray[np.float64]
    error: NDArray[np.float64]
    sigma: NDArray[np.float64]


def estimate_errors(result: ArmCatchResult, t_catch: float | None = None) -> EstimateErrors:
    """Each estimate of ``result`` propagated to ``t_catch`` (default ``catch_time``) against the
    true flight there (module docstring)."""
    t_c = catch_time(result) if t_catch is None else require_range("t_catch", t_catch, 0.0, None)
    truth = flight_state(np.asarray(result.true_release, float), 0.0, t_c)[:3]
    times, errors, sigmas = [], [], []
    for when, t_ref, x_ref, P in result.estimates:
        times.append(when)
        errors.append(flight_state(np.asarray(x_ref, float), float(t_ref), t_c)[:3] - truth)
        Pc = propagate_covariance(np.asarray(P, float), t_c - float(t_ref))
        sigmas.append(np.sqrt(np.maximum(np.diag(Pc)[:3], 0.0)))
    shape = (len(times), 3)
    return EstimateErrors(t_catch=t_c, time=np.asarray(times, float),
                          error=np.asarray(errors, float).reshape(shape), sigma=np.asarray(sigmas, float).reshape(shape))


def draw_arm_estimate(result: ArmCatchResult, t_catch: float | None = None) -> Figure:
    """The estimate's error at the catch per world axis with its 2-sigma band against the time the
    estimate was available, the plan switches marked (``estimate_errors``)."""
    plt = _plt()
    e = estimate_errors(result, t_catch)
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8), layout="constrained", sharex=True)
    for k, name in enumerate("xyz"):
        a = ax[k]
        if e.time.size:
            a.fill_between(e.time, -2e3 * e.sigma[:, k], 2e3 * e.sigma[:, k], color="0.85", label="±2 sigma (estimator)")
            a.plot(e.time, 1e3 * e.error[:, k], color="C2", lw=1.0, label="estimate - truth")
            lim = 4e3 * max(float(np.median(e.sigma[:, k])), float(abs(e.error[-1, k])), 1e-6)
            a.set_ylim(-lim, lim)
        for p in result.plans:
            a.axvline(p["switch_time"] if p["accepted"] else p["time"], color="C1" if p["accepted"] else "0.6",
                      lw=0.8, ls="-" if p["accepted"] else ":")
        a.plot([], [], color="C1", lw=0.8, label="plan switch")
        a.plot([], [], color="0.6", lw=0.8, ls=":", label="plan refused")
        a.axvline(e.t_catch, color="k", lw=0.8, ls="--")
        a.set_xlabel("t [s] (0: release; dashed: the catch time)")
        a.set_ylabel(f"{name} error at the catch [mm]")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7, loc="upper right")
    outcome = "caught" if result.success else f"not caught: {result.failure}"
    fig.suptitle(f"3-D flight estimate predicted to the catch time t_c = {e.t_catch:.3f} s ({outcome})", fontsize=10)
    return fig


def plot_arm_estimate(result: ArmCatchResult, path: str | os.PathLike[str], t_catch: float | None = None) -> Path:
    """``draw_arm_estimate`` saved to ``path``."""
    return _save(draw_arm_estimate(result, t_catch), path)


def box_point_path(result: ArmCatchResult, box: CatchBox3D = CatchBox3D()) -> NDArray[np.float64]:
    """The box's resting point P (the ball centre at rest on the bottom, ``ball_radius`` above its
    centre) in the world per sample (N, 3), from the logged box poses."""
    R = result.box_pose[:, 3:12].reshape(-1, 3, 3, order="F")
    out: NDArray[np.float64] = result.box_pose[:, :3] + R[:, :, 2] * box.ball_radius
    return out


def draw_arm_catch(result: ArmCatchResult, box: CatchBox3D = CatchBox3D()) -> Figure:
    """One arm trial: the ball and the box's resting point seen from the side (x-z) and from
    above (x-y), the plans put into use marked at their catch points, and the ball's height
    above the box bottom in the box frame (the walls dashed) against time."""
    from diagrams.catching.arm3d import ball_in_box_frame

    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2), layout="constrained")
    P = box_point_path(result, box)
    for a, (i, j, name) in zip(ax[:2], ((0, 2, "z"), (0, 1, "y"))):
        a.plot(result.ball_position[:, i], result.ball_position[:, j], color="C0", lw=1.0, label="ball")
        a.plot(P[:, i], P[:, j], color="C3", lw=1.4, label="box resting point (square: at the release)")
        a.plot(P[0, i], P[0, j], "s", color="C3", ms=4)
        for plan in accepted_plans(result):
            a.plot(plan.p_catch[i], plan.p_catch[j], "x", color="C1", ms=5)
        a.plot([], [], "x", color="C1", label="planned catch points")
        a.set_xlabel("x [m]")
        a.set_ylabel(f"{name} [m]")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    ax[0].set_title("side view", fontsize=9)
    ax[1].set_title("top view (arm base at the origin)", fontsize=9)
    p_B = ball_in_box_frame(result.ball_position, result.box_pose)
    ax[2].plot(result.t, 1e3 * (p_B[:, 2] - box.ball_radius), color="C0", lw=1.0)
    ax[2].axhline(1e3 * (box.wall_height - box.ball_radius), color="k", ls="--", lw=0.8, label="wall top")
    ax[2].set_ylim(-20, 1e3 * 4 * box.wall_height)
    ax[2].set_xlabel("t [s] (0: release)")
    ax[2].set_ylabel("ball above its resting height, box frame [mm]")
    ax[2].grid(alpha=0.3)
    ax[2].legend(fontsize=7)
    outcome = "caught" if result.success else f"not caught: {result.failure}"
    fig.suptitle(f"7-DoF arm catch ({outcome}); peak torque {np.round(result.peak_torque, 1).tolist()} N m",
                 fontsize=9)
    return fig


def plot_arm_catch(result: ArmCatchResult, path: str | os.PathLike[str], box: CatchBox3D = CatchBox3D()) -> Path:
    """``draw_arm_catch`` saved to ``path``."""
    return _save(draw_arm_catch(result, box), path)


#: Colours of the failure parts of the success-table bars (success: green).
FAILURE_COLOURS = {"unreachable": "0.6", "planner": "C1", "bounced_out": "C3", "dropped": "C4"}


def draw_arm_table(rows: Sequence[dict]) -> Figure:
    """The success table (``monte_carlo.arm_success_table``'s rows) as stacked bars: per throw
    spread the offline cell (when run) and the online cell of each camera noise, the caught fraction (green)
    with its Wilson 95 % interval, then each failure name stacked on it up to 100 %."""
    plt = _plt()
    spreads = list(dict.fromkeys(r["spread"] for r in rows))
    fig, ax = plt.subplots(figsize=(max(6.0, 2.6 * len(spreads) + 1), 4.6), layout="constrained")
    x, labels = [], []
    pos = 0.0
    for s in spreads:
        sub = [r for r in rows if r["spread"] == s]
        cells = [("offline", sub[0]["offline"])] if sub[0]["offline"] is not None else []
        cells += [(f"{1e3 * r['sigma']:g} mm", r["online"]) for r in sub]
        for name, c in cells:
            n = c["trials"]
            bottom = 100.0 * c["rate"]
            ax.bar(pos, bottom, 0.8, color="C2" if name != "offline" else "#8fd18f", edgecolor="k", lw=0.4)
            lo, hi = c["ci95"]
            ax.errorbar(pos, bottom, yerr=[[bottom - 100 * lo], [100 * hi - bottom]], color="k", capsize=3, lw=0.9)
            for f in ARM_CATCHING:
                h = 100.0 * c["failures"].get(f, 0) / n
                if h > 0:
                    ax.bar(pos, h, 0.8, bottom=bottom, color=FAILURE_COLOURS[f], edgecolor="k", lw=0.4, alpha=0.8)
                    bottom += h
            ax.text(pos, 101, f"{c['successes']}/{n}", ha="center", va="bottom", fontsize=6)
            x.append(pos)
            labels.append(name)
            pos += 1.0
        ax.text(pos - 0.5 - len(cells) / 2, -17, s, ha="center", va="top", fontsize=8)
        pos += 0.8
    ax.set_xticks(x, labels, fontsize=7, rotation=30)
    ax.set_ylim(0, 110)
    ax.set_ylabel("trials [%]")
    handles = [plt.Rectangle((0, 0), 1, 1, color="#8fd18f"), plt.Rectangle((0, 0), 1, 1, color="C2")]
    names = ["caught (offline plan)", "caught (online, camera noise at the catch)"]
    handles += [plt.Rectangle((0, 0), 1, 1, color=FAILURE_COLOURS[f], alpha=0.8) for f in ARM_CATCHING]
    names += [LABELS[f] for f in ARM_CATCHING]
    fig.legend(handles, names, fontsize=7, loc="outside lower center", ncol=3)
    trials = sorted({r["online"]["trials"] for r in rows})
    fig.suptitle(f"Arm catch: success with Wilson 95 % intervals, failures stacked ({'/'.join(map(str, trials))} "
                 "trials per cell)", fontsize=9)
    return fig


def plot_arm_table(rows: Sequence[dict], path: str | os.PathLike[str]) -> Path:
    """``draw_arm_table`` saved to ``path``."""
    return _save(draw_arm_table(rows), path)


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    plt = _plt()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---- the 3-D replay ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class ReplaySettings:
    """Settings of ``arm_catch_replay``.

    Attributes:
        fps: frames per second of the replay [1/s], in [1, 240].
        sigmas: the uncertainty ellipsoid's half-axes in standard deviations [1], in (0, 10].
        path_samples: points of each planned box path drawn, integer in [2, 2000].
    """

    fps: float = 60.0
    sigmas: float = 2.0
    path_samples: int = 200

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("ReplaySettings.fps", self.fps, 1.0, 240.0)
        require_range("ReplaySettings.sigmas", self.sigmas, 0.0, 10.0, lo_open=True)
        require_int("ReplaySettings.path_samples", self.path_samples, 2, 2000)


def estimate_at(result: ArmCatchResult, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """The ball position predicted for time ``t`` from the last estimate available at ``t`` and
    its 3 x 3 covariance (None before the first estimate)."""
    last = None
    for e in result.estimates:
        if e[0] > t + 1e-12:
            break
        last = e
    if last is None:
        return None
    _, t_ref, x_ref, P = last
    Pt = propagate_covariance(np.asarray(P, float), t - float(t_ref))
    return flight_state(np.asarray(x_ref, float), float(t_ref), t)[:3], 0.5 * (Pt[:3, :3] + Pt[:3, :3].T)


def ellipsoid_pose(covariance: NDArray[np.float64], sigmas: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(R, half-axes) of the ``sigmas``-standard-deviation ellipsoid of a 3 x 3 covariance: the
    eigenvectors as the columns of a proper rotation and sigmas * sqrt(eigenvalues)."""
    w, V = np.linalg.eigh(covariance)
    if np.linalg.det(V) < 0:
        V[:, 0] = -V[:, 0]
    return V, sigmas * np.sqrt(np.maximum(w, 0.0))


def planned_box_path(plan: Any, box: CatchBox3D, samples: int) -> NDArray[np.float64]:
    """The box's resting point P (world, 3 x samples) along a plan's joint trajectory
    (``ArmModel.pose`` of the rigid LWR with ``box``)."""
    from systems.catching.arm_planner import arm_model

    model = arm_model(box)
    ts = np.linspace(plan.t_start, plan.t_end, samples)
    return np.array([model.pose(plan.trajectory.value(t).ravel())[0] for t in ts]).T


def arm_catch_replay(result: ArmCatchResult, path: str | os.PathLike[str], *, box: CatchBox3D = CatchBox3D(),
                     settings: ReplaySettings = ReplaySettings()) -> Path:
    """A self-contained HTML replay (Meshcat ``StaticHtml``) of one arm trial: the LWR with its box
    (MeshcatVisualizer of ``urdf/lwr3_7dof.urdf`` with ``add_catch_box``) at the logged joint
    angles, the ball (orange), the ball position predicted from the latest estimate (blue) inside
    its ``settings.sigmas`` uncertainty ellipsoid (translucent; a unit sphere scaled along the
    covariance's eigenvectors), every plan put into use as the path of the box's resting point
    (the last one green, earlier ones grey) and the floor."""
    from pydrake.geometry import Box, Meshcat, Rgba, Sphere
    from pydrake.math import RigidTransform, RotationMatrix

    from diagrams.dribbling.replay import record_arm_motion
    from systems.catching.catch_box import add_catch_box

    if not isinstance(settings, ReplaySettings):
        raise ValueError(f"settings must be a ReplaySettings, got {type(settings).__name__}")
    meshcat = Meshcat()
    meshcat.Delete()
    fps = settings.fps
    times = np.arange(result.t[0], result.t[-1], 1.0 / fps)
    idx = np.minimum(np.searchsorted(result.t, times), result.t.size - 1)
    q = result.q if result.q.size else np.tile(READY_POSTURE, (result.t.size, 1))
    anim = record_arm_motion(meshcat, "lwr3_7dof.urdf", q[idx], fps, add_bodies=lambda plant: add_catch_box(plant, box))
    r = box.ball_radius
    meshcat.SetObject("floor", Box(4.0, 2.0, 0.01), Rgba(0.6, 0.6, 0.55, 1.0))
    meshcat.SetTransform("floor", RigidTransform([1.2, 0.0, -0.005]))
    meshcat.SetObject("ball", Sphere(r), Rgba(0.9, 0.45, 0.1, 1.0))
    meshcat.SetObject("estimate/centre", Sphere(0.6 * r), Rgba(0.2, 0.4, 0.9, 1.0))
    meshcat.SetObject("estimate/ellipsoid", Sphere(1.0), Rgba(0.2, 0.4, 0.9, 0.25))
    plans = accepted_plans(result)
    for n, plan in enumerate(plans):
        colour = Rgba(0.1, 0.7, 0.2, 1.0) if n == len(plans) - 1 else Rgba(0.5, 0.5, 0.5, 0.6)
        meshcat.SetLine(f"plans/{n}", planned_box_path(plan, box, settings.path_samples), 2.0, colour)
    far = RigidTransform([0.0, 0.0, -10.0])
    for k, (t, i) in enumerate(zip(times, idx)):
        anim.SetTransform(k, "ball", RigidTransform(result.ball_position[i]))
        est = estimate_at(result, float(t))
        if est is None:
            anim.SetTransform(k, "estimate", far)
            continue
        p, P = est
        R, axes = ellipsoid_pose(P, settings.sigmas)
        anim.SetTransform(k, "estimate", RigidTransform(p))
        anim.SetTransform(k, "estimate/ellipsoid", RigidTransform(RotationMatrix(R), np.zeros(3)))
        anim.SetProperty(k, "estimate/ellipsoid/<object>", "scale", [float(max(a, 1e-4)) for a in axes])
    meshcat.SetAnimation(anim)
    target = np.asarray(NOMINAL_ARRIVAL, float)
    meshcat.SetCameraPose(target + np.array([0.8, -2.2, 0.7]), target)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


@dataclass(frozen=True)
class ArmCatchScenario:
    """One throw caught by the 7-DoF arm in 3-D (CLI ``catch-arm``, ``arm3d.run_arm_catch``).

    Attributes:
        throw: the spread the throw is drawn from (``ThrowSpread3D.fixed(...)``: one exact throw).
        cameras: the stereo rig that sees the ball.
        replan: re-plan in flight (true) or follow the nominal plan made before the throw (false).
        seed: seed of the throw's draw and of the cameras' noise, integer >= 0.
        replay: settings of the HTML replay (``--html``).
    """

    throw: ThrowSpread3D = ThrowSpread3D()
    cameras: StereoParams = StereoParams()
    replan: bool = True
    seed: int = 0
    replay: ReplaySettings = ReplaySettings()

    def __post_init__(self) -> None:
        check_fields(self)
        require_int("ArmCatchScenario.seed", self.seed, 0)
        if not isinstance(self.replan, bool):
            raise ValueError(f"ArmCatchScenario.replan = {self.replan!r} must be true or false")
