"""Two calibrated pinhole cameras that see the thrown ball in 3-D: triangulated, delayed, noisy,
sometimes blind and sometimes fooled.

Not in Schill and Buss (T-RO 2018), who plan offline from a calibrated throw; this is the sensor
of the 3-D catching loop, the stereo analogue of ``systems.catching.camera``.

**The rig.** Two identical pinhole cameras (focal length ``focal_length`` [px], image
``image_size`` = (width, height) [px], principal point at the image centre, no distortion: a
calibrated, rectified pair) with parallel optical axes. The rig's centre (the midpoint of the two
optical centres) is at ``rig_position`` ({W}, z up) and its optical axes point along
``rig_target - rig_position``; the cameras sit ``baseline / 2`` to either side along the rig's
horizontal axis (x_C = axis x z_W normalised: "right" in the image), y_C = z_C x x_C points down
in the image (the OpenCV convention: x right, y down, z forward). The default rig is placed for
the 3-D catching scene of ``diagrams.catching.arm3d`` (the arm's base at the world origin; a
thrower releasing at (2.0, 0.55, 1.6) m, the ball passing beside the arm through (0.1, 0.6,
1.35) m after 0.62 s): the rig stands 1.5 m behind the catch point in the vertical plane of the
throw, at (-1.4, 0.6, 1.75) m (a tripod at head height behind the robot), looking towards (2.5,
0.55, 1.41) m, tilted 5 degrees down. A 1280 x 1024 image with f = 1100 px sees 60 x 50
degrees: the whole flight, from the release (depth 3.4 m) to the arrival (depth 1.53 m;
``CATCH_DEPTH`` = 1.5 m is the round figure the noise is stated at); of the human-like spread's
throws (``ThrowSpread3D()``, 200 seeds) it sees at least 99 % of the flight above 1.1 m (twice
that spread: 96 %). The rig that looked along +x from (-0.8, 0, 1.6) m saw 56-68 % of it and
lost the nominal ball at 0.46 s, 0.16 s before the catch. Occlusion of the ball by the arm or
the box is not modelled.

**Measurement.** Image pair k is taken at t_k = k / rate: the ball centre p projects to
pixels (u, v) in each camera (u = f x_C / z_C + c_u, v = f y_C / z_C + c_v) with independent
Gaussian noise of ``pixel_sigma`` per pixel coordinate; the position is the maximum-likelihood
triangulation of the four noisy pixel coordinates (``triangulate``: for the rectified pair the
closed form from the disparity) and its covariance the first-order
propagation of the pixel noise, P = sigma^2 (J^T J)^-1 with J = d(u_L, v_L, u_R, v_R) / dp at the
triangulated point. For a point on the rig's axis at depth Z this is

    sigma_Z = sqrt(2) Z^2 sigma / (f b)   (depth, along the axis),
    sigma_X = sigma_Y = Z sigma / (sqrt(2) f)   (across it):

the noise grows with the square of the depth (disparity f b / Z shrinks), across the axis only
linearly. **Default pixel noise**: sigma = 0.4 px (a sub-pixel blob centroid of a high-speed
camera) with f = 1100 px and b = 0.4 m gives sigma_Z = sqrt(2) 1.5^2 0.4 / (1100 0.4) = 2.89 mm
at the catch depth of 1.5 m (sigma_X = sigma_Y = 0.39 mm: about 3 mm position noise in all),
and 15 mm at the release (3.4 m). ``pixel_sigma_for`` inverts the formula (the camera noise of a
scenario given in millimetres at the catch).

A pair with the ball outside either image (or behind a camera) yields no detection; a pair is
lost with probability ``dropout``; otherwise, with probability ``outlier_rate``, the detector
reports a spurious object instead of the ball: drawn uniformly in the left image and uniformly
in depth along that pixel's ray in ``outlier_depth`` (a false blob matched consistently in both
images, so it passes the epipolar check and triangulates like a ball: the estimator must reject
it by its innovation); its projections get the pixel noise too, and a spurious object outside
the right image yields no detection. All of this is a function of (seed, image index) only
(``numpy.random.default_rng([seed, k])``: four noise draws, the dropout, the outlier and its
three coordinates, always drawn in that order): the same seed gives the same numbers whatever
else the diagram does, and nothing random lives on the system object.

The output layout is ``systems.catching.ballistic3d``'s stereo measurement ``[t_capture, p (3),
P_p (9), valid]``; an image without detection carries NaN position and covariance with valid = 0.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydrake.multibody.tree import BodyIndex

from systems.catching.ballistic3d import MEASUREMENT3D_SIZE, pack_measurement
from systems.catching.camera import _SampledCamera
from systems.common.validation import check_fields, require_positive, require_range, require_vector
from systems.common.vec3 import cross

#: Depth [m] of the default rig's catch region (the distance the default pixel noise is stated at).
CATCH_DEPTH = 1.5
#: Largest magnitude [m] of a rig coordinate (a scene of a few metres, not a survey).
_SCENE = 1e3


@dataclass(frozen=True)
class StereoParams:
    """The stereo rig of the 3-D catching loop (module docstring: geometry, noise, defaults).

    Attributes:
        rate: image-pair rate [Hz], in (0, 1e5] (200 Hz: a common high-speed vision rate).
        latency: delay from capture to delivery [s], in [0, 10] (10 ms: exposure, transfer, detection).
        pixel_sigma: noise standard deviation per pixel coordinate [px], in [0, 100] (0.4 px:
            about 3 mm at the catch depth of the default rig).
        baseline: distance between the two optical centres [m], in (0, 10].
        dropout: probability that an image pair yields no detection [1], in [0, 1).
        outlier_rate: probability that a detection is a spurious object [1], in [0, 1).
        focal_length: [px], in [10, 1e5].
        image_size: (width, height) [px], integers in [2, 1e5].
        rig_position: midpoint of the optical centres in {W} [m], each coordinate in [-1e3, 1e3].
        rig_target: a point on the rig's optical axis [m] (same range), not straight above or
            below ``rig_position`` (the image's horizontal follows the world's).
        outlier_depth: (near, far) depth range of spurious objects [m], 0 < near < far <= 1e3.
    """

    rate: float = 200.0
    latency: float = 0.01
    pixel_sigma: float = 0.4
    baseline: float = 0.4
    dropout: float = 0.0
    outlier_rate: float = 0.0
    focal_length: float = 1100.0
    image_size: tuple[int, int] = (1280, 1024)
    rig_position: tuple[float, float, float] = (-1.4, 0.6, 1.75)
    rig_target: tuple[float, float, float] = (2.5, 0.55, 1.41)
    outlier_depth: tuple[float, float] = (0.5, 6.0)

    def __post_init__(self) -> None:
        check_fields(self)
        require_range("StereoParams.rate", self.rate, 0.0, 1e5, lo_open=True)
        require_range("StereoParams.latency", self.latency, 0.0, 10.0)
        require_range("StereoParams.pixel_sigma", self.pixel_sigma, 0.0, 100.0)
        require_range("StereoParams.baseline", self.baseline, 0.0, 10.0, lo_open=True)
        require_range("StereoParams.dropout", self.dropout, 0.0, 1.0, hi_open=True)
        require_range("StereoParams.outlier_rate", self.outlier_rate, 0.0, 1.0, hi_open=True)
        require_range("StereoParams.focal_length", self.focal_length, 10.0, 1e5)
        for i, n in enumerate(self.image_size):
            require_range(f"StereoParams.image_size[{i}]", n, 2, 1e5)
        require_vector("StereoParams.rig_position", self.rig_position, 3, -_SCENE, _SCENE)
        require_vector("StereoParams.rig_target", self.rig_target, 3, -_SCENE, _SCENE)
        axis = np.subtract(self.rig_target, self.rig_position)
        if math.hypot(axis[0], axis[1]) <= 1e-3 * float(np.linalg.norm(axis)) or not np.any(axis):
            raise ValueError(f"StereoParams.rig_target = {self.rig_target!r} must not be straight above, below or "
                             f"at StereoParams.rig_position = {self.rig_position!r} (the axis needs a horizontal "
                             f"component)")
        near, far = self.outlier_depth
        if not 0.0 < near < far <= _SCENE:
            raise ValueError(f"StereoParams.outlier_depth = {self.outlier_depth!r} must satisfy "
                             f"0 < near < far <= {_SCENE:g} [m]")

    @property
    def period(self) -> float:
        """Time between image pairs [s]."""
        return 1.0 / self.rate

    def camera_poses(self) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]:
        """((R_WC, p_WC) of the left camera, (R_WC, p_WC) of the right one): rotation (columns
        x_C right, y_C down, z_C the optical axis, in {W}) and optical centre [m] (copies)."""
        return tuple((R.copy(), o.copy()) for R, o in _rig(self))

    def depth_sigma(self, depth: float) -> float:
        """sigma_Z [m] at ``depth`` [m] on the rig's axis (module docstring)."""
        depth = require_positive("depth", depth)
        return math.sqrt(2.0) * depth * depth * self.pixel_sigma / (self.focal_length * self.baseline)


