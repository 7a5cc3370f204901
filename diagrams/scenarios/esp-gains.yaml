# Scenario of `python -m diagrams esp-gains` (EspGainsScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams esp-gains --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario esp-gains [--scenario FILE] [--set PATH=VALUE ...]
# points per axis of the (M, K) grid, integer >= 5.
n: 60
