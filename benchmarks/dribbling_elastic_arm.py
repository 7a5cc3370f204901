"""Speed figures of the elastic-arm dribbling diagram (issue 10; printed, not asserted), in one run:

1. Real-time factor of ``simulate_elastic_arm_dribbling`` (fingers hand, sigma = 0; target
   >= 0.3x), of the same arm and plan without ball contacts (the ball resting below), and of the diagram's
   skeleton (``benchmarks/skeletons.py``: every Python system replaced by one with the same
   ports, states and rates whose callbacks do nothing; C++ plant, scene graph and gain kept) at
   the project's integrator step count: the ceiling of the design in pydrake; and of the bare
   plant (the elastic arm alone, held at the plan's start posture by constant motor torques,
   started with a small velocity, the same integrator settings), likewise at the project's step
   count.
2. Cost per 1 ms tick of each discrete Python system (ESP+, the hand-following correction, the
   joint-torque wrench estimator, the ball observer, the dribbling controller) and the ball's
   derivative per integrator stage, timed on contexts of the running diagram.

Prints the figures and writes them to ``--out``/dribbling_elastic_arm.json (``benchmarks/record.py``).
Run: ``python benchmarks/dribbling_elastic_arm.py [--quick] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import os
import time

from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")


def captured(duration: float, **kw) -> dict:
    """The diagram as ``simulate_elastic_arm_dribbling`` builds it, after ``duration`` simulated."""
    from skeletons import captured_run

    import diagrams.dribbling.elastic_arm as E

    return captured_run(E, E.simulate_elastic_arm_dribbling, duration=duration, sigma_deg=0.0, hand="fingers", **kw)


def skeleton():
    """The elastic-arm diagram (``captured(0.002)``) and its skeleton (``benchmarks/skeletons.py``:
    the real plant, scene graph and hand-target gain). Returns ``(captured run, skeleton
    diagram, parts)``."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.primitives import MatrixGain
    from skeletons import skeleton_of

    from diagrams.dribbling.elastic_arm import MODEL
    from systems.common.models import add_model
    from systems.elastic.arm import _arm_joints

    cap = captured(0.002)
    gain = cap["diagram"].GetSubsystemByName("hand_target")

    def cpp(b):
        plant, sg = AddMultibodyPlantSceneGraph(b, 0.0)
        inst = add_model(plant, MODEL)[0]
        for j in _arm_joints(plant, inst):
            plant.AddJointActuator(f"{j.name()}_actuator", j)
        plant.Finalize()
        return {"plant": plant, "scene_graph": sg, "hand_target": b.AddNamedSystem("hand_target", MatrixGain(gain.D()))}

    d, parts = skeleton_of(cap["diagram"], cap["sim"].get_context(), cpp)
    return cap, d, parts


def skeleton_rtf(duration: float, project_steps: int) -> float:
    from pydrake.systems.framework import EventStatus
    from skeletons import ceiling_rtf

    from systems.common.simulation import make_simulator

    _, d, _ = skeleton()
    sim = make_simulator(d, accuracy=1e-4, max_step_size=1e-3)
    sim.set_monitor(lambda c: EventStatus.Succeeded())
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    return ceiling_rtf(duration, project_steps, wall / max(sim.get_num_steps_taken(), 1))


def bare_arm_rtf(duration: float) -> tuple[float, int, float]:
    """(real-time factor, integrator steps, wall time per step) of the bare plant: the diagram's elastic arm
    (``hasy_arm_params(sigma_deg=0, model=MODEL)``) held at the plan's start posture by its
    static motor torques, started with 0.2 rad/s at every joint, at the diagram's integrator
    settings (``ElasticArmDribbleParams().simulator_config``: accuracy 1e-4, 1 ms largest step)."""
    import numpy as np
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from diagrams.dribbling.elastic_arm import MODEL, ElasticArmDribbleParams, link_plan
    from systems.common.simulation import make_simulator
    from systems.elastic.arm import ElasticJointArm, hasy_arm_params

    params = ElasticArmDribbleParams()
    q0 = link_plan("fingers", params, duration=duration)[0].derivatives(0.0)[0]
    b = DiagramBuilder()
    arm = ElasticJointArm(hasy_arm_params(sigma_deg=0.0, model=MODEL), builder=b)
    n = len(q0)
    _, _, g = arm.link_dynamics_terms(arm.plant.CreateDefaultContext(), q0, np.zeros(n))
    src = b.AddSystem(ConstantVectorSource(g))
    b.Connect(src.get_output_port(), arm.ports["motor_torque"])
    from skeletons import run

    def start(sim):
        arm.set_state(sim.get_mutable_context(), q0, 0.2 * np.ones(n), arm.static_equilibrium_motor_positions(q0),
                      np.zeros(n))

    return run(b.Build(), lambda d: make_simulator(d, params.simulator_config), duration, prepare=start)


