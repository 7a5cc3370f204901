"""Robust ballistic catching after Schill and Buss, "Robust Ballistic Catching: A Hybrid System
Stabilization Problem", IEEE T-RO 2018.

Modules:
    zeno          -- UZAS condition, Lyapunov function, rebound bound, maximal Zeno time (20)-(30)
    relative_ball -- RelativeBouncingBall, the hybrid system (3)-(8) with Zeno completion

In progress (issue 4): ballistic path, motion generator, planner, phases, diagrams.
"""
