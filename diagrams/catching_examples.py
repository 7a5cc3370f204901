"""Theory examples of Schill and Buss (T-RO 2018): Example 1 (Fig. 7), the maximal-Zeno-time
contours of Fig. 8 and Fig. 15, and the rebound-bound contours of Fig. 11. Each function
writes PNG/NPZ files into ``out`` and returns its data.

Conventions of the figures: relative initial state x(0) = [x1(0), x2(0)] = [h, nu] on a grid
x1 in [0, 30] mm, x2 in [-1.5, 1.5] m/s. The paper does not state its axes; with this range
the maximal Zeno time in the depicted subspace is 0.289 s for Fig. 8 and 0.214 s for Fig. 15,
matching the paper's "from 0.28 s to 0.22 s" (a narrower x2 range, e.g. [-1.5, 0.5], gives
0.18 and 0.15 s). Restitution
rho = 0.35; Example 1 bounds gamma in [20, 30] m/s^2 during P3 (t_f = 0.1 s), Example 3 bounds
[29.5, 49.5] m/s^2 (gamma* = 39.5 +- 2 Delta gamma) with t_f = 0.101 s.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.zeno import lyapunov, most_unstable_flow, rebound_bound, robust_initial_velocity, zeno_time_max
from systems.simulation import make_simulator

RHO = 0.35
X1_RANGE = (0.0, 0.03)
X2_RANGE = (-1.5, 1.5)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class AccelerationPattern(LeafSystem):
    """gamma(t): the most unstable pattern p(nu) or a fast sine between time-dependent bounds
    ``bounds(t) -> (gamma_min, gamma_max)``; input the relative state, output gamma."""

    def __init__(self, bounds, kind: str = "unstable", freq: float = 150.0):
        super().__init__()
        if kind not in ("unstable", "sine"):
            raise ValueError(f"kind = {kind!r} is not one of ('unstable', 'sine')")
        self.bounds, self.kind, self.freq = bounds, kind, float(freq)
        self._x = self.DeclareVectorInputPort("relative_state", 2)
        self.DeclareVectorOutputPort("gamma", 1, self._calc)

    def _calc(self, context, output):
        lo, hi = self.bounds(context.get_time())
        if self.kind == "unstable":
            output.SetAtIndex(0, hi if self._x.Eval(context)[1] <= 0 else lo)
        else:
            output.SetAtIndex(0, lo + (hi - lo) * 0.5 * (1 + np.sin(2 * np.pi * self.freq * context.get_time())))


def simulate_relative_ball(x0, rho, bounds, *, kind="unstable", duration=0.5, log_period=2e-4):
    """Simulate ``RelativeBouncingBall`` under ``AccelerationPattern``; returns a dict of arrays
    t, h, nu, gamma and the Zeno time."""
    b = DiagramBuilder()
    ball = b.AddSystem(RelativeBouncingBall(rho))
    pat = b.AddSystem(AccelerationPattern(bounds, kind))
    b.Connect(ball.get_output_port(0), pat.get_input_port(0))
    b.Connect(pat.get_output_port(0), ball.get_input_port(0))
    lx = LogVectorOutput(ball.get_output_port(0), b, log_period)
    lg = LogVectorOutput(pat.get_output_port(0), b, log_period)
    sim = make_simulator(b.Build(), accuracy=1e-10, integrator="runge_kutta5", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    ball.set_relative_state(ctx, *x0)
    sim.Initialize()
    sim.AdvanceTo(duration)
    X, G = lx.FindLog(ctx), lg.FindLog(ctx)
    return dict(t=X.sample_times(), h=X.data()[0], nu=X.data()[1], gamma=G.data()[0], zeno_time=ball.zeno_time(ctx))


def example1_bounds(t):
    """Example 1: gamma in [20, 30] in P3 (t < 0.1 s), [4, 20] in P4."""
    return (20.0, 30.0) if t < 0.1 else (4.0, 20.0)


def fig7(out, rho: float = RHO) -> dict:
    """Example 1 / Fig. 7: noisy (fast sine) and most unstable accelerations from x(0) = [0, 0.9];
    height with the Corollary-1 bounds, Lyapunov value (21) with the P3 and P4 bounds."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = {k: simulate_relative_ball((0.0, 0.9), rho, example1_bounds, kind=k, duration=0.5) for k in ("sine", "unstable")}
    # Corollary 1 with the conservative Example-1 bounds: [4, 30] in P3, [4, 20] in P4.
    fig, ax = plt.subplots(3, 1, figsize=(8, 8), sharex=True, layout="constrained")
    for k, style in (("sine", "-"), ("unstable", ":")):
        r = res[k]
        lo = np.where(r["t"] < 0.1, 4.0, 4.0)
        hi = np.where(r["t"] < 0.1, 30.0, 20.0)
        bound = np.array([rebound_bound(h, v, rho, a, b) for h, v, a, b in zip(r["h"], r["nu"], lo, hi)])
        V = np.array([lyapunov(h, v, rho, a, b) for h, v, a, b in zip(r["h"], r["nu"], lo, hi)])
        label = f"{k} (Zeno time {r['zeno_time']:.3f} s)" if r["zeno_time"] else k
        ax[0].plot(r["t"], 1e3 * r["h"], style, label=label)
        ax[0].plot(r["t"], 1e3 * np.minimum.accumulate(bound), "--", lw=0.8)
        ax[1].plot(r["t"], V, style)
        ax[2].plot(r["t"], r["gamma"], style, lw=0.6)
    ax[0].axhline(5.0, color="0.5", lw=0.8)
    ax[0].set_ylabel("h [mm]")
    ax[0].set_ylim(0, 40)
    ax[0].legend(fontsize=8)
    ax[1].set_ylabel("V (21)")
    ax[2].set_ylabel("gamma [m/s^2]")
    ax[2].set_xlabel("t [s]")
    fig.suptitle("Fig. 7: Example 1, x(0) = [0, 0.9], rho = 0.35 (dashed: Corollary 1 bound)")
    fig.savefig(out / "fig07_example1.png", dpi=110)
    plt.close(fig)
    np.savez(out / "fig07_example1.npz", **{f"{k}_{q}": v for k, r in res.items() for q, v in r.items() if isinstance(v, np.ndarray)})
    return {k: r["zeno_time"] for k, r in res.items()}


