"""Closed-form flow of the 1-DoF dribbling ball (1)-(3) of Haddadin et al. (T-RO 2018) for the
known hand trajectory (21)-(23) with the optional fifth-order ramp-in (Fig. 20).

The hand ``z(t)`` (``systems.dribbling.hand``) is piecewise simple: a quintic polynomial on the
ramp ``[0, ramp_duration)``, then sine half-waves ``z0 + B sin(w (t - t_p))`` of (22) with
``(B, w) = (A, w1)`` on the slow and ``(-q A, w2)`` on the fast half-wave. On each piece and in
each phase of Fig. 3 the ball has an exact solution:

* free flight (1): the parabola ``z + zdot s - g s^2 / 2``; the floor root in closed form;
* hand contact (2): ``zddot + c^2 z = c^2 (z(t) - r_B) - g`` with ``c^2 = K_H / m_B`` (the
  exact solution of which (31) is the paper's form for the parabola onset). For a sine piece,
  with ``y = z_B - K``, ``K = z0 - r_B - g / c^2``, ``psi = w (t_a - t_p)``::

      y(s) = y_a cos(cs) + (ydot_a / c) sin(cs) + c B J(s)
      J(s) = 1/2 [ (sin(cs - psi) + sin(ws + psi)) / (c + w)
                   - s cos((w + c) s / 2 + psi) sinc((w - c) s / 2) ]

  (Duhamel's integral of ``c^2 B sin(w tau + psi)``; the sinc form has no 1 / (c - w), so it
  holds at resonance ``c = w`` as well). For the ramp's polynomial ``P`` the particular
  solution is ``P - P''/c^2 + P''''/c^4 - r_B - g/c^2``.
* floor impact (3): ``zdot+ = -COR zdot-``, and the switch to RESTING below ``v_rest`` (the
  Zeno completion of ``HybridBall1D``).

Events are the roots of the hand gap ``d = z_B + r_B - z(t)`` (contact starts when ``d``
rises through 0, ends when it falls through 0) and of the floor gap ``z_B - r_B``. They are
found by conservative advancement: with ``u`` the distance to the guard (``u > 0`` before it)
and ``M`` a bound of ``-u''`` over a window (from the closed forms: hand acceleration
``|B| w^2`` or the ramp's ``max |P''|``, and in contact the amplitude bound of ``y``), ``u``
cannot vanish before the smallest positive root of ``u + u' s - M s^2 / 2``. Stepping by that
root never steps over an event and converges quadratically onto a transversal one, to
round-off (event times to about 1e-15 s relative to the gap's rate). In hand contact the bound
comes from the deviation ``e = y - B sin(w s + psi)`` of the ball from the hand, which obeys
``e'' + c^2 e = B w^2 sin(w s + psi)``: ``d = e - g/c^2`` and ``|e| <= E0 + |B| w^2 L / c`` over a
window ``L`` (``E0`` the amplitude of the free oscillation from ``(e, e')`` at the window start),
a bound of the compression itself rather than of the ball's height above the hand's centre (that
one was 1e5 times too loose at K_H = 1e5 N/m and ran the contact-end search into its cap).

A search that has not decided within ``_MAX_ITER`` steps of one window (a grazing touch, where
the advancement converges only geometrically) raises ``EventSearchError`` with the state it
stopped at; no event is reported for it. ``ExactBall1D`` lets it propagate (the simulation
stops with that error); the Poincare search (``systems.dribbling.cycle.poincare``) drops the start
or scan seed that met it and says so in its ``reason``.

``BallFlow.advance`` is used by the 1 kHz ``ExactBall1D`` (one sample period per call) and,
jumping from event to event over whole periods, by the Poincare route
(``systems.dribbling.cycle.poincare``, ``engine="events"``).
"""
from __future__ import annotations

import math

from systems.dribbling.ball1d import BallParams, BallPhase
from systems.dribbling.hand import HandParams, ramp_coefficients

