"""Command-line interface: ``python -m diagrams <command> --out DIR [--scenario FILE] [--set PATH=VALUE ...]``.

Every command runs one scenario, a dataclass of the papers' defaults (``python -m diagrams
scenario <command>`` prints it as YAML; the shipped files are in ``diagrams/scenarios/``). The
scenario is read in this order: its defaults, the ``--scenario`` file, the command's shortcut
options (``--duration`` ...), the ``--set`` overrides. Every command writes plots (PNG) and data
(``.npz``) into ``--out`` (created if needed), never into the source tree; every ``.npz`` it
writes holds an entry ``scenario`` with the YAML text of the full scenario it ran.

Bad arguments end with one line naming the argument and the valid range, exit status 2: a
scenario file that is not YAML, is empty or names an unknown field (the message gives its
dotted path and the closest valid names), a ``--set`` of the wrong kind, an empty ``--out``, a
``--scheduler`` that is not an address (``tcp://HOST:PORT``, ``HOST:PORT`` or ``local``) or
where no scheduler answers within ``SCHEDULER_TIMEOUT_S``. All of them are checked before the
``--out`` folder is created.

``python -m diagrams play NAME [--duration S] [--record FILE.html]`` is the live playground
(``diagrams.playground``): no scenario and no ``--out``; it prints the Meshcat address to open.
"""
from __future__ import annotations

import argparse
import asyncio
import contextlib
import dataclasses
import logging
import math
import os
import re
import socket
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from diagrams.catching import arm_figures
from diagrams.catching import figures as catching_figures
from diagrams.catching.arm3d import run_arm_catch
from diagrams.catching.examples import CatchPlanScenario, CatchTheoryScenario
from diagrams.catching.monte_carlo import (
    T_END,
    ArmCatchTableScenario,
    CatchMonteCarloScenario,
    CatchOnlineTableScenario,
    arm_success_table,
    online_success_table,
    run_success_rates,
    table_iii_markdown,
)
from diagrams.catching.throw_and_catch import ThrowAndCatchScenario
from diagrams.dribbling import arm as dribbling_arm
from diagrams.dribbling import faults as dribbling_faults
from diagrams.dribbling import figures as dribbling_figures
from diagrams.dribbling.elastic_arm import DribbleElasticArmScenario
from diagrams.dribbling.observer_study import Q01, Q02, plot_observer_study, run_observer_study
from diagrams.dribbling.one_dof import Dribble1DofScenario, plot_dribbling
from diagrams.dribbling.replay import dribbling_1dof_replay, dribbling_arm_replay
from diagrams.esp import figures as esp_figures
from diagrams.esp.experiments import EspGainsScenario, EspImpactScenario, EspTrackingScenario
from diagrams.playground import PLAYGROUNDS
from diagrams.scenarios import ScenarioError, dump_scenario, load_scenario
from systems.catching.planner import excess_text, status_text
from systems.common.failures import failure_summary
from systems.common.long_runs import journal_part, process_pool
from systems.common.validation import check_fields


@dataclasses.dataclass(frozen=True)
class DemoScenario:
    """The main demo (``make demo``): one scenario per part, shortened where the full figure
    takes minutes (cycle maps on a 100 x 100 grid, the impact experiment at medium stiffness
    only, 6 s 6-DoF runs).

    Attributes:
        dribble_1dof: the 1-DoF dribbling run (Fig. 20, ``dribble-1dof``).
        dribble_cycle: the cycle analysis (``dribble-cycle``).
        esp_gains: the ESP gain maps (``esp-gains``).
        esp_impact: the impact experiment (``esp-impact``).
        catch_theory: the catching theory figures (``catch-theory``).
        throw_and_catch: the throw-and-catch run (``throw-and-catch``).
        dribble_arm: the 6-DoF dribbling runs, planar case and observer study (``dribble-arm``).
    """

    dribble_1dof: Dribble1DofScenario = Dribble1DofScenario()
    dribble_cycle: dribbling_figures.DribbleCycleScenario = dribbling_figures.DribbleCycleScenario(grid=100)
    esp_gains: EspGainsScenario = EspGainsScenario()
    esp_impact: EspImpactScenario = EspImpactScenario(stiffnesses=("medium",), duration=1.5)
    catch_theory: CatchTheoryScenario = CatchTheoryScenario()
    throw_and_catch: ThrowAndCatchScenario = ThrowAndCatchScenario()
    dribble_arm: dribbling_arm.DribbleArmScenario = dribbling_arm.DribbleArmScenario(duration=6.0)

    def __post_init__(self):
        check_fields(self)


# ---- commands: (scenario, out folder, options) -> None ------------------------------------

def _dribble_1dof(s: Dribble1DofScenario, out: Path, opts) -> None:
    t0 = time.perf_counter()
    res = s.simulate()
    wall = time.perf_counter() - t0
    res.save(out / "fig20_dribbling_1dof.npz")
    plot_dribbling(res, out / "fig20_dribbling_1dof.png")
    if opts.html:
        print(f"  wrote replay {dribbling_1dof_replay(res, out / 'dribbling_1dof_replay.html')}")
    print(f"dribble-1dof: {s.duration:g} s simulated in {wall:.2f} s ({s.duration / wall:.1f}x real time); "
          f"{res.n_floor_impacts} floor impacts, {res.contact_start_times.size} hand contacts; "
          f"{'kept' if res.failure is None else f'{res.failure}: {res.reason}'}")
    after = res.t > res.contact_end_times[0] if res.contact_end_times.size else res.t > 0
    if after.any():
        print(f"  observer after the first contact: max |z error| = "
              f"{np.max(np.abs(res.z_hat - res.z_ball)[after]):.2e} m, median |zdot error| = "
              f"{np.median(np.abs(res.zdot_hat - res.zdot_ball)[after]):.2e} m/s")
    print(f"  wrote {out / 'fig20_dribbling_1dof.png'} and .npz")


def _dribble_cycle(s, out: Path, opts) -> None:
    F = dribbling_figures
    journal, resume = journal_path(out, "dribble-cycle"), getattr(opts, "resume", False)
    r11 = F.fig11_13_14(out, K_values=s.fig11_stiffnesses, journal=journal, resume=resume)
    cycles = dict(r11["cycles"])
    missing = [K for K in s.table_stiffnesses if float(K) not in cycles]
    if missing:
        cycles.update(F.simulated_cycles(missing, journal=journal_part(journal, "table1"), resume=resume))
    r15 = F.fig15_16_table1(out, n_grid=s.grid, K_values=s.table_stiffnesses, fig11_cycles=cycles)
    F.fig17(out)
    F.fig19(out, eps=s.observer_eps)
    F.stability_route_comparison(out)
    if s.poincare_grid:
        print("route comparison:", F.stability_map_comparison(out, n=s.poincare_grid,
                                                              journal=journal_part(journal, "poincare"), resume=resume))
    print(r15["markdown"])
    if r11["K_H_opt_bound"]:
        print(f"Fig. 14: peak power smallest at the {r11['K_H_opt_bound']} end of the K_H grid, {r11['K_H_opt']:.0f} N/m "
              "(a bound of the grid, not a minimum)")
    else:
        print(f"Fig. 14: peak power minimised at K_H = {r11['K_H_opt']:.0f} N/m on the grid")
    print(f"wrote figures 11, 13-17, 19, stability_routes and table_I.md into {out}")


