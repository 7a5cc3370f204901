"""The fault campaign: every closed dribbling loop under single faults, one row per run.

Loops (``LOOPS``): ``"one_dof"`` (Fig. 20, ``simulate_dribbling_1dof`` with the
``Dribble1DofScenario`` defaults), ``"planar"`` (Fig. 32, ``simulate_dribbling_planar``, the ideal
hand), ``"lwr"`` (Figs. 33-34, ``simulate_dribbling_arm``, the flexible-joint LWR under Cartesian
impedance control, with its default apex-energy feedback on the hand trajectory (84)) and ``"elastic"`` (``simulate_elastic_arm_dribbling`` at sigma = 0 deg with the
elastic fingers, the ``DribbleElasticArmScenario`` defaults) of Haddadin et al. (T-RO 2018).

Faults (``FAULTS``) and their levels, a level being the fault's size in these units:

* sensor faults, a ``systems.sensing.SensorFault`` between the loop's sensor and its reader (the
  hand-force sensor of the 1-DoF loop, the contact wrench of the ideal hand, the LWR's wrist
  sensor, the elastic arm's joint torques), seeded by the run's seed:
  ``"noise"`` x1 / x2 / x4 of the stated sensor noise (``NOISE_REFERENCE``: 0.5 N / 0.05 Nm per
  axis for the force sensors, 0.05 Nm per joint for the joint torques; the loop's own noise
  model where it has one: ``force_noise_std``, ``sensor_noise``, ``joint_torque_noise``);
  ``"dropout"`` 1 % and 10 % of the 1 ms packets lost, the last value held; ``"latency"``
  +1 and +5 ms [s]; ``"bias"`` x1 of (0.5 N, 0.05 Nm) on every force / torque axis (a
  joint-torque offset of 0.05 Nm on every joint of the elastic arm);
* plant faults, the simulated plant changed while the observer and the controllers keep the
  model (``systems.dribbling.model_errors``): ``"torque_limit"`` -20 % (the arms' motors),
  ``"ball_mass"`` +-10 %, ``"floor_cor"`` +-10 % (the floor's restitution), ``"finger_stiffness"``
  +-20 % (the fingers' E, or the 1-DoF hand spring K_H), ``"push"`` 0.1 / 0.2 / 0.5 m/s
  (the ball's velocity jumps along +x at half the run), ``"missed_bounce"`` 1 (the ideal hand is
  lifted for one period from an apex of its trajectory after half the run, so it skips one
  contact; a count n lifts it in n periods two periods apart).

Which loop supports which fault: ``LOOP_FAULTS`` (no motor in the 1-DoF and ideal-hand loops,
no push along x in the 1-DoF one; the arms' hands are not lifted: a lift of the arm's
commanded pose would be an impulse through the impedance or ESP+ controller, not a missed
contact; nor is the 1-DoF hand, the time-fixed (84) inside ``ExactBall1D``'s closed-form flow). A fault unknown to a loop, or a level out of its range (``LEVEL_RANGES``), raises
``ValueError`` before anything runs.

Outcome per run (``run_fault_campaign``'s rows): ``kept`` (the run ended without a failure),
``lost_time`` [s] (when the loss was detected: no hand contact for two cycles, or the 1-DoF ball
at rest; NaN if kept), ``rms`` [m] (RMS of the estimate's position error after ``RMS_AFTER``
s, or half the run when it is shorter, up to the end or the loss), ``peak_force`` [N] (the
largest contact force on the hand), ``peak_power`` [W] (the largest motor power
|sum_i u_i thetadot_i| of the arms; for the ideal hands the largest power |F . v| the hand
puts into the ball), ``failure`` (None or a name of ``systems.common.failures``).

Runs are batches of ``systems.common.long_runs.run_batches``: seeded, resumable from a journal,
on any executor (``concurrent.futures`` or dask's ``Client.get_executor()``).
"""
from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from systems.common.long_runs import open_journal, run_batches
from systems.common.validation import check_fields, require_choice, require_int, require_positive, require_range
from systems.dribbling.hand import hand_state
from systems.dribbling.model_errors import ModelErrors
from systems.sensing.sensor_faults import MAX_LATENCY, SensorFaultParams