def tick_costs(n: int = 200) -> dict:
    from skeletons import discrete_update, tick_costs, time_derivatives

    cap = captured(1.0)
    calls = {name: discrete_update for name in ("esp_plus", "hand_following", "wrench_from_joint_torques",
                                                "ball_observer", "dribbling_controller")}
    calls["ball"] = time_derivatives
    return tick_costs(cap["diagram"], cap["sim"].get_mutable_context(), calls, n)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    add_out_argument(parser)
    args = parser.parse_args()
    rec = Recorder("dribbling_elastic_arm", vars(args))
    from diagrams.dribbling.elastic_arm import ElasticArmDribbleParams, simulate_elastic_arm_dribbling
    from diagrams.dribbling.elastic_arm_study import without_ball

    T = 2.0 if args.quick else 6.0
    cap = captured(T)
    r = cap["result"]
    rtf = r.meta["simulated"] / r.wall_time
    p = ElasticArmDribbleParams()
    far = without_ball(p)
    free = simulate_elastic_arm_dribbling(duration=T, sigma_deg=0.0, hand="fingers", params=far)
    rtf_free = free.meta["simulated"] / free.wall_time
    rtf_skel = skeleton_rtf(T, r.meta["steps"])
    from skeletons import ceiling_rtf

    rtf_bare_own, steps_bare, per_step_bare = bare_arm_rtf(T)
    rtf_bare = ceiling_rtf(T, r.meta["steps"], per_step_bare)   # at the diagram's steps, as the skeleton
    costs = tick_costs(60 if args.quick else 200)
    print(f"elastic-arm dribbling (fingers, sigma 0): {rtf:.2f}x real time ({r.meta['steps']} steps for "
          f"{r.meta['simulated']:.1f} s; target >= 0.3x); ball lost: {r.ball_lost}")
    print(f"same arm, plan and controllers, no ball contact: {rtf_free:.2f}x real time ({free.meta['steps']} steps)")
    print(f"skeleton at the project's {r.meta['steps']} steps: {rtf_skel:.2f}x real time (the ceiling of the design)")
    print(f"bare elastic arm, same integrator settings: {rtf_bare_own:.2f}x real time ({steps_bare} steps); at the "
          f"project's {r.meta['steps']} steps {rtf_bare:.2f}x")
    print("cost per call [us] (1 kHz updates; the ball per integrator stage): "
          + ", ".join(f"{k} {v:.0f}" for k, v in costs.items())
          + f"; 1 kHz sum {sum(v for k, v in costs.items() if k != 'ball'):.0f} us")

    rec.add("elastic_arm_rtf", rtf, RTF, "elastic-arm dribbling (HASy-like arm, ESP+, fingers hand, sigma 0, "
            "joint-torque sensing)", target=">= 0.3x", skeleton=rtf_skel, bare_plant=rtf_bare,
            simulated_s=r.meta["simulated"], steps=r.meta["steps"], ball_lost=bool(r.ball_lost),
            bare_plant_own_rtf=rtf_bare_own, bare_plant_steps=steps_bare)
    rec.add("elastic_arm_no_ball_rtf", rtf_free, RTF, "the same arm, plan and controllers without ball contacts",
            simulated_s=free.meta["simulated"], steps=free.meta["steps"])
    for k, v in costs.items():
        per = "integrator stage" if k == "ball" else "1 ms tick"
        rec.add(f"tick_{k}" if k != "ball" else "stage_ball", v, "us",
                f"own cost per {per}, inputs fixed: {k.replace('_', ' ')}")
    rec.add("tick_sum", sum(v for k, v in costs.items() if k != "ball"), "us",
            "own cost per 1 ms tick, sum of the 1 kHz systems")
    rec.write(args.out)


if __name__ == "__main__":
    main()