def pixel_sigma_for(depth_sigma: float, depth: float = CATCH_DEPTH, params: StereoParams | None = None) -> float:
    """The pixel noise [px] that gives the depth standard deviation ``depth_sigma`` [m] at
    ``depth`` [m] on the axis of the rig ``params`` (default ``StereoParams()``): the inverse of
    ``StereoParams.depth_sigma``, sigma = sigma_Z f b / (sqrt(2) Z^2) (module docstring)."""
    depth_sigma = require_range("depth_sigma", depth_sigma, 0.0, None)
    depth = require_positive("depth", depth)
    params = StereoParams() if params is None else params
    if not isinstance(params, StereoParams):
        raise ValueError(f"params must be a StereoParams, got {type(params).__name__}")
    return depth_sigma * params.focal_length * params.baseline / (math.sqrt(2.0) * depth * depth)


@functools.lru_cache(maxsize=64)
def _rig(params: StereoParams) -> tuple[tuple[NDArray[np.float64], NDArray[np.float64]], ...]:
    """The camera poses of ``StereoParams.camera_poses``, computed once per parameter set
    (read-only arrays: the image code calls this for every pair)."""
    c = np.asarray(params.rig_position, float)
    z = np.asarray(params.rig_target, float) - c
    z /= np.linalg.norm(z)
    x = cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, cross(z, x), z])
    half = 0.5 * params.baseline * x
    poses = ((R, c - half), (R.copy(), c + half))
    for R_i, o_i in poses:
        R_i.setflags(write=False)
        o_i.setflags(write=False)
    return poses