def _esp_gains(s: EspGainsScenario, out: Path, opts) -> None:
    r = esp_figures.fig5_6_gains(out, n=s.n)
    for name in ("esp", "fl"):
        print(f"{name} gain ranges over M in [0.01, 1.1], K in [40, 900]:",
              ", ".join(f"k{i + 1} [{lo:.3g}, {hi:.3g}]" for i, (lo, hi) in enumerate(r["ranges"][name])))
    print(f"wrote fig05_gains.png, fig06_gain_cuts.png into {out}")


def _esp_impact(s: EspImpactScenario, out: Path, opts) -> None:
    r = esp_figures.fig12_13_impact(out, controllers=s.controllers, stiffnesses=s.stiffnesses, duration=s.duration,
                                    impact=s.impact, simulator_config=s.simulator_config)
    print(r["table"])
    print(f"wrote fig12_impact.png, fig13_local_stiffness.png, impact_*.npz into {out}")


def _esp_tracking(s: EspTrackingScenario, out: Path, opts) -> None:
    r = esp_figures.fig14_15_tracking(out, controllers=s.controllers, stiffness=s.stiffness,
                                      simulator_config=s.simulator_config)
    for kind in ("tracking", "tracking_friction", "disturbance"):
        for c, res in r[kind].items():
            res.save(out / f"{kind}_{c.replace('+', 'plus')}_{s.stiffness}.npz")
    for c, res in r["tracking"].items():
        rf, rd = r["tracking_friction"][c], r["disturbance"][c]
        print(f"{c}: tracking max error {max(res.metadata['max_error_deg']):.3f} deg (ideal), "
              f"{max(rf.metadata['max_error_deg']):.3f} deg (unmodelled friction); "
              f"push rejected into +-1 deg after {esp_figures.format_settle_time(rd.settle_time, ' s', rd.failure)}")
    q = esp_figures.quasi_rigid_limit(out)
    print("quasi-rigid limit, max |u_ESP - u_PD+| [Nm] for K =", q["K"].tolist(), ":",
          np.round(q["max_difference"], 5).tolist())
    print(f"wrote fig14_tracking.png, fig15_disturbance.png, quasi_rigid_limit.png into {out}")


def _catch_theory(s: CatchTheoryScenario, out: Path, opts) -> None:
    C = catching_figures
    z7 = C.fig7(out, rho=s.rho)
    r8, r15, r11 = C.fig8(out, rho=s.rho), C.fig15(out, rho=s.rho), C.fig11(out, rho=s.rho)
    print(f"Example 1 (Fig. 7): Zeno time {z7['unstable']:.3f} s for the most unstable pattern (paper 0.34 s), "
          f"{z7['sine']:.3f} s for the noisy sine")
    print(f"Fig. 8: max Z_max in the subspace {r8['max_Z']:.3f} s; Fig. 15 (Example 3 bounds): {r15['max_Z']:.3f} s "
          f"(paper: 0.28 s -> 0.22 s); Corollary 2 x2_rob = {r8['v_rob']:.3f} / {r15['v_rob']:.3f} m/s")
    print(f"Fig. 11: {100 * r11['zero_fraction']:.0f} % of the grid is in contact at t_f")
    r9 = C.fig9(out)
    np.savez(out / "fig09_example2.npz", allow_pickle=True, **{f"{k}_{q}": v for k, r in r9.items() for q, v in r.items()
                                             if isinstance(v, np.ndarray)})
    print("Example 2 (Fig. 9), gamma before the first impact [m/s^2] (gamma* = 25): " + ", ".join(
        f"({k}) {lo:.1f}..{hi:.1f}" for k, (lo, hi) in ((k, v["gamma_range_before_impact"]) for k, v in r9.items())))
    print(f"wrote fig07, fig08, fig09, fig11, fig15 into {out}")


def _catch_plan(s: CatchPlanScenario, out: Path, opts) -> None:
    r = catching_figures.fig13_14_plan(out, s.settings)
    solved = f"solved by {r['solver'].upper()}" if r["success"] else f"not solved ({status_text(r['status'])})"
    print(f"P3 plan (Example 3): {solved}; kappa gamma_min t_f = {r['objective']:.3f} (paper 0.12), "
          f"gamma* = {r['gamma']:.2f} m/s^2 (paper 39.5), t_f = {r['t_f']:.3f} s (paper 0.101), "
          f"p = [{', '.join(f'{x:.4f}' for x in r['p'])}] (paper [0.013, 0.003, -0.57, 0.055])")
    print(f"the same gamma* and t_f with the standard kinematics (q3 = 0): {excess_text(r['sk_excess'])}")
    print(f"wrote fig13_torques.png, fig14_virtual_joint.png into {out}")


def _throw_and_catch(s: ThrowAndCatchScenario, out: Path, opts) -> None:
    r = s.run()
    catching_figures.plot_throw_and_catch(r, out / "fig17_throw_and_catch.png")
    np.savez(out / "throw_and_catch.npz", t=r.t, ball_uw=r.ball_uw, ball_velocity_uw=r.ball_velocity_uw,
             catcher_q=r.catcher_q, catcher_q_desired=r.catcher_q_desired, thrower_q=r.thrower_q,
             thrower_q_desired=r.thrower_q_desired, catcher_tau=r.catcher_tau, thrower_tau=r.thrower_tau,
             ball_in_box=r.ball_in_box, success=r.success)
    p3 = r.plan.p3
    print(f"throw-and-catch: success {r.success}; ball at {np.round(1e3 * r.ball_in_box, 1).tolist()} mm in the box "
          f"frame; P3 t_f = {p3.t_f:.3f} s, gamma* = {p3.gamma:.1f} m/s^2; "
          f"{r.plan.t_end - r.plan.t_start:.2f} s simulated at {r.real_time_factor:.2f}x real time")
    print(f"wrote fig17_throw_and_catch.png and throw_and_catch.npz into {out}")


#: Seconds to wait for a dask scheduler to answer (the TCP probe before --out is created, and
#: the client's connection) before the run ends with one line.
SCHEDULER_TIMEOUT_S = 10.0
_ADDRESS = re.compile(r"(?:tcp://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?):([0-9]{1,5})")


