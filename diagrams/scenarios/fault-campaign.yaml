# Scenario of `python -m diagrams fault-campaign` (FaultCampaignScenario): every field, with its meaning and unit above it.
# Run: python -m diagrams fault-campaign --out DIR --scenario FILE [--set PATH=VALUE ...]
# Written by: python -m diagrams scenario fault-campaign [--scenario FILE] [--set PATH=VALUE ...]
# the closed loops, among one_dof, planar, lwr and elastic.
loops: [one_dof, planar, lwr, elastic]
# the faults to run (names of FAULTS); a loop runs those it has; empty: every fault of each loop.
faults: []
# "first" (each fault's first level: its smallest magnitude, both signs where it has two) or "all"
# (every level of FAULTS).
levels: first
# the seeds of each (fault, level), integers >= 0 (the sensor faults' draws).
seeds: [0]
# simulated time of each run [s], > 0 (the arms: minutes per run).
duration: 10.0
# worker processes, integer >= 1.
workers: 2
