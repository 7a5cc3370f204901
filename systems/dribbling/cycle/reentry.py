"""Re-entry to the dribbling orbit: the cycle-to-cycle feedback that meets the ball, after each
release, as the 1-DoF periodic orbit (24)-(31) of Haddadin et al. (T-RO 2018) meets it, by a
shift of the hand trajectory (22)/(84) in height and in time. Not in the paper.

Why. The Fig. 11 cycle on the finger (K_H = 197 N/m, A = 0.17 m, T = 0.52 s, floor COR 0.889)
has a spectral radius of its error map (45) of 0.97 (parabola onset; 1.01 with the exact onset):
the open-loop hand barely attracts the ball, and a ball off the orbit (the ramp-in's catches,
a model error of the ball mass, the finger stiffness or the floor) returns to it slowly or not
at all.

The section. The ball's free-flight apex after its floor bounce, (t_a, z_a): from a release
(t1, z1, v1) (vertical, v1 < 0 down) the fall (24) to the floor at v_d = sqrt(v1^2 + 2 g (z1 -
r_B)) after t_d = (v1 + v_d) / g, the floor contact of duration t_f, the bounce (25) to u = e v_d
and the rise (26) to

    t_a = t1 + t_d + t_f + u / g,   z_a = r_B + u^2 / (2 g)                      (``flight_apex``)

(the apex the ball would reach without the hand; the hand meets it on the way up). On the
orbit it is (phi*, z*): the apex phase mod T and height of the analytic cycle (``orbit_apex``:
u = z_BII+'s velocity, phi* = t_sep + t2 + u / g mod T).

The law. The hand contact (30) depends on the ball relative to the hand only, and (22) is
periodic: the hand z(t) shifted to z(t - tau) + dz meets a ball whose apex is (phi* + tau, z* +
dz) exactly as the orbit's hand meets the orbit's ball. So, per release,

    tau = wrap_T(t_a - phi*),   dz = z_a - z*                                   (``reentry_shift``)

makes the next contact the orbit's contact, translated: the ball leaves it with the orbit's
release velocity at the orbit's release height plus dz. Its next apex height is then
z* + e^2 dz (the fall from dz higher, the bounce): the height offset contracts by e^2 per cycle
(0.79 at e = 0.889, against the open loop's 0.97) and the time shift follows it; no
linearisation. A dead zone (``dead_band`` (dz_band [m], tau_band [s])) leaves the hand on its
nominal trajectory while the ball is near the orbit: each offset is x - sign(x) band outside
+-band and 0 inside (continuous), so a loop whose own orbit sits a little off the 1-DoF one
(an arm's tracking lag) is not shifted by that bias.
"""
from __future__ import annotations

import math

from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle.analytic import analytic_cycle
from systems.dribbling.hand import HandParams


def flight_apex(t1: float, z1: float, v1: float, *, cor: float, r_B: float, g: float,
                floor_contact_time: float) -> tuple[float, float]:
    """(t_a [s], z_a [m]): the ball's free-flight apex after one floor bounce of restitution
    ``cor`` following a release at t1 [s], height z1 [m], vertical velocity v1 [m/s] (module
    docstring: the fall (24), the bounce (25) after ``floor_contact_time`` [s], the rise (26))."""
    v_d = math.sqrt(max(v1 * v1 + 2.0 * g * (z1 - r_B), 0.0))
    u = cor * v_d
    return t1 + (v1 + v_d) / g + floor_contact_time + u / g, r_B + u * u / (2.0 * g)


def orbit_apex(ball: BallParams, hand: HandParams, onset: str = "parabola") -> tuple[float, float]:
    """(phi* [s], z* [m]): the free-flight apex of the analytic periodic orbit (24)-(31) of
    ``ball`` under ``hand`` (``analytic_cycle``), its phase in [0, T) on the hand's clock (22)
    and its height. ``NoCycleError`` (a ValueError) when there is no valid cycle."""
    c = analytic_cycle(ball, hand, onset=onset)
    u = float(c.z_BII_plus[1])
    phase = (c.t_separation + c.t2 + u / ball.g) % hand.T
    return float(phase), float(ball.r_B + u * u / (2.0 * ball.g))


def dead_zone(x: float, band: float) -> float:
    """x - sign(x) band outside [-band, band], 0 inside (continuous; band >= 0)."""
    return math.copysign(max(abs(x) - band, 0.0), x)


def reentry_shift(t_apex: float, z_apex: float, phase: float, height: float, T: float,
                  dead_band: tuple[float, float] = (0.0, 0.0)) -> tuple[float, float]:
    """(tau [s], dz [m]): the time and height shift of the hand trajectory (z(t - tau) + dz) whose
    next contact is the orbit's, for a ball whose next apex is (t_apex, z_apex) and an orbit apex
    (phase, height) (``orbit_apex``) of period T: tau = wrap(t_apex - phase) in [-T/2, T/2), dz =
    z_apex - height, each through ``dead_zone`` with ``dead_band`` = (dz band [m], tau band [s])."""
    tau = (t_apex - phase + 0.5 * T) % T - 0.5 * T
    return dead_zone(tau, dead_band[1]), dead_zone(z_apex - height, dead_band[0])
