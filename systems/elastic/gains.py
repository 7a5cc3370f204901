"""Gain analysis of Sec. III-B (eqs. 18-28, Figs. 5-6) of Keppler et al. (T-RO 2018): ESP
control in full-state-feedback form versus feedback-linearisation FSF control for one elastic
joint M qddot = K (theta - q), B thetaddot + K (theta - q) = u (6)-(7), regulation to 0.

State x = [q, qdot, qddot, q^(3)]; both controllers are u = -k x.

ESP (11)-(15) with (18): u = -K_D etadot - K_P eta - B K^-1 D q^(3) - D qdot with
eta = K^-1 M qddot + K^-1 D qdot + q, D = 2 xi_1 sqrt(M K), K_D = 2 xi_2 sqrt(B K):

    k1 = K_P                                   (20)
    k2 = D (1 + K_P/K) + K_D                   (21)
    k3 = (D K_D + K_P M) / K                   (22)*
    k4 = (K_D M + B D) / K                     (23)

(*) The printed (22) reads 2 (D/K) xi_1 sqrt(MK) + (K_P/K) M, i.e. D^2/K in place of
D K_D / K; substituting (18) into (15) and (12) gives the form above (the tests compare with
that substitution).

Feedback linearisation (24)-(28): qddddot = K/(BM) u - K (1/B + 1/M) qddot; with
u = BM/K v + (B + M) qddot and v = -k x the closed loop is qddddot = -k x for every (M, K);
k^f = BM/K [k1, k2, k3 - K (B + M)/(BM), k4]. The FL gains k are chosen so that k^f = k^d at
(M_ref, K_ref) = (0.1 kg m^2, 200 Nm/rad).

The paper does not state B for joint 1 of the DLR Hand Arm System; ``B_DEFAULT`` = 0.3 kg m^2
(a rotor of about 3e-5 kg m^2 behind a 1:100 gear, Harmonic-Drive class) is used.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from systems.common.validation import require_positive, require_range

M_REF = 0.1
K_REF = 200.0
B_DEFAULT = 0.3
K_P_DEFAULT = 1000.0  # joint 1 in Sec. VII-B
XI = 0.7


def esp_gains(M: ArrayLike, K: ArrayLike, B: float = B_DEFAULT, K_P: float = K_P_DEFAULT, xi_1: float = XI,
              xi_2: float = XI) -> np.ndarray:
    """ESP full-state-feedback gains k^d (20)-(23) (vectorised over M and K); shape (..., 4)."""
    require_positive("B", B)
    require_positive("K_P", K_P)
    require_range("xi_1", xi_1, 0.0, 1.0)
    require_range("xi_2", xi_2, 0.0, 1.0)
    M = np.asarray(M, float)
    K = np.asarray(K, float)
    if np.any(M <= 0) or np.any(K <= 0):
        raise ValueError("M and K must be > 0")
    D = 2 * xi_1 * np.sqrt(M * K)
    KD = 2 * xi_2 * np.sqrt(B * K)
    return np.stack(np.broadcast_arrays(K_P + 0 * M * K, D * (1 + K_P / K) + KD, (D * KD + K_P * M) / K,
                                        (KD * M + B * D) / K), axis=-1)


def fl_reference_gains(B: float = B_DEFAULT, K_P: float = K_P_DEFAULT, M_ref: float = M_REF,
                       K_ref: float = K_REF, xi_1: float = XI, xi_2: float = XI) -> np.ndarray:
    """The FL gains k of (27) chosen so that k^f = k^d at (M_ref, K_ref)."""
    kd = esp_gains(M_ref, K_ref, B, K_P, xi_1, xi_2)
    return K_ref / (B * M_ref) * (kd + np.array([0.0, 0.0, B + M_ref, 0.0]))


def fl_gains(M: ArrayLike, K: ArrayLike, k: ArrayLike, B: float = B_DEFAULT) -> np.ndarray:
    """Feedback-linearisation FSF gains k^f of (28) for inertia M and stiffness K; shape (..., 4)."""
    require_positive("B", B)
    M = np.asarray(M, float)
    K = np.asarray(K, float)
    k = np.asarray(k, float)
    s = B * M / K
    return np.stack(np.broadcast_arrays(s * k[0], s * k[1], s * k[2] - (B + M), s * k[3]), axis=-1)


def joint_closed_loop_matrix(M: float, K: float, B: float, gains: Sequence[float] | np.ndarray) -> np.ndarray:
    """State matrix of (6)-(7) with u = -gains . [q, qdot, qddot, q^(3)] in plant coordinates
    [q, qdot, theta, thetadot] (qddot = K (theta - q)/M, q^(3) = K (thetadot - qdot)/M)."""
    k1, k2, k3, k4 = gains
    # x_fsf = T z with z = [q, qdot, theta, thetadot]
    T = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [-K / M, 0, K / M, 0], [0, -K / M, 0, K / M]], float)
    k_z = np.array([k1, k2, k3, k4]) @ T
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 0], A[1, 2] = -K / M, K / M
    A[2, 3] = 1.0
    A[3, 0], A[3, 2] = K / B, -K / B
    A[3] -= k_z / B
    return A