def _scheduler_address(text: str) -> str:
    """``--scheduler`` as ``"local"`` or ``tcp://HOST:PORT``; ``ScenarioError`` for any other form."""
    if text == "local":
        return text
    m = _ADDRESS.fullmatch(text.strip())
    if not m or not 1 <= int(m.group(2)) <= 65535:
        raise ScenarioError(f"--scheduler {text!r} is not an address: expected tcp://HOST:PORT, HOST:PORT "
                            "(port 1-65535) or 'local'")
    return f"tcp://{m.group(1)}:{int(m.group(2))}"


async def _dask_handshake(address: str, timeout: float) -> None:
    from distributed.comm import connect

    comm = await asyncio.wait_for(connect(address, timeout=timeout), timeout)
    await comm.close()


def _check_scheduler(text: str) -> str:
    """The ``--scheduler`` address, checked before anything is written: its form, that
    dask.distributed is installed, and (an address) that a dask scheduler there completes the
    comm handshake within ``SCHEDULER_TIMEOUT_S``: first a plain TCP connection (a refused or
    unknown host fails at once), then dask's handshake under a time-out of ours (the client's
    own ``timeout`` does not cover the handshake read: a listener that never answers would
    hang it forever)."""
    address = _scheduler_address(text)
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        raise ScenarioError("--scheduler needs dask.distributed: pip install '.[cluster]'") from None
    if address == "local":
        return address
    host, _, port = address[len("tcp://"):].rpartition(":")
    no_answer = f"--scheduler {text}: no dask scheduler answers at {address}"
    try:
        with socket.create_connection((host.strip("[]"), int(port)), timeout=SCHEDULER_TIMEOUT_S):
            pass
    except TimeoutError:
        raise ScenarioError(f"{no_answer} within {SCHEDULER_TIMEOUT_S:g} s") from None
    except OSError as e:
        raise ScenarioError(f"{no_answer} ({e.strerror or e})") from None
    try:
        asyncio.run(_dask_handshake(address, SCHEDULER_TIMEOUT_S))
    except (OSError, asyncio.TimeoutError) as e:
        raise ScenarioError(f"{no_answer}: something listens there but did not complete dask's handshake within "
                            f"{SCHEDULER_TIMEOUT_S:g} s ({type(e).__name__})") from None
    return address


@contextlib.contextmanager
def _executor(scheduler, workers: int):
    """``concurrent.futures``-style executor: local processes (which die with this process, even
    when it is killed), a dask LocalCluster ("local") or a dask.distributed scheduler at an address."""
    if not scheduler:
        with process_pool(workers) as ex:
            yield ex
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise ScenarioError("--scheduler needs dask.distributed: pip install '.[cluster]'") from None
    if scheduler == "local":
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cl, \
                Client(cl) as client:
            yield client.get_executor()
    else:
        try:
            client = Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S}s")
        except OSError as e:   # dask's connection time-out is an OSError
            raise ScenarioError(f"--scheduler {scheduler}: no dask scheduler answered within "
                                f"{SCHEDULER_TIMEOUT_S:g} s ({' '.join(str(e).split())})") from None
        with client:
            yield client.get_executor()


def _failure_array(results) -> np.ndarray:
    """The trials' failure names ("" on success) for an .npz."""
    return np.array([r["failure"] or "" for r in results], dtype=str)


def _catch_monte_carlo(s: CatchMonteCarloScenario, out: Path, opts) -> None:
    with _executor(getattr(opts, "scheduler", None), s.workers) as ex:
        rates = run_success_rates(sets=s.sets, trials=s.trials, seed=s.seed, executor=ex, route=s.route,
                                  uncertainty=s.uncertainty, engine=s.engine, progress=True, replan=s.replan,
                                  throw=s.throw, camera=s.camera, latency=s.latency, batch_size=s.batch_size or None,
                                  journal=journal_path(out, "catch-monte-carlo"),
                                  resume=bool(getattr(opts, "resume", False)))
    if s.route == "online":
        (key, r), = rates.items()
        lo, hi = r["ci95"]
        md = (f"{key}: {r['successes']}/{r['trials']} caught ({100 * r['rate']:.0f} %, 95 % CI {100 * lo:.0f}-"
              f"{100 * hi:.0f} %); not caught: {failure_summary(r['failures'])}; {s.latency} latency; "
              f"throw spread {s.throw}, camera {s.camera}\n")
        np.savez(out / f"online_{key}.npz", success=np.array([x["success"] for x in r["results"]]),
                 failure=_failure_array(r["results"]), seed=np.array([x["seed"] for x in r["results"]]),
                 plans_ok=np.array([x["plans_ok"] for x in r["results"]]))
        (out / f"online_{key}.md").write_text(md)
        print(md)
        return
    md = table_iii_markdown(rates)
    catching_figures.fig19(out, rates, route=s.route)
    (out / f"table_III_{s.route}.md").write_text(md)
    np.savez(out / f"table_III_{s.route}.npz", allow_pickle=True,
             **{k: np.array([r["success"] for r in v["results"]]) for k, v in rates.items()},
             **{f"{k}_failure": _failure_array(v["results"]) for k, v in rates.items()})
    print(md)
    horizon = {k: v["horizon_reached"] for k, v in rates.items() if v["horizon_reached"]}
    if horizon:
        print(f"trials still bouncing at the end of the simulated time ({T_END} s), per set: {horizon}")
    print(f"wrote table_III_{s.route}.md / .npz into {out}")