FLIGHT = int(BallPhase.FREE_FLIGHT)
CONTACT = int(BallPhase.HAND_CONTACT)
RESTING = int(BallPhase.RESTING)

#: event kinds recorded by ``BallFlow.advance(events=...)``
CONTACT_START, CONTACT_END, FLOOR_IMPACT, REST = "contact_start", "contact_end", "floor_impact", "rest"

_POLY, _SINE = 0, 1
_MAX_ITER = 200          # conservative-advancement steps per window before the search gives up
_U_TOL = 1e-14           # [m] distance at which a guard counts as reached


class EventSearchError(RuntimeError):
    """A guard search of ``BallFlow`` reached its iteration cap without finding the event or
    ruling it out in its window (a grazing touch of the hand, or a bound too loose).

    Attributes:
        search: ``CONTACT_START`` (the flight's search for the hand) or ``CONTACT_END`` (the
            contact's search for separation or the floor).
        t, z, zdot: time [s] and ball state [m, m/s] where the search stopped.
        distance: the distance to the guard there [m] (> 0: not reached).
        iterations: the cap ``_MAX_ITER``.
    """

    def __init__(self, search: str, t: float, z: float, zdot: float, distance: float, iterations: int):
        t, z, zdot, distance = float(t), float(z), float(zdot), float(distance)
        self.search, self.t, self.z, self.zdot = search, t, z, zdot
        self.distance, self.iterations = distance, int(iterations)
        super().__init__(
            f"BallFlow: the {search} search stopped at its cap of {iterations} steps at t = {t!r} s "
            f"(z_B = {z!r} m, zdot_B = {zdot!r} m/s, {distance:.3e} m from the guard): no event is "
            "reported (a grazing touch of the hand?)")


def _safe_step(u, du, M):
    """The smallest positive root of ``u + du s - M s^2 / 2`` (``M >= 0``), inf if none."""
    if u <= 0.0:
        return 0.0
    if M <= 0.0:
        return math.inf if du >= 0.0 else u / -du
    disc = math.sqrt(du * du + 2.0 * M * u)
    if du <= 0.0:
        return 2.0 * u / (disc - du)
    return (du + disc) / M


def _sinc(d):
    return math.sin(d) / d if abs(d) > 1e-6 else 1.0 - d * d / 6.0