_log = logging.getLogger(__name__)

LOOPS = ("one_dof", "planar", "lwr", "elastic")

#: Every fault with its levels (the first ones of smallest magnitude are the "first level").
FAULTS: dict[str, tuple[float, ...]] = {
    "noise": (1.0, 2.0, 4.0),
    "dropout": (0.01, 0.1),
    "latency": (0.001, 0.005),
    "bias": (1.0,),
    "torque_limit": (-0.2,),
    "ball_mass": (0.1, -0.1),
    "floor_cor": (0.1, -0.1),
    "finger_stiffness": (0.2, -0.2),
    "push": (0.1, 0.2, 0.5),
    "missed_bounce": (1.0,),
}

#: Valid range of each fault's level: (lo, hi, lo_open, hi_open).
LEVEL_RANGES: dict[str, tuple[float, float, bool, bool]] = {
    "noise": (0.0, 100.0, False, False),
    "dropout": (0.0, 1.0, False, True),
    "latency": (0.0, MAX_LATENCY, False, False),
    "bias": (-100.0, 100.0, False, False),
    "torque_limit": (-1.0, 1.0, True, False),
    "ball_mass": (-0.9, 1.0, True, False),
    "floor_cor": (-0.9, 0.1, False, False),
    "finger_stiffness": (-0.9, 1.0, True, False),
    "push": (0.0, 2.0, False, False),
    "missed_bounce": (0.0, 5.0, False, False),
}

#: The faults each loop supports (module docstring).
LOOP_FAULTS: dict[str, tuple[str, ...]] = {
    "one_dof": ("noise", "dropout", "latency", "bias", "ball_mass", "floor_cor", "finger_stiffness"),
    "planar": ("noise", "dropout", "latency", "bias", "ball_mass", "floor_cor", "finger_stiffness", "push",
               "missed_bounce"),
    "lwr": ("noise", "dropout", "latency", "bias", "torque_limit", "ball_mass", "floor_cor", "finger_stiffness", "push"),
    "elastic": ("noise", "dropout", "latency", "bias", "torque_limit", "ball_mass", "floor_cor",
                "finger_stiffness", "push"),
}

#: The stated sensor noise a "noise" or "bias" level multiplies: force [N] and torque [Nm] per
#: axis of the force sensors (the wrist sensor's 0.5 N / 0.05 Nm at 1 kHz), and the elastic
#: arm's joint-torque noise [Nm] per joint.
NOISE_REFERENCE = {"force": 0.5, "torque": 0.05, "joint_torque": 0.05}

#: The estimate's RMS error is taken after this time [s] (or after half of a shorter run).
RMS_AFTER = 3.0

#: The columns of a row, in order.
ROW_KEYS = ("loop", "fault", "level", "seed", "kept", "lost_time", "rms", "peak_force", "peak_power", "failure")


def first_levels(loop: str) -> list[tuple[str, float]]:
    """The single faults of ``loop`` at their first level (the smallest magnitude; both signs
    where the fault has two)."""
    out = []
    for name in _check_loop(loop):
        levels = FAULTS[name]
        smallest = min(abs(x) for x in levels)
        out += [(name, x) for x in levels if abs(x) == smallest]
    return out


def all_levels(loop: str) -> list[tuple[str, float]]:
    """Every (fault, level) of ``loop`` (``FAULTS``)."""
    return [(name, x) for name in _check_loop(loop) for x in FAULTS[name]]


def _check_loop(loop: str) -> tuple[str, ...]:
    if loop not in LOOPS:
        raise ValueError(f"loop = {loop!r} is not one of {LOOPS}")
    return LOOP_FAULTS[loop]


