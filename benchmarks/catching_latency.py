"""Calibration of the online planner's modelled latency (``systems.catching.online_planner.SolveTimeModel``).

Runs online trials (human-like and U1 throws, camera sigma 3 mm), records every in-flight P3
solve's settings, repeats each solve ``--repeats`` times and fits the least of its thread-CPU
times (the machine may be shared) by solve time = per_gradient x gradient evaluations +
per_value x value evaluations (no constant; the constant's fit is printed too). Prints the fit,
its R^2 and residuals, and the same fit to the wall clock. Usage:

    PYTHONPATH=. python benchmarks/catching_latency.py [--human 6] [--paper 4] [--repeats 5] [--out DIR]

The fitted costs per evaluation are written to ``--out``/catching_latency.json (``benchmarks/record.py``).
"""
from __future__ import annotations

import argparse
import time

import numpy as np
from record import Recorder, add_out_argument

import systems.catching.online_planner as planner_module
from diagrams.catching.online import ThrowSpread, run_online_catch
from systems.catching.camera import CameraParams


def _fit(y, columns):
    A = np.column_stack(columns)
    c, *_ = np.linalg.lstsq(A, y, rcond=None)
    res = y - A @ c
    return c, 1.0 - res.var() / y.var(), np.abs(res / y)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--human", type=int, default=6, help="human-like throws (seeds 11, 12, ...)")
    ap.add_argument("--paper", type=int, default=4, help="U1 throws (seeds 11, 12, ...)")
    ap.add_argument("--repeats", type=int, default=5)
    add_out_argument(ap)
    args = ap.parse_args()
    rec = Recorder("catching_latency", vars(args))
    calls = []
    solve = planner_module.plan_following_motion

    def recording(settings, proximity=0.0, **kw):
        calls.append((settings, proximity))
        return solve(settings, proximity=proximity, **kw)

    planner_module.plan_following_motion = recording
    try:
        for spread, n in ((ThrowSpread(), args.human), (ThrowSpread.paper(), args.paper)):
            for seed in range(11, 11 + n):
                run_online_catch(throw=spread, camera=CameraParams(sigma=0.003), seed=seed)
    finally:
        planner_module.plan_following_motion = solve
    rows = []
    for settings, proximity in calls:
        cpu, wall = [], []
        for _ in range(args.repeats):
            w, c = time.perf_counter(), time.thread_time()
            r = solve(settings, proximity=proximity)
            wall.append(time.perf_counter() - w)
            cpu.append(time.thread_time() - c)
        rows.append((r.gradient_evaluations, r.value_evaluations, min(cpu), min(wall), max(cpu) / min(cpu),
                     max(wall) / min(wall)))
    ng, nv, cpu, wall, cpu_spread, wall_spread = (np.array(x, float) for x in zip(*rows))
    print(f"{len(rows)} in-flight solves, {args.repeats} repeats each; gradient evaluations {ng.min():.0f}-{ng.max():.0f}, "
          f"value evaluations {nv.min():.0f}-{nv.max():.0f}")
    for name, y, spread in (("thread CPU time", cpu, cpu_spread), ("wall clock", wall, wall_spread)):
        c, r2, rel = _fit(y, (ng, nv))
        c1, r21, _ = _fit(y, (np.ones_like(ng), ng, nv))
        print(f"{name}: {1e3 * c[0]:.2f} ms per gradient evaluation, {1e3 * c[1]:.2f} ms per value evaluation; "
              f"R^2 {r2:.3f}, |residual| median {100 * np.median(rel):.0f} %, largest {100 * rel.max():.0f} %; "
              f"with a constant: {1e3 * c1[0]:.1f} ms + {1e3 * c1[1]:.2f} / {1e3 * c1[2]:.2f} ms (R^2 {r21:.3f}); "
              f"spread between repeats (max/min) median {np.median(spread):.2f}")
        key = "cpu" if name.startswith("thread") else "wall"
        for j, what in enumerate(("gradient", "value")):
            rec.add(f"{key}_per_{what}_evaluation", 1e3 * c[j], "ms", f"in-flight P3 solve, {name} per {what} "
                    f"evaluation (least squares over the solves)", r2=float(r2), solves=len(rows),
                    residual_median=float(np.median(rel)), residual_max=float(rel.max()))
    print(f"model in use: {planner_module.SolveTimeModel()}")
    rec.write(args.out)


if __name__ == "__main__":
    main()
