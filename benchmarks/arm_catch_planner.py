"""Solve times of the 7-DoF arm catch planner (``systems.catching.arm_planner``): cold plans and
warm in-flight re-plans.

The nominal throw of ``diagrams.catching.arm3d`` with the scene's planner settings
(``arm_planner_params``). A cold plan: the catch point choice, the structured search over the
analytic P3 region and, if it finds no feasible point, the bounded repair by SNOPT, from the arm at
rest at ``READY_POSTURE`` ``--lead`` seconds after the release, for an estimate with the
covariance of ``NOMINAL_PLAN_SIGMAS``. Warm re-plans: ``--replans`` estimates of the same throw
perturbed within ``--sigma`` (position [m]; velocity 5 sigma per second), each re-planned from
the cold plan's state 0.1 s later, warm-started from it. Each solve is repeated
``--repeats`` times; the least thread CPU time and the least wall-clock time of the repeats are
kept (the machine may be shared). Prints the medians beside the targets (warm <= 50 ms, cold <= 1 s)
and the calibration of the modelled latency (thread CPU time per gradient / value evaluation,
least squares over the solves). Usage:

    PYTHONPATH=. python benchmarks/arm_catch_planner.py [--replans 8] [--repeats 3] [--out DIR]

Writes ``--out``/arm_catch_planner.json (``benchmarks/record.py``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from record import Recorder, add_out_argument

from diagrams.catching.arm3d import (
    NOMINAL_PLAN_SIGMAS,
    NOMINAL_PLAN_START,
    NOMINAL_RELEASE_POSITION,
    READY_POSTURE,
    arm_planner_params,
    nominal_release_velocity,
)
from systems.catching.arm_planner import ARM_SOLVE_TIME_MODEL, arm_model, plan_arm_catch
from systems.catching.ballistic3d import Estimate3D

REST = READY_POSTURE
PARAMS = arm_planner_params()


def _timed(fn, repeats):
    cpu, wall, out = [], [], None
    for _ in range(repeats):
        w, c = time.perf_counter(), time.thread_time()
        out = fn()
        wall.append(time.perf_counter() - w)
        cpu.append(time.thread_time() - c)
    return out, min(cpu), min(wall)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replans", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sigma", type=float, default=0.003)
    ap.add_argument("--lead", type=float, default=NOMINAL_PLAN_START)
    add_out_argument(ap)
    args = ap.parse_args()
    rec = Recorder("arm_catch_planner", vars(args))
    x = np.concatenate([NOMINAL_RELEASE_POSITION, nominal_release_velocity()])
    sp, sv = NOMINAL_PLAN_SIGMAS
    cov = np.diag([sp * sp] * 3 + [sv * sv] * 3)
    arm_model(PARAMS.box)      # the plant, built once per process (not part of a plan)
    start = (args.lead, np.array(REST), np.zeros(7), np.zeros(7))
    cold, cold_cpu, cold_wall = _timed(lambda: plan_arm_catch(Estimate3D(0.0, x, cov, True), start, PARAMS),
                                       args.repeats)
    print(f"cold plan: success {cold.success} ({cold.status}), {cold.gradient_evaluations} gradient / "
          f"{cold.value_evaluations} value evaluations, CPU {1e3 * cold_cpu:.0f} ms, wall {1e3 * cold_wall:.0f} ms "
          "(target <= 1 s)")
    rows = [(cold.gradient_evaluations, cold.value_evaluations, cold_cpu)]
    rng = np.random.default_rng(1)
    t_s = args.lead + 0.1
    q, v, a = cold.state(t_s) if cold.success else (np.array(REST), np.zeros(7), np.zeros(7))
    warm_cpu, warm_wall, ok = [], [], 0
    for _ in range(args.replans):
        dx = np.concatenate([rng.uniform(-1, 1, 3) * args.sigma, rng.uniform(-1, 1, 3) * 5 * args.sigma])
        est = Estimate3D(0.0, x + dx, cov, True)
        plan, c, w = _timed(lambda est=est: plan_arm_catch(est, (t_s, q, v, a), PARAMS, warm=cold), args.repeats)
        ok += plan.success
        warm_cpu.append(c)
        warm_wall.append(w)
        rows.append((plan.gradient_evaluations, plan.value_evaluations, c))
        print(f"  warm: success {plan.success} ({plan.status}), {plan.gradient_evaluations} / {plan.value_evaluations} "
              f"evaluations, CPU {1e3 * c:.1f} ms, wall {1e3 * w:.1f} ms")
    med_cpu, med_wall = float(np.median(warm_cpu)), float(np.median(warm_wall))
    print(f"warm re-plans: {ok}/{args.replans} succeeded, median CPU {1e3 * med_cpu:.1f} ms, wall {1e3 * med_wall:.1f} ms "
          "(target <= 50 ms, moonshot 10 ms)")
    ng, nv, cpu = (np.array(c, float) for c in zip(*rows))
    A = np.column_stack([np.ones_like(ng), ng, nv])
    coef, *_ = np.linalg.lstsq(A, cpu, rcond=None)
    print(f"CPU time model: {1e3 * coef[0]:.1f} ms + {1e3 * coef[1]:.1f} ms per gradient evaluation + "
          f"{1e3 * coef[2]:.1f} ms per value evaluation; in use: {ARM_SOLVE_TIME_MODEL}")
    rec.add("cold_plan_cpu", 1e3 * cold_cpu, "ms", "cold arm catch plan (catch search + program (42)), thread CPU",
            target="<= 1000 ms", wall_ms=1e3 * cold_wall, gradient_evaluations=cold.gradient_evaluations,
            success=bool(cold.success))
    rec.add("warm_replan_cpu_median", 1e3 * med_cpu, "ms", "warm in-flight re-plan, median thread CPU",
            target="<= 50 ms", wall_ms=1e3 * med_wall, succeeded=ok, replans=args.replans)
    rec.add("model_per_gradient", 1e3 * coef[1], "ms", "CPU per gradient evaluation (least squares)",
            overhead_ms=1e3 * coef[0], per_value_ms=1e3 * coef[2])
    rec.write(args.out)


if __name__ == "__main__":
    main()
