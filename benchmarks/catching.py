"""Speed figures of the catching issue (printed, not asserted), measured in one run:

1. Cold P3 solve (42) of Example 3 from the default initial guess (target <= 1 s).
2. Warm re-solve after a 2 % change of the release speed nu_r, started from the cold solution
   (target <= 100 ms: re-planning within the 0.53 s flight).
3. Relative-model Monte-Carlo trials per second on one core (set e, serial; target >= 1000),
   for both engines of the relative route on the same draws: the closed-form event-driven
   one (the default) and the RelativeBouncingBall Drake diagram.
4. Real-time factor of the throw-and-catch diagram (two plants, ball contact at 1e-4 s steps,
   1 kHz PD; simulation only, plan made beforehand; target >= 1x), and the planning time
   (calibration throw + P1-P4).
5. Online catching (``diagrams.catching.online``): one trial with camera, estimator and in-flight
   re-planning against one on the offline plan (same human-like throw; target <= 2x), and the
   solve times of the re-plans used (target <= 50 ms); the real-time factor of that trial's
   diagram, of its bare plant (the same plant and C++ PD loops on the offline trajectories, no
   Python systems: the throw-and-catch diagram on the nominal plan) and of its skeleton
   (``benchmarks/skeletons.py``: camera, estimator and planner replaced by systems with the same
   ports, state, rates and feedthrough whose callbacks do nothing; the plant, scene graph, PD
   primitives, thrower source and loggers as they are), at the trial's step count.

Each timing is the median of ``--repeat`` runs. Prints the figures and writes them to
``--out``/catching.json (``benchmarks/record.py``).
Run: ``python benchmarks/catching.py [--quick] [--repeat N] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import time

import numpy as np
from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")


def _median_time(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    add_out_argument(parser)
    args = parser.parse_args()
    if args.repeat < 1:
        raise ValueError(f"--repeat = {args.repeat} must be >= 1")
    rec = Recorder("catching", vars(args))
    from diagrams.catching.monte_carlo import Uncertainty, _trial
    from systems.catching.planner import plan_following_motion
    from systems.catching.robot import TABLE_I

    repeat = 1 if args.quick else args.repeat
    t_cold, cold = _median_time(plan_following_motion, repeat)
    guess = np.concatenate([cold.p, [cold.t_f, cold.gamma]])
    t_warm, warm = _median_time(lambda: plan_following_motion(nu_r=1.02 * TABLE_I["nu_r"], initial_guess=guess), repeat)

    unc = Uncertainty()
    rate = {}
    for engine, n in (("events", 300 if args.quick else 3000), ("drake", 20 if args.quick else 100)):
        seeds = np.random.SeedSequence(0).generate_state(n)
        _trial(("e", int(seeds[0]), unc, engine))  # warm-up (imports, first diagram)
        t0 = time.perf_counter()
        for s in seeds:
            _trial(("e", int(s), unc, engine))
        rate[engine] = n / (time.perf_counter() - t0)

    from diagrams.catching.throw_and_catch import plan_throw_and_catch, run_throw_and_catch

    t0 = time.perf_counter()
    tc_plan = plan_throw_and_catch()
    t_plan = time.perf_counter() - t0
    tc = run_throw_and_catch(plan=tc_plan)

    from skeletons import captured_run

    import diagrams.catching.online as O

    nominal = O.nominal_plan()   # cached per process, as in the Monte Carlo workers
    online = {}
    for replan in (False, True):
        t0 = time.perf_counter()
        cap = captured_run(O, O.run_online_catch, throw=O.ThrowSpread(), replan=replan, seed=1, intercept="_build")
        online[replan] = (time.perf_counter() - t0, cap["result"])
    used = [p["measured_solve_time"] for p in online[True][1].plans if p["success"]]
    modelled = [p["modelled_solve_time"] for p in online[True][1].plans if p["success"]]
    span = nominal.t_end - nominal.t_start
    rtf_online, steps_online = span / online[True][1].wall_time, cap["sim"].get_num_steps_taken()
    rtf_online_bare = run_throw_and_catch(plan=nominal).real_time_factor
    rtf_online_sk, steps_sk = online_skeleton_rtf(cap, span, steps_online)

    print(f"machine: {platform.machine()}, Python {platform.python_version()}, one process")
    print("| benchmark | figure | target |")
    print("|---|---|---|")
    print(f"| cold P3 solve (Example 3, {cold.solver}, {cold.status.split('.')[-1]}) | {t_cold:.2f} s | <= 1 s |")
    print(f"| warm re-solve, nu_r +2 % ({warm.status.split('.')[-1]}) | {1e3 * t_warm:.0f} ms | <= 100 ms |")
    print(f"| relative-model Monte Carlo, event-driven closed form (set e, one core) | {rate['events']:.0f} trials/s "
          f"({rate['events'] / rate['drake']:.0f}x the diagram) | >= 1000 trials/s |")
    print(f"| relative-model Monte Carlo, RelativeBouncingBall diagram (set e, one core) | {rate['drake']:.1f} trials/s "
          "| (reference engine) |")
    print(f"| throw-and-catch diagram, {tc_plan.t_end - tc_plan.t_start:.2f} s simulated (success {tc.success}) | "
          f"{tc.real_time_factor:.2f}x real time | >= 1x |")
    print(f"| throw-and-catch planning (calibration throw, P1, P2, P3, P4) | {t_plan:.1f} s | - |")
    sim_on, sim_off = online[True][1].wall_time, online[False][1].wall_time
    print(f"| online catching trial (camera + estimator + re-planning, human-like throw seed 1, caught "
          f"{online[True][1].success}) / offline trial, simulation only | {sim_on:.1f} s / {sim_off:.1f} s "
          f"({sim_on / sim_off:.2f}x) | <= 2x |")
    print(f"| the same runs whole (the offline miss includes the P3 solve for the true release that names "
          f"its failure, {online[False][1].failure}) | {online[True][0]:.1f} s / {online[False][0]:.1f} s | - |")
    print(f"| warm re-plans used in that trial (P3 + closed-form P2/P4), measured (modelled) | "
          f"{', '.join(f'{1e3 * t:.0f} ({1e3 * m:.0f})' for t, m in zip(used, modelled))} ms | <= 50 ms |")
    print(f"| online catching diagram in that trial ({span:.2f} s simulated, {steps_online} steps) | "
          f"{rtf_online:.2f}x real time | - |")
    print(f"| its bare plant (same plant and C++ PD loops on the offline trajectories, no Python systems) | "
          f"{rtf_online_bare:.2f}x real time | - |")
    print(f"| its skeleton (camera, estimator, planner: same ports, state, rates, callbacks that do nothing), at "
          f"the trial's {steps_online} steps | {rtf_online_sk:.2f}x real time ({steps_sk} steps of its own) | "
          "ceiling of the design |")

    rec.add("p3_cold_solve", t_cold, "s", f"cold P3 solve (Example 3, {cold.solver})", target="<= 1 s",
            status=cold.status.split('.')[-1], repeats=repeat)
    rec.add("p3_warm_resolve", 1e3 * t_warm, "ms", "warm re-solve after nu_r +2 %", target="<= 100 ms",
            status=warm.status.split('.')[-1], repeats=repeat)
    rec.add("mc_relative_events", rate["events"], "trials/s", "relative-model Monte Carlo, event-driven closed form "
            "(set e, one core)", target=">= 1000 trials/s", speedup_over_diagram=rate["events"] / rate["drake"])
    rec.add("mc_relative_diagram", rate["drake"], "trials/s", "relative-model Monte Carlo, RelativeBouncingBall "
            "diagram (set e, one core)")
    rec.add("throw_and_catch_rtf", tc.real_time_factor, RTF, "throw-and-catch diagram (two plants, ball contact at "
            "0.1 ms steps, 1 kHz PD, logging at 1 kHz)", target=">= 1x", simulated_s=tc_plan.t_end - tc_plan.t_start,
            success=bool(tc.success))
    rec.add("throw_and_catch_planning", t_plan, "s", "throw-and-catch planning (calibration throw, P1-P4)")
    rec.add("online_trial", sim_on, "s", "online catching trial (camera + estimator + re-planning), human-like throw "
            "seed 1, simulation only", target="<= 2x the offline trial", offline_s=sim_off, ratio=sim_on / sim_off,
            caught=bool(online[True][1].success), whole_online_s=online[True][0], whole_offline_s=online[False][0])
    if used:
        rec.add("online_replan_solve", 1e3 * max(used), "ms", "slowest warm re-plan used in that trial (P3 + "
                "closed-form P2/P4)", target="<= 50 ms", measured_ms=[round(1e3 * t, 1) for t in used],
                modelled_ms=[round(1e3 * m, 1) for m in modelled])
    rec.add("online_trial_rtf", rtf_online, RTF, "online catching diagram in that trial (camera, estimator, "
            "planner; 0.1 ms discrete plant)", skeleton=rtf_online_sk, bare_plant=rtf_online_bare,
            simulated_s=span, steps=steps_online, skeleton_own_steps=steps_sk)
    rec.write(args.out)


def online_skeleton(cap: dict):
    """The online trial's skeleton (``benchmarks/skeletons.py``: camera, estimator and planner as
    callbacks that do nothing, with the camera's capture and delivery and the planner's plan
    updates as periodic unrestricted updates; the plant, scene graph and primitives rebuilt).
    ``cap``: ``captured_run`` of ``run_online_catch`` through ``_build``. Returns ``(skeleton
    diagram, set_start_state(context))``."""
    from skeletons import cloned_primitives, skeleton_of

    from diagrams.catching.throw_and_catch import add_catch_plant, set_start_state

    (u_T, _, _, contact, wall_height, _, rest), _ = cap["args"]
    handles = {}

    def cpp(b):   # the plant and scene graph as _build makes them, and copies of its primitives
        plant, scene_graph, h = add_catch_plant(b, u_T, contact, wall_height)
        handles["h"] = h
        return {plant.get_name(): plant, scene_graph.get_name(): scene_graph, **cloned_primitives(cap["diagram"], b)}

    d = cap["diagram"]
    cam, planner = d.GetSubsystemByName("camera"), d.GetSubsystemByName("online_planner")
    h = cam.params.period
    unrestricted = {"camera": [(h, 0.0), (h, cam.params.latency)], "online_planner": [(planner.plan_period, 0.0)]}
    sk, _ = skeleton_of(d, cap["sim"].get_context(), cpp, unrestricted=unrestricted)
    return sk, lambda context: set_start_state(handles["h"], context, rest, contact)


def online_skeleton_rtf(cap: dict, span: float, project_steps: int):
    """The real-time factor of the online trial's skeleton at the trial's step count, and its own
    steps. ``cap``: ``captured_run`` of ``run_online_catch`` through ``_build``."""
    from pydrake.systems.analysis import Simulator
    from skeletons import ceiling_rtf, run

    d, start = online_skeleton(cap)
    _, steps, per_step = run(d, Simulator, span, prepare=lambda sim: start(sim.get_mutable_context()))
    return ceiling_rtf(span, project_steps, per_step), steps


if __name__ == "__main__":
    main()
