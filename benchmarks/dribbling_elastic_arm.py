"""Speed figures of the elastic-arm dribbling diagram (issue 10; printed, not asserted), in one run:

1. Real-time factor of ``simulate_elastic_arm_dribbling`` (fingers hand, sigma = 0; target
   >= 0.3x), of the same arm and plan without ball contacts (the ball resting below), and of the diagram's
   skeleton (``benchmarks/skeletons.py``: every Python system replaced by one with the same
   ports, states and rates whose callbacks do nothing; C++ plant, scene graph and gain kept) at
   the project's integrator step count: the ceiling of the design in pydrake.
2. Cost per 1 ms tick of each discrete Python system (ESP+, the hand-following correction, the
   joint-torque wrench estimator, the ball observer, the dribbling controller) and the ball's
   derivative per integrator stage, timed on contexts of the running diagram.

Run: ``python benchmarks/dribbling_elastic_arm.py [--quick]``.
"""
from __future__ import annotations

import argparse
import os
import time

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
    args = parser.parse_args()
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
    costs = tick_costs(60 if args.quick else 200)
    print(f"elastic-arm dribbling (fingers, sigma 0): {rtf:.2f}x real time ({r.meta['steps']} steps for "
          f"{r.meta['simulated']:.1f} s; target >= 0.3x); ball lost: {r.ball_lost}")
    print(f"same arm, plan and controllers, no ball contact: {rtf_free:.2f}x real time ({free.meta['steps']} steps)")
    print(f"skeleton at the project's {r.meta['steps']} steps: {rtf_skel:.2f}x real time (the ceiling of the design)")
    print("cost per call [us] (1 kHz updates; the ball per integrator stage): "
          + ", ".join(f"{k} {v:.0f}" for k, v in costs.items())
          + f"; 1 kHz sum {sum(v for k, v in costs.items() if k != 'ball'):.0f} us")


if __name__ == "__main__":
    main()
