"""Free flight in 3-D and the vector layouts the 3-D catching loop passes between its systems.

The 3-D analogue of the plane-of-flight parameterisation of Schill and Buss (T-RO 2018),
eqs. (9)-(10): with gravity known and no drag, the ball's state x = (p, v) (world frame, z up)
obeys the linear flow

    p(t) = p_ref + v_ref (t - t_ref) + g (t - t_ref)^2 / 2,   v(t) = v_ref + g (t - t_ref),

i.e. x(t) = Phi(t - t_ref) x_ref + c(t - t_ref) with Phi = [[I, dt I], [0, I]] and
c = (g dt^2 / 2, g dt). A covariance P of x_ref maps to Phi P Phi^T (gravity is exact).

Port layouts (one place for every producer and consumer):

* a stereo **measurement** (``systems.catching.stereo``): ``[t_capture, p (3), P_p (9, row-major),
  valid]``, ``MEASUREMENT3D_SIZE`` = 14;
* a flight **estimate** (``systems.catching.estimator3d``): ``[t_ref, x_ref (6), P_x (36,
  row-major), valid]``, ``ESTIMATE3D_SIZE`` = 44.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: Gravity [m/s^2] in the world frame (z up), the value of the 2-D route's ``BallisticPath.g``.
GRAVITY = np.array([0.0, 0.0, -9.81])

#: Size of the stereo ``measurement`` vector ``[t_capture, p (3), P_p (9), valid]``.
MEASUREMENT3D_SIZE = 14
#: Size of the flight ``estimate`` vector ``[t_ref, x_ref (6), P_x (36), valid]``.
ESTIMATE3D_SIZE = 44


class Measurement3D(NamedTuple):
    """A triangulated ball position: capture time [s], position [m] (world), its 3 x 3 covariance
    [m^2] and whether the image pair gave a detection."""

    t_capture: float
    position: NDArray[np.float64]
    covariance: NDArray[np.float64]
    valid: bool


class Estimate3D(NamedTuple):
    """A flight estimate: the state x_ref = (p, v) [m, m/s] at time t_ref [s], its 6 x 6
    covariance and whether it may be used."""

    t_ref: float
    x_ref: NDArray[np.float64]
    covariance: NDArray[np.float64]
    valid: bool


def transition(dt: float) -> NDArray[np.float64]:
    """Phi(dt), the 6 x 6 state transition of free flight over ``dt`` seconds."""
    phi = np.eye(6)
    phi[0:3, 3:6] = dt * np.eye(3)
    return phi


def flight_state(x_ref: ArrayLike, t_ref: float, t: ArrayLike, g: ArrayLike = GRAVITY) -> NDArray[np.float64]:
    """The state (p, v) at time(s) ``t`` of a ball in free flight that had state ``x_ref`` at
    ``t_ref``: shape (6,) for a scalar ``t``, (N, 6) for N times."""
    x = np.asarray(x_ref, float).reshape(6)
    ga = np.asarray(g, float).reshape(3)
    tt = np.asarray(t, float)
    dt = (tt - t_ref)[..., None]
    p = x[:3] + x[3:] * dt + 0.5 * ga * dt ** 2
    v = x[3:] + ga * dt
    out: NDArray[np.float64] = np.concatenate([p, v], axis=-1)
    return out


def propagate_covariance(covariance: ArrayLike, dt: float) -> NDArray[np.float64]:
    """Phi(dt) P Phi(dt)^T: the covariance of the state ``dt`` seconds later (gravity exact)."""
    phi = transition(dt)
    P = np.asarray(covariance, float).reshape(6, 6)
    out: NDArray[np.float64] = phi @ P @ phi.T
    return out


def pack_measurement(t_capture: float, position: ArrayLike, covariance: ArrayLike, valid: bool) -> NDArray[np.float64]:
    """The ``measurement`` vector of ``MEASUREMENT3D_SIZE`` entries."""
    return np.concatenate([[t_capture], np.asarray(position, float).reshape(3),
                           np.asarray(covariance, float).reshape(9), [1.0 if valid else 0.0]])


def unpack_measurement(vector: ArrayLike) -> Measurement3D:
    """Inverse of ``pack_measurement``; ``ValueError`` for a vector of the wrong size."""
    v = np.asarray(vector, float).reshape(-1)
    if v.size != MEASUREMENT3D_SIZE:
        raise ValueError(f"measurement vector has {v.size} entries; expected {MEASUREMENT3D_SIZE}")
    return Measurement3D(float(v[0]), v[1:4].copy(), v[4:13].reshape(3, 3).copy(), bool(v[13] > 0.5))


def pack_estimate(t_ref: float, x_ref: ArrayLike, covariance: ArrayLike, valid: bool) -> NDArray[np.float64]:
    """The ``estimate`` vector of ``ESTIMATE3D_SIZE`` entries."""
    return np.concatenate([[t_ref], np.asarray(x_ref, float).reshape(6),
                           np.asarray(covariance, float).reshape(36), [1.0 if valid else 0.0]])


def unpack_estimate(vector: ArrayLike) -> Estimate3D:
    """Inverse of ``pack_estimate``; ``ValueError`` for a vector of the wrong size."""
    v = np.asarray(vector, float).reshape(-1)
    if v.size != ESTIMATE3D_SIZE:
        raise ValueError(f"estimate vector has {v.size} entries; expected {ESTIMATE3D_SIZE}")
    return Estimate3D(float(v[0]), v[1:7].copy(), v[7:43].reshape(6, 6).copy(), bool(v[43] > 0.5))
