"""Contact-force laws of the 6-DoF dribbling model, Sec. II-B of Haddadin et al. (T-RO 2018).

One module holds the laws; the ball (``systems.dribbling.ball6d.Ball6D``) and the observers
(``systems.dribbling.observer3d.BallObserver3D``) use the same functions.

Floor normal force, Hunt-Crossley (7), for penetration delta = r_B - z_B > 0:

    F_n = K_F delta + D_F delta deltadot,   clipped at F_n >= 0,    K_F = 35000 N/m, D_F = 1600 Ns/m

The printed (7), ``[-K_F (z_B - r_B) - D_F (z_B - r_B) zdot_B] e_z``, has the sign of the
damping term reversed: with z_B - r_B < 0 and zdot_B < 0 (compression) it *lowers* the force,
i.e. it adds energy. The dissipative Hunt-Crossley form above is what the model describes
(the energy balance in ``tests/test_contact.py`` fails for the printed sign). Its restitution
is about 1 - 2 D_F v / (3 K_F) = 0.87 at 4 m/s (Hunt and Crossley's relation), close to the ball's COR.
The clip removes the sticking pull Hunt-Crossley produces when the ball separates quickly.

Tangential force, lumped LuGre (8)-(11) with internal slip state s:

    sdot = |v_r| - sigma_0 |v_r| s / g(v_r)                                           (8)
    F_t  = (sigma_0 s + sigma_1 sdot + sigma_2 |v_r|) |F_n|   opposite to v_r          (9)
    g(v_r) = mu_c + (mu_s - mu_c) exp(-|v_r / v_s|^alpha)                             (10)
    [sigma_0, sigma_1, sigma_2, mu_c, mu_s, v_s, alpha] = [1000 1/m, 100 s/m, 0.1 s/m, 0.8, 0.9, 20 m/s, 1]   (11)

The steady state s = g / sigma_0 gives the friction coefficient g(v_r) + sigma_2 |v_r|. The
direction v_r / |v_r| is regularised as v_r / max(|v_r|, v_reg) (``LuGreParams.v_reg``,
default 1 cm/s): below v_reg the friction acts as a viscous law (micro-slip), so the ODE stays
integrable when the contact point rolls or sticks (v_r -> 0); the paper leaves this open.
With 1 mm/s the rolling contact has a 44 us time constant and the planar dribbling diagram
needs twice the integrator steps; its trajectory changes by 4e-5 m over 2.5 s.
Relative velocity at the floor (12), with the product in the order that makes a rolling ball slip-free
(the printed [0 0 -r_B]^T x omega_B gives slip 2v): v_r = [e_x e_y 0] (xdot_B + omega_B x [0 0 -r_B]^T).

Hand (finger) normal force (13)-(14): the finger plane is x = delta_x of {EE}; the ball lies on
the +x side of {EE} (x_EE is the palm normal pointing towards the ball); penetration
d = delta_x + r_B - x_B^EE > 0 means contact and the finger pushes the ball with
K(z_F) d along +x_EE. (The printed (13)-(14) and Sec. IV-D put the plane at +delta_x and at
-delta_x respectively; this module fixes one convention.) The fingers are massless and
undamped (spring steel).

Finger stiffness (15)-(17): a cantilever of length L clamped at z = delta_z of {EE} (along
+z_EE), loaded at distance z_F from the clamp. Integrating (15) with the moment (16) and
w(0) = w'(0) = 0 gives w(z_F) = F z_F^3 / (3 E I_y), i.e.

    K(z_F) = 3 E I_y / z_F^3,   I_y = b h^3 / 12.                                      (17)

The printed (17), E I_y / (3 z_F^3), is 9 times smaller than the integral of (15)-(16)
(``beam_deflection_numeric`` integrates (15)-(16) independently; the test compares both).
With E = 210000 N/mm^2, b = 30 mm, h = 1 mm (Sec. V-C), E I_y = 0.525 N m^2 and
K = 197 N/m at z_F = 0.2 m, the hand stiffness range the 1-DoF analysis favours.

Rigid plate hand (not in the paper; the hand of ``diagrams/dribbling/elastic_arm.py``, where
the arm's joint springs are the only elasticity): a disk of radius ``radius`` in the plane
x_EE = delta_x of {EE}, centred on the x_EE axis, with the ball touching it from the +x side
as on the finger plane. Penetration d = delta_x + r_B - x_B^EE > 0 (ball centre within the
disk's radius) gives the Hunt-Crossley normal force (7) of the ball's own compliance,
K d + D d ddot with ddot = -n . (v_B - v_hand(r_C)), along +x_EE; the tangential force is the
hand's LuGre law (8)-(11).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike

from systems.common.validation import check_fields, require_finite, require_positive, require_range
from systems.common.vec3 import cross


@dataclass(frozen=True)
class HuntCrossleyParams:
    """Floor normal contact (7).

    Attributes:
        K: stiffness [N/m], > 0.
        D: Hunt-Crossley damping [Ns/m^2], >= 0.
    """

    K: float = 35000.0
    D: float = 1600.0

    def __post_init__(self):
        check_fields(self)
        require_positive("HuntCrossleyParams.K", self.K)
        require_range("HuntCrossleyParams.D", self.D, 0.0, None)


@dataclass(frozen=True)
class LuGreParams:
    """Lumped LuGre tangential model (8)-(11); defaults are the paper's values (11).

    Attributes:
        sigma_0: lumped rubber stiffness [1/m] > 0.
        sigma_1: lumped rubber damping [s/m] >= 0.
        sigma_2: viscous relative damping [s/m] >= 0.
        mu_c: normalised Coulomb friction [1], > 0.
        mu_s: normalised static friction [1], >= mu_c.
        v_s: Stribeck velocity [m/s] > 0.
        alpha: steady-state shape exponent [1], > 0.
        v_reg: regularisation speed [m/s] > 0 of the force direction (not in the paper; 1 cm/s).
    """

    sigma_0: float = 1000.0
    sigma_1: float = 100.0
    sigma_2: float = 0.1
    mu_c: float = 0.8
    mu_s: float = 0.9
    v_s: float = 20.0
    alpha: float = 1.0
    v_reg: float = 1e-2

    def __post_init__(self):
        check_fields(self)
        require_positive("LuGreParams.sigma_0", self.sigma_0)
        require_range("LuGreParams.sigma_1", self.sigma_1, 0.0, None)
        require_range("LuGreParams.sigma_2", self.sigma_2, 0.0, None)
        require_positive("LuGreParams.mu_c", self.mu_c)
        require_range("LuGreParams.mu_s", self.mu_s, self.mu_c, None, lo_name="LuGreParams.mu_c")
        require_positive("LuGreParams.v_s", self.v_s)
        require_positive("LuGreParams.alpha", self.alpha)
        require_positive("LuGreParams.v_reg", self.v_reg)


@dataclass(frozen=True)
class FingerParams:
    """Elastic hand of Figs. 4, 5, 7 as one documented equivalent finger plane.

    The paper's hand has three spring-steel fingers in one plane (outer ones slightly tilted,
    Fig. 5). The model uses one equivalent finger: the ball loads the finger it touches
    (the middle one under the controller (85)), so the bending stiffness is that of one
    finger, b = 30 mm wide; the plane is ``width`` wide (three fingers and their gaps) so a
    ball off the middle finger still finds a support. The tilt of the outer fingers is not
    modelled (the lateral stabilisation comes from the controller (86)-(87)).

    Attributes:
        E: Young's modulus [N/m^2] (spring steel, 210000 N/mm^2).
        b, h: finger cross-section width and thickness [m] (30 mm, 1 mm; Sec. V-C).
        length: free finger length L [m] (not stated; 0.30 m).
        width: lateral extent of the finger plane along y_EE [m] (0.10 m).
        delta_x: finger plane x_EE = delta_x [m] (0.03 m: mounting plate and foam).
        delta_z: clamp position along z_EE [m] (0.05 m).
        z_F_min: smallest lever arm [m] used in K(z_F) (K is capped near the clamp, where the
            mounting is rigid; 0.02 m).
        nominal_contact: distance from the clamp to the intended contact point [m] (0.2 m;
            Delta_H = delta_z + nominal_contact is the offset of (85)).
    """

    E: float = 210e9
    b: float = 0.030
    h: float = 0.001
    length: float = 0.30
    width: float = 0.10
    delta_x: float = 0.03
    delta_z: float = 0.05
    z_F_min: float = 0.02
    nominal_contact: float = 0.20

    def __post_init__(self):
        check_fields(self)
        for f in ("E", "b", "h", "length", "width", "z_F_min", "nominal_contact"):
            require_positive(f"FingerParams.{f}", getattr(self, f))
        require_range("FingerParams.delta_x", self.delta_x, -1.0, 1.0)
        require_range("FingerParams.delta_z", self.delta_z, -1.0, 1.0)
        require_range("FingerParams.z_F_min", self.z_F_min, 0.0, self.length, lo_open=True, hi_open=True,
                      hi_name="FingerParams.length")
        require_range("FingerParams.nominal_contact", self.nominal_contact, self.z_F_min, self.length,
                      lo_name="FingerParams.z_F_min", hi_name="FingerParams.length")

    @property
    def I_y(self) -> float:
        """Area moment of the finger section b h^3 / 12 [m^4]."""
        return self.b * self.h ** 3 / 12.0

    @property
    def Delta_H(self) -> float:
        """Offset from {EE} to the intended contact point along z_EE [m] ((85))."""
        return self.delta_z + self.nominal_contact

    def with_(self, **changes: Any) -> FingerParams:
        return replace(self, **changes)


@dataclass(frozen=True)
class PlateParams:
    """Rigid plate hand (module docstring): the ball's own Hunt-Crossley compliance is the
    contact's only elasticity.

    Attributes:
        delta_x: plate surface x_EE = delta_x [m] (0.04 m: half the hand's thickness).
        radius: disk radius [m] (0.12 m).
        contact: Hunt-Crossley normal law (7) of the ball on the plate (default: the floor's,
            the same ball on a rigid surface).
    """

    delta_x: float = 0.04
    radius: float = 0.12
    contact: HuntCrossleyParams = HuntCrossleyParams()

    def __post_init__(self):
        check_fields(self)
        require_range("PlateParams.delta_x", self.delta_x, -1.0, 1.0)
        require_positive("PlateParams.radius", self.radius)
        if not isinstance(self.contact, HuntCrossleyParams):
            raise ValueError(f"PlateParams.contact = {self.contact!r} must be a HuntCrossleyParams")


@dataclass(frozen=True)
class ContactParams:
    """All contact laws of the 6-DoF ball: floor (7)-(12) and hand (13)-(17).

    The floor uses the paper's LuGre values (11). The paper gives none for the hand ("calculated
    analog"); the hand uses (11) except sigma_1 = 1 s/m: with sigma_1 = 100 s/m the bristle
    damping term sigma_1 sdot ~ sigma_1 |v_r| dominates at contact onset (s = 0), and in the
    slow, lightly loaded finger contact it produced tangential forces of up to 6 |F_n| that
    oscillated in sign (about 30 |F_n| for 0.3 m/s sliding), which no foam-on-leather contact
    shows and which corrupts the solidification (64)-(65) the observer relies on.

    Attributes:
        floor: the floor's normal contact (7).
        floor_friction: the floor's LuGre friction (8)-(11), the paper's values (11).
        finger: the elastic hand's geometry (13)-(17).
        hand_friction: the hand's LuGre friction.
    """

    floor: HuntCrossleyParams = HuntCrossleyParams()
    floor_friction: LuGreParams = LuGreParams()
    finger: FingerParams = FingerParams()
    hand_friction: LuGreParams = LuGreParams(sigma_1=1.0)

    def __post_init__(self):
        check_fields(self)
        for f, cls in (("floor", HuntCrossleyParams), ("floor_friction", LuGreParams),
                       ("finger", FingerParams), ("hand_friction", LuGreParams)):
            if not isinstance(getattr(self, f), cls):
                raise ValueError(f"ContactParams.{f} = {getattr(self, f)!r} must be a {cls.__name__}")


# ---- laws ---------------------------------------------------------------------------------
@overload
def hunt_crossley_force(delta: float, delta_dot: float, p: HuntCrossleyParams = ...) -> float: ...
@overload
def hunt_crossley_force(delta: ArrayLike, delta_dot: ArrayLike, p: HuntCrossleyParams = ...) -> float | np.ndarray: ...
def hunt_crossley_force(delta: ArrayLike, delta_dot: ArrayLike,
                        p: HuntCrossleyParams = HuntCrossleyParams()) -> float | np.ndarray:
    """Normal force magnitude (7), dissipative sign: K delta + D delta deltadot, >= 0, 0 for delta <= 0.

    Vectorised over arrays; two Python floats take a scalar path (the per-integrator-stage
    route of ``Ball6D``) and return a float."""
    if type(delta) is float and type(delta_dot) is float:
        if delta <= 0.0:
            return 0.0
        f = p.K * delta + p.D * delta * delta_dot
        return f if f > 0.0 else 0.0
    delta = np.asarray(delta, float)
    f = p.K * delta + p.D * delta * np.asarray(delta_dot, float)
    return np.where(delta > 0.0, np.maximum(f, 0.0), 0.0)


#: Impact speed [m/s] at which a relative restitution error of the floor is stated (the dribbling
#: cycle's ~4 m/s floor impact; ``floor_with_cor_error``).
COR_REFERENCE_SPEED = 4.0


def hunt_crossley_restitution(v: float, p: HuntCrossleyParams = HuntCrossleyParams()) -> float:
    """Hunt and Crossley's restitution of (7) at impact speed ``v`` [m/s]: 1 - 2 D v / (3 K)
    (first order in D v / K; 0.878 for the paper's floor at 4 m/s)."""
    return 1.0 - 2.0 * p.D * float(v) / (3.0 * p.K)


def floor_restitution(v: float, floor: HuntCrossleyParams = HuntCrossleyParams(), m_B: float = 0.6,
                      g: float = 9.81) -> float:
    """The restitution of the floor law (7) as ``Ball6D`` applies it: rebound speed over impact
    speed ``v`` [m/s] of a ball of mass ``m_B`` [kg] falling on the floor under gravity ``g``,
    the clipped Hunt-Crossley force max(0, K delta + D delta deltadot) integrated over the
    contact (the penetration delta from 0 back to 0; classical Runge-Kutta, 4000 steps per
    undamped half period, the exit located by the last step's cubic Hermite interpolant).
    Accurate to about 1e-7 where ``hunt_crossley_restitution`` is first order (0.889 against
    0.878 for the paper's floor and ball at 4 m/s). ``floor_bounce`` gives the contact's
    duration as well."""
    return floor_bounce(v, floor, m_B, g)[0]


def floor_bounce(v: float, floor: HuntCrossleyParams = HuntCrossleyParams(), m_B: float = 0.6,
                 g: float = 9.81) -> tuple[float, float]:
    """(restitution, duration [s]) of one bounce on the floor law (7) at impact speed ``v``
    (``floor_restitution``'s integration): the rebound speed over ``v`` and the time from the
    touch (penetration 0, moving down) to the exit (penetration 0, moving up), about 13 ms for
    the paper's floor and ball at 4 m/s."""
    v = require_positive("v", v)
    m_B = require_positive("m_B", m_B)
    g = require_range("g", g, 0.0, None)
    K, D = floor.K, floor.D
    h = math.pi * math.sqrt(m_B / K) / 4000.0

    def acc(d: float, dd: float) -> float:
        f = K * d + D * d * dd
        return g - (f if f > 0.0 else 0.0) / m_B

    d, dd = 0.0, v
    for k in range(4_000_000):
        k1d, k1v = dd, acc(d, dd)
        k2d, k2v = dd + 0.5 * h * k1v, acc(d + 0.5 * h * k1d, dd + 0.5 * h * k1v)
        k3d, k3v = dd + 0.5 * h * k2v, acc(d + 0.5 * h * k2d, dd + 0.5 * h * k2v)
        k4d, k4v = dd + h * k3v, acc(d + h * k3d, dd + h * k3v)
        d1 = d + h * (k1d + 2 * k2d + 2 * k3d + k4d) / 6.0
        dd1 = dd + h * (k1v + 2 * k2v + 2 * k3v + k4v) / 6.0
        if d1 <= 0.0 and dd1 < 0.0:   # left the floor within this step: the root of the Hermite cubic
            lo, hi = 0.0, 1.0
            for _ in range(60):
                s = 0.5 * (lo + hi)
                h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
                if h00 * d + h10 * h * dd + h01 * d1 + h11 * h * dd1 > 0.0:
                    lo = s
                else:
                    hi = s
            s = 0.5 * (lo + hi)
            vel = ((6 * s**2 - 6 * s) * d + (3 * s**2 - 4 * s + 1) * h * dd + (-6 * s**2 + 6 * s) * d1
                   + (3 * s**2 - 2 * s) * h * dd1) / h
            return float(-vel / v), float((k + s) * h)
        d, dd = d1, dd1
    raise ValueError(f"floor_restitution: the ball does not leave the floor (K = {K}, D = {D}, v = {v})")


def cor_error_range(floor: HuntCrossleyParams, v: float = COR_REFERENCE_SPEED, m_B: float = 0.6,
                    g: float = 9.81) -> tuple[float, float]:
    """The open interval of relative restitution errors ``e`` for which (1 + e) times the
    restitution of ``floor`` at ``v`` (``floor_restitution``) stays in (0, 1): (-1, 1 / e0 - 1)."""
    return -1.0, 1.0 / floor_restitution(v, floor, m_B, g) - 1.0


def floor_with_cor_error(floor: HuntCrossleyParams, error: float, *, m_B: float = 0.6, g: float = 9.81,
                         name: str = "ball_cor_error", v: float = COR_REFERENCE_SPEED) -> HuntCrossleyParams:
    """The floor law whose restitution at the impact speed ``v`` (``COR_REFERENCE_SPEED``) for a
    ball of mass ``m_B`` is (1 + ``error``) times that of ``floor`` (``floor_restitution``,
    exact, the ball as ``Ball6D`` simulates it): D changed (root of the monotone restitution
    in D, bracketed), K kept, so the contact's stiffness stays and only its dissipation
    differs (a model error of the floor's COR). ``ValueError`` naming ``name`` when the
    restitution would leave (0, 1) (``cor_error_range``); ``error`` 0 returns ``floor``."""
    error = require_finite(name, error)
    if error == 0.0:
        return floor
    e0 = floor_restitution(v, floor, m_B, g)
    lo, hi = -1.0, 1.0 / e0 - 1.0
    require_range(name, error, lo, hi, lo_open=True, hi_open=True)
    target = (1.0 + error) * e0

    def gap(D: float) -> float:
        return floor_restitution(v, HuntCrossleyParams(K=floor.K, D=D), m_B, g) - target
    if error > 0.0:
        D_lo, D_hi = 0.0, floor.D
    else:
        D_lo, D_hi = floor.D, max(floor.D, 1.0) * 2.0
        while gap(D_hi) > 0.0:
            D_lo, D_hi = D_hi, 2.0 * D_hi
            if D_hi > 1e9 * max(floor.D, 1.0):
                raise ValueError(f"{name} = {error!r}: no floor damping reaches the restitution {target:.4g}")
    g_lo, g_hi = gap(D_lo), gap(D_hi)      # gap decreases in D: g_lo >= 0 >= g_hi
    side = 0
    for _ in range(100):                    # Illinois regula falsi
        D = (D_lo * g_hi - D_hi * g_lo) / (g_hi - g_lo)
        gD = gap(D)
        if abs(gD) < 1e-9 or D_hi - D_lo < 1e-12 * D_hi:
            break
        if gD > 0.0:
            D_lo, g_lo = D, gD
            if side == 1:
                g_hi *= 0.5
            side = 1
        else:
            D_hi, g_hi = D, gD
            if side == -1:
                g_lo *= 0.5
            side = -1
    return HuntCrossleyParams(K=floor.K, D=float(D))


def lugre_g(speed: ArrayLike, p: LuGreParams = LuGreParams()) -> np.ndarray:
    """Stribeck curve (10): g = mu_c + (mu_s - mu_c) exp(-|v/v_s|^alpha)."""
    return p.mu_c + (p.mu_s - p.mu_c) * np.exp(-np.abs(np.asarray(speed, float) / p.v_s) ** p.alpha)


def lugre_slip_rate(s: ArrayLike, speed: ArrayLike, p: LuGreParams = LuGreParams()) -> np.ndarray:
    """(8): sdot = |v_r| - sigma_0 |v_r| s / g(v_r)."""
    v = np.abs(np.asarray(speed, float))
    return v - p.sigma_0 * v * np.asarray(s, float) / lugre_g(v, p)


def lugre_force_magnitude(s: ArrayLike, speed: ArrayLike, normal_force: ArrayLike,
                          p: LuGreParams = LuGreParams()) -> np.ndarray:
    """(9): |F_t| = (sigma_0 s + sigma_1 sdot + sigma_2 |v_r|) |F_n| (may be < 0 in transients)."""
    v = np.abs(np.asarray(speed, float))
    sdot = lugre_slip_rate(s, v, p)
    return (p.sigma_0 * np.asarray(s, float) + p.sigma_1 * sdot + p.sigma_2 * v) * np.abs(normal_force)


def lugre_steady_state(speed: ArrayLike, p: LuGreParams = LuGreParams()) -> tuple[np.ndarray, np.ndarray]:
    """Steady slip s = g / sigma_0 and friction coefficient g + sigma_2 |v| of (8)-(9)."""
    g = lugre_g(speed, p)
    return g / p.sigma_0, g + p.sigma_2 * np.abs(np.asarray(speed, float))


def lugre_tangential_scale(s: float, speed: float, normal_force: float,
                           p: LuGreParams = LuGreParams()) -> tuple[float, float]:
    """The scalar core of (8)-(10) for a slip ``s`` and relative speed |v_r| = ``speed``:
    ``(c, sdot)`` with the tangential force F_t = c v_r (c <= 0 while the force magnitude (9)
    is positive; the direction regularised as v_r / max(|v_r|, v_reg)) and the slip rate (8)."""
    g = p.mu_c + (p.mu_s - p.mu_c) * math.exp(-(speed / p.v_s) ** p.alpha)
    sdot = speed - p.sigma_0 * speed * s / g
    mag = (p.sigma_0 * s + p.sigma_1 * sdot + p.sigma_2 * speed) * abs(normal_force)
    return -mag / (speed if speed > p.v_reg else p.v_reg), sdot


def lugre_tangential_force(s: float, v_r: ArrayLike, normal_force: float,
                           p: LuGreParams = LuGreParams()) -> tuple[np.ndarray, float]:
    """Tangential force vector (9) opposite to ``v_r`` and the slip rate (8): ``(F_t, sdot)``.

    The direction is ``v_r / max(|v_r|, v_reg)`` (regularised, see the module docstring);
    ``lugre_tangential_scale`` is the scalar core.
    """
    v_r = np.asarray(v_r, float)
    c, sdot = lugre_tangential_scale(float(s), math.sqrt(float(v_r @ v_r)), float(normal_force), p)
    return c * v_r, sdot


@overload
def finger_stiffness(z_F: float, p: FingerParams = ...) -> float: ...
@overload
def finger_stiffness(z_F: ArrayLike, p: FingerParams = ...) -> float | np.ndarray: ...
def finger_stiffness(z_F: ArrayLike, p: FingerParams = FingerParams()) -> float | np.ndarray:
    """K(z_F) = 3 E I_y / z_F^3 (17, integrated from (15)-(16)); z_F clipped to [z_F_min, L].
    Vectorised; a Python float takes a scalar path and returns a float."""
    if type(z_F) is float:
        z = p.z_F_min if z_F < p.z_F_min else (p.length if z_F > p.length else z_F)
    else:
        z = np.clip(np.asarray(z_F, float), p.z_F_min, p.length)
    return 3.0 * p.E * p.I_y / z ** 3


def finger_stiffness_printed(z_F: ArrayLike, p: FingerParams = FingerParams()) -> np.ndarray:
    """The printed (17), E I_y / (3 z_F^3), kept for comparison (9x softer than (15)-(16))."""
    return p.E * p.I_y / (3.0 * np.asarray(z_F, float) ** 3)


def beam_deflection_numeric(F: float, z_F: float, p: FingerParams = FingerParams(), n: int = 2001) -> float:
    """Deflection w(z_F) [m] of the cantilever under F at z_F by integrating (15) with (16).

    Independent of ``finger_stiffness``: trapezoidal double integration of -M_y / (E I_y)
    from the clamp with w(0) = w'(0) = 0.
    """
    z = np.linspace(0.0, z_F, n)
    M = F * z_F - F * z  # (16) for z <= z_F
    curv = -M / (p.E * p.I_y)  # (15)
    slope = np.concatenate([[0.0], np.cumsum(0.5 * (curv[1:] + curv[:-1]) * np.diff(z))])
    w = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(z))])
    return float(w[-1])


