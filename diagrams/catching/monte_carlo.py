"""Monte-Carlo success rates for the six experimental sets of Table III (Schill and Buss,
T-RO 2018), relative 1-D route: the Drake ``RelativeBouncingBall`` driven by a bounded random
relative acceleration, from initial relative states perturbed by the release uncertainty.

Sets (Table III): initial relative state x(0) = [h(0), nu(0)], box height h_max, and the P3
motion they were planned with: Example 1 (gamma* = 25 m/s^2, band +-5, t_f = 0.1 s) for a-d,
Example 3 (gamma* = 39.5 m/s^2, band +-10, t_f = 0.101 s) for e-f. After P3 the deceleration
phase P4 provides gamma in [4, 20] m/s^2 (Example 1).

Uncertainties (bounded, uniform; our choices, the paper bounds them but gives no numbers):
    U1  release angle +-0.5 deg and speed +-1 %: mapped to the initial relative state by the
        ballistic path (9)-(16): the perturbed ball's offset along the nominal flight direction
        at t = 0 changes h(0), its speed along it changes nu(0) (the end-effector motion is planned
        offline for the nominal throw and not re-planned).
    U2  gamma(t) = centre + band * s(t), s a random smooth signal in [-1, 1] (three sines of
        random frequency 20-200 Hz and phase), in P3 and in P4.
    U3  restitution rho in [0.25, 0.35] (0.35 of Table I is the largest expected); the cuboid
        (set f) in [0.25, 0.45] (its edge collisions are less predictable).
Success: after P3 (t >= t_f) the ball never rises above the box height h_max (h_max = 0: contact
is established within P3, goal (29)), simulated until the Zeno time or 0.6 s.

Trials run in parallel through any ``concurrent.futures.Executor`` (``ProcessPoolExecutor``, or
a cluster executor such as dask.distributed's ``Client.get_executor()``); the same seed gives the
same numbers regardless of the executor.

Full route (``route="full"``): the throw-and-catch diagram (``diagrams.catching.throw_and_catch``) per
trial, with U1 applied to the physical release and U3 to the contact (``_full_trial``); the catch
is planned once per set and process for the set's x(0) (``full_route_plan``).

Arm route (``route="arm3d"``, ``arm_success_table``): the 7-DoF LWR catching in 3-D
(``diagrams.catching.arm3d.run_arm_catch``: stereo cameras, ``BallisticEstimator3D``,
``ArmCatchPlanner``), online (re-planned in flight from the estimate) or offline (the paper's
way: the plan made before the throw for the nominal throw, ``arm3d.nominal_arm_plan``, followed
open loop; the cameras run but are not used). The grid crosses three throw spreads (``ARM_TABLE_SPREADS``:
the paper-U1 analogue, human-like ``ThrowSpread3D()`` and twice that) with the camera noise at
the catch depth (``ARM_TABLE_SIGMAS``: 1, 3, 10 mm, turned into the rig's pixel noise by
``arm_pixel_sigma``).
"""
from __future__ import annotations

import copy
import logging
import math
import os
from collections.abc import Iterable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from typing import TypedDict

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from diagrams.catching import arm3d
from diagrams.catching.online import ThrowSpread, run_online_catch
from diagrams.catching.throw_and_catch import (
    BallContact,
    ThrowCatchPlan,
    calibrate_dissipation,
    measure_throw,
    plan_throw_and_catch,
    run_throw_and_catch,
)
from systems.catching.ballistic import BallisticPath
from systems.catching.camera import CameraParams
from systems.catching.online_planner import LATENCIES
from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.robot import TABLE_I
from systems.catching.stereo import StereoParams, pixel_sigma_for
from systems.catching.zeno import zeno_time_max
from systems.common.failures import ARM_CATCHING, BALL_LOST, CATCHING, LABELS, failure_counts, failure_summary
from systems.common.long_runs import open_journal, run_batches
from systems.common.markdown import md_table
from systems.common.progress import progress_or_none
from systems.common.simulation import make_simulator
from systems.common.validation import check_fields, require_int, require_range
from systems.disturbances import AccelerationProfile, RandomAcceleration


class Motion(TypedDict):
    """A catcher motion of ``MOTIONS``: the relative acceleration gamma* [m/s^2], its band
    (gamma in [gamma* - band, gamma* + band]) and the end t_f [s] of the first phase."""

    gamma: float
    band: float
    t_f: float


class InitialSet(TypedDict):
    """A set of Table III (``SETS``): the nominal x(0) = (h [m], nu [m/s]), the largest rebound
    ``h_max`` [m] counted a success (0: Zeno completion before t_f required), the ``motion``
    (a key of ``MOTIONS``) and the range of the restitution rho drawn (U3)."""

    x0: tuple[float, float]
    h_max: float
    motion: str
    rho: tuple[float, float]


MOTIONS: dict[str, Motion] = {"example1": Motion(gamma=25.0, band=5.0, t_f=0.1),
                              "example3": Motion(gamma=39.5, band=10.0, t_f=0.101)}
SETS: dict[str, InitialSet] = {
    "a": InitialSet(x0=(0.020, -0.46), h_max=0.0, motion="example1", rho=(0.25, 0.35)),
    "b": InitialSet(x0=(0.035, -0.46), h_max=0.0, motion="example1", rho=(0.25, 0.35)),
    "c": InitialSet(x0=(0.020, 0.00), h_max=0.0, motion="example1", rho=(0.25, 0.35)),
    "d": InitialSet(x0=(0.035, -0.46), h_max=0.005, motion="example1", rho=(0.25, 0.35)),
    "e": InitialSet(x0=(0.020, -0.68), h_max=0.0, motion="example3", rho=(0.25, 0.35)),
    "f": InitialSet(x0=(0.020, -0.68), h_max=0.0, motion="example3", rho=(0.25, 0.45)),
}
PAPER_TABLE_III = {"a": 75, "b": 38, "c": 43, "d": 75, "e": 80, "f": 78}
#: End of a trial [s] if the impacts have not accumulated.
T_END = 0.6
#: The routes of ``run_success_rates``.
ROUTES = ("relative", "full", "online", "arm3d")
#: Trials per batch (one journal line, one executor task) per route when ``batch_size`` is None:
#: a relative trial takes about a millisecond, a full one about 2 s, an online one about 5 s, an
#: arm trial 2-10 s.
BATCH_SIZES = {"relative": 50, "full": 1, "online": 5, "arm3d": 2}
#: Most impacts ``relative_events`` follows in one trial (Zeno completion ends a trial after a
#: few dozen; more means the event search is not converging, which raises ``EventSearchError``).
MAX_EVENTS = 10_000

