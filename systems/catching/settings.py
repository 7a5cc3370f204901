"""The typed settings of catch planning: Table I of Schill and Buss (T-RO 2018) (robot, release,
ball and limits) plus the bounds of Table II and the solver limits of problem (42).

``CatchSettings`` is what the P3 planner (``systems.catching.planner``) and the phase programs
(``systems.catching.phases``) read; ``TABLE_I`` (``systems.catching.robot``) stays the paper's
table, the source of the defaults.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from systems.catching.robot import TABLE_I
from systems.common.validation import check_fields, require_int, require_positive, require_range

#: Table II: bounds on the optimisation variables [p1, p2, p3, p4, t_f, gamma].
TABLE_II_LOWER = (0.0, 0.0, -2.0, -2.0, 0.05, 15.0)
TABLE_II_UPPER = (0.015, 0.015, 2.0, 2.0, 0.25, 45.0)
#: Iteration limit of each solver in (42) (SNOPT major iterations or IPOPT iterations).
MAX_ITERATIONS = 200
SOLVERS = ("snopt", "ipopt")


@dataclass(frozen=True)
class CatchSettings:
    """Table I and the planner's settings (all SI: m, s, rad, N m, W).

    Attributes:
        l1: length of the robot's first link [m] (Table I: 0.315).
        l2: length of the robot's second link [m] (Table I: 0.32).
        rho: restitution of the ball on the box [1], in (0, 1) (Table I: 0.35).
        r: radius of the ball [m] (Table I: 0.015).
        g: gravity [m/s^2].
        delta_gamma: half-width of the band of the relative acceleration in P3 [m/s^2]: gamma +- delta_gamma.
        alpha_r: angle of the ballistic path at release [rad] (Table I: 37 deg).
        t_r: time of the release [s] (before the start of P3 at t = 0; Table I: -0.534).
        u_r: horizontal release position [m] (Table I: -1.77).
        w_r: vertical release position [m] (Table I: 0.525).
        nu_r: release speed [m/s] (Table I: 4.5).
        x1_0: relative distance h of ball and box at the start of P3 [m].
        x2_0: relative velocity of ball and box at the start of P3 [m/s].
        tau_max: torque limit of each joint [N m].
        qdot_min: transition joint speed at the end of P3 [rad/s].
        qdot_max: joint speed limit [rad/s].
        P_max: power limit of each joint [W].
        q_min: lower limit of the box orientation q1 + q2 [rad].
        q_max: upper limit of the box orientation q1 + q2 [rad].
        q3_max: upper limit of the virtual joint q3 (the ball's position in the box) [m].
        h_max: height of the box [m].
        N: constraint samples of the program (42), integer.
        lower: Table II lower bounds of z = [p1, p2, p3, p4, t_f [s], gamma [m/s^2]].
        upper: Table II upper bounds of z = [p1, p2, p3, p4, t_f [s], gamma [m/s^2]].
        initial_guess: the solver's initial z = [p1, p2, p3, p4, t_f [s], gamma [m/s^2]].
        solver: the solver tried first, snopt or ipopt (the other is the fallback).
        tolerance: feasibility tolerance [1], relative to each constraint row's scale, > 0.
        max_iterations: iteration limit of each solver, integer >= 1.
    """

    l1: float = TABLE_I["l1"]
    l2: float = TABLE_I["l2"]
    rho: float = TABLE_I["rho"]
    r: float = TABLE_I["r"]
    g: float = TABLE_I["g"]
    delta_gamma: float = TABLE_I["delta_gamma"]
    alpha_r: float = float(TABLE_I["alpha_r"])
    t_r: float = TABLE_I["t_r"]
    u_r: float = TABLE_I["u_r"]
    w_r: float = TABLE_I["w_r"]
    nu_r: float = TABLE_I["nu_r"]
    x1_0: float = TABLE_I["x1_0"]
    x2_0: float = TABLE_I["x2_0"]
    tau_max: tuple[float, ...] = TABLE_I["tau_max"]
    qdot_min: float = TABLE_I["qdot_min"]
    qdot_max: float = TABLE_I["qdot_max"]
    P_max: float = TABLE_I["P_max"]
    q_min: float = TABLE_I["q_min"]
    q_max: float = float(TABLE_I["q_max"])
    q3_max: float = TABLE_I["q3_max"]
    h_max: float = TABLE_I["h_max"]
    N: int = TABLE_I["N"]
    lower: tuple[float, ...] = TABLE_II_LOWER
    upper: tuple[float, ...] = TABLE_II_UPPER
    initial_guess: tuple[float, ...] = (0.0075, 0.0075, 0.0, 0.0, 0.1, 30.0)
    solver: str = "snopt"
    tolerance: float = 1e-6
    max_iterations: int = MAX_ITERATIONS

    def __post_init__(self):
        check_fields(self)   # the tuples are tuples of floats from here on
        for name in ("l1", "l2", "r", "g", "nu_r", "qdot_max", "P_max", "q3_max"):
            require_positive(f"CatchSettings.{name}", getattr(self, name))
        for name in ("u_r", "w_r", "alpha_r", "t_r", "x1_0", "x2_0", "q_min", "q_max"):
            require_range(f"CatchSettings.{name}", getattr(self, name))
        require_range("CatchSettings.rho", self.rho, 0.0, 1.0, lo_open=True, hi_open=True)
        require_range("CatchSettings.qdot_min", self.qdot_min, 0.0, None)
        require_range("CatchSettings.h_max", self.h_max, 0.0, None)
        if len(self.tau_max) != 2 or min(self.tau_max) <= 0:
            raise ValueError(f"CatchSettings.tau_max = {list(self.tau_max)!r} must be two positive torques [N m]")
        for name in ("lower", "upper", "initial_guess"):
            v = getattr(self, name)
            if len(v) != 6 or not all(math.isfinite(x) for x in v):
                raise ValueError(f"CatchSettings.{name} = {list(v)!r} must be 6 finite values [p1..p4, t_f, gamma]")
        if np.any(np.asarray(self.lower) > np.asarray(self.upper)):
            raise ValueError(f"CatchSettings.lower = {list(self.lower)!r} must be <= upper = {list(self.upper)!r}")
        if not (self.delta_gamma >= 0 and self.lower[5] - self.delta_gamma > 0):
            raise ValueError(f"CatchSettings.delta_gamma = {self.delta_gamma!r} must be >= 0 and below the lower "
                             f"gamma bound {self.lower[5]!r}")
        require_int("CatchSettings.N", self.N, 3)
        require_int("CatchSettings.max_iterations", self.max_iterations, 1)
        require_range("CatchSettings.tolerance", self.tolerance, 0.0, 1.0, lo_open=True, hi_open=True)
        if self.solver not in SOLVERS:
            raise ValueError(f"CatchSettings.solver = {self.solver!r} is not one of {SOLVERS}")

    def with_(self, **changes: Any) -> CatchSettings:
        """A copy with some settings replaced (validated); ``ValueError`` for unknown names."""
        valid = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise ValueError(f"unknown setting(s) {unknown}; valid: {sorted(valid)}")
        return replace(self, **changes)

    def release(self) -> tuple:
        """(u_r, w_r, nu_r, alpha_r, t_r): the release in ``CatchPlanner``'s input layout."""
        return (self.u_r, self.w_r, self.nu_r, self.alpha_r, self.t_r)
