# Scenario of `python -m diagrams catch-theory` (CatchTheoryScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams catch-theory --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario catch-theory [--scenario FILE] [--set PATH=VALUE ...]
# restitution of the relative ball [1], in (0, 1) (Table I: 0.35).
rho: 0.35
