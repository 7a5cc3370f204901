"""Energy bookkeeping of 1-DoF dribbling, eqs. (46)-(49) of Haddadin et al. (T-RO 2018)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from systems.dribbling.ball1d import BallParams


def energy_terms(ball: BallParams, t: ArrayLike, z_ball: ArrayLike, zdot_ball: ArrayLike, z_hand: ArrayLike,
                 zdot_hand: ArrayLike) -> dict[str, np.ndarray]:
    """Energy bookkeeping (46)-(49) along sampled trajectories.

    E_B = m g z_B + m zdot_B^2 / 2 (47); E_S = K_H d^2 / 2 with the compression
    d = max(0, z_B + r_B - z) (48); P_S = -K_H d zdot (49), the power the robot puts into the
    spring anchor; W_S = int P_S dt (trapezoidal), so that (46) reads
    E_B + E_S - E_0 = W_S (up to quadrature error). Returns a dict of arrays.
    """
    t = np.asarray(t, float)
    zb = np.asarray(z_ball, float)
    vb = np.asarray(zdot_ball, float)
    zh = np.asarray(z_hand, float)
    vh = np.asarray(zdot_hand, float)
    d = np.maximum(0.0, zb + ball.r_B - zh)
    E_B = ball.m_B * ball.g * zb + 0.5 * ball.m_B * vb * vb
    E_S = 0.5 * ball.K_H * d * d
    P_S = -ball.K_H * d * vh
    W_S = np.concatenate([[0.0], np.cumsum(0.5 * (P_S[1:] + P_S[:-1]) * np.diff(t))])
    F = ball.K_H * d
    return dict(E_B=E_B, E_S=E_S, W_S=W_S, P_S=P_S, F=F, E_total=E_B + E_S)