def check_faults(loop: str, faults: Iterable[Sequence[Any]] | None) -> list[tuple[str, float]]:
    """``faults`` as a list of (name, level), checked for ``loop``; None gives every fault and level."""
    supported = _check_loop(loop)
    if faults is None:
        return all_levels(loop)
    out = []
    for item in faults:
        if isinstance(item, (str, bytes)) or len(item) != 2:
            raise ValueError(f"faults: {item!r} is not a (name, level) pair")
        name, level = item
        if name not in supported:
            known = f" ({name!r} is a fault of other loops)" if name in FAULTS else ""
            raise ValueError(f"fault {name!r} is not a fault of loop {loop!r}{known}; its faults: {', '.join(supported)}")
        lo, hi, lo_open, hi_open = LEVEL_RANGES[name]
        value = require_range(f"{name} level", level, lo, hi, lo_open=lo_open, hi_open=hi_open)
        if name == "latency":
            SensorFaultParams(latency=value)   # a multiple of the 1 ms packet period
        if name == "missed_bounce":
            value = float(require_int("missed_bounce level", level, 0, 5))
        out.append((str(name), value))
    return out


# ---- one run -------------------------------------------------------------------------------------

def _sensor_fault(fault: str, level: float, seed: int, size: int, reference: Sequence[float]) -> SensorFaultParams | None:
    if fault == "dropout":
        return SensorFaultParams(dropout=level, seed=seed)
    if fault == "latency":
        return SensorFaultParams(latency=level, seed=seed)
    if fault == "bias":
        return SensorFaultParams(bias=tuple(level * np.asarray(reference, float)), seed=seed)
    if fault == "noise" and size:
        return SensorFaultParams(noise_std=tuple(abs(level) * np.asarray(reference, float)), seed=seed)
    return None


def _model_errors(fault: str, level: float) -> ModelErrors | None:
    if fault in ("ball_mass", "finger_stiffness", "torque_limit"):
        return ModelErrors(**{fault: level})
    return None


def _plant_faults(fault: str, level: float, duration: float) -> dict[str, Any]:
    """The keyword arguments of a run for the plant faults (model errors, floor COR, a push at
    half the run), shared by every loop (a loop's fault list keeps out what it cannot take)."""
    kw: dict[str, Any] = {"model_errors": _model_errors(fault, level)}
    if fault == "floor_cor":
        kw["ball_cor_error"] = level
    if fault == "push":
        kw["ball_push"] = (0.5 * duration, level, 0.0)
    return kw


_WRENCH_REFERENCE = (NOISE_REFERENCE["force"],) * 3 + (NOISE_REFERENCE["torque"],) * 3


def _rms_window(t: np.ndarray, duration: float) -> np.ndarray:
    return t >= min(RMS_AFTER, 0.5 * duration)


def _rms(err: np.ndarray, sel: np.ndarray) -> float:
    e = err[sel]
    return float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan")


def _run_one_dof(fault: str, level: float, seed: int, duration: float) -> dict:
    from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof

    kw = Dribble1DofScenario(duration=duration, seed=seed).simulate_kwargs()
    if fault == "noise":
        kw["force_noise_std"] = level * NOISE_REFERENCE["force"]
    kw["sensor_fault"] = None if fault == "noise" else _sensor_fault(fault, level, seed, 1, (NOISE_REFERENCE["force"],))
    kw.update(_plant_faults(fault, level, duration))
    r = simulate_dribbling_1dof(**kw)
    hand = kw["hand"]
    lost_time = float("nan")
    if r.failure is not None:
        lost_time = float(r.rest_time) if r.came_to_rest else _last_contact(r) + 2.0 * hand.T
    sel = _rms_window(r.t, duration)
    return dict(failure=r.failure, lost_time=lost_time, rms=_rms(r.z_hat - r.z_ball, sel),
                peak_force=float(np.max(np.abs(r.contact_force))),
                peak_power=float(np.max(np.abs(r.contact_force * r.zdot_hand))))


def _last_contact(r: Any) -> float:
    from systems.dribbling.ball1d import BallPhase

    contact = np.asarray(r.phase) == int(BallPhase.HAND_CONTACT)
    return float(np.asarray(r.t)[contact][-1]) if contact.any() else 0.0