def _catch_online_table(s: CatchOnlineTableScenario, out: Path, opts) -> None:
    with _executor(getattr(opts, "scheduler", None), s.workers) as ex:
        t0 = time.perf_counter()
        table = online_success_table(trials=s.trials, sigmas=s.sigmas, camera=s.camera, seed=s.seed, executor=ex,
                                     latency=s.latency, progress=True, journal=journal_path(out, "catch-online-table"),
                                     resume=bool(getattr(opts, "resume", False)))
        wall = time.perf_counter() - t0
    (out / "online_table.md").write_text(table["markdown"])
    arrays = {}
    for k, row in enumerate(table["rows"]):
        for route in ("offline", "online"):
            res = row[route]["results"]
            arrays[f"row{k}_{route}_success"] = np.array([x["success"] for x in res])
            arrays[f"row{k}_{route}_failure"] = _failure_array(res)
            arrays[f"row{k}_{route}_wall_time"] = np.array([x["wall_time"] for x in res])
        on = row["online"]["results"]
        for name in ("solve_times", "modelled_solve_times", "measured_solve_times", "solve_times_used"):
            arrays[f"row{k}_online_{name}"] = np.array([t for x in on for t in x[name]])
        arrays[f"row{k}_sigma"] = np.array(row["sigma"])
    np.savez(out / "online_table.npz", allow_pickle=True, **arrays)
    print(table["markdown"])
    rows = range(len(table["rows"]))
    solve = np.concatenate([arrays[f"row{k}_online_solve_times"] for k in rows])
    used = np.concatenate([arrays[f"row{k}_online_solve_times_used"] for k in rows])
    measured = np.concatenate([arrays[f"row{k}_online_measured_solve_times"] for k in rows])
    wall_on = np.concatenate([arrays[f"row{k}_online_wall_time"] for k in rows])
    wall_off = np.concatenate([arrays[f"row{k}_offline_wall_time"] for k in rows])

    def ms(x, q):
        return f"{1e3 * np.quantile(x, q):.0f}" if x.size else "n/a"

    if solve.size:
        print(f"re-plan solve times ({s.latency}, the latency used): median {ms(solve, 0.5)} ms, 90 % {ms(solve, 0.9)} ms, "
              f"max {ms(solve, 1.0)} ms ({solve.size} plans); of the plans used: median {ms(used, 0.5)} ms, "
              f"90 % {ms(used, 0.9)} ms ({used.size}); measured on this machine (metadata): median "
              f"{ms(measured, 0.5)} ms, 90 % {ms(measured, 0.9)} ms; simulated trial: online median "
              f"{np.median(wall_on):.1f} s, offline median {np.median(wall_off):.1f} s")
    print(f"{sum(r['online']['trials'] for r in table['rows'])} online and "
          f"{sum(r['offline']['trials'] for r in table['rows'][::len(s.sigmas)])} offline trials in {wall / 60:.1f} min "
          f"on {s.workers} workers; wrote online_table.md / .npz into {out}")


def _catch_arm(s: arm_figures.ArmCatchScenario, out: Path, opts) -> None:
    r = run_arm_catch(throw=s.throw, cameras=s.cameras, replan=s.replan, seed=s.seed)
    arm_figures.plot_arm_catch(r, out / "arm_catch.png")
    arm_figures.plot_arm_estimate(r, out / "arm_catch_estimate.png")
    e = arm_figures.estimate_errors(r)
    used = arm_figures.accepted_plans(r)
    np.savez(out / "arm_catch.npz", t=r.t, ball_position=r.ball_position, box_pose=r.box_pose, q=r.q,
             peak_torque=r.peak_torque, true_release=r.true_release, success=r.success, failure=r.failure or "",
             reason=r.reason or "", estimate_time=e.time, estimate_error=e.error, estimate_sigma=e.sigma,
             t_catch=e.t_catch, plan_time=np.array([p["time"] for p in r.plans]),
             plan_accepted=np.array([p["accepted"] for p in r.plans], dtype=bool),
             plan_solve_time=np.array([p["solve_time"] for p in r.plans]))
    wrote = "arm_catch.png, arm_catch_estimate.png, arm_catch.npz"
    if getattr(opts, "html", False):
        arm_figures.arm_catch_replay(r, out / "arm_catch_replay.html", settings=s.replay)
        wrote += ", arm_catch_replay.html"
    err = f"{1e3 * float(np.linalg.norm(e.error[-1])):.1f} mm" if e.time.size else "n/a"
    print(f"catch-arm: {'caught' if r.success else 'not caught: ' + str(r.failure)}"
          f"{'' if r.reason is None else ' (' + r.reason + ')'}; {len(r.plans)} plan attempts, {len(used)} used; "
          f"last estimate's error at the catch (t_c = {e.t_catch:.3f} s): {err}; {r.t[-1]:.2f} s simulated in "
          f"{r.wall_time:.1f} s")
    print(f"wrote {wrote} into {out}")


def _catch_arm_table(s: ArmCatchTableScenario, out: Path, opts) -> None:
    with _executor(getattr(opts, "scheduler", None), s.workers) as ex:
        t0 = time.perf_counter()
        table = arm_success_table(trials=s.trials, sigmas=s.sigmas, spreads=s.table_spreads(), cameras=s.cameras,
                                  seed=s.seed, executor=ex, progress=True, batch_size=s.batch_size, offline=s.offline,
                                  journal=journal_path(out, "catch-arm-table"),
                                  resume=bool(getattr(opts, "resume", False)))
        wall = time.perf_counter() - t0
    (out / "arm_table.md").write_text(table["markdown"])
    arm_figures.plot_arm_table(table["rows"], out / "arm_table.png")
    arrays: dict[str, Any] = {}
    for k, row in enumerate(table["rows"]):
        for route in ("offline", "online") if s.offline else ("online",):
            res = row[route]["results"]
            arrays[f"row{k}_{route}_success"] = np.array([x["success"] for x in res])
            arrays[f"row{k}_{route}_failure"] = _failure_array(res)
            arrays[f"row{k}_{route}_seed"] = np.array([x["seed"] for x in res])
            arrays[f"row{k}_{route}_wall_time"] = np.array([x["wall_time"] for x in res])
        arrays[f"row{k}_online_solve_times"] = np.array([t for x in row["online"]["results"] for t in x["solve_times"]])
        arrays[f"row{k}_sigma"] = np.array(row["sigma"])
        arrays[f"row{k}_spread"] = np.array(row["spread"])
    np.savez(out / "arm_table.npz", **arrays)
    print(table["markdown"])
    rows = range(len(table["rows"]))
    on = np.concatenate([arrays[f"row{k}_online_wall_time"] for k in rows])
    off = np.concatenate([arrays[f"row{k}_offline_wall_time"] for k in rows[::len(s.sigmas)]]) if s.offline \
        else np.zeros(0)
    solve = np.concatenate([arrays[f"row{k}_online_solve_times"] for k in rows])
    if solve.size:
        print(f"online plan attempts: {solve.size}, modelled solve time median {1e3 * np.median(solve):.0f} ms, "
              f"90 % {1e3 * np.quantile(solve, 0.9):.0f} ms")
    off_text = f"{np.median(off):.1f} s" if off.size else "n/a"
    print(f"per trial (wall clock, metadata): online median {np.median(on):.1f} s, offline median {off_text}; "
          f"{on.size} online and {off.size} offline trials in {wall / 60:.1f} min on {s.workers} workers; "
          f"wrote arm_table.md / .png / .npz into {out}")