def _principal_point(params: StereoParams) -> tuple[float, float]:
    return 0.5 * params.image_size[0], 0.5 * params.image_size[1]


@functools.lru_cache(maxsize=64)
def _rig_frame(params: StereoParams) -> tuple[np.ndarray, np.ndarray]:
    """(R, c): the rig's rotation (the cameras' common R_WC) and centre (read-only)."""
    (R, o_l), (_, o_r) = _rig(params)
    c = 0.5 * (o_l + o_r)
    c.setflags(write=False)
    return R, c


def _to_pixels(params: StereoParams, q: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """(u_L, v_L, u_R, v_R) of the rig-frame point q (both cameras in front: the caller checks)."""
    f, (cu, cv) = params.focal_length, _principal_point(params)
    x, y, z = q
    h = 0.5 * params.baseline
    return f * (x + h) / z + cu, f * y / z + cv, f * (x - h) / z + cu, f * y / z + cv


def project(params: StereoParams, position: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    """Pixels (u_L, v_L, u_R, v_R) of a point [m, {W}] and whether it is in front of both
    cameras and inside both images (NaN pixels behind a camera)."""
    R, c = _rig_frame(params)
    q = R.T @ (np.asarray(position, float).reshape(3) - c)
    if not q[2] > 1e-6:      # both cameras share the rig's depth axis
        return np.full(4, np.nan), False
    u_l, v_l, u_r, v_r = _to_pixels(params, (float(q[0]), float(q[1]), float(q[2])))
    width, height = params.image_size
    visible = 0.0 <= u_l <= width and 0.0 <= u_r <= width and 0.0 <= v_l <= height and 0.0 <= v_r <= height
    return np.array([u_l, v_l, u_r, v_r]), visible


def _normal_matrix(params: StereoParams, q: tuple[float, float, float]) -> list[list[float]]:
    """J^T J at the rig-frame point q (J = d pixels / d q, 4 x 3), as Python floats."""
    f, h = params.focal_length, 0.5 * params.baseline
    x, y, z = q
    J = []
    for xi in (x + h, x - h):
        J.append([f / z, 0.0, -f * xi / (z * z)])
        J.append([0.0, f / z, -f * y / (z * z)])
    return [[sum(J[r][i] * J[r][j] for r in range(4)) for j in range(3)] for i in range(3)]


def _inv3(a: list[list[float]]) -> list[list[float]]:
    """The inverse of a 3 x 3 matrix (adjugate over determinant; ZeroDivisionError if singular)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    c00, c01, c02 = a11 * a22 - a12 * a21, a12 * a20 - a10 * a22, a10 * a21 - a11 * a20
    det = a00 * c00 + a01 * c01 + a02 * c02
    r = 1.0 / det
    return [[c00 * r, (a02 * a21 - a01 * a22) * r, (a01 * a12 - a02 * a11) * r],
            [c01 * r, (a00 * a22 - a02 * a20) * r, (a02 * a10 - a00 * a12) * r],
            [c02 * r, (a01 * a20 - a00 * a21) * r, (a00 * a11 - a01 * a10) * r]]


def triangulate(params: StereoParams, pixels: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The maximum-likelihood point [m, {W}] of the pixels (u_L, v_L, u_R, v_R) and its
    first-order covariance sigma^2 (J^T J)^-1 [m^2] (module docstring); ``ValueError`` for
    pixels of no point in front of the rig (disparity u_L - u_R <= 0).

    For the rectified pair the maximum-likelihood point is closed form: depth Z = f b / (u_L -
    u_R), X = Z ((u_L + u_R) / 2 - c_u) / f, Y = Z ((v_L + v_R) / 2 - c_v) / f in the rig
    frame reproject onto both u exactly and onto the mean row, and no point explains v_L - v_R
    (the four residuals' least squares; tests check that no nearby point reprojects closer), so
    its first-order covariance is that of the least squares."""
    px = [float(v) for v in np.asarray(pixels, float).reshape(4)]
    f, b, (cu, cv) = params.focal_length, params.baseline, _principal_point(params)
    disparity = px[0] - px[2]
    if not disparity > 0.0:
        raise ValueError(f"pixels = {px!r}: disparity {disparity!r} <= 0, no point in front of the rig")
    z = f * b / disparity
    q = (z * (0.5 * (px[0] + px[2]) - cu) / f, z * (0.5 * (px[1] + px[3]) - cv) / f, z)
    R, c = _rig_frame(params)
    C_q = params.pixel_sigma ** 2 * np.array(_inv3(_normal_matrix(params, q)))
    cov = R @ C_q @ R.T
    return c + R @ np.array(q), 0.5 * (cov + cov.T)


def stereo_sample(params: StereoParams, seed: int, k: int,
                  position: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
    """Image pair ``k``'s measurement of a ball at ``position`` [m, {W}]: (triangulated
    position, its covariance, valid); NaN position and covariance when there is no detection."""
    rng = np.random.default_rng([int(seed), int(k)])
    noise = rng.normal(0.0, 1.0, 4) * params.pixel_sigma
    lost = rng.uniform() < params.dropout
    spurious = rng.uniform() < params.outlier_rate
    u01, v01, d01 = rng.uniform(size=3)
    nothing = np.full(3, np.nan), np.full((3, 3), np.nan), False
    if lost:
        return nothing
    if spurious:
        (R, o), _ = _rig(params)
        width, height = params.image_size
        near, far = params.outlier_depth
        cu, cv = _principal_point(params)
        depth = near + d01 * (far - near)
        ray = np.array([(u01 * width - cu) / params.focal_length, (v01 * height - cv) / params.focal_length, 1.0])
        position = o + R @ (depth * ray)
    pixels, visible = project(params, position)
    if not visible:
        return nothing
    try:
        p, cov = triangulate(params, pixels + noise)
    except ValueError:   # noise turned the disparity: no point in front
        return nothing
    if not (math.isfinite(float(p.sum())) and math.isfinite(float(cov.sum()))):
        return nothing
    return p, cov, True


class StereoBallCamera(_SampledCamera):
    """Sampled, delayed, triangulated 3-D measurement of the ball with its covariance (module docstring).

    .. pydrake_system::

        name: StereoBallCamera
        input_ports:
        - ball_state
        output_ports:
        - measurement

    Input: ``ball_state`` (6): the ball's position and velocity (p, v) in {W} (the camera reads
    p; the velocity makes the port the ball's state, as a ballistic model or a test gives it); or,
    with ``body_index`` (a plant diagram), ``body_poses``, the plant's body-pose output (abstract
    list of RigidTransform), of which the camera reads that body's position. Output
    ``measurement`` (14): ``[t_capture, p (3), P_p (9, row-major), valid]`` of the latest
    delivered image pair, held between deliveries; before the first delivery NaN with valid = 0.
    Image pair k is taken at simulation time k / rate (stamped t_k = k / rate + clock_offset)
    and delivered at t_k + latency (a periodic event with that offset); the pairs in flight live
    in abstract state. Both events read the state being updated, so a capture and a delivery at
    the same instant (latency a multiple of the period) compose.

    Args:
        params: ``StereoParams``.
        seed: noise, dropout and outlier seed, integer >= 0.
        body_index: index of the observed plant body; None gives the ``ball_state`` input instead.
        clock_offset: added to the simulation time in the stamp ``t_capture`` [s] (as
            ``BallCamera``: a diagram whose clock starts at t0 != 0 passes t0).
    """

    def __init__(self, params: StereoParams = StereoParams(), seed: int = 0, *, body_index: BodyIndex | None = None,
                 clock_offset: float = 0.0):
        if not isinstance(params, StereoParams):
            raise ValueError(f"params must be a StereoParams, got {type(params).__name__}")
        self.params = params
        super().__init__(params.rate, params.latency, MEASUREMENT3D_SIZE, seed=seed, body_index=body_index,
                         vector_input=("ball_state", 6), clock_offset=clock_offset)

    def _image(self, k: int, t: float, position: np.ndarray) -> tuple[float, ...]:
        p, cov, valid = stereo_sample(self.params, self.seed, k, position)
        return tuple(float(x) for x in pack_measurement(t, p, cov, valid))