def _ideal_hand_power(result: Any) -> float:
    """max |P| with P = -(f . v_E + m . omega_E): the power the ideal hand puts into the ball,
    from the contact wrench [f; m] of the ball on the hand about the {EE} origin and the hand's
    commanded twist [omega_E; v_E] (both rotated into {W})."""
    R = result.hand_pose[:, 3:12].reshape(-1, 3, 3, order="F")
    f_W = np.einsum("kij,kj->ki", R, result.contact_wrench[:, :3])
    m_W = np.einsum("kij,kj->ki", R, result.contact_wrench[:, 3:])
    V = result.meta["hand_spatial_velocity"]
    return float(np.max(np.abs(np.sum(f_W * V[:, 3:], axis=1) + np.sum(m_W * V[:, :3], axis=1))))


def _arm_row(r: Any, duration: float, power: float) -> dict:
    sel = _rms_window(r.t, duration)
    err = np.linalg.norm(r.ball_position_estimate - r.ball_position, axis=1)
    return dict(failure=r.failure, lost_time=float(r.t[-1]) if r.failure is not None else float("nan"),
                rms=_rms(err, sel), peak_force=float(np.max(np.linalg.norm(r.contact_wrench[:, :3], axis=1))),
                peak_power=power)


def _missed_contact_starts(hand: Any, level: float, duration: float) -> tuple[float, ...]:
    """Start times of the hand lifts of ``missed_bounce``: the apex of the hand trajectory at or
    after half the run (after the ramp-in), then every second period."""
    n = int(round(level))
    t0 = max(0.5 * duration, hand.ramp_duration + hand.T)
    ts = np.arange(t0, t0 + hand.T, 1e-3)
    t_apex = float(ts[int(np.argmax(hand_state(hand, ts)[0]))])
    return tuple(t_apex + 2.0 * hand.T * j for j in range(n))


def _run_planar(fault: str, level: float, seed: int, duration: float) -> dict:
    from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_planar

    s = DribbleArmScenario(duration=duration, seed=seed)
    kw = s.planar_kwargs()
    kw["sensor_fault"] = _sensor_fault(fault, level, seed, 6, _WRENCH_REFERENCE)
    kw.update(_plant_faults(fault, level, duration))
    if fault == "missed_bounce":
        kw["missed_contacts"] = _missed_contact_starts(s.controller.hand, level, duration)
    r = simulate_dribbling_planar(**kw)
    return _arm_row(r, duration, _ideal_hand_power(r))


def _run_lwr(fault: str, level: float, seed: int, duration: float) -> dict:
    from diagrams.dribbling.arm import DribbleArmScenario, simulate_dribbling_arm

    kw = DribbleArmScenario(duration=duration, seed=seed).arm_kwargs()
    if fault == "noise":
        kw["sensor_noise"] = (level * NOISE_REFERENCE["force"], level * NOISE_REFERENCE["torque"])
    else:
        kw["sensor_fault"] = _sensor_fault(fault, level, seed, 6, _WRENCH_REFERENCE)
    kw.update(_plant_faults(fault, level, duration))
    r = simulate_dribbling_arm(**kw)
    return _arm_row(r, duration, float(np.max(np.abs(r.meta["motor_power"]))))


def _run_elastic(fault: str, level: float, seed: int, duration: float) -> dict:
    from diagrams.dribbling.elastic_arm import DribbleElasticArmScenario, simulate_elastic_arm_dribbling

    s = DribbleElasticArmScenario(duration=duration, seed=seed)
    n = 5
    changes: dict[str, Any] = {}
    if fault == "noise":
        changes["joint_torque_noise"] = level * NOISE_REFERENCE["joint_torque"]
    else:
        changes["sensor_fault"] = _sensor_fault(fault, level, seed, n, (NOISE_REFERENCE["joint_torque"],) * n)
    changes.update(_plant_faults(fault, level, duration))
    params = dataclasses.replace(s.params, **changes)
    r = simulate_elastic_arm_dribbling(duration=duration, sigma_deg=s.sigma_deg, hand=s.hand, seed=seed, params=params)
    sel = _rms_window(r.t, duration)
    err = np.linalg.norm(r.ball_position_estimate - r.ball_position, axis=1)
    return dict(failure=r.failure, lost_time=float(r.lost_time), rms=_rms(err, sel),
                peak_force=float(np.max(np.linalg.norm(r.contact_force, axis=1))),
                peak_power=float(np.max(np.abs(r.motor_power))))


