# Scenario of `python -m diagrams catch-arm` (ArmCatchScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams catch-arm --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario catch-arm [--scenario FILE] [--set PATH=VALUE ...]
# the spread the throw is drawn from (ThrowSpread3D.fixed(...): one exact throw).
throw:
  # bound of the relative release-speed deviation [1], in [0, 1) (0.05: +-5 %).
  speed: 0.05
  # bound of the azimuth deviation [deg], in [0, 45].
  azimuth_deg: 3.0
  # bound of the elevation deviation [deg], in [0, 45].
  elevation_deg: 3.0
  # bound of the release-position deviation per axis (x, y, z) [m], in [0, 1].
  position: 0.02
  # centre of the relative speed deviation [1]; |d_speed| + speed < 1.
  d_speed: 0.0
  # centre of the azimuth deviation [deg], in [-180, 180].
  d_azimuth_deg: 0.0
  # centre of the elevation deviation [deg]; the nominal elevation plus d_elevation_deg +-
  # elevation_deg stays within (-90, 90) deg.
  d_elevation_deg: 0.0
  # centre of the release-position deviation (x, y, z) [m], each in [-1, 1].
  d_position: [0.0, 0.0, 0.0]
# the stereo rig that sees the ball.
cameras:
  # image-pair rate [Hz], in (0, 1e5] (200 Hz: a common high-speed vision rate).
  rate: 200.0
  # delay from capture to delivery [s], in [0, 10] (10 ms: exposure, transfer, detection).
  latency: 0.01
  # noise standard deviation per pixel coordinate [px], in [0, 100] (0.4 px: about 3 mm at the catch
  # depth of the default rig).
  pixel_sigma: 0.4
  # distance between the two optical centres [m], in (0, 10].
  baseline: 0.4
  # probability that an image pair yields no detection [1], in [0, 1).
  dropout: 0.0
  # probability that a detection is a spurious object [1], in [0, 1).
  outlier_rate: 0.0
  # [px], in [10, 1e5].
  focal_length: 1100.0
  # (width, height) [px], integers in [2, 1e5].
  image_size: [1280, 1024]
  # midpoint of the optical centres in {W} [m], each coordinate in [-1e3, 1e3].
  rig_position: [-1.4, 0.6, 1.75]
  # a point on the rig's optical axis [m] (same range), not straight above or below rig_position
  # (the image's horizontal follows the world's).
  rig_target: [2.5, 0.55, 1.41]
  # (near, far) depth range of spurious objects [m], 0 < near < far <= 1e3.
  outlier_depth: [0.5, 6.0]
# re-plan in flight (true) or follow the nominal plan made before the throw (false).
replan: true
# seed of the throw's draw and of the cameras' noise, integer >= 0.
seed: 0
# settings of the HTML replay (--html).
replay:
  # frames per second of the replay [1/s], in [1, 240].
  fps: 60.0
  # the uncertainty ellipsoid's half-axes in standard deviations [1], in (0, 10].
  sigmas: 2.0
  # points of each planned box path drawn, integer in [2, 2000].
  path_samples: 200
