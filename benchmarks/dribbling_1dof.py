"""Speed figures of the 1-DoF dribbling issue (printed, not asserted).

1. Real-time factor of the 1-DoF diagram (hand + hybrid ball + force sensor + 1 kHz
   sliding-mode observer), Fig. 20 scenario, 20 s simulated, one process, and of its skeleton
   (``benchmarks/skeletons.py``: the same ports, rates, witness and loggers, callbacks that do
   nothing), the ceiling of the design in pydrake.
2. Time of a 100 x 100 (A, T) stability map for one K_H by the analytic route.
3. In the same run, the time per grid point of the Poincare route on points of that grid, and
   the ratio to the analytic time per point.

Run: ``python benchmarks/dribbling_1dof.py [--quick]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

os.environ.setdefault("MPLBACKEND", "Agg")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="shorter runs (smoke test)")
    args = parser.parse_args()

    from skeletons import ceiling_rtf, dribbling_1dof_skeleton, run

    from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
    from systems.common.simulation import make_simulator
    from systems.dribbling.ball1d import BallParams
    from systems.dribbling.cycle import poincare_eigenvalues, stability_region
    from systems.dribbling.hand import HandParams

    duration = 4.0 if args.quick else 20.0
    simulate_dribbling_1dof(**dict(Dribble1DofScenario().simulate_kwargs(), duration=0.5))  # warm-up (imports, JIT-free)
    t0 = time.perf_counter()
    r = simulate_dribbling_1dof(**dict(Dribble1DofScenario().simulate_kwargs(), duration=duration))
    wall = time.perf_counter() - t0
    rtf = duration / wall
    # the ceiling: the same ports, rates, witness and loggers with callbacks that do nothing
    rtf_sk, steps_sk, per_step_sk = run(dribbling_1dof_skeleton(),
                                         lambda d: make_simulator(d, accuracy=1e-6, max_step_size=1e-3), duration)
    ceiling = ceiling_rtf(duration, r.metadata["integrator_steps"], per_step_sk)

    n = 100
    A = np.linspace(0.01, 0.40, n)
    T = np.linspace(0.15, 0.90, n)
    stability_region(200.0, 0.6, A[:10], T[:10])  # warm-up
    t0 = time.perf_counter()
    reg = stability_region(200.0, 0.6, A, T)
    t_map = time.perf_counter() - t0

    rng = np.random.default_rng(0)
    exist = np.argwhere(reg.exists)
    none = np.argwhere(~reg.exists)
    k_e, k_n = (2, 1) if args.quick else (6, 3)
    picks = [tuple(exist[i]) for i in rng.choice(len(exist), k_e, replace=False)]
    picks += [tuple(none[i]) for i in rng.choice(len(none), k_n, replace=False)]
    ball = BallParams(K_H=200.0)
    t0 = time.perf_counter()
    agree = 0
    for i, j in picks:
        res = poincare_eigenvalues(ball, HandParams(A=float(A[j]), z0=0.6, T=float(T[i])))
        agree += int(res.found == bool(reg.exists[i, j]))
    t_poinc = (time.perf_counter() - t0) / len(picks)
    per_point = t_map / (n * n)

    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"{os.cpu_count()} cores (benchmarks use one)")
    print("| benchmark | figure | target |")
    print("|---|---|---|")
    print(f"| 1-DoF diagram with 1 kHz observer, real-time factor | {rtf:.1f}x ({duration:g} s simulated in "
          f"{wall:.2f} s, {r.metadata['integrator_steps']} steps) | >= 35x |")
    print(f"| its skeleton (same ports, rates, witness, loggers; callbacks do nothing), at the diagram's steps | "
          f"{ceiling:.1f}x ({rtf_sk:.1f}x over its own {steps_sk} steps) | ceiling |")
    print(f"| analytic 100 x 100 (A, T) stability map, K_H = 200 | {t_map:.2f} s ({per_point * 1e6:.0f} us/point) | <= 2 s |")
    print(f"| Poincare route per grid point ({len(picks)} points of the same grid) | {t_poinc:.2f} s/point | - |")
    print(f"| ratio Poincare / analytic per point | {t_poinc / per_point:.0f}x | - |")
    print(f"(existence agreed between the routes at {agree}/{len(picks)} sampled points)")


if __name__ == "__main__":
    main()
