"""Motion planning for the following phase P3, problem (42) of Schill and Buss (T-RO 2018),
with Drake's MathematicalProgram (SNOPT, IPOPT as fallback).

Decision variables z = [p1, p2, p3, p4, t_f, gamma]: the Hermite spline (36) of the virtual
prismatic joint q3 (p = [q3(0), q3(t_f), q3dot(0), q3dot(t_f)]), the duration t_f of P3 and a
constant relative acceleration gamma with gamma_min = gamma - Delta_gamma, gamma_max = gamma +
Delta_gamma. For given z the end-effector motion follows from the motion generator (17)-(18)
(classical Runge-Kutta, one step per constraint interval: 5e-9 from a 64-substep reference at
t_f = 0.2 s, gamma = 45 m/s^2; pddot analytically from (17) rather
than the paper's numeric forward differentiation), the joint motion from the augmented
kinematics (37)-(39) (``systems.catching.robot``) and the torques from the plant's inverse
dynamics (35) (through base parameters identified from the plant, vectorised over samples).
Constraints (40)-(41) are evaluated at N = 50 instants t_k = t_f k / (N - 1):
torque |tau_i| <= tau_max_i, power tau_i qdot_i <= P_max, speed |qdot_i| <= qdot_max, box
orientation q_min <= q1 + q2 <= q_max, virtual joint 0 <= q3 <= q3_max, reach of the augmented
arm, and |qdot_i(t_f)| <= qdot_min at the transition to P4 (the printed h^(3) row
qdot(t_f) - qdot_min <= 0, read for the joint speed; posed as the two smooth rows
+-qdot_i(t_f) - qdot_min <= 0, since |.| has no derivative where the speed crosses zero). Cost:
-kappa gamma_min t_f with kappa of (21) (rho = 0.35). Bounds of Table II.

Scaling. The solver sees every row divided by ``FollowingMotion.constraint_scales`` (the limit
for torques, power and joint speeds along the motion, the squared arm length for the reach, 1
for angles, lengths and the transition speeds, whose limit is 0.4 rad/s), so that 50 Nm of
torque no longer outweighs 1 rad/s of speed in its feasibility measure; a row of the
returned plan counts as violated when it exceeds ``tolerance`` times its scale (1e-6 of the
limit). Scaling and the split rows cut the solve time several-fold (docs/benchmarks.md); the
slow and failing cases are the fastest releases, which the robot cannot follow.

Iteration limit. Each solver stops after ``max_iterations`` (default ``systems.catching.settings.MAX_ITERATIONS`` = 200
SNOPT major iterations, or IPOPT iterations; SNOPT first, IPOPT if SNOPT fails): the solved
cases need 13-60 constraint evaluations, while without the limit the releases the robot cannot
follow wandered through near-singular arm configurations (torques of 1e11 Nm) for many
thousands of evaluations before reporting failure; with it they fail quickly and the same cases
are solved (measured figures in docs/benchmarks.md).

The constraint Jacobian is formed by central differences of the (double-precision) constraint
evaluation inside an AutoDiffXd-aware wrapper (the 13 evaluations as one batch,
``FollowingMotion.evaluate_batch``); the cost is evaluated in AutoDiffXd directly.
A failed solve returns its status and the names of the violated constraints; it never returns
an infeasible trajectory as a plan (``PlanResult.success`` is False then).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.autodiffutils import ExtractValue, InitializeAutoDiff
from pydrake.common.value import AbstractValue
from pydrake.solvers import MathematicalProgram
from pydrake.systems.framework import Context, LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from systems.catching.ballistic import BallisticPath
from systems.catching.motion_generator import initial_end_effector_state
from systems.catching.robot import CatchingRobot
from systems.catching.settings import TABLE_II_LOWER, TABLE_II_UPPER, CatchSettings
from systems.common.solvers import solve_with_fallback
from systems.common.validation import require_positive, require_range

VARIABLES = ("p1", "p2", "p3", "p4", "t_f", "gamma")
#: Example 3 of the paper.
PAPER_EXAMPLE_3 = dict(objective=0.12, gamma=39.5, t_f=0.101, p=(0.013, 0.003, -0.57, 0.055))


def hermite(t: Any, t_f: Any, p: Any) -> tuple[Any, Any, Any]:
    """q3(t) of (36) and its first two derivatives (vectorised over t)."""
    p1, p2, p3, p4 = p
    a3 = (2 * p1 - 2 * p2 + t_f * p3 + t_f * p4) / t_f**3
    a2 = -(3 * p1 - 3 * p2 + 2 * t_f * p3 + t_f * p4) / t_f**2
    t = np.asarray(t, float)
    return a3 * t**3 + a2 * t**2 + p3 * t + p1, 3 * a3 * t**2 + 2 * a2 * t + p3, 6 * a3 * t + 2 * a2


def kappa_cost(gamma: Any, delta_gamma: Any, rho: float) -> Any:
    """kappa (21) gamma_min with gamma_min/max = gamma -+ Delta_gamma (works on AutoDiffXd)."""
    gmin, gmax = gamma - delta_gamma, gamma + delta_gamma
    kap = (1.0 / np.sqrt(2.0 * gmax) - rho / np.sqrt(2.0 * gmin)) / (1.0 + rho)
    return kap * gmin


#: The unit of each named constraint of ``FollowingMotion.evaluate`` (its value is the excess over
#: the limit: positive = violated).
CONSTRAINT_UNITS = {"torque upper": "N m", "torque lower": "N m", "power": "W", "speed upper": "rad/s",
                    "speed lower": "rad/s", "box orientation upper": "rad", "box orientation lower": "rad",
                    "virtual joint lower": "m", "virtual joint upper": "m", "reach": "m^2",
                    "transition speed upper": "rad/s", "transition speed lower": "rad/s"}


def excess_text(excess: dict) -> str:
    """``{constraint: largest excess}`` as text, the violated ones only: "speed lower: 2.46 rad/s
    beyond the limit; transition speed upper: 0.292 rad/s beyond the limit" ("no limit
    exceeded" when none is)."""
    over = [f"{name}: {value:.3g} {CONSTRAINT_UNITS.get(name, '')}".rstrip() + " beyond the limit"
            for name, value in excess.items() if value > 0]
    return "; ".join(over) if over else "no limit exceeded"


