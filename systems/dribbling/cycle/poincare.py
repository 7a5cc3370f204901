"""The exact route to cycle stability: shooting on the period map of the Drake diagram.

The hand is T-periodic, so the stroboscopic map ``P: x(t_s) -> x(t_s + T)`` of the
ball + hand diagram (``HybridBall1D`` driven by ``HandTrajectory``) has the dribbling orbit as a
fixed point, whatever section time ``t_s`` is chosen; its Jacobian's eigenvalues (the Floquet
multipliers) do not depend on ``t_s``. They are what the analytic error map (45) approximates.

``poincare_eigenvalues`` locates the fixed point by Newton's method on ``P(x) - x`` with a
central-difference Jacobian of ``P`` (each evaluation is one Drake simulation of one period with
a fifth-order error-controlled integrator and witness-localised events), then checks that the
orbit is a *dribbling* orbit: exactly one floor impact and one hand-contact interval per period
and the ball never at rest. The section is put in the middle of a free-flight phase so that the
finite differences never straddle an event.

When no dribbling orbit is found the result has ``found=False``, NaN multipliers and a
``reason`` saying why (no initial guess dribbles, Newton diverged, or the converged orbit is not
a dribbling orbit); it never raises for a parameter set that simply does not dribble.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.simulation import make_simulator
from systems.dribbling.ball1d import BallParams, BallPhase, HybridBall1D, add_ball_and_hand
from systems.dribbling.cycle.analytic import NoCycleError, analytic_cycle
from systems.dribbling.cycle.energy import energy_terms
from systems.dribbling.hand import HandParams


@dataclass
class PoincareResult:
    """Outcome of ``poincare_eigenvalues``.

    Attributes:
        found: a dribbling orbit was located.
        reason: "dribbling orbit found" or why not.
        multipliers: eigenvalues of the period-map Jacobian (complex, shape (2,)); NaN if not found.
        spectral_radius: max |multiplier| (NaN if not found); < 1 means asymptotically stable.
        jacobian: the 2x2 Jacobian dP/dx at the fixed point.
        fixed_point: ball state ``[z_B, zdot_B]`` on the orbit at ``section_time``.
        section_time: absolute time (hand clock) of the section, in [0, T).
        residual: |P(x) - x| at the returned point.
        iterations: Newton iterations used.
        floor_impacts, hand_contacts: events per period on the orbit.
    """

    found: bool
    reason: str
    multipliers: np.ndarray = field(default_factory=lambda: np.full(2, np.nan + 0j))
    spectral_radius: float = np.nan
    jacobian: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    fixed_point: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    section_time: float = np.nan
    residual: float = np.nan
    iterations: int = 0
    floor_impacts: int = 0
    hand_contacts: int = 0

    # The result also behaves like the array of its multipliers (np.abs(result), result[0]).
    @property
    def eigenvalues(self) -> np.ndarray:
        return self.multipliers

    def __array__(self, dtype=None, copy=None):
        return np.asarray(self.multipliers, dtype=dtype)

    def __len__(self):
        return len(self.multipliers)

    def __getitem__(self, i):
        return self.multipliers[i]

    def __iter__(self):
        return iter(self.multipliers)


class _PeriodMap:
    """One reusable simulator of the ball + hand diagram; evaluates P and counts events."""

    def __init__(self, ball: BallParams, hand: HandParams, accuracy: float):
        builder = DiagramBuilder()
        self.ball_sys, _ = add_ball_and_hand(builder, ball, hand.with_(ramp_duration=0.0))
        self.diagram = builder.Build()
        self.simulator = make_simulator(self.diagram, accuracy=accuracy, integrator="runge_kutta5",
                                        max_step_size=0.01)
        self.context = self.simulator.get_mutable_context()
        self.ball_context = self.ball_sys.GetMyMutableContextFromRoot(self.context)
        self.T = hand.T
        self.phase_port = self.ball_sys.GetOutputPort("phase")
        self._record = None
        self.simulator.set_monitor(self._monitor)

    def _monitor(self, root_context):
        if self._record is not None:
            self._record.append((root_context.get_time(), int(self.phase_port.Eval(self.ball_context)[0])))
        return None

    def run(self, t_start: float, x, duration: float, record: bool = False):
        """Simulate from ``(t_start, x)`` for ``duration``; returns final state (and events)."""
        self.context.SetTime(t_start)
        self.ball_sys.set_ball_state(self.ball_context, x[0], x[1])
        self._record = [] if record else None
        self.simulator.Initialize()
        self.simulator.AdvanceTo(t_start + duration)
        xf = self.ball_context.get_continuous_state_vector().CopyToVector()
        xd = self.ball_context.get_discrete_state_vector().CopyToVector()
        rec, self._record = self._record, None
        return xf, xd, rec

    def __call__(self, t_start, x):
        xf, xd, _ = self.run(t_start, x, self.T)
        return xf, xd


def _count_contacts(rec) -> int:
    phases = np.array([p for _, p in rec])
    if phases.size == 0:
        return 0
    contact = phases == int(BallPhase.HAND_CONTACT)
    starts = np.count_nonzero(contact[1:] & ~contact[:-1])
    if contact[0]:
        starts += 1
    return int(starts)


def _flight_section(pmap: _PeriodMap, t_start: float, x):
    """Simulate one period and return a section (time, state) in the middle of the longest
    free-flight interval; None if the ball rests, "no_contact" if it never meets the hand."""
    xf, xd, rec = pmap.run(t_start, x, pmap.T, record=True)
    if xd[HybridBall1D.DISCRETE_RESTING] > 0.5 or not rec:
        return None
    if _count_contacts(rec) == 0:
        return "no_contact"
    t = np.array([r[0] for r in rec])
    ph = np.array([r[1] for r in rec])
    flight = ph == int(BallPhase.FREE_FLIGHT)
    best, best_len, i = None, 0.0, 0
    while i < len(t):
        if flight[i]:
            j = i
            while j + 1 < len(t) and flight[j + 1]:
                j += 1
            if t[j] - t[i] > best_len:
                best_len, best = t[j] - t[i], (t[i], t[j])
            i = j + 1
        else:
            i += 1
    if best is None:
        return None
    # Avoid a section at the floor impact: split a flight interval at the impact time.
    t_imp = xd[HybridBall1D.DISCRETE_T_IMPACT]
    lo, hi = best
    if np.isfinite(t_imp) and lo < t_imp < hi:
        lo, hi = (lo, t_imp) if t_imp - lo > hi - t_imp else (t_imp, hi)
    t_sec = 0.5 * (lo + hi)
    xs, _, _ = pmap.run(t_start, x, t_sec - t_start)
    return t_sec, xs


def poincare_eigenvalues(ball: BallParams = BallParams(), hand: HandParams = HandParams(), *,
                         initial_state=None, initial_time: float = 0.0, accuracy: float = 1e-10,
                         fd_step: float = 1e-6, max_iterations: int = 15, tol: float = 1e-9,
                         transient_periods: int = 12) -> PoincareResult:
    """Floquet multipliers of the dribbling orbit of the Drake ball + hand diagram.

    Args:
        ball, hand: model parameters (the hand's ramp-in is ignored).
        initial_state: optional ball state ``[z_B, zdot_B]`` at ``initial_time`` to start from;
            by default the analytic cycle (exact onset, then the paper's parabola) provides the
            guess, and failing that a few heuristic states are simulated for
            ``transient_periods`` periods.
        accuracy: integrator accuracy of each period simulation.
        fd_step: finite-difference step of the Jacobian (m and m/s).
        max_iterations, tol: Newton limits; convergence when |P(x) - x| < tol.

    Returns:
        ``PoincareResult`` (``found=False`` with a ``reason`` when there is no dribbling orbit).
    """
    if not isinstance(ball, BallParams) or not isinstance(hand, HandParams):
        raise ValueError("poincare_eigenvalues(ball, hand) needs a BallParams and a HandParams")
    pmap = _PeriodMap(ball, hand, accuracy)
    T = hand.T
    starts = []
    if initial_state is not None:
        x0 = np.asarray(initial_state, float).reshape(2)
        starts.append((float(initial_time), x0, 2))
    else:
        for onset in ("exact", "parabola"):
            try:
                cyc = analytic_cycle(ball, hand, onset=onset)
            except NoCycleError:
                continue
            tm = 0.5 * cyc.t2
            z, v = cyc.ball_state(tm)
            starts.append((cyc.t_separation + tm, np.array([float(z), float(v)]), 1))
            break
        for z_rel, v in ((0.5, -2.5), (0.3, -1.5), (0.7, -3.5), (0.5, 2.0)):
            z = ball.r_B + z_rel * max(hand.z0 - ball.r_B, 0.05)
            starts.append((0.0, np.array([z, v]), transient_periods))
    last_reason = "no initial guess settles into dribbling"
    for t_start, x, n_transient in starts:
        # Transient: a few periods towards the attracting orbit (helps Newton's basin).
        t = t_start
        resting = False
        for _ in range(n_transient):
            x, xd = pmap(t, x)
            t += T
            if xd[HybridBall1D.DISCRETE_RESTING] > 0.5:
                resting = True
                break
        if resting:
            last_reason = "the ball comes to rest on the floor (no dribbling orbit from this guess)"
            continue
        sec = _flight_section(pmap, t, x)
        if sec is None:
            last_reason = "the ball comes to rest or never flies freely"
            continue
        if isinstance(sec, str):
            last_reason = "the ball never reaches the hand (no hand contact within a period)"
            continue
        t_sec, x = sec
        t_sec = float(np.mod(t_sec, T))
        res = _newton(pmap, t_sec, x, fd_step, max_iterations, tol)
        if res.found:
            return res
        last_reason = res.reason
    return PoincareResult(found=False, reason=last_reason)


def _jacobian(pmap: _PeriodMap, t_sec, x, h):
    J = np.zeros((2, 2))
    scales = np.array([1.0, 1.0])
    for k in range(2):
        dx = np.zeros(2)
        dx[k] = h * scales[k]
        xp, dp = pmap(t_sec, x + dx)
        xm, dm = pmap(t_sec, x - dx)
        J[:, k] = (xp - xm) / (2 * dx[k])
    return J


def _newton(pmap: _PeriodMap, t_sec, x, h, max_iterations, tol) -> PoincareResult:
    it = 0
    for it in range(1, max_iterations + 1):
        Px, xd = pmap(t_sec, x)
        G = Px - x
        if not np.all(np.isfinite(G)):
            return PoincareResult(found=False, reason="period map produced non-finite values", iterations=it)
        if np.linalg.norm(G) < tol:
            break
        J = _jacobian(pmap, t_sec, x, h)
        try:
            dx = np.linalg.solve(J - np.eye(2), -G)
        except np.linalg.LinAlgError:
            return PoincareResult(found=False, reason="singular Newton matrix (multiplier 1)", iterations=it)
        # Damped step: the map is only piecewise smooth globally.
        scale = min(1.0, 0.05 / max(abs(dx[0]), 1e-300), 0.5 / max(abs(dx[1]), 1e-300))
        x = x + scale * dx
        if x[0] - h < pmap.ball_sys.params.r_B:
            return PoincareResult(found=False, reason="Newton left the domain (ball below the floor)",
                                  iterations=it)
    Px, xd = pmap(t_sec, x)
    resid = float(np.linalg.norm(Px - x))
    if resid > max(tol, 1e-7):
        return PoincareResult(found=False, reason=f"Newton did not converge (|P(x)-x| = {resid:.2e})",
                              iterations=it, residual=resid)
    J = _jacobian(pmap, t_sec, x, h)
    _, xd, rec = pmap.run(t_sec, x, pmap.T, record=True)
    impacts = int(round(xd[HybridBall1D.DISCRETE_N_IMPACTS]))
    contacts = _count_contacts(rec)
    resting = xd[HybridBall1D.DISCRETE_RESTING] > 0.5
    mult = np.linalg.eigvals(J)
    base = dict(multipliers=mult, spectral_radius=float(np.max(np.abs(mult))), jacobian=J,
                fixed_point=x, section_time=float(t_sec), residual=resid, iterations=it,
                floor_impacts=impacts, hand_contacts=contacts)
    if resting:
        return PoincareResult(found=False, reason="converged to the ball at rest", **base)
    if impacts != 1 or contacts != 1:
        return PoincareResult(
            found=False, reason=f"periodic orbit is not a dribbling orbit ({impacts} floor impacts, "
                                f"{contacts} hand contacts per period)", **base)
    return PoincareResult(found=True, reason="dribbling orbit found", **base)


def orbit_trajectory(ball: BallParams, hand: HandParams, result: PoincareResult, *, dt: float = 2e-4,
                     start_at_floor_impact: bool = True, accuracy: float = 1e-10) -> dict:
    """Sample one period of the orbit found by ``poincare_eigenvalues``.

    Returns arrays ``t`` (from 0 to T), ``t_abs`` (hand clock), ``z_ball, zdot_ball, z_hand,
    zdot_hand``. With ``start_at_floor_impact`` the period starts right after the floor impact
    (as in Fig. 11), otherwise at the section.
    """
    if not result.found:
        raise ValueError(f"no dribbling orbit to sample: {result.reason}")
    builder = DiagramBuilder()
    ball_sys, hand_sys = add_ball_and_hand(builder, ball, hand.with_(ramp_duration=0.0))
    log_b = LogVectorOutput(ball_sys.GetOutputPort("ball_state"), builder, dt)
    log_h = LogVectorOutput(hand_sys.get_output_port(), builder, dt)
    diagram = builder.Build()
    sim = make_simulator(diagram, accuracy=accuracy, integrator="runge_kutta5", max_step_size=dt)
    ctx = sim.get_mutable_context()
    bctx = ball_sys.GetMyMutableContextFromRoot(ctx)
    t_start = result.section_time
    x = result.fixed_point
    if start_at_floor_impact:
        ctx.SetTime(t_start)
        ball_sys.set_ball_state(bctx, *x)
        sim.Initialize()
        sim.AdvanceTo(t_start + hand.T)
        t_imp = bctx.get_discrete_state_vector()[HybridBall1D.DISCRETE_T_IMPACT]
        ctx.SetTime(t_start)
        ball_sys.set_ball_state(bctx, *x)
        sim.Initialize()
        sim.AdvanceTo(t_imp)
        x = bctx.get_continuous_state_vector().CopyToVector()
        t_start = t_imp
        log_b.FindMutableLog(ctx).Clear()
        log_h.FindMutableLog(ctx).Clear()
    ctx.SetTime(t_start)
    ball_sys.set_ball_state(bctx, *x)
    sim.Initialize()
    sim.AdvanceTo(t_start + hand.T)
    lb, lh = log_b.FindLog(ctx), log_h.FindLog(ctx)
    t_abs = lb.sample_times()
    return dict(t=t_abs - t_start, t_abs=t_abs, z_ball=lb.data()[0], zdot_ball=lb.data()[1],
                z_hand=lh.data()[0], zdot_hand=lh.data()[1])


def limit_cycle(ball: BallParams, hand: HandParams, *, previous: PoincareResult | None = None,
                dt: float = 2e-4) -> dict | None:
    """The attracting dribbling cycle of the Drake diagram over one period from the floor
    impact, with the energy terms (46)-(49) (``systems.dribbling.cycle.energy.energy_terms``), its
    ``PoincareResult`` (key ``poincare``), ``stable``, ``P_max`` and ``F_max``; None if there
    is no dribbling orbit.

    ``previous`` (an orbit of nearby parameters) is tried first as the initial guess. Several
    orbits can coexist (for the Fig. 11 hand at K_H = 500 N/m a stable one with |lambda| = 0.85
    and an unstable one with |lambda| = 1.67); an unstable orbit found by continuation is only
    kept if the default search (analytic guess, then transients that settle on attracting
    orbits) finds no stable one.
    """
    res = None
    if previous is not None and previous.found:
        res = poincare_eigenvalues(ball, hand, initial_state=previous.fixed_point,
                                   initial_time=previous.section_time)
    if res is None or not res.found or res.spectral_radius >= 1.0:
        alt = poincare_eigenvalues(ball, hand)
        if alt.found and (res is None or not res.found or alt.spectral_radius < res.spectral_radius):
            res = alt
    if res is None or not res.found:
        return None
    o = orbit_trajectory(ball, hand, res, dt=dt)
    o.update(energy_terms(ball, o["t"], o["z_ball"], o["zdot_ball"], o["z_hand"], o["zdot_hand"]))
    o["poincare"] = res
    o["spectral_radius"] = res.spectral_radius
    o["stable"] = bool(res.spectral_radius < 1.0)
    o["P_max"] = float(np.max(o["P_S"]))
    o["F_max"] = float(np.max(o["F"]))
    return o
