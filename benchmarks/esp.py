"""Speed figures of the ESP issue (printed, not asserted), measured in one run:

1. Controller evaluation time per 1 ms tick on the 5-DoF arm with nonlinear (FSJ/BAVS) springs:
   ESP and ESP+ with both derivative routes ("autodiff", "stencil") and Tomei's motor PD.
2. Real-time factor of the full closed loop (arm + controller at 1 kHz, impact and tracking
   experiments, medium stiffness), same controllers; ratios to Tomei PD; the bare arm; and the
   skeleton of the closed loop (``benchmarks/skeletons.py``), the ceiling of the design in pydrake.
   The record gives the skeleton and the bare arm at each impact loop's integrator step count
   (their wall time per step times the loop's steps, ``skeletons.ceiling_rtf``).

Timings are the best of ``--repeat`` runs (other processes share the machine).

Prints the figures and writes them to ``--out``/esp.json (``benchmarks/record.py``).
Run: ``python benchmarks/esp.py [--quick] [--repeat N] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")


def impact_skeleton(controller: str = "esp+", stiffness: str = "medium"):
    """The impact experiment's diagram as ``run_impact_experiment`` builds it (2 ms simulated,
    the arm at rest in ``IMPACT_POSE``) and its skeleton (``skeletons.skeleton_of``: the real
    plant and scene graph; transmission, controller and sources as callbacks that do nothing,
    their vector outputs held at their present values, so the joint torque holds the links).
    Returns ``(captured run, skeleton diagram, {"plant", "scene_graph"})``."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from skeletons import captured_run, skeleton_of

    from diagrams.esp import experiments as X
    from systems.common.models import add_model
    from systems.elastic.arm import hasy_arm_params

    params = hasy_arm_params(stiffness)
    cap = captured_run(X, X.run_impact_experiment, controller=controller, stiffness=stiffness, duration=0.002)

    def cpp(b):   # the plant and scene graph as ElasticJointArm makes them
        plant, sg = AddMultibodyPlantSceneGraph(b, 0.0)
        inst = add_model(plant, params.model)[0]
        if plant.num_actuators() == 0:
            for i in plant.GetJointIndices(inst):
                j = plant.get_joint(i)
                if j.num_velocities() == 1:
                    plant.AddJointActuator(f"{j.name()}_actuator", j)
        plant.Finalize()
        return {"plant": plant, "scene_graph": sg}

    d, parts = skeleton_of(cap["diagram"], cap["sim"].get_context(), cpp, outputs="present")
    return cap, d, parts


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--repeat", type=int, default=3)
    add_out_argument(parser)
    args = parser.parse_args()
    if args.repeat < 1:
        raise ValueError(f"--repeat = {args.repeat} must be >= 1")
    rec = Recorder("esp", vars(args))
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
        best = np.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            for _ in range(n_eval):
                ctrl.compute(*state, des, eta_guess=r.eta)
            best = min(best, (time.perf_counter() - t0) / n_eval)
        per_tick[name] = best
    tomei = TomeiMotorPD(arm, K_P=np.array(PAPER_K_P), K_D=10.0)
    t0 = time.perf_counter()
    for _ in range(n_eval):
        tomei.control(state[2], state[3], q_d)
    per_tick["Tomei PD"] = (time.perf_counter() - t0) / n_eval

    dur = 0.5 if args.quick else 1.5
    rtf, steps = {}, {}
    for exp, run, d in (("impact", X.run_impact_experiment, dur), ("tracking", X.run_tracking_experiment, 2 * dur)):
        for c in ("esp", "esp+", "tomei"):
            best = 0.0
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                res = run(controller=c, stiffness="medium", duration=d)
                best = max(best, d / (time.perf_counter() - t0))
            rtf[exp, c] = best
            steps[exp, c] = res.metadata["integrator_steps"]

    # the bare plant: the elastic arm (real transmission) held by its static motor torque g(q0),
    # hit by the same impact, same integrator; and the skeleton of the closed loop (Python
    # callbacks that do nothing; its joint torque holds the links), taken at the project's steps
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource
    from skeletons import ceiling_rtf, run

    from systems.common.simulation import make_simulator

    params = hasy_arm_params("medium")
    b = DiagramBuilder()
    bare = ElasticJointArm(params, builder=b)
    th0 = bare.static_equilibrium_motor_positions(q_d)
    g0 = bare.link_dynamics_terms(bare.plant.CreateDefaultContext(), q_d, np.zeros(5))[2]
    src = b.AddSystem(ConstantVectorSource(g0))
    b.Connect(src.get_output_port(), bare.ports["motor_torque"])
    pulse, _ = X._impact_pulse(X.ImpactParams(), q_d)(bare)
    b.AddSystem(pulse)
    b.Connect(pulse.get_output_port(), bare.ports["external_spatial_force"])
    rtf_bare, steps_bare, per_step_bare = run(b.Build(), lambda d: make_simulator(d, accuracy=1e-6, max_step_size=1e-3), dur,
                                  prepare=lambda sim: bare.set_state(sim.get_mutable_context(), q_d, np.zeros(5), th0,
                                                                     np.zeros(5)))
    _, d_sk, parts = impact_skeleton()
    plant = parts["plant"]

    def hold(sim):
        pc = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
        plant.SetPositions(pc, q_d)

    rtf_sk, steps_sk, per_step_sk = run(d_sk, lambda d: make_simulator(d, accuracy=1e-6, max_step_size=1e-3), dur,
                                        prepare=hold)
    ceiling = ceiling_rtf(dur, steps["impact", "esp+"], per_step_sk)

    print(f"machine: {platform.machine()}, Python {platform.python_version()}, one process")
    print("| benchmark | figure | target |")
    print("|---|---|---|")
    base = per_tick["Tomei PD"]
    for k, v in per_tick.items():
        print(f"| controller evaluation per 1 ms tick, {k} | {v * 1e6:.0f} us ({v / base:.0f}x Tomei PD) | <= 200 us |")
    for (exp, c), v in rtf.items():
        print(f"| closed loop (arm + {c}, 1 kHz, {exp} experiment) | {v:.2f}x real time ({v / rtf[exp, 'tomei']:.2f} "
              f"of Tomei's, {steps[exp, c]} steps) | {'-' if c == 'tomei' else '>= 2x'} |")
    print(f"| bare elastic arm (real transmission, constant motor torque, impact pulse) | {rtf_bare:.2f}x real time "
          f"({steps_bare} steps) | - |")
    print(f"| skeleton of the closed loop (same ports, rates, loggers; Python callbacks do nothing), at the ESP+ "
          f"impact loop's {steps['impact', 'esp+']} steps | {ceiling:.2f}x real time ({rtf_sk:.1f}x over its own {steps_sk} steps) | "
          "ceiling |")
    print("(closed loops use the stencil route, as the experiments do)")

    for k, v in per_tick.items():
        key = k.lower().replace(" (", "_").replace(")", "").replace(" ", "_")
        rec.add(f"tick_{key}", 1e6 * v, "us", f"controller evaluation per 1 ms tick, 5-DoF, nonlinear springs, {k}",
                target="<= 200 us" if "stencil" in k else None, evaluations=n_eval)
    names = {"esp": "ESP", "esp+": "ESP+", "tomei": "Tomei PD"}
    for (exp, c), v in rtf.items():
        impact = exp == "impact"
        extra = {}
        if impact and c != "tomei":   # the skeleton of the ESP / ESP+ impact loop, at this loop's steps
            extra = dict(skeleton=ceiling_rtf(dur, steps[exp, c], per_step_sk), skeleton_own_rtf=rtf_sk,
                           skeleton_own_steps=steps_sk)
        if impact:   # the bare arm, likewise at this loop's steps
            extra.update(bare_plant=ceiling_rtf(dur, steps[exp, c], per_step_bare), bare_plant_own_rtf=rtf_bare,
                         bare_plant_steps=steps_bare)
        rec.add(f"{exp}_{c}_rtf", v, RTF, f"closed loop arm + {names[c]} at 1 kHz, {exp} experiment (medium stiffness)",
                target=None if c == "tomei" else ">= 2x", simulated_s=dur if impact else 2 * dur,
                steps=steps[exp, c], repeats=args.repeat, **extra)
    rec.write(args.out)


if __name__ == "__main__":
    main()