def finger_penetration(x: float, y: float, z: float, p: FingerParams, r_B: float) -> tuple[float, float]:
    """The scalar core of ``finger_contact`` for a ball centre (x, y, z) in {EE}: ``(d, z_F)``."""
    z_F = z - p.delta_z
    d = p.delta_x + r_B - x
    if d <= 0.0 or not (0.0 <= z_F <= p.length and abs(y) <= 0.5 * p.width and x > p.delta_x - r_B):
        d = 0.0
    return d, z_F


def finger_contact(ball_center_EE: Sequence[float] | np.ndarray, p: FingerParams, r_B: float) -> tuple[float, np.ndarray, float]:
    """Geometry of the hand contact (13) for a ball centre in {EE}.

    Returns ``(d, r_C, z_F)``: penetration d = delta_x + r_B - x_B (> 0 in contact, 0 when the
    ball is off the finger plane), the contact point r_C = (delta_x, y_B, z_B) on the plane
    (in {EE}) and the lever arm z_F = z_B - delta_z from the clamp.
    """
    x, y, z = (float(v) for v in ball_center_EE)
    d, z_F = finger_penetration(x, y, z, p, r_B)
    return d, np.array([p.delta_x, y, z]), z_F


def plate_penetration(x: float, y: float, z: float, p: PlateParams, r_B: float) -> float:
    """The scalar core of ``plate_contact`` for a ball centre (x, y, z) in {EE}: d."""
    d = p.delta_x + r_B - x
    if d <= 0.0 or y * y + z * z > p.radius * p.radius or x <= p.delta_x - r_B:
        d = 0.0
    return d


