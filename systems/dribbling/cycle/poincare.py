"""The exact route to cycle stability: shooting on the period map of the Drake diagram.

The hand is T-periodic, so the stroboscopic map ``P: x(t_s) -> x(t_s + T)`` of the
ball + hand diagram (``HybridBall1D`` driven by ``HandTrajectory``) has the dribbling orbit as a
fixed point, whatever section time ``t_s`` is chosen; its Jacobian's eigenvalues (the Floquet
multipliers) do not depend on ``t_s``. They are what the analytic error map (45) approximates.

``poincare_eigenvalues`` locates the fixed point by Newton's method on ``P(x) - x`` with a
central-difference Jacobian of ``P``, then checks that the orbit is a *dribbling* orbit: exactly
one floor impact and one hand-contact interval per period and the ball never at rest. The
section is put in the middle of a free-flight phase so that the finite differences never
straddle an event. Two engines evaluate ``P``:

* ``engine="events"`` (default): the exact closed-form flow of the ball between events
  (``systems.dribbling.exact_flow.BallFlow``, the flow of ``ExactBall1D``), event to event, no
  integrator; P is exact to round-off, so the central differences are accurate to about 1e-9.
* ``engine="drake"``: one Drake simulation of the ``HybridBall1D`` + ``HandTrajectory`` diagram
  per period (fifth-order error-controlled integrator at ``accuracy``, witness-localised
  events); about 100x slower, kept as the independent cross-check.

Search (``poincare_eigenvalues`` without ``initial_state``): the analytic cycle's state first
(Newton from there may converge to an unstable orbit), then transients of ``transient_periods``
periods from heuristic drops and from releases out of the hand at phases spread over the period;
transients settle on attracting orbits, and Newton polishes the first that does. An attracting
orbit is returned whenever one of these finds it; an unstable one only when none is attracting.

When no dribbling orbit is found the result has ``found=False``, NaN multipliers and a
``reason`` saying why (no initial guess dribbles, Newton diverged, or the converged orbit is not
a dribbling orbit); it never raises for a parameter set that simply does not dribble. A start
or scan seed whose period map meets an event search stopped at its iteration cap
(``exact_flow.EventSearchError``: a grazing touch of the hand) is dropped, and when no other
start gives an orbit the ``reason`` says so.
"""
from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, DTypeLike
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from systems.common.simulation import make_simulator, restart
from systems.dribbling.ball1d import BallParams, BallPhase, HybridBall1D, add_ball_and_hand
from systems.dribbling.cycle.analytic import VALID, NoCycleError, analytic_cycle, cycle_grid, solve_cycles
from systems.dribbling.cycle.energy import energy_terms
from systems.dribbling.exact_flow import CONTACT_START, FLOOR_IMPACT, BallFlow, EventSearchError
from systems.dribbling.hand import HandParams, periodic_hand_state

ENGINES = ("events", "drake")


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
        capped: Newton stopped at its iteration cap ``max_iterations`` with |P(x) - x| still
            above ``tol``: the orbit is kept only when the residual is below 1e-7 (``found``,
            ``reason`` says so), else ``found=False`` with a reason naming the cap.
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
    capped: bool = False
    floor_impacts: int = 0
    hand_contacts: int = 0

    # The result also behaves like the array of its multipliers (np.abs(result), result[0]).
    @property
    def eigenvalues(self) -> np.ndarray:
        return self.multipliers

    def __array__(self, dtype: DTypeLike | None = None, copy: bool | None = None) -> np.ndarray:
        return np.asarray(self.multipliers, dtype=dtype)

    def __len__(self) -> int:
        return len(self.multipliers)

    def __getitem__(self, i: Any) -> Any:
        return self.multipliers[i]

    def __iter__(self) -> Iterator[complex]:
        return iter(self.multipliers)

    def as_plain(self) -> dict[str, Any]:
        """The fields as plain data (complex multipliers as real and imaginary parts), e.g. for
        a ``systems.common.long_runs`` journal; ``from_plain`` rebuilds the result exactly."""
        out = {f: getattr(self, f) for f in self.__dataclass_fields__ if f != "multipliers"}
        m = np.asarray(self.multipliers, complex)
        out.update(multipliers_re=m.real.copy(), multipliers_im=m.imag.copy())
        return out

    @classmethod
    def from_plain(cls, data: Mapping[str, Any]) -> PoincareResult:
        d = dict(data)
        m = np.asarray(d.pop("multipliers_re"), float) + 1j * np.asarray(d.pop("multipliers_im"), float)
        for k in ("jacobian", "fixed_point"):
            if k in d:
                d[k] = np.asarray(d[k], float)
        return cls(multipliers=m, **d)