def _dribble_arm(s, out: Path, opts) -> None:
    D = dribbling_arm
    case = getattr(opts, "case", "all")
    html = getattr(opts, "html", False)
    cases = {"planar", "arm", "tracking", "observer"} if case == "all" else {case}
    if "observer" in cases:
        results = {}
        for qname, q0 in (("q01", Q01), ("q02", Q02)):
            for comp in (False, True):
                results[(qname, comp)] = run_observer_study(q0=q0, k_O=s.k_O, compensate=comp)
        plot_observer_study(list(results.values()), out / "fig22_23_observer_study.png")
        for (qname, comp), res in results.items():
            res.save(out / f"fig22_23_observer_study_{qname}_{'compensated' if comp else 'plain'}.npz")
        for key, res in results.items():
            sm = res.summary()
            print(f"observer study {key[0]}, tau_ext compensation {key[1]}: peak accel. error axes 1-4 "
                  f"{np.round(sm['peak_acc_error'][:4], 2).tolist()} rad/s^2, settled peak force error "
                  f"{np.round(sm['settled_peak_force_error'], 2).tolist()} N")
    if "planar" in cases:
        r = D.simulate_dribbling_planar(**s.planar_kwargs(), progress=True)
        D.plot_dribbling(r, out / "fig32_planar.png", title="Fig. 32: planar case, hand as ideal source")
        r.save(out / "fig32_planar.npz")
        print(f"planar (Fig. 32): {_outcome(r)}; observer {_errors_text(D.observer_errors(r))}; "
              f"{r.meta['simulated']:.1f} s in {r.wall_time:.1f} s")
        if html:
            print(f"  wrote replay {dribbling_arm_replay(r, out / 'dribbling_planar_replay.html')}")
    if "arm" in cases:
        r = D.simulate_dribbling_arm(**s.arm_kwargs(), html=out / "dribbling_arm_replay.html" if html else None,
                                     progress=True)
        D.plot_dribbling(r, out / "fig33_34_arm.png", title="Figs. 33-34: flexible-joint LWR, impedance control",
                         forces=True)
        r.save(out / "fig33_34_arm.npz")
        F = np.abs(r.contact_wrench[:, 0])
        late = r.t > 2.0
        late_text = f"{F[late].max():.1f} N" if late.any() else "no samples after 2 s"
        print(f"arm (Figs. 33-34): {_outcome(r)}, run ended at {r.t[-1]:.2f} s; max contact force "
              f"{F.max():.1f} N (after 2 s: {late_text}; paper ~20 N along x of EE); observer "
              f"{_errors_text(D.observer_errors(r))}; {r.meta['simulated']:.1f} s in {r.wall_time:.1f} s")
    if "tracking" in cases:
        r = D.simulate_dribbling_planar(**s.tracking_kwargs(), progress=True)
        D.plot_dribbling(r, out / "fig35_tracking.png",
                         title=f"Fig. 35: set-point change {s.tracking_phi_deg:g} deg / {s.tracking_d:g} m "
                               "(hand as ideal source)")
        r.save(out / "fig35_tracking.npz")
        cyl = r.ball_cylindrical[r.t > r.t[-1] - 2.0]
        print(f"tracking (Fig. 35, ideal hand): {_outcome(r)}; last 2 s phi_B "
              f"{np.degrees(cyl[:, 0]).mean():.1f} deg (set {s.tracking_phi_deg:g}), d_B {cyl[:, 1].mean():.3f} m "
              f"(set {s.tracking_d:g})")
    print(f"wrote {sorted(p.name for p in out.iterdir())} into {out}")


def _dribble_elastic_arm(s, out: Path, opts) -> None:
    from diagrams.dribbling import elastic_arm as E
    from diagrams.dribbling import elastic_arm_study as S

    r = E.simulate_elastic_arm_dribbling(duration=s.duration, sigma_deg=s.sigma_deg, hand=s.hand, seed=s.seed,
                                         params=s.params)
    S.plot_elastic_arm(r, out / "elastic_arm_dribbling.png")
    r.save(out / "elastic_arm_dribbling.npz")
    if getattr(opts, "html", False):
        path = dribbling_arm_replay(r, out / "elastic_arm_replay.html", arm_q=r.q, arm_model=E.MODEL,
                                    finger=s.params.finger, draw_fingers=s.hand == "fingers")
        print(f"  wrote replay {path}")
    err = np.linalg.norm(r.ball_position_estimate - r.ball_position, axis=1)[r.t >= 3.0]
    rms = f"{1000 * np.sqrt(np.mean(err ** 2)):.1f} mm" if err.size else "n/a (run shorter than 3 s)"
    outcome = S.outcome_text(r.failure, r.reason, r.lost_time)
    print(f"elastic arm, {s.hand}, sigma {s.sigma_deg:g} deg: {outcome}; {r.meta['simulated']:.1f} s in "
          f"{r.wall_time:.1f} s ({r.meta['simulated'] / r.wall_time:.2f}x real time); estimate RMS after 3 s {rms}; "
          f"K_eff {r.meta['K_eff_nominal']:.0f} N/m (hand {r.meta['K_hand_nominal']:.0f} N/m)")
    if r.failure:
        print(f"  {r.failure}: {r.reason}")
    if r.meta["plan_exceeded"]:
        print(f"  the plan exceeds the torque limits: {r.meta['plan_report']}")
    if s.compare:
        print(f"prediction table: {len(s.compare_sigmas)} stiffness settings, each an arm run of "
              f"{s.compare_duration:g} s with and one without the ball, and the 1-DoF prediction "
              f"(--no-compare skips it)", flush=True)
        rows = S.prediction_table(s.compare_sigmas, hand=s.hand, duration=s.compare_duration, params=s.params,
                                  journal=journal_path(out, "dribble-elastic-arm"), resume=getattr(opts, "resume", False),
                                  progress=True)
        table = S.format_table(rows)
        (out / "elastic_arm_prediction.md").write_text(table + "\n")
        S.plot_prediction(rows, out / "elastic_arm_prediction.png")
        S.save_prediction(rows, out / "elastic_arm_prediction.npz")
        print(table)
    print(f"wrote {sorted(p.name for p in out.iterdir())} into {out}")


def _fault_campaign(s, out: Path, opts) -> None:
    journal, resume = journal_path(out, "fault-campaign"), bool(getattr(opts, "resume", False))
    rows: list = []
    with _executor(getattr(opts, "scheduler", None), s.workers) as ex:
        for loop in s.loops:
            pairs = s.faults_of(loop)
            if not pairs:
                print(f"{loop}: none of the faults {list(s.faults)} is a fault of this loop; skipped")
                continue
            t0 = time.perf_counter()
            part = dribbling_faults.run_fault_campaign(loop, pairs, seeds=s.seeds, duration=s.duration, executor=ex,
                                                       journal=journal_part(journal, loop), resume=resume)
            kept = sum(r["kept"] for r in part)
            print(f"{loop}: {kept}/{len(part)} runs kept the ball ({time.perf_counter() - t0:.0f} s)")
            rows += part
    if not rows:
        raise ScenarioError("fault-campaign: no loop of the scenario has any of its faults")
    md = ("## Survival (share of the runs that kept the ball)\n\n" + dribbling_faults.survival_table(rows)
          + "\n## Runs\n\n" + dribbling_faults.markdown_table(rows))
    (out / "fault_campaign.md").write_text(md)
    dribbling_faults.plot_survival(rows, out / "fault_campaign_survival.png")
    np.savez(out / "fault_campaign.npz", allow_pickle=True,
             **{k: np.array([r[k] if r[k] is not None else "" for r in rows]) for k in dribbling_faults.ROW_KEYS})
    print(md)
    print(f"wrote fault_campaign.md / _survival.png / .npz into {out}")


