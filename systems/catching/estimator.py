"""In-flight estimate of the ballistic flight from camera measurements.

Model (gravity g known, no drag, as the flight model (9)-(10) of Schill and Buss, T-RO 2018):

    u(t) = u0 + v_u (t - t_ref),   w(t) = w0 + v_w (t - t_ref) - g/2 (t - t_ref)^2,

linear in theta = [u0, v_u, w0, v_w], the state of the ball at the reference time t_ref. Each
valid measurement (t_k, u_k, w_k) adds a row [1, tau_k] (tau_k = t_k - t_ref) to both axes'
regressions (w_k + g/2 tau_k^2 is the w-axis observation), so the least-squares estimate is
recursive: the estimator accumulates S = sum [1, tau; tau, tau^2] and the two right-hand sides and
solves the 2 x 2 normal equations of each axis. With independent measurement noise of standard
deviation ``sigma`` per axis the estimate's covariance is sigma^2 S^-1 per axis (the closed form
of linear least squares), which the tests check by Monte Carlo. Latency is harmless (the
measurement carries its capture time); dropped images (valid = 0) are skipped; each image is
used once.

The output ``release_estimate`` is in ``CatchPlanner``'s convention [u_r, w_r, nu_r, alpha_r,
t_r] with t_r = t_ref: (u_r, w_r) = (u0, w0), nu_r = |(v_u, v_w)|, alpha_r = atan2(v_w, v_u).
Its covariance (5 x 5) is J diag(sigma^2 S^-1, sigma^2 S^-1) J^T with J the Jacobian of that map
(the t_r row is zero: t_ref is chosen, not estimated). Until ``min_measurements`` valid images
have arrived the outputs hold the ``prior`` release and ``valid`` is 0, so no NaN reaches a planner.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from systems.catching.camera import MEASUREMENT_SIZE
from systems.catching.settings import CatchSettings
from systems.common.validation import require_finite, require_int, require_positive, require_range

RELEASE_SIZE = 5  # [u_r, w_r, nu_r, alpha_r, t_r]
_SUMS = 7  # S00, S01, S11, b_u0, b_u1, b_w0, b_w1


def release_from_theta(theta: np.ndarray, t_ref: float) -> np.ndarray:
    """[u_r, w_r, nu_r, alpha_r, t_r] from theta = [u0, v_u, w0, v_w] at t_ref."""
    u0, vu, w0, vw = (float(x) for x in theta)
    return np.array([u0, w0, math.hypot(vu, vw), math.atan2(vw, vu), float(t_ref)])


def release_jacobian(theta: np.ndarray) -> np.ndarray:
    """d[u_r, w_r, nu_r, alpha_r, t_r] / d[u0, v_u, w0, v_w] (5 x 4)."""
    _, vu, _, vw = (float(x) for x in theta)
    nu2 = vu * vu + vw * vw
    nu = math.sqrt(nu2)
    return np.array([[1.0, 0.0, 0.0, 0.0],
                     [0.0, 0.0, 1.0, 0.0],
                     [0.0, vu / nu, 0.0, vw / nu],
                     [0.0, -vw / nu2, 0.0, vu / nu2],
                     [0.0, 0.0, 0.0, 0.0]])


def least_squares_theta(sums: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """theta = [u0, v_u, w0, v_w] and S^-1 from the accumulated sums (see the module docstring)."""
    S00, S01, S11, bu0, bu1, bw0, bw1 = sums
    S = np.array([[S00, S01], [S01, S11]])
    Sinv = np.linalg.inv(S)
    tu = Sinv @ np.array([bu0, bu1])
    tw = Sinv @ np.array([bw0, bw1])
    return np.array([tu[0], tu[1], tw[0], tw[1]]), Sinv


def update_offset(camera_period: float, latency: float) -> float:
    """The offset [s] of an estimator updating every ``camera_period`` half a period after each
    delivery of a camera with that period and ``latency`` (``BallisticEstimator``)."""
    return float((latency % camera_period + 0.5 * camera_period) % camera_period)


class BallisticEstimator(LeafSystem):
    """Recursive least-squares fit of the ballistic flight to camera measurements (module docstring).

    .. pydrake_system::

        name: BallisticEstimator
        input_ports:
        - measurement
        output_ports:
        - release_estimate
        - release_covariance
        - valid

    Input ``measurement`` (4): [t_capture, u, w, valid] (``BallCamera``'s output). Outputs
    ``release_estimate`` (5) [u_r, w_r, nu_r, alpha_r, t_r]; ``release_covariance`` (25): its
    5 x 5 covariance, row-major; ``valid`` (1): 1 once ``min_measurements`` valid images are in.
    All three are functions of the discrete state, updated every ``period`` from ``offset``
    (default 1 ms from 0: a camera faster than 1 kHz needs a shorter period). The input holds
    only the latest image, so an estimator running at the camera's rate must update between the
    deliveries, never at the same instants: at equal times the order of the two events follows
    the floating-point rounding of their times, and an image the camera replaced before the
    estimator read it is lost (``update_offset`` gives the offset half a period after each
    delivery).

    Args:
        prior: release [u_r, w_r, nu_r, alpha_r, t_r] output while not valid; its t_r is t_ref
            (default: the Table I release, ``CatchSettings().release()``).
        sigma: measurement noise standard deviation per axis [m] the covariance assumes (>= 0).
        g: gravity [m/s^2]; min_measurements: valid images needed (>= 2); period [s]; offset:
            of the periodic update, in [0, period) [s].
        t_min, t_max: only images taken in [t_min, t_max] are used [s] (the flight starts at the
            release, before it the ball moves with the thrower; it ends at the catch).
    """

    def __init__(self, prior: ArrayLike | None = None, *, sigma: float = 0.002, g: float = 9.81, min_measurements: int = 3,
                 period: float = 1e-3, offset: float = 0.0, t_min: float = -np.inf, t_max: float = np.inf):
        super().__init__()
        prior = np.asarray(CatchSettings().release() if prior is None else prior, float).ravel()
        if prior.size != RELEASE_SIZE or not np.all(np.isfinite(prior)):
            raise ValueError(f"prior = {prior.tolist()!r} must be 5 finite values [u_r, w_r, nu_r, alpha_r, t_r]")
        self.prior = prior
        self.t_ref = require_finite("prior t_r", prior[4])
        self.sigma = require_range("sigma", sigma, 0.0, None)
        self.g = require_positive("g", g)
        self.min_measurements = require_int("min_measurements", min_measurements, 2)
        self.period = require_positive("period", period)
        self.offset = require_range("offset", offset, 0.0, self.period, hi_open=True)
        self.t_min, self.t_max = float(t_min), float(t_max)
        if not self.t_min < self.t_max:
            raise ValueError(f"t_min = {t_min!r} and t_max = {t_max!r} must satisfy t_min < t_max [s]")
        self._m = self.DeclareVectorInputPort("measurement", MEASUREMENT_SIZE)
        # [sums (7), n, t_last]
        self._xd = self.DeclareDiscreteState(np.concatenate([np.zeros(_SUMS), [0.0, -np.inf]]))
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, self.offset, self._update)
        # one solve per state change, shared by the three outputs
        self._cache = self.DeclareCacheEntry(
            "estimate", ValueProducer(allocate=AbstractValue.Make(()).Clone, calc=self._calc_estimate),
            {self.xd_ticket()})
        deps = {self._cache.ticket()}
        self.DeclareVectorOutputPort("release_estimate", RELEASE_SIZE,
                                     lambda c, o: o.SetFromVector(self._cache.Eval(c)[0]), prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("release_covariance", RELEASE_SIZE ** 2,
                                     lambda c, o: o.SetFromVector(self._cache.Eval(c)[1].ravel()),
                                     prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("valid", 1, lambda c, o: o.SetAtIndex(0, float(self._cache.Eval(c)[2])),
                                     prerequisites_of_calc=deps)

    # ---- the recursion ------------------------------------------------------------------------
    def add_measurement(self, x: np.ndarray, t: float, u: float, w: float) -> np.ndarray:
        """The state ``x`` (9) after adding the measurement (t, u, w)."""
        x = np.array(x, float)
        tau = t - self.t_ref
        y_w = w + 0.5 * self.g * tau * tau
        x[:_SUMS] += [1.0, tau, tau * tau, u, tau * u, y_w, tau * y_w]
        x[_SUMS] += 1.0
        x[_SUMS + 1] = t
        return x

    def _update(self, context, discrete_state):
        m = self._m.Eval(context)
        x = context.get_discrete_state_vector().CopyToVector()
        if not (m[3] > 0.5 and np.all(np.isfinite(m[:3])) and m[0] > x[_SUMS + 1]
                and self.t_min <= m[0] <= self.t_max):
            return
        discrete_state.get_mutable_vector().SetFromVector(self.add_measurement(x, m[0], m[1], m[2]))

    # ---- estimates from the state --------------------------------------------------------------
    def estimate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """(release (5), covariance (5 x 5), valid) for the state ``x``."""
        x = np.asarray(x, float)
        if x[_SUMS] < self.min_measurements:
            return self.prior.copy(), np.zeros((RELEASE_SIZE, RELEASE_SIZE)), False
        theta, Sinv = least_squares_theta(x[:_SUMS])
        cov_theta = np.zeros((4, 4))
        cov_theta[np.ix_([0, 1], [0, 1])] = self.sigma ** 2 * Sinv
        cov_theta[np.ix_([2, 3], [2, 3])] = self.sigma ** 2 * Sinv
        J = release_jacobian(theta)
        return release_from_theta(theta, self.t_ref), J @ cov_theta @ J.T, True

    def _calc_estimate(self, context, value):
        value.set_value(self.estimate(context.get_discrete_state_vector().CopyToVector()))

    def measurement_count(self, context: Context) -> int:
        """Valid measurements used so far."""
        return int(context.get_discrete_state_vector().GetAtIndex(_SUMS))
