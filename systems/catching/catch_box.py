"""The catching box of the 3-D arm catch: a square open box welded to the LWR's hand body.

Schill and Buss (T-RO 2018) catch with a nonactuated box end-effector (Sec. VI-A, Fig. 18); the
ball bounces in it with restitution rho and, when the box's normal acceleration relative to the
ball stays in [gamma_min, gamma_max] during P3, comes to rest within the Zeno time bound (27).
Table I gives rho = 0.35, the ball radius r = 0.015 m and, for the planar robot, a landing range
q3_max = 0.015 m along the box and a box height h_max = 0.005 m.

Box size (our choice, larger than Table I's): Table I's 15 mm landing range is the spread of a
repeatable *robot* throw caught in a known vertical plane. In 3-D the ball lands anywhere in a
patch of the box bottom whose size is set by the in-flight estimate of the catch point (3 mm
stereo noise gives a predicted catch point uncertain by several mm, a 3-sigma patch of 1-2 cm
in each tangential direction) plus the tracking error of the flexible-joint arm under joint
impedance (mm to cm at the P3 speeds). ``inner_size`` = 0.10 m (square bottom) leaves the ball's
centre +-0.035 m of play in both tangential directions. The walls are 0.03 m = 2 r high: the
throw-and-catch diagram found that with Table I's 5 mm walls a ball that lands off-centre rolls out
during P3/P4, and a wall of 2 r holds a ball whose centre reaches it at the resting height r.

Frames: B is the box frame, origin at the centre of the inner bottom surface, z the bottom's
normal pointing out of the box's opening, x and y along the walls. The box is welded to the
hand body H of ``urdf/lwr3_7dof.urdf`` (``body`` = "hand": the end-effector frame {EE}, whose
x axis is the tool axis, pointing away from the flange) at ``X_HB``: by default B's z along H's x
(the box opens along the tool axis), the bottom's inner surface ``position_in_body`` = 0.026 m
beyond the hand origin (in front of the hand's 6 mm mounting plate at x = 0.02 m, plus the
bottom's 3 mm). A ball resting on the bottom has its centre at z_B = ``ball_radius``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.math import RigidTransform, RollPitchYaw

from systems.catching.robot import TABLE_I
from systems.common.validation import check_fields, require_positive, require_range, require_vector

#: The LWR body the box is welded to (``urdf/lwr3_7dof.urdf``: the hand behind the wrist sensor).
BOX_BODY = "hand"


@dataclass(frozen=True)
class CatchBox3D:
    """Geometry, restitution and mounting of the catching box (module docstring).

    Attributes:
        inner_size: inner side length of the square bottom [m], > 2 ball_radius (default 0.10:
            larger than Table I's 0.015 m landing range; the module docstring says why).
        wall_height: height of the walls above the inner bottom surface [m], > 0 (default 0.03 =
            2 ball_radius).
        rho: coefficient of restitution of the ball on the box, in (0, 1) (Table I: 0.35).
        ball_radius: radius of the ball [m], > 0 (Table I: 0.015).
        thickness: thickness of the bottom and the walls [m], > 0.
        mass: mass of the box [kg], > 0 (a 3 mm aluminium box of this size: about 0.15 kg).
        body: name of the LWR body the box is welded to (default "hand").
        position_in_body: the box frame's origin (centre of the inner bottom surface) in the body
            frame [m].
        rpy_in_body: roll, pitch, yaw [rad] of the box frame in the body frame (default
            (0, pi/2, 0): the box's normal z_B along the hand's tool axis x_H).
        name: name of the box (its body and geometry names start with it).
    """

    inner_size: float = 0.10
    wall_height: float = 0.03
    rho: float = TABLE_I["rho"]
    ball_radius: float = TABLE_I["r"]
    thickness: float = 0.003
    mass: float = 0.15
    body: str = BOX_BODY
    position_in_body: tuple[float, float, float] = (0.026, 0.0, 0.0)
    rpy_in_body: tuple[float, float, float] = (0.0, math.pi / 2, 0.0)
    name: str = "catch_box"

    def __post_init__(self) -> None:
        check_fields(self)
        for f in ("wall_height", "ball_radius", "thickness", "mass"):
            require_positive(f"CatchBox3D.{f}", getattr(self, f))
        require_range("CatchBox3D.inner_size", self.inner_size, 2.0 * self.ball_radius, None, lo_open=True,
                      lo_name="2 ball_radius")
        require_range("CatchBox3D.rho", self.rho, 0.0, 1.0, lo_open=True, hi_open=True)
        require_vector("CatchBox3D.position_in_body", self.position_in_body, 3)
        require_vector("CatchBox3D.rpy_in_body", self.rpy_in_body, 3)
        if not self.body:
            raise ValueError(f"CatchBox3D.body = {self.body!r} must name a body of the arm")
        if not self.name:
            raise ValueError(f"CatchBox3D.name = {self.name!r} must be a non-empty string")

    # ---- derived geometry --------------------------------------------------------------------
    @property
    def play(self) -> float:
        """Half the square the ball's centre can take on the bottom: inner_size / 2 - ball_radius [m]."""
        return 0.5 * self.inner_size - self.ball_radius

    def X_HB(self) -> RigidTransform:
        """Pose of the box frame B in the frame of ``body``."""
        return RigidTransform(RollPitchYaw(np.asarray(self.rpy_in_body)), np.asarray(self.position_in_body))

    def normal_in_body(self) -> NDArray[np.float64]:
        """The box's opening normal z_B in the body frame."""
        out: NDArray[np.float64] = self.X_HB().rotation().matrix()[:, 2].copy()
        return out

    def ball_in_box(self, p_B: ArrayLike, *, tol: float = 0.0) -> bool:
        """Whether a ball centre at ``p_B`` (box frame) lies within the inner volume: over the
        bottom with the ball clear of the walls (|x|, |y| <= play + tol) and between the bottom
        (z >= ball_radius - tol) and the top of the walls (z <= wall_height)."""
        p = np.asarray(p_B, float).reshape(3)
        return bool(abs(p[0]) <= self.play + tol and abs(p[1]) <= self.play + tol
                    and self.ball_radius - tol <= p[2] <= self.wall_height)

    def collision_boxes(self) -> list[tuple[str, tuple[float, float, float], tuple[float, float, float]]]:
        """The box's solid parts as (name, size (3), centre in B (3)): the bottom and four walls,
        each ``thickness`` thick, the walls standing on the bottom's rim (outer size
        inner_size + 2 thickness)."""
        s, t, h = self.inner_size, self.thickness, self.wall_height
        outer = s + 2.0 * t
        parts = [(f"{self.name}_bottom", (outer, outer, t), (0.0, 0.0, -0.5 * t))]
        off = 0.5 * (s + t)
        parts += [(f"{self.name}_wall_xp", (t, outer, h), (off, 0.0, 0.5 * h)),
                  (f"{self.name}_wall_xn", (t, outer, h), (-off, 0.0, 0.5 * h)),
                  (f"{self.name}_wall_yp", (s, t, h), (0.0, off, 0.5 * h)),
                  (f"{self.name}_wall_yn", (s, t, h), (0.0, -off, 0.5 * h))]
        return parts
