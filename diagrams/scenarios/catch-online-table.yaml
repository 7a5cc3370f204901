# Scenario of `python -m diagrams catch-online-table` (CatchOnlineTableScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams catch-online-table --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario catch-online-table [--scenario FILE] [--set PATH=VALUE ...]
# trials per cell, integer >= 1 (about 5 s each).
trials: 100
# the camera noise levels of the rows [m], each >= 0.
sigmas: [0.001, 0.003, 0.01]
# the other camera settings (its own sigma is replaced by each of sigmas).
camera:
  # image rate [Hz], > 0 (200 Hz: a common high-speed vision rate).
  rate: 200.0
  # delay from capture to delivery [s], >= 0 (10 ms: exposure, transfer, detection).
  latency: 0.01
  # noise standard deviation per axis [m], >= 0 (2 mm).
  sigma: 0.002
  # probability that an image yields no measurement [1], in [0, 1).
  dropout: 0.0
# the planner's latency, "modelled" or "measured".
latency: modelled
# seed of the trials' random draws, integer >= 0.
seed: 0
# worker processes, integer >= 1.
workers: 2
