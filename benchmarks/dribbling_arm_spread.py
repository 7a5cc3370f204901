"""The spread of the 6-DoF arm dribbling run under tiny perturbations (issue 12, item 3).

A closed loop amplifies round-off, so a faster implementation of the same models cannot be
checked sample by sample: after a few seconds two runs that differ at 1e-15 are different
trajectories of the same dynamics. What must stay are the statistics. This script runs
``simulate_dribbling_arm`` for ``--duration`` seconds (30 s) in variants:

* ``nom``: the defaults;
* ``dz``, ``dy``: the ball's initial height / lateral position moved by 1e-9 m;
* ``acc``: integrator accuracy 1e-5 instead of 1e-4;

saves each run's logs (``--save DIR``, ``RUN.npz``), computes the per-cycle metrics
(``diagrams.dribbling.arm.cycle_metrics`` after 3 s: apex, peak force, d_B, phi_B) and prints,
per variant, whether the ball was kept and the metrics' mean and standard deviation over the
cycles. The spread is the largest distance of a perturbed variant's mean from the nominal mean.

With ``--reference DIR`` (the saved runs of another version, e.g. the code before a change) it
prints the reference's spread and the acceptance test of issue 12: |this nominal mean -
reference nominal mean| <= reference spread, metric by metric; and each perturbed variant
against the reference's same variant, in units of the larger of the two versions' spreads.

Writes each variant's real-time factor (its kept flag, steps and metric means in the details; the
spread in the nominal run's) to ``--out``/dribbling_arm_spread.json (``benchmarks/record.py``).

Run: ``python benchmarks/dribbling_arm_spread.py [--save DIR] [--reference DIR] [--workers 2] [--out DIR]``.
"""
from __future__ import annotations

import argparse
import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from record import RTF, Recorder, add_out_argument

os.environ.setdefault("MPLBACKEND", "Agg")

VARIANTS = {"nom": {}, "dz": {"ball_start": (0.0, 0.65, 0.45 + 1e-9)},
            "dy": {"ball_start": (0.0, 0.65 + 1e-9, 0.45)}, "acc": {"accuracy": 1e-5}}
FIELDS = ("t", "ball_position", "contact_wrench", "contact_flags")


def run_variant(name: str, duration: float, save: str | None) -> dict:
    from diagrams.dribbling.arm import SIMULATOR_CONFIG, simulate_dribbling_arm

    variant = dict(VARIANTS[name])
    if "accuracy" in variant:
        variant["simulator_config"] = dataclasses.replace(SIMULATOR_CONFIG, accuracy=variant.pop("accuracy"))
    r = simulate_dribbling_arm(duration=duration, **variant)
    logs = {f: getattr(r, f) for f in FIELDS}
    if save:
        Path(save).mkdir(parents=True, exist_ok=True)
        np.savez(Path(save) / f"{name}.npz", ball_lost=r.ball_lost, wall_time=r.wall_time, steps=r.meta["steps"], **logs)
    return dict(logs, ball_lost=r.ball_lost, wall_time=r.wall_time, steps=r.meta["steps"])


def load(directory) -> dict:
    out = {}
    for name in VARIANTS:
        path = Path(directory) / f"{name}.npz"
        if path.exists():
            d = np.load(path)
            out[name] = {k: d[k] for k in d.files}
    return out


def summary(runs: dict) -> dict:
    """{variant: {metric: (mean, std, cycles)}} and the kept flags."""
    from diagrams.dribbling.arm import CYCLE_METRICS, cycle_metrics

    out = {}
    for name, logs in runs.items():
        m = cycle_metrics(SimpleNamespace(**{f: logs[f] for f in FIELDS}))
        out[name] = {k: (float(np.mean(m[k])), float(np.std(m[k])), int(m[k].size)) for k in CYCLE_METRICS}
        out[name]["kept"] = not bool(logs["ball_lost"])
    return out


