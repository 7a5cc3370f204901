# Scenario of `python -m diagrams throw-and-catch` (the defaults; ThrowAndCatchScenario).
# Run: python -m diagrams throw-and-catch --out DIR --scenario throw-and-catch.yaml [--set PATH=VALUE ...]
calibrate: true
contact:
  mass: 0.03
  radius: 0.015
  stiffness: 20000.0
  dissipation: 3.52
  friction: 0.5
  time_step: 0.0001
wall_height: 0.015