_log = logging.getLogger(__name__)


class EventSearchError(RuntimeError):
    """An event search of the closed-form relative route stopped at its iteration cap (a
    numerical failure, not an outcome of the trial)."""


@dataclass(frozen=True)
class Uncertainty:
    """Bounds of U1-U3 (see module docstring).

    Attributes:
        release_angle_deg: U1, bound of the release-angle error [deg], >= 0.
        release_speed_rel: U1, bound of the relative release-speed error [1], >= 0 (0.01: +-1 %).
    """

    release_angle_deg: float = 0.5
    release_speed_rel: float = 0.01

    def __post_init__(self):
        check_fields(self)
        require_range("Uncertainty.release_angle_deg", self.release_angle_deg, 0.0, None)
        require_range("Uncertainty.release_speed_rel", self.release_speed_rel, 0.0, 1.0, hi_open=True)


def perturbed_initial_state(x0: Sequence[float], d_alpha: float, d_speed_rel: float,
                            path: BallisticPath | None = None) -> tuple[float, float]:
    """U1 mapped to the initial relative state: the perturbed ball at t = 0 against the nominal
    one, projected on the nominal flight direction."""
    T = TABLE_I
    path = path or BallisticPath(u_r=T["u_r"], w_r=T["w_r"], nu_r=T["nu_r"], alpha_r=T["alpha_r"], t_r=T["t_r"])
    pert = BallisticPath(u_r=path.u_r, w_r=path.w_r, nu_r=path.nu_r * (1 + d_speed_rel),
                         alpha_r=path.alpha_r + d_alpha, t_r=path.t_r, g=path.g)
    p0, p1 = np.array(path.position(0.0)), np.array(pert.position(0.0))
    v0, v1 = np.array(path.velocity(0.0)), np.array(pert.velocity(0.0))
    e = v0 / np.linalg.norm(v0)
    return max(0.0, x0[0] - float((p1 - p0) @ e)), x0[1] - float((v1 - v0) @ e)


def _draw(set_name, seed, unc):
    """The random quantities of one trial (same draws for both engines)."""
    spec = SETS[set_name]
    mot = MOTIONS[spec["motion"]]
    rng = np.random.default_rng(seed)
    d_alpha = np.radians(rng.uniform(-unc.release_angle_deg, unc.release_angle_deg))
    d_speed = rng.uniform(-unc.release_speed_rel, unc.release_speed_rel)
    rho = float(rng.uniform(*spec["rho"]))
    freqs, phases = rng.uniform(20, 200, 3), rng.uniform(0, 2 * np.pi, 3)
    h0, nu0 = perturbed_initial_state(spec["x0"], d_alpha, d_speed)
    prof = AccelerationProfile(mot["gamma"], mot["band"], mot["t_f"], tuple(map(float, freqs)), tuple(map(float, phases)))
    return h0, nu0, rho, prof


def _success(spec, t_f, zeno, h_peak):
    return (h_peak <= spec["h_max"] + 1e-9) if spec["h_max"] > 0 else (zeno is not None and zeno <= t_f)


def _trial(args):
    """One relative-route trial (module-level so that process executors can pickle it).
    ``args`` = (set, seed, uncertainty[, engine]) with engine "events" (default) or "drake".
    ``failure`` is None or ``BALL_LOST`` (``systems.common.failures``); ``horizon_reached``
    says that the impacts had not accumulated by ``T_END``, so ``h_peak_after_tf`` is the highest
    rebound up to ``T_END`` (the bound of the trial, not of the motion)."""
    set_name, seed, unc = args[:3]
    engine = args[3] if len(args) > 3 else "events"
    spec = SETS[set_name]
    h0, nu0, rho, prof = _draw(set_name, seed, unc)
    if engine == "events":
        z, h_peak = relative_events(h0, nu0, rho, prof, t_end=T_END)
    else:
        z, h_peak = _relative_drake(h0, nu0, rho, prof)
    ok = bool(_success(spec, prof.t_f, z, h_peak))
    return dict(set=set_name, seed=int(seed), success=ok, failure=None if ok else BALL_LOST, zeno_time=z,
                h0=h0, nu0=nu0, rho=rho, h_peak_after_tf=h_peak, horizon_reached=z is None)


