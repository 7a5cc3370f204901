"""Robust ballistic catching after Schill and Buss, "Robust Ballistic Catching: A Hybrid System
Stabilization Problem", IEEE T-RO 2018.

Modules::

    zeno             -- UZAS condition, Lyapunov function, rebound bound, maximal Zeno time (20)-(30),
                        closed-form most-unstable flow
    relative_ball    -- RelativeBouncingBall, the hybrid system (3)-(8) with Zeno completion
    ballistic        -- BallisticPath, the flight-path parameterisation (9)-(16)
    motion_generator -- EndEffectorMotionGenerator, the dynamical system (17)-(18)
    robot            -- the 2-DoF catching robot (Table I): augmented kinematics (36)-(39),
                        inverse dynamics (35) from identified base parameters
    planner          -- plan_following_motion (42) with MathematicalProgram, CatchPlanner system
    phases           -- P1, P2, P4 (43) as DirectCollocation programs on the plant
    settings         -- CatchSettings: Table I, Table II bounds, solver limits
    camera           -- BallCamera, CameraParams: sampled, delayed, noisy ball measurements (online catching)
    estimator        -- BallisticEstimator: recursive least-squares fit of the flight, release estimate
    stereo           -- StereoBallCamera, StereoParams: a calibrated stereo pair, triangulated 3-D
                        ball positions with their covariance, dropouts and spurious detections
    estimator3d      -- BallisticEstimator3D: gated weighted least squares of the 3-D flight with a
                        robust start
    joint_path       -- catcher motions as segments; quintic corrections checked against the limits of (43)
    online_planner   -- OnlineCatchPlanner: in-flight re-planning, each plan used after its solve time
"""