def plate_contact(ball_center_EE: Sequence[float] | np.ndarray, p: PlateParams, r_B: float) -> tuple[float, np.ndarray]:
    """Geometry of the plate contact for a ball centre in {EE}: ``(d, r_C)`` with the
    penetration d = delta_x + r_B - x_B (> 0 in contact; 0 off the disk or behind it) and the
    contact point r_C = (delta_x, y_B, z_B) on the plate (in {EE})."""
    x, y, z = (float(v) for v in ball_center_EE)
    return plate_penetration(x, y, z, p, r_B), np.array([p.delta_x, y, z])


def plate_ball_position_from_wrench(wrench_EE: ArrayLike, p: PlateParams, r_B: float) -> np.ndarray | None:
    """Ball centre in {EE} from the contact wrench on a plate hand: the contact point of the
    solidification (64) on the plane x_EE = delta_x, then r_B - d along the normal with the
    static Hunt-Crossley compression d = |F_n| / K (0.6 mm at 20 N). None without a contact point."""
    r_C = solidification_contact_point(wrench_EE, p)
    if r_C is None:
        return None
    F_n = abs(float(np.asarray(wrench_EE, float)[0]))
    return r_C + np.array([r_B - F_n / p.contact.K, 0.0, 0.0])


def solidification_contact_point(wrench_EE: ArrayLike, p: FingerParams | PlateParams) -> np.ndarray | None:
    """Contact point on the finger plane from a wrench (64): the line of action of the force
    ``r_S(lambda) = (F x M) / |F|^2 + lambda F`` intersected with x_EE = delta_x (``p``: the
    ``FingerParams`` or ``PlateParams`` whose ``delta_x`` places the plane).

    ``wrench_EE`` = [F, M] (force first) acting on the hand, moment about the {EE} origin.
    Returns None when the force is zero or parallel to the plane.
    """
    w = np.asarray(wrench_EE, float)
    F, M = w[:3], w[3:]
    F2 = float(F @ F)
    if F2 <= 0.0 or abs(F[0]) < 1e-9 * math.sqrt(F2):
        return None
    r0 = cross(F, M) / F2
    lam = (p.delta_x - r0[0]) / F[0]
    return r0 + lam * F


