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

``--cold-spread N`` also times the cold plans that know the throw exactly for the human-like
spread's seeds 0..N-1 (``ThrowSpread3D()``, from rest at ``READY_POSTURE`` at ``--lead``: the
plans of ``--margin-map``; those that go to the repair are the slowest) and prints their largest
and median thread CPU time beside the target (every cold plan <= 1 s); their counts join the
latency model's fit.

``--margin-map N`` instead maps where the throws of the human-like spread (``ThrowSpread3D()``,
seeds 0..N-1) sit relative to what the arm can catch: for each throw, the cold plan that knows
it exactly (from rest at ``READY_POSTURE`` at ``--lead``), the P3 region's capacity margin
C / C_min - 1 (``ArmModel.speed_capacity`` at the catch posture less two ``margin``, over
``least_capacity``) at the planned catch point and at the best point of the path (the
planner's IK seeds; and ``--ik-seeds`` further random seeds, which explore the arm's
redundancy, the box's rotation about its normal included), and the largest joint speed over
its limit in P2, P3 and P4 at the region's first point (the structured search's first try).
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
    ThrowSpread3D,
    arm_planner_params,
    nominal_release_velocity,
)
from systems.catching.arm_planner import (
    ARM_SOLVE_TIME_MODEL,
    _Path,
    _Problem,
    _Start,
    arm_model,
    catch_uncertainty,
    choose_catch,
    least_capacity,
    p3_region,
    plan_arm_catch,
)
from systems.catching.ballistic3d import GRAVITY, Estimate3D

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


def _margin(model, q, t_c, path) -> tuple[float, np.ndarray]:
    """(C / C_min - 1, e) at catch time t_c for the catch posture q (module docstring)."""
    _, v = path.at(t_c)
    e = v / np.linalg.norm(v)
    need = least_capacity(float(np.linalg.norm(v)), float(GRAVITY @ e), PARAMS) / (1.0 - 2.0 * PARAMS.margin)
    return model.speed_capacity(q, e) / need - 1.0, e


