"""Command-line interface: ``python -m diagrams <subcommand> --out DIR``.

Every subcommand writes plots (PNG) and data (``.npz``) into ``--out`` (created if needed),
never into the source tree.
"""
from __future__ import annotations

import argparse
import os

import numpy as np
import sys
import time
from pathlib import Path


def _dribble_1dof(args) -> None:
    from diagrams.dribbling.one_dof import FIG20_SCENARIO, plot_dribbling, simulate_dribbling_1dof

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    kw = dict(FIG20_SCENARIO)
    kw["duration"] = args.duration
    kw["force_noise_std"] = args.noise
    kw["seed"] = args.seed
    t0 = time.perf_counter()
    res = simulate_dribbling_1dof(**kw)
    wall = time.perf_counter() - t0
    res.save(out / "fig20_dribbling_1dof.npz")
    plot_dribbling(res, out / "fig20_dribbling_1dof.png")
    if args.html:
        from diagrams.dribbling.replay import dribbling_1dof_replay

        html = dribbling_1dof_replay(res, out / "dribbling_1dof_replay.html")
        print(f"  wrote replay {html}")
    after = res.t > res.contact_end_times[0] if res.contact_end_times.size else res.t > 0
    print(f"dribble-1dof: {args.duration:g} s simulated in {wall:.2f} s "
          f"({args.duration / wall:.1f}x real time); {res.n_floor_impacts} floor impacts, "
          f"{res.contact_start_times.size} hand contacts, came to rest: {res.came_to_rest}")
    if after.any():
        import numpy as np

        print(f"  observer after the first contact: max |z error| = {np.max(np.abs(res.z_hat - res.z_ball)[after]):.2e} m, "
              f"median |zdot error| = {np.median(np.abs(res.zdot_hat - res.zdot_ball)[after]):.2e} m/s")
    print(f"  wrote {out / 'fig20_dribbling_1dof.png'} and .npz")


def _dribble_cycle(args) -> None:
    from diagrams.dribbling import figures as F

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    r11 = F.fig11_13_14(out)
    cycles = dict(r11["cycles"])
    missing = [K for K in F.TABLE_I_STIFFNESSES if float(K) not in cycles]
    if missing:
        cycles.update(F.simulated_cycles(missing))
    r15 = F.fig15_16_table1(out, n_grid=args.grid, fig11_cycles=cycles)
    F.fig17(out)
    F.fig19(out)
    F.stability_route_comparison(out)
    if args.poincare_grid:
        summary = F.stability_map_comparison(out, n=args.poincare_grid)
        print("route comparison:", summary)
    print(r15["markdown"])
    print(f"Fig. 14: peak power minimised at K_H = {r11['K_H_opt']:.0f} N/m on the grid")
    print(f"wrote figures 11, 13-17, 19, stability_routes and table_I.md into {out}")


def _esp_gains(args) -> None:
    from diagrams.esp import figures as F

    r = F.fig5_6_gains(args.out)
    for name in ("esp", "fl"):
        print(f"{name} gain ranges over M in [0.01, 1.1], K in [40, 900]:",
              ", ".join(f"k{i + 1} [{lo:.3g}, {hi:.3g}]" for i, (lo, hi) in enumerate(r["ranges"][name])))
    print(f"wrote fig05_gains.png, fig06_gain_cuts.png into {args.out}")


def _esp_impact(args) -> None:
    from diagrams.esp import figures as F

    r = F.fig12_13_impact(args.out, stiffnesses=args.stiffness, duration=args.duration)
    print(r["table"])
    print(f"wrote fig12_impact.png, fig13_local_stiffness.png, impact_*.npz into {args.out}")


def _esp_tracking(args) -> None:
    from diagrams.esp import figures as F

    r = F.fig14_15_tracking(args.out, stiffness=args.stiffness)
    for c, res in r["tracking"].items():
        rf, rd = r["tracking_friction"][c], r["disturbance"][c]
        print(f"{c}: tracking max error {max(res.metadata['max_error_deg']):.3f} deg (ideal), "
              f"{max(rf.metadata['max_error_deg']):.3f} deg (unmodelled friction); "
              f"push rejected into +-1 deg after {rd.settle_time:.3f} s")
    q = F.quasi_rigid_limit(args.out)
    print("quasi-rigid limit, max |u_ESP - u_PD+| [Nm] for K =", q["K"].tolist(), ":", np.round(q["max_difference"], 5).tolist())
    print(f"wrote fig14_tracking.png, fig15_disturbance.png, quasi_rigid_limit.png into {args.out}")


