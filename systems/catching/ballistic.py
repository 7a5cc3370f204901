"""Parameterisation of the ballistic flight path, eqs. (9)-(16) of Schill and Buss (T-RO 2018).

In the (u, w) plane of flight (w up, gravity -g w), an object released at time t_r < 0 from
(u_r, w_r) with speed nu_r and flight path angle alpha_r moves as (9)-(10). Along the path the
horizontal position u identifies the state: t(u) (11), wdot(u) (12), udot (13), the path angle
alpha(u) = atan(wdot / udot) (14), the acceleration along the path gamma_O(u) = -g sin(alpha(u))
(15) and the speed nu_O(u) (16). All functions are vectorised over u or t.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from systems.common.validation import check_fields, require_finite, require_positive, require_range


@dataclass(frozen=True)
class BallisticPath:
    """Release state of the object (Fig. 5).

    Attributes:
        u_r, w_r: release position [m]; nu_r: release speed [m/s] (> 0);
        alpha_r: release flight path angle [rad] in (-pi/2, pi/2) (the flight goes to +u);
        t_r: release time [s] (< 0: the catch phase starts at t = 0); g: gravity [m/s^2].
    """

    u_r: float = 0.0
    w_r: float = 0.0
    nu_r: float = 3.0
    alpha_r: float = np.radians(45.0)
    t_r: float = -0.3
    g: float = 9.81

    def __post_init__(self):
        check_fields(self)
        require_finite("BallisticPath.u_r", self.u_r)
        require_finite("BallisticPath.w_r", self.w_r)
        require_positive("BallisticPath.nu_r", self.nu_r)
        require_range("BallisticPath.alpha_r", self.alpha_r, -np.pi / 2, np.pi / 2, lo_open=True, hi_open=True)
        require_range("BallisticPath.t_r", self.t_r, None, 0.0, hi_open=True)
        require_positive("BallisticPath.g", self.g)

    # (9)-(10)
    def position(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float) - self.t_r
        return (self.u_r + self.nu_r * t * np.cos(self.alpha_r),
                self.w_r + self.nu_r * t * np.sin(self.alpha_r) - 0.5 * self.g * t * t)

    def velocity(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t, float) - self.t_r
        return self.nu_r * np.cos(self.alpha_r) + 0 * t, self.nu_r * np.sin(self.alpha_r) - self.g * t

    # (11)-(16)
    def time_of_u(self, u: ArrayLike) -> np.ndarray:
        return (np.asarray(u, float) - self.u_r) / (self.nu_r * np.cos(self.alpha_r)) + self.t_r

    def udot(self) -> float:
        return float(self.nu_r * np.cos(self.alpha_r))

    def wdot_of_u(self, u: ArrayLike) -> np.ndarray:
        return self.nu_r * np.sin(self.alpha_r) - self.g * (np.asarray(u, float) - self.u_r) / (self.nu_r * np.cos(self.alpha_r))

    def alpha_of_u(self, u: ArrayLike) -> np.ndarray:
        return np.arctan(self.wdot_of_u(u) / self.udot())

    def gamma_O(self, u: ArrayLike) -> np.ndarray:
        return -self.g * np.sin(self.alpha_of_u(u))

    def nu_O(self, u: ArrayLike) -> np.ndarray:
        return np.sqrt(self.udot() ** 2 + self.wdot_of_u(u) ** 2)
