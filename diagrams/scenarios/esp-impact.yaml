# Scenario of `python -m diagrams esp-impact` (the defaults; EspImpactScenario).
# Run: python -m diagrams esp-impact --out DIR --scenario esp-impact.yaml [--set PATH=VALUE ...]
stiffnesses: [soft, medium, stiff]
controllers: [esp, esp+, tomei]
duration: 2.0
impact:
  mass: 3.0
  rope_length: 1.0
  release_angle_deg: 30.0
  restitution: 0.5
  duration: 0.01
  time: 0.2
  point_below_elbow: 0.2
