"""Two-point Hermite polynomials of any order: the stop of a moving reference to rest.

``stop_polynomial(d0, x1, T)`` is the polynomial x(s), s in [0, T], of degree 2m - 1 that starts
with the m derivatives ``d0`` = [x, x', ..., x^(m-1)](0) of a moving reference and ends at rest
at ``x1`` (x(T) = x1, all m - 1 derivatives zero), so a reference switched to it at s = 0 stays
C^(m-1) (m = 3: the quintic of a position/velocity/acceleration reference; m = 5: the C^4 link
trajectory ESP needs, Assumption 3 of Keppler et al., T-RO 2018). The coefficients solve the
2m x 2m confluent Vandermonde system (one small solve per stop, done when the stop begins).
``polynomial_derivatives`` evaluates x and its derivatives. (``systems.catching.joint_path.
quintic_coefficients`` is the closed form of the m = 3 case with a moving end.)
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from systems.common.validation import require_positive


def stop_polynomial(d0: ArrayLike, x1: ArrayLike, T: float) -> np.ndarray:
    """Coefficients c (2m x n) of x(s) = sum_k c_k s^k with x^(j)(0) = d0[j] (j < m; ``d0`` of
    shape (m, n)), x(T) = x1 and x^(j)(T) = 0 for 1 <= j < m."""
    T = require_positive("T", T)
    d0 = np.atleast_2d(np.asarray(d0, float))
    m, n = d0.shape
    x1 = np.broadcast_to(np.asarray(x1, float), (n,))
    N = 2 * m
    M = np.zeros((N, N))
    rhs = np.zeros((N, n))
    for j in range(m):
        M[j, j] = math.factorial(j)            # x^(j)(0) = j! c_j
        rhs[j] = d0[j]
        for k in range(j, N):                  # x^(j)(T) = sum_k k!/(k-j)! c_k T^(k-j)
            M[m + j, k] = math.factorial(k) / math.factorial(k - j) * T ** (k - j)
    rhs[m] = x1
    return np.linalg.solve(M, rhs)


def polynomial_derivatives(c: np.ndarray, s: float, order: int) -> np.ndarray:
    """[x, x', ..., x^(order)](s) of the polynomial with coefficients ``c`` (N x n): (order + 1, n)."""
    N = c.shape[0]
    out = np.zeros((order + 1, c.shape[1]))
    for j in range(order + 1):
        for k in range(j, N):
            out[j] += math.factorial(k) / math.factorial(k - j) * s ** (k - j) * c[k]
    return out


def bounded_stop(d0: ArrayLike, x1: ArrayLike, T: float, max_speed: ArrayLike, *, euclidean: bool = False,
                 growth: float = 1.25, steps: tuple[int, int] = (-6, 10), samples: int = 64) -> tuple[np.ndarray, float]:
    """``stop_polynomial`` over the duration T' = T growth^k (k in ``range(*steps)``, tried in the
    order 0, 1, -1, 2, -2, ...: the nearest to T, the longer first) whose speed stays within ``max_speed`` (per component, or of the Euclidean norm with
    ``euclidean``; a bound the start speed exceeds is raised to it) on ``samples`` points of
    [0, T']; when none does, the T' of the least peak speed (the caller reports the measured
    speeds). A longer stop lowers the speed the velocity and the distance ask for, a shorter one
    the speed the start acceleration builds up, hence the search both ways. Returns
    (coefficients, T')."""
    d0 = np.atleast_2d(np.asarray(d0, float))
    v0 = np.linalg.norm(d0[1]) if euclidean else np.abs(d0[1])
    bound = np.maximum(np.asarray(max_speed, float), v0) * (1.0 + 1e-9)
    T = require_positive("T", T)
    best = None
    for k in sorted(range(*steps), key=lambda k: (abs(k), -k)):
        Tk = T * growth ** k
        c = stop_polynomial(d0, x1, Tk)
        v = np.array([polynomial_derivatives(c, si, 1)[1] for si in np.linspace(0.0, Tk, samples)])
        speed = np.linalg.norm(v, axis=1) if euclidean else np.abs(v)
        if np.all(speed <= bound):
            return c, Tk
        excess = float(np.max(speed / bound))
        if best is None or excess < best[0]:
            best = (excess, c, Tk)
    assert best is not None
    return best[1], best[2]
