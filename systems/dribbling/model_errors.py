"""Model errors of a dribbling loop: the simulated plant differs from the model that the
observer (64)-(65) and the controllers (84)-(88) of Haddadin et al. (T-RO 2018) are built on.

``ModelErrors`` holds the relative errors of the true ball's mass, of the hand's stiffness (the
finger stiffness (15)-(17), or the 1-DoF hand spring K_H of (1)) and of the motors' torque
limits; the loops keep their nominal parameters for the observer, the gains and the plan and
give the perturbed ones to the plant alone. The floor restitution has its own argument
(``ball_cor_error``: ``systems.dribbling.contact.floor_with_cor_error`` for the 6-DoF ball,
``ball1d_with_cor_error`` for the 1-DoF one) and the push too (``ball_push``).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from systems.common.validation import check_fields, require_range
from systems.dribbling.ball1d import BallParams
from systems.dribbling.ball6d import Ball6DParams
from systems.dribbling.contact import FingerParams
from systems.elastic.arm import ArmParams


@dataclass(frozen=True)
class ModelErrors:
    """Relative errors of the simulated plant against the model (module docstring).

    Attributes:
        ball_mass: true ball mass / nominal - 1 [1], in (-0.9, 1] (+0.1: 10 % heavier).
        finger_stiffness: true hand stiffness / nominal - 1 [1], in (-0.9, 1]: the finger's Young's
            modulus E (the stiffness (17) is linear in E) or the 1-DoF hand spring K_H.
        torque_limit: true motor torque limits / nominal - 1 [1], in (-1, 1] (-0.2: 20 % less).
    """

    ball_mass: float = 0.0
    finger_stiffness: float = 0.0
    torque_limit: float = 0.0

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("ModelErrors.ball_mass", self.ball_mass, -0.9, 1.0, lo_open=True)
        require_range("ModelErrors.finger_stiffness", self.finger_stiffness, -0.9, 1.0, lo_open=True)
        require_range("ModelErrors.torque_limit", self.torque_limit, -1.0, 1.0, lo_open=True)

    @property
    def is_null(self) -> bool:
        return self.ball_mass == 0.0 and self.finger_stiffness == 0.0 and self.torque_limit == 0.0

    def ball6d(self, ball: Ball6DParams) -> Ball6DParams:
        """The true 6-DoF ball (mass changed; inertia_factor kept, so I_B scales with it)."""
        return ball.with_(m_B=ball.m_B * (1.0 + self.ball_mass))

    def ball1d(self, ball: BallParams) -> BallParams:
        """The true 1-DoF ball and hand spring (m_B and K_H changed)."""
        return dataclasses.replace(ball, m_B=ball.m_B * (1.0 + self.ball_mass),
                                   K_H=ball.K_H * (1.0 + self.finger_stiffness))

    def finger(self, finger: FingerParams) -> FingerParams:
        """The true finger (Young's modulus changed, geometry kept)."""
        return finger.with_(E=finger.E * (1.0 + self.finger_stiffness))

    def arm(self, arm: ArmParams) -> ArmParams:
        """The true arm (torque limits scaled)."""
        if self.torque_limit == 0.0:
            return arm
        return dataclasses.replace(arm, torque_limits=tuple(float(x) for x in
                                                            arm.vector("torque_limits") * (1.0 + self.torque_limit)))


def same_geometry(a: FingerParams, b: FingerParams) -> bool:
    """The fingers ``a`` and ``b`` differ at most in their stiffness (Young's modulus E): one hand,
    possibly with a stiffness error."""
    return dataclasses.replace(a, E=b.E) == b


def ball1d_with_cor_error(ball: BallParams, error: float) -> BallParams:
    """The 1-DoF ball whose COR (3) is (1 + error) times that of ``ball``."""
    cor = ball.COR * (1.0 + error)
    if not 0.0 < cor < 1.0:
        raise ValueError(f"ball_cor_error = {error!r} gives a COR {cor:.3f} outside (0, 1)")
    return dataclasses.replace(ball, COR=float(np.float64(cor)))
