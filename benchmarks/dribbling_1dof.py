"""Speed figures of the 1-DoF dribbling issue (printed, not asserted).

1. Real-time factor of the Fig. 20 diagram (hand + ball + force sensor + 1 kHz sliding-mode
   observer, seven loggers), 20 s simulated, one process, with the exact 1 kHz ball
   (``ExactBall1D``, the default) and with the continuous ``HybridBall1D``; and the skeleton of
   each design (``benchmarks/skeletons.py``: the same ports, rates, witness and loggers,
   callbacks that do nothing), the ceiling of that design in pydrake: ``skeleton_of`` the built
   diagram (``design_skeleton``).
2. A 10 x 10 ``stability_region(method="poincare")`` grid (K_H = 200, A 0.01..0.40 m, T
   0.15..0.90 s) in one process, per point, and the Drake engine per point on a few points.
3. Time of a 100 x 100 (A, T) stability map by the analytic route.

Prints the figures and writes them to ``--out``/dribbling_1dof.json (``benchmarks/record.py``).
Run: ``python benchmarks/dribbling_1dof.py [--quick] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")


def _best(f, repeats):
    """min wall time of ``f()`` over ``repeats`` runs and the last result."""
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t0)
    return best, out


def design_skeleton(ball_model: str):
    """The Fig. 20 diagram (``build_dribbling_1dof_diagram`` with the scenario's defaults and
    ``ball_model``), a context of it, and its skeleton (``skeletons.skeleton_of``; the force
    sensor's Gain rebuilt)."""
    from pydrake.systems.primitives import Gain
    from skeletons import skeleton_of

    from diagrams.dribbling.one_dof import Dribble1DofScenario, build_dribbling_1dof_diagram
    from systems.common.simulation import make_simulator

    scen = Dribble1DofScenario()
    d, _ = build_dribbling_1dof_diagram(scen.ball, scen.hand, gains=scen.simulate_kwargs()["gains"],
                                        ball_model=ball_model)
    ctx = make_simulator(d, max_step_size=1e-3).get_mutable_context()
    sk, _ = skeleton_of(d, ctx, lambda b: {"force_sensor_sign": b.AddNamedSystem("force_sensor_sign", Gain(-1.0, 1))})
    return d, ctx, sk


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true", help="shorter runs (smoke test)")
    add_out_argument(parser)
    args = parser.parse_args()
    rec = Recorder("dribbling_1dof", vars(args))

    from skeletons import ceiling_rtf, run

    from diagrams.dribbling.one_dof import Dribble1DofScenario, simulate_dribbling_1dof
    from systems.common.simulation import make_simulator
    from systems.dribbling.ball1d import BallParams
    from systems.dribbling.cycle import poincare_eigenvalues, stability_region
    from systems.dribbling.hand import HandParams

    duration = 4.0 if args.quick else 20.0
    repeats = 1 if args.quick else 3
    scen = Dribble1DofScenario()
    kw = scen.simulate_kwargs()
    for model in ("exact", "hybrid"):     # warm-up (imports)
        simulate_dribbling_1dof(**dict(kw, duration=0.5, ball_model=model))
    rows = {}
    for model in ("exact", "hybrid"):
        wall, r = _best(lambda: simulate_dribbling_1dof(**dict(kw, duration=duration, ball_model=model)), repeats)
        rows[model] = (duration / wall, wall, r.metadata["integrator_steps"])
    # ceilings: each design's skeleton from its built diagram; the hybrid design's (continuous
    # ball, floor witness) at the hybrid diagram's step count
    sk = {model: design_skeleton(model)[2] for model in ("exact", "hybrid")}
    rtf_sk_exact = max(run(sk["exact"], lambda dd: make_simulator(dd, max_step_size=1e-3), duration)[0]
                       for _ in range(repeats))
    per_step = min(run(sk["hybrid"], lambda dd: make_simulator(dd, accuracy=1e-6, max_step_size=1e-3),
                       duration)[2] for _ in range(repeats))
    ceiling_hybrid = ceiling_rtf(duration, rows["hybrid"][2], per_step)

    n_p = 10
    A = np.linspace(0.01, 0.40, n_p)
    T = np.linspace(0.15, 0.90, n_p)
    stability_region(200.0, 0.6, A[:2], T[4:6], method="poincare")   # warm-up
    t_grid, reg = _best(lambda: stability_region(200.0, 0.6, A, T, method="poincare"), 1)
    ball = BallParams(K_H=200.0)
    picks = [(i, j) for i, j in np.argwhere(reg.exists)][: (1 if args.quick else 3)]
    t0 = time.perf_counter()
    for i, j in picks:
        poincare_eigenvalues(ball, HandParams(A=float(A[j]), z0=0.6, T=float(T[i])), engine="drake")
    t_drake = (time.perf_counter() - t0) / len(picks)
    t0 = time.perf_counter()
    for i, j in picks:
        poincare_eigenvalues(ball, HandParams(A=float(A[j]), z0=0.6, T=float(T[i])))
    t_events = (time.perf_counter() - t0) / len(picks)

    n = 100
    Aa = np.linspace(0.01, 0.40, n)
    Ta = np.linspace(0.15, 0.90, n)
    stability_region(200.0, 0.6, Aa[:10], Ta[:10])  # warm-up
    t_map, _ = _best(lambda: stability_region(200.0, 0.6, Aa, Ta), 1)

    rtf_e, wall_e, steps_e = rows["exact"]
    rtf_h, wall_h, steps_h = rows["hybrid"]
    print(f"machine: {platform.processor() or platform.machine()}, Python {platform.python_version()}, "
          f"{os.cpu_count()} cores (benchmarks use one); min of {repeats} runs")
    print("| benchmark | figure | target |")
    print("|---|---|---|")
    print(f"| Fig. 20 diagram, exact 1 kHz ball (`ExactBall1D`, default) + 1 kHz observer | {rtf_e:.1f}x real time "
          f"({duration:g} s simulated in {wall_e:.2f} s, {steps_e} steps) | >= 35x |")
    print(f"| its skeleton (`skeleton_of` the diagram: same ports, rates, 7 loggers; callbacks do nothing) | "
          f"{rtf_sk_exact:.1f}x | ceiling of the design |")
    print(f"| Fig. 20 diagram, continuous `HybridBall1D` (`ball_model=\"hybrid\"`) | {rtf_h:.1f}x ({wall_h:.2f} s, "
          f"{steps_h} steps) | - |")
    print(f"| its skeleton (continuous ball, floor witness) at the diagram's steps | {ceiling_hybrid:.1f}x | "
          f"ceiling of that design |")
    print(f"| 10 x 10 `stability_region(method=\"poincare\")`, K_H = 200, one process | {t_grid:.1f} s "
          f"({t_grid / n_p ** 2 * 1e3:.0f} ms per point; {int(reg.exists.sum())} orbits) | <= 30 s |")
    print(f"| Poincare per point with an orbit ({len(picks)} points): events / drake engine | "
          f"{t_events * 1e3:.0f} ms / {t_drake:.2f} s | - |")
    print(f"| analytic 100 x 100 (A, T) stability map, K_H = 200 | {t_map:.2f} s ({t_map / n ** 2 * 1e6:.0f} us/point) "
          f"| <= 2 s |")

    rec.add("fig20_exact_rtf", rtf_e, RTF, "Fig. 20 diagram, exact 1 kHz ball (ExactBall1D, default) + 1 kHz observer",
            target=">= 35x", skeleton=rtf_sk_exact, simulated_s=duration, wall_s=wall_e, steps=steps_e,
            repeats=repeats)
    rec.add("fig20_hybrid_rtf", rtf_h, RTF, "Fig. 20 diagram, continuous HybridBall1D (ball_model=\"hybrid\")",
            skeleton=ceiling_hybrid, simulated_s=duration, wall_s=wall_h, steps=steps_h, repeats=repeats)
    rec.add("poincare_grid_10x10", t_grid, "s", "10 x 10 stability_region(method=\"poincare\"), K_H = 200, "
            "A 0.01-0.40 m, T 0.15-0.90 s, one process", target="<= 30 s", per_point_ms=1e3 * t_grid / n_p ** 2,
            orbits=int(reg.exists.sum()))
    rec.add("poincare_point_events", 1e3 * t_events, "ms", "Poincare map at a point with an orbit, event engine",
            points=len(picks))
    rec.add("poincare_point_drake", t_drake, "s", "Poincare map at a point with an orbit, Drake engine",
            points=len(picks))
    rec.add("analytic_map_100x100", t_map, "s", "analytic 100 x 100 (A, T) stability map, K_H = 200",
            target="<= 2 s", per_point_us=1e6 * t_map / n ** 2)
    rec.write(args.out)


if __name__ == "__main__":
    main()