def _grid(n):
    x1 = np.linspace(*X1_RANGE, n)
    x2 = np.linspace(*X2_RANGE, n)
    return x1, x2, *np.meshgrid(x1, x2)


def zeno_contours(out, name: str, gmin: float, gmax: float, t_f: float, *, rho: float = RHO,
                  rho_trend: float = 0.2, n: int = 161, title: str = "") -> dict:
    """Contours of the maximal Zeno time (27) over x(0) (Figs. 8 and 15): solid Z_max = t_f, and
    the same contour for a smaller restitution (dash-dotted); marks Corollary 2's x2_rob."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x1, x2, X1, X2 = _grid(n)
    Z = np.asarray(zeno_time_max(X1, X2, rho, gmin, gmax))
    Zt = np.asarray(zeno_time_max(X1, X2, rho_trend, gmin, gmax))
    v_rob = float(robust_initial_velocity(rho, gmin, gmax, t_f))
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    cs = ax.contourf(X2, 1e3 * X1, Z, levels=20, cmap="viridis")
    fig.colorbar(cs, label="Z_max [s]")
    ax.contour(X2, 1e3 * X1, Z, [t_f], colors="w", linewidths=2)
    ax.contour(X2, 1e3 * X1, Zt, [t_f], colors="w", linestyles="-.", linewidths=1.2)
    ax.axvline(v_rob, color="r", ls=":", label=f"Corollary 2: x2_rob = {v_rob:.3f} m/s")
    ax.set_xlabel("x2(0) [m/s]")
    ax.set_ylabel("x1(0) [mm]")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title or f"Z_max, gamma in [{gmin:g}, {gmax:g}], rho = {rho}; solid Z_max = {t_f} s, dash-dot rho = {rho_trend}",
                 fontsize=9)
    fig.savefig(out / f"{name}.png", dpi=110)
    plt.close(fig)
    np.savez(out / f"{name}.npz", x1=x1, x2=x2, Z_max=Z, Z_max_trend=Zt, v_rob=v_rob)
    return dict(x1=x1, x2=x2, Z_max=Z, max_Z=float(Z.max()), v_rob=v_rob,
                admissible_fraction=float(np.mean(Z < t_f)))


def fig8(out, **kw) -> dict:
    return zeno_contours(out, "fig08_zeno_contours", 20.0, 30.0, 0.1,
                         title="Fig. 8: Z_max (27), gamma in [20, 30], rho = 0.35; solid: Z_max = 0.1 s", **kw)


def fig15(out, **kw) -> dict:
    return zeno_contours(out, "fig15_zeno_contours_example3", 29.5, 49.5, 0.101,
                         title="Fig. 15: Z_max (27), gamma in [29.5, 49.5], rho = 0.35; solid: Z_max = 0.101 s", **kw)


def fig11(out, rho: float = RHO, t_f: float = 0.1, n: int = 121) -> dict:
    """Fig. 11: maximal rebound height (24) at the end of P3 (t' = t_f) over x(0), with the state
    at t_f from the most unstable acceleration in [20, 30] m/s^2 (closed form); contours 0 mm
    (contact established in P3) and 5 mm."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    x1, x2, X1, X2 = _grid(n)
    hf, vf, _ = most_unstable_flow(X1, X2, t_f, rho, 20.0, 30.0)
    R = 1e3 * np.asarray(rebound_bound(hf, vf, rho, 20.0, 30.0))
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    cs = ax.contourf(X2, 1e3 * X1, np.minimum(R, 20.0), levels=20, cmap="magma")
    fig.colorbar(cs, label="rebound bound at t_f [mm] (clipped at 20)")
    ax.contour(X2, 1e3 * X1, R, [1e-6], colors="c", linewidths=2)
    ax.contour(X2, 1e3 * X1, R, [5.0], colors="c", linestyles="-.", linewidths=1.2)
    ax.set_xlabel("x2(0) [m/s]")
    ax.set_ylabel("x1(0) [mm]")
    ax.set_title("Fig. 11: rebound bound (24) at t_f = 0.1 s; solid: 0 mm, dash-dot: 5 mm", fontsize=9)
    fig.savefig(out / "fig11_rebound_contours.png", dpi=110)
    plt.close(fig)
    np.savez(out / "fig11_rebound_contours.npz", x1=x1, x2=x2, rebound_mm=R)
    return dict(x1=x1, x2=x2, rebound_mm=R, zero_fraction=float(np.mean(R <= 1e-6)))


def fig13_14_plan(out) -> dict:
    """Figs. 13-14: the Example 3 plan (P3): joint torques with the augmented kinematics against
    the standard kinematics (q3 = 0) at the same gamma, t_f, and the virtual joint q3(t)."""
    from systems.catching.planner import PAPER_EXAMPLE_3, plan_following_motion, standard_kinematics_violations
    from systems.catching.robot import TABLE_I

    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_following_motion()
    sk = standard_kinematics_violations(plan)
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True, layout="constrained")
    for i in range(2):
        ax[i].plot(plan.t, plan.tau[i], label="augmented kinematics (planned)")
        ax[i].plot(sk["t"], sk["tau"][i], "--", label="standard kinematics")
        lim = TABLE_I["tau_max"][i]
        ax[i].axhline(lim, color="r", lw=0.8)
        ax[i].axhline(-lim, color="r", lw=0.8)
        ax[i].set_ylabel(f"tau_{i + 1} [Nm]")
    ax[0].legend(fontsize=8)
    ax[1].set_xlabel("t [s]")
    fig.suptitle(f"Fig. 13: P3 torques (gamma* = {plan.gamma:.1f} m/s^2, t_f = {plan.t_f:.3f} s)")
    fig.savefig(out / "fig13_torques.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(1, 2, figsize=(11, 4), layout="constrained")
    ax[0].plot(plan.t, 1e3 * plan.q3)
    ax[0].set_xlabel("t [s]")
    ax[0].set_ylabel("q3 [mm]")
    ax[0].set_title("virtual prismatic joint (36)", fontsize=9)
    robot_l1 = TABLE_I["l1"]
    for k in range(0, plan.t.size, 7):
        q1, q2 = plan.q[:, k]
        elbow = robot_l1 * np.array([np.cos(q1), np.sin(q1)])
        tip = elbow + (TABLE_I["l2"] + plan.q3[k]) * np.array([np.cos(q1 + q2), np.sin(q1 + q2)])
        ax[1].plot([0, elbow[0], tip[0]], [0, elbow[1], tip[1]], "-o", ms=2, color=plt.cm.viridis(k / plan.t.size))
    ax[1].plot(plan.end_effector[1], plan.end_effector[2], "k--", lw=0.8, label="end-effector path (17)")
    ax[1].set_aspect("equal")
    ax[1].legend(fontsize=8)
    ax[1].set_title("Fig. 14: arm frames during P3", fontsize=9)
    fig.savefig(out / "fig14_virtual_joint.png", dpi=110)
    plt.close(fig)
    np.savez(out / "fig13_14_plan.npz", t=plan.t, q=plan.q, qdot=plan.qdot, tau=plan.tau, q3=plan.q3, p=plan.p,
             t_f=plan.t_f, gamma=plan.gamma, objective=plan.objective, tau_standard=sk["tau"])
    return dict(status=plan.status, success=plan.success, objective=plan.objective, gamma=plan.gamma, t_f=plan.t_f,
                p=plan.p, sk_excess=sk["excess"], paper=PAPER_EXAMPLE_3)


def fig19(out, rates: dict, route: str = "relative") -> Path:
    """Fig. 19: successful trials per set (project, ``route``) beside Table III."""
    from diagrams.catch_monte_carlo import PAPER_TABLE_III

    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = list(rates)
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.bar(x - 0.2, [100 * rates[n]["rate"] for n in names], 0.4, label=f"project ({'relative 1-D' if route == 'relative' else 'full-diagram'} route)")
    ax.bar(x + 0.2, [100 * PAPER_TABLE_III[n] / 80 for n in names], 0.4, label="paper (Table III, robot)")
    ax.set_xticks(x, [f"x_{n}(0)" for n in names])
    ax.set_ylabel("success [%]")
    ax.set_ylim(0, 105)
    ax.legend(fontsize=8)
    ax.set_title(f"Fig. 19: success rates ({rates[names[0]]['trials']} trials per set)", fontsize=9)
    path = out / ("fig19_success_rates.png" if route == "relative" else f"fig19_success_rates_{route}.png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---- Example 2 (Fig. 9): a cube above the accelerated end-effector --------------------------
#: Example 2 of the paper: constant gamma* = 25 m/s^2, object speed along the path nu_O = 3.5 m/s,
#: relative speed nu(0) = -0.3 m/s, perpendicular relative speed 1.4 m/s (a, b) or a spin of 20 /
#: 40 rad/s (c, d). Not stated, our choices: h(0) = 20 mm, path angle -37 deg at t = 0 (the Table I
#: catch), a 30 mm / 0.05 kg cube face-on to the surface, 0.1 s (the P3 of Example 1). Scenario
#: "0" (neither) is the reference.
EXAMPLE2 = dict(gamma=25.0, nu_O=3.5, nu0=-0.3, h0=0.02, alpha0=np.radians(-37.0), edge=0.03, mass=0.05, duration=0.1)
EXAMPLE2_SCENARIOS = {"0": dict(v_perp=0.0, omega=0.0), "a": dict(v_perp=1.4, omega=0.0), "b": dict(v_perp=-1.4, omega=0.0),
                      "c": dict(v_perp=0.0, omega=20.0), "d": dict(v_perp=0.0, omega=40.0)}


def _example2_path(nu_O, alpha0, t_r=-0.3, g=9.81):
    """The ballistic path whose state at t = 0 is (0, 0.5) m with speed nu_O at angle alpha0."""
    from systems.catching.ballistic import BallisticPath

    vx, vz0 = nu_O * np.cos(alpha0), nu_O * np.sin(alpha0)
    vz_r = vz0 - g * t_r
    return BallisticPath(u_r=vx * t_r, w_r=0.5 + vz0 * t_r - 0.5 * g * t_r**2, nu_r=float(np.hypot(vx, vz_r)),
                         alpha_r=float(np.arctan2(vz_r, vx)), t_r=t_r, g=g)


def example2(scenario: str, *, gamma_star: float | None = None, duration: float | None = None,
             time_step: float = 1e-4) -> dict:
    """Example 2 (Fig. 9) with MultibodyPlant contact: the end-effector (a plate on x-z-theta
    joints, implicit PD with stiff gains tracking the motion generator (17)-(18) for constant
    gamma*, surface normal -e_alpha) and a free cube, initially face-on and h(0) above it.

    Returns t, h(t) = min over the cube's vertices of n . (p_v - p_E), gamma(t) = -hddot (second
    differences at the plant step; impacts excluded as NaN while h < 0.1 mm), and the range of
    gamma in flight."""
    from pydrake.geometry import Box
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.math import SpatialVelocity
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.multibody.tree import PdControllerGains, PrismaticJoint, RevoluteJoint, SpatialInertia, UnitInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import ConstantVectorSource, TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from diagrams.throw_and_catch import BallContact, contact_properties
    from systems.catching.motion_generator import EndEffectorMotionGenerator

    if scenario not in EXAMPLE2_SCENARIOS:
        raise ValueError(f"scenario = {scenario!r} is not one of {sorted(EXAMPLE2_SCENARIOS)}")
    E = dict(EXAMPLE2)
    gamma_star = E["gamma"] if gamma_star is None else float(gamma_star)
    duration = E["duration"] if duration is None else float(duration)
    if not (duration > 0 and time_step > 0):
        raise ValueError(f"duration = {duration!r} and time_step = {time_step!r} must be > 0")
    sc = EXAMPLE2_SCENARIOS[scenario]
    a = E["edge"]
    path = _example2_path(E["nu_O"], E["alpha0"])

    # end-effector reference from the motion generator (17)-(18), r = a / 2 (face-on cube)
    b = DiagramBuilder()
    gen = b.AddSystem(EndEffectorMotionGenerator(path, (E["h0"], E["nu0"]), r=0.5 * a))
    src = b.AddSystem(ConstantVectorSource([gamma_star]))
    b.Connect(src.get_output_port(), gen.get_input_port(0))
    log = LogVectorOutput(gen.GetOutputPort("end_effector_kinematics"), b, time_step)
    sim = make_simulator(b.Build(), accuracy=1e-10, integrator="runge_kutta5", max_step_size=time_step)
    sim.AdvanceTo(duration + 2 * time_step)
    kin = log.FindLog(sim.get_context())
    tk, K = kin.sample_times(), kin.data()           # u_E, w_E, udot, wdot, alpha, gamma_E
    theta = K[4] + np.pi / 2                         # plate normal e_perp(theta) = -e_alpha
    theta_dot = np.gradient(theta, tk)
    desired = PiecewisePolynomial.FirstOrderHold(tk, np.vstack([K[0], K[1], theta, K[2], K[3], theta_dot]))

    contact = BallContact()
    b = DiagramBuilder()
    plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=time_step, contact_model="point",
                                                      discrete_contact_approximation="lagged"), b)
    inst = plant.AddModelInstance("end_effector")
    c1 = plant.AddRigidBody("carriage_x", inst, SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.02)))
    c2 = plant.AddRigidBody("carriage_z", inst, SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.02)))
    plate = plant.AddRigidBody("plate", inst, SpatialInertia(5.0, np.zeros(3), UnitInertia.SolidBox(0.3, 0.1, 0.01)))
    joints = [plant.AddJoint(PrismaticJoint("ee_x", plant.world_frame(), c1.body_frame(), [1, 0, 0])),
              plant.AddJoint(PrismaticJoint("ee_z", c1.body_frame(), c2.body_frame(), [0, 0, 1])),
              plant.AddJoint(RevoluteJoint("ee_theta", c2.body_frame(), plate.body_frame(), [0, -1, 0]))]
    for j in joints:
        plant.AddJointActuator(f"{j.name()}_motor", j).set_controller_gains(PdControllerGains(p=1e7, d=1.5e4))
    plant.RegisterCollisionGeometry(plate, RigidTransform([0, 0, -0.005]), Box(0.3, 0.1, 0.01), "plate",
                                    contact_properties(contact))
    cube_inst = plant.AddModelInstance("cube")
    cube = plant.AddRigidBody("cube", cube_inst, SpatialInertia(E["mass"], np.zeros(3), UnitInertia.SolidCube(a)))
    plant.RegisterCollisionGeometry(cube, RigidTransform(), Box(a, a, a), "cube", contact_properties(contact))
    plant.Finalize()
    # the implicit PD of a discrete plant drives q(t_n+1) towards the desired value read at t_n:
    # feed the reference one step ahead, or the plate lags by v h (0.25 mm here)
    ahead = PiecewisePolynomial.FirstOrderHold(tk - time_step, desired.vector_values(tk))
    ref = b.AddSystem(TrajectorySource(ahead))
    b.Connect(ref.get_output_port(), plant.get_desired_state_input_port(inst))
    # inverse-dynamics feed-forward (the bodies' centres of mass lie on the joint axes, so the
    # chain is decoupled): x slider moves 7 kg, z slider 6 kg against gravity, theta the plate
    I_plate = plate.default_rotational_inertia().CopyToFullMatrix3()[1, 1]
    acc = np.vstack([np.gradient(K[2], tk), np.gradient(K[3], tk), np.gradient(theta_dot, tk)])
    u_ff = np.vstack([7.0 * acc[0], 6.0 * (acc[1] + 9.81), I_plate * acc[2]])
    ff = b.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(tk, u_ff)))
    b.Connect(ff.get_output_port(), plant.get_actuation_input_port(inst))
    slog = LogVectorOutput(plant.get_state_output_port(), b, time_step)
    d = b.Build()
    sim = Simulator(d)
    ctx = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.SetPositions(ctx, inst, [K[0, 0], K[1, 0], theta[0]])
    plant.SetVelocities(ctx, inst, [K[2, 0], K[3, 0], theta_dot[0]])
    al = E["alpha0"]
    e_a, e_p = np.array([np.cos(al), 0, np.sin(al)]), np.array([-np.sin(al), 0, np.cos(al)])
    R0 = RotationMatrix.MakeYRotation(-theta[0])
    plant.SetFreeBodyPose(ctx, cube, RigidTransform(R0, np.array([path.position(0.0)[0], 0, path.position(0.0)[1]])))
    v0 = E["nu_O"] * e_a + sc["v_perp"] * e_p
    plant.SetFreeBodySpatialVelocity(ctx, cube, SpatialVelocity([0, -sc["omega"], 0], v0))
    sim.AdvanceTo(duration)
    st = slog.FindLog(sim.get_context())
    t, X = st.sample_times(), st.data()
    # state layout: positions [ee_x, ee_z, ee_theta, cube quaternion (4), cube xyz (3)], then velocities
    idx = plant.GetBodyByName("cube").floating_positions_start()
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * 0.5 * a
    h = np.empty(t.size)
    for k in range(t.size):
        from pydrake.common.eigen_geometry import Quaternion

        qw = X[idx:idx + 4, k]
        R = RotationMatrix(Quaternion(qw / np.linalg.norm(qw))).matrix()
        pv = X[idx + 4:idx + 7, k][:, None] + R @ corners.T
        th = X[2, k]
        n = np.array([-np.sin(th), 0, np.cos(th)])
        pE = np.array([X[0, k], 0, X[1, k]])
        h[k] = np.min(n @ (pv - pE[:, None]))
    gam = np.full(t.size, np.nan)
    dt = np.diff(t)
    gam[1:-1] = -(h[2:] - 2 * h[1:-1] + h[:-2]) / (dt[1:] * dt[:-1])
    contact_mask = h < 1e-4
    near = contact_mask | np.r_[contact_mask[1:], False] | np.r_[False, contact_mask[:-1]]
    near = near | np.r_[near[1:], False] | np.r_[False, near[:-1]]
    gam[near] = np.nan
    first = int(np.argmax(contact_mask)) if contact_mask.any() else t.size
    pre = gam[:first][np.isfinite(gam[:first])]
    flight = gam[np.isfinite(gam)]
    q_ref = np.hstack([desired.value(tt)[:3] for tt in t])
    return dict(scenario=scenario, t=t, h=h, gamma=gam, gamma_star=gamma_star, plate_q=X[:3], plate_q_desired=q_ref,
                first_impact=float(t[first]) if first < t.size else None,
                gamma_range_before_impact=(float(pre.min()), float(pre.max())) if pre.size else (np.nan, np.nan),
                gamma_range_in_flight=(float(flight.min()), float(flight.max())) if flight.size else (np.nan, np.nan))