def journal_path(out: Path, command: str) -> Path:
    """Where a resumable command keeps the journal of its finished batches (``--resume`` reads it)."""
    return out / f"{command}.journal.jsonl"


def _outcome(r) -> str:
    """A dribbling run's outcome: "ball kept" or its failure and reason."""
    return "ball kept" if r.failure is None else f"{r.failure} ({r.reason})"


def _errors_text(errors: dict) -> str:
    """Observer errors [m] as mm, 'n/a' where the run is too short to have samples."""
    return ", ".join(f"{k} {1e3 * v:.1f} mm" if np.isfinite(v) else f"{k} n/a (no samples after 1 s)"
                     for k, v in errors.items())


def _demo(s: DemoScenario, out: Path, opts) -> None:
    """Every part into its folder; the 1-DoF replay only with ``--html`` (a Meshcat replay needs
    Meshcat's local web server, which a batch run should not start unasked)."""
    html = bool(getattr(opts, "html", False))
    parts: tuple[tuple[Callable[..., object], object, str, dict[str, object]], ...] = (
             (_dribble_1dof, s.dribble_1dof, "dribbling_1dof", dict(html=html)),
             (_dribble_cycle, s.dribble_cycle, "dribbling_cycle", {}),
             (_esp_gains, s.esp_gains, "esp", {}),
             (_esp_impact, s.esp_impact, "esp", {}),
             (_catch_theory, s.catch_theory, "catching", {}),
             (_throw_and_catch, s.throw_and_catch, "catching", {}),
             (_dribble_arm, s.dribble_arm, "dribbling_arm", dict(case="planar")),
             (_dribble_arm, s.dribble_arm, "dribbling_arm", dict(case="observer")))
    for fn, scenario, folder, extra in parts:
        sub = out / folder
        sub.mkdir(parents=True, exist_ok=True)
        _run_stamped(fn, scenario, sub, argparse.Namespace(**extra))


# ---- the command table ------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class _Option:
    """A shortcut option: ``flags`` set the scenario field ``path`` (``type`` bool: a flag without
    a value that sets the field to ``const``)."""

    flags: tuple
    path: str
    help: str
    type: type = float
    const: object = None


@dataclasses.dataclass(frozen=True)
class _Command:
    name: str
    help: str
    scenario: type
    run: object
    options: tuple = ()
    #: the command keeps a journal of its finished batches in --out and takes --resume
    resumable: bool = False


COMMANDS = (
    _Command("dribble-1dof", "1-DoF dribbling with the force-only observer (Fig. 20)", Dribble1DofScenario,
             _dribble_1dof, (_Option(("--duration",), "duration", "simulated time [s], > 0"),
                             _Option(("--noise",), "force_noise_std", "force-sensor noise std [N], >= 0"),
                             _Option(("--seed",), "seed", "noise seed, integer >= 0", int))),
    _Command("dribble-cycle", "cycle analysis: Figs. 11, 13-17, 19 and Table I",
             dribbling_figures.DribbleCycleScenario, _dribble_cycle,
             (_Option(("--grid",), "grid", "points per axis of the (A, T) maps, >= 10", int),
              _Option(("--poincare-grid",), "poincare_grid",
                      "points per axis of a Poincare-route map compared with the analytic routes "
                      "(0: skip; about 50-80 ms per point), >= 0", int)), resumable=True),
    _Command("esp-gains", "ESP vs feedback-linearisation gain analysis (Figs. 5-6)", EspGainsScenario, _esp_gains),
    _Command("esp-impact", "impact experiment, ESP / ESP+ / Tomei PD (Figs. 12-13)", EspImpactScenario, _esp_impact,
             (_Option(("--duration",), "duration", "simulated time of each run [s], > 0"),)),
    _Command("esp-tracking", "tracking, push while moving, quasi-rigid limit (Figs. 14-15)", EspTrackingScenario,
             _esp_tracking, (_Option(("--stiffness",), "stiffness", "stiffness setting: soft, medium or stiff", str),)),
    _Command("catch-theory", "catching theory: Examples 1-2 and Figs. 7, 8, 9, 11, 15", CatchTheoryScenario,
             _catch_theory),
    _Command("catch-plan", "P3 motion planning, Example 3 (Figs. 13-14)", CatchPlanScenario, _catch_plan),
    _Command("throw-and-catch", "two robots, ball contact: throw, flight and catch (Fig. 17)", ThrowAndCatchScenario,
             _throw_and_catch),
    _Command("catch-monte-carlo", "Table III success rates (relative 1-D or full-diagram route)",
             CatchMonteCarloScenario, _catch_monte_carlo,
             (_Option(("--trials",), "trials", "trials per set, integer >= 1 (full route: about 2 s each)", int),
              _Option(("--route",), "route", "relative, full or online", str),
              _Option(("--seed",), "seed", "seed, integer >= 0", int),
              _Option(("--workers",), "workers", "worker processes, integer >= 1", int)), resumable=True),
    _Command("catch-online-table", "offline vs online catching (camera + re-planning): success rates with 95 % "
             "intervals over camera noise and throw spread", CatchOnlineTableScenario, _catch_online_table,
             (_Option(("--trials",), "trials", "trials per cell, integer >= 1 (about 5 s each)", int),
              _Option(("--workers",), "workers", "worker processes, integer >= 1", int)), resumable=True),
    _Command("catch-arm", "one throw caught by the 7-DoF arm in 3-D: stereo cameras, flight estimate, in-flight "
             "re-planning; plots, data and (--html) a 3-D replay", arm_figures.ArmCatchScenario, _catch_arm,
             (_Option(("--seed",), "seed", "seed of the throw and the camera noise, integer >= 0", int),
              _Option(("--no-replan",), "replan", "follow the nominal plan made before the throw (no plans in flight)", bool,
                      False))),
    _Command("catch-arm-table", "7-DoF arm catching, offline (one plan for the nominal throw) vs online (stereo "
             "cameras + re-planning): success rates with 95 % intervals over throw spread and camera noise",
             ArmCatchTableScenario, _catch_arm_table,
             (_Option(("--trials",), "trials", "trials per cell, integer >= 1 (2-10 s each)", int),
              _Option(("--workers",), "workers", "worker processes, integer >= 1", int)), resumable=True),
    _Command("dribble-elastic-arm", "dribbling with the elastic HASy-like arm under ESP+, sensed through its "
             "joint torques, and the 1-DoF prediction table", DribbleElasticArmScenario, _dribble_elastic_arm,
             (_Option(("--duration",), "duration", "simulated time [s], > 0"),
              _Option(("--no-compare",), "compare", "skip the 1-DoF prediction table (one arm run with and one "
                      "without the ball per stiffness setting: minutes)", bool, False),
              _Option(("--sigma",), "sigma_deg", "stiffness setting sigma [deg], in [0, 10]"),
              _Option(("--hand",), "hand", "fingers or plate", str),
              _Option(("--seed",), "seed", "noise seed, integer >= 0", int)), resumable=True),
    _Command("dribble-arm", "6-DoF dribbling: planar (Fig. 32), LWR arm (Figs. 33-34), tracking (Fig. 35), "
             "observer study (Figs. 22-23)", dribbling_arm.DribbleArmScenario, _dribble_arm,
             (_Option(("--duration",), "duration", "simulated time of each run [s], > 0"),
              _Option(("--seed",), "seed", "sensor-noise seed, integer >= 0", int))),
    _Command("fault-campaign", "fault campaign of the dribbling loops (1-DoF, planar, LWR, elastic arm): sensor "
             "noise, dropouts, latency, bias, torque limit, model errors, pushes, a missed bounce; survival table and "
             "heat map", dribbling_faults.FaultCampaignScenario, _fault_campaign,
             (_Option(("--duration",), "duration", "simulated time of each run [s], > 0", float),
              _Option(("--levels",), "levels", "first or all", str),
              _Option(("--workers",), "workers", "worker processes, integer >= 1", int)), resumable=True),
    _Command("demo", "the main demo: dribbling (1-DoF, cycle analysis, 6-DoF planar, observer study), ESP "
             "(gains, impact), catching theory, throw-and-catch", DemoScenario, _demo),
)


