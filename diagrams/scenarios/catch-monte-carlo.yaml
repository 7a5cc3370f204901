# Scenario of `python -m diagrams catch-monte-carlo` (the defaults; CatchMonteCarloScenario).
# Run: python -m diagrams catch-monte-carlo --out DIR --scenario catch-monte-carlo.yaml [--set PATH=VALUE ...]
trials: 80
route: relative
sets: [a, b, c, d, e, f]
seed: 0
workers: 2
uncertainty:
  release_angle_deg: 0.5
  release_speed_rel: 0.01
engine: events
replan: true
latency: modelled
throw:
  speed: 0.05
  angle_deg: 3.0
  position: 0.02
camera:
  rate: 200.0
  latency: 0.01
  sigma: 0.002
  dropout: 0.0
batch_size: 0
