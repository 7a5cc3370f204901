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

Apex-energy feedback (``apex_energy_command``; the re-entry's clock shift with it). The height shift
meets a ball that comes back low, but adds no energy: where the apex deficit comes from an energy
loss (a lower floor COR, a softer finger, weaker motors, a contact that is not the 1-DoF one) it
follows the sinking apex down. The energy actuator of (22) is its amplitude: the hand's speed in
the push scales with A. Per release k, with the apex error eps_k = z_a,k - z* of the predicted
apex (``flight_apex``) and the hand's clock aligned to the ball's apex (tau above), the exact
1-DoF flow maps the error of one apex to the next as

    eps_{k+1} = lambda eps_k + beta dA_k + d                                     (linearised)

(``apex_sensitivity``: lambda = d z_a' / d z_a and beta = d z_a' / d A on the exact flow; d a
constant model error, e.g. a floor COR or a finger stiffness the model does not hold). The law
is integral action on the apex error,

    I_k = I_{k-1} + dz(eps_k),   dA_k = -(g_P dz(eps_k) + g_I I_k) / beta          (``apex_energy_command``)

(dz the dead zone ``dead_zone``), so that the closed loop on (eps, I) has the matrix
[[lambda - g_P - g_I, -g_I], [1, 1]]: trace 1 + lambda - g_P - g_I, determinant lambda - g_P;
dead-beat at g_P = lambda, g_I = 1, and any constant d is rejected (eps -> 0: at a fixed point
of I, dz(eps) = 0). For the Fig. 11 cycle on the finger (K_H = 196.875 N/m, e = 0.889, A = 0.17
m): lambda = -0.086, beta = 2.21 m/m, and the default gains (g_P, g_I) = (0, 0.5) give the
eigenvalues 0.57 and -0.15 (spectral radius 0.57 per cycle). The amplitude stays within bounds
(dA in [lo, hi]); when a bound is reached the integral is set back to the value that gives the
bound (back-calculation), so it does not wind up. Without the clock alignment the amplitude
alone does not contract the exact flow's apex map (its phase and height errors couple: the
closed loop's spectral radius is 1.07-1.23 for g_I in [0.5, 1]); hence the clock shift with it.
The height shift is then only what a displaced start needs: on the exact flow the aligned clock
alone contracts a deficit of 5 cm to 1 cm and of 10 cm to 5.7 cm, but expands one of 20 cm to
27 cm (the contact falls into the fast half-wave), so the height shift acts beyond a dead zone of
about 10 cm.
"""
from __future__ import annotations

import functools
import math

from systems.dribbling.ball1d import BallParams
from systems.dribbling.cycle.analytic import analytic_cycle
from systems.dribbling.exact_flow import CONTACT_END, FLIGHT, BallFlow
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


def exact_next_apex(ball: BallParams, hand: HandParams, t_apex: float, z_apex: float
                    ) -> tuple[float, float, tuple[float, float, float]]:
    """(t_a' [s], z_a' [m], (t1, z1, v1)): on the exact 1-DoF flow (``systems.dribbling.exact_flow``,
    an instantaneous floor) of ``ball`` under ``hand``, the free-flight apex after the next hand
    contact of a ball rising to the free-flight apex (t_apex, z_apex), and that contact's release.
    The ball is started on its way up, 0.9 of its rise from the floor before the apex (before any
    contact with a hand above the floor). ``ValueError`` when no hand contact ends within 2 s."""
    s = 0.9 * math.sqrt(max(2.0 * (z_apex - ball.r_B) / ball.g, 0.0))
    t, z, v = t_apex - s, z_apex - 0.5 * ball.g * s * s, ball.g * s
    flow = BallFlow(ball, hand)
    events: list = []
    flow.advance(t, z, v, FLIGHT, 2.0, events=events)
    ends = [te for te, kind in events if kind == CONTACT_END]
    if not ends:
        raise ValueError(f"no hand contact ends within 2 s of a ball rising to z_apex = {z_apex:.4f} m "
                         f"under the hand {hand}")
    x = flow.advance(t, z, v, FLIGHT, ends[0] - t)
    t1, z1, v1 = ends[0], float(x[0]), float(x[1])
    t_a, z_a = flight_apex(t1, z1, v1, cor=ball.COR, r_B=ball.r_B, g=ball.g, floor_contact_time=0.0)
    return t_a, z_a, (t1, z1, v1)


@functools.lru_cache(maxsize=32)
def apex_sensitivity(ball: BallParams, hand: HandParams, step: float = 1e-5) -> tuple[float, float]:
    """(lambda [1], beta [m/m]) of the apex-energy feedback (module docstring): on the exact 1-DoF
    flow at the orbit (``analytic_cycle`` with the exact onset, its apex ``orbit_apex``), with the
    hand's clock aligned to the ball's apex, the derivative of the next free-flight apex height
    with respect to this apex height (lambda) and to the amplitude A of the hand (22) in the
    contact between (beta), by central differences of ``exact_next_apex`` (``step`` [m]).
    ``NoCycleError`` (a ValueError) when the orbit does not exist."""
    phase, height = orbit_apex(ball, hand, "exact")

    def z_next(dz: float, dA: float) -> float:
        return exact_next_apex(ball, hand.with_(A=hand.A + dA), phase, height + dz)[1]

    lam = (z_next(step, 0.0) - z_next(-step, 0.0)) / (2.0 * step)
    beta = (z_next(0.0, step) - z_next(0.0, -step)) / (2.0 * step)
    return float(lam), float(beta)


def apex_energy_command(error: float, integral: float, *, gains: tuple[float, float], sensitivity: float,
                        band: float = 0.0, bounds: tuple[float, float] = (-math.inf, math.inf)
                        ) -> tuple[float, float]:
    """(dA [m], I [m]): the apex-energy feedback (module docstring) for an apex error ``error`` =
    z_a - z* [m] and the integral ``integral`` [m] of the previous releases: e = dead_zone(error,
    band), I = integral + e, dA = -(g_P e + g_I I) / beta with (g_P, g_I) = ``gains`` and beta =
    ``sensitivity`` (> 0), clipped to ``bounds`` = (lo, hi) [m]; at a bound, I is set back to the
    value that gives it (no wind-up)."""
    g_p, g_i = float(gains[0]), float(gains[1])
    e = dead_zone(float(error), float(band))
    integral = float(integral) + e
    dA = -(g_p * e + g_i * integral) / sensitivity
    lo, hi = float(bounds[0]), float(bounds[1])
    if dA < lo or dA > hi:
        dA = min(max(dA, lo), hi)
        if g_i > 0.0:
            integral = (-dA * sensitivity - g_p * e) / g_i
    return dA, integral
