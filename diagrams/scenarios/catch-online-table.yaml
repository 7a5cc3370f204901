# Scenario of `python -m diagrams catch-online-table` (the defaults; CatchOnlineTableScenario).
# Run: python -m diagrams catch-online-table --out DIR --scenario catch-online-table.yaml [--set PATH=VALUE ...]
trials: 100
sigmas: [0.001, 0.003, 0.01]
camera:
  rate: 200.0
  latency: 0.01
  sigma: 0.002
  dropout: 0.0
latency: modelled
seed: 0
workers: 2
