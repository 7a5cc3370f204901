"""Elastic dribbling after Haddadin, Krieger, Albu-Schaeffer, Lilge, "Exploiting Elastic Energy
Storage for 'Blind' Cyclic Manipulation", IEEE T-RO 34(1), 2018.

1-DoF (Sections II-A, III, IV-A to IV-C, V-B)::

    ball1d          -- BallParams, HybridBall1D (1)-(3)
    hand            -- HandParams, HandTrajectory (21)-(23), fifth-order ramp-in
    observer1d      -- SlidingModeBallObserver1D (50)-(55), ObserverGains, error bound (57)-(63)
    cycle/          -- analytic cycle (24)-(31), error map (32)-(45), energy (46)-(49), Poincare
                       route, stability regions (Figs. 15-16), Table I, human-dribbling fit (Table II)

6-DoF (Sections II-B, IV-D to IV-F, V-C to V-E)::

    ball6d          -- Ball6DParams, Ball6D (4)-(6), (12)-(14), cylindrical coordinates (5)
    contact         -- Hunt-Crossley (7), LuGre (8)-(11), finger beam (15)-(17), solidification (64)-(65)
    observer3d      -- BallObserver3D (Sec. IV-D)
    controller      -- DribblingController (84)-(87), SetpointSchedule
    hand_kinematics -- HandKinematics: the measured hand frame of a plant arm
"""
