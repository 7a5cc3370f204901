"""Speed figures of the ESP issue (printed, not asserted), measured in one run:

1. Controller evaluation time per 1 ms tick on the 5-DoF arm with nonlinear (FSJ/BAVS) springs:
   ESP and ESP+ with both derivative routes ("autodiff", "stencil") and Tomei's motor PD.
2. Real-time factor of the full closed loop (arm + controller at 1 kHz, impact experiment,
   medium stiffness), same controllers; ratios to Tomei PD.

Run: ``python benchmarks/esp.py [--quick]``.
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
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    from diagrams.esp import experiments as X
    from systems.elastic.arm import ElasticJointArm, hasy_arm_params
    from systems.elastic.baselines import TomeiMotorPD
    from systems.elastic.esp import PAPER_K_P, EspController, ModalDamping
    from systems.elastic.trajectory import SinusoidTrajectory

    arm = ElasticJointArm(hasy_arm_params("medium"))
    q_d = X.IMPACT_POSE
    des = SinusoidTrajectory(q_d, 0.2, 2.0).derivatives(0.3)
    th = arm.static_equilibrium_motor_positions(q_d)
    state = (q_d + 0.01, np.full(5, 0.1), th + 0.01, np.zeros(5))
    n_eval = 100 if args.quick else 500
    per_tick = {}
    for name, ctrl in (
            ("ESP (autodiff)", EspController(arm, "esp", K_P=np.array(PAPER_K_P), damping=ModalDamping())),
            ("ESP+ (autodiff)", EspController(arm, "esp+", K_P=np.array(PAPER_K_P), damping=ModalDamping())),
            ("ESP (stencil)", EspController(arm, "esp", K_P=np.array(PAPER_K_P), damping=ModalDamping(), derivatives="stencil")),
            ("ESP+ (stencil)", EspController(arm, "esp+", K_P=np.array(PAPER_K_P), damping=ModalDamping(), derivatives="stencil"))):
        r = ctrl.compute(*state, des)
        t0 = time.perf_counter()
        for _ in range(n_eval):
            ctrl.compute(*state, des, eta_guess=r.eta)
        per_tick[name] = (time.perf_counter() - t0) / n_eval
    tomei = TomeiMotorPD(arm, K_P=np.array(PAPER_K_P), K_D=10.0)
    t0 = time.perf_counter()
    for _ in range(n_eval):
        tomei.control(state[2], state[3], q_d)
    per_tick["Tomei PD"] = (time.perf_counter() - t0) / n_eval

    dur = 0.5 if args.quick else 1.5
    rtf = {}
    for c in ("esp", "esp+", "tomei"):
        t0 = time.perf_counter()
        X.run_impact_experiment(controller=c, stiffness="medium", duration=dur)
        rtf[c] = dur / (time.perf_counter() - t0)

    print(f"machine: {platform.machine()}, Python {platform.python_version()}, one process")
    print("| benchmark | figure | target |")
    print("|---|---|---|")
    base = per_tick["Tomei PD"]
    for k, v in per_tick.items():
        print(f"| controller evaluation per 1 ms tick, {k} | {v * 1e6:.0f} us ({v / base:.0f}x Tomei PD) | <= 200 us |")
    for c, v in rtf.items():
        print(f"| closed loop (arm + {c}, 1 kHz, impact experiment) | {v:.2f}x real time ({v / rtf['tomei']:.2f} of Tomei's) | >= 2x |")
    print("(closed loops use the stencil route, as the experiments do)")


if __name__ == "__main__":
    main()
