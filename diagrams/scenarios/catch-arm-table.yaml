# Scenario of `python -m diagrams catch-arm-table` (ArmCatchTableScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams catch-arm-table --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario catch-arm-table [--scenario FILE] [--set PATH=VALUE ...]
# trials per cell, integer >= 1 (2-10 s each).
trials: 100
# the camera noise levels of the online columns [m]: the depth standard deviation at the catch
# depth, each >= 0 (the rig's pixel noise follows, arm_pixel_sigma).
sigmas: [0.001, 0.003, 0.01]
# the throw spreads of the rows, among "paper_u1" (+-1 %, +-0.5 deg), "human" (ThrowSpread3D()) and
# "human_x2" (twice human-like).
spreads: [paper_u1, human, human_x2]
# the other stereo-rig settings (its pixel noise is replaced per column).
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
# also run the offline cells (one plan made before the throw for the nominal throw, followed open
# loop; one cell per spread).
offline: true
# seed of the trials' random draws, integer >= 0.
seed: 0
# worker processes, integer >= 1.
workers: 2
# trials per journal batch, integer >= 1.
batch_size: 2
