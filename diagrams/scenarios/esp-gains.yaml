# Scenario of `python -m diagrams esp-gains` (the defaults; EspGainsScenario).
# Run: python -m diagrams esp-gains --out DIR --scenario esp-gains.yaml [--set PATH=VALUE ...]
n: 60
