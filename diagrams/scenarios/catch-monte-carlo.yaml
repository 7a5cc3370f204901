# Scenario of `python -m diagrams catch-monte-carlo` (CatchMonteCarloScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams catch-monte-carlo --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario catch-monte-carlo [--scenario FILE] [--set PATH=VALUE ...]
# trials per set, integer >= 1 (full route: about 2 s each; online: about 5 s).
trials: 80
# "relative" (1-D relative ball), "full" (the throw-and-catch diagram) or "online" (camera,
# estimator and in-flight re-planning).
route: relative
# the initial-state sets of Table III, among a-f (not used by the online route).
sets: [a, b, c, d, e, f]
# seed of the trials' random draws, integer >= 0.
seed: 0
# worker processes, integer >= 1.
workers: 2
# the release uncertainty U1 (relative and full routes).
uncertainty:
  # U1, bound of the release-angle error [deg], >= 0.
  release_angle_deg: 0.5
  # U1, bound of the relative release-speed error [1], >= 0 (0.01: +-1 %).
  release_speed_rel: 0.01
# the relative route's engine: "events" (closed-form, event-driven) or "drake" (the
# RelativeBouncingBall diagram).
engine: events
# online route: re-plan in flight (true) or keep the offline plan (false).
replan: true
# online route: the planner's latency, "modelled" or "measured".
latency: modelled
# online route: the spread of the throws.
throw:
  # bound of the relative release-speed error [1], >= 0 (0.05: +-5 %).
  speed: 0.05
  # bound of the release-angle error [deg], >= 0.
  angle_deg: 3.0
  # bound of the release-position error per axis (u, w) [m], >= 0.
  position: 0.02
# online route: the camera that sees the ball.
camera:
  # image rate [Hz], > 0 (200 Hz: a common high-speed vision rate).
  rate: 200.0
  # delay from capture to delivery [s], >= 0 (10 ms: exposure, transfer, detection).
  latency: 0.01
  # noise standard deviation per axis [m], >= 0 (2 mm).
  sigma: 0.002
  # probability that an image yields no measurement [1], in [0, 1).
  dropout: 0.0
# trials per journal batch, integer >= 0 (0: the route's default, BATCH_SIZES).
batch_size: 0
