"""Monte-Carlo success rates for the six experimental sets of Table III (Schill and Buss,
T-RO 2018), relative 1-D route: the Drake ``RelativeBouncingBall`` driven by a bounded random
relative acceleration, from initial relative states perturbed by the release uncertainty.

Sets (Table III): initial relative state x(0) = [h(0), nu(0)], box height h_max, and the P3
motion they were planned with: Example 1 (gamma* = 25 m/s^2, band +-5, t_f = 0.1 s) for a-d,
Example 3 (gamma* = 39.5 m/s^2, band +-10, t_f = 0.101 s) for e-f. After P3 the deceleration
phase P4 provides gamma in [4, 20] m/s^2 (Example 1).

Uncertainties (bounded, uniform; our choices, the paper bounds them but gives no numbers):
    U1  release angle +-0.5 deg and speed +-1 %: mapped to the initial relative state by the
        ballistic path (9)-(16): the perturbed ball's offset along the nominal flight direction
        at t = 0 changes h(0), its speed along it changes nu(0) (the end-effector motion is planned
        offline for the nominal throw and not re-planned).
    U2  gamma(t) = centre + band * s(t), s a random smooth signal in [-1, 1] (three sines of
        random frequency 20-200 Hz and phase), in P3 and in P4.
    U3  restitution rho in [0.25, 0.35] (0.35 of Table I is the largest expected); the cuboid
        (set f) in [0.25, 0.45] (its edge collisions are less predictable).
Success: after P3 (t >= t_f) the ball never rises above the box height h_max (h_max = 0: contact
is established within P3, goal (29)), simulated until the Zeno time or 0.6 s.

Trials run in parallel through any ``concurrent.futures.Executor`` (``ProcessPoolExecutor``, or
a cluster executor such as dask.distributed's ``Client.get_executor()``); the same seed gives the
same numbers regardless of the executor. The full-diagram route (two robots, ball contact) is
not implemented yet (``route="full"`` raises).
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from systems.catching.ballistic import BallisticPath
from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.robot import TABLE_I
from systems.simulation import make_simulator

MOTIONS = {"example1": dict(gamma=25.0, band=5.0, t_f=0.1), "example3": dict(gamma=39.5, band=10.0, t_f=0.101)}
SETS = {
    "a": dict(x0=(0.020, -0.46), h_max=0.0, motion="example1", rho=(0.25, 0.35)),
    "b": dict(x0=(0.035, -0.46), h_max=0.0, motion="example1", rho=(0.25, 0.35)),
    "c": dict(x0=(0.020, 0.00), h_max=0.0, motion="example1", rho=(0.25, 0.35)),
    "d": dict(x0=(0.035, -0.46), h_max=0.005, motion="example1", rho=(0.25, 0.35)),
    "e": dict(x0=(0.020, -0.68), h_max=0.0, motion="example3", rho=(0.25, 0.35)),
    "f": dict(x0=(0.020, -0.68), h_max=0.0, motion="example3", rho=(0.25, 0.45)),
}
PAPER_TABLE_III = {"a": 75, "b": 38, "c": 43, "d": 75, "e": 80, "f": 78}
P4_BAND = (4.0, 20.0)


@dataclass(frozen=True)
class Uncertainty:
    """Bounds of U1-U3 (see module docstring)."""

    release_angle_deg: float = 0.5
    release_speed_rel: float = 0.01


class RandomAcceleration(LeafSystem):
    """gamma(t) = centre + band s(t) in P3 (t < t_f) and in [4, 20] m/s^2 afterwards, with
    s(t) = sum of three sines (random frequency and phase), scaled into [-1, 1]."""

    def __init__(self, centre, band, t_f, freqs, phases):
        super().__init__()
        self.centre, self.band, self.t_f = float(centre), float(band), float(t_f)
        self.freqs, self.phases = np.asarray(freqs, float), np.asarray(phases, float)
        self.DeclareVectorOutputPort("gamma", 1, self._calc, prerequisites_of_calc={self.time_ticket()})

    def signal(self, t):
        return float(np.mean(np.sin(2 * np.pi * self.freqs * t + self.phases)))

    def _calc(self, context, output):
        t = context.get_time()
        s = self.signal(t)
        if t < self.t_f:
            output.SetAtIndex(0, self.centre + self.band * s)
        else:
            lo, hi = P4_BAND
            output.SetAtIndex(0, 0.5 * (lo + hi) + 0.5 * (hi - lo) * s)


def perturbed_initial_state(x0, d_alpha, d_speed_rel, path: BallisticPath | None = None):
    """U1 mapped to the initial relative state: the perturbed ball at t = 0 against the nominal
    one, projected on the nominal flight direction."""
    T = TABLE_I
    path = path or BallisticPath(u_r=T["u_r"], w_r=T["w_r"], nu_r=T["nu_r"], alpha_r=T["alpha_r"], t_r=T["t_r"])
    pert = BallisticPath(u_r=path.u_r, w_r=path.w_r, nu_r=path.nu_r * (1 + d_speed_rel),
                         alpha_r=path.alpha_r + d_alpha, t_r=path.t_r, g=path.g)
    p0, p1 = np.array(path.position(0.0)), np.array(pert.position(0.0))
    v0, v1 = np.array(path.velocity(0.0)), np.array(pert.velocity(0.0))
    e = v0 / np.linalg.norm(v0)
    return max(0.0, x0[0] - float((p1 - p0) @ e)), x0[1] - float((v1 - v0) @ e)


def _trial(args):
    """One relative-route trial (module-level so that process executors can pickle it)."""
    set_name, seed, unc = args
    spec = SETS[set_name]
    mot = MOTIONS[spec["motion"]]
    rng = np.random.default_rng(seed)
    d_alpha = np.radians(rng.uniform(-unc.release_angle_deg, unc.release_angle_deg))
    d_speed = rng.uniform(-unc.release_speed_rel, unc.release_speed_rel)
    rho = rng.uniform(*spec["rho"])
    freqs, phases = rng.uniform(20, 200, 3), rng.uniform(0, 2 * np.pi, 3)
    h0, nu0 = perturbed_initial_state(spec["x0"], d_alpha, d_speed)
    b = DiagramBuilder()
    ball = b.AddSystem(RelativeBouncingBall(rho))
    acc = b.AddSystem(RandomAcceleration(mot["gamma"], mot["band"], mot["t_f"], freqs, phases))
    b.Connect(acc.get_output_port(0), ball.get_input_port(0))
    sim = make_simulator(b.Build(), accuracy=1e-8, integrator="runge_kutta3", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    ball.set_relative_state(ctx, h0, nu0)
    sim.Initialize()
    sim.AdvanceTo(mot["t_f"])
    bctx = ball.GetMyContextFromRoot(ctx)
    # after P3: track the highest rebound until the Zeno time (or 0.6 s)
    h_peak = float(bctx.get_continuous_state_vector()[0])
    t = mot["t_f"]
    while t < 0.6 and ball.zeno_time(ctx) is None:
        t = min(0.6, t + 2e-3)
        sim.AdvanceTo(t)
        h_peak = max(h_peak, float(bctx.get_continuous_state_vector()[0]))
    z = ball.zeno_time(ctx)
    success = (h_peak <= spec["h_max"] + 1e-9) if spec["h_max"] > 0 else (z is not None and z <= mot["t_f"])
    return dict(set=set_name, seed=int(seed), success=bool(success), zeno_time=z, h0=h0, nu0=nu0, rho=rho,
                h_peak_after_tf=h_peak)


def run_success_rates(*, sets=("a", "b", "c", "d", "e", "f"), trials: int = 80, route: str = "relative",
                      seed: int = 0, executor=None, uncertainty: Uncertainty = Uncertainty(),
                      progress: bool = False) -> dict:
    """Success rates per set (Table III). Returns {set: dict(successes, trials, rate, paper,
    results)}; reproducible for a given seed (trial seeds are derived from it)."""
    if route == "full":
        raise NotImplementedError("the full-diagram route (two robots with ball contact) is not implemented yet")
    if route != "relative":
        raise ValueError(f"route = {route!r} is not one of ('relative', 'full')")
    unknown = [s for s in sets if s not in SETS]
    if unknown:
        raise ValueError(f"sets {unknown} are not among {sorted(SETS)}")
    if not isinstance(trials, (int, np.integer)) or trials < 1:
        raise ValueError(f"trials = {trials!r} must be a positive integer")
    seeds = np.random.SeedSequence(int(seed)).spawn(len(sets))
    jobs = []
    for name, ss in zip(sets, seeds):
        trial_seeds = ss.generate_state(int(trials))
        jobs += [(name, int(s), uncertainty) for s in trial_seeds]
    mapper = executor.map if executor is not None else map
    results = []
    for k, r in enumerate(mapper(_trial, jobs)):
        results.append(r)
        if progress:
            print(f"\rcatch Monte Carlo: {k + 1}/{len(jobs)} trials", end="", file=sys.stderr)
    if progress:
        print(file=sys.stderr)
    out = {}
    for name in sets:
        rs = [r for r in results if r["set"] == name]
        n_ok = sum(r["success"] for r in rs)
        out[name] = dict(successes=n_ok, trials=len(rs), rate=n_ok / len(rs), paper=PAPER_TABLE_III[name] / 80, results=rs)
    return out


def predicted_zeno_time(set_name: str, rho: float = 0.35) -> float:
    """Theorem 2's Z_max (27) at the set's nominal x(0) with its P3 acceleration band: the
    theory predicts success for Z_max < t_f (29)."""
    from systems.catching.zeno import zeno_time_max

    s, m = SETS[set_name], MOTIONS[SETS[set_name]["motion"]]
    return float(zeno_time_max(*s["x0"], rho, m["gamma"] - m["band"], m["gamma"] + m["band"]))


def table_iii_markdown(rates: dict) -> str:
    lines = ["| set | h(0) [m] | nu(0) [m/s] | h_max [m] | motion (t_f) | Z_max (27) [s] | project | paper |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in rates.items():
        s = SETS[name]
        m = MOTIONS[s["motion"]]
        lines.append(f"| {name} | {s['x0'][0]:.3f} | {s['x0'][1]:.2f} | {s['h_max']:.3f} | {s['motion']} ({m['t_f']} s) | "
                     f"{predicted_zeno_time(name):.3f} | {r['successes']}/{r['trials']} ({100 * r['rate']:.0f} %) | "
                     f"{PAPER_TABLE_III[name]}/80 ({100 * r['paper']:.0f} %) |")
    return "\n".join(lines) + "\n"