def spread(stats: dict) -> dict:
    from diagrams.dribbling.arm import CYCLE_METRICS

    return {k: max(abs(stats[v][k][0] - stats["nom"][k][0]) for v in stats if v != "nom") for k in CYCLE_METRICS}


def print_table(title: str, stats: dict) -> None:
    from diagrams.dribbling.arm import CYCLE_METRICS

    print(f"{title}: mean (std) over cycles after 3 s")
    print("| run | kept | cycles | " + " | ".join(CYCLE_METRICS) + " |")
    for name, s in stats.items():
        cells = " | ".join(f"{s[k][0]:.5g} ({s[k][1]:.2g})" for k in CYCLE_METRICS)
        print(f"| {name} | {s['kept']} | {s['apex'][2]} | {cells} |")


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    parser.add_argument("--save", default=None)
    parser.add_argument("--reference", default=None)
    parser.add_argument("--workers", type=int, default=1)
    add_out_argument(parser)
    args = parser.parse_args()
    rec = Recorder("dribbling_arm_spread", vars(args))
    names = [v for v in args.variants.split(",") if v]
    for v in names:
        if v not in VARIANTS:
            raise SystemExit(f"--variants: unknown variant {v!r}; valid: {', '.join(VARIANTS)}")
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        results = dict(zip(names, pool.map(run_variant, names, [args.duration] * len(names), [args.save] * len(names))))
    for name, r in results.items():
        print(f"{name}: kept {not r['ball_lost']}, {r['t'][-1]:.1f} s simulated in {r['wall_time']:.1f} s "
              f"({r['t'][-1] / r['wall_time']:.2f}x), {r['steps']} steps")
    stats = summary(results)
    print_table("this version", stats)
    if "nom" in stats and len(stats) > 1:
        print("spread (largest |perturbed mean - nominal mean|): "
              + ", ".join(f"{k} {v:.3g}" for k, v in spread(stats).items()))
    what = {"nom": "nominal", "dz": "ball's initial height +1e-9 m", "dy": "ball's lateral position +1e-9 m",
            "acc": "integrator accuracy 1e-5"}
    for name, r in results.items():
        extra = {f"mean_{k}": v[0] for k, v in stats[name].items() if k != "kept"}
        if name == "nom" and len(stats) > 1:
            extra.update({f"spread_{k}": v for k, v in spread(stats).items()})
        rec.add(f"{name}_rtf", float(r["t"][-1]) / r["wall_time"], RTF,
                f"6-DoF arm dribbling, {what[name]}, {float(r['t'][-1]):g} s", kept=stats[name]["kept"],
                steps=int(r["steps"]), cycles=stats[name]["apex"][2], simulated_s=float(r["t"][-1]), **extra)
    rec.write(args.out)
    if args.reference:
        ref = summary(load(args.reference))
        print_table(f"reference {args.reference}", ref)
        S = spread(ref)
        print("reference spread: " + ", ".join(f"{k} {v:.3g}" for k, v in S.items()))
        d = {k: abs(stats["nom"][k][0] - ref["nom"][k][0]) for k in S}
        ok = all(d[k] <= S[k] for k in S) and stats["nom"]["kept"]
        print("acceptance, this nominal run vs the reference nominal run: "
              + ", ".join(f"{k} {d[k]:.3g} ({d[k] / S[k]:.2f} of the spread)" for k in S)
              + f" -> {'within the spread' if ok else 'OUTSIDE the spread'}")
        both = {k: max(S[k], spread(stats)[k]) if len(stats) > 1 else S[k] for k in S}
        for name in stats:
            if name != "nom" and name in ref:
                d = {k: abs(stats[name][k][0] - ref[name][k][0]) for k in S}
                print(f"same perturbation {name}, this vs the reference (in units of the larger spread): "
                      + ", ".join(f"{k} {d[k] / both[k]:.2f}" for k in S))

if __name__ == "__main__":
    main()
