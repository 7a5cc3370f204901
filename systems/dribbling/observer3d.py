"""Hybrid 3-D ball observer from the contact wrench only, Sec. IV-D (Fig. 24 Sigma_Fil,
Sigma_Obs) of Haddadin et al. (T-RO 2018): solidification (64), the ball from the wrench (65),
and per axis the sliding mode (51)-(55) of ``systems.dribbling.observer1d``; or, horizontally, a
per-axis Kalman update with the (64)-(65) point's variance R(F_n) in the normal force F_n
(``BallObserver3DParams.lateral_update = "kalman"``; not in the paper).
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from pydrake.systems.framework import Context, LeafSystem

from systems.common.poses import POSE_SIZE, pose_from_vector
from systems.common.validation import check_fields, require_positive, require_range, require_vector
from systems.common.vec3 import cross
from systems.dribbling.ball1d import BallParams
from systems.dribbling.ball6d import Ball6DParams
from systems.dribbling.contact import (
    FingerParams,
    HuntCrossleyParams,
    PlateParams,
    ball_position_from_wrench,
    finger_stiffness,
    hunt_crossley_force,
    plate_ball_position_from_wrench,
)
from systems.dribbling.observer1d import CONTACT, FLIGHT, OBSERVER_PERIOD, ObserverGains


def _pt1_alpha(cutoff_hz: float, h: float) -> float:
    """Step factor of a first-order lag 1 / (tau s + 1), tau = 1 / (2 pi f), discretised exactly (ZOH)."""
    return 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * h)


#: Corner of the wrench pre-filter without stated noise [Hz]: group delay 2 tau = 1.6 ms.
PRE_FILTER_MAX_HZ = 200.0


def pre_filter_noise_gain(cutoff_hz: float, period: float) -> float:
    """Variance gain of the pre-filter (two equal sampled first-order lags of step factor alpha)
    for white noise at ``period``: the impulse response is h_k = alpha^2 (k + 1) beta^k,
    beta = 1 - alpha, and sum_k (k + 1)^2 x^k = (1 + x) / (1 - x)^3 gives

        sum_k h_k^2 = alpha (1 + beta^2) / (1 + beta)^3      (1 at alpha = 1, ~alpha / 4 for small alpha).
    """
    a = _pt1_alpha(cutoff_hz, period)
    b = 1.0 - a
    return a * (1.0 + b * b) / (1.0 + b) ** 3


def pre_filter_for_noise(force_std: float, torque_std: float, *, lever: float, force: float, stiffness: float | None,
                         tolerance: float, period: float = OBSERVER_PERIOD, max_hz: float = PRE_FILTER_MAX_HZ) -> float:
    """The pre-filter corner [Hz] that a stated wrench noise asks for: the highest corner up to
    ``max_hz`` at which the filtered noise moves the ball position of (64)-(65) by at most
    ``tolerance`` [m] (standard deviation per axis).

    Noise of std sigma_F [N] per force axis and sigma_M [Nm] per moment axis, white at
    ``period``, moves the contact point of (64), r_S = (F x M) / |F|^2 + lambda F on the hand
    plane, by (delta M - r_C x delta F) / |F| across the force: at most
    sqrt(sigma_M^2 + l^2 sigma_F^2) / |F| per axis (l = |r_C|, the ``lever`` from the {EE} origin
    to the contact point; the bound is reached along the finger, where the normal force's noise
    tilts the line of action about the {EE} origin; across it the lever is delta_x only), and
    the compression |F_n| / K of (65) by sigma_F / K (``stiffness`` K [N/m]; None for a rigid
    plate, whose compression the noise does not move measurably).
    At |F| = ``force`` the filter's variance gain G (``pre_filter_noise_gain``) must therefore
    satisfy G <= min((tol |F|)^2 / (sigma_M^2 + l^2 sigma_F^2), (tol K / sigma_F)^2). G is the
    cubic -(1 + G) b^3 + (1 - 3G) b^2 - (1 + 3G) b + (1 - G) = 0 in b = 1 - alpha, solved in closed
    form (``numpy.roots``) for its root in [0, 1); the corner is -ln(b) / (2 pi period)."""
    for name, v in (("force_std", force_std), ("torque_std", torque_std)):
        require_range(name, v, 0.0, None)
    require_range("lever", lever, 0.0, None)
    for name, v in (("force", force), ("tolerance", tolerance), ("period", period), ("max_hz", max_hz)):
        require_positive(name, v)
    if stiffness is not None:
        require_positive("stiffness", stiffness)
    tangential = torque_std ** 2 + (lever * force_std) ** 2
    bounds = [1.0]
    if tangential > 0.0:
        bounds.append((tolerance * force) ** 2 / tangential)
    if force_std > 0.0 and stiffness is not None:
        bounds.append((tolerance * stiffness / force_std) ** 2)
    G = min(bounds)
    if G >= pre_filter_noise_gain(max_hz, period):
        return float(max_hz)
    roots = np.roots([-(1.0 + G), 1.0 - 3.0 * G, -(1.0 + 3.0 * G), 1.0 - G])
    b = min(float(r.real) for r in roots if abs(r.imag) < 1e-9 and -1e-12 <= r.real < 1.0)
    return float(-math.log(max(b, 1e-300)) / (2.0 * math.pi * period))


def hand_lever(hand: FingerParams | PlateParams) -> float:
    """Distance [m] from the {EE} origin to the hand's intended contact point: (delta_x, 0,
    Delta_H) on the finger, the plate centre (delta_x, 0, 0)."""
    if isinstance(hand, PlateParams):
        return abs(hand.delta_x)
    return math.hypot(hand.delta_x, hand.Delta_H)


def lateral_measurement_variance(force: float, wrench_noise: Sequence[float], *, lever: float,
                                 model_error: float) -> float:
    """Variance R(F_n) [m^2] per horizontal axis of the ball position of (64)-(65), as the
    measurement of the horizontal Kalman update of ``BallObserver3D``, at the normal force
    ``force`` F_n = -F_x [N] (the hand's push on the ball along its plane normal x_EE):

        R(F_n) = (sigma_0^2 + sigma_M^2 + l^2 sigma_F^2) / F_n^2.

    The contact point of (64) moves by (delta M - r_C x delta F) / |F| for a wrench error
    (delta F, delta M) across the line of action, at most sqrt(delta M^2 + l^2 delta F^2) / |F|
    along the finger (l = |r_C|, the ``lever`` of ``hand_lever``; see ``pre_filter_for_noise``),
    and the line meets the plane x_EE = delta_x at the slope |F| / |F_n|: on the plane the point
    moves by that over F_n. (A wrench nearly parallel to the plane, F_n -> 0, puts the point
    arbitrarily far; measured on the LWR with a finger 20 % softer than the model: F_n = 1.9 N at
    |F| = 6.8 N put it 21 m off, which the former sliding mode's 1 cm step clipped.) (sigma_F [N], sigma_M [Nm]) =
    ``wrench_noise``, the stated white noise of the wrench at the observer's period, enter
    unfiltered: the pre-filter lowers the per-sample scatter by its variance gain but makes the
    samples correlated over its group delay, and an average over many samples sees the
    noise's power at low frequency, which the pre-filter (DC gain 1) keeps; so the unfiltered
    variance is the one an update that treats the samples as independent must use.
    ``model_error`` sigma_0 [Nm] is the sensing chain's own moment error without noise (the
    wrench estimator's load compensation, the finger model), also as 1 / F_n. ``force`` > 0.
    """
    require_positive("force", force)
    require_vector("wrench_noise", wrench_noise, 2, 0.0, None)
    require_range("lever", lever, 0.0, None)
    require_range("model_error", model_error, 0.0, None)
    s_F, s_M = float(wrench_noise[0]), float(wrench_noise[1])
    return (model_error ** 2 + s_M ** 2 + (lever * s_F) ** 2) / (force * force)


def kalman_predict(x: np.ndarray, P: np.ndarray, a: ArrayLike, h: float, q: float) -> None:
    """Per-axis constant-velocity prediction over h [s], in place: the states ``x`` (n, 2)
    [position, velocity] with the known acceleration ``a`` (n,), and their covariances ``P``
    (n, 3) [P_pp, P_pv, P_vv] under white acceleration noise of power spectral density ``q``
    [m^2/s^3]: P <- A P A^T + q [[h^3/3, h^2/2], [h^2/2, h]], A = [[1, h], [0, 1]]."""
    a = np.asarray(a, float)
    x[:, 0] += x[:, 1] * h + 0.5 * a * h * h
    x[:, 1] += a * h
    pp, pv, vv = P[:, 0].copy(), P[:, 1].copy(), P[:, 2].copy()
    P[:, 0] = pp + 2.0 * h * pv + h * h * vv + q * h ** 3 / 3.0
    P[:, 1] = pv + h * vv + q * h * h / 2.0
    P[:, 2] = vv + q * h


def kalman_update(x: np.ndarray, P: np.ndarray, y: ArrayLike, R: float) -> np.ndarray:
    """Per-axis Kalman update with a position measurement ``y`` (n,) of variance ``R`` [m^2],
    in place on ``x`` (n, 2) and ``P`` (n, 3) (``kalman_predict``): the gain K = P H^T / (P_pp +
    R), H = [1, 0], x <- x + K (y - x_p), P <- (I - K H) P. Returns the position gains K_p (n,)."""
    pp, pv, vv = P[:, 0].copy(), P[:, 1].copy(), P[:, 2].copy()
    S = pp + R
    kp, kv = pp / S, pv / S
    e = np.asarray(y, float) - x[:, 0]
    x[:, 0] += kp * e
    x[:, 1] += kv * e
    P[:, 0] = pp - kp * pp
    P[:, 1] = pv - kp * pv
    P[:, 2] = vv - kv * pv
    return kp


def kalman_horizontal_acceleration(force_EE: ArrayLike, R_WE: np.ndarray, m_B: float) -> np.ndarray:
    """The ball's horizontal acceleration [m/s^2] (world x, y) in contact from the estimated
    contact force ``force_EE`` (the ball on the hand, in {EE}) as the known input of the
    horizontal Kalman prediction (``kalman_predict``): Newton's law for the ball's centre,
    xddot = g - R_WE F / m_B, with the whole force, normal part and the finger's tangential
    (friction) part, as the ball takes both. g has no horizontal part. A wrench that pulls the
    ball towards the hand (F_n = -F_x <= 0) has no contact and no friction: zero."""
    F = np.asarray(force_EE, float)
    if -float(F[0]) <= 0.0:
        return np.zeros(2)
    return -(R_WE @ F)[:2] / m_B


def compression_at_estimate(r_EB: ArrayLike, F_x: float, z_C: float, finger: FingerParams) -> np.ndarray:
    """The ball centre ``r_EB`` in {EE} of (64)-(65) (``contact.ball_position_from_wrench``,
    r_C + (r_B - |F_n| / K(z_C(64))) e_x) with the finger's compression |F_n| / K evaluated at
    ``z_C`` [m], the estimate's place along the finger (z_EE), instead of at the (64) point's
    own z: r_EB + |F_x| (1 / K(z_(64)) - 1 / K(z_C)) e_x, K of (17) (``finger_stiffness``).

    Why ("kalman" observer): at small |F| the (64) point scatters along the finger by
    |Delta M| / |F| (the load-compensation error on a contact's falling edge), and K ~ z_F^-3
    turns a shift Delta z into a compression error of about 3 d Delta z / z_F, straight into
    the ball's height. Measured on the LWR (2 s, the contact released at -2.9 m/s): the (64)
    point 0.3 -> 41 mm off along the finger as |F| falls 8.7 -> 3.2 N, the compression 0.2 ->
    9.9 mm off, the vertical velocity estimate at release 0.29 m/s off. The horizontal Kalman
    estimate keeps the place to a few mm (its update is off on the falling edge,
    ``lateral_fraction``). ``F_x`` the wrench's normal component [N]."""
    r = np.array(r_EB, float)
    Fn = abs(float(F_x))
    r[0] += Fn / float(finger_stiffness(float(r[2]) - finger.delta_z, finger)) - Fn / float(
        finger_stiffness(float(z_C) - finger.delta_z, finger))
    return r


#: The horizontal corrections of ``BallObserver3D`` (``BallObserver3DParams.lateral_update``).
LATERAL_UPDATES = ("sliding", "kalman")


@dataclass(frozen=True)
class BallObserver3DParams:
    """Parameters of ``BallObserver3D``.

    Attributes:
        pre_filter_hz: corner of the second-order delay element (two equal first-order lags,
            critically damped) on the raw wrench [Hz] (Sec. IV-D: "second-order delay
            element"; the corner is not stated). None (default): derived from ``wrench_noise``
            (``pre_filter_for_noise``): ``PRE_FILTER_MAX_HZ`` = 200 Hz without noise (group
            delay 1.6 ms), lower as the stated noise grows.
        wrench_noise: (force std [N], moment std [Nm]) per axis of the ``contact_wrench_EE``
            input, white at ``period``: the noise model the pre-filter follows. The diagrams
            state it from their sensing chain (``ForceSensorParams.white_noise_std``,
            ``JointTorqueWrenchEstimator.wrench_noise_std``).
        noise_tolerance: the scatter [m] (std per axis) that the filtered ``wrench_noise`` may
            cause in the ball position of (64)-(65) at |F| = ``lateral_threshold``, the
            weakest force whose (64) point is used in every axis (5 mm: a quarter of the
            2 cm estimate budget).
        post_filter_hz: corner of the third-order delay element (three equal first-order
            lags) on the position estimate [Hz] (not stated; 25 Hz: group delay 19 ms).
        contact_threshold: |F| [N] above which the hand is in contact (sliding mode); 3 N is
            above the wrench estimator's error out of contact in the arm simulation (1.4 N max).
        lateral_threshold: |F| [N] below which only the vertical channel is corrected (10 N):
            the contact point of (64) moves by |Delta M| / |F| for a moment error Delta M of the
            estimated wrench; in the full arm simulation the horizontal error of (64)-(65) is
            up to 27 mm for |F| = 3-5 N, 17 mm for 8-12 N, 7 mm for 12-20 N and 0.7 mm above 20 N.
        lateral_tau_eq: equivalent-value filter of the horizontal channels [s] (0.1 s): their
            measurement (64) scatters by ~1 cm between samples at moderate forces, which the
            vertical channel's 20 ms filter would turn into velocity errors of ~0.5 m/s; the
            horizontal ball velocity changes slowly (only through the hand tilt).
        lateral_update: the horizontal channels' correction: "sliding" (the class default; the
            ideal hand's and the elastic arm's) the sliding mode (51)-(55) per axis, gated by
            ``lateral_threshold``; "kalman" (the LWR diagram's) a per-axis Kalman
            update of position and velocity (``kalman_update``, not in the paper) with the
            (64)-(65) point as measurement of variance R(F_n) (``lateral_measurement_variance``)
            and no force gate (``lateral_threshold`` then only sets the pre-filter's reference
            force): weak contacts correct by their small gain, and the covariance keeps the
            memory of the earlier ones (the sliding mode steps to the latest point, up to 1 cm
            per sample). In contact the prediction takes the whole estimated force, the finger's
            friction included (``kalman_horizontal_acceleration``), and (65)'s compression is
            taken at the estimate's place on the finger (``compression_at_estimate``).
            Measured, LWR diagram (10 s, seed 0, RMS after 3 s): nominal 0.401 ("sliding") ->
            0.338 cm; under the wrist noise 0.5 N / 0.05 Nm kept, 0.86 cm (seed 0), where
            "sliding" loses the ball at 9.33 / 8.28 / 4.64 s (seeds 0-2; the weak contacts'
            lock-out under the gate, docs/architecture.md); 2 s run, vertical RMS after 1 s
            0.54 cm ("sliding" 0.74); the fault campaign's first levels 9/12 (5/12). The LWR
            diagram's default (``diagrams.dribbling.arm.LWR_BALL_OBSERVER``). Not the class
            default: on the elastic arm, whose (64) points at 3-5 N are biased by 28 mm
            (0.11 Nm / |F|, a bias the variance model does not hold), the nominal 10 s run
            loses the ball at 2.32 s (1.866 cm RMS, kept, before the two changes above).
        lateral_model_error: sigma_0 [Nm] of ``lateral_measurement_variance`` ("kalman"): the
            sensing chain's moment error without noise (0.03 Nm: on the LWR diagram, nominal,
            the per-sample horizontal error of (64)-(65) times |F| is 0.002-0.016 Nm for 3-15 N
            and 0.029 Nm for 15-20 N on a contact's rising edge and peak; 0.035-0.06 Nm on its
            falling edge).
        lateral_process_noise: (q_flight, q_contact) [m^2/s^3] ("kalman"), the power spectral
            density of the white horizontal acceleration the constant-velocity model leaves out,
            in flight and in contact. Measured on the LWR diagram (nominal, 10 s; the true ball
            against the model): the finger's tangential (friction) force changes the horizontal
            velocity by 0.024-0.032 m/s RMS per 145 ms contact beyond the normal force's share,
            q_contact = 0.03^2 / 0.15 = 6e-3; the floor's friction by 0.012 m/s RMS per 0.36 s
            flight, q_flight = 0.012^2 / 0.36 = 4e-4. The contact prediction now carries the
            estimated tangential force (``kalman_horizontal_acceleration``), so what it leaves
            out is that force's estimation error: measured (LWR, 2 s, per contact) 0.004-0.022
            m/s against the true impulse, where the normal force alone missed 0.017-0.127 m/s;
            q_contact is kept at the friction's 6e-3, an upper bound (not re-measured over 10 s).
        lateral_initial_std: (position [m], velocity [m/s]) standard deviations per horizontal
            axis of the initial estimate ("kalman"; ``initial_estimate``,
            ``set_initial_estimate``): (5 cm, 0.1 m/s), the diagrams' initial estimate errors of 3 cm.
        spin_model: predict the ball's spin and its effect on the floor bounce (needs the
            ``hand_spatial_velocity`` input; see the class docstring). Not in the paper.
        lag_compensation: remove the post filter's delay from the vertical (gravity-axis)
            filtered outputs (not in the paper; its 19 ms at 4 m/s are an 8 cm error). Each
            sampled lag y[k] = y[k-1] + alpha (u[k] - y[k-1]) acts on smooth inputs as
            1 - tau_e s + (tau_e h / 2 + tau_e^2) s^2 + ..., tau_e = h (1 - alpha) / alpha, so for a
            motion of constant acceleration a, with v3 = (y2 - y3) / tau_e,

                x = y3 + 3 tau_e v3 + 3 tau_e^2 a,     xdot = v3 + (3 tau_e + h / 2) a

            exactly. a is the model acceleration of each update (free fall, the floor law (7)
            in flight, g + F_n x_EE / m_B in contact) passed through the same three lags, so
            that the outputs stay as smooth as the post filter makes them (the raw a steps
            by F_n / m_B ~ 40 m/s^2 when a contact begins, 0.8 m/s in xdot, and follows every
            wrench error). Vertically the motion is the model's (free fall, the floor, the
            normal force) and the lag is most of the filtered error (LWR diagram, RMS after
            3 s: 4.1 of 4.3 cm); horizontally the ball moves at ~0.1 m/s (lag error 2 mm) and
            its estimate moves mostly by the sliding-mode corrections, which the lead would
            only sharpen (measured: horizontal RMS 4.4 -> 4.5 mm, and in the closed LWR loop
            the ball lost at 2.1 s with the lead on all axes), so the horizontal outputs
            keep the plain post filter. On by default.
        horizontal_lag_compensation: the same compensation on the horizontal outputs too, with
            the raw model acceleration of the last update (the former all-axis lead; not in the
            paper). Off by default; on in the elastic-arm diagram, whose horizontal loop was
            built and measured with it (with the noise of 0.05 Nm per joint torque it lost the
            ball at 4.4 s without it). Independent of ``lag_compensation``, which then still
            decides the vertical outputs.
        lateral_fraction: the horizontal channels are also off while |F| is below this share [1] of
            the largest |F| of the current contact (0.6): the falling edge of a contact, where the
            load-compensation error is largest relative to |F|.
        gains: sliding-mode gains (m1, m2) per axis; default ``ObserverGains.design`` for the
            finger stiffness at the nominal contact point with ``tau_eq``.
        tau_eq: equivalent-value filter time constant [s] of the default gains (20 ms, the
            1-DoF observer's recommendation with a noisy force: the contact point of (64) moves
            by |Delta M| / |F| for a moment error Delta M of the estimated wrench, and without the
            filter a 1 cm jump at the end of a contact becomes a 1 m/s velocity error).
        period: update period [s] (1 ms).
    """

    pre_filter_hz: float | None = None
    wrench_noise: tuple[float, ...] = (0.0, 0.0)
    noise_tolerance: float = 0.005
    post_filter_hz: float = 25.0
    contact_threshold: float = 3.0
    lateral_threshold: float = 10.0
    lateral_fraction: float = 0.6
    lateral_tau_eq: float = 0.1
    lateral_update: str = "sliding"
    lateral_model_error: float = 0.03
    lateral_process_noise: tuple[float, ...] = (4e-4, 6e-3)
    lateral_initial_std: tuple[float, ...] = (0.05, 0.1)
    spin_model: bool = True
    lag_compensation: bool = True
    horizontal_lag_compensation: bool = False
    gains: ObserverGains | None = None
    tau_eq: float = 0.02
    period: float = OBSERVER_PERIOD

    def __post_init__(self):
        check_fields(self)
        if self.pre_filter_hz is not None:
            require_positive("BallObserver3DParams.pre_filter_hz", self.pre_filter_hz)
        require_vector("BallObserver3DParams.wrench_noise", self.wrench_noise, 2, 0.0, None)
        require_positive("BallObserver3DParams.noise_tolerance", self.noise_tolerance)
        require_positive("BallObserver3DParams.post_filter_hz", self.post_filter_hz)
        require_range("BallObserver3DParams.contact_threshold", self.contact_threshold, 0.0, None, lo_open=True)
        require_range("BallObserver3DParams.lateral_threshold", self.lateral_threshold, 0.0, None)
        require_range("BallObserver3DParams.lateral_fraction", self.lateral_fraction, 0.0, 1.0)
        require_range("BallObserver3DParams.lateral_tau_eq", self.lateral_tau_eq, 0.0, None)
        if self.lateral_update not in LATERAL_UPDATES:
            raise ValueError(f"BallObserver3DParams.lateral_update = {self.lateral_update!r} is not one of "
                             f"{LATERAL_UPDATES}")
        require_range("BallObserver3DParams.lateral_model_error", self.lateral_model_error, 0.0, None)
        require_vector("BallObserver3DParams.lateral_process_noise", self.lateral_process_noise, 2, 0.0, None)
        require_vector("BallObserver3DParams.lateral_initial_std", self.lateral_initial_std, 2, 0.0, None)
        if self.lateral_initial_std[0] <= 0.0:
            raise ValueError(f"BallObserver3DParams.lateral_initial_std = {self.lateral_initial_std!r}: its "
                             "position std must be > 0 (a zero prior covariance ignores every measurement)")
        require_range("BallObserver3DParams.tau_eq", self.tau_eq, 0.0, None)
        require_positive("BallObserver3DParams.period", self.period)
        nyquist = 0.5 / self.period
        for f in ("pre_filter_hz", "post_filter_hz"):
            if getattr(self, f) is not None and getattr(self, f) >= nyquist:
                raise ValueError(f"BallObserver3DParams.{f} = {getattr(self, f)!r} must be below the "
                                 f"Nyquist frequency {nyquist:g} Hz of period {self.period!r} s")
        if self.gains is not None and not isinstance(self.gains, ObserverGains):
            raise ValueError(f"BallObserver3DParams.gains = {self.gains!r} must be an ObserverGains")


def with_wrench_noise(params: BallObserver3DParams | None, noise: Sequence[float]) -> BallObserver3DParams:
    """``params`` (default ``BallObserver3DParams()``) with ``wrench_noise`` = ``noise``, the
    noise model (force std [N], moment std [Nm]) of the sensing chain that feeds the observer,
    unless ``params`` already states a noise (a non-zero ``wrench_noise``): how a diagram makes
    the observer's filters follow the sensor noise its scenario states."""
    params = BallObserver3DParams() if params is None else params
    if not isinstance(params, BallObserver3DParams):
        raise ValueError(f"params must be a BallObserver3DParams, got {type(params).__name__}")
    if any(float(v) > 0.0 for v in params.wrench_noise):
        return params
    return dataclasses.replace(params, wrench_noise=tuple(float(v) for v in noise))


class BallObserver3D(LeafSystem):
    """Hybrid 3-D ball observer from the contact wrench only (Sec. IV-D, Fig. 24 Sigma_Fil, Sigma_Obs).

    .. pydrake_system::

        name: BallObserver3D
        input_ports:
        - contact_wrench_EE
        - hand_pose
        - hand_spatial_velocity
        output_ports:
        - ball_state_estimate
        - ball_position_filtered
        - ball_velocity_filtered
        - observer_mode

    Every 1 ms (predictor form, as ``SlidingModeBallObserver1D``):
      1. the raw wrench is filtered by the second-order delay element (Sigma_Fil);
      2. in contact (|F| > threshold) the contact point follows from solidification (64) and
         the ball centre from (65) (``systems.dribbling.contact.ball_position_from_wrench``),
         mapped to {W} with the hand pose; each translation gets the sliding-mode correction of
         (51)-(55) (implicit sign discretisation, equivalent value as the velocity
         correction; with ``lateral_update = "kalman"`` the horizontal ones get a Kalman update
         of position and velocity with the point's variance R(F_n) instead), then the model (4) predicts the next sample with the measured normal
         force: xddot = g + max(-F_x, 0) x_EE / m_B (the finger pushes the ball along +x_EE with
         minus the wrench's normal component; its tangential part is not used, see ``_update``;
         the horizontal Kalman prediction of ``lateral_update = "kalman"`` takes the whole
         force, ``kalman_horizontal_acceleration``);
      3. in flight the model predicts: free flight and the plant's Hunt-Crossley floor law (7)
         vertically (``floor``), constant horizontal velocity (the observer knows no spin, so the floor's
         friction on the horizontal motion is left to the next contact's correction);
      4. the position estimate passes the third-order delay element (three equal first-order
         lags); its velocity output is the exact derivative of the last lag,
         (y_2 - y_3) / tau, so position and velocity of the filtered estimate are consistent.

    Input ports:
        ``contact_wrench_EE`` (6): wrench of the ball on the hand, force first, about the {EE}
            origin, in {EE} (``ContactWrenchEstimator`` output or ``Ball6D.contact_wrench_EE``).
        ``hand_pose`` (12): p_WE, R_WE column-major of {EE} (measured).
        ``hand_spatial_velocity`` (6, optional): [omega_WE, v_WE] of {EE} (measured); enables
            the spin model (``BallObserver3DParams.spin_model``): in contact the ball is taken
            to roll on the finger (its surface point moves with the finger), which fixes the
            spin components perpendicular to the finger normal; at the predicted floor bounce
            the horizontal velocity changes as for a ball that reaches rolling on the floor,
            v+ = v- - k / (1 + k) v_c with v_c the contact-point velocity (12). Without it the
            finger friction's spin, turned into horizontal velocity at each bounce, makes the
            horizontal prediction drift (measured: 0.05-0.08 m/s per bounce in the arm case).
    Hand: ``finger`` is the ``FingerParams`` of the elastic hand (default) or a rigid
    ``PlateParams`` (then (65) uses the plate's Hunt-Crossley compression,
    ``contact.plate_ball_position_from_wrench``, and ``params.gains`` must be given).

    Output ports:
        ``ball_state_estimate`` (6): [x_B_hat, xdot_B_hat] in {W} (raw observer).
        ``ball_position_filtered`` (3), ``ball_velocity_filtered`` (3): post-filtered, {W}.
        ``observer_mode`` (1): 0 flight (prediction), 1 contact (sliding mode).
    """

    FLOOR_SUBSTEPS = 8

    def __init__(self, ball: Ball6DParams = Ball6DParams(), finger: FingerParams | PlateParams | None = None,
                 params: BallObserver3DParams | None = None, *, floor: HuntCrossleyParams | None = None,
                 initial_estimate: Sequence[ArrayLike] = ((0.0, 0.6, 0.6), (0.0, 0.0, 0.0))) -> None:
        super().__init__()
        self.floor = HuntCrossleyParams() if floor is None else floor
        if not isinstance(self.floor, HuntCrossleyParams):
            raise ValueError(f"floor must be a HuntCrossleyParams, got {type(self.floor).__name__}")

        if not isinstance(ball, Ball6DParams):
            raise ValueError(f"ball must be a Ball6DParams, got {type(ball).__name__}")
        finger = FingerParams() if finger is None else finger
        if not isinstance(finger, (FingerParams, PlateParams)):
            raise ValueError(f"finger must be a FingerParams or PlateParams, got {type(finger).__name__}")
        params = BallObserver3DParams() if params is None else params
        if not isinstance(params, BallObserver3DParams):
            raise ValueError(f"params must be a BallObserver3DParams, got {type(params).__name__}")
        self.ball, self.finger, self.params = ball, finger, params
        # the wrench -> ball-centre map (64)-(65) of the hand's contact surface
        self._ball_from_wrench: Callable[[np.ndarray, Any, float], np.ndarray | None]
        if isinstance(finger, PlateParams):
            if params.gains is None:
                raise ValueError("a plate hand needs BallObserver3DParams.gains (designed for the stiffness "
                                 "behind the plate, e.g. the arm's K_eff)")
            self._ball_from_wrench = plate_ball_position_from_wrench
            self.gains = params.gains
        else:
            self._ball_from_wrench = ball_position_from_wrench
            # default gains: designed for the 1-DoF model of the ball on the finger spring at its
            # nominal contact point (K_H := the finger stiffness (17) there)
            self.gains = params.gains or ObserverGains.design(
                BallParams(m_B=ball.m_B, r_B=ball.r_B, g=ball.g,
                           K_H=float(finger_stiffness(finger.nominal_contact, finger))), tau_eq=params.tau_eq)
        x0 = np.concatenate([np.asarray(initial_estimate[0], float), np.asarray(initial_estimate[1], float)])
        if x0.size != 6 or not np.all(np.isfinite(x0)):
            raise ValueError(f"initial_estimate = {initial_estimate!r} must be (position (3), velocity (3)), finite")
        h = params.period
        self._h = h
        #: the pre-filter corner in use [Hz]: the stated one, or derived from the stated noise
        self.pre_filter_hz = params.pre_filter_hz if params.pre_filter_hz is not None else pre_filter_for_noise(
            *params.wrench_noise, lever=hand_lever(finger), force=max(params.lateral_threshold, params.contact_threshold),
            stiffness=None if isinstance(finger, PlateParams) else float(finger_stiffness(finger.nominal_contact, finger)),
            tolerance=params.noise_tolerance, period=h)
        self._a_pre = _pt1_alpha(self.pre_filter_hz, h)
        self._a_post = _pt1_alpha(params.post_filter_hz, h)
        self._tau_post = 1.0 / (2.0 * math.pi * params.post_filter_hz)
        self._lim1 = h * self.gains.m1
        self._lim2 = h * self.gains.m2
        self._alpha_eq = 1.0 if self.gains.tau_eq == 0 else h / (self.gains.tau_eq + h)
        self._gvec = np.array([0.0, 0.0, -ball.g])
        self._lateral_threshold2 = params.lateral_threshold ** 2
        a_lat = h / (params.lateral_tau_eq + h)
        self._alpha_eq_axes = np.array([a_lat, a_lat, self._alpha_eq])
        self._kalman = params.lateral_update == "kalman"
        #: the horizontal measurement variance R(F_n) = this / F_n^2 [m^2] ("kalman",
        #: ``lateral_measurement_variance``)
        self.lateral_variance_at_1N = lateral_measurement_variance(
            1.0, params.wrench_noise, lever=hand_lever(finger), model_error=params.lateral_model_error)
        self._P0 = np.tile(np.array([params.lateral_initial_std[0] ** 2, 0.0, params.lateral_initial_std[1] ** 2]), 2)
        self._est = self.DeclareDiscreteState(x0)
        self._mode = self.DeclareDiscreteState(np.array([float(FLIGHT)]))
        self._w = self.DeclareDiscreteState(np.zeros(3))
        # "kalman": the covariances of the horizontal update per world axis x, y [P_pp, P_pv, P_vv]
        self._cov = self.DeclareDiscreteState(self._P0.copy()) if self._kalman else None
        self._pre = self.DeclareDiscreteState(np.zeros(12))
        self._post = self.DeclareDiscreteState(np.tile(x0[:3], 3))
        self._peak = self.DeclareDiscreteState(np.zeros(1))  # largest |F| of the current contact
        self._wrench_port = self.DeclareVectorInputPort("contact_wrench_EE", 6)
        self._pose_port = self.DeclareVectorInputPort("hand_pose", POSE_SIZE)
        self._hvel_port = self.DeclareVectorInputPort("hand_spatial_velocity", 6)
        self._spin = self.DeclareDiscreteState(np.zeros(4))  # [omega_hat (3), on-floor flag]
        # the model acceleration of each update through the post filter's three lags (lag compensation)
        # [its three lags (9), the last update's own (3)]
        self._acc = self.DeclareDiscreteState(np.tile(self._gvec, 4))
        self._lead = 1.0 if (params.lag_compensation or params.horizontal_lag_compensation) else 0.0
        self._lead_horizontal = bool(params.horizontal_lag_compensation)
        self._lead_vertical = bool(params.lag_compensation)
        self._tau_e = h * (1.0 - self._a_post) / self._a_post   # the sampled lag's time constant
        self._k_roll = ball.inertia_factor / (1.0 + ball.inertia_factor)
        self.DeclarePeriodicDiscreteUpdateEvent(h, 0.0, self._update)
        self.DeclareStateOutputPort("ball_state_estimate", self._est)
        deps = {self.xd_ticket()}  # outputs are functions of the state only
        self.DeclareVectorOutputPort("ball_position_filtered", 3, self._calc_pos, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("ball_velocity_filtered", 3, self._calc_vel, prerequisites_of_calc=deps)
        self.DeclareStateOutputPort("observer_mode", self._mode)

    def set_initial_estimate(self, context: Context, position: ArrayLike, velocity: ArrayLike = (0.0, 0.0, 0.0),
                             omega: ArrayLike = (0.0, 0.0, 0.0)) -> None:
        """Estimate of the ball at the context's time (flight mode, filters at rest there;
        ``omega`` the spin estimate of the spin model)."""
        p = np.asarray(position, float)
        context.SetDiscreteState(self._est, np.concatenate([p, np.asarray(velocity, float)]))
        context.SetDiscreteState(self._mode, np.array([float(FLIGHT)]))
        context.SetDiscreteState(self._w, np.zeros(3))
        if self._cov is not None:
            context.SetDiscreteState(self._cov, self._P0.copy())
        context.SetDiscreteState(self._pre, np.zeros(12))
        context.SetDiscreteState(self._post, np.tile(p, 3))
        context.SetDiscreteState(self._peak, np.zeros(1))
        context.SetDiscreteState(self._spin, np.concatenate([np.asarray(omega, float), [0.0]]))
        context.SetDiscreteState(self._acc, np.tile(self._gvec, 4))

    def _vertical_flight_step(self, z, v, h):
        """Vertical prediction over h: free flight (4) and, below z = r_B, the same Hunt-Crossley
        floor law (7) as the plant (``contact.hunt_crossley_force``), integrated with RK4 on
        ``FLOOR_SUBSTEPS`` substeps (the floor contact lasts ~13 ms; its period 26 ms)."""
        r, g, m, hc = self.ball.r_B, self.ball.g, self.ball.m_B, self.floor
        z_free = z + v * h - 0.5 * g * h * h
        if z >= r and z_free >= r:
            return z_free, v - g * h

        def acc(zz, vv):
            return -g + float(hunt_crossley_force(r - zz, -vv, hc)) / m

        dt = h / self.FLOOR_SUBSTEPS
        for _ in range(self.FLOOR_SUBSTEPS):
            k1z, k1v = v, acc(z, v)
            k2z, k2v = v + 0.5 * dt * k1v, acc(z + 0.5 * dt * k1z, v + 0.5 * dt * k1v)
            k3z, k3v = v + 0.5 * dt * k2v, acc(z + 0.5 * dt * k2z, v + 0.5 * dt * k2v)
            k4z, k4v = v + dt * k3v, acc(z + dt * k3z, v + dt * k3v)
            z += dt * (k1z + 2 * k2z + 2 * k3z + k4z) / 6.0
            v += dt * (k1v + 2 * k2v + 2 * k3v + k4v) / 6.0
        return z, v

    def _calc_pos(self, context, output):
        y = context.get_discrete_state(self._post).get_value()
        p = y[6:9]
        if self._lead > 0.0:
            te = self._tau_e
            acc = context.get_discrete_state(self._acc).get_value()
            p = p.copy()
            if self._lead_horizontal:   # the raw acceleration (see horizontal_lag_compensation)
                p[:2] += 3.0 * (y[3:5] - y[6:8]) + 3.0 * te * te * acc[9:11]
            if self._lead_vertical:
                p[2] += 3.0 * (y[5] - y[8]) + 3.0 * te * te * acc[8]    # y3 + 3 tau_e v3 + 3 tau_e^2 a, along gravity
        output.SetFromVector(p)

    def _calc_vel(self, context, output):
        y = context.get_discrete_state(self._post).get_value()
        if self._lead > 0.0:
            acc = context.get_discrete_state(self._acc).get_value()
            v = (y[3:6] - y[6:9]) / self._tau_post        # the plain post filter (horizontal)
            lead = 3.0 * self._tau_e + 0.5 * self._h
            if self._lead_horizontal:
                v[:2] = (y[3:5] - y[6:8]) / self._tau_e + lead * acc[9:11]
            if self._lead_vertical:
                v[2] = (y[5] - y[8]) / self._tau_e + lead * acc[8]
            output.SetFromVector(v)
            return
        output.SetFromVector((y[3:6] - y[6:9]) / self._tau_post)

    def _update(self, context, discrete_state):
        # the views of the discrete state handed over (it holds the context's values)
        get = discrete_state.get_mutable_value
        est_v, mode_v, w_v, pre, post, peak_v, spin_v, acc_v = (
            get(self._est), get(self._mode), get(self._w), get(self._pre), get(self._post), get(self._peak),
            get(self._spin), get(self._acc))
        pos, vel = est_v[:3].copy(), est_v[3:].copy()
        was_contact = mode_v[0] == CONTACT
        w = w_v.copy()
        kalman = self._cov is not None
        if kalman:   # the horizontal Kalman state per world axis x, y: [position, velocity]
            cov_v = get(self._cov)
            xh = np.column_stack([est_v[:2], est_v[3:5]])
            Ph = cov_v.reshape(2, 3).copy()
        raw = self._wrench_port.Eval(context)
        p_WE, R_WE = pose_from_vector(self._pose_port.Eval(context))
        h, b = self._h, self.ball
        # 1. second-order delay element on the raw wrench
        pre[:6] += self._a_pre * (raw - pre[:6])
        pre[6:] += self._a_pre * (pre[:6] - pre[6:])
        wrench = pre[6:]
        r_EB = None
        F2 = float(wrench[:3] @ wrench[:3])
        if F2 > self.params.contact_threshold ** 2:
            r_EB = self._ball_from_wrench(wrench, self.finger, b.r_B)  # (64)-(65)
            if kalman and r_EB is not None and isinstance(self.finger, FingerParams):
                # (65)'s compression at the estimate's place on the finger, not at this sample's
                # (64) point (compression_at_estimate)
                r_EB = compression_at_estimate(r_EB, float(wrench[0]), float(R_WE[:, 2] @ (pos - p_WE)),
                                               self.finger)
        peak = peak_v[0]
        omega, on_floor = spin_v[:3].copy(), spin_v[3] > 0.5
        use_spin = self.params.spin_model and self._hvel_port.HasValue(context)
        if r_EB is not None:
            mode = CONTACT
            if not was_contact:
                w[:] = 0.0
            y = p_WE + R_WE @ r_EB
            e1 = y - pos
            dz = np.clip(e1, -self._lim1, self._lim1)        # implicit m1 sgn(y - xhat1)
            pos = pos + dz
            # equivalent value: defined on the first sliding surface only (the step reached it);
            # off the surface the saturated rate m1 says nothing about the velocity error
            on_surface = np.abs(e1) <= self._lim1
            w = np.where(on_surface, w + self._alpha_eq_axes * (dz / h - w), 0.0)
            F_abs = math.sqrt(F2)
            peak = F_abs if not was_contact else max(peak, F_abs)
            if F2 < self._lateral_threshold2 or F_abs < self.params.lateral_fraction * peak:
                # weak contact: (65) is unreliable tangentially (see lateral_threshold): no
                # horizontal correction and no remaining horizontal equivalent value
                pos[:2] -= dz[:2]
                w[:2] = 0.0
            dv = np.clip(w, -self._lim2, self._lim2)         # implicit m2 sgn(v2 - xhat2)
            vel = vel + dv
            w -= dv
            # model (4) driven by the measured normal force (the finger pushes along +x_EE);
            # the tangential part of an estimated wrench is mostly load-compensation error
            # (~1 N in the arm simulation, i.e. 1.7 m/s^2 of spurious lateral acceleration) for
            # the sliding mode, whose clipped steps cannot weigh it; the Kalman prediction below
            # takes it (kalman_horizontal_acceleration: on the LWR the estimated tangential
            # impulse per contact is within 0.02 m/s of the true one, the friction's 0.02-0.13)
            acc = self._gvec + max(-float(wrench[0]), 0.0) * R_WE[:, 0] / b.m_B
            pos = pos + vel * h + 0.5 * acc * h * h
            vel = vel + acc * h
            if kalman:
                # horizontally the Kalman update replaces the sliding mode's (computed above with
                # the vertical one's vector step): the (64)-(65) point of variance R(F_n), off on the
                # falling edge (lateral_fraction) and where the wrench pulls the ball towards the
                # hand (F_n <= 0: no contact point, R infinite); then the prediction with the
                # whole estimated force on the ball, the finger's friction included
                F_n = -float(wrench[0])
                if F_abs >= self.params.lateral_fraction * peak and F_n > 0.0:
                    kalman_update(xh, Ph, y[:2], self.lateral_variance_at_1N / (F_n * F_n))
                kalman_predict(xh, Ph, kalman_horizontal_acceleration(wrench[:3], R_WE, b.m_B), h,
                               self.params.lateral_process_noise[1])
                pos[:2], vel[:2] = xh[:, 0], xh[:, 1]
                w[:2] = 0.0
            if use_spin:
                # spin model: the ball rolls on (sticks to) the finger, so its surface point at
                # the contact moves with the finger: r n x omega = (v_finger - v_ball)_t, i.e.
                # omega_perp = -n x (v_finger - v_ball)_t / r (the part along n is unobservable)
                n = R_WE[:, 0]
                hv = self._hvel_port.Eval(context)
                p_c = pos - b.r_B * n
                dv_t = hv[3:] + cross(hv[:3], p_c - p_WE) - vel
                dv_t = dv_t - (dv_t @ n) * n
                omega = -cross(n, dv_t) / b.r_B + (omega @ n) * n
        else:
            mode = FLIGHT
            w[:] = 0.0
            if kalman:   # the constant-velocity prediction's covariance (its mean is the line below)
                kalman_predict(xh, Ph, np.zeros(2), h, self.params.lateral_process_noise[0])
            pos[:2] = pos[:2] + vel[:2] * h
            vz = vel[2]
            pos[2], vel[2] = self._vertical_flight_step(pos[2], vel[2], h)
            acc = np.array([0.0, 0.0, (vel[2] - vz) / h])   # -g, or the floor law's mean over the step
            if use_spin:
                if pos[2] < b.r_B and not on_floor:
                    # floor bounce with friction (12): the contact point's horizontal velocity
                    # v_c = v + omega x (0, 0, -r) goes to zero (rolling), the ball keeping
                    # k / (1 + k) of it as a change of its velocity, k = I / (m r^2)
                    v_c = np.array([vel[0] - b.r_B * omega[1], vel[1] + b.r_B * omega[0]])
                    vel[:2] -= self._k_roll * v_c
                    if kalman:   # v+ = (1 - k_roll) v- + k_roll r omega-terms: the velocity's rows scale
                        Ph[:, 1] *= 1.0 - self._k_roll
                        Ph[:, 2] *= (1.0 - self._k_roll) ** 2
                    omega[0], omega[1] = -vel[1] / b.r_B, vel[0] / b.r_B
                    on_floor = True
                elif pos[2] >= b.r_B:
                    on_floor = False
        # 4. third-order delay element on the position estimate
        post[0:3] += self._a_post * (pos - post[0:3])
        post[3:6] += self._a_post * (post[0:3] - post[3:6])
        post[6:9] += self._a_post * (post[3:6] - post[6:9])
        acc_v[0:3] += self._a_post * (acc - acc_v[0:3])
        acc_v[3:6] += self._a_post * (acc_v[0:3] - acc_v[3:6])
        acc_v[6:9] += self._a_post * (acc_v[3:6] - acc_v[6:9])
        acc_v[9:12] = acc
        est_v[:3], est_v[3:] = pos, vel
        mode_v[0] = float(mode)
        w_v[:] = w
        if kalman:
            cov_v[:] = Ph.reshape(6)
        peak_v[0] = peak if mode == CONTACT else 0.0
        spin_v[:3], spin_v[3] = omega, float(on_floor)