def status_text(status: str) -> str:
    """A solver status such as ``SolutionResult.kSolutionFound`` as words: "solution found"."""
    name = str(status).rsplit(".", 1)[-1]
    name = name[1:] if len(name) > 1 and name[0] == "k" and name[1].isupper() else name
    return " ".join(w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+|\d+", name)) or str(status)


@dataclass
class PlanResult:
    """Outcome of ``plan_following_motion``.

    ``objective`` is kappa gamma_min t_f (the paper's reported value; the program minimises its
    negative), ``p``, ``t_f``, ``gamma`` the solution, ``t, q, qdot, qddot, tau`` the sampled
    joint trajectory (2 x N), ``q3`` the virtual joint, ``violated_constraints`` names with the
    amount of violation (empty on success), ``status`` the solver's result code,
    ``gradient_evaluations`` / ``value_evaluations`` the constraint evaluations the solvers asked
    for (the solve's work, independent of the machine).
    """

    success: bool
    status: str
    solver: str
    objective: float
    p: np.ndarray
    t_f: float
    gamma: float
    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    qddot: np.ndarray
    tau: np.ndarray
    q3: np.ndarray
    end_effector: np.ndarray
    violated_constraints: list = field(default_factory=list)
    settings: CatchSettings = field(default_factory=CatchSettings)
    #: the solve's work: constraint evaluations with gradients (each a batch of 13 motions, the
    #: central differences) and without (one motion), over both solvers tried; a function of the
    #: computation alone, the base of ``OnlineCatchPlanner``'s modelled latency
    gradient_evaluations: int = 0
    value_evaluations: int = 0


class FollowingMotion:
    """Evaluates the P3 motion and the constraints (40)-(41) for a decision vector z."""

    def __init__(self, settings: CatchSettings, robot: CatchingRobot | None = None):
        if not isinstance(settings, CatchSettings):
            raise ValueError(f"settings must be a CatchSettings, got {type(settings).__name__}")
        self.s = settings
        self.robot = robot or CatchingRobot(l1=settings.l1, l2=settings.l2)
        self.path = BallisticPath(u_r=settings.u_r, w_r=settings.w_r, nu_r=settings.nu_r,
                                  alpha_r=settings.alpha_r, t_r=settings.t_r, g=settings.g)
        self.xi0 = initial_end_effector_state(self.path, (settings.x1_0, settings.x2_0), settings.r)
        self.N = int(settings.N)
        self._cache: dict = {}

    def end_effector(self, t_f: float, gamma: float,
                     substeps: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(17) from (18) with constant gamma: arrays t, xi (3 x N), pdot, pddot (2 x N).
        The last few results are cached: the finite-difference columns of p1..p4 share them."""
        key = (float(t_f), float(gamma), int(substeps))
        if key not in self._cache:
            if len(self._cache) >= 8:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = self._end_effector(*key)
        return self._cache[key]

    def _end_effector(self, t_f: float, gamma: float, substeps: int):
        path, N = self.path, self.N
        t = np.linspace(0.0, t_f, N)
        h = t_f / (N - 1) / substeps
        # Scalar fast path of (17) with (12)-(15): tan(alpha) = wdot(u) / udot, linear in u.
        ud = path.udot()
        c0 = path.nu_r * math.sin(path.alpha_r) / ud
        c1 = path.g / (ud * ud)
        g, ur = path.g, path.u_r

        def f(nu, u):
            tn = c0 - c1 * (u - ur)
            ca = 1.0 / math.sqrt(1.0 + tn * tn)
            sa = tn * ca
            return -g * sa - gamma, nu * ca, nu * sa

        xs = [tuple(self.xi0)]
        x0, x1, x2 = (float(v) for v in self.xi0)
        for _ in range(N - 1):
            for _ in range(substeps):
                a1, b1, c1_ = f(x0, x1)
                a2, b2, c2 = f(x0 + 0.5 * h * a1, x1 + 0.5 * h * b1)
                a3, b3, c3 = f(x0 + 0.5 * h * a2, x1 + 0.5 * h * b2)
                a4, b4, c4 = f(x0 + h * a3, x1 + h * b3)
                x0 += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
                x1 += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
                x2 += h / 6 * (c1_ + 2 * c2 + 2 * c3 + c4)
            xs.append((x0, x1, x2))
        xi = np.array(xs).T
        nu, u = xi[0], xi[1]
        a = path.alpha_of_u(u)
        ea, ep = np.stack([np.cos(a), np.sin(a)]), np.stack([-np.sin(a), np.cos(a)])
        nud = path.gamma_O(u) - gamma
        adot = -path.g * np.cos(a) ** 2 / path.udot() ** 2 * nu * np.cos(a)   # alpha'(u) udot_E
        return t, xi, nu * ea, nud * ea + nu * adot * ep

    def evaluate(self, z: ArrayLike, augmented: bool = True) -> dict:
        """Joint motion, torques and the named constraint values (<= 0 feasible) for z."""
        ev = self.evaluate_batch(np.asarray(z, float)[None, :], augmented)
        out = {k: (v[:, 0] if v.ndim == 3 else v[0]) for k, v in ev.items() if k != "constraints"}
        out["constraints"] = {k: v[0] for k, v in ev["constraints"].items()}
        return out

    def evaluate_batch(self, Z: ArrayLike, augmented: bool = True) -> dict:
        """``evaluate`` for the rows of Z (B x 6) at once: arrays (2, B, N) or (B, N), the
        constraints as (B, m) per name (the finite-difference Jacobian evaluates 13 rows)."""
        s, rb = self.s, self.robot
        Z = np.atleast_2d(np.asarray(Z, float))
        P = Z[:, :4] if augmented else np.zeros((Z.shape[0], 4))
        ee = [self.end_effector(zr[4], zr[5]) for zr in Z]
        t, xi, pd, pdd = (np.stack([e[i] for e in ee], axis=-2) for i in range(4))   # (B, N), (3|2, B, N)
        q3, q3d, q3dd = hermite(t, Z[:, 4:5], P.T[:, :, None])
        target = xi[1:]
        L2 = rb.l2 + q3
        d2 = target[0] ** 2 + target[1] ** 2
        reach_out = d2 - (rb.l1 + L2) ** 2
        reach_in = (rb.l1 - L2) ** 2 - d2
        # evaluate inside the reachable annulus (the reach constraints report any excess)
        scale = np.clip(np.sqrt(d2), np.abs(rb.l1 - L2) + 1e-9, rb.l1 + L2 - 1e-9) / np.sqrt(d2)
        q = rb.inverse_kinematics(target * scale, q3)
        qd, qdd = rb.differential_ik(q, q3, q3d, q3dd, pd, pdd)
        tau = rb.inverse_dynamics(q, qd, qdd)
        tmax = np.asarray(s.tau_max, float)[:, None, None]
        qsum = q[0] + q[1]
        B = Z.shape[0]

        def per_row(a):  # (2, B, N) -> (B, 2N), joint-major like a (2, N) ravel
            return np.transpose(a, (1, 0, 2)).reshape(B, -1)

        cons = {
            "torque upper": per_row(tau - tmax), "torque lower": per_row(-tau - tmax),
            "power": per_row(tau * qd - s.P_max),
            "speed upper": per_row(qd - s.qdot_max), "speed lower": per_row(-qd - s.qdot_max),
            "box orientation upper": qsum - s.q_max, "box orientation lower": s.q_min - qsum,
            "virtual joint lower": -q3, "virtual joint upper": q3 - s.q3_max,
            "reach": np.concatenate([reach_out, reach_in], axis=1),
            "transition speed upper": qd[:, :, -1].T - s.qdot_min,
            "transition speed lower": -qd[:, :, -1].T - s.qdot_min,
        }
        return dict(t=t, xi=xi, q=q, qdot=qd, qddot=qdd, tau=tau, q3=q3, constraints=cons)

    def constraint_scales(self) -> dict:
        """Characteristic magnitude of each named constraint (see the module docstring):
        scalars, or per-row arrays laid out as the constraint (torques: joint-major)."""
        s, N = self.s, self.N
        tau = np.repeat(np.asarray(s.tau_max, float), N)
        return {"torque upper": tau, "torque lower": tau, "power": float(s.P_max),
                "speed upper": float(s.qdot_max), "speed lower": float(s.qdot_max),
                "reach": (self.robot.l1 + self.robot.l2) ** 2}

    def scaled_constraints(self, constraints: dict) -> dict:
        """``constraints`` (name -> values) divided by ``constraint_scales`` (1 where none)."""
        sc = self.constraint_scales()
        return {k: v / sc.get(k, 1.0) for k, v in constraints.items()}

    def constraint_vector(self, z: ArrayLike, scaled: bool = False) -> np.ndarray:
        return self.constraint_matrix(np.asarray(z, float)[None, :], scaled)[0]

    def constraint_matrix(self, Z: ArrayLike, scaled: bool = False) -> np.ndarray:
        """Stacked constraint values (B x m) for the rows of Z (divided by the scales if
        ``scaled``: what the solver sees)."""
        cons = self.evaluate_batch(Z)["constraints"]
        if scaled:
            cons = self.scaled_constraints(cons)
        return np.concatenate(list(cons.values()), axis=1)


def _fd_constraint(motion: FollowingMotion, rel_step: float = 1e-6, counts: list | None = None):
    """An AutoDiffXd-aware function of the scaled constraints with central-difference gradients;
    ``counts`` ([gradient, value], if given) counts its calls."""
    counts = [0, 0] if counts is None else counts

    def g(z):
        if z.dtype == object:
            counts[0] += 1
            zv = ExtractValue(z).ravel()
            dz = rel_step * (np.asarray(TABLE_II_UPPER) - np.asarray(TABLE_II_LOWER))
            D = np.diag(dz)
            G = motion.constraint_matrix(np.vstack([zv[None, :], zv + D, zv - D]), scaled=True)
            n = zv.size
            val = G[0]
            J = (G[1:n + 1] - G[n + 1:]).T / (2 * dz)
            dzdx = np.vstack([zi.derivatives() for zi in z])
            return InitializeAutoDiff(val, J @ dzdx).ravel()
        counts[1] += 1
        return motion.constraint_vector(z, scaled=True)

    return g


def plan_following_motion(settings: CatchSettings | None = None, *, proximity: float = 0.0,
                          **overrides: Any) -> PlanResult:
    """Solve (42). With no arguments: Example 3 (Tables I and II). ``settings`` (default
    ``CatchSettings()``) with any setting overridden by name (e.g. ``nu_r=4.3``, ``upper=[...]``,
    ``solver="ipopt"``; ``ValueError`` for an unknown name or a refused value).

    ``proximity`` > 0 adds proximity * sum_i ((p_i - p_i0) / range_i)^2 over the spline
    parameters p (p0 the initial guess, range_i the Table II width) to the cost. (42)'s cost
    depends on t_f and gamma only, so p is not unique at the optimum and a solver may wander
    among equivalent splines; for a re-plan the term picks the one nearest the current plan (not
    in the paper; 0, the default, is (42) as printed)."""
    require_range("proximity", proximity, 0.0, None)
    s = (CatchSettings() if settings is None else settings).with_(**overrides)
    motion = FollowingMotion(s)
    prog = MathematicalProgram()
    z = prog.NewContinuousVariables(6, "z")
    prog.AddBoundingBoxConstraint(np.asarray(s.lower), np.asarray(s.upper), z)
    dg, rho = float(s.delta_gamma), float(s.rho)
    prog.AddCost(lambda x: -kappa_cost(x[5], dg, rho) * x[4], z)
    if proximity > 0.0:
        width = np.asarray(s.upper[:4]) - np.asarray(s.lower[:4])
        Q = 2.0 * proximity * np.diag(1.0 / width ** 2)
        prog.AddQuadraticErrorCost(0.5 * Q, np.asarray(s.initial_guess[:4]), z[:4])
    n_con = motion.constraint_vector(s.initial_guess, scaled=True).size
    counts = [0, 0]
    prog.AddConstraint(_fd_constraint(motion, counts=counts), np.full(n_con, -np.inf), np.zeros(n_con), z)
    prog.SetInitialGuess(z, np.asarray(s.initial_guess))
    options: dict[str, dict[str, object]] = {"snopt": {"Major feasibility tolerance": 0.1 * float(s.tolerance),
                         "Major iterations limit": int(s.max_iterations)},
               "ipopt": {"max_iter": int(s.max_iterations)}}
    result, used = solve_with_fallback(prog, np.asarray(s.initial_guess), prefer=s.solver, options=options)
    zs = result.GetSolution(z)
    ev = motion.evaluate(zs)
    tol = float(s.tolerance)  # of each row's scale (the solver is asked for a tenth of it)
    scaled = motion.scaled_constraints(ev["constraints"])
    violated = [f"{k}: max {np.max(v):.3g}" for k, v in ev["constraints"].items() if np.max(scaled[k]) > tol]
    success = bool(result.is_success()) and not violated
    return PlanResult(success=success, status=str(result.get_solution_result()), solver=used,
                      objective=float(kappa_cost(zs[5], dg, rho) * zs[4]), p=zs[:4], t_f=float(zs[4]),
                      gamma=float(zs[5]), t=ev["t"], q=ev["q"], qdot=ev["qdot"], qddot=ev["qddot"], tau=ev["tau"],
                      q3=ev["q3"], end_effector=ev["xi"], violated_constraints=violated, settings=s,
                      gradient_evaluations=counts[0], value_evaluations=counts[1])


def standard_kinematics_violations(plan: PlanResult) -> dict:
    """Fig. 13: the same gamma and t_f followed with the standard kinematics (q3 = 0): the
    maximal torque excess per constraint (positive = violated) and the torques."""
    motion = FollowingMotion(plan.settings)
    ev = motion.evaluate(np.concatenate([np.zeros(4), [plan.t_f, plan.gamma]]), augmented=False)
    return dict(tau=ev["tau"], t=ev["t"], excess={k: float(np.max(v)) for k, v in ev["constraints"].items()})


class CatchPlanner(LeafSystem):
    """P3 planning as a system: input ``release_estimate`` (5) = [u_r, w_r, nu_r, alpha_r, t_r]
    (release position [m], speed [m/s], flight path angle [rad], time [s]); outputs
    ``joint_trajectory`` (abstract ``PiecewisePolynomial`` of q(t) on [0, t_f], cubic Hermite
    through the N planned samples with their velocities) and ``plan_info`` (4) =
    [success, t_f, gamma, objective].

    .. pydrake_system::

        name: CatchPlanner
        input_ports:
        - release_estimate
        output_ports:
        - joint_trajectory
        - plan_info

    A periodic unrestricted update (``period``) re-plans whenever the estimate differs from the
    one of the current plan by more than ``tolerance`` (max-norm), warm-started from the current
    solution; the plan and its estimate live in abstract state (nothing mutable on ``self``).
    Both outputs are functions of that state alone (no direct feedthrough from the estimate): they
    declare the abstract state as their only prerequisite, so the trajectory is built once per
    state change and served from the output's cache in between.
    The other settings of ``plan_following_motion`` come from ``settings`` (a ``CatchSettings``;
    its release is replaced by the estimate).
    """

    def __init__(self, settings: CatchSettings | None = None, *, period: float = 0.01, tolerance: float = 1e-6):
        super().__init__()
        settings = CatchSettings() if settings is None else settings
        if not isinstance(settings, CatchSettings):
            raise ValueError(f"settings must be a CatchSettings, got {type(settings).__name__}")
        self.settings = settings
        self.tolerance = require_positive("tolerance", tolerance)
        self._est = self.DeclareVectorInputPort("release_estimate", 5)
        self._state = self.DeclareAbstractState(AbstractValue.Make({"estimate": None, "plan": None, "plans": 0}))
        self.DeclarePeriodicUnrestrictedUpdateEvent(float(period), 0.0, self._maybe_replan)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._maybe_replan)
        state_only = {self.abstract_state_ticket(self._state)}
        self.DeclareAbstractOutputPort("joint_trajectory", lambda: AbstractValue.Make(PiecewisePolynomial()),
                                       self._calc_trajectory, prerequisites_of_calc=state_only)
        self.DeclareVectorOutputPort("plan_info", 4, self._calc_info, prerequisites_of_calc=state_only)

    def _maybe_replan(self, context, state):
        st = context.get_abstract_state(int(self._state)).get_value()
        est = np.asarray(self._est.Eval(context), float).copy()
        if st["estimate"] is not None and np.max(np.abs(est - st["estimate"])) <= self.tolerance:
            return
        kw = dict(u_r=est[0], w_r=est[1], nu_r=est[2], alpha_r=est[3], t_r=est[4])
        if st["plan"] is not None:
            prev = st["plan"]
            kw["initial_guess"] = tuple(np.concatenate([prev.p, [prev.t_f, prev.gamma]]))
        plan = plan_following_motion(self.settings, **kw)
        state.get_mutable_abstract_state(int(self._state)).set_value(
            {"estimate": est, "plan": plan, "plans": st["plans"] + 1})

    def plan(self, context: Context) -> tuple[PlanResult | None, int]:
        """The current ``PlanResult`` (or None) and the number of plans made so far."""
        st = context.get_abstract_state(int(self._state)).get_value()
        return st["plan"], st["plans"]

    def _calc_trajectory(self, context, output):
        plan, _ = self.plan(context)
        if plan is None:
            output.set_value(PiecewisePolynomial())
            return
        output.set_value(PiecewisePolynomial.CubicHermite(plan.t, plan.q, plan.qdot))

    def _calc_info(self, context, output):
        plan, _ = self.plan(context)
        if plan is None:
            output.SetFromVector([0.0, np.nan, np.nan, np.nan])
        else:
            output.SetFromVector([float(plan.success), plan.t_f, plan.gamma, plan.objective])
