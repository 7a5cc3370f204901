"""In-flight estimate of the 3-D ballistic flight from stereo measurements, robust to outliers.

Model (gravity g known, no drag: the 3-D form of the flight model (9)-(10) of Schill and Buss,
T-RO 2018, ``systems.catching.ballistic3d``): the state x = (p, v) at an anchor time t0 maps to
the position at t_k by

    p(t_k) = A_k x + g tau_k^2 / 2,   A_k = [I, tau_k I],   tau_k = t_k - t0,

linear in x. A measurement y_k (triangulated position) with covariance R_k (the camera's
first-order triangulation covariance plus ``position_floor`` squared times I, the unmodelled
error such as calibration: it also keeps R_k invertible for a noise-free camera) enters the
weighted least squares through its information,

    Lambda = sum A_k^T R_k^-1 A_k,   eta = sum A_k^T R_k^-1 (y_k - g tau_k^2 / 2),

so the estimate is recursive and exact: x0_hat = Lambda^-1 eta with covariance Lambda^-1 (the
Kalman filter of this model without process noise and without prior, in information form; the
closed form of weighted linear least squares, which the tests check by Monte Carlo). The output
is the state at the newest accepted measurement time t_ref: x_ref = Phi(t_ref - t0) x0_hat + c,
P_ref = Phi Lambda^-1 Phi^T (``flight_state``, ``propagate_covariance``).

**Outliers: the innovation gate.** Once the estimate is determined, a new measurement is used
only if its normalised innovation squared d^2 = nu^T S^-1 nu (nu = y_k - predicted position,
S = A_k Lambda^-1 A_k^T + R_k) is at most the chi-square quantile of 3 degrees of freedom at
``gate_probability`` (0.999 by default: threshold 16.27, one good measurement in a thousand is
refused); others are counted as rejected and dropped.

**Robust start.** Before the first fix no gate exists, and one outlier among the first few
measurements would set a wrong track that the gate then defends. So the first valid
measurements are buffered (the latest ``init_window``, default 8) and, from ``min_measurements``
(default 3) on, tried by a RANSAC-like consensus on every pair: the two measurements of a pair
determine the flight exactly (6 equations, 6 unknowns); each measurement of the buffer is gated
(the same chi-square threshold) against the fit of the current set without it (leave-one-out),
the set is refitted from those that pass, up to three rounds; the pair whose set is largest
(ties: smallest sum of d^2) wins. The fix is made when that set has at least
``min_measurements`` members (with the default 3: a pair and one image that confirms it; a
spurious object uniform over the image and 0.5-6 m deep falls inside a pair's prediction
ellipsoid of centimetres too rarely to matter, and an outlier in the pair fits no third image,
so the fix waits for the next good one); the buffer's others are counted as rejected. All pairs
are tried in a fixed order: deterministic. A fixed track is not re-initialised: the flight model is
exact, so measurements the gate keeps refusing are not the ball in free flight (a spurious
object, or the ball after the catch: ``t_max``), and ``rejected_count`` says how many there were.

**valid** is 1 from the fix on (``min_measurements`` mutually consistent measurements:
determined, with one degree of redundancy per axis and measurement beyond two) whenever the
output is finite; before it the outputs hold the ``prior`` (t_ref, x_ref) with a zero
covariance and valid = 0, so no NaN is ever emitted, and none as valid. Images taken outside
[t_min, t_max] (before the release the ball moves with the thrower; after the catch it lies in
the box), invalid ones and images not newer than the last one seen are skipped.

The update runs at the camera's rate half a period after each delivery (``update_offset`` of the
2-D estimator): the input holds only the latest image, and an update at the same instants as
the deliveries would read them in an order set by floating-point rounding.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, LeafSystem, ValueProducer

from systems.catching.ballistic3d import (
    ESTIMATE3D_SIZE,
    GRAVITY,
    MEASUREMENT3D_SIZE,
    flight_state,
    pack_estimate,
    propagate_covariance,
)
from systems.catching.estimator import update_offset
from systems.catching.stereo import StereoParams
from systems.common.small_linalg import inv
from systems.common.validation import require_finite, require_int, require_range, require_vector

# Discrete state layout: [initialised, t0, t_seen, t_ref, n_used, n_rejected, Lambda (36), eta (6),
# n_buffer, buffer (init_window x 13: t, y (3), R (9))].
_INIT, _T0, _SEEN, _TREF, _USED, _REJ = range(6)
_LAM = slice(6, 42)
_ETA = slice(42, 48)
_NBUF = 48
_BUF = 49
_ENTRY = 13
#: Consensus rounds of the robust start (refit, re-gate).
_ROUNDS = 3


def chi2_cdf_3(x: float) -> float:
    """The chi-square distribution function of 3 degrees of freedom, erf(sqrt(x/2)) -
    sqrt(2 x / pi) exp(-x / 2)."""
    if x <= 0.0:
        return 0.0
    return math.erf(math.sqrt(0.5 * x)) - math.sqrt(2.0 * x / math.pi) * math.exp(-0.5 * x)


def chi2_quantile_3(probability: float) -> float:
    """x with ``chi2_cdf_3(x) = probability`` (bisection to round-off); probability in (0, 1)."""
    probability = require_range("probability", probability, 0.0, 1.0, lo_open=True, hi_open=True)
    lo, hi = 0.0, 1.0
    while chi2_cdf_3(hi) < probability:
        hi *= 2.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if chi2_cdf_3(mid) < probability else (lo, mid)
    return hi


def _information(tau: float, y: np.ndarray, R: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(A^T R^-1 A, A^T R^-1 (y - g tau^2 / 2)) of one measurement, A = [I, tau I]."""
    W = inv(R)
    Wy = W @ (y - 0.5 * g * tau * tau)
    lam = np.empty((6, 6))
    lam[:3, :3] = W
    lam[:3, 3:] = tau * W
    lam[3:, :3] = tau * W
    lam[3:, 3:] = tau * tau * W
    return lam, np.concatenate([Wy, tau * Wy])


