# Scenario of `python -m diagrams esp-tracking` (the defaults; EspTrackingScenario).
# Run: python -m diagrams esp-tracking --out DIR --scenario esp-tracking.yaml [--set PATH=VALUE ...]
stiffness: medium
controllers: [esp, esp+, tomei]
