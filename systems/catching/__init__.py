"""Robust ballistic catching after Schill and Buss, "Robust Ballistic Catching: A Hybrid System
Stabilization Problem", IEEE T-RO 2018.

Modules:
    zeno          -- UZAS condition, Lyapunov function, rebound bound, maximal Zeno time (20)-(30)
    relative_ball -- RelativeBouncingBall, the hybrid system (3)-(8) with Zeno completion
    ballistic     -- BallisticPath, the flight-path parameterisation (9)-(16)
    motion_generator -- EndEffectorMotionGenerator, the dynamical system (17)-(18)

    (closed-form most-unstable flow in zeno.most_unstable_flow)

In progress (issue 4): 2-DoF robot, planner, phases, throw-and-catch, Monte Carlo.
"""
