# Scenario of `python -m diagrams dribble-cycle` (the defaults; DribbleCycleScenario).
# Run: python -m diagrams dribble-cycle --out DIR --scenario dribble-cycle.yaml [--set PATH=VALUE ...]
grid: 160
poincare_grid: 0
fig11_stiffnesses: [50.0, 100.0, 200.0, 500.0]
table_stiffnesses: [50.0, 100.0, 200.0, 500.0, 1000.0, 5000.0]
observer_eps: 1.0