_RUNNERS = {"one_dof": _run_one_dof, "planar": _run_planar, "lwr": _run_lwr, "elastic": _run_elastic}


def run_fault(task: dict) -> dict:
    """One run of the campaign: ``task`` = dict(loop, fault, level, seed, duration) -> its row."""
    loop, fault, level, seed, duration = (task[k] for k in ("loop", "fault", "level", "seed", "duration"))
    out = _RUNNERS[loop](fault, float(level), int(seed), float(duration))
    row = dict(loop=loop, fault=fault, level=float(level), seed=int(seed), kept=out["failure"] is None, **out)
    return {k: row[k] for k in ROW_KEYS}


def run_fault_campaign(loop: str, faults: Iterable[Sequence[Any]] | None = None, *, seeds: Iterable[int] = (0,),
                       duration: float = 10.0, executor: Executor | None = None,
                       journal: str | Path | None = None, resume: bool = False) -> list[dict]:
    """Run ``loop`` (one of ``LOOPS``) under each fault of ``faults`` ((name, level) pairs of
    ``FAULTS``; None: every fault of the loop at every level) for each seed, ``duration``
    seconds each; one row per run (module docstring), in the order faults x seeds.

    ``executor``: None (serial), a ``concurrent.futures`` executor or a dask
    ``Client.get_executor()``; ``journal``: a JSON-lines file of the finished runs
    (``systems.common.long_runs.RunJournal``), continued with ``resume=True``. Bad input
    (an unknown loop, a fault the loop does not have, a level out of range, a negative seed, a
    duration <= 0) raises ``ValueError`` before anything runs."""
    pairs = check_faults(loop, faults)
    seeds = [require_int("seeds[i]", s, 0) for s in seeds]
    if not seeds:
        raise ValueError("seeds = () must name at least one seed")
    duration = require_positive("duration", duration)
    tasks = [((loop, name, repr(level), seed), dict(loop=loop, fault=name, level=level, seed=seed, duration=duration))
             for name, level in pairs for seed in seeds]
    identity = dict(runner="run_fault_campaign", loop=loop, duration=duration)
    log = open_journal(journal, identity, resume=resume)
    return run_batches(run_fault, tasks, journal=log, executor=executor)


# ---- tables and figures --------------------------------------------------------------------------

def survival(rows: Iterable[dict]) -> dict[tuple[str, str], float]:
    """{(loop, fault): fraction of its runs that kept the ball}."""
    counts: dict[tuple[str, str], list[int]] = {}
    for r in rows:
        c = counts.setdefault((r["loop"], r["fault"]), [0, 0])
        c[0] += bool(r["kept"])
        c[1] += 1
    return {k: kept / n for k, (kept, n) in counts.items()}


def _fmt(x: Any, spec: str) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return "-"
    return format(x, spec)


def markdown_table(rows: Iterable[dict]) -> str:
    """The rows as a markdown table (one line per run)."""
    lines = ["| loop | fault | level | seed | kept | lost at [s] | estimate RMS [cm] | peak force [N] | "
             "peak power [W] | failure |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['loop']} | {r['fault']} | {r['level']:g} | {r['seed']} | {'yes' if r['kept'] else 'no'} | "
                     f"{_fmt(r['lost_time'], '.2f')} | {_fmt(r['rms'] * 100 if r['rms'] == r['rms'] else r['rms'], '.2f')} | "
                     f"{_fmt(r['peak_force'], '.1f')} | {_fmt(r['peak_power'], '.1f')} | {r['failure'] or '-'} |")
    return "\n".join(lines) + "\n"


