"""Speed figures of the 6-DoF dribbling issue (printed, not asserted), measured in one run:

1. Real-time factor of the full diagram (``diagrams.dribbling.arm.simulate_dribbling_arm``:
   flexible-joint LWR, Ball6D, wrist sensor, acceleration observer, wrench estimator, ball
   observer, dribbling and impedance controllers, 1 ms logging; target >= 0.6x on one core) and,
   with the same integrator settings, of the bare arm (``ElasticJointArm`` holding its static
   equilibrium with constant motor torques) at the full diagram's integrator step count (its wall
   time per step times the diagram's steps, as the skeleton's), and their ratio.
   The skeleton of the full diagram (``benchmarks/skeletons.py``: every Python system replaced by
   one with the same ports, states and rates whose callbacks do nothing), at the full diagram's
   integrator step count: the ceiling of the design in pydrake.
2. The planar diagram (Fig. 32, hand as ideal source).
3. Cost per 1 ms tick of each discrete/evaluated component (sensor derivative, acceleration
   observer, wrench estimator, ball observer, dribbling controller, impedance controller),
   timed on contexts of the full diagram, and their sum.

Prints the figures and writes them to ``--out``/dribbling_arm.json (``benchmarks/record.py``).
Run: ``python benchmarks/dribbling_arm.py [--quick] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import os
import time

import numpy as np
from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")


def bare_arm_rtf(duration: float, accuracy: float = 1e-4) -> tuple[float, int, float]:
    """(real-time factor, integrator steps, wall time per step) of the bare LWR: constant motor
    torques holding ``NOMINAL_POSTURE``, started with 0.2 rad/s at every joint."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from diagrams.dribbling.arm import NOMINAL_POSTURE
    from systems.common.simulation import make_simulator
    from systems.elastic.arm import ElasticJointArm, lwr_arm_params

    b = DiagramBuilder()
    arm = ElasticJointArm(lwr_arm_params(), builder=b)
    q0 = np.array(NOMINAL_POSTURE)
    ctx = arm.plant.CreateDefaultContext()
    _, _, g = arm.link_dynamics_terms(ctx, q0, np.zeros(7))
    src = b.AddSystem(ConstantVectorSource(g))
    b.Connect(src.get_output_port(), arm.ports["motor_torque"])
    d = b.Build()
    sim = make_simulator(d, accuracy=accuracy, max_step_size=1e-3)
    arm.set_state(sim.get_mutable_context(), q0, np.zeros(7), arm.static_equilibrium_motor_positions(q0), np.zeros(7))
    # a small initial velocity so the integrator has dynamics to resolve
    arm.plant.SetVelocities(arm.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), 0.2 * np.ones(7))
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    steps = sim.get_num_steps_taken()
    return duration / wall, steps, wall / max(steps, 1)


def captured_arm_diagram(duration: float) -> dict:
    """The full diagram as ``simulate_dribbling_arm`` builds it, after ``duration`` simulated:
    {"diagram", "sim"} (the runner's own code, its simulator factory intercepted)."""
    from skeletons import captured_run

    import diagrams.dribbling.arm as D

    return captured_run(D, D.simulate_dribbling_arm, duration=duration)


def arm_skeleton():
    """The full diagram (``captured_arm_diagram(0.002)``) and its skeleton
    (``benchmarks/skeletons.py``: the real plant and scene graph as ElasticJointArm makes them).
    Returns ``(captured run, skeleton diagram, {"plant", "scene_graph"})``."""
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from skeletons import skeleton_of

    from systems.common.models import add_model
    from systems.elastic.arm import _arm_joints

    captured = captured_arm_diagram(0.002)

    def cpp(b):   # the plant and scene graph as ElasticJointArm makes them
        plant, sg = AddMultibodyPlantSceneGraph(b, 0.0)
        inst = add_model(plant, "lwr3_7dof.urdf")[0]
        if plant.num_actuators() == 0:
            for j in _arm_joints(plant, inst):
                plant.AddJointActuator(f"{j.name()}_actuator", j)
        plant.Finalize()
        return {"plant": plant, "scene_graph": sg}

    d, parts = skeleton_of(captured["diagram"], captured["sim"].get_context(), cpp)
    return captured, d, parts


def arm_skeleton_rtf(duration: float, project_steps: int, accuracy: float = 1e-4) -> float:
    """The full diagram's skeleton (``arm_skeleton``) at the project's step count."""
    from pydrake.systems.framework import EventStatus
    from skeletons import ceiling_rtf

    import diagrams.dribbling.arm as D
    from systems.common.simulation import make_simulator

    _, d, parts = arm_skeleton()
    sim = make_simulator(d, accuracy=accuracy, max_step_size=1e-3)
    plant = parts["plant"]
    plant.SetPositions(plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), np.array(D.NOMINAL_POSTURE))
    sim.set_monitor(lambda c: EventStatus.Succeeded())   # the project's run has its lost-ball monitor
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(duration)
    wall = time.perf_counter() - t0
    return ceiling_rtf(duration, project_steps, wall / max(sim.get_num_steps_taken(), 1))