def _innovation(x0: np.ndarray, P0: np.ndarray, tau: float, y: np.ndarray, R: np.ndarray, g: np.ndarray) -> float:
    """d^2 = nu^T S^-1 nu of a measurement against the estimate (x0, P0) at the anchor."""
    nu = y - (x0[:3] + tau * x0[3:] + 0.5 * tau * tau * g)
    S = P0[:3, :3] + tau * (P0[:3, 3:] + P0[3:, :3]) + tau * tau * P0[3:, 3:] + R   # A P0 A^T + R
    return float(nu @ inv(S) @ nu)


class BallisticEstimator3D(LeafSystem):
    """Gated weighted least squares of the 3-D ballistic flight from stereo measurements (module docstring).

    .. pydrake_system::

        name: BallisticEstimator3D
        input_ports:
        - measurement
        output_ports:
        - estimate

    Input ``measurement`` (14): ``[t_capture, p (3), P_p (9), valid]`` (``StereoBallCamera``'s
    output). Output ``estimate`` (44): ``[t_ref, x_ref (6), P_x (36, row-major), valid]``
    (``systems.catching.ballistic3d``), a function of the discrete state only (no direct
    feedthrough), updated every camera period half a period after each delivery.

    Args:
        camera: the ``StereoParams`` of the camera feeding the input (its rate and latency set
            the update times).
        gate_probability: of the chi-square gate (3 degrees of freedom), in (0, 1).
        min_measurements: consistent measurements needed for the fix, integer >= 3.
        init_window: measurements buffered for the robust start, integer >= min_measurements.
        position_floor: standard deviation [m] added in quadrature to every measurement, > 0.
        t_min, t_max: only images taken in [t_min, t_max] are used [s].
        g: gravity [m/s^2], 3-vector in {W}.
        prior: (t_ref, x_ref (6)) output while not valid (default (0, zeros)).
    """

    def __init__(self, camera: StereoParams = StereoParams(), *, gate_probability: float = 0.999,
                 min_measurements: int = 3, init_window: int = 8, position_floor: float = 1e-6,
                 t_min: float = -np.inf, t_max: float = np.inf, g: ArrayLike = GRAVITY,
                 prior: tuple[float, ArrayLike] | None = None):
        super().__init__()
        if not isinstance(camera, StereoParams):
            raise ValueError(f"camera must be a StereoParams, got {type(camera).__name__}")
        self.camera = camera
        self.gate_probability = require_range("gate_probability", gate_probability, 0.0, 1.0,
                                              lo_open=True, hi_open=True)
        self.gate = chi2_quantile_3(self.gate_probability)
        self.min_measurements = require_int("min_measurements", min_measurements, 3)
        self.init_window = require_int("init_window", init_window, self.min_measurements, 64)
        self.position_floor = require_range("position_floor", position_floor, 0.0, 1.0, lo_open=True)
        self.t_min, self.t_max = float(t_min), float(t_max)
        if math.isnan(self.t_min) or math.isnan(self.t_max) or not self.t_min < self.t_max:
            raise ValueError(f"t_min = {t_min!r} and t_max = {t_max!r} must satisfy t_min < t_max [s]")
        self.g = require_vector("g", g, 3)
        if prior is None:
            prior = (0.0, np.zeros(6))
        if not isinstance(prior, (tuple, list)) or len(prior) != 2:
            raise ValueError(f"prior = {prior!r} must be (t_ref, x_ref (6))")
        self.prior = (require_finite("prior t_ref", prior[0]), require_vector("prior x_ref", prior[1], 6))
        self.period = camera.period
        self.offset = update_offset(camera.period, camera.latency)
        self._m = self.DeclareVectorInputPort("measurement", MEASUREMENT3D_SIZE)
        x0 = np.zeros(_BUF + _ENTRY * self.init_window)
        x0[_SEEN] = -np.inf
        self._xd = self.DeclareDiscreteState(x0)
        self.DeclarePeriodicDiscreteUpdateEvent(self.period, self.offset, self._update)
        self._cache = self.DeclareCacheEntry(
            "estimate", ValueProducer(allocate=AbstractValue.Make(np.zeros(ESTIMATE3D_SIZE)).Clone,
                                      calc=self._calc_estimate), {self.xd_ticket()})
        self.DeclareVectorOutputPort("estimate", ESTIMATE3D_SIZE, lambda c, o: o.SetFromVector(self._cache.Eval(c)),
                                     prerequisites_of_calc={self._cache.ticket()})

    # ---- the recursion ------------------------------------------------------------------------
    def _covariance(self, R: np.ndarray) -> np.ndarray:
        return 0.5 * (R + R.T) + self.position_floor ** 2 * np.eye(3)

    def add_measurement(self, x: ArrayLike, t: float, position: ArrayLike, covariance: ArrayLike) -> NDArray[np.float64]:
        """The state after the valid measurement (t, position, covariance) (the update of the
        module docstring; the caller checks the validity flag, the time window and the order)."""
        x = np.array(x, float)
        y = np.asarray(position, float).reshape(3)
        R = self._covariance(np.asarray(covariance, float).reshape(3, 3))
        x[_SEEN] = t
        if x[_INIT] > 0.5:
            tau = t - x[_T0]
            lam = x[_LAM].reshape(6, 6)
            P0 = inv(lam)
            if _innovation(P0 @ x[_ETA], P0, tau, y, R, self.g) > self.gate:
                x[_REJ] += 1.0
                return x
            dlam, deta = _information(tau, y, R, self.g)
            x[_LAM] += dlam.ravel()
            x[_ETA] += deta
            x[_USED] += 1.0
            x[_TREF] = t
            return x
        n = int(round(x[_NBUF]))
        buf = x[_BUF:].reshape(self.init_window, _ENTRY)
        if n == self.init_window:       # full: the oldest leaves the window
            buf[:-1] = buf[1:].copy()
            x[_REJ] += 1.0
            n -= 1
        buf[n] = np.concatenate([[t], y, R.ravel()])
        n += 1
        x[_NBUF] = n
        if n >= self.min_measurements:
            members = self.consensus(buf[:n])
            if len(members) >= self.min_measurements:
                t0 = buf[members[0], 0]
                lam, eta = np.zeros((6, 6)), np.zeros(6)
                for i in members:
                    dlam, deta = _information(buf[i, 0] - t0, buf[i, 1:4], buf[i, 4:].reshape(3, 3), self.g)
                    lam += dlam
                    eta += deta
                x[_INIT], x[_T0], x[_TREF] = 1.0, t0, buf[members[-1], 0]
                x[_LAM], x[_ETA] = lam.ravel(), eta
                x[_USED] += len(members)
                x[_REJ] += n - len(members)
                x[_NBUF] = 0.0
                x[_BUF:] = 0.0
        return x

    def consensus(self, entries: ArrayLike) -> list[int]:
        """The largest mutually consistent set of buffered measurements (rows t, y (3), R (9)),
        sorted, by the pairwise consensus of the module docstring."""
        entries = np.asarray(entries, float)
        t0 = entries[0, 0]
        infos = [_information(e[0] - t0, e[1:4], e[4:].reshape(3, 3), self.g) for e in entries]
        best: tuple[int, float, list[int]] = (0, math.inf, [])
        for pair in itertools.combinations(range(len(entries)), 2):
            members = list(pair)
            d2 = np.zeros(len(entries))
            for _ in range(_ROUNDS):
                lam = sum(infos[i][0] for i in members)
                eta = sum(infos[i][1] for i in members)
                keep = []
                for k, e in enumerate(entries):
                    if k in members and len(members) > 2:     # leave-one-out
                        lam_k, eta_k = lam - infos[k][0], eta - infos[k][1]
                    elif k in members:                          # the pair itself defines the fit
                        keep.append(k)
                        d2[k] = 0.0
                        continue
                    else:
                        lam_k, eta_k = lam, eta
                    try:
                        P = inv(lam_k)
                    except np.linalg.LinAlgError:
                        continue
                    d2[k] = _innovation(P @ eta_k, P, e[0] - t0, e[1:4], e[4:].reshape(3, 3), self.g)
                    if d2[k] <= self.gate:
                        keep.append(k)
                if len(keep) < 2 or keep == members:
                    members = keep if len(keep) >= 2 else members
                    break
                members = keep
            score = float(sum(d2[i] for i in members))
            if len(members) > best[0] or (len(members) == best[0] and score < best[1]):
                best = (len(members), score, members)
        return best[2]

    def _update(self, context, discrete_state):
        m = self._m.Eval(context)
        x = context.get_discrete_state_vector().CopyToVector()
        if not (m[13] > 0.5 and np.all(np.isfinite(m[:13])) and m[0] > x[_SEEN] and self.t_min <= m[0] <= self.t_max):
            return
        discrete_state.get_mutable_vector().SetFromVector(self.add_measurement(x, m[0], m[1:4], m[4:13]))

    # ---- the estimate from the state ------------------------------------------------------------
    def estimate(self, x: ArrayLike) -> NDArray[np.float64]:
        """The ``estimate`` vector (44) of the state ``x`` (module docstring)."""
        x = np.asarray(x, float)
        if x[_INIT] > 0.5:
            try:
                P0 = inv(x[_LAM].reshape(6, 6))
                x0 = P0 @ x[_ETA]
                t0, t_ref = float(x[_T0]), float(x[_TREF])
                out = pack_estimate(t_ref, flight_state(x0, t0, t_ref, self.g),
                                    propagate_covariance(0.5 * (P0 + P0.T), t_ref - t0), True)
                if np.all(np.isfinite(out)):
                    return out
            except np.linalg.LinAlgError:
                pass
        return pack_estimate(self.prior[0], self.prior[1], np.zeros((6, 6)), False)

    def _calc_estimate(self, context, value):
        value.set_value(self.estimate(context.get_discrete_state_vector().CopyToVector()))

    def measurement_count(self, context: Context) -> int:
        """Measurements used in the estimate so far."""
        return int(round(context.get_discrete_state_vector().GetAtIndex(_USED)))

    def rejected_count(self, context: Context) -> int:
        """Valid measurements refused so far (by the gate, or left out of the robust start)."""
        return int(round(context.get_discrete_state_vector().GetAtIndex(_REJ)))
