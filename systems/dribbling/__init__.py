"""1-DoF (and later 6-DoF) elastic dribbling after Haddadin, Krieger, Albu-Schaeffer, Lilge,
"Exploiting Elastic Energy Storage for 'Blind' Cyclic Manipulation", IEEE T-RO 34(1), 2018.

Modules:
    ball      -- BallParams, HybridBall1D (eqs. 1-3)
    hand      -- HandParams, HandTrajectory (eqs. 21-23, fifth-order ramp-in)
    observer  -- SlidingModeBallObserver1D (eqs. 50-55, Fig. 18), observer_delta (57)-(63)
    cycle     -- analytic cycle (24)-(31), error map (32)-(45), Poincare route, stability
                 regions (Figs. 15-16, Table I), energy (46)-(49), human-dribbling fit (Table II)
"""