def survival_table(rows: Iterable[dict]) -> str:
    """Loop x fault survival (fraction of the runs kept) as a markdown table, '' where a loop
    does not have the fault, and each loop's share of faults survived."""
    rows = list(rows)
    surv = survival(rows)
    loops = [lp for lp in LOOPS if any(k[0] == lp for k in surv)]
    faults = [f for f in FAULTS if any(k[1] == f for k in surv)]
    lines = ["| loop | " + " | ".join(faults) + " | faults survived |", "|---" * (len(faults) + 2) + "|"]
    for lp in loops:
        cells = [f"{surv[(lp, f)]:.0%}" if (lp, f) in surv else "" for f in faults]
        runs = [r for r in rows if r["loop"] == lp]
        kept = sum(bool(r["kept"]) for r in runs)
        lines.append(f"| {lp} | " + " | ".join(cells) + f" | {kept}/{len(runs)} ({kept / len(runs):.0%}) |")
    return "\n".join(lines) + "\n"


def plot_survival(rows: Iterable[dict], path: str | Path | None = None) -> Any:
    """The loop x fault heat map of survival (fraction of the runs kept; grey: no such fault)."""
    import matplotlib.pyplot as plt

    surv = survival(rows)
    loops = [lp for lp in LOOPS if any(k[0] == lp for k in surv)]
    faults = [f for f in FAULTS if any(k[1] == f for k in surv)]
    M = np.full((len(loops), len(faults)), np.nan)
    for i, lp in enumerate(loops):
        for j, f in enumerate(faults):
            M[i, j] = surv.get((lp, f), np.nan)
    fig, ax = plt.subplots(figsize=(1.0 * len(faults) + 2.5, 0.7 * len(loops) + 1.8))
    cmap = plt.get_cmap("RdYlGn").with_extremes(bad="0.85")
    im = ax.imshow(np.ma.masked_invalid(M), cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
    for i in range(len(loops)):
        for j in range(len(faults)):
            ax.text(j, i, "n/a" if np.isnan(M[i, j]) else f"{M[i, j]:.0%}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(faults)), faults, rotation=35, ha="right")
    ax.set_yticks(range(len(loops)), loops)
    ax.set_title("dribbling fault campaign: share of runs that kept the ball")
    fig.colorbar(im, ax=ax, fraction=0.04)
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


# ---- the CLI scenario ----------------------------------------------------------------------------

@dataclass(frozen=True)
class FaultCampaignScenario:
    """The CLI ``fault-campaign``: every loop of ``loops`` under each of its faults (module
    docstring), one run per (fault, level, seed).

    Attributes:
        loops: the closed loops, among one_dof, planar, lwr and elastic.
        faults: the faults to run (names of ``FAULTS``); a loop runs those it has; empty: every
            fault of each loop.
        levels: "first" (each fault's first level: its smallest magnitude, both signs where it
            has two) or "all" (every level of ``FAULTS``).
        seeds: the seeds of each (fault, level), integers >= 0 (the sensor faults' draws).
        duration: simulated time of each run [s], > 0 (the arms: minutes per run).
        workers: worker processes, integer >= 1.
    """

    loops: tuple[str, ...] = LOOPS
    faults: tuple[str, ...] = ()
    levels: str = "first"
    seeds: tuple[int, ...] = (0,)
    duration: float = 10.0
    workers: int = 2

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.loops:
            raise ValueError("FaultCampaignScenario.loops = [] must name at least one loop")
        for lp in self.loops:
            require_choice("FaultCampaignScenario.loops[i]", lp, LOOPS)
        for f in self.faults:
            require_choice("FaultCampaignScenario.faults[i]", f, tuple(FAULTS))
        require_choice("FaultCampaignScenario.levels", self.levels, ("first", "all"))
        if not self.seeds:
            raise ValueError("FaultCampaignScenario.seeds = [] must name at least one seed")
        for sd in self.seeds:
            require_int("FaultCampaignScenario.seeds[i]", sd, 0)
        require_positive("FaultCampaignScenario.duration", self.duration)
        require_int("FaultCampaignScenario.workers", self.workers, 1)

    def faults_of(self, loop: str) -> list[tuple[str, float]]:
        """The (fault, level) pairs this scenario runs on ``loop``."""
        pairs = first_levels(loop) if self.levels == "first" else all_levels(loop)
        return [p for p in pairs if not self.faults or p[0] in self.faults]