def margin_map(n: int, ik_seeds: int, lead: float) -> dict:
    """The ``--margin-map`` table (module docstring), printed; returns its summary counts."""
    model = arm_model(PARAMS.box)
    sp, sv = NOMINAL_PLAN_SIGMAS
    cov = np.diag([sp * sp] * 3 + [sv * sv] * 3)
    q0 = np.array(REST)
    rng = np.random.default_rng(0)
    lo, hi = model.q_lower, model.q_upper
    extra = [lo + (hi - lo) * rng.uniform(0.1, 0.9, 7) for _ in range(ik_seeds)]
    seeds = [q0, *[np.asarray(q) for q in PARAMS.catch_seeds]]
    outcome: dict[str, int] = {}
    print("seed  cold plan    t_c    margin at t_c  best (planner seeds / +random)  "
          "peak |qdot|/limit P2 P3 P4 (first region point)")
    for k in range(n):
        p, v = ThrowSpread3D().release(k)
        est = Estimate3D(0.0, np.concatenate([p, v]), cov, True)
        plan = plan_arm_catch(est, (lead, q0, np.zeros(7), np.zeros(7)), PARAMS)
        outcome[plan.failure or "ok"] = outcome.get(plan.failure or "ok", 0) + 1
        path = _Path(est.x_ref, est.t_ref)
        at_plan = _margin(model, plan.q_catch, plan.t_catch, path)[0] if np.isfinite(plan.t_catch) else np.nan
        best_s, best_any = -np.inf, -np.inf
        p0, v0 = path.at(lead)
        g = -GRAVITY[2]
        t_low = lead + (v0[2] + np.sqrt(v0[2] ** 2 + 2 * g * (p0[2] - PARAMS.min_height))) / g
        for t_c in np.linspace(lead + PARAMS.min_approach, t_low, PARAMS.candidates):
            pb, vb = path.at(t_c)
            e = vb / np.linalg.norm(vb)
            P = pb + PARAMS.h0 * e
            if not model.within_reach(P, -e):
                continue
            for i, s in enumerate(seeds + extra):
                q, ok = model.inverse_kinematics(P, -e, s)
                if ok:
                    m = _margin(model, q, t_c, path)[0]
                    best_any = max(best_any, m)
                    if i < len(seeds):
                        best_s = max(best_s, m)
        peaks = "  -    -    -"
        cands = choose_catch(est, lead, q0, PARAMS, model)
        if cands:
            t_c, q_c = cands[0]
            _, ss, svv = catch_uncertainty(est, t_c)
            prob = _Problem(model, PARAMS, path, _Start(lead, q0, np.zeros(7), np.zeros(7)), t_c, q_c, ss, svv)
            _, vc = path.at(t_c)
            e = vc / np.linalg.norm(vc)
            rows = p3_region(prob.nu_O, float(GRAVITY @ e), (1 - 2 * PARAMS.margin) * model.speed_capacity(q_c, e),
                             PARAMS, sigma_s=ss, sigma_v=svv)
            if rows.size:
                r = rows[0]
                m3 = prob.p3(*r[:3])
                v2 = prob.p2_states(m3, np.linspace(0.0, t_c - lead, PARAMS.phase_samples))[1].T
                m4 = prob.p4(m3, prob.p4_durations(m3)[0])
                v4 = np.vstack([m4["v"], prob.phase_samples(m4["settle"], PARAMS.p4_settle)[2]])
                peaks = " ".join(f"{np.max(np.abs(x) / model.v_max):.2f}" for x in (v2, m3["v"], v4))
        print(f"{k:4d}  {plan.failure or 'ok':11s} {plan.t_catch:6.3f}  {at_plan:+13.3f}  {best_s:+12.3f} / {best_any:+.3f}"
              f"       {peaks}", flush=True)
    print("cold plans knowing the throw:", outcome)
    return outcome


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--replans", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--sigma", type=float, default=0.003)
    ap.add_argument("--lead", type=float, default=NOMINAL_PLAN_START)
    ap.add_argument("--margin-map", type=int, default=0, metavar="N",
                    help="map the human-like spread's seeds 0..N-1 instead (module docstring)")
    ap.add_argument("--ik-seeds", type=int, default=10, help="random IK seeds of --margin-map")
    ap.add_argument("--cold-spread", type=int, default=0, metavar="N",
                    help="also time the exact-throw cold plans of the spread's seeds 0..N-1 (module docstring)")
    add_out_argument(ap)
    args = ap.parse_args()
    if args.margin_map:
        margin_map(args.margin_map, args.ik_seeds, args.lead)
        return
    # the record's settings: the timing run's (the margin map writes no record)
    rec = Recorder("arm_catch_planner", {k: v for k, v in vars(args).items() if k not in ("margin_map", "ik_seeds")})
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
    spread = []
    for k in range(args.cold_spread):
        p, v = ThrowSpread3D().release(k)
        est = Estimate3D(0.0, np.concatenate([p, v]), cov, True)
        plan, c, w = _timed(lambda est=est: plan_arm_catch(est, start, PARAMS), args.repeats)
        spread.append((c, w, k, plan))
        rows.append((plan.gradient_evaluations, plan.value_evaluations, c))
        print(f"  cold, spread seed {k:2d}: {plan.failure or 'ok':11s} {plan.gradient_evaluations:2d} / "
              f"{plan.value_evaluations:2d} evaluations, CPU {1e3 * c:6.1f} ms  ({plan.status[:60]})")
    if spread:
        worst = max(spread, key=lambda x: x[0])
        print(f"cold plans of the spread (seeds 0-{args.cold_spread - 1}): {sum(p.success for *_, p in spread)} "
              f"succeed; CPU median {1e3 * float(np.median([x[0] for x in spread])):.0f} ms, largest "
              f"{1e3 * worst[0]:.0f} ms (seed {worst[2]}, {worst[3].gradient_evaluations} gradients; target <= 1 s "
              "for every cold plan)")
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
    if spread:
        worst = max(spread, key=lambda x: x[0])
        rec.add("cold_spread_cpu_max", 1e3 * worst[0], "ms", "the slowest exact-throw cold plan of the human-like "
                f"spread (seeds 0-{args.cold_spread - 1}), thread CPU", target="<= 1000 ms", wall_ms=1e3 * worst[1],
                seed=worst[2], gradient_evaluations=worst[3].gradient_evaluations,
                median_ms=1e3 * float(np.median([x[0] for x in spread])),
                succeeded=int(sum(p.success for *_, p in spread)), plans=len(spread))
    if ng.max() > 0 and coef[1] > 0:
        rec.add("model_per_gradient", 1e3 * coef[1], "ms", "CPU per gradient evaluation (least squares)",
                overhead_ms=1e3 * coef[0], per_value_ms=1e3 * coef[2])
    else:
        print("  (no solve of this run used gradients: the per-gradient cost is not fitted)")
    rec.write(args.out)


if __name__ == "__main__":
    main()