class BallFlow:
    """Exact event-driven flow of the ball (1)-(3) driven by the hand ``HandParams`` (22)-(23).

    ``advance(t, z, zdot, phase, duration)`` returns the state ``duration`` later and what
    happened on the way; ``hand_z(t)``, ``hand_zdot(t)`` evaluate the hand (the same function
    as ``HandTrajectory``).
    """

    def __init__(self, ball: BallParams, hand: HandParams):
        if not isinstance(ball, BallParams) or not isinstance(hand, HandParams):
            raise ValueError("BallFlow(ball, hand) needs a BallParams and a HandParams")
        self.ball, self.hand = ball, hand
        self._r, self._g, self._cor, self._v_rest = ball.r_B, ball.g, ball.COR, ball.v_rest
        self._K_H = ball.K_H
        c = math.sqrt(ball.K_H / ball.m_B)
        self._c, self._c2 = c, c * c
        self._z0, self._A, self._T, self._t0 = hand.z0, hand.A, hand.T, hand.t0
        self._pT = hand.p * hand.T
        self._w1, self._w2, self._qA = hand.omega1, hand.omega2, hand.q * hand.A
        self._window = 1.0 / c   # contact windows short enough for a tight amplitude bound
        coef = ramp_coefficients(hand)
        self._tr = hand.ramp_duration if coef is not None else -math.inf
        if coef is not None:
            P = [float(v) for v in coef]
            d1 = [k * P[k] for k in range(1, 6)]
            d2 = [k * d1[k] for k in range(1, 5)]
            d3 = [k * d2[k] for k in range(1, 4)]
            d4 = [k * d3[k] for k in range(1, 3)]
            d5 = [d4[1]]
            c2, c4 = self._c2, self._c2 * self._c2
            # particular solution x_p = P - P''/c^2 + P''''/c^4 - r_B - g/c^2 (ascending powers)
            xp = list(P)
            for k, a in enumerate(d2):
                xp[k] -= a / c2
            for k, a in enumerate(d4):
                xp[k] += a / c4
            xp[0] -= self._r + self._g / c2
            xpd = [d1[k] - (d3[k] / c2 if k < 3 else 0.0) + (d5[0] / c4 if k == 0 else 0.0) for k in range(5)]
            tr = self._tr
            p2max = sum(abs(a) * tr ** k for k, a in enumerate(d2))
            p4max = sum(abs(a) * tr ** k for k, a in enumerate(d4))
            self._ramp: tuple[list[float], list[float], list[float], list[float], float, float] | None = (
                P, d1, xp, xpd, p2max, p4max)
        else:
            self._ramp = None

    # ---- the hand -------------------------------------------------------------------------
    def _piece(self, t):
        """(kind, t_start, t_end, B, w) of the hand piece that holds ``t`` (``t < t_end``)."""
        if t < self._tr:
            return _POLY, -math.inf, self._tr, 0.0, 0.0
        T, pT = self._T, self._pT
        base = self._t0 + math.floor((t - self._t0) / T) * T
        while True:
            if t < base:
                base -= T
            elif t < base + pT:
                return _SINE, base, base + pT, self._A, self._w1
            elif t < base + T:
                return _SINE, base + pT, base + T, -self._qA, self._w2
            else:
                base += T

    def _hand(self, piece, t):
        """Hand position and velocity on ``piece`` at ``t``."""
        kind, tp, _, B, w = piece
        if kind == _SINE:
            a = w * (t - tp)
            return self._z0 + B * math.sin(a), B * w * math.cos(a)
        assert self._ramp is not None, "a ramp piece exists only with a ramp"
        P, d1 = self._ramp[0], self._ramp[1]
        z = P[0] + t * (P[1] + t * (P[2] + t * (P[3] + t * (P[4] + t * P[5]))))
        zd = d1[0] + t * (d1[1] + t * (d1[2] + t * (d1[3] + t * d1[4])))
        return z, zd

    def hand_z(self, t: float) -> float:
        return self._hand(self._piece(t), t)[0]

    def hand_zdot(self, t: float) -> float:
        return self._hand(self._piece(t), t)[1]

    def gap(self, t: float, z: float) -> float:
        """Spring compression d = z_B + r_B - z(t) (positive in hand contact)."""
        return z + self._r - self.hand_z(t)

    def phase_of(self, t: float, z: float, zdot: float) -> int:
        """The phase a state is in (as ``HybridBall1D``'s ``phase`` output: contact iff d > 0)."""
        return CONTACT if self.gap(t, z) > 0.0 else FLIGHT

    # ---- closed forms within one phase ----------------------------------------------------
    def _contact_solution(self, piece, ta, xa, va):
        """A function s -> (z_B, zdot_B) at ta + s in hand contact on ``piece``, and the bound
        of the compression over a window of length ``L`` (a function of L)."""
        c, c2 = self._c, self._c2
        kind, tp, _, B, w = piece
        if kind == _SINE:
            K = self._z0 - self._r - self._g / c2
            psi = w * (ta - tp)
            y0, v0 = xa - K, va
            cB, cpw, half_wpc, half_wmc = c * B, c + w, 0.5 * (w + c), 0.5 * (w - c)

            def at(s):
                cs, sn = math.cos(c * s), math.sin(c * s)
                a = half_wpc * s + psi
                sc = s * _sinc(half_wmc * s)
                J = 0.5 * ((math.sin(c * s - psi) + math.sin(w * s + psi)) / cpw - math.cos(a) * sc)
                Jp = 0.5 * ((c * math.cos(c * s - psi) + w * math.cos(w * s + psi)) / cpw
                            - math.cos(c * s + psi) + w * math.sin(a) * sc)
                return K + y0 * cs + v0 / c * sn + cB * J, -c * y0 * sn + v0 * cs + cB * Jp

            # d = e - g/c^2 with e = y - B sin(w s + psi): e'' + c^2 e = B w^2 sin(w s + psi), so
            # |e(s)| <= E0 + |B| w^2 s / c (free oscillation plus Duhamel's integral of the forcing)
            e0, ed0 = y0 - B * math.sin(psi), v0 - B * w * math.cos(psi)
            E0 = math.sqrt(e0 * e0 + (ed0 / c) ** 2)
            acc = abs(B) * w * w

            def dmax(L):
                return max(0.0, E0 + acc * L / c - self._g / c2)

            return at, dmax, acc
        assert self._ramp is not None, "a ramp piece exists only with a ramp"
        _, _, xp, xpd, p2max, p4max = self._ramp
        xpa = xp[0] + ta * (xp[1] + ta * (xp[2] + ta * (xp[3] + ta * (xp[4] + ta * xp[5]))))
        xpda = xpd[0] + ta * (xpd[1] + ta * (xpd[2] + ta * (xpd[3] + ta * xpd[4])))
        y0, v0 = xa - xpa, va - xpda

        def at_ramp(s):
            t = ta + s
            cs, sn = math.cos(c * s), math.sin(c * s)
            x = xp[0] + t * (xp[1] + t * (xp[2] + t * (xp[3] + t * (xp[4] + t * xp[5]))))
            xd = xpd[0] + t * (xpd[1] + t * (xpd[2] + t * (xpd[3] + t * xpd[4])))
            return x + y0 * cs + v0 / c * sn, xd - c * y0 * sn + v0 * cs

        R0 = math.sqrt(y0 * y0 + (v0 / c) ** 2)
        bound = R0 + p2max / c2 + p4max / (c2 * c2) + self._g / c2
        return at_ramp, (lambda L: bound), p2max

    def _hand_acc_bound(self, piece):
        kind, _, _, B, w = piece
        if kind == _SINE:
            return abs(B) * w * w
        assert self._ramp is not None, "a ramp piece exists only with a ramp"
        return self._ramp[4]

    # ---- one phase on one piece ----------------------------------------------------------
    def _flight(self, piece, t, x, v, L):
        """Free flight from (t, x, v) for at most L: (s, event) with event None, CONTACT_START
        or FLOOR_IMPACT."""
        g, r = self._g, self._r
        # floor root of x + v s - g s^2/2 = r
        dz = x - r
        disc = v * v + 2.0 * g * max(dz, 0.0)
        sq = math.sqrt(disc)
        s_floor = (v + sq) / g if v > 0.0 else (2.0 * dz / (sq - v) if sq - v > 0.0 else 0.0)
        window = min(L, s_floor)
        M = max(0.0, self._hand_acc_bound(piece) - g)     # bound of -(-d)'' = d'' = -g - zddot
        s = 0.0
        zx, zv = x, v
        for _ in range(_MAX_ITER):
            zh, zhd = self._hand(piece, t + s)
            u, du = zh - zx - r, zhd - zv                   # u = -d
            if u <= _U_TOL and du < 0.0:
                return s, CONTACT_START
            step = _safe_step(u, du, M) if u > _U_TOL else (2.0 * du / M if M > 0 else math.inf)
            if s + step >= window:
                break
            s += max(step, 1e-15)
            zx, zv = x + v * s - 0.5 * g * s * s, v - g * s
        else:
            raise EventSearchError(CONTACT_START, t + s, zx, zv, self._hand(piece, t + s)[0] - zx - r, _MAX_ITER)
        if s_floor <= L:
            return s_floor, FLOOR_IMPACT
        return L, None

    def _contact(self, piece, t, x, v, L):
        """Hand contact from (t, x, v) for at most L (at most the contact window ``1/c``): (s,
        (z, zdot) at s, event) with event None, CONTACT_END or FLOOR_IMPACT."""
        r, g, c2 = self._r, self._g, self._c2
        at, dmax, acc = self._contact_solution(piece, t, x, v)
        dm = dmax(L)
        M_end = c2 * dm + g + acc          # bound of -d''  (d'' = -c^2 d - g - zddot)
        M_floor = c2 * dm + g              # bound of -(z_B - r_B)''
        s = 0.0
        zx, zv = x, v
        for _ in range(_MAX_ITER):
            zh, zhd = self._hand(piece, t + s)
            u, du = zx + r - zh, zv - zhd                  # u = d
            uf, duf = zx - r, zv
            if u <= _U_TOL and du <= 0.0 and s > 0.0:
                return s, (zx, zv), CONTACT_END
            if uf <= _U_TOL and duf < 0.0:
                return s, (zx, zv), FLOOR_IMPACT
            step = _safe_step(max(u, 0.0), du, M_end) if u > _U_TOL else (
                2.0 * du / M_end if du > 0.0 else 0.0)
            step = min(step, _safe_step(uf, duf, M_floor))
            if s + step >= L:
                break
            s += max(step, 1e-15)
            zx, zv = at(s)
        else:
            raise EventSearchError(CONTACT_END, t + s, zx, zv,
                                   min(zx + r - self._hand(piece, t + s)[0], zx - r), _MAX_ITER)
        return L, at(L), None

    # ---- the hybrid flow ------------------------------------------------------------------
    def advance(self, t: float, z: float, zdot: float, phase: int, duration: float,
                events: list[tuple[float, str]] | None = None) -> tuple[float, float, int, int, float, int]:
        """The ball ``duration`` after ``(t, z, zdot)`` in ``phase`` (a ``BallPhase`` value).

        Returns ``(z, zdot, phase, n_floor_impacts, t_last_floor_impact, n_contact_starts)``
        over the interval (``t_last_floor_impact`` NaN if none). ``events``, if a list, gets
        ``(time, kind)`` appended for every event (kinds ``CONTACT_START``, ``CONTACT_END``,
        ``FLOOR_IMPACT``, ``REST``).
        """
        t_end = t + duration
        n_imp, t_imp, n_con = 0, math.nan, 0
        g, r = self._g, self._r
        x, v = z, zdot
        while t < t_end and phase != RESTING:
            piece = self._piece(t)
            L = min(t_end, piece[2]) - t
            if L <= 0.0:            # t sits on a piece end within round-off
                t = piece[2]
                continue
            if phase == FLIGHT:
                s, ev = self._flight(piece, t, x, v, L)
                x, v = x + v * s - 0.5 * g * s * s, v - g * s
                t = t + s if s < L else min(t_end, piece[2])
                if ev == CONTACT_START:
                    phase, n_con = CONTACT, n_con + 1
                elif ev == FLOOR_IMPACT:
                    n_imp, t_imp = n_imp + 1, t
                    if -v < self._v_rest:
                        x, v, phase = r, 0.0, RESTING
                        ev = REST
                    else:
                        x, v = r, -self._cor * v
            else:
                Lw = min(L, self._window)
                s, (x, v), ev = self._contact(piece, t, x, v, Lw)
                t = t + s if s < L else min(t_end, piece[2])
                if ev == CONTACT_END:
                    phase = FLIGHT
                elif ev == FLOOR_IMPACT:
                    n_imp, t_imp = n_imp + 1, t
                    if -v < self._v_rest:
                        x, v, phase, ev = r, 0.0, RESTING, REST
                    else:
                        x, v = r, -self._cor * v
            if ev is not None and events is not None:
                events.append((t, ev))
        return x, v, phase, n_imp, t_imp, n_con