class _PeriodMap:
    """One reusable simulator of the ball + hand diagram; evaluates P and counts events."""

    def __init__(self, ball: BallParams, hand: HandParams, accuracy: float):
        builder = DiagramBuilder()
        self.ball_sys, _ = add_ball_and_hand(builder, ball, hand.with_(ramp_duration=0.0))
        self.diagram = builder.Build()
        self.simulator = make_simulator(self.diagram, accuracy=accuracy, integration_scheme="runge_kutta5",
                                        max_step_size=0.01)
        self.context = self.simulator.get_mutable_context()
        self.ball_context = self.ball_sys.GetMyMutableContextFromRoot(self.context)
        self.T = hand.T
        self.r_B = ball.r_B
        self.phase_port = self.ball_sys.GetOutputPort("phase")
        self._record: list[tuple[float, int]] | None = None
        self.simulator.set_monitor(self._monitor)

    def _monitor(self, root_context: Context) -> None:
        if self._record is not None:
            self._record.append((root_context.get_time(), int(self.phase_port.Eval(self.ball_context)[0])))
        return None

    def run(self, t_start: float, x: np.ndarray, duration: float,
            record: bool = False) -> tuple[np.ndarray, np.ndarray, list[tuple[float, int]] | None]:
        """Simulate from ``(t_start, x)`` for ``duration``; returns final state (and events)."""
        self.context.SetTime(t_start)
        self.ball_sys.set_ball_state(self.ball_context, x[0], x[1])
        self._record = [] if record else None
        restart(self.simulator)       # a new integrator: no run depends on the runs before it
        self.simulator.AdvanceTo(t_start + duration)
        xf = self.ball_context.get_continuous_state_vector().CopyToVector()
        xd = self.ball_context.get_discrete_state_vector().CopyToVector()
        rec, self._record = self._record, None
        return xf, xd, rec

    def __call__(self, t_start: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xf, xd, _ = self.run(t_start, x, self.T)
        return xf, xd

    def flight_section(self, t_start: float, x: np.ndarray) -> _Section:
        return _flight_section(self, t_start, x)


class _EventPeriodMap:
    """P by the exact event-driven flow (``BallFlow``); the same interface as ``_PeriodMap``."""

    def __init__(self, ball: BallParams, hand: HandParams):
        self.flow = BallFlow(ball, hand.with_(ramp_duration=0.0))
        self.r_B = ball.r_B
        self.T = hand.T

    def run(self, t_start: float, x: np.ndarray, duration: float,
            record: bool = False) -> tuple[np.ndarray, np.ndarray, list[tuple[float, int]] | None]:
        """From ``(t_start, x)`` (phase from the state) for ``duration``: final state,
        ``[resting, n_floor_impacts, t_last_floor_impact]`` and, with ``record``, the list
        ``[(t, phase from t on)]`` from ``t_start`` over every event to the end."""
        flow = self.flow
        phase0 = flow.phase_of(t_start, x[0], x[1])
        events: list[tuple[float, str]] = []
        z, v, phase, n, t_imp, _ = flow.advance(t_start, float(x[0]), float(x[1]), phase0, duration,
                                                events if record else None)
        xd = np.array([1.0 if phase == int(BallPhase.RESTING) else 0.0, float(n), t_imp])
        rec = None
        if record:
            rec, ph = [(t_start, phase0)], phase0
            for t, kind in events:
                ph = (int(BallPhase.HAND_CONTACT) if kind == CONTACT_START else
                      int(BallPhase.FREE_FLIGHT) if kind != FLOOR_IMPACT else ph)
                if kind == "rest":
                    ph = int(BallPhase.RESTING)
                rec.append((t, ph))
            rec.append((t_start + duration, phase))
        return np.array([z, v]), xd, rec

    def __call__(self, t_start: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xf, xd, _ = self.run(t_start, x, self.T)
        return xf, xd

    def flight_section(self, t_start: float, x: np.ndarray) -> _Section:
        """As ``_flight_section``: the middle of the longest free flight between two events."""
        xf, xd, rec = self.run(t_start, x, self.T, record=True)
        if xd[0] > 0.5 or rec is None:
            return None
        if _count_contacts(rec) == 0:
            return "no_contact"
        best: float | None = None
        best_len = 0.0
        for (ta, ph), (tb, _) in zip(rec[:-1], rec[1:]):
            if ph == int(BallPhase.FREE_FLIGHT) and tb - ta > best_len:
                best, best_len = 0.5 * (ta + tb), tb - ta
        if best is None:
            return None
        xs, _, _ = self.run(t_start, x, best - t_start)
        return best, xs


#: ``flight_section``'s answer: ``(t, x)`` in the middle of the longest free flight, None if the
#: ball rests or never flies freely, "no_contact" if it never meets the hand.
_Section = tuple[float, np.ndarray] | Literal["no_contact"] | None
_AnyPeriodMap = _PeriodMap | _EventPeriodMap
#: One start of the search: ``(t, x, transient periods, gated)``.
_Start = tuple[float, np.ndarray, int, bool]


def _make_period_map(ball: BallParams, hand: HandParams, engine: str, accuracy: float) -> _AnyPeriodMap:
    if engine == "events":
        return _EventPeriodMap(ball, hand)
    if engine == "drake":
        return _PeriodMap(ball, hand, accuracy)
    raise ValueError(f"engine = {engine!r} is not one of {ENGINES}")


def _count_contacts(rec: list[tuple[float, int]] | None) -> int:
    """Hand-contact intervals in the record ``[(t, phase from t on)]`` (0 for no record)."""
    phases = np.array([p for _, p in rec or []])
    if phases.size == 0:
        return 0
    contact = phases == int(BallPhase.HAND_CONTACT)
    starts = np.count_nonzero(contact[1:] & ~contact[:-1])
    if contact[0]:
        starts += 1
    return int(starts)


def _flight_section(pmap: _PeriodMap, t_start: float, x: np.ndarray) -> _Section:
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
    best: tuple[float, float] | None = None
    best_len, i = 0.0, 0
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
                         initial_state: ArrayLike | None = None, initial_time: float = 0.0, accuracy: float = 1e-10,
                         fd_step: float = 1e-6, max_iterations: int = 15, tol: float = 1e-9,
                         transient_periods: int = 12, engine: str = "events",
                         scan_periods: int = 30, scan_phases: int = 24, scan_speeds: int = 15,
                         analytic_guess: tuple[float, ArrayLike] | Literal[False] | None = None) -> PoincareResult:
    """Floquet multipliers of the attracting dribbling orbit of the ball + hand model (1)-(3),
    (22); an unstable orbit only if no attracting one is found (module docstring: the search).

    Args:
        ball, hand: model parameters (the hand's ramp-in is ignored).
        initial_state: optional ball state ``[z_B, zdot_B]`` at ``initial_time`` to start from
            (continuation: only this start, two transient periods, the orbit it leads to
            whatever its stability); by default the search of the module docstring.
        accuracy: integrator accuracy of each period simulation (``engine="drake"``).
        fd_step: finite-difference step of the Jacobian (m and m/s).
        max_iterations, tol: Newton limits; convergence when |P(x) - x| < tol.
        transient_periods: periods simulated from each heuristic drop before Newton.
        engine: "events" (exact closed-form flow, default) or "drake" (``HybridBall1D`` diagram).
        analytic_guess: the first start: None computes it from ``analytic_cycle`` (exact onset,
            then the parabola), False skips it, ``(t, [z_B, zdot_B])`` gives it (as
            ``analytic_guesses`` computes it for a whole grid at once).
        scan_periods, scan_phases, scan_speeds: the widened search when neither the analytic
            guess nor the drops give an attracting orbit: the ball leaving the floor at
            ``scan_phases`` phases of the period with ``scan_speeds`` speeds from the least that
            reaches the hand's lowest point, sqrt(2 g (z0 - q A - 2 r_B)), to 3.5 m/s more,
            each simulated ``scan_periods`` periods; Newton runs from those that settle
            (|P(x) - x| < 1e-2), the best first. Only with ``engine="events"`` (about 0.1 s
            there; the Drake engine would need minutes).

    Returns:
        ``PoincareResult`` (``found=False`` with a ``reason`` when there is no dribbling orbit).
        An unstable orbit returned by the default search says in its ``reason`` that the search
        for an attracting one ended at its caps (the scan's seeds and periods); Newton's own
        cap is ``capped``.
    """
    if not isinstance(ball, BallParams) or not isinstance(hand, HandParams):
        raise ValueError("poincare_eigenvalues(ball, hand) needs a BallParams and a HandParams")
    pmap = _make_period_map(ball, hand, engine, accuracy)
    starts: list[_Start] = []
    if initial_state is not None:
        x0 = np.asarray(initial_state, float).reshape(2)
        starts.append((float(initial_time), x0, 2, False))
    else:
        if analytic_guess is None:
            for onset in ("exact", "parabola"):
                try:
                    cyc = analytic_cycle(ball, hand, onset=onset)
                except NoCycleError:
                    continue
                tm = 0.5 * cyc.t2
                zm, vm = cyc.ball_state(tm)
                starts.append((cyc.t_separation + tm, np.array([float(zm), float(vm)]), 1, False))
                break
        elif analytic_guess is not False:
            t_g, x_g = analytic_guess
            starts.append((float(t_g), np.asarray(x_g, float).reshape(2), 1, False))
        for z_rel, v in ((0.5, -2.5), (0.3, -1.5), (0.7, -3.5), (0.5, 2.0)):
            z = ball.r_B + z_rel * max(hand.z0 - ball.r_B, 0.05)
            starts.append((0.0, np.array([z, v]), transient_periods, False))
    res = _search(pmap, starts, fd_step, max_iterations, tol, initial_state is not None)
    orbit = res if isinstance(res, PoincareResult) else None
    reason = res if isinstance(res, str) else ""
    if orbit is not None and (initial_state is not None or orbit.spectral_radius < 1.0):
        return orbit
    if initial_state is None and engine == "events" and not reason.startswith("the ball never reaches"):
        reasons: list[str] = []

        def try_seed(t: float, x: np.ndarray) -> PoincareResult | str:
            res = _search(pmap, [(t, x, 0, True)], fd_step, max_iterations, tol, False)
            if isinstance(res, str):
                reasons.append(res)
            return res

        stable, unstable, n_settled = _scan(pmap, ball, hand, scan_periods, scan_phases, scan_speeds, try_seed)
        for found in (stable, unstable):
            if found is not None and (orbit is None or found.spectral_radius < orbit.spectral_radius):
                orbit = found
        if n_settled and reasons:
            reason = reasons[-1]
    if orbit is not None:
        if initial_state is None and not orbit.spectral_radius < 1.0:   # the search ran to its caps
            orbit.reason += ("; no attracting orbit found: the search ended at its caps (analytic guess, drops"
                             + (f", {scan_phases} x {scan_speeds} scan seeds of {scan_periods} periods" if engine == "events"
                                else "") + "), so this unstable orbit is the least unstable one found")
        return orbit
    return PoincareResult(found=False, reason=reason)


def analytic_guesses(ball: BallParams, hand: HandParams, A: ArrayLike,
                     T: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first start of ``poincare_eigenvalues`` for every point of a grid at once: the
    analytic cycle (24)-(31) (exact onset, else the parabola) solved vectorised over the arrays
    ``A``, ``T`` (one shape), and on it the middle of the flight from separation to the floor.
    Returns arrays ``t, z, zdot`` of that shape, NaN where neither onset gives a cycle."""
    A, T = np.broadcast_arrays(np.asarray(A, float), np.asarray(T, float))
    t = np.full(A.shape, np.nan)
    z, v = t.copy(), t.copy()
    todo = np.ones(A.shape, bool)
    for onset in ("exact", "parabola"):
        (x1, x2, m, code, _), _ = solve_cycles(cycle_grid(ball, hand, A=A, T=T), onset)
        ok = todo & (code == VALID)
        tm = 0.5 * m["t2"]
        t[ok] = (hand.t0 + m["sigma_sep"] + tm)[ok]
        z[ok] = (x1 + x2 * tm - 0.5 * ball.g * tm * tm)[ok]
        v[ok] = (x2 - ball.g * tm)[ok]
        todo &= ~ok
    return t, z, v


def _out_of_reach(ball: BallParams, hand: HandParams, x: np.ndarray) -> bool:
    """A ball in free flight whose energy g (z_B - r_B) + zdot_B^2 / 2 is below what reaching the
    hand's lowest point z0 - q A needs never touches the hand again: it comes to rest."""
    z_low = hand.z0 - hand.q * hand.A
    return (x[0] + ball.r_B < z_low and
            ball.g * (x[0] - ball.r_B) + 0.5 * x[1] * x[1] < ball.g * (z_low - 2.0 * ball.r_B))


def _scan(pmap: _AnyPeriodMap, ball: BallParams, hand: HandParams, periods: int, n_phase: int, n_speed: int,
          try_seed: Callable[[float, np.ndarray], PoincareResult | str],
          ) -> tuple[PoincareResult | None, PoincareResult | None, int]:
    """Post-impact states (floor, speeds x phases) simulated ``periods`` periods; each that
    settles (|P(x) - x| < 1e-2) goes to ``try_seed(t, x)``, and the scan stops at the first
    attracting orbit it returns. Returns (attracting orbit or None, least unstable orbit or
    None, number of seeds that settled)."""
    T, g, r = hand.T, ball.g, ball.r_B
    v_lo = np.sqrt(2 * g * max(hand.z0 - hand.q * hand.A - 2 * r, 0.01))
    unstable: PoincareResult | None = None
    n_settled = 0
    for v in v_lo + np.linspace(0.0, 3.5, n_speed):
        for k in range(n_phase):
            t, x, prev = k * T / n_phase, np.array([r, float(v)]), None
            try:
                for _ in range(periods):
                    prev = x
                    x, xd = pmap(t, x)
                    t += T
                    if xd[HybridBall1D.DISCRETE_RESTING] > 0.5 or _out_of_reach(ball, hand, x):
                        break
                else:
                    if float(np.linalg.norm(x - prev)) < 1e-2:
                        n_settled += 1
                        res = try_seed(t, x)
                        if isinstance(res, PoincareResult):
                            if res.spectral_radius < 1.0:
                                return res, unstable, n_settled
                            if unstable is None or res.spectral_radius < unstable.spectral_radius:
                                unstable = res
            except EventSearchError:    # a grazing touch on the way: this seed decides nothing
                continue
    return None, unstable, n_settled


def _search(pmap: _AnyPeriodMap, starts: list[_Start], fd_step: float, max_iterations: int, tol: float,
            continuation: bool) -> PoincareResult | str:
    """Transient + section + Newton from each start; the first attracting orbit (or, with
    ``continuation``, the first orbit), else the least unstable orbit, else the last reason."""
    T = pmap.T
    last_reason = "no initial guess settles into dribbling"
    unstable: PoincareResult | None = None
    for t_start, x, n_transient, gated in starts:
        try:
            # Transient: periods towards the attracting orbit (helps Newton's basin).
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
            sec = pmap.flight_section(t, x)
            if sec is None:
                last_reason = "the ball comes to rest or never flies freely"
                continue
            if isinstance(sec, str):
                last_reason = "the ball never reaches the hand (no hand contact within a period)"
                continue
            t_sec, x = sec
            t_sec = float(np.mod(t_sec, T))
            if gated:
                Px, _ = pmap(t_sec, x)
                if not np.linalg.norm(Px - x) < 1e-2:
                    last_reason = "no transient settles on a periodic orbit"
                    continue
            res = _newton(pmap, t_sec, x, fd_step, max_iterations, tol)
            if res.found:
                if continuation or res.spectral_radius < 1.0:
                    return res
                if unstable is None or res.spectral_radius < unstable.spectral_radius:
                    unstable = res
                continue
            last_reason = res.reason
        except EventSearchError as err:   # a grazing touch: this start decides nothing
            last_reason = f"an event search of the exact flow stopped at its iteration cap ({err})"
    return unstable if unstable is not None else last_reason


def _jacobian(pmap: _AnyPeriodMap, t_sec: float, x: np.ndarray, h: float) -> np.ndarray:
    J = np.zeros((2, 2))
    scales = np.array([1.0, 1.0])
    for k in range(2):
        dx = np.zeros(2)
        dx[k] = h * scales[k]
        xp, dp = pmap(t_sec, x + dx)
        xm, dm = pmap(t_sec, x - dx)
        J[:, k] = (xp - xm) / (2 * dx[k])
    return J


def _newton(pmap: _AnyPeriodMap, t_sec: float, x: np.ndarray, h: float, max_iterations: int,
            tol: float) -> PoincareResult:
    it = 0
    converged = False
    for it in range(1, max_iterations + 1):
        Px, xd = pmap(t_sec, x)
        G = Px - x
        if not np.all(np.isfinite(G)):
            return PoincareResult(found=False, reason="period map produced non-finite values", iterations=it)
        if np.linalg.norm(G) < tol:
            converged = True
            break
        J = _jacobian(pmap, t_sec, x, h)
        try:
            dx = np.linalg.solve(J - np.eye(2), -G)
        except np.linalg.LinAlgError:
            return PoincareResult(found=False, reason="singular Newton matrix (multiplier 1)", iterations=it)
        # Damped step: the map is only piecewise smooth globally.
        scale = min(1.0, 0.05 / max(abs(dx[0]), 1e-300), 0.5 / max(abs(dx[1]), 1e-300))
        x = x + scale * dx
        if x[0] - h < pmap.r_B:
            return PoincareResult(found=False, reason="Newton left the domain (ball below the floor)",
                                  iterations=it)
    Px, xd = pmap(t_sec, x)
    resid = float(np.linalg.norm(Px - x))
    capped = not converged and not resid < tol     # the cap, not the tolerance, ended the iteration
    cap_text = f"Newton stopped at its iteration cap ({max_iterations}) with |P(x)-x| = {resid:.2e} > tol = {tol:g}"
    if resid > max(tol, 1e-7):
        return PoincareResult(found=False, reason=cap_text if capped else
                              f"Newton did not converge (|P(x)-x| = {resid:.2e})",
                              iterations=it, residual=resid, capped=capped)
    J = _jacobian(pmap, t_sec, x, h)
    _, xd, rec = pmap.run(t_sec, x, pmap.T, record=True)
    impacts = int(round(xd[HybridBall1D.DISCRETE_N_IMPACTS]))
    contacts = _count_contacts(rec)
    resting = xd[HybridBall1D.DISCRETE_RESTING] > 0.5
    mult = np.linalg.eigvals(J)
    base: dict[str, Any] = dict(multipliers=mult, spectral_radius=float(np.max(np.abs(mult))), jacobian=J,
                                fixed_point=x, section_time=float(t_sec), residual=resid, iterations=it,
                                capped=capped, floor_impacts=impacts, hand_contacts=contacts)
    if resting:
        return PoincareResult(found=False, reason="converged to the ball at rest", **base)
    if impacts != 1 or contacts != 1:
        return PoincareResult(
            found=False, reason=f"periodic orbit is not a dribbling orbit ({impacts} floor impacts, "
                                f"{contacts} hand contacts per period)", **base)
    return PoincareResult(found=True, reason="dribbling orbit found" + (
        f" ({cap_text}; kept: below 1e-7)" if capped else ""), **base)


def orbit_trajectory(ball: BallParams, hand: HandParams, result: PoincareResult, *, dt: float = 2e-4,
                     start_at_floor_impact: bool = True, accuracy: float = 1e-10,
                     engine: str = "events") -> dict[str, np.ndarray]:
    """Sample one period of the orbit found by ``poincare_eigenvalues``.

    Returns arrays ``t`` (from 0 to T), ``t_abs`` (hand clock), ``z_ball, zdot_ball, z_hand,
    zdot_hand``. With ``start_at_floor_impact`` the period starts right after the floor impact
    (as in Fig. 11), otherwise at the section. ``engine``: "events" samples the exact flow,
    "drake" logs a simulation of the ``HybridBall1D`` diagram at ``accuracy``. The "events"
    engine raises ``exact_flow.EventSearchError`` if an event search on the orbit stops at its
    iteration cap (the orbit grazes the hand), instead of sampling a guessed event.
    """
    if not result.found:
        raise ValueError(f"no dribbling orbit to sample: {result.reason}")
    if engine == "events":
        return _orbit_by_events(ball, hand, result, dt, start_at_floor_impact)
    if engine != "drake":
        raise ValueError(f"engine = {engine!r} is not one of {ENGINES}")
    builder = DiagramBuilder()
    ball_sys, hand_sys = add_ball_and_hand(builder, ball, hand.with_(ramp_duration=0.0))
    log_b = LogVectorOutput(ball_sys.GetOutputPort("ball_state"), builder, dt)
    log_h = LogVectorOutput(hand_sys.get_output_port(), builder, dt)
    diagram = builder.Build()
    sim = make_simulator(diagram, accuracy=accuracy, integration_scheme="runge_kutta5", max_step_size=dt)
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
        restart(sim)
        sim.AdvanceTo(t_imp)
        x = bctx.get_continuous_state_vector().CopyToVector()
        t_start = t_imp
        log_b.FindMutableLog(ctx).Clear()
        log_h.FindMutableLog(ctx).Clear()
    ctx.SetTime(t_start)
    ball_sys.set_ball_state(bctx, *x)
    restart(sim)
    sim.AdvanceTo(t_start + hand.T)
    lb, lh = log_b.FindLog(ctx), log_h.FindLog(ctx)
    t_abs = lb.sample_times()
    return dict(t=t_abs - t_start, t_abs=t_abs, z_ball=lb.data()[0], zdot_ball=lb.data()[1],
                z_hand=lh.data()[0], zdot_hand=lh.data()[1])


def _orbit_by_events(ball: BallParams, hand: HandParams, result: PoincareResult, dt: float,
                     start_at_floor_impact: bool) -> dict[str, np.ndarray]:
    pmap = _EventPeriodMap(ball, hand)
    flow = pmap.flow
    t_start, x = result.section_time, np.asarray(result.fixed_point, float)
    zz, vv = float(x[0]), float(x[1])
    if start_at_floor_impact:
        t_imp = pmap.run(t_start, x, hand.T)[1][2]
        (zz, vv), _, _ = pmap.run(t_start, x, t_imp - 1e-7 - t_start)   # free flight to the floor:
        v_minus = -np.sqrt(vv * vv + 2.0 * ball.g * max(zz - ball.r_B, 0.0))   # (1), then (3)
        zz, vv, t_start = ball.r_B, -ball.COR * float(v_minus), t_imp
    n = int(round(hand.T / dt))
    t_abs = t_start + dt * np.arange(n + 1)
    z = np.empty(n + 1)
    v = np.empty(n + 1)
    z[0], v[0] = zz, vv
    phase = flow.phase_of(t_start, zz, vv)
    for k in range(1, n + 1):
        zz, vv, phase, *_ = flow.advance(t_abs[k - 1], zz, vv, phase, t_abs[k] - t_abs[k - 1])
        z[k], v[k] = zz, vv
    zh, zdh = periodic_hand_state(hand.with_(ramp_duration=0.0), t_abs)[:2]
    return dict(t=t_abs - t_start, t_abs=t_abs, z_ball=z, zdot_ball=v, z_hand=zh, zdot_hand=zdh)


def limit_cycle(ball: BallParams, hand: HandParams, *, previous: PoincareResult | None = None,
                dt: float = 2e-4, engine: str = "events") -> dict[str, Any] | None:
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
                                   initial_time=previous.section_time, engine=engine)
    if res is None or not res.found or res.spectral_radius >= 1.0:
        alt = poincare_eigenvalues(ball, hand, engine=engine)
        if alt.found and (res is None or not res.found or alt.spectral_radius < res.spectral_radius):
            res = alt
    if res is None or not res.found:
        return None
    return cycle_of_orbit(ball, hand, res, dt=dt, engine=engine)


def cycle_of_orbit(ball: BallParams, hand: HandParams, res: PoincareResult, *, dt: float = 2e-4,
                   engine: str = "events") -> dict[str, Any]:
    """``limit_cycle``'s dict for the orbit ``res`` found by ``poincare_eigenvalues``: the period
    from the floor impact (``orbit_trajectory``), the energy terms (46)-(49), ``poincare``,
    ``spectral_radius``, ``stable``, ``P_max``, ``F_max``. A function of ``res``'s fixed point and
    section time alone (how a journal of limit cycles rebuilds them, bit for bit)."""
    o: dict[str, Any] = dict(orbit_trajectory(ball, hand, res, dt=dt, engine=engine))
    o.update(energy_terms(ball, o["t"], o["z_ball"], o["zdot_ball"], o["z_hand"], o["zdot_hand"]))
    o["poincare"] = res
    o["spectral_radius"] = res.spectral_radius
    o["stable"] = bool(res.spectral_radius < 1.0)
    o["P_max"] = float(np.max(o["P_S"]))
    o["F_max"] = float(np.max(o["F"]))
    return o
