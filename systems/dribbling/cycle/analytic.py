"""The approximate analytic dribbling cycle (24)-(31), Section III-A of Haddadin et al. (T-RO 2018),
with the parabola fit (27)-(28), the time shift (29) and the cycle's error map (45)
(``AnalyticCycle.error_map``). The solver is vectorised over parameter grids (``solve_cycles``),
which the stability maps of ``systems.dribbling.cycle.stability`` use.

Conventions of the analytic cycle (Fig. 8). Cycle time ``t`` starts at the end of hand
contact (t1 = 0) with the ball state ``z_BI = [z_1BI, z_2BI]``, z_2BI < 0. Free flight (24) to
the floor at t2, impact (25), free flight (26) up to the hand at t3, hand contact until
t4 = T, where the state must return to ``z_BI``. The hand moves on its slow half-wave during
contact; in cycle time this half-wave starts at ``t_off`` (29), so that the hand is at the
ball top at t = T: ``z_H(t) = A sin(w1 (t - t_off)) + z0`` with
``t_off = (1 - p) T + arcsin((z_1BI + r_B - z0) / A) / w1``. (The paper's (29) also adds the
time shift t0 of (21); t0 only moves the cycle along absolute time and is accounted for in
``AnalyticCycle.t_separation``.)

Where the printed equations needed repair (documented, tested against simulation):
    * (28) is printed without a square; it is read as the least-squares fit of the parabola
      a + b (t - pi/(2 w))^2 to the slow half-wave over [0, pi/w].
    * (31) as printed omits the constant part ``z0 - r_B - g m_B/K_H`` of the particular
      solution and writes the sinusoid's argument as w (t - t3); the contact solution used here
      is the exact solution of (30) for the sine hand,
      ``z(t) = P(t) + C cos(c (t - t3)) + S sin(c (t - t3))``,
      ``P(t) = z0 - r_B - g/c^2 + Phi13 sin(w (t - t_off))``, ``Phi13 = c^2 A / (c^2 - w^2)``,
      whose C and S are the paper's Phi12 and Phi11 (they agree with the printed ones).
    * The fixed point ``z_HC(T) = z_BI`` is solved by Newton's method (the paper only states the
      condition).

The error map (45) lives in ``systems.dribbling.cycle.error_map``; energy (46)-(49) in
``systems.dribbling.cycle.energy``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle.energy import energy_terms
from systems.dribbling.cycle.error_map import compose_error_map, partial_error_maps, spectral_radius_2x2
from systems.dribbling.hand import HandParams, periodic_hand_state


class NoCycleError(ValueError):
    """The parameters admit no valid analytic dribbling cycle; ``condition`` says which check failed."""

    def __init__(self, condition: str, message: str):
        super().__init__(message)
        self.condition = condition


# Failure codes of the vectorised solver (index into CONDITIONS).
VALID = 0
CONDITIONS = {
    0: ("valid", "a valid cycle"),
    1: ("no_fixed_point", "Newton's method found no periodic solution z_HC(T) = z_BI"),
    2: ("separation_upwards", "the ball would leave the hand moving upwards (z_2BI >= 0)"),
    3: ("separation_outside_slow_wave",
        "separation height outside the descending slow half-wave (argument of arcsin in (29) not in [0, 1])"),
    4: ("no_hand_contact", "the rising ball does not reach the hand parabola (27)"),
    5: ("contact_outside_slow_wave", "hand contact would start outside the slow half-wave [t_off, T]"),
    6: ("resonance", "K_H/m_B equals w1^2: the contact solution (31) is singular"),
    7: ("contact_lost", "the ball loses hand contact before T (spring would pull)"),
    8: ("hand_hits_ball_in_flight", "the hand touches the ball during the flight phases"),
    9: ("ordering", "the transition times are not ordered 0 < t2 < t3 < T (or the ball starts below the floor)"),
    10: ("newton_cap", "Newton's method stopped at its iteration cap (40) before |z_HC(T) - z_BI| < 1e-10"),
    11: ("onset_not_converged", "the contact-onset search on the sine hand (onset='exact') stopped at its cap (16) "
                                "with the gap above 1e-9 m (the rising ball grazes the hand)"),
}

_NEWTON_ITERATIONS = 40
_NEWTON_TOL = 1e-10
_ONSET_ITERATIONS = 16
_ONSET_TOL = 1e-9
_CHECK_SAMPLES = 48
_GEOM_TOL = 1e-6


def parabola_fit(A: ArrayLike, omega: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares parabola (27)-(28) of the slow half-wave ``A sin(w t) + z0`` on [0, pi/w].

    Returns ``(a - z0, b)`` so that ``z_appr = a + b (t - pi/(2 w))^2``; vectorised.
    With u = t - pi/(2w), L = pi/(2w) the normal equations use the moments
    int u^0,2,4 du = 2L, 2L^3/3, 2L^5/5 and int cos(w u) u^0,2 du = 2/w, 2(L^2/w - 2/w^3).
    """
    A = np.asarray(A, dtype=float)
    w = np.asarray(omega, dtype=float)
    L = np.pi / (2.0 * w)
    m0, m2, m4 = 2 * L, 2 * L**3 / 3, 2 * L**5 / 5
    c0, c2 = 2.0 / w, 2.0 * (L**2 / w - 2.0 / w**3)
    det = m0 * m4 - m2 * m2
    a_rel = A * (m4 * c0 - m2 * c2) / det
    b = A * (m0 * c2 - m2 * c0) / det
    return a_rel, b


