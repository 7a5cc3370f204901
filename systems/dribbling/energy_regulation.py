"""Vertical energy regulation against a floor-restitution error: identify the floor's COR per
cycle from the ball observer and correct the amplitude of the hand trajectory (22)/(84) from the
1-DoF cycle map, Sections III-A to III-C of Haddadin et al. (T-RO 2018). Not in the paper (its
footnote 3 only says the scheme "allows also to adjust the dribbling frequency and amplitude").

Identification (one value per floor bounce). The observer is blind in flight: its flight state
is the model's prediction, with the model's floor. What it measures is the contact with the
hand, so the COR is identified from the flight between two hand contacts:

* release (t1, z1, v1): the observer's estimate of the ball (``ball_state_estimate``, vertical
  position and velocity) at the first sample after its contact mode ends (the estimate then has
  followed the measured contact for a whole contact phase);
* catch (t3, z3): the time at which the observer detects the next contact (its mode switches to
  contact; minus ``detection_delay``, the pre-filter's group delay) and the ball's height then,
  from the hand pose: the ball touches the hand's plane, compressed by ``onset_compression``
  (the contact threshold over the hand stiffness), so its centre lies r_B - onset_compression
  from the plane through the hand's contact point with normal x_EE (``catch_height``).

Between them the ball falls freely to the floor (4), bounces once on the floor law (7), whose
contact lasts ``floor_contact_time`` (the model floor's, ``contact.floor_bounce``) and returns
with e v_d, and flies freely up to z3:

    v_d = sqrt(v1^2 + 2 g (z1 - r_B)),   t_d = (v_d + v1) / g        (v1 < 0 downwards)
    tau = t3 - t1 - t_d - floor_contact_time                         (the rising flight)
    z3 - r_B = u tau - g tau^2 / 2   =>   u = (z3 - r_B + g tau^2 / 2) / tau,   e = u / v_d.

``identify_restitution`` is this closed form; it is exact for a ball that follows the model
between the two contacts. Each identification passes a per-cycle first-order filter
(``filter_gain``; the first one is taken as it is) and is refused when it is not a single
bounce (tau <= 0, or e outside ``restitution_range``).

Correction from the 1-DoF cycle map. For the 1-DoF ball on the hand spring K_H (the finger's
stiffness at its nominal contact point) under the hand (22) of amplitude A, the analytic cycle
(24)-(31) and its error map (45) give the cycle's spectral radius rho(A, e) (``analytic``). The
amplitude whose cycle is the most stable, A_opt(e) = argmin_A rho(A, e) (the Fig. 15 stability
region's deepest point along A at the period T; ``most_stable_amplitude``), moves with the COR:
for the Fig. 11 cycle on the finger (K_H = 197 N/m) from 0.18 m at the model floor's e = 0.889 to
0.22 m at e = 0.80 and to 0.16 m at e = 0.978 (a lower COR needs more energy from the hand each
cycle). The regulator commands the nominal amplitude shifted by that move,

    A = A_nom + A_opt(e_hat) - A_opt(e_model(v_d)),

with e_model(v_d) the model floor's restitution at the identified impact speed, so that the
nominal run (e_hat = e_model) keeps its amplitude, clipped to ``amplitude_range`` times A_nom and
rate limited to ``max_rate``. A_opt is tabulated at construction on ``COR_GRID`` x
``amplitude_grid`` (one vectorised solve) and interpolated linearly in e.

Dead band. The identification scatters about the model floor's COR in a nominal run (LWR
-0.018 to +0.006, 10 s; elastic arm -0.053 to -0.002), and an amplitude that follows that scatter
lost the nominal LWR run at 6.2 s (A 0.164-0.177 m). Within ``dead_band`` of e_model(v_d) the
amplitude therefore stays A_nom (exactly: the nominal run is unchanged); outside it the map above
applies in full.

Catch offset (``hand_offset``, dz <= 0). At each release the regulator predicts the ball's next
apex, z_apex = r_B + (e v_d)^2 / (2 g) (``next_apex``, e = e_hat, the model's before the first
identification), and compares the ball's top z_apex + r_B with the lowest finger plane the hand
reaches, z0 - q A + lag (``lowest_plane``; q = (1 - p)/p of (22), lag the hand's measured shortfall:
the lowest measured minus the lowest commanded reach between the last two releases, from
``hand_pose`` and ``desired_hand_pose``). When the overlap is less than ``catch_depth`` the whole
trajectory is lowered until it is (``offset_for``), within ``max_offset``, rate limited to
``offset_rate``, and held until the next release.

Measured (10 s runs, seed 0, the LWR diagram ``simulate_dribbling_arm(cor_regulation=True)`` with
its ball observer's sliding-mode horizontal channel, and the elastic arm at sigma = 0 deg with the fingers,
``ElasticArmDribbleParams(cor_regulation=True)``). The identification: on the LWR, e_hat 0.789 at
the first catch for a true 0.793 (COR -10 %), 0.978 for 0.969 (+10 %); on the elastic arm 0.769 /
0.793 (filtered) for 0.806 and 0.913 / 0.937 for 0.985. Nominal runs: the LWR keeps the ball with A
= A_nom and dz = 0 throughout (estimate RMS after 3 s 0.401 cm, as without the regulation); the
elastic arm with ``ELASTIC_COR_DEAD_BAND`` (0.06) keeps A_nom (estimate RMS after 3 s 1.145 cm,
1.145 without; with the LWR's 0.03 it lost the ball at 5.9 s). COR errors, LWR: -10 % lost at 2.06
s (1.57 s without the regulation), +10 % at 3.22 s (3.22 s); elastic arm (amplitude only, no catch
offset: its plan is in joint space): -10 % at 2.35 s (2.34 s), +10 % at 3.15 s (3.15 s; its
identification, +0.02 and +0.05, stays within the dead band). With the LWR's horizontal Kalman
channel (its default, ``diagrams.dribbling.arm.LWR_BALL_OBSERVER``): -10 % lost at 2.06 s (2.03 s
without the regulation), +10 % at 3.70 s (3.73 s). So the targets (COR +-10 % kept) are not met,
and the diagrams leave the regulation off.

Why, for -10 % on the LWR. The ramp-in's last catch (0.41-0.53 s) releases the ball late in the
period (t* = 0.01 s of 0.52; the nominal orbit releases at t* = 0.37 s) with its next apex at
0.449 m (top 0.570 m); the hand's finger plane comes down only to 0.580 m there (commanded 0.557
m, lag 2.3 cm), so without an offset the ball misses the hand by 1.0 cm at 0.98 s and is never
touched again. The catch offset (-0.058 m) makes that contact happen (0.936-1.024 s), but at the
phase of the hand's fast half-wave (t* = 0.42-0.50 s, where the hand turns at its lowest point),
not of the orbit's onset (t* = 0.20-0.24 s, followed by the slow half-wave's descent): the soft
finger (K_H 197 N/m) is pushed for 0.09 s only and releases the ball at 1.04 m/s (the
ramp-in's catch: 1.24 m/s) instead of the orbit's 2.6-3.4 m/s, so the next apex is lower still
(0.373 m) and the ball is lost at 2.06 s. By the contact's invariance under a shift in height
(the 1-DoF contact (30) depends on the ball's position relative to the hand only), meeting the
ball as the orbit (e_hat, A_opt) does needs a height shift equal to the apex deficit, z_apex -
(z_3 + v_3^2 / (2 g)) of the orbit's onset state (0.449 - 0.731 = -0.28 m), and a phase shift of
the hand's clock to the ball's apex time (+0.12 s); after such a contact the deficit would
contract by e^2 per cycle. Tried with the height shift alone (max_offset 0.15-0.3 m, not kept in
the code): the first shifted contact released the ball at 3.50 m/s, the orbit's 3.40 m/s, but at
0.22 m (0.10 m above its floor contact); the phase error remained, the next contacts released it
at 1.5-2.2 m/s, and the ball was lost at 2.5-3.6 s. With the phase shift as well (the hand's clock
shifted at 0.4 s/s, 30 ms after each release; not kept either) the hand still touched the ball at
6 s, but its apex had fallen to 0.22 m with the offset at its 0.3 m bound: no orbit regained.

On the elastic arm (-10 %, without the regulation) the apexes fall 0.556, 0.496, 0.414, 0.342 m
and the contact onsets come later in the hand's period each cycle (t* = 0.32, 0.35, 0.39 s against
the orbit's 0.20-0.24 s); the apex times stay within 0.04 s of the orbit's (would-be apex at t* =
0.34 s) but 0.17-0.31 m below it: there the height shift alone is what is missing, through a
joint-space route for the offset (not built).

Re-entry (``reentry``; replaces the catch offset): at each release from ``reentry_start`` on,
the regulator predicts the ball's next free-flight apex from the release estimate
(``systems.dribbling.cycle.reentry.flight_apex``, with e_hat, the model's before the first
identification) and shifts the hand's trajectory in time and height (``hand_shift``: tau, dz;
``reentry_shift`` with ``reentry_dead_band``, scaled by ``reentry_gain``) so that its next contact
is the contact of the 1-DoF analytic orbit (24)-(31) (``orbit_apex``) of the finger stiffness K_H,
the commanded amplitude A and the restitution e_hat (the model floor's at 4 m/s while e_hat stays
within ``dead_band`` of the model's; the model floor's orbit at A_nom where that orbit does not
exist). The step of tau per release and dz are bounded (``reentry_max_shift``,
``reentry_max_offset``; tau itself is not) and reached
within ``reentry_blend`` after the release, before the next contact, on the quintic
(``systems.common.hermite.stop_polynomial``) from their current value, rate and acceleration
(so the hand stays C^2). The why and the law: ``systems.dribbling.cycle.reentry``.

Measured with the re-entry (the LWR, ``simulate_dribbling_arm(cycle_feedback=True)``, 10 s, seed
0; the fault campaign's first levels): the figures and the losses are in
docs/capabilities/fault-campaign.md. Choices made on 5 s runs: at full height gain the nominal run
settled on a low orbit with dz at its 0.1 m bound (the LWR's contact under a lowered hand gives less
than the 1-DoF orbit's energy), hence the height gain 0.5 beyond a 3 cm dead zone; tau bounded at
0.1 s saturated with the ball 10 % heavier (its contacts last longer each cycle) and lost it at
4.1 s, hence the bound on tau's step only; rate limits (0.3 m/s, 0.3 s/s) were still moving the
hand at the next contact, and a quintic of 0.2 s drove the nominal run's peak motor torque to 860
Nm (lost at 2.9 s), hence the quintic of 0.3 s that ends 0.17 s before the predicted apex (these
choices with the sliding-mode channel). The re-entry is off by default: the nominal estimate RMS
after 3 s is 0.51 cm instead of 0.34 cm with the LWR's Kalman channel (2.3 cm instead of 0.40 cm
with the sliding mode).

Apex-energy feedback (``apex_feedback``, with ``reentry``; ``systems.dribbling.cycle.reentry``,
``apex_energy_command``): at each re-entry release the amplitude target is A_nom + dA from integral
action on the error of the predicted apex (``flight_apex`` with e_hat) to the apex of the fixed
model orbit (the model floor at 4 m/s, A_nom), within ``amplitude_range``, moved at ``max_rate``;
the re-entry aims at that orbit, and the COR map's amplitude correction is off (the
identification serves the prediction). ``APEX_FEEDBACK`` holds the settings of the LWR, whose
default it is (``simulate_dribbling_arm(apex_feedback=True)``): the fault campaign's first levels
11/12 kept against 9/12 without it, the nominal estimate RMS 0.31 cm against 0.34 cm
(docs/capabilities/fault-campaign.md).

Outputs: ``hand_amplitude`` (2) [A [m], Adot [m/s]] (Adot the rate-limited slope, so a consumer
can differentiate A s(t) exactly), ``cor_estimate`` (3) [e_hat, e_model(v_d) of the last
identification, number of identifications], ``hand_offset`` (2) [dz [m], dzdot [m/s]] (the catch
offset) and ``hand_shift`` (6) [tau [s], taudot [1], tauddot [1/s], dz [m], dzdot [m/s], dzddot
[m/s^2]] (the re-entry; 0 without ``reentry``), ``apex_error`` (2) [eps [m], I [m]] (the apex-energy
feedback's last apex error and its integral; 0 without ``apex_feedback``).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import LeafSystem

from systems.common.hermite import polynomial_derivatives, stop_polynomial
from systems.common.poses import POSE_SIZE
from systems.common.validation import check_fields, require_positive, require_range, require_vector
from systems.dribbling.ball1d import BallParams
from systems.dribbling.contact import HuntCrossleyParams, floor_bounce
from systems.dribbling.cycle.analytic import VALID, NoCycleError, cycle_grid, solve_cycles
from systems.dribbling.cycle.reentry import (
    apex_energy_command,
    apex_sensitivity,
    dead_zone,
    flight_apex,
    orbit_apex,
    reentry_shift,
)
from systems.dribbling.hand import HandParams
from systems.dribbling.observer1d import CONTACT, OBSERVER_PERIOD

#: The restitutions at which ``amplitude_table`` tabulates A_opt.
COR_GRID = tuple(float(x) for x in np.round(np.arange(0.60, 0.9951, 0.005), 4))


def identify_restitution(t1: float, z1: float, v1: float, t3: float, z3: float, *, r_B: float, g: float,
                         floor_contact_time: float) -> tuple[float, float]:
    """(e, v_d): the floor's restitution and the impact speed [m/s] of one bounce between a
    release (t1 [s], z1 [m], v1 [m/s], vertical, v1 < 0 down) and the next catch at (t3, z3)
    (module docstring, closed form). NaN for e when the times admit no single bounce."""
    v_d = math.sqrt(max(v1 * v1 + 2.0 * g * (z1 - r_B), 0.0))
    t_d = (v_d + v1) / g
    tau = t3 - t1 - t_d - floor_contact_time
    if not (tau > 0.0) or v_d <= 0.0:
        return float("nan"), v_d
    u = (z3 - r_B + 0.5 * g * tau * tau) / tau
    return float(u / v_d), v_d


def catch_height(hand_pose: ArrayLike, ball_xy: ArrayLike, contact_point_EE: ArrayLike, r_B: float,
                 compression: float) -> float:
    """Height [m] of the centre of a ball at horizontal position ``ball_xy`` that touches the
    hand's plane (through the {EE} point ``contact_point_EE``, normal x_EE) compressed by
    ``compression`` [m]: n . (c - p_C) = r_B - compression with n = x_EE, solved for c_z
    (``hand_pose`` = p_WE, R_WE column-major)."""
    pose = np.asarray(hand_pose, float)
    R = pose[3:12].reshape(3, 3, order="F")
    p_C = pose[:3] + R @ np.asarray(contact_point_EE, float)
    n = R[:, 0]
    if abs(n[2]) < 1e-6:
        return float("nan")
    xy = np.asarray(ball_xy, float)
    rhs = (r_B - compression) - n[0] * (xy[0] - p_C[0]) - n[1] * (xy[1] - p_C[1])
    return float(p_C[2] + rhs / n[2])


def most_stable_amplitude(ball: BallParams, hand: HandParams, cor: ArrayLike,
                          amplitudes: ArrayLike) -> np.ndarray:
    """A_opt per restitution of ``cor``: the amplitude of ``amplitudes`` (a grid [m]) whose analytic
    1-DoF cycle (24)-(31) for ``ball`` (its COR replaced) under ``hand`` (its A replaced) has the
    smallest spectral radius of the error map (45), refined by the parabola through the grid
    minimum and its neighbours; NaN where no amplitude of the grid has a stable cycle."""
    cor = np.atleast_1d(np.asarray(cor, float))
    A = np.asarray(amplitudes, float)
    (_, _, _, code, rho), _ = solve_cycles(cycle_grid(ball, hand, COR=cor[:, None], A=A[None, :]), "parabola")
    rho = np.where(code == VALID, rho, np.inf)
    out = np.full(cor.shape, np.nan)
    for i in range(cor.size):
        k = int(np.argmin(rho[i]))
        if not rho[i, k] < 1.0:
            continue
        a_k = A[k]
        if 0 < k < A.size - 1 and np.all(np.isfinite(rho[i, k - 1:k + 2])):
            y0, y1, y2 = rho[i, k - 1], rho[i, k], rho[i, k + 1]
            den = y0 - 2.0 * y1 + y2
            if den > 0.0:
                a_k = A[k] + 0.5 * (y0 - y2) / den * (A[k + 1] - A[k])
        out[i] = a_k
    return out


@functools.lru_cache(maxsize=16)
def amplitude_table(ball: BallParams, hand: HandParams, amplitudes: tuple[float, ...]) -> np.ndarray:
    """A_opt (``most_stable_amplitude``) on ``COR_GRID``; NaN rows left out by the interpolation."""
    return most_stable_amplitude(ball, hand, COR_GRID, amplitudes)


@dataclass(frozen=True)
class CorRegulatorParams:
    """Parameters of ``CorEnergyRegulator`` (module docstring).

    Attributes:
        hand: the nominal hand trajectory (22) (A_nom, z0, T, p; its ramp-in unused).
        K_H: the 1-DoF hand stiffness of the cycle map [N/m], > 0 (the finger's at its nominal
            contact point, or the arm's effective stiffness in series with it).
        m_B, r_B, g: the model ball [kg, m, m/s^2], > 0.
        floor: the model's floor law (7).
        contact_point_EE: the hand's intended contact point in {EE} [m] (on the finger plane
            x_EE = delta_x: (delta_x, 0, Delta_H)).
        onset_compression: the ball's compression of the hand when the observer detects the
            contact [m], >= 0 (its contact threshold over the hand's stiffness).
        detection_delay: how much later than the threshold crossing the observer detects it [s],
            >= 0 (its pre-filter's group delay).
        filter_gain: weight of a new identification in the per-cycle filter, in (0, 1].
        restitution_range: identifications outside (lo, hi) are refused, 0 < lo < hi <= 1.
        amplitude_range: the commanded amplitude stays within (lo, hi) times A_nom.
        amplitude_grid: the amplitudes [m] on which A_opt is searched (> 0, increasing).
        max_rate: the commanded amplitude's rate limit [m/s], > 0.
        period: update period [s] (the observer's 1 ms).
        dead_band: the amplitude stays A_nom while |e_hat - e_model(v_d)| <= dead_band, >= 0 (the
            identification's scatter on a nominal floor, which the correction must not follow).
        catch_depth: the catch offset's target overlap [m], >= 0: the next apex's ball top must
            rise this far above the lowest finger plane the hand reaches (``hand_offset``).
        max_offset: the catch offset's bound [m], >= 0 (0: no offset).
        offset_rate: the catch offset's (and the re-entry offset's) rate limit [m/s], > 0.
        reentry: the re-entry to the orbit (module docstring) instead of the catch offset.
        reentry_start: the re-entry acts on releases from this time on [s], >= 0 (after the
            hand's ramp-in).
        reentry_dead_band: (height [m], time [s]) dead zones of the re-entry shift, >= 0.
        reentry_gain: (height, time) gains of the re-entry shift, in [0, 1] (1: the full shift of
            ``reentry_shift``; less: a partial one, for a loop whose contact is not the 1-DoF
            orbit's, e.g. an arm that lags its command).
        reentry_max_offset: bound of |dz| of the re-entry [m], >= 0.
        reentry_max_shift: bound of the change of tau at one release [s], in [0, T/2] (tau itself
            is not bounded: a loop whose contact takes longer than the orbit's keeps shifting the
            hand's clock, the hand then runs at its own period).
        reentry_blend: time [s] after a release in which tau and dz reach their new values, > 0
            (before the next contact, about 0.35 s after the release on the orbit); shortened to
            end ``reentry_lead`` before the predicted apex (not below half of it).
        reentry_lead: how long before the ball's predicted apex the blend ends [s], >= 0 (the
            orbit's contact begins 0.125 s before its apex).
        apex_feedback: the apex-energy feedback (``systems.dribbling.cycle.reentry``,
            ``apex_energy_command``) on the re-entry (needs ``reentry``): at each re-entry release
            the amplitude of (84) is A_nom + dA from the integral action on the predicted apex's
            error to the model orbit's (e of the model floor at 4 m/s, A_nom), in place of the COR
            map's amplitude correction; the re-entry then aims at that fixed orbit.
        apex_gains: (g_P, g_I) of the apex-energy feedback, >= 0.
        apex_dead_band: dead zone of the apex error [m], >= 0.
    """

    hand: HandParams = field(default_factory=HandParams)
    K_H: float = 196.875
    m_B: float = 0.6
    r_B: float = 0.121
    g: float = 9.81
    floor: HuntCrossleyParams = field(default_factory=HuntCrossleyParams)
    contact_point_EE: tuple[float, ...] = (0.0, 0.0, 0.0)
    onset_compression: float = 0.0
    detection_delay: float = 0.0
    filter_gain: float = 0.5
    restitution_range: tuple[float, ...] = (0.5, 1.0)
    amplitude_range: tuple[float, ...] = (0.6, 1.5)
    amplitude_grid: tuple[float, ...] = tuple(float(a) for a in np.round(np.arange(0.06, 0.3501, 0.0025), 4))
    max_rate: float = 1.0
    period: float = OBSERVER_PERIOD
    dead_band: float = 0.03
    catch_depth: float = 0.02
    max_offset: float = 0.1
    offset_rate: float = 0.3
    reentry: bool = False
    reentry_start: float = 0.0
    reentry_dead_band: tuple[float, ...] = (0.03, 0.02)
    reentry_gain: tuple[float, ...] = (0.5, 1.0)
    reentry_max_offset: float = 0.15
    reentry_max_shift: float = 0.1
    reentry_blend: float = 0.3
    reentry_lead: float = 0.17
    apex_feedback: bool = False
    apex_gains: tuple[float, ...] = (0.0, 0.5)
    apex_dead_band: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self)
        for f in ("K_H", "m_B", "r_B", "g", "max_rate", "period", "offset_rate"):
            require_positive(f"CorRegulatorParams.{f}", getattr(self, f))
        require_vector("CorRegulatorParams.contact_point_EE", self.contact_point_EE, 3)
        require_range("CorRegulatorParams.onset_compression", self.onset_compression, 0.0, self.r_B, hi_open=True)
        require_range("CorRegulatorParams.detection_delay", self.detection_delay, 0.0, 0.1)
        require_range("CorRegulatorParams.filter_gain", self.filter_gain, 0.0, 1.0, lo_open=True)
        require_range("CorRegulatorParams.dead_band", self.dead_band, 0.0, 0.5)
        require_range("CorRegulatorParams.catch_depth", self.catch_depth, 0.0, self.r_B)
        require_range("CorRegulatorParams.max_offset", self.max_offset, 0.0, self.hand.z0)
        require_range("CorRegulatorParams.reentry_start", self.reentry_start, 0.0, None)
        require_vector("CorRegulatorParams.reentry_dead_band", self.reentry_dead_band, 2, 0.0, None)
        require_vector("CorRegulatorParams.reentry_gain", self.reentry_gain, 2, 0.0, 1.0)
        require_range("CorRegulatorParams.reentry_max_offset", self.reentry_max_offset, 0.0, self.hand.z0)
        require_range("CorRegulatorParams.reentry_max_shift", self.reentry_max_shift, 0.0, 0.5 * self.hand.T)
        require_range("CorRegulatorParams.reentry_blend", self.reentry_blend, 0.0, self.hand.T, lo_open=True)
        require_range("CorRegulatorParams.reentry_lead", self.reentry_lead, 0.0, self.hand.T)
        require_vector("CorRegulatorParams.apex_gains", self.apex_gains, 2, 0.0, None)
        require_range("CorRegulatorParams.apex_dead_band", self.apex_dead_band, 0.0, self.hand.z0)
        if self.apex_feedback and not self.reentry:
            raise ValueError("CorRegulatorParams.apex_feedback = True needs reentry = True (the feedback acts "
                             "at the re-entry's releases, on its clock shift)")
        lo, hi = require_vector("CorRegulatorParams.restitution_range", self.restitution_range, 2, 0.0, 1.0)
        if not 0.0 < lo < hi:
            raise ValueError(f"CorRegulatorParams.restitution_range = {self.restitution_range!r} must be (lo, hi) "
                             "with 0 < lo < hi <= 1")
        lo, hi = require_vector("CorRegulatorParams.amplitude_range", self.amplitude_range, 2, 0.0, None)
        if not 0.0 < lo <= 1.0 <= hi:
            raise ValueError(f"CorRegulatorParams.amplitude_range = {self.amplitude_range!r} must be (lo, hi) "
                             "with 0 < lo <= 1 <= hi")
        grid = require_vector("CorRegulatorParams.amplitude_grid", self.amplitude_grid, None, 0.0, None)
        if grid.size < 3 or np.any(np.diff(grid) <= 0) or grid[0] <= 0:
            raise ValueError(f"CorRegulatorParams.amplitude_grid must hold >= 3 increasing amplitudes > 0, "
                             f"got {self.amplitude_grid!r}")

    def ball1d(self, cor: float = 0.85) -> BallParams:
        """The 1-DoF ball of the cycle map (COR ``cor``)."""
        return BallParams(m_B=self.m_B, r_B=self.r_B, g=self.g, K_H=self.K_H, COR=cor)


#: The regulator's settings of the apex-energy feedback on an arm (``CorRegulatorParams`` fields; the
#: LWR's ``simulate_dribbling_arm(apex_feedback=True)``): the re-entry's clock shift at full gain, its
#: height shift at full gain beyond a 10 cm dead zone (what a displaced start needs: the exact 1-DoF flow
#: with the aligned clock contracts an apex deficit of up to 10 cm by itself and expands one of 20 cm,
#: ``systems.dribbling.cycle.reentry``), the amplitude within 0.8-1.3 A_nom (a choice, not derived from
#: the motors' limits: at 1.3 x 0.17 m the hand's peak speed A 5 pi / (4 T) is 1.67 m/s, its fast
#: half-wave's peak acceleration A omega_1 omega_2 50.4 m/s^2, against 1.28 m/s and 38.8 m/s^2 at A_nom;
#: the nominal LWR run settles at 1.21 A_nom), reached at 0.25 m/s (a 5 cm change within 0.2 s of a
#: release, before the next contact).
APEX_FEEDBACK = MappingProxyType(dict(apex_feedback=True, reentry=True, reentry_gain=(1.0, 1.0),
                                      reentry_dead_band=(0.1, 0.02), amplitude_range=(0.8, 1.3), max_rate=0.25))

# the regulator's state vector
(_A, _ADOT, _A_TARGET, _E_HAT, _E_MODEL, _N, _PREV_MODE, _T1, _Z1, _V1, _HAVE_RELEASE,
 _DZ, _DZDOT, _DZ_TARGET, _LOW_MEAS, _LOW_CMD, _LAG, _SH_T0, _SH_D) = range(19)
_SH_C = 19      # the re-entry blend's quintic coefficients (6 x 2: tau, dz), row-major
_EPS = _SH_C + 12   # the apex-energy feedback: the last apex error and its integral
_INT = _EPS + 1
_STATE_SIZE = _INT + 1
_NO_LOW = 1e9     # "no sample yet" of the running minima


class CorEnergyRegulator(LeafSystem):
    """Per-cycle identification of the floor's COR and the hand amplitude from the 1-DoF cycle
    map (module docstring).

    .. pydrake_system::

        name: CorEnergyRegulator
        input_ports:
        - ball_state_estimate
        - observer_mode
        - hand_pose
        - desired_hand_pose
        output_ports:
        - hand_amplitude
        - cor_estimate
        - hand_offset
        - hand_shift
        - apex_error

    Input ports: ``ball_state_estimate`` (6) [x, xdot] and ``observer_mode`` (1) of
    ``BallObserver3D`` (its raw estimate and mode); ``hand_pose`` (12) the measured hand pose
    p_WE, R_WE; ``desired_hand_pose`` (12, optional) the commanded one (the hand's lag at its
    low point; unconnected: no lag). Output ports (functions of the state): ``hand_amplitude``
    (2) [A, Adot], ``cor_estimate`` (3) [e_hat, e_model, identifications], ``hand_offset`` (2)
    [dz, dzdot] the catch offset, ``hand_shift`` (6) [tau, taudot, tauddot, dz, dzdot, dzddot] the
    re-entry's shift (a function of the state and time), ``apex_error`` (2) [eps [m], I [m]] the
    apex-energy feedback's last apex error and its integral (0 without ``apex_feedback``).
    Discrete state (33): A, Adot, the target A, e_hat, e_model, the count, the previous mode, the
    last release (t1, z1, v1, valid), dz, dzdot, the target dz, the running minima of the measured
    and commanded reach, the last cycle's lag, the re-entry blend's start and duration and its
    quintic (6 x 2), the apex error and its integral.
    """

    def __init__(self, params: CorRegulatorParams | None = None) -> None:
        super().__init__()
        params = CorRegulatorParams() if params is None else params
        if not isinstance(params, CorRegulatorParams):
            raise ValueError(f"params must be a CorRegulatorParams, got {type(params).__name__}")
        self.params = params
        self.A_nom = float(params.hand.A)
        hand = HandParams(A=params.hand.A, z0=params.hand.z0, T=params.hand.T, p=params.hand.p)
        table = amplitude_table(params.ball1d(), hand, params.amplitude_grid)
        ok = np.isfinite(table)
        if ok.sum() < 2:
            raise ValueError("CorRegulatorParams: the 1-DoF cycle map has a stable cycle for fewer than two "
                             f"restitutions of COR_GRID (K_H = {params.K_H}, hand {hand})")
        self._cor = np.asarray(COR_GRID)[ok]
        self._a_opt = table[ok]
        self._floor_time = floor_bounce(4.0, params.floor, params.m_B, params.g)[1]
        speeds = np.linspace(1.0, 8.0, 29)
        self._speeds = speeds
        self._e_floor = np.array([floor_bounce(float(v), params.floor, params.m_B, params.g)[0] for v in speeds])
        x0 = np.zeros(_STATE_SIZE)
        x0[_A] = x0[_A_TARGET] = self.A_nom
        x0[_E_HAT] = x0[_E_MODEL] = float(np.interp(4.0, speeds, self._e_floor))
        x0[_PREV_MODE] = -1.0
        x0[_LOW_MEAS] = x0[_LOW_CMD] = _NO_LOW
        self._state = self.DeclareDiscreteState(x0)
        self._ball_port = self.DeclareVectorInputPort("ball_state_estimate", 6)
        self._mode_port = self.DeclareVectorInputPort("observer_mode", 1)
        self._pose_port = self.DeclareVectorInputPort("hand_pose", POSE_SIZE)
        self._desired_port = self.DeclareVectorInputPort("desired_hand_pose", POSE_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._update)
        deps = {self.xd_ticket()}
        self.DeclareVectorOutputPort("hand_amplitude", 2, self._calc_amplitude, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("cor_estimate", 3, self._calc_cor, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("hand_offset", 2, self._calc_offset, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("hand_shift", 6, self._calc_shift, prerequisites_of_calc=deps | {self.time_ticket()})
        self.DeclareVectorOutputPort("apex_error", 2, self._calc_apex, prerequisites_of_calc=deps)
        self._e_orbit_nominal = self.model_restitution(4.0)
        #: beta of the apex-energy feedback [m/m] (``apex_sensitivity`` at the model orbit; nan: off)
        self.apex_sensitivity = float("nan")
        if params.apex_feedback:
            ball = params.ball1d(round(self._e_orbit_nominal, 3))
            beta = apex_sensitivity(ball, hand)[1]
            if not beta > 0.0:
                raise ValueError(f"CorRegulatorParams.apex_feedback: the model orbit's apex does not rise with the "
                                 f"amplitude (beta = {beta:.4g} m/m <= 0; K_H = {params.K_H}, hand {hand})")
            self.apex_sensitivity = beta

    # ---- the maps, pure functions ---------------------------------------------------------------
    def a_opt(self, cor: float) -> float:
        """A_opt(e) [m] of the tabulated 1-DoF cycle map (linear in e, clamped to the table)."""
        return float(np.interp(cor, self._cor, self._a_opt))

    def model_restitution(self, v: float) -> float:
        """The model floor's restitution at impact speed ``v`` [m/s] (tabulated ``floor_bounce``)."""
        return float(np.interp(v, self._speeds, self._e_floor))

    def amplitude_for(self, cor: float, v_d: float) -> float:
        """The commanded amplitude [m] for an identified COR at impact speed v_d (before the rate limit)."""
        pr = self.params
        e_model = self.model_restitution(v_d)
        if abs(cor - e_model) <= pr.dead_band:      # within the identification's scatter: nominal
            return self.A_nom
        A = self.A_nom + self.a_opt(cor) - self.a_opt(e_model)
        return float(min(max(A, pr.amplitude_range[0] * self.A_nom), pr.amplitude_range[1] * self.A_nom))

    def next_apex(self, z1: float, v1: float, cor: float) -> float:
        """The ball centre's apex [m] after the floor bounce that follows a release at height z1
        [m] with vertical velocity v1 [m/s] on a floor of restitution ``cor``: the free fall (4)
        to r_B at v_d = sqrt(v1^2 + 2 g (z1 - r_B)), the bounce to cor v_d, the free rise,
        z_apex = r_B + (cor v_d)^2 / (2 g) (``flight_apex``)."""
        pr = self.params
        return flight_apex(0.0, z1, v1, cor=cor, r_B=pr.r_B, g=pr.g, floor_contact_time=0.0)[1]

    def orbit_target(self, cor: float, A: float) -> tuple[float, float] | None:
        """(phi*, z*) of the analytic orbit (``orbit_apex``) at restitution ``cor`` and amplitude A
        [m] (rounded to 1e-3 and 1e-4 for the cache); None when there is no valid cycle."""
        return _orbit_target(self.params.ball1d(round(float(cor), 3)), self.params.hand.with_(A=round(float(A), 4)))

    def reentry_targets(self, t1: float, z1: float, v1: float, cor: float, cor_orbit: float, A: float,
                        tau_now: float) -> tuple[float, float, float] | None:
        """(tau, dz, t_a) of the re-entry (module docstring) after a release (t1, z1, v1) for the
        floor restitution ``cor`` of the prediction and ``cor_orbit`` of the orbit at amplitude A,
        the clock shift wrapped to the period nearest ``tau_now``, bounded, and the predicted
        apex time t_a [s]; the orbit of the model floor at A_nom where (``cor_orbit``, A) has none;
        None: no orbit at all."""
        pr = self.params
        target = self.orbit_target(cor_orbit, A)
        if target is None:     # no analytic orbit there (e.g. e 0.789 at A 0.2266): the model floor's
            target = self.orbit_target(self._e_orbit_nominal, self.A_nom)
        if target is None:
            return None
        t_a, z_a = flight_apex(t1, z1, v1, cor=cor, r_B=pr.r_B, g=pr.g, floor_contact_time=self._floor_time)
        step, dz = reentry_shift(t_a - tau_now, z_a, target[0], target[1], pr.hand.T)   # tau - tau_now
        step = pr.reentry_gain[1] * dead_zone(step, pr.reentry_dead_band[1])
        dz = pr.reentry_gain[0] * dead_zone(dz, pr.reentry_dead_band[0])
        m_t, m_z = pr.reentry_max_shift, pr.reentry_max_offset
        return float(tau_now + min(max(step, -m_t), m_t)), float(min(max(dz, -m_z), m_z)), float(t_a)

    def lowest_plane(self, A: float, lag: float) -> float:
        """The lowest height [m] the hand's finger plane reaches in a period of (22) at amplitude
        A [m] without an offset: the commanded z0 - q A plus the hand's measured lag [m]."""
        hp = self.params.hand
        return float(hp.z0 - hp.q * A + lag)

    def offset_for(self, apex: float, A: float, lag: float) -> float:
        """The catch offset [m] (<= 0) that lowers the hand's trajectory until the ball top at the
        next apex (centre ``apex``) overlaps the lowest reachable finger plane by ``catch_depth``:
        min(0, apex + r_B - catch_depth - lowest_plane(A, lag)), bounded by ``max_offset``."""
        pr = self.params
        dz = apex + pr.r_B - pr.catch_depth - self.lowest_plane(A, lag)
        return float(min(0.0, max(dz, -pr.max_offset)))

    @property
    def floor_contact_time(self) -> float:
        """The model floor's contact duration [s] at 4 m/s (``floor_bounce``)."""
        return self._floor_time

    # ---- the system -----------------------------------------------------------------------------
    def _update(self, context, discrete_state):
        pr = self.params
        s = context.get_discrete_state(self._state).get_value().copy()
        t = context.get_time()
        mode = int(round(self._mode_port.Eval(context)[0]))
        prev = int(s[_PREV_MODE])
        x = self._ball_port.Eval(context)
        if self._desired_port.HasValue(context):       # the reach (ball centre touching the plane)
            pose = self._pose_port.Eval(context)
            s[_LOW_MEAS] = min(s[_LOW_MEAS], catch_height(pose, x[:2], pr.contact_point_EE, pr.r_B, 0.0))
            s[_LOW_CMD] = min(s[_LOW_CMD], catch_height(self._desired_port.Eval(context), x[:2],
                                                        pr.contact_point_EE, pr.r_B, 0.0))
        if prev == CONTACT and mode != CONTACT:          # release: the estimate after the contact
            s[_T1], s[_Z1], s[_V1], s[_HAVE_RELEASE] = t, x[2], x[5], 1.0
            if s[_LOW_MEAS] < _NO_LOW and s[_LOW_CMD] < _NO_LOW:
                s[_LAG] = max(0.0, s[_LOW_MEAS] - s[_LOW_CMD])
            s[_LOW_MEAS] = s[_LOW_CMD] = _NO_LOW
            v_d = math.sqrt(max(x[5] ** 2 + 2.0 * pr.g * (x[2] - pr.r_B), 0.0))
            if pr.reentry:                              # the re-entry to the orbit (module docstring)
                if t >= pr.reentry_start:
                    e = s[_E_HAT] if s[_N] > 0 else self.model_restitution(v_d)
                    e_orbit = e if s[_N] > 0 and abs(s[_E_HAT] - s[_E_MODEL]) > pr.dead_band else self._e_orbit_nominal
                    A_orbit = s[_A_TARGET]
                    if pr.apex_feedback:                # the fixed model orbit, and the amplitude from its apex
                        e_orbit, A_orbit = self._e_orbit_nominal, self.A_nom
                        self._apex_step(s, x[2], x[5], e)
                    now = self.shift(s, t)
                    got = self.reentry_targets(t, x[2], x[5], e, e_orbit, A_orbit, float(now[0, 0]))
                    if got is not None:      # the blend ends reentry_lead before the predicted apex
                        D = min(pr.reentry_blend, max(got[2] - pr.reentry_lead - t, 0.5 * pr.reentry_blend))
                        s[_SH_T0], s[_SH_D] = t, D
                        s[_SH_C:_EPS] = stop_polynomial(now, got[:2], D).ravel()
            elif pr.max_offset > 0.0:                    # meet the next apex (module docstring)
                e = s[_E_HAT] if s[_N] > 0 else self.model_restitution(
                    math.sqrt(max(x[5] ** 2 + 2.0 * pr.g * (x[2] - pr.r_B), 0.0)))
                s[_DZ_TARGET] = self.offset_for(self.next_apex(x[2], x[5], e), s[_A_TARGET], s[_LAG])
        elif prev != CONTACT and prev >= 0 and mode == CONTACT and s[_HAVE_RELEASE] > 0.5:
            t3 = t - pr.period - pr.detection_delay       # the mode was decided at the previous sample
            z3 = catch_height(self._pose_port.Eval(context), x[:2], pr.contact_point_EE, pr.r_B,
                              pr.onset_compression)
            e, v_d = identify_restitution(s[_T1], s[_Z1], s[_V1], t3, z3, r_B=pr.r_B, g=pr.g,
                                          floor_contact_time=self._floor_time)
            s[_HAVE_RELEASE] = 0.0
            if math.isfinite(e) and pr.restitution_range[0] < e < pr.restitution_range[1]:
                s[_E_HAT] = e if s[_N] == 0 else s[_E_HAT] + pr.filter_gain * (e - s[_E_HAT])
                s[_E_MODEL] = self.model_restitution(v_d)
                s[_N] += 1
                if not pr.apex_feedback:
                    s[_A_TARGET] = self.amplitude_for(s[_E_HAT], v_d)
        s[_PREV_MODE] = mode
        step = pr.max_rate * pr.period
        dA = min(max(s[_A_TARGET] - s[_A], -step), step)
        s[_A] += dA
        s[_ADOT] = dA / pr.period
        step = pr.offset_rate * pr.period
        dz = min(max(s[_DZ_TARGET] - s[_DZ], -step), step)
        s[_DZ] += dz
        s[_DZDOT] = dz / pr.period
        discrete_state.get_mutable_vector(self._state).SetFromVector(s)

    def _apex_step(self, s: np.ndarray, z1: float, v1: float, cor: float) -> None:
        """The apex-energy feedback at a release (z1 [m], v1 [m/s]) for the floor restitution
        ``cor`` of the prediction: the apex error to the model orbit's, its integral and the
        target amplitude in the state ``s`` (``apex_energy_command``; bounds ``amplitude_range``)."""
        pr = self.params
        target = self.orbit_target(self._e_orbit_nominal, self.A_nom)
        if target is None:
            return
        z_a = flight_apex(0.0, z1, v1, cor=cor, r_B=pr.r_B, g=pr.g, floor_contact_time=0.0)[1]
        lo, hi = pr.amplitude_range
        dA, s[_INT] = apex_energy_command(z_a - target[1], s[_INT], gains=(pr.apex_gains[0], pr.apex_gains[1]),
                                          sensitivity=self.apex_sensitivity, band=pr.apex_dead_band,
                                          bounds=((lo - 1.0) * self.A_nom, (hi - 1.0) * self.A_nom))
        s[_EPS] = z_a - target[1]
        s[_A_TARGET] = self.A_nom + dA

    def _calc_apex(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        output.SetFromVector([s[_EPS], s[_INT]])

    def _calc_amplitude(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        output.SetFromVector([s[_A], s[_ADOT]])

    def _calc_cor(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        output.SetFromVector([s[_E_HAT], s[_E_MODEL], s[_N]])

    def _calc_offset(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        output.SetFromVector([s[_DZ], s[_DZDOT]])

    @staticmethod
    def shift(s: np.ndarray, t: float) -> np.ndarray:
        """The re-entry shift (3, 2) [[tau, dz], [taudot, dzdot], [tauddot, dzddot]] at t of the
        regulator state ``s`` (its blend quintic; at rest after it, 0 before any)."""
        if s[_SH_D] <= 0.0:
            return np.zeros((3, 2))
        c = s[_SH_C:_EPS].reshape(6, 2)
        u = t - s[_SH_T0]
        if u >= s[_SH_D]:
            out = np.zeros((3, 2))
            out[0] = polynomial_derivatives(c, s[_SH_D], 0)[0]
            return out
        return polynomial_derivatives(c, max(u, 0.0), 2)

    def _calc_shift(self, context, output):
        sh = self.shift(context.get_discrete_state(self._state).get_value(), context.get_time())
        output.SetFromVector(np.concatenate([sh[:, 0], sh[:, 1]]))


@functools.lru_cache(maxsize=256)
def _orbit_target(ball: BallParams, hand: HandParams) -> tuple[float, float] | None:
    try:
        return orbit_apex(ball, hand)
    except NoCycleError:
        return None


class AmplitudeScaledTrajectory(LeafSystem):
    """A joint-space plan of the dribbling hand with its amplitude scaled: the elastic arm's
    route for the ``CorEnergyRegulator`` amplitude, whose plan holds the vertical motion (22)
    (``diagrams.dribbling.elastic_arm``).

    With q_ref the plan's configuration at the hand's mean height z0 and k = A / A_nom,

        q_d = q_ref + k (q_plan - q_ref),   q_d^(m) = sum_j binom(m, j) k^(j) (q_plan - q_ref)^(m - j),

    which scales the hand's height about z0 by k to first order in the joint motion (the
    horizontal position and the palm direction are constant along the plan, so they stay, to
    first order). k passes the critically damped fourth-order low-pass omega^4 / (s + omega)^4
    of ``systems.elastic.task_correction`` (``filter_discretisation``), so q_d keeps four
    continuous derivatives (ESP+ needs q_d in C^4, Assumption 3 of Keppler et al.).

    .. pydrake_system::

        name: AmplitudeScaledTrajectory
        input_ports:
        - nominal_trajectory
        - hand_amplitude
        output_ports:
        - desired_trajectory

    ``nominal_trajectory`` ((N_DERIVATIVES + 1) n) [q, qdot, ..., q^(4)]; ``hand_amplitude`` (2)
    [A, Adot] (``CorEnergyRegulator``; unconnected: A_nom); ``desired_trajectory`` the scaled plan.
    Discrete state: the filter of k - 1 (4) and its held input (1).
    """

    def __init__(self, q_ref: ArrayLike, A_nom: float, *, omega: float = 20.0, period: float = OBSERVER_PERIOD) -> None:
        super().__init__()
        from systems.elastic.task_correction import filter_discretisation
        from systems.elastic.trajectory import N_DERIVATIVES

        self.q_ref = require_vector("q_ref", q_ref, None)
        self.n = n = self.q_ref.size
        self.A_nom = require_positive("A_nom", A_nom)
        self._nd = N_DERIVATIVES
        self._Ad, self._Bd, self._c4 = filter_discretisation(omega, period)
        self._binom = [[math.comb(m, j) for j in range(m + 1)] for m in range(N_DERIVATIVES + 1)]
        self._nominal = self.DeclareVectorInputPort("nominal_trajectory", (N_DERIVATIVES + 1) * n)
        self._amp = self.DeclareVectorInputPort("hand_amplitude", 2)
        self._state = self.DeclareDiscreteState(5)
        self.DeclarePeriodicDiscreteUpdateEvent(require_positive("period", period), 0.0, self._update)
        self.DeclareVectorOutputPort("desired_trajectory", (N_DERIVATIVES + 1) * n, self._calc,
                                     prerequisites_of_calc={self._nominal.ticket(), self.xd_ticket()})

    def _update(self, context, discrete_state):
        s = context.get_discrete_state(self._state).get_value()
        u = float(self._amp.Eval(context)[0]) / self.A_nom - 1.0 if self._amp.HasValue(context) else 0.0
        x = self._Ad @ s[:4] + self._Bd * u
        discrete_state.get_mutable_vector(self._state).SetFromVector(np.concatenate([x, [u]]))

    def scaled(self, nominal: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The scaled plan (N_DERIVATIVES + 1, n) from the nominal one and [k - 1, k', k'', k''', k'''']."""
        D = np.asarray(nominal, float).reshape(self._nd + 1, self.n).copy()
        D[0] -= self.q_ref
        k = np.concatenate([[1.0 + y[0]], y[1:]])
        out = np.zeros_like(D)
        for m in range(self._nd + 1):
            for j in range(m + 1):
                out[m] += self._binom[m][j] * k[j] * D[m - j]
        out[0] += self.q_ref
        return out

    def _calc(self, context, output):
        s = context.get_discrete_state(self._state).get_value()
        y = np.concatenate([s[:4], [self._c4[:4] @ s[:4] + self._c4[4] * s[4]]])
        output.SetFromVector(self.scaled(self._nominal.Eval(context), y).ravel())
