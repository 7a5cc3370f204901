# Scenario of `python -m diagrams catch-plan` (the defaults; CatchPlanScenario).
# Run: python -m diagrams catch-plan --out DIR --scenario catch-plan.yaml [--set PATH=VALUE ...]
u_r: -1.77
w_r: 0.525
nu_r: 4.5
alpha_r: 0.6457718232379019
t_r: -0.534
delta_gamma: 10.0
rho: 0.35
N: 50
solver: snopt
tolerance: 1.0e-06
max_iterations: 200