def ball_position_from_wrench(wrench_EE: ArrayLike, p: FingerParams, r_B: float,
                              direction: str = "normal") -> np.ndarray | None:
    """Ball centre in {EE} from the contact wrench on the hand, (64)-(65).

    ``direction="force"`` is the printed (65):

        r_B = r_C + F / |F| (-r_B + |F| / K(r_C)),   K from (17) at z_F = z_C - delta_z.

    It steps from the contact point along the force, which is the plane normal only without
    friction; a tangential force F_t shifts the estimate by about r_B |F_t| / |F| (8 cm at
    |F_t| = 0.7 |F|, which the sliding finger produces when the hand moves under the ball).
    ``direction="normal"`` (default) uses what the geometry gives exactly: a sphere touching
    the plane x_EE = delta_x has its centre on the plane normal through the contact point,
    at the distance r_B - d with the compression d = |F_n| / K, F_n = F . e_x:

        r_B = r_C + (r_B - |F_n| / K(r_C)) e_x.

    Both agree when F is normal to the plane. Returns None when no contact point exists
    (zero force or force parallel to the plane).
    """
    if direction not in ("normal", "force"):
        raise ValueError(f"direction = {direction!r} must be 'normal' or 'force'")
    r_C = solidification_contact_point(wrench_EE, p)
    if r_C is None:
        return None
    F = np.asarray(wrench_EE, float)[:3]
    K = float(finger_stiffness(r_C[2] - p.delta_z, p))
    if direction == "normal":
        return r_C + np.array([r_B - abs(F[0]) / K, 0.0, 0.0])
    nF = math.sqrt(float(F @ F))
    return r_C + F / nF * (-r_B + nF / K)