def _catch_theory(args) -> None:
    from diagrams.catching import figures as C

    z7 = C.fig7(args.out)
    r8, r15, r11 = C.fig8(args.out), C.fig15(args.out), C.fig11(args.out)
    print(f"Example 1 (Fig. 7): Zeno time {z7['unstable']:.3f} s for the most unstable pattern (paper 0.34 s), "
          f"{z7['sine']:.3f} s for the noisy sine")
    print(f"Fig. 8: max Z_max in the subspace {r8['max_Z']:.3f} s; Fig. 15 (Example 3 bounds): {r15['max_Z']:.3f} s "
          f"(paper: 0.28 s -> 0.22 s); Corollary 2 x2_rob = {r8['v_rob']:.3f} / {r15['v_rob']:.3f} m/s")
    print(f"Fig. 11: {100 * r11['zero_fraction']:.0f} % of the grid is in contact at t_f")
    r9 = C.fig9(args.out)
    print("Example 2 (Fig. 9), gamma before the first impact [m/s^2] (gamma* = 25): " + ", ".join(
        f"({s}) {lo:.1f}..{hi:.1f}" for s, (lo, hi) in ((s, r["gamma_range_before_impact"]) for s, r in r9.items())))
    print(f"wrote fig07, fig08, fig09, fig11, fig15 into {args.out}")


def _catch_plan(args) -> None:
    from diagrams.catching import figures as C

    r = C.fig13_14_plan(args.out)
    print(f"P3 plan (Example 3): {r['status']}; kappa gamma_min t_f = {r['objective']:.3f} (paper 0.12), "
          f"gamma* = {r['gamma']:.2f} m/s^2 (paper 39.5), t_f = {r['t_f']:.3f} s (paper 0.101), "
          f"p = {np.round(r['p'], 4).tolist()} (paper [0.013, 0.003, -0.57, 0.055])")
    print("standard kinematics, largest limit excess:", {k: round(v, 2) for k, v in r["sk_excess"].items() if v > 0})
    print(f"wrote fig13_torques.png, fig14_virtual_joint.png into {args.out}")


def _throw_and_catch(args) -> None:
    from diagrams.catching.figures import plot_throw_and_catch
    from diagrams.catching.throw_and_catch import run_throw_and_catch

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    r = run_throw_and_catch(calibrate=not args.no_calibration)
    plot_throw_and_catch(r, out / "fig17_throw_and_catch.png")
    np.savez(out / "throw_and_catch.npz", t=r.t, ball_uw=r.ball_uw, catcher_q=r.catcher_q,
             catcher_q_desired=r.catcher_q_desired, thrower_q=r.thrower_q, thrower_q_desired=r.thrower_q_desired,
             catcher_tau=r.catcher_tau, thrower_tau=r.thrower_tau)
    p3 = r.plan.p3
    print(f"throw-and-catch: success {r.success}; ball at {np.round(1e3 * r.ball_in_box, 1).tolist()} mm in the box "
          f"frame; P3 t_f = {p3.t_f:.3f} s, gamma* = {p3.gamma:.1f} m/s^2; "
          f"{r.plan.t_end - r.plan.t_start:.2f} s simulated at {r.real_time_factor:.2f}x real time")
    print(f"wrote fig17_throw_and_catch.png and throw_and_catch.npz into {out}")


def _catch_monte_carlo(args) -> None:
    from concurrent.futures import ProcessPoolExecutor
    from pathlib import Path

    from diagrams.catching.monte_carlo import run_success_rates, table_iii_markdown

    with ProcessPoolExecutor(args.workers) as ex:
        rates = run_success_rates(trials=args.trials, seed=args.seed, executor=ex, route=args.route, progress=True)
    md = table_iii_markdown(rates)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    from diagrams.catching.figures import fig19

    fig19(out, rates, route=args.route)
    (out / f"table_III_{args.route}.md").write_text(md)
    np.savez(out / f"table_III_{args.route}.npz", **{k: np.array([r["success"] for r in v["results"]]) for k, v in rates.items()})
    print(md)
    print(f"wrote table_III_{args.route}.md / .npz into {out}")