def _relative_drake(h0, nu0, rho, prof):
    """Drake route: ``RelativeBouncingBall`` driven by ``RandomAcceleration`` (error-controlled
    RK3, witness-located impacts); the peak after t_f is sampled every 2 ms."""
    b = DiagramBuilder()
    ball = b.AddSystem(RelativeBouncingBall(rho))
    acc = b.AddSystem(RandomAcceleration(prof))
    b.Connect(acc.get_output_port(0), ball.get_input_port(0))
    sim = make_simulator(b.Build(), accuracy=1e-8, integration_scheme="runge_kutta3", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    ball.set_relative_state(ctx, h0, nu0)
    sim.Initialize()
    sim.AdvanceTo(prof.t_f)
    bctx = ball.GetMyContextFromRoot(ctx)
    h_peak = float(bctx.get_continuous_state_vector()[0])
    t = prof.t_f
    while t < T_END and ball.zeno_time(ctx) is None:
        t = min(T_END, t + 2e-3)
        sim.AdvanceTo(t)
        h_peak = max(h_peak, float(bctx.get_continuous_state_vector()[0]))
    return ball.zeno_time(ctx), h_peak


def _root(f, lo, hi, tol=1e-14):
    """The single sign change of f(tau) = (value, slope) on [lo, hi] (f(lo) >= 0 >= f(hi)):
    Newton steps kept inside the bracket, a bisection whenever a step leaves it or shrinks it by
    less than half (near the root the value is rounding noise, and Newton steps can then wander
    inside a bracket of 1e-13 s without closing it; a search with a plain step cap would stop
    there silently), until the bracket is below ``tol``. ``EventSearchError`` after
    ``200`` steps without that (never met: the bisections alone halve a 1 s bracket to 1e-14 s
    in 47 steps)."""
    lo0, hi0 = lo, hi
    x, bisect = hi, False
    for _ in range(200):
        width = hi - lo
        v, d = f(x)
        if v > 0:
            lo = x
        else:
            hi = x
        if hi - lo < tol:
            return hi
        step = x - v / d if (d != 0 and not bisect) else 0.5 * (lo + hi)
        x = step if lo < step < hi else 0.5 * (lo + hi)
        bisect = hi - lo > 0.5 * width
    raise EventSearchError(f"the event search on [{lo0!r}, {hi0!r}] s did not converge in 200 steps "
                           f"(bracket [{lo!r}, {hi!r}])")


def relative_events(h0: float, nu0: float, rho: float, profile: AccelerationProfile, *, v_zeno: float = 1e-4,
                    t_end: float = 0.6) -> tuple[float | None, float]:
    """Event-driven closed-form route of the relative ball (3)-(8) for an ``AccelerationProfile``:
    between impacts h and nu are closed form through the primitives of gamma; with gamma in
    [gamma_min, gamma_max], gamma_min > 0, h is concave, so each flight from h >= 0 has exactly
    one landing in [tau_lo, tau_hi] = roots of h0 + nu0 tau - gamma_max|min tau^2 / 2, found to
    1e-14 s by bracketed Newton. Impacts apply (4); Zeno completion exactly as
    ``RelativeBouncingBall`` (|nu-| < v_zeno, Zeno time extrapolated by the geometric series).
    Returns (Zeno time or None, highest h for t >= t_f up to the Zeno time or t_end).
    ``EventSearchError`` if a landing search or the event loop hits its cap (``MAX_EVENTS``)."""
    for k in (0, 1):
        if profile.bounds(k)[0] <= 0:
            raise ValueError(f"gamma_min = {profile.bounds(k)[0]!r} of phase {k} must be > 0 (concave flights)")
    t, h, nu = 0.0, float(h0), float(nu0)
    if h == 0.0 and nu < 0.0:
        if -nu < v_zeno:
            return 0.0, 0.0
        nu = -rho * nu
    peak = -np.inf if profile.t_f > 0 else h
    events = 0
    while t < t_end:
        events += 1
        if events > MAX_EVENTS:
            raise EventSearchError(f"relative_events: more than {MAX_EVENTS} flights before t = {t!r} s "
                                   f"(h0 = {h0!r}, nu0 = {nu0!r}, rho = {rho!r}): the impacts do not accumulate")
        k = profile.phase(t)
        t_phase_end = profile.t_f if k == 0 else t_end
        g_lo, g_hi = profile.bounds(k)
        S1_0, S2_0 = profile.primitives(t, k)
        t0, h0_, nu0_ = t, h, nu

        def state(tt):
            S1, S2 = profile.primitives(tt, k)
            tau = tt - t0
            return h0_ + (nu0_ + S1_0) * tau - (S2 - S2_0), nu0_ - (S1 - S1_0)

        tau_lo = (nu + math.sqrt(nu * nu + 2 * g_hi * h)) / g_hi
        tau_hi = (nu + math.sqrt(nu * nu + 2 * g_lo * h)) / g_lo
        if k == 1 and nu > 0:   # apex of this flight (nu decreasing), for the rebound height
            t_apex = t0 + _root(lambda x: (state(t0 + x)[1], -profile.value(t0 + x, k)), nu / g_hi, nu / g_lo)
            if t_apex <= t_end:
                peak = max(peak, state(t_apex)[0])
        elif k == 1:
            peak = max(peak, h)
        if t0 + tau_lo >= t_phase_end or (t0 + tau_hi > t_phase_end and state(t_phase_end)[0] > 0):
            # no landing in this phase: continue from its end
            h, nu = state(t_phase_end)
            t = t_phase_end
            if k == 1:
                break
            peak = h
            continue
        hi = min(tau_hi, t_phase_end - t0)
        tau = _root(lambda x: (state(t0 + x)[0], state(t0 + x)[1]), tau_lo, hi)
        t = t0 + tau
        nu_minus = state(t)[1]
        if -nu_minus < v_zeno:
            return t + 2 * rho * abs(nu_minus) / (profile.value(t, k) * (1 - rho)), max(peak, 0.0) if t >= profile.t_f else 0.0
        h, nu = 0.0, -rho * nu_minus
    return None, peak


def run_success_rates(*, sets: Iterable[str] = ("a", "b", "c", "d", "e", "f"), trials: int = 80,
                      route: str = "relative", seed: int = 0, executor: Executor | None = None, uncertainty: Uncertainty = Uncertainty(),
                      engine: str = "events", progress: bool = False, replan: bool = True,
                      throw: ThrowSpread | arm3d.ThrowSpread3D | None = None, camera: CameraParams | None = None,
                      budget: float = 0.1, latency: str = "modelled", batch_size: int | None = None,
                      journal: str | os.PathLike[str] | None = None, resume: bool = False,
                      cameras: StereoParams | None = None) -> dict:
    """Success rates, reproducible for a given seed (trial seeds are derived from it) whatever the
    executor (a ``concurrent.futures`` executor or dask.distributed's ``Client.get_executor()``;
    None runs in this process) and however often the run was interrupted and resumed.

    ``route="relative"`` / ``"full"`` (Table III): {set: dict(successes, trials, rate, paper,
    failures, horizon_reached, results)} for ``sets``; the relative route runs on ``engine``
    "events" (closed-form event-driven, ``relative_events``) or "drake" (the
    ``RelativeBouncingBall`` diagram) with the same random draws; the full route simulates the
    throw-and-catch diagram per trial.

    ``route="online"``: ``trials`` throws of spread ``throw`` (default ``ThrowSpread()``, human-
    like) seen by ``camera`` (default ``CameraParams()``), caught with in-flight re-planning
    (``replan=True``; ``budget`` and ``latency`` of the planner, ``run_online_catch``) or on the
    offline plan; returns {"online" or "offline": dict(successes, trials, rate, ci95 (Wilson),
    failures, results)}.

    ``route="arm3d"``: ``trials`` throws of spread ``throw`` (default ``ThrowSpread3D()``,
    human-like) caught by the 7-DoF LWR (``arm3d.run_arm_catch``), seen by the stereo ``cameras``
    (default ``StereoParams()``) and re-planned in flight (``replan=True``), or followed open loop
    on the plan made before the throw for the nominal throw (``replan=False``, the offline route;
    ``arm3d.nominal_arm_plan``; the cameras are not used); returns {"online" or "offline": dict(successes,
    trials, rate, ci95 (Wilson), failures (``ARM_CATCHING``), results)}.

    ``failures`` counts each failure name of ``systems.common.failures`` (``failure_counts``).
    The trials go to the executor in batches of ``batch_size`` (default ``BATCH_SIZES[route]``);
    with ``journal`` (a path) each finished batch is appended there (``systems.common.long_runs``)
    and ``resume=True`` continues the journal of an interrupted run with the same arguments and
    seed, computing only the missing batches.
    """
    if route not in ROUTES:
        raise ValueError(f"route = {route!r} is not one of {ROUTES}")
    trials = require_int("trials", trials, 1)
    batch_size = require_int("batch_size", BATCH_SIZES[route] if batch_size is None else batch_size, 1)
    if route == "arm3d":
        throw = arm3d.ThrowSpread3D() if throw is None else throw
        cameras = StereoParams() if cameras is None else cameras
        _check_arm(throw, cameras, replan)
        identity = dict(runner="run_success_rates", route=route, trials=trials, seed=int(seed), replan=bool(replan),
                        throw=throw, cameras=cameras, batch_size=batch_size)
        key = "online" if replan else "offline"
        tasks = _arm_tasks((key,), seed, trials, batch_size, throw, cameras, bool(replan))
        bar = progress_or_none(progress, trials, f"arm catching ({'re-planning' if replan else 'offline plan'}), "
                                                 "trials")
        values = _run(tasks, identity, journal, resume, executor, bar)
        return {key: _online_summary([r for batch in values for r in batch], ARM_CATCHING)}
    if route == "online":
        throw = ThrowSpread() if throw is None else throw
        camera = CameraParams() if camera is None else camera
        _check_online(throw, camera, budget, latency)
        identity = dict(runner="run_success_rates", route=route, trials=trials, seed=int(seed), replan=bool(replan),
                        throw=throw, camera=camera, budget=float(budget), latency=latency, batch_size=batch_size)
        key = "online" if replan else "offline"
        tasks = _online_tasks((key,), seed, trials, batch_size, throw, camera, bool(replan), budget, latency)
        bar = progress_or_none(progress, trials, f"online catching ({'re-planning' if replan else 'offline plan'}), "
                                                 "trials")
        values = _run(tasks, identity, journal, resume, executor, bar)
        return {key: _online_summary([r for batch in values for r in batch])}
    if engine not in ("events", "drake"):
        raise ValueError(f"engine = {engine!r} is not one of ('events', 'drake')")
    unknown = [s for s in sets if s not in SETS]
    if unknown:
        raise ValueError(f"sets {unknown} are not among {sorted(SETS)}")
    sets = tuple(sets)
    identity = dict(runner="run_success_rates", route=route, sets=sets, trials=trials, seed=int(seed),
                    uncertainty=uncertainty, engine=engine if route == "relative" else None, batch_size=batch_size)
    seeds = np.random.SeedSequence(int(seed)).spawn(len(sets))
    tasks = []
    for name, ss in zip(sets, seeds):
        trial_seeds = [int(x) for x in ss.generate_state(int(trials))]
        for k in range(0, trials, batch_size):
            jobs = tuple((name, s, uncertainty, engine) for s in trial_seeds[k:k + batch_size])
            tasks.append(((name, k // batch_size), (route, jobs)))
    bar = progress_or_none(progress, len(sets) * trials, f"catch Monte Carlo ({route} route), trials")
    values = _run(tasks, identity, journal, resume, executor, bar)
    results = [r for batch in values for r in batch]
    out = {}
    for name in sets:
        rs = [r for r in results if r["set"] == name]
        n_ok = sum(r["success"] for r in rs)
        out[name] = dict(successes=n_ok, trials=len(rs), rate=n_ok / len(rs), paper=PAPER_TABLE_III[name] / 80,
                         failures=failure_counts((r["failure"] for r in rs), CATCHING), horizon_reached=sum(bool(r.get("horizon_reached")) for r in rs),
                         results=rs)
    return out


def _run(tasks, identity, journal, resume, executor, bar) -> list:
    """``run_batches`` of ``_batch`` over ``tasks`` with the journal and progress bar."""
    j = open_journal(journal, identity, resume=resume)
    _log.info("%s: %d batches, %d in the journal %s", identity["runner"], len(tasks),
              0 if j is None else sum(k in j for k, _ in tasks), journal)
    try:
        return run_batches(_batch, tasks, journal=j, executor=executor, progress=bar, weight=_batch_weight)
    finally:
        if bar:
            bar.close()


def _batch(task) -> list:
    """One batch of trials (one executor task, one journal line): ``(route, jobs)``."""
    route, jobs = task
    fn = {"relative": _trial, "full": _full_trial, "online": _online_batch, "arm3d": _arm_batch}[route]
    if route in ("online", "arm3d"):
        return fn(jobs)
    out = []
    for job in jobs:
        try:
            out.append(fn(job))
        except EventSearchError as e:
            raise EventSearchError(f"set {job[0]}, trial seed {job[1]}: {e}") from e
    return out


def _batch_weight(task) -> int:
    route, jobs = task
    return len(jobs[0]) if route in ("online", "arm3d") else len(jobs)


def _check_online(throw, camera, budget, latency) -> None:
    if not isinstance(throw, ThrowSpread):
        raise ValueError(f"throw must be a ThrowSpread, got {type(throw).__name__}")
    if not isinstance(camera, CameraParams):
        raise ValueError(f"camera must be a CameraParams, got {type(camera).__name__}")
    require_range("budget", budget, 0.0, None)
    if latency not in LATENCIES:
        raise ValueError(f"latency = {latency!r} is not one of {LATENCIES}")


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple:
    """The Wilson score interval of a success rate (95 % for z = 1.96). It always contains the
    observed rate p = successes / trials and ends at exactly 1 (0) when every (no) trial succeeded;
    the bounds are clamped to that, since the closed form's rounding can leave the upper bound of
    100/100 at 1 - 1e-16, below p."""
    n, p = float(trials), successes / float(trials)
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return min(p, max(0.0, centre - half)), max(p, min(1.0, centre + half))


def _online_batch(args) -> list:
    """Trials of the online route (one task): the seeds, with the common settings. The solve
    times kept per plan: ``solve_times`` (the latency used), ``modelled_solve_times``,
    ``measured_solve_times`` (wall clock, metadata) and ``solve_times_used`` (of the plans used)."""
    seeds, throw, camera, replan, budget, latency = args
    out = []
    for s in seeds:
        r = run_online_catch(throw=throw, camera=camera, replan=replan, seed=int(s), budget=budget, latency=latency)
        out.append(dict(seed=int(s), success=bool(r.success), failure=r.failure, reason=r.reason, plans=len(r.plans),
                        plans_ok=sum(p["success"] for p in r.plans),
                        solve_times=[float(p["solve_time"]) for p in r.plans],
                        modelled_solve_times=[float(p["modelled_solve_time"]) for p in r.plans],
                        measured_solve_times=[float(p["measured_solve_time"]) for p in r.plans],
                        solve_times_used=[float(p["solve_time"]) for p in r.plans if p["success"]],
                        switch_times=[float(p["switch_time"]) for p in r.plans], throw=r.throw,
                        true_release=r.true_release, wall_time=float(r.wall_time)))
    return out


def _online_tasks(prefix: tuple, seed, trials, batch_size, throw, camera, replan, budget, latency) -> list:
    """The batches of one online cell: keys prefix + (batch index,), the same seeds in every cell."""
    seeds = [int(x) for x in np.random.SeedSequence(int(seed)).generate_state(int(trials))]
    return [(prefix + (k // batch_size,), ("online", (tuple(seeds[k:k + batch_size]), throw, camera, bool(replan),
                                                     float(budget), latency)))
            for k in range(0, len(seeds), batch_size)]


def _online_summary(results: list, names: tuple[str, ...] = CATCHING) -> dict:
    """A cell of a success table: successes, trials, rate, its Wilson 95 % interval, the
    failures counted by each of ``names`` and the trials' ``results``."""
    n_ok = sum(r["success"] for r in results)
    return dict(successes=n_ok, trials=len(results), rate=n_ok / len(results),
                ci95=wilson_interval(n_ok, len(results)), failures=failure_counts((r["failure"] for r in results), names),
                results=results)


#: The throw spreads of the online table: the paper's U1 and a human-like throw.
TABLE_SPREADS = (("paper U1 (+-1 %, +-0.5 deg)", ThrowSpread.paper()), ("human-like (+-5 %, +-3 deg, +-2 cm)", ThrowSpread()))
TABLE_SIGMAS = (0.001, 0.003, 0.01)


def online_success_table(*, trials: int = 100, sigmas: Iterable[float] = TABLE_SIGMAS,
                         spreads: Iterable[tuple[str, ThrowSpread]] = TABLE_SPREADS, seed: int = 0,
                         executor: Executor | None = None, progress: bool = False, camera: CameraParams = CameraParams(),
                         budget: float = 0.1, latency: str = "modelled", batch_size: int = BATCH_SIZES["online"],
                         journal: str | os.PathLike[str] | None = None, resume: bool = False) -> dict:
    """Success rate offline vs online for each throw spread and camera noise ``sigmas`` [m]
    (the other camera settings from ``camera``), ``trials`` per cell, with 95 % intervals and
    the failures counted by name (``systems.common.failures``). The offline route does not use
    the camera: one cell per spread. Every cell throws the same seeds, so offline and online see
    the same throws. All cells go to the executor as one list of batches (``batch_size``
    trials each); ``journal``/``resume`` as ``run_success_rates``. Returns ``rows`` (dicts) and
    ``markdown``."""
    trials = require_int("trials", trials, 1)
    batch_size = require_int("batch_size", batch_size, 1)
    _check_online(ThrowSpread(), camera, budget, latency)
    spreads = tuple((str(name), spread) for name, spread in spreads)
    sigmas = tuple(float(x) for x in sigmas)
    identity = dict(runner="online_success_table", trials=trials, sigmas=sigmas, spreads=spreads, seed=int(seed),
                    camera=camera, budget=float(budget), latency=latency, batch_size=batch_size)
    cells: dict[tuple[str | int, ...], list] = {}
    for i, (_, spread) in enumerate(spreads):
        _check_online(spread, camera, budget, latency)
        cells[("offline", i)] = _online_tasks(("offline", i), seed, trials, batch_size, spread, camera, False, budget,
                                              latency)
        for j, sigma in enumerate(sigmas):
            cam = replace(camera, sigma=sigma)
            cells[("online", i, j)] = _online_tasks(("online", i, j), seed, trials, batch_size, spread, cam, True,
                                                    budget, latency)
    rows = _grid_rows(cells, spreads, sigmas, trials, identity, journal, resume, executor, progress,
                      "offline-vs-online table, trials", CATCHING)
    return dict(rows=rows, markdown=online_table_markdown(rows, latency=latency))


def _grid_rows(cells: dict, spreads: tuple, sigmas: tuple, trials: int, identity: dict, journal, resume, executor,
               progress: bool, title: str, names: tuple[str, ...]) -> list:
    """Run the batches of an offline-vs-online grid (``cells``: key -> its batches; keys
    ("offline", i) and ("online", i, j) for spread i and camera noise j) round robin over the
    cells (an interrupted run has about as many trials in every cell) in one journal; the rows
    (spread, sigma, offline, online) of the table, each cell an ``_online_summary`` (offline None
    for a spread without an offline cell)."""
    tasks = [c[k] for k in range(max(len(c) for c in cells.values())) for c in cells.values() if k < len(c)]
    bar = progress_or_none(progress, len(cells) * trials, title)
    values = dict(zip((key for key, _ in tasks), _run(tasks, identity, journal, resume, executor, bar)))
    summary = {cell: _online_summary([r for key, _ in part for r in values[key]], names) for cell, part in cells.items()}
    return [dict(spread=name, sigma=sigma, offline=summary.get(("offline", i)), online=summary[("online", i, j)])
            for i, (name, _) in enumerate(spreads) for j, sigma in enumerate(sigmas)]


def _grid_markdown(rows: list, names: tuple[str, ...], offline: str, online: str) -> str:
    """An offline-vs-online table (``_grid_rows``): each cell with its Wilson 95 % interval, the
    trials not caught counted by each failure of ``names``."""
    labels = ", ".join(LABELS[name] for name in names)

    def cell(r):
        if r is None:
            return "not run"
        lo, hi = r["ci95"]
        return f"{r['successes']}/{r['trials']} ({100 * r['rate']:.0f} %, 95 % CI {100 * lo:.0f}-{100 * hi:.0f} %)"

    def fails(r):
        return "" if r is None else ", ".join(str(r["failures"][name]) for name in names)

    header = ["throw spread", "camera sigma [mm]", offline, online, f"offline not caught: {labels}",
              f"online not caught: {labels}"]
    return md_table(header, [[row["spread"], f"{1e3 * row['sigma']:g}", cell(row["offline"]), cell(row["online"]),
                              fails(row["offline"]), fails(row["online"])] for row in rows]) + "\n"


def online_table_markdown(rows: list, *, latency: str = "modelled") -> str:
    """The offline-vs-online table of ``online_success_table``'s rows, with the failures by name."""
    return _grid_markdown(rows, CATCHING, "offline (plan for the calibrated throw)",
                          f"online (camera + re-planning, {latency} latency)")


# ---- arm route: the 7-DoF LWR catching in 3-D (diagrams.catching.arm3d) ---------------------------
#: The paper-U1 analogue of the 3-D throw: the paper's robot throw is repeatable and its bounds
#: are not given (Sec. II, U1; Sec. VI: the release angle's offset, about 3 deg, "does not differ
#: notably in-between trials" and is calibrated out); the project's 2-D U1 (``ThrowSpread.paper()``,
#: ``Uncertainty``) takes +-1 % speed and +-0.5 deg, here in both azimuth and elevation, with no
#: release-position error.
ARM_PAPER_U1 = arm3d.ThrowSpread3D(speed=0.01, azimuth_deg=0.5, elevation_deg=0.5, position=0.0)
#: The throw spreads of the arm table: the paper-U1 analogue, human-like (``ThrowSpread3D()``)
#: and twice human-like.
ARM_TABLE_SPREADS = (("paper U1 (+-1 %, +-0.5 deg)", ARM_PAPER_U1),
                     ("human-like (+-5 %, +-3 deg, +-2 cm)", arm3d.ThrowSpread3D()),
                     ("2x human-like (+-10 %, +-6 deg, +-4 cm)",
                      arm3d.ThrowSpread3D(speed=0.1, azimuth_deg=6.0, elevation_deg=6.0, position=0.04)))
#: Camera noise of the arm table [m]: the depth standard deviation at the catch depth.
ARM_TABLE_SIGMAS = (0.001, 0.003, 0.01)


def catch_depth(cameras: StereoParams) -> float:
    """Depth [m] of the nominal arrival point (``arm3d.NOMINAL_ARRIVAL``, where the box meets the
    ball) along the optical axis of the rig ``cameras`` (1.53 m for ``StereoParams()``);
    ``ValueError`` if it is not in front of the rig."""
    (R, left), (_, right) = cameras.camera_poses()
    depth = float((np.asarray(arm3d.NOMINAL_ARRIVAL) - 0.5 * (left + right)) @ R[:, 2])
    if depth <= 0.0:
        raise ValueError(f"cameras: the catch point {arm3d.NOMINAL_ARRIVAL} is at depth {depth:.3g} m along the rig's "
                         f"axis (rig_position {cameras.rig_position}, rig_target {cameras.rig_target}); it must be in "
                         "front of the rig (depth > 0)")
    return depth


def arm_pixel_sigma(sigma: float, cameras: StereoParams) -> float:
    """The pixel noise [px] that gives the depth standard deviation ``sigma`` [m] at the catch
    depth (``catch_depth``) of the rig ``cameras``: sigma_Z = sqrt(2) Z^2 sigma_px / (f b) inverted
    (``stereo.pixel_sigma_for``). For a rectified pair the depth comes from the disparity alone,
    so this is the triangulation noise along the rig's axis at any point of depth Z; across the
    axis it is smaller, and off the axis the largest axis of the noise ellipsoid is oblique and
    somewhat larger (1.21 sigma at the default rig's catch point, 0.6 m off its axis)."""
    return pixel_sigma_for(sigma, catch_depth(cameras), cameras)


def _arm_record(seed: int, r: arm3d.ArmCatchResult) -> dict:
    """The journal record of one arm trial (plain data)."""
    plans = r.plans
    return dict(seed=int(seed), success=bool(r.success), failure=r.failure, reason=r.reason, plans=len(plans),
                plans_ok=sum(bool(e["accepted"]) for e in plans),
                solve_times=[float(e["solve_time"]) for e in plans],
                modelled_solve_times=[float(e.get("modelled_solve_time", e["solve_time"])) for e in plans],
                measured_solve_times=[float(e.get("measured_solve_time", math.nan)) for e in plans],
                solve_times_used=[float(e["solve_time"]) for e in plans if e["accepted"]],
                switch_times=[float(e["switch_time"]) for e in plans],
                throw={k: (np.asarray(v, float) if k == "d_position" else float(v)) for k, v in r.throw.items()},
                true_release=np.asarray(r.true_release, float), peak_torque=np.asarray(r.peak_torque, float),
                sim_time=float(r.t[-1]) if r.t.size else 0.0, wall_time=float(r.wall_time))


def _arm_batch(args) -> list:
    """Trials of the arm route (one task): the seeds with the common throw spread, cameras and
    route (``arm3d.run_arm_catch``: online ``replan=True``, offline ``replan=False``)."""
    seeds, throw, cameras, replan = args
    return [_arm_record(s, arm3d.run_arm_catch(throw=throw, cameras=cameras, replan=replan, seed=int(s))) for s in seeds]


def _arm_tasks(prefix: tuple, seed, trials, batch_size, throw, cameras, replan) -> list:
    """The batches of one arm cell: keys prefix + (batch index,), the same seeds in every cell."""
    seeds = [int(x) for x in np.random.SeedSequence(int(seed)).generate_state(int(trials))]
    return [(prefix + (k // batch_size,), ("arm3d", (tuple(seeds[k:k + batch_size]), throw, cameras, bool(replan))))
            for k in range(0, len(seeds), batch_size)]


def _check_arm(throw, cameras, replan) -> None:
    if not isinstance(throw, arm3d.ThrowSpread3D):
        raise ValueError(f"throw must be a ThrowSpread3D for route 'arm3d', got {type(throw).__name__}")
    if not isinstance(cameras, StereoParams):
        raise ValueError(f"cameras must be a StereoParams, got {type(cameras).__name__}")
    if not isinstance(replan, bool):
        raise ValueError(f"replan = {replan!r} must be True or False")


def arm_success_table(*, trials: int = 100, sigmas: Iterable[float] = ARM_TABLE_SIGMAS,
                      spreads: Iterable[tuple[str, arm3d.ThrowSpread3D]] = ARM_TABLE_SPREADS, seed: int = 0,
                      executor: Executor | None = None, progress: bool = False, cameras: StereoParams = StereoParams(),
                      batch_size: int = BATCH_SIZES["arm3d"], journal: str | os.PathLike[str] | None = None,
                      resume: bool = False, offline: bool = True) -> dict:
    """The arm's success rate offline vs online for each throw spread and camera noise ``sigmas``
    [m] (the depth standard deviation at the catch depth, ``arm_pixel_sigma``; the other rig
    settings from ``cameras``), ``trials`` per cell, with Wilson 95 % intervals and the failures
    counted by name (``ARM_CATCHING``). The offline route does not use the cameras: one cell per
    spread (``offline=False`` leaves these cells out: their rows' ``offline`` is None). Every cell throws the same seeds, so offline and online see the same throws. All
    cells go to the executor as one list of batches (``batch_size`` trials each), round robin;
    ``journal``/``resume`` as ``run_success_rates``. Returns ``rows`` (spread, sigma, offline,
    online) and ``markdown``."""
    trials = require_int("trials", trials, 1)
    batch_size = require_int("batch_size", batch_size, 1)
    spreads = tuple((str(name), spread) for name, spread in spreads)
    sigmas = tuple(float(x) for x in sigmas)
    if not spreads:
        raise ValueError("spreads must name at least one (name, ThrowSpread3D)")
    if not sigmas or any(not (math.isfinite(x) and x >= 0) for x in sigmas):
        raise ValueError(f"sigmas = {list(sigmas)!r} must be camera noise levels >= 0 [m]")
    for _, spread in spreads:
        _check_arm(spread, cameras, True)
    if not isinstance(offline, bool):
        raise ValueError(f"offline = {offline!r} must be True or False")
    identity = dict(runner="arm_success_table", trials=trials, sigmas=sigmas, spreads=spreads, seed=int(seed),
                    cameras=cameras, batch_size=batch_size, offline=offline)
    cells: dict[tuple[str | int, ...], list] = {}
    for i, (_, spread) in enumerate(spreads):
        if offline:
            cells[("offline", i)] = _arm_tasks(("offline", i), seed, trials, batch_size, spread, cameras, False)
        for j, sigma in enumerate(sigmas):
            cam = replace(cameras, pixel_sigma=arm_pixel_sigma(sigma, cameras))
            cells[("online", i, j)] = _arm_tasks(("online", i, j), seed, trials, batch_size, spread, cam, True)
    rows = _grid_rows(cells, spreads, sigmas, trials, identity, journal, resume, executor, progress,
                      "arm catching table, trials", ARM_CATCHING)
    return dict(rows=rows, markdown=arm_table_markdown(rows))


def arm_table_markdown(rows: list) -> str:
    """The offline-vs-online table of ``arm_success_table``'s rows, with the failures by name."""
    return _grid_markdown(rows, ARM_CATCHING, "offline (one plan for the nominal throw)",
                          "online (stereo cameras + re-planning, modelled latency)")




# ---- full route: the throw-and-catch diagram ----------------------------------------------
#: P3 settings per motion for the full route. Example 1 (sets a-d) fixes gamma* = 25 m/s^2
#: (band +-5) and t_f = 0.1 s, without the cost and without the transition-speed row of (41)
#: (the paper used (42) only "to find a dynamically feasible joint trajectory" for them; with
#: the row, no such plan exists in this model). Example 3 (e, f) is this project's optimum of (42).
FULL_P3 = {"example1": dict(delta_gamma=5.0, lower=[0, 0, -2, -2, 0.1, 25.0], upper=[0.015, 0.015, 2, 2, 0.1, 25.0],
                            qdot_min=TABLE_I["qdot_max"]),
           "example3": dict()}


def full_route_wall_height(set_name: str) -> float:
    """Catcher box walls: a low-edge box (r) for h_max = 0, r + h_max otherwise (set d: the
    ball may rebound h_max above its resting height and stay in the box)."""
    return TABLE_I["r"] + SETS[set_name]["h_max"]


_FULL_CACHE: dict = {}


def full_route_plan(set_name: str) -> ThrowCatchPlan:
    """The calibrated throw and the catch planned for the set's x(0), planned once per set and
    process; every call returns its own deep copy (a caller that changes it changes no other run)."""
    if "throw" not in _FULL_CACHE:
        _FULL_CACHE["throw"] = measure_throw()
    if set_name not in _FULL_CACHE:
        spec = SETS[set_name]
        _FULL_CACHE[set_name] = plan_throw_and_catch(throw=_FULL_CACHE["throw"], x1_0=spec["x0"][0],
                                                     x2_0=spec["x0"][1], **FULL_P3[spec["motion"]])
    return copy.deepcopy(_FULL_CACHE[set_name])


def _full_trial(args):
    """One full-route trial: U1 turns/scales the ball velocity 10 ms after release, U3 sets the
    contact dissipation for the drawn restitution (``calibrate_dissipation`` at 0.68 m/s), U2
    is what PD tracking and contact produce (no extra noise). Same U1/U3 draws as the relative
    route for the same seed."""
    set_name, seed, unc = args[:3]
    rng = np.random.default_rng(seed)
    d_alpha = np.radians(rng.uniform(-unc.release_angle_deg, unc.release_angle_deg))
    d_speed = rng.uniform(-unc.release_speed_rel, unc.release_speed_rel)
    rho = float(rng.uniform(*SETS[set_name]["rho"]))
    contact = replace(BallContact(), dissipation=calibrate_dissipation(rho))
    res = run_throw_and_catch(plan=full_route_plan(set_name), contact=contact,
                              wall_height=full_route_wall_height(set_name), release_perturbation=(d_alpha, d_speed))
    return dict(set=set_name, seed=int(seed), success=bool(res.success), failure=res.failure, reason=res.reason,
                zeno_time=None, rho=rho, d_alpha=float(d_alpha), d_speed=float(d_speed),
                ball_in_box=res.ball_in_box.tolist())


def predicted_zeno_time(set_name: str, rho: float = 0.35) -> float:
    """Theorem 2's Z_max (27) at the set's nominal x(0) with its P3 acceleration band: the
    theory predicts success for Z_max < t_f (29)."""
    s, m = SETS[set_name], MOTIONS[SETS[set_name]["motion"]]
    return float(zeno_time_max(*s["x0"], rho, m["gamma"] - m["band"], m["gamma"] + m["band"]))


def table_iii_markdown(rates: dict) -> str:
    """Table III of ``run_success_rates`` (relative or full route), the failures by name."""
    rows = []
    for name, r in rates.items():
        s = SETS[name]
        m = MOTIONS[s["motion"]]
        rows.append([name, f"{s['x0'][0]:.3f}", f"{s['x0'][1]:.2f}", f"{s['h_max']:.3f}", f"{s['motion']} ({m['t_f']} s)",
                     f"{predicted_zeno_time(name):.3f}", f"{r['successes']}/{r['trials']} ({100 * r['rate']:.0f} %)",
                     failure_summary(r["failures"]), f"{PAPER_TABLE_III[name]}/80 ({100 * r['paper']:.0f} %)"])
    return md_table(["set", "h(0) [m]", "nu(0) [m/s]", "h_max [m]", "motion (t_f)", "Z_max (27) [s]", "project",
                     "not caught", "paper"], rows) + "\n"


@dataclass(frozen=True)
class CatchMonteCarloScenario:
    """Table III / Fig. 19 (CLI ``catch-monte-carlo``).

    Attributes:
        trials: trials per set, integer >= 1 (full route: about 2 s each; online: about 5 s).
        route: "relative" (1-D relative ball), "full" (the throw-and-catch diagram) or "online"
            (camera, estimator and in-flight re-planning).
        sets: the initial-state sets of Table III, among a-f (not used by the online route).
        seed: seed of the trials' random draws, integer >= 0.
        workers: worker processes, integer >= 1.
        uncertainty: the release uncertainty U1 (relative and full routes).
        engine: the relative route's engine: "events" (closed-form, event-driven) or "drake"
            (the RelativeBouncingBall diagram).
        replan: online route: re-plan in flight (true) or keep the offline plan (false).
        latency: online route: the planner's latency, "modelled" or "measured".
        throw: online route: the spread of the throws.
        camera: online route: the camera that sees the ball.
        batch_size: trials per journal batch, integer >= 0 (0: the route's default, BATCH_SIZES).
    """

    trials: int = 80
    route: str = "relative"
    sets: tuple[str, ...] = tuple(SETS)
    seed: int = 0
    workers: int = 2
    uncertainty: Uncertainty = Uncertainty()
    engine: str = "events"
    replan: bool = True
    latency: str = "modelled"
    throw: ThrowSpread = ThrowSpread()
    camera: CameraParams = CameraParams()
    batch_size: int = 0

    def __post_init__(self):
        check_fields(self)
        require_int("CatchMonteCarloScenario.trials", self.trials, 1)
        require_int("CatchMonteCarloScenario.workers", self.workers, 1)
        require_int("CatchMonteCarloScenario.seed", self.seed, 0)
        require_int("CatchMonteCarloScenario.batch_size", self.batch_size, 0)
        if self.route not in ROUTES:
            raise ValueError(f"CatchMonteCarloScenario.route = {self.route!r} must be 'relative', 'full' or 'online'")
        if self.engine not in ("events", "drake"):
            raise ValueError(f"CatchMonteCarloScenario.engine = {self.engine!r} must be 'events' or 'drake'")
        if self.latency not in LATENCIES:
            raise ValueError(f"CatchMonteCarloScenario.latency = {self.latency!r} must be 'modelled' or 'measured'")
        if not self.sets or any(s not in SETS for s in self.sets):
            raise ValueError(f"CatchMonteCarloScenario.sets = {list(self.sets)!r} must be a non-empty selection of "
                             f"{sorted(SETS)}")


@dataclass(frozen=True)
class CatchOnlineTableScenario:
    """The offline-vs-online table (CLI ``catch-online-table``) over camera noise and both throw
    spreads (``TABLE_SPREADS``).

    Attributes:
        trials: trials per cell, integer >= 1 (about 5 s each).
        sigmas: the camera noise levels of the rows [m], each >= 0.
        camera: the other camera settings (its own sigma is replaced by each of ``sigmas``).
        latency: the planner's latency, "modelled" or "measured".
        seed: seed of the trials' random draws, integer >= 0.
        workers: worker processes, integer >= 1.
    """

    trials: int = 100
    sigmas: tuple[float, ...] = TABLE_SIGMAS
    camera: CameraParams = CameraParams()
    latency: str = "modelled"
    seed: int = 0
    workers: int = 2

    def __post_init__(self):
        check_fields(self)
        if self.latency not in LATENCIES:
            raise ValueError(f"CatchOnlineTableScenario.latency = {self.latency!r} must be 'modelled' or 'measured'")
        require_int("CatchOnlineTableScenario.trials", self.trials, 1)
        require_int("CatchOnlineTableScenario.workers", self.workers, 1)
        require_int("CatchOnlineTableScenario.seed", self.seed, 0)
        if not self.sigmas or any(not (math.isfinite(x) and x >= 0) for x in self.sigmas):
            raise ValueError(f"CatchOnlineTableScenario.sigmas = {list(self.sigmas)!r} must be camera noise levels >= 0 [m]")


#: The throw spreads of ``ARM_TABLE_SPREADS`` by scenario name.
ARM_SPREAD_NAMES = ("paper_u1", "human", "human_x2")


@dataclass(frozen=True)
class ArmCatchTableScenario:
    """The arm's offline-vs-online table (CLI ``catch-arm-table``, ``arm_success_table``) over
    throw spread and camera noise.

    Attributes:
        trials: trials per cell, integer >= 1 (2-10 s each).
        sigmas: the camera noise levels of the online columns [m]: the depth standard deviation
            at the catch depth, each >= 0 (the rig's pixel noise follows, ``arm_pixel_sigma``).
        spreads: the throw spreads of the rows, among "paper_u1" (+-1 %, +-0.5 deg), "human"
            (ThrowSpread3D()) and "human_x2" (twice human-like).
        cameras: the other stereo-rig settings (its pixel noise is replaced per column).
        offline: also run the offline cells (one plan made before the throw for the nominal
            throw, followed open loop; one cell per spread).
        seed: seed of the trials' random draws, integer >= 0.
        workers: worker processes, integer >= 1.
        batch_size: trials per journal batch, integer >= 1.
    """

    trials: int = 100
    sigmas: tuple[float, ...] = ARM_TABLE_SIGMAS
    spreads: tuple[str, ...] = ARM_SPREAD_NAMES
    cameras: StereoParams = StereoParams()
    offline: bool = True
    seed: int = 0
    workers: int = 2
    batch_size: int = BATCH_SIZES["arm3d"]

    def __post_init__(self) -> None:
        check_fields(self)
        require_int("ArmCatchTableScenario.trials", self.trials, 1)
        require_int("ArmCatchTableScenario.workers", self.workers, 1)
        require_int("ArmCatchTableScenario.seed", self.seed, 0)
        require_int("ArmCatchTableScenario.batch_size", self.batch_size, 1)
        if not isinstance(self.offline, bool):
            raise ValueError(f"ArmCatchTableScenario.offline = {self.offline!r} must be true or false")
        if not self.sigmas or any(not (math.isfinite(x) and x >= 0) for x in self.sigmas):
            raise ValueError(f"ArmCatchTableScenario.sigmas = {list(self.sigmas)!r} must be camera noise levels "
                             ">= 0 [m]")
        if not self.spreads or any(s not in ARM_SPREAD_NAMES for s in self.spreads) or \
                len(set(self.spreads)) != len(self.spreads):
            raise ValueError(f"ArmCatchTableScenario.spreads = {list(self.spreads)!r} must be a non-empty selection "
                             f"of {list(ARM_SPREAD_NAMES)} without repeats")

    def table_spreads(self) -> tuple[tuple[str, arm3d.ThrowSpread3D], ...]:
        """The (name, ThrowSpread3D) rows of ``spreads``."""
        return tuple(ARM_TABLE_SPREADS[ARM_SPREAD_NAMES.index(s)] for s in self.spreads)
