"""Theory examples of Schill and Buss (T-RO 2018) as simulations: Example 1 (the relative
ball under the most unstable or a noisy acceleration, Fig. 7) and Example 2 (a cube above the
accelerated end-effector in a MultibodyPlant, Fig. 9). The figures are drawn by
``diagrams.catching.figures``.

Restitution rho = 0.35; Example 1 bounds gamma in [20, 30] m/s^2 during P3 (t_f = 0.1 s) and
[4, 20] m/s^2 in P4.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import PdControllerGains, PrismaticJoint, RevoluteJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from diagrams.catching.throw_and_catch import BallContact, contact_properties
from systems.catching.ballistic import BallisticPath
from systems.catching.motion_generator import EndEffectorMotionGenerator
from systems.catching.relative_ball import RelativeBouncingBall
from systems.catching.settings import CatchSettings
from systems.common.simulation import make_simulator
from systems.common.validation import check_fields, require_range
from systems.disturbances import AccelerationPattern

RHO = 0.35


def simulate_relative_ball(x0: Sequence[float], rho: float, bounds: Callable[[float], tuple[float, float]], *,
                           kind: str = "unstable", duration: float = 0.5, log_period: float = 2e-4) -> dict[str, Any]:
    """Simulate ``RelativeBouncingBall`` under ``AccelerationPattern``; returns a dict of arrays
    t, h, nu, gamma and the Zeno time. ``x0`` = (h, nu) at t = 0; ``bounds(t)`` the
    acceleration interval (gamma_min, gamma_max) at time t (e.g. ``example1_bounds``)."""
    b = DiagramBuilder()
    ball = b.AddSystem(RelativeBouncingBall(rho))
    pat = b.AddSystem(AccelerationPattern(bounds, kind))
    b.Connect(ball.get_output_port(0), pat.get_input_port(0))
    b.Connect(pat.get_output_port(0), ball.get_input_port(0))
    lx = LogVectorOutput(ball.get_output_port(0), b, log_period)
    lg = LogVectorOutput(pat.get_output_port(0), b, log_period)
    sim = make_simulator(b.Build(), accuracy=1e-10, integration_scheme="runge_kutta5", max_step_size=1e-3)
    ctx = sim.get_mutable_context()
    ball.set_relative_state(ctx, *x0)
    sim.Initialize()
    sim.AdvanceTo(duration)
    X, G = lx.FindLog(ctx), lg.FindLog(ctx)
    return dict(t=X.sample_times(), h=X.data()[0], nu=X.data()[1], gamma=G.data()[0], zeno_time=ball.zeno_time(ctx))


def example1_bounds(t: float) -> tuple[float, float]:
    """Example 1: gamma in [20, 30] in P3 (t < 0.1 s), [4, 20] in P4."""
    return (20.0, 30.0) if t < 0.1 else (4.0, 20.0)


# ---- Example 2 (Fig. 9): a cube above the accelerated end-effector --------------------------
#: Example 2 of the paper: constant gamma* = 25 m/s^2, object speed along the path nu_O = 3.5 m/s,
#: relative speed nu(0) = -0.3 m/s, perpendicular relative speed 1.4 m/s (a, b) or a spin of 20 /
#: 40 rad/s (c, d). Not stated, our choices: h(0) = 20 mm, path angle -37 deg at t = 0 (the Table I
#: catch), a 30 mm / 0.05 kg cube face-on to the surface, 0.1 s (the P3 of Example 1). Scenario
#: "0" (neither) is the reference.
EXAMPLE2: dict[str, float] = dict(gamma=25.0, nu_O=3.5, nu0=-0.3, h0=0.02, alpha0=np.radians(-37.0), edge=0.03, mass=0.05, duration=0.1)
EXAMPLE2_SCENARIOS = {"0": dict(v_perp=0.0, omega=0.0), "a": dict(v_perp=1.4, omega=0.0), "b": dict(v_perp=-1.4, omega=0.0),
                      "c": dict(v_perp=0.0, omega=20.0), "d": dict(v_perp=0.0, omega=40.0)}


def _example2_path(nu_O: float, alpha0: float, t_r: float = -0.3, g: float = 9.81) -> BallisticPath:
    """The ballistic path whose state at t = 0 is (0, 0.5) m with speed nu_O at angle alpha0."""
    vx, vz0 = nu_O * np.cos(alpha0), nu_O * np.sin(alpha0)
    vz_r = vz0 - g * t_r
    return BallisticPath(u_r=vx * t_r, w_r=0.5 + vz0 * t_r - 0.5 * g * t_r**2, nu_r=float(np.hypot(vx, vz_r)),
                         alpha_r=float(np.arctan2(vz_r, vx)), t_r=t_r, g=g)


def example2(scenario: str, *, gamma_star: float | None = None, duration: float | None = None,
             time_step: float = 1e-4) -> dict[str, Any]:
    """Example 2 (Fig. 9) with MultibodyPlant contact: the end-effector (a plate on x-z-theta
    joints, implicit PD with stiff gains tracking the motion generator (17)-(18) for constant
    gamma*, surface normal -e_alpha) and a free cube, initially face-on and h(0) above it.

    Returns t, h(t) = min over the cube's vertices of n . (p_v - p_E), gamma(t) = -hddot (second
    differences at the plant step; impacts excluded as NaN while h < 0.1 mm), and the range of
    gamma in flight."""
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
    sim = make_simulator(b.Build(), accuracy=1e-10, integration_scheme="runge_kutta5", max_step_size=time_step)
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




@dataclass(frozen=True)
class CatchTheoryScenario:
    """The theory figures of the CLI ``catch-theory`` (Figs. 7, 8, 9, 11, 15).

    Attributes:
        rho: restitution of the relative ball [1], in (0, 1) (Table I: 0.35).
    """

    rho: float = RHO

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("CatchTheoryScenario.rho", self.rho, 0.0, 1.0, lo_open=True, hi_open=True)


@dataclass(frozen=True)
class CatchPlanScenario:
    """The P3 plan of the CLI ``catch-plan`` (Example 3, Figs. 13-14).

    Attributes:
        settings: Table I, the Table II bounds and the solver limits (e.g. ``--set
            settings.nu_r=4.6``).
    """

    settings: CatchSettings = CatchSettings()

    def __post_init__(self) -> None:
        check_fields(self)