def _dribble_arm(args) -> None:
    from diagrams.dribbling import arm as D
    from diagrams.dribbling.observer_study import Q01, Q02, plot_observer_study, run_observer_study

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    cases = {"planar", "arm", "tracking", "observer"} if args.case == "all" else {args.case}
    if "observer" in cases:
        results = {}
        for qname, q0 in (("q01", Q01), ("q02", Q02)):
            for comp in (False, True):
                results[(qname, comp)] = run_observer_study(q0=q0, k_O=50.0, compensate=comp)
        plot_observer_study(list(results.values()), out / "fig22_23_observer_study.png")
        for key, res in results.items():
            sm = res.summary()
            print(f"observer study {key[0]}, tau_ext compensation {key[1]}: peak accel. error axes 1-4 "
                  f"{np.round(sm['peak_acc_error'][:4], 2).tolist()} rad/s^2, settled peak force error "
                  f"{np.round(sm['settled_peak_force_error'], 2).tolist()} N")
    if "planar" in cases:
        r = D.simulate_dribbling_planar(duration=args.duration)
        D.plot_dribbling(r, out / "fig32_planar.png", title="Fig. 32: planar case, hand as ideal source")
        r.save(out / "fig32_planar.npz")
        print(f"planar (Fig. 32): ball lost {r.ball_lost}; observer {D.observer_errors(r)}; "
              f"{r.meta['simulated']:.1f} s in {r.wall_time:.1f} s")
        if args.html:
            from diagrams.dribbling.replay import dribbling_arm_replay

            print(f"  wrote replay {dribbling_arm_replay(r, out / 'dribbling_planar_replay.html')}")
    if "arm" in cases:
        html = out / "dribbling_arm_replay.html" if args.html else None
        r = D.simulate_dribbling_arm(duration=args.duration, seed=args.seed, html=html)
        D.plot_dribbling(r, out / "fig33_34_arm.png", title="Figs. 33-34: flexible-joint LWR, impedance control",
                         forces=True)
        r.save(out / "fig33_34_arm.npz")
        F = np.abs(r.contact_wrench[:, 0])
        print(f"arm (Figs. 33-34): ball lost {r.ball_lost} at {r.t[-1]:.2f} s; max contact force "
              f"{F.max():.1f} N (after 2 s: {F[r.t > 2].max() if (r.t > 2).any() else float('nan'):.1f} N; "
              f"paper ~20 N along x of EE); observer {D.observer_errors(r)}; "
              f"{r.meta['simulated']:.1f} s in {r.wall_time:.1f} s")
    if "tracking" in cases:
        sp = [(0.0, 0.0, 0.6), (4.0, np.radians(45.0), 0.67)]
        r = D.simulate_dribbling_planar(duration=max(args.duration, 14.0), setpoints=sp)
        D.plot_dribbling(r, out / "fig35_tracking.png",
                         title="Fig. 35: set-point change 45 deg / 7 cm (hand as ideal source)")
        r.save(out / "fig35_tracking.npz")
        cyl = r.ball_cylindrical[r.t > r.t[-1] - 2.0]
        print(f"tracking (Fig. 35, ideal hand): ball lost {r.ball_lost}; last 2 s phi_B "
              f"{np.degrees(cyl[:, 0]).mean():.1f} deg (set 45), d_B {cyl[:, 1].mean():.3f} m (set 0.67)")
    print(f"wrote {sorted(p.name for p in out.iterdir())} into {out}")


def _demo(args) -> None:
    out = Path(args.out)
    ns = argparse.Namespace(out=str(out / "dribbling_1dof"), duration=6.0, noise=0.0, seed=0, html=True)
    _dribble_1dof(ns)
    ns = argparse.Namespace(out=str(out / "dribbling_cycle"), grid=args.grid, poincare_grid=0)
    _dribble_cycle(ns)
    _esp_gains(argparse.Namespace(out=str(out / "esp")))
    _esp_impact(argparse.Namespace(out=str(out / "esp"), stiffness=["medium"], duration=1.5))
    _catch_theory(argparse.Namespace(out=str(out / "catching")))
    _throw_and_catch(argparse.Namespace(out=str(out / "catching"), no_calibration=False))
    _dribble_arm(argparse.Namespace(out=str(out / "dribbling_arm"), case="planar", duration=6.0, seed=0, html=False))
    _dribble_arm(argparse.Namespace(out=str(out / "dribbling_arm"), case="observer", duration=6.0, seed=0, html=False))


