# Scenario of `python -m diagrams dribble-cycle` (DribbleCycleScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams dribble-cycle --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario dribble-cycle [--scenario FILE] [--set PATH=VALUE ...]
# points per axis of the (A, T) maps of Figs. 15-16 and Table I, integer >= 10.
grid: 160
# points per axis of a Poincare-route map compared with the analytic routes (about 50-80 ms per
# point), integer >= 0 (0: skip it).
poincare_grid: 0
# the hand stiffnesses K_H of Figs. 11, 13-14 [N/m], each > 0.
fig11_stiffnesses: [50.0, 100.0, 200.0, 500.0]
# the hand stiffnesses K_H of Figs. 15-16 and Table I [N/m], each > 0.
table_stiffnesses: [50.0, 100.0, 200.0, 500.0, 1000.0, 5000.0]
# the observer's error bound epsilon of Fig. 19 [m], > 0.
observer_eps: 1.0
