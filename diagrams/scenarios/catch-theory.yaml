# Scenario of `python -m diagrams catch-theory` (the defaults; CatchTheoryScenario).
# Run: python -m diagrams catch-theory --out DIR --scenario catch-theory.yaml [--set PATH=VALUE ...]
rho: 0.35