#: The commands that write Meshcat HTML replays with ``--html`` (never without it).
HTML_COMMANDS = ("dribble-1dof", "dribble-arm", "dribble-elastic-arm", "catch-arm", "demo")


def _check_html() -> None:
    """``--html``: ``ScenarioError`` before anything runs if Drake may not start Meshcat's server
    here (``DRAKE_ALLOW_NETWORK`` set without ``meshcat``)."""
    allowed = os.environ.get("DRAKE_ALLOW_NETWORK")
    if allowed is not None and "meshcat" not in allowed.split(":"):
        raise ScenarioError(f"--html writes the replay through Meshcat's local web server, which "
                            f"DRAKE_ALLOW_NETWORK={allowed!r} does not allow (add 'meshcat', or leave out --html)")


def _scenario_value(field_type, text: str, flag: str):
    """A shortcut option's value, checked before any scenario is built."""
    if field_type is str:
        return text
    try:
        value = field_type(text)
    except ValueError:
        raise ScenarioError(f"{flag} = {text!r} is not a{'n integer' if field_type is int else ' number'}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise ScenarioError(f"{flag} = {text!r} must be finite")
    return value


def _load(cmd: _Command, args) -> object:
    sets = []
    for opt in cmd.options:
        raw = getattr(args, opt.path)
        if raw is not None and opt.type is bool:
            sets.append((opt.flags[0], f"{opt.path}={'true' if raw else 'false'}"))
        elif raw is not None:
            value = _scenario_value(opt.type, raw, opt.flags[0])
            sets.append((f"{opt.flags[0]} {raw}", f"{opt.path}={value!r}" if opt.type is str else f"{opt.path}={value}"))
    return load_scenario(cmd.scenario, args.scenario, sets + list(args.set or []))


def _stamp_npz(folder: Path, since: float, text: str) -> None:
    """Add the entry ``scenario`` (the YAML text) to every ``.npz`` written into ``folder`` after
    ``since`` (one place for all writers: results' ``save`` methods and figure functions)."""
    for path in folder.glob("*.npz"):
        if path.stat().st_mtime < since:
            continue
        with np.load(path, allow_pickle=True) as d:
            data = {k: d[k] for k in d.files}
        data["scenario"] = np.array(text)
        np.savez(path, **data)


def _run_stamped(fn, scenario, out: Path, opts) -> None:
    since = time.time() - 1.0
    fn(scenario, out, opts)
    _stamp_npz(out, since, dump_scenario(scenario))


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Shows a default only where there is one (scenario options state theirs in the text)."""

    def _get_help_string(self, action):
        if action.default is None or action.default is False or action.required:
            return action.help
        return super()._get_help_string(action)


def _parser() -> argparse.ArgumentParser:
    fmt = _HelpFormatter
    parser = argparse.ArgumentParser(prog="python -m diagrams", formatter_class=fmt,
                                     description="Compliant dynamic manipulation: scenarios and paper figures. "
                                                 "Each command runs a scenario of the papers' defaults; "
                                                 "'python -m diagrams scenario COMMAND' prints it as YAML.")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for cmd in COMMANDS:
        defaults = cmd.scenario()
        p = sub.add_parser(cmd.name, help=cmd.help.replace("%", "%%"), description=cmd.help, formatter_class=fmt)
        p.add_argument("--out", required=True, help="output folder (created if needed)")
        p.add_argument("--scenario", metavar="FILE", default=None,
                       help="YAML scenario file (see diagrams/scenarios/); fields it sets replace the defaults")
        p.add_argument("--set", action="append", metavar="PATH=VALUE", default=None,
                       help=f"override one scenario field, e.g. '{_example_path(cmd.scenario)}'; repeatable; "
                            f"applied after --scenario and the options below")
        for opt in cmd.options:
            default = _get_path(defaults, opt.path)
            if opt.type is bool:
                p.add_argument(*opt.flags, dest=opt.path, action="store_const", const=opt.const, default=None,
                               help=f"{opt.help} (sets scenario field {opt.path} to {str(opt.const).lower()}; "
                                    f"default {str(default).lower()})")
                continue
            p.add_argument(*opt.flags, dest=opt.path, default=None, metavar=opt.path.split(".")[-1].upper(),
                           help=f"{opt.help} (default {default!r}: scenario field {opt.path})")
        if cmd.name in HTML_COMMANDS:
            p.add_argument("--html", action="store_true", default=False,
                           help="also write self-contained HTML replays (Meshcat: starts its local web server "
                                "on a free port from 7000 while writing them)")
        if cmd.name in ("catch-monte-carlo", "catch-online-table", "catch-arm-table", "fault-campaign"):
            p.add_argument("--scheduler", default=None, metavar="ADDRESS|local",
                           help="run on dask.distributed: a scheduler address, or 'local' for a LocalCluster of "
                                "--workers processes (default: a local process pool)")
        if cmd.resumable:
            p.add_argument("--resume", action="store_true", default=False,
                           help=f"continue an interrupted run from the journal of finished batches it left in --out "
                                f"({journal_path(Path('OUT'), cmd.name).name}); without it a run starts anew")
        if cmd.name == "dribble-arm":
            p.add_argument("--case", default="all", choices=["all", "planar", "arm", "tracking", "observer"],
                           help="which runs")
        p.set_defaults(_command=cmd)
    p = sub.add_parser("play", help="live playground in Meshcat: sliders and buttons act while the diagram runs at "
                                    "real time", description=_PLAY_HELP, formatter_class=fmt)
    p.add_argument("name", choices=list(PLAYGROUNDS), metavar="NAME", help=f"which diagram: {', '.join(PLAYGROUNDS)}")
    p.add_argument("--duration", type=float, default=None, metavar="S",
                   help="end after S seconds of the playground's clock (default: run until its Stop button)")
    p.add_argument("--record", default=None, metavar="FILE.html", help="save a self-contained HTML replay of the run")
    p.add_argument("--realtime-rate", type=float, default=1.0, metavar="RATE",
                   help="target real-time rate (1: real time, 0: as fast as it goes)")
    p.add_argument("--port", type=int, default=None, help="Meshcat's port (default: the first free one from 7000)")
    p.set_defaults(_command="play")
    p = sub.add_parser("scenario", help="print the default scenario of a command as YAML", formatter_class=fmt)
    p.add_argument("name", choices=[c.name for c in COMMANDS], help="command")
    p.add_argument("--scenario", metavar="FILE", default=None, help="start from this YAML file")
    p.add_argument("--set", action="append", metavar="PATH=VALUE", default=None, help="override a field")
    p.set_defaults(_command=None)
    return parser


def scenario_text(cmd: _Command, scenario: object | None = None) -> str:
    """The YAML text of ``scenario`` (default: the command's defaults) as ``python -m diagrams
    scenario NAME`` prints it and the shipped files hold it: a header naming the command, then
    every field with its meaning and unit in a comment above it."""
    scenario = cmd.scenario() if scenario is None else scenario
    header = (f"Scenario of `python -m diagrams {cmd.name}` ({type(scenario).__name__}): every field, with its "
              f"meaning and unit above it.\n"
              f"Run: python -m diagrams {cmd.name} --out DIR --scenario FILE [--set PATH=VALUE ...]\n"
              f"Written by: python -m diagrams scenario {cmd.name} [--scenario FILE] [--set PATH=VALUE ...]")
    return dump_scenario(scenario, header=header)


def _get_path(obj, path: str):
    for key in path.split("."):
        obj = getattr(obj, key)
    return obj


def _example_path(scenario_type) -> str:
    """An example ``--set``: the first field of a nested group, down to a value (``ball.m_B=0.6``)."""
    obj = scenario_type()
    path: list[str] = []
    while True:
        nested = [f for f in dataclasses.fields(obj) if dataclasses.is_dataclass(getattr(obj, f.name))]
        if not nested:
            f = dataclasses.fields(obj)[0]
            return ".".join(path + [f.name]) + f"={getattr(obj, f.name)!r}"
        path.append(nested[0].name)
        obj = getattr(obj, nested[0].name)


def _one_line(message) -> str:
    return " ".join(str(message).splitlines())


_PLAY_HELP = ("Live playground: runs the diagram NAME at real time in Meshcat (open the address it prints in a "
              "browser) with sliders and buttons that act while it runs: dribble-1dof (K_H, A, T, floor COR; the "
              "stability multiplier |lambda| of the setting shown live), dribble-elastic-arm (stiffness setting "
              "sigma, set-point), catch (throw speed and angle, camera noise; a Throw button). Its Stop button or "
              "--duration ends it; it runs the same with no browser connected.")


def _play(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    from pydrake.geometry import Meshcat

    from diagrams.playground import play

    def fail(message):
        parser.exit(2, f"{parser.prog} play: error: {_one_line(message)}\n")

    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        fail(f"--duration {args.duration!r} must be a finite number of seconds > 0")
    if not (math.isfinite(args.realtime_rate) and args.realtime_rate >= 0):
        fail(f"--realtime-rate {args.realtime_rate!r} must be a finite number >= 0")
    if args.record is not None and Path(args.record).suffix.lower() != ".html":
        fail(f"--record {args.record!r} must be a file name ending in .html")
    if args.port is not None and not 1 <= args.port <= 65535:
        fail(f"--port {args.port} is outside 1-65535")
    try:
        meshcat = Meshcat(args.port) if args.port is not None else Meshcat()
    except RuntimeError as e:
        fail(f"Meshcat could not start: {e}")
    handler = logging.StreamHandler(sys.stdout)
    handler.setFormatter(logging.Formatter("  %(message)s"))
    log = logging.getLogger("diagrams.playground")
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    log.propagate = False
    print(f"play {args.name}: open {meshcat.web_url()} in a browser; its Stop button "
          f"{'or --duration ' if args.duration else ''}ends the run", flush=True)
    try:
        r = play(args.name, duration=args.duration, record=args.record, realtime_rate=args.realtime_rate,
                 meshcat=meshcat)
    except ValueError as e:
        fail(e)
    extra = "".join(f"; {k} {_format_value(v)}" for k, v in r.summary.items())
    print(f"play {r.name}: ended by {r.ended_by}{f' ({r.reason})' if r.reason else ''} at {r.simulated:.2f} s "
          f"after {r.wall_time:.1f} s ({r.realtime_factor:.2f}x real time){extra}")
    if r.record is not None:
        print(f"  wrote replay {r.record}")
    return 0


def _format_value(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return "(" + ", ".join(f"{k} {_format_value(x)}" for k, x in v.items()) + ")"
    return str(v)


def main(argv: Sequence[str] | None = None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = _parser()
    args = parser.parse_args(argv)
    if args._command is None:  # python -m diagrams scenario NAME
        cmd = next(c for c in COMMANDS if c.name == args.name)
        args_like = argparse.Namespace(scenario=args.scenario, set=args.set, **{o.path: None for o in cmd.options})
        try:
            print(scenario_text(cmd, _load(cmd, args_like)), end="")
        except ValueError as e:
            parser.exit(2, f"{parser.prog} scenario: error: {_one_line(e)}\n")
        return 0
    if args._command == "play":
        return _play(parser, args)
    cmd = args._command

    def fail(message):
        parser.exit(2, f"{parser.prog} {cmd.name}: error: {_one_line(message)}\n")

    if not args.out.strip():
        fail("--out '' is empty: give the output folder (it is created if needed)")
    try:
        scenario = _load(cmd, args)
        if getattr(args, "scheduler", None) is not None:
            args.scheduler = _check_scheduler(args.scheduler)
        if getattr(args, "html", False):
            _check_html()
    except ValueError as e:
        fail(e)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        fail(f"--out {args.out}: cannot create or write there ({e.strerror or e})")
    try:
        _run_stamped(cmd.run, scenario, out, args)
    except ScenarioError as e:   # found only when the run starts (a scheduler that stops answering)
        fail(e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
