"""Speed figures of the 3-D arm catch (printed, not asserted), measured in one run:

1. One trial of ``diagrams.catching.arm3d.run_arm_catch`` (the nominal throw, turned by
   ``--d-azimuth-deg``, seed 0: the
   flexible-joint LWR under joint impedance, the ball in the box, stereo camera, estimator and the
   in-flight arm planner): its wall time, its simulated span and integrator steps, its real-time
   factor.
2. The skeleton of that trial's diagram (``benchmarks/skeletons.py``: every Python system replaced
   by one with the same ports, states, rates and feedthrough whose callbacks do nothing, the camera's
   capture and delivery and the planner's re-plans as periodic unrestricted updates; the plant and
   scene graph rebuilt as ``ElasticJointArm`` makes them with the box), at the trial's step count:
   the ceiling of the design in pydrake. The trial's wall time over the skeleton's (target <= 3x).
3. The trial with the planner's solves taken out: the same trial's wall time less the measured
   wall time of its plan solves (``measured_solve_time``): what the simulation costs.

Prints the figures and writes them as a record (``benchmarks/record.py``; the committed reference
is ``benchmarks/results/catching_arm3d.json``, rendered by ``benchmarks/report.py``).
Run: ``python benchmarks/catching_arm3d.py [--d-azimuth-deg DEG] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")


def captured_trial(d_azimuth_deg: float = 0.0) -> dict:
    """One ``run_arm_catch`` (the nominal throw turned by ``d_azimuth_deg``, seed 0) with its
    simulator captured: {"diagram", "sim", "result"}."""
    from skeletons import captured_run

    import diagrams.catching.arm3d as A

    return captured_run(A, A.run_arm_catch, throw=A.ThrowSpread3D.fixed(d_azimuth_deg=d_azimuth_deg), seed=0)


def trial_skeleton(cap: dict):
    """The trial's skeleton (module docstring) and a function that sets its start state."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from skeletons import cloned_primitives, skeleton_of

    from diagrams.catching.arm3d import READY_POSTURE
    from systems.catching.catch_box import CatchBox3D, add_catch_box
    from systems.common.models import add_model
    from systems.elastic.arm import _arm_joints

    parts = {}

    def cpp(b):   # the plant and scene graph as ElasticJointArm makes them, the box on the hand
        plant, sg = AddMultibodyPlantSceneGraph(b, 0.0)
        inst = add_model(plant, "lwr3_7dof.urdf")[0]
        if plant.num_actuators() == 0:
            for j in _arm_joints(plant, inst):
                plant.AddJointActuator(f"{j.name()}_actuator", j)
        add_catch_box(plant, CatchBox3D())
        plant.Finalize()
        parts["plant"] = plant
        return {"plant": plant, "scene_graph": sg, **cloned_primitives(cap["diagram"], b)}

    d = cap["diagram"]
    cam, planner = d.GetSubsystemByName("stereo_camera"), d.GetSubsystemByName("planner")
    h = cam.params.period
    unrestricted = {"stereo_camera": [(h, 0.0), (h, cam.params.latency)], "planner": [(planner.replan_period, 0.0)]}
    sk, _ = skeleton_of(d, cap["sim"].get_context(), cpp, unrestricted=unrestricted)

    def start(context):
        plant = parts["plant"]
        plant.SetPositions(plant.GetMyMutableContextFromRoot(context), np.array(READY_POSTURE))

    return sk, start


def skeleton_rtf(cap: dict, span: float, project_steps: int) -> tuple[float, int]:
    """The skeleton's real-time factor at the trial's step count, and its own steps."""
    from pydrake.systems.framework import EventStatus
    from skeletons import ceiling_rtf

    from diagrams.catching.arm3d import SIMULATOR_CONFIG
    from systems.common.simulation import make_simulator

    d, start = trial_skeleton(cap)
    sim = make_simulator(d, SIMULATOR_CONFIG)
    start(sim.get_mutable_context())
    sim.set_monitor(lambda c: EventStatus.Succeeded())   # the trial has its monitor
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(span)
    wall = time.perf_counter() - t0
    steps = sim.get_num_steps_taken()
    return ceiling_rtf(span, project_steps, wall / max(steps, 1)), steps


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--d-azimuth-deg", type=float, default=0.0,
                        help="turn the nominal throw by this azimuth [deg] (30: a throw the arm cannot reach)")
    add_out_argument(parser)
    args = parser.parse_args()
    rec = Recorder("catching_arm3d", {"d_azimuth_deg": args.d_azimuth_deg})
    cap = captured_trial(args.d_azimuth_deg)
    r, sim = cap["result"], cap["sim"]
    span, steps = float(sim.get_context().get_time()), sim.get_num_steps_taken()
    solves = sum(e["measured_solve_time"] for e in r.plans)
    rtf = span / r.wall_time
    rtf_sim = span / max(r.wall_time - solves, 1e-9)
    rtf_sk, steps_sk = skeleton_rtf(cap, span, steps)
    ratio = rtf_sk / rtf
    print(f"one 3-D arm catch (nominal throw turned by {args.d_azimuth_deg:g} deg, seed 0; {r.failure or 'caught'}): "
          f"{r.wall_time:.2f} s wall for {span:.3f} s simulated ({steps} steps), {rtf:.3f}x real time; {len(r.plans)} plan attempts, their "
          f"solves {solves:.2f} s wall")
    print(f"without the plan solves: {rtf_sim:.3f}x real time; trial without solves / skeleton = "
          f"{rtf_sk / rtf_sim:.2f}")
    print(f"its skeleton (same ports, states, rates; Python callbacks do nothing) at {steps} steps: {rtf_sk:.3f}x "
          f"real time ({steps_sk} own steps); trial / skeleton = {ratio:.2f} (target <= 3)")
    rec.add("arm_catch_trial_rtf", rtf, RTF, "one 3-D arm catch trial (stereo camera, estimator, in-flight arm "
            "planner, flexible-joint LWR, ball in the box)", target="<= 3x its skeleton", skeleton=rtf_sk,
            ratio=ratio, wall_s=r.wall_time, simulated_s=span, steps=steps, plan_attempts=len(r.plans),
            solves_s=solves, caught=r.success)
    rec.add("arm_catch_trial_no_solves_rtf", rtf_sim, RTF, "the same trial less its plan solves' wall time",
            skeleton=rtf_sk, ratio=rtf_sk / rtf_sim)
    rec.write(args.out)


if __name__ == "__main__":
    main()