def fig9(out, scenarios=("a", "b", "c", "d")) -> dict:
    """Fig. 9: relative acceleration gamma(t) (in flight) and distance h(t) for the Example 2
    scenarios, with the unperturbed reference "0" dashed."""
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    res = {s: example2(s) for s in ("0",) + tuple(scenarios)}
    fig, ax = plt.subplots(2, len(scenarios), figsize=(3.2 * len(scenarios), 5), sharex=True, squeeze=False)
    for j, s in enumerate(scenarios):
        r = res[s]
        ax[0, j].plot(res["0"]["t"], res["0"]["gamma"], color="0.5", lw=0.6, ls="--", label="reference (0)")
        ax[0, j].plot(r["t"], r["gamma"], lw=0.8)
        ax[0, j].axhspan(r["gamma_star"] - 5, r["gamma_star"] + 5, color="0.9", label="gamma* +- 5")
        ax[0, j].set_ylim(0, 60)
        ax[0, j].set_title(f"({s}) " + ("v_perp = %+.1f m/s" % EXAMPLE2_SCENARIOS[s]["v_perp"] if EXAMPLE2_SCENARIOS[s]["omega"] == 0
                                        else "omega = %g rad/s" % EXAMPLE2_SCENARIOS[s]["omega"]), fontsize=9)
        ax[1, j].plot(r["t"], 1e3 * r["h"], lw=0.8)
        ax[1, j].set_xlabel("t [s]")
    ax[0, 0].set_ylabel("gamma [m/s^2] (flight)")
    ax[1, 0].set_ylabel("h [mm]")
    ax[0, 0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "fig09_example2.png", dpi=110)
    plt.close(fig)
    return res