@dataclass
class CycleGrid:
    """Broadcast parameter arrays of the vectorised solver (ball m, r, COR, K, g; hand A, z0, T, p)."""

    m: np.ndarray
    r: np.ndarray
    COR: np.ndarray
    K: np.ndarray
    g: np.ndarray
    A: np.ndarray
    z0: np.ndarray
    T: np.ndarray
    p: np.ndarray

    @property
    def w1(self) -> np.ndarray:
        """Frequency of the slow half-wave pi / (p T) [rad/s]."""
        return np.pi / (self.p * self.T)

    @property
    def c(self) -> np.ndarray:
        """Contact frequency sqrt(K_H / m_B) [rad/s]."""
        return np.sqrt(self.K / self.m)


#: What ``solve_cycles`` returns per grid element: ``(x1, x2, m, code, rho)`` = z_1BI, z_2BI, the
#: intermediates of the period map by name, the failure code (``CONDITIONS``) and the spectral
#: radius of the error map (inf where no valid cycle).
CycleSolution = tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], np.ndarray, np.ndarray]


def _period_map(x1: np.ndarray, x2: np.ndarray, P: CycleGrid, onset: str) -> dict[str, np.ndarray]:
    """The analytic cycle map z_BI -> z_HC(T) and its intermediates (vectorised).

    ``x1, x2`` are trial values of z_1BI, z_2BI. Returns a dict of arrays.
    """
    r, g, A, z0, T, p = P.r, P.g, P.A, P.z0, P.T, P.p
    w1, c = P.w1, P.c
    cs = (x1 + r - z0) / A
    cs_cl = np.clip(cs, 0.0, 1.0)
    sigma_sep = p * T - np.arcsin(cs_cl) / w1          # slow-wave time at separation
    t_off = T - sigma_sep                                # (29): next slow wave starts here
    disc = np.maximum(x2 * x2 + 2.0 * g * (x1 - r), 0.0)
    s = np.sqrt(disc)
    t2 = (x2 + s) / g                                    # (24) meets z = r_B
    v2m = -s
    v2p = P.COR * s                                      # (25)
    # Contact onset with the parabola (27).
    a_rel, b = parabola_fit(A, w1)
    a = z0 + a_rel
    t_m = t_off + np.pi / (2.0 * w1)
    D = t2 - t_m
    alpha = -0.5 * g - b
    beta = v2p - 2.0 * b * D
    gamma = 2.0 * r - a - b * D * D
    disc2 = beta * beta - 4.0 * alpha * gamma
    sq = np.sqrt(np.maximum(disc2, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        small = np.abs(alpha) < 1e-12
        safe_alpha = np.where(small, 1.0, alpha)
        r1 = np.where(small, -gamma / np.where(beta == 0, 1.0, beta), (-beta - sq) / (2 * safe_alpha))
        r2 = np.where(small, np.inf, (-beta + sq) / (2 * safe_alpha))
    r1 = np.where(r1 > 0, r1, np.inf)
    r2 = np.where(r2 > 0, r2, np.inf)
    tau3 = np.minimum(r1, r2)
    has_contact = (disc2 >= 0) & np.isfinite(tau3)
    tau3 = np.where(has_contact, tau3, 0.5 * (T - t2))
    onset_gap = np.zeros(np.shape(tau3))
    if onset == "exact":
        # Refine the onset on the true sine hand (Newton on the gap, started at the parabola root,
        # steps of at most 50 ms), each point until its step is below 1e-13 s or at the cap;
        # ``onset_gap`` keeps the gap left, which ``_classify`` checks (a capped search is no onset).
        # Points where the parabola has no contact are refused as "no_hand_contact" anyway.
        t2b, v2b, Ab, z0b, w1b, toffb, rb, gb, tau3, hc = (np.array(x, dtype=float).ravel() for x in np.broadcast_arrays(
            t2, v2p, A, z0, w1, t_off, r, g, tau3, has_contact))
        act = np.flatnonzero(hc > 0.5)
        for _ in range(_ONSET_ITERATIONS):
            if act.size == 0:
                break
            ta = tau3[act]
            zb = rb[act] + v2b[act] * ta - 0.5 * gb[act] * ta * ta
            vb = v2b[act] - gb[act] * ta
            ph = w1b[act] * (t2b[act] + ta - toffb[act])
            gap = zb + rb[act] - (Ab[act] * np.sin(ph) + z0b[act])
            dgap = vb - Ab[act] * w1b[act] * np.cos(ph)
            step = np.clip(np.where(np.abs(dgap) > 1e-9, gap / np.where(dgap == 0, 1.0, dgap), 0.0), -0.05, 0.05)
            tau3[act] = ta - step
            act = act[np.abs(step) > 1e-13]
        tau3 = tau3.reshape(np.shape(onset_gap))
        t3 = t2 + tau3
        onset_gap = (r + v2p * tau3 - 0.5 * g * tau3 * tau3) + r - (A * np.sin(w1 * (t3 - t_off)) + z0)
    elif onset != "parabola":
        raise ValueError(f"onset = {onset!r} is not one of ('parabola', 'exact')")
    t3 = t2 + tau3
    z3 = r + v2p * tau3 - 0.5 * g * tau3 * tau3
    v3 = v2p - g * tau3
    # Contact (30)-(31), exact solution for the sine hand.
    den = c * c - w1 * w1
    with np.errstate(divide="ignore", invalid="ignore"):
        phi13 = np.where(np.abs(den) > 1e-9, c * c * A / den, 0.0)
    const = z0 - r - g / (c * c)
    ph3 = w1 * (t3 - t_off)
    phT = w1 * (T - t_off)
    Pc3 = const + phi13 * np.sin(ph3)
    Pd3 = phi13 * w1 * np.cos(ph3)
    C = z3 - Pc3
    S = (v3 - Pd3) / c
    dt = T - t3
    zT = const + phi13 * np.sin(phT) + C * np.cos(c * dt) + S * np.sin(c * dt)
    vT = phi13 * w1 * np.cos(phT) - C * c * np.sin(c * dt) + S * c * np.cos(c * dt)
    return dict(cs=cs, t_off=t_off, sigma_sep=sigma_sep, t2=t2, v2m=v2m, v2p=v2p, t3=t3, z3=z3,
                v3=v3, zT=zT, vT=vT, C=C, S=S, phi13=phi13, const=const, has_contact=has_contact,
                den=den, a=a, b=b, F1=zT - x1, F2=vT - x2, onset_gap=onset_gap)


def _newton(x1: ArrayLike, x2: ArrayLike, P: CycleGrid,
            onset: str) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Vectorised damped Newton on F(z_BI) = z_HC(T) - z_BI with a finite-difference Jacobian.

    Works on 1-D arrays; converged points leave the active set, so each iteration only
    evaluates the map where it is still needed. Returns ``(x1, x2, m, capped)``, ``capped``
    the points still iterating at the cap ``_NEWTON_ITERATIONS``."""
    h = 1e-7
    x1 = np.array(x1, dtype=float)
    x2 = np.array(x2, dtype=float)
    fields = ("m", "r", "COR", "K", "g", "A", "z0", "T", "p")
    active = np.arange(x1.size)
    for _ in range(_NEWTON_ITERATIONS):
        if active.size == 0:
            break
        sub = CycleGrid(*[getattr(P, f)[active] for f in fields])
        a1, a2 = x1[active], x2[active]
        m = _period_map(a1, a2, sub, onset)
        F1, F2 = m["F1"], m["F2"]
        done = np.abs(F1) + np.abs(F2) < _NEWTON_TOL
        ma = _period_map(a1 + h, a2, sub, onset)
        mb = _period_map(a1, a2 + h, sub, onset)
        J11 = (ma["F1"] - F1) / h
        J21 = (ma["F2"] - F2) / h
        J12 = (mb["F1"] - F1) / h
        J22 = (mb["F2"] - F2) / h
        det = J11 * J22 - J12 * J21
        ok = np.abs(det) > 1e-14
        det = np.where(ok, det, 1.0)
        d1 = np.where(ok, (J22 * F1 - J12 * F2) / det, 0.0)
        d2 = np.where(ok, (-J21 * F1 + J11 * F2) / det, 0.0)
        # Damping: limit the step (Newton may leave the domain where the map is smooth).
        scale = np.minimum(1.0, np.minimum(0.05 / (np.abs(d1) + 1e-300), 0.5 / (np.abs(d2) + 1e-300)))
        step = ~done & np.isfinite(d1) & np.isfinite(d2)
        x1[active[step]] = a1[step] - scale[step] * d1[step]
        x2[active[step]] = a2[step] - scale[step] * d2[step]
        active = active[step & ok]
    m = _period_map(x1, x2, P, onset)
    capped = np.zeros(x1.size, bool)
    capped[active] = True
    return x1, x2, m, capped


def _exact_hand(P: CycleGrid, sigma_sep: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Exact hand (22) at cycle times ``t`` (t0 = 0 frame: slow wave k starts at -sigma_sep)."""
    ts = np.mod(sigma_sep + t, P.T)
    slow = ts <= P.p * P.T
    w1 = P.w1
    w2 = np.pi / ((1 - P.p) * P.T)
    q = w1 / w2
    z = np.where(slow, P.A * np.sin(w1 * ts), -q * P.A * np.sin(w2 * (ts - P.p * P.T))) + P.z0
    return z


def _classify(x1: np.ndarray, x2: np.ndarray, m: dict[str, np.ndarray], P: CycleGrid, onset: str,
              capped: np.ndarray | None = None) -> np.ndarray:
    """Failure code per element (0 = valid) of the Newton results (``capped``: the points
    Newton left at its iteration cap)."""
    code = np.zeros(np.broadcast(x1, x2).shape, dtype=int)

    def mark(cond: np.ndarray, k: int) -> None:
        nonlocal code
        code = np.where((code == 0) & cond, k, code)

    F = np.abs(m["F1"]) + np.abs(m["F2"])
    mark(~np.isfinite(F) | (F > 1e-7), 1)
    if capped is not None:   # the cap, not the tolerance, ended Newton there
        mark(capped & ~(F < _NEWTON_TOL), 10)
    mark(~(F < _NEWTON_TOL), 1)    # left Newton unconverged (singular Jacobian, non-finite step)
    mark(np.abs(m["onset_gap"]) > _ONSET_TOL, 11)
    mark(np.abs(m["den"]) <= 1e-9, 6)
    mark(x2 >= 0.0, 2)
    mark((m["cs"] < 0.0) | (m["cs"] > 1.0), 3)
    mark(x1 < P.r, 9)
    mark(~m["has_contact"], 4)
    t2, t3, T, t_off = m["t2"], m["t3"], P.T, m["t_off"]
    mark(~((t2 > 0) & (t3 > t2) & (t3 < T)), 9)
    mark((t3 < t_off - 1e-9) | (t3 > T), 5)
    # Contact phase: compression >= 0 on (t3, T) and the ball leaves the hand at T.
    s = np.linspace(0.0, 1.0, _CHECK_SAMPLES)[1:-1]
    shape = np.broadcast(x1, x2).shape
    ex = (slice(None),) + (None,) * len(shape)
    tc = t3[None] + s[ex] * (T - t3)[None]
    c = P.c
    zc = (m["const"][None] + m["phi13"][None] * np.sin(P.w1[None] * (tc - t_off[None]))
          + m["C"][None] * np.cos(c[None] * (tc - t3[None])) + m["S"][None] * np.sin(c[None] * (tc - t3[None])))
    zh = P.A[None] * np.sin(P.w1[None] * (tc - t_off[None])) + P.z0[None]
    compression = zc + P.r[None] - zh
    mark(np.any(compression < -_GEOM_TOL * 10, axis=0), 7)
    vH_T = P.A * P.w1 * np.cos(P.w1 * (T - t_off))
    mark(m["vT"] - vH_T > 1e-9, 7)
    # Flight phases: ball top below the exact hand on (0, t_off) (and on (0, t3) for exact onset).
    t_end = t3 if onset == "exact" else np.minimum(t_off, t3)
    tf = s[ex] * t_end[None]
    before = tf <= t2[None]
    zb = np.where(before,
                  x1[None] + x2[None] * tf - 0.5 * P.g[None] * tf * tf,
                  P.r[None] + m["v2p"][None] * (tf - t2[None]) - 0.5 * P.g[None] * (tf - t2[None]) ** 2)
    zhf = _exact_hand(CycleGrid(*[np.asarray(v)[None] for v in (P.m, P.r, P.COR, P.K, P.g, P.A, P.z0, P.T, P.p)]),
                      m["sigma_sep"][None], tf)
    mark(np.any(zb + P.r[None] - zhf > 1e-4, axis=0), 8)
    return code


def _initial_guesses(P: CycleGrid) -> list[tuple[np.ndarray, np.ndarray]]:
    """Starting points (z_1BI, z_2BI) for Newton: separation heights on the descending slow
    wave and ball speeds above the hand's, ordered by how often they converge to a valid cycle
    on the Fig. 15 grids."""
    guesses = []
    for cs, fac in ((0.3, 2.0), (0.6, 2.0), (0.3, 3.0), (0.85, 3.0), (0.6, 3.0), (0.3, 1.2),
                    (0.85, 2.0), (0.6, 1.2), (0.85, 1.2)):
        x1 = P.z0 - P.r + cs * P.A
        vh = P.A * P.w1 * np.sqrt(1 - cs * cs)
        guesses.append((x1, -fac * vh - 0.3))
    return guesses


def solve_cycles(P: CycleGrid, onset: str, variant: str = "paper") -> tuple[CycleSolution, CycleGrid]:
    """Solve the cycle for every grid element: Newton from the first start, then from the next
    starts only where no valid cycle was found yet (distinct valid cycles from different starts
    occur at < 0.5 % of the Fig. 15 grid points; the first valid one is kept).
    Returns ((x1, x2, m, code, rho), P broadcast)."""
    fields = ("m", "r", "COR", "K", "g", "A", "z0", "T", "p")
    shape = np.broadcast(*[getattr(P, f) for f in fields]).shape
    Pb = CycleGrid(*[np.broadcast_to(np.asarray(getattr(P, f), dtype=float), shape) for f in fields])
    flat = CycleGrid(*[np.ascontiguousarray(getattr(Pb, f)).ravel() for f in fields])
    n = int(np.prod(shape)) if shape else 1
    x1 = np.full(n, np.nan)
    x2 = np.full(n, np.nan)
    code = np.full(n, -1, dtype=int)
    m_all: dict[str, np.ndarray] = {}
    todo = np.arange(n)
    for g1, g2 in _initial_guesses(flat):
        if todo.size == 0:
            break
        sub = CycleGrid(*[getattr(flat, f)[todo] for f in fields])
        y1, y2, m, capped = _newton(np.broadcast_to(g1, (n,))[todo], np.broadcast_to(g2, (n,))[todo], sub, onset)
        c = _classify(y1, y2, m, sub, onset, capped)
        if not m_all:
            m_all = {k: np.full(n, np.nan) for k in m}
        # Keep valid results, and for still-invalid points the "most advanced" failure code.
        take = (c == VALID) | (c > code[todo])
        idx = todo[take]
        x1[idx], x2[idx], code[idx] = y1[take], y2[take], c[take]
        for k in m:
            m_all[k][idx] = np.asarray(m[k], dtype=float)[take]
        todo = todo[c != VALID]
    m_all["has_contact"] = m_all["has_contact"] > 0.5
    maps = partial_error_maps(m_all, flat)
    rho = spectral_radius_2x2(compose_error_map(maps, variant))
    rho = np.where(code == VALID, rho, np.inf)
    m_out = {k: v.reshape(shape) for k, v in m_all.items()}
    return (x1.reshape(shape), x2.reshape(shape), m_out, code.reshape(shape), rho.reshape(shape)), Pb


def cycle_grid(ball: BallParams, hand: HandParams, **overrides: ArrayLike) -> CycleGrid:
    """The ``CycleGrid`` of ``ball`` and ``hand``, with ``overrides`` (field name -> array, e.g.
    ``A=``, ``T=`` grids) in place of their values."""
    vals: dict[str, ArrayLike] = dict(m=ball.m_B, r=ball.r_B, COR=ball.COR, K=ball.K_H, g=ball.g,
                A=hand.A, z0=hand.z0, T=hand.T, p=hand.p)
    vals.update(overrides)
    return CycleGrid(**{k: np.asarray(v, dtype=float) for k, v in vals.items()})


@dataclass
class AnalyticCycle:
    """The approximate analytic dribbling cycle (24)-(31) and its error map (45).

    Times are cycle times (t1 = 0 at the end of hand contact). States are ``[z_B, zdot_B]``.

    Attributes:
        t2: floor impact time; t3: start of hand contact; T: period (= t4).
        t_off: start of the hand's slow half-wave in cycle time, eq. (29).
        t_separation: absolute time (hand-trajectory clock, including t0) of a separation
            instant, i.e. where cycle time 0 lies on the simulation clock (mod T).
        z_BI, z_BII_minus, z_BII_plus, z_BIII, z_BIV: states at I-IV (Fig. 8).
        parabola: (a, b) of (27).
        onset: "parabola" (paper) or "exact" (contact onset solved on the sine hand).
    """

    ball: BallParams
    hand: HandParams
    t2: float
    t3: float
    T: float
    t_off: float
    t_separation: float
    z_BI: np.ndarray
    z_BII_minus: np.ndarray
    z_BII_plus: np.ndarray
    z_BIII: np.ndarray
    z_BIV: np.ndarray
    parabola: tuple[float, float]
    onset: str
    _contact: dict[str, float] = field(repr=False, default_factory=dict)

    @property
    def states(self) -> dict[str, np.ndarray]:
        """States at the instants of Fig. 8: keys "I", "II-", "II+", "III", "IV"."""
        return {"I": self.z_BI, "II-": self.z_BII_minus, "II+": self.z_BII_plus,
                "III": self.z_BIII, "IV": self.z_BIV}

    @property
    def times(self) -> dict[str, float]:
        """Transition times of Fig. 8 (cycle time): t1 = 0, t2, t3, t4 = T."""
        return {"t1": 0.0, "t2": self.t2, "t3": self.t3, "t4": self.T}

    # ---- error map ----------------------------------------------------------------------
    def partial_maps(self) -> dict[str, np.ndarray]:
        """The partial maps ``{"35", "40", "40_saltation", "43", "44"}`` as 2x2 arrays."""
        m = dict(t2=np.float64(self.t2), t3=np.float64(self.t3), v2m=np.float64(self.z_BII_minus[1]))
        P = cycle_grid(self.ball, self.hand)
        M35, M40, S40, M43, M44 = partial_error_maps(m, P)
        return {"35": M35, "40": M40, "40_saltation": S40, "43": M43, "44": M44}

    def error_map(self, variant: str = "paper") -> np.ndarray:
        """IV_M_I of (45) = M44 M43 M40 M35 (``variant="paper"``), or with the exact impact
        (saltation) matrix instead of (40) (``variant="saltation"``)."""
        maps = self.partial_maps()
        floor = {"paper": maps["40"], "saltation": maps["40_saltation"]}
        if variant not in floor:
            raise ValueError(f"variant = {variant!r} is not one of ('paper', 'saltation')")
        return maps["44"] @ maps["43"] @ floor[variant] @ maps["35"]

    def eigenvalues(self, variant: str = "paper") -> np.ndarray:
        """Eigenvalues of ``error_map(variant)``; the cycle is stable if all |lambda| < 1."""
        return np.linalg.eigvals(self.error_map(variant))

    def spectral_radius(self, variant: str = "paper") -> float:
        return float(np.max(np.abs(self.eigenvalues(variant))))

    def is_stable(self, variant: str = "paper") -> bool:
        return self.spectral_radius(variant) < 1.0

    # ---- trajectories -------------------------------------------------------------------
    def ball_state(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Ball ``(z_B, zdot_B)`` of the analytic cycle at cycle times ``t`` in [0, T]."""
        t = np.asarray(t, dtype=float)
        b, x1, x2 = self.ball, self.z_BI[0], self.z_BI[1]
        g, r = b.g, b.r_B
        v2p = self.z_BII_plus[1]
        k = self._contact
        c = b.contact_frequency
        w1 = self.hand.omega1
        f1 = t <= self.t2
        f2 = (t > self.t2) & (t < self.t3)
        tau = t - self.t2
        tc = t - self.t3
        ph = w1 * (t - self.t_off)
        zc = k["const"] + k["phi13"] * np.sin(ph) + k["C"] * np.cos(c * tc) + k["S"] * np.sin(c * tc)
        vc = k["phi13"] * w1 * np.cos(ph) - k["C"] * c * np.sin(c * tc) + k["S"] * c * np.cos(c * tc)
        z = np.where(f1, x1 + x2 * t - 0.5 * g * t * t, np.where(f2, r + v2p * tau - 0.5 * g * tau * tau, zc))
        v = np.where(f1, x2 - g * t, np.where(f2, v2p - g * tau, vc))
        return z, v

    def hand_state(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact hand (22) ``(z, zdot, zddot)`` at cycle times ``t``."""
        return periodic_hand_state(self.hand, self.t_separation + np.asarray(t, dtype=float))

    def sample(self, n: int = 1001) -> dict[str, np.ndarray]:
        """Arrays over one cycle: t, z_ball, zdot_ball, z_hand, zdot_hand (exact sine hand)."""
        t = np.linspace(0.0, self.T, int(n))
        z, v = self.ball_state(t)
        zh, zhd, _ = self.hand_state(t)
        return dict(t=t, z_ball=z, zdot_ball=v, z_hand=zh, zdot_hand=zhd)

    def energy(self, n: int = 2001) -> dict[str, np.ndarray]:
        """E_B, E_S, W_S, P_S along the cycle, eqs. (46)-(49) (see ``energy_terms``)."""
        s = self.sample(n)
        out = energy_terms(self.ball, s["t"], s["z_ball"], s["zdot_ball"], s["z_hand"], s["zdot_hand"])
        out.update(s)
        return out

    @property
    def contact_duration(self) -> float:
        return self.T - self.t3


def analytic_cycle(ball: BallParams = BallParams(), hand: HandParams = HandParams(), *,
                   onset: str = "parabola") -> AnalyticCycle:
    """The paper's approximate analytic periodic solution, eqs. (24)-(31), and its error map.

    Args:
        ball, hand: model parameters (``hand.ramp_duration`` is ignored: the cycle is periodic).
        onset: "parabola" (the paper: contact onset from the parabola (27)-(28)) or "exact"
            (onset solved on the sine hand; removes the parabola approximation).

    Raises:
        NoCycleError (a ValueError): the parameters admit no valid cycle; ``.condition``
        names the failed check (see ``CONDITIONS``).
    """
    if not isinstance(ball, BallParams) or not isinstance(hand, HandParams):
        raise ValueError("analytic_cycle(ball, hand) needs a BallParams and a HandParams")
    (x1, x2, m, codes, rho), P = solve_cycles(cycle_grid(ball, hand), onset)
    code = int(codes)
    if code != VALID:
        name, text = CONDITIONS[code]
        raise NoCycleError(
            name, f"no valid dribbling cycle for K_H={ball.K_H:g} N/m, A={hand.A:g} m, "
                  f"z0={hand.z0:g} m, T={hand.T:g} s, p={hand.p:g}: {text}")
    f = {k: float(np.asarray(v)) for k, v in m.items()}
    z1, z2 = float(x1), float(x2)
    t_sep = hand.t0 + f["sigma_sep"]
    t2, t3 = f["t2"], f["t3"]
    return AnalyticCycle(
        ball=ball, hand=hand, t2=t2, t3=t3, T=hand.T, t_off=f["t_off"], t_separation=t_sep,
        z_BI=np.array([z1, z2]),
        z_BII_minus=np.array([ball.r_B, f["v2m"]]),
        z_BII_plus=np.array([ball.r_B, f["v2p"]]),
        z_BIII=np.array([f["z3"], f["v3"]]),
        z_BIV=np.array([f["zT"], f["vT"]]),
        parabola=(f["a"], f["b"]), onset=onset,
        _contact=dict(const=f["const"], phi13=f["phi13"], C=f["C"], S=f["S"]))