def tick_costs(n: int = 300) -> tuple[dict, dict]:
    """Median cost [us] of each component's own work on a context of the full diagram (its
    inputs fixed, ``skeletons.tick_costs``): ({1 kHz system: update}, {continuous system: one
    integrator stage, its derivatives and the outputs read at every stage})."""
    from skeletons import derivatives_and_outputs, discrete_update, tick_costs, time_derivatives

    def estimate(sys_, ctx):   # the estimator's outputs share one cached estimate: time the estimate itself
        x = sys_.GetInputPort("link_state").Eval(ctx)
        sys_.estimate(sys_.GetInputPort("wrench_S").Eval(ctx), x[:7], x[7:],
                      sys_.GetInputPort("joint_acceleration").Eval(ctx))

    captured = captured_arm_diagram(0.05)
    diagram, root = captured["diagram"], captured["sim"].get_mutable_context()
    ticks = {"acceleration_observer": discrete_update, "wrench_estimator": estimate, "ball_observer": discrete_update,
             "dribbling_controller": discrete_update, "impedance_controller": discrete_update}
    stages = {"ball": derivatives_and_outputs("hand_spatial_force"),
              "lwr_transmission": derivatives_and_outputs("joint_torque"), "wrist_ft_sensor": time_derivatives}
    return tick_costs(diagram, root, ticks, n), tick_costs(diagram, root, stages, n)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--quick", action="store_true")
    add_out_argument(parser)
    args = parser.parse_args()
    rec = Recorder("dribbling_arm", vars(args))
    from diagrams.dribbling.arm import simulate_dribbling_arm, simulate_dribbling_planar

    T = 1.0 if args.quick else 3.0
    r = simulate_dribbling_arm(duration=T)
    rtf_full = r.meta["simulated"] / r.wall_time
    from skeletons import ceiling_rtf

    rtf_bare_own, steps_bare, per_step_bare = bare_arm_rtf(T)
    rtf_bare = ceiling_rtf(T, r.meta["steps"], per_step_bare)   # at the full diagram's steps
    rtf_skel = arm_skeleton_rtf(T, r.meta["steps"])
    p = simulate_dribbling_planar(duration=4 * T)
    rtf_planar = p.meta["simulated"] / p.wall_time
    ticks, stages = tick_costs(100 if args.quick else 300)
    print(f"full 6-DoF dribbling diagram: {rtf_full:.2f}x real time ({r.meta['steps']} steps for "
          f"{r.meta['simulated']:.1f} s; target >= 0.6x)")
    print(f"bare elastic LWR, same integrator: {rtf_bare_own:.2f}x real time ({steps_bare} steps); at the full "
          f"diagram's {r.meta['steps']} steps {rtf_bare:.2f}x; full / bare = {rtf_full / rtf_bare:.3f}")
    print(f"skeleton of the full diagram (same ports, rates, loggers; Python callbacks do nothing), at its "
          f"{r.meta['steps']} steps: {rtf_skel:.2f}x real time (the ceiling of the design)")
    print(f"planar diagram (Fig. 32, ideal hand): {rtf_planar:.2f}x real time")
    print("own cost per 1 ms tick [us]: " + ", ".join(f"{k} {v:.0f}" for k, v in ticks.items())
          + f"; sum {sum(ticks.values()):.0f} us")
    stages_per_s = r.meta["derivative_evaluations"] / r.meta["simulated"] if "derivative_evaluations" in r.meta else None
    print("own cost per integrator stage [us]: " + ", ".join(f"{k} {v:.0f}" for k, v in stages.items())
          + f"; sum {sum(stages.values()):.0f} us"
          + (f" (x {stages_per_s:.0f} stages per simulated second)" if stages_per_s else ""))

    rec.add("arm_full_rtf", rtf_full, RTF, "full 6-DoF dribbling diagram (flexible-joint LWR, ball, wrist sensor, "
            "observers, estimator, controllers, 1 ms logging)", target=">= 0.6x", skeleton=rtf_skel,
            bare_plant=rtf_bare, simulated_s=r.meta["simulated"], steps=r.meta["steps"], bare_plant_own_rtf=rtf_bare_own,
            bare_plant_steps=steps_bare)
    rec.add("planar_rtf", rtf_planar, RTF, "planar dribbling diagram (Fig. 32, ideal hand)",
            simulated_s=p.meta["simulated"])
    for k, v in ticks.items():
        rec.add(f"tick_{k}", v, "us", f"own cost per 1 ms tick, inputs fixed: {k.replace('_', ' ')}")
    rec.add("tick_sum", sum(ticks.values()), "us", "own cost per 1 ms tick, sum of the 1 kHz systems")
    for k, v in stages.items():
        rec.add(f"stage_{k}", v, "us", f"own cost per integrator stage: {k.replace('_', ' ')}")
    rec.add("stage_sum", sum(stages.values()), "us", "own cost per integrator stage, sum",
            **({"stages_per_simulated_s": stages_per_s} if stages_per_s else {}))
    rec.write(args.out)


if __name__ == "__main__":
    main()