def main(argv=None) -> int:
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = argparse.ArgumentParser(prog="python -m diagrams",
                                     description="Compliant dynamic manipulation: scenarios and paper figures.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("dribble-1dof", help="1-DoF dribbling with the force-only observer (Fig. 20)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--duration", type=float, default=6.0, help="simulated time [s]")
    p.add_argument("--noise", type=float, default=0.0, help="force-sensor noise std [N]")
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    p.add_argument("--html", action="store_true", help="also write a Meshcat HTML replay")
    p.set_defaults(func=_dribble_1dof)

    p = sub.add_parser("dribble-cycle", help="cycle analysis: Figs. 11, 13-17, 19 and Table I")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--grid", type=int, default=120, help="points per axis of the (A, T) maps")
    p.add_argument("--poincare-grid", type=int, default=0,
                   help="points per axis of a Poincare-route map compared with the analytic routes "
                        "(0: skip; each point takes about 1.6 s)")
    p.set_defaults(func=_dribble_cycle)

    p = sub.add_parser("esp-gains", help="ESP vs feedback-linearisation gain analysis (Figs. 5-6)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_esp_gains)

    p = sub.add_parser("esp-impact", help="impact experiment, ESP / ESP+ / Tomei PD (Figs. 12-13)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--stiffness", nargs="+", default=["soft", "medium", "stiff"],
                   choices=["soft", "medium", "stiff"], help="stiffness settings")
    p.add_argument("--duration", type=float, default=2.0, help="simulated time [s]")
    p.set_defaults(func=_esp_impact)

    p = sub.add_parser("esp-tracking", help="tracking, push while moving, quasi-rigid limit (Figs. 14-15)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--stiffness", default="medium", choices=["soft", "medium", "stiff"])
    p.set_defaults(func=_esp_tracking)

    p = sub.add_parser("catch-theory", help="catching theory: Examples 1-2 and Figs. 7, 8, 9, 11, 15")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_catch_theory)

    p = sub.add_parser("throw-and-catch", help="two robots, ball contact: throw, flight and catch (Fig. 17)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--no-calibration", action="store_true",
                   help="plan the catch for the nominal Table I path instead of the measured throw")
    p.set_defaults(func=_throw_and_catch)

    p = sub.add_parser("catch-plan", help="P3 motion planning, Example 3 (Figs. 13-14)")
    p.add_argument("--out", required=True, help="output folder")
    p.set_defaults(func=_catch_plan)

    p = sub.add_parser("catch-monte-carlo", help="Table III success rates (relative 1-D or full-diagram route)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--trials", type=int, default=80, help="trials per set (full route: about 2 s each)")
    p.add_argument("--route", default="relative", choices=["relative", "full"])
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--workers", type=int, default=2, help="worker processes")
    p.set_defaults(func=_catch_monte_carlo)

    p = sub.add_parser("dribble-arm", help="6-DoF dribbling: planar (Fig. 32), LWR arm (Figs. 33-34), "
                                            "tracking (Fig. 35), observer study (Figs. 22-23)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--case", default="all", choices=["all", "planar", "arm", "tracking", "observer"])
    p.add_argument("--duration", type=float, default=8.0, help="simulated time of each run [s]")
    p.add_argument("--seed", type=int, default=0, help="sensor-noise seed")
    p.add_argument("--html", action="store_true", help="also write Meshcat HTML replays")
    p.set_defaults(func=_dribble_arm)
    p = sub.add_parser("demo", help="the main demo: dribbling (1-DoF, cycle analysis, 6-DoF planar, observer study), ESP (gains, impact), catching theory, throw-and-catch")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--grid", type=int, default=100, help="points per axis of the (A, T) maps")
    p.set_defaults(func=_demo)

    args = parser.parse_args(argv)
    if getattr(args, "grid", 10) < 10:
        parser.error(f"--grid = {args.grid} must be >= 10")
    if getattr(args, "duration", 1.0) <= 0:
        parser.error(f"--duration = {args.duration} must be > 0")
    args.func(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
